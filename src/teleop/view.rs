//! What the viewer reports: frames shown on time, lines concealed, frames predicted, packet
//! counts, the time of each concealment step, the latency the receiver added, and with the
//! true frames the PSNR of what was shown. Predicted frames after the last frame that
//! arrived (the stream ended) are extrapolations of nothing: they are left out.

use crate::metrics::{self, Ssim};
use crate::plane::Plane;
use crate::teleop::jitter::{FrameKind, PacketCounts};
use crate::teleop::receiver::ReceivedFrame;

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

/// Added latency (last packet in → frame shown), in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct LatencyMs {
    /// Median over the frames that had packets.
    pub median: f64,
    /// Largest.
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
    /// Added latency of the frames that had packets.
    pub latency_ms: LatencyMs,
    /// Predicted frames shown after the last frame that arrived, left out of every other
    /// figure (the stream had ended).
    pub predicted_after_end: u64,
    /// Why packets were refused, one line (`None` when none was).
    pub refused: Option<String>,
}

/// One predicted frame not yet counted (it counts once a later frame arrives).
#[derive(Clone, Copy, Debug, Default)]
struct Tentative {
    on_time: bool,
    step_ms: f64,
    score: Option<FrameScore>,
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
    latencies_ms: Vec<f64>,
    tentative: Vec<Tentative>,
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

    /// Predicted frames recorded since the last frame that arrived (not counted unless a
    /// frame arrives after them).
    pub fn pending_predicted(&self) -> usize {
        self.tentative.len()
    }

    /// Records one shown frame, compared with `truth` when given (the true frame of the
    /// same slot). A predicted frame counts only once a later frame arrived.
    pub fn record(&mut self, shown: &ReceivedFrame<'_>, truth: Option<&Plane<u8>>) {
        let score = truth.and_then(|t| score_frame(shown.shown.frame, t, &mut self.ssim));
        let entry = Tentative {
            on_time: shown.on_time,
            step_ms: shown.shown.step.as_secs_f64() * 1e3,
            score,
        };
        let lines = match shown.shown.kind {
            FrameKind::Predicted => {
                self.tentative.push(entry);
                return;
            }
            FrameKind::Real => None,
            FrameKind::Concealed { lines } => Some(lines),
        };
        for t in std::mem::take(&mut self.tentative) {
            self.summary.frames_predicted += 1;
            self.count(t);
        }
        if let Some(lines) = lines {
            self.summary.frames_concealed += 1;
            self.summary.lines_concealed += lines as u64;
        }
        if let Some(l) = shown.latency {
            self.latencies_ms.push(l.as_secs_f64() * 1e3);
        }
        self.count(entry);
    }

    fn count(&mut self, t: Tentative) {
        let s = &mut self.summary;
        s.frames += 1;
        s.on_time += u64::from(t.on_time);
        self.steps_ms.push(t.step_ms);
        if let Some(score) = t.score {
            self.psnr_sum += score.psnr;
            self.ssim_sum += score.ssim;
            self.psnr_count += 1;
        } else {
            s.frames_without_truth += 1;
        }
    }

    /// Notes why packets were refused (one line, from the receiver).
    pub fn set_refused(&mut self, reason: Option<String>) {
        self.summary.refused = reason;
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
        s.predicted_after_end = self.tentative.len() as u64;
        let (median, max) = median_max(&self.steps_ms);
        s.step_ms = StepMs { median, max };
        let (median, max) = median_max(&self.latencies_ms);
        s.latency_ms = LatencyMs { median, max };
        s
    }
}

/// Median and maximum of `values` (0 and 0 when empty).
fn median_max(values: &[f64]) -> (f64, f64) {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    match sorted.last() {
        Some(&max) => (sorted[sorted.len() / 2], max),
        None => (0.0, 0.0),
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

    fn received(kind: FrameKind, frame: &Plane<u8>, latency_ms: u64) -> ReceivedFrame<'_> {
        let now = std::time::Instant::now();
        ReceivedFrame {
            shown: crate::teleop::jitter::ShownFrame {
                index: 0,
                position: 0,
                timestamp: 0,
                kind,
                due: now,
                arrived: Some(now),
                step: std::time::Duration::ZERO,
                frame,
            },
            on_time: true,
            latency: (kind != FrameKind::Predicted)
                .then(|| std::time::Duration::from_millis(latency_ms)),
        }
    }

    #[test]
    fn predicted_frames_after_the_last_arrival_are_not_scored_or_counted() {
        let truth = Plane::from_fn(16, 12, |x, y| (x * 13 + y * 7) as u8);
        let grey = Plane::filled(16, 12, 128u8);
        let mut stats = ViewStats::new();
        stats.record(&received(FrameKind::Real, &truth, 1), Some(&truth));
        // A gap predicted, then a real frame: the gap counts.
        stats.record(&received(FrameKind::Predicted, &grey, 0), Some(&truth));
        stats.record(&received(FrameKind::Real, &truth, 3), Some(&truth));
        // The stream ends: the predictions after it do not.
        for _ in 0..10 {
            stats.record(&received(FrameKind::Predicted, &grey, 0), Some(&truth));
        }
        let s = stats.summary(PacketCounts::default(), true);
        assert_eq!(
            (s.frames, s.frames_predicted, s.predicted_after_end),
            (3, 1, 10)
        );
        let grey_psnr = score_frame(&grey, &truth, &mut Ssim::new()).unwrap().psnr;
        let mean = (2.0 * PSNR_CAP_DB + grey_psnr) / 3.0;
        assert!((s.psnr_mean.unwrap() - mean).abs() < 1e-9);
        assert_eq!((s.latency_ms.median, s.latency_ms.max), (3.0, 3.0));
    }
}
