//! The wavelet edge detector's fast path for the Haar levels 1 and 2: their undecimated
//! details computed in integers from a 4×4 window of the mirror-padded image, fused with the
//! scale combination, one output row at a time.
//!
//! At level `j` (`h = 2^(j-1)`) the Haar details are box differences over `2h` rows and
//! columns (see [`crate::wavelet::haar_swt`]): at level 1 the 2×2 differences, at level 2
//! the differences of two adjacent 2×4 boxes. For `h <= 2` every box lies in the window of
//! rows `y-1 ..= y+2` and columns `x-1 ..= x+2`: four column sums per row of the window
//! ([`FineRows`]) give the exact integer numerators the integral image gives, with no table
//! to build or read back, and the `f32` combination is the detector's own with its
//! power-of-two factors gathered (see [`fine_row`]), so this path equals the integral-image
//! one bit for bit (a test checks it).

use crate::plane::Plane;
use crate::wavelet::edge_support::mirror;

/// Padding on every side of the image (the window reaches two pixels right and below).
const MARGIN: usize = 2;

/// The mirror-padded copy of the input the rows are read from.
#[derive(Clone, Debug, Default)]
pub(crate) struct PaddedImage {
    data: Vec<u8>,
    stride: usize,
}

impl PaddedImage {
    /// Copies `input` with [`MARGIN`] mirrored pixels on every side (PyWavelets'
    /// `'symmetric'`, as the integral image pads).
    pub(crate) fn build(&mut self, input: &Plane<u8>) {
        let (w, h) = input.dims();
        let stride = w + 2 * MARGIN;
        self.stride = stride;
        self.data.resize(stride * (h + 2 * MARGIN), 0);
        for py in 0..h + 2 * MARGIN {
            let src = input.row(mirror(py as isize - MARGIN as isize, h));
            let row = &mut self.data[py * stride..(py + 1) * stride];
            row[MARGIN..MARGIN + w].copy_from_slice(src);
            for k in 0..MARGIN {
                row[MARGIN - 1 - k] = src[mirror(-1 - k as isize, w)];
                row[MARGIN + w + k] = src[mirror((w + k) as isize, w)];
            }
        }
    }

    /// Padded row of image row `y + dy` (`-MARGIN <= dy <= MARGIN`), from column `-MARGIN`.
    #[inline(always)]
    fn row(&self, y: usize, dy: isize) -> &[u8] {
        let py = (y as isize + MARGIN as isize + dy) as usize;
        &self.data[py * self.stride..(py + 1) * self.stride]
    }
}

/// Which of the two fine levels are combined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FineLevels {
    /// Level 1 alone.
    One,
    /// Level 2 alone (level 1 only smooths).
    Two,
    /// Levels 1 and 2 (the detector's default).
    OneAndTwo,
}

impl FineLevels {
    /// The fine levels `first ..= last`, if both are at most 2.
    pub(crate) fn of(first: usize, last: usize) -> Option<Self> {
        match (first, last) {
            (1, 1) => Some(FineLevels::One),
            (2, 2) => Some(FineLevels::Two),
            (1, 2) => Some(FineLevels::OneAndTwo),
            _ => None,
        }
    }
}

/// Per-row column sums of the window, reused from row to row.
#[derive(Clone, Debug, Default)]
pub(crate) struct FineRows {
    /// Rows `y`, `y+1` summed (level 1's column sums).
    v1: Vec<i32>,
    /// Row `y+1` minus row `y`.
    dv1: Vec<i32>,
    /// Rows `y-1 ..= y+2` summed (level 2's column sums).
    v2: Vec<i32>,
    /// Rows `y+1 ..= y+2` minus rows `y-1 ..= y`.
    dv2: Vec<i32>,
}

/// Row `y` of the detector's strength and gradient (each slice the image's width) from the
/// padded image.
///
/// The integer numerators of each level `d = (dx, dy)` give the `f32` result of the
/// detector's general combination exactly, with its power-of-two factors gathered: level 1's
/// energy `(dx/2)² + (dy/2)²` scaled by `1/256` is `s₁ · 2⁻¹⁰` with `s₁ = dx² + dy²`, level
/// 2's `s₂ · 2⁻¹⁴` (both sums below 2²⁴, so exact in `f32`), and scaling by a power of two
/// commutes with rounding and with a correctly rounded square root. So
/// `16 · (e₁ e₂)^(1/4) = ¼ · (s₁ s₂)^(1/4)` and `((dx₁/2 + dx₂/8) / 2 = (4 dx₁ + dx₂) / 16`
/// to the last bit. The energy floor never applies: a nonzero energy is at least `2⁻¹⁴`.
pub(crate) fn fine_row(
    padded: &PaddedImage,
    levels: FineLevels,
    y: usize,
    sums: &mut FineRows,
    strength: &mut [f32],
    gx: &mut [f32],
    gy: &mut [f32],
) {
    let rows = [
        padded.row(y, -1),
        padded.row(y, 0),
        padded.row(y, 1),
        padded.row(y, 2),
    ];
    let pw = rows[0].len();
    for v in [&mut sums.v1, &mut sums.dv1, &mut sums.v2, &mut sums.dv2] {
        v.resize(pw, 0);
    }
    column_sums(rows, sums);
    match levels {
        FineLevels::One => kernel_1(sums, strength, gx, gy),
        FineLevels::Two => kernel_2(sums, strength, gx, gy),
        FineLevels::OneAndTwo => kernel_12(sums, strength, gx, gy),
    }
}

