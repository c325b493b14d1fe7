//! A safeguarded scalar root finder: Newton steps kept inside a bracket, with a
//! bisection whenever Newton would leave it or stalls. Never evaluates outside
//! `[lo, hi]`, so callers whose derivative is infinite at an end (power-law
//! hardening at εp = 0 with n < 1) keep that end as a bracket only.

/// Why a bracketed solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RootError {
    #[error("no sign change on [{lo}, {hi}]: f(lo) = {f_lo}, f(hi) = {f_hi}")]
    NotBracketed {
        lo: f64,
        hi: f64,
        f_lo: f64,
        f_hi: f64,
    },
    #[error("function is not finite at {x}")]
    NotFinite { x: f64 },
}

/// Find `x ∈ [lo, hi]` with `f(x) = 0`, where `f` returns `(f(x), f'(x))`
/// and `f(lo)`, `f(hi)` differ in sign (or one is zero).
///
/// Stops when the bracket is narrower than `x_tol` or `|f| ≤ f_tol`; at most
/// 200 iterations (bisection alone halves a bracket of 1 to 1e-60).
pub fn solve_bracketed(
    mut f: impl FnMut(f64) -> (f64, f64),
    lo: f64,
    hi: f64,
    x_tol: f64,
    f_tol: f64,
) -> Result<f64, RootError> {
    let (f_lo, _) = f(lo);
    let (f_hi, _) = f(hi);
    for (x, v) in [(lo, f_lo), (hi, f_hi)] {
        if !v.is_finite() {
            return Err(RootError::NotFinite { x });
        }
        if v.abs() <= f_tol {
            return Ok(x);
        }
    }
    if f_lo.signum() == f_hi.signum() {
        return Err(RootError::NotBracketed { lo, hi, f_lo, f_hi });
    }
    let x0 = if f_lo.abs() < f_hi.abs() { lo } else { hi };
    solve_bracketed_from(f, lo, hi, f_hi > 0.0, x0, x_tol, f_tol)
}

/// [`solve_bracketed`] from the start `x0 ∈ [lo, hi]`, for a caller who
/// knows the signs at the ends without evaluating them: `f(lo) < 0 < f(hi)`
/// when `rising`, `f(lo) > 0 > f(hi)` otherwise. A start from a
/// linearisation leaves a few Newton steps (the return mapping's case).
pub fn solve_bracketed_from(
    mut f: impl FnMut(f64) -> (f64, f64),
    mut lo: f64,
    mut hi: f64,
    rising: bool,
    x0: f64,
    x_tol: f64,
    f_tol: f64,
) -> Result<f64, RootError> {
    let mut x = x0.clamp(lo, hi);
    let mut fx = f(x);
    for _ in 0..200 {
        let (v, dv) = fx;
        if !v.is_finite() {
            return Err(RootError::NotFinite { x });
        }
        if v.abs() <= f_tol || hi - lo <= x_tol {
            return Ok(x);
        }
        if (v > 0.0) == rising {
            hi = x;
        } else {
            lo = x;
        }
        let newton = x - v / dv;
        let inside = newton.is_finite() && newton > lo && newton < hi;
        x = if inside { newton } else { 0.5 * (lo + hi) };
        fx = f(x);
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_cube_root() {
        let x = solve_bracketed(|x| (x * x * x - 2.0, 3.0 * x * x), 0.0, 2.0, 1e-15, 0.0).unwrap();
        assert!((x - 2f64.cbrt()).abs() < 1e-14);
    }

    #[test]
    fn survives_an_infinite_slope_at_the_bracket_end() {
        // f(x) = x^0.35 − 0.5: f'(0) = ∞.
        let f = |x: f64| (x.powf(0.35) - 0.5, 0.35 * x.powf(-0.65));
        let x = solve_bracketed(f, 0.0, 1.0, 1e-15, 1e-15).unwrap();
        assert!((x - 0.5f64.powf(1.0 / 0.35)).abs() < 1e-13);
    }

    #[test]
    fn a_start_from_a_linearisation_needs_only_newton_steps() {
        // The J2 return's shape: f(x) = q − 3G x − σ(x), concave, falling.
        let (q, g3) = (300.0, 10_500.0);
        let sigma = |x: f64| 5.0 + 15.5 * x.powf(0.35);
        let mut calls = 0;
        let f = |x: f64| {
            calls += 1;
            (q - g3 * x - sigma(x), -g3 - 15.5 * 0.35 * x.powf(-0.65))
        };
        let x0 = (q - sigma(0.0)) / g3;
        let x = solve_bracketed_from(f, 0.0, q / g3, false, x0, 1e-18, 1e-12 * q).unwrap();
        let reference = solve_bracketed(
            |x: f64| (q - g3 * x - sigma(x), -g3 - 15.5 * 0.35 * x.powf(-0.65)),
            0.0,
            q / g3,
            1e-18,
            1e-12 * q,
        )
        .unwrap();
        assert!((x - reference).abs() < 1e-15, "{x} vs {reference}");
        assert!(calls <= 5, "{calls} evaluations");
    }

    #[test]
    fn reports_a_missing_sign_change() {
        let e = solve_bracketed(|x| (x * x + 1.0, 2.0 * x), -1.0, 1.0, 1e-12, 0.0).unwrap_err();
        assert!(matches!(e, RootError::NotBracketed { .. }));
    }
}
