//! The inpainting speed-vs-accuracy benchmark that `cargo bench --bench inpaint` and
//! `lscli bench inpaint` run: the line sweep with all three weights on the built-in scene
//! (at the thesis's 1155x866: 32 directions at spacing 2 and 128 at spacing 1, the latter also
//! with interleaved sweep data; at other sizes [`InpaintBenchConfig::directions`] at spacing
//! 1), each timed by GPU timestamps (median of [`InpaintBenchConfig::runs`]) and compared by
//! RMSE and max error over the unknown pixels with the exact Laplace solution, whose solve is
//! timed in the same run (wall time on the CPU, all cores).
//!
//! With [`InpaintBenchConfig::peer_inputs`] each size's image, mask, Laplace solution and
//! two-sided sweep at the most directions are written there as NPY
//! (`SIZE_{image,mask,laplace,sweep}.npy`) for `scripts/inpaint_peers.py` (OpenCV, pyamg) and
//! `scripts/plot_inpaint_bench.py`.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::laplace::{LaplaceOptions, solve};
use super::scene::builtin_scene;
use super::{InpaintError, InpaintParams, Weight, compare, inpaint};
use crate::context::GpuContext;
use crate::io::{Raster, WriteOptions, write_raster};

/// The weights every case is measured with.
const WEIGHTS: [Weight; 3] = [Weight::Uniform, Weight::Inverse, Weight::TwoSided];

/// The thesis's image size, measured with its own cases.
const THESIS_SIZE: (u32, u32) = (1155, 866);

/// What to measure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InpaintBenchConfig {
    /// Image sizes (width, height) of the built-in scene, pixels.
    pub sizes: Vec<(u32, u32)>,
    /// Direction counts swept at spacing 1 at every size but 1155x866.
    pub directions: Vec<usize>,
    /// Timed runs per row (the median is kept).
    pub runs: usize,
    /// Folder for the peer scripts' NPY inputs, or `None` to write none.
    pub peer_inputs: Option<PathBuf>,
}

impl Default for InpaintBenchConfig {
    fn default() -> Self {
        Self {
            sizes: vec![THESIS_SIZE, (512, 512)],
            directions: vec![8, 16, 32, 64, 128],
            runs: 3,
            peer_inputs: None,
        }
    }
}

/// One measured configuration: a line sweep, or the Laplace solve it is compared with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InpaintBenchRow {
    /// Image size, `WIDTHxHEIGHT`.
    pub size: String,
    /// `sweep` or `laplace`.
    pub method: String,
    /// Weight of the sweep (`uniform`, `inverse`, `two-sided`); `None` for the solve.
    pub weight: Option<String>,
    /// Sweep directions (0 for the solve).
    pub directions: usize,
    /// Ray spacing in pixels (0 for the solve).
    pub spacing: u32,
    /// Interleave width of the sweep data, `None` for contiguous storage.
    pub interleave: Option<u32>,
    /// Median GPU time of the sweep, ms (wall time without timestamps); `None` for the solve.
    pub gpu_ms: Option<f64>,
    /// Sweep passes of the last run, ms.
    pub sweep_ms: Option<f64>,
    /// Gather passes of the last run, ms.
    pub gather_ms: Option<f64>,
    /// Finish pass of the last run, ms.
    pub finish_ms: Option<f64>,
    /// Direction batches of the plan.
    pub batches: usize,
    /// Rays and samples of the sweep.
    pub rays: u64,
    /// Samples of the sweep.
    pub samples: u64,
    /// Unknown pixels no direction reached.
    pub unreached: usize,
    /// Median wall time, ms: of the whole sweep call, or of the Laplace solve (CPU).
    pub wall_ms: f64,
    /// Unknown pixels (the solve's system size).
    pub unknowns: usize,
    /// The solve's conjugate-gradient iterations per channel.
    pub iterations: Vec<usize>,
    /// The solve's relative residual per channel.
    pub relative_residual: Vec<f64>,
    /// RMSE over the unknown pixels against the Laplace solution (0 for the solve itself).
    pub rmse: f64,
    /// Largest absolute error over the unknown pixels.
    pub max_error: f64,
}

/// The benchmark's result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InpaintBenchReport {
    /// Adapter name.
    pub device: String,
    /// Backend, e.g. Vulkan.
    pub backend: String,
    /// Driver and its version.
    pub driver: String,
    /// Timed runs per row.
    pub runs: usize,
    /// The image measured.
    pub scene: String,
    /// What the errors are measured against.
    pub reference: String,
    /// CPU threads the Laplace solver could use.
    pub cpu_threads: usize,
    /// What was measured.
    pub config: InpaintBenchConfig,
    /// The rows, in measuring order (each size's solve first).
    pub rows: Vec<InpaintBenchRow>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `(directions, spacing, interleave)` of the sweeps measured at `size`.
fn cases(size: (u32, u32), config: &InpaintBenchConfig) -> Vec<(usize, u32, Option<u32>)> {
    if size == THESIS_SIZE {
        vec![(32, 2, None), (128, 1, None), (128, 1, Some(32))]
    } else {
        config.directions.iter().map(|&k| (k, 1, None)).collect()
    }
}

