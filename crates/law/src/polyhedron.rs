//! A convex polyhedron clipped by half-spaces, with its exact volume, and the
//! small 3-vector it is built on.
//!
//! Used by the DEM for radical Voronoi cells (a cuboid clipped by the radical
//! planes of the neighbours) and by the FE unit cells for the volume of the
//! polyhedron bounded by the contact planes.
//!
//! # Clipping a polyhedron by a half-space
//! The polyhedron is a vertex array and a list of faces, each a
//! counter-clockwise loop of vertex indices seen from outside. The signed
//! distance `s = y·n − t` is computed once per vertex; vertices with `s ≤ ε`
//! are inside (ε = 1e-12 of the polyhedron size, so a plane through an
//! existing face or vertex changes nothing). Each face is clipped by
//! Sutherland–Hodgman on indices. The crossing point of an edge is computed
//! once, from its inside end, and shared by the two faces of the edge; it is
//! the inside end itself when closer than 1e-10 of the size, and an earlier
//! crossing point when that close to one. The crossing points are ordered by
//! angle (a monotone pseudo-angle) about their centroid in the plane and closed into the new face with
//! outward normal `n`. All buffers belong to the polyhedron and are reused,
//! so repeated clipping does not allocate once they have grown.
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

/// A convex polyhedron: a vertex array and its faces as counter-clockwise
/// (seen from outside) loops of vertex indices, stored flat. Clipping reuses
/// the buffers it owns, so a polyhedron clipped many times (a radical cell)
/// allocates only while its buffers grow.
#[derive(Debug, Clone, Default)]
pub struct ConvexPolyhedron {
    verts: Vec<Vec3>,
    /// Face `f` is `face_idx[face_start[f]..face_start[f + 1]]`.
    face_start: Vec<u32>,
    face_idx: Vec<u32>,
    scratch: Scratch,
}

/// Buffers of one clip, kept between clips.
#[derive(Debug, Clone, Default)]
struct Scratch {
    s: Vec<f64>,
    remap: Vec<u32>,
    verts: Vec<Vec3>,
    face_start: Vec<u32>,
    face_idx: Vec<u32>,
    /// Crossed edges `(a, b, new vertex)`, `a < b` in the old numbering.
    edges: Vec<(u32, u32, u32)>,
    /// Vertices (new numbering) on the cutting plane.
    cap: Vec<u32>,
    keyed: Vec<(f64, u32)>,
}

const NONE: u32 = u32::MAX;

impl PartialEq for ConvexPolyhedron {
    /// The same faces, vertex for vertex, in the same order.
    fn eq(&self, o: &Self) -> bool {
        self.face_count() == o.face_count()
            && (0..self.face_count()).all(|f| {
                let (a, b) = (self.face(f), o.face(f));
                a.len() == b.len()
                    && a.iter()
                        .zip(b)
                        .all(|(&u, &v)| self.verts[u as usize] == o.verts[v as usize])
            })
    }
}

impl ConvexPolyhedron {
    /// The axis-aligned box `[lo, hi]`.
    pub fn cuboid(lo: Vec3, hi: Vec3) -> Self {
        let mut p = ConvexPolyhedron::default();
        p.set_cuboid(lo, hi);
        p
    }

    /// Reset to the box `[lo, hi]`, keeping the buffers.
    pub fn set_cuboid(&mut self, lo: Vec3, hi: Vec3) {
        self.verts.clear();
        for k in 0..8 {
            let pick = |a: usize| if (k >> a) & 1 == 0 { lo[a] } else { hi[a] };
            self.verts.push(Vec3([pick(0), pick(1), pick(2)]));
        }
        // Vertex k has coordinates (k & 1, (k >> 1) & 1, (k >> 2) & 1).
        const FACES: [[u32; 4]; 6] = [
            [0, 4, 6, 2], // −x
            [1, 3, 7, 5], // +x
            [0, 1, 5, 4], // −y
            [2, 6, 7, 3], // +y
            [0, 2, 3, 1], // −z
            [4, 5, 7, 6], // +z
        ];
        self.face_start.clear();
        self.face_idx.clear();
        self.face_start.push(0);
        for f in FACES {
            self.face_idx.extend_from_slice(&f);
            self.face_start.push(self.face_idx.len() as u32);
        }
    }

    #[inline]
    fn face(&self, f: usize) -> &[u32] {
        &self.face_idx[self.face_start[f] as usize..self.face_start[f + 1] as usize]
    }

    /// Exact volume.
    pub fn volume(&self) -> f64 {
        let mut sum = 0.0;
        for f in 0..self.face_count() {
            let face = self.face(f);
            let v0 = self.verts[face[0] as usize];
            let mut fan = Vec3::ZERO;
            for k in 1..face.len() - 1 {
                fan += self.verts[face[k] as usize].cross(self.verts[face[k + 1] as usize]);
            }
            sum += v0.dot(fan);
        }
        sum / 6.0
    }

