//! `lscli bench [APP]`: the speed-vs-accuracy benchmarks of the applications (the library's
//! `apps::*::bench`, the same code as `cargo bench`), written as JSON and PNG charts to a
//! folder and named after the device.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use linesweep::GpuContext;
use linesweep::apps::ao::bench::{AoBenchConfig, AoBenchReport, run_ao_bench};
use linesweep::apps::inpaint::bench::{InpaintBenchConfig, InpaintBenchReport, run_inpaint_bench};
use linesweep::apps::inside::bench::{
    InsideBenchCase, InsideBenchConfig, InsideBenchReport, run_inside_bench,
};
use linesweep::apps::inside::shapes::Builtin;
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::Failure;
use crate::args::Verbosity;
use crate::chart::{Chart, Series, draw};
use crate::output::write_atomically;

/// Which application's benchmark to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum BenchApp {
    /// Ambient obscurance: sweep (both estimators, several variants) vs the brute-force march,
    /// RMSE against a many-azimuth brute force.
    Ao,
    /// Inpainting: sweep (three weights) vs the exact Laplace solve, RMSE over the unknown
    /// pixels.
    Inpaint,
    /// Inside-outside: sweep on built-in meshes, agreement with the winding number.
    Inside,
}

impl BenchApp {
    /// The app's name in file names and in the JSON printed by `--json`.
    fn name(self) -> &'static str {
        match self {
            Self::Ao => "ao",
            Self::Inpaint => "inpaint",
            Self::Inside => "inside",
        }
    }
}

/// Speed-vs-accuracy benchmarks on the current adapter (`LINESWEEP_ADAPTER` picks it): for
/// each app a JSON report (`APP_bench.json`) and an error-vs-time chart (`APP_bench.png`)
/// in --out, both naming the device. The defaults finish in minutes on lavapipe.
#[derive(Debug, Args)]
pub(crate) struct BenchArgs {
    /// The application [default: all of them, one after the other].
    app: Option<BenchApp>,
    /// Folder for the JSON reports and PNG charts.
    #[arg(long, default_value = "bench-out")]
    out: PathBuf,
    /// Timed runs per row after one untimed warm-up run; the median is reported (AO: the
    /// fastest and the median).
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// AO: image sizes of the built-in scene, comma-separated WIDTHxHEIGHT.
    #[arg(long, alias = "sizes", default_value = "512x256")]
    ao_sizes: String,
    /// AO: sweep direction counts, comma-separated.
    #[arg(long, alias = "directions", default_value = "8,16,32")]
    ao_directions: String,
    /// AO: azimuth counts of the brute-force march rows, comma-separated.
    #[arg(long, alias = "brute", default_value = "16,32")]
    ao_brute: String,
    /// AO: fixed-step (HBAO-style) sampler rows, comma-separated AZIMUTHSxSAMPLES.
    #[arg(long, default_value = "4x8,8x8,16x16")]
    ao_fixed: String,
    /// AO: azimuths of the brute-force reference the RMSE is measured against.
    #[arg(long, alias = "reference", default_value_t = 128)]
    ao_reference: usize,
    /// Inpainting: image sizes of the built-in scene, comma-separated WIDTHxHEIGHT (1155x866,
    /// the thesis's size, gets the thesis's cases: 32 directions at spacing 2, 128 at 1).
    #[arg(long, default_value = "512x512")]
    inpaint_sizes: String,
    /// Inpainting: direction counts at spacing 1, comma-separated.
    #[arg(long, default_value = "8,16,32,64")]
    inpaint_directions: String,
    /// Inside: built-in meshes, comma-separated (torus-knot, holed-sphere, box-with-hole, ...).
    #[arg(long, default_value = "torus-knot,holed-sphere")]
    inside_meshes: String,
    /// Inside: voxels along the longest axis, comma-separated (every mesh at every one).
    #[arg(long, default_value = "64,128")]
    inside_resolutions: String,
    /// Inside: sweep direction counts, comma-separated.
    #[arg(long, default_value = "16,32")]
    inside_directions: String,
    /// Also write the peer scripts' inputs (NPY images, OBJ meshes, reference occupancies)
    /// to OUT/peers for `scripts/inpaint_peers.py` and `scripts/inside_peers.py`.
    #[arg(long)]
    peer_inputs: bool,
    /// Print the reports as JSON (one object keyed by app) instead of tables.
    #[arg(long)]
    json: bool,
    /// Instead of measuring, draw APP's chart again from REPORT, the `APP_bench.json` of an
    /// earlier run (of any device), into --out/APP_bench.png; needs APP, not a GPU.
    #[arg(long, value_name = "REPORT")]
    chart_from: Option<PathBuf>,
}

