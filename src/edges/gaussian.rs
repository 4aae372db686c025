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
    lines: LineBuffers,
    horizontal_u8: Plane<u8>,
    horizontal_f32: Plane<f32>,
}

impl Default for BlurScratch {
    fn default() -> Self {
        BlurScratch {
            lines: LineBuffers::default(),
            horizontal_u8: Plane::new(0, 0),
            horizontal_f32: Plane::new(0, 0),
        }
    }
}

/// One padded input row and one accumulator row.
#[derive(Clone, Debug, Default)]
struct LineBuffers {
    padded: Vec<f32>,
    acc: Vec<f32>,
}

/// imageproc's `Clamp<f32> for u8`: 0 at or below 0 (and for NaN), 255 at or above 255,
/// truncation between; written so that it vectorises (clamp, then an `i32` conversion).
#[inline(always)]
fn to_u8(a: f32) -> u8 {
    // Not `clamp`: it keeps NaN, which must map to 0 here; `max` drops it.
    #[allow(clippy::manual_clamp)]
    let clamped = a.max(0.0).min(255.0);
    // SAFETY: `clamped` is finite and in [0, 255] (max drops NaN, the clamp bounds it), so
    // it is representable as an i32 after truncation, the only requirement; the result is
    // that of `as i32`. Unlike the saturating `as`, this converts a vector at once
    // (vcvttps2dq) instead of lane by lane: Canny at 640x480 went from 2.3 to 1.6 ms (thread CPU time).
    let truncated: i32 = unsafe { clamped.to_int_unchecked() };
    truncated as u8
}

/// Which machine code runs the blur passes. Both give bit-identical results (the same `f32`
/// operations in the same order; no fused multiply-add).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CodePath {
    /// AVX2 when the CPU has it (checked at run time), else portable.
    #[default]
    Auto,
    /// Portable code for the build target only (for comparisons and benchmarks).
    Portable,
}

/// `out[x] = store(Σ_i src(i)[x] · taps[i])`, summed in tap order from 0.0 as imageproc does,
/// with the tap count `N` known at compile time so that the sum stays in registers and the
/// loop over `x` vectorises.
#[inline(always)]
fn combine_fixed<'a, T: Copy + 'a, U, const N: usize>(
    src: impl Fn(usize) -> &'a [T],
    taps: &[f32],
    out: &mut [U],
    store: impl Fn(f32) -> U,
) where
    f32: From<T>,
{
    const LANES: usize = 8;
    let w = out.len();
    let rows: [&[T]; N] = std::array::from_fn(|i| &src(i)[..w]);
    let k: [f32; N] = std::array::from_fn(|i| taps[i]);
    // Blocks of eight outputs whose sums live in one register: the loop over the lanes is
    // what the compiler turns into one vector operation per tap.
    let blocks = w / LANES;
    for b in 0..blocks {
        let x0 = b * LANES;
        let mut acc = [0.0f32; LANES];
        for i in 0..N {
            let r: &[T; LANES] = rows[i][x0..x0 + LANES]
                .try_into()
                .expect("a slice of LANES samples"); // cannot fail: the range has LANES items
            for (a, &p) in acc.iter_mut().zip(r) {
                *a += f32::from(p) * k[i];
            }
        }
        for (o, &a) in out[x0..x0 + LANES].iter_mut().zip(&acc) {
            *o = store(a);
        }
    }
    for x in blocks * LANES..w {
        let mut acc = 0.0f32;
        for i in 0..N {
            acc += f32::from(rows[i][x]) * k[i];
        }
        out[x] = store(acc);
    }
}

/// [`combine_fixed`] for any tap count: the common ones unrolled, others through `acc`.
#[inline(always)]
fn combine<'a, T: Copy + 'a, U>(
    src: impl Fn(usize) -> &'a [T],
    taps: &[f32],
    acc: &mut Vec<f32>,
    out: &mut [U],
    store: impl Fn(f32) -> U,
) where
    f32: From<T>,
{
    match taps.len() {
        3 => combine_fixed::<T, U, 3>(src, taps, out, store),
        5 => combine_fixed::<T, U, 5>(src, taps, out, store),
        7 => combine_fixed::<T, U, 7>(src, taps, out, store),
        9 => combine_fixed::<T, U, 9>(src, taps, out, store),
        11 => combine_fixed::<T, U, 11>(src, taps, out, store),
        13 => combine_fixed::<T, U, 13>(src, taps, out, store),
        _ => {
            acc.clear();
            acc.resize(out.len(), 0.0);
            for (i, &k) in taps.iter().enumerate() {
                for (a, &p) in acc.iter_mut().zip(src(i)) {
                    *a += f32::from(p) * k;
                }
            }
            for (o, &a) in out.iter_mut().zip(acc.iter()) {
                *o = store(a);
            }
        }
    }
}

