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
    #[error("invalid {name} = {}: {allowed}", shown(*.value))]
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

/// A value as a message shows it: as Rust prints it (the shortest decimal that reads back
/// the same), in scientific notation when that would run to many digits (|x| ≥ 1e15 or
/// 0 < |x| < 1e-4: `1e300`, not three hundred digits).
fn shown(x: f64) -> String {
    if x != 0.0 && x.is_finite() && (x.abs() >= 1e15 || x.abs() < 1e-4) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_in_messages_are_short() {
        let e = |value: f64| {
            Error::InvalidParameter {
                name: "field",
                value,
                allowed: "x".into(),
            }
            .to_string()
        };
        assert_eq!(e(1e300), "invalid field = 1e300: x");
        assert_eq!(e(-1000.0), "invalid field = -1000: x");
        assert_eq!(e(1e-8), "invalid field = 1e-8: x");
        assert_eq!(e(0.8), "invalid field = 0.8: x");
        assert_eq!(e(f64::NAN), "invalid field = NaN: x");
    }
}
