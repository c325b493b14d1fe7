//! Newton–Raphson at one load level: corrections by the tangent (or L-BFGS
//! on a held factorisation), a backtracking line search, and convergence on
//! residual and energy.
//!
//! The unknowns are the displacement equations of the model's
//! [`Problem`] followed by the model's own ([`Equations`]); residual `R`,
//! correction `Δu` and the products below run over all of them.
//!
//! # Convergence (both must hold)
//! * force: `‖R‖ ≤ tol_r · F`, `F = max(F_model, f_floor)`,
//!   `f_floor = 1e-10 E L²` with `L` the size of the body; `F_model =
//!   max(‖f_int‖, max plane reaction)` by default ([`Equations::force_scale`]):
//!   the out-of-balance force is at most `tol_r` of the reaction the curve
//!   reports (whose error it bounds);
//! * energy: `|α Δu·R|` of the last correction `≤ tol_e ·` that of the first
//!   correction of the increment, or below the model's absolute floor
//!   ([`Equations::energy_floor`], 0 unless a model sets one), or the last
//!   correction stalled: it left `‖R‖` above 0.9 of its value, so that
//!   more corrections would not reduce it.
//!
//! # Algorithm (`Newton::solve`, from the predictor `u`)
//! 1. Assemble `R` (and `K`) at `u`; stop if converged; fail after
//!    `max_iterations` corrections.
//! 2. Correction: Newton solves `K Δu = −R` with the factorisation of
//!    [`super::linear`], refactorising `K` at `u` unless the last correction
//!    reduced `‖R‖` by at least the factor `reuse_ratio` (the tangent is then
//!    accurate: its change is of the order of the correction) or, for the
//!    first correction of an increment, `reuse_first` holds (modified
//!    Newton). With `quasi_newton = m > 0` the corrections are L-BFGS instead
//!    (Matthies & Strang 1979; Nocedal & Wright 2006, Alg. 7.4): the two-loop
//!    recursion over the last `m` secant pairs `(Δu, ΔR)` with `H₀ = K⁻¹` of
//!    the held factorisation, residual-only evaluations (no element
//!    tangents), and a refactorisation at the start of an increment
//!    (`refactor_each_increment`), when an iteration reduced `‖R‖` by less
//!    than `refactor_ratio`, or after `refactor_every` iterations.
//!
//!    With `damping = μ₀ > 0` (Levenberg–Marquardt; Nocedal & Wright 2006,
//!    §10.3) each factorised tangent carries `μ D`, `D = diag K`: the
//!    correction solves `(K + μ D) Δu = −R`. The shift shortens the
//!    correction along the soft directions of `K` (a plastic mechanism, a
//!    contact patch's edge that the linearisation does not see closing),
//!    which a line search can only shorten together with all the others.
//!    `μ` starts each increment at `μ₀` and follows the gain of each
//!    correction's full step, `(‖R‖² − ‖R(u + Δu)‖²) / (‖R‖² − ‖μ D Δu‖²)`
//!    (the damped system leaves the linear residual `R + K Δu = −μ D Δu`):
//!    above 0.75 `μ` is divided by 10 (below 1e-8 the correction is
//!    Newton's), below 0.25 it is multiplied by 4 up to `μ₀` (from off,
//!    straight to `μ₀`). The line search of step 3 still decides the step.
//!    The shift is in the tangent only: the converged state is the
//!    undamped equilibrium, and near it `μ` has fallen below the floor, so
//!    convergence stays quadratic. A model whose solve treats some modes
//!    apart is told `μ` and `D` ([`Equations::damping`]; the packing
//!    spares its sphere translations, [`crate::packing::coupled`]).
//! 3. Line search: accept `α` when `|Δu·R(u + αΔu)| ≤ 0.8 |Δu·R(u)|` (and,
//!    with `line_search_growth = c > 0`, `‖R(u + αΔu)‖ ≤ c ‖R(u)‖`), or,
//!    with `residual_decrease = c > 0`, when `‖R(u + αΔu)‖ ≤ c ‖R(u)‖`
//!    whatever the slope; else halve `α` (at most `line_search` times); `u ← u + α Δu`, back to 1.
//!    Only the residual decides on a trial, so a trial is assembled without
//!    its tangent ([`Equations::evaluate`] with `tangent = false`, about a
//!    quarter of the cost), except the full step `α = 1` of a Newton
//!    correction after a correction whose full step was accepted: that
//!    trial is usually the next iterate, whose tangent step 2 needs. An
//!    iterate without its tangent gets it in step 2 when it is not
//!    converged. The tangent of an iterate is the same whichever trial
//!    assembled it, so this changes the cost, never the iterates.
//!
//! A non-finite residual, an inverted element or a singular tangent fails
//! the solve with its reason, which the path driver turns into a cut-back.

