//! What stops a run of [`super`] from being done or reused. A run that
//! stops early is not one (its `run.json` says why); every message names
//! the file, and where there is one the field and the value.

use std::path::PathBuf;

/// An error of a run's orchestration. [`RunsError::is_input`] tells bad
/// inputs (the material, the start, the settings, a checkpoint of another
/// run) from a computation or a file that failed.
#[derive(Debug, thiserror::Error)]
pub enum RunsError {
    /// A file or folder that cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A JSON file that does not parse.
    #[error("{}: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// The material file.
    #[error("{0}")]
    Material(#[from] densify_law::MaterialError),
    /// The material's power-law fit (Eq. 2), for K2 of the scaled force.
    #[error("{0}")]
    PowerFit(#[from] densify_law::PowerFitError),
    /// The sphere mesh of a level.
    #[error("sphere mesh ({level}): {source}")]
    Mesh {
        level: &'static str,
        source: densify_mesh::models::ModelError,
    },
    /// The packing model refused the run's start or settings, or its path
    /// the run's ρ_max.
    #[error("{0}")]
    Packing(#[from] crate::packing::PackingError),
    /// The start packing cannot be written as a packing file.
    #[error("{0}")]
    StartPacking(densify_dem::packing_file::PackingFileError),
    /// `start_packing.csv` cannot be written.
    #[error("{0}")]
    StartPackingFile(densify_dem::packing_file::PackingFileError),
    /// A run file (curves, contacts, snapshots, log, checkpoint, run.json).
    #[error("{0}")]
    Output(#[from] crate::output::OutputError),
    /// The Newton trace file cannot be written.
    #[error("{}: {source}", path.display())]
    Trace {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A checkpoint that cannot be read.
    #[error("{0}")]
    Checkpoint(String),
    /// A checkpoint of another run: its `model.<field>` differs from this
    /// run's ([`super::resume::check_identity`]).
    #[error("{}: field model.{field} differs from this run's (resume with the start, material, mesh, mode and contact options of the checkpoint's run)", path.display())]
    Resume { path: PathBuf, field: String },
    /// The running executable cannot be read for its digest.
    #[error("{0}")]
    Executable(String),
    /// A unit cell's model cannot be read.
    #[error("{label}: {source}")]
    Cell {
        label: String,
        source: Box<crate::unit_cell::ModelError>,
    },
    /// A unit cell's run failed.
    #[error("{label}: {source}")]
    CellRun {
        label: String,
        source: Box<crate::run::RunError>,
    },
    /// The threads of a batch.
    #[error("{0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
}

impl RunsError {
    /// `path` with the I/O error `source`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        RunsError::Io {
            path: path.into(),
            source,
        }
    }

    /// The inputs were refused (the material, the start, the settings, a
    /// checkpoint of another run), not a computation or a file.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            RunsError::Material(_)
                | RunsError::PowerFit(_)
                | RunsError::Packing(_)
                | RunsError::StartPacking(_)
                | RunsError::Checkpoint(_)
                | RunsError::Resume { .. }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A refused resume names the checkpoint and the field, and is bad
    /// input; a file that cannot be written names the file and is not.
    #[test]
    fn messages_name_the_file_and_the_field() {
        let e = RunsError::Resume {
            path: "run/checkpoint.json".into(),
            field: "settings.penalty".into(),
        };
        let m = e.to_string();
        assert!(
            m.starts_with("run/checkpoint.json: field model.settings.penalty differs"),
            "{m}"
        );
        assert!(e.is_input());
        let e = RunsError::io(
            "run/inputs.hash",
            std::io::Error::from(std::io::ErrorKind::PermissionDenied),
        );
        assert!(e.to_string().starts_with("run/inputs.hash: "), "{e}");
        assert!(!e.is_input());
    }
}
