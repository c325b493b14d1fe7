//! The constitutive update: multiplicative finite-strain J2 plasticity with
//! Hencky (logarithmic) elasticity and the exponential-map return in principal
//! logarithmic strains.
//!
//! # Model
//! `F = Fe Fp`, `det Fp = 1`. The stored energy is Hencky's,
//! `ψ(εe) = ½ K (tr εe)² + G |dev εe|²` with `εe = ½ ln be`, `be = Fe Feᵀ`,
//! so the Kirchhoff stress is `τ = K (tr εe) 1 + 2G dev εe`. The yield function
//! is von Mises in τ, `Φ = q(τ) − σy(εp)`, `q = √(3/2) |dev τ|`, with the
//! isotropic hardening curve `σy(εp)` of any [`Material`] (Ludwik, total-strain
//! power law, tabular). The flow rule is associative and the plastic
//! deformation is integrated by the exponential map (Weber & Anand 1990,
//! Simo 1992), which makes the return mapping in the logarithmic elastic
//! strain identical to the small-strain radial return and preserves
//! `det Fp = 1` exactly (de Souza Neto, Perić & Owen 2008, ch. 14, §14.3,
//! Box 14.3; small-strain return Box 7.3, its tangent Box 7.4 / eq. 7.120).
//!
//! The internal variables are carried in the reference configuration (total
//! Lagrangian): `Cp⁻¹ = Fp⁻¹ Fp⁻ᵀ` and `εp`. The stress output is the first
//! Piola–Kirchhoff stress `P = τ F⁻ᵀ` and its tangent `A = ∂P/∂F`.
//!
//! # Algorithm (one Gauss point, given `F` and the converged `Cp⁻¹ₙ`, `εpₙ`)
//! 1. Elastic predictor: `be_tr = F Cp⁻¹ₙ Fᵀ = Σ λᵢ nᵢ⊗nᵢ` (closed-form
//!    symmetric eigen-decomposition, [`crate::sym_eigen`]), `εe_tr,i = ½ ln λᵢ`.
//! 2. Trial stress (principal): `p = K tr εe_tr`, `sᵢ = 2G dev εe_tr,i`,
//!    `q_tr = √(3/2 Σ sᵢ²)`.
//! 3. If `q_tr ≤ σy(εpₙ)` the step is elastic. Otherwise solve
//!    `f(Δγ) = q_tr − 3G Δγ − σy(εpₙ + Δγ) = 0` on `[0, q_tr/(3G)]` with the
//!    bracketed safeguarded Newton of `densify_law::roots` (valid when
//!    `dσy/dεp = ∞` at `εp = 0`), started from the perfectly plastic
//!    estimate `Δγ₀ = (q_tr − σy(εpₙ))/(3G)`: `f(0) > 0 ≥ f(Δγ₀)`, and for
//!    a concave `σy` (Ludwik and power laws with n ≤ 1) the Newton iterates
//!    then fall monotonically onto the root from `Δγ₀`; `εp = εpₙ + Δγ`.
//! 4. Radial return: `sᵢ ← (1 − 3GΔγ/q_tr) sᵢ`,
//!    `εe,i = εe_tr,i − Δγ (3/2) s_tr,i / q_tr`, `τ = Σ (p + sᵢ) nᵢ⊗nᵢ`.
//! 5. Update `be = Σ exp(2 εe,i) nᵢ⊗nᵢ`, `Cp⁻¹ = F⁻¹ be F⁻ᵀ`, `P = τ F⁻ᵀ`.
//!
//! # Consistent tangent
//! `τ` is a function of `εe_tr` alone, `dτ = D : dεe_tr` with the algorithmic
//! small-strain modulus (Box 7.4)
//! `D = K 1⊗1 + 2G (1 − 3GΔγ/q_tr) I_dev + 6G² (Δγ/q_tr − 1/(3G + H)) N⊗N`,
//! `N = s_tr/|s_tr|`, `H = dσy/dεp` at `εp` (`1/(3G+H) = 0` when `H = ∞`).
//! `dεe_tr = ½ dln(be_tr)` is the derivative of the isotropic tensor function
//! `ln`: in the eigenbasis, `(dεe_tr)ᵢⱼ = ½ θᵢⱼ (dbe_tr)ᵢⱼ` with
//! `θᵢᵢ = 1/λᵢ` and `θᵢⱼ = (ln λᵢ − ln λⱼ)/(λᵢ − λⱼ)`, which tends to `1/λᵢ`
//! when the eigenvalues coincide; it is evaluated as `atanh(r)/(r m)`,
//! `r = (λᵢ−λⱼ)/(λᵢ+λⱼ)`, `m = (λᵢ+λⱼ)/2`, with the series of `atanh(r)/r` for
//! small `r`, so repeated eigenvalues (the undeformed state, equal stretches)
//! need no special branch. Finally `dbe_tr = 2 sym(dF Cp⁻¹ₙ Fᵀ)` and
//! `dP = dτ F⁻ᵀ − τ F⁻ᵀ dFᵀ F⁻ᵀ`. This is the chain-rule form of the spatial
//! modulus `a = (1/2J) D:L:B − σ⊙1` of §14.5. `A` is evaluated by applying the
//! map to the nine unit directions `dF = eₖ⊗e_L`.
//!
//! `P` derives from the incremental potential `ψ(εe(εe_tr(F)))` at fixed
//! `Cp⁻¹ₙ` (the radial return minimises a convex function of `εe_tr`), so
//! `A` has the major symmetry `A_iJkL = A_kLiJ` (tested), and the global
//! tangent is symmetric.
//!
//! # Flow continuation (the load stepping's default)
//! Along a path whose direction turns at the rate `κ` (per unit strain), an
//! increment much longer than the elastic strain ends with the stress
//! along the chord `Fₙ → Fₙ₊₁`, i.e. along the path's direction at
//! mid-increment: the deviatoric stress lags by `κ Δε/2`, an error of first
//! order that each increment makes anew. It biased lead's unit-cell curves
//! low by 1–3 % at the default increments. Before an increment, the load
//! stepping therefore lets every Gauss point's plastic flow go on along the
//! previous increment ([`J2Hencky::continue_flow`]): one update from the
//! converged state to `F_c = fᶜ Fₙ` (`f = Fₙ Fₙ₋₁⁻¹`, the power by its
//! binomial series, so that `F_c` continues the path in logarithmic
//! strain), `c = 1/(r (r + 2))`, `r = Δtₙ/Δtₙ₊₁`, whose internal variables
//! `(Cp⁻¹, εp)` start the increment. If the path is the quadratic through
//! `Fₙ₋₁, Fₙ, Fₙ₊₁`, the last leg `F_c → Fₙ₊₁` points along its end
//! tangent (`E(s) = E₀ + v s + a s²/2` at `s = −r, 0, 1` gives
//! `E(1) − F_c ∝ v + a`), so the stress ends along the path's current
//! direction: on a path turning at `κ = 1–10`, increments of 0.03 give a
//! deviatoric stress error of 1.6e-3–2.1e-2 instead of 1.5e-2–1.5e-1.
//! `F_c` does not depend on `Fₙ₊₁`, so the increment's update is the
//! single backward-Euler step above, with its symmetric tangent and cost;
//! a Gauss point elastic at `F_c` keeps its state. It assumes the loading
//! goes on in the same sense (a reversing point would gain the plastic
//! strain of a third of its last increment).
//!
//! # Sub-steps (optional, `substep_strain > 0`)
//! Within one increment the stress turns from its old direction to the
//! chord's over an elastic strain `σy/3G` (5e-4 to 2e-3 for lead), a
//! transient that one backward-Euler step does not follow. A plastic update
//! may therefore be split into `m = ⌈|F F̄⁻¹ − 1| / s_max⌉`
//! sub-steps along `F_k = F̄ + (k/m)(F − F̄)` (`F̄` the converged `F`, kept in
//! the state). Its material tangent stays exact: forward sensitivities
//! `(dCp⁻¹, dεp)` of the state to the final `F` are carried through the
//! sub-steps, each linearised with `dF_k = (k/m) dF` and the state's own
//! perturbation: `dbe_tr` gains `F dCp⁻¹ Fᵀ`, `dτ` gains
//! `√6 G H/(3G+H) N dεpₙ` (through `Δγ(εpₙ)`), and the new state follows from
//! `dεe = dev(dτ)/2G + tr(dτ)/9K 1`, `dbe = Γ ∘ dεe` with
//! `Γᵢⱼ = (e^{2εᵢ} − e^{2εⱼ})/(εᵢ − εⱼ)`, `dCp⁻¹ = d(F⁻¹ be F⁻ᵀ)` and
//! `dΔγ = (√6 G N:dεe_tr − H dεpₙ)/(3G + H)` (tested against central
//! differences). The sub-stepped `A` lacks the major symmetry (the map is
//! no longer a gradient) while the element matrix is assembled symmetric
//! ([`crate::tet10`] mirrors its upper blocks), so Newton is then only
//! nearly quadratic. Sub-steps along the chord resolve the elastic
//! transient inside an increment but not the turning of the path (the
//! chord's direction is the path's at mid-increment); they are off by
//! default, the flow continuation above being the cheaper remedy.