use super::linear::LinearSolver;
use super::settings::SolverSettings;
use crate::assembly::{dot, norm, Evaluation, Problem};
use crate::return_map::PlasticState;
use serde::Serialize;
use std::time::Instant;

/// Time spent per phase, s, and the work counters.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Timings {
    /// Tangent factorisations over all attempts.
    pub factorizations: usize,
    /// Residual (and tangent) evaluations over all attempts.
    pub evaluations: usize,
    /// Residual and tangent evaluations (elements and contact).
    pub assembly: f64,
    /// Numeric `LDLᵀ` (or LU) factorisations.
    pub factorization: f64,
    /// Triangular solves.
    pub solve: f64,
    pub total: f64,
}

/// The equations Newton solves at one load level: the displacement
/// equations of a [`Problem`] and, after them, the model's own unknowns
/// (`extra`, e.g. the free sphere's translation). Every vector Newton
/// handles (residual, correction, right-hand side) is on these
/// `free + extra` unknowns; the displacement `u` is global (3 per node,
/// zero on eliminated DOFs).
///
/// The defaults are those of a model without extra unknowns: the problem's
/// residual and tangent as they are, its tangent factorised and solved by
/// the [`LinearSolver`], the force scale of the module docs. A model with
/// extra unknowns overrides [`Self::evaluate`], [`Self::factorize`] and
/// [`Self::solve`] together.
pub trait Equations {
    /// The discrete body.
    fn problem(&self) -> &Problem;

    /// Unknowns after the problem's equations.
    fn extra_unknowns(&self) -> usize {
        0
    }

    /// The residual on the `free + extra` unknowns (and, when `tangent`,
    /// the problem's tangent) at `(u, extra)` from the converged
    /// Gauss-point states `old`.
    fn evaluate(
        &mut self,
        u: &[f64],
        extra: &[f64],
        old: &[[PlasticState; 4]],
        tangent: bool,
    ) -> Result<Evaluation, String> {
        let _ = extra;
        self.problem()
            .evaluate(u, old, tangent)
            .map_err(|e| e.to_string())
    }

    /// Factorise the tangent of the equations at `(u, extra)`, whose
    /// evaluation `eval` holds the problem's tangent, into `solver` (and
    /// whatever the model keeps beside it); whether LU was needed.
    fn factorize(
        &mut self,
        solver: &mut LinearSolver,
        u: &[f64],
        extra: &[f64],
        eval: &Evaluation,
    ) -> Result<bool, String> {
        let _ = (u, extra);
        let matrix = eval.matrix.as_deref().ok_or("no tangent to factorise")?;
        solver.factorize(self.problem(), matrix)
    }

    /// The Levenberg–Marquardt damping `μ D` that the tangent of the next
    /// [`Self::factorize`] carries (`D`: its diagonal on the problem's
    /// equations; `μ = 0`: none), for a model whose solve treats some
    /// modes apart. Nothing by default.
    fn damping(&mut self, mu: f64, diagonal: &[f64]) {
        let _ = (mu, diagonal);
    }

    /// `(u, extra) ← (u, extra) + α Δx` for the correction `Δx` on the
    /// `free + extra` unknowns: the step of step 3 and of each line-search
    /// trial. Linear by default; a model whose unknowns include rigid
    /// rotations may take their finite rotation instead (the packing with
    /// free rotations), which agrees with the linear step to first order in
    /// `α Δx`, so that the line search's slope and Newton's convergence are
    /// those of the linear step.
    fn advance(&self, u: &mut [f64], extra: &mut [f64], dx: &[f64], alpha: f64) {
        advance(self.problem(), (u, extra), dx, alpha);
    }

