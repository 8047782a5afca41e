//! Ready direct-mode stores: atomic counters and sums.

use crate::traits::{DirectOutput, DirectStore, WordSum};

/// The compare-exchange f32 add of devices without f32 atomics.
const ATOMIC_ADD_F32_CAS: &str = include_str!("../../../shaders/atomic_add_f32_cas.wgsl");

/// Adds a `u32` sweep datum to `output[sample.cell]` with `atomicAdd`. Combined with packed
/// data (e.g. `(1u << 16u) | vote`) this is the 16/16-bit vote counter of thesis alg. 16.
#[derive(Debug, Clone, Copy, Default)]
pub struct AtomicAddU32;

impl DirectStore for AtomicAddU32 {
    fn name(&self) -> &str {
        "AtomicAddU32"
    }
    fn output(&self) -> DirectOutput {
        DirectOutput::AtomicU32
    }
    fn store(&self) -> String {
        "if (sample.cell != NO_CELL) { atomicAdd(&output[sample.cell], data); }".into()
    }
    fn combine(&self) -> Option<WordSum> {
        Some(WordSum::U32)
    }
}

/// Adds an `f32` sweep datum to `output[sample.cell]`: a native float `atomicAdd` where the
/// adapter has `SHADER_FLOAT32_ATOMIC`, otherwise a compare-exchange loop on the bits.
#[derive(Debug, Clone, Copy)]
pub struct AtomicAddF32 {
    /// Use the native float atomic.
    pub native: bool,
}

impl DirectStore for AtomicAddF32 {
    fn name(&self) -> &str {
        "AtomicAddF32"
    }
    fn output(&self) -> DirectOutput {
        if self.native { DirectOutput::AtomicF32 } else { DirectOutput::AtomicU32 }
    }
    fn store(&self) -> String {
        if self.native {
            "if (sample.cell != NO_CELL) { atomicAdd(&output[sample.cell], data); }".into()
        } else {
            "if (sample.cell != NO_CELL) { atomic_add_f32_cas(sample.cell, data); }".into()
        }
    }
    fn combine(&self) -> Option<WordSum> {
        Some(WordSum::F32)
    }
    fn helpers(&self) -> String {
        if self.native { String::new() } else { ATOMIC_ADD_F32_CAS.into() }
    }
}
