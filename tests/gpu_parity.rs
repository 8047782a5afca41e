//! GPU vs CPU reference executor: the demonstration kernels must agree exactly (integers) or
//! within 1e-5 (floats), in 2, 3 and 5 dimensions, single- and multi-batch.

mod common;

use linesweep::core::cpu::{run_direct, run_two_pass};
use linesweep::core::pattern::{PatternKind, StorageLayout, SweepPattern, build_patterns};
use linesweep::core::plan::{PlanLimits, SweepPlan};
use linesweep::core::{CellGrid, DirectionSet, SpreadOptions};
use linesweep::demos::running_max::{MaxOverDirections, RunningMax};
use linesweep::demos::sample_count::{AddU32, SampleCount};
use linesweep::wgsl::AtomicAddU32;
use linesweep::wgsl::kernel::{self, KernelOptions};
use linesweep::{SweepJob, run};

fn field(grid: &CellGrid) -> Vec<f32> {
    (0..grid.len())
        .map(|i| {
            let c = grid.coords(i);
            let s: f64 =
                c.iter().enumerate().map(|(a, &x)| ((x as f64) * (0.37 + 0.11 * a as f64)).sin()).sum();
            (s / grid.dim() as f64) as f32
        })
        .collect()
}

fn patterns(grid: &CellGrid, count: usize, kind: PatternKind, layout: StorageLayout) -> Vec<SweepPattern> {
    let dirs = DirectionSet::spread(grid.dim(), count, &SpreadOptions { jitter: 0.5, ..Default::default() })
        .unwrap()
        .ordered_for_batches();
    build_patterns(grid, &grid.space(), &dirs, kind, layout).unwrap()
}

/// Cells whose Uniform-pattern lookup could round differently in f32 and f64: some
/// direction's projected coordinate lies within `eps` of a rounding tie.
fn ambiguous_cells(grid: &CellGrid, patterns: &[SweepPattern], eps: f64) -> Vec<bool> {
    (0..grid.len())
        .map(|cell| {
            let centre: Vec<f64> = grid.coords(cell).iter().map(|&c| c as f64 + 0.5).collect();
            patterns
                .iter()
                .any(|p| p.project(&centre).iter().any(|x| ((x + 0.5) - (x + 0.5).round()).abs() < eps))
        })
        .collect()
}

fn check_running_max(
    dims: Vec<u32>,
    count: usize,
    kind: PatternKind,
    layout: StorageLayout,
    budget: Option<u64>,
    segment_steps: u32,
) {
    let Some(ctx) = common::gpu() else { return };
    let grid = CellGrid::new(dims).unwrap();
    let pats = patterns(&grid, count, kind, layout);
    let limits = budget.map(PlanLimits::binding).unwrap_or_else(|| ctx.plan_limits());
    let plan = SweepPlan::new(&pats, 4, limits).unwrap();
    if budget.is_some() {
        assert!(plan.batches.len() > 1, "budget must force several batches");
    }
    let values = field(&grid);
    let condenser = RunningMax { grid: &grid, field: &values };
    let options = KernelOptions::new(grid.dim()).with_segments(segment_steps);
    let k = kernel::two_pass(options, &condenser, &MaxOverDirections).unwrap();
    let out = run(
        &ctx,
        &k,
        &SweepJob { grid: &grid, patterns: &pats, plan: &plan, inputs: &[bytemuck::cast_slice(&values)] },
    )
    .unwrap();
    if budget.is_some_and(|b| grid.len() as u64 * 4 > b) {
        assert!(out.report.cell_chunks > 1, "budget must split the gather");
    }
    let gpu = out.values_f32();
    let cpu = run_two_pass(&grid, &pats, &plan, &condenser, &MaxOverDirections);
    let skip = match kind {
        PatternKind::Uniform { .. } => ambiguous_cells(&grid, &pats, 1e-4),
        PatternKind::SnapToGrid { .. } => vec![false; grid.len()],
    };
    let mut compared = 0;
    for cell in 0..grid.len() {
        if skip[cell] {
            continue;
        }
        compared += 1;
        assert!(
            (gpu[cell] as f64 - cpu[cell]).abs() <= 1e-5,
            "cell {cell}: gpu {} cpu {}",
            gpu[cell],
            cpu[cell]
        );
    }
    assert!(compared * 100 >= grid.len() * 95, "only {compared} of {} cells compared", grid.len());
}

#[test]
fn running_max_2d_snap() {
    check_running_max(
        vec![61, 47],
        16,
        PatternKind::SnapToGrid { spacing: 1 },
        StorageLayout::Contiguous,
        None,
        0,
    );
}

#[test]
fn running_max_2d_snap_interleaved_spacing_2() {
    check_running_max(
        vec![40, 33],
        8,
        PatternKind::SnapToGrid { spacing: 2 },
        StorageLayout::Interleaved { width: 32 },
        None,
        0,
    );
}

