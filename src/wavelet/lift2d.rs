//! One level of the separable 2-D lifting transform (rows, then columns) and its inverse,
//! with a fused two-rows-at-a-time fast path for Haar and the lazy wavelet.
//!
//! The band names follow PyWavelets' `dwt2`: `horizontal` (cH) is high-pass down the
//! columns and low-pass along the rows, so it responds to horizontal edges; `vertical` (cV)
//! is high-pass along the rows, responding to vertical edges; `diagonal` (cD) is high-pass
//! both ways.

use super::lifting::{Work, forward_lanes, inverse_lanes};
use super::{Boundary, Wavelet, coeff_len};
use crate::error::{Error, Result};
use crate::plane::Plane;

/// One level of a 2-D decomposition: the four sub-bands and the input size.
#[derive(Clone, Debug)]
pub struct Level2d<T = f32> {
    /// Low-pass both ways (PyWavelets cA).
    pub approx: Plane<T>,
    /// High-pass down the columns, low-pass along the rows (cH): horizontal edges.
    pub horizontal: Plane<T>,
    /// High-pass along the rows, low-pass down the columns (cV): vertical edges.
    pub vertical: Plane<T>,
    /// High-pass both ways (cD).
    pub diagonal: Plane<T>,
    /// Width of the transformed plane.
    pub input_width: usize,
    /// Height of the transformed plane.
    pub input_height: usize,
    pub(crate) scratch: Scratch<T>,
}

impl<T: PartialEq> PartialEq for Level2d<T> {
    /// Compares the bands and the input size (not the scratch buffers).
    fn eq(&self, other: &Self) -> bool {
        self.approx == other.approx
            && self.horizontal == other.horizontal
            && self.vertical == other.vertical
            && self.diagonal == other.diagonal
            && self.input_width == other.input_width
            && self.input_height == other.input_height
    }
}

impl<T: Copy + Default> Default for Level2d<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy + Default> Level2d<T> {
    /// An empty level, for [`lwt2_into`] to fill (buffers grow on first use, then are reused).
    pub fn new() -> Self {
        Level2d {
            approx: Plane::new(0, 0),
            horizontal: Plane::new(0, 0),
            vertical: Plane::new(0, 0),
            diagonal: Plane::new(0, 0),
            input_width: 0,
            input_height: 0,
            scratch: Scratch::default(),
        }
    }

    /// The four bands in PyWavelets order (cA, cH, cV, cD).
    pub fn bands(&self) -> [&Plane<T>; 4] {
        [
            &self.approx,
            &self.horizontal,
            &self.vertical,
            &self.diagonal,
        ]
    }

    pub(crate) fn reshape_bands(&mut self, nx: usize, ny: usize, w: usize, h: usize) {
        for p in [
            &mut self.approx,
            &mut self.horizontal,
            &mut self.vertical,
            &mut self.diagonal,
        ] {
            if p.dims() != (nx, ny) {
                p.reshape(nx, ny, T::default());
            }
        }
        self.input_width = w;
        self.input_height = h;
    }
}

/// Row-pass buffers reused between calls.
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch<T> {
    pub low: Vec<T>,
    pub high: Vec<T>,
    pub work: Work<T>,
}

pub(crate) fn check_nonempty(what: &'static str, w: usize, h: usize) -> Result<()> {
    if w == 0 || h == 0 {
        return Err(Error::Shape {
            what,
            expected: "at least 1x1".into(),
            got: format!("{w}x{h}"),
        });
    }
    Ok(())
}

/// One level of the 2-D lifting transform; PyWavelets' `pywt.dwt2(x, w, mode)`.
///
/// ```
/// use wavegate::{Plane, wavelet::{Boundary, Wavelet, lwt2}};
/// let img = Plane::from_fn(8, 6, |x, y| (x * y) as f32);
/// let level = lwt2(&img, Wavelet::Cdf97, Boundary::Periodization)?;
/// assert_eq!(level.approx.dims(), (4, 3));
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn lwt2(input: &Plane<f32>, wavelet: Wavelet, boundary: Boundary) -> Result<Level2d> {
    let mut out = Level2d::new();
    lwt2_into(input, wavelet, boundary, &mut out)?;
    Ok(out)
}

