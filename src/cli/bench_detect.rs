//! `wavegate bench detect`: times face detection per frame (our cascade evaluator, and
//! `rustface` as the peer in the same run), one thread, decoding excluded, thread CPU time.

use super::out::outln;
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;

use std::hint::black_box;
use wavegate::face::{DetectBench, DetectBenchRow, DetectOptions, FaceDetector};
use wavegate::imageio::{Limits, read_grey, to_gray_image};

use super::bench_edges::{Clock, time_run};

/// Arguments of `wavegate bench detect`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Every frame is decoded once before timing. Each case runs its warm-up \
    iterations, then --repeat timed iterations, each timed alone by the thread's CPU time \
    (or the wall clock with --clock wall), on this one thread.\n\n\
    Cases per frame: `ours` = FaceDetector::detect with the default options (faces from \
    --min-face px up to the whole frame): the frame rescaled so that the smallest face \
    fills the cascade's 40 px window, the pyramid, the LAB scan and the SURF-MLP stages; \
    `rustface` = the rustface 0.1.7 port of the same SeetaFace cascade and model on the \
    same rescaled frame (the rescaling timed too), with the same pyramid ratio, step and \
    threshold: the peer, measured in the same run.\n\n\
    Without FRAMES the ten composed 640x480 scenes of tests/data/scenes are timed.\n\n\
    --json prints {\"schema_version\", \"min_face\", \"rows\": [{\"image\", \"faces\", \
    \"median_ms\", \"peer_faces\", \"peer_median_ms\"}], \"median_ms\", \"peer_median_ms\"}."
)]
pub struct Args {
    /// The frames to time [default: tests/data/scenes/scene*.jpg].
    pub frames: Vec<PathBuf>,

    /// Smallest face side searched, in pixels.
    #[arg(long, default_value_t = DetectOptions::default().min_face)]
    pub min_face: u32,

    /// Timed iterations per case.
    #[arg(long, value_name = "N", default_value = "10")]
    pub repeat: NonZeroUsize,

    /// Untimed warm-up iterations per case.
    #[arg(long, value_name = "N", default_value = "1")]
    pub warmup: usize,

    /// Clock of the iterations: this thread's CPU time, or wall time.
    #[arg(long, value_enum, default_value_t = Clock::Cpu)]
    pub clock: Clock,

    /// Leave out the rustface peer.
    #[arg(long)]
    pub no_peer: bool,
}

/// Runs `wavegate bench detect`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let frames = if args.frames.is_empty() {
        let dir = PathBuf::from("tests/data/scenes");
        (1..=10)
            .map(|k| dir.join(format!("scene{k:02}.jpg")))
            .collect()
    } else {
        args.frames.clone()
    };
    let options = DetectOptions {
        min_face: args.min_face,
        ..DetectOptions::default()
    };
    let mut ours = FaceDetector::new(options)?;
    let mut peer = Peer::new(options)?;
    let (repeat, warmup) = (args.repeat.get(), args.warmup);
    let mut rows = Vec::new();
    for path in &frames {
        let frame = read_grey(path, &Limits::default())?;
        let faces = ours.detect(&frame)?.len();
        let mut run = || ours.detect(&frame).map(|b| drop(black_box(b)));
        let t = time_run("ours", &mut run, warmup, repeat, args.clock)?;
        let (peer_faces, peer_ms) = if args.no_peer {
            (None, None)
        } else {
            let n = peer.detect(&frame);
            let mut run = || {
                black_box(peer.detect(&frame));
                Ok(())
            };
            let p = time_run("rustface", &mut run, warmup, repeat, args.clock)?;
            (Some(n), Some(p.median_ms))
        };
        rows.push(DetectBenchRow {
            image: path.display().to_string(),
            faces,
            median_ms: t.median_ms,
            peer_faces,
            peer_median_ms: peer_ms,
        });
    }
    let median = |mut v: Vec<f64>| -> Option<f64> {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied()
    };
    let report = DetectBench {
        schema_version: wavegate::SCHEMA_VERSION,
        min_face: options.min_face,
        median_ms: median(rows.iter().map(|r| r.median_ms).collect()).unwrap_or(0.0),
        peer_median_ms: median(rows.iter().filter_map(|r| r.peer_median_ms).collect()),
        rows,
    };
    if json {
        outln!("{}", serde_json::to_string(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    outln!(
        "face detection from {} px up to the whole frame, median of {repeat} runs ({}, one thread)",
        options.min_face,
        args.clock.label()
    );
    outln!(
        "{:<40} {:>6} {:>10} {:>11} {:>13} {:>7}",
        "frame",
        "faces",
        "ours ms",
        "peer faces",
        "rustface ms",
        "ratio"
    );
    for r in &report.rows {
        match (r.peer_faces, r.peer_median_ms) {
            (Some(f), Some(p)) => outln!(
                "{:<40} {:>6} {:>10.2} {:>11} {:>13.2} {:>7.3}",
                r.image,
                r.faces,
                r.median_ms,
                f,
                p,
                r.median_ms / p
            ),
            _ => outln!("{:<40} {:>6} {:>10.2}", r.image, r.faces, r.median_ms),
        }
    }
    match report.peer_median_ms {
        Some(p) => outln!(
            "median over frames: ours {:.2} ms, rustface {:.2} ms, ratio {:.3}",
            report.median_ms,
            p,
            report.median_ms / p
        ),
        None => outln!("median over frames: ours {:.2} ms", report.median_ms),
    }
    Ok(ExitCode::SUCCESS)
}

/// rustface set up as our detector is: the frame rescaled so that `min_face` fills the
/// 40 px window, the same pyramid ratio, step and threshold.
struct Peer {
    inner: Box<dyn rustface::Detector>,
    options: DetectOptions,
}

impl Peer {
    fn new(options: DetectOptions) -> anyhow::Result<Self> {
        let model = rustface::read_model(wavegate::face::DETECTOR_MODEL)?;
        let mut inner = rustface::create_detector_with_model(model);
        inner.set_min_face_size(40);
        inner.set_pyramid_scale_factor(options.pyramid_scale);
        inner.set_slide_window_step(options.step, options.step);
        inner.set_score_thresh(options.score_threshold);
        Ok(Peer { inner, options })
    }

    /// Faces found in `frame`.
    fn detect(&mut self, frame: &wavegate::Plane<u8>) -> usize {
        let scale = 40.0 / self.options.min_face as f32;
        let (w, h) = frame.dims();
        let sw = ((w as f32 * scale).round() as u32).max(40);
        let sh = ((h as f32 * scale).round() as u32).max(40);
        let scaled = image::imageops::resize(
            &to_gray_image(frame),
            sw,
            sh,
            image::imageops::FilterType::Triangle,
        );
        self.inner.set_max_face_size(sw.min(sh));
        let data = rustface::ImageData::new(scaled.as_raw(), sw, sh);
        self.inner.detect(&data).len()
    }
}
