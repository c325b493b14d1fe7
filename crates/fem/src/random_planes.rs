//! A sphere among randomly placed planes under hydrostatic compaction
//! (Harthong et al. 2009, §5, Fig. 11): the plane set, its polyhedron, and
//! the per-step report of a `random-planes` run.
//!
//! # Plane set ([`generate`])
//! Twelve neighbours touch the sphere (planes at distance R) and two are
//! farther (second neighbours, planes at the stated distances > R). Equal
//! touching neighbours cannot be closer than 60° in direction, so:
//! 1. random sequential addition (ChaCha8 seeded with `seed`): draw
//!    uniform directions, keep those at ≥ 60° from every kept one, up to
//!    12 or 2000 draws in a row without success;
//! 2. while fewer than 12: add a uniform direction and relax the set by
//!    pairwise overlap removal (every pair closer than 60.5° is pushed apart
//!    along its great circle by half the deficit, repeated until no pair is
//!    closer or 20 000 sweeps; a failed relaxation redraws the direction).
//!    Relaxation stops as soon as the set is feasible, so the arrangement
//!    stays random rather than tending to the icosahedron;
//! 3. the two second neighbours go to the two largest gaps: the direction
//!    farthest (in angle) from the 12 on a 20 000-point Fibonacci grid,
//!    refined by a shrinking pattern search; then the same with the first
//!    second neighbour added to the set.
//!
//! The far planes stand for second neighbours whose mirror planes cut the
//! cell; their spheres are not checked against the touching ones (the model
//! has planes only, as the paper's).
//!
//! # Density
//! `ρ = V_sphere / V_poly`, `V_poly` the exact volume of the polyhedron the
//! planes bound at their current offsets ([`polyhedron_volume`],
//! `densify_law::polyhedron`). With every plane moving with the lattice,
//! `V_poly(x) = λ³ V_poly(0)`.
//!
//! # `curve.csv` of a random-planes run
//! `rho`, then `F_<plane>_N` for every plane (whole contact, N), then
//! `h_over_R, lambda`, the spread of the initial (touching) contacts
//! `F_initial_min/mean/max/std_over_K2R2`, the law's initial force
//! `F_initial_law_over_K2R2` (Eq. 10, ρ0 = ρ(0)), for each far plane
//! `F_<plane>_over_K2R2` and `F_<plane>_law_over_K2R2` (criterion 7), the
//! equilibrium residual `net_force_over_max = |Σ F_i n_i| / max F_i`, the
//! moment of the support `moment_over_max_FR = |M| / (max F_i R)`, the
//! sphere's translation `shift_x/y/z_mm`, then the diagnostics of every
//! curve from `newton_iters` on ([`crate::output`]). `random_planes.json`
//! holds the [`RandomPlanesSummary`].

use crate::free_sphere::FreeStep;
use crate::lattice::{self, Onset};
use crate::output::{self, CurvePoint, OutputError};
use crate::unit_cell::UnitCell;
use densify_law::polyhedron::{ConvexPolyhedron, Vec3};
use densify_law::{CellPath, Harthong};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

/// Exact volume of `{y : n_i·y ≤ d_i}` (unit normals), or None when the
/// planes do not bound a polyhedron within 10× their largest offset.
pub fn polyhedron_volume(normals: &[Vector3<f64>], offsets: &[f64]) -> Option<f64> {
    let dmax = offsets.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    if dmax == 0.0 || !dmax.is_finite() {
        return None;
    }
    let l = 10.0 * dmax;
    let mut poly = ConvexPolyhedron::cuboid(Vec3::new(-l, -l, -l), Vec3::new(l, l, l));
    for (n, &d) in normals.iter().zip(offsets) {
        poly.clip(Vec3::new(n[0], n[1], n[2]), d, l);
    }
    let v = poly.volume();
    (poly.max_vertex_distance() < 0.999 * l && v > 0.0).then_some(v)
}

