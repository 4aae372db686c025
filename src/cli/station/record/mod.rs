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

mod channels;
mod read;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::SystemTime;

use anyhow::{Context, Result, anyhow, bail};
use mcap::records::MessageHeader;
use serde::Serialize;

use wavegate::plane::Plane;
use wavegate::station::StationFrame;
use wavegate::station::command::{CommandDatagram, OperatorInput};
use wavegate::station::wire::{Hello, PersonEvent};

use super::SessionLog;

pub use channels::Topic;
pub(crate) use channels::{Encoder, Item};
pub use read::{Flow, Recording, decode_image};

/// Items a worker thread may hold before the caller's calls are dropped (and counted): at
/// 30 fps about 8 s of frames, 26 MB of CIF, so a disk that stalls for a moment loses
/// nothing and one that stalls for good never blocks the station.
pub(crate) const QUEUE: usize = 256;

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

/// The caller's side of a worker thread fed [`Item`]s through a bounded queue: a call copies
/// its arguments and returns at once; when the worker is [`QUEUE`] items behind, the call is
/// dropped and counted. The recorder and the Foxglove server are both one.
pub(crate) struct Feed<T> {
    queue: Option<SyncSender<Item>>,
    worker: Option<JoinHandle<Result<T>>>,
    dropped: Arc<AtomicU64>,
}

impl<T: Send + 'static> Feed<T> {
    /// Starts `work` on a thread named `name`; it gets the queue's receiving end (which ends
    /// when the feed is closed) and the drop counter (for items it cannot write).
    pub(crate) fn spawn(
        name: &str,
        work: impl FnOnce(Receiver<Item>, &AtomicU64) -> Result<T> + Send + 'static,
    ) -> Result<Feed<T>> {
        let (queue, items) = mpsc::sync_channel(QUEUE);
        let dropped = Arc::new(AtomicU64::new(0));
        let counter = Arc::clone(&dropped);
        let worker = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || work(items, &counter))
            .with_context(|| format!("cannot start the {name} thread"))?;
        Ok(Feed {
            queue: Some(queue),
            worker: Some(worker),
            dropped,
        })
    }

    /// Queues `item`, or counts it dropped.
    pub(crate) fn send(&self, item: Item) {
        let Some(queue) = &self.queue else { return };
        match queue.try_send(item) {
            Ok(()) => {}
            // Full: the worker is behind; gone: it stopped (it keeps its error).
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Whether [`Feed::close`] is still to be called.
    pub(crate) fn is_open(&self) -> bool {
        self.worker.is_some()
    }

    /// Closes the queue, waits for the worker to handle what is queued and end, and returns
    /// its result with the calls dropped.
    pub(crate) fn close(&mut self) -> Result<(T, u64)> {
        drop(self.queue.take());
        let Some(worker) = self.worker.take() else {
            bail!("already finished");
        };
        let done = worker
            .join()
            .map_err(|_| anyhow!("the worker thread failed"))??;
        Ok((done, self.dropped.load(Ordering::Relaxed)))
    }
}

/// A [`SessionLog`] whose every call becomes one [`Item`] on a [`Feed`]: the recorder and the
/// Foxglove server say which feed, and the four calls are written once, here.
pub(crate) trait FeedLog: Send + Sync {
    /// Queues `item` on the feed, or counts it dropped ([`Feed::send`]).
    fn queue(&self, item: Item);
}

impl<L: FeedLog> SessionLog for L {
    /// One shown frame at `log_time` (wall clock): the grey frame, and the state (its typed
    /// parts to their channels, the whole of it to `/wavegate/state`).
    fn frame(&self, log_time: SystemTime, grey: &Plane<u8>, state: &StationFrame) {
        self.queue(Item::frame(log_time, grey, state));
    }

    /// One datagram sent to the robot.
    fn command(&self, log_time: SystemTime, command: &CommandDatagram) {
        self.queue(Item::command(log_time, command));
    }

    /// One operator input received from the page.
    fn input(&self, log_time: SystemTime, input: &OperatorInput) {
        self.queue(Item::input(log_time, input));
    }

    /// A change of the smoothed person.
    fn event(&self, log_time: SystemTime, event: &PersonEvent) {
        self.queue(Item::event(log_time, event));
    }
}

/// Writes the station's session as MCAP on a thread of its own (see the module): each call
/// copies its arguments into a bounded queue and returns, so the caller never waits on the
/// disk. Write errors (a full disk) are kept and returned by [`Recorder::finish`]; dropping
/// the recorder finishes the file too, so it is always readable.
pub struct Recorder {
    path: PathBuf,
    feed: Feed<RecordSummary>,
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
        let shown = path.display();
        let file =
            File::create(path).with_context(|| format!("cannot create the recording {shown}"))?;
        let options = mcap::WriteOptions::new()
            .compression(None)
            .library(format!("wavegate {}", env!("CARGO_PKG_VERSION")));
        let mut mcap = options
            .create(BufWriter::with_capacity(1 << 20, file))
            .with_context(|| format!("cannot write the recording {shown}"))?;
        let mut channels = [0u16; 9];
        for topic in Topic::ALL {
            let schema = serde_json::to_vec(&topic.schema())?;
            let schema_id = mcap
                .add_schema(topic.schema_name(), "jsonschema", &schema)
                .with_context(|| format!("cannot write the recording {shown}"))?;
            channels[topic.index()] = mcap
                .add_channel(schema_id, topic.name(), "json", &BTreeMap::new())
                .with_context(|| format!("cannot write the recording {shown}"))?;
        }
        mcap.write_metadata(&channels::metadata(hello)?)
            .with_context(|| format!("cannot write the recording {shown}"))?;
        let sink = Sink {
            path: path.to_path_buf(),
            mcap,
            channels,
            sequence: 0,
            counts: [0; 9],
        };
        let feed = Feed::spawn("record", move |items, dropped| sink.run(items, dropped))?;
        Ok(Recorder {
            path: path.to_path_buf(),
            feed,
        })
    }

    /// Writes what is queued, then the summary and footer, and closes the file (a valid,
    /// indexed MCAP); the first write error, if any.
    pub fn finish(mut self) -> Result<RecordSummary> {
        self.close()
    }

    fn close(&mut self) -> Result<RecordSummary> {
        let (mut summary, dropped) = self
            .feed
            .close()
            .with_context(|| format!("the recording {}", self.path.display()))?;
        summary.dropped += dropped;
        Ok(summary)
    }
}

