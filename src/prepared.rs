//! A sweep prepared once and recorded into the caller's command encoders many times: the
//! pipelines, the per-batch tables and bind groups and the run's buffers are built up front,
//! the inputs are the caller's GPU buffers, and nothing blocks on the GPU.
//!
//! [`crate::executor::run`] executes through the same recording code, one batch at a time.

use std::ops::Range;
use std::sync::Arc;

use linesweep_core::pattern::SweepPattern;
use linesweep_core::plan::SweepPlan;
use linesweep_core::space::CellGrid;
use linesweep_wgsl::kernel::sweep_params;
use linesweep_wgsl::{
    Access, Kernel, LOOP_CUT_BINDING, Mode, StructWriter, THREAD_SCRATCH_BINDING, WORKGROUP_ORDER_BINDING,
};

use crate::context::GpuContext;
use crate::error::RuntimeError;
use crate::executor::{batch_tables, thread_scratch_bytes, to_u32, validate_shape};
use crate::gpu::{Timer, dispatch_size, read_back, scoped, storage_buffer, storage_entry, zeroed_buffer};
use crate::workgroup_order::runs_longest_first;

/// What a sweep runs over: the grid of output cells, one pattern per direction and the plan.
#[derive(Debug, Clone, Copy)]
pub struct SweepShape<'a> {
    /// The raster of output cells.
    pub grid: &'a CellGrid,
    /// One pattern per direction.
    pub patterns: &'a [SweepPattern],
    /// The batches (and progressive steps).
    pub plan: &'a SweepPlan,
}

/// The compute pipelines of one kernel and their bind group layouts. They depend only on the
/// kernel's WGSL, so one set serves every [`PreparedSweep`] of the same kernel source (e.g.
/// after a change of direction count or jitter that leaves the source as it was).
#[derive(Debug)]
pub struct SweepPipelines {
    source: String,
    sweep: wgpu::ComputePipeline,
    gather: Option<wgpu::ComputePipeline>,
    finish: Option<wgpu::ComputePipeline>,
    frame_layout: wgpu::BindGroupLayout,
    user_layout: wgpu::BindGroupLayout,
}

impl SweepPipelines {
    /// Compiles `kernel`'s entry points on `ctx`'s device.
    pub fn new(ctx: &GpuContext, kernel: &Kernel) -> Self {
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
        let frame_entries: Vec<_> = (0..frame_bindings)
            .map(|b| storage_entry(b, b < 4))
            .chain(std::iter::once(storage_entry(WORKGROUP_ORDER_BINDING, true)))
            .chain(kernel.options.loop_probe.then(|| storage_entry(LOOP_CUT_BINDING, false)))
            .chain(
                (THREAD_SCRATCH_BINDING..).take(kernel.thread_scratch.len()).map(|b| storage_entry(b, false)),
            )
            .collect();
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
        Self {
            source: kernel.source.clone(),
            sweep: make("sweep"),
            gather: two_pass.then(|| make("gather")),
            finish: (two_pass || kernel.direct_finish).then(|| make("finish")),
            frame_layout,
            user_layout,
        }
    }

    /// Whether these pipelines were compiled from `kernel`'s source.
    pub fn serves(&self, kernel: &Kernel) -> bool {
        self.source == kernel.source
    }
}

/// Buffers that live for the whole run.
pub(crate) struct RunBuffers {
    sweep_data: wgpu::Buffer,
    acc_state: wgpu::Buffer,
    pub(crate) output: wgpu::Buffer,
    /// The word a loop-probing kernel sets where a thread reached the device's loop limit
    /// ([`linesweep_wgsl::KernelOptions::loop_probe`]); `None` for other kernels.
    pub(crate) loop_cut: Option<wgpu::Buffer>,
    /// The condenser's thread-scratch arrays ([`Kernel::thread_scratch`]), each sized for the
    /// largest batch's dispatch.
    thread_scratch: Vec<wgpu::Buffer>,
}

/// What the batches of one run share: pipelines, buffers, the user bind group and the cell
/// windows of the gather and finish passes.
pub(crate) struct SweepCore {
    pipelines: Arc<SweepPipelines>,
    pub(crate) buffers: RunBuffers,
    pub(crate) chunks: Vec<Range<u64>>,
    user_group: wgpu::BindGroup,
    dispatch: (u32, u32),
    state_bytes: u64,
    output_bytes: u64,
    direct: bool,
}

/// The device side of one batch: its tables' bind groups (one per cell window).
pub(crate) struct BatchResources {
    pub(crate) threads: u64,
    groups: Vec<wgpu::BindGroup>,
}

