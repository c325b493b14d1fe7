//! The `power-decay` law form: a power-law start of S1 and a density term
//! that fades with the approach, in the scaled form `S/(K2 R)` of Eq. 9.
//!
//! ```text
//! S/(K2 R) = a x^m e^{b x} + c x  +  α2 max(0, ρ − ρ0)²/(1 − ρ) · e^{−c2 x},   x = h/R
//!            └──── S1 ──────────┘     └──────────── S2 ─────────────────────┘
//! ```
//!
//! * S1 starts as `a x^m` (Storåkers' Eq. 14 has `S ∝ x^{n2/2}`: the form with
//!   `b = c = 0`, `m = n2/2` is Eq. 14's stiffness), bends by `e^{bx}` and
//!   rises linearly by `c x` at large approach, where Eq. 12's two
//!   exponentials cannot follow the unit cells (docs/notes/law_forms.md).
//! * S2 is Eq. 13 times `e^{−c2 x}`: at the same ρ, a contact of large
//!   approach (the die cell) takes less of the density term than one of small
//!   approach (the hydrostatic cell). With `c2 = 0` it is Eq. 13.
//! * With `m = 0`, `c = 0`, `c2 = 0` the form is Eq. 10 with `α1 = a`,
//!   `β1 = b`, `γ1 = 0`.
//!
//! Along a path the S1 part integrates in closed form by the series
//! [`power_exp_integral`]; the preload of a DEM contact is that integral.

use serde::{Deserialize, Serialize};

/// Coefficients of the `power-decay` form (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PowerDecayCoefficients {
    /// Scale of the power-law start of S1.
    pub a: f64,
    /// Exponent of the power-law start (`m > −1` for a finite force).
    pub m: f64,
    /// Exponential rate of S1's first term.
    pub b: f64,
    /// Slope of S1's linear term.
    pub c: f64,
    /// Scale of S2 (Eq. 13's α2).
    pub alpha2: f64,
    /// Decay rate of S2 with the approach.
    pub c2: f64,
}

impl PowerDecayCoefficients {
    /// Names in the order of [`to_array`](Self::to_array), as used in files.
    pub const NAMES: [&'static str; 6] = ["a", "m", "b", "c", "alpha2", "c2"];

    /// The coefficients in the order (a, m, b, c, α2, c2).
    pub fn to_array(&self) -> [f64; 6] {
        [self.a, self.m, self.b, self.c, self.alpha2, self.c2]
    }

    /// Inverse of [`to_array`](Self::to_array).
    pub fn from_array(v: [f64; 6]) -> Self {
        let [a, m, b, c, alpha2, c2] = v;
        Self {
            a,
            m,
            b,
            c,
            alpha2,
            c2,
        }
    }

    /// Every coefficient finite and `m > −1` (else S1's integral diverges at 0).
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in Self::NAMES.iter().zip(self.to_array()) {
            if !v.is_finite() {
                return Err(format!("field `coefficients.{name}` = {v}: must be finite"));
            }
        }
        if self.m <= -1.0 {
            return Err(format!(
                "field `coefficients.m` = {}: must be > -1 (the force of S1 = a x^m diverges)",
                self.m
            ));
        }
        Ok(())
    }

    /// `S1/(K2 R) = a x^m e^{bx} + c x` for `x ≥ 0` (0 at x = 0 when m > 0).
    pub fn s1(&self, x: f64) -> f64 {
        let x = x.max(0.0);
        self.a * x.powf(self.m) * (self.b * x).exp() + self.c * x
    }

    /// `∫₀ˣ S1 dξ = a P(m, b, x) + c x²/2` ([`power_exp_integral`]).
    pub fn s1_integral(&self, x: f64) -> f64 {
        let x = x.max(0.0);
        self.a * power_exp_integral(self.m, self.b, x).value + 0.5 * self.c * x * x
    }

    /// The factor `e^{−c2 x}` of S2.
    pub fn s2_factor(&self, x: f64) -> f64 {
        (-self.c2 * x).exp()
    }
}

/// `P(m, b, x) = ∫₀ˣ ξ^m e^{bξ} dξ` and its derivatives in m and b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerExpIntegral {
    pub value: f64,
    /// `∂P/∂m = ∫₀ˣ ξ^m ln ξ e^{bξ} dξ`.
    pub d_m: f64,
    /// `∂P/∂b = ∫₀ˣ ξ^{m+1} e^{bξ} dξ`.
    pub d_b: f64,
}

