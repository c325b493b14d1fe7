//! Unit-cell models: a sphere (or its eighth) between rigid planes, read from
//! TOML (docs/design.md §2, §6).
//!
//! # Model file
//! ```toml
//! cell = "sc-die"                   # simple | sc-die | sc-hydro | bcc-hydro | random-planes
//! mesh = "meshes/eighth_sphere_default.msh"           # relative to this file
//! material = "../calibration/materials/lead.toml"     # relative to this file
//! radius = 5.0                      # R, mm
//! contact_surface = "surface"       # TRI6 group the planes can touch
//! force_plane = "z"                 # the plane whose contact is the curve's F
//! penalty = 100.0                   # contact penalty ε = penalty × E / R (N/mm³)
//! smoothing = 1e-4                  # quadratic onset s₀ = smoothing × R (contact docs)
//!
//! [[symmetry]]                      # normal displacement of the group's nodes = 0
//! group = "sym_x"
//! axis = "x"
//!
//! [[planes]]
//! name = "z"
//! normal = [0.0, 0.0, 1.0]          # out of the sphere, towards the plane
//! distance = 5.0                    # initial offset from the centre, mm
//! motion = "approach"               # "approach": offset = distance − h/2; "fixed";
//!                                   # "lattice": offset = distance × (1 − x/2)
//! share = 0.25                      # fraction of one whole contact on this plane
//!
//! [stop]                            # one of:
//! h_over_r = 0.6                    # stop at this h/R
//! # rho = 0.95                      # stop at this relative density (CellPath::rho)
//!
//! [solver]                          # optional, see solve::settings::SolverSettings
//! max_step = 0.02
//! # flow_continuation = false       # plain backward Euler (return_map docs)
//! # substep_strain = 0.002          # sub-stepped plastic updates (return_map docs)
//! # factor_precision = "single"     # f32 factor, f64 residual (solve::linear::FactorPrecision)
//! ```
//! The load parameter is `x = h/R`; a plane that approaches the centre by
//! `u = h/2` is the mirror plane between two spheres whose centres approach
//! by `h` (docs/design.md §2). The force of one whole contact is the plane's
//! reaction divided by its `share` (¼ for a plane normal to an axis in the
//! eighth-sphere model).
//!
//! With `motion = "lattice"` every distance of the cell shrinks by the
//! lattice factor λ = 1 − x/2: a plane at distance R is a primary contact
//! approached by `h = xR`, and a plane farther away keeps its position
//! relative to the others (BCC axis planes at 2R/√3, the far planes of a
//! random arrangement).
//!
//! # Cells
//! A [`CellPath`] name is a lattice cell (ρ(x) in closed form, rigid modes
//! removed by the symmetry planes). `random-planes` is a whole free sphere
//! among planes (paper §5): no symmetry groups, ρ = V_sphere / V of the
//! polyhedron the planes bound at their current offsets, rigid-body modes
//! removed by [`crate::free_sphere`].

use crate::assembly::{Problem, ProblemError, ProblemSpec};
use crate::contact::{Penalty, RigidPlane};
use crate::free_sphere::Pins;
use crate::return_map::J2Hencky;
use crate::solve::settings::SolverSettings;
use densify_law::{CellPath, Material};
use densify_mesh::Mesh;
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// How a plane moves with `x = h/R`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Motion {
    /// Offset `distance − x R / 2`.
    Approach,
    /// Offset `distance`.
    Fixed,
    /// Offset `distance × λ`, λ = 1 − x/2 (module docs).
    Lattice,
}

/// What kind of cell a model is (module docs, "Cells").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    /// A lattice cell with the closed-form density path.
    Path(CellPath),
    /// A whole free sphere among planes; ρ from their polyhedron.
    RandomPlanes,
}

impl CellKind {
    /// The `cell` name of the model file and of `run.json`.
    pub fn name(self) -> &'static str {
        match self {
            CellKind::Path(p) => p.name(),
            CellKind::RandomPlanes => "random-planes",
        }
    }
}

impl std::str::FromStr for CellKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "random-planes" {
            return Ok(CellKind::RandomPlanes);
        }
        s.parse::<CellPath>()
            .map(CellKind::Path)
            .map_err(|e| format!("{e} or random-planes"))
    }
}

/// One rigid plane of a model file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    pub name: String,
    pub normal: Vec<f64>,
    pub distance: f64,
    pub motion: Motion,
    pub share: f64,
}

