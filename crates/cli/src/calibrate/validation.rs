//! The validation stage: the DEM of each law against MDEM of the same
//! packings, the paper's Fig. 12 check inside the main job (docs/design.md
//! §11).
//!
//! # Algorithm
//! For each configured seed:
//! 1. The start: the random packing of `densify mdem compaction --packing
//!    random --n N --seed S --radius R` (the DEM's generator and jamming).
//! 2. The MDEM from it with the command's default settings, reused when
//!    cached or when a committed reference run has the same inputs
//!    ([`densify_fem::runs::reuse::run_or_reuse`]); a run that stops before ρ_max
//!    is compared as far as it went, with a warning.
//! 3. The DEM with the fitted, the paper's and Storåkers' law from the
//!    MDEM's `start_packing.csv` under the same wall motion, to a little
//!    past the MDEM's last density; every (seed, law) pair in parallel.
//! 4. Per law the [`agreement`] with the MDEM's `F_wall_over_K2R2`:
//!    DEM/MDEM − 1 at ρ = 0.6, 0.7, 0.8, 0.85, 0.9, 0.95 and the valid-to
//!    density.
//!
//! Over several seeds, the summary and the tables give the mean (and the
//! smallest and largest) over the seeds that reach a density, a density
//! only when all of them reach it; "valid to ρ" is the smallest over the
//! seeds.
//!
//! Files: `validation/seed_S/mdem/` (the run, [`densify_fem::runs::mdem`]),
//! `validation/seed_S/<law>/curve.csv`.

use super::config::{CalibrationConfig, Validation};
use super::document::Block;
use super::report::image;
use super::stages::{dem_law, DemLaw, Fitted, MaterialStage, StageError};
use crate::commands::mdem::run_notice;
use crate::commands::mdem_compare::{dem_curve, valid_cell};
use crate::commands::start::StartArgs;
use crate::plot::{LineChart, Series, Style};
use crate::progress::Progress;
use crate::CliError;
use densify_dem::validation::{agreement, mean_min_max as stats, Agreement, CurveSet};
use densify_dem::{packing_file, BoundaryKind};
use densify_fem::runs::mdem::{mode_name, MdemRun, RunEvent};
use densify_fem::runs::reuse::{run_or_reuse, Origin};
use rayon::prelude::*;
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Densities of the DEM/MDEM − 1 table and of the summary.
pub const RHO_TARGETS: [f64; 6] = [0.6, 0.7, 0.8, 0.85, 0.9, 0.95];

/// The density of the overlap table; the paper's figures there (§5):
/// (h_max/R, h_av/R) for Eq. 10 and for Eq. 14.
pub const OVERLAP_RHO: f64 = 0.85;
pub const PAPER_OVERLAPS_EQ10: (f64, f64) = (0.40, 0.22);
pub const PAPER_OVERLAPS_EQ14: (f64, f64) = (0.44, 0.24);

/// One source's curves (MDEM or a DEM law) of one seed, from its
/// curve.csv.
fn curves_of(text: &str, file: &Path) -> Result<CurveSet, String> {
    CurveSet::from_csv(text, &file.display().to_string()).map_err(|e| e.to_string())
}

/// One law's DEM from one seed's MDEM start.
pub struct LawRun {
    pub law: DemLaw,
    pub curves: CurveSet,
    pub agreement: Agreement,
}

/// One seed: its MDEM and the three laws' DEM.
pub struct SeedRun {
    pub seed: u64,
    /// The MDEM's folder.
    pub dir: PathBuf,
    pub origin: Origin,
    /// The MDEM's run.json.
    pub run_json: Value,
    pub mdem: CurveSet,
    pub laws: Vec<LawRun>,
}

/// The stage's result.
pub struct ValidationStage {
    pub seeds: Vec<SeedRun>,
    pub mdem_seconds: f64,
    pub dem_seconds: f64,
}

