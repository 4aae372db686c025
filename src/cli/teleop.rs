//! `wavegate teleop send|relay|view`: the teleoperation video link over real UDP (RTP with
//! the RFC 4175 uncompressed payload), a lossy relay, and the concealing viewer.

use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use wavegate::imageio::{Limits, read_grey_sequence, write_png_grey};
use wavegate::predict::{Method, Predictor};
use wavegate::station::WatchdogCounts;
use wavegate::teleop::{
    ConcealOptions, DEFAULT_PACE, Fill, Geometry, JitterOptions, LineOrder, LossOptions, MaxSize,
    Playout, Receiver, ReceiverOptions, Relay, RelayOptions, Sampling, SenderOptions, ViewStats,
    bind_udp, send, session_description,
};

/// The three ends of the link.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Send a directory of frames as an RTP/RFC 4175 stream, paced in real time.
    Send(SendArgs),
    /// Forward a stream through a lossy, delaying network (seeded, reproducible).
    Relay(RelayArgs),
    /// Receive a stream, show one frame per deadline, conceal what is missing.
    View(ViewArgs),
}

/// Arguments of `wavegate teleop send`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Frames are the PNG and PGM files of --dir in name order, all one \
    size with an even width (and an even height for 4:2:0). They travel as YCbCr-4:2:0 \
    (default) or YCbCr-4:2:2 (--sampling) 8-bit with neutral chroma, scan lines packed into \
    packets of at most 1400 bytes, 90 kHz timestamps, marker bit on the last packet of a \
    frame, payload type 96, the packets of a frame spread over --pace of the frame period. \
    --sdp writes the session description (RFC 4566 with RFC 4175's fmtp line) before the \
    first packet; with --count 0 it only writes it. ffmpeg opens it with \
    -protocol_whitelist file,udp,rtp -i FILE (for --sampling 4:2:2), and so does \
    `wavegate teleop view --sdp FILE`. GStreamer receives the stream with \
    udpsrc caps=\"application/x-rtp,media=video,clock-rate=90000,encoding-name=RAW,\
    sampling=YCbCr-4:2:0,depth=(string)8,width=(string)W,height=(string)H,payload=96\" ! \
    rtpvrawdepay (sampling=YCbCr-4:2:2 for 4:2:2). A receiver's socket buffer matters \
    less with the packets paced; GStreamer's default udpsrc takes CIF at 30 fps paced.\n\n\
    4:2:0 is the default because a receiver without a session description cannot tell the \
    sampling from the packets and ours assume 4:2:0, and it is a quarter fewer bytes; choose \
    4:2:2 for ffmpeg and most RFC 4175 equipment (and for odd heights), with --sdp to tell \
    the receiver.\n\n\
    The stand-in robot (--cmd-listen ADDR:PORT): while it sends, a thread receives the \
    operator's station's velocity commands on ADDR:PORT, one JSON object per UDP datagram \
    of at most 1024 bytes: {\"schema_version\":1,\"seq\":42,\"time\":12.345,\"linear\":0.3,\
    \"angular\":0.0,\"stop\":false,\"reason\":\"drive\",\"assist\":0.8,\"operator_seq\":311} \
    (linear m/s forward, angular rad/s counter-clockwise, the robot's base frame of REP 103; \
    time in seconds since the station started; reason drive, released, page-closed, \
    operator-silent, link-lost, invalid-input or shutdown; assist the factor shared control \
    applied; operator_seq the operator input it answers, or null). A datagram is obeyed when \
    its schema_version is 1, its numbers are finite and its seq is above the last one \
    obeyed (UDP reorders); a stop is obeyed as zero velocity whatever it carries. Others \
    are refused: counted, one line on stderr for the first of each kind (too-long, \
    not-json, schema, non-finite, stale), and in the summary. The watchdog: when the robot \
    is moving (the last command obeyed was a drive with a nonzero velocity) and no command \
    is obeyed for --cmd-timeout ms, it stops, once, until the next command.\n\n\
    Output on stdout: with --cmd-listen, one JSON line per command obeyed, per watchdog \
    stop and a last stop when sending ends: the datagram's fields after \
    {\"type\":\"command\"} (a watchdog stop has reason watchdog, the last one shutdown; both \
    carry the last seq obeyed, 0 if none, and the time in seconds since teleop send \
    started). Then one summary: a text line, or with --json {\"type\":\"summary\",\"frames\":N,\
    \"packets\":N,\"bytes\":N,\"late_frames\":N,\"seconds\":S} and, with --cmd-listen, \
    \"commands\":{\"datagrams\":N,\"drives\":N,\"stops\":N,\"watchdog_stops\":N,\
    \"refused\":{\"too_long\":N,\"not_json\":N,\"schema\":N,\"non_finite\":N,\"stale\":N}}."
)]
pub struct SendArgs {
    /// Directory of frames (PNG or PGM, name order).
    #[arg(long, value_name = "FRAMES")]
    pub dir: PathBuf,
    /// Destination HOST:PORT, for example 127.0.0.1:5004 or robot.local:5004.
    #[arg(long, value_name = "HOST:PORT", value_parser = parse_address)]
    pub to: SocketAddr,
    /// Chroma sampling on the wire: 4:2:0 or 4:2:2 (RFC 4175 YCbCr-4:2:0 / YCbCr-4:2:2).
    #[arg(long, value_name = "S", default_value = "4:2:0", value_parser = parse_sampling)]
    pub sampling: Sampling,
    /// Spread the packets of a frame evenly over this share of the frame period (0: back to
    /// back, which overflows a default receive buffer).
    #[arg(long, value_name = "FRACTION", default_value_t = DEFAULT_PACE)]
    pub pace: f64,
    /// Write the stream's session description (SDP) to this file before sending.
    #[arg(long, value_name = "FILE")]
    pub sdp: Option<PathBuf>,
    /// Frames per second (pace and timestamp step).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Frames to send (the sequence repeats when shorter); default: each frame once.
    #[arg(long, value_name = "N")]
    pub count: Option<usize>,
    /// Send even and odd line pairs in separate packets, so that a lost packet leaves lines
    /// whose neighbours arrived.
    #[arg(long)]
    pub interleave: bool,
    /// RTP payload type (dynamic types are 96 to 127; GStreamer's default is 96).
    #[arg(long, value_name = "PT", default_value_t = 96, value_parser = clap::value_parser!(u8).range(0..=127))]
    pub payload_type: u8,
    /// Largest RTP packet in bytes (header included).
    #[arg(long, default_value_t = 1400)]
    pub mtu: usize,
    /// Act as the robot: receive the station's command datagrams on ADDR:PORT while sending
    /// and print each one obeyed (see below).
    #[arg(long, value_name = "ADDR:PORT", value_parser = parse_address)]
    pub cmd_listen: Option<SocketAddr>,
    /// The robot's watchdog: stop when moving and no command came for this many ms.
    #[arg(long, value_name = "MS", default_value_t = 300, requires = "cmd_listen",
          value_parser = clap::value_parser!(u64).range(1..=60_000))]
    pub cmd_timeout: u64,
}

