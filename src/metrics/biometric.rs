//! Biometric error rates from similarity scores: FMR / FNMR at a threshold, the DET curve,
//! the equal error rate, FNMR at a target FMR, the threshold for a target FMR, and
//! open-set identification rate at a target FPIR.
//!
//! Convention everywhere: scores are similarities (higher = more alike) and a comparison
//! is **accepted when `score >= threshold`**. So
//! `FMR(t) = #{impostor ≥ t} / #impostor` and `FNMR(t) = #{genuine < t} / #genuine`.
//!
//! ```
//! use wavegate::metrics::biometric::{eer, fnmr_at_fmr, threshold_for_fmr};
//! let genuine = [0.6, 0.7, 0.8, 0.9];
//! let impostor = [0.1, 0.2, 0.3, 0.65];
//! let p = eer(&genuine, &impostor).unwrap();
//! assert_eq!((p.fmr, p.fnmr), (0.25, 0.25));
//! let t = threshold_for_fmr(&impostor, 0.0).unwrap();
//! assert!(t > 0.65 && t < 0.7);
//! assert_eq!(fnmr_at_fmr(&genuine, &impostor, 0.0).unwrap().fnmr, 0.25);
//! ```

use serde::Serialize;

/// Error rates at one threshold.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct OperatingPoint {
    /// Accept when `score >= threshold`.
    pub threshold: f32,
    /// False match rate: share of impostor scores accepted.
    pub fmr: f64,
    /// False non-match rate: share of genuine scores rejected.
    pub fnmr: f64,
}

impl OperatingPoint {
    /// `(fmr + fnmr) / 2`: the error rate reported for an EER point (equal to both at an
    /// exact crossing).
    pub fn mean_error(&self) -> f64 {
        0.5 * (self.fmr + self.fnmr)
    }
}

/// Open-set identification at one threshold.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct OpenSetPoint {
    /// Accept the rank-1 candidate when its score is `>= threshold`.
    pub threshold: f32,
    /// False positive identification rate: share of unknown probes whose best score is
    /// accepted.
    pub fpir: f64,
    /// Share of known probes whose rank-1 candidate is right and accepted.
    pub identification_rate: f64,
}

/// One known (enrolled) probe in an open-set test: was its rank-1 candidate the right
/// person, and with what score.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KnownProbe {
    /// The rank-1 candidate is the probe's true identity.
    pub correct: bool,
    /// The rank-1 score.
    pub score: f32,
}

fn sorted(scores: &[f32]) -> Option<Vec<f32>> {
    if scores.is_empty() || scores.iter().any(|s| s.is_nan()) {
        return None;
    }
    let mut v = scores.to_vec();
    v.sort_by(f32::total_cmp);
    Some(v)
}

/// Share of `sorted` (ascending) that is `>= t`.
fn share_at_least(sorted: &[f32], t: f32) -> f64 {
    (sorted.len() - sorted.partition_point(|&s| s < t)) as f64 / sorted.len() as f64
}

/// Share of `sorted` (ascending) that is `< t`.
fn share_below(sorted: &[f32], t: f32) -> f64 {
    sorted.partition_point(|&s| s < t) as f64 / sorted.len() as f64
}

/// FMR and FNMR at `threshold`; `None` when a set is empty or holds NaN.
pub fn rates_at(genuine: &[f32], impostor: &[f32], threshold: f32) -> Option<OperatingPoint> {
    let g = sorted(genuine)?;
    let i = sorted(impostor)?;
    Some(OperatingPoint {
        threshold,
        fmr: share_at_least(&i, threshold),
        fnmr: share_below(&g, threshold),
    })
}

/// The DET curve: one point per distinct score (as threshold), ascending thresholds (so
/// FMR falls and FNMR rises), ending just above the highest score (FMR = 0, FNMR = 1).
/// Empty when a set is empty or holds NaN.
pub fn det_curve(genuine: &[f32], impostor: &[f32]) -> Vec<OperatingPoint> {
    let (Some(g), Some(i)) = (sorted(genuine), sorted(impostor)) else {
        return Vec::new();
    };
    let mut thresholds: Vec<f32> = g.iter().chain(&i).copied().collect();
    thresholds.sort_by(f32::total_cmp);
    thresholds.dedup();
    if let Some(&top) = thresholds.last() {
        thresholds.push(top.next_up());
    }
    thresholds
        .into_iter()
        .map(|t| OperatingPoint {
            threshold: t,
            fmr: share_at_least(&i, t),
            fnmr: share_below(&g, t),
        })
        .collect()
}

