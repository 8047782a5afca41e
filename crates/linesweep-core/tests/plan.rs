//! Sweep plans over random patterns and budgets, and the CPU executor running them.

mod common;

use std::ops::Range;

use common::{Case, case, cell_centres, samples};
use linesweep_core::cpu::{self, CpuAccumulator, CpuCondenser, CpuDirectStore, Sample};
use linesweep_core::plan::{CELL_RAY_BYTES, RAY_RECORD_BYTES};
use linesweep_core::{
    CellGrid, DirectionSet, PatternKind, PlanLimits, StorageLayout, SweepError, SweepPattern, SweepPlan,
    build_patterns,
};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

fn patterns(case: &Case, kind: PatternKind) -> Vec<SweepPattern> {
    build_patterns(&case.grid, &case.grid.space(), &case.directions, kind, case.layout).expect("valid inputs")
}

/// Uniform with a grid in [0.6, 2.0], or SnapToGrid with spacing 1 or 2.
fn kind() -> impl Strategy<Value = PatternKind> {
    prop_oneof![
        (0.6..=2.0f64).prop_map(|grid| PatternKind::Uniform { grid }),
        (1u32..=2).prop_map(|spacing| PatternKind::SnapToGrid { spacing }),
    ]
}

/// The groups of rays a plan never splits: single rays, or interleave groups.
fn groups(pattern: &SweepPattern) -> impl Iterator<Item = Range<usize>> + '_ {
    let (rays, width) = (pattern.rays().len(), pattern.stride() as usize);
    (0..rays).step_by(width).map(move |start| start..(start + width).min(rays))
}

/// The smallest budget any plan of `patterns` fits: the largest lookup table, or the
/// largest sweep data or ray records of a single unsplittable group.
fn smallest_budget(patterns: &[SweepPattern], bytes_per_sample: u64) -> u64 {
    patterns
        .iter()
        .map(|p| {
            let table = p.cell_ray().len() as u64 * CELL_RAY_BYTES;
            groups(p)
                .map(|g| {
                    let (s0, s1) = p.storage_range(g.start, g.end);
                    ((s1 - s0) * bytes_per_sample).max(g.len() as u64 * RAY_RECORD_BYTES)
                })
                .fold(table, u64::max)
        })
        .max()
        .unwrap_or(0)
}

/// Bytes of all patterns together: a budget this large fits everything in one batch.
fn total_bytes(patterns: &[SweepPattern], bytes_per_sample: u64) -> u64 {
    patterns
        .iter()
        .map(|p| {
            p.storage_len() * bytes_per_sample
                + p.rays().len() as u64 * RAY_RECORD_BYTES
                + p.cell_ray().len() as u64 * CELL_RAY_BYTES
        })
        .sum()
}