/// [`PowerExpIntegral`] at `x ≥ 0`, `m > −1`, by the series of `e^{bξ}`:
///
/// ```text
/// P    = Σ_k b^k/k! · x^{m+k+1}/(m+k+1)
/// ∂P/∂m = Σ_k b^k/k! · x^{m+k+1} [ln x/(m+k+1) − 1/(m+k+1)²]
/// ∂P/∂b = Σ_k b^k/k! · x^{m+k+2}/(m+k+2)
/// ```
///
/// summed until the terms are below 1e-17 of the sum past k = |b x| (at
/// most 200 terms; the unit cells have |b x| of a few).
pub fn power_exp_integral(m: f64, b: f64, x: f64) -> PowerExpIntegral {
    if x <= 0.0 {
        return PowerExpIntegral {
            value: 0.0,
            d_m: 0.0,
            d_b: 0.0,
        };
    }
    let ln_x = x.ln();
    // t = b^k x^k / k!, the common factor x^{m+1} applied at the end.
    let (mut value, mut d_m, mut d_b) = (0.0, 0.0, 0.0);
    let mut t = 1.0;
    for k in 0..200 {
        let p = m + k as f64 + 1.0;
        let (dv, dm, db) = (t / p, t * (ln_x / p - 1.0 / (p * p)), t * x / (p + 1.0));
        value += dv;
        d_m += dm;
        d_b += db;
        let small = |d: f64, s: f64| d.abs() <= 1e-17 * s.abs();
        if k as f64 > (b * x).abs() && small(dv, value) && small(dm, d_m) && small(db, d_b) {
            break;
        }
        t *= b * x / (k as f64 + 1.0);
    }
    let scale = x.powf(m + 1.0);
    PowerExpIntegral {
        value: value * scale,
        d_m: d_m * scale,
        d_b: d_b * scale,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Storakers;

    fn lead_like() -> PowerDecayCoefficients {
        PowerDecayCoefficients {
            a: 4.2,
            m: 0.09,
            b: -1.1,
            c: 3.0,
            alpha2: 11.0,
            c2: 0.75,
        }
    }

    /// Composite Simpson of f on [0, x] after ξ = x s^{1/(m+1)} (which takes
    /// the ξ^m start away): an independent check of the series.
    fn quadrature(f: impl Fn(f64) -> f64, m: f64, x: f64) -> f64 {
        let n = 2000;
        let k = 1.0 / (m + 1.0);
        // dξ = x k s^{k−1} ds; f(ξ) ξ^m-like integrands become smooth in s.
        // At s = 0 the integrand's limit (x^{m+1} k for ξ^m e^{bξ}), taken
        // at the smallest normal s.
        let g = |s: f64| {
            let s = s.max(f64::MIN_POSITIVE);
            let xi = x * s.powf(k);
            f(xi) * x * k * s.powf(k - 1.0)
        };
        let h = 1.0 / n as f64;
        let mut sum = g(0.0) + g(1.0);
        for i in 1..n {
            sum += g(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    }

    #[test]
    fn the_series_and_its_b_derivative_match_quadrature() {
        for (m, b, x) in [(0.09, -1.1, 0.8), (0.3, 2.5, 1.2), (0.0, 0.0, 0.5)] {
            let p = power_exp_integral(m, b, x);
            let v = quadrature(|t| t.powf(m) * (b * t).exp(), m, x);
            let db = quadrature(|t| t.powf(m + 1.0) * (b * t).exp(), m, x);
            assert!(
                (p.value - v).abs() < 1e-7 * v.abs(),
                "{m} {b} {x}: {p:?} {v}"
            );
            assert!(
                (p.d_b - db).abs() < 1e-7 * db.abs(),
                "{m} {b} {x}: {p:?} {db}"
            );
        }
    }

    #[test]
    fn the_series_derivatives_match_finite_differences() {
        let (m, b, x, e) = (0.09, -1.1, 0.7, 1e-6);
        let p = power_exp_integral(m, b, x);
        let fd_m = (power_exp_integral(m + e, b, x).value - power_exp_integral(m - e, b, x).value)
            / (2.0 * e);
        let fd_b = (power_exp_integral(m, b + e, x).value - power_exp_integral(m, b - e, x).value)
            / (2.0 * e);
        assert!((p.d_m - fd_m).abs() < 1e-8 * fd_m.abs(), "{} {fd_m}", p.d_m);
        assert!((p.d_b - fd_b).abs() < 1e-8 * fd_b.abs(), "{} {fd_b}", p.d_b);
    }

    #[test]
    fn the_integral_of_s1_has_s1_as_its_derivative() {
        let c = lead_like();
        for x in [0.05, 0.3, 0.9] {
            let e = 1e-6;
            let fd = (c.s1_integral(x + e) - c.s1_integral(x - e)) / (2.0 * e);
            assert!(
                (fd - c.s1(x)).abs() < 1e-8 * c.s1(x),
                "{x}: {fd} {}",
                c.s1(x)
            );
        }
    }

    #[test]
    fn at_zero_approach_there_is_no_force_and_s1_starts_at_zero() {
        let c = lead_like();
        assert_eq!(c.s1(0.0), 0.0);
        assert_eq!(c.s1_integral(0.0), 0.0);
        assert_eq!(c.s2_factor(0.0), 1.0);
        // The power law dominates the start: S1/(a x^m) → 1 as x → 0.
        let x = 1e-8;
        assert!((c.s1(x) / (c.a * x.powf(c.m)) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn with_m_b_c_zero_but_the_power_it_is_the_stiffness_of_storakers() {
        // F/(K2R²) = C x^{1+n/2} (Eq. 14, equal spheres): S1 = (1 + n/2) C x^{n/2}.
        let st = Storakers { k2: 1.0, n2: 0.24 };
        let big_c = st.scaled_force_equal_spheres(1.0);
        let c = PowerDecayCoefficients {
            a: (1.0 + 0.12) * big_c,
            m: 0.12,
            b: 0.0,
            c: 0.0,
            alpha2: 0.0,
            c2: 0.0,
        };
        for x in [0.01, 0.2, 0.7] {
            let want = st.scaled_force_equal_spheres(x);
            assert!((c.s1_integral(x) - want).abs() < 1e-12 * want, "{x}");
        }
    }

    #[test]
    fn validate_names_the_field_and_value() {
        let mut c = lead_like();
        c.m = -1.5;
        let e = c.validate().unwrap_err();
        assert!(e.contains("`coefficients.m` = -1.5"), "{e}");
        c.m = 0.1;
        c.c2 = f64::NAN;
        assert!(c.validate().unwrap_err().contains("`coefficients.c2`"));
        assert!(lead_like().validate().is_ok());
    }
}
