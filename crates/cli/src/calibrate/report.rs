//! The calibration's `summary.json`, plots and report (Markdown and HTML).
//!
//! # summary.json (stable keys)
//! * `name`, `material` {`name`, `file`}
//! * `power_fit` {`K2`, `n2`, `eps_min`, `eps_max`, `rms_log_residual`}
//! * `mesh` {`level`, `origin` (`gmsh` | `committed`), `file`}
//! * `fe.<cell>` {`completed`, `h_over_R_reached`, `steps`, `newton_iterations`,
//!   `max_penetration_over_R`, `min_scaled_jacobian_end` (smallest scaled
//!   Jacobian of the last converged state), `F_over_K2R2` {`0.1` … `1`: FE
//!   force at that h/R, where the curve reaches it}, and for the die and
//!   hydrostatic cells `F_over_K2R2_at_rho` {`0.7`, `0.8`, `0.9`, `0.95`}}
//! * `fe.bcc-hydro.bcc`: `densify_fem::bcc::BccSummary` (secondary-contact
//!   onset by FE and by criterion (7), primary and face forces FE against the
//!   law at ρ = 0.8 and 0.9)
//! * `fit` {`coefficients`, `std_errors`, `paper` (Eq. 11 at n2): each keyed
//!   `alpha1` … `alpha2`; `rms_rel`, `max_rel` keyed `simple`, `die`, `hydro`
//!   (fitted law on the fitted FE points); `paper_law` {`rms_rel`, `max_rel`:
//!   the same for Eq. 10 with Eq. 11 at n2, same points}; `rms_rel_by_bin`
//!   {case: {`0-0.2`, `0.2-0.4`, …, `0.8-1`: fitted RMS over that h/R bin}};
//!   `correlation` {`alpha1_beta1`, … one key per pair of fitted
//!   coefficients}; `gamma1_delta1_correlation`, `iterations`, `cost`;
//!   `delta1_held` {the fit with δ1 held at 8: `coefficients`, `std_errors`
//!   (`delta1` null), `correlation`, `rms_rel`, `max_rel`, `iterations`,
//!   `cost`}, absent when the main fit held δ1}
//! * `dem` {`start_rho` {`mean`, `min`, `max`}, and per law (`fitted`,
//!   `paper`, `storakers`): `rho_reached_min`, `capped`, `at.<ρ>` for ρ = 0.8,
//!   0.85, 0.9: mean and standard deviation over the seeds of
//!   `F_wall_over_K2R2`, `h_max_pair_over_R`, `h_av_pair_over_R`}
//! * `validation` (when the stage ran): the DEM of the three laws against
//!   MDEM of the same packings, keys in docs/design.md §11
//!   (crates/cli/src/calibrate/validation.rs)
//! * `timings_s` {one key per stage, `total`} (not part of drift checks)

use super::config::DemCheck;
use super::document::Block;
use super::stages::{DemLaw, DemRun};
use crate::plot::{
    group_colour, law_series, law_style_keys, round_label, LineChart, Series, Style, GREY,
};
use densify_fit::{Calibration, Case, CaseStats, CurveRow, PowerDecayCalibration, RMS_TARGET};
use densify_law::{HarthongCoefficients, PowerDecayCoefficients};
use serde_json::{json, Map, Value};
use std::path::Path;

/// h/R values at which FE forces are reported.
pub const H_TARGETS: [f64; 10] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];

/// Relative densities at which the FE forces of the bounded cells (die,
/// hydrostatic) are reported as well.
pub const FE_RHO_TARGETS: [f64; 4] = [0.7, 0.8, 0.9, 0.95];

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

