//! Executes a [`SweepPlan`] with a generated [`Kernel`]: batch by batch, a sweep pass and (in
//! two-pass mode) a gather pass, then a finish pass; GPU timestamps per pass where available.

use std::ops::Range;
use std::time::Instant;

use linesweep_core::pattern::{PatternGeometry, SweepPattern};
use linesweep_core::plan::{Batch, SweepPlan};
use linesweep_core::space::CellGrid;
use linesweep_wgsl::kernel::{KIND_SNAP, KIND_UNIFORM, part_record, sweep_params};
use linesweep_wgsl::types::stride_of;
use linesweep_wgsl::{Access, Binding, Kernel, Mode, StructWriter};
use serde::Serialize;

use crate::context::GpuContext;
use crate::error::RuntimeError;
use crate::gpu::{Timer, dispatch_size, read_buffer, storage_buffer, storage_entry, zeroed_buffer};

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
    /// GPU time of the sweep pass, ms (None without timestamps).
    pub sweep_ms: Option<f64>,
    /// GPU time of the gather pass, ms (two-pass only).
    pub gather_ms: Option<f64>,
}

/// What a run did: serialisable, for `--json` reports.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// Adapter name.
    pub adapter: String,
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
    /// Samples per ray segment of the sweep (0: one thread per whole ray).
    pub segment_steps: u32,
    /// Per-batch figures.
    pub batches: Vec<BatchReport>,
    /// Cell windows each gather and finish pass was split into (1 unless the accumulator
    /// state or output exceeds one binding).
    pub cell_chunks: usize,
    /// GPU time of the finish pass, ms.
    pub finish_ms: Option<f64>,
    /// Sum of all GPU pass times, ms.
    pub gpu_ms: Option<f64>,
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

fn to_u32(x: u64, what: &str) -> Result<u32, RuntimeError> {
    u32::try_from(x).map_err(|_| RuntimeError::Input(format!("{what} {x} exceeds 32-bit GPU arithmetic")))
}

fn to_i32(x: i64, what: &str) -> Result<i32, RuntimeError> {
    i32::try_from(x).map_err(|_| RuntimeError::Input(format!("{what} {x} exceeds 32-bit GPU arithmetic")))
}

/// Threads of each part of `batch`: one per ray, or one per segment of `segment_steps`
/// samples, every ray of a part getting as many segments as its longest ray needs.
fn segments_per_ray(kernel: &Kernel, patterns: &[SweepPattern], batch: &Batch) -> Vec<u64> {
    let steps = kernel.options.segment_steps;
    batch
        .parts
        .iter()
        .map(|part| match steps {
            0 => 1,
            _ => {
                let rays = &patterns[part.direction].rays()[part.rays.clone()];
                rays.iter().map(|r| r.steps.div_ceil(steps) as u64).max().unwrap_or(1).max(1)
            }
        })
        .collect()
}

/// Threads of the sweep dispatch of `batch`.
fn sweep_threads(kernel: &Kernel, patterns: &[SweepPattern], batch: &Batch) -> u64 {
    let per_ray = segments_per_ray(kernel, patterns, batch);
    batch.parts.iter().zip(per_ray).map(|(p, s)| (p.rays.end - p.rays.start) as u64 * s).sum()
}

/// Bytes of the batch's part records, ray records and lattice tables.
fn batch_tables(
    kernel: &Kernel,
    patterns: &[SweepPattern],
    batch: &Batch,
) -> Result<[Vec<u8>; 3], RuntimeError> {
    let layout = part_record(&kernel.options).layout();
    let n = kernel.options.dim;
    let mut parts = Vec::new();
    let mut rays: Vec<u32> = Vec::new();
    let mut table: Vec<u32> = Vec::new();
    let mut segment_base = 0u64;
    for (part, per_ray) in batch.parts.iter().zip(segments_per_ray(kernel, patterns, batch)) {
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
            .u32s("segments_per_ray", &[per_ray as u32])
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
        segment_base += (part.rays.end - part.rays.start) as u64 * per_ray;
    }
    // wgpu refuses zero-sized bindings; keep one word in each table.
    if rays.is_empty() {
        rays.push(0);
    }
    if table.is_empty() {
        table.push(u32::MAX);
    }
    Ok([parts, bytemuck::cast_slice(&rays).to_vec(), bytemuck::cast_slice(&table).to_vec()])
}

/// Runs `job` with `kernel` on `ctx`; blocks until the output is read back.
pub fn run(ctx: &GpuContext, kernel: &Kernel, job: &SweepJob<'_>) -> Result<RunOutput, RuntimeError> {
    let start = Instant::now();
    validate_job(ctx, kernel, job)?;
    let device = &ctx.device;
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let result = execute(ctx, kernel, job, start);
    let oom_error = pollster::block_on(oom.pop());
    let validation_error = pollster::block_on(scope.pop());
    if let Some(e) = validation_error.or(oom_error) {
        return Err(RuntimeError::Gpu(e.to_string()));
    }
    result
}

