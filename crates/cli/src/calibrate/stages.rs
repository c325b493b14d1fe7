//! The stages of a calibration, in data-flow order (docs/design.md §1):
//! material → mesh → FE unit cells → fit → DEM check. Each writes into its own
//! folder of the output directory and returns what the next stages and the
//! report need; a failing stage is named and leaves the earlier outputs.

use super::config::{CalibrationConfig, Cell};
use crate::progress::Progress;
use densify_fem::runs::cell_batch::{run_batch, FeJob, FeOutcome};
use densify_fit::report::{data_date, power_decay_law_file, write_text};
use densify_fit::{
    calibrate, calibrate_power_decay, write_outputs, Calibration, CurveRow, FeCurve, FitSettings,
    PowerDecayCalibration,
};
use densify_law::{
    fit_power_law, HarthongCoefficients, LawCoefficients, LawForm, Material,
    PowerDecayCoefficients, PowerFit, PowerFitRange,
};
use densify_mesh::gmsh::Gmsh;
use densify_mesh::models::{committed_mesh, fem_models_dir, generate, MeshParams, Model};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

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

impl MaterialStage {
    /// K2, n2 and the S2 cap of every law of the material.
    pub fn law_constants(&self) -> densify_law::LawConstants {
        densify_law::LawConstants::of(&self.material, &self.power_fit)
    }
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

/// With gmsh the mesh is generated from the template (at the committed
/// radius; the cells scale it to the configured one); without it the
/// committed mesh of the level is used, with a one-line notice.
pub fn mesh(
    config: &CalibrationConfig,
    out: &Path,
    progress: &Progress,
) -> Result<MeshStage, StageError> {
    let err = fail("mesh");
    let lvl = config.mesh_level;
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

/// `fem_models/<cell>.toml`.
pub fn model_path(cell: Cell) -> PathBuf {
    fem_models_dir().join(cell.model_file())
}

/// One FE cell's run.
pub struct FeRun {
    pub cell: Cell,
    pub outcome: FeOutcome,
}

/// Stage 3: the FE cells, in parallel on `jobs` threads, each reused when
/// its inputs are unchanged unless `force`
/// ([`densify_fem::runs::cell_batch`]).
pub fn fe_cells(
    config: &CalibrationConfig,
    mesh: &Path,
    out: &Path,
    jobs: usize,
    force: bool,
    progress: &Progress,
) -> Result<Vec<FeRun>, StageError> {
    let batch: Vec<FeJob> = config
        .cells
        .iter()
        .map(|&cell| FeJob {
            label: cell.name().to_string(),
            model: model_path(cell),
            material: config.material.clone(),
            mesh: Some(mesh.to_path_buf()),
            radius: Some(config.radius),
            dir: out.join("fe").join(cell.name()),
        })
        .collect();
    let outcomes = run_batch(&batch, jobs, force, &|job, e| progress.fe_cell(job, e))
        .map_err(|e| fail("fe")(e.to_string()))?;
    Ok(config
        .cells
        .iter()
        .zip(outcomes)
        .map(|(&cell, outcome)| FeRun { cell, outcome })
        .collect())
}

/// Stage 4: the fit of θ to the SC curves.
pub struct FitStage {
    /// Eq. 10's fit (the `eq10` and `eq10-neighbourhood` forms).
    pub calibration: Calibration,
    /// The `power-decay` form's fit on the same curves.
    pub power_decay: PowerDecayCalibration,
    pub rows: Vec<CurveRow>,
}

impl FitStage {
    /// The fitted coefficients of every form.
    pub fn fitted(&self) -> Fitted {
        Fitted {
            eq10: self.calibration.coefficients,
            power_decay: self.power_decay.coefficients,
        }
    }
}

/// The fitted coefficients of each law form: Eq. 10's (shared by `eq10` and
/// `eq10-neighbourhood`, which differ only in ρ_ij) and `power-decay`'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fitted {
    pub eq10: HarthongCoefficients,
    pub power_decay: PowerDecayCoefficients,
}

impl Fitted {
    /// The coefficients `form` reads.
    pub fn of(&self, form: LawForm) -> LawCoefficients {
        match form {
            LawForm::Eq10 | LawForm::Eq10Neighbourhood => self.eq10.into(),
            LawForm::PowerDecay => self.power_decay.into(),
        }
    }
}

pub fn fit(
    fe: &[FeRun],
    material: &Material,
    form: LawForm,
    out: &Path,
) -> Result<FitStage, StageError> {
    let err = fail("fit");
    let curves = fe
        .iter()
        .filter(|r| r.cell != Cell::BccHydro)
        .map(|r| FeCurve::read(&r.outcome.dir.join("curve.csv")).map_err(|e| err(e.to_string())))
        .collect::<Result<Vec<_>, _>>()?;
    let settings = FitSettings::default();
    let calibration = calibrate(&curves, &settings).map_err(|e| err(e.to_string()))?;
    let power_decay = calibrate_power_decay(&curves, &settings).map_err(|e| err(e.to_string()))?;
    let dir = out.join("fit");
    let eq10_form = if form.is_eq10() { form } else { LawForm::Eq10 };
    let (rows, _) = write_outputs(
        &dir,
        &calibration,
        &curves,
        Some(material.name.clone()),
        eq10_form,
    )
    .map_err(|e| err(e.to_string()))?;
    let pd_name = format!("law_{}.toml", LawForm::PowerDecay.name());
    let pd_law = power_decay_law_file(
        &power_decay,
        Some(material.name.clone()),
        data_date(&curves),
    );
    write_text(&dir, &pd_name, &pd_law.to_toml()).map_err(|e| err(e.to_string()))?;
    let chosen = if form.is_eq10() {
        "law.toml"
    } else {
        pd_name.as_str()
    };
    std::fs::copy(dir.join(chosen), out.join("law.toml"))
        .map_err(|e| err(format!("{}: {e}", out.join("law.toml").display())))?;
    Ok(FitStage {
        calibration,
        power_decay,
        rows,
    })
}

/// A contact law of the DEM check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DemLaw {
    /// The fitted coefficients in a law form (`densify_law::form`: Eq. 10
    /// with the pair density of the form).
    Fitted(LawForm),
    /// Eq. 10 with the paper's coefficients (Eq. 11) at the material's n2.
    Paper,
    /// Eq. 14.
    Storakers,
}

