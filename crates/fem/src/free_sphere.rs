//! A whole sphere among rigid planes with no symmetry plane (paper §5): its
//! rigid-body modes are removed without changing the contact forces.
//!
//! # Method
//! * **Rotation** is removed by a statically determinate 3-2-1 support: the
//!   node `A` nearest the centre has its 3 displacements eliminated, the
//!   node `B` farthest along +x its y and z, the node `C` farthest along +y
//!   its z ([`Pins`]). A statically determinate support constrains no
//!   deformation; its only effect is the reaction that balances the load.
//!   Forces are balanced by the translation below, so the reaction reduces
//!   to the moment of the contact forces about `A`, which is reported at
//!   every step ([`FreeStep::moment`]) and is ≈ 0 (a frictionless plane
//!   pushes along its normal; the moment only comes from the offset of the
//!   pressure centre in each flat).
//! * **Translation** is an unknown `c` of the sphere, solved with the
//!   displacements from the force equilibrium `Σ_i F_i n_i = 0` (the paper
//!   defines the centre by the equilibrium of the forces). Translating the
//!   body by `c` is translating every plane by `−c` (offset `d_i − n_i·c`)
//!   with the pin at `A` kept, which is how it is implemented.
//!
//! # Newton on `(u, c)`
//! With the contact energy `Πc(u, c)` (gap `d − n·c − n·x`), the residual is
//! `R_u = f_int + f_c`, `R_c = ∂Πc/∂c = Σ_i F_i n_i`, and the tangent
//!
//! ```text
//! [ K    G ] [Δu]     [R_u]        G = K_c T,  H = Tᵀ K_c T,
//! [ Gᵀ   H ] [Δc] = − [R_c],
//! ```
//!
//! `K_c` the contact tangent and `T` the rigid translation of every node
//! (`K_int T = 0`). The model ([`FreeSphere`]) gives the shared Newton loop
//! and path driver of [`crate::solve`] these equations with `c` as 3 extra
//! unknowns ([`Equations`], [`PathModel`]), so stepping, predictor, line
//! search, Newton or L-BFGS, factorisation reuse, precision, convergence
//! and cut-backs are those of the unit cells, with `R_c` part of the
//! residual and of the energy norm.
//!
//! # Algorithm (the bordered solve)
//! 1. At a factorisation ([`Equations::factorize`]): factorise `K`
//!    ([`LinearSolver`]), assemble `G`, `H` at the iterate, solve
//!    `W = K⁻¹G` (3 columns) and form `S = H − GᵀW` (3×3).
//! 2. At every solve of `[b_u, b_c]` with that factorisation
//!    ([`Equations::solve`]; Newton's `b = −R`, or the L-BFGS recursion's
//!    vector, for which this is `H₀`): `a = K⁻¹ b_u`,
//!    `Δc = S⁺(b_c − Gᵀa)` (pseudo-inverse for the directions no contact
//!    holds yet) and `Δu = a − W Δc`.

use crate::assembly::{dot, Evaluation, Problem};
use crate::contact::{FaceMatrix, FaceVector};
use crate::return_map::PlasticState;
use crate::solve::linear::LinearSolver;
use crate::solve::newton::Equations;
use crate::solve::path::{follow_path, PathModel, PathOutcome, State, StepRecord};
use crate::solve::settings::SolverSettings;
use nalgebra::{Matrix3, Vector3};

/// The 3-2-1 support (module docs): node indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pins {
    pub a: usize,
    pub b: usize,
    pub c: usize,
}

impl Pins {
    /// `A` nearest the centre, `B` farthest along +x, `C` farthest along +y.
    pub fn choose(nodes: &[[f64; 3]]) -> Self {
        let arg = |f: &dyn Fn(&[f64; 3]) -> f64| {
            (0..nodes.len())
                .min_by(|&i, &j| f(&nodes[i]).total_cmp(&f(&nodes[j])))
                .unwrap_or(0)
        };
        Pins {
            a: arg(&|x| x[0] * x[0] + x[1] * x[1] + x[2] * x[2]),
            b: arg(&|x| -x[0]),
            c: arg(&|x| -x[1]),
        }
    }

    /// The eliminated global DOFs `3·node + component`.
    pub fn constrained(&self) -> Vec<usize> {
        vec![
            3 * self.a,
            3 * self.a + 1,
            3 * self.a + 2,
            3 * self.b + 1,
            3 * self.b + 2,
            3 * self.c + 2,
        ]
    }
}

