//! The station's recording: the session as MCAP (the shown frames, the polar scan, the force,
//! the person, the link, the page's state, the operator's inputs, the commands and the person
//! events), written on a thread of its own; and [`Recording`], the reader `wavegate replay`
//! plays it back with.
//!
//! Every channel is JSON (`message_encoding` `json`) with a JSON Schema (`jsonschema`), so
//! Foxglove and the `mcap` tools read it without our code; the image and the scan use
//! Foxglove's own schema names and fields (`foxglove.RawImage`, `foxglove.LaserScan`). Log
//! time and publish time are the station's wall clock, in nanoseconds since the Unix epoch.
//!
//! | topic | schema | what |
//! | --- | --- | --- |
//! | `/wavegate/image` | `foxglove.RawImage` | the shown frame, `mono8`, `data` in base64 (Foxglove's JSON form of bytes) |
//! | `/wavegate/scan` | `foxglove.LaserScan` | the polar scan; `frame_id` names its axes (`base_link`, `image`, `floor`); a sector with no return (REP 117's `+inf`) is `null`, since JSON has no infinity |
//! | `/wavegate/force` | `wavegate.Force` | the smoothed force, the raw one, the clearance |
//! | `/wavegate/person` | `wavegate.Person` | the smoothed person, the frame's own answer, the face |
//! | `/wavegate/link` | `wavegate.Link` | link state, kind of frame, packet and frame counters, latency |
//! | `/wavegate/state` | `wavegate.StationFrame` | the page's whole `state` message (replay sends it again) |
//! | `/wavegate/command` | `wavegate.CommandDatagram` | every datagram sent to the robot |
//! | `/wavegate/input` | `wavegate.OperatorInput` | every input the page sent |
//! | `/wavegate/event` | `wavegate.PersonEvent` | every change of the smoothed person |
//!
//! A Metadata record `wavegate` holds the station's hello (each field, and the whole of it as
//! JSON under `hello`) and the wavegate version. Chunks are not compressed (zstd and lz4 are
//! C builds; a grey frame compresses little anyway) and the file is indexed, so a reader can
//! seek by time.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, anyhow, bail};
use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use mcap::records::MessageHeader;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use wavegate::plane::Plane;
use wavegate::robot::{Axes, Force, Point, PolarScan, Units};
use wavegate::station::StationFrame;
use wavegate::station::command::{CommandDatagram, OperatorInput};
use wavegate::station::wire::{Hello, PersonEvent};
use wavegate::teleop::FrameKind;

/// Items the writer thread may hold before the caller's calls are dropped (and counted): at
/// 30 fps about 8 s of frames, 26 MB of CIF, so a disk that stalls for a moment loses
/// nothing and one that stalls for good never blocks the station.
const QUEUE: usize = 256;

/// The largest record a reader accepts (a chunk is ~1 MiB; a CIF frame's message 135 kB): a
/// corrupt length field is refused instead of allocated.
const RECORD_LIMIT: usize = 256 << 20;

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

    fn index(self) -> usize {
        self as usize
    }

    /// The channel's JSON Schema (draft 2020-12, as Foxglove reads them).
    fn schema(self) -> Value {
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
                        "operator-silent", "link-lost", "shutdown", "watchdog"]},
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

/// What a finished recording holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RecordSummary {
    /// The file written.
    pub path: PathBuf,
    /// Its size in bytes.
    pub bytes: u64,
    /// Frames recorded (messages on `/wavegate/image`).
    pub frames: u64,
    /// Messages per topic (every topic listed, 0 included).
    pub messages: BTreeMap<String, u64>,
    /// Calls dropped because the writer thread was more than [`QUEUE`] items behind (a disk
    /// too slow for the stream), or after a write error.
    pub dropped: u64,
}

/// One call of the station, queued for the writer thread.
enum Item {
    Frame {
        log_time: u64,
        grey: Plane<u8>,
        state: Box<StationFrame>,
    },
    Command {
        log_time: u64,
        command: CommandDatagram,
    },
    Input {
        log_time: u64,
        input: OperatorInput,
    },
    Event {
        log_time: u64,
        event: PersonEvent,
    },
}

