//! One MDEM packing compaction into a folder ([`execute`]), shared by
//! `densify mdem compaction` and the validation stage of `densify
//! calibrate`.
//!
//! # Files of a run folder
//! `start_packing.csv` (the start as a packing file), `curve.csv`,
//! `contacts.csv` ([`crate::packing::run`]), `snapshots/` (VTU/PVD, unless
//! `vtu` is off), `run.log`, `checkpoint.json` (after every converged
//! state), `run.json` ([`RunJson`]) when the run ends, and `inputs.hash`
//! (written at the start: the [`super::reuse::inputs_hash`] and the
//! executable's digest, on one line).

use super::resume::{check_identity, resumed_key, run_identity, MIXED};
use super::reuse::cache_key;
use super::RunsError;
use crate::output::{write_json, write_log};
use crate::packing::coupled::{FactorReuse, Preconditioner};
use crate::packing::run::{compact_from, Checkpoint, CurveRow, PackingWriter, CHECKPOINT_FORMAT};
use crate::packing::{PackingModel, PackingSettings};
use crate::solve::path::PathHooks;
use crate::solve::{SolverSettings, Stop};
use densify_dem::{packing_file, LoadMode, Packing};
use densify_law::{fit_power_law, Material, PowerFitRange};
use densify_mesh::models::{self, Level, MeshParams, Model, COMMITTED_RADIUS};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One packing compaction to run: its start, material, mesh, wall motion,
/// the model's and the solver's settings, and where its files go.
#[derive(Clone)]
pub struct MdemRun {
    pub packing: Packing,
    pub material: PathBuf,
    pub mesh: Level,
    pub mode: LoadMode,
    pub rho_max: f64,
    pub settings: PackingSettings,
    pub solver: SolverSettings,
    pub preconditioner: Preconditioner,
    pub factor_reuse: FactorReuse,
    pub out: PathBuf,
    /// Write the VTU series.
    pub vtu: bool,
    /// Continue from `out/checkpoint.json`.
    pub resume: bool,
    /// Write `out/checkpoint.json` after every converged state.
    pub checkpoint: bool,
    /// One line per Newton evaluation into this file.
    pub trace: Option<PathBuf>,
}

/// The solver settings of an MDEM run by default (`densify mdem
/// compaction`'s defaults; the CLI's test
/// `the_command_defaults_are_the_library_defaults` checks that they agree).
pub fn default_solver() -> SolverSettings {
    SolverSettings {
        initial_step: 0.001,
        max_step: 0.004,
        easy_iterations: 15,
        line_search_growth: 0.0,
        max_iterations: 30,
        ..SolverSettings::default()
    }
}

impl MdemRun {
    /// The run of `densify mdem compaction` with its default options, from
    /// `packing`: the settings of [`PackingSettings::for_start`], the
    /// [`default_solver`], the coupled preconditioner with automatic factor
    /// reuse, checkpoints, no VTU series.
    pub fn with_defaults(
        packing: Packing,
        material: PathBuf,
        mesh: Level,
        mode: LoadMode,
        rho_max: f64,
        out: PathBuf,
    ) -> Self {
        let start = PackingSettings::for_start(&packing, mode);
        Self {
            settings: PackingSettings {
                smoothing: start.smoothing,
                trust_length: start.trust_length,
                drag: start.drag,
                latest_face_memory: start.latest_face_memory,
                ..PackingSettings::default()
            },
            packing,
            material,
            mesh,
            mode,
            rho_max,
            solver: default_solver(),
            preconditioner: Preconditioner::Coupled,
            factor_reuse: FactorReuse::Auto,
            out,
            vtu: false,
            resume: false,
            checkpoint: true,
            trace: None,
        }
    }
}

/// The name of a load mode in run files.
pub fn mode_name(mode: LoadMode) -> &'static str {
    if mode == LoadMode::Die {
        "die"
    } else {
        "hydrostatic"
    }
}

