//! Exact Euclidean distance transform with its feature transform (Felzenszwalb–Huttenlocher).
//!
//! For every pixel of a mask, the squared Euclidean distance to the nearest nonzero ("feature")
//! pixel, as an exact integer, and which feature pixel that is: what
//! `scipy.ndimage.distance_transform_edt(mask == 0, return_indices=True)` computes (scipy
//! measures the distance of each nonzero pixel of its input to the nearest zero, so its input is
//! our mask's complement). Pixel `(x, y)` sits at the integer point `(x, y)`.
//!
//! # How
//! Separable, linear time (Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled
//! Functions", 2012). First, per column, the nearest feature row above and below every pixel
//! (two scans over the rows, so the inner loops run along contiguous rows); then, per row,
//! the lower envelope of the parabolas `(x - q)² + g(q)²`, `g(q)` the column distance at column
//! `q`, evaluated at every `x`. Everything is computed in integers, the envelope's
//! breakpoints included (as exact fractions compared by cross multiplication), so the result
//! is exact, not rounded as OpenCV's mask-based approximations are.
//!
//! Ties: when several feature pixels are equally near, the feature transform names the one
//! with the smallest column, and of those the smallest row (the column pass keeps the upper
//! of two equally near rows; the row pass keeps the earlier parabola at a breakpoint). The
//! rule decides, for example, which wall of a corridor the medial axis's pixels call
//! nearest; `tests::ties_go_to_the_smallest_column_then_row` pins it.

use crate::error::{Error, Result};
use crate::plane::Plane;

/// `nearest` value of a pixel when the mask has no feature pixel at all.
pub const NO_FEATURE: u32 = u32::MAX;

/// `squared` value of a pixel when the mask has no feature pixel at all.
pub const NO_DISTANCE: u32 = u32::MAX;

/// Column "nearest feature row" of a column without any feature: so far above every row that
/// its distance wins no comparison (and its square, 2^58, still fits an `i64`).
const NONE_ROW: i32 = -(1 << 29);

/// The largest side the transform accepts (squared distances must fit a `u32`).
pub const MAX_SIDE: usize = 1 << 15;

/// A pixel position.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Pixel {
    /// Column.
    pub x: u32,
    /// Row.
    pub y: u32,
}

/// The distance transform of a mask: exact squared distances and the nearest feature pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceField {
    /// Squared Euclidean distance (in pixels²) from each pixel to the nearest nonzero mask
    /// pixel; 0 on feature pixels; [`NO_DISTANCE`] everywhere when the mask is all zero.
    pub squared: Plane<u32>,
    /// Row-major index `y * width + x` of that nearest feature pixel (the feature transform);
    /// [`NO_FEATURE`] everywhere when the mask is all zero.
    pub nearest: Plane<u32>,
}

