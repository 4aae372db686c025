//! Hysteresis thresholding of a thinned edge-strength plane into a 0/255 binary edge map, and
//! automatic choice of the two thresholds from the strength histogram.
//!
//! A pixel is an edge when its strength is `>= high`, or when it is `>= low` and 8-connected
//! through pixels `>= low` to such a strong pixel.

use crate::error::{Error, Result};
use crate::plane::Plane;

/// The two hysteresis thresholds, on the scale of the thinned strength.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    /// Weak threshold: pixels at or above it are kept when connected to a strong pixel.
    pub low: f32,
    /// Strong threshold: pixels at or above it are always edges.
    pub high: f32,
}

/// How [`auto_thresholds_with`] picks the thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoThresholdOptions {
    /// `high` is this quantile (in (0, 1)) of the nonzero thinned strengths: with 0.8, 20 %
    /// of the ridge pixels are strong seeds.
    pub high_quantile: f32,
    /// `low = low_ratio × high` (in (0, 1]).
    pub low_ratio: f32,
}

impl Default for AutoThresholdOptions {
    /// `high_quantile` 0.8, `low_ratio` 0.4 (the usual Canny ratio of 2.5 between the two).
    fn default() -> Self {
        AutoThresholdOptions {
            high_quantile: 0.8,
            low_ratio: 0.4,
        }
    }
}

/// Where a detector's hysteresis thresholds come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ThresholdChoice {
    /// From the histogram of the thinned strengths of each frame ([`auto_thresholds_with`]).
    Auto(AutoThresholdOptions),
    /// The same thresholds for every frame.
    Fixed(Thresholds),
}

impl Default for ThresholdChoice {
    /// Automatic, with the default options.
    fn default() -> Self {
        ThresholdChoice::Auto(AutoThresholdOptions::default())
    }
}

impl ThresholdChoice {
    /// The thresholds for this thinned plane.
    pub fn resolve(&self, thinned: &Plane<f32>) -> Thresholds {
        match self {
            ThresholdChoice::Auto(options) => auto_thresholds_with(thinned, options),
            ThresholdChoice::Fixed(t) => *t,
        }
    }

    /// Checks fixed thresholds: finite, `0 <= low <= high`, `high > 0`.
    pub fn validate(&self) -> Result<()> {
        match self {
            ThresholdChoice::Auto(_) => Ok(()),
            ThresholdChoice::Fixed(t) => {
                if !(t.high > 0.0 && t.high.is_finite()) {
                    return Err(Error::Parameter {
                        name: "high threshold",
                        value: t.high.to_string(),
                        expected: "a finite number above 0",
                    });
                }
                if !(t.low >= 0.0 && t.low <= t.high) {
                    return Err(Error::Parameter {
                        name: "low threshold",
                        value: t.low.to_string(),
                        expected: "a number between 0 and the high threshold",
                    });
                }
                Ok(())
            }
        }
    }
}

/// Number of histogram bins [`auto_thresholds_with`] uses between 0 and the largest strength.
pub const HISTOGRAM_BINS: usize = 1024;

/// [`auto_thresholds_with`] with the default options.
pub fn auto_thresholds(thinned: &Plane<f32>) -> Thresholds {
    auto_thresholds_with(thinned, &AutoThresholdOptions::default())
}

