//! `wavegate bench robot`: times the exact distance transform, the whole obstacle step and the
//! force on one frame, single thread, buffers reused, and reports median/min/max in ms.

use std::hint::black_box;
use std::io::Write;
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use wavegate::edges::EdgeMap;
use wavegate::edges::wavelet_edges::{WaveletEdgeWorkspace, wavelet_edges_into};
use wavegate::gallery::{AuditLog, AuditPolicy, Checkpoint, CheckpointOptions, Gallery};
use wavegate::hri::{FrameInfo, Hri, HriOptions};
use wavegate::imageio::{Limits, read_grey, write_png_grey};
use wavegate::plane::Plane;
use wavegate::robot::{
    DistanceField, DistanceWorkspace, distance_transform_into, distance_transform_squared_into,
};
use wavegate::robot::{Footprint, Point};
use wavegate::robot::{ForceFilter, ForceWorkspace, SmoothingOptions};
use wavegate::robot::{ObstacleReading, ObstacleStep, ObstacleStepOptions, ObstacleWorkspace};

use super::bench_edges::{Clock, Size, Timing, synthetic, time_run};
use super::verify::resolve_key;

/// Arguments of `wavegate bench robot`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Every case runs on one thread, on a frame made once before timing: the \
    bundled BSDS500 photograph 253055 in grey, resized to --size. The buffers are allocated \
    once and reused (the `_into` functions); each case first runs its warm-up iterations, \
    then --repeat timed iterations, each timed alone, by the wall clock or (--clock cpu) by \
    the thread's CPU time.\n\n\
    Cases: edt = the exact Euclidean distance transform with its feature transform, on the \
    frame's obstacle mask (the wavelet edges kept as obstacles, default options); \
    edt-squared = the same distances without the feature transform (what the obstacle step \
    of a point or circle footprint computes); obstacles = \
    the whole obstacle step from the grey frame (wavelet edges, thinning, hysteresis, \
    strength and length filter, distance transform, clearance, 16 control points, 16-sector \
    scan, force) for a circular robot of radius height/10 centred at (width/2, 7/8 height); \
    obstacles-from-edges = the same step from an already computed edge map (what a loop \
    sharing one wavelet transform per frame pays on top of it); force = the force law on \
    the step's report and the One-Euro smoothing with rate limit.\n\n\
    hri (with --gallery, a gallery enrolled from whole frames, key from WAVEGATE_KEY) = \
    one step of the HRI loop on the frame with --face (a whole camera frame holding a face) \
    pasted at its top centre: the wavelet edges, the obstacle step, face detection, \
    identification, the identity vote, the force smoothing (its audit line goes to a \
    temporary file, written once: the loop records changes only).\n\n\
    --json prints [{\"name\", \"median_ms\", \"min_ms\", \"max_ms\"}, ...]. --save-mask \
    writes the obstacle mask the edt case times (255 = obstacle), for peer comparisons."
)]
pub struct Args {
    /// Size of the frame, as WIDTHxHEIGHT (the bundled photo, resized).
    #[arg(long, value_name = "WxH", default_value = "640x480")]
    pub size: Size,

    /// Timed iterations per case.
    #[arg(long, value_name = "N", default_value = "50")]
    pub repeat: NonZeroUsize,

    /// Untimed warm-up iterations per case [default: max(3, repeat / 10)].
    #[arg(long, value_name = "N")]
    pub warmup: Option<usize>,

    /// Clock of the iterations: wall time, or this thread's CPU time.
    #[arg(long, value_enum, default_value_t = Clock::Wall)]
    pub clock: Clock,

    /// Also write the obstacle mask that the edt case times, as a PNG.
    #[arg(long, value_name = "FILE.png")]
    pub save_mask: Option<PathBuf>,

    /// A gallery enrolled from whole frames: adds the `hri` case.
    #[arg(long, value_name = "DIR")]
    pub gallery: Option<PathBuf>,

