//! The calibration config: which material, which FE cells on which mesh, the
//! fit settings and the DEM check. Everything is validated before any stage
//! runs, with errors naming the file, the field and the value.
//!
//! ```toml
//! name = "lead"
//! material = "materials/lead.toml"   # relative to this file
//! radius = 5.0                       # FE sphere radius, mm
//! mesh_level = "default"             # coarse | default | fine
//! cells = ["sc-simple", "sc-die", "sc-hydro", "bcc-hydro"]
//!
//! [law]
//! form = "eq10"                      # the form law.toml carries (densify_law::form)
//!
//! [dem]
//! spheres = 15
//! radius = 0.19                      # mm
//! seeds = [1, 2, 3]
//! rho_max = 0.95
//!
//! [validation]                       # DEM against MDEM of the same packings
//! enabled = true
//! spheres = 15
//! radius = 0.19                      # mm
//! seeds = [5]
//! mesh = "coarse"                    # whole-sphere mesh of the MDEM
//! mode = "hydrostatic"               # hydrostatic | die
//! rho_max = 0.95
//! within = 0.1                       # "valid to ρ": |DEM/MDEM − 1| ≤ within
//! valid_from = 0.6                   # ... scanning up from this density
//! ```

use densify_law::LawForm;
use densify_mesh::models::Level;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// An FE unit cell the calibration can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Cell {
    ScSimple,
    ScDie,
    ScHydro,
    BccHydro,
}

impl Cell {
    pub const ALL: [Cell; 4] = [Cell::ScSimple, Cell::ScDie, Cell::ScHydro, Cell::BccHydro];

    /// Name in configs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Cell::ScSimple => "sc-simple",
            Cell::ScDie => "sc-die",
            Cell::ScHydro => "sc-hydro",
            Cell::BccHydro => "bcc-hydro",
        }
    }

    /// The unit-cell model file under `fem_models/`.
    pub fn model_file(self) -> &'static str {
        match self {
            Cell::ScSimple => "sc_simple.toml",
            Cell::ScDie => "sc_die.toml",
            Cell::ScHydro => "sc_hydro.toml",
            Cell::BccHydro => "bcc_hydro.toml",
        }
    }

    fn parse(s: &str) -> Option<Cell> {
        Cell::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// The `[law]` table as written: the form of the `law.toml` the calibration
/// writes (every form is validated side by side whatever this says).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLaw {
    #[serde(default = "default_form")]
    form: String,
}

impl Default for RawLaw {
    fn default() -> Self {
        Self {
            form: default_form(),
        }
    }
}

fn default_form() -> String {
    LawForm::default().name().into()
}

/// The DEM check of the fitted law (paper §5, Fig. 12).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemCheck {
    /// Number of spheres of the random packing.
    #[serde(default = "default_spheres")]
    pub spheres: usize,
    /// Sphere radius, mm.
    #[serde(default = "default_dem_radius")]
    pub radius: f64,
    /// Packing seeds (one DEM run per seed and law).
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Final relative density.
    #[serde(default = "default_rho_max")]
    pub rho_max: f64,
}

fn default_spheres() -> usize {
    15
}
fn default_dem_radius() -> f64 {
    0.19
}
fn default_seeds() -> Vec<u64> {
    vec![1, 2, 3]
}
fn default_rho_max() -> f64 {
    0.95
}

impl Default for DemCheck {
    fn default() -> Self {
        Self {
            spheres: default_spheres(),
            radius: default_dem_radius(),
            seeds: default_seeds(),
            rho_max: default_rho_max(),
        }
    }
}

