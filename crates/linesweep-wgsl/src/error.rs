//! Code generation errors.

use thiserror::Error;

/// A generated kernel failed to parse or validate; the location names the snippet.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CodegenError {
    /// WGSL syntax or type error found by naga's parser.
    #[error("WGSL error in {snippet}, line {line}: {message}")]
    Parse {
        /// The snippet holding the error (e.g. `condenser MaxCondenser: digest`).
        snippet: String,
        /// Line within the snippet (1-based).
        line: usize,
        /// naga's message.
        message: String,
    },
    /// The module parsed but naga's validator rejected it.
    #[error("WGSL validation error in {snippet}, line {line}: {message}")]
    Validation {
        /// The snippet holding the error.
        snippet: String,
        /// Line within the snippet (1-based).
        line: usize,
        /// naga's message.
        message: String,
    },
    /// The kernel options are invalid.
    #[error("invalid kernel options: {0}")]
    Options(String),
}
