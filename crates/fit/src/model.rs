//! The law integrated along a cell path at the FE points, its Jacobian, and
//! the weighted residuals the fit minimises.
//!
//! # The model
//! Along a path ρ = ρ(x) with ρ0 = ρ(0), Eq. 6 integrated gives (x = h/R)
//!
//! ```text
//! F(x)/(K2R²) = ∫₀ˣ S/(K2R) dξ = α1 E_β(x) + γ1 E_δ(x) + α2 G(x),
//! E_β(x) = (e^{β1 x} − 1)/β1,   E_δ(x) = (1 − e^{−δ1 x})/δ1,
//! G(x)  = ∫₀ˣ max(0, ρ(ξ) − ρ0)² / (1 − ρ(ξ)) dξ.
//! ```
//!
//! G does not depend on θ: it is computed once per FE point with
//! [`densify_law::integrate_path`] (coefficients α1 = γ1 = 0, α2 = 1). The
//! derivatives are path integrals of ∂S/∂θ, in closed form:
//! `∂F/∂α1 = E_β`, `∂F/∂γ1 = E_δ`, `∂F/∂α2 = G`,
//! `∂F/∂β1 = α1 ∫ ξ e^{β1ξ} = α1 (x e^{β1x} − E_β)/β1`,
//! `∂F/∂δ1 = −γ1 ∫ ξ e^{−δ1ξ} = γ1 (x e^{−δ1x} − E_δ)/δ1`.
//!
//! # Parametrisation
//! The optimiser works on q = (α1, ln β1, γ1, ln δ1, α2), so β1 > 0 and δ1 > 0
//! always; the chain rule multiplies the β1 and δ1 columns by β1 and δ1. A
//! parameter that cannot be identified is held fixed and left out of q.
//!
//! # Residuals and weighting
//! For case c with n_c points, FE values y_i and model F_i:
//!
//! ```text
//! r_i = w_c (F_i − y_i) / max(|y_i|, f · max_j |y_j|),      w_c = 1/√n_c,
//! ```
//!
//! a relative error with a floor (fraction f of the case's largest force) so
//! the first, tiny forces do not dominate, and a per-case weight so every case
//! counts alike whatever its number of points; the steep hydrostatic end
//! weighs no more than its relative error. The cost is `½ Σ r_i²`.

use crate::curves::Case;
use argmin::core::{CostFunction, Error, Jacobian, Operator};
use densify_law::{
    integrate_path, CellPath, Harthong, HarthongCoefficients, IntegrateError, StiffnessCap,
};
use nalgebra::{DMatrix, DVector};
use std::path::PathBuf;

/// `F/(K2R²)` of Eq. 10 integrated along a path, at `x` with S2 integral `g`.
pub fn scaled_force(theta: &[f64; 5], x: f64, g: f64) -> f64 {
    let [a1, b1, c1, d1, a2] = *theta;
    a1 * e_beta(b1, x) + c1 * e_delta(d1, x) + a2 * g
}

/// `∂F/∂q` at `x` for q = (α1, ln β1, γ1, ln δ1, α2) (module docs).
pub fn force_gradient(theta: &[f64; 5], x: f64, g: f64) -> [f64; 5] {
    let [a1, b1, c1, d1, _] = *theta;
    let (eb, ed) = (e_beta(b1, x), e_delta(d1, x));
    [
        eb,
        a1 * (x * (b1 * x).exp() - eb),
        ed,
        c1 * (x * (-d1 * x).exp() - ed),
        g,
    ]
}

/// `(e^{βx} − 1)/β`, accurate for small βx.
fn e_beta(beta: f64, x: f64) -> f64 {
    (beta * x).exp_m1() / beta
}

/// `(1 − e^{−δx})/δ`, accurate for small δx.
fn e_delta(delta: f64, x: f64) -> f64 {
    -(-delta * x).exp_m1() / delta
}

/// `G(x) = ∫₀ˣ max(0, ρ − ρ0)²/(1 − ρ) dξ` along `path` at the sorted grid
/// `xs` (every point must have ρ ≤ `rho_max` < 1).
pub fn s2_integral(path: CellPath, xs: &[f64], rho_max: f64) -> Result<Vec<f64>, IntegrateError> {
    let unit = HarthongCoefficients {
        alpha1: 0.0,
        beta1: 1.0,
        gamma1: 0.0,
        delta1: 1.0,
        alpha2: 1.0,
    };
    let law = Harthong::new(unit, StiffnessCap::None);
    let curve = integrate_path(&law, path, xs, rho_max)?;
    Ok(curve.points.iter().map(|p| p.force).collect())
}

