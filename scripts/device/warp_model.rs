//! A CPU model of how the AO sweep's ray segments fill a GPU's warps (not part of the crate).
//!
//! Lays out the threads of the 1920x1080 AO sweep as the executor does (segment s of every ray
//! of a part, consecutive threads on consecutive rays) and, per warp of 32 threads, counts the
//! lane-steps each loop runs (the warm-up and the steps: a warp runs as long as its longest
//! lane) and the 32-byte sectors that the warp's depth load of its own cells touches, sampled
//! every 16 steps, in the plane the GPU reads (column-major for x-major parts). `aligned`
//! instead puts the lanes of a warp at one common ray step, idle where their segment has not
//! begun: what a kernel that aligned its lanes would touch.
//!
//! Run: `cp scripts/device/warp_model.rs examples/ && cargo run --release --example warp_model
//! -- DIRECTIONS SEGMENT [aligned]; rm examples/warp_model.rs`.
use linesweep::apps::ao::{patterns, scene::builtin_scene, AoParams};
use linesweep::core::pattern::{PatternGeometry, SweepPattern};
use std::collections::HashSet;

const WARP: usize = 32;
const SECTOR_WORDS: i64 = 8;
/// The kernel's `MEMORY_CELLS` at the default falloff (R = 400, cutoff 0.01).
const MEMORY_CELLS: f64 = 199.99748;

/// One thread's work: its part, ray, the ray steps [first, end) it sweeps and its warm-up steps.
struct Lane {
    part: usize,
    ray: usize,
    first: i64,
    end: i64,
    warm: i64,
}

fn lanes(patterns: &[SweepPattern], segment: i64) -> Vec<Option<Lane>> {
    let mut lanes = Vec::new();
    for (part, p) in patterns.iter().enumerate() {
        let rays = p.rays();
        let origin = rays.iter().map(|r| r.first_step as i64).min().unwrap();
        let end = rays.iter().map(|r| r.first_step as i64 + r.steps as i64).max().unwrap();
        let per_ray = (end - origin + segment - 1) / segment;
        let warm_steps = (MEMORY_CELLS / p.step_length()).ceil() as i64;
        for s in 0..per_ray {
            for (ray, r) in rays.iter().enumerate() {
                let start = origin + s * segment - r.first_step as i64;
                let n = r.steps as i64;
                if start + segment <= 0 || start >= n {
                    lanes.push(None);
                    continue;
                }
                let first = start.max(0);
                let warm = if first > 0 { first.min(warm_steps) } else { 0 };
                lanes.push(Some(Lane { part, ray, first, end: n.min(start + segment), warm }));
            }
        }
    }
    lanes
}

/// The depth word of ray step `j` of `lane` in the plane the GPU reads.
fn depth_word(patterns: &[SweepPattern], lane: &Lane, j: i64) -> i64 {
    let (w, h) = (1920i64, 1080i64);
    let pos = patterns[lane.part].sample_position(lane.ray, j as u32);
    let (x, y) = (pos[0].floor() as i64, pos[1].floor() as i64);
    match patterns[lane.part].geometry() {
        PatternGeometry::Snap(g) if g.major == 0 => w * h + x * h + y,
        _ => y * w + x,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let directions: usize = args[1].parse().unwrap();
    let segment: i64 = args[2].parse().unwrap();
    let aligned = args.get(3).is_some_and(|a| a == "aligned");
    let depth = builtin_scene(1920, 1080);
    let (_, patterns) = patterns(&depth, &AoParams { directions, ..Default::default() }).unwrap();
    let lanes = lanes(&patterns, segment);
    let (mut steps, mut slots, mut warm, mut warm_slots, mut sectors, mut loads) = (0, 0, 0, 0, 0, 0);
    for warp in lanes.chunks(WARP) {
        let active: Vec<&Lane> = warp.iter().flatten().collect();
        if active.is_empty() {
            continue;
        }
        let longest = active.iter().map(|l| l.end - l.first).max().unwrap();
        steps += active.iter().map(|l| l.end - l.first).sum::<i64>();
        slots += WARP as i64 * longest;
        warm += active.iter().map(|l| l.warm).sum::<i64>();
        warm_slots += WARP as i64 * active.iter().map(|l| l.warm).max().unwrap();
        let ray_step = |l: &Lane| patterns[l.part].rays()[l.ray].first_step as i64;
        let common = active.iter().map(|l| l.first + ray_step(l)).min().unwrap();
        for i in (0..longest).step_by(16) {
            let words: HashSet<i64> = active
                .iter()
                .filter_map(|l| {
                    let j = if aligned { common + i - ray_step(l) } else { l.first + i };
                    (j >= l.first && j < l.end).then(|| depth_word(&patterns, l, j) / SECTOR_WORDS)
                })
                .collect();
            if !words.is_empty() {
                sectors += words.len();
                loads += 1;
            }
        }
    }
    println!(
        "{directions} directions, {segment}-step segments{}: {} threads; steps {steps} in {slots} lane slots ({:.3}); \
         warm-up {warm} in {warm_slots} ({:.3}); {:.2} sectors per warp load",
        if aligned { ", aligned" } else { "" },
        lanes.len(),
        steps as f64 / slots as f64,
        warm as f64 / warm_slots as f64,
        sectors as f64 / loads as f64
    );
}