fn usage(message: String) -> Failure {
    Failure { code: 2, message }
}

fn list<T: std::str::FromStr>(flag: &str, s: &str, ok: impl Fn(&T) -> bool) -> Result<Vec<T>, Failure> {
    s.split(',')
        .map(|v| match v.trim().parse::<T>() {
            Ok(n) if ok(&n) => Ok(n),
            _ => Err(usage(format!("--{flag} must list positive whole numbers, got {v:?}"))),
        })
        .collect()
}

fn counts(flag: &str, s: &str) -> Result<Vec<usize>, Failure> {
    list(flag, s, |&n: &usize| n > 0)
}

/// Comma-separated `AxB` pairs of positive numbers; `form` names them in the error.
fn pairs(flag: &str, s: &str, form: &str) -> Result<Vec<(u32, u32)>, Failure> {
    s.split(',')
        .map(|v| {
            let parsed = v.trim().split_once('x').and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)));
            match parsed {
                Some((w, h)) if w > 0 && h > 0 => Ok((w, h)),
                _ => Err(usage(format!("--{flag} must list {form}, got {v:?}"))),
            }
        })
        .collect()
}

fn sizes(flag: &str, s: &str) -> Result<Vec<(u32, u32)>, Failure> {
    pairs(flag, s, "WIDTHxHEIGHT sizes")
}

fn fixed_step_rows(s: &str) -> Result<Vec<(usize, u32)>, Failure> {
    Ok(pairs("ao-fixed", s, "AZIMUTHSxSAMPLES pairs")?.into_iter().map(|(a, n)| (a as usize, n)).collect())
}

fn inside_cases(args: &BenchArgs) -> Result<Vec<InsideBenchCase>, Failure> {
    let resolutions = list("inside-resolutions", &args.inside_resolutions, |&n: &u32| n >= 2)?;
    let mut cases = Vec::new();
    for name in args.inside_meshes.split(',').map(str::trim) {
        let mesh = Builtin::from_name(name).ok_or_else(|| {
            let names: Vec<&str> = Builtin::ALL.iter().map(|b| b.name()).collect();
            usage(format!("--inside-meshes: unknown mesh {name:?}; choose from {}", names.join(", ")))
        })?;
        cases.extend(resolutions.iter().map(|&resolution| InsideBenchCase { mesh, resolution }));
    }
    Ok(cases)
}

/// Where the progress goes: a spinner on a terminal's stderr, rows as a table on stdout.
struct Progress {
    bar: ProgressBar,
    table: bool,
}

impl Progress {
    fn new(verbosity: Verbosity, json: bool) -> Self {
        let bar = if verbosity.quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            ProgressBar::hidden()
        } else {
            let bar = ProgressBar::new_spinner();
            if let Ok(style) = ProgressStyle::with_template("{spinner} {pos} rows [{elapsed_precise}] {msg}")
            {
                bar.set_style(style);
            }
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
            bar
        };
        Self { bar, table: verbosity.text() && !json }
    }

    fn line(&self, text: String) {
        if self.table {
            self.bar.suspend(|| println!("{text}"));
        }
    }

    fn row(&self, text: String) {
        self.bar.inc(1);
        self.bar.set_message(text.split_whitespace().take(4).collect::<Vec<_>>().join(" "));
        self.line(text);
    }
}

