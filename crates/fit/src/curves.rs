//! Reading FE unit-cell curves: `DIR/curve.csv` and its sibling `DIR/run.json`,
//! as written by `densify fem run` (issue 4).
//!
//! `curve.csv` has a header line starting exactly `h_over_R,rho,F_N,F_over_K2R2`
//! (further diagnostics columns are ignored) and one row per converged step.
//! `run.json` holds at least `cell` (`simple`, `sc-die`, `sc-hydro`), `K2`,
//! `n2` and `radius`; `material`, `mesh` and `stop_reason` are kept when present.
//!
//! # Algorithm
//! 1. Read `run.json`, map `cell` to a calibration [`Case`].
//! 2. Check the CSV header.
//! 3. Parse each row: every value finite, `h/R ≥ 0` and non-decreasing, else an
//!    error naming the file, line and column.

use densify_law::CellPath;
use std::path::{Path, PathBuf};

/// The three SC unit-cell loadings the law is calibrated on (paper Fig. 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Case {
    /// Simple compression, ρ = 0.
    Simple,
    /// Die compaction of the SC cell, Eq. 4.
    Die,
    /// Hydrostatic compaction of the SC cell, Eq. 3.
    Hydro,
}

impl Case {
    pub const ALL: [Case; 3] = [Case::Simple, Case::Die, Case::Hydro];

    /// The name in reports: `simple`, `die`, `hydro`.
    pub fn name(self) -> &'static str {
        match self {
            Case::Simple => "simple",
            Case::Die => "die",
            Case::Hydro => "hydro",
        }
    }

    /// The density path of the cell.
    pub fn path(self) -> CellPath {
        match self {
            Case::Simple => CellPath::Simple,
            Case::Die => CellPath::ScDie,
            Case::Hydro => CellPath::ScHydro,
        }
    }

    /// The case of an FE `cell` name (`simple`, `sc-die`, `sc-hydro`).
    pub fn from_cell(cell: &str) -> Option<Case> {
        Case::ALL.into_iter().find(|c| c.path().name() == cell)
    }
}

impl std::fmt::Display for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The metadata of one FE run (`run.json`).
#[derive(Debug, Clone, PartialEq)]
pub struct RunMeta {
    pub cell: String,
    pub material: Option<String>,
    /// K2 of the material's power-law fit, MPa.
    pub k2: f64,
    pub n2: f64,
    /// Sphere radius, mm.
    pub radius: f64,
    pub mesh: Option<String>,
    pub stop_reason: Option<String>,
}

/// One row of `curve.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FePoint {
    /// Line number in the file (header = 1).
    pub line: usize,
    /// h/R.
    pub x: f64,
    /// Relative density reported by the FE run.
    pub rho: f64,
    /// F/(K2 R²) of one whole contact.
    pub force: f64,
}

/// An FE unit-cell curve with its run metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct FeCurve {
    /// The `curve.csv` it was read from.
    pub file: PathBuf,
    pub case: Case,
    pub meta: RunMeta,
    pub points: Vec<FePoint>,
}

/// Errors reading an FE curve; each names the file and, for values, the line.
#[derive(Debug, thiserror::Error)]
pub enum CurveError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: field `{field}`: {message}")]
    Field {
        path: PathBuf,
        field: String,
        message: String,
    },
    #[error("{path}:{line}: column `{column}` = `{text}`: {message}")]
    Value {
        path: PathBuf,
        line: usize,
        column: &'static str,
        text: String,
        message: String,
    },
}

/// The columns the fit uses, in the order the header must start with.
const HEADER: [&str; 4] = ["h_over_R", "rho", "F_N", "F_over_K2R2"];

impl FeCurve {
    /// Read `curve_csv` and the `run.json` beside it (module docs).
    pub fn read(curve_csv: &Path) -> Result<FeCurve, CurveError> {
        let run_json = curve_csv.with_file_name("run.json");
        let meta = read_run_meta(&run_json)?;
        let case = Case::from_cell(&meta.cell).ok_or_else(|| CurveError::Field {
            path: run_json.clone(),
            field: "cell".into(),
            message: format!(
                "`{}` is not a calibration cell (expected simple, sc-die or sc-hydro)",
                meta.cell
            ),
        })?;
        let points = read_points(curve_csv)?;
        Ok(FeCurve {
            file: curve_csv.to_path_buf(),
            case,
            meta,
            points,
        })
    }
}

