//! Mean structural similarity (SSIM) of two 8-bit planes, as scikit-image's
//! `structural_similarity(a, b, data_range=255)` with its defaults.
//!
//! The defaults are: a 7×7 uniform window, the sample covariance (normalised by
//! N − 1 = 48), K1 = 0.01, K2 = 0.03, L = 255, and the mean of the SSIM map taken over the
//! pixels at least 3 from every border (scikit-image crops the map by half a window, so the
//! way its filter extends the border never reaches the mean). The window sums are kept in
//! integers (exact), so the only rounding is in the final per-pixel formula.

use super::psnr::{PEAK_8BIT, check_pair};
use crate::error::{Error, Result};
use crate::plane::Plane;

/// Side of the square SSIM window (scikit-image's default `win_size`).
pub const SSIM_WINDOW: usize = 7;

const K1: f64 = 0.01;
const K2: f64 = 0.03;

/// SSIM with kept buffers (window column sums), for per-frame use.
#[derive(Clone, Debug, Default)]
pub struct Ssim {
    sx: Vec<u32>,
    sy: Vec<u32>,
    sxx: Vec<u32>,
    syy: Vec<u32>,
    sxy: Vec<u32>,
}

impl Ssim {
    /// An empty workspace; buffers grow on first use and are then reused.
    pub fn new() -> Self {
        Self::default()
    }

    /// Mean SSIM of `a` against `b` (symmetric). Errors when the sizes differ or either
    /// side is under 7 pixels.
    pub fn compute(&mut self, a: &Plane<u8>, b: &Plane<u8>) -> Result<f64> {
        check_pair(a, b, "images compared by SSIM")?;
        let (w, h) = a.dims();
        if w < SSIM_WINDOW || h < SSIM_WINDOW {
            return Err(Error::Parameter {
                name: "image size",
                value: format!("{w}x{h}"),
                expected: "at least 7x7 pixels for the 7x7 SSIM window",
            });
        }
        let r = SSIM_WINDOW / 2;
        for v in [
            &mut self.sx,
            &mut self.sy,
            &mut self.sxx,
            &mut self.syy,
            &mut self.sxy,
        ] {
            v.clear();
            v.resize(w, 0);
        }
        // Column sums over the first window of rows.
        for y in 0..SSIM_WINDOW {
            self.add_rows(a.row(y), b.row(y), Sign::Add);
        }
        let n = (SSIM_WINDOW * SSIM_WINDOW) as f64;
        let cov_norm = n / (n - 1.0);
        let c1 = (K1 * PEAK_8BIT).powi(2);
        let c2 = (K2 * PEAK_8BIT).powi(2);
        let mut total = 0.0f64;
        for yc in r..h - r {
            if yc > r {
                self.add_rows(a.row(yc + r), b.row(yc + r), Sign::Add);
                self.add_rows(a.row(yc - r - 1), b.row(yc - r - 1), Sign::Sub);
            }
            let mut win = [0u32; 5];
            for x in 0..SSIM_WINDOW {
                win = add5(win, self.column(x));
            }
            for xc in r..w - r {
                if xc > r {
                    win = add5(win, self.column(xc + r));
                    win = sub5(win, self.column(xc - r - 1));
                }
                let [sx, sy, sxx, syy, sxy] = win.map(|v| f64::from(v) / n);
                let vx = cov_norm * (sxx - sx * sx);
                let vy = cov_norm * (syy - sy * sy);
                let vxy = cov_norm * (sxy - sx * sy);
                let num = (2.0 * sx * sy + c1) * (2.0 * vxy + c2);
                let den = (sx * sx + sy * sy + c1) * (vx + vy + c2);
                total += num / den;
            }
        }
        Ok(total / ((w - 2 * r) * (h - 2 * r)) as f64)
    }

    fn column(&self, x: usize) -> [u32; 5] {
        [
            self.sx[x],
            self.sy[x],
            self.sxx[x],
            self.syy[x],
            self.sxy[x],
        ]
    }

