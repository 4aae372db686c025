//! `wavegate predict`: every predictor on a frame sequence, scored against the true frames.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use wavegate::Plane;
use wavegate::eval::prediction::{FrameRange, PredictionRun, run_prediction, triptych};
use wavegate::imageio::{Limits, read_grey_frames, read_grey_sequence, write_png_grey};
use wavegate::predict::Method;

/// Arguments of `wavegate predict`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "For each target frame t (default every frame from the third on), \
    every method predicts frame t from the frames before it and is scored against the true \
    frame t: PSNR (peak 255) and SSIM (scikit-image's defaults). The table gives the means, \
    the gain in mean PSNR over repeating frame t-1, and the median thread CPU time of one \
    prediction. repeat is always run (the gains are over it).\n\n\
    Methods: repeat (frame t-1), linear (2 f[t-1] - f[t-2]), block (16x16 block matching, \
    full search +-16 px, constant motion), block8 (8x8 blocks), block-diamond (16x16, \
    diamond search), wavelet (motion fitted on the Haar lifting approximation bands coarse \
    to fine, robust IRLS, bilinear warp, scene-cut and static-region fallback to repeat).\n\n\
    With -o, the chosen frames (--save) are written as DIR/frame_TTT_METHOD.png: truth | \
    prediction | absolute error times --error-gain."
)]
pub struct Args {
    /// A directory of frames (PNG, PGM, ... in name order).
    #[arg(long, value_name = "DIR", conflicts_with = "frames")]
    pub dir: Option<PathBuf>,

    /// Frame files in order (instead of --dir).
    #[arg(value_name = "FRAMES")]
    pub frames: Vec<PathBuf>,

    /// Methods to run, comma-separated (default all).
    #[arg(long, value_name = "M,...", value_delimiter = ',')]
    pub method: Vec<String>,

    /// First target frame, an index into the sequence (default 2; at least 1).
    #[arg(long, value_name = "N")]
    pub from: Option<usize>,

    /// Last target frame, inclusive (default the last frame).
    #[arg(long, value_name = "N")]
    pub to: Option<usize>,

    /// Directory for the pictures (created if missing).
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,

    /// Target frames to picture with -o, comma-separated (default the first, middle and last).
    #[arg(long, value_name = "T,...", value_delimiter = ',')]
    pub save: Vec<usize>,

    /// Factor on the absolute error in the pictures (1 shows it as is).
    #[arg(long, value_name = "K", default_value_t = 4)]
    pub error_gain: u8,

    /// Print the per-frame scores as a table too (they are always in --json).
    #[arg(long)]
    pub per_frame: bool,
}

fn load(paths: &[PathBuf]) -> anyhow::Result<Vec<Plane<u8>>> {
    if paths.len() < 2 {
        bail!(
            "need at least 2 frames to predict from, got {} (give --dir DIR or frame files)",
            paths.len()
        );
    }
    Ok(read_grey_frames(paths, &Limits::default())?)
}

fn methods(names: &[String]) -> anyhow::Result<Vec<Method>> {
    let mut list = vec![Method::Repeat];
    if names.is_empty() {
        list.extend(Method::ALL.into_iter().filter(|&m| m != Method::Repeat));
        return Ok(list);
    }
    for name in names {
        let m: Method = name.trim().parse()?;
        if !list.contains(&m) {
            list.push(m);
        }
    }
    Ok(list)
}

/// Runs `wavegate predict`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let methods = methods(&args.method)?;
    let (source, frames) = match &args.dir {
        // The same reader as `wavegate teleop` (name order, one size, at least two).
        Some(dir) => (
            dir.display().to_string(),
            read_grey_sequence(dir, &Limits::default(), 2)?,
        ),
        None => (
            args.frames
                .first()
                .map_or(String::new(), |p| p.display().to_string()),
            load(&args.frames)?,
        ),
    };
    let last = frames.len() - 1;
    let range = FrameRange {
        from: args.from.unwrap_or(2.min(last)),
        to: args.to.unwrap_or(last),
    };
    if range.from == 0 || range.from > range.to || range.to > last {
        bail!(
            "--from {} --to {}: expected 1 <= from <= to <= {last} (the frames are numbered 0..={last})",
            range.from,
            range.to
        );
    }
    let save: Vec<usize> = if args.save.is_empty() {
        vec![range.from, (range.from + range.to) / 2, range.to]
    } else {
        args.save.clone()
    };
    // A frame outside the range is never predicted, so it would never be written.
    if let Some(t) = save.iter().find(|t| !(range.from..=range.to).contains(*t)) {
        bail!(
            "--save {t}: expected a frame from {} to {} (the range predicted)",
            range.from,
            range.to
        );
    }
    if let Some(dir) = &args.output {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the output directory", dir.display()))?;
    }
    let mut predictors: Vec<_> = methods.iter().map(|m| m.predictor()).collect();
    let outdir = args.output.as_deref();
    let run = run_prediction(
        &frames,
        &mut predictors,
        range,
        |t, k, truth, prediction| {
            let Some(dir) = outdir.filter(|_| save.contains(&t)) else {
                return Ok(());
            };
            let picture = triptych(truth, prediction, args.error_gain)?;
            let name = format!("frame_{t:03}_{}.png", methods[k].name());
            write_png_grey(dir.join(name), &picture)
        },
    )?;
    let mut out = std::io::stdout().lock();
    match print(
        &mut out,
        &run,
        (&source, frames.len()),
        json,
        args.per_frame,
        outdir,
    ) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(ExitCode::SUCCESS),
        Err(e) => Err(e).context("cannot write to standard output"),
        Ok(()) => Ok(ExitCode::SUCCESS),
    }
}

fn print(
    out: &mut impl Write,
    run: &PredictionRun,
    (source, total): (&str, usize),
    json: bool,
    per_frame: bool,
    outdir: Option<&Path>,
) -> std::io::Result<()> {
    if json {
        let text = serde_json::to_string(run).map_err(std::io::Error::other)?;
        return writeln!(out, "{text}");
    }
    let (first, last) = match (run.per_frame.first(), run.per_frame.last()) {
        (Some(a), Some(b)) => (a.frame, b.frame),
        _ => (0, 0),
    };
    writeln!(
        out,
        "wavegate predict: {} target frames ({first}..={last}) of {} from {}; one thread, CPU time",
        run.frames, total, source
    )?;
    writeln!(
        out,
        "{:<14} {:>10} {:>8} {:>12} {:>10}",
        "method", "PSNR dB", "SSIM", "gain dB", "ms/frame"
    )?;
    for m in &run.methods {
        writeln!(
            out,
            "{:<14} {:>10.2} {:>8.4} {:>+12.2} {:>10.2}",
            m.method, m.psnr_mean, m.ssim_mean, m.gain_db_over_repeat, m.ms_median
        )?;
    }
    if per_frame {
        write!(out, "{:>6}", "frame")?;
        for m in &run.methods {
            write!(out, " {:>14}", m.method)?;
        }
        writeln!(out)?;
        for f in &run.per_frame {
            write!(out, "{:>6}", f.frame)?;
            for s in &f.results {
                write!(out, " {:>14.2}", s.psnr)?;
            }
            writeln!(out)?;
        }
    }
    if let Some(dir) = outdir {
        writeln!(out, "pictures in {}", dir.display())?;
    }
    Ok(())
}
