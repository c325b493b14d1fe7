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
use densify_fem::packing::coupled::{FactorReuse, Preconditioner};
use densify_fem::packing::run::compact;
use densify_fem::packing::{PackingModel, PackingSettings, Passes};
use densify_fem::runs::mdem::{execute, mode_name, MdemRun, RunEvent};
use densify_fem::runs::resume::MIXED;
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
    /// Drag on each sphere, × E R̄ (as for `compaction`). Default: the
    /// compaction's for the start (PackingSettings::for_start: 1e-4 for a
    /// jammed random packing, 0 for a lattice), as are the smoothing, the
    /// trust length and the face memory.
    #[arg(long)]
    drag: Option<f64>,
    /// Slave points per face, as for `compaction`.
    #[arg(long, default_value_t = PackingSettings::default().contact_subdivision)]
    contact_subdivision: usize,
    /// Quadratic onset of the contact penalty, × R̄ (as for `compaction`;
    /// default: the compaction's for the start).
    #[arg(long)]
    smoothing: Option<f64>,
    /// The preconditioners to time, each a row per case (as `compaction`'s
    /// `--preconditioner`).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "coupled")]
    preconditioners: Vec<PreconditionerArg>,
    /// The `--factor-reuse` values to time (auto, off or a threshold),
    /// each a row per case and preconditioner.
    #[arg(long, value_delimiter = ',', default_value = "auto")]
    factor_reuses: Vec<FactorReuse>,
    /// The `--continuation` values to time (0: the translation shift under
    /// GMRES), each a row per case.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    continuations: Vec<f64>,
    /// The `--damping` values to time (0: plain Newton, today's default),
    /// each a row per case.
    #[arg(long, value_delimiter = ',', default_value = "0")]
    dampings: Vec<f64>,
    /// Also write the table to this CSV file.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `--preconditioner`: what the preconditioner of the coupled GMRES
/// factorises (densify_fem::packing::coupled::Preconditioner).
#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum PreconditionerArg {
    /// Each sphere's block (the constant pattern).
    Blocks,
    /// The whole tangent with the contact couplings (a new ordering when
    /// the contact set changes the pattern).
    Coupled,
}

impl PreconditionerArg {
    fn name(self) -> &'static str {
        match self {
            Self::Blocks => "blocks",
            Self::Coupled => "coupled",
        }
    }
}

impl From<PreconditionerArg> for Preconditioner {
    fn from(p: PreconditionerArg) -> Self {
        match p {
            PreconditionerArg::Blocks => Preconditioner::Blocks,
            PreconditionerArg::Coupled => Preconditioner::Coupled,
        }
    }
}

