//! Threshold calibration: cross-validated genuine and impostor scores among the enrolled
//! images, and the threshold that meets a target false-match rate on them.
//!
//! Scores on the images a model was fitted on are optimistic (LDA pulls each person's
//! training images together), so every score here comes from an image held out of the fit:
//! the enrolled images are split into `k` folds (image `i` of person `p` goes to fold
//! `(i + p) mod k`, `k = min(5, most images of one person)`, at least 2); for each fold the
//! model is refitted on the other folds and each held-out image is scored against every
//! person's training templates (best template per person). Its own person gives a genuine
//! score, everybody else an impostor score. Those impostors were fitted on (in other
//! images), unlike the non-staff a checkpoint meets, who score higher: so a second pass
//! holds whole people out (person `p` in fold `p mod min(5, people)`) and scores their
//! images against the fitted people. The threshold is set on both kinds together.
//!
//! A false-match rate of `f` can only be estimated honestly from at least `ceil(1 / f)`
//! impostor scores. With fewer, the threshold is the documented conservative default
//! [`conservative_default`] and the record says why.

use crate::error::Result;
use crate::gallery::manifest::{ThresholdSource, Thresholds};
use crate::matcher::{MatcherIndex, StaffId, Template};
use crate::metrics::biometric::threshold_for_fmr;
use crate::subspace::{SubspaceModel, SubspaceOptions};

/// Default target false-match rate.
pub const DEFAULT_TARGET_FMR: f64 = 1e-3;
/// Most cross-validation folds used.
pub(super) const MAX_FOLDS: usize = 5;
/// Conservative default when there are no impostor scores at all (one person enrolled).
pub(super) const DEFAULT_THRESHOLD_NO_IMPOSTORS: f32 = 0.9;
/// Lowest conservative default.
pub(super) const DEFAULT_THRESHOLD_FLOOR: f32 = 0.5;
/// Margin added above the highest impostor score seen, for the conservative default.
pub(super) const DEFAULT_THRESHOLD_MARGIN: f32 = 0.1;
/// Highest conservative default (1.0 would refuse everyone).
pub(super) const DEFAULT_THRESHOLD_CAP: f32 = 0.99;

/// LDA ridge of the gallery's model (see [`gallery_subspace_options`]).
pub(super) const GALLERY_LDA_REGULARISATION: f64 = 0.1;

/// The subspace options galleries are fitted with: PCA then LDA, whitened, with an LDA ridge
/// of [`GALLERY_LDA_REGULARISATION`].
///
/// Without the ridge, whitening divides by within-class variances that are nearly zero on
/// a few dozen training images, and held-out faces then all point along those few blown-up
/// directions: on AT&T s1-s20 (images 1-5 fitted, 6-10 held out) the highest impostor
/// cosine was 0.997-1.000 and the EER 26-35%; with the ridge, 0.71-0.73 and 2-22% (raw
/// pixels / this build's face features).
pub(super) fn gallery_subspace_options() -> SubspaceOptions {
    SubspaceOptions {
        regularisation: GALLERY_LDA_REGULARISATION,
        ..SubspaceOptions::default()
    }
}

/// Cross-validated scores among the enrolled images.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct CrossValidatedScores {
    /// Held-out image against its own person's training templates.
    pub genuine: Vec<f32>,
    /// Held-out image against another person's training templates (both enrolled).
    pub impostor: Vec<f32>,
    /// Image of a person held out of the fit entirely, against the fitted people's
    /// templates: the non-staff impostor a checkpoint really meets.
    pub impostor_unenrolled: Vec<f32>,
    /// Folds that were fitted (folds with fewer than two training images are skipped).
    pub folds: usize,
}

/// The training samples `train` with their extra copies, and their people.
fn training_set(
    features: &[Vec<f32>],
    extra: &[Vec<Vec<f32>>],
    people: &[usize],
    train: &[usize],
) -> (Vec<Vec<f32>>, Vec<usize>) {
    let mut x = Vec::with_capacity(train.len());
    let mut y = Vec::with_capacity(train.len());
    for &s in train {
        x.push(features[s].clone());
        y.push(people[s]);
        for e in extra.get(s).into_iter().flatten() {
            x.push(e.clone());
            y.push(people[s]);
        }
    }
    (x, y)
}

