//! Analytic references for a linear elastic sphere pressed by rigid planes:
//! Hertz's half-space law and the finite sphere between two plates.
//!
//! # Hertz (Johnson 1985, §4.2)
//! A rigid plane on an elastic sphere of radius `R`: `F = (4/3) E* √R δ^{3/2}`,
//! `E* = E/(1 − ν²)`, contact radius `a = (3 F R / 4 E*)^{1/3}`, pressure
//! `p(ρ) = p₀ √(1 − ρ²/a²)`, `p₀ = 3F/(2πa²)`. Here `δ` is the approach of
//! the plane to points *far* from the contact, in a half-space.
//!
//! # The sphere between two plates
//! A unit cell measures the approach of each plane to the sphere's *centre*,
//! at distance `R` from the contact. The centre of a half-space under the
//! same load would move by `O(F/(G R))` (Boussinesq), so the centre-based
//! approach is smaller than Hertz's `δ` by a term of relative size
//! `O(√(δ/R))`: at a given approach, the force exceeds Hertz's.
//!
//! [`SphereBetweenPlates`] computes that approach exactly in linear
//! elasticity for Hertz's pressure on two opposite caps (the pressure acts
//! along the plates' normal `e_z`): the traction on `r = R`,
//! `σ_rr = −p cos θ`, `σ_rθ = p sin θ` on each cap, is expanded in Legendre
//! modes, `σ_rr = Σ aₙ Pₙ(cos θ)`, `σ_rθ = Σ bₙ dPₙ/dθ` (even `n` only),
//! and each mode is solved with the two regular solid-harmonic families
//! (Love 1927, §§ 168–170) of `ωₙ = rⁿ Pₙ(cos θ)`:
//! * `u = ∇ωₙ`, divergence free;
//! * `u = r² ∇ωₙ + αₙ x ωₙ`, `αₙ = −2(3n + 1 − 4nν − 2ν)/(n + 5 − 4ν)`
//!   (the value that satisfies Navier's equations).
//!
//! With `A`, `B` the amplitudes of the two families, on `r = R = 1`:
//! * `σ_rθ = [2G(n − 1) A + G(2n + αₙ) B] dPₙ/dθ`,
//! * `σ_rr = [2G n(n − 1) A + c_B B] Pₙ`,
//!   `c_B = λ(2n + αₙ(n + 3)) + 2G(n + αₙ)(n + 1)`,
//! * `u_r(θ = 0) = n A + (n + αₙ) B`;
//!
//! the uniform mode `n = 0` is `u_r = a₀ R/(3K)`. The approach of a plate to
//! the centre is `−u_r` at the pole, summed over the modes. Taking Hertz's
//! pressure on the sphere is the leading-order approximation: the
//! finite-sphere correction displaces the small contact area almost
//! rigidly, which shifts `δ` but hardly the pressure (not quantified here;
//! the FE test agrees with this reference to 0.4–0.6 % for δ/R ≥ 0.002).
//!
//! The modes converge like a Fourier series of a function with a
//! square-root edge; [`SphereBetweenPlates::approach`] sums
//! `n ≤ 200 R/a`, which the tests show to be converged to 1e-4 of `δ`.

use std::f64::consts::PI;

/// Hertz's force at indentation `delta` of a rigid plane into a sphere of
/// `radius` and plane-strain modulus `e_star` (module docs).
pub fn hertz_force(e_star: f64, radius: f64, delta: f64) -> f64 {
    4.0 / 3.0 * e_star * radius.sqrt() * delta.max(0.0).powf(1.5)
}

/// Hertz's contact radius at force `force` (module docs).
pub fn hertz_contact_radius(e_star: f64, radius: f64, force: f64) -> f64 {
    (3.0 * force * radius / (4.0 * e_star)).cbrt()
}

/// A linear elastic sphere squeezed by two rigid frictionless plates at its
/// poles, each carrying `F` (module docs).
#[derive(Debug, Clone, Copy)]
pub struct SphereBetweenPlates {
    pub young: f64,
    pub poisson: f64,
    pub radius: f64,
}

/// Gauss–Legendre points on the cap.
const CAP_POINTS: usize = 400;

impl SphereBetweenPlates {
    /// `E* = E/(1 − ν²)`.
    pub fn e_star(&self) -> f64 {
        self.young / (1.0 - self.poisson * self.poisson)
    }

    /// Approach of each plate to the centre under the plate force `force`
    /// (`−u_r` at the pole; module docs).
    pub fn approach(&self, force: f64) -> f64 {
        if force <= 0.0 {
            return 0.0;
        }
        let a = hertz_contact_radius(self.e_star(), self.radius, force) / self.radius;
        let modes = (200.0 / a).ceil() as usize;
        self.pole_displacement(force, a, modes) * self.radius
    }

