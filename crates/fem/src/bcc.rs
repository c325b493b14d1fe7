//! The body-centred cubic cell under hydrostatic compaction (Harthong et al.
//! 2009, §4: Fig. 8 for one contact, Fig. 10a for the global force).
//!
//! # Geometry
//! The conventional cubic cell of edge `a = 4Rλ/√3` holds 2 spheres. Each
//! sphere has 8 primary neighbours along ⟨111⟩ at `2Rλ` (touching at λ = 1)
//! and 6 secondary neighbours along ⟨100⟩ at `a`. The cell volume per sphere
//! is `a³/2`, so `ρ = (4/3)πR³ / (a³/2) = π√3 / (8λ³)`: `ρ0 = π√3/8 ≈ 0.680`
//! at λ = 1 (`CellPath::BccHydro`).
//!
//! In the eighth-sphere model (`fem_models/bcc_hydro.toml`) the mirror
//! planes are the (1,1,1) plane at `Rλ` (inside the octant: it carries one
//! whole primary contact, share 1) and the three axis planes at `a/2`
//! (`a` already carries λ: `a/2 = (2R/√3) λ`; each carries a quarter of a secondary
//! contact: secondary force = 4 × axis-plane reaction, share ¼). All move
//! with `motion = "lattice"`.
//!
//! Criterion (7) detects a secondary contact when the centres come closer
//! than 2R: `a = 2R`, λ = √3/2, `ρ = π√3 / (8 (√3/2)³) = π/3 ≈ 1.047`, beyond
//! full density, so the DEM law gives the secondary contacts no force on
//! the whole path (paper §4).
//!
//! # Global force (Fig. 10a)
//! The Love–Weber stress of the periodic cell is `σ = (1/V) Σ_c f_c ⊗ l_c`
//! over the contacts of the cell, `V = a³`, `f_c` the contact force and
//! `l_c` the branch vector between the centres. Each contact is shared by
//! 2 spheres and the cell holds 2 spheres, so the sum is over the 14
//! contacts of one sphere. A primary contact along `(±1,±1,±1)/√3` with
//! `|l| = 2Rλ = a√3/2` contributes `F_p (a√3/2)/3` to `σ_xx`, each of 8;
//! a secondary contact along `±x` contributes `F_s a`, 2 of the 6. The
//! force on a face of the cubic cell is
//!
//! ```text
//! F_face = σ_xx a² = (4/√3) F_p + 2 F_s.
//! ```
//!
//! (The same count by a cut: a plane `x = const` of area `a²` is crossed by
//! 4 primary bonds with x-component `F_p/√3` each and by 2 secondary bonds.)
//! The FE face force uses the FE `F_p` and `F_s`; the analytic one Eq. 10
//! with criterion (7), i.e. `F_s = 0`.
//!
//! # `curve.csv` of a BCC run
//! `rho, lambda, h_over_R, F_primary_over_K2R2, F_secondary_over_K2R2,
//! F_primary_law_over_K2R2, F_secondary_law_over_K2R2, F_face_over_K2R2,
//! F_face_law_over_K2R2, F_primary_N, F_secondary_N, F_face_N`, then the
//! columns of every SC curve from `F_N` on (`F_<plane>_N`, Newton and
//! penetration diagnostics, [`crate::output`]). `bcc.json` holds the
//! [`BccSummary`].

use crate::lattice::{self, Onset};
use crate::output::{self, CurvePoint, OutputError};
use crate::unit_cell::UnitCell;
use densify_law::{CellPath, Harthong};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Force on a face of the conventional cubic cell from one primary and one
/// secondary contact force (module docs): `(4/√3) F_p + 2 F_s`.
pub fn face_force(primary: f64, secondary: f64) -> f64 {
    4.0 / 3f64.sqrt() * primary + 2.0 * secondary
}

/// Density at which criterion (7) detects the secondary contacts: π/3.
pub fn criterion_onset_rho() -> f64 {
    CellPath::BccHydro.rho(lattice::detection_x(2.0 / 3f64.sqrt()))
}

/// One step of a BCC run; forces scaled by `K2 R²` unless named `_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BccRow {
    pub x: f64,
    pub lambda: f64,
    pub rho: f64,
    pub primary: f64,
    pub secondary: f64,
    pub primary_law: f64,
    pub secondary_law: f64,
    pub face: f64,
    pub face_law: f64,
    pub primary_n: f64,
    pub secondary_n: f64,
}

