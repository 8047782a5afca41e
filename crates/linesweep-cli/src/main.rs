//! `lscli`: the linesweep command line.

mod ao;
mod bench;
mod demo;
mod inpaint;
mod inside;
mod output;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use linesweep::GpuContext;

/// GPU line sweeping: run linesweep's applications and benchmarks on files.
#[derive(Debug, Parser)]
#[command(name = "lscli", version, about)]
struct Cli {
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
    /// Speed-vs-accuracy benchmark of an application (JSON report in a folder).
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
}

/// A failure with the exit code it maps to: 2 for bad input, 1 for runtime failures.
#[derive(Debug)]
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
    let result = match cli.command {
        Command::Info { json } => info(json),
        Command::Ao(args) => ao::run(&args),
        Command::Inpaint(args) => inpaint::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Inside(args) => inside::run(&args),
        Command::Demo { out, json } => demo::run_demo(&out, json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("lscli: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

fn info(json: bool) -> Result<(), Failure> {
    let ctx = GpuContext::new()?;
    let s = &ctx.summary;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(s).map_err(|e| Failure { code: 1, message: e.to_string() })?
        );
    } else {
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
        println!("f32 atomics:    {}", if s.float32_atomics { "yes" } else { "no (CAS loop)" });
        println!("timestamps:     {}", if s.timestamps { "yes" } else { "no (wall time only)" });
    }
    Ok(())
}
