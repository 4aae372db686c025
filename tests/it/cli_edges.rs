//! Integration tests: cli_edges.
