//! `wavegate hri`: the human-robot interaction loop over a recorded sequence or the live
//! teleoperation link: who stands in front, the obstacles' clearance and the joystick force,
//! one line per frame.

use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use super::out::errln;
use anyhow::{Context, bail};
use wavegate::gallery::{AuditLog, AuditPolicy, Checkpoint, CheckpointOptions, Gallery};
use wavegate::hri::annotate::annotate;
use wavegate::hri::link::LinkState;
use wavegate::hri::{FrameInfo, Hri, HriFrame, HriOptions};
use wavegate::imageio::{Limits, read_grey_sequence, write_png_rgb};
use wavegate::plane::Plane;
use wavegate::predict::{Predictor, WaveletOptions, WaveletPredictor};
use wavegate::robot::Footprint;
use wavegate::teleop::FrameKind;
use wavegate::teleop::{BackgroundReceiver, JitterOptions, ReceiverOptions};

use super::verify::resolve_key;

/// Arguments of `wavegate hri`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Per frame: one wavelet edge map feeds the obstacle step (clearance, force); \
    the face pipeline identifies the largest face against the gallery, and the answer is \
    smoothed over the last --window frames (an id needs --votes of them), so one bad frame \
    does not flip it. The audit log gets a line when the smoothed answer changes. The force \
    is smoothed by a One-Euro filter and rate-limited.\n\n\
    The gallery must be enrolled from whole frames (not --cropped).\n\n\
    JSON: one object per frame: {\"frame\", \"shown\": \"real\"|\"concealed\"|\"predicted\", \
    \"person\": {\"staff_id\", \"name\", \"score\", \"decision\", \"votes\"} or null, \
    \"faces_found\", \"force\": {\"fx\", \"fy\", \"magnitude\"}, \"clearance\", \"ms\", ...}."
)]
pub struct Args {
    /// Gallery directory (enrolled from whole frames). Without one nobody is identified:
    /// obstacles and force only.
    #[arg(long, value_name = "DIR")]
    pub gallery: Option<PathBuf>,
    /// The robot in the image: --robot X,Y[,R] or --footprint X1,Y1,..., and --heading.
    #[command(flatten)]
    pub robot: super::footprint::FootprintArgs,
    /// Directory of frames (PNG or PGM, name order, one size).
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with_all = ["listen", "ros2"],
        required_unless_present_any = ["listen", "ros2"]
    )]
    pub frames: Option<PathBuf>,
    /// Live source: receive the teleoperation link (`wavegate teleop send`) on this address.
    #[arg(long, value_name = "ADDR:PORT", conflicts_with = "ros2")]
    pub listen: Option<SocketAddr>,
    /// Live source: playout delay in milliseconds.
    #[arg(long, value_name = "MS", default_value = "60")]
    pub deadline: u64,
    /// Live source: stop after this many milliseconds without an accepted packet or image
    /// (at most a day; default 2000 on the link, never with --ros2: a node waits for its
    /// camera until Ctrl-C).
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..=86_400_000))]
    pub idle: Option<u64>,
    /// Live source: wait at most this many milliseconds for the first packet or image
    /// (default: as long as it takes; at most a day); exit 2 when nothing came.
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..=86_400_000))]
    pub wait: Option<u64>,
    /// Live source: the session description (`teleop send --sdp`, ffmpeg): frame size,
    /// sampling and payload type.
    #[arg(long, value_name = "FILE")]
    pub sdp: Option<std::path::PathBuf>,
    /// Live source: RTP payload type (without --sdp).
    #[arg(long, value_name = "PT", default_value_t = 96, value_parser = clap::value_parser!(u8).range(0..=127))]
    pub payload_type: u8,
    /// Stop after this many frames.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    /// Frames the identity is smoothed over.
    #[arg(long, value_name = "N", default_value = "5")]
    pub window: usize,
    /// Votes in the window an id needs to be the answer.
    #[arg(long, value_name = "N", default_value = "3")]
    pub votes: usize,
    /// Frames per second of --frames (their times); on the live link the sender's rate when
    /// known (default: learned from the stream; frame times come from the RTP timestamps).
    #[arg(long, value_name = "FPS")]
    pub fps: Option<f32>,
    /// Write each frame annotated (face box and name, obstacle edges, force arrow) as
    /// DIR/hri_NNNNN.png.
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// File holding the gallery key (default: the WAVEGATE_KEY environment variable).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// Audit log (default: DIR/audit.log).
    #[arg(long, value_name = "FILE")]
    pub audit: Option<PathBuf>,
    /// Smallest face side searched, in pixels (default 80, the recognition pipeline's). Lower
    /// it to notice people further away, at a higher cost per frame.
    #[arg(long, value_name = "PX")]
    pub min_face: Option<u32>,
    /// The floor map: with --homography FILE --cell M the footprint is in floor metres and
    /// the clearance, scan and force are measured on the floor, in metres.
    #[command(flatten)]
    pub floor: super::floor_args::FloorArgs,
    /// ROS 2: the camera topic in; scan, force, person (and the annotated frame) out.
    #[command(flatten)]
    pub ros2: super::ros2::Ros2Args,
    #[command(flatten)]
    pub ros2_topics: super::ros2::HriTopics,
}

