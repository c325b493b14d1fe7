//! The fit of the `power-decay` law form ([`densify_law::power_decay`]) to
//! the same FE unit-cell curves, by the same measure and solver as Eq. 10's
//! ([`crate::calibrate`]).
//!
//! # The model
//! Along a path ρ = ρ(x) with ρ0 = ρ(0), θ = (a, m, b, c, α2, c2):
//!
//! ```text
//! F(x)/(K2R²) = a P(m, b, x) + c x²/2 + α2 G(x; c2),
//! P(m, b, x)  = ∫₀ˣ ξ^m e^{bξ} dξ                      (series, densify_law::power_exp_integral)
//! G(x; c2)    = ∫₀ˣ g(ξ) e^{−c2 ξ} dξ,   g = max(0, ρ − ρ0)²/(1 − ρ)
//! ```
//!
//! G is a quadrature fixed once per case: 5-point Gauss–Legendre on
//! sub-intervals of at most [`SUBINTERVAL`] in h/R between consecutive FE
//! points, so that `G = Σ_n w_n g(ξ_n) e^{−c2 ξ_n}` over the nodes below x.
//! The Jacobian is closed-form: `∂F/∂a = P`, `∂F/∂m = a ∂P/∂m`,
//! `∂F/∂b = a ∂P/∂b`, `∂F/∂c = x²/2`, `∂F/∂α2 = G`,
//! `∂F/∂c2 = −α2 Σ_n w_n g(ξ_n) ξ_n e^{−c2 ξ_n}`. The optimiser works on θ
//! itself (q = θ).
//!
//! # Algorithm
//! 1. Steps 1–2 of [`crate::calibrate`]: the same points, floors and case
//!    weights. S2 needs a die or hydrostatic curve (else an error).
//! 2. Starts: F is linear in (a, c, α2), so for each (m, b, c2) of a grid
//!    (m ∈ {0.05, 0.1, 0.2}, b ∈ {−2, −1, 0, 1}, c2 ∈ {0, 0.75, 1.5}) the
//!    best (a, c, α2) is a linear least-squares solve; the [`STARTS`] best
//!    of the grid start Levenberg–Marquardt; the lowest final cost wins
//!    (ties to the earlier grid point).
//! 3. Statistics as step 5 of [`crate::calibrate`]; per case and h/R bin the
//!    errors of this form beside the paper's Eq. 10 (Eq. 11 at n2) on the
//!    same points.

use crate::calibrate::{
    case_stats_of_errors, check_curves, check_settings, levenberg_marquardt, parameter_statistics,
    prepare_cases, CaseStats, FitError, FitSettings,
};
use crate::curves::FeCurve;
use crate::model::CaseData;
use argmin::core::{CostFunction, Error, Jacobian, Operator};
use densify_law::{power_exp_integral, CellPath, HarthongCoefficients, PowerDecayCoefficients};
use nalgebra::{DMatrix, DVector};

/// Largest h/R width of one Gauss–Legendre sub-interval of G.
pub const SUBINTERVAL: f64 = 0.0025;

/// How many grid starts Levenberg–Marquardt runs from (step 2).
pub const STARTS: usize = 3;

/// Nodes and weights of 5-point Gauss–Legendre on [−1, 1].
const GAUSS_5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// The quadrature of G of one case: node ξ_n and `w_n g(ξ_n)`; the nodes
/// below FE point i are `0..ends[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct S2Nodes {
    pub xi: Vec<f64>,
    pub weighted_g: Vec<f64>,
    pub ends: Vec<usize>,
}

