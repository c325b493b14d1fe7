//! The n2 family of the `power-decay` form (crate `law`, [`crate::power_decay`]):
//! its coefficients fitted at every n2 of the family, and functional forms in
//! n2, as the paper's Eq. 11 does for Eq. 10 ([`crate::family`]).
//!
//! # Functional forms
//! Each coefficient θ_k of (a, m, b, c, α2, c2) is a function of n2 of one of
//! four shapes, with constants named after the coefficient (`a0`, `a1`, …):
//!
//! ```text
//! constant    θ = p0
//! linear      θ = p0 + p1 n2
//! quadratic   θ = p0 + p1 n2 + p2 n2²
//! rational    θ = p0 + p1 n2/(1 + p2 n2)        (Eq. 11's γ1 shape: p2 = f)
//! ```
//!
//! The rational shape is Eq. 11's `e/(1 + f n2) − g` written so that p2 = 0
//! is the linear shape and p0 is the value at n2 = 0. The shapes chosen, by
//! measurement on the FE family of lead's elasticity (docs/notes/law_forms.md,
//! 2026-12-25: the simplest shapes whose constants are all determined in the
//! joint fit of step 6, each simplification tried leaving a constant
//! undetermined or raising the cost), are [`POWER_DECAY_SHAPES`]:
//!
//! ```text
//! a  = a0 + a1 n2/(1 + a2 n2)      m  = m0 + m1 n2      b  = b0
//! c  = c0 + c1 n2                  α2 = alpha20 + alpha21 n2 + alpha22 n2²
//! c2 = c20 + c21 n2
//! ```
//!
//! Two fits of these forms are made. Like Eq. 11, each form fitted to the
//! per-n2 coefficients (step 2); but the per-n2 optima of this form do not
//! move smoothly with n2 (on the FE family they change branch between n2
//! 0.24 and 0.5: b < 0 < c below, c < 0 < b above, each branch 15–150 %
//! costlier on the other side), and the six coefficients of a member are
//! strongly coupled (a–m above 0.99), so forms fitted one coefficient at a
//! time make a law far from the curves. The family's forms are therefore
//! those of step 6: all the constants fitted at once to every member's FE
//! curves, from step 2's forms.
//!
//! # Algorithm
//! 1. Every member of the family (one n2, its simple, die and hydrostatic
//!    curves) is fitted by [`calibrate_power_decay`], the calibration's own
//!    fit of the form, with its standard errors.
//! 2. Each coefficient's shape is fitted to the members' values by least
//!    squares, residual `shape(n2_i) − θ_k(n2_i)` (unweighted, as Eq. 11's
//!    forms), by the crate's Levenberg–Marquardt. Starts: the shape is linear
//!    in p0, p1 (and p2 for the quadratic), so the start is their linear
//!    least-squares solve; for the rational shape, that solve for each p2 of
//!    [`RATIONAL_P2_GRID`], the [`RATIONAL_STARTS`] lowest costs run, the
//!    lowest final cost wins.
//! 3. Standard errors of the constants: s² = Σ r²/(N − p) over the N members
//!    and p constants, Cov = s² (JᵀJ)⁻¹ at the optimum; none when N = p (the
//!    shape interpolates, nothing is left to measure the scatter) or JᵀJ is
//!    singular. A constant is determined when its standard error is at most
//!    half its value; the ones that are not are listed with the reason (and
//!    a rational form whose pole is at the edge of the n2 range is noted).
//! 4. Every shape is also fitted to every coefficient the same way (the
//!    candidates), so step 2's choice can be checked on each run: RMS misfit
//!    and which constants are determined.
//! 5. The law of step 2's forms at each member's n2 against that member's FE
//!    curves: RMS and max relative error per case on the fitted points, as in
//!    step 1, beside the member's own fit.
//! 6. Joint fit: the constants of all six forms at once, residuals the
//!    members' weighted relative errors of step 1 with θ = forms(n2), by the
//!    same Levenberg–Marquardt from step 2's constants; Jacobian
//!    ∂r/∂p = ∂r/∂θ_k · ∂θ_k/∂p (the member's closed-form one times the
//!    shape's gradient). Standard errors as step 3 with s² over all the
//!    members' points; errors per member and case as step 5.

use crate::calibrate::{
    levenberg_marquardt, parameter_statistics, prepare_cases, CaseStats, FitSettings,
};
use crate::curves::FeCurve;
use crate::family::FamilyError;
use crate::power_decay::{
    calibrate_power_decay, power_decay_case_stats, PowerDecayCalibration, PowerDecayProblem,
};
use argmin::core::{Error, Jacobian, Operator};
use densify_law::PowerDecayCoefficients;
use nalgebra::{DMatrix, DVector};

/// A functional form's shape in n2 (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    Constant,
    Linear,
    Quadratic,
    Rational,
}

