//! prewitt (in progress).
