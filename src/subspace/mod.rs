//! The subspace model: PCA (Eigenfaces) or PCA followed by LDA (Fisherfaces), fitted once
//! with faer and stored as one composed projection matrix per channel of the feature vector,
//! so that projecting a face is one matrix-vector product per channel followed by L2
//! normalisation. With several channels (say edge-orientation and LBP histograms) each gets
//! its own PCA/LDA, and the cosine of two templates is the weighted mean of the channels'
//! cosines (score-level fusion).
//!
//! ```
//! # fn main() -> wavegate::Result<()> {
//! use wavegate::subspace::{Projection, SubspaceModel, SubspaceOptions};
//! // four samples of two people in three dimensions
//! let samples = vec![
//!     vec![1.0, 0.1, 0.0], vec![1.1, 0.0, 0.1],
//!     vec![0.0, 1.0, 0.1], vec![0.1, 1.1, 0.0],
//! ];
//! let labels = [0, 0, 1, 1];
//! let model = SubspaceModel::fit(&samples, &labels, &SubspaceOptions::default())?;
//! assert_eq!(model.projection(), Projection::PcaLda);
//! let template = model.project(&samples[0])?;
//! assert_eq!(template.len(), model.output_dim());
//! let back = SubspaceModel::from_bytes(&model.to_bytes())?;
//! assert_eq!(back, model);
//! # Ok(()) }
//! ```

mod codec;
pub mod lda;
pub mod pca;

use std::collections::HashMap;

use faer::Mat;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Which projection to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Projection {
    /// Principal component analysis only (Eigenfaces).
    Pca,
    /// PCA to `N − c` dimensions, then linear discriminant analysis (Fisherfaces).
    PcaLda,
}

/// How the projected axes are scaled before the final L2 normalisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Whitening {
    /// PCA: orthonormal principal directions (variance kept). LDA: discriminant directions
    /// of unit Euclidean length in the PCA space (classic Fisherfaces).
    None,
    /// PCA: each component divided by its standard deviation (unit variance). LDA: each
    /// direction scaled so that its within-class scatter `wᵀ S_w w` is 1.
    Whiten,
}

/// Why an LDA fit was replaced by PCA.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fallback {
    /// Only one class was given: there is nothing to discriminate.
    SingleClass,
    /// No class has two samples, so there is no within-class scatter (`N − c = 0`).
    NoWithinClassSamples,
}

impl std::fmt::Display for Fallback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fallback::SingleClass => write!(f, "lda needs at least 2 classes, fitted pca instead"),
            Fallback::NoWithinClassSamples => write!(
                f,
                "lda needs a class with at least 2 samples, fitted pca instead"
            ),
        }
    }
}

/// One slice of the feature vector with its own projection, as the caller lays it out for
/// [`SubspaceOptions::channels`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChannelSpec {
    /// Number of consecutive features in the channel.
    pub len: usize,
    /// Weight of the channel's cosine in the fused score (finite, > 0).
    pub weight: f32,
}

/// One fitted channel: `input_len` consecutive features projected to `output_len` template
/// values, L2-normalised to length `sqrt(weight / total weight)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Channel {
    /// Features taken.
    pub input_len: usize,
    /// Template values given.
    pub output_len: usize,
    /// Weight of the channel's cosine in the fused score.
    pub weight: f32,
}

/// The default LDA ridge of [`SubspaceOptions`].
pub const DEFAULT_REGULARISATION: f64 = 0.1;

/// Settings of [`SubspaceModel::fit`].
#[derive(Clone, Debug, PartialEq)]
pub struct SubspaceOptions {
    /// PCA only, or PCA then LDA.
    pub projection: Projection,
    /// Number of PCA components kept. `None`: all non-degenerate ones for
    /// [`Projection::Pca`], `N − c` for [`Projection::PcaLda`] (never more than `N − c`).
    pub pca_components: Option<usize>,
    /// Number of LDA directions kept; `None` = `c − 1` (never more than the PCA dimension).
    pub lda_components: Option<usize>,
    /// Axis scaling before L2 normalisation.
    pub whitening: Whitening,
    /// LDA ridge: `regularisation · trace(S_w)/k` is added to the diagonal of the
    /// within-class scatter (0 = plain Fisher LDA). Must be finite and ≥ 0. When `S_w` is
    /// singular at this value (duplicate images), the fit retries with ridges of 1e-9,
    /// 1e-6, 1e-4 and 1e-2 before giving up.
    pub regularisation: f64,
    /// How PCA is computed (the result is the same subspace).
    pub pca_method: pca::PcaMethod,
    /// How the feature vector splits into channels, each fitted on its own (the lengths
    /// must add up to the feature length); empty = one channel of weight 1.
    pub channels: Vec<ChannelSpec>,
}