/// The shapes of (a, m, b, c, α2, c2), chosen by measurement (module docs).
pub const POWER_DECAY_SHAPES: [Shape; 6] = [
    Shape::Rational,
    Shape::Linear,
    Shape::Constant,
    Shape::Linear,
    Shape::Quadratic,
    Shape::Linear,
];

/// p2 values the rational shape starts from (step 2); all keep
/// `1 + p2 n2 > 0` on 0 ≤ n2 ≤ 1.
pub const RATIONAL_P2_GRID: [f64; 9] = [-0.9, -0.5, 0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0];

/// A rational form whose `1 + p2 n2` falls below this on the family's n2
/// range has its pole at the range's edge (a note, step 3).
pub const RATIONAL_POLE_MARGIN: f64 = 0.1;

/// Levenberg–Marquardt iteration limit of a form's fit.
const FORM_MAX_ITERS: u64 = 500;

impl Shape {
    pub const ALL: [Shape; 4] = [
        Shape::Constant,
        Shape::Linear,
        Shape::Quadratic,
        Shape::Rational,
    ];

    /// Number of constants.
    pub fn constants(self) -> usize {
        match self {
            Shape::Constant => 1,
            Shape::Linear => 2,
            Shape::Quadratic | Shape::Rational => 3,
        }
    }

    /// The form as text for coefficient `name`, e.g. `a = a0 + a1 n2`.
    pub fn text(self, name: &str) -> String {
        let p = |i: usize| format!("{name}{i}");
        match self {
            Shape::Constant => format!("{name} = {}", p(0)),
            Shape::Linear => format!("{name} = {} + {} n2", p(0), p(1)),
            Shape::Quadratic => format!("{name} = {} + {} n2 + {} n2^2", p(0), p(1), p(2)),
            Shape::Rational => format!("{name} = {} + {} n2/(1 + {} n2)", p(0), p(1), p(2)),
        }
    }

    /// Value and gradient w.r.t. the constants `p` at `n`.
    pub fn eval(self, p: &[f64], n: f64) -> (f64, Vec<f64>) {
        match self {
            Shape::Constant => (p[0], vec![1.0]),
            Shape::Linear => (p[0] + p[1] * n, vec![1.0, n]),
            Shape::Quadratic => (p[0] + p[1] * n + p[2] * n * n, vec![1.0, n, n * n]),
            Shape::Rational => {
                let q = 1.0 + p[2] * n;
                (
                    p[0] + p[1] * n / q,
                    vec![1.0, n / q, -p[1] * n * n / (q * q)],
                )
            }
        }
    }
}

/// One shape fitted to per-n2 values: residuals `shape(n2_i) − value_i`.
#[derive(Debug, Clone)]
struct ShapeProblem {
    shape: Shape,
    n2: Vec<f64>,
    values: Vec<f64>,
}

impl ShapeProblem {
    fn residuals(&self, p: &[f64]) -> DVector<f64> {
        let r = self
            .n2
            .iter()
            .zip(&self.values)
            .map(|(&n, v)| self.shape.eval(p, n).0 - v);
        DVector::from_iterator(self.n2.len(), r)
    }

    fn jacobian_at(&self, p: &[f64]) -> DMatrix<f64> {
        let rows: Vec<Vec<f64>> = self.n2.iter().map(|&n| self.shape.eval(p, n).1).collect();
        DMatrix::from_fn(rows.len(), p.len(), |i, j| rows[i][j])
    }

    /// Step 2's starts, lowest cost first.
    fn starts(&self) -> Vec<Vec<f64>> {
        let linear = |p2: f64, cols: usize| -> Option<Vec<f64>> {
            let mut p = vec![0.0; self.shape.constants()];
            if self.shape == Shape::Rational {
                p[2] = p2;
            }
            let jac = self.jacobian_at(&p).columns(0, cols).into_owned();
            let zero = self.residuals(&p);
            let lin = jac.svd(true, true).solve(&(-zero), 1e-12).ok()?;
            p[..cols].copy_from_slice(lin.as_slice());
            Some(p)
        };
        match self.shape {
            Shape::Rational => {
                let mut scored: Vec<(f64, Vec<f64>)> = RATIONAL_P2_GRID
                    .iter()
                    .filter_map(|&p2| linear(p2, 2))
                    .map(|p| (self.residuals(&p).norm_squared(), p))
                    .filter(|(c, _)| c.is_finite())
                    .collect();
                scored.sort_by(|x, y| x.0.total_cmp(&y.0));
                scored.into_iter().map(|s| s.1).collect()
            }
            s => linear(0.0, s.constants()).into_iter().collect(),
        }
    }
}

impl Operator for ShapeProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(self.residuals(p.as_slice()))
    }
}

impl Jacobian for ShapeProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        Ok(self.jacobian_at(p.as_slice()))
    }
}