    /// Largest distance of a vertex from the origin.
    pub fn max_vertex_distance(&self) -> f64 {
        self.verts
            .iter()
            .fold(0.0f64, |m, v| m.max(v.norm2()))
            .sqrt()
    }

    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.face_start.len().saturating_sub(1)
    }

    /// The faces, each a counter-clockwise (seen from outside) polygon.
    pub fn faces(&self) -> Vec<Vec<Vec3>> {
        (0..self.face_count())
            .map(|f| {
                self.face(f)
                    .iter()
                    .map(|&v| self.verts[v as usize])
                    .collect()
            })
            .collect()
    }

    /// Number of distinct vertices (within `tol`), for shape checks.
    pub fn vertex_count(&self, tol: f64) -> usize {
        let mut unique: Vec<Vec3> = vec![];
        for &v in &self.face_idx {
            let v = self.verts[v as usize];
            if !unique.iter().any(|&u| (u - v).norm2() <= tol * tol) {
                unique.push(v);
            }
        }
        unique.len()
    }

    /// Keep the half-space `y · n ≤ t` (`n` a unit vector), with `scale` the
    /// size of the polyhedron for the tolerances. Returns whether it changed.
    pub fn clip(&mut self, n: Vec3, t: f64, scale: f64) -> bool {
        let eps = 1e-12 * scale;
        let sc = &mut self.scratch;
        sc.s.clear();
        sc.s.extend(self.verts.iter().map(|v| v.dot(n) - t));
        if !sc.s.iter().any(|&s| s > eps) {
            return false;
        }
        let merge2 = (1e-10 * scale).powi(2);
        // Surviving vertices keep their order.
        sc.verts.clear();
        sc.remap.clear();
        for (v, &s) in self.verts.iter().zip(&sc.s) {
            if s <= eps {
                sc.remap.push(sc.verts.len() as u32);
                sc.verts.push(*v);
            } else {
                sc.remap.push(NONE);
            }
        }
        sc.edges.clear();
        sc.cap.clear();
        sc.face_start.clear();
        sc.face_idx.clear();
        sc.face_start.push(0);
        for f in 0..self.face_start.len() - 1 {
            let face = &self.face_idx[self.face_start[f] as usize..self.face_start[f + 1] as usize];
            let begin = sc.face_idx.len();
            // Edges prev → cur, starting with the closing edge.
            // `remap` is NONE exactly for the outside vertices.
            let mut prev = face[face.len() - 1] as usize;
            let mut in_prev = sc.remap[prev] != NONE;
            for &cur in face {
                let cur = cur as usize;
                let r = sc.remap[cur];
                let in_cur = r != NONE;
                if in_prev != in_cur {
                    let p = crossing(sc, &self.verts, prev, cur, merge2);
                    push_distinct(&mut sc.face_idx, begin, p);
                    if !sc.cap.contains(&p) {
                        sc.cap.push(p);
                    }
                }
                if in_cur {
                    push_distinct(&mut sc.face_idx, begin, r);
                }
                prev = cur;
                in_prev = in_cur;
            }
            if sc.face_idx.len() - begin > 1
                && sc.face_idx[begin] == sc.face_idx[sc.face_idx.len() - 1]
            {
                sc.face_idx.pop();
            }
            if sc.face_idx.len() - begin >= 3 {
                sc.face_start.push(sc.face_idx.len() as u32);
            } else {
                sc.face_idx.truncate(begin);
            }
        }
        if sc.cap.len() >= 3 {
            order_cap(sc, n);
            sc.face_idx.extend_from_slice(&sc.cap);
            sc.face_start.push(sc.face_idx.len() as u32);
        }
        std::mem::swap(&mut self.verts, &mut sc.verts);
        std::mem::swap(&mut self.face_start, &mut sc.face_start);
        std::mem::swap(&mut self.face_idx, &mut sc.face_idx);
        true
    }
}

/// Append `v` to the face begun at `begin` unless it repeats the last vertex.
#[inline]
fn push_distinct(idx: &mut Vec<u32>, begin: usize, v: u32) {
    if idx.len() == begin || idx[idx.len() - 1] != v {
        idx.push(v);
    }
}

/// The vertex (new numbering) where the plane crosses edge `a–b`, shared by
/// the two faces of the edge. It is computed from the inside end, so both
/// faces get the same point; it is the inside end itself when that lies on the
/// plane (within `merge2`), and an earlier crossing point when they coincide.
fn crossing(sc: &mut Scratch, verts: &[Vec3], a: usize, b: usize, merge2: f64) -> u32 {
    let key = (a.min(b) as u32, a.max(b) as u32);
    if let Some(&(_, _, p)) = sc.edges.iter().find(|e| (e.0, e.1) == key) {
        return p;
    }
    let (i, o) = if sc.s[a] <= sc.s[b] { (a, b) } else { (b, a) };
    let (vi, vo) = (verts[i], verts[o]);
    let x = vi + (vo - vi) * (sc.s[i] / (sc.s[i] - sc.s[o]));
    let p = if (x - vi).norm2() <= merge2 {
        sc.remap[i]
    } else if let Some(&q) = sc
        .cap
        .iter()
        .find(|&&q| (sc.verts[q as usize] - x).norm2() <= merge2)
    {
        q
    } else {
        sc.verts.push(x);
        (sc.verts.len() - 1) as u32
    };
    sc.edges.push((key.0, key.1, p));
    p
}

/// A strictly increasing function of the angle of `(x, y)` in (−π, π]
/// (the "diamond angle", in (−2, 2]), cheaper than `atan2`.
#[inline]
fn pseudo_angle(x: f64, y: f64) -> f64 {
    let l1 = x.abs() + y.abs();
    if l1 == 0.0 {
        return 0.0;
    }
    let c = x / l1;
    if y >= 0.0 {
        1.0 - c
    } else {
        c - 1.0
    }
}

/// Order the cap vertices counter-clockwise about `n`, by angle about their
/// centroid in the plane.
fn order_cap(sc: &mut Scratch, n: Vec3) {
    let centroid = sc
        .cap
        .iter()
        .fold(Vec3::ZERO, |s, &p| s + sc.verts[p as usize])
        * (1.0 / sc.cap.len() as f64);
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
    sc.keyed.clear();
    for &p in &sc.cap {
        let d = sc.verts[p as usize] - centroid;
        sc.keyed.push((pseudo_angle(d.dot(u), d.dot(w)), p));
    }
    sc.keyed
        .sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    sc.cap.clear();
    sc.cap.extend(sc.keyed.iter().map(|k| k.1));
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