/// The rigid-body bookkeeping of one converged step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeStep {
    /// Translation of the sphere, mm.
    pub shift: Vector3<f64>,
    /// `Σ_i F_i n_i`, the net force of the planes' reactions, N.
    pub net_force: Vector3<f64>,
    /// Moment of the contact forces about the pin `A`, N·mm.
    pub moment: Vector3<f64>,
}

/// Contact coupling of `c` at one configuration (module docs).
struct Coupling {
    /// `G` as 3 columns on the equations.
    g: [Vec<f64>; 3],
    h: Matrix3<f64>,
}

fn coupling(p: &Problem, u: &[f64]) -> Coupling {
    let n = p.dofs.free();
    let mut g = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut h = Matrix3::zeros();
    for face in &p.faces {
        let x = face.nodes.map(|k| p.position(u, k));
        let mut f = FaceVector::zeros();
        let mut k = FaceMatrix::zeros();
        for plane in &p.planes {
            face.add_plane(plane, &p.penalty, &x, &mut f, Some(&mut k));
        }
        for (a, &node) in face.nodes.iter().enumerate() {
            for i in 0..3 {
                for j in 0..3 {
                    let kt: f64 = (0..6).map(|b| k[(3 * a + i, 3 * b + j)]).sum();
                    h[(i, j)] += kt;
                    if let Some(eq) = p.dofs.equation(3 * node + i) {
                        g[j][eq] += kt;
                    }
                }
            }
        }
    }
    Coupling { g, h }
}

/// Moment about `origin` of the contact forces on the body, N·mm.
fn contact_moment(p: &Problem, u: &[f64], origin: Vector3<f64>) -> Vector3<f64> {
    let mut m = Vector3::zeros();
    for face in &p.faces {
        let x = face.nodes.map(|k| p.position(u, k));
        let mut f = FaceVector::zeros();
        for plane in &p.planes {
            face.add_plane(plane, &p.penalty, &x, &mut f, None);
        }
        for (a, xa) in x.iter().enumerate() {
            // The residual holds +p N n; the force on the body is its negative.
            let fa = -Vector3::new(f[3 * a], f[3 * a + 1], f[3 * a + 2]);
            m += (xa - origin).cross(&fa);
        }
    }
    m
}

fn net_force(e: &Evaluation, p: &Problem) -> Vector3<f64> {
    e.planes
        .iter()
        .zip(&p.planes)
        .map(|(c, pl)| pl.normal * c.reaction)
        .sum()
}

/// Pseudo-inverse solve of a symmetric 3×3 system (eigenvalues below
/// 1e-10 of the largest are dropped).
fn solve3(s: &Matrix3<f64>, r: &Vector3<f64>) -> Vector3<f64> {
    let sym = (s + s.transpose()) * 0.5;
    let eig = sym.symmetric_eigen();
    let max = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut out = Vector3::zeros();
    if max == 0.0 {
        return out;
    }
    for k in 0..3 {
        let l = eig.eigenvalues[k];
        if l.abs() > 1e-10 * max {
            let v = eig.eigenvectors.column(k);
            out += v * (v.dot(r) / l);
        }
    }
    out
}

/// What the held factorisation's bordering keeps (module docs): `G`, `W =
/// K⁻¹G` and the Schur complement `S = H − GᵀW` at the factorised iterate.
struct Bordering {
    g: [Vec<f64>; 3],
    /// The 3 columns of `W`, column-major.
    w: Vec<f64>,
    schur: Matrix3<f64>,
}

/// The free sphere as a [`PathModel`]: the problem with the [`Pins`]
/// eliminated, its planes at the load's offsets moved by `−c`, the
/// translation `c` as the 3 extra unknowns, a [`FreeStep`] per converged
/// step and the displacement reported in the fixed frame (`u + c`).
pub struct FreeSphere<'a> {
    problem: &'a mut Problem,
    offsets: &'a dyn Fn(f64) -> Vec<f64>,
    /// The plane offsets of the current load level before the translation.
    base: Vec<f64>,
    /// The pin `A`, about which the moment is taken.
    origin: Vector3<f64>,
    bordering: Option<Bordering>,
}

impl<'a> FreeSphere<'a> {
    /// The model of `problem` (with `pins` eliminated) under `offsets(t)`.
    pub fn new(problem: &'a mut Problem, pins: Pins, offsets: &'a dyn Fn(f64) -> Vec<f64>) -> Self {
        let origin = Vector3::from(problem.nodes[pins.a]);
        let base = offsets(0.0);
        Self {
            problem,
            offsets,
            base,
            origin,
            bordering: None,
        }
    }

