//! Levenberg–Marquardt as an argmin [`Solver`], so that argmin's
//! [`Executor`](argmin::core::Executor), observers, `max_iters` and
//! termination rules apply (argmin 0.11 ships Gauss–Newton but no LM).
//!
//! For residuals r(q) ∈ ℝᵐ with Jacobian J, LM minimises the cost
//! `C(q) = ½ |r(q)|²` by damped Gauss–Newton steps δ solving
//!
//! ```text
//! (JᵀJ + μ D) δ = −Jᵀr,        D = diag(JᵀJ)   (Marquardt's scaling),
//! ```
//!
//! and adapts μ from the gain ratio ϱ = (C(q) − C(q + δ)) / L(δ) of the actual
//! to the predicted reduction `L(δ) = ½ δᵀ(μ D δ − Jᵀr)` (Nielsen's rule, as in
//! Madsen, Nielsen & Tingleff, "Methods for non-linear least squares problems",
//! 2004, §3.2).
//!
//! # Algorithm
//! 1. `init`: evaluate r and J at the start; μ = τ · max diag(JᵀJ), ν = 2.
//! 2. Each iteration solves the damped system by Cholesky. A failed
//!    factorisation counts as a rejected step.
//! 3. Trial point q + δ. If its residuals are finite and ϱ > 0 the step is
//!    accepted: J is re-evaluated and μ ← μ · max(1/3, 1 − (2ϱ − 1)³), ν ← 2.
//!    Otherwise q is kept and μ ← μ ν, ν ← 2ν.
//! 4. Termination (besides argmin's `max_iters`): gradient `|Jᵀr|∞ ≤ gtol`;
//!    an accepted step with `|δ| ≤ xtol (|q| + xtol)`; an accepted step whose
//!    relative cost reduction is below `ftol`; zero cost; a rejected step
//!    whose predicted reduction is below round-off (`1e-14 · C`: the point is
//!    stationary to working precision); μ above 1e20 (no descent direction
//!    found: `SolverExit`).
//!
//! Every argmin iteration is one trial step (accepted or not); the observers
//! receive `mu`, `gain_ratio` and `accepted` in their key-value log.

use argmin::core::{
    Error, IterState, Jacobian, Operator, Problem, Solver, TerminationReason, TerminationStatus, KV,
};
use argmin::kv;
use nalgebra::{DMatrix, DVector};

/// The argmin state the solver works on: parameters, Jacobian and residuals
/// are nalgebra vectors and matrices.
pub type LmState = IterState<DVector<f64>, (), DMatrix<f64>, (), DVector<f64>, f64>;

/// Largest damping before the solver gives up.
const MU_MAX: f64 = 1e20;

/// Relative size of a cost change that is round-off.
const ROUND_OFF: f64 = 1e-14;

/// Levenberg–Marquardt settings and its running damping (module docs).
#[derive(Debug, Clone)]
pub struct LevenbergMarquardt {
    /// Initial damping relative to max diag(JᵀJ).
    pub tau: f64,
    /// Tolerance on the gradient infinity norm.
    pub gtol: f64,
    /// Relative step tolerance.
    pub xtol: f64,
    /// Relative cost-reduction tolerance.
    pub ftol: f64,
    mu: f64,
    nu: f64,
    converged: Option<TerminationReason>,
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            tau: 1e-3,
            gtol: 1e-12,
            xtol: 1e-12,
            ftol: 1e-12,
            mu: 0.0,
            nu: 2.0,
            converged: None,
        }
    }
}

/// The outcome of one trial step (step 3).
struct Trial {
    param: DVector<f64>,
    /// Predicted reduction L(δ).
    predicted: f64,
    residuals: DVector<f64>,
    cost: f64,
    step_norm: f64,
    gain_ratio: f64,
}

impl LevenbergMarquardt {
    /// The solver with the default tolerances.
    pub fn new() -> Self {
        Self::default()
    }

    /// Step 2: the damped step, or `None` when the system cannot be factorised.
    fn damped_step(&self, jac: &DMatrix<f64>, res: &DVector<f64>) -> Option<DVector<f64>> {
        let jtj = jac.transpose() * jac;
        let g = jac.transpose() * res;
        let floor = 1e-15 * jtj.diagonal().max().max(f64::MIN_POSITIVE);
        let mut a = jtj.clone();
        for i in 0..a.nrows() {
            a[(i, i)] += self.mu * jtj[(i, i)].max(floor);
        }
        let step = a.cholesky()?.solve(&(-g));
        step.iter().all(|v| v.is_finite()).then_some(step)
    }

