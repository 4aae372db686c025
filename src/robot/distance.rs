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
//! Functions", 2012). First, per column, the nearest feature row at or below every pixel
//! (one scan from the bottom row up, whole rows at a time in 16-bit lanes); then one scan
//! from the top down that carries the nearest feature row above in a one-row buffer, gives
//! each column's distance `g(q)` for the row, and at once (while the row is in L1) runs the
//! row pass: the lower envelope of the parabolas `(x - q)² + g(q)²`, evaluated at every `x`.
//! The envelope is Meijster, Roerdink & Hesselink's integer form of it ("A general algorithm
//! for computing distance transforms in linear time", 2000): each parabola's first integer
//! column, by one exact integer division. Everything is computed in integers, so the result
//! is exact, not rounded as OpenCV's mask-based approximations are.
//! [`distance_transform_squared_into`] skips the feature transform, and
//! [`DistanceField::nearest_in`] finds the nearest feature of one pixel from the squared
//! distances and the mask instead (the same pixel, in `O(distance)`).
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

    /// Whether `nearest` holds the feature transform (false after
    /// [`distance_transform_squared_into`], which leaves it empty).
    pub fn has_features(&self) -> bool {
        self.nearest.dims() == self.squared.dims()
    }

    /// The same pixel as [`DistanceField::nearest`], found from `squared` and the `mask` the
    /// field was computed from, without the feature transform: the feature pixels at the
    /// squared distance `d²` of `(x, y)` lie on the circle of that radius, and are tried
    /// column by column from the left, the upper first (the module's tie rule). `O(√d²)`.
    /// `None` when the mask has no feature (or is not the field's mask). Panics when out of
    /// range (a caller bug).
    #[track_caller]
    pub fn nearest_in(&self, mask: &Plane<u8>, x: usize, y: usize) -> Option<Pixel> {
        let d2 = self.squared.get(x, y);
        let (w, h) = mask.dims();
        if d2 == NO_DISTANCE || (w, h) != self.squared.dims() {
            return None;
        }
        let r = isqrt(d2);
        let (lo, hi) = (x.saturating_sub(r as usize), (x + r as usize).min(w - 1));
        for fx in lo..=hi {
            let dx = fx.abs_diff(x) as u32;
            let rest = d2 - dx * dx;
            let dy = isqrt(rest);
            if dy * dy != rest {
                continue;
            }
            let dy = dy as usize;
            for fy in [y.checked_sub(dy), Some(y + dy).filter(|&v| v < h)]
                .into_iter()
                .flatten()
            {
                if mask.get(fx, fy) != 0 {
                    return Some(Pixel {
                        x: fx as u32,
                        y: fy as u32,
                    });
                }
            }
        }
        None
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
    /// Per pixel, the row of the nearest feature at or below it in its column
    /// ([`NONE_BELOW`] when none): the bottom-up scan.
    below: Vec<u16>,
    /// Per column, the row of the nearest feature at or above the current row
    /// ([`NONE_ABOVE`] when none), carried down the top-down scan.
    above: Vec<u16>,
    /// Per column of the current row, the distance to the column's nearest feature
    /// (at least [`NONE_ABOVE`] when the column has none).
    g: Vec<u16>,
    /// Per column of the current row, the row of that feature (feature transform only).
    row_of: Vec<u16>,
    /// The current row's lower envelope: the parabolas' columns,
    env_q: Vec<u32>,
    /// their `q² + g²`,
    env_h: Vec<u32>,
    /// and the first column where each is the lowest (strictly increasing, the first 0).
    env_t: Vec<u32>,
}

impl DistanceWorkspace {
    /// An empty workspace (buffers grow on first use).
    pub fn new() -> Self {
        Self::default()
    }
}

/// `⌊√v⌋`, exactly: the `f64` square root is correctly rounded, and for `v < 2^32` no
/// non-square's root rounds up to the next integer.
fn isqrt(v: u32) -> u32 {
    f64::from(v).sqrt() as u32
}

/// Row of "no feature at or below" in the bottom-up scan: `NONE_BELOW − y ≥ 2^15` exceeds
/// every real distance (rows are below [`MAX_SIDE`] = 2^15).
const NONE_BELOW: u16 = u16::MAX;

