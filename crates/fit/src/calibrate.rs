//! The calibration of θ = (α1, β1, γ1, δ1, α2) to the FE curves of one
//! material, with its statistics.
//!
//! # Algorithm
//! 1. Check the inputs: at least one curve, one curve per case, one n2.
//! 2. Prepare each case ([`CaseData`]): points with h/R > 0 and ρ ≤ `rho_max`
//!    (the law is singular at ρ = 1; points beyond are left out with a
//!    warning), the S2 integral G, the relative-error floor and case weight.
//! 3. Identifiability: α2 multiplies G, which is 0 on the simple path, so
//!    without a die or hydro curve α2 is held at its start value (warning);
//!    fewer points than free parameters is an error.
//! 4. Multi-start: from each seed (the given starts, else Eq. 11 at the
//!    curves' n2, at n2 = 0 and 1, and with δ1 halved and doubled),
//!    Nelder–Mead (derivative-free, `nelder_mead_iters`) then
//!    Levenberg–Marquardt (`max_iters`); the lowest final cost wins, ties to
//!    the earlier seed.
//! 5. Statistics at the optimum (Jacobian J in q, m points, n free):
//!    s² = Σ r² / (m − n), Cov_q = s² (JᵀJ)⁻¹, Cov_θ = D Cov_q D with
//!    D = diag(dθ/dq) (β1, δ1 for the log parameters); standard errors
//!    √diag Cov_θ and correlations Cov_ij / √(Cov_ii Cov_jj). The condition
//!    number is that of the correlation-scaled JᵀJ.
//! 6. Per case, on the fitted points: RMS and max of the relative error
//!    (F − y)/max(|y|, floor) of the fitted law, and of the paper's law
//!    (Eq. 10 with the coefficients of Eq. 11 at the curves' n2) on the same
//!    points with the same floor, so the two compare like with like.
//! 7. Per case and h/R bin of width [`BIN_WIDTH`] (bin k holds
//!    k·w < h/R ≤ (k+1)·w): the same errors of both laws, to say where along
//!    the path a law misses. A case whose fitted RMS exceeds [`RMS_TARGET`]
//!    gets a warning naming its bins above the target.
//! 8. Unless δ1 is already held, a second fit with δ1 held at
//!    `delta1_held_fit` (the paper's constant δ1 = 8 of Eq. 11) runs first,
//!    with the same settings otherwise; its optimum is also the last start of
//!    the free fit, so the free fit's cost is never above the held one's (a
//!    constrained minimum cannot be lower than the unconstrained one). The
//!    held fit is kept in [`Calibration::delta1_held`].

use crate::curves::{Case, FeCurve};
use crate::levenberg_marquardt::LevenbergMarquardt;
use crate::model::{CaseData, FitProblem, Parametrisation};
use argmin::core::{Executor, State};
use argmin::solver::neldermead::NelderMead;
use densify_law::{HarthongCoefficients, IntegrateError};
use nalgebra::{DMatrix, DVector};
use std::path::PathBuf;

/// Settings of a calibration.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FitSettings {
    /// FE points with ρ above this are left out (the law is singular at 1).
    pub rho_max: f64,
    /// Relative-error floor, as a fraction of each case's largest force.
    pub floor_fraction: f64,
    /// Levenberg–Marquardt iteration limit per start.
    pub max_iters: u64,
    /// Nelder–Mead iteration limit per start.
    pub nelder_mead_iters: u64,
    /// Seeds of the multi-start; empty = the default seeds of step 4.
    pub starts: Vec<HarthongCoefficients>,
    /// Coefficients held at a given value instead of fitted, in the order of
    /// `HarthongCoefficients::NAMES` (e.g. δ1 = 8, constant in the paper's
    /// Eq. 11, which removes the weakest direction of the fit).
    pub hold: [Option<f64>; 5],
    /// δ1 of the second fit of step 8 (δ1 held there); `None` = no second
    /// fit. Ignored when `hold` already fixes δ1.
    pub delta1_held_fit: Option<f64>,
}

/// h/R width of the bins of step 7.
pub const BIN_WIDTH: f64 = 0.2;

/// RMS relative error per case the fitted law should reach over the whole
/// path (step 7's warning otherwise).
pub const RMS_TARGET: f64 = 0.03;

/// δ1 of the paper's Eq. 11 (a constant in n2): the default held value of
/// step 8.
pub const PAPER_DELTA1: f64 = 8.0;

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            rho_max: 0.995,
            floor_fraction: 0.02,
            max_iters: 500,
            nelder_mead_iters: 400,
            starts: Vec::new(),
            hold: [None; 5],
            delta1_held_fit: Some(PAPER_DELTA1),
        }
    }
}

/// Fit quality of one case.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CaseStats {
    pub case: Case,
    pub file: PathBuf,
    /// Points used in the fit.
    pub points: usize,
    /// Points left out (h/R = 0 or ρ > rho_max).
    pub left_out: usize,
    /// Largest h/R used.
    pub x_max: f64,
    pub rms_rel: f64,
    pub max_rel: f64,
    /// Line of `file` where the largest relative error is.
    pub max_rel_line: usize,
    /// RMS and max relative error of the paper's law (Eq. 10, 11 at n2) on
    /// the same points.
    pub paper_rms_rel: f64,
    pub paper_max_rel: f64,
    /// Step 7, bins holding at least one point, in h/R order.
    pub bins: Vec<BinStats>,
}

/// The errors of both laws in one h/R bin of one case (step 7).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BinStats {
    /// The bin is `h_over_r_from < h/R <= h_over_r_to`.
    pub h_over_r_from: f64,
    pub h_over_r_to: f64,
    pub points: usize,
    /// Fitted law.
    pub rms_rel: f64,
    pub max_rel: f64,
    /// Paper law (Eq. 10, 11 at n2).
    pub paper_rms_rel: f64,
    pub paper_max_rel: f64,
}

impl BinStats {
    /// The bin as text, `0.2-0.4`.
    pub fn label(&self) -> String {
        format!("{}-{}", self.h_over_r_from, self.h_over_r_to)
    }
}

