//! Rigid frictionless planes in contact with the boundary TRI6 faces, by a
//! penalty on the gap integrated at the faces' quadrature points.
//!
//! # Formulation
//! A plane is `{x : n·x = d}` with `n` the unit normal pointing away from the
//! body (out of the sphere, towards the plane) and `d` its current offset.
//! The gap of a material point at current position `x` is `g = d − n·x`
//! (penetration `s = −g` when `g < 0`). The contact energy is
//! `Πc = ∫_Γ₀ φ(⟨−g⟩) dA₀` over the reference area of the contact surface,
//! with a C¹ regularised penalty ([`Penalty`]; regularised penalty laws are
//! discussed in Wriggers, Computational Contact Mechanics, 2006)
//!
//! ```text
//! p(s) = φ'(s) = ε s²/(2 s₀)     for 0 < s < s₀,
//!                ε (s − s₀/2)    for s ≥ s₀,
//! ```
//!
//! the contact pressure (force per reference area). `s₀ = 0` is the plain
//! penalty `p = ε s`. With `s₀ > 0` the pressure and its derivative are
//! continuous where a point enters contact, so a quadrature point crossing
//! the plane no longer switches a stiffness `ε NₐN_b dA₀` on or off within a
//! Newton iteration (the cause of most iterations near the contact rim). Then
//! * residual: `R_ai += ∫ p Nₐ nᵢ dA₀`,
//! * tangent:  `K_ai,bk += ∫_{g<0} p'(s) Nₐ N_b nᵢ n_k dA₀` (symmetric),
//! * the reaction on the plane (the force the body exerts on it, along `n`):
//!   `∫ p dA₀`, the integral of the contact pressure.
//!
//! The integrals use the 7-point degree-5 rule on each TRI6 face (Dunavant
//! 1985), never the nodes: the corner shape functions of a 6-node face
//! integrate to zero, so nodal contact would carry no load at the corners.
//! The penetration left at convergence is bounded by `p_max/ε + s₀/2` and is
//! reported per step.
//!
//! # Algorithm ([`ContactFace::add_plane`])
//! 1. At each quadrature point interpolate `x = Σ Nₐ xₐ` and the gap.
//! 2. Where `g < 0`, add the pressure to the residual, `p'(s) NₐN_b n⊗n dA₀`
//!    to the tangent, `p dA₀` to the plane's reaction and track `max(−g)`.

use nalgebra::{SMatrix, SVector, Vector3};

/// Face force vector (6 nodes × 3) and tangent.
pub type FaceVector = SVector<f64, 18>;
pub type FaceMatrix = SMatrix<f64, 18, 18>;

/// The smoothed penalty law of the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Penalty {
    /// ε, N/mm³.
    pub stiffness: f64,
    /// Width `s₀` of the quadratic onset, mm (0: the plain penalty).
    pub smoothing: f64,
}

impl Penalty {
    /// The plain penalty `p = ε s`.
    pub fn plain(stiffness: f64) -> Self {
        Self {
            stiffness,
            smoothing: 0.0,
        }
    }

    /// Pressure `p(s)` and its derivative `p'(s)` at a penetration `s > 0`.
    pub fn pressure(&self, s: f64) -> (f64, f64) {
        let (eps, s0) = (self.stiffness, self.smoothing);
        if s < s0 {
            (eps * s * s / (2.0 * s0), eps * s / s0)
        } else {
            (eps * (s - 0.5 * s0), eps)
        }
    }
}

/// A rigid plane `{x : n·x = d}` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidPlane {
    /// Unit normal pointing away from the body.
    pub normal: Vector3<f64>,
    /// Current offset d, mm.
    pub offset: f64,
}

impl RigidPlane {
    /// Gap `d − n·x` of a point at `x`, mm.
    pub fn gap(&self, x: &Vector3<f64>) -> f64 {
        self.offset - self.normal.dot(x)
    }
}

