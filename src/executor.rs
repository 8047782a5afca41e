//! Executes a [`SweepPlan`] with a generated [`Kernel`]: batch by batch, a sweep pass and (in
//! two-pass mode) a gather pass, then a finish pass; GPU timestamps per pass where available.

use std::time::Instant;

use linesweep_core::pattern::{PatternGeometry, SweepPattern};
use linesweep_core::plan::{Batch, SweepPlan};
use linesweep_core::space::CellGrid;
use linesweep_wgsl::kernel::{KIND_SNAP, KIND_UNIFORM, part_record, sweep_params};
use linesweep_wgsl::{Access, Kernel, Mode, StructWriter};
use serde::Serialize;
use wgpu::util::DeviceExt;

use crate::context::GpuContext;
use crate::error::RuntimeError;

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
    /// Per-batch figures.
    pub batches: Vec<BatchReport>,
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

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn to_i32(x: i64, what: &str) -> Result<i32, RuntimeError> {
    i32::try_from(x)
        .map_err(|_| RuntimeError::Input(format!("{what} {x} exceeds 32-bit GPU arithmetic")))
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
    for part in &batch.parts {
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
                    .f32s(
                        "anchor",
                        &g.anchor.iter().map(|&x| x as f32).collect::<Vec<_>>(),
                    )
                    .f32s("basis", &basis);
            }
            PatternGeometry::Snap(g) => {
                w.u32s("kind", &[KIND_SNAP])
                    .u32s("major", &[g.major as u32])
                    .u32s("forward", &[g.forward as u32])
                    .i32s("spacing", &[g.spacing as i32])
                    .i32s("layers", &[g.layers as i32])
                    .i32s(
                        "numer",
                        &g.numerators.iter().map(|&x| x as i32).collect::<Vec<_>>(),
                    )
                    .i32s(
                        "box_lo",
                        &g.box_lo.iter().map(|&x| x as i32).collect::<Vec<_>>(),
                    )
                    .i32s(
                        "box_size",
                        &g.box_size.iter().map(|&x| x as i32).collect::<Vec<_>>(),
                    );
            }
        }
        debug_assert_eq!(pattern.dim(), n);
        parts.extend(w.finish());
    }
    // wgpu refuses zero-sized bindings; keep one word in each table.
    if rays.is_empty() {
        rays.push(0);
    }
    if table.is_empty() {
        table.push(u32::MAX);
    }
    Ok([
        parts,
        bytemuck::cast_slice(&rays).to_vec(),
        bytemuck::cast_slice(&table).to_vec(),
    ])
}

/// Dispatch size covering `threads` threads of `wg`-sized groups, split over y when x would
/// exceed the device's per-dimension limit.
fn dispatch_size(threads: u64, wg: u32, max_per_dim: u32) -> (u32, u32) {
    let groups = threads.div_ceil(wg as u64).max(1);
    if groups <= max_per_dim as u64 {
        (groups as u32, 1)
    } else {
        let x = max_per_dim as u64;
        (x as u32, groups.div_ceil(x) as u32)
    }
}

/// Runs `job` with `kernel` on `ctx`; blocks until the output is read back.
pub fn run(
    ctx: &GpuContext,
    kernel: &Kernel,
    job: &SweepJob<'_>,
) -> Result<RunOutput, RuntimeError> {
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
            kernel
                .user_bindings
                .iter()
                .map(|b| b.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            job.inputs.len()
        )));
    }
    if kernel.mode == Mode::TwoPass && job.plan.bytes_per_sample != kernel.sweep_data_bytes {
        return Err(RuntimeError::Input(format!(
            "plan made for {} bytes per sample, kernel stores {}",
            job.plan.bytes_per_sample, kernel.sweep_data_bytes
        )));
    }
    let limit = ctx.plan_limits().max_binding_bytes;
    let cells = job.grid.len() as u64;
    for (what, bytes) in [
        ("accumulator state", cells * kernel.state_bytes),
        ("output", cells * kernel.output_bytes),
    ] {
        if bytes > limit {
            return Err(RuntimeError::Input(format!(
                "the {what} of {cells} cells needs {bytes} bytes, more than one binding ({limit} bytes) holds"
            )));
        }
    }
    if let Some(b) = job
        .plan
        .batches
        .iter()
        .find(|b| b.sweep_bytes.max(b.ray_bytes).max(b.table_bytes) > limit)
    {
        return Err(RuntimeError::Input(format!(
            "the plan has a batch of {} bytes per binding, more than this device's {limit}; plan with GpuContext::plan_limits",
            b.sweep_bytes.max(b.ray_bytes).max(b.table_bytes)
        )));
    }
    Ok(())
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
        Mode::Direct => 5,
    };
    let frame_entries: Vec<_> = (0..frame_bindings)
        .map(|b| storage_entry(b, b < 4))
        .collect();
    let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("linesweep frame"),
        entries: &frame_entries,
    });
    let user_entries: Vec<_> = kernel
        .user_bindings
        .iter()
        .enumerate()
        .map(|(i, b)| storage_entry(i as u32, b.access == Access::Read))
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
        finish: two_pass.then(|| make("finish")),
        frame_layout,
        user_layout,
    }
}

