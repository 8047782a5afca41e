//! Inpainting speed vs accuracy on the current adapter (see `linesweep::apps::inpaint::bench`;
//! the same benchmark as `lscli bench inpaint`).
//!
//! Sizes: `LINESWEEP_BENCH_SIZES` (default `1155x866,512x512`), timed runs:
//! `LINESWEEP_BENCH_RUNS` (default 3). Writes `inpaint.json` and, for the peer script
//! `scripts/inpaint_peers.py` and the figure of `scripts/plot_inpaint_bench.py`, the NPY inputs
//! under `inpaint/`, both in `LINESWEEP_BENCH_OUT` (default `target/bench`);
//! `LINESWEEP_BENCH_NPY=0` leaves the NPY files out. Run with `cargo bench --bench inpaint`.

use std::path::{Path, PathBuf};

use linesweep::GpuContext;
use linesweep::apps::inpaint::bench::{InpaintBenchConfig, run_inpaint_bench};

fn parse_sizes(s: &str) -> Option<Vec<(u32, u32)>> {
    s.split(',')
        .map(|v| v.split_once('x').and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?))))
        .collect()
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("inpaint bench: run with `cargo bench --bench inpaint`");
        return;
    }
    let ctx = GpuContext::new().unwrap_or_else(|e| {
        eprintln!("inpaint bench needs a GPU adapter: {e}");
        std::process::exit(1);
    });
    let root = std::env::var_os("LINESWEEP_BENCH_OUT")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench"), PathBuf::from);
    let mut config = InpaintBenchConfig::default();
    if std::env::var("LINESWEEP_BENCH_NPY").map_or(true, |v| v != "0") {
        config.peer_inputs = Some(root.join("inpaint"));
    }
    if let Ok(v) = std::env::var("LINESWEEP_BENCH_RUNS") {
        config.runs = v.parse().unwrap_or(config.runs).max(1);
    }
    if let Ok(v) = std::env::var("LINESWEEP_BENCH_SIZES") {
        config.sizes = parse_sizes(&v).unwrap_or_else(|| {
            eprintln!("LINESWEEP_BENCH_SIZES must be WIDTHxHEIGHT[,...], got {v:?}");
            std::process::exit(2);
        });
    }
    println!("device: {} ({}), median of {}", ctx.summary.name, ctx.summary.backend, config.runs);
    let report = run_inpaint_bench(&ctx, &config, |r| {
        let time =
            r.gpu_ms.map_or_else(|| format!("{:.3} ms (CPU wall)", r.wall_ms), |t| format!("{t:.3} ms"));
        println!(
            "{:<9} {:<8} {:<9} {:>4} dirs spacing {} interleave {:?}: {time}  RMSE {:.5}  max {:.5}",
            r.size,
            r.method,
            r.weight.as_deref().unwrap_or("-"),
            r.directions,
            r.spacing,
            r.interleave,
            r.rmse,
            r.max_error
        );
    })
    .unwrap_or_else(|e| {
        eprintln!("inpaint bench failed: {e}");
        std::process::exit(1);
    });
    let path = root.join("inpaint.json");
    std::fs::create_dir_all(&root).expect("create the bench folder");
    std::fs::write(&path, serde_json::to_string_pretty(&report).expect("json")).expect("write inpaint.json");
    println!("wrote {}", path.display());
}