/// Every invariant of a plan: each ray in exactly one part, every binding within the budget,
/// parts packed into their batch's buffers, and the storage of a direction's parts disjoint.
fn check_plan(patterns: &[SweepPattern], plan: &SweepPlan, budget: u64) -> Result<(), TestCaseError> {
    let bytes_per_sample = plan.bytes_per_sample;
    let mut covered: Vec<Vec<u32>> = patterns.iter().map(|p| vec![0; p.rays().len()]).collect();
    let mut storage_of_direction: Vec<Vec<Range<u64>>> = vec![Vec::new(); patterns.len()];
    for (b, batch) in plan.batches.iter().enumerate() {
        prop_assert!(!batch.parts.is_empty(), "batch {} is empty", b);
        prop_assert!(batch.sweep_bytes <= budget, "batch {}: sweep {} > {}", b, batch.sweep_bytes, budget);
        prop_assert!(batch.ray_bytes <= budget, "batch {}: rays {} > {}", b, batch.ray_bytes, budget);
        prop_assert!(batch.table_bytes <= budget, "batch {}: tables {} > {}", b, batch.table_bytes, budget);
        let (mut words, mut rays, mut entries) = (0u64, 0u64, 0u64);
        let mut tables: Vec<(usize, u64)> = Vec::new();
        for part in &batch.parts {
            let pattern = &patterns[part.direction];
            for ray in part.rays.clone() {
                covered[part.direction][ray] += 1;
                for step in 0..pattern.rays()[ray].steps {
                    let index = pattern.storage_of(ray, step);
                    prop_assert!(
                        part.storage.contains(&index),
                        "sample storage {} outside {:?}",
                        index,
                        part.storage
                    );
                }
            }
            let (s0, s1) = pattern.storage_range(part.rays.start, part.rays.end);
            prop_assert_eq!(part.storage.clone(), s0..s1);
            prop_assert_eq!(part.storage_base, words, "storage bases pack the parts");
            prop_assert_eq!(part.ray_base, rays, "ray bases pack the parts");
            match tables.iter().find(|(d, _)| *d == part.direction) {
                Some(&(_, base)) => prop_assert_eq!(part.table_base, base),
                None => {
                    prop_assert_eq!(part.table_base, entries, "table bases pack the directions");
                    tables.push((part.direction, entries));
                    entries += pattern.cell_ray().len() as u64;
                }
            }
            words += s1 - s0;
            rays += part.rays.len() as u64;
            storage_of_direction[part.direction].push(part.storage.clone());
        }
        prop_assert_eq!(batch.sweep_bytes, words * bytes_per_sample);
        prop_assert_eq!(batch.ray_bytes, rays * RAY_RECORD_BYTES);
        prop_assert_eq!(batch.table_bytes, entries * CELL_RAY_BYTES);
        prop_assert_eq!(batch.rays(), rays);
    }
    for (direction, counts) in covered.iter().enumerate() {
        if let Some(ray) = counts.iter().position(|&c| c != 1) {
            prop_assert!(false, "direction {} ray {} is in {} parts", direction, ray, counts[ray]);
        }
    }
    for ranges in &mut storage_of_direction {
        ranges.sort_by_key(|r| r.start);
        for pair in ranges.windows(2) {
            prop_assert!(pair[0].end <= pair[1].start, "storage {:?} and {:?} overlap", pair[0], pair[1]);
        }
    }
    prop_assert!(plan.peak_bytes() <= 3 * budget);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Any budget from the smallest workable one up: every ray of every pattern is swept in
    /// exactly one part, and every binding fits the budget.
    #[test]
    fn plan_covers_every_ray_once_within_budget(
        case in case(8),
        kind in kind(),
        bytes_per_sample in prop_oneof![Just(0u64), Just(4), Just(12)],
        fraction in 0.0..=1.0f64,
    ) {
        let patterns = patterns(&case, kind);
        let (lo, hi) = (smallest_budget(&patterns, bytes_per_sample), total_bytes(&patterns, bytes_per_sample));
        // Cubed to favour small budgets, which split directions over many batches.
        let budget = lo + ((hi.saturating_sub(lo)) as f64 * fraction.powi(3)) as u64;
        let plan = SweepPlan::new(&patterns, bytes_per_sample, PlanLimits::binding(budget)).expect("budget fits");
        prop_assert_eq!(plan.bytes_per_sample, bytes_per_sample);
        prop_assert_eq!(plan.limits, PlanLimits::binding(budget));
        check_plan(&patterns, &plan, budget)?;
        if budget >= hi {
            prop_assert_eq!(plan.batches.len(), 1);
        }
    }

    /// A plan exists exactly when the budget holds the largest unsplittable unit.
    #[test]
    fn plan_fails_exactly_below_the_smallest_budget(
        case in case(8),
        kind in kind(),
        bytes_per_sample in prop_oneof![Just(0u64), Just(4), Just(12)],
        fraction in 0.0..1.0f64,
    ) {
        let patterns = patterns(&case, kind);
        let lo = smallest_budget(&patterns, bytes_per_sample);
        let budget = (lo as f64 * fraction) as u64;
        match SweepPlan::new(&patterns, bytes_per_sample, PlanLimits::binding(budget)) {
            Err(SweepError::BudgetTooSmall { budget: b, needed }) => {
                prop_assert_eq!(b, budget);
                prop_assert!(needed > budget && needed <= lo, "needed {} for budget {} (smallest {})", needed, budget, lo);
            }
            other => prop_assert!(false, "budget {} below {}: {:?}", budget, lo, other),
        }
        prop_assert!(SweepPlan::new(&patterns, bytes_per_sample, PlanLimits::binding(lo)).is_ok());
    }
}

fn snap_case(dims: Vec<u32>, vectors: &[Vec<f64>], layout: StorageLayout) -> (CellGrid, Vec<SweepPattern>) {
    let grid = CellGrid::new(dims).unwrap();
    let directions = DirectionSet::from_vectors(grid.dim(), vectors).unwrap();
    let case = Case { grid, directions, layout };
    let patterns = patterns(&case, PatternKind::SnapToGrid { spacing: 1 });
    (case.grid, patterns)
}

/// Three 2-D directions of 24 x 24 cells.
fn three_directions(layout: StorageLayout) -> (CellGrid, Vec<SweepPattern>) {
    snap_case(vec![24, 24], &[vec![1.0, 0.7], vec![-0.3, 1.0], vec![-1.0, -1.0]], layout)
}

