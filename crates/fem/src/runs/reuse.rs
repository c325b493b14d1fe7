//! The reuse of a finished MDEM run ([`run_or_reuse`]) by the content hash
//! of its inputs ([`inputs_hash`]), as [`super::cell_batch`] does for the FE
//! cells (docs/design.md §11).
//!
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
//!    regularisations and the solver settings) holds
//!    [`super::resume::MIXED`] in place of the hash
//!    ([`super::resume::resumed_key`]) and is neither reused nor resumed.

use super::hash::{executable_digest, Fnv1a};
use super::mdem::{execute, mode_name, MdemRun, OnEvent};
use super::RunsError;
use densify_dem::packing_file;
use std::path::{Path, PathBuf};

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
pub fn inputs_hash(run: &MdemRun) -> Result<String, RunsError> {
    let mut h = Fnv1a::default();
    let text =
        packing_file::to_text(&run.packing, "start packing").map_err(RunsError::StartPacking)?;
    h.write(text.as_bytes());
    h.write(&std::fs::read(&run.material).map_err(|e| RunsError::io(&run.material, e))?);
    h.write(run.mesh.name().as_bytes());
    h.write(mode_name(run.mode).as_bytes());
    h.write(&run.rho_max.to_le_bytes());
    let json = serde_json::json!({"settings": run.settings, "solver": run.solver});
    h.write(json.to_string().as_bytes());
    Ok(format!("{:016x}", h.0))
}

/// The files a reference run keeps (and a reused run must have).
pub const REFERENCE_FILES: [&str; 5] = [
    "curve.csv",
    "start_packing.csv",
    "run.json",
    "run.log",
    "inputs.hash",
];

/// `inputs.hash`'s line: the [`inputs_hash`] and the executable's digest.
pub(super) fn cache_key(run: &MdemRun) -> Result<String, RunsError> {
    let exe = executable_digest().map_err(RunsError::Executable)?;
    Ok(format!("{} {exe:016x}", inputs_hash(run)?))
}

fn read_json(path: &Path) -> Result<serde_json::Value, RunsError> {
    let text = std::fs::read_to_string(path).map_err(|e| RunsError::io(path, e))?;
    serde_json::from_str(&text).map_err(|source| RunsError::Json {
        path: path.to_path_buf(),
        source,
    })
}

/// The steps of the module docs for `run`: reuse, copy a reference, or
/// compute; the origin and the run's `run.json`. `force` computes anyway.
pub fn run_or_reuse(
    run: &MdemRun,
    force: bool,
    on_event: OnEvent,
) -> Result<(Origin, serde_json::Value), RunsError> {
    let key = cache_key(run)?;
    let hash = key.split(' ').next().expect("a line of two words");
    let run_json = run.out.join("run.json");
    let stored = std::fs::read_to_string(run.out.join("inputs.hash")).ok();
    if !force && run_json.is_file() && stored.as_deref().map(str::trim) == Some(key.as_str()) {
        return Ok((Origin::Cached, read_json(&run_json)?));
    }
    if !force {
        if let Some(reference) = find_reference(&reference_dir(), hash) {
            std::fs::create_dir_all(&run.out).map_err(|e| RunsError::io(&run.out, e))?;
            let _ = std::fs::remove_file(run.out.join("checkpoint.json"));
            for file in REFERENCE_FILES {
                let to = run.out.join(file);
                std::fs::copy(reference.join(file), &to).map_err(|e| RunsError::io(&to, e))?;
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
    use super::super::mdem::{one_sphere_run, RunEvent};
    use super::super::resume::{resumed_key, MIXED};
    use super::*;
    use crate::packing::run::Checkpoint;
    use crate::packing::PackingSettings;
    use densify_dem::LoadMode;
    use densify_mesh::models::Level;

    /// One sphere in a box, run, reused, resumed after a stop from outside
    /// (run.json gone, the checkpoint kept), and forced; a reference run
    /// is found by the inputs' hash alone.
    #[test]
    fn a_run_is_reused_resumed_or_recomputed_by_its_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let run = one_sphere_run(0.56, out.clone());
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
        let mut resuming = false;
        let (origin, resumed) = run_or_reuse(&run, false, &mut |e, _| {
            resuming |= matches!(e, RunEvent::Resuming { .. })
        })
        .unwrap();
        assert_eq!(origin, Origin::Computed);
        assert!(resuming);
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
        let mut mixed = false;
        execute(&other_drag, &mut |e, _| {
            mixed |= matches!(e, RunEvent::Mixed { .. })
        })
        .unwrap();
        assert!(mixed);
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

    /// The inputs' hash of the committed lead seed 4 reference's inputs is
    /// the one in its `inputs.hash` (the hash is byte for byte the one the
    /// references were found by).
    #[test]
    fn the_inputs_hash_is_that_of_the_committed_references() {
        let dir = reference_dir().join("lead_seed4_coarse");
        let packing = packing_file::read(&dir.join("start_packing.csv")).unwrap();
        let run_json = read_json(&dir.join("run.json")).unwrap();
        let material =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../calibration/materials/lead.toml");
        let run = MdemRun::with_defaults(
            packing,
            material,
            Level::Coarse,
            LoadMode::Hydrostatic,
            run_json["rho_max"].as_f64().unwrap(),
            dir.clone(),
        );
        let stored = std::fs::read_to_string(dir.join("inputs.hash")).unwrap();
        assert_eq!(
            stored.split_whitespace().next(),
            Some(inputs_hash(&run).unwrap().as_str())
        );
    }
}
