//! The linear solves of the corrections: `K x = b` for the symmetric tangent
//! `K` of [`crate::assembly::Problem`] by a sparse `LDLᵀ` factorisation.
//!
//! # Method
//! The equations arrive numbered in a fill-reducing order
//! ([`crate::assembly`], "Equation order and pattern"), so the symbolic
//! analysis runs once, with the identity ordering, and the numeric
//! factorisations reuse it and their buffers. `LDLᵀ` without pivoting costs
//! what Cholesky costs and also takes the indefinite tangents that high
//! pressures give through the geometric stiffness; a zero pivot falls back
//! to LU. The factor is `f64` or, with `factor_precision = "single"`, `f32`
//! ([`FactorPrecision`]): the corrections are then inexact to ~1e-5, the
//! converged state is not, since Newton's test is on the `f64` residual.
//!
//! # Algorithm
//! 1. [`LinearSolver::new`]: supernodal symbolic analysis of the transposed
//!    pattern (with the identity ordering faer reads the upper triangle; the
//!    numeric factorisation then reads the stored lower triangle as it is,
//!    without a copy).
//! 2. [`LinearSolver::factorize`]: in `f32` when asked (the values rounded),
//!    kept if it succeeds with a finite factor; else in `f64`; else LU of
//!    the full matrix, which the caller is told about.
//! 3. [`LinearSolver::solve_columns`]: the held factor solves in place,
//!    rounding the right-hand sides to `f32` and back for an `f32` factor.

