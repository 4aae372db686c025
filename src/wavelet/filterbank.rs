//! The filter-bank DWT: direct convolution with PyWavelets' analysis and synthesis filters
//! followed by down-sampling (and up-sampling for the inverse), 1-D and separable 2-D.
//!
//! It is the textbook reference the lifting engine is checked against, and the "DWT" row of
//! the paper's speed comparison. The formulas are PyWavelets' own: with filters of length
//! `F`, `cA[o] = Σ_j h[j]·x[2o + 1 - j]` on the mirrored signal (`'symmetric'`, `o` in
//! `0..(n + F - 1)/2`) or `cA[o] = Σ_j h[j]·x[(2o + F/2 - j) mod n']` on the periodic signal
//! (`'periodization'`, `n'` = `n` rounded up to even by repeating the last sample).

use super::lift2d::{Level2d, check_level2, check_nonempty, separable_forward};
use super::lifting::{Level1d, check_level, mirror};
use super::{Boundary, Wavelet, coeff_len};
use crate::error::{Error, Result};
use crate::plane::Plane;

/// The four filters of a wavelet, as PyWavelets lists them (`dec_lo`, `dec_hi`, `rec_lo`,
/// `rec_hi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filters {
    /// Analysis low-pass.
    pub dec_lo: &'static [f64],
    /// Analysis high-pass.
    pub dec_hi: &'static [f64],
    /// Synthesis low-pass.
    pub rec_lo: &'static [f64],
    /// Synthesis high-pass.
    pub rec_hi: &'static [f64],
}

const R2: f64 = std::f64::consts::FRAC_1_SQRT_2;

static LAZY: Filters = Filters {
    dec_lo: &[0.0, 1.0],
    dec_hi: &[1.0, 0.0],
    rec_lo: &[1.0, 0.0],
    rec_hi: &[0.0, 1.0],
};

static HAAR: Filters = Filters {
    dec_lo: &[R2, R2],
    dec_hi: &[-R2, R2],
    rec_lo: &[R2, R2],
    rec_hi: &[R2, -R2],
};

static DB2: Filters = Filters {
    dec_lo: &[
        -0.129_409_522_551_260_37,
        0.224_143_868_042_013_4,
        0.836_516_303_737_807_9,
        0.482_962_913_144_534_16,
    ],
    dec_hi: &[
        -0.482_962_913_144_534_16,
        0.836_516_303_737_807_9,
        -0.224_143_868_042_013_4,
        -0.129_409_522_551_260_37,
    ],
    rec_lo: &[
        0.482_962_913_144_534_16,
        0.836_516_303_737_807_9,
        0.224_143_868_042_013_4,
        -0.129_409_522_551_260_37,
    ],
    rec_hi: &[
        -0.129_409_522_551_260_37,
        -0.224_143_868_042_013_4,
        0.836_516_303_737_807_9,
        -0.482_962_913_144_534_16,
    ],
};

static BIOR22: Filters = Filters {
    dec_lo: &[
        0.0,
        -0.176_776_695_296_636_9,
        0.353_553_390_593_273_8,
        1.060_660_171_779_821_2,
        0.353_553_390_593_273_8,
        -0.176_776_695_296_636_9,
    ],
    dec_hi: &[
        0.0,
        0.353_553_390_593_273_8,
        -R2,
        0.353_553_390_593_273_8,
        0.0,
        0.0,
    ],
    rec_lo: &[
        0.0,
        0.353_553_390_593_273_8,
        R2,
        0.353_553_390_593_273_8,
        0.0,
        0.0,
    ],
    rec_hi: &[
        0.0,
        0.176_776_695_296_636_9,
        0.353_553_390_593_273_8,
        -1.060_660_171_779_821_2,
        0.353_553_390_593_273_8,
        0.176_776_695_296_636_9,
    ],
};

