//! sobel (in progress).
