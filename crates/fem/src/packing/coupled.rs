//! The linear solves of a packing's tangent: GMRES on the coupled tangent,
//! preconditioned by a sparse factor (of the whole unshifted tangent, or of
//! its sphere-diagonal part) and a coarse space of sphere translations.
//!
//! # What the preconditioner factorises
//! The tangent is `K = K_D + K_X (+ S)`: `K_D` holds every sphere's
//! elements, walls and the self-blocks of its contact faces (block
//! diagonal, one block per sphere, the pattern of the elements), `K_X` the
//! couplings of two contacting faces of different spheres, `S` the
//! translation shift below (dense on each sphere, rank 3N).
//! [`Preconditioner`] chooses `B`:
//! - [`Preconditioner::Coupled`] (the default): `B = (K_D + K_X)⁻¹`, one
//!   sparse `LDLᵀ` of the whole unshifted tangent in a fill-reducing (AMD)
//!   ordering, analysed again whenever the contact set changes the pattern.
//!   GMRES only has the rank-3N shift left: 3–5 iterations a solve with an
//!   `f32` factor. On the 15-sphere coarse packing (67 050 equations) the
//!   whole run stayed below 1 GB.
//! - [`Preconditioner::Blocks`]: `B = K_D⁻¹`, N independent blocks on a
//!   constant pattern. The contact couplings are left to GMRES, which
//!   copes while the patches are small and fails once they are not: on the
//!   15-sphere packing at ρ ≈ 0.51 (about 700 active slave points) GMRES
//!   stopped at its 600 iterations with a relative residual of 0.1, the
//!   Newton corrections were wrong by as much, and the run stalled; from
//!   the same checkpoint the coupled factor went on.
//!
//! # Translation shift
//! A sphere that its contacts barely hold (a loose random packing, where
//! contacts rest on a few slave points) has a nearly singular translation:
//! a residual of the penalty's size (1 N against wall forces of 0.05 N,
//! 15 spheres at ρ 0.444) gave Newton corrections of up to 2 R̄ in one
//! iteration, and the spheres jumped through their neighbours' contact
//! zones. The tangent may therefore carry `S = μ Z M⁻² Zᵀ` (`M = ZᵀZ`, the
//! equation counts of the coarse columns): a rigid translation `t` of a
//! sphere meets the force `μ t`, a displacement of zero mean over every
//! sphere nothing. With `μ = ‖R‖ / ℓ` (the model's choice,
//! [`super::PackingSettings::trust_length`]) and the translation part of
//! `K` positive semidefinite, no correction translates a sphere by more
//! than `ℓ`: a trust region on the translations whose radius does not
//! shrink, while the shift itself vanishes with the residual, so that
//! Newton's convergence stays quadratic near the solution (the
//! Levenberg–Marquardt choice `μ ∝ ‖R‖`, Yamashita & Fukushima 2001) and
//! the converged state is the unshifted equilibrium. `S` is in `E` (`E =
//! ZᵀKZ + μ I`) and `KZ` exactly; `B` stays the factor of the unshifted tangent.
//!
//! # Newton's damping
//! With Newton's Levenberg–Marquardt damping ([`crate::solve::newton`],
//! step 2) the values arrive as `K_D + μ D` (`D` the tangent's diagonal).
//! `μ D` resists every mode, the rigid translation of a sphere too, whose
//! stiffness is only its contacts' (nothing for a sphere that has none):
//! with `μ D` alone the loose 15-sphere start took 24–27 iterations per
//! increment and stalled with residuals of 1e-9 to 5e-6 N, the
//! translations of the barely held spheres damped to nothing. The operator
//! therefore carries `μ D_⊥ = μ (D − D Z (ZᵀDZ)⁻¹ ZᵀD)` ([`CoupledSolver::set_damping`]),
//! the damping of the deformations alone (`D_⊥ Z = 0`): the rank-3N term
//! is applied beside the stored values, and `KZ` and `E` are those of the
//! undamped tangent. `B` factorises `K_D + μ D + K_X`, which only
//! preconditions.
//!
//! # Reuse of the factor
//! `B` only preconditions: GMRES solves with the current tangent `K`
//! whatever `B` is, so a factor of an earlier iterate of the same attempt
//! leaves the Newton correction as it is (to GMRES's tolerance) and only
//! costs GMRES iterations. [`CoupledSolver::reuse`] keeps the held
//! factor for the next correction while the last solve with it took at
//! most a threshold of iterations ([`FactorReuse`]: by default the
//! factor's entries per equation over 40, the iterations a factorisation
//! is worth); a slower solve (the tangent has moved away
//! from the factor's: plastic zones or contact patches grew) factorises
//! afresh. `KZ`, `E` and the operator are always the current tangent's.
//! Each attempt at an increment starts with its own factor
//! ([`CoupledSolver::forget_analysis`]), so a resumed run repeats the
//! uninterrupted one.
//!
//! # Algorithm
//! 1. Factorise ([`CoupledSolver::factorize`]): `K_D` or `K_D + K_X`
//!    ([`coupled_lower`]; a new symbolic analysis when its pattern is not
//!    the last one) by `LDLᵀ`, unless the held factor is reused; `KZ`
//!    (n × 3N) from the stored values of `K_D`, the cross blocks and `S`;
//!    `E = ZᵀKZ` and its pseudo-inverse (eigenvalues below 1e-12 of the largest
//!    dropped).
//! 2. Solve ([`CoupledSolver::solve`]): GMRES on `K x = b` from `x = 0`,
//!    `K x = K_D x + K_X x + S x` (the stored lower triangle, each cross
//!    block and its transpose, the shift; with the damping, its
//!    translations' part taken out), to `‖b − K x‖ ≤ tol ‖b‖` (`tol` the
//!    forcing term of an inexact Newton, [`CoupledSolver::forcing`]); each application
//!    of `M⁻¹ r`: `c = E⁺Zᵀr`, `y = B (r − KZ c)`,
//!    `M⁻¹r = y − Z E⁺ (KZ)ᵀy + Z c`.

