//! The radical (power) cell of one sphere, clipped from a containing box by
//! the radical planes of its neighbours: the per-sphere step shared by
//! densify's DEM tessellation (`densify_dem::voronoi`) and, through the C
//! ABI, the LAMMPS plugin's cells (docs/design.md §12).
//!
//! Against a neighbour at branch vector `d` (from the sphere's centre) with
//! radius `r_j`, the cell of sphere `i` (radius `r_i`) is the half-space
//! `y · n ≤ t`, `n = d/|d|`, `t = (|d|² + r_i² − r_j²)/(2|d|)`. A neighbour
//! at distance `D` has `t ≥ t_min(D) = (D² + r_i² − r_max²)/(2D)`, which
//! increases with `D`; so once `t_min(D)` reaches the largest vertex
//! distance of the cell so far (its reach), no farther sphere can cut it.
//!
//! # Algorithm ([`clip_sorted`])
//! 1. Take the candidates in order of distance.
//! 2. Stop (the cell is closed) as soon as `t_min(D) ≥ reach`.
//! 3. Otherwise clip by the neighbour's radical half-space; when the cell
//!    changed, update the reach.
//! 4. If the candidates run out first, report the reach: a caller with
//!    more candidates beyond its range goes on, and one without checks
//!    `t_min(range) ≥ reach` ([`radical_cell`]).
//!
//! The result depends only on the candidates and their order, not on where
//! they came from: [`radical_cell`] sorts by distance, ties by a caller's key
//! and then the branch vector, so two callers that gather the same
//! candidates in any order (two MPI decompositions of one packing) get the
//! same cell to the last bit.

use crate::polyhedron::{ConvexPolyhedron, Vec3};
use std::cmp::Ordering;

/// `t_min(D)` of the module docs: the least radical-plane distance of a
/// sphere at distance `dist` from a sphere of radius `ri`, among spheres of
/// radius at most `r_max`.
pub fn t_min(dist: f64, ri: f64, r_max: f64) -> f64 {
    (dist * dist + ri * ri - r_max * r_max) / (2.0 * dist)
}

/// How [`clip_sorted`] ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clipping {
    /// A candidate was too far to cut: the cell is final.
    Closed,
    /// The candidates ran out; the cell's reach (largest vertex distance).
    Open { reach: f64 },
}

/// A neighbour candidate: branch vector from the sphere's centre, its
/// squared length, radius and a caller's tie-break key (an index or tag).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub d: Vec3,
    pub d2: f64,
    pub radius: f64,
    pub key: u64,
}

impl Candidate {
    pub fn new(d: Vec3, radius: f64, key: u64) -> Self {
        Candidate {
            d,
            d2: d.norm2(),
            radius,
            key,
        }
    }

    /// Distance, then key, then the branch vector's components.
    pub fn order(&self, o: &Candidate) -> Ordering {
        self.d2
            .total_cmp(&o.d2)
            .then(self.key.cmp(&o.key))
            .then_with(|| (0..3).fold(Ordering::Equal, |c, a| c.then(self.d[a].total_cmp(&o.d[a]))))
    }
}

/// Steps 1–4 over `sorted` (increasing distance), clipping `poly` (relative
/// to the sphere's centre) of size `scale` (the clipping tolerances); `cut`
/// receives the position in `sorted` of each candidate whose plane changed
/// the cell, and `reach` is the cell's reach on entry.
pub fn clip_sorted<'c>(
    poly: &mut ConvexPolyhedron,
    ri: f64,
    r_max: f64,
    scale: f64,
    mut reach: f64,
    sorted: impl IntoIterator<Item = &'c Candidate>,
    mut cut: impl FnMut(&Candidate),
) -> Clipping {
    for c in sorted {
        let dist = c.d2.sqrt();
        if t_min(dist, ri, r_max) >= reach {
            return Clipping::Closed;
        }
        let t = (c.d2 + ri * ri - c.radius * c.radius) / (2.0 * dist);
        if poly.clip(c.d * (1.0 / dist), t, scale) {
            reach = poly.max_vertex_distance();
            cut(c);
        }
    }
    Clipping::Open { reach }
}

/// The radical cell of a sphere cannot be closed by the given candidates.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "the radical cell is not closed by the neighbours within range {range:.4} mm \
     (a vertex lies {reach:.4} mm from the centre): increase the range"
)]
pub struct Unresolved {
    pub range: f64,
    pub reach: f64,
}

