//! Checkpoint decisions: 1:1 verification of a claimed identity and 1:N identification with
//! an "unknown" answer, against a loaded gallery.
//!
//! A rejection is a result, not an error: no face in the image, a claim for somebody who
//! is not enrolled and a score under the threshold are all [`VerifyDecision::Rejected`]
//! with a [`RejectReason`].
//!
//! The checkpoint owns the whole decision: detect → normalise → project → score →
//! threshold → outcome → audit line appended and fsynced (see [`AuditPolicy`] for a loop
//! that decides 30 times a second). The outcomes serialise to the JSON the `verify` and
//! `identify` commands print (field names pinned by a test against the README).
//!
//! ```no_run
//! # fn main() -> wavegate::Result<()> {
//! use wavegate::{Checkpoint, CheckpointOptions, Gallery, Key, StaffId};
//! use wavegate::gallery::read_image;
//! let gallery = Gallery::open("gallery", &Key::resolve(None)?)?;
//! let mut checkpoint = Checkpoint::new(gallery, CheckpointOptions::default())?;
//! let probe = read_image("probe.pgm".as_ref(), &Default::default())?;
//! let outcome = checkpoint.verify(&probe.probe(), &StaffId::new("s1")?)?;
//! println!("{}", serde_json::to_string(&outcome).unwrap_or_default());
//! # Ok(()) }
//! ```

use std::num::NonZeroUsize;
use std::path::PathBuf;

use serde::{Serialize, Serializer};

use crate::SCHEMA_VERSION;
use crate::error::{Error, Result};
use crate::face::{FEATURE_VERSION, FaceBox, FacePipeline, PipelineOptions, features};
use crate::gallery::audit::{self, AUDIT_FILE, AuditRecord};
use crate::gallery::clock::now_rfc3339;
use crate::gallery::integrity::sha256_hex;
use crate::gallery::{CropSize, Gallery};
use crate::matcher::StaffId;
use crate::plane::Plane;

/// What a decision is made on: the grey image, and what the audit line says about it.
#[derive(Clone, Copy, Debug)]
pub struct Probe<'a> {
    /// The grey image (a camera frame, or a face crop for a cropped-mode gallery).
    pub image: &'a Plane<u8>,
    /// Where it came from, as the audit log should name it (a path, "camera 0 frame 17").
    pub source: &'a str,
    /// SHA-256 of the file's bytes, lower-case hex; `None` for a frame that never was a
    /// file, in which case the checkpoint hashes the pixels (see [`pixel_sha256`]).
    pub sha256: Option<&'a str>,
}

impl<'a> Probe<'a> {
    /// A frame that is not a file (from a camera or a video link).
    pub fn frame(image: &'a Plane<u8>, source: &'a str) -> Self {
        Probe {
            image,
            source,
            sha256: None,
        }
    }
}

/// SHA-256 (lower-case hex) of a frame: its width and height as little-endian `u32`, then
/// its pixels row by row. Recorded for probes that were never a file.
pub fn pixel_sha256(image: &Plane<u8>) -> String {
    let mut bytes = Vec::with_capacity(8 + image.data().len());
    bytes.extend_from_slice(&(image.width() as u32).to_le_bytes());
    bytes.extend_from_slice(&(image.height() as u32).to_le_bytes());
    bytes.extend_from_slice(image.data());
    sha256_hex(&bytes)
}

/// Which decisions are written to the audit log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AuditPolicy {
    /// One line per decision (the command line's choice: one decision per run).
    #[default]
    EveryDecision,
    /// One line when the decision differs from the last one written by this checkpoint
    /// (another command, claim, decision or identified person); repeats are not written.
    /// For a loop deciding on every camera frame: the log then records each change of who
    /// stands in front and whether they were accepted, not 30 identical lines a second.
    ChangesOnly,
}

/// Where the audit log is.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum AuditLog {
    /// `audit.log` in the gallery directory.
    #[default]
    InGallery,
    /// This file (created when needed).
    File(PathBuf),
}