/// Timestamp queries of one submission, resolved into a mappable buffer.
struct Timer {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    count: u32,
}

impl Timer {
    fn new(ctx: &GpuContext, count: u32) -> Option<Self> {
        if !ctx.summary.timestamps {
            return None;
        }
        let device = &ctx.device;
        let bytes = 8 * count as u64;
        Some(Self {
            set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("linesweep timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count,
            }),
            resolve: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamp resolve"),
                size: bytes,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            readback: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamp readback"),
                size: bytes,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            count,
        })
    }

    fn writes(&self, pass: u32) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: Some(2 * pass),
            end_of_pass_write_index: Some(2 * pass + 1),
        }
    }

    fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.set, 0..self.count, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, 8 * self.count as u64);
    }

    /// Milliseconds of each pass.
    fn read(&self, ctx: &GpuContext) -> Result<Vec<f64>, RuntimeError> {
        let bytes = read_buffer(ctx, &self.readback)?;
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        let period = ctx.queue.get_timestamp_period() as f64;
        Ok(ticks
            .chunks_exact(2)
            .map(|t| t[1].saturating_sub(t[0]) as f64 * period * 1e-6)
            .collect())
    }
}

fn read_buffer(ctx: &GpuContext, buffer: &wgpu::Buffer) -> Result<Vec<u8>, RuntimeError> {
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait()?;
    match rx.try_recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(RuntimeError::Gpu(format!("buffer mapping failed: {e}"))),
        Err(_) => return Err(RuntimeError::Timeout(crate::context::GPU_TIMEOUT.as_secs())),
    }
    let data = slice
        .get_mapped_range()
        .map_err(|e| RuntimeError::Gpu(format!("buffer mapping failed: {e}")))?
        .to_vec();
    buffer.unmap();
    Ok(data)
}

fn storage_buffer(ctx: &GpuContext, label: &str, contents: &[u8]) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
        })
}

