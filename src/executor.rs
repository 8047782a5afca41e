//! Executes a [`SweepPlan`] with a generated [`Kernel`]: batch by batch, a sweep pass and (in
//! two-pass mode) a gather pass, then a finish pass; GPU timestamps per pass where available.

use std::ops::Range;
use std::time::Instant;

use linesweep_core::pattern::{PatternGeometry, RayRecord, SweepPattern};
use linesweep_core::plan::{Batch, SweepPlan};
use linesweep_core::space::CellGrid;
use linesweep_wgsl::kernel::{KIND_SNAP, KIND_UNIFORM, part_record};
use linesweep_wgsl::types::stride_of;
use linesweep_wgsl::{Binding, Kernel, KernelOptions, Mode, StructWriter};
use serde::Serialize;

use crate::context::GpuContext;
use crate::error::RuntimeError;
use crate::gpu::{read_back, scoped, storage_buffer, submit_timed};
use crate::prepared::{SweepCore, SweepShape};
use crate::workgroup_order::{order_on, workgroup_order};

/// A sweep to run: the grid, one pattern per direction, the plan and the user's inputs
/// (bind group 1, in the kernel's binding order, as raw bytes).
#[derive(Debug, Clone, Copy)]
pub struct SweepJob<'a> {
    /// The raster of output cells.
    pub grid: &'a CellGrid,
    /// One pattern per direction.
    pub patterns: &'a [SweepPattern],
    /// The batches.
    pub plan: &'a SweepPlan,
    /// Contents of the user bindings.
    pub inputs: &'a [&'a [u8]],
}

impl<'a> SweepJob<'a> {
    /// The grid, patterns and plan, without the inputs.
    pub fn shape(&self) -> SweepShape<'a> {
        SweepShape { grid: self.grid, patterns: self.patterns, plan: self.plan }
    }
}

/// A user binding's contents uploaded to one device ([`upload_binding`]), to be reused by
/// later runs on that device ([`run_with`]): one storage buffer per binding buffer.
#[derive(Debug, Clone)]
pub struct UploadedBinding {
    buffers: Vec<wgpu::Buffer>,
    bytes: usize,
}

impl UploadedBinding {
    /// Bytes of the contents (before padding to whole words).
    pub fn bytes(&self) -> usize {
        self.bytes
    }
}

/// The contents of one user binding of [`run_with`].
#[derive(Debug, Clone, Copy)]
pub enum BindingInput<'a> {
    /// Host bytes, uploaded for the run.
    Bytes(&'a [u8]),
    /// Buffers uploaded before on the same device.
    Uploaded(&'a UploadedBinding),
}

impl BindingInput<'_> {
    fn len(&self) -> usize {
        match self {
            BindingInput::Bytes(b) => b.len(),
            BindingInput::Uploaded(u) => u.bytes,
        }
    }
}

/// Uploads `bytes` as the contents of `binding` to `ctx`, split as the binding's chunks are
/// (see [`Binding::read_chunked`]), for runs that reuse it.
pub fn upload_binding(ctx: &GpuContext, binding: &Binding, bytes: &[u8]) -> UploadedBinding {
    let buffers = split_input(bytes, binding).into_iter().map(|part| upload_part(ctx, part)).collect();
    UploadedBinding { buffers, bytes: bytes.len() }
}

/// One storage buffer holding `part` (padded to whole words by [`storage_buffer`]).
fn upload_part(ctx: &GpuContext, part: &[u8]) -> wgpu::Buffer {
    storage_buffer(ctx, "user input", part)
}

/// Timing and memory of one batch.
#[derive(Debug, Clone, Serialize)]
pub struct BatchReport {
    /// Directions (parts) in the batch.
    pub parts: usize,
    /// Rays swept.
    pub rays: u64,
    /// Threads of the sweep dispatch (rays, or ray segments with `segment_steps`).
    pub threads: u64,
    /// Device bytes the batch needs.
    pub bytes: u64,
    /// GPU time of the sweep pass, ms; with [`Timing::Wall`] the wall time of the batch's
    /// whole submission.
    pub sweep_ms: Option<f64>,
    /// GPU time of the gather pass, ms (two-pass only).
    pub gather_ms: Option<f64>,
    /// Index of the device that ran the batch (0 on one device; see
    /// [`crate::spread::run_spread`]).
    pub device: usize,
}