fn validate_job(ctx: &GpuContext, kernel: &Kernel, job: &SweepJob<'_>) -> Result<(), RuntimeError> {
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
    if job.inputs.len() != kernel.user_bindings.len() {
        return Err(RuntimeError::Input(format!(
            "kernel has {} user bindings ({}), got {} inputs",
            kernel.user_bindings.len(),
            kernel.user_bindings.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", "),
            job.inputs.len()
        )));
    }
    let limit = ctx.plan_limits().max_binding_bytes;
    for (bytes, b) in job.inputs.iter().zip(&kernel.user_bindings) {
        let capacity = match &b.chunking {
            Some(c) => c.chunks as u64 * c.elements_per_chunk as u64 * stride_of(&c.element) as u64,
            None => u64::MAX,
        };
        if bytes.len() as u64 > capacity {
            return Err(RuntimeError::Input(format!(
                "input `{}` has {} bytes, more than its {} chunks hold ({capacity} bytes)",
                b.name,
                bytes.len(),
                b.buffers()
            )));
        }
        if let Some(big) = split_input(bytes, b).iter().map(|p| p.len() as u64).find(|&n| n > limit) {
            return Err(RuntimeError::Input(format!(
                "input `{}` needs a buffer of {big} bytes, more than one binding ({limit} bytes) holds; \
                 declare it with Binding::read_chunked_for",
                b.name
            )));
        }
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

/// The buffers' contents of one user binding: the whole input, or one slice per chunk of a
/// chunked binding (empty slices for chunks past the end of the data).
fn split_input<'a>(bytes: &'a [u8], binding: &Binding) -> Vec<&'a [u8]> {
    match &binding.chunking {
        None => vec![bytes],
        Some(c) => {
            let chunk = c.elements_per_chunk as usize * stride_of(&c.element) as usize;
            (0..c.chunks as usize)
                .map(|i| &bytes[(i * chunk).min(bytes.len())..((i + 1) * chunk).min(bytes.len())])
                .collect()
        }
    }
}

struct Pipelines {
    sweep: wgpu::ComputePipeline,
    gather: Option<wgpu::ComputePipeline>,
    finish: Option<wgpu::ComputePipeline>,
    frame_layout: wgpu::BindGroupLayout,
    user_layout: wgpu::BindGroupLayout,
}

fn pipelines(ctx: &GpuContext, kernel: &Kernel) -> Pipelines {
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("linesweep kernel"),
        source: wgpu::ShaderSource::Wgsl(kernel.source.as_str().into()),
    });
    let frame_bindings = match kernel.mode {
        Mode::TwoPass => 7,
        Mode::Direct if kernel.direct_finish => 6,
        Mode::Direct => 5,
    };
    let frame_entries: Vec<_> = (0..frame_bindings).map(|b| storage_entry(b, b < 4)).collect();
    let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("linesweep frame"),
        entries: &frame_entries,
    });
    let user_entries: Vec<_> = kernel
        .user_bindings
        .iter()
        .flat_map(|b| std::iter::repeat_n(b.access == Access::Read, b.buffers() as usize))
        .enumerate()
        .map(|(i, read_only)| storage_entry(i as u32, read_only))
        .collect();
    let user_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("linesweep user inputs"),
        entries: &user_entries,
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("linesweep"),
        bind_group_layouts: &[Some(&frame_layout), Some(&user_layout)],
        immediate_size: 0,
    });
    let make = |entry: &str| {
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&layout),
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        })
    };
    let two_pass = kernel.mode == Mode::TwoPass;
    Pipelines {
        sweep: make("sweep"),
        gather: two_pass.then(|| make("gather")),
        finish: (two_pass || kernel.direct_finish).then(|| make("finish")),
        frame_layout,
        user_layout,
    }
}

fn params_bytes(
    kernel: &Kernel,
    grid: &CellGrid,
    batch: &Batch,
    threads: u64,
    first: bool,
    cells: &Range<u64>,
) -> Vec<u8> {
    let layout = sweep_params(&kernel.options).layout();
    let mut w = StructWriter::new(&layout);
    w.u32s("dims", grid.dims())
        .u32s("cell_offset", &[cells.start as u32])
        .u32s("cell_count", &[(cells.end - cells.start) as u32])
        .u32s("part_count", &[batch.parts.len() as u32])
        .u32s("ray_count", &[batch.rays() as u32])
        .u32s("thread_count", &[threads as u32])
        .u32s("first_batch", &[first as u32]);
    w.finish()
}

