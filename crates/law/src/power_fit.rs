//! Least-squares fit of the total-strain power law σ = K2 ε^n2 (Eq. 2) to any
//! hardening curve, as the paper sets Eqs. 1 and 2 "equal to one another".
//!
//! # Method
//! 1. Sample the total uniaxial strain ε log-uniformly on [ε_min, ε_max]
//!    (default [0.1, 1.0], 200 samples: the strains that carry the contact
//!    force between h/R ≈ 0.05 and the dense end of compaction).
//! 2. For each ε find the uniaxial stress of the material: σ = Eε on the elastic
//!    line, else the root of εp + σ(εp)/E = ε by a bracketed solve.
//! 3. Fit ln σ = ln K2 + n2 ln ε by linear least squares (closed form).
//!
//! For the paper's lead (σY = 5, K1 = 15.5, n1 = 0.35, E = 10 GPa) this gives
//! K2 ≈ 20.26 MPa, n2 ≈ 0.236 against the paper's 20.5 and 0.24.

use crate::roots::solve_bracketed;
use crate::Material;
use serde::Serialize;

/// The strain range and sampling of the fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowerFitRange {
    /// Smallest total strain sampled.
    pub eps_min: f64,
    /// Largest total strain sampled.
    pub eps_max: f64,
    /// Number of log-uniform samples.
    pub samples: usize,
}

impl Default for PowerFitRange {
    fn default() -> Self {
        Self {
            eps_min: 0.1,
            eps_max: 1.0,
            samples: 200,
        }
    }
}

/// Result of [`fit_power_law`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowerFit {
    #[serde(rename = "K2")]
    pub k2: f64,
    pub n2: f64,
    /// RMS of the residuals of ln σ (≈ RMS relative error in σ).
    pub rms_log_residual: f64,
    pub range: PowerFitRange,
}

/// Errors of the power-law fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PowerFitError {
    #[error("power-law fit range needs 0 < eps_min < eps_max and samples >= 2, got eps_min = {eps_min}, eps_max = {eps_max}, samples = {samples}")]
    BadRange {
        eps_min: f64,
        eps_max: f64,
        samples: usize,
    },
}

/// Fit (K2, n2) of Eq. 2 to `material`'s uniaxial curve (method in module docs).
pub fn fit_power_law(material: &Material, range: PowerFitRange) -> Result<PowerFit, PowerFitError> {
    let PowerFitRange {
        eps_min,
        eps_max,
        samples,
    } = range;
    if !(eps_min > 0.0 && eps_max > eps_min && eps_max.is_finite() && samples >= 2) {
        return Err(PowerFitError::BadRange {
            eps_min,
            eps_max,
            samples,
        });
    }
    let (ln_lo, ln_hi) = (eps_min.ln(), eps_max.ln());
    let pts: Vec<(f64, f64)> = (0..samples)
        .map(|i| {
            let ln_eps = ln_lo + (ln_hi - ln_lo) * i as f64 / (samples - 1) as f64;
            (ln_eps, uniaxial_stress(material, ln_eps.exp()).ln())
        })
        .collect();
    let n = samples as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let n2 = sxy / sxx;
    let ln_k2 = my - n2 * mx;
    let rss: f64 = pts.iter().map(|p| (p.1 - ln_k2 - n2 * p.0).powi(2)).sum();
    Ok(PowerFit {
        k2: ln_k2.exp(),
        n2,
        rms_log_residual: (rss / n).sqrt(),
        range,
    })
}

/// Uniaxial stress at total strain ε (step 2 of the method).
pub fn uniaxial_stress(material: &Material, eps: f64) -> f64 {
    let e = material.elastic.young;
    let sigma0 = material.initial_yield();
    if e * eps <= sigma0 {
        return e * eps;
    }
    let g = |eps_p: f64| {
        (
            eps_p + material.flow_stress(eps_p) / e - eps,
            1.0 + material.hardening_modulus(eps_p) / e,
        )
    };
    let eps_p = solve_bracketed(g, 0.0, eps, 1e-14 * eps, 0.0)
        .expect("g(0) = σ0/E − ε < 0 and g(ε) = σ(ε)/E > 0 bracket the root");
    material.flow_stress(eps_p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Elastic, Hardening};

    fn material(hardening: Hardening) -> Material {
        Material {
            name: "test".into(),
            source: None,
            density: None,
            elastic: Elastic {
                young: 10000.0,
                poisson: 0.435,
            },
            hardening,
        }
    }

    /// The paper's lead: K2 = 20.5 ± 0.5 MPa, n2 = 0.24 ± 0.015 (issue tolerance).
    #[test]
    fn lead_gives_the_papers_power_law() {
        let lead = material(Hardening::Ludwik {
            sigma_y: 5.0,
            k: 15.5,
            n: 0.35,
        });
        let fit = fit_power_law(&lead, PowerFitRange::default()).unwrap();
        assert!((fit.k2 - 20.5).abs() <= 0.5, "K2 = {}", fit.k2);
        assert!((fit.n2 - 0.24).abs() <= 0.015, "n2 = {}", fit.n2);
    }

    /// A material that is a total-strain power law is fitted back exactly.
    #[test]
    fn power_law_material_is_recovered() {
        for (k, n) in [(20.5, 0.24), (100.0, 0.5), (20.5, 0.0)] {
            let fit = fit_power_law(
                &material(Hardening::Power { k, n }),
                PowerFitRange::default(),
            )
            .unwrap();
            assert!(
                (fit.k2 - k).abs() < 1e-9 * k && (fit.n2 - n).abs() < 1e-10,
                "{fit:?}"
            );
            assert!(fit.rms_log_residual < 1e-10);
        }
    }

    #[test]
    fn uniaxial_stress_is_elastic_below_yield() {
        let m = material(Hardening::Ludwik {
            sigma_y: 5.0,
            k: 15.5,
            n: 0.35,
        });
        assert_eq!(uniaxial_stress(&m, 1e-4), 1.0);
        let s = uniaxial_stress(&m, 0.5);
        let eps_p = 0.5 - s / 10000.0;
        assert!((s - m.flow_stress(eps_p)).abs() < 1e-9);
    }

    #[test]
    fn bad_range_is_rejected() {
        let m = material(Hardening::Power { k: 20.5, n: 0.24 });
        let r = PowerFitRange {
            eps_min: 0.0,
            eps_max: 1.0,
            samples: 10,
        };
        assert!(matches!(
            fit_power_law(&m, r),
            Err(PowerFitError::BadRange { .. })
        ));
    }
}
