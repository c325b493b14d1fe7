//! Gmsh as a subprocess: locating the executable, checking its version and
//! running a `.geo` template with `-setnumber` parameters, under a timeout,
//! with its log captured.
//!
//! Both common installs work: `pip install gmsh` (its `gmsh` is a Python
//! launcher run by the `python` first on PATH, which must be the interpreter
//! that has the package) and Debian's native `gmsh` (4.8).

use std::io::Read;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The environment variable that overrides the gmsh executable.
pub const GMSH_ENV: &str = "DENSIFY_GMSH";

/// The oldest gmsh the templates are written for.
pub const MIN_VERSION: (u32, u32) = (4, 8);

/// Log lines quoted in errors.
const TAIL_LINES: usize = 12;

/// Failures of locating or running gmsh.
#[derive(Debug, thiserror::Error)]
pub enum GmshError {
    #[error(
        "gmsh not found: {0}; install it (e.g. `python3 -m pip install gmsh`, or apt's `gmsh`) \
         or set {GMSH_ENV} to the executable"
    )]
    NotFound(String),
    #[error("gmsh `{}` does not run (`gmsh --version` failed): {detail}", exe.display())]
    NotRunnable { exe: PathBuf, detail: String },
    #[error("cannot run gmsh `{}`: {source}", exe.display())]
    Spawn {
        exe: PathBuf,
        source: std::io::Error,
    },
    #[error("gmsh `{}` is version {found}; densify needs >= {}.{}", exe.display(), MIN_VERSION.0, MIN_VERSION.1)]
    TooOld { exe: PathBuf, found: String },
    #[error("gmsh `{}` {what} timed out after {} s; last log lines:\n{tail}", exe.display(), timeout.as_secs_f64())]
    Timeout {
        exe: PathBuf,
        what: String,
        timeout: Duration,
        tail: String,
    },
    #[error("gmsh `{}` {what} failed ({status}); last log lines:\n{tail}{}", exe.display(), launcher_hint(tail))]
    Failed {
        exe: PathBuf,
        what: String,
        status: String,
        tail: String,
    },
}

/// A hint for the pip launcher (`#!/usr/bin/env python`) run by a Python
/// without the gmsh package, or with no `python` on PATH.
fn launcher_hint(tail: &str) -> &'static str {
    if tail.contains("No module named 'gmsh'") {
        "\n(the pip `gmsh` launcher runs the first `python` on PATH, which lacks the gmsh package)"
    } else if tail.contains("env: 'python'") || tail.contains("env: python") {
        "\n(the pip `gmsh` launcher needs a `python` on PATH: put the venv's bin first, or install python-is-python3)"
    } else {
        ""
    }
}

/// A located, version-checked gmsh executable.
#[derive(Debug, Clone)]
pub struct Gmsh {
    exe: PathBuf,
    version: String,
}

/// The result of a successful gmsh run.
#[derive(Debug, Clone)]
pub struct GmshRun {
    /// stdout then stderr of the run.
    pub log: String,
    /// Wall-clock time of the run.
    pub wall: Duration,
}

/// How a mesh is generated.
#[derive(Debug, Clone)]
pub struct GenerateOptions {
    /// Write MSH 4.1 binary instead of ASCII.
    pub binary: bool,
    /// Kill gmsh after this long.
    pub timeout: Duration,
}

impl Default for GenerateOptions {
    fn default() -> Self {
        GenerateOptions {
            binary: false,
            timeout: Duration::from_secs(300),
        }
    }
}

impl Gmsh {
    /// Find gmsh: the path in `DENSIFY_GMSH`, else `gmsh` on PATH; then check
    /// that `gmsh --version` runs and reports at least [`MIN_VERSION`].
    pub fn locate() -> Result<Gmsh, GmshError> {
        match std::env::var_os(GMSH_ENV) {
            Some(p) if !p.is_empty() => Gmsh::at(PathBuf::from(p)),
            _ => {
                let exe = resolve("gmsh".into())
                    .map_err(|_| GmshError::NotFound("no `gmsh` on PATH".into()))?;
                Gmsh::at(exe)
            }
        }
    }

    /// Use the executable `exe` (a path, or a bare name looked up on PATH)
    /// after checking its version.
    pub fn at(exe: PathBuf) -> Result<Gmsh, GmshError> {
        let exe = resolve(exe)?;
        let out = run_logged(
            &exe,
            &["--version".into()],
            Duration::from_secs(60),
            "--version",
        )
        .map_err(|e| GmshError::NotRunnable {
            exe: exe.clone(),
            detail: e.to_string(),
        })?;
        let version = parse_version(&out.log).ok_or_else(|| GmshError::NotRunnable {
            exe: exe.clone(),
            detail: format!("no version number in its output: {}", tail(&out.log)),
        })?;
        if version_tuple(&version) < MIN_VERSION {
            return Err(GmshError::TooOld {
                exe,
                found: version,
            });
        }
        Ok(Gmsh { exe, version })
    }

    /// The executable.
    pub fn exe(&self) -> &Path {
        &self.exe
    }

