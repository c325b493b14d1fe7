//! The Harthong contact stiffness, Eq. 10 (= S1 of Eq. 12 + S2 of Eq. 13),
//! in the scaled form `S/(K2 R)` of Eq. 9.
//!
//! ```text
//! S/(K2 R) = α1 e^{β1 x} + γ1 e^{−δ1 x}  +  α2 max(0, ρ − ρ0)² / (1 − ρ),   x = h/R
//!            └────────── S1 (Eq. 12) ──┘     └──────── S2 (Eq. 13) ────────┘
//! ```
//!
//! S2 is singular at ρ = 1, and a DEM can push a pair density past 1 (overlapping
//! spheres outgrow their cells). [`StiffnessCap`] bounds S2 explicitly; every
//! capped evaluation is flagged in the returned [`Stiffness`] so callers count
//! them (docs/design.md §3).

use crate::HarthongCoefficients;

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

/// The Harthong law: coefficients of Eq. 10 and the S2 cap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harthong {
    pub coefficients: HarthongCoefficients,
    pub cap: StiffnessCap,
}

impl Harthong {
    pub fn new(coefficients: HarthongCoefficients, cap: StiffnessCap) -> Self {
        Self { coefficients, cap }
    }

    /// `S1/(K2 R) = α1 e^{β1 x} + γ1 e^{−δ1 x}` (Eq. 12), `x = h/R`.
    pub fn s1(&self, x: f64) -> f64 {
        let c = &self.coefficients;
        c.alpha1 * (c.beta1 * x).exp() + c.gamma1 * (-c.delta1 * x).exp()
    }

    /// `S2/(K2 R) = α2 max(0, ρ − ρ0)² / (1 − ρ)` (Eq. 13), before any cap;
    /// `+∞` for ρ ≥ 1 when ρ > ρ0.
    pub fn s2_uncapped(&self, rho: f64, rho0: f64) -> f64 {
        let d = (rho - rho0).max(0.0);
        if d == 0.0 {
            0.0
        } else if rho >= 1.0 {
            f64::INFINITY
        } else {
            self.coefficients.alpha2 * d * d / (1.0 - rho)
        }
    }

    /// The scaled stiffness `S/(K2 R)` at `x = h/R`, pair density ρ and
    /// detection density ρ0, with the cap applied to S2.
    pub fn stiffness(&self, x: f64, rho: f64, rho0: f64) -> Stiffness {
        let raw = self.s2_uncapped(rho, rho0);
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

    fn lead() -> Harthong {
        Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::None)
    }

    #[test]
    fn s2_vanishes_below_and_at_detection_density() {
        let law = lead();
        for (rho, rho0) in [(0.5, 0.6), (0.6, 0.6), (0.0, 0.0), (0.99, 0.995)] {
            assert_eq!(law.s2_uncapped(rho, rho0), 0.0);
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
        assert!((lead().s2_uncapped(0.9, 0.5) - 21.12).abs() < 1e-12);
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