/// How a run's GPU times were taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Timing {
    /// GPU timestamps around each pass.
    Timestamps,
    /// The wall time of each batch's submission to its completion, in `sweep_ms` (gathers and
    /// finish included): on CPU devices, whose timestamps are not trustworthy, and on devices
    /// without timestamps.
    Wall,
}

impl BatchReport {
    /// The report of `batch`, swept by `threads` threads on device `device` in passes of
    /// which `gathers` gathers, from `times`: per-pass milliseconds when `timestamps`, else
    /// one wall time (or none).
    pub(crate) fn measured(
        batch: &Batch,
        threads: u64,
        gathers: usize,
        (times, timestamps): (&[f64], bool),
        device: usize,
    ) -> Self {
        Self {
            parts: batch.parts.len(),
            rays: batch.rays(),
            threads,
            bytes: batch.bytes(),
            sweep_ms: times.first().copied(),
            gather_ms: (timestamps && gathers > 0 && times.len() > gathers)
                .then(|| times[1..=gathers].iter().sum()),
            device,
        }
    }
}

/// What a run did: serialisable, for `--json` reports.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// Adapter name (names joined by " + " for a run on several devices).
    pub adapter: String,
    /// Devices the batches were spread over (1 unless [`crate::spread::run_spread`]).
    pub devices: usize,
    /// Backend.
    pub backend: String,
    /// "two-pass" or "direct".
    pub mode: &'static str,
    /// Dimension.
    pub dim: usize,
    /// Cells per axis.
    pub grid: Vec<u32>,
    /// Number of directions.
    pub directions: usize,
    /// Rays over all directions.
    pub rays: u64,
    /// Samples over all directions.
    pub samples: u64,
    /// Most samples per ray segment of the sweep (each part's segments are of one length up to
    /// this; 0: one thread per whole ray).
    pub segment_steps: u32,
    /// Fewest samples per ray segment of any direction: below `segment_steps` where
    /// [`KernelOptions::drift_segments`] shortened a slowly drifting direction's (0: whole
    /// rays).
    pub shortest_segment_steps: u32,
    /// The order the sweep dispatches ran their workgroups in (on the first device of a
    /// spread run): "thread" or "longest-first" ([`linesweep_wgsl::WorkgroupOrder`]).
    pub workgroup_order: &'static str,
    /// Per-batch figures.
    pub batches: Vec<BatchReport>,
    /// Cell windows each gather and finish pass was split into (1 unless the accumulator
    /// state or output exceeds one binding).
    pub cell_chunks: usize,
    /// GPU time of the finish pass, ms.
    pub finish_ms: Option<f64>,
    /// Sum of all GPU pass times, ms.
    pub gpu_ms: Option<f64>,
    /// How the times were taken.
    pub timing: Timing,
    /// Wall time of the whole run including uploads and readback, ms.
    pub wall_ms: f64,
}

/// The output buffer's bytes and the report.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Output buffer contents (cells x output bytes).
    pub output: Vec<u8>,
    /// The report.
    pub report: RunReport,
}

impl RunOutput {
    /// The output as `u32` words.
    pub fn words_u32(&self) -> Vec<u32> {
        bytemuck::pod_collect_to_vec(&self.output)
    }

    /// The output as `f32` values.
    pub fn values_f32(&self) -> Vec<f32> {
        bytemuck::pod_collect_to_vec(&self.output)
    }
}

pub(crate) fn to_u32(x: u64, what: &str) -> Result<u32, RuntimeError> {
    u32::try_from(x).map_err(|_| RuntimeError::Input(format!("{what} {x} exceeds 32-bit GPU arithmetic")))
}

fn to_i32(x: i64, what: &str) -> Result<i32, RuntimeError> {
    i32::try_from(x).map_err(|_| RuntimeError::Input(format!("{what} {x} exceeds 32-bit GPU arithmetic")))
}

/// How the rays of one part are cut into segments: every ray gets `per_ray` segments of
/// `length` ray steps from step `origin` (the part's first ray step) on, so that the
/// segments of all its rays begin at the same steps; a segment a ray does not reach is an
/// idle thread.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Segments {
    /// The part's first ray step.
    pub(crate) origin: i64,
    /// Segments per ray.
    pub(crate) per_ray: u64,
    /// Ray steps per segment; 0 for whole rays.
    pub(crate) length: u32,
}

