//! The operator's station: the operator's side of the teleoperation link, between the
//! receiver and the screen (the paper's "between communication and screen modules in
//! client's application").
//!
//! Two halves, each fed inputs and the time, with no socket inside (the command line wires
//! the sockets, the HTTP/WebSocket server and the recorder):
//! * [`Station`] — per shown frame: the HRI step (edges → obstacles → force; faces →
//!   identity when a gallery is given), the overlays the page draws, the link's counters;
//!   yields a [`StationFrame`] (the page's `state` message) and the frame's layers.
//! * [`CommandGate`] — the operator's commands: the dead-man rule, the watchdogs on the page
//!   and the link, and shared control ([`assist`]); yields the datagrams for the robot.
//!
//! They run on two threads in `wavegate station`, so that a frame step of 15 ms never
//! delays an operator's command.

pub mod assist;
pub mod command;
mod gate;
mod watchdog;
pub mod wire;

pub use assist::{Assisted, shared_control};
pub use gate::{CommandGate, GateCounts, GateOptions, RefusedInputs, StopCounts};
pub use watchdog::{
    CommandRefusal, MAX_COMMAND_BYTES, RefusalCounts, RobotWatchdog, WatchdogCounts,
};

use std::time::Duration;

use serde::Serialize;

use crate::error::Result;
use crate::hri::link::LinkGuard;
use crate::hri::{FrameInfo, Hri, HriFrame};
use crate::matcher::StaffId;
use crate::plane::Plane;
use crate::robot::{Footprint, NO_DISTANCE, Point, PolarScan};
use crate::teleop::{FrameKind, PacketCounts};
use wire::PersonEvent;

/// Frames shown so far, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct FrameCounts {
    /// Every frame stepped.
    pub shown: u64,
    /// Frames that arrived whole.
    pub real: u64,
    /// Frames with lines filled in by concealment.
    pub concealed: u64,
    /// Frames made up by the predictor (nothing of them arrived).
    pub predicted: u64,
    /// Frames the receiver showed that the station had no time for (it takes the newest).
    pub skipped: u64,
}

/// What the page draws over the frame, in image pixels (x right, y down).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Overlay {
    /// The robot's footprint outline (a circle as a polygon).
    pub footprint: Vec<Point>,
    /// The footprint's centre.
    pub centre: Point,
    /// The nearest obstacle point, when there is one.
    pub nearest: Option<Point>,
    /// The polar scan's rays: per sector with a return, its end point (sectors with no
    /// return are left out).
    pub rays: Vec<Point>,
    /// The force arrow's tip: the centre plus the force at full scale drawn a quarter of
    /// the frame's smaller side long.
    pub force_tip: Point,
}

/// One frame of the station: the page's `state` message (JSON), and what the recording
/// stores beside the frame.
#[derive(Clone, Debug, Serialize)]
pub struct StationFrame {
    /// Always `state` (the message's type on the WebSocket).
    #[serde(rename = "type")]
    pub message: &'static str,
    /// The HRI step's result: frame, shown, link, person, force, clearance, ...
    #[serde(flatten)]
    pub hri: HriFrame,
    /// The link's packet counters so far.
    pub packets: PacketCounts,
    /// The frames so far, by kind.
    pub frames: FrameCounts,
    /// Whether the receiver had the frame ready by its deadline.
    pub on_time: bool,
    /// Time from the frame's last packet to the receiver showing it, ms (`null` for a
    /// predicted frame).
    pub added_latency_ms: Option<f64>,
    /// When the frame's last packet arrived, ms since the Unix epoch (`null` for a predicted
    /// frame): the page's paint latency is measured from it.
    pub arrived_unix_ms: Option<f64>,
    /// The polar scan of the last frame that arrived (in the force's axes and units).
    pub scan: PolarScan,
    /// What the page draws, in image pixels.
    pub overlay: Overlay,
}

/// One frame as it reaches the station from the receiver.
#[derive(Clone, Copy, Debug)]
pub struct StationInput<'a> {
    /// The picture shown (real, concealed or predicted).
    pub frame: &'a Plane<u8>,
    /// Its number, kind and stream time.
    pub info: FrameInfo,
    /// The link's counters after it.
    pub packets: PacketCounts,
    /// Whether it was ready by its deadline.
    pub on_time: bool,
    /// Frames the receiver showed since the last one that the station had no time for.
    pub missed: u64,
    /// From its last packet to ready (`None` for a predicted frame).
    pub latency: Option<Duration>,
    /// When its last packet came, ms since the Unix epoch (`None` for a predicted frame).
    pub arrived_unix_ms: Option<f64>,
}

/// What one frame gave: the page's state and, when the smoothed person changed, the event.
#[derive(Clone, Debug)]
pub struct StationStep {
    /// The `state` message.
    pub state: StationFrame,
    /// The change of person at this frame, if any.
    pub event: Option<PersonEvent>,
}

