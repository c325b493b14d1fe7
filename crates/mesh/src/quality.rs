//! Mesh checks: scaled Jacobian of every TET10, inverted elements, volume
//! and surface areas (to compare with the exact sphere), bounding box.

use crate::element::{
    det3, norm, tet10_jacobian, tet10_volume, tet_gauss4, tri6_area, TET_CORNERS,
};
use crate::models::Model;
use crate::{GroupDim, Mesh};
use std::collections::BTreeMap;

/// What [`check`] measured.
#[derive(Debug, Clone, PartialEq)]
pub struct QualityReport {
    pub nodes: usize,
    pub tets: usize,
    pub tris: usize,
    /// [`scaled_jacobian`] of every tetrahedron.
    pub scaled_jacobians: Vec<f64>,
    /// Elements with `det J ≤ 0` at a corner or a Gauss point.
    pub inverted: Vec<usize>,
    /// `Σ_e ∫ det J`, exact for TET10 (cubic rule).
    pub volume: f64,
    /// Area of every surface group.
    pub areas: BTreeMap<String, f64>,
    /// `(min, max)` corners of the bounding box.
    pub bbox: ([f64; 3], [f64; 3]),
}

/// Relative errors `(measured − exact) / exact` against a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactErrors {
    pub volume: f64,
    /// The `surface` group against the spherical area.
    pub sphere_area: f64,
    /// The worst `sym_*` group against the quarter disc (eighth sphere only).
    pub plane_area: Option<f64>,
}

/// Elements that fail [`QualityReport::validate`].
#[derive(Debug, thiserror::Error)]
#[error("{count} element(s) inverted or with scaled Jacobian below {threshold}: {ids:?}{more}")]
pub struct QualityError {
    pub threshold: f64,
    pub count: usize,
    /// The first few offending element indices.
    pub ids: Vec<usize>,
    more: &'static str,
}

/// Scaled Jacobian of a (curved) TET10 with node coordinates `x`: the
/// minimum over the four corners `ξ_i` of
/// `SJ_i = √2 det J(ξ_i) / Π_{j≠i} |J(ξ_i)(ξ_j − ξ_i)|`,
/// the tangents `J(ξ_i)(ξ_j − ξ_i)` running along the three edges from
/// corner `i` (reference edge triples have `|det| = 1`). For a straight
/// element it is Verdict's tetrahedron scaled Jacobian: 1 for the regular
/// tetrahedron, `1/√2` at worst for the right-angled corner one, ≤ 0 when
/// inverted.
pub fn scaled_jacobian(x: &[[f64; 3]; 10]) -> f64 {
    (0..4)
        .map(|i| {
            let jac = tet10_jacobian(x, TET_CORNERS[i]);
            let lengths: f64 = (0..4)
                .filter(|&j| j != i)
                .map(|j| {
                    let d: [f64; 3] =
                        std::array::from_fn(|k| TET_CORNERS[j][k] - TET_CORNERS[i][k]);
                    norm(std::array::from_fn(|r| {
                        (0..3).map(|c| jac[r][c] * d[c]).sum()
                    }))
                })
                .product();
            std::f64::consts::SQRT_2 * det3(&jac) / lengths
        })
        .fold(f64::INFINITY, f64::min)
}

/// Whether `det J ≤ 0` at a corner or one of the 4 Gauss points.
fn is_inverted(x: &[[f64; 3]; 10]) -> bool {
    let gauss = tet_gauss4().map(|g| g.0);
    TET_CORNERS
        .iter()
        .chain(gauss.iter())
        .any(|&xi| det3(&tet10_jacobian(x, xi)) <= 0.0)
}

/// Measure `mesh` (see [`QualityReport`]).
pub fn check(mesh: &Mesh) -> QualityReport {
    let tet_x = |t: &[usize; 10]| t.map(|n| mesh.nodes[n]);
    let xs: Vec<[[f64; 3]; 10]> = mesh.tets.iter().map(tet_x).collect();
    let areas = mesh
        .groups
        .iter()
        .filter(|(_, g)| g.dim == GroupDim::Surface)
        .map(|(name, g)| {
            let a = g
                .elements
                .iter()
                .map(|&f| tri6_area(&mesh.tris[f].map(|n| mesh.nodes[n])));
            (name.clone(), a.sum())
        })
        .collect();
    QualityReport {
        nodes: mesh.nodes.len(),
        tets: mesh.tets.len(),
        tris: mesh.tris.len(),
        scaled_jacobians: xs.iter().map(scaled_jacobian).collect(),
        inverted: (0..xs.len()).filter(|&e| is_inverted(&xs[e])).collect(),
        volume: xs.iter().map(tet10_volume).sum(),
        areas,
        bbox: mesh.bounding_box().unwrap_or(([0.0; 3], [0.0; 3])),
    }
}