fn write_peer_input(config: &InpaintBenchConfig, file: String, raster: &Raster) -> Result<(), InpaintError> {
    match &config.peer_inputs {
        Some(dir) => write_raster(dir.join(file), raster, &WriteOptions::default())
            .map_err(|e| InpaintError::Input(format!("cannot write a peer input: {e}"))),
        None => Ok(()),
    }
}

/// Runs the benchmark on `ctx`; `progress` hears each row as it is measured.
pub fn run_inpaint_bench(
    ctx: &GpuContext,
    config: &InpaintBenchConfig,
    mut progress: impl FnMut(&InpaintBenchRow),
) -> Result<InpaintBenchReport, InpaintError> {
    if config.runs == 0 || config.sizes.is_empty() {
        return Err(InpaintError::Input("the inpainting bench needs at least one size and one run".into()));
    }
    let mut rows = Vec::new();
    let mut record = |row: InpaintBenchRow| {
        progress(&row);
        rows.push(row);
    };
    for &size in &config.sizes {
        let name = format!("{}x{}", size.0, size.1);
        let (image, mask) = builtin_scene(size.0, size.1);
        let mut laplace_ms = Vec::new();
        let mut reference = None;
        for _ in 0..config.runs {
            let out = solve(&image, &mask, &LaplaceOptions::default())?;
            laplace_ms.push(out.report.wall_ms);
            reference = Some(out);
        }
        let Some(reference) = reference else { unreachable!("runs > 0") };
        let r = &reference.report;
        record(InpaintBenchRow {
            size: name.clone(),
            method: "laplace".into(),
            weight: None,
            directions: 0,
            spacing: 0,
            interleave: None,
            gpu_ms: None,
            sweep_ms: None,
            gather_ms: None,
            finish_ms: None,
            batches: 0,
            rays: 0,
            samples: 0,
            unreached: 0,
            wall_ms: median(laplace_ms),
            unknowns: r.unknowns,
            iterations: r.iterations.clone(),
            relative_residual: r.relative_residual.clone(),
            rmse: 0.0,
            max_error: 0.0,
        });
        write_peer_input(config, format!("{name}_image.npy"), &image)?;
        let flags = mask.unknown.iter().map(|&u| if u { 1.0 } else { 0.0 }).collect();
        let flags = Raster::new(size.0, size.1, 1, flags).map_err(|e| InpaintError::Input(e.to_string()))?;
        write_peer_input(config, format!("{name}_mask.npy"), &flags)?;
        write_peer_input(config, format!("{name}_laplace.npy"), &reference.image)?;
        let size_cases = cases(size, config);
        let most = size_cases.iter().map(|c| c.0).max();
        for &(directions, spacing, interleave) in &size_cases {
            for weight in WEIGHTS {
                let p = InpaintParams { directions, weight, spacing, interleave, ..Default::default() };
                // The first run compiles the pipelines (lavapipe compiles at first dispatch).
                inpaint(ctx, &image, &mask, &p)?;
                let mut times = Vec::new();
                let mut walls = Vec::new();
                let mut last = None;
                for _ in 0..config.runs {
                    let out = inpaint(ctx, &image, &mask, &p)?;
                    times.push(out.report.gpu_ms.unwrap_or(out.report.wall_ms));
                    walls.push(out.report.wall_ms);
                    last = Some(out);
                }
                let Some(out) = last else { unreachable!("runs > 0") };
                if weight == Weight::TwoSided
                    && spacing == 1
                    && interleave.is_none()
                    && Some(directions) == most
                {
                    write_peer_input(config, format!("{name}_sweep.npy"), &out.image)?;
                }
                let c = compare(&out.image, &reference.image, &mask)?;
                let runs = &out.report.runs;
                let passes = |f: fn(&crate::executor::BatchReport) -> Option<f64>| {
                    runs.iter().flat_map(|r| &r.batches).map(f).sum::<Option<f64>>()
                };
                record(InpaintBenchRow {
                    size: name.clone(),
                    method: "sweep".into(),
                    weight: Some(weight.name().into()),
                    directions,
                    spacing,
                    interleave,
                    gpu_ms: Some(median(times)),
                    sweep_ms: passes(|b| b.sweep_ms),
                    gather_ms: passes(|b| b.gather_ms),
                    finish_ms: runs.iter().map(|r| r.finish_ms).sum(),
                    batches: runs.first().map_or(0, |r| r.batches.len()),
                    rays: runs.first().map_or(0, |r| r.rays),
                    samples: runs.first().map_or(0, |r| r.samples),
                    unreached: out.report.unreached,
                    wall_ms: median(walls),
                    unknowns: out.report.unknown,
                    iterations: Vec::new(),
                    relative_residual: Vec::new(),
                    rmse: c.rmse,
                    max_error: c.max_error,
                });
            }
        }
    }
    Ok(InpaintBenchReport {
        device: ctx.summary.name.clone(),
        backend: ctx.summary.backend.clone(),
        driver: format!("{} {}", ctx.summary.driver, ctx.summary.driver_info),
        runs: config.runs,
        scene: "built-in inpainting scene (scene::builtin_scene)".into(),
        reference:
            "exact discrete Laplace solution (5-point, zero gradient at the border, relative residual 1e-6)"
                .into(),
        cpu_threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        config: config.clone(),
        rows,
    })
}