impl DemLaw {
    /// The fitted law in Eq. 10's form (Eq. 5's pair density).
    pub const FITTED: DemLaw = DemLaw::Fitted(LawForm::Eq10);

    /// Every law of the check: the fitted coefficients in every form, the
    /// paper's and Storåkers'.
    pub const ALL: [DemLaw; 5] = [
        DemLaw::FITTED,
        DemLaw::Fitted(LawForm::Eq10Neighbourhood),
        DemLaw::Fitted(LawForm::PowerDecay),
        DemLaw::Paper,
        DemLaw::Storakers,
    ];

    pub fn name(self) -> &'static str {
        match self {
            DemLaw::Fitted(LawForm::Eq10) => "fitted",
            DemLaw::Fitted(LawForm::Eq10Neighbourhood) => "fitted-neighbourhood",
            DemLaw::Fitted(LawForm::PowerDecay) => "fitted-power-decay",
            DemLaw::Paper => "paper",
            DemLaw::Storakers => "storakers",
        }
    }

    /// The DEM's solver options for the law: the defaults with the pair
    /// density of the law's form (Eq. 5's for the paper's law).
    pub fn solver_options(self) -> densify_dem::SolverOptions {
        let pair_density = match self {
            DemLaw::Fitted(form) => form.pair_density(),
            DemLaw::Paper | DemLaw::Storakers => LawForm::Eq10.pair_density(),
        };
        densify_dem::SolverOptions {
            pair_density,
            ..densify_dem::SolverOptions::default()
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
    fitted: &Fitted,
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

pub fn dem_law(material: &MaterialStage, fitted: &Fitted, law: DemLaw) -> densify_dem::ContactLaw {
    use densify_dem::ContactLaw;
    let constants = material.law_constants();
    match law {
        DemLaw::Fitted(form) => ContactLaw::harthong(&constants, fitted.of(form)),
        DemLaw::Paper => ContactLaw::paper(&constants),
        DemLaw::Storakers => ContactLaw::storakers(&constants),
    }
}

fn dem_run(
    config: &CalibrationConfig,
    material: &MaterialStage,
    fitted: &Fitted,
    seed: u64,
    law: DemLaw,
    out: &Path,
    progress: &Progress,
) -> Result<DemRun, String> {
    use densify_dem::{
        jam, output, random_sequential, BoundaryKind, Compaction, JamOptions, LoadMode, Simulation,
        Stop,
    };
    let d = &config.dem;
    let label = format!("seed {seed} {}", law.name());
    let rsa = random_sequential(d.spheres, d.radius, 0.0, 0.15, BoundaryKind::Walls, seed)
        .map_err(|e| format!("{label}: {e}"))?;
    let start = jam(rsa, JamOptions::default()).map_err(|e| format!("{label}: {e}"))?;
    let r_mean = start.packing.mean_radius();
    let contact_law = dem_law(material, fitted, law);
    let mut sim = Simulation::new(start.packing, contact_law, law.solver_options())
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
    progress.finish(&label);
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
