//! One image's boundary counts over the threshold sweep (the benchmark's
//! `evaluation_bdry_image`).
//!
//! The soft map is read as `value / 255`; for each threshold `t` of
//! `linspace(1/(n+1), 1 − 1/(n+1), n)` the map `pb >= t` is thinned and matched against each
//! annotator separately. Per threshold: `cnt_r` sums the matched human pixels over the
//! annotators and `sum_r` all their pixels; `cnt_p` counts the detected pixels matched to at
//! least one annotator and `sum_p` all detected pixels. A thresholded map equal to the
//! previous threshold's (before or after thinning) reuses its counts.

use crate::error::{Error, Result};
use crate::plane::Plane;

use super::correspond::{BoundaryMap, CorrespondOptions, Corresponder, Matching, TruthIndex};
use super::thin::Thinner;

/// Whether thresholded maps are thinned before matching.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Thinning {
    /// Thin to one-pixel width (`bwmorph(..., 'thin', Inf)`), as the benchmark does.
    #[default]
    Thin,
    /// Match the thresholded map as it is.
    Keep,
}

/// Settings of the boundary benchmark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchmarkOptions {
    /// Number of thresholds in the sweep (official: 99).
    pub thresholds: usize,
    /// Matching tolerance and outlier cost.
    pub correspond: CorrespondOptions,
    /// Thinning of the thresholded maps.
    pub thinning: Thinning,
}

impl Default for BenchmarkOptions {
    /// The official settings: 99 thresholds, tolerance 0.0075 of the diagonal, thinning on.
    fn default() -> Self {
        BenchmarkOptions {
            thresholds: 99,
            correspond: CorrespondOptions::default(),
            thinning: Thinning::Thin,
        }
    }
}

impl BenchmarkOptions {
    /// Checks the settings; called by the evaluation functions.
    pub fn validate(&self) -> Result<()> {
        if self.thresholds == 0 || self.thresholds > 10_000 {
            return Err(Error::Parameter {
                name: "thresholds",
                value: self.thresholds.to_string(),
                expected: "a number of thresholds in 1..=10000",
            });
        }
        Ok(())
    }
}

/// The sweep's thresholds, as MATLAB's `linspace(1/(n+1), 1 - 1/(n+1), n)` computes them
/// (`d1 + k·(d2 − d1)/(n − 1)`, the last one exactly `d2`), so that soft values on a
/// threshold fall on the same side as in the official code.
///
/// ```
/// let t = wavegate::eval::bsds::thresholds(5);
/// assert_eq!(t.len(), 5);
/// assert!((t[0] - 1.0 / 6.0).abs() < 1e-15 && (t[4] - 5.0 / 6.0).abs() < 1e-15);
/// ```
pub fn thresholds(n: usize) -> Vec<f64> {
    let d1 = 1.0 / (n as f64 + 1.0);
    let d2 = 1.0 - 1.0 / (n as f64 + 1.0);
    if n <= 1 {
        return vec![d2; n];
    }
    let mut t: Vec<f64> = (0..n - 1)
        .map(|k| d1 + (k as f64) * (d2 - d1) / ((n - 1) as f64))
        .collect();
    t.push(d2);
    t
}

/// The smallest byte `v` with `v / 255 >= t` (256 when there is none).
fn min_byte(t: f64) -> u16 {
    (0u16..=255)
        .find(|&v| f64::from(v) / 255.0 >= t)
        .unwrap_or(256)
}

/// Human boundary maps of one image, one per annotator.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GroundTruth {
    annotators: Vec<BoundaryMap>,
}

impl GroundTruth {
    /// Ground truth from annotator planes (non-zero = boundary); all must have one size.
    pub fn from_planes(planes: &[Plane<u8>]) -> Result<Self> {
        if let Some(first) = planes.first() {
            for p in planes {
                if p.dims() != first.dims() {
                    return Err(Error::Shape {
                        what: "annotator boundary maps",
                        expected: format!("{}x{}", first.width(), first.height()),
                        got: format!("{}x{}", p.width(), p.height()),
                    });
                }
            }
        }
        Ok(GroundTruth {
            annotators: planes.iter().map(BoundaryMap::from_plane).collect(),
        })
    }

    /// The annotators' maps.
    pub fn annotators(&self) -> &[BoundaryMap] {
        &self.annotators
    }

    /// `(width, height)`, or `None` without annotators.
    pub fn dims(&self) -> Option<(usize, usize)> {
        self.annotators.first().map(|a| (a.width(), a.height()))
    }
}

/// One image's counts per threshold (the official `_ev1.txt` columns).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImageCounts {
    /// The thresholds.
    pub thresholds: Vec<f64>,
    /// Matched human pixels, summed over annotators.
    pub cnt_r: Vec<u64>,
    /// All human pixels, summed over annotators.
    pub sum_r: Vec<u64>,
    /// Detected pixels matched to at least one annotator.
    pub cnt_p: Vec<u64>,
    /// All detected pixels (after thinning).
    pub sum_p: Vec<u64>,
}

