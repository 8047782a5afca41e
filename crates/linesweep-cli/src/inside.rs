//! `lscli inside`: inside-outside voxelisation of a triangle mesh.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use linesweep::GpuContext;
use linesweep::apps::inside::mesh::load_obj;
use linesweep::apps::inside::shapes::Builtin;
use linesweep::apps::inside::winding::{self, WindingMethod};
use linesweep::apps::inside::{
    InsideError, InsideParams, InsidePattern, Mesh, Resolution, VoxelGrid, agreement, voxelise, voxelise_cpu,
};
use linesweep::io::{NpyData, Raster, WriteOptions, write_npy, write_raster};
use serde_json::json;

use crate::Failure;

/// Inside-outside voxelisation of a triangle mesh by voting rays (thesis ch. 7).
#[derive(Debug, Args)]
pub(crate) struct InsideArgs {
    /// Mesh: an OBJ file (all groups; polygons are triangulated). Without it, --mesh.
    input: Option<PathBuf>,
    /// Built-in mesh: open-octahedron, box-with-hole, torus, overlapping, torus-knot, holed-sphere.
    #[arg(long, default_value = "box-with-hole")]
    mesh: String,
    /// Voxels along the longest axis (N, cubic voxels) or per axis (NX,NY,NZ), padding included.
    #[arg(long, default_value = "128")]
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
    json: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum PatternArg {
    Snap,
    Uniform,
}

#[derive(Debug, Clone, Copy, PartialEq, ValueEnum)]
enum MethodArg {
    Sweep,
    Winding,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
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

fn params(args: &InsideArgs) -> Result<InsideParams, Failure> {
    let p = InsideParams {
        resolution: Resolution::parse(&args.resolution)?,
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

fn load_mesh(args: &InsideArgs) -> Result<(Mesh, String), Failure> {
    match &args.input {
        Some(path) => Ok((load_obj(path)?, path.display().to_string())),
        None => {
            let b = Builtin::from_name(&args.mesh).ok_or_else(|| {
                let names: Vec<&str> = Builtin::ALL.iter().map(|b| b.name()).collect();
                usage(format!("unknown built-in mesh {:?}; choose one of {}", args.mesh, names.join(", ")))
            })?;
            Ok((b.mesh(), format!("built-in {}", b.name())))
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

/// A cross section: file name, width, height and the value at pixel `(u, v)`.
type Cut<'a> = (&'static str, u32, u32, Box<dyn Fn(u32, u32) -> f32 + 'a>);

/// Three central cross sections (z, y, x) of `values` in [0, 1] as 8-bit PNGs in `dir`.
pub(crate) fn write_slices(dir: &Path, grid: &VoxelGrid, values: &[f32]) -> Result<Vec<String>, Failure> {
    let [nx, ny, nz] = grid.dims;
    let at = |x: u32, y: u32, z: u32| values[((z * ny + y) * nx + x) as usize].clamp(0.0, 1.0);
    let cuts: [Cut<'_>; 3] = [
        ("slice_z.png", nx, ny, Box::new(|u, v| at(u, ny - 1 - v, nz / 2))),
        ("slice_y.png", nx, nz, Box::new(|u, v| at(u, ny / 2, nz - 1 - v))),
        ("slice_x.png", ny, nz, Box::new(|u, v| at(nx / 2, u, nz - 1 - v))),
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

/// Runs `lscli inside`.
pub(crate) fn run(args: &InsideArgs) -> Result<(), Failure> {
    let start = Instant::now();
    check_npy(&args.out, "--out")?;
    check_npy(&args.insideness, "--insideness")?;
    let p = params(args)?;
    let (mesh, input) = load_mesh(args)?;
    let ctx = match (args.method, args.cpu) {
        (MethodArg::Sweep, false) => Some(GpuContext::new()?),
        _ => None,
    };
    let (grid, occupancy, insideness, run_report, method_label) = match args.method {
        MethodArg::Sweep => {
            let v = match &ctx {
                Some(ctx) => voxelise(ctx, &mesh, &p)?,
                None => voxelise_cpu(&mesh, &p)?,
            };
            let label = if ctx.is_some() { "sweep" } else { "sweep (CPU reference executor)" };
            (v.votes.grid, v.votes.occupancy(), v.votes.insideness(), Some(v.report), label.to_string())
        }
        MethodArg::Winding => {
            let (lo, hi) = mesh.cleaned()?.0.bounds();
            let grid = VoxelGrid::around(lo, hi, p.resolution, p.padding)?;
            let (w, method) = winding::reference(&mesh, &grid)?;
            (grid, winding::occupancy(&w), w, None, format!("winding number ({})", method_name(method)))
        }
    };
    let compare = match args.compare {
        Some(CompareArg::Winding) => {
            let t = Instant::now();
            let (w, method) = winding::reference(&mesh, &grid)?;
            let reference = winding::occupancy(&w);
            let differing = occupancy.iter().zip(&reference).filter(|(a, b)| a != b).count();
            Some(json!({
                "reference": format!("generalised winding number >= 0.5 ({})", method_name(method)),
                "agreement": agreement(&occupancy, &reference),
                "differing_voxels": differing,
                "reference_ms": t.elapsed().as_secs_f64() * 1e3,
            }))
        }
        None => None,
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
    let report = json!({
        "app": "inside",
        "input": input,
        "method": method_label,
        "parameters": p,
        "triangles": mesh.triangles.len(),
        "grid": { "dims": grid.dims, "shape_zyx": shape, "origin": grid.origin, "voxel_size": grid.voxel },
        "device": ctx.as_ref().map(|c| c.summary.name.clone()).unwrap_or_else(|| "CPU".into()),
        "mesh": run_report.as_ref().map(|r| r.mesh),
        "bvh_build_ms": run_report.as_ref().map(|r| r.bvh_build_ms),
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
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report).map_err(runtime)?);
    } else {
        println!(
            "inside: {input}, {} triangles, {}x{}x{} voxels, {method_label} on {}: GPU {} ms, {inside_voxels} voxels inside",
            mesh.triangles.len(),
            grid.dims[0],
            grid.dims[1],
            grid.dims[2],
            report["device"].as_str().unwrap_or("?"),
            report["gpu_ms"].as_f64().map(|m| format!("{m:.1}")).unwrap_or_else(|| "-".into()),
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
    Ok(())
}

fn method_name(m: WindingMethod) -> &'static str {
    match m {
        WindingMethod::Crossings => "signed crossings, closed oriented mesh",
        WindingMethod::SolidAngles => "solid angles",
    }
}
