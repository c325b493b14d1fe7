//! VTK XML unstructured grids (`.vtu`, quadratic tetra cell type 24, raw
//! binary appended data, little-endian, UInt64 headers) and ParaView `.pvd`
//! collections for load-step series.
//!
//! Cells are the mesh's TET10 in the project order, which is VTK's; point
//! data has one tuple per node, cell data one per tetrahedron.

use crate::Mesh;
use std::io::Write;
use std::path::{Path, PathBuf};

/// `VTK_QUADRATIC_TETRA`.
pub const VTK_QUADRATIC_TETRA: u8 = 24;

/// A named data array: `values.len() = n × components`, tuple-major.
#[derive(Debug, Clone, Copy)]
pub struct DataArray<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: &'a [f64],
}

impl<'a> DataArray<'a> {
    /// One value per point or cell (e.g. equivalent plastic strain).
    pub fn scalar(name: &'a str, values: &'a [f64]) -> Self {
        DataArray {
            name,
            components: 1,
            values,
        }
    }

    /// Three components per point or cell (e.g. displacement).
    pub fn vector(name: &'a str, values: &'a [[f64; 3]]) -> Self {
        DataArray {
            name,
            components: 3,
            values: values.as_flattened(),
        }
    }
}

/// Errors writing VTU/PVD files.
#[derive(Debug, thiserror::Error)]
pub enum VtuError {
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "{} data `{name}`: {len} values is not {count} {kind}s × {components} components",
        kind
    )]
    Length {
        kind: &'static str,
        name: String,
        len: usize,
        count: usize,
        components: usize,
    },
}

/// One appended block: its XML attributes and raw bytes.
struct Block {
    xml_attrs: String,
    bytes: Vec<u8>,
}

