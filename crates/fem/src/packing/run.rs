//! A packing compaction to `ρ_max` on the shared path driver, and its files.
//!
//! # `curve.csv` (one row per converged state, the DEM's names where they apply)
//! | column | meaning |
//! |---|---|
//! | `rho` | `Σ V_sphere,0 / V_box` |
//! | `F_wall_over_K2R2` | mean reaction of the compressed walls / (K2 R̄²) |
//! | `h_max_over_R`, `h_av_over_R` | largest and mean approach of the contacts / R̄: pairs `rᵢ + rⱼ − |cᵢ − cⱼ|` of the centres of mass, walls by the mirror convention `h = 2δ` |
//! | `contacts` | pairs and sphere–wall contacts with active points |
//! | `max_penetration_over_R` | largest penetration at a contact point / R̄ |
//! | `volume_change` | Σ current / Σ reference sphere volume − 1 |
//! | `t` | load: compressed edges `L₀(1 − t)` |
//! | `F_wall_N` | mean reaction of the compressed walls, N |
//! | `max_net_force_ratio` | largest net contact force on a sphere / largest contact force |
//! | `max_moment_ratio` | largest contact moment on a sphere about its centre of mass / (largest contact force · R̄) |
//! | `newton_iters`, `cutbacks` | of the converged increment |
//!
//! # `checkpoint.json`
//! After every converged state, the [`Checkpoint`] to resume the run from
//! (`densify mdem compaction --resume`): a resumed run repeats the
//! uninterrupted one bit for bit and rewrites the files as it would have.
//!
//! # `contacts.csv`
//! `step,rho,kind,i,j,force_N,h_over_R,max_penetration_over_R,active_points`,
//! one row per contact per state: `kind` = `pair` (spheres `i`, `j`) or
//! `wall` (sphere `i`, wall `j = 2·axis + side`, as the DEM).

use super::{PackingError, PackingModel, PackingStep};
use crate::output::{write_columns, OutputError, Snapshots};
use crate::return_map::J2Hencky;
use crate::solve::path::{follow_path_from, PathHooks, PathOutcome, Resume, State, StepRecord};
use crate::solve::settings::SolverSettings;
use crate::tet10::Tet10;
use densify_mesh::Mesh;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Follow the packing's compaction from its start to the density `rho_max`;
/// `observer` sees every converged step.
pub fn compact(
    model: &mut PackingModel,
    rho_max: f64,
    settings: &SolverSettings,
    observer: &mut dyn FnMut(&StepRecord, &PackingStep, &State),
) -> Result<PathOutcome, PackingError> {
    compact_from(
        model,
        rho_max,
        settings,
        observer,
        None,
        PathHooks::default(),
    )
}

/// [`compact`] from the converged state `resume` of an earlier run
/// ([`follow_path_from`]), telling `hooks` of every converged step's
/// [`Resume`] and every rejected attempt.
pub fn compact_from(
    model: &mut PackingModel,
    rho_max: f64,
    settings: &SolverSettings,
    observer: &mut dyn FnMut(&StepRecord, &PackingStep, &State),
    resume: Option<Resume>,
    hooks: PathHooks<'_, PackingModel>,
) -> Result<PathOutcome, PackingError> {
    let rho0 = model.rho(0.0);
    if !(rho_max > rho0 && rho_max < 1.0) {
        return Err(PackingError::RhoMax { rho_max, rho0 });
    }
    let t_end = model.load_at_rho(rho_max);
    Ok(follow_path_from(
        model,
        t_end,
        settings,
        &mut |r, s, _p, st| observer(r, s, st),
        resume,
        hooks,
    ))
}

/// One converged state as the curve and contact files record it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct CurveRow {
    pub t: f64,
    pub rho: f64,
    pub wall_force: f64,
    pub f_scaled: f64,
    pub h_max: f64,
    pub h_av: f64,
    pub contacts: usize,
    pub max_penetration: f64,
    pub volume_change: f64,
    pub max_net_force_ratio: f64,
    pub max_moment_ratio: f64,
    pub iterations: usize,
    pub cutbacks: usize,
}

