//! Edge filters of the undecimated ("à trous", stationary) wavelet transform: each wavelet's
//! analysis low-pass and high-pass as correlation taps with holes, normalised for measuring
//! edges in grey levels.
//!
//! The decimated transform sees a step edge only when it falls inside one filter window
//! (Haar level 1 misses every edge between pixels `2k + 1` and `2k + 2`); the undecimated
//! transform evaluates the same filters at every pixel, so the response does not depend
//! on where the edge sits. Level `j` uses the level-1 taps spread out by the hole
//! `2^(j-1)` on the previous level's (undecimated) approximation.
//!
//! Normalisation: the low-pass sums to 1 (the approximation stays in grey levels) and the
//! high-pass is signed and scaled so that a rising unit step gives a peak response of +1,
//! so the detail at every level reads directly as the contrast of a step edge. The lazy
//! wavelet has no smoothing and, as its edge filter, the difference of its two polyphase
//! samples (`x[2n+1] - x[2n]`, evaluated at every pixel).

use super::{Filters, Wavelet};

/// Up to this many taps per filter (CDF 9/7's low-pass has 9).
pub(crate) const MAX_TAPS: usize = 10;

/// One filter as `(offset, coefficient)` taps: `out[x] = Σ c·in[x + offset]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Taps {
    pub taps: [(isize, f32); MAX_TAPS],
    pub len: usize,
}

impl Taps {
    pub(crate) fn as_slice(&self) -> &[(isize, f32)] {
        &self.taps[..self.len]
    }
}

/// The low-pass and high-pass taps of one level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct EdgeFilters {
    pub lo: Taps,
    pub hi: Taps,
}

fn trimmed(taps: &[f64]) -> Vec<f64> {
    let first = taps.iter().position(|&c| c != 0.0).unwrap_or(0);
    let last = taps.iter().rposition(|&c| c != 0.0).unwrap_or(0);
    taps[first..=last].to_vec()
}

fn to_taps(coeffs: &[f64], shift: isize, hole: usize) -> Taps {
    let mut taps = [(0isize, 0f32); MAX_TAPS];
    for (k, (t, &c)) in taps.iter_mut().zip(coeffs).enumerate() {
        *t = ((k * hole) as isize - shift, c as f32);
    }
    Taps {
        taps,
        len: coeffs.len().min(MAX_TAPS),
    }
}

/// The response to a rising unit step between taps `k - 1` and `k` is the sum of taps
/// `k..`; gives the mean `k` of the splits where it is largest in magnitude (the middle of
/// the plateau for a symmetric derivative) and that largest response.
fn step_peak(hi: &[f64]) -> (f64, f64) {
    let mut suffix = vec![0.0; hi.len()];
    let mut acc = 0.0;
    for (k, &c) in hi.iter().enumerate().rev() {
        acc += c;
        suffix[k] = acc;
    }
    let best = suffix
        .iter()
        .fold(0.0f64, |b, &v| if v.abs() > b.abs() { v } else { b });
    let at: Vec<usize> = (0..hi.len())
        .filter(|&k| (suffix[k] - best).abs() <= 1e-9 * best.abs())
        .collect();
    let mean = at.iter().sum::<usize>() as f64 / at.len().max(1) as f64;
    (mean, best)
}

/// The normalised edge filters of `wavelet` at decomposition level `level` (1-based).
///
/// Haar's high-pass is a first difference, so its detail peaks on a step edge. db2, CDF 5/3
/// and CDF 9/7 have two vanishing moments: their high-pass is (close to) a second
/// derivative of their smoothing function, whose response to a step is a pair of opposite
/// lobes with a zero on the edge. For those the edge filter is the high-pass summed once
/// (its running sum, the filter divided by `1 - z`): the first derivative of the same
/// smoothing function, which peaks on the edge like Haar's. Placement: the low-pass is
/// centred on its centroid, the high-pass on its strongest step response, both at +0.5
/// pixel for level 1 and on the pixel for deeper levels (whose inputs are already shifted
/// by the level-1 half pixel), so that every level responds to an edge at the same place.
pub(crate) fn edge_filters(wavelet: Wavelet, level: usize) -> EdgeFilters {
    let hole = 1usize << (level - 1).min(20);
    let (lo, mut hi): (Vec<f64>, Vec<f64>) = match wavelet {
        Wavelet::Lazy => (vec![1.0], vec![-1.0, 1.0]),
        _ => {
            let f = Filters::of(wavelet);
            // PyWavelets convolves (cA[o] = Σ h[j] x[2o+1-j]); reversed, the filters read
            // as correlations in increasing x.
            let mut lo = trimmed(f.dec_lo);
            let mut hi = trimmed(f.dec_hi);
            lo.reverse();
            hi.reverse();
            (lo, hi)
        }
    };
    let first_moment: f64 = hi.iter().enumerate().map(|(k, c)| k as f64 * c).sum();
    if first_moment.abs() < 1e-9 {
        // Two vanishing moments: integrate once (running sum, last tap is then ~0).
        let mut acc = 0.0;
        let mut integrated: Vec<f64> = hi
            .iter()
            .map(|c| {
                acc += c;
                -acc
            })
            .collect();
        integrated.pop();
        hi = trimmed(&integrated);
        if lo.len() % 2 == 1 && hi.len() % 2 == 0 {
            // An odd (symmetric) low-pass is centred on a pixel: average two neighbours of
            // the derivative so that it is centred on the same pixel.
            let mut odd = vec![0.0; hi.len() + 1];
            for (k, c) in hi.iter().enumerate() {
                odd[k] += 0.5 * c;
                odd[k + 1] += 0.5 * c;
            }
            hi = odd;
        }
    }
    let sum: f64 = lo.iter().sum();
    let lo: Vec<f64> = lo.iter().map(|c| c / sum).collect();
    let (k_peak, peak) = step_peak(&hi);
    let hi: Vec<f64> = hi.iter().map(|c| c / peak).collect();

    // Target centre: +0.5 at hole 1 for even-length low-passes (Haar, db2), else 0.
    let target = if hole == 1 && lo.len().is_multiple_of(2) {
        0.5
    } else {
        0.0
    };
    let centroid: f64 = lo.iter().enumerate().map(|(k, c)| k as f64 * c).sum();
    let lo_shift = (centroid * hole as f64 - target).round() as isize;
    // Split between taps k-1 and k sits at (k - 0.5)·hole - shift.
    let hi_shift = ((k_peak - 0.5) * hole as f64 - target).round() as isize;
    EdgeFilters {
        lo: to_taps(&lo, lo_shift, hole),
        hi: to_taps(&hi, hi_shift, hole),
    }
}

