//! Load stepping with Newton–Raphson: line search, adaptive increments,
//! convergence on residual and energy, cut-back and a clean failure.
//!
//! The load parameter `t` (for the unit cells `t = h/R`) sets the plane
//! offsets through a user closure; the solver follows `t` from 0 to `t_end`.
//!
//! # Convergence (both must hold)
//! * force: `‖R‖ ≤ tol_r · max(‖f_int‖, f_floor)`, `f_floor = 1e-10 E L²`
//!   with `L` the size of the body;
//! * energy: `|α Δu·R|` of the last correction `≤ tol_e ·` that of the first
//!   correction of the increment.
//!
//! # Algorithm ([`solve_path`])
//! 1. Propose `t_{n+1} = min(t_n + Δt, t_end)`, move the planes, predict
//!    `u = u_n + (Δt/Δt_prev)(u_n − u_{n−1})` (linear extrapolation).
//! 2. Newton: assemble `R`, `K` at `u`; stop if converged; solve `K Δu = −R`
//!    by sparse Cholesky with the symbolic analysis reused (LU if Cholesky
//!    fails); line search: accept `α` when `|Δu·R(u + αΔu)| ≤ 0.8 |Δu·R(u)|`,
//!    else halve `α` (at most `line_search` times).
//! 3. On convergence commit `u`, the Gauss-point states and the step record;
//!    `Δt ← min(1.5 Δt, Δt_max)` if it took at most `easy_iterations`.
//! 4. On failure (too many iterations, a non-finite residual, an inverted
//!    element, a singular tangent) halve `Δt` and retry from step 1; below
//!    `Δt_min` stop, keeping every converged step, and report why.

use crate::assembly::{norm, Evaluation, Problem};
use crate::contact::PlaneContact;
use crate::return_map::PlasticState;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::SparseColMatRef;
use faer::{ColMut, Side};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Newton and stepping settings (all optional in a model file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// First increment of `t`.
    pub initial_step: f64,
    /// Largest increment of `t`.
    pub max_step: f64,
    /// Smallest increment before giving up.
    pub min_step: f64,
    /// Newton iterations allowed per increment.
    pub max_iterations: usize,
    /// At most this many iterations grows the next increment.
    pub easy_iterations: usize,
    /// Relative force tolerance `tol_r`.
    pub residual_tol: f64,
    /// Relative energy tolerance `tol_e`.
    pub energy_tol: f64,
    /// Maximum halvings in the line search.
    pub line_search: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            initial_step: 0.002,
            max_step: 0.02,
            min_step: 1e-6,
            max_iterations: 15,
            easy_iterations: 5,
            residual_tol: 1e-6,
            energy_tol: 1e-10,
            line_search: 4,
        }
    }
}

/// Converged displacement and Gauss-point states.
#[derive(Debug, Clone)]
pub struct State {
    /// Global displacement, 3 per node (zero on eliminated DOFs), mm.
    pub u: Vec<f64>,
    pub states: Vec<[PlasticState; 4]>,
}

/// One converged increment.
#[derive(Debug, Clone)]
pub struct StepRecord {
    /// Load parameter at the end of the increment.
    pub t: f64,
    /// Newton iterations of the converged attempt.
    pub iterations: usize,
    /// `‖R‖` at each iteration of the converged attempt.
    pub residuals: Vec<f64>,
    /// Failed attempts before this one (cut-backs).
    pub cutbacks: usize,
    /// Factorizations that fell back from Cholesky to LU.
    pub lu_fallbacks: usize,
    /// Per plane: reaction, max penetration, active points.
    pub planes: Vec<PlaneContact>,
    /// Largest equivalent plastic strain at a Gauss point.
    pub max_eps_p: f64,
    /// Current volume of the body, mm³.
    pub volume: f64,
}

/// How a path ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// `t_end` was reached.
    Completed,
    /// No increment above `min_step` converged from `t`.
    Failed { t: f64, reason: String },
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stop::Completed => write!(f, "completed"),
            Stop::Failed { t, reason } => {
                write!(f, "no convergence beyond t = {t:.6}: {reason}")
            }
        }
    }
}

/// Time spent per phase, s.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Timings {
    pub assembly: f64,
    pub factorization: f64,
    pub total: f64,
}

/// Result of [`solve_path`].
#[derive(Debug, Clone)]
pub struct PathOutcome {
    pub steps: Vec<StepRecord>,
    pub stop: Stop,
    pub state: State,
    /// Newton iterations over all attempts, including failed ones.
    pub total_iterations: usize,
    pub timings: Timings,
}

/// Sparse Cholesky with the symbolic analysis done once, LU as fallback.
pub struct LinearSolver {
    llt: SymbolicLlt<usize>,
    lu: Option<SymbolicLu<usize>>,
}