/// How many rational starts Levenberg–Marquardt runs from (step 2).
pub const RATIONAL_STARTS: usize = 3;

/// One coefficient's functional form, fitted (steps 2–3).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FittedForm {
    /// The coefficient's name (`PowerDecayCoefficients::NAMES`).
    pub coefficient: &'static str,
    pub shape: Shape,
    /// The form as text, e.g. `m = m0 + m1 n2`.
    pub form: String,
    /// The constants' names, e.g. `["m0", "m1"]`.
    pub names: Vec<String>,
    pub constants: Vec<f64>,
    /// Standard errors of the constants (step 3; `None`: not measurable).
    pub std_errors: Vec<Option<f64>>,
    /// Whether each constant's standard error is at most half its value.
    pub determined: Vec<bool>,
    /// RMS of form − per-n2 value over the members.
    pub rms: f64,
    /// RMS relative to the mean |value| of the members.
    pub rms_rel: f64,
    pub iterations: u64,
    pub termination: String,
    /// The constants not determined and why, a rational pole at the edge of
    /// the n2 range, a solver that did not converge (empty when none).
    pub notes: Vec<String>,
}

impl FittedForm {
    /// The form's value at `n2`.
    pub fn at(&self, n2: f64) -> f64 {
        self.shape.eval(&self.constants, n2).0
    }

    /// Whether every constant is determined.
    pub fn all_determined(&self) -> bool {
        self.determined.iter().all(|d| *d)
    }
}

/// Step 3's note on a rational form whose pole `n2 = −1/p2` is at the edge
/// of (or inside) the family's n2 range.
fn pole_note(coefficient: &str, shape: Shape, p: &[f64], n2: &[f64]) -> Option<String> {
    let n_max = n2.iter().fold(0.0_f64, |m, n| m.max(*n));
    (shape == Shape::Rational && 1.0 + p[2] * n_max < RATIONAL_POLE_MARGIN).then(|| {
        format!(
            "the pole n2 = -1/{coefficient}2 = {:.4} is at the edge of the family \
             (largest n2 {n_max}): the form follows one member's curvature",
            -1.0 / p[2]
        )
    })
}

/// Steps 2–3 for coefficient `coefficient` of `shape` on `(n2, value)` pairs.
pub fn fit_shape(
    coefficient: &'static str,
    shape: Shape,
    members: &[(f64, f64)],
) -> Result<FittedForm, FamilyError> {
    let form = shape.text(coefficient);
    if members.len() < shape.constants() {
        return Err(FamilyError::TooFewMembersFor {
            form,
            needed: shape.constants(),
            got: members.len(),
        });
    }
    let fail = |message: String| FamilyError::PowerDecayForm {
        form: shape.text(coefficient),
        message,
    };
    if let Some((n, v)) = members
        .iter()
        .find(|(n, v)| !(n.is_finite() && v.is_finite()))
    {
        return Err(fail(format!("non-finite member value {v} at n2 = {n}")));
    }
    let problem = ShapeProblem {
        shape,
        n2: members.iter().map(|m| m.0).collect(),
        values: members.iter().map(|m| m.1).collect(),
    };
    let starts = problem.starts();
    let take = if shape == Shape::Rational {
        RATIONAL_STARTS
    } else {
        1
    };
    let mut best: Option<crate::calibrate::Optimum> = None;
    for start in starts.into_iter().take(take) {
        let opt = levenberg_marquardt(&problem, DVector::from_vec(start), FORM_MAX_ITERS)
            .map_err(|e| fail(e.to_string()))?;
        if best.as_ref().is_none_or(|b| opt.cost < b.cost) {
            best = Some(opt);
        }
    }
    let best = best.ok_or_else(|| fail("no start: the linear solve failed".into()))?;
    let p: Vec<f64> = best.q.iter().copied().collect();
    let r = problem.residuals(&p);
    let n = members.len();
    let mut notes = Vec::new();
    let std_errors = if n > p.len() {
        let stats = parameter_statistics(
            &problem.jacobian_at(&p),
            &r,
            &vec![1.0; p.len()],
            &mut notes,
        );
        stats.std_errors
    } else {
        notes.push(format!(
            "{n} n2 values for {} constants: the form interpolates the members, no \
             degrees of freedom are left for standard errors",
            p.len()
        ));
        vec![None; p.len()]
    };
    let names: Vec<String> = (0..p.len()).map(|i| format!("{coefficient}{i}")).collect();
    let determined: Vec<bool> = p
        .iter()
        .zip(&std_errors)
        .map(|(v, se)| se.is_some_and(|se| se <= 0.5 * v.abs()))
        .collect();
    for ((name, (v, se)), d) in names.iter().zip(p.iter().zip(&std_errors)).zip(&determined) {
        if let (false, Some(se)) = (d, se) {
            notes.push(format!(
                "{name} = {v:.4e} ± {se:.2e}: standard error above half the value \
                 (the members do not separate it from 0 at this scatter)"
            ));
        }
    }
    notes.extend(pole_note(coefficient, shape, &p, &problem.n2));
    best.warn_unconverged("", &mut notes);
    let rms = (r.norm_squared() / n as f64).sqrt();
    let mean_abs = problem.values.iter().map(|v| v.abs()).sum::<f64>() / n as f64;
    Ok(FittedForm {
        coefficient,
        shape,
        form,
        names,
        constants: p,
        std_errors,
        determined,
        rms,
        rms_rel: if mean_abs > 0.0 { rms / mean_abs } else { rms },
        iterations: best.iterations,
        termination: best.termination,
        notes,
    })
}