/// Step 1: the metadata.
pub fn read_run_meta(path: &Path) -> Result<RunMeta, CurveError> {
    let text = std::fs::read_to_string(path).map_err(|source| CurveError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let json: serde_json::Value = serde_json::from_str(&text).map_err(|e| CurveError::Format {
        path: path.to_path_buf(),
        message: format!("not JSON: {e}"),
    })?;
    let field_err = |field: &str, message: &str| CurveError::Field {
        path: path.to_path_buf(),
        field: field.into(),
        message: message.into(),
    };
    let number = |field: &str| -> Result<f64, CurveError> {
        let v = json.get(field).ok_or_else(|| field_err(field, "missing"))?;
        v.as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| field_err(field, &format!("{v} is not a finite number")))
    };
    let text_field = |field: &str| json.get(field).and_then(|v| v.as_str()).map(String::from);
    let meta = RunMeta {
        cell: text_field("cell").ok_or_else(|| field_err("cell", "missing or not a string"))?,
        material: text_field("material"),
        k2: number("K2")?,
        n2: number("n2")?,
        radius: number("radius")?,
        mesh: text_field("mesh"),
        stop_reason: text_field("stop_reason"),
    };
    if meta.k2 <= 0.0 || meta.radius <= 0.0 {
        return Err(field_err(
            if meta.k2 <= 0.0 { "K2" } else { "radius" },
            "must be > 0",
        ));
    }
    Ok(meta)
}

/// Steps 2–3: the rows of `curve.csv`.
fn read_points(path: &Path) -> Result<Vec<FePoint>, CurveError> {
    let file = std::fs::File::open(path).map_err(|source| CurveError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let format = |message: String| CurveError::Format {
        path: path.to_path_buf(),
        message,
    };
    let mut reader = csv::ReaderBuilder::new().flexible(false).from_reader(file);
    let header = reader
        .headers()
        .map_err(|e| format(format!("cannot read the header: {e}")))?;
    let starts_right = header.len() >= HEADER.len()
        && HEADER
            .iter()
            .zip(header.iter())
            .all(|(a, b)| *a == b.trim());
    if !starts_right {
        return Err(format(format!(
            "header must start with `{}`, found `{}`",
            HEADER.join(","),
            header.iter().collect::<Vec<_>>().join(",")
        )));
    }
    let mut points: Vec<FePoint> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| format(format!("bad CSV row: {e}")))?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        let value = |col: usize| -> Result<f64, CurveError> {
            let text = record.get(col).unwrap_or("").trim();
            let bad = |message: &str| CurveError::Value {
                path: path.to_path_buf(),
                line,
                column: HEADER[col],
                text: text.to_string(),
                message: message.into(),
            };
            let v: f64 = text.parse().map_err(|_| bad("not a number"))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(bad("not finite"))
            }
        };
        let point = FePoint {
            line,
            x: value(0)?,
            rho: value(1)?,
            force: value(3)?,
        };
        check_order(path, &points, &point)?;
        points.push(point);
    }
    Ok(points)
}

/// h/R must be ≥ 0 and non-decreasing (a loading curve).
fn check_order(path: &Path, previous: &[FePoint], p: &FePoint) -> Result<(), CurveError> {
    let message = if p.x < 0.0 {
        Some("h/R must be >= 0".to_string())
    } else {
        previous
            .last()
            .filter(|q| p.x < q.x)
            .map(|q| format!("h/R decreases (previous row: {})", q.x))
    };
    match message {
        None => Ok(()),
        Some(message) => Err(CurveError::Value {
            path: path.to_path_buf(),
            line: p.line,
            column: HEADER[0],
            text: p.x.to_string(),
            message,
        }),
    }
}

