//! `wavegate station`: the operator's station. The robot's video comes in on the RTP link,
//! the HRI step runs on each shown frame, the operator's page (served here) shows the scene
//! and the force and sends the operator's commands, which go to the robot as datagrams.
//!
//! Threads: the receiver reads the socket ([`BackgroundReceiver`]); this thread steps each
//! newest frame ([`Station`]) and publishes it to the page server ([`server::PageServer`],
//! a thread per page) and the recorder ([`record::Recorder`], a thread of its own); the
//! command thread takes the pages' inputs and runs the [`CommandGate`] (dead-man,
//! watchdogs, shared control), so that a frame step never delays a command.

#[cfg(feature = "foxglove")]
pub mod foxglove;
pub mod record;
#[cfg(feature = "ros2")]
mod ros2;
pub mod server;

use std::collections::VecDeque;
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, bail};
use serde::Serialize;
use wavegate::SCHEMA_VERSION;
use wavegate::hri::link::LinkGuard;
use wavegate::hri::{FrameInfo, Hri};
use wavegate::plane::Plane;
use wavegate::predict::{Predictor, WaveletOptions, WaveletPredictor};
use wavegate::station::command::{CommandDatagram, CommandReason, OperatorInput};
use wavegate::station::wire::{FrameLayers, Hello, PersonEvent, encode_frame, tagged};
use wavegate::station::{
    CommandGate, FrameCounts, GateCounts, GateOptions, Station, StationFrame, StationInput,
};
use wavegate::teleop::{
    BackgroundReceiver, Geometry, JitterOptions, PacketCounts, ReceiverOptions, Wait,
};

use super::hri::RtpClock;
use super::out::{errln, outln};
use record::Recorder;
use server::{PageEvent, PageServer};

