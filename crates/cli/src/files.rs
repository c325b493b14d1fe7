//! Output files: every command that writes a file creates its folder first
//! (as `densify fem run` always has), so `-o new/dir/file` works.

use crate::CliError;
use std::path::Path;

/// Create the folder that will hold `path` (and its parents), if any.
pub fn create_parent(path: &Path) -> Result<(), String> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir)
            .map_err(|e| format!("{}: cannot create its folder: {e}", path.display())),
        _ => Ok(()),
    }
}

/// [`create_parent`] with the error as a failed computation (exit 1).
pub fn create_parent_or_fail(path: &Path) -> Result<(), CliError> {
    create_parent(path).map_err(CliError::Failed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn creates_missing_folders_and_accepts_bare_names() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a/b/c.png");
        create_parent(&file).unwrap();
        assert!(dir.path().join("a/b").is_dir());
        create_parent(&file).unwrap();
        create_parent(Path::new("bare.png")).unwrap();
        std::fs::write(dir.path().join("f"), "").unwrap();
        let e = create_parent(&dir.path().join("f/x.png")).unwrap_err();
        assert!(e.contains("f/x.png: cannot create its folder"), "{e}");
    }
}
