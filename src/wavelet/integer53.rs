//! The reversible integer CDF 5/3 transform of JPEG 2000 (ITU-T T.800 Annex F) on `i32`,
//! 1-D and separable 2-D: integer in, integer out, and the inverse is bit-exact.
//!
//! Steps: `d[n] -= ⌊(s[n] + s[n+1]) / 2⌋`, then `s[n] += ⌊(d[n-1] + d[n] + 2) / 4⌋`, no
//! scaling. So `approx` ≈ the float CDF 5/3 approximation / √2 and `detail` ≈ −√2 × the
//! float detail (up to the floors). The boundary modes place the samples exactly as the
//! float engine does (same counts); sums are formed in `i64` and the results wrap in
//! `i32`, so the transform stays reversible for every input (values stay exact without
//! wrapping while |x| < 2^29 per level).

use super::lift2d::{Level2d, check_level2, check_nonempty, separable_forward};
use super::lifting::{Ext, Level1d, Work, check_level, map_index, margin, mirror};
use super::{Boundary, Wavelet, coeff_len};
use crate::error::{Error, Result};
use crate::plane::Plane;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Dir {
    Forward,
    Inverse,
}

#[inline]
fn predict_value(a: i32, b: i32) -> i32 {
    ((i64::from(a) + i64::from(b)) >> 1) as i32
}

#[inline]
fn update_value(a: i32, b: i32) -> i32 {
    ((i64::from(a) + i64::from(b) + 2) >> 2) as i32
}

/// `target[n] ±= f(src[n + o1], src[n + o2])` over lane vectors.
fn int_step(
    target: &mut [i32],
    src: &[i32],
    lanes: usize,
    offsets: (isize, isize),
    f: fn(i32, i32) -> i32,
    sign: i32,
    ext: Ext,
) {
    let nt = target.len() / lanes;
    let ns = src.len() / lanes;
    if nt == 0 || ns == 0 {
        return;
    }
    for n in 0..nt {
        let interior = n as isize + offsets.0 >= 0 && n as isize + offsets.1 < ns as isize;
        let (m1, m2) = if interior {
            (
                (n as isize + offsets.0) as usize,
                (n as isize + offsets.1) as usize,
            )
        } else {
            (
                map_index(n as isize + offsets.0, ns, ext),
                map_index(n as isize + offsets.1, ns, ext),
            )
        };
        let t = &mut target[n * lanes..(n + 1) * lanes];
        let s1 = &src[m1 * lanes..(m1 + 1) * lanes];
        let s2 = &src[m2 * lanes..(m2 + 1) * lanes];
        for ((a, b1), b2) in t.iter_mut().zip(s1).zip(s2) {
            let v = f(*b1, *b2);
            *a = if sign > 0 {
                a.wrapping_add(v)
            } else {
                a.wrapping_sub(v)
            };
        }
    }
}

fn run(work: &mut Work<i32>, lanes: usize, ext: Ext, dir: Dir) {
    match dir {
        Dir::Forward => {
            int_step(&mut work.d, &work.s, lanes, (0, 1), predict_value, -1, ext);
            int_step(&mut work.s, &work.d, lanes, (-1, 0), update_value, 1, ext);
        }
        Dir::Inverse => {
            int_step(&mut work.s, &work.d, lanes, (-1, 0), update_value, -1, ext);
            int_step(&mut work.d, &work.s, lanes, (0, 1), predict_value, 1, ext);
        }
    }
}

#[inline]
fn copy_sample(dst: &mut [i32], di: usize, src: &[i32], si: usize, lanes: usize) {
    dst[di * lanes..(di + 1) * lanes].copy_from_slice(&src[si * lanes..(si + 1) * lanes]);
}

