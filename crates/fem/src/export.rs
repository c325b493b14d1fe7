//! A unit-cell model as an ABAQUS/CalculiX input file (`.inp`), so the same
//! computation can be rerun in those codes. CalculiX 2.20 runs it as
//! written (`crates/fem/tests/calculix.rs` compares its force with
//! densify's); every keyword and parameter written is also one of
//! ABAQUS/Standard's (not run here: no ABAQUS).
//!
//! # What is written ([`write_inp`])
//! 1. `*HEADING`, then the mesh by [`densify_mesh::inp::write_inp_mesh`]
//!    (C3D10, node sets and element-face surfaces of every group). Every
//!    number is a field of at most 20 characters
//!    ([`densify_mesh::inp::number`]: CalculiX reads no more) that reads
//!    back within 5·10⁻¹⁴ relative.
//! 2. Each rigid plane as a prescribed plate: one C3D8 brick, a square of
//!    side 3R centred on the point of the plane nearest the centre, 0.2R
//!    thick behind the plane, its face `S1` on the plane facing the sphere
//!    (the element surface `<PLANE>_SURF`). Every one of its 8 nodes
//!    (`<PLANE>_NODES`) gets the plane's displacement, so the plate moves
//!    as a rigid body without a rigid-body constraint and its elastic
//!    material `PLATE` (the sphere's E, ν) is never strained; the plane's
//!    reaction is the sum of its nodes' RF. (The alternatives, tried in
//!    CalculiX 2.20: an S4R plate in `*RIGID BODY, REF NODE=…, ELSET=…`
//!    with the reference node's rotations held by `*BOUNDARY` DOFs 4–6
//!    aborts with `munmap_chunk(): invalid pointer`; a C3D8 plate so held
//!    runs but transmits no force (the reference node's RF and the
//!    contact stay ≈ 0); holding the rotations by a CalculiX `ROT NODE`
//!    gives the prescribed plate's force to the 7 digits of the `.dat`,
//!    but ABAQUS has no `ROT NODE`.)
//! 3. `*MATERIAL, NAME=MAT` with `*ELASTIC` (E, ν) and `*PLASTIC`: the flow
//!    stress σ(εp) of the material at [`plastic_strains`] (true stress,
//!    plastic strain, MPa), `*SOLID SECTION` on all sphere elements.
//! 4. Frictionless penalty contact: `*SURFACE INTERACTION` with no
//!    `*FRICTION` card (frictionless in both codes; CalculiX refuses a zero
//!    coefficient), `*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR` with
//!    the slope of densify's penalty, `p = ε g` with `ε = penalty × E / R`
//!    ([`crate::contact::Penalty`], without its quadratic onset over
//!    `s₀ = smoothing × R`, which moves densify's force by < 0.2 % from
//!    `h/R = 0.05` on), and one
//!    `*CONTACT PAIR, TYPE=SURFACE TO SURFACE` per plane: the sphere's
//!    quadratic contact surface dependent (slave), the plate face
//!    independent (master). (`PRESSURE-OVERCLOSURE=HARD`, CalculiX's own
//!    penalty, converges as well and gives `F/(K2R²)` 0.4308 and 0.7155
//!    against LINEAR's 0.4303 and 0.7142 at `h/R = 0.1` and 0.2 on the
//!    coarse sc_simple; LINEAR is kept so both codes have densify's
//!    penalty.)
//! 5. `*BOUNDARY`: the symmetry groups' normal DOF. One `*STEP, NLGEOM`
//!    with `*STATIC` over the step time `t ∈ [0, 1]`, `h/R = t × h_end/R`:
//!    the plates move (the default ramp) by their plane's offset change
//!    from `h/R = 0` to the final `h/R` (the same linear motion as
//!    [`UnitCell::offsets`]). The increments are CalculiX's automatic
//!    ones, from the model's `solver.initial_step` to at least `min_step`
//!    and at most `max_step` (all over `h_end/R`), the initial and the
//!    largest capped at [`MAX_INCREMENT`], with at most [`MAX_INCREMENTS`]
//!    increments. The cap is CalculiX's need, not densify's: its force at a
//!    given `h/R` depends on the increment size; on the coarse mesh of
//!    sc_simple at
//!    `h/R ≈ 0.09` 0.366 with `Δ(h/R) = 0.025` (densify's `max_step`),
//!    0.388 with 0.004, `F/(K2R²)`; at `h/R = 0.1` and 0.2, 0.430 and 0.714
//!    with 0.004, 0.433 and 0.713 with 0.002.
//! 6. Output: `*NODE FILE` (U, RF) and `*EL FILE` (S, PEEQ) every increment
//!    to the results file (CalculiX `.frd`, ABAQUS `.fil`), and per plane
//!    `*NODE PRINT, NSET=<PLANE>_NODES, TOTALS=YES` (U, RF) to the `.dat`:
//!    after the 8 nodes' lines, `total force (fx,fy,fz) for set …` is the
//!    plane's reaction. For an ABAQUS `.odb` instead, replace them by
//!    `*OUTPUT, FIELD` with `*NODE OUTPUT` (U, RF) and `*ELEMENT OUTPUT`
//!    (S, PEEQ), and `*OUTPUT, HISTORY` with
//!    `*NODE OUTPUT, NSET=<PLANE>_NODES` (RF); the file carries these as
//!    comments.
//!
//! The whole-contact force is the reaction of the force plane over its
//! `share` (¼ for an axis plane of the eighth sphere), `F = 4 |RF|`,
//! compared as `F/(K2 R²)` against `h/R = 2u/R`, `u` the plane's
//! displacement (as in densify's `curve.csv`).
//!
//! Cells: the lattice cells (simple, sc-die, sc-hydro, bcc-hydro) are
//! written; a random-planes cell is refused ([`ExportError::Unsupported`]):
//! its free sphere has rigid-body modes that densify removes with a pinned
//! node and an unknown translation ([`crate::free_sphere`]), which a plain
//! input file cannot express.
//!
//! Units are the project's: mm, N, MPa. Numbering: mesh node `i` is
//! `i + 1`, element `e` is `e + 1`; plane `k`'s nodes are
//! `nodes + 8k + 1 ..= nodes + 8k + 8` and its plate is element
//! `elements + k + 1`.