impl Default for SubspaceOptions {
    /// Fisherfaces with unit-length directions (whitening the LDA axes by `S_w` amplifies
    /// the directions the training set happens to vary least along, and measured worse:
    /// 41.5% against 88.5% rank-1 on AT&T att-5-5 raw pixels), a ridge of 0.1 (88.5% →
    /// 92.5% there, and `S_w` is never singular), automatic PCA.
    fn default() -> Self {
        SubspaceOptions {
            projection: Projection::PcaLda,
            pca_components: None,
            lda_components: None,
            whitening: Whitening::None,
            regularisation: DEFAULT_REGULARISATION,
            pca_method: pca::PcaMethod::Auto,
            channels: Vec::new(),
        }
    }
}

/// A fitted projection: per channel `c`, `template_c = sqrt(w_c / Σw) · normalise(P_cᵀ (x_c −
/// mean_c))`, the channels' templates one after the other (so the whole template has unit
/// length and a dot product of two templates is the weighted mean of the channel cosines).
///
/// Stores the mean (`input_dim` values) and ONE composed `input_len × output_len` matrix per
/// channel (PCA, LDA and whitening multiplied together), in `f32`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "codec::ModelRepr", into = "codec::ModelRepr")]
pub struct SubspaceModel {
    projection: Projection,
    fallback: Option<Fallback>,
    whitening: Whitening,
    input_dim: usize,
    output_dim: usize,
    mean: Vec<f32>,
    /// Per channel, row-major `input_len × output_len`, one after the other.
    matrix: Vec<f32>,
    /// The channels, in feature order (at least one).
    channels: Vec<Channel>,
}

