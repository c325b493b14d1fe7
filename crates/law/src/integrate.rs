//! The incremental law (Eq. 6) integrated along a unit-cell path.
//!
//! Along a path the density is a function of the approach, ρ = ρ(x), so Eq. 6,
//! `dF = S(h, ρ) dh`, becomes the quadrature
//!
//! ```text
//! F(x)/(K2 R²) = ∫₀ˣ S(ξ, ρ(ξ), ρ0)/(K2 R) dξ,       ρ0 = ρ(0),
//! ```
//!
//! which is the analytic curve an FE unit cell is compared with and a DEM on
//! the same lattice must reproduce.
//!
//! # Algorithm
//! 1. Validate the grid (finite, non-negative, non-decreasing) and ρ_max ∈ (0, 1).
//! 2. Cut the grid where the path passes ρ_max: S2 grows as 1/(1 − ρ), so the
//!    integral diverges logarithmically at ρ = 1 and the curve stops at the last
//!    grid point with ρ ≤ ρ_max, saying so in [`PathStop`].
//! 3. Integrate each grid interval by adaptive Simpson quadrature with
//!    Richardson extrapolation, to a local tolerance of 1e-11 (relative to the
//!    running force), and accumulate.
//! 4. Count every stiffness evaluation at which the S2 cap was used.

use crate::{CellPath, Harthong, Storakers};

/// One point of an analytic unit-cell curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// `h/R`.
    pub x: f64,
    /// Relative density of the cell.
    pub rho: f64,
    /// `F/(K2 R²)` of one whole contact.
    pub force: f64,
}

/// Why a path curve ends where it does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PathStop {
    /// Every grid point was reached.
    GridEnd,
    /// The path reaches `rho_max` at `x`; grid points beyond were dropped.
    RhoMax { rho_max: f64, x: f64 },
}

impl std::fmt::Display for PathStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PathStop::GridEnd => write!(f, "reached the end of the h/R grid"),
            PathStop::RhoMax { rho_max, x } => {
                write!(
                    f,
                    "stopped: the density reaches rho_max = {rho_max} at h/R = {x:.6}"
                )
            }
        }
    }
}

/// An analytic unit-cell curve.
#[derive(Debug, Clone, PartialEq)]
pub struct PathCurve {
    pub path: CellPath,
    pub points: Vec<PathPoint>,
    pub stop: PathStop,
    /// Number of stiffness evaluations at which the S2 cap replaced Eq. 13.
    pub capped_evaluations: usize,
}

/// Errors in the arguments of a path integration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    #[error("h/R grid value {value} at index {index} is not a finite number >= 0")]
    BadGridValue { index: usize, value: f64 },
    #[error("h/R grid decreases at index {index} ({prev} then {value})")]
    Unsorted { index: usize, prev: f64, value: f64 },
    #[error("rho_max = {0} must lie in (0, 1): the law is singular at rho = 1")]
    BadRhoMax(f64),
}

/// Integrate the Harthong law along `path` at the grid `xs` (values of h/R),
/// stopping where the density passes `rho_max` (algorithm in the module docs).
pub fn integrate_path(
    law: &Harthong,
    path: CellPath,
    xs: &[f64],
    rho_max: f64,
) -> Result<PathCurve, IntegrateError> {
    let (xs, stop) = grid_below_rho_max(path, xs, rho_max)?;
    let rho0 = path.rho0();
    let mut capped = 0usize;
    let mut integrand = |x: f64| {
        let s = law.stiffness(x, path.rho(x), rho0);
        capped += usize::from(s.capped);
        s.total()
    };
    let mut points = Vec::with_capacity(xs.len());
    let (mut x_prev, mut force) = (0.0, 0.0_f64);
    for &x in xs {
        force += adaptive_simpson(&mut integrand, x_prev, x, 1e-11 * (1.0 + force.abs()));
        points.push(PathPoint {
            x,
            rho: path.rho(x),
            force,
        });
        x_prev = x;
    }
    Ok(PathCurve {
        path,
        points,
        stop,
        capped_evaluations: capped,
    })
}

