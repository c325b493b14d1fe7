//! Frictionless contact between two deformable surfaces of TRI6 faces, by a
//! penalty on the normal gap of each slave quadrature point to its closest
//! point on the master surface, in a symmetric two-pass form.
//!
//! # Geometry
//! A surface is a set of TRI6 faces (node indices into the global node array)
//! oriented as the boundary faces of the mesh: the right-hand normal
//! `a₁ × a₂` of `x(ξ, η) = Σ M_b(ξ, η) x_b` points out of the body
//! (`densify_mesh::element::TET_FACES`, as for [`crate::contact::plane`]). At the
//! patch parameters `ζ = (ξ, η)`: tangents `a_α = ∂x/∂ζ_α`, metric
//! `m_αβ = a_α·a_β`, outward unit normal `n = a₁×a₂/|a₁×a₂|`, curvature
//! `h_αβ = n·∂²x/∂ζ_α∂ζ_β` (constant second derivatives of the quadratic
//! shape functions).
//!
//! The closest point of `p` on a patch minimises `½|p − x(ζ)|²`: with
//! `r = p − x(ζ)` the conditions are `F_α = r·a_α = 0` and the Hessian is
//! `A_αβ = m_αβ − r·∂²x/∂ζ_α∂ζ_β` (`= m − g h` at the solution, where
//! `r = g n`). The gap of `p` is `g = r·n`, negative when `p` is inside the
//! master body.
//!
//! # Formulation
//! The energy of one pass is `Πc = ∫_{Γs} φ(⟨−g⟩) dA₀` over the slave's
//! reference area (7-point rule per face), with the smoothed penalty
//! [`Penalty`] of [`crate::contact::plane`] (`φ' = p`, `φ'' = p'`), whose energy is
//! `φ(s) = ε s³/(6 s₀)` for `s < s₀` and `ε (s²/2 − s₀ s/2 + s₀²/6)` beyond.
//! The pair energy is the sum of the two passes (each surface slave once)
//! with `ε/2` each ([`pair_contact`]), so that neither surface is favoured:
//! on flat faces both passes see the same gap and the pressure is `ε s`.
//!
//! Variations (slave point `x_s = Σ N_a x_a`, master point
//! `y = Σ M_b(ζ) y_b`, DOFs slave then master, 36 in all):
//! * `δg = n·(δx_s − Σ M_b δy_b)`: the terms in `δζ` vanish because `r ∥ n`
//!   and `n·δn = 0`; `∇g = [N_a n; −M_b n]`.
//! * Projection: differentiating `F_α = 0`,
//!   `A δζ = T(δ) + g S(δ)` with `T_α(δ) = a_α·(δx_s − Σ M_b δy_b)` and
//!   `S_α(δ) = n·Σ M_b,α δy_b` (implicit differentiation of the closest-point
//!   conditions).
//! * Normal: `n·a_α = 0` gives `Δn = −m^{αβ} a_β (S_α(Δ) + h_αγ Δζ^γ)`.
//! * Second variation: `Δδg = Δn·(δx_s − δy) − Δζ^β S_β(δ)`, which with the
//!   two relations above becomes the symmetric form
//!   `∇²g = g S m⁻¹ Sᵀ − S m⁻¹A Zᵀ − Z A m⁻¹ Sᵀ − Z (h m⁻¹ A) Zᵀ`,
//!   where `S`, `T` are the 36×2 matrices of the forms and
//!   `Z = (T + g S) A⁻¹` is `∂ζ/∂u` (Wriggers, Computational Contact
//!   Mechanics, 2006, ch. 4 derives the same terms).
//!
//! With `s = −g`, per quadrature point of weight `w` (reference area):
//! residual `R = −w p ∇g`, tangent `K = w (p' ∇g ∇gᵀ − p ∇²g)`, the pressure's
//! force on the slave `w p n` and on the master its opposite: the residuals
//! of slave and master sum to zero since `Σ N_a = Σ M_b = 1`.
//!
//! # Algorithm
//! 1. Broad phase ([`broad_phase`]): bounding boxes of whole surfaces
//!    inflated by the margin, swept along x; pairs in increasing order.
//! 2. Narrow phase (per pass): a uniform grid over the master's face boxes
//!    (inflated by the margin and by a quarter of their size for the bulge
//!    of curved faces), rebuilt per evaluation, in index order.
//! 3. For each slave quadrature point: the candidate master faces of its grid
//!    cell whose box holds it, less those whose corner plane puts the point
//!    more than [`LINEAR_FILTER`] outside; on each, the closest point by Newton on
//!    `(ξ, η)` ([`project_extended`]: the linear triangle's projection as
//!    start, the exact Hessian `A` or its Gauss–Newton part `m` when `A` is
//!    not positive definite, steps below `10⁻¹³` in `ζ`, i.e. `10⁻¹³` of the
//!    face size); the patch is the polynomial extended past its edges.
//! 4. Skip a projection more than the margin behind its face: the margin
//!    exceeds the largest penetration ([`SearchOptions`]), so such a point
//!    is not in the master but behind another part of its deformed
//!    surface (the far side of a flattened contact). Taken as a
//!    penetration, it would enter with a finite force the moment its face
//!    became a candidate (docs/notes/packing_history.md, the default-mesh stall). A
//!    spurious projection less deep than the margin is still taken: the
//!    rule removes the points that enter deeper than it.
//!    Then choose the face whose projection is inside (within `10⁻⁸`) and closest;
//!    if none is inside (a point over a convex edge of the faceted surface),
//!    the face whose projection lies least outside, up to
//!    [`MAX_VIOLATION`]; beyond that the point has no master. Using the
//!    extended patch keeps `g` smooth and its linearisation exact there.
//! 5. Where `g < 0` add residual, tangent, force, energy into the contact
//!    element of (slave face, master face): 12 nodes, 36 DOFs `3a + i` with
//!    the slave face's nodes first.
//!
//! With a [`FaceMemory`] of a converged state (the packing's `face_memory`
//! setting), step 4 first tries the point's remembered master face and keeps
//! it while the projection on its extended patch lies within
//! [`STICK_VIOLATION`] and not more than the margin behind it, so that a
//! point at an edge does not switch faces from one Newton iteration to the
//! next.
//!
//! [`project_clamped`] gives the constrained closest point (the fallback
//! clamped to an edge, re-solved along it by a 1-D Newton, or a corner) for
//! queries outside the contact terms.

use crate::contact::Penalty;
use densify_mesh::element::{tri6_grad, tri_dunavant7, TRI6_EDGES};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2, Vector3};

/// Residual of one contact element (slave face then master face, 12 × 3).
pub type PairVector = SVector<f64, 36>;
/// Tangent of one contact element.
pub type PairMatrix = SMatrix<f64, 36, 36>;
type Forms = SMatrix<f64, 36, 2>;

/// Largest distance of a projection outside its triangle, in the patch
/// parameters, still accepted as the point's master (step 4).
pub const MAX_VIOLATION: f64 = 0.05;

/// The master face each active slave point used at a converged state:
/// `(pass, slave face, quadrature point) → master face` (pass 0: the first
/// surface slave; 1: the second pass of [`pair_contact`]).
pub type FaceMemory = std::collections::HashMap<(usize, usize, usize), usize>;

/// With a [`FaceMemory`], a point keeps its remembered master face while
/// its projection on that face's extended patch lies within this violation
/// and not more than the margin behind it (step 4 of the module docs
/// otherwise): a point at an edge between two
/// faces then does not switch between them from one Newton iteration to the
/// next, where its gap's gradient (the face normal) jumps.
pub const STICK_VIOLATION: f64 = 0.02;
/// Distance outside the triangle, in the patch parameters, that counts as
/// inside (points on an edge shared by two faces).
const INSIDE_TOLERANCE: f64 = 1e-8;
/// Newton stops when the step in `ζ` is below this (a fraction of the face).
const STEP_TOLERANCE: f64 = 1e-13;
const MAX_ITERATIONS: usize = 50;
/// Candidate faces whose linear-triangle projection lies further outside than
/// this (in `ζ`) are skipped before Newton.
pub const LINEAR_FILTER: f64 = 0.5;

/// Errors building a surface.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SurfaceError {
    #[error("surface face {face}: node {node} is not in the node array of {nodes} nodes")]
    NodeOutOfRange {
        face: usize,
        node: usize,
        nodes: usize,
    },
    #[error("surface face {face} (nodes {nodes:?}) has reference area {area:e} mm², not positive")]
    DegenerateFace {
        face: usize,
        nodes: [usize; 6],
        area: f64,
    },
}

/// TRI6 shape functions (corners, then the edge nodes of `TRI6_EDGES`).
fn tri6_values(u: f64, v: f64) -> [f64; 6] {
    let l = [1.0 - u - v, u, v];
    let mut n = [0.0; 6];
    for i in 0..3 {
        n[i] = l[i] * (2.0 * l[i] - 1.0);
    }
    for (k, &[a, b]) in TRI6_EDGES.iter().enumerate() {
        n[3 + k] = 4.0 * l[a] * l[b];
    }
    n
}

/// Constant second derivatives `∂²N_k/∂ζ_α∂ζ_β` of the TRI6 shape functions:
/// corners `4 ∇L_i ∇L_i`, edges `4 (∇L_a ∇L_b + ∇L_b ∇L_a)`.
fn tri6_hessians() -> [[[f64; 2]; 2]; 6] {
    let dl = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
    let mut h = [[[0.0; 2]; 2]; 6];
    for i in 0..3 {
        h[i] = std::array::from_fn(|a| std::array::from_fn(|b| 4.0 * dl[i][a] * dl[i][b]));
    }
    for (k, &[p, q]) in TRI6_EDGES.iter().enumerate() {
        h[3 + k] = std::array::from_fn(|a| {
            std::array::from_fn(|b| 4.0 * (dl[p][a] * dl[q][b] + dl[q][a] * dl[p][b]))
        });
    }
    h
}

