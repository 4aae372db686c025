//! The lifting engine: runs any [`LiftingScheme`] forward or backward on a 1-D signal whose
//! samples are vectors of `lanes` floats (one float for a row, a whole row for a column
//! transform), with PyWavelets' boundary modes.
//!
//! * `Periodization`: the even/odd channels are periodic (odd lengths first repeat the last
//!   sample), so each step wraps its indices.
//! * `Symmetric`: the signal is mirrored far enough beyond both ends that every coefficient
//!   PyWavelets reports is computed from true (mirrored) samples; the engine then runs on
//!   that longer finite signal and keeps the coefficients PyWavelets keeps. The inverse puts
//!   the coefficients back at the same places (zeros around them) and keeps the `n` samples
//!   that they determine.

use super::scheme::{LiftingScheme, StepKind};
use super::{Boundary, Wavelet, coeff_len};
use crate::error::{Error, Result};

/// One level of a 1-D transform: approximation and detail coefficients, and the length of
/// the signal they came from (needed to invert odd lengths exactly).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Level1d<T = f32> {
    /// Low-pass coefficients (PyWavelets `cA`).
    pub approx: Vec<T>,
    /// High-pass coefficients (PyWavelets `cD`).
    pub detail: Vec<T>,
    /// Length of the transformed signal.
    pub len: usize,
}

/// How a step reads beyond the ends of its source channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Ext {
    /// Indices wrap around (periodic channel).
    Periodic,
    /// Indices clamp to the ends (only used where the result near the ends is discarded).
    Clamp,
}

/// Scratch channels reused between calls.
#[derive(Clone, Debug, Default)]
pub(crate) struct Work<T = f32> {
    pub s: Vec<T>,
    pub d: Vec<T>,
}

#[inline]
pub(crate) fn map_index(i: isize, n: usize, ext: Ext) -> usize {
    match ext {
        Ext::Periodic => i.rem_euclid(n as isize) as usize,
        Ext::Clamp => i.clamp(0, n as isize - 1) as usize,
    }
}

/// PyWavelets' half-sample symmetric extension: index `i` of the mirrored signal of length
/// `n` (repeated mirroring for indices far outside).
#[inline]
pub(crate) fn mirror(i: isize, n: usize) -> usize {
    let p = 2 * n as isize;
    let m = i.rem_euclid(p) as usize;
    if m < n { m } else { 2 * n - 1 - m }
}

/// `target[n] += Σ c·src[n + o]` over lane vectors; `taps` has one or two entries.
pub(crate) fn apply_step(
    target: &mut [f32],
    src: &[f32],
    lanes: usize,
    taps: &[(isize, f32)],
    ext: Ext,
) {
    let nt = target.len() / lanes;
    let ns = src.len() / lanes;
    if nt == 0 || ns == 0 || taps.is_empty() {
        return;
    }
    let min_o = taps.iter().map(|t| t.0).min().unwrap_or(0);
    let max_o = taps.iter().map(|t| t.0).max().unwrap_or(0);
    let lo = ((-min_o).max(0) as usize).min(nt);
    let hi = (ns as isize - max_o).clamp(lo as isize, nt as isize) as usize;
    // Edges, one sample at a time, with the same arithmetic as the interior.
    for n in (0..lo).chain(hi..nt) {
        let t = &mut target[n * lanes..(n + 1) * lanes];
        match taps {
            [(o, c)] => {
                let m = map_index(n as isize + o, ns, ext);
                for (a, b) in t.iter_mut().zip(&src[m * lanes..(m + 1) * lanes]) {
                    *a += c * b;
                }
            }
            [(o1, c1), (o2, c2), ..] => {
                let m1 = map_index(n as isize + o1, ns, ext);
                let m2 = map_index(n as isize + o2, ns, ext);
                let s1 = &src[m1 * lanes..(m1 + 1) * lanes];
                let s2 = &src[m2 * lanes..(m2 + 1) * lanes];
                combine2(t, s1, s2, *c1, *c2);
            }
            [] => {}
        }
    }
    if hi > lo {
        let t = &mut target[lo * lanes..hi * lanes];
        let len = t.len();
        let start = |o: isize| (lo as isize + o) as usize * lanes;
        match taps {
            [(o, c)] => {
                for (a, b) in t.iter_mut().zip(&src[start(*o)..start(*o) + len]) {
                    *a += c * b;
                }
            }
            [(o1, c1), (o2, c2), ..] => {
                let s1 = &src[start(*o1)..start(*o1) + len];
                let s2 = &src[start(*o2)..start(*o2) + len];
                combine2(t, s1, s2, *c1, *c2);
            }
            [] => {}
        }
    }
}

#[inline]
fn combine2(t: &mut [f32], s1: &[f32], s2: &[f32], c1: f32, c2: f32) {
    if c1 == c2 {
        for ((a, b1), b2) in t.iter_mut().zip(s1).zip(s2) {
            *a += c1 * (b1 + b2);
        }
    } else {
        for ((a, b1), b2) in t.iter_mut().zip(s1).zip(s2) {
            *a += c1 * b1 + c2 * b2;
        }
    }
}