/// The station's frame half (see the module): the HRI loop plus what the page draws.
#[derive(Debug)]
pub struct Station {
    hri: Hri,
    counts: FrameCounts,
    /// The distance layer of the last frame that arrived (see [`wire`]).
    distance: Plane<u8>,
    /// Whether the last frame arrived (its layers are current); a predicted frame has none.
    layers_current: bool,
    events: Vec<PersonEvent>,
    /// The smoothed person of the last frame.
    person: Option<StaffId>,
    footprint: Vec<Point>,
}

/// The most person events kept for pages that connect late (the audit log keeps all).
pub const MAX_EVENTS: usize = 1000;

impl Station {
    /// A station around a prepared HRI loop.
    pub fn new(hri: Hri) -> Self {
        let footprint = outline(hri.obstacle_step().robot().footprint_cells());
        Station {
            hri,
            counts: FrameCounts::default(),
            distance: Plane::new(0, 0),
            layers_current: false,
            events: Vec::new(),
            person: None,
            footprint,
        }
    }

    /// The HRI loop (gallery, obstacle step, the last frame's edges).
    pub fn hri(&self) -> &Hri {
        &self.hri
    }

    /// The session's person events so far (the last [`MAX_EVENTS`]).
    pub fn events(&self) -> &[PersonEvent] {
        &self.events
    }

    /// The frames so far, by kind.
    pub fn counts(&self) -> FrameCounts {
        self.counts
    }

    /// The force's influence distance `d0` (the distance layer's full scale).
    pub fn d0(&self) -> f32 {
        self.hri.obstacle_step().options().force.influence
    }

    /// The force's full scale (the gauge's and shared control's 1).
    pub fn max_force(&self) -> f32 {
        self.hri.obstacle_step().options().force.max
    }

    /// The last frame's layers for the page: its obstacle edges and quantised distances,
    /// or `None` when the frame was predicted (a made-up frame has no obstacles to show).
    pub fn layers(&self) -> Option<(&Plane<u8>, &Plane<u8>)> {
        self.layers_current
            .then(|| (self.hri.obstacle_mask(), &self.distance))
    }

    /// One frame: the HRI step, the counters, the overlay and the person event.
    pub fn step(&mut self, input: StationInput<'_>) -> Result<StationStep> {
        let hri = self.hri.step(input.frame, input.info)?;
        self.counts.shown += 1;
        self.counts.skipped += input.missed;
        match input.info.kind {
            FrameKind::Real => self.counts.real += 1,
            FrameKind::Concealed { .. } => self.counts.concealed += 1,
            FrameKind::Predicted => self.counts.predicted += 1,
        }
        // A frame the HRI loop measured (it arrived) has current layers.
        self.layers_current = LinkGuard::arrived(input.info.kind, input.frame.height());
        if self.layers_current {
            self.quantise_distances();
        }
        let event = self.person_event(&hri);
        if let Some(e) = &event {
            if self.events.len() == MAX_EVENTS {
                self.events.remove(0);
            }
            self.events.push(e.clone());
        }
        let overlay = self.overlay(&hri);
        let state = StationFrame {
            message: "state",
            packets: input.packets,
            frames: self.counts,
            on_time: input.on_time,
            added_latency_ms: input.latency.map(|d| d.as_secs_f64() * 1e3),
            arrived_unix_ms: input.arrived_unix_ms,
            scan: self.hri.reading().report.scan.clone(),
            overlay,
            hri,
        };
        Ok(StationStep { state, event })
    }

    /// `min(255, round(255 · d / d0))` per pixel (255 where no obstacle is).
    fn quantise_distances(&mut self) {
        let field = self.hri.distance_field();
        let (w, h) = field.squared.dims();
        if self.distance.dims() != (w, h) {
            self.distance = Plane::new(w, h);
        }
        let d0 = self.d0();
        let scale = if d0 > 0.0 { 255.0 / d0 } else { 0.0 };
        for (q, &s) in self
            .distance
            .data_mut()
            .iter_mut()
            .zip(field.squared.data())
        {
            *q = if s == NO_DISTANCE {
                255
            } else {
                ((s as f32).sqrt() * scale).round().min(255.0) as u8
            };
        }
    }

    /// A change of the smoothed person at this frame.
    fn person_event(&mut self, hri: &HriFrame) -> Option<PersonEvent> {
        let now = hri.person.as_ref().map(|p| p.staff_id.clone());
        if now == self.person {
            return None;
        }
        self.person = now;
        Some(match &hri.person {
            Some(p) => PersonEvent {
                frame: hri.frame,
                time: hri.time,
                what: "identified".into(),
                staff_id: Some(p.staff_id.to_string()),
                name: Some(p.name.clone()),
                score: Some(p.score),
            },
            None => PersonEvent {
                frame: hri.frame,
                time: hri.time,
                what: "nobody".into(),
                staff_id: None,
                name: None,
                score: None,
            },
        })
    }