/// A symmetry plane: the nodes of `group` keep their `axis` coordinate.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SymmetrySpec {
    pub group: String,
    pub axis: String,
}

/// Where a run stops.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopSpec {
    pub h_over_r: Option<f64>,
    pub rho: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    cell: String,
    mesh: PathBuf,
    material: PathBuf,
    radius: f64,
    contact_surface: String,
    force_plane: String,
    #[serde(default = "default_penalty")]
    penalty: f64,
    #[serde(default = "default_smoothing")]
    smoothing: f64,
    #[serde(default)]
    symmetry: Vec<SymmetrySpec>,
    #[serde(default)]
    planes: Vec<PlaneSpec>,
    /// A plane-set file (e.g. `data/random_planes.toml`) instead of `planes`.
    planes_file: Option<PathBuf>,
    stop: StopSpec,
    #[serde(default)]
    solver: SolverSettings,
}

fn default_penalty() -> f64 {
    100.0
}

/// `s₀ = 1e-4 R`, below the penetration the default penalty leaves under a
/// loaded contact (1.6–3.7e-4 R): the onset only spans the contact rim. On
/// lead's SC cells it saves 15–35 % of the factorisations and moves
/// F/(K2R²) by −5 % at h/R = 0.004, −0.6 % at 0.01 and < 0.2 % from 0.05 on
/// (the plane acts `s₀/2` further in).
fn default_smoothing() -> f64 {
    1e-4
}

/// A plane-set file named by `planes_file`: distances in mm for `radius`
/// (scaled to the model's radius), written by
/// [`crate::random_planes::PlaneSet::to_toml`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanesFile {
    radius: f64,
    #[serde(default)]
    seed: Option<u64>,
    planes: Vec<PlaneSpec>,
}

/// Offsets of `planes` at `x = h/R` for a sphere of radius `radius`.
fn plane_offsets(planes: &[PlaneSpec], radius: f64, x: f64) -> Vec<f64> {
    planes
        .iter()
        .map(|p| match p.motion {
            Motion::Approach => p.distance - 0.5 * x * radius,
            Motion::Fixed => p.distance,
            Motion::Lattice => p.distance * CellPath::lattice_factor(x),
        })
        .collect()
}

/// ρ = V_sphere / V_polyhedron of the planes at `x` (0 when unbounded).
fn polyhedron_rho(normals: &[Vector3<f64>], planes: &[PlaneSpec], radius: f64, x: f64) -> f64 {
    let v = crate::random_planes::polyhedron_volume(normals, &plane_offsets(planes, radius, x));
    v.map_or(0.0, |v| {
        4.0 / 3.0 * std::f64::consts::PI * radius.powi(3) / v
    })
}

