//! Writing a [`Mesh`] as gmsh MSH 2.2 ASCII, which gmsh, meshio and
//! [`read_msh`](super::read_msh) read back (the format is the simplest one
//! that carries physical names).
//!
//! Layout: `$PhysicalNames` (every group, dimension 2 or 3, with its tag, or
//! the next free tag when it has none), `$Nodes` (tags `1..`), `$Elements`:
//! the TRI6 faces (type 9) then the TET10s (type 11, in gmsh's node order,
//! [`GMSH_TET10`]), each with two tags, its physical group and an elementary
//! entity equal to it. MSH 2.2 gives an element one physical group, so a
//! mesh with an element in two groups of the same dimension is refused, as
//! are two groups of one dimension with the same tag (they would merge on
//! reading), a group name with a `"`, a group element that does not exist
//! and a coordinate that is not finite. An empty group is written to
//! `$PhysicalNames` but has no elements to come back with.

use crate::element::GMSH_TET10;
use crate::{GroupDim, Mesh};
use std::fmt::Write as _;
use std::path::Path;

/// Why a mesh could not be written.
#[derive(Debug, thiserror::Error)]
pub enum MshWriteError {
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("{kind} {element} is in two physical groups, `{first}` and `{second}`; MSH 2.2 gives an element one")]
    TwoGroups {
        kind: &'static str,
        element: usize,
        first: String,
        second: String,
    },
    #[error("physical groups `{first}` and `{second}` have the same dimension and tag {tag}; they would merge on reading")]
    SameTag {
        first: String,
        second: String,
        tag: i32,
    },
    #[error("physical group `{name}`: {why}")]
    BadGroup { name: String, why: String },
    #[error("node {node} has a coordinate that is not finite: {x:?}")]
    NotFinite { node: usize, x: [f64; 3] },
}

/// The physical group of every element of one kind (`None`: in no group).
fn group_of(
    mesh: &Mesh,
    dim: GroupDim,
    count: usize,
    tags: &[(String, i32)],
) -> Result<Vec<i32>, MshWriteError> {
    let mut of: Vec<Option<&str>> = vec![None; count];
    let mut tag = vec![0; count];
    for ((name, g), (_, t)) in mesh.groups.iter().zip(tags) {
        if g.dim != dim {
            continue;
        }
        for &e in &g.elements {
            if e >= count {
                return Err(MshWriteError::BadGroup {
                    name: name.clone(),
                    why: format!("element {e} does not exist (the mesh has {count})"),
                });
            }
            if let Some(first) = of[e] {
                return Err(MshWriteError::TwoGroups {
                    kind: if dim == GroupDim::Volume {
                        "tetrahedron"
                    } else {
                        "face"
                    },
                    element: e,
                    first: first.to_string(),
                    second: name.clone(),
                });
            }
            of[e] = Some(name);
            tag[e] = *t;
        }
    }
    Ok(tag)
}

/// Names, tags and coordinates the format can carry (module docs).
fn check(mesh: &Mesh, tags: &[(String, i32)]) -> Result<(), MshWriteError> {
    let mut seen: std::collections::HashMap<(bool, i32), &str> = Default::default();
    for ((name, g), (_, t)) in mesh.groups.iter().zip(tags) {
        if name.contains('"') || name.contains('\n') {
            return Err(MshWriteError::BadGroup {
                name: name.clone(),
                why: "a name with a `\"` or a line break cannot be written".into(),
            });
        }
        if let Some(first) = seen.insert((g.dim == GroupDim::Volume, *t), name) {
            return Err(MshWriteError::SameTag {
                first: first.to_string(),
                second: name.clone(),
                tag: *t,
            });
        }
    }
    match mesh
        .nodes
        .iter()
        .position(|x| !x.iter().all(|c| c.is_finite()))
    {
        Some(node) => Err(MshWriteError::NotFinite {
            node,
            x: mesh.nodes[node],
        }),
        None => Ok(()),
    }
}