fn ms(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |m| format!("{m:.3}"))
}

fn ao(ctx: &GpuContext, args: &BenchArgs, progress: &Progress) -> Result<AoBenchReport, Failure> {
    let config = AoBenchConfig {
        sizes: sizes("ao-sizes", &args.ao_sizes)?,
        directions: counts("ao-directions", &args.ao_directions)?,
        brute_azimuths: counts("ao-brute", &args.ao_brute)?,
        fixed_step: fixed_step_rows(&args.ao_fixed)?,
        reference_azimuths: args.ao_reference,
        runs: args.runs,
    };
    progress.line(format!(
        "{:<10} {:<10} {:>5} {:>7} {:>7} {:<9} {:>8} {:>6} {:>10} {:>8} {:>8}",
        "size",
        "method",
        "dirs",
        "samples",
        "spacing",
        "accum",
        "segment",
        "interp",
        "GPU ms",
        "RMSE",
        "max err"
    ));
    Ok(run_ao_bench(ctx, &config, |r| {
        progress.row(format!(
            "{:<10} {:<10} {:>5} {:>7} {:>7} {:<9} {:>8} {:>6} {:>10.3} {:>8.5} {:>8.4}",
            r.size,
            r.method,
            r.directions,
            r.samples.map_or_else(|| "-".into(), |n| n.to_string()),
            r.spacing,
            r.accumulation,
            r.segment_steps,
            r.interpolate,
            r.gpu_ms,
            r.rmse,
            r.max_error
        ))
    })?)
}

fn ao_chart(r: &AoBenchReport) -> Chart {
    let mut series: Vec<Series> = Vec::new();
    for row in &r.rows {
        let label = if row.method == "brute" {
            format!("{} brute-force march", row.size)
        } else if let Some(samples) = row.samples {
            format!("{} fixed-step (HBAO-style), {samples} samples", row.size)
        } else {
            let lines = if row.interpolate { "exact lines" } else { "pixel centres" };
            let rays = if row.segment_steps == 0 { ", whole rays" } else { "" };
            format!("{} {} spacing {} {}, {lines}{rays}", row.size, row.method, row.spacing, row.accumulation)
        };
        let point = (row.gpu_ms, row.rmse);
        match series.iter_mut().find(|s| s.label == label) {
            Some(s) => s.points.push(point),
            None => series.push(Series { label, points: vec![point] }),
        }
    }
    Chart {
        title: format!("Ambient obscurance: RMSE vs GPU time on {} ({})", r.device, r.backend),
        x_label: "GPU time, ms (fastest run)".into(),
        y_label: format!("RMSE vs {}", r.reference),
        series,
        markers: Vec::new(),
    }
}

fn inpaint(ctx: &GpuContext, args: &BenchArgs, progress: &Progress) -> Result<InpaintBenchReport, Failure> {
    let config = InpaintBenchConfig {
        sizes: sizes("inpaint-sizes", &args.inpaint_sizes)?,
        directions: counts("inpaint-directions", &args.inpaint_directions)?,
        runs: args.runs,
        peer_inputs: args.peer_inputs.then(|| args.out.join("peers").join("inpaint")),
    };
    progress.line(format!(
        "{:<9} {:<8} {:<9} {:>5} {:>4} {:>6} {:>10} {:>10} {:>8} {:>8}",
        "size", "method", "weight", "dirs", "px", "inter", "GPU ms", "wall ms", "RMSE", "max err"
    ));
    Ok(run_inpaint_bench(ctx, &config, |r| {
        progress.row(format!(
            "{:<9} {:<8} {:<9} {:>5} {:>4} {:>6} {:>10} {:>10.3} {:>8.5} {:>8.5}",
            r.size,
            r.method,
            r.weight.as_deref().unwrap_or("-"),
            r.directions,
            r.spacing,
            r.interleave.map_or_else(|| "-".into(), |w| w.to_string()),
            ms(r.gpu_ms),
            r.wall_ms,
            r.rmse,
            r.max_error
        ))
    })?)
}

