//! The dataset side of the boundary benchmark: the BSDS500 folder layout, evaluation of a
//! whole split in parallel, and the summary scores ODS, OIS and AP (the benchmark's
//! `collect_eval_bdry`).
//!
//! From the per-image counts: `R = cnt_r / sum_r`, `P = cnt_p / sum_p` (a zero denominator
//! counts as one) and `F = 2PR / (P + R)`.
//! - **ODS**: the counts summed over images give one P–R curve; the best F along it, with R
//!   and P interpolated linearly at 100 points between neighbouring thresholds.
//! - **OIS**: each image's counts at its own best threshold (the first maximum of F over the
//!   sampled thresholds, no interpolation), summed over images.
//! - **AP**: precision interpolated linearly at recall `0, 0.01, …, 1` over the distinct recall
//!   values of the dataset curve (0 outside their range), summed and multiplied by 0.01.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::imageio::{Limits, read_grey};
use crate::plane::Plane;

use super::image::{BenchmarkOptions, GroundTruth, ImageCounts, ImageEvaluator};

/// A split of the BSDS500 dataset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Split {
    /// The 200 training images.
    Train,
    /// The 100 validation images.
    Val,
    /// The 200 test images.
    Test,
}

impl Split {
    /// The folder name: `train`, `val` or `test`.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

/// One image of a split: its id, its photograph and its annotators' boundary maps.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DatasetItem {
    /// The image id (file stem), e.g. `"2018"`.
    pub id: String,
    /// `images/<split>/<id>.jpg`.
    pub image: PathBuf,
    /// `groundTruth/<split>/<id>_bnd<k>.png` for k = 1, 2, … (annotator order).
    pub truth: Vec<PathBuf>,
}

/// Lists the images of `split` under `root` (laid out as `images/<split>/<id>.jpg` and
/// `groundTruth/<split>/<id>_bnd<k>.png`), sorted by id as the official code lists them.
///
/// Fails when a folder cannot be read or an image has no boundary map.
pub fn list_split(root: &Path, split: Split) -> Result<Vec<DatasetItem>> {
    let images = root.join("images").join(split.name());
    let truth = root.join("groundTruth").join(split.name());
    let entries = std::fs::read_dir(&images).map_err(|e| Error::io(&images, e))?;
    let mut items = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(&images, e))?;
        let path = entry.path();
        if path.extension().and_then(|e| e.to_str()) != Some("jpg") {
            continue;
        }
        let Some(id) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        let mut maps = Vec::new();
        for k in 1.. {
            let p = truth.join(format!("{id}_bnd{k}.png"));
            if !p.is_file() {
                break;
            }
            maps.push(p);
        }
        if maps.is_empty() {
            return Err(Error::Dataset {
                path: truth.to_path_buf(),
                reason: format!("no boundary maps for image {id} (expected {id}_bnd1.png, ...)"),
            });
        }
        items.push(DatasetItem {
            id: id.to_string(),
            image: path,
            truth: maps,
        });
    }
    if items.is_empty() {
        return Err(Error::Dataset {
            path: images.to_path_buf(),
            reason: format!("no .jpg images in the {} split", split.name()),
        });
    }
    items.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(items)
}

/// Loads an item's annotator maps (8-bit PNG, non-zero = boundary).
pub fn load_truth(item: &DatasetItem, limits: &Limits) -> Result<GroundTruth> {
    let planes = item
        .truth
        .iter()
        .map(|p| read_grey(p, limits))
        .collect::<Result<Vec<_>>>()?;
    GroundTruth::from_planes(&planes)
}

/// Quantises a soft map with values in 0..1 to bytes, `round(v × 255)` clamped (NaN → 0), so
/// that it is scored exactly as if saved as an 8-bit PNG.
pub fn quantize(soft: &Plane<f32>) -> Plane<u8> {
    soft.map(|v| {
        if v.is_nan() {
            0
        } else {
            (v * 255.0).round().clamp(0.0, 255.0) as u8
        }
    })
}

/// A point of a precision–recall curve.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PrPoint {
    /// Threshold (interpolated between sampled thresholds for best-F points).
    pub threshold: f64,
    /// Recall.
    pub recall: f64,
    /// Precision.
    pub precision: f64,
    /// F-measure, `2PR / (P + R)`.
    pub f: f64,
}

/// The optimal-image-scale score.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OisScore {
    /// Recall from the counts at each image's best threshold.
    pub recall: f64,
    /// Precision from the same counts.
    pub precision: f64,
    /// F-measure of that recall and precision.
    pub f: f64,
}

/// One image's best point (the official `eval_bdry_img.txt` row).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImageScore {
    /// The image id.
    pub id: String,
    /// Its best F along its own interpolated curve.
    pub best: PrPoint,
}

