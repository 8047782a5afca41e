//! `lscli inside`: inside-outside voxelisation of a triangle mesh.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use clap::{Args, ValueEnum};
use linesweep::GpuContext;
use linesweep::apps::inside::mesh::load_obj;
use linesweep::apps::inside::shapes::Builtin;
use linesweep::apps::inside::winding::{self, WindingMethod};
use linesweep::apps::inside::{
    InsideError, InsideParams, InsidePattern, Mesh, PreparedMesh, Resolution, VoxelGrid, agreement,
    voxelise_cpu_prepared, voxelise_prepared,
};
use linesweep::io::{NpyData, Raster, WriteOptions, write_npy, write_raster};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::Failure;
use crate::args::{check_count, clap_defaults, text_or_number};
use crate::session::{InputCache, InputKey, Session};

/// Inside-outside voxelisation of a triangle mesh by voting rays (thesis ch. 7). The same
/// struct holds a batch job's `inputs`, `params` and `out` (see [`crate::args`]).
#[derive(Debug, Clone, Args, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default, rename_all = "kebab-case")]
pub(crate) struct InsideArgs {
    /// Mesh: an OBJ file (all groups; polygons are triangulated). Without it, --mesh.
    input: Option<PathBuf>,
    /// Built-in mesh: open-octahedron, box-with-hole, torus, overlapping, torus-knot, holed-sphere.
    #[arg(long, default_value = "box-with-hole")]
    mesh: String,
    /// Voxels along the longest axis (N, cubic voxels) or per axis (NX,NY,NZ), padding included.
    #[arg(long, default_value = "128")]
    #[serde(deserialize_with = "text_or_number")]
    resolution: String,
    /// Voxels between the mesh's bounding box and the grid's border on every side.
    #[arg(long, default_value_t = 1)]
    padding: u32,
    /// Number of sweep directions.
    #[arg(long, default_value_t = 16)]
    directions: usize,
    /// Sweep pattern: rays through voxel centres (snap), or the thesis's rotated lattice.
    #[arg(long, value_enum, default_value_t = PatternArg::Snap)]
    pattern: PatternArg,
    /// Snap pattern: denominator of the direction slopes (1, 2, 4, 8, 16); default: the
    /// smallest giving enough distinct directions.
    #[arg(long)]
    denominator: Option<u32>,
    /// Uniform pattern: ray spacing and step, voxels.
    #[arg(long, default_value_t = 1.0)]
    spacing: f64,
    /// Trust the triangles' normals: a ray whose next hit contradicts its state does not vote.
    #[arg(long)]
    trust_normals: bool,
    /// Seed of the direction set.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Method: the line sweep, or the generalised winding number (the reference).
    #[arg(long, value_enum, default_value_t = MethodArg::Sweep)]
    method: MethodArg,
    /// Also evaluate this reference and report the voxel agreement.
    #[arg(long, value_enum)]
    compare: Option<CompareArg>,
    /// Run the sweep on the CPU reference executor instead of the GPU.
    #[arg(long)]
    cpu: bool,
    /// Occupancy output: uint8 .npy of shape (NZ, NY, NX), x fastest.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Inside-vote fraction (winding number for --method winding): float32 .npy, (NZ, NY, NX).
    #[arg(long)]
    insideness: Option<PathBuf>,
    /// Folder for three central cross sections of the insideness as PNG.
    #[arg(long)]
    slices: Option<PathBuf>,
    /// Print a JSON report.
    #[arg(long)]
    #[serde(skip)]
    pub(crate) json: bool,
}