/// The loop's state: the checkpoint until the first frame gives the size, then the loop.
pub(super) struct Run {
    checkpoint: Option<Checkpoint>,
    hri: Option<Hri>,
    footprint: Footprint,
    options: HriOptions,
    out: Option<PathBuf>,
    json: bool,
    frames: u64,
}

impl Run {
    /// Steps one frame (the first one sets the loop up for its size) and writes its
    /// picture with --out.
    pub(super) fn step(&mut self, frame: &Plane<u8>, info: FrameInfo) -> anyhow::Result<HriFrame> {
        let index = info.index;
        let hri = match &mut self.hri {
            Some(hri) => hri,
            None => {
                let (w, h) = frame.dims();
                let hri = match self.checkpoint.take() {
                    Some(checkpoint) => Hri::new(checkpoint, &self.footprint, w, h, &self.options)?,
                    None => Hri::without_gallery(&self.footprint, w, h, &self.options)?,
                };
                self.hri.insert(hri)
            }
        };
        let out = hri
            .step(frame, info)
            .with_context(|| format!("frame {index}"))?;
        if let Some(dir) = &self.out {
            let img = annotate(frame, hri.obstacle_mask(), hri.obstacle_step(), &out);
            write_png_rgb(dir.join(format!("hri_{index:05}.png")), &img)?;
        }
        self.frames += 1;
        Ok(out)
    }

    /// Prints the frame's line; `false` when stdout was closed (stop quietly).
    pub(super) fn print(&self, out: &HriFrame) -> anyhow::Result<bool> {
        let line = if self.json {
            serde_json::to_string(out)?
        } else {
            text(out)
        };
        let mut stdout = std::io::stdout().lock();
        match writeln!(stdout, "{line}") {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
            r => r.map(|()| true).map_err(Into::into),
        }
    }

    /// One frame, stepped and printed; `false` when stdout was closed.
    fn frame(&mut self, frame: &Plane<u8>, info: FrameInfo) -> anyhow::Result<bool> {
        let out = self.step(frame, info)?;
        self.print(&out)
    }

    /// The polar scan of the last frame stepped.
    #[cfg_attr(not(feature = "ros2"), allow(dead_code))]
    pub(super) fn scan(&self) -> Option<&wavegate::robot::PolarScan> {
        self.hri.as_ref().map(|h| &h.reading().report.scan)
    }

    /// The last frame stepped, annotated as --out writes it.
    #[cfg_attr(not(feature = "ros2"), allow(dead_code))]
    pub(super) fn annotated(&self, frame: &Plane<u8>, out: &HriFrame) -> Option<image::RgbImage> {
        let hri = self.hri.as_ref()?;
        Some(annotate(
            frame,
            hri.obstacle_mask(),
            hri.obstacle_step(),
            out,
        ))
    }
}

fn text(out: &HriFrame) -> String {
    let who = match &out.person {
        Some(p) => format!("{} ({}) {:.3}", p.name, p.staff_id, p.score),
        None if out.faces_found > 0 => "unknown face".to_string(),
        None => "nobody".to_string(),
    };
    let shown = match out.shown {
        FrameKind::Real => "real".to_string(),
        FrameKind::Concealed { lines } => format!("concealed {lines} lines"),
        FrameKind::Predicted => format!("predicted, link {}", link_name(out)),
    };
    let clearance = out
        .clearance
        .map_or_else(|| "none".to_string(), |c| format!("{c:.1}"));
    format!(
        "frame {} [{shown}]: {who}; clearance {clearance}; force {:.3} ({:+.3}, {:+.3}); {:.1} ms",
        out.frame,
        out.force.magnitude,
        shown_as_3_decimals(out.force.fx),
        shown_as_3_decimals(out.force.fy),
        out.ms
    )
}