fn f64_block(name: &str, components: usize, values: &[f64]) -> Block {
    Block {
        xml_attrs: format!(
            r#"type="Float64" Name="{}" NumberOfComponents="{components}""#,
            xml_escape(name)
        ),
        bytes: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('"', "&quot;")
}

fn check_len(kind: &'static str, a: &DataArray, count: usize) -> Result<(), VtuError> {
    if a.components == 0 || a.values.len() != count * a.components {
        return Err(VtuError::Length {
            kind,
            name: a.name.to_string(),
            len: a.values.len(),
            count,
            components: a.components,
        });
    }
    Ok(())
}

/// Write `mesh` with `point_data` and `cell_data` to `path`.
pub fn write_vtu(
    path: impl AsRef<Path>,
    mesh: &Mesh,
    point_data: &[DataArray],
    cell_data: &[DataArray],
) -> Result<(), VtuError> {
    let path = path.as_ref();
    point_data
        .iter()
        .try_for_each(|a| check_len("point", a, mesh.nodes.len()))?;
    cell_data
        .iter()
        .try_for_each(|a| check_len("cell", a, mesh.tets.len()))?;
    let io = |source| VtuError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    write_vtu_to(&mut w, mesh, point_data, cell_data).map_err(io)?;
    w.flush().map_err(io)
}

/// Write the VTU document to `w` (lengths already checked).
fn write_vtu_to(
    w: &mut impl Write,
    mesh: &Mesh,
    point_data: &[DataArray],
    cell_data: &[DataArray],
) -> std::io::Result<()> {
    let n_cells = mesh.tets.len();
    let connectivity: Vec<u8> = mesh
        .tets
        .iter()
        .flatten()
        .flat_map(|&n| (n as i64).to_le_bytes())
        .collect();
    let offsets: Vec<u8> = (1..=n_cells)
        .flat_map(|c| (10 * c as i64).to_le_bytes())
        .collect();
    let int_block = |name: &str, bytes| Block {
        xml_attrs: format!(r#"type="Int64" Name="{name}""#),
        bytes,
    };
    let sections: [(&str, Vec<Block>); 4] = [
        (
            "PointData",
            point_data
                .iter()
                .map(|a| f64_block(a.name, a.components, a.values))
                .collect(),
        ),
        (
            "CellData",
            cell_data
                .iter()
                .map(|a| f64_block(a.name, a.components, a.values))
                .collect(),
        ),
        (
            "Points",
            vec![f64_block("Points", 3, mesh.nodes.as_flattened())],
        ),
        (
            "Cells",
            vec![
                int_block("connectivity", connectivity),
                int_block("offsets", offsets),
                Block {
                    xml_attrs: r#"type="UInt8" Name="types""#.into(),
                    bytes: vec![VTK_QUADRATIC_TETRA; n_cells],
                },
            ],
        ),
    ];
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
    )?;
    writeln!(w, "<UnstructuredGrid>")?;
    writeln!(
        w,
        r#"<Piece NumberOfPoints="{}" NumberOfCells="{n_cells}">"#,
        mesh.nodes.len()
    )?;
    let mut offset = 0usize;
    for (tag, blocks) in &sections {
        writeln!(w, "<{tag}>")?;
        for b in blocks {
            writeln!(
                w,
                r#"<DataArray {} format="appended" offset="{offset}"/>"#,
                b.xml_attrs
            )?;
            offset += 8 + b.bytes.len();
        }
        writeln!(w, "</{tag}>")?;
    }
    writeln!(w, "</Piece>\n</UnstructuredGrid>")?;
    write!(w, r#"<AppendedData encoding="raw">_"#)?;
    for b in sections.iter().flat_map(|s| s.1.iter()) {
        w.write_all(&(b.bytes.len() as u64).to_le_bytes())?;
        w.write_all(&b.bytes)?;
    }
    writeln!(w, "\n</AppendedData>\n</VTKFile>")
}

/// Write a ParaView collection `path` listing `(time, file)` steps; files
/// are written relative to the directory of `path` when they lie below it.
pub fn write_pvd(path: impl AsRef<Path>, steps: &[(f64, PathBuf)]) -> Result<(), VtuError> {
    let path = path.as_ref();
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (t, file) in steps {
        let rel = file.strip_prefix(dir).unwrap_or(file);
        let name = xml_escape(&rel.display().to_string());
        s += &format!("<DataSet timestep=\"{t:e}\" part=\"0\" file=\"{name}\"/>\n");
    }
    s += "</Collection>\n</VTKFile>\n";
    std::fs::write(path, s).map_err(|source| VtuError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A load-step series: `<dir>/<stem>_NNNN.vtu` files and `<dir>/<stem>.pvd`
/// listing them, rewritten after every step (a crashed run stays readable).
#[derive(Debug, Clone)]
pub struct PvdSeries {
    dir: PathBuf,
    stem: String,
    steps: Vec<(f64, PathBuf)>,
}

impl PvdSeries {
    /// An empty series written under `dir` (created if missing).
    pub fn new(dir: impl Into<PathBuf>, stem: &str) -> Result<Self, VtuError> {
        let dir = dir.into();
        std::fs::create_dir_all(&dir).map_err(|source| VtuError::Io {
            path: dir.clone(),
            source,
        })?;
        Ok(PvdSeries {
            dir,
            stem: stem.to_string(),
            steps: Vec::new(),
        })
    }

    /// Write the next step at `time` (e.g. h/R) and update the `.pvd`;
    /// returns the step's VTU path.
    pub fn push(
        &mut self,
        time: f64,
        mesh: &Mesh,
        point_data: &[DataArray],
        cell_data: &[DataArray],
    ) -> Result<PathBuf, VtuError> {
        let file = self
            .dir
            .join(format!("{}_{:04}.vtu", self.stem, self.steps.len()));
        write_vtu(&file, mesh, point_data, cell_data)?;
        self.steps.push((time, file.clone()));
        write_pvd(self.pvd_path(), &self.steps)?;
        Ok(file)
    }

    /// The collection file.
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.stem))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::straight_tet10;

    fn one_tet() -> Mesh {
        Mesh {
            nodes: straight_tet10([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
                .to_vec(),
            tets: vec![std::array::from_fn(|k| k)],
            ..Mesh::default()
        }
    }

    #[test]
    fn appended_offsets_point_at_each_block_header() {
        let m = one_tet();
        let mut buf = Vec::new();
        write_vtu_to(&mut buf, &m, &[DataArray::scalar("p", &[1.0; 10])], &[]).unwrap();
        let start = buf.windows(2).position(|w| w == b">_").unwrap() + 2;
        let text = String::from_utf8_lossy(&buf[..start]).into_owned();
        // Blocks: p (80 B), Points (240 B), connectivity (80 B), offsets (8 B), types (1 B).
        let offsets: Vec<usize> = text
            .split("offset=\"")
            .skip(1)
            .map(|s| s[..s.find('"').unwrap()].parse().unwrap())
            .collect();
        assert_eq!(offsets, vec![0, 88, 336, 424, 440]);
        let header =
            |o: usize| u64::from_le_bytes(buf[start + o..start + o + 8].try_into().unwrap());
        assert_eq!(
            [header(0), header(88), header(336), header(424), header(440)],
            [80, 240, 80, 8, 1]
        );
        assert_eq!(buf[start + 448], VTK_QUADRATIC_TETRA);
    }

    #[test]
    fn wrong_data_length_is_named() {
        let d = tempfile::tempdir().unwrap();
        let e = write_vtu(
            d.path().join("a.vtu"),
            &one_tet(),
            &[],
            &[DataArray::scalar("mises", &[1.0, 2.0])],
        );
        let e = e.unwrap_err().to_string();
        assert!(
            e.contains("cell data `mises`") && e.contains("2 values"),
            "{e}"
        );
    }

    #[test]
    fn series_numbers_steps_and_keeps_the_pvd_current() {
        let d = tempfile::tempdir().unwrap();
        let mut s = PvdSeries::new(d.path().join("out"), "cell").unwrap();
        let m = one_tet();
        s.push(0.0, &m, &[], &[]).unwrap();
        let last = s.push(0.1, &m, &[], &[]).unwrap();
        assert!(last.ends_with("out/cell_0001.vtu") && last.is_file());
        let pvd = std::fs::read_to_string(s.pvd_path()).unwrap();
        assert_eq!(pvd.matches("<DataSet").count(), 2);
        assert!(pvd.contains("file=\"cell_0001.vtu\""), "{pvd}");
    }

    #[test]
    fn pvd_lists_relative_files_in_order() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("run.pvd");
        write_pvd(
            &p,
            &[
                (0.0, d.path().join("s0.vtu")),
                (0.5, d.path().join("s1.vtu")),
            ],
        )
        .unwrap();
        let s = std::fs::read_to_string(p).unwrap();
        assert!(
            s.find("file=\"s0.vtu\"").unwrap()
                < s.find("timestep=\"5e-1\" part=\"0\" file=\"s1.vtu\"")
                    .unwrap()
        );
    }
}