fn taps_f32(taps: &[(isize, f64)], sign: f64) -> ([(isize, f32); 2], usize) {
    let mut out = [(0isize, 0f32); 2];
    for (o, &(off, c)) in out.iter_mut().zip(taps) {
        *o = (off, (sign * c) as f32);
    }
    (out, taps.len().min(2))
}

fn run_steps(scheme: &LiftingScheme, work: &mut Work, lanes: usize, ext: Ext, inverse: bool) {
    let sign = if inverse { -1.0 } else { 1.0 };
    let mut one = |step: &super::scheme::LiftingStep| {
        let (taps, k) = taps_f32(step.taps, sign);
        match step.kind {
            StepKind::Predict => apply_step(&mut work.d, &work.s, lanes, &taps[..k], ext),
            StepKind::Update => apply_step(&mut work.s, &work.d, lanes, &taps[..k], ext),
        }
    };
    if inverse {
        scheme.steps.iter().rev().for_each(&mut one);
    } else {
        scheme.steps.iter().for_each(&mut one);
    }
}

#[inline]
fn copy_sample(dst: &mut [f32], di: usize, src: &[f32], si: usize, lanes: usize) {
    if lanes == 1 {
        dst[di] = src[si];
    } else {
        dst[di * lanes..(di + 1) * lanes].copy_from_slice(&src[si * lanes..(si + 1) * lanes]);
    }
}

fn scale_into(dst: &mut [f32], src: &[f32], k: f32) {
    for (a, b) in dst.iter_mut().zip(src) {
        *a = k * b;
    }
}

/// Margin, in sample pairs, added on each side for the symmetric mode.
pub(crate) fn margin(scheme: &LiftingScheme) -> usize {
    scheme.filter_len / 2 + scheme.steps.len() * scheme.reach().max(1)
}

/// Forward transform of `n` lane-vector samples `x` into `approx` and `detail`, each
/// `coeff_len(n) * lanes` long. `n >= 1`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn forward_lanes(
    wavelet: Wavelet,
    boundary: Boundary,
    x: &[f32],
    n: usize,
    lanes: usize,
    work: &mut Work,
    approx: &mut [f32],
    detail: &mut [f32],
) {
    let scheme = wavelet.scheme();
    let n_out = coeff_len(n, wavelet, boundary);
    debug_assert_eq!(approx.len(), n_out * lanes);
    debug_assert_eq!(detail.len(), n_out * lanes);
    match boundary {
        Boundary::Periodization => {
            let half = n_out;
            work.s.resize(half * lanes, 0.0);
            work.d.resize(half * lanes, 0.0);
            for k in 0..half {
                copy_sample(&mut work.s, k, x, 2 * k, lanes);
                copy_sample(&mut work.d, k, x, (2 * k + 1).min(n - 1), lanes);
            }
            run_steps(scheme, work, lanes, Ext::Periodic, false);
            scale_into(approx, &work.s, scheme.approx_scale as f32);
            scale_into(detail, &work.d, scheme.detail_scale as f32);
        }
        Boundary::Symmetric => {
            let m = margin(scheme);
            let shift = (scheme.filter_len / 2 - 1 + 2 * m) as isize;
            let half = n_out + 2 * m;
            work.s.resize(half * lanes, 0.0);
            work.d.resize(half * lanes, 0.0);
            for k in 0..half {
                let i = 2 * k as isize - shift;
                copy_sample(&mut work.s, k, x, mirror(i, n), lanes);
                copy_sample(&mut work.d, k, x, mirror(i + 1, n), lanes);
            }
            run_steps(scheme, work, lanes, Ext::Clamp, false);
            let keep = m * lanes..(m + n_out) * lanes;
            scale_into(approx, &work.s[keep.clone()], scheme.approx_scale as f32);
            scale_into(detail, &work.d[keep], scheme.detail_scale as f32);
        }
    }
}

/// Inverse of [`forward_lanes`]: rebuilds `n` lane-vector samples into `out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn inverse_lanes(
    wavelet: Wavelet,
    boundary: Boundary,
    approx: &[f32],
    detail: &[f32],
    n: usize,
    lanes: usize,
    work: &mut Work,
    out: &mut [f32],
) {
    let scheme = wavelet.scheme();
    let n_out = coeff_len(n, wavelet, boundary);
    debug_assert_eq!(out.len(), n * lanes);
    let ia = (1.0 / scheme.approx_scale) as f32;
    let id = (1.0 / scheme.detail_scale) as f32;
    match boundary {
        Boundary::Periodization => {
            work.s.resize(n_out * lanes, 0.0);
            work.d.resize(n_out * lanes, 0.0);
            scale_into(&mut work.s, approx, ia);
            scale_into(&mut work.d, detail, id);
            run_steps(scheme, work, lanes, Ext::Periodic, true);
            for i in 0..n {
                let src = if i.is_multiple_of(2) {
                    &work.s
                } else {
                    &work.d
                };
                copy_sample(out, i, src, i / 2, lanes);
            }
        }
        Boundary::Symmetric => {
            let m = margin(scheme);
            let shift = scheme.filter_len / 2 - 1 + 2 * m;
            let half = n_out + 2 * m;
            work.s.clear();
            work.s.resize(half * lanes, 0.0);
            work.d.clear();
            work.d.resize(half * lanes, 0.0);
            scale_into(&mut work.s[m * lanes..(m + n_out) * lanes], approx, ia);
            scale_into(&mut work.d[m * lanes..(m + n_out) * lanes], detail, id);
            run_steps(scheme, work, lanes, Ext::Clamp, true);
            for i in 0..n {
                let j = i + shift;
                let src = if j.is_multiple_of(2) {
                    &work.s
                } else {
                    &work.d
                };
                copy_sample(out, i, src, j / 2, lanes);
            }
        }
    }
}

