//! Ray-generation benchmark: builds the full 3-D sweep pattern of a 256^3 cell grid for 64
//! directions with SnapToGrid (spacing 1) and Uniform (grid 1), contiguous layout, five times
//! each, and reports the median wall time with the ray, lattice-cell and sample counts.
//!
//! Prints a table and writes `target/bench/ray_generation.json` under the workspace root.
//! For comparison, the thesis took 25.5 s for about 12.5 M rays. Run with
//! `cargo bench -p linesweep --bench ray_generation`.

use std::path::Path;
use std::time::Instant;

use linesweep_core::{CellGrid, DirectionSet, PatternKind, SpreadOptions, StorageLayout, build_patterns};

/// Cells per axis of the grid.
const SIZE: u32 = 256;
/// Number of sweep directions.
const DIRECTIONS: usize = 64;
/// Timed runs per pattern kind.
const RUNS: usize = 5;

/// Median time and pattern totals of one pattern kind.
struct Measurement {
    name: &'static str,
    median_ms: f64,
    runs_ms: Vec<f64>,
    rays: u64,
    lattice_cells: u64,
    samples: u64,
}

fn measure(name: &'static str, grid: &CellGrid, directions: &DirectionSet, kind: PatternKind) -> Measurement {
    let space = grid.space();
    let mut runs_ms = Vec::with_capacity(RUNS);
    let mut totals = (0, 0, 0);
    for _ in 0..RUNS {
        let start = Instant::now();
        let patterns = build_patterns(grid, &space, directions, kind, StorageLayout::Contiguous)
            .expect("benchmark inputs are valid");
        runs_ms.push(start.elapsed().as_secs_f64() * 1e3);
        totals = patterns.iter().fold((0, 0, 0), |(r, c, s), p| {
            (r + p.rays().len() as u64, c + p.lattice().len() as u64, s + p.samples())
        });
    }
    let mut sorted = runs_ms.clone();
    sorted.sort_by(f64::total_cmp);
    let (rays, lattice_cells, samples) = totals;
    Measurement { name, median_ms: sorted[RUNS / 2], runs_ms, rays, lattice_cells, samples }
}

/// The measurements as a JSON document (all names are plain ASCII identifiers).
fn to_json(threads: usize, results: &[Measurement]) -> String {
    let entries: Vec<String> = results
        .iter()
        .map(|m| {
            let runs: Vec<String> = m.runs_ms.iter().map(|t| format!("{t:.3}")).collect();
            format!(
                "    {{\"pattern\": \"{}\", \"median_ms\": {:.3}, \"runs_ms\": [{}], \"rays\": {}, \"lattice_cells\": {}, \"samples\": {}}}",
                m.name,
                m.median_ms,
                runs.join(", "),
                m.rays,
                m.lattice_cells,
                m.samples
            )
        })
        .collect();
    format!(
        "{{\n  \"grid\": [{SIZE}, {SIZE}, {SIZE}],\n  \"directions\": {DIRECTIONS},\n  \"layout\": \"contiguous\",\n  \"runs\": {RUNS},\n  \"threads\": {threads},\n  \"results\": [\n{}\n  ]\n}}\n",
        entries.join(",\n")
    )
}

fn main() {
    // `cargo test --all-targets` also runs benches; only `cargo bench` (which passes `--bench`) measures.
    if !std::env::args().any(|a| a == "--bench") {
        println!("ray_generation: run with `cargo bench --bench ray_generation`");
        return;
    }
    let grid = CellGrid::new(vec![SIZE; 3]).expect("valid grid");
    let directions =
        DirectionSet::spread(3, DIRECTIONS, &SpreadOptions::default()).expect("valid directions");
    let results = [
        measure("snap_to_grid_spacing_1", &grid, &directions, PatternKind::SnapToGrid { spacing: 1 }),
        measure("uniform_grid_1", &grid, &directions, PatternKind::Uniform { grid: 1.0 }),
    ];
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "ray generation, {SIZE}^3 cells, {DIRECTIONS} directions, contiguous, median of {RUNS} ({threads} threads)"
    );
    for m in &results {
        println!(
            "{:<24} {:>9.1} ms  {:>10} rays  {:>10} lattice cells  {:>13} samples",
            m.name, m.median_ms, m.rays, m.lattice_cells, m.samples
        );
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench/ray_generation.json");
    std::fs::create_dir_all(path.parent().expect("a file path has a parent")).expect("create target/bench");
    std::fs::write(&path, to_json(threads, &results)).expect("write the benchmark JSON");
    println!("wrote {}", path.display());
}