/// Parameters of [`generate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlaneSetParams {
    /// Touching neighbours (planes at R).
    pub touching: usize,
    /// Smallest angle between touching directions, degrees.
    pub min_separation_deg: f64,
    /// Plane distances / R of the far neighbours, each > 1.
    pub far_distances: Vec<f64>,
}

impl Default for PlaneSetParams {
    fn default() -> Self {
        Self {
            touching: 12,
            min_separation_deg: 60.0,
            far_distances: vec![1.06, 1.08],
        }
    }
}

/// A generated plane set (distances in units of R).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlaneSet {
    pub seed: u64,
    pub params: PlaneSetParams,
    /// Unit normals: the touching ones, then the far ones.
    pub normals: Vec<[f64; 3]>,
    pub distances: Vec<f64>,
    /// Smallest angle between touching directions, degrees.
    pub min_separation_deg: f64,
    /// Per far plane: its angle to the nearest other direction, degrees.
    pub gap_deg: Vec<f64>,
    /// `|Σ n_i|` over the touching directions (0 for a balanced set).
    pub touching_imbalance: f64,
}

/// Errors of [`generate`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GenerateError {
    #[error("field {field} = {value}: {rule}")]
    Params {
        field: &'static str,
        value: String,
        rule: &'static str,
    },
    #[error(
        "seed {seed}: could not place {touching} directions {sep}° apart after 100 relaxations"
    )]
    Jammed {
        seed: u64,
        touching: usize,
        sep: f64,
    },
    #[error("seed {seed}: the planes do not bound a polyhedron")]
    Unbounded { seed: u64 },
}

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.gen_range(-1.0f64..1.0),
            rng.gen_range(-1.0f64..1.0),
            rng.gen_range(-1.0f64..1.0),
        );
        let n2 = v.norm_squared();
        if n2 > 1e-6 && n2 <= 1.0 {
            return v / n2.sqrt();
        }
    }
}

fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos()
}

/// Step 2: push apart every pair closer than `target` until none is.
fn relax(points: &mut [Vector3<f64>], target: f64, sweeps: usize) -> bool {
    for _ in 0..sweeps {
        let mut disp = vec![Vector3::zeros(); points.len()];
        let mut overlap = false;
        for i in 0..points.len() {
            for j in i + 1..points.len() {
                let a = angle(&points[i], &points[j]);
                if a >= target {
                    continue;
                }
                overlap = true;
                let push = 0.5 * (target - a);
                for (k, l) in [(i, j), (j, i)] {
                    let (p, q) = (points[k], points[l]);
                    let t = p * p.dot(&q) - q;
                    let t = if t.norm() > 1e-12 {
                        t.normalize()
                    } else {
                        p.cross(&Vector3::x()).normalize()
                    };
                    disp[k] += t * push;
                }
            }
        }
        if !overlap {
            return true;
        }
        for (p, d) in points.iter_mut().zip(&disp) {
            *p = (*p + d).normalize();
        }
    }
    false
}

