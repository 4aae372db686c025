//! The funnel's first stage: the LAB (locally assembled binary) feature map of one pyramid
//! level and the boosted lookup-table classifiers that scan every window of it.
//!
//! A LAB feature at `(x, y)` compares the sum of the 3 × 3 block at `(x + 3, y + 3)` with
//! its eight 3 × 3 neighbours, one bit each. The map is built from one pass of 3 × 3 box
//! sums in `u16` (at most 9 × 255) and eight slice comparisons per row, which the compiler
//! vectorises. A classifier adds one table value per weak learner and rejects a window as
//! soon as the running score falls under the stage's threshold (checked every ten
//! learners), so most windows cost ten lookups; the survivors must also have a grey-level
//! standard deviation above 10. Values and decisions equal SeetaFace's.

use super::model::{LAB_BINS, LAB_GROUP, LabStage};

/// Side of one LAB block, in pixels.
const BLOCK: usize = 3;
/// Side of one LAB feature (3 × 3 blocks).
const FEATURE: usize = 3 * BLOCK;
/// Windows whose grey levels vary less than this are never faces (SeetaFace's rule).
const MIN_STD_DEV: f64 = 10.0;

/// The LAB feature map of one image, with the buffers kept between levels.
#[derive(Debug, Default)]
pub(crate) struct LabMap {
    width: usize,
    height: usize,
    /// `(height - 2) × (width - 2)` box sums, row stride `width`.
    sums: Vec<u16>,
    /// Feature codes, row stride `width`; valid for `x ≤ width - 9`, `y ≤ height - 9`.
    codes: Vec<u8>,
    column: Vec<u16>,
}

impl LabMap {
    /// Builds the map of the `width × height` row-major `image` (at least 9 × 9).
    pub(crate) fn compute(&mut self, image: &[u8], width: usize, height: usize) {
        self.width = width;
        self.height = height;
        if width < FEATURE || height < FEATURE {
            self.codes.clear();
            return;
        }
        let sw = width - (BLOCK - 1);
        self.sums.resize(width * (height - (BLOCK - 1)), 0);
        self.column.resize(width, 0);
        for (y, out) in self
            .sums
            .chunks_exact_mut(width)
            .enumerate()
            .take(height - (BLOCK - 1))
        {
            let (a, b, c) = (
                &image[y * width..(y + 1) * width],
                &image[(y + 1) * width..(y + 2) * width],
                &image[(y + 2) * width..(y + 3) * width],
            );
            for (((s, &a), &b), &c) in self.column.iter_mut().zip(a).zip(b).zip(c) {
                *s = u16::from(a) + u16::from(b) + u16::from(c);
            }
            let col = &self.column;
            for (((o, &p), &q), &r) in out[..sw]
                .iter_mut()
                .zip(&col[..sw])
                .zip(&col[1..sw + 1])
                .zip(&col[2..sw + 2])
            {
                *o = p + q + r;
            }
        }
        let fw = width - FEATURE + 1;
        self.codes.resize(width * (height - FEATURE + 1), 0);
        let s = &self.sums;
        for (y, out) in self.codes.chunks_exact_mut(width).enumerate() {
            let row = |dy: usize, dx: usize| {
                let start = (y + dy) * width + dx;
                &s[start..start + fw]
            };
            let centre = row(BLOCK, BLOCK);
            let out = &mut out[..fw];
            out.fill(0);
            // SeetaFace's bit order: clockwise from the top-left block, 0x80 0x40 0x20 on
            // the top row, 0x08 on the right, 0x01 0x02 0x04 on the bottom row from the
            // right, 0x10 on the left.
            for &(dy, dx, bit) in &[
                (0, 0, 0x80u8),
                (0, BLOCK, 0x40),
                (0, 2 * BLOCK, 0x20),
                (BLOCK, 2 * BLOCK, 0x08),
                (2 * BLOCK, 2 * BLOCK, 0x01),
                (2 * BLOCK, BLOCK, 0x02),
                (2 * BLOCK, 0, 0x04),
                (BLOCK, 0, 0x10),
            ] {
                for ((o, &c), &n) in out.iter_mut().zip(centre).zip(row(dy, dx)) {
                    *o |= if c >= n { bit } else { 0 };
                }
            }
        }
    }

    /// The feature codes, row stride [`LabMap::width`].
    pub(crate) fn codes(&self) -> &[u8] {
        &self.codes
    }

    /// The image width (the codes' row stride).
    pub(crate) fn width(&self) -> usize {
        self.width
    }
}

