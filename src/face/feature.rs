//! The feature vector of a normalised face, the input of the PCA/LDA subspace model:
//! weighted blocks of histograms of edge orientation per cell from the wavelet edge map of
//! the Tan-Triggs crop (HOG-like: soft binning in angle and space, overlapping 2×2-cell
//! blocks, L2-Hys normalisation), at one or two cell sizes, uniform LBP histograms, and
//! optionally the smoothed crop pixels. [`feature_layout`] says where each channel lies in
//! the vector, so that the subspace model can fit one projection per channel.

use crate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_edges};
use crate::face::NormalisedFace;
use crate::face::augment::{AugmentOptions, augmented_crops};
use crate::face::illumination::{blur_into, gaussian_taps};
use crate::face::lines::crop_to_u8;
use crate::plane::Plane;

/// Version of the feature vector [`features`] computes. Raised whenever the vector changes
/// (what it holds, its order or its defaults), so that a model fitted on older features is
/// refused instead of scored wrongly. 1: edge-orientation histograms only (first round);
/// 2: edge-orientation and LBP channels, fitted one projection per channel.
pub const FEATURE_VERSION: u32 = 2;

/// Which descriptors make up the feature vector, and their weights.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureOptions {
    /// Weight of the pixel block (0 leaves it out); the block has unit L2 norm before.
    pub pixel_weight: f32,
    /// Smoothing of the pixel block (Gaussian σ in pixels; 0 = none).
    pub pixel_sigma: f32,
    /// Weight of the orientation-histogram block (0 leaves it out).
    pub orientation_weight: f32,
    /// Cell side in pixels.
    pub cell: usize,
    /// A second, coarser cell side for a second histogram block (0 = none).
    pub coarse_cell: usize,
    /// Orientation bins over [0, π) (edge direction without sign).
    pub bins: usize,
    /// Power applied to every normalised histogram value (1 = none, 0.5 = the square root
    /// of the Hellinger kernel, which tames dominant bins).
    pub power: f32,
    /// Weight of the local-binary-pattern block (uniform LBP(8,1) histograms per cell,
    /// square-rooted; 0 leaves it out).
    pub lbp_weight: f32,
    /// Cell side of the LBP histograms in pixels.
    pub lbp_cell: usize,
    /// Wavelet edge settings for the orientation blocks.
    pub edges: WaveletEdgeOptions,
}

impl Default for FeatureOptions {
    /// Orientation histograms at two scales (6 and 12 px cells, 9 bins, square root of the
    /// normalised values): 4608 values for the default 64×80 crop, then uniform LBP(8,1)
    /// histograms in 8 px cells (80 cells × 59 = 4720 values), the two channels weighted
    /// equally. First round, with a PCA(40)+LDA and cosine on AT&T 5/5, rank-1: pixels
    /// 72.5%, smoothed pixels 84.5%, 8 px histograms 96.5%, 6+12 px 99.0%; the square root
    /// lowers the EER from 1.04% to 1.0%. This round (issue 11), on a tuning split of AT&T
    /// images 1-5 only (enrol 1-3, probe 4-5), one PCA/LDA per channel with the cosines
    /// averaged: orientation alone rank-1 95.0% / EER 1.22%, LBP alone 96.25% / 1.04%,
    /// both 96.25% / 0.10%; adding smoothed pixels as a third channel gave nothing (EER
    /// 0.21%, open set lower).
    fn default() -> Self {
        FeatureOptions {
            pixel_weight: 0.0,
            pixel_sigma: 2.0,
            orientation_weight: 1.0,
            cell: 6,
            coarse_cell: 12,
            bins: 9,
            power: 0.5,
            lbp_weight: 1.0,
            lbp_cell: 8,
            // One level: on AT&T open set 87% at FPIR 1% against 84% with two levels.
            edges: WaveletEdgeOptions {
                levels: 1,
                ..WaveletEdgeOptions::default()
            },
        }
    }
}

/// Where the channels of a feature vector lie, in vector order: lengths (0 = channel
/// absent) and the weights [`FeatureOptions`] gives them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureLayout {
    /// Smoothed pixels (first).
    pub pixels: usize,
    /// Edge-orientation histograms, fine then coarse cells (second).
    pub orientation: usize,
    /// LBP histograms (third).
    pub lbp: usize,
    /// The weights of the three, in the same order.
    pub weights: [f32; 3],
}