/// The radical cell of a sphere of radius `ri` into `poly`: the box `[lo,
/// hi]` (relative to the centre: the walls, or `±L/2` along a periodic
/// axis) clipped by `candidates` (every sphere and periodic image within
/// `range` of the centre, in any order; sorted here), among spheres of
/// radius at most `r_max`. Returns the cell's volume.
pub fn radical_cell(
    poly: &mut ConvexPolyhedron,
    ri: f64,
    r_max: f64,
    range: f64,
    lo: Vec3,
    hi: Vec3,
    candidates: &mut [Candidate],
) -> Result<f64, Unresolved> {
    poly.set_cuboid(lo, hi);
    let scale = (hi - lo).max_abs();
    candidates.sort_unstable_by(Candidate::order);
    let reach = poly.max_vertex_distance();
    match clip_sorted(poly, ri, r_max, scale, reach, candidates.iter(), |_| {}) {
        Clipping::Open { reach } if t_min(range, ri, r_max) < reach => {
            Err(Unresolved { range, reach })
        }
        _ => Ok(poly.volume()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Six unit spheres on the axes at distance 2 around a unit sphere, in
    /// a box of half-width 3: the cube of side 2.
    fn six_neighbours() -> Vec<Candidate> {
        (0..6)
            .map(|k| {
                Candidate::new(
                    Vec3::axis(k / 2, if k % 2 == 0 { 2.0 } else { -2.0 }),
                    1.0,
                    k as u64,
                )
            })
            .collect()
    }

    #[test]
    fn six_equal_neighbours_cut_the_cube_of_the_simple_cubic_cell() {
        let mut poly = ConvexPolyhedron::default();
        let (lo, hi) = (Vec3::new(-3.0, -3.0, -3.0), Vec3::new(3.0, 3.0, 3.0));
        let v = radical_cell(&mut poly, 1.0, 1.0, 4.0, lo, hi, &mut six_neighbours()).unwrap();
        assert!((v - 8.0).abs() < 1e-12, "{v}");
    }

    #[test]
    fn a_larger_neighbour_moves_its_radical_plane_towards_the_sphere() {
        // t = (D² + r_i² − r_j²)/(2D): D = 2, r_i = 1, r_j = 1.5 → t = 0.6875.
        let mut poly = ConvexPolyhedron::default();
        let mut c = six_neighbours();
        c[0].radius = 1.5;
        let (lo, hi) = (Vec3::new(-3.0, -3.0, -3.0), Vec3::new(3.0, 3.0, 3.0));
        let v = radical_cell(&mut poly, 1.0, 1.5, 5.0, lo, hi, &mut c).unwrap();
        assert!((v - 4.0 * (1.0 + 0.6875)).abs() < 1e-12, "{v}");
    }

    #[test]
    fn the_cell_does_not_depend_on_the_order_of_the_candidates() {
        // Twelve FCC neighbours plus far ones, in two orders: the same bits.
        let mut c: Vec<Candidate> = vec![];
        let mut key = 0;
        for x in -2i32..=2 {
            for y in -2i32..=2 {
                for z in -2i32..=2 {
                    if (x + y + z) % 2 == 0 && (x, y, z) != (0, 0, 0) {
                        let d = Vec3::new(x as f64, y as f64, z as f64) * 0.75;
                        c.push(Candidate::new(d, 0.5 + 0.01 * (key % 7) as f64, key));
                        key += 1;
                    }
                }
            }
        }
        let (lo, hi) = (Vec3::new(-4.0, -4.0, -4.0), Vec3::new(4.0, 4.0, 4.0));
        let mut poly = ConvexPolyhedron::default();
        let a = radical_cell(&mut poly, 0.5, 0.56, 3.0, lo, hi, &mut c.clone()).unwrap();
        c.reverse();
        c.rotate_left(17);
        let b = radical_cell(&mut poly, 0.5, 0.56, 3.0, lo, hi, &mut c).unwrap();
        assert_eq!(a.to_bits(), b.to_bits());
        // The FCC cell: the rhombic dodecahedron of volume 2 a³ for
        // neighbour distance a √2, up to the radius spread's shift.
        assert!(a > 0.0 && a < 8.0 * 8.0 * 8.0);
    }

    #[test]
    fn too_few_candidates_are_reported_with_the_reach() {
        let mut poly = ConvexPolyhedron::default();
        let mut c = six_neighbours();
        c.truncate(5);
        let (lo, hi) = (Vec3::new(-3.0, -3.0, -3.0), Vec3::new(3.0, 3.0, 3.0));
        let e = radical_cell(&mut poly, 1.0, 1.0, 2.5, lo, hi, &mut c).unwrap_err();
        assert_eq!(e.range, 2.5);
        assert!(e.reach > 3.0, "{e:?}");
    }
}