/// The benchmark's results for a set of images.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BenchmarkReport {
    /// Number of images.
    pub images: usize,
    /// The dataset P–R curve, one point per threshold (`eval_bdry_thr.txt`).
    pub curve: Vec<PrPoint>,
    /// Optimal dataset scale: the best F of the dataset curve.
    pub ods: PrPoint,
    /// Optimal image scale.
    pub ois: OisScore,
    /// Average precision: area under the interpolated P–R curve.
    pub ap: f64,
    /// Per-image best points, in input order.
    pub per_image: Vec<ImageScore>,
}

fn ratio(cnt: f64, sum: f64) -> f64 {
    cnt / (sum + if sum == 0.0 { 1.0 } else { 0.0 })
}

/// `2PR / (P + R)`, 0 when both are 0.
pub fn f_measure(recall: f64, precision: f64) -> f64 {
    let s = precision + recall;
    2.0 * precision * recall / (s + if s == 0.0 { 1.0 } else { 0.0 })
}

/// MATLAB `linspace(0, 1)`: 100 points.
fn unit_steps() -> impl Iterator<Item = f64> {
    (0..100).map(|j| if j == 99 { 1.0 } else { f64::from(j) / 99.0 })
}

/// The best F along a curve, interpolating R and P linearly at 100 points between
/// neighbouring thresholds (the official `maxF`); the first maximum wins.
pub fn best_f(thresholds: &[f64], recall: &[f64], precision: &[f64]) -> PrPoint {
    let Some((&t0, (&r0, &p0))) = thresholds
        .first()
        .zip(recall.first().zip(precision.first()))
    else {
        return PrPoint {
            threshold: 0.0,
            recall: 0.0,
            precision: 0.0,
            f: 0.0,
        };
    };
    let mut best = PrPoint {
        threshold: t0,
        recall: r0,
        precision: p0,
        f: f_measure(r0, p0),
    };
    for i in 1..thresholds.len().min(recall.len()).min(precision.len()) {
        for d in unit_steps() {
            let t = thresholds[i] * d + thresholds[i - 1] * (1.0 - d);
            let r = recall[i] * d + recall[i - 1] * (1.0 - d);
            let p = precision[i] * d + precision[i - 1] * (1.0 - d);
            let f = f_measure(r, p);
            if f > best.f {
                best = PrPoint {
                    threshold: t,
                    recall: r,
                    precision: p,
                    f,
                };
            }
        }
    }
    best
}

/// Area under the P–R curve as the official code computes it: over the distinct recall
/// values (for repeated recalls the precision of the last one, as MATLAB's `unique` gave),
/// precision interpolated linearly at recall `0:0.01:1`, 0 outside the recall range, summed
/// and multiplied by 0.01.
pub fn average_precision(recall: &[f64], precision: &[f64]) -> f64 {
    let mut pairs: Vec<(f64, f64, usize)> = recall
        .iter()
        .zip(precision)
        .enumerate()
        .map(|(i, (&r, &p))| (r, p, i))
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
    let mut unique: Vec<(f64, f64)> = Vec::with_capacity(pairs.len());
    for (r, p, _) in pairs {
        match unique.last_mut() {
            Some(last) if last.0 == r => last.1 = p,
            _ => unique.push((r, p)),
        }
    }
    if unique.len() < 2 {
        return 0.0;
    }
    let mut area = 0.0;
    for k in 0..=100 {
        let x = f64::from(k) * 0.01;
        if x < unique[0].0 || x > unique[unique.len() - 1].0 {
            continue;
        }
        // The segment [r_j, r_{j+1}] holding x (the last one for the right end).
        let j = unique
            .partition_point(|&(r, _)| r <= x)
            .clamp(1, unique.len() - 1)
            - 1;
        let ((ra, pa), (rb, pb)) = (unique[j], unique[j + 1]);
        area += pa + (x - ra) * (pb - pa) / (rb - ra);
    }
    area * 0.01
}