    /// The plate force at which each plate has approached the centre by
    /// `delta`: the inverse of [`Self::approach`] (monotone), by the secant
    /// method on `ln F` from Hertz's force.
    pub fn force(&self, delta: f64) -> f64 {
        if delta <= 0.0 {
            return 0.0;
        }
        let residual = |ln_f: f64| (self.approach(ln_f.exp()) / delta).ln();
        let mut x0 = hertz_force(self.e_star(), self.radius, delta).ln();
        let mut x1 = x0 + 0.05;
        let (mut r0, mut r1) = (residual(x0), residual(x1));
        for _ in 0..30 {
            if r1.abs() < 1e-12 || r1 == r0 {
                break;
            }
            let x2 = x1 - r1 * (x1 - x0) / (r1 - r0);
            (x0, r0) = (x1, r1);
            x1 = x2;
            r1 = residual(x1);
        }
        x1.exp()
    }

    /// `−u_r(R, θ = 0)/R` from the modes `n ≤ modes` for the Hertz
    /// pressure of `force` on caps of radius `a·R`.
    fn pole_displacement(&self, force: f64, a: f64, modes: usize) -> f64 {
        let (g, lambda) = self.lame();
        let bulk = lambda + 2.0 * g / 3.0;
        let cap = Cap::new(force, a, self.radius);
        // Uniform mode: a₀ = ∫ σ_rr dμ over both caps / 2.
        let mut u_pole = cap.integrate(|_, _| (1.0, 0.0)).0 / (3.0 * bulk);
        // Pₙ(μ) and P'ₙ(μ) at the cap points, by the three-term recurrence.
        let mut p_prev = vec![1.0; cap.mu.len()];
        let mut p = cap.mu.clone();
        let mut dp = vec![1.0; cap.mu.len()];
        let nu = self.poisson;
        for n in 2..=modes {
            let nf = n as f64;
            for k in 0..cap.mu.len() {
                let next = ((2.0 * nf - 1.0) * cap.mu[k] * p[k] - (nf - 1.0) * p_prev[k]) / nf;
                dp[k] = nf * p[k] + cap.mu[k] * dp[k];
                p_prev[k] = p[k];
                p[k] = next;
            }
            if n % 2 == 1 {
                continue;
            }
            let (sr, st) = cap.integrate(|k, sin| (p[k], -sin * dp[k]));
            let a_n = (2.0 * nf + 1.0) * sr;
            let b_n = (2.0 * nf + 1.0) / (nf * (nf + 1.0)) * st;
            let alpha = -2.0 * (3.0 * nf + 1.0 - 4.0 * nf * nu - 2.0 * nu) / (nf + 5.0 - 4.0 * nu);
            let c_b =
                lambda * (2.0 * nf + alpha * (nf + 3.0)) + 2.0 * g * (nf + alpha) * (nf + 1.0);
            // [2G(n−1)  G(2n+α)] [A]   [bₙ]
            // [2Gn(n−1) c_B    ] [B] = [aₙ]
            let (m11, m12) = (2.0 * g * (nf - 1.0), g * (2.0 * nf + alpha));
            let (m21, m22) = (2.0 * g * nf * (nf - 1.0), c_b);
            let det = m11 * m22 - m12 * m21;
            let amp_a = (b_n * m22 - m12 * a_n) / det;
            let amp_b = (m11 * a_n - m21 * b_n) / det;
            u_pole += nf * amp_a + (nf + alpha) * amp_b;
        }
        -u_pole
    }

    /// Shear modulus and Lamé's λ.
    fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.young, self.poisson);
        (
            e / (2.0 * (1.0 + nu)),
            e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        )
    }
}

/// Gauss points on one Hertz cap, `ρ = a sin φ` (which removes the
/// square-root edge of the pressure), with the traction components.
struct Cap {
    /// `μ = cos θ` at the points.
    mu: Vec<f64>,
    /// `sin θ`.
    sin: Vec<f64>,
    /// Weight × dθ/dφ × sin θ (so that `Σ w f = ∫ f dμ`).
    weight: Vec<f64>,
    /// `σ_rr = −p cos θ` and `σ_rθ = p sin θ`, MPa.
    traction: Vec<(f64, f64)>,
}

