//! Uniform refinement of a TET10 mesh: every tetrahedron into eight, every
//! boundary TRI6 into four, on the mesh's own quadratic geometry.
//!
//! # Why nested meshes
//! A convergence study on meshes that gmsh builds independently at three
//! sizes mixes two errors: the discretisation error, which shrinks with the
//! element size, and the change of mesh topology between runs, which does
//! not. Refining one mesh uniformly gives a nested family: each child
//! element is the image of a sub-tetrahedron of its parent's reference
//! element under the parent's quadratic map, so the refined mesh has the
//! same curved geometry and its TET10 space contains the parent's
//! (a quadratic in the parent's reference coordinates is a quadratic in the
//! child's, which are affine in them). The element size halves exactly at
//! every level, the refinement ratio of a Richardson extrapolation
//! (Roache 1998, *Verification and Validation in Computational Science and
//! Engineering*, ch. 5).
//!
//! # Algorithm ([`refine`])
//! 1. The child corners are the parent's ten nodes: a parent's corner or edge
//!    node keeps its index.
//! 2. Each parent splits into the four corner tetrahedra `(cᵢ, m_ij, m_ik,
//!    m_il)` and the four tetrahedra of the inner octahedron around one of
//!    its three diagonals (the red refinement of Bey 1995, *Tetrahedral grid
//!    refinement*, Computing 55; here the shortest diagonal, a common choice
//!    for the children's shape), each oriented positively in the parent's
//!    reference coordinates.
//! 3. A child edge is keyed by its two end nodes; its mid node is created
//!    once, at the parent's quadratic map evaluated at the edge's reference
//!    midpoint. On a shared face the map is the face's TRI6 interpolation,
//!    the same from both sides, so neighbours agree on the node.
//! 4. Each boundary TRI6 splits into its three corner triangles and the
//!    middle one, in the parent's winding; its mid nodes are those of step 3.
//! 5. A group's element `k` becomes children `8k … 8k + 7` (volume) or
//!    `4k … 4k + 3` (surface).
//!
//! New nodes are numbered after the parent's in the order they are first
//! met, so the result is deterministic.
//!
//! # Back onto the exact surface ([`snap_to_sphere`])
//! The nested geometry keeps the parent's interpolation error of a curved
//! surface at every level. [`snap_to_sphere`] moves the nodes of a surface
//! group radially onto the sphere, so the refined mesh approximates the
//! sphere itself to the finer size; the move is of the order of the
//! parent's geometric error (at most 1.3e-5 of the radius for the eighth sphere's
//! coarse mesh), far below the element size.

use crate::element::{det3, TET10_EDGES};
use crate::{GroupDim, Mesh, MeshError, PhysicalGroup};
use std::collections::HashMap;

/// Barycentric coordinates of a parent's ten nodes.
fn node_barycentric(k: usize) -> [f64; 4] {
    let mut l = [0.0; 4];
    if k < 4 {
        l[k] = 1.0;
    } else {
        let [a, b] = TET10_EDGES[k - 4];
        l[a] = 0.5;
        l[b] = 0.5;
    }
    l
}

/// TET10 shape functions at barycentric coordinates `l` (crate docs' order).
fn tet10_shape(l: [f64; 4]) -> [f64; 10] {
    let mut n = [0.0; 10];
    for i in 0..4 {
        n[i] = l[i] * (2.0 * l[i] - 1.0);
    }
    for (k, &[a, b]) in TET10_EDGES.iter().enumerate() {
        n[4 + k] = 4.0 * l[a] * l[b];
    }
    n
}

/// The eight children of a parent as four of its node slots each (corners
/// `0..4`, edge nodes `4..10`), given the diagonal of the inner octahedron as
/// a pair of opposite edge slots.
fn children(diagonal: (usize, usize)) -> [[usize; 4]; 8] {
    // Edge slot joining corners a and b.
    let m = |a: usize, b: usize| {
        4 + TET10_EDGES
            .iter()
            .position(|e| (e[0] == a && e[1] == b) || (e[0] == b && e[1] == a))
            .expect("distinct corners")
    };
    let corners = [
        [0, m(0, 1), m(0, 2), m(0, 3)],
        [1, m(1, 0), m(1, 2), m(1, 3)],
        [2, m(2, 0), m(2, 1), m(2, 3)],
        [3, m(3, 0), m(3, 1), m(3, 2)],
    ];
    // The octahedron's other four vertices form a cycle around the diagonal:
    // consecutive ones share a corner of the parent with neither diagonal end.
    let (p, q) = diagonal;
    let ring: Vec<usize> = (4..10).filter(|&s| s != p && s != q).collect();
    let shares = |s: usize, t: usize| {
        let (e, f) = (TET10_EDGES[s - 4], TET10_EDGES[t - 4]);
        e.iter().any(|c| f.contains(c))
    };
    let mut cycle = vec![ring[0]];
    while cycle.len() < 4 {
        let last = *cycle.last().expect("non-empty");
        let next = ring
            .iter()
            .copied()
            .find(|&s| !cycle.contains(&s) && shares(last, s))
            .expect("the ring of an octahedron is a 4-cycle");
        cycle.push(next);
    }
    let mut out = [[0; 4]; 8];
    out[..4].copy_from_slice(&corners);
    for i in 0..4 {
        out[4 + i] = [p, q, cycle[i], cycle[(i + 1) % 4]];
    }
    out
}

