//! One MDEM packing compaction into a folder ([`execute`]), shared by
//! `densify mdem compaction` and the validation stage of `densify
//! calibrate`; and the reuse of a finished run ([`run_or_reuse`]) by the
//! content hash of its inputs, as [`crate::fe_batch`] does for the FE cells.
//!
//! # Files of a run folder
//! `start_packing.csv` (the start as a packing file), `curve.csv`,
//! `contacts.csv` ([`densify_fem::packing::run`]), `snapshots/` (VTU/PVD,
//! unless `vtu` is off), `run.log`, `checkpoint.json` (after every
//! converged state), `run.json` ([`RunJson`]) when the run ends, and
//! `inputs.hash` (written at the start: the [`inputs_hash`] and the
//! executable's digest, on one line).
//!
//! # Reuse (docs/design.md §11)
//! 1. The inputs' hash [`inputs_hash`]: FNV-1a of the start packing file's
//!    text, the material file's text, the mesh level, the load mode, ρ_max
//!    and the packing and solver settings (as JSON).
//! 2. A run folder whose `inputs.hash` holds this hash and the densify
//!    executable's digest, and whose `run.json` exists, is reused
//!    (`cached`): this build computed it, or resumed it to its end, from
//!    the same inputs (a resume may cross builds, §10).
//! 3. Otherwise a reference run of `data/mdem/` whose `inputs.hash` starts
//!    with the inputs' hash is copied in (`reference`): a committed run of
//!    these inputs, by the build its `run.json` names, kept because a
//!    15-sphere run takes hours (docs/design.md §11 lists them and the
//!    command that made each).
//! 4. Otherwise the run is computed (`computed`); a folder with a
//!    `checkpoint.json` and the inputs' hash in `inputs.hash` but no
//!    `run.json` (a run stopped from outside) is resumed from its
//!    checkpoint instead of started afresh. A folder resumed with other
//!    inputs than its earlier states' (a resume may change the
//!    regularisations and the solver settings) holds [`MIXED`] in place of
//!    the hash ([`resumed_key`]) and is neither reused nor resumed.

use crate::CliError;
use densify_dem::{packing_file, LoadMode, Packing};
use densify_fem::output::{write_json, write_log};
use densify_fem::packing::coupled::{FactorReuse, Preconditioner};
use densify_fem::packing::run::{
    compact_from, Checkpoint, CurveRow, PackingWriter, CHECKPOINT_FORMAT,
};
use densify_fem::packing::{PackingModel, PackingSettings};
use densify_fem::solve::path::PathHooks;
use densify_fem::solve::{SolverSettings, Stop};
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
/// compaction`'s defaults; a test there checks that they agree).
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
#[derive(Serialize)]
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
    pub timings: densify_fem::solve::Timings,
    pub wall_seconds: f64,
    /// `wall_seconds` plus the wall time of the earlier processes that
    /// computed the states this run resumed from (their checkpoint's
    /// `wall_seconds`): the run's cost from its start over all resumes.
    pub wall_seconds_all_processes: f64,
    /// The packing model's and the solver's settings of the run.
    pub settings: PackingSettings,
    pub solver: SolverSettings,
}

fn failed(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::Failed(format!("{}: {e}", path.display()))
}

/// What a resumed run must share with the run of its checkpoint
/// (`Checkpoint::model`): the start packing file's and the material file's
/// text, the mesh level, the load mode and the packing settings.
pub fn run_identity(
    out: &Path,
    material: &Path,
    mesh: Level,
    mode: LoadMode,
    settings: &PackingSettings,
) -> Result<serde_json::Value, CliError> {
    let read = |path: &Path| std::fs::read_to_string(path).map_err(|e| failed(path, e));
    Ok(serde_json::json!({
        "start_packing": read(&out.join("start_packing.csv"))?,
        "material": read(material)?,
        "mesh": mesh.name(),
        "mode": mode_name(mode),
        "settings": settings,
    }))
}