    /// Step 3: evaluate the trial point and its gain ratio.
    fn trial<O>(
        &self,
        problem: &mut Problem<O>,
        param: &DVector<f64>,
        jac: &DMatrix<f64>,
        res: &DVector<f64>,
        cost: f64,
        step: DVector<f64>,
    ) -> Result<Trial, Error>
    where
        O: Operator<Param = DVector<f64>, Output = DVector<f64>>,
    {
        let trial_param = param + &step;
        let residuals = problem.apply(&trial_param)?;
        let trial_cost = 0.5 * residuals.norm_squared();
        let jtj_diag = (jac.transpose() * jac).diagonal();
        let g = jac.transpose() * res;
        let floor = 1e-15 * jtj_diag.max().max(f64::MIN_POSITIVE);
        let damped: f64 = (0..step.len())
            .map(|i| self.mu * jtj_diag[i].max(floor) * step[i] * step[i])
            .sum();
        let predicted = 0.5 * (damped - step.dot(&g));
        let gain_ratio = if trial_cost.is_finite() && predicted > 0.0 {
            (cost - trial_cost) / predicted
        } else {
            f64::NEG_INFINITY
        };
        Ok(Trial {
            param: trial_param,
            predicted,
            residuals,
            cost: trial_cost,
            step_norm: step.norm(),
            gain_ratio,
        })
    }

    /// Step 4 for an accepted step or the start point.
    fn check_convergence(
        &mut self,
        jac: &DMatrix<f64>,
        res: &DVector<f64>,
        param: &DVector<f64>,
        accepted: Option<(&Trial, f64)>,
    ) {
        let grad_inf = (jac.transpose() * res).amax();
        let small_step = |t: &Trial| t.step_norm <= self.xtol * (param.norm() + self.xtol);
        let small_reduction =
            |t: &Trial, old: f64| old - t.cost <= self.ftol * old.max(f64::MIN_POSITIVE);
        let done = res.norm_squared() == 0.0
            || grad_inf <= self.gtol
            || accepted.is_some_and(|(t, old)| small_step(t) || small_reduction(t, old));
        if done {
            self.converged = Some(TerminationReason::SolverConverged);
        }
    }

    /// Rejected step: keep the point, raise the damping; converged when even
    /// the predicted reduction is lost in round-off.
    fn reject(&mut self, trial: Option<&Trial>, cost: f64) {
        if trial.is_some_and(|t| t.predicted.abs() <= ROUND_OFF * cost) {
            self.converged = Some(TerminationReason::SolverConverged);
            return;
        }
        self.mu *= self.nu;
        self.nu *= 2.0;
        if self.mu > MU_MAX || !self.mu.is_finite() {
            self.converged = Some(TerminationReason::SolverExit(format!(
                "Levenberg-Marquardt damping exceeded {MU_MAX:e} without a descent step"
            )));
        }
    }
}

fn missing(what: &str) -> Error {
    Error::msg(format!("Levenberg-Marquardt: the state has no {what}"))
}

impl<O> Solver<O, LmState> for LevenbergMarquardt
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>>
        + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>,
{
    fn name(&self) -> &str {
        "Levenberg-Marquardt"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        mut state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let param = state
            .take_param()
            .ok_or_else(|| missing("initial parameter (Executor::configure)"))?;
        let residuals = problem.apply(&param)?;
        if !residuals.iter().all(|r| r.is_finite()) {
            return Err(Error::msg(
                "Levenberg-Marquardt: the residuals at the start point are not finite",
            ));
        }
        let jac = problem.jacobian(&param)?;
        let cost = 0.5 * residuals.norm_squared();
        self.mu = self.tau
            * (jac.transpose() * &jac)
                .diagonal()
                .max()
                .max(f64::MIN_POSITIVE);
        self.nu = 2.0;
        self.converged = None;
        self.check_convergence(&jac, &residuals, &param, None);
        let kv = kv!("mu" => self.mu;);
        Ok((
            state
                .param(param)
                .residuals(residuals)
                .jacobian(jac)
                .cost(cost),
            Some(kv),
        ))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        mut state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let param = state.take_param().ok_or_else(|| missing("parameter"))?;
        let jac = state.take_jacobian().ok_or_else(|| missing("Jacobian"))?;
        let res = state.take_residuals().ok_or_else(|| missing("residuals"))?;
        let cost = state.get_cost();
        let trial = match self.damped_step(&jac, &res) {
            Some(step) => Some(self.trial(problem, &param, &jac, &res, cost, step)?),
            None => None,
        };
        let gain_ratio = trial.as_ref().map_or(f64::NEG_INFINITY, |t| t.gain_ratio);
        let kv = kv!("mu" => self.mu; "gain_ratio" => gain_ratio; "accepted" => gain_ratio > 0.0;);
        match trial {
            Some(t) if t.gain_ratio > 0.0 => {
                let new_jac = problem.jacobian(&t.param)?;
                self.mu *= (1.0 - (2.0 * t.gain_ratio - 1.0).powi(3)).max(1.0 / 3.0);
                self.nu = 2.0;
                self.check_convergence(&new_jac, &t.residuals, &param, Some((&t, cost)));
                let state = state
                    .param(t.param)
                    .residuals(t.residuals)
                    .jacobian(new_jac);
                Ok((state.cost(t.cost), Some(kv)))
            }
            _ => {
                self.reject(trial.as_ref(), cost);
                Ok((state.param(param).residuals(res).jacobian(jac), Some(kv)))
            }
        }
    }

    fn terminate(&mut self, _state: &LmState) -> TerminationStatus {
        match &self.converged {
            Some(reason) => TerminationStatus::Terminated(reason.clone()),
            None => TerminationStatus::NotTerminated,
        }
    }
}

