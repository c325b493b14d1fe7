//! Contacts of planes that move with the lattice (`motion = "lattice"`,
//! [`crate::unit_cell`]): their approach, the DEM law's force on them with
//! the contact criterion (7), and the onset of a contact in an FE curve.
//!
//! # Approach of a lattice plane
//! A plane at initial distance `d` from the centre sits at `d λ`, λ = 1 − x/2,
//! `x = h/R` of the primary contacts (planes at `d = R`). It is the mirror
//! plane of a neighbour whose centre is at `2dλ`, so by the centre-distance
//! definition (docs/design.md §2) its approach is
//!
//! ```text
//! h/R = 2 − 2 (d/R) λ = 2 − 2δ + δ x,      δ = d/R,
//! ```
//!
//! linear in `x` with slope δ. Criterion (7) detects the contact when
//! `h ≥ 0`, i.e. from `x_on = 2 (1 − 1/δ)` (the plane comes closer than R).
//!
//! # Law force ([`law_force`])
//! Eq. 6 along the path: `F/(K2R²) = ∫ S(h/R, ρ, ρ0)/(K2R) d(h/R)` from the
//! detection, with `ρ0` the cell density at detection and `ρ(x)` the cell
//! density (one sphere per cell, so the pair density of Eq. 5 is the cell's).
//! Each grid interval is integrated by composite Simpson on 16 sub-intervals
//! (split at `x_on`), in `x` with `d(h/R) = δ dx`.

use densify_law::Harthong;

/// Scaled approach `h/R` at `x` of a lattice plane at `d_over_r = d/R`.
pub fn approach(d_over_r: f64, x: f64) -> f64 {
    2.0 - 2.0 * d_over_r + d_over_r * x
}

/// `x = h/R` of the primaries at which criterion (7) detects a lattice
/// plane at `d_over_r` (0 for a plane that touches initially).
pub fn detection_x(d_over_r: f64) -> f64 {
    (2.0 * (1.0 - 1.0 / d_over_r)).max(0.0)
}

/// The law's force `F/(K2R²)` on a lattice plane at `d_over_r` at every
/// `xs` (non-decreasing, from ≥ 0), the cell density being `rho(x)`
/// (module docs). Zero before detection.
pub fn law_force(law: &Harthong, d_over_r: f64, xs: &[f64], rho: &dyn Fn(f64) -> f64) -> Vec<f64> {
    const SUB: usize = 16;
    let x_on = detection_x(d_over_r);
    let rho0 = rho(x_on);
    let s = |x: f64| {
        law.stiffness(approach(d_over_r, x).max(0.0), rho(x), rho0)
            .total()
            * d_over_r
    };
    let simpson = |a: f64, b: f64| {
        let h = (b - a) / SUB as f64;
        let mut sum = s(a) + s(b);
        for k in 1..SUB {
            sum += s(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    };
    let mut force = 0.0;
    let mut prev = 0.0_f64;
    xs.iter()
        .map(|&x| {
            let a = prev.max(x_on);
            if x > a {
                force += simpson(a, x);
            }
            prev = prev.max(x);
            force
        })
        .collect()
}

/// Linear interpolation of `y` against a non-decreasing `t` at `t0`
/// (None outside the data).
pub fn interpolate(t: &[f64], y: &[f64], t0: f64) -> Option<f64> {
    let i = t.iter().position(|&v| v >= t0)?;
    if i == 0 {
        return (t[0] == t0).then_some(y[0]);
    }
    let w = (t0 - t[i - 1]) / (t[i] - t[i - 1]);
    Some(y[i - 1] + w * (y[i] - y[i - 1]))
}

/// Where a contact first carries load in an FE curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Onset {
    /// ρ of the first step whose force exceeds the threshold.
    pub rho: f64,
    /// ρ of the step before it (the onset lies between the two).
    pub rho_before: f64,
    /// h/R of the primaries at the first step above the threshold.
    pub x: f64,
}

/// Relative threshold of an onset: a contact carries load when its force
/// exceeds this fraction of the reference (primary) force.
pub const ONSET_THRESHOLD: f64 = 1e-3;

/// The first index `i` with `force[i] > ONSET_THRESHOLD × reference[i]`, as
/// an [`Onset`] with `rho[i]`, `rho[i−1]` (or the same at `i = 0`) and `x[i]`.
pub fn onset(x: &[f64], rho: &[f64], force: &[f64], reference: &[f64]) -> Option<Onset> {
    let i = force
        .iter()
        .zip(reference)
        .position(|(f, r)| *f > ONSET_THRESHOLD * r.abs() && *f > 0.0)?;
    Some(Onset {
        rho: rho[i],
        rho_before: rho[i.saturating_sub(1)],
        x: x[i],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use densify_law::{integrate_path, CellPath, HarthongCoefficients, StiffnessCap};

    fn law() -> Harthong {
        Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::None)
    }

    #[test]
    fn primary_force_matches_the_law_crates_adaptive_integration() {
        // Independent reference: densify_law::integrate_path (adaptive Simpson
        // to 1e-11) along the BCC path; the primary plane is at d = R.
        let xs: Vec<f64> = (1..=40).map(|k| k as f64 * 0.005).collect();
        let path = CellPath::BccHydro;
        let reference = integrate_path(&law(), path, &xs, 0.999).unwrap();
        let ours = law_force(&law(), 1.0, &xs, &|x| path.rho(x));
        for (p, f) in reference.points.iter().zip(&ours) {
            assert!(
                (p.force - f).abs() <= 1e-9 * p.force.max(1e-3),
                "{} {} {f}",
                p.x,
                p.force
            );
        }
    }

    #[test]
    fn a_far_plane_is_detected_where_it_comes_closer_than_r() {
        // BCC axis plane at 2R/√3: λ = √3/2 at detection, x = 2 − √3.
        let d = 2.0 / 3f64.sqrt();
        assert!((detection_x(d) - (2.0 - 3f64.sqrt())).abs() < 1e-15);
        assert!(approach(d, detection_x(d)).abs() < 1e-15);
        assert_eq!(detection_x(1.0), 0.0);
        // No force before detection, positive after it (ρ held below 1).
        let xs = [0.1, 0.2, 0.28, 0.3];
        let f = law_force(&law(), d, &xs, &|_| 0.7);
        assert_eq!(&f[..2], &[0.0, 0.0]);
        assert!(f[2] > 0.0 && f[3] > f[2]);
        // Without the S2 term (ρ = ρ0 = const) F is ∫ S1 dh from 0 to h3.
        let h3 = approach(d, 0.3);
        let c = HarthongCoefficients::paper(0.24);
        let exact = c.alpha1 / c.beta1 * ((c.beta1 * h3).exp() - 1.0)
            + c.gamma1 / c.delta1 * (1.0 - (-c.delta1 * h3).exp());
        assert!((f[3] - exact).abs() < 1e-9 * exact, "{} {exact}", f[3]);
    }

    #[test]
    fn onset_is_the_first_step_above_the_threshold() {
        let x = [0.1, 0.2, 0.3, 0.4];
        let rho = [0.7, 0.75, 0.8, 0.85];
        let reference = [1.0, 2.0, 3.0, 4.0];
        let force = [0.0, 0.001, 0.0031, 0.1];
        let o = onset(&x, &rho, &force, &reference).unwrap();
        assert_eq!((o.rho, o.rho_before, o.x), (0.8, 0.75, 0.3));
        assert_eq!(onset(&x, &rho, &[0.0; 4], &reference), None);
        assert!((interpolate(&rho, &x, 0.775).unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(interpolate(&rho, &x, 0.9), None);
    }
}