/// The equal error point: the threshold where `|FMR − FNMR|` is smallest (ties: smallest
/// `FMR + FNMR`, then lowest threshold). Report [`OperatingPoint::mean_error`] as the EER.
/// `None` when a set is empty or holds NaN.
pub fn eer(genuine: &[f32], impostor: &[f32]) -> Option<OperatingPoint> {
    det_curve(genuine, impostor).into_iter().min_by(|a, b| {
        let da = (a.fmr - a.fnmr).abs();
        let db = (b.fmr - b.fnmr).abs();
        da.total_cmp(&db)
            .then((a.fmr + a.fnmr).total_cmp(&(b.fmr + b.fnmr)))
            .then(a.threshold.total_cmp(&b.threshold))
    })
}

fn valid_rate(r: f64) -> bool {
    (0.0..=1.0).contains(&r)
}

/// The lowest threshold whose FMR is at most `fmr` (accept when `score >= threshold`).
///
/// With `k = ⌊fmr · #impostor⌋` accepted impostors allowed, it is just above the
/// `(k+1)`-th highest impostor score (ties are all rejected), or the lowest impostor score
/// when every impostor may be accepted. `None` for an empty set, NaN scores, or `fmr`
/// outside `[0, 1]`.
pub fn threshold_for_fmr(impostor: &[f32], fmr: f64) -> Option<f32> {
    if !valid_rate(fmr) {
        return None;
    }
    let i = sorted(impostor)?;
    let n = i.len();
    // relative slack so that e.g. 0.01 · 200 counts as 2, not 1.9999999
    let allowed = ((fmr * n as f64) * (1.0 + 1e-12)).floor() as usize;
    if allowed >= n {
        return Some(i[0]);
    }
    Some(i[n - 1 - allowed].next_up())
}

/// FNMR at the lowest threshold whose FMR is at most `fmr` (see [`threshold_for_fmr`]).
pub fn fnmr_at_fmr(genuine: &[f32], impostor: &[f32], fmr: f64) -> Option<OperatingPoint> {
    let t = threshold_for_fmr(impostor, fmr)?;
    rates_at(genuine, impostor, t)
}