/// Passes one recorded batch contains, for timestamp slots.
pub(crate) struct BatchPasses {
    /// Gather passes (one per cell window; 0 in direct mode).
    pub(crate) gathers: usize,
    /// Finish passes (one per cell window; 0 when not finishing).
    pub(crate) finishes: usize,
}

impl BatchPasses {
    /// All passes: the sweep, the gathers and the finishes.
    pub(crate) fn total(&self) -> usize {
        1 + self.gathers + self.finishes
    }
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

/// Directions whose every part lies in batches `..=index`, for each batch `index`.
fn directions_swept(plan: &SweepPlan) -> Vec<u32> {
    let mut last_batch: Vec<Option<usize>> = Vec::new();
    for (i, batch) in plan.batches.iter().enumerate() {
        for part in &batch.parts {
            if last_batch.len() <= part.direction {
                last_batch.resize(part.direction + 1, None);
            }
            last_batch[part.direction] = Some(i);
        }
    }
    (0..plan.batches.len())
        .map(|i| last_batch.iter().filter(|b| b.is_some_and(|b| b <= i)).count() as u32)
        .collect()
}

impl SweepCore {
    /// Allocates the run's buffers and binds `user_buffers` (the kernel's user bindings, one
    /// buffer per binding buffer, in order). Fails where a thread-scratch array of the largest
    /// batch's dispatch exceeds one binding of the device.
    pub(crate) fn new(
        ctx: &GpuContext,
        kernel: &Kernel,
        pipelines: Arc<SweepPipelines>,
        shape: &SweepShape<'_>,
        user_buffers: &[&wgpu::Buffer],
    ) -> Result<Self, RuntimeError> {
        let scratch_sizes = thread_scratch_bytes(kernel, shape.patterns, shape.plan);
        let limit = ctx.plan_limits().max_binding_bytes;
        if let Some((a, bytes)) = kernel.thread_scratch.iter().zip(&scratch_sizes).find(|(_, b)| **b > limit)
        {
            return Err(RuntimeError::Input(format!(
                "the thread-scratch array {} needs {bytes} bytes for the sweep's threads, more than the {limit} of one binding on {}",
                a.name, ctx.summary.name
            )));
        }
        let device = &ctx.device;
        let cells = shape.grid.len() as u64;
        let user_entries: Vec<wgpu::BindGroupEntry> = user_buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
            .collect();
        let user_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("linesweep user inputs"),
            layout: &pipelines.user_layout,
            entries: &user_entries,
        });
        let max_sweep = shape.plan.batches.iter().map(|b| b.sweep_bytes).max().unwrap_or(0);
        let buffers = RunBuffers {
            sweep_data: zeroed_buffer(ctx, "sweep data", max_sweep),
            acc_state: zeroed_buffer(ctx, "accumulator state", cells * kernel.state_bytes),
            output: zeroed_buffer(ctx, "output", cells * kernel.output_bytes),
            loop_cut: kernel.options.loop_probe.then(|| zeroed_buffer(ctx, "loop cut", 4)),
            thread_scratch: scratch_sizes.iter().map(|&b| zeroed_buffer(ctx, "thread scratch", b)).collect(),
        };
        let direct = kernel.mode == Mode::Direct;
        let chunks = if direct {
            std::iter::once(0..cells).collect()
        } else {
            let align = device.limits().min_storage_buffer_offset_alignment as u64;
            let limit = ctx.plan_limits().max_binding_bytes.min(shape.plan.limits.max_binding_bytes);
            cell_chunks(cells, kernel.state_bytes.max(kernel.output_bytes), limit, align)
        };
        Ok(Self {
            pipelines,
            buffers,
            chunks,
            user_group,
            dispatch: (kernel.options.workgroup_size, ctx.summary.max_compute_workgroups_per_dimension),
            state_bytes: kernel.state_bytes,
            output_bytes: kernel.output_bytes,
            direct,
        })
    }

    /// Uploads batch `index`'s tables and builds its bind groups; `first` marks the first
    /// batch this core runs (its gather starts the accumulator state).
    pub(crate) fn batch(
        &self,
        ctx: &GpuContext,
        kernel: &Kernel,
        shape: &SweepShape<'_>,
        (index, first): (usize, bool),
        directions_swept: u32,
    ) -> Result<BatchResources, RuntimeError> {
        let batch = &shape.plan.batches[index];
        let bytes = batch_tables(kernel, shape.patterns, batch, runs_longest_first(kernel, &ctx.summary))?;
        let threads = bytes.threads;
        to_u32(threads, "sweep threads")?;
        let tables = [
            storage_buffer(ctx, "parts", &bytes.parts),
            storage_buffer(ctx, "rays", &bytes.rays),
            storage_buffer(ctx, "cell_ray", &bytes.cell_ray),
            storage_buffer(ctx, "workgroup_order", &bytes.order),
        ];
        let groups = self
            .chunks
            .iter()
            .map(|cells| {
                let layout = sweep_params(&kernel.options).layout();
                let mut w = StructWriter::new(&layout);
                w.u32s("dims", shape.grid.dims())
                    .u32s("cell_offset", &[cells.start as u32])
                    .u32s("cell_count", &[(cells.end - cells.start) as u32])
                    .u32s("part_count", &[batch.parts.len() as u32])
                    .u32s("ray_count", &[batch.rays() as u32])
                    .u32s("thread_count", &[threads as u32])
                    .u32s("first_batch", &[first as u32])
                    .u32s("directions_swept", &[directions_swept]);
                let params = storage_buffer(ctx, "params", &w.finish());
                self.frame_group(ctx, [&params, &tables[0], &tables[1], &tables[2]], &tables[3], cells)
            })
            .collect();
        Ok(BatchResources { threads, groups })
    }

    /// The frame bind group of one batch (its params and tables, and its workgroup order), with
    /// the accumulator state and output windowed to `cells`.
    fn frame_group(
        &self,
        ctx: &GpuContext,
        tables: [&wgpu::Buffer; 4],
        order: &wgpu::Buffer,
        cells: &Range<u64>,
    ) -> wgpu::BindGroup {
        let b = &self.buffers;
        let mut entries: Vec<wgpu::BindGroupEntry> = tables
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
            .collect();
        let finish = self.pipelines.finish.is_some();
        let extra: Vec<wgpu::BindingResource> = match (self.direct, finish) {
            (false, _) => vec![
                b.sweep_data.as_entire_binding(),
                window(&b.acc_state, cells, self.state_bytes),
                window(&b.output, cells, self.output_bytes),
            ],
            // With a finish pass the store's atomics live in `acc_state` and `output` is the result.
            (true, true) => vec![b.acc_state.as_entire_binding(), b.output.as_entire_binding()],
            (true, false) => vec![b.output.as_entire_binding()],
        };
        entries.extend(
            extra
                .into_iter()
                .enumerate()
                .map(|(i, resource)| wgpu::BindGroupEntry { binding: 4 + i as u32, resource }),
        );
        entries.push(wgpu::BindGroupEntry {
            binding: WORKGROUP_ORDER_BINDING,
            resource: order.as_entire_binding(),
        });
        if let Some(cut) = &b.loop_cut {
            entries
                .push(wgpu::BindGroupEntry { binding: LOOP_CUT_BINDING, resource: cut.as_entire_binding() });
        }
        entries.extend(
            (THREAD_SCRATCH_BINDING..)
                .zip(&b.thread_scratch)
                .map(|(binding, s)| wgpu::BindGroupEntry { binding, resource: s.as_entire_binding() }),
        );
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("linesweep frame"),
            layout: &self.pipelines.frame_layout,
            entries: &entries,
        })
    }

    /// [`RuntimeError::LoopLimit`] where a loop-probing kernel found, in the work submitted so
    /// far, a thread that reached the device's loop limit; blocks until that work is done.
    pub(crate) fn check_loop_cut(&self, ctx: &GpuContext) -> Result<(), RuntimeError> {
        match &self.buffers.loop_cut {
            Some(cut) if read_back(ctx, cut, 4)?.iter().any(|&b| b != 0) => Err(RuntimeError::LoopLimit),
            _ => Ok(()),
        }
    }

    /// The passes [`SweepCore::record_batch`] records.
    pub(crate) fn passes(&self, finish: bool) -> BatchPasses {
        let windows = self.chunks.len();
        BatchPasses {
            gathers: if self.pipelines.gather.is_some() { windows } else { 0 },
            finishes: if self.pipelines.finish.is_some() && finish { windows } else { 0 },
        }
    }

    /// The buffer holding the accumulated words that runs on several devices sum: the
    /// accumulator state (two-pass), the store's atomics (direct with a finish pass) or the
    /// output (direct without one).
    pub(crate) fn accumulated(&self) -> &wgpu::Buffer {
        match (self.direct, self.pipelines.finish.is_some()) {
            (true, false) => &self.buffers.output,
            _ => &self.buffers.acc_state,
        }
    }

    /// Records only the finish passes of `batch` (its cell windows and parameters).
    pub(crate) fn record_finish(&self, encoder: &mut wgpu::CommandEncoder, batch: &BatchResources) {
        if let Some(pipeline) = &self.pipelines.finish {
            for (c, g) in self.chunks.iter().zip(&batch.groups) {
                encode_pass(encoder, pipeline, [g, &self.user_group], c.end - c.start, self.dispatch, None);
            }
        }
    }

    /// A new encoder with `batch` recorded as [`SweepCore::record_batch`] does, each pass
    /// writing its own timestamps where the device's are trusted (the returned timer).
    pub(crate) fn encode_batch(
        &self,
        ctx: &GpuContext,
        batch: &BatchResources,
        finish: bool,
    ) -> (wgpu::CommandEncoder, Option<Timer>) {
        let timer = Timer::new(ctx, 2 * self.passes(finish).total() as u32);
        let mut encoder =
            ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("batch") });
        self.record_batch(&mut encoder, batch, finish, &|i| timer.as_ref().map(|t| t.writes(i as u32)));
        (encoder, timer)
    }

    /// Zeroes the accumulator state and the output, so that a run can be recorded again.
    pub(crate) fn record_clear(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.clear_buffer(&self.buffers.acc_state, 0, None);
        encoder.clear_buffer(&self.buffers.output, 0, None);
    }

    /// Records the sweep pass of `batch`, its gathers and, with `finish`, the finish passes;
    /// pass `i` of the batch writes the timestamps `slot(i)` gives.
    pub(crate) fn record_batch<'t>(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        batch: &BatchResources,
        finish: bool,
        slot: &dyn Fn(usize) -> Option<wgpu::ComputePassTimestampWrites<'t>>,
    ) {
        let p = &self.pipelines;
        let user = &self.user_group;
        encode_pass(encoder, &p.sweep, [&batch.groups[0], user], batch.threads, self.dispatch, slot(0));
        let mut next = 1;
        let windows = self.chunks.iter().zip(&batch.groups);
        if let Some(gather) = &p.gather {
            for (c, g) in windows.clone() {
                encode_pass(encoder, gather, [g, user], c.end - c.start, self.dispatch, slot(next));
                next += 1;
            }
        }
        if let (Some(pipeline), true) = (&p.finish, finish) {
            for (c, g) in windows {
                encode_pass(encoder, pipeline, [g, user], c.end - c.start, self.dispatch, slot(next));
                next += 1;
            }
        }
    }
}

