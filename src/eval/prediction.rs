//! Prediction runs: every predictor on every frame of a sequence, scored by PSNR and SSIM
//! against the true frame and timed in thread CPU time, with the pictures behind the scores.

use crate::error::{Error, Result};
use crate::metrics::{Ssim, psnr_capped};
use crate::plane::Plane;
use crate::predict::Predictor;

/// Which frames are predicted: targets `from..=to` (indices into the sequence).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct FrameRange {
    /// First target frame (at least 1; history comes from the frames before it).
    pub from: usize,
    /// Last target frame, inclusive.
    pub to: usize,
}

/// One method's score on one frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrameScore {
    /// The predictor's name.
    pub method: String,
    /// PSNR of the prediction against the true frame, dB (peak 255; identical frames score
    /// [`crate::metrics::PSNR_CAP_DB`]).
    pub psnr: f64,
    /// Mean SSIM against the true frame.
    pub ssim: f64,
    /// Thread CPU time of the prediction, milliseconds.
    pub ms: f64,
}

/// Every method's score on one target frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrameResult {
    /// Index of the target frame in the sequence.
    pub frame: usize,
    /// One score per method, in the run's method order.
    pub results: Vec<FrameScore>,
}

/// One method over the whole run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MethodSummary {
    /// The predictor's name.
    pub method: String,
    /// Mean PSNR over the target frames, dB.
    pub psnr_mean: f64,
    /// Mean SSIM over the target frames.
    pub ssim_mean: f64,
    /// `psnr_mean` minus repeat's `psnr_mean` (repeat is always run).
    pub gain_db_over_repeat: f64,
    /// Median thread CPU time per prediction, milliseconds.
    pub ms_median: f64,
}

/// The result of [`run_prediction`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PredictionRun {
    /// Number of target frames.
    pub frames: usize,
    /// One summary per method, in the order given.
    pub methods: Vec<MethodSummary>,
    /// Per-frame scores.
    pub per_frame: Vec<FrameResult>,
}

/// Predicts every target frame of `frames` with every predictor (each from up to its
/// `history_len` frames before the target) and scores it; `on_prediction(t, k, truth,
/// prediction)` sees each prediction (to write pictures). The predictors must include one
/// named `repeat` (the gains are over it). Errors on an empty or out-of-range `range`, on
/// frames of different sizes, or when `on_prediction` fails.
pub fn run_prediction(
    frames: &[Plane<u8>],
    predictors: &mut [Box<dyn Predictor + Send>],
    range: FrameRange,
    mut on_prediction: impl FnMut(usize, usize, &Plane<u8>, &Plane<u8>) -> Result<()>,
) -> Result<PredictionRun> {
    if range.from == 0 || range.from > range.to || range.to >= frames.len() {
        return Err(Error::Parameter {
            name: "frame range",
            value: format!("{}..={} of {} frames", range.from, range.to, frames.len()),
            expected: "1 <= from <= to < number of frames",
        });
    }
    let repeat = predictors
        .iter()
        .position(|p| p.name() == "repeat")
        .ok_or(Error::Parameter {
            name: "predictors",
            value: "no repeat".into(),
            expected: "the repeat baseline among them (gains are over it)",
        })?;
    let mut ssim = Ssim::new();
    let mut out = Plane::new(0, 0);
    let mut per_frame = Vec::with_capacity(range.to - range.from + 1);
    for t in range.from..=range.to {
        let mut results = Vec::with_capacity(predictors.len());
        for (k, p) in predictors.iter_mut().enumerate() {
            let depth = p.history_len().clamp(1, t);
            let history: Vec<&Plane<u8>> = (1..=depth).map(|d| &frames[t - d]).collect();
            let start = thread_cpu_seconds();
            p.predict_into(&history, &mut out)?;
            let ms = (thread_cpu_seconds() - start) * 1e3;
            let truth = &frames[t];
            results.push(FrameScore {
                method: p.name().to_string(),
                psnr: psnr_capped(truth, &out)?,
                ssim: ssim.compute(truth, &out)?,
                ms,
            });
            on_prediction(t, k, truth, &out)?;
        }
        per_frame.push(FrameResult { frame: t, results });
    }
    let n = per_frame.len() as f64;
    let mut methods: Vec<MethodSummary> = predictors
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let scores = per_frame.iter().map(|f| &f.results[k]);
            let mut ms: Vec<f64> = scores.clone().map(|s| s.ms).collect();
            ms.sort_by(f64::total_cmp);
            MethodSummary {
                method: p.name().to_string(),
                psnr_mean: scores.clone().map(|s| s.psnr).sum::<f64>() / n,
                ssim_mean: scores.map(|s| s.ssim).sum::<f64>() / n,
                gain_db_over_repeat: 0.0,
                ms_median: ms[ms.len() / 2],
            }
        })
        .collect();
    let base = methods[repeat].psnr_mean;
    for m in &mut methods {
        m.gain_db_over_repeat = m.psnr_mean - base;
    }
    Ok(PredictionRun {
        frames: per_frame.len(),
        methods,
        per_frame,
    })
}