impl Cap {
    /// The cap of relative radius `a` under `force` on a sphere of `radius`.
    fn new(force: f64, a: f64, radius: f64) -> Self {
        let p0 = 3.0 * force / (2.0 * PI * (a * radius).powi(2));
        let (x, w) = gauss_legendre(CAP_POINTS);
        let mut cap = Cap {
            mu: Vec::new(),
            sin: Vec::new(),
            weight: Vec::new(),
            traction: Vec::new(),
        };
        for (x, w) in x.iter().zip(&w) {
            let phi = (x + 1.0) * PI / 4.0;
            let sin_t = a * phi.sin();
            let cos_t = (1.0 - sin_t * sin_t).sqrt();
            let dtheta = a * phi.cos() / cos_t;
            let p = p0 * phi.cos();
            cap.mu.push(cos_t);
            cap.sin.push(sin_t);
            cap.weight.push(w * PI / 4.0 * dtheta * sin_t);
            cap.traction.push((-p * cos_t, p * sin_t));
        }
        cap
    }

    /// `(∫ σ_rr f dμ, ∫ σ_rθ g dμ)` over the cap, with `(f, g)` at point `k`
    /// given `sin θ`.
    fn integrate(&self, fg: impl Fn(usize, f64) -> (f64, f64)) -> (f64, f64) {
        (0..self.mu.len()).fold((0.0, 0.0), |(sr, st), k| {
            let (f, g) = fg(k, self.sin[k]);
            let w = self.weight[k];
            (
                sr + w * self.traction[k].0 * f,
                st + w * self.traction[k].1 * g,
            )
        })
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on `Pₙ`).
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre_and_derivative(n, z);
            let dz = p / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        let (_, dp) = legendre_and_derivative(n, z);
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// `(Pₙ(z), P'ₙ(z))`.
fn legendre_and_derivative(n: usize, z: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, z);
    for k in 2..=n {
        let kf = k as f64;
        (p0, p1) = (p1, ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf);
    }
    let nf = n as f64;
    (p1, nf * (z * p1 - p0) / (z * z - 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lead's elasticity on the unit cells' sphere.
    const LEAD: SphereBetweenPlates = SphereBetweenPlates {
        young: 10_000.0,
        poisson: 0.435,
        radius: 5.0,
    };

    /// Displacement of one mode (`A`, `B`) of degree `n` at `x`, `R = 1`.
    fn mode_displacement(n: usize, nu: f64, amp: (f64, f64), x: [f64; 3]) -> [f64; 3] {
        let nf = n as f64;
        let r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
        let r = r2.sqrt();
        let mu = x[2] / r;
        // ω = rⁿ Pₙ(z/r); ∇ω by central differences of ω (independent of
        // the closed forms in the module).
        let omega = |y: [f64; 3]| {
            let ry = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
            ry.powi(n as i32) * legendre_and_derivative(n, y[2] / ry).0
        };
        let h = 1e-5;
        let grad: [f64; 3] = std::array::from_fn(|i| {
            let (mut xp, mut xm) = (x, x);
            xp[i] += h;
            xm[i] -= h;
            (omega(xp) - omega(xm)) / (2.0 * h)
        });
        let w = r.powi(n as i32) * legendre_and_derivative(n, mu).0;
        let alpha = -2.0 * (3.0 * nf + 1.0 - 4.0 * nf * nu - 2.0 * nu) / (nf + 5.0 - 4.0 * nu);
        std::array::from_fn(|i| amp.0 * grad[i] + amp.1 * (r2 * grad[i] + alpha * x[i] * w))
    }

    /// Strain of a displacement field by central differences.
    fn strain(u: &dyn Fn([f64; 3]) -> [f64; 3], x: [f64; 3], h: f64) -> [[f64; 3]; 3] {
        let grad: [[f64; 3]; 3] = std::array::from_fn(|j| {
            let (mut xp, mut xm) = (x, x);
            xp[j] += h;
            xm[j] -= h;
            let (up, um) = (u(xp), u(xm));
            std::array::from_fn(|i| (up[i] - um[i]) / (2.0 * h))
        });
        // grad[j][i] = ∂u_i/∂x_j
        std::array::from_fn(|i| std::array::from_fn(|j| 0.5 * (grad[j][i] + grad[i][j])))
    }

    fn stress(eps: [[f64; 3]; 3], g: f64, lambda: f64) -> [[f64; 3]; 3] {
        let tr = eps[0][0] + eps[1][1] + eps[2][2];
        std::array::from_fn(|i| {
            std::array::from_fn(|j| 2.0 * g * eps[i][j] + if i == j { lambda * tr } else { 0.0 })
        })
    }

    #[test]
    fn second_family_satisfies_navier() {
        // div σ = 0 by central differences of the stress at an interior point.
        let (g, lambda) = LEAD.lame();
        let nu = LEAD.poisson;
        for n in [2, 4, 8] {
            let u = |x: [f64; 3]| mode_displacement(n, nu, (0.0, 1.0), x);
            let x0 = [0.31, -0.22, 0.41];
            let h = 2e-3;
            let div: [f64; 3] = std::array::from_fn(|i| {
                (0..3)
                    .map(|j| {
                        let (mut xp, mut xm) = (x0, x0);
                        xp[j] += h;
                        xm[j] -= h;
                        let sp = stress(strain(&u, xp, 1e-3), g, lambda);
                        let sm = stress(strain(&u, xm, 1e-3), g, lambda);
                        (sp[i][j] - sm[i][j]) / (2.0 * h)
                    })
                    .sum()
            });
            // Scale: a stress gradient of the mode, G·n²·|x|^(n−1).
            let scale = g * (n * n) as f64;
            for d in div {
                assert!(d.abs() < 1e-4 * scale, "n = {n}: div σ = {div:?}");
            }
        }
    }

    #[test]
    fn mode_tractions_on_the_surface_match_the_closed_forms() {
        let (g, lambda) = LEAD.lame();
        let nu = LEAD.poisson;
        for n in [2, 6] {
            let nf = n as f64;
            let alpha = -2.0 * (3.0 * nf + 1.0 - 4.0 * nf * nu - 2.0 * nu) / (nf + 5.0 - 4.0 * nu);
            let c_b =
                lambda * (2.0 * nf + alpha * (nf + 3.0)) + 2.0 * g * (nf + alpha) * (nf + 1.0);
            let amp = (0.7, -0.3);
            let u = |x: [f64; 3]| mode_displacement(n, nu, amp, x);
            let theta: f64 = 0.6;
            let (s, c) = theta.sin_cos();
            let x = [s, 0.0, c];
            let sig = stress(strain(&u, x, 1e-4), g, lambda);
            let e_r = [s, 0.0, c];
            let e_t = [c, 0.0, -s];
            let t: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| sig[i][j] * e_r[j]).sum());
            let s_rr: f64 = (0..3).map(|i| t[i] * e_r[i]).sum();
            let s_rt: f64 = (0..3).map(|i| t[i] * e_t[i]).sum();
            let (p, dp) = legendre_and_derivative(n, c);
            let dp_dtheta = -s * dp;
            let want_rr = (2.0 * g * nf * (nf - 1.0) * amp.0 + c_b * amp.1) * p;
            let want_rt =
                (2.0 * g * (nf - 1.0) * amp.0 + g * (2.0 * nf + alpha) * amp.1) * dp_dtheta;
            let scale = g * nf * nf;
            assert!(
                (s_rr - want_rr).abs() < 1e-5 * scale,
                "n {n}: {s_rr} vs {want_rr}"
            );
            assert!(
                (s_rt - want_rt).abs() < 1e-5 * scale,
                "n {n}: {s_rt} vs {want_rt}"
            );
            // and the pole displacement n A + (n + α) B
            let up = u([0.0, 0.0, 1.0])[2];
            assert!((up - (nf * amp.0 + (nf + alpha) * amp.1)).abs() < 1e-6 * nf);
        }
    }