/// The geometry of a patch at `ζ`.
#[derive(Debug, Clone, Copy)]
struct PatchPoint {
    shape: [f64; 6],
    dshape: [[f64; 2]; 6],
    x: Vector3<f64>,
    a: [Vector3<f64>; 2],
    /// `∂²x/∂ζ_α∂ζ_β`.
    aa: [[Vector3<f64>; 2]; 2],
}

impl PatchPoint {
    /// The metric `m_αβ = a_α · a_β`.
    fn metric(&self) -> Matrix2<f64> {
        let d = |i: usize, j: usize| self.a[i].dot(&self.a[j]);
        Matrix2::new(d(0, 0), d(0, 1), d(0, 1), d(1, 1))
    }

    /// The second derivatives projected on `v`: `v · ∂²x/∂ζ_α∂ζ_β`.
    fn second(&self, v: &Vector3<f64>) -> Matrix2<f64> {
        let d = |i: usize, j: usize| v.dot(&self.aa[i][j]);
        Matrix2::new(d(0, 0), d(0, 1), d(1, 0), d(1, 1))
    }
}

fn patch_point(y: &[Vector3<f64>; 6], z: [f64; 2], hess: &[[[f64; 2]; 2]; 6]) -> PatchPoint {
    let shape = tri6_values(z[0], z[1]);
    let dshape = tri6_grad(z[0], z[1]);
    let mut x = Vector3::zeros();
    let mut a = [Vector3::zeros(); 2];
    let mut aa = [[Vector3::zeros(); 2]; 2];
    for b in 0..6 {
        x += y[b] * shape[b];
        for al in 0..2 {
            a[al] += y[b] * dshape[b][al];
            for be in 0..2 {
                aa[al][be] += y[b] * hess[b][al][be];
            }
        }
    }
    PatchPoint {
        shape,
        dshape,
        x,
        a,
        aa,
    }
}

/// Distance of `ζ` outside the reference triangle (0 inside).
fn violation(z: [f64; 2]) -> f64 {
    (-z[0]).max(-z[1]).max(z[0] + z[1] - 1.0).max(0.0)
}

/// The closest point of `p` on a patch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Patch parameters `(ξ, η)`.
    pub zeta: [f64; 2],
    /// Closest point `x(ζ)`, mm.
    pub point: Vector3<f64>,
    /// Outward unit normal at `ζ`.
    pub normal: Vector3<f64>,
    /// `(p − x(ζ))·n`, mm.
    pub gap: f64,
    /// `|p − x(ζ)|`, mm.
    pub distance: f64,
    /// Distance of `ζ` outside the triangle (0 inside).
    pub violation: f64,
}

fn finish(p: &Vector3<f64>, g: &PatchPoint, zeta: [f64; 2]) -> Projection {
    let normal = g.a[0].cross(&g.a[1]).normalize();
    let r = p - g.x;
    Projection {
        zeta,
        point: g.x,
        normal,
        gap: r.dot(&normal),
        distance: r.norm(),
        violation: violation(zeta),
    }
}

/// Closest point of `p` on the patch of nodes `y`, extended as a polynomial
/// past its edges (step 3 of the module docs); `None` if Newton does not
/// converge or leaves the triangle by more than one (no nearby stationary
/// point).
pub fn project_extended(y: &[Vector3<f64>; 6], p: &Vector3<f64>) -> Option<Projection> {
    newton_projection(y, p, linear_start(y, p)?)
}

/// The projection of `p` on the plane of the patch's corners, in `ζ`.
fn linear_start(y: &[Vector3<f64>; 6], p: &Vector3<f64>) -> Option<[f64; 2]> {
    let (e1, e2, d) = (y[1] - y[0], y[2] - y[0], p - y[0]);
    let m0 = Matrix2::new(e1.dot(&e1), e1.dot(&e2), e1.dot(&e2), e2.dot(&e2));
    let z0 = m0.try_inverse()? * Vector2::new(e1.dot(&d), e2.dot(&d));
    Some([z0[0], z0[1]])
}

fn newton_projection(
    y: &[Vector3<f64>; 6],
    p: &Vector3<f64>,
    start: [f64; 2],
) -> Option<Projection> {
    let hess = tri6_hessians();
    let mut z = start;
    for _ in 0..MAX_ITERATIONS {
        let g = patch_point(y, z, &hess);
        let r = p - g.x;
        let f = Vector2::new(r.dot(&g.a[0]), r.dot(&g.a[1]));
        let m = g.metric();
        let curv = g.second(&r);
        let a = m - curv;
        let h = if a[(0, 0)] > 0.0 && a.determinant() > 0.0 {
            a
        } else {
            m
        };
        let mut step = h.try_inverse()? * f;
        let big = step.amax();
        if big > 0.5 {
            step *= 0.5 / big;
        }
        z = [z[0] + step[0], z[1] + step[1]];
        if violation(z) > 1.0 || !z[0].is_finite() || !z[1].is_finite() {
            return None;
        }
        if big < STEP_TOLERANCE {
            return Some(finish(p, &patch_point(y, z, &hess), z));
        }
    }
    None
}

/// Closest point of `p` on the patch restricted to its triangle: the
/// extended projection if inside, otherwise the nearest of the three edges,
/// each by a 1-D Newton on the edge parameter clamped to `[0, 1]`.
pub fn project_clamped(y: &[Vector3<f64>; 6], p: &Vector3<f64>) -> Projection {
    if let Some(pr) = project_extended(y, p) {
        if pr.violation == 0.0 {
            return pr;
        }
    }
    let hess = tri6_hessians();
    let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let mut best: Option<Projection> = None;
    for &[i, j] in &TRI6_EDGES {
        let (zi, zj) = (corners[i], corners[j]);
        let dz = [zj[0] - zi[0], zj[1] - zi[1]];
        let at = |t: f64| [zi[0] + t * dz[0], zi[1] + t * dz[1]];
        // Start from the chord's projection.
        let chord = y[j] - y[i];
        let mut t = (chord.dot(&(p - y[i])) / chord.norm_squared()).clamp(0.0, 1.0);
        for _ in 0..MAX_ITERATIONS {
            let g = patch_point(y, at(t), &hess);
            let r = p - g.x;
            let d1 = g.a[0] * dz[0] + g.a[1] * dz[1];
            let d2 = g.aa[0][0] * (dz[0] * dz[0])
                + (g.aa[0][1] + g.aa[1][0]) * (dz[0] * dz[1])
                + g.aa[1][1] * (dz[1] * dz[1]);
            let (f1, mut f2) = (-r.dot(&d1), d1.dot(&d1) - r.dot(&d2));
            if f2 <= 0.0 {
                f2 = d1.dot(&d1);
            }
            let next = (t - f1 / f2).clamp(0.0, 1.0);
            let moved = (next - t).abs();
            t = next;
            if moved < STEP_TOLERANCE {
                break;
            }
        }
        let z = at(t);
        let mut pr = finish(p, &patch_point(y, z, &hess), z);
        pr.violation = 0.0;
        if best.is_none_or(|b| pr.distance < b.distance) {
            best = Some(pr);
        }
    }
    best.expect("a triangle has three edges")
}

/// The 7-point rule ([`tri_dunavant7`]) on each of the `k²` sub-triangles
/// of the parameter triangle `u, v ≥ 0, u + v ≤ 1` cut by the lines
/// `u, v, u + v = i/k`: points and weights summing to the triangle's area ½.
fn subdivided_rule(k: usize) -> Vec<([f64; 2], f64)> {
    let h = 1.0 / k as f64;
    let base = tri_dunavant7();
    let mut out = Vec::with_capacity(7 * k * k);
    let mut push = |c: [[f64; 2]; 3]| {
        for &([a, b], w) in &base {
            let p = [0, 1].map(|d| c[0][d] + a * (c[1][d] - c[0][d]) + b * (c[2][d] - c[0][d]));
            out.push((p, w * h * h));
        }
    };
    for j in 0..k {
        for i in 0..k - j {
            let (u, v) = (i as f64 * h, j as f64 * h);
            push([[u, v], [u + h, v], [u, v + h]]);
            if i + j + 1 < k {
                push([[u + h, v], [u + h, v + h], [u, v + h]]);
            }
        }
    }
    out
}

/// One quadrature point of a slave face.
#[derive(Debug, Clone, Copy)]
struct SlavePoint {
    shape: [f64; 6],
    /// Weight × reference area element, mm².
    area: f64,
}

/// A TRI6 face of a contact surface with its reference quadrature.
#[derive(Debug, Clone)]
pub struct SurfaceFace {
    pub nodes: [usize; 6],
    points: Vec<SlavePoint>,
}

/// A contact surface: TRI6 faces oriented with outward normals.
#[derive(Debug, Clone)]
pub struct ContactSurface {
    pub faces: Vec<SurfaceFace>,
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vector3<f64>,
    pub max: Vector3<f64>,
}

impl Aabb {
    fn empty() -> Self {
        Self {
            min: Vector3::repeat(f64::INFINITY),
            max: Vector3::repeat(f64::NEG_INFINITY),
        }
    }

    fn add(&mut self, p: &Vector3<f64>) {
        self.min = self.min.inf(p);
        self.max = self.max.sup(p);
    }

