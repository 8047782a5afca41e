//! Error-vs-time charts of the benchmarks as PNG (plotters, log axes), drawn into memory and
//! written atomically.

use std::path::Path;
use std::sync::OnceLock;

use linesweep::io::{PngDepth, Raster, WriteOptions, write_raster};
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::Failure;

/// Chart size, pixels.
const SIZE: (u32, u32) = (1100, 700);

/// Line colours (matplotlib's tab10), reused in turn.
const COLOURS: [RGBColor; 10] = [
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

/// A tick label: few digits, no trailing zeros.
fn tick(v: &f64) -> String {
    match v.abs() {
        a if a >= 100.0 => format!("{v:.0}"),
        a if a >= 1.0 => format!("{v:.3}").trim_end_matches('0').trim_end_matches('.').to_string(),
        _ => format!("{v:.1e}"),
    }
}

/// One line of points, in drawing order.
#[derive(Debug, Clone)]
pub(crate) struct Series {
    /// Legend text.
    pub(crate) label: String,
    /// `(x, y)` points; those not positive and finite are left out (log axes).
    pub(crate) points: Vec<(f64, f64)>,
}

/// A chart: log-log axes, one line per series, labelled vertical lines (e.g. a reference's
/// time).
#[derive(Debug, Clone)]
pub(crate) struct Chart {
    /// Title (names the device).
    pub(crate) title: String,
    /// X axis text.
    pub(crate) x_label: String,
    /// Y axis text.
    pub(crate) y_label: String,
    /// The lines.
    pub(crate) series: Vec<Series>,
    /// Vertical lines: legend text and x.
    pub(crate) markers: Vec<(String, f64)>,
}

fn chart_error(path: &Path, e: impl std::fmt::Display) -> Failure {
    Failure { code: 1, message: format!("cannot draw {}: {e}", path.display()) }
}

/// Registers the embedded font once (plotters draws text with it; no system fonts needed).
fn font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT)
            .map_err(|_| "the embedded font does not load".to_string())
    })
    .clone()
}

fn usable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

/// The log range around `values` with a margin, `(lo, hi)`.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() { (0.1, 10.0) } else { (lo / 1.5, hi * 1.5) }
}

/// Draws `chart` and writes it to `path` as an 8-bit RGB PNG.
pub(crate) fn draw(path: &Path, chart: &Chart) -> Result<(), Failure> {
    font().map_err(|e| chart_error(path, e))?;
    let points: Vec<(f64, f64)> =
        chart.series.iter().flat_map(|s| s.points.iter().copied()).filter(usable).collect();
    let (x0, x1) =
        range(points.iter().map(|p| p.0).chain(chart.markers.iter().map(|m| m.1).filter(|x| *x > 0.0)));
    let (y0, y1) = range(points.iter().map(|p| p.1));
    // Headroom above the data for the legend (about 17 px per entry of a 560 px plot).
    let entries = (chart.series.len() + chart.markers.len()) as f64;
    let legend = ((entries * 17.0 + 16.0) / 560.0).min(0.6);
    let y1 = y0 * (y1 / y0).powf(1.0 / (1.0 - legend));
    let mut pixels = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| chart_error(path, e))?;
        let mut c = ChartBuilder::on(&root)
            .caption(&chart.title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| chart_error(path, e))?;
        c.configure_mesh()
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            // Enough label slots that a range within one decade is labelled at 1..9 x 10^k.
            .x_labels(12)
            .y_labels(20)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(|e| chart_error(path, e))?;
        for (i, s) in chart.series.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()].mix(1.0);
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(usable).collect();
            c.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                .map_err(|e| chart_error(path, e))?
                .label(s.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
            c.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, colour.filled())))
                .map_err(|e| chart_error(path, e))?;
        }
        for (i, (label, x)) in chart.markers.iter().enumerate() {
            let colour = if i == 0 { BLACK.mix(1.0) } else { RGBColor(120, 120, 120).mix(1.0) };
            c.draw_series(LineSeries::new(vec![(*x, y0), (*x, y1)], colour.stroke_width(1)))
                .map_err(|e| chart_error(path, e))?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(1)));
        }
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| chart_error(path, e))?;
        root.present().map_err(|e| chart_error(path, e))?;
    }
    let data = pixels.iter().map(|&b| b as f32 / 255.0).collect();
    let raster = Raster::new(SIZE.0, SIZE.1, 3, data).map_err(|e| chart_error(path, e))?;
    write_raster(path, &raster, &WriteOptions { png_depth: PngDepth::Eight })
        .map_err(|e| chart_error(path, e))
}
