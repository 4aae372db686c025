//! Morphological thinning to one-pixel-wide strokes, as MATLAB's `bwmorph(bw, 'thin', Inf)`.
//!
//! The algorithm is the two-subiteration parallel thinning of Guo and Hall (1989) in the form
//! MATLAB documents (Lam, Lee and Suen 1992). Number the eight neighbours of a pixel `p`
//! `x1..x8` counter-clockwise starting with the east one (`x1` E, `x2` NE, `x3` N, `x4` NW,
//! `x5` W, `x6` SW, `x7` S, `x8` SE; `x9 = x1`), pixels outside the image being 0:
//!
//! - G1: `X_H(p) = 1`, with `X_H = Σ_{i=1..4} b_i` and `b_i = ¬x_{2i-1} ∧ (x_{2i} ∨ x_{2i+1})`;
//! - G2: `2 ≤ min(n1, n2) ≤ 3`, with `n1 = Σ_{k=1..4} x_{2k-1} ∨ x_{2k}` and
//!   `n2 = Σ_{k=1..4} x_{2k} ∨ x_{2k+1}`;
//! - G3: `(x2 ∨ x3 ∨ ¬x8) ∧ x1 = 0`; G3': `(x6 ∨ x7 ∨ ¬x4) ∧ x5 = 0`.
//!
//! The first subiteration deletes, all at once, every on pixel meeting G1, G2 and G3; the
//! second deletes, from the result, every on pixel meeting G1, G2 and G3'. Iterations repeat
//! until nothing changes.
//!
//! The fast version only re-examines pixels whose 3×3 neighbourhood changed since they were
//! last examined by the same subiteration; it gives exactly the result of the plain version
//! (checked in the tests against [`thin_reference`]).

use crate::plane::Plane;

/// Bit of neighbour `x_k` (k = 1..8) in a neighbourhood code.
const fn bit(code: u8, k: u32) -> bool {
    (code >> ((k - 1) % 8)) & 1 == 1
}

/// Whether a pixel with neighbourhood `code` is deleted by subiteration `second` (G3' when true).
const fn deletable(code: u8, second: bool) -> bool {
    // G1: exactly one 0→1 transition pattern around the pixel.
    let mut xh = 0;
    let mut i = 1;
    while i <= 4 {
        if !bit(code, 2 * i - 1) && (bit(code, 2 * i) || bit(code, 2 * i + 1)) {
            xh += 1;
        }
        i += 1;
    }
    if xh != 1 {
        return false;
    }
    // G2.
    let (mut n1, mut n2) = (0, 0);
    let mut k = 1;
    while k <= 4 {
        if bit(code, 2 * k - 1) || bit(code, 2 * k) {
            n1 += 1;
        }
        if bit(code, 2 * k) || bit(code, 2 * k + 1) {
            n2 += 1;
        }
        k += 1;
    }
    let m = if n1 < n2 { n1 } else { n2 };
    if m < 2 || m > 3 {
        return false;
    }
    // G3 / G3'.
    if second {
        !((bit(code, 6) || bit(code, 7) || !bit(code, 4)) && bit(code, 5))
    } else {
        !((bit(code, 2) || bit(code, 3) || !bit(code, 8)) && bit(code, 1))
    }
}

const fn table(second: bool) -> [bool; 256] {
    let mut t = [false; 256];
    let mut c = 0;
    while c < 256 {
        t[c] = deletable(c as u8, second);
        c += 1;
    }
    t
}

/// Deletion tables of the two subiterations, indexed by the neighbourhood code.
static TABLES: [[bool; 256]; 2] = [table(false), table(true)];

/// A binary map stored with a one-pixel border of zeros, so that every on pixel has eight
/// neighbours in the buffer.
#[derive(Clone, Debug, Default)]
struct Padded {
    stride: usize,
    data: Vec<u8>,
}