/// Open-set identification rate at the lowest threshold whose FPIR (share of `unknown`
/// rank-1 scores accepted) is at most `fpir`. `None` when a set is empty, holds NaN, or
/// `fpir` is outside `[0, 1]`.
pub fn identification_rate_at_fpir(
    known: &[KnownProbe],
    unknown: &[f32],
    fpir: f64,
) -> Option<OpenSetPoint> {
    if known.is_empty() || known.iter().any(|k| k.score.is_nan()) {
        return None;
    }
    let threshold = threshold_for_fmr(unknown, fpir)?;
    let u = sorted(unknown)?;
    let hits = known
        .iter()
        .filter(|k| k.correct && k.score >= threshold)
        .count();
    Some(OpenSetPoint {
        threshold,
        fpir: share_at_least(&u, threshold),
        identification_rate: hits as f64 / known.len() as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Slow obvious version: count directly.
    fn slow_rates(g: &[f32], i: &[f32], t: f32) -> (f64, f64) {
        let fm = i.iter().filter(|&&s| s >= t).count() as f64 / i.len() as f64;
        let fnm = g.iter().filter(|&&s| s < t).count() as f64 / g.len() as f64;
        (fm, fnm)
    }

    #[test]
    fn exact_eer_cases() {
        // perfectly separated: EER 0
        let p = eer(&[0.8, 0.9], &[0.1, 0.2, 0.3]).unwrap();
        assert_eq!((p.fmr, p.fnmr), (0.0, 0.0));
        assert!(p.threshold > 0.3 && p.threshold <= 0.8);
        // one swap in four: EER 1/4 exactly
        let p = eer(&[0.6, 0.7, 0.8, 0.9], &[0.1, 0.2, 0.3, 0.65]).unwrap();
        assert_eq!((p.fmr, p.fnmr), (0.25, 0.25));
        assert_eq!(p.threshold, 0.65);
        // identical distributions: EER 1/2
        let s = [0.1, 0.2, 0.3, 0.4];
        let p = eer(&s, &s).unwrap();
        assert_eq!(p.mean_error(), 0.5);
        // fully inverted: every genuine below every impostor, the rates cross at 100%
        let p = eer(&[0.1, 0.2], &[0.8, 0.9]).unwrap();
        assert_eq!(p.mean_error(), 1.0);
        assert_eq!(p.fmr, p.fnmr);
    }

    #[test]
    fn empty_or_nan_is_none() {
        assert!(eer(&[], &[0.1]).is_none());
        assert!(eer(&[0.1], &[]).is_none());
        assert!(eer(&[f32::NAN], &[0.1]).is_none());
        assert!(det_curve(&[0.1], &[f32::NAN]).is_empty());
        assert!(threshold_for_fmr(&[0.1], 1.5).is_none());
        assert!(threshold_for_fmr(&[0.1], f64::NAN).is_none());
        assert!(fnmr_at_fmr(&[], &[0.1], 0.1).is_none());
    }

    #[test]
    fn threshold_for_fmr_exact_cases() {
        let imp: Vec<f32> = (1..=100).map(|i| i as f32 / 100.0).collect();
        // 1% of 100 = 1 accepted: only the top score 1.00 may pass
        let t = threshold_for_fmr(&imp, 0.01).unwrap();
        assert!(t > 0.99 && t <= 1.0, "{t}");
        assert_eq!(slow_rates(&[1.0], &imp, t).0, 0.01);
        // 0.5% of 100 = 0 accepted
        let t = threshold_for_fmr(&imp, 0.005).unwrap();
        assert!(t > 1.0);
        // everything may be accepted
        assert_eq!(threshold_for_fmr(&imp, 1.0).unwrap(), 0.01);
        // ties at the cut are all rejected
        let t = threshold_for_fmr(&[0.5, 0.9, 0.9, 0.1], 0.25).unwrap();
        assert!(t > 0.9);
        // 0.01 · 200 = 2, not 1.999…
        let imp: Vec<f32> = (0..200).map(|i| i as f32).collect();
        let t = threshold_for_fmr(&imp, 0.01).unwrap();
        assert!(t > 197.0 && t <= 198.0);
    }

    #[test]
    fn det_and_targets_match_brute_force_on_random_scores() {
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for round in 0..20 {
            let g: Vec<f32> = (0..rng.random_range(1..60))
                .map(|_| (rng.random_range(0.0f32..1.0) * 20.0).round() / 20.0 + 0.2)
                .collect();
            let i: Vec<f32> = (0..rng.random_range(1..300))
                .map(|_| (rng.random_range(0.0f32..1.0) * 20.0).round() / 20.0)
                .collect();
            let curve = det_curve(&g, &i);
            for p in &curve {
                assert_eq!(
                    (p.fmr, p.fnmr),
                    slow_rates(&g, &i, p.threshold),
                    "round {round}"
                );
            }
            assert!(
                curve
                    .windows(2)
                    .all(|w| w[0].fmr >= w[1].fmr && w[0].fnmr <= w[1].fnmr)
            );
            let last = curve.last().unwrap();
            assert_eq!((last.fmr, last.fnmr), (0.0, 1.0));
            // EER: no DET point is closer to the diagonal
            let e = eer(&g, &i).unwrap();
            assert!(
                curve
                    .iter()
                    .all(|p| (p.fmr - p.fnmr).abs() >= (e.fmr - e.fnmr).abs())
            );
            // threshold for FMR: FMR within target, and one step lower exceeds it
            for target in [0.0, 0.001, 0.01, 0.1, 0.5] {
                let t = threshold_for_fmr(&i, target).unwrap();
                let (fm, _) = slow_rates(&g, &i, t);
                assert!(fm <= target + 1e-12);
                let below = i
                    .iter()
                    .copied()
                    .filter(|&s| s < t)
                    .fold(f32::MIN, f32::max);
                if below > f32::MIN {
                    assert!(slow_rates(&g, &i, below).0 > target);
                }
                let p = fnmr_at_fmr(&g, &i, target).unwrap();
                assert_eq!(p.fnmr, slow_rates(&g, &i, t).1);
            }
        }
    }

    #[test]
    fn open_set_rate_exact_case() {
        let known = [
            KnownProbe {
                correct: true,
                score: 0.9,
            },
            KnownProbe {
                correct: true,
                score: 0.5,
            },
            KnownProbe {
                correct: false,
                score: 0.95,
            },
            KnownProbe {
                correct: true,
                score: 0.7,
            },
        ];
        let unknown: Vec<f32> = (0..100).map(|i| i as f32 / 100.0 * 0.8).collect();
        // 1% of 100 = the top unknown (0.792) may pass, the next (0.784) may not
        let p = identification_rate_at_fpir(&known, &unknown, 0.01).unwrap();
        assert_eq!(p.fpir, 0.01);
        assert_eq!(p.identification_rate, 0.25); // only 0.9 is correct and above 0.784
    }
}