#[allow(clippy::too_many_arguments)]
fn forward_lanes(
    boundary: Boundary,
    x: &[i32],
    n: usize,
    lanes: usize,
    work: &mut Work<i32>,
    approx: &mut [i32],
    detail: &mut [i32],
) {
    let scheme = Wavelet::Cdf53.scheme();
    let n_out = coeff_len(n, Wavelet::Cdf53, boundary);
    match boundary {
        Boundary::Periodization => {
            work.s.resize(n_out * lanes, 0);
            work.d.resize(n_out * lanes, 0);
            for k in 0..n_out {
                copy_sample(&mut work.s, k, x, 2 * k, lanes);
                copy_sample(&mut work.d, k, x, (2 * k + 1).min(n - 1), lanes);
            }
            run(work, lanes, Ext::Periodic, Dir::Forward);
            approx.copy_from_slice(&work.s);
            detail.copy_from_slice(&work.d);
        }
        Boundary::Symmetric => {
            let m = margin(scheme);
            let shift = (scheme.filter_len / 2 - 1 + 2 * m) as isize;
            let half = n_out + 2 * m;
            work.s.resize(half * lanes, 0);
            work.d.resize(half * lanes, 0);
            for k in 0..half {
                let i = 2 * k as isize - shift;
                copy_sample(&mut work.s, k, x, mirror(i, n), lanes);
                copy_sample(&mut work.d, k, x, mirror(i + 1, n), lanes);
            }
            run(work, lanes, Ext::Clamp, Dir::Forward);
            approx.copy_from_slice(&work.s[m * lanes..(m + n_out) * lanes]);
            detail.copy_from_slice(&work.d[m * lanes..(m + n_out) * lanes]);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn inverse_lanes(
    boundary: Boundary,
    approx: &[i32],
    detail: &[i32],
    n: usize,
    lanes: usize,
    work: &mut Work<i32>,
    out: &mut [i32],
) {
    let scheme = Wavelet::Cdf53.scheme();
    let n_out = coeff_len(n, Wavelet::Cdf53, boundary);
    match boundary {
        Boundary::Periodization => {
            work.s.clear();
            work.s.extend_from_slice(approx);
            work.d.clear();
            work.d.extend_from_slice(detail);
            run(work, lanes, Ext::Periodic, Dir::Inverse);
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
            work.s.resize(half * lanes, 0);
            work.d.clear();
            work.d.resize(half * lanes, 0);
            work.s[m * lanes..(m + n_out) * lanes].copy_from_slice(approx);
            work.d[m * lanes..(m + n_out) * lanes].copy_from_slice(detail);
            run(work, lanes, Ext::Clamp, Dir::Inverse);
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

/// One level of the reversible integer 5/3 transform of `x`.
pub fn lwt53_int(x: &[i32], boundary: Boundary) -> Result<Level1d<i32>> {
    if x.is_empty() {
        return Err(Error::Empty {
            what: "signal to transform",
            expected: "at least one sample",
        });
    }
    let n_out = coeff_len(x.len(), Wavelet::Cdf53, boundary);
    let mut level = Level1d {
        approx: vec![0; n_out],
        detail: vec![0; n_out],
        len: x.len(),
    };
    let mut work = Work::default();
    forward_lanes(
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

/// Bit-exact inverse of [`lwt53_int`].
pub fn ilwt53_int(level: &Level1d<i32>, boundary: Boundary) -> Result<Vec<i32>> {
    check_level(
        "1-D inverse integer 5/3",
        level.len,
        level.approx.len(),
        level.detail.len(),
        Wavelet::Cdf53,
        boundary,
    )?;
    let mut out = vec![0; level.len];
    let mut work = Work::default();
    inverse_lanes(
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

/// One level of the separable 2-D reversible integer 5/3 transform (rows, then columns).
pub fn lwt2_53_int(input: &Plane<i32>, boundary: Boundary) -> Result<Level2d<i32>> {
    let (w, h) = input.dims();
    check_nonempty("2-D integer 5/3", w, h)?;
    let nx = coeff_len(w, Wavelet::Cdf53, boundary);
    let ny = coeff_len(h, Wavelet::Cdf53, boundary);
    let mut out = Level2d::new();
    out.reshape_bands(nx, ny, w, h);
    let mut work = Work::default();
    let (mut low, mut high) = (Vec::new(), Vec::new());
    separable_forward(
        input,
        nx,
        [&mut low, &mut high],
        [
            out.approx.data_mut(),
            out.horizontal.data_mut(),
            out.vertical.data_mut(),
            out.diagonal.data_mut(),
        ],
        |src, len, stride, lo, hi| forward_lanes(boundary, src, len, stride, &mut work, lo, hi),
    );
    Ok(out)
}

/// Bit-exact inverse of [`lwt2_53_int`].
pub fn ilwt2_53_int(level: &Level2d<i32>, boundary: Boundary) -> Result<Plane<i32>> {
    check_level2(level, Wavelet::Cdf53, boundary)?;
    let (w, h) = (level.input_width, level.input_height);
    let nx = level.approx.width();
    let mut work = Work::default();
    let mut low = vec![0; nx * h];
    let mut high = vec![0; nx * h];
    inverse_lanes(
        boundary,
        level.approx.data(),
        level.horizontal.data(),
        h,
        nx,
        &mut work,
        &mut low,
    );
    inverse_lanes(
        boundary,
        level.vertical.data(),
        level.diagonal.data(),
        h,
        nx,
        &mut work,
        &mut high,
    );
    let mut out = Plane::new(w, h);
    for y in 0..h {
        inverse_lanes(
            boundary,
            &low[y * nx..(y + 1) * nx],
            &high[y * nx..(y + 1) * nx],
            w,
            1,
            &mut work,
            out.row_mut(y),
        );
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jpeg2000_hand_example() {
        // x = [1 2 3 4 5 6 7 8], periodic: d[n] = x_odd - floor((x_even[n] + x_even[n+1])/2).
        let x: Vec<i32> = (1..=8).collect();
        let level = lwt53_int(&x, Boundary::Periodization).unwrap();
        // d = [2-2, 4-4, 6-6, 8-floor((7+1)/2)=4] = [0, 0, 0, 4].
        assert_eq!(level.detail, vec![0, 0, 0, 4]);
        // s[n] = x_even[n] + floor((d[n-1] + d[n] + 2)/4), d[-1] = d[3] = 4.
        assert_eq!(level.approx, vec![1 + 1, 3, 5, 7 + 1]);
        assert_eq!(ilwt53_int(&level, Boundary::Periodization).unwrap(), x);
    }

    #[test]
    fn extreme_values_still_reversible() {
        let x = vec![i32::MAX, i32::MIN, i32::MAX, 0, -7, i32::MIN];
        for b in [Boundary::Symmetric, Boundary::Periodization] {
            let level = lwt53_int(&x, b).unwrap();
            assert_eq!(ilwt53_int(&level, b).unwrap(), x);
        }
    }
}
