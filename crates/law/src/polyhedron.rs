//! A convex polyhedron clipped by half-spaces, with its exact volume, and the
//! small 3-vector it is built on.
//!
//! Used by the DEM for radical Voronoi cells (a cuboid clipped by the radical
//! planes of the neighbours) and by the FE unit cells for the volume of the
//! polyhedron bounded by the contact planes.
//!
//! # Clipping a polyhedron by a half-space
//! The polyhedron is a list of faces, each a counter-clockwise polygon seen
//! from outside. Vertices with signed distance `s = y·n − t ≤ ε` are inside
//! (ε = 1e-12 of the polyhedron size, so a plane through an existing face or
//! vertex changes nothing). Each face is clipped by Sutherland–Hodgman; the
//! crossing points are collected, merged when closer than 1e-10 of the size
//! (each is found by both faces sharing the edge), ordered by angle about
//! their centroid in the plane and closed into the new face with outward
//! normal `n`.
//!
//! # Volume
//! `V = Σ_faces Σ_fan (1/6) v0 · (v_k × v_{k+1})`, exact for a closed polyhedron
//! whatever the origin.

use std::ops::{Add, AddAssign, Index, IndexMut, Mul, Neg, Sub, SubAssign};

/// A point or vector in ℝ³ (mm).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec3(pub [f64; 3]);

impl Vec3 {
    pub const ZERO: Vec3 = Vec3([0.0; 3]);

    #[inline]
    pub fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3([x, y, z])
    }

    /// The unit vector along `axis` (0, 1, 2), times `s`.
    #[inline]
    pub fn axis(axis: usize, s: f64) -> Self {
        let mut v = Vec3::ZERO;
        v.0[axis] = s;
        v
    }

    #[inline]
    pub fn dot(self, o: Vec3) -> f64 {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }

    #[inline]
    pub fn cross(self, o: Vec3) -> Vec3 {
        let [a, b, c] = self.0;
        let [d, e, f] = o.0;
        Vec3([b * f - c * e, c * d - a * f, a * e - b * d])
    }

    #[inline]
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }

    #[inline]
    pub fn norm(self) -> f64 {
        self.norm2().sqrt()
    }

    /// Component-wise product.
    #[inline]
    pub fn mul_elem(self, o: Vec3) -> Vec3 {
        Vec3([self.0[0] * o.0[0], self.0[1] * o.0[1], self.0[2] * o.0[2]])
    }

    /// Largest absolute component.
    #[inline]
    pub fn max_abs(self) -> f64 {
        self.0.iter().fold(0.0, |m, c| m.max(c.abs()))
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    #[inline]
    fn add(self, o: Vec3) -> Vec3 {
        Vec3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}

impl Sub for Vec3 {
    type Output = Vec3;
    #[inline]
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}

impl Mul<f64> for Vec3 {
    type Output = Vec3;
    #[inline]
    fn mul(self, s: f64) -> Vec3 {
        Vec3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
}

impl Neg for Vec3 {
    type Output = Vec3;
    #[inline]
    fn neg(self) -> Vec3 {
        self * -1.0
    }
}

impl AddAssign for Vec3 {
    #[inline]
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}

impl SubAssign for Vec3 {
    #[inline]
    fn sub_assign(&mut self, o: Vec3) {
        *self = *self - o;
    }
}

impl Index<usize> for Vec3 {
    type Output = f64;
    #[inline]
    fn index(&self, axis: usize) -> &f64 {
        &self.0[axis]
    }
}

impl IndexMut<usize> for Vec3 {
    #[inline]
    fn index_mut(&mut self, axis: usize) -> &mut f64 {
        &mut self.0[axis]
    }
}

/// A convex polyhedron as a list of counter-clockwise (seen from outside) faces.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPolyhedron {
    faces: Vec<Vec<Vec3>>,
}

impl ConvexPolyhedron {
    /// The axis-aligned box `[lo, hi]`.
    pub fn cuboid(lo: Vec3, hi: Vec3) -> Self {
        let v = |x: usize, y: usize, z: usize| {
            Vec3::new([lo[0], hi[0]][x], [lo[1], hi[1]][y], [lo[2], hi[2]][z])
        };
        ConvexPolyhedron {
            faces: vec![
                vec![v(0, 0, 0), v(0, 0, 1), v(0, 1, 1), v(0, 1, 0)], // −x
                vec![v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1)], // +x
                vec![v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1)], // −y
                vec![v(0, 1, 0), v(0, 1, 1), v(1, 1, 1), v(1, 1, 0)], // +y
                vec![v(0, 0, 0), v(0, 1, 0), v(1, 1, 0), v(1, 0, 0)], // −z
                vec![v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1)], // +z
            ],
        }
    }

    /// Exact volume (step 5).
    pub fn volume(&self) -> f64 {
        self.faces
            .iter()
            .map(|f| {
                (1..f.len() - 1)
                    .map(|k| f[0].dot(f[k].cross(f[k + 1])))
                    .sum::<f64>()
            })
            .sum::<f64>()
            / 6.0
    }

    /// Largest distance of a vertex from the origin.
    pub fn max_vertex_distance(&self) -> f64 {
        self.faces
            .iter()
            .flatten()
            .fold(0.0f64, |m, v| m.max(v.norm2()))
            .sqrt()
    }

    /// Number of distinct vertices (within `tol`), for shape checks.
    pub fn vertex_count(&self, tol: f64) -> usize {
        let mut unique: Vec<Vec3> = vec![];
        for &v in self.faces.iter().flatten() {
            if !unique.iter().any(|&u| (u - v).norm2() <= tol * tol) {
                unique.push(v);
            }
        }
        unique.len()
    }

    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// The faces, each a counter-clockwise (seen from outside) polygon.
    pub fn faces(&self) -> Vec<Vec<Vec3>> {
        self.faces.clone()
    }

    /// Keep the half-space `y · n ≤ t` (`n` a unit vector), with `scale` the
    /// size of the polyhedron for the tolerances. Returns whether it changed.
    pub fn clip(&mut self, n: Vec3, t: f64, scale: f64) -> bool {
        let eps = 1e-12 * scale;
        let outside = |v: &Vec3| v.dot(n) - t > eps;
        if !self.faces.iter().flatten().any(outside) {
            return false;
        }
        let merge2 = (1e-10 * scale).powi(2);
        let mut cap: Vec<Vec3> = Vec::new();
        let mut faces = Vec::with_capacity(self.faces.len() + 1);
        for face in self.faces.drain(..) {
            let clipped = clip_polygon(&face, n, t, eps, merge2, &mut cap);
            if clipped.len() >= 3 {
                faces.push(clipped);
            }
        }
        let cap = order_cap(cap, n, merge2);
        if cap.len() >= 3 {
            faces.push(cap);
        }
        self.faces = faces;
        true
    }
}

