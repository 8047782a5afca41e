//! The order in which a sweep dispatch runs its workgroups: longest first.
//!
//! A sweep thread walks one ray or ray segment, step after dependent step, so a workgroup
//! takes as long as its longest walk, and the GPU starts workgroups in dispatch order as
//! earlier ones finish. Where a dispatch holds more workgroups than the GPU runs at once, one
//! whose long walks start last ends the dispatch late while most of the GPU idles. Starting
//! the longest walks first (the longest-processing-time-first rule of list scheduling) lets
//! the short ones fill the tail. The order changes which workgroup runs when, never what a
//! thread computes: a thread keeps its index, its ray and its segment.
//!
//! Workgroups are ranked by the longest walk of their block, the threads of one segment of a
//! part's rays (whole rays: the part), so that within a block they keep their order and
//! neighbouring rays run side by side. Ranked by each workgroup's own longest walk, the
//! blocks' workgroups were scattered by differences of a few warm-up steps, and lavapipe took
//! 1.4x as long at 1920x1080 with 16 directions. CPU devices keep thread order: lavapipe
//! gained nothing from the ranking, which made it 5-10% slower with whole rays.

use linesweep_core::pattern::{RayRecord, SweepPattern};
use linesweep_core::plan::Batch;
use linesweep_wgsl::{Kernel, RayMemory, WorkgroupOrder};

use crate::context::AdapterSummary;
use crate::executor::{Segments, segment_threads};

/// The order `kernel`'s sweep dispatch runs in on the device of `summary`, `Thread` or
/// `LongestFirst` ([`Kernel::options`]' [`WorkgroupOrder`]; `Auto`: longest first on GPUs).
pub(crate) fn order_on(kernel: &Kernel, summary: &AdapterSummary) -> WorkgroupOrder {
    match kernel.options.workgroup_order {
        WorkgroupOrder::Auto if summary.is_cpu() => WorkgroupOrder::Thread,
        WorkgroupOrder::Auto => WorkgroupOrder::LongestFirst,
        order => order,
    }
}

/// Whether `kernel`'s sweep dispatch runs longest walk first on the device of `summary`
/// ([`order_on`]).
pub(crate) fn runs_longest_first(kernel: &Kernel, summary: &AdapterSummary) -> bool {
    order_on(kernel, summary) == WorkgroupOrder::LongestFirst
}

/// The workgroup order of the sweep dispatch of `batch`, whose parts' rays are cut into
/// `segments` ([`crate::executor::segments_of`]): entry w is the workgroup (of `kernel`'s workgroup size, in
/// thread order) that the dispatch's workgroup w runs. With
/// `longest_first` those whose block has the longest walk ([`walk_steps`]) come first, ties in
/// thread order; else (CPU devices, where the ranked order made lavapipe 5-10% slower at
/// 1024x436 with whole rays) the workgroups keep thread order.
pub(crate) fn workgroup_order(
    kernel: &Kernel,
    patterns: &[SweepPattern],
    batch: &Batch,
    segments: &[Segments],
    longest_first: bool,
) -> Vec<u32> {
    let size = kernel.options.workgroup_size as usize;
    if !longest_first {
        return (0..segment_threads(batch, segments).div_ceil(size as u64) as u32).collect();
    }
    let mut steps = Vec::new();
    for (part, segments) in batch.parts.iter().zip(segments) {
        let pattern = &patterns[part.direction];
        let rays = &pattern.rays()[part.rays.clone()];
        for s in 0..segments.per_ray {
            let block = rays.iter().map(|r| walk_steps(r, segments, s, kernel.memory, pattern.step_length()));
            let longest = block.max().unwrap_or(0);
            steps.extend(std::iter::repeat_n(longest, rays.len()));
        }
    }
    ranked_longest_first(&steps, size)
}

/// The workgroups of `size` consecutive threads, ranked `steps` each, in descending order of
/// their threads' largest rank (ties in thread order).
fn ranked_longest_first(steps: &[u32], size: usize) -> Vec<u32> {
    let longest: Vec<u32> = steps.chunks(size).map(|c| c.iter().copied().max().unwrap_or(0)).collect();
    let mut order: Vec<u32> = (0..longest.len() as u32).collect();
    order.sort_by_key(|&w| std::cmp::Reverse(longest[w as usize]));
    order
}

/// Ray steps the thread of segment `s` of `ray` walks, as the sweep entry in
/// `shaders/prelude.wgsl` cuts it: the whole ray without segments; else the segment's steps
/// on the ray and the warm-up before them (from the ray's start for an unbounded memory, else
/// over `memory`'s cells at `step_length` cells per step, moved back to a multiple of its
/// alignment), 0 for a segment the ray does not reach.
fn walk_steps(ray: &RayRecord, segments: &Segments, s: u64, memory: RayMemory, step_length: f64) -> u32 {
    if segments.length == 0 {
        return ray.steps;
    }
    let start = segments.origin + (s * segments.length as u64) as i64 - ray.first_step as i64;
    let stop = start + segments.length as i64;
    if stop <= 0 || start >= ray.steps as i64 {
        return 0;
    }
    let first = start.max(0) as u32;
    let end = (stop as u32).min(ray.steps);
    let warm_from = match memory {
        RayMemory::Unbounded => 0,
        RayMemory::Bounded { cells, align_steps } => {
            let reach = (cells as f64 / step_length).ceil() as u32;
            let reach_start = first - first.min(reach);
            reach_start - reach_start % align_steps
        }
    };
    end - warm_from
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::executor::tests::ray;

    #[test]
    fn workgroups_run_longest_walk_first() {
        // Workgroups of 2 threads: longest walks 5, 9, 9, 1 (the last one's second thread
        // is past the dispatch's end).
        let steps = [5, 0, 2, 9, 9, 9, 1];
        assert_eq!(ranked_longest_first(&steps, 2), [1, 2, 0, 3]);
        assert!(ranked_longest_first(&[], 64).is_empty());
    }

    #[test]
    fn walks_count_the_segment_and_its_warm_up() {
        let segments = Segments { origin: 0, per_ray: 3, length: 100 };
        let memory = RayMemory::Bounded { cells: 30.0, align_steps: 16 };
        let r = ray(0, 250);
        // The first segment has no warm-up; the second warms up from step 64 (100 - 30 = 70,
        // moved back to a multiple of 16); the last ends with the ray.
        let walks: Vec<u32> = (0..3).map(|s| walk_steps(&r, &segments, s, memory, 1.0)).collect();
        assert_eq!(walks, [100, 200 - 64, 250 - 160]);
        // Steps of 1.5 cells: 20 steps of warm-up, from step 80.
        assert_eq!(walk_steps(&r, &segments, 1, memory, 1.5), 200 - 80);
        // An unbounded memory warms up from the ray's start.
        assert_eq!(walk_steps(&r, &segments, 2, RayMemory::Unbounded, 1.0), 250);
        // A ray that starts past a segment does not walk it.
        assert_eq!(walk_steps(&ray(120, 50), &segments, 0, memory, 1.0), 0);
        assert_eq!(walk_steps(&ray(120, 50), &segments, 1, memory, 1.0), 50);
        // Whole rays.
        let whole = Segments { origin: 0, per_ray: 1, length: 0 };
        assert_eq!(walk_steps(&r, &whole, 0, memory, 1.0), 250);
    }
}