impl FeatureLayout {
    /// The present channels as (length, weight), in vector order.
    pub fn channels(&self) -> Vec<FeatureChannel> {
        [self.pixels, self.orientation, self.lbp]
            .into_iter()
            .zip(self.weights)
            .filter(|&(len, _)| len > 0)
            .map(|(len, weight)| FeatureChannel { len, weight })
            .collect()
    }

    /// Total length of the vector.
    pub fn len(&self) -> usize {
        self.pixels + self.orientation + self.lbp
    }

    /// True when no channel is present.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One channel of a [`FeatureLayout`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureChannel {
    /// Number of consecutive values.
    pub len: usize,
    /// The channel's weight.
    pub weight: f32,
}

fn orientation_len(w: usize, h: usize, cell: usize, bins: usize) -> usize {
    let cell = cell.max(2);
    let (cw, ch) = (w / cell, h / cell);
    if cw < 2 || ch < 2 {
        return 0;
    }
    (cw - 1) * (ch - 1) * 4 * bins.max(2)
}

/// The layout of [`features_with`]`(face, options)` for a `width × height` crop.
pub fn feature_layout(width: usize, height: usize, options: &FeatureOptions) -> FeatureLayout {
    let pixels = if options.pixel_weight > 0.0 {
        width * height
    } else {
        0
    };
    let orientation = if options.orientation_weight > 0.0 {
        orientation_len(width, height, options.cell, options.bins)
            + if options.coarse_cell > 0 {
                orientation_len(width, height, options.coarse_cell, options.bins)
            } else {
                0
            }
    } else {
        0
    };
    let lbp = if options.lbp_weight > 0.0 {
        let cell = options.lbp_cell.max(2);
        (width / cell) * (height / cell) * 59
    } else {
        0
    };
    FeatureLayout {
        pixels,
        orientation,
        lbp,
        weights: [
            options.pixel_weight,
            options.orientation_weight,
            options.lbp_weight,
        ],
    }
}

/// The feature vectors an enrolled face contributes: its own ([`features`]) first, then one
/// per copy of [`augmented_crops`] with `augment`.
pub fn enrolment_features(face: &NormalisedFace, augment: &AugmentOptions) -> Vec<Vec<f32>> {
    let mut out = vec![features(face)];
    for crop in augmented_crops(&face.crop, augment) {
        let copy = NormalisedFace {
            face: face.face,
            crop,
            faces_found: face.faces_found,
        };
        out.push(features(&copy));
    }
    out
}

/// The feature vector with the default options (fixed length for a given crop size).
pub fn features(face: &NormalisedFace) -> Vec<f32> {
    features_with(face, &FeatureOptions::default())
}

/// The feature vector with explicit options.
pub fn features_with(face: &NormalisedFace, options: &FeatureOptions) -> Vec<f32> {
    let mut out = Vec::new();
    let (w, h) = face.crop.dims();
    if options.pixel_weight > 0.0 {
        if options.pixel_sigma > 0.0 {
            let mut tmp = Plane::new(w, h);
            let mut sm = Plane::new(w, h);
            blur_into(
                &face.crop,
                &gaussian_taps(options.pixel_sigma),
                &mut tmp,
                &mut sm,
            );
            push_normalised(&mut out, sm.data(), options.pixel_weight);
        } else {
            push_normalised(&mut out, face.crop.data(), options.pixel_weight);
        }
    }
    if options.orientation_weight > 0.0 {
        let block = orientation_histograms(&face.crop, options.cell, options);
        push_normalised(&mut out, &block, options.orientation_weight);
        if options.coarse_cell > 0 {
            let block = orientation_histograms(&face.crop, options.coarse_cell, options);
            push_normalised(&mut out, &block, options.orientation_weight);
        }
    }
    if options.lbp_weight > 0.0 {
        let block = lbp_histograms(&face.crop, options.lbp_cell);
        push_normalised(&mut out, &block, options.lbp_weight);
    }
    out
}

/// Uniform LBP(8, 1) code → histogram bin (58 uniform patterns, then one for the rest).
fn uniform_bins() -> [u8; 256] {
    let mut table = [58u8; 256];
    let mut next = 0u8;
    for code in 0..256u32 {
        let rotated = (code >> 1) | ((code & 1) << 7);
        if (code ^ rotated).count_ones() <= 2 {
            table[code as usize] = next;
            next += 1;
        }
    }
    table
}