impl Default for InsideArgs {
    fn default() -> Self {
        clap_defaults()
    }
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum PatternArg {
    Snap,
    Uniform,
}

#[derive(Debug, Clone, Copy, PartialEq, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum MethodArg {
    Sweep,
    Winding,
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum CompareArg {
    Winding,
}

fn usage(message: impl Into<String>) -> Failure {
    Failure { code: 2, message: message.into() }
}

fn runtime(e: impl std::fmt::Display) -> Failure {
    Failure { code: 1, message: e.to_string() }
}

impl From<InsideError> for Failure {
    fn from(e: InsideError) -> Self {
        match e {
            InsideError::Runtime(r) => r.into(),
            InsideError::Input(_) | InsideError::Sweep(_) => usage(e.to_string()),
            InsideError::Codegen(_) => runtime(e),
        }
    }
}

/// The most voxels a grid may have (1024^3: 4 GiB of votes on the host).
const MAX_VOXELS: u64 = 1 << 30;

fn params(args: &InsideArgs) -> Result<InsideParams, Failure> {
    check_count("--directions", args.directions)?;
    let resolution = Resolution::parse(&args.resolution)?;
    let voxels = match resolution {
        Resolution::Longest(n) => (n as u64).pow(3),
        Resolution::Dims(d) => d.iter().map(|&n| n as u64).product(),
    };
    if voxels > MAX_VOXELS {
        return Err(usage(format!("--resolution {} allows more than {MAX_VOXELS} voxels", args.resolution)));
    }
    let p = InsideParams {
        resolution,
        padding: args.padding,
        directions: args.directions,
        pattern: match args.pattern {
            PatternArg::Snap => InsidePattern::Snap { denominator: args.denominator },
            PatternArg::Uniform => InsidePattern::Uniform { grid: args.spacing },
        },
        trust_normals: args.trust_normals,
        seed: args.seed,
    };
    p.validate()?;
    Ok(p)
}

fn mesh_key(args: &InsideArgs) -> InputKey {
    match &args.input {
        Some(path) => InputKey::new("mesh", path, ""),
        None => InputKey::new("built-in mesh", Path::new(&args.mesh), ""),
    }
}

/// The key of the job's prepared mesh (cleaned, BVH built), derived from its mesh input.
fn prepared_key(args: &InsideArgs) -> InputKey {
    match &args.input {
        Some(path) => InputKey::derived("bvh", path),
        None => InputKey::derived("built-in bvh", Path::new(&args.mesh)),
    }
}

/// Whether the job reads the mesh itself (the winding number), not only its prepared form.
fn reads_mesh(args: &InsideArgs) -> bool {
    args.method == MethodArg::Winding || args.compare.is_some()
}

fn load_mesh(args: &InsideArgs, inputs: &mut InputCache) -> Result<Arc<Mesh>, Failure> {
    match &args.input {
        Some(path) => inputs.get(mesh_key(args), || Ok(load_obj(path)?)),
        None => {
            let b = Builtin::from_name(&args.mesh).ok_or_else(|| {
                let names: Vec<&str> = Builtin::ALL.iter().map(|b| b.name()).collect();
                usage(format!("unknown built-in mesh {:?}; choose one of {}", args.mesh, names.join(", ")))
            })?;
            inputs.get(mesh_key(args), || Ok(b.mesh()))
        }
    }
}

/// The mesh (where the job or the preparation needs it) and the prepared mesh of a sweep job,
/// with whether it came from the batch's cache.
type JobMesh = (Option<Arc<Mesh>>, Option<(Arc<PreparedMesh>, bool)>);

fn job_mesh(args: &InsideArgs, inputs: &mut InputCache) -> Result<JobMesh, Failure> {
    let sweep = args.method == MethodArg::Sweep;
    let kept = if sweep { inputs.cached::<PreparedMesh>(&prepared_key(args)) } else { None };
    let mesh = match (&kept, reads_mesh(args)) {
        (Some(_), false) => None,
        _ => Some(load_mesh(args, inputs)?),
    };
    let prepared = match (kept, &mesh) {
        (Some(p), _) => Some((p, true)),
        (None, Some(m)) if sweep => {
            Some((inputs.get(prepared_key(args), || Ok(PreparedMesh::new(m)?))?, false))
        }
        (None, _) => None,
    };
    Ok((mesh, prepared))
}

fn input_label(args: &InsideArgs) -> String {
    match &args.input {
        Some(path) => path.display().to_string(),
        None => {
            format!("built-in {}", Builtin::from_name(&args.mesh).map_or(args.mesh.as_str(), |b| b.name()))
        }
    }
}

impl InsideArgs {
    /// The decoded inputs this job reads (for the batch's input cache).
    pub(crate) fn input_keys(&self) -> Vec<InputKey> {
        let mut keys = Vec::new();
        if reads_mesh(self) {
            keys.push(mesh_key(self));
        }
        if self.method == MethodArg::Sweep {
            keys.push(prepared_key(self));
        }
        keys
    }

    /// The files this job writes (for `--slices`, the three cross sections).
    pub(crate) fn output_paths(&self) -> Vec<PathBuf> {
        let slices = self.slices.iter().flat_map(|d| SLICES.map(|name| d.join(name)));
        self.out.iter().chain(&self.insideness).cloned().chain(slices).collect()
    }