/// `v` rounded to 3 decimals with a zero that prints without a sign: the sector sum leaves
/// components of ±1e-8, which `{:+.3}` would print as `-0.000`.
fn shown_as_3_decimals(v: f32) -> f32 {
    (v * 1000.0).round() / 1000.0 + 0.0
}

fn link_name(out: &HriFrame) -> &'static str {
    match out.link {
        LinkState::Up => "up",
        LinkState::Predicting => "predicting",
        LinkState::Lost => "lost",
    }
}

/// Frame times from RTP timestamps: 90 kHz ticks since the first frame, unwrapped across
/// the 32-bit wrap. A step backwards or of more than 10 s is a new sender (a re-lock: its
/// timestamps start anywhere) and counts as one nominal frame, so the clock only moves
/// forward and the link-loss fall is never frozen.
pub(super) struct RtpClock {
    last: Option<u32>,
    ticks: u64,
    nominal: u64,
}

impl RtpClock {
    const MAX_STEP: u32 = 10 * 90_000;

    pub(super) fn new(fps: f32) -> Self {
        let nominal = u64::from(wavegate::teleop::frame_period_ticks(f64::from(fps)));
        RtpClock {
            last: None,
            ticks: 0,
            nominal,
        }
    }

    pub(super) fn time(&mut self, timestamp: u32) -> Duration {
        if let Some(last) = self.last {
            let step = timestamp.wrapping_sub(last);
            self.ticks += if step <= Self::MAX_STEP {
                u64::from(step)
            } else {
                self.nominal
            };
        }
        self.last = Some(timestamp);
        Duration::from_micros(self.ticks.saturating_mul(100) / 9)
    }
}

/// The checks of the options that need no frame, gallery or socket.
pub(super) fn check(args: &Args) -> anyhow::Result<Footprint> {
    let footprint = args.robot.footprint()?;
    let heading = args.robot.heading()?;
    if let Some(fps) = args.fps.filter(|f| !(0.1..=1000.0).contains(f)) {
        bail!("--fps {fps}: expected a frame rate from 0.1 to 1000");
    }
    check_window(args.window, args.votes)?;
    if args.min_face == Some(0) {
        bail!("invalid --min-face 0: expected a face side of at least 1 px");
    }
    args.ros2.check(heading.is_some())?;
    args.floor.check()?;
    if args.floor.homography.is_some()
        && (args.out.is_some() || args.ros2_topics.annotated_topic.is_some())
    {
        bail!(
            "--out and --annotated-topic draw on the image, in pixels; with --homography the \
             distances are on the floor grid: draw it with `wavegate obstacles -o` instead"
        );
    }
    Ok(footprint)
}

/// `--window N --votes M`: the identity smoothing's window and the votes a name needs.
pub(super) fn check_window(window: usize, votes: usize) -> anyhow::Result<()> {
    if window == 0 || votes == 0 || votes > window {
        bail!("--window {window} --votes {votes}: expected 1 <= votes <= window");
    }
    Ok(())
}

/// The checkpoint `hri` and `station` decide with, when a gallery is given: the gallery
/// opened with its key, the audit log (in the gallery unless given) written on changes of
/// the smoothed answer only, faces searched from `min_face` pixels. `None` without one.
pub(super) fn checkpoint_from_args(
    gallery: Option<&Path>,
    key_file: Option<&Path>,
    audit: Option<&Path>,
    min_face: Option<u32>,
) -> anyhow::Result<Option<Checkpoint>> {
    let Some(gallery) = gallery else {
        return Ok(None);
    };
    let key = resolve_key(key_file, gallery)?;
    let gallery = Gallery::open(gallery, &key)?;
    let mut options = CheckpointOptions {
        audit_log: audit.map_or(AuditLog::InGallery, |p| AuditLog::File(p.to_path_buf())),
        audit_policy: AuditPolicy::ChangesOnly,
        ..CheckpointOptions::default()
    };
    if let Some(min_face) = min_face {
        if min_face == 0 {
            bail!("invalid --min-face 0: expected a face side of at least 1 px");
        }
        options.pipeline.detect.min_face = min_face;
    }
    Ok(Some(Checkpoint::new(gallery, options)?))
}

