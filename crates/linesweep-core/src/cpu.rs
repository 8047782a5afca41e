//! The CPU reference executor: runs a [`SweepPlan`] with Rust twins of condensers and
//! accumulators. It is the oracle for GPU tests and the fallback where no adapter exists.

use std::ops::Range;

use rayon::prelude::*;

use crate::pattern::{PatternGeometry, SweepPattern};
use crate::plan::SweepPlan;
use crate::space::CellGrid;

/// What a condenser sees at one sample (the twin of the WGSL `Sample` struct).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Position in cell coordinates.
    pub position: Vec<f64>,
    /// Offset from `position` to the ray's exact straight line, cell units
    /// ([`SweepPattern::line_offset`]).
    pub line_offset: Vec<f64>,
    /// Linear index of the cell holding the sample, if it lies in the grid.
    pub cell: Option<usize>,
    /// 0-based index of the sample along its ray.
    pub step: u32,
    /// Index of the direction (pattern).
    pub direction: usize,
    /// Distance between consecutive samples, cell units.
    pub step_length: f64,
    /// Storage index of the sample within its direction.
    pub storage: u64,
}

/// Rust twin of a WGSL condenser: what a ray remembers.
pub trait CpuCondenser: Sync {
    /// Per-ray state.
    type State;
    /// Sweep data emitted per sample.
    type Data: Clone + Send + Sync;
    /// State at the ray's entry into the space.
    fn init(&self, direction: usize) -> Self::State;
    /// Takes in one sample.
    fn digest(&self, state: &mut Self::State, sample: &Sample);
    /// Sweep data after digesting `sample`.
    fn emit(&self, state: &Self::State, sample: &Sample) -> Self::Data;
    /// Whether [`CpuCondenser::scan`] is to be called (the twin of the WGSL
    /// `CONDENSER_SCANS`; default `false`, which spares the executor a second walk of each ray).
    fn scans(&self) -> bool {
        false
    }
    /// Sees every sample of the ray, in order, after `init` and before the first `digest`
    /// when [`CpuCondenser::scans`] (the twin of the WGSL `condenser_scan`; the default does
    /// nothing).
    fn scan(&self, _state: &mut Self::State, _sample: &Sample) {}
    /// After the first sweep of a ray, sets the state up for a second sweep and returns the
    /// steps whose sweep data that sweep makes, or `None` (the default) for no second sweep
    /// (the twin of the WGSL `condenser_second_range`). The executor then digests the ray
    /// again from its first sample up to the range's end, clamped to the ray (a whole ray
    /// needs no warm-up), and hands on the samples of the range that [`CpuCondenser::keeps`]
    /// accepts.
    fn second_range(&self, _state: &mut Self::State) -> Option<Range<u32>> {
        None
    }
    /// Whether the current sweep hands on the sweep data of `sample` (the twin of the WGSL
    /// `condenser_keeps`; default: every sample). With a second sweep each sample must be
    /// kept by exactly one of the two.
    fn keeps(&self, _state: &Self::State, _sample: &Sample) -> bool {
        true
    }
}

/// A condenser's state for ray `ray` of `pattern` (direction `direction`) before its first
/// sample: `init`, then, if the condenser scans, `scan` over every sample of the ray.
fn ray_state<C: CpuCondenser>(
    condenser: &C,
    grid: &CellGrid,
    pattern: &SweepPattern,
    direction: usize,
    ray: usize,
) -> C::State {
    let mut state = condenser.init(direction);
    if !condenser.scans() {
        return state;
    }
    for step in 0..pattern.rays()[ray].steps {
        condenser.scan(&mut state, &sample_of(grid, pattern, direction, ray, step));
    }
    state
}

/// Sweeps ray `ray` of `pattern` (direction `direction`) through `condenser`, handing each kept
/// sample and its sweep data to `f`: the first sweep over the whole ray, then the second
/// sweep where the condenser has one.
fn sweep_ray<C: CpuCondenser>(
    condenser: &C,
    grid: &CellGrid,
    pattern: &SweepPattern,
    direction: usize,
    ray: usize,
    mut f: impl FnMut(&Sample, C::Data),
) {
    let mut state = ray_state(condenser, grid, pattern, direction, ray);
    let steps = pattern.rays()[ray].steps;
    let mut sweep = |state: &mut C::State, digested: Range<u32>, kept: Range<u32>| {
        for step in digested {
            let sample = sample_of(grid, pattern, direction, ray, step);
            condenser.digest(state, &sample);
            if kept.contains(&step) && condenser.keeps(state, &sample) {
                f(&sample, condenser.emit(state, &sample));
            }
        }
    };
    sweep(&mut state, 0..steps, 0..steps);
    if let Some(again) = condenser.second_range(&mut state) {
        let end = again.end.min(steps);
        sweep(&mut state, 0..end, again.start..end);
    }
}

