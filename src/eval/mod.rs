//! Measurement: the BSDS500 boundary benchmark and the biometric metrics.

pub mod biometric;
pub mod bsds;
pub mod clock;
pub mod prediction;
