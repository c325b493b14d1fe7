//! The finite rotation of a sphere's rigid part in a Newton step.
//!
//! # Why
//! With free rotations (no ties, [`super::PackingSettings::free_rotations`])
//! a sphere held at a few frictionless contacts has a nearly free rotation,
//! and a Newton correction may turn it by 0.1 rad. Added linearly, a
//! rotation `θ` about the centre moves a point at `r` by `θ × r`, which is
//! not a rotation: it stretches the sphere by `|θ|²/2` (4e-3 at 0.09 rad,
//! eight times lead's yield strain), so the correction that should turn the
//! sphere yields it (docs/notes/packing_solver.md, 2026-12-25).
//!
//! # The step
//! Split the nodal correction `d` of one sphere (nodes at `x`, weights `w`,
//! centre `c = Σ w x / Σ w`, `r = x − c`) into its mean translation
//! `t = Σ w d / Σ w`, its rotation `θ`, the least-squares fit
//! `J θ = Σ w r × (d − t)` with `J = Σ w (|r|² I − r rᵀ)`, and the rest
//! `d − t − θ × r`. The step keeps the translation and the rest and turns
//! `r` by the finite rotation `Q(θ)` instead of `I + [θ]×`:
//!
//! `x ← x + d + (Q(θ) − I − [θ]×) r`, with (Rodrigues, `φ = |θ|`)
//! `Q(θ) − I − [θ]× = (sin φ/φ − 1)[θ]× + (1 − cos φ)/φ² [θ]×²`,
//!
//! whose coefficients are taken from their series below `φ = 1e-3` (the
//! closed forms cancel there). The added term is of second order in `d`:
//! the step agrees with the linear one to first order, so Newton's slope and
//! its quadratic convergence are unchanged, and a rigid rotation of the
//! sphere is carried exactly whatever its size. The term is applied to the
//! step `α Δu` of each line-search trial as a whole (a shorter `α` is a
//! smaller rotation, not the same rotation scaled).

use nalgebra::{Matrix3, Vector3};

/// `(Q(θ) − I − [θ]×) r` for every `r` of one sphere (module docs): the
/// second-order term that turns the linear step `d` (per node) of the
/// sphere at `x` with node weights `w` into one whose rigid rotation is
/// finite. Zeros where the sphere has no rotation to fit (a degenerate `J`).
pub fn finite_rotation_terms(
    x: &[Vector3<f64>],
    w: &[f64],
    d: &[Vector3<f64>],
) -> Vec<Vector3<f64>> {
    let total: f64 = w.iter().sum();
    let centre = x.iter().zip(w).map(|(x, w)| x * *w).sum::<Vector3<f64>>() / total;
    let t = d.iter().zip(w).map(|(d, w)| d * *w).sum::<Vector3<f64>>() / total;
    let mut j = Matrix3::zeros();
    let mut m = Vector3::zeros();
    for ((x, d), &w) in x.iter().zip(d).zip(w) {
        let r = x - centre;
        j += (Matrix3::identity() * r.norm_squared() - r * r.transpose()) * w;
        m += r.cross(&(d - t)) * w;
    }
    let Some(theta) = j.try_inverse().map(|ji| ji * m) else {
        return vec![Vector3::zeros(); x.len()];
    };
    let (a, b) = rodrigues_excess(theta.norm());
    x.iter()
        .map(|x| {
            let r = x - centre;
            let tr = theta.cross(&r);
            tr * a + theta.cross(&tr) * b
        })
        .collect()
}

