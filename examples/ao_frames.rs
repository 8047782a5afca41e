//! Ambient obscurance inside a wgpu application's frame loop: the application opens its own
//! device, renders a procedural scene's depth with a render pass (offscreen, headless) and
//! hands the depth texture to an [`AoRenderer`] prepared once on that device, which records
//! the depth copy, the line sweep and the finish into the same command encoder every frame.
//! The camera orbits and the direction set is rotated each frame (temporal jitter); the last
//! frame is written to `ao_frames.png` and the per-frame GPU time of the AO is reported.
//!
//! `cargo run --release --example ao_frames -- [FRAMES] [WIDTH] [HEIGHT] [STACK]` (default 8
//! frames of 640x360; `STACK` is `private` or `workgroup`, where the occluder stacks live,
//! default the device's, see [`AoParams::stack_memory`]).

use glam::camera::rh::proj::directx;
use glam::camera::rh::view::look_at_mat4;
use glam::{Mat4, Vec3};
use std::time::Instant;

use linesweep::GpuContext;
use linesweep::apps::ao::renderer::{AoRenderer, DepthEncoding, DepthInput};
use linesweep::apps::ao::{AoParams, Camera, Falloff, StackMemory};
use linesweep::io::{Raster, WriteOptions, write_raster};
use linesweep::wgpu;
use linesweep::wgpu::util::DeviceExt;

const SCENE_SHADER: &str = include_str!("../shaders/scene_depth.wgsl");
/// Width of the orthographic view, world units.
const VIEW_WIDTH: f32 = 120.0;
/// Near and far planes of the camera, world units.
const NEAR: f32 = 1.0;
const FAR: f32 = 400.0;

/// Opens a device the way an application would: the best adapter, with timestamps where the
/// adapter has them.
pub(crate) fn open_app_device()
-> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo), Box<dyn std::error::Error>> {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle();
    descriptor.backends = wgpu::Backends::PRIMARY;
    let instance = wgpu::Instance::new(descriptor.with_env());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }))?;
    let features =
        adapter.features() & (wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::SHADER_FLOAT32_ATOMIC);
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("application"),
        required_features: features,
        required_limits: adapter.limits(),
        ..Default::default()
    }))?;
    Ok((device, queue, adapter.get_info()))
}

/// Triangles (world units, y up) of a ground plane and a grid of boxes of varied heights.
fn scene_triangles() -> Vec<[f32; 3]> {
    let mut v = Vec::new();
    let mut quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
        for p in [a, b, c, a, c, d] {
            v.push(p.to_array());
        }
    };
    let g = 60.0;
    quad(Vec3::new(-g, 0.0, -g), Vec3::new(g, 0.0, -g), Vec3::new(g, 0.0, g), Vec3::new(-g, 0.0, g));
    for i in -3i32..=3 {
        for j in -3..=3 {
            let h = 4.0 + (i * 7 + j * 13).rem_euclid(5) as f32 * 4.0;
            let (x, z, s) = (i as f32 * 14.0, j as f32 * 14.0, 3.0 + (i + j).rem_euclid(3) as f32);
            let (lo, hi) = (Vec3::new(x - s, 0.0, z - s), Vec3::new(x + s, h, z + s));
            let corner = |cx: bool, cy: bool, cz: bool| {
                Vec3::new(
                    if cx { hi.x } else { lo.x },
                    if cy { hi.y } else { lo.y },
                    if cz { hi.z } else { lo.z },
                )
            };
            for (a, b, c, d) in [
                ((0, 1, 0), (1, 1, 0), (1, 1, 1), (0, 1, 1)),
                ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)),
                ((0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)),
                ((0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)),
                ((1, 0, 0), (1, 0, 1), (1, 1, 1), (1, 1, 0)),
            ] {
                let p = |(x, y, z): (i32, i32, i32)| corner(x == 1, y == 1, z == 1);
                quad(p(a), p(b), p(c), p(d));
            }
        }
    }
    v
}

/// The orthographic camera of frame `frame`: orbiting the scene at 40 degrees elevation.
fn view_projection(frame: u32, width: u32, height: u32) -> Mat4 {
    let angle = 0.6 + frame as f32 * 0.05;
    let eye = Vec3::new(angle.cos(), 0.84, angle.sin()) * 150.0;
    let view = look_at_mat4(eye, Vec3::ZERO, Vec3::Y);
    let half_w = VIEW_WIDTH / 2.0;
    let half_h = half_w * height as f32 / width as f32;
    // wgpu's clip space: z in [0, 1], y up, as in Direct3D.
    directx::orthographic(-half_w, half_w, -half_h, half_h, NEAR, FAR) * view
}

/// The application's depth-only render pipeline.
struct SceneRenderer {
    pipeline: wgpu::RenderPipeline,
    vertices: wgpu::Buffer,
    count: u32,
    camera: wgpu::Buffer,
    group: wgpu::BindGroup,
    depth: wgpu::Texture,
}