/// The picture behind a score: truth | prediction | absolute error × `error_gain`
/// (clamped to 255), side by side.
pub fn triptych(truth: &Plane<u8>, prediction: &Plane<u8>, error_gain: u8) -> Result<Plane<u8>> {
    if truth.dims() != prediction.dims() {
        return Err(Error::Shape {
            what: "prediction beside its true frame",
            expected: format!("{}x{}", truth.width(), truth.height()),
            got: format!("{}x{}", prediction.width(), prediction.height()),
        });
    }
    let (w, h) = truth.dims();
    let mut out = Plane::new(3 * w, h);
    for y in 0..h {
        let (t, p) = (truth.row(y), prediction.row(y));
        let row = out.row_mut(y);
        row[..w].copy_from_slice(t);
        row[w..2 * w].copy_from_slice(p);
        for ((o, &a), &b) in row[2 * w..].iter_mut().zip(t).zip(p) {
            *o = (u16::from(a.abs_diff(b)) * u16::from(error_gain)).min(255) as u8;
        }
    }
    Ok(out)
}

/// Seconds of CPU time used by the calling thread (wall time where no such clock exists).
fn thread_cpu_seconds() -> f64 {
    super::clock::thread_cpu_seconds().unwrap_or_else(wall_seconds)
}

fn wall_seconds() -> f64 {
    use std::sync::OnceLock;
    static ORIGIN: OnceLock<std::time::Instant> = OnceLock::new();
    ORIGIN
        .get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predict::Method;

    #[test]
    fn scores_every_method_and_gains_are_over_repeat() {
        let frames: Vec<Plane<u8>> = (0..4)
            .map(|k| Plane::from_fn(16, 12, |x, y| ((x * 9 + y * 5 + 3 * k) % 256) as u8))
            .collect();
        let mut ps = vec![Method::Repeat.predictor(), Method::Linear.predictor()];
        let mut seen = 0;
        let run = run_prediction(
            &frames,
            &mut ps,
            FrameRange { from: 2, to: 3 },
            |_, _, _, _| {
                seen += 1;
                Ok(())
            },
        )
        .unwrap();
        assert_eq!((run.frames, seen), (2, 4));
        assert_eq!(run.methods[0].gain_db_over_repeat, 0.0);
        // The ramp moves by 3 grey levels a frame: linear extrapolation is exact.
        assert_eq!(
            run.per_frame[0].results[1].psnr,
            crate::metrics::PSNR_CAP_DB
        );
        let bad = FrameRange { from: 0, to: 3 };
        assert!(run_prediction(&frames, &mut ps, bad, |_, _, _, _| Ok(())).is_err());
    }

    #[test]
    fn triptych_puts_truth_prediction_and_error_side_by_side() {
        let a = Plane::filled(2, 1, 10u8);
        let b = Plane::filled(2, 1, 13u8);
        let t = triptych(&a, &b, 4).unwrap();
        assert_eq!(t.data(), &[10, 10, 13, 13, 12, 12]);
    }
}