    /// The camera frame with a face that the `hri` case pastes into the photo.
    #[arg(
        long,
        value_name = "IMAGE",
        default_value = "tests/data/faces/yale/subject02.normal.png"
    )]
    pub face: PathBuf,
}

/// One timed case.
struct Case<'a> {
    name: &'static str,
    run: Box<dyn FnMut() -> wavegate::Result<()> + 'a>,
}

/// Runs `wavegate bench robot`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let frame = synthetic(args.size)?;
    let (w, h) = frame.dims();
    let footprint = Footprint::Circle {
        centre: Point::new(w as f32 / 2.0, (h as f32 * 7.0 / 8.0).floor()),
        radius: (h as f32 / 10.0).max(1.0),
    };
    let options = ObstacleStepOptions::default();
    let step = ObstacleStep::new(&footprint, w, h, None, &options)?;
    let (mut ws, mut reading) = (ObstacleWorkspace::new(), ObstacleReading::new());
    step.from_frame_into(&frame, &mut ws, &mut reading)?;
    let mask = ws.image_mask().clone();
    if let Some(path) = &args.save_mask {
        write_png_grey(path, &mask)?;
    }
    let mut map = EdgeMap::new(0, 0);
    wavelet_edges_into(
        &frame,
        &options.mask.edges,
        &mut WaveletEdgeWorkspace::new(),
        &mut map,
    )?;

    let repeat = args.repeat.get();
    let warmup = args.warmup.unwrap_or((repeat / 10).max(3));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .context("cannot build the one-thread pool")?;
    let inputs = Inputs {
        mask: &mask,
        frame: &frame,
        map: &map,
        step: &step,
        reading: &reading,
    };
    let mut timings = pool.install(|| time_all(&inputs, warmup, repeat, args.clock))?;
    if let Some(gallery) = &args.gallery {
        let face = read_grey(&args.face, &Limits::default())?;
        let frame = paste_top_centre(&frame, &face);
        let audit =
            std::env::temp_dir().join(format!("wavegate-bench-hri-{}.log", std::process::id()));
        let timed = pool.install(|| {
            time_hri(
                gallery, &audit, &footprint, &frame, warmup, repeat, args.clock,
            )
        });
        let _ = std::fs::remove_file(&audit);
        timings.push(timed?);
    }

    let mut stdout = std::io::stdout().lock();
    let written = if json {
        writeln!(stdout, "{}", serde_json::to_string(&timings)?)
    } else {
        print_table(&mut stdout, &frame, &args, warmup, &timings)
    };
    match written {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(ExitCode::SUCCESS),
        other => {
            other.context("cannot write to stdout")?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `face` pasted over `frame` at its top centre (cropped to the frame).
fn paste_top_centre(frame: &Plane<u8>, face: &Plane<u8>) -> Plane<u8> {
    let (w, h) = frame.dims();
    let x0 = w.saturating_sub(face.width()) / 2;
    Plane::from_fn(w, h, |x, y| {
        if x >= x0 && x - x0 < face.width() && y < face.height() {
            face.get(x - x0, y)
        } else {
            frame.get(x, y)
        }
    })
}

/// Times one HRI step on `frame` (inside the one-thread pool).
fn time_hri(
    gallery: &std::path::Path,
    audit: &std::path::Path,
    footprint: &Footprint,
    frame: &Plane<u8>,
    warmup: usize,
    repeat: usize,
    clock: Clock,
) -> anyhow::Result<Timing> {
    let key = resolve_key(None, gallery)?;
    let options = CheckpointOptions {
        audit_log: AuditLog::File(audit.to_path_buf()),
        audit_policy: AuditPolicy::ChangesOnly,
        ..CheckpointOptions::default()
    };
    let checkpoint = Checkpoint::new(Gallery::open(gallery, &key)?, options)?;
    let (w, h) = frame.dims();
    let mut hri = Hri::new(checkpoint, footprint, w, h, &HriOptions::default())?;
    let mut index = 0u64;
    let mut run = || {
        let out = hri.step(frame, FrameInfo::recorded(index, 30.0))?;
        index += 1;
        black_box(out);
        Ok(())
    };
    time_run("hri", &mut run, warmup, repeat, clock).context("bench case hri failed")
}

/// What the cases run on, made once before timing.
#[derive(Clone, Copy)]
struct Inputs<'a> {
    mask: &'a Plane<u8>,
    frame: &'a Plane<u8>,
    map: &'a EdgeMap,
    step: &'a ObstacleStep,
    reading: &'a ObstacleReading,
}

/// Builds and times every case (inside the one-thread pool).
fn time_all(
    inputs: &Inputs<'_>,
    warmup: usize,
    repeat: usize,
    clock: Clock,
) -> anyhow::Result<Vec<Timing>> {
    let Inputs {
        mask: mask_ref,
        frame: frame_ref,
        map: map_ref,
        step: step_ref,
        reading: reading_ref,
    } = *inputs;
    let force = step_ref.options().force;
    let mut cases: Vec<Case<'_>> = Vec::new();
    let (mut edt_ws, mut field) = (DistanceWorkspace::new(), DistanceField::new());
    cases.push(Case {
        name: "edt",
        run: Box::new(move || {
            distance_transform_into(mask_ref, &mut edt_ws, &mut field)?;
            black_box(&field);
            Ok(())
        }),
    });
    let (mut sq_ws, mut sq_field) = (DistanceWorkspace::new(), DistanceField::new());
    cases.push(Case {
        name: "edt-squared",
        run: Box::new(move || {
            distance_transform_squared_into(mask_ref, &mut sq_ws, &mut sq_field)?;
            black_box(&sq_field);
            Ok(())
        }),
    });
    let (mut ws1, mut out1) = (ObstacleWorkspace::new(), ObstacleReading::new());
    cases.push(Case {
        name: "obstacles",
        run: Box::new(move || {
            step_ref.from_frame_into(frame_ref, &mut ws1, &mut out1)?;
            black_box(&out1);
            Ok(())
        }),
    });
    let (mut ws2, mut out2) = (ObstacleWorkspace::new(), ObstacleReading::new());
    cases.push(Case {
        name: "obstacles-from-edges",
        run: Box::new(move || {
            step_ref.from_edge_map_into(map_ref, &mut ws2, &mut out2)?;
            black_box(&out2);
            Ok(())
        }),
    });
    let mut filter = ForceFilter::new(&SmoothingOptions::default())?;
    let mut force_ws = ForceWorkspace::new();
    cases.push(Case {
        name: "force",
        run: Box::new(move || {
            let raw = force.force_into(
                &reading_ref.report,
                step_ref.robot(),
                mask_ref,
                &mut force_ws,
            );
            black_box(filter.update(black_box(raw), 1.0 / 30.0)?);
            Ok(())
        }),
    });

    cases
        .iter_mut()
        .map(|c| {
            time_run(c.name, &mut c.run, warmup, repeat, clock)
                .with_context(|| format!("bench case {} failed", c.name))
        })
        .collect()
}

fn print_table(
    out: &mut impl Write,
    frame: &Plane<u8>,
    args: &Args,
    warmup: usize,
    timings: &[Timing],
) -> std::io::Result<()> {
    writeln!(
        out,
        "wavegate bench robot: {}x{} grey (bundled photo, resized); one thread; {} warm-up + {} timed runs per case; {}",
        frame.width(),
        frame.height(),
        warmup,
        args.repeat,
        args.clock.label()
    )?;
    writeln!(
        out,
        "  {:<22} {:>10} {:>10} {:>10}",
        "name", "median ms", "min ms", "max ms"
    )?;
    for t in timings {
        writeln!(
            out,
            "  {:<22} {:>10.3} {:>10.3} {:>10.3}",
            t.name, t.median_ms, t.min_ms, t.max_ms
        )?;
    }
    Ok(())
}
