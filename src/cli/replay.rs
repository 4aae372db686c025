//! `wavegate replay FILE.mcap --http ADDR`: plays a station's recording back into the
//! operator's page, as the operator saw it: the recorded `state` messages and shown frames
//! at the recorded pace (× `--speed`), and the recorded person events and commands as the
//! page got them. The page is told it is a replay (`mode` `replay`, `commands` false), and
//! nothing goes to any robot.
//!
//! Playback starts when the first page connects (`--start page`, the default: whoever
//! reviews an incident sees it from its start) or at once (`--start now`), and ends when the
//! recording has played (every pass with `--loop`) and no page is open, or on Ctrl-C.
//! Only the grey frame is recorded, so the page's edge and distance layers are absent.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use clap::ValueEnum;
use serde::Serialize;
use serde_json::Value;

use wavegate::station::wire::{FrameLayers, Hello, PersonEvent, encode_frame};
use wavegate::teleop::FrameKind;

use super::out::{errln, outln};
use super::progress::Progress;
use super::station::record::{Flow, Recording, Topic, decode_image};
use super::station::server::{PageEvent, PageServer};

/// Slowest and fastest playback.
const SPEEDS: std::ops::RangeInclusive<f64> = 0.01..=1000.0;

/// When playback starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Start {
    /// When the first page connects.
    Page,
    /// At once.
    Now,
}

/// Whether playback goes round.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Repeat {
    /// Once.
    Once,
    /// From the start again at the end, until Ctrl-C.
    Loop,
}

/// `wavegate replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recording (`wavegate station --record FILE.mcap`).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Serve the operator's page at HOST:PORT, for example 127.0.0.1:8080.
    #[arg(long, value_name = "HOST:PORT", value_parser = parse_address)]
    pub http: SocketAddr,
    /// Playback speed: 2 plays twice as fast, 0.5 at half speed (0.01 to 1000).
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    pub speed: f64,
    /// Play again from the start at the end, until Ctrl-C.
    #[arg(long = "loop")]
    pub repeat: bool,
    /// When to start: `page` (when the first page connects) or `now`.
    #[arg(long, value_enum, value_name = "WHEN", default_value_t = Start::Page)]
    pub start: Start,
}

fn parse_address(text: &str) -> Result<SocketAddr, String> {
    wavegate::teleop::resolve_address(text).map_err(|e| e.to_string())
}

/// How a replay ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ended {
    /// Played to the end and every page closed.
    End,
    /// Ctrl-C or SIGTERM.
    Interrupted,
}

/// What `wavegate replay` played (`--json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplaySummary {
    /// The recording.
    pub file: PathBuf,
    /// Frames published to the page (state and picture), over every pass.
    pub frames: u64,
    /// Person events published.
    pub events: u64,
    /// Recorded commands published (shown on the page; sent nowhere).
    pub commands: u64,
    /// Pictures without their state, or states without their picture (skipped).
    pub unpaired: u64,
    /// Passes played to their end.
    pub passes: u64,
    /// The recording's length, seconds of log time (first to last message played).
    pub recording_s: f64,
    /// Wall time from the first message played to the end, seconds.
    pub played_s: f64,
    /// The speed asked for.
    pub speed: f64,
    /// Why it ended.
    pub ended: Ended,
}

/// What wakes the player: a page's event, or the signal to stop.
pub(crate) enum Wake {
    Page(PageEvent),
    Stop,
}

