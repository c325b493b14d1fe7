//! Neighbour search with a uniform cell list, through periodic images.
//!
//! # Algorithm
//! 1. Divide the domain into `d_a = ⌊L_a / c⌋` cells per axis (at least one),
//!    `c` the requested minimum cell size; coarsen while the grid would hold
//!    more than `8 N + 64` cells, so a few spheres in a big box stay cheap.
//! 2. Bin the points (compressed-row storage: one `starts` offset per cell, the
//!    point indices sorted by cell). Wall domains clamp points outside the box
//!    into the boundary cells; periodic domains wrap them, remembering the
//!    image count `n_j = ⌊(x_j − lo)/L⌋` of each point.
//! 3. A query at `p` with range `r` visits the `2m_a + 1` cells per axis around
//!    the cell of `p`, `m_a = ⌈r / c_a⌉`. In a periodic domain a visited cell
//!    index `k` outside `[0, d_a)` is the cell `k mod d_a` seen through the
//!    image `⌊k / d_a⌋`; consecutive unwrapped cells are distinct, so every
//!    image of every point within range is visited exactly once, even when
//!    the range exceeds the cell (a one-sphere lattice cell sees its own
//!    images).
//! 4. Each hit is reported with the integer shift `s` such that the image is
//!    `x_j + s ∘ L` *in the frame of the caller's unwrapped coordinates*:
//!    `s = k_wrap + n_p − n_j`. Positions are never wrapped by the solver, so
//!    the shift of a physical pair never changes and can key its history.
//!
//! Cost: O(N) to build, O(points in the visited cells) per query.

use crate::{Domain, Vec3};

/// An integer periodic image shift.
pub type Shift = [i32; 3];

/// A cell list over a set of points in a domain.
#[derive(Debug, Clone)]
pub struct CellList {
    domain: Domain,
    dims: [usize; 3],
    size: Vec3,
    starts: Vec<usize>,
    items: Vec<u32>,
    images: Vec<Shift>,
}

impl CellList {
    /// Build the list (steps 1–2) with cells at least `min_cell` wide.
    pub fn new(points: &[Vec3], domain: &Domain, min_cell: f64) -> Self {
        let lengths = domain.lengths();
        let cap = 8 * points.len() + 64;
        let mut c = min_cell.max(1e-300);
        let dims = loop {
            let dims = [0, 1, 2].map(|a| ((lengths[a] / c).floor() as usize).max(1));
            if dims.iter().product::<usize>() <= cap {
                break dims;
            }
            c *= 1.26;
        };
        let size = Vec3([0, 1, 2].map(|a| lengths[a] / dims[a] as f64));
        let mut list = CellList {
            domain: *domain,
            dims,
            size,
            starts: vec![0; dims.iter().product::<usize>() + 1],
            items: vec![0; points.len()],
            images: Vec::with_capacity(points.len()),
        };
        let cells: Vec<usize> = points
            .iter()
            .map(|&p| {
                let (cell, image) = list.locate(p);
                list.images.push(image);
                list.flat(cell)
            })
            .collect();
        for &k in &cells {
            list.starts[k + 1] += 1;
        }
        for k in 0..list.starts.len() - 1 {
            list.starts[k + 1] += list.starts[k];
        }
        let mut fill = list.starts.clone();
        for (i, &k) in cells.iter().enumerate() {
            list.items[fill[k]] = i as u32;
            fill[k] += 1;
        }
        list
    }

    /// Cell coordinates of `p` and its image count (zero for walls).
    fn locate(&self, p: Vec3) -> ([usize; 3], Shift) {
        let mut cell = [0usize; 3];
        let mut image = [0i32; 3];
        for a in 0..3 {
            let t = (p[a] - self.domain.lo[a]) / self.size[a];
            let k = t.floor() as i64;
            let d = self.dims[a] as i64;
            if self.domain.is_periodic() {
                image[a] = k.div_euclid(d) as i32;
                cell[a] = k.rem_euclid(d) as usize;
            } else {
                cell[a] = k.clamp(0, d - 1) as usize;
            }
        }
        (cell, image)
    }