    /// The box grown by `d` on every side.
    pub fn inflated(&self, d: f64) -> Self {
        Self {
            min: self.min.add_scalar(-d),
            max: self.max.add_scalar(d),
        }
    }

    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    pub fn overlaps(&self, o: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] <= o.max[i] && o.min[i] <= self.max[i])
    }
}

impl ContactSurface {
    /// The surface of `faces` (node indices into `reference`, the reference
    /// coordinates of all nodes), 7 slave points per face.
    pub fn new(faces: &[[usize; 6]], reference: &[[f64; 3]]) -> Result<Self, SurfaceError> {
        Self::subdivided(faces, reference, 1)
    }

    /// [`Self::new`] with the slave quadrature of each face on `k × k`
    /// sub-triangles of its parameter triangle (the 7-point rule on each,
    /// `7 k²` points): the same integrals, a denser sampling of small
    /// contact patches (a patch smaller than a coarse face otherwise rests
    /// on one or two points). `k = 0` is taken as 1.
    pub fn subdivided(
        faces: &[[usize; 6]],
        reference: &[[f64; 3]],
        k: usize,
    ) -> Result<Self, SurfaceError> {
        let rule = subdivided_rule(k.max(1));
        let mut out = Vec::with_capacity(faces.len());
        for (fi, f) in faces.iter().enumerate() {
            if let Some(&node) = f.iter().find(|&&n| n >= reference.len()) {
                return Err(SurfaceError::NodeOutOfRange {
                    face: fi,
                    node,
                    nodes: reference.len(),
                });
            }
            let x = f.map(|n| Vector3::from(reference[n]));
            let points: Vec<SlavePoint> = rule
                .iter()
                .map(|&([u, v], w)| {
                    let g = tri6_grad(u, v);
                    let mut t = [Vector3::zeros(); 2];
                    for a in 0..6 {
                        for (j, tj) in t.iter_mut().enumerate() {
                            *tj += x[a] * g[a][j];
                        }
                    }
                    SlavePoint {
                        shape: tri6_values(u, v),
                        area: w * t[0].cross(&t[1]).norm(),
                    }
                })
                .collect();
            let area: f64 = points.iter().map(|p| p.area).sum();
            if area.is_nan() || area <= 0.0 {
                return Err(SurfaceError::DegenerateFace {
                    face: fi,
                    nodes: *f,
                    area,
                });
            }
            out.push(SurfaceFace { nodes: *f, points });
        }
        Ok(Self { faces: out })
    }

    /// Reference area, mm².
    pub fn area(&self) -> f64 {
        self.faces
            .iter()
            .flat_map(|f| f.points.iter().map(|p| p.area))
            .sum()
    }

    /// The master face and closest point of `p` on this surface at the
    /// current positions `x` (steps 2–4 of the module docs; the grid is built
    /// for the call, so this is for queries, not loops).
    pub fn closest_point(
        &self,
        x: &[Vector3<f64>],
        p: &Vector3<f64>,
        margin: f64,
    ) -> Option<(usize, Projection)> {
        if self.faces.is_empty() {
            return None;
        }
        select_master(self, &FaceGrid::new(self, x, margin), x, p)
    }

    /// Box of the current nodes `x` of the surface.
    pub fn bounding_box(&self, x: &[Vector3<f64>]) -> Aabb {
        let mut b = Aabb::empty();
        for f in &self.faces {
            for &n in &f.nodes {
                b.add(&x[n]);
            }
        }
        b
    }
}