/// The validation of the DEM laws against MDEM of the same packings (paper
/// §5, Fig. 12; docs/design.md §11).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Validation {
    /// Run the stage (default true).
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Number of spheres of each random packing.
    #[serde(default = "default_spheres")]
    pub spheres: usize,
    /// Sphere radius, mm.
    #[serde(default = "default_dem_radius")]
    pub radius: f64,
    /// Packing seeds: one MDEM run and three DEM runs per seed. The default,
    /// 5, is a seed whose MDEM runs to ρ 0.95 with the default settings
    /// (docs/notes/packing_history.md).
    #[serde(default = "default_validation_seeds")]
    pub seeds: Vec<u64>,
    /// Whole-sphere mesh level of the MDEM.
    #[serde(default = "default_validation_mesh")]
    pub mesh: Level,
    /// Wall motion.
    #[serde(default)]
    pub mode: Mode,
    /// Final relative density of the MDEM.
    #[serde(default = "default_rho_max")]
    pub rho_max: f64,
    /// A law is valid while |DEM/MDEM − 1| ≤ this.
    #[serde(default = "default_within")]
    pub within: f64,
    /// ... scanning up from this density.
    #[serde(default = "default_valid_from")]
    pub valid_from: f64,
}

/// The wall motion of the validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// All six walls move in.
    #[default]
    Hydrostatic,
    /// One axis moves, the others are fixed.
    Die,
}

impl Mode {
    pub fn load_mode(self) -> densify_dem::LoadMode {
        match self {
            Mode::Hydrostatic => densify_dem::LoadMode::Hydrostatic,
            Mode::Die => densify_dem::LoadMode::Die,
        }
    }
}

fn yes() -> bool {
    true
}
fn default_validation_seeds() -> Vec<u64> {
    vec![5]
}
fn default_validation_mesh() -> Level {
    Level::Coarse
}
fn default_within() -> f64 {
    0.1
}
fn default_valid_from() -> f64 {
    0.6
}

impl Default for Validation {
    fn default() -> Self {
        Self {
            enabled: true,
            spheres: default_spheres(),
            radius: default_dem_radius(),
            seeds: default_validation_seeds(),
            mesh: default_validation_mesh(),
            mode: Mode::default(),
            rho_max: default_rho_max(),
            within: default_within(),
            valid_from: default_valid_from(),
        }
    }
}

/// The largest `validation.rho_max`: the DEM of a law runs to 0.005 past
/// the MDEM's end, at most to ρ 0.99.
pub const VALIDATION_RHO_MAX: f64 = 0.985;

/// An error naming `field` and the first seed it repeats: each seed's runs
/// have a folder of their own.
fn distinct(field: &str, seeds: &[u64]) -> Result<(), String> {
    for (k, s) in seeds.iter().enumerate() {
        if seeds[..k].contains(s) {
            return Err(format!(
                "field `{field}` = {seeds:?}: seed {s} is given twice (each seed has one folder of runs)"
            ));
        }
    }
    Ok(())
}

/// The config file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    name: String,
    material: PathBuf,
    #[serde(default = "default_fe_radius")]
    radius: f64,
    #[serde(default = "default_level")]
    mesh_level: Level,
    #[serde(default = "default_cells")]
    cells: Vec<String>,
    #[serde(default)]
    law: RawLaw,
    #[serde(default)]
    dem: DemCheck,
    #[serde(default)]
    validation: Validation,
}

fn default_fe_radius() -> f64 {
    5.0
}
fn default_level() -> Level {
    Level::Default
}
fn default_cells() -> Vec<String> {
    Cell::ALL.iter().map(|c| c.name().to_string()).collect()
}

/// A validated calibration config.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationConfig {
    /// The config file itself.
    pub path: PathBuf,
    pub name: String,
    /// The material file, resolved against the config's folder.
    pub material: PathBuf,
    pub radius: f64,
    pub mesh_level: Level,
    pub cells: Vec<Cell>,
    /// The form of the `law.toml` written (`law.form`).
    pub form: LawForm,
    pub dem: DemCheck,
    pub validation: Validation,
}

/// A config error: one line naming file, field and value.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct ConfigError {
    pub path: PathBuf,
    pub message: String,
}

impl CalibrationConfig {
    /// Read and validate a config (all checks in [`validate`](Self::validate)).
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let err = |message: String| ConfigError {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
        let raw: RawConfig = toml::from_str(&text).map_err(|e| {
            let at = e
                .span()
                .map(|s| format!(" (at byte {})", s.start))
                .unwrap_or_default();
            err(format!("{}{at}", e.message().trim()))
        })?;
        Self::validate(raw, path).map_err(err)
    }