use crate::sym_eigen::symmetric_eigen;
use densify_law::roots::solve_bracketed_from;
use densify_law::Material;
use nalgebra::{Matrix3, Vector3};

/// `∂P/∂F` as a 9×9 matrix, row `3i + J` (component `P_iJ`), column `3k + L`.
pub type Tangent = nalgebra::SMatrix<f64, 9, 9>;

/// The internal variables of one Gauss point, in the reference configuration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlasticState {
    /// Inverse plastic right Cauchy–Green tensor `Cp⁻¹ = Fp⁻¹ Fp⁻ᵀ`.
    pub cp_inv: Matrix3<f64>,
    /// Equivalent plastic strain εp.
    pub eps_p: f64,
    /// The deformation gradient of this state (the start of the next
    /// increment's sub-steps).
    pub f: Matrix3<f64>,
    /// The deformation gradient at the start of the increment that ended
    /// here ([`J2Hencky::continue_flow`]).
    pub f_prev: Matrix3<f64>,
}

impl Default for PlasticState {
    fn default() -> Self {
        Self {
            cp_inv: Matrix3::identity(),
            eps_p: 0.0,
            f: Matrix3::identity(),
            f_prev: Matrix3::identity(),
        }
    }
}

/// The result of one constitutive update.
#[derive(Debug, Clone, PartialEq)]
pub struct Update {
    /// Kirchhoff stress τ = J σ.
    pub tau: Matrix3<f64>,
    /// First Piola–Kirchhoff stress P = τ F⁻ᵀ.
    pub p1: Matrix3<f64>,
    /// The updated internal variables.
    pub state: PlasticState,
    /// Plastic multiplier Δγ of the step (0 when elastic).
    pub delta_gamma: f64,
}

