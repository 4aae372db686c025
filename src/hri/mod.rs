//! The human-robot interaction loop: one camera frame in; who stands in front of the robot,
//! how close the obstacles are, the joystick force, and which frame was shown, out.
//!
//! Per frame ([`Hri::step`]):
//! 1. **One wavelet transform.** The wavelet edge map of the frame is computed once
//!    ([`crate::edges::wavelet_edges::wavelet_edges_into`]) and is what the obstacle step
//!    measures ([`ObstacleStep::from_edge_map_into`]): mask → exact distance transform →
//!    clearance, scan → force. When the source is the teleoperation link, the frame was
//!    already completed by the receiver's predictor (real, concealed or predicted: see
//!    [`FrameKind`]); the predictor keeps its own approximation pyramid of the frames it saw.
//! 2. **Who stands in front.** The face pipeline of the [`Checkpoint`] detects the largest
//!    face of the frame and scores it against the gallery
//!    ([`Checkpoint::identify_unrecorded`]); that per-frame answer is smoothed over the last
//!    frames by a majority vote ([`identity`]) so that one bad frame does not flip it; the
//!    smoothed decision is what the loop acts on and what it records in the audit log
//!    ([`Checkpoint::record_identify`]; with [`crate::AuditPolicy::ChangesOnly`] the log
//!    gets a line only when the smoothed answer changes).
//! 3. **The force**, smoothed over frames and rate-limited by a One-Euro filter
//!    ([`ForceFilter`]) whose time step is measured from the frames' times
//!    ([`FrameInfo::time`]), so frames skipped by a slow loop or lost on the link count.
//!
//! A **predicted** frame (nothing of it arrived) is shown but decides nothing: it neither
//! votes for a person nor is recorded in the audit log, and its obstacles are not measured;
//! the force holds the last measured one, then falls to zero while the link is lost
//! ([`link`]).
//!
//! The gallery must have been enrolled from whole frames: a cropped-mode gallery expects
//! face crops and would treat the whole camera frame as one.
//!
//! ```no_run
//! # fn main() -> wavegate::Result<()> {
//! use wavegate::hri::{FrameInfo, Hri, HriOptions};
//! use wavegate::robot::{Footprint, Point};
//! use wavegate::{AuditPolicy, Checkpoint, CheckpointOptions, Gallery, Key};
//!
//! let gallery = Gallery::open("staff", &Key::resolve(None)?)?;
//! let options = CheckpointOptions { audit_policy: AuditPolicy::ChangesOnly, ..Default::default() };
//! let checkpoint = Checkpoint::new(gallery, options)?;
//! let robot = Footprint::Circle { centre: Point::new(320.0, 440.0), radius: 30.0 };
//! let mut hri = Hri::new(checkpoint, &robot, 640, 480, &HriOptions::default())?;
//! let frame = wavegate::imageio::read_grey("frame000.png", &Default::default())?;
//! let out = hri.step(&frame, FrameInfo::recorded(0, 30.0))?;
//! println!("{:?} force {:.2}", out.person.map(|p| p.name), out.force.magnitude);
//! # Ok(()) }
//! ```

pub mod annotate;
pub mod identity;
pub mod link;

use std::num::NonZeroUsize;
use std::time::{Duration, Instant};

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
use link::{LinkGuard, LinkLossOptions, LinkState};

/// Every setting of the HRI loop.
#[derive(Clone, Debug, PartialEq)]
pub struct HriOptions {
    /// The obstacle step (its `mask.edges` are the one wavelet transform of each frame).
    pub obstacles: ObstacleStepOptions,
    /// The force's smoothing over frames.
    pub smoothing: SmoothingOptions,
    /// The identity's smoothing over frames.
    pub identity: IdentityOptions,
    /// What the force does while frames are predicted (see [`link`]).
    pub link_loss: LinkLossOptions,
    /// Nominal seconds between frames: the force filter's time step on the first frame, or
    /// when a frame's time does not advance on the last one. Default 1/30.
    pub frame_interval: f32,
    /// The floor map (image to floor homography and grid): with it the footprint is in
    /// floor metres and every distance, the scan and the force are measured on the floor.
    /// Default none: image pixels.
    pub floor: Option<crate::robot::FloorSpec>,
}

impl Default for HriOptions {
    fn default() -> Self {
        HriOptions {
            obstacles: ObstacleStepOptions::default(),
            smoothing: SmoothingOptions::default(),
            identity: IdentityOptions::default(),
            link_loss: LinkLossOptions::default(),
            frame_interval: 1.0 / 30.0,
            floor: None,
        }
    }
}