    /// Solve the factorised system in place for `b` on the `free + extra`
    /// unknowns.
    fn solve(&mut self, solver: &mut LinearSolver, b: &mut [f64]) -> Result<(), String> {
        solver.solve(b)
    }

    /// An absolute floor under the energy test (module docs): a correction
    /// whose work is below it passes whatever the first correction's was.
    /// 0 (no floor) by default.
    fn energy_floor(&self) -> f64 {
        0.0
    }

    /// The force scale `F` of the convergence test before the floor
    /// (module docs): `max(‖f_int‖, max plane reaction)`.
    fn force_scale(&self, e: &Evaluation) -> f64 {
        e.planes
            .iter()
            .map(|c| c.reaction.abs())
            .fold(e.internal_norm, f64::max)
    }
}

/// A correction that leaves `‖R‖` above this fraction of its value has
/// stalled: with the force test met, the energy test is then waived (module
/// docs, "Convergence"), since further corrections do not reduce the
/// residual (the linear solve's floor on a mode that only the tangent's
/// stabilisation holds, such as a free sphere's rotation).
const STALLED: f64 = 0.9;

/// Everything a Newton solve needs besides the equations, kept over the
/// increments of a path: the factorisation, the force floor, the counters.
pub(crate) struct Newton<'a> {
    pub settings: &'a SolverSettings,
    pub solver: LinearSolver,
    /// `f_floor = 1e-10 E L²` (module docs).
    pub force_floor: f64,
    pub timings: Timings,
    /// Iterations over all solves, failed ones included.
    pub iterations: usize,
    /// Factorisations over all solves.
    pub factorizations: usize,
}

/// A converged Newton solve.
pub(crate) struct Converged {
    pub u: Vec<f64>,
    pub extra: Vec<f64>,
    pub eval: Evaluation,
    /// `‖R‖` at each iteration.
    pub residuals: Vec<f64>,
    pub lu_fallbacks: usize,
    pub factorizations: usize,
}

impl Converged {
    /// This solve followed by `next` from its state (a re-anchored
    /// regularisation, [`super::path::PathModel::reanchor`]): `next`'s state,
    /// the residuals of both after each correction (so that their count less
    /// one stays the iteration count), the counts summed.
    pub fn then(mut self, next: Converged) -> Converged {
        self.residuals.extend(next.residuals.iter().skip(1));
        Converged {
            residuals: self.residuals,
            lu_fallbacks: self.lu_fallbacks + next.lu_fallbacks,
            factorizations: self.factorizations + next.factorizations,
            ..next
        }
    }
}

/// A secant pair `(sₖ, yₖ, 1/(sₖ·yₖ))` of L-BFGS.
type SecantPair = (Vec<f64>, Vec<f64>, f64);

/// How step 2 turns a residual into a correction (module docs).
enum Corrector {
    /// Newton on the tangent, refactorised unless the last correction
    /// reduced `‖R‖` by the factor `reuse_ratio` (`reuse`).
    Newton { reuse: bool },
    /// L-BFGS over the last secant pairs with `H₀ = K⁻¹` of the held
    /// factorisation, refactorised when `refactor`.
    Lbfgs {
        pairs: Vec<SecantPair>,
        since_refactor: usize,
        refactor: bool,
    },
}

impl Corrector {
    /// The corrector of `settings` at the start of an increment.
    fn new(settings: &SolverSettings, has_factor: bool) -> Self {
        if settings.quasi_newton == 0 {
            Corrector::Newton {
                reuse: settings.reuse_first,
            }
        } else {
            Corrector::Lbfgs {
                pairs: Vec::new(),
                since_refactor: 0,
                refactor: settings.refactor_each_increment || !has_factor,
            }
        }
    }

    /// Whether the first evaluation of the increment needs the tangent.
    fn tangent_first(&self) -> bool {
        match self {
            Corrector::Newton { .. } => true,
            Corrector::Lbfgs { refactor, .. } => *refactor,
        }
    }