/// Step 3: the direction farthest from every point of `set`, and that angle.
fn largest_gap(set: &[Vector3<f64>]) -> (Vector3<f64>, f64) {
    let score = |v: &Vector3<f64>| set.iter().map(|p| angle(p, v)).fold(PI, f64::min);
    let n = 20_000;
    let golden = PI * (3.0 - 5f64.sqrt());
    let mut best = (Vector3::z(), -1.0);
    for k in 0..n {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * k as f64;
        let v = Vector3::new(r * phi.cos(), r * phi.sin(), z);
        let s = score(&v);
        if s > best.1 {
            best = (v, s);
        }
    }
    let mut step = 2f64.to_radians();
    while step > 1e-9 {
        let (v, s) = best;
        let (e1, e2) = {
            let a = if v.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let e1 = v.cross(&a).normalize();
            (e1, v.cross(&e1))
        };
        let mut improved = false;
        for (a, b) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            let w = (v + (e1 * a + e2 * b) * step).normalize();
            let sw = score(&w);
            if sw > s {
                best = (w, sw);
                improved = true;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    best
}

/// Generate the plane set of `seed` (module docs, steps 1–3).
pub fn generate(seed: u64, params: &PlaneSetParams) -> Result<PlaneSet, GenerateError> {
    if !(4..=12).contains(&params.touching) {
        return Err(GenerateError::Params {
            field: "touching",
            value: params.touching.to_string(),
            rule: "must lie in 4..=12",
        });
    }
    if !(params.min_separation_deg > 0.0 && params.min_separation_deg <= 60.0) {
        return Err(GenerateError::Params {
            field: "min_separation_deg",
            value: params.min_separation_deg.to_string(),
            rule: "must lie in (0, 60]",
        });
    }
    if let Some(d) = params
        .far_distances
        .iter()
        .find(|d| !(**d > 1.0 && d.is_finite()))
    {
        return Err(GenerateError::Params {
            field: "far_distances",
            value: d.to_string(),
            rule: "every far plane distance / R must be a finite number > 1",
        });
    }
    let sep = params.min_separation_deg.to_radians();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts: Vec<Vector3<f64>> = Vec::new();
    let mut misses = 0;
    while pts.len() < params.touching && misses < 2000 {
        let v = random_unit(&mut rng);
        if pts.iter().all(|p| angle(p, &v) >= sep) {
            pts.push(v);
            misses = 0;
        } else {
            misses += 1;
        }
    }
    while pts.len() < params.touching {
        let mut placed = false;
        for _ in 0..100 {
            let mut trial = pts.clone();
            trial.push(random_unit(&mut rng));
            if relax(&mut trial, sep + 0.5f64.to_radians(), 20_000) {
                pts = trial;
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(GenerateError::Jammed {
                seed,
                touching: params.touching,
                sep: params.min_separation_deg,
            });
        }
    }
    let min_sep = (0..pts.len())
        .flat_map(|i| (i + 1..pts.len()).map(move |j| (i, j)))
        .map(|(i, j)| angle(&pts[i], &pts[j]))
        .fold(PI, f64::min);
    let imbalance = pts.iter().sum::<Vector3<f64>>().norm();
    let mut all = pts.clone();
    let mut gap_deg = Vec::new();
    for _ in &params.far_distances {
        let (v, g) = largest_gap(&all);
        all.push(v);
        gap_deg.push(g.to_degrees());
    }
    let mut distances = vec![1.0; params.touching];
    distances.extend(&params.far_distances);
    if polyhedron_volume(&all, &distances).is_none() {
        return Err(GenerateError::Unbounded { seed });
    }
    Ok(PlaneSet {
        seed,
        params: params.clone(),
        normals: all.iter().map(|v| [v.x, v.y, v.z]).collect(),
        distances,
        min_separation_deg: min_sep.to_degrees(),
        gap_deg,
        touching_imbalance: imbalance,
    })
}

impl PlaneSet {
    /// Plane names: `t01…t12` for the touching ones, `s1, s2` for the far ones.
    pub fn names(&self) -> Vec<String> {
        let t = self.params.touching;
        (0..self.normals.len())
            .map(|i| {
                if i < t {
                    format!("t{:02}", i + 1)
                } else {
                    format!("s{}", i - t + 1)
                }
            })
            .collect()
    }

    /// The plane-set file read by a model's `planes_file` (distances in mm
    /// for `radius`).
    pub fn to_toml(&self, radius: f64) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# Planes around a sphere of radius {radius} mm (Harthong et al. 2009, §5), generated by\n\
             # `densify fem random-planes --seed {}` (crates/fem/src/random_planes.rs):\n\
             # {} touching neighbours at >= {}° (smallest angle {:.3}°, |sum of their normals| = {:.4}),\n\
             # far neighbours in the largest gaps at distances {:?} R (gaps {:?}°).",
            self.seed,
            self.params.touching,
            self.params.min_separation_deg,
            self.min_separation_deg,
            self.touching_imbalance,
            self.params.far_distances,
            self.gap_deg.iter().map(|g| (g * 1000.0).round() / 1000.0).collect::<Vec<_>>()
        );
        let _ = writeln!(s, "radius = {radius:?}\nseed = {}\n", self.seed);
        for ((name, n), d) in self.names().iter().zip(&self.normals).zip(&self.distances) {
            let _ = writeln!(
                s,
                "[[planes]]\nname = \"{name}\"\nnormal = [{:?}, {:?}, {:?}]\ndistance = {:?}\nmotion = \"lattice\"\nshare = 1.0\n",
                n[0],
                n[1],
                n[2],
                d * radius
            );
        }
        s
    }
}

/// One step of a random-planes run; forces scaled by `K2 R²`.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomRow {
    pub x: f64,
    pub rho: f64,
    pub initial_min: f64,
    pub initial_mean: f64,
    pub initial_max: f64,
    pub initial_std: f64,
    pub initial_law: f64,
    /// Per far plane: FE and law.
    pub far: Vec<f64>,
    pub far_law: Vec<f64>,
    /// `|Σ F_i n_i| / max F_i`.
    pub net_force_over_max: f64,
    /// `|M| / (max F_i R)`.
    pub moment_over_max_fr: f64,
    pub shift: [f64; 3],
}