use crate::assembly::Problem;
use crate::solve::krylov::gmres;
use crate::solve::linear::{FactorPrecision, LinearSolver};
use faer::sparse::{SymbolicSparseColMat, SymbolicSparseColMatRef};
use nalgebra::{DMatrix, DVector, SMatrix};
use serde::{Deserialize, Serialize};

/// What `B` of the preconditioner factorises (module docs,
/// "Preconditioner").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preconditioner {
    /// `K_D`: one block per sphere, the constant pattern of the elements.
    Blocks,
    /// `K_D + K_X`: the whole unshifted tangent, with a fill-reducing
    /// ordering computed whenever the contact couplings change the
    /// pattern. GMRES then only has the translation shift left to solve.
    #[default]
    Coupled,
}

/// The factor of `K_D + K_X` ([`Preconditioner::Coupled`]) and the pattern
/// it was analysed for.
struct CoupledFactor {
    pattern: SymbolicSparseColMat<usize>,
    solver: LinearSolver,
}

/// How far the held pattern of the coupled factor may outgrow the current
/// one (stored entries) before it is analysed afresh: within an attempt at
/// an increment (the model forgets the analysis at each predictor,
/// [`CoupledSolver::forget_analysis`]) the union of the patterns seen is
/// analysed and reused while the active set changes at the patches' edges.
const UNION_GROWTH: f64 = 1.25;

/// `values` on `pattern` placed on the larger pattern `into` (zeros
/// elsewhere), or `None` when `into` does not hold every entry of
/// `pattern`. Both lower triangles with sorted rows.
fn embed(
    into: SymbolicSparseColMatRef<'_, usize>,
    pattern: SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
) -> Option<Vec<f64>> {
    if into.ncols() != pattern.ncols() {
        return None;
    }
    let mut out = vec![0.0; into.row_idx().len()];
    for c in 0..pattern.ncols() {
        let (a0, a1) = (into.col_ptr()[c], into.col_ptr()[c + 1]);
        let mut k = a0;
        let range = pattern.col_ptr()[c]..pattern.col_ptr()[c + 1];
        for (&r, &v) in pattern.row_idx()[range.clone()].iter().zip(&values[range]) {
            while k < a1 && into.row_idx()[k] < r {
                k += 1;
            }
            if k == a1 || into.row_idx()[k] != r {
                return None;
            }
            out[k] = v;
        }
    }
    Some(out)
}

/// The coupled tangent's `values` on `pattern`, placed for the factor:
/// on the `held` pattern when it holds `pattern` (no new analysis);
/// else on the union of both, unless that has grown past `UNION_GROWTH`
/// of `pattern`; else on `pattern` itself. Returns the values and the
/// pattern to analyse, if any.
fn placed(
    held: Option<SymbolicSparseColMatRef<'_, usize>>,
    pattern: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
) -> (Vec<f64>, Option<SymbolicSparseColMat<usize>>) {
    let Some(held) = held else {
        return (values, Some(pattern));
    };
    if let Some(v) = embed(held, pattern.as_ref(), &values) {
        return (v, None);
    }
    let u = union(held, pattern.as_ref());
    if u.row_idx().len() as f64 > UNION_GROWTH * pattern.row_idx().len() as f64 {
        return (values, Some(pattern));
    }
    let v = embed(u.as_ref(), pattern.as_ref(), &values).expect("the union holds the pattern");
    (v, Some(u))
}

/// The union of two patterns of the same size (rows sorted).
fn union(
    a: SymbolicSparseColMatRef<'_, usize>,
    b: SymbolicSparseColMatRef<'_, usize>,
) -> SymbolicSparseColMat<usize> {
    let n = a.ncols();
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0);
    let mut rows = Vec::with_capacity(a.row_idx().len().max(b.row_idx().len()));
    for c in 0..n {
        let ra = &a.row_idx()[a.col_ptr()[c]..a.col_ptr()[c + 1]];
        let rb = &b.row_idx()[b.col_ptr()[c]..b.col_ptr()[c + 1]];
        let (mut i, mut j) = (0, 0);
        while i < ra.len() || j < rb.len() {
            let r = match (ra.get(i), rb.get(j)) {
                (Some(&x), Some(&y)) if x == y => {
                    i += 1;
                    j += 1;
                    x
                }
                (Some(&x), Some(&y)) if x < y => {
                    i += 1;
                    x
                }
                (Some(_), Some(&y)) => {
                    j += 1;
                    y
                }
                (Some(&x), None) => {
                    i += 1;
                    x
                }
                (None, Some(&y)) => {
                    j += 1;
                    y
                }
                (None, None) => unreachable!("loop condition"),
            };
            rows.push(r);
        }
        col_ptr.push(rows.len());
    }
    SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows)
}

