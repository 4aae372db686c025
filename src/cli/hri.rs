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
    /// Gallery directory (enrolled from whole frames).
    #[arg(long, value_name = "DIR")]
    pub gallery: PathBuf,
    /// The robot in the image: a circle X,Y,R (or a point X,Y), in pixels.
    #[arg(long, value_name = "X,Y,R")]
    pub robot: String,
    /// Directory of frames (PNG or PGM, name order, one size).
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with = "listen",
        required_unless_present = "listen"
    )]
    pub frames: Option<PathBuf>,
    /// Live source: receive the teleoperation link (`wavegate teleop send`) on this address.
    #[arg(long, value_name = "ADDR:PORT")]
    pub listen: Option<SocketAddr>,
    /// Live source: playout delay in milliseconds.
    #[arg(long, value_name = "MS", default_value = "60")]
    pub deadline: u64,
    /// Live source: stop after this many milliseconds without a packet.
    #[arg(long, value_name = "MS", default_value = "2000")]
    pub idle: u64,
    /// Stop after this many frames.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    /// Frames the identity is smoothed over.
    #[arg(long, value_name = "N", default_value = "5")]
    pub window: usize,
    /// Votes in the window an id needs to be the answer.
    #[arg(long, value_name = "N", default_value = "3")]
    pub votes: usize,
    /// Frames per second: the force filter's time step, and the live link's frame rate.
    #[arg(long, value_name = "FPS", default_value = "30")]
    pub fps: f32,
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
}

fn footprint(text: &str) -> anyhow::Result<Footprint> {
    super::footprint::parse(Some(text), None)
}

/// The loop's state: the checkpoint until the first frame gives the size, then the loop.
struct Run {
    checkpoint: Option<Checkpoint>,
    hri: Option<Hri>,
    footprint: Footprint,
    options: HriOptions,
    out: Option<PathBuf>,
    json: bool,
    frames: u64,
}

impl Run {
    /// One frame; `false` when stdout was closed (stop quietly).
    fn frame(&mut self, frame: &Plane<u8>, info: FrameInfo) -> anyhow::Result<bool> {
        let index = info.index;
        if self.hri.is_none() {
            let Some(checkpoint) = self.checkpoint.take() else {
                bail!("internal: the HRI loop lost its checkpoint");
            };
            let (w, h) = frame.dims();
            self.hri = Some(Hri::new(checkpoint, &self.footprint, w, h, &self.options)?);
        }
        let Some(hri) = self.hri.as_mut() else {
            bail!("internal: the HRI loop was not set up");
        };
        let out = hri
            .step(frame, info)
            .with_context(|| format!("frame {index}"))?;
        if let Some(dir) = &self.out {
            let img = annotate(frame, hri.obstacle_mask(), hri.obstacle_step(), &out);
            write_png_rgb(dir.join(format!("hri_{index:05}.png")), &img)?;
        }
        self.frames += 1;
        let line = if self.json {
            serde_json::to_string(&out)?
        } else {
            text(&out)
        };
        let mut stdout = std::io::stdout().lock();
        match writeln!(stdout, "{line}") {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
            r => r.map(|()| true).map_err(Into::into),
        }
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
        out.frame, out.force.magnitude, out.force.fx, out.force.fy, out.ms
    )
}

fn link_name(out: &HriFrame) -> &'static str {
    match out.link {
        LinkState::Up => "up",
        LinkState::Predicting => "predicting",
        LinkState::Lost => "lost",
    }
}

/// The checks of the options that need no frame, gallery or socket.
pub(super) fn check(args: &Args) -> anyhow::Result<Footprint> {
    let footprint = footprint(&args.robot)?;
    if !(args.fps.is_finite() && args.fps > 0.0) {
        bail!(
            "--fps {}: expected a positive number of frames per second",
            args.fps
        );
    }
    if args.window == 0 || args.votes == 0 || args.votes > args.window {
        bail!(
            "--window {} --votes {}: expected 1 <= votes <= window",
            args.window,
            args.votes
        );
    }
    Ok(footprint)
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let footprint = check(&args)?;
    let key = resolve_key(args.key_file.as_deref(), &args.gallery)?;
    let gallery = Gallery::open(&args.gallery, &key)?;
    let options = CheckpointOptions {
        audit_log: args
            .audit
            .as_deref()
            .map_or(AuditLog::InGallery, |p: &Path| {
                AuditLog::File(p.to_path_buf())
            }),
        audit_policy: AuditPolicy::ChangesOnly,
        ..CheckpointOptions::default()
    };
    let mut options = options;
    if let Some(min_face) = args.min_face {
        if min_face == 0 {
            anyhow::bail!("invalid --min-face 0: expected a face side of at least 1 px");
        }
        options.pipeline.detect.min_face = min_face;
    }
    let checkpoint = Checkpoint::new(gallery, options)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    let mut hri_options = HriOptions {
        frame_interval: 1.0 / args.fps,
        ..HriOptions::default()
    };
    hri_options.identity.window = args.window;
    hri_options.identity.min_votes = args.votes;
    let mut run = Run {
        checkpoint: Some(checkpoint),
        hri: None,
        footprint,
        options: hri_options,
        out: args.out.clone(),
        json,
        frames: 0,
    };
    let limit = args.count.unwrap_or(u64::MAX);
    if let Some(dir) = &args.frames {
        let frames = read_grey_sequence(dir, &Limits::default(), 1)?;
        for (k, frame) in frames.iter().enumerate() {
            let info = FrameInfo::recorded(k as u64, f64::from(args.fps));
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
        let predictor = WaveletPredictor::new(WaveletOptions::default())?;
        let options = ReceiverOptions {
            jitter: JitterOptions {
                deadline: Duration::from_millis(args.deadline),
                // The slots follow the sender's frame rate (90 kHz RTP clock).
                frame_period: Some((90_000.0 / args.fps).round().max(1.0) as u32),
                history: predictor.history_len().max(1),
                ..Default::default()
            },
            idle: Duration::from_millis(args.idle),
            ..Default::default()
        };
        // The socket is read on a thread of its own, so a slow step never stalls it; the
        // loop takes the newest frame and the ones it had no time for are counted.
        let receiver = BackgroundReceiver::spawn(listen, options, predictor)?;
        let mut missed = 0;
        while run.frames < limit {
            let Some(live) = receiver.next_frame()? else {
                break;
            };
            missed += live.missed;
            // TODO(merge): the frame's time from its RTP timestamp, once LiveFrame has it.
            let info = FrameInfo {
                kind: live.kind,
                ..FrameInfo::recorded(live.index, f64::from(args.fps))
            };
            if !run.frame(&live.frame, info)? {
                break;
            }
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
