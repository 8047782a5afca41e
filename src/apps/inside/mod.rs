//! Inside-outside voxelisation of triangle meshes (thesis ch. 7) with a BVH on the GPU.
//!
//! Rays start outside the mesh's box; each flips its inside state at every triangle it crosses
//! (found through an `obvhs` BVH2 traversed in WGSL with a watertight ray-triangle test) and
//! votes at every voxel it passes; a voxel is inside where more than half of its votes say so,
//! so meshes with holes and unoriented faces still work. [`voxelise`] runs it on the GPU,
//! [`voxelise_cpu`] on the CPU reference executor, [`winding::winding_numbers`] is the
//! reference (generalised winding number, inside where w >= 0.5).
//!
//! Coordinates: the mesh is in world units; the [`VoxelGrid`] (its box grown by a padding)
//! maps it to cell units, in which the sweep, the BVH and the ray tests run.

pub mod bench;
pub mod bvh;
pub mod directions;
pub mod grid;
pub mod intersect;
pub mod line_gpu;
pub mod lines;
pub mod mesh;
pub mod prepared;
pub mod shapes;
pub mod sweep;
pub mod winding;

use std::sync::Arc;
use std::time::Instant;

use linesweep_core::pattern::{
    PatternGeometry, PatternKind, SNAP_DENOMINATOR, StorageLayout, SweepPattern, build_patterns,
};
use linesweep_core::plan::{PlanLimits, SweepPlan};
use linesweep_core::{CellGrid, DirectionSet, SpreadOptions, SweepError};
use linesweep_wgsl::CodegenError;
use linesweep_wgsl::kernel::{self, KernelOptions};
use serde::Serialize;
use thiserror::Error;

pub use grid::{Resolution, VoxelGrid};
pub use mesh::{Mesh, MeshFacts};
pub use prepared::{GridMesh, MeshReuse, PreparedMesh};

use crate::context::GpuContext;
use crate::error::RuntimeError;
use crate::executor::{RunReport, SweepJob, run};
use line_gpu::LinePassTimes;
use lines::{LineFrame, LineSweep};
use sweep::{DirectionFrame, InsideCondenser, VoteStore};

/// Errors of the inside-outside application.
#[derive(Debug, Error)]
pub enum InsideError {
    /// Bad parameters or input (mesh, file, sizes).
    #[error("{0}")]
    Input(String),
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

/// The sweep pattern.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum InsidePattern {
    /// Samples on voxel centres (SnapToGrid, spacing 1), directions with slopes of this
    /// power-of-two denominator (`None`: the smallest with enough directions, see
    /// [`directions::auto_denominator`]); every vote is exact for its voxel centre's line.
    Snap {
        /// Denominator Q of the minor slopes (sub-lines per ray).
        denominator: Option<u32>,
    },
    /// The thesis's rotated lattice: ray spacing and step `grid` voxels, votes to the voxel
    /// holding the sample.
    Uniform {
        /// Ray spacing and step, voxels.
        grid: f64,
    },
}

/// Parameters of a voxelisation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InsideParams {
    /// Grid resolution.
    pub resolution: Resolution,
    /// Voxels of padding around the mesh's box on every side.
    pub padding: u32,
    /// Number of sweep directions.
    pub directions: usize,
    /// Sweep pattern.
    pub pattern: InsidePattern,
    /// Trust the triangles' normals (thesis 7.4).
    pub trust_normals: bool,
    /// Seed of the direction set.
    pub seed: u64,
}

impl Default for InsideParams {
    fn default() -> Self {
        Self {
            resolution: Resolution::Longest(128),
            padding: 1,
            directions: 16,
            pattern: InsidePattern::Snap { denominator: None },
            trust_normals: false,
            seed: 7,
        }
    }
}

/// Votes a 16-bit counter holds.
pub const MAX_VOTES: u64 = 0xffff;

/// The most votes any voxel can receive: one per direction for the snap pattern; for the
/// Uniform lattice of spacing g, the lattice points a unit cube can hold per direction
/// (at most the volume of a ball of radius `(sqrt(3) / 2)(1 + g)` over `g^3`).
pub fn max_votes_per_voxel(params: &InsideParams) -> u64 {
    match params.pattern {
        InsidePattern::Snap { .. } => params.directions as u64,
        InsidePattern::Uniform { grid } => {
            let r = 0.5 * 3f64.sqrt() * (1.0 + grid);
            let per = (4.0 / 3.0 * std::f64::consts::PI * r * r * r / (grid * grid * grid)).floor();
            params.directions as u64 * per as u64
        }
    }
}

