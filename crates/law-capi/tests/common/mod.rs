//! What the C ABI tests share: where the static library is, and running a
//! tool that may be missing (docs/design.md §9: a notice, or a failure
//! under DENSIFY_REQUIRE_TOOLS=1).

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The target profile directory of this test binary (`target/<profile>`),
/// where cargo puts `libdensify_law_capi.a`.
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary has a path");
    // target/<profile>/deps/<test>-<hash>
    exe.parent()
        .and_then(Path::parent)
        .expect("the test binary lives in target/<profile>/deps")
        .to_path_buf()
}

/// The static library the tests link against: the newest
/// `libdensify_law_capi*.a` in `target/<profile>` or its `deps/` (cargo
/// builds this crate's staticlib target with the test, in `deps/` under a
/// hashed name; `cargo build` uplifts it to the profile directory). A
/// failure if there is none.
pub fn static_lib() -> PathBuf {
    let dir = profile_dir();
    let mut found: Vec<(std::time::SystemTime, PathBuf)> = Vec::new();
    for d in [dir.clone(), dir.join("deps")] {
        for entry in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with("libdensify_law_capi") && name.ends_with(".a") {
                let time = entry.metadata().and_then(|m| m.modified()).ok();
                found.extend(time.map(|t| (t, entry.path())));
            }
        }
    }
    found.sort();
    found
        .pop()
        .unwrap_or_else(|| {
            panic!(
                "{}: no libdensify_law_capi*.a (the crate's staticlib)",
                dir.display()
            )
        })
        .1
}

/// The crate's directory (for `include/` and `tests/c/`).
pub fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Whether `program --version` runs.
pub fn runs(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Run `cmd`, panicking with its output when it fails.
pub fn run(cmd: &mut Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot start {cmd:?}: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}