/// Why a constitutive update failed (the Newton loop cuts the step back).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReturnError {
    #[error("deformation gradient is not invertible or inverts the element (det F = {0})")]
    Inverted(f64),
    #[error("return mapping failed: {0}")]
    Return(String),
}

/// Finite-strain J2 plasticity with Hencky elasticity (module docs).
#[derive(Debug, Clone)]
pub struct J2Hencky {
    /// Shear modulus G, MPa.
    pub shear: f64,
    /// Bulk modulus K, MPa.
    pub bulk: f64,
    /// The hardening curve σy(εp) comes from here.
    pub material: Material,
    /// Largest incremental strain `|F F̄⁻¹ − 1|` of one sub-step of a plastic
    /// update (0: one step, no sub-stepping).
    pub substep_strain: f64,
}

/// Sub-steps allowed per update: beyond, an increment is cut back instead.
const MAX_SUBSTEPS: usize = 64;

/// Trial state in the eigenbasis of `be_tr` (steps 1–2).
struct Trial {
    lambda: Vector3<f64>,
    axes: Matrix3<f64>,
    eps: Vector3<f64>,
}

/// The returned principal state (steps 3–4) and the coefficients of `D`.
struct Principal {
    tau: Vector3<f64>,
    eps_e: Vector3<f64>,
    delta_gamma: f64,
    /// `D = K 1⊗1 + 2G a I_dev + c N⊗N`.
    a: f64,
    c: f64,
    /// Unit deviatoric trial direction N (principal components).
    dir: Vector3<f64>,
    /// `1/(3G + H)` (0 when elastic or `H = ∞`).
    inv_3g_h: f64,
}

/// Forward sensitivities to the update's final `F`, column `3k + L` for the
/// unit direction `dF = e_k ⊗ e_L`: of `Cp⁻¹` and `εp` after the sub-steps
/// done so far, and the tangent `∂P/∂F` of the last one linearised.
#[derive(Default)]
struct Sensitivity {
    d_cp_inv: [Matrix3<f64>; 9],
    d_eps_p: [f64; 9],
    tangent: Tangent,
}

/// One single-step update (steps 1–5) with what its linearisation needs.
struct Step {
    f_inv_t: Matrix3<f64>,
    trial: Trial,
    pr: Principal,
    tau: Matrix3<f64>,
    p1: Matrix3<f64>,
    state: PlasticState,
}

impl J2Hencky {
    /// The model for `material` (its elastic constants and hardening curve).
    pub fn new(material: &Material) -> Self {
        Self {
            shear: material.elastic.shear_modulus(),
            bulk: material.elastic.bulk_modulus(),
            material: material.clone(),
            substep_strain: 0.0,
        }
    }

    /// The model with plastic updates split into sub-steps of incremental
    /// strain at most `strain` (module docs, "Sub-steps").
    pub fn with_substeps(mut self, strain: f64) -> Self {
        self.substep_strain = strain;
        self
    }

    /// Steps 1–5 of the module docs.
    pub fn update(&self, f: &Matrix3<f64>, old: &PlasticState) -> Result<Update, ReturnError> {
        self.update_with(f, old, None)
    }

    /// [`Self::update`] and the consistent tangent `∂P/∂F`.
    pub fn update_with_tangent(
        &self,
        f: &Matrix3<f64>,
        old: &PlasticState,
    ) -> Result<(Update, Tangent), ReturnError> {
        let mut tangent = Tangent::zeros();
        let up = self.update_with(f, old, Some(&mut tangent))?;
        Ok((up, tangent))
    }

    /// The internal variables after the flow of the increment that ended in
    /// `old` has gone on by the fraction `c` of it: one update to
    /// `F_c = fᶜ Fₙ`, `f = Fₙ Fₙ₋₁⁻¹` the increment's relative deformation,
    /// `fᶜ = 1 + c H + c(c − 1)/2 H²` (`H = f − 1`, the binomial series to
    /// second order: `F_c` continues the path in logarithmic strain, where
    /// the return measures it), keeping `old`'s `F` and `Fₙ₋₁` (module docs,
    /// "Flow continuation"). Elastic at `F_c`, it returns `old`.
    pub fn continue_flow(&self, old: &PlasticState, c: f64) -> Result<PlasticState, ReturnError> {
        let prev_inv = old
            .f_prev
            .try_inverse()
            .ok_or(ReturnError::Inverted(old.f_prev.determinant()))?;
        let h = old.f * prev_inv - Matrix3::identity();
        let power = Matrix3::identity() + h * c + h * h * (0.5 * c * (c - 1.0));
        let f_c = power * old.f;
        let moved = self.update(&f_c, old)?;
        if moved.delta_gamma == 0.0 {
            return Ok(*old);
        }
        let moved = moved.state;
        Ok(PlasticState {
            cp_inv: moved.cp_inv,
            eps_p: moved.eps_p,
            ..*old
        })
    }

