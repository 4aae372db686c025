//! Sobel 3×3 gradients (`[-1 0 1; -2 0 2; -1 0 1]` and its transpose) and their magnitude.
//!
//! Computed separably on row slices in `i16`: a vertical `[1 2 1]` smoothing and a vertical
//! difference per row, then a horizontal difference and a horizontal `[1 2 1]` smoothing. The
//! same engine with centre weight 1 gives Prewitt ([`crate::edges::prewitt`]).
//!
//! Border: replicate (a pixel outside the image takes the value of the nearest one inside),
//! as OpenCV's `BORDER_REPLICATE` and imageproc's `filter_clamped`; the integer components
//! equal `imageproc::gradients::{horizontal_sobel, vertical_sobel}` exactly.

use crate::edges::{EdgeMap, IntGradients, Norm};
use crate::plane::Plane;

/// Settings of the Sobel and Prewitt detectors.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GradientOptions {
    /// How the two components combine into the strength (default L2).
    pub norm: Norm,
}

/// Reusable row buffers for the 3×3 gradient engine (so that per-frame calls allocate nothing
/// once warmed up).
#[derive(Clone, Debug, Default)]
pub struct GradientScratch {
    smooth: Vec<i16>,
    diff: Vec<i16>,
    gx: Vec<i16>,
    gy: Vec<i16>,
}

/// The integer Sobel components of `input`.
///
/// ```
/// use wavegate::edges::sobel::sobel_gradients;
/// use wavegate::Plane;
/// // A step from 0 to 10 between columns 1 and 2.
/// let img = Plane::from_fn(4, 3, |x, _| if x >= 2 { 10u8 } else { 0 });
/// let g = sobel_gradients(&img);
/// assert_eq!(g.gx.row(1), &[0, 40, 40, 0]);
/// assert!(g.gy.data().iter().all(|&v| v == 0));
/// ```
pub fn sobel_gradients(input: &Plane<u8>) -> IntGradients {
    let mut out = IntGradients::new(0, 0);
    sobel_gradients_into(input, &mut GradientScratch::default(), &mut out);
    out
}

/// [`sobel_gradients`] writing into `out` (resized to the input's size, allocation reused).
pub fn sobel_gradients_into(
    input: &Plane<u8>,
    scratch: &mut GradientScratch,
    out: &mut IntGradients,
) {
    gradients3_into::<2>(input, scratch, out);
}

/// Sobel gradient components and strength as an [`EdgeMap`].
pub fn sobel(input: &Plane<u8>, options: &GradientOptions) -> EdgeMap {
    let mut out = EdgeMap::new(0, 0);
    sobel_into(input, options, &mut GradientScratch::default(), &mut out);
    out
}

/// [`sobel`] writing into `out` (resized to the input's size, allocations reused).
pub fn sobel_into(
    input: &Plane<u8>,
    options: &GradientOptions,
    scratch: &mut GradientScratch,
    out: &mut EdgeMap,
) {
    edge_map3_into::<2>(input, options.norm, scratch, out);
}

/// Row above, row, row below with replicated borders.
#[inline]
fn rows3(input: &Plane<u8>, y: usize) -> (&[u8], &[u8], &[u8]) {
    let h = input.height();
    let above = input.row(y.saturating_sub(1));
    let below = input.row((y + 1).min(h - 1));
    (above, input.row(y), below)
}

/// One output row of the 3×3 engine with centre weight `C` (2 Sobel, 1 Prewitt).
///
/// `smooth` and `diff` have `w + 2` entries (one replicated sample either side); `gx`, `gy`
/// have `w` entries.
#[inline(always)]
fn gradient_row<const C: i16>(
    above: &[u8],
    cur: &[u8],
    below: &[u8],
    smooth: &mut [i16],
    diff: &mut [i16],
    gx: &mut [i16],
    gy: &mut [i16],
) {
    let w = cur.len();
    // Vertical passes: [1 C 1] smoothing for gx, [-1 0 1] difference for gy.
    for (((s, &a), &b), &c) in smooth[1..=w].iter_mut().zip(above).zip(cur).zip(below) {
        *s = i16::from(a) + C * i16::from(b) + i16::from(c);
    }
    for ((d, &a), &c) in diff[1..=w].iter_mut().zip(above).zip(below) {
        *d = i16::from(c) - i16::from(a);
    }
    smooth[0] = smooth[1];
    smooth[w + 1] = smooth[w];
    diff[0] = diff[1];
    diff[w + 1] = diff[w];
    // Horizontal passes: [-1 0 1] difference of the smoothing, [1 C 1] smoothing of the
    // difference.
    for ((g, &l), &r) in gx.iter_mut().zip(&smooth[..w]).zip(&smooth[2..]) {
        *g = r - l;
    }
    for (((g, &l), &m), &r) in gy
        .iter_mut()
        .zip(&diff[..w])
        .zip(&diff[1..=w])
        .zip(&diff[2..])
    {
        *g = l + C * m + r;
    }
}

/// Sizes `scratch` for rows `w` wide.
pub(crate) fn size_scratch(scratch: &mut GradientScratch, w: usize) {
    scratch.smooth.resize(w + 2, 0);
    scratch.diff.resize(w + 2, 0);
    scratch.gx.resize(w, 0);
    scratch.gy.resize(w, 0);
}

