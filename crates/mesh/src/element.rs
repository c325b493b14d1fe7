//! Reference TET10 and TRI6 elements: node orderings, shape functions and the
//! quadrature rules used by the mesh checks.
//!
//! Reference tetrahedron: corners `ξ0 = (0,0,0)`, `ξ1 = (1,0,0)`, `ξ2 = (0,1,0)`,
//! `ξ3 = (0,0,1)`, barycentric coordinates `L0 = 1 − ξ − η − ζ`, `L1 = ξ`,
//! `L2 = η`, `L3 = ζ`. Quadratic shape functions: corner `i`,
//! `N_i = L_i (2 L_i − 1)`; edge node on edge `(a, b)`, `N = 4 L_a L_b`.

/// Edge `(a, b)` carrying TET10 node `4 + k` in the project (VTK/ABAQUS) order.
pub const TET10_EDGES: [[usize; 2]; 6] = [[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3]];

/// Edge `(a, b)` carrying TRI6 node `3 + k` (gmsh, VTK and ABAQUS agree).
pub const TRI6_EDGES: [[usize; 2]; 3] = [[0, 1], [1, 2], [2, 0]];

/// `project[k] = gmsh[GMSH_TET10[k]]`: gmsh type 11 stores edge `(2,3)` as
/// node 8 and edge `(1,3)` as node 9, VTK and ABAQUS the other way round.
pub const GMSH_TET10: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 9, 8];

/// Faces of a tetrahedron as corner triples, in ABAQUS order `S1..S4`
/// (1-based ABAQUS nodes {1,2,3}, {1,2,4}, {2,3,4}, {1,3,4}), each ordered so
/// that its right-hand normal points out of a positively oriented element
/// (`det(x1 − x0, x2 − x0, x3 − x0) > 0`).
pub const TET_FACES: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];

/// The TRI6 (corners then edge nodes in [`TRI6_EDGES`] order) of face `f` of
/// the TET10 `tet` (project order).
pub fn tet10_face(tet: &[usize; 10], f: usize) -> [usize; 6] {
    let [a, b, c] = TET_FACES[f];
    let mid = |p: usize, q: usize| tet[4 + edge_index(p, q)];
    [tet[a], tet[b], tet[c], mid(a, b), mid(b, c), mid(c, a)]
}

/// Index `k` in [`TET10_EDGES`] of the edge joining corners `p` and `q`.
fn edge_index(p: usize, q: usize) -> usize {
    TET10_EDGES
        .iter()
        .position(|e| (e[0] == p && e[1] == q) || (e[0] == q && e[1] == p))
        .expect("p and q are distinct corners of a tetrahedron")
}