#[test]
fn tiny_budget_splits_directions_over_batches() {
    for layout in [StorageLayout::Contiguous, StorageLayout::Interleaved { width: 4 }] {
        let (_, patterns) = three_directions(layout);
        let budget = smallest_budget(&patterns, 4).max(600);
        let plan = SweepPlan::new(&patterns, 4, PlanLimits::binding(budget)).unwrap();
        check_plan(&patterns, &plan, budget).unwrap();
        assert!(plan.batches.len() >= 6, "{layout:?}: {} batches", plan.batches.len());
        for (direction, pattern) in patterns.iter().enumerate() {
            let ranges: Vec<Range<usize>> = plan
                .batches
                .iter()
                .flat_map(|b| b.parts.iter())
                .filter(|p| p.direction == direction)
                .map(|p| p.rays.clone())
                .collect();
            assert!(ranges.len() >= 2, "{layout:?}: direction {direction} is not split: {ranges:?}");
            assert_eq!(ranges[0].start, 0);
            assert_eq!(ranges[ranges.len() - 1].end, pattern.rays().len());
            assert!(ranges.windows(2).all(|w| w[0].end == w[1].start), "{ranges:?}");
        }
    }
}

#[test]
fn generous_budget_is_one_batch() {
    let (_, patterns) = three_directions(StorageLayout::Contiguous);
    let budget = total_bytes(&patterns, 4);
    let plan = SweepPlan::new(&patterns, 4, PlanLimits::binding(budget)).unwrap();
    check_plan(&patterns, &plan, budget).unwrap();
    assert_eq!(plan.batches.len(), 1);
    assert_eq!(plan.batches[0].parts.len(), 3);
}

#[test]
fn budget_below_one_ray_is_too_small() {
    let (_, patterns) = three_directions(StorageLayout::Contiguous);
    let bytes_per_sample = 64;
    let longest =
        patterns.iter().flat_map(|p| p.rays()).map(|r| r.steps as u64).max().unwrap() * bytes_per_sample;
    let table = patterns.iter().map(|p| p.cell_ray().len() as u64 * CELL_RAY_BYTES).max().unwrap();
    assert!(table < longest, "the ray, not a table, must be the binding constraint");
    let budget = longest - 1;
    assert_eq!(
        SweepPlan::new(&patterns, bytes_per_sample, PlanLimits::binding(budget)),
        Err(SweepError::BudgetTooSmall { budget, needed: longest })
    );
}

#[test]
fn budget_below_a_lookup_table_is_too_small() {
    let (_, patterns) = three_directions(StorageLayout::Contiguous);
    let table = patterns[0].cell_ray().len() as u64 * CELL_RAY_BYTES;
    assert_eq!(
        SweepPlan::new(&patterns, 0, PlanLimits::binding(table - 1)),
        Err(SweepError::BudgetTooSmall { budget: table - 1, needed: table })
    );
}

/// An interleave group is never split, so in direct mode (no sweep data) the budget must
/// hold the ray records of a whole group, and the error says so.
#[test]
fn budget_below_an_interleave_group_is_too_small() {
    let (_, patterns) = three_directions(StorageLayout::Interleaved { width: 32 });
    let group = RAY_RECORD_BYTES * 32;
    assert!(patterns[0].rays().len() >= 32);
    let budget = group - 1;
    assert_eq!(
        SweepPlan::new(&patterns, 0, PlanLimits::binding(budget)),
        Err(SweepError::BudgetTooSmall { budget, needed: group })
    );
}

#[test]
fn no_patterns_is_no_directions() {
    assert_eq!(SweepPlan::new(&[], 4, PlanLimits::binding(1 << 20)), Err(SweepError::NoDirections));
}

/// A condenser that remembers nothing and emits the direction of each sample.
struct DirectionOf;

impl CpuCondenser for DirectionOf {
    type State = ();
    type Data = usize;
    fn init(&self, _direction: usize) {}
    fn digest(&self, _state: &mut (), _sample: &Sample) {}
    fn emit(&self, _state: &(), sample: &Sample) -> usize {
        sample.direction
    }
}

/// Counts, per cell, the sweep data gathered from each direction.
struct CountPerDirection(usize);

