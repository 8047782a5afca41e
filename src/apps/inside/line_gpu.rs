//! Runs the line kernel (`shaders/inside_lines.wgsl`) on the GPU: directions in batches whose
//! line tables and hit lists fit one binding each, per batch a `collect_hits` and a
//! `vote_lines` pass, after the last a `finish_votes` pass; GPU timestamps per pass.
//!
//! The hit-list capacity of a batch is estimated from the triangles' projected areas; a batch
//! that finds more hits (the node counter says how many) is run again with room for all of
//! them or, if they outgrow one binding, split in two (its directions, or one direction's
//! lines), so no hit is ever dropped.

use std::collections::VecDeque;
use std::ops::Range;
use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use linesweep_wgsl::WorkgroupOrder;
use serde::Serialize;

use super::InsideError;
use super::lines::{CANDIDATE_MARGIN, LINES_WGSL, LineFrame, LineSweep};
use super::sweep::TRIANGLE_WGSL;
use crate::context::GpuContext;
use crate::error::RuntimeError;
use crate::executor::{BatchReport, RunReport, Timing};
use crate::gpu::{
    Timer, dispatch_size, read_back, storage_buffer, storage_entry, submit_timed, timestamps_trusted,
    zeroed_buffer,
};
use crate::pointwise::validate_wgsl;

/// Threads per dispatch on CPU devices (lavapipe), each dispatch waited for on its own so that
/// no wait outlasts the runtime's timeout.
pub const CPU_DISPATCH_THREADS: u64 = 1 << 20;

const WORKGROUP: u32 = 64;
/// Bytes per hit node: t, triangle, next.
const NODE_BYTES: u64 = 12;

/// The WGSL `LineParams`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct LineParams {
    dims: [u32; 3],
    first_thread: u32,
    offset: [f32; 3],
    triangles: u32,
    frames: u32,
    table_len: u32,
    capacity: u32,
    directions: u32,
    voxels: u32,
    pieces: u32,
    pad: [u32; 2],
}

/// Loop iterations of `collect_hits` per candidate line of a triangle's footprint, each loop's
/// exit test counted as an iteration (as lavapipe counts them; see `ao::brute`): the line
/// itself, its three edge tests and their exit, and the three axes of its span and their exit.
const ITERATIONS_PER_LINE: u64 = 9;

/// Threads per (triangle, direction) of `collect_hits` over `frames`: 1, or on a device that
/// ends long-running loops ([`crate::AdapterSummary::loop_iteration_limit`], lavapipe) enough
/// that a triangle as large as the whole box leaves each thread's share of the line rows
/// within half its limit (the other half for the thread's other loops). A box face at 128^3
/// is ~16,000 lines; with one thread per triangle, lavapipe's loops ended early there and
/// 1.7 million voxels of `box-with-hole` (16 directions) differed from the CPU twin.
fn pieces_for(limit: Option<u64>, frames: &[LineFrame]) -> u32 {
    let Some(limit) = limit else { return 1 };
    let budget = (limit / 2).max(1);
    frames
        .iter()
        .map(|f| {
            // Each layer of a row also runs the row's own iteration and its line loop's exit.
            let row = f.lines as u64 * (f.a_count as u64 * ITERATIONS_PER_LINE + 2);
            let rows_per_thread = (budget / row.max(1)).max(1);
            (f.b_count as u64).div_ceil(rows_per_thread).max(1)
        })
        .max()
        .unwrap_or(1)
        .min(u32::MAX as u64) as u32
}

/// GPU time of each pass of one box, ms (None without timestamps).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct LinePassTimes {
    /// `collect_hits` over all batches (reruns included).
    pub collect_ms: Option<f64>,
    /// `vote_lines` over all batches.
    pub vote_ms: Option<f64>,
    /// `finish_votes`.
    pub finish_ms: Option<f64>,
    /// Hits found.
    pub hits: u64,
    /// Batches rerun (or split) because their hits outgrew the estimate.
    pub reruns: usize,
}

/// The kernel's source: constants, the triangle test, the passes.
pub fn kernel_source(sweep: &LineSweep<'_>) -> String {
    format!(
        "const T_START: f32 = {:?};\nconst T_END: f32 = {:?};\nconst MISS_T: f32 = {:?};\n\
         const TRUST_NORMALS: bool = {};\nconst CANDIDATE_MARGIN: f32 = {:?};\n{TRIANGLE_WGSL}\n{LINES_WGSL}",
        sweep.t_start,
        super::intersect::T_END,
        super::intersect::MISS_T,
        sweep.trust_normals,
        CANDIDATE_MARGIN,
    )
}