/// `--passes`: the slave surfaces of each sphere pair.
#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum PassesArg {
    /// Both surfaces, ε/2 each (symmetric).
    Both,
    /// The lower-numbered sphere's surface only.
    LowerSlave,
    /// The higher-numbered sphere's surface only.
    HigherSlave,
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
    /// Contact penalty ε = penalty × E / R̄.
    #[arg(long, default_value_t = 100.0)]
    penalty: f64,
    /// Quadratic onset of the contact penalty, × R̄ (densify_fem::packing,
    /// "Sphere–sphere contact"). Default: 1e-3 for a jammed start (random,
    /// or a file with overlaps), 1e-4 for a touching one
    /// (PackingSettings::for_start).
    #[arg(long)]
    smoothing: Option<f64>,
    /// Tangent-only diagonal shift, × E R̄ (densify_fem::packing, "Rigid-body modes").
    #[arg(long, default_value_t = 1e-8)]
    stabilisation: f64,
    /// Trust length of the sphere translations per Newton correction, × R̄
    /// (0: none; densify_fem::packing::coupled, "Translation shift").
    /// Default: 1e-2 for a jammed start or a die compaction, 0 for a touching
    /// start under hydrostatic compaction.
    #[arg(long)]
    trust_length: Option<f64>,
    /// Drag on each sphere relative to the box's affine motion, × E R̄ (0:
    /// none; densify_fem::packing, "Rigid-body modes"): lets a random packing
    /// jam; its reaction shows in curve.csv's max_net_force_ratio. Default:
    /// 1e-4 for a jammed start or a die compaction, 0 for a touching start
    /// under hydrostatic compaction.
    #[arg(long)]
    drag: Option<f64>,
    /// Pseudo-transient continuation length, × R̄ (densify_fem::packing,
    /// "Rigid-body modes"): instead of the translation shift, the tangent
    /// carries ‖R‖/ℓ on each sphere's lumped nodes, in the preconditioner's
    /// factor (0: off).
    #[arg(long)]
    continuation: Option<f64>,
    /// Re-anchorings of the drag per increment, so that it relaxes away (0:
    /// none).
    #[arg(long, default_value_t = 0)]
    drag_relaxations: usize,
    /// Levenberg–Marquardt damping of the Newton corrections: the first
    /// correction of an increment solves (K + μ D_⊥) Δu = −R with μ this
    /// value, later ones adapt μ to how well the last step was predicted
    /// (densify_fem::solve::newton, step 2; D_⊥: the tangent's diagonal
    /// without the sphere translations). Tangent only: the converged states
    /// are Newton's. 0 (the default): off. On the SC 2 × 2 × 2 lattice, 1e-2
    /// took 0.63 × the Newton iterations to ρ 0.9 (docs/notes/packing_solver.md).
    #[arg(long, default_value_t = 0.0)]
    damping: f64,
    /// First load increment (box strain).
    #[arg(long, default_value_t = 0.001)]
    initial_step: f64,
    /// Largest load increment (box strain).
    #[arg(long, default_value_t = 0.004)]
    max_step: f64,
    /// An increment that converged in at most this many Newton iterations
    /// grows the next one by 1.5 (densify_fem::solve::stepping). With 8 the
    /// 15-sphere packing stayed at Δt = 1.5e-3 (10–15 iterations per
    /// increment) and stalled at ρ 0.475; with 15 it grew to 3e-3
    /// (docs/notes/packing_history.md).
    #[arg(long, default_value_t = 15)]
    easy_iterations: usize,
    /// The line search also rejects a step that grows the residual norm by
    /// more than this factor (0: the energy test alone;
    /// densify_fem::solve::newton, step 3).
    #[arg(long, default_value_t = 0.0)]
    line_search_growth: f64,
    /// Slave surfaces of each sphere pair (densify_fem::packing::Passes).
    #[arg(long, value_enum, default_value = "both")]
    passes: PassesArg,
    /// Let every contact point search its master face afresh at each
    /// evaluation, instead of keeping the face of the last converged state
    /// while it projects within 0.02 of that face's edge
    /// (densify_fem::contact::surface::STICK_VIOLATION; the default).
    #[arg(long)]
    no_face_memory: bool,
    /// Within an increment, also keep each contact point's master face of
    /// the previous Newton evaluation
    /// (densify_fem::packing::PackingSettings::latest_face_memory). Default:
    /// true.
    #[arg(long)]
    latest_face_memory: Option<bool>,
    /// Slave points per face: the 7-point rule on k × k sub-triangles
    /// (densify_fem::contact::surface::ContactSurface::subdivided), 1 to 8.
    #[arg(long, default_value_t = PackingSettings::default().contact_subdivision)]
    contact_subdivision: usize,
    /// Newton iterations per increment before a cut-back (a packing's
    /// increments take 10–30).
    #[arg(long, default_value_t = 30)]
    max_iterations: usize,
    /// What the preconditioner of the coupled linear solves factorises.
    #[arg(long, value_enum, default_value_t = PreconditionerArg::Coupled)]
    preconditioner: PreconditionerArg,
    /// Keep the preconditioner's factor for the next Newton correction
    /// while the last linear solve took at most a threshold of GMRES
    /// iterations: auto (the factor's entries per equation over 40), off,
    /// or the threshold (densify_fem::packing::coupled, "Reuse of the
    /// factor").
    #[arg(long, default_value = "auto")]
    factor_reuse: FactorReuse,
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
    for (flag, v) in [
        ("--penalty", Some(args.penalty)),
        ("--smoothing", args.smoothing),
        ("--initial-step", Some(args.initial_step)),
        ("--max-step", Some(args.max_step)),
    ] {
        let Some(v) = v else { continue };
        if !(v > 0.0 && v.is_finite()) {
            return Err(input(flag, v, "must be > 0"));
        }
    }
    if args.max_iterations == 0 {
        return Err(input(
            "--max-iterations",
            args.max_iterations,
            "must be >= 1",
        ));
    }
    for (flag, v) in [
        ("--drag", args.drag),
        ("--trust-length", args.trust_length),
        ("--continuation", args.continuation),
        ("--line-search-growth", Some(args.line_search_growth)),
        ("--damping", Some(args.damping)),
    ] {
        let Some(v) = v else { continue };
        if !(v >= 0.0 && v.is_finite()) {
            return Err(input(flag, v, "must be >= 0"));
        }
    }
    check_subdivision(args.contact_subdivision)?;
    if let (Some(l), Some(_)) = (args.continuation.filter(|l| *l > 0.0), args.trust_length) {
        return Err(input(
            "--continuation",
            l,
            "takes the translation shift's place: leave out --trust-length",
        ));
    }
    if args.initial_step > args.max_step {
        return Err(input(
            "--initial-step",
            args.initial_step,
            "must not exceed --max-step",
        ));
    }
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
    let run = args.to_run(packing);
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
    /// The run these options ask for, from `packing` (the options checked).
    fn to_run(&self, packing: Packing) -> MdemRun {
        let mode = match self.mode {
            ModeArg::Hydrostatic => LoadMode::Hydrostatic,
            ModeArg::Die => LoadMode::Die,
        };
        let start = PackingSettings::for_start(&packing, mode);
        let settings = PackingSettings {
            penalty: self.penalty,
            smoothing: self.smoothing.unwrap_or(start.smoothing),
            stabilisation: self.stabilisation,
            trust_length: self.trust_length.unwrap_or(start.trust_length),
            drag: self.drag.unwrap_or(start.drag),
            drag_relaxations: self.drag_relaxations,
            face_memory: !self.no_face_memory,
            latest_face_memory: self.latest_face_memory.unwrap_or(start.latest_face_memory),
            contact_subdivision: self.contact_subdivision,
            passes: match self.passes {
                PassesArg::Both => Passes::Both,
                PassesArg::LowerSlave => Passes::LowerSlave,
                PassesArg::HigherSlave => Passes::HigherSlave,
            },
            ..PackingSettings::default()
        };
        let settings = match self.continuation {
            Some(l) => settings.continued(l),
            None => settings,
        };
        // Contact patches change their active points at the edges, so Newton
        // takes 6–10 iterations per increment on the coarse mesh: up to 15
        // still lets the increment grow.
        let solver = SolverSettings {
            initial_step: self.initial_step,
            max_step: self.max_step,
            easy_iterations: self.easy_iterations,
            line_search_growth: self.line_search_growth,
            max_iterations: self.max_iterations,
            damping: self.damping,
            ..SolverSettings::default()
        };
        MdemRun {
            packing,
            material: self.material.clone(),
            mesh: self.mesh,
            mode,
            rho_max: self.rho_max,
            settings,
            solver,
            preconditioner: self.preconditioner.into(),
            factor_reuse: self.factor_reuse,
            out: self.out.clone(),
            vtu: !self.no_vtu,
            resume: self.resume,
            checkpoint: !self.no_checkpoint,
            trace: self.newton_trace.clone(),
        }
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

fn bench(args: BenchArgs) -> Result<(), CliError> {
    if !(args.step > 0.0 && args.step < 0.1) {
        return Err(input("--step", args.step, "must lie in (0, 0.1)"));
    }
    if args.increments == 0 {
        return Err(input("--increments", args.increments, "must be >= 1"));
    }
    if let Some(drag) = args.drag.filter(|d| !(*d >= 0.0 && d.is_finite())) {
        return Err(input("--drag", drag, "must be >= 0"));
    }
    check_subdivision(args.contact_subdivision)?;
    let material = Material::read(&args.material).map_err(CliError::input)?;
    let header =
        "case,continuation,damping,preconditioner,factor_reuse,reuses,spheres,mesh,equations,increments,newton_iters,evaluations,factorizations,cutbacks,seconds,\
                  s_per_iter,assembly_s_per_iter,factor_s_per_iter,solve_s_per_iter,\
                  gmres_per_solve,s_per_iter_per_sphere,peak_MiB,stop";
    println!("{header}");
    let mut table = vec![header.to_string()];
    for level in &args.meshes {
        let mesh = models::load(Model::Sphere, &MeshParams::new(COMMITTED_RADIUS, *level))
            .map_err(|e| CliError::Failed(format!("sphere mesh ({}): {e}", level.name())))?;
        let (preconditioners, reuses) = (&args.preconditioners, &args.factor_reuses);
        let (continuations, dampings) = (&args.continuations, &args.dampings);
        let runs = args.cases.iter().flat_map(|c| {
            continuations.iter().flat_map(move |l| {
                dampings.iter().flat_map(move |d| {
                    preconditioners
                        .iter()
                        .flat_map(move |p| reuses.iter().map(move |r| (c, *l, *d, *p, *r)))
                })
            })
        });
        for (case, continuation, damping, pc, reuse) in runs {
            let packing = bench_packing(case, args.radius, args.seed)?;
            let mut model = PackingModel::new(
                &packing,
                &mesh,
                COMMITTED_RADIUS,
                &material,
                LoadMode::Hydrostatic,
                {
                    let start = PackingSettings::for_start(&packing, LoadMode::Hydrostatic);
                    PackingSettings {
                        drag: args.drag.unwrap_or(start.drag),
                        smoothing: args.smoothing.unwrap_or(start.smoothing),
                        contact_subdivision: args.contact_subdivision,
                        ..start
                    }
                    .continued(continuation)
                },
            )
            .map_err(CliError::input)?;
            model.linear.preconditioner = pc.into();
            model.linear.reuse = reuse;
            // The compaction's iteration limits (`compaction`'s defaults).
            let solver = SolverSettings {
                initial_step: args.step,
                max_step: args.step,
                easy_iterations: 15,
                max_iterations: 30,
                damping,
                ..SolverSettings::default()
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
            let row = format!(
                "{case},{continuation},{damping},{},{reuse},{},{},{},{},{},{},{},{},{cutbacks},{seconds:.2},{:.3},{:.3},{:.3},{:.3},{:.1},{:.4},{:.0},{stop}",
                pc.name(),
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

/// `--contact-subdivision`: 1 to 8 (the library's range,
/// `PackingSettings::check`), refused naming the flag.
fn check_subdivision(k: usize) -> Result<(), CliError> {
    if (1..=8).contains(&k) {
        Ok(())
    } else {
        Err(input("--contact-subdivision", k, "must be 1 to 8"))
    }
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

    /// `MdemRun::with_defaults` (the validation stage of `densify
    /// calibrate`) is the run of `densify mdem compaction` with no options:
    /// a reference run made by the command is the stage's run.
    #[test]
    fn the_command_defaults_are_the_library_defaults() {
        let Cli {
            cmd: MdemCmd::Compaction(args),
        } = Cli::try_parse_from(["mdem", "compaction", "--material", "m.toml", "--out", "o"])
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
        let mut a = args.to_run(packing.clone());
        a.vtu = false;
        let b = MdemRun::with_defaults(
            packing,
            "m.toml".into(),
            Level::Coarse,
            LoadMode::Hydrostatic,
            0.95,
            "o".into(),
        );
        assert_eq!(
            serde_json::to_value(a.settings).unwrap(),
            serde_json::to_value(b.settings).unwrap()
        );
        assert_eq!(
            serde_json::to_value(&a.solver).unwrap(),
            serde_json::to_value(&b.solver).unwrap()
        );
        assert_eq!(
            (a.mesh, a.mode, a.rho_max, a.preconditioner, a.factor_reuse),
            (b.mesh, b.mode, b.rho_max, b.preconditioner, b.factor_reuse)
        );
        assert_eq!(
            (a.resume, a.checkpoint, a.trace.is_none()),
            (b.resume, b.checkpoint, true)
        );
    }
}
