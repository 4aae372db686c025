//! subspace (in progress).
