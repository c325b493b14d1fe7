//! The stages of a calibration, in data-flow order (design notes §1):
//! material → mesh → FE unit cells → fit → DEM check. Each writes into its own
//! folder of the output directory and returns what the next stages and the
//! report need; a failing stage is named and leaves the earlier outputs.

use super::config::{CalibrationConfig, Cell, MeshLevel};
use super::progress::Progress;
use densify_fem::run::{run as run_cell, RunOptions};
use densify_fem::unit_cell::UnitCell;
use densify_fit::{calibrate, write_outputs, Calibration, CurveRow, FeCurve, FitSettings};
use densify_law::{fit_power_law, Material, PowerFit, PowerFitRange};
use densify_mesh::gmsh::Gmsh;
use densify_mesh::models::{committed_mesh, fem_models_dir, generate, Level, MeshParams, Model};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A stage that failed, by name.
#[derive(Debug, thiserror::Error)]
#[error("stage `{stage}` failed: {message}")]
pub struct StageError {
    pub stage: &'static str,
    pub message: String,
}

fn fail(stage: &'static str) -> impl Fn(String) -> StageError {
    move |message| StageError { stage, message }
}

/// Stage 1: the material and its power-law fit (Eq. 2).
pub struct MaterialStage {
    pub material: Material,
    pub power_fit: PowerFit,
}

pub fn material(config: &CalibrationConfig) -> Result<MaterialStage, StageError> {
    let err = fail("material");
    let material = Material::read(&config.material).map_err(|e| err(e.to_string()))?;
    let power_fit =
        fit_power_law(&material, PowerFitRange::default()).map_err(|e| err(e.to_string()))?;
    Ok(MaterialStage {
        material,
        power_fit,
    })
}

/// Stage 2: the eighth-sphere mesh at the configured level.
pub struct MeshStage {
    pub path: PathBuf,
    /// `gmsh` when generated here, `committed` when the committed mesh was used.
    pub origin: &'static str,
}

fn level(l: MeshLevel) -> Level {
    match l {
        MeshLevel::Coarse => Level::Coarse,
        MeshLevel::Default => Level::Default,
        MeshLevel::Fine => Level::Fine,
    }
}

/// With gmsh the mesh is generated from the template (at the committed
/// radius; the cells scale it to the configured one); without it the
/// committed mesh of the level is used, with a one-line notice.
pub fn mesh(
    config: &CalibrationConfig,
    out: &Path,
    progress: &Progress,
) -> Result<MeshStage, StageError> {
    let err = fail("mesh");
    let lvl = level(config.mesh_level);
    match Gmsh::locate() {
        Ok(gmsh) => {
            let path = out
                .join("meshes")
                .join(format!("eighth_sphere_{}.msh", lvl.name()));
            std::fs::create_dir_all(path.parent().expect("has a parent"))
                .map_err(|e| err(format!("{}: {e}", out.display())))?;
            generate(
                &gmsh,
                Model::EighthSphere,
                &MeshParams::new(COMMITTED_RADIUS, lvl),
                &path,
                true,
            )
            .map_err(|e| err(e.to_string()))?;
            Ok(MeshStage {
                path,
                origin: "gmsh",
            })
        }
        Err(why) => {
            let path = committed_mesh(Model::EighthSphere, lvl)
                .filter(|p| p.is_file())
                .ok_or_else(|| {
                    err(format!(
                        "no committed {} mesh and gmsh is not available ({why})",
                        lvl.name()
                    ))
                })?;
            progress.notice(&format!(
                "notice: gmsh not available ({}); using the committed mesh {}",
                first_line(&why.to_string()),
                path.display()
            ));
            Ok(MeshStage {
                path,
                origin: "committed",
            })
        }
    }
}

/// Radius of the meshes the templates make by default and of the committed ones.
const COMMITTED_RADIUS: f64 = 5.0;