/// Arguments of `wavegate teleop relay`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Loss follows a two-state Gilbert-Elliott chain with mean burst \
    length --burst packets (independent Bernoulli losses when --burst is 1); the same \
    --seed gives the same losses for the same packets. Each packet is delayed by --delay \
    plus a uniform draw in [-jitter, +jitter] ms, so packets may be reordered. The relay \
    runs until interrupted, or until --idle ms pass without a packet."
)]
pub struct RelayArgs {
    /// Address to listen on (HOST:PORT).
    #[arg(long, value_name = "HOST:PORT", value_parser = parse_address)]
    pub listen: SocketAddr,
    /// Address to forward to (HOST:PORT).
    #[arg(long, value_name = "HOST:PORT", value_parser = parse_address)]
    pub to: SocketAddr,
    /// Long-run packet loss, as a fraction (0.1) or a percentage (10%).
    #[arg(long, value_name = "P", value_parser = parse_loss)]
    pub loss: f64,
    /// Mean length of a loss burst in packets.
    #[arg(long, value_name = "L", default_value_t = 1.0)]
    pub burst: f64,
    /// One-way delay in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 0.0)]
    pub delay: f64,
    /// Delay jitter in milliseconds (uniform, ±).
    #[arg(long, value_name = "MS", default_value_t = 0.0)]
    pub jitter: f64,
    /// Seed of the loss and jitter draws.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Stop after this many milliseconds without a packet (at most a day).
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..=86_400_000))]
    pub idle: Option<u64>,
}

