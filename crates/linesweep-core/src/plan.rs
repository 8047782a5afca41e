//! Sweep plans: direction batches whose buffers fit the adapter's limits (thesis 5.8).

use std::ops::Range;

use serde::Serialize;

use crate::error::{Result, SweepError};
use crate::pattern::SweepPattern;

/// Bytes of one ray record on the GPU.
pub const RAY_RECORD_BYTES: u64 = 16;
/// Bytes of one lattice-cell -> ray entry on the GPU.
pub const CELL_RAY_BYTES: u64 = 4;

/// Memory limits a plan must respect, in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PlanLimits {
    /// Largest single buffer binding (the adapter's `max_storage_buffer_binding_size`,
    /// capped by `max_buffer_size`, or a smaller user budget).
    pub max_binding_bytes: u64,
}

impl PlanLimits {
    /// Limits of one binding of `bytes`.
    pub fn binding(bytes: u64) -> Self {
        Self { max_binding_bytes: bytes }
    }
}

/// The rays `[rays.start, rays.end)` of one direction swept in a batch.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct BatchPart {
    /// Index of the direction (pattern).
    pub direction: usize,
    /// Rays of the direction's pattern in this part.
    pub rays: Range<usize>,
    /// Direction-local storage words used by these rays.
    pub storage: Range<u64>,
    /// Where `storage.start` sits in the batch's sweep-data buffer, in words.
    pub storage_base: u64,
    /// Where the direction's lattice table starts in the batch's table buffer, in entries.
    pub table_base: u64,
    /// Where the part's first ray sits in the batch's ray buffer.
    pub ray_base: u64,
}

/// A set of direction parts swept (and gathered) together.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Batch {
    /// Parts in dispatch order.
    pub parts: Vec<BatchPart>,
    /// Bytes of the sweep-data buffer (0 in direct mode).
    pub sweep_bytes: u64,
    /// Bytes of the ray buffer.
    pub ray_bytes: u64,
    /// Bytes of the lattice-cell -> ray table buffer.
    pub table_bytes: u64,
}

impl Batch {
    /// Rays swept by the batch (threads of the sweep dispatch).
    pub fn rays(&self) -> u64 {
        self.parts.iter().map(|p| (p.rays.end - p.rays.start) as u64).sum()
    }

    /// Total bytes the batch needs on the device.
    pub fn bytes(&self) -> u64 {
        self.sweep_bytes + self.ray_bytes + self.table_bytes
    }
}

/// Batches covering every ray of every pattern exactly once.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SweepPlan {
    /// Bytes of sweep data per sample (0 for direct accumulation).
    pub bytes_per_sample: u64,
    /// The limits the plan was made for.
    pub limits: PlanLimits,
    /// The batches in execution order.
    pub batches: Vec<Batch>,
    /// Progressive steps: consecutive ranges of `batches`, each finishing a set of directions
    /// spread over the whole direction set, so a normalised partial result after any step is
    /// an estimate of the full one (thesis 8.1, incremental rendering). One step covering
    /// every batch unless the plan was made with [`SweepPlan::progressive`].
    pub steps: Vec<Range<usize>>,
}

#[derive(Default)]
struct Builder {
    parts: Vec<BatchPart>,
    words: u64,
    rays: u64,
    table: u64,
    tables_of: Vec<(usize, u64)>,
}

impl Builder {
    fn table_base(&mut self, direction: usize, entries: u64) -> u64 {
        if let Some(&(_, base)) = self.tables_of.iter().find(|(d, _)| *d == direction) {
            return base;
        }
        let base = self.table;
        self.table += entries;
        self.tables_of.push((direction, base));
        base
    }

    fn has_table(&self, direction: usize) -> bool {
        self.tables_of.iter().any(|(d, _)| *d == direction)
    }

    fn push(&mut self, pattern: &SweepPattern, direction: usize, rays: Range<usize>) {
        let storage = pattern.storage_range(rays.start, rays.end);
        let table_base = self.table_base(direction, pattern.cell_ray().len() as u64);
        let count = (rays.end - rays.start) as u64;
        self.parts.push(BatchPart {
            direction,
            storage: storage.0..storage.1,
            storage_base: self.words,
            table_base,
            ray_base: self.rays,
            rays,
        });
        self.words += storage.1 - storage.0;
        self.rays += count;
    }

    fn finish(&mut self, bytes_per_sample: u64, batches: &mut Vec<Batch>) {
        if self.parts.is_empty() {
            return;
        }
        let done = std::mem::take(self);
        batches.push(Batch {
            parts: done.parts,
            sweep_bytes: done.words * bytes_per_sample,
            ray_bytes: done.rays * RAY_RECORD_BYTES,
            table_bytes: done.table * CELL_RAY_BYTES,
        });
    }
}

