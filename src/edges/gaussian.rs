//! Separable Gaussian smoothing of an 8-bit plane, to `u8` (as imageproc's
//! `gaussian_blur_f32` on a `GrayImage`, for Canny) or to `f32` (for the Laplacian of Gaussian).
//!
//! The kernel is imageproc's: samples of the normal density at integer offsets `-r..=r`,
//! normalised to sum 1. Each pass is a correlation accumulated in `f32` in kernel order, with
//! replicated borders, on row slices; the `u8` variant truncates after each pass (imageproc's
//! `Clamp`), so both variants equal imageproc bit for bit when given its radius `ceil(2σ)`.

use crate::error::{Error, Result};
use crate::plane::Plane;

/// Largest accepted standard deviation, in pixels.
pub const MAX_SIGMA: f32 = 64.0;

/// How far the sampled Gaussian reaches, in standard deviations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reach {
    /// Radius `ceil(2σ)`, as imageproc (keeps 95 % of the mass before normalising).
    #[default]
    TwoSigma,
    /// Radius `ceil(3σ)` (keeps 99.7 %; better for second derivatives).
    ThreeSigma,
}

/// A normalised, symmetric 1-D Gaussian kernel, built once and applied to many frames.
#[derive(Clone, Debug, PartialEq)]
pub struct GaussianKernel {
    taps: Vec<f32>,
}

impl GaussianKernel {
    /// The kernel of standard deviation `sigma`; fails unless `0 < sigma <= MAX_SIGMA`.
    pub fn new(sigma: f32, reach: Reach) -> Result<Self> {
        if !(sigma > 0.0 && sigma <= MAX_SIGMA) {
            return Err(Error::Parameter {
                name: "sigma",
                value: sigma.to_string(),
                expected: "a number of pixels in (0, 64]",
            });
        }
        let factor = match reach {
            Reach::TwoSigma => 2.0,
            Reach::ThreeSigma => 3.0,
        };
        let radius = (factor * sigma).ceil() as usize;
        // imageproc's gaussian_pdf, term for term, so that the taps are bit-identical.
        let pdf = |x: f32| {
            (sigma * (2.0 * std::f32::consts::PI).sqrt()).recip()
                * (-x.powi(2) / (2.0 * sigma.powi(2))).exp()
        };
        let mut taps = vec![0.0; 2 * radius + 1];
        for i in 0..=radius {
            let v = pdf(i as f32);
            taps[radius + i] = v;
            taps[radius - i] = v;
        }
        let sum: f32 = taps.iter().sum();
        taps.iter_mut().for_each(|t| *t /= sum);
        Ok(GaussianKernel { taps })
    }

    /// The taps, `2 r + 1` of them, centre in the middle.
    pub fn taps(&self) -> &[f32] {
        &self.taps
    }

    /// The radius `r`.
    pub fn radius(&self) -> usize {
        self.taps.len() / 2
    }
}

/// Reusable buffers for the blurs.
#[derive(Clone, Debug)]
pub struct BlurScratch {
    padded: Vec<f32>,
    acc: Vec<f32>,
    horizontal_u8: Plane<u8>,
    horizontal_f32: Plane<f32>,
}

impl Default for BlurScratch {
    fn default() -> Self {
        BlurScratch {
            padded: Vec::new(),
            acc: Vec::new(),
            horizontal_u8: Plane::new(0, 0),
            horizontal_f32: Plane::new(0, 0),
        }
    }
}

/// imageproc's `Clamp<f32> for u8`: 0 at or below 0 (and for NaN), 255 at or above 255,
/// truncation between; written so that it vectorises (clamp, then an `i32` conversion).
#[inline(always)]
fn to_u8(a: f32) -> u8 {
    // Not `clamp`: it keeps NaN, which must map to 0 here; `max` drops it.
    #[allow(clippy::manual_clamp)]
    let clamped = a.max(0.0).min(255.0);
    clamped as i32 as u8
}

/// One horizontal pass: `out[x] = Σ_i taps[i] · row[clamp(x + i − r)]`, accumulated in order.
#[inline(always)]
fn horizontal_row<T: Copy>(row: &[T], taps: &[f32], padded: &mut Vec<f32>, out: &mut [f32])
where
    f32: From<T>,
{
    let w = row.len();
    let r = taps.len() / 2;
    padded.clear();
    let (first, last) = (f32::from(row[0]), f32::from(row[w - 1]));
    padded.extend(std::iter::repeat_n(first, r));
    padded.extend(row.iter().map(|&v| f32::from(v)));
    padded.extend(std::iter::repeat_n(last, r));
    out.fill(0.0);
    for (i, &k) in taps.iter().enumerate() {
        for (o, &p) in out.iter_mut().zip(&padded[i..i + w]) {
            *o += p * k;
        }
    }
}

/// One vertical pass for output row `y`, from the rows of `src`, into `acc`.
#[inline(always)]
fn vertical_row<T: Copy>(src: &Plane<T>, y: usize, taps: &[f32], acc: &mut [f32])
where
    f32: From<T>,
{
    let h = src.height();
    let r = taps.len() / 2;
    acc.fill(0.0);
    for (i, &k) in taps.iter().enumerate() {
        let yy = (y + i).saturating_sub(r).min(h - 1);
        for (a, &p) in acc.iter_mut().zip(src.row(yy)) {
            *a += f32::from(p) * k;
        }
    }
}

