//! Biometric metrics (in progress).