    /// [`Self::update`], writing the consistent tangent into `tangent` when
    /// given (every entry; a residual-only update builds none of it).
    pub fn update_with(
        &self,
        f: &Matrix3<f64>,
        old: &PlasticState,
        tangent: Option<&mut Tangent>,
    ) -> Result<Update, ReturnError> {
        // An elastic step is exact in one step; a plastic one may need m.
        let single = self.step(f, old)?;
        let m = if single.pr.delta_gamma > 0.0 {
            self.substeps(f, &old.f)?
        } else {
            1
        };
        // Sub-steps k = 1..m−1 along F_k = F̄ + (k/m)(F − F̄), carrying the
        // sensitivities of the state to F; then the step to F itself.
        let mut state = *old;
        let mut sens = tangent.is_some().then(Sensitivity::default);
        for k in 1..m {
            let s = k as f64 / m as f64;
            let fk = old.f + (f - old.f) * s;
            let step = self.step(&fk, &state)?;
            if let Some(sens) = sens.as_mut() {
                self.linearize(&step, &state, &fk, s, sens);
            }
            state = step.state;
        }
        let last = if m == 1 {
            single
        } else {
            self.step(f, &state)?
        };
        if let (Some(sens), Some(tangent)) = (sens.as_mut(), tangent) {
            self.linearize(&last, &state, f, 1.0, sens);
            *tangent = sens.tangent;
        }
        Ok(finish(last, old))
    }

    /// Number of sub-steps for the increment from `f_old` to `f`:
    /// `⌈|F F̄⁻¹ − 1| / substep_strain⌉`.
    fn substeps(&self, f: &Matrix3<f64>, f_old: &Matrix3<f64>) -> Result<usize, ReturnError> {
        if self.substep_strain <= 0.0 {
            return Ok(1);
        }
        let inc = f_old
            .try_inverse()
            .map(|inv| (f * inv - Matrix3::identity()).norm())
            .ok_or(ReturnError::Inverted(f_old.determinant()))?;
        let m = (inc / self.substep_strain).ceil();
        if m > MAX_SUBSTEPS as f64 {
            return Err(ReturnError::Return(format!(
                "incremental strain {inc:.3e} needs more than {MAX_SUBSTEPS} sub-steps of {}",
                self.substep_strain
            )));
        }
        Ok((m as usize).max(1))
    }

    /// Steps 1–5 for one (sub-)step from `old` to `f`.
    fn step(&self, f: &Matrix3<f64>, old: &PlasticState) -> Result<Step, ReturnError> {
        let det = f.determinant();
        let f_inv_t = match f.try_inverse() {
            Some(inv) if det > 0.0 && det.is_finite() => inv.transpose(),
            _ => return Err(ReturnError::Inverted(det)),
        };
        let trial = trial_state(f, &old.cp_inv)?;
        let pr = self.principal_return(&trial.eps, old.eps_p)?;
        let q = trial.axes;
        let tau = q * Matrix3::from_diagonal(&pr.tau) * q.transpose();
        let be = q * Matrix3::from_diagonal(&pr.eps_e.map(|e| (2.0 * e).exp())) * q.transpose();
        let f_inv = f_inv_t.transpose();
        let cp_inv = symmetric(&(f_inv * be * f_inv_t));
        let p1 = tau * f_inv_t;
        let state = PlasticState {
            cp_inv,
            eps_p: old.eps_p + pr.delta_gamma,
            f: *f,
            f_prev: old.f,
        };
        Ok(Step {
            f_inv_t,
            trial,
            pr,
            tau,
            p1,
            state,
        })
    }

    /// Steps 2–4: trial stress, yield check, scalar return, radial return.
    fn principal_return(
        &self,
        eps_tr: &Vector3<f64>,
        eps_p: f64,
    ) -> Result<Principal, ReturnError> {
        let (g, k) = (self.shear, self.bulk);
        let vol = eps_tr.sum();
        let dev = eps_tr.map(|e| e - vol / 3.0);
        let s_tr = 2.0 * g * dev;
        let s_norm = s_tr.norm();
        let q_tr = (1.5f64).sqrt() * s_norm;
        let sigma_y = self.material.flow_stress(eps_p);
        let elastic = Principal {
            tau: s_tr.add_scalar(k * vol),
            eps_e: *eps_tr,
            delta_gamma: 0.0,
            a: 1.0,
            c: 0.0,
            dir: Vector3::zeros(),
            inv_3g_h: 0.0,
        };
        if q_tr <= sigma_y * (1.0 + 1e-12) {
            return Ok(elastic);
        }
        let dg = self.solve_delta_gamma(q_tr, eps_p, sigma_y)?;
        let h = self.material.hardening_modulus(eps_p + dg);
        let inv_3g_h = if h.is_finite() {
            1.0 / (3.0 * g + h)
        } else {
            0.0
        };
        let shrink = 1.0 - 3.0 * g * dg / q_tr;
        let dir = s_tr / s_norm;
        Ok(Principal {
            tau: (shrink * s_tr).add_scalar(k * vol),
            eps_e: eps_tr - (1.5 * dg / q_tr) * s_tr,
            delta_gamma: dg,
            a: shrink,
            c: 6.0 * g * g * (dg / q_tr - inv_3g_h),
            dir,
            inv_3g_h,
        })
    }

