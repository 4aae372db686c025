//! The classic picture of a multi-level 2-D decomposition: the coarsest approximation in
//! the top-left corner, each level's `[A H; V D]` quadrants around it, as 8-bit grey.
//!
//! The approximation is stretched from its minimum to its maximum; each detail band shows
//! `sqrt(|c| / max|c|)` of its own band (the square root lifts the faint coefficients so
//! that edges are visible at every level). Bands larger than their quadrant slot (the
//! `'symmetric'` mode grows them a little) push the layout outwards; nothing is cropped.

use super::multilevel::Decomposition2d;
use crate::plane::Plane;

/// Settings of [`mosaic`].
#[derive(Clone, Debug, PartialEq)]
pub struct MosaicOptions {
    /// Width in pixels of the white lines drawn between quadrants (0 for none).
    pub gap: usize,
}

impl Default for MosaicOptions {
    fn default() -> Self {
        MosaicOptions { gap: 1 }
    }
}

fn blit(canvas: &mut Plane<u8>, band: &Plane<u8>, x0: usize, y0: usize) {
    for y in 0..band.height() {
        let row = band.row(y);
        canvas.row_mut(y0 + y)[x0..x0 + row.len()].copy_from_slice(row);
    }
}

fn approx_to_u8(p: &Plane<f32>) -> Plane<u8> {
    let lo = p.data().iter().copied().fold(f32::INFINITY, f32::min);
    let hi = p.data().iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let scale = if hi > lo { 255.0 / (hi - lo) } else { 0.0 };
    p.map(|v| ((v - lo) * scale).round().clamp(0.0, 255.0) as u8)
}

fn detail_to_u8(p: &Plane<f32>) -> Plane<u8> {
    let max = p.data().iter().fold(0.0f32, |m, v| m.max(v.abs()));
    let inv = if max > 0.0 { 1.0 / max } else { 0.0 };
    p.map(|v| (255.0 * (v.abs() * inv).sqrt()).round().clamp(0.0, 255.0) as u8)
}

/// Draws `dec` as the classic mosaic picture.
///
/// ```
/// use wavegate::{Plane, wavelet::{Boundary, MosaicOptions, Wavelet, mosaic, wavedec2}};
/// let img = Plane::from_fn(64, 48, |x, y| ((x / 8 + y / 8) % 2) as f32 * 255.0);
/// let dec = wavedec2(&img, Wavelet::Haar, Boundary::Periodization, 3)?;
/// let pic = mosaic(&dec, &MosaicOptions { gap: 0 });
/// assert_eq!(pic.dims(), (64, 48));
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn mosaic(dec: &Decomposition2d, options: &MosaicOptions) -> Plane<u8> {
    let g = options.gap;
    let mut tile = approx_to_u8(&dec.approx);
    for d in dec.details.iter().rev() {
        let h = detail_to_u8(&d.horizontal);
        let v = detail_to_u8(&d.vertical);
        let dg = detail_to_u8(&d.diagonal);
        let col0 = tile.width().max(v.width());
        let col1 = h.width().max(dg.width());
        let row0 = tile.height().max(h.height());
        let row1 = v.height().max(dg.height());
        let mut canvas = Plane::filled(col0 + g + col1, row0 + g + row1, 0u8);
        if g > 0 {
            for y in 0..canvas.height() {
                canvas.row_mut(y)[col0..col0 + g].fill(255);
            }
            for y in row0..row0 + g {
                canvas.row_mut(y).fill(255);
            }
        }
        blit(&mut canvas, &tile, 0, 0);
        blit(&mut canvas, &h, col0 + g, 0);
        blit(&mut canvas, &v, 0, row0 + g);
        blit(&mut canvas, &dg, col0 + g, row0 + g);
        tile = canvas;
    }
    tile
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::{Boundary, Wavelet, wavedec2};

    #[test]
    fn vertical_stripes_light_only_the_vertical_band() {
        let img = Plane::from_fn(16, 16, |x, _| if x % 2 == 0 { 200.0 } else { 0.0 });
        let dec = wavedec2(&img, Wavelet::Haar, Boundary::Periodization, 1).unwrap();
        let pic = mosaic(&dec, &MosaicOptions { gap: 0 });
        assert_eq!(pic.dims(), (16, 16));
        // Top-right (H) and bottom-right (D) are black, bottom-left (V) is white.
        assert_eq!(pic.get(12, 3), 0);
        assert_eq!(pic.get(12, 12), 0);
        assert_eq!(pic.get(3, 12), 255);
    }
}