/// A part of one direction's lines: its frame and the lines `[first, end)` of its table.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    frame: usize,
    first: u32,
    end: u32,
}

impl Piece {
    fn len(&self) -> u64 {
        (self.end - self.first) as u64
    }
}

/// Hit nodes reserved for `expected` hits: a tenth more and 1024 spare.
fn capacity_for(expected: f64) -> u64 {
    (expected * 1.1).ceil() as u64 + 1024
}

/// The batches: each direction's lines in pieces of at most `max_table`, grouped while their
/// tables fit `max_table` entries and their expected hits `max_nodes` nodes.
fn plan(frames: &[LineFrame], expected: &[f64], max_table: u64, max_nodes: u64) -> VecDeque<Vec<Piece>> {
    let mut out = VecDeque::new();
    let mut batch: Vec<Piece> = Vec::new();
    let (mut table, mut nodes) = (0u64, 0u64);
    for (frame, f) in frames.iter().enumerate() {
        let len = f.table_len();
        for first in (0..len).step_by(max_table.max(1) as usize) {
            let piece = Piece { frame, first: first as u32, end: (first + max_table).min(len) as u32 };
            let n = capacity_for(expected[frame] * piece.len() as f64 / len as f64);
            if !batch.is_empty() && (table + piece.len() > max_table || nodes + n > max_nodes) {
                out.push_back(std::mem::take(&mut batch));
                table = 0;
                nodes = 0;
            }
            batch.push(piece);
            table += piece.len();
            nodes += n;
        }
    }
    if !batch.is_empty() {
        out.push_back(batch);
    }
    out
}

/// `batch` in two halves: its pieces, or the lines of its one piece.
fn split(batch: &[Piece]) -> Option<[Vec<Piece>; 2]> {
    match batch {
        [p] if p.len() > 1 => {
            let mid = p.first + (p.len() / 2) as u32;
            Some([vec![Piece { end: mid, ..*p }], vec![Piece { first: mid, ..*p }]])
        }
        [_] | [] => None,
        _ => {
            let (a, b) = batch.split_at(batch.len() / 2);
            Some([a.to_vec(), b.to_vec()])
        }
    }
}

struct Buffers {
    params_layout: wgpu::BindGroupLayout,
    tris: wgpu::Buffer,
    heads: wgpu::Buffer,
    nodes: wgpu::Buffer,
    alloc: wgpu::Buffer,
    votes: wgpu::Buffer,
    frames: wgpu::Buffer,
}

#[derive(Debug)]
struct Pipelines {
    collect: wgpu::ComputePipeline,
    vote: wgpu::ComputePipeline,
    finish: wgpu::ComputePipeline,
}

fn pipelines(ctx: &GpuContext, source: &str, layout: &wgpu::BindGroupLayout) -> Pipelines {
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("inside lines"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("inside lines"),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    let make = |entry: &str| {
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        })
    };
    Pipelines { collect: make("collect_hits"), vote: make("vote_lines"), finish: make("finish_votes") }
}

