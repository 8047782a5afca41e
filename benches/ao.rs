//! Ambient-obscurance speed vs accuracy on the current adapter (see
//! `linesweep::apps::ao::bench`; the same benchmark as `lscli bench ao`).
//!
//! Sizes: `LINESWEEP_BENCH_SIZES` (default `1024x436,1920x1080`), reference azimuths:
//! `LINESWEEP_BENCH_REFERENCE` (default 256). Prints a table and writes
//! `target/bench/ao.json`. Run with `cargo bench --bench ao`.

use std::path::Path;

use linesweep::GpuContext;
use linesweep::apps::ao::bench::{AoBenchConfig, run_ao_bench};

fn parse_sizes(s: &str) -> Option<Vec<(u32, u32)>> {
    s.split(',')
        .map(|v| v.split_once('x').and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?))))
        .collect()
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("ao bench: run with `cargo bench --bench ao`");
        return;
    }
    let ctx = match GpuContext::new() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("ao bench needs a GPU adapter: {e}");
            std::process::exit(1);
        }
    };
    let mut config = AoBenchConfig::default();
    if let Ok(v) = std::env::var("LINESWEEP_BENCH_REFERENCE") {
        config.reference_azimuths = v.parse().unwrap_or(config.reference_azimuths);
    }
    if let Ok(v) = std::env::var("LINESWEEP_BENCH_SIZES") {
        config.sizes = parse_sizes(&v).unwrap_or_else(|| {
            eprintln!("LINESWEEP_BENCH_SIZES must be WIDTHxHEIGHT[,...], got {v:?}");
            std::process::exit(2);
        });
    }
    println!("device: {} ({})", ctx.summary.name, ctx.summary.backend);
    let report = run_ao_bench(&ctx, &config, |r| {
        println!(
            "{:<10} {:<9} {:>5} spacing {} {:<9} segment {:>5} {:>10.3} ms  RMSE {:.5}",
            r.size, r.method, r.directions, r.spacing, r.accumulation, r.segment_steps, r.gpu_ms, r.rmse
        );
    })
    .unwrap_or_else(|e| {
        eprintln!("ao bench failed: {e}");
        std::process::exit(1);
    });
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench/ao.json");
    std::fs::create_dir_all(path.parent().expect("has a parent")).expect("create target/bench");
    std::fs::write(&path, serde_json::to_string_pretty(&report).expect("json")).expect("write ao.json");
    println!("wrote {}", path.display());
}
