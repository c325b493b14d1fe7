//! The in-memory mesh shared by every solver: quadratic tetrahedra, their
//! boundary TRI6 faces and named physical groups.

use std::collections::BTreeMap;

/// Topological dimension of a physical group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroupDim {
    /// A group of TRI6 boundary faces (indices into [`Mesh::tris`]).
    Surface,
    /// A group of TET10 elements (indices into [`Mesh::tets`]).
    Volume,
}

/// A named physical group, e.g. `sym_x`, `surface`, `volume`.
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicalGroup {
    pub dim: GroupDim,
    /// The gmsh physical tag (0 when the mesh did not come from gmsh).
    pub tag: i32,
    /// Indices into `tris` (surface groups) or `tets` (volume groups).
    pub elements: Vec<usize>,
}

/// A quadratic tetrahedral mesh in the project's node ordering (crate docs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Node coordinates, mm.
    pub nodes: Vec<[f64; 3]>,
    /// TET10 connectivity.
    pub tets: Vec<[usize; 10]>,
    /// TRI6 boundary faces (those that belong to some surface group).
    pub tris: Vec<[usize; 6]>,
    /// Physical groups by name, in name order.
    pub groups: BTreeMap<String, PhysicalGroup>,
}

/// Errors about the content of a mesh (not its file format).
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("mesh has no physical group named `{name}` (it has: {available})")]
    MissingGroup { name: String, available: String },
    #[error("boundary face {tri} (nodes {nodes:?}) is not a face of any tetrahedron")]
    OrphanFace { tri: usize, nodes: [usize; 6] },
    #[error("physical group `{name}` is a {found:?} group, a {wanted:?} group was needed")]
    WrongGroupDim {
        name: String,
        found: GroupDim,
        wanted: GroupDim,
    },
    #[error("node {node} at {x:?} cannot be moved radially onto a sphere of radius {radius}")]
    NotOnARay {
        node: usize,
        x: [f64; 3],
        radius: f64,
    },
}

impl Mesh {
    /// The group `name`, or an error listing the groups the mesh has.
    pub fn group(&self, name: &str) -> Result<&PhysicalGroup, MeshError> {
        self.groups
            .get(name)
            .ok_or_else(|| MeshError::MissingGroup {
                name: name.to_string(),
                available: self.groups.keys().cloned().collect::<Vec<_>>().join(", "),
            })
    }

    /// The TRI6 faces of the surface group `name`.
    pub fn surface_faces(&self, name: &str) -> Result<Vec<[usize; 6]>, MeshError> {
        let g = self.group(name)?;
        if g.dim != GroupDim::Surface {
            return Err(MeshError::WrongGroupDim {
                name: name.to_string(),
                found: g.dim,
                wanted: GroupDim::Surface,
            });
        }
        Ok(g.elements.iter().map(|&i| self.tris[i]).collect())
    }

    /// Multiply every coordinate by `factor` (a mesh for another radius).
    pub fn scale(&mut self, factor: f64) {
        self.nodes.iter_mut().flatten().for_each(|x| *x *= factor);
    }

    /// `(min, max)` corners of the axis-aligned box around the nodes.
    pub fn bounding_box(&self) -> Option<([f64; 3], [f64; 3])> {
        let first = *self.nodes.first()?;
        Some(self.nodes.iter().fold((first, first), |(lo, hi), p| {
            (
                std::array::from_fn(|i| lo[i].min(p[i])),
                std::array::from_fn(|i| hi[i].max(p[i])),
            )
        }))
    }

    /// For every TRI6 of [`Mesh::tris`], the tetrahedron it bounds and the
    /// local face index `f` (ABAQUS face `S(f+1)`, corners
    /// [`TET_FACES`](crate::element::TET_FACES)`[f]`), matched by corner nodes.
    pub fn face_owners(&self) -> Result<Vec<(usize, usize)>, MeshError> {
        let key = |a: usize, b: usize, c: usize| {
            let mut k = [a, b, c];
            k.sort_unstable();
            k
        };
        let mut faces = std::collections::HashMap::with_capacity(4 * self.tets.len());
        for (e, t) in self.tets.iter().enumerate() {
            for (f, &[a, b, c]) in crate::element::TET_FACES.iter().enumerate() {
                faces.insert(key(t[a], t[b], t[c]), (e, f));
            }
        }
        let owner = |(i, t): (usize, &[usize; 6])| {
            faces
                .get(&key(t[0], t[1], t[2]))
                .copied()
                .ok_or(MeshError::OrphanFace { tri: i, nodes: *t })
        };
        self.tris.iter().enumerate().map(owner).collect()
    }

    /// Sorted, deduplicated node indices of the surface group `name`.
    pub fn surface_nodes(&self, name: &str) -> Result<Vec<usize>, MeshError> {
        let mut n: Vec<usize> = self
            .surface_faces(name)?
            .iter()
            .flat_map(|f| f.iter().copied())
            .collect();
        n.sort_unstable();
        n.dedup();
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_tet_with_face() -> Mesh {
        let mut m = Mesh {
            nodes: vec![[0.0; 3]; 10],
            tets: vec![[0, 1, 2, 3, 4, 5, 6, 7, 8, 9]],
            tris: vec![[0, 1, 2, 4, 5, 6]],
            groups: BTreeMap::new(),
        };
        m.groups.insert(
            "bottom".into(),
            PhysicalGroup {
                dim: GroupDim::Surface,
                tag: 1,
                elements: vec![0],
            },
        );
        m.groups.insert(
            "volume".into(),
            PhysicalGroup {
                dim: GroupDim::Volume,
                tag: 2,
                elements: vec![0],
            },
        );
        m
    }

    #[test]
    fn surface_nodes_are_sorted_and_unique() {
        assert_eq!(
            one_tet_with_face().surface_nodes("bottom").unwrap(),
            vec![0, 1, 2, 4, 5, 6]
        );
    }

    #[test]
    fn scaling_scales_the_bounding_box() {
        let mut m = one_tet_with_face();
        m.nodes[3] = [1.0, -2.0, 0.5];
        m.scale(2.0);
        assert_eq!(m.bounding_box(), Some(([0.0, -4.0, 0.0], [2.0, 0.0, 1.0])));
        assert_eq!(Mesh::default().bounding_box(), None);
    }

    #[test]
    fn face_owner_is_the_tet_face_with_those_corners() {
        let mut m = one_tet_with_face();
        assert_eq!(m.face_owners().unwrap(), vec![(0, 0)]);
        m.tris[0] = [0, 1, 3, 4, 8, 7];
        assert_eq!(m.face_owners().unwrap(), vec![(0, 1)]);
        m.tris[0] = [0, 1, 9, 4, 8, 7];
        assert!(matches!(
            m.face_owners(),
            Err(MeshError::OrphanFace { tri: 0, .. })
        ));
    }

    #[test]
    fn missing_group_lists_available_names() {
        let e = one_tet_with_face().group("sym_x").unwrap_err().to_string();
        assert!(e.contains("sym_x") && e.contains("bottom, volume"), "{e}");
    }

    #[test]
    fn volume_group_is_not_a_surface() {
        assert!(matches!(
            one_tet_with_face().surface_faces("volume"),
            Err(MeshError::WrongGroupDim { .. })
        ));
    }
}
