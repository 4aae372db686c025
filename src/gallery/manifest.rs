//! The gallery manifest and thresholds records (JSON files inside each version).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gallery::integrity::FileDigest;

/// Value of [`Manifest::format`].
pub(super) const FORMAT: &str = "wavegate-gallery";
/// Manifest format version written by this build (and the only one it reads).
pub(super) const FORMAT_VERSION: u32 = 1;
/// Manifest file name inside a version.
pub(super) const MANIFEST_FILE: &str = "manifest.json";
/// Thresholds file name inside a version.
pub(super) const THRESHOLDS_FILE: &str = "thresholds.json";
/// Model file name inside a version (present when at least one person is enrolled).
pub(super) const MODEL_FILE: &str = "model.bin";
/// Templates file name inside a version.
pub(super) const TEMPLATES_FILE: &str = "templates.bin";
/// Directory of the per-person crops files inside a version.
pub(super) const CROPS_DIR: &str = "crops";

/// The crops file of one person, relative to the version directory.
pub(super) fn crops_file(staff_id: &str) -> String {
    format!("{CROPS_DIR}/{staff_id}.crops")
}

/// How faces are acquired from images, fixed for a gallery when it is created.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AcquisitionMode {
    /// Whole camera frames: the face is detected first.
    Frame,
    /// Pre-cropped faces (AT&T-like): the whole image is the face, no detection.
    Cropped,
}

impl std::fmt::Display for AcquisitionMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            AcquisitionMode::Frame => "frame",
            AcquisitionMode::Cropped => "cropped",
        })
    }
}

/// The fitted model as the manifest describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    /// `"pca"` or `"pca-lda"`: what the fit actually used (LDA needs two or more people).
    pub projection: String,
    /// `"none"` or `"whiten"`: the axis scaling.
    pub whitening: String,
    /// The LDA ridge (fraction of the mean within-class variance added to its diagonal).
    pub regularisation: f64,
    /// Feature vector length the model takes.
    pub input_dim: usize,
    /// Template length the model gives.
    pub output_dim: usize,
    /// Version of the face features the model was fitted on
    /// ([`crate::face::FEATURE_VERSION`]); a manifest written before it was recorded reads
    /// as 1. A model on other features than this build computes is refused when scoring.
    #[serde(default = "legacy_feature_version")]
    pub feature_version: u32,
    /// Number of enrolled images it was fitted on.
    pub samples: usize,
    /// Number of people it was fitted on.
    pub classes: usize,
}

/// The feature version of manifests that do not record one (the first round's features).
fn legacy_feature_version() -> u32 {
    1
}

/// One enrolled image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageRecord {
    /// SHA-256 of the image file's bytes at enrolment, lower-case hex.
    pub sha256: String,
    /// The file name it was enrolled from (for people, not for checks).
    pub source: String,
    /// When it was enrolled, RFC 3339 UTC.
    pub enrolled: String,
}

/// One enrolled person. Their crops, in the order of `images`, are in `crops/<id>.crops`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaffRecord {
    /// Validated staff id (see `crate::matcher::StaffId`).
    pub id: String,
    /// Display name.
    pub name: String,
    /// Role, if given.
    pub role: Option<String>,
    /// When the person was first enrolled, RFC 3339 UTC.
    pub enrolled: String,
    /// The enrolled images, in crop order.
    pub images: Vec<ImageRecord>,
}

/// The gallery manifest (`manifest.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always `"wavegate-gallery"`.
    pub format: String,
    /// The manifest format version (now 1).
    pub format_version: u32,
    /// Counter raised by every change; equals the `n` of `versions/v<n>`.
    pub gallery_version: u64,
    /// When the gallery was created, RFC 3339 UTC.
    pub created: String,
    /// When this version was written, RFC 3339 UTC.
    pub updated: String,
    /// How faces are acquired, for enrolment and for probes alike.
    pub acquisition: AcquisitionMode,
    /// A hint shown when no key is set (e.g. which variable the demo gallery uses); never the key of a real gallery.
    pub key_hint: Option<String>,
    /// The fitted model, `None` when nobody is enrolled.
    pub model: Option<ModelInfo>,
    /// Enrolled people, sorted by id.
    pub staff: Vec<StaffRecord>,
    /// SHA-256 of every other file of the version (path → hex), checked by `gallery check`.
    pub files: BTreeMap<String, String>,
}

impl Manifest {
    /// Parses and validates a manifest (format, version, sorted unique ids, hex hashes).
    pub fn from_json(bytes: &[u8], path: &std::path::Path) -> Result<Self> {
        let corrupt = |reason: String| Error::Corrupt {
            path: path.to_path_buf(),
            reason,
        };
        let m: Manifest = serde_json::from_slice(bytes)
            .map_err(|e| corrupt(format!("manifest is not valid: {e}")))?;
        if m.format != FORMAT {
            return Err(corrupt(format!(
                "format is {:?}, expected {FORMAT:?}",
                m.format
            )));
        }
        if m.format_version != FORMAT_VERSION {
            return Err(corrupt(format!(
                "format version {}, this build reads version {FORMAT_VERSION}",
                m.format_version
            )));
        }
        for pair in m.staff.windows(2) {
            if pair[0].id >= pair[1].id {
                return Err(corrupt(format!(
                    "staff ids not sorted and unique at {:?}",
                    pair[1].id
                )));
            }
        }
        let is_hex = |s: &str| s.len() == 64 && s.bytes().all(|b| b.is_ascii_hexdigit());
        for s in &m.staff {
            if s.images.is_empty() {
                return Err(corrupt(format!("staff {:?} has no images", s.id)));
            }
            if let Some(bad) = s.images.iter().find(|i| !is_hex(&i.sha256)) {
                return Err(corrupt(format!("bad image hash {:?}", bad.sha256)));
            }
        }
        if let Some((p, _)) = m.files.iter().find(|(_, h)| !is_hex(h)) {
            return Err(corrupt(format!("bad file hash for {p:?}")));
        }
        Ok(m)
    }

