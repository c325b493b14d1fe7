//! `densify mdem compaction`: finite-element compaction of a packing of
//! deformable spheres ([`densify_fem::packing`]) from the start packing of
//! `densify dem compaction` (same `--packing`, `--n`, `--seed`, `--radius`,
//! `--spread`, `--cells`).
//!
//! Output under `--out DIR` (created): `start_packing.csv` (the start as a
//! packing file, which `densify dem compaction --packing` reads),
//! `curve.csv` and `contacts.csv` ([`densify_fem::packing::run`]),
//! `snapshots/step_NNNN.vtu` with `snapshots.pvd` (all spheres, for
//! ParaView; off with `--no-vtu`), `run.log` (Newton per increment, and the
//! reason of every rejected attempt) and
//! `run.json` (counts, stop reason, timings), `inputs.hash` (what the run
//! was computed from, [`densify_fem::runs::reuse`]). `curve.csv`, `contacts.csv`,
//! the snapshots, `run.log` and `checkpoint.json` are rewritten after every
//! converged state, so a run that stops early, or is stopped from outside,
//! keeps its states; `run.json` is written when the run ends (its timings
//! are the process's, so a resumed run's cover the resumed part). The run
//! itself, shared with the validation stage of `densify calibrate`, is
//! [`densify_fem::runs::mdem::execute`]; this module maps the options onto
//! it and prints its events ([`run_notice`]).
//! Progress on stderr: a line per converged state, and a line per rejected
//! attempt as it fails (one attempt of a dense packing can take minutes).

use super::start::StartArgs;
use crate::CliError;
use clap::{Args, Subcommand, ValueEnum};
use densify_dem::{BoundaryKind, LoadMode, Packing};
use densify_fem::packing::coupled::Preconditioner;
use densify_fem::packing::run::compact;
use densify_fem::packing::PackingModel;
use densify_fem::runs::mdem::{execute, mode_name, MdemRun, RunEvent};
use densify_fem::runs::resume::MIXED;
use densify_fem::runs::solver_file;
use densify_fem::solve::{SolverSettings, Stop};
use densify_law::Material;
use densify_mesh::models::{self, Level, MeshParams, Model, COMMITTED_RADIUS};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Subcommand)]
pub enum MdemCmd {
    /// Compaction of a packing of deformable spheres between rigid walls;
    /// writes curve.csv (the DEM's columns), contacts.csv and a VTU series.
    ///
    /// Example: densify mdem compaction --packing random --n 15 --seed 7 --material calibration/materials/lead.toml --mesh coarse --out D
    Compaction(CompactionArgs),
    /// Cost per Newton iteration and per run against the sphere count and
    /// the mesh level: a few load increments of each packing, timed, with
    /// the peak resident memory. Timings are for this machine and this run
    /// only; compare rows of one table.
    ///
    /// Example: densify mdem bench --cases sc2x1x1,sc2x2x2,random15 --meshes coarse,default
    Bench(BenchArgs),
    /// The DEM with the paper's law, a fitted law and Storåkers' law from
    /// an MDEM run's start packing, under its wall motion, against its
    /// curve (Fig. 12a): DEM/MDEM − 1 at chosen densities and the density
    /// up to which each law stays within a tolerance.
    ///
    /// Example: densify mdem compare --run D --material calibration/materials/lead.toml --coeffs out/law.toml
    Compare(super::mdem_compare::CompareArgs),
    /// Two runs of one packing against each other (mesh levels, settings):
    /// a curve.csv column of each at chosen densities and B/A − 1.
    ///
    /// Example: densify mdem diff --run runs/coarse --against runs/default
    Diff(super::mdem_diff::DiffArgs),
}

#[derive(Args)]
pub struct BenchArgs {
    /// Packings: `scAxBxC` (a touching SC lattice of A×B×C spheres in a box
    /// of walls) or `randomN` (N jammed random spheres, seed `--seed`).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "sc2x1x1,sc2x2x2,random15"
    )]
    cases: Vec<String>,
    /// Whole-sphere mesh levels.
    #[arg(long, value_delimiter = ',', default_value = "coarse")]
    meshes: Vec<Level>,
    /// Seed of the random packings.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Sphere radius (mm).
    #[arg(long, default_value_t = 0.19)]
    radius: f64,
    /// Material file.
    #[arg(long, default_value = "calibration/materials/lead.toml")]
    material: PathBuf,
    /// Hydrostatic load increments per case (box strain `--step` each).
    #[arg(long, default_value_t = 3)]
    increments: usize,
    /// Load increment (box strain).
    #[arg(long, default_value_t = 0.001)]
    step: f64,
    /// Solver variants, a row per case each: `default` (the compaction's
    /// defaults) or a solver file (as `compaction`'s `--solver`;
    /// fem_models/solvers/ holds the alternatives), named in the table
    /// by its file stem.
    #[arg(long, value_delimiter = ',', default_value = "default")]
    solvers: Vec<String>,
    /// Also write the table to this CSV file.
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum ModeArg {
    Hydrostatic,
    Die,
}