impl SubspaceModel {
    /// Fits the model on `samples` (one feature vector each, all the same length) with
    /// class `labels` (any numbers; equal numbers = same person).
    ///
    /// [`Projection::PcaLda`] with fewer than 2 classes, or with no class holding two
    /// samples, fits PCA instead; [`SubspaceModel::fallback`] says so.
    pub fn fit(samples: &[Vec<f32>], labels: &[usize], options: &SubspaceOptions) -> Result<Self> {
        let n = samples.len();
        if n < 2 {
            return Err(Error::TooFew {
                what: "subspace fit samples",
                needed: 2,
                got: n,
            });
        }
        if labels.len() != n {
            return Err(Error::Shape {
                what: "subspace fit labels",
                expected: format!("{n} (one per sample)"),
                got: labels.len().to_string(),
            });
        }
        let d = samples[0].len();
        if d == 0 {
            return Err(Error::Empty {
                what: "subspace fit sample vector",
                expected: "at least one feature",
            });
        }
        for (i, s) in samples.iter().enumerate() {
            if s.len() != d {
                return Err(Error::Shape {
                    what: "subspace fit sample length",
                    expected: d.to_string(),
                    got: format!("{} (sample {i})", s.len()),
                });
            }
            if let Some(j) = s.iter().position(|v| !v.is_finite()) {
                return Err(Error::Degenerate {
                    what: format!("subspace fit sample {i}"),
                    reason: format!("non-finite value at index {j}"),
                });
            }
        }
        if !(options.regularisation.is_finite() && options.regularisation >= 0.0) {
            return Err(Error::Parameter {
                name: "regularisation",
                value: options.regularisation.to_string(),
                expected: "a finite number >= 0",
            });
        }
        for (name, v) in [
            ("pca_components", options.pca_components),
            ("lda_components", options.lda_components),
        ] {
            if v == Some(0) {
                return Err(Error::Parameter {
                    name,
                    value: "0".into(),
                    expected: "at least 1 (or None for the default)",
                });
            }
        }

        let specs = if options.channels.is_empty() {
            vec![ChannelSpec {
                len: d,
                weight: 1.0,
            }]
        } else {
            options.channels.clone()
        };
        let total: usize = specs.iter().map(|c| c.len).sum();
        if total != d || specs.iter().any(|c| c.len == 0) {
            return Err(Error::Shape {
                what: "subspace channel lengths",
                expected: format!("non-zero lengths adding up to the feature length {d}"),
                got: format!("{:?}", specs.iter().map(|c| c.len).collect::<Vec<_>>()),
            });
        }
        if let Some(c) = specs
            .iter()
            .find(|c| !(c.weight.is_finite() && c.weight > 0.0))
        {
            return Err(Error::Parameter {
                name: "channel weight",
                value: c.weight.to_string(),
                expected: "a finite number > 0",
            });
        }

        // dense class indices
        let mut index: HashMap<usize, usize> = HashMap::new();
        let dense: Vec<usize> = labels
            .iter()
            .map(|l| {
                let next = index.len();
                *index.entry(*l).or_insert(next)
            })
            .collect();
        let classes = index.len();

        let (projection, fallback) = match options.projection {
            Projection::Pca => (Projection::Pca, None),
            Projection::PcaLda if classes < 2 => (Projection::Pca, Some(Fallback::SingleClass)),
            Projection::PcaLda if n <= classes => {
                (Projection::Pca, Some(Fallback::NoWithinClassSamples))
            }
            Projection::PcaLda => (Projection::PcaLda, None),
        };
        let mut mean = Vec::with_capacity(d);
        let mut matrix = Vec::new();
        let mut channels = Vec::with_capacity(specs.len());
        let mut start = 0;
        for spec in &specs {
            let fitted = fit_channel(
                samples,
                start..start + spec.len,
                &dense,
                classes,
                projection,
                options,
            )?;
            start += spec.len;
            channels.push(Channel {
                input_len: spec.len,
                output_len: fitted.output_len,
                weight: spec.weight,
            });
            mean.extend(fitted.mean);
            matrix.extend(fitted.matrix);
        }
        let output_dim = channels.iter().map(|c| c.output_len).sum();
        if matrix.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical(
                "subspace fit produced non-finite projection values".into(),
            ));
        }
        Ok(SubspaceModel {
            projection,
            fallback,
            whitening: options.whitening,
            input_dim: d,
            output_dim,
            mean,
            matrix,
            channels,
        })
    }

    /// Projects one feature vector to an L2-normalised template of length
    /// [`output_dim`](Self::output_dim).
    pub fn project(&self, x: &[f32]) -> Result<Vec<f32>> {
        let mut out = Vec::with_capacity(self.output_dim);
        self.project_into(x, &mut out)?;
        Ok(out)
    }

    /// [`project`](Self::project) into a caller-kept buffer (resized to `output_dim`).
    ///
    /// Fails on a vector of the wrong length, with non-finite values, or one that equals
    /// the model mean in the subspace (its direction is undefined).
    pub fn project_into(&self, x: &[f32], out: &mut Vec<f32>) -> Result<()> {
        if x.len() != self.input_dim {
            return Err(Error::Shape {
                what: "subspace projection input",
                expected: self.input_dim.to_string(),
                got: x.len().to_string(),
            });
        }
        out.clear();
        out.resize(self.output_dim, 0.0);
        let total_weight: f32 = self.channels.iter().map(|c| c.weight).sum();
        let (mut at_in, mut at_out, mut at_matrix) = (0, 0, 0);
        for c in &self.channels {
            let o = c.output_len;
            let acc = &mut out[at_out..at_out + o];
            let rows = &self.matrix[at_matrix..at_matrix + c.input_len * o];
            let xs = &x[at_in..at_in + c.input_len];
            let ms = &self.mean[at_in..at_in + c.input_len];
            for ((&xi, &mi), row) in xs.iter().zip(ms).zip(rows.chunks_exact(o)) {
                let v = xi - mi;
                for (a, &w) in acc.iter_mut().zip(row) {
                    *a += v * w;
                }
            }
            let norm = acc.iter().map(|v| v * v).sum::<f32>().sqrt();
            if !norm.is_finite() {
                return Err(Error::Degenerate {
                    what: "subspace projection input".into(),
                    reason: "has non-finite values".into(),
                });
            }
            if norm > 0.0 {
                let s = (c.weight / total_weight).sqrt() / norm;
                acc.iter_mut().for_each(|v| *v *= s);
            }
            at_in += c.input_len;
            at_out += o;
            at_matrix += c.input_len * o;
        }
        // A channel equal to the mean contributes zeros; renormalise the rest.
        let norm = out.iter().map(|v| v * v).sum::<f32>().sqrt();
        if norm == 0.0 {
            return Err(Error::Degenerate {
                what: "subspace projection".into(),
                reason: "is zero (input equals the model mean): no direction".into(),
            });
        }
        if (norm - 1.0).abs() > 1e-6 {
            out.iter_mut().for_each(|v| *v /= norm);
        }
        Ok(())
    }

    /// Length of the feature vectors the model takes.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Length of the templates it gives.
    pub fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// The projection actually fitted (PCA when LDA fell back).
    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// Why LDA was replaced by PCA, if it was.
    pub fn fallback(&self) -> Option<Fallback> {
        self.fallback
    }

    /// The axis scaling that was folded into the matrix.
    pub fn whitening(&self) -> Whitening {
        self.whitening
    }

    /// The training mean subtracted before projecting.
    pub fn mean(&self) -> &[f32] {
        &self.mean
    }

    /// The composed projection matrices, per channel row-major `input_len × output_len`,
    /// one after the other (for one channel: row-major `input_dim × output_dim`).
    pub fn matrix(&self) -> &[f32] {
        &self.matrix
    }

    /// The channels, in feature order.
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// Versioned binary form (magic, version, dimensions, data, SHA-256 trailer).
    pub fn to_bytes(&self) -> Vec<u8> {
        codec::encode(self)
    }

    /// Reads [`to_bytes`](Self::to_bytes) output; damaged or truncated bytes give
    /// [`Error::Corrupt`], never a panic.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        codec::decode(bytes)
    }
}

