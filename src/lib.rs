//! wavegate: a face-recognition security pipeline built on a fast lifting-wavelet edge detector.
//!
//! The data flow (see `DESIGN.md`): [`imageio`] decodes with limits into a [`Plane`];
//! [`wavelet`] transforms it; [`edges`] turns the detail coefficients into grey-level edge
//! strength; [`face`] detects, aligns and describes faces; [`subspace`] projects them;
//! [`matcher`] compares templates; [`gallery`] stores enrolled staff and its [`Checkpoint`]
//! decides and audits; [`metrics`] holds the numbers that decide; [`eval`] measures it all.
//!
//! The entry points are re-exported here; the modules stay reachable for the rest.
//!
//! ```no_run
//! # fn main() -> wavegate::Result<()> {
//! use wavegate::{Checkpoint, CheckpointOptions, Gallery, Key, Probe, StaffId};
//! let gallery = Gallery::open("gallery", &Key::resolve(None)?)?;
//! let mut checkpoint = Checkpoint::new(gallery, CheckpointOptions::default())?;
//! let frame = wavegate::imageio::read_grey("frame.png", &Default::default())?;
//! let outcome = checkpoint.verify(&Probe::frame(&frame, "camera 0"), &StaffId::new("s1")?)?;
//! println!("{:?} (score {:?})", outcome.decision, outcome.score);
//! # Ok(()) }
//! ```

#![deny(missing_docs)]
#![warn(unreachable_pub)]

pub mod edges;
pub mod error;
pub mod eval;
pub mod face;
mod font;
pub mod gallery;
pub mod hri;
pub mod imageio;
pub mod matcher;
pub mod metrics;
pub mod plane;
pub mod predict;
pub mod robot;
#[cfg(feature = "ros2-msg")]
pub mod ros2;
pub mod station;
pub mod subspace;
pub mod teleop;
pub mod wavelet;

pub use edges::wavelet_edges::{WaveletEdgeOptions, wavelet_edges, wavelet_edges_into};
pub use edges::{EdgeMap, Method};
pub use error::{Error, KeyError, Result};
pub use face::{FaceBox, FacePipeline, PipelineOptions};
pub use gallery::{
    AuditLog, AuditPolicy, Checkpoint, CheckpointOptions, Gallery, IdentifyOutcome, Key, Probe,
    VerifyOutcome,
};
pub use matcher::StaffId;
pub use subspace::SubspaceModel;
pub use wavelet::{Boundary, Wavelet, ilwt2, lwt2, wavedec2, waverec2};

/// The version of every JSON output's schema (the `schema_version` field of
/// [`gallery::VerifyOutcome`], [`gallery::IdentifyOutcome`] and the other `Serialize`
/// results the command line prints). Raised when a field is renamed or removed.
pub const SCHEMA_VERSION: u32 = 1;
pub use plane::Plane;