/// The lower triangle of `K_D + K_X`: the stored `values` of `K_D` on the
/// problem's pattern with every cross block's entries added (`k` at
/// (slave, master) lands at (max, min) of the two equations).
fn coupled_lower(
    problem: &Problem,
    values: &[f64],
    cross: &[CrossBlock],
) -> (SymbolicSparseColMat<usize>, Vec<f64>) {
    let pat = problem.pattern();
    let n = pat.ncols();
    let mut extra: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for b in cross {
        for (a, ea) in b.slave.iter().enumerate() {
            let Some(ea) = *ea else { continue };
            for (m, em) in b.master.iter().enumerate() {
                if let Some(em) = *em {
                    extra[ea.min(em)].push((ea.max(em), b.k[(a, m)]));
                }
            }
        }
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0);
    let mut rows = Vec::with_capacity(values.len());
    let mut vals = Vec::with_capacity(values.len());
    for (c, ex) in extra.iter_mut().enumerate() {
        ex.sort_by_key(|&(r, _)| r);
        let range = pat.col_ptr()[c]..pat.col_ptr()[c + 1];
        let own = pat.row_idx()[range.clone()]
            .iter()
            .copied()
            .zip(values[range].iter().copied());
        let mut own = own.peekable();
        let mut ex = ex.iter().copied().peekable();
        loop {
            let next = match (own.peek(), ex.peek()) {
                (Some(&(ro, _)), Some(&(re, _))) if ro <= re => own.next(),
                (Some(_), None) => own.next(),
                (_, Some(_)) => ex.next(),
                (None, None) => break,
            };
            let (r, v) = next.expect("peeked");
            if rows.len() > col_ptr[c] && rows.last() == Some(&r) {
                *vals.last_mut().expect("a value per row") += v;
            } else {
                rows.push(r);
                vals.push(v);
            }
        }
        col_ptr.push(rows.len());
    }
    (
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows),
        vals,
    )
}

/// The coupling of a slave face and a master face of different spheres:
/// `K_X` holds `k` at (slave, master) and `kᵀ` at (master, slave).
#[derive(Debug, Clone)]
pub struct CrossBlock {
    pub slave: [Option<usize>; 18],
    pub master: [Option<usize>; 18],
    /// Rows on the slave face's DOFs, columns on the master's, N/mm.
    pub k: SMatrix<f64, 18, 18>,
}

/// The loosest relative linear residual a Newton correction is taken with
/// when GMRES runs out of iterations short of its tolerance: an inexact
/// Newton step with a forcing term below 1 still descends (Eisenstat &
/// Walker 1996); 0.1 is the forcing term's own default. (The 15-sphere
/// packing once stopped at 1.19e-2 against a tolerance of 1e-2 after 600
/// iterations.)
pub const LOOSEST_FORCING: f64 = 0.1;

/// When the held factor `B` serves the next Newton correction too (module
/// docs, "Reuse of the factor"): while the last solve with it took at most
/// a threshold of GMRES iterations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FactorReuse {
    /// Factorise at every correction.
    Off,
    /// The threshold is this many iterations.
    Below(usize),
    /// The threshold is the factor's stored entries per equation over
    /// [`AUTO_FILL_PER_ITERATION`].
    #[default]
    Auto,
}

impl FactorReuse {
    /// The threshold for a factor of `entries` stored entries of an
    /// `equations`-equation tangent.
    pub fn threshold(self, entries: usize, equations: usize) -> usize {
        match self {
            Self::Off => 0,
            Self::Below(k) => k,
            Self::Auto => entries / equations.max(1) / AUTO_FILL_PER_ITERATION,
        }
    }
}

impl std::fmt::Display for FactorReuse {
    /// As [`FactorReuse::from_str`] reads it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Off => write!(f, "off"),
            Self::Below(k) => write!(f, "{k}"),
            Self::Auto => write!(f, "auto"),
        }
    }
}

impl std::str::FromStr for FactorReuse {
    type Err = String;
    /// `off`, `auto` or a threshold (`0` is `off`).
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "off" => Ok(Self::Off),
            "auto" => Ok(Self::Auto),
            _ => match s.parse::<usize>() {
                Ok(0) => Ok(Self::Off),
                Ok(k) => Ok(Self::Below(k)),
                Err(_) => Err(format!(
                    "{s:?} is not off, auto or a number of GMRES iterations"
                )),
            },
        }
    }
}

/// [`FactorReuse::Auto`]: one GMRES iteration per this many stored factor
/// entries per equation. A factorisation costs as much as `fill / 24`
/// GMRES iterations on the 15-sphere packing at ρ 0.94 (8 s against
/// 0.17 s, fill 1150 entries per equation), and reuse pays while the extra
/// iterations stay below that; 40 keeps a margin. At the packing's start
/// (a factorisation of 0.62 s against 0.059 s an iteration) the threshold
/// is then single-digit, and the factor is rarely kept.
pub const AUTO_FILL_PER_ITERATION: usize = 40;