impl InsideParams {
    /// Checks the parameters; the message says what to change.
    pub fn validate(&self) -> Result<(), InsideError> {
        let bad = |m: String| Err(InsideError::Input(m));
        if self.directions == 0 {
            return bad("at least one direction is needed".into());
        }
        if let InsidePattern::Uniform { grid } = self.pattern {
            if !(grid.is_finite() && grid >= 0.05) {
                return bad(format!("uniform ray spacing {grid} must be at least 0.05 voxels"));
            }
        }
        if let InsidePattern::Snap { denominator: Some(q) } = self.pattern {
            if !q.is_power_of_two() || q > directions::MAX_DENOMINATOR {
                return bad(format!(
                    "snap denominator {q} must be a power of two up to {}",
                    directions::MAX_DENOMINATOR
                ));
            }
        }
        let votes = max_votes_per_voxel(self);
        if votes > MAX_VOTES {
            return bad(format!(
                "{} directions could give a voxel {votes} votes, more than the 16-bit counters hold ({MAX_VOTES}); use fewer directions{}",
                self.directions,
                if matches!(self.pattern, InsidePattern::Uniform { .. }) {
                    " or a wider ray spacing"
                } else {
                    ""
                }
            ));
        }
        Ok(())
    }
}

/// Votes per voxel and the grid they live on.
#[derive(Debug, Clone, PartialEq)]
pub struct Votes {
    /// The grid.
    pub grid: VoxelGrid,
    /// Per voxel (x fastest): total votes in the high 16 bits, inside votes in the low 16.
    pub packed: Vec<u32>,
}

impl Votes {
    /// Inside votes over all votes per voxel (0 where a voxel got no vote).
    pub fn insideness(&self) -> Vec<f32> {
        self.packed
            .iter()
            .map(|&w| {
                let total = w >> 16;
                if total == 0 { 0.0 } else { (w & 0xffff) as f32 / total as f32 }
            })
            .collect()
    }

    /// 1 where more than half of the votes say inside, else 0.
    pub fn occupancy(&self) -> Vec<u8> {
        self.packed.iter().map(|&w| u8::from(2 * (w & 0xffff) > w >> 16)).collect()
    }
}

/// Figures of a voxelisation run, for `--json` reports.
#[derive(Debug, Clone, Serialize)]
pub struct InsideReport {
    /// The parameters.
    pub parameters: InsideParams,
    /// What cleaning found.
    pub mesh: MeshFacts,
    /// The grid.
    pub grid: VoxelGrid,
    /// BVH build time, ms: of the [`PreparedMesh`], paid once however many voxelisations
    /// reuse it.
    pub bvh_build_ms: f64,
    /// Preparation time (cleaning, components, BVH build) of the [`PreparedMesh`], ms.
    pub prepare_ms: f64,
    /// Time to map the BVH into this grid's cells, ms (0 where it was reused).
    pub bvh_map_ms: f64,
    /// What this voxelisation reused from earlier ones on the same [`PreparedMesh`].
    pub reused: MeshReuse,
    /// BVH nodes.
    pub bvh_nodes: usize,
    /// BVH depth (root to deepest leaf, nodes).
    pub bvh_depth: u32,
    /// Unit directions swept.
    pub directions: Vec<[f64; 3]>,
    /// Snap denominator used (None for Uniform).
    pub denominator: Option<u32>,
    /// Rays over all directions and slabs (snap pattern: the straight sub-lines).
    pub rays: u64,
    /// Samples (votes cast or withheld) over all directions and slabs.
    pub samples: u64,
    /// Slabs along z the grid was swept in (one binding holds the votes of one slab).
    pub slabs: usize,
    /// Per slab: the executor's report (empty on the CPU).
    pub runs: Vec<RunReport>,
    /// Per slab: pass times and hits of the line kernel (snap pattern on the GPU; else empty).
    pub line_passes: Vec<LinePassTimes>,
    /// Sum of GPU pass times, ms (None without timestamps or on the CPU).
    pub gpu_ms: Option<f64>,
    /// Wall time of the call, ms (cleaning and BVH build included unless the mesh came prepared).
    pub wall_ms: f64,
}

