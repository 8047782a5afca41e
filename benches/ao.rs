//! Ambient-obscurance speed vs accuracy on the current adapter: the line sweep (both
//! estimators, 8/16/32/64 directions, spacing 1 and 2, two-pass and direct accumulation) and
//! the brute-force march at 16/32/64 azimuths (a fixed-step per-pixel sampler, the usual
//! screen-space method), each timed by GPU timestamps (median of 3) and compared by RMSE
//! against the brute-force `integral` with `LINESWEEP_BENCH_REFERENCE` azimuths (default 256).
//!
//! Sizes: `LINESWEEP_BENCH_SIZES` (default `1024x436,1920x1080`), the built-in scene. Prints a
//! table and writes `target/bench/ao.json`. Run with `cargo bench --bench ao`.

use std::path::Path;

use linesweep::GpuContext;
use linesweep::apps::ao::brute::{brute, uniform_azimuths};
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{AoAccumulation, AoParams, AoPattern, Estimator, sweep};
use serde_json::json;

const RUNS: usize = 3;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn rmse(a: &[f32], b: &[f32]) -> f64 {
    let (s, n) = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .fold((0.0, 0usize), |(s, n), (x, y)| (s + ((x - y) as f64).powi(2), n + 1));
    (s / n.max(1) as f64).sqrt()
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
    let reference_azimuths: usize =
        std::env::var("LINESWEEP_BENCH_REFERENCE").ok().and_then(|v| v.parse().ok()).unwrap_or(256);
    let sizes = std::env::var("LINESWEEP_BENCH_SIZES").unwrap_or_else(|_| "1024x436,1920x1080".into());
    let mut rows = Vec::new();
    println!("device: {} ({})", ctx.summary.name, ctx.summary.backend);
    println!(
        "{:<10} {:<9} {:>5} {:>7} {:<9} {:>10} {:>8}",
        "size", "method", "dirs", "spacing", "accum", "GPU ms", "RMSE"
    );
    for size in sizes.split(',') {
        let Some((w, h)) = size.split_once('x').and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
        else {
            eprintln!("bad size {size:?}");
            std::process::exit(2);
        };
        let depth = builtin_scene(w, h);
        let base = AoParams::default();
        let reference_params = AoParams { estimator: Estimator::Integral, ..base.clone() };
        let reference = brute(&ctx, &depth, &reference_params, &uniform_azimuths(reference_azimuths, 1.0))
            .expect("reference brute force")
            .ao;
        let mut record =
            |method: String, dirs: usize, spacing: u32, accumulation: &str, ms: f64, err: f64| {
                println!(
                    "{size:<10} {method:<9} {dirs:>5} {spacing:>7} {accumulation:<9} {ms:>10.3} {err:>8.5}"
                );
                rows.push(json!({ "size": size, "method": method, "directions": dirs, "spacing": spacing,
                              "accumulation": accumulation, "gpu_ms": ms, "rmse": err }));
            };
        for estimator in [Estimator::Integral, Estimator::Largest] {
            for dirs in [8, 16, 32, 64] {
                for (spacing, accumulation) in
                    [(1, AoAccumulation::TwoPass), (1, AoAccumulation::Direct), (2, AoAccumulation::TwoPass)]
                {
                    let p = AoParams {
                        estimator,
                        directions: dirs,
                        pattern: AoPattern::SnapToGrid { spacing },
                        accumulation,
                        ..base.clone()
                    };
                    let mut times = Vec::new();
                    let mut ao = Vec::new();
                    for _ in 0..RUNS {
                        let out = sweep(&ctx, &depth, &p).expect("sweep");
                        times.push(out.report.gpu_ms.unwrap_or(out.report.wall_ms));
                        ao = out.ao;
                    }
                    let name = format!("{estimator:?}").to_lowercase();
                    let acc = if accumulation == AoAccumulation::Direct { "direct" } else { "two-pass" };
                    record(name, dirs, spacing, acc, median(times), rmse(&ao, &reference));
                }
            }
        }
        for azimuths in [16, 32, 64] {
            let mut times = Vec::new();
            let mut ao = Vec::new();
            for _ in 0..RUNS {
                let out =
                    brute(&ctx, &depth, &reference_params, &uniform_azimuths(azimuths, 1.0)).expect("brute");
                times.push(out.gpu_ms.unwrap_or(out.wall_ms));
                ao = out.ao;
            }
            record("brute".into(), azimuths, 1, "-", median(times), rmse(&ao, &reference));
        }
    }
    let report = json!({
        "device": ctx.summary.name, "backend": ctx.summary.backend,
        "reference": format!("brute-force integral, {reference_azimuths} azimuths"),
        "falloff": AoParams::default().falloff.radius_sq, "cutoff": AoParams::default().falloff.cutoff,
        "rows": rows,
    });
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench/ao.json");
    std::fs::create_dir_all(path.parent().expect("has a parent")).expect("create target/bench");
    std::fs::write(&path, serde_json::to_string_pretty(&report).expect("json")).expect("write ao.json");
    println!("wrote {}", path.display());
}
