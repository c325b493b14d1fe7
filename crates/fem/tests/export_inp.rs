//! `export::write_inp` of the SC die model: the sections of an ABAQUS /
//! CalculiX model are present, node and element counts match the mesh plus
//! the rigid planes, the `*PLASTIC` table is the material's flow curve at its
//! points, and (when python with meshio is available) meshio reads the file
//! with the same C3D10 connectivity.

use densify_fem::export::write_inp;
use densify_fem::unit_cell::UnitCell;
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

#[test]
fn exported_die_model_has_mesh_planes_material_contact_and_step() {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models/sc_die.toml");
    let cell = UnitCell::read(&model, None, None).unwrap();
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
        "*ELEMENT, TYPE=S4R",
        "*RIGID BODY",
        "*MATERIAL",
        "*ELASTIC",
        "*PLASTIC",
        "*SOLID SECTION",
        "*SURFACE INTERACTION",
        "*FRICTION",
        "*CONTACT PAIR",
        "*BOUNDARY",
        "*STEP, NLGEOM",
        "*STATIC",
        "*END STEP",
    ] {
        assert!(count(kw) > 0, "{kw} missing");
    }
    let planes = cell.planes.len();
    assert_eq!(count("*RIGID BODY"), planes);
    assert_eq!(count("*CONTACT PAIR"), planes);
    let lines = |kw: &str| -> usize {
        b.iter()
            .filter(|(k, _)| k.starts_with(kw))
            .map(|(_, l)| l.len())
            .sum()
    };
    assert_eq!(lines("*NODE,"), cell.mesh.nodes.len() + 5 * planes);
    assert_eq!(lines("*ELEMENT, TYPE=C3D10"), cell.mesh.tets.len());
    assert_eq!(lines("*ELEMENT, TYPE=S4R"), planes);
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
            let v: Vec<f64> = l.split(',').map(|s| s.trim().parse().unwrap()).collect();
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
    // Symmetry: one *BOUNDARY line per symmetry group with its axis.
    for (group, axis) in &cell.symmetry {
        let line = format!("{group}, {0}, {0}, 0.0", axis + 1);
        assert!(text.contains(&line), "{line}");
    }
    // The z plane moves by -h_end R / 2 along z; the fixed x and y planes stay.
    let dz = -0.5 * cell.x_end * cell.radius;
    assert!(
        text.contains(&format!("PLANE2_Z_REF, 3, 3, {dz:.16e}")),
        "z motion"
    );
    assert!(text.contains(&format!("PLANE0_X_REF, 1, 1, {:.16e}", 0.0)));
    meshio_reads(&path, planes, cell.mesh.tets.len());
}

/// meshio (python) reads the file: tetra10 and quad (plane) counts. (meshio
/// keeps only the last `*NODE` block, so its point count is not checked.)
fn meshio_reads(path: &Path, planes: usize, tets: usize) {
    let script = "import sys, meshio\n\
        m = meshio.read(sys.argv[1], file_format='abaqus')\n\
        t = sum(len(c.data) for c in m.cells if c.type == 'tetra10')\n\
        q = sum(len(c.data) for c in m.cells if c.type == 'quad')\n\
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
    println!("meshio: {} quad, {} tetra10", v[0], v[1]);
    assert_eq!(v, vec![planes, tets]);
}
