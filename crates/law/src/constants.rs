//! The constants a material gives its contact laws: `K2` and `n2` of the
//! power-law fit of its hardening curve (Eq. 2) and the cap of `S2`
//! (Eq. 10), the stiffness of a cylinder of the material's bulk modulus
//! ([`StiffnessCap::bulk_modulus`]).
//!
//! Every law of one material is built here, so the paper's law (Eq. 11 at
//! the material's n2), a fitted Harthong law and Storåkers' law (Eq. 14)
//! share the same K2, n2 and cap wherever they are compared: in the unit
//! cells' reference curves, the DEM of `densify calibrate` and `densify
//! mdem compare`.

use crate::{
    Harthong, HarthongCoefficients, LawCoefficients, Material, PowerFit, StiffnessCap, Storakers,
};

/// `K2` (MPa), `n2` and the `S2` cap of one material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawConstants {
    pub k2: f64,
    pub n2: f64,
    pub cap: StiffnessCap,
}

impl LawConstants {
    /// The material's constants: `K2`, `n2` of `fit` (its power-law fit)
    /// and the bulk-modulus cap of its elastic constants.
    pub fn of(material: &Material, fit: &PowerFit) -> Self {
        let e = &material.elastic;
        Self {
            k2: fit.k2,
            n2: fit.n2,
            cap: StiffnessCap::bulk_modulus(e.young, e.poisson, fit.k2),
        }
    }

    /// The Harthong law of `coefficients` (Eq. 10 or `power-decay`), capped.
    pub fn harthong(&self, coefficients: impl Into<LawCoefficients>) -> Harthong {
        Harthong::new(coefficients, self.cap)
    }

    /// Eq. 10 with the paper's coefficients at `n2` (Eq. 11), capped.
    pub fn paper(&self) -> Harthong {
        self.harthong(HarthongCoefficients::paper(self.n2))
    }

    /// Storåkers' law (Eq. 14) for `K2`, `n2`.
    pub fn storakers(&self) -> Storakers {
        Storakers {
            k2: self.k2,
            n2: self.n2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{fit_power_law, Elastic, Hardening, PowerFitRange};

    /// On a material whose curve is Eq. 2 itself (σ = K ε^n), the
    /// constants carry K and n; the cap is the bulk modulus over K2,
    /// `E / (3 (1 − 2ν)) / K2`; the laws carry them.
    #[test]
    fn the_constants_of_a_power_law_material_are_its_k_n_and_bulk_modulus() {
        let material = Material {
            name: "power".into(),
            source: None,
            density: None,
            elastic: Elastic {
                young: 10_000.0,
                poisson: 0.25,
            },
            hardening: Hardening::Power { k: 20.0, n: 0.3 },
        };
        let fit = fit_power_law(&material, PowerFitRange::default()).unwrap();
        let c = LawConstants::of(&material, &fit);
        assert!((c.k2 - 20.0).abs() < 1e-6 * 20.0, "K2 {}", c.k2);
        assert!((c.n2 - 0.3).abs() < 1e-6, "n2 {}", c.n2);
        // K_b = 10 000 / (3 · 0.5) MPa.
        match c.cap {
            StiffnessCap::Scaled(s) => {
                let want = 10_000.0 / 1.5 / c.k2;
                assert!((s - want).abs() < 1e-12 * want, "{s} against {want}")
            }
            StiffnessCap::None => panic!("no cap"),
        }
        assert_eq!(
            c.paper(),
            Harthong::new(HarthongCoefficients::paper(c.n2), c.cap)
        );
        assert_eq!(c.storakers(), Storakers { k2: c.k2, n2: c.n2 });
    }
}
