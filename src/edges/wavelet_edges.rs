//! The wavelet edge detector: grey-level edge strength and gradient from Haar detail
//! coefficients (first simple version: one undecimated Haar level at full resolution).

use crate::edges::EdgeMap;
use crate::error::{Error, Result};
use crate::plane::Plane;
use crate::wavelet::Wavelet;

/// Settings of the wavelet edge detector.
#[derive(Clone, Debug, PartialEq)]
pub struct WaveletEdgeOptions {
    /// Which wavelet's detail coefficients measure the edges.
    pub wavelet: Wavelet,
    /// How many decomposition levels are combined.
    pub levels: usize,
}

impl Default for WaveletEdgeOptions {
    fn default() -> Self {
        WaveletEdgeOptions {
            wavelet: Wavelet::Haar,
            levels: 2,
        }
    }
}

/// Grey-level edge strength and gradient at full resolution.
///
/// This first version uses one level of the undecimated Haar transform: at each pixel the
/// vertical detail `cV` (difference of the two columns of the 2×2 block to its lower right)
/// is the horizontal gradient and the horizontal detail `cH` the vertical one; the strength
/// is their Euclidean norm. The last row and column repeat the edge samples.
pub fn wavelet_edges(input: &Plane<u8>, options: &WaveletEdgeOptions) -> Result<EdgeMap> {
    let (w, h) = input.dims();
    let mut map = EdgeMap::new(w, h);
    if options.levels == 0 {
        return Err(Error::Parameter {
            name: "levels",
            value: options.levels.to_string(),
            expected: "at least 1",
        });
    }
    if w == 0 || h == 0 {
        return Ok(map);
    }
    for y in 0..h {
        let y1 = (y + 1).min(h - 1);
        for x in 0..w {
            let x1 = (x + 1).min(w - 1);
            let a = f32::from(input.get(x, y));
            let b = f32::from(input.get(x1, y));
            let c = f32::from(input.get(x, y1));
            let d = f32::from(input.get(x1, y1));
            let gx = 0.5 * ((b + d) - (a + c));
            let gy = 0.5 * ((c + d) - (a + b));
            map.gx.set(x, y, gx);
            map.gy.set(x, y, gy);
            map.strength.set(x, y, gx.hypot(gy));
        }
    }
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertical_step_gives_horizontal_gradient() {
        let img = Plane::from_fn(8, 6, |x, _| if x >= 4 { 200u8 } else { 10 });
        let map = wavelet_edges(&img, &WaveletEdgeOptions::default()).unwrap();
        assert_eq!(map.gx.get(3, 2), 190.0);
        assert_eq!(map.gy.get(3, 2), 0.0);
        assert_eq!(map.strength.get(1, 2), 0.0);
        assert_eq!(map.strength.get(3, 2), 190.0);
    }
}
