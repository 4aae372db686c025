//! Block-matching motion extrapolation: per-block motion from t−1 back to t−2 by minimum SAD
//! (full search or diamond search), applied once more forward at constant motion.
//!
//! Sign convention: the vector `mv` of the block at `p` in frame t−1 points *into frame
//! t−2*, where the block's content was: `f[t−1](p) ≈ f[t−2](p + mv)`. The content therefore
//! moves by `−mv` per frame, and at constant motion `f[t](p) ≈ f[t−1](p + mv)`: the predictor
//! reads frame t−1 at the same offset (backward warping, so the prediction has no holes;
//! reads past the border take the nearest border sample).

use super::{Predictor, check_history};
use crate::Result;
use crate::error::Error;
use crate::plane::Plane;

/// Block side.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub enum BlockSize {
    /// 8 × 8 pixels.
    B8,
    /// 16 × 16 pixels (the macroblock).
    #[default]
    B16,
}

impl BlockSize {
    /// The side in pixels.
    pub fn side(self) -> usize {
        match self {
            BlockSize::B8 => 8,
            BlockSize::B16 => 16,
        }
    }
}

/// How the displacement is searched.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub enum BlockSearch {
    /// Every integer displacement within the range (exact minimum SAD).
    #[default]
    Full,
    /// Diamond search (Zhu & Ma, 2000): large diamond steps until the centre is best, then
    /// one small diamond; started from zero and from the block's vector of the last call.
    Diamond,
}

/// Settings of [`BlockMatch`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct BlockOptions {
    /// Block side.
    pub size: BlockSize,
    /// Largest displacement searched in each direction, in pixels (default 16).
    pub range: usize,
    /// The search strategy.
    pub search: BlockSearch,
}

impl Default for BlockOptions {
    /// 16 × 16 blocks, full search ±16 px.
    fn default() -> Self {
        BlockOptions {
            size: BlockSize::B16,
            range: 16,
            search: BlockSearch::Full,
        }
    }
}

/// One block's motion vector, pointing from frame t−1 into frame t−2 (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MotionVector {
    /// Horizontal offset in pixels (positive: to the right in t−2).
    pub dx: i32,
    /// Vertical offset in pixels (positive: down in t−2).
    pub dy: i32,
}

/// The block-matching predictor; keeps the last vectors (they seed the diamond search).
#[derive(Clone, Debug, Default)]
pub struct BlockMatch {
    options: BlockOptions,
    vectors: Vec<MotionVector>,
    blocks_x: usize,
    blocks_y: usize,
}

/// A candidate's cost: SAD first, then the vector's length (prefer the shorter on ties).
type Cost = (u32, i32);

impl BlockMatch {
    /// A predictor with `options`; errors on a zero or over-512 search range.
    pub fn new(options: BlockOptions) -> Result<Self> {
        if options.range == 0 || options.range > 512 {
            return Err(Error::Parameter {
                name: "block search range",
                value: options.range.to_string(),
                expected: "1 to 512 pixels",
            });
        }
        Ok(BlockMatch {
            options,
            ..Self::default()
        })
    }

    /// The settings.
    pub fn options(&self) -> &BlockOptions {
        &self.options
    }

    /// The vectors found by the last prediction, row-major by block
    /// (`blocks().0` blocks a row); empty before the first two-frame prediction.
    pub fn vectors(&self) -> &[MotionVector] {
        &self.vectors
    }

    /// Blocks per row and per column of the last prediction.
    pub fn blocks(&self) -> (usize, usize) {
        (self.blocks_x, self.blocks_y)
    }