/// Square-rooted, per-cell normalised histograms of uniform LBP(8, 1) codes.
pub fn lbp_histograms(crop: &Plane<f32>, cell: usize) -> Vec<f32> {
    const BINS: usize = 59;
    let (w, h) = crop.dims();
    let cell = cell.max(2);
    let (cw, ch) = (w / cell, h / cell);
    let mut hist = vec![0.0f32; cw * ch * BINS];
    if cw == 0 || ch == 0 || w < 3 || h < 3 {
        return hist;
    }
    let table = uniform_bins();
    const RING: [(isize, isize); 8] = [
        (-1, -1),
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
    ];
    for y in 1..(ch * cell).min(h - 1) {
        for x in 1..(cw * cell).min(w - 1) {
            let c = crop.get(x, y);
            let mut code = 0usize;
            for (k, (dx, dy)) in RING.iter().enumerate() {
                let v = crop.get((x as isize + dx) as usize, (y as isize + dy) as usize);
                if v >= c {
                    code |= 1 << k;
                }
            }
            let base = ((y / cell) * cw + x / cell) * BINS;
            hist[base + usize::from(table[code])] += 1.0;
        }
    }
    for cellh in hist.chunks_mut(BINS) {
        let sum: f32 = cellh.iter().sum();
        if sum > 0.0 {
            cellh.iter_mut().for_each(|v| *v = (*v / sum).sqrt());
        }
    }
    hist
}

/// Appends `block` scaled to L2 norm `weight` (zeros stay zeros).
fn push_normalised(out: &mut Vec<f32>, block: &[f32], weight: f32) {
    let norm = block
        .iter()
        .map(|&v| f64::from(v) * f64::from(v))
        .sum::<f64>()
        .sqrt();
    let s = if norm > 0.0 {
        weight / norm as f32
    } else {
        0.0
    };
    out.extend(block.iter().map(|&v| v * s));
}

/// HOG-like block of orientation histograms of the crop's wavelet edges.
pub fn orientation_histograms(
    crop: &Plane<f32>,
    cell: usize,
    options: &FeatureOptions,
) -> Vec<f32> {
    let (w, h) = crop.dims();
    let cell = cell.max(2);
    let bins = options.bins.max(2);
    let (cw, ch) = (w / cell, h / cell);
    if cw < 2 || ch < 2 {
        return Vec::new();
    }
    let grey = crop_to_u8(crop);
    let (gx, gy, mag) = match wavelet_edges(&grey, &options.edges) {
        Ok(e) => (e.gx, e.gy, e.strength),
        Err(_) => (Plane::new(w, h), Plane::new(w, h), Plane::new(w, h)),
    };
    let mut hist = vec![0.0f32; cw * ch * bins];
    let bin_width = std::f32::consts::PI / bins as f32;
    for y in 0..ch * cell {
        // Cell coordinate of this pixel centre, for bilinear spatial weights.
        let cy = (y as f32 + 0.5) / cell as f32 - 0.5;
        let y0 = cy.floor();
        let fy = cy - y0;
        for x in 0..cw * cell {
            let m = mag.get(x, y);
            if m <= 0.0 {
                continue;
            }
            let mut a = gy.get(x, y).atan2(gx.get(x, y));
            if a < 0.0 {
                a += std::f32::consts::PI;
            }
            let b = a / bin_width - 0.5;
            let b0 = b.floor();
            let fb = b - b0;
            let b0i = (b0 as isize).rem_euclid(bins as isize) as usize;
            let b1i = (b0i + 1) % bins;
            let cx = (x as f32 + 0.5) / cell as f32 - 0.5;
            let x0 = cx.floor();
            let fx = cx - x0;
            for (dy, wy) in [(0isize, 1.0 - fy), (1, fy)] {
                let yy = y0 as isize + dy;
                if yy < 0 || yy >= ch as isize {
                    continue;
                }
                for (dx, wx) in [(0isize, 1.0 - fx), (1, fx)] {
                    let xx = x0 as isize + dx;
                    if xx < 0 || xx >= cw as isize {
                        continue;
                    }
                    let base = (yy as usize * cw + xx as usize) * bins;
                    let wv = m * wy * wx;
                    hist[base + b0i] += wv * (1.0 - fb);
                    hist[base + b1i] += wv * fb;
                }
            }
        }
    }
    // Overlapping 2×2-cell blocks, L2-Hys (clip at 0.2, renormalise).
    let mut out = Vec::with_capacity((cw - 1) * (ch - 1) * 4 * bins);
    let mut block = vec![0.0f32; 4 * bins];
    for by in 0..ch - 1 {
        for bx in 0..cw - 1 {
            for (k, (dx, dy)) in [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                let base = ((by + dy) * cw + bx + dx) * bins;
                block[k * bins..(k + 1) * bins].copy_from_slice(&hist[base..base + bins]);
            }
            l2_hys(&mut block);
            if options.power != 1.0 {
                block
                    .iter_mut()
                    .for_each(|v| *v = v.max(0.0).powf(options.power));
            }
            out.extend_from_slice(&block);
        }
    }
    out
}

