//! Shared strategies and brute-force helpers of the linesweep-core integration tests.

#![allow(dead_code, reason = "each test binary uses a different subset of the helpers")]

use linesweep_core::{CellGrid, DirectionSet, SpreadOptions, StorageLayout, SweepPattern};
use proptest::prelude::*;

/// A random sweep set-up: a cell grid, a direction set of the same dimension and a layout.
#[derive(Debug, Clone)]
pub(crate) struct Case {
    /// The cell grid; its whole box is the problem space.
    pub(crate) grid: CellGrid,
    /// The sweep directions.
    pub(crate) directions: DirectionSet,
    /// How sweep data is laid out.
    pub(crate) layout: StorageLayout,
}

/// Cells per axis: 2-D up to 24, 3-D up to 10, 5-D up to 4.
pub(crate) fn dims() -> impl Strategy<Value = Vec<u32>> {
    prop_oneof![
        prop::collection::vec(1u32..=24, 2),
        prop::collection::vec(1u32..=10, 3),
        prop::collection::vec(1u32..=4, 5),
    ]
}

/// `Contiguous`, or `Interleaved` of width 4 or 32.
pub(crate) fn layout() -> impl Strategy<Value = StorageLayout> {
    prop_oneof![
        Just(StorageLayout::Contiguous),
        Just(StorageLayout::Interleaved { width: 4 }),
        Just(StorageLayout::Interleaved { width: 32 }),
    ]
}

/// `count` (1..=`max_count`) spread directions in `dim` dimensions from a random seed,
/// jittered half the time.
pub(crate) fn directions(dim: usize, max_count: usize) -> impl Strategy<Value = DirectionSet> {
    (any::<u64>(), 1..=max_count, prop_oneof![Just(0.0), 0.0..=1.0f64]).prop_map(
        move |(seed, count, jitter)| {
            let options = SpreadOptions { seed, jitter, ..SpreadOptions::default() };
            DirectionSet::spread(dim, count, &options).expect("valid spread parameters")
        },
    )
}

/// A random [`Case`] with up to `max_count` directions.
pub(crate) fn case(max_count: usize) -> impl Strategy<Value = Case> {
    (dims(), layout()).prop_flat_map(move |(dims, layout)| {
        let dim = dims.len();
        (Just(dims), directions(dim, max_count), Just(layout)).prop_map(|(dims, directions, layout)| Case {
            grid: CellGrid::new(dims).expect("non-empty grid"),
            directions,
            layout,
        })
    })
}

/// A Uniform grid spacing in [0.4, 2.0] cell units.
pub(crate) fn uniform_grid() -> impl Strategy<Value = f64> {
    0.4..=2.0f64
}

/// Every `(ray, step)` of a pattern, in ray order.
pub(crate) fn samples(pattern: &SweepPattern) -> impl Iterator<Item = (usize, u32)> + '_ {
    pattern.rays().iter().enumerate().flat_map(|(ray, r)| (0..r.steps).map(move |step| (ray, step)))
}

/// Centres of all cells of `grid`, in linear cell order.
pub(crate) fn cell_centres(grid: &CellGrid) -> impl Iterator<Item = Vec<f64>> + '_ {
    (0..grid.len()).map(|cell| grid.coords(cell).iter().map(|&c| c as f64 + 0.5).collect())
}

/// Euclidean distance.
pub(crate) fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}
