//! Files of a unit-cell run, all in one directory:
//!
//! * `curve.csv`: one line per converged increment. Columns, in order:
//!   `h_over_R, rho, F_N, F_over_K2R2` (F of one whole contact, K2 from the
//!   material's power-law fit), then `paper_F_over_K2R2` (Harthong Eq. 10
//!   with the Eq. 11 coefficients at the material's n2, integrated along the
//!   same path), `F_<plane>_N` for every plane (its whole-contact force),
//!   `newton_iters`, `cutbacks`, `lu_fallbacks`, `residual_N` (final
//!   residual norm), `max_penetration_over_R`, `max_eps_p`, `volume_change`
//!   (`V/V0 − 1` of the meshed body).
//! * `run.json`: the run summary (keys in [`RunSummary`]); the calibration
//!   reads `curve.csv` and `run.json` from the same directory.
//! * `run.log`: every increment's residual history.
//! * `snapshots/step_NNNN.vtu` and `snapshots.pvd`: displacement (point data),
//!   εp, von Mises stress and pressure (cell averages over the Gauss points).

use crate::return_map::{von_mises, J2Hencky};
use crate::solve::path::{State, StepRecord};
use crate::tet10::Tet10;
use densify_mesh::vtu::{write_pvd, write_vtu, DataArray};
use densify_mesh::Mesh;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One line of `curve.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePoint {
    pub x: f64,
    pub rho: f64,
    pub force: f64,
    pub force_scaled: f64,
    pub paper_scaled: f64,
    pub plane_forces: Vec<f64>,
    pub iterations: usize,
    pub cutbacks: usize,
    pub lu_fallbacks: usize,
    pub residual: f64,
    pub max_penetration_over_r: f64,
    pub max_eps_p: f64,
    pub volume_change: f64,
}

/// Linear interpolation of `value` of a curve at `h/R = x` (None outside it).
pub fn interpolate(
    points: &[CurvePoint],
    x: f64,
    value: impl Fn(&CurvePoint) -> f64,
) -> Option<f64> {
    let i = points.iter().position(|p| p.x >= x)?;
    if i == 0 {
        return (points[0].x == x).then(|| value(&points[0]));
    }
    let (a, b) = (&points[i - 1], &points[i]);
    let w = (x - a.x) / (b.x - a.x);
    Some(value(a) + w * (value(b) - value(a)))
}

/// The smallest scaled Jacobian of `mesh`'s elements with every node moved
/// by the displacement `u` (3 per node, mm).
pub fn min_scaled_jacobian(mesh: &Mesh, u: &[f64]) -> f64 {
    mesh.tets
        .iter()
        .map(|t| {
            densify_mesh::quality::scaled_jacobian(
                &t.map(|n| std::array::from_fn(|k| mesh.nodes[n][k] + u[3 * n + k])),
            )
        })
        .fold(f64::INFINITY, f64::min)
}

/// The content of `run.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Cell name: simple, sc-die, sc-hydro, bcc-hydro, random-planes.
    pub cell: String,
    /// Material name.
    pub material: String,
    pub material_file: String,
    #[serde(rename = "K2")]
    pub k2: f64,
    pub n2: f64,
    pub radius: f64,
    /// Mesh file.
    pub mesh: String,
    pub model: String,
    pub nodes: usize,
    pub elements: usize,
    pub equations: usize,
    /// Stopping rule of the model, e.g. `h/R = 0.6`.
    pub stop_rule: String,
    /// `completed`, or why the run stopped early.
    pub stop_reason: String,
    pub completed: bool,
    /// Last converged h/R.
    pub h_over_r_reached: f64,
    /// Converged increments (lines of curve.csv).
    pub steps: usize,
    pub newton_iterations: usize,
    pub max_penetration_over_r: f64,
    /// Smallest scaled Jacobian of the elements (`densify_mesh::quality`)
    /// on the undeformed mesh and at the last converged state: 1 for a
    /// regular tetrahedron, ≤ 0 when inverted.
    pub min_scaled_jacobian_start: f64,
    pub min_scaled_jacobian_end: f64,
    pub penalty_n_per_mm3: f64,
    /// Width of the penalty's quadratic onset, mm.
    pub penalty_smoothing_mm: f64,
    pub wall_time_s: f64,
    /// Residual (and tangent) evaluations, elements and contact, s.
    pub assembly_s: f64,
    /// Numeric factorisations of the tangent, s.
    pub factorization_s: f64,
    /// Triangular solves, s.
    pub solve_s: f64,
    /// Residual evaluations (with or without the tangent), all attempts.
    pub evaluations: usize,
    /// Tangent factorisations, all attempts.
    pub factorizations: usize,
}

/// Errors writing outputs.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{path}: cannot write: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Vtu(#[from] densify_mesh::vtu::VtuError),
}