/// Thresholds from the histogram of the nonzero (positive, finite) thinned strengths.
///
/// `high` is the upper edge of the histogram bin (of [`HISTOGRAM_BINS`] equal bins over
/// `[0, max]`) in which the cumulative count first reaches `high_quantile` of the nonzero
/// pixels, so it is within `max / HISTOGRAM_BINS` above the exact quantile; `low` is
/// `low_ratio × high`. Options out of range are clamped into it (a quantile into [0, 1], a
/// ratio into [0, 1]; NaN counts as the default). A plane without a positive strength gives
/// `low = high = +∞`, so that hysteresis marks nothing.
pub fn auto_thresholds_with(thinned: &Plane<f32>, options: &AutoThresholdOptions) -> Thresholds {
    let defaults = AutoThresholdOptions::default();
    let quantile = if options.high_quantile.is_nan() {
        defaults.high_quantile
    } else {
        options.high_quantile.clamp(0.0, 1.0)
    };
    let ratio = if options.low_ratio.is_nan() {
        defaults.low_ratio
    } else {
        options.low_ratio.clamp(0.0, 1.0)
    };
    let max = finite_max(thinned.data());
    if max <= 0.0 {
        return Thresholds {
            low: f32::INFINITY,
            high: f32::INFINITY,
        };
    }
    let histogram = histogram_of_positive(thinned.data(), max);
    let count: u64 = histogram.iter().map(|&n| u64::from(n)).sum();
    let target = (quantile as f64 * count as f64).ceil().max(1.0) as u64;
    let mut cumulative = 0u64;
    let mut bin = HISTOGRAM_BINS - 1;
    for (i, &n) in histogram.iter().enumerate() {
        cumulative += u64::from(n);
        if cumulative >= target {
            bin = i;
            break;
        }
    }
    let high = (bin + 1) as f32 * (max / HISTOGRAM_BINS as f32);
    Thresholds {
        low: ratio * high,
        high,
    }
}

/// Samples per block of the sparse passes (one bit each in a `u32` mask).
const BLOCK: usize = 32;

/// A bit per sample of `block` (at most [`BLOCK`] samples) where `test` holds, built
/// branch-free so that it vectorises (a compare and a mask extraction per vector).
#[inline(always)]
fn mask_of(block: &[f32], test: impl Fn(f32) -> bool) -> u32 {
    block
        .iter()
        .enumerate()
        .fold(0u32, |m, (i, &v)| m | (u32::from(test(v)) << i))
}

/// The [`HISTOGRAM_BINS`]-bin histogram over `[0, max]` of the samples in `(0, max]`
/// (`max` positive and finite). Thinned maps are mostly zeros: each block of [`BLOCK`]
/// samples is tested at once and only its counted samples are visited.
/// On the stack (4 KiB), so that a frame's thresholds allocate nothing (DESIGN: no per-frame
/// allocation; `tests/alloc` counts it).
fn histogram_of_positive(data: &[f32], max: f32) -> [u32; HISTOGRAM_BINS] {
    let mut histogram = [0u32; HISTOGRAM_BINS];
    fill_histogram(data, max, &mut histogram);
    histogram
}

dispatch_avx2! {
    /// The counting pass of [`histogram_of_positive`].
    fn fill_histogram(data: &[f32], max: f32, histogram: &mut [u32; HISTOGRAM_BINS]) {
    let scale = HISTOGRAM_BINS as f32 / max;
    let top = (HISTOGRAM_BINS - 1) as f32;
    let mut bins = [0u32; BLOCK];
    for block in data.chunks(BLOCK) {
        let mut mask = mask_of(block, |v| v > 0.0 && v <= max);
        if mask == 0 {
            continue;
        }
        // The bins of the whole block at once (vectorised), of which the counted ones are
        // read: for 0 < v <= max, 0 <= v · scale <= HISTOGRAM_BINS, and the min folds the
        // maximum into the top bin (truncating after the min equals the min after
        // truncating).
        for (b, &v) in bins.iter_mut().zip(block) {
            #[allow(clippy::manual_clamp)] // `max` first: it maps NaN to 0, `clamp` keeps it
            let f = (v * scale).max(0.0).min(top);
            // SAFETY: f is finite and in [0, HISTOGRAM_BINS - 1] (the max drops NaN, the
            // min bounds it), so it is representable as a u32 after truncation, the only
            // requirement; the result equals `as u32`. Unlike the saturating `as`, this
            // converts a vector at once; the scalar conversion per counted sample was the
            // hot spot of this pass (a quarter of the Canny detector's time).
            *b = unsafe { f.to_int_unchecked::<u32>() };
        }
        while mask != 0 {
            let k = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            histogram[bins[k] as usize] += 1;
        }
    }
}
}