/// For the tests of a Jacobian: per column `k`, the largest difference
/// between `jac` and the central difference of `residuals` at `x` (step
/// `1e-6 max(|x_k|, 1)`), over the column's largest `|jac|`.
#[cfg(test)]
pub(crate) fn jacobian_errors(
    x: &[f64],
    residuals: impl Fn(&[f64]) -> DVector<f64>,
    jac: &DMatrix<f64>,
) -> Vec<f64> {
    (0..x.len())
        .map(|k| {
            let h = 1e-6 * x[k].abs().max(1.0);
            let (mut a, mut b) = (x.to_vec(), x.to_vec());
            a[k] += h;
            b[k] -= h;
            let fd = (residuals(&a) - residuals(&b)) / (2.0 * h);
            (0..fd.len())
                .map(|i| (fd[i] - jac[(i, k)]).abs())
                .fold(0.0, f64::max)
                / jac.column(k).amax()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use argmin::core::{Executor, State};

    /// Rosenbrock as least squares: r = (10 (y − x²), 1 − x), minimum 0 at (1, 1).
    struct Rosenbrock;

    impl Operator for Rosenbrock {
        type Param = DVector<f64>;
        type Output = DVector<f64>;
        fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
            Ok(DVector::from_vec(vec![
                10.0 * (p[1] - p[0] * p[0]),
                1.0 - p[0],
            ]))
        }
    }

    impl Jacobian for Rosenbrock {
        type Param = DVector<f64>;
        type Jacobian = DMatrix<f64>;
        fn jacobian(&self, p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
            Ok(DMatrix::from_row_slice(
                2,
                2,
                &[-20.0 * p[0], 10.0, -1.0, 0.0],
            ))
        }
    }

    /// Exponential decay y = A e^{−k t} + c at t = 0..9 from A = 5, k = 0.4,
    /// c = 1 (exact data, so the optimum is known).
    struct Decay {
        t: Vec<f64>,
        y: Vec<f64>,
    }

    impl Decay {
        fn new() -> Self {
            let t: Vec<f64> = (0..10).map(f64::from).collect();
            let y = t.iter().map(|t| 5.0 * (-0.4 * t).exp() + 1.0).collect();
            Self { t, y }
        }
    }

    impl Operator for Decay {
        type Param = DVector<f64>;
        type Output = DVector<f64>;
        fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
            Ok(DVector::from_iterator(
                self.t.len(),
                self.t
                    .iter()
                    .zip(&self.y)
                    .map(|(t, y)| p[0] * (-p[1] * t).exp() + p[2] - y),
            ))
        }
    }

    impl Jacobian for Decay {
        type Param = DVector<f64>;
        type Jacobian = DMatrix<f64>;
        fn jacobian(&self, p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
            Ok(DMatrix::from_fn(self.t.len(), 3, |i, j| {
                let e = (-p[1] * self.t[i]).exp();
                [e, -p[0] * self.t[i] * e, 1.0][j]
            }))
        }
    }

    fn solve<O>(problem: O, start: &[f64], max_iters: u64) -> LmState
    where
        O: Operator<Param = DVector<f64>, Output = DVector<f64>>
            + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>,
    {
        Executor::new(problem, LevenbergMarquardt::new())
            .configure(|s| {
                s.param(DVector::from_column_slice(start))
                    .max_iters(max_iters)
            })
            .run()
            .unwrap()
            .state()
            .clone()
    }

    #[test]
    fn rosenbrock_from_the_classic_start() {
        let state = solve(Rosenbrock, &[-1.2, 1.0], 200);
        let p = state.get_best_param().unwrap();
        assert!(
            (p[0] - 1.0).abs() < 1e-10 && (p[1] - 1.0).abs() < 1e-10,
            "{p}"
        );
        assert_eq!(
            state.get_termination_reason(),
            Some(&TerminationReason::SolverConverged)
        );
        assert!(state.get_iter() < 60, "{} iterations", state.get_iter());
    }

    #[test]
    fn exponential_decay_recovers_its_parameters() {
        let state = solve(Decay::new(), &[1.0, 1.0, 0.0], 200);
        let p = state.get_best_param().unwrap();
        for (got, want) in p.iter().zip([5.0, 0.4, 1.0]) {
            assert!((got - want).abs() < 1e-9, "{p}");
        }
        assert!(state.get_best_cost() < 1e-20);
    }

    #[test]
    fn max_iters_is_honoured() {
        let state = solve(Rosenbrock, &[-1.2, 1.0], 3);
        assert_eq!(state.get_iter(), 3);
        assert_eq!(
            state.get_termination_reason(),
            Some(&TerminationReason::MaxItersReached)
        );
    }

    #[test]
    fn a_start_without_finite_residuals_is_an_error() {
        let e = Executor::new(Decay::new(), LevenbergMarquardt::new())
            .configure(|s| {
                s.param(DVector::from_column_slice(&[1.0, -1e3, 0.0]))
                    .max_iters(5)
            })
            .run()
            .err()
            .unwrap();
        assert!(e.to_string().contains("not finite"), "{e}");
    }
}
