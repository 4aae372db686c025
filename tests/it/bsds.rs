//! Integration tests: bsds.