    /// Estimates one vector per block of `newest` against `older` (same size, checked by
    /// the caller).
    fn estimate(&mut self, newest: &Plane<u8>, older: &Plane<u8>) {
        let (w, h) = newest.dims();
        let side = self.options.size.side();
        let (bx, by) = (w.div_ceil(side), h.div_ceil(side));
        if (bx, by) != (self.blocks_x, self.blocks_y) {
            self.vectors.clear();
            self.vectors.resize(bx * by, MotionVector::default());
            (self.blocks_x, self.blocks_y) = (bx, by);
        }
        let range = self.options.range as i32;
        for j in 0..by {
            for i in 0..bx {
                let block = Block {
                    x: i * side,
                    y: j * side,
                    w: side.min(w - i * side),
                    h: side.min(h - j * side),
                };
                let cost = |dx: i32, dy: i32| -> Option<Cost> {
                    if dx.abs() > range || dy.abs() > range {
                        return None;
                    }
                    sad(newest, older, &block, dx, dy).map(|s| (s, dx.abs() + dy.abs()))
                };
                let seed = self.vectors[j * bx + i];
                self.vectors[j * bx + i] = match self.options.search {
                    BlockSearch::Full => full_search(range, cost),
                    BlockSearch::Diamond => diamond_search(seed, cost),
                };
            }
        }
    }
}

/// A block of frame t−1: top-left corner and size (smaller at the right and bottom edges).
struct Block {
    x: usize,
    y: usize,
    w: usize,
    h: usize,
}

/// SAD between the block of `newest` and the block of `older` displaced by (dx, dy), or
/// `None` when the displaced block leaves the frame.
fn sad(newest: &Plane<u8>, older: &Plane<u8>, b: &Block, dx: i32, dy: i32) -> Option<u32> {
    let x0 = b.x as i64 + i64::from(dx);
    let y0 = b.y as i64 + i64::from(dy);
    if x0 < 0 || y0 < 0 || x0 as usize + b.w > older.width() || y0 as usize + b.h > older.height() {
        return None;
    }
    let (x0, y0) = (x0 as usize, y0 as usize);
    let mut total = 0u32;
    for r in 0..b.h {
        let a = &newest.row(b.y + r)[b.x..b.x + b.w];
        let o = &older.row(y0 + r)[x0..x0 + b.w];
        total += a
            .iter()
            .zip(o)
            .map(|(&p, &q)| u32::from(p.abs_diff(q)))
            .sum::<u32>();
    }
    Some(total)
}

fn full_search(range: i32, mut cost: impl FnMut(i32, i32) -> Option<Cost>) -> MotionVector {
    let mut best = MotionVector::default();
    // The zero displacement is always inside the frame.
    let mut best_cost = cost(0, 0).unwrap_or((u32::MAX, 0));
    for dy in -range..=range {
        for dx in -range..=range {
            if let Some(c) = cost(dx, dy)
                && c < best_cost
            {
                best_cost = c;
                best = MotionVector { dx, dy };
            }
        }
    }
    best
}

const LARGE_DIAMOND: [(i32, i32); 8] = [
    (2, 0),
    (-2, 0),
    (0, 2),
    (0, -2),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];
const SMALL_DIAMOND: [(i32, i32); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];

fn diamond_search(
    seed: MotionVector,
    mut cost: impl FnMut(i32, i32) -> Option<Cost>,
) -> MotionVector {
    let mut best = MotionVector::default();
    let mut best_cost = cost(0, 0).unwrap_or((u32::MAX, 0));
    if let Some(c) = cost(seed.dx, seed.dy)
        && c < best_cost
    {
        best_cost = c;
        best = seed;
    }
    // Each large step strictly lowers the cost, so the loop ends; the bound is a guard.
    for _ in 0..64 {
        let centre = best;
        for (ox, oy) in LARGE_DIAMOND {
            let (dx, dy) = (centre.dx + ox, centre.dy + oy);
            if let Some(c) = cost(dx, dy)
                && c < best_cost
            {
                best_cost = c;
                best = MotionVector { dx, dy };
            }
        }
        if best == centre {
            break;
        }
    }
    let centre = best;
    for (ox, oy) in SMALL_DIAMOND {
        let (dx, dy) = (centre.dx + ox, centre.dy + oy);
        if let Some(c) = cost(dx, dy)
            && c < best_cost
        {
            best_cost = c;
            best = MotionVector { dx, dy };
        }
    }
    best
}