    /// Whether the full step's line-search trial should carry the tangent
    /// (Newton factorises at the next iterate; L-BFGS only at a
    /// refactorisation).
    fn tangents(&self) -> bool {
        matches!(self, Corrector::Newton { .. })
    }

    /// Whether to factorise the tangent before this correction (and, for
    /// L-BFGS, start the secant pairs afresh).
    fn refactor(&mut self, has_factor: bool) -> bool {
        match self {
            Corrector::Newton { reuse } => !(*reuse && has_factor),
            Corrector::Lbfgs {
                pairs,
                since_refactor,
                refactor,
            } => {
                if *refactor {
                    pairs.clear();
                    *since_refactor = 0;
                }
                *refactor
            }
        }
    }

    /// The correction `Δu = −H R` (`H = K⁻¹` for Newton, the two-loop
    /// recursion for L-BFGS), with `solve` applying `K⁻¹` in place.
    fn direction(
        &self,
        residual: &[f64],
        mut solve: impl FnMut(&mut [f64]) -> Result<(), String>,
    ) -> Result<Vec<f64>, String> {
        let mut q: Vec<f64> = residual.iter().map(|r| -r).collect();
        let Corrector::Lbfgs { pairs, .. } = self else {
            solve(&mut q)?;
            return Ok(q);
        };
        let mut a = vec![0.0; pairs.len()];
        for (k, (sk, yk, rho)) in pairs.iter().enumerate().rev() {
            a[k] = rho * dot(sk, &q);
            axpy(&mut q, -a[k], yk);
        }
        solve(&mut q)?;
        for (k, (sk, yk, rho)) in pairs.iter().enumerate() {
            let b = rho * dot(yk, &q);
            axpy(&mut q, a[k] - b, sk);
        }
        Ok(q)
    }

    /// After the step `α Δu` from residual `r0` to `r1`: Newton decides on
    /// reuse, L-BFGS stores the secant pair and decides on refactorising.
    fn learn(&mut self, s: &SolverSettings, du: &[f64], alpha: f64, r0: &[f64], r1: &[f64]) {
        let (n0, n1) = (norm(r0), norm(r1));
        match self {
            Corrector::Newton { reuse } => *reuse = n1 <= s.reuse_ratio * n0,
            Corrector::Lbfgs {
                pairs,
                since_refactor,
                refactor,
            } => {
                let sk: Vec<f64> = du.iter().map(|d| alpha * d).collect();
                let yk: Vec<f64> = r1.iter().zip(r0).map(|(a, b)| a - b).collect();
                let sy = dot(&sk, &yk);
                if sy > 1e-12 * norm(&sk) * norm(&yk) {
                    if pairs.len() == s.quasi_newton {
                        pairs.remove(0);
                    }
                    pairs.push((sk, yk, 1.0 / sy));
                }
                *since_refactor += 1;
                *refactor = n1 > s.refactor_ratio * n0 || *since_refactor >= s.refactor_every;
            }
        }
    }
}

impl<'a> Newton<'a> {
    /// Newton for a body `problem` with the solver `settings` and the
    /// symbolic analysis of its tangent in `solver`.
    pub fn new(settings: &'a SolverSettings, solver: LinearSolver, problem: &Problem) -> Self {
        let size = body_size(problem);
        Self {
            settings,
            solver,
            force_floor: 1e-10 * problem.model.material.elastic.young * size * size,
            timings: Timings::default(),
            iterations: 0,
            factorizations: 0,
        }
    }

    /// [`Equations::evaluate`], timed, failing on a non-finite residual.
    fn evaluate<M: Equations + ?Sized>(
        &mut self,
        m: &mut M,
        u: &[f64],
        extra: &[f64],
        old: &[[PlasticState; 4]],
        tangent: bool,
    ) -> Result<Evaluation, String> {
        let t0 = Instant::now();
        let e = m.evaluate(u, extra, old, tangent);
        self.timings.assembly += t0.elapsed().as_secs_f64();
        self.timings.evaluations += 1;
        let e = e?;
        if e.residual.iter().all(|r| r.is_finite()) {
            Ok(e)
        } else {
            Err("non-finite residual".into())
        }
    }

