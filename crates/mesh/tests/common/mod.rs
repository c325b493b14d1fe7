//! Helpers shared by the integration tests: optional external tools that
//! are reported (never silently skipped) when absent, and fail the test
//! under `DENSIFY_REQUIRE_TOOLS=1` (`densify_mesh::tools`).

#![allow(dead_code)] // each test binary uses a subset

use densify_mesh::gmsh::Gmsh;
use densify_mesh::tools::not_run;
use std::process::Command;

/// The located gmsh, or `None` after printing why the caller is skipped.
pub fn gmsh_or_notice(test: &str) -> Option<Gmsh> {
    match Gmsh::locate() {
        Ok(g) => Some(g),
        Err(e) => {
            not_run(test, &e.to_string());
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
        not_run(
            test,
            "python3 with meshio is not available (pip install meshio)",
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