/// The six forms of the family (step 2), in the order of
/// `PowerDecayCoefficients::NAMES`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PowerDecayForms {
    pub forms: Vec<FittedForm>,
}

impl PowerDecayForms {
    /// The coefficients of the forms at `n2`.
    pub fn at(&self, n2: f64) -> PowerDecayCoefficients {
        PowerDecayCoefficients::from_array(std::array::from_fn(|i| self.forms[i].at(n2)))
    }

    /// Every form's notes: the constants not determined with the reason, a
    /// rational pole at the edge of the n2 range, a solver that did not
    /// converge.
    pub fn undetermined(&self) -> Vec<String> {
        self.forms
            .iter()
            .flat_map(|f| f.notes.iter().map(move |n| format!("{}: {n}", f.form)))
            .collect()
    }
}

/// Steps 2–3 with `shapes` on the members' `(n2, coefficients)`.
pub fn fit_power_decay_forms(
    members: &[(f64, PowerDecayCoefficients)],
    shapes: &[Shape; 6],
) -> Result<PowerDecayForms, FamilyError> {
    let forms = PowerDecayCoefficients::NAMES
        .iter()
        .zip(shapes)
        .enumerate()
        .map(|(k, (name, &shape))| {
            let pairs: Vec<(f64, f64)> =
                members.iter().map(|(n, c)| (*n, c.to_array()[k])).collect();
            fit_shape(name, shape, &pairs)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(PowerDecayForms { forms })
}

/// Step 4: every shape on every coefficient; a shape that cannot be fitted
/// (too few members, solver failure) is left out with its reason.
pub fn candidate_forms(
    members: &[(f64, PowerDecayCoefficients)],
) -> (Vec<FittedForm>, Vec<String>) {
    let (mut fitted, mut skipped) = (Vec::new(), Vec::new());
    for (k, name) in PowerDecayCoefficients::NAMES.iter().enumerate() {
        let pairs: Vec<(f64, f64)> = members.iter().map(|(n, c)| (*n, c.to_array()[k])).collect();
        for shape in Shape::ALL {
            match fit_shape(name, shape, &pairs) {
                Ok(f) => fitted.push(f),
                Err(e) => skipped.push(e.to_string()),
            }
        }
    }
    (fitted, skipped)
}

/// Step 6's least-squares problem: every member's weighted relative errors
/// (as in its own fit) with θ(n2) given by the forms, in all their constants.
#[derive(Debug, Clone)]
struct JointProblem {
    members: Vec<(f64, PowerDecayProblem)>,
    shapes: [Shape; 6],
}

impl JointProblem {
    /// Where each coefficient's constants start in the parameter vector.
    fn offsets(&self) -> [usize; 7] {
        let mut o = [0; 7];
        for k in 0..6 {
            o[k + 1] = o[k] + self.shapes[k].constants();
        }
        o
    }

    /// θ at `n2` and each coefficient's gradient in its own constants.
    fn theta(&self, p: &[f64], n2: f64) -> ([f64; 6], Vec<Vec<f64>>) {
        let o = self.offsets();
        let (mut theta, mut grads) = ([0.0; 6], Vec::with_capacity(6));
        for k in 0..6 {
            let (v, g) = self.shapes[k].eval(&p[o[k]..o[k + 1]], n2);
            theta[k] = v;
            grads.push(g);
        }
        (theta, grads)
    }

    fn rows(&self) -> usize {
        self.members.iter().map(|(_, m)| m.len()).sum()
    }

    fn residuals(&self, p: &[f64]) -> DVector<f64> {
        let mut r = Vec::with_capacity(self.rows());
        for (n2, m) in &self.members {
            r.extend(m.residuals(&self.theta(p, *n2).0).iter().copied());
        }
        DVector::from_vec(r)
    }

    fn jacobian_at(&self, p: &[f64]) -> DMatrix<f64> {
        let o = self.offsets();
        let mut jac = DMatrix::zeros(self.rows(), o[6]);
        let mut row = 0;
        for (n2, m) in &self.members {
            let (theta, grads) = self.theta(p, *n2);
            let j = m.jacobian_at(&theta);
            for i in 0..j.nrows() {
                for k in 0..6 {
                    for (c, g) in grads[k].iter().enumerate() {
                        jac[(row + i, o[k] + c)] = j[(i, k)] * g;
                    }
                }
            }
            row += j.nrows();
        }
        jac
    }
}

impl Operator for JointProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, p: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(self.residuals(p.as_slice()))
    }
}

