//! Helpers shared by the integration tests: optional external tools that
//! are reported (never silently skipped) when absent.

#![allow(dead_code)] // each test binary uses a subset

use densify_mesh::gmsh::Gmsh;
use std::process::Command;

/// The located gmsh, or `None` after printing why the caller is skipped.
pub fn gmsh_or_notice(test: &str) -> Option<Gmsh> {
    match Gmsh::locate() {
        Ok(g) => Some(g),
        Err(e) => {
            println!("NOTICE: {test} NOT RUN: {e}");
            None
        }
    }
}

/// Whether `python3` can import meshio; prints a notice when not.
pub fn meshio_or_notice(test: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        println!(
            "NOTICE: {test} NOT RUN: python3 with meshio is not available (pip install meshio)"
        );
    }
    ok
}

/// Run a python script (with arguments) and return its stdout.
pub fn python(script: &str, args: &[&str]) -> String {
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}