/// How a [`Checkpoint`] works: the face pipeline and the audit log.
#[derive(Clone, Debug, Default)]
pub struct CheckpointOptions {
    /// Detection, alignment and normalisation.
    pub pipeline: PipelineOptions,
    /// Where decisions are recorded.
    pub audit_log: AuditLog,
    /// Which decisions are recorded.
    pub audit_policy: AuditPolicy,
}

/// Accepted or rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum VerifyDecision {
    /// The score reached the threshold for the claimed id.
    Accepted,
    /// See the [`RejectReason`].
    Rejected,
}

/// Why a claim was rejected or nobody was identified.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RejectReason {
    /// No usable face was found in the image.
    NoFace,
    /// The claimed id is not enrolled in this gallery.
    NotEnrolled,
    /// Nobody is enrolled in this gallery.
    EmptyGallery,
    /// The best score is under the threshold.
    BelowThreshold,
}

impl std::fmt::Display for RejectReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RejectReason::NoFace => "no usable face found in the image",
            RejectReason::NotEnrolled => "the claimed id is not enrolled in this gallery",
            RejectReason::EmptyGallery => "nobody is enrolled in this gallery",
            RejectReason::BelowThreshold => "score is below the threshold",
        })
    }
}

/// The outcome of [`Checkpoint::verify`]; its JSON is what `wavegate verify --json` prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VerifyOutcome {
    /// The JSON schema version ([`SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// Accepted or rejected.
    pub decision: VerifyDecision,
    /// The claimed id.
    pub claim: StaffId,
    /// The claimed person's display name (`None` when not enrolled).
    pub name: Option<String>,
    /// Best cosine similarity to the claimed person's templates (`None` without a face or
    /// without such a person).
    pub score: Option<f32>,
    /// The gallery's threshold (accept when score >= threshold).
    pub threshold: f32,
    /// Why it was rejected (`None` when accepted); the JSON holds its text.
    #[serde(serialize_with = "reason_text")]
    pub reason: Option<RejectReason>,
    /// The face used, in image pixels (`None` when none was found); the JSON holds
    /// `{"x", "y", "width", "height"}`.
    #[serde(serialize_with = "face_rect")]
    pub face: Option<FaceBox>,
    /// How many faces the image held (the largest is used).
    pub faces_found: usize,
    /// The gallery version decided against.
    pub gallery_version: u64,
    /// SHA-256 of the probe (file bytes, or [`pixel_sha256`] for a frame).
    pub image_sha256: String,
}

/// Identified or unknown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum IdentifyDecision {
    /// At least one enrolled person scores at or above the threshold.
    Identified,
    /// Nobody does.
    Unknown,
}

/// One ranked candidate of an identification.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Enrolled staff id.
    pub staff_id: StaffId,
    /// Display name.
    pub name: String,
    /// Best cosine similarity to that person's templates.
    pub score: f32,
    /// Whether the score reaches the threshold.
    pub passes: bool,
}

/// The outcome of [`Checkpoint::identify`]; its JSON is what `wavegate identify --json`
/// prints.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IdentifyOutcome {
    /// The JSON schema version ([`SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// Identified or unknown.
    pub decision: IdentifyDecision,
    /// The `top` best-scoring enrolled people, best first, each with whether it passes the
    /// threshold (the decision is "identified" when the first one passes).
    pub candidates: Vec<Candidate>,
    /// The closest enrolled person even when under the threshold (`None` without a face or
    /// when nobody is enrolled), for the audit log and for tuning.
    pub best: Option<Candidate>,
    /// The gallery's threshold.
    pub threshold: f32,
    /// Why nobody was identified (`None` when identified); the JSON holds its text.
    #[serde(serialize_with = "reason_text")]
    pub reason: Option<RejectReason>,
    /// The face used; the JSON holds `{"x", "y", "width", "height"}`.
    #[serde(serialize_with = "face_rect")]
    pub face: Option<FaceBox>,
    /// How many faces the image held.
    pub faces_found: usize,
    /// The gallery version decided against.
    pub gallery_version: u64,
    /// SHA-256 of the probe (file bytes, or [`pixel_sha256`] for a frame).
    pub image_sha256: String,
}