/// The force of a curve `(x, F)` (x ascending) at each target x inside it,
/// as a JSON object keyed by the target ([`H_TARGETS`] for x = h/R,
/// [`FE_RHO_TARGETS`] for x = ρ).
pub fn forces_at_targets(points: &[(f64, f64)], targets: &[f64]) -> Value {
    let mut m = Map::new();
    for &x in targets {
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

/// The `fit` section of the summary (module docs).
pub fn fit_summary(cal: &Calibration) -> Value {
    let mut m = fit_core(cal);
    let per_case = |f: fn(&CaseStats) -> f64| case_map(cal, f);
    m.insert("paper".into(), keyed(&HarthongCoefficients::paper(cal.n2)));
    m.insert(
        "paper_law".into(),
        json!({"rms_rel": per_case(|c| c.paper_rms_rel), "max_rel": per_case(|c| c.paper_max_rel)}),
    );
    let bins: Map<String, Value> = cal
        .cases
        .iter()
        .map(|c| {
            let b: Map<String, Value> = c
                .bins
                .iter()
                .map(|b| (b.label(), json!(b.rms_rel)))
                .collect();
            (c.case.name().to_string(), Value::Object(b))
        })
        .collect();
    m.insert("rms_rel_by_bin".into(), Value::Object(bins));
    m.insert(
        "gamma1_delta1_correlation".into(),
        json!(cal.correlation[2][3]),
    );
    if let Some(h) = cal.delta1_held.as_deref() {
        m.insert("delta1_held".into(), Value::Object(fit_core(h)));
    }
    Value::Object(m)
}

/// The `fit.power_decay` section: the `power-decay` form's coefficients,
/// standard errors, correlations and per-case errors (keys as Eq. 10's).
pub fn power_decay_summary(pd: &PowerDecayCalibration) -> Value {
    let names = PowerDecayCoefficients::NAMES;
    let values = pd.coefficients.to_array();
    let mut coefficients = Map::new();
    let mut std = Map::new();
    let mut corr = Map::new();
    for i in 0..names.len() {
        coefficients.insert(names[i].into(), json!(values[i]));
        std.insert(names[i].into(), json!(pd.std_errors[i]));
        for j in i + 1..names.len() {
            if let Some(c) = pd.correlation[i][j] {
                corr.insert(format!("{}_{}", names[i], names[j]), json!(c));
            }
        }
    }
    let per_case = |f: fn(&CaseStats) -> f64| -> Value {
        pd.cases
            .iter()
            .map(|c| (c.case.name().to_string(), json!(f(c))))
            .collect::<Map<_, _>>()
            .into()
    };
    json!({
        "form": densify_law::LawForm::PowerDecay.name(),
        "form_version": densify_law::LawForm::PowerDecay.version(),
        "coefficients": coefficients,
        "std_errors": std,
        "correlation": corr,
        "rms_rel": per_case(|c| c.rms_rel),
        "max_rel": per_case(|c| c.max_rel),
        "iterations": pd.iterations,
        "cost": pd.cost,
        "condition_number": pd.condition_number,
    })
}

/// The `power-decay` coefficients with their standard errors.
pub fn power_decay_coefficient_table(pd: &PowerDecayCalibration) -> Block {
    let values = pd.coefficients.to_array();
    let rows = PowerDecayCoefficients::NAMES
        .iter()
        .enumerate()
        .map(|(i, n)| {
            vec![
                (*n).to_string(),
                num(values[i]),
                pd.std_errors[i].map_or("–".into(), num),
                pd.std_errors[i].map_or("–".into(), |se| num(se / values[i].abs())),
                if pd.determined(i) {
                    "yes".into()
                } else {
                    "no (SE > half the value)".into()
                },
            ]
        })
        .collect();
    Block::Table(
        [
            "coefficient",
            "power-decay",
            "std. error",
            "SE / value",
            "determined",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// Per case, then per h/R bin, RMS and max relative error of Eq. 10
/// fitted, `power-decay` fitted and the paper's law, on the same points.
pub fn forms_error_table(cal: &Calibration, pd: &PowerDecayCalibration) -> Block {
    let pct = |v: f64| format!("{:.2} %", 100.0 * v);
    let mut rows = Vec::new();
    for c in &cal.cases {
        let p = pd.cases.iter().find(|d| d.case == c.case);
        rows.push(vec![
            c.case.name().to_string(),
            c.points.to_string(),
            pct(c.rms_rel),
            pct(c.max_rel),
            p.map_or("–".into(), |p| pct(p.rms_rel)),
            p.map_or("–".into(), |p| pct(p.max_rel)),
            pct(c.paper_rms_rel),
        ]);
        for b in &c.bins {
            let pb = p.and_then(|p| p.bins.iter().find(|x| x.label() == b.label()));
            rows.push(vec![
                format!("h/R {}–{}", b.h_over_r_from, b.h_over_r_to),
                b.points.to_string(),
                pct(b.rms_rel),
                pct(b.max_rel),
                pb.map_or("–".into(), |p| pct(p.rms_rel)),
                pb.map_or("–".into(), |p| pct(p.max_rel)),
                pct(b.paper_rms_rel),
            ]);
        }
    }
    Block::Table(
        [
            "case",
            "points",
            "Eq. 10 RMS",
            "Eq. 10 max",
            "power-decay RMS",
            "power-decay max",
            "paper RMS",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// A per-case number keyed by case name.
fn case_map(cal: &Calibration, f: fn(&CaseStats) -> f64) -> Value {
    Value::Object(
        cal.cases
            .iter()
            .map(|c| (c.case.name().to_string(), json!(f(c))))
            .collect(),
    )
}

/// The keys a fit and its δ1-held twin share.
fn fit_core(cal: &Calibration) -> Map<String, Value> {
    let names = HarthongCoefficients::NAMES;
    let mut std = Map::new();
    for (n, v) in names.iter().zip(cal.std_errors) {
        std.insert((*n).to_string(), json!(v));
    }
    let mut corr = Map::new();
    for i in 0..5 {
        for j in i + 1..5 {
            if let Some(c) = cal.correlation[i][j] {
                corr.insert(format!("{}_{}", names[i], names[j]), json!(c));
            }
        }
    }
    let mut m = Map::new();
    m.insert("coefficients".into(), keyed(&cal.coefficients));
    m.insert("std_errors".into(), Value::Object(std));
    m.insert("correlation".into(), Value::Object(corr));
    m.insert("rms_rel".into(), case_map(cal, |c| c.rms_rel));
    m.insert("max_rel".into(), case_map(cal, |c| c.max_rel));
    m.insert("iterations".into(), json!(cal.iterations));
    m.insert("cost".into(), json!(cal.cost));
    m
}

/// The plot of one SC case: FE, fitted law, paper law in the case's colour,
/// Storåkers in grey.
pub fn case_chart(rows: &[CurveRow], case: Case, n2: f64) -> LineChart {
    let rows: Vec<&CurveRow> = rows.iter().filter(|r| r.case == case).collect();
    let colour = group_colour(Case::ALL.iter().position(|c| *c == case).unwrap_or(0));
    let mut series = law_series(&rows, "fitted law (Eq. 10)", colour);
    series[0].label = "FE".into();
    series[2].label = "paper law (Eq. 10, 11)".into();
    let storakers = rows.iter().map(|r| (r.x, r.storakers)).collect();
    series.push(Series::new("Storåkers (Eq. 14)", storakers, Style::Dashed).colour(GREY));
    LineChart {
        title: format!("SC {} (n2 = {})", case.name(), round_label(n2)),
        x_label: "h/R".into(),
        y_label: "F/(K2 R²)".into(),
        series,
    }
}

/// All SC FE curves with the fitted and the paper law, one colour per case:
/// the report's main plot.
pub fn main_chart(rows: &[CurveRow], name: &str) -> LineChart {
    let mut series = Vec::new();
    for (k, case) in Case::ALL.into_iter().enumerate() {
        let of_case: Vec<&CurveRow> = rows.iter().filter(|r| r.case == case).collect();
        if !of_case.is_empty() {
            series.extend(law_series(&of_case, case.name(), group_colour(k)));
        }
    }
    series.extend(law_style_keys());
    LineChart {
        title: format!("{name}: FE unit cells, fitted and paper laws"),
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
            Series::new("FE primary", col(3), Style::Markers).colour(0),
            Series::new("FE secondary", col(4), Style::Markers).colour(1),
            Series::new("law primary (Eq. 10, 11)", col(5), Style::Line).colour(0),
            Series::new("law secondary (criterion 7)", col(6), Style::Dashed).colour(1),
        ],
    };
    let face = LineChart {
        title: "BCC hydrostatic: force on a face of the cubic cell".into(),
        x_label: "relative density ρ".into(),
        y_label: "F_face/(K2 R²)".into(),
        series: vec![
            Series::new("FE", col(7), Style::Markers).colour(0),
            Series::new("law (Eq. 10, 11)", col(8), Style::Line).colour(0),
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
        .filter(|r| r.law == DemLaw::FITTED)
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
            let style = if matches!(law, DemLaw::Fitted(_)) {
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
            "{} random packings of {} spheres of radius {} mm (seeds {:?}) in a box of walls, jammed start at ρ = {:.3} on average, compacted hydrostatically to ρ = {} with the fitted coefficients in each law form (`fitted`: Eq. 10 with Eq. 5's pair density; `fitted-neighbourhood`: docs/design.md §3), the paper's law and Storåkers'. Mean ± standard deviation over the seeds; the paper's 15-sphere packing gave at ρ = 0.85 h_max/R = 0.40 (Eq. 10) and 0.44 (Eq. 14), h_av/R = 0.22 and 0.24.",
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

/// The coefficient table: the free fit and the δ1-held fit (when there is
/// one), each value with its standard error and its ratio to the paper's, or
/// `not determined` where the standard error exceeds half the value
/// ([`Calibration::determined`]); the paper's Eq. 11 value; and each fit's
/// most correlated pair.
pub fn coefficient_table(cal: &Calibration) -> Block {
    let paper = HarthongCoefficients::paper(cal.n2).to_array();
    let fits: Vec<&Calibration> = std::iter::once(cal)
        .chain(cal.delta1_held.as_deref())
        .collect();
    let mut rows: Vec<Vec<String>> = HarthongCoefficients::NAMES
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let mut row = vec![(*n).to_string()];
            for fit in &fits {
                let value = fit.coefficients.to_array()[i];
                row.push(num(value));
                row.push(fit.std_errors[i].map_or("–".into(), num));
                row.push(match fit.determined(i) {
                    None => "held".into(),
                    Some(false) => "not determined".into(),
                    Some(true) => num(value / paper[i]),
                });
            }
            row.push(num(paper[i]));
            row
        })
        .collect();
    let mut corr = vec!["strongest correlation".to_string()];
    for fit in &fits {
        corr.push(match fit.strongest_correlation() {
            Some((i, j, c)) => format!(
                "{}–{}: {c:.3}",
                HarthongCoefficients::NAMES[i],
                HarthongCoefficients::NAMES[j]
            ),
            None => "–".into(),
        });
        corr.extend([String::new(), String::new()]);
    }
    corr.push(String::new());
    rows.push(corr);
    let mut header = vec!["coefficient".to_string()];
    for (k, fit) in fits.iter().enumerate() {
        let name = if k == 0 {
            "fitted".to_string()
        } else {
            format!("δ1 = {} held", round_label(fit.coefficients.delta1))
        };
        header.extend([name.clone(), "std. error".into(), format!("{name} / paper")]);
    }
    header.push(format!("paper Eq. 11 (n2 = {})", round_label(cal.n2)));
    Block::Table(header, rows)
}

/// Per-case errors of the fitted law, the δ1-held fit and the paper's law on
/// the fitted FE points: a row for the whole curve, then one per h/R bin. A
/// fitted RMS above [`RMS_TARGET`] is marked.
pub fn error_table(cal: &Calibration) -> Block {
    let pct = |v: f64| format!("{:.2} %", 100.0 * v);
    let flagged = |v: f64| {
        if v > RMS_TARGET {
            format!("{} (> {:.0} %)", pct(v), 100.0 * RMS_TARGET)
        } else {
            pct(v)
        }
    };
    let held = cal.delta1_held.as_deref();
    let mut rows = Vec::new();
    for c in &cal.cases {
        let h = held.and_then(|h| h.cases.iter().find(|d| d.case == c.case));
        let mut whole = vec![
            c.case.name().to_string(),
            format!("0–{:.3}", c.x_max),
            c.points.to_string(),
            flagged(c.rms_rel),
            pct(c.max_rel),
        ];
        if held.is_some() {
            whole.push(h.map_or("–".into(), |h| pct(h.rms_rel)));
            whole.push(h.map_or("–".into(), |h| pct(h.max_rel)));
        }
        whole.extend([pct(c.paper_rms_rel), pct(c.paper_max_rel)]);
        rows.push(whole);
        for b in &c.bins {
            let hb = h.and_then(|h| h.bins.iter().find(|x| x.label() == b.label()));
            let mut row = vec![
                String::new(),
                format!("{}–{}", b.h_over_r_from, b.h_over_r_to),
                b.points.to_string(),
                flagged(b.rms_rel),
                pct(b.max_rel),
            ];
            if held.is_some() {
                row.push(hb.map_or("–".into(), |x| pct(x.rms_rel)));
                row.push(hb.map_or("–".into(), |x| pct(x.max_rel)));
            }
            row.extend([pct(b.paper_rms_rel), pct(b.paper_max_rel)]);
            rows.push(row);
        }
    }
    let mut header: Vec<String> = ["case", "h/R", "points", "fitted RMS", "fitted max"]
        .map(String::from)
        .to_vec();
    if let Some(h) = held {
        let d = round_label(h.coefficients.delta1);
        header.extend([format!("δ1 = {d} RMS"), format!("δ1 = {d} max")]);
    }
    header.extend(["paper RMS".into(), "paper max".into()]);
    Block::Table(header, rows)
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
        let f = forces_at_targets(&pts, &H_TARGETS);
        assert_eq!(f["0.1"], json!(0.5));
        assert!(f.get("0.5").is_none());
    }

    /// A calibration of the paper's law at n2 = 0.24 (all three SC paths to
    /// ρ = 0.98) with a deterministic ±4 % wave on the forces, so both fits
    /// and the paper law have errors.
    fn calibration() -> (Calibration, Vec<CurveRow>) {
        use densify_fit::{FeCurve, FePoint, RunMeta};
        use densify_law::{integrate_path, Harthong, StiffnessCap};
        let law = Harthong::new(HarthongCoefficients::paper(0.24), StiffnessCap::None);
        let curves: Vec<FeCurve> = Case::ALL
            .into_iter()
            .map(|case| {
                let path = case.path();
                let x_max = path.x_at_rho(0.98).unwrap_or(0.6);
                let xs: Vec<f64> = (1..=40).map(|i| x_max * i as f64 / 40.0).collect();
                let curve = integrate_path(&law, path, &xs, 0.999).unwrap();
                FeCurve {
                    file: format!("t/{case}/curve.csv").into(),
                    case,
                    meta: RunMeta {
                        cell: path.name().into(),
                        material: None,
                        k2: 20.5,
                        n2: 0.24,
                        radius: 5.0,
                        mesh: None,
                        stop_reason: None,
                    },
                    points: curve
                        .points
                        .iter()
                        .enumerate()
                        .map(|(i, p)| FePoint {
                            line: i + 2,
                            x: p.x,
                            rho: p.rho,
                            force: p.force * (1.0 + 0.04 * (17.0 * p.x).sin()),
                        })
                        .collect(),
                }
            })
            .collect();
        let cal = densify_fit::calibrate(&curves, &densify_fit::FitSettings::default()).unwrap();
        let rows = densify_fit::report::curve_rows(&cal, &curves).unwrap();
        (cal, rows)
    }

    /// The new summary keys: paper-law errors equal to the calibration's,
    /// the δ1-held fit with δ1 = 8 and no δ1 standard error or correlation,
    /// the bins; all reachable as dotted keys of the drift check.
    #[test]
    fn fit_summary_has_the_paper_law_the_held_fit_and_the_bins() {
        let (cal, _) = calibration();
        let v = fit_summary(&cal);
        for c in &cal.cases {
            let case = c.case.name();
            assert_eq!(v["paper_law"]["rms_rel"][case], json!(c.paper_rms_rel));
            assert_eq!(v["paper_law"]["max_rel"][case], json!(c.paper_max_rel));
            assert!(
                c.paper_rms_rel > c.rms_rel,
                "{case}: the fit is better on its data"
            );
            assert_eq!(v["rms_rel_by_bin"][case]["0-0.2"], json!(c.bins[0].rms_rel));
        }
        let held = &v["delta1_held"];
        assert_eq!(held["coefficients"]["delta1"], json!(8.0));
        assert!(held["std_errors"]["delta1"].is_null());
        assert!(held["cost"].as_f64().unwrap() >= cal.cost);
        let corr = held["correlation"].as_object().unwrap();
        assert_eq!(corr.len(), 6, "pairs of the four fitted: {corr:?}");
        assert!(corr.keys().all(|k| !k.contains("delta1")));
        assert_eq!(v["correlation"].as_object().unwrap().len(), 10);
        let flat = super::super::check::flatten(&json!({ "fit": v }));
        for key in [
            "fit.paper_law.rms_rel.simple",
            "fit.paper_law.max_rel.hydro",
            "fit.delta1_held.coefficients.alpha1",
            "fit.delta1_held.std_errors.beta1",
            "fit.delta1_held.correlation.alpha1_beta1",
            "fit.delta1_held.rms_rel.die",
            "fit.delta1_held.max_rel.die",
            "fit.rms_rel_by_bin.die.0.2-0.4",
            "fit.coefficients.gamma1",
            "fit.gamma1_delta1_correlation",
        ] {
            assert!(flat.contains_key(key), "{key}");
        }
    }

    /// The ratio column says `not determined` where the standard error
    /// exceeds half the value, `held` for δ1 of the held fit; the paper
    /// column stays.
    #[test]
    fn coefficient_table_marks_undetermined_coefficients() {
        let (mut cal, _) = calibration();
        cal.std_errors[0] = Some(0.51 * cal.coefficients.alpha1.abs());
        cal.std_errors[1] = Some(0.49 * cal.coefficients.beta1.abs());
        let Block::Table(header, rows) = coefficient_table(&cal) else {
            panic!("a table");
        };
        assert_eq!(
            header,
            [
                "coefficient",
                "fitted",
                "std. error",
                "fitted / paper",
                "δ1 = 8 held",
                "std. error",
                "δ1 = 8 held / paper",
                "paper Eq. 11 (n2 = 0.24)"
            ]
        );
        assert_eq!(rows[0][3], "not determined");
        assert_eq!(
            rows[1][3],
            num(cal.coefficients.beta1 / HarthongCoefficients::paper(0.24).beta1)
        );
        assert_eq!(rows[0][7], num(HarthongCoefficients::paper(0.24).alpha1));
        assert_eq!(rows[3][4], num(8.0));
        assert_eq!((rows[3][5].as_str(), rows[3][6].as_str()), ("–", "held"));
        assert_eq!(rows[5][0], "strongest correlation");
        assert!(rows.iter().all(|r| r.len() == header.len()));
    }

    /// A row per case and per bin; a fitted RMS above 3 % is marked.
    #[test]
    fn error_table_has_bins_and_marks_misses_of_the_target() {
        let (mut cal, _) = calibration();
        cal.cases[0].rms_rel = 0.05;
        let Block::Table(header, rows) = error_table(&cal) else {
            panic!("a table");
        };
        assert_eq!(header.len(), 9);
        let bins: usize = cal.cases.iter().map(|c| c.bins.len()).sum();
        assert_eq!(rows.len(), cal.cases.len() + bins);
        assert_eq!(rows[0][0], "simple");
        assert_eq!(rows[0][3], "5.00 % (> 3 %)");
        assert_eq!(rows[1][1], "0–0.2");
        assert_eq!(
            rows[0][7],
            format!("{:.2} %", 100.0 * cal.cases[0].paper_rms_rel)
        );
        assert!(rows.iter().all(|r| r.len() == header.len()));
    }

    /// Each case's FE points and its two law curves share one colour; cases
    /// differ; Storåkers is grey.
    #[test]
    fn charts_colour_by_case() {
        use crate::plot::series_colour;
        let (_, rows) = calibration();
        let main = main_chart(&rows, "lead");
        let colours: Vec<_> = (0..9).map(|i| series_colour(&main.series, i)).collect();
        for k in 0..3 {
            assert!(colours[3 * k..3 * k + 3]
                .iter()
                .all(|c| *c == colours[3 * k]));
        }
        assert!(colours[0] != colours[3] && colours[3] != colours[6] && colours[0] != colours[6]);
        let one = case_chart(&rows, Case::Die, 0.24000000000000007);
        assert_eq!(one.title, "SC die (n2 = 0.24)");
        assert_eq!(series_colour(&one.series, 0), colours[3]);
        assert_eq!(series_colour(&one.series, 2), colours[3]);
        assert_eq!(series_colour(&one.series, 3), crate::plot::PALETTE[GREY]);
        assert_eq!(
            one.series
                .iter()
                .map(|s| s.label.as_str())
                .collect::<Vec<_>>(),
            [
                "FE",
                "fitted law (Eq. 10)",
                "paper law (Eq. 10, 11)",
                "Storåkers (Eq. 14)"
            ]
        );
    }

    #[test]
    fn keyed_coefficients_round_trip() {
        let c = HarthongCoefficients::paper(0.24);
        let v = keyed(&c);
        let back: HarthongCoefficients = serde_json::from_value(v).unwrap();
        assert_eq!(back, c);
    }
}