/// Gradients `∂L_i/∂ξ` of the barycentric coordinates.
const DL: [[f64; 3]; 4] = [
    [-1.0, -1.0, -1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// Barycentric coordinates of the reference point `xi`.
fn barycentric(xi: [f64; 3]) -> [f64; 4] {
    [1.0 - xi[0] - xi[1] - xi[2], xi[0], xi[1], xi[2]]
}

/// TET10 shape-function gradients `∂N_k/∂ξ` at `xi`:
/// corners `(4 L_i − 1) ∇L_i`, edges `4 (L_b ∇L_a + L_a ∇L_b)`.
pub fn tet10_grad(xi: [f64; 3]) -> [[f64; 3]; 10] {
    let l = barycentric(xi);
    let mut g = [[0.0; 3]; 10];
    for i in 0..4 {
        g[i] = DL[i].map(|d| (4.0 * l[i] - 1.0) * d);
    }
    for (k, &[a, b]) in TET10_EDGES.iter().enumerate() {
        g[4 + k] = std::array::from_fn(|j| 4.0 * (l[b] * DL[a][j] + l[a] * DL[b][j]));
    }
    g
}

/// The Jacobian `J_ij = ∂x_i/∂ξ_j = Σ_k x_k,i ∂N_k/∂ξ_j` at `xi` of the TET10
/// with node coordinates `x`.
pub fn tet10_jacobian(x: &[[f64; 3]; 10], xi: [f64; 3]) -> [[f64; 3]; 3] {
    let g = tet10_grad(xi);
    let mut jac = [[0.0; 3]; 3];
    for (xk, gk) in x.iter().zip(g.iter()) {
        for i in 0..3 {
            for j in 0..3 {
                jac[i][j] += xk[i] * gk[j];
            }
        }
    }
    jac
}

/// Determinant of a 3×3 matrix.
pub fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Reference corners `ξ_i` of the tetrahedron.
pub const TET_CORNERS: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// The 4-point Gauss rule on the reference tetrahedron (degree 2):
/// points with barycentric coordinates `(a, b, b, b)` and permutations,
/// `a = (5 + 3√5)/20`, `b = (5 − √5)/20`, weights `1/24`.
pub fn tet_gauss4() -> [([f64; 3], f64); 4] {
    let a = (5.0 + 3.0 * 5f64.sqrt()) / 20.0;
    let b = (5.0 - 5f64.sqrt()) / 20.0;
    [
        ([b, b, b], 1.0 / 24.0),
        ([a, b, b], 1.0 / 24.0),
        ([b, a, b], 1.0 / 24.0),
        ([b, b, a], 1.0 / 24.0),
    ]
}

/// Stroud's 5-point rule on the reference tetrahedron, exact for cubics (so
/// for `det J` of a TET10): the centroid with weight `−4/30`, and
/// barycentric `(1/2, 1/6, 1/6, 1/6)` and permutations with weight `9/120`.
pub fn tet_cubic5() -> [([f64; 3], f64); 5] {
    let (s, h) = (1.0 / 6.0, 0.5);
    [
        ([0.25, 0.25, 0.25], -4.0 / 30.0),
        ([s, s, s], 9.0 / 120.0),
        ([h, s, s], 9.0 / 120.0),
        ([s, h, s], 9.0 / 120.0),
        ([s, s, h], 9.0 / 120.0),
    ]
}

/// TRI6 shape-function gradients `∂N_k/∂(u, v)` at `(u, v)`, with
/// `L0 = 1 − u − v`, `L1 = u`, `L2 = v` and the same corner/edge formulas.
pub fn tri6_grad(u: f64, v: f64) -> [[f64; 2]; 6] {
    let l = [1.0 - u - v, u, v];
    let dl = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
    let mut g = [[0.0; 2]; 6];
    for i in 0..3 {
        g[i] = dl[i].map(|d| (4.0 * l[i] - 1.0) * d);
    }
    for (k, &[a, b]) in TRI6_EDGES.iter().enumerate() {
        g[3 + k] = std::array::from_fn(|j| 4.0 * (l[b] * dl[a][j] + l[a] * dl[b][j]));
    }
    g
}

/// Dunavant's 7-point rule on the reference triangle (degree 5), weights
/// summing to the reference area 1/2.
pub fn tri_dunavant7() -> [([f64; 2], f64); 7] {
    let (a1, b1, w1) = (
        0.059_715_871_789_770,
        0.470_142_064_105_115,
        0.132_394_152_788_506,
    );
    let (a2, b2, w2) = (
        0.797_426_985_353_087,
        0.101_286_507_323_456,
        0.125_939_180_544_827,
    );
    let third = 1.0 / 3.0;
    [
        ([third, third], 0.225 / 2.0),
        ([a1, b1], w1 / 2.0),
        ([b1, a1], w1 / 2.0),
        ([b1, b1], w1 / 2.0),
        ([a2, b2], w2 / 2.0),
        ([b2, a2], w2 / 2.0),
        ([b2, b2], w2 / 2.0),
    ]
}

/// Area of a curved TRI6, `∫ |∂x/∂u × ∂x/∂v| du dv`, by [`tri_dunavant7`].
pub fn tri6_area(x: &[[f64; 3]; 6]) -> f64 {
    tri_dunavant7()
        .iter()
        .map(|&([u, v], w)| {
            let g = tri6_grad(u, v);
            let mut t = [[0.0; 3]; 2];
            for (xk, gk) in x.iter().zip(g.iter()) {
                for i in 0..3 {
                    t[0][i] += xk[i] * gk[0];
                    t[1][i] += xk[i] * gk[1];
                }
            }
            w * norm(cross(t[0], t[1]))
        })
        .sum()
}

/// Volume of a curved TET10, `∫ det J dξ`, exact by [`tet_cubic5`].
pub fn tet10_volume(x: &[[f64; 3]; 10]) -> f64 {
    tet_cubic5()
        .iter()
        .map(|&(xi, w)| w * det3(&tet10_jacobian(x, xi)))
        .sum()
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Node coordinates of a straight-sided TET10 with corners `c`: edge nodes at
/// the midpoints of [`TET10_EDGES`].
pub fn straight_tet10(c: [[f64; 3]; 4]) -> [[f64; 3]; 10] {
    let mut x = [[0.0; 3]; 10];
    x[..4].copy_from_slice(&c);
    for (k, &[a, b]) in TET10_EDGES.iter().enumerate() {
        x[4 + k] = std::array::from_fn(|i| 0.5 * (c[a][i] + c[b][i]));
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn skewed_corners() -> [[f64; 3]; 4] {
        [
            [0.1, -0.2, 0.3],
            [2.0, 0.1, 0.0],
            [0.4, 1.5, 0.2],
            [0.3, 0.2, 1.7],
        ]
    }

    #[test]
    fn shape_function_gradients_sum_to_zero() {
        for (xi, _) in tet_gauss4() {
            let g = tet10_grad(xi);
            for j in 0..3 {
                assert!(g.iter().map(|gk| gk[j]).sum::<f64>().abs() < 1e-14);
            }
        }
    }

    #[test]
    fn affine_jacobian_is_the_edge_matrix() {
        let c = skewed_corners();
        let jac = tet10_jacobian(&straight_tet10(c), [0.2, 0.3, 0.1]);
        for i in 0..3 {
            for j in 0..3 {
                assert!((jac[i][j] - (c[j + 1][i] - c[0][i])).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn straight_volume_is_det_over_six() {
        let c = skewed_corners();
        let e: [[f64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| c[j + 1][i] - c[0][i]));
        assert!((tet10_volume(&straight_tet10(c)) - det3(&e) / 6.0).abs() < 1e-13);
    }

    #[test]
    fn cubic_rule_integrates_a_cubic_exactly() {
        // ∫ ξ η ζ over the reference tet = 1/720; ∫ ξ³ = 1/120.
        let r = tet_cubic5();
        let f = |g: fn([f64; 3]) -> f64| r.iter().map(|&(x, w)| w * g(x)).sum::<f64>();
        assert!((f(|x| x[0] * x[1] * x[2]) - 1.0 / 720.0).abs() < 1e-15);
        assert!((f(|x| x[0].powi(3)) - 1.0 / 120.0).abs() < 1e-15);
    }

    #[test]
    fn gauss4_integrates_quadratics_exactly() {
        // ∫ ξ² = 1/60, ∫ ξη = 1/120 over the reference tet.
        let r = tet_gauss4();
        let q = |g: fn([f64; 3]) -> f64| r.iter().map(|&(x, w)| w * g(x)).sum::<f64>();
        assert!((q(|x| x[0] * x[0]) - 1.0 / 60.0).abs() < 1e-15);
        assert!((q(|x| x[1] * x[2]) - 1.0 / 120.0).abs() < 1e-15);
    }

    #[test]
    fn dunavant7_integrates_quintics_exactly() {
        // ∫ u^5 = 5!·0!·1!/7! ... = 1/42, ∫ u² v³ = 2!3!/7! = 1/420.
        let r = tri_dunavant7();
        let q = |g: fn(f64, f64) -> f64| r.iter().map(|&([u, v], w)| w * g(u, v)).sum::<f64>();
        assert!((q(|u, _| u.powi(5)) - 1.0 / 42.0).abs() < 1e-12);
        assert!((q(|u, v| u * u * v.powi(3)) - 1.0 / 420.0).abs() < 1e-12);
    }

    #[test]
    fn flat_tri6_area_is_half_the_cross_product() {
        let c = [[0.0, 0.0, 1.0], [3.0, 0.0, 1.0], [1.0, 2.0, 1.0]];
        let mut x = [[0.0; 3]; 6];
        x[..3].copy_from_slice(&c);
        for (k, &[a, b]) in TRI6_EDGES.iter().enumerate() {
            x[3 + k] = std::array::from_fn(|i| 0.5 * (c[a][i] + c[b][i]));
        }
        assert!((tri6_area(&x) - 3.0).abs() < 1e-13);
    }

    #[test]
    fn faces_point_outward_and_carry_their_edge_nodes() {
        let c = skewed_corners();
        let x = straight_tet10(c);
        let centroid: [f64; 3] = std::array::from_fn(|i| c.iter().map(|p| p[i]).sum::<f64>() / 4.0);
        let tet: [usize; 10] = std::array::from_fn(|k| k);
        for f in 0..4 {
            let t = tet10_face(&tet, f);
            let p = |k: usize| x[t[k]];
            let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            let n = cross(sub(p(1), p(0)), sub(p(2), p(0)));
            let out = sub(p(0), centroid);
            assert!(
                n.iter().zip(out).map(|(a, b)| a * b).sum::<f64>() > 0.0,
                "face {f}"
            );
            for (k, &[a, b]) in TRI6_EDGES.iter().enumerate() {
                let m: [f64; 3] = std::array::from_fn(|i| 0.5 * (p(a)[i] + p(b)[i]));
                assert!(norm(sub(p(3 + k), m)) < 1e-14, "face {f} edge {k}");
            }
        }
    }

    #[test]
    fn gmsh_permutation_swaps_only_the_last_two() {
        let mut swapped = GMSH_TET10;
        swapped.swap(8, 9);
        assert_eq!(swapped, std::array::from_fn(|k| k));
    }
}
