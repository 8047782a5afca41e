//! `lscli demo`: the demonstration kernels on built-in scenes, checked against the CPU
//! reference executor. Without a GPU adapter the CPU reference runs alone, with a message.

use std::path::Path;
use std::time::Instant;

use linesweep::apps::ao::brute::{brute, brute_cpu, uniform_azimuths};
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{AoParams, normals_from_depth, sweep as ao_sweep, sweep_cpu};
use linesweep::apps::inpaint::laplace::{LaplaceOptions, solve};
use linesweep::apps::inpaint::{InpaintParams, compare, inpaint, inpaint_cpu};
use linesweep::apps::inside::shapes::Builtin;
use linesweep::apps::inside::winding;
use linesweep::apps::inside::{InsideParams, Resolution, voxelise, voxelise_cpu};
use linesweep::core::cpu::{run_direct, run_two_pass};
use linesweep::core::pattern::{PatternKind, StorageLayout, SweepPattern, build_patterns};
use linesweep::core::plan::{PlanLimits, SweepPlan};
use linesweep::core::{CellGrid, DirectionSet, SpreadOptions};
use linesweep::demos::running_max::{MaxOverDirections, RunningMax};
use linesweep::demos::sample_count::{AddU32, SampleCount};
use linesweep::io::{Raster, WriteOptions, write_raster};
use linesweep::wgsl::AtomicAddU32;
use linesweep::wgsl::kernel::{self, KernelOptions};
use linesweep::{GpuContext, RunReport, SweepJob, run};
use serde::Serialize;

use crate::Failure;
use crate::args::Verbosity;
use crate::output::write_atomically;

/// Binding budget of the CPU-only fallback (lavapipe's limit, so plans look alike).
const CPU_BUDGET: u64 = 128 << 20;

/// One demonstration run and its check against the CPU reference.
#[derive(Debug, Serialize)]
struct DemoEntry {
    name: String,
    pattern: &'static str,
    /// Largest |GPU - CPU| (running max) or number of differing cells (sample count);
    /// `None` without a GPU.
    gpu_vs_cpu: Option<f64>,
    cpu_ms: f64,
    gpu: Option<RunReport>,
    /// Accuracy against the application's independent reference, where it has one.
    accuracy: Option<Accuracy>,
}

/// An application's error against its reference.
#[derive(Debug, Serialize)]
struct Accuracy {
    reference: String,
    /// Root-mean-square error (continuous outputs).
    #[serde(skip_serializing_if = "Option::is_none")]
    rmse: Option<f64>,
    /// Fraction of cells that agree (binary outputs).
    #[serde(skip_serializing_if = "Option::is_none")]
    agreement: Option<f64>,
    picture: String,
}

/// The whole demo report.
#[derive(Debug, Serialize)]
struct DemoReport {
    device: String,
    entries: Vec<DemoEntry>,
}

fn bad(e: impl std::fmt::Display) -> Failure {
    Failure { code: 2, message: e.to_string() }
}

/// A smooth test field: a sum of sines over the cell coordinates.
fn scene(grid: &CellGrid) -> Vec<f32> {
    (0..grid.len())
        .map(|i| {
            let c = grid.coords(i);
            let s: f64 =
                c.iter().enumerate().map(|(a, &x)| (x as f64 * (0.05 + 0.02 * a as f64)).sin()).sum();
            (s / grid.dim() as f64) as f32
        })
        .collect()
}

/// The grid and SnapToGrid patterns of a demo scene.
fn setup(dims: Vec<u32>, directions: usize) -> Result<(CellGrid, Vec<SweepPattern>), Failure> {
    let grid = CellGrid::new(dims).map_err(bad)?;
    let dirs = DirectionSet::spread(grid.dim(), directions, &SpreadOptions::default())
        .map_err(bad)?
        .ordered_for_batches();
    let kind = PatternKind::SnapToGrid { spacing: 1 };
    let patterns =
        build_patterns(&grid, &grid.space(), &dirs, kind, StorageLayout::Contiguous).map_err(bad)?;
    Ok((grid, patterns))
}

