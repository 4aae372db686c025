//! The recording's channels: their topics and JSON Schemas, and the JSON of each message
//! (shared by the MCAP file and the Foxglove server, so the two carry the same bytes).

use std::collections::BTreeMap;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::Result;
use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use serde::Serialize;
use serde_json::{Value, json};

use wavegate::plane::Plane;
use wavegate::robot::{Axes, Force, Point, PolarScan, Units};
use wavegate::station::StationFrame;
use wavegate::station::command::{CommandDatagram, OperatorInput};
use wavegate::station::wire::{Hello, PersonEvent};
use wavegate::teleop::FrameKind;

/// One channel of the recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    /// `/wavegate/image`: the shown frame (`foxglove.RawImage`, mono8).
    Image,
    /// `/wavegate/scan`: the polar scan (`foxglove.LaserScan`).
    Scan,
    /// `/wavegate/force`: the force and clearance.
    Force,
    /// `/wavegate/person`: who stands in front.
    Person,
    /// `/wavegate/link`: the link's state and counters.
    Link,
    /// `/wavegate/state`: the page's whole state message.
    State,
    /// `/wavegate/command`: a datagram sent to the robot.
    Command,
    /// `/wavegate/input`: an operator input from the page.
    Input,
    /// `/wavegate/event`: a change of the smoothed person.
    Event,
}

impl Topic {
    /// Every channel, in the order they are declared in the file.
    pub const ALL: [Topic; 9] = [
        Topic::Image,
        Topic::Scan,
        Topic::Force,
        Topic::Person,
        Topic::Link,
        Topic::State,
        Topic::Command,
        Topic::Input,
        Topic::Event,
    ];