impl S2Nodes {
    /// The nodes along `path` for the sorted points `xs` (module docs).
    pub fn new(path: CellPath, xs: &[f64]) -> Self {
        let rho0 = path.rho(0.0);
        let g = |x: f64| {
            let rho = path.rho(x);
            let d = (rho - rho0).max(0.0);
            if d == 0.0 {
                0.0
            } else {
                d * d / (1.0 - rho)
            }
        };
        let (mut xi, mut weighted_g, mut ends) = (Vec::new(), Vec::new(), Vec::new());
        let mut from = 0.0;
        for &to in xs {
            let pieces = ((to - from) / SUBINTERVAL).ceil().max(1.0) as usize;
            let h = (to - from) / pieces as f64;
            for k in 0..pieces {
                let mid = from + (k as f64 + 0.5) * h;
                for (t, w) in GAUSS_5 {
                    let x = mid + 0.5 * h * t;
                    xi.push(x);
                    weighted_g.push(0.5 * h * w * g(x));
                }
            }
            ends.push(xi.len());
            from = to;
        }
        Self {
            xi,
            weighted_g,
            ends,
        }
    }

    /// `(G, ∫ g ξ e^{−c2 ξ})` at every point.
    pub fn integrals(&self, c2: f64) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(self.ends.len());
        let (mut g, mut gx, mut n) = (0.0, 0.0, 0);
        for &end in &self.ends {
            while n < end {
                let e = self.weighted_g[n] * (-c2 * self.xi[n]).exp();
                g += e;
                gx += e * self.xi[n];
                n += 1;
            }
            out.push((g, gx));
        }
        out
    }
}

/// The least-squares problem of the form: the cases' weighted relative
/// errors in θ = (a, m, b, c, α2, c2).
#[derive(Debug, Clone, PartialEq)]
pub struct PowerDecayProblem {
    pub cases: Vec<(CaseData, S2Nodes)>,
}

impl PowerDecayProblem {
    /// The cases of `data`, each with its quadrature of G.
    pub fn new(data: Vec<CaseData>) -> Self {
        let cases = data
            .into_iter()
            .map(|c| {
                let nodes = S2Nodes::new(c.case.path(), &c.x);
                (c, nodes)
            })
            .collect();
        Self { cases }
    }

    pub(crate) fn len(&self) -> usize {
        self.cases.iter().map(|(c, _)| c.x.len()).sum()
    }

    /// `F/(K2R²)` at each point of `case` and its gradient in θ.
    pub fn model(
        &self,
        case: usize,
        theta: &[f64; 6],
    ) -> impl Iterator<Item = (f64, [f64; 6])> + '_ {
        let [a, m, b, c, alpha2, c2] = *theta;
        let (data, nodes) = &self.cases[case];
        data.x
            .iter()
            .zip(nodes.integrals(c2))
            .map(move |(&x, (g, gx))| {
                let p = power_exp_integral(m, b, x);
                let f = a * p.value + 0.5 * c * x * x + alpha2 * g;
                (
                    f,
                    [p.value, a * p.d_m, a * p.d_b, 0.5 * x * x, g, -alpha2 * gx],
                )
            })
    }

    /// Unweighted relative errors of each case at θ.
    pub fn relative_errors(&self, case: usize, theta: &[f64; 6]) -> Vec<f64> {
        let data = &self.cases[case].0;
        self.model(case, theta)
            .zip(data.y.iter().zip(&data.scale))
            .map(|((f, _), (y, s))| (f - y) / s)
            .collect()
    }

    pub(crate) fn residuals(&self, theta: &[f64; 6]) -> DVector<f64> {
        let r = (0..self.cases.len()).flat_map(|k| {
            let w = self.cases[k].0.weight;
            self.relative_errors(k, theta)
                .into_iter()
                .map(move |e| w * e)
        });
        DVector::from_iterator(self.len(), r)
    }

    pub(crate) fn jacobian_at(&self, theta: &[f64; 6]) -> DMatrix<f64> {
        let mut jac = DMatrix::zeros(self.len(), 6);
        let mut row = 0;
        for k in 0..self.cases.len() {
            let data = &self.cases[k].0;
            for (i, (_, grad)) in self.model(k, theta).enumerate() {
                for (j, g) in grad.iter().enumerate() {
                    jac[(row, j)] = data.weight * g / data.scale[i];
                }
                row += 1;
            }
        }
        jac
    }
}

