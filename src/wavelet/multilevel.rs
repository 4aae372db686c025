//! Multi-level decompositions (PyWavelets' `wavedec` / `wavedec2`) and their inverses
//! (`waverec` / `waverec2`), built by repeating one lifting level on the approximation.

use super::lift2d::{Level2d, ilwt2, lwt2_into};
use super::lifting::{Level1d, ilwt, lwt};
use super::{Boundary, Wavelet};
use crate::error::{Error, Result};
use crate::plane::Plane;

/// The deepest decomposition accepted (a 2^30-sample signal is already far past any image).
pub(super) const MAX_LEVELS: usize = 30;

fn check_levels(levels: usize) -> Result<()> {
    if levels == 0 || levels > MAX_LEVELS {
        return Err(Error::Parameter {
            name: "levels",
            value: levels.to_string(),
            expected: "a number of levels from 1 to 30",
        });
    }
    Ok(())
}

/// A multi-level 1-D decomposition.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Decomposition {
    /// Approximation at the coarsest level (PyWavelets' first array).
    pub approx: Vec<f32>,
    /// Detail coefficients per level, finest (level 1) first — the reverse of PyWavelets'
    /// list order.
    pub details: Vec<Vec<f32>>,
    /// Length of the signal transformed at each level, finest first.
    pub lens: Vec<usize>,
}

/// The detail bands of one 2-D level and the size of the plane they came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Detail2d {
    /// cH: horizontal edges.
    pub horizontal: Plane<f32>,
    /// cV: vertical edges.
    pub vertical: Plane<f32>,
    /// cD: diagonal detail.
    pub diagonal: Plane<f32>,
    /// Width of the plane transformed at this level.
    pub input_width: usize,
    /// Height of the plane transformed at this level.
    pub input_height: usize,
}

/// A multi-level 2-D decomposition.
#[derive(Clone, Debug, PartialEq)]
pub struct Decomposition2d {
    /// Approximation at the coarsest level (PyWavelets' `cAn`).
    pub approx: Plane<f32>,
    /// Detail bands per level, finest (level 1) first — the reverse of PyWavelets' order.
    pub details: Vec<Detail2d>,
}

/// `levels` levels of the 1-D lifting transform; PyWavelets' `pywt.wavedec(x, w, mode,
/// level)`.
pub fn wavedec(
    x: &[f32],
    wavelet: Wavelet,
    boundary: Boundary,
    levels: usize,
) -> Result<Decomposition> {
    check_levels(levels)?;
    let mut dec = Decomposition::default();
    let mut current = lwt(x, wavelet, boundary)?;
    for level in 1..=levels {
        dec.lens.push(current.len);
        dec.details.push(std::mem::take(&mut current.detail));
        if level == levels {
            dec.approx = std::mem::take(&mut current.approx);
        } else {
            current = lwt(&current.approx, wavelet, boundary)?;
        }
    }
    Ok(dec)
}

/// Inverse of [`wavedec`].
pub fn waverec(dec: &Decomposition, wavelet: Wavelet, boundary: Boundary) -> Result<Vec<f32>> {
    if dec.details.is_empty() || dec.details.len() != dec.lens.len() {
        return Err(Error::Shape {
            what: "1-D decomposition",
            expected: "one length per detail level, at least one level".into(),
            got: format!("{} levels, {} lengths", dec.details.len(), dec.lens.len()),
        });
    }
    let mut approx = dec.approx.clone();
    for (detail, &len) in dec.details.iter().zip(&dec.lens).rev() {
        let level = Level1d {
            approx,
            detail: detail.clone(),
            len,
        };
        approx = ilwt(&level, wavelet, boundary)?;
    }
    Ok(approx)
}