/// A finished voxelisation.
#[derive(Debug, Clone)]
pub struct Voxelisation {
    /// The votes.
    pub votes: Votes,
    /// The report.
    pub report: InsideReport,
}

/// Everything both executors share: the prepared mesh in the grid's cells, directions.
struct Setup<'p> {
    prepared: &'p PreparedMesh,
    grid: VoxelGrid,
    mesh: Arc<GridMesh>,
    reused: MeshReuse,
    directions: DirectionSet,
    denominator: Option<u32>,
    t_start: f32,
}

impl<'p> Setup<'p> {
    fn new(prepared: &'p PreparedMesh, params: &InsideParams) -> Result<Self, InsideError> {
        params.validate()?;
        let grid = prepared.grid(params)?;
        let (mesh, grid_bvh) = prepared.at_grid(&grid);
        let (directions, denominator) = match params.pattern {
            InsidePattern::Snap { denominator } => {
                let q = denominator.unwrap_or_else(|| directions::auto_denominator(params.directions));
                (directions::snap_directions(params.directions, q, params.seed)?, Some(q))
            }
            InsidePattern::Uniform { .. } => (
                DirectionSet::spread(
                    3,
                    params.directions,
                    &SpreadOptions { seed: params.seed, ..Default::default() },
                )?
                .ordered_for_batches(),
                None,
            ),
        };
        let diagonal = grid.dims.iter().map(|&d| (d as f64).powi(2)).sum::<f64>().sqrt();
        let min_step = match params.pattern {
            InsidePattern::Snap { .. } => 1.0,
            InsidePattern::Uniform { grid } => grid,
        };
        let t_start = -(2.0 * diagonal / min_step + 4.0) as f32;
        let reused = MeshReuse { grid_bvh, ..MeshReuse::default() };
        Ok(Self { prepared, grid, mesh, reused, directions, denominator, t_start })
    }

    /// z-slabs `(z0, nz)` whose votes fit one binding of `max_binding_bytes`.
    fn slabs(&self, max_binding_bytes: u64) -> Result<Vec<(u32, u32)>, InsideError> {
        let [nx, ny, nz] = self.grid.dims;
        let layer = nx as u64 * ny as u64 * 4;
        let per = (max_binding_bytes / layer).min(nz as u64) as u32;
        if per == 0 {
            return Err(InsideError::Input(format!(
                "one {nx}x{ny} layer of votes needs {layer} bytes, more than one binding holds ({max_binding_bytes}); use a lower resolution"
            )));
        }
        Ok((0..nz.div_ceil(per)).map(|i| (i * per, per.min(nz - i * per))).collect())
    }

    fn slab_patterns(
        &self,
        params: &InsideParams,
        nz: u32,
    ) -> Result<(CellGrid, Vec<SweepPattern>), InsideError> {
        let cells = CellGrid::new(vec![self.grid.dims[0], self.grid.dims[1], nz])?;
        let kind = match params.pattern {
            InsidePattern::Snap { .. } => PatternKind::SnapToGrid { spacing: 1 },
            InsidePattern::Uniform { grid } => PatternKind::Uniform { grid },
        };
        let patterns =
            build_patterns(&cells, &cells.space(), &self.directions, kind, StorageLayout::Contiguous)?;
        Ok((cells, patterns))
    }

