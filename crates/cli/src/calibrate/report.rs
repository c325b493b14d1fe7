//! The calibration's `summary.json`, plots and report (Markdown and HTML).
//!
//! # summary.json (stable keys)
//! * `name`, `material` {`name`, `file`}
//! * `power_fit` {`K2`, `n2`, `eps_min`, `eps_max`, `rms_log_residual`}
//! * `mesh` {`level`, `origin` (`gmsh` | `committed`), `file`}
//! * `fe.<cell>` {`completed`, `h_over_R_reached`, `steps`, `newton_iterations`,
//!   `max_penetration_over_R`, `F_over_K2R2` {`0.1` … `0.6`: FE force at that h/R}}
//! * `fe.bcc-hydro.bcc`: `densify_fem::bcc::BccSummary` (secondary-contact
//!   onset by FE and by criterion (7), primary and face forces FE against the
//!   law at ρ = 0.8 and 0.9)
//! * `fit` {`coefficients`, `std_errors`, `paper` (Eq. 11 at n2): each keyed
//!   `alpha1` … `alpha2`; `rms_rel`, `max_rel` keyed `simple`, `die`, `hydro`;
//!   `gamma1_delta1_correlation`, `iterations`, `cost`}
//! * `dem` {`start_rho` {`mean`, `min`, `max`}, and per law (`fitted`,
//!   `paper`, `storakers`): `rho_reached_min`, `capped`, `at.<ρ>` for ρ = 0.8,
//!   0.85, 0.9: mean and standard deviation over the seeds of
//!   `F_wall_over_K2R2`, `h_max_pair_over_R`, `h_av_pair_over_R`}
//! * `timings_s` {one key per stage, `total`} (not part of drift checks)

use super::config::DemCheck;
use super::document::Block;
use super::stages::{DemLaw, DemRun};
use crate::plot::{LineChart, Series, Style};
use densify_fit::{Calibration, Case, CurveRow};
use densify_law::HarthongCoefficients;
use serde_json::{json, Map, Value};
use std::path::Path;

/// h/R values at which FE forces are reported.
pub const H_TARGETS: [f64; 6] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];

/// Linear interpolation of a curve (x ascending) at `x`; `None` outside it.
pub fn interpolate(points: &[(f64, f64)], x: f64) -> Option<f64> {
    let i = points.windows(2).position(|w| w[0].0 <= x && x <= w[1].0)?;
    let ((x0, y0), (x1, y1)) = (points[i], points[i + 1]);
    Some(if x1 > x0 {
        y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    } else {
        y0
    })
}

/// FE force at each target h/R, as a JSON object keyed by the h/R.
pub fn forces_at_targets(points: &[(f64, f64)]) -> Value {
    let mut m = Map::new();
    for x in H_TARGETS {
        if let Some(f) = interpolate(points, x) {
            m.insert(format!("{x}"), json!(f));
        }
    }
    Value::Object(m)
}

/// The coefficients keyed by name.
pub fn keyed(c: &HarthongCoefficients) -> Value {
    let mut m = Map::new();
    for (n, v) in HarthongCoefficients::NAMES.iter().zip(c.to_array()) {
        m.insert((*n).to_string(), json!(v));
    }
    Value::Object(m)
}

/// The `fit` section of the summary.
pub fn fit_summary(cal: &Calibration) -> Value {
    let mut std = Map::new();
    for (n, v) in HarthongCoefficients::NAMES.iter().zip(cal.std_errors) {
        std.insert((*n).to_string(), json!(v));
    }
    let per_case = |f: fn(&densify_fit::CaseStats) -> f64| {
        Value::Object(
            cal.cases
                .iter()
                .map(|c| (c.case.name().to_string(), json!(f(c))))
                .collect(),
        )
    };
    json!({
        "coefficients": keyed(&cal.coefficients),
        "std_errors": std,
        "paper": keyed(&HarthongCoefficients::paper(cal.n2)),
        "rms_rel": per_case(|c| c.rms_rel),
        "max_rel": per_case(|c| c.max_rel),
        "gamma1_delta1_correlation": cal.correlation[2][3],
        "iterations": cal.iterations,
        "cost": cal.cost,
    })
}

