//! The calibration's `summary.json`, plots and report (Markdown and HTML).
//!
//! # summary.json (stable keys)
//! * `name`, `material` {`name`, `file`}
//! * `power_fit` {`K2`, `n2`, `eps_min`, `eps_max`, `rms_log_residual`}
//! * `mesh` {`level`, `origin` (`gmsh` | `committed`), `file`}
//! * `fe.<cell>` {`completed`, `h_over_R_reached`, `steps`, `newton_iterations`,
//!   `max_penetration_over_R`, `F_over_K2R2` {`0.1` … `0.6`: FE force at that h/R}}
//! * `fit` {`coefficients`, `std_errors`, `paper` (Eq. 11 at n2): each keyed
//!   `alpha1` … `alpha2`; `rms_rel`, `max_rel` keyed `simple`, `die`, `hydro`;
//!   `gamma1_delta1_correlation`, `iterations`, `cost`}
//! * `timings_s` {one key per stage, `total`} (not part of drift checks)

use super::document::Block;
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
    Some(if x1 > x0 { y0 + (y1 - y0) * (x - x0) / (x1 - x0) } else { y0 })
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
        Value::Object(cal.cases.iter().map(|c| (c.case.name().to_string(), json!(f(c)))).collect())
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
        rows.iter().filter_map(|r| f(r).map(|y| (r.x, y))).collect::<Vec<_>>()
    };
    LineChart {
        title: format!("SC {} (n2 = {n2:.3})", case.name()),
        x_label: "h/R".into(),
        y_label: "F/(K2 R²)".into(),
        series: vec![
            Series::new("FE", pick(&|r| Some(r.fe)), Style::Markers),
            Series::new("fitted law (Eq. 10)", pick(&|r| r.fitted), Style::Line),
            Series::new("paper law (Eq. 10, 11)", pick(&|r| r.paper), Style::Dashed),
            Series::new("Storåkers (Eq. 14)", pick(&|r| Some(r.storakers)), Style::Dashed),
        ],
    }
}

/// All SC FE curves with the fitted law: the report's main plot.
pub fn main_chart(rows: &[CurveRow], name: &str) -> LineChart {
    let mut series = Vec::new();
    for case in Case::ALL {
        let fe: Vec<(f64, f64)> = rows.iter().filter(|r| r.case == case).map(|r| (r.x, r.fe)).collect();
        if fe.is_empty() {
            continue;
        }
        let fitted = rows
            .iter()
            .filter(|r| r.case == case)
            .filter_map(|r| r.fitted.map(|f| (r.x, f)))
            .collect();
        series.push(Series::new(format!("FE {}", case.name()), fe, Style::Markers));
        series.push(Series::new(format!("fitted {}", case.name()), fitted, Style::Line));
    }
    LineChart {
        title: format!("{name}: FE unit cells and the fitted law"),
        x_label: "h/R".into(),
        y_label: "F/(K2 R²)".into(),
        series,
    }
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
        ["coefficient", "fitted", "std. error", &format!("paper Eq. 11 (n2 = {:.3})", cal.n2), "fitted / paper"]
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
        ["case", "points", "max h/R", "RMS rel. error", "max rel. error"].map(String::from).to_vec(),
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
