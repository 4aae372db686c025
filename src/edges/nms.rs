//! nms (in progress).