impl PowerDecayProblem {
    /// Per case at θ: this form's errors beside the paper's Eq. 10 (Eq. 11
    /// at `n2`) on the same points; `left_out` per case as from
    /// `prepare_cases`.
    pub(crate) fn case_stats(
        &self,
        n2: f64,
        left_out: &[usize],
        theta: &[f64; 6],
    ) -> Vec<CaseStats> {
        let paper = HarthongCoefficients::paper(n2).to_array();
        self.cases
            .iter()
            .zip(left_out)
            .enumerate()
            .map(|(k, ((data, _), &n))| {
                case_stats_of_errors(
                    data,
                    n,
                    &self.relative_errors(k, theta),
                    &data.relative_errors(&paper),
                )
            })
            .collect()
    }
}

/// The errors of given `power-decay` coefficients on `curves`: the points,
/// floors and measure of [`calibrate_power_decay`] (step 1), per case beside
/// the paper's Eq. 10 — e.g. a family's functional forms at a member's n2.
pub fn power_decay_case_stats(
    curves: &[FeCurve],
    settings: &FitSettings,
    coefficients: &PowerDecayCoefficients,
) -> Result<Vec<CaseStats>, FitError> {
    check_settings(settings)?;
    let n2 = check_curves(curves)?;
    let (cases, left_out) = prepare_cases(curves, settings, &mut Vec::new())?;
    let problem = PowerDecayProblem::new(cases);
    Ok(problem.case_stats(n2, &left_out, &coefficients.to_array()))
}

fn theta_of(q: &DVector<f64>) -> [f64; 6] {
    std::array::from_fn(|i| q[i])
}

impl Operator for PowerDecayProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, q: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(self.residuals(&theta_of(q)))
    }
}

impl Jacobian for PowerDecayProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, q: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        Ok(self.jacobian_at(&theta_of(q)))
    }
}

impl CostFunction for PowerDecayProblem {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, q: &DVector<f64>) -> Result<f64, Error> {
        let c = 0.5 * self.residuals(&theta_of(q)).norm_squared();
        Ok(if c.is_finite() { c } else { f64::INFINITY })
    }
}

/// The fitted form with its statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct PowerDecayCalibration {
    pub coefficients: PowerDecayCoefficients,
    /// Standard errors in the order of `PowerDecayCoefficients::NAMES`.
    pub std_errors: [Option<f64>; 6],
    pub correlation: [[Option<f64>; 6]; 6],
    pub condition_number: Option<f64>,
    /// Per case: this form's errors (`rms_rel`, ...) beside the paper's Eq. 10.
    pub cases: Vec<CaseStats>,
    pub n2: f64,
    pub cost: f64,
    pub residual_variance: f64,
    pub points: usize,
    /// The start the winning Levenberg–Marquardt run began from.
    pub start: PowerDecayCoefficients,
    pub iterations: u64,
    pub termination: String,
    pub warnings: Vec<String>,
}

impl PowerDecayCalibration {
    /// Whether coefficient `i`'s standard error is at most half its value.
    pub fn determined(&self, i: usize) -> bool {
        let v = self.coefficients.to_array()[i];
        self.std_errors[i].is_some_and(|se| se <= 0.5 * v.abs())
    }
}

/// Step 2's grid starts, best first.
fn grid_starts(problem: &PowerDecayProblem) -> Vec<[f64; 6]> {
    let mut scored: Vec<(f64, [f64; 6])> = Vec::new();
    for m in [0.05, 0.1, 0.2] {
        for b in [-2.0, -1.0, 0.0, 1.0] {
            for c2 in [0.0, 0.75, 1.5] {
                // Columns of (a, c, α2) at a = c = α2 = 1 are the gradient's.
                let jac = problem.jacobian_at(&[1.0, m, b, 1.0, 1.0, c2]);
                let cols = jac.select_columns(&[0, 3, 4]);
                let zero = problem.residuals(&[0.0, m, b, 0.0, 0.0, c2]);
                let Some(lin) = cols.clone().svd(true, true).solve(&(-&zero), 1e-12).ok() else {
                    continue;
                };
                let theta = [lin[0], m, b, lin[1], lin[2], c2];
                let cost = problem.residuals(&theta).norm_squared();
                if cost.is_finite() {
                    scored.push((cost, theta));
                }
            }
        }
    }
    scored.sort_by(|x, y| x.0.total_cmp(&y.0));
    scored.into_iter().map(|s| s.1).collect()
}