    /// Step 3: the root of `q_tr − 3GΔγ − σy(εpₙ + Δγ)` on `[0, q_tr/(3G)]`
    /// (`f(0) = q_tr − σy(εpₙ) > 0 > f(q_tr/(3G))` for a plastic step and
    /// `σy > 0`), from `Δγ₀`.
    fn solve_delta_gamma(&self, q_tr: f64, eps_p: f64, sigma_y: f64) -> Result<f64, ReturnError> {
        let g3 = 3.0 * self.shear;
        let residual = |dg: f64| {
            let (sigma, h) = self.material.flow_stress_and_modulus(eps_p + dg);
            (q_tr - g3 * dg - sigma, -g3 - h)
        };
        let hi = q_tr / g3;
        let start = (q_tr - sigma_y) / g3;
        solve_bracketed_from(residual, 0.0, hi, false, start, 1e-15 * hi, 1e-13 * q_tr)
            .map_err(|e| ReturnError::Return(format!("{e} (q_trial = {q_tr}, eps_p = {eps_p})")))
    }

    /// The linearisation of one (sub-)step `step` from `old` at `f`, whose
    /// `F` moves by `s dF` when the update's final `F` moves by `dF`: for
    /// each unit `dF = e_k ⊗ e_L` (column `3k + L`), from the sensitivities
    /// `dCp⁻¹`, `dεp` of `old` in `sens`, the tangent column `dP` and, unless
    /// `s = 1` (the last step), the sensitivities of the new state (module
    /// docs, "Consistent tangent" and "Sub-steps").
    fn linearize(
        &self,
        step: &Step,
        old: &PlasticState,
        f: &Matrix3<f64>,
        s: f64,
        sens: &mut Sensitivity,
    ) {
        let (g, k_bulk) = (self.shear, self.bulk);
        let last = s >= 1.0;
        let q = step.trial.axes;
        let qt = q.transpose();
        let f_inv_t = step.f_inv_t;
        let f_inv = f_inv_t.transpose();
        let m = old.cp_inv * f.transpose() * q;
        let qt_f = qt * f;
        let theta = log_divided_differences(&step.trial.lambda);
        // Only a step before the last passes its state on.
        let gamma = (!last).then(|| exp_divided_differences(&step.pr.eps_e));
        let tau_finv_t = step.tau * f_inv_t;
        let cp_new = step.state.cp_inv;
        // dτ' gains √6 G h/(3G+H) N dεp through the hardening of Δγ.
        let plastic = step.pr.delta_gamma > 0.0;
        let h_ratio = if plastic {
            1.0 - 3.0 * g * step.pr.inv_3g_h
        } else {
            0.0
        };
        let de_coupling = 6f64.sqrt() * g * h_ratio;
        for kk in 0..3 {
            for l in 0..3 {
                let col = 3 * kk + l;
                let (d_cp, d_ep) = (sens.d_cp_inv[col], sens.d_eps_p[col]);
                // Qᵀ dF M with dF = s e_k ⊗ e_L: the outer product of row k
                // of Q and row L of M.
                let x = q.row(kk).transpose() * m.row(l) * s;
                let mut db = x + x.transpose();
                if d_cp != Matrix3::zeros() {
                    db += qt_f * d_cp * qt_f.transpose();
                }
                let deps = db.component_mul(&theta) * 0.5;
                let mut dtau_p = self.d_tau_principal_basis(&deps, &step.pr);
                if d_ep != 0.0 {
                    dtau_p += Matrix3::from_diagonal(&step.pr.dir) * (de_coupling * d_ep);
                }
                let dtau = q * dtau_p * qt;
                let mut df_t = Matrix3::zeros();
                df_t[(l, kk)] = s;
                let dp = dtau * f_inv_t - tau_finv_t * df_t * f_inv_t;
                for i in 0..3 {
                    for j in 0..3 {
                        sens.tangent[(3 * i + j, col)] = dp[(i, j)];
                    }
                }
                let Some(gamma) = &gamma else {
                    continue;
                };
                // dεe = C⁻¹ : dτ, dbe = Γ ∘ dεe, dCp⁻¹ = d(F⁻¹ be F⁻ᵀ).
                let tr = dtau_p.trace();
                let deps_e = (dtau_p - Matrix3::identity() * (tr / 3.0)) / (2.0 * g)
                    + Matrix3::identity() * (tr / (9.0 * k_bulk));
                let dbe = q * deps_e.component_mul(gamma) * qt;
                let df = df_t.transpose();
                sens.d_cp_inv[col] = symmetric(
                    &(f_inv * dbe * f_inv_t - f_inv * df * cp_new - cp_new * df_t * f_inv_t),
                );
                // dΔγ = (dq_tr − H dεpₙ)/(3G + H), dq_tr = √6 G N : dε_tr.
                let d_dgamma = if plastic {
                    6f64.sqrt() * g * step.pr.dir.dot(&deps.diagonal()) * step.pr.inv_3g_h
                        - h_ratio * d_ep
                } else {
                    0.0
                };
                sens.d_eps_p[col] = d_ep + d_dgamma;
            }
        }
    }