/// Computes [`CrossValidatedScores`].
///
/// `features[s]` belongs to person `people[s]`, an index into `ids`. Samples of one person
/// are taken in the order given. `extra[s]` (if there) holds extra copies of sample `s`
/// (mirrored, shifted) that join it in the fit whenever it is trained on; they are
/// neither templates nor probes.
pub(super) fn cross_validated_scores(
    features: &[Vec<f32>],
    extra: &[Vec<Vec<f32>>],
    people: &[usize],
    ids: &[StaffId],
    options: &SubspaceOptions,
) -> Result<CrossValidatedScores> {
    let mut scores = CrossValidatedScores::default();
    if features.len() != people.len() || people.iter().any(|&p| p >= ids.len()) {
        return Err(crate::Error::Shape {
            what: "calibration samples",
            expected: format!("{} person indices below {}", features.len(), ids.len()),
            got: format!("{} indices", people.len()),
        });
    }
    let fold_of = assign_folds(people, ids.len());
    let k = fold_of.iter().max().map_or(0, |&f| f + 1);
    for fold in 0..k {
        let train: Vec<usize> = (0..features.len())
            .filter(|&s| fold_of[s] != fold)
            .collect();
        let test: Vec<usize> = (0..features.len())
            .filter(|&s| fold_of[s] == fold)
            .collect();
        if train.len() < 2 || test.is_empty() {
            continue;
        }
        let (train_x, train_y) = training_set(features, extra, people, &train);
        let model = SubspaceModel::fit(&train_x, &train_y, options)?;
        let mut templates = Vec::with_capacity(train.len());
        for &s in &train {
            templates.push(Template {
                staff_id: ids[people[s]].clone(),
                vector: model.project(&features[s])?,
            });
        }
        let index = MatcherIndex::build(templates)?;
        let staff_person: Vec<usize> = index
            .staff()
            .iter()
            .map(|id| ids.iter().position(|i| i == id).unwrap_or(usize::MAX))
            .collect();
        for &s in &test {
            let probe = model.project(&features[s])?;
            let per_staff = index.scores_per_staff(&probe)?;
            for (&person, &score) in staff_person.iter().zip(&per_staff) {
                if person == people[s] {
                    scores.genuine.push(score);
                } else {
                    scores.impostor.push(score);
                }
            }
        }
        scores.folds += 1;
    }
    // Second pass: hold whole people out, so that some impostors were never fitted on.
    let kp = ids.len().min(MAX_FOLDS);
    for fold in 0..kp {
        let train: Vec<usize> = (0..features.len())
            .filter(|&s| people[s] % kp != fold)
            .collect();
        let test: Vec<usize> = (0..features.len())
            .filter(|&s| people[s] % kp == fold)
            .collect();
        if train.len() < 2 || test.is_empty() || kp < 2 {
            continue;
        }
        let (train_x, train_y) = training_set(features, extra, people, &train);
        let model = SubspaceModel::fit(&train_x, &train_y, options)?;
        let mut templates = Vec::with_capacity(train.len());
        for &s in &train {
            templates.push(Template {
                staff_id: ids[people[s]].clone(),
                vector: model.project(&features[s])?,
            });
        }
        let index = MatcherIndex::build(templates)?;
        for &s in &test {
            let probe = model.project(&features[s])?;
            scores
                .impostor_unenrolled
                .extend(index.scores_per_staff(&probe)?);
        }
    }
    Ok(scores)
}

/// Fold of each sample: image `i` of person `p` (in order) goes to `(i + p) mod k`.
fn assign_folds(people: &[usize], n_people: usize) -> Vec<usize> {
    let mut seen = vec![0usize; n_people];
    let mut index_in_person = Vec::with_capacity(people.len());
    for &p in people {
        index_in_person.push(seen[p]);
        seen[p] += 1;
    }
    let most = seen.iter().copied().max().unwrap_or(0);
    let k = if most >= 2 {
        most.min(MAX_FOLDS)
    } else {
        n_people.clamp(1, MAX_FOLDS)
    };
    people
        .iter()
        .zip(&index_in_person)
        .map(|(&p, &i)| (i + p) % k)
        .collect()
}

/// Impostor scores needed to calibrate at `target_fmr`: `ceil(1 / target_fmr)`.
pub(super) fn impostor_scores_needed(target_fmr: f64) -> usize {
    (1.0 / target_fmr).ceil() as usize
}

/// The documented conservative default: the highest impostor score seen plus
/// [`DEFAULT_THRESHOLD_MARGIN`], kept within [[`DEFAULT_THRESHOLD_FLOOR`],
/// [`DEFAULT_THRESHOLD_CAP`]]; [`DEFAULT_THRESHOLD_NO_IMPOSTORS`] when there is none.
pub(super) fn conservative_default(max_impostor: Option<f32>) -> f32 {
    match max_impostor {
        None => DEFAULT_THRESHOLD_NO_IMPOSTORS,
        Some(m) => {
            (m + DEFAULT_THRESHOLD_MARGIN).clamp(DEFAULT_THRESHOLD_FLOOR, DEFAULT_THRESHOLD_CAP)
        }
    }
}

