//! Diffusion inpainting by line sweeping (thesis ch. 6, after Bowers et al. 2011), with the
//! exact discrete Laplace solution as reference.
//!
//! Known pixels are light sources and unknown ones diffuse reflectors: an unknown pixel p
//! takes the weighted mean of the nearest known pixel in each of k sweep directions. Each
//! ray of a sweep remembers the last known pixel it passed ([`sweep::LastKnown`]), so one
//! sweep per direction finds, for every pixel at once, its hit in the opposite direction;
//! [`sweep::HitMean`] weights the hits ([`Weight`]):
//!
//! - `uniform`: the plain mean of the hits (Bowers et al., the thesis);
//! - `inverse`: hits weighted by `1 / t`, t the distance from p to the hit in pixels;
//! - `two-sided` (default): the directions come in opposite pairs (d, -d), i.e. lines; on
//!   each line through p the hits behind (distance t) and ahead (t') are interpolated
//!   linearly, `(t' c_behind + t c_ahead) / (t + t')`, and the lines are averaged. This is
//!   Gordon–Wixom interpolation, exact for harmonic functions on a disc.
//!
//! A direction that leaves the swept region without a hit contributes nothing; a line with
//! one hit contributes that hit. Unknown pixels that no direction reaches (possible with few
//! directions and tiny known regions far away) are filled from their neighbours afterwards,
//! and counted in the report ([`InpaintReport::unreached`]).
//!
//! Only the unknown region's bounding box grown by one pixel (clipped to the image) is swept
//! ([`Mask::swept_region`]): it holds every unknown pixel and the known pixels around it.
//! Sweep patterns are SnapToGrid (every sample on a pixel centre); `spacing` 2 takes every
//! other ray and layer, 4x fewer samples, at the cost of missing known strokes thinner than
//! the spacing. Colour images are one sweep; the channels only matter in the gather (up to 4
//! per run; more are done 4 at a time).
//!
//! [`inpaint`] runs on the GPU, [`inpaint_cpu`] is its twin on the CPU reference executor,
//! [`laplace::solve`] is the reference.

pub mod bench;
pub mod laplace;
pub mod mask;
mod multigrid;
mod problem;
pub mod scene;
pub mod sweep;

use linesweep_core::cpu::run_two_pass;
use linesweep_core::pattern::{PatternKind, StorageLayout, SweepPattern, build_patterns};
use linesweep_core::plan::{PlanLimits, SweepPlan};
use linesweep_core::{DirectionSet, SweepError};
use linesweep_wgsl::kernel::{self, KernelOptions};
use linesweep_wgsl::{Accumulator, CodegenError, Condenser};
use serde::Serialize;
use thiserror::Error;

pub use mask::{Mask, Region};
use problem::{Problem, problem};
use sweep::{HitMean, LastKnown};

use crate::context::GpuContext;
use crate::error::RuntimeError;
use crate::executor::{BindingInput, RunReport, UploadedBinding, run_with, upload_binding};
use crate::io::Raster;
use crate::prepared::SweepShape;

/// Most channels one gather handles (its output is a `vec4<f32>` per pixel).
pub const CHANNELS_PER_RUN: usize = 4;

/// Binding budget of the CPU executor's plans (lavapipe's limit, which bounds its memory).
pub const CPU_BINDING_BYTES: u64 = 128 << 20;

/// Errors of the inpainting application.
#[derive(Debug, Error)]
pub enum InpaintError {
    /// Bad parameters or input.
    #[error("{0}")]
    Input(String),
    /// Image and mask differ in size.
    #[error("the mask is {}x{} but the image is {}x{}", mask.0, mask.1, image.0, image.1)]
    SizeMismatch {
        /// Image width and height.
        image: (u32, u32),
        /// Mask width and height.
        mask: (u32, u32),
    },
    /// Every pixel is unknown.
    #[error("nothing to diffuse from: every pixel is unknown")]
    NothingToDiffuseFrom,
    /// The Laplace solver stopped before reaching its tolerance.
    #[error(
        "the Laplace solver reached a relative residual of {residual:e} in channel {channel} after {iterations} iterations, not {tolerance:e}"
    )]
    NotConverged {
        /// Channel.
        channel: usize,
        /// Iterations done.
        iterations: usize,
        /// Relative residual reached.
        residual: f64,
        /// Relative residual asked for.
        tolerance: f64,
    },
    /// Pattern or plan error.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// Kernel generation error.
    #[error(transparent)]
    Codegen(#[from] CodegenError),
    /// Device error.
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
}