    /// `dτ = D : dε` with both tensors in the eigenbasis of `be_tr`, where `N`
    /// is diagonal.
    fn d_tau_principal_basis(&self, deps: &Matrix3<f64>, pr: &Principal) -> Matrix3<f64> {
        let tr = deps.trace();
        let dev = deps - Matrix3::identity() * (tr / 3.0);
        let n_dot = pr.dir.dot(&deps.diagonal());
        dev * (2.0 * self.shear * pr.a)
            + Matrix3::identity() * (self.bulk * tr)
            + Matrix3::from_diagonal(&pr.dir) * (pr.c * n_dot)
    }
}

/// Step 1: eigen-decomposition of `be_tr = F Cp⁻¹ Fᵀ` and the trial log strains.
fn trial_state(f: &Matrix3<f64>, cp_inv: &Matrix3<f64>) -> Result<Trial, ReturnError> {
    let be_tr = symmetric(&(f * cp_inv * f.transpose()));
    let (lambda, axes) = symmetric_eigen(&be_tr);
    if lambda.iter().any(|&l| !(l > 0.0 && l.is_finite())) {
        return Err(ReturnError::Return(format!(
            "trial elastic left Cauchy-Green tensor has eigenvalues {:?}",
            lambda.as_slice()
        )));
    }
    Ok(Trial {
        eps: lambda.map(|l| 0.5 * l.ln()),
        lambda,
        axes,
    })
}

/// Γᵢⱼ = (exp 2εᵢ − exp 2εⱼ)/(εᵢ − εⱼ), Γᵢᵢ = 2 exp 2εᵢ: the derivative of
/// `be = exp(2 εe)` in the eigenbasis, evaluated as
/// `2 exp(εᵢ + εⱼ) sinh(d)/d`, `d = εᵢ − εⱼ`, with the series for small `d`.
fn exp_divided_differences(eps: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| {
        let d = eps[i] - eps[j];
        let sinhc = if d.abs() < 1e-4 {
            1.0 + d * d / 6.0
        } else {
            d.sinh() / d
        };
        2.0 * (eps[i] + eps[j]).exp() * sinhc
    })
}

/// The update from `old` that `step` ends.
fn finish(step: Step, old: &PlasticState) -> Update {
    Update {
        tau: step.tau,
        p1: step.p1,
        delta_gamma: step.state.eps_p - old.eps_p,
        state: PlasticState {
            f_prev: old.f,
            ..step.state
        },
    }
}

/// θᵢⱼ = (ln λᵢ − ln λⱼ)/(λᵢ − λⱼ), θᵢᵢ = 1/λᵢ (module docs).
fn log_divided_differences(lambda: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| {
        let (a, b) = (lambda[i], lambda[j]);
        let mean = 0.5 * (a + b);
        let r = (a - b) / (a + b);
        let atanh_over_r = if r.abs() < 1e-4 {
            1.0 + r * r / 3.0 + r.powi(4) / 5.0
        } else {
            r.atanh() / r
        };
        atanh_over_r / mean
    })
}

/// `(A + Aᵀ)/2`: removes round-off asymmetry of products that are symmetric
/// in exact arithmetic.
fn symmetric(a: &Matrix3<f64>) -> Matrix3<f64> {
    (a + a.transpose()) * 0.5
}