impl DistanceField {
    /// An empty field, for [`distance_transform_into`] to fill.
    pub fn new() -> Self {
        DistanceField {
            squared: Plane::new(0, 0),
            nearest: Plane::new(0, 0),
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.squared.width()
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.squared.height()
    }

    /// The Euclidean distance at `(x, y)` in pixels (`f32::INFINITY` when there is no
    /// feature). Panics when out of range (a caller bug).
    #[track_caller]
    pub fn distance(&self, x: usize, y: usize) -> f32 {
        match self.squared.get(x, y) {
            NO_DISTANCE => f32::INFINITY,
            d => (d as f32).sqrt(),
        }
    }

    /// The feature pixel nearest to `(x, y)`, `None` when the mask has none. Panics when out
    /// of range (a caller bug).
    #[track_caller]
    pub fn nearest(&self, x: usize, y: usize) -> Option<Pixel> {
        let i = self.nearest.get(x, y);
        let w = self.width() as u32;
        (i != NO_FEATURE).then(|| Pixel { x: i % w, y: i / w })
    }
}

impl Default for DistanceField {
    fn default() -> Self {
        Self::new()
    }
}

/// Buffers [`distance_transform_into`] reuses from frame to frame.
#[derive(Clone, Debug, Default)]
pub struct DistanceWorkspace {
    /// Per pixel, the row of the nearest feature in its column ([`NONE_ROW`] when none).
    rows: Vec<i32>,
    /// The lower envelope of the current row.
    env: Vec<Parabola>,
}

impl DistanceWorkspace {
    /// An empty workspace (buffers grow on first use).
    pub fn new() -> Self {
        Self::default()
    }
}

/// The exact Euclidean distance transform of `mask` (nonzero = feature) with its feature
/// transform (see the module docs).
///
/// ```
/// use wavegate::Plane;
/// use wavegate::robot::distance_transform;
/// let mut mask = Plane::<u8>::new(7, 5);
/// mask.set(1, 1, 255);
/// let field = distance_transform(&mask)?;
/// assert_eq!(field.squared.get(4, 3), 3 * 3 + 2 * 2);
/// assert_eq!(field.nearest(6, 4).map(|p| (p.x, p.y)), Some((1, 1)));
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn distance_transform(mask: &Plane<u8>) -> Result<DistanceField> {
    let mut out = DistanceField::new();
    distance_transform_into(mask, &mut DistanceWorkspace::new(), &mut out)?;
    Ok(out)
}

/// [`distance_transform`] into caller-kept buffers (`out` takes the mask's size); allocates
/// nothing once the buffers have grown to the frame size.
pub fn distance_transform_into(
    mask: &Plane<u8>,
    ws: &mut DistanceWorkspace,
    out: &mut DistanceField,
) -> Result<()> {
    let (w, h) = mask.dims();
    if w > MAX_SIDE || h > MAX_SIDE {
        return Err(Error::Shape {
            what: "distance transform mask",
            expected: format!("at most {MAX_SIDE} pixels a side"),
            got: format!("{w}x{h}"),
        });
    }
    for p in [&mut out.squared, &mut out.nearest] {
        if p.dims() != (w, h) {
            p.reshape(w, h, 0);
        }
    }
    if w == 0 || h == 0 {
        return Ok(());
    }
    ws.rows.resize(w * h, NONE_ROW);
    column_pass(mask, &mut ws.rows, w, h);
    ws.env.resize(w, Parabola::default());
    for y in 0..h {
        let rows = &ws.rows[y * w..(y + 1) * w];
        row_pass(
            y,
            w,
            rows,
            &mut ws.env,
            out.squared.row_mut(y),
            out.nearest.row_mut(y),
        );
    }
    Ok(())
}

/// Per column, the row of the nearest feature pixel (forward scan, then backward), walking
/// whole rows so that the loops vectorise.
fn column_pass(mask: &Plane<u8>, rows: &mut [i32], w: usize, h: usize) {
    {
        let (first, m) = (&mut rows[..w], mask.row(0));
        for (r, &v) in first.iter_mut().zip(m) {
            *r = if v != 0 { 0 } else { NONE_ROW };
        }
    }
    for y in 1..h {
        let (above, here) = rows[(y - 1) * w..(y + 1) * w].split_at_mut(w);
        let m = mask.row(y);
        let yi = y as i32;
        for ((r, &a), &v) in here.iter_mut().zip(above.iter()).zip(m) {
            *r = if v != 0 { yi } else { a };
        }
    }
    for y in (0..h - 1).rev() {
        let (here, below) = rows[y * w..(y + 2) * w].split_at_mut(w);
        let yi = y as i32;
        for (r, &b) in here.iter_mut().zip(below.iter()) {
            // `*r <= y` (from the forward scan, or NONE_ROW); `b` is the final value below.
            let up = yi - *r;
            let down = (b - yi).abs();
            *r = if down < up { b } else { *r };
        }
    }
}

/// One parabola of a row's lower envelope.
#[derive(Clone, Copy, Debug, Default)]
struct Parabola {
    /// Its column.
    q: i64,
    /// `g(q)² + q²`: the parabola is `x² − 2qx + h`.
    h: i64,
    /// Where it starts being the lowest, as the fraction `zn / zd` (`zd > 0`).
    zn: i64,
    /// See `zn`.
    zd: i64,
    /// Row-major index of the column's nearest feature pixel.
    feature: u32,
}

/// One row of the second pass: the lower envelope of the column parabolas, evaluated.
///
/// Breakpoints are kept as exact fractions and compared by cross multiplication in `i64`
/// (numerators below 2^32, denominators below 2^17), so no division and no rounding is
/// involved. Each parabola carries what the evaluation needs, so the hot loops touch one
/// array.
fn row_pass(
    y: usize,
    w: usize,
    rows: &[i32],
    env: &mut [Parabola],
    squared: &mut [u32],
    nearest: &mut [u32],
) {
    let yi = y as i64;
    let wu = w as u32;
    let mut k = 0usize; // parabolas in the envelope
    for (q, &r) in rows.iter().enumerate().take(w) {
        if r == NONE_ROW {
            continue;
        }
        let g = yi - i64::from(r);
        let qi = q as i64;
        let mut next = Parabola {
            q: qi,
            h: g * g + qi * qi,
            zn: 0,
            zd: 1,
            feature: r as u32 * wu + q as u32,
        };
        // Pop the parabolas the new one hides: where it meets the last one is at or before
        // where that one starts. The first parabola starts at −∞ and is never popped.
        while k > 0 {
            let last = env[k - 1];
            next.zn = next.h - last.h;
            next.zd = 2 * (qi - last.q);
            if k > 1 && next.zn * last.zd <= last.zn * next.zd {
                k -= 1;
            } else {
                break;
            }
        }
        env[k] = next;
        k += 1;
    }
    if k == 0 {
        squared.fill(NO_DISTANCE);
        nearest.fill(NO_FEATURE);
        return;
    }
    let env = &env[..k];
    let mut j = 0usize;
    let mut cur = env[0];
    for (x, (s, n)) in squared.iter_mut().zip(nearest.iter_mut()).enumerate() {
        let xi = x as i64;
        // Parabola j + 1 takes over once x is past its start zn / zd.
        while j + 1 < k && env[j + 1].zn < xi * env[j + 1].zd {
            j += 1;
            cur = env[j];
        }
        // (x − q)² + g² = x² − 2qx + h; at most 2 · (2^15)² = 2^31 < u32::MAX.
        *s = (xi * xi - 2 * cur.q * xi + cur.h) as u32;
        *n = cur.feature;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Slow obvious reference: every pixel against every feature pixel.
    fn brute(mask: &Plane<u8>) -> Plane<u32> {
        let (w, h) = mask.dims();
        let features: Vec<(i64, i64)> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| mask.get(x, y) != 0)
            .map(|(x, y)| (x as i64, y as i64))
            .collect();
        Plane::from_fn(w, h, |x, y| {
            features
                .iter()
                .map(|&(fx, fy)| ((fx - x as i64).pow(2) + (fy - y as i64).pow(2)) as u32)
                .min()
                .unwrap_or(NO_DISTANCE)
        })
    }

    fn check(mask: &Plane<u8>) {
        let field = distance_transform(mask).unwrap();
        let want = brute(mask);
        assert_eq!(field.squared, want);
        let (w, h) = mask.dims();
        for y in 0..h {
            for x in 0..w {
                match field.nearest(x, y) {
                    None => assert_eq!(want.get(x, y), NO_DISTANCE),
                    Some(p) => {
                        assert_ne!(mask.get(p.x as usize, p.y as usize), 0, "not a feature");
                        let d = (p.x as i64 - x as i64).pow(2) + (p.y as i64 - y as i64).pow(2);
                        assert_eq!(d as u32, want.get(x, y), "nearest of ({x}, {y})");
                    }
                }
            }
        }
    }

    /// A `w × h` mask with about `density` % obstacle pixels, from a xorshift seeded by
    /// `seed`.
    fn random_mask(w: usize, h: usize, density: u32, seed: u64) -> Plane<u8> {
        let mut state = seed | 1;
        Plane::from_fn(w, h, |_, _| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            if (state % 100) < u64::from(density) {
                255
            } else {
                0
            }
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]
        #[test]
        fn equals_brute_force(w in 1usize..24, h in 1usize..24, density in 0u32..=100,
                              seed in any::<u64>()) {
            let mask = random_mask(w, h, density, seed);
            check(&mask);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]
        #[test]
        fn ties_go_to_the_smallest_column_then_row(w in 1usize..20, h in 1usize..20,
                                                   density in 1u32..=30, seed in any::<u64>()) {
            let mask = random_mask(w, h, density, seed);
            let field = distance_transform(&mask).unwrap();
            for y in 0..h {
                for x in 0..w {
                    // Slow reference: every feature at the least distance, (column, row) least.
                    let mut best: Option<(i64, u32, u32)> = None;
                    for fy in 0..h {
                        for fx in 0..w {
                            if mask.get(fx, fy) == 0 {
                                continue;
                            }
                            let d = (fx as i64 - x as i64).pow(2) + (fy as i64 - y as i64).pow(2);
                            let key = (d, fx as u32, fy as u32);
                            if best.is_none_or(|b| key < b) {
                                best = Some(key);
                            }
                        }
                    }
                    let want = best.map(|(_, fx, fy)| Pixel { x: fx, y: fy });
                    prop_assert_eq!(field.nearest(x, y), want, "at ({}, {})", x, y);
                }
            }
        }
    }

    #[test]
    fn a_corridor_axis_names_the_left_wall() {
        // Walls at x = 2 and x = 8: the axis x = 5 is equally near both; the left wins.
        let mask = Plane::from_fn(11, 5, |x, _| u8::from(x == 2 || x == 8));
        let field = distance_transform(&mask).unwrap();
        for y in 0..5 {
            assert_eq!(field.nearest(5, y), Some(Pixel { x: 2, y: y as u32 }));
        }
    }

    #[test]
    fn tiny_empty_and_full_masks() {
        for (w, h) in [(1, 1), (1, 9), (9, 1), (3, 2), (17, 11)] {
            check(&Plane::new(w, h));
            check(&Plane::filled(w, h, 1));
            let empty = distance_transform(&Plane::new(w, h)).unwrap();
            assert!(empty.squared.data().iter().all(|&d| d == NO_DISTANCE));
            assert!(empty.nearest.data().iter().all(|&i| i == NO_FEATURE));
            assert_eq!(empty.distance(0, 0), f32::INFINITY);
        }
        let zero = distance_transform(&Plane::new(0, 5)).unwrap();
        assert_eq!(zero.squared.dims(), (0, 5));
    }

    #[test]
    fn known_shapes() {
        // One pixel: the squared distance is the squared radius from it.
        let mut dot = Plane::<u8>::new(31, 21);
        dot.set(12, 7, 1);
        let f = distance_transform(&dot).unwrap();
        for y in 0..21 {
            for x in 0..31 {
                let want = (x as i64 - 12).pow(2) + (y as i64 - 7).pow(2);
                assert_eq!(i64::from(f.squared.get(x, y)), want);
                assert_eq!(f.nearest(x, y), Some(Pixel { x: 12, y: 7 }));
            }
        }
        // A vertical line: the horizontal distance, nearest pixel on the same row.
        let line = Plane::from_fn(40, 9, |x, _| u8::from(x == 25));
        let f = distance_transform(&line).unwrap();
        for y in 0..9 {
            for x in 0..40 {
                assert_eq!(f.distance(x, y), (x as f32 - 25.0).abs());
                assert_eq!(f.nearest(x, y), Some(Pixel { x: 25, y: y as u32 }));
            }
        }
        // The border of a square: inside, the distance to the closest side.
        let square = Plane::from_fn(21, 21, |x, y| {
            u8::from(x == 0 || y == 0 || x == 20 || y == 20)
        });
        let f = distance_transform(&square).unwrap();
        for y in 0..21usize {
            for x in 0..21usize {
                let want = x.min(y).min(20 - x).min(20 - y);
                assert_eq!(f.squared.get(x, y) as usize, want * want);
            }
        }
    }

    #[test]
    fn into_reuses_buffers_across_sizes() {
        let mut ws = DistanceWorkspace::new();
        let mut out = DistanceField::new();
        for (w, h, seed) in [(30, 20, 1u32), (7, 3, 2), (30, 20, 3), (1, 1, 4)] {
            let mut s = seed;
            let mask = Plane::from_fn(w, h, |_, _| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                u8::from(s >> 28 == 0)
            });
            distance_transform_into(&mask, &mut ws, &mut out).unwrap();
            assert_eq!(out, distance_transform(&mask).unwrap());
            assert_eq!(out.squared, brute(&mask));
        }
    }

    #[test]
    fn oversized_masks_are_refused() {
        let mask = Plane::<u8>::new(MAX_SIDE + 1, 1);
        assert!(distance_transform(&mask).is_err());
    }
}
