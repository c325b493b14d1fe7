//! The 10-node tetrahedron (ABAQUS C3D10, VTK quadratic tetra) with the
//! 4-point Gauss rule, in the total-Lagrangian form.
//!
//! # Shape functions
//! With barycentric coordinates `L0 = 1 − ξ − η − ζ`, `L1 = ξ`, `L2 = η`,
//! `L3 = ζ`: corners `Nᵢ = Lᵢ (2Lᵢ − 1)` (i = 0..3) and edge nodes
//! `N = 4 Lₐ L_b` for the edges `4:(0,1) 5:(1,2) 6:(2,0) 7:(0,3) 8:(1,3)
//! 9:(2,3)` (the project's node order, `densify_mesh` crate docs).
//!
//! # Quadrature
//! Four points at barycentric `(a, b, b, b)` and permutations,
//! `a = (5 + 3√5)/20`, `b = (5 − √5)/20`, weight 1/24 each (exact for
//! quadratics; the rule of C3D10).
//!
//! # Residual and tangent
//! For nodal displacements `u_a`, at each Gauss point
//! `F = 1 + Σₐ u_a ⊗ ∇₀Nₐ`; the element internal force and its derivative are
//! `f_ai = Σ_gp w P_iJ ∂_J Nₐ` and
//! `K_ai,bk = Σ_gp w ∂_J Nₐ A_iJkL ∂_L N_b`, `w` = weight × det J₀. The
//! reference gradients `∇₀Nₐ` and `w` are computed once per element.
//!
//! # Algorithm ([`Tet10::response`])
//! 1. For each Gauss point form `F` from the nodal displacements.
//! 2. Update the material from the converged state ([`J2Hencky::update`]).
//! 3. Accumulate `f` and, when asked, `K` (exactly symmetric in exact
//!    arithmetic; the lower triangle is mirrored from the upper).

use crate::return_map::{J2Hencky, PlasticState, ReturnError, Tangent};
use nalgebra::{Matrix3, SMatrix, SVector};

/// Element force vector, DOF `3a + i` (node a, component i).
pub type ElementVector = SVector<f64, 30>;
/// Element tangent matrix.
pub type ElementMatrix = SMatrix<f64, 30, 30>;

/// Barycentric coordinates (L1, L2, L3) of the Gauss points; L0 = 1 − sum.
const GAUSS_A: f64 = 0.585_410_196_624_968_5; // (5 + 3√5)/20
const GAUSS_B: f64 = 0.138_196_601_125_010_5; // (5 − √5)/20
const GAUSS_POINTS: [[f64; 3]; 4] = [
    [GAUSS_B, GAUSS_B, GAUSS_B],
    [GAUSS_A, GAUSS_B, GAUSS_B],
    [GAUSS_B, GAUSS_A, GAUSS_B],
    [GAUSS_B, GAUSS_B, GAUSS_A],
];
const GAUSS_WEIGHT: f64 = 1.0 / 24.0;

/// Edge node `4 + e` sits between the corners `EDGES[e]`.
pub const EDGES: [(usize, usize); 6] = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)];