/// Both passes of a blur from `input` to `out` through the intermediate plane `mid`
/// (all `w × h`, `w, h > 0`): horizontal with replicated ends via `padded`, then vertical with
/// replicated rows.
#[inline(always)]
fn blur_passes<M: Copy, O>(
    input: &Plane<u8>,
    taps: &[f32],
    lines: &mut LineBuffers,
    mid: &mut Plane<M>,
    out: &mut Plane<O>,
    to_mid: impl Fn(f32) -> M + Copy,
    to_out: impl Fn(f32) -> O + Copy,
) where
    f32: From<M>,
    O: Copy,
{
    let (w, h) = input.dims();
    let r = taps.len() / 2;
    let LineBuffers { padded, acc } = lines;
    for y in 0..h {
        let row = input.row(y);
        padded.clear();
        let widen = <f32 as From<u8>>::from;
        padded.extend(std::iter::repeat_n(widen(row[0]), r));
        padded.extend(row.iter().map(|&v| widen(v)));
        padded.extend(std::iter::repeat_n(widen(row[w - 1]), r));
        let p: &[f32] = padded;
        combine::<f32, M>(|i| &p[i..i + w], taps, acc, mid.row_mut(y), to_mid);
    }
    let mid: &Plane<M> = mid;
    for y in 0..h {
        let src = |i: usize| mid.row((y + i).saturating_sub(r).min(h - 1));
        combine::<M, O>(src, taps, acc, out.row_mut(y), to_out);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn blur_u8_avx2(input: &Plane<u8>, taps: &[f32], scratch: &mut BlurScratch, out: &mut Plane<u8>) {
    let BlurScratch {
        lines,
        horizontal_u8,
        ..
    } = scratch;
    blur_passes(input, taps, lines, horizontal_u8, out, to_u8, to_u8);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn blur_f32_avx2(input: &Plane<u8>, taps: &[f32], scratch: &mut BlurScratch, out: &mut Plane<f32>) {
    let BlurScratch {
        lines,
        horizontal_f32,
        ..
    } = scratch;
    blur_passes(input, taps, lines, horizontal_f32, out, |v| v, |v| v);
}

/// Whether to take the AVX2 code.
fn use_avx2(path: CodePath) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        path == CodePath::Auto && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = path;
        false
    }
}

/// Blurs `input` into `out` (resized), truncating to `u8` after each pass as imageproc does.
pub fn blur_u8_into(
    input: &Plane<u8>,
    kernel: &GaussianKernel,
    scratch: &mut BlurScratch,
    out: &mut Plane<u8>,
) {
    blur_u8_with(input, kernel, CodePath::Auto, scratch, out);
}

/// [`blur_u8_into`] on a chosen [`CodePath`].
pub fn blur_u8_with(
    input: &Plane<u8>,
    kernel: &GaussianKernel,
    path: CodePath,
    scratch: &mut BlurScratch,
    out: &mut Plane<u8>,
) {
    let (w, h) = input.dims();
    crate::edges::fit(out, w, h, 0);
    crate::edges::fit(&mut scratch.horizontal_u8, w, h, 0);
    if w == 0 || h == 0 {
        return;
    }
    let taps = kernel.taps();
    if use_avx2(path) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: use_avx2 checked at run time that this CPU has AVX2. Measured gain: see
        // the classical timing test (portable vs auto blur lines).
        unsafe {
            blur_u8_avx2(input, taps, scratch, out)
        };
        return;
    }
    let BlurScratch {
        lines,
        horizontal_u8,
        ..
    } = scratch;
    blur_passes(input, taps, lines, horizontal_u8, out, to_u8, to_u8);
}

/// Blurs `input` into `out` (resized) keeping `f32` precision.
pub fn blur_f32_into(
    input: &Plane<u8>,
    kernel: &GaussianKernel,
    scratch: &mut BlurScratch,
    out: &mut Plane<f32>,
) {
    blur_f32_with(input, kernel, CodePath::Auto, scratch, out);
}

/// [`blur_f32_into`] on a chosen [`CodePath`].
pub fn blur_f32_with(
    input: &Plane<u8>,
    kernel: &GaussianKernel,
    path: CodePath,
    scratch: &mut BlurScratch,
    out: &mut Plane<f32>,
) {
    let (w, h) = input.dims();
    crate::edges::fit(out, w, h, 0.0);
    crate::edges::fit(&mut scratch.horizontal_f32, w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    let taps = kernel.taps();
    if use_avx2(path) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: use_avx2 checked at run time that this CPU has AVX2.
        unsafe {
            blur_f32_avx2(input, taps, scratch, out)
        };
        return;
    }
    let BlurScratch {
        lines,
        horizontal_f32,
        ..
    } = scratch;
    blur_passes(input, taps, lines, horizontal_f32, out, |v| v, |v| v);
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
    fn avx2_and_portable_paths_are_bit_identical() {
        let mut state = 21u32;
        let img = Plane::from_fn(67, 23, |_, _| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 24) as u8
        });
        for sigma in [0.5, 1.4, 2.0, 3.5] {
            let k = GaussianKernel::new(sigma, Reach::ThreeSigma).unwrap();
            let mut scratch = BlurScratch::default();
            let (mut a, mut b) = (Plane::new(0, 0), Plane::new(0, 0));
            blur_u8_with(&img, &k, CodePath::Auto, &mut scratch, &mut a);
            blur_u8_with(&img, &k, CodePath::Portable, &mut scratch, &mut b);
            assert_eq!(a, b);
            let (mut a, mut b) = (Plane::new(0, 0), Plane::new(0, 0));
            blur_f32_with(&img, &k, CodePath::Auto, &mut scratch, &mut a);
            blur_f32_with(&img, &k, CodePath::Portable, &mut scratch, &mut b);
            assert_eq!(a, b);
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