/// A reused factor's solve may take this many times the threshold of
/// [`FactorReuse`] in GMRES iterations before the factor is renewed within
/// the solve (module docs, "Reuse of the factor").
pub const STALE_LIMIT: usize = 2;

/// GMRES on the coupled tangent with the preconditioner of the module docs.
pub struct CoupledSolver {
    /// `3s + k` of every equation (sphere, component).
    owner: Vec<usize>,
    coarse: usize,
    /// `K_X` of the last tangent evaluation.
    pub cross: Vec<CrossBlock>,
    /// `K_D` as factorised.
    values: Vec<f64>,
    /// `KZ`, row-major n × 3N.
    kz: Vec<f64>,
    /// Pseudo-inverse of `E`.
    e_plus: DMatrix<f64>,
    /// Relative tolerance of a solve:
    /// `clamp(max(forcing · ‖b‖/F, floor · F/‖b‖), tol_min, tol_max)` with
    /// `F` the force scale of the residual `b` belongs to
    /// ([`Self::force_scale`]): an inexact Newton's forcing term (Eisenstat
    /// & Walker 1996), loose while the residual is large and tighter as it
    /// falls, but never asking for a linear residual below `floor · F`
    /// (100 times below Newton's force tolerance, 1e-6 F), which the
    /// conditioning of a packing with unheld directions cannot give.
    pub forcing: f64,
    pub floor: f64,
    pub tol_min: f64,
    pub tol_max: f64,
    /// The force scale of the residual being solved for, N.
    pub force_scale: f64,
    pub restart: usize,
    pub max_iterations: usize,
    /// The precision of the block factor: it only preconditions, so `f32`
    /// ([`FactorPrecision::Single`]) costs GMRES no accuracy.
    pub precision: FactorPrecision,
    /// GMRES iterations and solves so far.
    pub iterations: usize,
    pub solves: usize,
    /// `μ` of the translation shift `S` of the next factorisation, N/mm
    /// (module docs, "Translation shift"; 0: none).
    pub pending_shift: f64,
    /// What `B` factorises.
    pub preconditioner: Preconditioner,
    /// The factor of `K_D + K_X` when [`Preconditioner::Coupled`].
    coupled: Option<CoupledFactor>,
    /// Symbolic analyses of the coupled pattern so far.
    pub analyses: usize,
    /// The most entries a factor held so far (`K_D`'s or `K_D + K_X`'s).
    pub largest_factor: usize,
    /// When the held factor `B` serves the next correction too.
    pub reuse: FactorReuse,
    /// Stored entries of the held factor.
    held_entries: usize,
    /// Corrections that kept the held factor instead of factorising.
    pub reuses: usize,
    /// Solves whose reused factor was too slow and was factorised afresh
    /// within the solve.
    pub refreshes: usize,
    /// Seconds of those factorisations (within the solver's solve time).
    pub refresh_seconds: f64,
    /// GMRES iterations of the last solve with the held factor, `None`
    /// while no factor of this attempt is held.
    last_iterations: Option<usize>,
    /// Whether the held factor is one of an earlier tangent.
    stale: bool,
    /// `μ` of the factorised tangent.
    shift: f64,
    /// `m_c`: equations of each coarse column (sphere, component).
    counts: Vec<f64>,
    /// Newton's damping `μ D` in the held values ([`Self::set_damping`]):
    /// `μ`, `D` per equation and `Σ D` per coarse column.
    damping: f64,
    damped: Vec<f64>,
    damped_sums: Vec<f64>,
}

impl CoupledSolver {
    /// The solver for `problem`, whose equation `e` belongs to sphere and
    /// component `owner[e] = 3s + k` of `spheres` spheres.
    pub fn new(owner: Vec<usize>, spheres: usize) -> Self {
        let mut counts = vec![0.0; 3 * spheres];
        for &o in &owner {
            counts[o] += 1.0;
        }
        Self {
            owner,
            coarse: 3 * spheres,
            cross: Vec::new(),
            values: Vec::new(),
            kz: Vec::new(),
            e_plus: DMatrix::zeros(0, 0),
            forcing: 0.1,
            floor: 1e-8,
            tol_min: 1e-12,
            tol_max: 1e-2,
            force_scale: 0.0,
            restart: 60,
            max_iterations: 600,
            precision: FactorPrecision::Single,
            iterations: 0,
            solves: 0,
            pending_shift: 0.0,
            preconditioner: Preconditioner::default(),
            coupled: None,
            analyses: 0,
            largest_factor: 0,
            reuse: FactorReuse::default(),
            held_entries: 0,
            reuses: 0,
            refreshes: 0,
            refresh_seconds: 0.0,
            last_iterations: None,
            stale: false,
            shift: 0.0,
            counts,
            damping: 0.0,
            damped: Vec::new(),
            damped_sums: Vec::new(),
        }
    }

    /// Drop the held factor and analysis of the coupled tangent: the next
    /// factorisation analyses its own pattern and factorises, whatever
    /// [`Self::reuse`] says.
    pub fn forget_analysis(&mut self) {
        self.coupled = None;
        self.last_iterations = None;
    }

    /// Whether the next [`Self::factorize`] keeps the held factor: one is
    /// held for this attempt and its last solve took at most the
    /// threshold of [`Self::reuse`] in GMRES iterations.
    fn keep(&self) -> bool {
        let threshold = self.threshold();
        threshold > 0 && self.last_iterations.is_some_and(|k| k <= threshold)
    }