impl Buffers {
    /// Runs the threads `threads` of `pipeline` with `params` (its `first_thread` set per
    /// dispatch): one dispatch, or on CPU devices dispatches of [`CPU_DISPATCH_THREADS`]; GPU ms.
    fn dispatch(
        &self,
        ctx: &GpuContext,
        pipeline: &wgpu::ComputePipeline,
        threads: Range<u64>,
        params: LineParams,
    ) -> Result<Option<f64>, RuntimeError> {
        let device = &ctx.device;
        let count = threads.end - threads.start;
        let per = if ctx.summary.is_cpu() { CPU_DISPATCH_THREADS } else { count.max(1) };
        let mut ms = Some(0.0);
        for first in threads.clone().step_by(per as usize) {
            let p = LineParams { first_thread: first as u32, ..params };
            let params_buffer = storage_buffer(ctx, "line params", bytemuck::bytes_of(&p));
            let buffers = [
                &params_buffer,
                &self.frames,
                &self.tris,
                &self.heads,
                &self.nodes,
                &self.alloc,
                &self.votes,
            ];
            let entries: Vec<_> = buffers
                .iter()
                .enumerate()
                .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() })
                .collect();
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("inside lines"),
                layout: &self.params_layout,
                entries: &entries,
            });
            let timer = Timer::new(ctx, 2);
            let mut encoder = device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("inside lines") });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("inside lines"),
                    timestamp_writes: timer.as_ref().map(|t| t.writes(0)),
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &group, &[]);
                let n = per.min(threads.end - first);
                let (x, y) = dispatch_size(n, WORKGROUP, ctx.summary.max_compute_workgroups_per_dimension);
                pass.dispatch_workgroups(x, y, 1);
            }
            let pass_ms = submit_timed(ctx, encoder, timer.as_ref())?.first().copied();
            ms = ms.zip(pass_ms).map(|(a, b)| a + b);
        }
        Ok(ms)
    }

    /// Zeroes the first `table` heads and the node counter.
    fn clear(&self, ctx: &GpuContext, table: u64) {
        let mut encoder = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        encoder.clear_buffer(&self.heads, 0, Some((table * 4).max(4).div_ceil(4) * 4));
        encoder.clear_buffer(&self.alloc, 0, None);
        ctx.queue.submit([encoder.finish()]);
    }

    fn read_u32s(
        &self,
        ctx: &GpuContext,
        buffer: &wgpu::Buffer,
        bytes: u64,
    ) -> Result<Vec<u32>, RuntimeError> {
        Ok(bytemuck::pod_collect_to_vec(&read_back(ctx, buffer, bytes)?))
    }
}

fn add(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    a.zip(b).map(|(a, b)| a + b)
}

/// The votes of `sweep` on the GPU with bindings of at most `max_binding_bytes`: packed words
/// per voxel of the box, the executor-style report and the pass times.
pub fn votes_gpu(
    ctx: &GpuContext,
    sweep: &LineSweep<'_>,
    max_binding_bytes: u64,
) -> Result<(Vec<u32>, RunReport, LinePassTimes), InsideError> {
    let kernel = LineKernel::new(ctx, sweep)?;
    let triangles = storage_buffer(ctx, "triangles", sweep.bvh.triangle_bytes());
    votes_gpu_with(ctx, sweep, &kernel, &triangles, max_binding_bytes)
}

/// The line kernel compiled on one device for one source (its constants: the ray start, which
/// depends on the grid, and whether normals are trusted): the bind group layout and the three
/// pipelines, for every run with that source (e.g. kept by a [`super::GridMesh`]).
#[derive(Debug)]
pub struct LineKernel {
    device: wgpu::Device,
    source: String,
    layout: wgpu::BindGroupLayout,
    pipelines: Pipelines,
}

impl LineKernel {
    /// Validates the kernel of `sweep` and compiles it on `ctx`'s device.
    pub fn new(ctx: &GpuContext, sweep: &LineSweep<'_>) -> Result<Self, InsideError> {
        let source = kernel_source(sweep);
        validate_wgsl("shaders/inside_lines.wgsl", &source)?;
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let entries: Vec<_> = (0..7).map(|b| storage_entry(b, b < 3)).collect();
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("inside lines"),
            entries: &entries,
        });
        let pipelines = pipelines(ctx, &source, &layout);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RuntimeError::Gpu(e.to_string()).into());
        }
        Ok(Self { device: ctx.device.clone(), source, layout, pipelines })
    }

    /// Whether this kernel runs `sweep` on `ctx`: the same device and the same source.
    pub fn serves(&self, ctx: &GpuContext, sweep: &LineSweep<'_>) -> bool {
        self.device == ctx.device && self.source == kernel_source(sweep)
    }
}

/// [`votes_gpu`] with the kernel compiled (`kernel`, which must [`LineKernel::serves`] the
/// sweep) and the triangles of `sweep.bvh` already on the device in `triangles` (its
/// [`super::bvh::MeshBvh::triangle_bytes`]), e.g. both kept by a [`super::GridMesh`].
pub fn votes_gpu_with(
    ctx: &GpuContext,
    sweep: &LineSweep<'_>,
    kernel: &LineKernel,
    triangles: &wgpu::Buffer,
    max_binding_bytes: u64,
) -> Result<(Vec<u32>, RunReport, LinePassTimes), InsideError> {
    let start = Instant::now();
    let device = &ctx.device;
    let voxels = sweep.voxels();
    if voxels * 4 > max_binding_bytes {
        return Err(InsideError::Input(format!(
            "the votes of {voxels} voxels exceed one binding of {max_binding_bytes} bytes"
        )));
    }
    if !kernel.serves(ctx, sweep) {
        return Err(InsideError::Input("the line kernel was compiled for another grid or device".into()));
    }
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let result = run_batches(ctx, sweep, kernel, triangles, max_binding_bytes, start);
    let oom_error = pollster::block_on(oom.pop());
    let validation_error = pollster::block_on(scope.pop());
    if let Some(e) = validation_error.or(oom_error) {
        return Err(RuntimeError::Gpu(e.to_string()).into());
    }
    result
}