/// Touching planes: initial distance within 1e-9 R of R.
pub fn touching(cell: &UnitCell) -> Vec<bool> {
    cell.planes
        .iter()
        .map(|p| (p.distance / cell.radius - 1.0).abs() < 1e-9)
        .collect()
}

/// The per-step report of a random-planes run (module docs).
pub fn rows(
    cell: &UnitCell,
    points: &[CurvePoint],
    free: &[FreeStep],
    scale: f64,
    law: &Harthong,
) -> Vec<RandomRow> {
    let t = touching(cell);
    let r = cell.radius;
    let xs: Vec<f64> = points.iter().map(|p| p.x).collect();
    let rho = |x: f64| cell.rho(x);
    let initial_law = lattice::law_force(law, 1.0, &xs, &rho);
    let far: Vec<usize> = (0..t.len()).filter(|&i| !t[i]).collect();
    let far_law: Vec<Vec<f64>> = far
        .iter()
        .map(|&i| lattice::law_force(law, cell.planes[i].distance / r, &xs, &rho))
        .collect();
    points
        .iter()
        .zip(free)
        .enumerate()
        .map(|(k, (p, f))| {
            let init: Vec<f64> = (0..t.len())
                .filter(|&i| t[i])
                .map(|i| p.plane_forces[i] / scale)
                .collect();
            let n = init.len().max(1) as f64;
            let mean = init.iter().sum::<f64>() / n;
            let std = (init.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
            let fmax = p.plane_forces.iter().cloned().fold(0.0, f64::max);
            let ratio = |v: f64, d: f64| if d > 0.0 { v / d } else { 0.0 };
            RandomRow {
                x: p.x,
                rho: p.rho,
                initial_min: init.iter().cloned().fold(f64::INFINITY, f64::min),
                initial_mean: mean,
                initial_max: init.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
                initial_std: std,
                initial_law: initial_law[k],
                far: far.iter().map(|&i| p.plane_forces[i] / scale).collect(),
                far_law: far_law.iter().map(|v| v[k]).collect(),
                net_force_over_max: ratio(f.net_force.norm(), fmax),
                moment_over_max_fr: ratio(f.moment.norm(), fmax * r),
                shift: [f.shift.x, f.shift.y, f.shift.z],
            }
        })
        .collect()
}

/// Write the random-planes `curve.csv` (module docs).
pub fn write_curve(
    dir: &Path,
    cell: &UnitCell,
    rows: &[RandomRow],
    points: &[CurvePoint],
) -> Result<(), OutputError> {
    let names: Vec<String> = cell.planes.iter().map(|p| p.name.clone()).collect();
    let t = touching(cell);
    let far_names: Vec<&String> = names
        .iter()
        .zip(&t)
        .filter(|(_, t)| !**t)
        .map(|(n, _)| n)
        .collect();
    let mut columns: Vec<(String, Vec<f64>)> = Vec::new();
    let mut col = |name: String, f: &dyn Fn(&RandomRow) -> f64| {
        columns.push((name, rows.iter().map(f).collect()));
    };
    col("rho".into(), &|r| r.rho);
    let mut columns_planes: Vec<(String, Vec<f64>)> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            (
                format!("F_{n}_N"),
                points.iter().map(|p| p.plane_forces[i]).collect(),
            )
        })
        .collect();
    let mut rest: Vec<(String, Vec<f64>)> = Vec::new();
    let mut col2 = |name: String, f: &dyn Fn(&RandomRow) -> f64| {
        rest.push((name, rows.iter().map(f).collect()));
    };
    col2("h_over_R".into(), &|r| r.x);
    col2("lambda".into(), &|r| CellPath::lattice_factor(r.x));
    col2("F_initial_min_over_K2R2".into(), &|r| r.initial_min);
    col2("F_initial_mean_over_K2R2".into(), &|r| r.initial_mean);
    col2("F_initial_max_over_K2R2".into(), &|r| r.initial_max);
    col2("F_initial_std_over_K2R2".into(), &|r| r.initial_std);
    col2("F_initial_law_over_K2R2".into(), &|r| r.initial_law);
    for (k, n) in far_names.iter().enumerate() {
        col2(format!("F_{n}_over_K2R2"), &|r| r.far[k]);
        col2(format!("F_{n}_law_over_K2R2"), &|r| r.far_law[k]);
    }
    col2("net_force_over_max".into(), &|r| r.net_force_over_max);
    col2("moment_over_max_FR".into(), &|r| r.moment_over_max_fr);
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        col2(format!("shift_{axis}_mm"), &|r| r.shift[i]);
    }
    columns.append(&mut columns_planes);
    columns.append(&mut rest);
    columns.extend(output::diagnostic_columns(points));
    output::write_columns(&dir.join("curve.csv"), &columns)
}