fn inpaint_chart(r: &InpaintBenchReport) -> Chart {
    let mut series: Vec<Series> = Vec::new();
    let mut markers = Vec::new();
    for row in &r.rows {
        if row.method == "laplace" {
            markers.push((format!("{} Laplace solve (CPU wall, the reference)", row.size), row.wall_ms));
            continue;
        }
        let layout = row.interleave.map_or_else(String::new, |w| format!(", interleave {w}"));
        let label =
            format!("{} {} spacing {}{layout}", row.size, row.weight.as_deref().unwrap_or("?"), row.spacing);
        let point = (row.gpu_ms.unwrap_or(row.wall_ms), row.rmse);
        match series.iter_mut().find(|s| s.label == label) {
            Some(s) => s.points.push(point),
            None => series.push(Series { label, points: vec![point] }),
        }
    }
    Chart {
        title: format!("Inpainting: RMSE vs GPU time on {} ({})", r.device, r.backend),
        x_label: "GPU time, ms (median)".into(),
        y_label: "RMSE over the unknown pixels vs the exact Laplace solution".into(),
        series,
        markers,
    }
}

fn inside(ctx: &GpuContext, args: &BenchArgs, progress: &Progress) -> Result<InsideBenchReport, Failure> {
    let config = InsideBenchConfig {
        cases: inside_cases(args)?,
        directions: counts("inside-directions", &args.inside_directions)?,
        runs: args.runs,
        peer_inputs: args.peer_inputs.then(|| args.out.join("peers").join("inside")),
    };
    progress.line(format!(
        "{:<14} {:>5} {:>5} {:>11} {:>9} {:>10} {:>10}",
        "mesh", "size", "dirs", "GPU ms", "BVH ms", "agreement", "differ"
    ));
    Ok(run_inside_bench(ctx, &config, |r| {
        progress.row(format!(
            "{:<14} {:>5} {:>5} {:>11.1} {:>9.1} {:>10.6} {:>10}",
            r.mesh, r.resolution, r.directions, r.gpu_ms, r.bvh_build_ms, r.agreement, r.differing_voxels
        ))
    })?)
}

/// The floor added to the disagreement so that a perfect row shows on the log axis.
const DISAGREEMENT_FLOOR: f64 = 1e-7;

fn inside_chart(r: &InsideBenchReport) -> Chart {
    let mut series: Vec<Series> = Vec::new();
    for row in &r.rows {
        let label = format!("{} {}^3 ({} triangles)", row.mesh, row.resolution, row.triangles);
        let point = (row.gpu_ms, 1.0 - row.agreement + DISAGREEMENT_FLOOR);
        match series.iter_mut().find(|s| s.label == label) {
            Some(s) => s.points.push(point),
            None => series.push(Series { label, points: vec![point] }),
        }
    }
    let markers = r
        .grids
        .iter()
        .map(|g| (format!("winding number {} {}^3 (CPU wall)", g.mesh, g.resolution), g.reference_ms))
        .collect();
    Chart {
        title: format!("Inside-outside: disagreement vs GPU time on {} ({})", r.device, r.backend),
        x_label: "GPU time, ms (median)".into(),
        y_label: format!("fraction of voxels unlike the winding number (+{DISAGREEMENT_FLOOR:e})"),
        series,
        markers,
    }
}

/// Writes `APP_bench.json` and `APP_bench.png` into `out`; returns the report as JSON.
fn save<R: Serialize>(
    out: &Path,
    app: &str,
    report: &R,
    chart: &Chart,
    progress: &Progress,
) -> Result<Value, Failure> {
    let value = serde_json::to_value(report).map_err(|e| Failure { code: 1, message: e.to_string() })?;
    let text =
        serde_json::to_string_pretty(&value).map_err(|e| Failure { code: 1, message: e.to_string() })?;
    let json_path = out.join(format!("{app}_bench.json"));
    write_atomically(&json_path, text.as_bytes())?;
    let png_path = out.join(format!("{app}_bench.png"));
    draw(&png_path, chart)?;
    progress.line(format!("wrote {} and {}", json_path.display(), png_path.display()));
    Ok(value)
}

