//! Restarted GMRES with right preconditioning, for systems whose matrix is
//! only applied (Saad, Iterative Methods for Sparse Linear Systems, 2003,
//! Alg. 6.9 with the preconditioned basis of §9.3.2).
//!
//! # Algorithm ([`gmres`], for `A x = b` with preconditioner `M⁻¹`)
//! 1. `r = b − A x`, `β = ‖r‖`; stop if `β ≤ tol ‖b‖`.
//! 2. Arnoldi on `A M⁻¹` from `v₁ = r/β`: `zⱼ = M⁻¹ vⱼ`, `w = A zⱼ`,
//!    modified Gram–Schmidt against `v₁ … vⱼ` into column `j` of the
//!    Hessenberg `H`; Givens rotations keep `H` upper triangular and the
//!    residual norm of the least-squares problem `min ‖β e₁ − H y‖` is
//!    `|gⱼ₊₁|`, read without forming `x`.
//! 3. When `|gⱼ₊₁| ≤ tol ‖b‖` or after `restart` vectors: solve `H y = g`,
//!    `x += Σ yⱼ zⱼ`; back to 1 unless converged or out of iterations.
//!
//! The reductions are serial sums in index order: the result is the same
//! bit for bit on any thread count.

/// The outcome of a converged [`gmres`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GmresInfo {
    /// Arnoldi steps over all cycles.
    pub iterations: usize,
    /// `‖b − A x‖ / ‖b‖` estimated by the last cycle.
    pub relative_residual: f64,
}

/// `v ↦ M⁻¹ v`, a preconditioner that may fail.
pub type Preconditioner<'a> = dyn FnMut(&[f64]) -> Result<Vec<f64>, String> + 'a;

/// Solve `A x = b` from `x` (in place) by GMRES(`restart`) with right
/// preconditioner `m` (`M⁻¹ v`), to `‖b − A x‖ ≤ tol ‖b‖` within
/// `max_iterations` Arnoldi steps (module docs).
pub fn gmres(
    a: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    m: &mut Preconditioner<'_>,
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    restart: usize,
    max_iterations: usize,
) -> Result<GmresInfo, String> {
    let b_norm = norm(b);
    if b_norm == 0.0 {
        x.fill(0.0);
        return Ok(GmresInfo {
            iterations: 0,
            relative_residual: 0.0,
        });
    }
    let restart = restart.max(1);
    let mut iterations = 0;
    let mut relative = f64::INFINITY;
    loop {
        // Step 1.
        let ax = a(x);
        let r: Vec<f64> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
        let beta = norm(&r);
        relative = relative.min(beta / b_norm);
        if beta <= tol * b_norm {
            return Ok(GmresInfo {
                iterations,
                relative_residual: beta / b_norm,
            });
        }
        if iterations >= max_iterations {
            return Err(format!(
                "GMRES: {iterations} iterations without convergence (relative residual {:.3e}, tolerance {tol:.1e})",
                beta / b_norm
            ));
        }
        // Step 2.
        let mut v: Vec<Vec<f64>> = vec![r.iter().map(|ri| ri / beta).collect()];
        let mut z: Vec<Vec<f64>> = Vec::with_capacity(restart);
        let mut h: Vec<Vec<f64>> = Vec::with_capacity(restart);
        let (mut cs, mut sn): (Vec<f64>, Vec<f64>) =
            (Vec::with_capacity(restart), Vec::with_capacity(restart));
        let mut g = vec![beta];
        let mut done = false;
        for j in 0..restart {
            let zj = m(&v[j])?;
            let mut w = a(&zj);
            z.push(zj);
            let mut col = vec![0.0; j + 2];
            for (i, vi) in v.iter().enumerate() {
                let hij = dot(&w, vi);
                col[i] = hij;
                for (wk, vk) in w.iter_mut().zip(vi) {
                    *wk -= hij * vk;
                }
            }
            let wn = norm(&w);
            col[j + 1] = wn;
            for i in 0..j {
                let (c, s) = (cs[i], sn[i]);
                let (a0, a1) = (col[i], col[i + 1]);
                col[i] = c * a0 + s * a1;
                col[i + 1] = -s * a0 + c * a1;
            }
            let rho = col[j].hypot(col[j + 1]);
            let (c, s) = if rho == 0.0 {
                (1.0, 0.0)
            } else {
                (col[j] / rho, col[j + 1] / rho)
            };
            col[j] = rho;
            col[j + 1] = 0.0;
            cs.push(c);
            sn.push(s);
            let gj = g[j];
            g[j] = c * gj;
            g.push(-s * gj);
            h.push(col);
            iterations += 1;
            relative = g[j + 1].abs() / b_norm;
            if relative <= tol || iterations >= max_iterations || wn == 0.0 {
                done = true;
                break;
            }
            v.push(w.iter().map(|wk| wk / wn).collect());
        }
        // Step 3.
        let k = h.len();
        let mut y = vec![0.0; k];
        for i in (0..k).rev() {
            let mut s = g[i];
            for l in i + 1..k {
                s -= h[l][i] * y[l];
            }
            y[i] = s / h[i][i];
        }
        for (zj, yj) in z.iter().zip(&y) {
            for (xk, zk) in x.iter_mut().zip(zj) {
                *xk += yj * zk;
            }
        }
        // Back to step 1, which confirms convergence on the true residual.
        let _ = done;
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A nonsymmetric tridiagonal system, unpreconditioned and with the
    /// exact inverse of its diagonal as preconditioner, against the
    /// solution it was made from.
    #[test]
    fn gmres_solves_a_tridiagonal_system_to_its_tolerance() {
        let n = 200;
        let apply = |x: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    let mut y = (4.0 + i as f64 / n as f64) * x[i];
                    if i > 0 {
                        y -= 1.3 * x[i - 1];
                    }
                    if i + 1 < n {
                        y -= 0.7 * x[i + 1];
                    }
                    y
                })
                .collect()
        };
        let exact: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let b = apply(&exact);
        for (restart, precondition) in [(10, false), (30, true), (300, false)] {
            let mut x = vec![0.0; n];
            let info = gmres(
                &mut |v| apply(v),
                &mut |v| {
                    Ok(if precondition {
                        v.iter()
                            .enumerate()
                            .map(|(i, vi)| vi / (4.0 + i as f64 / n as f64))
                            .collect()
                    } else {
                        v.to_vec()
                    })
                },
                &b,
                &mut x,
                1e-12,
                restart,
                1000,
            )
            .unwrap();
            let err = x
                .iter()
                .zip(&exact)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-10, "restart {restart}: error {err:e}");
            assert!(info.relative_residual <= 1e-12, "{info:?}");
        }
        // Too few iterations is an error that says so.
        let mut x = vec![0.0; n];
        let e = gmres(
            &mut |v| apply(v),
            &mut |v| Ok(v.to_vec()),
            &b,
            &mut x,
            1e-14,
            2,
            3,
        )
        .unwrap_err();
        assert!(e.contains("without convergence"), "{e}");
    }
}
