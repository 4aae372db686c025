//! Our evaluator of the SeetaFace funnel-structured cascade (Wu et al., Neurocomputing
//! 2017) on the bundled model: an image pyramid scanned by LAB boosted classifiers, their
//! windows merged and then checked and re-boxed by SURF-MLP stages.
//!
//! It computes what the `rustface` port computes (same pyramid, windows, features, merging
//! and box regression; `tests/it/scenes.rs` compares boxes and scores with it) at about a
//! third of the cost: the LAB map is built with vectorised box sums and comparisons
//! instead of three integral images, a row of windows is scored ten weak learners at a
//! time (rejected windows drop out after each group), the resampling weights are computed
//! once per row and column instead of per pixel, the merging compares a box only with the
//! boxes within its reach, and the perceptrons' dot products run in eight partial sums (so
//! scores differ from `rustface`'s sequential sums in the last bits).
//!
//! Where the time goes, on a 640×480 scene searched from 24 px (the frame enlarged to
//! 1067×800, 11 levels, about 110,000 windows): the three LAB branches make about ten
//! million table lookups, then about 4,800 windows are cropped, resampled to 40×40 and
//! described for the SURF-MLP stages (3,600, 1,000 and 230 per stage). Each of the two
//! halves is several times the 20 ms a frame should take (`wavegate bench detect` measures them; README, "Face sizes searched").

mod lab;
mod model;
mod resize;
mod surf;

use std::cmp::Ordering;

use crate::error::Result;
use model::{Model, Stage};

/// The window side every stage works on.
const WINDOW: usize = surf::WINDOW;

/// The bundled SeetaFace frontal model, BSD-2 (see `src/face/model/README.md`).
pub(crate) static MODEL_BYTES: &[u8] = include_bytes!("../model/seeta_fd_frontal_v1.0.bin");

/// A window in the searched image: a square box and its (merged) score.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Candidate {
    /// Left column (may be negative after box regression).
    pub x: i32,
    /// Top row (may be negative after box regression).
    pub y: i32,
    /// Side in pixels.
    pub side: u32,
    /// Score: a stage's output, summed over the windows merged into this one.
    pub score: f64,
}

/// How the cascade scans an image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ScanOptions {
    /// Largest face side searched, in image pixels (at least the 40 px window).
    pub max_face: usize,
    /// Ratio between adjacent pyramid levels, in (0, 1).
    pub pyramid_scale: f32,
    /// Window step in level pixels (≥ 1).
    pub step: usize,
    /// Final merged score a face needs.
    pub score_threshold: f64,
}

/// The loaded cascade and its buffers; build once, scan many images.
#[derive(Debug)]
pub(crate) struct Funnel {
    model: Model,
    level: Vec<u8>,
    resize: resize::ResizeScratch,
    lab: lab::LabMap,
    scans: Vec<lab::LabScan>,
    starts: Vec<usize>,
    passed: Vec<(usize, f32)>,
    crop: Vec<u8>,
    window: Vec<u8>,
    surf: surf::SurfMap,
    mlp: surf::MlpScratch,
}

impl Funnel {
    /// Loads the bundled model.
    pub(crate) fn new() -> Result<Self> {
        let model = model::parse(MODEL_BYTES, "src/face/model/seeta_fd_frontal_v1.0.bin")?;
        let scans = model.hierarchies[0]
            .iter()
            .map(|_| lab::LabScan::default())
            .collect();
        Ok(Funnel {
            model,
            level: Vec::new(),
            resize: resize::ResizeScratch::default(),
            lab: lab::LabMap::default(),
            scans,
            starts: Vec::new(),
            passed: Vec::new(),
            crop: Vec::new(),
            window: Vec::new(),
            surf: surf::SurfMap::default(),
            mlp: surf::MlpScratch::default(),
        })
    }