/// `dst[x] = Σ c·src[x + o]` along one row, mirroring (PyWavelets `'symmetric'`) at the ends.
pub(crate) fn correlate_row(src: &[f32], dst: &mut [f32], taps: &[(isize, f32)]) {
    let w = src.len();
    if w == 0 || taps.is_empty() {
        return;
    }
    let min_o = taps.iter().map(|t| t.0).min().unwrap_or(0);
    let max_o = taps.iter().map(|t| t.0).max().unwrap_or(0);
    let lo = ((-min_o).max(0) as usize).min(w);
    let hi = (w as isize - max_o).clamp(lo as isize, w as isize) as usize;
    for x in (0..lo).chain(hi..w) {
        dst[x] = taps
            .iter()
            .map(|&(o, c)| c * src[super::lifting::mirror(x as isize + o, w)])
            .sum();
    }
    if hi > lo {
        let d = &mut dst[lo..hi];
        let n = d.len();
        let at = |o: isize| &src[(lo as isize + o) as usize..(lo as isize + o) as usize + n];
        let (o0, c0) = taps[0];
        for (a, s) in d.iter_mut().zip(at(o0)) {
            *a = c0 * s;
        }
        for &(o, c) in &taps[1..] {
            for (a, s) in d.iter_mut().zip(at(o)) {
                *a += c * s;
            }
        }
    }
}

/// Row `y` of the column correlation `Σ c·src[y + o]` (mirrored at the top and bottom).
pub(crate) fn correlate_column(
    src: &crate::plane::Plane<f32>,
    y: usize,
    dst: &mut [f32],
    taps: &[(isize, f32)],
) {
    let h = src.height();
    let mut first = true;
    for &(o, c) in taps {
        let r = src.row(super::lifting::mirror(y as isize + o, h));
        if first {
            for (a, s) in dst.iter_mut().zip(r) {
                *a = c * s;
            }
            first = false;
        } else {
            for (a, s) in dst.iter_mut().zip(r) {
                *a += c * s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_step_peak(t: &Taps) -> f32 {
        // Response at x to a unit step starting at x0: Σ c over taps with x + o >= x0.
        (-30..30)
            .map(|x0| {
                t.as_slice()
                    .iter()
                    .filter(|(o, _)| *o >= x0)
                    .map(|(_, c)| c)
                    .sum::<f32>()
            })
            .fold(0.0, f32::max)
    }

    #[test]
    fn filters_are_normalised_and_centred() {
        for w in Wavelet::ALL {
            for level in 1..4 {
                let f = edge_filters(w, level);
                let s: f32 = f.lo.as_slice().iter().map(|t| t.1).sum();
                assert!((s - 1.0).abs() < 1e-5, "{w} lo sum {s}");
                let hs: f32 = f.hi.as_slice().iter().map(|t| t.1).sum();
                assert!(hs.abs() < 1e-5, "{w} hi sum {hs}");
                assert!((unit_step_peak(&f.hi) - 1.0).abs() < 1e-5, "{w} step peak");
            }
        }
        // Haar level 1: x[x+1] - x[x] and the mean of the two.
        let f = edge_filters(Wavelet::Haar, 1);
        assert_eq!(f.hi.as_slice(), &[(0, -1.0), (1, 1.0)]);
        assert_eq!(f.lo.as_slice(), &[(0, 0.5), (1, 0.5)]);
        let f = edge_filters(Wavelet::Haar, 2);
        assert_eq!(f.hi.as_slice(), &[(-1, -1.0), (1, 1.0)]);
    }
}
