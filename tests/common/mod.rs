//! Shared helpers of the GPU tests.
//!
//! A test binary's tests run on threads of one process, and they share one device, opened
//! once and never closed while the process runs: NVIDIA's Linux driver (580.178.04, H100) hung
//! `tests/gpu_direct_float.rs` in 4 of 8 runs when its threads each opened and closed a
//! device of their own at once, and still in 2 of 28 with the runtime opening devices one at
//! a time. A test that opens a device of its own, or that must be the only one using the
//! shared device, runs alone ([`alone`]).

use std::ops::Deref;
use std::sync::{OnceLock, PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};

use linesweep::GpuContext;

/// Held for reading by every test on the shared device ([`gpu`]) and for writing by a test
/// that must run alone ([`alone`]).
static GPU_TURN: RwLock<()> = RwLock::new(());

/// The process's test device, opened by the first test that asks. Without an adapter the
/// test is skipped with a message, except when `CI=true`, where a missing adapter fails the
/// test.
fn context() -> Option<&'static GpuContext> {
    static CONTEXT: OnceLock<Result<GpuContext, String>> = OnceLock::new();
    match CONTEXT.get_or_init(|| GpuContext::new().map_err(|e| e.to_string())) {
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

/// The shared test device while the test holds its turn (`T`: a guard of [`GPU_TURN`]).
pub(crate) struct OnGpu<T> {
    _turn: T,
    ctx: &'static GpuContext,
}

impl<T> Deref for OnGpu<T> {
    type Target = GpuContext;
    fn deref(&self) -> &GpuContext {
        self.ctx
    }
}

/// The shared test device ([`context`]) for a test that runs beside others: `None` (skip)
/// without an adapter outside CI.
pub(crate) fn gpu() -> Option<OnGpu<RwLockReadGuard<'static, ()>>> {
    let turn = GPU_TURN.read().unwrap_or_else(PoisonError::into_inner);
    context().map(|ctx| OnGpu { _turn: turn, ctx })
}

/// The shared test device for a test that must run alone: one that opens devices of its own,
/// or whose checks another test's runs on the device would disturb. It waits until no other
/// test holds a turn, and none starts until it ends.
#[allow(dead_code, reason = "only the test binaries that have such tests call it")]
pub(crate) fn alone() -> Option<OnGpu<RwLockWriteGuard<'static, ()>>> {
    let turn = GPU_TURN.write().unwrap_or_else(PoisonError::into_inner);
    context().map(|ctx| OnGpu { _turn: turn, ctx })
}