dispatch_avx2! {
/// The largest finite sample (0 if none is positive), in eight lanes so that it vectorises.
fn finite_max(data: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let mut chunks = data.chunks_exact(8);
    for c in &mut chunks {
        for (m, &v) in lanes.iter_mut().zip(c) {
            // `v > m` is false for NaN, so NaN never wins; infinities are dropped below.
            *m = if v > *m { v } else { *m };
        }
    }
    let max = lanes
        .iter()
        .chain(chunks.remainder())
        .fold(0.0f32, |m, &v| if v > m { v } else { m });
    if max < f32::INFINITY {
        max
    } else {
        // Rare: an infinite strength; take the slow filtered pass.
        data.iter().fold(
            0.0f32,
            |m, &v| if v > m && v < f32::INFINITY { v } else { m },
        )
    }
}
}

/// The 0/255 edge map of `thinned` by hysteresis with the thresholds `t`.
///
/// A `low` above `high` is treated as `high` (only strong pixels are edges); NaN strengths are
/// never edges.
///
/// ```
/// use wavegate::edges::hysteresis::{hysteresis, Thresholds};
/// use wavegate::Plane;
/// let thin = Plane::from_vec(5, 1, vec![0.0, 3.0, 9.0, 3.0, 1.0]).unwrap();
/// let edges = hysteresis(&thin, Thresholds { low: 2.0, high: 8.0 });
/// assert_eq!(edges.row(0), &[0, 255, 255, 255, 0]);
/// ```
pub fn hysteresis(thinned: &Plane<f32>, t: Thresholds) -> Plane<u8> {
    let mut out = Plane::new(0, 0);
    hysteresis_into(thinned, t, &mut out);
    out
}
/// [`hysteresis`] writing into `out`, resized to the input's size (its allocation is reused).
pub fn hysteresis_into(thinned: &Plane<f32>, t: Thresholds, out: &mut Plane<u8>) {
    hysteresis_with(thinned, t, &mut HysteresisScratch::default(), out);
}

/// Reusable buffers of [`hysteresis_with`] (a padded class map and the tracking stack).
#[derive(Clone, Debug, Default)]
pub struct HysteresisScratch {
    classes: Vec<u8>,
    stack: Vec<usize>,
}

dispatch_avx2! {
    /// Classifies `thinned` into the padded, all-BELOW `classes` map of
    /// [`hysteresis_with`]: the (few) pixels at or above `low` are visited a block at a
    /// time; strong ones become edges at once and go on `stack` (at least `w × h` long).
    /// Returns how many were pushed.
    fn classify(
        thinned: &Plane<f32>,
        low: f32,
        high: f32,
        classes: &mut [u8],
        stack: &mut [usize],
    ) -> usize {
        let pw = thinned.width() + 2;
        let mut top = 0;
        for y in 0..thinned.height() {
            let base = (y + 1) * pw + 1;
            for (b, block) in thinned.row(y).chunks(BLOCK).enumerate() {
                let mut mask = mask_of(block, |v| v >= low);
                while mask != 0 {
                    let k = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let i = base + b * BLOCK + k;
                    // Branch-free: strong and weak pixels mix unpredictably along ridges.
                    let strong = block[k] >= high;
                    classes[i] = if strong { EDGE } else { WEAK };
                    stack[top] = i;
                    top += usize::from(strong);
                }
            }
        }
        top
    }
}

/// Class of a pixel in the padded map of [`hysteresis_with`].
const BELOW: u8 = 0;
const WEAK: u8 = 1;
const EDGE: u8 = 3;

/// [`hysteresis_into`] with caller-kept scratch buffers (no allocation once warmed up).
///
/// As OpenCV does: one pass classifies every pixel into a map with a one-pixel border of
/// "below", so that tracking needs no bounds tests, visiting only the pixels at or above
/// `low` (tested a block of 32 at a time); strong pixels become edges at once and go on a
/// stack, from which a depth-first walk turns weak 8-neighbours into edges; a last
/// branch-free pass writes 255 on the edges.
pub fn hysteresis_with(
    thinned: &Plane<f32>,
    t: Thresholds,
    scratch: &mut HysteresisScratch,
    out: &mut Plane<u8>,
) {
    let (w, h) = thinned.dims();
    crate::edges::fit(out, w, h, 0);
    if w == 0 || h == 0 {
        return;
    }
    let high = t.high;
    let low = if t.low > t.high { t.high } else { t.low };
    let pw = w + 2;
    let classes = &mut scratch.classes;
    classes.clear();
    classes.resize(pw * (h + 2), BELOW);
    // Every pixel enters the stack at most once (when it becomes an edge).
    let stack = &mut scratch.stack;
    if stack.len() < w * h {
        stack.resize(w * h, 0);
    }
    let mut top = classify(thinned, low, high, classes, stack);
    // Walk: every weak 8-neighbour of an edge pixel becomes an edge.
    let offsets = [1, pw - 1, pw, pw + 1];
    while top > 0 {
        top -= 1;
        let i = stack[top];
        // The border is BELOW, so i ± offset stays inside the padded map.
        for off in offsets {
            for j in [i + off, i - off] {
                if classes[j] == WEAK {
                    classes[j] = EDGE;
                    stack[top] = j;
                    top += 1;
                }
            }
        }
    }
    write_edges(classes, out);
}

