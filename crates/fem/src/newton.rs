//! Load stepping with Newton–Raphson: line search, adaptive increments,
//! convergence on residual and energy, cut-back and a clean failure.
//!
//! The load parameter `t` (for the unit cells `t = h/R`) sets the plane
//! offsets through a user closure; the solver follows `t` from 0 to `t_end`.
//!
//! # Convergence (both must hold)
//! * force: `‖R‖ ≤ tol_r · F`, `F = max(‖f_int‖, max plane reaction,
//!   f_floor)`, `f_floor = 1e-10 E L²` with `L` the size of the body: the
//!   out-of-balance force is at most `tol_r` of the reaction the curve
//!   reports (whose error it bounds);
//! * energy: `|α Δu·R|` of the last correction `≤ tol_e ·` that of the first
//!   correction of the increment.
//!
//! # Algorithm ([`solve_path`])
//! 1. Propose `t_{n+1} = min(t_n + Δt, t_end)` (and not beyond the next
//!    multiple of `landmark_spacing`), move the planes, predict
//!    `u = u_n + (Δt/Δt_prev)(u_n − u_{n−1})` (linear extrapolation), and
//!    continue each Gauss point's plastic flow along the previous increment
//!    (`flow_continuation`; [`crate::return_map`], "Flow continuation"),
//!    which makes the return second order on turning strain paths.
//! 2. Newton: assemble `R`, `K` at `u`; stop if converged; solve `K Δu = −R`
//!    by a sparse `LDLᵀ` factorisation (symbolic analysis once, identity
//!    ordering since [`Problem`] numbers the equations in a fill-reducing
//!    order; no pivoting, so it costs what Cholesky costs and also takes the
//!    indefinite tangents that high pressures give through the geometric
//!    stiffness; LU if a pivot is zero), in `f64` or, with
//!    `factor_precision = "single"`, in `f32` ([`FactorPrecision`]: the
//!    corrections are then inexact to ~1e-5, the converged state is not,
//!    since the test below is on the `f64` residual). The factorisation is reused
//!    (modified Newton) for the next correction when the last correction
//!    reduced `‖R‖` by at least the factor `reuse_ratio` (the tangent is then
//!    accurate: its change is of the order of the correction), and for the
//!    first correction of an increment when `reuse_first`; otherwise `K` is
//!    refactorised at `u`.
//!    With `quasi_newton = m > 0` the corrections are L-BFGS instead
//!    (Matthies & Strang 1979; Nocedal & Wright 2006, Alg. 7.4): the
//!    two-loop recursion over the last `m` secant pairs `(Δu, ΔR)` with
//!    `H₀ = K⁻¹` of the held factorisation, residual-only evaluations (no
//!    element tangents), and a refactorisation at the start of an increment
//!    (`refactor_each_increment`), when an iteration reduced `‖R‖` by less
//!    than `refactor_ratio`, or after `refactor_every` iterations.
//!    Line search: accept `α` when `|Δu·R(u + αΔu)| ≤ 0.8 |Δu·R(u)|`, else
//!    halve `α` (at most `line_search` times).
//! 3. On convergence commit `u`, the Gauss-point states and the step record;
//!    `Δt ← min(1.5 Δt, Δt_max)` if it took at most `easy_iterations`.
//! 4. On failure (too many iterations, a non-finite residual, an inverted
//!    element, a singular tangent) halve `Δt`, drop the factorisation and
//!    retry from step 1, factorising in `f64` until an increment converges
//!    (when `factor_precision = "single"`); below `Δt_min` stop, keeping
//!    every converged step, and report why.