    /// The convergence test of step 1: residual below `residual_tol` of the
    /// force scale, and the last correction's energy below `energy_tol` of the
    /// first one's (`energy0` is `None` before the first correction).
    fn converged(
        &self,
        scale: f64,
        r: f64,
        energy0: Option<f64>,
        energy: f64,
        energy_floor: f64,
        stalled: bool,
    ) -> bool {
        let s = self.settings;
        let energy_ok =
            stalled || energy0.is_none_or(|e0| energy <= (s.energy_tol * e0).max(energy_floor));
        r <= s.residual_tol * scale.max(self.force_floor) && energy_ok
    }

    /// Steps 1–3 of the module docs from the predictor `(u, extra)`:
    /// corrections by Newton or L-BFGS ([`Corrector`]), each followed by the
    /// line search, until the convergence test holds.
    pub fn solve<M: Equations + ?Sized>(
        &mut self,
        m: &mut M,
        mut u: Vec<f64>,
        mut extra: Vec<f64>,
        old: &[[PlasticState; 4]],
    ) -> Result<Converged, String> {
        let s = self.settings;
        let mut corrector = Corrector::new(s, self.solver.has_factor());
        let mut eval = self.evaluate(m, &u, &extra, old, corrector.tangent_first())?;
        let mut residuals = Vec::new();
        let (mut energy0, mut energy) = (None::<f64>, f64::INFINITY);
        let (mut lu_fallbacks, mut factorizations) = (0, 0);
        let mut full_steps = true;
        let mut damping = Damping::new(s.damping);
        for it in 0..=s.max_iterations {
            let r = norm(&eval.residual);
            let stalled = residuals.last().is_some_and(|&last| r >= STALLED * last);
            residuals.push(r);
            let scale = m.force_scale(&eval);
            if self.converged(scale, r, energy0, energy, m.energy_floor(), stalled) {
                return Ok(Converged {
                    u,
                    extra,
                    eval,
                    residuals,
                    lu_fallbacks,
                    factorizations,
                });
            }
            if it == s.max_iterations {
                break;
            }
            self.iterations += 1;
            if corrector.refactor(self.solver.has_factor()) {
                let factorized = self.refactor(m, &u, &extra, old, &mut eval, &mut damping);
                lu_fallbacks += usize::from(factorized?);
                factorizations += 1;
            }
            let du = corrector.direction(&eval.residual, |b| self.solve_held(m, b))?;
            let s0 = dot(&du, &eval.residual);
            let tangent = corrector.tangents() && full_steps;
            let (alpha, next, r_full) =
                self.line_search(m, (&u, &extra), &du, (s0, r), old, tangent)?;
            full_steps = alpha == 1.0;
            damping.learn(r, r_full, &du);
            m.advance(&mut u, &mut extra, &du, alpha);
            energy = (alpha * s0).abs();
            energy0.get_or_insert(energy);
            corrector.learn(s, &du, alpha, &eval.residual, &next.residual);
            eval = next;
        }
        Err(format!(
            "{} iterations without convergence (residual {:.3e} N)",
            s.max_iterations,
            residuals.last().copied().unwrap_or(f64::NAN)
        ))
    }

    /// [`Equations::solve`] in place with the held factorisation, timed.
    fn solve_held<M: Equations + ?Sized>(
        &mut self,
        m: &mut M,
        b: &mut [f64],
    ) -> Result<(), String> {
        let t0 = Instant::now();
        let solved = m.solve(&mut self.solver, b);
        self.timings.solve += t0.elapsed().as_secs_f64();
        solved
    }

    /// Factorise the tangent at `(u, extra)` (evaluating it when `eval`
    /// lacks it) with the `damping` of step 2 in it, timed.
    fn refactor<M: Equations + ?Sized>(
        &mut self,
        m: &mut M,
        u: &[f64],
        extra: &[f64],
        old: &[[PlasticState; 4]],
        eval: &mut Evaluation,
        damping: &mut Damping,
    ) -> Result<bool, String> {
        if eval.matrix.is_none() {
            *eval = self.evaluate(m, u, extra, old, true)?;
        }
        if let Some(k) = eval.matrix.as_mut() {
            damping.apply(m.problem(), k);
            m.damping(damping.applied, &damping.diagonal);
        }
        let t0 = Instant::now();
        let used_lu = m.factorize(&mut self.solver, u, extra, eval);
        self.timings.factorization += t0.elapsed().as_secs_f64();
        self.factorizations += 1;
        used_lu
    }