    fn validate(raw: RawConfig, path: &Path) -> Result<Self, String> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let material = dir.join(&raw.material);
        if !material.is_file() {
            return Err(format!(
                "field `material` = \"{}\": no such file ({})",
                raw.material.display(),
                material.display()
            ));
        }
        positive("radius", raw.radius)?;
        let mut cells = Vec::new();
        for (i, name) in raw.cells.iter().enumerate() {
            let cell = Cell::parse(name).ok_or_else(|| {
                format!(
                    "field `cells[{i}]` = \"{name}\": unknown cell (expected one of: {})",
                    Cell::ALL.map(Cell::name).join(", ")
                )
            })?;
            if !cells.contains(&cell) {
                cells.push(cell);
            }
        }
        if cells.is_empty() {
            return Err("field `cells` = []: needs at least one cell".into());
        }
        let form = LawForm::from_name(&raw.law.form).map_err(|_| {
            format!(
                "field `law.form` = {:?}: not a law form (known: {})",
                raw.law.form,
                LawForm::known()
            )
        })?;
        let dem = raw.dem;
        if dem.spheres < 2 {
            return Err(format!(
                "field `dem.spheres` = {}: needs at least 2",
                dem.spheres
            ));
        }
        positive("dem.radius", dem.radius)?;
        if dem.seeds.is_empty() {
            return Err("field `dem.seeds` = []: needs at least one seed".into());
        }
        distinct("dem.seeds", &dem.seeds)?;
        if !(dem.rho_max > 0.0 && dem.rho_max < 1.0) {
            return Err(format!(
                "field `dem.rho_max` = {}: must lie in (0, 1)",
                dem.rho_max
            ));
        }
        let v = raw.validation;
        if v.enabled {
            if v.spheres < 2 {
                return Err(format!(
                    "field `validation.spheres` = {}: needs at least 2",
                    v.spheres
                ));
            }
            positive("validation.radius", v.radius)?;
            if v.seeds.is_empty() {
                return Err("field `validation.seeds` = []: needs at least one seed".into());
            }
            distinct("validation.seeds", &v.seeds)?;
            if !(v.rho_max > 0.0 && v.rho_max <= VALIDATION_RHO_MAX) {
                return Err(format!(
                    "field `validation.rho_max` = {}: must lie in (0, {VALIDATION_RHO_MAX}] (the DEM runs 0.005 past the MDEM's end and stops at 0.99)",
                    v.rho_max
                ));
            }
            if !(v.valid_from > 0.0 && v.valid_from < v.rho_max) {
                return Err(format!(
                    "field `validation.valid_from` = {}: must lie in (0, validation.rho_max = {})",
                    v.valid_from, v.rho_max
                ));
            }
            if !(v.within > 0.0 && v.within.is_finite()) {
                return Err(format!(
                    "field `validation.within` = {}: must be > 0",
                    v.within
                ));
            }
        }
        Ok(Self {
            validation: v,
            path: path.to_path_buf(),
            name: raw.name,
            material,
            radius: raw.radius,
            mesh_level: raw.mesh_level,
            cells,
            form,
            dem,
        })
    }
}

