//! The library's one error type, split by who is at fault.

use std::path::PathBuf;

/// Everything that can go wrong in the wavegate library.
///
/// A rejected face is never an error: it is a result. Errors are for bad input,
/// bad parameters, broken stores, a busy gallery, and bugs ([`Error::Internal`]).
/// Messages name the file or value and what was expected; they never mention command-line
/// flags (the binary adds those hints).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The file could not be read or written.
    /// The message already carries the I/O error, so it is not also chained as `source()`
    /// (printing the chain would repeat it).
    #[error("{path}: {cause}")]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// A path names the wrong kind of thing (a directory where a file is expected, or the
    /// other way round).
    #[error("{path}: expected {expected}")]
    PathKind {
        /// The path given.
        path: PathBuf,
        /// What it should have been, e.g. "an image file, not a directory".
        expected: &'static str,
    },
    /// The bytes are not a valid image of a format we read.
    #[error("{path}: cannot decode image: {reason}")]
    Decode {
        /// The image file.
        path: PathBuf,
        /// What the decoder said.
        reason: String,
    },
    /// An image could not be encoded (written).
    #[error("{path}: cannot write image: {reason}")]
    Encode {
        /// The output file.
        path: PathBuf,
        /// What the encoder said.
        reason: String,
    },
    /// The file is a format we do not read.
    #[error("{path}: unsupported image format (expected PNG, JPEG, PGM/PPM, BMP, GIF or TIFF)")]
    UnsupportedFormat {
        /// The image file.
        path: PathBuf,
    },
    /// The image is over the configured size limits.
    #[error("{path}: image is {width}x{height}, over the limit of {limit}")]
    TooLarge {
        /// The image file.
        path: PathBuf,
        /// Its width (0 when only the file size was checked).
        width: u32,
        /// Its height (0 when only the file size was checked).
        height: u32,
        /// The limit it is over, in words.
        limit: String,
    },
    /// A parameter is outside its valid range.
    #[error("invalid parameter {name} = {value}: expected {expected}")]
    Parameter {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: String,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// Two inputs that must agree in shape do not.
    #[error("shape mismatch: {what}: expected {expected}, got {got}")]
    Shape {
        /// What was compared.
        what: &'static str,
        /// The shape needed.
        expected: String,
        /// The shape given.
        got: String,
    },
    /// An input that must not be empty is (an image, a signal, a sample set).
    #[error("{what} is empty: expected {expected}")]
    Empty {
        /// What is empty.
        what: &'static str,
        /// What was expected instead.
        expected: &'static str,
    },
    /// Fewer inputs than the computation needs.
    #[error("{what}: needs at least {needed}, got {got}")]
    TooFew {
        /// What is counted.
        what: &'static str,
        /// The least number that works.
        needed: usize,
        /// The number given.
        got: usize,
    },
    /// Input values that admit no answer: non-finite numbers, a zero vector with no
    /// direction, samples without variance, coinciding eye points.
    #[error("{what}: {reason}")]
    Degenerate {
        /// The input concerned.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A staff id that is not in the allowed form.
    #[error(
        "invalid staff id {value:?}: {reason} (expected 1 to {max} characters of \
         A-Z a-z 0-9 . _ -, not starting with '.', without '..')"
    )]
    StaffId {
        /// The id given.
        value: String,
        /// What is wrong with it.
        reason: String,
        /// The longest id allowed.
        max: usize,
    },
    /// The gallery key is missing or too short.
    #[error("{0}")]
    Key(KeyError),
    /// The gallery is being changed by another process; retrying soon will work.
    #[error("{path}: {reason}; try again")]
    Busy {
        /// The gallery directory.
        path: PathBuf,
        /// What was contended.
        reason: &'static str,
    },
    /// A directory holds no gallery.
    #[error("{path}: {reason}")]
    NotAGallery {
        /// The directory given.
        path: PathBuf,
        /// "gallery directory does not exist" or "not a gallery (no CURRENT file)".
        reason: &'static str,
    },
    /// A change names a staff id that is not enrolled.
    #[error("{path}: staff id {staff_id} is not enrolled")]
    NotEnrolled {
        /// The gallery directory.
        path: PathBuf,
        /// The id asked for.
        staff_id: String,
    },
    /// Images prepared in one acquisition mode (cropped or whole frame) offered to a gallery
    /// in the other.
    #[error("{path}: the gallery is in {gallery} mode, the images were prepared in {images} mode")]
    Mode {
        /// The gallery directory.
        path: PathBuf,
        /// The gallery's mode.
        gallery: String,
        /// The images' mode.
        images: String,
    },
    /// The gallery's live version is older than the newest version this checkpoint has
    /// accepted before (someone put an older, correctly signed version back).
    #[error(
        "{path}: gallery version {version} is older than version {accepted} accepted before \
         (recorded in {state}); refusing a rolled-back gallery"
    )]
    Rollback {
        /// The gallery directory.
        path: PathBuf,
        /// Its live version.
        version: u64,
        /// The newest version accepted before.
        accepted: u64,
        /// The state file that recorded it.
        state: PathBuf,
    },
    /// An image offered to a cropped-mode gallery does not have the size and shape of its
    /// face crops (for example a whole camera frame).
    #[error(
        "{path}: the gallery is in cropped mode (face crops of {crop_width}x{crop_height}, no \
         detection) and {image} is {width}x{height}, far from that size or shape; expected a \
         face crop like the enrolled ones"
    )]
    CropGeometry {
        /// The gallery directory.
        path: PathBuf,
        /// The image, as given.
        image: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// The enrolled crops' width.
        crop_width: u32,
        /// The enrolled crops' height.
        crop_height: u32,
    },
    /// A stored file (gallery, model, fixture) is damaged or inconsistent.
    #[error("{path}: {reason}")]
    Corrupt {
        /// The damaged file or directory.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A dataset directory does not hold what its layout needs.
    #[error("{path}: {reason}")]
    Dataset {
        /// The dataset directory or file.
        path: PathBuf,
        /// What is missing.
        reason: String,
    },
    /// One item of a batch failed; the inner error says how.
    #[error("{item}: {inner}")]
    Item {
        /// Which item (an image id, a file).
        item: String,
        /// The item's error.
        inner: Box<Error>,
    },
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
    /// A bug in wavegate: an internal invariant did not hold. Please report it.
    #[error("internal error (a bug in wavegate, please report it): {0}")]
    Internal(String),
}

/// What is wrong with the gallery key.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum KeyError {
    /// No key was given and the environment variable is unset.
    #[error("no gallery key: set {env} or give a key file")]
    Missing {
        /// The environment variable that was looked at.
        env: &'static str,
    },
    /// The key is shorter than the minimum.
    #[error("{from} holds {bytes} bytes, expected at least {min}")]
    Short {
        /// Where the key came from (a file path or the environment variable).
        from: String,
        /// Its length.
        bytes: usize,
        /// The minimum length.
        min: usize,
    },
    /// The key file can be read by other users (group or others have permissions on it).
    #[error("{path}: key file is readable by other users (mode {mode:o}); expected 0600 or 0400")]
    Exposed {
        /// The key file.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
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

    /// Whether the same call may succeed if retried (a gallery busy being changed).
    pub fn is_retryable(&self) -> bool {
        matches!(self, Error::Busy { .. })
    }
}