impl CurveRow {
    /// The row of `step` (its record `r`), scaled by `k2` (MPa) and the mean
    /// radius `r_bar`.
    pub fn new(r: &StepRecord, step: &PackingStep, k2: f64, r_bar: f64) -> Self {
        let hs: Vec<f64> = step
            .pairs
            .iter()
            .map(|p| p.h)
            .chain(step.walls.iter().map(|w| w.h))
            .collect();
        let h_max = hs.iter().copied().fold(0.0, f64::max);
        let h_av = if hs.is_empty() {
            0.0
        } else {
            hs.iter().sum::<f64>() / hs.len() as f64
        };
        let fmax = step.max_contact_force.max(f64::MIN_POSITIVE);
        Self {
            t: r.t,
            rho: step.rho,
            wall_force: step.wall_force,
            f_scaled: step.wall_force / (k2 * r_bar * r_bar),
            h_max: h_max / r_bar,
            h_av: h_av / r_bar,
            contacts: hs.len(),
            max_penetration: step.max_penetration / r_bar,
            volume_change: step.volume_change,
            max_net_force_ratio: step.net_forces.iter().map(|f| f.norm()).fold(0.0, f64::max)
                / fmax,
            max_moment_ratio: step.moments.iter().map(|m| m.norm()).fold(0.0, f64::max)
                / (fmax * r_bar),
            iterations: r.iterations,
            cutbacks: r.cutbacks,
        }
    }
}

/// Writes a packing run's files into a folder as its states converge:
/// `curve.csv`, `contacts.csv` and the VTU series `snapshots/step_NNNN.vtu`
/// with `snapshots.pvd` (all spheres in one mesh).
pub struct PackingWriter {
    dir: PathBuf,
    mesh: Mesh,
    k2: f64,
    r_bar: f64,
    pub rows: Vec<CurveRow>,
    contacts: String,
    snapshots: Option<Snapshots>,
    elements: Vec<Tet10>,
    material: J2Hencky,
}

impl PackingWriter {
    /// A writer into `dir` (created) for `model`, scaled by `k2`; VTU
    /// snapshots when `vtu`.
    pub fn new(dir: &Path, model: &PackingModel, k2: f64, vtu: bool) -> Result<Self, OutputError> {
        crate::output::create_dir(dir)?;
        let p = &model.problem;
        let mesh = Mesh {
            nodes: p.nodes.clone(),
            tets: p.connectivity.clone(),
            ..Mesh::default()
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            mesh,
            k2,
            r_bar: model.mean_radius,
            rows: Vec::new(),
            contacts: String::from(
                "step,rho,kind,i,j,force_N,h_over_R,max_penetration_over_R,active_points\n",
            ),
            snapshots: vtu.then(|| Snapshots::new(dir)),
            elements: p.elements.clone(),
            material: p.model.clone(),
        })
    }

    /// What the writer has written so far: the curve's rows, the contact
    /// table's text and the VTU snapshots `(t, file)`.
    pub fn written(&self) -> Written {
        Written {
            rows: self.rows.clone(),
            contacts: self.contacts.clone(),
            snapshots: self.snapshots.as_ref().map(|s| s.written().to_vec()),
        }
    }

    /// Go on from what a writer of the same run had `written` (a resumed
    /// run, [`Checkpoint`]): its rows and contacts, and its snapshots when
    /// this writer writes them.
    pub fn resume(&mut self, written: Written) {
        self.rows = written.rows;
        self.contacts = written.contacts;
        if let (Some(s), Some(w)) = (self.snapshots.as_mut(), written.snapshots) {
            *s = Snapshots::resumed(&self.dir, w);
        }
    }

    /// Record a converged state and rewrite the files.
    pub fn push(
        &mut self,
        r: &StepRecord,
        step: &PackingStep,
        state: &State,
    ) -> Result<(), OutputError> {
        let row = CurveRow::new(r, step, self.k2, self.r_bar);
        let k = self.rows.len() + 1;
        for p in &step.pairs {
            let _ = writeln!(
                self.contacts,
                "{k},{},pair,{},{},{},{},{},{}",
                step.rho,
                p.i,
                p.j,
                p.force,
                p.h / self.r_bar,
                p.max_penetration / self.r_bar,
                p.active_points
            );
        }
        for w in &step.walls {
            let _ = writeln!(
                self.contacts,
                "{k},{},wall,{},{},{},{},{},",
                step.rho,
                w.sphere,
                w.wall,
                w.force,
                w.h / self.r_bar,
                w.max_penetration / self.r_bar
            );
        }
        self.rows.push(row);
        self.write_curve()?;
        crate::output::write_text(&self.dir.join("contacts.csv"), &self.contacts)?;
        if let Some(s) = self.snapshots.as_mut() {
            s.write(r.t, &self.mesh, &self.elements, &self.material, state)?;
        }
        Ok(())
    }

    fn write_curve(&self) -> Result<(), OutputError> {
        let col = |name: &str, f: &dyn Fn(&CurveRow) -> f64| {
            (
                name.to_string(),
                self.rows.iter().map(f).collect::<Vec<_>>(),
            )
        };
        write_columns(
            &self.dir.join("curve.csv"),
            &[
                col("rho", &|r| r.rho),
                col("F_wall_over_K2R2", &|r| r.f_scaled),
                col("h_max_over_R", &|r| r.h_max),
                col("h_av_over_R", &|r| r.h_av),
                col("contacts", &|r| r.contacts as f64),
                col("max_penetration_over_R", &|r| r.max_penetration),
                col("volume_change", &|r| r.volume_change),
                col("t", &|r| r.t),
                col("F_wall_N", &|r| r.wall_force),
                col("max_net_force_ratio", &|r| r.max_net_force_ratio),
                col("max_moment_ratio", &|r| r.max_moment_ratio),
                col("newton_iters", &|r| r.iterations as f64),
                col("cutbacks", &|r| r.cutbacks as f64),
            ],
        )
    }
}