/// Runs `wavegate replay`.
pub fn run(args: Args, json: bool) -> Result<ExitCode> {
    if !(args.speed.is_finite() && SPEEDS.contains(&args.speed)) {
        bail!(
            "--speed {}: expected a factor from {} to {}",
            args.speed,
            SPEEDS.start(),
            SPEEDS.end()
        );
    }
    let mut recording = Recording::open(&args.file)?;
    let hello = replay_hello(recording.hello());
    let (server, page_events) = PageServer::spawn(args.http, hello.clone())?;
    let (wake_tx, wake) = mpsc::channel();
    forward_page_events(page_events, wake_tx.clone())?;
    let stop = wake_tx.clone();
    ctrlc::set_handler(move || {
        let _ = stop.send(Wake::Stop);
    })
    .context("cannot catch Ctrl-C")?;
    errln!(
        "replay: {} frames of {} on http://{}/{}",
        recording.count(Topic::Image),
        args.file.display(),
        server.local_addr(),
        match args.start {
            Start::Page => " (starts when a page connects)",
            Start::Now => "",
        }
    );
    let options = PlayOptions {
        speed: args.speed,
        start: args.start,
        repeat: if args.repeat {
            Repeat::Loop
        } else {
            Repeat::Once
        },
    };
    let progress = Progress::new(recording.count(Topic::Image), "replay", "frames");
    let summary = play(
        &mut recording,
        &server,
        hello,
        &wake,
        options,
        Some(&progress),
    )?;
    progress.finish();
    if json {
        outln!("{}", serde_json::to_string(&summary)?);
    } else {
        outln!(
            "replay: {} frames, {} person events, {} commands in {:.1} s, {}",
            summary.frames,
            summary.events,
            summary.commands,
            summary.played_s,
            match summary.ended {
                Ended::End => "played to the end",
                Ended::Interrupted => "interrupted",
            }
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The page's hello for a replay: the recorded station's, as a replay that forwards
/// nothing; events are added as they are played.
fn replay_hello(recorded: Option<&Hello>) -> Hello {
    let mut hello = recorded.cloned().unwrap_or(Hello {
        schema_version: wavegate::SCHEMA_VERSION,
        mode: String::new(),
        width: 0,
        height: 0,
        max_linear: 0.0,
        max_angular: 0.0,
        assist: false,
        commands: false,
        gallery: false,
        d0: 0.0,
        units: "px".into(),
        events: Vec::new(),
    });
    hello.mode = "replay".into();
    hello.commands = false;
    hello.events.clear();
    hello
}

/// Forwards the page server's events into the player's one wake-up channel (so that the
/// player sleeps on a single receiver until the next message is due, a page acts, or
/// Ctrl-C).
pub(crate) fn forward_page_events(events: Receiver<PageEvent>, wake: Sender<Wake>) -> Result<()> {
    std::thread::Builder::new()
        .name("replay-pages".into())
        .spawn(move || {
            for e in events {
                if wake.send(Wake::Page(e)).is_err() {
                    break;
                }
            }
        })
        .context("cannot start the replay's page thread")?;
    Ok(())
}

/// How to play.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlayOptions {
    pub speed: f64,
    pub start: Start,
    pub repeat: Repeat,
}

/// The state waiting for its picture (they share a log time; the state is written first).
struct Pending {
    log_time: u64,
    text: Arc<str>,
    frame: u64,
    kind: FrameKind,
    arrived_unix_ms: f64,
}

/// The player's counters and clock.
struct Player<'a> {
    server: &'a PageServer,
    wake: &'a Receiver<Wake>,
    speed: f64,
    hello: Hello,
    pages: i64,
    /// This pass's first log time and the instant it was played at.
    origin: Option<(u64, Instant)>,
    first_played: Option<Instant>,
    log_span: (Option<u64>, u64),
    pending: Option<Pending>,
    frame_message: Vec<u8>,
    summary: ReplaySummary,
}

/// Whether the player goes on.
#[derive(PartialEq, Eq)]
enum Go {
    On,
    Stop,
}

impl Player<'_> {
    /// Handles what woke the player; `Go::Stop` on Ctrl-C.
    fn woken(&mut self, wake: Wake) -> Go {
        match wake {
            Wake::Stop => Go::Stop,
            Wake::Page(PageEvent::Connected { .. }) => {
                self.pages += 1;
                Go::On
            }
            Wake::Page(PageEvent::Closed { .. }) => {
                self.pages -= 1;
                Go::On
            }
            // A replay forwards nothing, and has no latency to measure.
            Wake::Page(PageEvent::Input { .. } | PageEvent::Painted { .. }) => Go::On,
        }
    }

    /// Waits for the first page (or Ctrl-C).
    fn wait_for_page(&mut self) -> Go {
        while self.pages <= 0 {
            match self.wake.recv() {
                Ok(w) => {
                    if self.woken(w) == Go::Stop {
                        return Go::Stop;
                    }
                }
                Err(_) => return Go::Stop,
            }
        }
        Go::On
    }

    /// Waits until no page is open (or Ctrl-C).
    fn wait_for_no_page(&mut self) -> Go {
        while self.pages > 0 {
            match self.wake.recv() {
                Ok(w) => {
                    if self.woken(w) == Go::Stop {
                        return Go::Stop;
                    }
                }
                Err(_) => return Go::Stop,
            }
        }
        Go::On
    }

    /// Sleeps until the message logged at `log_time` is due, handling page events meanwhile.
    fn until(&mut self, log_time: u64) -> Go {
        let (first, at) = *self
            .origin
            .get_or_insert_with(|| (log_time, Instant::now()));
        self.first_played.get_or_insert(at);
        let span = &mut self.log_span;
        span.0 = Some(span.0.map_or(log_time, |s| s.min(log_time)));
        span.1 = span.1.max(log_time);
        // A clock that went back plays at once.
        let offset = log_time.saturating_sub(first) as f64 / 1e9 / self.speed;
        let due = at + Duration::try_from_secs_f64(offset).unwrap_or(Duration::MAX / 2);
        loop {
            let now = Instant::now();
            let Some(wait) = due.checked_duration_since(now).filter(|w| !w.is_zero()) else {
                return Go::On;
            };
            match self.wake.recv_timeout(wait) {
                Ok(w) => {
                    if self.woken(w) == Go::Stop {
                        return Go::Stop;
                    }
                }
                Err(RecvTimeoutError::Timeout) => return Go::On,
                Err(RecvTimeoutError::Disconnected) => return Go::Stop,
            }
        }
    }

    fn state(&mut self, log_time: u64, data: &[u8]) -> Result<()> {
        if self.pending.take().is_some() {
            self.summary.unpaired += 1;
        }
        let text = std::str::from_utf8(data).map_err(|_| anyhow!("a state is not UTF-8"))?;
        let v: Value =
            serde_json::from_str(text).map_err(|e| anyhow!("a state is not JSON ({e})"))?;
        let frame = v["frame"]
            .as_u64()
            .ok_or_else(|| anyhow!("a state has no frame number"))?;
        let kind = match v["shown"].as_str() {
            Some("real") => FrameKind::Real,
            Some("concealed") => FrameKind::Concealed {
                lines: v["concealed_lines"]
                    .as_u64()
                    .and_then(|n| usize::try_from(n).ok())
                    .unwrap_or(0),
            },
            Some("predicted") => FrameKind::Predicted,
            _ => bail!("state of frame {frame}: `shown` is not real, concealed or predicted"),
        };
        self.pending = Some(Pending {
            log_time,
            text: Arc::from(text),
            frame,
            kind,
            arrived_unix_ms: v["arrived_unix_ms"].as_f64().unwrap_or(0.0),
        });
        Ok(())
    }

    fn image(&mut self, log_time: u64, data: &[u8], progress: Option<&Progress>) -> Result<()> {
        let Some(state) = self.pending.take().filter(|p| p.log_time == log_time) else {
            self.summary.unpaired += 1;
            return Ok(());
        };
        let grey = decode_image(data).with_context(|| format!("frame {}", state.frame))?;
        if (self.hello.width, self.hello.height) != grey.dims() {
            (self.hello.width, self.hello.height) = grey.dims();
            self.server.set_hello(self.hello.clone());
        }
        let layers = FrameLayers {
            frame: state.frame,
            kind: state.kind,
            arrived_unix_ms: state.arrived_unix_ms,
            grey: &grey,
            edges: None,
            distance: None,
        };
        encode_frame(&layers, &mut self.frame_message)
            .with_context(|| format!("frame {}", state.frame))?;
        self.server
            .publish_frame(state.text, Arc::from(self.frame_message.as_slice()));
        self.summary.frames += 1;
        if let Some(p) = progress {
            p.inc(1);
        }
        Ok(())
    }

    /// Publishes a recorded event or command as the page got it (`type` added).
    fn text(&mut self, topic: Topic, data: &[u8]) -> Result<()> {
        let (kind, what) = match topic {
            Topic::Event => ("event", "a person event"),
            _ => ("command", "a command"),
        };
        let mut v: Value =
            serde_json::from_slice(data).map_err(|e| anyhow!("{what} is not JSON ({e})"))?;
        let Value::Object(map) = &mut v else {
            bail!("{what} is not a JSON object");
        };
        map.insert("type".into(), Value::from(kind));
        if topic == Topic::Event {
            let event: PersonEvent =
                serde_json::from_slice(data).map_err(|e| anyhow!("{what}: {e}"))?;
            self.hello.events.push(event);
            self.server.set_hello(self.hello.clone());
            self.summary.events += 1;
        } else {
            self.summary.commands += 1;
        }
        self.server.publish_text(Arc::from(v.to_string()));
        Ok(())
    }
}

