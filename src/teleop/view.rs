//! What the viewer reports: frames shown on time, lines concealed, frames predicted, packet
//! counts, the time of each concealment step, and with the true frames the PSNR of what
//! was shown.

use crate::metrics::{self, Ssim};
use crate::plane::Plane;
use crate::teleop::jitter::{FrameKind, PacketCounts};
use crate::teleop::receiver::Shown;

/// PSNR counted for a frame shown identical to the truth (so that means stay finite):
/// [`crate::metrics::psnr`] gives `f64::INFINITY` there, which the viewer caps at this.
pub const PSNR_CAP_DB: f64 = 100.0;

/// PSNR and SSIM of one shown frame against its true frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FrameScore {
    /// [`crate::metrics::psnr`] in dB (peak 255), at most [`PSNR_CAP_DB`].
    pub psnr: f64,
    /// [`crate::metrics::ssim`] (scikit-image's defaults).
    pub ssim: f64,
}

/// Scores `shown` against `truth` with [`crate::metrics::psnr`] (capped at
/// [`PSNR_CAP_DB`]) and SSIM in the kept workspace `ssim`; `None` when the sizes differ or
/// the frames are too small for SSIM's 7 × 7 window.
pub fn score_frame(shown: &Plane<u8>, truth: &Plane<u8>, ssim: &mut Ssim) -> Option<FrameScore> {
    let psnr = metrics::psnr(shown, truth).ok()?.min(PSNR_CAP_DB);
    let ssim = ssim.compute(shown, truth).ok()?;
    Some(FrameScore { psnr, ssim })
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
    /// Mean SSIM ([`crate::metrics::ssim`]) of the shown frames against the truth; `None`
    /// without the truth.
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
    ssim_sum: f64,
    psnr_count: u64,
    ssim: Ssim,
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
        let frame = shown.shown.frame;
        if let Some(score) = truth.and_then(|t| score_frame(frame, t, &mut self.ssim)) {
            self.psnr_sum += score.psnr;
            self.ssim_sum += score.ssim;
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
            s.ssim_mean = Some(self.ssim_sum / self.psnr_count as f64);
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
    fn scores_are_the_metrics_with_identical_frames_capped() {
        let a = Plane::from_fn(16, 12, |x, y| (x * 13 + y * 7) as u8);
        let mut b = a.clone();
        let mut ws = Ssim::new();
        let same = score_frame(&a, &b, &mut ws).unwrap();
        assert_eq!(same.psnr, PSNR_CAP_DB);
        assert!((same.ssim - 1.0).abs() < 1e-12);
        b.set(3, 4, 200); // one pixel off: MSE = d^2 / 192
        let d = f64::from(200u8.abs_diff(a.get(3, 4)));
        let expected = 10.0 * (255.0f64.powi(2) / (d * d / 192.0)).log10();
        let s = score_frame(&a, &b, &mut ws).unwrap();
        assert!((s.psnr - expected).abs() < 1e-12);
        assert!((s.ssim - metrics::ssim(&a, &b).unwrap()).abs() < 1e-12);
        assert!(s.ssim < 1.0);
        assert_eq!(score_frame(&a, &Plane::new(2, 2), &mut ws), None);
    }
}