/// Reusable buffers for [`ImageEvaluator::evaluate_into`].
#[derive(Clone, Debug)]
pub struct ImageEvaluator {
    thinner: Thinner,
    corresponder: Corresponder,
    matching: Matching,
    binary: Plane<u8>,
    thinned: Plane<u8>,
    previous: Plane<u8>,
    detected: BoundaryMap,
}

impl Default for ImageEvaluator {
    fn default() -> Self {
        ImageEvaluator {
            thinner: Thinner::new(),
            corresponder: Corresponder::new(),
            matching: Matching::default(),
            binary: Plane::new(0, 0),
            thinned: Plane::new(0, 0),
            previous: Plane::new(0, 0),
            detected: BoundaryMap::default(),
        }
    }
}

impl ImageEvaluator {
    /// An evaluator with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Evaluates the soft map `soft` (value / 255) against `truth`; writes into `out`.
    ///
    /// Fails when the sizes differ, there are no annotators, or the options are invalid.
    pub fn evaluate_into(
        &mut self,
        soft: &Plane<u8>,
        truth: &GroundTruth,
        opts: &BenchmarkOptions,
        out: &mut ImageCounts,
    ) -> Result<()> {
        opts.validate()?;
        let Some(dims) = truth.dims() else {
            return Err(Error::Empty {
                what: "ground truth",
                expected: "at least one annotator's boundary map",
            });
        };
        if dims != soft.dims() {
            return Err(Error::Shape {
                what: "soft boundary map against its ground truth",
                expected: format!("{}x{}", dims.0, dims.1),
                got: format!("{}x{}", soft.width(), soft.height()),
            });
        }
        let ts = thresholds(opts.thresholds);
        let n = ts.len();
        out.thresholds.clone_from(&ts);
        for v in [
            &mut out.cnt_r,
            &mut out.sum_r,
            &mut out.cnt_p,
            &mut out.sum_p,
        ] {
            v.clear();
            v.resize(n, 0);
        }
        let human: u64 = truth.annotators.iter().map(|a| a.count() as u64).sum();
        let index = TruthIndex::new(&truth.annotators, &opts.correspond)?;
        let mut last_byte = None;
        let mut have_previous = false;
        for (k, &t) in ts.iter().enumerate() {
            let byte = min_byte(t);
            out.sum_r[k] = human;
            if k > 0 && last_byte == Some(byte) {
                copy_previous(out, k);
                continue;
            }
            last_byte = Some(byte);
            self.binary.reshape(soft.width(), soft.height(), 0);
            for (b, &v) in self.binary.data_mut().iter_mut().zip(soft.data()) {
                *b = u8::from(u16::from(v) >= byte);
            }
            match opts.thinning {
                Thinning::Thin => self.thinner.thin_into(&self.binary, &mut self.thinned),
                Thinning::Keep => std::mem::swap(&mut self.thinned, &mut self.binary),
            }
            if have_previous && self.thinned == self.previous {
                copy_previous(out, k);
                continue;
            }
            self.detected.set_from_plane(&self.thinned);
            self.corresponder
                .match_into(&index, &self.detected, &mut self.matching)?;
            out.cnt_r[k] = self.matching.matched.iter().map(|&m| m as u64).sum();
            out.cnt_p[k] = self.matching.detected.iter().filter(|&&b| b != 0).count() as u64;
            out.sum_p[k] = self.detected.count() as u64;
            std::mem::swap(&mut self.previous, &mut self.thinned);
            have_previous = true;
        }
        Ok(())
    }
}

fn copy_previous(out: &mut ImageCounts, k: usize) {
    out.cnt_r[k] = out.cnt_r[k - 1];
    out.cnt_p[k] = out.cnt_p[k - 1];
    out.sum_p[k] = out.sum_p[k - 1];
}

