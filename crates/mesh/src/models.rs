//! The unit-cell geometries of `fem_models/`: templates, refinement levels,
//! the committed meshes and their manifest, and exact reference values.
//!
//! The templates size elements in proportion to `R`, so the committed
//! `R = 5 mm` mesh scaled by `R / 5` is a mesh of the same density for radius
//! `R` (gmsh itself, run at another `R`, may differ by a few elements through
//! its absolute tolerances): [`load`] uses the committed files for any radius
//! and needs gmsh only for explicit element sizes (every level of both
//! models is committed, [`committed_levels`]).

use crate::gmsh::{GenerateOptions, Gmsh, GmshError, GmshRun};
use crate::{read_msh, Mesh, MshError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Radius of the committed meshes, mm.
pub const COMMITTED_RADIUS: f64 = 5.0;

/// Environment variable overriding the `fem_models/` directory.
pub const FEM_MODELS_ENV: &str = "DENSIFY_FEM_MODELS";

/// A unit-cell geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    /// `x, y, z ≥ 0` of a sphere: groups `sym_x sym_y sym_z surface volume`.
    EighthSphere,
    /// The whole sphere: groups `surface volume`.
    Sphere,
}

/// A refinement level of a template (`level` = 0, 1, 2 in the `.geo`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    Coarse,
    Default,
    Fine,
}

/// Exact measures of a model of radius `R`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exact {
    /// `f (4/3) π R³` with `f = 1/8` or `1`.
    pub volume: f64,
    /// Area of the spherical surface, `f 4 π R²`.
    pub sphere_area: f64,
    /// Area of each symmetry plane (a quarter disc, `π R² / 4`), if any.
    pub plane_area: Option<f64>,
}

impl Model {
    pub const ALL: [Model; 2] = [Model::EighthSphere, Model::Sphere];

    /// File stem: `eighth_sphere` or `sphere`.
    pub fn name(self) -> &'static str {
        match self {
            Model::EighthSphere => "eighth_sphere",
            Model::Sphere => "sphere",
        }
    }

    /// The physical groups every mesh of this model has.
    pub fn groups(self) -> &'static [&'static str] {
        match self {
            Model::EighthSphere => &["sym_x", "sym_y", "sym_z", "surface", "volume"],
            Model::Sphere => &["surface", "volume"],
        }
    }

    /// The `.geo` template.
    pub fn template(self) -> PathBuf {
        fem_models_dir().join(format!("{}.geo", self.name()))
    }

    /// Exact volume and areas for radius `r`.
    pub fn exact(self, r: f64) -> Exact {
        let f = match self {
            Model::EighthSphere => 0.125,
            Model::Sphere => 1.0,
        };
        Exact {
            volume: f * 4.0 / 3.0 * PI * r.powi(3),
            sphere_area: f * 4.0 * PI * r * r,
            plane_area: (self == Model::EighthSphere).then_some(PI * r * r / 4.0),
        }
    }

    /// The model a mesh looks like, with its radius: an eighth sphere has the
    /// group `sym_x` and `max |x|` as radius, a sphere a `surface` group and
    /// a bounding box symmetric about the origin.
    pub fn recognise(mesh: &Mesh) -> Option<(Model, f64)> {
        let (lo, hi) = mesh.bounding_box()?;
        let r = (0..3).map(|i| hi[i].max(-lo[i])).fold(0.0, f64::max);
        let tol = 1e-3 * r;
        let eighth = mesh.groups.contains_key("sym_x") && lo.iter().all(|&l| l.abs() < tol);
        let whole = (0..3).all(|i| (hi[i] + lo[i]).abs() < tol && (hi[i] - r).abs() < tol);
        match (eighth, whole && mesh.groups.contains_key("surface")) {
            (true, _) => Some((Model::EighthSphere, r)),
            (false, true) => Some((Model::Sphere, r)),
            _ => None,
        }
    }
}

impl std::str::FromStr for Model {
    type Err = String;
    fn from_str(s: &str) -> Result<Model, String> {
        match s.replace('-', "_").as_str() {
            "eighth_sphere" => Ok(Model::EighthSphere),
            "sphere" => Ok(Model::Sphere),
            _ => Err(format!("unknown model `{s}` (eighth_sphere or sphere)")),
        }
    }
}

impl Level {
    pub const ALL: [Level; 3] = [Level::Coarse, Level::Default, Level::Fine];