use crate::assembly::{dot, norm, Evaluation, Problem};
use crate::contact::PlaneContact;
use crate::return_map::PlasticState;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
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
    /// At most this many factorisations also grows it (with reuse, cheap
    /// iterations are many and factorisations are the cost).
    pub easy_factorizations: usize,
    /// Relative force tolerance `tol_r`.
    pub residual_tol: f64,
    /// Relative energy tolerance `tol_e`.
    pub energy_tol: f64,
    /// Maximum halvings in the line search.
    pub line_search: usize,
    /// Reuse the factorisation for the next correction when the last one
    /// reduced `‖R‖` by at least this factor (0: full Newton).
    pub reuse_ratio: f64,
    /// Start each increment with the last factorisation of the previous one.
    pub reuse_first: bool,
    /// L-BFGS memory (secant pairs) on top of the last factorisation;
    /// 0: Newton.
    pub quasi_newton: usize,
    /// L-BFGS: factorise the tangent at the start of every increment.
    pub refactor_each_increment: bool,
    /// L-BFGS: refactorise when an iteration reduced `‖R‖` by less than
    /// this factor…
    pub refactor_ratio: f64,
    /// …or after this many iterations on one factorisation.
    pub refactor_every: usize,
    /// Increments end exactly on the multiples of this `t` spacing (0: no
    /// landmarks), so a curve read there needs no interpolation.
    pub landmark_spacing: f64,
    /// Degree of the predictor's extrapolation from the last converged
    /// states (0: the last state, 1: linear, 2: quadratic).
    pub predictor_order: usize,
    /// Largest incremental strain of one sub-step of the plastic update
    /// ([`crate::return_map`], "Sub-steps"); 0: one step per increment.
    pub substep_strain: f64,
    /// Continue each Gauss point's plastic flow along the previous increment
    /// before an increment (step 1; [`crate::return_map`], "Flow
    /// continuation"): second order instead of first on turning paths, for
    /// loading that does not reverse.
    pub flow_continuation: bool,
    /// Precision of the tangent's `LDLᵀ` factor ([`FactorPrecision`]).
    pub factor_precision: FactorPrecision,
}

/// The floating-point type the tangent is factorised in. The residual, the
/// tangent and the iterates stay `f64`; the factor only proposes
/// corrections, so its precision sets how fast Newton converges, never what
/// it converges to (the convergence test is on the `f64` residual).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FactorPrecision {
    /// `f64`: Newton converges quadratically to round-off.
    #[default]
    Double,
    /// `f32` (mixed precision): a factorisation costs about two thirds and a
    /// solve about half of the `f64` one (wider SIMD lanes, half the
    /// memory traffic). A solve is then exact to `~ε₃₂ κ(K)` (measured on
    /// the hydrostatic cell's tangents: median 1.5e-5, at most 1e-3), which
    /// turns Newton's last iterations from quadratic into linear with that
    /// ratio, far below what L-BFGS on a held factor gives up anyway. An
    /// increment that fails is retried in `f64` ([`solve_path`], step 4).
    Single,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            initial_step: 0.002,
            max_step: 0.02,
            min_step: 1e-6,
            max_iterations: 15,
            easy_iterations: 5,
            easy_factorizations: 0,
            residual_tol: 1e-6,
            energy_tol: 1e-10,
            line_search: 4,
            reuse_ratio: 0.0,
            reuse_first: false,
            predictor_order: 1,
            landmark_spacing: 0.0,
            quasi_newton: 0,
            refactor_each_increment: false,
            refactor_ratio: 0.9,
            refactor_every: 20,
            substep_strain: 0.0,
            flow_continuation: true,
            factor_precision: FactorPrecision::Double,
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