fn fail(message: String) -> StageError {
    StageError {
        stage: "validation",
        message,
    }
}

/// Steps 1–4 of the module docs; `force_mdem` computes the MDEM even when a
/// cached or reference run has its inputs.
pub fn run(
    config: &CalibrationConfig,
    material: &MaterialStage,
    fitted: &Fitted,
    out: &Path,
    jobs: usize,
    force_mdem: bool,
    progress: &Progress,
) -> Result<ValidationStage, StageError> {
    let v = &config.validation;
    let t = Instant::now();
    let mut seeds = Vec::new();
    for &seed in &v.seeds {
        seeds.push(mdem_run(config, seed, out, force_mdem, progress)?);
    }
    let mdem_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| fail(e.to_string()))?;
    let tasks: Vec<(usize, DemLaw)> = (0..seeds.len())
        .flat_map(|k| DemLaw::ALL.map(|l| (k, l)))
        .collect();
    let runs: Vec<Result<LawRun, String>> = pool.install(|| {
        tasks
            .par_iter()
            .map(|&(k, law)| {
                let s = &seeds[k];
                law_run(config, material, fitted, s, law, out, progress)
            })
            .collect()
    });
    let mut runs = runs.into_iter();
    for s in &mut seeds {
        s.laws = (0..DemLaw::ALL.len())
            .map(|_| runs.next().expect("one per task"))
            .collect::<Result<Vec<_>, _>>()
            .map_err(fail)?;
    }
    Ok(ValidationStage {
        seeds,
        mdem_seconds,
        dem_seconds: t.elapsed().as_secs_f64(),
    })
}

/// Step 1 and the run of step 2 for one seed, into
/// `out/validation/seed_S/mdem`, and the start's one-line description.
pub fn mdem_run_of(
    config: &CalibrationConfig,
    seed: u64,
    out: &Path,
) -> Result<(MdemRun, String), StageError> {
    let v = &config.validation;
    let (packing, note) = StartArgs::random(v.spheres, seed, v.radius)
        .packing(BoundaryKind::Walls, false, seed)
        .map_err(|e| fail(format!("mdem seed {seed}: {e}")))?;
    let rho0 = packing.density();
    if v.rho_max <= rho0 {
        return Err(fail(format!(
            "{}: field `validation.rho_max` = {}: below the start density {rho0:.4} of seed {seed}",
            config.path.display(),
            v.rho_max
        )));
    }
    let dir = out
        .join("validation")
        .join(format!("seed_{seed}"))
        .join("mdem");
    let run = MdemRun::with_defaults(
        packing,
        config.material.clone(),
        v.mesh,
        v.mode.load_mode(),
        v.rho_max,
        dir,
    );
    Ok((run, note))
}

/// Steps 1–2 for one seed (its laws still to run).
fn mdem_run(
    config: &CalibrationConfig,
    seed: u64,
    out: &Path,
    force: bool,
    progress: &Progress,
) -> Result<SeedRun, StageError> {
    let label = format!("mdem seed {seed}");
    let (run, note) = mdem_run_of(config, seed, out)?;
    let dir = run.out.clone();
    let mut announced = false;
    let (origin, run_json) = run_or_reuse(&run, force, &mut |event, seconds| {
        if !announced {
            announced = true;
            progress.notice(&format!(
                "{label}: computing the MDEM ({} spheres, {} mesh; no cached or reference run of these inputs; docs/design.md §11 gives the cost)",
                config.validation.spheres,
                config.validation.mesh.name()
            ));
        }
        if let Some(line) = run_notice(&run, &event) {
            progress.notice(&line);
            return;
        }
        let status = match event {
            RunEvent::State(row) => format!(
                "rho {:.4} F/(K2R²) {:.3} ({seconds:.0} s)",
                row.rho, row.f_scaled
            ),
            RunEvent::Rejected { rho, .. } => {
                format!("attempt at rho {rho:.4} rejected ({seconds:.0} s)")
            }
            _ => return,
        };
        progress.update(&label, status);
    })
    .map_err(|e| fail(format!("{label}: {}", CliError::from(e))))?;
    progress.finish(&label);
    progress.done(&format!(
        "{label}: {note}; {origin}, {} states to rho = {:.4} ({})",
        run_json["states"],
        run_json["rho_reached"].as_f64().unwrap_or(f64::NAN),
        run_json["stop"].as_str().unwrap_or("?")
    ));
    if run_json["completed"] != Value::Bool(true) {
        progress.notice(&format!(
            "warning (validation): {label} stopped at rho = {}: {}; compared up to there",
            run_json["rho_reached"],
            run_json["stop"].as_str().unwrap_or("?")
        ));
    }
    let path = dir.join("curve.csv");
    let text =
        std::fs::read_to_string(&path).map_err(|e| fail(format!("{}: {e}", path.display())))?;
    let curves = curves_of(&text, &path).map_err(fail)?;
    Ok(SeedRun {
        seed,
        dir,
        origin,
        run_json,
        mdem: curves,
        laws: Vec::new(),
    })
}