/// Chooses the threshold for `target_fmr` from cross-validated scores (both kinds of
/// impostor scores together) and records how.
pub(super) fn choose_threshold(scores: &CrossValidatedScores, target_fmr: f64) -> Thresholds {
    let needed = impostor_scores_needed(target_fmr);
    let impostor: Vec<f32> = scores
        .impostor
        .iter()
        .chain(&scores.impostor_unenrolled)
        .copied()
        .collect();
    let max_impostor = impostor.iter().copied().reduce(f32::max);
    let (threshold, source, reason) = match threshold_for_fmr(&impostor, target_fmr) {
        Some(t) if impostor.len() >= needed => (t, ThresholdSource::Calibrated, None),
        _ => (
            conservative_default(max_impostor),
            ThresholdSource::ConservativeDefault,
            Some(format!(
                "{} cross-validated impostor scores, {needed} needed for a false-match rate of \
                 {target_fmr}: using the conservative default (highest impostor score + \
                 {DEFAULT_THRESHOLD_MARGIN}, within [{DEFAULT_THRESHOLD_FLOOR}, \
                 {DEFAULT_THRESHOLD_CAP}]; {DEFAULT_THRESHOLD_NO_IMPOSTORS} with no impostor scores)",
                impostor.len()
            )),
        ),
    };
    let rate = |n: usize, d: usize| (d > 0).then(|| n as f64 / d as f64);
    Thresholds {
        target_fmr,
        threshold,
        source,
        reason,
        method: format!(
            "{}-fold cross-validation over enrolled images (image i of person p in fold (i+p) mod k), \
             plus people held out of the fit (person p in fold p mod min(5, people))",
            scores.folds
        ),
        folds: scores.folds,
        impostor_scores: impostor.len(),
        impostor_scores_unenrolled: scores.impostor_unenrolled.len(),
        genuine_scores: scores.genuine.len(),
        impostor_scores_needed: needed,
        max_impostor_score: max_impostor,
        measured_fmr: rate(
            impostor.iter().filter(|&&s| s >= threshold).count(),
            impostor.len(),
        ),
        measured_fnmr: rate(
            scores.genuine.iter().filter(|&&s| s < threshold).count(),
            scores.genuine.len(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The threshold used meets the FMR and no lower candidate threshold does (brute force).
    #[test]
    fn threshold_is_the_lowest_meeting_the_fmr() {
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        for n in [1usize, 2, 7, 100, 1000] {
            let mut imp: Vec<f32> = (0..n).map(|_| rnd()).collect();
            imp.push(imp[0]); // a tie
            for fmr in [1e-3, 1e-2, 0.1, 0.5] {
                let t = threshold_for_fmr(&imp, fmr).unwrap();
                let fm = |t: f32| imp.iter().filter(|&&s| s >= t).count() as f64 / imp.len() as f64;
                assert!(fm(t) <= fmr, "n {n} fmr {fmr}: {} > {fmr}", fm(t));
                // every score at or below t's predecessor candidate fails
                for &c in &imp {
                    if c < t {
                        assert!(
                            fm(c) > fmr,
                            "n {n} fmr {fmr}: lower threshold {c} also works"
                        );
                    }
                }
            }
        }
        assert_eq!(threshold_for_fmr(&[], 0.1), None);
    }

    #[test]
    fn folds_rotate_over_people_and_images() {
        assert_eq!(assign_folds(&[0, 0, 0, 1, 1, 1], 2), vec![0, 1, 2, 1, 2, 0]);
        // one image each: folds by person
        assert_eq!(assign_folds(&[0, 1, 2], 3), vec![0, 1, 2]);
        // at most MAX_FOLDS
        let people = vec![0; 12];
        assert_eq!(
            *assign_folds(&people, 1).iter().max().unwrap(),
            MAX_FOLDS - 1
        );
    }

    #[test]
    fn too_few_impostors_use_the_conservative_default() {
        let scores = CrossValidatedScores {
            genuine: vec![0.9, 0.8, 0.95],
            impostor: vec![0.1, 0.3],
            impostor_unenrolled: vec![-0.2],
            folds: 3,
        };
        let t = choose_threshold(&scores, 1e-3);
        assert_eq!(t.source, ThresholdSource::ConservativeDefault);
        assert!((t.threshold - 0.5).abs() < 1e-6, "{}", t.threshold); // 0.3 + 0.1 -> floor 0.5
        assert!(t.reason.as_deref().unwrap().contains("1000 needed"));
        assert_eq!(t.measured_fmr, Some(0.0));
        assert_eq!(t.measured_fnmr, Some(0.0));
        let none = choose_threshold(&CrossValidatedScores::default(), 1e-3);
        assert_eq!(none.threshold, DEFAULT_THRESHOLD_NO_IMPOSTORS);
        assert_eq!(none.measured_fmr, None);
    }

    #[test]
    fn enough_impostors_calibrate() {
        let impostor: Vec<f32> = (0..1000).map(|i| i as f32 / 1000.0).collect();
        let scores = CrossValidatedScores {
            genuine: vec![0.9995, 0.99, 0.5],
            impostor,
            impostor_unenrolled: Vec::new(),
            folds: 5,
        };
        let t = choose_threshold(&scores, 1e-2);
        assert_eq!(t.source, ThresholdSource::Calibrated);
        // 10 false matches allowed: just above the 11th highest, 0.989
        assert_eq!(t.threshold, 0.989f32.next_up());
        assert_eq!(t.measured_fmr, Some(0.01));
        assert_eq!(t.measured_fnmr, Some(1.0 / 3.0));
    }
}
