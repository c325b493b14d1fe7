//! The Harthong contact stiffness, Eq. 10 (= S1 of Eq. 12 + S2 of Eq. 13),
//! in the scaled form `S/(K2 R)` of Eq. 9.
//!
//! ```text
//! S/(K2 R) = α1 e^{β1 x} + γ1 e^{−δ1 x}  +  α2 max(0, ρ − ρ0)² / (1 − ρ),   x = h/R
//!            └────────── S1 (Eq. 12) ──┘     └──────── S2 (Eq. 13) ────────┘
//! ```
//!
//! The same incremental law carries the `power-decay` form
//! ([`crate::power_decay`]): `S1 = a x^m e^{bx} + c x`, S2 of Eq. 13 times
//! `e^{−c2 x}`; [`Harthong`] evaluates whichever [`LawCoefficients`] it holds.
//!
//! S2 is singular at ρ = 1, and a DEM can push a pair density past 1 (overlapping
//! spheres outgrow their cells). [`StiffnessCap`] bounds S2 explicitly; every
//! capped evaluation is flagged in the returned [`Stiffness`] so callers count
//! them (docs/design.md §3).

use crate::LawCoefficients;

/// Upper bound on the scaled incompressibility stiffness `S2/(K2 R)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StiffnessCap {
    /// No cap: S2 is `+∞` for ρ ≥ 1.
    None,
    /// `S2/(K2 R)` never exceeds this value; also used for ρ ≥ 1.
    Scaled(f64),
}

impl StiffnessCap {
    /// The historical cap: the stiffness of a cylinder of the sphere's bulk
    /// modulus, `S2 ≤ K_b R` with `K_b = E / (3 (1 − 2ν))`, i.e.
    /// `S2/(K2 R) ≤ K_b / K2`.
    pub fn bulk_modulus(e: f64, nu: f64, k2: f64) -> Self {
        StiffnessCap::Scaled(e / (3.0 * (1.0 - 2.0 * nu)) / k2)
    }
}

/// One evaluation of the scaled stiffness, split into its two terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffness {
    /// `S1/(K2 R)`, Eq. 12.
    pub s1: f64,
    /// `S2/(K2 R)`, Eq. 13, after the cap.
    pub s2: f64,
    /// True when S2 was replaced by the cap.
    pub capped: bool,
}

impl Stiffness {
    /// `S/(K2 R) = S1 + S2`, Eq. 8.
    pub fn total(&self) -> f64 {
        self.s1 + self.s2
    }
}

/// The Harthong law: the coefficients of its form (Eq. 10 or `power-decay`)
/// and the S2 cap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harthong {
    pub coefficients: LawCoefficients,
    pub cap: StiffnessCap,
}

impl Harthong {
    pub fn new(coefficients: impl Into<LawCoefficients>, cap: StiffnessCap) -> Self {
        Self {
            coefficients: coefficients.into(),
            cap,
        }
    }

    /// `S1/(K2 R)` at `x = h/R`: Eq. 12, `α1 e^{β1 x} + γ1 e^{−δ1 x}`, or
    /// `a x^m e^{bx} + c x` (`power-decay`).
    pub fn s1(&self, x: f64) -> f64 {
        match &self.coefficients {
            LawCoefficients::Eq10(c) => {
                c.alpha1 * (c.beta1 * x).exp() + c.gamma1 * (-c.delta1 * x).exp()
            }
            LawCoefficients::PowerDecay(c) => c.s1(x),
        }
    }

    /// `∫₀ˣ S1 dξ`, the force of simple compression `F/(K2 R²)` (S2 = 0):
    /// Eq. 12 gives `α1/β1 (e^{β1 x} − 1) + γ1/δ1 (1 − e^{−δ1 x})`,
    /// `power-decay` its series ([`crate::power_decay::power_exp_integral`]).
    pub fn s1_integral(&self, x: f64) -> f64 {
        match &self.coefficients {
            LawCoefficients::Eq10(c) => {
                c.alpha1 / c.beta1 * ((c.beta1 * x).exp() - 1.0)
                    + c.gamma1 / c.delta1 * (1.0 - (-c.delta1 * x).exp())
            }
            LawCoefficients::PowerDecay(c) => c.s1_integral(x),
        }
    }

    /// `S2/(K2 R)` before any cap: Eq. 13, `α2 max(0, ρ − ρ0)² / (1 − ρ)`,
    /// times `e^{−c2 x}` for `power-decay`; `+∞` for ρ ≥ 1 when ρ > ρ0.
    pub fn s2_uncapped(&self, x: f64, rho: f64, rho0: f64) -> f64 {
        let d = (rho - rho0).max(0.0);
        let (alpha2, factor) = match &self.coefficients {
            LawCoefficients::Eq10(c) => (c.alpha2, 1.0),
            LawCoefficients::PowerDecay(c) => (c.alpha2, c.s2_factor(x)),
        };
        if d == 0.0 {
            0.0
        } else if rho >= 1.0 {
            f64::INFINITY
        } else {
            alpha2 * d * d / (1.0 - rho) * factor
        }
    }