/// `(sin φ/φ − 1, (1 − cos φ)/φ²)`, by their series below `φ = 1e-3`.
fn rodrigues_excess(phi: f64) -> (f64, f64) {
    let p2 = phi * phi;
    if phi < 1e-3 {
        (-p2 / 6.0 + p2 * p2 / 120.0, 0.5 - p2 / 24.0)
    } else {
        (phi.sin() / phi - 1.0, (1.0 - phi.cos()) / p2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    /// A few points of a body (not symmetric), unit weights but one.
    fn body() -> (Vec<Vector3<f64>>, Vec<f64>) {
        let x = vec![
            Vector3::new(1.0, 0.2, -0.1),
            Vector3::new(-0.8, 0.5, 0.3),
            Vector3::new(0.1, -1.1, 0.4),
            Vector3::new(0.3, 0.2, 1.2),
            Vector3::new(-0.2, -0.4, -0.9),
            Vector3::new(2.0, 1.0, 0.5),
        ];
        let w = vec![1.0, 1.0, 2.0, 1.0, 1.0, 0.5];
        (x, w)
    }

    fn centre(x: &[Vector3<f64>], w: &[f64]) -> Vector3<f64> {
        x.iter().zip(w).map(|(x, w)| x * *w).sum::<Vector3<f64>>() / w.iter().sum::<f64>()
    }

    /// The linear field of a rigid motion (translation `t`, rotation `θ`
    /// about the centre) becomes that rigid motion exactly: the stepped
    /// points are the finite rotation of the old ones, plus `t`, for angles
    /// from 1e-6 (the series) to 0.5 rad.
    #[test]
    fn a_linearised_rigid_motion_steps_to_the_exact_rotation() {
        let (x, w) = body();
        let c = centre(&x, &w);
        let t = Vector3::new(0.01, -0.02, 0.03);
        for phi in [1e-6, 1e-3 * 0.999, 1e-3, 0.09, 0.5] {
            let theta = Vector3::new(0.3, -0.5, 0.8).normalize() * phi;
            let d: Vec<_> = x.iter().map(|x| t + theta.cross(&(x - c))).collect();
            let extra = finite_rotation_terms(&x, &w, &d);
            let q = Rotation3::new(theta);
            for ((x, d), e) in x.iter().zip(&d).zip(&extra) {
                let stepped = x + d + e;
                let exact = c + t + q * (x - c);
                let err = (stepped - exact).norm();
                assert!(err < 1e-14, "φ {phi}: {err:e}");
            }
        }
    }

    /// Distances between the points are kept by the stepped rigid motion
    /// (no stretch), where the linear step stretches a segment `Δ` by about
    /// `|θ × Δ|²/(2|Δ|²)` (φ²/2 across the axis).
    #[test]
    fn the_finite_step_does_not_stretch_where_the_linear_one_does() {
        let (x, w) = body();
        let c = centre(&x, &w);
        let theta = Vector3::new(0.0, 0.0, 0.09);
        let d: Vec<_> = x.iter().map(|x| theta.cross(&(x - c))).collect();
        let extra = finite_rotation_terms(&x, &w, &d);
        let (l0, lin, fin) = (
            (x[0] - x[1]).norm(),
            ((x[0] + d[0]) - (x[1] + d[1])).norm(),
            ((x[0] + d[0] + extra[0]) - (x[1] + d[1] + extra[1])).norm(),
        );
        assert!(
            (fin / l0 - 1.0).abs() < 1e-14,
            "finite step: {}",
            fin / l0 - 1.0
        );
        let stretch = lin / l0 - 1.0;
        let across = theta.cross(&(x[0] - x[1])).norm_squared() / (2.0 * l0 * l0);
        assert!(
            (stretch / across - 1.0).abs() < 0.01,
            "{stretch:e} against {across:e}"
        );
    }

    /// A deformation without rotation (a stretch about the centre, which
    /// carries no moment of `r × d`) gets no term, and the term of a mixed
    /// field is of second order: halving the field quarters it.
    #[test]
    fn the_term_is_of_second_order_and_absent_without_rotation() {
        let (x, w) = body();
        let c = centre(&x, &w);
        let stretch: Vec<_> = x.iter().map(|x| (x - c) * 1e-2).collect();
        let none = finite_rotation_terms(&x, &w, &stretch);
        assert!(none.iter().all(|e| e.norm() < 1e-18), "{none:?}");
        let theta = Vector3::new(0.02, 0.01, -0.03);
        let mixed = |s: f64| -> Vec<Vector3<f64>> {
            x.iter()
                .zip(&stretch)
                .map(|(x, e)| (theta.cross(&(x - c)) + e) * s)
                .collect()
        };
        let big = finite_rotation_terms(&x, &w, &mixed(1.0));
        let half = finite_rotation_terms(&x, &w, &mixed(0.5));
        for (b, h) in big.iter().zip(&half) {
            assert!(
                (b.norm() / h.norm() - 4.0).abs() < 1e-3,
                "{}",
                b.norm() / h.norm()
            );
        }
    }
}