    /// The threshold of [`Self::reuse`] for the held factor.
    fn threshold(&self) -> usize {
        self.reuse.threshold(self.held_entries, self.owner.len())
    }

    /// `μ` of the factorised tangent's translation shift, N/mm.
    pub fn shift(&self) -> f64 {
        self.shift
    }

    /// `S x = μ Z M⁻² Zᵀ x` (module docs, "Translation shift"): on a rigid
    /// translation `t` of a sphere the force `μ t` spread evenly over its
    /// equations, nothing on a displacement whose mean over every sphere is
    /// zero.
    pub fn shift_times(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        if self.shift == 0.0 {
            return y;
        }
        let zx = self.restrict(x);
        for (yi, &o) in y.iter_mut().zip(&self.owner) {
            *yi = self.shift * zx[o] / (self.counts[o] * self.counts[o]);
        }
        y
    }

    /// Step 1 for the sphere-diagonal values `values` of `problem` and the
    /// held [`Self::cross`] (`B` kept instead when [`Self::reuse`]
    /// allows); whether the factorisation needed LU.
    pub fn factorize(
        &mut self,
        problem: &Problem,
        solver: &mut LinearSolver,
        values: &[f64],
    ) -> Result<bool, String> {
        let held = match self.preconditioner {
            Preconditioner::Blocks => solver.has_factor(),
            Preconditioner::Coupled => self.coupled.is_some(),
        };
        self.stale = held && self.keep();
        let used_lu = if self.stale {
            self.reuses += 1;
            false
        } else {
            self.factorize_b(problem, solver, values)?
        };
        self.values.clear();
        self.values.extend_from_slice(values);
        self.shift = self.pending_shift;
        self.coarse_space(problem);
        Ok(used_lu)
    }

    /// `B`'s factor of `values` and the held [`Self::cross`]; whether it
    /// needed LU.
    fn factorize_b(
        &mut self,
        problem: &Problem,
        solver: &mut LinearSolver,
        values: &[f64],
    ) -> Result<bool, String> {
        let used_lu = match self.preconditioner {
            Preconditioner::Blocks => {
                self.coupled = None;
                solver.precision = self.precision;
                solver.factorize(problem, values)?
            }
            Preconditioner::Coupled => {
                let (pattern, lower) = coupled_lower(problem, values, &self.cross);
                let held = self.coupled.as_ref().map(|f| f.pattern.as_ref());
                let (lower, analyse) = placed(held, pattern, lower);
                if let Some(pattern) = analyse {
                    self.coupled = None;
                    let solver = LinearSolver::reordered(pattern.as_ref())?;
                    self.analyses += 1;
                    self.coupled = Some(CoupledFactor { pattern, solver });
                }
                let f = self.coupled.as_mut().expect("analysed above");
                f.solver.precision = self.precision;
                f.solver.factorize_lower(f.pattern.as_ref(), &lower)?
            }
        };
        let entries = match &self.coupled {
            Some(f) => f.solver.factor_len(),
            None => solver.factor_len(),
        };
        self.largest_factor = self.largest_factor.max(entries);
        self.held_entries = entries;
        Ok(used_lu)
    }

    /// Negative pivots of the held coupled factor
    /// ([`LinearSolver::negative_pivots`]); `None` without one (none held,
    /// LU, or [`Preconditioner::Blocks`]).
    pub fn negative_pivots(&self) -> Option<usize> {
        self.coupled.as_ref()?.solver.negative_pivots()
    }

    /// `KZ` of the held [`Self::values`], [`Self::cross`] and shift, and
    /// `E⁺` (step 1).
    fn coarse_space(&mut self, problem: &Problem) {
        let (n, c) = (self.owner.len(), self.coarse);
        let values = &self.values;
        let mut kz = vec![0.0; n * c];
        // S Z = μ Z M⁻¹.
        for (r, &o) in self.owner.iter().enumerate() {
            if self.counts[o] > 0.0 {
                kz[r * c + o] += self.shift / self.counts[o];
            }
        }
        // (μ D − μ D Z (ZᵀDZ)⁻¹ ZᵀD) Z = 0: the damping in `values` leaves KZ.
        if self.damping > 0.0 {
            for (r, (&o, &d)) in self.owner.iter().zip(&self.damped).enumerate() {
                kz[r * c + o] -= self.damping * d;
            }
        }
        let pat = problem.pattern();
        for col in 0..pat.ncols() {
            let range = pat.col_ptr()[col]..pat.col_ptr()[col + 1];
            for (&r, &v) in pat.row_idx()[range.clone()].iter().zip(&values[range]) {
                kz[r * c + self.owner[col]] += v;
                if r != col {
                    kz[col * c + self.owner[r]] += v;
                }
            }
        }
        for b in &self.cross {
            for (a, ea) in b.slave.iter().enumerate() {
                for (m, em) in b.master.iter().enumerate() {
                    if let (Some(ea), Some(em)) = (ea, em) {
                        kz[ea * c + self.owner[*em]] += b.k[(a, m)];
                        kz[em * c + self.owner[*ea]] += b.k[(a, m)];
                    }
                }
            }
        }
        let mut e = DMatrix::zeros(c, c);
        for (r, row) in kz.chunks(c).enumerate() {
            let o = self.owner[r];
            for (j, v) in row.iter().enumerate() {
                e[(o, j)] += v;
            }
        }
        let e = (&e + e.transpose()) * 0.5;
        let eig = e.symmetric_eigen();
        let max = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut e_plus = DMatrix::zeros(c, c);
        for k in 0..c {
            let l = eig.eigenvalues[k];
            if l.abs() > 1e-12 * max {
                let v = eig.eigenvectors.column(k);
                e_plus += (v * v.transpose()) / l;
            }
        }
        self.kz = kz;
        self.e_plus = e_plus;
    }