/// Writes the station's session as MCAP on a thread of its own: each call copies its
/// arguments into a bounded queue and returns (the caller never waits on the disk; when the
/// writer is [`QUEUE`] items behind, calls are dropped and counted). Write errors (a full
/// disk) are kept and returned by [`Recorder::finish`]; dropping the recorder finishes the
/// file too, so it is always readable.
pub struct Recorder {
    path: PathBuf,
    queue: Option<SyncSender<Item>>,
    writer: Option<JoinHandle<Result<RecordSummary>>>,
    dropped: Arc<AtomicU64>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

impl Recorder {
    /// Creates `path` now (an unwritable path is an error now) and writes the header, the
    /// schemas, the channels and the `wavegate` metadata (from `hello`).
    pub fn create(path: &Path, hello: &Hello) -> Result<Recorder> {
        let file = File::create(path)
            .with_context(|| format!("cannot create the recording {}", path.display()))?;
        let options = mcap::WriteOptions::new()
            .compression(None)
            .library(format!("wavegate {}", env!("CARGO_PKG_VERSION")));
        let mut mcap = options
            .create(BufWriter::with_capacity(1 << 20, file))
            .with_context(|| format!("cannot write the recording {}", path.display()))?;
        let mut channels = [0u16; 9];
        for topic in Topic::ALL {
            let schema = serde_json::to_vec(&topic.schema())?;
            let schema_id = mcap
                .add_schema(topic.schema_name(), "jsonschema", &schema)
                .with_context(|| format!("cannot write the recording {}", path.display()))?;
            channels[topic.index()] = mcap
                .add_channel(schema_id, topic.name(), "json", &BTreeMap::new())
                .with_context(|| format!("cannot write the recording {}", path.display()))?;
        }
        mcap.write_metadata(&metadata(hello)?)
            .with_context(|| format!("cannot write the recording {}", path.display()))?;
        let (queue, items) = mpsc::sync_channel(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let sink = Sink {
            path: path.to_path_buf(),
            mcap,
            channels,
            sequence: 0,
            counts: [0; 9],
            error: None,
            dropped: Arc::clone(&dropped),
            json: Vec::with_capacity(1 << 18),
            base64: String::with_capacity(1 << 18),
        };
        let writer = std::thread::Builder::new()
            .name("record".into())
            .spawn(move || sink.run(items))
            .context("cannot start the recording's writer thread")?;
        Ok(Recorder {
            path: path.to_path_buf(),
            queue: Some(queue),
            writer: Some(writer),
            dropped,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// One shown frame at `log_time` (wall clock): the grey frame, and the state (its typed
    /// parts to their channels, the whole of it to `/wavegate/state`).
    pub fn frame(&self, log_time: SystemTime, grey: &Plane<u8>, state: &StationFrame) {
        self.send(Item::Frame {
            log_time: unix_ns(log_time),
            grey: grey.clone(),
            state: Box::new(state.clone()),
        });
    }

    /// One datagram sent to the robot.
    pub fn command(&self, log_time: SystemTime, command: &CommandDatagram) {
        self.send(Item::Command {
            log_time: unix_ns(log_time),
            command: *command,
        });
    }

    /// One operator input received from the page.
    pub fn input(&self, log_time: SystemTime, input: &OperatorInput) {
        self.send(Item::Input {
            log_time: unix_ns(log_time),
            input: *input,
        });
    }

    /// A change of the smoothed person.
    pub fn event(&self, log_time: SystemTime, event: &PersonEvent) {
        self.send(Item::Event {
            log_time: unix_ns(log_time),
            event: event.clone(),
        });
    }

    fn send(&self, item: Item) {
        let Some(queue) = &self.queue else { return };
        match queue.try_send(item) {
            Ok(()) => {}
            // Full: the disk is behind; gone: the writer stopped (it keeps its error).
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Writes what is queued, then the summary and footer, and closes the file (a valid,
    /// indexed MCAP); the first write error, if any.
    pub fn finish(mut self) -> Result<RecordSummary> {
        self.close()
    }

    fn close(&mut self) -> Result<RecordSummary> {
        // Closing the queue ends the writer's loop once it has written what is queued.
        drop(self.queue.take());
        let Some(writer) = self.writer.take() else {
            bail!("the recording {} was already finished", self.path.display());
        };
        let mut summary = writer
            .join()
            .map_err(|_| anyhow!("the recording's writer thread failed"))??;
        summary.dropped += self.dropped.load(Ordering::Relaxed);
        Ok(summary)
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.writer.is_some()
            && let Err(e) = self.close()
        {
            crate::cli::out::errln!("wavegate: recording: {e:#}");
        }
    }
}

/// The writer thread's side: the MCAP writer and the channels' counters.
struct Sink {
    path: PathBuf,
    mcap: mcap::Writer<BufWriter<File>>,
    channels: [u16; 9],
    sequence: u32,
    counts: [u64; 9],
    /// The first write error; nothing is written after it.
    error: Option<anyhow::Error>,
    dropped: Arc<AtomicU64>,
    /// Reused serialisation buffers.
    json: Vec<u8>,
    base64: String,
}

impl Sink {
    fn run(mut self, items: Receiver<Item>) -> Result<RecordSummary> {
        for item in items {
            self.item(item);
        }
        let finished = if self.error.is_none() {
            self.mcap
                .finish()
                .map(|_| ())
                .with_context(|| format!("cannot finish the recording {}", self.path.display()))
        } else {
            Ok(())
        };
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        finished?;
        // The writer flushed its buffer in `finish`; the size is the file's now.
        let bytes = std::fs::metadata(&self.path)
            .with_context(|| format!("cannot read the recording {}", self.path.display()))?
            .len();
        Ok(RecordSummary {
            path: self.path.clone(),
            bytes,
            frames: self.counts[Topic::Image.index()],
            messages: Topic::ALL
                .into_iter()
                .map(|t| (t.name().to_string(), self.counts[t.index()]))
                .collect(),
            dropped: 0,
        })
    }

    fn item(&mut self, item: Item) {
        if self.error.is_some() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let written = match item {
            Item::Frame {
                log_time,
                grey,
                state,
            } => self.frame(log_time, &grey, &state),
            Item::Command { log_time, command } => self.typed(Topic::Command, log_time, &command),
            Item::Input { log_time, input } => self.typed(Topic::Input, log_time, &input),
            Item::Event { log_time, event } => self.typed(Topic::Event, log_time, &event),
        };
        if let Err(e) = written {
            self.error = Some(e.context(format!(
                "cannot write the recording {}",
                self.path.display()
            )));
        }
    }

    fn frame(&mut self, log_time: u64, grey: &Plane<u8>, state: &StationFrame) -> Result<()> {
        let timestamp = Stamp::of(log_time);
        let hri = &state.hri;
        // The page's state first, then the picture: a reader pairs them by log time.
        self.typed(Topic::State, log_time, state)?;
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
        self.write(Topic::Image, log_time)?;
        self.typed(
            Topic::Scan,
            log_time,
            &LaserScan::of(timestamp, &state.scan, hri.units),
        )?;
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
        self.typed(Topic::Force, log_time, &force)?;
        let person = PersonMessage {
            timestamp,
            frame: hri.frame,
            time: hri.time,
            person: &hri.person,
            frame_identity: &hri.frame_identity,
            faces_found: hri.faces_found,
            face: &hri.face,
        };
        self.typed(Topic::Person, log_time, &person)?;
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
        self.typed(Topic::Link, log_time, &link)
    }

    fn typed<T: Serialize + ?Sized>(&mut self, topic: Topic, log_time: u64, v: &T) -> Result<()> {
        self.json.clear();
        serde_json::to_writer(&mut self.json, v)?;
        self.write(topic, log_time)
    }

    /// Writes `self.json` as one message on `topic`.
    fn write(&mut self, topic: Topic, log_time: u64) -> Result<()> {
        let header = MessageHeader {
            channel_id: self.channels[topic.index()],
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.mcap.write_to_known_channel(&header, &self.json)?;
        self.sequence = self.sequence.wrapping_add(1);
        self.counts[topic.index()] += 1;
        Ok(())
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
fn unix_ns(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// The `wavegate` metadata record: each field of the hello as text (strings bare, the rest
/// as JSON), the whole hello under `hello`, and the version.
fn metadata(hello: &Hello) -> Result<mcap::records::Metadata> {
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

// ---------------------------------------------------------------------------------------
// Reading

/// A recording opened for reading: its summary (channels, counts, time span) and the
/// station's hello. Messages are read from the file chunk by chunk, in log-time order, so a
/// recording of any length plays in little memory.
pub struct Recording {
    path: PathBuf,
    file: File,
    summary: mcap::Summary,
    hello: Option<Hello>,
}

impl std::fmt::Debug for Recording {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recording")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

/// One message read back.
#[derive(Clone, Copy, Debug)]
pub struct Recorded<'a> {
    /// Its channel.
    pub topic: Topic,
    /// Its log time, ns since the Unix epoch.
    pub log_time: u64,
    /// Its JSON.
    pub data: &'a [u8],
}

/// Whether to go on reading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Read the next message.
    Continue,
    /// Stop here.
    Stop,
}

impl Recording {
    /// Opens `path` and reads its summary. A file cut short (no footer: the station was
    /// killed before it finished), a corrupt one, or one without a `/wavegate/state` channel
    /// is refused, with a line saying which.
    pub fn open(path: &Path) -> Result<Recording> {
        let shown = path.display();
        let mut file =
            File::open(path).with_context(|| format!("cannot open the recording {shown}"))?;
        let size = file
            .metadata()
            .with_context(|| format!("cannot read the recording {shown}"))?
            .len();
        let mut magic = [0u8; 8];
        let head = file.read_exact(&mut magic);
        if head.is_err() || magic != mcap::MAGIC {
            bail!(
                "{shown} is not an MCAP file (expected a recording of `wavegate station --record`)"
            );
        }
        let summary = read_summary(&mut file, size).map_err(|e| {
            anyhow!(
                "{shown}: not a complete MCAP recording ({e}); expected a file that \
                 `wavegate station --record` finished (one cut short has no summary)"
            )
        })?;
        let Some(summary) = summary else {
            bail!(
                "{shown}: the MCAP file has no summary section (it was cut short or written \
                 without one); expected a recording of `wavegate station --record`"
            );
        };
        if !summary
            .channels
            .values()
            .any(|c| c.topic == Topic::State.name())
        {
            bail!(
                "{shown}: no {} channel; expected a recording of `wavegate station --record`",
                Topic::State.name()
            );
        }
        let mut recording = Recording {
            path: path.to_path_buf(),
            file,
            summary,
            hello: None,
        };
        recording.hello = recording.read_hello()?;
        Ok(recording)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The station's hello from the `wavegate` metadata, when the file has it.
    pub fn hello(&self) -> Option<&Hello> {
        self.hello.as_ref()
    }

    /// Messages on `topic`, from the summary's statistics (0 when the file has none).
    pub fn count(&self, topic: Topic) -> u64 {
        let Some(stats) = &self.summary.stats else {
            return 0;
        };
        self.summary
            .channels
            .values()
            .filter(|c| c.topic == topic.name())
            .map(|c| {
                stats
                    .channel_message_counts
                    .get(&c.id)
                    .copied()
                    .unwrap_or(0)
            })
            .sum()
    }

    /// The schema name and encoding of `topic`'s channel, and its message encoding, when
    /// the file has that channel.
    pub fn channel(&self, topic: Topic) -> Option<ChannelInfo> {
        let c = self
            .summary
            .channels
            .values()
            .find(|c| c.topic == topic.name())?;
        Some(ChannelInfo {
            message_encoding: c.message_encoding.clone(),
            schema_name: c.schema.as_ref().map(|s| s.name.clone()),
            schema_encoding: c.schema.as_ref().map(|s| s.encoding.clone()),
        })
    }

    /// Calls `f` with each message on `topics`, in log-time order (file order for equal
    /// times), until it says stop. A corrupt chunk ends the reading with an error naming the
    /// file.
    pub fn read(
        &mut self,
        topics: &[Topic],
        mut f: impl FnMut(Recorded<'_>) -> Result<Flow>,
    ) -> Result<()> {
        use mcap::sans_io::indexed_reader::{
            IndexedReadEvent, IndexedReader, IndexedReaderOptions,
        };
        let shown = self.path.display().to_string();
        let corrupt = |e: &dyn std::fmt::Display| anyhow!("{shown}: corrupt recording ({e})");
        let options = IndexedReaderOptions::new()
            .include_topics(topics.iter().map(|t| t.name()))
            .with_record_length_limit(RECORD_LIMIT);
        let mut reader =
            IndexedReader::new_with_options(&self.summary, options).map_err(|e| corrupt(&e))?;
        let size = self
            .file
            .metadata()
            .with_context(|| format!("cannot read the recording {shown}"))?
            .len();
        let mut buffer = Vec::new();
        while let Some(event) = reader.next_event() {
            match event.map_err(|e| corrupt(&e))? {
                IndexedReadEvent::ReadChunkRequest { offset, length } => {
                    if offset.saturating_add(length as u64) > size {
                        return Err(corrupt(&"a chunk runs past the end of the file"));
                    }
                    self.file
                        .seek(SeekFrom::Start(offset))
                        .and_then(|_| {
                            buffer.resize(length, 0);
                            self.file.read_exact(&mut buffer)
                        })
                        .with_context(|| format!("cannot read the recording {shown}"))?;
                    reader
                        .insert_chunk_record_data(offset, &buffer)
                        .map_err(|e| corrupt(&e))?;
                }
                IndexedReadEvent::Message { header, data } => {
                    let Some(topic) = self
                        .summary
                        .channels
                        .get(&header.channel_id)
                        .and_then(|c| Topic::from_name(&c.topic))
                    else {
                        continue;
                    };
                    let message = Recorded {
                        topic,
                        log_time: header.log_time,
                        data,
                    };
                    if f(message)? == Flow::Stop {
                        return Ok(());
                    }
                }
            }
        }
        Ok(())
    }

    fn read_hello(&mut self) -> Result<Option<Hello>> {
        let shown = self.path.display().to_string();
        let Some(index) = self
            .summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == "wavegate")
            .cloned()
        else {
            return Ok(None);
        };
        let length = usize::try_from(index.length)
            .ok()
            .filter(|&l| l <= RECORD_LIMIT && l > 9)
            .ok_or_else(|| anyhow!("{shown}: corrupt recording (a metadata record's length)"))?;
        let mut record = vec![0u8; length];
        self.file
            .seek(SeekFrom::Start(index.offset))
            .and_then(|_| self.file.read_exact(&mut record))
            .with_context(|| format!("cannot read the recording {shown}"))?;
        // A record: opcode, u64 length, body.
        let parsed = mcap::parse_record(record[0], &record[9..])
            .map_err(|e| anyhow!("{shown}: corrupt recording ({e})"))?;
        let mcap::records::Record::Metadata(metadata) = parsed else {
            bail!("{shown}: corrupt recording (the metadata index points at another record)");
        };
        let Some(text) = metadata.metadata.get("hello") else {
            return Ok(None);
        };
        let hello = serde_json::from_str(text)
            .map_err(|e| anyhow!("{shown}: corrupt recording (the station's hello: {e})"))?;
        Ok(Some(hello))
    }
}

/// A channel's encodings, as the file declares them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    /// `json` for ours.
    pub message_encoding: String,
    /// The schema's name (`foxglove.RawImage`, `wavegate.Force`, ...).
    pub schema_name: Option<String>,
    /// `jsonschema` for ours.
    pub schema_encoding: Option<String>,
}

/// Reads the summary section through the file, seeking (the whole file is never loaded).
fn read_summary(file: &mut File, size: u64) -> mcap::McapResult<Option<mcap::Summary>> {
    use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    let options = SummaryReaderOptions::default()
        .with_file_size(size)
        .with_record_length_limit(RECORD_LIMIT);
    let mut reader = SummaryReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        match event? {
            SummaryReadEvent::ReadRequest(need) => {
                let read = file.read(reader.insert(need))?;
                reader.notify_read(read);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to)?;
                reader.notify_seeked(pos);
            }
        }
    }
    Ok(reader.finish())
}

/// `foxglove.RawImage` read back (mono8 only: what the recorder writes).
#[derive(Deserialize)]
struct RawImageIn {
    width: usize,
    height: usize,
    encoding: String,
    step: usize,
    data: String,
}

/// The grey frame of one `/wavegate/image` message; an image that is not mono8, or whose
/// bytes disagree with its size, is an error.
pub fn decode_image(data: &[u8]) -> Result<Plane<u8>> {
    let image: RawImageIn = serde_json::from_slice(data)
        .map_err(|e| anyhow!("an image message is not foxglove.RawImage JSON ({e})"))?;
    if image.encoding != "mono8" || image.step != image.width {
        bail!(
            "an image is {} with {} bytes a row for {} pixels; expected mono8 with one byte a pixel",
            image.encoding,
            image.step,
            image.width
        );
    }
    let pixels = BASE64
        .decode(image.data.as_bytes())
        .map_err(|e| anyhow!("an image's data is not base64 ({e})"))?;
    Plane::from_vec(image.width, image.height, pixels).map_err(|e| {
        anyhow!(
            "an image's data does not fill {}x{} ({e})",
            image.width,
            image.height
        )
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use std::time::Duration;

    use super::*;
    use wavegate::hri::HriFrame;
    use wavegate::hri::link::LinkState;
    use wavegate::station::command::CommandReason;
    use wavegate::station::{FrameCounts, Overlay};
    use wavegate::teleop::PacketCounts;

    /// A frame of `w × h` whose pixels depend on `n` (so that every frame differs).
    pub(crate) fn grey(n: u64, w: usize, h: usize) -> Plane<u8> {
        Plane::from_fn(w, h, |x, y| (x * 7 + y * 13 + n as usize * 31) as u8)
    }

    /// The state of frame `n`: a scan with one sector that sees nothing.
    pub(crate) fn state(n: u64) -> StationFrame {
        let force = Force::new(0.25, -0.5, Axes::Base);
        StationFrame {
            message: "state",
            hri: HriFrame {
                schema_version: wavegate::SCHEMA_VERSION,
                frame: n,
                time: n as f64 / 30.0,
                shown: if n % 3 == 1 {
                    FrameKind::Concealed { lines: 4 }
                } else {
                    FrameKind::Real
                },
                concealed_lines: if n % 3 == 1 { 4 } else { 0 },
                link: LinkState::Up,
                person: None,
                frame_identity: None,
                faces_found: 1,
                face: Some(wavegate::FaceBox {
                    x: 3,
                    y: 4,
                    width: 20,
                    height: 24,
                    score: 2.5,
                }),
                force,
                raw_force: Force::new(0.5, -1.0, Axes::Base),
                clearance: Some(12.5),
                units: Units::Pixels,
                nearest: Some(Point::new(10.0, 2.0)),
                ms: 4.0,
            },
            packets: PacketCounts {
                received: 10 * n,
                ..PacketCounts::default()
            },
            frames: FrameCounts {
                shown: n + 1,
                real: n + 1,
                ..FrameCounts::default()
            },
            on_time: true,
            added_latency_ms: Some(3.5),
            arrived_unix_ms: Some(1.7e12 + n as f64),
            scan: PolarScan {
                axes: Axes::Base,
                angle_min: -std::f32::consts::PI,
                angle_max: std::f32::consts::PI / 2.0,
                angle_increment: std::f32::consts::FRAC_PI_2,
                range_min: 0.0,
                range_max: 100.0,
                ranges: vec![5.0, f32::INFINITY, 7.5, 9.0],
            },
            overlay: Overlay {
                footprint: vec![Point::new(1.0, 1.0), Point::new(2.0, 1.0)],
                centre: Point::new(1.5, 1.0),
                nearest: Some(Point::new(10.0, 2.0)),
                rays: vec![Point::new(6.5, 1.0)],
                force_tip: Point::new(2.0, 2.0),
            },
        }
    }

    pub(crate) fn hello() -> Hello {
        Hello {
            schema_version: wavegate::SCHEMA_VERSION,
            mode: "live".into(),
            width: 0,
            height: 0,
            max_linear: 0.5,
            max_angular: 1.0,
            assist: true,
            commands: true,
            gallery: false,
            d0: 40.0,
            units: "px".into(),
            events: Vec::new(),
        }
    }

    fn command(seq: u64) -> CommandDatagram {
        CommandDatagram {
            schema_version: 1,
            seq,
            time: seq as f64 * 0.05,
            linear: 0.1 * seq as f32,
            angular: 0.0,
            stop: false,
            reason: CommandReason::Drive,
            assist: 1.0,
            operator_seq: Some(100 + seq),
        }
    }

    fn at(ms: u64) -> SystemTime {
        UNIX_EPOCH + Duration::from_millis(1_700_000_000_000 + ms)
    }

    /// Writes `frames` frames of `w × h` at 30 fps, a command and an input after each, and
    /// one person event; returns the summary.
    pub(crate) fn write_session(path: &Path, frames: u64, w: usize, h: usize) -> RecordSummary {
        let recorder = Recorder::create(path, &hello()).expect("a writable path");
        for n in 0..frames {
            let t = n * 33;
            recorder.frame(at(t), &grey(n, w, h), &state(n));
            recorder.input(
                at(t + 1),
                &OperatorInput {
                    seq: 100 + n,
                    linear: 0.1,
                    angular: 0.0,
                    enable: true,
                    t: 1.7e12,
                },
            );
            recorder.command(at(t + 2), &command(n));
        }
        recorder.event(
            at(5),
            &PersonEvent {
                frame: 0,
                time: 0.0,
                what: "nobody".into(),
                staff_id: None,
                name: None,
                score: None,
            },
        );
        recorder.finish().expect("the recording finishes")
    }

    fn read_all(path: &Path) -> Vec<(String, String, u64, Value)> {
        let bytes = std::fs::read(path).expect("the recording");
        let mut out = Vec::new();
        for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
            let m = m.expect("a whole message");
            let schema = m.channel.schema.as_ref().expect("a schema");
            assert_eq!(schema.encoding, "jsonschema");
            assert_eq!(m.channel.message_encoding, "json");
            let schema: Value = serde_json::from_slice(&schema.data).expect("schema JSON");
            assert_eq!(schema["type"], "object", "{}", m.channel.topic);
            assert_eq!(m.log_time, m.publish_time);
            out.push((
                m.channel.topic.clone(),
                m.channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                m.log_time,
                serde_json::from_slice(&m.data).expect("message JSON"),
            ));
        }
        out
    }

    #[test]
    fn a_recording_reads_back_channel_by_channel() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("session.mcap");
        let summary = write_session(&path, 12, 352, 288);
        assert_eq!(summary.frames, 12);
        assert_eq!(summary.dropped, 0);
        assert_eq!(summary.bytes, std::fs::metadata(&path).expect("file").len());
        let messages = read_all(&path);
        for topic in Topic::ALL {
            let on: Vec<_> = messages.iter().filter(|m| m.0 == topic.name()).collect();
            let expected = match topic {
                Topic::Event => 1,
                _ => 12,
            };
            assert_eq!(on.len(), expected, "{}", topic.name());
            assert_eq!(summary.messages[topic.name()], expected as u64);
            assert!(on.iter().all(|m| m.1 == topic.schema_name()));
        }
        let images: Vec<_> = messages
            .iter()
            .filter(|m| m.0 == Topic::Image.name())
            .collect();
        for (n, m) in [(0, images[0]), (11, images[11])] {
            let bytes = serde_json::to_vec(&m.3).expect("json");
            assert_eq!(decode_image(&bytes).expect("mono8"), grey(n, 352, 288));
            assert_eq!(m.3["frame_id"], "camera");
            assert_eq!(m.3["step"], 352);
            let ns = m.2;
            assert_eq!(m.3["timestamp"]["sec"], ns / 1_000_000_000);
            assert_eq!(m.3["timestamp"]["nsec"], ns % 1_000_000_000);
        }
        let seqs: Vec<u64> = messages
            .iter()
            .filter(|m| m.0 == Topic::Command.name())
            .map(|m| m.3["seq"].as_u64().expect("seq"))
            .collect();
        assert_eq!(seqs, (0..12).collect::<Vec<_>>());
        let scan = &messages
            .iter()
            .find(|m| m.0 == Topic::Scan.name())
            .expect("a scan")
            .3;
        assert_eq!(scan["ranges"], json!([5.0, null, 7.5, 9.0]));
        assert_eq!(scan["frame_id"], "base_link");
        assert_eq!(scan["pose"]["orientation"]["w"], 1.0);
        let link = &messages
            .iter()
            .filter(|m| m.0 == Topic::Link.name())
            .nth(1)
            .expect("a link message")
            .3;
        assert_eq!(link["shown"], "concealed");
        assert_eq!(link["concealed_lines"], 4);
        assert_eq!(link["packets"]["received"], 10);
        let force = &messages
            .iter()
            .find(|m| m.0 == Topic::Force.name())
            .expect("a force")
            .3;
        assert_eq!(force["fx"], 0.25);
        assert_eq!(force["raw"]["fy"], -1.0);
        assert_eq!(force["axes"], "base");
        let state = &messages
            .iter()
            .find(|m| m.0 == Topic::State.name())
            .expect("a state")
            .3;
        // As the page gets it: the same text (f32s as serde_json prints them).
        let page: Value =
            serde_json::from_str(&serde_json::to_string(&super::tests::state(0)).expect("json"))
                .expect("json");
        assert_eq!(state, &page);
    }

    #[test]
    fn the_reader_plays_in_log_time_order_with_the_hello() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("session.mcap");
        write_session(&path, 5, 16, 8);
        let mut recording = Recording::open(&path).expect("a finished recording");
        assert_eq!(recording.hello(), Some(&hello()));
        assert_eq!(recording.count(Topic::State), 5);
        assert_eq!(recording.count(Topic::Event), 1);
        let image = recording.channel(Topic::Image).expect("an image channel");
        assert_eq!(image.schema_name.as_deref(), Some("foxglove.RawImage"));
        let mut seen = Vec::new();
        recording
            .read(&[Topic::State, Topic::Image, Topic::Event], |m| {
                seen.push((m.topic, m.log_time));
                Ok(Flow::Continue)
            })
            .expect("a whole file");
        assert_eq!(seen.len(), 11);
        assert!(seen.windows(2).all(|w| w[0].1 <= w[1].1));
        // The event at 5 ms comes between frame 0 (0 ms) and frame 1 (33 ms); each frame's
        // state comes before its picture.
        assert_eq!(seen[0].0, Topic::State);
        assert_eq!(seen[1].0, Topic::Image);
        assert_eq!(seen[2].0, Topic::Event);
        let mut stopped = 0;
        recording
            .read(&[Topic::Image], |_| {
                stopped += 1;
                Ok(Flow::Stop)
            })
            .expect("a whole file");
        assert_eq!(stopped, 1);
    }

    #[test]
    fn a_truncated_or_foreign_file_is_refused_with_one_line() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("session.mcap");
        write_session(&path, 5, 16, 8);
        let bytes = std::fs::read(&path).expect("file");
        for keep in [bytes.len() - 1, bytes.len() / 2, 20, 8] {
            let cut = dir.path().join(format!("cut{keep}.mcap"));
            std::fs::write(&cut, &bytes[..keep]).expect("write");
            let e = Recording::open(&cut).expect_err("a file cut short");
            let line = format!("{e:#}");
            assert!(line.contains("cut short"), "{line}");
            assert!(!line.contains('\n'), "{line}");
        }
        let foreign = dir.path().join("foreign.mcap");
        std::fs::write(&foreign, b"not a recording at all").expect("write");
        let e = format!("{:#}", Recording::open(&foreign).expect_err("not MCAP"));
        assert!(e.contains("is not an MCAP file"), "{e}");
        // An MCAP file without the station's state channel.
        let other = dir.path().join("other.mcap");
        {
            let mut w = mcap::Writer::new(BufWriter::new(File::create(&other).expect("create")))
                .expect("writer");
            let schema = w.add_schema("x", "jsonschema", b"{}").expect("schema");
            let ch = w
                .add_channel(schema, "/other", "json", &BTreeMap::new())
                .expect("channel");
            let header = MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 1,
                publish_time: 1,
            };
            w.write_to_known_channel(&header, b"{}").expect("message");
            w.finish().expect("finish");
        }
        let e = format!("{:#}", Recording::open(&other).expect_err("no state"));
        assert!(e.contains("no /wavegate/state channel"), "{e}");
    }

    #[test]
    fn a_corrupt_chunk_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("session.mcap");
        write_session(&path, 3, 16, 8);
        let good = std::fs::read(&path).expect("file");
        // Flip bytes through the data section; every outcome must be Ok or Err, never a
        // panic, and most must be an error.
        let mut errors = 0;
        let step = (good.len() / 97).max(1);
        for at in (8..good.len() - 8).step_by(step) {
            let mut bad = good.clone();
            bad[at] ^= 0x5a;
            let corrupt = dir.path().join("corrupt.mcap");
            std::fs::write(&corrupt, &bad).expect("write");
            let result = Recording::open(&corrupt).and_then(|mut r| {
                r.read(&Topic::ALL, |m| {
                    if m.topic == Topic::Image {
                        decode_image(m.data)?;
                    } else {
                        serde_json::from_slice::<Value>(m.data)?;
                    }
                    Ok(Flow::Continue)
                })
            });
            if let Err(e) = result {
                errors += 1;
                assert!(!format!("{e:#}").contains('\n'));
            }
        }
        assert!(errors > 10, "only {errors} corruptions were noticed");
    }

    /// PyPI's `mcap` (another implementation than ours) reads every channel of a recording:
    /// `tests/mcap_check.py`. It fails, not skips, without Python's `mcap` (`pip install
    /// mcap`; `.ci/run` installs it). `WAVEGATE_RECORD_KEEP=FILE` keeps the file written.
    #[test]
    fn python_mcap_reads_every_channel() {
        use sha2::{Digest, Sha256};
        let dir = tempfile::tempdir().expect("tempdir");
        let path = match std::env::var_os("WAVEGATE_RECORD_KEEP") {
            Some(p) => PathBuf::from(p),
            None => dir.path().join("session.mcap"),
        };
        write_session(&path, 12, 352, 288);
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mcap_check.py");
        let out = std::process::Command::new("python3")
            .arg(&script)
            .arg(&path)
            .args(["--frames", "12", "--commands", "12"])
            .output()
            .expect("python3 runs (install Python 3 and `pip install mcap`)");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success(),
            "tests/mcap_check.py failed (`pip install mcap` if it is missing): {stderr}"
        );
        let v: Value = serde_json::from_slice(&out.stdout).expect("the script's JSON");
        for topic in Topic::ALL {
            let expected = if topic == Topic::Event { 1 } else { 12 };
            assert_eq!(
                v["channels"][topic.name()]["messages"],
                expected,
                "{topic:?}"
            );
            assert_eq!(v["channels"][topic.name()]["schema"], topic.schema_name());
        }
        let sha = |n| hex::encode(Sha256::digest(grey(n, 352, 288).data()));
        assert_eq!(v["first_frame_sha256"], sha(0));
        assert_eq!(v["last_frame_sha256"], sha(11));
        assert_eq!(v["metadata"]["wavegate"]["mode"], "live");
        assert_eq!(
            v["metadata"]["wavegate"]["version"],
            env!("CARGO_PKG_VERSION")
        );
    }

    #[test]
    fn an_unwritable_path_is_an_error_at_create() {
        let e = Recorder::create(Path::new("/nonexistent-dir/x.mcap"), &hello())
            .expect_err("no such directory");
        assert!(format!("{e:#}").contains("cannot create the recording"));
    }

    #[test]
    fn a_full_disk_is_kept_and_returned_by_finish() {
        // /dev/full takes the open and fails every write with ENOSPC.
        let result = Recorder::create(Path::new("/dev/full"), &hello()).and_then(|r| {
            for n in 0..40 {
                r.frame(at(n * 33), &grey(n, 352, 288), &state(n));
            }
            r.finish()
        });
        let e = format!("{:#}", result.expect_err("a full disk"));
        assert!(e.contains("No space left"), "{e}");
    }

    #[test]
    fn dropping_the_recorder_finishes_the_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("dropped.mcap");
        {
            let recorder = Recorder::create(&path, &hello()).expect("create");
            recorder.frame(at(0), &grey(0, 16, 8), &state(0));
            recorder.command(at(1), &command(0));
        }
        let recording = Recording::open(&path).expect("a finished recording");
        assert_eq!(recording.count(Topic::Image), 1);
        assert_eq!(recording.count(Topic::Command), 1);
    }

    #[test]
    fn a_foreign_image_is_refused() {
        let rgb = json!({"width": 2, "height": 1, "encoding": "rgb8", "step": 6,
            "data": BASE64.encode([0u8; 6])});
        let e = decode_image(&serde_json::to_vec(&rgb).expect("json")).expect_err("rgb8");
        assert!(format!("{e}").contains("expected mono8"));
        let short = json!({"width": 2, "height": 2, "encoding": "mono8", "step": 2,
            "data": BASE64.encode([0u8; 3])});
        assert!(decode_image(&serde_json::to_vec(&short).expect("json")).is_err());
    }

    /// Ten minutes of CIF at 30 fps (18,000 frames), recorded at 10× the pace and read back
    /// end to end; prints the caller's cost per frame, the file's size and the times. By
    /// hand (`WAVEGATE_RECORD_DIR` names where the 2.5 GB file goes; default the temp dir):
    /// `cargo test --bin wavegate ten_minutes -- --ignored --nocapture`.
    #[test]
    #[ignore = "writes 2.5 GB; run by hand"]
    fn ten_minutes_of_cif_record_and_read_back() {
        let frames = 18_000u64;
        let dir = match std::env::var_os("WAVEGATE_RECORD_DIR") {
            Some(d) => tempfile::tempdir_in(d),
            None => tempfile::tempdir(),
        }
        .expect("tempdir");
        let path = dir.path().join("ten-minutes.mcap");
        let pictures: Vec<Plane<u8>> = (0..30).map(|n| grey(n, 352, 288)).collect();
        let states: Vec<StationFrame> = (0..30).map(state).collect();
        let recorder = Recorder::create(&path, &hello()).expect("create");
        let start = std::time::Instant::now();
        let mut costs = Vec::with_capacity(frames as usize);
        for n in 0..frames {
            // 300 frames a second: ten times the stream's pace.
            let due = Duration::from_micros(n * 3_333);
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
            let k = (n % 30) as usize;
            let mut s = states[k].clone();
            s.hri.frame = n;
            let t0 = std::time::Instant::now();
            recorder.frame(at(n * 33), &pictures[k], &s);
            recorder.command(at(n * 33 + 1), &command(n));
            costs.push(t0.elapsed());
        }
        let summary = recorder.finish().expect("finish");
        let written = start.elapsed();
        costs.sort();
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let mean = costs.iter().map(|d| ms(*d)).sum::<f64>() / costs.len() as f64;
        eprintln!(
            "caller per frame (frame + command): mean {mean:.4} ms, median {:.4} ms, p99 {:.4} \
             ms, max {:.4} ms",
            ms(costs[costs.len() / 2]),
            ms(costs[costs.len() * 99 / 100]),
            ms(costs[costs.len() - 1])
        );
        eprintln!(
            "{} frames, {} bytes ({:.1} MB), written in {:.1} s, dropped {}",
            summary.frames,
            summary.bytes,
            summary.bytes as f64 / 1e6,
            written.as_secs_f64(),
            summary.dropped
        );
        assert_eq!(summary.dropped, 0);
        assert_eq!(summary.frames, frames);
        let t0 = std::time::Instant::now();
        let mut recording = Recording::open(&path).expect("open");
        let (mut images, mut states_read, mut commands, mut last) = (0u64, 0u64, 0u64, 0u64);
        recording
            .read(&Topic::ALL, |m| {
                assert!(m.log_time >= last);
                last = m.log_time;
                match m.topic {
                    Topic::Image => {
                        let picture = decode_image(m.data)?;
                        assert_eq!(picture, pictures[(images % 30) as usize]);
                        images += 1;
                    }
                    Topic::State => {
                        let v: Value = serde_json::from_slice(m.data)?;
                        assert_eq!(v["frame"], states_read);
                        states_read += 1;
                    }
                    Topic::Command => commands += 1,
                    _ => {}
                }
                Ok(Flow::Continue)
            })
            .expect("the whole file");
        eprintln!(
            "read back and decoded every frame in {:.1} s",
            t0.elapsed().as_secs_f64()
        );
        assert_eq!((images, states_read, commands), (frames, frames, frames));
    }
}
