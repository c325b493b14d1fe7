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
//! (`K_int T = 0`). One factorisation of `K` ([`LinearSolver`]) solves
//! `K [a W] = [−R_u  G]`; then
//! `(H − Gᵀ W) Δc = −R_c − Gᵀ a` (3×3, pseudo-inverse for the directions
//! no contact holds yet) and `Δu = a − W Δc`. Stepping, line search,
//! convergence and cut-backs are those of [`crate::solve`], with `R_c`
//! part of the residual and the energy norm.

use crate::assembly::{dot, norm, Evaluation, Problem};
use crate::contact::{FaceMatrix, FaceVector};
use crate::return_map::PlasticState;
use crate::solve::linear::LinearSolver;
use crate::solve::newton::Timings;
use crate::solve::path::{
    attempt_precision, path_start, starting_states, PathOutcome, State, StepRecord,
};
use crate::solve::settings::SolverSettings;
use crate::solve::stepping::{StepControl, Stop};
use nalgebra::{Matrix3, Vector3};
use std::time::Instant;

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

struct Newton<'a> {
    settings: &'a SolverSettings,
    solver: LinearSolver,
    force_floor: f64,
    timings: Timings,
    iterations: usize,
}

struct Converged {
    u: Vec<f64>,
    shift: Vector3<f64>,
    eval: Evaluation,
    residuals: Vec<f64>,
    lu_fallbacks: usize,
}

fn set_planes(p: &mut Problem, base: &[f64], shift: &Vector3<f64>) {
    for (plane, &d) in p.planes.iter_mut().zip(base) {
        plane.offset = d - plane.normal.dot(shift);
    }
}

impl Newton<'_> {
    fn evaluate(
        &mut self,
        p: &mut Problem,
        base: &[f64],
        u: &[f64],
        shift: &Vector3<f64>,
        old: &[[PlasticState; 4]],
    ) -> Result<(Evaluation, Vector3<f64>), String> {
        let t0 = Instant::now();
        set_planes(p, base, shift);
        let e = p.evaluate(u, old, true).map_err(|e| e.to_string());
        self.timings.assembly += t0.elapsed().as_secs_f64();
        self.timings.evaluations += 1;
        let e = e?;
        if !e.residual.iter().all(|r| r.is_finite()) {
            return Err("non-finite residual".into());
        }
        let rc = net_force(&e, p);
        Ok((e, rc))
    }

    fn solve(
        &mut self,
        p: &mut Problem,
        base: &[f64],
        mut u: Vec<f64>,
        mut shift: Vector3<f64>,
        old: &[[PlasticState; 4]],
    ) -> Result<Converged, String> {
        let s = self.settings;
        let (mut eval, mut rc) = self.evaluate(p, base, &u, &shift, old)?;
        let mut residuals = Vec::new();
        let (mut energy0, mut energy) = (None::<f64>, f64::INFINITY);
        let mut lu_fallbacks = 0;
        let n = p.dofs.free();
        for it in 0..=s.max_iterations {
            let r = (norm(&eval.residual).powi(2) + rc.norm_squared()).sqrt();
            residuals.push(r);
            let scale = eval.internal_norm.max(self.force_floor);
            let energy_ok = energy0.is_none_or(|e0| energy <= s.energy_tol * e0);
            if r <= s.residual_tol * scale && energy_ok {
                return Ok(Converged {
                    u,
                    shift,
                    eval,
                    residuals,
                    lu_fallbacks,
                });
            }
            if it == s.max_iterations {
                break;
            }
            self.iterations += 1;
            let cp = coupling(p, &u);
            let mut rhs = Vec::with_capacity(4 * n);
            rhs.extend(eval.residual.iter().map(|r| -r));
            for col in &cp.g {
                rhs.extend_from_slice(col);
            }
            let t0 = Instant::now();
            let used_lu = self
                .solver
                .factorize(p, eval.matrix.as_deref().expect("tangent requested"));
            self.timings.factorization += t0.elapsed().as_secs_f64();
            lu_fallbacks += usize::from(used_lu?);
            self.timings.factorizations += 1;
            let t0 = Instant::now();
            let solved = self.solver.solve_columns(&mut rhs, 4);
            self.timings.solve += t0.elapsed().as_secs_f64();
            solved?;
            let (a, w) = rhs.split_at(n);
            let mut schur = cp.h;
            let mut r3 = -rc;
            for i in 0..3 {
                r3[i] -= dot(&cp.g[i], a);
                for j in 0..3 {
                    schur[(i, j)] -= dot(&cp.g[i], &w[j * n..(j + 1) * n]);
                }
            }
            let dc = solve3(&schur, &r3);
            let du: Vec<f64> = (0..n)
                .map(|k| a[k] - (0..3).map(|j| w[j * n + k] * dc[j]).sum::<f64>())
                .collect();
            let s0 = dot(&du, &eval.residual) + dc.dot(&rc);
            let mut alpha = 1.0;
            let mut accepted = None;
            let mut last_err = String::new();
            for ls in 0..=s.line_search {
                let mut trial = u.clone();
                p.dofs.add_scaled(&mut trial, &du, alpha);
                let tshift = shift + dc * alpha;
                match self.evaluate(p, base, &trial, &tshift, old) {
                    Ok((e, trc)) => {
                        let st = dot(&du, &e.residual) + dc.dot(&trc);
                        if st.abs() <= 0.8 * s0.abs() || ls == s.line_search {
                            accepted = Some((trial, tshift, e, trc));
                            break;
                        }
                    }
                    Err(e) => last_err = e,
                }
                alpha *= 0.5;
            }
            let Some((nu, nshift, ne, nrc)) = accepted else {
                return Err(format!("line search failed: {last_err}"));
            };
            (u, shift, eval, rc) = (nu, nshift, ne, nrc);
            energy = (alpha * s0).abs();
            energy0.get_or_insert(energy);
        }
        Err(format!(
            "{} Newton iterations without convergence (residual {:.3e} N)",
            s.max_iterations,
            residuals.last().copied().unwrap_or(f64::NAN)
        ))
    }
}

