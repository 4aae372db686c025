//! The library's one error type, split by who is at fault.

use std::path::PathBuf;

/// Everything that can go wrong in the wavegate library.
///
/// A rejected face is never an error: it is a result. Errors are for bad input,
/// bad parameters and broken stores.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read or written.
    /// The message already carries the I/O error, so it is not also chained as `source()`
    /// (printing the chain would repeat it).
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// The bytes are not a valid image of a format we read.
    #[error("{path}: cannot decode image: {reason}")]
    Decode { path: PathBuf, reason: String },
    /// The file is a format we do not read.
    #[error("{path}: unsupported image format (expected PNG, JPEG, PGM/PPM, BMP, GIF or TIFF)")]
    UnsupportedFormat { path: PathBuf },
    /// The image is over the configured size limits.
    #[error("{path}: image is {width}x{height}, over the limit of {limit}")]
    TooLarge {
        path: PathBuf,
        width: u32,
        height: u32,
        limit: String,
    },
    /// A parameter is outside its valid range.
    #[error("invalid parameter {name} = {value}: expected {expected}")]
    Parameter {
        name: &'static str,
        value: String,
        expected: &'static str,
    },
    /// Two inputs that must agree in shape do not.
    #[error("shape mismatch: {what}: expected {expected}, got {got}")]
    Shape {
        what: &'static str,
        expected: String,
        got: String,
    },
    /// A stored file (gallery, model, fixture) is damaged or inconsistent.
    #[error("{path}: {reason}")]
    Corrupt { path: PathBuf, reason: String },
    /// A network socket could not be opened, bound or used (port in use, no route, ...).
    #[error("{address}: {cause}")]
    Socket {
        /// The address concerned (`127.0.0.1:5000`).
        address: String,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// A numerical routine failed (for example a decomposition did not converge).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// Anything else that is the input's fault, with a message that says what.
    #[error("{0}")]
    Invalid(String),
}

/// `Result` with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            cause: source,
        }
    }
}