    /// Makes relative input paths relative to `inputs` and output paths to `outputs`.
    pub(crate) fn resolve_paths(&mut self, inputs: &Path, outputs: &Path) {
        if let Some(p) = &mut self.input {
            *p = inputs.join(&*p);
        }
        for p in [&mut self.out, &mut self.insideness, &mut self.slices].into_iter().flatten() {
            *p = outputs.join(&*p);
        }
    }
}

fn check_npy(path: &Option<PathBuf>, flag: &str) -> Result<(), Failure> {
    match path {
        Some(p) if !p.extension().is_some_and(|e| e.eq_ignore_ascii_case("npy")) => {
            Err(usage(format!("{flag} {} must be a .npy file", p.display())))
        }
        _ => Ok(()),
    }
}

/// The file names of the cross sections `--slices` writes.
const SLICES: [&str; 3] = ["slice_z.png", "slice_y.png", "slice_x.png"];

/// A cross section: file name, width, height and the value at pixel `(u, v)`.
type Cut<'a> = (&'static str, u32, u32, Box<dyn Fn(u32, u32) -> f32 + 'a>);

/// Three central cross sections (z, y, x) of `values` in [0, 1] as 8-bit PNGs in `dir`.
pub(crate) fn write_slices(dir: &Path, grid: &VoxelGrid, values: &[f32]) -> Result<Vec<String>, Failure> {
    let [nx, ny, nz] = grid.dims;
    let at = |x: u32, y: u32, z: u32| values[((z * ny + y) * nx + x) as usize].clamp(0.0, 1.0);
    let [z, y, x] = SLICES;
    let cuts: [Cut<'_>; 3] = [
        (z, nx, ny, Box::new(|u, v| at(u, ny - 1 - v, nz / 2))),
        (y, nx, nz, Box::new(|u, v| at(u, ny / 2, nz - 1 - v))),
        (x, ny, nz, Box::new(|u, v| at(nx / 2, u, nz - 1 - v))),
    ];
    let mut written = Vec::new();
    for (name, w, h, f) in cuts {
        let data = (0..h).flat_map(|v| (0..w).map(move |u| (u, v))).map(|(u, v)| f(u, v)).collect();
        let raster = Raster::new(w, h, 1, data).map_err(runtime)?;
        let path = dir.join(name);
        let options = WriteOptions { png_depth: linesweep::io::PngDepth::Eight };
        write_raster(&path, &raster, &options).map_err(runtime)?;
        written.push(path.display().to_string());
    }
    Ok(written)
}

/// Runs one `inside` job and returns its report.
pub(crate) fn execute(args: &InsideArgs, session: &mut Session) -> Result<Value, Failure> {
    let start = Instant::now();
    check_npy(&args.out, "--out")?;
    check_npy(&args.insideness, "--insideness")?;
    let p = params(args)?;
    let (mesh, prepared) = job_mesh(args, &mut session.inputs)?;
    let input = input_label(args);
    let ctx: Option<&GpuContext> = match (args.method, args.cpu) {
        (MethodArg::Sweep, false) => Some(session.gpu()?),
        _ => None,
    };
    let (grid, occupancy, insideness, run_report, method_label) = match (&prepared, &mesh) {
        (Some((prepared, _)), _) => {
            let v = match ctx {
                Some(ctx) => voxelise_prepared(ctx, prepared, &p)?,
                None => voxelise_cpu_prepared(prepared, &p)?,
            };
            let label = if ctx.is_some() { "sweep" } else { "sweep (CPU reference executor)" };
            (v.votes.grid, v.votes.occupancy(), v.votes.insideness(), Some(v.report), label.to_string())
        }
        (None, Some(mesh)) => {
            let (lo, hi) = mesh.cleaned()?.0.bounds();
            let grid = VoxelGrid::around(lo, hi, p.resolution, p.padding)?;
            let (w, method) = winding::reference(mesh, &grid)?;
            (grid, winding::occupancy(&w), w, None, format!("winding number ({})", method_name(method)))
        }
        (None, None) => return Err(runtime("internal error: neither the mesh nor its BVH was loaded")),
    };
    let compare = match (args.compare, &mesh) {
        (Some(CompareArg::Winding), Some(mesh)) => {
            let t = Instant::now();
            let (w, method) = winding::reference(mesh, &grid)?;
            let reference = winding::occupancy(&w);
            let differing = occupancy.iter().zip(&reference).filter(|(a, b)| a != b).count();
            Some(json!({
                "reference": format!("generalised winding number >= 0.5 ({})", method_name(method)),
                "agreement": agreement(&occupancy, &reference),
                "differing_voxels": differing,
                "reference_ms": t.elapsed().as_secs_f64() * 1e3,
            }))
        }
        _ => None,
    };
    let shape = [grid.dims[2] as u64, grid.dims[1] as u64, grid.dims[0] as u64];
    if let Some(path) = &args.out {
        write_npy(path, &shape, NpyData::U8(&occupancy)).map_err(runtime)?;
    }
    if let Some(path) = &args.insideness {
        write_npy(path, &shape, NpyData::F32(&insideness)).map_err(runtime)?;
    }
    let slices = match &args.slices {
        Some(dir) => Some(write_slices(dir, &grid, &insideness)?),
        None => None,
    };
    let inside_voxels = occupancy.iter().filter(|&&o| o == 1).count();
    let pass_ms: Vec<Option<f64>> = run_report
        .iter()
        .flat_map(|r| r.runs.iter().flat_map(|run| run.batches.iter().map(|b| b.sweep_ms)))
        .collect();
    let from_cache = prepared.as_ref().is_some_and(|(_, cached)| *cached);
    let key_path = prepared_key(args).path().display().to_string();
    let mut reused = Vec::new();
    if from_cache {
        reused.push(format!("bvh:{key_path}"));
    }
    if let Some(r) = &run_report {
        if r.reused.grid_bvh {
            reused.push(format!("grid-bvh:{key_path}"));
        }
        if r.reused.device_triangles {
            reused.push(format!("gpu-triangles:{key_path}"));
        }
        if r.reused.line_kernel {
            reused.push(format!("line-kernel:{key_path}"));
        }
    }
    let paid = |ms: f64| if from_cache { 0.0 } else { ms };
    let triangles = prepared.as_ref().map(|(p, _)| p.facts().input_triangles);
    let triangles = triangles.or(mesh.as_ref().map(|m| m.triangles.len()));
    Ok(json!({
        "app": "inside",
        "input": input,
        "method": method_label,
        "parameters": p,
        "triangles": triangles,
        "grid": { "dims": grid.dims, "shape_zyx": shape, "origin": grid.origin, "voxel_size": grid.voxel },
        "device": ctx.map(|c| c.summary.name.clone()).unwrap_or_else(|| "CPU".into()),
        "mesh": run_report.as_ref().map(|r| r.mesh),
        "bvh_build_ms": run_report.as_ref().map(|r| paid(r.bvh_build_ms)),
        "mesh_prepare_ms": run_report.as_ref().map(|r| paid(r.prepare_ms)),
        "bvh_map_ms": run_report.as_ref().map(|r| r.bvh_map_ms),
        "reused": reused,
        "bvh_nodes": run_report.as_ref().map(|r| r.bvh_nodes),
        "denominator": run_report.as_ref().and_then(|r| r.denominator),
        "rays": run_report.as_ref().map(|r| r.rays),
        "samples": run_report.as_ref().map(|r| r.samples),
        "slabs": run_report.as_ref().map(|r| r.slabs),
        "sweep_pass_ms": pass_ms,
        "line_passes": run_report.as_ref().map(|r| &r.line_passes),
        "gpu_ms": run_report.as_ref().and_then(|r| r.gpu_ms),
        "inside_voxels": inside_voxels,
        "compare": compare,
        "outputs": { "occupancy": args.out, "insideness": args.insideness, "slices": slices },
        "wall_ms": start.elapsed().as_secs_f64() * 1e3,
    }))
}

/// The text summary of an `inside` report.
pub(crate) fn print_summary(report: &Value) {
    let dims = &report["grid"]["dims"];
    println!(
        "inside: {}, {} triangles, {}x{}x{} voxels, {} on {}: GPU {} ms, {} voxels inside",
        report["input"].as_str().unwrap_or("?"),
        report["triangles"],
        dims[0],
        dims[1],
        dims[2],
        report["method"].as_str().unwrap_or("?"),
        report["device"].as_str().unwrap_or("?"),
        report["gpu_ms"].as_f64().map(|m| format!("{m:.1}")).unwrap_or_else(|| "-".into()),
        report["inside_voxels"],
    );
    if let Some(c) = report["compare"].as_object() {
        println!(
            "vs {}: agreement {:.6} ({} voxels differ)",
            c["reference"].as_str().unwrap_or(""),
            c["agreement"],
            c["differing_voxels"]
        );
    }
}

fn method_name(m: WindingMethod) -> &'static str {
    match m {
        WindingMethod::Crossings => "signed crossings, closed oriented mesh",
        WindingMethod::SolidAngles => "solid angles",
    }
}