    /// The channel's topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Image => "/wavegate/image",
            Topic::Scan => "/wavegate/scan",
            Topic::Force => "/wavegate/force",
            Topic::Person => "/wavegate/person",
            Topic::Link => "/wavegate/link",
            Topic::State => "/wavegate/state",
            Topic::Command => "/wavegate/command",
            Topic::Input => "/wavegate/input",
            Topic::Event => "/wavegate/event",
        }
    }

    /// The name of the channel's schema (Foxglove's where one fits).
    pub fn schema_name(self) -> &'static str {
        match self {
            Topic::Image => "foxglove.RawImage",
            Topic::Scan => "foxglove.LaserScan",
            Topic::Force => "wavegate.Force",
            Topic::Person => "wavegate.Person",
            Topic::Link => "wavegate.Link",
            Topic::State => "wavegate.StationFrame",
            Topic::Command => "wavegate.CommandDatagram",
            Topic::Input => "wavegate.OperatorInput",
            Topic::Event => "wavegate.PersonEvent",
        }
    }

    /// The topic named `name`, if it is one of ours.
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }

    pub(crate) fn index(self) -> usize {
        self as usize
    }

    /// The channel's JSON Schema (draft 2020-12, as Foxglove reads them).
    pub(crate) fn schema(self) -> Value {
        let time = json!({
            "type": "object", "title": "time",
            "description": "Log time: the station's wall clock",
            "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
            }
        });
        let number = json!({"type": "number"});
        let maybe_number = json!({"type": ["number", "null"]});
        let integer = json!({"type": "integer", "minimum": 0});
        let string = json!({"type": "string"});
        let force = json!({
            "type": "object",
            "properties": {"fx": number, "fy": number, "magnitude": number, "axes": string}
        });
        let counts = |names: &[&str]| {
            let properties: serde_json::Map<String, Value> = names
                .iter()
                .map(|n| ((*n).to_string(), integer.clone()))
                .collect();
            json!({"type": "object", "properties": properties})
        };
        let (description, properties) = match self {
            Topic::Image => (
                "The shown frame (mono8: one byte a pixel, row-major)",
                json!({
                    "timestamp": time,
                    "frame_id": {"type": "string", "description": "camera"},
                    "width": integer, "height": integer,
                    "encoding": {"type": "string", "description": "mono8"},
                    "step": {"type": "integer", "minimum": 0, "description": "Bytes per row"},
                    "data": {"type": "string", "contentEncoding": "base64"}
                }),
            ),
            Topic::Scan => (
                "The polar scan from the robot's footprint: per sector, the range to the nearest \
                 obstacle edge; null where the sector sees none (REP 117's +inf: JSON has no \
                 infinity). frame_id names the axes: base_link (REP 103), image (x right, y \
                 down) or floor (the homography's X, Y); units are px or m",
                json!({
                    "timestamp": time,
                    "frame_id": string,
                    "pose": {
                        "type": "object",
                        "properties": {
                            "position": {"type": "object", "properties":
                                {"x": number, "y": number, "z": number}},
                            "orientation": {"type": "object", "properties":
                                {"x": number, "y": number, "z": number, "w": number}}
                        }
                    },
                    "start_angle": number, "end_angle": number,
                    "ranges": {"type": "array", "items": maybe_number},
                    "intensities": {"type": "array", "items": number},
                    "units": string
                }),
            ),
            Topic::Force => (
                "The joystick force: smoothed and raw, in the named axes; the clearance and \
                 the nearest obstacle point in the named units",
                json!({
                    "timestamp": time, "frame": integer, "time": number,
                    "fx": number, "fy": number, "magnitude": number, "axes": string,
                    "raw": force,
                    "clearance": maybe_number, "units": string,
                    "nearest": {"type": ["object", "null"],
                        "properties": {"x": number, "y": number}}
                }),
            ),
            Topic::Person => (
                "Who stands in front (smoothed, null for nobody), the frame's own answer and \
                 the face used",
                json!({
                    "timestamp": time, "frame": integer, "time": number,
                    "person": {"type": ["object", "null"]},
                    "frame_identity": {"type": ["object", "null"]},
                    "faces_found": integer,
                    "face": {"type": ["object", "null"], "properties": {
                        "x": integer, "y": integer, "width": integer, "height": integer,
                        "score": number}}
                }),
            ),
            Topic::Link => (
                "The link as the station saw it at this frame",
                json!({
                    "timestamp": time, "frame": integer, "time": number,
                    "link": {"type": "string", "enum": ["up", "predicting", "link-lost"]},
                    "shown": {"type": "string", "enum": ["real", "concealed", "predicted"]},
                    "concealed_lines": integer,
                    "packets": counts(&["received", "late", "dropped", "lost", "duplicates",
                        "relocks", "resyncs"]),
                    "frames": counts(&["shown", "real", "concealed", "predicted", "skipped"]),
                    "on_time": {"type": "boolean"},
                    "added_latency_ms": maybe_number,
                    "arrived_unix_ms": maybe_number
                }),
            ),
            Topic::State => (
                "The page's state message for this frame, as the page got it (see \
                 wavegate::station::StationFrame)",
                json!({
                    "type": {"const": "state"}, "schema_version": integer,
                    "frame": integer, "time": number, "shown": string, "link": string,
                    "force": force, "raw_force": force,
                    "scan": {"type": "object"}, "overlay": {"type": "object"},
                    "packets": {"type": "object"}, "frames": {"type": "object"}
                }),
            ),
            Topic::Command => (
                "One velocity command datagram sent to the robot (REP 103: linear m/s \
                 forward, angular rad/s counter-clockwise)",
                json!({
                    "schema_version": integer, "seq": integer, "time": number,
                    "linear": number, "angular": number, "stop": {"type": "boolean"},
                    "reason": {"type": "string", "enum": ["drive", "released", "page-closed",
                        "operator-silent", "link-lost", "invalid-input", "shutdown", "watchdog"]},
                    "assist": number,
                    "operator_seq": {"type": ["integer", "null"], "minimum": 0}
                }),
            ),
            Topic::Input => (
                "One operator input from the page",
                json!({
                    "seq": integer, "linear": number, "angular": number,
                    "enable": {"type": "boolean"}, "t": number
                }),
            ),
            Topic::Event => (
                "A change of who stands in front, by the smoothed answer",
                json!({
                    "frame": integer, "time": number,
                    "what": {"type": "string", "enum": ["identified", "nobody"]},
                    "staff_id": {"type": ["string", "null"]},
                    "name": {"type": ["string", "null"]},
                    "score": maybe_number
                }),
            ),
        };
        json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": self.schema_name(),
            "description": description,
            "type": "object",
            "properties": properties
        })
    }
}

/// One call of the station, copied for a worker thread.
pub(crate) enum Item {
    /// A shown frame and its state.
    Frame {
        log_time: u64,
        grey: Plane<u8>,
        state: Box<StationFrame>,
    },
    /// A datagram sent to the robot.
    Command {
        log_time: u64,
        command: CommandDatagram,
    },
    /// An operator input.
    Input { log_time: u64, input: OperatorInput },
    /// A change of the smoothed person.
    Event { log_time: u64, event: PersonEvent },
}