impl IdentifyOutcome {
    /// The enrolled person this outcome identified: the first candidate when it passes the
    /// threshold, else `None`. Unlike `candidates.first()` or `best`, which name the nearest
    /// person whatever the score, this is the only value that may be acted on as a match.
    pub fn identified(&self) -> Option<&Candidate> {
        self.candidates
            .first()
            .filter(|c| c.passes && self.decision == IdentifyDecision::Identified)
    }
}

fn reason_text<S: Serializer>(
    r: &Option<RejectReason>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    match r {
        Some(r) => s.collect_str(r),
        None => s.serialize_none(),
    }
}

fn face_rect<S: Serializer>(f: &Option<FaceBox>, s: S) -> std::result::Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    struct Rect {
        x: u32,
        y: u32,
        width: u32,
        height: u32,
    }
    f.map(|f| Rect {
        x: f.x,
        y: f.y,
        width: f.width,
        height: f.height,
    })
    .serialize(s)
}

/// What [`AuditPolicy::ChangesOnly`] compares: the decision without its score.
#[derive(Clone, Debug, PartialEq, Eq)]
struct DecisionKey {
    command: &'static str,
    claim: Option<String>,
    decision: &'static str,
    identified: Option<String>,
}

/// A gallery and a face pipeline, set up once, deciding on probe images.
#[derive(Debug)]
pub struct Checkpoint {
    gallery: Gallery,
    pipeline: FacePipeline,
    template: Vec<f32>,
    audit_path: PathBuf,
    audit_policy: AuditPolicy,
    last_audited: Option<DecisionKey>,
    crop_geometry: Option<CropSize>,
}

impl Checkpoint {
    /// Sets up the face pipeline and the audit log for `gallery`.
    pub fn new(gallery: Gallery, options: CheckpointOptions) -> Result<Self> {
        let audit_path = match options.audit_log {
            AuditLog::InGallery => gallery.root().join(AUDIT_FILE),
            AuditLog::File(p) => p,
        };
        let crop_geometry = CropSize::of_gallery(&gallery)?;
        Ok(Checkpoint {
            crop_geometry,
            gallery,
            pipeline: FacePipeline::new(options.pipeline)?,
            template: Vec::new(),
            audit_path,
            audit_policy: options.audit_policy,
            last_audited: None,
        })
    }

    /// The audit log decisions are appended to.
    pub fn audit_path(&self) -> &std::path::Path {
        &self.audit_path
    }

    /// Appends the audit line for a decision (subject to the policy), fsynced.
    fn audit(
        &mut self,
        key: DecisionKey,
        record: impl FnOnce(DecisionKey) -> AuditRecord,
    ) -> Result<()> {
        if self.audit_policy == AuditPolicy::ChangesOnly && self.last_audited.as_ref() == Some(&key)
        {
            return Ok(());
        }
        audit::append(&self.audit_path, &record(key.clone()))?;
        self.last_audited = Some(key);
        Ok(())
    }

    /// The gallery decisions are made against.
    pub fn gallery(&self) -> &Gallery {
        &self.gallery
    }

    /// Finds the face in the gallery's acquisition mode and projects it; `Ok(None)` = no face.
    fn probe(&mut self, probe: &Probe<'_>) -> Result<Option<(FaceBox, usize)>> {
        let image = probe.image;
        if let Some(g) = &self.crop_geometry {
            g.check(
                self.gallery.root(),
                probe.source,
                image.width() as u32,
                image.height() as u32,
            )?;
        }
        let Some(face) = self
            .pipeline
            .normalise(image, self.gallery.acquisition().into())?
        else {
            return Ok(None);
        };
        let Some(model) = self.gallery.model() else {
            return Ok(Some((face.face, face.faces_found)));
        };
        check_feature_version(self.gallery.root(), self.gallery.manifest().model.as_ref())?;
        let f = features(&face);
        if f.len() != model.input_dim() {
            return Err(Error::Corrupt {
                path: self.gallery.root().to_path_buf(),
                reason: format!(
                    "the gallery's model takes {} features but this build's face pipeline gives {}; \
                     run `wavegate gallery refit` (or re-enrol if the crop size changed)",
                    model.input_dim(),
                    f.len()
                ),
            });
        }
        model.project_into(&f, &mut self.template)?;
        Ok(Some((face.face, face.faces_found)))
    }