/// The MSH 2.2 ASCII text of `mesh` (module docs).
pub fn msh22_string(mesh: &Mesh) -> Result<String, MshWriteError> {
    // Tags: the group's own, else the next free one of its dimension.
    let mut next = mesh
        .groups
        .values()
        .map(|g| g.tag)
        .max()
        .unwrap_or(0)
        .max(0)
        + 1;
    let tags: Vec<(String, i32)> = mesh
        .groups
        .iter()
        .map(|(name, g)| {
            let t = if g.tag > 0 {
                g.tag
            } else {
                next += 1;
                next - 1
            };
            (name.clone(), t)
        })
        .collect();
    check(mesh, &tags)?;
    let tri_tag = group_of(mesh, GroupDim::Surface, mesh.tris.len(), &tags)?;
    let tet_tag = group_of(mesh, GroupDim::Volume, mesh.tets.len(), &tags)?;
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n");
    let _ = writeln!(s, "{}", mesh.groups.len());
    for ((name, g), (_, t)) in mesh.groups.iter().zip(&tags) {
        let dim = if g.dim == GroupDim::Volume { 3 } else { 2 };
        let _ = writeln!(s, "{dim} {t} \"{name}\"");
    }
    let _ = writeln!(s, "$EndPhysicalNames\n$Nodes\n{}", mesh.nodes.len());
    for (i, x) in mesh.nodes.iter().enumerate() {
        let _ = writeln!(s, "{} {:?} {:?} {:?}", i + 1, x[0], x[1], x[2]);
    }
    let _ = writeln!(
        s,
        "$EndNodes\n$Elements\n{}",
        mesh.tris.len() + mesh.tets.len()
    );
    let mut id = 0;
    for (tri, t) in mesh.tris.iter().zip(&tri_tag) {
        id += 1;
        let _ = write!(s, "{id} 9 2 {t} {t}");
        for &n in tri {
            let _ = write!(s, " {}", n + 1);
        }
        s.push('\n');
    }
    for (tet, t) in mesh.tets.iter().zip(&tet_tag) {
        id += 1;
        let _ = write!(s, "{id} 11 2 {t} {t}");
        // gmsh[k] = project[GMSH_TET10[k]] (the permutation is an involution).
        for k in GMSH_TET10 {
            let _ = write!(s, " {}", tet[k] + 1);
        }
        s.push('\n');
    }
    s.push_str("$EndElements\n");
    Ok(s)
}

/// Write `mesh` to `path` as MSH 2.2 ASCII (module docs).
pub fn write_msh22(path: &Path, mesh: &Mesh) -> Result<(), MshWriteError> {
    let text = msh22_string(mesh)?;
    std::fs::write(path, text).map_err(|source| MshWriteError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msh::parse_msh;
    use crate::structured::box_tet10;

    #[test]
    fn a_written_mesh_reads_back_identically() {
        let mut m = box_tet10([1.0, 2.0, 0.5], [2, 1, 3]);
        m.nodes[5][0] += 0.1 / 3.0; // a coordinate with no short decimal form
        let text = msh22_string(&m).unwrap();
        let back = parse_msh(Path::new("memory.msh"), text.as_bytes()).unwrap();
        assert_eq!(back.nodes, m.nodes);
        assert_eq!(back.tets, m.tets);
        assert_eq!(back.tris, m.tris);
        let names = |m: &Mesh| m.groups.keys().cloned().collect::<Vec<_>>();
        assert_eq!(names(&back), names(&m));
        for (name, g) in &m.groups {
            assert_eq!(back.groups[name].elements, g.elements, "{name}");
            assert_eq!(back.groups[name].dim, g.dim, "{name}");
        }
    }

    #[test]
    fn an_element_in_two_groups_is_refused() {
        let mut m = box_tet10([1.0, 1.0, 1.0], [1, 1, 1]);
        let xmin = m.groups["xmin"].clone();
        m.groups.insert("left".into(), xmin);
        let e = msh22_string(&m).unwrap_err().to_string();
        assert!(e.contains("`left`") && e.contains("`xmin`"), "{e}");
    }

    #[test]
    fn what_would_not_read_back_is_refused() {
        let base = box_tet10([1.0, 1.0, 1.0], [1, 1, 1]);
        let mut m = base.clone();
        m.groups.get_mut("xmin").unwrap().tag = 7;
        m.groups.get_mut("xmax").unwrap().tag = 7;
        let e = msh22_string(&m).unwrap_err().to_string();
        assert!(
            e.contains("`xmax`") && e.contains("`xmin`") && e.contains("same"),
            "{e}"
        );
        let mut m = base.clone();
        m.nodes[3][1] = f64::NAN;
        let e = msh22_string(&m).unwrap_err().to_string();
        assert!(e.contains("node 3") && e.contains("NaN"), "{e}");
        let mut m = base.clone();
        let g = m.groups.remove("xmin").unwrap();
        m.groups.insert("a\"b".into(), g);
        assert!(msh22_string(&m)
            .unwrap_err()
            .to_string()
            .contains("cannot be written"));
        let mut m = base;
        m.groups.get_mut("volume").unwrap().elements.push(99);
        let e = msh22_string(&m).unwrap_err().to_string();
        assert!(e.contains("`volume`") && e.contains("element 99"), "{e}");
    }
}