/// Steps 3–4 for one seed and law.
fn law_run(
    config: &CalibrationConfig,
    material: &MaterialStage,
    fitted: &Fitted,
    s: &SeedRun,
    law: DemLaw,
    out: &Path,
    progress: &Progress,
) -> Result<LawRun, String> {
    let (v, config_path) = (&config.validation, &config.path);
    let (seed, mdem) = (s.seed, &s.mdem);
    let label = format!("validation seed {seed} {}", law.name());
    let packing = packing_file::read(&s.dir.join("start_packing.csv"))
        .map_err(|e| format!("{label}: {e}"))?;
    progress.update(&label, "DEM".into());
    let rho_max = (mdem.force.range().1 + 0.005).min(0.99);
    let (_, text, short) = dem_curve(
        &packing,
        dem_law(material, fitted, law),
        law.solver_options(),
        v.mode.load_mode(),
        rho_max,
    )
    .map_err(|e| format!("{label}: {e}"))?;
    if let Some(why) = &short {
        progress.notice(&format!(
            "warning (validation): {label}: {why}; compared up to there"
        ));
    }
    let path = out
        .join("validation")
        .join(format!("seed_{seed}"))
        .join(law.name())
        .join("curve.csv");
    densify_dem::output::write(&path, &text).map_err(|e| format!("{label}: {e}"))?;
    progress.finish(&label);
    let curves = curves_of(&text, &path)?;
    let agreement = agreement(
        &mdem.force,
        &curves.force,
        &RHO_TARGETS,
        v.valid_from,
        v.within,
    )
    .map_err(|e| {
        format!(
            "{label}: field `validation.valid_from` = {} in {}: {e} (the MDEM in {})",
            v.valid_from,
            config_path.display(),
            s.dir.display()
        )
    })?;
    Ok(LawRun {
        law,
        agreement,
        curves,
    })
}

/// `f` of every seed, or `None` unless all seeds give a value.
fn all_seeds(stage: &ValidationStage, f: impl Fn(&SeedRun) -> Option<f64>) -> Option<Vec<f64>> {
    stage.seeds.iter().map(f).collect()
}

fn law_of(s: &SeedRun, law: DemLaw) -> &LawRun {
    s.laws.iter().find(|l| l.law == law).expect("every law ran")
}

/// The smallest valid-to density over the seeds (`None` if the law never
/// comes within in some seed).
fn valid_to_min(stage: &ValidationStage, law: DemLaw) -> Option<f64> {
    all_seeds(stage, |s| law_of(s, law).agreement.valid_to())
        .map(|v| v.into_iter().fold(f64::INFINITY, f64::min))
}