/// The BCC quantities of every curve point. The primary contact is the
/// model's `force_plane`; the secondary force is the mean whole-contact
/// force of the other planes (equal by symmetry), the law's at their mean
/// initial distance. `scale = K2 R²`.
pub fn rows(cell: &UnitCell, points: &[CurvePoint], scale: f64, law: &Harthong) -> Vec<BccRow> {
    let others: Vec<usize> = (0..cell.planes.len())
        .filter(|&i| i != cell.force_plane)
        .collect();
    let mean = |v: &dyn Fn(usize) -> f64| {
        if others.is_empty() {
            0.0
        } else {
            others.iter().map(|&i| v(i)).sum::<f64>() / others.len() as f64
        }
    };
    let r = cell.radius;
    let d_primary = cell.planes[cell.force_plane].distance / r;
    let d_secondary = mean(&|i| cell.planes[i].distance / r);
    let xs: Vec<f64> = points.iter().map(|p| p.x).collect();
    let rho = |x: f64| cell.rho(x);
    let primary_law = lattice::law_force(law, d_primary, &xs, &rho);
    let secondary_law = if others.is_empty() {
        vec![0.0; xs.len()]
    } else {
        lattice::law_force(law, d_secondary, &xs, &rho)
    };
    points
        .iter()
        .zip(primary_law.iter().zip(&secondary_law))
        .map(|(p, (&pl, &sl))| {
            let primary_n = p.plane_forces[cell.force_plane];
            let secondary_n = mean(&|i| p.plane_forces[i]);
            BccRow {
                x: p.x,
                lambda: CellPath::lattice_factor(p.x),
                rho: p.rho,
                primary: primary_n / scale,
                secondary: secondary_n / scale,
                primary_law: pl,
                secondary_law: sl,
                face: face_force(primary_n, secondary_n) / scale,
                face_law: face_force(pl, sl),
                primary_n,
                secondary_n,
            }
        })
        .collect()
}

/// The leading columns of a BCC `curve.csv` (module docs).
pub const COLUMNS: [&str; 12] = [
    "rho",
    "lambda",
    "h_over_R",
    "F_primary_over_K2R2",
    "F_secondary_over_K2R2",
    "F_primary_law_over_K2R2",
    "F_secondary_law_over_K2R2",
    "F_face_over_K2R2",
    "F_face_law_over_K2R2",
    "F_primary_N",
    "F_secondary_N",
    "F_face_N",
];

/// Write the BCC `curve.csv` (module docs).
pub fn write_curve(
    dir: &Path,
    plane_names: &[String],
    rows: &[BccRow],
    points: &[CurvePoint],
    scale: f64,
) -> Result<(), OutputError> {
    let mut columns: Vec<(String, Vec<f64>)> = Vec::new();
    let mut col = |name: &str, f: &dyn Fn(&BccRow) -> f64| {
        columns.push((name.to_string(), rows.iter().map(f).collect()));
    };
    col(COLUMNS[0], &|r| r.rho);
    col(COLUMNS[1], &|r| r.lambda);
    col(COLUMNS[2], &|r| r.x);
    col(COLUMNS[3], &|r| r.primary);
    col(COLUMNS[4], &|r| r.secondary);
    col(COLUMNS[5], &|r| r.primary_law);
    col(COLUMNS[6], &|r| r.secondary_law);
    col(COLUMNS[7], &|r| r.face);
    col(COLUMNS[8], &|r| r.face_law);
    col(COLUMNS[9], &|r| r.primary_n);
    col(COLUMNS[10], &|r| r.secondary_n);
    col(COLUMNS[11], &|r| r.face * scale);
    columns.extend(output::point_columns(plane_names, points));
    output::write_columns(&dir.join("curve.csv"), &columns)
}

/// FE against the law at one density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub rho: f64,
    /// FE value, scaled by `K2 R²`.
    pub fe: f64,
    /// Eq. 10 with criterion (7), scaled by `K2 R²`.
    pub law: f64,
    /// `(fe − law) / law`.
    pub relative_difference: f64,
}

/// What the calibration report says about a BCC run (also `bcc.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BccSummary {
    /// Density reached by the run.
    pub rho_reached: f64,
    /// First step whose secondary force exceeds
    /// [`lattice::ONSET_THRESHOLD`] of the primary force; None if never.
    pub secondary_onset_fe: Option<Onset>,
    /// Density of the secondary contact by criterion (7): π/3.
    pub secondary_onset_criterion_rho: f64,
    /// Primary force, FE against the law, at ρ = 0.8 and 0.9 (when reached).
    pub primary: Vec<Comparison>,
    /// Face force of the cubic cell, FE against the law, at ρ = 0.8 and 0.9.
    pub face: Vec<Comparison>,
    /// Largest `|fe − law| / law` of the primary force over the steps with
    /// `h/R ≥` [`BccSummary::MIN_X`].
    pub primary_max_relative_difference: f64,
    /// Largest ratio secondary / primary force over the run.
    pub max_secondary_over_primary: f64,
}

/// Errors reading a BCC run directory; each names the file and, for values,
/// the line and column.
#[derive(Debug, thiserror::Error)]
pub enum BccError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
}

impl BccSummary {
    /// Densities of the FE–law comparisons.
    pub const RHO_TARGETS: [f64; 2] = [0.8, 0.9];
    /// Smallest h/R of the maximum-difference scan (the forces before it are
    /// a few elements' worth of contact).
    pub const MIN_X: f64 = 0.02;