/// How the hits of the sweep directions are weighted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Weight {
    /// The mean of the hits (Bowers et al. 2011; the thesis).
    Uniform,
    /// Hits weighted by the inverse of their distance.
    Inverse,
    /// Per line, the linear interpolation of the hits behind and ahead (Gordon–Wixom).
    TwoSided,
}

impl Weight {
    /// The tag the WGSL accumulator switches on.
    pub fn tag(self) -> u32 {
        match self {
            Weight::Uniform => 0,
            Weight::Inverse => 1,
            Weight::TwoSided => 2,
        }
    }

    /// The name `--weight` takes.
    pub fn name(self) -> &'static str {
        match self {
            Weight::Uniform => "uniform",
            Weight::Inverse => "inverse",
            Weight::TwoSided => "two-sided",
        }
    }
}

/// Parameters of an inpainting sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InpaintParams {
    /// Number of sweep directions k (even for two-sided weights: k / 2 lines).
    pub directions: usize,
    /// Weighting of the hits.
    pub weight: Weight,
    /// SnapToGrid ray and step spacing in pixels (1 = every pixel sampled once per direction).
    pub spacing: u32,
    /// Angle of the first direction, radians; the others follow at equal steps.
    pub rotation: f64,
    /// Largest buffer binding the plan may use, bytes (`None`: the device's limit on the
    /// GPU, [`CPU_BINDING_BYTES`] on the CPU); smaller values split the sweep into more
    /// batches.
    pub max_binding_bytes: Option<u64>,
    /// Sweep-data layout: `None` stores each ray's samples contiguously; `Some(w)` interleaves
    /// groups of `w` rays so that neighbouring threads write neighbouring words (thesis 8.1).
    pub interleave: Option<u32>,
}

impl Default for InpaintParams {
    fn default() -> Self {
        Self {
            directions: 64,
            weight: Weight::TwoSided,
            spacing: 1,
            rotation: 0.0,
            max_binding_bytes: None,
            interleave: None,
        }
    }
}

impl InpaintParams {
    /// Checks the parameters; the message says what to change.
    pub fn validate(&self) -> Result<(), InpaintError> {
        let bad = |m: String| Err(InpaintError::Input(m));
        if self.directions == 0 {
            return bad("at least one direction is needed".into());
        }
        if self.weight == Weight::TwoSided && !self.directions.is_multiple_of(2) {
            return bad(format!(
                "two-sided weights sweep lines both ways, so the number of directions must be even, got {}",
                self.directions
            ));
        }
        if self.spacing == 0 {
            return bad("spacing must be at least 1 pixel".into());
        }
        if self.interleave == Some(0) {
            return bad("an interleave width must be at least 1 ray".into());
        }
        if !self.rotation.is_finite() {
            return bad(format!("rotation {} must be finite", self.rotation));
        }
        Ok(())
    }
}