#[derive(Args)]
pub struct CompactionArgs {
    #[command(flatten)]
    start: StartArgs,
    /// Material file (elastic constants and hardening; K2 of the scaled
    /// force from its power-law fit, Eq. 2).
    #[arg(long)]
    material: PathBuf,
    /// Whole-sphere mesh level (coarse, default, fine); the committed meshes
    /// need no gmsh.
    #[arg(long, default_value = "coarse")]
    mesh: Level,
    #[arg(long, value_enum, default_value = "hydrostatic")]
    mode: ModeArg,
    /// Stop density, above the start's and below 1.
    #[arg(long, default_value_t = 0.95)]
    rho_max: f64,
    /// Solver file: the packing, Newton and linear-solver settings to
    /// change from the defaults, in TOML tables [packing], [newton] and
    /// [linear] (densify_fem::runs::solver_file; docs/design.md §10).
    /// Example: fem_models/solvers/damped_newton.toml.
    #[arg(long)]
    solver: Option<PathBuf>,
    /// Do not write the VTU series.
    #[arg(long)]
    no_vtu: bool,
    /// Continue the run in --out from its checkpoint.json (written after
    /// every converged state): the same start, material, mesh, mode and
    /// packing settings; the solver options and --rho-max may differ.
    /// Without it the run starts afresh and first removes an earlier run's
    /// run.json, checkpoint.json, curve.csv, contacts.csv, run.log and
    /// inputs.hash from --out.
    #[arg(long)]
    resume: bool,
    /// Do not write --out/checkpoint.json after every converged state.
    #[arg(long)]
    no_checkpoint: bool,
    /// Write one line per Newton evaluation into this file (residual, net
    /// forces, contact and plastic active sets; densify_fem::packing::trace),
    /// to find out why an increment does not converge.
    #[arg(long)]
    newton_trace: Option<PathBuf>,
    #[arg(long, default_value = "mdem_out")]
    out: PathBuf,
}

pub fn run(cmd: MdemCmd) -> Result<(), CliError> {
    match cmd {
        MdemCmd::Compaction(args) => compaction(args),
        MdemCmd::Bench(args) => bench(args),
        MdemCmd::Compare(args) => super::mdem_compare::compare(args),
        MdemCmd::Diff(args) => super::mdem_diff::diff(args),
    }
}

fn input(flag: &str, value: impl std::fmt::Display, why: &str) -> CliError {
    CliError::Input(format!("{flag} {value}: {why}"))
}

fn compaction(args: CompactionArgs) -> Result<(), CliError> {
    args.start.check()?;
    let (packing, note) = args
        .start
        .packing(BoundaryKind::Walls, false, args.start.seed)?;
    if packing.domain.is_periodic() {
        return Err(CliError::Input(
            "--packing: the packing is periodic; MDEM needs walls".into(),
        ));
    }
    let rho0 = packing.density();
    if !(args.rho_max > rho0 && args.rho_max < 1.0) {
        return Err(input(
            "--rho-max",
            args.rho_max,
            &format!("must lie in (start density {rho0:.4}, 1)"),
        ));
    }
    eprintln!("{note}");
    let run = args.to_run(packing)?;
    let summary = execute(&run, &mut |event, seconds| {
        match event {
        RunEvent::State(row) => eprintln!(
            "  rho {:.4}  F_wall/(K2R²) {:.4}  h_av/R {:.4}  contacts {:3}  pen/R {:.1e}  it {}  {:.0} s",
            row.rho,
            row.f_scaled,
            row.h_av,
            row.contacts,
            row.max_penetration,
            row.iterations,
            seconds
        ),
        RunEvent::Rejected { rho, reason } => {
            eprintln!("    attempt at rho {rho:.4} rejected at {seconds:.0} s: {reason}")
        }
        other => eprintln!("{}", run_notice(&run, &other).unwrap_or_default()),
    }
    })?;
    println!(
        "{}: {} states to rho = {:.4} ({}), {:.1} s",
        args.out.display(),
        summary.states,
        summary.rho_reached,
        summary.stop,
        summary.wall_seconds
    );
    if !summary.completed {
        return Err(CliError::Failed(format!(
            "the compaction stopped at rho = {:.4} before rho_max = {}: {}; the converged states are in {}",
            summary.rho_reached,
            args.rho_max,
            summary.stop,
            args.out.display()
        )));
    }
    Ok(())
}

