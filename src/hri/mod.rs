//! The human-robot interaction loop: one camera frame in; who stands in front of the robot,
//! how close the obstacles are, the joystick force, and which frame was shown, out.
//!
//! Per frame ([`Hri::step`]):
//! 1. **One wavelet transform.** The wavelet edge map of the frame is computed once
//!    ([`crate::edges::wavelet_edges::wavelet_edges_into`]) and is what the obstacle step
//!    measures ([`ObstacleStep::from_edge_map_into`]): mask → exact distance transform →
//!    clearance, scan → force. When the source is the teleoperation link, the frame was
//!    already completed by the receiver's predictor (real, concealed or predicted: see
//!    [`Shown`]); the predictor keeps its own approximation pyramid of the frames it saw.
//! 2. **Who stands in front.** The face pipeline of the [`Checkpoint`] detects the largest
//!    face of the frame and scores it against the gallery
//!    ([`Checkpoint::identify_unrecorded`]); that per-frame answer is smoothed over the last
//!    frames by a majority vote ([`identity`]) so that one bad frame does not flip it; the
//!    smoothed decision is what the loop acts on and what it records in the audit log
//!    ([`Checkpoint::record_identify`]; with [`crate::AuditPolicy::ChangesOnly`] the log
//!    gets a line only when the smoothed answer changes).
//! 3. **The force**, smoothed over frames and rate-limited by a One-Euro filter
//!    ([`ForceFilter`]).
//!
//! The gallery must have been enrolled from whole frames: a cropped-mode gallery expects
//! face crops and would treat the whole camera frame as one.
//!
//! ```no_run
//! # fn main() -> wavegate::Result<()> {
//! use wavegate::hri::{Hri, HriOptions, Shown};
//! use wavegate::robot::{Footprint, Point};
//! use wavegate::{AuditPolicy, Checkpoint, CheckpointOptions, Gallery, Key};
//!
//! let gallery = Gallery::open("staff", &Key::resolve(None)?)?;
//! let options = CheckpointOptions { audit_policy: AuditPolicy::ChangesOnly, ..Default::default() };
//! let checkpoint = Checkpoint::new(gallery, options)?;
//! let robot = Footprint::Circle { centre: Point::new(320.0, 440.0), radius: 30.0 };
//! let mut hri = Hri::new(checkpoint, &robot, 640, 480, &HriOptions::default())?;
//! let frame = wavegate::imageio::read_grey("frame000.png", &Default::default())?;
//! let out = hri.step(&frame, 0, Shown::Real)?;
//! println!("{:?} force {:.2}", out.person.map(|p| p.name), out.force.magnitude);
//! # Ok(()) }
//! ```

pub mod annotate;
pub mod identity;

use std::num::NonZeroUsize;
use std::time::Instant;

use serde::Serialize;

use crate::SCHEMA_VERSION;
use crate::edges::EdgeMap;
use crate::edges::wavelet_edges::{WaveletEdgeWorkspace, wavelet_edges_into};
use crate::error::{Error, Result};
use crate::face::FaceBox;
use crate::gallery::{
    AcquisitionMode, Candidate, Checkpoint, IdentifyDecision, IdentifyOutcome, Probe, RejectReason,
};
use crate::matcher::StaffId;
use crate::plane::Plane;
use crate::robot::Force;
use crate::robot::Units;
use crate::robot::{Footprint, Point};
use crate::robot::{ForceFilter, SmoothingOptions};
use crate::robot::{ObstacleReading, ObstacleStep, ObstacleStepOptions, ObstacleWorkspace};
use crate::teleop::FrameKind;
use identity::{IdentityOptions, IdentitySmoother, Observation, Vote};

/// Every setting of the HRI loop.
#[derive(Clone, Debug, PartialEq)]
pub struct HriOptions {
    /// The obstacle step (its `mask.edges` are the one wavelet transform of each frame).
    pub obstacles: ObstacleStepOptions,
    /// The force's smoothing over frames.
    pub smoothing: SmoothingOptions,
    /// The identity's smoothing over frames.
    pub identity: IdentityOptions,
    /// Seconds between frames (the force filter's time step). Default 1/30.
    pub frame_interval: f32,
}

impl Default for HriOptions {
    fn default() -> Self {
        HriOptions {
            obstacles: ObstacleStepOptions::default(),
            smoothing: SmoothingOptions::default(),
            identity: IdentityOptions::default(),
            frame_interval: 1.0 / 30.0,
        }
    }
}