static BIOR44: Filters = Filters {
    dec_lo: &[
        0.0,
        0.037_828_455_507_264_04,
        -0.023_849_465_019_556_843,
        -0.110_624_404_418_437_18,
        0.377_402_855_612_830_66,
        0.852_698_679_008_893_8,
        0.377_402_855_612_830_66,
        -0.110_624_404_418_437_18,
        -0.023_849_465_019_556_843,
        0.037_828_455_507_264_04,
    ],
    dec_hi: &[
        0.0,
        -0.064_538_882_628_697_06,
        0.040_689_417_609_164_06,
        0.418_092_273_221_617_24,
        -0.788_485_616_405_582_9,
        0.418_092_273_221_617_24,
        0.040_689_417_609_164_06,
        -0.064_538_882_628_697_06,
        0.0,
        0.0,
    ],
    rec_lo: &[
        0.0,
        -0.064_538_882_628_697_06,
        -0.040_689_417_609_164_06,
        0.418_092_273_221_617_24,
        0.788_485_616_405_582_9,
        0.418_092_273_221_617_24,
        -0.040_689_417_609_164_06,
        -0.064_538_882_628_697_06,
        0.0,
        0.0,
    ],
    rec_hi: &[
        0.0,
        -0.037_828_455_507_264_04,
        -0.023_849_465_019_556_843,
        0.110_624_404_418_437_18,
        0.377_402_855_612_830_66,
        -0.852_698_679_008_893_8,
        0.377_402_855_612_830_66,
        0.110_624_404_418_437_18,
        -0.023_849_465_019_556_843,
        -0.037_828_455_507_264_04,
    ],
};

impl Filters {
    /// PyWavelets' filters for `wavelet` (`haar`, `db2`, `bior2.2`, `bior4.4`; the lazy
    /// wavelet as the two-tap selectors `[0, 1]` / `[1, 0]`).
    pub fn of(wavelet: Wavelet) -> &'static Filters {
        match wavelet {
            Wavelet::Lazy => &LAZY,
            Wavelet::Haar => &HAAR,
            Wavelet::Db2 => &DB2,
            Wavelet::Cdf53 => &BIOR22,
            Wavelet::Cdf97 => &BIOR44,
        }
    }

    fn len(&self) -> usize {
        self.dec_lo.len()
    }
}

fn to_f32<const N: usize>(taps: &[f64]) -> [f32; N] {
    let mut out = [0.0; N];
    for (o, t) in out.iter_mut().zip(taps) {
        *o = *t as f32;
    }
    out
}

/// Source index of tap `j` for output `o`, or the mirrored/wrapped equivalent.
#[inline]
fn src_index(i: isize, n: usize, boundary: Boundary) -> usize {
    match boundary {
        Boundary::Symmetric => mirror(i, n),
        // The padded periodic signal has even length n' and sample n' - 1 = x[n - 1].
        Boundary::Periodization => {
            let np = n + n % 2;
            (i.rem_euclid(np as isize) as usize).min(n - 1)
        }
    }
}

#[inline]
fn axpy(acc: &mut [f32], src: &[f32], c: f32) {
    for (a, s) in acc.iter_mut().zip(src) {
        *a += c * s;
    }
}

/// Analysis of `n` lane-vector samples into `approx`/`detail` (`coeff_len(n) * lanes`).
fn analysis_lanes(
    wavelet: Wavelet,
    boundary: Boundary,
    x: &[f32],
    n: usize,
    lanes: usize,
    approx: &mut [f32],
    detail: &mut [f32],
) {
    let f = Filters::of(wavelet);
    let flen = f.len();
    let lo: [f32; 10] = to_f32(f.dec_lo);
    let hi: [f32; 10] = to_f32(f.dec_hi);
    let base: isize = match boundary {
        Boundary::Symmetric => 1,
        Boundary::Periodization => (flen / 2) as isize,
    };
    let n_out = approx.len() / lanes;
    approx.fill(0.0);
    detail.fill(0.0);
    for o in 0..n_out {
        let a = &mut approx[o * lanes..(o + 1) * lanes];
        let d = &mut detail[o * lanes..(o + 1) * lanes];
        let top = 2 * o as isize + base;
        let interior = top - (flen as isize - 1) >= 0 && top < n as isize;
        for j in 0..flen {
            let i = top - j as isize;
            let m = if interior {
                i as usize
            } else {
                src_index(i, n, boundary)
            };
            let s = &x[m * lanes..(m + 1) * lanes];
            if lanes == 1 {
                a[0] += lo[j] * s[0];
                d[0] += hi[j] * s[0];
            } else {
                axpy(a, s, lo[j]);
                axpy(d, s, hi[j]);
            }
        }
    }
}