/// One start of the multi-start.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StartReport {
    pub seed: HarthongCoefficients,
    pub nelder_mead_cost: f64,
    pub nelder_mead_iterations: u64,
    pub cost: f64,
    pub iterations: u64,
    pub termination: String,
}

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub coefficients: HarthongCoefficients,
    /// Standard errors in the order of `HarthongCoefficients::NAMES`; `None`
    /// for a held parameter or a singular JᵀJ.
    pub std_errors: [Option<f64>; 5],
    /// Correlation matrix of θ, same order and `None` rules.
    pub correlation: [[Option<f64>; 5]; 5],
    /// Which coefficients were fitted.
    pub free: [bool; 5],
    /// Condition number of the correlation-scaled JᵀJ.
    pub condition_number: Option<f64>,
    pub cases: Vec<CaseStats>,
    /// The n2 of the curves' material.
    pub n2: f64,
    /// `½ Σ r²` at the optimum.
    pub cost: f64,
    /// Residual variance s² = Σ r²/(m − n).
    pub residual_variance: f64,
    pub points: usize,
    /// Levenberg–Marquardt iterations of the winning start.
    pub iterations: u64,
    /// Residual and Jacobian evaluations of the winning start.
    pub residual_evaluations: u64,
    pub jacobian_evaluations: u64,
    pub termination: String,
    pub starts: Vec<StartReport>,
    pub warnings: Vec<String>,
    pub settings: FitSettings,
    /// Step 8: the fit with δ1 held (`None` when δ1 was held in this one, or
    /// `delta1_held_fit` is `None`, or that fit failed: see `warnings`).
    pub delta1_held: Option<Box<Calibration>>,
}

impl Calibration {
    /// The correlation of γ1 and δ1 (expected strong).
    pub fn gamma1_delta1_correlation(&self) -> Option<f64> {
        self.correlation[2][3]
    }

    /// Whether coefficient `i` is determined by the data: `None` when it was
    /// held; `Some(false)` when its standard error exceeds half its value
    /// (or there is none: singular JᵀJ), so the value itself means little.
    pub fn determined(&self, i: usize) -> Option<bool> {
        if !self.free[i] {
            return None;
        }
        let value = self.coefficients.to_array()[i];
        Some(self.std_errors[i].is_some_and(|se| se <= 0.5 * value.abs()))
    }

    /// The pair of coefficients with the largest |correlation| (i < j), with
    /// that correlation; `None` without correlations.
    pub fn strongest_correlation(&self) -> Option<(usize, usize, f64)> {
        let mut best: Option<(usize, usize, f64)> = None;
        for i in 0..5 {
            for j in i + 1..5 {
                if let Some(c) = self.correlation[i][j] {
                    if best.is_none_or(|b| c.abs() > b.2.abs()) {
                        best = Some((i, j, c));
                    }
                }
            }
        }
        best
    }
}

/// Errors of a calibration.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("no FE curve to fit")]
    NoCurves,
    #[error("two curves for case `{case}`: {first} and {second}")]
    DuplicateCase {
        case: Case,
        first: PathBuf,
        second: PathBuf,
    },
    #[error(
        "curves of different materials: {first} has n2 = {n2_first}, {second} has n2 = {n2_second}"
    )]
    MixedN2 {
        first: PathBuf,
        n2_first: f64,
        second: PathBuf,
        n2_second: f64,
    },
    #[error(
        "{points} usable points for {parameters} free coefficients: too few to fit ({detail})"
    )]
    TooFewPoints {
        points: usize,
        parameters: usize,
        detail: String,
    },
    #[error("{file}: {source}")]
    Integrate {
        file: PathBuf,
        source: IntegrateError,
    },
    #[error("start {seed:?}: {message}")]
    Solver {
        seed: HarthongCoefficients,
        message: String,
    },
    #[error("bad fit setting `{field}` = {value}: {rule}")]
    Setting {
        field: &'static str,
        value: f64,
        rule: &'static str,
    },
}

/// Calibrate θ to `curves` (module docs), with the δ1-held fit of step 8.
pub fn calibrate(curves: &[FeCurve], settings: &FitSettings) -> Result<Calibration, FitError> {
    check_settings(settings)?;
    let mut held = None;
    let mut held_failure = None;
    if let (None, Some(delta1)) = (settings.hold[3], settings.delta1_held_fit) {
        let mut s = settings.clone();
        s.hold[3] = Some(delta1);
        s.delta1_held_fit = None;
        match fit_once(curves, &s, None) {
            Ok(c) => held = Some(c),
            Err(e) => {
                held_failure = Some(format!("the fit with delta1 held at {delta1} failed: {e}"))
            }
        }
    }
    let mut cal = fit_once(curves, settings, held.as_ref().map(|h| h.coefficients))?;
    cal.warnings.extend(held_failure);
    cal.delta1_held = held.map(Box::new);
    Ok(cal)
}

/// Steps 1–7, with `extra_start` appended to the seeds.
fn fit_once(
    curves: &[FeCurve],
    settings: &FitSettings,
    extra_start: Option<HarthongCoefficients>,
) -> Result<Calibration, FitError> {
    let n2 = check_curves(curves)?;
    let mut warnings = Vec::new();
    let (cases, left_out) = prepare_cases(curves, settings, &mut warnings)?;
    let mut seeds = seeds(settings, n2);
    seeds.extend(extra_start);
    let param = identify(&cases, &seeds[0], &settings.hold, &mut warnings)?;
    let problem = FitProblem { cases, param };
    let (best, starts) = multi_start(&problem, &seeds, settings)?;
    let theta = problem.param.theta(&best.q);
    let stats = statistics(&problem, &theta, &mut warnings);
    best.warn_unconverged("", &mut warnings);
    let paper = HarthongCoefficients::paper(n2).to_array();
    let case_stats: Vec<CaseStats> = problem
        .cases
        .iter()
        .zip(left_out)
        .map(|(c, n)| case_stats(c, n, &theta, &paper))
        .collect();
    warn_on_target(&case_stats, &mut warnings);
    Ok(Calibration {
        coefficients: HarthongCoefficients::from_array(theta),
        std_errors: stats.std_errors,
        correlation: stats.correlation,
        free: std::array::from_fn(|i| problem.param.free.contains(&i)),
        condition_number: stats.condition_number,
        cases: case_stats,
        n2,
        cost: best.cost,
        residual_variance: stats.residual_variance,
        points: problem.len(),
        iterations: best.iterations,
        residual_evaluations: best.residual_evaluations,
        jacobian_evaluations: best.jacobian_evaluations,
        termination: best.termination,
        starts,
        warnings,
        settings: settings.clone(),
        delta1_held: None,
    })
}

