//! Gmsh MSH readers: format 4.1 (ASCII and binary) and 2.2 (ASCII), with
//! `$PhysicalNames`, `$Entities` and the TET4/TET10/TRI3/TRI6 elements.
//!
//! The reader converts once into the project's conventions:
//! - TET10 nodes are permuted from gmsh order with [`GMSH_TET10`];
//! - linear meshes (TET4/TRI3) are promoted to straight-sided TET10/TRI6 by
//!   adding one node at the midpoint of every edge (shared between elements);
//! - every tetrahedron is kept, triangles only when they belong to a
//!   physical group; points and lines are skipped;
//! - nodes not used by any kept element are dropped (the others keep their
//!   file order), so every node carries degrees of freedom;
//! - physical groups are named by `$PhysicalNames`, or `physical_<dim>d_<tag>`.
//!
//! [`write_msh22`] writes a mesh back as MSH 2.2 ASCII.

mod cursor;
mod v2;
mod v4;
mod write;

pub use write::{msh22_string, write_msh22, MshWriteError};

use crate::element::{GMSH_TET10, TET10_EDGES, TRI6_EDGES};
use crate::{GroupDim, Mesh, PhysicalGroup};
use cursor::Cursor;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// A file that could not be read as an MSH mesh.
#[derive(Debug, thiserror::Error)]
pub enum MshError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: line {line} (byte {offset}): {msg}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        offset: usize,
        msg: String,
    },
}

