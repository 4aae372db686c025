//! Integration tests: subspace.