    /// The planes at the base offsets translated by `−c`.
    fn place_planes(&mut self, extra: &[f64]) {
        set_planes(self.problem, &self.base, &translation(extra));
    }
}

/// Plane offsets `d_i − n_i·c`: translating the body by `c` is translating
/// every plane by `−c` (module docs).
fn set_planes(p: &mut Problem, base: &[f64], shift: &Vector3<f64>) {
    for (plane, &d) in p.planes.iter_mut().zip(base) {
        plane.offset = d - plane.normal.dot(shift);
    }
}

/// The translation `c` among the extra unknowns.
fn translation(extra: &[f64]) -> Vector3<f64> {
    Vector3::new(extra[0], extra[1], extra[2])
}

impl Equations for FreeSphere<'_> {
    fn problem(&self) -> &Problem {
        self.problem
    }

    fn extra_unknowns(&self) -> usize {
        3
    }

    /// `[R_u, R_c]` with `R_c = Σ_i F_i n_i` (module docs).
    fn evaluate(
        &mut self,
        u: &[f64],
        extra: &[f64],
        old: &[[PlasticState; 4]],
        tangent: bool,
    ) -> Result<Evaluation, String> {
        self.place_planes(extra);
        let mut e = self
            .problem
            .evaluate(u, old, tangent)
            .map_err(|e| e.to_string())?;
        let rc = net_force(&e, self.problem);
        e.residual.extend(rc.iter());
        Ok(e)
    }

    /// `K` by the [`LinearSolver`], then `W = K⁻¹G` and `S = H − GᵀW`
    /// (module docs).
    fn factorize(
        &mut self,
        solver: &mut LinearSolver,
        u: &[f64],
        extra: &[f64],
        eval: &Evaluation,
    ) -> Result<bool, String> {
        self.bordering = None;
        let matrix = eval.matrix.as_deref().ok_or("no tangent to factorise")?;
        let used_lu = solver.factorize(self.problem, matrix)?;
        self.place_planes(extra);
        let cp = coupling(self.problem, u);
        let n = self.problem.dofs.free();
        let mut w = Vec::with_capacity(3 * n);
        for col in &cp.g {
            w.extend_from_slice(col);
        }
        solver.solve_columns(&mut w, 3)?;
        let mut schur = cp.h;
        for i in 0..3 {
            for j in 0..3 {
                schur[(i, j)] -= dot(&cp.g[i], &w[j * n..(j + 1) * n]);
            }
        }
        self.bordering = Some(Bordering { g: cp.g, w, schur });
        Ok(used_lu)
    }

    /// `a = K⁻¹ b_u`, `Δc = S⁺(b_c − Gᵀa)`, `Δu = a − W Δc` (module docs).
    fn solve(&mut self, solver: &mut LinearSolver, b: &mut [f64]) -> Result<(), String> {
        let bd = self
            .bordering
            .as_ref()
            .ok_or("no bordered factorisation to solve with")?;
        let n = self.problem.dofs.free();
        let (a, bc) = b.split_at_mut(n);
        solver.solve(a)?;
        let mut r3 = translation(bc);
        for i in 0..3 {
            r3[i] -= dot(&bd.g[i], a);
        }
        let dc = solve3(&bd.schur, &r3);
        for (k, ak) in a.iter_mut().enumerate() {
            *ak -= (0..3).map(|j| bd.w[j * n + k] * dc[j]).sum::<f64>();
        }
        bc.copy_from_slice(dc.as_slice());
        Ok(())
    }
}

impl PathModel for FreeSphere<'_> {
    type Record = FreeStep;

    fn set_load(&mut self, t: f64, extra: &[f64]) {
        self.base = (self.offsets)(t);
        self.place_planes(extra);
    }

    fn record(&mut self, u: &[f64], extra: &[f64], eval: &Evaluation) -> FreeStep {
        self.place_planes(extra);
        FreeStep {
            shift: translation(extra),
            net_force: net_force(eval, self.problem),
            moment: contact_moment(self.problem, u, self.origin),
        }
    }

    /// `u + c` on every node.
    fn displacement(&self, u: &[f64], extra: &[f64]) -> Option<Vec<f64>> {
        Some(
            u.chunks(3)
                .flat_map(|d| [d[0] + extra[0], d[1] + extra[1], d[2] + extra[2]])
                .collect(),
        )
    }
}