/// Evaluates one soft map with fresh buffers; see [`ImageEvaluator::evaluate_into`].
///
/// ```
/// use wavegate::{Plane, eval::bsds::{evaluate_image, BenchmarkOptions, GroundTruth}};
/// # fn main() -> wavegate::Result<()> {
/// let human = Plane::from_fn(60, 40, |x, _| if x == 30 { 255u8 } else { 0 });
/// let truth = GroundTruth::from_planes(&[human.clone()])?;
/// // A perfect detector: every threshold recalls everything at full precision.
/// let counts = evaluate_image(&human, &truth, &BenchmarkOptions::default())?;
/// assert!(counts.cnt_r.iter().zip(&counts.sum_r).all(|(c, s)| c == s));
/// assert!(counts.cnt_p.iter().zip(&counts.sum_p).all(|(c, s)| c == s));
/// # Ok(()) }
/// ```
pub fn evaluate_image(
    soft: &Plane<u8>,
    truth: &GroundTruth,
    opts: &BenchmarkOptions,
) -> Result<ImageCounts> {
    let mut out = ImageCounts::default();
    ImageEvaluator::new().evaluate_into(soft, truth, opts, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::bsds::correspond::correspond_pixels;
    use crate::eval::bsds::thin::thin_reference;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn thresholds_follow_linspace() {
        let t = thresholds(99);
        assert_eq!(t.len(), 99);
        assert_eq!(t[0], 0.01);
        assert_eq!(t[98], 1.0 - 0.01);
        for (k, &v) in t.iter().enumerate() {
            assert!((v - (k + 1) as f64 / 100.0).abs() < 1e-12);
        }
        assert_eq!(thresholds(1), vec![0.5]);
        assert!(thresholds(0).is_empty());
    }

    #[test]
    fn min_byte_is_the_first_byte_on() {
        for n in [5, 33, 99] {
            for t in thresholds(n) {
                let b = min_byte(t);
                assert!(f64::from(b) / 255.0 >= t);
                assert!(b == 0 || f64::from(b - 1) / 255.0 < t);
            }
        }
        // MATLAB's linspace gives 0.33333333333333337 for the second of five thresholds, so
        // 85/255 is off and 86/255 the first on: the official per-threshold precision at
        // t = 1/3 on the bench sample confirms it (with 85 on it drops from 0.9269 to 0.9204).
        assert_eq!(min_byte(thresholds(5)[1]), 86);
    }

    /// The obvious per-threshold loop: threshold in f64, thin with the slow reference,
    /// match with fresh buffers, accumulate.
    fn reference(soft: &Plane<u8>, truth: &[Plane<u8>], n: usize) -> ImageCounts {
        let ts = thresholds(n);
        let mut out = ImageCounts {
            thresholds: ts.clone(),
            ..ImageCounts::default()
        };
        for &t in &ts {
            let bmap = soft.map(|v| u8::from(f64::from(v) / 255.0 >= t));
            let bmap = thin_reference(&bmap);
            let mut acc = vec![false; bmap.data().iter().filter(|&&v| v != 0).count()];
            let (mut cnt_r, mut sum_r) = (0, 0);
            for gt in truth {
                let c = correspond_pixels(&bmap, gt, &CorrespondOptions::default()).unwrap();
                cnt_r += c.matched as u64;
                sum_r += gt.data().iter().filter(|&&v| v != 0).count() as u64;
                for (a, m) in acc.iter_mut().zip(c.matched1) {
                    *a |= m;
                }
            }
            out.cnt_r.push(cnt_r);
            out.sum_r.push(sum_r);
            out.cnt_p.push(acc.iter().filter(|&&m| m).count() as u64);
            out.sum_p.push(acc.len() as u64);
        }
        out
    }

    #[test]
    fn agrees_with_the_plain_loop() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut evaluator = ImageEvaluator::new();
        let mut fast = ImageCounts::default();
        for _ in 0..10 {
            let (w, h) = (rng.random_range(20..70), rng.random_range(20..70));
            // A smooth soft map with few distinct levels (so that thresholds repeat) plus noise.
            let levels = rng.random_range(2..40);
            let fx: f64 = rng.random_range(0.05..0.4);
            let soft = Plane::from_fn(w, h, |x, y| {
                let v =
                    ((x as f64 * fx).sin() * (y as f64 * 0.2).cos() * 0.5 + 0.5) * levels as f64;
                ((v.floor() / levels as f64) * 255.0) as u8
            });
            let truth: Vec<Plane<u8>> = (0..rng.random_range(1..4))
                .map(|_| {
                    let c = rng.random_range(0..w);
                    Plane::from_fn(w, h, |x, y| {
                        u8::from(x == c || (y * 3 + x) % 17 == 0 && rng.random_bool(0.5)) * 255
                    })
                })
                .collect();
            let gt = GroundTruth::from_planes(&truth).unwrap();
            let n = rng.random_range(1..40);
            let opts = BenchmarkOptions {
                thresholds: n,
                ..BenchmarkOptions::default()
            };
            // One evaluator across images of different sizes: buffers must not leak over.
            evaluator
                .evaluate_into(&soft, &gt, &opts, &mut fast)
                .unwrap();
            let slow = reference(&soft, &truth, n);
            assert_eq!(fast, slow);
            assert_eq!(evaluate_image(&soft, &gt, &opts).unwrap(), slow);
        }
    }

    #[test]
    fn size_mismatch_and_empty_truth_are_errors() {
        let soft = Plane::<u8>::new(10, 10);
        let gt = GroundTruth::from_planes(&[Plane::new(10, 11)]).unwrap();
        assert!(evaluate_image(&soft, &gt, &BenchmarkOptions::default()).is_err());
        let none = GroundTruth::from_planes(&[]).unwrap();
        assert!(evaluate_image(&soft, &none, &BenchmarkOptions::default()).is_err());
        let bad = BenchmarkOptions {
            thresholds: 0,
            ..BenchmarkOptions::default()
        };
        let gt = GroundTruth::from_planes(&[Plane::new(10, 10)]).unwrap();
        assert!(evaluate_image(&soft, &gt, &bad).is_err());
    }
}
