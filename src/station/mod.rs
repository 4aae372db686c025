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

use serde::Serialize;

use crate::hri::HriFrame;
use crate::robot::{Point, PolarScan};
use crate::teleop::PacketCounts;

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