/// Every `curve.csv` under `root` (recursively), sorted by path.
pub fn find_curves(root: &Path) -> Result<Vec<PathBuf>, CurveError> {
    let mut found = Vec::new();
    let mut dirs = vec![root.to_path_buf()];
    while let Some(dir) = dirs.pop() {
        let entries = std::fs::read_dir(&dir).map_err(|source| CurveError::Io {
            path: dir.clone(),
            source,
        })?;
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.file_name().is_some_and(|n| n == "curve.csv") {
                found.push(path);
            }
        }
    }
    found.sort();
    Ok(found)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Write an FE-like run directory (curve.csv + run.json) for tests.
    pub(crate) fn write_run(dir: &Path, cell: &str, n2: f64, rows: &[(f64, f64, f64)]) -> PathBuf {
        std::fs::create_dir_all(dir).unwrap();
        let run = serde_json::json!({
            "cell": cell, "material": "synthetic", "K2": 20.5, "n2": n2,
            "radius": 5.0, "mesh": "none", "stop_reason": "h_max",
        });
        std::fs::write(dir.join("run.json"), run.to_string()).unwrap();
        let mut csv = String::from("h_over_R,rho,F_N,F_over_K2R2,newton_iters\n");
        for (x, rho, f) in rows {
            csv.push_str(&format!("{x},{rho},{},{f},3\n", f * 20.5 * 25.0));
        }
        let path = dir.join("curve.csv");
        std::fs::write(&path, csv).unwrap();
        path
    }

    #[test]
    fn reads_a_run_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let p = write_run(
            tmp.path(),
            "sc-die",
            0.24,
            &[(0.0, std::f64::consts::FRAC_PI_6, 0.0), (0.1, 0.55, 0.2)],
        );
        let c = FeCurve::read(&p).unwrap();
        assert_eq!(c.case, Case::Die);
        assert_eq!(c.meta.k2, 20.5);
        assert_eq!(c.points.len(), 2);
        assert_eq!(c.points[1].line, 3);
        assert_eq!(c.points[1].force, 0.2);
    }

    #[test]
    fn finds_curves_recursively_in_order() {
        let tmp = tempfile::tempdir().unwrap();
        let b = write_run(&tmp.path().join("n2_0.5/sc-die"), "sc-die", 0.5, &[]);
        let a = write_run(&tmp.path().join("n2_0.24/simple"), "simple", 0.24, &[]);
        assert_eq!(find_curves(tmp.path()).unwrap(), vec![a, b]);
        let e = find_curves(&tmp.path().join("nope"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope"), "{e}");
    }

    #[test]
    fn nan_is_named_with_file_and_line() {
        let tmp = tempfile::tempdir().unwrap();
        let p = write_run(
            tmp.path(),
            "simple",
            0.24,
            &[(0.1, 0.0, 0.2), (0.2, 0.0, f64::NAN)],
        );
        let e = FeCurve::read(&p).unwrap_err().to_string();
        assert!(
            e.contains("curve.csv:3") && e.contains("F_over_K2R2"),
            "{e}"
        );
    }

    #[test]
    fn bad_header_cell_and_order_are_named() {
        let tmp = tempfile::tempdir().unwrap();
        let p = write_run(
            tmp.path(),
            "simple",
            0.24,
            &[(0.2, 0.0, 0.2), (0.1, 0.0, 0.3)],
        );
        let e = FeCurve::read(&p).unwrap_err().to_string();
        assert!(e.contains("curve.csv:3") && e.contains("decreases"), "{e}");

        std::fs::write(&p, "h,rho,F\n0.1,0,1\n").unwrap();
        let e = FeCurve::read(&p).unwrap_err().to_string();
        assert!(e.contains("header must start with"), "{e}");

        let q = write_run(&tmp.path().join("bcc"), "bcc-hydro", 0.24, &[]);
        let e = FeCurve::read(&q).unwrap_err().to_string();
        assert!(e.contains("run.json") && e.contains("`cell`"), "{e}");
    }
}
