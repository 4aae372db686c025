//! wavelet (in progress).