fn zeroed_buffer(ctx: &GpuContext, label: &str, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(4).div_ceil(4) * 4,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

fn params_bytes(kernel: &Kernel, grid: &CellGrid, batch: &Batch, first: bool) -> Vec<u8> {
    let layout = sweep_params(&kernel.options).layout();
    let mut w = StructWriter::new(&layout);
    w.u32s("dims", grid.dims())
        .u32s("cell_count", &[grid.len() as u32])
        .u32s("part_count", &[batch.parts.len() as u32])
        .u32s("ray_count", &[batch.rays() as u32])
        .u32s("first_batch", &[first as u32]);
    w.finish()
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
        .map(|(bytes, b)| {
            let mut padded = bytes.to_vec();
            padded.resize(bytes.len().max(4).div_ceil(4) * 4, 0);
            storage_buffer(ctx, &b.name, &padded)
        })
        .collect();
    let user_entries: Vec<wgpu::BindGroupEntry> = user_buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    let user_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("linesweep user inputs"),
        layout: &p.user_layout,
        entries: &user_entries,
    });
    let max_sweep = job
        .plan
        .batches
        .iter()
        .map(|b| b.sweep_bytes)
        .max()
        .unwrap_or(0);
    let sweep_data = zeroed_buffer(ctx, "sweep data", max_sweep);
    let acc_state = zeroed_buffer(ctx, "accumulator state", cells * kernel.state_bytes);
    let output = zeroed_buffer(ctx, "output", cells * kernel.output_bytes);
    let wg = kernel.options.workgroup_size;
    let max_dim = ctx.summary.max_compute_workgroups_per_dimension;
    let mut batches = Vec::new();
    for (index, batch) in job.plan.batches.iter().enumerate() {
        let [parts, rays, table] = batch_tables(kernel, job.patterns, batch)?;
        let params = storage_buffer(
            ctx,
            "params",
            &params_bytes(kernel, job.grid, batch, index == 0),
        );
        let parts = storage_buffer(ctx, "parts", &parts);
        let rays = storage_buffer(ctx, "rays", &rays);
        let table = storage_buffer(ctx, "cell_ray", &table);
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: params.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: parts.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: rays.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: table.as_entire_binding(),
            },
        ];
        if two_pass {
            entries.push(wgpu::BindGroupEntry {
                binding: 4,
                resource: sweep_data.as_entire_binding(),
            });
            entries.push(wgpu::BindGroupEntry {
                binding: 5,
                resource: acc_state.as_entire_binding(),
            });
            entries.push(wgpu::BindGroupEntry {
                binding: 6,
                resource: output.as_entire_binding(),
            });
        } else {
            entries.push(wgpu::BindGroupEntry {
                binding: 4,
                resource: output.as_entire_binding(),
            });
        }
        let frame = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("linesweep frame"),
            layout: &p.frame_layout,
            entries: &entries,
        });
        let timer = Timer::new(ctx, if two_pass { 4 } else { 2 });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("batch"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("sweep"),
                timestamp_writes: timer.as_ref().map(|t| t.writes(0)),
            });
            pass.set_pipeline(&p.sweep);
            pass.set_bind_group(0, &frame, &[]);
            pass.set_bind_group(1, &user_group, &[]);
            let (x, y) = dispatch_size(batch.rays(), wg, max_dim);
            pass.dispatch_workgroups(x, y, 1);
        }
        if let Some(gather) = &p.gather {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("gather"),
                timestamp_writes: timer.as_ref().map(|t| t.writes(1)),
            });
            pass.set_pipeline(gather);
            pass.set_bind_group(0, &frame, &[]);
            pass.set_bind_group(1, &user_group, &[]);
            let (x, y) = dispatch_size(cells, wg, max_dim);
            pass.dispatch_workgroups(x, y, 1);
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
        batches.push(BatchReport {
            parts: batch.parts.len(),
            rays: batch.rays(),
            bytes: batch.bytes(),
            sweep_ms: times.first().copied(),
            gather_ms: if two_pass {
                times.get(1).copied()
            } else {
                None
            },
        });
        if two_pass && index + 1 == job.plan.batches.len() {
            let finish = p
                .finish
                .as_ref()
                .expect("two-pass kernels have a finish pass");
            let timer = Timer::new(ctx, 2);
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("finish"),
            });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("finish"),
                    timestamp_writes: timer.as_ref().map(|t| t.writes(0)),
                });
                pass.set_pipeline(finish);
                pass.set_bind_group(0, &frame, &[]);
                pass.set_bind_group(1, &user_group, &[]);
                let (x, y) = dispatch_size(cells, wg, max_dim);
                pass.dispatch_workgroups(x, y, 1);
            }
            if let Some(t) = &timer {
                t.resolve(&mut encoder);
            }
            ctx.queue.submit([encoder.finish()]);
            let finish_ms = match &timer {
                Some(t) => t.read(ctx)?.first().copied(),
                None => None,
            };
            return finalize(ctx, kernel, job, &output, batches, finish_ms, start);
        }
    }
    finalize(ctx, kernel, job, &output, batches, None, start)
}

fn finalize(
    ctx: &GpuContext,
    kernel: &Kernel,
    job: &SweepJob<'_>,
    output: &wgpu::Buffer,
    batches: Vec<BatchReport>,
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
    let mut encoder = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback"),
        });
    encoder.copy_buffer_to_buffer(output, 0, &readback, 0, output.size());
    ctx.queue.submit([encoder.finish()]);
    let mut data = read_buffer(ctx, &readback)?;
    data.truncate(bytes as usize);
    let gpu_ms = batches
        .iter()
        .map(|b| b.sweep_ms.map(|s| s + b.gather_ms.unwrap_or(0.0)))
        .chain([finish_ms.or(if kernel.mode == Mode::Direct {
            Some(0.0)
        } else {
            None
        })])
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
        batches,
        finish_ms,
        gpu_ms,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok(RunOutput {
        output: data,
        report,
    })
}