/// The HRI loop's options both `hri` and `station` set: the frame rate, the robot's
/// heading and the identity's smoothing window.
pub(super) fn hri_options(
    fps: f32,
    heading: Option<wavegate::robot::Heading>,
    window: usize,
    votes: usize,
) -> HriOptions {
    let mut options = HriOptions {
        frame_interval: 1.0 / fps,
        ..HriOptions::default()
    };
    options.obstacles.robot.heading = heading;
    options.identity.window = window;
    options.identity.min_votes = votes;
    options
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let footprint = check(&args)?;
    let checkpoint = checkpoint_from_args(
        args.gallery.as_deref(),
        args.key_file.as_deref(),
        args.audit.as_deref(),
        args.min_face,
    )?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    let fps = args.fps.unwrap_or(30.0);
    let mut hri_options = hri_options(fps, args.robot.heading()?, args.window, args.votes);
    hri_options.floor = args.floor.spec()?;
    if hri_options.floor.is_some() {
        // The influence distance in metres rather than pixels: 1 m, full scale at 25 cm.
        let law = hri_options.obstacles.force.law;
        hri_options.obstacles.force = wavegate::robot::ForceOptions::for_influence(law, 1.0);
    }
    let mut run = Run {
        checkpoint,
        hri: None,
        footprint,
        options: hri_options,
        out: args.out.clone(),
        json,
        frames: 0,
    };
    let limit = args.count.unwrap_or(u64::MAX);
    if args.ros2.ros2 {
        return run_ros2(&args, &mut run, fps, json);
    }
    if let Some(dir) = &args.frames {
        let frames = read_grey_sequence(dir, &Limits::default(), 1)?;
        for (k, frame) in frames.iter().enumerate() {
            let info = FrameInfo::recorded(k as u64, f64::from(fps));
            if run.frames >= limit || !run.frame(frame, info)? {
                break;
            }
        }
    } else if let Some(listen) = args.listen {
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
        let predictor = WaveletPredictor::new(WaveletOptions::default())?;
        let options = ReceiverOptions {
            jitter: JitterOptions {
                deadline: Duration::from_millis(args.deadline),
                geometry: sdp.map(|s| s.geometry),
                payload_type: sdp.map_or(args.payload_type, |s| s.payload_type),
                // The slots follow the sender's frame rate (90 kHz RTP clock) when given.
                frame_period: args
                    .fps
                    .map(|f| wavegate::teleop::frame_period_ticks(f64::from(f))),
                history: predictor.history_len().max(1),
                ..Default::default()
            },
            idle: Duration::from_millis(args.idle.unwrap_or(2000)),
            wait: args.wait.map(Duration::from_millis),
        };
        // The socket is read on a thread of its own, so a slow step never stalls it; the
        // loop takes the newest frame and the ones it had no time for are counted.
        let receiver = BackgroundReceiver::spawn(listen, options, predictor)?;
        let mut missed = 0;
        let mut clock = RtpClock::new(fps);
        while run.frames < limit {
            let Some(live) = receiver.next_frame()? else {
                break;
            };
            missed += live.missed;
            let info = FrameInfo {
                index: live.index,
                kind: live.kind,
                time: clock.time(live.timestamp),
            };
            if !run.frame(&live.frame, info)? {
                break;
            }
        }
        if run.frames == 0 {
            bail!(
                "no frame came on {listen}{}",
                receiver
                    .refusal_summary()
                    .map_or_else(String::new, |r| format!(": {r}"))
            );
        }
        if missed > 0 {
            errln!(
                "wavegate hri: {missed} frames shown by the link were skipped while the loop was \
                 busy (it takes the newest)"
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `hri --ros2`: the camera topic is the source.
#[cfg(feature = "ros2")]
fn run_ros2(args: &Args, run: &mut Run, fps: f32, json: bool) -> anyhow::Result<ExitCode> {
    let until = super::hri_ros2::Until {
        count: args.count,
        idle: args.idle.map(Duration::from_millis),
        wait: args.wait.map(Duration::from_millis),
        fps,
    };
    super::hri_ros2::run_node(&args.ros2, &args.ros2_topics, run, until, json)?;
    Ok(ExitCode::SUCCESS)
}

/// Without the feature `check` has refused --ros2 already.
#[cfg(not(feature = "ros2"))]
fn run_ros2(_: &Args, _: &mut Run, _: f32, _: bool) -> anyhow::Result<ExitCode> {
    bail!("--ros2: this wavegate was built without ROS 2")
}

#[cfg(test)]
mod tests {
    #[test]
    fn rounding_noise_prints_as_an_unsigned_zero() {
        let zero = super::shown_as_3_decimals(-1e-8);
        assert_eq!(format!("{zero:+.3}"), "+0.000");
        assert_eq!(
            format!("{:+.3}", super::shown_as_3_decimals(-0.25)),
            "-0.250"
        );
    }
}