#[test]
fn running_max_3d_snap_many_batches() {
    check_running_max(
        vec![17, 12, 9],
        12,
        PatternKind::SnapToGrid { spacing: 1 },
        StorageLayout::Contiguous,
        Some(4096),
        0,
    );
}

#[test]
fn running_max_5d_snap() {
    check_running_max(
        vec![5, 4, 4, 3, 3],
        10,
        PatternKind::SnapToGrid { spacing: 1 },
        StorageLayout::Contiguous,
        None,
        0,
    );
}

#[test]
fn running_max_2d_uniform() {
    check_running_max(
        vec![50, 37],
        16,
        PatternKind::Uniform { grid: 0.8 },
        StorageLayout::Contiguous,
        None,
        0,
    );
}

#[test]
fn running_max_3d_uniform_many_batches() {
    check_running_max(
        vec![14, 11, 9],
        8,
        PatternKind::Uniform { grid: 1.0 },
        StorageLayout::Interleaved { width: 8 },
        Some(8192),
        0,
    );
}

#[test]
fn running_max_5d_uniform() {
    check_running_max(
        vec![4, 4, 3, 3, 3],
        6,
        PatternKind::Uniform { grid: 1.0 },
        StorageLayout::Contiguous,
        None,
        0,
    );
}

/// A running maximum remembers its whole ray, so each ray segment warms up from the ray's start:
/// the same maxima as whole rays, in 2-D and 3-D, in one batch and in many.
#[test]
fn running_max_in_ray_segments_warms_up_from_the_ray_start() {
    let snap = PatternKind::SnapToGrid { spacing: 1 };
    check_running_max(vec![61, 47], 16, snap, StorageLayout::Contiguous, None, 7);
    check_running_max(vec![20, 16, 11], 16, snap, StorageLayout::Contiguous, Some(4096), 3);
}

/// Every cell of `dims` gets one counted sample per direction from `count` SnapToGrid
/// directions, on the GPU as on the CPU; `split` counts the odd ray steps in the second sweep,
/// in ray segments of `segment_steps` (0: whole rays).
fn check_sample_count(dims: Vec<u32>, count: usize, budget: Option<u64>, split: bool, segment_steps: u32) {
    let Some(ctx) = common::gpu() else { return };
    let grid = CellGrid::new(dims).unwrap();
    let pats = patterns(&grid, count, PatternKind::SnapToGrid { spacing: 1 }, StorageLayout::Contiguous);
    let limits = budget.map(PlanLimits::binding).unwrap_or_else(|| ctx.plan_limits());
    let plan = SweepPlan::new(&pats, 0, limits).unwrap();
    if budget.is_some() {
        assert!(plan.batches.len() > 1, "budget must force several batches");
    }
    let condenser = SampleCount { split, ..SampleCount::new(&grid, &pats) };
    let options = KernelOptions::new(grid.dim()).with_segments(segment_steps);
    let k = kernel::direct(options, &condenser, &AtomicAddU32).unwrap();
    let gpu = run(&ctx, &k, &SweepJob { grid: &grid, patterns: &pats, plan: &plan, inputs: &[] })
        .unwrap()
        .words_u32();
    let mut cpu = vec![0u32; grid.len()];
    run_direct(&grid, &pats, &plan, &condenser, &AddU32, &mut cpu);
    let expected = ((count as u32) << 16) | count as u32;
    assert!(cpu.iter().all(|&c| c == expected), "CPU coverage is not exact");
    assert_eq!(gpu, cpu);
}

#[test]
fn sample_count_2d_snap_is_exact() {
    check_sample_count(vec![73, 41], 24, None, false, 0);
}

#[test]
fn sample_count_split_into_two_sweeps_is_exact() {
    check_sample_count(vec![73, 41], 24, None, true, 0);
}

#[test]
fn sample_count_split_into_two_sweeps_is_exact_in_ray_segments() {
    check_sample_count(vec![20, 16, 11], 16, Some(4096), true, 5);
}

#[test]
fn sample_count_3d_snap_is_exact_in_many_batches() {
    check_sample_count(vec![20, 16, 11], 16, Some(4096), false, 0);
}

#[test]
fn sample_count_5d_snap_is_exact() {
    check_sample_count(vec![4, 3, 5, 3, 4], 12, None, false, 0);
}

/// Devices for the multi-device tests: two on whatever adapter there is (two devices of one
/// lavapipe adapter run the same code path as two GPUs), opened, used and closed while the
/// test runs alone (the turn returned beside them, see `common`).
fn two_devices() -> Option<(impl Sized, Vec<linesweep::GpuContext>)> {
    let alone = common::alone()?;
    Some((alone, linesweep::GpuContext::open_many("2").expect("a second device on the adapter")))
}