/// 7-point rule on the reference triangle: (ξ, η, weight), weights summing to ½.
fn dunavant7() -> [(f64, f64, f64); 7] {
    let s15 = 15f64.sqrt();
    let (a1, a2) = ((6.0 - s15) / 21.0, (6.0 + s15) / 21.0);
    let (w1, w2) = ((155.0 - s15) / 2400.0, (155.0 + s15) / 2400.0);
    let (b1, b2) = (1.0 - 2.0 * a1, 1.0 - 2.0 * a2);
    [
        (1.0 / 3.0, 1.0 / 3.0, 9.0 / 80.0),
        (a1, a1, w1),
        (b1, a1, w1),
        (a1, b1, w1),
        (a2, a2, w2),
        (b2, a2, w2),
        (a2, b2, w2),
    ]
}

/// TRI6 shape functions (order 3:(0,1) 4:(1,2) 5:(2,0)) and their ξ, η
/// derivatives.
fn tri6_shape(xi: f64, eta: f64) -> ([f64; 6], [[f64; 2]; 6]) {
    let l = [1.0 - xi - eta, xi, eta];
    let dl = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
    let mut n = [0.0; 6];
    let mut dn = [[0.0; 2]; 6];
    for i in 0..3 {
        n[i] = l[i] * (2.0 * l[i] - 1.0);
        for j in 0..2 {
            dn[i][j] = (4.0 * l[i] - 1.0) * dl[i][j];
        }
    }
    for (e, (a, b)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
        n[3 + e] = 4.0 * l[a] * l[b];
        for j in 0..2 {
            dn[3 + e][j] = 4.0 * (dl[a][j] * l[b] + l[a] * dl[b][j]);
        }
    }
    (n, dn)
}

/// One quadrature point of a face.
#[derive(Debug, Clone, Copy)]
struct FacePoint {
    shape: [f64; 6],
    /// Weight × reference area element, mm².
    area: f64,
}

/// What a plane takes from one face at the current configuration.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct PlaneContact {
    /// ∫ p dA₀ on this face, N.
    pub reaction: f64,
    /// Largest penetration −g at a quadrature point (0 if none), mm.
    pub max_penetration: f64,
    /// Active quadrature points.
    pub active_points: usize,
}

/// A boundary TRI6 face with its reference quadrature.
#[derive(Debug, Clone)]
pub struct ContactFace {
    pub nodes: [usize; 6],
    points: [FacePoint; 7],
}

impl ContactFace {
    /// The face with node indices `nodes` and reference coordinates `x`.
    pub fn new(nodes: [usize; 6], x: &[[f64; 3]; 6]) -> Self {
        let points = dunavant7().map(|(xi, eta, w)| {
            let (shape, dn) = tri6_shape(xi, eta);
            let mut t = [Vector3::zeros(), Vector3::zeros()];
            for a in 0..6 {
                for (j, tj) in t.iter_mut().enumerate() {
                    *tj += Vector3::from(x[a]) * dn[a][j];
                }
            }
            FacePoint {
                shape,
                area: w * t[0].cross(&t[1]).norm(),
            }
        });
        Self { nodes, points }
    }

    /// Reference area of the face, mm².
    pub fn area(&self) -> f64 {
        self.points.iter().map(|p| p.area).sum()
    }

