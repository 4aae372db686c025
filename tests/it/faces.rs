//! Integration tests: faces.
