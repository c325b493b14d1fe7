//! The solver settings of a model file's `[solver]` table: increments
//! ([`super::stepping`]), Newton and its convergence test
//! ([`super::newton`]), the factorisation ([`super::linear`]) and the
//! predictor and plastic start of an increment ([`super::path`]).
//!
//! Every field is optional; [`SolverSettings::default`] gives the values
//! used when a field is absent. Unknown fields are an error (the model
//! reader names the file and the field).

use super::linear::FactorPrecision;
use serde::{Deserialize, Serialize};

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
    /// With `c > 0` the line search also rejects a step that grows `‖R‖`
    /// beyond `c` times its value (0: the energy test alone;
    /// [`super::newton`], step 3).
    pub line_search_growth: f64,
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
    /// Levenberg–Marquardt damping of Newton's corrections: the first
    /// correction of an increment solves `(K + μ diag K) Δu = −R` with
    /// `μ = damping`, later ones with `μ` adapted to how the last step
    /// went ([`super::newton`], step 2); 0: plain Newton. Absent from the
    /// serialised settings when 0, so that runs without it keep their
    /// inputs' hash.
    #[serde(skip_serializing_if = "is_zero")]
    pub damping: f64,
    /// With `c > 0` the line search also accepts a trial whose `‖R‖` is at
    /// most `c` times the iterate's, whatever its energy slope
    /// ([`super::newton`], step 3): the residual norm is a merit function
    /// of its own, and a correction whose full step removes most of the
    /// residual while its slope `Δu·R` has not fallen (a soft mode, such
    /// as a free sphere's rotation, carried far) is then taken instead of
    /// halved. 0: the energy test alone. Absent from the serialised
    /// settings when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub residual_decrease: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// A [`SolverSettings`] field out of its range: the field's name, its value
/// and the rule it breaks (a reader adds the file and the table).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field {field} = {value}: {rule}")]
pub struct SettingError {
    pub field: &'static str,
    pub value: String,
    pub rule: String,
}

impl SolverSettings {
    /// Every field in its range: steps, tolerances positive and finite,
    /// `min_step ≤ initial_step ≤ max_step`, at least one iteration, the
    /// sub-step strain, the line-search growth and the damping ≥ 0.
    pub fn check(&self) -> Result<(), SettingError> {
        let bad = |field: &'static str, value: &dyn std::fmt::Display, rule: &str| SettingError {
            field,
            value: value.to_string(),
            rule: rule.to_string(),
        };
        for (field, v) in [
            ("initial_step", self.initial_step),
            ("max_step", self.max_step),
            ("min_step", self.min_step),
            ("residual_tol", self.residual_tol),
            ("energy_tol", self.energy_tol),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad(field, &v, "must be a finite number > 0"));
            }
        }
        for (field, v) in [
            ("substep_strain", self.substep_strain),
            ("line_search_growth", self.line_search_growth),
            ("damping", self.damping),
            ("residual_decrease", self.residual_decrease),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(bad(field, &v, "must be a finite number >= 0"));
            }
        }
        if self.max_iterations == 0 {
            return Err(bad("max_iterations", &0, "must be at least 1"));
        }
        if self.min_step > self.initial_step || self.initial_step > self.max_step {
            return Err(bad(
                "initial_step",
                &self.initial_step,
                &format!(
                    "needs min_step ({}) <= initial_step <= max_step ({})",
                    self.min_step, self.max_step
                ),
            ));
        }
        Ok(())
    }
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
            line_search_growth: 0.0,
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
            damping: 0.0,
            residual_decrease: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The defaults pass; each kind of bad field is named with its value.
    #[test]
    fn check_names_the_field_and_the_value() {
        assert_eq!(SolverSettings::default().check(), Ok(()));
        let e = SolverSettings {
            max_step: -1.0,
            ..SolverSettings::default()
        }
        .check()
        .unwrap_err();
        assert_eq!((e.field, e.value.as_str()), ("max_step", "-1"));
        let e = SolverSettings {
            damping: f64::NAN,
            ..SolverSettings::default()
        }
        .check()
        .unwrap_err();
        assert_eq!(e.field, "damping");
        let e = SolverSettings {
            initial_step: 0.5,
            ..SolverSettings::default()
        }
        .check()
        .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("field initial_step = 0.5: needs min_step"),
            "{e}"
        );
        let e = SolverSettings {
            max_iterations: 0,
            ..SolverSettings::default()
        }
        .check()
        .unwrap_err();
        assert_eq!(e.field, "max_iterations");
    }
}
