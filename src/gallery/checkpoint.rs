//! Checkpoint decisions: 1:1 verification of a claimed identity and 1:N identification with
//! an "unknown" answer, against a loaded gallery.
//!
//! A rejection is a result, not an error: no face in the image, a claim for somebody who
//! is not enrolled and a score under the threshold are all [`VerifyDecision::Rejected`]
//! with a [`RejectReason`].

use std::num::NonZeroUsize;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::face::{FaceBox, FacePipeline, PipelineOptions, features};
use crate::gallery::Gallery;
use crate::matcher::StaffId;
use crate::plane::Plane;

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

/// The outcome of [`Checkpoint::verify`].
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyOutcome {
    /// The claimed id.
    pub claim: StaffId,
    /// Accepted or rejected.
    pub decision: VerifyDecision,
    /// Best cosine similarity to the claimed person's templates (`None` without a face or
    /// without such a person).
    pub score: Option<f32>,
    /// The gallery's threshold (accept when score >= threshold).
    pub threshold: f32,
    /// Why it was rejected (`None` when accepted).
    pub reason: Option<RejectReason>,
    /// The face used, in image pixels (`None` when none was found).
    pub face: Option<FaceBox>,
    /// How many faces the image held (the largest is used).
    pub faces_found: usize,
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
}

/// The outcome of [`Checkpoint::identify`].
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyOutcome {
    /// Identified or unknown.
    pub decision: IdentifyDecision,
    /// Candidates at or above the threshold, best first, at most `top`.
    pub candidates: Vec<Candidate>,
    /// The closest enrolled person even when under the threshold (`None` without a face or
    /// when nobody is enrolled), for the audit log and for tuning.
    pub best: Option<Candidate>,
    /// The gallery's threshold.
    pub threshold: f32,
    /// Why nobody was identified (`None` when identified).
    pub reason: Option<RejectReason>,
    /// The face used.
    pub face: Option<FaceBox>,
    /// How many faces the image held.
    pub faces_found: usize,
}

/// A gallery and a face pipeline, set up once, deciding on probe images.
#[derive(Debug)]
pub struct Checkpoint {
    gallery: Gallery,
    pipeline: FacePipeline,
    template: Vec<f32>,
}

impl Checkpoint {
    /// Sets up the face pipeline for `gallery`.
    pub fn new(gallery: Gallery, options: PipelineOptions) -> Result<Self> {
        Ok(Checkpoint {
            gallery,
            pipeline: FacePipeline::new(options)?,
            template: Vec::new(),
        })
    }

    /// The gallery decisions are made against.
    pub fn gallery(&self) -> &Gallery {
        &self.gallery
    }

    /// Finds the face in the gallery's acquisition mode and projects it; `Ok(None)` = no face.
    fn probe(&mut self, image: &Plane<u8>) -> Result<Option<(FaceBox, usize)>> {
        let Some(face) = self
            .pipeline
            .normalise(image, self.gallery.acquisition().into())?
        else {
            return Ok(None);
        };
        let Some(model) = self.gallery.model() else {
            return Ok(Some((face.face, face.faces_found)));
        };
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

    /// Checks `claim` against the face in `image`.
    pub fn verify(&mut self, image: &Plane<u8>, claim: &StaffId) -> Result<VerifyOutcome> {
        let threshold = self.gallery.threshold();
        let mut out = VerifyOutcome {
            claim: claim.clone(),
            decision: VerifyDecision::Rejected,
            score: None,
            threshold,
            reason: None,
            face: None,
            faces_found: 0,
        };
        let Some((face, faces_found)) = self.probe(image)? else {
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

    /// Finds who is in `image`: the enrolled people at or above the threshold, best first.
    pub fn identify(&mut self, image: &Plane<u8>, top: NonZeroUsize) -> Result<IdentifyOutcome> {
        let threshold = self.gallery.threshold();
        let mut out = IdentifyOutcome {
            decision: IdentifyDecision::Unknown,
            candidates: Vec::new(),
            best: None,
            threshold,
            reason: None,
            face: None,
            faces_found: 0,
        };
        let Some((face, faces_found)) = self.probe(image)? else {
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
        out.best = ranked.first().map(|m| Candidate {
            staff_id: m.staff_id.clone(),
            name: name_of(&m.staff_id),
            score: m.score,
        });
        out.candidates = ranked
            .iter()
            .filter(|m| m.score >= threshold)
            .map(|m| Candidate {
                staff_id: m.staff_id.clone(),
                name: name_of(&m.staff_id),
                score: m.score,
            })
            .collect();
        if out.candidates.is_empty() {
            out.reason = Some(RejectReason::BelowThreshold);
        } else {
            out.decision = IdentifyDecision::Identified;
        }
        Ok(out)
    }
}
