//! PNG line charts with an embedded font (DejaVu Sans, licence beside it in
//! `assets/`), so plots render on machines without fontconfig or system fonts.
//!
//! # Colours and legends
//! A series takes its colour from [`PALETTE`]: by default the one of its
//! position in the chart, or the one it is given with [`Series::colour`], so
//! the FE points and the law curves of one case (or one n2) share a colour
//! and differ by style (markers, solid, dashed). [`group_colour`] numbers
//! groups without the grey kept for reference curves ([`GREY`]). The legend
//! shows each series' style in its colour; a series with an empty label has no
//! legend entry, and one without points is a legend entry only (a style key).
//! Numbers in labels go through [`round_label`], so an n2 of
//! 0.1000000000000005 reads 0.1.

use densify_fit::CurveRow;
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
    /// Index into [`PALETTE`]; `None` = the series' position in the chart.
    pub colour: Option<usize>,
}

impl Series {
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            label: label.into(),
            points,
            style,
            colour: None,
        }
    }

    /// The same series drawn in `PALETTE[index % PALETTE.len()]`.
    pub fn colour(mut self, index: usize) -> Self {
        self.colour = Some(index);
        self
    }
}

/// `v` for a label: a value within 1e-9 of a number with at most six
/// decimals prints as that number with its shortest decimals and no minus
/// sign on zero (`-3.2e-32` → `0`, `0.1000000000000005` → `0.1`); any other
/// prints with four significant digits (`0.23641774829` → `0.2364`).
pub fn round_label(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    for decimals in 0..=6 {
        let scale = 10f64.powi(decimals);
        let r = (v * scale).round() / scale;
        if (v - r).abs() <= 1e-9 {
            return format!("{:.*}", decimals as usize, r + 0.0);
        }
    }
    let magnitude = v.abs().log10().floor() as i32;
    if (-3..4).contains(&magnitude) {
        format!("{:.*}", (3 - magnitude) as usize, v)
    } else {
        format!("{v:.3e}")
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

/// Ten colours that tell apart (the "tab10" set of matplotlib's default
/// cycle): blue, orange, green, red, purple, brown, pink, grey, olive, cyan.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The grey of [`PALETTE`], for reference curves (Storåkers) and style keys.
pub const GREY: usize = 7;

/// Palette index of group `k` (a case, an n2): the palette without grey, so
/// nine groups get distinct colours.
pub fn group_colour(k: usize) -> usize {
    let i = k % (PALETTE.len() - 1);
    if i >= GREY {
        i + 1
    } else {
        i
    }
}

/// Legend-only series in grey that say what each style stands for, e.g.
/// `[("FE", Style::Markers), ("fitted Eq. 10", Style::Line)]`.
pub fn style_keys(keys: &[(&str, Style)]) -> Vec<Series> {
    keys.iter()
        .map(|&(label, style)| Series::new(label, Vec::new(), style).colour(GREY))
        .collect()
}

/// FE markers, fitted law (solid) and paper law (dashed) of one group of
/// rows in one colour; the legend names the group once, on the fitted curve.
pub fn law_series(rows: &[&CurveRow], label: &str, colour: usize) -> Vec<Series> {
    let pick = |f: fn(&CurveRow) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter().filter_map(|r| f(r).map(|y| (r.x, y))).collect()
    };
    vec![
        Series::new("", pick(|r| Some(r.fe)), Style::Markers).colour(colour),
        Series::new(label, pick(|r| r.fitted), Style::Line).colour(colour),
        Series::new("", pick(|r| r.paper), Style::Dashed).colour(colour),
    ]
}

/// The style keys of [`law_series`].
pub fn law_style_keys() -> Vec<Series> {
    style_keys(&[
        ("FE", Style::Markers),
        ("fitted Eq. 10", Style::Line),
        ("paper Eq. 10, 11", Style::Dashed),
    ])
}

/// The colour series `i` of `series` is drawn in.
pub fn series_colour(series: &[Series], i: usize) -> RGBColor {
    PALETTE[series[i].colour.unwrap_or(i) % PALETTE.len()]
}

impl LineChart {
    /// Render the chart to a PNG file of `width` × `height` pixels.
    ///
    /// The chart is drawn into an RGB buffer and encoded by the `png` crate
    /// (plotters' own encoder would bring in the whole `image` crate).
    pub fn write_png(&self, path: &Path, width: u32, height: u32) -> Result<(), String> {
        register_font();
        crate::files::create_parent(path)?;
        let fail = |e: &dyn std::fmt::Display| format!("{}: cannot draw plot: {e}", path.display());
        let mut rgb = vec![0u8; 3 * width as usize * height as usize];
        self.draw(&mut rgb, width, height).map_err(|e| fail(&e))?;
        encode_png(path, &rgb, width, height)
    }

    /// Draw the chart into `rgb` (3 bytes a pixel, rows top to bottom).
    fn draw(&self, rgb: &mut [u8], width: u32, height: u32) -> Result<(), String> {
        let fail = |e: &dyn std::fmt::Display| e.to_string();
        let root = BitMapBackend::with_buffer(rgb, (width, height)).into_drawing_area();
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
            let colour = series_colour(&self.series, i);
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            let label = s.label.clone();
            let line = colour.stroke_width(2);
            match s.style {
                Style::Line => {
                    let drawn = chart
                        .draw_series(LineSeries::new(pts, line))
                        .map_err(|e| fail(&e))?;
                    if !label.is_empty() {
                        drawn.label(label).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], line)
                        });
                    }
                }
                Style::Dashed => {
                    let drawn = chart
                        .draw_series(DashedLineSeries::new(pts, 8, 5, line))
                        .map_err(|e| fail(&e))?;
                    if !label.is_empty() {
                        drawn.label(label).legend(move |(x, y)| {
                            plotters::element::DashedPathElement::new(
                                vec![(x, y), (x + 24, y)],
                                8,
                                5,
                                line,
                            )
                        });
                    }
                }
                Style::Markers => {
                    let marker = colour.stroke_width(1);
                    let drawn = chart
                        .draw_series(pts.into_iter().map(move |p| Circle::new(p, 3, marker)))
                        .map_err(|e| fail(&e))?;
                    if !label.is_empty() {
                        drawn
                            .label(label)
                            .legend(move |(x, y)| Circle::new((x + 12, y), 3, marker));
                    }
                }
            }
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

