//! The linear solves of a packing's tangent: GMRES on the coupled tangent,
//! preconditioned by the factor of its sphere-diagonal part and a coarse
//! space of sphere translations.
//!
//! # Why not one factorisation
//! The tangent is `K = K_D + K_X`: `K_D` holds every sphere's elements,
//! walls and the self-blocks of its contact faces (block diagonal, one block
//! per sphere, the pattern of the elements), `K_X` the couplings of two
//! contacting faces of different spheres. Factorising `K` directly would
//! make every sphere's contact patches one dense front after its interior
//! is eliminated: at ρ = 0.5 on the coarse 15-sphere packing the factor
//! grows from 17 M entries (`K_D`) to 57 M, and at high density, where the
//! patches cover most of the surfaces, to several GB. `K_D` keeps the
//! constant pattern and the cost of N independent spheres.
//!
//! # Preconditioner
//! With `B = K_D⁻¹` (the block-diagonal `LDLᵀ`, [`LinearSolver`]) and the
//! coarse space `Z` of the rigid translations of the spheres (column
//! `3s + k`: 1 on sphere `s`'s equations of component `k`), `E = ZᵀKZ`
//! (3N × 3N), the balancing preconditioner (Mandel 1993; the deflated
//! two-level form of Tang et al. 2009)
//!
//! ```text
//! M⁻¹ = Z E⁻¹ Zᵀ + (I − Z E⁻¹ ZᵀK) B (I − K Z E⁻¹ Zᵀ)
//! ```
//!
//! solves the relative translations of the spheres exactly (what the
//! contacts between them decide) and each sphere's deformation with its
//! neighbours held; GMRES ([`crate::solve::krylov`]) does the rest.
//!
//! # Algorithm
//! 1. Factorise ([`CoupledSolver::factorize`]): `K_D` by `LDLᵀ`; `KZ`
//!    (n × 3N) from the stored values of `K_D` and the cross blocks; `E =
//!    ZᵀKZ` and its pseudo-inverse (eigenvalues below 1e-12 of the largest
//!    dropped).
//! 2. Solve ([`CoupledSolver::solve`]): GMRES on `K x = b` from `x = 0`,
//!    `K x = K_D x + K_X x` (the stored lower triangle, then each cross
//!    block and its transpose), to `‖b − K x‖ ≤ tol ‖b‖` (`tol` the
//!    forcing term of an inexact Newton, [`CoupledSolver::forcing`]); each application
//!    of `M⁻¹ r`: `c = E⁺Zᵀr`, `y = B (r − KZ c)`,
//!    `M⁻¹r = y − Z E⁺ (KZ)ᵀy + Z c`.

use crate::assembly::Problem;
use crate::solve::krylov::gmres;
use crate::solve::linear::{FactorPrecision, LinearSolver};
use nalgebra::{DMatrix, DVector, SMatrix};

/// The coupling of a slave face and a master face of different spheres:
/// `K_X` holds `k` at (slave, master) and `kᵀ` at (master, slave).
#[derive(Debug, Clone)]
pub struct CrossBlock {
    pub slave: [Option<usize>; 18],
    pub master: [Option<usize>; 18],
    /// Rows on the slave face's DOFs, columns on the master's, N/mm.
    pub k: SMatrix<f64, 18, 18>,
}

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
}

impl CoupledSolver {
    /// The solver for `problem`, whose equation `e` belongs to sphere and
    /// component `owner[e] = 3s + k` of `spheres` spheres.
    pub fn new(owner: Vec<usize>, spheres: usize) -> Self {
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
        }
    }

    /// Step 1 for the sphere-diagonal values `values` of `problem` and the
    /// held [`Self::cross`]; whether the factorisation needed LU.
    pub fn factorize(
        &mut self,
        problem: &Problem,
        solver: &mut LinearSolver,
        values: &[f64],
    ) -> Result<bool, String> {
        solver.precision = self.precision;
        let used_lu = solver.factorize(problem, values)?;
        self.values.clear();
        self.values.extend_from_slice(values);
        let (n, c) = (self.owner.len(), self.coarse);
        let mut kz = vec![0.0; n * c];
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
        Ok(used_lu)
    }

    /// `K x = K_D x + K_X x`.
    pub fn apply(&self, problem: &Problem, x: &[f64]) -> Vec<f64> {
        let mut y = problem.tangent_times(&self.values, x);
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
        y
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
        let (restart, max) = (self.restart, self.max_iterations);
        let this = &*self;
        let info = gmres(
            &mut |x| this.apply(problem, x),
            &mut |r| this.precondition(solver, r),
            &rhs,
            b,
            tol,
            restart,
            max,
        )?;
        self.iterations += info.iterations;
        self.solves += 1;
        Ok(())
    }
}
