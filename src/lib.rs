//! linesweep: GPU line sweeping on wgpu compute shaders.
//!
//! This facade re-exports [`core`] (problem spaces, directions, sweep patterns, plans, CPU
//! reference executor) and [`wgsl`] (the kernel generator), and adds the wgpu runtime:
//! [`GpuContext`] picks and opens an adapter (or wraps the application's own device),
//! [`executor::run`] executes a plan, and [`PreparedSweep`] records one into the
//! application's command encoders, frame after frame.

pub mod apps;
pub mod context;
pub mod demos;
pub mod error;
pub mod executor;
mod gpu;
pub mod io;
pub mod pointwise;
pub mod prepared;
pub mod spread;
mod workgroup_order;

pub use context::{AdapterSummary, BatchObserver, GpuContext, LLVMPIPE_LOOP_ITERATIONS};
pub use error::RuntimeError;
pub use executor::{
    BindingInput, RunOutput, RunReport, SweepJob, UploadedBinding, run, run_with, upload_binding,
};
pub use linesweep_core as core;
pub use linesweep_wgsl as wgsl;
pub use prepared::{PreparedSweep, SweepPipelines, SweepShape, TimestampSpan};
/// The wgpu this crate is built on, for applications that bring their own device.
pub use wgpu;