impl Padded {
    /// Neighbourhood code of buffer position `i` (which must not be on the border).
    #[inline]
    fn code(&self, i: usize) -> u8 {
        let s = self.stride;
        let d = &self.data;
        d[i + 1]
            | d[i + 1 - s] << 1
            | d[i - s] << 2
            | d[i - 1 - s] << 3
            | d[i - 1] << 4
            | d[i - 1 + s] << 5
            | d[i + s] << 6
            | d[i + 1 + s] << 7
    }
}

/// Reusable buffers for [`Thinner::thin_into`]; allocate once, thin many maps.
#[derive(Clone, Debug, Default)]
pub struct Thinner {
    buf: Padded,
    candidates: Vec<usize>,
    next: Vec<usize>,
    deleted: Vec<usize>,
    deleted_before: Vec<usize>,
    stamp: Vec<u32>,
    epoch: u32,
}

impl Thinner {
    /// A thinner with empty buffers (they grow to the first map's size).
    pub fn new() -> Self {
        Self::default()
    }

    /// Thins `map` (non-zero = on) to one-pixel-wide strokes, writing 0/1 into `out`
    /// (reshaped to the map's size).
    pub fn thin_into(&mut self, map: &Plane<u8>, out: &mut Plane<u8>) {
        let (w, h) = map.dims();
        out.reshape(w, h, 0);
        if w == 0 || h == 0 {
            return;
        }
        let s = w + 2;
        self.buf.stride = s;
        self.buf.data.clear();
        self.buf.data.resize(s * (h + 2), 0);
        self.candidates.clear();
        for y in 0..h {
            let row = map.row(y);
            let base = (y + 1) * s + 1;
            for (x, &v) in row.iter().enumerate() {
                if v != 0 {
                    self.buf.data[base + x] = 1;
                    self.candidates.push(base + x);
                }
            }
        }
        if self.stamp.len() < self.buf.data.len() {
            self.stamp.clear();
            self.stamp.resize(self.buf.data.len(), 0);
            self.epoch = 0;
        }
        self.deleted.clear();
        self.deleted_before.clear();

        // Steps alternate between the two subiterations. The first two steps examine every
        // on pixel; afterwards a pixel is examined only when some pixel of its 3×3
        // neighbourhood was deleted in the previous two steps (otherwise its test gives the
        // same answer as the last time this subiteration examined it).
        let mut step = 0usize;
        loop {
            let table = &TABLES[step % 2];
            // Decide all deletions first (parallel semantics), then apply them.
            std::mem::swap(&mut self.deleted_before, &mut self.deleted);
            self.deleted.clear();
            for &i in &self.candidates {
                if self.buf.data[i] == 1 && table[self.buf.code(i) as usize] {
                    self.deleted.push(i);
                }
            }
            for &i in &self.deleted {
                self.buf.data[i] = 0;
            }
            if step >= 1 && self.deleted.is_empty() && self.deleted_before.is_empty() {
                break;
            }
            step += 1;
            if step == 1 {
                // The second step examines every on pixel too: keep the full list.
                continue;
            }
            // Candidates for the next step: on pixels next to a deletion of the last two steps.
            self.epoch = self.epoch.wrapping_add(1);
            if self.epoch == 0 {
                self.stamp.iter_mut().for_each(|v| *v = 0);
                self.epoch = 1;
            }
            self.next.clear();
            for &d in self.deleted.iter().chain(self.deleted_before.iter()) {
                for off in [
                    d - s - 1,
                    d - s,
                    d - s + 1,
                    d - 1,
                    d + 1,
                    d + s - 1,
                    d + s,
                    d + s + 1,
                ] {
                    if self.buf.data[off] == 1 && self.stamp[off] != self.epoch {
                        self.stamp[off] = self.epoch;
                        self.next.push(off);
                    }
                }
            }
            std::mem::swap(&mut self.candidates, &mut self.next);
        }

        for y in 0..h {
            let base = (y + 1) * s + 1;
            out.row_mut(y)
                .copy_from_slice(&self.buf.data[base..base + w]);
        }
    }
}