/// The plot of one SC case: FE, fitted law, paper law and Storåkers.
pub fn case_chart(rows: &[CurveRow], case: Case, n2: f64) -> LineChart {
    let rows: Vec<&CurveRow> = rows.iter().filter(|r| r.case == case).collect();
    let pick = |f: &dyn Fn(&CurveRow) -> Option<f64>| {
        rows.iter()
            .filter_map(|r| f(r).map(|y| (r.x, y)))
            .collect::<Vec<_>>()
    };
    LineChart {
        title: format!("SC {} (n2 = {n2:.3})", case.name()),
        x_label: "h/R".into(),
        y_label: "F/(K2 R²)".into(),
        series: vec![
            Series::new("FE", pick(&|r| Some(r.fe)), Style::Markers),
            Series::new("fitted law (Eq. 10)", pick(&|r| r.fitted), Style::Line),
            Series::new("paper law (Eq. 10, 11)", pick(&|r| r.paper), Style::Dashed),
            Series::new(
                "Storåkers (Eq. 14)",
                pick(&|r| Some(r.storakers)),
                Style::Dashed,
            ),
        ],
    }
}

/// All SC FE curves with the fitted law: the report's main plot.
pub fn main_chart(rows: &[CurveRow], name: &str) -> LineChart {
    let mut series = Vec::new();
    for case in Case::ALL {
        let fe: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.case == case)
            .map(|r| (r.x, r.fe))
            .collect();
        if fe.is_empty() {
            continue;
        }
        let fitted = rows
            .iter()
            .filter(|r| r.case == case)
            .filter_map(|r| r.fitted.map(|f| (r.x, f)))
            .collect();
        series.push(Series::new(
            format!("FE {}", case.name()),
            fe,
            Style::Markers,
        ));
        series.push(Series::new(
            format!("fitted {}", case.name()),
            fitted,
            Style::Line,
        ));
    }
    LineChart {
        title: format!("{name}: FE unit cells and the fitted law"),
        x_label: "h/R".into(),
        y_label: "F/(K2 R²)".into(),
        series,
    }
}

/// The report's BCC section (paper §4, Figs. 8 and 10a): contact forces of
/// the FE cell against the law, and the onset of the secondary contacts.
pub fn bcc_blocks(run_dir: &Path, summary: &Value, out: &Path) -> Result<Vec<Block>, String> {
    use densify_fem::bcc::COLUMNS;
    let path = run_dir.join("curve.csv");
    let rows = densify_fem::output::read_columns(&path, &COLUMNS[..9])
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let col = |k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
    let contacts = LineChart {
        title: "BCC hydrostatic: contact forces".into(),
        x_label: "relative density ρ".into(),
        y_label: "F/(K2 R²)".into(),
        series: vec![
            Series::new("FE primary", col(3), Style::Markers),
            Series::new("FE secondary", col(4), Style::Markers),
            Series::new("law primary (Eq. 10, 11)", col(5), Style::Line),
            Series::new("law secondary (criterion 7)", col(6), Style::Dashed),
        ],
    };
    let face = LineChart {
        title: "BCC hydrostatic: force on a face of the cubic cell".into(),
        x_label: "relative density ρ".into(),
        y_label: "F_face/(K2 R²)".into(),
        series: vec![
            Series::new("FE", col(7), Style::Markers),
            Series::new("law (Eq. 10, 11)", col(8), Style::Line),
        ],
    };
    let onset = match summary["secondary_onset_fe"]["rho"].as_f64() {
        Some(r) => format!("the FE secondary contact carries load from ρ = {r:.3}"),
        None => "the FE secondary contact never carries load".into(),
    };
    let mut table = Vec::new();
    for (name, key) in [("primary", "primary"), ("cell face", "face")] {
        for c in summary[key].as_array().into_iter().flatten() {
            table.push(vec![
                name.to_string(),
                format!("{}", c["rho"].as_f64().unwrap_or(f64::NAN)),
                num(c["fe"].as_f64().unwrap_or(f64::NAN)),
                num(c["law"].as_f64().unwrap_or(f64::NAN)),
                format!(
                    "{:+.1} %",
                    100.0 * c["relative_difference"].as_f64().unwrap_or(f64::NAN)
                ),
            ]);
        }
    }
    Ok(vec![
        Block::Heading(2, "BCC hydrostatic cell (paper §4)".into()),
        Block::Paragraph(format!(
            "Eighth sphere between the (1,1,1) plane of the 8 nearest neighbours and the axis planes of the 6 second neighbours, all moving with the lattice. By criterion (7) the secondary contact appears at ρ = {:.3} (> 1); {onset}.",
            summary["secondary_onset_criterion_rho"].as_f64().unwrap_or(f64::NAN)
        )),
        Block::Table(["force", "ρ", "FE", "law", "FE − law"].map(String::from).to_vec(), table),
        image(out, "bcc_contacts.png", "BCC contact forces against density", &contacts)?,
        image(out, "bcc_face.png", "BCC cubic-cell face force against density", &face)?,
    ])
}