/// The 3×3 separable gradient engine into integer planes (centre weight `C`).
pub(crate) fn gradients3_into<const C: i16>(
    input: &Plane<u8>,
    scratch: &mut GradientScratch,
    out: &mut IntGradients,
) {
    let (w, h) = input.dims();
    crate::edges::fit(&mut out.gx, w, h, 0);
    crate::edges::fit(&mut out.gy, w, h, 0);
    if w == 0 || h == 0 {
        return;
    }
    size_scratch(scratch, w);
    for y in 0..h {
        let (above, cur, below) = rows3(input, y);
        gradient_row::<C>(
            above,
            cur,
            below,
            &mut scratch.smooth,
            &mut scratch.diff,
            out.gx.row_mut(y),
            out.gy.row_mut(y),
        );
    }
}

/// The 3×3 separable gradient engine straight into an `f32` [`EdgeMap`] (centre weight `C`).
pub(crate) fn edge_map3_into<const C: i16>(
    input: &Plane<u8>,
    norm: Norm,
    scratch: &mut GradientScratch,
    out: &mut EdgeMap,
) {
    let (w, h) = input.dims();
    crate::edges::fit(&mut out.gx, w, h, 0.0);
    crate::edges::fit(&mut out.gy, w, h, 0.0);
    crate::edges::fit(&mut out.strength, w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    size_scratch(scratch, w);
    for y in 0..h {
        map_row3::<C>(
            input,
            y,
            norm,
            scratch,
            out.strength.row_mut(y),
            out.gx.row_mut(y),
            out.gy.row_mut(y),
        );
    }
}

/// Row `y` of [`edge_map3_into`] (centre weight `C`) into row slices, for detectors that
/// stream rows ([`crate::edges::nms::stream_sectors`]). `scratch` must be sized for the
/// input's width ([`size_scratch`]).
#[inline(always)]
pub(crate) fn map_row3<const C: i16>(
    input: &Plane<u8>,
    y: usize,
    norm: Norm,
    scratch: &mut GradientScratch,
    strength: &mut [f32],
    gx_out: &mut [f32],
    gy_out: &mut [f32],
) {
    let (above, cur, below) = rows3(input, y);
    let GradientScratch {
        smooth,
        diff,
        gx,
        gy,
    } = scratch;
    gradient_row::<C>(above, cur, below, smooth, diff, gx, gy);
    components_to_f32(gx, gy, norm, strength, gx_out, gy_out);
}

/// Writes one row of integer components into `f32` rows, with the strength.
#[inline(always)]
fn components_to_f32(
    gx: &[i16],
    gy: &[i16],
    norm: Norm,
    strength: &mut [f32],
    gx_out: &mut [f32],
    gy_out: &mut [f32],
) {
    for (o, &g) in gx_out.iter_mut().zip(gx) {
        *o = f32::from(g);
    }
    for (o, &g) in gy_out.iter_mut().zip(gy) {
        *o = f32::from(g);
    }
    match norm {
        Norm::L1 => {
            for ((o, &a), &b) in strength.iter_mut().zip(gx).zip(gy) {
                *o = f32::from(a.unsigned_abs() + b.unsigned_abs());
            }
        }
        Norm::L2 => {
            for ((o, &a), &b) in strength.iter_mut().zip(gx).zip(gy) {
                let (a, b) = (i32::from(a), i32::from(b));
                // Exact in i32 and in f32 (< 2^24 for 3×3 kernels on 8 bits), so the square
                // root is the correctly rounded Euclidean length.
                *o = ((a * a + b * b) as f32).sqrt();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slow obvious reference: the 3×3 correlation with clamped coordinates.
    fn correlate(input: &Plane<u8>, k: [[i32; 3]; 3]) -> Plane<i16> {
        let (w, h) = input.dims();
        Plane::from_fn(w, h, |x, y| {
            let mut acc = 0;
            for (dy, row) in k.iter().enumerate() {
                for (dx, &kv) in row.iter().enumerate() {
                    let xx = (x + dx).saturating_sub(1).min(w - 1);
                    let yy = (y + dy).saturating_sub(1).min(h - 1);
                    acc += kv * i32::from(input.get(xx, yy));
                }
            }
            acc as i16
        })
    }

    #[test]
    fn matches_direct_correlation() {
        let mut state = 77u32;
        for (w, h) in [(1, 1), (1, 5), (6, 1), (2, 2), (9, 7), (33, 4)] {
            let img = Plane::from_fn(w, h, |_, _| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 24) as u8
            });
            let g = sobel_gradients(&img);
            assert_eq!(g.gx, correlate(&img, [[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]]));
            assert_eq!(g.gy, correlate(&img, [[-1, -2, -1], [0, 0, 0], [1, 2, 1]]));
            let map = sobel(&img, &GradientOptions::default());
            for i in 0..w * h {
                let (a, b) = (f32::from(g.gx.data()[i]), f32::from(g.gy.data()[i]));
                assert_eq!(map.gx.data()[i], a);
                assert_eq!(map.strength.data()[i], a.hypot(b));
            }
            let l1 = sobel(&img, &GradientOptions { norm: Norm::L1 });
            assert_eq!(
                l1.strength.data()[0],
                map.gx.data()[0].abs() + map.gy.data()[0].abs()
            );
        }
    }

    #[test]
    fn extreme_values_do_not_overflow() {
        let img = Plane::from_fn(4, 4, |x, y| if (x + y) % 2 == 0 { 255 } else { 0 });
        let g = sobel_gradients(&img);
        assert_eq!(g.gx, correlate(&img, [[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]]));
        let step = Plane::from_fn(3, 3, |_, y| if y == 2 { 255 } else { 0 });
        assert_eq!(sobel_gradients(&step).gy.get(1, 1), 1020);
    }

    #[test]
    fn empty_input_gives_empty_output() {
        let map = sobel(&Plane::new(0, 3), &GradientOptions::default());
        assert_eq!(map.strength.dims(), (0, 3));
    }
}