/// [`fine_row`] for every row of the planes (sized as the padded image's input).
pub(crate) fn fine_plane(
    padded: &PaddedImage,
    levels: FineLevels,
    sums: &mut FineRows,
    strength: &mut Plane<f32>,
    gx: &mut Plane<f32>,
    gy: &mut Plane<f32>,
) {
    for y in 0..strength.height() {
        fine_row(
            padded,
            levels,
            y,
            sums,
            strength.row_mut(y),
            gx.row_mut(y),
            gy.row_mut(y),
        );
    }
}

dispatch_avx2! {
    /// The four column sums of rows `y-1 ..= y+2` at every padded column.
    fn column_sums(rows: [&[u8]; 4], sums: &mut FineRows) {
        let n = rows[0].len();
        let [a, b, c, d] = rows.map(|r| &r[..n]);
        let (v1, dv1) = (&mut sums.v1[..n], &mut sums.dv1[..n]);
        let (v2, dv2) = (&mut sums.v2[..n], &mut sums.dv2[..n]);
        for i in 0..n {
            let (a, b, c, d) = (
                i32::from(a[i]),
                i32::from(b[i]),
                i32::from(c[i]),
                i32::from(d[i]),
            );
            v1[i] = b + c;
            dv1[i] = c - b;
            v2[i] = (a + d) + (b + c);
            dv2[i] = (c + d) - (a + b);
        }
    }
}

/// Level-1 numerators at image column `x`: 2×2 differences (rows y, y+1; columns x, x+1).
/// Image column `c` is padded column `c + MARGIN`.
#[inline(always)]
fn level1(s: &FineRows, x: usize) -> (i32, i32) {
    let dx = s.v1[x + 3] - s.v1[x + 2];
    let dy = s.dv1[x + 2] + s.dv1[x + 3];
    (dx, dy)
}

/// Level-2 numerators at image column `x`: 2×4 box differences over rows `y-1 ..= y+2`
/// and columns `x-1 ..= x+2`.
#[inline(always)]
fn level2(s: &FineRows, x: usize) -> (i32, i32) {
    let dx = (s.v2[x + 3] + s.v2[x + 4]) - (s.v2[x + 1] + s.v2[x + 2]);
    let dy = (s.dv2[x + 1] + s.dv2[x + 2]) + (s.dv2[x + 3] + s.dv2[x + 4]);
    (dx, dy)
}

/// `dx² + dy²` as `f32` (exact: below 2²⁴ for these levels).
#[inline(always)]
fn squared((dx, dy): (i32, i32)) -> f32 {
    (dx * dx + dy * dy) as f32
}

dispatch_avx2! {
    /// Levels 1 and 2.
    fn kernel_12(s: &FineRows, strength: &mut [f32], gx: &mut [f32], gy: &mut [f32]) {
        let w = strength.len();
        let (gx, gy) = (&mut gx[..w], &mut gy[..w]);
        for x in 0..w {
            let (a, b) = (level1(s, x), level2(s, x));
            strength[x] = 0.25 * (squared(a) * squared(b)).sqrt().sqrt();
            gx[x] = (4 * a.0 + b.0) as f32 * 0.0625;
            gy[x] = (4 * a.1 + b.1) as f32 * 0.0625;
        }
    }
}

dispatch_avx2! {
    /// Level 1 alone.
    fn kernel_1(s: &FineRows, strength: &mut [f32], gx: &mut [f32], gy: &mut [f32]) {
        let w = strength.len();
        let (gx, gy) = (&mut gx[..w], &mut gy[..w]);
        for x in 0..w {
            let a = level1(s, x);
            strength[x] = 0.5 * squared(a).sqrt();
            gx[x] = a.0 as f32 * 0.5;
            gy[x] = a.1 as f32 * 0.5;
        }
    }
}

dispatch_avx2! {
    /// Level 2 alone.
    fn kernel_2(s: &FineRows, strength: &mut [f32], gx: &mut [f32], gy: &mut [f32]) {
        let w = strength.len();
        let (gx, gy) = (&mut gx[..w], &mut gy[..w]);
        for x in 0..w {
            let b = level2(s, x);
            strength[x] = 0.125 * squared(b).sqrt();
            gx[x] = b.0 as f32 * 0.125;
            gy[x] = b.1 as f32 * 0.125;
        }
    }
}