/// Cell ranges whose accumulator state and output each fit one binding of `limit` bytes,
/// with every range's byte offset a multiple of `align` (the storage offset alignment).
fn cell_chunks(cells: u64, bytes_per_cell: u64, limit: u64, align: u64) -> Vec<Range<u64>> {
    let step = align.max(4).div_ceil(4);
    let per_chunk = (limit / bytes_per_cell.max(1) / step * step).max(step);
    (0..cells.div_ceil(per_chunk)).map(|i| i * per_chunk..((i + 1) * per_chunk).min(cells)).collect()
}

/// A window of `buffer` covering `cells` cells of `bytes` each.
fn window<'a>(buffer: &'a wgpu::Buffer, cells: &Range<u64>, bytes: u64) -> wgpu::BindingResource<'a> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset: cells.start * bytes,
        size: wgpu::BufferSize::new(((cells.end - cells.start) * bytes).max(4)),
    })
}

/// Records one compute pass of `threads` threads.
fn encode_pass(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    groups: [&wgpu::BindGroup; 2],
    threads: u64,
    dispatch: (u32, u32),
    timestamps: Option<wgpu::ComputePassTimestampWrites<'_>>,
) {
    let mut pass = encoder
        .begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: timestamps });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, groups[0], &[]);
    pass.set_bind_group(1, groups[1], &[]);
    let (x, y) = dispatch_size(threads, dispatch.0, dispatch.1);
    pass.dispatch_workgroups(x, y, 1);
}

/// Buffers that live for the whole run.
struct RunBuffers {
    sweep_data: wgpu::Buffer,
    acc_state: wgpu::Buffer,
    output: wgpu::Buffer,
}

/// The frame bind group of one batch, with the accumulator state and output windowed to `cells`.
fn frame_group(
    ctx: &GpuContext,
    p: &Pipelines,
    kernel: &Kernel,
    tables: &[wgpu::Buffer; 4],
    run: &RunBuffers,
    cells: &Range<u64>,
) -> wgpu::BindGroup {
    let mut entries: Vec<wgpu::BindGroupEntry> = tables
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
        .collect();
    match kernel.mode {
        Mode::TwoPass => {
            entries.push(wgpu::BindGroupEntry { binding: 4, resource: run.sweep_data.as_entire_binding() });
            entries.push(wgpu::BindGroupEntry {
                binding: 5,
                resource: window(&run.acc_state, cells, kernel.state_bytes),
            });
            entries.push(wgpu::BindGroupEntry {
                binding: 6,
                resource: window(&run.output, cells, kernel.output_bytes),
            });
        }
        // With a finish pass the store's atomics live in `acc_state` and `output` is the result.
        Mode::Direct if kernel.direct_finish => {
            entries.push(wgpu::BindGroupEntry { binding: 4, resource: run.acc_state.as_entire_binding() });
            entries.push(wgpu::BindGroupEntry { binding: 5, resource: run.output.as_entire_binding() });
        }
        Mode::Direct => {
            entries.push(wgpu::BindGroupEntry { binding: 4, resource: run.output.as_entire_binding() })
        }
    }
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("linesweep frame"),
        layout: &p.frame_layout,
        entries: &entries,
    })
}