/// Which frame the operator was shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Shown {
    /// The frame as the camera took it (every pixel arrived).
    Real,
    /// Some lines were lost or late on the link and were filled in.
    Concealed,
    /// Nothing of the frame arrived: the whole frame is a prediction.
    Predicted,
}

impl Shown {
    /// The kind and the number of concealed lines of a frame shown by the teleop receiver.
    pub fn from_kind(kind: FrameKind) -> (Shown, usize) {
        match kind {
            FrameKind::Real => (Shown::Real, 0),
            FrameKind::Concealed { lines } => (Shown::Concealed, lines),
            FrameKind::Predicted => (Shown::Predicted, 0),
        }
    }
}

/// Who stands in front of the robot, by the smoothed answer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Person {
    /// The enrolled id.
    pub staff_id: StaffId,
    /// The enrolled name.
    pub name: String,
    /// Mean score of the frames in the window that voted for them.
    pub score: f32,
    /// Always `identified` (nobody is `null`); the field mirrors the checkpoint's outcome.
    pub decision: IdentifyDecision,
    /// Frames in the window that voted for them.
    pub votes: usize,
}

/// What the checkpoint said about this frame alone (before smoothing).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameIdentity {
    /// Identified or unknown.
    pub decision: IdentifyDecision,
    /// The best match at or above the threshold, if any.
    pub staff_id: Option<StaffId>,
    /// The best match's score (even below the threshold); `None` without a face.
    pub score: Option<f32>,
    /// Why nobody was identified.
    pub reason: Option<RejectReason>,
}

/// The result of one frame of the HRI loop (one JSON line of `wavegate hri`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HriFrame {
    /// Pins the JSON field names (see [`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The frame's index in the sequence or on the link.
    pub frame: u64,
    /// Real, concealed or predicted.
    pub shown: Shown,
    /// Lines filled in by concealment (0 unless `shown` is `concealed`).
    pub concealed_lines: usize,
    /// Who stands in front by the smoothed answer; `null` for nobody.
    pub person: Option<Person>,
    /// This frame's own answer.
    pub frame_identity: FrameIdentity,
    /// Faces the detector found in the frame.
    pub faces_found: usize,
    /// The face used (the largest), if any.
    pub face: Option<FaceBox>,
    /// The smoothed, rate-limited force for the joystick.
    pub force: Force,
    /// This frame's force before smoothing.
    pub raw_force: Force,
    /// Clearance between the robot and the nearest obstacle edge; `null` when none.
    pub clearance: Option<f32>,
    /// The distances' units.
    pub units: Units,
    /// The nearest obstacle edge point, in the distances' units; `null` when none.
    pub nearest: Option<Point>,
    /// Wall time of the step, milliseconds.
    pub ms: f64,
}

/// The HRI loop's state: the checkpoint, the prepared obstacle step, the smoothers and every
/// per-frame buffer (a frame allocates little once warmed up).
#[derive(Debug)]
pub struct Hri {
    checkpoint: Checkpoint,
    step: ObstacleStep,
    options: HriOptions,
    edge_ws: WaveletEdgeWorkspace,
    edges: EdgeMap,
    obstacle_ws: ObstacleWorkspace,
    reading: ObstacleReading,
    force: ForceFilter,
    identity: IdentitySmoother,
    source: String,
}

impl Hri {
    /// Prepares the loop for `width × height` frames and a robot `footprint` (image pixels).
    /// Fails on bad settings, a footprint outside the image, or a gallery enrolled from face
    /// crops (it needs whole frames).
    pub fn new(
        checkpoint: Checkpoint,
        footprint: &Footprint,
        width: usize,
        height: usize,
        options: &HriOptions,
    ) -> Result<Self> {
        if checkpoint.gallery().acquisition() != AcquisitionMode::Frame {
            return Err(Error::Mode {
                path: checkpoint.gallery().root().to_path_buf(),
                gallery: checkpoint.gallery().acquisition().to_string(),
                images: AcquisitionMode::Frame.to_string(),
            });
        }
        if !(options.frame_interval.is_finite() && options.frame_interval > 0.0) {
            return Err(Error::Parameter {
                name: "frame interval",
                value: options.frame_interval.to_string(),
                expected: "a positive time in seconds",
            });
        }
        let step = ObstacleStep::new(footprint, width, height, None, &options.obstacles)?;
        Ok(Hri {
            checkpoint,
            step,
            options: options.clone(),
            edge_ws: WaveletEdgeWorkspace::new(),
            edges: EdgeMap::new(0, 0),
            obstacle_ws: ObstacleWorkspace::new(),
            reading: ObstacleReading::new(),
            force: ForceFilter::new(&options.smoothing)?,
            identity: IdentitySmoother::new(options.identity)?,
            source: String::new(),
        })
    }