    fn condenser<'a>(
        &'a self,
        frames: &'a [DirectionFrame],
        z0: u32,
        params: &InsideParams,
    ) -> InsideCondenser<'a> {
        InsideCondenser {
            bvh: &self.mesh.bvh,
            frames,
            offset: [0.0, 0.0, z0 as f32],
            max_lines: frames.iter().map(|f| f.lines).max().unwrap_or(1),
            t_start: self.t_start,
            trust_normals: params.trust_normals,
        }
    }

    /// The line kernel's inputs for the slab of `nz` layers from `z0` (snap pattern).
    fn line_sweep(&self, params: &InsideParams, z0: u32, nz: u32) -> Result<LineSweep<'_>, InsideError> {
        let dims = [self.grid.dims[0], self.grid.dims[1], nz];
        let unit = CellGrid::new(vec![1, 1, 1])?;
        let frames = self
            .directions
            .iter()
            .map(|d| {
                let p = SweepPattern::snap_to_grid(&unit, &[0; 3], &[1; 3], d, 1, StorageLayout::Contiguous)?;
                let f = direction_frame(&p)?;
                LineFrame::new(f.step, f.lines, dims)
            })
            .collect::<Result<Vec<_>, InsideError>>()?;
        Ok(LineSweep {
            bvh: &self.mesh.bvh,
            frames,
            dims,
            offset: [0.0, 0.0, z0 as f32],
            t_start: self.t_start,
            trust_normals: params.trust_normals,
        })
    }

    fn report(
        &self,
        params: &InsideParams,
        counts: (u64, u64, usize),
        (runs, line_passes): (Vec<RunReport>, Vec<LinePassTimes>),
        start: Instant,
    ) -> InsideReport {
        let gpu_ms = if runs.is_empty() { None } else { runs.iter().map(|r| r.gpu_ms).sum::<Option<f64>>() };
        InsideReport {
            parameters: params.clone(),
            mesh: self.prepared.facts(),
            grid: self.grid,
            bvh_build_ms: self.prepared.bvh_build_ms(),
            prepare_ms: self.prepared.prepare_ms(),
            bvh_map_ms: if self.reused.grid_bvh { 0.0 } else { self.mesh.map_ms },
            reused: self.reused,
            bvh_nodes: self.mesh.bvh.nodes.len(),
            bvh_depth: self.mesh.bvh.depth,
            directions: self.directions.iter().map(|d| [d[0], d[1], d[2]]).collect(),
            denominator: self.denominator,
            rays: counts.0,
            samples: counts.1,
            slabs: counts.2,
            runs,
            line_passes,
            gpu_ms,
            wall_ms: start.elapsed().as_secs_f64() * 1e3,
        }
    }
}

/// Step and sub-lines of each pattern.
fn direction_frames(patterns: &[SweepPattern]) -> Result<Vec<DirectionFrame>, InsideError> {
    patterns.iter().map(direction_frame).collect()
}