/// Spread of the initial contacts at one density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub rho: f64,
    pub min: f64,
    pub mean: f64,
    pub max: f64,
    pub std: f64,
    /// Eq. 10 for an initial contact.
    pub law: f64,
    /// `(mean − law) / law`.
    pub relative_difference: f64,
}

/// Onset of a far contact, FE against criterion (7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FarOnset {
    pub plane: String,
    pub distance_over_r: f64,
    /// First step whose force exceeds [`lattice::ONSET_THRESHOLD`] of the
    /// mean initial force.
    pub fe: Option<Onset>,
    /// ρ where the plane comes closer than R.
    pub criterion_rho: f64,
}

/// What a random-planes run reports (also `random_planes.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomPlanesSummary {
    pub rho0: f64,
    pub rho_reached: f64,
    pub spread: Vec<Spread>,
    pub far: Vec<FarOnset>,
    /// Largest `|Σ F_i n_i| / max F_i` over the steps.
    pub max_net_force_over_max: f64,
    /// Largest `|M| / (max F_i R)` over the steps.
    pub max_moment_over_max_fr: f64,
    /// Largest `|c| / R` of the sphere's translation.
    pub max_shift_over_r: f64,
}

impl RandomPlanesSummary {
    pub const RHO_TARGETS: [f64; 2] = [0.8, 0.9];