/// One frame as it reaches the loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameInfo {
    /// Frame number: names the frame in the output and in the audit log (`hri frame N`).
    pub index: u64,
    /// How the frame was made: real, concealed (lines filled in) or predicted.
    pub kind: FrameKind,
    /// When the frame was taken, from the start of the stream (the RTP timestamp on the
    /// link; index ÷ frame rate for recorded frames). The force filter's time step is the
    /// difference between two frames' times.
    pub time: Duration,
}

impl FrameInfo {
    /// Frame `index` of a recording at `fps` frames per second, every pixel real (a
    /// non-positive or non-finite rate counts as 30 fps; a time too long to represent is
    /// the longest `Duration`).
    pub fn recorded(index: u64, fps: f64) -> Self {
        let fps = if fps.is_finite() && fps > 0.0 {
            fps
        } else {
            30.0
        };
        FrameInfo {
            index,
            kind: FrameKind::Real,
            time: Duration::try_from_secs_f64(index as f64 / fps).unwrap_or(Duration::MAX),
        }
    }
}

/// The JSON name of a frame's kind: `real`, `concealed` or `predicted`.
fn kind_name<S: serde::Serializer>(kind: &FrameKind, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(match kind {
        FrameKind::Real => "real",
        FrameKind::Concealed { .. } => "concealed",
        FrameKind::Predicted => "predicted",
    })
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
    /// The frame's time from the start of the stream, seconds.
    pub time: f64,
    /// Real, concealed or predicted (the JSON holds the name).
    #[serde(serialize_with = "kind_name")]
    pub shown: FrameKind,
    /// Lines filled in by concealment (0 unless `shown` is `concealed`).
    pub concealed_lines: usize,
    /// `up` when the frame arrived, `predicting` while the force is held over predicted
    /// frames, `lost` while it falls to zero (see [`link`]).
    pub link: LinkState,
    /// Who stands in front by the smoothed answer; `null` for nobody.
    pub person: Option<Person>,
    /// This frame's own answer; `null` on a predicted frame (a made-up face decides
    /// nothing).
    pub frame_identity: Option<FrameIdentity>,
    /// Faces the detector found in the frame.
    pub faces_found: usize,
    /// The face used (the largest), if any.
    pub face: Option<FaceBox>,
    /// The smoothed, rate-limited force for the joystick.
    pub force: Force,
    /// This frame's force before smoothing: measured on a frame that arrived, else the held
    /// or decaying one (see `link`).
    pub raw_force: Force,
    /// Clearance between the robot and the nearest obstacle edge (of the last frame that
    /// arrived); `null` when none.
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
    /// `None`: no gallery, so nobody is identified and no face is searched for.
    checkpoint: Option<Checkpoint>,
    step: ObstacleStep,
    options: HriOptions,
    edge_ws: WaveletEdgeWorkspace,
    edges: EdgeMap,
    obstacle_ws: ObstacleWorkspace,
    reading: ObstacleReading,
    force: ForceFilter,
    identity: IdentitySmoother,
    link: LinkGuard,
    /// The time of the last frame stepped.
    last_time: Option<Duration>,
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
        Self::prepare(Some(checkpoint), footprint, width, height, options)
    }

    /// The loop without a gallery: obstacles and force only (no face is searched for and
    /// nobody is identified), for a robot whose operator needs no identification.
    pub fn without_gallery(
        footprint: &Footprint,
        width: usize,
        height: usize,
        options: &HriOptions,
    ) -> Result<Self> {
        Self::prepare(None, footprint, width, height, options)
    }

    fn prepare(
        checkpoint: Option<Checkpoint>,
        footprint: &Footprint,
        width: usize,
        height: usize,
        options: &HriOptions,
    ) -> Result<Self> {
        if !(options.frame_interval.is_finite() && options.frame_interval > 0.0) {
            return Err(Error::Parameter {
                name: "frame interval",
                value: options.frame_interval.to_string(),
                expected: "a positive time in seconds",
            });
        }
        let floor = match &options.floor {
            Some(spec) => Some(spec.map(width, height)?),
            None => None,
        };
        let step = ObstacleStep::new(footprint, width, height, floor, &options.obstacles)?;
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
            link: LinkGuard::new(options.link_loss)?,
            last_time: None,
            source: String::new(),
        })
    }

    /// The checkpoint (gallery, audit log path); `None` without a gallery.
    pub fn checkpoint(&self) -> Option<&Checkpoint> {
        self.checkpoint.as_ref()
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

    /// The distance field of the last frame that arrived, on the obstacle grid: the image's
    /// pixels, or the floor grid's cells with [`HriOptions::floor`]. Its `squared` distances
    /// are always there; its feature transform (`nearest`) only for a polygon footprint (a
    /// point or circle robot finds its nearest points without it).
    pub fn distance_field(&self) -> &crate::robot::DistanceField {
        self.obstacle_ws.field()
    }

    /// Back to rest: forgets the smoothed identity and force (after a pause in the stream).
    pub fn reset(&mut self) {
        self.force.reset();
        self.identity.reset();
        self.link.reset();
        self.last_time = None;
    }

    /// One frame: identity, obstacles and force (see the module).
    pub fn step(&mut self, frame: &Plane<u8>, info: FrameInfo) -> Result<HriFrame> {
        let started = Instant::now();
        let arrived = LinkGuard::arrived(info.kind, frame.height());
        if arrived {
            // One wavelet transform: its edges are the obstacles'.
            wavelet_edges_into(
                frame,
                &self.options.obstacles.mask.edges,
                &mut self.edge_ws,
                &mut self.edges,
            )?;
            self.step
                .from_edge_map_into(&self.edges, &mut self.obstacle_ws, &mut self.reading)?;
        }
        let measured = arrived.then_some(self.reading.force);
        let guarded = self
            .link
            .update(info.time, measured, self.reading.force.axes);
        let dt = self.time_step(info.time);
        let smoothed = self.force.update(guarded.force, dt)?;
        // While the link is lost the force felt falls with the held one, to exactly zero
        // (the filter's own release would take a second more).
        let force = Force::new(
            smoothed.fx * guarded.scale,
            smoothed.fy * guarded.scale,
            smoothed.axes,
        );

        let seen = if arrived && self.checkpoint.is_some() {
            self.identify(frame, info.index)?
        } else {
            Seen {
                own: None,
                faces_found: 0,
                face: None,
                person: self.person(),
            }
        };
        let report = &self.reading.report;
        Ok(HriFrame {
            schema_version: SCHEMA_VERSION,
            frame: info.index,
            time: info.time.as_secs_f64(),
            shown: info.kind,
            concealed_lines: match info.kind {
                FrameKind::Concealed { lines } => lines,
                _ => 0,
            },
            link: guarded.state,
            person: seen.person,
            frame_identity: seen.own,
            faces_found: seen.faces_found,
            face: seen.face,
            force,
            raw_force: guarded.force,
            clearance: report.clearance,
            units: report.units,
            nearest: report.nearest,
            ms: started.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// The force filter's time step to a frame at `time`: measured from the last frame's
    /// time, nominal on the first frame or when the time does not advance.
    fn time_step(&mut self, time: Duration) -> f32 {
        let measured = self
            .last_time
            .and_then(|last| time.checked_sub(last))
            .filter(|d| !d.is_zero());
        self.last_time = Some(time);
        measured.map_or(self.options.frame_interval, |d| d.as_secs_f32())
    }

    /// This frame's identification (its own answer and the checkpoint's outcome), its vote,
    /// and the smoothed person, recorded in the audit log.
    fn identify(&mut self, frame: &Plane<u8>, index: u64) -> Result<Seen> {
        use std::fmt::Write as _;
        self.source.clear();
        let _ = write!(self.source, "hri frame {index}");
        let probe = Probe::frame(frame, &self.source);
        let Some(checkpoint) = self.checkpoint.as_mut() else {
            return Err(Error::Internal("identify without a gallery".into()));
        };
        let raw = checkpoint.identify_unrecorded(&probe, NonZeroUsize::MIN)?;
        // Only a match that passes the threshold votes: the nearest enrolled person of a
        // stranger's face is not a sighting of them.
        let vote = raw.identified().map(|c| Vote {
            staff_id: c.staff_id.clone(),
            score: c.score,
        });
        self.identity.update(Observation { best: vote });
        let person = self.person();
        let acted_on = smoothed_outcome(&raw, person.as_ref());
        if let Some(checkpoint) = self.checkpoint.as_mut() {
            checkpoint.record_identify(&probe, &acted_on)?;
        }
        let own = FrameIdentity {
            decision: raw.decision,
            staff_id: raw.identified().map(|c| c.staff_id.clone()),
            score: raw.best.as_ref().map(|b| b.score),
            reason: raw.reason,
        };
        Ok(Seen {
            own: Some(own),
            faces_found: raw.faces_found,
            face: raw.face,
            person,
        })
    }

    /// Who stands in front by the smoothed answer over the window.
    fn person(&self) -> Option<Person> {
        let checkpoint = self.checkpoint.as_ref()?;
        self.identity.answer().map(|s| Person {
            name: checkpoint
                .gallery()
                .staff(&s.staff_id)
                .map_or_else(String::new, |r| r.name.clone()),
            staff_id: s.staff_id,
            score: s.score,
            decision: IdentifyDecision::Identified,
            votes: s.votes,
        })
    }
}

/// Who the loop saw in one frame: its own answer (`None` when not examined), its faces, and
/// the smoothed person after it.
struct Seen {
    own: Option<FrameIdentity>,
    faces_found: usize,
    face: Option<FaceBox>,
    person: Option<Person>,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gallery::{
        AuditLog, AuditPolicy, CheckpointOptions, EnrolOptions, Gallery, Key, PersonEnrolment,
        Prepared, enrol, prepare_image,
    };
    use crate::imageio::{Limits, read_grey};
    use std::path::{Path, PathBuf};

    const W: usize = 640;
    const H: usize = 480;
    const KEY: &[u8] = b"wavegate-demo-key-not-a-secret-0123456789";

    fn yale(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/faces/yale/{name}.png"))
    }

    /// A frame gallery of the two bundled Yale frames (yale02, yale05), audited to `audit`.
    fn checkpoint(dir: &Path, audit: &Path) -> Checkpoint {
        let key = Key::from_bytes(KEY).unwrap();
        let mut pipeline = crate::face::FacePipeline::new(Default::default()).unwrap();
        let people = [
            ("yale02", "subject02.normal"),
            ("yale05", "subject05.leftlight"),
        ]
        .into_iter()
        .map(|(id, file)| {
            let path = yale(file);
            let prepared = prepare_image(
                &mut pipeline,
                &path,
                AcquisitionMode::Frame,
                &Limits::default(),
            );
            let Ok(Prepared::Accepted(image)) = prepared else {
                panic!("no face in {}", path.display());
            };
            PersonEnrolment {
                id: StaffId::new(id).unwrap(),
                name: Some(id.to_string()),
                role: None,
                images: vec![image],
            }
        })
        .collect();
        let root = dir.join("staff");
        enrol(
            &root,
            &key,
            AcquisitionMode::Frame,
            people,
            &EnrolOptions::default(),
        )
        .unwrap();
        let options = CheckpointOptions {
            audit_log: AuditLog::File(audit.to_path_buf()),
            audit_policy: AuditPolicy::ChangesOnly,
            ..Default::default()
        };
        Checkpoint::new(Gallery::open(&root, &key).unwrap(), options).unwrap()
    }

    /// A dark scene, with yale02's frame pasted at (200, 0) when `face`, and a bright block
    /// 30 px right of the robot's edge (the robot: a circle at (80, 440), radius 20).
    fn scene(face: bool) -> Plane<u8> {
        let mut f = Plane::from_fn(W, H, |x, y| if y >= 380 && x >= 130 { 255 } else { 40 });
        if face {
            let yale02 = read_grey(yale("subject02.normal"), &Limits::default()).unwrap();
            for y in 0..yale02.height() {
                for x in 0..yale02.width() {
                    f.set(200 + x, y, yale02.get(x, y));
                }
            }
        }
        f
    }

    fn hri(dir: &Path, audit: &Path) -> Hri {
        let robot = Footprint::Circle {
            centre: Point::new(80.0, 440.0),
            radius: 20.0,
        };
        Hri::new(checkpoint(dir, audit), &robot, W, H, &HriOptions::default()).unwrap()
    }

    fn at(index: u64, kind: FrameKind) -> FrameInfo {
        FrameInfo {
            kind,
            ..FrameInfo::recorded(index, 30.0)
        }
    }

    #[test]
    fn a_person_is_named_on_the_third_matching_frame_and_gone_on_the_third_without() {
        let tmp = tempfile::tempdir().unwrap();
        let audit = tmp.path().join("audit.log");
        let mut hri = hri(tmp.path(), &audit);
        let (face, blank) = (scene(true), scene(false));
        let mut named = Vec::new();
        for k in 0..6 {
            let frame = if k < 3 { &face } else { &blank };
            let out = hri.step(frame, at(k, FrameKind::Real)).unwrap();
            let own = out.frame_identity.as_ref().unwrap();
            if k < 3 {
                assert_eq!(own.staff_id.as_ref().map(StaffId::as_str), Some("yale02"));
            } else {
                assert_eq!(
                    (own.staff_id.as_ref(), own.reason),
                    (None, Some(RejectReason::NoFace))
                );
            }
            named.push(out.person.map(|p| p.staff_id.to_string()));
        }
        let yale02 = Some("yale02".to_string());
        assert_eq!(
            named,
            [None, None, yale02.clone(), yale02.clone(), yale02, None]
        );
        // One audit line per change of the smoothed answer: nobody, yale02, nobody.
        let log = std::fs::read_to_string(&audit).unwrap();
        let decisions: Vec<_> = log
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["decision"].clone())
            .collect();
        assert_eq!(decisions, ["unknown", "identified", "unknown"]);
    }

    #[test]
    fn predicted_frames_decide_nothing_hold_the_force_then_let_it_fall_to_zero() {
        let tmp = tempfile::tempdir().unwrap();
        let audit = tmp.path().join("audit.log");
        let mut hri = hri(tmp.path(), &audit);
        let face = scene(true);
        let mut measured = Force::zero(crate::robot::Axes::Image);
        for k in 0..3 {
            let out = hri.step(&face, at(k, FrameKind::Real)).unwrap();
            assert_eq!(out.link, LinkState::Up);
            measured = out.raw_force;
        }
        assert!(measured.magnitude > 0.1, "the block pushes: {measured:?}");
        assert!(
            measured.fx < 0.0,
            "away from the block, to the left: {measured:?}"
        );
        let audit_lines = std::fs::read_to_string(&audit).unwrap().lines().count();
        // The predictor's made-up frame: an empty scene (no block, no face). It measures
        // nothing, votes for nobody, and the person stays.
        let made_up = Plane::filled(W, H, 40u8);
        let mut states = Vec::new();
        let mut last = f32::INFINITY;
        for k in 3..30 {
            let out = hri.step(&made_up, at(k, FrameKind::Predicted)).unwrap();
            assert!(out.frame_identity.is_none() && out.faces_found == 0);
            assert_eq!(
                out.person.as_ref().map(|p| p.staff_id.as_str()),
                Some("yale02")
            );
            if out.link == LinkState::Predicting {
                assert_eq!(
                    out.raw_force, measured,
                    "frame {k} holds the measured force"
                );
            } else {
                assert!(out.raw_force.magnitude <= last, "frame {k} falls");
            }
            last = out.raw_force.magnitude;
            if k == 3 + 8 {
                // The 9th predicted frame: the force felt is zero, before the receiver's
                // 10th and last prediction.
                assert_eq!(out.force.magnitude, 0.0, "frame {k}: {:?}", out.force);
            }
            states.push(out.link);
        }
        assert_eq!(&states[..3], [LinkState::Predicting; 3]);
        assert!(states[3..].iter().all(|s| *s == LinkState::Lost));
        assert_eq!(
            last, 0.0,
            "no force once the link is lost for the decay time"
        );
        let now = std::fs::read_to_string(&audit).unwrap().lines().count();
        assert_eq!(now, audit_lines, "a predicted frame writes no audit line");
    }

    #[test]
    fn a_frame_mostly_filled_in_decides_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let audit = tmp.path().join("audit.log");
        let mut hri = hri(tmp.path(), &audit);
        let face = scene(true);
        hri.step(&face, at(0, FrameKind::Real)).unwrap();
        let few = FrameKind::Concealed { lines: H / 4 };
        let out = hri.step(&face, at(1, few)).unwrap();
        assert_eq!(out.link, LinkState::Up, "a quarter filled in: measured");
        let most = FrameKind::Concealed { lines: H * 3 / 4 };
        let out = hri.step(&face, at(2, most)).unwrap();
        assert_eq!(
            out.link,
            LinkState::Predicting,
            "three quarters filled in: held"
        );
        assert!(out.frame_identity.is_none());
        assert_eq!(
            out.shown, most,
            "the output still says how the frame was made"
        );
    }

    #[test]
    fn the_force_filter_steps_by_the_frames_times() {
        let tmp = tempfile::tempdir().unwrap();
        let audit = tmp.path().join("audit.log");
        let block = scene(false);
        let empty = Plane::filled(W, H, 40u8);
        // The block is gone on the second frame: one loop sees that 1/30 s after the first
        // frame, the other 10 frames later (the frames between were skipped). The release is
        // smoothed over time, so the longer step lets the force fall further.
        let mut after = Vec::new();
        for gap in [1, 10] {
            let mut hri = hri(tmp.path().join(gap.to_string()).as_path(), &audit);
            let first = hri.step(&block, at(0, FrameKind::Real)).unwrap();
            assert!(first.force.magnitude > 0.1, "{first:?}");
            let out = hri.step(&empty, at(gap, FrameKind::Real)).unwrap();
            assert_eq!(out.raw_force.magnitude, 0.0);
            after.push(out.force.magnitude);
        }
        assert!(
            after[1] < after[0],
            "filtered force after 1 and 10 periods: {after:?}"
        );
    }
}