use crate::unit_cell::{CellKind, UnitCell};
use densify_law::Hardening;
use densify_mesh::inp::number;
use nalgebra::Vector3;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The `INC` of the `*STEP`: more increments than any model takes.
pub const MAX_INCREMENTS: usize = 10_000;

/// The largest increment of `h/R` written to `*STATIC` (module docs,
/// step 5).
pub const MAX_INCREMENT: f64 = 0.004;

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
    #[error("{}: cell = {cell}: cannot be exported: {reason}", path.display())]
    Unsupported {
        path: PathBuf,
        cell: String,
        reason: String,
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
pub fn plane_name(cell: &UnitCell, k: usize) -> String {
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

/// Two unit vectors `t1, t2` with `t1 × t2 = n` (`n` a unit vector).
fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = a.cross(n).normalize();
    let t2 = n.cross(&t1);
    (t1, t2)
}

/// The 8 nodes of the plate of a plane with unit normal `n` whose point
/// nearest the centre is `c` (step 2): a square of half side `half`,
/// `thickness` behind the plane, in C3D8 order. Nodes 1–4 lie on the
/// plane, counter-clockwise seen from behind it (from `+n`), so the
/// element's volume is positive and its face `S1` (nodes 1–4) faces the
/// sphere.
pub fn plate_nodes(
    c: &Vector3<f64>,
    n: &Vector3<f64>,
    half: f64,
    thickness: f64,
) -> [Vector3<f64>; 8] {
    let (t1, t2) = tangents(n);
    let square = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    std::array::from_fn(|j| {
        let (a, b) = square[j % 4];
        let behind = if j < 4 { 0.0 } else { thickness };
        c + t1 * (a * half) + t2 * (b * half) + n * behind
    })
}

/// A data line of numbers, each by [`number`].
fn numbers(values: &[f64]) -> String {
    values
        .iter()
        .map(|&v| number(v))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Steps 1–6 of the module docs into `w`.
pub fn write_model(w: &mut impl Write, cell: &UnitCell) -> Result<(), ExportError> {
    supported(cell)?;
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

/// Whether the cell can be written (module docs, "Cells").
fn supported(cell: &UnitCell) -> Result<(), ExportError> {
    if cell.cell == CellKind::RandomPlanes {
        return Err(ExportError::Unsupported {
            path: cell.path.clone(),
            cell: cell.cell.name().to_string(),
            reason: "a free sphere's rigid-body modes are removed by densify's pinned node \
                     and unknown translation (crates/fem/src/free_sphere.rs), which an input \
                     file cannot express"
                .to_string(),
        });
    }
    Ok(())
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
        "densify unit cell {}, material {}, R = {r} mm, h/R 0 -> {}; units mm, N, MPa",
        cell.cell.name(),
        m.name,
        cell.x_end
    )?;
    writeln!(w, "** Model: {}", cell.path.display())?;
    writeln!(w, "** Step 1: mesh ({})", cell.mesh_path.display())?;
    densify_mesh::inp::write_inp_mesh(w, &cell.mesh).map_err(Failure::Mesh)?;
    // Step 2.
    let (nn, ne) = (cell.mesh.nodes.len(), cell.mesh.tets.len());
    let offsets0 = cell.offsets(0.0);
    let offsets1 = cell.offsets(cell.x_end);
    writeln!(
        w,
        "** Step 2: rigid planes, each a C3D8 plate whose nodes all move with the plane"
    )?;
    for (k, n) in cell.normals.iter().enumerate() {
        let name = plane_name(cell, k);
        let nodes = plate_nodes(&(n * offsets0[k]), n, 1.5 * r, 0.2 * r);
        let base = nn + 8 * k + 1;
        writeln!(w, "*NODE, NSET={name}_NODES")?;
        for (j, p) in nodes.iter().enumerate() {
            writeln!(w, "{}, {}", base + j, numbers(&[p.x, p.y, p.z]))?;
        }
        writeln!(w, "*ELEMENT, TYPE=C3D8, ELSET={name}_PLATE")?;
        let ids: Vec<String> = (base..base + 8).map(|i| i.to_string()).collect();
        writeln!(w, "{}, {}", ne + k + 1, ids.join(", "))?;
        writeln!(w, "*SURFACE, NAME={name}_SURF, TYPE=ELEMENT")?;
        writeln!(w, "{name}_PLATE, S1")?;
        writeln!(w, "*SOLID SECTION, ELSET={name}_PLATE, MATERIAL=PLATE")?;
    }
    writeln!(w, "*MATERIAL, NAME=PLATE")?;
    writeln!(w, "*ELASTIC")?;
    writeln!(w, "{}", numbers(&[m.elastic.young, m.elastic.poisson]))?;
    // Step 3.
    writeln!(
        w,
        "** Step 3: material {} ({})",
        m.name,
        cell.material_path.display()
    )?;
    writeln!(w, "*MATERIAL, NAME=MAT")?;
    writeln!(w, "*ELASTIC")?;
    writeln!(w, "{}", numbers(&[m.elastic.young, m.elastic.poisson]))?;
    writeln!(w, "*PLASTIC")?;
    for e in plastic_strains(cell) {
        writeln!(w, "{}", numbers(&[m.flow_stress(e), e]))?;
    }
    writeln!(w, "*SOLID SECTION, ELSET=EALL, MATERIAL=MAT")?;
    // Step 4.
    let slope = cell.penalty * m.elastic.young / r;
    writeln!(
        w,
        "** Step 4: frictionless (no *FRICTION) penalty contact, slope penalty x E / R = {slope} N/mm^3"
    )?;
    writeln!(w, "*SURFACE INTERACTION, NAME=FRICTIONLESS")?;
    writeln!(w, "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR")?;
    writeln!(w, "{}", number(slope))?;
    for k in 0..cell.planes.len() {
        writeln!(
            w,
            "*CONTACT PAIR, INTERACTION=FRICTIONLESS, TYPE=SURFACE TO SURFACE"
        )?;
        writeln!(w, "{}, {}_SURF", cell.contact_surface, plane_name(cell, k))?;
    }
    // Step 5.
    writeln!(
        w,
        "** Step 5: symmetry planes; step time 0 -> 1 is h/R 0 -> {}",
        cell.x_end
    )?;
    if !cell.symmetry.is_empty() {
        writeln!(w, "*BOUNDARY")?;
        for (group, axis) in &cell.symmetry {
            writeln!(w, "{group}, {0}, {0}, 0", axis + 1)?;
        }
    }
    let s = &cell.solver;
    let per_x = 1.0 / cell.x_end;
    writeln!(w, "*STEP, NLGEOM, INC={MAX_INCREMENTS}")?;
    writeln!(w, "*STATIC")?;
    writeln!(
        w,
        "{}",
        numbers(&[
            (s.initial_step.min(MAX_INCREMENT) * per_x).min(1.0),
            1.0,
            s.min_step * per_x,
            (s.max_step.min(MAX_INCREMENT) * per_x).min(1.0)
        ])
    )?;
    writeln!(w, "*BOUNDARY")?;
    for (k, n) in cell.normals.iter().enumerate() {
        let d = n * (offsets1[k] - offsets0[k]);
        for i in 0..3 {
            writeln!(
                w,
                "{}_NODES, {}, {}, {}",
                plane_name(cell, k),
                i + 1,
                i + 1,
                number(d[i])
            )?;
        }
    }
    // Step 6.
    writeln!(
        w,
        "** Step 6: output (CalculiX .frd / ABAQUS .fil, and .dat)"
    )?;
    writeln!(w, "*NODE FILE")?;
    writeln!(w, "U, RF")?;
    writeln!(w, "*EL FILE")?;
    writeln!(w, "S, PEEQ")?;
    for k in 0..cell.planes.len() {
        writeln!(
            w,
            "*NODE PRINT, NSET={}_NODES, TOTALS=YES",
            plane_name(cell, k)
        )?;
        writeln!(w, "U, RF")?;
    }
    writeln!(
        w,
        "** For an ABAQUS .odb instead of the three blocks above:"
    )?;
    writeln!(w, "** *OUTPUT, FIELD")?;
    writeln!(w, "** *NODE OUTPUT")?;
    writeln!(w, "** U, RF")?;
    writeln!(w, "** *ELEMENT OUTPUT")?;
    writeln!(w, "** S, PEEQ")?;
    writeln!(w, "** *OUTPUT, HISTORY")?;
    for k in 0..cell.planes.len() {
        writeln!(w, "** *NODE OUTPUT, NSET={}_NODES", plane_name(cell, k))?;
        writeln!(w, "** RF")?;
    }
    writeln!(w, "*END STEP")?;
    Ok(())
}

/// [`write_model`] to the file `path`, creating its folder.
pub fn write_inp(path: &Path, cell: &UnitCell) -> Result<(), ExportError> {
    let io = |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    };
    supported(cell)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| ExportError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let file = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::new(file);
    match write_model(&mut w, cell) {
        Err(ExportError::Io { source, .. }) => return Err(io(source)),
        other => other?,
    }
    w.flush().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn normals() -> Vec<Vector3<f64>> {
        vec![
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            -Vector3::x(),
            Vector3::new(1.0, 1.0, 1.0).normalize(),
            Vector3::new(0.3, -0.8, 0.2).normalize(),
        ]
    }

    #[test]
    fn tangents_are_orthonormal_and_right_handed_with_the_normal() {
        for n in normals() {
            let (t1, t2) = tangents(&n);
            assert!((t1.norm() - 1.0).abs() < 1e-15 && (t2.norm() - 1.0).abs() < 1e-15);
            assert!(t1.dot(&n).abs() < 1e-15 && t2.dot(&n).abs() < 1e-15);
            assert!((t1.cross(&t2) - n).norm() < 1e-15, "{n:?}");
        }
    }

    #[test]
    fn plate_is_a_positive_brick_behind_its_plane() {
        for n in normals() {
            let c = n * 4.0;
            let p = plate_nodes(&c, &n, 7.5, 1.0);
            // The C3D8 Jacobian at node 1 (edges to nodes 2, 4 and 5) is
            // positive, so the brick is not inside out.
            let jac = (p[1] - p[0]).cross(&(p[3] - p[0])).dot(&(p[4] - p[0]));
            assert!((jac - 15.0 * 15.0 * 1.0).abs() < 1e-9, "{n:?}: {jac}");
            for (j, q) in p.iter().enumerate() {
                let behind = if j < 4 { 0.0 } else { 1.0 };
                assert!((q.dot(&n) - 4.0 - behind).abs() < 1e-12, "{n:?} node {j}");
                // Each top node is straight behind its face node.
                if j >= 4 {
                    assert!((q - p[j - 4] - n).norm() < 1e-12);
                }
            }
            let centre = p[..4].iter().sum::<Vector3<f64>>() / 4.0;
            assert!((centre - c).norm() < 1e-12, "{n:?}");
            assert!(((p[2] - p[0]).norm() - 15.0 * 2f64.sqrt()).abs() < 1e-12);
        }
    }
}