impl QualityReport {
    /// `(min, max)` scaled Jacobian over the elements.
    pub fn scaled_jacobian_range(&self) -> (f64, f64) {
        let j = &self.scaled_jacobians;
        (
            j.iter().copied().fold(f64::INFINITY, f64::min),
            j.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    }

    /// The element with the smallest scaled Jacobian.
    pub fn worst_element(&self) -> Option<usize> {
        (0..self.scaled_jacobians.len())
            .min_by(|&a, &b| self.scaled_jacobians[a].total_cmp(&self.scaled_jacobians[b]))
    }

    /// Relative errors of volume and areas against `model` with radius `r`.
    pub fn errors(&self, model: Model, r: f64) -> ExactErrors {
        let exact = model.exact(r);
        let rel = |m: f64, e: f64| (m - e) / e;
        let plane = exact.plane_area.map(|pa| {
            ["sym_x", "sym_y", "sym_z"]
                .iter()
                .map(|g| rel(self.areas.get(*g).copied().unwrap_or(0.0), pa))
                .fold(0.0, |w: f64, e| if e.abs() > w.abs() { e } else { w })
        });
        ExactErrors {
            volume: rel(self.volume, exact.volume),
            sphere_area: rel(
                self.areas.get("surface").copied().unwrap_or(0.0),
                exact.sphere_area,
            ),
            plane_area: plane,
        }
    }

    /// Reject inverted elements and elements with scaled Jacobian below
    /// `threshold`, naming them.
    pub fn validate(&self, threshold: f64) -> Result<(), QualityError> {
        let mut bad: Vec<usize> = (0..self.tets)
            .filter(|&e| {
                self.scaled_jacobians[e] < threshold || self.inverted.binary_search(&e).is_ok()
            })
            .collect();
        if bad.is_empty() {
            return Ok(());
        }
        let count = bad.len();
        bad.truncate(20);
        Err(QualityError {
            threshold,
            count,
            ids: bad,
            more: if count > 20 { " ..." } else { "" },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::straight_tet10;

    fn regular() -> [[f64; 3]; 4] {
        [
            [1.0, 1.0, 1.0],
            [1.0, -1.0, -1.0],
            [-1.0, 1.0, -1.0],
            [-1.0, -1.0, 1.0],
        ]
    }

    #[test]
    fn regular_tet_has_unit_scaled_jacobian() {
        // Orientation: det(x1−x0, x2−x0, x3−x0) of this labelling is negative, so swap two.
        let mut c = regular();
        c.swap(1, 2);
        assert!((scaled_jacobian(&straight_tet10(c)) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn right_corner_tet_has_one_over_root_two() {
        let x = straight_tet10([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!((scaled_jacobian(&x) - 0.5f64.sqrt()).abs() < 1e-12);
        assert!(!is_inverted(&x));
    }

    #[test]
    fn inverted_and_badly_curved_elements_are_caught() {
        let c = [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut flipped = c;
        flipped.swap(1, 2);
        assert!(scaled_jacobian(&straight_tet10(flipped)) < 0.0);
        assert!(is_inverted(&straight_tet10(flipped)));
        let mut bent = straight_tet10(c);
        bent[4] = [0.5, 0.8, 0.0]; // edge (0,1) node pushed far toward corner 2
        assert!(scaled_jacobian(&bent) < 0.2);
    }

    #[test]
    fn report_of_a_straight_tet_and_validation() {
        let mut m = Mesh {
            nodes: straight_tet10([[0.0; 3], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]])
                .to_vec(),
            tets: vec![std::array::from_fn(|k| k)],
            ..Mesh::default()
        };
        let r = check(&m);
        assert!((r.volume - 8.0 / 6.0).abs() < 1e-12);
        assert_eq!(
            (r.tets, r.worst_element(), r.inverted.len()),
            (1, Some(0), 0)
        );
        assert!(r.validate(0.5).is_ok());
        m.nodes.swap(1, 2);
        m.nodes.swap(4, 6);
        m.nodes.swap(8, 9);
        let e = check(&m).validate(0.5).unwrap_err();
        assert_eq!(e.ids, vec![0]);
        assert!(e.to_string().contains("below 0.5"), "{e}");
    }
}
