//! Error-vs-time charts of the benchmarks as PNG (plotters, log axes), drawn into memory and
//! written atomically.

use std::path::Path;
use std::sync::OnceLock;

use linesweep::io::{PngDepth, Raster, WriteOptions, write_raster};
use plotters::coord::combinators::{BindKeyPoints, LogCoord, WithKeyPoints};
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::Failure;

/// Chart size, pixels.
const SIZE: (u32, u32) = (1100, 700);

/// Line colours, reused in turn: matplotlib's tab10, then the lighter halves of tab20's pairs,
/// so that up to 20 lines differ.
const COLOURS: [RGBColor; 20] = [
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
    RGBColor(174, 199, 232),
    RGBColor(255, 187, 120),
    RGBColor(152, 223, 138),
    RGBColor(255, 152, 150),
    RGBColor(197, 176, 213),
    RGBColor(196, 156, 148),
    RGBColor(247, 182, 210),
    RGBColor(199, 199, 199),
    RGBColor(219, 219, 141),
    RGBColor(158, 218, 229),
];

/// A tick label: two significant digits at most, no trailing zeros (0.002, 0.015, 3.5, 120);
/// below 1e-4 in exponent form.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1e-4 || a == 0.0 {
        let decimals = if a == 0.0 { 0 } else { (1.0 - a.log10().floor()).max(0.0) as usize };
        let text = format!("{v:.decimals$}");
        if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.').to_string() } else { text }
    } else {
        format!("{v:.1e}")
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

/// Every multiple 1..9 of a power of ten.
const EVERY_MULTIPLE: [f64; 9] = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];

/// Ticks of a log axis over `[lo, hi]` (0 < lo < hi): the labelled ones at 1, 2 and 5 x 10^k
/// (every 1..9 x 10^k within about a decade, only 10^k beyond three), and the grid's light
/// lines at every 1..9 x 10^k.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let decades = (hi / lo).log10();
    let labelled: &[f64] = match decades {
        d if d <= 1.2 => &EVERY_MULTIPLE,
        d if d <= 3.0 => &[1.0, 2.0, 5.0],
        _ => &[1.0],
    };
    let at = |multiples: &[f64]| -> Vec<f64> {
        (lo.log10().floor() as i32..=hi.log10().ceil() as i32)
            .flat_map(|k| multiples.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| (lo..=hi).contains(v))
            .collect()
    };
    (at(labelled), at(&EVERY_MULTIPLE))
}

/// A log axis over `[lo, hi]` with the ticks of [`log_ticks`].
fn log_axis(lo: f64, hi: f64) -> WithKeyPoints<LogCoord<f64>> {
    let (labelled, light) = log_ticks(lo, hi);
    (lo..hi).log_scale().with_key_points(labelled).with_light_points(light)
}

/// The colour of series `i`.
fn series_colour(i: usize) -> RGBAColor {
    COLOURS[i % COLOURS.len()].mix(1.0)
}

/// The colour of vertical marker `i`: black for the first, grey for the others.
fn marker_colour(i: usize) -> RGBAColor {
    if i == 0 { BLACK.mix(1.0) } else { RGBColor(120, 120, 120).mix(1.0) }
}

/// Legend row height, pixels.
const LEGEND_ROW: i32 = 17;

/// Legend text size, pixels.
const LEGEND_FONT: u32 = 13;

