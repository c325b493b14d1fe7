//! A batch of FE unit-cell runs in parallel ([`run_batch`]), each reused
//! when the content hash of its inputs (model, material and mesh files,
//! radius, and the densify executable itself, so that a rebuilt solver
//! reruns) equals the one stored beside its outputs in `inputs.hash`. Used
//! by `densify calibrate` and `densify fit family`.

use super::hash::{executable_digest, Fnv1a};
use super::RunsError;
use crate::run::{run as run_cell, RunOptions};
use crate::unit_cell::UnitCell;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One unit-cell run to do.
#[derive(Debug, Clone)]
pub struct FeJob {
    /// Name in progress lines and errors.
    pub label: String,
    pub model: PathBuf,
    pub material: PathBuf,
    /// Mesh replacing the model's (`None`: the model's own).
    pub mesh: Option<PathBuf>,
    /// Radius the cell is scaled to (`None`: the model's).
    pub radius: Option<f64>,
    /// Output directory (curve.csv, run.json, ...).
    pub dir: PathBuf,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct FeOutcome {
    pub dir: PathBuf,
    pub reused: bool,
    pub wall_time_s: f64,
    /// The run's `run.json`.
    pub summary: serde_json::Value,
}

/// What [`run_batch`] tells of a job as it goes on.
#[derive(Debug, Clone, Copy)]
pub enum CellEvent<'r> {
    /// Its earlier run has its inputs: reused.
    Reused,
    /// A converged point of the run at `h/R` = `x`, density `rho`.
    Point { x: f64, rho: f64 },
    /// The run stopped before its end at `h_over_r` for `reason` (its
    /// files are written; the batch goes on).
    StoppedEarly { h_over_r: f64, reason: &'r str },
    /// The job is done.
    Finished,
}

/// What sees each [`CellEvent`] of each job, from the batch's threads.
pub type OnCellEvent<'a> = &'a (dyn Fn(&FeJob, CellEvent<'_>) + Sync);

/// Run `jobs` on `threads` threads (results in job order); `force` disables reuse.
pub fn run_batch(
    jobs: &[FeJob],
    threads: usize,
    force: bool,
    on_event: OnCellEvent,
) -> Result<Vec<FeOutcome>, RunsError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let results: Vec<Result<FeOutcome, RunsError>> = pool.install(|| {
        jobs.par_iter()
            .map(|job| run_job(job, force, on_event))
            .collect()
    });
    results.into_iter().collect()
}

fn run_job(job: &FeJob, force: bool, on_event: OnCellEvent) -> Result<FeOutcome, RunsError> {
    let hash = inputs_hash(job)?;
    let hash_file = job.dir.join("inputs.hash");
    let finished = job.dir.join("curve.csv").is_file() && job.dir.join("run.json").is_file();
    let reused =
        !force && finished && std::fs::read_to_string(&hash_file).is_ok_and(|h| h.trim() == hash);
    let start = Instant::now();
    if reused {
        on_event(job, CellEvent::Reused);
    } else {
        let _ = std::fs::remove_file(&hash_file);
        let mut cell = UnitCell::read(&job.model, Some(&job.material), job.mesh.as_deref())
            .map_err(|source| RunsError::Cell {
                label: job.label.clone(),
                source: Box::new(source),
            })?;
        if let Some(r) = job.radius {
            cell.scale_to_radius(r);
        }
        let opts = RunOptions {
            out_dir: job.dir.clone(),
            snapshot_every: 10,
        };
        let result = run_cell(&cell, &opts, &mut |p| {
            on_event(job, CellEvent::Point { x: p.x, rho: p.rho });
        })
        .map_err(|source| RunsError::CellRun {
            label: job.label.clone(),
            source: Box::new(source),
        })?;
        if !result.summary.completed {
            on_event(
                job,
                CellEvent::StoppedEarly {
                    h_over_r: result.summary.h_over_r_reached,
                    reason: &result.summary.stop_reason,
                },
            );
        }
        std::fs::write(&hash_file, &hash).map_err(|e| RunsError::io(&hash_file, e))?;
    }
    on_event(job, CellEvent::Finished);
    let run_json = job.dir.join("run.json");
    let text = std::fs::read_to_string(&run_json).map_err(|e| RunsError::io(&run_json, e))?;
    let summary = serde_json::from_str(&text).map_err(|source| RunsError::Json {
        path: run_json.clone(),
        source,
    })?;
    Ok(FeOutcome {
        dir: job.dir.clone(),
        reused,
        wall_time_s: start.elapsed().as_secs_f64(),
        summary,
    })
}

/// FNV-1a (64 bit) of everything a run depends on, as hex.
fn inputs_hash(job: &FeJob) -> Result<String, RunsError> {
    let mut h = Fnv1a::default();
    h.write(
        &executable_digest()
            .map_err(RunsError::Executable)?
            .to_le_bytes(),
    );
    let mut files: Vec<&Path> = vec![&job.model, &job.material];
    files.extend(job.mesh.as_deref());
    for file in files {
        h.write(&std::fs::read(file).map_err(|e| RunsError::io(file, e))?);
    }
    h.write(&job.radius.unwrap_or(0.0).to_le_bytes());
    Ok(format!("{:016x}", h.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// A job whose inputs are unchanged is reused, one with another radius
    /// or under `force` is run again; a missing model names the job and
    /// the file.
    #[test]
    fn a_cell_is_reused_by_its_inputs_and_rerun_when_they_change() {
        let dir = tempfile::tempdir().unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        // `sc_simple` to h/R = 0.05 on the coarse mesh: a few increments.
        let text = std::fs::read_to_string(root.join("fem_models/sc_simple.toml")).unwrap();
        let model = dir.path().join("sc_simple.toml");
        std::fs::write(&model, text.replace("h_over_r = 1.0", "h_over_r = 0.05")).unwrap();
        let job = FeJob {
            label: "sc_simple".into(),
            model,
            material: root.join("calibration/materials/lead.toml"),
            mesh: Some(root.join("fem_models/meshes/eighth_sphere_coarse.msh")),
            radius: None,
            dir: dir.path().join("sc_simple"),
        };
        let events = Mutex::new(Vec::new());
        let record = |j: &FeJob, e: CellEvent| {
            let kind = match e {
                CellEvent::Reused => "reused",
                CellEvent::Point { .. } => "point",
                CellEvent::StoppedEarly { .. } => "stopped",
                CellEvent::Finished => "finished",
            };
            events.lock().unwrap().push(format!("{} {kind}", j.label));
        };
        let take = || std::mem::take(&mut *events.lock().unwrap());
        let first = run_batch(std::slice::from_ref(&job), 1, false, &record).unwrap();
        assert!(!first[0].reused);
        let seen = take();
        assert!(seen.contains(&"sc_simple point".into()), "{seen:?}");
        assert_eq!(seen.last().unwrap(), "sc_simple finished");
        let again = run_batch(std::slice::from_ref(&job), 1, false, &record).unwrap();
        assert!(again[0].reused);
        assert_eq!(again[0].summary, first[0].summary);
        assert_eq!(take(), ["sc_simple reused", "sc_simple finished"]);
        let forced = run_batch(std::slice::from_ref(&job), 1, true, &record).unwrap();
        assert!(!forced[0].reused);
        let scaled = FeJob {
            radius: Some(2.0),
            ..job.clone()
        };
        assert!(!run_batch(&[scaled], 1, false, &record).unwrap()[0].reused);
        let missing = FeJob {
            model: dir.path().join("none.toml"),
            ..job
        };
        let e = run_batch(&[missing], 1, false, &record)
            .unwrap_err()
            .to_string();
        assert!(e.contains("none.toml"), "{e}");
    }
}
