//! Prewitt 3×3 gradients (`[-1 0 1; -1 0 1; -1 0 1]` and its transpose) and their magnitude.
//!
//! The Sobel engine ([`crate::edges::sobel`]) with centre weight 1: separable `i16` passes on
//! row slices. Border: replicate, as imageproc's `filter_clamped`; the integer components
//! equal `imageproc::gradients::{horizontal_prewitt, vertical_prewitt}` exactly.

use crate::edges::sobel::{GradientOptions, GradientScratch, edge_map3_into, gradients3_into};
use crate::edges::{EdgeMap, IntGradients};
use crate::plane::Plane;

/// The integer Prewitt components of `input`.
///
/// ```
/// use wavegate::edges::prewitt::prewitt_gradients;
/// use wavegate::Plane;
/// let img = Plane::from_fn(3, 4, |_, y| if y >= 2 { 10u8 } else { 0 });
/// let g = prewitt_gradients(&img);
/// assert_eq!(g.gy.row(1), &[30, 30, 30]);
/// ```
pub fn prewitt_gradients(input: &Plane<u8>) -> IntGradients {
    let mut out = IntGradients::new(0, 0);
    prewitt_gradients_into(input, &mut GradientScratch::default(), &mut out);
    out
}

/// [`prewitt_gradients`] writing into `out` (resized to the input's size, allocation reused).
pub fn prewitt_gradients_into(
    input: &Plane<u8>,
    scratch: &mut GradientScratch,
    out: &mut IntGradients,
) {
    gradients3_into::<1>(input, scratch, out);
}

/// Prewitt gradient components and strength as an [`EdgeMap`].
pub fn prewitt(input: &Plane<u8>, options: &GradientOptions) -> EdgeMap {
    let mut out = EdgeMap::new(0, 0);
    prewitt_into(input, options, &mut GradientScratch::default(), &mut out);
    out
}

/// [`prewitt`] writing into `out` (resized to the input's size, allocations reused).
pub fn prewitt_into(
    input: &Plane<u8>,
    options: &GradientOptions,
    scratch: &mut GradientScratch,
    out: &mut EdgeMap,
) {
    edge_map3_into::<1>(input, options.norm, scratch, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_direct_correlation() {
        let mut state = 5u32;
        let (w, h) = (11, 6);
        let img = Plane::from_fn(w, h, |_, _| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 24) as u8
        });
        let at = |x: isize, y: isize| {
            let xx = x.clamp(0, w as isize - 1) as usize;
            let yy = y.clamp(0, h as isize - 1) as usize;
            i16::from(img.get(xx, yy))
        };
        let g = prewitt_gradients(&img);
        for y in 0..h as isize {
            for x in 0..w as isize {
                let gx: i16 = (-1..=1).map(|d| at(x + 1, y + d) - at(x - 1, y + d)).sum();
                let gy: i16 = (-1..=1).map(|d| at(x + d, y + 1) - at(x + d, y - 1)).sum();
                assert_eq!(g.gx.get(x as usize, y as usize), gx);
                assert_eq!(g.gy.get(x as usize, y as usize), gy);
            }
        }
    }
}