    /// The version string, e.g. `4.15.2`.
    pub fn version(&self) -> &str {
        &self.version
    }

    /// Mesh the `.geo` `template` in 3-D with `-setnumber name value` for each
    /// of `params`, writing MSH 4.1 to `out`. Fails on a non-zero exit, an
    /// `Error` line in the log, a missing output file or the timeout.
    pub fn generate(
        &self,
        template: &Path,
        params: &[(&str, f64)],
        out: &Path,
        opts: &GenerateOptions,
    ) -> Result<GmshRun, GmshError> {
        let mut args: Vec<String> = Vec::new();
        for (name, value) in params {
            args.extend([
                "-setnumber".into(),
                name.to_string(),
                format!("{value:.17e}"),
            ]);
        }
        args.extend(["-3".into(), "-format".into(), "msh41".into()]);
        if opts.binary {
            args.push("-bin".into());
        }
        args.extend([
            "-o".into(),
            out.display().to_string(),
            template.display().to_string(),
        ]);
        let what = format!("meshing {}", template.display());
        let _ = std::fs::remove_file(out);
        let run = run_logged(&self.exe, &args, opts.timeout, &what)?;
        let error_line = run.log.lines().any(|l| l.starts_with("Error"));
        if error_line || !out.is_file() {
            return Err(GmshError::Failed {
                exe: self.exe.clone(),
                what,
                status: if error_line {
                    "errors in its log"
                } else {
                    "no output file"
                }
                .into(),
                tail: tail(&run.log),
            });
        }
        Ok(run)
    }
}

/// `exe` itself when it is a file, else a bare name found on PATH.
fn resolve(exe: PathBuf) -> Result<PathBuf, GmshError> {
    if exe.is_file() {
        return Ok(exe);
    }
    let bare = exe.components().count() == 1;
    let path = std::env::var_os("PATH").unwrap_or_default();
    let found = bare.then(|| {
        std::env::split_paths(&path)
            .map(|d| d.join(&exe))
            .find(|p| p.is_file())
    });
    found
        .flatten()
        .ok_or_else(|| GmshError::NotFound(format!("`{}` is not a file", exe.display())))
}

/// Run `exe args`, capturing stdout and stderr, killing it after `timeout`;
/// a non-zero exit is an error quoting the log's last lines.
///
/// A just-written executable can be briefly "busy" (ETXTBSY) while a process
/// forked elsewhere in this program still holds its write descriptor, until
/// that child execs: the spawn is retried for up to a second in that case.
fn run_logged(
    exe: &Path,
    args: &[String],
    timeout: Duration,
    what: &str,
) -> Result<GmshRun, GmshError> {
    let start = Instant::now();
    let spawn_err = |source| GmshError::Spawn {
        exe: exe.to_path_buf(),
        source,
    };
    let mut child = spawn_when_not_busy(|| {
        Command::new(exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0)
            .spawn()
    })
    .map_err(spawn_err)?;
    let readers = [
        reader(
            child
                .stdout
                .take()
                .map(|s| Box::new(s) as Box<dyn Read + Send>),
        ),
        reader(
            child
                .stderr
                .take()
                .map(|s| Box::new(s) as Box<dyn Read + Send>),
        ),
    ];
    let status = wait_with_timeout(&mut child, timeout).map_err(spawn_err)?;
    let log: String = readers.map(|r| r.join().unwrap_or_default()).concat();
    let wall = start.elapsed();
    match status {
        None => Err(GmshError::Timeout {
            exe: exe.to_path_buf(),
            what: what.into(),
            timeout,
            tail: tail(&log),
        }),
        Some(s) if !s.success() => Err(GmshError::Failed {
            exe: exe.to_path_buf(),
            what: what.into(),
            status: s.to_string(),
            tail: tail(&log),
        }),
        Some(_) => Ok(GmshRun { log, wall }),
    }
}

/// A thread reading a pipe to the end (lossy UTF-8).
fn reader(pipe: Option<Box<dyn Read + Send>>) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut bytes = Vec::new();
        if let Some(mut p) = pipe {
            let _ = p.read_to_end(&mut bytes);
        }
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