/// Blurs `input` into `out` (resized), truncating to `u8` after each pass as imageproc does.
pub fn blur_u8_into(
    input: &Plane<u8>,
    kernel: &GaussianKernel,
    scratch: &mut BlurScratch,
    out: &mut Plane<u8>,
) {
    let (w, h) = input.dims();
    out.reshape(w, h, 0);
    if w == 0 || h == 0 {
        return;
    }
    let taps = kernel.taps();
    let BlurScratch {
        padded,
        acc,
        horizontal_u8,
        ..
    } = scratch;
    acc.resize(w, 0.0);
    horizontal_u8.reshape(w, h, 0);
    for y in 0..h {
        horizontal_row(input.row(y), taps, padded, acc);
        for (o, &a) in horizontal_u8.row_mut(y).iter_mut().zip(acc.iter()) {
            *o = to_u8(a);
        }
    }
    for y in 0..h {
        vertical_row(horizontal_u8, y, taps, acc);
        for (o, &a) in out.row_mut(y).iter_mut().zip(acc.iter()) {
            *o = to_u8(a);
        }
    }
}

/// Blurs `input` into `out` (resized) keeping `f32` precision.
pub fn blur_f32_into(
    input: &Plane<u8>,
    kernel: &GaussianKernel,
    scratch: &mut BlurScratch,
    out: &mut Plane<f32>,
) {
    let (w, h) = input.dims();
    out.reshape(w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    let taps = kernel.taps();
    let BlurScratch {
        padded,
        horizontal_f32,
        ..
    } = scratch;
    horizontal_f32.reshape(w, h, 0.0);
    for y in 0..h {
        horizontal_row(input.row(y), taps, padded, horizontal_f32.row_mut(y));
    }
    for y in 0..h {
        vertical_row(horizontal_f32, y, taps, out.row_mut(y));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slow obvious reference: 2-D correlation with the outer product, clamped coordinates.
    fn blur_reference(input: &Plane<u8>, k: &GaussianKernel) -> Plane<f32> {
        let (w, h) = input.dims();
        let r = k.radius() as isize;
        Plane::from_fn(w, h, |x, y| {
            let mut acc = 0.0f64;
            for j in -r..=r {
                for i in -r..=r {
                    let xx = (x as isize + i).clamp(0, w as isize - 1) as usize;
                    let yy = (y as isize + j).clamp(0, h as isize - 1) as usize;
                    let kk = k.taps()[(i + r) as usize] as f64 * k.taps()[(j + r) as usize] as f64;
                    acc += kk * f64::from(input.get(xx, yy));
                }
            }
            acc as f32
        })
    }

    #[test]
    fn kernel_is_normalised_and_symmetric() {
        let k = GaussianKernel::new(1.4, Reach::TwoSigma).unwrap();
        assert_eq!(k.radius(), 3);
        let sum: f32 = k.taps().iter().sum();
        assert!((sum - 1.0).abs() < 1e-6);
        assert_eq!(k.taps()[0], k.taps()[6]);
        assert_eq!(
            GaussianKernel::new(1.0, Reach::ThreeSigma)
                .unwrap()
                .radius(),
            3
        );
    }

    #[test]
    fn bad_sigma_is_an_error() {
        for s in [0.0, -1.0, f32::NAN, f32::INFINITY, 65.0] {
            assert!(GaussianKernel::new(s, Reach::TwoSigma).is_err(), "{s}");
        }
    }

    #[test]
    fn f32_blur_matches_2d_reference() {
        let mut state = 3u32;
        for (w, h, sigma) in [(1, 1, 1.0), (3, 9, 2.0), (20, 14, 1.4), (8, 2, 0.6)] {
            let img = Plane::from_fn(w, h, |_, _| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 24) as u8
            });
            let k = GaussianKernel::new(sigma, Reach::ThreeSigma).unwrap();
            let mut out = Plane::new(0, 0);
            blur_f32_into(&img, &k, &mut BlurScratch::default(), &mut out);
            let reference = blur_reference(&img, &k);
            for (a, b) in out.data().iter().zip(reference.data()) {
                assert!((a - b).abs() < 1e-3, "{a} vs {b}");
            }
            let mut quantised = Plane::new(0, 0);
            blur_u8_into(&img, &k, &mut BlurScratch::default(), &mut quantised);
            // Two truncations lose less than 1 + (1 × kernel sum) grey levels.
            for (&a, &b) in quantised.data().iter().zip(reference.data()) {
                let d = b - f32::from(a);
                assert!((-1e-3..2.001).contains(&d), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn constant_image_stays_constant() {
        let img = Plane::filled(9, 5, 200u8);
        let k = GaussianKernel::new(2.0, Reach::ThreeSigma).unwrap();
        let mut out = Plane::new(0, 0);
        blur_f32_into(&img, &k, &mut BlurScratch::default(), &mut out);
        assert!(out.data().iter().all(|&v| (v - 200.0).abs() < 1e-3));
    }
}