/// Thins `map` (non-zero = on) to one-pixel-wide strokes; the result holds 0/1.
///
/// ```
/// use wavegate::{Plane, eval::bsds::thin::thin};
/// // A 3-pixel-thick bar thins to a line.
/// let bar = Plane::from_fn(9, 5, |x, y| u8::from((1..8).contains(&x) && (1..4).contains(&y)));
/// let thin_bar = thin(&bar);
/// assert!(thin_bar.data().iter().filter(|&&v| v == 1).count() < 9);
/// ```
pub fn thin(map: &Plane<u8>) -> Plane<u8> {
    let mut out = Plane::new(0, 0);
    Thinner::new().thin_into(map, &mut out);
    out
}

/// The slow obvious version: whole-image subiterations with every neighbour looked up through
/// bounds checks, until an iteration changes nothing. Kept as the reference for the tests.
pub fn thin_reference(map: &Plane<u8>) -> Plane<u8> {
    let (w, h) = map.dims();
    let mut cur = map.map(|v| u8::from(v != 0));
    let get = |p: &Plane<u8>, x: isize, y: isize| -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && p.get(x as usize, y as usize) == 1
    };
    loop {
        let mut changed = false;
        for second in [false, true] {
            let before = cur.clone();
            for y in 0..h as isize {
                for x in 0..w as isize {
                    if !get(&before, x, y) {
                        continue;
                    }
                    // x1..x8: E, NE, N, NW, W, SW, S, SE (north is y - 1).
                    let n = [
                        get(&before, x + 1, y),
                        get(&before, x + 1, y - 1),
                        get(&before, x, y - 1),
                        get(&before, x - 1, y - 1),
                        get(&before, x - 1, y),
                        get(&before, x - 1, y + 1),
                        get(&before, x, y + 1),
                        get(&before, x + 1, y + 1),
                    ];
                    let xk = |k: usize| n[(k - 1) % 8];
                    let xh = (1..=4)
                        .filter(|&i| !xk(2 * i - 1) && (xk(2 * i) || xk(2 * i + 1)))
                        .count();
                    let n1 = (1..=4).filter(|&k| xk(2 * k - 1) || xk(2 * k)).count();
                    let n2 = (1..=4).filter(|&k| xk(2 * k) || xk(2 * k + 1)).count();
                    let g2 = (2..=3).contains(&n1.min(n2));
                    let g3 = if second {
                        !((xk(6) || xk(7) || !xk(4)) && xk(5))
                    } else {
                        !((xk(2) || xk(3) || !xk(8)) && xk(1))
                    };
                    if xh == 1 && g2 && g3 {
                        cur.set(x as usize, y as usize, 0);
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            return cur;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn parse(rows: &[&str]) -> Plane<u8> {
        let h = rows.len();
        let w = rows[0].len();
        Plane::from_fn(w, h, |x, y| u8::from(rows[y].as_bytes()[x] == b'#'))
    }

    fn show(p: &Plane<u8>) -> Vec<String> {
        (0..p.height())
            .map(|y| {
                p.row(y)
                    .iter()
                    .map(|&v| if v == 1 { '#' } else { '.' })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn single_pixels_and_lines_stay() {
        let p = parse(&[".....", ".#...", ".....", "..###", "....."]);
        assert_eq!(show(&thin(&p)), show(&p));
        assert_eq!(show(&thin_reference(&p)), show(&p));
    }

    #[test]
    fn a_square_becomes_a_point_or_short_stroke() {
        let p = parse(&["......", ".####.", ".####.", ".####.", ".####.", "......"]);
        let t = thin(&p);
        let on = t.data().iter().filter(|&&v| v == 1).count();
        assert!((1..=2).contains(&on), "{:?}", show(&t));
        assert_eq!(show(&t), show(&thin_reference(&p)));
    }

    #[test]
    fn a_ring_keeps_its_hole() {
        let p = parse(&[
            ".......", ".#####.", ".#####.", ".##.##.", ".#####.", ".#####.", ".......",
        ]);
        let t = thin(&p);
        // The hole stays enclosed: the pixel at the centre is still off and surrounded.
        assert_eq!(t.get(3, 3), 0);
        assert_eq!(show(&t), show(&thin_reference(&p)));
        for &(x, y) in &[(2, 3), (4, 3), (3, 2), (3, 4)] {
            assert_eq!(t.get(x, y), 1, "{:?}", show(&t));
        }
    }

    #[test]
    fn a_thick_bar_thins_to_one_pixel() {
        let p = parse(&[
            "..........",
            ".########.",
            ".########.",
            ".########.",
            "..........",
        ]);
        let t = thin(&p);
        // Every column of the bar's interior keeps exactly one pixel.
        for x in 2..8 {
            let n = (0..5).filter(|&y| t.get(x, y) == 1).count();
            assert_eq!(n, 1, "column {x}: {:?}", show(&t));
        }
        assert_eq!(show(&t), show(&thin_reference(&p)));
    }

    #[test]
    fn the_tables_agree_with_the_formulas() {
        // Hand-checked codes: an isolated pixel (code 0) and an interior pixel (all 8
        // neighbours) are never deleted; the west end of a horizontal line (only E on) is not
        // deleted (n1 = n2 = 1 fails G2); a corner of a solid block is.
        assert!(!TABLES[0][0] && !TABLES[1][0]);
        assert!(!TABLES[0][255] && !TABLES[1][255]);
        assert!(!TABLES[0][0b0000_0001]);
        // North-west corner of a block: E, SE, S on (x1, x8, x7).
        let nw_corner = 0b1100_0001u8;
        // G3 = (x2 ∨ x3 ∨ ¬x8) ∧ x1 = (0 ∨ 0 ∨ 0) ∧ 1 = 0, so the first subiteration deletes it.
        assert!(TABLES[0][nw_corner as usize]);
        // G3' = (x6 ∨ x7 ∨ ¬x4) ∧ x5 = x5 = 0 also holds.
        assert!(TABLES[1][nw_corner as usize]);
    }

    #[test]
    fn fast_equals_reference_on_random_maps() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut thinner = Thinner::new();
        let mut out = Plane::new(0, 0);
        for case in 0..300 {
            let w = rng.random_range(1..24);
            let h = rng.random_range(1..24);
            let density: f64 = rng.random_range(0.2..0.95);
            let p = Plane::from_fn(w, h, |_, _| u8::from(rng.random_bool(density)));
            thinner.thin_into(&p, &mut out);
            let reference = thin_reference(&p);
            assert_eq!(show(&out), show(&reference), "case {case}: {:?}", show(&p));
            // Thinning is idempotent and never adds pixels.
            assert_eq!(show(&thin(&out)), show(&out));
            for (a, b) in out.data().iter().zip(p.data()) {
                assert!(*a <= *b);
            }
        }
    }

    #[test]
    fn blobs_from_thresholded_smooth_fields() {
        // Thick, blobby shapes like those a low threshold gives on a soft boundary map.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..20 {
            let (w, h) = (40, 30);
            let cx: Vec<(f64, f64, f64)> = (0..5)
                .map(|_| {
                    (
                        rng.random_range(0.0..w as f64),
                        rng.random_range(0.0..h as f64),
                        rng.random_range(3.0..9.0),
                    )
                })
                .collect();
            let p = Plane::from_fn(w, h, |x, y| {
                u8::from(cx.iter().any(|&(a, b, r)| {
                    let (dx, dy) = (x as f64 - a, y as f64 - b);
                    dx * dx + dy * dy <= r * r
                }))
            });
            assert_eq!(show(&thin(&p)), show(&thin_reference(&p)));
        }
    }
}