impl SweepPlan {
    /// Packs the patterns, in order, into as few batches as the limits allow; a direction
    /// too large for one binding is split into ray ranges. Fails only when a single ray or a
    /// single direction's lattice table cannot fit.
    pub fn new(patterns: &[SweepPattern], bytes_per_sample: u64, limits: PlanLimits) -> Result<Self> {
        Self::progressive(patterns, bytes_per_sample, limits, 1)
    }

    /// Like [`SweepPlan::new`], in `steps` progressive steps: step `s` sweeps, in batches of
    /// its own, the `s`-th of `steps` consecutive, equal (to one direction) slices of the
    /// patterns. With directions from [`crate::DirectionSet::ordered_for_batches`] every
    /// prefix is balanced, so the directions swept after any step are spread over the whole
    /// set. `steps` is clamped to `1..=patterns.len()`.
    pub fn progressive(
        patterns: &[SweepPattern],
        bytes_per_sample: u64,
        limits: PlanLimits,
        steps: usize,
    ) -> Result<Self> {
        if patterns.is_empty() {
            return Err(SweepError::NoDirections);
        }
        let count = steps.clamp(1, patterns.len());
        let mut batches = Vec::new();
        let mut steps = Vec::with_capacity(count);
        for step in 0..count {
            let first = batches.len();
            let order = step * patterns.len() / count..(step + 1) * patterns.len() / count;
            Self::pack(patterns, order, bytes_per_sample, limits, &mut batches)?;
            steps.push(first..batches.len());
        }
        Ok(Self { bytes_per_sample, limits, batches, steps })
    }

    /// Packs the patterns of `directions`, in order, into batches appended to `batches`.
    fn pack(
        patterns: &[SweepPattern],
        directions: impl Iterator<Item = usize>,
        bytes_per_sample: u64,
        limits: PlanLimits,
        batches: &mut Vec<Batch>,
    ) -> Result<()> {
        let budget = limits.max_binding_bytes;
        let mut b = Builder::default();
        for direction in directions {
            let pattern = &patterns[direction];
            let table = pattern.cell_ray().len() as u64 * CELL_RAY_BYTES;
            if table > budget {
                return Err(SweepError::BudgetTooSmall { budget, needed: table });
            }
            let whole_words = pattern.storage_len();
            let rays = pattern.rays().len();
            let fits = |b: &Builder| {
                (b.words + whole_words) * bytes_per_sample <= budget
                    && (b.rays + rays as u64) * RAY_RECORD_BYTES <= budget
                    && b.table * CELL_RAY_BYTES + table <= budget
            };
            if !fits(&b) {
                b.finish(bytes_per_sample, batches);
            }
            if fits(&b) {
                b.push(pattern, direction, 0..rays);
                continue;
            }
            // The direction alone exceeds a binding: split it into ray ranges.
            let group = pattern.stride() as usize;
            let mut start = 0;
            while start < rays {
                let mut end = start;
                // Storage range of rays [start, end), grown one group at a time so that the
                // search stays linear in the rays (re-scanning [start, next) is quadratic).
                let (mut lo, mut hi) = (u64::MAX, 0);
                loop {
                    let next = (end + group).min(rays);
                    let (g0, g1) = pattern.storage_range(end, next);
                    let (s0, s1) = (lo.min(g0), hi.max(g1));
                    let table_needed = if b.has_table(direction) { 0 } else { table };
                    let ok = (b.words + s1 - s0) * bytes_per_sample <= budget
                        && (b.rays + (next - start) as u64) * RAY_RECORD_BYTES <= budget
                        && b.table * CELL_RAY_BYTES + table_needed <= budget;
                    if !ok {
                        break;
                    }
                    (lo, hi, end) = (s0, s1, next);
                    if end == rays {
                        break;
                    }
                }
                if end == start {
                    if b.parts.is_empty() {
                        let next = (start + group).min(rays);
                        let (s0, s1) = pattern.storage_range(start, next);
                        return Err(SweepError::BudgetTooSmall {
                            budget,
                            needed: ((s1 - s0) * bytes_per_sample)
                                .max((next - start) as u64 * RAY_RECORD_BYTES),
                        });
                    }
                    b.finish(bytes_per_sample, batches);
                    continue;
                }
                b.push(pattern, direction, start..end);
                start = end;
                if start < rays {
                    b.finish(bytes_per_sample, batches);
                }
            }
        }
        b.finish(bytes_per_sample, batches);
        Ok(())
    }

    /// Largest batch in bytes.
    pub fn peak_bytes(&self) -> u64 {
        self.batches.iter().map(Batch::bytes).max().unwrap_or(0)
    }
}
