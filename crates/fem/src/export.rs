//! A unit-cell model as an ABAQUS/CalculiX input file (`.inp`), so the same
//! computation can be rerun in those codes.
//!
//! # What is written ([`write_inp`])
//! 1. `*HEADING`, then the mesh by [`densify_mesh::inp::write_inp_mesh`]
//!    (C3D10, node sets and element-face surfaces of every group).
//! 2. Each rigid plane as a rigid body: a reference node at the point of the
//!    plane nearest the centre, one S4R element (a square of side 3R
//!    centred there, its normal facing the sphere, with a nominal
//!    `*SHELL SECTION`) made rigid by `*RIGID BODY, ELSET=…` (ABAQUS and
//!    CalculiX both take deformable elements in a rigid body; meshio reads
//!    S4R, not R3D4), and an element surface `<PLANE>_SURF` on its positive
//!    side.
//! 3. `*MATERIAL` with `*ELASTIC` (E, ν) and `*PLASTIC`: the flow stress
//!    σ(εp) of the material at [`plastic_strains`] (true stress, plastic
//!    strain, MPa), `*SOLID SECTION` on all elements.
//! 4. Frictionless hard contact: `*SURFACE INTERACTION` with zero friction
//!    and `*CONTACT PAIR` (slave: the contact surface, master: the plane).
//! 5. `*BOUNDARY`: the symmetry groups' normal DOF, every reference node's
//!    rotations; in one `*STEP, NLGEOM` with `*STATIC` the reference nodes
//!    move by their plane's offset change from `h/R = 0` to the final `h/R`
//!    (the same motion as [`UnitCell::offsets`]), with reaction output.
//!
//! Units are the project's: mm, N, MPa. Numbering: mesh node `i` is `i + 1`,
//! element `e` is `e + 1`; the planes' nodes and elements follow.

use crate::unit_cell::UnitCell;
use densify_law::Hardening;
use nalgebra::Vector3;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Errors writing an `.inp` model.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Mesh {
        path: PathBuf,
        source: densify_mesh::inp::InpError,
    },
}

/// The plastic strains of the `*PLASTIC` table: 0, 40 points geometric from
/// 1e-5 to 3, and the points of a tabular hardening curve.
pub fn plastic_strains(cell: &UnitCell) -> Vec<f64> {
    let mut e: Vec<f64> = std::iter::once(0.0)
        .chain((0..40).map(|k| 1e-5 * (3e5f64).powf(f64::from(k) / 39.0)))
        .collect();
    if let Hardening::Tabular { points } = &cell.material.hardening {
        e.extend(points.iter().map(|p| p[0]));
    }
    e.sort_by(f64::total_cmp);
    e.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs().max(1e-300));
    e
}

/// ABAQUS name of plane `k`.
fn plane_name(cell: &UnitCell, k: usize) -> String {
    let clean: String = cell.planes[k]
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_uppercase()
            } else {
                '_'
            }
        })
        .collect();
    format!("PLANE{k}_{clean}")
}

/// Two unit vectors `t1, t2` with `t1 × t2 = −n`.
fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = a.cross(n).normalize();
    let t2 = (-n).cross(&t1);
    (t1, t2)
}

/// Steps 1–5 of the module docs into `w`.
pub fn write_model(w: &mut impl Write, cell: &UnitCell) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: PathBuf::from("<inp>"),
        source,
    };
    write_all(w, cell).map_err(|e| match e {
        Failure::Io(source) => io(source),
        Failure::Mesh(source) => ExportError::Mesh {
            path: cell.mesh_path.clone(),
            source,
        },
    })
}

enum Failure {
    Io(std::io::Error),
    Mesh(densify_mesh::inp::InpError),
}

impl From<std::io::Error> for Failure {
    fn from(e: std::io::Error) -> Self {
        Failure::Io(e)
    }
}