/// The [`Segments`] of each part of `batch`: one per ray without `segment_steps`, else as
/// many as cover the steps of the part's rays from the first to the last.
pub(crate) fn segments_of(kernel: &Kernel, patterns: &[SweepPattern], batch: &Batch) -> Vec<Segments> {
    batch
        .parts
        .iter()
        .map(|part| {
            let pattern = &patterns[part.direction];
            segments_over(&pattern.rays()[part.rays.clone()], pattern_segment_steps(&kernel.options, pattern))
        })
        .collect()
}

/// The most ray steps per segment of `pattern`'s rays under `options` (0: whole rays):
/// `segment_steps`, shortened by `drift_segments` for a direction that drifts slowly across
/// the grid.
pub(crate) fn pattern_segment_steps(options: &KernelOptions, pattern: &SweepPattern) -> u32 {
    match (options.segment_steps, options.drift_segments) {
        (0, _) | (_, None) => options.segment_steps,
        (longest, Some(drift)) => drift.segment_steps(pattern.grid_drift(), longest),
    }
}

/// The [`Segments`] of a part of `rays` cut into segments of at most `steps` ray steps (0:
/// whole rays): as few as cover the steps from the first ray's start to the last one's end,
/// of equal length (the span over their count, rounded up).
fn segments_over(rays: &[RayRecord], steps: u32) -> Segments {
    let origin = rays.iter().map(|r| r.first_step as i64).min().unwrap_or(0);
    let end = rays.iter().map(|r| r.first_step as i64 + r.steps as i64).max().unwrap_or(origin);
    let span = (end - origin) as u64;
    match steps {
        0 => Segments { origin, per_ray: 1, length: 0 },
        _ => {
            let per_ray = span.div_ceil(steps as u64).max(1);
            // At most `steps`, so it fits a u32.
            let length = span.div_ceil(per_ray).max(1) as u32;
            Segments { origin, per_ray, length }
        }
    }
}

/// At least as many threads as any batch's sweep dispatch over `patterns` has with the
/// segments of `options` ([`pattern_segment_steps`]): the dispatch of all of them in one
/// batch, each direction one part (a part of fewer rays spans no more steps).
pub(crate) fn dispatch_threads_bound(patterns: &[SweepPattern], options: &KernelOptions) -> u64 {
    patterns
        .iter()
        .map(|p| p.rays().len() as u64 * segments_over(p.rays(), pattern_segment_steps(options, p)).per_ray)
        .sum()
}

/// Threads of the sweep dispatch of `batch`.
pub(crate) fn sweep_threads(kernel: &Kernel, patterns: &[SweepPattern], batch: &Batch) -> u64 {
    segment_threads(batch, &segments_of(kernel, patterns, batch))
}

/// Threads of a dispatch of `batch` whose parts' rays are cut into `segments`: one per ray
/// and segment.
pub(crate) fn segment_threads(batch: &Batch, segments: &[Segments]) -> u64 {
    batch.parts.iter().zip(segments).map(|(p, s)| (p.rays.end - p.rays.start) as u64 * s.per_ray).sum()
}

/// Bytes of each of `kernel`'s thread-scratch arrays ([`Kernel::thread_scratch`]) for the
/// largest dispatch of `plan`.
pub(crate) fn thread_scratch_bytes(kernel: &Kernel, patterns: &[SweepPattern], plan: &SweepPlan) -> Vec<u64> {
    let threads = plan.batches.iter().map(|b| sweep_threads(kernel, patterns, b)).max().unwrap_or(0);
    kernel.thread_scratch.iter().map(|a| threads * a.bytes_per_thread()).collect()
}

/// The tables a batch's sweep dispatch reads, as bytes to upload, and its thread count.
pub(crate) struct BatchTables {
    /// Part records ([`part_record`]).
    pub(crate) parts: Vec<u8>,
    /// Ray records: lattice cell, first step, steps and offset of each ray, 4 `u32` each.
    pub(crate) rays: Vec<u8>,
    /// The lattice tables (`cell_ray`) of the batch's directions, `u32` each.
    pub(crate) cell_ray: Vec<u8>,
    /// Workgroup order ([`workgroup_order`]), `u32` each.
    pub(crate) order: Vec<u8>,
    /// Threads of the sweep dispatch: one per ray and segment.
    pub(crate) threads: u64,
}