    /// The backtracking line search of step 3 from `at = (u, extra)` along
    /// `du`, with `s0 = Δu·R(u)` and `r0 = ‖R(u)‖`; the full step's trial
    /// with the tangent when `tangent` holds, every other without.
    fn line_search<M: Equations + ?Sized>(
        &mut self,
        m: &mut M,
        at: (&[f64], &[f64]),
        du: &[f64],
        (s0, r0): (f64, f64),
        old: &[[PlasticState; 4]],
        tangent: bool,
    ) -> Result<(f64, Evaluation, f64), String> {
        let growth = self.settings.line_search_growth;
        let mut alpha = 1.0;
        let mut last_err = String::new();
        let mut r_full = f64::INFINITY;
        for ls in 0..=self.settings.line_search {
            let (mut trial, mut trial_extra) = (at.0.to_vec(), at.1.to_vec());
            m.advance(&mut trial, &mut trial_extra, du, alpha);
            match self.evaluate(m, &trial, &trial_extra, old, tangent && ls == 0) {
                Ok(e) => {
                    let s = dot(du, &e.residual);
                    if ls == 0 {
                        r_full = norm(&e.residual);
                    }
                    let rt = norm(&e.residual);
                    let bounded = growth == 0.0 || rt <= growth * r0;
                    let decreased = rt <= self.settings.residual_decrease * r0;
                    if (s.abs() <= 0.8 * s0.abs() && bounded)
                        || decreased
                        || ls == self.settings.line_search
                    {
                        return Ok((alpha, e, r_full));
                    }
                }
                Err(e) => last_err = e,
            }
            alpha *= 0.5;
        }
        Err(format!("line search failed: {last_err}"))
    }
}

/// The Levenberg–Marquardt damping of step 2: `μ` of the next
/// correction, which solves `(K + μ D) Δu = −R` with `D = diag K`.
struct Damping {
    mu: f64,
    /// The largest `μ`: the increment's first.
    max: f64,
    /// `μ` and `D` of the last factorised tangent (`μ = 0`: undamped).
    applied: f64,
    diagonal: Vec<f64>,
}

impl Damping {
    /// Below this `μ` is dropped: the correction is Newton's.
    const FLOOR: f64 = 1e-8;

    fn new(mu0: f64) -> Self {
        Self {
            mu: mu0,
            max: mu0,
            applied: 0.0,
            diagonal: Vec::new(),
        }
    }

    /// `K ← K + μ D` on the lower-triangle tangent `k` of `problem`.
    fn apply(&mut self, problem: &Problem, k: &mut [f64]) {
        self.applied = 0.0;
        if self.mu < Self::FLOOR {
            return;
        }
        self.applied = self.mu;
        self.diagonal.clear();
        for e in 0..problem.dofs.free() {
            let slot = problem.diagonal_slot(e);
            self.diagonal.push(k[slot]);
            k[slot] *= 1.0 + self.mu;
        }
    }

    /// After the correction `Δu` from `‖R‖ = r0`, whose full step gave
    /// `r1`: the gain `(r0² − r1²)/(r0² − ‖μ D Δu‖²)` of the actual over
    /// the predicted decrease (the damped system leaves `R + K Δu = −μ D
    /// Δu`) divides `μ` by 10 above 0.75 and multiplies it by 4 below 0.25
    /// (within `[RESTART, max]`).
    fn learn(&mut self, r0: f64, r1: f64, du: &[f64]) {
        if self.max == 0.0 {
            return;
        }
        let lin2: f64 = if self.applied > 0.0 {
            self.diagonal
                .iter()
                .zip(du)
                .map(|(d, x)| (self.applied * d * x).powi(2))
                .sum()
        } else {
            0.0
        };
        let predicted = r0 * r0 - lin2;
        // The damping holds the whole correction (`‖μ D Δu‖ ≈ ‖R‖`): the
        // model predicts no decrease, any actual one is a gain.
        let gain = if predicted > 1e-6 * r0 * r0 {
            (r0 * r0 - r1 * r1) / predicted
        } else if r1 < r0 {
            1.0
        } else {
            0.0
        };
        if gain > 0.75 {
            self.mu /= 10.0;
        } else if gain < 0.25 {
            self.mu = if self.mu < Self::FLOOR {
                self.max
            } else {
                (self.mu * 4.0).min(self.max)
            };
        }
    }
}