/// The FE points of one case prepared for the fit.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseData {
    pub case: Case,
    /// The `curve.csv` the points come from.
    pub file: PathBuf,
    /// Line numbers of the points in that file.
    pub lines: Vec<usize>,
    /// h/R.
    pub x: Vec<f64>,
    /// FE `F/(K2R²)`.
    pub y: Vec<f64>,
    /// S2 integral G at each point.
    pub g: Vec<f64>,
    /// Denominator of the relative error, `max(|y|, floor)`.
    pub scale: Vec<f64>,
    /// Per-case weight `1/√n`.
    pub weight: f64,
}

impl CaseData {
    /// Prepare points `(line, x, y)` (x > 0, sorted, ρ ≤ `rho_max`) of a case
    /// with relative-error floor `floor_fraction` of the largest |y|.
    pub fn new(
        case: Case,
        file: PathBuf,
        points: &[(usize, f64, f64)],
        rho_max: f64,
        floor_fraction: f64,
    ) -> Result<Self, IntegrateError> {
        let x: Vec<f64> = points.iter().map(|p| p.1).collect();
        let y: Vec<f64> = points.iter().map(|p| p.2).collect();
        let floor = floor_fraction * y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        Ok(Self {
            case,
            file,
            lines: points.iter().map(|p| p.0).collect(),
            g: s2_integral(case.path(), &x, rho_max)?,
            scale: y
                .iter()
                .map(|v| v.abs().max(floor).max(f64::MIN_POSITIVE))
                .collect(),
            weight: 1.0 / (x.len().max(1) as f64).sqrt(),
            x,
            y,
        })
    }

    /// Model `F/(K2R²)` at the points.
    pub fn model(&self, theta: &[f64; 5]) -> Vec<f64> {
        self.x
            .iter()
            .zip(&self.g)
            .map(|(&x, &g)| scaled_force(theta, x, g))
            .collect()
    }

    /// Unweighted relative errors `(F − y)/scale` at the points.
    pub fn relative_errors(&self, theta: &[f64; 5]) -> Vec<f64> {
        self.model(theta)
            .iter()
            .zip(self.y.iter().zip(&self.scale))
            .map(|(f, (y, s))| (f - y) / s)
            .collect()
    }
}

/// Which coefficients are fitted; the others are held at their values.
#[derive(Debug, Clone, PartialEq)]
pub struct Parametrisation {
    /// Indices (into `HarthongCoefficients::to_array`) of the fitted ones.
    pub free: Vec<usize>,
    /// The full θ; the free entries are overwritten from q.
    pub base: [f64; 5],
}

/// Indices of β1 and δ1, fitted through their logarithms.
const LOG_PARAMS: [usize; 2] = [1, 3];

impl Parametrisation {
    /// θ from the optimiser's q.
    pub fn theta(&self, q: &DVector<f64>) -> [f64; 5] {
        let mut theta = self.base;
        for (k, &i) in self.free.iter().enumerate() {
            theta[i] = if LOG_PARAMS.contains(&i) {
                q[k].exp()
            } else {
                q[k]
            };
        }
        theta
    }

    /// q from θ (β1, δ1 must be > 0).
    pub fn q(&self, theta: &[f64; 5]) -> DVector<f64> {
        DVector::from_iterator(
            self.free.len(),
            self.free.iter().map(|&i| {
                if LOG_PARAMS.contains(&i) {
                    theta[i].ln()
                } else {
                    theta[i]
                }
            }),
        )
    }

    /// `dθ_i/dq_i` for each free parameter (θ_i for the log ones, else 1).
    pub fn dtheta_dq(&self, theta: &[f64; 5]) -> Vec<f64> {
        self.free
            .iter()
            .map(|&i| {
                if LOG_PARAMS.contains(&i) {
                    theta[i]
                } else {
                    1.0
                }
            })
            .collect()
    }
}

/// The least-squares problem: weighted residuals of all cases (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct FitProblem {
    pub cases: Vec<CaseData>,
    pub param: Parametrisation,
}

