//! `lscli bench`: the speed-vs-accuracy benchmarks, written as JSON to a folder.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use linesweep::GpuContext;
use linesweep::apps::ao::bench::{AoBenchConfig, AoBenchRow, run_ao_bench};

use crate::Failure;
use crate::ao::parse_size;
use crate::output::write_atomically;

/// Which application's benchmark to run.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum BenchApp {
    /// Ambient obscurance: sweep (both estimators) vs the brute-force march.
    Ao,
}

/// Speed-vs-accuracy benchmark of an application on the current adapter.
#[derive(Debug, Args)]
pub(crate) struct BenchArgs {
    /// The application.
    app: BenchApp,
    /// Folder for the JSON report (`ao_bench.json`).
    #[arg(long, default_value = "bench-out")]
    out: PathBuf,
    /// Image sizes of the built-in scene, comma separated WIDTHxHEIGHT.
    #[arg(long, default_value = "1024x436,1920x1080")]
    sizes: String,
    /// Sweep direction counts, comma separated.
    #[arg(long, default_value = "8,16,32,64")]
    directions: String,
    /// Azimuth counts of the brute-force march rows, comma separated.
    #[arg(long, default_value = "16,32,64")]
    brute: String,
    /// Azimuths of the brute-force reference the RMSE is measured against.
    #[arg(long, default_value_t = 256)]
    reference: usize,
    /// Timed runs per row; the median is reported.
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    json: bool,
}

fn counts(flag: &str, s: &str) -> Result<Vec<usize>, Failure> {
    s.split(',')
        .map(|v| match v.trim().parse::<usize>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(Failure {
                code: 2,
                message: format!("--{flag} must list positive whole numbers, got {v:?}"),
            }),
        })
        .collect()
}

/// Runs `lscli bench`.
pub(crate) fn run(args: &BenchArgs, _verbosity: crate::args::Verbosity) -> Result<(), Failure> {
    let BenchApp::Ao = args.app;
    let config = AoBenchConfig {
        sizes: args.sizes.split(',').map(parse_size).collect::<Result<_, _>>()?,
        directions: counts("directions", &args.directions)?,
        brute_azimuths: counts("brute", &args.brute)?,
        reference_azimuths: args.reference,
        runs: args.runs,
    };
    let ctx = GpuContext::new()?;
    if !args.json {
        println!("device: {} ({})", ctx.summary.name, ctx.summary.backend);
        println!(
            "{:<10} {:<9} {:>5} {:>7} {:<9} {:>8} {:>6} {:>10} {:>8} {:>8}",
            "size", "method", "dirs", "spacing", "accum", "segment", "interp", "GPU ms", "RMSE", "max err"
        );
    }
    let print = |r: &AoBenchRow| {
        if !args.json {
            println!(
                "{:<10} {:<9} {:>5} {:>7} {:<9} {:>8} {:>10.3} {:>8.5} {:>8.4}",
                r.size,
                r.method,
                r.directions,
                r.spacing,
                r.accumulation,
                r.segment_steps,
                r.gpu_ms,
                r.rmse,
                r.max_error
            );
        }
    };
    let report = run_ao_bench(&ctx, &config, print)?;
    let json =
        serde_json::to_string_pretty(&report).map_err(|e| Failure { code: 1, message: e.to_string() })?;
    let path = args.out.join("ao_bench.json");
    write_atomically(&path, json.as_bytes())?;
    if args.json {
        println!("{json}");
    } else {
        println!("wrote {}", path.display());
    }
    Ok(())
}