/// Sutherland–Hodgman clip of one face; crossing points also go to `cap`.
fn clip_polygon(
    face: &[Vec3],
    n: Vec3,
    t: f64,
    eps: f64,
    merge2: f64,
    cap: &mut Vec<Vec3>,
) -> Vec<Vec3> {
    let s: Vec<f64> = face.iter().map(|v| v.dot(n) - t).collect();
    if s.iter().all(|&x| x <= eps) {
        return face.to_vec();
    }
    let mut out: Vec<Vec3> = Vec::with_capacity(face.len() + 1);
    let push = |out: &mut Vec<Vec3>, p: Vec3| {
        if out.last().is_none_or(|&q| (q - p).norm2() > merge2) {
            out.push(p);
        }
    };
    for k in 0..face.len() {
        let (a, b) = (face[k], face[(k + 1) % face.len()]);
        let (sa, sb) = (s[k], s[(k + 1) % face.len()]);
        if sa <= eps {
            push(&mut out, a);
        }
        if (sa <= eps) != (sb <= eps) {
            let p = a + (b - a) * (sa / (sa - sb));
            push(&mut out, p);
            cap.push(p);
        }
    }
    if out.len() > 1 && (out[0] - out[out.len() - 1]).norm2() <= merge2 {
        out.pop();
    }
    out
}