fn positive(field: &str, v: f64) -> Result<(), String> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(format!("field `{field}` = {v}: must be > 0 mm"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_config(dir: &Path, body: &str) -> PathBuf {
        std::fs::create_dir_all(dir.join("materials")).unwrap();
        std::fs::write(dir.join("materials/m.toml"), "").unwrap();
        let p = dir.join("cal.toml");
        std::fs::write(&p, body).unwrap();
        p
    }

    #[test]
    fn defaults_fill_a_minimal_config() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_config(dir.path(), "name = 'x'\nmaterial = 'materials/m.toml'\n");
        let c = CalibrationConfig::read(&p).unwrap();
        assert_eq!(c.cells, Cell::ALL.to_vec());
        assert_eq!((c.radius, c.mesh_level), (5.0, Level::Default));
        assert_eq!(c.dem, DemCheck::default());
        assert_eq!(c.validation, Validation::default());
        assert_eq!(c.material, dir.path().join("materials/m.toml"));
    }

    #[test]
    fn the_law_form_defaults_to_eq10_and_an_unknown_one_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let base = "name = 'x'\nmaterial = 'materials/m.toml'\n";
        let c = CalibrationConfig::read(&write_config(dir.path(), base)).unwrap();
        assert_eq!(c.form, LawForm::Eq10);
        let p = write_config(
            dir.path(),
            &format!("{base}[law]\nform = 'eq10-neighbourhood'\n"),
        );
        assert_eq!(
            CalibrationConfig::read(&p).unwrap().form,
            LawForm::Eq10Neighbourhood
        );
        let p = write_config(dir.path(), &format!("{base}[law]\nform = 'eq11'\n"));
        let e = CalibrationConfig::read(&p).unwrap_err().to_string();
        assert!(
            e.contains("cal.toml") && e.contains("`law.form` = \"eq11\"") && e.contains("eq10"),
            "{e}"
        );
    }

    #[test]
    fn missing_material_file_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_config(dir.path(), "name = 'x'\nmaterial = 'materials/none.toml'\n");
        let e = CalibrationConfig::read(&p).unwrap_err().to_string();
        assert!(
            e.contains("cal.toml") && e.contains("`material` = \"materials/none.toml\""),
            "{e}"
        );
    }

    #[test]
    fn unknown_cell_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_config(
            dir.path(),
            "name = 'x'\nmaterial = 'materials/m.toml'\ncells = ['sc-die', 'fcc-hydro']\n",
        );
        let e = CalibrationConfig::read(&p).unwrap_err().to_string();
        assert!(
            e.contains("`cells[1]` = \"fcc-hydro\": unknown cell"),
            "{e}"
        );
    }

    #[test]
    fn negative_radius_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_config(
            dir.path(),
            "name = 'x'\nmaterial = 'materials/m.toml'\nradius = -5.0\n",
        );
        let e = CalibrationConfig::read(&p).unwrap_err().to_string();
        assert!(e.contains("`radius` = -5: must be > 0"), "{e}");
        let p = write_config(
            dir.path(),
            "name = 'x'\nmaterial = 'materials/m.toml'\n[dem]\nradius = -0.19\n",
        );
        let e = CalibrationConfig::read(&p).unwrap_err().to_string();
        assert!(e.contains("`dem.radius` = -0.19"), "{e}");
        let p = write_config(
            dir.path(),
            "name = 'x'\nmaterial = 'materials/m.toml'\n[dem]\nseeds = [1, 1]\n",
        );
        let e = CalibrationConfig::read(&p).unwrap_err().to_string();
        assert!(
            e.contains("`dem.seeds` = [1, 1]: seed 1 is given twice"),
            "{e}"
        );
    }

    #[test]
    fn unknown_field_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = write_config(
            dir.path(),
            "name = 'x'\nmaterial = 'materials/m.toml'\nradios = 5.0\n",
        );
        let e = CalibrationConfig::read(&p).unwrap_err().to_string();
        assert!(e.contains("radios"), "{e}");
    }

    #[test]
    fn a_bad_validation_field_is_named() {
        let dir = tempfile::tempdir().unwrap();
        for (body, needle) in [
            ("seeds = []", "`validation.seeds` = []"),
            ("valid_from = 1.2", "`validation.valid_from` = 1.2"),
            (
                "rho_max = 0.8\nvalid_from = 0.8",
                "`validation.valid_from` = 0.8",
            ),
            ("rho_max = 0.995", "`validation.rho_max` = 0.995"),
            ("seeds = [4, 5, 4]", "seed 4 is given twice"),
            ("within = 0", "`validation.within` = 0"),
            ("mesh = 'finest'", "finest"),
            ("mode = 'shear'", "shear"),
        ] {
            let p = write_config(
                dir.path(),
                &format!("name = 'x'\nmaterial = 'materials/m.toml'\n[validation]\n{body}\n"),
            );
            let e = CalibrationConfig::read(&p).unwrap_err().to_string();
            assert!(e.contains("cal.toml") && e.contains(needle), "{e}");
        }
        let p = write_config(
            dir.path(),
            "name = 'x'\nmaterial = 'materials/m.toml'\n[validation]\nenabled = false\nseeds = []\n",
        );
        assert!(!CalibrationConfig::read(&p).unwrap().validation.enabled);
    }
}