/// Rust twin of a WGSL two-pass accumulator: how sweep data becomes output.
pub trait CpuAccumulator: Sync {
    /// Sweep data it reads.
    type Data;
    /// Per-cell state kept between batches.
    type State: Clone + Send;
    /// Final per-cell output.
    type Output: Send;
    /// State before any direction.
    fn begin(&self, cell: usize) -> Self::State;
    /// Adds the sweep data of direction `direction` at the cell.
    fn add(&self, state: &mut Self::State, data: &Self::Data, direction: usize);
    /// Output from the final state.
    fn finish(&self, state: &Self::State, cell: usize) -> Self::Output;
    /// Whether the gather reads sweep data at `cell` (twin of `accumulator_gathers`;
    /// default: every cell).
    fn gathers(&self, _cell: usize) -> bool {
        true
    }
}

/// Rust twin of a WGSL direct-mode store: writes sweep data into the output as it is made.
pub trait CpuDirectStore: Sync {
    /// Sweep data it stores.
    type Data;
    /// Output element.
    type Output;
    /// Stores `data` of `sample` into `output`.
    fn store(&self, output: &mut [Self::Output], sample: &Sample, data: &Self::Data);
}

/// Sample `step` of ray `ray` as a condenser sees it.
pub fn sample_of(grid: &CellGrid, pattern: &SweepPattern, direction: usize, ray: usize, step: u32) -> Sample {
    let position = pattern.sample_position(ray, step);
    let cell = match pattern.geometry() {
        PatternGeometry::Snap(_) => {
            Some(grid.linear(&position.iter().map(|x| x.floor() as i64).collect::<Vec<_>>()))
        }
        PatternGeometry::Uniform(_) => grid.cell_of(&position).map(|c| grid.linear(&c)),
    };
    Sample {
        position,
        line_offset: pattern.line_offset(ray, step),
        cell,
        step,
        direction,
        step_length: pattern.step_length(),
        storage: pattern.storage_of(ray, step),
    }
}

/// Runs every ray of `plan` through `condenser`, handing each sample and its sweep data to `f`.
fn sweep_batch<C: CpuCondenser>(
    grid: &CellGrid,
    patterns: &[SweepPattern],
    parts: &[crate::plan::BatchPart],
    condenser: &C,
    mut f: impl FnMut(&Sample, C::Data),
) {
    for part in parts {
        let pattern = &patterns[part.direction];
        for ray in part.rays.clone() {
            sweep_ray(condenser, grid, pattern, part.direction, ray, &mut f);
        }
    }
}

/// Two-pass execution (thesis alg. 3–4): per batch, sweep into storage, then gather at every
/// cell centre from each direction's nearest sample; `finish` after the last batch.
pub fn run_two_pass<C, A>(
    grid: &CellGrid,
    patterns: &[SweepPattern],
    plan: &SweepPlan,
    condenser: &C,
    accumulator: &A,
) -> Vec<A::Output>
where
    C: CpuCondenser,
    A: CpuAccumulator<Data = C::Data>,
{
    let mut states: Vec<A::State> = (0..grid.len()).map(|c| accumulator.begin(c)).collect();
    for batch in &plan.batches {
        let words = batch.parts.iter().map(|p| p.storage.end - p.storage.start).sum::<u64>();
        let mut storage: Vec<Option<C::Data>> = vec![None; words as usize];
        for part in &batch.parts {
            let pattern = &patterns[part.direction];
            // Rays are independent: walk them in parallel, each in order.
            let swept: Vec<Vec<(u64, C::Data)>> = part
                .rays
                .clone()
                .into_par_iter()
                .map(|ray| {
                    let mut swept = Vec::new();
                    sweep_ray(condenser, grid, pattern, part.direction, ray, |sample, data| {
                        swept.push((sample.storage, data))
                    });
                    swept
                })
                .collect();
            for (index, data) in swept.into_iter().flatten() {
                storage[(part.storage_base + index - part.storage.start) as usize] = Some(data);
            }
        }
        states.par_iter_mut().enumerate().filter(|(cell, _)| accumulator.gathers(*cell)).for_each(
            |(cell, state)| {
                let centre: Vec<f64> = grid.coords(cell).iter().map(|&c| c as f64 + 0.5).collect();
                for part in &batch.parts {
                    let Some(index) = patterns[part.direction].storage_index(&centre) else {
                        continue;
                    };
                    if !part.storage.contains(&index) {
                        continue;
                    }
                    if let Some(data) = &storage[(part.storage_base + index - part.storage.start) as usize] {
                        accumulator.add(state, data, part.direction);
                    }
                }
            },
        );
    }
    states.into_par_iter().enumerate().map(|(c, s)| accumulator.finish(&s, c)).collect()
}

/// Direct execution (thesis alg. 2): each sample's data is stored into `output` at once.
pub fn run_direct<C, S>(
    grid: &CellGrid,
    patterns: &[SweepPattern],
    plan: &SweepPlan,
    condenser: &C,
    store: &S,
    output: &mut [S::Output],
) where
    C: CpuCondenser,
    S: CpuDirectStore<Data = C::Data>,
{
    for batch in &plan.batches {
        sweep_batch(grid, patterns, &batch.parts, condenser, |sample, data| {
            store.store(output, sample, &data)
        });
    }
}
