//! The crate-wide error type.
//!
//! Every fallible public function returns [`Result`]. Errors name what is wrong
//! (the array, the index and the offending value) so that bad input can be fixed
//! without reading the source.

use thiserror::Error as ThisError;

/// Everything that can go wrong in `actinf`.
#[derive(Debug, ThisError)]
#[non_exhaustive]
pub enum Error {
    /// A numeric array had the wrong shape.
    #[error("shape mismatch in {what}: expected {expected}, found {found}")]
    Shape {
        /// Which array or argument.
        what: String,
        /// The expected shape, in words or numbers.
        expected: String,
        /// The shape that was given.
        found: String,
    },
    /// A value was outside its allowed domain (negative probability, NaN, …).
    #[error("invalid value in {what} at {index}: {value} ({reason})")]
    InvalidValue {
        /// Which array or argument.
        what: String,
        /// Where in it (e.g. `[2, 0, 1]`).
        index: String,
        /// The offending value, formatted.
        value: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A distribution did not normalise.
    #[error("{what} does not normalise at {index}: sum is {sum} (expected 1 within {tol})")]
    NotNormalised {
        /// Which array.
        what: String,
        /// Which column or slice.
        index: String,
        /// The sum that was found.
        sum: f64,
        /// The tolerance used.
        tol: f64,
    },
    /// An index (modality, factor, action, dependency) was out of range.
    #[error("index out of range in {what}: {index} (must be < {bound})")]
    OutOfRange {
        /// Which index.
        what: String,
        /// The offending index.
        index: usize,
        /// The exclusive upper bound.
        bound: usize,
    },
    /// A configuration or argument was inconsistent.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A matrix that must be positive definite was not.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        what: String,
    },
    /// Malformed input file (JSON, text, image).
    #[error("parse error in {source_name}: {message}")]
    Parse {
        /// The file or stream that failed to parse.
        source_name: String,
        /// What went wrong and where.
        message: String,
    },
    /// Underlying I/O failure.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// The path involved.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A numerical computation produced a non-finite value.
    #[error("numerical failure in {0}")]
    Numerical(String),
}

/// Shorthand for `std::result::Result<T, actinf::Error>`.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Builds an [`Error::Io`] for `path`.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}