/// The sweep directions: for an even count k, k / 2 lines at equal angles from `rotation`
/// over [0, pi), each as the pair (d, -d) at indices (2j, 2j + 1), which together are k equal
/// steps around the circle; for an odd count (uniform and inverse weights only), k equal
/// steps around the circle.
pub fn directions(params: &InpaintParams) -> Result<DirectionSet, InpaintError> {
    params.validate()?;
    let k = params.directions;
    let vectors: Vec<Vec<f64>> = if k.is_multiple_of(2) {
        (0..k / 2)
            .flat_map(|j| {
                let a = params.rotation + std::f64::consts::PI * j as f64 / (k / 2) as f64;
                let (s, c) = a.sin_cos();
                [vec![c, s], vec![-c, -s]]
            })
            .collect()
    } else {
        (0..k)
            .map(|i| {
                let a = params.rotation + std::f64::consts::TAU * i as f64 / k as f64;
                vec![a.cos(), a.sin()]
            })
            .collect()
    };
    Ok(DirectionSet::from_vectors(2, &vectors)?)
}

/// What an inpainting run did.
#[derive(Debug, Clone, Serialize)]
pub struct InpaintReport {
    /// Image width and height.
    pub size: (u32, u32),
    /// Unknown pixels.
    pub unknown: usize,
    /// The swept region (`None` when nothing is unknown).
    pub swept: Option<Region>,
    /// Pixels swept (the region's area).
    pub swept_cells: u64,
    /// Swept pixels as a fraction of the image.
    pub swept_fraction: f64,
    /// Unknown pixels no direction reached, filled from their neighbours.
    pub unreached: usize,
    /// Sweep directions.
    pub directions: usize,
    /// One GPU run report per group of up to four channels (empty on the CPU).
    pub runs: Vec<RunReport>,
    /// Sum of the runs' GPU pass times, ms (`None` on the CPU or without timestamps).
    pub gpu_ms: Option<f64>,
    /// Wall time of the whole call, ms.
    pub wall_ms: f64,
}

/// An inpainted image and its report.
#[derive(Debug, Clone)]
pub struct InpaintOutput {
    /// The input with its unknown pixels filled; known pixels are unchanged.
    pub image: Raster,
    /// The report.
    pub report: InpaintReport,
}

/// The SnapToGrid patterns over a problem's region.
fn patterns(p: &Problem, params: &InpaintParams) -> Result<Vec<SweepPattern>, InpaintError> {
    let dirs = directions(params)?;
    let kind = PatternKind::SnapToGrid { spacing: params.spacing };
    let layout =
        params.interleave.map_or(StorageLayout::Contiguous, |width| StorageLayout::Interleaved { width });
    Ok(build_patterns(&p.grid, &p.grid.space(), &dirs, kind, layout)?)
}

/// Runs `group` (the region values of channels `[first, first + count)`, 4 per cell) for
/// every channel group and assembles the region values, `channels` per cell, with the
/// unreached cells filled: `(values, unreached)`.
fn assemble(
    p: &Problem,
    mut group: impl FnMut(usize, usize) -> Result<Vec<[f32; 4]>, InpaintError>,
) -> Result<(Vec<f32>, usize), InpaintError> {
    let c = p.channels;
    let mut values = vec![0.0f32; p.known.len() * c];
    for first in (0..c).step_by(CHANNELS_PER_RUN) {
        let count = CHANNELS_PER_RUN.min(c - first);
        for (cell, v) in group(first, count)?.iter().enumerate() {
            values[cell * c + first..cell * c + first + count].copy_from_slice(&v[..count]);
        }
    }
    let unreached = p.fill_unreached(&mut values, c);
    Ok((values, unreached))
}

fn report(image: &Raster, mask: &Mask, p: Option<&Problem>, params: &InpaintParams) -> InpaintReport {
    let swept_cells = p.map_or(0, |p| p.region.cells());
    InpaintReport {
        size: (image.width, image.height),
        unknown: mask.unknown_count(),
        swept: p.map(|p| p.region),
        swept_cells,
        swept_fraction: swept_cells as f64 / (image.width as f64 * image.height as f64),
        unreached: 0,
        directions: params.directions,
        runs: Vec::new(),
        gpu_ms: None,
        wall_ms: 0.0,
    }
}