/// The largest density over the seeds where the scan found the law within
/// first.
fn valid_from_max(stage: &ValidationStage, law: DemLaw) -> Option<f64> {
    all_seeds(stage, |s| law_of(s, law).agreement.valid_from())
        .map(|v| v.into_iter().fold(f64::NEG_INFINITY, f64::max))
}

/// The `validation` section of summary.json (report module docs).
pub fn summary(stage: &ValidationStage, v: &Validation) -> Value {
    let mut mdem_at = Map::new();
    for rho in RHO_TARGETS {
        if let Some(x) = all_seeds(stage, |s| s.mdem.at(rho).map(|c| c[0])) {
            let h =
                |k: usize| stats(&all_seeds(stage, |s| s.mdem.at(rho).map(|c| c[k])).unwrap()).0;
            mdem_at.insert(
                format!("{rho}"),
                json!({"F_wall_over_K2R2": stats(&x).0, "h_max_over_R": h(1), "h_av_over_R": h(2)}),
            );
        }
    }
    let by_seed: Map<String, Value> = stage
        .seeds
        .iter()
        .map(|s| {
            let r = &s.run_json;
            (
                s.seed.to_string(),
                json!({"origin": s.origin.to_string(), "rho_reached": r["rho_reached"],
                       "states": r["states"], "stop": r["stop"],
                       "max_penetration_over_R": r["max_penetration_over_R"],
                       "wall_seconds_all_processes": r["wall_seconds_all_processes"]}),
            )
        })
        .collect();
    let reached = stage
        .seeds
        .iter()
        .map(|s| s.mdem.force.range().1)
        .fold(f64::INFINITY, f64::min);
    let mut dem = Map::new();
    for law in DemLaw::ALL {
        let mut at = Map::new();
        for (k, rho) in RHO_TARGETS.into_iter().enumerate() {
            let Some(d) = all_seeds(stage, |s| law_of(s, law).agreement.rel_diff[k]) else {
                continue;
            };
            let (mean, lo, hi) = stats(&d);
            let c = |j: usize| {
                all_seeds(stage, |s| law_of(s, law).curves.at(rho).map(|c| c[j]))
                    .map(|x| stats(&x).0)
            };
            at.insert(
                format!("{rho}"),
                json!({"rel_diff": mean, "rel_diff_min": lo, "rel_diff_max": hi,
                       "F_wall_over_K2R2": c(0), "h_max_over_R": c(1), "h_av_over_R": c(2)}),
            );
        }
        let by_seed = |f: &dyn Fn(&Agreement) -> Option<f64>| -> Map<String, Value> {
            stage
                .seeds
                .iter()
                .map(|s| (s.seed.to_string(), json!(f(&law_of(s, law).agreement))))
                .collect()
        };
        dem.insert(
            law.name().into(),
            json!({"at": at,
                   "valid_to_rho": valid_to_min(stage, law),
                   "valid_to_rho_by_seed": by_seed(&Agreement::valid_to),
                   "within_from_rho": valid_from_max(stage, law),
                   "within_from_rho_by_seed": by_seed(&Agreement::valid_from)}),
        );
    }
    json!({
        "seeds": v.seeds, "spheres": v.spheres, "radius": v.radius, "mesh": v.mesh.name(),
        "mode": mode_name(v.mode.load_mode()),
        "rho_max": v.rho_max, "within": v.within, "valid_from": v.valid_from,
        "mdem": {"rho_reached": reached, "at": mdem_at, "by_seed": by_seed},
        "dem": dem,
    })
}

fn percent(v: f64) -> String {
    format!("{:+.1} %", 100.0 * v)
}