dispatch_avx2! {
    /// The last pass of [`hysteresis_with`]: 255 where the padded class map says EDGE.
    fn write_edges(classes: &[u8], out: &mut Plane<u8>) {
        let (w, h) = out.dims();
        let pw = w + 2;
        for y in 0..h {
            let row = &classes[(y + 1) * pw + 1..(y + 1) * pw + 1 + w];
            for (o, &c) in out.row_mut(y).iter_mut().zip(row) {
                *o = if c == EDGE { 255 } else { 0 };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slow obvious reference: repeat "mark weak pixels with a marked 8-neighbour" until
    /// nothing changes.
    fn hysteresis_reference(s: &Plane<f32>, t: Thresholds) -> Plane<u8> {
        let (w, h) = s.dims();
        let low = t.low.min(t.high);
        let mut out = s.map(|v| if v >= t.high { 255u8 } else { 0 });
        loop {
            let mut changed = false;
            for y in 0..h {
                for x in 0..w {
                    let weak = s.get(x, y) >= low;
                    if out.get(x, y) != 0 || !weak {
                        continue;
                    }
                    let near = (y.saturating_sub(1)..=(y + 1).min(h - 1)).any(|ny| {
                        (x.saturating_sub(1)..=(x + 1).min(w - 1)).any(|nx| out.get(nx, ny) != 0)
                    });
                    if near {
                        out.set(x, y, 255);
                        changed = true;
                    }
                }
            }
            if !changed {
                return out;
            }
        }
    }

    #[test]
    fn weak_pixels_follow_strong_ones_in_all_eight_directions() {
        // A weak ring around a strong centre, plus an isolated weak pixel at the corner.
        #[rustfmt::skip]
        let s = Plane::from_vec(5, 5, vec![
            3.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 3.0, 3.0, 3.0, 0.0,
            0.0, 3.0, 9.0, 3.0, 0.0,
            0.0, 3.0, 3.0, 3.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0,
        ]).unwrap();
        let out = hysteresis(
            &s,
            Thresholds {
                low: 2.0,
                high: 5.0,
            },
        );
        #[rustfmt::skip]
        let expected = vec![
            255, 0, 0, 0, 0,
            0, 255, 255, 255, 0,
            0, 255, 255, 255, 0,
            0, 255, 255, 255, 0,
            0, 0, 0, 0, 0,
        ];
        assert_eq!(
            out.data(),
            expected.as_slice(),
            "corner is reached diagonally"
        );
        // Without the strong centre nothing is an edge.
        let out = hysteresis(
            &s,
            Thresholds {
                low: 2.0,
                high: 10.0,
            },
        );
        assert!(out.data().iter().all(|&v| v == 0));
    }

    #[test]
    fn chain_reaching_upwards_is_followed() {
        // The weak chain leaves the seed upwards and to the upper right: the directions
        // imageproc's canny does not follow.
        #[rustfmt::skip]
        let s = Plane::from_vec(4, 4, vec![
            0.0, 0.0, 0.0, 3.0,
            0.0, 0.0, 3.0, 0.0,
            0.0, 3.0, 0.0, 0.0,
            0.0, 9.0, 0.0, 0.0,
        ]).unwrap();
        let out = hysteresis(
            &s,
            Thresholds {
                low: 1.0,
                high: 5.0,
            },
        );
        assert_eq!(out.data().iter().filter(|&&v| v == 255).count(), 4);
    }

    #[test]
    fn low_above_high_and_nan_are_safe() {
        let s = Plane::from_vec(3, 1, vec![f32::NAN, 6.0, 4.0]).unwrap();
        let out = hysteresis(
            &s,
            Thresholds {
                low: 9.0,
                high: 5.0,
            },
        );
        assert_eq!(out.row(0), &[0, 255, 0]);
        assert_eq!(
            hysteresis(
                &Plane::new(0, 0),
                Thresholds {
                    low: 1.0,
                    high: 2.0
                }
            )
            .dims(),
            (0, 0)
        );
    }

    #[test]
    fn matches_fixed_point_reference_on_random_planes() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..30 {
            let (w, h) = (1 + (next() % 23) as usize, 1 + (next() % 19) as usize);
            let s = Plane::from_fn(w, h, |_, _| (next() % 10) as f32);
            let t = Thresholds {
                low: 3.0,
                high: 8.0,
            };
            assert_eq!(hysteresis(&s, t), hysteresis_reference(&s, t));
        }
    }

    #[test]
    fn sparse_wide_planes_match_the_reference_across_blocks() {
        // Mostly zeros, widths that split the 32-sample blocks unevenly, long weak chains.
        let mut state = 0x51_7cc1_b727_220a_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for (w, h) in [(33, 7), (64, 9), (95, 31), (130, 3)] {
            let s = Plane::from_fn(w, h, |_, _| {
                let r = next();
                if r % 5 < 3 {
                    0.0
                } else {
                    (r >> 40) as f32 % 10.0
                }
            });
            let t = Thresholds {
                low: 2.0,
                high: 8.5,
            };
            assert_eq!(hysteresis(&s, t), hysteresis_reference(&s, t), "{w}x{h}");
            let mut nonzero: Vec<f32> = s.data().iter().copied().filter(|&v| v > 0.0).collect();
            nonzero.sort_by(f32::total_cmp);
            let exact = nonzero[(0.8 * nonzero.len() as f64).ceil() as usize - 1];
            let auto = auto_thresholds(&s);
            let bin = nonzero.last().unwrap() / HISTOGRAM_BINS as f32;
            assert!(
                auto.high >= exact && auto.high <= exact + bin * 1.01,
                "{auto:?}"
            );
        }
    }

    #[test]
    fn auto_thresholds_match_the_sorted_quantile() {
        let mut state = 0x1234_5678_9abc_def1_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let s = Plane::from_fn(64, 48, |_, _| {
            let r = next();
            if r % 3 == 0 {
                0.0
            } else {
                (r >> 20) as f32 / (1u64 << 44) as f32 * 500.0
            }
        });
        let mut nonzero: Vec<f32> = s.data().iter().copied().filter(|&v| v > 0.0).collect();
        nonzero.sort_by(f32::total_cmp);
        let max = *nonzero.last().unwrap();
        let exact = nonzero[(0.8 * nonzero.len() as f64).ceil() as usize - 1];
        let t = auto_thresholds(&s);
        let bin = max / HISTOGRAM_BINS as f32;
        assert!(
            t.high >= exact && t.high <= exact + bin * 1.01,
            "{t:?} vs {exact}"
        );
        assert!((t.low - 0.4 * t.high).abs() < 1e-4);
        // Fraction of nonzero pixels below high is close to the requested quantile.
        let below = nonzero.iter().filter(|&&v| v < t.high).count() as f32 / nonzero.len() as f32;
        assert!((below - 0.8).abs() < 0.01, "{below}");
    }

    #[test]
    fn infinite_and_nan_strengths_are_ignored_by_auto_thresholds() {
        let mut s = Plane::from_fn(9, 7, |x, y| (x + y) as f32);
        s.set(3, 3, f32::INFINITY);
        s.set(4, 4, f32::NAN);
        let t = auto_thresholds(&s);
        assert!(
            t.high.is_finite() && t.high <= 14.0 + 14.0 / 1024.0,
            "{t:?}"
        );
    }

    #[test]
    fn auto_thresholds_of_an_empty_map_mark_nothing() {
        let s = Plane::new(8, 8);
        let t = auto_thresholds(&s);
        assert!(t.high.is_infinite());
        assert!(hysteresis(&s, t).data().iter().all(|&v| v == 0));
    }
}