impl Item {
    /// A frame, copied (a CIF frame is a 100 kB copy: tens of microseconds).
    pub(crate) fn frame(log_time: SystemTime, grey: &Plane<u8>, state: &StationFrame) -> Item {
        Item::Frame {
            log_time: unix_ns(log_time),
            grey: grey.clone(),
            state: Box::new(state.clone()),
        }
    }

    /// A command.
    pub(crate) fn command(log_time: SystemTime, command: &CommandDatagram) -> Item {
        Item::Command {
            log_time: unix_ns(log_time),
            command: *command,
        }
    }

    /// An operator input.
    pub(crate) fn input(log_time: SystemTime, input: &OperatorInput) -> Item {
        Item::Input {
            log_time: unix_ns(log_time),
            input: *input,
        }
    }

    /// A person event.
    pub(crate) fn event(log_time: SystemTime, event: &PersonEvent) -> Item {
        Item::Event {
            log_time: unix_ns(log_time),
            event: event.clone(),
        }
    }
}

/// Turns the station's calls into the channels' JSON messages, reusing its buffers.
#[derive(Default)]
pub(crate) struct Encoder {
    json: Vec<u8>,
    base64: String,
}

/// Where an [`Encoder`] puts each message: topic, log time (ns), JSON.
pub(crate) type Out<'a> = dyn FnMut(Topic, u64, &[u8]) -> Result<()> + 'a;

impl Encoder {
    /// Calls `out` with each message of `item`; for a frame, the state first, then the
    /// picture (a reader pairs them by log time), then the scan, force, person and link.
    pub(crate) fn encode(&mut self, item: &Item, out: &mut Out<'_>) -> Result<()> {
        match item {
            Item::Frame {
                log_time,
                grey,
                state,
            } => self.frame(*log_time, grey, state, out),
            Item::Command { log_time, command } => {
                self.typed(Topic::Command, *log_time, command, out)
            }
            Item::Input { log_time, input } => self.typed(Topic::Input, *log_time, input, out),
            Item::Event { log_time, event } => self.typed(Topic::Event, *log_time, event, out),
        }
    }

    fn frame(
        &mut self,
        log_time: u64,
        grey: &Plane<u8>,
        state: &StationFrame,
        out: &mut Out<'_>,
    ) -> Result<()> {
        let timestamp = Stamp::of(log_time);
        let hri = &state.hri;
        self.typed(Topic::State, log_time, state, out)?;
        self.base64.clear();
        BASE64.encode_string(grey.data(), &mut self.base64);
        let image = RawImage {
            timestamp,
            frame_id: "camera",
            width: grey.width(),
            height: grey.height(),
            encoding: "mono8",
            step: grey.width(),
            data: &self.base64,
        };
        self.json.clear();
        serde_json::to_writer(&mut self.json, &image)?;
        out(Topic::Image, log_time, &self.json)?;
        let scan = LaserScan::of(timestamp, &state.scan, hri.units);
        self.typed(Topic::Scan, log_time, &scan, out)?;
        let force = ForceMessage {
            timestamp,
            frame: hri.frame,
            time: hri.time,
            fx: hri.force.fx,
            fy: hri.force.fy,
            magnitude: hri.force.magnitude,
            axes: hri.force.axes,
            raw: &hri.raw_force,
            clearance: hri.clearance,
            units: hri.units,
            nearest: hri.nearest,
        };
        self.typed(Topic::Force, log_time, &force, out)?;
        let person = PersonMessage {
            timestamp,
            frame: hri.frame,
            time: hri.time,
            person: &hri.person,
            frame_identity: &hri.frame_identity,
            faces_found: hri.faces_found,
            face: &hri.face,
        };
        self.typed(Topic::Person, log_time, &person, out)?;
        let link = LinkMessage {
            timestamp,
            frame: hri.frame,
            time: hri.time,
            link: hri.link,
            shown: kind_name(hri.shown),
            concealed_lines: hri.concealed_lines,
            packets: &state.packets,
            frames: &state.frames,
            on_time: state.on_time,
            added_latency_ms: state.added_latency_ms,
            arrived_unix_ms: state.arrived_unix_ms,
        };
        self.typed(Topic::Link, log_time, &link, out)
    }