/// Any predictor chosen by name ([`Method::predictor`]), so that the viewer's generic
/// receiver takes it.
struct Chosen(Box<dyn Predictor + Send>);

impl Predictor for Chosen {
    fn name(&self) -> &'static str {
        self.0.name()
    }

    fn history_len(&self) -> usize {
        self.0.history_len()
    }

    fn predict_into(
        &mut self,
        history: &[&wavegate::Plane<u8>],
        out: &mut wavegate::Plane<u8>,
    ) -> wavegate::Result<()> {
        self.0.predict_into(history, out)
    }
}

fn parse_method(text: &str) -> Result<Method, String> {
    text.trim()
        .parse()
        .map_err(|e: wavegate::Error| e.to_string())
}

/// Where lost lines come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FillArg {
    /// Per run of lost pixels, the better of the prediction and interpolation between the
    /// received lines above and below (judged on those lines).
    Best,
    /// Always the prediction (with --conceal repeat: what a plain decoder shows).
    Temporal,
    /// Always interpolation between received neighbours.
    Spatial,
}

/// Arguments of `wavegate teleop view`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Playout: a frame with RTP timestamp ts is due --deadline ms after its \
    nominal arrival, the arrival the least-delayed recent frames give it (the receiver's \
    clock is matched to the sender's as GStreamer's rtpjitterbuffer does, so drift and a \
    slow first packet do not accumulate). With --playout low-latency (the default) a frame \
    whose packets are all in (RTP sequence numbers) and that is next in order is shown at \
    once; --playout deadline holds every frame to its deadline. At the deadline the viewer \
    shows what arrived: missing lines filled (see --fill), a frame of which nothing arrived \
    as the prediction from the frames shown before it (once the frame period is known: \
    --fps, or the median step between arrived frames). A packet that comes after its frame \
    was shown overwrites its lines in the kept history, so the next prediction starts from \
    the truth. After 10 frames predicted in a row the viewer waits for the link and resumes \
    at the first frame that comes, however far ahead. A new sender (another SSRC) takes \
    over once the current one has been silent for 500 ms, with its first complete frame. \
    The frame size is learned from the first complete frame (at most --max-size) unless \
    --size is given, and learned again when the stream's packets stop fitting it.\n\n\
    The viewer waits for the first packet (at most --wait ms) and ends after --idle ms \
    without an accepted packet; it exits with an error when no frame was shown, saying why \
    packets were refused. --json reports the added latency (last packet in to frame \
    shown) per frame, median and max.\n\n\
    --truth compares the shown frame at stream position k (frame periods since the first \
    frame shown, from the RTP timestamps) with the k-th true frame in name order, assuming \
    the first frame shown is the first one sent; --out names frames by that position. \
    Predicted frames after the last frame that arrived are neither scored nor counted nor \
    written (the stream had ended). PSNR (metrics::psnr, peak 255) of a frame identical to \
    the truth counts as 100 dB (instead of infinity) so that the mean stays finite; SSIM is \
    scikit-image's structural_similarity defaults (7x7 window, data_range 255).\n\n\
    --conceal takes every predictor of `wavegate predict`; the default, wavelet, measured \
    best on Foreman CIF at 5-20% loss; --conceal repeat --fill temporal is what a plain \
    decoder shows."
)]
pub struct ViewArgs {
    /// Address to listen on.
    #[arg(long, value_name = "ADDR:PORT")]
    pub listen: SocketAddr,
    /// How long after its nominal arrival an incomplete frame waits for its lost packets
    /// before it is concealed, in milliseconds (a complete frame is shown at once with
    /// --playout low-latency).
    #[arg(long, value_name = "MS", default_value_t = 100)]
    pub deadline: u64,
    /// Predictor for lost lines and frames: repeat, linear, block, block8, block-diamond or
    /// wavelet (as in `wavegate predict`).
    #[arg(long, value_name = "METHOD", value_parser = parse_method, default_value = "wavelet")]
    pub conceal: Method,
    /// Where lost lines come from.
    #[arg(long, value_enum, default_value_t = FillArg::Best)]
    pub fill: FillArg,
    /// Write every shown frame as OUT/frame_NNNNN.png.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Directory of the true frames (PNG or PGM) to measure the shown ones against.
    #[arg(long, value_name = "DIR")]
    pub truth: Option<PathBuf>,
    /// Stop after this many shown frames.
    #[arg(long, value_name = "N")]
    pub frames: Option<u64>,
    /// Stop when no packet has come for this many milliseconds (at most a day).
    #[arg(long, value_name = "MS", default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..=86_400_000))]
    pub idle: u64,
    /// Frame size, WIDTHxHEIGHT (default: learned from the stream).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<Geometry>,
    /// Largest frame size learned from the stream, WIDTHxHEIGHT.
    #[arg(long, value_name = "WxH", value_parser = parse_size, default_value = "1920x1088")]
    pub max_size: Geometry,
    /// The sender's frame rate, when known (default: learned from the stream).
    #[arg(long, value_name = "FPS")]
    pub fps: Option<f64>,
    /// When complete frames are shown.
    #[arg(long, value_enum, default_value_t = PlayoutArg::LowLatency)]
    pub playout: PlayoutArg,
    /// Wait at most this many milliseconds for the first packet (default: as long as it
    /// takes; at most a day).
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..=86_400_000))]
    pub wait: Option<u64>,
    /// RTP payload type of the stream.
    #[arg(long, value_name = "PT", default_value_t = 96, value_parser = clap::value_parser!(u8).range(0..=127))]
    pub payload_type: u8,
    /// Session description (SDP) of the stream, as `teleop send --sdp` or ffmpeg write it:
    /// the frame size, the sampling (YCbCr-4:2:0 or 4:2:2) and the payload type come from
    /// it (--listen still says where to listen).
    #[arg(long, value_name = "FILE", conflicts_with = "size")]
    pub sdp: Option<PathBuf>,
}