/// Summarises per-image counts into the dataset curve, ODS, OIS and AP.
///
/// `ids` names the images (same order as `counts`). Fails when the images were swept over
/// different thresholds or there are none.
pub fn collect(ids: &[String], counts: &[ImageCounts]) -> Result<BenchmarkReport> {
    let Some(first) = counts.first() else {
        return Err(Error::Empty {
            what: "benchmark results",
            expected: "at least one image to summarise",
        });
    };
    let thresholds = &first.thresholds;
    let n = thresholds.len();
    let mut totals = [vec![0u64; n], vec![0u64; n], vec![0u64; n], vec![0u64; n]];
    let mut ois = [0u64; 4];
    let mut per_image = Vec::with_capacity(counts.len());
    for (k, c) in counts.iter().enumerate() {
        if &c.thresholds != thresholds
            || [&c.cnt_r, &c.sum_r, &c.cnt_p, &c.sum_p]
                .iter()
                .any(|v| v.len() != n)
        {
            return Err(Error::Shape {
                what: "per-image threshold sweeps",
                expected: format!("{n} thresholds like the first image"),
                got: format!("{} thresholds", c.thresholds.len()),
            });
        }
        let r: Vec<f64> = (0..n)
            .map(|i| ratio(c.cnt_r[i] as f64, c.sum_r[i] as f64))
            .collect();
        let p: Vec<f64> = (0..n)
            .map(|i| ratio(c.cnt_p[i] as f64, c.sum_p[i] as f64))
            .collect();
        per_image.push(ImageScore {
            id: ids.get(k).cloned().unwrap_or_else(|| (k + 1).to_string()),
            best: best_f(thresholds, &r, &p),
        });
        for (i, t) in totals
            .iter_mut()
            .zip([&c.cnt_r, &c.sum_r, &c.cnt_p, &c.sum_p])
        {
            for (a, b) in i.iter_mut().zip(t) {
                *a += b;
            }
        }
        // First threshold of maximal F (sampled, not interpolated).
        let mut best = 0;
        let mut best_f_value = f64::NEG_INFINITY;
        for i in 0..n {
            let f = f_measure(r[i], p[i]);
            if f > best_f_value {
                best_f_value = f;
                best = i;
            }
        }
        if n > 0 {
            ois[0] += c.cnt_r[best];
            ois[1] += c.sum_r[best];
            ois[2] += c.cnt_p[best];
            ois[3] += c.sum_p[best];
        }
    }
    let r: Vec<f64> = (0..n)
        .map(|i| ratio(totals[0][i] as f64, totals[1][i] as f64))
        .collect();
    let p: Vec<f64> = (0..n)
        .map(|i| ratio(totals[2][i] as f64, totals[3][i] as f64))
        .collect();
    let curve = (0..n)
        .map(|i| PrPoint {
            threshold: thresholds[i],
            recall: r[i],
            precision: p[i],
            f: f_measure(r[i], p[i]),
        })
        .collect();
    let ods = best_f(thresholds, &r, &p);
    let (ois_r, ois_p) = (
        ratio(ois[0] as f64, ois[1] as f64),
        ratio(ois[2] as f64, ois[3] as f64),
    );
    Ok(BenchmarkReport {
        images: counts.len(),
        curve,
        ods,
        ois: OisScore {
            recall: ois_r,
            precision: ois_p,
            f: f_measure(ois_r, ois_p),
        },
        ap: average_precision(&r, &p),
        per_image,
    })
}