/// Write `text` to `path`.
pub fn write_text(path: &Path, text: &str) -> Result<(), OutputError> {
    std::fs::write(path, text).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Create the output directory.
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir.join("snapshots")).map_err(|source| OutputError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// Write `curve.csv` (columns in the module docs).
pub fn write_curve(
    dir: &Path,
    plane_names: &[String],
    points: &[CurvePoint],
) -> Result<(), OutputError> {
    let mut s = String::from("h_over_R,rho,F_N,F_over_K2R2,paper_F_over_K2R2");
    for name in plane_names {
        let _ = write!(s, ",F_{name}_N");
    }
    s.push_str(",newton_iters,cutbacks,lu_fallbacks,residual_N,max_penetration_over_R,max_eps_p,volume_change\n");
    for p in points {
        let _ = write!(
            s,
            "{},{},{},{},{}",
            p.x, p.rho, p.force, p.force_scaled, p.paper_scaled
        );
        for f in &p.plane_forces {
            let _ = write!(s, ",{f}");
        }
        let _ = writeln!(
            s,
            ",{},{},{},{:e},{:e},{},{:e}",
            p.iterations,
            p.cutbacks,
            p.lu_fallbacks,
            p.residual,
            p.max_penetration_over_r,
            p.max_eps_p,
            p.volume_change
        );
    }
    write_text(&dir.join("curve.csv"), &s)
}

/// The columns of `curve.csv` from `F_N` on (module docs), as named
/// columns for the cell-specific curves ([`crate::bcc`]).
pub fn point_columns(plane_names: &[String], points: &[CurvePoint]) -> Vec<(String, Vec<f64>)> {
    let col = |name: &str, f: &dyn Fn(&CurvePoint) -> f64| {
        (name.to_string(), points.iter().map(f).collect::<Vec<_>>())
    };
    let mut out = vec![col("F_N", &|p| p.force)];
    for (i, name) in plane_names.iter().enumerate() {
        out.push(col(&format!("F_{name}_N"), &|p| p.plane_forces[i]));
    }
    out.extend(diagnostic_columns(points));
    out
}

/// The diagnostics columns of `curve.csv`, `newton_iters` to `volume_change`.
pub fn diagnostic_columns(points: &[CurvePoint]) -> Vec<(String, Vec<f64>)> {
    let col = |name: &str, f: &dyn Fn(&CurvePoint) -> f64| {
        (name.to_string(), points.iter().map(f).collect::<Vec<_>>())
    };
    vec![
        col("newton_iters", &|p| p.iterations as f64),
        col("cutbacks", &|p| p.cutbacks as f64),
        col("lu_fallbacks", &|p| p.lu_fallbacks as f64),
        col("residual_N", &|p| p.residual),
        col("max_penetration_over_R", &|p| p.max_penetration_over_r),
        col("max_eps_p", &|p| p.max_eps_p),
        col("volume_change", &|p| p.volume_change),
    ]
}

/// Write named columns of equal length as a CSV file with a header line.
pub fn write_columns(path: &Path, columns: &[(String, Vec<f64>)]) -> Result<(), OutputError> {
    let names: Vec<&str> = columns.iter().map(|c| c.0.as_str()).collect();
    let mut s = names.join(",");
    s.push('\n');
    let rows = columns.iter().map(|c| c.1.len()).min().unwrap_or(0);
    for r in 0..rows {
        let line: Vec<String> = columns.iter().map(|c| c.1[r].to_string()).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    write_text(path, &s)
}

/// Errors of [`read_columns`] (the caller adds the path).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot read: {0}")]
    Io(std::io::Error),
    #[error("{0}")]
    Format(String),
}

/// Read the columns `names` (in that order) of a CSV file with a header
/// line; one `Vec` per data line. Errors name the line and column.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>, ReadError> {
    let text = std::fs::read_to_string(path).map_err(ReadError::Io)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| ReadError::Format("empty file".into()))?
        .split(',')
        .collect();
    let index = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .ok_or_else(|| ReadError::Format(format!("no column `{n}` in the header")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let fields: Vec<&str> = line.split(',').collect();
        let row = index
            .iter()
            .zip(names)
            .map(|(&i, n)| {
                let text = fields.get(i).copied().unwrap_or("");
                text.trim().parse::<f64>().map_err(|_| {
                    ReadError::Format(format!(
                        "line {}: column `{n}` = `{text}` is not a number",
                        k + 2
                    ))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        rows.push(row);
    }
    Ok(rows)
}

/// Write `run.json`.
pub fn write_summary(dir: &Path, summary: &RunSummary) -> Result<(), OutputError> {
    let json = serde_json::to_string_pretty(summary).expect("plain data serialises");
    write_text(&dir.join("run.json"), &(json + "\n"))
}

/// Write any serialisable value as pretty JSON.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<(), OutputError> {
    let json = serde_json::to_string_pretty(value).expect("plain data serialises");
    write_text(path, &(json + "\n"))
}

/// Write `run.log`: one line per increment with its residual history.
pub fn write_log(dir: &Path, steps: &[StepRecord], stop: &str) -> Result<(), OutputError> {
    let mut s = String::new();
    for (i, r) in steps.iter().enumerate() {
        let hist: Vec<String> = r.residuals.iter().map(|x| format!("{x:.3e}")).collect();
        let _ = writeln!(
            s,
            "step {:4} t = {:.6} iterations {} cutbacks {} residuals [{}]",
            i + 1,
            r.t,
            r.iterations,
            r.cutbacks,
            hist.join(", ")
        );
        for (t, reason) in &r.rejected {
            let _ = writeln!(s, "           rejected t = {t:.6}: {reason}");
        }
    }
    let _ = writeln!(s, "stop: {stop}");
    write_text(&dir.join("run.log"), &s)
}

/// Writes VTU snapshots and the PVD collection that lists them.
pub struct Snapshots {
    dir: PathBuf,
    written: Vec<(f64, PathBuf)>,
}

impl Snapshots {
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            written: Vec::new(),
        }
    }

    /// Go on after the snapshots `written` `(t, file)` of an earlier run
    /// into `dir`.
    pub fn resumed(dir: &Path, written: Vec<(f64, PathBuf)>) -> Self {
        Self {
            dir: dir.to_path_buf(),
            written,
        }
    }

    /// The snapshots written so far, `(t, file)`.
    pub fn written(&self) -> &[(f64, PathBuf)] {
        &self.written
    }

    /// Write the state at load `t` as the next snapshot and refresh the PVD.
    pub fn write(
        &mut self,
        t: f64,
        mesh: &Mesh,
        elements: &[Tet10],
        model: &J2Hencky,
        state: &State,
    ) -> Result<(), OutputError> {
        let disp: Vec<[f64; 3]> = state.u.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let fields = cell_fields(mesh, elements, model, state);
        let file = self
            .dir
            .join(format!("snapshots/step_{:04}.vtu", self.written.len()));
        write_vtu(
            &file,
            mesh,
            &[DataArray::vector("displacement", &disp)],
            &[
                DataArray::scalar("eps_p", &fields[0]),
                DataArray::scalar("von_mises", &fields[1]),
                DataArray::scalar("pressure", &fields[2]),
            ],
        )?;
        self.written.push((t, file));
        write_pvd(self.dir.join("snapshots.pvd"), &self.written)?;
        Ok(())
    }
}

/// Per element, averaged over its Gauss points: εp, von Mises and pressure
/// of the Cauchy stress `σ = τ/J` (τ recomputed from the converged state,
/// which lies on the yield surface, so the update is elastic).
fn cell_fields(mesh: &Mesh, elements: &[Tet10], model: &J2Hencky, state: &State) -> [Vec<f64>; 3] {
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for ((el, conn), st) in elements.iter().zip(&mesh.tets).zip(&state.states) {
        let ue = conn.map(|n| [state.u[3 * n], state.u[3 * n + 1], state.u[3 * n + 2]]);
        let (mut ep, mut vm, mut pr) = (0.0, 0.0, 0.0);
        for (p, s) in st.iter().enumerate() {
            let f = el.deformation_gradient(p, &ue);
            let sigma = model
                .update(&f, s)
                .map(|u| u.tau / f.determinant())
                .unwrap_or_default();
            ep += s.eps_p / 4.0;
            vm += von_mises(&sigma) / 4.0;
            pr += -sigma.trace() / 12.0;
        }
        out[0].push(ep);
        out[1].push(vm);
        out[2].push(pr);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use densify_mesh::structured::box_tet10;

    /// Unmoved, it is the quality check's minimum; a uniform dilatation
    /// keeps it (the scaled Jacobian is scale-free); a shear lowers it;
    /// collapsing the box onto a plane makes it ≤ 0.
    #[test]
    fn min_scaled_jacobian_follows_the_displacement() {
        let mesh = box_tet10([1.0, 1.0, 1.0], [2, 2, 2]);
        let moved = |f: &dyn Fn([f64; 3]) -> [f64; 3]| -> Vec<f64> {
            mesh.nodes.iter().flat_map(|&x| f(x)).collect()
        };
        let rest = min_scaled_jacobian(&mesh, &vec![0.0; 3 * mesh.nodes.len()]);
        let (lo, _) = densify_mesh::quality::check(&mesh).scaled_jacobian_range();
        assert_eq!(rest, lo);
        let dilated = min_scaled_jacobian(&mesh, &moved(&|x| x.map(|c| 0.7 * c)));
        assert!((dilated - rest).abs() < 1e-12, "{dilated} vs {rest}");
        let sheared = min_scaled_jacobian(&mesh, &moved(&|x| [0.8 * x[2], 0.0, 0.0]));
        assert!(sheared < rest - 0.05, "{sheared} vs {rest}");
        let flat = min_scaled_jacobian(&mesh, &moved(&|x| [0.0, 0.0, -x[2]]));
        assert!(flat <= 1e-12, "{flat}");
    }
}
