//! The gallery: enrolled staff on disk, with crash-safe versioned storage, a keyed integrity
//! tag, calibrated thresholds and an append-only audit log of checkpoint decisions.

pub mod audit;
pub mod clock;
pub mod codec;
pub mod integrity;
pub mod manifest;
pub mod store;
