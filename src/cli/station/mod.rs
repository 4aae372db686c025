//! `wavegate station` (placeholder until the station command lands): the page server.

// Used by the station command, which is not in this branch yet.
#[allow(dead_code)]
pub mod server;
