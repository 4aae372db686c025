//! Numbers that decide: biometric thresholds and error rates (FMR / FNMR, EER, FPIR).
//!
//! This module sits below everything that reports a number (the gallery calibrates its
//! threshold here; [`crate::eval`] measures with it) and uses nothing else in the crate.

pub mod biometric;