    /// The faces in the `width × height` row-major grey `image`, best first.
    pub(crate) fn detect(
        &mut self,
        image: &[u8],
        width: usize,
        height: usize,
        options: &ScanOptions,
    ) -> Vec<Candidate> {
        if width < WINDOW || height < WINDOW || image.len() < width * height {
            return Vec::new();
        }
        let mut current = self.scan_pyramid(image, width, height, options);
        for branch in &mut current {
            *branch = non_maximum_suppression(std::mem::take(branch), 0.8);
        }
        let n_hier = self.model.hierarchies.len();
        for h in 1..n_hier {
            let mut next = Vec::with_capacity(self.model.hierarchies[h].len());
            for b in 0..self.model.hierarchies[h].len() {
                let branch = &self.model.hierarchies[h][b];
                let mut windows: Vec<Candidate> = branch
                    .sources
                    .iter()
                    .flat_map(|&s| current.get(s).into_iter().flatten().copied())
                    .collect();
                let n_stage = branch.stages.len();
                for k in 0..n_stage {
                    let Stage::Surf(stage) = &self.model.hierarchies[h][b].stages[k] else {
                        // The model reader accepts only SURF-MLP stages after the first
                        // hierarchy; nothing to do for anything else.
                        continue;
                    };
                    windows.retain_mut(|c| {
                        check_window(
                            stage,
                            c,
                            image,
                            width,
                            height,
                            &mut self.crop,
                            &mut self.window,
                            &mut self.resize,
                            &mut self.surf,
                            &mut self.mlp,
                        )
                    });
                    if k + 1 < n_stage {
                        windows = non_maximum_suppression(windows, 0.8);
                    } else if h + 1 == n_hier {
                        windows = non_maximum_suppression(windows, 0.3);
                    }
                }
                next.push(windows);
            }
            current = next;
        }
        let mut faces = current.into_iter().next().unwrap_or_default();
        faces.retain(|c| c.score >= options.score_threshold);
        faces
    }

    /// Every window of every pyramid level that each first-hierarchy branch passes, per
    /// branch, in image pixels.
    fn scan_pyramid(
        &mut self,
        image: &[u8],
        width: usize,
        height: usize,
        options: &ScanOptions,
    ) -> Vec<Vec<Candidate>> {
        let mut out = vec![Vec::new(); self.model.hierarchies[0].len()];
        let side = width.min(height).min(options.max_face.max(WINDOW));
        let min_scale = WINDOW as f32 / side as f32;
        let mut scale = 1.0f32;
        let step = options.step.max(1);
        while scale >= min_scale {
            // SeetaFace's level sizes (truncated) and its resampling from the full image.
            let lw = (width as f32 * scale) as usize;
            let lh = (height as f32 * scale) as usize;
            let level_scale = scale;
            scale *= options.pyramid_scale;
            if lw < WINDOW || lh < WINDOW {
                continue;
            }
            resize::resize_into(
                image,
                width,
                height,
                lw,
                lh,
                &mut self.level,
                &mut self.resize,
            );
            self.lab.compute(&self.level, lw, lh);
            let stride = self.lab.width();
            let branches = &self.model.hierarchies[0];
            for (scan, branch) in self.scans.iter_mut().zip(branches) {
                if let Stage::Lab(stage) = &branch.stages[0] {
                    scan.prepare(stage, stride);
                }
            }
            let side = (WINDOW as f32 / level_scale + 0.5) as u32;
            let codes = self.lab.codes();
            for y in (0..=lh - WINDOW).step_by(step) {
                self.starts.clear();
                self.starts
                    .extend((0..=lw - WINDOW).step_by(step).map(|x| y * stride + x));
                for ((scan, branch), found) in self.scans.iter_mut().zip(branches).zip(&mut out) {
                    let Stage::Lab(stage) = &branch.stages[0] else {
                        continue;
                    };
                    scan.score_row(stage, codes, &self.starts, &mut self.passed);
                    for &(k, score) in &self.passed {
                        let x = k * step;
                        if lab::passes_std_dev(&self.level, lw, x, y, WINDOW) {
                            found.push(Candidate {
                                x: (x as f32 / level_scale + 0.5) as i32,
                                y: (y as f32 / level_scale + 0.5) as i32,
                                side,
                                score: f64::from(score),
                            });
                        }
                    }
                }
            }
        }
        out
    }
}

