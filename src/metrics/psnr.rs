//! Peak signal-to-noise ratio of two 8-bit planes (peak 255) and their mean squared error.

use crate::error::{Error, Result};
use crate::plane::Plane;

/// The peak value of 8-bit samples, the `data_range` of [`psnr`].
pub const PEAK_8BIT: f64 = 255.0;

/// Checks that two planes can be compared sample by sample.
pub(super) fn check_pair(a: &Plane<u8>, b: &Plane<u8>, what: &'static str) -> Result<()> {
    if a.dims() != b.dims() {
        return Err(Error::Shape {
            what,
            expected: format!("{}x{} (the first image's size)", a.width(), a.height()),
            got: format!("{}x{}", b.width(), b.height()),
        });
    }
    if a.data().is_empty() {
        return Err(Error::Parameter {
            name: "image size",
            value: format!("{}x{}", a.width(), a.height()),
            expected: "at least one pixel",
        });
    }
    Ok(())
}

/// Mean squared error between two planes of the same size (exact: summed in integers).
pub fn mse(a: &Plane<u8>, b: &Plane<u8>) -> Result<f64> {
    check_pair(a, b, "images compared by MSE")?;
    let sum: u64 = a
        .data()
        .iter()
        .zip(b.data())
        .map(|(&x, &y)| {
            let d = u32::from(x.abs_diff(y));
            u64::from(d * d)
        })
        .sum();
    Ok(sum as f64 / a.data().len() as f64)
}

/// PSNR in dB with peak 255: `10 log10(255² / MSE)`; `f64::INFINITY` for identical planes
/// (as scikit-image). Errors when the sizes differ or the planes are empty.
///
/// ```
/// use wavegate::{Plane, metrics::psnr};
/// let a = Plane::filled(4, 4, 100u8);
/// let b = Plane::filled(4, 4, 110u8);
/// assert!((psnr(&a, &b)? - 28.1308).abs() < 1e-4);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn psnr(a: &Plane<u8>, b: &Plane<u8>) -> Result<f64> {
    let e = mse(a, b)?;
    if e == 0.0 {
        return Ok(f64::INFINITY);
    }
    Ok(10.0 * (PEAK_8BIT * PEAK_8BIT / e).log10())
}

/// The PSNR reported for identical frames wherever PSNRs are averaged or printed (the
/// prediction runs, the teleop viewer): 100 dB, above any real 8-bit difference (one grey
/// level on one pixel of a 4096² frame is 120 dB, but no lossy step gets near it), so means
/// stay finite and JSON holds a number rather than `null`.
pub const PSNR_CAP_DB: f64 = 100.0;

/// [`psnr`] capped at [`PSNR_CAP_DB`]: the convention of every reported PSNR.
pub fn psnr_capped(a: &Plane<u8>, b: &Plane<u8>) -> Result<f64> {
    Ok(psnr(a, b)?.min(PSNR_CAP_DB))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_of_a_constant_offset() {
        let a = Plane::filled(3, 5, 10u8);
        let b = Plane::filled(3, 5, 13u8);
        let want = 10.0 * (255.0f64 * 255.0 / 9.0).log10();
        assert!((psnr(&a, &b).unwrap() - want).abs() < 1e-12);
        assert_eq!(psnr(&a, &a).unwrap(), f64::INFINITY);
        assert_eq!(psnr_capped(&a, &a).unwrap(), PSNR_CAP_DB);
        assert_eq!(psnr_capped(&a, &b).unwrap(), psnr(&a, &b).unwrap());
    }

    #[test]
    fn size_mismatch_and_empty_are_errors() {
        let a = Plane::filled(3, 5, 10u8);
        assert!(psnr(&a, &Plane::filled(5, 3, 10u8)).is_err());
        let e = Plane::<u8>::new(0, 0);
        assert!(psnr(&e, &e).is_err());
    }
}