fn run_batches(
    ctx: &GpuContext,
    sweep: &LineSweep<'_>,
    kernel: &LineKernel,
    triangle_buffer: &wgpu::Buffer,
    max_binding_bytes: u64,
    start: Instant,
) -> Result<(Vec<u32>, RunReport, LinePassTimes), InsideError> {
    let p = &kernel.pipelines;
    let corners: Vec<[[f32; 3]; 3]> = (0..sweep.bvh.len())
        .map(|i| sweep.bvh.corners(i).map(|v| std::array::from_fn(|a| v[a] - sweep.offset[a])))
        .collect();
    let expected: Vec<f64> = sweep.frames.iter().map(|f| f.expected_hits(&corners)).collect();
    let max_table = max_binding_bytes / 4;
    let max_nodes = max_binding_bytes / NODE_BYTES;
    let mut queue = plan(&sweep.frames, &expected, max_table, max_nodes);
    let voxels = sweep.voxels();
    let triangles = sweep.bvh.len() as u64;
    if triangles * queue.iter().map(Vec::len).max().unwrap_or(1) as u64 > u32::MAX as u64 {
        return Err(InsideError::Input(format!(
            "{triangles} triangles times {} directions exceed 32-bit thread indexing",
            sweep.frames.len()
        )));
    }
    let largest_table = queue.iter().map(|b| b.iter().map(Piece::len).sum::<u64>()).max().unwrap_or(1);
    let mut b = Buffers {
        params_layout: kernel.layout.clone(),
        tris: triangle_buffer.clone(),
        heads: zeroed_buffer(ctx, "line heads", largest_table * 4),
        nodes: zeroed_buffer(ctx, "hit nodes", NODE_BYTES),
        alloc: zeroed_buffer(ctx, "node counter", 4),
        votes: zeroed_buffer(ctx, "votes", voxels * 4),
        frames: zeroed_buffer(ctx, "line frames", 64),
    };
    let mut node_capacity = 0u64;
    let mut times = LinePassTimes { collect_ms: Some(0.0), vote_ms: Some(0.0), ..Default::default() };
    let mut reports = Vec::new();
    let base_params = LineParams {
        dims: sweep.dims,
        first_thread: 0,
        offset: sweep.offset,
        triangles: triangles as u32,
        frames: 0,
        table_len: 0,
        capacity: 0,
        directions: sweep.frames.len() as u32,
        voxels: voxels as u32,
        pieces: 1,
        pad: [0; 2],
    };
    'batches: while let Some(batch) = queue.pop_front() {
        let mut frames = Vec::with_capacity(batch.len());
        let mut table = 0u64;
        let mut capacity = 0u64;
        for piece in &batch {
            let f = &sweep.frames[piece.frame];
            frames.push(f.part(table as u32, piece.first, piece.end));
            table += piece.len();
            capacity += capacity_for(expected[piece.frame] * piece.len() as f64 / f.table_len() as f64);
        }
        capacity = capacity.min(max_nodes);
        b.frames = storage_buffer(ctx, "line frames", bytemuck::cast_slice(&frames));
        let pieces = pieces_for(ctx.summary.loop_iteration_limit, &frames);
        let params =
            LineParams { frames: frames.len() as u32, table_len: table as u32, pieces, ..base_params };
        let collect_threads = triangles * frames.len() as u64 * pieces as u64;
        let mut batch_ms = Some(0.0);
        let hits = loop {
            if capacity > node_capacity {
                b.nodes = zeroed_buffer(ctx, "hit nodes", capacity * NODE_BYTES);
                node_capacity = capacity;
            }
            b.clear(ctx, table);
            let params = LineParams { capacity: capacity as u32, ..params };
            let ms = b.dispatch(ctx, &p.collect, 0..collect_threads, params)?;
            times.collect_ms = add(times.collect_ms, ms);
            batch_ms = add(batch_ms, ms);
            let hits = b.read_u32s(ctx, &b.alloc, 4)?[0] as u64;
            if hits <= capacity {
                break hits;
            }
            times.reruns += 1;
            if hits <= max_nodes {
                capacity = hits;
                continue;
            }
            match split(&batch) {
                Some([first, second]) => {
                    queue.push_front(second);
                    queue.push_front(first);
                    continue 'batches;
                }
                None => {
                    return Err(InsideError::Input(format!(
                        "{hits} ray-triangle hits on one line exceed one binding of {max_binding_bytes} bytes"
                    )));
                }
            }
        };
        let params = LineParams { capacity: capacity as u32, ..params };
        let ms = b.dispatch(ctx, &p.vote, 0..table, params)?;
        times.vote_ms = add(times.vote_ms, ms);
        times.hits += hits;
        reports.push(BatchReport {
            parts: frames.len(),
            rays: batch
                .iter()
                .filter(|p| p.first == 0)
                .map(|p| sweep.frames[p.frame].line_count(sweep.dims))
                .sum(),
            threads: collect_threads + table,
            bytes: table * 4 + capacity * NODE_BYTES + voxels * 4,
            sweep_ms: add(batch_ms, ms),
            gather_ms: None,
            device: 0,
        });
    }
    times.finish_ms = b.dispatch(ctx, &p.finish, 0..voxels, base_params)?;
    let votes = b.read_u32s(ctx, &b.votes, voxels * 4)?;
    let gpu_ms = reports.iter().map(|r| r.sweep_ms).chain([times.finish_ms]).sum::<Option<f64>>();
    let timing = if timestamps_trusted(ctx) { Timing::Timestamps } else { Timing::Wall };
    let report = RunReport {
        adapter: ctx.summary.name.clone(),
        devices: 1,
        timing,
        backend: ctx.summary.backend.clone(),
        mode: "direct",
        dim: 3,
        grid: sweep.dims.to_vec(),
        directions: sweep.frames.len(),
        rays: reports.iter().map(|r| r.rays).sum(),
        samples: voxels * sweep.frames.len() as u64,
        segment_steps: 0,
        shortest_segment_steps: 0,
        workgroup_order: WorkgroupOrder::Thread.name(),
        batches: reports,
        cell_chunks: 1,
        finish_ms: times.finish_ms,
        gpu_ms,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok((votes, report, times))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::apps::inside::bvh::MeshBvh;

    #[test]
    fn the_kernel_validates_with_and_without_trusted_normals() {
        let bvh = MeshBvh::build(&[[[0.5, 0.5, 0.5], [3.0, 1.0, 0.5], [1.0, 3.0, 2.0]]], &[0]).unwrap();
        let frame = LineFrame::new([1.0, 0.5, -0.5], 2, [4, 4, 4]).unwrap();
        for trust_normals in [false, true] {
            let sweep = LineSweep {
                bvh: &bvh,
                frames: vec![frame],
                dims: [4, 4, 4],
                offset: [0.0; 3],
                t_start: -20.0,
                trust_normals,
            };
            validate_wgsl("shaders/inside_lines.wgsl", &kernel_source(&sweep)).unwrap();
        }
    }

    #[test]
    fn plans_keep_tables_and_expected_hits_within_a_binding() {
        let frame = LineFrame::new([1.0, 0.0, 0.0], 1, [10, 10, 10]).unwrap();
        assert_eq!(frame.table_len(), 100);
        let frames = vec![frame; 5];
        let batches = plan(&frames, &[0.0, 0.0, 5000.0, 0.0, 0.0], 250, 8000);
        let shapes: Vec<Vec<(usize, u32, u32)>> =
            batches.iter().map(|b| b.iter().map(|p| (p.frame, p.first, p.end)).collect()).collect();
        assert_eq!(
            shapes,
            vec![vec![(0, 0, 100), (1, 0, 100)], vec![(2, 0, 100), (3, 0, 100)], vec![(4, 0, 100)]]
        );
        let pieces = plan(&frames[..1], &[0.0], 40, 8000);
        let ranges: Vec<(u32, u32)> = pieces.iter().flatten().map(|p| (p.first, p.end)).collect();
        assert_eq!(ranges, vec![(0, 40), (40, 80), (80, 100)]);
        let [a, b] = split(&[Piece { frame: 0, first: 10, end: 15 }]).unwrap();
        assert_eq!((a[0].first, a[0].end, b[0].first, b[0].end), (10, 12, 12, 15));
        assert!(split(&[Piece { frame: 0, first: 3, end: 4 }]).is_none());
    }
}