/// Timestamp queries bracketing recorded work: `begin` is written at the beginning of its
/// first compute pass and `end` at the end of its last (`query_set` needs `TIMESTAMP_QUERY`).
#[derive(Debug, Clone, Copy)]
pub struct TimestampSpan<'a> {
    /// The timestamp query set.
    pub query_set: &'a wgpu::QuerySet,
    /// Query index written when the work begins.
    pub begin: Option<u32>,
    /// Query index written when the work ends.
    pub end: Option<u32>,
}

/// A sweep prepared for recording: pipelines, every batch's tables and bind groups, the
/// accumulator and output buffers, and the caller's input buffers bound. Recording never
/// submits or waits; the output stays on the GPU in [`PreparedSweep::output`].
pub struct PreparedSweep {
    core: SweepCore,
    batches: Vec<BatchResources>,
    steps: Vec<Range<usize>>,
    output_bytes: u64,
}

impl std::fmt::Debug for PreparedSweep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PreparedSweep")
            .field("batches", &self.batches.len())
            .field("steps", &self.steps)
            .field("output_bytes", &self.output_bytes)
            .finish()
    }
}

impl PreparedSweep {
    /// Prepares `shape` with `kernel` (whose pipelines `pipelines` must be, see
    /// [`SweepPipelines::serves`]) over `user_buffers`: the kernel's user bindings, one
    /// storage buffer per binding buffer in binding order (a chunked binding takes one per
    /// chunk), each at most one binding in size.
    pub fn new(
        ctx: &GpuContext,
        kernel: &Kernel,
        pipelines: Arc<SweepPipelines>,
        shape: &SweepShape<'_>,
        user_buffers: &[&wgpu::Buffer],
    ) -> Result<Self, RuntimeError> {
        if !pipelines.serves(kernel) {
            return Err(RuntimeError::Input("the pipelines were compiled from another kernel".into()));
        }
        validate_shape(ctx, kernel, shape)?;
        let wanted: u32 = kernel.user_bindings.iter().map(|b| b.buffers()).sum();
        if user_buffers.len() != wanted as usize {
            return Err(RuntimeError::Input(format!(
                "kernel has {wanted} user binding buffers ({}), got {}",
                kernel.user_bindings.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", "),
                user_buffers.len()
            )));
        }
        let limit = ctx.plan_limits().max_binding_bytes;
        if let Some(b) = user_buffers
            .iter()
            .find(|b| !b.usage().contains(wgpu::BufferUsages::STORAGE) || b.size() > limit || b.size() < 4)
        {
            return Err(RuntimeError::Input(format!(
                "a user buffer of {} bytes with usage {:?} cannot be bound: it needs STORAGE usage and 4 to {limit} bytes",
                b.size(),
                b.usage()
            )));
        }
        scoped(ctx, || {
            let core = SweepCore::new(ctx, kernel, pipelines, shape, user_buffers)?;
            let swept = directions_swept(shape.plan);
            let batches = (0..shape.plan.batches.len())
                .map(|i| core.batch(ctx, kernel, shape, (i, i == 0), swept[i]))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(Self {
                core,
                batches,
                steps: shape.plan.steps.clone(),
                output_bytes: shape.grid.len() as u64 * kernel.output_bytes,
            })
        })
    }

    /// Progressive steps of the plan (1 unless planned with [`SweepPlan::progressive`]).
    pub fn steps(&self) -> usize {
        self.steps.len()
    }

    /// Records the whole sweep into `encoder`: the output is cleared, every batch swept
    /// (and gathered) and the result finished; `span`'s timestamps bracket all of it.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, span: Option<TimestampSpan<'_>>) {
        let last = self.steps.len() - 1;
        for step in 0..=last {
            let span = span.map(|s| TimestampSpan {
                begin: s.begin.filter(|_| step == 0),
                end: s.end.filter(|_| step == last),
                ..s
            });
            self.record_step(encoder, step, step == last, span);
        }
    }

    /// Records progressive step `step` (cleared first when it is step 0): its batches, then,
    /// with `finish`, the finish pass, which normalises over the directions swept by steps
    /// `0..=step`. Recording steps `0, 1, ...` in order, one per frame, gives a partial
    /// result after each and the full result after the last. `span`'s timestamps bracket
    /// the step. `step` past the last is ignored.
    pub fn record_step(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        step: usize,
        finish: bool,
        span: Option<TimestampSpan<'_>>,
    ) {
        let Some(range) = self.steps.get(step) else { return };
        if step == 0 {
            self.core.record_clear(encoder);
        }
        for i in range.clone() {
            let finishing = finish && i + 1 == range.end;
            let passes = self.core.passes(finishing).total();
            let (first, last) = (i == range.start, i + 1 == range.end);
            let slot = |pass: usize| {
                span.and_then(|s| {
                    let begin = s.begin.filter(|_| first && pass == 0);
                    let end = s.end.filter(|_| last && pass + 1 == passes);
                    (begin.is_some() || end.is_some()).then_some(wgpu::ComputePassTimestampWrites {
                        query_set: s.query_set,
                        beginning_of_pass_write_index: begin,
                        end_of_pass_write_index: end,
                    })
                })
            };
            self.core.record_batch(encoder, &self.batches[i], finishing, &slot);
        }
    }

    /// The output buffer: one output element per cell (the kernel's output type), valid once
    /// a recorded finish (or, for kernels without one, the last batch) has run.
    pub fn output(&self) -> &wgpu::Buffer {
        &self.core.buffers.output
    }

    /// Bytes of the output (cells x output element); the buffer may be padded beyond.
    pub fn output_bytes(&self) -> u64 {
        self.output_bytes
    }

    /// The `u32` word a [`linesweep_wgsl::KernelOptions::loop_probe`] kernel sets (non-zero)
    /// where a thread reached the device's loop limit, so that its results may be cut short:
    /// for the caller to read back once the recorded work has run. The sweep never clears it,
    /// so it tells of every recording since this sweep was prepared or since the caller last
    /// cleared it (`AoRenderer` clears it at the start of each set of directions; the buffer
    /// has `COPY_DST` usage). `None` without the probe.
    pub fn loop_cut(&self) -> Option<&wgpu::Buffer> {
        self.core.buffers.loop_cut.as_ref()
    }

    /// [`RuntimeError::LoopLimit`] where [`Self::loop_cut`]'s word is set; `Ok` without the
    /// probe. Blocks until the submitted work is done.
    pub fn check_loop_cut(&self, ctx: &GpuContext) -> Result<(), RuntimeError> {
        self.core.check_loop_cut(ctx)
    }
}