/// Follow the load from 0 to `t_end` with the shared path driver
/// ([`follow_path`]) on the [`FreeSphere`] model: the translation of the
/// sphere is 3 more unknowns (module docs). `problem` must have the
/// [`Pins`] eliminated. `observer` sees every converged step with the state
/// in the fixed frame (`u + c`).
pub fn solve_path(
    problem: &mut Problem,
    pins: Pins,
    offsets: &dyn Fn(f64) -> Vec<f64>,
    t_end: f64,
    settings: &SolverSettings,
    observer: &mut dyn FnMut(&StepRecord, &FreeStep, &Problem, &State),
) -> PathOutcome {
    follow_path(
        &mut FreeSphere::new(problem, pins, offsets),
        t_end,
        settings,
        observer,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::free_box;

    #[test]
    fn bordered_solve_inverts_the_finite_difference_jacobian_of_the_residual() {
        // Independent reference: central differences of [R_u, R_c] along the
        // solution x of J x = b must give b back (tests G, H, the Schur
        // complement and R_c together). Elastic throughout: at u = 0 the
        // Gauss points are virgin and the perturbation strains by ~1e-7.
        let (mut problem, pins) = free_box();
        let offsets = |_: f64| vec![0.49; 6];
        let mut m = FreeSphere::new(&mut problem, pins, &offsets);
        m.set_load(0.0, &[0.0; 3]);
        let n = m.problem.dofs.free();
        let old = vec![[PlasticState::default(); 4]; m.problem.elements.len()];
        let u = vec![0.0; 3 * m.problem.nodes.len()];
        let extra = [0.003, -0.002, 0.001];
        let e = m.evaluate(&u, &extra, &old, true).unwrap();
        assert_eq!(e.residual.len(), n + 3);
        let mut solver = LinearSolver::new(m.problem).unwrap();
        assert!(!m.factorize(&mut solver, &u, &extra, &e).unwrap());
        let b: Vec<f64> = (0..n + 3)
            .map(|k| (k * 7919 % 101) as f64 / 101.0 - 0.5)
            .collect();
        let mut x = b.clone();
        m.solve(&mut solver, &mut x).unwrap();
        let h = 1e-7 / x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let residual_at = |m: &mut FreeSphere, s: f64| {
            let mut up = u.clone();
            m.problem.dofs.add_scaled(&mut up, &x[..n], s);
            let xp: Vec<f64> = extra.iter().zip(&x[n..]).map(|(c, d)| c + s * d).collect();
            m.evaluate(&up, &xp, &old, false).unwrap().residual
        };
        let (rp, rm) = (residual_at(&mut m, h), residual_at(&mut m, -h));
        let worst = (0..n + 3)
            .map(|k| ((rp[k] - rm[k]) / (2.0 * h) - b[k]).abs())
            .fold(0.0f64, f64::max);
        assert!(worst < 1e-6, "|J x − b|∞ = {worst:.3e} (|b|∞ = 0.5)");
    }

    #[test]
    fn pseudo_inverse_drops_the_directions_nothing_holds() {
        let s = Matrix3::new(2.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0);
        let x = solve3(&s, &Vector3::new(2.0, 2.0, 5.0));
        assert!((x - Vector3::new(1.0, 0.5, 0.0)).norm() < 1e-14);
        assert_eq!(
            solve3(&Matrix3::zeros(), &Vector3::new(1.0, 0.0, 0.0)),
            Vector3::zeros()
        );
    }

    #[test]
    fn pins_are_statically_determinate() {
        // The six pinned components restrain the 6 rigid modes: the 6×6
        // matrix of the constrained components of the rigid modes t + ω×x
        // is regular.
        let nodes = [
            [0.1, 0.0, 0.0],
            [5.0, 0.2, 0.1],
            [0.3, 4.9, -0.2],
            [0.0, 0.0, 5.0],
        ];
        let pins = Pins::choose(&nodes);
        assert_eq!((pins.a, pins.b, pins.c), (0, 1, 2));
        let mut m = nalgebra::SMatrix::<f64, 6, 6>::zeros();
        for (row, g) in pins.constrained().into_iter().enumerate() {
            let (n, i) = (g / 3, g % 3);
            let x = Vector3::from(nodes[n]);
            for k in 0..3 {
                let mut t = Vector3::zeros();
                t[k] = 1.0;
                m[(row, k)] = t[i];
                m[(row, 3 + k)] = t.cross(&x)[i];
            }
        }
        assert!(m.determinant().abs() > 1.0, "{}", m.determinant());
    }
}