pub(crate) fn check_settings(s: &FitSettings) -> Result<(), FitError> {
    let bad = |field, value, rule| Err(FitError::Setting { field, value, rule });
    if !(s.rho_max > 0.0 && s.rho_max < 1.0) {
        return bad("rho_max", s.rho_max, "must lie in (0, 1)");
    }
    if !(s.floor_fraction >= 0.0 && s.floor_fraction < 1.0) {
        return bad("floor_fraction", s.floor_fraction, "must lie in [0, 1)");
    }
    if s.max_iters == 0 {
        return bad("max_iters", 0.0, "must be >= 1");
    }
    if let Some(c) = s.starts.iter().find(|c| !(c.beta1 > 0.0 && c.delta1 > 0.0)) {
        return bad("starts.beta1/delta1", c.beta1.min(c.delta1), "must be > 0");
    }
    for (i, v) in s.hold.iter().enumerate() {
        match v {
            Some(v) if !v.is_finite() => return bad("hold", *v, "must be finite"),
            Some(v) if (i == 1 || i == 3) && *v <= 0.0 => {
                return bad("hold.beta1/delta1", *v, "must be > 0")
            }
            _ => {}
        }
    }
    if let Some(d) = s.delta1_held_fit.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return bad("delta1_held_fit", d, "must be finite and > 0");
    }
    if s.hold.iter().all(Option::is_some) {
        return bad("hold", 5.0, "at least one coefficient must be fitted");
    }
    Ok(())
}

/// Step 1.
pub(crate) fn check_curves(curves: &[FeCurve]) -> Result<f64, FitError> {
    let first = curves.first().ok_or(FitError::NoCurves)?;
    for (i, a) in curves.iter().enumerate() {
        for b in &curves[i + 1..] {
            if a.case == b.case {
                return Err(FitError::DuplicateCase {
                    case: a.case,
                    first: a.file.clone(),
                    second: b.file.clone(),
                });
            }
        }
        if (a.meta.n2 - first.meta.n2).abs() > 1e-12 {
            return Err(FitError::MixedN2 {
                first: first.file.clone(),
                n2_first: first.meta.n2,
                second: a.file.clone(),
                n2_second: a.meta.n2,
            });
        }
    }
    Ok(first.meta.n2)
}

/// Step 2; also returns the number of points left out per case.
pub(crate) fn prepare_cases(
    curves: &[FeCurve],
    settings: &FitSettings,
    warnings: &mut Vec<String>,
) -> Result<(Vec<CaseData>, Vec<usize>), FitError> {
    let mut sorted: Vec<&FeCurve> = curves.iter().collect();
    sorted.sort_by_key(|c| c.case);
    let mut cases = Vec::new();
    let mut left_out = Vec::new();
    for curve in sorted {
        let path = curve.case.path();
        let usable: Vec<(usize, f64, f64)> = curve
            .points
            .iter()
            .filter(|p| p.x > 0.0 && path.rho(p.x) <= settings.rho_max)
            .map(|p| (p.line, p.x, p.force))
            .collect();
        let dense = curve
            .points
            .iter()
            .filter(|p| path.rho(p.x) > settings.rho_max)
            .count();
        if dense > 0 {
            warnings.push(format!(
                "{}: {dense} points with rho > rho_max = {} left out",
                curve.file.display(),
                settings.rho_max
            ));
        }
        if let Some(p) = curve
            .points
            .iter()
            .find(|p| (p.rho - path.rho(p.x)).abs() > 1e-3)
        {
            warnings.push(format!(
                "{}:{}: FE rho = {} differs from the {} path's {:.6} at h/R = {}: is `cell` right?",
                curve.file.display(),
                p.line,
                p.rho,
                path,
                path.rho(p.x),
                p.x
            ));
        }
        left_out.push(curve.points.len() - usable.len());
        let data = CaseData::new(
            curve.case,
            curve.file.clone(),
            &usable,
            settings.rho_max,
            settings.floor_fraction,
        )
        .map_err(|source| FitError::Integrate {
            file: curve.file.clone(),
            source,
        })?;
        cases.push(data);
    }
    Ok((cases, left_out))
}

/// Step 3: which coefficients are free, and the point count check.
fn identify(
    cases: &[CaseData],
    start: &HarthongCoefficients,
    hold: &[Option<f64>; 5],
    warnings: &mut Vec<String>,
) -> Result<Parametrisation, FitError> {
    let mut free: Vec<usize> = (0..4).filter(|&i| hold[i].is_none()).collect();
    let s2_seen = cases.iter().any(|c| c.g.iter().any(|g| *g > 0.0));
    if hold[4].is_none() && s2_seen {
        free.push(4);
    } else if hold[4].is_none() {
        warnings.push(format!(
            "alpha2 cannot be identified from simple compression alone (rho = 0, so S2 = 0): \
             held at {} (the start value); add a die or hydro curve",
            start.alpha2
        ));
    }
    if cases.len() == 1 && free.len() == 5 {
        warnings.push(format!(
            "only one case ({}): S1 and S2 are separated by the shape of a single curve; \
             see the standard errors and correlations",
            cases[0].case
        ));
    }
    for case in Case::ALL {
        if let Some(c) = cases.iter().find(|c| c.case == case && c.x.len() < 3) {
            warnings.push(format!(
                "{}: only {} usable points for case {case}",
                c.file.display(),
                c.x.len()
            ));
        }
    }
    let points: usize = cases.iter().map(|c| c.x.len()).sum();
    if points <= free.len() {
        let detail = cases
            .iter()
            .map(|c| format!("{} {}: {}", c.case, c.file.display(), c.x.len()))
            .collect::<Vec<_>>()
            .join("; ");
        return Err(FitError::TooFewPoints {
            points,
            parameters: free.len(),
            detail,
        });
    }
    Ok(Parametrisation {
        free,
        base: start.to_array(),
    })
}