fn first_line(s: &str) -> &str {
    s.lines().next().unwrap_or(s)
}

/// The unit-cell model of a cell, read with the calibration's material and
/// mesh, scaled to the configured radius.
pub fn unit_cell(config: &CalibrationConfig, cell: Cell, mesh: &Path) -> Result<UnitCell, String> {
    let model = model_path(cell);
    let mut uc =
        UnitCell::read(&model, Some(&config.material), Some(mesh)).map_err(|e| e.to_string())?;
    uc.scale_to_radius(config.radius);
    Ok(uc)
}

/// `fem_models/<cell>.toml`.
pub fn model_path(cell: Cell) -> PathBuf {
    fem_models_dir().join(cell.model_file())
}

/// One FE cell's run directory and whether it was reused.
pub struct FeRun {
    pub cell: Cell,
    pub dir: PathBuf,
    pub reused: bool,
    pub wall_time_s: f64,
    /// `run.json` of the run.
    pub summary: serde_json::Value,
}

/// Stage 3: the FE cells, in parallel on `jobs` threads. A cell whose inputs
/// (model, material and mesh files, radius, densify version) hash to the
/// value stored beside its outputs is reused unless `force`.
pub fn fe_cells(
    config: &CalibrationConfig,
    mesh: &Path,
    out: &Path,
    jobs: usize,
    force: bool,
    progress: &Progress,
) -> Result<Vec<FeRun>, StageError> {
    let err = fail("fe");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| err(e.to_string()))?;
    let results: Vec<Result<FeRun, String>> = pool.install(|| {
        config
            .cells
            .par_iter()
            .map(|&cell| fe_cell(config, cell, mesh, out, force, progress))
            .collect()
    });
    results
        .into_iter()
        .collect::<Result<Vec<_>, _>>()
        .map_err(err)
}

fn fe_cell(
    config: &CalibrationConfig,
    cell: Cell,
    mesh: &Path,
    out: &Path,
    force: bool,
    progress: &Progress,
) -> Result<FeRun, String> {
    let dir = out.join("fe").join(cell.name());
    let hash = input_hash(config, cell, mesh)?;
    let hash_file = dir.join("inputs.hash");
    let finished = dir.join("curve.csv").is_file() && dir.join("run.json").is_file();
    let reusable =
        !force && finished && std::fs::read_to_string(&hash_file).is_ok_and(|h| h.trim() == hash);
    let start = Instant::now();
    if reusable {
        progress.update(cell.name(), "reused".into());
    } else {
        let _ = std::fs::remove_file(&hash_file);
        let uc = unit_cell(config, cell, mesh)?;
        let opts = RunOptions {
            out_dir: dir.clone(),
            snapshot_every: 10,
        };
        let name = cell.name();
        let result = run_cell(&uc, &opts, &mut |p| {
            progress.update(name, format!("h/R {:.3} rho {:.3}", p.x, p.rho));
        })
        .map_err(|e| format!("{name}: {e}"))?;
        if !result.summary.completed {
            progress.notice(&format!(
                "warning: {name} stopped early at h/R = {:.4}: {}",
                result.summary.h_over_r_reached, result.summary.stop_reason
            ));
        }
        std::fs::write(&hash_file, &hash).map_err(|e| format!("{}: {e}", hash_file.display()))?;
    }
    let run_json = dir.join("run.json");
    let text =
        std::fs::read_to_string(&run_json).map_err(|e| format!("{}: {e}", run_json.display()))?;
    let summary =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", run_json.display()))?;
    Ok(FeRun {
        cell,
        dir,
        reused: reusable,
        wall_time_s: start.elapsed().as_secs_f64(),
        summary,
    })
}