    /// What the page draws, in image pixels (the obstacle grid is the image's).
    fn overlay(&self, hri: &HriFrame) -> Overlay {
        let robot = self.hri.obstacle_step().robot();
        let basis = robot.axes();
        let centre = robot.centre_cells();
        let scan = &self.hri.reading().report.scan;
        let rays = scan
            .ranges
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_finite())
            .map(|(k, &r)| {
                let bearing = scan.angle_min + k as f32 * scan.angle_increment;
                let (dx, dy) = basis.to_grid(bearing.cos(), bearing.sin());
                Point::new(centre.x + r * dx, centre.y + r * dy)
            })
            .collect();
        let (w, h) = self.hri.obstacle_mask().dims();
        let length = 0.25 * w.min(h) as f32;
        let max = self.max_force();
        let (fx, fy) = basis.to_grid(hri.force.fx, hri.force.fy);
        let scale = if max > 0.0 { length / max } else { 0.0 };
        Overlay {
            footprint: self.footprint.clone(),
            centre,
            nearest: hri.nearest,
            rays,
            force_tip: Point::new(centre.x + fx * scale, centre.y + fy * scale),
        }
    }
}

/// The footprint's outline as a polygon (a circle in 32 segments, a point as itself).
fn outline(footprint: &Footprint) -> Vec<Point> {
    match footprint {
        Footprint::Point(p) => vec![*p],
        Footprint::Circle { centre, radius } => (0..32)
            .map(|k| {
                let a = k as f32 * std::f32::consts::TAU / 32.0;
                Point::new(centre.x + radius * a.cos(), centre.y + radius * a.sin())
            })
            .collect(),
        Footprint::Polygon(v) => v.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hri::HriOptions;
    use crate::robot::Heading;

    const W: usize = 160;
    const H: usize = 120;

    /// A bright vertical bar at x = 110 on a dark floor: one obstacle to the robot's right.
    fn bar() -> Plane<u8> {
        Plane::from_fn(W, H, |x, _| if (108..112).contains(&x) { 230 } else { 20 })
    }

    fn station() -> Station {
        let robot = Footprint::Circle {
            centre: Point::new(60.0, 60.0),
            radius: 10.0,
        };
        let mut options = HriOptions::default();
        // Forward is up the image (90° counter-clockwise from +x).
        options.obstacles.robot.heading = Some(Heading::from_degrees(90.0).unwrap());
        Station::new(Hri::without_gallery(&robot, W, H, &options).unwrap())
    }

    fn input(frame: &Plane<u8>, index: u64, kind: FrameKind) -> StationInput<'_> {
        StationInput {
            frame,
            info: FrameInfo {
                index,
                kind,
                time: Duration::from_millis(33 * index),
            },
            packets: PacketCounts::default(),
            on_time: true,
            missed: 0,
            latency: Some(Duration::from_millis(2)),
            arrived_unix_ms: Some(1.0e12),
        }
    }

    #[test]
    fn a_frame_that_arrived_has_layers_rays_and_a_force_away_from_the_obstacle() {
        let mut s = station();
        let frame = bar();
        let step = s.step(input(&frame, 0, FrameKind::Real)).unwrap();
        let (edges, distance) = s.layers().expect("a real frame has layers");
        assert_eq!(edges.dims(), (W, H));
        assert!(
            edges.data().iter().any(|&e| e != 0),
            "the bar's edges are obstacles"
        );
        // Distances grow away from the bar: 0 on an edge, larger at the robot, 255 at d0.
        let at_robot = distance.get(60, 60);
        assert!(at_robot > 0 && at_robot < 255, "robot at {at_robot}");
        assert_eq!(
            distance.data().iter().filter(|&&d| d == 0).count(),
            edges.data().iter().filter(|&&e| e != 0).count()
        );
        let o = &step.state.overlay;
        assert!(!o.rays.is_empty());
        // Every ray ends on the bar's side of the robot, in the picture.
        assert!(o.rays.iter().all(|p| p.x > 60.0), "{:?}", o.rays);
        let nearest = o.nearest.expect("an obstacle");
        assert!(nearest.x > 100.0 && nearest.x < 115.0);
        // The force pushes left in the picture (away from the bar).
        assert!(o.force_tip.x < o.centre.x, "{:?}", o.force_tip);
        assert_eq!(o.footprint.len(), 32);
        assert_eq!(step.state.frames.real, 1);
        assert_eq!(step.state.message, "state");
        assert!(step.event.is_none(), "nobody, and nobody before");
        let json = serde_json::to_value(&step.state).unwrap();
        assert_eq!(json["type"], "state");
        assert_eq!(json["shown"], "real");
        assert!(json["overlay"]["rays"].is_array());
    }

    #[test]
    fn a_predicted_frame_has_no_layers_to_show() {
        let mut s = station();
        let frame = bar();
        s.step(input(&frame, 0, FrameKind::Real)).unwrap();
        let mut predicted = input(&frame, 1, FrameKind::Predicted);
        predicted.latency = None;
        predicted.arrived_unix_ms = None;
        predicted.missed = 2;
        let step = s.step(predicted).unwrap();
        assert!(s.layers().is_none());
        assert_eq!(step.state.frames.predicted, 1);
        assert_eq!(step.state.frames.skipped, 2);
        assert_eq!(step.state.added_latency_ms, None);
        assert!(step.state.hri.frame_identity.is_none());
    }
}
