//! What the end-to-end tests share: the `densify` binary run from the
//! repository root, so model and material paths read as in the README.
#![allow(dead_code)] // each test binary uses its own part

use std::path::PathBuf;
use std::process::{Command, Output};

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Run `densify args` from the repository root.
pub fn densify(args: &[&str]) -> Output {
    densify_env(args, &[])
}

/// [`densify`] with extra environment variables.
pub fn densify_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_densify"));
    c.args(args).current_dir(repo_root());
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the densify binary runs")
}

/// The standard error of a run, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
