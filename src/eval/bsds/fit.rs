//! Fitting the colour boundary detector's logistic model ([`crate::edges::boundary`]) on
//! BSDS500 images: ridge pixels sampled with a fixed seed, labelled by the annotators, and a
//! logistic regression solved by Newton's method (iteratively reweighted least squares).
//!
//! For each image: the [`FEATURES`] gradient magnitudes ([`boundary_features`]); the
//! candidate pixels, the ridges that the benchmark will score (non-maximum suppression of
//! the detector run with a starting model, [`BoundaryFitOptions::start`]); as label of each
//! candidate the fraction of annotators with a boundary pixel within
//! [`BoundaryFitOptions::radius`] (Chebyshev distance), so that a boundary most people drew
//! counts more than one a single annotator drew; at most
//! [`BoundaryFitOptions::samples_per_image`] candidates drawn without replacement by a
//! splitmix64 generator seeded from the seed and the image's position. Then the model
//! minimising the mean cross-entropy (plus `ridge × |w|²`) over all samples.

use rayon::prelude::*;

use crate::edges::EdgeMap;
use crate::edges::boundary::{
    BoundaryModel, BoundaryOptions, FEATURES, boundary_edges, boundary_features,
};
use crate::edges::nms::non_max_suppression;
use crate::error::{Error, Result};
use crate::imageio::{Limits, read_grey, read_rgb};
use crate::plane::Plane;

use super::dataset::DatasetItem;

/// Settings of [`fit_boundary_model`].
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryFitOptions {
    /// Candidate pixels sampled per image.
    pub samples_per_image: usize,
    /// A candidate is on a boundary for an annotator with a boundary pixel this close.
    pub radius: usize,
    /// The generator's seed.
    pub seed: u64,
    /// The model whose ridges give the candidates.
    pub start: BoundaryModel,
    /// Newton iterations (the fit stops earlier once the step is negligible).
    pub iterations: usize,
    /// Fits in a row: each after the first samples the ridges of the model before it.
    pub rounds: usize,
    /// L2 penalty on the weights (not the bias), per sample.
    pub ridge: f64,
}

impl Default for BoundaryFitOptions {
    fn default() -> Self {
        BoundaryFitOptions {
            samples_per_image: 4000,
            radius: 2,
            seed: 20_261_215,
            start: BoundaryModel {
                bias: -4.0,
                weights: {
                    let mut w = [0.0; FEATURES];
                    w[..crate::edges::boundary::TERMS].fill(0.02);
                    w
                },
            },
            iterations: 30,
            rounds: 2,
            ridge: 1e-6,
        }
    }
}

/// What [`fit_boundary_model`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BoundaryFit {
    /// The fitted model.
    pub model: BoundaryModel,
    /// Images used.
    pub images: usize,
    /// Samples used.
    pub samples: usize,
    /// Mean label of the samples.
    pub mean_label: f64,
    /// Mean cross-entropy of the fitted model on the samples.
    pub log_loss: f64,
    /// Newton iterations run.
    pub iterations: usize,
}

/// One image's samples: features row-major, labels.
struct Samples {
    x: Vec<f32>,
    y: Vec<f32>,
}

/// splitmix64.
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Per pixel, the number of annotator maps with a nonzero pixel within `radius`.
fn near_counts(truth: &[Plane<u8>], radius: usize) -> Plane<u16> {
    let (w, h) = truth.first().map_or((0, 0), |p| p.dims());
    let mut count = Plane::<u16>::new(w, h);
    let mut rows = Plane::<u8>::new(w, h);
    for t in truth {
        // Separable dilation: along rows, then along columns.
        for y in 0..h {
            let src = t.row(y);
            let dst = rows.row_mut(y);
            for (x, d) in dst.iter_mut().enumerate() {
                let lo = x.saturating_sub(radius);
                let hi = (x + radius).min(w - 1);
                *d = u8::from(src[lo..=hi].iter().any(|&v| v != 0));
            }
        }
        for y in 0..h {
            let lo = y.saturating_sub(radius);
            let hi = (y + radius).min(h - 1);
            for x in 0..w {
                if (lo..=hi).any(|yy| rows.get(x, yy) != 0) {
                    let c = count.get(x, y);
                    count.set(x, y, c + 1);
                }
            }
        }
    }
    count
}