/// Row of "no feature at or above" in the top-down scan: `y − NONE_ABOVE` (wrapping) is
/// `y + 2^15`, again above every real distance.
const NONE_ABOVE: u16 = 1 << 15;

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
    transform::<true>(mask, ws, out)
}

/// The squared distances of [`distance_transform_into`] alone, without the feature
/// transform: `out.squared` as there, `out.nearest` left empty (0 × 0, so
/// [`DistanceField::nearest`] must not be called; [`DistanceField::nearest_in`] finds the
/// same pixel from the mask). Cheaper: no feature index per pixel to compute and write.
pub fn distance_transform_squared_into(
    mask: &Plane<u8>,
    ws: &mut DistanceWorkspace,
    out: &mut DistanceField,
) -> Result<()> {
    transform::<false>(mask, ws, out)
}

fn transform<const FEATURES: bool>(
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
    if out.squared.dims() != (w, h) {
        out.squared.reshape(w, h, 0);
    }
    let nearest_dims = if FEATURES { (w, h) } else { (0, 0) };
    if out.nearest.dims() != nearest_dims {
        out.nearest.reshape(nearest_dims.0, nearest_dims.1, 0);
    }
    if w == 0 || h == 0 {
        return Ok(());
    }
    bottom_up(mask, &mut ws.below, w, h);
    ws.above.clear();
    ws.above.resize(w, NONE_ABOVE);
    ws.g.resize(w, 0);
    if FEATURES {
        ws.row_of.resize(w, 0);
    }
    for env in [&mut ws.env_q, &mut ws.env_h, &mut ws.env_t] {
        env.resize(w, 0);
    }
    for y in 0..h {
        let below = &ws.below[y * w..(y + 1) * w];
        column_step::<FEATURES>(
            y,
            mask.row(y),
            below,
            &mut ws.above,
            &mut ws.g,
            &mut ws.row_of,
        );
        let nearest = if FEATURES {
            out.nearest.row_mut(y)
        } else {
            &mut []
        };
        row_pass::<FEATURES>(
            w,
            &ws.g,
            &ws.row_of,
            [&mut ws.env_q, &mut ws.env_h, &mut ws.env_t],
            out.squared.row_mut(y),
            nearest,
        );
    }
    Ok(())
}

/// Per pixel, the row of the nearest feature at or below it in its column: one scan from
/// the bottom row up, whole rows at a time (16-bit lanes, so that it vectorises wide).
fn bottom_up(mask: &Plane<u8>, below: &mut Vec<u16>, w: usize, h: usize) {
    below.resize(w * h, 0);
    let last = (h - 1) as u16;
    for (b, &m) in below[(h - 1) * w..].iter_mut().zip(mask.row(h - 1)) {
        *b = if m != 0 { last } else { NONE_BELOW };
    }
    for y in (0..h - 1).rev() {
        let (here, under) = below[y * w..(y + 2) * w].split_at_mut(w);
        let yv = y as u16;
        for ((b, &u), &m) in here.iter_mut().zip(under.iter()).zip(mask.row(y)) {
            *b = if m != 0 { yv } else { u };
        }
    }
}

/// Row `y` of the top-down scan: carries `above` down one row and gives, per column, the
/// distance `g` to the column's nearest feature (the upper one of two equally near) and, for
/// the feature transform, its row.
fn column_step<const FEATURES: bool>(
    y: usize,
    mask: &[u8],
    below: &[u16],
    above: &mut [u16],
    g: &mut [u16],
    row_of: &mut [u16],
) {
    let yv = y as u16;
    if FEATURES {
        let it = mask.iter().zip(below).zip(above.iter_mut());
        for ((((&m, &b), a), g), r) in it.zip(g.iter_mut()).zip(row_of.iter_mut()) {
            *a = if m != 0 { yv } else { *a };
            let (up, down) = (yv.wrapping_sub(*a), b.wrapping_sub(yv));
            *g = up.min(down);
            *r = if down < up { b } else { *a };
        }
    } else {
        let it = mask.iter().zip(below).zip(above.iter_mut());
        for (((&m, &b), a), g) in it.zip(g.iter_mut()) {
            *a = if m != 0 { yv } else { *a };
            *g = yv.wrapping_sub(*a).min(b.wrapping_sub(yv));
        }
    }
}