    /// Checks `claim` against the face in the probe and records the decision in the audit
    /// log (per the [`AuditPolicy`]) before returning it.
    pub fn verify(&mut self, probe: &Probe<'_>, claim: &StaffId) -> Result<VerifyOutcome> {
        let out = self.decide_verify(probe, claim)?;
        let key = DecisionKey {
            command: "verify",
            claim: Some(claim.to_string()),
            decision: match out.decision {
                VerifyDecision::Accepted => "accepted",
                VerifyDecision::Rejected => "rejected",
            },
            identified: None,
        };
        self.audit(key, |k| AuditRecord {
            time: now_rfc3339(),
            command: k.command.into(),
            claim: k.claim,
            decision: k.decision.into(),
            score: out.score,
            threshold: out.threshold,
            identified: None,
            reason: out.reason.map(|r| r.to_string()),
            image_sha256: out.image_sha256.clone(),
            image: probe.source.to_string(),
            gallery_version: out.gallery_version,
        })?;
        Ok(out)
    }

    fn decide_verify(&mut self, probe: &Probe<'_>, claim: &StaffId) -> Result<VerifyOutcome> {
        let threshold = self.gallery.threshold();
        let mut out = VerifyOutcome {
            schema_version: SCHEMA_VERSION,
            decision: VerifyDecision::Rejected,
            claim: claim.clone(),
            name: self.gallery.staff(claim).map(|s| s.name.clone()),
            score: None,
            threshold,
            reason: None,
            face: None,
            faces_found: 0,
            gallery_version: self.gallery.version(),
            image_sha256: probe_sha256(probe),
        };
        let Some((face, faces_found)) = self.probe(probe)? else {
            out.reason = Some(RejectReason::NoFace);
            return Ok(out);
        };
        out.face = Some(face);
        out.faces_found = faces_found;
        let score = if self.gallery.model().is_some() {
            self.gallery.index().try_verify(claim, &self.template)?
        } else {
            None
        };
        match score {
            None => out.reason = Some(RejectReason::NotEnrolled),
            Some(s) => {
                out.score = Some(s);
                if s >= threshold {
                    out.decision = VerifyDecision::Accepted;
                } else {
                    out.reason = Some(RejectReason::BelowThreshold);
                }
            }
        }
        Ok(out)
    }

    /// Finds who is in the probe: the enrolled people at or above the threshold, best
    /// first, at most `top`; records the decision in the audit log (per the
    /// [`AuditPolicy`]) before returning it.
    pub fn identify(&mut self, probe: &Probe<'_>, top: NonZeroUsize) -> Result<IdentifyOutcome> {
        let out = self.decide_identify(probe, top)?;
        self.record_identify(probe, &out)?;
        Ok(out)
    }

    /// Decides like [`Checkpoint::identify`] but records nothing: for a caller that acts on
    /// a decision made over several frames (the HRI loop smooths the per-frame answers) and
    /// records that decision with [`Checkpoint::record_identify`]. Every decision acted on
    /// must be recorded.
    pub fn identify_unrecorded(
        &mut self,
        probe: &Probe<'_>,
        top: NonZeroUsize,
    ) -> Result<IdentifyOutcome> {
        self.decide_identify(probe, top)
    }

    /// Records an identification decision in the audit log (per the [`AuditPolicy`]):
    /// `out` is the decision the caller acts on, `probe` the frame it was made at.
    pub fn record_identify(&mut self, probe: &Probe<'_>, out: &IdentifyOutcome) -> Result<()> {
        let key = DecisionKey {
            command: "identify",
            claim: None,
            decision: match out.decision {
                IdentifyDecision::Identified => "identified",
                IdentifyDecision::Unknown => "unknown",
            },
            identified: out.candidates.first().map(|c| c.staff_id.to_string()),
        };
        self.audit(key, |k| AuditRecord {
            time: now_rfc3339(),
            command: k.command.into(),
            claim: None,
            decision: k.decision.into(),
            score: out.best.as_ref().map(|b| b.score),
            threshold: out.threshold,
            identified: k.identified,
            reason: out.reason.map(|r| r.to_string()),
            image_sha256: out.image_sha256.clone(),
            image: probe.source.to_string(),
            gallery_version: out.gallery_version,
        })
    }