/// The samples of one image.
fn image_samples(
    rgb: &Plane<[u8; 3]>,
    truth: &[Plane<u8>],
    options: &BoundaryFitOptions,
    index: usize,
) -> Result<Samples> {
    let features = boundary_features(rgb);
    let map: EdgeMap = boundary_edges(
        rgb,
        &BoundaryOptions {
            model: options.start,
        },
    )?;
    let ridges = non_max_suppression(&map);
    let counts = near_counts(truth, options.radius);
    let annotators = truth.len().max(1) as f32;
    let mut candidates: Vec<usize> = ridges
        .data()
        .iter()
        .enumerate()
        .filter(|&(_, &v)| v > 0.0)
        .map(|(i, _)| i)
        .collect();
    // Partial Fisher–Yates: the first `take` entries are a uniform sample.
    let take = options.samples_per_image.min(candidates.len());
    let mut state = options.seed ^ (index as u64).wrapping_mul(0x2545_f491_4f6c_dd1d);
    for i in 0..take {
        let j = i + (next(&mut state) % (candidates.len() - i) as u64) as usize;
        candidates.swap(i, j);
    }
    candidates.truncate(take);
    candidates.sort_unstable();
    let mut x = Vec::with_capacity(take * FEATURES);
    let mut y = Vec::with_capacity(take);
    for &i in &candidates {
        x.extend(features.iter().map(|p| p.data()[i]));
        y.push(f32::from(counts.data()[i]) / annotators);
    }
    Ok(Samples { x, y })
}

