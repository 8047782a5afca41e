//! The inside-outside speed-and-accuracy benchmark that `cargo bench --bench inside` and
//! `lscli bench inside` run: the line sweep on built-in meshes (the 56,000-triangle torus knot,
//! closed; the holed sphere, open) at the given resolutions and direction counts, each timed by
//! GPU timestamps (median of [`InsideBenchConfig::runs`] after one untimed run; the wall
//! clock on CPU devices) and compared
//! voxel by voxel with the generalised winding number (inside where w >= 0.5), whose
//! evaluation is timed too (CPU wall time).
//!
//! With [`InsideBenchConfig::peer_inputs`] each mesh is written there as OBJ and each reference
//! occupancy as NPY, named in the report's `grids`, for `scripts/inside_peers.py` (libigl,
//! Open3D, trimesh on the same grids).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::line_gpu::LinePassTimes;
use super::shapes::Builtin;
use super::winding::{self, WindingMethod};
use super::{InsideError, InsideParams, Mesh, Resolution, VoxelGrid, agreement, voxelise};
use crate::context::GpuContext;
use crate::io::{NpyData, write_npy};

/// One mesh at one resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InsideBenchCase {
    /// The built-in mesh.
    pub mesh: Builtin,
    /// Voxels along the mesh's longest axis, padding included.
    pub resolution: u32,
}

impl Serialize for InsideBenchCase {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        (self.mesh.name(), self.resolution).serialize(s)
    }
}

impl<'de> Deserialize<'de> for InsideBenchCase {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let (name, resolution) = <(String, u32)>::deserialize(d)?;
        let mesh = Builtin::from_name(&name)
            .ok_or_else(|| serde::de::Error::custom(format!("unknown built-in mesh {name:?}")))?;
        Ok(Self { mesh, resolution })
    }
}

/// What to measure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InsideBenchConfig {
    /// The meshes and grids.
    pub cases: Vec<InsideBenchCase>,
    /// Sweep direction counts measured on every case.
    pub directions: Vec<usize>,
    /// Timed runs per row (the median is kept).
    pub runs: usize,
    /// Folder for the peer script's OBJ and NPY inputs, or `None` to write none.
    pub peer_inputs: Option<PathBuf>,
}

impl Default for InsideBenchConfig {
    /// The torus knot at 128^3 and 256^3, the holed sphere at 128^3; 16 and 64 directions.
    fn default() -> Self {
        let case = |mesh, resolution| InsideBenchCase { mesh, resolution };
        Self {
            cases: vec![
                case(Builtin::TorusKnot, 128),
                case(Builtin::TorusKnot, 256),
                case(Builtin::HoledSphere, 128),
            ],
            directions: vec![16, 64],
            runs: 3,
            peer_inputs: None,
        }
    }
}

/// One grid of the benchmark and its reference.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InsideBenchGrid {
    /// Built-in mesh name.
    pub mesh: String,
    /// Voxels along the longest axis.
    pub resolution: u32,
    /// Triangles of the mesh.
    pub triangles: usize,
    /// Voxels per axis.
    pub dims: [u32; 3],
    /// World position of voxel (0, 0, 0)'s corner.
    pub origin: [f64; 3],
    /// Voxel edge lengths per axis, world units.
    pub voxel_size: [f64; 3],
    /// How the winding number was evaluated.
    pub reference_method: WindingMethod,
    /// CPU wall time of the reference, ms.
    pub reference_ms: f64,
    /// The mesh as OBJ, where peer inputs were written.
    pub obj: Option<PathBuf>,
    /// The reference occupancy as uint8 NPY (NZ, NY, NX), where peer inputs were written.
    pub reference: Option<PathBuf>,
}

/// One measured configuration.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InsideBenchRow {
    /// Always `linesweep`.
    pub method: String,
    /// Built-in mesh name.
    pub mesh: String,
    /// Triangles of the mesh.
    pub triangles: usize,
    /// Voxels along the longest axis.
    pub resolution: u32,
    /// Voxels per axis.
    pub dims: [u32; 3],
    /// Sweep directions.
    pub directions: usize,
    /// Slope denominator of the snapped directions.
    pub denominator: Option<u32>,
    /// Median GPU time, ms (wall time without timestamps).
    pub gpu_ms: f64,
    /// Every timed run's GPU time, ms.
    pub gpu_ms_runs: Vec<f64>,
    /// Wall time of the last run, ms.
    pub wall_ms: f64,
    /// BVH build time of the last run (CPU), ms.
    pub bvh_build_ms: f64,
    /// Rays of the sweep.
    pub rays: u64,
    /// Samples of the sweep.
    pub samples: u64,
    /// z-slabs the grid was swept in.
    pub slabs: usize,
    /// Fraction of voxels whose occupancy matches the reference.
    pub agreement: f64,
    /// Voxels whose occupancy differs from the reference.
    pub differing_voxels: usize,
    /// The line kernel's hit search over all batches of the last run, ms (snap directions).
    pub collect_ms: Option<f64>,
    /// Its vote pass, ms.
    pub vote_ms: Option<f64>,
    /// Its finish pass, ms.
    pub finish_ms: Option<f64>,
    /// Hits the line kernel found in the last run.
    pub hits: u64,
}

