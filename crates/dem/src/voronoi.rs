//! Radical (power) Voronoi cells of spheres, clipped by the walls or built
//! through periodic images, and the per-sphere relative density ρ_i = V_i / V_cell
//! of the paper's §3.2 (Fig. 4a).
//!
//! The radical cell of sphere i (centre c_i, radius r_i) is the set of points
//! whose power distance `|x − c_i|² − r_i²` is smallest for i. Against one
//! neighbour j at branch vector `d = c_j − c_i` it is the half-space
//!
//! ```text
//! y · n ≤ t,   y = x − c_i,   n = d/|d|,   t = (|d|² + r_i² − r_j²) / (2|d|),
//! ```
//!
//! the radical plane, which for equal spheres is the bisector, and for two
//! overlapping spheres passes through their circle of intersection: the
//! "contact plane" of the paper. The cells of all spheres tile the domain
//! exactly, whatever the radii and overlaps.
//!
//! # Algorithm (per sphere)
//! 1. Start from a convex polyhedron known to contain the cell: the wall box,
//!    or in a periodic cell the cuboid `c_i ± L/2`, which the sphere's own
//!    images `c_i ± L_a e_a` cut exactly.
//! 2. Collect the neighbours (and images) within the range `r_v` and sort them
//!    by distance (ties by index and branch vector, so the result is deterministic);
//!    in practice shell by shell ([`Tessellation::cell_into`]), which clips
//!    in the same order but never sorts the far candidates.
//! 3. Clip the polyhedron by each radical half-space in turn (below). Stop as
//!    soon as the next neighbour cannot cut: with `R_v` the largest vertex
//!    distance from c_i, a neighbour at distance D has
//!    `t ≥ t_min(D) = (D² + r_i² − r_max²)/(2D)`, increasing in D, so once
//!    `t_min(D) ≥ R_v` no farther sphere reaches the cell.
//! 4. If the candidates run out first and `t_min(r_v) < R_v`, a sphere beyond
//!    the range could still cut the cell: report [`VoronoiError::Unresolved`]
//!    naming the sphere, rather than returning a truncated cell.
//! 5. The volume is exact (see [`densify_law::polyhedron`]).
//!
//! # Clipping
//! The convex polyhedron, its half-space clipping and exact volume live in
//! [`densify_law::polyhedron`] (shared with the FE unit cells); steps 3–4 for
//! one sphere are [`densify_law::radical_cell`], which the LAMMPS plugin
//! calls through the C ABI.

use crate::cell_list::CellList;
use crate::{Domain, Vec3};
pub use densify_law::polyhedron::ConvexPolyhedron as Polyhedron;
use densify_law::radical_cell::{clip_sorted, t_min, Candidate, Clipping};
use rayon::prelude::*;

/// Errors of the radical tessellation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VoronoiError {
    #[error(
        "radical cell of sphere {sphere} is not closed by its neighbours within range \
         {range:.4} mm (a vertex lies {vertex:.4} mm from the centre): increase the range"
    )]
    Unresolved {
        sphere: usize,
        range: f64,
        vertex: f64,
    },
}

/// Spheres to tessellate: centres, radii and the domain.
#[derive(Debug, Clone, Copy)]
pub struct Spheres<'a> {
    pub positions: &'a [Vec3],
    pub radii: &'a [f64],
    pub domain: &'a Domain,
}

/// The default neighbour range: 2.5 mean spacings plus the largest diameter.
pub fn default_range(s: Spheres) -> f64 {
    let spacing = (s.domain.volume() / s.positions.len().max(1) as f64).cbrt();
    2.5 * spacing + 2.0 * s.radii.iter().fold(0.0f64, |m, &r| m.max(r))
}

/// A tessellation context: the cell list built once for all cells.
pub struct Tessellation<'a> {
    spheres: Spheres<'a>,
    range: f64,
    /// Radius of the first neighbour shell (step 2).
    shell: f64,
    r_max: f64,
    list: CellList,
}