impl SceneRenderer {
    fn new(device: &wgpu::Device, width: u32, height: u32) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene depth"),
            source: wgpu::ShaderSource::Wgsl(SCENE_SHADER.into()),
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("scene depth"),
            layout: None,
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 12,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3],
                })],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        let triangles = scene_triangles();
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene"),
            contents: bytemuck::cast_slice(&triangles),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let camera = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: 64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: camera.as_entire_binding() }],
        });
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("scene depth"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Depth32Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        Self { pipeline, vertices, count: triangles.len() as u32, camera, group, depth }
    }

    fn record(&self, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder, view_proj: Mat4) {
        queue.write_buffer(&self.camera, 0, bytemuck::cast_slice(&view_proj.to_cols_array()));
        let view = self.depth.create_view(&Default::default());
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene depth"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.draw(0..self.count, 0..1);
    }
}

/// What [`run_frames`] produced.
pub(crate) struct Frames {
    /// The renderer, holding the last frame's depth and AO.
    pub(crate) renderer: AoRenderer,
    /// AO time of each frame, ms: GPU timestamps of the depth copy and the sweep, or on CPU
    /// devices the wall time of the whole frame's submission (empty without timestamps).
    pub(crate) gpu_ms: Vec<f64>,
    /// How `gpu_ms` was measured: "timestamps" or "wall".
    pub(crate) timing: &'static str,
}

/// Renders `frames` frames of `width x height` on the application's device `ctx` and applies
/// AO to each with one prepared [`AoRenderer`], its stacks in `stack_memory` (`None`: the
/// device's default).
pub(crate) fn run_frames(
    ctx: &GpuContext,
    frames: u32,
    width: u32,
    height: u32,
    stack_memory: Option<StackMemory>,
) -> Result<Frames, Box<dyn std::error::Error>> {
    let scene = SceneRenderer::new(&ctx.device, width, height);
    let params = AoParams {
        directions: 16,
        camera: Camera::Ortho { pixel_size: (VIEW_WIDTH / width as f32) as f64 },
        falloff: Falloff { radius_sq: Some(1.0), cutoff: 0.01 },
        stack_memory,
        ..Default::default()
    };
    let mut renderer = AoRenderer::new(ctx, width, height, &params, NEAR, 1)?;
    let mut gpu_ms = Vec::new();
    let cpu_device = ctx.summary.is_cpu();
    for frame in 0..frames {
        renderer.set_seed(ctx, params.seed.wrapping_add(frame as u64))?;
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        scene.record(&ctx.queue, &mut encoder, view_projection(frame, width, height));
        let depth = DepthInput::Texture {
            texture: &scene.depth,
            encoding: DepthEncoding::Orthographic { near: NEAR, far: FAR },
        };
        renderer.record(&mut encoder, ctx, depth)?;
        if cpu_device {
            // No trustworthy timestamps on CPU devices (lavapipe): time the submission.
            ctx.wait()?;
            let start = Instant::now();
            ctx.queue.submit([encoder.finish()]);
            ctx.wait()?;
            gpu_ms.push(start.elapsed().as_secs_f64() * 1e3);
        } else {
            ctx.queue.submit([encoder.finish()]);
            // Reading the timestamps waits for the frame; a real application would read them
            // a few frames later, or not at all.
            gpu_ms.extend(renderer.read_gpu_ms(ctx)?);
        }
    }
    Ok(Frames { renderer, gpu_ms, timing: if cpu_device { "wall" } else { "timestamps" } })
}

#[allow(dead_code, reason = "the test includes this file as a module and calls run_frames")]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let arg = |i: usize, default: u32| std::env::args().nth(i).map_or(Ok(default), |a| a.parse());
    let (frames, width, height) = (arg(1, 8)?, arg(2, 640)?, arg(3, 360)?);
    let stack_memory = match std::env::args().nth(4).as_deref() {
        None => None,
        Some("private") => Some(StackMemory::Private),
        Some("workgroup") => Some(StackMemory::Workgroup),
        Some(other) => return Err(format!("STACK is private or workgroup, not {other:?}").into()),
    };
    let (device, queue, info) = open_app_device()?;
    let ctx = GpuContext::from_device(device, queue, &info);
    let Frames { renderer, gpu_ms, timing } = run_frames(&ctx, frames, width, height, stack_memory)?;
    let ao = renderer.read_output(&ctx)?;
    write_raster("ao_frames.png", &Raster::new(width, height, 1, ao)?, &WriteOptions::default())?;
    if let Some(first) = gpu_ms.first() {
        let rest = &gpu_ms[1.min(gpu_ms.len() - 1)..];
        let mut sorted = rest.to_vec();
        sorted.sort_by(f64::total_cmp);
        println!(
            "{frames} frames of {width}x{height} on {}: AO {:.3} ms per frame by {timing} (median of frames 2..; first {first:.3} ms)",
            info.name,
            sorted[sorted.len() / 2]
        );
    } else {
        println!("{frames} frames of {width}x{height} on {} (no GPU timestamps)", info.name);
    }
    println!("wrote ao_frames.png");
    Ok(())
}