/// The three diagonals of the inner octahedron: opposite edges' slots.
const DIAGONALS: [(usize, usize); 3] = [(4, 9), (5, 7), (6, 8)];

/// Squared distance between two points.
fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum()
}

/// Signed volume of the tetrahedron on four of a parent's node slots, in
/// the parent's reference coordinates `ξ = (L1, L2, L3)`.
fn reference_volume(slots: &[usize; 4]) -> f64 {
    let xi = |s: usize| {
        let l = node_barycentric(s);
        [l[1], l[2], l[3]]
    };
    let o = xi(slots[0]);
    // det of the edge vectors as rows equals det of them as columns.
    let rows: [[f64; 3]; 3] =
        std::array::from_fn(|r| std::array::from_fn(|j| xi(slots[r + 1])[j] - o[j]));
    det3(&rows) / 6.0
}

/// Orient four node slots positively in the reference tetrahedron.
fn orient(slots: &mut [usize; 4]) {
    if reference_volume(slots) < 0.0 {
        slots.swap(2, 3);
    }
}

/// Mid nodes of child edges, keyed by their end nodes (step 3).
struct EdgeNodes {
    index: HashMap<(usize, usize), usize>,
    nodes: Vec<[f64; 3]>,
}

impl EdgeNodes {
    fn key(a: usize, b: usize) -> (usize, usize) {
        (a.min(b), a.max(b))
    }

    /// The mid node of child edge `(a, b)`, created at `x` if new.
    fn get_or_insert(&mut self, a: usize, b: usize, x: impl FnOnce() -> [f64; 3]) -> usize {
        let next = self.nodes.len();
        let k = *self.index.entry(Self::key(a, b)).or_insert(next);
        if k == next {
            self.nodes.push(x());
        }
        k
    }

    fn get(&self, a: usize, b: usize) -> Option<usize> {
        self.index.get(&Self::key(a, b)).copied()
    }
}

/// The mesh refined once uniformly (module docs). Errors if a boundary face
/// is not a face of any tetrahedron.
pub fn refine(mesh: &Mesh) -> Result<Mesh, MeshError> {
    let mut edges = EdgeNodes {
        index: HashMap::new(),
        nodes: mesh.nodes.clone(),
    };
    // The oriented children of each diagonal choice, once for all parents.
    let splits = DIAGONALS.map(|d| {
        children(d).map(|mut slots| {
            orient(&mut slots);
            slots
        })
    });
    let mut tets = Vec::with_capacity(8 * mesh.tets.len());
    for tet in &mesh.tets {
        let x: [[f64; 3]; 10] = std::array::from_fn(|k| mesh.nodes[tet[k]]);
        let shortest = (0..DIAGONALS.len())
            .min_by(|&d, &e| {
                let len = |i: usize| dist2(x[DIAGONALS[i].0], x[DIAGONALS[i].1]);
                len(d).total_cmp(&len(e))
            })
            .expect("three diagonals");
        let map = |l: [f64; 4]| {
            let n = tet10_shape(l);
            std::array::from_fn(|i| (0..10).map(|k| n[k] * x[k][i]).sum())
        };
        for slots in splits[shortest] {
            let mut child = [0; 10];
            for (c, &s) in slots.iter().enumerate() {
                child[c] = tet[s];
            }
            for (k, &[a, b]) in TET10_EDGES.iter().enumerate() {
                let (sa, sb) = (slots[a], slots[b]);
                child[4 + k] = edges.get_or_insert(tet[sa], tet[sb], || {
                    let (la, lb) = (node_barycentric(sa), node_barycentric(sb));
                    map(std::array::from_fn(|i| 0.5 * (la[i] + lb[i])))
                });
            }
            tets.push(child);
        }
    }
    let mut tris = Vec::with_capacity(4 * mesh.tris.len());
    for (t, tri) in mesh.tris.iter().enumerate() {
        let [a, b, c, ab, bc, ca] = *tri;
        for [p, q, r] in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]] {
            let mid = |u: usize, v: usize| {
                edges.get(u, v).ok_or(MeshError::OrphanFace {
                    tri: t,
                    nodes: *tri,
                })
            };
            tris.push([p, q, r, mid(p, q)?, mid(q, r)?, mid(r, p)?]);
        }
    }
    let groups = mesh
        .groups
        .iter()
        .map(|(name, g)| {
            let per = match g.dim {
                GroupDim::Volume => 8,
                GroupDim::Surface => 4,
            };
            let elements = g
                .elements
                .iter()
                .flat_map(|&e| per * e..per * (e + 1))
                .collect();
            let group = PhysicalGroup {
                dim: g.dim,
                tag: g.tag,
                elements,
            };
            (name.clone(), group)
        })
        .collect();
    Ok(Mesh {
        nodes: edges.nodes,
        tets,
        tris,
        groups,
    })
}

