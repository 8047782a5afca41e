//! linesweep-core: the GPU-free half of linesweep.
//!
//! Problem spaces ([`space`]), direction sets ([`directions`]), sweep patterns with their
//! storage layout ([`pattern`]), sweep plans that fit device limits ([`plan`]) and the CPU
//! reference executor ([`cpu`]). Coordinates are in cell units throughout.

pub mod cpu;
pub mod directions;
pub mod error;
pub mod pattern;
pub mod plan;
pub mod rng;
pub mod space;
pub mod vector;

pub use directions::{DirectionSet, SpreadOptions};
pub use error::{Result, SweepError};
pub use pattern::{PatternKind, StorageLayout, SweepPattern, build_patterns};
pub use plan::{PlanLimits, SweepPlan};
pub use space::{BallSpace, BoxSpace, CellGrid, ProblemSpace};