/// Arguments of `wavegate station`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Open the page at http://ADDR (from --http) in a browser on this \
    machine. It shows the live frame (REAL, CONCEALED n lines, PREDICTED, LINK LOST), the \
    overlays (obstacle edges, distance field, nearest obstacle, scan rays, force arrow, face \
    box with the name or UNKNOWN), the force gauge, the link and the person panels.\n\n\
    Driving: hold Shift (the enable, a dead-man control) and use the arrows or WASD; a \
    gamepad's left stick with its right shoulder button held. Space stops. Commands go to \
    --cmd-to as one JSON datagram each: {\"schema_version\":1,\"seq\":N,\"time\":S,\
    \"linear\":M_S,\"angular\":RAD_S,\"stop\":BOOL,\"reason\":\"drive\"|\"released\"|\
    \"page-closed\"|\"operator-silent\"|\"link-lost\"|\"invalid-input\"|\"shutdown\",\"assist\":F,\
    \"operator_seq\":N|null} (linear forward in m/s, angular counter-clockwise in rad/s, \
    as a geometry_msgs/Twist). A stop is sent at once when the enable is released, the page \
    closes or falls silent for --input-timeout, no frame arrives for --link-timeout, or the \
    station stops (Ctrl-C, SIGTERM); then nothing until the operator drives again, after \
    releasing and pressing the enable.\n\n\
    Shared control (--assist on, the default, needs --heading): the part of the commanded \
    motion toward the nearest obstacle is scaled by 1 - force/full scale, so it reaches \
    zero at full-scale force; turning is never scaled.\n\n\
    Without --gallery nobody is identified (obstacles and force only)."
)]
pub struct Args {
    /// Receive the robot's RTP/RFC 4175 stream (`wavegate teleop send`, GStreamer) here.
    #[arg(long, value_name = "ADDR:PORT")]
    pub listen: SocketAddr,
    /// Frame size of the stream, when known (default: learned from the packets).
    #[arg(long, value_name = "WxH", value_parser = super::teleop::parse_size, conflicts_with = "sdp")]
    pub size: Option<Geometry>,
    /// The session description (`teleop send --sdp`, ffmpeg): size, sampling, payload type.
    #[arg(long, value_name = "FILE")]
    pub sdp: Option<PathBuf>,
    /// RTP payload type (without --sdp).
    #[arg(long, value_name = "PT", default_value_t = 96, value_parser = clap::value_parser!(u8).range(0..=127))]
    pub payload_type: u8,
    /// Playout delay in milliseconds.
    #[arg(long, value_name = "MS", default_value = "60", value_parser = clap::value_parser!(u64).range(0..=60_000))]
    pub deadline: u64,
    /// The sender's frame rate, when known (default: learned from the stream).
    #[arg(long, value_name = "FPS")]
    pub fps: Option<f32>,
    /// Gallery directory (enrolled from whole frames): identify who stands in front.
    #[arg(long, value_name = "DIR")]
    pub gallery: Option<PathBuf>,
    /// File holding the gallery key (default: the WAVEGATE_KEY environment variable).
    #[arg(long, value_name = "FILE", requires = "gallery")]
    pub key_file: Option<PathBuf>,
    /// Audit log (default: DIR/audit.log of the gallery).
    #[arg(long, value_name = "FILE", requires = "gallery")]
    pub audit: Option<PathBuf>,
    /// Smallest face side searched, in pixels (default 80).
    #[arg(long, value_name = "PX", requires = "gallery", value_parser = clap::value_parser!(u32).range(1..))]
    pub min_face: Option<u32>,
    /// The robot in the image: --robot X,Y[,R] or --footprint X1,Y1,..., and --heading.
    #[command(flatten)]
    pub robot: super::footprint::FootprintArgs,
    /// Serve the operator's page here (HTTP and its WebSocket at /ws).
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8080")]
    pub http: SocketAddr,
    /// Send the operator's commands to the robot here (one JSON datagram each). Without it
    /// the page shows the commands but nothing is sent.
    #[arg(long, value_name = "HOST:PORT", value_parser = super::teleop::parse_address)]
    pub cmd_to: Option<SocketAddr>,
    /// Shared control: slow the motion toward the nearest obstacle as the force grows.
    #[arg(long, value_name = "on|off", default_value = "on", value_parser = ["on", "off"])]
    pub assist: String,
    /// Largest forward speed sent, m/s.
    #[arg(long, value_name = "M_S", default_value = "0.5")]
    pub max_linear: f32,
    /// Largest turn rate sent, rad/s.
    #[arg(long, value_name = "RAD_S", default_value = "1.0")]
    pub max_angular: f32,
    /// Stop when the driving page sends nothing for this long (it sends every 50 ms while
    /// the enable is held).
    #[arg(long, value_name = "MS", default_value = "250", value_parser = clap::value_parser!(u64).range(1..=60_000))]
    pub input_timeout: u64,
    /// Stop when no frame arrives for this long (predicted frames do not count).
    #[arg(long, value_name = "MS", default_value = "300", value_parser = clap::value_parser!(u64).range(1..=60_000))]
    pub link_timeout: u64,
    /// Record the session as MCAP (frames, scan, force, person, link, commands).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Serve the session's channels live to Foxglove here (its WebSocket protocol,
    /// `foxglove.sdk.v1`): the recording's channels, as they happen.
    #[cfg(feature = "foxglove")]
    #[arg(long, value_name = "ADDR:PORT")]
    pub foxglove: Option<SocketAddr>,
    /// Stop after this many frames (default: run until Ctrl-C or SIGTERM).
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    /// Stop after this many milliseconds without a packet (default: wait for the robot for
    /// ever; at most a day).
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..=86_400_000))]
    pub idle: Option<u64>,
    /// Frames the identity is smoothed over.
    #[arg(long, value_name = "N", default_value = "5")]
    pub window: usize,
    /// Votes in the window an id needs to be the answer.
    #[arg(long, value_name = "N", default_value = "3")]
    pub votes: usize,
    /// ROS 2: the commands also as `cmd_vel`, the force as a wrench.
    #[command(flatten)]
    pub ros2: super::ros2::Ros2Args,
    #[command(flatten)]
    pub ros2_topics: super::ros2::StationTopics,
}