/// `(u, extra) += α Δx` for `Δx` on the `free + extra` unknowns.
pub(crate) fn advance(p: &Problem, (u, extra): (&mut [f64], &mut [f64]), dx: &[f64], alpha: f64) {
    let (du, dextra) = dx.split_at(p.dofs.free());
    p.dofs.add_scaled(u, du, alpha);
    for (x, d) in extra.iter_mut().zip(dextra) {
        *x += alpha * d;
    }
}

/// `y += a x`.
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The damping's `μ`: divided by 10 after a well-predicted step, back
    /// up by 4 (at most to the first `μ`, from off straight to it) after a
    /// poor one, kept in between; `μ D` on the diagonal only.
    #[test]
    fn damping_follows_the_gain_of_each_step() {
        let mut d = Damping::new(1e-2);
        let du = [1.0, -2.0];
        d.applied = 1e-2;
        d.diagonal = vec![1.0, 1.0];
        // Predicted: r0² − ‖μ D Δu‖² = 1 − 5e-4; actual 1 − 0.01: gain 0.99.
        d.learn(1.0, 0.1, &du);
        assert!((d.mu - 1e-3).abs() < 1e-18);
        // Gain 0.5: kept.
        d.applied = 1e-3;
        let r1 = (1.0f64 - 0.5 * (1.0 - 5e-6)).sqrt();
        d.learn(1.0, r1, &du);
        assert!((d.mu - 1e-3).abs() < 1e-18);
        // The residual grew: back up by 4, then capped at the first μ.
        d.learn(1.0, 1.5, &du);
        assert!((d.mu - 4e-3).abs() < 1e-18);
        d.learn(1.0, 1.5, &du);
        assert!((d.mu - 1e-2).abs() < 1e-18);
        // Off (below the floor) and a poor step: straight to the first μ.
        d.mu = 1e-9;
        d.learn(1.0, 1.5, &du);
        assert_eq!(d.mu, 1e-2);
        // Plain Newton (no damping set) never changes.
        let mut plain = Damping::new(0.0);
        plain.learn(1.0, 1.5, &du);
        assert_eq!(plain.mu, 0.0);
        // apply: K_ee (1 + μ) on the diagonal slots, nothing else.
        let (p, _) = crate::testing::free_box();
        let old = vec![[crate::return_map::PlasticState::default(); 4]; p.elements.len()];
        let u = vec![0.0; 3 * p.nodes.len()];
        let k = p.evaluate(&u, &old, true).unwrap().matrix.unwrap();
        let mut shifted = k.clone();
        let mut d = Damping::new(0.5);
        d.apply(&p, &mut shifted);
        for (slot, (a, b)) in k.iter().zip(&shifted).enumerate() {
            let diagonal = (0..p.dofs.free()).any(|e| p.diagonal_slot(e) == slot);
            let want = if diagonal { 1.5 * a } else { *a };
            assert_eq!(*b, want, "slot {slot}");
        }
        assert_eq!(d.diagonal.len(), p.dofs.free());
    }

    /// The convergence test: the energy test is waived after a stalled
    /// correction (one that left `‖R‖` above 0.9 of its value), and only
    /// once the force test holds; the force test is never waived.
    #[test]
    fn a_stalled_correction_waives_the_energy_test_but_not_the_force_test() {
        let settings = SolverSettings::default();
        let (p, _) = crate::testing::free_box();
        let newton = Newton::new(&settings, LinearSolver::new(&p).unwrap(), &p);
        let scale = 1.0e3 * newton.force_floor;
        let tol = settings.residual_tol * scale;
        // Force met, energy far above 1e-10 of the first correction's.
        let (e0, e) = (Some(1.0), 1e-3);
        assert!(!newton.converged(scale, 0.5 * tol, e0, e, 0.0, false));
        assert!(newton.converged(scale, 0.5 * tol, e0, e, 0.0, true));
        // Force not met: stalled or not, no convergence.
        assert!(!newton.converged(scale, 2.0 * tol, e0, e, 0.0, true));
        assert!(!newton.converged(scale, 2.0 * tol, e0, 0.0, 0.0, false));
        // Both met without a stall.
        assert!(newton.converged(scale, 0.5 * tol, e0, 1e-11, 0.0, false));
    }

    /// The box of [`crate::testing::free_box`] pressed 0.06 mm deep on every
    /// side (plastic, lead), each free displacement also held by a
    /// hardening spring `c u³` (`c` = 1e9 N/mm³): its tangent vanishes at
    /// `u = 0`, so Newton's first full step overshoots and the line search
    /// cuts. Each evaluation's `tangent` flag is recorded, and with `always`
    /// every evaluation builds the tangent.
    struct Recorded {
        problem: Problem,
        always: bool,
        flags: Vec<bool>,
    }

    impl Recorded {
        fn new(always: bool) -> Self {
            let (mut problem, _) = crate::testing::free_box();
            for plane in &mut problem.planes {
                plane.offset = 0.44;
            }
            Self {
                problem,
                always,
                flags: Vec::new(),
            }
        }
    }

    impl Equations for Recorded {
        fn problem(&self) -> &Problem {
            &self.problem
        }

        fn evaluate(
            &mut self,
            u: &[f64],
            _extra: &[f64],
            old: &[[PlasticState; 4]],
            tangent: bool,
        ) -> Result<Evaluation, String> {
            self.flags.push(tangent);
            let mut e = self
                .problem
                .evaluate(u, old, tangent || self.always)
                .map_err(|e| e.to_string())?;
            const C: f64 = 1e9;
            for (dof, ud) in u.iter().enumerate() {
                if let Some(eq) = self.problem.dofs.equation(dof) {
                    e.residual[eq] += C * ud.powi(3);
                    if let Some(values) = e.matrix.as_deref_mut() {
                        values[self.problem.diagonal_slot(eq)] += 3.0 * C * ud.powi(2);
                    }
                }
            }
            Ok(e)
        }
    }

    fn solve(m: &mut Recorded) -> Converged {
        let settings = SolverSettings {
            max_iterations: 40,
            ..SolverSettings::default()
        };
        let solver = LinearSolver::new(&m.problem).unwrap();
        let mut newton = Newton::new(&settings, solver, &m.problem);
        let u = vec![0.0; 3 * m.problem.nodes.len()];
        let old = vec![[PlasticState::default(); 4]; m.problem.elements.len()];
        newton.solve(m, u, Vec::new(), &old).unwrap()
    }

    /// Step 3: the cut trials are assembled without their tangent, and the
    /// iterates are bit for bit those of a Newton whose every evaluation
    /// builds it (the tangent of an iterate does not depend on which
    /// evaluation assembled it).
    #[test]
    fn line_search_trials_without_the_tangent_leave_the_iterates_unchanged() {
        let mut lean = Recorded::new(false);
        let mut full = Recorded::new(true);
        let (a, b) = (solve(&mut lean), solve(&mut full));
        assert_eq!(a.residuals, b.residuals);
        assert_eq!(a.u, b.u);
        let without = lean.flags.iter().filter(|t| !**t).count();
        assert!(
            without > 0,
            "no cut trial: the test does not reach step 3's cuts ({:?})",
            lean.flags
        );
        assert!(
            a.residuals.len() > 2,
            "{} residuals: not a nonlinear solve",
            a.residuals.len()
        );
        println!(
            "{} evaluations, {without} without the tangent, {} iterations",
            lean.flags.len(),
            a.residuals.len() - 1
        );
    }
}
