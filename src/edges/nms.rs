//! Non-maximum suppression: thins an edge-strength plane to one-pixel ridges by keeping only
//! the pixels that are local maxima along their gradient direction.
//!
//! The gradient direction `atan2(gy, gx)` is quantised to one of four sectors (0°, 45°, 90°,
//! 135°, each ±22.5°) and a pixel keeps its strength when it is at least as strong as both
//! neighbours along that direction; otherwise it becomes 0. Ties are kept (`>=` on both sides),
//! exactly as `imageproc::edges::canny` does, so the two agree pixel for pixel. The sector test
//! uses `tan 22.5° = √2 − 1` and `tan 67.5° = √2 + 1` on `|gx|`, `|gy|` instead of `atan2`.
//!
//! [`NmsMode::Interpolated`] instead compares with the strengths linearly interpolated at one
//! pixel step either way along the exact gradient direction (Canny's original formulation),
//! keeping a pixel strictly above its forward neighbour and at least its backward one, so that
//! plateaus thin to one pixel.
//!
//! Border: the one-pixel frame of the output is 0 (a frame pixel lacks a neighbour on one side
//! of some directions), again as imageproc does.

use crate::edges::EdgeMap;
use crate::plane::Plane;

/// `tan(22.5°)`: below this `|gy| / |gx|` the gradient is horizontal.
const TAN_22_5: f32 = std::f32::consts::SQRT_2 - 1.0;
/// `tan(67.5°)`: above this `|gy| / |gx|` the gradient is vertical.
const TAN_67_5: f32 = std::f32::consts::SQRT_2 + 1.0;

/// How the neighbours along the gradient are taken.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum NmsMode {
    /// The two 8-neighbours of the nearest of four sectors; ties kept (imageproc's Canny).
    #[default]
    Sectors,
    /// Linear interpolation between two 8-neighbours at the exact direction; plateaus thinned.
    Interpolated,
}

/// The thinned strength: `map.strength` where it is a maximum along the gradient, else 0.
///
/// Panics if the three planes of `map` differ in size (a caller bug: every detector in this
/// module builds them equal).
///
/// ```
/// use wavegate::edges::{EdgeMap, nms::non_max_suppression};
/// use wavegate::Plane;
/// // A vertical ridge of strength with a horizontal gradient: only the ridge column stays.
/// let strength = Plane::from_fn(5, 3, |x, _| [1.0, 2.0, 5.0, 2.0, 1.0][x]);
/// let map = EdgeMap { strength, gx: Plane::filled(5, 3, 1.0), gy: Plane::new(5, 3) };
/// let thin = non_max_suppression(&map);
/// assert_eq!(thin.row(1), &[0.0, 0.0, 5.0, 0.0, 0.0]);
/// ```
#[track_caller]
pub fn non_max_suppression(map: &EdgeMap) -> Plane<f32> {
    let mut out = Plane::new(0, 0);
    non_max_suppression_into(map, &mut out);
    out
}

/// [`non_max_suppression`] writing into `out`, which is resized to the map's size (its
/// allocation is reused).
#[track_caller]
pub fn non_max_suppression_into(map: &EdgeMap, out: &mut Plane<f32>) {
    non_max_suppression_with(map, NmsMode::Sectors, out);
}

/// Non-maximum suppression with a chosen [`NmsMode`], into `out` (resized).
#[track_caller]
pub fn non_max_suppression_with(map: &EdgeMap, mode: NmsMode, out: &mut Plane<f32>) {
    let (w, h) = map.strength.dims();
    assert!(
        map.gx.dims() == (w, h) && map.gy.dims() == (w, h),
        "edge map planes differ in size: strength {:?}, gx {:?}, gy {:?}",
        map.strength.dims(),
        map.gx.dims(),
        map.gy.dims()
    );
    crate::edges::fit(out, w, h, 0.0);
    if w < 3 || h < 3 {
        out.data_mut().fill(0.0);
        return;
    }
    if mode == NmsMode::Interpolated {
        out.data_mut().fill(0.0);
        interpolated(map, out);
        return;
    }
    sectors(map, out);
}