impl State {
    /// The undeformed state of `problem`: no displacement, virgin Gauss points.
    pub fn at_rest(problem: &Problem) -> Self {
        Self {
            u: vec![0.0; 3 * problem.nodes.len()],
            states: vec![[PlasticState::default(); 4]; problem.elements.len()],
        }
    }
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
    /// Factorizations that fell back from `LDLᵀ` to LU (a zero pivot).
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

impl PathOutcome {
    /// A path that could not start, for `reason`.
    pub(crate) fn not_started(state: State, reason: String) -> Self {
        Self {
            steps: Vec::new(),
            stop: Stop::Failed { t: 0.0, reason },
            state,
            total_iterations: 0,
            timings: Timings::default(),
        }
    }
}

/// The factorisation a [`LinearSolver`] holds.
enum Factor {
    None,
    /// The `LDLᵀ` factor is in `LinearSolver::l_values`.
    Ldlt,
    /// The `f32` `LDLᵀ` factor is in `LinearSolver::single.l_values`.
    LdltSingle,
    Lu(Box<Lu<usize, f64>>),
}

/// The buffers of an `f32` factorisation: the factor, the tangent's values
/// and the right-hand sides rounded to `f32`.
#[derive(Default)]
struct SingleBuffers {
    l_values: Vec<f32>,
    values: Vec<f32>,
    rhs: Vec<f32>,
}

/// Sparse `LDLᵀ` (no pivoting) with the symbolic analysis done once and the
/// numeric buffers reused, in the precision asked for ([`FactorPrecision`]);
/// if a single-precision factorisation fails, the double one, and LU of the
/// full matrix as the last fallback.
pub struct LinearSolver {
    symbolic: SymbolicCholesky<usize>,
    /// The precision [`Self::factorize`] tries first.
    pub precision: FactorPrecision,
    l_values: Vec<f64>,
    single: SingleBuffers,
    mem: MemBuffer,
    mem_par: Par,
    /// Right-hand sides the scratch holds room for.
    mem_cols: usize,
    factor: Factor,
}

impl LinearSolver {
    /// Symbolic analysis of the problem's pattern (lower triangle, already
    /// in a fill-reducing order).
    pub fn new(problem: &Problem) -> Result<Self, String> {
        // With the identity ordering faer's symbolic analysis reads the
        // upper triangle: give it the transposed pattern. The numeric
        // supernodal factorisation then reads the stored lower triangle
        // as it is, without a copy.
        let upper = transpose_pattern(problem.pattern());
        let symbolic = factorize_symbolic_cholesky(
            upper.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            },
        )
        .map_err(|e| format!("symbolic LDLT analysis failed: {e:?}"))?;
        let l_values = vec![0.0; symbolic.len_val()];
        Ok(Self {
            symbolic,
            precision: FactorPrecision::Double,
            l_values,
            single: SingleBuffers::default(),
            mem: MemBuffer::new(faer::dyn_stack::StackReq::EMPTY),
            mem_par: Par::Seq,
            mem_cols: 0,
            factor: Factor::None,
        })
    }

    /// Stored entries of the `LDLᵀ` factor.
    pub fn factor_len(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Whether a factorisation is held.
    pub fn has_factor(&self) -> bool {
        !matches!(self.factor, Factor::None)
    }

    /// Forget the factorisation.
    pub fn invalidate(&mut self) {
        self.factor = Factor::None;
    }

    /// Scratch for `par` and `cols` right-hand sides, reallocated when the
    /// parallelism changes or more columns are asked for.
    fn scratch(&mut self, par: Par, cols: usize) -> Result<(), String> {
        if self.mem_par != par || self.mem_cols < cols || self.mem.is_empty() {
            let cols = cols.max(self.mem_cols).max(1);
            // f64 needs the most: it also serves f32.
            let req = self
                .symbolic
                .factorize_numeric_ldlt_scratch::<f64>(par, Default::default())
                .or(self.symbolic.solve_in_place_scratch::<f64>(cols, par));
            self.mem =
                MemBuffer::try_new(req).map_err(|e| format!("factorisation workspace: {e:?}"))?;
            self.mem_par = par;
            self.mem_cols = cols;
        }
        Ok(())
    }

    /// Factorise `K` (lower-triangle `values` of the problem's pattern) in
    /// [`Self::precision`]; returns whether LU was needed.
    pub fn factorize(&mut self, problem: &Problem, values: &[f64]) -> Result<bool, String> {
        let par = faer::get_global_parallelism();
        self.scratch(par, 1)?;
        self.factor = Factor::None;
        if self.precision == FactorPrecision::Single && self.factorize_single(problem, values, par)
        {
            self.factor = Factor::LdltSingle;
            return Ok(false);
        }
        let k = SparseColMatRef::new(problem.pattern(), values);
        let ldlt = self.symbolic.factorize_numeric_ldlt::<f64>(
            &mut self.l_values,
            k,
            Side::Lower,
            LdltRegularization::default(),
            par,
            MemStack::new(&mut self.mem),
            Default::default(),
        );
        if ldlt.is_ok() {
            self.factor = Factor::Ldlt;
            return Ok(false);
        }
        let full = problem.full_matrix(values)?;
        let symbolic = SymbolicLu::try_new(full.symbolic())
            .map_err(|e| format!("symbolic LU failed: {e:?}"))?;
        let lu = Lu::try_new_with_symbolic(symbolic, full.as_ref())
            .map_err(|e| format!("tangent is singular (LDLT and LU failed: {e:?})"))?;
        self.factor = Factor::Lu(Box::new(lu));
        Ok(true)
    }

    /// The `f32` `LDLᵀ` of `values` into `self.single`; whether it succeeded
    /// with a finite factor.
    fn factorize_single(&mut self, problem: &Problem, values: &[f64], par: Par) -> bool {
        let single = &mut self.single;
        single.values.clear();
        single.values.extend(values.iter().map(|&v| v as f32));
        single.l_values.resize(self.symbolic.len_val(), 0.0);
        let k = SparseColMatRef::new(problem.pattern(), single.values.as_slice());
        self.symbolic
            .factorize_numeric_ldlt::<f32>(
                &mut single.l_values,
                k,
                Side::Lower,
                LdltRegularization::default(),
                par,
                MemStack::new(&mut self.mem),
                Default::default(),
            )
            .is_ok()
            && single.l_values.iter().all(|v| v.is_finite())
    }

    /// Solve `K x = b` in place with the held factorisation.
    pub fn solve(&mut self, b: &mut [f64]) -> Result<(), String> {
        self.solve_columns(b, 1)
    }

    /// Solve `K X = B` in place for the `cols` columns of `b` (column-major).
    pub fn solve_columns(&mut self, b: &mut [f64], cols: usize) -> Result<(), String> {
        let n = b.len() / cols.max(1);
        match &self.factor {
            Factor::None => Err("no factorisation to solve with".into()),
            Factor::Ldlt => {
                let par = self.mem_par;
                self.scratch(par, cols)?;
                LdltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(b, n, cols),
                    par,
                    MemStack::new(&mut self.mem),
                );
                Ok(())
            }
            Factor::LdltSingle => {
                let par = self.mem_par;
                self.scratch(par, cols)?;
                let x = &mut self.single.rhs;
                x.clear();
                x.extend(b.iter().map(|&v| v as f32));
                LdltRef::new(&self.symbolic, &self.single.l_values).solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(x, n, cols),
                    par,
                    MemStack::new(&mut self.mem),
                );
                for (b, x) in b.iter_mut().zip(x.iter()) {
                    *b = f64::from(*x);
                }
                Ok(())
            }
            Factor::Lu(lu) => {
                lu.solve_in_place(MatMut::from_column_major_slice_mut(b, n, cols));
                Ok(())
            }
        }
    }
}

