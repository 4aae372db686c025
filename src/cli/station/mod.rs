//! `wavegate station` (placeholder until the station command lands): the page server and the
//! recording.

// Used by the station command, which is not in this branch yet.
#[allow(dead_code)]
pub mod server;

// `wavegate replay` reads with it; `wavegate station` (not in this branch yet) writes with it.
#[allow(dead_code)]
pub mod record;

// The live Foxglove server (cargo feature `foxglove`); `wavegate station --foxglove` uses it.
#[cfg(feature = "foxglove")]
#[allow(dead_code)]
pub mod foxglove;