/// Merge the crossing points and order them counter-clockwise about `n`.
fn order_cap(points: Vec<Vec3>, n: Vec3, merge2: f64) -> Vec<Vec3> {
    let mut unique: Vec<Vec3> = Vec::with_capacity(points.len() / 2 + 1);
    for p in points {
        if !unique.iter().any(|&q| (q - p).norm2() <= merge2) {
            unique.push(p);
        }
    }
    if unique.len() < 3 {
        return unique;
    }
    let centroid = unique.iter().fold(Vec3::ZERO, |s, &p| s + p) * (1.0 / unique.len() as f64);
    let helper = if n[0].abs() < 0.9 {
        Vec3::axis(0, 1.0)
    } else {
        Vec3::axis(1, 1.0)
    };
    let u = {
        let u = helper - n * helper.dot(n);
        u * (1.0 / u.norm())
    };
    let w = n.cross(u);
    let mut keyed: Vec<(f64, Vec3)> = unique
        .into_iter()
        .map(|p| {
            let d = p - centroid;
            (d.dot(w).atan2(d.dot(u)), p)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    keyed.into_iter().map(|(_, p)| p).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_follows_the_right_hand_rule() {
        let (x, y) = (Vec3::axis(0, 1.0), Vec3::axis(1, 1.0));
        assert_eq!(x.cross(y), Vec3::axis(2, 1.0));
        assert_eq!(y.cross(x), Vec3::axis(2, -1.0));
    }

    #[test]
    fn arithmetic_and_norms() {
        let a = Vec3::new(1.0, -2.0, 2.0);
        assert_eq!(a.norm(), 3.0);
        assert_eq!(a - a, Vec3::ZERO);
        assert_eq!((a + a)[1], -4.0);
        assert_eq!(a.max_abs(), 2.0);
        assert_eq!(
            a.mul_elem(Vec3::new(2.0, 1.0, 0.0)),
            Vec3::new(2.0, -2.0, 0.0)
        );
    }

    #[test]
    fn cube_volume_and_clipping_by_a_diagonal_plane() {
        let mut c = ConvexPolyhedron::cuboid(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        assert!((c.volume() - 6.0).abs() < 1e-14);
        assert_eq!((c.face_count(), c.vertex_count(1e-9)), (6, 8));
        assert_eq!(c.max_vertex_distance(), 14f64.sqrt());
        // Keep x + y + z ≤ 5: removes the tetrahedron at (1,2,3) with legs 1,
        // volume 1/6.
        let n = Vec3::new(1.0, 1.0, 1.0) * (1.0 / 3f64.sqrt());
        assert!(c.clip(n, 5.0 / 3f64.sqrt(), 3.0));
        assert!(
            (c.volume() - (6.0 - 1.0 / 6.0)).abs() < 1e-13,
            "{}",
            c.volume()
        );
        assert_eq!(c.face_count(), 7);
        // A plane through an existing face changes nothing.
        assert!(!c.clip(Vec3::axis(0, 1.0), 1.0, 3.0));
    }

    #[test]
    fn clipping_through_edges_and_vertices_keeps_the_polyhedron_valid() {
        // The diagonal plane x = y through two edges of the unit cube.
        let mut c = ConvexPolyhedron::cuboid(Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0));
        let n = Vec3::new(1.0, -1.0, 0.0) * (1.0 / 2f64.sqrt());
        assert!(c.clip(n, 0.0, 1.0));
        assert!((c.volume() - 0.5).abs() < 1e-14);
        assert_eq!((c.face_count(), c.vertex_count(1e-9)), (5, 6));
        // A plane touching only the vertex (1, 1, 1) changes nothing.
        let d = Vec3::new(1.0, 1.0, 1.0) * (1.0 / 3f64.sqrt());
        let before = c.clone();
        assert!(!c.clip(d, 3f64.sqrt(), 1.0));
        assert_eq!(c, before);
    }

    /// The corner tetrahedron x, y, z ≥ 0, x + y + z ≤ 1 has volume 1/6.
    #[test]
    fn corner_tetrahedron_volume_by_hand() {
        let mut c = ConvexPolyhedron::cuboid(Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0));
        let n = Vec3::new(1.0, 1.0, 1.0) * (1.0 / 3f64.sqrt());
        assert!(c.clip(n, 1.0 / 3f64.sqrt(), 1.0));
        assert!((c.volume() - 1.0 / 6.0).abs() < 1e-15, "{}", c.volume());
        assert_eq!((c.face_count(), c.vertex_count(1e-9)), (4, 4));
        assert!((c.max_vertex_distance() - 1.0).abs() < 1e-15);
    }

    /// The regular octahedron |x| + |y| + |z| ≤ 1 has volume 4/3: eight planes
    /// through the vertices of the cube [−1, 1]³ at its face centres.
    #[test]
    fn octahedron_volume_by_hand() {
        let mut c = ConvexPolyhedron::cuboid(Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0));
        for k in 0..8 {
            let s = [k & 1, (k >> 1) & 1, (k >> 2) & 1].map(|b| if b == 1 { -1.0 } else { 1.0 });
            let n = Vec3(s) * (1.0 / 3f64.sqrt());
            assert!(c.clip(n, 1.0 / 3f64.sqrt(), 2.0));
        }
        assert!((c.volume() - 4.0 / 3.0).abs() < 1e-14, "{}", c.volume());
        assert_eq!((c.face_count(), c.vertex_count(1e-9)), (8, 6));
        assert!(c.faces().iter().all(|f| f.len() == 3));
        assert!((c.max_vertex_distance() - 1.0).abs() < 1e-15);
    }
}