fn limits(ctx: Option<&GpuContext>) -> PlanLimits {
    ctx.map(GpuContext::plan_limits).unwrap_or(PlanLimits::binding(CPU_BUDGET))
}

fn running_max(ctx: Option<&GpuContext>, dims: Vec<u32>, directions: usize) -> Result<DemoEntry, Failure> {
    let (grid, patterns) = setup(dims, directions)?;
    let plan = SweepPlan::new(&patterns, 4, limits(ctx)).map_err(bad)?;
    let field = scene(&grid);
    let condenser = RunningMax { grid: &grid, field: &field };
    let t = Instant::now();
    let cpu = run_two_pass(&grid, &patterns, &plan, &condenser, &MaxOverDirections);
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let (gpu, gpu_vs_cpu) = match ctx {
        Some(ctx) => {
            let k = kernel::two_pass(KernelOptions::new(grid.dim()), &condenser, &MaxOverDirections)
                .map_err(bad)?;
            let inputs: [&[u8]; 1] = [bytemuck::cast_slice(&field)];
            let out =
                run(ctx, &k, &SweepJob { grid: &grid, patterns: &patterns, plan: &plan, inputs: &inputs })?;
            let err =
                out.values_f32().iter().zip(&cpu).map(|(g, c)| (*g as f64 - c).abs()).fold(0.0, f64::max);
            (Some(out.report), Some(err))
        }
        None => (None, None),
    };
    Ok(DemoEntry {
        accuracy: None,
        name: format!("running max {}-D", grid.dim()),
        pattern: "snap-to-grid",
        gpu_vs_cpu,
        cpu_ms,
        gpu,
    })
}

fn sample_count(ctx: Option<&GpuContext>, dims: Vec<u32>, directions: usize) -> Result<DemoEntry, Failure> {
    let (grid, patterns) = setup(dims, directions)?;
    let plan = SweepPlan::new(&patterns, 0, limits(ctx)).map_err(bad)?;
    let condenser = SampleCount::new(&grid, &patterns);
    let t = Instant::now();
    let mut cpu = vec![0u32; grid.len()];
    run_direct(&grid, &patterns, &plan, &condenser, &AddU32, &mut cpu);
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let expected = ((directions as u32) << 16) | directions as u32;
    if let Some(cell) = cpu.iter().position(|&c| c != expected) {
        return Err(Failure { code: 1, message: format!("CPU coverage check failed at cell {cell}") });
    }
    let (gpu, gpu_vs_cpu) = match ctx {
        Some(ctx) => {
            let k = kernel::direct(KernelOptions::new(grid.dim()), &condenser, &AtomicAddU32).map_err(bad)?;
            let out = run(ctx, &k, &SweepJob { grid: &grid, patterns: &patterns, plan: &plan, inputs: &[] })?;
            let differing = out.words_u32().iter().zip(&cpu).filter(|(g, c)| g != c).count();
            (Some(out.report), Some(differing as f64))
        }
        None => (None, None),
    };
    Ok(DemoEntry {
        accuracy: None,
        name: format!("sample count {}-D", grid.dim()),
        pattern: "snap-to-grid",
        gpu_vs_cpu,
        cpu_ms,
        gpu,
    })
}