    /// Steps 1–2 of the module docs for one plane; `x` are the current
    /// positions of the face's nodes.
    pub fn add_plane(
        &self,
        plane: &RigidPlane,
        penalty: &Penalty,
        x: &[Vector3<f64>; 6],
        force: &mut FaceVector,
        stiffness: Option<&mut FaceMatrix>,
    ) -> PlaneContact {
        let mut out = PlaneContact::default();
        let n = plane.normal;
        let nn = n * n.transpose();
        let mut k_acc = stiffness;
        for qp in &self.points {
            let xq: Vector3<f64> = (0..6).map(|a| x[a] * qp.shape[a]).sum();
            let g = plane.gap(&xq);
            if g >= 0.0 {
                continue;
            }
            let (p, dp) = penalty.pressure(-g);
            out.reaction += p * qp.area;
            out.max_penetration = out.max_penetration.max(-g);
            out.active_points += 1;
            for a in 0..6 {
                for i in 0..3 {
                    force[3 * a + i] += p * qp.shape[a] * n[i] * qp.area;
                }
            }
            if let Some(k) = k_acc.as_deref_mut() {
                for a in 0..6 {
                    for b in 0..6 {
                        let s = dp * qp.shape[a] * qp.shape[b] * qp.area;
                        for i in 0..3 {
                            for kk in 0..3 {
                                k[(3 * a + i, 3 * b + kk)] += s * nn[(i, kk)];
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat face: the right triangle (0,0,0), (2,0,0), (0,2,0).
    fn flat_face() -> ([[f64; 3]; 6], ContactFace) {
        let x = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        (x, ContactFace::new([0, 1, 2, 3, 4, 5], &x))
    }

    #[test]
    fn uniform_penetration_gives_pressure_times_area_with_zero_corner_loads() {
        let (x, face) = flat_face();
        assert!((face.area() - 2.0).abs() < 1e-14);
        let plane = RigidPlane {
            normal: Vector3::new(0.0, 0.0, -1.0),
            offset: -0.01, // gap = -0.01 + z: penetration 0.01 at z = 0
        };
        let cur = x.map(Vector3::from);
        let mut f = FaceVector::zeros();
        let c = face.add_plane(&plane, &Penalty::plain(100.0), &cur, &mut f, None);
        assert!((c.reaction - 100.0 * 0.01 * 2.0).abs() < 1e-12);
        assert!((c.max_penetration - 0.01).abs() < 1e-15);
        // Corner nodes of a TRI6 carry nothing under uniform pressure; the edge nodes a third each.
        for a in 0..3 {
            assert!(f[3 * a + 2].abs() < 1e-14);
        }
        for a in 3..6 {
            assert!((f[3 * a + 2] + c.reaction / 3.0).abs() < 1e-12);
        }
    }

    #[test]
    fn smoothed_penalty_is_continuous_with_its_derivative_and_meets_the_plain_law() {
        let law = Penalty {
            stiffness: 50.0,
            smoothing: 0.01,
        };
        let s0 = law.smoothing;
        // At s0 both branches give p = ε s0/2 and p' = ε.
        let (below, above) = (law.pressure(s0 * (1.0 - 1e-12)), law.pressure(s0));
        assert!((below.0 - above.0).abs() < 1e-9 * above.0);
        assert!((below.1 - above.1).abs() < 1e-9 * above.1);
        assert!((above.0 - 0.5 * 50.0 * s0).abs() < 1e-12);
        // p' is the derivative of p on both branches (central differences).
        for s in [0.2 * s0, 0.7 * s0, 3.0 * s0] {
            let h = 1e-7 * s0;
            let fd = (law.pressure(s + h).0 - law.pressure(s - h).0) / (2.0 * h);
            assert!((fd - law.pressure(s).1).abs() < 1e-6 * law.stiffness, "{s}");
        }
        // Beyond s0 the smoothed law is the plain one shifted by s0/2.
        let plain = Penalty::plain(50.0);
        assert!((law.pressure(0.1).0 - plain.pressure(0.1 - 0.5 * s0).0).abs() < 1e-12);
    }

    #[test]
    fn contact_tangent_matches_finite_differences() {
        let (x, face) = flat_face();
        // A tilted plane cutting through the face: part active, part not.
        let plane = RigidPlane {
            normal: Vector3::new(0.3, 0.0, -1.0).normalize(),
            offset: 0.2,
        };
        let cur = x.map(Vector3::from);
        let mut f0 = FaceVector::zeros();
        // Plain, and smoothed with some points on the quadratic onset.
        for penalty in [
            Penalty::plain(50.0),
            Penalty {
                stiffness: 50.0,
                smoothing: 0.3,
            },
        ] {
            let mut k = FaceMatrix::zeros();
            let c = face.add_plane(&plane, &penalty, &cur, &mut f0, Some(&mut k));
            assert!(c.active_points > 0 && c.active_points < 7);
            let h = 1e-7;
            let mut err: f64 = 0.0;
            for col in 0..18 {
                let (mut p, mut m) = (cur, cur);
                p[col / 3][col % 3] += h;
                m[col / 3][col % 3] -= h;
                let (mut fp, mut fm) = (FaceVector::zeros(), FaceVector::zeros());
                face.add_plane(&plane, &penalty, &p, &mut fp, None);
                face.add_plane(&plane, &penalty, &m, &mut fm, None);
                err = err.max(((fp - fm) / (2.0 * h) - k.column(col)).amax());
            }
            assert!(err < 1e-6 * k.amax(), "{err}");
        }
    }
}
