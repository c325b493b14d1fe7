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
//!
//! Numbers are written by [`number`]: CalculiX reads each field of a data
//! line into 20 characters (`F20.0`), so a longer field is cut (22-character
//! coordinates such as `3.399077683617228e-32` were read as garbage and a
//! `*SHELL SECTION` thickness as zero). A field is the shortest text that
//! reads back to the same `f64` when that fits in 20 characters, else the
//! most significant digits that fit: 14 for an exponent of up to two
//! digits (a relative error of at most 5·10⁻¹⁴), 13 for a negative number
//! with a negative three-digit exponent (5·10⁻¹³).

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

/// The widest number field CalculiX reads (`F20.0`).
pub const FIELD_WIDTH: usize = 20;

/// `x` as an `.inp` number field of at most [`FIELD_WIDTH`] characters
/// (module docs): `{:e}` (shortest round trip) when it fits, else `{:.pe}`
/// with the largest precision `p ≤ 13` that fits.
pub fn number(x: f64) -> String {
    let shortest = format!("{x:e}");
    if shortest.len() <= FIELD_WIDTH {
        return shortest;
    }
    (0..=13)
        .rev()
        .map(|p| format!("{x:.p$e}"))
        .find(|s| s.len() <= FIELD_WIDTH)
        .unwrap_or(shortest)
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
        writeln!(
            w,
            "{}, {}, {}, {}",
            i + 1,
            number(x[0]),
            number(x[1]),
            number(x[2])
        )?;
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
    fn numbers_fit_twenty_characters_and_read_back() {
        let cases = [
            0.0,
            -0.0,
            5.0,
            -1.5,
            0.1,
            3.399077683617228e-32,
            -3.061616997868383e-16,
            std::f64::consts::PI * 1e5,
            -std::f64::consts::E * 1e-123,
            -f64::MIN_POSITIVE,
            f64::MAX,
            -f64::MAX,
            1.0 / 3.0,
        ];
        for x in cases {
            let s = number(x);
            assert!(
                s.len() <= FIELD_WIDTH,
                "{x:e}: {s} ({} characters)",
                s.len()
            );
            let back: f64 = s.parse().unwrap();
            let digits = if x.abs() > 1e-100 && x.abs() < 1e100 {
                5e-14
            } else {
                5e-13
            };
            assert!(
                (back - x).abs() <= digits * x.abs(),
                "{x:e}: {s} reads {back:e}"
            );
        }
        // Exact when the shortest form fits; 14 digits when it does not.
        assert_eq!(number(5.0), "5e0");
        assert_eq!(number(0.1), "1e-1");
        assert_eq!(number(3.399077683617228e-32), "3.3990776836172e-32");
        assert_eq!(number(-f64::MIN_POSITIVE), "-2.225073858507e-308");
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
