//! Small wgpu helpers shared by the executors: buffers, readback, timestamps, dispatch sizes.

use crate::context::GpuContext;
use crate::error::RuntimeError;

pub(crate) fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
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

/// Dispatch size covering `threads` threads of `wg`-sized groups, split over y when x would
/// exceed the device's per-dimension limit.
pub(crate) fn dispatch_size(threads: u64, wg: u32, max_per_dim: u32) -> (u32, u32) {
    let groups = threads.div_ceil(wg as u64).max(1);
    if groups <= max_per_dim as u64 {
        (groups as u32, 1)
    } else {
        let x = max_per_dim as u64;
        (x as u32, groups.div_ceil(x) as u32)
    }
}

/// Whether `ctx`'s GPU timestamps measure its work: it has `TIMESTAMP_QUERY` and is not a
/// CPU device (see [`Timer::new`]).
pub(crate) fn timestamps_trusted(ctx: &GpuContext) -> bool {
    ctx.summary.timestamps && !ctx.summary.is_cpu()
}

/// Timestamp queries of one submission, resolved into a mappable buffer.
pub(crate) struct Timer {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    count: u32,
}

impl Timer {
    /// Timestamp queries for `count / 2` passes, where the device has trustworthy timestamps:
    /// `None` without `TIMESTAMP_QUERY` and on CPU devices. lavapipe takes a timestamp when
    /// llvmpipe flushes its command scene, not when the compute work starts, and was seen
    /// reporting 6 ms for a sweep that kept it busy for 6 s; there [`submit_timed`] times the
    /// whole submission by the wall clock instead.
    pub(crate) fn new(ctx: &GpuContext, count: u32) -> Option<Self> {
        if !timestamps_trusted(ctx) {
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

    pub(crate) fn writes(&self, pass: u32) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: Some(2 * pass),
            end_of_pass_write_index: Some(2 * pass + 1),
        }
    }

    pub(crate) fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.set, 0..self.count, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, 8 * self.count as u64);
    }

    /// Milliseconds of each pass, once the submission `submitted` that resolved them is done.
    pub(crate) fn read(
        &self,
        ctx: &GpuContext,
        submitted: wgpu::SubmissionIndex,
    ) -> Result<Vec<f64>, RuntimeError> {
        let bytes = read_buffer(ctx, &self.readback, submitted)?;
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        let period = ctx.queue.get_timestamp_period() as f64;
        Ok(ticks.chunks_exact(2).map(|t| t[1].saturating_sub(t[0]) as f64 * period * 1e-6).collect())
    }
}

/// The contents of the mappable `buffer` once the submission `submitted`, the last one to
/// write it, is done.
pub(crate) fn read_buffer(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    submitted: wgpu::SubmissionIndex,
) -> Result<Vec<u8>, RuntimeError> {
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait_for(submitted)?;
    // The callback runs on whichever thread's poll of the device finds the mapping done: on a
    // device that threads share, another one's poll may have taken it and not yet called it
    // when this wait returns (lavapipe failed 2 of 12 runs of `tests/gpu_parity.rs` so).
    match rx.recv_timeout(ctx.timeout()) {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(RuntimeError::Gpu(format!("buffer mapping failed: {e}"))),
        Err(_) => return Err(RuntimeError::Timeout(ctx.timeout().as_secs())),
    }
    let data = slice
        .get_mapped_range()
        .map_err(|e| RuntimeError::Gpu(format!("buffer mapping failed: {e}")))?
        .to_vec();
    buffer.unmap();
    Ok(data)
}

/// Copies the first `bytes` bytes of `buffer` (a `COPY_SRC` buffer, rounded up to whole
/// words) into a mappable buffer and reads them back; blocks until the submitted work is done.
pub(crate) fn read_back(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    bytes: u64,
) -> Result<Vec<u8>, RuntimeError> {
    let size = bytes.max(4).div_ceil(4) * 4;
    let readback = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder =
        ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
    encoder.copy_buffer_to_buffer(buffer, 0, &readback, 0, size);
    let submitted = ctx.queue.submit([encoder.finish()]);
    read_buffer(ctx, &readback, submitted)
}

pub(crate) fn storage_buffer(ctx: &GpuContext, label: &str, contents: &[u8]) -> wgpu::Buffer {
    // Written through the queue rather than mapped at creation: on a lost device or a failed
    // allocation the buffer is invalid, which an error scope reports, where mapping panics.
    let buffer = zeroed_buffer(ctx, label, contents.len() as u64);
    let aligned = contents.len() / 4 * 4;
    if aligned > 0 {
        ctx.queue.write_buffer(&buffer, 0, &contents[..aligned]);
    }
    if aligned < contents.len() {
        let mut tail = [0u8; 4];
        tail[..contents.len() - aligned].copy_from_slice(&contents[aligned..]);
        ctx.queue.write_buffer(&buffer, aligned as u64, &tail);
    }
    buffer
}

pub(crate) fn zeroed_buffer(ctx: &GpuContext, label: &str, bytes: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(4).div_ceil(4) * 4,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Runs `f`, which creates or records GPU work on `ctx`'s device, turning the validation and
/// out-of-memory errors wgpu reports meanwhile into a [`RuntimeError::Gpu`].
pub(crate) fn scoped<T>(
    ctx: &GpuContext,
    f: impl FnOnce() -> Result<T, RuntimeError>,
) -> Result<T, RuntimeError> {
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let oom = ctx.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let result = f();
    let oom_error = pollster::block_on(oom.pop());
    let validation_error = pollster::block_on(scope.pop());
    match validation_error.or(oom_error) {
        Some(e) => Err(RuntimeError::Gpu(e.to_string())),
        None => result,
    }
}

/// Submits `encoder` and waits for it: with a `timer`, the milliseconds of each of its passes
/// (from the timestamps, resolved into the encoder here); without, one figure, the wall time
/// from submission to completion (the queue is drained first).
pub(crate) fn submit_timed(
    ctx: &GpuContext,
    mut encoder: wgpu::CommandEncoder,
    timer: Option<&Timer>,
) -> Result<Vec<f64>, RuntimeError> {
    match timer {
        Some(t) => {
            t.resolve(&mut encoder);
            let submitted = ctx.queue.submit([encoder.finish()]);
            t.read(ctx, submitted)
        }
        None => {
            ctx.wait()?;
            let start = std::time::Instant::now();
            let submitted = ctx.queue.submit([encoder.finish()]);
            ctx.wait_for(submitted)?;
            Ok(vec![start.elapsed().as_secs_f64() * 1e3])
        }
    }
}