/// Reads `path` as a report of one app's bench.
fn read_report<R: DeserializeOwned>(app: BenchApp, path: &Path) -> Result<R, Failure> {
    let fail = |message| Failure { code: 1, message };
    let text =
        std::fs::read_to_string(path).map_err(|e| fail(format!("cannot read {}: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map_err(|e| fail(format!("{} is not a report of `lscli bench {}`: {e}", path.display(), app.name())))
}

/// Draws `app`'s chart from the report at `report` into `out/APP_bench.png`.
fn redraw(app: BenchApp, report: &Path, out: &Path, verbosity: Verbosity) -> Result<(), Failure> {
    let chart = match app {
        BenchApp::Ao => ao_chart(&read_report(app, report)?),
        BenchApp::Inpaint => inpaint_chart(&read_report(app, report)?),
        BenchApp::Inside => inside_chart(&read_report(app, report)?),
    };
    std::fs::create_dir_all(out)
        .map_err(|e| Failure { code: 1, message: format!("cannot write {}: {e}", out.display()) })?;
    let png = out.join(format!("{}_bench.png", app.name()));
    draw(&png, &chart)?;
    if verbosity.text() {
        println!("wrote {}", png.display());
    }
    Ok(())
}

/// Runs `lscli bench`.
pub(crate) fn run(args: &BenchArgs, verbosity: Verbosity) -> Result<(), Failure> {
    if let Some(report) = &args.chart_from {
        let app = args.app.ok_or_else(|| {
            usage("--chart-from needs the APP whose report it reads (ao, inpaint or inside)".into())
        })?;
        return redraw(app, report, &args.out, verbosity);
    }
    if args.runs == 0 {
        return Err(usage("--runs must be at least 1".into()));
    }
    // Check every flag before the first (long) measurement.
    sizes("ao-sizes", &args.ao_sizes)?;
    counts("ao-directions", &args.ao_directions)?;
    counts("ao-brute", &args.ao_brute)?;
    fixed_step_rows(&args.ao_fixed)?;
    sizes("inpaint-sizes", &args.inpaint_sizes)?;
    counts("inpaint-directions", &args.inpaint_directions)?;
    inside_cases(args)?;
    counts("inside-directions", &args.inside_directions)?;
    let ctx = GpuContext::new()?;
    let progress = Progress::new(verbosity, args.json);
    progress
        .line(format!("device: {} ({}, {})", ctx.summary.name, ctx.summary.backend, ctx.summary.driver_info));
    let apps = match args.app {
        Some(app) => vec![app],
        None => vec![BenchApp::Ao, BenchApp::Inpaint, BenchApp::Inside],
    };
    let mut reports = Map::new();
    for app in apps {
        let name = app.name();
        let value = match app {
            BenchApp::Ao => {
                let r = ao(&ctx, args, &progress)?;
                save(&args.out, name, &r, &ao_chart(&r), &progress)?
            }
            BenchApp::Inpaint => {
                let r = inpaint(&ctx, args, &progress)?;
                save(&args.out, name, &r, &inpaint_chart(&r), &progress)?
            }
            BenchApp::Inside => {
                let r = inside(&ctx, args, &progress)?;
                save(&args.out, name, &r, &inside_chart(&r), &progress)?
            }
        };
        reports.insert(name.into(), value);
    }
    progress.bar.finish_and_clear();
    if args.json {
        let text = serde_json::to_string_pretty(&reports)
            .map_err(|e| Failure { code: 1, message: e.to_string() })?;
        println!("{text}");
    }
    Ok(())
}