    fn typed<T: Serialize + ?Sized>(
        &mut self,
        topic: Topic,
        log_time: u64,
        v: &T,
        out: &mut Out<'_>,
    ) -> Result<()> {
        self.json.clear();
        serde_json::to_writer(&mut self.json, v)?;
        out(topic, log_time, &self.json)
    }
}

/// The JSON name of a frame's kind, as the HRI step's JSON writes it.
fn kind_name(kind: FrameKind) -> &'static str {
    match kind {
        FrameKind::Real => "real",
        FrameKind::Concealed { .. } => "concealed",
        FrameKind::Predicted => "predicted",
    }
}

/// `t` in nanoseconds since the Unix epoch (0 before it; the largest u64 past 2554).
pub(crate) fn unix_ns(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// The `wavegate` metadata record: each field of the hello as text (strings bare, the rest
/// as JSON), the whole hello under `hello`, and the version.
pub(crate) fn metadata(hello: &Hello) -> Result<mcap::records::Metadata> {
    let mut map = BTreeMap::new();
    if let Value::Object(fields) = serde_json::to_value(hello)? {
        for (k, v) in fields {
            let text = match v {
                Value::String(s) => s,
                other => other.to_string(),
            };
            map.insert(k, text);
        }
    }
    map.insert("hello".into(), serde_json::to_string(hello)?);
    map.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    Ok(mcap::records::Metadata {
        name: "wavegate".into(),
        metadata: map,
    })
}

/// Foxglove's `time`.
#[derive(Clone, Copy, Debug, Serialize)]
struct Stamp {
    sec: u64,
    nsec: u32,
}

impl Stamp {
    fn of(ns: u64) -> Stamp {
        Stamp {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `foxglove.RawImage` in its JSON form.
#[derive(Serialize)]
struct RawImage<'a> {
    timestamp: Stamp,
    frame_id: &'static str,
    width: usize,
    height: usize,
    encoding: &'static str,
    step: usize,
    data: &'a str,
}

/// `foxglove.Vector3` and `foxglove.Quaternion`, for the scan's identity pose.
#[derive(Serialize)]
struct Pose {
    position: Xyz,
    orientation: Xyzw,
}

#[derive(Serialize)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Xyzw {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

/// `foxglove.LaserScan` in its JSON form (and the units, which it leaves out).
#[derive(Serialize)]
struct LaserScan {
    timestamp: Stamp,
    frame_id: &'static str,
    pose: Pose,
    start_angle: f32,
    end_angle: f32,
    ranges: Vec<Option<f32>>,
    intensities: [f32; 0],
    units: Units,
}

impl LaserScan {
    fn of(timestamp: Stamp, scan: &PolarScan, units: Units) -> LaserScan {
        LaserScan {
            timestamp,
            // The frame names the axes, so that an image-axes scan is not taken for REP 103.
            frame_id: match scan.axes {
                Axes::Base => "base_link",
                Axes::Image => "image",
                Axes::Floor => "floor",
            },
            pose: Pose {
                position: Xyz {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                },
                orientation: Xyzw {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
            start_angle: scan.angle_min,
            end_angle: scan.angle_max,
            ranges: scan
                .ranges
                .iter()
                .map(|r| r.is_finite().then_some(*r))
                .collect(),
            intensities: [],
            units,
        }
    }
}

#[derive(Serialize)]
struct ForceMessage<'a> {
    timestamp: Stamp,
    frame: u64,
    time: f64,
    fx: f32,
    fy: f32,
    magnitude: f32,
    axes: Axes,
    raw: &'a Force,
    clearance: Option<f32>,
    units: Units,
    nearest: Option<Point>,
}

#[derive(Serialize)]
struct PersonMessage<'a> {
    timestamp: Stamp,
    frame: u64,
    time: f64,
    person: &'a Option<wavegate::hri::Person>,
    frame_identity: &'a Option<wavegate::hri::FrameIdentity>,
    faces_found: usize,
    face: &'a Option<wavegate::FaceBox>,
}

#[derive(Serialize)]
struct LinkMessage<'a> {
    timestamp: Stamp,
    frame: u64,
    time: f64,
    link: wavegate::hri::link::LinkState,
    shown: &'static str,
    concealed_lines: usize,
    packets: &'a wavegate::teleop::PacketCounts,
    frames: &'a wavegate::station::FrameCounts,
    on_time: bool,
    added_latency_ms: Option<f64>,
    arrived_unix_ms: Option<f64>,
}