/// The benchmark's result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InsideBenchReport {
    /// Adapter name.
    pub device: String,
    /// Backend, e.g. Vulkan.
    pub backend: String,
    /// Driver and its version.
    pub driver: String,
    /// Timed runs per row.
    pub runs: usize,
    /// What the agreement is measured against.
    pub reference: String,
    /// What was measured.
    pub config: InsideBenchConfig,
    /// The grids and their references.
    pub grids: Vec<InsideBenchGrid>,
    /// The rows, in measuring order.
    pub rows: Vec<InsideBenchRow>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn write_obj(path: &Path, mesh: &Mesh) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    for p in &mesh.positions {
        writeln!(f, "v {} {} {}", p[0], p[1], p[2])?;
    }
    for t in &mesh.triangles {
        writeln!(f, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    f.flush()
}

/// Writes the mesh and the reference for the peer script: `(obj, reference)` paths.
fn write_peer_inputs(
    dir: &Path,
    case: InsideBenchCase,
    mesh: &Mesh,
    grid: &VoxelGrid,
    reference: &[u8],
) -> Result<(PathBuf, PathBuf), InsideError> {
    let name = case.mesh.name();
    let obj = dir.join(format!("{name}.obj"));
    write_obj(&obj, mesh).map_err(|e| InsideError::Input(format!("cannot write {}: {e}", obj.display())))?;
    let npy = dir.join(format!("inside_ref_{name}_{}.npy", case.resolution));
    let shape = [grid.dims[2] as u64, grid.dims[1] as u64, grid.dims[0] as u64];
    write_npy(&npy, &shape, NpyData::U8(reference)).map_err(|e| InsideError::Input(e.to_string()))?;
    Ok((obj, npy))
}

/// Runs the benchmark on `ctx`; `progress` hears each row as it is measured.
pub fn run_inside_bench(
    ctx: &GpuContext,
    config: &InsideBenchConfig,
    mut progress: impl FnMut(&InsideBenchRow),
) -> Result<InsideBenchReport, InsideError> {
    if config.runs == 0 || config.cases.is_empty() || config.directions.is_empty() {
        return Err(InsideError::Input(
            "the inside bench needs at least one case, one direction count and one run".into(),
        ));
    }
    let mut rows = Vec::new();
    let mut grids = Vec::new();
    for &case in &config.cases {
        let mesh = case.mesh.mesh();
        let (lo, hi) = mesh.cleaned()?.0.bounds();
        let grid = VoxelGrid::around(lo, hi, Resolution::Longest(case.resolution), 1)?;
        let t = Instant::now();
        let (w, reference_method) = winding::reference(&mesh, &grid)?;
        let reference_ms = t.elapsed().as_secs_f64() * 1e3;
        let reference = winding::occupancy(&w);
        let files = match &config.peer_inputs {
            Some(dir) => Some(write_peer_inputs(dir, case, &mesh, &grid, &reference)?),
            None => None,
        };
        grids.push(InsideBenchGrid {
            mesh: case.mesh.name().into(),
            resolution: case.resolution,
            triangles: mesh.triangles.len(),
            dims: grid.dims,
            origin: grid.origin,
            voxel_size: grid.voxel,
            reference_method,
            reference_ms,
            obj: files.as_ref().map(|f| f.0.clone()),
            reference: files.map(|f| f.1),
        });
        for &directions in &config.directions {
            let params = InsideParams {
                resolution: Resolution::Longest(case.resolution),
                directions,
                ..Default::default()
            };
            // The first run compiles the pipeline (lavapipe compiles at first dispatch).
            voxelise(ctx, &mesh, &params)?;
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..config.runs {
                let v = voxelise(ctx, &mesh, &params)?;
                times.push(v.report.gpu_ms.unwrap_or(v.report.wall_ms));
                last = Some(v);
            }
            let Some(v) = last else { unreachable!("runs > 0") };
            let ours = v.votes.occupancy();
            let pass_ms = |f: fn(&LinePassTimes) -> Option<f64>| v.report.line_passes.iter().map(f).sum();
            let row = InsideBenchRow {
                method: "linesweep".into(),
                mesh: case.mesh.name().into(),
                triangles: mesh.triangles.len(),
                resolution: case.resolution,
                dims: grid.dims,
                directions,
                denominator: v.report.denominator,
                gpu_ms: median(times.clone()),
                gpu_ms_runs: times,
                wall_ms: v.report.wall_ms,
                bvh_build_ms: v.report.bvh_build_ms,
                rays: v.report.rays,
                samples: v.report.samples,
                slabs: v.report.slabs,
                agreement: agreement(&ours, &reference),
                differing_voxels: ours.iter().zip(&reference).filter(|(a, b)| a != b).count(),
                collect_ms: pass_ms(|p| p.collect_ms),
                vote_ms: pass_ms(|p| p.vote_ms),
                finish_ms: pass_ms(|p| p.finish_ms),
                hits: v.report.line_passes.iter().map(|p| p.hits).sum(),
            };
            progress(&row);
            rows.push(row);
        }
    }
    Ok(InsideBenchReport {
        device: ctx.summary.name.clone(),
        backend: ctx.summary.backend.clone(),
        driver: format!("{} {}", ctx.summary.driver, ctx.summary.driver_info),
        runs: config.runs,
        reference: "generalised winding number >= 0.5".into(),
        config: config.clone(),
        grids,
        rows,
    })
}
