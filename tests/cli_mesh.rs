//! End-to-end tests of `densify mesh` (built as a test of the cli crate,
//! which owns the binary; see crates/cli/Cargo.toml).

use std::path::Path;
mod common;

use common::densify_env as densify;
use std::process::Output;

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn committed(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fem_models/meshes")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn missing_gmsh_is_a_clear_input_error() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("m.msh");
    let o = densify(
        &["mesh", "eighth-sphere", "-o", out.to_str().unwrap()],
        &[("DENSIFY_GMSH", "/nonexistent/gmsh")],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("error: gmsh not found") && err.contains("/nonexistent/gmsh"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn generate_then_info_on_a_machine_with_gmsh() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("m.msh");
    let o = densify(
        &[
            "mesh",
            "eighth-sphere",
            "--level",
            "coarse",
            "-o",
            out.to_str().unwrap(),
        ],
        &[],
    );
    let (stdout, err) = text(&o);
    if o.status.code() == Some(2) && err.contains("gmsh not found") {
        densify_mesh::tools::not_run("generate_then_info_on_a_machine_with_gmsh", &err);
        return;
    }
    assert!(o.status.success(), "{err}");
    assert!(
        stdout.contains("group sym_x") && stdout.contains("0 inverted"),
        "{stdout}"
    );
    let o = densify(&["mesh", "info", out.to_str().unwrap()], &[]);
    let (stdout, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        stdout.contains("as eighth_sphere of R = 5.000000"),
        "{stdout}"
    );
}

#[test]
fn info_reports_the_volume_error_of_a_committed_mesh() {
    let o = densify(&["mesh", "info", &committed("sphere_default.msh")], &[]);
    let (stdout, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        stdout.contains("as sphere of R = 5.000000: relative error volume"),
        "{stdout}"
    );
}

#[test]
fn malformed_msh_is_an_input_error_with_its_line() {
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("bad.msh");
    std::fs::write(
        &bad,
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 2 1 2\n",
    )
    .unwrap();
    let o = densify(&["mesh", "info", bad.to_str().unwrap()], &[]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad.msh: line") && err.contains("numEntityBlocks"),
        "{err}"
    );
}

#[test]
fn convert_writes_inp_and_vtu_and_refuses_other_extensions() {
    let d = tempfile::tempdir().unwrap();
    let src = committed("eighth_sphere_default.msh");
    for ext in ["inp", "vtu"] {
        // The output's folder does not exist yet: the command creates it.
        let out = d.path().join(format!("new/{ext}/m.{ext}"));
        let o = densify(&["mesh", "convert", &src, out.to_str().unwrap()], &[]);
        assert!(o.status.success(), "{}", text(&o).1);
        assert!(std::fs::metadata(&out).unwrap().len() > 10_000);
    }
    let o = densify(
        &[
            "mesh",
            "convert",
            &src,
            d.path().join("m.stl").to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("`stl` is not vtu or inp"));
}

#[test]
fn refine_splits_every_element_and_keeps_the_sphere() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("not/yet/r.msh");
    let src = committed("eighth_sphere_coarse.msh");
    let o = densify(&["mesh", "refine", &src, "-o", out.to_str().unwrap()], &[]);
    let (stdout, err) = text(&o);
    assert!(o.status.success(), "{err}");
    // 414 TET10 in the committed coarse mesh (its manifest entry).
    assert!(stdout.contains("3312 TET10"), "{stdout}");
    assert!(
        stdout.contains("surface on the sphere of R = 5.000000"),
        "{stdout}"
    );
    let o = densify(&["mesh", "info", out.to_str().unwrap()], &[]);
    let (info, err) = text(&o);
    assert!(o.status.success(), "{err}");
    let volume_error: f64 = info
        .split("relative error volume ")
        .nth(1)
        .and_then(|s| s.split(',').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("{info}"));
    // The coarse mesh's own error is -1.39e-5; snapped, the refined one's is -8.7e-7.
    assert!(volume_error.abs() < 2e-6, "{info}");
    let o = densify(&["mesh", "refine", "nowhere.msh", "-o", "x.msh"], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("nowhere.msh"), "{}", text(&o).1);
    let o = densify(
        &["mesh", "refine", &src, "-o", "x.msh", "--times", "0"],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("--times = 0"), "{}", text(&o).1);
}