/// Follow the load from 0 to `t_end` like [`crate::solve::path::solve_path`],
/// with the translation of the sphere as 3 more unknowns (module docs).
/// `problem` must have the [`Pins`] eliminated. `observer` sees every
/// converged step with the state in the fixed frame (`u + c`).
pub fn solve_path(
    problem: &mut Problem,
    pins: Pins,
    offsets: &dyn Fn(f64) -> Vec<f64>,
    t_end: f64,
    settings: &SolverSettings,
    observer: &mut dyn FnMut(&StepRecord, &FreeStep, &Problem, &State),
) -> PathOutcome {
    let started = Instant::now();
    let (mut state, solver, force_floor) = match path_start(problem) {
        Ok(start) => start,
        Err(outcome) => return *outcome,
    };
    let mut newton = Newton {
        settings,
        solver,
        force_floor,
        timings: Timings::default(),
        iterations: 0,
    };
    let origin = Vector3::from(problem.nodes[pins.a]);
    let mut steps = Vec::new();
    let mut control = StepControl::new(settings, t_end);
    let mut dt_prev = 0.0;
    let mut u_prev = state.u.clone();
    let (mut shift, mut shift_prev) = (Vector3::zeros(), Vector3::zeros());
    let stop = loop {
        let Some(t_next) = control.propose() else {
            break Stop::Completed;
        };
        let t = control.t;
        let step = t_next - t;
        let base = offsets(t_next);
        newton.solver.precision = attempt_precision(settings, control.cutbacks);
        let ratio = if dt_prev > 0.0 { step / dt_prev } else { 0.0 };
        let predictor: Vec<f64> = state
            .u
            .iter()
            .zip(&u_prev)
            .map(|(u, up)| u + ratio * (u - up))
            .collect();
        let shift_pred = shift + (shift - shift_prev) * ratio;
        let previous = (dt_prev > 0.0).then(|| dt_prev / step);
        let start = starting_states(problem, &state.states, settings, previous);
        match start.and_then(|start| newton.solve(problem, &base, predictor, shift_pred, &start)) {
            Ok(c) => {
                let record = StepRecord {
                    t: t_next,
                    iterations: c.residuals.len() - 1,
                    residuals: c.residuals,
                    cutbacks: control.cutbacks,
                    lu_fallbacks: c.lu_fallbacks,
                    max_eps_p: c.eval.max_eps_p(),
                    planes: c.eval.planes.clone(),
                    volume: c.eval.volume,
                };
                let free = FreeStep {
                    shift: c.shift,
                    net_force: net_force(&c.eval, problem),
                    moment: contact_moment(problem, &c.u, origin),
                };
                u_prev = std::mem::replace(&mut state.u, c.u);
                state.states = c.eval.states;
                shift_prev = std::mem::replace(&mut shift, c.shift);
                let fixed_frame = State {
                    u: state
                        .u
                        .chunks(3)
                        .flat_map(|d| [d[0] + shift[0], d[1] + shift[1], d[2] + shift[2]])
                        .collect(),
                    states: state.states.clone(),
                };
                observer(&record, &free, problem, &fixed_frame);
                control.accept(t_next, record.iterations <= settings.easy_iterations);
                steps.push(record);
                dt_prev = step;
            }
            Err(reason) => {
                if let Err(stop) = control.reject(t_next, &reason) {
                    set_planes(problem, &offsets(t), &shift);
                    break stop;
                }
            }
        }
    };
    newton.timings.total = started.elapsed().as_secs_f64();
    state.u = state
        .u
        .chunks(3)
        .flat_map(|d| [d[0] + shift[0], d[1] + shift[1], d[2] + shift[2]])
        .collect();
    PathOutcome {
        steps,
        stop,
        state,
        total_iterations: newton.iterations,
        timings: newton.timings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