/// One row of the second pass: `d²(x) = min over q of (x − q)² + g(q)²` at every `x` of the
/// row and (feature transform) the smallest such `q`, from the lower envelope of the
/// parabolas ([`envelope`]).
fn row_pass<const FEATURES: bool>(
    w: usize,
    g: &[u16],
    row_of: &[u16],
    [env_q, env_h, env_t]: [&mut Vec<u32>; 3],
    squared: &mut [u32],
    nearest: &mut [u32],
) {
    let (env_q, env_h, env_t) = (&mut env_q[..w], &mut env_h[..w], &mut env_t[..w]);
    let k = envelope(w, g, env_q, env_h, env_t);
    if k == 0 {
        squared.fill(NO_DISTANCE);
        nearest.fill(NO_FEATURE);
        return;
    }
    evaluate::<FEATURES>(
        w,
        row_of,
        (&env_q[..k], &env_h[..k], &env_t[..k]),
        squared,
        nearest,
    );
}

/// The lower envelope of the row's parabolas `(x − q)² + g(q)² = x² − 2qx + h(q)`,
/// `h = q² + g²` (Meijster, Roerdink & Hesselink's integer form): returns how many, in
/// `env_q` (columns), `env_h` (`h`) and `env_t` (the first column where each is the lowest,
/// strictly increasing, the first 0).
///
/// A parabola `q` meets the envelope's last one `s` at `σ = (h(q) − h(s)) / 2(q − s)` and
/// is the lower after it; it starts at the integer `⌊σ⌋ + 1`, so at a tie the earlier
/// (smaller) column keeps the pixel. When `σ` is before the last one's start `t`
/// (`h(q) − h(s) < 2t(q − s)`), `q` is strictly lower than `s` wherever `s` is the lowest,
/// and `s` is popped. All of it in `i32`: with sides below 2^15, `h` and `2t(q − s)` stay
/// below 2^31, and the division is of non-negative integers (`h(q) − h(s) ≥ 2t(q − s) ≥ 0`
/// once the hidden parabolas are popped).
fn envelope(w: usize, g: &[u16], env_q: &mut [u32], env_h: &mut [u32], env_t: &mut [u32]) -> usize {
    let mut k = 0usize;
    for (q, &gq) in g.iter().enumerate() {
        if gq >= NONE_ABOVE {
            continue;
        }
        let q = q as i32;
        let hq = q * q + i32::from(gq) * i32::from(gq);
        while k > 0 {
            let (s, hs, t) = (
                env_q[k - 1] as i32,
                env_h[k - 1] as i32,
                env_t[k - 1] as i32,
            );
            let (num, den) = (hq - hs, 2 * (q - s));
            if num < t * den {
                k -= 1;
                continue;
            }
            let start = num as u32 / den as u32 + 1;
            if (start as usize) < w {
                env_q[k] = q as u32;
                env_h[k] = hq as u32;
                env_t[k] = start;
                k += 1;
            }
            break;
        }
        if k == 0 {
            env_q[0] = q as u32;
            env_h[0] = hq as u32;
            env_t[0] = 0;
            k = 1;
        }
    }
    k
}

