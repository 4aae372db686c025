//! roberts (in progress).
