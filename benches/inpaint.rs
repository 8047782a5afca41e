//! Inpainting speed vs accuracy on the current adapter: the line sweep with all three weights
//! on the built-in scene at 1155x866 (the thesis's size; 32 directions at spacing 2 and 128
//! at spacing 1, the latter also with interleaved sweep data) and at 512x512 (8 to 128
//! directions, spacing 1), each timed by GPU timestamps (median of `LINESWEEP_BENCH_RUNS`,
//! default 3) and compared by RMSE and max error over the unknown pixels against the exact
//! Laplace solution, whose solve is timed in the same run (wall time on the CPU, all cores).
//! `LINESWEEP_BENCH_SIZES` (default `1155x866,512x512`) picks other sizes; sizes other than
//! 1155x866 get the 8-128 direction rows.
//!
//! Writes `inpaint.json` and, for the peer script `scripts/inpaint_peers.py` and the figure
//! of `scripts/plot_inpaint_bench.py`, each size's image, mask, Laplace solution and two-sided
//! sweep at the most directions as NPY under `inpaint/`, both in `LINESWEEP_BENCH_OUT`
//! (default `target/bench`); `LINESWEEP_BENCH_NPY=0` leaves the NPY files out. Run with
//! `cargo bench --bench inpaint`.

use std::path::{Path, PathBuf};

use linesweep::GpuContext;
use linesweep::apps::inpaint::laplace::{LaplaceOptions, solve};
use linesweep::apps::inpaint::scene::builtin_scene;
use linesweep::apps::inpaint::{InpaintParams, Weight, compare, inpaint};
use linesweep::io::{Raster, WriteOptions, write_raster};
use serde_json::{Value, json};

