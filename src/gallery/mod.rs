//! gallery (in progress).