/// Draws `chart` and writes it to `path` as an 8-bit RGB PNG: the plot on the left, its axes
/// fitted to the data, and the legend in a column to its right, where it hides no point.
pub(crate) fn draw(path: &Path, chart: &Chart) -> Result<(), Failure> {
    font().map_err(|e| chart_error(path, e))?;
    let points: Vec<(f64, f64)> =
        chart.series.iter().flat_map(|s| s.points.iter().copied()).filter(usable).collect();
    let (x0, x1) =
        range(points.iter().map(|p| p.0).chain(chart.markers.iter().map(|m| m.1).filter(|x| *x > 0.0)));
    let (y0, y1) = range(points.iter().map(|p| p.1));
    let mut pixels = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| chart_error(path, e))?;
        let root = root.titled(&chart.title, ("sans-serif", 22)).map_err(|e| chart_error(path, e))?;
        let legend_font = TextStyle::from(("sans-serif", LEGEND_FONT).into_font());
        let entries: Vec<(&str, RGBAColor, u32)> = chart
            .series
            .iter()
            .enumerate()
            .map(|(i, s)| (s.label.as_str(), series_colour(i), 2))
            .chain(
                chart.markers.iter().enumerate().map(|(i, (label, _))| (label.as_str(), marker_colour(i), 1)),
            )
            .collect();
        let text_width = entries
            .iter()
            .map(|e| root.estimate_text_size(e.0, &legend_font).map_or(0, |(w, _)| w))
            .max()
            .unwrap_or(0);
        // At most 45% of the width for the legend: a longer label runs out of the picture.
        let legend_width = (text_width + 48).min(SIZE.0 * 45 / 100);
        let (plot_area, legend_area) = root.split_horizontally(SIZE.0 - legend_width);
        let mut c = ChartBuilder::on(&plot_area)
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(log_axis(x0, x1), log_axis(y0, y1))
            .map_err(|e| chart_error(path, e))?;
        c.configure_mesh()
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            // Room for every tick of `log_ticks`.
            .x_labels(64)
            .y_labels(64)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .light_line_style(RGBColor(235, 235, 235))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .draw()
            .map_err(|e| chart_error(path, e))?;
        for (i, s) in chart.series.iter().enumerate() {
            let colour = series_colour(i);
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(usable).collect();
            c.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                .map_err(|e| chart_error(path, e))?;
            c.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, colour.filled())))
                .map_err(|e| chart_error(path, e))?;
        }
        for (i, (_, x)) in chart.markers.iter().enumerate() {
            c.draw_series(LineSeries::new(vec![(*x, y0), (*x, y1)], marker_colour(i).stroke_width(1)))
                .map_err(|e| chart_error(path, e))?;
        }
        for (row, (label, colour, width)) in entries.into_iter().enumerate() {
            let y = 24 + row as i32 * LEGEND_ROW;
            legend_area
                .draw(&PathElement::new(vec![(4, y), (26, y)], colour.stroke_width(width)))
                .map_err(|e| chart_error(path, e))?;
            legend_area
                .draw(&Text::new(label, (32, y - LEGEND_ROW / 2), legend_font.clone()))
                .map_err(|e| chart_error(path, e))?;
        }
        root.present().map_err(|e| chart_error(path, e))?;
    }
    let data = pixels.iter().map(|&b| b as f32 / 255.0).collect();
    let raster = Raster::new(SIZE.0, SIZE.1, 3, data).map_err(|e| chart_error(path, e))?;
    write_raster(path, &raster, &WriteOptions { png_depth: PngDepth::Eight })
        .map_err(|e| chart_error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_keep_two_significant_digits() {
        let labels: Vec<String> =
            [0.002, 0.015, 0.1, 0.25, 1.0, 3.5, 12.0, 150.0, 5e-5].iter().map(tick).collect();
        assert_eq!(labels, ["0.002", "0.015", "0.1", "0.25", "1", "3.5", "12", "150", "5.0e-5"]);
    }

    #[test]
    fn log_ticks_fit_the_range_and_thin_out_over_decades() {
        // Within a decade: every 1..9 x 10^k.
        let (labelled, light) = log_ticks(2.5, 18.0);
        assert_eq!(labelled, [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]);
        assert_eq!(light, labelled);
        // Two decades: 1, 2 and 5 x 10^k labelled, the rest light.
        let (labelled, light) = log_ticks(0.0015, 0.09);
        assert_eq!(labelled.len(), 5);
        assert!(labelled.iter().all(|v| (0.0015..=0.09).contains(v)));
        assert_eq!(light.len(), 17);
        // Five decades: only the powers of ten.
        let (labelled, _) = log_ticks(0.2, 25_000.0);
        assert_eq!(labelled.len(), 5);
    }
}
