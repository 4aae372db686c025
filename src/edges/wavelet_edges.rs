//! The wavelet edge detector (placeholder with the final signature; being built).

use crate::edges::EdgeMap;
use crate::error::Result;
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
/// Placeholder: central differences, until the lifting detector lands.
pub fn wavelet_edges(input: &Plane<u8>, _options: &WaveletEdgeOptions) -> Result<EdgeMap> {
    let (w, h) = input.dims();
    let mut map = EdgeMap::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let at = |xx: usize, yy: usize| f32::from(input.get(xx, yy));
            let gx = at((x + 1).min(w - 1), y) - at(x.saturating_sub(1), y);
            let gy = at(x, (y + 1).min(h - 1)) - at(x, y.saturating_sub(1));
            map.gx.set(x, y, gx);
            map.gy.set(x, y, gy);
            map.strength.set(x, y, gx.hypot(gy));
        }
    }
    Ok(map)
}