/// Step 4's seeds.
fn seeds(settings: &FitSettings, n2: f64) -> Vec<HarthongCoefficients> {
    let held = |c: HarthongCoefficients| {
        let mut a = c.to_array();
        for (v, h) in a.iter_mut().zip(settings.hold) {
            *v = h.unwrap_or(*v);
        }
        HarthongCoefficients::from_array(a)
    };
    if !settings.starts.is_empty() {
        return settings.starts.iter().copied().map(held).collect();
    }
    default_seeds(n2).into_iter().map(held).collect()
}

/// Eq. 11 at n2, at n2 = 0 and 1, and with δ1 halved and doubled.
fn default_seeds(n2: f64) -> Vec<HarthongCoefficients> {
    let paper = HarthongCoefficients::paper(n2);
    let with_delta = |d: f64| HarthongCoefficients {
        delta1: paper.delta1 * d,
        ..paper
    };
    vec![
        paper,
        HarthongCoefficients::paper(0.0),
        HarthongCoefficients::paper(1.0),
        with_delta(0.5),
        with_delta(2.0),
    ]
}

/// The result of one start.
pub(crate) struct Optimum {
    pub(crate) q: DVector<f64>,
    pub(crate) cost: f64,
    pub(crate) iterations: u64,
    pub(crate) residual_evaluations: u64,
    pub(crate) jacobian_evaluations: u64,
    pub(crate) termination: String,
}

impl Optimum {
    /// A warning, prefixed by `what` (empty: none), when the solver stopped
    /// for another reason than convergence.
    pub(crate) fn warn_unconverged(&self, what: &str, warnings: &mut Vec<String>) {
        if self.termination != "Solver converged" {
            warnings.push(format!(
                "{what}Levenberg-Marquardt did not converge: {}",
                self.termination
            ));
        }
    }
}

/// Step 4.
fn multi_start(
    problem: &FitProblem,
    seeds: &[HarthongCoefficients],
    settings: &FitSettings,
) -> Result<(Optimum, Vec<StartReport>), FitError> {
    let mut best: Option<Optimum> = None;
    let mut reports = Vec::new();
    for seed in seeds {
        let solver_err = |e: argmin::core::Error| FitError::Solver {
            seed: *seed,
            message: e.to_string(),
        };
        let q0 = problem.param.q(&seed.to_array());
        let (q_nm, nm_cost, nm_iters) =
            nelder_mead(problem, q0, settings.nelder_mead_iters).map_err(solver_err)?;
        let opt = levenberg_marquardt(problem, q_nm, settings.max_iters).map_err(solver_err)?;
        reports.push(StartReport {
            seed: *seed,
            nelder_mead_cost: nm_cost,
            nelder_mead_iterations: nm_iters,
            cost: opt.cost,
            iterations: opt.iterations,
            termination: opt.termination.clone(),
        });
        if best.as_ref().is_none_or(|b| opt.cost < b.cost) {
            best = Some(opt);
        }
    }
    let best = best.ok_or(FitError::NoCurves)?;
    Ok((best, reports))
}

/// Nelder–Mead from `q0`, simplex steps of 10 % (at least 0.1) per coordinate.
fn nelder_mead(
    problem: &FitProblem,
    q0: DVector<f64>,
    max_iters: u64,
) -> Result<(DVector<f64>, f64, u64), argmin::core::Error> {
    if max_iters == 0 {
        let cost = argmin::core::CostFunction::cost(problem, &q0)?;
        return Ok((q0, cost, 0));
    }
    let mut simplex = vec![q0.clone()];
    for k in 0..q0.len() {
        let mut v = q0.clone();
        v[k] += 0.1 * q0[k].abs().max(1.0);
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-14)?;
    let result = Executor::new(problem.clone(), solver)
        .configure(|s| s.max_iters(max_iters))
        .run()?;
    let state = result.state();
    let q = state.get_best_param().cloned().unwrap_or(q0);
    Ok((q, state.get_best_cost(), state.get_iter()))
}

/// Levenberg–Marquardt from `q0` (any least-squares problem in q).
pub(crate) fn levenberg_marquardt<P>(
    problem: &P,
    q0: DVector<f64>,
    max_iters: u64,
) -> Result<Optimum, argmin::core::Error>
where
    P: Clone
        + argmin::core::Operator<Param = DVector<f64>, Output = DVector<f64>>
        + argmin::core::Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>,
{
    let result = Executor::new(problem.clone(), LevenbergMarquardt::new())
        .configure(|s| s.param(q0).max_iters(max_iters))
        .run()?;
    let state = result.state();
    let counts = state.get_func_counts();
    let count = |k: &str| counts.get(k).copied().unwrap_or(0);
    Ok(Optimum {
        q: state
            .get_best_param()
            .cloned()
            .ok_or_else(|| argmin::core::Error::msg("no parameter after the solve"))?,
        cost: state.get_best_cost(),
        iterations: state.get_iter(),
        residual_evaluations: count("operator_count"),
        jacobian_evaluations: count("jacobian_count"),
        termination: state
            .get_termination_reason()
            .map_or("not terminated".to_string(), |r| r.text().to_string()),
    })
}

/// Step 5's numbers.
struct Statistics {
    std_errors: [Option<f64>; 5],
    correlation: [[Option<f64>; 5]; 5],
    condition_number: Option<f64>,
    residual_variance: f64,
}