/// Storåkers' force (Eq. 14, equal spheres) at the same grid and with the same
/// stopping rule, for plotting beside the Harthong curve.
pub fn storakers_path(
    law: &Storakers,
    path: CellPath,
    xs: &[f64],
    rho_max: f64,
) -> Result<PathCurve, IntegrateError> {
    let (xs, stop) = grid_below_rho_max(path, xs, rho_max)?;
    let points = xs
        .iter()
        .map(|&x| PathPoint {
            x,
            rho: path.rho(x),
            force: law.scaled_force_equal_spheres(x),
        })
        .collect();
    Ok(PathCurve {
        path,
        points,
        stop,
        capped_evaluations: 0,
    })
}

/// Steps 1–2: validate and cut the grid at ρ_max.
fn grid_below_rho_max(
    path: CellPath,
    xs: &[f64],
    rho_max: f64,
) -> Result<(&[f64], PathStop), IntegrateError> {
    if !(rho_max > 0.0 && rho_max < 1.0) {
        return Err(IntegrateError::BadRhoMax(rho_max));
    }
    for (index, &value) in xs.iter().enumerate() {
        if !(value.is_finite() && value >= 0.0) {
            return Err(IntegrateError::BadGridValue { index, value });
        }
        if index > 0 && value < xs[index - 1] {
            let prev = xs[index - 1];
            return Err(IntegrateError::Unsorted { index, prev, value });
        }
    }
    let Some(x_stop) = path.x_at_rho(rho_max) else {
        return Ok((xs, PathStop::GridEnd));
    };
    let kept = xs.iter().take_while(|&&x| path.rho(x) <= rho_max).count();
    if kept == xs.len() {
        Ok((xs, PathStop::GridEnd))
    } else {
        Ok((&xs[..kept], PathStop::RhoMax { rho_max, x: x_stop }))
    }
}

/// Adaptive Simpson quadrature of `f` over [a, b] to absolute tolerance `tol`.
fn adaptive_simpson(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let (fa, fb, m) = (f(a), f(b), 0.5 * (a + b));
    let fm = f(m);
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    simpson_step(f, (a, fa), (m, fm), (b, fb), whole, tol, 40)
}