/// The packing settings a resume may change: the regularisations that hold
/// the spheres' rigid-body modes while Newton converges (the drag and its
/// relaxations, the translation shift, the continuation, the tangent's
/// stabilisation), whose
/// effect on a result is what a resume with other values measures
/// (docs/design.md §10, "Checkpoints and resume").
pub const RESUMABLE_SETTINGS: [&str; 5] = [
    "drag",
    "drag_relaxations",
    "trust_length",
    "continuation",
    "stabilisation",
];

/// A checkpoint resumes only the run it was written by: the first field of
/// [`run_identity`] that differs is refused, naming the file (and, for the
/// packing settings, the setting), except the [`RESUMABLE_SETTINGS`].
pub fn check_identity(
    path: &Path,
    saved: &serde_json::Value,
    now: &serde_json::Value,
) -> Result<(), CliError> {
    let refuse = |field: &str| {
        CliError::Input(format!(
            "--resume: {}: field model.{field} differs from this run's (resume with the start, material, mesh, mode and contact options of the checkpoint's run)",
            path.display()
        ))
    };
    for field in ["start_packing", "material", "mesh", "mode"] {
        if saved.get(field) != now.get(field) {
            return Err(refuse(field));
        }
    }
    let settings = |v: &serde_json::Value| -> Option<serde_json::Map<String, serde_json::Value>> {
        let mut m = v.get("settings")?.as_object()?.clone();
        m.retain(|k, _| !RESUMABLE_SETTINGS.contains(&k.as_str()));
        Some(m)
    };
    match (settings(saved), settings(now)) {
        (Some(a), Some(b)) => {
            if let Some(k) = a.keys().chain(b.keys()).find(|k| a.get(*k) != b.get(*k)) {
                return Err(refuse(&format!("settings.{k}")));
            }
            Ok(())
        }
        _ => Err(refuse("settings")),
    }
}