/// Line-sweep AO of the built-in depth scene: GPU vs CPU twin, error against the 64-azimuth
/// brute-force integral, and the picture `ao.png` in `out`; with `normals`, from the scene's
/// central-difference normals (`ao_normals.png`).
fn ambient_obscurance(ctx: Option<&GpuContext>, out: &Path, normals: bool) -> Result<DemoEntry, Failure> {
    let depth = builtin_scene(256, 256);
    let mut params = AoParams::default();
    if normals {
        let n = normals_from_depth(&depth, params.camera, params.no_geometry_below());
        params.normals = Some(std::sync::Arc::new(n));
    }
    let t = Instant::now();
    let cpu = sweep_cpu(&depth, &params)?;
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let azimuths = uniform_azimuths(64, 1.0);
    let (ao, gpu, gpu_vs_cpu, reference) = match ctx {
        Some(ctx) => {
            let run = ao_sweep(ctx, &depth, &params)?;
            let diff = run.ao.iter().zip(&cpu).map(|(g, c)| (g - c).abs() as f64).fold(0.0, f64::max);
            let reference = brute(ctx, &depth, &params, &azimuths)?.ao;
            (run.ao, Some(run.report), Some(diff), reference)
        }
        None => {
            let reference = brute_cpu(&depth, &params, &azimuths)?;
            (cpu, None, None, reference)
        }
    };
    let rmse = (ao.iter().zip(&reference).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>()
        / ao.len() as f64)
        .sqrt();
    let picture = out.join(if normals { "ao_normals.png" } else { "ao.png" });
    let raster = Raster::new(depth.width, depth.height, 1, ao)
        .map_err(|e| Failure { code: 1, message: e.to_string() })?;
    write_raster(&picture, &raster, &WriteOptions::default())
        .map_err(|e| Failure { code: 1, message: e.to_string() })?;
    Ok(DemoEntry {
        name: if normals { "ambient obscurance, normals" } else { "ambient obscurance" }.into(),
        pattern: "snap-to-grid",
        gpu_vs_cpu,
        cpu_ms,
        gpu,
        accuracy: Some(Accuracy {
            reference: "brute-force integral, 64 azimuths".into(),
            rmse: Some(rmse),
            agreement: None,
            picture: picture.display().to_string(),
        }),
    })
}

/// Two-sided line-sweep inpainting of the built-in scene (32 directions): GPU vs CPU twin,
/// error against the exact Laplace solution over the unknown pixels, and the picture
/// `inpaint.png` in `out`.
fn diffusion_inpainting(ctx: Option<&GpuContext>, out: &Path) -> Result<DemoEntry, Failure> {
    let (image, mask) = linesweep::apps::inpaint::scene::builtin_scene(256, 192);
    let params = InpaintParams { directions: 32, ..Default::default() };
    let t = Instant::now();
    let cpu = inpaint_cpu(&image, &mask, &params)?.image;
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let (result, gpu, gpu_vs_cpu) = match ctx {
        Some(ctx) => {
            let run = inpaint(ctx, &image, &mask, &params)?;
            let diff =
                run.image.data.iter().zip(&cpu.data).map(|(g, c)| (g - c).abs() as f64).fold(0.0, f64::max);
            (run.image, run.report.runs.into_iter().next(), Some(diff))
        }
        None => (cpu, None, None),
    };
    let reference = solve(&image, &mask, &LaplaceOptions::default())?.image;
    let rmse = compare(&result, &reference, &mask)?.rmse;
    let picture = out.join("inpaint.png");
    write_raster(&picture, &result, &WriteOptions::default())
        .map_err(|e| Failure { code: 1, message: e.to_string() })?;
    Ok(DemoEntry {
        name: "inpainting".into(),
        pattern: "snap-to-grid",
        gpu_vs_cpu,
        cpu_ms,
        gpu,
        accuracy: Some(Accuracy {
            reference: "exact discrete Laplace solution".into(),
            rmse: Some(rmse),
            agreement: None,
            picture: picture.display().to_string(),
        }),
    })
}

/// Inside-outside voxelisation of the built-in box with a hole (64^3, 12 directions): GPU vs
/// CPU twin (voxels whose votes differ), agreement with the winding number, and the central
/// cross sections `slice_[xyz].png` in `out/inside`.
fn inside_outside(ctx: Option<&GpuContext>, out: &Path) -> Result<DemoEntry, Failure> {
    let mesh = Builtin::BoxWithHole.mesh();
    let params = InsideParams { resolution: Resolution::Longest(64), directions: 12, ..Default::default() };
    let t = Instant::now();
    let cpu = voxelise_cpu(&mesh, &params)?;
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let (votes, gpu, gpu_vs_cpu) = match ctx {
        Some(ctx) => {
            let run = voxelise(ctx, &mesh, &params)?;
            let differ = run.votes.packed.iter().zip(&cpu.votes.packed).filter(|(a, b)| a != b).count();
            (run.votes, run.report.runs.into_iter().next(), Some(differ as f64))
        }
        None => (cpu.votes, None, None),
    };
    let (w, _) = winding::reference(&mesh, &votes.grid)?;
    let agreement = linesweep::apps::inside::agreement(&votes.occupancy(), &winding::occupancy(&w));
    let slices = crate::inside::write_slices(&out.join("inside"), &votes.grid, &votes.insideness())?;
    Ok(DemoEntry {
        name: "inside (box with hole)".into(),
        pattern: "snap-to-grid",
        gpu_vs_cpu,
        cpu_ms,
        gpu,
        accuracy: Some(Accuracy {
            reference: "generalised winding number >= 0.5".into(),
            rmse: None,
            agreement: Some(agreement),
            picture: slices.join(", "),
        }),
    })
}