/// [`lwt2`] into a caller-kept [`Level2d`], reusing its buffers.
pub fn lwt2_into(
    input: &Plane<f32>,
    wavelet: Wavelet,
    boundary: Boundary,
    out: &mut Level2d,
) -> Result<()> {
    let (w, h) = input.dims();
    check_nonempty("2-D lifting", w, h)?;
    let nx = coeff_len(w, wavelet, boundary);
    let ny = coeff_len(h, wavelet, boundary);
    out.reshape_bands(nx, ny, w, h);
    match wavelet {
        Wavelet::Haar => {
            super::haar2d::haar2_forward(input, out);
            return Ok(());
        }
        Wavelet::Lazy => {
            super::haar2d::lazy2_forward(input, out);
            return Ok(());
        }
        _ => {}
    }
    let sc = &mut out.scratch;
    let work = &mut sc.work;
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
            forward_lanes(wavelet, boundary, src, len, stride, work, low, high)
        },
    );
    Ok(())
}

/// The separable 2-D analysis shared by the lifting, filter-bank and integer transforms:
/// `lanes(src, len, stride, low, high)` splits `len` samples `stride` apart into low and
/// high halves; it runs over every row into `halves` (each `nx` wide), then down the
/// columns of both halves into `[approx, horizontal, vertical, diagonal]`.
pub(crate) fn separable_forward<T: Copy + Default>(
    input: &Plane<T>,
    nx: usize,
    halves: [&mut Vec<T>; 2],
    bands: [&mut [T]; 4],
    mut lanes: impl FnMut(&[T], usize, usize, &mut [T], &mut [T]),
) {
    let (w, h) = input.dims();
    let [low, high] = halves;
    low.resize(nx * h, T::default());
    high.resize(nx * h, T::default());
    for y in 0..h {
        let rows = y * nx..(y + 1) * nx;
        lanes(input.row(y), w, 1, &mut low[rows.clone()], &mut high[rows]);
    }
    let [approx, horizontal, vertical, diagonal] = bands;
    lanes(low, h, nx, approx, horizontal);
    lanes(high, h, nx, vertical, diagonal);
}

pub(crate) fn check_level2<T: Copy>(
    level: &Level2d<T>,
    wavelet: Wavelet,
    boundary: Boundary,
) -> Result<()> {
    let (w, h) = (level.input_width, level.input_height);
    check_nonempty("2-D inverse", w, h)?;
    let want = (
        coeff_len(w, wavelet, boundary),
        coeff_len(h, wavelet, boundary),
    );
    for (name, band) in [
        ("approximation band", &level.approx),
        ("horizontal band", &level.horizontal),
        ("vertical band", &level.vertical),
        ("diagonal band", &level.diagonal),
    ] {
        if band.dims() != want {
            return Err(Error::Shape {
                what: name,
                expected: format!(
                    "{}x{} for a {w}x{h} input ({wavelet}, {})",
                    want.0,
                    want.1,
                    boundary.name()
                ),
                got: format!("{}x{}", band.width(), band.height()),
            });
        }
    }
    Ok(())
}