/// What `run.json` holds.
#[derive(Debug, Serialize)]
#[allow(non_snake_case)]
pub struct RunJson {
    pub spheres: usize,
    pub nodes: usize,
    pub elements: usize,
    pub equations: usize,
    pub mesh: String,
    pub mode: &'static str,
    pub start_rho: f64,
    pub rho_max: f64,
    pub rho_reached: f64,
    pub states: usize,
    pub stop: String,
    pub completed: bool,
    pub newton_iterations: usize,
    pub gmres_iterations: usize,
    pub coupled_solves: usize,
    /// Symbolic analyses of the coupled tangent (`--preconditioner coupled`).
    pub coupled_analyses: usize,
    /// The most entries a preconditioner factor held.
    pub largest_factor_entries: usize,
    /// `--factor-reuse`.
    pub factor_reuse: FactorReuse,
    /// Newton corrections that kept the held factor.
    pub factor_reuses: usize,
    /// Of those, solves that renewed the factor after all.
    pub factor_refreshes: usize,
    /// Seconds of the renewals (within `timings.solve`).
    pub refresh_seconds: f64,
    pub max_penetration_over_R: f64,
    pub max_net_force_ratio: f64,
    pub max_moment_ratio: f64,
    pub K2: f64,
    pub mean_radius: f64,
    pub timings: crate::solve::Timings,
    pub wall_seconds: f64,
    /// `wall_seconds` plus the wall time of the earlier processes that
    /// computed the states this run resumed from (their checkpoint's
    /// `wall_seconds`): the run's cost from its start over all resumes.
    pub wall_seconds_all_processes: f64,
    /// The packing model's and the solver's settings of the run.
    pub settings: PackingSettings,
    pub solver: SolverSettings,
}