/// Runs one SURF-MLP stage on a window of `image`: on a pass, re-boxes and re-scores it and
/// returns true.
#[allow(clippy::too_many_arguments)]
fn check_window(
    stage: &model::SurfStage,
    c: &mut Candidate,
    image: &[u8],
    width: usize,
    height: usize,
    crop: &mut Vec<u8>,
    window: &mut Vec<u8>,
    resize: &mut resize::ResizeScratch,
    surf: &mut surf::SurfMap,
    mlp: &mut surf::MlpScratch,
) -> bool {
    let side = c.side as i64;
    if side < 2 || i64::from(c.x) + side <= 0 || i64::from(c.y) + side <= 0 {
        return false;
    }
    // The window with zeros outside the image, scaled to the stage's 40 px.
    let s = c.side as usize;
    crop.clear();
    crop.resize(s * s, 0);
    for (j, row) in crop.chunks_exact_mut(s).enumerate() {
        let y = i64::from(c.y) + j as i64;
        if y < 0 || y >= height as i64 {
            continue;
        }
        let x0 = i64::from(c.x).max(0);
        let x1 = (i64::from(c.x) + side).min(width as i64);
        if x0 >= x1 {
            continue;
        }
        let src = &image[y as usize * width..][x0 as usize..x1 as usize];
        let at = (x0 - i64::from(c.x)) as usize;
        row[at..at + src.len()].copy_from_slice(src);
    }
    resize::resize_into(crop, s, s, WINDOW, WINDOW, window, resize);
    surf.compute(window);
    let out = surf::evaluate(stage, surf, mlp);
    if out.score <= stage.threshold {
        return false;
    }
    // SeetaFace's regression, from the box clamped to the image's top-left (its window
    // copy moves a box that starts outside to 0 before it regresses).
    let w = c.side as f32;
    let (x, y) = (c.x.max(0) as f32, c.y.max(0) as f32);
    let [dx, dy, ds] = out.regression;
    let new_side = ((ds * 2.0 - 1.0) * w + w + 0.5).floor();
    c.x = ((dx * 2.0 - 1.0) * w + x + (w - new_side) * 0.5 + 0.5).floor() as i32;
    c.y = ((dy * 2.0 - 1.0) * w + y + (w - new_side) * 0.5 + 0.5).floor() as i32;
    c.side = new_side as u32;
    c.score = f64::from(out.score);
    true
}

/// SeetaFace's greedy merging: best score first, every later box overlapping it by more
/// than `iou` (inclusive pixel boxes) is dropped and its score added to the kept one.
///
/// The same result as comparing every pair, but a kept box is compared only with the boxes
/// whose left column lies within its reach (found in a column-sorted index): a square of
/// side `b` overlaps a square of side `a` by more than `iou` only if `b ≤ a / √iou` and
/// their columns differ by less than that. Merged scores are added in score order, as in
/// the all-pairs loop.
pub(crate) fn non_maximum_suppression(mut boxes: Vec<Candidate>, iou: f32) -> Vec<Candidate> {
    boxes.sort_by(|a, b| b.score.partial_cmp(&a.score).unwrap_or(Ordering::Equal));
    let mut by_x: Vec<usize> = (0..boxes.len()).collect();
    by_x.sort_by_key(|&k| boxes[k].x);
    let xs: Vec<i64> = by_x.iter().map(|&k| i64::from(boxes[k].x)).collect();
    let reach = 1.0 / f64::from(iou.max(0.01)).sqrt();
    let mut merged = vec![false; boxes.len()];
    let mut hits = Vec::new();
    let mut out = Vec::new();
    for i in 0..boxes.len() {
        if merged[i] {
            continue;
        }
        merged[i] = true;
        let a = boxes[i];
        let (ax2, ay2) = (a.x + a.side as i32 - 1, a.y + a.side as i32 - 1);
        let area_a = (u64::from(a.side) * u64::from(a.side)) as f32;
        let left = i64::from(a.x) - (f64::from(a.side) * reach).ceil() as i64 - 1;
        let right = i64::from(a.x) + i64::from(a.side);
        let from = xs.partition_point(|&x| x < left);
        hits.clear();
        for (&j, &bx) in by_x[from..].iter().zip(&xs[from..]) {
            if bx > right {
                break;
            }
            if j <= i || merged[j] {
                continue;
            }
            let b = boxes[j];
            let w = ax2.min(b.x + b.side as i32 - 1) - a.x.max(b.x) + 1;
            let h = ay2.min(b.y + b.side as i32 - 1) - a.y.max(b.y) + 1;
            if w <= 0 || h <= 0 {
                continue;
            }
            let inter = (w as i64 * h as i64) as f32;
            let union = area_a + (u64::from(b.side) * u64::from(b.side)) as f32 - inter;
            if inter / union > iou {
                hits.push(j);
            }
        }
        hits.sort_unstable();
        let mut score = a.score;
        for &j in &hits {
            merged[j] = true;
            score += boxes[j].score;
        }
        out.push(Candidate { score, ..a });
    }
    out
}

