//! canny (in progress).