/// What [`execute`] shows as a run goes on.
#[derive(Debug, Clone, Copy)]
pub enum RunEvent<'r> {
    /// A converged state: its curve row.
    State(&'r CurveRow),
    /// An attempt at the density `rho` failed for `reason`; the path
    /// retries with a smaller increment or stops.
    Rejected { rho: f64, reason: &'r str },
}

/// What sees each [`RunEvent`] with the seconds since the process started
/// the run.
pub type OnEvent<'a> = &'a mut dyn FnMut(RunEvent<'_>, f64);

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
pub fn execute(run: &MdemRun, on_event: OnEvent) -> Result<RunJson, CliError> {
    let started = Instant::now();
    let material = Material::read(&run.material).map_err(CliError::input)?;
    let k2 = fit_power_law(&material, PowerFitRange::default())
        .map_err(CliError::input)?
        .k2;
    let mesh = models::load(Model::Sphere, &MeshParams::new(COMMITTED_RADIUS, run.mesh))
        .map_err(|e| CliError::Failed(format!("sphere mesh ({}): {e}", run.mesh.name())))?;
    let mut model = PackingModel::new(
        &run.packing,
        &mesh,
        COMMITTED_RADIUS,
        &material,
        run.mode,
        run.settings,
    )
    .map_err(CliError::input)?;
    model.linear.preconditioner = run.preconditioner;
    model.linear.reuse = run.factor_reuse;
    std::fs::create_dir_all(&run.out).map_err(|e| failed(&run.out, e))?;
    if let Some(path) = &run.trace {
        let file = std::fs::File::create(path)
            .map_err(|e| CliError::Failed(format!("--newton-trace {}: {e}", path.display())))?;
        model
            .trace_to(Box::new(std::io::BufWriter::new(file)))
            .map_err(|e| CliError::Failed(format!("--newton-trace {}: {e}", path.display())))?;
    }
    if !run.resume {
        // A fresh start: no file of an earlier run in the folder may pass
        // for this one's (a cached run.json beside this run's hash, an old
        // checkpoint that a later resume would continue).
        for file in STALE_FILES {
            let path = run.out.join(file);
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(failed(&path, e)),
                _ => {}
            }
        }
    }
    packing_file::write(&run.out.join("start_packing.csv"), &run.packing)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let hash_file = run.out.join("inputs.hash");
    let mut key = cache_key(run)?;
    if run.resume {
        let stored = std::fs::read_to_string(&hash_file).ok();
        key = resumed_key(stored.as_deref(), &key);
        if key.starts_with(MIXED) {
            eprintln!(
                "{}: the states before this resume were computed from other inputs (or before inputs.hash existed); the folder is marked {MIXED:?} and is never reused as a run of these inputs",
                hash_file.display()
            );
        }
    }
    std::fs::write(&hash_file, key + "\n").map_err(|e| failed(&hash_file, e))?;
    let p = &model.problem;
    eprintln!(
        "{} spheres, {} nodes, {} TET10, {} equations ({} mesh), {} to rho = {}",
        model.spheres.len(),
        p.nodes.len(),
        p.elements.len(),
        p.dofs.free(),
        run.mesh.name(),
        mode_name(run.mode),
        run.rho_max
    );
    let identity = run_identity(
        &run.out,
        &run.material,
        run.mesh,
        run.mode,
        model.settings(),
    )?;
    let checkpoint_path = run.out.join("checkpoint.json");
    let mut writer = PackingWriter::new(&run.out, &model, k2, run.vtu)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let mut log = Vec::new();
    let mut wall_before = 0.0;
    let resume = if run.resume {
        let c = Checkpoint::read(&checkpoint_path).map_err(CliError::Input)?;
        check_identity(&checkpoint_path, &c.model, &identity)?;
        eprintln!(
            "resuming at t = {:.6} (rho {:.4}) after {} states and {:.0} s",
            c.path.t,
            model.rho(c.path.t),
            c.written.rows.len(),
            c.wall_seconds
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
    let files = std::cell::RefCell::new((writer, log, None::<String>));
    let on_event = std::cell::RefCell::new(on_event);
    let mut rejected = |m: &PackingModel, t: f64, reason: &str| {
        let rho = m.rho(t);
        (on_event.borrow_mut())(
            RunEvent::Rejected { rho, reason },
            started.elapsed().as_secs_f64(),
        );
    };
    let mut checkpointer = |r: &densify_fem::solve::path::Resume| {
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
            error.get_or_insert(e.to_string());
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
                error.get_or_insert(e.to_string());
            }
            // run.log too, so that a run stopped from outside keeps its log.
            log.push(r.clone());
            if let Err(e) = write_log(&run.out, log, "running") {
                error.get_or_insert(e.to_string());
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
    )
    .map_err(CliError::input)?;
    let (writer, log, error) = files.into_inner();
    if let Some(e) = error {
        return Err(CliError::Failed(e));
    }
    let stop = match &outcome.stop {
        Stop::Completed => "completed".to_string(),
        other => other.to_string(),
    };
    write_log(&run.out, &log, &stop).map_err(|e| CliError::Failed(e.to_string()))?;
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
    write_json(&run.out.join("run.json"), &summary).map_err(|e| CliError::Failed(e.to_string()))?;
    Ok(summary)
}

/// How [`run_or_reuse`] came by a run's files.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// Computed by this process.
    Computed,
    /// This build's earlier run of the same inputs, in the run's folder.
    Cached,
    /// The committed reference run of this folder (under `data/mdem/`).
    Reference(PathBuf),
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Origin::Computed => f.write_str("computed"),
            Origin::Cached => f.write_str("cached"),
            Origin::Reference(p) => write!(f, "reference {}", p.display()),
        }
    }
}

/// The reference runs' folder: `data/mdem` of the repository (the working
/// directory's, else the source tree's).
pub fn reference_dir() -> PathBuf {
    let here = PathBuf::from("data/mdem");
    if here.is_dir() {
        here
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mdem")
    }
}