/// The transposed pattern (rows sorted).
fn transpose_pattern(p: SymbolicSparseColMatRef<'_, usize>) -> SymbolicSparseColMat<usize> {
    let mut cols: Vec<Vec<usize>> = vec![Vec::new(); p.nrows()];
    for c in 0..p.ncols() {
        for &r in &p.row_idx()[p.col_ptr()[c]..p.col_ptr()[c + 1]] {
            cols[r].push(c);
        }
    }
    let mut col_ptr = vec![0];
    let mut row_idx = Vec::new();
    for c in cols {
        row_idx.extend(c);
        col_ptr.push(row_idx.len());
    }
    SymbolicSparseColMat::new_checked(p.ncols(), p.nrows(), col_ptr, None, row_idx)
}

/// Everything a Newton solve needs besides the problem.
struct Newton<'a> {
    settings: &'a SolverSettings,
    solver: LinearSolver,
    force_floor: f64,
    timings: Timings,
    iterations: usize,
    factorizations: usize,
}

/// A converged Newton solve.
struct Converged {
    u: Vec<f64>,
    eval: Evaluation,
    residuals: Vec<f64>,
    lu_fallbacks: usize,
    factorizations: usize,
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

    /// Whether line-search evaluations need the tangent (Newton may
    /// factorise at the next iterate; L-BFGS only at a refactorisation).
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

impl Newton<'_> {
    fn evaluate(
        &mut self,
        p: &Problem,
        u: &[f64],
        old: &[[PlasticState; 4]],
        tangent: bool,
    ) -> Result<Evaluation, String> {
        let t0 = Instant::now();
        let e = p.evaluate(u, old, tangent).map_err(|e| e.to_string());
        self.timings.assembly += t0.elapsed().as_secs_f64();
        self.timings.evaluations += 1;
        let e = e?;
        if e.residual.iter().all(|r| r.is_finite()) {
            Ok(e)
        } else {
            Err("non-finite residual".into())
        }
    }

