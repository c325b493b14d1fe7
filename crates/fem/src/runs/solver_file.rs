//! The solver file of an MDEM run: the settings a user may change beyond
//! the defaults, in one TOML file (`densify mdem compaction --solver FILE`),
//! instead of a command-line option each (docs/design.md §10).
//!
//! ```toml
//! [packing]                 # densify_fem::packing::PackingSettings
//! penalty = 100.0           # ε = penalty × E / R̄
//! drag = 2e-4               # × E R̄
//!
//! [newton]                  # densify_fem::solve::SolverSettings
//! damping = 0.0             # plain Newton
//! max_step = 0.004
//!
//! [linear]                  # the coupled linear solves (packing::coupled)
//! preconditioner = "blocks" # or "coupled"
//! factor_reuse = "off"      # "auto", "off" or a GMRES-iteration threshold
//! ```
//!
//! Every table and field is optional: a field given replaces the run's
//! default (those of [`super::mdem::MdemRun::with_defaults`] for the start
//! and the load mode), the others keep it. An unknown table or field, a
//! value of the wrong type or out of its range is an error that names the
//! file, the table's field and the value.
//!
//! # Algorithm
//! 1. Parse the file as TOML; refuse a table other than the three.
//! 2. For `[packing]` and `[newton]`: serialise the run's current settings
//!    to a TOML table, write the file's fields over it, and read the
//!    settings back (`deny_unknown_fields` refuses a misspelt field).
//! 3. Check the settings' ranges ([`crate::packing::PackingSettings::check`],
//!    [`crate::solve::SolverSettings::check`]).
//! 4. For `[linear]`: `preconditioner` by name, `factor_reuse` as
//!    [`FactorReuse`] reads it (a string or a whole number).

use super::mdem::MdemRun;
use crate::packing::coupled::{FactorReuse, Preconditioner};
use crate::packing::{PackingError, PackingSettings};
use crate::solve::SolverSettings;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What is wrong with a solver file: the file, the field (`table.field`)
/// and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {what}", path.display())]
pub struct SolverFileError {
    pub path: PathBuf,
    pub what: String,
}

/// The tables a solver file may hold.
pub const TABLES: [&str; 3] = ["packing", "newton", "linear"];