    /// The scaled stiffness `S/(K2 R)` at `x = h/R`, pair density ρ and
    /// detection density ρ0, with the cap applied to S2.
    pub fn stiffness(&self, x: f64, rho: f64, rho0: f64) -> Stiffness {
        let raw = self.s2_uncapped(x, rho, rho0);
        let (s2, capped) = match self.cap {
            StiffnessCap::Scaled(max) if raw > max => (max, true),
            _ => (raw, false),
        };
        Stiffness {
            s1: self.s1(x),
            s2,
            capped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::HarthongCoefficients;

    fn lead() -> Harthong {
        Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::None)
    }

    #[test]
    fn s2_vanishes_below_and_at_detection_density() {
        let law = lead();
        for (rho, rho0) in [(0.5, 0.6), (0.6, 0.6), (0.0, 0.0), (0.99, 0.995)] {
            assert_eq!(law.s2_uncapped(0.1, rho, rho0), 0.0);
            assert_eq!(law.stiffness(0.1, rho, rho0).s2, 0.0);
        }
    }

    #[test]
    fn s1_at_zero_overlap_is_alpha1_plus_gamma1() {
        let c = HarthongCoefficients::paper(0.24);
        assert!((lead().s1(0.0) - (c.alpha1 + c.gamma1)).abs() < 1e-14);
    }

    #[test]
    fn s2_by_hand() {
        // α2 (0.9 − 0.5)² / 0.1 = 13.2 × 0.16 / 0.1 = 21.12
        assert!((lead().s2_uncapped(0.3, 0.9, 0.5) - 21.12).abs() < 1e-12);
    }

    fn power_decay(m: f64, c: f64, c2: f64) -> Harthong {
        Harthong::new(
            crate::power_decay::PowerDecayCoefficients {
                a: 0.8308,
                m,
                b: 1.96,
                c,
                alpha2: 13.2,
                c2,
            },
            StiffnessCap::None,
        )
    }

    #[test]
    fn power_decay_with_m_c_c2_zero_is_eq10_without_its_second_exponential() {
        let pd = power_decay(0.0, 0.0, 0.0);
        let eq10 = Harthong::new(
            HarthongCoefficients {
                gamma1: 0.0,
                ..HarthongCoefficients::paper(0.24)
            },
            StiffnessCap::None,
        );
        for (x, rho) in [(0.0, 0.6), (0.3, 0.8), (0.9, 0.97)] {
            let (a, b) = (pd.stiffness(x, rho, 0.55), eq10.stiffness(x, rho, 0.55));
            assert!(
                (a.s1 - b.s1).abs() < 1e-14 && (a.s2 - b.s2).abs() < 1e-12,
                "{x}"
            );
            assert!(
                (pd.s1_integral(x) - eq10.s1_integral(x)).abs() < 1e-13,
                "{x}"
            );
        }
    }

    #[test]
    fn power_decay_s2_is_eq13_times_the_decay_by_hand() {
        // α2 (0.9 − 0.5)²/0.1 e^{−0.8 · 0.5} = 21.12 · 0.670320046 = 14.15715937
        let law = power_decay(0.1, 2.0, 0.8);
        let s2 = law.s2_uncapped(0.5, 0.9, 0.5);
        assert!((s2 - 21.12 * (-0.4f64).exp()).abs() < 1e-12, "{s2}");
        assert!((s2 - 14.157_159_37).abs() < 1e-7, "{s2}");
        assert!(law.s2_uncapped(0.5, 1.0, 0.5).is_infinite());
    }

    #[test]
    fn the_s1_integral_has_s1_as_its_derivative_in_both_forms() {
        for law in [lead(), power_decay(0.09, 2.0, 0.8)] {
            for x in [0.05, 0.4, 1.0] {
                let e = 1e-6;
                let fd = (law.s1_integral(x + e) - law.s1_integral(x - e)) / (2.0 * e);
                assert!((fd - law.s1(x)).abs() < 1e-8 * law.s1(x), "{x}");
            }
        }
    }

    #[test]
    fn cap_bounds_s2_and_is_flagged() {
        let law = Harthong::new(
            HarthongCoefficients::paper(0.24),
            StiffnessCap::Scaled(100.0),
        );
        let free = law.stiffness(0.2, 0.9, 0.5);
        assert!(!free.capped && free.s2 < 100.0);
        let near_one = law.stiffness(0.2, 0.999, 0.5);
        assert!(near_one.capped && near_one.s2 == 100.0);
        let past_one = law.stiffness(0.2, 1.2, 0.5);
        assert!(past_one.capped && past_one.s2 == 100.0);
        assert!(lead().stiffness(0.2, 1.2, 0.5).s2.is_infinite());
    }

    #[test]
    fn bulk_modulus_cap_for_lead() {
        // K_b = 10000 / (3 × 0.13) = 25641 MPa; / 20.5 = 1250.8
        let StiffnessCap::Scaled(c) = StiffnessCap::bulk_modulus(10000.0, 0.435, 20.5) else {
            panic!("expected a scaled cap")
        };
        assert!((c - 10000.0 / 0.39 / 20.5).abs() < 1e-9);
    }
}