impl LinearSolver {
    /// Symbolic analysis of the problem's pattern.
    pub fn new(problem: &Problem) -> Result<Self, String> {
        let llt = SymbolicLlt::try_new(problem.pattern(), Side::Lower)
            .map_err(|e| format!("symbolic Cholesky failed: {e:?}"))?;
        Ok(Self { llt, lu: None })
    }

    /// Solve `K x = b` in place; returns whether LU was needed.
    pub fn solve(
        &mut self,
        problem: &Problem,
        values: &[f64],
        b: &mut [f64],
    ) -> Result<bool, String> {
        let k = SparseColMatRef::new(problem.pattern(), values);
        if let Ok(llt) = Llt::try_new_with_symbolic(self.llt.clone(), k, Side::Lower) {
            llt.solve_in_place(ColMut::from_slice_mut(b));
            return Ok(false);
        }
        if self.lu.is_none() {
            self.lu = Some(
                SymbolicLu::try_new(problem.pattern())
                    .map_err(|e| format!("symbolic LU failed: {e:?}"))?,
            );
        }
        let symbolic = self.lu.clone().expect("set above");
        let lu = Lu::try_new_with_symbolic(symbolic, k)
            .map_err(|e| format!("tangent is singular (Cholesky and LU failed: {e:?})"))?;
        lu.solve_in_place(ColMut::from_slice_mut(b));
        Ok(true)
    }
}

/// Everything a Newton solve needs besides the problem.
struct Newton<'a> {
    settings: &'a SolverSettings,
    solver: LinearSolver,
    force_floor: f64,
    timings: Timings,
    iterations: usize,
}

/// A converged Newton solve.
struct Converged {
    u: Vec<f64>,
    eval: Evaluation,
    residuals: Vec<f64>,
    lu_fallbacks: usize,
}

impl Newton<'_> {
    fn evaluate(
        &mut self,
        p: &Problem,
        u: &[f64],
        old: &[[PlasticState; 4]],
    ) -> Result<Evaluation, String> {
        let t0 = Instant::now();
        let e = p.evaluate(u, old, true).map_err(|e| e.to_string());
        self.timings.assembly += t0.elapsed().as_secs_f64();
        let e = e?;
        if e.residual.iter().all(|r| r.is_finite()) {
            Ok(e)
        } else {
            Err("non-finite residual".into())
        }
    }

    /// Step 2 of the module docs from the predictor `u`.
    fn solve(
        &mut self,
        p: &Problem,
        mut u: Vec<f64>,
        old: &[[PlasticState; 4]],
    ) -> Result<Converged, String> {
        let s = self.settings;
        let mut eval = self.evaluate(p, &u, old)?;
        let mut residuals = Vec::new();
        let (mut energy0, mut energy) = (None::<f64>, f64::INFINITY);
        let mut lu_fallbacks = 0;
        for it in 0..=s.max_iterations {
            let r = norm(&eval.residual);
            residuals.push(r);
            let scale = eval.internal_norm.max(self.force_floor);
            let energy_ok = energy0.is_none_or(|e0| energy <= s.energy_tol * e0);
            if r <= s.residual_tol * scale && energy_ok {
                return Ok(Converged {
                    u,
                    eval,
                    residuals,
                    lu_fallbacks,
                });
            }
            if it == s.max_iterations {
                break;
            }
            self.iterations += 1;
            let mut du: Vec<f64> = eval.residual.iter().map(|r| -r).collect();
            let t0 = Instant::now();
            let used_lu = self.solver.solve(
                p,
                eval.matrix.as_deref().expect("tangent requested"),
                &mut du,
            );
            self.timings.factorization += t0.elapsed().as_secs_f64();
            lu_fallbacks += usize::from(used_lu?);
            let s0 = dot(&du, &eval.residual);
            let (alpha, next) = self.line_search(p, &u, &du, s0, old)?;
            add_scaled(&mut u, p, &du, alpha);
            energy = (alpha * s0).abs();
            energy0.get_or_insert(energy);
            eval = next;
        }
        Err(format!(
            "{} Newton iterations without convergence (residual {:.3e} N)",
            s.max_iterations,
            residuals.last().copied().unwrap_or(f64::NAN)
        ))
    }

    /// The backtracking line search of step 2.
    fn line_search(
        &mut self,
        p: &Problem,
        u: &[f64],
        du: &[f64],
        s0: f64,
        old: &[[PlasticState; 4]],
    ) -> Result<(f64, Evaluation), String> {
        let mut alpha = 1.0;
        let mut last_err = String::new();
        for ls in 0..=self.settings.line_search {
            let mut trial = u.to_vec();
            add_scaled(&mut trial, p, du, alpha);
            match self.evaluate(p, &trial, old) {
                Ok(e) => {
                    let s = dot(du, &e.residual);
                    if s.abs() <= 0.8 * s0.abs() || ls == self.settings.line_search {
                        return Ok((alpha, e));
                    }
                }
                Err(e) => last_err = e,
            }
            alpha *= 0.5;
        }
        Err(format!("line search failed: {last_err}"))
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `u += α Δu` with Δu on the equations.
fn add_scaled(u: &mut [f64], p: &Problem, du: &[f64], alpha: f64) {
    for (g, ug) in u.iter_mut().enumerate() {
        if let Some(eq) = p.dofs.equation(g) {
            *ug += alpha * du[eq];
        }
    }
}

/// Size of the body: diagonal of the bounding box of the nodes.
fn body_size(p: &Problem) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for x in &p.nodes {
        for i in 0..3 {
            lo[i] = lo[i].min(x[i]);
            hi[i] = hi[i].max(x[i]);
        }
    }
    (0..3).map(|i| (hi[i] - lo[i]).powi(2)).sum::<f64>().sqrt()
}

