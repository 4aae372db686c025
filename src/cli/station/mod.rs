//! `wavegate station` (placeholder until the station command lands): the page server and the
//! recording.

// Used by the station command, which is not in this branch yet.
#[allow(dead_code)]
pub mod server;

// `wavegate station` and `wavegate replay` use it (dead code until they are wired).
#[allow(dead_code)]
pub mod record;