/// The exit status, or `None` after killing the child's process group (so
/// no grandchild keeps the log pipes open) at `timeout`.
fn wait_with_timeout(
    child: &mut std::process::Child,
    timeout: Duration,
) -> std::io::Result<Option<ExitStatus>> {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait()? {
            return Ok(Some(s));
        }
        if start.elapsed() >= timeout {
            let group = format!("-{}", child.id());
            let _ = Command::new("kill").args(["-KILL", "--", &group]).status();
            let _ = child.kill();
            child.wait()?;
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The last [`TAIL_LINES`] non-empty lines of `log`.
fn tail(log: &str) -> String {
    let lines: Vec<&str> = log.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(TAIL_LINES)..].join("\n")
}

/// The first token that looks like `major.minor[.patch]` in gmsh's output.
fn parse_version(out: &str) -> Option<String> {
    out.split_whitespace()
        .find(|t| {
            let mut parts = t.split('.');
            let num = |p: Option<&str>| {
                p.is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
            };
            num(parts.next()) && num(parts.next())
        })
        .map(str::to_string)
}

/// `(major, minor)` of a version string that [`parse_version`] accepted.
fn version_tuple(v: &str) -> (u32, u32) {
    let mut p = v.split('.').map(|x| x.parse().unwrap_or(0));
    (p.next().unwrap_or(0), p.next().unwrap_or(0))
}

/// Run `spawn`, retrying while the executable is busy (ETXTBSY, see
/// [`run_logged`]): 100 attempts 10 ms apart.
fn spawn_when_not_busy(
    mut spawn: impl FnMut() -> std::io::Result<std::process::Child>,
) -> std::io::Result<std::process::Child> {
    for _ in 0..100 {
        match spawn() {
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy => {
                std::thread::sleep(Duration::from_millis(10));
            }
            other => return other,
        }
    }
    spawn()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn script(dir: &Path, body: &str) -> PathBuf {
        let p = dir.join("gmsh");
        std::fs::write(&p, format!("#!/bin/sh\n{body}\n")).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        p
    }

    #[test]
    fn versions_are_parsed_and_compared() {
        assert_eq!(parse_version("4.15.2\n").as_deref(), Some("4.15.2"));
        assert_eq!(
            parse_version("gmsh 4.8.4-git").as_deref(),
            Some("4.8.4-git")
        );
        assert_eq!(parse_version("no digits here"), None);
        assert_eq!(parse_version("Info: x\n4.8.4\n").as_deref(), Some("4.8.4"));
        assert!(version_tuple("4.15.2") > version_tuple("4.8.4"));
        assert!(version_tuple("4.7.1") < MIN_VERSION);
    }

    #[test]
    fn missing_executable_is_a_clear_error() {
        let e = Gmsh::at("/nonexistent/gmsh".into()).unwrap_err();
        assert!(matches!(e, GmshError::NotFound(_)));
        assert!(e.to_string().contains("pip install gmsh"), "{e}");
    }

    #[test]
    fn old_versions_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let e = Gmsh::at(script(d.path(), "echo 4.6.0")).unwrap_err();
        assert!(matches!(e, GmshError::TooOld { .. }), "{e}");
    }

    #[test]
    fn failures_quote_the_last_log_lines() {
        let d = tempfile::tempdir().unwrap();
        let body = "[ \"$1\" = --version ] && { echo 4.15.2; exit 0; }\n\
                    echo 'Info    : Reading'; echo 'Error   : Unknown variable' >&2; exit 1";
        let g = Gmsh::at(script(d.path(), body)).unwrap();
        let out = d.path().join("m.msh");
        let e = g.generate(
            Path::new("x.geo"),
            &[("R", 5.0)],
            &out,
            &GenerateOptions::default(),
        );
        let e = e.unwrap_err().to_string();
        assert!(e.contains("Unknown variable") && e.contains("x.geo"), "{e}");
    }

    #[test]
    fn a_busy_executable_is_retried_and_other_errors_are_not() {
        let mut calls = 0;
        let child = spawn_when_not_busy(|| {
            calls += 1;
            if calls < 3 {
                Err(std::io::Error::from(std::io::ErrorKind::ExecutableFileBusy))
            } else {
                Command::new("true").spawn()
            }
        });
        assert!(child.unwrap().wait().unwrap().success());
        assert_eq!(calls, 3);
        let mut calls = 0;
        let e = spawn_when_not_busy(|| {
            calls += 1;
            Err(std::io::Error::from(std::io::ErrorKind::NotFound))
        });
        assert_eq!(
            (e.unwrap_err().kind(), calls),
            (std::io::ErrorKind::NotFound, 1)
        );
    }

    #[test]
    fn a_hanging_gmsh_is_killed() {
        let d = tempfile::tempdir().unwrap();
        let body =
            "[ \"$1\" = --version ] && { echo 4.15.2; exit 0; }\necho started; exec sleep 30";
        let g = Gmsh::at(script(d.path(), body)).unwrap();
        let opts = GenerateOptions {
            binary: false,
            timeout: Duration::from_millis(300),
        };
        let e = g.generate(Path::new("x.geo"), &[], &d.path().join("m.msh"), &opts);
        assert!(matches!(e, Err(GmshError::Timeout { .. })), "{e:?}");
    }

    #[test]
    fn a_gmsh_that_cannot_report_its_version_is_not_runnable() {
        let d = tempfile::tempdir().unwrap();
        let e = Gmsh::at(script(
            d.path(),
            "echo \"/usr/bin/env: 'python': No such file\" >&2; exit 127",
        ));
        let e = e.unwrap_err();
        assert!(matches!(e, GmshError::NotRunnable { .. }), "{e}");
        assert!(e.to_string().contains("needs a `python` on PATH"), "{e}");
    }

    #[test]
    fn pip_launcher_without_the_package_gets_a_hint() {
        let e = GmshError::Failed {
            exe: "gmsh".into(),
            what: "--version".into(),
            status: "exit status: 1".into(),
            tail: "ModuleNotFoundError: No module named 'gmsh'".into(),
        };
        assert!(e.to_string().contains("first `python` on PATH"));
    }
}
