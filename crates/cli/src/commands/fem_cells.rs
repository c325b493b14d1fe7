//! The validation cells of `densify fem` (paper §4–5): PNG plots of a run's
//! curves and the random plane-set generator.
//!
//! * [`write_plots`] (called after every `densify fem run`): by the `cell` of
//!   `run.json`, `force.png` (SC cells: F/(K2R²) against h/R, FE and Eq. 10),
//!   `bcc_contacts.png` and `bcc_face.png` (BCC: primary and secondary
//!   contact forces, and the face force of the cubic cell, FE and Eq. 10
//!   with criterion 7, against ρ), `random_planes_initial.png` and
//!   `random_planes_far.png` (random planes: the initial contacts' min, mean
//!   and max beside Eq. 10, and the far contacts FE and Eq. 10, against ρ).
//! * [`random_planes`]: `densify fem random-planes --seed S -o FILE` writes a
//!   plane set (`densify_fem::random_planes::generate`) as the TOML a model's
//!   `planes_file` reads.

use crate::plot::{LineChart, Series, Style};
use crate::CliError;
use densify_fem::output::read_columns;
use densify_fem::random_planes::{generate, PlaneSetParams};
use std::path::{Path, PathBuf};

/// Arguments of `densify fem random-planes`.
#[derive(clap::Args)]
pub struct RandomPlanesArgs {
    /// Seed of the ChaCha8 generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output TOML (a model's planes_file).
    #[arg(short, long, default_value = "data/random_planes.toml")]
    pub out: PathBuf,
    /// Sphere radius the distances are written for, mm.
    #[arg(long, default_value_t = 5.0)]
    pub radius: f64,
    /// Plane distances / R of the far neighbours (each > 1).
    #[arg(long, value_delimiter = ',', default_value = "1.06,1.08")]
    pub far: Vec<f64>,
}

/// `densify fem random-planes`.
pub fn random_planes(a: RandomPlanesArgs) -> Result<(), CliError> {
    if !(a.radius > 0.0 && a.radius.is_finite()) {
        return Err(CliError::input(format!(
            "--radius {}: must be a finite number > 0",
            a.radius
        )));
    }
    let params = PlaneSetParams {
        far_distances: a.far.clone(),
        ..PlaneSetParams::default()
    };
    let set = generate(a.seed, &params).map_err(CliError::input)?;
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| CliError::failed(format!("{}: {e}", dir.display())))?;
    }
    std::fs::write(&a.out, set.to_toml(a.radius))
        .map_err(|e| CliError::failed(format!("{}: {e}", a.out.display())))?;
    println!(
        "seed {}: {} touching planes (smallest angle {:.3}°, |sum n| = {:.4}), far planes at {:?} R in gaps of {:?}°",
        set.seed,
        set.params.touching,
        set.min_separation_deg,
        set.touching_imbalance,
        set.params.far_distances,
        set.gap_deg.iter().map(|g| (g * 100.0).round() / 100.0).collect::<Vec<_>>()
    );
    println!("wrote {}", a.out.display());
    Ok(())
}

fn column_pairs(csv: &Path, x: &str, ys: &[&str]) -> Result<Vec<Vec<(f64, f64)>>, String> {
    let mut names = vec![x];
    names.extend_from_slice(ys);
    let rows = read_columns(csv, &names).map_err(|e| format!("{}: {e:?}", csv.display()))?;
    Ok((1..names.len())
        .map(|k| rows.iter().map(|r| (r[0], r[k])).collect())
        .collect())
}

fn chart(
    title: &str,
    x: &str,
    y: &str,
    series: Vec<Series>,
    path: &Path,
) -> Result<PathBuf, String> {
    LineChart {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series,
    }
    .write_png(path, 900, 600)?;
    Ok(path.to_path_buf())
}