impl Predictor for BlockMatch {
    fn name(&self) -> &'static str {
        match (self.options.size, self.options.search) {
            (BlockSize::B16, BlockSearch::Full) => "block",
            (BlockSize::B8, BlockSearch::Full) => "block8",
            (BlockSize::B16, BlockSearch::Diamond) => "block-diamond",
            (BlockSize::B8, BlockSearch::Diamond) => "block8-diamond",
        }
    }

    fn history_len(&self) -> usize {
        2
    }

    fn predict_into(&mut self, history: &[&Plane<u8>], out: &mut Plane<u8>) -> Result<()> {
        let (w, h) = check_history(history)?;
        out.reshape(w, h, 0);
        let newest = history[0];
        let Some(older) = history.get(1) else {
            out.data_mut().copy_from_slice(newest.data());
            return Ok(());
        };
        self.estimate(newest, older);
        let side = self.options.size.side();
        for y in 0..h {
            let row = out.row_mut(y);
            for (bi, chunk) in row.chunks_mut(side).enumerate() {
                let mv = self.vectors[(y / side) * self.blocks_x + bi];
                let sy = (y as i64 + i64::from(mv.dy)).clamp(0, h as i64 - 1) as usize;
                let src = newest.row(sy);
                for (k, o) in chunk.iter_mut().enumerate() {
                    let sx = (bi * side + k) as i64 + i64::from(mv.dx);
                    *o = src[sx.clamp(0, w as i64 - 1) as usize];
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texture(x: i64, y: i64) -> u8 {
        let v = (x * 37 + y * 91 + (x * y) % 17 * 11).rem_euclid(251);
        v as u8
    }

    /// Frames of a texture moving by (vx, vy) per frame: frame k shows texture(x - k vx, ..).
    fn moving(k: i64, vx: i64, vy: i64) -> Plane<u8> {
        Plane::from_fn(64, 48, |x, y| texture(x as i64 - k * vx, y as i64 - k * vy))
    }

    #[test]
    fn full_search_finds_the_exact_vector_and_predicts_the_interior() {
        for (vx, vy) in [(3, -2), (-5, 4)] {
            let (f2, f1, f0) = (moving(0, vx, vy), moving(1, vx, vy), moving(2, vx, vy));
            let mut bm = BlockMatch::new(BlockOptions::default()).unwrap();
            let p = bm.predict(&[&f1, &f2]).unwrap();
            // Interior blocks (all of whose source lies inside t-2) carry mv = -v.
            let (bx, _) = bm.blocks();
            assert_eq!(
                bm.vectors()[bx + 1],
                MotionVector {
                    dx: -vx as i32,
                    dy: -vy as i32
                }
            );
            for y in 16..32 {
                for x in 16..48 {
                    assert_eq!(p.get(x, y), f0.get(x, y), "({x},{y}) v=({vx},{vy})");
                }
            }
        }
    }

    #[test]
    fn diamond_search_agrees_on_a_small_smooth_motion() {
        let smooth = |k: i64| {
            Plane::from_fn(64, 64, |x, y| {
                let (fx, fy) = ((x as i64 - 2 * k) as f64, y as f64);
                (128.0 + 60.0 * (fx / 9.0).sin() * (fy / 7.0).cos()) as u8
            })
        };
        let opts = BlockOptions {
            search: BlockSearch::Diamond,
            ..BlockOptions::default()
        };
        let mut bm = BlockMatch::new(opts).unwrap();
        bm.predict(&[&smooth(1), &smooth(0)]).unwrap();
        assert_eq!(bm.vectors()[5], MotionVector { dx: -2, dy: 0 });
    }

    #[test]
    fn bad_range_is_an_error() {
        let opts = BlockOptions {
            range: 0,
            ..BlockOptions::default()
        };
        assert!(BlockMatch::new(opts).is_err());
    }
}
