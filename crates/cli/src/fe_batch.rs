//! A batch of FE unit-cell runs in parallel, each reused when the content
//! hash of its inputs (model, material and mesh files, radius, and the
//! densify executable itself, so that a rebuilt solver reruns) equals the
//! one stored beside its outputs. Used by
//! `densify calibrate` and `densify fit family`.

use crate::progress::Progress;
use densify_fem::run::{run as run_cell, RunOptions};
use densify_fem::unit_cell::UnitCell;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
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

/// Run `jobs` on `threads` threads (results in job order); `force` disables reuse.
pub fn run_batch(
    jobs: &[FeJob],
    threads: usize,
    force: bool,
    progress: &Progress,
) -> Result<Vec<FeOutcome>, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let results: Vec<Result<FeOutcome, String>> = pool.install(|| {
        jobs.par_iter()
            .map(|job| run_job(job, force, progress))
            .collect()
    });
    results.into_iter().collect()
}

fn run_job(job: &FeJob, force: bool, progress: &Progress) -> Result<FeOutcome, String> {
    let hash = input_hash(job)?;
    let hash_file = job.dir.join("inputs.hash");
    let finished = job.dir.join("curve.csv").is_file() && job.dir.join("run.json").is_file();
    let reused =
        !force && finished && std::fs::read_to_string(&hash_file).is_ok_and(|h| h.trim() == hash);
    let start = Instant::now();
    if reused {
        progress.update(&job.label, "reused".into());
    } else {
        let _ = std::fs::remove_file(&hash_file);
        let mut cell = UnitCell::read(&job.model, Some(&job.material), job.mesh.as_deref())
            .map_err(|e| format!("{}: {e}", job.label))?;
        if let Some(r) = job.radius {
            cell.scale_to_radius(r);
        }
        let opts = RunOptions {
            out_dir: job.dir.clone(),
            snapshot_every: 10,
        };
        let result = run_cell(&cell, &opts, &mut |p| {
            progress.update(&job.label, format!("h/R {:.3} rho {:.3}", p.x, p.rho));
        })
        .map_err(|e| format!("{}: {e}", job.label))?;
        if !result.summary.completed {
            progress.notice(&format!(
                "warning: {} stopped early at h/R = {:.4}: {}",
                job.label, result.summary.h_over_r_reached, result.summary.stop_reason
            ));
        }
        std::fs::write(&hash_file, &hash).map_err(|e| format!("{}: {e}", hash_file.display()))?;
    }
    progress.finish(&job.label);
    let run_json = job.dir.join("run.json");
    let text =
        std::fs::read_to_string(&run_json).map_err(|e| format!("{}: {e}", run_json.display()))?;
    let summary =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", run_json.display()))?;
    Ok(FeOutcome {
        dir: job.dir.clone(),
        reused,
        wall_time_s: start.elapsed().as_secs_f64(),
        summary,
    })
}

/// FNV-1a (64 bit) of everything a run depends on, as hex.
fn input_hash(job: &FeJob) -> Result<String, String> {
    let mut h = Fnv1a::default();
    h.write(&executable_digest()?.to_le_bytes());
    let mut files: Vec<&Path> = vec![&job.model, &job.material];
    files.extend(job.mesh.as_deref());
    for file in files {
        h.write(&std::fs::read(file).map_err(|e| format!("{}: {e}", file.display()))?);
    }
    h.write(&job.radius.unwrap_or(0.0).to_le_bytes());
    Ok(format!("{:016x}", h.0))
}

/// FNV-1a of the running executable's bytes, read once per process: FE
/// results of another build of the solver (whose curves may differ at the
/// same version number) are not reused.
pub(crate) fn executable_digest() -> Result<u64, String> {
    static DIGEST: OnceLock<Result<u64, String>> = OnceLock::new();
    DIGEST
        .get_or_init(|| {
            let exe = std::env::current_exe()
                .map_err(|e| format!("cannot locate the densify executable: {e}"))?;
            let bytes = std::fs::read(&exe).map_err(|e| format!("{}: {e}", exe.display()))?;
            let mut h = Fnv1a::default();
            h.write(&bytes);
            Ok(h.0)
        })
        .clone()
}

/// The 64-bit FNV-1a hash (Fowler–Noll–Vo), stable across platforms and Rust versions.
pub(crate) struct Fnv1a(pub(crate) u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Plain FNV-1a over `bytes`.
    fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// One input: its length, then its bytes, so that ("ab", "c") and ("a", "bc") differ.
    pub(crate) fn write(&mut self, bytes: &[u8]) {
        self.update(&(bytes.len() as u64).to_le_bytes());
        self.update(bytes);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_reference_values() {
        // FNV-1a 64 test vectors published with the algorithm.
        let raw = |bytes: &[u8]| {
            let mut h = Fnv1a::default();
            h.update(bytes);
            h.0
        };
        assert_eq!(raw(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(raw(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(raw(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn hash_separates_inputs() {
        let hash = |parts: &[&[u8]]| {
            let mut h = Fnv1a::default();
            parts.iter().for_each(|p| h.write(p));
            h.0
        };
        assert_ne!(hash(&[b"ab", b"c"]), hash(&[b"a", b"bc"]));
        assert_eq!(hash(&[b"ab", b"c"]), hash(&[b"ab", b"c"]));
    }
}
