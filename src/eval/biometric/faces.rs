//! Face recognition protocols (in progress).
