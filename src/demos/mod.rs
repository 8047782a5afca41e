//! Demonstration kernels with CPU twins, used by `lscli demo` and the parity tests:
//! a two-pass running maximum and a direct-mode sample count.

pub mod running_max;
pub mod sample_count;
