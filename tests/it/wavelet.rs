//! Integration tests: wavelet.