/// `levels` levels of the 2-D lifting transform; PyWavelets' `pywt.wavedec2(x, w, mode,
/// level)`.
///
/// ```
/// use wavegate::{Plane, wavelet::{Boundary, Wavelet, wavedec2, waverec2}};
/// let img = Plane::from_fn(16, 12, |x, y| (x + 2 * y) as f32);
/// let dec = wavedec2(&img, Wavelet::Haar, Boundary::Periodization, 2)?;
/// assert_eq!(dec.approx.dims(), (4, 3));
/// let back = waverec2(&dec, Wavelet::Haar, Boundary::Periodization)?;
/// assert!((back.get(5, 7) - img.get(5, 7)).abs() < 1e-4);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn wavedec2(
    input: &Plane<f32>,
    wavelet: Wavelet,
    boundary: Boundary,
    levels: usize,
) -> Result<Decomposition2d> {
    check_levels(levels)?;
    let mut dec = Decomposition2d {
        approx: Plane::new(0, 0),
        details: Vec::with_capacity(levels),
    };
    let mut level = Level2d::new();
    lwt2_into(input, wavelet, boundary, &mut level)?;
    for k in 1..=levels {
        dec.details.push(Detail2d {
            horizontal: std::mem::replace(&mut level.horizontal, Plane::new(0, 0)),
            vertical: std::mem::replace(&mut level.vertical, Plane::new(0, 0)),
            diagonal: std::mem::replace(&mut level.diagonal, Plane::new(0, 0)),
            input_width: level.input_width,
            input_height: level.input_height,
        });
        let approx = std::mem::replace(&mut level.approx, Plane::new(0, 0));
        if k == levels {
            dec.approx = approx;
        } else {
            lwt2_into(&approx, wavelet, boundary, &mut level)?;
        }
    }
    Ok(dec)
}

/// Inverse of [`wavedec2`].
pub fn waverec2(dec: &Decomposition2d, wavelet: Wavelet, boundary: Boundary) -> Result<Plane<f32>> {
    if dec.details.is_empty() {
        return Err(Error::Shape {
            what: "2-D decomposition",
            expected: "at least one detail level".into(),
            got: "none".into(),
        });
    }
    let mut approx = dec.approx.clone();
    for d in dec.details.iter().rev() {
        let mut level = Level2d::new();
        level.approx = approx;
        level.horizontal = d.horizontal.clone();
        level.vertical = d.vertical.clone();
        level.diagonal = d.diagonal.clone();
        level.input_width = d.input_width;
        level.input_height = d.input_height;
        approx = ilwt2(&level, wavelet, boundary)?;
    }
    Ok(approx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_grow_like_pywt_in_symmetric_mode() {
        // pywt.wavedec2(np.zeros((21, 30)), 'db2', 'symmetric', level=3) approximation shape
        // is (5, 6): 21 -> 12 -> 7 -> 5 rows, 30 -> 16 -> 9 -> 6 columns.
        let img = Plane::new(30, 21);
        let dec = wavedec2(&img, Wavelet::Db2, Boundary::Symmetric, 3).unwrap();
        assert_eq!(dec.approx.dims(), (6, 5));
        assert_eq!(dec.details[0].horizontal.dims(), (16, 12));
    }

    #[test]
    fn multi_level_round_trip() {
        let img = Plane::from_fn(23, 17, |x, y| ((x * 5 + y * 3 + x * y) % 19) as f32);
        for w in Wavelet::ALL {
            for b in [Boundary::Symmetric, Boundary::Periodization] {
                let dec = wavedec2(&img, w, b, 3).unwrap();
                let back = waverec2(&dec, w, b).unwrap();
                for (a, c) in img.data().iter().zip(back.data()) {
                    assert!((a - c).abs() < 1e-3, "{w} {b:?}");
                }
            }
        }
        let x: Vec<f32> = (0..37).map(|i| (i % 7) as f32).collect();
        let dec = wavedec(&x, Wavelet::Cdf97, Boundary::Symmetric, 4).unwrap();
        let back = waverec(&dec, Wavelet::Cdf97, Boundary::Symmetric).unwrap();
        assert!(x.iter().zip(&back).all(|(a, c)| (a - c).abs() < 1e-3));
        assert!(wavedec2(&img, Wavelet::Haar, Boundary::Symmetric, 0).is_err());
    }
}
