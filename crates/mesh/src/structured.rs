//! A structured TET10 mesh of a box, for verification problems (homogeneous
//! deformations of a cube, patch tests).
//!
//! Each of the `nx × ny × nz` hexahedral cells is split into the six Kuhn
//! tetrahedra around its main diagonal (vertices `0, e_σ1, e_σ1 + e_σ2,
//! (1,1,1)` for every permutation σ of the axes), which is conforming across
//! cells. Every edge of these tetrahedra joins two vertices of the
//! half-spacing grid, so the edge nodes are the odd points of that grid.
//!
//! Groups: `xmin`, `xmax`, `ymin`, `ymax`, `zmin`, `zmax` (TRI6 faces) and
//! `volume`.

use crate::{GroupDim, Mesh, PhysicalGroup};
use std::collections::BTreeMap;

/// Edge node `4 + e` of a TET10 joins the corners `TET_EDGES[e]`.
const TET_EDGES: [(usize, usize); 6] = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)];
/// Faces of a tetrahedron as corner triples.
const TET_FACES: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
const FACE_NAMES: [&str; 6] = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"];
const PERMUTATIONS: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

/// The box `[0, size[0]] × [0, size[1]] × [0, size[2]]` with `cells` hexahedra
/// per direction (each ≥ 1), split into `6 nx ny nz` TET10.
pub fn box_tet10(size: [f64; 3], cells: [usize; 3]) -> Mesh {
    let cells = cells.map(|c| c.max(1));
    let dims = cells.map(|c| 2 * c + 1);
    let id = |g: [usize; 3]| g[0] + dims[0] * (g[1] + dims[1] * g[2]);
    let mut nodes = Vec::with_capacity(dims.iter().product());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let g = [i, j, k];
                nodes.push([0, 1, 2].map(|d| size[d] * g[d] as f64 / (2 * cells[d]) as f64));
            }
        }
    }
    let mut tets = Vec::new();
    let mut tris = Vec::new();
    let mut faces: [Vec<usize>; 6] = Default::default();
    for k in 0..cells[2] {
        for j in 0..cells[1] {
            for i in 0..cells[0] {
                for perm in PERMUTATIONS {
                    let corners = kuhn_corners([2 * i, 2 * j, 2 * k], perm, &nodes, &id);
                    let tet = tet10(&corners, &id);
                    for f in TET_FACES {
                        let tri = [0, 1, 2].map(|c| corners[f[c]]);
                        if let Some(side) = boundary_side(&tri, &dims) {
                            faces[side].push(tris.len());
                            tris.push(tri6(&tri, &id));
                        }
                    }
                    tets.push(tet);
                }
            }
        }
    }
    let mut groups = BTreeMap::new();
    for (name, elements) in FACE_NAMES.iter().zip(faces) {
        groups.insert(
            name.to_string(),
            PhysicalGroup {
                dim: GroupDim::Surface,
                tag: 0,
                elements,
            },
        );
    }
    groups.insert(
        "volume".to_string(),
        PhysicalGroup {
            dim: GroupDim::Volume,
            tag: 0,
            elements: (0..tets.len()).collect(),
        },
    );
    Mesh {
        nodes,
        tets,
        tris,
        groups,
    }
}

/// Grid coordinates of the four corners of one Kuhn tetrahedron, ordered so
/// that the element has positive orientation.
fn kuhn_corners(
    origin: [usize; 3],
    perm: [usize; 3],
    nodes: &[[f64; 3]],
    id: &impl Fn([usize; 3]) -> usize,
) -> [[usize; 3]; 4] {
    let mut c = [origin; 4];
    for step in 0..3 {
        c[step + 1] = c[step];
        c[step + 1][perm[step]] += 2;
    }
    let x = c.map(|g| nodes[id(g)]);
    let d = |a: usize| [0, 1, 2].map(|i| x[a][i] - x[0][i]);
    let (a, b, e) = (d(1), d(2), d(3));
    let det = a[0] * (b[1] * e[2] - b[2] * e[1]) - a[1] * (b[0] * e[2] - b[2] * e[0])
        + a[2] * (b[0] * e[1] - b[1] * e[0]);
    if det < 0.0 {
        c.swap(1, 2);
    }
    c
}

fn midpoint(a: [usize; 3], b: [usize; 3]) -> [usize; 3] {
    [0, 1, 2].map(|d| (a[d] + b[d]) / 2)
}

fn tet10(c: &[[usize; 3]; 4], id: &impl Fn([usize; 3]) -> usize) -> [usize; 10] {
    let mut t = [0; 10];
    for (n, g) in c.iter().enumerate() {
        t[n] = id(*g);
    }
    for (e, &(a, b)) in TET_EDGES.iter().enumerate() {
        t[4 + e] = id(midpoint(c[a], c[b]));
    }
    t
}

fn tri6(c: &[[usize; 3]; 3], id: &impl Fn([usize; 3]) -> usize) -> [usize; 6] {
    [
        id(c[0]),
        id(c[1]),
        id(c[2]),
        id(midpoint(c[0], c[1])),
        id(midpoint(c[1], c[2])),
        id(midpoint(c[2], c[0])),
    ]
}

/// Which box face (index into `FACE_NAMES`) holds all three corners, if any.
fn boundary_side(tri: &[[usize; 3]; 3], dims: &[usize; 3]) -> Option<usize> {
    (0..3).find_map(|d| {
        if tri.iter().all(|g| g[d] == 0) {
            Some(2 * d)
        } else if tri.iter().all(|g| g[d] == dims[d] - 1) {
            Some(2 * d + 1)
        } else {
            None
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_has_the_expected_counts_and_groups() {
        let m = box_tet10([1.0, 2.0, 3.0], [2, 1, 3]);
        assert_eq!(m.tets.len(), 6 * 6);
        assert_eq!(m.nodes.len(), 5 * 3 * 7);
        // Two triangles per cell face on each side.
        assert_eq!(m.group("xmin").unwrap().elements.len(), 2 * 3);
        assert_eq!(m.group("zmax").unwrap().elements.len(), 2 * 2);
        for n in m.surface_nodes("ymax").unwrap() {
            assert_eq!(m.nodes[n][1], 2.0);
        }
    }

    #[test]
    fn every_edge_node_is_the_midpoint_of_its_corners() {
        let m = box_tet10([1.0, 1.0, 1.0], [2, 2, 2]);
        for t in &m.tets {
            for (e, &(a, b)) in TET_EDGES.iter().enumerate() {
                for d in 0..3 {
                    let mid = 0.5 * (m.nodes[t[a]][d] + m.nodes[t[b]][d]);
                    assert!((m.nodes[t[4 + e]][d] - mid).abs() < 1e-15);
                }
            }
        }
    }

    #[test]
    fn tetrahedra_are_positive_and_fill_the_box() {
        let m = box_tet10([1.0, 2.0, 0.5], [3, 2, 2]);
        let mut total = 0.0;
        for t in &m.tets {
            let x = |n: usize| m.nodes[t[n]];
            let d = |n: usize| [0, 1, 2].map(|i| x(n)[i] - x(0)[i]);
            let (a, b, c) = (d(1), d(2), d(3));
            let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]);
            assert!(det > 0.0);
            total += det / 6.0;
        }
        assert!((total - 1.0).abs() < 1e-12, "{total}");
    }
}