/// Steps 1–4 of the module docs: `run`'s settings with the fields of the
/// solver file `path` written over them.
pub fn apply(run: &mut MdemRun, path: &Path) -> Result<(), SolverFileError> {
    let err = |what: String| SolverFileError {
        path: path.to_path_buf(),
        what,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    apply_text(run, &text).map_err(err)
}

/// [`apply`] on the file's text; the error without the file's name.
pub fn apply_text(run: &mut MdemRun, text: &str) -> Result<(), String> {
    let file: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
    for (key, value) in &file {
        if !TABLES.contains(&key.as_str()) {
            return Err(format!(
                "unknown table [{key}] (a solver file has {})",
                TABLES.map(|t| format!("[{t}]")).join(", ")
            ));
        }
        if !value.is_table() {
            return Err(format!("{key} must be a table [{key}]"));
        }
    }
    let table = |name: &str| file.get(name).and_then(|v| v.as_table());
    if let Some(fields) = table("packing") {
        let settings: PackingSettings = overlay(&run.settings, fields, "packing")?;
        settings.check().map_err(|e| match e {
            PackingError::Setting { field, value } => {
                format!("field packing.{field} = {value}: out of its range")
            }
            other => format!("[packing]: {other}"),
        })?;
        run.settings = settings;
    }
    if let Some(fields) = table("newton") {
        let solver: SolverSettings = overlay(&run.solver, fields, "newton")?;
        solver
            .check()
            .map_err(|e| format!("field newton.{} = {}: {}", e.field, e.value, e.rule))?;
        run.solver = solver;
    }
    if let Some(fields) = table("linear") {
        for (key, value) in fields {
            match key.as_str() {
                "preconditioner" => {
                    run.preconditioner = value
                        .as_str()
                        .and_then(|s| match s {
                            "blocks" => Some(Preconditioner::Blocks),
                            "coupled" => Some(Preconditioner::Coupled),
                            _ => None,
                        })
                        .ok_or_else(|| {
                            format!(
                                "field linear.preconditioner = {value}: must be \"blocks\" or \"coupled\""
                            )
                        })?
                }
                "factor_reuse" => {
                    let text = match value {
                        toml::Value::String(s) => s.clone(),
                        toml::Value::Integer(k) if *k >= 0 => k.to_string(),
                        other => other.to_string(),
                    };
                    run.factor_reuse = text.parse::<FactorReuse>().map_err(|why| {
                        format!("field linear.factor_reuse = {value}: {why}")
                    })?
                }
                other => {
                    return Err(format!(
                        "unknown field linear.{other} (it has preconditioner, factor_reuse)"
                    ))
                }
            }
        }
    }
    Ok(())
}

/// Step 2: `base` with `fields` written over its serialised form, read back.
fn overlay<T: Serialize + DeserializeOwned>(
    base: &T,
    fields: &toml::Table,
    name: &str,
) -> Result<T, String> {
    let mut table = toml::Table::try_from(base).map_err(|e| format!("[{name}]: {e}"))?;
    for (key, value) in fields {
        // A TOML integer where the setting is a float (`penalty = 100`).
        let value = match (table.get(key), value) {
            (Some(toml::Value::Float(_)), toml::Value::Integer(k)) => toml::Value::Float(*k as f64),
            _ => value.clone(),
        };
        table.insert(key.clone(), value);
    }
    T::deserialize(toml::Value::Table(table)).map_err(|e| {
        let why = e.to_string();
        let why = why.trim();
        format!("[{name}]: {why}")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run() -> MdemRun {
        super::super::mdem::one_sphere_run(0.9, "out".into())
    }

    /// Fields given replace the defaults, the others stay; an integer
    /// reads as a float setting.
    #[test]
    fn given_fields_replace_the_defaults_and_the_rest_stay() {
        let mut r = run();
        let before = (r.settings, r.solver.clone());
        apply_text(
            &mut r,
            "[packing]\npenalty = 50\ndrag = 2e-4\n[newton]\ndamping = 0.02\nmax_step = 0.008\n[linear]\npreconditioner = \"blocks\"\nfactor_reuse = 12\n",
        )
        .unwrap();
        assert_eq!(r.settings.penalty, 50.0);
        assert_eq!(r.settings.drag, 2e-4);
        assert_eq!(r.settings.smoothing, before.0.smoothing);
        assert_eq!(r.solver.damping, 0.02);
        assert_eq!(r.solver.max_step, 0.008);
        assert_eq!(r.solver.initial_step, before.1.initial_step);
        assert_eq!(r.preconditioner, Preconditioner::Blocks);
        assert_eq!(r.factor_reuse, FactorReuse::Below(12));
        let mut empty = run();
        apply_text(&mut empty, "").unwrap();
        assert_eq!((empty.settings, empty.solver), before);
    }

    /// Misspelt tables and fields, wrong types and values out of range are
    /// named with the table, the field and the value.
    #[test]
    fn bad_fields_are_named_with_their_table_and_value() {
        let cases = [
            ("[contact]\npenalty = 1.0\n", "unknown table [contact]"),
            ("[packing]\npenalti = 1.0\n", "penalti"),
            ("[packing]\npenalty = -1.0\n", "field packing.penalty = -1"),
            ("[packing]\npenalty = \"big\"\n", "[packing]"),
            ("[newton]\nmax_step = 0.0\n", "field newton.max_step = 0"),
            ("[newton]\ndamping = -0.1\n", "field newton.damping = -0.1"),
            (
                "[newton]\ninitial_step = 0.1\n",
                "field newton.initial_step = 0.1",
            ),
            (
                "[linear]\npreconditioner = \"ilu\"\n",
                "field linear.preconditioner = \"ilu\"",
            ),
            (
                "[linear]\nfactor_reuse = \"often\"\n",
                "field linear.factor_reuse = \"often\"",
            ),
            (
                "[linear]\nordering = \"nd\"\n",
                "unknown field linear.ordering",
            ),
            ("packing = 3\n", "packing must be a table"),
        ];
        for (text, expected) in cases {
            let e = apply_text(&mut run(), text).unwrap_err();
            assert!(e.contains(expected), "{text:?}: {e}");
        }
        let e = apply(&mut run(), Path::new("/nonexistent/solver.toml")).unwrap_err();
        assert!(
            e.to_string().starts_with("/nonexistent/solver.toml: "),
            "{e}"
        );
    }

    /// Every committed solver file (`fem_models/solvers/`) applies, and
    /// changes at least one setting of the defaults.
    #[test]
    fn the_committed_solver_files_apply_and_change_something() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models/solvers");
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        assert!(files.len() >= 2, "{files:?}");
        for path in files {
            let mut r = run();
            apply(&mut r, &path).unwrap_or_else(|e| panic!("{e}"));
            let d = run();
            assert!(
                r.settings != d.settings
                    || r.solver != d.solver
                    || (r.preconditioner, r.factor_reuse) != (d.preconditioner, d.factor_reuse),
                "{} changes nothing",
                path.display()
            );
        }
    }
}