use crate::assembly::Problem;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{
    SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef, Triplet,
};
use faer::{Conj, MatMut, Par, Side};
use serde::{Deserialize, Serialize};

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
    /// increment that fails is retried in `f64` ([`super::path`], step 4).
    Single,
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
        Self::analyse(upper.as_ref(), Side::Upper, SymmetricOrdering::Identity)
    }

    /// Symbolic analysis of a lower-triangle pattern in no particular
    /// order: faer's approximate minimum degree ordering is computed here
    /// and applied inside the factorisation and the solves. For matrices
    /// whose pattern changes between factorisations (a packing's coupled
    /// tangent, [`crate::packing::coupled`]).
    pub fn reordered(lower: SymbolicSparseColMatRef<'_, usize>) -> Result<Self, String> {
        Self::analyse(lower, Side::Lower, SymmetricOrdering::Amd)
    }

    fn analyse(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        side: Side,
        ordering: SymmetricOrdering<'_, usize>,
    ) -> Result<Self, String> {
        let symbolic = factorize_symbolic_cholesky(
            pattern,
            side,
            ordering,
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

    /// Negative pivots (entries of `D`) of the held `LDLᵀ` factor, `f64` or
    /// `f32`: by Sylvester's law of inertia, the number of negative
    /// eigenvalues of the factorised matrix (the factor is without
    /// pivoting). `None` without an `LDLᵀ` factor (none held, or LU).
    pub fn negative_pivots(&self) -> Option<usize> {
        let SymbolicCholeskyRaw::Supernodal(sym) = self.symbolic.raw() else {
            return None;
        };
        let count = |d: &dyn Fn(usize) -> bool| {
            let mut n = 0;
            for s in 0..sym.n_supernodes() {
                let size = sym.supernode_end()[s] - sym.supernode_begin()[s];
                let rows = size + sym.col_ptr_for_row_idx()[s + 1] - sym.col_ptr_for_row_idx()[s];
                let v0 = sym.col_ptr_for_val()[s];
                n += (0..size).filter(|&j| d(v0 + j * rows + j)).count();
            }
            n
        };
        match self.factor {
            Factor::Ldlt => Some(count(&|k| self.l_values[k] < 0.0)),
            Factor::LdltSingle => Some(count(&|k| self.single.l_values[k] < 0.0)),
            _ => None,
        }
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
        self.factorize_lower(problem.pattern(), values)
    }

    /// Factorise the matrix of the lower-triangle `pattern` (the one this
    /// solver was analysed for) and `values`; returns whether LU was needed.
    pub fn factorize_lower(
        &mut self,
        pattern: SymbolicSparseColMatRef<'_, usize>,
        values: &[f64],
    ) -> Result<bool, String> {
        let par = faer::get_global_parallelism();
        self.scratch(par, 1)?;
        self.factor = Factor::None;
        if self.precision == FactorPrecision::Single && self.factorize_single(pattern, values, par)
        {
            self.factor = Factor::LdltSingle;
            return Ok(false);
        }
        let k = SparseColMatRef::new(pattern, values);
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
        let full = full_matrix(pattern, values)?;
        let symbolic = SymbolicLu::try_new(full.symbolic())
            .map_err(|e| format!("symbolic LU failed: {e:?}"))?;
        let lu = Lu::try_new_with_symbolic(symbolic, full.as_ref())
            .map_err(|e| format!("tangent is singular (LDLT and LU failed: {e:?})"))?;
        self.factor = Factor::Lu(Box::new(lu));
        Ok(true)
    }

    /// The `f32` `LDLᵀ` of `values` into `self.single`; whether it succeeded
    /// with a finite factor.
    fn factorize_single(
        &mut self,
        pattern: SymbolicSparseColMatRef<'_, usize>,
        values: &[f64],
        par: Par,
    ) -> bool {
        let single = &mut self.single;
        single.values.clear();
        single.values.extend(values.iter().map(|&v| v as f32));
        single.l_values.resize(self.symbolic.len_val(), 0.0);
        let k = SparseColMatRef::new(pattern, single.values.as_slice());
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

/// Both triangles of a symmetric matrix from its lower-triangle `pattern`
/// and `values` (for solvers that need the whole matrix, e.g. LU).
pub fn full_matrix(
    pattern: SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
) -> Result<SparseColMat<usize, f64>, String> {
    let mut triplets = Vec::with_capacity(2 * values.len());
    for c in 0..pattern.ncols() {
        let range = pattern.col_ptr()[c]..pattern.col_ptr()[c + 1];
        for (&r, &v) in pattern.row_idx()[range.clone()].iter().zip(&values[range]) {
            triplets.push(Triplet::new(r, c, v));
            if r != c {
                triplets.push(Triplet::new(c, r, v));
            }
        }
    }
    SparseColMat::try_new_from_triplets(pattern.nrows(), pattern.ncols(), &triplets)
        .map_err(|e| format!("full tangent: {e:?}"))
}

/// The transposed pattern (rows sorted).
fn transpose_pattern(p: SymbolicSparseColMatRef<'_, usize>) -> SymbolicSparseColMat<usize> {
    let mut cols: Vec<Vec<usize>> = vec![Vec::new(); p.nrows()];
    for c in 0..p.ncols() {
        for &r in &p.row_idx()[p.col_ptr()[c]..p.col_ptr()[c + 1]] {
            cols[r].push(c);
        }
    }
    pattern_from_columns(p.ncols(), &cols)
}

/// The pattern of `nrows` rows whose column `c` holds the (sorted) rows
/// `cols[c]`.
pub fn pattern_from_columns<C: AsRef<[usize]>>(
    nrows: usize,
    cols: &[C],
) -> SymbolicSparseColMat<usize> {
    let mut col_ptr = vec![0];
    let mut row_idx = Vec::new();
    for c in cols {
        row_idx.extend_from_slice(c.as_ref());
        col_ptr.push(row_idx.len());
    }
    SymbolicSparseColMat::new_checked(nrows, cols.len(), col_ptr, None, row_idx)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::return_map::PlasticState;
    use crate::testing::{free_box, sym_matvec};

    /// The inertia of the held factor: the 1D Laplacian `tridiag(−1, 2, −1)`
    /// of order 60 shifted by `σ` has `#{k : 2 − 2 cos(kπ/61) < σ}`
    /// negative eigenvalues, counted from the factor's pivots in `f64` and
    /// `f32`, whatever the AMD ordering; unshifted (positive definite) none.
    #[test]
    fn negative_pivots_count_the_negative_eigenvalues() {
        let n = 60;
        let mut cols = vec![0usize];
        let mut rows = Vec::new();
        for j in 0..n {
            rows.push(j);
            if j + 1 < n {
                rows.push(j + 1);
            }
            cols.push(rows.len());
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, cols, None, rows.clone());
        for sigma in [0.0, 0.3, 0.95, 2.45] {
            let values: Vec<f64> = (0..n)
                .flat_map(|j| {
                    let mut v = vec![2.0 - sigma];
                    if j + 1 < n {
                        v.push(-1.0);
                    }
                    v
                })
                .collect();
            let want = (1..=n)
                .filter(|&k| 2.0 - 2.0 * (k as f64 * std::f64::consts::PI / 61.0).cos() < sigma)
                .count();
            for precision in [FactorPrecision::Double, FactorPrecision::Single] {
                let mut solver = LinearSolver::reordered(pattern.as_ref()).unwrap();
                assert_eq!(solver.negative_pivots(), None, "no factor yet");
                solver.precision = precision;
                solver.factorize_lower(pattern.as_ref(), &values).unwrap();
                assert_eq!(
                    solver.negative_pivots(),
                    Some(want),
                    "σ {sigma}, {precision:?}"
                );
            }
        }
    }

    #[test]
    fn factor_solves_the_tangent_in_double_and_to_single_precision_in_single() {
        // Reference: the product of the stored tangent with the solution.
        let (p, _) = free_box();
        let old = vec![[PlasticState::default(); 4]; p.elements.len()];
        let u = vec![0.0; 3 * p.nodes.len()];
        let k = p.evaluate(&u, &old, true).unwrap().matrix.unwrap();
        let n = p.dofs.free();
        let b: Vec<f64> = (0..n).map(|i| ((i * 31) % 17) as f64 - 8.0).collect();
        let mut solver = LinearSolver::new(&p).unwrap();
        assert!(!solver.has_factor());
        let mut errors = Vec::new();
        for precision in [FactorPrecision::Double, FactorPrecision::Single] {
            solver.precision = precision;
            assert!(!solver.factorize(&p, &k).unwrap(), "no LU fallback");
            let mut x = b.clone();
            solver.solve(&mut x).unwrap();
            let kx = sym_matvec(&p, &k, &x);
            let err = kx
                .iter()
                .zip(&b)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            errors.push(err / 8.0);
        }
        assert!(errors[0] < 1e-10, "f64: {:.3e}", errors[0]);
        assert!(
            errors[1] < 1e-3 && errors[1] > 1e-9,
            "f32: {:.3e}",
            errors[1]
        );
        solver.invalidate();
        assert!(solver.solve(&mut b.clone()).is_err());
    }
}
