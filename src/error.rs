//! Runtime errors.

use linesweep_core::SweepError;
use linesweep_wgsl::CodegenError;
use thiserror::Error;

/// Everything that can fail while running a sweep on a device.
#[derive(Debug, Error)]
pub enum RuntimeError {
    /// No adapter matched; the message says how to get one (e.g. lavapipe).
    #[error(
        "no GPU adapter found{0}; install Mesa's lavapipe (`apt-get install mesa-vulkan-drivers`) or pick one with LINESWEEP_ADAPTER"
    )]
    NoAdapter(String),
    /// The adapter refused to open a device.
    #[error("could not open a device on {adapter}: {message}")]
    RequestDevice {
        /// Adapter name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// Pattern or plan error.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// Kernel generation error.
    #[error(transparent)]
    Codegen(#[from] CodegenError),
    /// The inputs do not match the kernel.
    #[error("invalid input: {0}")]
    Input(String),
    /// wgpu reported an error (validation, out of memory, device lost).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// The device did not finish within the time limit.
    #[error("the GPU did not finish within {0} s")]
    Timeout(u64),
    /// A kernel's loop-limit probe ([`linesweep_wgsl::KernelOptions::loop_probe`]) found that
    /// the device ended loops early (llvmpipe's limit on loop iterations per invocation): the
    /// results would be cut short. Shorter ray segments give each thread fewer iterations.
    #[error(
        "the device ended the sweep's loops early (its limit on loop iterations per invocation): the result would be incomplete"
    )]
    LoopLimit,
}