/// Inverse of [`lwt2`]: rebuilds the `input_width × input_height` plane.
pub fn ilwt2(level: &Level2d, wavelet: Wavelet, boundary: Boundary) -> Result<Plane<f32>> {
    check_level2(level, wavelet, boundary)?;
    let (w, h) = (level.input_width, level.input_height);
    let mut out = Plane::new(w, h);
    match wavelet {
        Wavelet::Haar => {
            super::haar2d::haar2_inverse(level, &mut out);
            return Ok(out);
        }
        Wavelet::Lazy => {
            super::haar2d::lazy2_inverse(level, &mut out);
            return Ok(out);
        }
        _ => {}
    }
    let nx = level.approx.width();
    let mut low = vec![0.0; nx * h];
    let mut high = vec![0.0; nx * h];
    let mut work = Work::default();
    inverse_lanes(
        wavelet,
        boundary,
        level.approx.data(),
        level.horizontal.data(),
        h,
        nx,
        &mut work,
        &mut low,
    );
    inverse_lanes(
        wavelet,
        boundary,
        level.vertical.data(),
        level.diagonal.data(),
        h,
        nx,
        &mut work,
        &mut high,
    );
    for y in 0..h {
        inverse_lanes(
            wavelet,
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

/// The generic engine on Haar or lazy, bypassing the fast path (the fast path's reference).
#[cfg(test)]
pub(crate) fn lwt2_generic(input: &Plane<f32>, wavelet: Wavelet, boundary: Boundary) -> Level2d {
    let (w, h) = input.dims();
    let nx = coeff_len(w, wavelet, boundary);
    let ny = coeff_len(h, wavelet, boundary);
    let mut out = Level2d::new();
    out.reshape_bands(nx, ny, w, h);
    let mut work = Work::default();
    let mut low = vec![0.0; nx * h];
    let mut high = vec![0.0; nx * h];
    for y in 0..h {
        forward_lanes(
            wavelet,
            boundary,
            input.row(y),
            w,
            1,
            &mut work,
            &mut low[y * nx..(y + 1) * nx],
            &mut high[y * nx..(y + 1) * nx],
        );
    }
    forward_lanes(
        wavelet,
        boundary,
        &low,
        h,
        nx,
        &mut work,
        out.approx.data_mut(),
        out.horizontal.data_mut(),
    );
    forward_lanes(
        wavelet,
        boundary,
        &high,
        h,
        nx,
        &mut work,
        out.vertical.data_mut(),
        out.diagonal.data_mut(),
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_plane(w: usize, h: usize) -> Plane<f32> {
        Plane::from_fn(w, h, |x, y| ((x * 31 + y * 17 + x * y * 7) % 97) as f32)
    }

    #[test]
    fn fast_paths_equal_generic_engine() {
        for (w, h) in [(1, 1), (2, 3), (5, 4), (7, 9), (16, 8)] {
            let img = test_plane(w, h);
            for wl in [Wavelet::Haar, Wavelet::Lazy] {
                for b in [Boundary::Symmetric, Boundary::Periodization] {
                    let fast = lwt2(&img, wl, b).unwrap();
                    let slow = lwt2_generic(&img, wl, b);
                    for (f, s) in fast.bands().iter().zip(slow.bands()) {
                        assert_eq!(f.dims(), s.dims());
                        for (a, c) in f.data().iter().zip(s.data()) {
                            assert!((a - c).abs() <= 1e-4 * (1.0 + c.abs()), "{wl} {w}x{h}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn round_trip_every_wavelet_odd_sizes() {
        for (w, h) in [(1, 1), (1, 5), (6, 1), (7, 9), (10, 4)] {
            let img = test_plane(w, h);
            for wl in Wavelet::ALL {
                for b in [Boundary::Symmetric, Boundary::Periodization] {
                    let level = lwt2(&img, wl, b).unwrap();
                    let back = ilwt2(&level, wl, b).unwrap();
                    for (a, c) in img.data().iter().zip(back.data()) {
                        assert!((a - c).abs() < 1e-3, "{wl} {b:?} {w}x{h}");
                    }
                }
            }
        }
    }

    #[test]
    fn rejects_empty_and_mismatched() {
        assert!(lwt2(&Plane::new(0, 3), Wavelet::Haar, Boundary::Symmetric).is_err());
        let mut level = lwt2(&test_plane(8, 8), Wavelet::Db2, Boundary::Symmetric).unwrap();
        level.diagonal = Plane::new(2, 2);
        assert!(ilwt2(&level, Wavelet::Db2, Boundary::Symmetric).is_err());
    }
}
