//! edges (in progress).
