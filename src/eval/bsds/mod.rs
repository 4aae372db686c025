//! BSDS500 boundary benchmark (in progress).
