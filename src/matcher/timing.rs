//! The record of one timed 1:N search configuration, as `wavegate bench match --json`
//! prints it.

use serde::Serialize;

/// Time per query of one search path at one gallery size.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SearchTiming {
    /// The search path: `scan` (the blocked matrix) or `tree` (the kiddo k-d tree).
    pub name: &'static str,
    /// Number of templates searched.
    pub templates: usize,
    /// Template length.
    pub dims: usize,
    /// Median over the timed queries, in milliseconds.
    pub median_ms: f64,
    /// Fastest query, in milliseconds.
    pub min_ms: f64,
    /// Slowest query, in milliseconds.
    pub max_ms: f64,
}