/// The checks of the options that need no file or socket.
pub(super) fn check(args: &Args) -> anyhow::Result<()> {
    args.robot.footprint()?;
    let heading = args.robot.heading()?;
    if args.assist == "on" && heading.is_none() {
        bail!(
            "--assist on needs --heading DEG (the robot's forward direction in the image) to \
             know which motion is toward an obstacle; or pass --assist off"
        );
    }
    if let Some(fps) = args.fps.filter(|f| !(0.1..=1000.0).contains(f)) {
        bail!("--fps {fps}: expected a frame rate from 0.1 to 1000");
    }
    for (flag, v, top) in [
        ("--max-linear", args.max_linear, 10.0),
        ("--max-angular", args.max_angular, 20.0),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= top) {
            bail!("{flag} {v}: expected a speed above 0 and at most {top}");
        }
    }
    super::hri::check_window(args.window, args.votes)?;
    args.ros2.check(heading.is_some())?;
    Ok(())
}

/// The lock of a mutex whose holder panicked: the state is plain data, still usable.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Milliseconds since the Unix epoch of the instant `at`.
fn unix_ms(at: Instant) -> f64 {
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default()
        .as_secs_f64()
        * 1e3;
    now - Instant::now().saturating_duration_since(at).as_secs_f64() * 1e3
}

/// Median and 99th percentile of samples, in ms.
#[derive(Debug, Default, Serialize)]
struct Spread {
    samples: usize,
    median_ms: Option<f64>,
    p99_ms: Option<f64>,
    max_ms: Option<f64>,
}