impl Jacobian for JointProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, p: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        Ok(self.jacobian_at(p.as_slice()))
    }
}

/// Levenberg–Marquardt iteration limit of step 6.
const JOINT_MAX_ITERS: u64 = 2000;

/// Step 6's result: the forms with the constants and standard errors of the
/// joint fit (`rms` of each form still against the per-n2 fits).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JointForms {
    pub forms: PowerDecayForms,
    /// `½ Σ r²` over every member's points, at the start (step 2's forms)
    /// and at the optimum.
    pub start_cost: f64,
    pub cost: f64,
    pub points: usize,
    pub condition_number: Option<f64>,
    pub iterations: u64,
    pub termination: String,
    pub warnings: Vec<String>,
}

/// Step 6 from step 2's `start` forms on the members' `(n2, curves)`;
/// returns the forms and, per member, their errors per case.
fn fit_joint(
    groups: &[(f64, &[FeCurve])],
    settings: &FitSettings,
    start: &PowerDecayForms,
    pairs: &[(f64, PowerDecayCoefficients)],
) -> Result<(JointForms, Vec<Vec<CaseStats>>), FamilyError> {
    let mut left_outs = Vec::new();
    let mut members = Vec::new();
    for &(n2, curves) in groups {
        let (cases, left_out) = prepare_cases(curves, settings, &mut Vec::new())
            .map_err(|source| FamilyError::PowerDecayFit { n2, source })?;
        left_outs.push(left_out);
        members.push((n2, PowerDecayProblem::new(cases)));
    }
    let shapes: [Shape; 6] = std::array::from_fn(|k| start.forms[k].shape);
    let problem = JointProblem { members, shapes };
    let fail = |message: String| FamilyError::PowerDecayForm {
        form: "the joint fit of the six forms".into(),
        message,
    };
    let p0: Vec<f64> = start
        .forms
        .iter()
        .flat_map(|f| f.constants.iter().copied())
        .collect();
    if problem.rows() <= p0.len() {
        return Err(fail(format!(
            "{} points for {} constants",
            problem.rows(),
            p0.len()
        )));
    }
    let start_cost = 0.5 * problem.residuals(&p0).norm_squared();
    let opt = levenberg_marquardt(&problem, DVector::from_vec(p0), JOINT_MAX_ITERS)
        .map_err(|e| fail(e.to_string()))?;
    let p: Vec<f64> = opt.q.iter().copied().collect();
    let mut warnings = Vec::new();
    opt.warn_unconverged("", &mut warnings);
    let stats = parameter_statistics(
        &problem.jacobian_at(&p),
        &problem.residuals(&p),
        &vec![1.0; p.len()],
        &mut warnings,
    );
    let o = problem.offsets();
    let forms = start
        .forms
        .iter()
        .enumerate()
        .map(|(k, f)| {
            let constants = p[o[k]..o[k + 1]].to_vec();
            let std_errors = stats.std_errors[o[k]..o[k + 1]].to_vec();
            let determined: Vec<bool> = constants
                .iter()
                .zip(&std_errors)
                .map(|(v, se)| se.is_some_and(|se| se <= 0.5 * v.abs()))
                .collect();
            let mut notes = Vec::new();
            for ((name, (v, se)), d) in f
                .names
                .iter()
                .zip(constants.iter().zip(&std_errors))
                .zip(&determined)
            {
                if !d {
                    let se = se.map_or("none".into(), |s| format!("{s:.2e}"));
                    notes.push(format!(
                        "{name} = {v:.4e} ± {se}: standard error above half the value \
                         (joint fit: the curves do not separate it from 0 given the \
                         other constants)"
                    ));
                }
            }
            let n2s: Vec<f64> = pairs.iter().map(|(n, _)| *n).collect();
            notes.extend(pole_note(f.coefficient, f.shape, &constants, &n2s));
            let misfit: Vec<f64> = pairs
                .iter()
                .map(|(n, c)| f.shape.eval(&constants, *n).0 - c.to_array()[k])
                .collect();
            let rms = (misfit.iter().map(|d| d * d).sum::<f64>() / misfit.len() as f64).sqrt();
            let mean_abs = pairs
                .iter()
                .map(|(_, c)| c.to_array()[k].abs())
                .sum::<f64>()
                / pairs.len() as f64;
            FittedForm {
                rms,
                rms_rel: if mean_abs > 0.0 { rms / mean_abs } else { rms },
                constants,
                std_errors,
                determined,
                iterations: opt.iterations,
                termination: opt.termination.clone(),
                notes,
                ..f.clone()
            }
        })
        .collect();
    let forms = PowerDecayForms { forms };
    let cases = problem
        .members
        .iter()
        .zip(&left_outs)
        .map(|((n2, m), left_out)| m.case_stats(*n2, left_out, &forms.at(*n2).to_array()))
        .collect();
    Ok((
        JointForms {
            forms,
            start_cost,
            cost: opt.cost,
            points: problem.rows(),
            condition_number: stats.condition_number,
            iterations: opt.iterations,
            termination: opt.termination,
            warnings,
        },
        cases,
    ))
}

