//! End-to-end tests of `densify fem export-inp` (built as a test of the cli
//! crate, which owns the binary; see crates/cli/Cargo.toml).

mod common;

use common::{densify, stderr};

#[test]
fn export_inp_creates_the_output_folder() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("not").join("yet").join("sc_simple.inp");
    let o = densify(&[
        "fem",
        "export-inp",
        "fem_models/sc_simple.toml",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("*HEADING\n"), "{}", &text[..80]);
    assert!(text.trim_end().ends_with("*END STEP"));
}

#[test]
fn export_inp_of_a_random_planes_cell_is_an_input_error() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("random.inp");
    let o = densify(&[
        "fem",
        "export-inp",
        "fem_models/random_planes.toml",
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("random_planes.toml") && err.contains("cell = random-planes"),
        "{err}"
    );
    assert!(!err.contains("panicked") && !out.exists(), "{err}");
}