/// Plays `recording` into `server` until its end (every pass with [`Repeat::Loop`]) with no
/// page open, or until `wake` says stop.
pub(crate) fn play(
    recording: &mut Recording,
    server: &PageServer,
    hello: Hello,
    wake: &Receiver<Wake>,
    options: PlayOptions,
    progress: Option<&Progress>,
) -> Result<ReplaySummary> {
    let mut player = Player {
        server,
        wake,
        speed: options.speed,
        hello: hello.clone(),
        pages: 0,
        origin: None,
        first_played: None,
        log_span: (None, 0),
        pending: None,
        frame_message: Vec::new(),
        summary: ReplaySummary {
            file: recording.path().to_path_buf(),
            frames: 0,
            events: 0,
            commands: 0,
            unpaired: 0,
            passes: 0,
            recording_s: 0.0,
            played_s: 0.0,
            speed: options.speed,
            ended: Ended::End,
        },
    };
    let mut go = match options.start {
        Start::Page => player.wait_for_page(),
        Start::Now => Go::On,
    };
    let topics = [Topic::State, Topic::Image, Topic::Event, Topic::Command];
    while go == Go::On {
        player.origin = None;
        let shown = recording.path().display().to_string();
        recording
            .read(&topics, |m| {
                if player.until(m.log_time) == Go::Stop {
                    go = Go::Stop;
                    return Ok(Flow::Stop);
                }
                match m.topic {
                    Topic::State => player.state(m.log_time, m.data),
                    Topic::Image => player.image(m.log_time, m.data, progress),
                    _ => player.text(m.topic, m.data),
                }
                .with_context(|| format!("{shown}: corrupt recording"))?;
                Ok(Flow::Continue)
            })
            .map_err(|e| anyhow!("{e:#}"))?;
        if go == Go::Stop {
            break;
        }
        player.summary.passes += 1;
        if player.pending.take().is_some() {
            player.summary.unpaired += 1;
        }
        match options.repeat {
            Repeat::Once => {
                go = player.wait_for_no_page();
                break;
            }
            Repeat::Loop => {
                player.hello.events.clear();
                server.set_hello(player.hello.clone());
                if let Some(p) = progress {
                    p.set_position(0, recording.count(Topic::Image));
                }
            }
        }
    }
    let mut summary = player.summary;
    if go == Go::Stop {
        summary.ended = Ended::Interrupted;
    }
    if let (Some(start), end) = player.log_span {
        summary.recording_s = end.saturating_sub(start) as f64 / 1e9;
    }
    summary.played_s = player
        .first_played
        .map_or(0.0, |t| t.elapsed().as_secs_f64());
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use std::net::{Ipv4Addr, TcpStream};

    use tungstenite::client::IntoClientRequest;
    use tungstenite::{Message, WebSocket};
    use wavegate::station::wire::decode_frame;

    use super::super::station::record::tests::{grey, write_session};
    use super::*;

    type Client = WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

    fn connect(addr: SocketAddr) -> Client {
        let req = format!("ws://{addr}/ws")
            .into_client_request()
            .expect("a request");
        let stream = TcpStream::connect(addr).expect("connect");
        stream
            .set_read_timeout(Some(Duration::from_secs(20)))
            .expect("a timeout");
        let (ws, _) = tungstenite::client(req, tungstenite::stream::MaybeTlsStream::Plain(stream))
            .map_err(|e| format!("{e}"))
            .expect("a WebSocket");
        ws
    }

    #[test]
    fn a_replay_shows_the_page_what_was_recorded_in_order() {
        const FRAMES: u64 = 10;
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("session.mcap");
        write_session(&path, FRAMES, 40, 24);
        let mut recording = Recording::open(&path).expect("a recording");
        let hello = replay_hello(recording.hello());
        let (server, page_events) =
            PageServer::spawn(SocketAddr::from((Ipv4Addr::LOCALHOST, 0)), hello.clone())
                .expect("a free port on 127.0.0.1");
        let addr = server.local_addr();
        let (wake_tx, wake) = mpsc::channel();
        forward_page_events(page_events, wake_tx.clone()).expect("thread");
        let options = PlayOptions {
            speed: 4.0,
            start: Start::Page,
            repeat: Repeat::Once,
        };
        let player = std::thread::spawn(move || {
            let summary = play(&mut recording, &server, hello, &wake, options, None);
            drop(wake_tx);
            summary
        });
        let mut ws = connect(addr);
        let first = match ws.read().expect("the hello") {
            Message::Text(t) => serde_json::from_str::<Value>(t.as_str()).expect("JSON"),
            other => panic!("expected the hello, got {other:?}"),
        };
        assert_eq!(first["type"], "hello");
        assert_eq!(first["mode"], "replay");
        assert_eq!(first["commands"], false);
        assert_eq!(first["d0"], 40.0);
        let (mut frames, mut commands, mut events) = (Vec::new(), Vec::new(), 0);
        let mut last_state: Option<Value> = None;
        // The newest frame is never skipped, so frame FRAMES-1 comes; the texts are queued,
        // so every command comes.
        while frames.last() != Some(&(FRAMES - 1)) || commands.len() < FRAMES as usize {
            match ws.read().expect("a message") {
                Message::Text(t) => {
                    let v: Value = serde_json::from_str(t.as_str()).expect("JSON");
                    match v["type"].as_str() {
                        Some("state") => last_state = Some(v),
                        Some("command") => commands.push(v["seq"].as_u64().expect("seq")),
                        Some("event") => {
                            assert_eq!(v["what"], "nobody");
                            events += 1;
                        }
                        other => panic!("unexpected message {other:?}"),
                    }
                }
                Message::Binary(b) => {
                    let f = decode_frame(&b).expect("a frame message");
                    let state = last_state.take().expect("the state before its frame");
                    assert_eq!(state["frame"], f.frame);
                    assert_eq!(f.grey, grey(f.frame, 40, 24));
                    assert_eq!(f.edges, None);
                    assert_eq!(f.kind, if f.frame % 3 == 1 { 1 } else { 0 });
                    assert!(frames.last().is_none_or(|&l| l < f.frame));
                    frames.push(f.frame);
                }
                _ => {}
            }
        }
        assert_eq!(commands, (0..FRAMES).collect::<Vec<_>>());
        assert_eq!(events, 1);
        // A page that connects now gets the hello with the event played so far.
        let mut late = connect(addr);
        match late.read().expect("the hello") {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(t.as_str()).expect("JSON");
                assert_eq!(v["events"].as_array().map(Vec::len), Some(1));
                assert_eq!(v["width"], 40);
            }
            other => panic!("expected the hello, got {other:?}"),
        }
        // Closing both pages ends the replay.
        ws.close(None).expect("close");
        late.close(None).expect("close");
        while ws.read().is_ok() {}
        while late.read().is_ok() {}
        let summary = player.join().expect("the player").expect("a whole replay");
        assert_eq!(summary.frames, FRAMES);
        assert_eq!(summary.commands, FRAMES);
        assert_eq!(summary.events, 1);
        assert_eq!(summary.unpaired, 0);
        assert_eq!(summary.passes, 1);
        assert_eq!(summary.ended, Ended::End);
        eprintln!("the page got {} of {FRAMES} frames", frames.len());
    }
}
