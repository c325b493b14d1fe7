//! ABAQUS/CalculiX input (`.inp`): nodes, C3D10 elements, node and element
//! sets from the physical groups and surfaces as element-face sets.
//!
//! [`write_inp_mesh`] writes only the model data to any [`Write`], so a
//! caller can append materials, sections and steps after it. ABAQUS C3D10
//! numbers nodes like VTK, i.e. like the project: no permutation. Numbering
//! is 1-based: node `i` is `i + 1`, element `e` is `e + 1`.
//!
//! For each group `g`:
//! - surface groups: `*NSET, NSET=g` (all 6 nodes of its faces), element sets
//!   `g_S1..g_S4` of the tetrahedra whose face `Sk` lies on `g`, and
//!   `*SURFACE, NAME=g, TYPE=ELEMENT` listing them;
//! - volume groups: `*ELSET, ELSET=g`.
//!
//! Every node is in `NALL`, every element in `EALL`.

use crate::{GroupDim, Mesh, MeshError};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Errors writing an `.inp` file.
#[derive(Debug, thiserror::Error)]
pub enum InpError {
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("writing .inp: {0}")]
    Write(#[from] std::io::Error),
    #[error(transparent)]
    Mesh(#[from] MeshError),
}

/// Write `ids` (0-based) as 1-based numbers, 16 per line (the ABAQUS limit).
fn write_ids(w: &mut impl Write, ids: impl IntoIterator<Item = usize>) -> std::io::Result<()> {
    let ids: Vec<String> = ids.into_iter().map(|i| (i + 1).to_string()).collect();
    for line in ids.chunks(16) {
        writeln!(w, "{}", line.join(", "))?;
    }
    Ok(())
}

/// Write the model data of `mesh` (no `*HEADING`, materials or steps).
pub fn write_inp_mesh(w: &mut impl Write, mesh: &Mesh) -> Result<(), InpError> {
    let owners = mesh.face_owners()?;
    writeln!(w, "*NODE, NSET=NALL")?;
    for (i, x) in mesh.nodes.iter().enumerate() {
        writeln!(w, "{}, {:.16e}, {:.16e}, {:.16e}", i + 1, x[0], x[1], x[2])?;
    }
    writeln!(w, "*ELEMENT, TYPE=C3D10, ELSET=EALL")?;
    for (e, t) in mesh.tets.iter().enumerate() {
        let nodes: Vec<String> = t.iter().map(|n| (n + 1).to_string()).collect();
        writeln!(w, "{}, {}", e + 1, nodes.join(", "))?;
    }
    for (name, g) in &mesh.groups {
        match g.dim {
            GroupDim::Volume => {
                writeln!(w, "*ELSET, ELSET={name}")?;
                write_ids(w, g.elements.iter().copied())?;
            }
            GroupDim::Surface => write_surface(w, mesh, name, &g.elements, &owners)?,
        }
    }
    Ok(())
}

/// Node set, per-face element sets and the element-based surface of one group.
fn write_surface(
    w: &mut impl Write,
    mesh: &Mesh,
    name: &str,
    tris: &[usize],
    owners: &[(usize, usize)],
) -> std::io::Result<()> {
    writeln!(w, "*NSET, NSET={name}")?;
    write_ids(w, mesh.surface_nodes(name).unwrap_or_default())?;
    let mut by_face: [Vec<usize>; 4] = Default::default();
    for &t in tris {
        let (e, f) = owners[t];
        by_face[f].push(e);
    }
    for (f, elems) in by_face
        .iter_mut()
        .enumerate()
        .filter(|(_, v)| !v.is_empty())
    {
        elems.sort_unstable();
        writeln!(w, "*ELSET, ELSET={name}_S{}", f + 1)?;
        write_ids(w, elems.iter().copied())?;
    }
    writeln!(w, "*SURFACE, NAME={name}, TYPE=ELEMENT")?;
    for f in (0..4).filter(|&f| !by_face[f].is_empty()) {
        writeln!(w, "{name}_S{}, S{}", f + 1, f + 1)?;
    }
    Ok(())
}

/// Write `*HEADING` and the model data of `mesh` to `path`.
pub fn write_inp(path: impl AsRef<Path>, mesh: &Mesh) -> Result<(), InpError> {
    let path = path.as_ref();
    let io = |source| InpError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    writeln!(
        w,
        "*HEADING\ndensify mesh: {} nodes, {} C3D10",
        mesh.nodes.len(),
        mesh.tets.len()
    )
    .map_err(io)?;
    write_inp_mesh(&mut w, mesh)?;
    w.flush().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::straight_tet10;
    use crate::PhysicalGroup;

    /// One TET10 with its face S2 (corners 0, 1, 3) in group `bottom`.
    fn one_tet() -> Mesh {
        let mut m = Mesh {
            nodes: straight_tet10([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
                .to_vec(),
            tets: vec![std::array::from_fn(|k| k)],
            tris: vec![[0, 1, 3, 4, 8, 7]],
            ..Mesh::default()
        };
        for (name, dim) in [("bottom", GroupDim::Surface), ("solid", GroupDim::Volume)] {
            let group = PhysicalGroup {
                dim,
                tag: 1,
                elements: vec![0],
            };
            m.groups.insert(name.into(), group);
        }
        m
    }

    #[test]
    fn sets_and_surfaces_follow_the_groups() {
        let mut buf = Vec::new();
        write_inp_mesh(&mut buf, &one_tet()).unwrap();
        let s = String::from_utf8(buf).unwrap();
        assert!(
            s.contains("*ELEMENT, TYPE=C3D10, ELSET=EALL\n1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10\n"),
            "{s}"
        );
        assert!(s.contains("*NSET, NSET=bottom\n1, 2, 4, 5, 8, 9\n"), "{s}");
        assert!(
            s.contains(
                "*ELSET, ELSET=bottom_S2\n1\n*SURFACE, NAME=bottom, TYPE=ELEMENT\nbottom_S2, S2\n"
            ),
            "{s}"
        );
        assert!(s.contains("*ELSET, ELSET=solid\n1\n"), "{s}");
    }

    #[test]
    fn long_sets_wrap_at_sixteen() {
        let mut buf = Vec::new();
        write_ids(&mut buf, 0..17).unwrap();
        assert_eq!(
            String::from_utf8(buf)
                .unwrap()
                .lines()
                .map(|l| l.split(", ").count())
                .collect::<Vec<_>>(),
            [16, 1]
        );
    }
}