fn simpson_step(
    f: &mut impl FnMut(f64) -> f64,
    (a, fa): (f64, f64),
    (m, fm): (f64, f64),
    (b, fb): (f64, f64),
    whole: f64,
    tol: f64,
    depth: u32,
) -> f64 {
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm), f(rm));
    let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    let delta = left + right - whole;
    if depth == 0 || delta.abs() <= 15.0 * tol {
        return left + right + delta / 15.0;
    }
    simpson_step(f, (a, fa), (lm, flm), (m, fm), left, tol / 2.0, depth - 1)
        + simpson_step(f, (m, fm), (rm, frm), (b, fb), right, tol / 2.0, depth - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HarthongCoefficients, StiffnessCap};

    fn lead() -> Harthong {
        Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::None)
    }

    fn grid(n: usize, x_max: f64) -> Vec<f64> {
        (0..=n).map(|i| x_max * i as f64 / n as f64).collect()
    }

    /// With S2 = 0 (simple compression) the integral is closed-form:
    /// F/(K2R²) = α1/β1 (e^{β1 x} − 1) + γ1/δ1 (1 − e^{−δ1 x}).
    #[test]
    fn simple_compression_matches_the_closed_form() {
        let c = HarthongCoefficients::paper(0.24);
        let curve = integrate_path(&lead(), CellPath::Simple, &grid(50, 1.0), 0.99).unwrap();
        assert_eq!(curve.stop, PathStop::GridEnd);
        for p in &curve.points {
            let exact = c.alpha1 / c.beta1 * ((c.beta1 * p.x).exp() - 1.0)
                + c.gamma1 / c.delta1 * (1.0 - (-c.delta1 * p.x).exp());
            assert!(
                (p.force - exact).abs() <= 1e-9 * exact.max(1e-3),
                "{p:?} vs {exact}"
            );
        }
    }

    /// A refined integration (composite Gauss–Legendre, 5 points on 20 000
    /// panels, independent of the adaptive rule) agrees to 1e-6 relative.
    #[test]
    fn hydrostatic_path_matches_a_refined_integration() {
        let law = lead();
        for path in [CellPath::ScHydro, CellPath::ScDie, CellPath::BccHydro] {
            let xs = grid(20, 0.38);
            let curve = integrate_path(&law, path, &xs, 0.999).unwrap();
            let rho0 = path.rho0();
            for p in curve.points.iter().skip(1) {
                let reference =
                    gauss_legendre(|x| law.stiffness(x, path.rho(x), rho0).total(), p.x);
                assert!(
                    (p.force - reference).abs() <= 1e-6 * reference,
                    "{path} at {}: {} vs {reference}",
                    p.x,
                    p.force
                );
            }
        }
    }

    fn gauss_legendre(f: impl Fn(f64) -> f64, b: f64) -> f64 {
        let nodes = [
            (0.0, 128.0 / 225.0),
            (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
            (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
            (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
            (0.906_179_845_938_664, 0.236_926_885_056_189_1),
        ];
        let panels = 20_000;
        let h = b / panels as f64;
        (0..panels)
            .map(|k| {
                let mid = (k as f64 + 0.5) * h;
                nodes
                    .iter()
                    .map(|(t, w)| w * f(mid + 0.5 * h * t))
                    .sum::<f64>()
                    * 0.5
                    * h
            })
            .sum()
    }

    #[test]
    fn stops_cleanly_at_rho_max() {
        let curve = integrate_path(&lead(), CellPath::ScHydro, &grid(100, 0.6), 0.95).unwrap();
        let PathStop::RhoMax { rho_max, x } = curve.stop else {
            panic!("expected a rho_max stop, got {:?}", curve.stop)
        };
        assert_eq!(rho_max, 0.95);
        assert!((CellPath::ScHydro.rho(x) - 0.95).abs() < 1e-12);
        let last = curve.points.last().unwrap();
        assert!(last.rho <= 0.95 && last.x <= x && x - last.x < 0.006);
        assert!(curve.points.iter().all(|p| p.force.is_finite()));
    }

    #[test]
    fn densification_stiffens_hydro_beyond_die_beyond_simple() {
        let law = lead();
        let at = |path| integrate_path(&law, path, &[0.3], 0.99).unwrap().points[0].force;
        let (simple, die, hydro) = (
            at(CellPath::Simple),
            at(CellPath::ScDie),
            at(CellPath::ScHydro),
        );
        assert!(simple < die && die < hydro, "{simple} {die} {hydro}");
    }

    #[test]
    fn cap_is_counted() {
        let law = Harthong::new(
            HarthongCoefficients::paper(0.24),
            StiffnessCap::Scaled(50.0),
        );
        let capped = integrate_path(&law, CellPath::ScHydro, &grid(40, 0.385), 0.999).unwrap();
        assert!(capped.capped_evaluations > 0);
        let free = integrate_path(&lead(), CellPath::ScHydro, &grid(40, 0.385), 0.999).unwrap();
        assert_eq!(free.capped_evaluations, 0);
        assert!(capped.points.last().unwrap().force < free.points.last().unwrap().force);
    }

    #[test]
    fn bad_arguments_are_named() {
        let law = lead();
        let e = integrate_path(&law, CellPath::ScDie, &[0.0, 0.2, 0.1], 0.9).unwrap_err();
        assert_eq!(
            e,
            IntegrateError::Unsorted {
                index: 2,
                prev: 0.2,
                value: 0.1
            }
        );
        let e = integrate_path(&law, CellPath::ScDie, &[f64::NAN], 0.9).unwrap_err();
        assert!(matches!(e, IntegrateError::BadGridValue { index: 0, .. }));
        let e = integrate_path(&law, CellPath::ScDie, &[0.1], 1.0).unwrap_err();
        assert_eq!(e, IntegrateError::BadRhoMax(1.0));
    }

    #[test]
    fn storakers_path_is_the_same_on_every_cell() {
        let law = Storakers { k2: 20.5, n2: 0.24 };
        let a = storakers_path(&law, CellPath::Simple, &[0.1, 0.2], 0.99).unwrap();
        let b = storakers_path(&law, CellPath::ScDie, &[0.1, 0.2], 0.99).unwrap();
        assert_eq!(a.points[1].force, b.points[1].force);
        assert!(a.points[0].rho == 0.0 && b.points[0].rho > 0.5);
    }
}
