//! `densify fem ...`: the MDEM unit cells (finite-strain J2 plasticity,
//! rigid-plane contact) and their benchmark.

use crate::CliError;
use clap::Subcommand;
use densify_fem::export::ExportError;
use densify_fem::output::{interpolate, CurvePoint, RunSummary};
use densify_fem::run::{run as run_cell, RunOptions, RunResult};
use densify_fem::unit_cell::UnitCell;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum FemCmd {
    /// Run a unit-cell model: writes curve.csv, run.json, run.log and VTU/PVD
    /// snapshots to the output directory.
    ///
    /// Example: densify fem run fem_models/sc_die.toml --out runs/sc_die
    Run {
        /// Unit-cell model TOML (fem_models/sc_*.toml).
        model: PathBuf,
        /// Material TOML replacing the model's.
        #[arg(long)]
        material: Option<PathBuf>,
        /// Mesh (.msh) replacing the model's.
        #[arg(long)]
        mesh: Option<PathBuf>,
        /// Output directory (default: runs/<model file stem>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write a VTU snapshot every N increments (0: only the last).
        #[arg(long, default_value_t = 5)]
        snapshot_every: usize,
        /// No progress line on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Wall time, Newton iterations and where the time goes (evaluations,
    /// factorisations, solves, the rest) of unit-cell runs (release build
    /// recommended); outputs go to a temporary directory unless --out is given.
    ///
    /// Example: densify fem bench fem_models/sc_simple.toml fem_models/sc_die.toml fem_models/sc_hydro.toml --repeat 3
    Bench {
        /// Unit-cell model TOML files.
        #[arg(required = true)]
        models: Vec<PathBuf>,
        /// Keep the outputs below this directory (one subdirectory per model).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run each model this many times and report the fastest run (the
        /// work counters are the same every time: the runs are deterministic).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        repeat: u32,
    },
    /// Write a unit-cell model as an ABAQUS/CalculiX input file: C3D10 mesh,
    /// material with *ELASTIC and a *PLASTIC table of the hardening curve,
    /// each rigid plane as a C3D8 plate moved with it, frictionless penalty
    /// contact, symmetry and the plane motions (lattice cells only; the
    /// output's folder is created). Run it with `ccx -i <stem>` in its
    /// folder; the planes' reactions are the `total force` lines of the .dat.
    ///
    /// Example: densify fem export-inp fem_models/sc_die.toml -o runs/ccx/sc_die.inp
    ExportInp {
        /// Unit-cell model TOML.
        model: PathBuf,
        /// Output .inp file.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// Material TOML replacing the model's.
        #[arg(long)]
        material: Option<PathBuf>,
        /// Mesh (.msh) replacing the model's.
        #[arg(long)]
        mesh: Option<PathBuf>,
    },
    /// Generate the random plane set of fem_models/random_planes.toml (paper §5).
    ///
    /// Example: densify fem random-planes --seed 1 -o data/random_planes.toml
    RandomPlanes(super::fem_cells::RandomPlanesArgs),
}

pub fn run(cmd: FemCmd) -> Result<(), CliError> {
    // Sequential sparse factorization was faster than faer's default on 2 cores.
    faer::set_global_parallelism(faer::Par::Seq);
    match cmd {
        FemCmd::Run {
            model,
            material,
            mesh,
            out,
            snapshot_every,
            quiet,
        } => {
            let cell = UnitCell::read(&model, material.as_deref(), mesh.as_deref())
                .map_err(CliError::input)?;
            let out_dir = out.unwrap_or_else(|| default_out(&model));
            let opts = RunOptions {
                out_dir: out_dir.clone(),
                snapshot_every,
            };
            let mut shown = Progress::new(cell.x_end);
            let mut progress = |p: &CurvePoint| {
                if !quiet {
                    shown.update(p);
                }
            };
            let result = run_cell(&cell, &opts, &mut progress).map_err(CliError::failed)?;
            if !quiet {
                shown.finish();
            }
            report(&result, &out_dir);
            super::fem_cells::after_run(&out_dir);
            if result.summary.completed {
                Ok(())
            } else {
                Err(CliError::failed(format!(
                    "{}: stopped before {}: {} (results so far in {})",
                    model.display(),
                    cell.stop_rule,
                    result.summary.stop_reason,
                    out_dir.display()
                )))
            }
        }
        FemCmd::Bench {
            models,
            out,
            repeat,
        } => bench(&models, out.as_deref(), repeat),
        FemCmd::ExportInp {
            model,
            output,
            material,
            mesh,
        } => {
            let cell = UnitCell::read(&model, material.as_deref(), mesh.as_deref())
                .map_err(CliError::input)?;
            densify_fem::export::write_inp(&output, &cell).map_err(|e| match e {
                ExportError::Unsupported { .. } => CliError::input(e),
                _ => CliError::failed(e),
            })?;
            println!(
                "{}: {} nodes, {} C3D10, {} rigid plates -> {}",
                model.display(),
                cell.mesh.nodes.len(),
                cell.mesh.tets.len(),
                cell.planes.len(),
                output.display()
            );
            Ok(())
        }
        FemCmd::RandomPlanes(a) => super::fem_cells::random_planes(a),
    }
}

/// Progress of `densify fem run` on stderr: one line redrawn in place on a
/// terminal, else a line at most every 5 s (and the last state at the end).
struct Progress {
    tty: bool,
    x_end: f64,
    started: std::time::Instant,
    printed: Option<std::time::Instant>,
    steps: usize,
    iterations: usize,
    last: Option<String>,
}

impl Progress {
    fn new(x_end: f64) -> Self {
        use std::io::IsTerminal;
        Self {
            tty: std::io::stderr().is_terminal(),
            x_end,
            started: std::time::Instant::now(),
            printed: None,
            steps: 0,
            iterations: 0,
            last: None,
        }
    }

    fn update(&mut self, p: &CurvePoint) {
        self.steps += 1;
        self.iterations += p.iterations;
        let line = format!(
            "h/R {:.4} of {:.4} ({:3.0} %)  rho {:.4}  F/(K2R^2) {:.4}  step {} ({} iterations, {} in all)  {:.1} s",
            p.x,
            self.x_end,
            100.0 * p.x / self.x_end,
            p.rho,
            p.force_scaled,
            self.steps,
            p.iterations,
            self.iterations,
            self.started.elapsed().as_secs_f64()
        );
        if self.tty {
            eprint!("\r\x1b[2K{line}");
            let _ = std::io::stderr().flush();
        } else if self
            .printed
            .is_none_or(|t| t.elapsed().as_secs_f64() >= 5.0)
        {
            eprintln!("{line}");
            self.printed = Some(std::time::Instant::now());
            self.last = None;
            return;
        }
        self.last = Some(line);
    }

    fn finish(&mut self) {
        if self.tty {
            eprintln!();
        } else if let Some(line) = self.last.take() {
            eprintln!("{line}");
        }
    }
}

fn default_out(model: &Path) -> PathBuf {
    let stem = model
        .file_stem()
        .map_or_else(|| "fem".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("runs").join(stem)
}

fn report(r: &RunResult, out_dir: &Path) {
    let s = &r.summary;
    println!(
        "{} ({}, {} TET10, {} equations): {} steps, {} Newton iterations, {:.2} s (assembly {:.2} s, factorization {:.2} s)",
        s.cell, s.material, s.elements, s.equations, s.steps, s.newton_iterations, s.wall_time_s, s.assembly_s, s.factorization_s
    );
    println!(
        "reached h/R = {:.4} ({}), max penetration {:.2e} R; K2 = {:.3} MPa, n2 = {:.4}",
        s.h_over_r_reached, s.stop_reason, s.max_penetration_over_r, s.k2, s.n2
    );
    println!("h/R    F/(K2R^2)  paper (Eq. 10-11)");
    for x in [0.1, 0.2, 0.3, 0.4, 0.5, 0.6] {
        let fe = interpolate(&r.points, x, |p| p.force_scaled);
        let paper = interpolate(&r.points, x, |p| p.paper_scaled);
        if let (Some(fe), Some(paper)) = (fe, paper) {
            println!("{x:.1}  {fe:9.4}  {paper:9.4}");
        }
    }
    println!("outputs: {}", out_dir.display());
}

fn bench(models: &[PathBuf], out: Option<&Path>, repeat: u32) -> Result<(), CliError> {
    let tmp = tempfile::tempdir().map_err(CliError::failed)?;
    let base = out.unwrap_or(tmp.path());
    println!(
        "model                      steps  iterations  evaluations  factorizations  wall_s  assembly_s  factorization_s  solve_s  other_s  completed"
    );
    for model in models {
        let cell = UnitCell::read(model, None, None).map_err(CliError::input)?;
        let opts = RunOptions {
            out_dir: base.join(default_out(model).file_name().unwrap_or_default()),
            snapshot_every: 0,
        };
        let mut best: Option<RunSummary> = None;
        for _ in 0..repeat {
            let r = run_cell(&cell, &opts, &mut |_| {}).map_err(CliError::failed)?;
            if best
                .as_ref()
                .is_none_or(|b| r.summary.wall_time_s < b.wall_time_s)
            {
                best = Some(r.summary);
            }
        }
        let s = &best.expect("repeat >= 1");
        // The rest: predictor, line-search vectors, observers and I/O.
        let other = s.wall_time_s - s.assembly_s - s.factorization_s - s.solve_s;
        println!(
            "{:26} {:5}  {:10}  {:11}  {:14}  {:6.2}  {:10.2}  {:15.2}  {:7.2}  {:7.2}  {}",
            model.display().to_string(),
            s.steps,
            s.newton_iterations,
            s.evaluations,
            s.factorizations,
            s.wall_time_s,
            s.assembly_s,
            s.factorization_s,
            s.solve_s,
            other,
            s.completed
        );
    }
    Ok(())
}