    fn decide_identify(&mut self, probe: &Probe<'_>, top: NonZeroUsize) -> Result<IdentifyOutcome> {
        let threshold = self.gallery.threshold();
        let mut out = IdentifyOutcome {
            schema_version: SCHEMA_VERSION,
            decision: IdentifyDecision::Unknown,
            candidates: Vec::new(),
            best: None,
            threshold,
            reason: None,
            face: None,
            faces_found: 0,
            gallery_version: self.gallery.version(),
            image_sha256: probe_sha256(probe),
        };
        let Some((face, faces_found)) = self.probe(probe)? else {
            out.reason = Some(RejectReason::NoFace);
            return Ok(out);
        };
        out.face = Some(face);
        out.faces_found = faces_found;
        if self.gallery.model().is_none() || self.gallery.index().is_empty() {
            out.reason = Some(RejectReason::EmptyGallery);
            return Ok(out);
        }
        let ranked = self
            .gallery
            .index()
            .try_identify(&self.template, top.get())?;
        let name_of = |id: &StaffId| {
            self.gallery
                .staff(id)
                .map_or_else(String::new, |s| s.name.clone())
        };
        out.candidates = ranked
            .iter()
            .map(|m| Candidate {
                staff_id: m.staff_id.clone(),
                name: name_of(&m.staff_id),
                score: m.score,
                passes: m.score >= threshold,
            })
            .collect();
        out.best = out.candidates.first().cloned();
        if !out.candidates.iter().any(|c| c.passes) {
            out.reason = Some(RejectReason::BelowThreshold);
        } else {
            out.decision = IdentifyDecision::Identified;
        }
        Ok(out)
    }
}

fn probe_sha256(probe: &Probe<'_>) -> String {
    probe
        .sha256
        .map_or_else(|| pixel_sha256(probe.image), str::to_string)
}

/// Refuses a model fitted on other face features than this build computes
/// ([`FEATURE_VERSION`]): its scores would be meaningless.
fn check_feature_version(
    root: &std::path::Path,
    model: Option<&crate::gallery::ModelInfo>,
) -> Result<()> {
    let fitted_on = model.map_or(FEATURE_VERSION, |m| m.feature_version);
    if fitted_on == FEATURE_VERSION {
        return Ok(());
    }
    Err(Error::Corrupt {
        path: root.to_path_buf(),
        reason: format!(
            "the gallery's model was fitted on face features version {fitted_on}, this build \
             computes version {FEATURE_VERSION}; run `wavegate gallery refit` to refit it on \
             the stored crops"
        ),
    })
}

#[cfg(test)]
mod feature_version_tests {
    use super::*;

    #[test]
    fn a_model_on_other_features_is_refused_with_the_way_out() {
        let json = br#"{"projection":"pca-lda","whitening":"none","regularisation":0.1,
            "input_dim":4608,"output_dim":19,"samples":100,"classes":20}"#;
        // a first-round manifest does not record the version: it reads as 1
        let old: crate::gallery::ModelInfo = serde_json::from_slice(json).unwrap();
        assert_eq!(old.feature_version, 1);
        let e = check_feature_version(std::path::Path::new("g"), Some(&old)).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, Error::Corrupt { .. }), "{e:?}");
        assert!(msg.contains("version 1") && msg.contains("refit"), "{msg}");
        let new = crate::gallery::ModelInfo {
            feature_version: FEATURE_VERSION,
            ..old
        };
        assert!(check_feature_version(std::path::Path::new("g"), Some(&new)).is_ok());
        assert!(check_feature_version(std::path::Path::new("g"), None).is_ok());
    }
}