/// The line a run's event other than a state or a rejected attempt prints
/// (the folder marked mixed, the model's size, the resume), shared with the
/// validation stage of `densify calibrate`.
pub fn run_notice(run: &MdemRun, event: &RunEvent) -> Option<String> {
    match *event {
        RunEvent::Mixed { hash_file } => Some(format!(
            "{}: the states before this resume were computed from other inputs (or before inputs.hash existed); the folder is marked {MIXED:?} and is never reused as a run of these inputs",
            hash_file.display()
        )),
        RunEvent::Model {
            spheres,
            nodes,
            elements,
            equations,
        } => Some(format!(
            "{spheres} spheres, {nodes} nodes, {elements} TET10, {equations} equations ({} mesh), {} to rho = {}",
            run.mesh.name(),
            mode_name(run.mode),
            run.rho_max
        )),
        RunEvent::Resuming {
            t,
            rho,
            states,
            wall_seconds,
        } => Some(format!(
            "resuming at t = {t:.6} (rho {rho:.4}) after {states} states and {wall_seconds:.0} s"
        )),
        RunEvent::State(_) | RunEvent::Rejected { .. } => None,
    }
}

impl CompactionArgs {
    /// The run these options ask for, from `packing`: the library's
    /// defaults for the start and the mode, with the solver file's fields
    /// over them.
    fn to_run(&self, packing: Packing) -> Result<MdemRun, CliError> {
        let mode = match self.mode {
            ModeArg::Hydrostatic => LoadMode::Hydrostatic,
            ModeArg::Die => LoadMode::Die,
        };
        let mut run = MdemRun::with_defaults(
            packing,
            self.material.clone(),
            self.mesh,
            mode,
            self.rho_max,
            self.out.clone(),
        );
        if let Some(path) = &self.solver {
            solver_file::apply(&mut run, path).map_err(CliError::input)?;
        }
        run.vtu = !self.no_vtu;
        run.resume = self.resume;
        run.checkpoint = !self.no_checkpoint;
        run.trace = self.newton_trace.clone();
        Ok(run)
    }
}

/// A bench case's packing from its name (`scAxBxC`, `randomN`).
fn bench_packing(name: &str, radius: f64, seed: u64) -> Result<densify_dem::Packing, CliError> {
    let bad = |why: &str| input("--cases", name, why);
    if let Some(dims) = name.strip_prefix("sc") {
        let cells: Vec<usize> = dims
            .split('x')
            .map(|d| d.parse().map_err(|_| bad("expected scAxBxC, e.g. sc2x2x2")))
            .collect::<Result<_, _>>()?;
        let cells: [usize; 3] = cells
            .try_into()
            .map_err(|_| bad("expected three counts, e.g. sc2x2x2"))?;
        return densify_dem::lattice(densify_dem::Lattice::Sc, radius, cells, BoundaryKind::Walls)
            .map_err(|e| bad(&e.to_string()));
    }
    if let Some(n) = name.strip_prefix("random") {
        let n: usize = n
            .parse()
            .map_err(|_| bad("expected randomN, e.g. random15"))?;
        let rsa = densify_dem::random_sequential(n, radius, 0.0, 0.15, BoundaryKind::Walls, seed)
            .map_err(|e| bad(&e.to_string()))?;
        return Ok(densify_dem::jam(rsa, densify_dem::JamOptions::default())
            .map_err(|e| bad(&e.to_string()))?
            .packing);
    }
    Err(bad("expected scAxBxC or randomN"))
}

/// Peak resident memory of this process so far, MiB (`VmHWM`; 0 where
/// `/proc` has none).
fn peak_memory_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// A bench variant's name (`default`, or a solver file's stem) and its
/// file.
fn bench_solver(name: &str) -> (String, Option<PathBuf>) {
    if name == "default" {
        return (name.to_string(), None);
    }
    let path = PathBuf::from(name);
    let stem = path
        .file_stem()
        .map_or(name.to_string(), |s| s.to_string_lossy().into_owned());
    (stem, Some(path))
}

