//! hysteresis (in progress).