/// Synthesis: rebuilds `n` lane-vector samples into `out` from `approx`/`detail`.
#[allow(clippy::too_many_arguments)]
fn synthesis_lanes(
    wavelet: Wavelet,
    boundary: Boundary,
    approx: &[f32],
    detail: &[f32],
    n: usize,
    lanes: usize,
    out: &mut [f32],
) {
    let f = Filters::of(wavelet);
    let flen = f.len();
    let rl: [f32; 10] = to_f32(f.rec_lo);
    let rh: [f32; 10] = to_f32(f.rec_hi);
    let n_out = approx.len() / lanes;
    let c: isize = match boundary {
        Boundary::Symmetric => flen as isize - 1,
        Boundary::Periodization => (flen / 2) as isize,
    };
    out.fill(0.0);
    for i in 0..n {
        let x = &mut out[i * lanes..(i + 1) * lanes];
        for k in 0..flen {
            // Up-sampled coefficient u[m] with u[2o + 1] = coefficient o.
            let mut m = i as isize + c - k as isize;
            if boundary == Boundary::Periodization {
                m = m.rem_euclid(2 * n_out as isize);
            }
            if m < 0 || m % 2 == 0 {
                continue;
            }
            let o = ((m - 1) / 2) as usize;
            if o >= n_out {
                continue;
            }
            let a = &approx[o * lanes..(o + 1) * lanes];
            let d = &detail[o * lanes..(o + 1) * lanes];
            if lanes == 1 {
                x[0] += rl[k] * a[0] + rh[k] * d[0];
            } else {
                axpy(x, a, rl[k]);
                axpy(x, d, rh[k]);
            }
        }
    }
}

/// One level of the 1-D filter-bank DWT; PyWavelets' `pywt.dwt(x, w, mode)`.
pub fn dwt(x: &[f32], wavelet: Wavelet, boundary: Boundary) -> Result<Level1d> {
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
    analysis_lanes(
        wavelet,
        boundary,
        x,
        x.len(),
        1,
        &mut level.approx,
        &mut level.detail,
    );
    Ok(level)
}

/// Inverse of [`dwt`] (PyWavelets' `pywt.idwt`, cut to the original length).
pub fn idwt(level: &Level1d, wavelet: Wavelet, boundary: Boundary) -> Result<Vec<f32>> {
    check_level(
        "1-D inverse DWT",
        level.len,
        level.approx.len(),
        level.detail.len(),
        wavelet,
        boundary,
    )?;
    let mut out = vec![0.0; level.len];
    synthesis_lanes(
        wavelet,
        boundary,
        &level.approx,
        &level.detail,
        level.len,
        1,
        &mut out,
    );
    Ok(out)
}

/// One level of the 2-D filter-bank DWT; PyWavelets' `pywt.dwt2(x, w, mode)`.
pub fn dwt2(input: &Plane<f32>, wavelet: Wavelet, boundary: Boundary) -> Result<Level2d> {
    let mut out = Level2d::new();
    dwt2_into(input, wavelet, boundary, &mut out)?;
    Ok(out)
}