fn spread(samples: &[f64]) -> Spread {
    let mut s: Vec<f64> = samples.iter().copied().filter(|v| v.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    let at = |q: f64| {
        s.get(((s.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    Spread {
        samples: s.len(),
        median_ms: at(0.5),
        p99_ms: at(0.99),
        max_ms: s.last().copied(),
    }
}

/// Where the session is logged as it happens: the recording, the Foxglove server (both
/// through [`record::FeedLog`]). Each call copies what it needs and returns (the writing is
/// on a thread of its own).
trait SessionLog: Send + Sync {
    fn frame(&self, t: SystemTime, grey: &Plane<u8>, state: &StationFrame);
    fn command(&self, t: SystemTime, command: &CommandDatagram);
    fn input(&self, t: SystemTime, input: &OperatorInput);
    fn event(&self, t: SystemTime, event: &PersonEvent);
}

/// What the command half shares with the frame half: the gate, the socket to the robot,
/// and where each datagram is echoed (the pages, the recording).
struct Commands {
    gate: Mutex<CommandGate>,
    socket: Option<(UdpSocket, SocketAddr)>,
    server: Arc<PageServer>,
    logs: Vec<Arc<dyn SessionLog>>,
    started: Instant,
    /// Key press (the input's page time) to datagram sent, ms.
    latency: Mutex<Vec<f64>>,
    send_errors: Mutex<u64>,
}

impl Commands {
    fn now(&self) -> Duration {
        self.started.elapsed()
    }

    /// Sends one datagram to the robot and echoes it to the pages and the recording.
    fn send(&self, datagram: &CommandDatagram, input_unix_ms: Option<f64>) {
        let Ok(json) = serde_json::to_string(datagram) else {
            return;
        };
        if let Some((socket, to)) = &self.socket
            && socket.send_to(json.as_bytes(), to).is_err()
        {
            *lock(&self.send_errors) += 1;
        }
        if let Some(t) = input_unix_ms {
            lock(&self.latency).push(unix_ms(Instant::now()) - t);
        }
        self.server
            .publish_text(Arc::from(tagged("command", &json)));
        for log in &self.logs {
            log.command(SystemTime::now(), datagram);
        }
    }

    /// The command thread: page inputs in, the gate's datagrams out, the watchdogs on time.
    fn run(&self, events: &Receiver<PageEvent>, stop: &AtomicBool, painted: &Painted) {
        while !stop.load(Ordering::Relaxed) {
            let wait = lock(&self.gate)
                .next_deadline()
                .map_or(Duration::from_millis(50), |d| d.saturating_sub(self.now()))
                .min(Duration::from_millis(50));
            let event = match events.recv_timeout(wait) {
                Ok(e) => Some(e),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => break,
            };
            let now = self.now();
            match event {
                Some(PageEvent::Input { page, input }) => {
                    for log in &self.logs {
                        log.input(SystemTime::now(), &input);
                    }
                    self.decide(|g| g.input(page, &input, now), Some(input.t));
                }
                Some(PageEvent::Closed { page }) => self.decide(|g| g.page_closed(page, now), None),
                Some(PageEvent::Painted { frame, t, .. }) => {
                    painted.painted(frame, t);
                    self.decide(|g| g.tick(now), None);
                }
                Some(PageEvent::Connected { .. }) | None => self.decide(|g| g.tick(now), None),
            }
        }
    }

    /// Asks the gate and sends what it says while holding it, so that datagrams leave in
    /// the order the gate numbered them (a drive decided just before the shutdown stop
    /// cannot follow it).
    fn decide(
        &self,
        ask: impl FnOnce(&mut CommandGate) -> Option<CommandDatagram>,
        input_unix_ms: Option<f64>,
    ) {
        let mut gate = lock(&self.gate);
        if let Some(d) = ask(&mut gate) {
            self.send(
                &d,
                input_unix_ms.filter(|_| d.reason == CommandReason::Drive),
            );
        }
    }
}

/// The frames' arrival times and the pages' paint reports: the station's added latency.
#[derive(Default)]
struct Painted {
    /// (frame, when its last packet arrived in Unix ms), the last few hundred.
    arrived: Mutex<VecDeque<(u64, f64)>>,
    /// Last packet in → painted, ms.
    latency: Mutex<Vec<f64>>,
}

impl Painted {
    fn arrived(&self, frame: u64, unix_ms: f64) {
        let mut a = lock(&self.arrived);
        if a.len() == 512 {
            a.pop_front();
        }
        a.push_back((frame, unix_ms));
    }

    fn painted(&self, frame: u64, t: f64) {
        let arrived = lock(&self.arrived)
            .iter()
            .rev()
            .find(|(f, _)| *f == frame)
            .map(|(_, a)| *a);
        if let Some(a) = arrived {
            lock(&self.latency).push(t - a);
        }
    }
}

/// The summary printed when the station stops.
#[derive(Debug, Serialize)]
struct Summary {
    schema_version: u32,
    http: SocketAddr,
    listen: SocketAddr,
    frames: FrameCounts,
    packets: PacketCounts,
    commands: GateCounts,
    command_send_errors: u64,
    /// The HRI step per frame on the station thread.
    step: Spread,
    /// Last packet of a frame in → painted by a page.
    paint_latency: Spread,
    /// The page read the input → the datagram left.
    command_latency: Spread,
    recording: Option<record::RecordSummary>,
    #[cfg(feature = "foxglove")]
    foxglove: Option<foxglove::FoxgloveSummary>,
    /// Page messages the server ignored (malformed, unknown).
    page_messages_ignored: u64,
    stopped_by: &'static str,
}

/// What the station says when it is ready: where its page is (a test binds port 0).
#[derive(Debug, Serialize)]
struct Ready {
    schema_version: u32,
    http: SocketAddr,
    page: String,
    listen: SocketAddr,
    cmd_to: Option<SocketAddr>,
    /// The ROS 2 node with --ros2.
    #[serde(skip_serializing_if = "Option::is_none")]
    ros2: Option<super::ros2::StationNode>,
    /// Where the Foxglove server listens with --foxglove (the bound port, for port 0).
    #[cfg(feature = "foxglove")]
    #[serde(skip_serializing_if = "Option::is_none")]
    foxglove: Option<SocketAddr>,
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    check(&args)?;
    let footprint = args.robot.footprint()?;
    let heading = args.robot.heading()?;
    let checkpoint = super::hri::checkpoint_from_args(
        args.gallery.as_deref(),
        args.key_file.as_deref(),
        args.audit.as_deref(),
        args.min_face,
    )?;
    let fps = args.fps.unwrap_or(30.0);
    let hri_options = super::hri::hri_options(fps, heading, args.window, args.votes);
    let gate = CommandGate::new(GateOptions {
        input_timeout: Duration::from_millis(args.input_timeout),
        link_timeout: Duration::from_millis(args.link_timeout),
        max_linear: args.max_linear,
        max_angular: args.max_angular,
        assist: args.assist == "on",
        // A robot obeys only a seq above the last one it obeyed: a restarted station starts
        // above its previous run.
        first_seq: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(1, |d| u64::try_from(d.as_micros()).unwrap_or(1)),
    })?;

    let sdp = match &args.sdp {
        Some(path) => Some(wavegate::teleop::sdp::read(path).context("--sdp")?),
        None => None,
    };
    let predictor = WaveletPredictor::new(WaveletOptions::default())?;
    let receiver_options = ReceiverOptions {
        jitter: JitterOptions {
            deadline: Duration::from_millis(args.deadline),
            geometry: sdp.map(|s| s.geometry).or(args.size),
            payload_type: sdp.map_or(args.payload_type, |s| s.payload_type),
            frame_period: args
                .fps
                .map(|f| wavegate::teleop::frame_period_ticks(f64::from(f))),
            history: predictor.history_len().max(1),
            ..Default::default()
        },
        idle: Duration::from_millis(args.idle.unwrap_or(86_400_000)),
        wait: None,
    };
    let mut hello = Hello {
        schema_version: SCHEMA_VERSION,
        mode: "live".into(),
        width: 0,
        height: 0,
        max_linear: args.max_linear,
        max_angular: args.max_angular,
        assist: args.assist == "on",
        commands: args.cmd_to.is_some() || args.ros2.ros2,
        gallery: checkpoint.is_some(),
        d0: hri_options.obstacles.force.influence,
        units: "px".into(),
        events: Vec::new(),
    };
    let (server, events) = PageServer::spawn(args.http, hello.clone())
        .with_context(|| format!("--http {}", args.http))?;
    let server = Arc::new(server);
    let socket = match args.cmd_to {
        Some(to) => {
            let bind: SocketAddr = if to.is_ipv4() {
                "0.0.0.0:0".parse()?
            } else {
                "[::]:0".parse()?
            };
            Some((UdpSocket::bind(bind).context("command socket")?, to))
        }
        None => None,
    };
    let recorder = match &args.record {
        Some(path) => Some(Arc::new(
            Recorder::create(path, &hello)
                .with_context(|| format!("--record {}", path.display()))?,
        )),
        None => None,
    };
    #[cfg(feature = "foxglove")]
    let foxglove = match args.foxglove {
        Some(addr) => Some(Arc::new(
            foxglove::FoxgloveServer::start(addr).with_context(|| format!("--foxglove {addr}"))?,
        )),
        None => None,
    };
    let mut logs: Vec<Arc<dyn SessionLog>> = Vec::new();
    if let Some(r) = &recorder {
        logs.push(Arc::clone(r) as Arc<dyn SessionLog>);
    }
    #[cfg(feature = "foxglove")]
    if let Some(f) = &foxglove {
        logs.push(Arc::clone(f) as Arc<dyn SessionLog>);
    }
    #[cfg(feature = "ros2")]
    let ros = match args.ros2.ros2 {
        true => Some(Arc::new(ros2::RosBridge::start(
            &args.ros2,
            &args.ros2_topics,
        )?)),
        false => None,
    };
    #[cfg(feature = "ros2")]
    if let Some(r) = &ros {
        logs.push(Arc::clone(r) as Arc<dyn SessionLog>);
    }
    let receiver = BackgroundReceiver::spawn(args.listen, receiver_options, predictor)
        .with_context(|| format!("--listen {}", args.listen))?;

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("cannot catch Ctrl-C and SIGTERM")?;
    }
    let commands = Arc::new(Commands {
        gate: Mutex::new(gate),
        socket,
        server: Arc::clone(&server),
        logs: logs.clone(),
        started: Instant::now(),
        latency: Mutex::new(Vec::new()),
        send_errors: Mutex::new(0),
    });
    let painted = Arc::new(Painted::default());
    let command_thread = {
        let (commands, stop, painted) = (
            Arc::clone(&commands),
            Arc::clone(&stop),
            Arc::clone(&painted),
        );
        std::thread::Builder::new()
            .name("wavegate-commands".into())
            .spawn(move || commands.run(&events, &stop, &painted))
            .context("cannot start the command thread")?
    };

    let http = server.local_addr();
    let ready = Ready {
        schema_version: SCHEMA_VERSION,
        http,
        page: format!("http://{http}/"),
        listen: receiver.local_addr(),
        cmd_to: args.cmd_to,
        #[cfg(feature = "ros2")]
        ros2: ros.as_ref().map(|r| r.described().clone()),
        #[cfg(not(feature = "ros2"))]
        ros2: None,
        #[cfg(feature = "foxglove")]
        foxglove: foxglove.as_ref().map(|f| f.local_addr()),
    };
    if json {
        outln!("{}", serde_json::to_string(&ready)?);
    } else {
        errln!(
            "wavegate station: the operator's page is at http://{http}/ ; receiving on {}{}",
            ready.listen,
            args.cmd_to.map_or_else(
                || ", commands go nowhere (no --cmd-to)".into(),
                |to| format!(", commands to {to}")
            )
        );
    }

    let mut station: Option<Station> = None;
    let mut pending_hri = Some((checkpoint, footprint, hri_options));
    let mut clock = RtpClock::new(fps);
    let mut steps = Vec::new();
    let mut message = Vec::new();
    let mut stopped_by = "signal";
    let limit = args.count.unwrap_or(u64::MAX);
    let mut shown = 0u64;
    let result: anyhow::Result<()> = (|| {
        while !stop.load(Ordering::Relaxed) {
            if shown >= limit {
                stopped_by = "count";
                break;
            }
            let live = match receiver
                .next_frame_until(Some(Instant::now() + Duration::from_millis(100)))?
            {
                Wait::Frame(f) => f,
                Wait::TimedOut => continue,
                Wait::Ended => {
                    stopped_by = "idle";
                    break;
                }
            };
            if station.is_none() {
                let Some((checkpoint, footprint, options)) = pending_hri.take() else {
                    bail!("internal: the station lost its settings");
                };
                let (w, h) = live.frame.dims();
                let hri = match checkpoint {
                    Some(c) => Hri::new(c, &footprint, w, h, &options),
                    None => Hri::without_gallery(&footprint, w, h, &options),
                }
                .with_context(|| format!("the stream's frames are {w}x{h}"))?;
                hello.width = w;
                hello.height = h;
                server.set_hello(hello.clone());
                station = Some(Station::new(hri));
            }
            let Some(st) = station.as_mut() else {
                bail!("internal: the station was not set up");
            };
            let arrived_unix_ms = live.arrived.map(unix_ms);
            let info = FrameInfo {
                index: live.index,
                kind: live.kind,
                time: clock.time(live.timestamp),
            };
            let started = Instant::now();
            let step = st.step(StationInput {
                frame: &live.frame,
                info,
                packets: receiver.counts(),
                on_time: live.on_time,
                missed: live.missed,
                latency: live.latency,
                arrived_unix_ms,
            })?;
            if LinkGuard::arrived(live.kind, live.frame.height()) {
                lock(&commands.gate).frame_arrived(
                    commands.now(),
                    step.state.hri.force,
                    st.max_force(),
                );
            }
            if let Some(a) = arrived_unix_ms {
                painted.arrived(live.index, a);
            }
            let layers = st.layers();
            encode_frame(
                &FrameLayers {
                    frame: live.index,
                    kind: live.kind,
                    arrived_unix_ms: arrived_unix_ms.unwrap_or(0.0),
                    grey: &live.frame,
                    edges: layers.map(|l| l.0),
                    distance: layers.map(|l| l.1),
                },
                &mut message,
            )?;
            let state = serde_json::to_string(&step.state)?;
            server.publish_frame(Arc::from(state), Arc::from(message.as_slice()));
            if let Some(event) = &step.event {
                let json = serde_json::to_string(event)?;
                server.publish_text(Arc::from(tagged("event", &json)));
                hello.events = st.events().to_vec();
                server.set_hello(hello.clone());
            }
            for log in &logs {
                log.frame(SystemTime::now(), &live.frame, &step.state);
                if let Some(event) = &step.event {
                    log.event(SystemTime::now(), event);
                }
            }
            steps.push(started.elapsed().as_secs_f64() * 1e3);
            shown += 1;
        }
        Ok(())
    })();

    // Whatever ended the loop, the robot gets a stop at once, then nothing.
    stop.store(true, Ordering::Relaxed);
    let now = commands.now();
    commands.decide(|g| Some(g.shutdown(now)), None);
    if command_thread.join().is_err() {
        errln!("wavegate station: the command thread failed");
    }
    // The command thread is gone: the logs' last holders are here.
    let gate_counts = lock(&commands.gate).counts();
    let send_errors = *lock(&commands.send_errors);
    let command_latency = spread(&lock(&commands.latency));
    drop(commands);
    drop(logs);
    #[cfg(feature = "foxglove")]
    let foxglove = match foxglove.map(Arc::try_unwrap) {
        Some(Ok(f)) => Some(f.stop()?),
        Some(Err(_)) => bail!("internal: the Foxglove server is still shared"),
        None => None,
    };
    let recording = match recorder {
        Some(r) => match Arc::try_unwrap(r) {
            Ok(r) => Some(r.finish()?),
            Err(_) => bail!("internal: the recorder is still shared"),
        },
        None => None,
    };
    result?;
    if shown == 0 && stopped_by == "idle" {
        bail!(
            "no frame came on {}{}",
            args.listen,
            receiver
                .refusal_summary()
                .map_or_else(String::new, |r| format!(": {r}"))
        );
    }
    let summary = Summary {
        schema_version: SCHEMA_VERSION,
        http,
        listen: ready.listen,
        frames: station.as_ref().map(Station::counts).unwrap_or_default(),
        packets: receiver.counts(),
        commands: gate_counts,
        command_send_errors: send_errors,
        step: spread(&steps),
        paint_latency: spread(&lock(&painted.latency)),
        command_latency,
        recording,
        #[cfg(feature = "foxglove")]
        foxglove,
        page_messages_ignored: server.ignored_messages(),
        stopped_by,
    };
    if json {
        outln!("{}", serde_json::to_string(&summary)?);
    } else {
        outln!("{}", text(&summary));
    }
    Ok(ExitCode::SUCCESS)
}

fn text(s: &Summary) -> String {
    let ms = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.1}"));
    format!(
        "station stopped ({}): {} frames ({} real, {} concealed, {} predicted, {} skipped); \
         step median {} ms, p99 {} ms; paint latency median {} ms, p99 {} ms ({} reports); \
         command latency median {} ms ({} commands)",
        s.stopped_by,
        s.frames.shown,
        s.frames.real,
        s.frames.concealed,
        s.frames.predicted,
        s.frames.skipped,
        ms(s.step.median_ms),
        ms(s.step.p99_ms),
        ms(s.paint_latency.median_ms),
        ms(s.paint_latency.p99_ms),
        s.paint_latency.samples,
        ms(s.command_latency.median_ms),
        s.command_latency.samples,
    )
}
