//! linesweep-wgsl: generates line-sweep compute kernels in WGSL.
//!
//! A user describes a [`Condenser`] (what a ray remembers) and an [`Accumulator`] (how sweep
//! data becomes output) or a [`DirectStore`] (atomic output during the sweep) as WGSL
//! snippets; [`kernel::two_pass`] and [`kernel::direct`] assemble them with the framework
//! prelude from `shaders/` and validate the result with naga. Errors name the snippet and
//! line. Nothing here touches a GPU.

pub mod error;
pub mod kernel;
pub mod stores;
pub mod traits;
pub mod types;
pub mod unroll;
pub mod vector;

pub use error::CodegenError;
pub use kernel::{
    DriftSegments, Kernel, KernelOptions, LOOP_CUT_BINDING, MAX_THREAD_SCRATCH, Mode, THREAD_SCRATCH_BINDING,
    WORKGROUP_ORDER_BINDING, WorkgroupOrder,
};
pub use stores::{AtomicAddF32, AtomicAddU32};
pub use traits::{
    Access, Accumulator, Binding, Chunking, Condenser, DirectFinish, DirectOutput, DirectStore, Fetch,
    Parameter, ParameterValue, RayMemory, SecondSweep, ThreadScratch, WordSum,
};
pub use types::{StructDef, StructLayout, StructWriter, WgslType};