/// Step 1 of the module docs: FNV-1a of the run's inputs, as hex.
pub fn inputs_hash(run: &MdemRun) -> Result<String, CliError> {
    let mut h = crate::fe_batch::Fnv1a::default();
    let text = packing_file::to_text(&run.packing, "start packing")
        .map_err(|e| CliError::Input(e.to_string()))?;
    h.write(text.as_bytes());
    h.write(&std::fs::read(&run.material).map_err(|e| failed(&run.material, e))?);
    h.write(run.mesh.name().as_bytes());
    h.write(mode_name(run.mode).as_bytes());
    h.write(&run.rho_max.to_le_bytes());
    let json = serde_json::json!({"settings": run.settings, "solver": run.solver});
    h.write(json.to_string().as_bytes());
    Ok(format!("{:016x}", h.0))
}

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

/// The files a reference run keeps (and a reused run must have).
pub const REFERENCE_FILES: [&str; 5] = [
    "curve.csv",
    "start_packing.csv",
    "run.json",
    "run.log",
    "inputs.hash",
];

/// `inputs.hash`'s line: the [`inputs_hash`] and the executable's digest.
fn cache_key(run: &MdemRun) -> Result<String, CliError> {
    let exe = crate::fe_batch::executable_digest().map_err(CliError::Failed)?;
    Ok(format!("{} {exe:016x}", inputs_hash(run)?))
}

/// The first word of a resumed run's `inputs.hash` when its states were
/// not all computed from one set of inputs; no [`inputs_hash`] equals it.
pub const MIXED: &str = "mixed";

/// `inputs.hash`'s line for a run resumed from a folder whose
/// `inputs.hash` held `stored`: `key` when the earlier states were computed
/// from the same inputs (the stored hash is `key`'s), else [`MIXED`] in
/// place of the hash. A resume may change the regularisations
/// ([`RESUMABLE_SETTINGS`]) and the solver settings, which the hash covers;
/// the folder's states then mix two sets of inputs, and neither the cache
/// nor a later resume may take it for a run of either.
pub fn resumed_key(stored: Option<&str>, key: &str) -> String {
    let hash = |line: &str| line.split_whitespace().next().map(str::to_owned);
    match stored.and_then(hash) {
        Some(h) if Some(h.as_str()) == key.split_whitespace().next() => key.to_owned(),
        _ => match key.split_once(' ') {
            Some((_, exe)) => format!("{MIXED} {exe}"),
            None => MIXED.to_owned(),
        },
    }
}

/// The steps of the module docs for `run`: reuse, copy a reference, or
/// compute. `force` computes anyway.
pub fn run_or_reuse(
    run: &MdemRun,
    force: bool,
    on_event: OnEvent,
) -> Result<(Origin, serde_json::Value), CliError> {
    let key = cache_key(run)?;
    let hash = key.split(' ').next().expect("a line of two words");
    let run_json = run.out.join("run.json");
    let read_json = |p: &Path| -> Result<serde_json::Value, CliError> {
        let text = std::fs::read_to_string(p).map_err(|e| failed(p, e))?;
        serde_json::from_str(&text).map_err(|e| failed(p, e))
    };
    let stored = std::fs::read_to_string(run.out.join("inputs.hash")).ok();
    if !force && run_json.is_file() && stored.as_deref().map(str::trim) == Some(key.as_str()) {
        return Ok((Origin::Cached, read_json(&run_json)?));
    }
    if !force {
        if let Some(reference) = find_reference(&reference_dir(), hash) {
            std::fs::create_dir_all(&run.out).map_err(|e| failed(&run.out, e))?;
            let _ = std::fs::remove_file(run.out.join("checkpoint.json"));
            for file in REFERENCE_FILES {
                let to = run.out.join(file);
                std::fs::copy(reference.join(file), &to).map_err(|e| failed(&to, e))?;
            }
            return Ok((Origin::Reference(reference), read_json(&run_json)?));
        }
    }
    let stopped = !force
        && !run_json.is_file()
        && run.out.join("checkpoint.json").is_file()
        && stored
            .as_deref()
            .is_some_and(|h| h.split_whitespace().next() == Some(hash));
    let summary = if stopped {
        let resumed = MdemRun {
            resume: true,
            ..run.clone()
        };
        execute(&resumed, on_event)?
    } else {
        execute(run, on_event)?
    };
    Ok((
        Origin::Computed,
        serde_json::to_value(summary).expect("plain data serialises"),
    ))
}