const WEIGHTS: [Weight; 3] = [Weight::Uniform, Weight::Inverse, Weight::TwoSided];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `(directions, spacing, interleave)` of the sweeps measured at each size.
fn cases(size: (u32, u32)) -> Vec<(usize, u32, Option<u32>)> {
    match size {
        (1155, 866) => vec![(32, 2, None), (128, 1, None), (128, 1, Some(32))],
        _ => [8, 16, 32, 64, 128].iter().map(|&k| (k, 1, None)).collect(),
    }
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("inpaint bench: run with `cargo bench --bench inpaint`");
        return;
    }
    let ctx = match GpuContext::new() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("inpaint bench needs a GPU adapter: {e}");
            std::process::exit(1);
        }
    };
    let runs: usize =
        std::env::var("LINESWEEP_BENCH_RUNS").ok().and_then(|v| v.parse().ok()).unwrap_or(3).max(1);
    let root = std::env::var_os("LINESWEEP_BENCH_OUT")
        .map_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench"), PathBuf::from);
    let npy = std::env::var("LINESWEEP_BENCH_NPY").map_or(true, |v| v != "0");
    let inputs = root.join("inpaint");
    let mut rows: Vec<Value> = Vec::new();
    println!("device: {} ({}), median of {runs}", ctx.summary.name, ctx.summary.backend);
    println!(
        "{:<9} {:<9} {:>5} {:>4} {:>6} {:>10} {:>9} {:>9} {:>7} {:>8} {:>8}",
        "size", "method", "dirs", "px", "inter", "GPU ms", "sweep", "gather", "batch", "RMSE", "max err"
    );
    let sizes = std::env::var("LINESWEEP_BENCH_SIZES").unwrap_or_else(|_| "1155x866,512x512".into());
    for size in sizes.split(',') {
        let Some(size) =
            size.split_once('x').and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        else {
            eprintln!("bad size {size:?} in LINESWEEP_BENCH_SIZES (want WIDTHxHEIGHT,...)");
            std::process::exit(2);
        };
        let name = format!("{}x{}", size.0, size.1);
        let (image, mask) = builtin_scene(size.0, size.1);
        let mut laplace_ms = Vec::new();
        let mut reference = None;
        for _ in 0..runs {
            let out = solve(&image, &mask, &LaplaceOptions::default()).expect("Laplace solve");
            laplace_ms.push(out.report.wall_ms);
            reference = Some(out);
        }
        let reference = reference.expect("at least one run");
        let r = &reference.report;
        println!(
            "{name:<9} {:<9} {:>5} {:>4} {:>6} {:>10.3} {:>9} {:>9} {:>7} {:>8} {:>8}   (CPU wall ms; {} unknowns, iterations {:?})",
            "laplace",
            "-",
            "-",
            "-",
            median(laplace_ms.clone()),
            "-",
            "-",
            "-",
            "0",
            "0",
            r.unknowns,
            r.iterations
        );
        rows.push(json!({ "size": name, "method": "laplace", "wall_ms": median(laplace_ms), "unknowns": r.unknowns,
                          "iterations": r.iterations, "relative_residual": r.relative_residual, "rmse": 0.0, "max_error": 0.0 }));
        let write = |file: String, raster: &Raster| {
            if npy {
                write_raster(inputs.join(file), raster, &WriteOptions::default()).expect("write bench input");
            }
        };
        write(format!("{name}_image.npy"), &image);
        let flags = mask.unknown.iter().map(|&u| if u { 1.0 } else { 0.0 }).collect();
        write(format!("{name}_mask.npy"), &Raster::new(size.0, size.1, 1, flags).expect("mask raster"));
        write(format!("{name}_laplace.npy"), &reference.image);
        for (directions, spacing, interleave) in cases(size) {
            for weight in WEIGHTS {
                let p = InpaintParams { directions, weight, spacing, interleave, ..Default::default() };
                let mut times = Vec::new();
                let mut last = None;
                for _ in 0..runs {
                    let out = inpaint(&ctx, &image, &mask, &p).expect("sweep");
                    times.push(out.report.gpu_ms.unwrap_or(out.report.wall_ms));
                    last = Some(out);
                }
                let out = last.expect("at least one run");
                let best = cases(size).iter().map(|c| c.0).max() == Some(directions);
                if weight == Weight::TwoSided && spacing == 1 && interleave.is_none() && best {
                    write(format!("{name}_sweep.npy"), &out.image);
                }
                let c = compare(&out.image, &reference.image, &mask).expect("compare");
                let run = &out.report.runs[0];
                let sweep: f64 = run.batches.iter().filter_map(|b| b.sweep_ms).sum();
                let gather: f64 = run.batches.iter().filter_map(|b| b.gather_ms).sum();
                let gpu_ms = median(times);
                println!(
                    "{name:<9} {:<9} {directions:>5} {spacing:>4} {:>6} {gpu_ms:>10.3} {sweep:>9.3} {gather:>9.3} {:>7} {:>8.5} {:>8.5}",
                    weight.name(),
                    interleave.map_or("-".into(), |w| w.to_string()),
                    run.batches.len(),
                    c.rmse,
                    c.max_error
                );
                rows.push(json!({
                    "size": name, "method": "sweep", "weight": weight.name(), "directions": directions,
                    "spacing": spacing, "interleave": interleave, "gpu_ms": gpu_ms, "sweep_ms": sweep,
                    "gather_ms": gather, "finish_ms": run.finish_ms, "batches": run.batches.len(),
                    "rays": run.rays, "samples": run.samples, "swept": out.report.swept,
                    "swept_cells": out.report.swept_cells, "unknown": out.report.unknown,
                    "unreached": out.report.unreached, "wall_ms": out.report.wall_ms,
                    "rmse": c.rmse, "max_error": c.max_error,
                }));
            }
        }
    }
    let report = json!({
        "device": ctx.summary.name, "backend": ctx.summary.backend, "driver": ctx.summary.driver_info,
        "runs": runs, "scene": "built-in inpainting scene (scene::builtin_scene)",
        "reference": "exact discrete Laplace solution (5-point, zero gradient at the border, relative residual 1e-6)",
        "cpu_threads": cpu_threads(),
        "rows": rows,
    });
    let path = root.join("inpaint.json");
    std::fs::create_dir_all(&root).expect("create target/bench");
    std::fs::write(&path, serde_json::to_string_pretty(&report).expect("json")).expect("write inpaint.json");
    println!("wrote {}", path.display());
    if npy {
        println!("wrote the peer inputs in {}", inputs.display());
    }
}

/// CPU threads available (the Laplace solver runs its channels in parallel).
fn cpu_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