    fn flat(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Call `f(j, disp, shift)` for every point (or periodic image) `j` with
    /// `|disp| < range`, `disp = x_j + shift ∘ L − p` (steps 3–4). The point
    /// at `p` itself is reported too (with zero displacement); callers skip it.
    pub fn for_each_within(
        &self,
        points: &[Vec3],
        p: Vec3,
        range: f64,
        mut f: impl FnMut(usize, Vec3, Shift),
    ) {
        let (cell, image_p) = self.locate(p);
        let lengths = self.domain.lengths();
        let periodic = self.domain.is_periodic();
        let mut span = [(0i64, 0i64); 3];
        for a in 0..3 {
            let m = (range / self.size[a]).ceil() as i64;
            let (c, d) = (cell[a] as i64, self.dims[a] as i64);
            span[a] = if periodic {
                (c - m, c + m)
            } else {
                ((c - m).max(0), (c + m).min(d - 1))
            };
        }
        let r2 = range * range;
        for kz in span[2].0..=span[2].1 {
            for ky in span[1].0..=span[1].1 {
                for kx in span[0].0..=span[0].1 {
                    let k = [kx, ky, kz];
                    let mut wrapped = [0usize; 3];
                    let mut wrap = [0i32; 3];
                    for a in 0..3 {
                        let d = self.dims[a] as i64;
                        wrapped[a] = k[a].rem_euclid(d) as usize;
                        wrap[a] = k[a].div_euclid(d) as i32;
                    }
                    let flat = self.flat(wrapped);
                    for &j in &self.items[self.starts[flat]..self.starts[flat + 1]] {
                        let j = j as usize;
                        let nj = self.images[j];
                        let shift = [0, 1, 2].map(|a| wrap[a] + image_p[a] - nj[a]);
                        let image = Vec3([0, 1, 2].map(|a| shift[a] as f64 * lengths[a]));
                        let disp = points[j] + image - p;
                        if disp.norm2() < r2 {
                            f(j, disp, shift);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_points(n: usize, l: f64, seed: u64) -> Vec<Vec3> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| Vec3([0; 3].map(|_| rng.gen_range(0.0..l))))
            .collect()
    }

    /// Brute force over explicit images −2..=2 per axis.
    fn brute(points: &[Vec3], d: &Domain, p: Vec3, r: f64) -> Vec<(usize, Shift)> {
        let l = d.lengths();
        let mut out = vec![];
        for (j, &q) in points.iter().enumerate() {
            for sx in -2..=2 {
                for sy in -2..=2 {
                    for sz in -2..=2 {
                        let s = [sx, sy, sz];
                        if !d.is_periodic() && s != [0, 0, 0] {
                            continue;
                        }
                        let img = Vec3([0, 1, 2].map(|a| s[a] as f64 * l[a]));
                        if (q + img - p).norm2() < r * r {
                            out.push((j, s));
                        }
                    }
                }
            }
        }
        out.sort();
        out
    }

    fn query(list: &CellList, pts: &[Vec3], p: Vec3, r: f64) -> Vec<(usize, Shift)> {
        let mut out = vec![];
        list.for_each_within(pts, p, r, |j, _, s| out.push((j, s)));
        out.sort();
        out
    }

    #[test]
    fn matches_brute_force_with_walls_and_periodic() {
        let pts = random_points(300, 5.0, 1);
        for d in [
            Domain::walls(Vec3::ZERO, Vec3::new(5.0, 5.0, 5.0)),
            Domain::periodic(Vec3::ZERO, Vec3::new(5.0, 5.0, 5.0)),
        ] {
            let list = CellList::new(&pts, &d, 0.7);
            for &p in pts.iter().take(40) {
                assert_eq!(query(&list, &pts, p, 0.9), brute(&pts, &d, p, 0.9));
            }
        }
    }

    #[test]
    fn a_lone_point_sees_its_own_images_once() {
        let d = Domain::periodic(Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0));
        let pts = [Vec3::new(0.5, 0.5, 0.5)];
        let list = CellList::new(&pts, &d, 2.0);
        // Images within 1.5: itself, 6 faces, 12 edges (√2); corners are at √3.
        assert_eq!(query(&list, &pts, pts[0], 1.5).len(), 19);
    }

    #[test]
    fn shifts_are_relative_to_unwrapped_coordinates() {
        let d = Domain::periodic(Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0));
        // Point 1 has drifted one period out of the box in x.
        let pts = [Vec3::new(0.05, 0.5, 0.5), Vec3::new(1.95, 0.5, 0.5)];
        let list = CellList::new(&pts, &d, 0.3);
        let mut hits = vec![];
        list.for_each_within(&pts, pts[0], 0.2, |j, disp, s| hits.push((j, disp, s)));
        let (j, disp, s) = *hits.iter().find(|h| h.0 == 1).unwrap();
        assert_eq!((j, s), (1, [-2, 0, 0]));
        assert!((disp[0] + 0.1).abs() < 1e-12);
    }
}