/// The [`BatchTables`] of `batch`, the workgroup order longest walk first with
/// `longest_first`.
pub(crate) fn batch_tables(
    kernel: &Kernel,
    patterns: &[SweepPattern],
    batch: &Batch,
    longest_first: bool,
) -> Result<BatchTables, RuntimeError> {
    let layout = part_record(&kernel.options).layout();
    let n = kernel.options.dim;
    let mut parts = Vec::new();
    let mut rays: Vec<u32> = Vec::new();
    let mut table: Vec<u32> = Vec::new();
    let mut segment_base = 0u64;
    let cuts = segments_of(kernel, patterns, batch);
    for (part, &segments) in batch.parts.iter().zip(&cuts) {
        let pattern = &patterns[part.direction];
        if table.len() as u64 == part.table_base {
            table.extend_from_slice(pattern.cell_ray());
        }
        for r in &pattern.rays()[part.rays.clone()] {
            rays.extend_from_slice(&[r.lattice_cell, r.first_step as u32, r.steps, r.offset]);
        }
        let lattice = pattern.lattice();
        let mut w = StructWriter::new(&layout);
        w.u32s("ray_base", &[part.ray_base as u32])
            .u32s("ray_count", &[(part.rays.end - part.rays.start) as u32])
            .u32s("first_ray", &[part.rays.start as u32])
            .u32s("table_base", &[part.table_base as u32])
            .u32s("storage_base", &[part.storage_base as u32])
            .u32s("storage_start", &[part.storage.start as u32])
            .u32s("stride", &[pattern.stride()])
            .u32s("direction", &[part.direction as u32])
            .u32s("segment_base", &[to_u32(segment_base, "sweep threads")?])
            .u32s("segment_steps", &[segments.length])
            .i32s("segment_origin", &[to_i32(segments.origin, "ray step")?])
            .f32s("step_length", &[pattern.step_length() as f32])
            .i32s(
                "lattice_min",
                &lattice
                    .min
                    .iter()
                    .map(|&m| to_i32(m, "lattice coordinate"))
                    .collect::<Result<Vec<_>, _>>()?,
            )
            .u32s("lattice_dims", &lattice.dims);
        if lattice.dims.is_empty() {
            w.u32s("lattice_dims", &[1]);
        }
        match pattern.geometry() {
            PatternGeometry::Uniform(g) => {
                let basis: Vec<f32> = g.basis.iter().flatten().map(|&x| x as f32).collect();
                w.u32s("kind", &[KIND_UNIFORM])
                    .u32s("major", &[g.major() as u32])
                    .f32s("grid", &[g.grid as f32])
                    .f32s("anchor", &g.anchor.iter().map(|&x| x as f32).collect::<Vec<_>>())
                    .f32s("basis", &basis);
            }
            PatternGeometry::Snap(g) => {
                w.u32s("kind", &[KIND_SNAP])
                    .u32s("major", &[g.major as u32])
                    .u32s("forward", &[g.forward as u32])
                    .i32s("spacing", &[g.spacing as i32])
                    .i32s("layers", &[g.layers as i32])
                    .i32s("numer", &g.numerators.iter().map(|&x| x as i32).collect::<Vec<_>>())
                    .i32s("box_lo", &g.box_lo.iter().map(|&x| x as i32).collect::<Vec<_>>())
                    .i32s("box_size", &g.box_size.iter().map(|&x| x as i32).collect::<Vec<_>>());
            }
        }
        debug_assert_eq!(pattern.dim(), n);
        parts.extend(w.finish());
        segment_base += (part.rays.end - part.rays.start) as u64 * segments.per_ray;
    }
    // wgpu refuses zero-sized bindings; keep one word in each table.
    if rays.is_empty() {
        rays.push(0);
    }
    if table.is_empty() {
        table.push(u32::MAX);
    }
    let mut order = workgroup_order(kernel, patterns, batch, &cuts, longest_first);
    if order.is_empty() {
        order.push(0);
    }
    Ok(BatchTables {
        parts,
        rays: bytemuck::cast_slice(&rays).to_vec(),
        cell_ray: bytemuck::cast_slice(&table).to_vec(),
        order: bytemuck::cast_slice(&order).to_vec(),
        threads: segment_base,
    })
}