/// The equivalent (von Mises) stress of a stress tensor.
pub fn von_mises(s: &Matrix3<f64>) -> f64 {
    let dev = s - Matrix3::identity() * (s.trace() / 3.0);
    (1.5 * dev.norm_squared()).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> J2Hencky {
        J2Hencky::new(&crate::testing::lead())
    }

    /// Central differences of P(F) against the analytic tangent; relative
    /// error in the Frobenius norm.
    fn fd_error(m: &J2Hencky, f: &Matrix3<f64>, old: &PlasticState) -> f64 {
        let exact = m.update_with_tangent(f, old).unwrap().1;
        let h = 1e-6;
        let mut fd = Tangent::zeros();
        for k in 0..3 {
            for l in 0..3 {
                let mut fp = *f;
                let mut fm = *f;
                fp[(k, l)] += h;
                fm[(k, l)] -= h;
                let dp =
                    (m.update(&fp, old).unwrap().p1 - m.update(&fm, old).unwrap().p1) / (2.0 * h);
                for i in 0..3 {
                    for j in 0..3 {
                        fd[(3 * i + j, 3 * k + l)] = dp[(i, j)];
                    }
                }
            }
        }
        (fd - exact).norm() / exact.norm()
    }

    /// `I + scale G` with a fixed, non-symmetric G (rotation and stretch).
    fn general_f(scale: f64) -> Matrix3<f64> {
        let g = Matrix3::new(0.3, 0.3, -0.1, 0.05, -0.4, 0.2, -0.15, 0.1, 0.25);
        Matrix3::identity() + g * scale
    }

    /// A converged plastic history: a prior step with plastic flow.
    fn prior_state(m: &J2Hencky) -> PlasticState {
        m.update(&general_f(0.2), &PlasticState::default())
            .unwrap()
            .state
    }

    #[test]
    fn elastic_tangent_matches_finite_differences() {
        let m = model();
        let f = general_f(0.0002);
        let up = m.update(&f, &PlasticState::default()).unwrap();
        assert_eq!(up.delta_gamma, 0.0, "state meant to be elastic");
        let e = fd_error(&m, &f, &PlasticState::default());
        println!("elastic FD relative error {e:.2e}");
        assert!(e < 1e-6, "{e}");
    }

    #[test]
    fn plastic_tangent_matches_finite_differences() {
        let m = model();
        let old = prior_state(&m);
        assert!(old.eps_p > 0.01);
        let f = general_f(0.25);
        assert!(m.update(&f, &old).unwrap().delta_gamma > 0.0);
        let e = fd_error(&m, &f, &old);
        println!("plastic FD relative error {e:.2e}");
        assert!(e < 1e-6, "{e}");
    }

    /// A prior plastic state reached along `general_f`, and an increment
    /// that turns the strain path (a shear on top of it).
    fn turning_increment(m: &J2Hencky) -> (PlasticState, Matrix3<f64>) {
        let old = prior_state(m);
        let turn = Matrix3::new(0.0, 0.12, 0.0, 0.04, 0.0, -0.06, 0.0, 0.03, -0.05);
        (old, general_f(0.2) + turn)
    }

    /// `F = exp(E(t))` with the deviatoric log strain `E` turning at the
    /// rate `kappa` per unit strain (coaxial, so the exact solution is the
    /// small-strain one in principal log strains).
    fn turning_path(t: f64, kappa: f64) -> Matrix3<f64> {
        let d1 = Vector3::new(1.0, -0.5, -0.5) * (2.0f64 / 3.0).sqrt();
        let d2 = Vector3::new(0.0, 1.0, -1.0) / 2f64.sqrt();
        let e = d1 * ((kappa * t).sin() / kappa) + d2 * ((1.0 - (kappa * t).cos()) / kappa);
        Matrix3::from_diagonal(&e.map(f64::exp))
    }

    /// The deviatoric Kirchhoff stress at `t_end` after increments `dt`
    /// along [`turning_path`], with or without flow continuation.
    fn follow(m: &J2Hencky, dt: f64, kappa: f64, t_end: f64, continuation: bool) -> Matrix3<f64> {
        let n = (t_end / dt).round() as usize;
        let mut state = PlasticState::default();
        let mut tau = Matrix3::zeros();
        for k in 1..=n {
            if continuation && k > 1 {
                state = m.continue_flow(&state, 1.0 / 3.0).unwrap();
            }
            let up = m
                .update(&turning_path(k as f64 * dt, kappa), &state)
                .unwrap();
            state = up.state;
            tau = up.tau;
        }
        tau - Matrix3::identity() * (tau.trace() / 3.0)
    }

    #[test]
    fn flow_continuation_keeps_the_stress_along_a_turning_path() {
        let m = model();
        for kappa in [1.0, 3.0] {
            let exact = follow(&m, 2e-5, kappa, 0.3, false);
            let err = |cont| (follow(&m, 0.03, kappa, 0.3, cont) - exact).norm() / exact.norm();
            let (chord, continued) = (err(false), err(true));
            println!("kappa {kappa}: increments of 0.03, deviatoric stress error {chord:.2e} (chord), {continued:.2e} (continued)");
            // The chord lags by κΔε/2.
            assert!((chord / (0.5 * kappa * 0.03) - 1.0).abs() < 0.1, "{chord}");
            assert!(continued < 0.2 * chord, "{continued} vs {chord}");
        }
    }

    #[test]
    fn flow_continuation_is_exact_on_a_straight_path() {
        // Fₙ + c (Fₙ − Fₙ₋₁) stays on a straight path, which the return
        // follows exactly in any number of steps.
        let m = model();
        let f_at = |t: f64| turning_path(t, 1e-9);
        let mut state = PlasticState::default();
        let mut tau = Matrix3::zeros();
        for k in 1..=10 {
            if k > 1 {
                state = m.continue_flow(&state, 1.0 / 3.0).unwrap();
            }
            let up = m.update(&f_at(0.03 * k as f64), &state).unwrap();
            state = up.state;
            tau = up.tau;
        }
        let one = m.update(&f_at(0.3), &PlasticState::default()).unwrap();
        assert!((tau - one.tau).norm() < 1e-9 * one.tau.norm());
        assert!((state.eps_p - one.state.eps_p).abs() < 1e-12);
    }

    #[test]
    fn substepped_tangent_matches_finite_differences() {
        let m = model().with_substeps(0.02);
        let (old, f) = turning_increment(&m);
        let steps = m.substeps(&f, &old.f).unwrap();
        assert!(steps >= 5, "{steps} sub-steps");
        let e = fd_error(&m, &f, &old);
        println!("{steps} sub-steps: FD relative error {e:.2e}");
        assert!(e < 1e-6, "{e}");
    }

    #[test]
    fn substeps_approach_the_finely_integrated_path() {
        // Reference: the straight F path in 2000 single steps.
        let m = model();
        let (old, f) = turning_increment(&m);
        let n = 2000;
        let mut state = old;
        let mut reference = None;
        for k in 1..=n {
            let fk = old.f + (f - old.f) * (k as f64 / n as f64);
            let up = m.update(&fk, &state).unwrap();
            state = up.state;
            reference = Some(up.tau);
        }
        let reference = reference.unwrap();
        let err = |strain: f64| {
            let up = m.clone().with_substeps(strain).update(&f, &old).unwrap();
            (up.tau - reference).norm() / reference.norm()
        };
        let (one, coarse, fine) = (err(0.0), err(0.04), err(0.01));
        println!("stress error vs 2000 steps: one step {one:.2e}, sub-steps of 0.04 {coarse:.2e}, of 0.01 {fine:.2e}");
        // First order: the error falls with the sub-step size.
        assert!(one > 2e-4, "the increment is meant to be large: {one}");
        assert!(
            coarse < 0.5 * one && fine < 0.5 * coarse,
            "{one} {coarse} {fine}"
        );
    }

    #[test]
    fn first_yield_from_virgin_state_matches_finite_differences() {
        // εp = 0 before the step: dσy/dεp = ∞ at the left end of the bracket.
        let m = model();
        let f = general_f(0.01);
        assert!(m.update(&f, &PlasticState::default()).unwrap().delta_gamma > 0.0);
        let e = fd_error(&m, &f, &PlasticState::default());
        assert!(e < 1e-6, "{e}");
    }

    #[test]
    fn repeated_eigenvalues_undeformed_and_equal_stretch() {
        let m = model();
        // Undeformed: P = 0 and A is the small-strain elasticity tensor.
        let (up, tangent) = m
            .update_with_tangent(&Matrix3::identity(), &PlasticState::default())
            .unwrap();
        assert!(up.p1.norm() < 1e-12);
        let (g, k) = (m.shear, m.bulk);
        let lame = k - 2.0 * g / 3.0;
        for i in 0..3 {
            for j in 0..3 {
                for kk in 0..3 {
                    for l in 0..3 {
                        let d = |a: usize, b: usize| f64::from(u8::from(a == b));
                        let c = lame * d(i, j) * d(kk, l)
                            + g * (d(i, kk) * d(j, l) + d(i, l) * d(j, kk));
                        let a = tangent[(3 * i + j, 3 * kk + l)];
                        assert!((a - c).abs() < 1e-9 * k, "A[{i}{j}{kk}{l}] = {a}, want {c}");
                    }
                }
            }
        }
        // Equal lateral stretches (two equal eigenvalues), elastic and plastic.
        for s in [0.9999_f64, 0.8] {
            let f = Matrix3::from_diagonal(&Vector3::new(1.0 / s.sqrt(), 1.0 / s.sqrt(), s));
            let e = fd_error(&m, &f, &PlasticState::default());
            assert!(e < 1e-6, "stretch {s}: {e}");
        }
    }

    #[test]
    fn tangent_has_major_symmetry() {
        let m = model();
        let old = prior_state(&m);
        let a = m.update_with_tangent(&general_f(0.25), &old).unwrap().1;
        let asym = (a - a.transpose()).norm() / a.norm();
        assert!(asym < 1e-12, "{asym}");
    }

    #[test]
    fn stress_is_on_the_yield_surface_and_plastic_flow_is_isochoric() {
        let m = model();
        let old = prior_state(&m);
        let f = general_f(0.25);
        let up = m.update(&f, &old).unwrap();
        let q = von_mises(&up.tau);
        let sy = m.material.flow_stress(up.state.eps_p);
        assert!((q - sy).abs() < 1e-9 * sy, "q = {q}, sigma_y = {sy}");
        assert!((up.state.cp_inv.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn superposed_rotation_leaves_stress_and_plastic_strain_objective() {
        let m = model();
        let old = prior_state(&m);
        let f = general_f(0.25);
        // 90° about z, then 90° about x.
        let rz = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
        let q = rx * rz;
        let a = m.update(&f, &old).unwrap();
        let b = m.update(&(q * f), &old).unwrap();
        assert!((b.tau - q * a.tau * q.transpose()).norm() < 1e-10 * a.tau.norm());
        assert!((b.state.eps_p - a.state.eps_p).abs() < 1e-14);
        assert!((b.state.cp_inv - a.state.cp_inv).norm() < 1e-12);
    }

    #[test]
    fn inverted_deformation_is_an_error() {
        let f = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -0.5));
        assert!(matches!(
            model().update(&f, &PlasticState::default()),
            Err(ReturnError::Inverted(_))
        ));
    }
}