/// The folder under `dir` whose `inputs.hash` starts with `hash` and which
/// holds every [`REFERENCE_FILES`] (the first in name order).
pub fn find_reference(dir: &Path, hash: &str) -> Option<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    dirs.into_iter().find(|d| {
        std::fs::read_to_string(d.join("inputs.hash"))
            .is_ok_and(|h| h.split_whitespace().next() == Some(hash))
            && REFERENCE_FILES.iter().all(|f| d.join(f).is_file())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity(settings: PackingSettings) -> serde_json::Value {
        serde_json::json!({
            "start_packing": "# packing",
            "material": "name = \"lead\"",
            "mesh": "coarse",
            "mode": "hydrostatic",
            "settings": settings,
        })
    }

    /// A resume may change the regularisations, not the contact model or
    /// anything else of the run; the refusal names the file and the field.
    #[test]
    fn a_resume_may_change_the_regularisations_only() {
        let path = std::path::Path::new("run/checkpoint.json");
        let base = PackingSettings::default();
        let saved = identity(base);
        let regularised = PackingSettings {
            drag: base.drag + 1e-4,
            drag_relaxations: base.drag_relaxations + 2,
            trust_length: base.trust_length + 1e-2,
            stabilisation: 2.0 * base.stabilisation,
            ..base
        };
        assert!(check_identity(path, &saved, &identity(regularised)).is_ok());
        let continued = PackingSettings {
            continuation: 1e-2,
            ..base
        };
        assert!(check_identity(path, &saved, &identity(continued)).is_ok());
        let stiffer = PackingSettings {
            penalty: 2.0 * base.penalty,
            ..base
        };
        let e = check_identity(path, &saved, &identity(stiffer))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("run/checkpoint.json") && e.contains("model.settings.penalty"),
            "{e}"
        );
        let mut other_mesh = identity(base);
        other_mesh["mesh"] = "default".into();
        let e = check_identity(path, &saved, &other_mesh)
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.mesh"), "{e}");
    }

    /// One sphere in a box, run, reused, resumed after a stop from outside
    /// (run.json gone, the checkpoint kept), and forced; a reference run
    /// is found by the inputs' hash alone.
    #[test]
    fn a_run_is_reused_resumed_or_recomputed_by_its_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let material = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../calibration/materials/lead.toml");
        let packing = densify_dem::lattice(
            densify_dem::Lattice::Sc,
            0.19,
            [1, 1, 1],
            densify_dem::BoundaryKind::Walls,
        )
        .unwrap();
        let out = dir.path().join("run");
        let run = MdemRun::with_defaults(
            packing,
            material,
            Level::Coarse,
            LoadMode::Hydrostatic,
            0.56,
            out.clone(),
        );
        let mut states = 0;
        let (origin, first) = run_or_reuse(&run, false, &mut |e, _| {
            if let RunEvent::State(_) = e {
                states += 1
            }
        })
        .unwrap();
        assert_eq!(origin, Origin::Computed);
        assert!(
            first["completed"].as_bool().unwrap() && states >= 2,
            "{first}"
        );
        let curve = std::fs::read_to_string(out.join("curve.csv")).unwrap();
        let (origin, again) = run_or_reuse(&run, false, &mut |_, _| panic!("reused")).unwrap();
        assert_eq!((origin, &again), (Origin::Cached, &first));
        // A stop from outside: the checkpoint of the last state, no run.json.
        std::fs::remove_file(out.join("run.json")).unwrap();
        let (origin, resumed) = run_or_reuse(&run, false, &mut |_, _| {}).unwrap();
        assert_eq!(origin, Origin::Computed);
        let all = resumed["wall_seconds_all_processes"].as_f64().unwrap();
        assert!(all > resumed["wall_seconds"].as_f64().unwrap(), "{resumed}");
        assert_eq!(resumed["states"], first["states"]);
        assert_eq!(
            std::fs::read_to_string(out.join("curve.csv")).unwrap(),
            curve
        );
        let hash_before = inputs_hash(&run).unwrap();
        // A resume with another drag mixes two sets of inputs: the folder
        // is marked and then neither reused nor resumed for either.
        std::fs::remove_file(out.join("run.json")).unwrap();
        let other_drag = MdemRun {
            resume: true,
            settings: PackingSettings {
                drag: run.settings.drag + 1e-4,
                ..run.settings
            },
            ..run.clone()
        };
        execute(&other_drag, &mut |_, _| {}).unwrap();
        let line = std::fs::read_to_string(out.join("inputs.hash")).unwrap();
        assert!(line.starts_with(&format!("{MIXED} ")), "{line}");
        // Not resumed (run.json gone), not cached: computed afresh, after
        // which the folder is a run of these inputs again.
        std::fs::remove_file(out.join("run.json")).unwrap();
        let (origin, fresh) = run_or_reuse(&run, false, &mut |_, _| {}).unwrap();
        assert_eq!(origin, Origin::Computed);
        assert_eq!(fresh["wall_seconds_all_processes"], fresh["wall_seconds"]);
        let line = std::fs::read_to_string(out.join("inputs.hash")).unwrap();
        assert!(line.starts_with(&hash_before), "{line}");
        assert_eq!(resumed_key(Some(&line), line.trim()), line.trim());
        assert!(resumed_key(None, line.trim()).starts_with(MIXED));
        let (origin, forced) = run_or_reuse(&run, true, &mut |_, _| {}).unwrap();
        assert_eq!(origin, Origin::Computed);
        assert_eq!(forced["wall_seconds_all_processes"], forced["wall_seconds"]);
        // A reference: the five files, found by the inputs' hash whatever
        // build made it.
        let refs = dir.path().join("refs");
        let hash = inputs_hash(&run).unwrap();
        for (name, line) in [
            ("a_other", "0123456789abcdef x".to_string()),
            ("b_this", format!("{hash} another-build")),
        ] {
            std::fs::create_dir_all(refs.join(name)).unwrap();
            for f in REFERENCE_FILES {
                std::fs::copy(out.join(f), refs.join(name).join(f)).unwrap();
            }
            std::fs::write(refs.join(name).join("inputs.hash"), line).unwrap();
        }
        assert_eq!(find_reference(&refs, &hash), Some(refs.join("b_this")));
        std::fs::remove_file(refs.join("b_this/run.log")).unwrap();
        assert_eq!(
            find_reference(&refs, &hash),
            None,
            "a reference needs all its files"
        );
        // A fresh run of other inputs into the completed folder that dies
        // at its first state leaves no file of the earlier run behind to
        // pass for its own: no run.json beside its hash, no checkpoint of
        // the earlier run; the next call computes.
        let other = MdemRun {
            rho_max: 0.57,
            ..run.clone()
        };
        let died = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            execute(&other, &mut |e, _| {
                if let RunEvent::State(_) = e {
                    panic!("killed at the first state")
                }
            })
        }));
        assert!(died.is_err());
        assert!(!out.join("run.json").exists());
        let line = std::fs::read_to_string(out.join("inputs.hash")).unwrap();
        assert!(line.starts_with(&inputs_hash(&other).unwrap()), "{line}");
        if out.join("checkpoint.json").exists() {
            // Written for the dying run's first state, not the earlier run's.
            let c = Checkpoint::read(&out.join("checkpoint.json")).unwrap();
            assert_eq!(c.written.rows.len(), 1);
        }
    }
}