    /// The convergence test of step 2: residual below `residual_tol` of the
    /// force scale, and the last correction's energy below `energy_tol` of the
    /// first one's (`energy0` is `None` before the first correction).
    fn converged(&self, eval: &Evaluation, r: f64, energy0: Option<f64>, energy: f64) -> bool {
        let s = self.settings;
        let energy_ok = energy0.is_none_or(|e0| energy <= s.energy_tol * e0);
        r <= s.residual_tol * self.force_scale(eval) && energy_ok
    }

    /// The force scale `F` of the convergence test (module docs).
    fn force_scale(&self, e: &Evaluation) -> f64 {
        e.planes
            .iter()
            .map(|c| c.reaction.abs())
            .fold(e.internal_norm.max(self.force_floor), f64::max)
    }

    /// Step 2 of the module docs from the predictor `u`: corrections by
    /// Newton or L-BFGS ([`Corrector`]), each followed by the line search,
    /// until the convergence test holds.
    fn solve(
        &mut self,
        p: &Problem,
        mut u: Vec<f64>,
        old: &[[PlasticState; 4]],
    ) -> Result<Converged, String> {
        let s = self.settings;
        let mut corrector = Corrector::new(s, self.solver.has_factor());
        let mut eval = self.evaluate(p, &u, old, corrector.tangent_first())?;
        let mut residuals = Vec::new();
        let (mut energy0, mut energy) = (None::<f64>, f64::INFINITY);
        let (mut lu_fallbacks, mut factorizations) = (0, 0);
        for it in 0..=s.max_iterations {
            let r = norm(&eval.residual);
            residuals.push(r);
            if self.converged(&eval, r, energy0, energy) {
                return Ok(Converged {
                    u,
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
                lu_fallbacks += usize::from(self.refactor(p, &u, old, &mut eval)?);
                factorizations += 1;
            }
            let du = corrector.direction(&eval.residual, |b| self.solve_held(b))?;
            let s0 = dot(&du, &eval.residual);
            let (alpha, next) = self.line_search(p, &u, &du, s0, old, corrector.tangents())?;
            p.dofs.add_scaled(&mut u, &du, alpha);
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

    /// `K x = b` in place with the held factorisation, timed.
    fn solve_held(&mut self, b: &mut [f64]) -> Result<(), String> {
        let t0 = Instant::now();
        let solved = self.solver.solve(b);
        self.timings.solve += t0.elapsed().as_secs_f64();
        solved
    }

    /// Factorise the tangent at `u` (evaluating it when `eval` lacks it).
    fn refactor(
        &mut self,
        p: &Problem,
        u: &[f64],
        old: &[[PlasticState; 4]],
        eval: &mut Evaluation,
    ) -> Result<bool, String> {
        if eval.matrix.is_none() {
            *eval = self.evaluate(p, u, old, true)?;
        }
        let t0 = Instant::now();
        let used_lu = self
            .solver
            .factorize(p, eval.matrix.as_deref().expect("tangent evaluated"));
        self.timings.factorization += t0.elapsed().as_secs_f64();
        self.factorizations += 1;
        used_lu
    }

    /// The backtracking line search of step 2.
    fn line_search(
        &mut self,
        p: &Problem,
        u: &[f64],
        du: &[f64],
        s0: f64,
        old: &[[PlasticState; 4]],
        tangent: bool,
    ) -> Result<(f64, Evaluation), String> {
        let mut alpha = 1.0;
        let mut last_err = String::new();
        for ls in 0..=self.settings.line_search {
            let mut trial = u.to_vec();
            p.dofs.add_scaled(&mut trial, du, alpha);
            match self.evaluate(p, &trial, old, tangent) {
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

/// `y += a x`.
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += a * x;
    }
}

/// What a path starts from: the body at rest, the linear solver with its
/// symbolic analysis, and the force floor `f_floor = 1e-10 E L²` of the
/// convergence test (module docs); the outcome to return when the analysis
/// fails.
pub(crate) fn path_start(
    problem: &Problem,
) -> Result<(State, LinearSolver, f64), Box<PathOutcome>> {
    let size = body_size(problem);
    let state = State::at_rest(problem);
    match LinearSolver::new(problem) {
        Ok(solver) => Ok((
            state,
            solver,
            1e-10 * problem.model.material.elastic.young * size * size,
        )),
        Err(reason) => Err(Box::new(PathOutcome::not_started(state, reason))),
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
        factorizations: 0,
    };
    let mut steps = Vec::new();
    let mut control = StepControl::new(settings, t_end);
    let mut history: Vec<(f64, Vec<f64>)> = Vec::new();
    let stop = loop {
        let Some(t_next) = control.propose() else {
            break Stop::Completed;
        };
        let t = control.t;
        let step = t_next - t;
        set_offsets(problem, &offsets(t_next));
        newton.solver.precision = attempt_precision(settings, control.cutbacks);
        let predictor = extrapolate(&history, &state.u, t, t_next, settings.predictor_order);
        let ratio = history.last().map(|(t_prev, _)| (t - t_prev) / step);
        let start = starting_states(problem, &state.states, settings, ratio);
        match start.and_then(|start| newton.solve(problem, predictor, &start)) {
            Ok(c) => {
                let factorizations = c.factorizations;
                let record = StepRecord {
                    t: t_next,
                    iterations: c.residuals.len() - 1,
                    residuals: c.residuals,
                    cutbacks: control.cutbacks,
                    lu_fallbacks: c.lu_fallbacks,
                    max_eps_p: c.eval.max_eps_p(),
                    planes: c.eval.planes,
                    volume: c.eval.volume,
                };
                history.push((t, std::mem::replace(&mut state.u, c.u)));
                if history.len() > 2 {
                    history.remove(0);
                }
                state.states = c.eval.states;
                observer(&record, problem, &state);
                control.accept(
                    t_next,
                    record.iterations <= settings.easy_iterations
                        || factorizations <= settings.easy_factorizations,
                );
                steps.push(record);
            }
            Err(reason) => {
                newton.solver.invalidate();
                if let Err(stop) = control.reject(t_next, &reason) {
                    set_offsets(problem, &offsets(t));
                    break stop;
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
        timings: Timings {
            factorizations: newton.factorizations,
            ..newton.timings
        },
    }
}

/// Steps 1, 3 and 4's control of the increments, shared with
/// [`crate::free_sphere::solve_path`]: the load level of the next attempt,
/// `Δt ← min(1.5 Δt, Δt_max)` after an easy increment, halving after a
/// failed attempt and the stop below `Δt_min`.
pub(crate) struct StepControl<'s> {
    settings: &'s SolverSettings,
    t_end: f64,
    /// The last converged load level.
    pub t: f64,
    dt: f64,
    /// Failed attempts at the current increment so far.
    pub cutbacks: usize,
}

impl<'s> StepControl<'s> {
    pub fn new(settings: &'s SolverSettings, t_end: f64) -> Self {
        Self {
            settings,
            t_end,
            t: 0.0,
            dt: settings.initial_step,
            cutbacks: 0,
        }
    }

    /// `t_{n+1} = min(t_n + Δt, t_end)`, and not beyond the next multiple of
    /// `landmark_spacing`; `None` once `t_end` is reached.
    pub fn propose(&self) -> Option<f64> {
        if self.t >= self.t_end * (1.0 - 1e-12) {
            return None;
        }
        let mut t_next = (self.t + self.dt).min(self.t_end);
        let s = self.settings.landmark_spacing;
        if s > 0.0 {
            t_next = t_next.min(((self.t / s + 1e-9).floor() + 1.0) * s);
        }
        Some(t_next)
    }

    /// The increment to `t_next` converged; it was `easy` when it took few
    /// iterations (or factorisations).
    pub fn accept(&mut self, t_next: f64, easy: bool) {
        if easy {
            self.dt = (1.5 * self.dt).min(self.settings.max_step);
        }
        (self.t, self.cutbacks) = (t_next, 0);
    }

    /// The attempt at `t_next` failed for `reason`: halve the increment, or
    /// the failure to report once it would fall below `min_step`.
    pub fn reject(&mut self, t_next: f64, reason: &str) -> Result<(), Stop> {
        self.dt = 0.5 * (t_next - self.t);
        self.cutbacks += 1;
        if self.dt < self.settings.min_step {
            return Err(Stop::Failed {
                t: self.t,
                reason: format!(
                    "increment {:.3e} below min_step {:.3e} at t = {t_next:.6}; last failure: {reason}",
                    self.dt, self.settings.min_step
                ),
            });
        }
        Ok(())
    }
}

/// The factor precision of an attempt at an increment: the settings' on the
/// first attempt, `f64` on every retry after a cut-back (step 4), so that
/// an increment `f32` corrections fail to converge is retried, halved, as
/// with `f64` throughout.
pub(crate) fn attempt_precision(settings: &SolverSettings, cutbacks: usize) -> FactorPrecision {
    if cutbacks == 0 {
        settings.factor_precision
    } else {
        FactorPrecision::Double
    }
}

/// Step 1's flow continuation: the Gauss-point states an increment starts
/// from, given `ratio = Δtₙ/Δtₙ₊₁` of the previous increment to this one
/// (`None` for the first): [`Problem::continued_states`] by
/// `c = 1/(r (r + 2))` ([`crate::return_map`], "Flow continuation").
pub(crate) fn starting_states<'a>(
    problem: &Problem,
    states: &'a [[PlasticState; 4]],
    settings: &SolverSettings,
    ratio: Option<f64>,
) -> Result<Cow<'a, [[PlasticState; 4]]>, String> {
    match ratio {
        Some(r) if settings.flow_continuation => problem
            .continued_states(states, 1.0 / (r * (r + 2.0)))
            .map(Cow::Owned)
            .map_err(|e| format!("flow continuation: {e}")),
        _ => Ok(Cow::Borrowed(states)),
    }
}

/// Step 1: the Lagrange polynomial through the last converged states
/// (`history`, oldest first, then `(t, u)`), of degree at most `order`,
/// evaluated at `t_next`.
fn extrapolate(
    history: &[(f64, Vec<f64>)],
    u: &[f64],
    t: f64,
    t_next: f64,
    order: usize,
) -> Vec<f64> {
    let k = order.min(history.len());
    let pts: Vec<(f64, &[f64])> = history[history.len() - k..]
        .iter()
        .map(|(t, u)| (*t, u.as_slice()))
        .chain(std::iter::once((t, u)))
        .collect();
    let weights: Vec<f64> = (0..pts.len())
        .map(|i| {
            (0..pts.len())
                .filter(|&j| j != i)
                .map(|j| (t_next - pts[j].0) / (pts[i].0 - pts[j].0))
                .product()
        })
        .collect();
    (0..u.len())
        .map(|g| pts.iter().zip(&weights).map(|((_, v), w)| w * v[g]).sum())
        .collect()
}

fn set_offsets(problem: &mut Problem, offsets: &[f64]) {
    for (plane, &d) in problem.planes.iter_mut().zip(offsets) {
        plane.offset = d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> SolverSettings {
        SolverSettings {
            initial_step: 0.02,
            max_step: 0.04,
            min_step: 0.004,
            landmark_spacing: 0.05,
            ..SolverSettings::default()
        }
    }

    #[test]
    fn increments_stop_at_landmarks_and_the_end() {
        let s = settings();
        let mut c = StepControl::new(&s, 0.12);
        let mut levels = Vec::new();
        while let Some(t) = c.propose() {
            levels.push(t);
            c.accept(t, true);
        }
        // 0.02, then 0.03 (1.5×) to the landmark 0.05, then 0.04 (capped)
        // to 0.09, then the end.
        let want = [0.02, 0.05, 0.09, 0.10, 0.12];
        assert_eq!(levels.len(), want.len(), "{levels:?}");
        for (a, b) in levels.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{levels:?}");
        }
    }

    #[test]
    fn a_failed_attempt_halves_and_fails_below_min_step() {
        let s = settings();
        let mut c = StepControl::new(&s, 1.0);
        let t = c.propose().unwrap();
        assert!(c.reject(t, "diverged").is_ok());
        assert_eq!((c.propose(), c.cutbacks), (Some(0.01), 1));
        assert!(c.reject(0.01, "diverged").is_ok());
        match c.reject(0.005, "diverged again") {
            Err(Stop::Failed { t, reason }) => {
                assert_eq!(t, 0.0);
                assert!(
                    reason.contains("below min_step") && reason.contains("diverged again"),
                    "{reason}"
                );
            }
            other => panic!("{other:?}"),
        }
        c.accept(0.0025, false);
        assert_eq!(c.cutbacks, 0, "a converged increment resets the count");
    }
}