/// Fig. 12a: the wall force against ρ of the MDEM and the three laws,
/// means over the seeds on a grid every seed's MDEM covers.
fn chart_rho(stage: &ValidationStage, v: &Validation) -> LineChart {
    let lo = stage
        .seeds
        .iter()
        .map(|s| s.mdem.force.range().0)
        .fold(0.0, f64::max);
    let hi = stage
        .seeds
        .iter()
        .map(|s| s.mdem.force.range().1)
        .fold(1.0, f64::min);
    let grid: Vec<f64> = (0..=80).map(|i| lo + (hi - lo) * i as f64 / 80.0).collect();
    // The mean (k = 0), smallest (1) and largest (2) over the seeds.
    let over_seeds = |pick: &dyn Fn(&SeedRun) -> &CurveSet, k: usize| -> Vec<(f64, f64)> {
        grid.iter()
            .filter_map(|&rho| {
                let y = stats(&all_seeds(stage, |s| pick(s).force.at(rho))?);
                Some((rho, [y.0, y.1, y.2][k]))
            })
            .collect()
    };
    let several = stage.seeds.len() > 1;
    let mut series =
        vec![Series::new("MDEM", over_seeds(&|s| &s.mdem, 0), Style::Markers).colour(0)];
    for (k, law) in DemLaw::ALL.into_iter().enumerate() {
        series.push(
            Series::new(
                format!("DEM, {} law", law.name()),
                over_seeds(&|s| &law_of(s, law).curves, 0),
                Style::Line,
            )
            .colour(k + 1),
        );
    }
    if several {
        // The spread: each source's smallest and largest over the seeds.
        for k in [1, 2] {
            series.push(Series::new("", over_seeds(&|s| &s.mdem, k), Style::Dashed).colour(0));
            for (j, law) in DemLaw::ALL.into_iter().enumerate() {
                let label = if k == 1 && j == 0 {
                    "smallest and largest over the seeds"
                } else {
                    ""
                };
                series.push(
                    Series::new(
                        label,
                        over_seeds(&|s| &law_of(s, law).curves, k),
                        Style::Dashed,
                    )
                    .colour(j + 1),
                );
            }
        }
    }
    let seeds = if v.seeds.len() > 1 {
        format!(", mean over seeds {:?}", v.seeds)
    } else {
        format!(", seed {}", v.seeds[0])
    };
    LineChart {
        title: format!("DEM against MDEM, {} spheres{seeds}", v.spheres),
        x_label: "relative density".into(),
        y_label: "F_wall/(K2 R²)".into(),
        series,
    }
}

/// Fig. 12a for one seed: its MDEM beside every law's DEM from its start.
fn chart_rho_seed(s: &SeedRun, v: &Validation) -> LineChart {
    let points = |c: &CurveSet| -> Vec<(f64, f64)> {
        c.force
            .densities()
            .iter()
            .filter_map(|&rho| Some((rho, c.force.at(rho)?)))
            .collect()
    };
    let mut series = vec![Series::new("MDEM", points(&s.mdem), Style::Markers).colour(0)];
    for (k, law) in DemLaw::ALL.into_iter().enumerate() {
        series.push(
            Series::new(
                format!("DEM, {} law", law.name()),
                points(&law_of(s, law).curves),
                Style::Line,
            )
            .colour(k + 1),
        );
    }
    LineChart {
        title: format!("DEM against MDEM, {} spheres, seed {}", v.spheres, s.seed),
        x_label: "relative density".into(),
        y_label: "F_wall/(K2 R²)".into(),
        series,
    }
}

