//! PNG line charts with an embedded font (DejaVu Sans, licence beside it in
//! `assets/`), so plots render on machines without fontconfig or system fonts.

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// A solid line (model or law curves).
    Line,
    /// A dashed line (reference laws such as the paper's).
    Dashed,
    /// Circles at the points (FE or DEM data).
    Markers,
}

/// One labelled series of (x, y) points.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
}

impl Series {
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            label: label.into(),
            points,
            style,
        }
    }
}

/// A chart: title, axis labels and series; axis ranges follow the data.
#[derive(Debug, Clone)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "densify-sans";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded file is a valid TrueType font; a failure here would be a build defect.
        if plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_err() {
            eprintln!("warning: the embedded plot font could not be registered");
        }
    });
}

/// The finite data range of all series, padded by 5 % (a unit range when empty).
fn data_range(series: &[Series], pick: impl Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let values = series.iter().flat_map(|s| s.points.iter().map(&pick));
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    (lo - pad, hi + pad)
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

impl LineChart {
    /// Render the chart to a PNG file of `width` × `height` pixels.
    pub fn write_png(&self, path: &Path, width: u32, height: u32) -> Result<(), String> {
        register_font();
        crate::files::create_parent(path)?;
        let fail = |e: &dyn std::fmt::Display| format!("{}: cannot draw plot: {e}", path.display());
        let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let (x0, x1) = data_range(&self.series, |p| p.0);
        let (y0, y1) = data_range(&self.series, |p| p.1);
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, (FAMILY, 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .draw()
            .map_err(|e| fail(&e))?;
        for (i, s) in self.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            let legend = match s.style {
                Style::Line => chart.draw_series(LineSeries::new(pts, colour.stroke_width(2))),
                Style::Dashed => {
                    chart.draw_series(DashedLineSeries::new(pts, 8, 5, colour.stroke_width(2)))
                }
                Style::Markers => chart.draw_series(
                    pts.into_iter()
                        .map(move |p| Circle::new(p, 3, colour.stroke_width(1))),
                ),
            }
            .map_err(|e| fail(&e))?;
            legend.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
            });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_range_pads_and_skips_non_finite() {
        let s = vec![Series::new(
            "a",
            vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)],
            Style::Line,
        )];
        let (lo, hi) = data_range(&s, |p| p.1);
        assert!((lo - 0.9).abs() < 1e-12 && (hi - 3.1).abs() < 1e-12);
        assert_eq!(data_range(&[], |p| p.0), (0.0, 1.0));
    }

    #[test]
    fn writes_a_png_with_text() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("chart.png");
        let chart = LineChart {
            title: "F/(K2R²) against h/R".into(),
            x_label: "h/R".into(),
            y_label: "F/(K2 R²)".into(),
            series: vec![
                Series::new("law", vec![(0.0, 0.0), (0.5, 1.0)], Style::Line),
                Series::new("paper", vec![(0.0, 0.1), (0.5, 1.1)], Style::Dashed),
                Series::new("FE", vec![(0.1, 0.2), (0.4, 0.8)], Style::Markers),
            ],
        };
        chart.write_png(&path, 640, 480).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(
            bytes.len() > 5_000,
            "a chart with text and lines, {} bytes",
            bytes.len()
        );
    }
}
