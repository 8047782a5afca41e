//! `lscli demo`: the demonstration kernels on built-in scenes, checked against the CPU
//! reference executor.

use std::path::Path;
use std::time::Instant;

use linesweep::core::cpu::{run_direct, run_two_pass};
use linesweep::core::pattern::{PatternKind, StorageLayout, build_patterns};
use linesweep::core::plan::SweepPlan;
use linesweep::core::{CellGrid, DirectionSet, SpreadOptions};
use linesweep::demos::running_max::{MaxOverDirections, RunningMax};
use linesweep::demos::sample_count::{AddU32, SampleCount};
use linesweep::wgsl::AtomicAddU32;
use linesweep::wgsl::kernel::{self, KernelOptions};
use linesweep::{GpuContext, RunReport, SweepJob, run};
use serde::Serialize;

use crate::Failure;
use crate::output::write_atomically;

/// One demonstration run and its check against the CPU reference.
#[derive(Debug, Serialize)]
struct DemoEntry {
    name: String,
    pattern: &'static str,
    max_error_vs_cpu: f64,
    cpu_ms: f64,
    run: RunReport,
}

fn bad(e: impl std::fmt::Display) -> Failure {
    Failure { code: 2, message: e.to_string() }
}

/// A smooth test field: a sum of sines over the cell coordinates.
fn scene(grid: &CellGrid) -> Vec<f32> {
    (0..grid.len())
        .map(|i| {
            let c = grid.coords(i);
            let s: f64 = c.iter().enumerate().map(|(a, &x)| (x as f64 * (0.05 + 0.02 * a as f64)).sin()).sum();
            (s / grid.dim() as f64) as f32
        })
        .collect()
}

fn running_max(ctx: &GpuContext, dims: Vec<u32>, directions: usize) -> Result<DemoEntry, Failure> {
    let grid = CellGrid::new(dims).map_err(bad)?;
    let dirs = DirectionSet::spread(grid.dim(), directions, &SpreadOptions::default()).map_err(bad)?.ordered_for_batches();
    let patterns = build_patterns(&grid, &grid.space(), &dirs, PatternKind::SnapToGrid { spacing: 1 }, StorageLayout::Contiguous)
        .map_err(bad)?;
    let plan = SweepPlan::new(&patterns, 4, ctx.plan_limits()).map_err(bad)?;
    let field = scene(&grid);
    let condenser = RunningMax { grid: &grid, field: &field };
    let k = kernel::two_pass(KernelOptions::new(grid.dim()), &condenser, &MaxOverDirections).map_err(bad)?;
    let out = run(ctx, &k, &SweepJob { grid: &grid, patterns: &patterns, plan: &plan, inputs: &[bytemuck::cast_slice(&field)] })?;
    let t = Instant::now();
    let cpu = run_two_pass(&grid, &patterns, &plan, &condenser, &MaxOverDirections);
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let err = out.values_f32().iter().zip(&cpu).map(|(g, c)| (*g as f64 - c).abs()).fold(0.0, f64::max);
    Ok(DemoEntry { name: format!("running max {}-D", grid.dim()), pattern: "snap-to-grid", max_error_vs_cpu: err, cpu_ms, run: out.report })
}

fn sample_count(ctx: &GpuContext, dims: Vec<u32>, directions: usize) -> Result<DemoEntry, Failure> {
    let grid = CellGrid::new(dims).map_err(bad)?;
    let dirs = DirectionSet::spread(grid.dim(), directions, &SpreadOptions::default()).map_err(bad)?;
    let patterns = build_patterns(&grid, &grid.space(), &dirs, PatternKind::SnapToGrid { spacing: 1 }, StorageLayout::Contiguous)
        .map_err(bad)?;
    let plan = SweepPlan::new(&patterns, 0, ctx.plan_limits()).map_err(bad)?;
    let condenser = SampleCount { grid: &grid, patterns: &patterns };
    let k = kernel::direct(KernelOptions::new(grid.dim()), &condenser, &AtomicAddU32).map_err(bad)?;
    let out = run(ctx, &k, &SweepJob { grid: &grid, patterns: &patterns, plan: &plan, inputs: &[] })?;
    let t = Instant::now();
    let mut cpu = vec![0u32; grid.len()];
    run_direct(&grid, &patterns, &plan, &condenser, &AddU32, &mut cpu);
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let mismatches = out.words_u32().iter().zip(&cpu).filter(|(g, c)| g != c).count();
    Ok(DemoEntry {
        name: format!("sample count {}-D", grid.dim()),
        pattern: "snap-to-grid",
        max_error_vs_cpu: mismatches as f64,
        cpu_ms,
        run: out.report,
    })
}

fn ms(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into())
}

/// Runs the demonstrations, prints a table and writes `demo.json` into `out`.
pub(crate) fn run_demo(out: &Path, json: bool) -> Result<(), Failure> {
    let ctx = GpuContext::new()?;
    let entries = vec![
        running_max(&ctx, vec![256, 256], 32)?,
        running_max(&ctx, vec![64, 64, 64], 16)?,
        sample_count(&ctx, vec![64, 64, 64], 16)?,
    ];
    let report = serde_json::to_string_pretty(&entries).map_err(|e| Failure { code: 1, message: e.to_string() })?;
    write_atomically(&out.join("demo.json"), report.as_bytes())?;
    if json {
        println!("{report}");
        return Ok(());
    }
    println!("device: {} ({})", ctx.summary.name, ctx.summary.backend);
    println!("{:<20} {:>5} {:>10} {:>9} {:>10} {:>10} {:>10} {:>9} {:>12}", "kernel", "dirs", "rays", "batches", "sweep ms", "gather ms", "gpu ms", "wall ms", "max |gpu-cpu|");
    for e in &entries {
        let r = &e.run;
        let sweep: Option<f64> = r.batches.iter().map(|b| b.sweep_ms).sum();
        let gather: Option<f64> = r.batches.iter().map(|b| b.gather_ms).sum();
        println!(
            "{:<20} {:>5} {:>10} {:>9} {:>10} {:>10} {:>10} {:>9.1} {:>12.2e}",
            e.name, r.directions, r.rays, r.batches.len(), ms(sweep), ms(gather), ms(r.gpu_ms), r.wall_ms, e.max_error_vs_cpu
        );
    }
    println!("(sample count: error column is the number of cells that differ; report in {})", out.join("demo.json").display());
    let worst = entries.iter().map(|e| e.max_error_vs_cpu).fold(0.0, f64::max);
    if worst > 1e-5 {
        return Err(Failure { code: 1, message: format!("GPU and CPU disagree by {worst}") });
    }
    Ok(())
}