/// One LAB stage prepared for a level's row stride: weak learners' code indices relative
/// to a window's top-left corner, and the buffers of a row of windows.
#[derive(Debug, Default)]
pub(crate) struct LabScan {
    offsets: Vec<usize>,
    /// Windows of the row still in the running: code index of the top-left corner.
    alive: Vec<usize>,
    scores: Vec<f32>,
}

impl LabScan {
    /// Prepares `stage` for maps of row stride `width`.
    pub(crate) fn prepare(&mut self, stage: &LabStage, width: usize) {
        self.offsets.clear();
        self.offsets.extend(
            stage
                .offsets
                .iter()
                .map(|&(x, y)| usize::from(y) * width + usize::from(x)),
        );
    }

    /// The stage's score of the window whose top-left code is at `at`, or `None` when it is
    /// rejected (by a threshold; the grey-level check is [`passes_std_dev`]'s): the
    /// per-window reference of [`LabScan::score_row`].
    #[cfg(test)]
    fn score(&self, stage: &LabStage, codes: &[u8], at: usize) -> Option<f32> {
        let mut score = 0.0f32;
        let groups = self
            .offsets
            .chunks_exact(LAB_GROUP)
            .zip(stage.weights.chunks_exact(LAB_GROUP * LAB_BINS))
            .zip(stage.thresholds.chunks_exact(LAB_GROUP));
        for ((offsets, tables), thresholds) in groups {
            for (&o, table) in offsets.iter().zip(tables.chunks_exact(LAB_BINS)) {
                score += table[usize::from(codes[at + o])];
            }
            if score < thresholds[LAB_GROUP - 1] {
                return None;
            }
        }
        Some(score)
    }
}

impl LabScan {
    /// The windows of one row that pass the stage (thresholds only): `starts` are their
    /// top-left code indices; `passed` receives `(index into starts, score)`.
    ///
    /// The same sums in the same order as [`LabScan::score`] per window, but group by group
    /// over the whole row, so that the ten lookup tables of a group (10 KiB) stay in the
    /// cache while every window of the row uses them.
    pub(crate) fn score_row(
        &mut self,
        stage: &LabStage,
        codes: &[u8],
        starts: &[usize],
        passed: &mut Vec<(usize, f32)>,
    ) {
        passed.clear();
        self.alive.clear();
        self.alive.extend(0..starts.len());
        self.scores.clear();
        self.scores.resize(starts.len(), 0.0);
        let groups = self
            .offsets
            .chunks_exact(LAB_GROUP)
            .zip(stage.weights.chunks_exact(LAB_GROUP * LAB_BINS))
            .zip(stage.thresholds.chunks_exact(LAB_GROUP));
        for ((offsets, tables), thresholds) in groups {
            let threshold = thresholds[LAB_GROUP - 1];
            let tables: [&[f32]; LAB_GROUP] =
                std::array::from_fn(|j| &tables[j * LAB_BINS..(j + 1) * LAB_BINS]);
            let mut kept = 0;
            // Four windows at a time: four independent chains of additions (each window's
            // sum still in learner order), so that the adds' latency overlaps.
            let n = self.alive.len();
            let mut i = 0;
            while i + 4 <= n {
                let ks: [usize; 4] = std::array::from_fn(|l| self.alive[i + l]);
                let ats: [usize; 4] = std::array::from_fn(|l| starts[ks[l]]);
                let mut sc: [f32; 4] = std::array::from_fn(|l| self.scores[ks[l]]);
                for (&o, table) in offsets.iter().zip(&tables) {
                    for l in 0..4 {
                        sc[l] += table[usize::from(codes[ats[l] + o])];
                    }
                }
                for l in 0..4 {
                    self.scores[ks[l]] = sc[l];
                    if sc[l] >= threshold {
                        self.alive[kept] = ks[l];
                        kept += 1;
                    }
                }
                i += 4;
            }
            for i in i..n {
                let k = self.alive[i];
                let at = starts[k];
                let mut score = self.scores[k];
                for (&o, table) in offsets.iter().zip(&tables) {
                    score += table[usize::from(codes[at + o])];
                }
                self.scores[k] = score;
                if score >= threshold {
                    self.alive[kept] = k;
                    kept += 1;
                }
            }
            self.alive.truncate(kept);
            if self.alive.is_empty() {
                return;
            }
        }
        passed.extend(self.alive.iter().map(|&k| (k, self.scores[k])));
    }
}