/// Follow the load from 0 to `t_end` (module docs). `offsets(t)` gives the
/// plane offsets at `t`; `observer` sees every converged step.
pub fn solve_path(
    problem: &mut Problem,
    offsets: &dyn Fn(f64) -> Vec<f64>,
    t_end: f64,
    settings: &SolverSettings,
    observer: &mut dyn FnMut(&StepRecord, &Problem, &State),
) -> PathOutcome {
    let started = Instant::now();
    let size = body_size(problem);
    let mut state = State {
        u: vec![0.0; 3 * problem.nodes.len()],
        states: vec![[PlasticState::default(); 4]; problem.elements.len()],
    };
    let solver = match LinearSolver::new(problem) {
        Ok(s) => s,
        Err(reason) => {
            return PathOutcome {
                steps: Vec::new(),
                stop: Stop::Failed { t: 0.0, reason },
                state,
                total_iterations: 0,
                timings: Timings::default(),
            }
        }
    };
    let mut newton = Newton {
        settings,
        solver,
        force_floor: 1e-10 * problem.model.material.elastic.young * size * size,
        timings: Timings::default(),
        iterations: 0,
    };
    let mut steps = Vec::new();
    let (mut t, mut dt, mut dt_prev) = (0.0, settings.initial_step, 0.0);
    let mut u_prev = state.u.clone();
    let mut cutbacks = 0;
    let stop = loop {
        if t >= t_end * (1.0 - 1e-12) {
            break Stop::Completed;
        }
        let t_next = (t + dt).min(t_end);
        let step = t_next - t;
        set_offsets(problem, &offsets(t_next));
        let ratio = if dt_prev > 0.0 { step / dt_prev } else { 0.0 };
        let predictor: Vec<f64> = state
            .u
            .iter()
            .zip(&u_prev)
            .map(|(u, up)| u + ratio * (u - up))
            .collect();
        match newton.solve(problem, predictor, &state.states) {
            Ok(c) => {
                let record = StepRecord {
                    t: t_next,
                    iterations: c.residuals.len() - 1,
                    residuals: c.residuals,
                    cutbacks,
                    lu_fallbacks: c.lu_fallbacks,
                    max_eps_p: c
                        .eval
                        .states
                        .iter()
                        .flatten()
                        .map(|s| s.eps_p)
                        .fold(0.0, f64::max),
                    planes: c.eval.planes,
                    volume: c.eval.volume,
                };
                u_prev = std::mem::replace(&mut state.u, c.u);
                state.states = c.eval.states;
                observer(&record, problem, &state);
                if record.iterations <= settings.easy_iterations {
                    dt = (1.5 * dt).min(settings.max_step);
                }
                steps.push(record);
                (t, dt_prev, cutbacks) = (t_next, step, 0);
            }
            Err(reason) => {
                dt = 0.5 * step;
                cutbacks += 1;
                if dt < settings.min_step {
                    set_offsets(problem, &offsets(t));
                    break Stop::Failed {
                        t,
                        reason: format!("increment {dt:.3e} below min_step {:.3e} at t = {t_next:.6}; last failure: {reason}", settings.min_step),
                    };
                }
            }
        }
    };
    newton.timings.total = started.elapsed().as_secs_f64();
    PathOutcome {
        steps,
        stop,
        state,
        total_iterations: newton.iterations,
        timings: newton.timings,
    }
}

fn set_offsets(problem: &mut Problem, offsets: &[f64]) {
    for (plane, &d) in problem.planes.iter_mut().zip(offsets) {
        plane.offset = d;
    }
}