/// When complete frames are shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PlayoutArg {
    /// A complete frame next in order at once; an incomplete one at its deadline.
    LowLatency,
    /// Every frame at its deadline.
    Deadline,
}

fn parse_loss(text: &str) -> Result<f64, String> {
    let (number, scale) = match text.strip_suffix('%') {
        Some(n) => (n, 0.01),
        None => (text, 1.0),
    };
    let value: f64 = number.trim().parse().map_err(|_| {
        format!("expected a fraction like 0.1 or a percentage like 10%, got {text:?}")
    })?;
    let value = value * scale;
    if !(0.0..1.0).contains(&value) {
        return Err(format!(
            "loss must be in [0, 1) (or [0%, 100%)), got {text:?}"
        ));
    }
    Ok(value)
}

pub(super) fn parse_address(text: &str) -> Result<SocketAddr, String> {
    wavegate::teleop::resolve_address(text).map_err(|e| e.to_string())
}

fn parse_sampling(text: &str) -> Result<Sampling, String> {
    text.parse().map_err(|e: wavegate::Error| e.to_string())
}

pub(super) fn parse_size(text: &str) -> Result<Geometry, String> {
    let bad = || format!("expected WIDTHxHEIGHT with even sides, like 352x288, got {text:?}");
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    Geometry::new(w, h).map_err(|e| e.to_string())
}

fn millis(ms: f64, flag: &str) -> anyhow::Result<Duration> {
    if !(ms.is_finite() && (0.0..=60_000.0).contains(&ms)) {
        bail!("{flag} {ms}: expected milliseconds from 0 to 60000");
    }
    Ok(Duration::from_secs_f64(ms / 1e3))
}