/// The `x` in [0, 2) where an increasing `rho(x)` reaches `target`
/// (bisection to 1e-12), None when `rho(0) ≥ target` or never reached.
fn bisect_rho(rho: &dyn Fn(f64) -> f64, target: f64) -> Option<f64> {
    let (mut lo, mut hi) = (0.0, 1.999);
    if rho(lo) >= target || rho(hi) < target {
        return None;
    }
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if rho(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// Errors reading a model; every message names the file and, for content
/// errors, the field and its value.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: field {field} = {value}: {rule}")]
    Invalid {
        path: PathBuf,
        field: String,
        value: String,
        rule: String,
    },
    #[error("{0}")]
    Material(#[from] densify_law::MaterialError),
    #[error("{path}: {message}")]
    Mesh { path: PathBuf, message: String },
}

/// A validated unit-cell model with its mesh and material loaded.
#[derive(Debug, Clone)]
pub struct UnitCell {
    /// The model file.
    pub path: PathBuf,
    pub cell: CellKind,
    pub mesh_path: PathBuf,
    pub mesh: Mesh,
    pub material_path: PathBuf,
    pub material: Material,
    pub radius: f64,
    pub contact_surface: String,
    /// Index into `planes` of the plane giving F.
    pub force_plane: usize,
    pub penalty: f64,
    /// Smoothing width of the penalty over `R` ([`crate::contact::Penalty`]).
    pub smoothing: f64,
    pub symmetry: Vec<(String, usize)>,
    pub planes: Vec<PlaneSpec>,
    /// Unit outward normals of `planes`.
    pub normals: Vec<Vector3<f64>>,
    /// Final `h/R`.
    pub x_end: f64,
    /// The stopping rule as written, for reports (`h/R = 0.6`, `rho = 0.95`).
    pub stop_rule: String,
    pub solver: SolverSettings,
}

impl UnitCell {
    /// Read a model; `material` and `mesh` override the file's paths.
    pub fn read(
        path: &Path,
        material: Option<&Path>,
        mesh: Option<&Path>,
    ) -> Result<Self, ModelError> {
        let file: ModelFile = read_toml(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let mesh_path = mesh.map_or_else(|| dir.join(&file.mesh), Path::to_path_buf);
        let material_path = material.map_or_else(|| dir.join(&file.material), Path::to_path_buf);
        let v = Validator { path };
        let cell: CellKind = file
            .cell
            .parse()
            .map_err(|e| v.err("cell", &file.cell, e))?;
        let radius = v.positive("radius", file.radius)?;
        let penalty = v.positive("penalty", file.penalty)?;
        let smoothing = v.non_negative("smoothing", file.smoothing)?;
        let mut file = file;
        if let Some(pf) = &file.planes_file {
            if !file.planes.is_empty() {
                return Err(v.err(
                    "planes_file",
                    pf.display(),
                    "give either planes or planes_file, not both",
                ));
            }
            file.planes = read_planes_file(&dir.join(pf), radius)?;
        }
        let normals = file
            .planes
            .iter()
            .enumerate()
            .map(|(i, p)| v.plane(i, p))
            .collect::<Result<Vec<_>, _>>()?;
        if file.planes.is_empty() {
            return Err(v.err("planes", "[]", "needs at least one plane"));
        }
        let force_plane = file
            .planes
            .iter()
            .position(|p| p.name == file.force_plane)
            .ok_or_else(|| {
                v.err(
                    "force_plane",
                    &file.force_plane,
                    "is not the name of a plane",
                )
            })?;
        let symmetry = file
            .symmetry
            .iter()
            .enumerate()
            .map(|(i, s)| v.symmetry(i, s))
            .collect::<Result<Vec<_>, _>>()?;
        let (x_end, stop_rule) = match cell {
            CellKind::Path(p) => {
                v.stop(&p.to_string(), p.rho0(), &|r| p.x_at_rho(r), &file.stop)?
            }
            CellKind::RandomPlanes => {
                if let Some(s) = file.symmetry.first() {
                    return Err(v.err(
                        "symmetry",
                        &s.group,
                        "a random-planes cell is a whole free sphere without symmetry planes",
                    ));
                }
                let rho = |x: f64| polyhedron_rho(&normals, &file.planes, radius, x);
                if rho(0.0) <= 0.0 {
                    return Err(v.err(
                        "planes",
                        format!("{} planes", file.planes.len()),
                        "do not bound a polyhedron around the sphere",
                    ));
                }
                v.stop(
                    "random-planes",
                    rho(0.0),
                    &|r| bisect_rho(&rho, r),
                    &file.stop,
                )?
            }
        };
        v.solver(&file.solver)?;
        let material = Material::read(&material_path)?;
        let mesh_data = densify_mesh::read_msh(&mesh_path).map_err(|e| ModelError::Mesh {
            path: mesh_path.clone(),
            message: e.to_string(),
        })?;
        let cell_model = Self {
            path: path.to_path_buf(),
            cell,
            mesh_path,
            mesh: mesh_data,
            material_path,
            material,
            radius,
            contact_surface: file.contact_surface,
            force_plane,
            penalty,
            smoothing,
            symmetry,
            planes: file.planes,
            normals,
            x_end,
            stop_rule,
            solver: file.solver,
        };
        cell_model.check_groups()?;
        Ok(cell_model)
    }

    /// Every group the model names exists in the mesh with the right kind.
    fn check_groups(&self) -> Result<(), ModelError> {
        let names =
            std::iter::once(&self.contact_surface).chain(self.symmetry.iter().map(|s| &s.0));
        for name in names {
            self.mesh
                .surface_faces(name)
                .map_err(|e| ModelError::Mesh {
                    path: self.mesh_path.clone(),
                    message: format!("{e} (named by {})", self.path.display()),
                })?;
        }
        Ok(())
    }

    /// The same cell at radius `r`: mesh and plane distances scaled by
    /// `r / radius` (a similar geometry; by Eq. 9 the scaled curve
    /// F/(K2 R²) against h/R is unchanged up to elasticity).
    pub fn scale_to_radius(&mut self, r: f64) {
        let f = r / self.radius;
        self.mesh.scale(f);
        for p in &mut self.planes {
            p.distance *= f;
        }
        self.radius = r;
    }

    /// Relative density of the cell at `x = h/R`.
    pub fn rho(&self, x: f64) -> f64 {
        match self.cell {
            CellKind::Path(p) => p.rho(x),
            CellKind::RandomPlanes => polyhedron_rho(&self.normals, &self.planes, self.radius, x),
        }
    }

    /// The 3-2-1 support of a free sphere ([`crate::free_sphere`]), None for
    /// a lattice cell.
    pub fn pins(&self) -> Option<Pins> {
        (self.cell == CellKind::RandomPlanes).then(|| Pins::choose(&self.mesh.nodes))
    }

    /// Plane offsets at `x = h/R`.
    pub fn offsets(&self, x: f64) -> Vec<f64> {
        plane_offsets(&self.planes, self.radius, x)
    }

    /// The discrete problem: elements, symmetry elimination, contact faces
    /// and planes at `x = 0`.
    pub fn problem(&self) -> Result<Problem, ProblemError> {
        let mut constrained = Vec::new();
        for (group, axis) in &self.symmetry {
            for n in self.mesh.surface_nodes(group).expect("checked on read") {
                constrained.push(3 * n + axis);
            }
        }
        if let Some(pins) = self.pins() {
            constrained.extend(pins.constrained());
        }
        let planes = self
            .normals
            .iter()
            .zip(self.offsets(0.0))
            .map(|(n, d)| RigidPlane {
                normal: *n,
                offset: d,
            })
            .collect();
        let faces = self
            .mesh
            .surface_faces(&self.contact_surface)
            .expect("checked on read");
        Problem::new(ProblemSpec {
            nodes: self.mesh.nodes.clone(),
            connectivity: self.mesh.tets.clone(),
            faces,
            planes,
            penalty: Penalty {
                stiffness: self.penalty * self.material.elastic.young / self.radius,
                smoothing: self.smoothing * self.radius,
            },
            model: J2Hencky::new(&self.material).with_substeps(self.solver.substep_strain),
            constrained,
            ties: Vec::new(),
        })
    }
}

/// Read and deserialise a TOML file; parse errors on one line.
fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ModelError> {
    let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| ModelError::Parse {
        path: path.to_path_buf(),
        message: e
            .to_string()
            .lines()
            .map(str::trim)
            .collect::<Vec<_>>()
            .join(" "),
    })
}

/// The planes of a `planes_file`, distances scaled to `radius`.
fn read_planes_file(path: &Path, radius: f64) -> Result<Vec<PlaneSpec>, ModelError> {
    let file: PlanesFile = read_toml(path)?;
    let v = Validator { path };
    let r = v.positive("radius", file.radius)?;
    let _ = file.seed;
    Ok(file
        .planes
        .into_iter()
        .map(|mut p| {
            p.distance *= radius / r;
            p
        })
        .collect())
}

/// Field checks with file-field-value messages.
struct Validator<'a> {
    path: &'a Path,
}

impl Validator<'_> {
    fn err(
        &self,
        field: &str,
        value: impl std::fmt::Display,
        rule: impl std::fmt::Display,
    ) -> ModelError {
        ModelError::Invalid {
            path: self.path.to_path_buf(),
            field: field.to_string(),
            value: value.to_string(),
            rule: rule.to_string(),
        }
    }

    fn positive(&self, field: &str, v: f64) -> Result<f64, ModelError> {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, v, "must be a finite number > 0"))
        }
    }

    fn non_negative(&self, field: &str, v: f64) -> Result<f64, ModelError> {
        if v >= 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, v, "must be a finite number >= 0"))
        }
    }

    fn plane(&self, i: usize, p: &PlaneSpec) -> Result<Vector3<f64>, ModelError> {
        let field = |f: &str| format!("planes[{i}].{f}");
        if p.normal.len() != 3 || p.normal.iter().any(|c| !c.is_finite()) {
            return Err(self.err(
                &field("normal"),
                format!("{:?}", p.normal),
                "needs three finite components",
            ));
        }
        let n = Vector3::new(p.normal[0], p.normal[1], p.normal[2]);
        if n.norm() < 1e-12 {
            return Err(self.err(
                &field("normal"),
                format!("{:?}", p.normal),
                "must not be zero",
            ));
        }
        self.positive(&field("distance"), p.distance)?;
        if !(p.share > 0.0 && p.share <= 1.0) {
            return Err(self.err(&field("share"), p.share, "must lie in (0, 1]"));
        }
        Ok(n.normalize())
    }

    fn symmetry(&self, i: usize, s: &SymmetrySpec) -> Result<(String, usize), ModelError> {
        let axis = ["x", "y", "z"]
            .iter()
            .position(|a| *a == s.axis)
            .ok_or_else(|| {
                self.err(&format!("symmetry[{i}].axis"), &s.axis, "must be x, y or z")
            })?;
        Ok((s.group.clone(), axis))
    }

    fn stop(
        &self,
        cell: &str,
        rho0: f64,
        x_at_rho: &dyn Fn(f64) -> Option<f64>,
        s: &StopSpec,
    ) -> Result<(f64, String), ModelError> {
        match (s.h_over_r, s.rho) {
            (Some(x), None) => {
                if x > 0.0 && x < 2.0 {
                    Ok((x, format!("h/R = {x}")))
                } else {
                    Err(self.err("stop.h_over_r", x, "must lie in (0, 2)"))
                }
            }
            (None, Some(rho)) => match x_at_rho(rho).filter(|_| rho < 1.0) {
                Some(x) if x > 0.0 => Ok((x, format!("rho = {rho}"))),
                _ => Err(self.err(
                    "stop.rho",
                    rho,
                    format!(
                        "must lie between the initial density {rho0:.4} of the {cell} path and 1"
                    ),
                )),
            },
            _ => Err(self.err(
                "stop",
                format!("{s:?}"),
                "give exactly one of h_over_r, rho",
            )),
        }
    }

    fn solver(&self, s: &SolverSettings) -> Result<(), ModelError> {
        s.check()
            .map_err(|e| self.err(&format!("solver.{}", e.field), e.value, e.rule))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `fem_models/sc_simple.toml` edited by `edit`, written next to the
    /// original so its relative paths hold, and read.
    fn edited_model(edit: impl Fn(String) -> String) -> Result<UnitCell, ModelError> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fem_models");
        let text = edit(std::fs::read_to_string(dir.join("sc_simple.toml")).unwrap());
        let file = tempfile::Builder::new()
            .suffix(".toml")
            .tempfile_in(&dir)
            .unwrap();
        std::fs::write(file.path(), text).unwrap();
        UnitCell::read(file.path(), None, None)
    }

    #[test]
    fn unknown_factor_precision_names_the_value_and_the_choices() {
        let edit = |t: String| {
            t.replace(
                "factor_precision = \"single\"",
                "factor_precision = \"half\"",
            )
        };
        let Err(e) = edited_model(edit) else {
            panic!("factor_precision = \"half\" was accepted");
        };
        let msg = e.to_string();
        assert!(
            msg.contains("factor_precision") && msg.contains("half") && msg.contains("single"),
            "{msg}"
        );
    }

    #[test]
    fn negative_smoothing_or_substep_strain_names_the_field() {
        let solver = |line: &'static str| {
            move |t: String| t.replacen("[solver]", &format!("[solver]\n{line}"), 1)
        };
        for (edit, field) in [
            (solver("substep_strain = -0.01"), "solver.substep_strain"),
            (solver("substep_strain = nan"), "solver.substep_strain"),
            (
                solver("line_search_growth = -1.0"),
                "solver.line_search_growth",
            ),
        ] {
            let Err(e) = edited_model(edit) else {
                panic!("{field}: an invalid value was accepted");
            };
            assert!(
                matches!(&e, ModelError::Invalid { field: f, .. } if f == field),
                "{e}"
            );
        }
        let Err(e) = edited_model(|t| t.replace("smoothing = 1e-4", "smoothing = -1e-4")) else {
            panic!("a negative smoothing was accepted");
        };
        assert!(
            matches!(&e, ModelError::Invalid { field, .. } if field == "smoothing"),
            "{e}"
        );
        assert!(edited_model(solver("substep_strain = 0.01")).is_ok());
    }
}