/// Fig. 12b: the wall force against the average overlap h_av/R, each seed
/// its own curves (h_av/R at one density differs between seeds, so there
/// is no mean), the MDEM beside the three laws. h_av/R steps down where a
/// contact forms, with a small overlap, and joins the average.
fn chart_h_av(stage: &ValidationStage, v: &Validation) -> LineChart {
    let points = |c: &CurveSet| -> Vec<(f64, f64)> {
        c.force
            .densities()
            .iter()
            .filter_map(|&rho| Some((c.h_av.at(rho)?, c.force.at(rho)?)))
            .collect()
    };
    let mut series = Vec::new();
    for (i, s) in stage.seeds.iter().enumerate() {
        let label = |l: String| if i == 0 { l } else { String::new() };
        series.push(Series::new(label("MDEM".into()), points(&s.mdem), Style::Markers).colour(0));
        for (k, law) in DemLaw::ALL.into_iter().enumerate() {
            series.push(
                Series::new(
                    label(format!("DEM, {} law", law.name())),
                    points(&law_of(s, law).curves),
                    Style::Line,
                )
                .colour(k + 1),
            );
        }
    }
    LineChart {
        title: format!(
            "Wall force against average overlap, {} spheres, seeds {:?}",
            v.spheres, v.seeds
        ),
        x_label: "average overlap h_av/R".into(),
        y_label: "F_wall/(K2 R²)".into(),
        series,
    }
}