/// Densities at which the DEM check is summarised.
pub const RHO_TARGETS: [f64; 3] = [0.8, 0.85, 0.9];

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// DEM quantities of one law at density `rho`, one value per seed that
/// reached it: (F_wall/(K2R²), h_max/R, h_av/R) of sphere–sphere contacts.
fn dem_at(runs: &[&DemRun], rho: f64) -> Vec<[f64; 3]> {
    runs.iter()
        .filter_map(|r| {
            let rec = densify_dem::output::at_density(&r.records, rho)?;
            Some([
                rec.wall_force / r.force_scale,
                rec.h_max_pair,
                rec.h_av_pair,
            ])
        })
        .collect()
}

/// The `dem` section of the summary.
pub fn dem_summary(runs: &[DemRun]) -> Value {
    let starts: Vec<f64> = runs
        .iter()
        .filter(|r| r.law == DemLaw::Fitted)
        .map(|r| r.start_rho)
        .collect();
    let (mean, _) = mean_sd(&starts);
    let mut m = Map::new();
    m.insert(
        "start_rho".into(),
        json!({"mean": mean, "min": starts.iter().cloned().fold(f64::INFINITY, f64::min),
               "max": starts.iter().cloned().fold(f64::NEG_INFINITY, f64::max)}),
    );
    for law in DemLaw::ALL {
        let of_law: Vec<&DemRun> = runs.iter().filter(|r| r.law == law).collect();
        let mut at = Map::new();
        for rho in RHO_TARGETS {
            let v = dem_at(&of_law, rho);
            if v.len() < of_law.len() {
                continue; // not every seed reached this density
            }
            let col = |k: usize| mean_sd(&v.iter().map(|x| x[k]).collect::<Vec<_>>());
            let (f, f_sd) = col(0);
            let (hm, hm_sd) = col(1);
            let (ha, ha_sd) = col(2);
            at.insert(
                format!("{rho}"),
                json!({"F_wall_over_K2R2": f, "F_wall_sd": f_sd, "h_max_pair_over_R": hm, "h_max_sd": hm_sd,
                       "h_av_pair_over_R": ha, "h_av_sd": ha_sd}),
            );
        }
        let reached = of_law
            .iter()
            .filter_map(|r| r.records.last().map(|x| x.rho))
            .fold(f64::INFINITY, f64::min);
        m.insert(
            law.name().into(),
            json!({"rho_reached_min": reached, "capped": of_law.iter().map(|r| r.capped).sum::<usize>(), "at": at}),
        );
    }
    Value::Object(m)
}

/// The mean wall-force curve of each law over its seeds, on a common ρ grid.
fn dem_chart(runs: &[DemRun]) -> LineChart {
    let lo = runs
        .iter()
        .filter_map(|r| r.records.first().map(|x| x.rho))
        .fold(0.0, f64::max);
    let hi = runs
        .iter()
        .filter_map(|r| r.records.last().map(|x| x.rho))
        .fold(1.0, f64::min);
    let grid: Vec<f64> = (0..=60).map(|i| lo + (hi - lo) * i as f64 / 60.0).collect();
    let series = DemLaw::ALL
        .iter()
        .map(|&law| {
            let of_law: Vec<&DemRun> = runs.iter().filter(|r| r.law == law).collect();
            let pts = grid
                .iter()
                .filter_map(|&rho| {
                    let v = dem_at(&of_law, rho);
                    (v.len() == of_law.len() && !v.is_empty())
                        .then(|| (rho, mean_sd(&v.iter().map(|x| x[0]).collect::<Vec<_>>()).0))
                })
                .collect();
            let style = if law == DemLaw::Fitted {
                Style::Line
            } else {
                Style::Dashed
            };
            Series::new(format!("DEM, {} law", law.name()), pts, style)
        })
        .collect();
    LineChart {
        title: "DEM random packings, hydrostatic: mean wall force".into(),
        x_label: "relative density ρ".into(),
        y_label: "F_wall/(K2 R²)".into(),
        series,
    }
}