/// The PNG plots of the run in `dir` (module docs); returns the files written.
pub fn write_plots(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let run_json = dir.join("run.json");
    let text =
        std::fs::read_to_string(&run_json).map_err(|e| format!("{}: {e}", run_json.display()))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", run_json.display()))?;
    let cell = json["cell"].as_str().unwrap_or_default().to_string();
    let csv = dir.join("curve.csv");
    let fk = "F / (K2 R²)";
    match cell.as_str() {
        "bcc-hydro" => {
            let c = column_pairs(
                &csv,
                "rho",
                &[
                    "F_primary_over_K2R2",
                    "F_primary_law_over_K2R2",
                    "F_secondary_over_K2R2",
                    "F_secondary_law_over_K2R2",
                    "F_face_over_K2R2",
                    "F_face_law_over_K2R2",
                ],
            )?;
            let s = |l: &str, k: usize, st| Series::new(l, c[k].clone(), st);
            Ok(vec![
                chart(
                    "BCC hydrostatic: one contact (paper Fig. 8)",
                    "relative density ρ",
                    fk,
                    vec![
                        s("primary, FE", 0, Style::Markers),
                        s("primary, Eq. 10", 1, Style::Line),
                        s("secondary, FE", 2, Style::Markers),
                        s("secondary, Eq. 10 + criterion (7)", 3, Style::Dashed),
                    ],
                    &dir.join("bcc_contacts.png"),
                )?,
                chart(
                    "BCC hydrostatic: force on a face of the cubic cell (paper Fig. 10a)",
                    "relative density ρ",
                    fk,
                    vec![
                        s("FE", 4, Style::Markers),
                        s("Eq. 10 + criterion (7)", 5, Style::Line),
                    ],
                    &dir.join("bcc_face.png"),
                )?,
            ])
        }
        "random-planes" => {
            let header =
                std::fs::read_to_string(&csv).map_err(|e| format!("{}: {e}", csv.display()))?;
            let far: Vec<String> = header
                .lines()
                .next()
                .unwrap_or_default()
                .split(',')
                .filter(|h| h.ends_with("_law_over_K2R2") && !h.starts_with("F_initial"))
                .map(|h| {
                    h.trim_start_matches("F_")
                        .trim_end_matches("_law_over_K2R2")
                        .to_string()
                })
                .collect();
            let c = column_pairs(
                &csv,
                "rho",
                &[
                    "F_initial_min_over_K2R2",
                    "F_initial_mean_over_K2R2",
                    "F_initial_max_over_K2R2",
                    "F_initial_law_over_K2R2",
                ],
            )?;
            let first = chart(
                "Random planes: initial contacts (paper Fig. 11a)",
                "relative density ρ",
                fk,
                vec![
                    Series::new("FE min", c[0].clone(), Style::Dashed),
                    Series::new("FE mean", c[1].clone(), Style::Markers),
                    Series::new("FE max", c[2].clone(), Style::Dashed),
                    Series::new("Eq. 10", c[3].clone(), Style::Line),
                ],
                &dir.join("random_planes_initial.png"),
            )?;
            let mut series = Vec::new();
            for name in &far {
                let fe = format!("F_{name}_over_K2R2");
                let law = format!("F_{name}_law_over_K2R2");
                let c = column_pairs(&csv, "rho", &[&fe, &law])?;
                series.push(Series::new(
                    format!("{name}, FE"),
                    c[0].clone(),
                    Style::Markers,
                ));
                series.push(Series::new(
                    format!("{name}, Eq. 10 + criterion (7)"),
                    c[1].clone(),
                    Style::Line,
                ));
            }
            let second = chart(
                "Random planes: secondary contacts (paper Fig. 11b)",
                "relative density ρ",
                fk,
                series,
                &dir.join("random_planes_far.png"),
            )?;
            Ok(vec![first, second])
        }
        _ => {
            let c = column_pairs(&csv, "h_over_R", &["F_over_K2R2", "paper_F_over_K2R2"])?;
            Ok(vec![chart(
                &format!("{cell}: one contact"),
                "h / R",
                fk,
                vec![
                    Series::new("FE", c[0].clone(), Style::Markers),
                    Series::new("Eq. 10 (paper coefficients)", c[1].clone(), Style::Line),
                ],
                &dir.join("force.png"),
            )?])
        }
    }
}

/// After `densify fem run`: the cell's summary lines and its plots
/// (a plotting failure is a warning: the run's files are written).
pub fn after_run(dir: &Path) {
    if let Ok(s) = densify_fem::bcc::BccSummary::from_run_dir(dir) {
        let onset = s.secondary_onset_fe.map_or("none".to_string(), |o| {
            format!("{:.4} (previous step {:.4})", o.rho, o.rho_before)
        });
        println!(
            "secondary contact onset: FE rho = {onset}, criterion (7) rho = {:.4}",
            s.secondary_onset_criterion_rho
        );
        for c in &s.primary {
            println!(
                "rho = {:.2}: primary F/(K2R^2) FE {:.4}, Eq. 10 {:.4} ({:+.1} %)",
                c.rho,
                c.fe,
                c.law,
                100.0 * c.relative_difference
            );
        }
    }
    let json = dir.join("random_planes.json");
    if let Ok(text) = std::fs::read_to_string(&json) {
        if let Ok(s) =
            serde_json::from_str::<densify_fem::random_planes::RandomPlanesSummary>(&text)
        {
            println!("rho0 = {:.4}, reached {:.4}", s.rho0, s.rho_reached);
            for f in &s.far {
                let fe = f.fe.map_or("none".to_string(), |o| {
                    format!("{:.4} (previous step {:.4})", o.rho, o.rho_before)
                });
                println!(
                    "far plane {} at {:.3} R: FE onset rho = {fe}, criterion (7) rho = {:.4}",
                    f.plane, f.distance_over_r, f.criterion_rho
                );
            }
            for sp in &s.spread {
                println!(
                    "rho = {:.2}: initial F/(K2R^2) min {:.4} mean {:.4} max {:.4} std {:.4}; Eq. 10 {:.4} ({:+.1} %)",
                    sp.rho, sp.min, sp.mean, sp.max, sp.std, sp.law, 100.0 * sp.relative_difference
                );
            }
            println!(
                "equilibrium: max |sum F n| / max F = {:.2e}, max |M| / (max F R) = {:.2e}, max |shift| / R = {:.2e}",
                s.max_net_force_over_max, s.max_moment_over_max_fr, s.max_shift_over_r
            );
        }
    }
    match write_plots(dir) {
        Ok(files) => {
            for f in files {
                println!("plot: {}", f.display());
            }
        }
        Err(e) => eprintln!("warning: plots not written: {e}"),
    }
}
