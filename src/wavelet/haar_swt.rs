//! The undecimated 2-D Haar transform by box sums: its level-`j` details are differences
//! of two adjacent `2^(j-1) × 2^j` boxes, read from one integral image in six lookups.
//!
//! With the hole-`h` filters of the à trous Haar (`h = 2^(j-1)`; low-pass taps `(-h/2, +h/2)`
//! below level 1), the level-`j` approximation at `(x, y)` is the mean of the `2h × 2h`
//! box with columns `x-h+1 ..= x+h` and rows `y-h+1 ..= y+h`, and the details are
//!
//! * `cV_j(x, y)` = (sum of columns `x+1 ..= x+h` − sum of columns `x-h+1 ..= x`) / (2h²)
//!   over rows `y-h+1 ..= y+h` (the horizontal gradient),
//! * `cH_j(x, y)` the same with rows and columns swapped (the vertical gradient),
//!
//! which is exactly what the separable engine computes with those filters. The integral
//! image is built once in wrapping `u32` arithmetic on the mirror-padded image, so every box
//! difference is exact (it is far below 2^31 even when the total wraps).

use crate::plane::Plane;

/// A mirror-padded summed-area table of an 8-bit image.
#[derive(Clone, Debug, Default)]
pub(crate) struct IntegralImage {
    sums: Vec<u32>,
    stride: usize,
    margin: usize,
    padded_row: Vec<u8>,
}

impl IntegralImage {
    /// Builds the table of `input` padded by `margin` mirrored pixels on every side.
    pub(crate) fn build(&mut self, input: &Plane<u8>, margin: usize) {
        let (w, h) = input.dims();
        let pw = w + 2 * margin;
        let ph = h + 2 * margin;
        self.stride = pw + 1;
        self.margin = margin;
        self.sums.clear();
        self.sums.resize(self.stride * (ph + 1), 0);
        self.padded_row.resize(pw, 0);
        for py in 0..ph {
            let src = input.row(super::lifting::mirror(py as isize - margin as isize, h));
            let row = &mut self.padded_row;
            row[margin..margin + w].copy_from_slice(src);
            for k in 0..margin {
                row[margin - 1 - k] = src[super::lifting::mirror(-1 - k as isize, w)];
                row[margin + w + k] = src[super::lifting::mirror((w + k) as isize, w)];
            }
            let (before, after) = self.sums.split_at_mut((py + 1) * self.stride);
            let prev = &before[py * self.stride..];
            let cur = &mut after[..self.stride];
            let mut run = 0u32;
            cur[0] = 0;
            for ((c, p), &v) in cur[1..].iter_mut().zip(&prev[1..]).zip(row.iter()) {
                run = run.wrapping_add(u32::from(v));
                *c = p.wrapping_add(run);
            }
        }
    }

    /// Row `y` of the level-`level` details: `gx` = cV (rising to the right is positive),
    /// `gy` = cH (rising downwards is positive), for `x` in `0..gx.len()`.
    /// Needs `margin >= 2^(level-1)`.
    pub(crate) fn details_row(&self, level: usize, y: usize, gx: &mut [f32], gy: &mut [f32]) {
        let h = 1usize << (level - 1);
        debug_assert!(self.margin >= h);
        let w = gx.len();
        let m = self.margin;
        let s = self.stride;
        let row = |r: usize| &self.sums[r * s..(r + 1) * s];
        let scale = 1.0 / (2 * h * h) as f32;
        // Horizontal gradient: column lines x-h+1, x+1, x+h+1 (+m); row lines y-h+1, y+h+1.
        let (top, bottom) = (row(y + m + 1 - h), row(y + m + 1 + h));
        let (cl, cm, cr) = (m + 1 - h, m + 1, m + 1 + h);
        let (bl, bm, br) = (
            &bottom[cl..cl + w],
            &bottom[cm..cm + w],
            &bottom[cr..cr + w],
        );
        let (tl, tm, tr) = (&top[cl..cl + w], &top[cm..cm + w], &top[cr..cr + w]);
        let gx = &mut gx[..w];
        for x in 0..w {
            let b = br[x]
                .wrapping_sub(bm[x].wrapping_mul(2))
                .wrapping_add(bl[x]);
            let t = tr[x]
                .wrapping_sub(tm[x].wrapping_mul(2))
                .wrapping_add(tl[x]);
            gx[x] = b.wrapping_sub(t) as i32 as f32 * scale;
        }
        // Vertical gradient: row lines y-h+1, y+1, y+h+1; column lines x-h+1, x+h+1.
        let (r0, r1, r2) = (row(y + m + 1 - h), row(y + m + 1), row(y + m + 1 + h));
        let (c0, c1) = (m + 1 - h, m + 1 + h);
        let (a0, b0) = (&r0[c0..c0 + w], &r0[c1..c1 + w]);
        let (a1, b1) = (&r1[c0..c0 + w], &r1[c1..c1 + w]);
        let (a2, b2) = (&r2[c0..c0 + w], &r2[c1..c1 + w]);
        let gy = &mut gy[..w];
        for x in 0..w {
            let d0 = b0[x].wrapping_sub(a0[x]);
            let d1 = b1[x].wrapping_sub(a1[x]);
            let d2 = b2[x].wrapping_sub(a2[x]);
            gy[x] = d2.wrapping_sub(d1.wrapping_mul(2)).wrapping_add(d0) as i32 as f32 * scale;
        }
    }
}