impl FitProblem {
    /// Number of residuals.
    pub fn len(&self) -> usize {
        self.cases.iter().map(|c| c.x.len()).sum()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Weighted residuals at θ.
    pub fn residuals(&self, theta: &[f64; 5]) -> DVector<f64> {
        let r = self.cases.iter().flat_map(|c| {
            c.relative_errors(theta)
                .into_iter()
                .map(move |e| c.weight * e)
        });
        DVector::from_iterator(self.len(), r)
    }

    /// Jacobian of the weighted residuals w.r.t. the free q.
    pub fn jacobian_at(&self, theta: &[f64; 5]) -> DMatrix<f64> {
        let mut jac = DMatrix::zeros(self.len(), self.param.free.len());
        let mut row = 0;
        for c in &self.cases {
            for i in 0..c.x.len() {
                let grad = force_gradient(theta, c.x[i], c.g[i]);
                for (k, &j) in self.param.free.iter().enumerate() {
                    jac[(row, k)] = c.weight * grad[j] / c.scale[i];
                }
                row += 1;
            }
        }
        jac
    }
}

impl Operator for FitProblem {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, q: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(self.residuals(&self.param.theta(q)))
    }
}

impl Jacobian for FitProblem {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, q: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        Ok(self.jacobian_at(&self.param.theta(q)))
    }
}

impl CostFunction for FitProblem {
    type Param = DVector<f64>;
    type Output = f64;
    /// `½ |r|²`, or +∞ where the residuals overflow (Nelder–Mead ranks it last).
    fn cost(&self, q: &DVector<f64>) -> Result<f64, Error> {
        let c = 0.5 * self.residuals(&self.param.theta(q)).norm_squared();
        Ok(if c.is_finite() { c } else { f64::INFINITY })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lead() -> [f64; 5] {
        HarthongCoefficients::paper(0.24).to_array()
    }

    fn hydro_case() -> CaseData {
        let pts: Vec<_> = (1..=20).map(|i| (i + 1, 0.019 * i as f64, 1.0)).collect();
        CaseData::new(Case::Hydro, "x".into(), &pts, 0.995, 0.02).unwrap()
    }

    /// The decomposition α1 E_β + γ1 E_δ + α2 G agrees with the law crate's
    /// direct integration of Eq. 10 along every SC path.
    #[test]
    fn model_matches_the_law_integrated_along_the_path() {
        let theta = lead();
        let law = Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::None);
        for path in [CellPath::Simple, CellPath::ScDie, CellPath::ScHydro] {
            let xs: Vec<f64> = (1..=30).map(|i| 0.0125 * i as f64).collect();
            let g = s2_integral(path, &xs, 0.999).unwrap();
            let direct = integrate_path(&law, path, &xs, 0.999).unwrap();
            for ((x, g), p) in xs.iter().zip(&g).zip(&direct.points) {
                let f = scaled_force(&theta, *x, *g);
                assert!(
                    (f - p.force).abs() <= 1e-9 * p.force.abs().max(1e-3),
                    "{path} {x}"
                );
            }
        }
    }

    /// Analytic Jacobian against central differences in q (step 1e-6 |q|).
    #[test]
    fn jacobian_matches_finite_differences() {
        let mut data = hydro_case();
        data.y = data.model(&lead()).iter().map(|f| 1.1 * f).collect();
        let problem = FitProblem {
            cases: vec![data],
            param: Parametrisation {
                free: vec![0, 1, 2, 3, 4],
                base: lead(),
            },
        };
        let q = problem.param.q(&lead());
        let jac = problem.jacobian(&q).unwrap();
        let mut worst = 0.0_f64;
        for k in 0..5 {
            let h = 1e-6 * q[k].abs().max(1.0);
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += h;
            qm[k] -= h;
            let fd = (problem.apply(&qp).unwrap() - problem.apply(&qm).unwrap()) / (2.0 * h);
            for i in 0..fd.len() {
                let err = (fd[i] - jac[(i, k)]).abs() / jac.column(k).amax();
                worst = worst.max(err);
            }
        }
        assert!(worst < 1e-7, "worst relative Jacobian error {worst:e}");
    }

    #[test]
    fn parametrisation_round_trips_and_holds_fixed_values() {
        let p = Parametrisation {
            free: vec![0, 1, 2, 3],
            base: lead(),
        };
        let q = p.q(&lead());
        assert_eq!(q.len(), 4);
        assert!((q[1] - 1.96f64.ln()).abs() < 1e-15);
        let back = p.theta(&q);
        for (a, b) in back.iter().zip(lead()) {
            assert!((a - b).abs() < 1e-14);
        }
        assert_eq!(back[4], 13.2);
    }

    #[test]
    fn s2_integral_vanishes_in_simple_compression() {
        let g = s2_integral(CellPath::Simple, &[0.1, 0.5], 0.99).unwrap();
        assert_eq!(g, vec![0.0, 0.0]);
        assert!(hydro_case().g.iter().all(|g| *g >= 0.0));
    }
}