/// Runs `job` with `kernel` on `ctx`; blocks until the output is read back.
pub fn run(ctx: &GpuContext, kernel: &Kernel, job: &SweepJob<'_>) -> Result<RunOutput, RuntimeError> {
    let inputs: Vec<BindingInput> = job.inputs.iter().map(|b| BindingInput::Bytes(b)).collect();
    run_with(ctx, kernel, &job.shape(), &inputs)
}

/// [`run`] over `shape` with the user bindings' contents given as host bytes or as buffers
/// uploaded before ([`upload_binding`]), so that runs on the same inputs upload them once.
pub fn run_with(
    ctx: &GpuContext,
    kernel: &Kernel,
    shape: &SweepShape<'_>,
    inputs: &[BindingInput<'_>],
) -> Result<RunOutput, RuntimeError> {
    let start = Instant::now();
    validate_shape(ctx, kernel, shape)?;
    validate_inputs(ctx, kernel, inputs)?;
    scoped(ctx, || execute(ctx, kernel, shape, inputs, start))
}

/// Checks that the grid, patterns and plan suit `kernel` and fit `ctx`'s device.
pub(crate) fn validate_shape(
    ctx: &GpuContext,
    kernel: &Kernel,
    job: &SweepShape<'_>,
) -> Result<(), RuntimeError> {
    let limit = ctx.plan_limits().max_binding_bytes;
    if job.grid.dim() != kernel.options.dim {
        return Err(RuntimeError::Input(format!(
            "grid has {} dimensions but the kernel was built for {}",
            job.grid.dim(),
            kernel.options.dim
        )));
    }
    if let Some(p) = job.patterns.iter().find(|p| p.dim() != kernel.options.dim) {
        return Err(RuntimeError::Input(format!(
            "a pattern has {} dimensions, the kernel {}",
            p.dim(),
            kernel.options.dim
        )));
    }
    if kernel.mode == Mode::TwoPass && job.plan.bytes_per_sample != kernel.sweep_data_bytes {
        return Err(RuntimeError::Input(format!(
            "plan made for {} bytes per sample, kernel stores {}",
            job.plan.bytes_per_sample, kernel.sweep_data_bytes
        )));
    }
    let cells = job.grid.len() as u64;
    let (what, bytes, cap) = match kernel.mode {
        // Two-pass state and output are gathered in windows of one binding each.
        Mode::TwoPass => (
            "accumulator state or output",
            cells * kernel.state_bytes.max(kernel.output_bytes),
            ctx.summary.max_buffer_size,
        ),
        // Direct stores reach any cell from any ray, so the whole output must be one binding.
        Mode::Direct => ("direct-mode output", cells * kernel.output_bytes.max(kernel.state_bytes), limit),
    };
    if bytes > cap {
        return Err(RuntimeError::Input(format!(
            "the {what} of {cells} cells needs {bytes} bytes, more than this device allows ({cap} bytes)"
        )));
    }
    if let Some(b) =
        job.plan.batches.iter().find(|b| b.sweep_bytes.max(b.ray_bytes).max(b.table_bytes) > limit)
    {
        return Err(RuntimeError::Input(format!(
            "the plan has a batch of {} bytes per binding, more than this device's {limit}; plan with GpuContext::plan_limits",
            b.sweep_bytes.max(b.ray_bytes).max(b.table_bytes)
        )));
    }
    Ok(())
}

/// Checks the job's shape and that its inputs match the kernel's user bindings.
pub(crate) fn validate_job(
    ctx: &GpuContext,
    kernel: &Kernel,
    job: &SweepJob<'_>,
) -> Result<(), RuntimeError> {
    validate_shape(ctx, kernel, &job.shape())?;
    let inputs: Vec<BindingInput> = job.inputs.iter().map(|b| BindingInput::Bytes(b)).collect();
    validate_inputs(ctx, kernel, &inputs)
}

/// Checks that `inputs` match the kernel's user bindings: their number, their sizes, and for
/// uploaded ones the buffers the binding's chunks need.
fn validate_inputs(
    ctx: &GpuContext,
    kernel: &Kernel,
    inputs: &[BindingInput<'_>],
) -> Result<(), RuntimeError> {
    let limit = ctx.plan_limits().max_binding_bytes;
    if inputs.len() != kernel.user_bindings.len() {
        return Err(RuntimeError::Input(format!(
            "kernel has {} user bindings ({}), got {} inputs",
            kernel.user_bindings.len(),
            kernel.user_bindings.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", "),
            inputs.len()
        )));
    }
    for (input, b) in inputs.iter().zip(&kernel.user_bindings) {
        let len = input.len();
        let capacity = match &b.chunking {
            Some(c) => c.chunks as u64 * c.elements_per_chunk as u64 * stride_of(&c.element) as u64,
            None => u64::MAX,
        };
        if len as u64 > capacity {
            return Err(RuntimeError::Input(format!(
                "input `{}` has {len} bytes, more than its {} chunks hold ({capacity} bytes)",
                b.name,
                b.buffers()
            )));
        }
        let parts = chunk_ranges(len, b);
        if let Some(big) = parts.iter().map(|r| r.len() as u64).find(|&n| n > limit) {
            return Err(RuntimeError::Input(format!(
                "input `{}` needs a buffer of {big} bytes, more than one binding ({limit} bytes) holds; \
                 declare it with Binding::read_chunked_for",
                b.name
            )));
        }
        if let BindingInput::Uploaded(u) = input {
            let padded = |n: usize| n.max(4).div_ceil(4) * 4;
            if u.buffers.len() != parts.len()
                || u.buffers.iter().zip(&parts).any(|(buf, r)| buf.size() != padded(r.len()) as u64)
            {
                return Err(RuntimeError::Input(format!(
                    "the uploaded input `{}` was split for another binding ({} buffers, this one takes {})",
                    b.name,
                    u.buffers.len(),
                    parts.len()
                )));
            }
        }
    }
    Ok(())
}

/// The byte ranges of the buffers of one user binding holding `len` bytes: the whole input, or
/// one range per chunk of a chunked binding (empty past the end of the data).
fn chunk_ranges(len: usize, binding: &Binding) -> Vec<Range<usize>> {
    let (chunk, chunks) = match &binding.chunking {
        None => (len, 1),
        Some(c) => (c.elements_per_chunk as usize * stride_of(&c.element) as usize, c.chunks as usize),
    };
    (0..chunks).map(|i| (i * chunk).min(len)..((i + 1) * chunk).min(len)).collect()
}

/// The buffers' contents of one user binding (see [`chunk_ranges`]).
fn split_input<'a>(bytes: &'a [u8], binding: &Binding) -> Vec<&'a [u8]> {
    chunk_ranges(bytes.len(), binding).into_iter().map(|r| &bytes[r]).collect()
}