#[test]
fn votes_spread_over_two_devices_equal_one_device_exactly() {
    use linesweep::spread::run_spread;
    let Some((_alone, devices)) = two_devices() else { return };
    let grid = CellGrid::new(vec![20, 14, 9]).unwrap();
    let pats = patterns(&grid, 7, PatternKind::SnapToGrid { spacing: 1 }, StorageLayout::Contiguous);
    let plan = SweepPlan::new(&pats, 0, PlanLimits::binding(4096)).unwrap();
    assert!(plan.batches.len() >= 4, "{} batches", plan.batches.len());
    let condenser = SampleCount::new(&grid, &pats);
    let k = kernel::direct(KernelOptions::new(grid.dim()), &condenser, &AtomicAddU32).unwrap();
    let job = SweepJob { grid: &grid, patterns: &pats, plan: &plan, inputs: &[] };
    let one = run(&devices[0], &k, &job).unwrap();
    let spread = run_spread(&devices, &k, &job).unwrap();
    assert_eq!(spread.report.devices, 2);
    assert!(spread.report.batches.iter().any(|b| b.device == 1), "the second device swept batches");
    assert_eq!(spread.report.batches.len(), plan.batches.len());
    assert_eq!(spread.words_u32(), one.words_u32());
    assert!(one.words_u32().iter().all(|&c| c == (7 << 16) | 7), "every cell has one sample per direction");
}

#[test]
fn obscurance_spread_over_two_devices_equals_one_device() {
    use linesweep::apps::ao::scene::builtin_scene;
    use linesweep::apps::ao::{AoAccumulation, AoParams, sweep, sweep_spread};
    let Some((_alone, devices)) = two_devices() else { return };
    let depth = builtin_scene(96, 64);
    for accumulation in [AoAccumulation::Direct, AoAccumulation::TwoPass] {
        let params = AoParams { directions: 12, accumulation, ..Default::default() };
        let one = sweep(&devices[0], &depth, &params).unwrap();
        let spread = sweep_spread(&devices, &depth, &params).unwrap();
        assert_eq!(spread.report.devices, 2, "{accumulation:?}");
        let worst = one
            .ao
            .iter()
            .zip(&spread.ao)
            .map(|(a, b)| if a.is_nan() && b.is_nan() { 0.0 } else { (a - b).abs() })
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-5, "{accumulation:?}: |spread - one| = {worst}");
    }
}

#[test]
fn accumulations_that_do_not_combine_refuse_several_devices() {
    use linesweep::spread::{run_spread, share_batches};
    let Some((_alone, devices)) = two_devices() else { return };
    let grid = CellGrid::new(vec![16, 12]).unwrap();
    let pats = patterns(&grid, 6, PatternKind::SnapToGrid { spacing: 1 }, StorageLayout::Contiguous);
    let f = field(&grid);
    let condenser = RunningMax { grid: &grid, field: &f };
    let k = kernel::two_pass(KernelOptions::new(2), &condenser, &MaxOverDirections).unwrap();
    let plan = SweepPlan::new(&pats, k.sweep_data_bytes, PlanLimits::binding(512)).unwrap();
    let inputs: [&[u8]; 1] = [bytemuck::cast_slice(&f)];
    let job = SweepJob { grid: &grid, patterns: &pats, plan: &plan, inputs: &inputs };
    let err = run_spread(&devices, &k, &job).unwrap_err();
    assert!(err.to_string().contains("does not say how partial results combine"), "{err}");
    assert_eq!(share_batches(&[5, 9, 1, 4], 2), vec![vec![1, 2], vec![0, 3]], "loads 10 and 9");
    assert_eq!(share_batches(&[3, 3, 3], 4), vec![vec![0], vec![1], vec![2], vec![]]);
}

#[test]
fn the_batch_observer_hears_every_batch_and_pipelines_are_reused() {
    use std::sync::{Arc, Mutex};
    // Alone: another test's runs on the shared device would reach the observer too.
    let Some(ctx) = common::alone() else { return };
    let grid = CellGrid::new(vec![20, 14, 9]).unwrap();
    let pats = patterns(&grid, 5, PatternKind::SnapToGrid { spacing: 1 }, StorageLayout::Contiguous);
    let plan = SweepPlan::new(&pats, 0, PlanLimits::binding(4096)).unwrap();
    let condenser = SampleCount::new(&grid, &pats);
    let k = kernel::direct(KernelOptions::new(grid.dim()), &condenser, &AtomicAddU32).unwrap();
    let heard = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&heard);
    ctx.observe_batches(Some(Arc::new(move |done, total| log.lock().unwrap().push((done, total)))));
    let job = SweepJob { grid: &grid, patterns: &pats, plan: &plan, inputs: &[] };
    let first = run(&ctx, &k, &job).unwrap();
    let n = plan.batches.len();
    assert!(n > 1);
    assert_eq!(*heard.lock().unwrap(), (1..=n).map(|d| (d, n)).collect::<Vec<_>>());
    ctx.observe_batches(None);
    assert!(Arc::ptr_eq(&ctx.pipelines_for(&k), &ctx.pipelines_for(&k)), "one compilation per kernel");
    assert_eq!(run(&ctx, &k, &job).unwrap().words_u32(), first.words_u32());
    assert_eq!(heard.lock().unwrap().len(), n, "a cleared observer hears nothing");
}