/// Fit the `power-decay` form to `curves` (module docs).
pub fn calibrate_power_decay(
    curves: &[FeCurve],
    settings: &FitSettings,
) -> Result<PowerDecayCalibration, FitError> {
    check_settings(settings)?;
    let n2 = check_curves(curves)?;
    let mut warnings = Vec::new();
    let (cases, left_out) = prepare_cases(curves, settings, &mut warnings)?;
    if !cases.iter().any(|c| c.g.iter().any(|g| *g > 0.0)) {
        return Err(FitError::TooFewPoints {
            points: cases.iter().map(|c| c.x.len()).sum(),
            parameters: 6,
            detail: "power-decay: alpha2 and c2 need a die or hydro curve (S2 = 0 in simple \
                     compression)"
                .into(),
        });
    }
    let problem = PowerDecayProblem::new(cases);
    if problem.len() <= 6 {
        return Err(FitError::TooFewPoints {
            points: problem.len(),
            parameters: 6,
            detail: "power-decay".into(),
        });
    }
    let mut best = None;
    let mut won = [0.0; 6];
    for start in grid_starts(&problem).into_iter().take(STARTS) {
        let q0 = DVector::from_row_slice(&start);
        let opt = levenberg_marquardt(&problem, q0, settings.max_iters).map_err(|e| {
            FitError::Solver {
                seed: HarthongCoefficients::paper(n2),
                message: format!("power-decay from {start:?}: {e}"),
            }
        })?;
        if best
            .as_ref()
            .is_none_or(|b: &crate::calibrate::Optimum| opt.cost < b.cost)
        {
            best = Some(opt);
            won = start;
        }
    }
    let best = best.ok_or(FitError::NoCurves)?;
    let theta = theta_of(&best.q);
    best.warn_unconverged("power-decay: ", &mut warnings);
    let stats = parameter_statistics(
        &problem.jacobian_at(&theta),
        &problem.residuals(&theta),
        &[1.0; 6],
        &mut warnings,
    );
    let names = PowerDecayCoefficients::NAMES;
    for i in 0..6 {
        for j in i + 1..6 {
            if let Some(c) = stats.correlation[i][j].filter(|c| c.abs() > 0.95) {
                warnings.push(format!(
                    "power-decay: {} and {} are strongly coupled (correlation {c:.4}): their \
                     combination is better determined than each",
                    names[i], names[j]
                ));
            }
        }
    }
    let cases = problem.case_stats(n2, &left_out, &theta);
    Ok(PowerDecayCalibration {
        coefficients: PowerDecayCoefficients::from_array(theta),
        std_errors: std::array::from_fn(|i| stats.std_errors[i]),
        correlation: std::array::from_fn(|i| std::array::from_fn(|j| stats.correlation[i][j])),
        condition_number: stats.condition_number,
        cases,
        n2,
        cost: best.cost,
        residual_variance: stats.residual_variance,
        points: problem.len(),
        start: PowerDecayCoefficients::from_array(won),
        iterations: best.iterations,
        termination: best.termination,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curves::{Case, FePoint, RunMeta};
    use densify_law::{integrate_path, Harthong, StiffnessCap};

    fn truth() -> PowerDecayCoefficients {
        PowerDecayCoefficients::from_array([4.0, 0.1, -1.2, 3.0, 11.0, 0.8])
    }

    /// The law crate's own integration of the form along `case`'s path at
    /// 40 points to ρ 0.98 (h/R 0.9 for simple).
    fn curve(case: Case) -> FeCurve {
        let path = case.path();
        let x_end = path.x_at_rho(0.98).unwrap_or(0.9);
        let xs: Vec<f64> = (1..=40).map(|i| x_end * i as f64 / 40.0).collect();
        let law = Harthong::new(truth(), StiffnessCap::None);
        let c = integrate_path(&law, path, &xs, 0.999).unwrap();
        FeCurve {
            case,
            file: format!("{}.csv", case.name()).into(),
            meta: RunMeta {
                cell: path.name().into(),
                material: None,
                k2: 20.5,
                n2: 0.24,
                radius: 5.0,
                mesh: None,
                stop_reason: None,
            },
            points: c
                .points
                .iter()
                .enumerate()
                .map(|(i, p)| FePoint {
                    line: i + 2,
                    x: p.x,
                    rho: p.rho,
                    force: p.force,
                })
                .collect(),
        }
    }

    /// The model (series S1 + Gauss–Legendre G) against the law crate's
    /// adaptive integration of the same form.
    #[test]
    fn the_model_matches_the_law_integrated_along_the_paths() {
        for case in Case::ALL {
            let fe = curve(case);
            let pts: Vec<_> = fe.points.iter().map(|p| (p.line, p.x, p.force)).collect();
            let data = CaseData::new(case, fe.file.clone(), &pts, 0.995, 0.02).unwrap();
            let problem = PowerDecayProblem::new(vec![data]);
            for ((f, _), p) in problem.model(0, &truth().to_array()).zip(&fe.points) {
                assert!((f - p.force).abs() < 1e-9 * p.force, "{case} {}", p.x);
            }
        }
    }

    #[test]
    fn the_jacobian_matches_finite_differences() {
        let data: Vec<CaseData> = [Case::Die, Case::Hydro]
            .iter()
            .map(|&case| {
                let fe = curve(case);
                let pts: Vec<_> = fe
                    .points
                    .iter()
                    .map(|p| (p.line, p.x, 1.1 * p.force))
                    .collect();
                CaseData::new(case, fe.file.clone(), &pts, 0.995, 0.02).unwrap()
            })
            .collect();
        let problem = PowerDecayProblem::new(data);
        let q = DVector::from_row_slice(&truth().to_array());
        let jac = problem.jacobian(&q).unwrap();
        let residuals = |x: &[f64]| problem.apply(&DVector::from_row_slice(x)).unwrap();
        let errors = crate::levenberg_marquardt::jacobian_errors(q.as_slice(), residuals, &jac);
        for (k, worst) in errors.iter().enumerate() {
            assert!(*worst < 1e-6, "column {k}: {worst:e}");
        }
    }

    /// Exact curves of the form: the fit returns θ, with tiny errors.
    #[test]
    fn the_fit_recovers_the_coefficients_of_exact_curves() {
        let curves: Vec<FeCurve> = Case::ALL.iter().map(|&c| curve(c)).collect();
        let fit = calibrate_power_decay(&curves, &FitSettings::default()).unwrap();
        for (i, (got, want)) in fit
            .coefficients
            .to_array()
            .iter()
            .zip(truth().to_array())
            .enumerate()
        {
            assert!((got - want).abs() < 1e-5 * want.abs(), "{i}: {got} {want}");
            assert!(fit.determined(i));
        }
        assert!(
            fit.cases.iter().all(|c| c.rms_rel < 1e-6),
            "{:?}",
            fit.cases
        );
        // The correlations are those of a symmetric matrix with a unit diagonal.
        for i in 0..6 {
            assert!((fit.correlation[i][i].unwrap() - 1.0).abs() < 1e-12);
            for j in 0..6 {
                let (a, b) = (
                    fit.correlation[i][j].unwrap(),
                    fit.correlation[j][i].unwrap(),
                );
                assert!(
                    (a - b).abs() < 1e-12 && a.abs() <= 1.0 + 1e-12,
                    "{i} {j}: {a} {b}"
                );
            }
        }
        // The paper's Eq. 10 is not this form: its errors beside are not zero.
        assert!(fit.cases.iter().all(|c| c.paper_rms_rel > 1e-3));
    }

    #[test]
    fn without_a_density_curve_the_fit_is_refused() {
        let e = calibrate_power_decay(&[curve(Case::Simple)], &FitSettings::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("die or hydro"), "{e}");
    }
}