/// Shape functions and their derivatives with respect to (ξ, η, ζ).
pub fn shape(xi: [f64; 3]) -> ([f64; 10], [[f64; 3]; 10]) {
    let l = [1.0 - xi[0] - xi[1] - xi[2], xi[0], xi[1], xi[2]];
    // dLᵢ/dξⱼ
    let dl = [
        [-1.0, -1.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mut n = [0.0; 10];
    let mut dn = [[0.0; 3]; 10];
    for i in 0..4 {
        n[i] = l[i] * (2.0 * l[i] - 1.0);
        for j in 0..3 {
            dn[i][j] = (4.0 * l[i] - 1.0) * dl[i][j];
        }
    }
    for (e, &(a, b)) in EDGES.iter().enumerate() {
        n[4 + e] = 4.0 * l[a] * l[b];
        for j in 0..3 {
            dn[4 + e][j] = 4.0 * (dl[a][j] * l[b] + l[a] * dl[b][j]);
        }
    }
    (n, dn)
}

/// Errors of the reference geometry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ElementError {
    #[error("element {element}: Jacobian determinant {det_j} <= 0 at Gauss point {point} (inverted or degenerate TET10)")]
    BadJacobian {
        element: usize,
        point: usize,
        det_j: f64,
    },
}

/// One Gauss point of an element: reference gradients and weight.
#[derive(Debug, Clone, Copy)]
pub struct GaussPoint {
    /// ∂Nₐ/∂X_J, row a.
    pub grad: [[f64; 3]; 10],
    /// Quadrature weight × det J₀ (a reference volume), mm³.
    pub weight: f64,
}

/// A TET10 with its precomputed reference geometry.
#[derive(Debug, Clone, Copy)]
pub struct Tet10 {
    pub points: [GaussPoint; 4],
}

/// What one element contributes at the current displacement.
#[derive(Debug, Clone)]
pub struct ElementResponse {
    pub force: ElementVector,
    /// Present when the tangent was requested.
    pub stiffness: Option<Box<ElementMatrix>>,
    /// Updated Gauss-point states (committed by the caller on convergence).
    pub states: [PlasticState; 4],
    /// Kirchhoff stress at each Gauss point.
    pub tau: [Matrix3<f64>; 4],
    /// Current volume ∫ det F dV₀, mm³.
    pub volume: f64,
}

impl Tet10 {
    /// Reference geometry of the element with node coordinates `x`.
    pub fn new(index: usize, x: &[[f64; 3]; 10]) -> Result<Self, ElementError> {
        let mut points = [GaussPoint {
            grad: [[0.0; 3]; 10],
            weight: 0.0,
        }; 4];
        for (p, xi) in GAUSS_POINTS.iter().enumerate() {
            let (_, dn) = shape(*xi);
            // J_iJ = ∂X_i/∂ξ_J
            let mut jac = Matrix3::zeros();
            for a in 0..10 {
                for i in 0..3 {
                    for j in 0..3 {
                        jac[(i, j)] += x[a][i] * dn[a][j];
                    }
                }
            }
            let det_j = jac.determinant();
            let inv = match jac.try_inverse() {
                Some(inv) if det_j > 0.0 => inv,
                _ => {
                    return Err(ElementError::BadJacobian {
                        element: index,
                        point: p,
                        det_j,
                    })
                }
            };
            // ∂N/∂X_J = Σ_j ∂N/∂ξ_j (J⁻¹)_jJ
            for (grad, dna) in points[p].grad.iter_mut().zip(&dn) {
                for (jj, g) in grad.iter_mut().enumerate() {
                    *g = (0..3).map(|j| dna[j] * inv[(j, jj)]).sum();
                }
            }
            points[p].weight = GAUSS_WEIGHT * det_j;
        }
        Ok(Self { points })
    }

    /// Reference volume, mm³.
    pub fn reference_volume(&self) -> f64 {
        self.points.iter().map(|p| p.weight).sum()
    }

    /// `∫ Nₐ dV₀` of every node by the element's rule (exact for straight
    /// edges: `−V/20` at the corners, `V/5` at the edge nodes), mm³: the
    /// weights of `∫ u dV₀ = Σₐ wₐ uₐ`, which moves the centre of mass.
    pub fn node_weights(&self) -> [f64; 10] {
        let mut w = [0.0; 10];
        for (p, xi) in self.points.iter().zip(&GAUSS_POINTS) {
            let (n, _) = shape(*xi);
            for (wa, na) in w.iter_mut().zip(n) {
                *wa += p.weight * na;
            }
        }
        w
    }

    /// Deformation gradient at Gauss point `p` (step 1).
    pub fn deformation_gradient(&self, p: usize, u: &[[f64; 3]; 10]) -> Matrix3<f64> {
        let g = &self.points[p].grad;
        let mut f = Matrix3::identity();
        for a in 0..10 {
            for i in 0..3 {
                for j in 0..3 {
                    f[(i, j)] += u[a][i] * g[a][j];
                }
            }
        }
        f
    }

    /// Steps 1–3 of the module docs.
    pub fn response(
        &self,
        model: &J2Hencky,
        u: &[[f64; 3]; 10],
        old: &[PlasticState; 4],
        with_tangent: bool,
    ) -> Result<ElementResponse, ReturnError> {
        let mut force = ElementVector::zeros();
        let mut stiffness = with_tangent.then(|| Box::new(ElementMatrix::zeros()));
        let mut tau = [Matrix3::zeros(); 4];
        let (states, volume) = self.evaluate_with(
            model,
            u,
            old,
            &mut force,
            stiffness.as_deref_mut(),
            |p, t| tau[p] = *t,
        )?;
        Ok(ElementResponse {
            force,
            stiffness,
            states,
            tau,
            volume,
        })
    }

    /// Steps 1–3 into caller-owned storage (overwritten, no allocation):
    /// returns the updated states and the current volume.
    pub fn evaluate_into(
        &self,
        model: &J2Hencky,
        u: &[[f64; 3]; 10],
        old: &[PlasticState; 4],
        force: &mut ElementVector,
        stiffness: Option<&mut ElementMatrix>,
    ) -> Result<([PlasticState; 4], f64), ReturnError> {
        self.evaluate_with(model, u, old, force, stiffness, |_, _| {})
    }

    fn evaluate_with(
        &self,
        model: &J2Hencky,
        u: &[[f64; 3]; 10],
        old: &[PlasticState; 4],
        force: &mut ElementVector,
        mut stiffness: Option<&mut ElementMatrix>,
        mut on_tau: impl FnMut(usize, &Matrix3<f64>),
    ) -> Result<([PlasticState; 4], f64), ReturnError> {
        force.fill(0.0);
        if let Some(k) = stiffness.as_deref_mut() {
            k.fill(0.0);
        }
        let mut states = *old;
        let mut volume = 0.0;
        let mut tangent = stiffness.is_some().then(Tangent::zeros);
        for (p, gp) in self.points.iter().enumerate() {
            let f = self.deformation_gradient(p, u);
            let up = model.update_with(&f, &old[p], tangent.as_mut())?;
            // f_ai += w P_iJ ∂_J N_a
            let wp = up.p1 * gp.weight;
            for a in 0..10 {
                let g = &gp.grad[a];
                for i in 0..3 {
                    force[3 * a + i] += wp[(i, 0)] * g[0] + wp[(i, 1)] * g[1] + wp[(i, 2)] * g[2];
                }
            }
            if let (Some(k), Some(a)) = (stiffness.as_deref_mut(), &tangent) {
                add_stiffness(k, &gp.grad, gp.weight, a);
            }
            states[p] = up.state;
            on_tau(p, &up.tau);
            volume += gp.weight * f.determinant();
        }
        if let Some(k) = stiffness {
            mirror_upper(k);
        }
        Ok((states, volume))
    }
}

/// Upper triangle of `K += w Gᵀ A G` (module docs), node block by node block.
fn add_stiffness(k: &mut ElementMatrix, grad: &[[f64; 3]; 10], w: f64, a: &Tangent) {
    for na in 0..10 {
        // h[i][3k+L] = w Σ_J ∂_J Nₐ A_iJkL
        let mut h = [[0.0; 9]; 3];
        for (i, hi) in h.iter_mut().enumerate() {
            for (kl, hv) in hi.iter_mut().enumerate() {
                *hv = w
                    * (0..3)
                        .map(|j| grad[na][j] * a[(3 * i + j, kl)])
                        .sum::<f64>();
            }
        }
        for nb in na..10 {
            for (i, hi) in h.iter().enumerate() {
                for kk in 0..3 {
                    let v: f64 = (0..3).map(|l| hi[3 * kk + l] * grad[nb][l]).sum();
                    k[(3 * na + i, 3 * nb + kk)] += v;
                }
            }
        }
    }
}

/// Copy the upper node blocks into the lower ones. The diagonal blocks were
/// computed in full; they are symmetrised, which only removes round-off since
/// `A` has the major symmetry.
fn mirror_upper(k: &mut ElementMatrix) {
    for r in 0..30 {
        for c in 0..r {
            if r / 3 == c / 3 {
                let m = 0.5 * (k[(r, c)] + k[(c, r)]);
                k[(r, c)] = m;
                k[(c, r)] = m;
            } else {
                k[(r, c)] = k[(c, r)];
            }
        }
    }
}

#[cfg(test)]
mod tests {

    /// A straight-edged TET10: `∫ Nₐ dV₀` is `−V/20` at the corners and
    /// `V/5` at the edge nodes, and sums to the volume.
    #[test]
    fn node_weights_of_a_straight_tet_are_the_closed_form() {
        let c = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 1.5, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let mut x = [[0.0; 3]; 10];
        x[..4].copy_from_slice(&c);
        for (k, &(a, b)) in EDGES.iter().enumerate() {
            x[4 + k] = std::array::from_fn(|i| 0.5 * (c[a][i] + c[b][i]));
        }
        let el = Tet10::new(0, &x).unwrap();
        let v = el.reference_volume();
        assert!((v - 0.5).abs() < 1e-14, "{v}");
        let w = el.node_weights();
        for (a, wa) in w.iter().enumerate() {
            let exact = if a < 4 { -v / 20.0 } else { v / 5.0 };
            assert!((wa - exact).abs() < 1e-14, "node {a}: {wa} vs {exact}");
        }
    }

    use super::*;
    use crate::testing::lead;

    /// A curved, distorted TET10: straight-sided unit tet with perturbed nodes.
    fn element_nodes() -> [[f64; 3]; 10] {
        let c = [
            [0.0, 0.0, 0.0],
            [1.0, 0.1, 0.0],
            [0.2, 1.1, 0.0],
            [0.1, 0.2, 0.9],
        ];
        let mut x = [[0.0; 3]; 10];
        x[..4].copy_from_slice(&c);
        for (e, &(a, b)) in EDGES.iter().enumerate() {
            for i in 0..3 {
                x[4 + e][i] = 0.5 * (c[a][i] + c[b][i]) + 0.02 * ((e + i) as f64).sin();
            }
        }
        x
    }

    fn displacement(scale: f64) -> [[f64; 3]; 10] {
        let mut u = [[0.0; 3]; 10];
        for (a, ua) in u.iter_mut().enumerate() {
            for (i, v) in ua.iter_mut().enumerate() {
                *v = scale * ((3 * a + i) as f64 * 0.7).cos();
            }
        }
        u
    }

    #[test]
    fn shape_functions_partition_unity_and_interpolate_nodes() {
        let nat = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.5, 0.0, 0.0],
            [0.5, 0.5, 0.0],
            [0.0, 0.5, 0.0],
            [0.0, 0.0, 0.5],
            [0.5, 0.0, 0.5],
            [0.0, 0.5, 0.5],
        ];
        for (a, xi) in nat.iter().enumerate() {
            let (n, dn) = shape(*xi);
            for (b, nb) in n.iter().enumerate() {
                assert!((nb - f64::from(u8::from(a == b))).abs() < 1e-15);
            }
            for j in 0..3 {
                assert!(dn.iter().map(|d| d[j]).sum::<f64>().abs() < 1e-14);
            }
        }
    }

    #[test]
    fn quadrature_integrates_the_volume_of_a_curved_element() {
        // Volume of the straight unit tet scaled by 2 is 8/6.
        let mut x = [[0.0; 3]; 10];
        let c = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 0.0, 2.0],
        ];
        x[..4].copy_from_slice(&c);
        for (e, &(a, b)) in EDGES.iter().enumerate() {
            for i in 0..3 {
                x[4 + e][i] = 0.5 * (c[a][i] + c[b][i]);
            }
        }
        let v = Tet10::new(0, &x).unwrap().reference_volume();
        assert!((v - 8.0 / 6.0).abs() < 1e-14, "{v}");
    }

    #[test]
    fn inverted_element_is_rejected() {
        // The mirror image has negative orientation.
        let mut x = element_nodes();
        for xa in &mut x {
            xa[2] = -xa[2];
        }
        assert!(matches!(
            Tet10::new(7, &x),
            Err(ElementError::BadJacobian { element: 7, .. })
        ));
    }

    /// max |K_fd − K| / max |K| with central differences of the residual.
    fn tangent_fd_error(u: &[[f64; 3]; 10], old: &[PlasticState; 4]) -> f64 {
        let model = J2Hencky::new(&lead());
        let el = Tet10::new(0, &element_nodes()).unwrap();
        let k = *el
            .response(&model, u, old, true)
            .unwrap()
            .stiffness
            .unwrap();
        let h = 1e-7;
        let mut err: f64 = 0.0;
        for c in 0..30 {
            let (mut up, mut um) = (*u, *u);
            up[c / 3][c % 3] += h;
            um[c / 3][c % 3] -= h;
            let fp = el.response(&model, &up, old, false).unwrap().force;
            let fm = el.response(&model, &um, old, false).unwrap().force;
            let col = (fp - fm) / (2.0 * h);
            err = err.max((col - k.column(c)).amax());
        }
        err / k.amax()
    }

    #[test]
    fn elastic_tangent_matches_finite_differences() {
        let e = tangent_fd_error(&displacement(1e-5), &[PlasticState::default(); 4]);
        println!("TET10 elastic tangent FD error {e:.2e}");
        assert!(e < 1e-6, "{e}");
    }

    #[test]
    fn plastic_tangent_matches_finite_differences() {
        let model = J2Hencky::new(&lead());
        let el = Tet10::new(0, &element_nodes()).unwrap();
        let prior = el
            .response(
                &model,
                &displacement(0.1),
                &[PlasticState::default(); 4],
                false,
            )
            .unwrap()
            .states;
        assert!(prior.iter().all(|s| s.eps_p > 0.0));
        let e = tangent_fd_error(&displacement(0.12), &prior);
        println!("TET10 plastic tangent FD error {e:.2e}");
        assert!(e < 1e-6, "{e}");
    }

    /// Hencky energy of an elastic state, ½K (tr ε)² + G |dev ε|², ε = ½ ln(F Fᵀ).
    fn hencky_energy(model: &J2Hencky, f: &Matrix3<f64>) -> f64 {
        let eig = nalgebra::SymmetricEigen::new(f * f.transpose());
        let eps = eig.eigenvalues.map(|l| 0.5 * l.ln());
        let tr = eps.sum();
        let dev2: f64 = eps.iter().map(|e| (e - tr / 3.0).powi(2)).sum();
        0.5 * model.bulk * tr * tr + model.shear * dev2
    }

    #[test]
    fn elastic_residual_is_the_gradient_of_the_stored_energy() {
        let model = J2Hencky::new(&lead());
        let el = Tet10::new(0, &element_nodes()).unwrap();
        let u = displacement(1e-5);
        let energy = |u: &[[f64; 3]; 10]| -> f64 {
            (0..4)
                .map(|p| {
                    el.points[p].weight * hencky_energy(&model, &el.deformation_gradient(p, u))
                })
                .sum()
        };
        let f = el
            .response(&model, &u, &[PlasticState::default(); 4], false)
            .unwrap()
            .force;
        let h = 1e-7;
        let mut err: f64 = 0.0;
        for c in 0..30 {
            let (mut up, mut um) = (u, u);
            up[c / 3][c % 3] += h;
            um[c / 3][c % 3] -= h;
            err = err.max(((energy(&up) - energy(&um)) / (2.0 * h) - f[c]).abs());
        }
        let rel = err / f.amax();
        println!("TET10 residual vs energy FD error {rel:.2e}");
        assert!(rel < 1e-6, "{rel}");
    }

    #[test]
    fn rigid_translation_gives_no_force() {
        let model = J2Hencky::new(&lead());
        let el = Tet10::new(0, &element_nodes()).unwrap();
        let u = [[0.3, -0.2, 0.1]; 10];
        let r = el
            .response(&model, &u, &[PlasticState::default(); 4], false)
            .unwrap();
        assert!(r.force.amax() < 1e-10);
        assert!((r.volume - el.reference_volume()).abs() < 1e-14);
    }
}
