//! Steady-state GPU time of AO frames: one prepared [`AoRenderer`] applies AO to the same
//! depth frame after frame, back to back, as a renderer's frame loop does. A single sweep
//! from a fresh process runs on a GPU that was idle a moment before, at whatever clock it was
//! resting at, with cold caches; the frames after the first show what an application that
//! applies AO every frame pays per frame.

use std::time::Instant;

use serde::Serialize;
use wgpu::util::DeviceExt;

use super::estimator::nearest_depth;
use super::renderer::{AoRenderer, DepthInput};
use super::{AoError, AoParams, DepthMap};
use crate::context::GpuContext;

/// The per-frame times of [`time_frames`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTimes {
    /// AO time of each frame in order, ms: the depth copy, the sweep and the finish.
    pub frames_ms: Vec<f64>,
    /// How `frames_ms` was measured: `timestamps` (GPU timestamps) or `wall` (the wall time
    /// of each frame's submission; CPU devices, whose timestamps under-report).
    pub timing: &'static str,
    /// Median of the frames after the first, ms (the first frame's alone with one frame).
    pub median_ms: f64,
    /// Fastest frame after the first, ms (the first frame's alone with one frame).
    pub min_ms: f64,
    /// The last frame's AO: `width * height` values, row-major, NaN where there is no geometry.
    pub ao: Vec<f32>,
}

/// Applies AO of `params` to `depth` in `frames` frames of one [`AoRenderer`], each submitted
/// alone and timed, and returns their times and the last frame's AO. `params` may not hold a
/// normal map (the renderer takes none).
pub fn time_frames(
    ctx: &GpuContext,
    depth: &DepthMap,
    params: &AoParams,
    frames: usize,
) -> Result<FrameTimes, AoError> {
    if frames == 0 {
        return Err(AoError::Input("at least one frame must be timed".into()));
    }
    // The renderer reads `near` under the pinhole camera only, whose depths are positive; the
    // orthographic camera's may be anything, and 1 stands in for them.
    let near = nearest_depth(&depth.depth, params.no_geometry_below()).filter(|&z| z > 0.0).unwrap_or(1.0);
    let renderer = AoRenderer::new(ctx, depth.width, depth.height, params, near, 1)?;
    let input = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("AO timed frames' depth"),
        contents: bytemuck::cast_slice(&depth.depth),
        usage: wgpu::BufferUsages::COPY_SRC,
    });
    let mut frames_ms = Vec::with_capacity(frames);
    let mut timing = "timestamps";
    for _ in 0..frames {
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        renderer.record(&mut encoder, ctx, DepthInput::Buffer(&input))?;
        ctx.wait()?;
        let start = Instant::now();
        let submitted = ctx.queue.submit([encoder.finish()]);
        ctx.wait_for(submitted)?;
        let wall_ms = start.elapsed().as_secs_f64() * 1e3;
        frames_ms.push(renderer.read_gpu_ms(ctx)?.unwrap_or_else(|| {
            timing = "wall";
            wall_ms
        }));
    }
    let ao = renderer.read_output(ctx)?;
    let mut steady = frames_ms[usize::from(frames > 1)..].to_vec();
    steady.sort_by(f64::total_cmp);
    Ok(FrameTimes { median_ms: steady[steady.len() / 2], min_ms: steady[0], timing, frames_ms, ao })
}