/// Step 5.
fn statistics(problem: &FitProblem, theta: &[f64; 5], warnings: &mut Vec<String>) -> Statistics {
    let jac = problem.jacobian_at(theta);
    let r = problem.residuals(theta);
    let d = problem.param.dtheta_dq(theta);
    let q = parameter_statistics(&jac, &r, &d, warnings);
    let mut out = Statistics {
        std_errors: [None; 5],
        correlation: [[None; 5]; 5],
        condition_number: q.condition_number,
        residual_variance: q.residual_variance,
    };
    let free = &problem.param.free;
    for (a, &i) in free.iter().enumerate() {
        out.std_errors[i] = q.std_errors[a];
        for (b, &j) in free.iter().enumerate() {
            out.correlation[i][j] = q.correlation[a][b];
        }
    }
    warn_on_coupling(&out.correlation, warnings);
    out
}

/// Step 5 in the free parameters' own order, for any least-squares fit.
pub(crate) struct ParameterStatistics {
    pub std_errors: Vec<Option<f64>>,
    pub correlation: Vec<Vec<Option<f64>>>,
    pub condition_number: Option<f64>,
    pub residual_variance: f64,
}

/// From the Jacobian J (in q), the residuals r and `dθ/dq`:
/// s² = Σ r²/(m − n), Cov_θ = s² D (JᵀJ)⁻¹ D with D = diag(dθ/dq); a
/// warning and no errors when JᵀJ is singular.
pub(crate) fn parameter_statistics(
    jac: &DMatrix<f64>,
    r: &DVector<f64>,
    dtheta_dq: &[f64],
    warnings: &mut Vec<String>,
) -> ParameterStatistics {
    let (m, n) = jac.shape();
    let residual_variance = r.norm_squared() / (m - n) as f64;
    let mut out = ParameterStatistics {
        std_errors: vec![None; n],
        correlation: vec![vec![None; n]; n],
        condition_number: condition_number(jac),
        residual_variance,
    };
    let Some(inv) = (jac.transpose() * jac).cholesky().map(|c| c.inverse()) else {
        warnings.push(
            "J^T J is singular at the optimum: the coefficients are not separately \
             identifiable from these curves; no standard errors"
                .into(),
        );
        return out;
    };
    let d = dtheta_dq;
    let cov = |a: usize, b: usize| residual_variance * d[a] * d[b] * inv[(a, b)];
    for a in 0..n {
        out.std_errors[a] = Some(cov(a, a).sqrt());
        for b in 0..n {
            out.correlation[a][b] = Some(cov(a, b) / (cov(a, a) * cov(b, b)).sqrt());
        }
    }
    out
}

/// Condition number of the correlation-scaled JᵀJ (column-normalised J).
fn condition_number(jac: &DMatrix<f64>) -> Option<f64> {
    let mut scaled = jac.clone();
    for mut col in scaled.column_iter_mut() {
        let norm = col.norm();
        if norm == 0.0 {
            return None;
        }
        col /= norm;
    }
    let sv = scaled.singular_values();
    let (max, min) = (sv.max(), sv.min());
    (min > 0.0).then(|| (max / min).powi(2))
}

/// Warn about every pair with |correlation| > 0.95.
fn warn_on_coupling(corr: &[[Option<f64>; 5]; 5], warnings: &mut Vec<String>) {
    let names = HarthongCoefficients::NAMES;
    for i in 0..5 {
        for j in i + 1..5 {
            if let Some(c) = corr[i][j].filter(|c| c.abs() > 0.95) {
                warnings.push(format!(
                    "{} and {} are strongly coupled (correlation {c:.4}): their individual \
                     values are poorly determined, their combination well",
                    names[i], names[j]
                ));
            }
        }
    }
}

