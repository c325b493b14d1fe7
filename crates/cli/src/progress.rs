//! One progress display for a whole calibration: the stage, and for each
//! case running in it the latest `h/R` or `ρ`. On a terminal it is one line
//! redrawn in place; otherwise (CI logs) a line every few seconds. Silent
//! with `--quiet`, except for notices and warnings.

use densify_fem::runs::cell_batch::{CellEvent, FeJob};
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

pub struct Progress {
    quiet: bool,
    tty: bool,
    state: Mutex<State>,
}

struct State {
    stage: String,
    cases: BTreeMap<String, String>,
    last_draw: Option<Instant>,
}

impl Progress {
    pub fn new(quiet: bool) -> Self {
        Self {
            quiet,
            tty: std::io::stderr().is_terminal(),
            state: Mutex::new(State {
                stage: String::new(),
                cases: BTreeMap::new(),
                last_draw: None,
            }),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Start a stage.
    pub fn stage(&self, name: &str) {
        let mut s = self.lock();
        self.end_line(&s);
        s.stage = name.to_string();
        s.cases.clear();
        s.last_draw = None;
        if !self.quiet {
            eprintln!("[{name}]");
        }
    }

    /// The latest state of one case of the current stage.
    pub fn update(&self, case: &str, text: String) {
        if self.quiet {
            return;
        }
        let mut s = self.lock();
        s.cases.insert(case.to_string(), text);
        let every = if self.tty {
            Duration::from_millis(200)
        } else {
            Duration::from_secs(5)
        };
        if s.last_draw.is_some_and(|t| t.elapsed() < every) {
            return;
        }
        s.last_draw = Some(Instant::now());
        let line = s
            .cases
            .iter()
            .map(|(c, t)| format!("{c}: {t}"))
            .collect::<Vec<_>>()
            .join(" | ");
        if self.tty {
            eprint!("\r\x1b[2K  {line}");
            let _ = std::io::stderr().flush();
        } else {
            eprintln!("  {line}");
        }
    }

    /// A case of the current stage is finished: drop it from the display.
    pub fn finish(&self, case: &str) {
        self.lock().cases.remove(case);
    }

    /// A one-line message that is shown even with `--quiet`.
    pub fn notice(&self, message: &str) {
        let mut s = self.lock();
        self.end_line(&s);
        s.last_draw = None;
        eprintln!("{message}");
    }

    /// A line of the stage's result (not shown with `--quiet`).
    pub fn done(&self, message: &str) {
        if self.quiet {
            return;
        }
        let mut s = self.lock();
        self.end_line(&s);
        s.last_draw = None;
        eprintln!("  {message}");
    }

    /// An FE cell's event of a batch ([`densify_fem::runs::cell_batch`]):
    /// its case's latest `h/R` and `ρ`, a warning when it stops early.
    pub fn fe_cell(&self, job: &FeJob, event: CellEvent) {
        match event {
            CellEvent::Reused => self.update(&job.label, "reused".into()),
            CellEvent::Point { x, rho } => {
                self.update(&job.label, format!("h/R {x:.3} rho {rho:.3}"))
            }
            CellEvent::StoppedEarly { h_over_r, reason } => self.notice(&format!(
                "warning: {} stopped early at h/R = {h_over_r:.4}: {reason}",
                job.label
            )),
            CellEvent::Finished => self.finish(&job.label),
        }
    }

    fn end_line(&self, s: &State) {
        if self.tty && !self.quiet && s.last_draw.is_some() {
            eprintln!();
        }
    }
}
