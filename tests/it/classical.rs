//! Integration tests: classical.