impl CpuAccumulator for CountPerDirection {
    type Data = usize;
    type State = Vec<u32>;
    type Output = Vec<u32>;
    fn begin(&self, _cell: usize) -> Vec<u32> {
        vec![0; self.0]
    }
    fn add(&self, state: &mut Vec<u32>, data: &usize, direction: usize) {
        assert_eq!(*data, direction, "data gathered from the wrong direction");
        state[direction] += 1;
    }
    fn finish(&self, state: &Vec<u32>, _cell: usize) -> Vec<u32> {
        state.clone()
    }
}

/// Counts, per cell, the samples stored into it from each direction.
struct StoreCount;

impl CpuDirectStore for StoreCount {
    type Data = usize;
    type Output = Vec<u32>;
    fn store(&self, output: &mut [Vec<u32>], sample: &Sample, data: &usize) {
        output[sample.cell.expect("SnapToGrid samples are in the grid")][*data] += 1;
    }
}

/// SnapToGrid spacing 1 visits every cell exactly once per direction, so both executors count
/// exactly one sample of every direction at every cell, however the plan batches the rays.
#[test]
fn cpu_executor_counts_one_sample_per_direction_and_cell() {
    let vectors = [
        vec![1.0, 0.3, -0.2],
        vec![-0.4, 1.0, 0.5],
        vec![0.2, -0.6, -1.0],
        vec![-1.0, -1.0, 1.0],
        vec![2.0, 1.0, 0.0],
        vec![0.0, 0.0, 1.0],
    ];
    for layout in [StorageLayout::Contiguous, StorageLayout::Interleaved { width: 4 }] {
        let (grid, patterns) = snap_case(vec![6, 5, 7], &vectors, layout);
        let bytes_per_sample = 4;
        let tiny = smallest_budget(&patterns, bytes_per_sample).max(256);
        for budget in [total_bytes(&patterns, bytes_per_sample), tiny] {
            let plan = SweepPlan::new(&patterns, bytes_per_sample, PlanLimits::binding(budget)).unwrap();
            if budget == tiny {
                assert!(
                    plan.batches.len() > patterns.len(),
                    "{layout:?}: only {} batches",
                    plan.batches.len()
                );
            } else {
                assert_eq!(plan.batches.len(), 1);
            }
            let expected = vec![1; patterns.len()];
            let gathered =
                cpu::run_two_pass(&grid, &patterns, &plan, &DirectionOf, &CountPerDirection(patterns.len()));
            let mut stored = vec![vec![0; patterns.len()]; grid.len()];
            cpu::run_direct(&grid, &patterns, &plan, &DirectionOf, &StoreCount, &mut stored);
            for (cell, centre) in cell_centres(&grid).enumerate() {
                assert_eq!(gathered[cell], expected, "{layout:?}, budget {budget}: two-pass at {centre:?}");
                assert_eq!(stored[cell], expected, "{layout:?}, budget {budget}: direct at {centre:?}");
            }
        }
        let total: u64 = patterns.iter().map(|p| samples(p).count() as u64).sum();
        assert_eq!(total, (grid.len() * patterns.len()) as u64);
    }
}

proptest! {
    /// A progressive plan is a valid plan whose steps split the batches in order, step `s`
    /// sweeping exactly the `s`-th consecutive slice of the directions.
    #[test]
    fn progressive_steps_sweep_consecutive_slices_of_the_directions(
        case in case(8),
        kind in kind(),
        steps in 1usize..6,
        fraction in 0.0..=1.0f64,
    ) {
        let patterns = patterns(&case, kind);
        let (lo, hi) = (smallest_budget(&patterns, 4), total_bytes(&patterns, 4));
        let budget = lo + ((hi.saturating_sub(lo)) as f64 * fraction.powi(3)) as u64;
        let plan = SweepPlan::progressive(&patterns, 4, PlanLimits::binding(budget), steps).expect("budget fits");
        check_plan(&patterns, &plan, budget)?;
        let n = patterns.len();
        let count = steps.min(n);
        prop_assert_eq!(plan.steps.len(), count);
        prop_assert_eq!(plan.steps.first().map(|s| s.start), Some(0));
        prop_assert_eq!(plan.steps.last().map(|s| s.end), Some(plan.batches.len()));
        for (s, range) in plan.steps.iter().enumerate() {
            prop_assert!(range.start < range.end, "step {} has no batch", s);
            if s > 0 {
                prop_assert_eq!(plan.steps[s - 1].end, range.start);
            }
            let mut directions: Vec<usize> =
                plan.batches[range.clone()].iter().flat_map(|b| b.parts.iter().map(|p| p.direction)).collect();
            directions.dedup();
            let wanted: Vec<usize> = (s * n / count..(s + 1) * n / count).collect();
            prop_assert_eq!(directions, wanted);
        }
    }
}