impl FeedLog for Recorder {
    fn queue(&self, item: Item) {
        self.feed.send(item);
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if self.feed.is_open()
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
}

impl Sink {
    /// Writes every item until the queue closes, then finishes the file. After the first
    /// write error nothing more is written (the items are counted dropped) and that error is
    /// the result.
    fn run(mut self, items: Receiver<Item>, dropped: &AtomicU64) -> Result<RecordSummary> {
        let mut encoder = Encoder::default();
        let mut error = None;
        for item in items {
            if error.is_some() {
                dropped.fetch_add(1, Ordering::Relaxed);
                continue;
            }
            let written = encoder.encode(&item, &mut |topic, log_time, data| {
                self.write(topic, log_time, data)
            });
            if let Err(e) = written {
                error = Some(e.context(format!(
                    "cannot write the recording {}",
                    self.path.display()
                )));
            }
        }
        if let Some(e) = error {
            return Err(e);
        }
        self.mcap
            .finish()
            .with_context(|| format!("cannot finish the recording {}", self.path.display()))?;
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

    fn write(&mut self, topic: Topic, log_time: u64, data: &[u8]) -> Result<()> {
        let header = MessageHeader {
            channel_id: self.channels[topic.index()],
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.mcap.write_to_known_channel(&header, data)?;
        self.sequence = self.sequence.wrapping_add(1);
        self.counts[topic.index()] += 1;
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use std::time::{Duration, UNIX_EPOCH};

    use base64::Engine as _;
    use base64::engine::general_purpose::STANDARD as BASE64;
    use serde_json::{Value, json};

    use super::*;
    use wavegate::hri::HriFrame;
    use wavegate::hri::link::LinkState;
    use wavegate::robot::{Axes, Force, Point, PolarScan, Units};
    use wavegate::station::command::CommandReason;
    use wavegate::station::{FrameCounts, Overlay};
    use wavegate::teleop::FrameKind;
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
    fn the_recorder_is_shared_between_the_frame_and_command_threads() {
        fn shared<T: Send + Sync>() {}
        shared::<Recorder>();
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("threads.mcap");
        let recorder = Arc::new(Recorder::create(&path, &hello()).expect("create"));
        let commands = {
            let r = Arc::clone(&recorder);
            std::thread::spawn(move || {
                for n in 0..50 {
                    r.command(at(n * 7), &command(n));
                }
            })
        };
        for n in 0..20 {
            recorder.frame(at(n * 33), &grey(n, 16, 8), &state(n));
        }
        commands.join().expect("the command thread");
        let recorder = Arc::into_inner(recorder).expect("the last reference");
        let summary = recorder.finish().expect("finish");
        assert_eq!(
            (summary.frames, summary.messages["/wavegate/command"]),
            (20, 50)
        );
        // Read back in log-time order although the two threads interleaved their calls.
        let mut recording = Recording::open(&path).expect("open");
        let mut last = 0;
        recording
            .read(&Topic::ALL, |m| {
                assert!(m.log_time >= last);
                last = m.log_time;
                Ok(Flow::Continue)
            })
            .expect("the whole file");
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