/// [`NmsMode::Sectors`] on a map of at least 3×3, `out` sized.
fn sectors(map: &EdgeMap, out: &mut Plane<f32>) {
    let h = map.strength.height();
    // The frame is 0; every interior row is written below.
    out.row_mut(0).fill(0.0);
    out.row_mut(h - 1).fill(0.0);
    for y in 1..h - 1 {
        let s = &map.strength;
        sector_row(
            [s.row(y - 1), s.row(y), s.row(y + 1)],
            map.gx.row(y),
            map.gy.row(y),
            out.row_mut(y),
        );
    }
}

dispatch_avx2! {
    /// One interior row of [`NmsMode::Sectors`]: `strength` is the rows above, at and
    /// below it, `gx`, `gy` its gradient, all `w >= 3` long; the first and last samples of
    /// `out` are the frame (0).
    fn sector_row(strength: [&[f32]; 3], gx: &[f32], gy: &[f32], out_row: &mut [f32]) {
        let w = out_row.len();
        let n = w - 2;
        // Every neighbour as a slice of the same length n, so that the loop has no bounds
        // checks and vectorises: all four sectors are compared, then one is selected (on
        // natural images the sector is unpredictable, so selects beat branches widely).
        let row = |r: usize, dx: usize| &strength[r][dx..dx + n];
        let (ul, u, ur) = (row(0, 0), row(0, 1), row(0, 2));
        let (l, c, r) = (row(1, 0), row(1, 1), row(1, 2));
        let (dl, d, dr) = (row(2, 0), row(2, 1), row(2, 2));
        let gx = &gx[1..=n];
        let gy = &gy[1..=n];
        out_row[0] = 0.0;
        out_row[w - 1] = 0.0;
        let o = &mut out_row[1..=n];
        for k in 0..n {
            // Every load and comparison unconditional, combined with non-short-circuit `&`
            // and `|`, so that the loop if-converts into vector selects.
            let (gxk, gyk, v) = (gx[k], gy[k], c[k]);
            let (east, west, south, north) = (r[k], l[k], d[k], u[k]);
            let (se, nw, sw, ne) = (dr[k], ul[k], dl[k], ur[k]);
            let (ax, ay) = (gxk.abs(), gyk.abs());
            // A zero gradient counts as horizontal, as atan2(0, 0) = 0 does.
            let horizontal = (ay < TAN_22_5 * ax) | (ay == 0.0);
            let vertical = ay > TAN_67_5 * ax;
            // Same signs: gradient towards down-right (y grows downwards) or up-left.
            let same_sign = (gxk > 0.0) == (gyk > 0.0);
            let d1 = if same_sign { se } else { sw };
            let d2 = if same_sign { nw } else { ne };
            let a1 = if vertical { south } else { d1 };
            let a2 = if vertical { north } else { d2 };
            let n1 = if horizontal { east } else { a1 };
            let n2 = if horizontal { west } else { a2 };
            // Zero, negative or NaN strength never survives.
            let keep = (v > 0.0) & (v >= n1) & (v >= n2);
            o[k] = if keep { v } else { 0.0 };
        }
    }
}

/// Three rows of an edge map in flight, for [`stream_sectors`].
#[derive(Clone, Debug, Default)]
pub(crate) struct NmsRing {
    strength: [Vec<f32>; 3],
    gx: [Vec<f32>; 3],
    gy: [Vec<f32>; 3],
}

/// [`non_max_suppression_into`] of a `w × h` edge map that `produce(y, strength, gx, gy)`
/// writes row by row (each slice `w` long), into `out` (resized). Each row is thinned as
/// soon as the row below it exists, so only three rows of the map are ever kept (in L1)
/// instead of three whole planes written and read back; the result is the same. Inlined, so
/// that `produce` is compiled into its caller (an AVX2 copy, say).
#[inline(always)]
pub(crate) fn stream_sectors(
    w: usize,
    h: usize,
    ring: &mut NmsRing,
    mut produce: impl FnMut(usize, &mut [f32], &mut [f32], &mut [f32]),
    out: &mut Plane<f32>,
) {
    crate::edges::fit(out, w, h, 0.0);
    if w < 3 || h < 3 {
        out.data_mut().fill(0.0);
        return;
    }
    for v in ring
        .strength
        .iter_mut()
        .chain(&mut ring.gx)
        .chain(&mut ring.gy)
    {
        v.resize(w, 0.0);
    }
    out.row_mut(0).fill(0.0);
    out.row_mut(h - 1).fill(0.0);
    for y in 0..h {
        let k = y % 3;
        produce(y, &mut ring.strength[k], &mut ring.gx[k], &mut ring.gy[k]);
        if y >= 2 {
            let (up, mid) = ((y - 2) % 3, (y - 1) % 3);
            let s = &ring.strength;
            sector_row(
                [&s[up], &s[mid], &s[k]],
                &ring.gx[mid],
                &ring.gy[mid],
                out.row_mut(y - 1),
            );
        }
    }
}