/// The all-pairs merging, the reference of [`non_maximum_suppression`].
#[cfg(test)]
fn non_maximum_suppression_all_pairs(mut boxes: Vec<Candidate>, iou: f32) -> Vec<Candidate> {
    boxes.sort_by(|a, b| b.score.partial_cmp(&a.score).unwrap_or(Ordering::Equal));
    let mut merged = vec![false; boxes.len()];
    let mut out = Vec::new();
    for i in 0..boxes.len() {
        if merged[i] {
            continue;
        }
        merged[i] = true;
        let a = boxes[i];
        let (ax2, ay2) = (a.x + a.side as i32 - 1, a.y + a.side as i32 - 1);
        let area_a = (u64::from(a.side) * u64::from(a.side)) as f32;
        let mut score = a.score;
        for j in i + 1..boxes.len() {
            if merged[j] {
                continue;
            }
            let b = boxes[j];
            let w = ax2.min(b.x + b.side as i32 - 1) - a.x.max(b.x) + 1;
            let h = ay2.min(b.y + b.side as i32 - 1) - a.y.max(b.y) + 1;
            if w <= 0 || h <= 0 {
                continue;
            }
            let inter = (w as i64 * h as i64) as f32;
            let union = area_a + (u64::from(b.side) * u64::from(b.side)) as f32 - inter;
            if inter / union > iou {
                merged[j] = true;
                score += b.score;
            }
        }
        out.push(Candidate { score, ..a });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merging_keeps_the_best_and_adds_the_overlapping_scores() {
        let c = |x, y, side, score| Candidate { x, y, side, score };
        let out = non_maximum_suppression(
            vec![
                c(0, 0, 40, 1.0),
                c(1, 0, 40, 3.0),
                c(100, 0, 40, 2.0),
                c(20, 0, 40, 0.5),
            ],
            0.8,
        );
        assert_eq!(
            out,
            [c(1, 0, 40, 4.0), c(100, 0, 40, 2.0), c(20, 0, 40, 0.5)]
        );
    }

    #[test]
    fn merging_equals_the_all_pairs_loop() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(44);
        for (n, iou) in [(50, 0.3), (400, 0.8), (400, 0.3), (1500, 0.8)] {
            let boxes: Vec<Candidate> = (0..n)
                .map(|_| Candidate {
                    x: rng.random_range(-30..300),
                    y: rng.random_range(-30..300),
                    side: rng.random_range(2..120),
                    // Few distinct scores, so that ties keep their order.
                    score: f64::from(rng.random_range(0..20u8)) * 0.25,
                })
                .collect();
            assert_eq!(
                non_maximum_suppression(boxes.clone(), iou),
                non_maximum_suppression_all_pairs(boxes, iou),
                "{n} boxes at {iou}"
            );
        }
    }
}
