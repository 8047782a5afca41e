//! `lscli`: the linesweep command line.

mod ao;
mod args;
mod batch;
mod bench;
mod chart;
mod demo;
mod inpaint;
mod inside;
mod manifest;
mod output;
mod session;

use std::process::ExitCode;

use clap::{ArgAction, Parser, Subcommand};
use linesweep::GpuContext;
use serde_json::Value;

use crate::args::Verbosity;
use crate::session::Session;

/// GPU line sweeping: run linesweep's applications and benchmarks on files.
///
/// Errors are one line on stderr; the exit code is 0 on success, 2 for bad usage or input,
/// 1 for a runtime failure.
#[derive(Debug, Parser)]
#[command(name = "lscli", version, about)]
struct Cli {
    /// Print nothing but errors and the `--json` reports asked for; no progress bars.
    #[arg(short, long, global = true)]
    quiet: bool,
    /// Print more detail (the output files and wall time of each run).
    #[arg(short, long, action = ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Show the adapter, backend, driver and the limits the runtime will use.
    Info {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Line-sweep ambient obscurance of a depth map.
    Ao(Box<ao::AoArgs>),
    /// Diffusion inpainting of an image by line sweeping (or its Laplace reference).
    Inpaint(Box<inpaint::InpaintArgs>),
    /// Speed-vs-accuracy benchmarks: JSON reports and PNG charts in a folder.
    Bench(bench::BenchArgs),
    /// Inside-outside voxelisation of a triangle mesh (OBJ or built-in).
    Inside(Box<inside::InsideArgs>),
    /// Run the demonstration kernels on a built-in scene, check them against the CPU
    /// reference and print the time of each pass.
    Demo {
        /// Folder for the outputs and the JSON report.
        #[arg(long, default_value = "demo-out")]
        out: std::path::PathBuf,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Run the jobs of a JSON manifest on one device, with a jobs report.
    #[command(after_help = batch::MANIFEST_HELP)]
    Batch(batch::BatchArgs),
}

/// A failure with the exit code it maps to: 2 for bad input, 1 for runtime failures.
#[derive(Debug, Clone)]
struct Failure {
    code: u8,
    message: String,
}

impl From<linesweep::RuntimeError> for Failure {
    fn from(e: linesweep::RuntimeError) -> Self {
        let code = match e {
            linesweep::RuntimeError::Input(_) | linesweep::RuntimeError::Sweep(_) => 2,
            _ => 1,
        };
        Self { code, message: e.to_string() }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let v = Verbosity { quiet: cli.quiet, verbose: cli.verbose };
    let result = match cli.command {
        Command::Info { json } => info(json, v),
        Command::Ao(args) => {
            app(|s| ao::execute(&args, s), args.output_paths(), args.json, v, ao::print_summary)
        }
        Command::Inpaint(args) => {
            app(|s| inpaint::execute(&args, s), args.output_paths(), args.json, v, inpaint::print_summary)
        }
        Command::Bench(args) => bench::run(&args, v),
        Command::Inside(args) => {
            app(|s| inside::execute(&args, s), args.output_paths(), args.json, v, inside::print_summary)
        }
        Command::Demo { out, json } => demo::run_demo(&out, json, v),
        Command::Batch(args) => batch::run(&args, v),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("lscli: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// Runs one application subcommand and prints its report: JSON with `--json`, else the
/// app's text summary (nothing with `-q`; the outputs and wall time with `-v`).
fn app(
    execute: impl FnOnce(&mut Session) -> Result<Value, Failure>,
    outputs: Vec<std::path::PathBuf>,
    json: bool,
    v: Verbosity,
    summary: fn(&Value),
) -> Result<(), Failure> {
    let report = execute(&mut Session::default())?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| Failure { code: 1, message: e.to_string() })?
        );
        return Ok(());
    }
    if v.text() {
        summary(&report);
    }
    if v.detail() {
        for path in outputs {
            println!("wrote {}", path.display());
        }
        println!("wall time {:.1} ms", report["wall_ms"].as_f64().unwrap_or(f64::NAN));
    }
    Ok(())
}

fn info(json: bool, v: Verbosity) -> Result<(), Failure> {
    let ctx = GpuContext::new()?;
    let s = &ctx.summary;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(s).map_err(|e| Failure { code: 1, message: e.to_string() })?
        );
    } else if v.text() {
        println!("adapter:        {}", s.name);
        println!("backend:        {} ({})", s.backend, s.device_type);
        println!("driver:         {} {}", s.driver, s.driver_info);
        println!(
            "binding limit:  {} bytes (max buffer {} bytes)",
            s.max_storage_buffer_binding_size, s.max_buffer_size
        );
        println!(
            "workgroups:     {} per dimension, {} invocations each",
            s.max_compute_workgroups_per_dimension, s.max_compute_invocations_per_workgroup
        );
        println!("workgroup mem:  {} bytes", s.max_compute_workgroup_storage_size);
        println!("f32 atomics:    {}", if s.float32_atomics { "yes" } else { "no (CAS loop)" });
        println!("timestamps:     {}", if s.timestamps { "yes" } else { "no (wall time only)" });
    }
    Ok(())
}