fn execute(
    ctx: &GpuContext,
    kernel: &Kernel,
    job: &SweepJob<'_>,
    start: Instant,
) -> Result<RunOutput, RuntimeError> {
    let device = &ctx.device;
    let p = pipelines(ctx, kernel);
    let cells = job.grid.len() as u64;
    let two_pass = kernel.mode == Mode::TwoPass;
    let user_buffers: Vec<wgpu::Buffer> = job
        .inputs
        .iter()
        .zip(&kernel.user_bindings)
        .flat_map(|(bytes, b)| split_input(bytes, b))
        .map(|part| {
            let mut padded = part.to_vec();
            padded.resize(part.len().max(4).div_ceil(4) * 4, 0);
            storage_buffer(ctx, "user input", &padded)
        })
        .collect();
    let user_entries: Vec<wgpu::BindGroupEntry> = user_buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
        .collect();
    let user_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("linesweep user inputs"),
        layout: &p.user_layout,
        entries: &user_entries,
    });
    let max_sweep = job.plan.batches.iter().map(|b| b.sweep_bytes).max().unwrap_or(0);
    let run = RunBuffers {
        sweep_data: zeroed_buffer(ctx, "sweep data", max_sweep),
        acc_state: zeroed_buffer(ctx, "accumulator state", cells * kernel.state_bytes),
        output: zeroed_buffer(ctx, "output", cells * kernel.output_bytes),
    };
    let chunks = if two_pass {
        let align = device.limits().min_storage_buffer_offset_alignment as u64;
        let limit = ctx.plan_limits().max_binding_bytes.min(job.plan.limits.max_binding_bytes);
        cell_chunks(cells, kernel.state_bytes.max(kernel.output_bytes), limit, align)
    } else {
        std::iter::once(0..cells).collect()
    };
    let dispatch = (kernel.options.workgroup_size, ctx.summary.max_compute_workgroups_per_dimension);
    let mut batches = Vec::new();
    let mut finish_ms = None;
    for (index, batch) in job.plan.batches.iter().enumerate() {
        let [parts, rays, table] = batch_tables(kernel, job.patterns, batch)?;
        let threads = sweep_threads(kernel, job.patterns, batch);
        to_u32(threads, "sweep threads")?;
        let (parts, rays, table) = (
            storage_buffer(ctx, "parts", &parts),
            storage_buffer(ctx, "rays", &rays),
            storage_buffer(ctx, "cell_ray", &table),
        );
        let groups: Vec<wgpu::BindGroup> = chunks
            .iter()
            .map(|c| {
                let params = storage_buffer(
                    ctx,
                    "params",
                    &params_bytes(kernel, job.grid, batch, threads, index == 0, c),
                );
                frame_group(ctx, &p, kernel, &[params, parts.clone(), rays.clone(), table.clone()], &run, c)
            })
            .collect();
        let last = index + 1 == job.plan.batches.len();
        let gathers = if p.gather.is_some() { chunks.len() } else { 0 };
        let finishes = if p.finish.is_some() && last { chunks.len() } else { 0 };
        let passes = 1 + gathers + finishes;
        let timer = Timer::new(ctx, 2 * passes as u32);
        let slot = |i: usize| timer.as_ref().map(|t| t.writes(i as u32));
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("batch") });
        encode_pass(&mut encoder, &p.sweep, [&groups[0], &user_group], threads, dispatch, slot(0));
        if let Some(gather) = &p.gather {
            for (i, (c, g)) in chunks.iter().zip(&groups).enumerate() {
                encode_pass(&mut encoder, gather, [g, &user_group], c.end - c.start, dispatch, slot(1 + i));
            }
        }
        let first_finish_slot = 1 + gathers;
        if let (Some(finish), true) = (&p.finish, last) {
            for (i, (c, g)) in chunks.iter().zip(&groups).enumerate() {
                let at = slot(first_finish_slot + i);
                encode_pass(&mut encoder, finish, [g, &user_group], c.end - c.start, dispatch, at);
            }
        }
        if let Some(t) = &timer {
            t.resolve(&mut encoder);
        }
        ctx.queue.submit([encoder.finish()]);
        let times = match &timer {
            Some(t) => t.read(ctx)?,
            None => {
                ctx.wait()?;
                Vec::new()
            }
        };
        let span = |r: Range<usize>| (times.len() >= r.end).then(|| times[r].iter().sum::<f64>());
        if finishes > 0 {
            finish_ms = span(first_finish_slot..first_finish_slot + finishes);
        }
        batches.push(BatchReport {
            parts: batch.parts.len(),
            rays: batch.rays(),
            threads,
            bytes: batch.bytes(),
            sweep_ms: times.first().copied(),
            gather_ms: if gathers > 0 { span(1..1 + gathers) } else { None },
        });
    }
    finalize(ctx, kernel, job, &run.output, (batches, chunks.len()), finish_ms, start)
}

fn finalize(
    ctx: &GpuContext,
    kernel: &Kernel,
    job: &SweepJob<'_>,
    output: &wgpu::Buffer,
    (batches, cell_chunks): (Vec<BatchReport>, usize),
    finish_ms: Option<f64>,
    start: Instant,
) -> Result<RunOutput, RuntimeError> {
    let bytes = job.grid.len() as u64 * kernel.output_bytes;
    let readback = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("output readback"),
        size: output.size(),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder =
        ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
    encoder.copy_buffer_to_buffer(output, 0, &readback, 0, output.size());
    ctx.queue.submit([encoder.finish()]);
    let mut data = read_buffer(ctx, &readback)?;
    data.truncate(bytes as usize);
    let gpu_ms = batches
        .iter()
        .map(|b| b.sweep_ms.map(|s| s + b.gather_ms.unwrap_or(0.0)))
        .chain([finish_ms.or(if kernel.mode == Mode::Direct { Some(0.0) } else { None })])
        .sum::<Option<f64>>();
    let report = RunReport {
        adapter: ctx.summary.name.clone(),
        backend: ctx.summary.backend.clone(),
        mode: match kernel.mode {
            Mode::TwoPass => "two-pass",
            Mode::Direct => "direct",
        },
        dim: job.grid.dim(),
        grid: job.grid.dims().to_vec(),
        directions: job.patterns.len(),
        rays: job.patterns.iter().map(|p| p.rays().len() as u64).sum(),
        samples: job.patterns.iter().map(|p| p.samples()).sum(),
        segment_steps: kernel.options.segment_steps,
        batches,
        cell_chunks,
        finish_ms,
        gpu_ms,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok(RunOutput { output: data, report })
}
