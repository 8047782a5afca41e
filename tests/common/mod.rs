//! Shared helpers of the GPU tests.

use linesweep::GpuContext;

/// The test device. Without an adapter the test is skipped with a message, except when
/// `CI=true`, where a missing adapter fails the test.
pub(crate) fn gpu() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true but no GPU adapter: {e}")
        }
        Err(e) => {
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}