    /// `K x = K_D x + K_X x + S x`.
    pub fn apply(&self, problem: &Problem, x: &[f64]) -> Vec<f64> {
        let mut y = problem.tangent_times(&self.values, x);
        if self.shift != 0.0 {
            for (yi, si) in y.iter_mut().zip(self.shift_times(x)) {
                *yi += si;
            }
        }
        for b in &self.cross {
            for (a, ea) in b.slave.iter().enumerate() {
                let Some(ea) = ea else { continue };
                for (m, em) in b.master.iter().enumerate() {
                    if let Some(em) = em {
                        let k = b.k[(a, m)];
                        y[*ea] += k * x[*em];
                        y[*em] += k * x[*ea];
                    }
                }
            }
        }
        if self.damping > 0.0 {
            for (yi, ci) in y.iter_mut().zip(self.damping_translations(x)) {
                *yi += ci;
            }
        }
        y
    }

    /// `− μ D Z (Zᵀ D Z)⁻¹ Zᵀ D x`: what turns the damping `μ D` held in
    /// the values into `μ D_⊥` ([`Self::set_damping`]).
    fn damping_translations(&self, x: &[f64]) -> Vec<f64> {
        let mut dx = vec![0.0; self.coarse];
        for ((&o, &d), &xi) in self.owner.iter().zip(&self.damped).zip(x) {
            dx[o] += d * xi;
        }
        self.owner
            .iter()
            .zip(&self.damped)
            .map(|(&o, &d)| {
                if self.damped_sums[o] > 0.0 {
                    -self.damping * d * dx[o] / self.damped_sums[o]
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// Newton's Levenberg–Marquardt damping `μ D` (`D` the tangent's
    /// diagonal) in the values of the next [`Self::factorize`]
    /// ([`crate::solve::newton`], step 2). The operator then carries
    /// `μ D_⊥ = μ (D − D Z (Zᵀ D Z)⁻¹ Zᵀ D)` instead: the damping of the
    /// deformations without any on the sphere translations, which
    /// `D_⊥ Z = 0` leaves to the contacts (and the translation shift), so
    /// that a sphere its contacts barely hold still moves as far as Newton
    /// says. `μ = 0`: none.
    pub fn set_damping(&mut self, mu: f64, diagonal: &[f64]) {
        self.damping = if diagonal.len() == self.owner.len() {
            mu
        } else {
            0.0
        };
        self.damped.clear();
        self.damped_sums = vec![0.0; self.coarse];
        if self.damping > 0.0 {
            self.damped.extend_from_slice(diagonal);
            for (&o, &d) in self.owner.iter().zip(diagonal) {
                self.damped_sums[o] += d;
            }
        }
    }

    /// `Zᵀ r`.
    fn restrict(&self, r: &[f64]) -> DVector<f64> {
        let mut out = DVector::zeros(self.coarse);
        for (ri, &o) in r.iter().zip(&self.owner) {
            out[o] += ri;
        }
        out
    }

    /// `(KZ) c`.
    fn kz_times(&self, c: &DVector<f64>) -> Vec<f64> {
        self.kz
            .chunks(self.coarse)
            .map(|row| row.iter().zip(c.iter()).map(|(a, b)| a * b).sum())
            .collect()
    }

    /// `(KZ)ᵀ y`.
    fn kz_transpose_times(&self, y: &[f64]) -> DVector<f64> {
        let mut out = DVector::zeros(self.coarse);
        for (row, yi) in self.kz.chunks(self.coarse).zip(y) {
            for (o, v) in out.iter_mut().zip(row) {
                *o += v * yi;
            }
        }
        out
    }

    /// `M⁻¹ r` (module docs, step 2).
    fn precondition(&self, solver: &mut LinearSolver, r: &[f64]) -> Result<Vec<f64>, String> {
        let c = &self.e_plus * self.restrict(r);
        let kzc = self.kz_times(&c);
        let mut y: Vec<f64> = r.iter().zip(&kzc).map(|(a, b)| a - b).collect();
        solver.solve(&mut y)?;
        let t = &self.e_plus * self.kz_transpose_times(&y);
        for (yi, &o) in y.iter_mut().zip(&self.owner) {
            *yi += c[o] - t[o];
        }
        Ok(y)
    }

    /// Step 2: `b ← K⁻¹ b`.
    pub fn solve(
        &mut self,
        problem: &Problem,
        solver: &mut LinearSolver,
        b: &mut [f64],
    ) -> Result<(), String> {
        let rhs = b.to_vec();
        b.fill(0.0);
        let b_norm = rhs.iter().map(|v| v * v).sum::<f64>().sqrt();
        let tol = if self.force_scale > 0.0 && b_norm > 0.0 {
            let f = self.force_scale;
            (self.forcing * b_norm / f)
                .max(self.floor * f / b_norm)
                .clamp(self.tol_min, self.tol_max)
        } else {
            self.tol_min
        };
        let mut spent = 0;
        if self.stale {
            // A reused factor gets `STALE_LIMIT × threshold` iterations;
            // short of the tolerance by then, `B` is factorised afresh and
            // GMRES goes on from the iterate reached.
            self.stale = false;
            let limit = STALE_LIMIT * self.threshold();
            match self.gmres(problem, solver, &rhs, b, tol, limit) {
                Ok(iterations) => {
                    self.record(iterations);
                    return Ok(());
                }
                Err(_) => {
                    spent = limit;
                    self.refreshes += 1;
                    let t0 = std::time::Instant::now();
                    let values = std::mem::take(&mut self.values);
                    let factorized = self.factorize_b(problem, solver, &values);
                    self.values = values;
                    self.refresh_seconds += t0.elapsed().as_secs_f64();
                    factorized?;
                }
            }
        }
        let info = self.gmres(problem, solver, &rhs, b, tol, self.max_iterations);
        let iterations = match info {
            Ok(iterations) => iterations,
            Err(e) => {
                // Out of iterations: the last iterate still serves when its
                // true residual is within `LOOSEST_FORCING`.
                let kx = self.apply(problem, b);
                let r = rhs
                    .iter()
                    .zip(&kx)
                    .map(|(a, k)| (a - k).powi(2))
                    .sum::<f64>();
                if r.sqrt() > LOOSEST_FORCING * b_norm {
                    self.last_iterations = None;
                    return Err(e);
                }
                self.max_iterations
            }
        };
        self.iterations += spent;
        self.record(iterations);
        Ok(())
    }

    /// GMRES on `K x = rhs` from `x` with the held factor, to `tol` within
    /// `max` iterations; the iterations taken.
    fn gmres(
        &mut self,
        problem: &Problem,
        solver: &mut LinearSolver,
        rhs: &[f64],
        x: &mut [f64],
        tol: f64,
        max: usize,
    ) -> Result<usize, String> {
        let mut coupled = self.coupled.take();
        let this = &*self;
        let factor = match coupled.as_mut() {
            Some(f) => &mut f.solver,
            None => solver,
        };
        let info = gmres(
            &mut |x| this.apply(problem, x),
            &mut |r| this.precondition(factor, r),
            rhs,
            x,
            tol,
            self.restart,
            max,
        );
        self.coupled = coupled;
        info.map(|i| i.iterations)
    }

    /// Count a solve of `iterations` GMRES iterations with the held factor.
    fn record(&mut self, iterations: usize) {
        self.iterations += iterations;
        self.solves += 1;
        self.last_iterations = Some(iterations);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two spheres: sphere 0 with 4 nodes, sphere 1 with 2 (3 equations a
    /// node, owner `3s + k`), the shift `μ = 2.5` N/mm.
    fn two_spheres() -> CoupledSolver {
        let owner = (0..6)
            .flat_map(|node| (0..3).map(move |k| 3 * usize::from(node >= 4) + k))
            .collect();
        let mut c = CoupledSolver::new(owner, 2);
        c.shift = 2.5;
        c
    }

    /// A 3 × 3 lower-triangle pattern from its columns' rows.
    fn pattern(cols: &[&[usize]]) -> SymbolicSparseColMat<usize> {
        crate::solve::linear::pattern_from_columns(cols.len(), cols)
    }

    #[test]
    fn a_pattern_embeds_into_one_that_holds_it_and_into_the_union() {
        let small = pattern(&[&[0, 2], &[1], &[2]]);
        let big = pattern(&[&[0, 1, 2], &[1], &[2]]);
        let other = pattern(&[&[0], &[1, 2], &[2]]);
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(
            embed(big.as_ref(), small.as_ref(), &v),
            Some(vec![1.0, 0.0, 2.0, 3.0, 4.0])
        );
        assert_eq!(embed(other.as_ref(), small.as_ref(), &v), None);
        let u = union(other.as_ref(), small.as_ref());
        assert_eq!(u.col_ptr(), &[0, 2, 4, 5]);
        assert_eq!(u.row_idx(), &[0, 2, 1, 2, 2]);
        assert_eq!(
            embed(u.as_ref(), small.as_ref(), &v),
            Some(vec![1.0, 2.0, 3.0, 0.0, 4.0])
        );
        let w = [5.0, 6.0, 7.0, 8.0];
        assert_eq!(
            embed(u.as_ref(), other.as_ref(), &w),
            Some(vec![5.0, 0.0, 6.0, 7.0, 8.0])
        );
    }

    #[test]
    fn translation_shift_resists_a_rigid_translation_with_mu_t() {
        let c = two_spheres();
        // Sphere 0 translated by t, sphere 1 at rest.
        let t = [1e-3, -2e-3, 4e-3];
        let x: Vec<f64> = (0..18)
            .map(|e| if e < 12 { t[e % 3] } else { 0.0 })
            .collect();
        let y = c.shift_times(&x);
        for (k, tk) in t.iter().enumerate() {
            let on_0: f64 = (0..12).filter(|e| e % 3 == k).map(|e| y[e]).sum();
            assert!((on_0 - 2.5 * tk).abs() < 1e-15, "component {k}: {on_0}");
        }
        assert!(y[12..].iter().all(|&v| v == 0.0), "sphere 1 untouched");
    }

    #[test]
    fn translation_shift_ignores_a_zero_mean_displacement_and_is_symmetric() {
        let c = two_spheres();
        // Zero mean per sphere and component: a deformation.
        let x: Vec<f64> = (0..18)
            .map(|e| {
                let node = e / 3;
                let sign = if node % 2 == 0 { 1.0 } else { -1.0 };
                sign * (1.0 + (e % 3) as f64)
            })
            .collect();
        assert!(c.shift_times(&x).iter().all(|v| v.abs() < 1e-15));
        // Symmetric and positive semidefinite on arbitrary vectors.
        let a: Vec<f64> = (0..18).map(|e| ((e * 7 % 5) as f64 - 2.0) * 0.3).collect();
        let b: Vec<f64> = (0..18).map(|e| ((e * 3 % 7) as f64 - 3.0) * 0.2).collect();
        let dot = |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(x, y)| x * y).sum::<f64>();
        let (sa, sb) = (c.shift_times(&a), c.shift_times(&b));
        assert!((dot(&b, &sa) - dot(&a, &sb)).abs() < 1e-14);
        assert!(dot(&a, &sa) >= 0.0 && dot(&b, &sb) >= 0.0);
    }

    /// The damping `μ D_⊥ = μ D − μ D Z (ZᵀDZ)⁻¹ ZᵀD` leaves a rigid
    /// translation of a sphere free, is symmetric and positive
    /// semidefinite, and equals `μ D` on a displacement that `D`-weighted
    /// has zero mean per sphere and component.
    #[test]
    fn damping_spares_the_sphere_translations_and_is_symmetric() {
        let mut c = two_spheres();
        let d: Vec<f64> = (0..18).map(|e| 1.0 + ((e * 5) % 7) as f64).collect();
        c.set_damping(0.1, &d);
        let damped = |x: &[f64]| -> Vec<f64> {
            let corr = c.damping_translations(x);
            (0..18).map(|e| 0.1 * d[e] * x[e] + corr[e]).collect()
        };
        let t = [1e-3, -2e-3, 4e-3];
        let rigid: Vec<f64> = (0..18)
            .map(|e| if e < 12 { t[e % 3] } else { 0.0 })
            .collect();
        assert!(damped(&rigid).iter().all(|v| v.abs() < 1e-17));
        let dot = |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(x, y)| x * y).sum::<f64>();
        let a: Vec<f64> = (0..18).map(|e| ((e * 7 % 5) as f64 - 2.0) * 0.3).collect();
        let b: Vec<f64> = (0..18).map(|e| ((e * 3 % 7) as f64 - 3.0) * 0.2).collect();
        let (da, db) = (damped(&a), damped(&b));
        assert!((dot(&b, &da) - dot(&a, &db)).abs() < 1e-14);
        assert!(dot(&a, &da) > 0.0 && dot(&b, &db) > 0.0);
        // Zero D-weighted mean on sphere 1's x: nodes 4 and 5 with
        // D 1 + (12·5 mod 7) = 5 and 1 + (15·5 mod 7) = 6 at x = 6 and −5.
        let mut z = vec![0.0; 18];
        z[12] = 6.0;
        z[15] = -5.0;
        let dz = damped(&z);
        assert!(
            (dz[12] - 0.1 * 5.0 * 6.0).abs() < 1e-14 && (dz[15] + 0.1 * 6.0 * 5.0).abs() < 1e-14
        );
        c.set_damping(0.0, &d);
        assert!(c.damping_translations(&a).iter().all(|&v| v == 0.0));
    }

    /// `--factor-reuse` reads off, auto and a threshold and writes them
    /// back; auto's threshold is the fill over 40 (the 15-sphere factor
    /// at ρ 0.94: 77 117 697 entries, 67 050 equations, fill 1150: 28).
    #[test]
    fn factor_reuse_reads_what_it_writes_and_scales_auto_with_the_fill() {
        for (text, reuse) in [
            ("off", FactorReuse::Off),
            ("0", FactorReuse::Off),
            ("auto", FactorReuse::Auto),
            ("30", FactorReuse::Below(30)),
        ] {
            assert_eq!(text.parse::<FactorReuse>(), Ok(reuse));
            assert_eq!(reuse.to_string().parse::<FactorReuse>(), Ok(reuse));
        }
        let err = "often".parse::<FactorReuse>().unwrap_err();
        assert!(err.contains("\"often\""), "{err}");
        assert_eq!(FactorReuse::Auto.threshold(77_117_697, 67_050), 28);
        assert_eq!(FactorReuse::Auto.threshold(1000, 100), 0);
        assert_eq!(FactorReuse::Off.threshold(77_117_697, 67_050), 0);
        assert_eq!(FactorReuse::Below(7).threshold(0, 1), 7);
    }

    #[test]
    fn no_shift_before_a_factorisation() {
        let mut c = two_spheres();
        c.shift = 0.0;
        c.pending_shift = 7.0;
        assert!(c.shift_times(&[1.0; 18]).iter().all(|&v| v == 0.0));
        assert_eq!(c.shift(), 0.0);
    }
}