/// Inpaints the unknown pixels of `image` by line sweeping on the GPU.
pub fn inpaint(
    ctx: &GpuContext,
    image: &Raster,
    mask: &Mask,
    params: &InpaintParams,
) -> Result<InpaintOutput, InpaintError> {
    inpaint_on(ctx, image, mask, None, params)
}

/// An image and mask's sweep inputs (the known cells' bits and the colours of each group of
/// four channels) on one device ([`upload`]), for inpaintings of the same image and mask with
/// other parameters ([`inpaint_uploaded`]) that skip the upload.
#[derive(Debug, Clone)]
pub struct InpaintUpload {
    size: (u32, u32, u32),
    /// The known bits and one colour binding per channel group; `None` with nothing to fill.
    inputs: Option<(UploadedBinding, Vec<UploadedBinding>)>,
}

/// Uploads the sweep inputs of `image` and `mask` to `ctx`.
pub fn upload(ctx: &GpuContext, image: &Raster, mask: &Mask) -> Result<InpaintUpload, InpaintError> {
    let size = (image.width, image.height, image.channels);
    let Some(p) = problem(image, mask)? else {
        return Ok(InpaintUpload { size, inputs: None });
    };
    let device = ctx.plan_limits().max_binding_bytes;
    let known_bits = p.known_bits();
    let condenser = LastKnown { known_bits: &known_bits };
    let known = upload_binding(ctx, &condenser.bindings()[0], bytemuck::cast_slice(&known_bits));
    let colours = (0..p.channels)
        .step_by(CHANNELS_PER_RUN)
        .map(|first| {
            let colours = p.channel_group(first, CHANNELS_PER_RUN.min(p.channels - first));
            let accumulator = HitMean {
                weight: Weight::Uniform,
                colours: &colours,
                width: p.width(),
                known: condenser.clone(),
                max_binding_bytes: device,
            };
            upload_binding(ctx, &accumulator.bindings()[0], bytemuck::cast_slice(&colours))
        })
        .collect();
    Ok(InpaintUpload { size, inputs: Some((known, colours)) })
}

/// [`inpaint`] reading the sweep inputs `upload` (made by [`upload`] from this image and mask
/// on this device) instead of uploading them again.
pub fn inpaint_uploaded(
    ctx: &GpuContext,
    image: &Raster,
    mask: &Mask,
    upload: &InpaintUpload,
    params: &InpaintParams,
) -> Result<InpaintOutput, InpaintError> {
    if upload.size != (image.width, image.height, image.channels) {
        return Err(InpaintError::Input(format!(
            "the upload was made from a {}x{} image of {} channels, this one is {}x{} of {}",
            upload.size.0, upload.size.1, upload.size.2, image.width, image.height, image.channels
        )));
    }
    inpaint_on(ctx, image, mask, Some(upload), params)
}

fn inpaint_on(
    ctx: &GpuContext,
    image: &Raster,
    mask: &Mask,
    upload: Option<&InpaintUpload>,
    params: &InpaintParams,
) -> Result<InpaintOutput, InpaintError> {
    let start = std::time::Instant::now();
    params.validate()?;
    let Some(p) = problem(image, mask)? else {
        let mut report = report(image, mask, None, params);
        report.wall_ms = start.elapsed().as_secs_f64() * 1e3;
        return Ok(InpaintOutput { image: image.clone(), report });
    };
    let patterns = patterns(&p, params)?;
    let device = ctx.plan_limits().max_binding_bytes;
    let limits = PlanLimits::binding(params.max_binding_bytes.map_or(device, |b| b.min(device)));
    let known_bits = p.known_bits();
    let mut runs = Vec::new();
    let (values, unreached) = assemble(&p, |first, count| {
        let colours = p.channel_group(first, count);
        let condenser = LastKnown { known_bits: &known_bits };
        let accumulator = HitMean {
            weight: params.weight,
            colours: &colours,
            width: p.width(),
            known: condenser.clone(),
            max_binding_bytes: device,
        };
        let k = kernel::two_pass(KernelOptions::new(2), &condenser, &accumulator)?;
        let plan = SweepPlan::new(&patterns, k.sweep_data_bytes, limits)?;
        let inputs = match upload.and_then(|u| u.inputs.as_ref()) {
            Some((known, colours)) => {
                [BindingInput::Uploaded(known), BindingInput::Uploaded(&colours[first / CHANNELS_PER_RUN])]
            }
            None => [
                BindingInput::Bytes(bytemuck::cast_slice(&known_bits)),
                BindingInput::Bytes(bytemuck::cast_slice(&colours)),
            ],
        };
        let shape = SweepShape { grid: &p.grid, patterns: &patterns, plan: &plan };
        let out = run_with(ctx, &k, &shape, &inputs)?;
        let values = out.values_f32().chunks_exact(4).map(|v| [v[0], v[1], v[2], v[3]]).collect();
        runs.push(out.report);
        Ok(values)
    })?;
    let mut report = report(image, mask, Some(&p), params);
    report.unreached = unreached;
    report.gpu_ms = runs.iter().map(|r| r.gpu_ms).sum();
    report.runs = runs;
    report.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(InpaintOutput { image: p.paste(image, &values), report })
}

