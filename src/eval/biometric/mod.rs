//! Face-recognition measurement: the DET picture and the face recognition protocols, built
//! on the error rates in [`crate::metrics::biometric`] (re-exported here).

pub mod det_png;
pub mod faces;

pub use crate::metrics::biometric::*;
pub use det_png::write_det_png;