/// Prints one JSON object or one text line; a closed stdout pipe is not an error.
fn emit(json: bool, value: &impl serde::Serialize, text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let written = if json {
        writeln!(out, "{}", serde_json::to_string(value)?)
    } else {
        writeln!(out, "{text}")
    };
    match written {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// Runs `wavegate teleop ...`.
pub fn run(command: Command, json: bool) -> anyhow::Result<ExitCode> {
    match command {
        Command::Send(a) => run_send(a, json),
        Command::Relay(a) => run_relay(a, json),
        Command::View(a) => run_view(&a, json, Chosen(a.conceal.predictor())),
    }
}

fn run_send(args: SendArgs, json: bool) -> anyhow::Result<ExitCode> {
    let frames = read_grey_sequence(&args.dir, &Limits::default(), 1)?;
    let local: SocketAddr = if args.to.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    }
    .parse()
    .context("wildcard address")?;
    let socket = bind_udp(local)?;
    let options = SenderOptions {
        fps: args.fps,
        order: if args.interleave {
            LineOrder::Interleaved
        } else {
            LineOrder::Progressive
        },
        mtu: args.mtu,
        sampling: args.sampling,
        pace: args.pace,
        payload_type: args.payload_type,
        ..SenderOptions::new(args.count.unwrap_or(frames.len()))
    };
    if let Some(path) = &args.sdp {
        let sdp = session_description(args.to, &frames, &options)?;
        std::fs::write(path, sdp.to_text())
            .with_context(|| format!("--sdp {}: cannot write the description", path.display()))?;
    }
    let robot = match args.cmd_listen {
        Some(address) => Some(robot::Robot::start(
            address,
            Duration::from_millis(args.cmd_timeout),
        )?),
        None => None,
    };
    let sent = send(&socket, args.to, &frames, &options);
    // The robot stops (and says so) whether or not the sending went well.
    let commands = robot.map(robot::Robot::finish).transpose()?;
    let summary = sent?;
    let mut text = format!(
        "sent {} frames in {} packets ({} bytes) to {} in {:.2} s; {} frames started late",
        summary.frames,
        summary.packets,
        summary.bytes,
        args.to,
        summary.seconds,
        summary.late_frames
    );
    if let Some(c) = &commands {
        let r = &c.refused;
        text.push_str(&format!(
            "; obeyed {} drives and {} stops, {} watchdog stops, refused {} of {} command \
             datagrams (too-long {}, not-json {}, schema {}, non-finite {}, stale {})",
            c.drives,
            c.stops,
            c.watchdog_stops,
            r.total(),
            c.datagrams,
            r.too_long,
            r.not_json,
            r.schema,
            r.non_finite,
            r.stale
        ));
    }
    let report = SendReport {
        kind: "summary",
        send: &summary,
        commands,
    };
    emit(json, &report, &text)?;
    Ok(ExitCode::SUCCESS)
}

/// `teleop send`'s summary under `--json`.
#[derive(serde::Serialize)]
struct SendReport<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    #[serde(flatten)]
    send: &'a wavegate::teleop::SendSummary,
    #[serde(skip_serializing_if = "Option::is_none")]
    commands: Option<WatchdogCounts>,
}

/// The stand-in robot of `teleop send --cmd-listen`: a thread that obeys the station's
/// command datagrams through [`RobotWatchdog`] and prints what it obeys.
mod robot {
    use std::collections::BTreeSet;
    use std::io::ErrorKind;
    use std::net::{SocketAddr, UdpSocket};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::thread::JoinHandle;
    use std::time::{Duration, Instant};

    use anyhow::Context;
    use wavegate::station::command::CommandDatagram;
    use wavegate::station::{RobotWatchdog, WatchdogCounts};
    use wavegate::teleop::bind_udp;

    /// How often the thread looks at the end flag when nothing else is due.
    const POLL: Duration = Duration::from_millis(20);

    /// The running robot thread.
    pub struct Robot {
        done: Arc<AtomicBool>,
        thread: JoinHandle<anyhow::Result<WatchdogCounts>>,
    }

    impl Robot {
        /// Binds `address` (a bad or taken address is an error before anything is sent)
        /// and starts obeying commands.
        pub fn start(address: SocketAddr, timeout: Duration) -> anyhow::Result<Robot> {
            let watchdog = RobotWatchdog::new(timeout).context("--cmd-timeout")?;
            let socket = bind_udp(address).context("--cmd-listen")?;
            let done = Arc::new(AtomicBool::new(false));
            let flag = Arc::clone(&done);
            let start = Instant::now();
            let thread = std::thread::Builder::new()
                .name("robot".into())
                .spawn(move || obey(&socket, watchdog, start, &flag))
                .context("cannot start the robot thread")?;
            Ok(Robot { done, thread })
        }