/// Per-thread buffers of [`Tessellation::cell_into`]: the polyhedron being
/// clipped and the candidate list. Reusing one across cells avoids any
/// allocation once the buffers have grown.
#[derive(Debug, Clone, Default)]
pub struct CellWorkspace {
    pub poly: Polyhedron,
    /// The spheres whose radical planes cut the last cell, in clipping order
    /// (an index may repeat through periodic images).
    pub cutters: Vec<u32>,
    near: Vec<Candidate>,
}

impl<'a> Tessellation<'a> {
    /// Prepare the cells of `spheres` with neighbour range `range`.
    pub fn new(spheres: Spheres<'a>, range: f64) -> Self {
        let r_max = spheres.radii.iter().fold(0.0f64, |m, &r| m.max(r));
        let n = spheres.positions.len().max(1);
        let spacing = (spheres.domain.volume() / n as f64).cbrt();
        let shell = (1.2 * spacing + r_max).min(range);
        let list = CellList::new(spheres.positions, spheres.domain, 0.5 * shell);
        Tessellation {
            spheres,
            range,
            shell,
            r_max,
            list,
        }
    }

    /// `t_min(D)` of step 3 for sphere radius `ri`.
    fn t_min(&self, dist: f64, ri: f64) -> f64 {
        t_min(dist, ri, self.r_max)
    }

    /// The radical cell of sphere `i`, relative to its centre (steps 1–4).
    pub fn cell(&self, i: usize) -> Result<Polyhedron, VoronoiError> {
        let mut ws = CellWorkspace::default();
        self.cell_into(i, &mut ws)?;
        Ok(ws.poly)
    }

    /// The radical cell of sphere `i` into `ws.poly` (steps 1–4).
    ///
    /// The candidates are gathered in shells `[r_k, r_{k+1})` (`r_1` =
    /// 1.2 mean spacings plus the largest radius, then the distance beyond which
    /// no sphere can cut the current cell, at most the range), each sorted
    /// by distance (ties by index and branch vector). Since every shell lies beyond
    /// the previous one, the planes are clipped in exactly the order of one
    /// sort over the whole range, so the cell is the same; only the
    /// candidates past the stopping distance are never sorted.
    pub fn cell_into(&self, i: usize, ws: &mut CellWorkspace) -> Result<(), VoronoiError> {
        let Spheres {
            positions,
            radii,
            domain,
        } = self.spheres;
        let (p, ri) = (positions[i], radii[i]);
        if domain.is_periodic() {
            let half = domain.lengths() * 0.5;
            ws.poly.set_cuboid(-half, half);
        } else {
            ws.poly.set_cuboid(domain.lo - p, domain.hi - p);
        }
        let scale = domain.lengths().max_abs();
        ws.cutters.clear();
        let mut reach = ws.poly.max_vertex_distance();
        let (mut lo, mut hi) = (0.0f64, self.shell);
        loop {
            ws.near.clear();
            let lo2 = lo * lo;
            self.list.for_each_within(positions, p, hi, |j, d, shift| {
                let d2 = d.norm2();
                if d2 >= lo2 && !(j == i && shift == [0, 0, 0]) {
                    ws.near.push(Candidate {
                        d,
                        d2,
                        radius: radii[j],
                        key: j as u64,
                    });
                }
            });
            ws.near.sort_unstable_by(Candidate::order);
            let cutters = &mut ws.cutters;
            match clip_sorted(&mut ws.poly, ri, self.r_max, scale, reach, &ws.near, |c| {
                cutters.push(c.key as u32)
            }) {
                Clipping::Closed => return Ok(()),
                Clipping::Open { reach: r } => reach = r,
            }
            if hi >= self.range {
                break;
            }
            if self.t_min(hi, ri) >= reach {
                return Ok(());
            }
            // t_min(D) = reach at D = reach + √(reach² − r_i² + r_max²).
            let stop = reach + (reach * reach - ri * ri + self.r_max * self.r_max).sqrt();
            lo = hi;
            hi = (stop * 1.01).max(1.5 * hi).min(self.range);
        }
        if self.t_min(self.range, ri) < reach {
            return Err(VoronoiError::Unresolved {
                sphere: i,
                range: self.range,
                vertex: reach,
            });
        }
        Ok(())
    }