    /// The checkpoint (gallery, audit log path).
    pub fn checkpoint(&self) -> &Checkpoint {
        &self.checkpoint
    }

    /// The prepared obstacle step (robot, footprint, force law).
    pub fn obstacle_step(&self) -> &ObstacleStep {
        &self.step
    }

    /// The wavelet edge map of the last frame.
    pub fn edges(&self) -> &EdgeMap {
        &self.edges
    }

    /// The obstacle reading of the last frame (report, raw force, mask counts).
    pub fn reading(&self) -> &ObstacleReading {
        &self.reading
    }

    /// The obstacle mask of the last frame (0/255).
    pub fn obstacle_mask(&self) -> &Plane<u8> {
        self.obstacle_ws.image_mask()
    }

    /// Back to rest: forgets the smoothed identity and force (after a pause in the stream).
    pub fn reset(&mut self) {
        self.force.reset();
        self.identity.reset();
    }

    /// One frame: identity, obstacles and force (see the module). `index` names the frame in
    /// the audit log (`hri frame N`); `shown` says how the frame was made.
    pub fn step(&mut self, frame: &Plane<u8>, index: u64, shown: Shown) -> Result<HriFrame> {
        self.step_concealed(frame, index, shown, 0)
    }

    /// [`Hri::step`] for a frame of the teleop link, with its number of concealed lines.
    pub fn step_concealed(
        &mut self,
        frame: &Plane<u8>,
        index: u64,
        shown: Shown,
        concealed_lines: usize,
    ) -> Result<HriFrame> {
        let started = Instant::now();
        // One wavelet transform: its edges are the obstacles'.
        wavelet_edges_into(
            frame,
            &self.options.obstacles.mask.edges,
            &mut self.edge_ws,
            &mut self.edges,
        )?;
        self.step
            .from_edge_map_into(&self.edges, &mut self.obstacle_ws, &mut self.reading)?;
        let force = self
            .force
            .update(self.reading.force, self.options.frame_interval)?;

        // Who stands in front: this frame's answer, then the smoothed one, recorded.
        use std::fmt::Write as _;
        self.source.clear();
        let _ = write!(self.source, "hri frame {index}");
        let probe = Probe::frame(frame, &self.source);
        let top = NonZeroUsize::MIN;
        let raw = self.checkpoint.identify_unrecorded(&probe, top)?;
        let vote = raw.candidates.first().map(|c| Vote {
            staff_id: c.staff_id.clone(),
            score: c.score,
        });
        let smoothed = self.identity.update(Observation { best: vote });
        let person = smoothed.map(|s| Person {
            name: self
                .checkpoint
                .gallery()
                .staff(&s.staff_id)
                .map_or_else(String::new, |r| r.name.clone()),
            staff_id: s.staff_id,
            score: s.score,
            decision: IdentifyDecision::Identified,
            votes: s.votes,
        });
        let acted_on = smoothed_outcome(&raw, person.as_ref());
        self.checkpoint.record_identify(&probe, &acted_on)?;

        let report = &self.reading.report;
        Ok(HriFrame {
            schema_version: SCHEMA_VERSION,
            frame: index,
            shown,
            concealed_lines,
            person,
            frame_identity: FrameIdentity {
                decision: raw.decision,
                staff_id: raw.candidates.first().map(|c| c.staff_id.clone()),
                score: raw.best.as_ref().map(|b| b.score),
                reason: raw.reason,
            },
            faces_found: raw.faces_found,
            face: raw.face,
            force,
            raw_force: self.reading.force,
            clearance: report.clearance,
            units: report.units,
            nearest: report.nearest,
            ms: started.elapsed().as_secs_f64() * 1e3,
        })
    }
}

/// The decision the loop acts on, as an outcome to record: the smoothed person (or nobody),
/// with this frame's face, hash and threshold.
fn smoothed_outcome(raw: &IdentifyOutcome, person: Option<&Person>) -> IdentifyOutcome {
    let candidate = person.map(|p| Candidate {
        staff_id: p.staff_id.clone(),
        name: p.name.clone(),
        score: p.score,
        passes: p.score >= raw.threshold,
    });
    IdentifyOutcome {
        decision: if candidate.is_some() {
            IdentifyDecision::Identified
        } else {
            IdentifyDecision::Unknown
        },
        candidates: candidate.iter().cloned().collect(),
        best: candidate.or_else(|| raw.best.clone()),
        // Nobody yet while this frame matched: no reason of the frame's own applies.
        reason: if person.is_some() { None } else { raw.reason },
        ..raw.clone()
    }
}