    /// The summary of BCC rows.
    pub fn from_rows(rows: &[BccRow]) -> Self {
        let get = |f: fn(&BccRow) -> f64| rows.iter().map(f).collect::<Vec<_>>();
        let (x, rho) = (get(|r| r.x), get(|r| r.rho));
        let (p, s) = (get(|r| r.primary), get(|r| r.secondary));
        let compare = |fe: &[f64], law: &[f64]| {
            Self::RHO_TARGETS
                .iter()
                .filter_map(|&r0| {
                    let fe = lattice::interpolate(&rho, fe, r0)?;
                    let law = lattice::interpolate(&rho, law, r0)?;
                    Some(Comparison {
                        rho: r0,
                        fe,
                        law,
                        relative_difference: (fe - law) / law,
                    })
                })
                .collect()
        };
        BccSummary {
            rho_reached: rho.last().copied().unwrap_or(0.0),
            secondary_onset_fe: lattice::onset(&x, &rho, &s, &p),
            secondary_onset_criterion_rho: criterion_onset_rho(),
            primary: compare(&p, &get(|r| r.primary_law)),
            face: compare(&get(|r| r.face), &get(|r| r.face_law)),
            primary_max_relative_difference: rows
                .iter()
                .filter(|r| r.x >= Self::MIN_X && r.primary_law > 0.0)
                .map(|r| ((r.primary - r.primary_law) / r.primary_law).abs())
                .fold(0.0, f64::max),
            max_secondary_over_primary: rows
                .iter()
                .filter(|r| r.primary > 0.0)
                .map(|r| r.secondary / r.primary)
                .fold(0.0, f64::max),
        }
    }

    /// Read `dir/curve.csv` of a BCC run (module docs) and summarise it.
    pub fn from_run_dir(dir: &Path) -> Result<Self, BccError> {
        let path = dir.join("curve.csv");
        let table = output::read_columns(&path, &COLUMNS[..9]).map_err(|e| match e {
            output::ReadError::Io(source) => BccError::Io {
                path: path.clone(),
                source,
            },
            output::ReadError::Format(message) => BccError::Format {
                path: path.clone(),
                message,
            },
        })?;
        let rows: Vec<BccRow> = table
            .iter()
            .map(|v| BccRow {
                rho: v[0],
                lambda: v[1],
                x: v[2],
                primary: v[3],
                secondary: v[4],
                primary_law: v[5],
                secondary_law: v[6],
                face: v[7],
                face_law: v[8],
                primary_n: f64::NAN,
                secondary_n: f64::NAN,
            })
            .collect();
        Ok(Self::from_rows(&rows))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn cell_volume_gives_the_bcc_packing_density_at_contact() {
        // V_cell = a³/2 with a = 4Rλ/√3 (two spheres per cube), R = 1, λ = 1.
        let a = 4.0 / 3f64.sqrt();
        let rho0 = (4.0 / 3.0 * PI) / (a.powi(3) / 2.0);
        assert!((rho0 - PI * 3f64.sqrt() / 8.0).abs() < 1e-15);
        assert!((CellPath::BccHydro.rho(0.0) - rho0).abs() < 1e-15);
        // The primary neighbours touch: half the body diagonal is 2R.
        assert!((a * 3f64.sqrt() / 2.0 - 2.0).abs() < 1e-15);
        // Criterion (7) onset of the secondary contacts: a = 2R at ρ = π/3 > 1.
        assert!((criterion_onset_rho() - PI / 3.0).abs() < 1e-14);
    }

    #[test]
    fn face_force_counts_the_bonds_crossing_a_cut() {
        // Independent count: sum the x-components of the forces of the bonds
        // of a 3×3×3 block of BCC sites that cross the plane x = a/4, per
        // cell face area a² (sites at integer and half-integer coordinates).
        let (fp, fs) = (1.3, 0.7);
        let mut sum = 0.0;
        let n = 3i32;
        let sites: Vec<[f64; 3]> = (0..n)
            .flat_map(|i| (0..n).flat_map(move |j| (0..n).map(move |k| [i, j, k])))
            .flat_map(|[i, j, k]| {
                let c = [f64::from(i), f64::from(j), f64::from(k)];
                [c, [c[0] + 0.5, c[1] + 0.5, c[2] + 0.5]]
            })
            .collect();
        let mut bonds = Vec::new();
        for s in [-1.0f64, 1.0] {
            for t in [-1.0f64, 1.0] {
                for u in [-1.0f64, 1.0] {
                    bonds.push(([0.5 * s, 0.5 * t, 0.5 * u], fp));
                }
            }
        }
        for axis in 0..3 {
            let mut e = [0.0; 3];
            e[axis] = 1.0;
            bonds.push((e, fs));
        }
        // Count each bond once (from its lower-x end or, for x-equal bonds, skip).
        for c in &sites {
            // Only sites whose y, z lie in one cell face window [1, 2).
            if !(c[1] >= 1.0 && c[1] < 2.0 && c[2] >= 1.0 && c[2] < 2.0) {
                continue;
            }
            for (b, f) in &bonds {
                if b[0] <= 0.0 {
                    continue;
                }
                let (x0, x1) = (c[0], c[0] + b[0]);
                if x0 < 1.25 && x1 > 1.25 {
                    let len = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
                    sum += f * b[0] / len;
                }
            }
        }
        assert!((sum - face_force(fp, fs)).abs() < 1e-12, "{sum}");
    }
}
