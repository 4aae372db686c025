//! wavegate: a face-recognition security pipeline built on a fast lifting-wavelet edge detector.
//!
//! The data flow (see `DESIGN.md`): [`imageio`] decodes with limits into a [`Plane`];
//! [`wavelet`] transforms it; [`edges`] turns the detail coefficients into grey-level edge
//! strength; [`face`] detects, aligns and describes faces; [`subspace`] projects them;
//! [`matcher`] compares templates; [`gallery`] stores enrolled staff; [`eval`] measures it all.

pub mod edges;
pub mod error;
pub mod eval;
pub mod face;
pub mod gallery;
pub mod imageio;
pub mod matcher;
pub mod metrics;
pub mod plane;
pub mod predict;
pub mod subspace;
pub mod wavelet;

pub use error::{Error, Result};
pub use plane::Plane;