/// One channel's mean and composed matrix.
struct FittedChannel {
    output_len: usize,
    mean: Vec<f32>,
    /// Row-major `input_len × output_len`.
    matrix: Vec<f32>,
}

/// Fits PCA or PCA+LDA on the features `range` of every sample.
fn fit_channel(
    samples: &[Vec<f32>],
    range: std::ops::Range<usize>,
    dense: &[usize],
    classes: usize,
    projection: Projection,
    options: &SubspaceOptions,
) -> Result<FittedChannel> {
    let n = samples.len();
    let d = range.len();
    let mut mean = vec![0.0f64; d];
    for s in samples {
        for (m, &v) in mean.iter_mut().zip(&s[range.clone()]) {
            *m += v as f64;
        }
    }
    for m in &mut mean {
        *m /= n as f64;
    }
    let centred = Mat::from_fn(n, d, |i, j| samples[i][range.start + j] as f64 - mean[j]);
    let composed: Mat<f64> = match projection {
        Projection::Pca => {
            let k = options.pca_components.unwrap_or(usize::MAX);
            let p = pca::fit(&centred, k, options.pca_method)?;
            let mut w = p.components;
            if options.whitening == Whitening::Whiten {
                for (j, var) in p.variances.iter().enumerate() {
                    let s = 1.0 / var.sqrt();
                    for x in w.col_mut(j).iter_mut() {
                        *x *= s;
                    }
                }
            }
            w
        }
        Projection::PcaLda => {
            let limit = n - classes;
            let k = options.pca_components.unwrap_or(limit).min(limit);
            let p = pca::fit(&centred, k, options.pca_method)?;
            let reduced = &centred * &p.components;
            let s = lda::scatter(&reduced, dense, classes);
            let r = options.lda_components.unwrap_or(classes - 1);
            let l = fit_lda_with_fallback_ridge(&s, r, options.regularisation)?;
            let mut w = l.directions;
            if options.whitening == Whitening::None {
                for j in 0..w.ncols() {
                    let norm = w.col(j).norm_l2();
                    if norm > 0.0 {
                        for x in w.col_mut(j).iter_mut() {
                            *x /= norm;
                        }
                    }
                }
            }
            &p.components * &w
        }
    };
    let output_len = composed.ncols();
    let mut matrix = Vec::with_capacity(d * output_len);
    for i in 0..d {
        for j in 0..output_len {
            matrix.push(composed[(i, j)] as f32);
        }
    }
    Ok(FittedChannel {
        output_len,
        mean: mean.iter().map(|&m| m as f32).collect(),
        matrix,
    })
}