/// The envelope evaluated on the row.
fn evaluate<const FEATURES: bool>(
    w: usize,
    row_of: &[u16],
    (env_q, env_h, env_t): (&[u32], &[u32], &[u32]),
    squared: &mut [u32],
    nearest: &mut [u32],
) {
    let k = env_q.len();
    let wu = w as u32;
    for j in 0..k {
        let from = env_t[j] as usize;
        let to = if j + 1 < k { env_t[j + 1] as usize } else { w };
        let (q, h) = (env_q[j], env_h[j]);
        for (x, s) in (from as u32..).zip(&mut squared[from..to]) {
            // x² − 2qx + h = (x − q)² + g² ≤ 2 · (2^15 − 1)² < 2^31: wrapping is exact.
            *s = x.wrapping_mul(x).wrapping_sub(2 * q * x).wrapping_add(h);
        }
        if FEATURES {
            nearest[from..to].fill(u32::from(row_of[q as usize]) * wu + q);
        }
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

    /// Masks of every kind the passes branch on: empty rows and columns, single lines,
    /// blocks, sizes across the 16-bit sentinels' and the vector loops' edges.
    fn shaped_mask(w: usize, h: usize, density: u32, kind: u8, seed: u64) -> Plane<u8> {
        let base = random_mask(w, h, density, seed);
        Plane::from_fn(w, h, |x, y| {
            let on = base.get(x, y) != 0;
            let keep = match kind % 6 {
                0 => on,
                1 => on && x % 5 == 2, // most columns empty
                2 => on && y % 7 == 3, // most rows empty
                3 => on && (x + 2 * y) % 11 == 0,
                4 => on && x < w / 3 && y > h / 2, // one corner only
                _ => (x == w / 2) || on && y == 0, // a wall and a sparse top row
            };
            if keep { 255 } else { 0 }
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]
        #[test]
        fn both_outputs_equal_brute_force_on_shaped_masks(
            w in 1usize..70, h in 1usize..40, density in 0u32..=100, kind in 0u8..6,
            seed in any::<u64>(), transpose in any::<bool>(),
        ) {
            let (w, h) = if transpose { (h, w) } else { (w, h) };
            let mask = shaped_mask(w, h, density, kind, seed);
            check(&mask);
            // The squared-only transform: the same distances, and nearest_in finds the
            // same pixel as the feature transform.
            let full = distance_transform(&mask).unwrap();
            let mut ws = DistanceWorkspace::new();
            let mut out = DistanceField::new();
            distance_transform_squared_into(&mask, &mut ws, &mut out).unwrap();
            prop_assert_eq!(&out.squared, &full.squared);
            prop_assert!(!out.has_features() || w * h == 0);
            prop_assert!(full.has_features());
            for y in 0..h {
                for x in 0..w {
                    prop_assert_eq!(out.nearest_in(&mask, x, y), full.nearest(x, y));
                    prop_assert_eq!(full.nearest_in(&mask, x, y), full.nearest(x, y));
                }
            }
        }
    }

    #[test]
    fn lines_and_extremes_equal_brute_force() {
        for (w, h) in [
            (1, 1),
            (1, 37),
            (37, 1),
            (1, 200),
            (200, 1),
            (65, 3),
            (3, 65),
        ] {
            for seed in 1..4u64 {
                for density in [0, 1, 5, 50, 100] {
                    check(&random_mask(w, h, density, seed));
                }
            }
        }
        // One feature in a corner of a large mask: distances far beyond the short ones.
        let mut far = Plane::<u8>::new(300, 200);
        far.set(299, 199, 1);
        check(&far);
        far.set(0, 0, 1);
        check(&far);
    }

    #[test]
    fn squared_only_leaves_nearest_empty_and_reuses_buffers() {
        let mut ws = DistanceWorkspace::new();
        let mut out = DistanceField::new();
        for (w, h, seed) in [(30, 20, 1u64), (7, 3, 2), (30, 20, 3), (1, 1, 4)] {
            let mask = random_mask(w, h, 10, seed);
            distance_transform_squared_into(&mask, &mut ws, &mut out).unwrap();
            assert_eq!(out.nearest.dims(), (0, 0));
            assert_eq!(out.squared, brute(&mask));
            distance_transform_into(&mask, &mut ws, &mut out).unwrap();
            assert_eq!(out, distance_transform(&mask).unwrap());
        }
        // All zero: no distance, no nearest pixel.
        let empty = Plane::<u8>::new(9, 4);
        distance_transform_squared_into(&empty, &mut ws, &mut out).unwrap();
        assert!(out.squared.data().iter().all(|&d| d == NO_DISTANCE));
        assert_eq!(out.nearest_in(&empty, 3, 2), None);
    }

    #[test]
    fn isqrt_is_exact_near_squares() {
        for r in (0u32..=65_535).step_by(97).chain([46_340, 65_535]) {
            let s = u64::from(r) * u64::from(r);
            for v in [s.saturating_sub(1), s, s + 1] {
                if let Ok(v) = u32::try_from(v) {
                    let got = u64::from(isqrt(v));
                    assert!(got * got <= u64::from(v) && (got + 1) * (got + 1) > u64::from(v));
                }
            }
        }
    }
}
