//! Runs a plain WGSL compute shader with one thread per output element: for reference
//! methods (brute-force marches) that are not line sweeps.
//!
//! The shader declares `@group(0) @binding(0)` as its read-only parameters, bindings
//! `1..=n` as read-only inputs, binding `n + 1` as the `read_write` output and binding `n + 2`
//! as a read-only `u32`, the first thread of the dispatch, and an entry point `main` with
//! `@workgroup_size(64)` that computes its index as `first + gid.x + gid.y * groups.x * 64u`.
//! On CPU devices the threads are split into dispatches of [`CPU_DISPATCH_THREADS`], each
//! submitted and waited for on its own, so that no wait outlasts the runtime's timeout.

use std::time::Instant;

use naga::valid::{Capabilities, ValidationFlags, Validator};

use crate::context::GpuContext;
use crate::error::RuntimeError;
use crate::gpu::{
    Timer, dispatch_size, read_back, storage_buffer, storage_entry, submit_timed, zeroed_buffer,
};

/// Workgroup size every pointwise shader declares.
pub const POINTWISE_WORKGROUP: u32 = 64;

/// Threads per dispatch on CPU devices (lavapipe): a 256-azimuth brute force over a 1080p
/// image takes minutes there in one dispatch.
pub const CPU_DISPATCH_THREADS: u64 = 1 << 16;

/// The output of a pointwise run.
#[derive(Debug, Clone)]
pub struct PointwiseOutput {
    /// Output buffer contents.
    pub output: Vec<u8>,
    /// GPU time of the passes, ms: timestamps, or on CPU devices and without timestamps the
    /// wall time of each dispatch's submission.
    pub gpu_ms: Option<f64>,
    /// Wall time including uploads and readback, ms.
    pub wall_ms: f64,
}

/// Validates `source` with naga, naming `what` in the error.
pub fn validate_wgsl(what: &str, source: &str) -> Result<(), RuntimeError> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| RuntimeError::Gpu(format!("{what}: {}", e.emit_to_string(source))))?;
    Validator::new(ValidationFlags::all(), Capabilities::default())
        .validate(&module)
        .map_err(|e| RuntimeError::Gpu(format!("{what}: {}", e.emit_to_string(source))))?;
    Ok(())
}

/// Runs `source`'s `main` over `threads` threads with `params`, `inputs` and an output of
/// `output_bytes` bytes, and reads the output back.
pub fn run_pointwise(
    ctx: &GpuContext,
    what: &str,
    source: &str,
    params: &[u8],
    inputs: &[&[u8]],
    output_bytes: u64,
    threads: u64,
) -> Result<PointwiseOutput, RuntimeError> {
    let start = Instant::now();
    validate_wgsl(what, source)?;
    let limit = ctx.plan_limits().max_binding_bytes;
    if let Some(big) = inputs.iter().map(|i| i.len() as u64).chain([output_bytes]).find(|&b| b > limit) {
        return Err(RuntimeError::Input(format!(
            "{what}: a buffer of {big} bytes exceeds this device's binding limit of {limit} bytes"
        )));
    }
    let device = &ctx.device;
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(what),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let count = inputs.len() as u32 + 3;
    let output_binding = inputs.len() as u32 + 1;
    let entries: Vec<_> = (0..count).map(|b| storage_entry(b, b != output_binding)).collect();
    let layout = device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(what), entries: &entries });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(what),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(what),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let pad = |b: &[u8]| {
        let mut v = b.to_vec();
        v.resize(b.len().max(4).div_ceil(4) * 4, 0);
        v
    };
    let mut buffers = vec![storage_buffer(ctx, "params", &pad(params))];
    buffers.extend(inputs.iter().map(|i| storage_buffer(ctx, "input", &pad(i))));
    buffers.push(zeroed_buffer(ctx, "output", output_bytes));
    let output = buffers.last().expect("output buffer").clone();
    let per_dispatch = if ctx.summary.is_cpu() { CPU_DISPATCH_THREADS } else { threads.max(1) };
    let mut gpu_ms = None;
    for first in (0..threads).step_by(per_dispatch as usize) {
        let first_buffer = storage_buffer(ctx, "first thread", bytemuck::bytes_of(&(first as u32)));
        let group_entries: Vec<_> = buffers
            .iter()
            .chain([&first_buffer])
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
            .collect();
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(what),
            layout: &layout,
            entries: &group_entries,
        });
        let timer = Timer::new(ctx, 2);
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(what) });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(what),
                timestamp_writes: timer.as_ref().map(|t| t.writes(0)),
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &group, &[]);
            let n = per_dispatch.min(threads - first);
            let (x, y) =
                dispatch_size(n, POINTWISE_WORKGROUP, ctx.summary.max_compute_workgroups_per_dimension);
            pass.dispatch_workgroups(x, y, 1);
        }
        let ms = submit_timed(ctx, encoder, timer.as_ref())?.first().copied();
        gpu_ms = ms.map(|ms| gpu_ms.unwrap_or(0.0) + ms);
        ctx.batch_done((first / per_dispatch) as usize + 1, threads.div_ceil(per_dispatch) as usize);
    }
    let mut output = read_back(ctx, &output, output.size())?;
    output.truncate(output_bytes as usize);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(RuntimeError::Gpu(format!("{what}: {e}")));
    }
    Ok(PointwiseOutput { output, gpu_ms, wall_ms: start.elapsed().as_secs_f64() * 1e3 })
}