/// Uploads the job's inputs to `ctx` and builds the run's pipelines and buffers there.
pub(crate) fn core_for(
    ctx: &GpuContext,
    kernel: &Kernel,
    job: &SweepJob<'_>,
) -> Result<SweepCore, RuntimeError> {
    let inputs: Vec<BindingInput> = job.inputs.iter().map(|b| BindingInput::Bytes(b)).collect();
    core_with(ctx, kernel, &job.shape(), &inputs)
}

/// Builds the run's pipelines and buffers on `ctx` over `inputs`, uploading the host bytes.
fn core_with(
    ctx: &GpuContext,
    kernel: &Kernel,
    shape: &SweepShape<'_>,
    inputs: &[BindingInput<'_>],
) -> Result<SweepCore, RuntimeError> {
    let user_buffers: Vec<wgpu::Buffer> = inputs
        .iter()
        .zip(&kernel.user_bindings)
        .flat_map(|(input, b)| match input {
            BindingInput::Bytes(bytes) => {
                split_input(bytes, b).into_iter().map(|p| upload_part(ctx, p)).collect()
            }
            BindingInput::Uploaded(u) => u.buffers.clone(),
        })
        .collect();
    SweepCore::new(ctx, kernel, ctx.pipelines_for(kernel), shape, &user_buffers.iter().collect::<Vec<_>>())
}

fn execute(
    ctx: &GpuContext,
    kernel: &Kernel,
    shape: &SweepShape<'_>,
    inputs: &[BindingInput<'_>],
    start: Instant,
) -> Result<RunOutput, RuntimeError> {
    let core = core_with(ctx, kernel, shape, inputs)?;
    let mut batches = Vec::new();
    let mut finish_ms = None;
    let mut wall_timed = false;
    let total = shape.patterns.len() as u32;
    for (index, batch) in shape.plan.batches.iter().enumerate() {
        let last = index + 1 == shape.plan.batches.len();
        // One submission per batch: its timestamps are read before the next batch starts.
        let resources = core.batch(ctx, kernel, shape, (index, index == 0), total)?;
        let passes = core.passes(last);
        let (encoder, timer) = core.encode_batch(ctx, &resources, last);
        let times = submit_timed(ctx, encoder, timer.as_ref())?;
        let span =
            |r: Range<usize>| (timer.is_some() && times.len() >= r.end).then(|| times[r].iter().sum::<f64>());
        let first_finish = 1 + passes.gathers;
        if passes.finishes > 0 {
            finish_ms = span(first_finish..first_finish + passes.finishes);
        }
        batches.push(BatchReport::measured(
            batch,
            resources.threads,
            passes.gathers,
            (&times, timer.is_some()),
            0,
        ));
        wall_timed = timer.is_none();
        ctx.batch_done(index + 1, shape.plan.batches.len());
    }
    core.check_loop_cut(ctx)?;
    let timing = if wall_timed { Timing::Wall } else { Timing::Timestamps };
    finalize(
        ctx,
        kernel,
        shape,
        &core.buffers.output,
        (batches, core.chunks.len()),
        (finish_ms, timing),
        start,
    )
}

pub(crate) fn finalize(
    ctx: &GpuContext,
    kernel: &Kernel,
    shape: &SweepShape<'_>,
    output: &wgpu::Buffer,
    (batches, cell_chunks): (Vec<BatchReport>, usize),
    (finish_ms, timing): (Option<f64>, Timing),
    start: Instant,
) -> Result<RunOutput, RuntimeError> {
    let bytes = shape.grid.len() as u64 * kernel.output_bytes;
    let mut data = read_back(ctx, output, output.size())?;
    data.truncate(bytes as usize);
    let gpu_ms = batches
        .iter()
        .map(|b| b.sweep_ms.map(|s| s + b.gather_ms.unwrap_or(0.0)))
        .chain([finish_ms.or((kernel.mode == Mode::Direct || timing == Timing::Wall).then_some(0.0))])
        .sum::<Option<f64>>();
    let report = RunReport {
        adapter: ctx.summary.name.clone(),
        devices: 1,
        backend: ctx.summary.backend.clone(),
        mode: match kernel.mode {
            Mode::TwoPass => "two-pass",
            Mode::Direct => "direct",
        },
        dim: shape.grid.dim(),
        grid: shape.grid.dims().to_vec(),
        directions: shape.patterns.len(),
        rays: shape.patterns.iter().map(|p| p.rays().len() as u64).sum(),
        samples: shape.patterns.iter().map(|p| p.samples()).sum(),
        segment_steps: kernel.options.segment_steps,
        shortest_segment_steps: shape
            .patterns
            .iter()
            .map(|p| pattern_segment_steps(&kernel.options, p))
            .min()
            .unwrap_or(0),
        workgroup_order: order_on(kernel, &ctx.summary).name(),
        batches,
        cell_chunks,
        finish_ms,
        gpu_ms,
        timing,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok(RunOutput { output: data, report })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A ray record of `steps` samples from ray step `first_step` on.
    pub(crate) fn ray(first_step: i32, steps: u32) -> RayRecord {
        RayRecord { lattice_cell: 0, first_step, steps, offset: 0 }
    }

    #[test]
    fn segments_split_a_span_evenly() {
        // 1920 steps at most 507 each: four of 480, not three of 507 and one of 399.
        let s = segments_over(&[ray(0, 1920)], 507);
        assert_eq!((s.origin, s.per_ray, s.length), (0, 4, 480));
        // The span runs from the first ray's start to the last one's end.
        let s = segments_over(&[ray(-3, 10), ray(5, 1076)], 384);
        assert_eq!((s.origin, s.per_ray, s.length), (-3, 3, 362));
        assert!(s.per_ray * s.length as u64 >= 1084);
        // A span the length covers whole is one segment; whole rays have no length.
        let s = segments_over(&[ray(0, 100)], 384);
        assert_eq!((s.per_ray, s.length), (1, 100));
        let s = segments_over(&[ray(0, 100)], 0);
        assert_eq!((s.per_ray, s.length), (1, 0));
    }
}