/// Move the nodes of the surface group `group` radially onto the sphere of
/// `radius` centred at the origin (module docs). Nodes on a plane through
/// the origin stay on it. A node at the centre, or a radius that is not
/// positive and finite, is an error (the mesh is left unchanged).
pub fn snap_to_sphere(mesh: &mut Mesh, group: &str, radius: f64) -> Result<(), MeshError> {
    let nodes = mesh.surface_nodes(group)?;
    let norm = |x: [f64; 3]| x.iter().map(|c| c * c).sum::<f64>().sqrt();
    let bad = |k: usize| MeshError::NotOnARay {
        node: k,
        x: mesh.nodes[k],
        radius,
    };
    if let Some(&k) = nodes
        .iter()
        .find(|&&k| !(radius > 0.0 && radius.is_finite() && norm(mesh.nodes[k]) > 0.0))
    {
        return Err(bad(k));
    }
    for k in nodes {
        let x = mesh.nodes[k];
        let r = norm(x);
        mesh.nodes[k] = x.map(|c| c * radius / r);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::{tet10_jacobian, tet10_volume, tet_gauss4, tri6_area};
    use crate::structured::box_tet10;

    fn volume(m: &Mesh) -> f64 {
        m.tets
            .iter()
            .map(|t| tet10_volume(&t.map(|k| m.nodes[k])))
            .sum()
    }

    fn area(m: &Mesh, group: &str) -> f64 {
        m.surface_faces(group)
            .unwrap()
            .iter()
            .map(|f| tri6_area(&f.map(|k| m.nodes[k])))
            .sum()
    }

    /// A box whose edge nodes are pushed off the chords, so every element is
    /// curved and refinement must follow the quadratic map.
    fn curved_box() -> Mesh {
        let mut m = box_tet10([1.0, 2.0, 1.5], [2, 2, 3]);
        let corner: Vec<bool> = {
            let mut c = vec![false; m.nodes.len()];
            for t in &m.tets {
                for &k in &t[..4] {
                    c[k] = true;
                }
            }
            c
        };
        for (k, x) in m.nodes.iter_mut().enumerate() {
            if !corner[k] {
                let s = 0.03 * (3.0 * x[0] + 2.0 * x[1] + x[2]).sin();
                x[0] += s;
                x[1] -= 0.5 * s;
                x[2] += 0.7 * s;
            }
        }
        m
    }

    #[test]
    fn children_tile_the_parent() {
        for d in DIAGONALS {
            let kids = children(d);
            // Each child has reference volume 1/48 of the parent's 1/6.
            let mut total = 0.0;
            for mut s in kids {
                orient(&mut s);
                let v = reference_volume(&s);
                assert!((v - 1.0 / 48.0).abs() < 1e-15, "diagonal {d:?}: {v}");
                total += v;
            }
            assert!((total - 1.0 / 6.0).abs() < 1e-15);
        }
    }

    #[test]
    fn refinement_keeps_volume_areas_and_counts() {
        let m = curved_box();
        let r = refine(&m).unwrap();
        assert_eq!(r.tets.len(), 8 * m.tets.len());
        assert_eq!(r.tris.len(), 4 * m.tris.len());
        // Euler: the refined corners are the parent's nodes; its edge nodes
        // are new, one per child edge.
        assert_eq!(&r.nodes[..m.nodes.len()], &m.nodes[..]);
        // Nested geometry: the same curved volume and faces, to round-off
        // (both are integrated exactly).
        let (v0, v1) = (volume(&m), volume(&r));
        assert!((v1 - v0).abs() < 1e-13 * v0, "{v0} {v1}");
        for g in ["xmin", "ymax", "zmin"] {
            let (a0, a1) = (area(&m, g), area(&r, g));
            assert!((a1 - a0).abs() < 1e-6 * a0, "{g}: {a0} {a1}");
        }
        for (name, g) in &r.groups {
            let per = if g.dim == GroupDim::Volume { 8 } else { 4 };
            assert_eq!(g.elements.len(), per * m.groups[name].elements.len());
        }
        r.face_owners()
            .expect("every refined face is a face of a tetrahedron");
    }

    #[test]
    fn children_are_positive_and_conforming() {
        let r = refine(&refine(&curved_box()).unwrap()).unwrap();
        for t in &r.tets {
            let x = t.map(|k| r.nodes[k]);
            for (xi, _) in tet_gauss4() {
                assert!(det3(&tet10_jacobian(&x, xi)) > 0.0);
            }
        }
        // Conforming: every interior face is shared by exactly two children.
        let mut faces: HashMap<[usize; 3], usize> = HashMap::new();
        for t in &r.tets {
            for f in crate::element::TET_FACES {
                let mut k = f.map(|c| t[c]);
                k.sort_unstable();
                *faces.entry(k).or_default() += 1;
            }
        }
        let boundary = faces.values().filter(|&&n| n == 1).count();
        assert!(faces.values().all(|&n| n <= 2));
        assert_eq!(
            boundary,
            r.tris.len(),
            "the boundary is the six groups' faces"
        );
    }

    #[test]
    fn snapping_puts_the_refined_sphere_back_on_the_sphere() {
        // Exact octant of the unit sphere, to make a coarse curved mesh: the
        // corner nodes of a box's `xmax`/`ymax`/`zmax` faces are not on a
        // sphere, so build the sphere surface from a mapped box instead.
        let mut m = box_tet10([1.0, 1.0, 1.0], [2, 2, 2]);
        for x in &mut m.nodes {
            // Map the cube [0,1]³ onto the octant of the ball (a radial
            // stretch keeping the faces x = 0, y = 0, z = 0 planar).
            let inf = x.iter().fold(0.0f64, |a, &c| a.max(c));
            let r = x.iter().map(|c| c * c).sum::<f64>().sqrt();
            if r > 0.0 {
                *x = x.map(|c| c * inf / r);
            }
        }
        let outer: Vec<usize> = ["xmax", "ymax", "zmax"]
            .iter()
            .flat_map(|g| m.groups[*g].elements.clone())
            .collect();
        m.groups.insert(
            "surface".into(),
            PhysicalGroup {
                dim: GroupDim::Surface,
                tag: 0,
                elements: outer,
            },
        );
        let off = |m: &Mesh| {
            m.surface_nodes("surface")
                .unwrap()
                .iter()
                .map(|&k| (m.nodes[k].iter().map(|c| c * c).sum::<f64>().sqrt() - 1.0).abs())
                .fold(0.0, f64::max)
        };
        let mut r = refine(&m).unwrap();
        let before = off(&r);
        assert!(
            before > 1e-3,
            "the nested mesh keeps the coarse chords: {before}"
        );
        snap_to_sphere(&mut r, "surface", 1.0).unwrap();
        assert!(off(&r) < 1e-15);
        for k in r.surface_nodes("xmin").unwrap() {
            assert_eq!(r.nodes[k][0], 0.0, "the symmetry plane stays planar");
        }
        let e = snap_to_sphere(&mut r, "nowhere", 1.0).unwrap_err();
        assert!(e.to_string().contains("nowhere"));
        // The corner at the origin belongs to the symmetry planes.
        let e = snap_to_sphere(&mut r, "xmin", 1.0).unwrap_err().to_string();
        assert!(e.contains("[0.0, 0.0, 0.0]"), "{e}");
        let e = snap_to_sphere(&mut r, "surface", f64::NAN)
            .unwrap_err()
            .to_string();
        assert!(e.contains("NaN"), "{e}");
    }

    #[test]
    fn an_orphan_face_is_an_error() {
        let mut m = box_tet10([1.0, 1.0, 1.0], [1, 1, 1]);
        let n = m.nodes.len();
        m.nodes.extend([[5.0, 5.0, 5.0]; 6]);
        m.tris.push(std::array::from_fn(|k| n + k));
        let e = refine(&m).unwrap_err();
        assert!(matches!(e, MeshError::OrphanFace { .. }), "{e}");
    }
}