    #[test]
    fn small_contacts_approach_hertz() {
        // The finite-sphere correction is O(√(δ/R)): F/F_Hertz − 1 falls
        // with δ, roughly as √δ, towards 0.
        let e_star = LEAD.e_star();
        let excess = |d: f64| {
            LEAD.force(d * LEAD.radius) / hertz_force(e_star, LEAD.radius, d * LEAD.radius) - 1.0
        };
        let (e1, e2, e3) = (excess(1e-2), excess(1e-3), excess(1e-4));
        assert!(e1 > e2 && e2 > e3 && e3 > 0.0, "{e1} {e2} {e3}");
        assert!(e3 < 0.006, "{e3}");
        // √10 per decade, within 20 %.
        for ratio in [e1 / e2, e2 / e3] {
            assert!((ratio / 10f64.sqrt() - 1.0).abs() < 0.2, "{ratio}");
        }
    }

    #[test]
    fn series_is_converged() {
        let force = 500.0;
        let a = hertz_contact_radius(LEAD.e_star(), LEAD.radius, force) / LEAD.radius;
        let used = (200.0 / a).ceil() as usize;
        let d1 = LEAD.pole_displacement(force, a, used);
        let d2 = LEAD.pole_displacement(force, a, 2 * used);
        assert!((d1 / d2 - 1.0).abs() < 1e-4, "{d1} {d2}");
    }

    #[test]
    fn force_inverts_approach() {
        let f = LEAD.force(0.02);
        assert!((LEAD.approach(f) / 0.02 - 1.0).abs() < 1e-10);
    }
}