/// An 8-bit RGB PNG of `rgb` at `path`.
fn encode_png(path: &Path, rgb: &[u8], width: u32, height: u32) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{}: cannot write PNG: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header().map_err(|e| fail(&e))?;
    writer.write_image_data(rgb).map_err(|e| fail(&e))?;
    writer.finish().map_err(|e| fail(&e))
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
    fn labels_round_values_near_round_numbers() {
        assert_eq!(round_label(-3.181850910153754e-32), "0");
        assert_eq!(round_label(0.1000000000000005), "0.1");
        assert_eq!(round_label(0.24), "0.24");
        assert_eq!(round_label(0.24000000000000007), "0.24");
        assert_eq!(round_label(1.0), "1");
        assert_eq!(round_label(-0.5), "-0.5");
        assert_eq!(round_label(0.23641774829038945), "0.2364");
        assert_eq!(round_label(13.226874), "13.226874");
        assert_eq!(round_label(13.2268745), "13.23");
        assert_eq!(round_label(12345.6789012), "1.235e4");
        assert_eq!(round_label(1.0e-12), "0");
        assert_eq!(round_label(f64::NAN), "NaN");
    }

    #[test]
    fn colours_follow_position_or_group_and_skip_grey_for_groups() {
        let s = vec![
            Series::new("a", vec![], Style::Line),
            Series::new("b", vec![], Style::Line).colour(0),
            Series::new("c", vec![], Style::Line),
        ];
        assert_eq!(series_colour(&s, 0), series_colour(&s, 1));
        assert_eq!(series_colour(&s, 2), PALETTE[2]);
        let groups: Vec<RGBColor> = (0..9).map(|k| PALETTE[group_colour(k)]).collect();
        for (i, a) in groups.iter().enumerate() {
            assert_ne!(*a, PALETTE[GREY]);
            for b in &groups[i + 1..] {
                assert_ne!(a, b);
            }
        }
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
        // Decoded back: the size asked for, a white background, dark text
        // and axes, and the series' colours.
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut rgb = vec![0u8; reader.output_buffer_size()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!((info.width, info.height), (640, 480));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        let pixels: Vec<&[u8]> = rgb.chunks(3).collect();
        let count = |f: &dyn Fn(&[u8]) -> bool| pixels.iter().filter(|p| f(p)).count();
        assert!(count(&|p| p == [255, 255, 255]) > pixels.len() / 2);
        assert!(count(&|p| p.iter().all(|&c| c < 80)) > 500, "text and axes");
        let spread = |p: &[u8]| p.iter().max().unwrap() - p.iter().min().unwrap();
        assert!(count(&|p| spread(p) > 100) > 200, "coloured series");
    }
}