/// Pairs `(i, j)`, `i < j`, of surfaces whose boxes at the current positions
/// `x`, inflated by `margin`, overlap (step 1), in increasing order.
pub fn broad_phase(
    surfaces: &[ContactSurface],
    x: &[Vector3<f64>],
    margin: f64,
) -> Vec<(usize, usize)> {
    let boxes: Vec<Aabb> = surfaces
        .iter()
        .map(|s| s.bounding_box(x).inflated(0.5 * margin))
        .collect();
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    order.sort_by(|&a, &b| boxes[a].min[0].total_cmp(&boxes[b].min[0]).then(a.cmp(&b)));
    let mut pairs = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if boxes[j].min[0] > boxes[i].max[0] {
                break;
            }
            if boxes[i].overlaps(&boxes[j]) {
                pairs.push((i.min(j), i.max(j)));
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// The search of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// Distance within which a master face is a candidate, mm; must exceed
    /// the largest penetration, and a point further behind a face is not
    /// in contact with it (step 4 of the module docs).
    pub margin: f64,
}

/// Uniform grid over a master's inflated face boxes (step 2), cells in CSR.
struct FaceGrid {
    boxes: Vec<Aabb>,
    origin: Vector3<f64>,
    cell: f64,
    dims: [usize; 3],
    start: Vec<usize>,
    faces: Vec<usize>,
    bounds: Aabb,
    /// The search margin ([`SearchOptions::margin`]), mm.
    margin: f64,
}

impl FaceGrid {
    fn new(master: &ContactSurface, x: &[Vector3<f64>], margin: f64) -> Self {
        let boxes: Vec<Aabb> = master
            .faces
            .iter()
            .map(|f| {
                let mut b = Aabb::empty();
                for &n in &f.nodes {
                    b.add(&x[n]);
                }
                let size = (b.max - b.min).amax();
                b.inflated(margin + 0.25 * size)
            })
            .collect();
        let mut bounds = Aabb::empty();
        let mut mean = 0.0;
        for b in &boxes {
            bounds.add(&b.min);
            bounds.add(&b.max);
            mean += (b.max - b.min).amax();
        }
        let n = boxes.len().max(1);
        let extent = bounds.max - bounds.min;
        let mut cell = (mean / n as f64).max(1e-300);
        // At most about 8 cells per face.
        while (0..3)
            .map(|i| (extent[i] / cell).ceil().max(1.0))
            .product::<f64>()
            > 8.0 * n as f64
        {
            cell *= 1.5;
        }
        let dims: [usize; 3] = std::array::from_fn(|i| ((extent[i] / cell).ceil() as usize).max(1));
        let mut grid = Self {
            boxes,
            origin: bounds.min,
            cell,
            dims,
            start: vec![0; dims[0] * dims[1] * dims[2] + 1],
            faces: Vec::new(),
            bounds,
            margin,
        };
        // Count, prefix sums, fill: faces in index order within each cell.
        for pass in 0..2 {
            let mut fill = grid.start.clone();
            for (fi, b) in grid.boxes.iter().enumerate() {
                let (lo, hi) = (grid.index(&b.min), grid.index(&b.max));
                for i in lo[0]..=hi[0] {
                    for j in lo[1]..=hi[1] {
                        for k in lo[2]..=hi[2] {
                            let c = grid.cell_id([i, j, k]);
                            if pass == 0 {
                                grid.start[c + 1] += 1;
                            } else {
                                grid.faces[fill[c]] = fi;
                                fill[c] += 1;
                            }
                        }
                    }
                }
            }
            if pass == 0 {
                for c in 0..grid.start.len() - 1 {
                    grid.start[c + 1] += grid.start[c];
                }
                grid.faces = vec![0; grid.start[grid.start.len() - 1]];
            }
        }
        grid
    }

    fn index(&self, p: &Vector3<f64>) -> [usize; 3] {
        std::array::from_fn(|i| {
            let c = ((p[i] - self.origin[i]) / self.cell).floor();
            (c.max(0.0) as usize).min(self.dims[i] - 1)
        })
    }

    fn cell_id(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Faces whose box holds `p`, in index order.
    fn candidates<'a>(&'a self, p: &'a Vector3<f64>) -> impl Iterator<Item = usize> + 'a {
        let range = if self.bounds.contains(p) {
            let c = self.cell_id(self.index(p));
            self.start[c]..self.start[c + 1]
        } else {
            0..0
        };
        self.faces[range]
            .iter()
            .copied()
            .filter(move |&f| self.boxes[f].contains(p))
    }
}

/// Step 4 of the module docs: the master face of the point `xs` and its
/// projection, or `None`.
fn select_master(
    master: &ContactSurface,
    grid: &FaceGrid,
    x: &[Vector3<f64>],
    xs: &Vector3<f64>,
) -> Option<(usize, Projection)> {
    let mut best: Option<(usize, Projection)> = None;
    for fm in grid.candidates(xs) {
        let y = master.faces[fm].nodes.map(|n| x[n]);
        // Faces whose corner plane puts the point far outside are
        // not tried (the curved face's projection is close to it).
        let Some(start) = linear_start(&y, xs).filter(|&z| violation(z) < LINEAR_FILTER) else {
            continue;
        };
        let Some(pr) = newton_projection(&y, xs, start) else {
            continue;
        };
        if pr.violation > MAX_VIOLATION || pr.gap < -grid.margin {
            continue;
        }
        let better = match &best {
            None => true,
            Some((_, b)) => {
                let (inside, b_inside) = (
                    pr.violation <= INSIDE_TOLERANCE,
                    b.violation <= INSIDE_TOLERANCE,
                );
                match (inside, b_inside) {
                    (true, false) => true,
                    (false, true) => false,
                    (true, true) => pr.distance < b.distance,
                    (false, false) => pr.violation < b.violation,
                }
            }
        };
        if better {
            best = Some((fm, pr));
        }
    }
    best
}

/// One contact element: a slave face and a master face with active points.
#[derive(Debug, Clone)]
pub struct ContactElement {
    pub slave_face: usize,
    pub master_face: usize,
    /// Slave face's nodes, then the master face's.
    pub nodes: [usize; 12],
    /// `∂Πc/∂u` of the element, DOF `3a + i` over [`Self::nodes`], N.
    pub residual: PairVector,
    /// Its symmetric tangent (zero when not requested), N/mm.
    pub tangent: PairMatrix,
}

impl ContactElement {
    /// Global DOFs `3 n + i` of the residual's and tangent's rows, the
    /// numbering of [`crate::assembly::Dofs`] before constraints.
    pub fn dofs(&self) -> [usize; 36] {
        std::array::from_fn(|k| 3 * self.nodes[k / 3] + k % 3)
    }
}

/// What one pass (or one pair) contributes at the current configuration.
#[derive(Debug, Clone, Default)]
pub struct SurfaceContact {
    pub elements: Vec<ContactElement>,
    /// `Πc`, N·mm.
    pub energy: f64,
    /// `∫ p dA₀`, N.
    pub normal_force: f64,
    /// `∫ p n_m dA₀`: the force on the slave (on the first surface of a
    /// pair), N.
    pub force_on_slave: Vector3<f64>,
    /// Largest penetration `−g` at a quadrature point (0 if none), mm.
    pub max_penetration: f64,
    /// Active quadrature points.
    pub active_points: usize,
    /// The master face of every active point, keyed as [`FaceMemory`].
    pub faces: Vec<((usize, usize, usize), usize)>,
}

/// `φ(s)` of the module docs, the energy whose derivative is
/// [`Penalty::pressure`].
fn penalty_energy(law: &Penalty, s: f64) -> f64 {
    let (eps, s0) = (law.stiffness, law.smoothing);
    if s < s0 {
        eps * s * s * s / (6.0 * s0)
    } else {
        eps * (0.5 * s * s - 0.5 * s0 * s + s0 * s0 / 6.0)
    }
}

/// One pass: `slave`'s quadrature points against `master` (steps 2–5) at the
/// current positions `x` of all nodes.
pub fn contact_pass(
    slave: &ContactSurface,
    master: &ContactSurface,
    x: &[Vector3<f64>],
    penalty: &Penalty,
    search: &SearchOptions,
    tangent: bool,
) -> SurfaceContact {
    contact_pass_remembering(slave, master, x, penalty, search, tangent, None)
}

/// [`contact_pass`] keeping the master faces of `memory` ([`STICK_VIOLATION`]).
pub fn contact_pass_remembering(
    slave: &ContactSurface,
    master: &ContactSurface,
    x: &[Vector3<f64>],
    penalty: &Penalty,
    search: &SearchOptions,
    tangent: bool,
    memory: Option<&FaceMemory>,
) -> SurfaceContact {
    pass(
        slave,
        master,
        x,
        penalty,
        search,
        tangent,
        true,
        (memory, 0),
    )
}

/// [`contact_pass`], with the second derivative of the gap in the tangent
/// unless `!geometric` (the tests show its absence is detected).
#[allow(clippy::too_many_arguments)]
fn pass(
    slave: &ContactSurface,
    master: &ContactSurface,
    x: &[Vector3<f64>],
    penalty: &Penalty,
    search: &SearchOptions,
    tangent: bool,
    geometric: bool,
    (memory, pass_index): (Option<&FaceMemory>, usize),
) -> SurfaceContact {
    let mut out = SurfaceContact::default();
    if master.faces.is_empty() || slave.faces.is_empty() {
        return out;
    }
    let grid = FaceGrid::new(master, x, search.margin);
    let hess = tri6_hessians();
    for (fs, sf) in slave.faces.iter().enumerate() {
        let xs_nodes = sf.nodes.map(|n| x[n]);
        let face_start = out.elements.len();
        for (qi, qp) in sf.points.iter().enumerate() {
            let xs: Vector3<f64> = (0..6).map(|a| xs_nodes[a] * qp.shape[a]).sum();
            // Step 4: the master face (the remembered one while it holds).
            let key = (pass_index, fs, qi);
            let remembered = memory.and_then(|m| m.get(&key)).and_then(|&fm| {
                let y = master.faces[fm].nodes.map(|n| x[n]);
                let pr = newton_projection(&y, &xs, linear_start(&y, &xs)?)?;
                (pr.violation <= STICK_VIOLATION && pr.gap >= -search.margin).then_some((fm, pr))
            });
            let Some((fm, pr)) = remembered.or_else(|| select_master(master, &grid, x, &xs)) else {
                continue;
            };
            let g = pr.gap;
            if g >= 0.0 {
                continue;
            }
            // Step 5.
            let s = -g;
            let (p, dp) = penalty.pressure(s);
            let w = qp.area;
            let n = pr.normal;
            out.energy += w * penalty_energy(penalty, s);
            out.normal_force += w * p;
            out.force_on_slave += n * (w * p);
            out.max_penetration = out.max_penetration.max(s);
            out.active_points += 1;
            out.faces.push((key, fm));
            let el = match out.elements[face_start..]
                .iter()
                .position(|e| e.master_face == fm)
            {
                Some(k) => face_start + k,
                None => {
                    let mnodes = master.faces[fm].nodes;
                    out.elements.push(ContactElement {
                        slave_face: fs,
                        master_face: fm,
                        nodes: std::array::from_fn(
                            |k| if k < 6 { sf.nodes[k] } else { mnodes[k - 6] },
                        ),
                        residual: PairVector::zeros(),
                        tangent: PairMatrix::zeros(),
                    });
                    out.elements.len() - 1
                }
            };
            let y = master.faces[fm].nodes.map(|n| x[n]);
            let geo = patch_point(&y, pr.zeta, &hess);
            let mut grad = PairVector::zeros();
            for a in 0..6 {
                for i in 0..3 {
                    grad[3 * a + i] = qp.shape[a] * n[i];
                    grad[18 + 3 * a + i] = -geo.shape[a] * n[i];
                }
            }
            let e = &mut out.elements[el];
            e.residual.axpy(-w * p, &grad, 1.0);
            if !tangent {
                continue;
            }
            let (mut t, mut sf_) = (Forms::zeros(), Forms::zeros());
            for al in 0..2 {
                for a in 0..6 {
                    for i in 0..3 {
                        t[(3 * a + i, al)] = qp.shape[a] * geo.a[al][i];
                        t[(18 + 3 * a + i, al)] = -geo.shape[a] * geo.a[al][i];
                        sf_[(18 + 3 * a + i, al)] = geo.dshape[a][al] * n[i];
                    }
                }
            }
            let m = geo.metric();
            let h = geo.second(&n);
            let amat = m - h * g;
            let (Some(minv), Some(ainv)) = (m.try_inverse(), amat.try_inverse()) else {
                continue;
            };
            let z = (t + sf_ * g) * ainv;
            let sm = sf_ * minv;
            let cross = sm * amat * z.transpose();
            let d2g = sm * sf_.transpose() * g
                - cross
                - cross.transpose()
                - z * (h * minv * amat) * z.transpose();
            let mut k = grad * grad.transpose() * (w * dp);
            if geometric {
                k -= d2g * (w * p);
            }
            k = (k + k.transpose()) * 0.5;
            e.tangent += k;
        }
    }
    out
}

/// Both passes of a pair with `ε/2` each (module docs); the elements of the
/// pass with `a` as slave come first, and `force_on_slave` is the force on
/// `a`.
pub fn pair_contact(
    a: &ContactSurface,
    b: &ContactSurface,
    x: &[Vector3<f64>],
    penalty: &Penalty,
    search: &SearchOptions,
    tangent: bool,
) -> SurfaceContact {
    pair_contact_remembering(a, b, x, penalty, search, tangent, None)
}

/// [`pair_contact`] keeping the master faces of `memory` ([`STICK_VIOLATION`]).
pub fn pair_contact_remembering(
    a: &ContactSurface,
    b: &ContactSurface,
    x: &[Vector3<f64>],
    penalty: &Penalty,
    search: &SearchOptions,
    tangent: bool,
    memory: Option<&FaceMemory>,
) -> SurfaceContact {
    let half = Penalty {
        stiffness: 0.5 * penalty.stiffness,
        smoothing: penalty.smoothing,
    };
    let mut out = pass(a, b, x, &half, search, tangent, true, (memory, 0));
    let other = pass(b, a, x, &half, search, tangent, true, (memory, 1));
    out.faces.extend(other.faces);
    out.energy += other.energy;
    out.normal_force += other.normal_force;
    out.force_on_slave -= other.force_on_slave;
    out.max_penetration = out.max_penetration.max(other.max_penetration);
    out.active_points += other.active_points;
    out.elements.extend(other.elements);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    type V = Vector3<f64>;

    /// A structured TRI6 mesh of the square `[−a, a]²` of parameters, `n × n`
    /// cells split by their rising diagonal, nodes appended to `nodes` through
    /// `map`; counter-clockwise in `(u, v)` unless `flip`.
    fn grid_patch(
        n: usize,
        a: f64,
        map: impl Fn(f64, f64) -> [f64; 3],
        flip: bool,
        nodes: &mut Vec<[f64; 3]>,
    ) -> Vec<[usize; 6]> {
        let m = 2 * n + 1;
        let base = nodes.len();
        for j in 0..m {
            for i in 0..m {
                let (u, v) = (-a + a * i as f64 / n as f64, -a + a * j as f64 / n as f64);
                nodes.push(map(u, v));
            }
        }
        let id = |i: usize, j: usize| base + j * m + i;
        let mut faces = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let (i0, j0) = (2 * i, 2 * j);
                for c in [
                    [(i0, j0), (i0 + 2, j0), (i0 + 2, j0 + 2)],
                    [(i0, j0), (i0 + 2, j0 + 2), (i0, j0 + 2)],
                ] {
                    let c = if flip { [c[0], c[2], c[1]] } else { c };
                    let mid =
                        |p: (usize, usize), q: (usize, usize)| id((p.0 + q.0) / 2, (p.1 + q.1) / 2);
                    faces.push([
                        id(c[0].0, c[0].1),
                        id(c[1].0, c[1].1),
                        id(c[2].0, c[2].1),
                        mid(c[0], c[1]),
                        mid(c[1], c[2]),
                        mid(c[2], c[0]),
                    ]);
                }
            }
        }
        faces
    }

    /// Point of the sphere of centre `c` and radius `r` seen from its centre
    /// in the direction `(u, v, ±r)` (`up` for the top cap).
    fn on_sphere(c: [f64; 3], r: f64, up: bool) -> impl Fn(f64, f64) -> [f64; 3] {
        move |u, v| {
            let d = V::new(u, v, if up { r } else { -r }).normalize() * r;
            [c[0] + d[0], c[1] + d[1], c[2] + d[2]]
        }
    }

    /// A curved TRI6 on the unit sphere's top, corners at the directions
    /// `(u, v, 1)`, edge nodes on the sphere too.
    fn sphere_tri6(c: [[f64; 2]; 3], radius: f64) -> [V; 6] {
        let f = on_sphere([0.0, 0.0, 0.0], radius, true);
        let mut y = [V::zeros(); 6];
        for k in 0..3 {
            y[k] = V::from(f(c[k][0], c[k][1]));
        }
        for (k, &[a, b]) in TRI6_EDGES.iter().enumerate() {
            let mid = (y[a] + y[b]).normalize() * radius;
            y[3 + k] = mid;
        }
        y
    }

    /// Smallest distance from `p` to the triangle of `y` by sampling `k²/2`
    /// parameter points (an independent reference for the projections).
    fn sampled_distance(y: &[V; 6], p: &V, k: usize) -> f64 {
        let mut best = f64::INFINITY;
        for i in 0..=k {
            for j in 0..=k - i {
                let (u, v) = (i as f64 / k as f64, j as f64 / k as f64);
                let nsh = tri6_values(u, v);
                let x: V = (0..6).map(|b| y[b] * nsh[b]).sum();
                best = best.min((p - x).norm());
            }
        }
        best
    }

    #[test]
    fn projection_on_a_flat_tri6_is_the_plane_projection() {
        // A tilted plane; edge nodes moved within it so x(ζ) is not affine.
        let (o, e1, e2) = (
            V::new(0.1, 0.2, 0.3),
            V::new(1.0, 0.2, 0.3),
            V::new(-0.1, 0.9, -0.4),
        );
        let at = |s: f64, t: f64| o + e1 * s + e2 * t;
        let y = [
            at(0.0, 0.0),
            at(1.0, 0.0),
            at(0.0, 1.0),
            at(0.55, -0.05),
            at(0.45, 0.6),
            at(0.05, 0.45),
        ];
        let n = e1.cross(&e2).normalize();
        for (s, t, h) in [(0.2, 0.3, 0.4), (0.6, 0.1, -0.2), (0.05, 0.8, 1e-3)] {
            let q = at(s, t) + n * h;
            let pr = project_extended(&y, &q).unwrap();
            let plane = q - n * n.dot(&(q - o));
            assert!(
                (pr.point - plane).norm() < 1e-13,
                "{:e}",
                (pr.point - plane).norm()
            );
            assert!((pr.gap - h).abs() < 1e-13 && (pr.normal - n).norm() < 1e-13);
            assert_eq!(pr.violation, 0.0);
        }
    }

    #[test]
    fn projection_on_a_sphere_patch_is_orthogonal_and_the_nearest_point() {
        let y = sphere_tri6([[-0.3, -0.2], [0.35, -0.25], [0.0, 0.4]], 2.0);
        let mut worst: f64 = 0.0;
        for (k, q) in [
            V::new(0.05, 0.0, 2.1),
            V::new(-0.1, 0.1, 1.8),
            V::new(0.2, -0.15, 2.5),
            V::new(0.0, 0.25, 1.95),
        ]
        .iter()
        .enumerate()
        {
            let pr = project_extended(&y, q).unwrap();
            let g = patch_point(&y, pr.zeta, &tri6_hessians());
            let r = q - pr.point;
            for a in &g.a {
                worst = worst.max((r.dot(a) / a.norm()).abs());
            }
            assert_eq!(pr.violation, 0.0, "{k}");
            // Outward (away from the centre), and the nearest sampled point.
            assert!(pr.normal.dot(&pr.point) > 0.0);
            assert!((pr.gap.abs() - pr.distance).abs() < 1e-12);
            let sampled = sampled_distance(&y, q, 400);
            assert!(
                pr.distance <= sampled + 1e-14 && sampled - pr.distance < 1e-5,
                "{k}"
            );
            // Close to the exact sphere's answer (TRI6 geometric error).
            assert!((pr.gap - (q.norm() - 2.0)).abs() < 1e-3, "{k}: {}", pr.gap);
        }
        assert!(worst < 1e-10, "{worst:e}");
    }

    #[test]
    fn projection_beyond_an_edge_falls_back_to_the_edge() {
        let y = sphere_tri6([[-0.3, -0.2], [0.35, -0.25], [0.0, 0.4]], 2.0);
        // Beyond edge 0–1 (v < −0.2): the clamped point lies on it.
        let q = V::new(0.05, -0.6, 2.05);
        let pr = project_clamped(&y, &q);
        assert!(
            pr.zeta[1].abs() < 1e-15 && pr.zeta[0] > 0.0 && pr.zeta[0] < 1.0,
            "{:?}",
            pr.zeta
        );
        let g = patch_point(&y, pr.zeta, &tri6_hessians());
        let r = q - pr.point;
        assert!((r.dot(&g.a[0]) / g.a[0].norm()).abs() < 1e-10);
        let sampled = sampled_distance(&y, &q, 400);
        assert!(pr.distance <= sampled + 1e-14 && sampled - pr.distance < 1e-5);
        // The unconstrained projection was outside.
        assert!(project_extended(&y, &q).is_none_or(|e| e.violation > 0.0));
        // Beyond a corner: the corner.
        let q = y[0] + (y[0] - (y[1] + y[2]) * 0.5) * 0.5 + V::new(0.0, 0.0, 0.1);
        let pr = project_clamped(&y, &q);
        assert!((pr.point - y[0]).norm() < 1e-12, "{:?}", pr.zeta);
    }

    /// Slave and master single-face surfaces for the derivative checks: the
    /// master a curved sphere patch (nodes 0–5), the slave a small curved face
    /// rotated and pushed into it (nodes 6–11), all nodes perturbed.
    fn two_faces(push: f64) -> (ContactSurface, ContactSurface, Vec<V>) {
        let mut y = sphere_tri6([[-0.6, -0.5], [0.7, -0.4], [0.0, 0.8]], 2.0).to_vec();
        for v in &mut y {
            v.z -= 2.0; // top of the sphere at z = 0
        }
        // Slave: clockwise in (x, y), so its outward normal points down.
        let c = [
            V::new(-0.15, -0.1, 0.0),
            V::new(0.0, 0.2, 0.0),
            V::new(0.2, -0.1, 0.0),
        ];
        let mut s = c.to_vec();
        for &[a, b] in &TRI6_EDGES {
            s.push((c[a] + c[b]) * 0.5 + V::new(0.0, 0.0, -0.01));
        }
        let rot = nalgebra::Rotation3::from_scaled_axis(V::new(0.08, -0.05, 0.3));
        for v in &mut s {
            *v = rot * *v + V::new(0.03, -0.02, -push);
        }
        let mut x: Vec<V> = y.into_iter().chain(s).collect();
        let mut seed = 7u64;
        for v in &mut x {
            for i in 0..3 {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                v[i] += 0.004 * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
            }
        }
        let reference: Vec<[f64; 3]> = x.iter().map(|v| [v.x, v.y, v.z]).collect();
        let master = ContactSurface::new(&[[0, 1, 2, 3, 4, 5]], &reference).unwrap();
        let slave = ContactSurface::new(&[[6, 7, 8, 9, 10, 11]], &reference).unwrap();
        (slave, master, x)
    }

    #[test]
    fn residual_and_tangent_match_finite_differences_of_energy_and_residual() {
        let search = SearchOptions { margin: 0.5 };
        // Smoothed part only (s < s0), linear part only (s > s0), plain law.
        for (push, law) in [
            (
                0.05,
                Penalty {
                    stiffness: 100.0,
                    smoothing: 0.5,
                },
            ),
            (
                0.05,
                Penalty {
                    stiffness: 100.0,
                    smoothing: 0.005,
                },
            ),
            (0.08, Penalty::plain(100.0)),
        ] {
            let (slave, master, x) = two_faces(push);
            let c = contact_pass(&slave, &master, &x, &law, &search, true);
            assert_eq!((c.elements.len(), c.active_points), (1, 7));
            let e = &c.elements[0];
            // The smoothed case has every point on the cubic onset.
            if law.smoothing > 0.1 {
                assert!(c.max_penetration < law.smoothing);
            }
            let eval = |dof: usize, d: f64| {
                let mut xp = x.clone();
                xp[e.nodes[dof / 3]][dof % 3] += d;
                contact_pass(&slave, &master, &xp, &law, &search, false)
            };
            let h = 1e-6;
            let (mut er, mut ek): (f64, f64) = (0.0, 0.0);
            for dof in 0..36 {
                let (p, m) = (eval(dof, h), eval(dof, -h));
                let fd = (p.energy - m.energy) / (2.0 * h);
                er = er.max((fd - e.residual[dof]).abs());
                let col = (p.elements[0].residual - m.elements[0].residual) / (2.0 * h);
                ek = ek.max((col - e.tangent.column(dof)).amax());
            }
            let (er, ek) = (er / e.residual.amax(), ek / e.tangent.amax());
            println!(
                "s0 = {}: residual vs energy {er:.2e}, tangent vs residual {ek:.2e}",
                law.smoothing
            );
            assert!(er < 1e-6 && ek < 1e-5, "{er:e} {ek:e}");
            assert!((e.tangent - e.tangent.transpose()).amax() < 1e-12 * e.tangent.amax());
            // Without the projection and normal terms the check fails.
            let naive = pass(&slave, &master, &x, &law, &search, true, false, (None, 0));
            let mut en: f64 = 0.0;
            for dof in 0..36 {
                let (p, m) = (eval(dof, h), eval(dof, -h));
                let col = (p.elements[0].residual - m.elements[0].residual) / (2.0 * h);
                en = en.max((col - naive.elements[0].tangent.column(dof)).amax());
            }
            assert!(en > 1e-3 * e.tangent.amax(), "{en:e}");
        }
    }

    fn positions(nodes: &[[f64; 3]]) -> Vec<V> {
        nodes.iter().map(|&p| V::from(p)).collect()
    }

    /// Two flat unit squares, nonmatching TRI6 meshes: `a` the bottom face of
    /// an upper block at `z = −overlap` (outward −z), `b` the top of a lower
    /// block at z = 0 (outward +z).
    fn flat_pair(overlap: f64) -> (ContactSurface, ContactSurface, Vec<[f64; 3]>) {
        let mut nodes = Vec::new();
        let fa = grid_patch(
            4,
            0.5,
            |u, v| [u + 0.5, v + 0.5, -overlap],
            true,
            &mut nodes,
        );
        let fb = grid_patch(3, 0.5, |u, v| [u + 0.5, v + 0.5, 0.0], false, &mut nodes);
        let a = ContactSurface::new(&fa, &nodes).unwrap();
        let b = ContactSurface::new(&fb, &nodes).unwrap();
        (a, b, nodes)
    }

    /// The subdivided rule integrates every monomial of degree ≤ 5 exactly
    /// (`∫ uᵃ vᵇ = a! b! / (a + b + 2)!` on the triangle), as the 7-point
    /// rule does, and gives a curved face the same area.
    #[test]
    fn subdivided_slave_rule_is_exact_to_degree_five_and_keeps_the_area() {
        let fact = |n: usize| (1..=n).map(|i| i as f64).product::<f64>();
        for k in 1..=3 {
            let rule = subdivided_rule(k);
            assert_eq!(rule.len(), 7 * k * k);
            for a in 0..=5 {
                for b in 0..=5 - a {
                    let q: f64 = rule
                        .iter()
                        .map(|&([u, v], w)| w * u.powi(a as i32) * v.powi(b as i32))
                        .sum();
                    let exact = fact(a) * fact(b) / fact(a + b + 2);
                    assert!(
                        (q - exact).abs() < 1e-15,
                        "k {k}, u^{a} v^{b}: {q} vs {exact}"
                    );
                }
            }
        }
        let y = sphere_tri6([[0.1, 0.2], [0.5, 0.15], [0.3, 0.6]], 2.0);
        let reference: Vec<[f64; 3]> = y.iter().map(|p| [p.x, p.y, p.z]).collect();
        let one = ContactSurface::new(&[[0, 1, 2, 3, 4, 5]], &reference).unwrap();
        let four = ContactSurface::subdivided(&[[0, 1, 2, 3, 4, 5]], &reference, 2).unwrap();
        assert_eq!(four.faces[0].points.len(), 28);
        assert!((four.area() / one.area() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn flat_patch_test_gives_penalty_times_overlap_times_area_and_action_reaction() {
        let overlap = 0.01;
        let (a, b, nodes) = flat_pair(overlap);
        assert!((a.area() - 1.0).abs() < 1e-14 && (b.area() - 1.0).abs() < 1e-14);
        let x = positions(&nodes);
        let search = SearchOptions { margin: 0.1 };
        for law in [
            Penalty::plain(100.0),
            Penalty {
                stiffness: 100.0,
                smoothing: 0.004,
            },
        ] {
            let c = pair_contact(&a, &b, &x, &law, &search, false);
            let exact = law.pressure(overlap).0 * 1.0;
            let rel = (c.normal_force - exact).abs() / exact;
            println!(
                "patch test s0 = {}: F = {:.15} vs {exact}, rel {rel:.1e}",
                law.smoothing, c.normal_force
            );
            assert!(rel < 1e-8, "{rel:e}");
            assert_eq!(c.active_points, 2 * 7 * (a.faces.len() + b.faces.len()) / 2);
            assert!((c.force_on_slave - V::new(0.0, 0.0, exact)).norm() < 1e-8 * exact);
            assert!((c.max_penetration - overlap).abs() < 1e-15);
            // Action = reaction: residuals on a's nodes against those on b's.
            let on_a = |n: usize| n < nodes.len() - (2 * 3 + 1) * (2 * 3 + 1);
            let (mut ra, mut rb) = (V::zeros(), V::zeros());
            for e in &c.elements {
                for (k, &n) in e.nodes.iter().enumerate() {
                    let r = V::new(
                        e.residual[3 * k],
                        e.residual[3 * k + 1],
                        e.residual[3 * k + 2],
                    );
                    if on_a(n) {
                        ra += r;
                    } else {
                        rb += r;
                    }
                }
            }
            assert!((ra + rb).norm() < 1e-14 * exact, "{:e}", (ra + rb).norm());
            assert!((ra + c.force_on_slave).norm() < 1e-12 * exact);
        }
    }

    /// Caps of two unit spheres along z, `a` the top of the lower one (centre
    /// at the origin), `b` the bottom of the upper one (centre at `2 − δ`),
    /// meshed with `na` and `nb` cells a side.
    fn caps(
        na: usize,
        nb: usize,
        delta: f64,
    ) -> (ContactSurface, ContactSurface, Vec<[f64; 3]>, usize) {
        let mut nodes = Vec::new();
        let fa = grid_patch(
            na,
            0.4,
            on_sphere([0.0, 0.0, 0.0], 1.0, true),
            false,
            &mut nodes,
        );
        let split = nodes.len();
        let fb = grid_patch(
            nb,
            0.4,
            on_sphere([0.0, 0.0, 2.0 - delta], 1.0, false),
            true,
            &mut nodes,
        );
        let a = ContactSurface::new(&fa, &nodes).unwrap();
        let b = ContactSurface::new(&fb, &nodes).unwrap();
        (a, b, nodes, split)
    }

    /// `ε ∫ ⟨R − |x − c_a|⟩ dA` over the exact sphere `b` (Simpson in the polar
    /// angle up to the rim): the force of either pass on exact spheres.
    fn exact_sphere_force(eps: f64, delta: f64) -> f64 {
        let d = 2.0 - delta;
        // Rim: |x − c_a| = 1 with x = c_b + (sin θ, 0, −cos θ).
        let rim = ((d * d) / (2.0 * d)).acos();
        let pen = |t: f64| 1.0 - (t.sin().powi(2) + (d - t.cos()).powi(2)).sqrt();
        let n = 20_000;
        let hs = rim / n as f64;
        let mut sum = 0.0;
        for k in 0..=n {
            let t = k as f64 * hs;
            let w = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += w * pen(t).max(0.0) * 2.0 * std::f64::consts::PI * t.sin();
        }
        eps * sum * hs / 3.0
    }

    #[test]
    fn curved_contact_force_hardly_depends_on_which_surface_is_slave() {
        let (eps, delta) = (1000.0, 0.02);
        let (a, b, nodes, _) = caps(16, 21, delta);
        let x = positions(&nodes);
        let search = SearchOptions { margin: 0.05 };
        let law = Penalty::plain(eps);
        let exact = exact_sphere_force(eps, delta);
        let ab = contact_pass(&a, &b, &x, &law, &search, false).normal_force;
        let ba = contact_pass(&b, &a, &x, &law, &search, false).normal_force;
        let pair = pair_contact(&a, &b, &x, &law, &search, false);
        let swapped = pair_contact(&b, &a, &x, &law, &search, false);
        let clock = std::time::Instant::now();
        let with_k = pair_contact(&a, &b, &x, &law, &search, true);
        println!(
            "caps: {} + {} faces, {} elements, {} active points; pair with tangent in {:.1} ms",
            a.faces.len(),
            b.faces.len(),
            with_k.elements.len(),
            with_k.active_points,
            clock.elapsed().as_secs_f64() * 1e3
        );
        assert_eq!(with_k.normal_force, pair.normal_force);
        println!(
            "caps: exact {exact:.6}, a slave {ab:.6} ({:+.3} %), b slave {ba:.6} ({:+.3} %), pair {:.6} ({:+.3} %), swap changes a single pass by {:.3} %",
            100.0 * (ab / exact - 1.0),
            100.0 * (ba / exact - 1.0),
            pair.normal_force,
            100.0 * (pair.normal_force / exact - 1.0),
            100.0 * ((ab - ba) / pair.normal_force).abs()
        );
        assert!(((ab - ba) / pair.normal_force).abs() < 5e-3);
        assert!((pair.normal_force - swapped.normal_force).abs() < 1e-12 * exact);
        assert!((pair.force_on_slave + swapped.force_on_slave).norm() < 1e-12 * exact);
        assert!((pair.normal_force / exact - 1.0).abs() < 2e-3);
        // On a, down the axis (the meshes are symmetric under a half turn), and Hertz-like: ε π δ² R_eff with R_eff = 1/2.
        println!("force on a {:.3e}", pair.force_on_slave);
        assert!(pair.force_on_slave.xy().norm() < 1e-9 * exact && pair.force_on_slave.z < 0.0);
        let parabolic = eps * std::f64::consts::PI * delta * delta * 0.5;
        assert!(
            (exact / parabolic - 1.0).abs() < 2e-2,
            "{exact} {parabolic}"
        );
    }

    #[test]
    fn newton_on_a_rigid_translation_converges_quadratically() {
        // Cap b translated by t against the fixed cap a, a linear spring
        // k (t − t0) pulling it in; smoothed penalty (C¹ pressure).
        let (a, b, nodes, split) = caps(10, 13, 0.0);
        let reference = positions(&nodes);
        let law = Penalty {
            stiffness: 1000.0,
            smoothing: 0.005,
        };
        let search = SearchOptions { margin: 0.1 };
        let (k_s, t0) = (10.0, V::new(0.03, -0.02, -0.04));
        let eval = |t: &V| {
            let x: Vec<V> = reference
                .iter()
                .enumerate()
                .map(|(n, p)| if n >= split { p + t } else { *p })
                .collect();
            let c = pair_contact(&a, &b, &x, &law, &search, true);
            let mut r = (t - t0) * k_s;
            let mut j = nalgebra::Matrix3::identity() * k_s;
            for e in &c.elements {
                for (p, &np) in e.nodes.iter().enumerate() {
                    if np < split {
                        continue;
                    }
                    for i in 0..3 {
                        r[i] += e.residual[3 * p + i];
                    }
                    for (q, &nq) in e.nodes.iter().enumerate() {
                        if nq >= split {
                            j += e.tangent.fixed_view::<3, 3>(3 * p, 3 * q);
                        }
                    }
                }
            }
            (r, j, c)
        };
        let mut t = V::new(0.0, 0.0, -0.01);
        let mut res = Vec::new();
        for _ in 0..20 {
            let (r, j, _) = eval(&t);
            res.push(r.norm());
            if r.norm() < 1e-12 * k_s * t0.norm() {
                break;
            }
            t -= j.lu().solve(&r).unwrap();
        }
        let (_, _, c) = eval(&t);
        let ratios: Vec<f64> = res.windows(2).map(|w| w[1] / (w[0] * w[0])).collect();
        let show = |v: &[f64]| {
            v.iter()
                .map(|r| format!("{r:.3e}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        println!(
            "|R_k| = {}\nr_(k+1)/r_k^2 = {}\nt = {t:.6e}, F = {:.6}, max penetration {:.4e}",
            show(&res),
            show(&ratios),
            c.normal_force,
            c.max_penetration
        );
        assert!(
            res.len() <= 10 && *res.last().unwrap() < 1e-12 * k_s * t0.norm(),
            "{res:?}"
        );
        assert!(
            c.max_penetration > law.smoothing,
            "the linear part is reached"
        );
        // Quadratic: the ratios stay bounded where the residual is small.
        let asymptotic: Vec<f64> = res
            .windows(2)
            .filter(|w| w[0] < 1e-2 * res[0] && w[1] > 1e-13 * res[0])
            .map(|w| w[1] / (w[0] * w[0]))
            .collect();
        assert!(!asymptotic.is_empty());
        for q in &asymptotic {
            assert!(q * res[0] < 100.0, "{q:e}");
        }
    }

    #[test]
    fn broad_phase_pairs_only_nearby_surfaces_and_bad_faces_are_refused() {
        let (a, b, nodes, _) = caps(3, 3, 0.0);
        let x = positions(&nodes);
        let far: Vec<[usize; 6]> = a.faces.iter().map(|f| f.nodes).collect();
        let shifted: Vec<V> = x
            .iter()
            .map(|p| p + V::new(5.0, 0.0, 0.0))
            .chain(x.iter().copied())
            .collect();
        let moved: Vec<[usize; 6]> = far.iter().map(|f| f.map(|n| n + x.len())).collect();
        let mut refs: Vec<[f64; 3]> = shifted.iter().map(|v| [v.x, v.y, v.z]).collect();
        refs.truncate(2 * x.len());
        let c = ContactSurface::new(&far, &refs).unwrap(); // a, 5 mm along x
        let a2 = ContactSurface::new(&moved, &refs).unwrap(); // a in place
        let b2 = ContactSurface::new(
            &b.faces
                .iter()
                .map(|f| f.nodes.map(|n| n + x.len()))
                .collect::<Vec<_>>(),
            &refs,
        )
        .unwrap();
        assert_eq!(broad_phase(&[c, a2, b2], &shifted, 0.01), vec![(1, 2)]);
        assert_eq!(
            ContactSurface::new(&[[0, 1, 2, 3, 4, 99]], &nodes[..10]).unwrap_err(),
            SurfaceError::NodeOutOfRange {
                face: 0,
                node: 99,
                nodes: 10
            }
        );
        let flat = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        let e = ContactSurface::new(&[[0, 1, 2, 0, 1, 2]], &flat).unwrap_err();
        assert!(
            e.to_string().contains("face 0") && e.to_string().contains("area"),
            "{e}"
        );
    }

    #[test]
    fn a_point_over_a_convex_ridge_takes_the_face_it_is_least_outside() {
        // Roof z = −k|x| of two flat faces sharing the edge x = 0.
        let k = 0.1;
        let c = [
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, -k],
            [-1.0, 0.0, -k],
        ];
        let mid = |a: usize, b: usize| std::array::from_fn(|i| 0.5 * (c[a][i] + c[b][i]));
        let nodes = vec![
            c[0],
            c[1],
            c[2],
            c[3],
            mid(0, 2),
            mid(2, 1),
            mid(1, 0),
            mid(1, 3),
            mid(3, 0),
        ];
        let roof = ContactSurface::new(&[[0, 2, 1, 4, 5, 6], [0, 1, 3, 6, 7, 8]], &nodes).unwrap();
        let x = positions(&nodes);
        // Slightly right of the ridge: outside both faces, nearer the right one's edge.
        let p = V::new(0.001, 0.3, 0.05);
        let (f, pr) = roof.closest_point(&x, &p, 0.1).unwrap();
        let n = V::new(k, 0.0, 1.0).normalize();
        assert_eq!(f, 0);
        assert!(pr.violation > 0.0 && pr.violation < MAX_VIOLATION);
        assert!((pr.gap - n.dot(&p)).abs() < 1e-14 && (pr.normal - n).norm() < 1e-14);
        // Inside the right face: its own plane projection.
        let (f, pr) = roof
            .closest_point(&x, &V::new(0.3, 0.3, 0.02), 0.1)
            .unwrap();
        assert_eq!((f, pr.violation), (0, 0.0));
        let (f, pr) = roof
            .closest_point(&x, &V::new(-0.3, 0.3, -0.05), 0.1)
            .unwrap();
        assert_eq!((f, pr.violation), (1, 0.0));
        assert!(pr.gap < 0.0);
        // Further behind the face than the margin: not in contact with it.
        assert!(roof
            .closest_point(&x, &V::new(-0.3, 0.3, -0.2), 0.1)
            .is_none());
        // Beyond the surface's outer edge: no master.
        assert!(roof
            .closest_point(&x, &V::new(1.2, 0.3, -0.1), 0.1)
            .is_none());
        assert!(roof
            .closest_point(&x, &V::new(3.0, 0.3, 0.0), 0.1)
            .is_none());
        // The elements' DOFs follow the nodes, 3 n + i.
        let e = ContactElement {
            slave_face: 1,
            master_face: 0,
            nodes: [0, 1, 3, 6, 7, 8, 0, 2, 1, 4, 5, 6],
            residual: PairVector::zeros(),
            tangent: PairMatrix::zeros(),
        };
        assert_eq!(&e.dofs()[..6], &[0, 1, 2, 3, 4, 5]);
        assert_eq!(&e.dofs()[6..9], &[9, 10, 11]);
        assert_eq!(&e.dofs()[33..], &[18, 19, 20]);
    }

    /// Step 4's margin rule: a point just outside face A's edge (above it)
    /// that lies, inside the triangle of a face B facing down, 0.3 behind
    /// B, takes A: B's projection is deeper than the margin 0.1, the back
    /// of the surface and not a penetration. Without the rule B wins (an
    /// inside projection beats an outside one), as it does with a margin
    /// of 0.5, and the point would enter with a penetration of 0.305.
    #[test]
    fn a_point_far_behind_a_face_is_not_in_contact_with_it() {
        let mid = |a: [f64; 3], b: [f64; 3]| std::array::from_fn(|i| 0.5 * (a[i] + b[i]));
        let tri = |c: [[f64; 3]; 3]| {
            vec![
                c[0],
                c[1],
                c[2],
                mid(c[0], c[1]),
                mid(c[1], c[2]),
                mid(c[2], c[0]),
            ]
        };
        let mut nodes = tri([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        nodes.extend(tri([[0.0, 0.0, -0.3], [0.0, 2.0, -0.3], [2.0, 0.0, -0.3]]));
        let surface =
            ContactSurface::new(&[[0, 1, 2, 3, 4, 5], [6, 7, 8, 9, 10, 11]], &nodes).unwrap();
        let x = positions(&nodes);
        let p = V::new(0.51, 0.51, 0.005);
        let (f, pr) = surface.closest_point(&x, &p, 0.1).unwrap();
        assert_eq!(f, 0, "{pr:?}");
        assert!(pr.violation > 0.0 && pr.violation < MAX_VIOLATION, "{pr:?}");
        assert!((pr.gap - 0.005).abs() < 1e-12, "{pr:?}");
        let (f, pr) = surface.closest_point(&x, &p, 0.5).unwrap();
        assert_eq!((f, pr.violation), (1, 0.0));
        assert!((pr.gap + 0.305).abs() < 1e-12, "{pr:?}");
    }

    #[test]
    fn assembled_pair_of_caps_matches_finite_differences() {
        // Two coarse caps, b shifted sideways and tilted: the slave points spread
        // over several master faces, both passes, assembled through dofs().
        let (a, b, nodes, split) = caps(3, 4, 0.03);
        let rot = nalgebra::Rotation3::from_scaled_axis(V::new(0.05, 0.03, 0.2));
        let pivot = V::new(0.0, 0.0, 2.0);
        let x: Vec<V> = positions(&nodes)
            .into_iter()
            .enumerate()
            .map(|(n, p)| {
                if n >= split {
                    rot * (p - pivot) + pivot + V::new(0.02, -0.03, 0.0)
                } else {
                    p
                }
            })
            .collect();
        let law = Penalty {
            stiffness: 1000.0,
            smoothing: 0.02,
        };
        let search = SearchOptions { margin: 0.1 };
        let ndof = 3 * x.len();
        let assemble = |x: &[V], k: bool| {
            let c = pair_contact(&a, &b, x, &law, &search, k);
            let mut r = nalgebra::DVector::<f64>::zeros(ndof);
            let mut m = nalgebra::DMatrix::<f64>::zeros(ndof, ndof);
            for e in &c.elements {
                let d = e.dofs();
                for i in 0..36 {
                    r[d[i]] += e.residual[i];
                    for j in 0..36 {
                        m[(d[i], d[j])] += e.tangent[(i, j)];
                    }
                }
            }
            (c, r, m)
        };
        let (c, r, m) = assemble(&x, true);
        let masters: std::collections::BTreeSet<usize> =
            c.elements.iter().map(|e| e.master_face).collect();
        assert!(
            c.elements.len() > 4 && masters.len() > 2,
            "{} {}",
            c.elements.len(),
            masters.len()
        );
        let h = 1e-6;
        let (mut er, mut ek): (f64, f64) = (0.0, 0.0);
        for dof in (0..ndof).filter(|&d| r[d] != 0.0) {
            let mut xp = x.clone();
            xp[dof / 3][dof % 3] += h;
            let mut xm = x.clone();
            xm[dof / 3][dof % 3] -= h;
            let (cp, rp, _) = assemble(&xp, false);
            let (cm, rm, _) = assemble(&xm, false);
            er = er.max(((cp.energy - cm.energy) / (2.0 * h) - r[dof]).abs());
            ek = ek.max(((rp - rm) / (2.0 * h) - m.column(dof)).amax());
        }
        let (er, ek) = (er / r.amax(), ek / m.amax());
        println!("assembled caps: {} elements on {} master faces, residual vs energy {er:.2e}, tangent vs residual {ek:.2e}", c.elements.len(), masters.len());
        assert!(er < 1e-6 && ek < 1e-5, "{er:e} {ek:e}");
        assert!((&m - m.transpose()).amax() < 1e-12 * m.amax());
    }

    /// A whole sphere of 6 × 2 n² TRI6 (a cube's faces mapped radially; the
    /// nodes on the cube's edges are duplicated, coincident).
    fn sphere(n: usize, c: [f64; 3], r: f64, nodes: &mut Vec<[f64; 3]>) -> Vec<[usize; 6]> {
        let e = [V::x(), V::y(), V::z()];
        let mut faces = Vec::new();
        // (normal axis, sign, in-plane axes) with e_i × e_j = sign e_k.
        for (k, sign, i, j) in [
            (2, 1.0, 0, 1),
            (2, -1.0, 1, 0),
            (0, 1.0, 1, 2),
            (0, -1.0, 2, 1),
            (1, 1.0, 2, 0),
            (1, -1.0, 0, 2),
        ] {
            let map = |u: f64, v: f64| {
                let d = (e[k] * sign + e[i] * u + e[j] * v).normalize() * r;
                [c[0] + d[0], c[1] + d[1], c[2] + d[2]]
            };
            faces.extend(grid_patch(n, 1.0, map, false, nodes));
        }
        faces
    }

    #[test]
    fn two_whole_spheres_of_about_a_thousand_faces() {
        // Contact radius √δ = 0.14 and 0.22 against faces of about 0.2 mm:
        // the TRI6 sphere's geometric error (~1e-4 mm) shows at the smaller δ.
        for (delta, pair_tol, pass_tol) in [(0.02, 2e-2, 5e-3), (0.05, 5e-3, 3e-2)] {
            let eps = 1000.0;
            let mut nodes = Vec::new();
            let fa = sphere(9, [0.0, 0.0, 0.0], 1.0, &mut nodes);
            // b's centre off the axes, at 2 − δ from a's.
            let axis = V::new(0.3, 0.2, 1.9).normalize();
            let cb = axis * (2.0 - delta);
            let fb = sphere(10, [cb.x, cb.y, cb.z], 1.0, &mut nodes);
            let a = ContactSurface::new(&fa, &nodes).unwrap();
            let b = ContactSurface::new(&fb, &nodes).unwrap();
            assert!((a.area() / (4.0 * std::f64::consts::PI) - 1.0).abs() < 1e-4);
            let x = positions(&nodes);
            let search = SearchOptions { margin: 0.05 };
            let law = Penalty::plain(eps);
            assert_eq!(broad_phase(&[a.clone(), b.clone()], &x, 0.05), vec![(0, 1)]);
            let clock = std::time::Instant::now();
            let c = pair_contact(&a, &b, &x, &law, &search, true);
            let ms = clock.elapsed().as_secs_f64() * 1e3;
            let exact = exact_sphere_force(eps, delta);
            let ab = contact_pass(&a, &b, &x, &law, &search, false).normal_force;
            let ba = contact_pass(&b, &a, &x, &law, &search, false).normal_force;
            let (pair_err, pass_diff) = (
                c.normal_force / exact - 1.0,
                ((ab - ba) / c.normal_force).abs(),
            );
            println!(
                "spheres, delta {delta}: {} + {} faces, {} elements; pair with tangent {ms:.1} ms; F = {:.6} vs exact {exact:.6} ({:+.3} %), passes {ab:.6} / {ba:.6} differ by {:.3} %",
                a.faces.len(),
                b.faces.len(),
                c.elements.len(),
                c.normal_force,
                100.0 * pair_err,
                100.0 * pass_diff
            );
            assert!(pass_diff < pass_tol && pair_err.abs() < pair_tol);
            // The force on a points from b's centre to a's (to the mesh's
            // asymmetry: 2.5e-3 rad measured at δ = 0.02).
            let tilt = (c.force_on_slave.normalize() + axis).norm();
            println!("force on a {:.3e} off the axis", tilt);
            assert!(tilt < 1e-2, "{}", c.force_on_slave);
        }
    }

    /// With a face memory, a point whose remembered master face still holds
    /// it within [`STICK_VIOLATION`] keeps that face where the fresh search
    /// switches; the force hardly changes, and a memory of the same state
    /// repeats that state's contact exactly.
    #[test]
    fn remembered_master_faces_stick_within_their_violation() {
        let (eps, delta) = (1000.0, 0.02);
        let (a, b, nodes, _) = caps(16, 21, delta);
        let x = positions(&nodes);
        let search = SearchOptions { margin: 0.05 };
        let law = Penalty::plain(eps);
        let fresh = pair_contact(&a, &b, &x, &law, &search, false);
        let memory: FaceMemory = fresh.faces.iter().copied().collect();
        let same = pair_contact_remembering(&a, &b, &x, &law, &search, false, Some(&memory));
        assert_eq!(same.normal_force, fresh.normal_force);
        assert_eq!(same.faces, fresh.faces);
        // Slide the top cap by 1 % of a face (0.05 across) along x.
        let mut moved = x.clone();
        for f in &a.faces {
            for &n in &f.nodes {
                moved[n] = x[n] + V::new(5e-4, 0.0, 0.0);
            }
        }
        let free = pair_contact(&a, &b, &moved, &law, &search, false);
        let kept = pair_contact_remembering(&a, &b, &moved, &law, &search, false, Some(&memory));
        let switched = |c: &SurfaceContact| {
            c.faces
                .iter()
                .filter(|(k, f)| memory.get(k).is_some_and(|m| m != f))
                .count()
        };
        let rel = kept.normal_force / free.normal_force - 1.0;
        println!(
            "face memory: {} points, fresh search switches {}, with memory {}; force {rel:+.2e}",
            kept.faces.len(),
            switched(&free),
            switched(&kept)
        );
        assert!(switched(&free) > 0, "the slide crosses edges");
        // A kept point switches only where its old face no longer holds it.
        for ((pass, fs, qi), fm) in &kept.faces {
            let Some(old) = memory.get(&(*pass, *fs, *qi)) else {
                continue;
            };
            if old == fm {
                continue;
            }
            let (slave, master) = if *pass == 0 { (&a, &b) } else { (&b, &a) };
            let sf = &slave.faces[*fs];
            let xs: V = (0..6)
                .map(|k| moved[sf.nodes[k]] * sf.points[*qi].shape[k])
                .sum();
            let y = master.faces[*old].nodes.map(|n| moved[n]);
            let held = project_extended(&y, &xs)
                .is_some_and(|p| p.violation <= STICK_VIOLATION && p.gap >= -search.margin);
            assert!(
                !held,
                "point {pass}/{fs}/{qi} left face {old}, which still holds it"
            );
        }
        assert!(switched(&kept) < switched(&free));
        assert!(rel.abs() < 1e-3, "{rel:e}");
    }
}