        /// Stops the thread (it prints the last stop) and returns its counts.
        pub fn finish(self) -> anyhow::Result<WatchdogCounts> {
            self.done.store(true, Ordering::Relaxed);
            match self.thread.join() {
                Ok(result) => result,
                Err(_) => anyhow::bail!("the robot thread panicked (a bug in wavegate)"),
            }
        }
    }

    fn obey(
        socket: &UdpSocket,
        mut robot: RobotWatchdog,
        start: Instant,
        done: &AtomicBool,
    ) -> anyhow::Result<WatchdogCounts> {
        let address = socket
            .local_addr()
            .map_or_else(|_| "--cmd-listen".to_string(), |a| a.to_string());
        // Room for any UDP datagram, so a long one is measured, not truncated to the limit.
        let mut buffer = vec![0u8; 65_536];
        let mut told = BTreeSet::new();
        loop {
            let now = start.elapsed();
            if let Some(stop) = robot.tick(now) {
                print(&stop)?;
            }
            if done.load(Ordering::Relaxed) {
                break;
            }
            let wait = robot
                .next_deadline()
                .map_or(POLL, |due| due.saturating_sub(now))
                .clamp(Duration::from_millis(1), POLL);
            socket
                .set_read_timeout(Some(wait))
                .with_context(|| format!("{address}: cannot set a receive timeout"))?;
            match socket.recv_from(&mut buffer) {
                Ok((len, from)) => {
                    let bytes = buffer.get(..len).unwrap_or_default();
                    match robot.datagram(bytes, start.elapsed()) {
                        Ok(command) => print(&command)?,
                        Err(refusal) => {
                            if told.insert(refusal.kind()) {
                                eprintln!(
                                    "wavegate: teleop send: refused a command datagram from \
                                     {from}: {refusal} (further {} ones are only counted)",
                                    refusal.kind()
                                );
                            }
                        }
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::WouldBlock
                            | ErrorKind::TimedOut
                            | ErrorKind::Interrupted
                            | ErrorKind::ConnectionRefused
                            | ErrorKind::ConnectionReset
                    ) => {}
                Err(e) => {
                    return Err(e).with_context(|| format!("{address}: cannot receive commands"));
                }
            }
        }
        print(&robot.shutdown(start.elapsed()))?;
        Ok(robot.counts())
    }

    /// One command as a JSON line: `{"type":"command", ...}`.
    fn print(command: &CommandDatagram) -> anyhow::Result<()> {
        #[derive(serde::Serialize)]
        struct Line<'a> {
            #[serde(rename = "type")]
            kind: &'static str,
            #[serde(flatten)]
            command: &'a CommandDatagram,
        }
        let line = Line {
            kind: "command",
            command,
        };
        super::emit(true, &line, "")
    }
}

fn run_relay(args: RelayArgs, json: bool) -> anyhow::Result<ExitCode> {
    let options = RelayOptions {
        loss: LossOptions {
            loss: args.loss,
            burst: args.burst,
            seed: args.seed,
        },
        delay: millis(args.delay, "--delay")?,
        jitter: millis(args.jitter, "--jitter")?,
        idle: args.idle.map(Duration::from_millis),
        max_packets: None,
    };
    let mut relay = Relay::bind(args.listen, args.to, options)?;
    let summary = relay.run()?;
    let text = format!(
        "relayed {} of {} packets ({} lost, {} over the queue)",
        summary.forwarded, summary.received, summary.lost, summary.overflow
    );
    emit(json, &summary, &text)?;
    Ok(ExitCode::SUCCESS)
}