    fn add_rows(&mut self, ra: &[u8], rb: &[u8], sign: Sign) {
        let cols = self
            .sx
            .iter_mut()
            .zip(&mut self.sy)
            .zip(&mut self.sxx)
            .zip(&mut self.syy)
            .zip(&mut self.sxy)
            .zip(ra.iter().zip(rb));
        for (((((sx, sy), sxx), syy), sxy), (&pa, &pb)) in cols {
            let (p, q) = (u32::from(pa), u32::from(pb));
            match sign {
                Sign::Add => {
                    *sx += p;
                    *sy += q;
                    *sxx += p * p;
                    *syy += q * q;
                    *sxy += p * q;
                }
                Sign::Sub => {
                    *sx -= p;
                    *sy -= q;
                    *sxx -= p * p;
                    *syy -= q * q;
                    *sxy -= p * q;
                }
            }
        }
    }
}

#[derive(Clone, Copy)]
enum Sign {
    Add,
    Sub,
}

fn add5(a: [u32; 5], b: [u32; 5]) -> [u32; 5] {
    std::array::from_fn(|i| a[i] + b[i])
}

fn sub5(a: [u32; 5], b: [u32; 5]) -> [u32; 5] {
    std::array::from_fn(|i| a[i] - b[i])
}

/// Mean SSIM of two 8-bit planes with scikit-image's defaults (allocating twin of
/// [`Ssim::compute`]).
///
/// ```
/// use wavegate::{Plane, metrics::ssim};
/// let a = Plane::from_fn(16, 16, |x, y| ((x * 13 + y * 7) % 256) as u8);
/// assert!((ssim(&a, &a)? - 1.0).abs() < 1e-12);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn ssim(a: &Plane<u8>, b: &Plane<u8>) -> Result<f64> {
    Ssim::new().compute(a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The obvious version: every window summed afresh in f64.
    fn ssim_slow(a: &Plane<u8>, b: &Plane<u8>) -> f64 {
        let (w, h) = a.dims();
        let n = 49.0;
        let (c1, c2) = ((0.01f64 * 255.0).powi(2), (0.03f64 * 255.0).powi(2));
        let mut total = 0.0;
        for yc in 3..h - 3 {
            for xc in 3..w - 3 {
                let (mut mx, mut my) = (0.0, 0.0);
                for y in yc - 3..=yc + 3 {
                    for x in xc - 3..=xc + 3 {
                        mx += f64::from(a.get(x, y)) / n;
                        my += f64::from(b.get(x, y)) / n;
                    }
                }
                let (mut vx, mut vy, mut vxy) = (0.0, 0.0, 0.0);
                for y in yc - 3..=yc + 3 {
                    for x in xc - 3..=xc + 3 {
                        let dx = f64::from(a.get(x, y)) - mx;
                        let dy = f64::from(b.get(x, y)) - my;
                        vx += dx * dx / (n - 1.0);
                        vy += dy * dy / (n - 1.0);
                        vxy += dx * dy / (n - 1.0);
                    }
                }
                total += (2.0 * mx * my + c1) * (2.0 * vxy + c2)
                    / ((mx * mx + my * my + c1) * (vx + vy + c2));
            }
        }
        total / ((w - 6) * (h - 6)) as f64
    }

    #[test]
    fn matches_the_slow_version() {
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 24) as u8
        };
        let a = Plane::from_fn(19, 11, |_, _| next());
        let b = Plane::from_fn(19, 11, |x, y| a.get(x, y).saturating_add((x + y) as u8 % 9));
        let fast = ssim(&a, &b).unwrap();
        assert!((fast - ssim_slow(&a, &b)).abs() < 1e-12, "{fast}");
        assert!(fast < 1.0);
    }

    #[test]
    fn too_small_or_mismatched_is_an_error() {
        let a = Plane::filled(6, 9, 1u8);
        assert!(ssim(&a, &a).is_err());
        let b = Plane::filled(9, 9, 1u8);
        assert!(ssim(&b, &Plane::filled(9, 8, 1u8)).is_err());
    }
}