/// One member's power-decay fit and the forms' law on its curves.
#[derive(Debug, Clone, PartialEq)]
pub struct PowerDecayMember {
    pub n2: f64,
    pub calibration: PowerDecayCalibration,
    /// Step 5: the forms' coefficients at this n2 on the member's curves.
    pub forms_cases: Vec<CaseStats>,
    /// The same for step 6's joint forms.
    pub joint_cases: Vec<CaseStats>,
}

/// The power-decay side of the family (steps 1–5).
#[derive(Debug, Clone, PartialEq)]
pub struct PowerDecayFamily {
    /// Sorted by n2, as the Eq. 10 members.
    pub members: Vec<PowerDecayMember>,
    pub forms: PowerDecayForms,
    /// Step 6: the same shapes refined together on the FE curves.
    pub joint: JointForms,
    pub candidates: Vec<FittedForm>,
    /// Candidates that could not be fitted, with the reason.
    pub candidates_skipped: Vec<String>,
}

/// Steps 1–5 on the members' `(n2, curves)`, sorted by n2.
pub fn fit_power_decay_family(
    groups: &[(f64, &[FeCurve])],
    settings: &FitSettings,
) -> Result<PowerDecayFamily, FamilyError> {
    let members = groups
        .iter()
        .map(|&(n2, curves)| {
            calibrate_power_decay(curves, settings)
                .map(|c| (n2, curves, c))
                .map_err(|source| FamilyError::PowerDecayFit { n2, source })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let pairs: Vec<(f64, PowerDecayCoefficients)> = members
        .iter()
        .map(|(n, _, c)| (*n, c.coefficients))
        .collect();
    let forms = fit_power_decay_forms(&pairs, &POWER_DECAY_SHAPES)?;
    let (candidates, candidates_skipped) = candidate_forms(&pairs);
    let (joint, joint_cases) = fit_joint(groups, settings, &forms, &pairs)?;
    let members = members
        .into_iter()
        .zip(joint_cases)
        .map(|((n2, curves, calibration), joint_cases)| {
            let forms_cases = power_decay_case_stats(curves, settings, &forms.at(n2))
                .map_err(|source| FamilyError::PowerDecayFit { n2, source })?;
            Ok(PowerDecayMember {
                n2,
                calibration,
                forms_cases,
                joint_cases,
            })
        })
        .collect::<Result<Vec<_>, FamilyError>>()?;
    Ok(PowerDecayFamily {
        members,
        forms,
        joint,
        candidates,
        candidates_skipped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::tests::synthetic;
    use crate::curves::Case;
    use crate::family::{fit_family, Reference};

    /// Known forms of the committed shapes (constants in the order of
    /// `PowerDecayCoefficients::NAMES`), near the coefficients the power-decay
    /// fit recovers from exact curves (`power_decay` tests).
    fn truth() -> [Vec<f64>; 6] {
        [
            vec![4.0, -2.0, 1.0],
            vec![0.1, 0.2],
            vec![-1.2],
            vec![3.0, -1.0],
            vec![11.0, 4.0, -6.0],
            vec![0.6, 0.4],
        ]
    }

    fn truth_at(n2: f64) -> PowerDecayCoefficients {
        let t = truth();
        PowerDecayCoefficients::from_array(std::array::from_fn(|k| {
            POWER_DECAY_SHAPES[k].eval(&t[k], n2).0
        }))
    }

    const N2S: [f64; 6] = [0.0, 0.1, 0.24, 0.5, 0.8, 1.0];

    #[test]
    fn shape_gradients_match_finite_differences() {
        let p = [0.7, -1.3, 0.9];
        for shape in Shape::ALL {
            let p = &p[..shape.constants()];
            for n in [0.0, 0.3, 1.0] {
                let (_, g) = shape.eval(p, n);
                for (j, gj) in g.iter().enumerate() {
                    let h = 1e-6;
                    let (mut a, mut b) = (p.to_vec(), p.to_vec());
                    a[j] += h;
                    b[j] -= h;
                    let fd = (shape.eval(&a, n).0 - shape.eval(&b, n).0) / (2.0 * h);
                    assert!((fd - gj).abs() < 1e-8, "{shape:?} n {n} p{j}: {fd} {gj}");
                }
            }
        }
        // p2 = 0: the rational shape is the linear one.
        let (r, _) = Shape::Rational.eval(&[1.5, -0.5, 0.0], 0.7);
        assert_eq!(r, Shape::Linear.eval(&[1.5, -0.5], 0.7).0);
    }

    /// Each shape's exact values with a little scatter: the constants come back
    /// to within their standard errors, which are small and all determined.
    #[test]
    fn each_shape_recovers_its_constants() {
        let truth = [
            (Shape::Constant, vec![2.0]),
            (Shape::Linear, vec![2.0, -1.5]),
            (Shape::Quadratic, vec![2.0, -1.5, 0.8]),
            (Shape::Rational, vec![18.0, -30.0, 1.2]),
        ];
        for (shape, p) in truth {
            let wiggle = [1e-4, -2e-4, 1.5e-4, -1e-4, 0.5e-4, -1.5e-4];
            let pairs: Vec<(f64, f64)> = N2S
                .iter()
                .zip(wiggle)
                .map(|(&n, w)| (n, shape.eval(&p, n).0 + w))
                .collect();
            let f = fit_shape("x", shape, &pairs).unwrap();
            assert_eq!(f.names[0], "x0");
            assert!(f.all_determined() && f.notes.is_empty(), "{f:?}");
            for ((got, want), se) in f.constants.iter().zip(&p).zip(&f.std_errors) {
                let se = se.unwrap();
                assert!(
                    (got - want).abs() < 4.0 * se + 1e-9,
                    "{shape:?}: {got} {want} ± {se}"
                );
                assert!(se < 1e-2 * want.abs(), "{shape:?}: {se}");
            }
            assert!(f.rms < 2e-4 && f.rms > 0.0, "{shape:?}: {}", f.rms);
        }
    }

    #[test]
    fn a_form_needs_enough_members_and_says_when_it_only_interpolates() {
        let pairs = [(0.0, 1.0), (0.5, 2.0)];
        let e = fit_shape("c2", Shape::Quadratic, &pairs)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c2 = c20 + c21 n2 + c22 n2^2") && e.contains("at least 3"),
            "{e}"
        );
        let f = fit_shape("c2", Shape::Linear, &pairs).unwrap();
        assert!((f.constants[0] - 1.0).abs() < 1e-12 && (f.constants[1] - 2.0).abs() < 1e-12);
        assert!(f.std_errors.iter().all(Option::is_none) && !f.all_determined());
        assert!(
            f.notes[0].contains("no degrees of freedom"),
            "{:?}",
            f.notes
        );
        let e = fit_shape(
            "a",
            Shape::Linear,
            &[(0.0, 1.0), (0.5, f64::NAN), (1.0, 2.0)],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("a = a0 + a1 n2") && e.contains("NaN") && e.contains("0.5"),
            "{e}"
        );
    }

    /// Values that jump at the largest n2: the rational form's pole moves to
    /// the edge of the range, and the fit says so.
    #[test]
    fn a_pole_at_the_edge_of_the_range_is_noted() {
        let pairs: Vec<(f64, f64)> = N2S
            .iter()
            .map(|&n| (n, 1.0 + n / (1.0 - 0.97 * n)))
            .collect();
        let f = fit_shape("alpha2", Shape::Rational, &pairs).unwrap();
        assert!((f.constants[2] + 0.97).abs() < 1e-6, "{:?}", f.constants);
        assert!(f.notes.iter().any(|n| n.contains("pole")), "{:?}", f.notes);
    }

    /// Exact curves of the known forms at every n2 of [`N2S`].
    fn family_curves() -> Vec<(f64, Vec<FeCurve>)> {
        N2S.iter()
            .enumerate()
            .map(|(i, &n2)| {
                let curves = Case::ALL
                    .into_iter()
                    .enumerate()
                    .map(|(j, case)| synthetic(truth_at(n2), case, n2, 0.0, (10 * i + j) as u64))
                    .collect();
                (n2, curves)
            })
            .collect()
    }

    /// The truth's forms with every constant moved by `factor`.
    fn moved_forms(factor: f64) -> PowerDecayForms {
        let pairs: Vec<_> = N2S.iter().map(|&n| (n, truth_at(n))).collect();
        let mut forms = fit_power_decay_forms(&pairs, &POWER_DECAY_SHAPES).unwrap();
        for f in &mut forms.forms {
            f.constants.iter_mut().for_each(|c| *c *= factor);
        }
        forms
    }

    #[test]
    fn the_joint_jacobian_matches_finite_differences() {
        let family = family_curves();
        let members = family
            .iter()
            .map(|(n2, curves)| {
                let (cases, _) =
                    prepare_cases(curves, &FitSettings::default(), &mut Vec::new()).unwrap();
                (*n2, PowerDecayProblem::new(cases))
            })
            .collect();
        let problem = JointProblem {
            members,
            shapes: POWER_DECAY_SHAPES,
        };
        let p: Vec<f64> = moved_forms(1.05)
            .forms
            .iter()
            .flat_map(|f| f.constants.clone())
            .collect();
        let jac = problem.jacobian_at(&p);
        let errors =
            crate::levenberg_marquardt::jacobian_errors(&p, |x| problem.residuals(x), &jac);
        for (k, worst) in errors.iter().enumerate() {
            assert!(*worst < 1e-5, "constant {k}: {worst:e}");
        }
    }

    /// From forms 10 % off, the joint fit comes back to the truth on exact
    /// curves, with small, determined standard errors.
    #[test]
    fn the_joint_fit_recovers_the_forms_from_a_moved_start() {
        let family = family_curves();
        let groups: Vec<(f64, &[FeCurve])> =
            family.iter().map(|(n, c)| (*n, c.as_slice())).collect();
        let pairs: Vec<_> = N2S.iter().map(|&n| (n, truth_at(n))).collect();
        let start = moved_forms(1.1);
        let (joint, cases) = fit_joint(&groups, &FitSettings::default(), &start, &pairs).unwrap();
        assert!(joint.start_cost > 1e-3 && joint.cost < 1e-12, "{joint:?}");
        for (f, want) in joint.forms.forms.iter().zip(truth()) {
            for (got, want) in f.constants.iter().zip(&want) {
                assert!(
                    (got - want).abs() < 1e-6 * want.abs(),
                    "{}: {:?}",
                    f.form,
                    f.constants
                );
            }
            assert!(f.all_determined() && f.notes.is_empty(), "{f:?}");
            assert!(f.rms < 1e-6, "{}: {}", f.form, f.rms);
        }
        assert_eq!(cases.len(), 6);
        assert!(cases.iter().flatten().all(|c| c.rms_rel < 1e-6));
    }

    /// The whole chain on exact curves of known forms: every member's fit,
    /// both fits of the forms and the forms' law on the curves come back to
    /// the truth.
    #[test]
    fn a_family_of_known_forms_is_recovered() {
        let curves: Vec<FeCurve> = N2S
            .iter()
            .enumerate()
            .flat_map(|(i, &n2)| {
                Case::ALL.into_iter().enumerate().map(move |(j, case)| {
                    synthetic(truth_at(n2), case, n2, 0.0, (10 * i + j) as u64)
                })
            })
            .collect();
        let family = fit_family(curves, Reference::default(), &FitSettings::default()).unwrap();
        let pd = &family.power_decay;
        assert_eq!(pd.members.len(), 6);
        for m in &pd.members {
            let (got, want) = (
                m.calibration.coefficients.to_array(),
                truth_at(m.n2).to_array(),
            );
            for k in 0..6 {
                assert!(
                    (got[k] - want[k]).abs() < 1e-5 * want[k].abs(),
                    "n2 {} {}: {} {}",
                    m.n2,
                    PowerDecayCoefficients::NAMES[k],
                    got[k],
                    want[k]
                );
            }
            assert!(m.calibration.cases.iter().all(|c| c.rms_rel < 1e-6));
            assert!(
                m.forms_cases.iter().all(|c| c.rms_rel < 1e-5),
                "{:?}",
                m.forms_cases
            );
            assert!(
                m.joint_cases.iter().all(|c| c.rms_rel < 1e-6),
                "{:?}",
                m.joint_cases
            );
        }
        for (forms, tol) in [(&pd.forms, 1e-4), (&pd.joint.forms, 1e-5)] {
            for (k, (f, want)) in forms.forms.iter().zip(truth()).enumerate() {
                assert_eq!(f.shape, POWER_DECAY_SHAPES[k]);
                for (got, want) in f.constants.iter().zip(&want) {
                    assert!(
                        (got - want).abs() < tol * want.abs().max(0.1),
                        "{}: {:?} {want:?}",
                        f.form,
                        f.constants
                    );
                }
                assert!(f.rms < 1e-4, "{}: {}", f.form, f.rms);
            }
        }
        assert!(pd.joint.cost <= pd.joint.start_cost && pd.joint.cost < 1e-10);
        // Every candidate shape was tried on every coefficient; the committed
        // one fits its coefficient's values to round-off.
        assert_eq!(pd.candidates.len(), 6 * Shape::ALL.len());
        assert!(pd.candidates_skipped.is_empty());
        for (k, name) in PowerDecayCoefficients::NAMES.iter().enumerate() {
            let chosen = pd
                .candidates
                .iter()
                .find(|c| c.coefficient == *name && c.shape == POWER_DECAY_SHAPES[k])
                .unwrap();
            assert!(chosen.rms < 1e-4, "{name}: {}", chosen.rms);
        }
    }
}