/// Read a gmsh MSH 4.1 (ASCII or binary) or 2.2 (ASCII) file.
pub fn read_msh(path: impl AsRef<Path>) -> Result<Mesh, MshError> {
    let path = path.as_ref();
    let buf = std::fs::read(path).map_err(|source| MshError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_msh(path, &buf)
}

/// Parse MSH bytes; `path` only names the file in errors.
pub fn parse_msh(path: &Path, buf: &[u8]) -> Result<Mesh, MshError> {
    let mut c = Cursor::new(path, buf);
    c.expect("$MeshFormat")?;
    let version_at = c.here();
    let version = c.token("version")?;
    let file_type: i32 = c.parse("file-type", "0 (ASCII) or 1 (binary)")?;
    let data_size: i32 = c.parse("data-size", "an integer")?;
    if data_size != 8 {
        return Err(c.error(format!("`data-size` = {data_size}, only 8 is supported")));
    }
    let raw = match (version, file_type) {
        ("4.1", 0 | 1) => v4::read(&mut c, file_type == 1)?,
        ("2.2", 0) => v2::read(&mut c)?,
        ("2.2", 1) => {
            return Err(c.error_at(version_at, "MSH 2.2 binary is not supported; use 4.1"))
        }
        (v, 0 | 1) => {
            return Err(c.error_at(
                version_at,
                format!("MSH version `{v}` is not supported (4.1 or 2.2)"),
            ))
        }
        (_, t) => return Err(c.error_at(version_at, format!("`file-type` = {t}, expected 0 or 1"))),
    };
    raw.build(&c)
}

/// Where an element's physical tags come from.
#[derive(Clone, Copy)]
enum Physicals {
    /// MSH 4: the entity `(dim, tag)`, resolved through `$Entities`.
    Entity(i32),
    /// MSH 2: the element's first tag (0: none).
    Tag(i32),
}

/// One element as read, before numbering and ordering conversion.
struct RawElement {
    etype: i32,
    offset: usize,
    physicals: Physicals,
    nodes: [u64; 10],
}

/// File content before conversion into a [`Mesh`].
#[derive(Default)]
struct Raw {
    /// `(dim, physical tag) → name`.
    names: HashMap<(i32, i32), String>,
    /// `(dim, entity tag) → physical tags` (MSH 4 `$Entities`).
    entities: HashMap<(i32, i32), Vec<i32>>,
    /// `(node tag, coordinates, byte offset)`.
    nodes: Vec<(u64, [f64; 3], usize)>,
    elements: Vec<RawElement>,
    seen_nodes: bool,
    seen_elements: bool,
}

/// `(dimension, number of nodes)` of a supported gmsh element type.
fn element_shape(etype: i32) -> Option<(i32, usize)> {
    match etype {
        15 => Some((0, 1)),
        1 => Some((1, 2)),
        8 => Some((1, 3)),
        2 => Some((2, 3)),
        9 => Some((2, 6)),
        4 => Some((3, 4)),
        11 => Some((3, 10)),
        _ => None,
    }
}

const SUPPORTED_TYPES: &str =
    "15 point, 1/8 line, 2 TRI3, 9 TRI6, 4 TET4, 11 TET10 (others are not supported)";

/// Elements gathered in file order, node tags already resolved to indices.
struct Gathered {
    tets: Vec<[usize; 10]>,
    tris: Vec<[usize; 6]>,
    linear: Option<bool>,
    groups: BTreeMap<(i32, i32), Vec<usize>>,
}

impl Raw {
    fn build(self, c: &Cursor) -> Result<Mesh, MshError> {
        let eof = c.buf.len();
        if !self.seen_nodes {
            return Err(c.error_at(eof, "missing `$Nodes` section"));
        }
        if !self.seen_elements {
            return Err(c.error_at(eof, "missing `$Elements` section"));
        }
        let index = self.node_index(c)?;
        let mut nodes: Vec<[f64; 3]> = self.nodes.iter().map(|n| n.1).collect();
        let mut g = self.gather(c, &index)?;
        if g.tets.is_empty() {
            return Err(c.error_at(eof, "no TET4 or TET10 elements in `$Elements`"));
        }
        if g.linear == Some(true) {
            promote_linear(&mut nodes, &mut g.tets, &mut g.tris);
        }
        let groups = self.named_groups(c, g.groups)?;
        let mut mesh = Mesh {
            nodes,
            tets: g.tets,
            tris: g.tris,
            groups,
        };
        drop_unused_nodes(&mut mesh);
        Ok(mesh)
    }

    fn node_index(&self, c: &Cursor) -> Result<HashMap<u64, usize>, MshError> {
        let mut index = HashMap::with_capacity(self.nodes.len());
        for (i, &(tag, _, offset)) in self.nodes.iter().enumerate() {
            if index.insert(tag, i).is_some() {
                return Err(c.error_at(offset, format!("node tag {tag} appears twice")));
            }
        }
        Ok(index)
    }

    fn physicals_of<'a>(&'a self, dim: i32, p: &'a Physicals) -> &'a [i32] {
        match p {
            Physicals::Entity(e) => self.entities.get(&(dim, *e)).map_or(&[], Vec::as_slice),
            Physicals::Tag(0) => &[],
            Physicals::Tag(t) => std::slice::from_ref(t),
        }
    }

    fn gather(&self, c: &Cursor, index: &HashMap<u64, usize>) -> Result<Gathered, MshError> {
        let mut g = Gathered {
            tets: Vec::new(),
            tris: Vec::new(),
            linear: None,
            groups: BTreeMap::new(),
        };
        for e in &self.elements {
            let (dim, n) = element_shape(e.etype).expect("checked by the section reader");
            let phys = self.physicals_of(dim, &e.physicals);
            if dim < 2 || (dim == 2 && phys.is_empty()) {
                continue;
            }
            let linear = matches!(e.etype, 2 | 4);
            if *g.linear.get_or_insert(linear) != linear {
                return Err(c.error_at(e.offset, "mixed linear and quadratic elements"));
            }
            let mut idx = [0usize; 10];
            for (k, tag) in e.nodes[..n].iter().enumerate() {
                idx[k] = *index.get(tag).ok_or_else(|| {
                    c.error_at(
                        e.offset,
                        format!("element node tag {tag} is not in `$Nodes`"),
                    )
                })?;
            }
            let slot = if dim == 3 {
                g.tets.push(if e.etype == 11 {
                    GMSH_TET10.map(|k| idx[k])
                } else {
                    idx
                });
                g.tets.len() - 1
            } else {
                g.tris.push(std::array::from_fn(|k| idx[k]));
                g.tris.len() - 1
            };
            for &p in phys {
                g.groups.entry((dim, p)).or_default().push(slot);
            }
        }
        Ok(g)
    }

    fn named_groups(
        &self,
        c: &Cursor,
        groups: BTreeMap<(i32, i32), Vec<usize>>,
    ) -> Result<BTreeMap<String, PhysicalGroup>, MshError> {
        let mut out = BTreeMap::new();
        for ((dim, tag), elements) in groups {
            let name = self
                .names
                .get(&(dim, tag))
                .cloned()
                .unwrap_or_else(|| format!("physical_{dim}d_{tag}"));
            let dim = if dim == 3 {
                GroupDim::Volume
            } else {
                GroupDim::Surface
            };
            let group = PhysicalGroup { dim, tag, elements };
            if out.insert(name.clone(), group).is_some() {
                return Err(c.error_at(0, format!("physical name `{name}` is used twice")));
            }
        }
        Ok(out)
    }
}

/// Add a node at the midpoint of every edge of the linear elements (stored
/// in the first 4 or 3 slots) and fill the edge slots, sharing edge nodes.
fn promote_linear(nodes: &mut Vec<[f64; 3]>, tets: &mut [[usize; 10]], tris: &mut [[usize; 6]]) {
    let mut mids: HashMap<(usize, usize), usize> = HashMap::new();
    let mut mid = |a: usize, b: usize, nodes: &mut Vec<[f64; 3]>| {
        *mids.entry((a.min(b), a.max(b))).or_insert_with(|| {
            nodes.push(std::array::from_fn(|i| 0.5 * (nodes[a][i] + nodes[b][i])));
            nodes.len() - 1
        })
    };
    for t in tets.iter_mut() {
        for (k, &[a, b]) in TET10_EDGES.iter().enumerate() {
            t[4 + k] = mid(t[a], t[b], nodes);
        }
    }
    for t in tris.iter_mut() {
        for (k, &[a, b]) in TRI6_EDGES.iter().enumerate() {
            t[3 + k] = mid(t[a], t[b], nodes);
        }
    }
}

/// Remove nodes no element uses, keeping the others in order.
fn drop_unused_nodes(mesh: &mut Mesh) {
    let mut used = vec![false; mesh.nodes.len()];
    let all = mesh.tets.iter().flatten().chain(mesh.tris.iter().flatten());
    all.for_each(|&n| used[n] = true);
    let mut new = vec![usize::MAX; mesh.nodes.len()];
    let mut kept = Vec::with_capacity(mesh.nodes.len());
    for (i, &u) in used.iter().enumerate() {
        if u {
            new[i] = kept.len();
            kept.push(mesh.nodes[i]);
        }
    }
    mesh.nodes = kept;
    mesh.tets.iter_mut().flatten().for_each(|n| *n = new[*n]);
    mesh.tris.iter_mut().flatten().for_each(|n| *n = new[*n]);
}

/// Read `$PhysicalNames` (always ASCII): `dim tag "name"` per line.
fn read_physical_names(c: &mut Cursor, raw: &mut Raw) -> Result<(), MshError> {
    let binary = std::mem::replace(&mut c.binary, false);
    let n: usize = c.parse("numPhysicalNames", "an unsigned integer")?;
    for _ in 0..n {
        let dim: i32 = c.parse("physical dimension", "an integer")?;
        let tag: i32 = c.parse("physical tag", "an integer")?;
        let at = c.here();
        let line = c.rest_of_line()?;
        let name = line
            .strip_prefix('"')
            .and_then(|l| l.strip_suffix('"'))
            .ok_or_else(|| {
                c.error_at(
                    at,
                    format!("physical name: expected \"name\", found `{line}`"),
                )
            })?;
        raw.names.insert((dim, tag), name.to_string());
    }
    c.expect("$EndPhysicalNames")?;
    c.binary = binary;
    Ok(())
}

#[cfg(test)]
mod tests;