    /// The `level` number the templates read.
    pub fn number(self) -> f64 {
        match self {
            Level::Coarse => 0.0,
            Level::Default => 1.0,
            Level::Fine => 2.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Level::Coarse => "coarse",
            Level::Default => "default",
            Level::Fine => "fine",
        }
    }
}

impl std::str::FromStr for Level {
    type Err = String;
    fn from_str(s: &str) -> Result<Level, String> {
        Level::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| format!("unknown level `{s}` (coarse, default or fine)"))
    }
}

/// The `fem_models/` directory: `DENSIFY_FEM_MODELS`, else `fem_models/` in
/// the current directory (a checkout's root, where the README's commands
/// run), else the source tree the binary was built from.
pub fn fem_models_dir() -> PathBuf {
    match std::env::var_os(FEM_MODELS_ENV) {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => {
            let here = PathBuf::from("fem_models");
            if here.is_dir() {
                here
            } else {
                Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models")
            }
        }
    }
}

/// The levels of `model` whose meshes are committed under
/// `fem_models/meshes/`: all three, for the eighth sphere (a mesh-convergence
/// study needs no gmsh) and for the whole sphere (the packing model of
/// `densify mdem compaction` runs on its coarse level without gmsh).
pub fn committed_levels(model: Model) -> &'static [Level] {
    match model {
        Model::EighthSphere => &[Level::Coarse, Level::Default, Level::Fine],
        Model::Sphere => &[Level::Coarse, Level::Default, Level::Fine],
    }
}

/// Path of the committed mesh of `model` at `level` (binary MSH 4.1, R = 5),
/// `None` for levels that are not committed (see [`committed_levels`]).
pub fn committed_mesh(model: Model, level: Level) -> Option<PathBuf> {
    committed_levels(model).contains(&level).then(|| {
        fem_models_dir()
            .join("meshes")
            .join(format!("{}_{}.msh", model.name(), level.name()))
    })
}

/// Parameters of a template run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshParams {
    /// Sphere radius, mm.
    pub radius: f64,
    pub level: Level,
    /// Element size on the sphere, mm (`None`: the template's default).
    pub size_surface: Option<f64>,
    /// Element size at the centre, mm (`None`: the template's default).
    pub size_core: Option<f64>,
}

impl MeshParams {
    /// The template defaults at `level` for radius `radius`.
    pub fn new(radius: f64, level: Level) -> Self {
        MeshParams {
            radius,
            level,
            size_surface: None,
            size_core: None,
        }
    }

    /// The `-setnumber` values.
    pub fn gmsh_numbers(&self) -> Vec<(&'static str, f64)> {
        let mut p = vec![("R", self.radius), ("level", self.level.number())];
        p.extend(self.size_surface.map(|s| ("size_surface", s)));
        p.extend(self.size_core.map(|s| ("size_core", s)));
        p
    }
}

/// Mesh `model` with gmsh into `out`.
pub fn generate(
    gmsh: &Gmsh,
    model: Model,
    params: &MeshParams,
    out: &Path,
    binary: bool,
) -> Result<GmshRun, GmshError> {
    let opts = GenerateOptions {
        binary,
        ..GenerateOptions::default()
    };
    gmsh.generate(&model.template(), &params.gmsh_numbers(), out, &opts)
}

/// Failures of [`load`] and [`regenerate`].
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Gmsh(#[from] GmshError),
    #[error(transparent)]
    Msh(#[from] MshError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ModelError + '_ {
    move |source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The mesh of `model` with `params`: the committed mesh scaled to the
/// radius when the level is committed and the sizes are the defaults
/// (no gmsh needed), else a fresh gmsh run in a temporary directory.
pub fn load(model: Model, params: &MeshParams) -> Result<Mesh, ModelError> {
    let defaults = params.size_surface.is_none() && params.size_core.is_none();
    if let (true, Some(path)) = (defaults, committed_mesh(model, params.level)) {
        let mut mesh = read_msh(&path)?;
        mesh.scale(params.radius / COMMITTED_RADIUS);
        return Ok(mesh);
    }
    let gmsh = Gmsh::locate()?;
    let dir = tempfile::tempdir().map_err(io_err(Path::new("temporary directory")))?;
    let out = dir.path().join(format!("{}.msh", model.name()));
    generate(&gmsh, model, params, &out, true)?;
    Ok(read_msh(&out)?)
}

/// What `fem_models/meshes/manifest.json` records of one committed mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    pub file: String,
    pub model: Model,
    pub level: Level,
    pub radius: f64,
    pub nodes: usize,
    pub tets: usize,
    /// Element count of every physical group.
    pub groups: BTreeMap<String, usize>,
    /// Wall time of the gmsh run, s.
    pub gmsh_seconds: f64,
}

/// The manifest of the committed meshes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub gmsh_version: String,
    pub meshes: Vec<ManifestEntry>,
}