/// RMS and max of |e|, and the index of the max (0 when empty).
pub fn error_summary(errors: &[f64]) -> (f64, f64, usize) {
    let n = errors.len().max(1) as f64;
    let (imax, max) = errors
        .iter()
        .enumerate()
        .fold((0, 0.0_f64), |(bi, bv), (i, e)| {
            if e.abs() > bv {
                (i, e.abs())
            } else {
                (bi, bv)
            }
        });
    (
        (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
        max,
        imax,
    )
}

/// Bin index of step 7: k with k·w < x ≤ (k+1)·w (a 1e-9 tolerance keeps a
/// point on an edge, 0.6 = 3 × 0.2 in floating point, in the lower bin).
fn bin_index(x: f64) -> usize {
    ((x / BIN_WIDTH - 1e-9).ceil() - 1.0).max(0.0) as usize
}

/// Steps 6 and 7 for one case: fitted θ and the paper's θ.
fn case_stats(c: &CaseData, left_out: usize, theta: &[f64; 5], paper: &[f64; 5]) -> CaseStats {
    case_stats_of_errors(
        c,
        left_out,
        &c.relative_errors(theta),
        &c.relative_errors(paper),
    )
}

/// Steps 6 and 7 for one case from the relative errors of the fitted law
/// and of the paper's law at its points.
pub(crate) fn case_stats_of_errors(
    c: &CaseData,
    left_out: usize,
    errors: &[f64],
    paper_errors: &[f64],
) -> CaseStats {
    let (rms_rel, max_rel, imax) = error_summary(errors);
    let (paper_rms_rel, paper_max_rel, _) = error_summary(paper_errors);
    let mut bins = Vec::new();
    let mut start = 0;
    while start < errors.len() {
        let k = bin_index(c.x[start]);
        let end = start
            + c.x[start..]
                .iter()
                .take_while(|&&x| bin_index(x) == k)
                .count();
        let (rms, max, _) = error_summary(&errors[start..end]);
        let (p_rms, p_max, _) = error_summary(&paper_errors[start..end]);
        let edge = |k: usize| (k as f64 * BIN_WIDTH * 1e9).round() / 1e9;
        bins.push(BinStats {
            h_over_r_from: edge(k),
            h_over_r_to: edge(k + 1),
            points: end - start,
            rms_rel: rms,
            max_rel: max,
            paper_rms_rel: p_rms,
            paper_max_rel: p_max,
        });
        start = end;
    }
    CaseStats {
        case: c.case,
        file: c.file.clone(),
        points: errors.len(),
        left_out,
        x_max: c.x.last().copied().unwrap_or(0.0),
        rms_rel,
        max_rel,
        max_rel_line: c.lines.get(imax).copied().unwrap_or(0),
        paper_rms_rel,
        paper_max_rel,
        bins,
    }
}

/// Step 7's warning: every case whose fitted RMS exceeds [`RMS_TARGET`],
/// with its bins above the target.
fn warn_on_target(cases: &[CaseStats], warnings: &mut Vec<String>) {
    for c in cases.iter().filter(|c| c.rms_rel > RMS_TARGET) {
        let over: Vec<String> = c
            .bins
            .iter()
            .filter(|b| b.rms_rel > RMS_TARGET)
            .map(|b| format!("{} at {:.2} %", b.label(), 100.0 * b.rms_rel))
            .collect();
        warnings.push(format!(
            "the fitted Eq. 10 misses the {:.0} % RMS target on case {}: {:.2} % RMS over \
             0 < h/R <= {:.3}; h/R bins above the target: {}",
            100.0 * RMS_TARGET,
            c.case,
            100.0 * c.rms_rel,
            c.x_max,
            if over.is_empty() {
                "none".to_string()
            } else {
                over.join(", ")
            }
        ));
    }
}

#[cfg(test)]
pub(crate) mod tests {

    #[test]
    fn an_unconverged_optimum_is_a_named_warning_and_a_converged_one_none() {
        let mut o = Optimum {
            q: DVector::zeros(1),
            cost: 0.0,
            iterations: 3,
            residual_evaluations: 3,
            jacobian_evaluations: 3,
            termination: "Solver converged".into(),
        };
        let mut w = vec![];
        o.warn_unconverged("power-decay: ", &mut w);
        assert!(w.is_empty());
        o.termination = "Maximum number of iterations reached".into();
        o.warn_unconverged("power-decay: ", &mut w);
        assert_eq!(
            w,
            ["power-decay: Levenberg-Marquardt did not converge: Maximum number of iterations reached"]
        );
    }
    use super::*;
    use crate::curves::{FePoint, RunMeta};
    use densify_law::{integrate_path, Harthong, StiffnessCap};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A θ away from Eq. 11 (and from every default seed).
    pub(crate) fn truth() -> HarthongCoefficients {
        HarthongCoefficients {
            alpha1: 0.9,
            beta1: 2.2,
            gamma1: 5.5,
            delta1: 6.5,
            alpha2: 11.0,
        }
    }

    /// FE-like curves of `case` from the law itself (direct integration of
    /// Eq. 10, or of another form, by the law crate), 40 points up to ρ = 0.98 (h/R = 0.6 for
    /// simple), times (1 + u) with u uniform in ±`noise`.
    pub(crate) fn synthetic(
        theta: impl Into<densify_law::LawCoefficients>,
        case: Case,
        n2: f64,
        noise: f64,
        seed: u64,
    ) -> FeCurve {
        let path = case.path();
        let x_max = path.x_at_rho(0.98).unwrap_or(0.6);
        let xs: Vec<f64> = (1..=40).map(|i| x_max * i as f64 / 40.0).collect();
        let law = Harthong::new(theta, StiffnessCap::None);
        let curve = integrate_path(&law, path, &xs, 0.999).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let points = curve
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| FePoint {
                line: i + 2,
                x: p.x,
                rho: p.rho,
                force: p.force * (1.0 + noise * rng.gen_range(-1.0..=1.0)),
            })
            .collect();
        FeCurve {
            file: format!("synthetic/{case}/curve.csv").into(),
            case,
            meta: RunMeta {
                cell: path.name().into(),
                material: Some("synthetic".into()),
                k2: 20.5,
                n2,
                radius: 5.0,
                mesh: None,
                stop_reason: None,
            },
            points,
        }
    }

    pub(crate) fn all_cases(theta: HarthongCoefficients, noise: f64) -> Vec<FeCurve> {
        Case::ALL
            .iter()
            .enumerate()
            .map(|(i, &c)| synthetic(theta, c, 0.24, noise, 7 + i as u64))
            .collect()
    }

    fn rel_err(a: &HarthongCoefficients, b: &HarthongCoefficients) -> [f64; 5] {
        let (a, b) = (a.to_array(), b.to_array());
        std::array::from_fn(|i| (a[i] - b[i]).abs() / b[i].abs())
    }

    fn sci(v: &[f64]) -> String {
        v.iter()
            .map(|e| format!("{e:.1e}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// LM alone (no Nelder–Mead), from Eq. 11 at n2 = 0.24 (10–25 % away) and
    /// from a start 2–3× away: exact recovery.
    #[test]
    fn recovers_exact_coefficients_from_a_distant_start() {
        let far = HarthongCoefficients {
            alpha1: 0.3,
            beta1: 1.0,
            gamma1: 15.0,
            delta1: 16.0,
            alpha2: 30.0,
        };
        for start in [HarthongCoefficients::paper(0.24), far] {
            let settings = FitSettings {
                nelder_mead_iters: 0,
                starts: vec![start],
                ..FitSettings::default()
            };
            let fit = calibrate(&all_cases(truth(), 0.0), &settings).unwrap();
            let err = rel_err(&fit.coefficients, &truth());
            eprintln!(
                "exact from {start:?}: rel errors [{}], {} LM iterations",
                sci(&err),
                fit.iterations
            );
            assert!(
                err.iter().all(|e| *e < 1e-6),
                "{err:?} after {} its",
                fit.iterations
            );
            assert!(fit.iterations < 100, "{} iterations", fit.iterations);
            assert!(fit.cases.iter().all(|c| c.max_rel < 1e-6));
            assert_eq!(fit.termination, "Solver converged");
        }
    }

    /// δ1 held at its true value: the other four are recovered exactly from a
    /// start away from the truth, δ1 stays put and is reported as not fitted.
    #[test]
    fn held_coefficient_stays_and_the_rest_are_recovered() {
        let settings = FitSettings {
            hold: [None, None, None, Some(truth().delta1), None],
            ..FitSettings::default()
        };
        let fit = calibrate(&all_cases(truth(), 0.0), &settings).unwrap();
        assert_eq!(fit.coefficients.delta1, truth().delta1);
        assert_eq!(fit.free, [true, true, true, false, true]);
        assert!(fit.std_errors[3].is_none());
        assert!(fit.delta1_held.is_none(), "no second fit when δ1 is held");
        let err = rel_err(&fit.coefficients, &truth());
        assert!(err.iter().all(|e| *e < 1e-6), "{err:?}");
        let bad = FitSettings {
            hold: [None, Some(-1.0), None, None, None],
            ..FitSettings::default()
        };
        assert!(calibrate(&all_cases(truth(), 0.0), &bad).is_err());
    }

    /// 1 % noise: every coefficient within 3 standard errors and 10 %.
    #[test]
    fn recovers_noisy_coefficients_within_their_standard_errors() {
        let fit = calibrate(&all_cases(truth(), 0.01), &FitSettings::default()).unwrap();
        let (got, want) = (fit.coefficients.to_array(), truth().to_array());
        eprintln!(
            "1 % noise: rel errors [{}], se {:.3?}, gamma1-delta1 {:?}, {} LM its, cases {:?}",
            sci(&rel_err(&fit.coefficients, &truth())),
            fit.std_errors,
            fit.gamma1_delta1_correlation(),
            fit.iterations,
            fit.cases
                .iter()
                .map(|c| (c.rms_rel, c.max_rel))
                .collect::<Vec<_>>()
        );
        for i in 0..5 {
            let se = fit.std_errors[i].unwrap();
            let err = (got[i] - want[i]).abs();
            assert!(
                err < 3.0 * se + 1e-12,
                "{}: {err} vs se {se}",
                HarthongCoefficients::NAMES[i]
            );
            assert!(
                err < 0.1 * want[i].abs(),
                "{}: {err}",
                HarthongCoefficients::NAMES[i]
            );
        }
        for c in &fit.cases {
            assert!(c.rms_rel < 0.01 && c.max_rel < 0.02, "{c:?}");
        }
        let rho = fit.gamma1_delta1_correlation().unwrap();
        assert!(rho.abs() > 0.5, "gamma1-delta1 correlation {rho}");
    }

    /// Step 8 on 1 % noisy curves of a θ with δ1 = 6.5: the second fit keeps
    /// δ1 at 8 exactly, reports it as held, and its cost is not below the
    /// free fit's (nor is its error on the data much better).
    #[test]
    fn delta1_held_fit_holds_8_and_costs_at_least_the_free_fit() {
        let fit = calibrate(&all_cases(truth(), 0.01), &FitSettings::default()).unwrap();
        let held = fit.delta1_held.as_deref().expect("second fit");
        assert_eq!(held.coefficients.delta1, 8.0);
        assert_eq!(held.free, [true, true, true, false, true]);
        assert_eq!(held.std_errors[3], None);
        assert!(held.std_errors[0].is_some() && held.correlation[0][1].is_some());
        assert!(held.delta1_held.is_none());
        assert!(held.cost >= fit.cost, "{} < {}", held.cost, fit.cost);
        assert_eq!(held.settings.hold[3], Some(8.0));
        eprintln!(
            "delta1 held: cost {:.4e} vs free {:.4e}, theta {:?}",
            held.cost, fit.cost, held.coefficients
        );
        // The free fit had the held optimum among its starts.
        let last = fit.starts.last().unwrap();
        assert_eq!(last.seed, held.coefficients);
        let none = FitSettings {
            delta1_held_fit: None,
            ..FitSettings::default()
        };
        let alone = calibrate(&all_cases(truth(), 0.01), &none).unwrap();
        assert!(alone.delta1_held.is_none());
        assert_eq!(alone.starts.len(), fit.starts.len() - 1);
        let bad = FitSettings {
            delta1_held_fit: Some(0.0),
            ..FitSettings::default()
        };
        let e = calibrate(&all_cases(truth(), 0.0), &bad).unwrap_err();
        assert!(e.to_string().contains("delta1_held_fit"), "{e}");
    }

    /// The paper-law errors and the bins of steps 6–7 on a six-point simple
    /// curve made by hand: y = k·F_paper with F_paper written out here
    /// (n2 = 0: α1 = 0.97, β1 = 1.75, γ1 = 11, δ1 = 8; S2 = 0 on the simple
    /// path), so each paper-law relative error is exactly 1/k − 1.
    #[test]
    fn paper_law_errors_and_bins_match_a_hand_computation() {
        let f =
            |x: f64| 0.97 * ((1.75 * x).exp() - 1.0) / 1.75 + 11.0 * (1.0 - (-8.0 * x).exp()) / 8.0;
        let xs = [0.1, 0.2, 0.3, 0.5, 0.7, 0.9];
        let ks = [1.1, 0.95, 1.1, 0.95, 1.02, 1.0];
        let path = Case::Simple.path();
        let curve = FeCurve {
            file: "hand/simple/curve.csv".into(),
            case: Case::Simple,
            meta: RunMeta {
                cell: path.name().into(),
                material: None,
                k2: 20.5,
                n2: 0.0,
                radius: 5.0,
                mesh: None,
                stop_reason: None,
            },
            points: xs
                .iter()
                .zip(ks)
                .enumerate()
                .map(|(i, (&x, k))| FePoint {
                    line: i + 2,
                    x,
                    rho: path.rho(x),
                    force: k * f(x),
                })
                .collect(),
        };
        let fit = calibrate(&[curve], &FitSettings::default()).unwrap();
        let c = &fit.cases[0];
        // Smallest force 0.86 is far above the floor 0.02 · 3.5.
        let e: Vec<f64> = ks.iter().map(|k| 1.0 / k - 1.0).collect();
        let rms = (e.iter().map(|v| v * v).sum::<f64>() / 6.0).sqrt();
        assert!(
            (c.paper_rms_rel - rms).abs() < 1e-12,
            "{} vs {rms}",
            c.paper_rms_rel
        );
        assert!((c.paper_max_rel - (1.0 - 1.0 / 1.1)).abs() < 1e-12);
        let b = &c.bins;
        let edges: Vec<(f64, f64, usize)> = b
            .iter()
            .map(|b| (b.h_over_r_from, b.h_over_r_to, b.points))
            .collect();
        assert_eq!(
            edges,
            [
                (0.0, 0.2, 2),
                (0.2, 0.4, 1),
                (0.4, 0.6, 1),
                (0.6, 0.8, 1),
                (0.8, 1.0, 1)
            ]
        );
        assert_eq!(b[1].label(), "0.2-0.4");
        let first = ((e[0] * e[0] + e[1] * e[1]) / 2.0).sqrt();
        assert!((b[0].paper_rms_rel - first).abs() < 1e-12);
        assert!((b[4].paper_rms_rel - 0.0).abs() < 1e-12);
        assert!((b[3].paper_max_rel - (1.0 - 1.0 / 1.02)).abs() < 1e-12);
        // The fitted law's bins recombine into its case RMS.
        let sum: f64 = b.iter().map(|b| b.rms_rel.powi(2) * b.points as f64).sum();
        assert!(((sum / 6.0).sqrt() - c.rms_rel).abs() < 1e-12);
    }

    /// A standard error above half the value marks a coefficient as not
    /// determined; a held one is neither; no standard error is not determined.
    #[test]
    fn not_determined_when_the_standard_error_exceeds_half_the_value() {
        let mut fit = calibrate(&all_cases(truth(), 0.01), &FitSettings::default()).unwrap();
        assert!(
            (0..5).all(|i| fit.determined(i) == Some(true)),
            "{:?}",
            fit.std_errors
        );
        fit.coefficients.alpha1 = 0.0014;
        fit.std_errors[0] = Some(0.0038);
        assert_eq!(fit.determined(0), Some(false));
        fit.coefficients.beta1 = 12.7;
        fit.std_errors[1] = Some(5.2); // 41 %: determined, if poorly
        assert_eq!(fit.determined(1), Some(true));
        fit.coefficients.gamma1 = -4.0;
        fit.std_errors[2] = Some(2.01);
        assert_eq!(fit.determined(2), Some(false));
        fit.std_errors[4] = None;
        assert_eq!(fit.determined(4), Some(false));
        fit.free[3] = false;
        assert_eq!(fit.determined(3), None);
    }

    #[test]
    fn bins_put_edge_points_in_the_lower_bin() {
        assert_eq!(bin_index(0.05), 0);
        assert_eq!(bin_index(0.2), 0);
        assert_eq!(bin_index(0.2 + 1e-6), 1);
        assert_eq!(bin_index(3.0 * 0.2), 2);
        assert_eq!(bin_index(1.0), 4);
        assert_eq!(bin_index(1.05), 5);
    }

    /// 10 % noise cannot be fitted to 3 % RMS: the warning names the case
    /// and its bins.
    #[test]
    fn missing_the_rms_target_is_a_warning_naming_case_and_bins() {
        let fit = calibrate(&all_cases(truth(), 0.1), &FitSettings::default()).unwrap();
        let w: Vec<&String> = fit
            .warnings
            .iter()
            .filter(|w| w.contains("misses the 3 % RMS target on case"))
            .collect();
        assert_eq!(w.len(), 3, "{:?}", fit.warnings);
        assert!(
            w[0].contains("case simple") && w[0].contains("0-0.2 at "),
            "{}",
            w[0]
        );
        let quiet = calibrate(&all_cases(truth(), 0.01), &FitSettings::default()).unwrap();
        assert!(!quiet.warnings.iter().any(|w| w.contains("RMS target")));
    }

    #[test]
    fn same_input_gives_the_same_bits() {
        let curves = all_cases(truth(), 0.01);
        let a = calibrate(&curves, &FitSettings::default()).unwrap();
        let b = calibrate(&curves, &FitSettings::default()).unwrap();
        let bits = |c: &Calibration| c.coefficients.to_array().map(f64::to_bits);
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(a.cost.to_bits(), b.cost.to_bits());
    }

    #[test]
    fn simple_alone_holds_alpha2_and_says_why() {
        let curves = vec![synthetic(truth(), Case::Simple, 0.24, 0.0, 1)];
        let fit = calibrate(&curves, &FitSettings::default()).unwrap();
        assert_eq!(fit.free, [true, true, true, true, false]);
        assert_eq!(fit.std_errors[4], None);
        assert_eq!(
            fit.coefficients.alpha2,
            HarthongCoefficients::paper(0.24).alpha2
        );
        assert!(fit
            .warnings
            .iter()
            .any(|w| w.contains("alpha2 cannot be identified")));
        let err = rel_err(&fit.coefficients, &truth());
        assert!(err[..4].iter().all(|e| *e < 1e-6), "{err:?}");
    }

    #[test]
    fn too_few_points_and_duplicates_are_errors() {
        let mut c = synthetic(truth(), Case::Die, 0.24, 0.0, 1);
        c.points.truncate(5);
        let e = calibrate(&[c], &FitSettings::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("5 usable points for 5 free coefficients"), "{e}");

        let d = synthetic(truth(), Case::Die, 0.24, 0.0, 1);
        let e = calibrate(&[d.clone(), d], &FitSettings::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("two curves for case `die`"), "{e}");
        let e = calibrate(&[], &FitSettings::default()).unwrap_err();
        assert!(matches!(e, FitError::NoCurves));
    }

    #[test]
    fn one_case_only_is_flagged() {
        let curves = vec![synthetic(truth(), Case::Hydro, 0.24, 0.0, 1)];
        let fit = calibrate(&curves, &FitSettings::default()).unwrap();
        assert!(
            fit.warnings
                .iter()
                .any(|w| w.contains("only one case (hydro)")),
            "{:?}",
            fit.warnings
        );
    }
}