fn write_all(w: &mut impl Write, cell: &UnitCell) -> Result<(), Failure> {
    let m = &cell.material;
    let r = cell.radius;
    writeln!(w, "*HEADING")?;
    writeln!(
        w,
        "densify unit cell {} ({}), material {}, R = {r} mm, h/R 0 -> {}; units mm, N, MPa",
        cell.cell.name(),
        cell.path.display(),
        m.name,
        cell.x_end
    )?;
    writeln!(w, "** Step 1: mesh ({})", cell.mesh_path.display())?;
    densify_mesh::inp::write_inp_mesh(w, &cell.mesh).map_err(Failure::Mesh)?;
    // Step 2.
    let (nn, ne) = (cell.mesh.nodes.len(), cell.mesh.tets.len());
    let offsets0 = cell.offsets(0.0);
    let offsets1 = cell.offsets(cell.x_end);
    writeln!(
        w,
        "** Step 2: rigid planes (reference node, one S4R facing the sphere)"
    )?;
    for (k, n) in cell.normals.iter().enumerate() {
        let name = plane_name(cell, k);
        let c = n * offsets0[k];
        let (t1, t2) = tangents(n);
        let h = 1.5 * r;
        let base = nn + 5 * k + 1;
        writeln!(w, "*NODE, NSET={name}_REF")?;
        writeln!(w, "{base}, {:.16e}, {:.16e}, {:.16e}", c.x, c.y, c.z)?;
        writeln!(w, "*NODE, NSET={name}_CORNERS")?;
        for (j, (a, b)) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .into_iter()
            .enumerate()
        {
            let p = c + t1 * (a * h) + t2 * (b * h);
            writeln!(
                w,
                "{}, {:.16e}, {:.16e}, {:.16e}",
                base + 1 + j,
                p.x,
                p.y,
                p.z
            )?;
        }
        writeln!(w, "*ELEMENT, TYPE=S4R, ELSET={name}_RIGID")?;
        writeln!(
            w,
            "{}, {}, {}, {}, {}",
            ne + k + 1,
            base + 1,
            base + 2,
            base + 3,
            base + 4
        )?;
        writeln!(w, "*RIGID BODY, REF NODE={base}, ELSET={name}_RIGID")?;
        writeln!(w, "*SHELL SECTION, ELSET={name}_RIGID, MATERIAL=MAT")?;
        writeln!(w, "{:.16e}", 0.01 * r)?;
        writeln!(w, "*SURFACE, NAME={name}_SURF, TYPE=ELEMENT")?;
        writeln!(w, "{name}_RIGID, SPOS")?;
    }
    // Step 3.
    writeln!(
        w,
        "** Step 3: material {} ({})",
        m.name,
        cell.material_path.display()
    )?;
    writeln!(w, "*MATERIAL, NAME=MAT")?;
    writeln!(w, "*ELASTIC")?;
    writeln!(w, "{:.16e}, {:.16e}", m.elastic.young, m.elastic.poisson)?;
    writeln!(w, "*PLASTIC")?;
    for e in plastic_strains(cell) {
        writeln!(w, "{:.16e}, {:.16e}", m.flow_stress(e), e)?;
    }
    writeln!(w, "*SOLID SECTION, ELSET=EALL, MATERIAL=MAT")?;
    // Step 4.
    writeln!(w, "** Step 4: frictionless hard contact")?;
    writeln!(w, "*SURFACE INTERACTION, NAME=FRICTIONLESS")?;
    writeln!(w, "*FRICTION")?;
    writeln!(w, "0.0")?;
    writeln!(w, "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=HARD")?;
    for k in 0..cell.planes.len() {
        writeln!(
            w,
            "*CONTACT PAIR, INTERACTION=FRICTIONLESS, TYPE=SURFACE TO SURFACE"
        )?;
        writeln!(w, "{}, {}_SURF", cell.contact_surface, plane_name(cell, k))?;
    }
    // Step 5.
    writeln!(w, "** Step 5: symmetry planes and plane motions")?;
    writeln!(w, "*BOUNDARY")?;
    for (group, axis) in &cell.symmetry {
        writeln!(w, "{group}, {0}, {0}, 0.0", axis + 1)?;
    }
    for k in 0..cell.planes.len() {
        writeln!(w, "{}_REF, 4, 6, 0.0", plane_name(cell, k))?;
    }
    writeln!(w, "*STEP, NLGEOM, INC=1000")?;
    writeln!(w, "*STATIC")?;
    writeln!(w, "0.002, 1.0, 1e-6, 0.02")?;
    writeln!(w, "*BOUNDARY")?;
    for (k, n) in cell.normals.iter().enumerate() {
        let d = n * (offsets1[k] - offsets0[k]);
        for i in 0..3 {
            writeln!(
                w,
                "{}_REF, {}, {}, {:.16e}",
                plane_name(cell, k),
                i + 1,
                i + 1,
                d[i]
            )?;
        }
    }
    writeln!(w, "*OUTPUT, FIELD")?;
    writeln!(w, "*NODE OUTPUT")?;
    writeln!(w, "U, RF")?;
    writeln!(w, "*ELEMENT OUTPUT")?;
    writeln!(w, "S, PEEQ")?;
    for k in 0..cell.planes.len() {
        writeln!(w, "*NODE PRINT, NSET={}_REF", plane_name(cell, k))?;
        writeln!(w, "U, RF")?;
    }
    writeln!(w, "*END STEP")?;
    Ok(())
}

/// [`write_model`] to the file `path`.
pub fn write_inp(path: &Path, cell: &UnitCell) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::new(file);
    match write_model(&mut w, cell) {
        Err(ExportError::Io { source, .. }) => return Err(io(source)),
        other => other?,
    }
    w.flush().map_err(io)
}
