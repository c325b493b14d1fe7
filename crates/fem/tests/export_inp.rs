//! `export::write_inp` of the SC die model: the sections of an ABAQUS /
//! CalculiX model are present (and the keywords CalculiX 2.20 refuses are
//! not), every number field fits CalculiX's 20 characters, every node
//! coordinate reads back within 1e-12 relative, node and element counts
//! match the mesh plus the plates, the plates lie on their planes, the
//! `*PLASTIC` table is the material's flow curve at its points, the
//! contact slope is densify's penalty, and (when python with meshio is
//! available) meshio reads the file with the same C3D10 connectivity.
//! A random-planes cell is refused before any file is written. That
//! CalculiX runs the file and finds densify's force is
//! `tests/calculix.rs`.

use densify_fem::export::{plane_name, write_inp, ExportError, MAX_INCREMENT};
use densify_fem::unit_cell::UnitCell;
use densify_mesh::inp::{number, FIELD_WIDTH};
use std::path::Path;
use std::process::Command;

/// Data lines of every keyword block, in order: (keyword line, lines).
fn blocks(text: &str) -> Vec<(String, Vec<String>)> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for line in text.lines() {
        if line.starts_with("**") {
            continue;
        }
        if line.starts_with('*') {
            out.push((line.to_uppercase(), Vec::new()));
        } else if let Some(b) = out.last_mut() {
            b.1.push(line.to_string());
        }
    }
    out
}

/// The numbers of a data line.
fn values(line: &str) -> Vec<f64> {
    line.split(',').map(|s| s.trim().parse().unwrap()).collect()
}

fn model(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fem_models")
        .join(name)
}