/// Fits the boundary model on `items` (see the module docs). Images are read in parallel;
/// the result does not depend on the number of threads.
pub fn fit_boundary_model(
    items: &[DatasetItem],
    options: &BoundaryFitOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<BoundaryFit> {
    let mut round = options.clone();
    let mut fit = fit_round(items, &round, progress)?;
    for _ in 1..options.rounds {
        round.start = fit.model;
        fit = fit_round(items, &round, progress)?;
    }
    Ok(fit)
}

/// One round of [`fit_boundary_model`]: candidates from the ridges of `options.start`.
fn fit_round(
    items: &[DatasetItem],
    options: &BoundaryFitOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<BoundaryFit> {
    options.start.validate()?;
    if items.is_empty() {
        return Err(Error::Parameter {
            name: "images",
            value: "0".into(),
            expected: "at least one training image",
        });
    }
    let limits = Limits::default();
    let per_image: Vec<Samples> = items
        .par_iter()
        .enumerate()
        .map(|(index, item)| {
            let rgb = read_rgb(&item.image, &limits)?;
            let truth = item
                .truth
                .iter()
                .map(|p| read_grey(p, &limits))
                .collect::<Result<Vec<_>>>()?;
            if let Some(t) = truth.iter().find(|t| t.dims() != rgb.dims()) {
                return Err(Error::Shape {
                    what: "annotator boundary map",
                    expected: format!("{}x{} (the image's size)", rgb.width(), rgb.height()),
                    got: format!("{}x{}", t.width(), t.height()),
                });
            }
            let s = image_samples(&rgb, &truth, options, index)?;
            progress(&item.id);
            Ok(s)
        })
        .collect::<Result<_>>()?;
    let mut x = Vec::new();
    let mut y = Vec::new();
    for s in per_image {
        x.extend(s.x);
        y.extend(s.y);
    }
    let fit = fit_logistic(&x, &y, FEATURES, options.ridge, options.iterations)?;
    let mut weights = [0f32; FEATURES];
    for (w, v) in weights.iter_mut().zip(&fit.coefficients[1..]) {
        *w = *v as f32;
    }
    let mean_label = y.iter().map(|&v| f64::from(v)).sum::<f64>() / y.len().max(1) as f64;
    Ok(BoundaryFit {
        model: BoundaryModel {
            bias: fit.coefficients[0] as f32,
            weights,
        },
        images: items.len(),
        samples: y.len(),
        mean_label,
        log_loss: fit.log_loss,
        iterations: fit.iterations,
    })
}

/// A fitted logistic regression.
#[derive(Clone, Debug, PartialEq)]
pub struct LogisticFit {
    /// The bias, then one weight per feature.
    pub coefficients: Vec<f64>,
    /// Mean cross-entropy at the solution.
    pub log_loss: f64,
    /// Newton iterations run.
    pub iterations: usize,
}

/// Logistic regression of labels `y` in [0, 1] (fractions allowed) on the rows of `x`
/// (`dims` features each, row-major), with a bias and `ridge × |w|²` added to the mean
/// cross-entropy, by Newton's method from zero.
///
/// Fails when `x` does not hold `y.len()` rows, when there are no samples, or when a value
/// is not finite.
pub fn fit_logistic(
    x: &[f32],
    y: &[f32],
    dims: usize,
    ridge: f64,
    iterations: usize,
) -> Result<LogisticFit> {
    if x.len() != y.len() * dims || y.is_empty() {
        return Err(Error::Shape {
            what: "logistic samples",
            expected: format!("{} features per label, at least one label", dims),
            got: format!("{} values for {} labels", x.len(), y.len()),
        });
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) || !(ridge >= 0.0 && ridge.is_finite()) {
        return Err(Error::Parameter {
            name: "logistic samples",
            value: "a non-finite value".into(),
            expected: "finite features and labels and a finite, non-negative ridge",
        });
    }
    let d = dims + 1;
    let n = y.len() as f64;
    let mut beta = vec![0f64; d];
    let mut done = 0;
    for it in 0..iterations {
        // Gradient and Hessian of the mean loss.
        let mut grad = vec![0f64; d];
        let mut hess = vec![0f64; d * d];
        let mut row = vec![0f64; d];
        for (xi, &yi) in x.chunks_exact(dims).zip(y) {
            row[0] = 1.0;
            for (r, &v) in row[1..].iter_mut().zip(xi) {
                *r = f64::from(v);
            }
            let t: f64 = row.iter().zip(&beta).map(|(a, b)| a * b).sum();
            let p = 1.0 / (1.0 + (-t).exp());
            let r = p - f64::from(yi);
            let wgt = (p * (1.0 - p)).max(1e-12);
            for a in 0..d {
                grad[a] += r * row[a];
                let ra = wgt * row[a];
                for b in 0..=a {
                    hess[a * d + b] += ra * row[b];
                }
            }
        }
        for a in 0..d {
            grad[a] /= n;
            for b in 0..=a {
                hess[a * d + b] /= n;
                hess[b * d + a] = hess[a * d + b];
            }
        }
        for a in 1..d {
            grad[a] += 2.0 * ridge * beta[a];
            hess[a * d + a] += 2.0 * ridge;
        }
        let step = solve_spd(&hess, &grad, d).ok_or(Error::Parameter {
            name: "logistic samples",
            value: "a singular system".into(),
            expected: "features that vary independently (no constant or repeated feature)",
        })?;
        let mut largest = 0f64;
        for (b, s) in beta.iter_mut().zip(&step) {
            *b -= s;
            largest = largest.max(s.abs() / b.abs().max(1e-3));
        }
        done = it + 1;
        if largest < 1e-9 {
            break;
        }
    }
    let mut loss = 0.0;
    for (xi, &yi) in x.chunks_exact(dims).zip(y) {
        let t = beta[0]
            + xi.iter()
                .zip(&beta[1..])
                .map(|(&v, b)| f64::from(v) * b)
                .sum::<f64>();
        let yi = f64::from(yi);
        // log(1 + e^t) - y t, computed stably.
        loss += t.max(0.0) + (-t.abs()).exp().ln_1p() - yi * t;
    }
    Ok(LogisticFit {
        coefficients: beta,
        log_loss: loss / n,
        iterations: done,
    })
}

/// Solves `a x = b` for a symmetric positive definite `a` (`d × d`, row-major) by Cholesky;
/// `None` when `a` is not positive definite.
fn solve_spd(a: &[f64], b: &[f64], d: usize) -> Option<Vec<f64>> {
    let mut l = vec![0f64; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * d + i] = s.sqrt();
            } else {
                l[i * d + j] = s / l[j * d + j];
            }
        }
    }
    let mut z = vec![0f64; d];
    for i in 0..d {
        let s: f64 = (0..i).map(|k| l[i * d + k] * z[k]).sum();
        z[i] = (b[i] - s) / l[i * d + i];
    }
    let mut x = vec![0f64; d];
    for i in (0..d).rev() {
        let s: f64 = (i + 1..d).map(|k| l[k * d + i] * x[k]).sum();
        x[i] = (z[i] - s) / l[i * d + i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_the_weights_that_made_the_labels() {
        // Labels drawn from a known logistic model: the fit must come back near it.
        let truth = [-1.0f64, 2.0, -0.5, 0.75];
        let mut state = 7u64;
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for _ in 0..40_000 {
            let f: Vec<f32> = (0..3)
                .map(|_| (next(&mut state) % 2001) as f32 / 1000.0 - 1.0)
                .collect();
            let t = truth[0]
                + f.iter()
                    .zip(&truth[1..])
                    .map(|(&a, b)| f64::from(a) * b)
                    .sum::<f64>();
            let p = 1.0 / (1.0 + (-t).exp());
            let u = (next(&mut state) % 1_000_000) as f64 / 1e6;
            y.push(if u < p { 1.0 } else { 0.0 });
            x.extend(f);
        }
        let fit = fit_logistic(&x, &y, 3, 0.0, 50).unwrap();
        for (got, want) in fit.coefficients.iter().zip(truth) {
            assert!((got - want).abs() < 0.08, "{:?}", fit.coefficients);
        }
        assert!(fit.iterations < 50);
    }

    #[test]
    fn newton_solution_has_zero_gradient_and_beats_nearby_models() {
        // Soft labels, checked by the optimality condition and by perturbing the answer.
        let x: Vec<f32> = (0..200).map(|i| ((i * 37) % 23) as f32 / 7.0).collect();
        let y: Vec<f32> = (0..100).map(|i| ((i * 13) % 11) as f32 / 10.0).collect();
        let fit = fit_logistic(&x, &y, 2, 0.0, 50).unwrap();
        let loss = |beta: &[f64]| {
            x.chunks_exact(2)
                .zip(&y)
                .map(|(xi, &yi)| {
                    let t = beta[0] + f64::from(xi[0]) * beta[1] + f64::from(xi[1]) * beta[2];
                    let p = 1.0 / (1.0 + (-t).exp());
                    -(f64::from(yi) * p.ln() + (1.0 - f64::from(yi)) * (1.0 - p).ln())
                })
                .sum::<f64>()
                / 100.0
        };
        let best = loss(&fit.coefficients);
        assert!((best - fit.log_loss).abs() < 1e-9);
        for k in 0..3 {
            for delta in [-1e-3, 1e-3] {
                let mut b = fit.coefficients.clone();
                b[k] += delta;
                assert!(loss(&b) > best, "coefficient {k} {delta}");
            }
        }
    }

    #[test]
    fn bad_samples_are_errors() {
        assert!(fit_logistic(&[1.0, 2.0], &[1.0], 3, 0.0, 5).is_err());
        assert!(fit_logistic(&[], &[], 1, 0.0, 5).is_err());
        assert!(fit_logistic(&[f32::NAN], &[1.0], 1, 0.0, 5).is_err());
        // A constant feature duplicates the bias: singular without a ridge.
        assert!(fit_logistic(&[1.0, 1.0, 1.0], &[0.0, 1.0, 1.0], 1, 0.0, 5).is_err());
    }

    #[test]
    fn near_counts_count_annotators_within_the_radius() {
        let a = Plane::from_fn(7, 5, |x, y| if (x, y) == (3, 2) { 255u8 } else { 0 });
        let b = Plane::from_fn(7, 5, |x, _| if x == 0 { 255u8 } else { 0 });
        let c = near_counts(&[a, b], 1);
        for y in 0..5usize {
            for x in 0..7usize {
                let want = u16::from(x.abs_diff(3) <= 1 && y.abs_diff(2) <= 1) + u16::from(x <= 1);
                assert_eq!(c.get(x, y), want, "({x},{y})");
            }
        }
    }
}