/// Ridges tried, in turn, when the within-class scatter is singular at the requested
/// regularisation (duplicate images make it so even after PCA to `N − c`).
const FALLBACK_RIDGES: [f64; 4] = [1e-9, 1e-6, 1e-4, 1e-2];

/// [`lda::fit`] at `regularisation`; if `S_w` is not positive definite there, retries with
/// the smallest of [`FALLBACK_RIDGES`] above it that works.
fn fit_lda_with_fallback_ridge(
    s: &lda::Scatter,
    directions: usize,
    regularisation: f64,
) -> Result<lda::Lda> {
    match lda::fit(s, directions, regularisation) {
        Ok(l) => Ok(l),
        Err(first) => {
            for ridge in FALLBACK_RIDGES.into_iter().filter(|&r| r > regularisation) {
                if let Ok(l) = lda::fit(s, directions, ridge) {
                    return Ok(l);
                }
            }
            Err(first)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn people(classes: usize, per: usize, d: usize, seed: u64) -> (Vec<Vec<f32>>, Vec<usize>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let centres: Vec<Vec<f32>> = (0..classes)
            .map(|_| (0..d).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let mut x = Vec::new();
        let mut y = Vec::new();
        for (c, centre) in centres.iter().enumerate() {
            for _ in 0..per {
                x.push(
                    centre
                        .iter()
                        .map(|v| v + rng.random_range(-0.6..0.6))
                        .collect(),
                );
                y.push(c * 10 + 3);
            }
        }
        (x, y)
    }

    fn slow_project(m: &SubspaceModel, x: &[f32]) -> Vec<f64> {
        let mut out = vec![0.0f64; m.output_dim()];
        for (j, o) in out.iter_mut().enumerate() {
            for (i, (xi, mi)) in x.iter().zip(m.mean()).enumerate() {
                *o += (xi - mi) as f64 * m.matrix()[i * m.output_dim() + j] as f64;
            }
        }
        let n = out.iter().map(|v| v * v).sum::<f64>().sqrt();
        out.iter().map(|v| v / n).collect()
    }

    #[test]
    fn project_matches_slow_version_and_is_unit_length() {
        let (x, y) = people(6, 5, 40, 1);
        for projection in [Projection::Pca, Projection::PcaLda] {
            let opts = SubspaceOptions {
                projection,
                ..Default::default()
            };
            let m = SubspaceModel::fit(&x, &y, &opts).unwrap();
            assert_eq!(m.projection(), projection);
            let t = m.project(&x[3]).unwrap();
            let slow = slow_project(&m, &x[3]);
            for (a, b) in t.iter().zip(&slow) {
                assert!((*a as f64 - b).abs() < 1e-5);
            }
            let norm: f32 = t.iter().map(|v| v * v).sum::<f32>().sqrt();
            assert!((norm - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn lda_dimensions_are_classes_minus_one() {
        let (x, y) = people(6, 5, 40, 2);
        let m = SubspaceModel::fit(&x, &y, &SubspaceOptions::default()).unwrap();
        assert_eq!(m.output_dim(), 5);
        assert_eq!(m.input_dim(), 40);
        assert_eq!(m.fallback(), None);
    }

    #[test]
    fn lda_separates_classes_better_than_chance() {
        let (x, y) = people(8, 6, 60, 3);
        let (probe_x, probe_y) = people(8, 3, 60, 3); // same centres (same seed), new noise
        let m = SubspaceModel::fit(&x, &y, &SubspaceOptions::default()).unwrap();
        let gallery: Vec<Vec<f32>> = x.iter().map(|v| m.project(v).unwrap()).collect();
        let mut correct = 0;
        for (p, label) in probe_x.iter().zip(&probe_y) {
            let t = m.project(p).unwrap();
            let best = gallery
                .iter()
                .enumerate()
                .max_by(|a, b| {
                    let sa: f32 = a.1.iter().zip(&t).map(|(u, v)| u * v).sum();
                    let sb: f32 = b.1.iter().zip(&t).map(|(u, v)| u * v).sum();
                    sa.total_cmp(&sb)
                })
                .unwrap()
                .0;
            correct += usize::from(y[best] == *label);
        }
        assert!(correct >= 20, "{correct}/24 correct");
    }

    #[test]
    fn single_class_falls_back_to_pca_and_says_so() {
        let (x, _) = people(1, 6, 10, 4);
        let y = vec![7; 6];
        let m = SubspaceModel::fit(&x, &y, &SubspaceOptions::default()).unwrap();
        assert_eq!(m.projection(), Projection::Pca);
        assert_eq!(m.fallback(), Some(Fallback::SingleClass));
        let (x, _) = people(4, 1, 10, 4);
        let m = SubspaceModel::fit(&x, &[1, 2, 3, 4], &SubspaceOptions::default()).unwrap();
        assert_eq!(m.fallback(), Some(Fallback::NoWithinClassSamples));
    }

    #[test]
    fn duplicate_samples_still_fit() {
        // every sample twice: S_w is singular in the N − c PCA space
        let (x, y) = people(5, 2, 30, 9);
        let x2: Vec<Vec<f32>> = x.iter().flat_map(|v| [v.clone(), v.clone()]).collect();
        let y2: Vec<usize> = y.iter().flat_map(|&l| [l, l]).collect();
        let plain = SubspaceOptions {
            regularisation: 0.0,
            ..Default::default()
        };
        let s = {
            // the unregularised problem is singular here, so the fallback ridge is exercised
            let d = 30;
            let n = x2.len();
            let mean: Vec<f64> = (0..d)
                .map(|j| x2.iter().map(|v| v[j] as f64).sum::<f64>() / n as f64)
                .collect();
            let c = Mat::from_fn(n, d, |i, j| x2[i][j] as f64 - mean[j]);
            let p = pca::fit(&c, n - 5, pca::PcaMethod::Auto).unwrap();
            lda::scatter(
                &(&c * &p.components),
                &y2.iter().map(|l| l / 10).collect::<Vec<_>>(),
                5,
            )
        };
        assert!(lda::fit(&s, 4, 0.0).is_err());
        let m = SubspaceModel::fit(&x2, &y2, &plain).unwrap();
        assert_eq!(m.projection(), Projection::PcaLda);
        assert!(m.matrix().iter().all(|v| v.is_finite()));
    }

    #[test]
    fn bad_input_is_an_error() {
        let (x, y) = people(3, 3, 10, 5);
        let o = SubspaceOptions::default();
        assert!(SubspaceModel::fit(&x[..1], &y[..1], &o).is_err());
        assert!(SubspaceModel::fit(&x, &y[..4], &o).is_err());
        let mut bad = x.clone();
        bad[2].pop();
        assert!(SubspaceModel::fit(&bad, &y, &o).is_err());
        let mut bad = x.clone();
        bad[1][3] = f32::NAN;
        assert!(SubspaceModel::fit(&bad, &y, &o).is_err());
        let m = SubspaceModel::fit(&x, &y, &o).unwrap();
        assert!(m.project(&[0.0; 3]).is_err());
        assert!(m.project(&[f32::INFINITY; 10]).is_err());
        let mean = m.mean().to_vec();
        assert!(m.project(&mean).is_err());
    }

    /// Two channels: the template's dot product is the weighted mean of the cosines of
    /// single-channel models fitted on each slice on its own (the slow reference).
    #[test]
    fn channels_fuse_the_cosines_of_separate_models() {
        let (x, y) = people(6, 5, 30, 11);
        let opts = SubspaceOptions {
            channels: vec![
                ChannelSpec {
                    len: 12,
                    weight: 1.0,
                },
                ChannelSpec {
                    len: 18,
                    weight: 3.0,
                },
            ],
            ..Default::default()
        };
        let m = SubspaceModel::fit(&x, &y, &opts).unwrap();
        assert_eq!(m.channels().len(), 2);
        assert_eq!(m.output_dim(), 10);
        let slice = |r: std::ops::Range<usize>| -> Vec<Vec<f32>> {
            x.iter().map(|v| v[r.clone()].to_vec()).collect()
        };
        let a = SubspaceModel::fit(&slice(0..12), &y, &SubspaceOptions::default()).unwrap();
        let b = SubspaceModel::fit(&slice(12..30), &y, &SubspaceOptions::default()).unwrap();
        let dot = |u: &[f32], v: &[f32]| u.iter().zip(v).map(|(p, q)| p * q).sum::<f32>();
        for (i, j) in [(0, 1), (0, 7), (3, 20), (29, 4)] {
            let fused = dot(&m.project(&x[i]).unwrap(), &m.project(&x[j]).unwrap());
            let ca = dot(
                &a.project(&x[i][..12]).unwrap(),
                &a.project(&x[j][..12]).unwrap(),
            );
            let cb = dot(
                &b.project(&x[i][12..]).unwrap(),
                &b.project(&x[j][12..]).unwrap(),
            );
            let want = (ca + 3.0 * cb) / 4.0;
            assert!((fused - want).abs() < 1e-4, "{i},{j}: {fused} vs {want}");
        }
        let t = m.project(&x[2]).unwrap();
        assert!((t.iter().map(|v| v * v).sum::<f32>() - 1.0).abs() < 1e-5);
        // bytes and serde keep the channels; damage is still caught
        let bytes = m.to_bytes();
        assert_eq!(SubspaceModel::from_bytes(&bytes).unwrap(), m);
        for pos in (0..bytes.len()).step_by(13) {
            let mut d = bytes.clone();
            d[pos] ^= 0x11;
            assert!(SubspaceModel::from_bytes(&d).is_err(), "flip at {pos}");
        }
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(serde_json::from_str::<SubspaceModel>(&json).unwrap(), m);
        // lengths that do not add up, and bad weights, are errors
        for channels in [
            vec![ChannelSpec {
                len: 29,
                weight: 1.0,
            }],
            vec![
                ChannelSpec {
                    len: 30,
                    weight: 1.0,
                },
                ChannelSpec {
                    len: 0,
                    weight: 1.0,
                },
            ],
            vec![ChannelSpec {
                len: 30,
                weight: 0.0,
            }],
            vec![ChannelSpec {
                len: 30,
                weight: f32::NAN,
            }],
        ] {
            let o = SubspaceOptions {
                channels,
                ..Default::default()
            };
            assert!(SubspaceModel::fit(&x, &y, &o).is_err());
        }
    }

    /// Version-1 bytes (the first round's single-matrix layout) still load, as one channel.
    #[test]
    fn version_one_bytes_load_as_one_channel() {
        use sha2::{Digest, Sha256};
        let (x, y) = people(4, 4, 12, 6);
        let m = SubspaceModel::fit(&x, &y, &SubspaceOptions::default()).unwrap();
        let v2 = m.to_bytes();
        // v1: same header with version 1, no channel records, then mean and matrix
        let mut v1 = v2[..32].to_vec();
        v1[8..12].copy_from_slice(&1u32.to_le_bytes());
        v1.extend_from_slice(&v2[32 + 8 + 20..v2.len() - 32]);
        let digest = Sha256::digest(&v1);
        v1.extend_from_slice(&digest);
        assert_eq!(SubspaceModel::from_bytes(&v1).unwrap(), m);
    }

    #[test]
    fn bytes_round_trip_and_damage_is_detected() {
        let (x, y) = people(4, 4, 12, 6);
        let m = SubspaceModel::fit(&x, &y, &SubspaceOptions::default()).unwrap();
        let b = m.to_bytes();
        assert_eq!(SubspaceModel::from_bytes(&b).unwrap(), m);
        for cut in [0, 1, 7, 20, b.len() / 2, b.len() - 1] {
            assert!(matches!(
                SubspaceModel::from_bytes(&b[..cut]),
                Err(Error::Corrupt { .. })
            ));
        }
        for pos in (0..b.len()).step_by(7) {
            let mut d = b.clone();
            d[pos] ^= 0x40;
            assert!(
                matches!(SubspaceModel::from_bytes(&d), Err(Error::Corrupt { .. })),
                "flip at {pos} not detected"
            );
        }
        let json = serde_json::to_string(&m).unwrap();
        let back: SubspaceModel = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m);
    }
}