fn run_view<P: Predictor>(args: &ViewArgs, json: bool, predictor: P) -> anyhow::Result<ExitCode> {
    let truth = match &args.truth {
        Some(dir) => Some(read_grey_sequence(dir, &Limits::default(), 1)?),
        None => None,
    };
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out).with_context(|| format!("{}", out.display()))?;
    }
    if args.deadline > 60_000 {
        bail!(
            "--deadline {}: expected milliseconds from 0 to 60000",
            args.deadline
        );
    }
    let sdp = match &args.sdp {
        Some(path) => Some(wavegate::teleop::sdp::read(path).context("--sdp")?),
        None => None,
    };
    let frame_period = match args.fps {
        Some(fps) if fps.is_finite() && (0.1..=1000.0).contains(&fps) => {
            Some(wavegate::teleop::frame_period_ticks(fps))
        }
        Some(fps) => bail!("--fps {fps}: expected a frame rate from 0.1 to 1000"),
        None => None,
    };
    let options = ReceiverOptions {
        jitter: JitterOptions {
            deadline: Duration::from_millis(args.deadline),
            geometry: sdp.map(|s| s.geometry).or(args.size),
            max_size: MaxSize {
                width: args.max_size.width(),
                height: args.max_size.height(),
            },
            frame_period,
            playout: match args.playout {
                PlayoutArg::LowLatency => Playout::LowLatency,
                PlayoutArg::Deadline => Playout::Deadline,
            },
            payload_type: sdp.map_or(args.payload_type, |s| s.payload_type),
            conceal: ConcealOptions {
                fill: match args.fill {
                    FillArg::Best => Fill::Best,
                    FillArg::Temporal => Fill::Temporal,
                    FillArg::Spatial => Fill::Spatial,
                },
                ..Default::default()
            },
            history: predictor.history_len().max(1),
            ..Default::default()
        },
        idle: Duration::from_millis(args.idle),
        wait: args.wait.map(Duration::from_millis),
    };
    let mut receiver = Receiver::bind(args.listen, options, predictor)?;
    let mut stats = ViewStats::new();
    // Predicted frames are written once a later frame arrived (after the end of the
    // stream they are not shown for anything).
    let mut unwritten: Vec<(usize, wavegate::Plane<u8>)> = Vec::new();
    while args.frames.is_none_or(|n| stats.frames() < n) {
        let Some(shown) = receiver.next_frame()? else {
            break;
        };
        let index = shown.shown.position as usize;
        let true_frame = truth.as_ref().and_then(|t| t.get(index));
        stats.record(&shown, true_frame);
        if let Some(out) = &args.out {
            if stats.pending_predicted() > 0 {
                unwritten.push((index, shown.shown.frame.clone()));
                continue;
            }
            for (k, frame) in unwritten.drain(..) {
                write_png_grey(out.join(format!("frame_{k:05}.png")), &frame)?;
            }
            write_png_grey(out.join(format!("frame_{index:05}.png")), shown.shown.frame)?;
        }
    }
    let refused = receiver.refusal_summary().map(|r| r.to_string());
    stats.set_refused(refused.clone());
    let summary = stats.summary(receiver.counts(), truth.is_some());
    if summary.frames == 0 {
        let why = match (&refused, args.wait) {
            (Some(r), _) => r.clone(),
            (None, Some(ms)) => format!("no packet arrived within {ms} ms"),
            (None, None) => "no packet arrived".into(),
        };
        bail!("no frame shown on {}: {why}", args.listen);
    }
    let psnr = summary
        .psnr_mean
        .map_or(String::new(), |p| format!(", mean PSNR {p:.2} dB"));
    let refused = refused.map_or(String::new(), |r| format!("; {r}"));
    let text = format!(
        "showed {} frames ({} on time): {} concealed ({} lines), {} predicted; packets {} \
         received, {} late, {} lost, {} dropped; step {:.2} ms median; added latency \
         {:.2} ms median, {:.2} ms max{psnr}{refused}",
        summary.frames,
        summary.on_time,
        summary.frames_concealed,
        summary.lines_concealed,
        summary.frames_predicted,
        summary.packets.received,
        summary.packets.late,
        summary.packets.lost,
        summary.packets.dropped,
        summary.step_ms.median,
        summary.latency_ms.median,
        summary.latency_ms.max,
    );
    emit(json, &summary, &text)?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loss_and_size_parse_or_say_what_they_expect() {
        assert_eq!(parse_loss("0.1"), Ok(0.1));
        assert!((parse_loss("20%").unwrap() - 0.2).abs() < 1e-12);
        assert!(parse_loss("1").is_err());
        assert!(parse_loss("ten").unwrap_err().contains("fraction"));
        assert_eq!(
            parse_size("352x288").unwrap(),
            Geometry::new(352, 288).unwrap()
        );
        assert!(parse_size("351x288").is_err());
        assert!(parse_size("352").is_err());
    }
}