    pub fn from_rows(cell: &UnitCell, rows: &[RandomRow]) -> Self {
        let rho: Vec<f64> = rows.iter().map(|r| r.rho).collect();
        let x: Vec<f64> = rows.iter().map(|r| r.x).collect();
        let get = |f: fn(&RandomRow) -> f64| rows.iter().map(f).collect::<Vec<_>>();
        let mean = get(|r| r.initial_mean);
        let spread = Self::RHO_TARGETS
            .iter()
            .filter_map(|&r0| {
                let at = |f: fn(&RandomRow) -> f64| lattice::interpolate(&rho, &get(f), r0);
                let (m, law) = (at(|r| r.initial_mean)?, at(|r| r.initial_law)?);
                Some(Spread {
                    rho: r0,
                    min: at(|r| r.initial_min)?,
                    mean: m,
                    max: at(|r| r.initial_max)?,
                    std: at(|r| r.initial_std)?,
                    law,
                    relative_difference: (m - law) / law,
                })
            })
            .collect();
        let t = touching(cell);
        let far = (0..t.len())
            .filter(|&i| !t[i])
            .enumerate()
            .map(|(k, i)| {
                let d = cell.planes[i].distance / cell.radius;
                let f: Vec<f64> = rows.iter().map(|r| r.far[k]).collect();
                FarOnset {
                    plane: cell.planes[i].name.clone(),
                    distance_over_r: d,
                    fe: lattice::onset(&x, &rho, &f, &mean),
                    criterion_rho: cell.rho(lattice::detection_x(d)),
                }
            })
            .collect();
        RandomPlanesSummary {
            rho0: cell.rho(0.0),
            rho_reached: rho.last().copied().unwrap_or(0.0),
            spread,
            far,
            max_net_force_over_max: rows
                .iter()
                .map(|r| r.net_force_over_max)
                .fold(0.0, f64::max),
            max_moment_over_max_fr: rows
                .iter()
                .map(|r| r.moment_over_max_fr)
                .fold(0.0, f64::max),
            max_shift_over_r: rows
                .iter()
                .map(|r| Vector3::from(r.shift).norm() / cell.radius)
                .fold(0.0, f64::max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_volume_is_exact() {
        let normals: Vec<Vector3<f64>> = (0..3)
            .flat_map(|i| {
                let mut e = Vector3::zeros();
                e[i] = 1.0;
                [e, -e]
            })
            .collect();
        let v = polyhedron_volume(&normals, &[1.5, 2.0, 1.0, 3.0, 0.5, 2.5]).unwrap();
        assert!((v - 3.5 * 4.0 * 3.0).abs() < 1e-12, "{v}");
        // Without the −z plane the set is unbounded.
        assert_eq!(
            polyhedron_volume(&normals[..5], &[1.5, 2.0, 1.0, 3.0, 0.5]),
            None
        );
    }

    #[test]
    fn generated_sets_are_seeded_dense_and_bounded() {
        let p = PlaneSetParams::default();
        let a = generate(7, &p).unwrap();
        assert_eq!(a, generate(7, &p).unwrap());
        assert_ne!(a.normals, generate(8, &p).unwrap().normals);
        assert_eq!(a.normals.len(), 14);
        assert!(a.min_separation_deg >= 60.0, "{}", a.min_separation_deg);
        for n in &a.normals {
            assert!((Vector3::from(*n).norm() - 1.0).abs() < 1e-12);
        }
        // The far planes sit in gaps and cut the 12-plane polyhedron: the
        // volume with them is smaller than without.
        let normals: Vec<Vector3<f64>> = a.normals.iter().map(|n| Vector3::from(*n)).collect();
        let v14 = polyhedron_volume(&normals, &a.distances).unwrap();
        let v13 = polyhedron_volume(&normals[..13], &a.distances[..13]).unwrap();
        let v12 = polyhedron_volume(&normals[..12], &a.distances[..12]).unwrap();
        assert!(v14 < v13 && v13 < v12, "{v12} {v13} {v14}");
        assert!(
            a.gap_deg.iter().all(|g| *g > 30.0 && *g < 60.0),
            "{:?}",
            a.gap_deg
        );
        let bad = PlaneSetParams {
            far_distances: vec![0.9],
            ..PlaneSetParams::default()
        };
        assert!(generate(1, &bad)
            .unwrap_err()
            .to_string()
            .contains("far_distances = 0.9"));
    }
}
