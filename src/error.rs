//! Errors for bad input (rejected before any computation starts).
//!
//! Outcomes of a computation (converged, not converged, invalid contact set, ...) are *not*
//! errors: every solver returns a solution carrying a [`crate::model::Status`]. An `Error`
//! means the request itself cannot be honoured, and its message names the offending value
//! and the allowed range so that the user can fix the input.

use thiserror::Error;

/// Everything that can be wrong with a request.
#[derive(Debug, Error)]
pub enum Error {
    /// A parameter is outside its allowed range.
    #[error("invalid {name} = {value}: {allowed}")]
    InvalidParameter {
        /// Parameter name as the user wrote it (e.g. `area`, `--volume`).
        name: &'static str,
        /// The value that was given.
        value: f64,
        /// What the allowed range is, in words.
        allowed: String,
    },
    /// A combination of parameters has no solution (e.g. `v > a^{3/2}`).
    #[error("{0}")]
    Infeasible(String),
    /// An input mesh is unusable; the message names the offending element.
    #[error("invalid mesh: {0}")]
    Mesh(String),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file could be read but its contents are malformed.
    #[error("{path}:{line}: {msg}")]
    Parse {
        /// The file involved.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        msg: String,
    },
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;