/// [`inpaint`] on the CPU reference executor (the GPU kernel's twin).
pub fn inpaint_cpu(
    image: &Raster,
    mask: &Mask,
    params: &InpaintParams,
) -> Result<InpaintOutput, InpaintError> {
    let start = std::time::Instant::now();
    params.validate()?;
    let Some(p) = problem(image, mask)? else {
        let mut report = report(image, mask, None, params);
        report.wall_ms = start.elapsed().as_secs_f64() * 1e3;
        return Ok(InpaintOutput { image: image.clone(), report });
    };
    let patterns = patterns(&p, params)?;
    let limits = PlanLimits::binding(params.max_binding_bytes.unwrap_or(CPU_BINDING_BYTES));
    let plan = SweepPlan::new(&patterns, 4, limits)?;
    let known_bits = p.known_bits();
    let (values, unreached) = assemble(&p, |first, count| {
        let colours = p.channel_group(first, count);
        let condenser = LastKnown { known_bits: &known_bits };
        let accumulator = HitMean {
            weight: params.weight,
            colours: &colours,
            width: p.width(),
            known: condenser.clone(),
            max_binding_bytes: u64::MAX,
        };
        Ok(run_two_pass(&p.grid, &patterns, &plan, &condenser, &accumulator))
    })?;
    let mut report = report(image, mask, Some(&p), params);
    report.unreached = unreached;
    report.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(InpaintOutput { image: p.paste(image, &values), report })
}

/// Error of a result against a reference over the unknown pixels, all channels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// Root mean square error.
    pub rmse: f64,
    /// Largest absolute error.
    pub max_error: f64,
    /// Unknown pixels compared.
    pub pixels: usize,
}

/// [`Comparison`] of `result` against `reference` (same size and channels) over the
/// unknown pixels of `mask`.
pub fn compare(result: &Raster, reference: &Raster, mask: &Mask) -> Result<Comparison, InpaintError> {
    let same = |r: &Raster| {
        (r.width, r.height, r.channels) == (reference.width, reference.height, reference.channels)
    };
    if !same(result) || (mask.width, mask.height) != (reference.width, reference.height) {
        return Err(InpaintError::Input("result, reference and mask must have the same size".into()));
    }
    let c = reference.channels as usize;
    let (mut sum, mut n, mut max) = (0.0f64, 0usize, 0.0f64);
    for (i, _) in mask.unknown.iter().enumerate().filter(|(_, u)| **u) {
        for k in 0..c {
            let d = (result.data[i * c + k] as f64 - reference.data[i * c + k] as f64).abs();
            sum += d * d;
            max = max.max(d);
        }
        n += 1;
    }
    let rmse = if n == 0 { 0.0 } else { (sum / (n * c) as f64).sqrt() };
    Ok(Comparison { rmse, max_error: max, pixels: n })
}