#[test]
fn exported_die_model_has_mesh_planes_material_contact_and_step() {
    let cell = UnitCell::read(&model("sc_die.toml"), None, None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sc_die.inp");
    write_inp(&path, &cell).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let b = blocks(&text);
    let count = |kw: &str| b.iter().filter(|(k, _)| k.starts_with(kw)).count();
    for kw in [
        "*HEADING",
        "*NODE,",
        "*ELEMENT, TYPE=C3D10",
        "*ELEMENT, TYPE=C3D8",
        "*MATERIAL",
        "*ELASTIC",
        "*PLASTIC",
        "*SOLID SECTION",
        "*SURFACE INTERACTION",
        "*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR",
        "*CONTACT PAIR",
        "*BOUNDARY",
        "*STEP, NLGEOM",
        "*STATIC",
        "*NODE FILE",
        "*EL FILE",
        "*NODE PRINT",
        "*END STEP",
    ] {
        assert!(count(kw) > 0, "{kw} missing");
    }
    // CalculiX 2.20 refuses a zero friction coefficient and does not know
    // *OUTPUT (ABAQUS's .odb requests are comments).
    for kw in [
        "*FRICTION",
        "*OUTPUT",
        "*NODE OUTPUT",
        "*RIGID BODY",
        "*ELEMENT, TYPE=S4R",
    ] {
        assert_eq!(count(kw), 0, "{kw} written");
    }
    assert!(text.contains("** *OUTPUT, FIELD"), "ABAQUS comment missing");
    // Every number field within CalculiX's 20 characters.
    for (k, lines) in &b {
        for line in lines.iter().filter(|_| !k.starts_with("*HEADING")) {
            for field in line.split(',') {
                assert!(field.trim().len() <= FIELD_WIDTH, "{k}: {line}");
            }
        }
    }
    let planes = cell.planes.len();
    assert_eq!(count("*CONTACT PAIR"), planes);
    assert_eq!(count("*NODE PRINT"), planes);
    let lines = |kw: &str| -> usize {
        b.iter()
            .filter(|(k, _)| k.starts_with(kw))
            .map(|(_, l)| l.len())
            .sum()
    };
    assert_eq!(lines("*NODE,"), cell.mesh.nodes.len() + 8 * planes);
    assert_eq!(lines("*ELEMENT, TYPE=C3D10"), cell.mesh.tets.len());
    assert_eq!(lines("*ELEMENT, TYPE=C3D8"), planes);
    // Every mesh node reads back to its coordinates within 1e-12 relative.
    let nall = &b.iter().find(|(k, _)| k == "*NODE, NSET=NALL").unwrap().1;
    assert_eq!(nall.len(), cell.mesh.nodes.len());
    for (i, (line, x)) in nall.iter().zip(&cell.mesh.nodes).enumerate() {
        let v = values(line);
        assert_eq!(v[0], (i + 1) as f64, "{line}");
        for c in 0..3 {
            assert!(
                (v[1 + c] - x[c]).abs() <= 1e-12 * x[c].abs(),
                "node {}: {} written as {line}",
                i + 1,
                x[c]
            );
        }
    }
    // Each plate: nodes 1-4 on its plane at h/R = 0, nodes 5-8 0.2R behind,
    // the square centred on the plane's point nearest the centre.
    let offsets = cell.offsets(0.0);
    for (k, n) in cell.normals.iter().enumerate() {
        let key = format!("*NODE, NSET={}_NODES", plane_name(&cell, k));
        let plate = &b.iter().find(|(kw, _)| *kw == key).unwrap().1;
        assert_eq!(plate.len(), 8);
        let mut centre = [0.0; 3];
        for (j, line) in plate.iter().enumerate() {
            let v = values(line);
            let along = n.x * v[1] + n.y * v[2] + n.z * v[3];
            let want = offsets[k] + if j < 4 { 0.0 } else { 0.2 * cell.radius };
            assert!((along - want).abs() < 1e-12 * cell.radius, "{key}: {line}");
            for c in 0..3 {
                centre[c] += v[1 + c] / 8.0;
            }
        }
        let foot = n * (offsets[k] + 0.1 * cell.radius);
        for c in 0..3 {
            assert!((centre[c] - foot[c]).abs() < 1e-12 * cell.radius, "{key}");
        }
    }
    // Connectivity of the first element as the mesh has it (1-based).
    let first = &b
        .iter()
        .find(|(k, _)| k.starts_with("*ELEMENT, TYPE=C3D10"))
        .unwrap()
        .1[0];
    let ids: Vec<usize> = first
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    assert_eq!(ids[0], 1);
    let want: Vec<usize> = cell.mesh.tets[0].iter().map(|n| n + 1).collect();
    assert_eq!(&ids[1..], want.as_slice());
    // *PLASTIC: (σ, εp) on the material's curve, εp from 0, σ rising.
    let table: Vec<(f64, f64)> = b
        .iter()
        .find(|(k, _)| k.starts_with("*PLASTIC"))
        .unwrap()
        .1
        .iter()
        .map(|l| {
            let v = values(l);
            (v[0], v[1])
        })
        .collect();
    assert!(table.len() >= 20);
    assert_eq!(table[0].1, 0.0);
    for w in table.windows(2) {
        assert!(w[1].1 > w[0].1 && w[1].0 >= w[0].0, "{w:?}");
    }
    for &(sigma, eps) in &table {
        let want = cell.material.flow_stress(eps);
        assert!(
            (sigma - want).abs() <= 1e-12 * want,
            "εp {eps}: {sigma} vs {want}"
        );
    }
    // Contact: the slope of densify's penalty, ε = penalty × E / R.
    let slope = &b
        .iter()
        .find(|(k, _)| k.starts_with("*SURFACE BEHAVIOR"))
        .unwrap()
        .1;
    let eps = cell.penalty * cell.material.elastic.young / cell.radius;
    assert_eq!(values(&slope[0]), vec![eps]);
    // *STATIC: the model's increments over h_end/R, capped at MAX_INCREMENT.
    let stat = &b.iter().find(|(k, _)| k.starts_with("*STATIC")).unwrap().1;
    let s = &cell.solver;
    let want = [
        s.initial_step.min(MAX_INCREMENT) / cell.x_end,
        1.0,
        s.min_step / cell.x_end,
        s.max_step.min(MAX_INCREMENT) / cell.x_end,
    ];
    for (got, want) in values(&stat[0]).iter().zip(want) {
        assert!((got - want).abs() <= 1e-13 * want, "*STATIC {stat:?}");
    }
    // Symmetry: one *BOUNDARY line per symmetry group with its axis.
    for (group, axis) in &cell.symmetry {
        let line = format!("{group}, {0}, {0}, 0", axis + 1);
        assert!(text.contains(&line), "{line}");
    }
    // The z plate moves by -h_end R / 2 along z; the fixed x and y plates stay.
    let dz = -0.5 * cell.x_end * cell.radius;
    assert!(
        text.contains(&format!("PLANE2_Z_NODES, 3, 3, {}", number(dz))),
        "z motion"
    );
    assert!(text.contains("PLANE0_X_NODES, 1, 1, 0e0"));
    meshio_reads(&path, planes, cell.mesh.tets.len());
}

#[test]
fn random_planes_cell_is_refused_before_writing() {
    let cell = UnitCell::read(&model("random_planes.toml"), None, None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub").join("random.inp");
    let Err(e) = write_inp(&path, &cell) else {
        panic!("a random-planes cell was exported");
    };
    assert!(matches!(e, ExportError::Unsupported { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("random_planes.toml") && msg.contains("random-planes"),
        "{msg}"
    );
    assert!(!path.exists() && !path.parent().unwrap().exists());
}

/// meshio (python) reads the file: tetra10 and hexahedron (plate) counts.
/// (meshio keeps only the last `*NODE` block, so its point count is not
/// checked.)
fn meshio_reads(path: &Path, planes: usize, tets: usize) {
    let script = "import sys, meshio\n\
        m = meshio.read(sys.argv[1], file_format='abaqus')\n\
        t = sum(len(c.data) for c in m.cells if c.type == 'tetra10')\n\
        q = sum(len(c.data) for c in m.cells if c.type == 'hexahedron')\n\
        print(q, t)\n";
    let out = ["python3", "python"].iter().find_map(|py| {
        Command::new(py)
            .args(["-c", "import meshio"])
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|_| Command::new(py).args(["-c", script]).arg(path).output())
    });
    let Some(out) = out else {
        densify_mesh::tools::not_run(
            "meshio reading of the exported .inp",
            "no python with meshio",
        );
        return;
    };
    let out = out.unwrap();
    assert!(
        out.status.success(),
        "meshio failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8_lossy(&out.stdout);
    let v: Vec<usize> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
    println!("meshio: {} hexahedron, {} tetra10", v[0], v[1]);
    assert_eq!(v, vec![planes, tets]);
}