/// The report's section after the DEM check.
pub fn blocks(stage: &ValidationStage, v: &Validation, out: &Path) -> Result<Vec<Block>, String> {
    let several = stage.seeds.len() > 1;
    let origins: Vec<String> = stage
        .seeds
        .iter()
        .map(|s| {
            let r = &s.run_json;
            let cost = match (
                r["wall_seconds_all_processes"].as_f64(),
                r["wall_seconds"].as_f64(),
            ) {
                (Some(all), _) => format!("{all:.0} s of wall time over its processes"),
                (None, Some(last)) => format!("{last:.0} s of wall time in its last process"),
                _ => "wall time not recorded".into(),
            };
            format!(
                "seed {}: {} ({} states to ρ = {:.4}, {}; {cost})",
                s.seed,
                s.origin,
                r["states"],
                r["rho_reached"].as_f64().unwrap_or(f64::NAN),
                r["stop"].as_str().unwrap_or("?"),
            )
        })
        .collect();
    let mut b = vec![
        Block::Heading(2, "Validation against MDEM (paper §5, Fig. 12)".into()),
        Block::Paragraph(format!(
            "MDEM: {} deformable spheres of radius {} mm ({} whole-sphere mesh) in a box of rigid frictionless walls, {} compaction to ρ = {}, from the jammed random packing of each seed; DEM from the same packing file under the same wall motion with the fitted coefficients in Eq. 10's form (`fitted`: the mean pair density of Eq. 5) and in the neighbourhood form (`fitted-neighbourhood`: each sphere's density pooled over the spheres it overlaps, docs/design.md §3), the `power-decay` form with its own fitted coefficients (`fitted-power-decay`: a x^m e^{{bx}} + c x + Eq. 13 × e^{{−c2 x}}, Eq. 5's pair density), the paper's law and Storåkers'. The coefficients are fitted on the FE unit cells alone; no validation seed enters the fit. MDEM runs: {}.{}",
            v.spheres,
            v.radius,
            v.mesh.name(),
            mode_name(v.mode.load_mode()),
            v.rho_max,
            origins.join("; "),
            if several { " Tables give the mean over the seeds (smallest, largest)." } else { "" }
        )),
        image(out, "validation_rho.png", "Fig. 12a analogue: wall force against density", &chart_rho(stage, v))?,
        image(out, "validation_hav.png", "Fig. 12b analogue: wall force against the average overlap", &chart_h_av(stage, v))?,
    ];
    if several {
        for seed in &stage.seeds {
            b.push(image(
                out,
                &format!("validation_rho_seed_{}.png", seed.seed),
                &format!("Fig. 12a analogue, seed {}", seed.seed),
                &chart_rho_seed(seed, v),
            )?);
        }
    }
    let mut header = vec!["ρ".to_string(), "MDEM F_wall/(K2R²)".into()];
    header.extend(DemLaw::ALL.map(|l| format!("{} DEM/MDEM − 1", l.name())));
    let mut rows = Vec::new();
    for (k, rho) in RHO_TARGETS.into_iter().enumerate() {
        let Some(f) = all_seeds(stage, |s| s.mdem.force.at(rho)) else {
            continue;
        };
        let mut row = vec![format!("{rho}"), format!("{:.3}", stats(&f).0)];
        for law in DemLaw::ALL {
            row.push(
                match all_seeds(stage, |s| law_of(s, law).agreement.rel_diff[k]) {
                    None => "–".into(),
                    Some(d) if several => {
                        let (m, lo, hi) = stats(&d);
                        format!("{} ({}, {})", percent(m), percent(lo), percent(hi))
                    }
                    Some(d) => percent(d[0]),
                },
            );
        }
        rows.push(row);
    }
    b.push(Block::Table(header, rows));
    let mut header = vec!["law".to_string(), "valid to ρ".into()];
    if several {
        header.extend(stage.seeds.iter().map(|s| format!("seed {}", s.seed)));
    }
    let rows = DemLaw::ALL
        .into_iter()
        .map(|law| {
            let mut row = vec![law.name().to_string()];
            let ends = stage
                .seeds
                .iter()
                .all(|s| law_of(s, law).agreement.to_the_end);
            row.push(valid_cell(
                valid_from_max(stage, law).zip(valid_to_min(stage, law)),
                ends,
                v.valid_from,
            ));
            if several {
                row.extend(stage.seeds.iter().map(|s| {
                    let a = &law_of(s, law).agreement;
                    valid_cell(a.valid, a.to_the_end, v.valid_from)
                }));
            }
            row
        })
        .collect();
    b.push(Block::Paragraph(format!(
        "Valid to ρ: scanning up from ρ = {1}, the density where |DEM/MDEM − 1| of the wall force leaves the band of ±{0} once the law is within it (\"within from\": where it came within, when above ρ = {1}); the smallest over the seeds, ≥: within to the end of both curves.",
        v.within, v.valid_from
    )));
    b.push(Block::Table(header, rows));
    let mut rows = Vec::new();
    let overlap = |c: &dyn Fn(&SeedRun) -> &CurveSet| {
        let hm = all_seeds(stage, |s| c(s).h_max.at(OVERLAP_RHO)).map(|x| stats(&x).0);
        let ha = all_seeds(stage, |s| c(s).h_av.at(OVERLAP_RHO)).map(|x| stats(&x).0);
        let show = |x: Option<f64>| x.map_or("–".into(), |x| format!("{x:.3}"));
        (show(hm), show(ha))
    };
    let (hm, ha) = overlap(&|s| &s.mdem);
    rows.push(vec!["MDEM".into(), hm, ha, "–".into()]);
    for law in DemLaw::ALL {
        let (hm, ha) = overlap(&|s| &law_of(s, law).curves);
        let paper = match law {
            DemLaw::Storakers => PAPER_OVERLAPS_EQ14,
            _ => PAPER_OVERLAPS_EQ10,
        };
        let eq = if law == DemLaw::Storakers { 14 } else { 10 };
        rows.push(vec![
            format!("DEM, {}", law.name()),
            hm,
            ha,
            format!("{:.2} / {:.2} (Eq. {eq})", paper.0, paper.1),
        ]);
    }
    b.push(Block::Paragraph(format!(
        "Overlaps at ρ = {OVERLAP_RHO} (walls by the mirror convention h = 2δ), beside the paper's for its 15-sphere packing:"
    )));
    b.push(Block::Table(
        ["", "h_max/R", "h_av/R", "paper h_max/R / h_av/R"]
            .map(String::from)
            .to_vec(),
        rows,
    ));
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use densify_fem::runs::mdem::execute;
    use densify_fem::runs::reuse::{find_reference, inputs_hash, reference_dir};

    /// The committed configs' reference runs are what this code computes:
    /// the first state of each, recomputed from its inputs (7–8 s each),
    /// matches its `curve.csv` row in the physical columns to 1e-4
    /// relative (the contacts exactly). References are found by their
    /// inputs' hash, which does not see the code, so this is what fails
    /// when a change of the model or the solver leaves them stale (a change
    /// that acts only at higher density passes it; docs/design.md §11). The
    /// drag's and the pins' diagnostics and the Newton counts are left out:
    /// another machine's vector width may move them by the solver's
    /// tolerance, not by a change of the model.
    #[test]
    fn the_committed_references_reproduce_their_first_state() {
        const COLUMNS: [&str; 8] = [
            "rho",
            "F_wall_over_K2R2",
            "h_max_over_R",
            "h_av_over_R",
            "contacts",
            "max_penetration_over_R",
            "t",
            "F_wall_N",
        ];
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let scratch = tempfile::tempdir().unwrap();
        let first_row = |path: &std::path::Path| {
            let rows = densify_fem::output::read_columns(path, &COLUMNS)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            rows.into_iter()
                .next()
                .unwrap_or_else(|| panic!("{}: no state", path.display()))
        };
        for name in ["lead", "copper"] {
            let path = root.join(format!("calibration/{name}.toml"));
            let config = CalibrationConfig::read(&path).unwrap();
            for &seed in &config.validation.seeds {
                let (run, _) = mdem_run_of(&config, seed, scratch.path()).unwrap();
                let hash = inputs_hash(&run).unwrap();
                let found = find_reference(&reference_dir(), &hash).unwrap_or_else(|| {
                    panic!("{name} seed {seed}: no reference run with inputs hash {hash}")
                });
                let reference = first_row(&found.join("curve.csv"));
                let one_state = MdemRun {
                    rho_max: reference[0],
                    checkpoint: false,
                    out: scratch.path().join(format!("{name}_{seed}")),
                    ..run
                };
                let summary = execute(&one_state, &mut |_, _| {}).unwrap();
                assert!(
                    summary.completed && summary.states == 1,
                    "{}",
                    found.display()
                );
                let again = first_row(&one_state.out.join("curve.csv"));
                for ((column, a), b) in COLUMNS.iter().zip(&again).zip(&reference) {
                    let tolerance = match *column {
                        "contacts" => 0.0,
                        _ => 1e-4 * b.abs(),
                    };
                    assert!(
                        (a - b).abs() <= tolerance,
                        "{}: the first state's {column} is {a:e} here, {b:e} in the reference: the reference is stale (recompute it, docs/design.md §11)",
                        found.display()
                    );
                }
            }
        }
    }

    /// The committed configs' validation runs are committed: each seed of
    /// `calibration/lead.toml` (the worked example) and of
    /// `calibration/copper.toml` (the new material) has a reference run of
    /// the same inputs (without it the calibration would compute a
    /// 15-sphere MDEM for hours).
    #[test]
    fn the_committed_configs_validation_runs_are_committed_references() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for name in ["lead", "copper"] {
            let path = root.join(format!("calibration/{name}.toml"));
            let config = CalibrationConfig::read(&path).unwrap();
            assert!(config.validation.enabled && !config.validation.seeds.is_empty());
            for &seed in &config.validation.seeds {
                let (run, _) = mdem_run_of(&config, seed, std::path::Path::new("unused")).unwrap();
                let hash = inputs_hash(&run).unwrap();
                let found = find_reference(&reference_dir(), &hash).unwrap_or_else(|| {
                    panic!("{name} seed {seed}: no reference run with inputs hash {hash}")
                });
                let start = std::fs::read_to_string(found.join("start_packing.csv")).unwrap();
                assert_eq!(
                    start,
                    densify_dem::packing_file::to_text(&run.packing, "start").unwrap(),
                    "{name} seed {seed}: {}",
                    found.display()
                );
                let run_json: Value =
                    serde_json::from_str(&std::fs::read_to_string(found.join("run.json")).unwrap())
                        .unwrap();
                assert_eq!(
                    run_json["completed"],
                    Value::Bool(true),
                    "{}",
                    found.display()
                );
            }
        }
    }
}
