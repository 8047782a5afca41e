//! linesweep: GPU line sweeping on wgpu compute shaders.
//!
//! This facade re-exports [`core`] (problem spaces, directions, sweep patterns, plans, CPU
//! reference executor) and [`wgsl`] (the kernel generator), and adds the wgpu runtime:
//! [`GpuContext`] picks and opens an adapter, [`executor::run`] executes a plan.

pub mod apps;
pub mod context;
pub mod demos;
pub mod error;
pub mod executor;
mod gpu;
pub mod io;
pub mod pointwise;

pub use context::{AdapterSummary, GpuContext};
pub use error::RuntimeError;
pub use executor::{RunOutput, RunReport, SweepJob, run};
pub use linesweep_core as core;
pub use linesweep_wgsl as wgsl;