    /// Volumes of all cells, computed in parallel into an index-ordered Vec
    /// (one [`CellWorkspace`] per worker).
    pub fn volumes(&self) -> Result<Vec<f64>, VoronoiError> {
        (0..self.spheres.positions.len())
            .into_par_iter()
            .with_min_len(64)
            .map_init(CellWorkspace::default, |ws, i| {
                self.cell_into(i, ws).map(|()| ws.poly.volume())
            })
            .collect()
    }
}

/// Volume and cutting neighbours of one cell.
pub type CellResult = (f64, Vec<u32>);

impl Tessellation<'_> {
    /// Volumes and cutting neighbours of the cells `which`, in parallel, in
    /// the order of `which` (for the incremental update of the solver).
    pub fn cells_with_cutters(&self, which: &[usize]) -> Result<Vec<CellResult>, VoronoiError> {
        which
            .par_iter()
            .with_min_len(16)
            .map_init(CellWorkspace::default, |ws, &i| {
                self.cell_into(i, ws)
                    .map(|()| (ws.poly.volume(), ws.cutters.clone()))
            })
            .collect()
    }
}

/// Volumes of the radical cells of all spheres, with the default range.
pub fn cell_volumes(spheres: Spheres) -> Result<Vec<f64>, VoronoiError> {
    Tessellation::new(spheres, default_range(spheres)).volumes()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::packing::{lattice, random_sequential, Lattice};
    use crate::BoundaryKind;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn spheres(p: &crate::Packing) -> Spheres<'_> {
        Spheres {
            positions: &p.positions,
            radii: &p.radii,
            domain: &p.domain,
        }
    }

    fn lattice_cell(kind: Lattice) -> (Polyhedron, f64, usize) {
        let p = lattice(kind, 1.0, [1, 1, 1], BoundaryKind::Periodic).unwrap();
        let t = Tessellation::new(spheres(&p), default_range(spheres(&p)));
        let a = p.domain.lengths()[0];
        let cells: Vec<Polyhedron> = (0..p.positions.len()).map(|i| t.cell(i).unwrap()).collect();
        for c in &cells[1..] {
            assert!((c.volume() - cells[0].volume()).abs() < 1e-12 * a.powi(3));
        }
        (cells[0].clone(), a, p.positions.len())
    }

    #[test]
    fn sc_cell_is_the_cube() {
        let (c, a, n) = lattice_cell(Lattice::Sc);
        assert_eq!(n, 1);
        assert!((c.volume() - a.powi(3)).abs() < 1e-12 * a.powi(3));
        assert_eq!((c.face_count(), c.vertex_count(1e-9)), (6, 8));
    }

    #[test]
    fn bcc_cell_is_the_truncated_octahedron() {
        let (c, a, n) = lattice_cell(Lattice::Bcc);
        assert_eq!(n, 2);
        assert!((c.volume() - a.powi(3) / 2.0).abs() < 1e-12 * a.powi(3));
        // 8 hexagons + 6 squares, 24 vertices.
        assert_eq!((c.face_count(), c.vertex_count(1e-9)), (14, 24));
        let hexagons = c.faces().iter().filter(|f| f.len() == 6).count();
        assert_eq!(hexagons, 8);
    }

    #[test]
    fn fcc_cell_is_the_rhombic_dodecahedron() {
        let (c, a, n) = lattice_cell(Lattice::Fcc);
        assert_eq!(n, 4);
        assert!((c.volume() - a.powi(3) / 4.0).abs() < 1e-12 * a.powi(3));
        assert_eq!((c.face_count(), c.vertex_count(1e-9)), (12, 14));
        assert!(c.faces().iter().all(|f| f.len() == 4));
    }

    fn tiling_error(boundary: BoundaryKind, spread: f64, seed: u64) -> f64 {
        let p = random_sequential(200, 1.0, spread, 0.25, boundary, seed).unwrap();
        let v: f64 = cell_volumes(spheres(&p)).unwrap().iter().sum();
        (v - p.domain.volume()).abs() / p.domain.volume()
    }

    #[test]
    fn cells_tile_a_box_with_walls() {
        for seed in 0..3 {
            let e = tiling_error(BoundaryKind::Walls, 0.0, seed);
            eprintln!("walls, seed {seed}: tiling error {e:.2e}");
            assert!(e < 1e-9, "seed {seed}: {e:e}");
        }
    }

    #[test]
    fn polydisperse_cells_tile_a_periodic_cell() {
        for seed in 0..3 {
            let e = tiling_error(BoundaryKind::Periodic, 0.5, seed);
            eprintln!("periodic polydisperse, seed {seed}: tiling error {e:.2e}");
            assert!(e < 1e-9, "seed {seed}: {e:e}");
        }
    }

    #[test]
    fn overlapping_spheres_still_tile() {
        let mut p = random_sequential(100, 1.0, 0.4, 0.2, BoundaryKind::Walls, 9).unwrap();
        for r in &mut p.radii {
            *r *= 1.3;
        }
        let v: f64 = cell_volumes(spheres(&p)).unwrap().iter().sum();
        assert!((v - p.domain.volume()).abs() < 1e-9 * p.domain.volume());
    }

    /// Independent check: Monte Carlo assignment of random points to the
    /// sphere of least power distance (brute force over spheres and images).
    /// With M samples the volume fraction f has standard error √(f(1−f)/M);
    /// every cell must agree within 5 standard errors.
    #[test]
    fn polydisperse_cells_match_monte_carlo() {
        for boundary in [BoundaryKind::Walls, BoundaryKind::Periodic] {
            let p = random_sequential(12, 1.0, 0.6, 0.15, boundary, 3).unwrap();
            let volumes = cell_volumes(spheres(&p)).unwrap();
            let counts = monte_carlo_counts(&p, 200_000, 11);
            let (v_box, m) = (p.domain.volume(), 200_000.0);
            for (i, (&v, &c)) in volumes.iter().zip(&counts).enumerate() {
                let f = v / v_box;
                let sigma = (f * (1.0 - f) / m).sqrt();
                let z = (c as f64 / m - f).abs() / sigma;
                assert!(z < 5.0, "{boundary} sphere {i}: f = {f}, z = {z}");
            }
        }
    }

    fn monte_carlo_counts(p: &crate::Packing, samples: usize, seed: u64) -> Vec<usize> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (lo, l) = (p.domain.lo, p.domain.lengths());
        let images: Vec<Vec3> = if p.domain.is_periodic() {
            (0..27)
                .map(|k| {
                    let s = [k % 3, (k / 3) % 3, k / 9].map(|c| c as f64 - 1.0);
                    Vec3([0, 1, 2].map(|a| s[a] * l[a]))
                })
                .collect()
        } else {
            vec![Vec3::ZERO]
        };
        let mut counts = vec![0usize; p.positions.len()];
        for _ in 0..samples {
            let x = lo + Vec3([0, 1, 2].map(|a| rng.gen::<f64>() * l[a]));
            let best = (0..p.positions.len())
                .map(|i| {
                    let pow = images
                        .iter()
                        .map(|&s| (x - p.positions[i] - s).norm2())
                        .fold(f64::INFINITY, f64::min)
                        - p.radii[i] * p.radii[i];
                    (pow, i)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap()
                .1;
            counts[best] += 1;
        }
        counts
    }

    #[test]
    fn a_short_range_is_detected_and_names_the_sphere() {
        let p = random_sequential(50, 1.0, 0.0, 0.2, BoundaryKind::Periodic, 5).unwrap();
        let t = Tessellation::new(spheres(&p), 1.5);
        let e = t.volumes().unwrap_err();
        let VoronoiError::Unresolved { sphere, .. } = e.clone();
        assert!(e.to_string().contains(&format!("sphere {sphere}")), "{e}");
    }
}
