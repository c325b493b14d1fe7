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
//! [dem]
//! spheres = 15
//! radius = 0.19                      # mm
//! seeds = [1, 2, 3]
//! rho_max = 0.95
//! ```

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

/// Mesh refinement level of the FE cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshLevel {
    Coarse,
    Default,
    Fine,
}

impl MeshLevel {
    pub fn name(self) -> &'static str {
        match self {
            MeshLevel::Coarse => "coarse",
            MeshLevel::Default => "default",
            MeshLevel::Fine => "fine",
        }
    }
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

/// The config file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    name: String,
    material: PathBuf,
    #[serde(default = "default_fe_radius")]
    radius: f64,
    #[serde(default = "default_level")]
    mesh_level: MeshLevel,
    #[serde(default = "default_cells")]
    cells: Vec<String>,
    #[serde(default)]
    dem: DemCheck,
}

fn default_fe_radius() -> f64 {
    5.0
}
fn default_level() -> MeshLevel {
    MeshLevel::Default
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
    pub mesh_level: MeshLevel,
    pub cells: Vec<Cell>,
    pub dem: DemCheck,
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
        if !(dem.rho_max > 0.0 && dem.rho_max < 1.0) {
            return Err(format!(
                "field `dem.rho_max` = {}: must lie in (0, 1)",
                dem.rho_max
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            name: raw.name,
            material,
            radius: raw.radius,
            mesh_level: raw.mesh_level,
            cells,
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
        assert_eq!((c.radius, c.mesh_level), (5.0, MeshLevel::Default));
        assert_eq!(c.dem, DemCheck::default());
        assert_eq!(c.material, dir.path().join("materials/m.toml"));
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
}