/// [`NmsMode::Interpolated`] on a map of at least 3×3, `out` already zeroed and sized.
fn interpolated(map: &EdgeMap, out: &mut Plane<f32>) {
    let (w, h) = map.strength.dims();
    let s = map.strength.data();
    for y in 1..h - 1 {
        let gx_row = map.gx.row(y);
        let gy_row = map.gy.row(y);
        let out_row = out.row_mut(y);
        for x in 1..w - 1 {
            let i = y * w + x;
            let v = s[i];
            if v <= 0.0 {
                continue;
            }
            let (gx, gy) = (gx_row[x], gy_row[x]);
            let (ax, ay) = (gx.abs(), gy.abs());
            if !(ax > 0.0 || ay > 0.0) {
                continue; // no direction (or NaN): not a ridge
            }
            // Offsets of the axis neighbour and the diagonal one on the forward side.
            let step_x: isize = if gx < 0.0 { -1 } else { 1 };
            let step_y: isize = if gy < 0.0 { -(w as isize) } else { w as isize };
            let (axis, diagonal, r) = if ax >= ay {
                (step_x, step_x + step_y, ay / ax)
            } else {
                (step_y, step_x + step_y, ax / ay)
            };
            let at = |offset: isize| s[i.wrapping_add_signed(offset)];
            let forward = (1.0 - r) * at(axis) + r * at(diagonal);
            let backward = (1.0 - r) * at(-axis) + r * at(-diagonal);
            if v > forward && v >= backward {
                out_row[x] = v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map_from(strength: Plane<f32>, gx: f32, gy: f32) -> EdgeMap {
        let (w, h) = strength.dims();
        EdgeMap {
            strength,
            gx: Plane::filled(w, h, gx),
            gy: Plane::filled(w, h, gy),
        }
    }

    /// Slow obvious reference: the sector from `atan2` in degrees, as imageproc does.
    fn nms_reference(map: &EdgeMap) -> Plane<f32> {
        let (w, h) = map.strength.dims();
        let s = |x: usize, y: usize| map.strength.get(x, y);
        Plane::from_fn(w, h, |x, y| {
            if x == 0 || y == 0 || x + 1 >= w || y + 1 >= h {
                return 0.0;
            }
            let mut angle = map.gy.get(x, y).atan2(map.gx.get(x, y)).to_degrees();
            if angle < 0.0 {
                angle += 180.0;
            }
            let (a, b) = if !(22.5..157.5).contains(&angle) {
                (s(x - 1, y), s(x + 1, y))
            } else if angle < 67.5 {
                (s(x + 1, y + 1), s(x - 1, y - 1))
            } else if angle < 112.5 {
                (s(x, y - 1), s(x, y + 1))
            } else {
                (s(x - 1, y + 1), s(x + 1, y - 1))
            };
            let v = s(x, y);
            if v > 0.0 && v >= a && v >= b { v } else { 0.0 }
        })
    }

    #[test]
    fn keeps_a_horizontal_ridge_under_a_vertical_gradient() {
        let strength = Plane::from_fn(4, 5, |_, y| [0.5, 3.0, 7.0, 3.0, 0.5][y]);
        let thin = non_max_suppression(&map_from(strength, 0.0, -2.0));
        assert_eq!(thin.data().iter().filter(|&&v| v != 0.0).count(), 2);
        assert_eq!(thin.row(2), &[0.0, 7.0, 7.0, 0.0]);
    }

    #[test]
    fn diagonal_gradient_compares_diagonal_neighbours() {
        // Strength grows along the anti-diagonal; gradient (1, 1) compares (x±1, y±1).
        #[rustfmt::skip]
        let strength = Plane::from_vec(3, 3, vec![
            9.0, 1.0, 1.0,
            1.0, 5.0, 1.0,
            1.0, 1.0, 1.0,
        ]).unwrap();
        let thin = non_max_suppression(&map_from(strength.clone(), 1.0, 1.0));
        assert_eq!(thin.get(1, 1), 0.0, "(0,0) is stronger along the gradient");
        // With gradient (1, -1) the comparison is with (0,2) and (2,0): the centre survives.
        let thin = non_max_suppression(&map_from(strength, 1.0, -1.0));
        assert_eq!(thin.get(1, 1), 5.0);
    }

    #[test]
    fn ties_are_kept_and_frame_is_zero() {
        let strength = Plane::filled(4, 4, 2.0);
        let thin = non_max_suppression(&map_from(strength, 1.0, 0.0));
        #[rustfmt::skip]
        let expected = vec![
            0.0, 0.0, 0.0, 0.0,
            0.0, 2.0, 2.0, 0.0,
            0.0, 2.0, 2.0, 0.0,
            0.0, 0.0, 0.0, 0.0,
        ];
        assert_eq!(thin.data(), expected.as_slice());
    }

    #[test]
    fn interpolated_mode_thins_plateaus_and_follows_oblique_gradients() {
        // A two-pixel-wide plateau across a horizontal gradient: one column survives.
        let strength = Plane::from_fn(6, 3, |x, _| [1.0, 2.0, 6.0, 6.0, 2.0, 1.0][x]);
        let mut thin = Plane::new(0, 0);
        non_max_suppression_with(
            &map_from(strength, 1.0, 0.0),
            NmsMode::Interpolated,
            &mut thin,
        );
        assert_eq!(thin.row(1), &[0.0, 0.0, 0.0, 6.0, 0.0, 0.0]);
        // Gradient (2, 1): forward point between (x+1, y) and (x+1, y+1) with weight 1/2.
        #[rustfmt::skip]
        let strength = Plane::from_vec(3, 3, vec![
            4.0, 0.0, 0.0,
            0.0, 5.0, 4.0,
            0.0, 0.0, 7.0,
        ]).unwrap();
        let mut map = map_from(strength, 2.0, 1.0);
        non_max_suppression_with(&map, NmsMode::Interpolated, &mut thin);
        assert_eq!(thin.get(1, 1), 0.0, "forward (4 + 7) / 2 = 5.5 beats 5");
        map.strength.set(2, 2, 5.0);
        non_max_suppression_with(&map, NmsMode::Interpolated, &mut thin);
        assert_eq!(thin.get(1, 1), 5.0, "forward 4.5, backward (0 + 4) / 2 = 2");
        // The sector mode compares with (2, 2) and (0, 0) only (angle 26.6° is diagonal).
        non_max_suppression_with(&map, NmsMode::Sectors, &mut thin);
        assert_eq!(thin.get(1, 1), 5.0);
    }

    #[test]
    fn tiny_planes_do_not_panic() {
        for (w, h) in [(0, 0), (1, 1), (2, 5), (5, 2)] {
            let thin = non_max_suppression(&EdgeMap::new(w, h));
            assert_eq!(thin.dims(), (w, h));
        }
    }

    #[test]
    fn matches_atan2_reference_on_random_maps() {
        // Small xorshift so the test needs no extra crate; fixed seed.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..20 {
            let (w, h) = (17, 13);
            // Integer gradients as Sobel gives them, magnitudes from a few levels (many ties).
            let gx = Plane::from_fn(w, h, |_, _| (next() % 41) as f32 - 20.0);
            let gy = Plane::from_fn(w, h, |_, _| (next() % 41) as f32 - 20.0);
            let strength = Plane::from_fn(w, h, |_, _| (next() % 6) as f32);
            let map = EdgeMap { strength, gx, gy };
            assert_eq!(non_max_suppression(&map), nms_reference(&map));
        }
    }
}