fn ms(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into())
}

/// Runs the demonstrations, prints a table and writes `demo.json` into `out`.
pub(crate) fn run_demo(out: &Path, json: bool, verbosity: Verbosity) -> Result<(), Failure> {
    let ctx = match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            eprintln!("lscli: {e}; running the CPU reference executor only");
            None
        }
    };
    let ctx = ctx.as_ref();
    let entries = vec![
        running_max(ctx, vec![256, 256], 32)?,
        running_max(ctx, vec![64, 64, 64], 16)?,
        sample_count(ctx, vec![64, 64, 64], 16)?,
        ambient_obscurance(ctx, out, false)?,
        ambient_obscurance(ctx, out, true)?,
        diffusion_inpainting(ctx, out)?,
        inside_outside(ctx, out)?,
    ];
    let device = ctx
        .map(|c| format!("{} ({})", c.summary.name, c.summary.backend))
        .unwrap_or_else(|| "CPU reference".into());
    let report = DemoReport { device, entries };
    let text =
        serde_json::to_string_pretty(&report).map_err(|e| Failure { code: 1, message: e.to_string() })?;
    write_atomically(&out.join("demo.json"), text.as_bytes())?;
    if json {
        println!("{text}");
    } else if verbosity.text() {
        print_table(&report);
        println!("report: {}", out.join("demo.json").display());
    }
    let worst = report.entries.iter().filter_map(|e| e.gpu_vs_cpu).fold(0.0, f64::max);
    if worst > 1e-5 {
        return Err(Failure { code: 1, message: format!("GPU and CPU disagree (worst {worst})") });
    }
    Ok(())
}

fn print_table(report: &DemoReport) {
    println!("device: {}", report.device);
    println!(
        "{:<18} {:>5} {:>9} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10}  gpu vs cpu",
        "kernel", "dirs", "rays", "batches", "sweep ms", "gather ms", "gpu ms", "wall ms", "cpu ms"
    );
    for e in &report.entries {
        let r = e.gpu.as_ref();
        let sweep = r.and_then(|r| r.batches.iter().map(|b| b.sweep_ms).sum::<Option<f64>>());
        let gather = r.and_then(|r| r.batches.iter().map(|b| b.gather_ms).sum::<Option<f64>>());
        let counts_cells = e.name.starts_with("sample count") || e.name.starts_with("inside");
        let mut check = match (e.gpu_vs_cpu, counts_cells) {
            (Some(d), true) => format!("{d} cells differ"),
            (Some(d), false) => format!("max |diff| {d:.1e}"),
            (None, _) => "no GPU".into(),
        };
        if let Some(a) = &e.accuracy {
            let error = match (a.rmse, a.agreement) {
                (Some(r), _) => format!("RMSE {r:.4}"),
                (None, Some(g)) => format!("agreement {g:.6}"),
                (None, None) => String::new(),
            };
            check.push_str(&format!("; {error} vs {} ({})", a.reference, a.picture));
        }
        println!(
            "{:<18} {:>5} {:>9} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10.1}  {check}",
            e.name,
            r.map_or(0, |r| r.directions),
            r.map_or(0, |r| r.rays),
            r.map_or(0, |r| r.batches.len()),
            ms(sweep),
            ms(gather),
            ms(r.and_then(|r| r.gpu_ms)),
            ms(r.map(|r| r.wall_ms)),
            e.cpu_ms
        );
    }
}