fn l2_hys(v: &mut [f32]) {
    let norm = |v: &[f32]| (v.iter().map(|x| x * x).sum::<f32>() + 1e-6).sqrt();
    let n = norm(v);
    v.iter_mut().for_each(|x| *x = (*x / n).min(0.2));
    let n = norm(v);
    v.iter_mut().for_each(|x| *x /= n);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::FaceBox;

    fn face(crop: Plane<f32>) -> NormalisedFace {
        NormalisedFace {
            face: FaceBox {
                x: 0,
                y: 0,
                width: 64,
                height: 80,
                score: 0.0,
            },
            crop,
            faces_found: 1,
        }
    }

    #[test]
    fn uniform_table_has_58_patterns() {
        let t = uniform_bins();
        let mut seen: Vec<u8> = t.iter().copied().filter(|&b| b < 58).collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), 58);
        // Brute force: a code is uniform when its circular bit string changes at most twice.
        for (code, &bin) in t.iter().enumerate() {
            let changes = (0..8)
                .filter(|&k| ((code >> k) & 1) != ((code >> ((k + 1) % 8)) & 1))
                .count();
            assert_eq!(bin < 58, changes <= 2, "code {code:08b}");
        }
    }

    #[test]
    fn feature_length_is_fixed_and_values_finite() {
        let o = FeatureOptions::default();
        let a = features(&face(Plane::from_fn(64, 80, |x, y| {
            ((x * 7 + y * 3) % 13) as f32
        })));
        let b = features(&face(Plane::filled(64, 80, 0.0)));
        assert_eq!(a.len(), b.len());
        // 6 px cells: 10×13 cells, 9×12 blocks; 12 px: 5×6 cells, 4×5 blocks; 36 per block;
        // then LBP in 8 px cells: 8×10 cells of 59 bins.
        assert_eq!(a.len(), (9 * 12 + 4 * 5) * 4 * o.bins + 8 * 10 * 59);
        let layout = feature_layout(64, 80, &o);
        assert_eq!(layout.len(), a.len());
        assert_eq!(
            layout.channels(),
            vec![
                FeatureChannel {
                    len: (9 * 12 + 4 * 5) * 4 * o.bins,
                    weight: 1.0
                },
                FeatureChannel {
                    len: 8 * 10 * 59,
                    weight: 1.0
                }
            ]
        );
        // every other combination: the layout is the length features_with gives
        for (pw, ow, lw, coarse) in [
            (1.0, 0.0, 0.0, 0),
            (1.0, 1.0, 0.0, 0),
            (0.0, 1.0, 1.0, 0),
            (0.5, 1.0, 2.0, 12),
        ] {
            let o = FeatureOptions {
                pixel_weight: pw,
                orientation_weight: ow,
                lbp_weight: lw,
                coarse_cell: coarse,
                ..FeatureOptions::default()
            };
            let v = features_with(&face(Plane::filled(64, 80, 1.0)), &o);
            assert_eq!(feature_layout(64, 80, &o).len(), v.len(), "{o:?}");
        }
        assert!(a.iter().chain(&b).all(|v| v.is_finite()));
    }

    #[test]
    fn vertical_edges_fill_the_horizontal_gradient_bin() {
        // Vertical stripes: gradients point along x, orientation 0 → bin 0 (and its
        // circular neighbour, by soft binning).
        let crop = Plane::from_fn(64, 80, |x, _| if (x / 4) % 2 == 0 { -5.0 } else { 5.0 });
        let o = FeatureOptions::default();
        let h = orientation_histograms(&crop, 6, &o);
        let mut per_bin = vec![0.0f32; o.bins];
        for (i, v) in h.iter().enumerate() {
            per_bin[i % o.bins] += v;
        }
        let total: f32 = per_bin.iter().sum();
        assert!(
            (per_bin[0] + per_bin[o.bins - 1]) > 0.6 * total,
            "{per_bin:?}"
        );
    }
}