/// The report's DEM section.
pub fn dem_blocks(runs: &[DemRun], check: &DemCheck, out: &Path) -> Result<Vec<Block>, String> {
    let summary = dem_summary(runs);
    let mut rows = Vec::new();
    for law in DemLaw::ALL {
        for rho in RHO_TARGETS {
            let a = &summary[law.name()]["at"][format!("{rho}")];
            if a.is_null() {
                continue;
            }
            let pm = |k: &str, sd: &str| {
                format!(
                    "{:.3} ± {:.3}",
                    a[k].as_f64().unwrap_or(f64::NAN),
                    a[sd].as_f64().unwrap_or(f64::NAN)
                )
            };
            rows.push(vec![
                law.name().to_string(),
                format!("{rho}"),
                pm("F_wall_over_K2R2", "F_wall_sd"),
                pm("h_max_pair_over_R", "h_max_sd"),
                pm("h_av_pair_over_R", "h_av_sd"),
            ]);
        }
    }
    Ok(vec![
        Block::Heading(2, "DEM check (paper §5, Fig. 12)".into()),
        Block::Paragraph(format!(
            "{} random packings of {} spheres of radius {} mm (seeds {:?}) in a box of walls, jammed start at ρ = {:.3} on average, compacted hydrostatically to ρ = {} with the fitted law, the paper's law and Storåkers'. Mean ± standard deviation over the seeds; the paper's 15-sphere packing gave at ρ = 0.85 h_max/R = 0.40 (Eq. 10) and 0.44 (Eq. 14), h_av/R = 0.22 and 0.24.",
            check.seeds.len(),
            check.spheres,
            check.radius,
            check.seeds,
            summary["start_rho"]["mean"].as_f64().unwrap_or(f64::NAN),
            check.rho_max
        )),
        Block::Table(
            ["law", "ρ", "F_wall/(K2R²)", "h_max/R", "h_av/R"].map(String::from).to_vec(),
            rows,
        ),
        image(out, "dem.png", "DEM wall force against density for the three laws", &dem_chart(runs))?,
    ])
}

/// Number formatting for tables.
pub fn num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e-3 && v.abs() < 1e4 {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

/// The coefficient table: fitted, standard error, paper (Eq. 11), ratio.
pub fn coefficient_table(cal: &Calibration) -> Block {
    let paper = HarthongCoefficients::paper(cal.n2).to_array();
    let rows = HarthongCoefficients::NAMES
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let fitted = cal.coefficients.to_array()[i];
            vec![
                (*n).to_string(),
                num(fitted),
                cal.std_errors[i].map_or("held".into(), num),
                num(paper[i]),
                num(fitted / paper[i]),
            ]
        })
        .collect();
    Block::Table(
        [
            "coefficient",
            "fitted",
            "std. error",
            &format!("paper Eq. 11 (n2 = {:.3})", cal.n2),
            "fitted / paper",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// Per-case fit errors.
pub fn error_table(cal: &Calibration) -> Block {
    let rows = cal
        .cases
        .iter()
        .map(|c| {
            vec![
                c.case.name().to_string(),
                c.points.to_string(),
                format!("{:.4}", c.x_max),
                format!("{:.2} %", 100.0 * c.rms_rel),
                format!("{:.2} %", 100.0 * c.max_rel),
            ]
        })
        .collect();
    Block::Table(
        [
            "case",
            "points",
            "max h/R",
            "RMS rel. error",
            "max rel. error",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// Write a chart as PNG in `dir`, returning the image block for the report.
pub fn image(dir: &Path, file: &str, caption: &str, chart: &LineChart) -> Result<Block, String> {
    chart.write_png(&dir.join(file), 900, 600)?;
    Ok(Block::Image {
        caption: caption.to_string(),
        file: file.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_linear_and_bounded() {
        let pts = [(0.0, 0.0), (0.2, 1.0), (0.4, 3.0)];
        assert_eq!(interpolate(&pts, 0.1), Some(0.5));
        assert!((interpolate(&pts, 0.3).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(interpolate(&pts, 0.4), Some(3.0));
        assert_eq!(interpolate(&pts, 0.5), None);
        let f = forces_at_targets(&pts);
        assert_eq!(f["0.1"], json!(0.5));
        assert!(f.get("0.5").is_none());
    }

    #[test]
    fn keyed_coefficients_round_trip() {
        let c = HarthongCoefficients::paper(0.24);
        let v = keyed(&c);
        let back: HarthongCoefficients = serde_json::from_value(v).unwrap();
        assert_eq!(back, c);
    }
}