/// One level of the 1-D lifting transform of `x`.
///
/// Gives PyWavelets' `pywt.dwt(x, w, mode)` for the same wavelet and mode.
///
/// ```
/// use wavegate::wavelet::{Boundary, Wavelet, lwt};
/// let level = lwt(&[1.0, 2.0, 3.0, 4.0], Wavelet::Haar, Boundary::Periodization)?;
/// assert!((level.approx[0] - 3.0 / 2f32.sqrt()).abs() < 1e-6);
/// assert!((level.detail[0] + 1.0 / 2f32.sqrt()).abs() < 1e-6);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn lwt(x: &[f32], wavelet: Wavelet, boundary: Boundary) -> Result<Level1d> {
    if x.is_empty() {
        return Err(Error::Empty {
            what: "signal to transform",
            expected: "at least one sample",
        });
    }
    let n_out = coeff_len(x.len(), wavelet, boundary);
    let mut level = Level1d {
        approx: vec![0.0; n_out],
        detail: vec![0.0; n_out],
        len: x.len(),
    };
    let mut work = Work::default();
    forward_lanes(
        wavelet,
        boundary,
        x,
        x.len(),
        1,
        &mut work,
        &mut level.approx,
        &mut level.detail,
    );
    Ok(level)
}

/// Checks that a level's coefficient counts fit its signal length.
pub(crate) fn check_level(
    what: &'static str,
    len: usize,
    approx: usize,
    detail: usize,
    wavelet: Wavelet,
    boundary: Boundary,
) -> Result<()> {
    if len == 0 {
        return Err(Error::Empty {
            what,
            expected: "a signal of at least one sample",
        });
    }
    let n_out = coeff_len(len, wavelet, boundary);
    if approx != n_out || detail != n_out {
        return Err(Error::Shape {
            what,
            expected: format!(
                "{n_out} approximation and detail coefficients for {len} samples ({wavelet}, {})",
                boundary.name()
            ),
            got: format!("{approx} and {detail}"),
        });
    }
    Ok(())
}

/// Inverse of [`lwt`]: rebuilds the `level.len` samples.
pub fn ilwt(level: &Level1d, wavelet: Wavelet, boundary: Boundary) -> Result<Vec<f32>> {
    check_level(
        "1-D inverse lifting",
        level.len,
        level.approx.len(),
        level.detail.len(),
        wavelet,
        boundary,
    )?;
    let mut out = vec![0.0; level.len];
    let mut work = Work::default();
    inverse_lanes(
        wavelet,
        boundary,
        &level.approx,
        &level.detail,
        level.len,
        1,
        &mut work,
        &mut out,
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirror_matches_pywt_symmetric_extension() {
        // x = [a b c]: ... c b a | a b c | c b a ...
        let idx: Vec<usize> = (-4..7).map(|i| mirror(i, 3)).collect();
        assert_eq!(idx, vec![2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0]);
        assert_eq!(mirror(-1, 1), 0);
    }

    #[test]
    fn round_trip_all_small_lengths() {
        for w in Wavelet::ALL {
            for b in [Boundary::Symmetric, Boundary::Periodization] {
                for n in 1..20 {
                    let x: Vec<f32> = (0..n).map(|i| ((i * 7919) % 31) as f32 - 15.0).collect();
                    let level = lwt(&x, w, b).unwrap();
                    let y = ilwt(&level, w, b).unwrap();
                    for (a, c) in x.iter().zip(&y) {
                        assert!((a - c).abs() < 1e-4, "{w} {b:?} n={n}: {x:?} vs {y:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn haar_matches_hand_values() {
        let level = lwt(&[4.0, 2.0, 5.0], Wavelet::Haar, Boundary::Symmetric).unwrap();
        let r = std::f32::consts::SQRT_2;
        assert_eq!(level.approx.len(), 2);
        assert!((level.approx[0] - 6.0 / r).abs() < 1e-6);
        assert!((level.detail[0] - 2.0 / r).abs() < 1e-6);
        assert!((level.approx[1] - 10.0 / r).abs() < 1e-6);
        assert!(level.detail[1].abs() < 1e-6);
    }
}