/// SeetaFace's grey-level check of the `side × side` window at `(x, y)` of the row-major
/// `image` of row stride `width`: standard deviation over 10 (from exact integer sums, as
/// its integral images give them).
pub(crate) fn passes_std_dev(image: &[u8], width: usize, x: usize, y: usize, side: usize) -> bool {
    let (mut sum, mut sq) = (0u64, 0u64);
    for row in image[y * width..].chunks(width).take(side) {
        for &v in &row[x..x + side] {
            sum += u64::from(v);
            sq += u64::from(v) * u64::from(v);
        }
    }
    let area = (side * side) as f64;
    let mean = sum as f64 / area;
    let m2 = sq as f64 / area;
    (m2 - mean * mean).sqrt() > MIN_STD_DEV
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The code at `(x, y)` from the definition: nine 3 × 3 sums, the centre compared
    /// with each neighbour.
    fn code(image: &[u8], width: usize, x: usize, y: usize) -> u8 {
        let block = |bx: usize, by: usize| -> u32 {
            (0..3)
                .flat_map(|j| (0..3).map(move |i| (i, j)))
                .map(|(i, j)| u32::from(image[(y + by * 3 + j) * width + x + bx * 3 + i]))
                .sum()
        };
        let c = block(1, 1);
        let bits = [
            (0, 0, 0x80),
            (1, 0, 0x40),
            (2, 0, 0x20),
            (2, 1, 0x08),
            (2, 2, 0x01),
            (1, 2, 0x02),
            (0, 2, 0x04),
            (0, 1, 0x10),
        ];
        bits.iter()
            .filter(|&&(bx, by, _)| c >= block(bx, by))
            .map(|&(_, _, b)| b)
            .sum()
    }

    #[test]
    fn codes_equal_the_definition() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(41);
        let mut map = LabMap::default();
        for &(w, h) in &[(9, 9), (10, 13), (37, 23)] {
            // Few grey levels, so that ties (c >= n) happen.
            let img: Vec<u8> = (0..w * h).map(|_| rng.random_range(0..4u8) * 85).collect();
            map.compute(&img, w, h);
            for y in 0..=h - 9 {
                for x in 0..=w - 9 {
                    assert_eq!(
                        map.codes()[y * w + x],
                        code(&img, w, x, y),
                        "{w}x{h} ({x},{y})"
                    );
                }
            }
        }
        map.compute(&[0; 64], 8, 8);
        assert!(map.codes().is_empty());
    }

    #[test]
    fn a_row_scores_as_each_window_alone() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(45);
        let model = super::super::model::parse(super::super::MODEL_BYTES, "bundled").unwrap();
        let (w, h) = (120, 60);
        // A smooth image (faces are smooth) with noise, so that windows pass different
        // numbers of groups.
        let img: Vec<u8> = (0..w * h)
            .map(|i| {
                ((i % w) as f32 * 1.7 + (i / w) as f32 * 0.9) as u8 ^ rng.random_range(0..24u8)
            })
            .collect();
        let mut map = LabMap::default();
        map.compute(&img, w, h);
        let starts: Vec<usize> = (0..=h - 40)
            .step_by(3)
            .flat_map(|y| (0..=w - 40).step_by(2).map(move |x| y * w + x))
            .collect();
        let mut passed = Vec::new();
        let mut total = 0;
        for branch in &model.hierarchies[0] {
            let super::super::model::Stage::Lab(stage) = &branch.stages[0] else {
                panic!("the first hierarchy is LAB");
            };
            let mut scan = LabScan::default();
            scan.prepare(stage, w);
            scan.score_row(stage, map.codes(), &starts, &mut passed);
            let want: Vec<(usize, f32)> = starts
                .iter()
                .enumerate()
                .filter_map(|(k, &at)| scan.score(stage, map.codes(), at).map(|s| (k, s)))
                .collect();
            assert_eq!(passed, want);
            total += want.len();
        }
        assert!(total < 3 * starts.len(), "every window passed");
    }

    #[test]
    fn std_dev_check_from_the_definition() {
        // Two levels 20 apart, half and half: deviation exactly 10, not over it.
        let img: Vec<u8> = (0..16)
            .map(|i| if i % 2 == 0 { 100 } else { 120 })
            .collect();
        assert!(!passes_std_dev(&img, 4, 0, 0, 4));
        let img: Vec<u8> = (0..16)
            .map(|i| if i % 2 == 0 { 100 } else { 122 })
            .collect();
        assert!(passes_std_dev(&img, 4, 0, 0, 4));
    }
}
