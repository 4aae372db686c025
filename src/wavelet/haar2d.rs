//! Fused one-pass 2-D Haar and lazy transforms: each 2×2 block of two input rows gives one
//! sample of each of the four bands, so the plane is read once and written once.
//!
//! For a block `a b / c d` the orthonormal Haar bands are `cA = (a+b+c+d)/2`,
//! `cH = (a+b-c-d)/2`, `cV = (a-b+c-d)/2`, `cD = (a-b-c+d)/2` (PyWavelets' signs). An odd
//! last row or column is paired with itself, which is both PyWavelets' `'symmetric'` and
//! `'periodization'` behaviour for two-tap filters.

use super::lift2d::Level2d;
use crate::plane::Plane;

#[inline(always)]
fn haar_block(a: f32, b: f32, c: f32, d: f32) -> [f32; 4] {
    let p = a + b;
    let q = c + d;
    let m = a - b;
    let n = c - d;
    [0.5 * (p + q), 0.5 * (p - q), 0.5 * (m + n), 0.5 * (m - n)]
}

/// Forward Haar of two rows into one row of each band (`w = r0.len()`, bands `ceil(w/2)`).
#[inline(always)]
fn haar_rows(
    r0: &[f32],
    r1: &[f32],
    ar: &mut [f32],
    hr: &mut [f32],
    vr: &mut [f32],
    dr: &mut [f32],
) {
    let pairs = r0.len() / 2;
    let (r0p, r1p) = (&r0[..2 * pairs], &r1[..2 * pairs]);
    for (((((x0, x1), a), h), v), d) in r0p
        .chunks_exact(2)
        .zip(r1p.chunks_exact(2))
        .zip(ar.iter_mut())
        .zip(hr.iter_mut())
        .zip(vr.iter_mut())
        .zip(dr.iter_mut())
    {
        let [ca, ch, cv, cd] = haar_block(x0[0], x0[1], x1[0], x1[1]);
        *a = ca;
        *h = ch;
        *v = cv;
        *d = cd;
    }
    if r0.len() % 2 == 1 {
        let (a, c) = (r0[r0.len() - 1], r1[r1.len() - 1]);
        let [ca, ch, cv, cd] = haar_block(a, a, c, c);
        ar[pairs] = ca;
        hr[pairs] = ch;
        vr[pairs] = cv;
        dr[pairs] = cd;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn haar_rows_avx2(
    r0: &[f32],
    r1: &[f32],
    ar: &mut [f32],
    hr: &mut [f32],
    vr: &mut [f32],
    dr: &mut [f32],
) {
    haar_rows(r0, r1, ar, hr, vr, dr)
}

fn haar_rows_dispatch(
    r0: &[f32],
    r1: &[f32],
    ar: &mut [f32],
    hr: &mut [f32],
    vr: &mut [f32],
    dr: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above); the function only
            // uses safe slice code compiled with those features enabled.
            unsafe { haar_rows_avx2(r0, r1, ar, hr, vr, dr) };
            return;
        }
    }
    haar_rows(r0, r1, ar, hr, vr, dr)
}

/// Fused 2-D Haar; `out` bands are already shaped `ceil(w/2) × ceil(h/2)`.
pub(crate) fn haar2_forward(input: &Plane<f32>, out: &mut Level2d) {
    let h = input.height();
    let ny = out.approx.height();
    for i in 0..ny {
        let r0 = input.row(2 * i);
        let r1 = input.row((2 * i + 1).min(h - 1));
        haar_rows_dispatch(
            r0,
            r1,
            out.approx.row_mut(i),
            out.horizontal.row_mut(i),
            out.vertical.row_mut(i),
            out.diagonal.row_mut(i),
        );
    }
}

/// Inverse of [`haar2_forward`] into `out` (shaped like the original input).
pub(crate) fn haar2_inverse(level: &Level2d, out: &mut Plane<f32>) {
    let (w, h) = out.dims();
    for i in 0..level.approx.height() {
        let (ar, hr, vr, dr) = (
            level.approx.row(i),
            level.horizontal.row(i),
            level.vertical.row(i),
            level.diagonal.row(i),
        );
        for (row, sign) in [(2 * i, 1.0f32), (2 * i + 1, -1.0)] {
            if row >= h {
                continue;
            }
            for (x, o) in out.row_mut(row).iter_mut().enumerate().take(w) {
                let j = x / 2;
                let sx = if x % 2 == 0 { 1.0 } else { -1.0 };
                // a = (A+H+V+D)/2, b = (A+H-V-D)/2, c = (A-H+V-D)/2, d = (A-H-V+D)/2.
                *o = 0.5 * (ar[j] + sign * hr[j] + sx * (vr[j] + sign * dr[j]));
            }
        }
    }
}

/// Fused 2-D lazy wavelet: even/odd rows and columns to the four bands.
pub(crate) fn lazy2_forward(input: &Plane<f32>, out: &mut Level2d) {
    let (w, h) = input.dims();
    let ny = out.approx.height();
    for i in 0..ny {
        let r0 = input.row(2 * i);
        let r1 = input.row((2 * i + 1).min(h - 1));
        let pairs = w / 2;
        let bands = [
            (r0, 0usize, out.approx.row_mut(i)),
            (r0, 1, out.vertical.row_mut(i)),
            (r1, 0, out.horizontal.row_mut(i)),
            (r1, 1, out.diagonal.row_mut(i)),
        ];
        for (r, phase, o) in bands {
            for (dst, pair) in o.iter_mut().zip(r[..2 * pairs].chunks_exact(2)) {
                *dst = pair[phase];
            }
            if w % 2 == 1 {
                o[pairs] = r[w - 1];
            }
        }
    }
}

/// Inverse of [`lazy2_forward`].
pub(crate) fn lazy2_inverse(level: &Level2d, out: &mut Plane<f32>) {
    let (w, h) = out.dims();
    for y in 0..h {
        let i = y / 2;
        let (even, odd) = if y % 2 == 0 {
            (level.approx.row(i), level.vertical.row(i))
        } else {
            (level.horizontal.row(i), level.diagonal.row(i))
        };
        for (x, o) in out.row_mut(y).iter_mut().enumerate().take(w) {
            *o = if x % 2 == 0 { even[x / 2] } else { odd[x / 2] };
        }
    }
}