/// Path of the manifest.
pub fn manifest_path() -> PathBuf {
    fem_models_dir().join("meshes").join("manifest.json")
}

/// Read the manifest.
pub fn read_manifest() -> Result<Manifest, ModelError> {
    let path = manifest_path();
    let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
    serde_json::from_str(&text).map_err(|e| ModelError::Io {
        path,
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })
}

/// The manifest entry of the mesh in `path`.
pub fn describe(
    path: &Path,
    model: Model,
    level: Level,
    run: &GmshRun,
) -> Result<ManifestEntry, ModelError> {
    let mesh = read_msh(path)?;
    Ok(ManifestEntry {
        file: path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default(),
        model,
        level,
        radius: COMMITTED_RADIUS,
        nodes: mesh.nodes.len(),
        tets: mesh.tets.len(),
        groups: mesh
            .groups
            .iter()
            .map(|(k, g)| (k.clone(), g.elements.len()))
            .collect(),
        gmsh_seconds: run.wall.as_secs_f64(),
    })
}

/// Generate every committed mesh (the [`committed_levels`] of every model,
/// binary MSH 4.1, R = 5) into `dir` and describe them; writes
/// `dir/manifest.json`.
pub fn regenerate(gmsh: &Gmsh, dir: &Path) -> Result<Manifest, ModelError> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let mut meshes = Vec::new();
    for model in Model::ALL {
        for &level in committed_levels(model) {
            let out = dir.join(format!("{}_{}.msh", model.name(), level.name()));
            let run = generate(
                gmsh,
                model,
                &MeshParams::new(COMMITTED_RADIUS, level),
                &out,
                true,
            )?;
            meshes.push(describe(&out, model, level, &run)?);
        }
    }
    let manifest = Manifest {
        gmsh_version: gmsh.version().to_string(),
        meshes,
    };
    let path = dir.join("manifest.json");
    let text = serde_json::to_string_pretty(&manifest).expect("manifest serialises") + "\n";
    std::fs::write(&path, text).map_err(io_err(&path))?;
    Ok(manifest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_measures_of_the_eighth_are_an_eighth() {
        let (e, s) = (Model::EighthSphere.exact(2.0), Model::Sphere.exact(2.0));
        assert!((8.0 * e.volume - 32.0 / 3.0 * PI).abs() < 1e-12);
        assert!((8.0 * e.sphere_area - s.sphere_area).abs() < 1e-12);
        assert_eq!(e.plane_area, Some(PI));
        assert_eq!(s.plane_area, None);
    }

    #[test]
    fn names_parse_both_spellings() {
        assert_eq!("eighth-sphere".parse::<Model>(), Ok(Model::EighthSphere));
        assert_eq!("sphere".parse::<Model>(), Ok(Model::Sphere));
        assert!("cube".parse::<Model>().unwrap_err().contains("cube"));
        assert_eq!("fine".parse::<Level>(), Ok(Level::Fine));
        assert!("ultra".parse::<Level>().unwrap_err().contains("ultra"));
    }

    #[test]
    fn every_level_of_both_models_is_committed() {
        let p = committed_mesh(Model::Sphere, Level::Coarse).unwrap();
        assert!(p.ends_with("meshes/sphere_coarse.msh"));
        let p = committed_mesh(Model::EighthSphere, Level::Default).unwrap();
        assert!(p.ends_with("meshes/eighth_sphere_default.msh"));
        let p = committed_mesh(Model::EighthSphere, Level::Coarse).unwrap();
        assert!(p.ends_with("meshes/eighth_sphere_coarse.msh"));
        assert_eq!(committed_levels(Model::EighthSphere), Level::ALL);
        assert_eq!(committed_levels(Model::Sphere), Level::ALL);
    }

    #[test]
    fn params_become_setnumber_values() {
        let mut p = MeshParams::new(2.5, Level::Fine);
        assert_eq!(p.gmsh_numbers(), vec![("R", 2.5), ("level", 2.0)]);
        p.size_core = Some(1.0);
        assert_eq!(p.gmsh_numbers().last(), Some(&("size_core", 1.0)));
    }
}
