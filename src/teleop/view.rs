//! What the viewer reports: frames shown on time, lines concealed, frames predicted, packet
//! counts, the time of each concealment step, and with the true frames the PSNR of what
//! was shown.

use crate::plane::Plane;
use crate::teleop::jitter::{FrameKind, PacketCounts};
use crate::teleop::receiver::Shown;

/// PSNR counted for a frame shown identical to the truth (so that means stay finite).
pub const PSNR_CAP_DB: f64 = 100.0;

/// PSNR in dB (peak 255) of `shown` against `truth`, at most [`PSNR_CAP_DB`]; `None` when
/// the sizes differ.
// A private stand-in until `metrics::psnr` lands; same definition (peak 255, mean over
// all pixels).
pub fn psnr_capped(shown: &Plane<u8>, truth: &Plane<u8>) -> Option<f64> {
    if shown.dims() != truth.dims() || shown.data().is_empty() {
        return None;
    }
    let sum: u64 = shown
        .data()
        .iter()
        .zip(truth.data())
        .map(|(&a, &b)| u64::from(a.abs_diff(b)).pow(2))
        .sum();
    let mse = sum as f64 / shown.data().len() as f64;
    if mse == 0.0 {
        return Some(PSNR_CAP_DB);
    }
    Some((10.0 * (255.0f64 * 255.0 / mse).log10()).min(PSNR_CAP_DB))
}

/// Step times of the concealment, in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepMs {
    /// Median over shown frames.
    pub median: f64,
    /// Slowest frame.
    pub max: f64,
}

/// The viewer's report (`wavegate teleop view --json` prints it).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ViewSummary {
    /// Frames shown.
    pub frames: u64,
    /// Frames ready by their deadline.
    pub on_time: u64,
    /// Rows filled in partly received frames.
    pub lines_concealed: u64,
    /// Frames of which nothing arrived, shown as the prediction.
    pub frames_predicted: u64,
    /// Packet counters.
    pub packets: PacketCounts,
    /// Mean PSNR of the shown frames against the truth (identical frames count as
    /// [`PSNR_CAP_DB`]); `None` without the truth.
    pub psnr_mean: Option<f64>,
    /// Mean SSIM against the truth; `None` until the metrics module provides SSIM.
    pub ssim_mean: Option<f64>,
    /// Frames with some lines filled.
    pub frames_concealed: u64,
    /// Time of the predict-and-conceal step.
    pub step_ms: StepMs,
    /// Shown frames that had no true frame to compare with (beyond the truth's length).
    pub frames_without_truth: u64,
}

/// Accumulates a [`ViewSummary`] frame by frame.
#[derive(Clone, Debug, Default)]
pub struct ViewStats {
    summary: ViewSummary,
    psnr_sum: f64,
    psnr_count: u64,
    steps_ms: Vec<f64>,
}

impl ViewStats {
    /// Empty statistics.
    pub fn new() -> Self {
        Self::default()
    }

    /// Frames recorded so far.
    pub fn frames(&self) -> u64 {
        self.summary.frames
    }

    /// Records one shown frame, compared with `truth` when given (the true frame of the
    /// same slot).
    pub fn record(&mut self, shown: &Shown<'_>, truth: Option<&Plane<u8>>) {
        let s = &mut self.summary;
        s.frames += 1;
        s.on_time += u64::from(shown.on_time);
        match shown.shown.kind {
            FrameKind::Real => {}
            FrameKind::Concealed { lines } => {
                s.frames_concealed += 1;
                s.lines_concealed += lines as u64;
            }
            FrameKind::Predicted => s.frames_predicted += 1,
        }
        self.steps_ms.push(shown.shown.step.as_secs_f64() * 1e3);
        if let Some(p) = truth.and_then(|t| psnr_capped(shown.shown.frame, t)) {
            self.psnr_sum += p;
            self.psnr_count += 1;
        } else {
            s.frames_without_truth += 1;
        }
    }

    /// The report, with the receiver's packet counts; `with_truth` says whether PSNR was
    /// asked for.
    pub fn summary(&self, packets: PacketCounts, with_truth: bool) -> ViewSummary {
        let mut s = self.summary.clone();
        s.packets = packets;
        if !with_truth {
            s.frames_without_truth = 0;
        } else if self.psnr_count > 0 {
            s.psnr_mean = Some(self.psnr_sum / self.psnr_count as f64);
        }
        let mut steps = self.steps_ms.clone();
        steps.sort_by(f64::total_cmp);
        if let Some(&max) = steps.last() {
            s.step_ms = StepMs {
                median: steps[steps.len() / 2],
                max,
            };
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_matches_the_definition() {
        let a = Plane::filled(4, 4, 100u8);
        let mut b = a.clone();
        assert_eq!(psnr_capped(&a, &b), Some(PSNR_CAP_DB));
        b.set(0, 0, 110); // MSE = 100 / 16
        let expected = 10.0 * (255.0f64.powi(2) / (100.0 / 16.0)).log10();
        assert!((psnr_capped(&a, &b).unwrap() - expected).abs() < 1e-12);
        assert_eq!(psnr_capped(&a, &Plane::new(2, 2)), None);
    }
}