/// [`dwt2`] into a caller-kept [`Level2d`], reusing its buffers.
pub fn dwt2_into(
    input: &Plane<f32>,
    wavelet: Wavelet,
    boundary: Boundary,
    out: &mut Level2d,
) -> Result<()> {
    let (w, h) = input.dims();
    check_nonempty("2-D DWT", w, h)?;
    let nx = coeff_len(w, wavelet, boundary);
    let ny = coeff_len(h, wavelet, boundary);
    out.reshape_bands(nx, ny, w, h);
    let sc = &mut out.scratch;
    separable_forward(
        input,
        nx,
        [&mut sc.low, &mut sc.high],
        [
            out.approx.data_mut(),
            out.horizontal.data_mut(),
            out.vertical.data_mut(),
            out.diagonal.data_mut(),
        ],
        |src, len, stride, low, high| {
            analysis_lanes(wavelet, boundary, src, len, stride, low, high)
        },
    );
    Ok(())
}

/// Inverse of [`dwt2`].
pub fn idwt2(level: &Level2d, wavelet: Wavelet, boundary: Boundary) -> Result<Plane<f32>> {
    check_level2(level, wavelet, boundary)?;
    let (w, h) = (level.input_width, level.input_height);
    let nx = level.approx.width();
    let mut low = vec![0.0; nx * h];
    let mut high = vec![0.0; nx * h];
    synthesis_lanes(
        wavelet,
        boundary,
        level.approx.data(),
        level.horizontal.data(),
        h,
        nx,
        &mut low,
    );
    synthesis_lanes(
        wavelet,
        boundary,
        level.vertical.data(),
        level.diagonal.data(),
        h,
        nx,
        &mut high,
    );
    let mut out = Plane::new(w, h);
    for y in 0..h {
        synthesis_lanes(
            wavelet,
            boundary,
            &low[y * nx..(y + 1) * nx],
            &high[y * nx..(y + 1) * nx],
            w,
            1,
            out.row_mut(y),
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::{ilwt2, lwt, lwt2};

    fn signal(n: usize) -> Vec<f32> {
        (0..n).map(|i| ((i * 37 + 11) % 23) as f32 - 11.0).collect()
    }

    #[test]
    fn filter_bank_equals_lifting_1d() {
        for w in Wavelet::ALL {
            for b in [Boundary::Symmetric, Boundary::Periodization] {
                for n in 1..24 {
                    let x = signal(n);
                    let f = dwt(&x, w, b).unwrap();
                    let l = lwt(&x, w, b).unwrap();
                    for (p, q) in f
                        .approx
                        .iter()
                        .chain(&f.detail)
                        .zip(l.approx.iter().chain(&l.detail))
                    {
                        assert!((p - q).abs() < 1e-4 * (1.0 + p.abs()), "{w} {b:?} n={n}");
                    }
                    let back = idwt(&f, w, b).unwrap();
                    for (p, q) in x.iter().zip(&back) {
                        assert!((p - q).abs() < 1e-4, "{w} {b:?} n={n} inverse");
                    }
                }
            }
        }
    }

    #[test]
    fn filter_bank_equals_lifting_2d() {
        let img = Plane::from_fn(13, 10, |x, y| ((x * 13 + y * 7 + x * y) % 41) as f32);
        for w in Wavelet::ALL {
            for b in [Boundary::Symmetric, Boundary::Periodization] {
                let f = dwt2(&img, w, b).unwrap();
                let l = lwt2(&img, w, b).unwrap();
                for (p, q) in f.bands().iter().zip(l.bands()) {
                    assert_eq!(p.dims(), q.dims());
                    for (a, c) in p.data().iter().zip(q.data()) {
                        assert!((a - c).abs() < 1e-3 * (1.0 + a.abs()), "{w} {b:?}");
                    }
                }
                let back = idwt2(&f, w, b).unwrap();
                let back_l = ilwt2(&l, w, b).unwrap();
                for ((a, c), e) in img.data().iter().zip(back.data()).zip(back_l.data()) {
                    assert!((a - c).abs() < 1e-3 && (a - e).abs() < 1e-3, "{w} {b:?}");
                }
            }
        }
    }
}