/// FNV-1a (64 bit) of everything a cell's result depends on, as hex.
fn input_hash(config: &CalibrationConfig, cell: Cell, mesh: &Path) -> Result<String, String> {
    let mut h = Fnv1a::default();
    h.write(env!("CARGO_PKG_VERSION").as_bytes());
    for file in [model_path(cell).as_path(), config.material.as_path(), mesh] {
        h.write(&std::fs::read(file).map_err(|e| format!("{}: {e}", file.display()))?);
    }
    h.write(&config.radius.to_le_bytes());
    Ok(format!("{:016x}", h.0))
}

/// The 64-bit FNV-1a hash (Fowler–Noll–Vo), stable across platforms and Rust versions.
struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Plain FNV-1a over `bytes`.
    fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// One input: its length, then its bytes, so that ("ab", "c") and ("a", "bc") differ.
    fn write(&mut self, bytes: &[u8]) {
        self.update(&(bytes.len() as u64).to_le_bytes());
        self.update(bytes);
    }
}

/// Stage 4: the fit of θ to the SC curves.
pub struct FitStage {
    pub calibration: Calibration,
    pub rows: Vec<CurveRow>,
}

pub fn fit(fe: &[FeRun], material: &Material, out: &Path) -> Result<FitStage, StageError> {
    let err = fail("fit");
    let curves = fe
        .iter()
        .filter(|r| r.cell != Cell::BccHydro)
        .map(|r| FeCurve::read(&r.dir.join("curve.csv")).map_err(|e| err(e.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    let calibration =
        calibrate(&curves, &FitSettings::default()).map_err(|e| err(e.to_string()))?;
    let dir = out.join("fit");
    let (rows, _) = write_outputs(&dir, &calibration, &curves, Some(material.name.clone()))
        .map_err(|e| err(e.to_string()))?;
    std::fs::copy(dir.join("law.toml"), out.join("law.toml"))
        .map_err(|e| err(format!("{}: {e}", out.join("law.toml").display())))?;
    Ok(FitStage { calibration, rows })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_reference_values() {
        // FNV-1a 64 test vectors published with the algorithm.
        let raw = |bytes: &[u8]| {
            let mut h = Fnv1a::default();
            h.update(bytes);
            h.0
        };
        assert_eq!(raw(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(raw(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(raw(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn hash_separates_inputs() {
        let hash = |parts: &[&[u8]]| {
            let mut h = Fnv1a::default();
            parts.iter().for_each(|p| h.write(p));
            h.0
        };
        assert_ne!(hash(&[b"ab", b"c"]), hash(&[b"a", b"bc"]));
        assert_eq!(hash(&[b"ab", b"c"]), hash(&[b"ab", b"c"]));
    }
}

/// A contact law of the DEM check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DemLaw {
    /// Eq. 10 with the fitted coefficients.
    Fitted,
    /// Eq. 10 with the paper's coefficients (Eq. 11) at the material's n2.
    Paper,
    /// Eq. 14.
    Storakers,
}

impl DemLaw {
    pub const ALL: [DemLaw; 3] = [DemLaw::Fitted, DemLaw::Paper, DemLaw::Storakers];

    pub fn name(self) -> &'static str {
        match self {
            DemLaw::Fitted => "fitted",
            DemLaw::Paper => "paper",
            DemLaw::Storakers => "storakers",
        }
    }
}

/// One DEM compaction of the check.
pub struct DemRun {
    pub seed: u64,
    pub law: DemLaw,
    pub start_rho: f64,
    pub records: Vec<densify_dem::Record>,
    /// Why the run ended (`reached` or the furthest quasi-static density).
    pub stop: String,
    pub capped: usize,
    /// K2 R̄² of the run, N: forces over it are the scaled F/(K2 R²).
    pub force_scale: f64,
}

/// Stage 5: hydrostatic compaction of the random packings (paper §5) with
/// the three laws, every (seed, law) pair in parallel on `jobs` threads.
pub fn dem(
    config: &CalibrationConfig,
    material: &MaterialStage,
    fitted: &densify_law::HarthongCoefficients,
    out: &Path,
    jobs: usize,
    progress: &Progress,
) -> Result<Vec<DemRun>, StageError> {
    let err = fail("dem");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| err(e.to_string()))?;
    let tasks: Vec<(u64, DemLaw)> = config
        .dem
        .seeds
        .iter()
        .flat_map(|&s| DemLaw::ALL.map(|l| (s, l)))
        .collect();
    let runs: Vec<Result<DemRun, String>> = pool.install(|| {
        tasks
            .par_iter()
            .map(|&(seed, law)| dem_run(config, material, fitted, seed, law, out, progress))
            .collect()
    });
    runs.into_iter().collect::<Result<Vec<_>, _>>().map_err(err)
}

fn dem_law(
    material: &MaterialStage,
    fitted: &densify_law::HarthongCoefficients,
    law: DemLaw,
) -> densify_dem::ContactLaw {
    use densify_law::{Harthong, HarthongCoefficients, StiffnessCap, Storakers};
    let (k2, n2) = (material.power_fit.k2, material.power_fit.n2);
    let el = &material.material.elastic;
    let cap = StiffnessCap::bulk_modulus(el.young, el.poisson, k2);
    let harthong = |c| densify_dem::ContactLaw::Harthong {
        law: Harthong::new(c, cap),
        k2,
    };
    match law {
        DemLaw::Fitted => harthong(*fitted),
        DemLaw::Paper => harthong(HarthongCoefficients::paper(n2)),
        DemLaw::Storakers => densify_dem::ContactLaw::Storakers(Storakers { k2, n2 }),
    }
}

fn dem_run(
    config: &CalibrationConfig,
    material: &MaterialStage,
    fitted: &densify_law::HarthongCoefficients,
    seed: u64,
    law: DemLaw,
    out: &Path,
    progress: &Progress,
) -> Result<DemRun, String> {
    use densify_dem::{
        jam, output, random_sequential, BoundaryKind, Compaction, JamOptions, LoadMode, Simulation,
        SolverOptions, Stop,
    };
    let d = &config.dem;
    let label = format!("seed {seed} {}", law.name());
    let rsa = random_sequential(d.spheres, d.radius, 0.0, 0.15, BoundaryKind::Walls, seed)
        .map_err(|e| format!("{label}: {e}"))?;
    let start = jam(rsa, JamOptions::default()).map_err(|e| format!("{label}: {e}"))?;
    let r_mean = start.packing.mean_radius();
    let contact_law = dem_law(material, fitted, law);
    let mut sim = Simulation::new(start.packing, contact_law, SolverOptions::default())
        .map_err(|e| format!("{label}: {e}"))?;
    let mut records = Vec::new();
    let spec = Compaction {
        mode: LoadMode::Hydrostatic,
        rho_max: d.rho_max,
    };
    let stop = sim
        .compact::<densify_dem::DemError>(&spec, |_, rec| {
            progress.update(&label, format!("rho {:.3}", rec.rho));
            records.push(rec.clone());
            Ok(())
        })
        .map_err(|e| format!("{label}: {e}"))?;
    let dir = out
        .join("dem")
        .join(format!("seed_{seed}"))
        .join(law.name());
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let write = |file: &str, text: String| {
        output::write(&dir.join(file), &text)
            .map_err(|e| format!("{}: {e}", dir.join(file).display()))
    };
    write(
        "curve.csv",
        output::curve_csv(&records, contact_law.stress_scale(), r_mean),
    )?;
    write("contacts.csv", output::appearances_csv(&sim.appearances))?;
    let stop = match stop {
        Stop::Reached => "reached".to_string(),
        Stop::NotQuasiStatic { rho } => format!("not quasi-static beyond rho = {rho:.4}"),
    };
    Ok(DemRun {
        seed,
        law,
        start_rho: start.rho,
        capped: records.iter().map(|r| r.capped).sum(),
        force_scale: contact_law.stress_scale() * r_mean * r_mean,
        records,
        stop,
    })
}
