//! Storåkers' contact law for two power-law hardening spheres, Eq. 14
//! (Storåkers, Biwa & Larsson 1997):
//!
//! ```text
//! F = 2^{1 − 3n/2} 3^{1 − n} π c^{2+n} K2 R0^{1 − n/2} h^{1 + n/2},
//! 1/R0 = 1/R1 + 1/R2,   c² = 1.43 e^{−0.97 n},   n = n2.
//! ```
//!
//! Sphere–wall contact uses the mirror convention of docs/design.md §2: the
//! wall is the symmetry plane between the sphere and its image, so an
//! indentation δ is an approach h = 2δ between sphere and image, with
//! R0 = R/2 as for two equal spheres.

/// The Storåkers law for a material (K2, n2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Storakers {
    pub k2: f64,
    pub n2: f64,
}

/// Effective radius `R0` with `1/R0 = 1/R1 + 1/R2`.
pub fn effective_radius(r1: f64, r2: f64) -> f64 {
    r1 * r2 / (r1 + r2)
}

/// Approach `h` and effective radius `R0` of a sphere of radius `r` indenting a
/// wall by `delta` (mirror convention: h = 2δ, R0 = r/2).
pub fn wall_contact(r: f64, delta: f64) -> (f64, f64) {
    (2.0 * delta, r / 2.0)
}

impl Storakers {
    /// `c² = 1.43 e^{−0.97 n2}`.
    pub fn c_squared(&self) -> f64 {
        1.43 * (-0.97 * self.n2).exp()
    }

    /// The prefactor `2^{1−3n/2} 3^{1−n} π c^{2+n}` of Eq. 14.
    fn prefactor(&self) -> f64 {
        let n = self.n2;
        2f64.powf(1.0 - 1.5 * n)
            * 3f64.powf(1.0 - n)
            * std::f64::consts::PI
            * self.c_squared().powf(1.0 + n / 2.0)
    }

    /// Force of Eq. 14 for approach `h` and effective radius `r0`; zero for h ≤ 0.
    pub fn force(&self, r0: f64, h: f64) -> f64 {
        if h <= 0.0 {
            return 0.0;
        }
        let n = self.n2;
        self.prefactor() * self.k2 * r0.powf(1.0 - n / 2.0) * h.powf(1.0 + n / 2.0)
    }

    /// Contact stiffness `dF/dh = (1 + n/2) F / h`.
    pub fn stiffness(&self, r0: f64, h: f64) -> f64 {
        if h <= 0.0 {
            return 0.0;
        }
        (1.0 + self.n2 / 2.0) * self.force(r0, h) / h
    }

    /// Scaled force `F/(K2 R²)` of two equal spheres of radius R (R0 = R/2) at
    /// `x = h/R`: `prefactor · 2^{n/2 − 1} · x^{1 + n/2}`, independent of K2 and R.
    pub fn scaled_force_equal_spheres(&self, x: f64) -> f64 {
        Storakers { k2: 1.0, ..*self }.force(0.5, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lead_force_by_hand() {
        // K2 = 20.5, n = 0.24, R1 = R2 = 5 mm → R0 = 2.5 mm, h = 0.5 mm. Each
        // factor evaluated separately (Python `math`, 8 digits):
        // 2^{0.64} = 1.5583292, 3^{0.76} = 2.3046881, c² = 1.43 e^{−0.2328} = 1.1330062,
        // c^{2.24} = (c²)^{1.12} = 1.1501121, R0^{0.88} = 2.2396864, h^{1.12} = 0.46009383
        // F = 1.5583292 × 2.3046881 × π × 1.1501121 × 20.5 × 2.2396864 × 0.46009383
        //   = 274.12513 N
        let law = Storakers { k2: 20.5, n2: 0.24 };
        let f = law.force(effective_radius(5.0, 5.0), 0.5);
        assert!((f - 274.125_13).abs() < 1e-4, "{f}");
    }

    #[test]
    fn no_force_without_overlap() {
        let law = Storakers { k2: 20.5, n2: 0.24 };
        assert_eq!(law.force(2.5, 0.0), 0.0);
        assert_eq!(law.force(2.5, -0.1), 0.0);
    }

    #[test]
    fn wall_contact_is_the_mirror_of_two_equal_spheres() {
        let law = Storakers { k2: 20.5, n2: 0.24 };
        let (h, r0) = wall_contact(5.0, 0.25);
        assert_eq!(law.force(r0, h), law.force(effective_radius(5.0, 5.0), 0.5));
    }

    #[test]
    fn scaled_force_is_scale_free() {
        let law = Storakers { k2: 20.5, n2: 0.24 };
        let x = 0.2;
        for r in [0.19, 5.0] {
            let f = law.force(r / 2.0, x * r) / (law.k2 * r * r);
            assert!((f - law.scaled_force_equal_spheres(x)).abs() < 1e-12);
        }
    }

    #[test]
    fn stiffness_is_the_derivative_of_force() {
        let law = Storakers { k2: 20.5, n2: 0.24 };
        let (r0, h, e) = (2.5, 0.4, 1e-6);
        let fd = (law.force(r0, h + e) - law.force(r0, h - e)) / (2.0 * e);
        assert!((law.stiffness(r0, h) - fd).abs() / fd < 1e-8);
    }
}