    /// Serialises as pretty JSON.
    pub fn to_json(&self) -> Vec<u8> {
        // A struct of strings, numbers and maps with string keys always serialises.
        let mut v = serde_json::to_vec_pretty(self).expect("manifest serialises");
        v.push(b'\n');
        v
    }

    /// Checks that `files` (the digests of the version's files) are exactly the ones listed, with
    /// matching hashes; returns one message per problem.
    pub fn check_files(&self, files: &BTreeMap<String, FileDigest>) -> Vec<String> {
        let mut problems = Vec::new();
        for (name, want) in &self.files {
            match files.get(name) {
                None => problems.push(format!("{name}: listed in the manifest but missing")),
                Some(digest) => {
                    let got = digest.hex();
                    if &got != want {
                        problems.push(format!("{name}: SHA-256 is {got}, manifest says {want}"));
                    }
                }
            }
        }
        for name in files.keys() {
            if name != MANIFEST_FILE && !self.files.contains_key(name) {
                problems.push(format!("{name}: present but not listed in the manifest"));
            }
        }
        problems
    }

    /// The record of one person.
    pub fn staff(&self, id: &str) -> Option<&StaffRecord> {
        self.staff
            .binary_search_by(|s| s.id.as_str().cmp(id))
            .ok()
            .map(|i| &self.staff[i])
    }
}

/// How the threshold was set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ThresholdSource {
    /// From cross-validated impostor scores at the target FMR.
    Calibrated,
    /// Too few impostor scores for the target FMR: the documented conservative default.
    ConservativeDefault,
}

/// The calibrated decision threshold (`thresholds.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thresholds {
    /// The false-match rate asked for.
    pub target_fmr: f64,
    /// Accept when score >= threshold (scores are cosine similarities in [-1, 1]).
    pub threshold: f32,
    /// Calibrated or conservative default.
    pub source: ThresholdSource,
    /// Why the default was used, in words (`None` when calibrated).
    pub reason: Option<String>,
    /// How the scores were obtained.
    pub method: String,
    /// Number of cross-validation folds.
    pub folds: usize,
    /// Impostor scores in all (held-out image against another person's templates).
    pub impostor_scores: usize,
    /// Of those, scores of people held out of the fit entirely (non-staff-like impostors).
    pub impostor_scores_unenrolled: usize,
    /// Genuine scores (held-out image against its own person's other templates).
    pub genuine_scores: usize,
    /// Impostor scores needed to calibrate at the target FMR (`ceil(1 / target_fmr)`).
    pub impostor_scores_needed: usize,
    /// Highest impostor score seen, if any.
    pub max_impostor_score: Option<f32>,
    /// FMR of the threshold on the cross-validated impostor scores.
    pub measured_fmr: Option<f64>,
    /// FNMR of the threshold on the cross-validated genuine scores.
    pub measured_fnmr: Option<f64>,
}

impl Thresholds {
    /// A plain warning when the threshold is not usable as calibrated: too few impostor
    /// scores (a conservative default was used), or a cross-validated FMR above the
    /// target; `None` when it is fine.
    pub fn warning(&self) -> Option<String> {
        if self.source == ThresholdSource::ConservativeDefault
            || self.impostor_scores < self.impostor_scores_needed
        {
            return Some(format!(
                "the gallery is too small to calibrate its threshold: {} impostor scores, {} \
                 needed for a false-match rate of {}; enrol more people",
                self.impostor_scores, self.impostor_scores_needed, self.target_fmr
            ));
        }
        match self.measured_fmr {
            Some(f) if f > self.target_fmr => Some(format!(
                "the cross-validated false-match rate {f:.4} is above the target {}: the \
                 threshold does not hold on this gallery; enrol more people or images",
                self.target_fmr
            )),
            _ => None,
        }
    }

    /// Parses a thresholds record, checking that the numbers are in range.
    pub fn from_json(bytes: &[u8], path: &std::path::Path) -> Result<Self> {
        let corrupt = |reason: String| Error::Corrupt {
            path: path.to_path_buf(),
            reason,
        };
        let t: Thresholds = serde_json::from_slice(bytes)
            .map_err(|e| corrupt(format!("thresholds record is not valid: {e}")))?;
        if !(t.target_fmr > 0.0 && t.target_fmr < 1.0) {
            return Err(corrupt(format!(
                "target FMR {} outside (0, 1)",
                t.target_fmr
            )));
        }
        if !t.threshold.is_finite() {
            return Err(corrupt(format!("threshold {} is not finite", t.threshold)));
        }
        Ok(t)
    }

    /// Serialises as pretty JSON.
    pub fn to_json(&self) -> Vec<u8> {
        // Finite numbers, strings and options always serialise.
        let mut v = serde_json::to_vec_pretty(self).expect("thresholds serialise");
        v.push(b'\n');
        v
    }
}