/// What [`execute`] tells as a run goes on.
#[derive(Debug, Clone, Copy)]
pub enum RunEvent<'r> {
    /// A resumed run's earlier states were computed from other inputs (or
    /// before `inputs.hash` existed): `hash_file` holds [`MIXED`] and the
    /// folder is never reused as a run of these inputs.
    Mixed { hash_file: &'r Path },
    /// The model is built: its size.
    Model {
        spheres: usize,
        nodes: usize,
        elements: usize,
        equations: usize,
    },
    /// The run goes on from its checkpoint at load `t` (density `rho`)
    /// after `states` converged states and `wall_seconds` of the earlier
    /// processes.
    Resuming {
        t: f64,
        rho: f64,
        states: usize,
        wall_seconds: f64,
    },
    /// A converged state: its curve row.
    State(&'r CurveRow),
    /// An attempt at the density `rho` failed for `reason`; the path
    /// retries with a smaller increment or stops.
    Rejected { rho: f64, reason: &'r str },
}

/// What sees each [`RunEvent`] with the seconds since the process started
/// the run.
pub type OnEvent<'a> = &'a mut dyn FnMut(RunEvent<'_>, f64);

/// The files of an earlier run that a fresh (not resumed) run removes from
/// its folder before it starts.
pub const STALE_FILES: [&str; 6] = [
    "run.json",
    "checkpoint.json",
    "curve.csv",
    "contacts.csv",
    "run.log",
    "inputs.hash",
];

/// Run `run` into `run.out`, writing the files of the module docs, and
/// return its `run.json`. A run that stops before `rho_max` returns its
/// `run.json` too (`completed` false, `stop` says why): the caller decides
/// whether that is an error.
///
/// 1. Read the material (K2 of the scaled force from Eq. 2) and the sphere
///    mesh; build the model; unless resuming, remove an earlier run's
///    files ([`STALE_FILES`]); write `start_packing.csv` and `inputs.hash`.
/// 2. With `resume`, read the checkpoint and refuse one of another run
///    ([`check_identity`]).
/// 3. Follow the compaction path, rewriting the files and the checkpoint
///    after every converged state, and telling `on_event` of every
///    converged state and of every rejected attempt as it fails.
/// 4. Write `run.log`'s stop line and `run.json`.
pub fn execute(run: &MdemRun, on_event: OnEvent) -> Result<RunJson, RunsError> {
    let started = Instant::now();
    let material = Material::read(&run.material)?;
    let k2 = fit_power_law(&material, PowerFitRange::default())?.k2;
    let mesh = models::load(Model::Sphere, &MeshParams::new(COMMITTED_RADIUS, run.mesh)).map_err(
        |source| RunsError::Mesh {
            level: run.mesh.name(),
            source,
        },
    )?;
    let mut model = PackingModel::new(
        &run.packing,
        &mesh,
        COMMITTED_RADIUS,
        &material,
        run.mode,
        run.settings,
    )?;
    model.linear.preconditioner = run.preconditioner;
    model.linear.reuse = run.factor_reuse;
    std::fs::create_dir_all(&run.out).map_err(|e| RunsError::io(&run.out, e))?;
    if let Some(path) = &run.trace {
        let trace = |source| RunsError::Trace {
            path: path.clone(),
            source,
        };
        let file = std::fs::File::create(path).map_err(trace)?;
        model
            .trace_to(Box::new(std::io::BufWriter::new(file)))
            .map_err(trace)?;
    }
    if !run.resume {
        // A fresh start: no file of an earlier run in the folder may pass
        // for this one's (a cached run.json beside this run's hash, an old
        // checkpoint that a later resume would continue).
        for file in STALE_FILES {
            let path = run.out.join(file);
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(RunsError::io(path, e))
                }
                _ => {}
            }
        }
    }
    packing_file::write(&run.out.join("start_packing.csv"), &run.packing)
        .map_err(RunsError::StartPackingFile)?;
    let hash_file = run.out.join("inputs.hash");
    let mut key = cache_key(run)?;
    if run.resume {
        let stored = std::fs::read_to_string(&hash_file).ok();
        key = resumed_key(stored.as_deref(), &key);
        if key.starts_with(MIXED) {
            on_event(
                RunEvent::Mixed {
                    hash_file: &hash_file,
                },
                started.elapsed().as_secs_f64(),
            );
        }
    }
    std::fs::write(&hash_file, key + "\n").map_err(|e| RunsError::io(&hash_file, e))?;
    let p = &model.problem;
    on_event(
        RunEvent::Model {
            spheres: model.spheres.len(),
            nodes: p.nodes.len(),
            elements: p.elements.len(),
            equations: p.dofs.free(),
        },
        started.elapsed().as_secs_f64(),
    );
    let identity = run_identity(
        &run.out,
        &run.material,
        run.mesh,
        run.mode,
        model.settings(),
    )?;
    let checkpoint_path = run.out.join("checkpoint.json");
    let mut writer = PackingWriter::new(&run.out, &model, k2, run.vtu)?;
    let mut log = Vec::new();
    let mut wall_before = 0.0;
    let resume = if run.resume {
        let c = Checkpoint::read(&checkpoint_path).map_err(RunsError::Checkpoint)?;
        check_identity(&checkpoint_path, &c.model, &identity)?;
        on_event(
            RunEvent::Resuming {
                t: c.path.t,
                rho: model.rho(c.path.t),
                states: c.written.rows.len(),
                wall_seconds: c.wall_seconds,
            },
            started.elapsed().as_secs_f64(),
        );
        writer.resume(c.written);
        log = c.log;
        wall_before = c.wall_seconds;
        Some(c.path)
    } else {
        None
    };
    // The observer writes the files, the checkpointer the checkpoint after
    // them; both see the writer and the log. The observer and the
    // rejection hook both tell `on_event`.
    let files = std::cell::RefCell::new((writer, log, None::<RunsError>));
    let on_event = std::cell::RefCell::new(on_event);
    let mut rejected = |m: &PackingModel, t: f64, reason: &str| {
        let rho = m.rho(t);
        (on_event.borrow_mut())(
            RunEvent::Rejected { rho, reason },
            started.elapsed().as_secs_f64(),
        );
    };
    let mut checkpointer = |r: &crate::solve::path::Resume| {
        let mut f = files.borrow_mut();
        let (writer, log, error) = &mut *f;
        let c = Checkpoint {
            format: CHECKPOINT_FORMAT,
            model: identity.clone(),
            path: r.clone(),
            written: writer.written(),
            log: log.clone(),
            wall_seconds: wall_before + started.elapsed().as_secs_f64(),
        };
        if let Err(e) = c.write(&checkpoint_path) {
            error.get_or_insert(e.into());
        }
    };
    let outcome = compact_from(
        &mut model,
        run.rho_max,
        &run.solver,
        &mut |r, step, state| {
            let mut f = files.borrow_mut();
            let (writer, log, error) = &mut *f;
            if let Err(e) = writer.push(r, step, state) {
                error.get_or_insert(e.into());
            }
            // run.log too, so that a run stopped from outside keeps its log.
            log.push(r.clone());
            if let Err(e) = write_log(&run.out, log, "running") {
                error.get_or_insert(e.into());
            }
            (on_event.borrow_mut())(
                RunEvent::State(writer.rows.last().expect("just pushed")),
                started.elapsed().as_secs_f64(),
            );
        },
        resume,
        PathHooks {
            checkpoint: run.checkpoint.then_some(&mut checkpointer as &mut _),
            rejected: Some(&mut rejected),
        },
    )?;
    let (writer, log, error) = files.into_inner();
    if let Some(e) = error {
        return Err(e);
    }
    let stop = match &outcome.stop {
        Stop::Completed => "completed".to_string(),
        other => other.to_string(),
    };
    write_log(&run.out, &log, &stop)?;
    let rows = &writer.rows;
    let fold = |f: &dyn Fn(&CurveRow) -> f64| rows.iter().map(f).fold(0.0, f64::max);
    let rho0 = run.packing.density();
    let wall = started.elapsed().as_secs_f64();
    let summary = RunJson {
        spheres: model.spheres.len(),
        nodes: model.problem.nodes.len(),
        elements: model.problem.elements.len(),
        equations: model.problem.dofs.free(),
        mesh: run.mesh.name().to_string(),
        mode: mode_name(run.mode),
        start_rho: rho0,
        rho_max: run.rho_max,
        rho_reached: rows.last().map_or(rho0, |r| r.rho),
        states: rows.len(),
        stop,
        completed: matches!(outcome.stop, Stop::Completed),
        newton_iterations: outcome.total_iterations,
        gmres_iterations: model.linear.iterations,
        coupled_solves: model.linear.solves,
        coupled_analyses: model.linear.analyses,
        largest_factor_entries: model.linear.largest_factor,
        factor_reuse: model.linear.reuse,
        factor_reuses: model.linear.reuses,
        factor_refreshes: model.linear.refreshes,
        refresh_seconds: model.linear.refresh_seconds,
        max_penetration_over_R: fold(&|r| r.max_penetration),
        max_net_force_ratio: fold(&|r| r.max_net_force_ratio),
        max_moment_ratio: fold(&|r| r.max_moment_ratio),
        K2: k2,
        mean_radius: model.mean_radius,
        timings: outcome.timings,
        wall_seconds: wall,
        wall_seconds_all_processes: wall_before + wall,
        settings: *model.settings(),
        solver: run.solver.clone(),
    };
    write_json(&run.out.join("run.json"), &summary)?;
    Ok(summary)
}

/// The tests' run: one lead sphere of radius 0.19 in a box of walls
/// (touching them), hydrostatic to `rho_max` on the coarse mesh with the
/// defaults, into `out`.
#[cfg(test)]
pub(crate) fn one_sphere_run(rho_max: f64, out: PathBuf) -> MdemRun {
    let material =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../calibration/materials/lead.toml");
    let packing = densify_dem::lattice(
        densify_dem::Lattice::Sc,
        0.19,
        [1, 1, 1],
        densify_dem::BoundaryKind::Walls,
    )
    .unwrap();
    MdemRun::with_defaults(
        packing,
        material,
        Level::Coarse,
        LoadMode::Hydrostatic,
        rho_max,
        out,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ρ_max below the start is refused as bad input naming the value,
    /// after the model's size is told; the folder keeps no `run.json`.
    #[test]
    fn a_run_below_its_start_is_refused_after_the_model_is_told() {
        let dir = tempfile::tempdir().unwrap();
        let run = one_sphere_run(0.3, dir.path().join("run"));
        let mut events = Vec::new();
        let e = execute(&run, &mut |e, _| events.push(format!("{e:?}"))).unwrap_err();
        assert!(
            e.is_input() && e.to_string().contains("rho_max = 0.3"),
            "{e}"
        );
        assert!(
            events.len() == 1 && events[0].starts_with("Model { spheres: 1,"),
            "{events:?}"
        );
        assert!(dir.path().join("run/inputs.hash").is_file());
        assert!(!dir.path().join("run/run.json").exists());
        assert_eq!(mode_name(LoadMode::Die), "die");
    }
}
