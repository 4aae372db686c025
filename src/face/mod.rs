//! face (in progress).