/// Step and sub-lines of a pattern.
fn direction_frame(p: &SweepPattern) -> Result<DirectionFrame, InsideError> {
    match p.geometry() {
        PatternGeometry::Snap(g) => {
            let step = g.step();
            let g_all = g.numerators.iter().fold(SNAP_DENOMINATOR, |a, &n| gcd(a, n.abs()));
            let lines = (SNAP_DENOMINATOR / g_all) as u32;
            if lines > directions::MAX_DENOMINATOR {
                return Err(InsideError::Input(format!(
                    "direction {:?} has {lines} sub-lines, more than {}",
                    p.direction(),
                    directions::MAX_DENOMINATOR
                )));
            }
            Ok(DirectionFrame { step: [step[0] as f32, step[1] as f32, step[2] as f32], lines })
        }
        PatternGeometry::Uniform(g) => {
            Ok(DirectionFrame { step: std::array::from_fn(|a| (g.basis[0][a] * g.grid) as f32), lines: 1 })
        }
    }
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

fn counts(patterns: &[SweepPattern]) -> (u64, u64) {
    (patterns.iter().map(|p| p.rays().len() as u64).sum(), patterns.iter().map(|p| p.samples()).sum())
}

/// Voxelises `mesh` on the GPU. Grids whose votes exceed one storage binding (128 MiB on
/// lavapipe: 320^3 voxels) are swept in z-slabs, with the same votes as in one piece: each
/// vote depends only on the straight line through its voxel centre.
///
/// The snap pattern runs the line kernel ([`lines`], [`line_gpu`]); the Uniform pattern the
/// per-sample condenser of [`sweep`] through the framework's direct executor.
pub fn voxelise(ctx: &GpuContext, mesh: &Mesh, params: &InsideParams) -> Result<Voxelisation, InsideError> {
    voxelise_within(ctx, mesh, params, ctx.plan_limits())
}

/// [`voxelise`] with bindings of at most `budget` (capped by the device's own limits).
pub fn voxelise_within(
    ctx: &GpuContext,
    mesh: &Mesh,
    params: &InsideParams,
    budget: PlanLimits,
) -> Result<Voxelisation, InsideError> {
    let start = Instant::now();
    params.validate()?;
    voxelise_prepared_from(ctx, &PreparedMesh::new(mesh)?, params, budget, start)
}

/// [`voxelise`] of a mesh prepared once ([`PreparedMesh::new`]) for any number of
/// voxelisations: no cleaning or BVH build, and where the grid repeats the last one, no
/// mapping or upload of the triangles either ([`InsideReport::reused`] says what was reused).
/// The votes are those of [`voxelise`] on the same mesh.
pub fn voxelise_prepared(
    ctx: &GpuContext,
    prepared: &PreparedMesh,
    params: &InsideParams,
) -> Result<Voxelisation, InsideError> {
    voxelise_prepared_within(ctx, prepared, params, ctx.plan_limits())
}

/// [`voxelise_prepared`] with bindings of at most `budget` (capped by the device's limits).
pub fn voxelise_prepared_within(
    ctx: &GpuContext,
    prepared: &PreparedMesh,
    params: &InsideParams,
    budget: PlanLimits,
) -> Result<Voxelisation, InsideError> {
    voxelise_prepared_from(ctx, prepared, params, budget, Instant::now())
}

fn voxelise_prepared_from(
    ctx: &GpuContext,
    prepared: &PreparedMesh,
    params: &InsideParams,
    budget: PlanLimits,
    start: Instant,
) -> Result<Voxelisation, InsideError> {
    let mut setup = Setup::new(prepared, params)?;
    let limits = PlanLimits::binding(budget.max_binding_bytes.min(ctx.plan_limits().max_binding_bytes));
    let mut packed = Vec::with_capacity(setup.grid.len());
    let (mut runs, mut line_passes) = (Vec::new(), Vec::new());
    let (mut rays, mut samples) = (0, 0);
    let slabs = setup.slabs(limits.max_binding_bytes)?;
    if matches!(params.pattern, InsidePattern::Snap { .. }) {
        // Uploaded once for all slabs (their offset is a kernel parameter).
        setup.reused.device_triangles = setup.mesh.triangle_buffer(ctx).1;
    }
    let mut kernel_kept = None;
    for &(z0, nz) in &slabs {
        let out = match params.pattern {
            InsidePattern::Snap { .. } => {
                let (triangles, _) = setup.mesh.triangle_buffer(ctx);
                let sweep = setup.line_sweep(params, z0, nz)?;
                let (kernel, kept) = setup.mesh.line_kernel(ctx, &sweep)?;
                kernel_kept.get_or_insert(kept);
                let (votes, report, passes) =
                    line_gpu::votes_gpu_with(ctx, &sweep, &kernel, &triangles, limits.max_binding_bytes)?;
                line_passes.push(passes);
                (votes, report)
            }
            InsidePattern::Uniform { .. } => condenser_votes_gpu(ctx, &setup, params, z0, nz, limits)?,
        };
        packed.extend(out.0);
        rays += out.1.rays;
        samples += out.1.samples;
        runs.push(out.1);
    }
    setup.reused.line_kernel = kernel_kept.unwrap_or(false);
    let report = setup.report(params, (rays, samples, slabs.len()), (runs, line_passes), start);
    Ok(Voxelisation { votes: Votes { grid: setup.grid, packed }, report })
}

/// The per-sample condenser's votes of the slab of `nz` layers from `z0` on the GPU.
fn condenser_votes_gpu(
    ctx: &GpuContext,
    setup: &Setup,
    params: &InsideParams,
    z0: u32,
    nz: u32,
    limits: PlanLimits,
) -> Result<(Vec<u32>, RunReport), InsideError> {
    let (cells, patterns) = setup.slab_patterns(params, nz)?;
    let frames = direction_frames(&patterns)?;
    let condenser = setup.condenser(&frames, z0, params);
    let k = kernel::direct(KernelOptions::new(3), &condenser, &VoteStore)?;
    let plan = SweepPlan::new(&patterns, 0, limits)?;
    let frame_words = condenser.frame_words();
    let inputs: [&[u8]; 3] =
        [setup.mesh.bvh.node_bytes(), setup.mesh.bvh.triangle_bytes(), bytemuck::cast_slice(&frame_words)];
    let out = run(ctx, &k, &SweepJob { grid: &cells, patterns: &patterns, plan: &plan, inputs: &inputs })?;
    Ok((out.words_u32(), out.report))
}

/// [`voxelise`] on the CPU: the line kernel's Rust twin (snap pattern) or the per-sample
/// condenser's on the reference executor (Uniform pattern).
pub fn voxelise_cpu(mesh: &Mesh, params: &InsideParams) -> Result<Voxelisation, InsideError> {
    let start = Instant::now();
    params.validate()?;
    voxelise_cpu_from(&PreparedMesh::new(mesh)?, params, start)
}

/// [`voxelise_cpu`] of a mesh prepared once (see [`voxelise_prepared`]).
pub fn voxelise_cpu_prepared(
    prepared: &PreparedMesh,
    params: &InsideParams,
) -> Result<Voxelisation, InsideError> {
    voxelise_cpu_from(prepared, params, Instant::now())
}

fn voxelise_cpu_from(
    prepared: &PreparedMesh,
    params: &InsideParams,
    start: Instant,
) -> Result<Voxelisation, InsideError> {
    let setup = Setup::new(prepared, params)?;
    let (packed, rays, samples) = match params.pattern {
        InsidePattern::Snap { .. } => {
            let sweep = setup.line_sweep(params, 0, setup.grid.dims[2])?;
            let rays = sweep.frames.iter().map(|f| f.line_count(sweep.dims)).sum();
            (sweep.votes_cpu(), rays, sweep.voxels() * sweep.frames.len() as u64)
        }
        InsidePattern::Uniform { .. } => condenser_votes_cpu(&setup, params)?,
    };
    let report = setup.report(params, (rays, samples, 1), (Vec::new(), Vec::new()), start);
    Ok(Voxelisation { votes: Votes { grid: setup.grid, packed }, report })
}

/// The per-sample condenser's votes on the CPU reference executor (any pattern), with the
/// rays and samples swept.
fn condenser_votes_cpu(setup: &Setup, params: &InsideParams) -> Result<(Vec<u32>, u64, u64), InsideError> {
    let mut packed = vec![0u32; setup.grid.len()];
    let (cells, patterns) = setup.slab_patterns(params, setup.grid.dims[2])?;
    let frames = direction_frames(&patterns)?;
    let condenser = setup.condenser(&frames, 0, params);
    let plan = SweepPlan::new(&patterns, 0, PlanLimits::binding(u64::MAX))?;
    linesweep_core::cpu::run_direct(&cells, &patterns, &plan, &condenser, &VoteStore, &mut packed);
    let (rays, samples) = counts(&patterns);
    Ok((packed, rays, samples))
}

/// Fraction of voxels where two occupancies agree.
pub fn agreement(a: &[u8], b: &[u8]) -> f64 {
    let same = a.iter().zip(b).filter(|(x, y)| x == y).count();
    same as f64 / a.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::shapes::{Builtin, axis_box};
    use super::*;

    /// The line kernel's twin votes exactly as the per-sample condenser does over the same
    /// snap sub-lines (which finds its hits through the BVH, one query per hit).
    #[test]
    fn line_votes_equal_the_per_sample_condenser() {
        let snap = |q| InsidePattern::Snap { denominator: q };
        let cases = [
            (Builtin::BoxWithHole.mesh(), 20, 12, snap(None), false),
            (Builtin::OverlappingShapes.mesh(), 18, 26, snap(None), true),
            (Builtin::OpenOctahedron.mesh(), 20, 30, snap(Some(2)), true),
            (Builtin::HoledSphere.mesh(), 16, 20, snap(Some(4)), false),
            (Builtin::HoledSphere.mesh(), 16, 12, snap(Some(2)), true),
            (axis_box([0.0; 3], [10.0, 8.0, 6.0]), 16, 26, snap(Some(1)), false),
        ];
        for (mesh, n, directions, pattern, trust_normals) in cases {
            let params = InsideParams {
                resolution: Resolution::Longest(n),
                directions,
                pattern,
                trust_normals,
                ..Default::default()
            };
            let prepared = PreparedMesh::new(&mesh).unwrap();
            let setup = Setup::new(&prepared, &params).unwrap();
            let (per_sample, _, samples) = condenser_votes_cpu(&setup, &params).unwrap();
            let lines = voxelise_cpu(&mesh, &params).unwrap();
            assert_eq!(lines.report.samples, samples);
            let differ = lines.votes.packed.iter().zip(&per_sample).filter(|(a, b)| a != b).count();
            assert_eq!(differ, 0, "{params:?}: {differ} voxels differ");
        }
    }
}
