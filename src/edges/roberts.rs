//! Roberts cross 2×2 gradients: the two diagonal differences of each 2×2 block and their
//! magnitude.
//!
//! Pixel (x, y) takes the block of (x−1, y−1), (x, y−1), (x−1, y), (x, y), as imageproc's
//! `filter_clamped` does with `ROBERTS_HORIZONTAL_2X2` (`d1 = I(x−1, y−1) − I(x, y)`) and
//! `ROBERTS_VERTICAL_2X2` (`d2 = I(x, y−1) − I(x−1, y)`), with replicated borders; the integer
//! differences equal imageproc's exactly. In the [`EdgeMap`] they are rotated back to image
//! axes, `gx = (d2 − d1) / √2`, `gy = −(d1 + d2) / √2`, so that `hypot(gx, gy)` is the L2
//! strength `sqrt(d1² + d2²)` and the orientation is the gradient's.

use crate::edges::{EdgeMap, Norm};
use crate::plane::Plane;

/// Settings of the Roberts detector.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RobertsOptions {
    /// How the two diagonal differences combine into the strength (default L2).
    pub norm: Norm,
}

/// The two integer diagonal differences of the Roberts cross.
#[derive(Clone, Debug, PartialEq)]
pub struct RobertsCross {
    /// `I(x−1, y−1) − I(x, y)`: minus the difference along the main diagonal.
    pub d1: Plane<i16>,
    /// `I(x, y−1) − I(x−1, y)`: the difference along the anti-diagonal.
    pub d2: Plane<i16>,
}

/// The integer Roberts cross differences of `input`.
///
/// ```
/// use wavegate::edges::roberts::roberts_cross;
/// use wavegate::Plane;
/// let img = Plane::from_vec(2, 2, vec![9u8, 4, 1, 0]).unwrap();
/// let c = roberts_cross(&img);
/// assert_eq!((c.d1.get(1, 1), c.d2.get(1, 1)), (9, 3));
/// ```
pub fn roberts_cross(input: &Plane<u8>) -> RobertsCross {
    let mut out = RobertsCross {
        d1: Plane::new(0, 0),
        d2: Plane::new(0, 0),
    };
    roberts_cross_into(input, &mut out);
    out
}

/// [`roberts_cross`] writing into `out` (resized to the input's size, allocations reused).
pub fn roberts_cross_into(input: &Plane<u8>, out: &mut RobertsCross) {
    let (w, h) = input.dims();
    crate::edges::fit(&mut out.d1, w, h, 0);
    crate::edges::fit(&mut out.d2, w, h, 0);
    for y in 0..h {
        let above = input.row(y.saturating_sub(1));
        let cur = input.row(y);
        cross_row(above, cur, out.d1.row_mut(y), out.d2.row_mut(y));
    }
}

/// One row of both differences; `d1`, `d2` have the rows' width.
#[inline(always)]
fn cross_row(above: &[u8], cur: &[u8], d1: &mut [i16], d2: &mut [i16]) {
    let w = cur.len();
    if w == 0 {
        return;
    }
    // x = 0: the left neighbour is replicated, (x−1) → 0.
    d1[0] = i16::from(above[0]) - i16::from(cur[0]);
    d2[0] = i16::from(above[0]) - i16::from(cur[0]);
    for ((o, &a), &d) in d1[1..].iter_mut().zip(&above[..w - 1]).zip(&cur[1..]) {
        *o = i16::from(a) - i16::from(d);
    }
    for ((o, &b), &c) in d2[1..].iter_mut().zip(&above[1..]).zip(&cur[..w - 1]) {
        *o = i16::from(b) - i16::from(c);
    }
}

/// Roberts gradient (rotated to image axes) and strength as an [`EdgeMap`].
pub fn roberts(input: &Plane<u8>, options: &RobertsOptions) -> EdgeMap {
    let mut out = EdgeMap::new(0, 0);
    roberts_into(input, options, &mut out);
    out
}

/// [`roberts`] writing into `out` (resized to the input's size, allocations reused).
pub fn roberts_into(input: &Plane<u8>, options: &RobertsOptions, out: &mut EdgeMap) {
    let (w, h) = input.dims();
    crate::edges::fit(&mut out.gx, w, h, 0.0);
    crate::edges::fit(&mut out.gy, w, h, 0.0);
    crate::edges::fit(&mut out.strength, w, h, 0.0);
    let mut d1 = vec![0i16; w];
    let mut d2 = vec![0i16; w];
    let r = std::f32::consts::FRAC_1_SQRT_2;
    for y in 0..h {
        let above = input.row(y.saturating_sub(1));
        cross_row(above, input.row(y), &mut d1, &mut d2);
        for ((o, &a), &b) in out.gx.row_mut(y).iter_mut().zip(&d1).zip(&d2) {
            *o = (f32::from(b) - f32::from(a)) * r;
        }
        for ((o, &a), &b) in out.gy.row_mut(y).iter_mut().zip(&d1).zip(&d2) {
            *o = -(f32::from(a) + f32::from(b)) * r;
        }
        let strength = out.strength.row_mut(y);
        match options.norm {
            Norm::L1 => {
                for ((o, &a), &b) in strength.iter_mut().zip(&d1).zip(&d2) {
                    *o = f32::from(a.unsigned_abs() + b.unsigned_abs());
                }
            }
            Norm::L2 => {
                for ((o, &a), &b) in strength.iter_mut().zip(&d1).zip(&d2) {
                    let (a, b) = (i32::from(a), i32::from(b));
                    *o = ((a * a + b * b) as f32).sqrt();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_direct_definition_with_replicated_borders() {
        let mut state = 11u32;
        let (w, h) = (7, 5);
        let img = Plane::from_fn(w, h, |_, _| {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 24) as u8
        });
        let at = |x: usize, y: usize| i16::from(img.get(x, y));
        let c = roberts_cross(&img);
        let map = roberts(&img, &RobertsOptions::default());
        for y in 0..h {
            for x in 0..w {
                let (xm, ym) = (x.saturating_sub(1), y.saturating_sub(1));
                let d1 = at(xm, ym) - at(x, y);
                let d2 = at(x, ym) - at(xm, y);
                assert_eq!((c.d1.get(x, y), c.d2.get(x, y)), (d1, d2));
                let (d1, d2) = (f32::from(d1), f32::from(d2));
                assert_eq!(map.strength.get(x, y), d1.hypot(d2));
                let rebuilt = map.gx.get(x, y).hypot(map.gy.get(x, y));
                assert!((rebuilt - d1.hypot(d2)).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn gradient_points_towards_brighter_side() {
        // Brighter to the right: gx > 0, gy ≈ 0.
        let img = Plane::from_fn(4, 4, |x, _| if x >= 2 { 100u8 } else { 0 });
        let map = roberts(&img, &RobertsOptions::default());
        assert!(map.gx.get(2, 2) > 0.0);
        assert!(map.gy.get(2, 2).abs() < 1e-4);
        // Brighter downwards: gy > 0.
        let img = Plane::from_fn(4, 4, |_, y| if y >= 2 { 100u8 } else { 0 });
        let map = roberts(&img, &RobertsOptions::default());
        assert!(map.gy.get(2, 2) > 0.0);
        assert!(map.gx.get(2, 2).abs() < 1e-4);
    }
}