fn bench(args: BenchArgs) -> Result<(), CliError> {
    if !(args.step > 0.0 && args.step < 0.1) {
        return Err(input("--step", args.step, "must lie in (0, 0.1)"));
    }
    if args.increments == 0 {
        return Err(input("--increments", args.increments, "must be >= 1"));
    }
    let material = Material::read(&args.material).map_err(CliError::input)?;
    let header =
        "case,solver,damping,preconditioner,factor_reuse,reuses,spheres,mesh,equations,increments,newton_iters,evaluations,factorizations,cutbacks,seconds,\
                  s_per_iter,assembly_s_per_iter,factor_s_per_iter,solve_s_per_iter,\
                  gmres_per_solve,s_per_iter_per_sphere,peak_MiB,stop";
    println!("{header}");
    let mut table = vec![header.to_string()];
    for level in &args.meshes {
        let mesh = models::load(Model::Sphere, &MeshParams::new(COMMITTED_RADIUS, *level))
            .map_err(|e| CliError::Failed(format!("sphere mesh ({}): {e}", level.name())))?;
        let runs = args
            .cases
            .iter()
            .flat_map(|c| args.solvers.iter().map(move |v| (c, bench_solver(v))));
        for (case, (variant, file)) in runs {
            let packing = bench_packing(case, args.radius, args.seed)?;
            let mut run = MdemRun::with_defaults(
                packing,
                args.material.clone(),
                *level,
                LoadMode::Hydrostatic,
                0.99,
                PathBuf::new(),
            );
            if let Some(path) = &file {
                solver_file::apply(&mut run, path).map_err(CliError::input)?;
            }
            let mut model = PackingModel::new(
                &run.packing,
                &mesh,
                COMMITTED_RADIUS,
                &material,
                LoadMode::Hydrostatic,
                run.settings,
            )
            .map_err(CliError::input)?;
            model.linear.preconditioner = run.preconditioner;
            model.linear.reuse = run.factor_reuse;
            // The run's settings with a fixed increment of `--step`.
            let solver = SolverSettings {
                initial_step: args.step,
                max_step: args.step,
                min_step: run.solver.min_step.min(args.step),
                ..run.solver.clone()
            };
            let t_end = model.closing_load() + args.increments as f64 * args.step;
            let rho_max = model.rho(t_end);
            let started = Instant::now();
            let outcome = compact(&mut model, rho_max, &solver, &mut |_, _, _| {})
                .map_err(CliError::input)?;
            let seconds = started.elapsed().as_secs_f64();
            let its = outcome.total_iterations.max(1) as f64;
            let t = &outcome.timings;
            let cutbacks: usize = outcome.steps.iter().map(|s| s.cutbacks).sum();
            let stop = match &outcome.stop {
                Stop::Completed => "completed".to_string(),
                other => other.to_string().replace(',', ";"),
            };
            let pc = match run.preconditioner {
                Preconditioner::Blocks => "blocks",
                Preconditioner::Coupled => "coupled",
            };
            let row = format!(
                "{case},{variant},{},{pc},{},{},{},{},{},{},{},{},{},{cutbacks},{seconds:.2},{:.3},{:.3},{:.3},{:.3},{:.1},{:.4},{:.0},{stop}",
                solver.damping,
                run.factor_reuse,
                model.linear.reuses,
                model.spheres.len(),
                level.name(),
                model.problem.dofs.free(),
                outcome.steps.len(),
                outcome.total_iterations,
                t.evaluations,
                t.factorizations,
                seconds / its,
                t.assembly / its,
                t.factorization / its,
                t.solve / its,
                model.linear.iterations as f64 / model.linear.solves.max(1) as f64,
                seconds / its / model.spheres.len() as f64,
                peak_memory_mib(),
            );
            println!("{row}");
            table.push(row);
        }
    }
    if let Some(path) = &args.out {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| CliError::Failed(format!("{}: {e}", dir.display())))?;
        }
        std::fs::write(path, table.join("\n") + "\n")
            .map_err(|e| CliError::Failed(format!("{}: {e}", path.display())))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(subcommand)]
        cmd: MdemCmd,
    }

    /// The committed solver files read, and reach the run: the damped
    /// Newton file sets what it says and leaves the rest at the library's
    /// defaults (`MdemRun::with_defaults`,
    /// the validation stage's run).
    #[test]
    fn a_solver_file_reaches_the_run_and_the_rest_stays_default() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let file = root.join("fem_models/solvers/damped_newton.toml");
        let Cli {
            cmd: MdemCmd::Compaction(args),
        } = Cli::try_parse_from([
            "mdem",
            "compaction",
            "--material",
            "m.toml",
            "--solver",
            file.to_str().unwrap(),
            "--no-vtu",
            "--out",
            "o",
        ])
        .unwrap()
        else {
            panic!("parsed another command")
        };
        let packing = densify_dem::lattice(
            densify_dem::Lattice::Sc,
            0.19,
            [2, 1, 1],
            BoundaryKind::Walls,
        )
        .unwrap();
        let a = args.to_run(packing.clone()).unwrap();
        let b = MdemRun::with_defaults(
            packing,
            "m.toml".into(),
            Level::Coarse,
            LoadMode::Hydrostatic,
            0.95,
            "o".into(),
        );
        assert_eq!(a.solver.damping, 0.01);
        assert_eq!(
            SolverSettings {
                damping: b.solver.damping,
                ..a.solver.clone()
            },
            b.solver
        );
        assert_eq!(a.settings, b.settings);
        assert_eq!(
            (a.mesh, a.mode, a.rho_max, a.preconditioner, a.factor_reuse),
            (b.mesh, b.mode, b.rho_max, b.preconditioner, b.factor_reuse)
        );
        assert_eq!((a.vtu, a.resume, a.checkpoint), (false, false, true));
    }
}