/// What a [`PackingWriter`] has written ([`PackingWriter::written`]).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Written {
    pub rows: Vec<CurveRow>,
    pub contacts: String,
    pub snapshots: Option<Vec<(f64, PathBuf)>>,
}

/// `DIR/checkpoint.json`, rewritten after every converged state of a packing
/// run: enough to resume the run there (`densify mdem compaction --resume`)
/// as if it had not stopped.
///
/// | field | meaning |
/// |---|---|
/// | `format` | [`CHECKPOINT_FORMAT`] |
/// | `model` | what must not change for a resume: the start packing file's text, the material file's text, the mesh level, the load mode and the [`super::PackingSettings`] |
/// | `path` | the path's state ([`Resume`]: load level, next increment, displacements, Gauss points, the predictor's history, the contact faces and drag anchors) |
/// | `written` | the files' contents so far ([`Written`]) |
/// | `log` | the converged steps so far (`run.log`) |
/// | `wall_seconds` | wall time of the processes that computed the states so far, s (0 in a checkpoint written before the field existed) |
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    pub format: u32,
    pub model: serde_json::Value,
    pub path: Resume,
    pub written: Written,
    pub log: Vec<StepRecord>,
    #[serde(default)]
    pub wall_seconds: f64,
}

/// The version of the [`Checkpoint`] layout.
pub const CHECKPOINT_FORMAT: u32 = 1;

impl Checkpoint {
    /// Write to `path` (through a temporary file renamed over it, so that a
    /// run stopped while writing keeps the previous checkpoint).
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        let tmp = path.with_extension("json.tmp");
        let text = serde_json::to_string(self).map_err(|e| OutputError::Io {
            path: tmp.clone(),
            source: std::io::Error::other(e),
        })?;
        crate::output::write_text(&tmp, &text)?;
        std::fs::rename(&tmp, path).map_err(|source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Read from `path`; an error names the file and what is wrong.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let c: Self =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        if c.format != CHECKPOINT_FORMAT {
            return Err(format!(
                "{}: field format = {}, this densify reads format {CHECKPOINT_FORMAT}",
                path.display(),
                c.format
            ));
        }
        Ok(c)
    }
}
