//! Typed errors of the pattern math.

use thiserror::Error;

/// Everything that can go wrong while describing a sweep: each message says what to change.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SweepError {
    /// A sweep needs at least one direction.
    #[error("no sweep directions: ask for at least one direction")]
    NoDirections,
    /// The grid (ray spacing and step) must be a positive finite number of cell units.
    #[error("grid spacing {0} is not a positive finite number; use a spacing > 0 in cell units")]
    InvalidGrid(f64),
    /// The problem space is empty, degenerate or not finite.
    #[error("problem space is empty or degenerate: {0}")]
    DegenerateSpace(String),
    /// Two inputs disagree on the dimension.
    #[error("dimension mismatch: {what} has {found} dimensions, expected {expected}")]
    DimensionMismatch {
        /// What had the wrong dimension.
        what: &'static str,
        /// The dimension the sweep uses.
        expected: usize,
        /// The dimension that was given.
        found: usize,
    },
    /// A direction vector is zero, not finite or otherwise unusable.
    #[error("invalid direction: {0}")]
    InvalidDirection(String),
    /// The pattern is not available in this dimension.
    #[error("{pattern} patterns need a dimension in {supported}, got {dim}")]
    UnsupportedDimension {
        /// The pattern asked for.
        pattern: &'static str,
        /// Dimensions it supports.
        supported: &'static str,
        /// Dimension asked for.
        dim: usize,
    },
    /// The memory budget cannot hold a single ray.
    #[error(
        "a budget of {budget} bytes per binding cannot hold even one ray ({needed} bytes); raise the budget"
    )]
    BudgetTooSmall {
        /// The budget in bytes.
        budget: u64,
        /// The bytes the smallest unit (one ray, or one lookup table) needs.
        needed: u64,
    },
    /// A size exceeds what 32-bit GPU indexing can address.
    #[error("too large: {0}")]
    TooLarge(String),
}

/// Result with [`SweepError`].
pub type Result<T> = std::result::Result<T, SweepError>;
