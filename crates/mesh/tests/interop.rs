//! Our VTU and INP files read back by python meshio (an independent reader):
//! same points, cells and data. Prints a NOTICE when meshio is absent.

mod common;

use common::{meshio_or_notice, python};
use densify_mesh::models::committed_mesh;
use densify_mesh::vtu::{write_pvd, write_vtu, DataArray};
use densify_mesh::{inp, read_msh, Level, Mesh, Model};
use serde_json::Value;

fn mesh() -> Mesh {
    read_msh(committed_mesh(Model::EighthSphere, Level::Default).unwrap()).unwrap()
}

/// meshio's view of a file as JSON: points, the tetra10 block, data arrays
/// and set names.
const DUMP: &str = r#"
import sys, json, meshio
m = meshio.read(sys.argv[1])
tets = [c.data.tolist() for c in m.cells if c.type == "tetra10"]
out = {"points": m.points.tolist(), "tetra10": tets[0] if tets else [],
       "point_data": {k: v.tolist() for k, v in m.point_data.items()},
       "cell_data": {k: v[0].tolist() for k, v in m.cell_data.items()},
       "point_sets": sorted(m.point_sets), "cell_sets": sorted(m.cell_sets)}
print(json.dumps(out))
"#;

fn meshio_dump(path: &std::path::Path) -> Value {
    serde_json::from_str(
        python(DUMP, &[path.to_str().unwrap()])
            .lines()
            .last()
            .unwrap(),
    )
    .unwrap()
}

fn as_f64s(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(as_f64s).collect(),
        v => vec![v.as_f64().unwrap()],
    }
}

fn cells_of(m: &Mesh) -> Vec<f64> {
    m.tets.iter().flatten().map(|&n| n as f64).collect()
}

#[test]
fn meshio_reads_our_vtu_with_the_same_points_cells_and_data() {
    if !meshio_or_notice("meshio_reads_our_vtu_with_the_same_points_cells_and_data") {
        return;
    }
    let m = mesh();
    let u: Vec<[f64; 3]> = m
        .nodes
        .iter()
        .map(|x| [0.01 * x[1], -0.02 * x[0], 0.003 * x[2]])
        .collect();
    let eps: Vec<f64> = m.nodes.iter().map(|x| x[0] * x[2]).collect();
    let mises: Vec<f64> = (0..m.tets.len()).map(|e| e as f64 * 0.5).collect();
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("m.vtu");
    let point_data = [
        DataArray::vector("displacement", &u),
        DataArray::scalar("eps_p", &eps),
    ];
    write_vtu(
        &path,
        &m,
        &point_data,
        &[DataArray::scalar("mises", &mises)],
    )
    .unwrap();
    let j = meshio_dump(&path);
    assert_eq!(as_f64s(&j["points"]), m.nodes.as_flattened());
    assert_eq!(as_f64s(&j["tetra10"]), cells_of(&m));
    assert_eq!(as_f64s(&j["point_data"]["displacement"]), u.as_flattened());
    assert_eq!(as_f64s(&j["point_data"]["eps_p"]), eps);
    assert_eq!(as_f64s(&j["cell_data"]["mises"]), mises);
    write_pvd(d.path().join("s.pvd"), &[(0.0, path)]).unwrap();
}

#[test]
fn meshio_reads_our_inp_with_the_same_points_cells_and_sets() {
    if !meshio_or_notice("meshio_reads_our_inp_with_the_same_points_cells_and_sets") {
        return;
    }
    let m = mesh();
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("m.inp");
    inp::write_inp(&path, &m).unwrap();
    let j = meshio_dump(&path);
    let worst = as_f64s(&j["points"])
        .iter()
        .zip(m.nodes.as_flattened())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-14, "{worst}");
    assert_eq!(as_f64s(&j["tetra10"]), cells_of(&m));
    let names = |k: &str| {
        j[k].as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_lowercase())
            .collect::<Vec<_>>()
    };
    for g in ["sym_x", "sym_y", "sym_z", "surface"] {
        assert!(
            names("point_sets").contains(&g.to_string()),
            "{g} in {:?}",
            names("point_sets")
        );
    }
    assert!(
        names("cell_sets").contains(&"volume".to_string()),
        "{:?}",
        names("cell_sets")
    );
}

#[test]
fn meshio_reads_our_msh22_with_the_same_points_and_cells() {
    if !meshio_or_notice("meshio_reads_our_msh22_with_the_same_points_and_cells") {
        return;
    }
    // A refined mesh: the file densify writes for `densify mesh refine`.
    let m = densify_mesh::refine::refine(&mesh()).unwrap();
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("m.msh");
    densify_mesh::msh::write_msh22(&path, &m).unwrap();
    let j = meshio_dump(&path);
    assert_eq!(as_f64s(&j["points"]), m.nodes.as_flattened());
    // meshio converts gmsh's TET10 order to VTK's, which is ours.
    assert_eq!(as_f64s(&j["tetra10"]), cells_of(&m));
}