/// Evaluates every item in parallel (rayon, one image per task) and summarises.
///
/// `soft_map` gives an item's soft boundary map as bytes (value / 255; see [`quantize`]);
/// `progress` is called with each finished item's id. The first error stops the run.
///
/// ```no_run
/// use std::path::Path;
/// use wavegate::eval::bsds::{dataset::*, BenchmarkOptions};
/// use wavegate::imageio::{read_grey, Limits};
/// # fn main() -> wavegate::Result<()> {
/// let items = list_split(Path::new("../shared/data/bsds500"), Split::Val)?;
/// let pb = Path::new("my_maps");
/// let report = evaluate_dataset(
///     &items,
///     |item| read_grey(pb.join(format!("{}.png", item.id)), &Limits::default()),
///     &BenchmarkOptions::default(),
///     &|_id| {},
/// )?;
/// println!("ODS F {:.4}", report.ods.f);
/// # Ok(()) }
/// ```
pub fn evaluate_dataset<F>(
    items: &[DatasetItem],
    soft_map: F,
    options: &BenchmarkOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<BenchmarkReport>
where
    F: Fn(&DatasetItem) -> Result<Plane<u8>> + Sync,
{
    options.validate()?;
    let limits = Limits::default();
    let counts = items
        .par_iter()
        .map_init(ImageEvaluator::new, |evaluator, item| {
            let truth = load_truth(item, &limits)?;
            let soft = soft_map(item)?;
            let mut counts = ImageCounts::default();
            evaluator
                .evaluate_into(&soft, &truth, options, &mut counts)
                .map_err(|e| Error::Item {
                    item: format!("image {}", item.id),
                    inner: Box::new(e),
                })?;
            progress(&item.id);
            Ok(counts)
        })
        .collect::<Result<Vec<_>>>()?;
    let ids: Vec<String> = items.iter().map(|i| i.id.clone()).collect();
    collect(&ids, &counts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f_measure_handles_zeros() {
        assert_eq!(f_measure(0.0, 0.0), 0.0);
        assert!((f_measure(0.5, 1.0) - 2.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn best_f_interpolates_between_thresholds() {
        // F at the samples: 0.5 and 0.5; halfway, R = P = 0.5 + ... gives a higher F.
        let t = [0.25, 0.75];
        let r = [1.0, 0.0 + 1.0 / 3.0];
        let p = [1.0 / 3.0, 1.0];
        let best = best_f(&t, &r, &p);
        assert!((best.f - 2.0 / 3.0).abs() < 1e-3, "{best:?}");
        assert!((best.threshold - 0.5).abs() < 0.01);
        // A single threshold is its own best.
        let one = best_f(&[0.5], &[0.5], &[0.5]);
        assert_eq!(one.f, 0.5);
    }

    #[test]
    fn average_precision_of_simple_curves() {
        // A flat curve at P = 1 over recall 0..1 has area 1.01 × 1 (101 samples × 0.01).
        assert!((average_precision(&[1.0, 0.0], &[1.0, 1.0]) - 1.01).abs() < 1e-12);
        // Over recall 0..0.5 only, 51 samples.
        assert!((average_precision(&[0.5, 0.0], &[1.0, 1.0]) - 0.51).abs() < 1e-12);
        // Linear P = 1 − R from (0,1) to (1,0): Σ (1 − k/100) × 0.01 = 0.505.
        assert!((average_precision(&[0.0, 1.0], &[1.0, 0.0]) - 0.505).abs() < 1e-12);
        // One distinct recall value: no area.
        assert_eq!(average_precision(&[0.3, 0.3], &[0.2, 0.9]), 0.0);
    }

    #[test]
    fn collect_sums_counts_and_picks_first_best_for_ois() {
        let a = ImageCounts {
            thresholds: vec![0.25, 0.75],
            cnt_r: vec![8, 4],
            sum_r: vec![10, 10],
            cnt_p: vec![4, 4],
            sum_p: vec![10, 5],
        };
        let b = ImageCounts {
            thresholds: vec![0.25, 0.75],
            cnt_r: vec![0, 0],
            sum_r: vec![10, 10],
            cnt_p: vec![0, 0],
            sum_p: vec![0, 0],
        };
        let rep = collect(&["a".into(), "b".into()], &[a, b]).unwrap();
        assert_eq!(rep.images, 2);
        assert!((rep.curve[0].recall - 0.4).abs() < 1e-15);
        assert!((rep.curve[1].precision - 0.8).abs() < 1e-15);
        // Image a: F(0.25) = 2·.8·.4/1.2 = .5333, F(0.75) = 2·.4·.8/1.2 = .5333: first wins.
        // Image b: all F = 0, first threshold. OIS counts: R = 8/20, P = 4/10.
        assert!((rep.ois.recall - 0.4).abs() < 1e-15);
        assert!((rep.ois.precision - 0.4).abs() < 1e-15);
        let bad = ImageCounts {
            thresholds: vec![0.5],
            cnt_r: vec![0],
            sum_r: vec![0],
            cnt_p: vec![0],
            sum_p: vec![0],
        };
        assert!(collect(&[], &[rep_counts(), bad]).is_err());
        assert!(collect(&[], &[]).is_err());
    }

    fn rep_counts() -> ImageCounts {
        ImageCounts {
            thresholds: vec![0.25, 0.75],
            cnt_r: vec![0, 0],
            sum_r: vec![1, 1],
            cnt_p: vec![0, 0],
            sum_p: vec![1, 1],
        }
    }

    #[test]
    fn quantize_rounds_and_clamps() {
        let p = Plane::from_vec(5, 1, vec![0.0, 0.5, 1.0, 2.0, f32::NAN]).unwrap();
        assert_eq!(quantize(&p).data(), &[0, 128, 255, 255, 0]);
    }
}

/// One detector's line of `wavegate eval edges --json`: the headline scores of a
/// [`BenchmarkReport`] with the detector's name and the wall time the benchmark took.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EdgeEvalSummary {
    /// Version of this JSON shape ([`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The detector (or `pb` for precomputed maps).
    pub method: &'static str,
    /// Number of images scored.
    pub images: usize,
    /// Optimal dataset scale: threshold, recall, precision, F.
    pub ods: PrPoint,
    /// Optimal image scale: recall, precision, F.
    pub ois: OisScore,
    /// Average precision.
    pub ap: f64,
    /// Wall time of the benchmark for this detector, in seconds.
    pub seconds: f64,
}

impl EdgeEvalSummary {
    /// The summary of `report` for `method`, which took `seconds`.
    pub fn new(method: &'static str, report: &BenchmarkReport, seconds: f64) -> Self {
        EdgeEvalSummary {
            schema_version: crate::SCHEMA_VERSION,
            method,
            images: report.images,
            ods: report.ods,
            ois: report.ois,
            ap: report.ap,
            seconds,
        }
    }
}
