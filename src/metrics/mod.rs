//! Numbers that decide: biometric thresholds and error rates (FMR / FNMR, EER, FPIR), and
//! image-quality measurements (PSNR, SSIM).
//!
//! This module sits below everything that reports a number (the gallery calibrates its
//! threshold here; [`crate::teleop`] and [`crate::eval`] measure with it) and uses nothing
//! else in the crate.
//!
//! * [`biometric`]: FMR / FNMR, EER, the threshold for a target FMR.
//! * [`psnr`] is the peak signal-to-noise ratio for 8-bit planes (peak 255), as
//!   scikit-image's `peak_signal_noise_ratio(a, b, data_range=255)`.
//! * [`ssim`] is the mean structural similarity with scikit-image's
//!   `structural_similarity(a, b, data_range=255)` defaults (7×7 uniform window, sample
//!   covariance, K1 = 0.01, K2 = 0.03, the mean taken away from a 3-pixel border);
//!   [`Ssim`] keeps its buffers for per-frame use.

pub mod biometric;
mod psnr;
mod ssim;

pub use psnr::{PEAK_8BIT, PSNR_CAP_DB, mse, psnr, psnr_capped};
pub use ssim::{SSIM_WINDOW, Ssim, ssim};
