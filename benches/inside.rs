//! Inside-outside voxelisation speed and accuracy on the current adapter (see
//! `linesweep::apps::inside::bench`; the same benchmark as `lscli bench inside`): the torus
//! knot at `LINESWEEP_BENCH_SIZES` (default `128,256`) and the holed sphere at 128^3, with
//! `LINESWEEP_BENCH_DIRECTIONS` (default `16,64`) directions, `LINESWEEP_BENCH_RUNS` (default
//! 3) timed runs each.
//!
//! Writes `target/bench/inside.json`, and for `scripts/inside_peers.py` each mesh as OBJ and
//! each reference occupancy as NPY in `target/bench/`. Run with `cargo bench --bench inside`.

use std::path::Path;

use linesweep::GpuContext;
use linesweep::apps::inside::bench::{InsideBenchCase, InsideBenchConfig, run_inside_bench};
use linesweep::apps::inside::shapes::Builtin;

fn list(var: &str, default: &str) -> Vec<u64> {
    let text = std::env::var(var).unwrap_or_else(|_| default.into());
    text.split(',').map(|s| s.trim().parse()).collect::<Result<_, _>>().unwrap_or_else(|_| {
        eprintln!("{var} must list whole numbers, got {text:?}");
        std::process::exit(2);
    })
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("inside bench: run with `cargo bench --bench inside`");
        return;
    }
    let ctx = GpuContext::new().unwrap_or_else(|e| {
        eprintln!("inside bench needs a GPU adapter: {e}");
        std::process::exit(1);
    });
    let out = Path::new("target/bench");
    let mut cases: Vec<InsideBenchCase> = list("LINESWEEP_BENCH_SIZES", "128,256")
        .into_iter()
        .map(|n| InsideBenchCase { mesh: Builtin::TorusKnot, resolution: n as u32 })
        .collect();
    cases.push(InsideBenchCase { mesh: Builtin::HoledSphere, resolution: 128 });
    let config = InsideBenchConfig {
        cases,
        directions: list("LINESWEEP_BENCH_DIRECTIONS", "16,64").into_iter().map(|d| d as usize).collect(),
        runs: list("LINESWEEP_BENCH_RUNS", "3")[0].max(1) as usize,
        peer_inputs: Some(out.to_path_buf()),
    };
    println!("device: {} ({})", ctx.summary.name, ctx.summary.backend);
    let report = run_inside_bench(&ctx, &config, |r| {
        println!(
            "{:<14} {:>5} {:>5} dirs {:>11.1} ms  BVH {:>7.1} ms  agreement {:.6} ({} differ)",
            r.mesh, r.resolution, r.directions, r.gpu_ms, r.bvh_build_ms, r.agreement, r.differing_voxels
        );
    })
    .unwrap_or_else(|e| {
        eprintln!("inside bench failed: {e}");
        std::process::exit(1);
    });
    let path = out.join("inside.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report).expect("json")).expect("write inside.json");
    println!("wrote {}", path.display());
}
