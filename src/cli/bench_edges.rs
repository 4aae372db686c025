//! `wavegate bench edges`: times every edge detector and one-level wavelet transform on one
//! image, single thread, decoding excluded, buffers reused, and reports median/min/max in ms.

use super::out::outln;
use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::str::FromStr;
use std::time::Instant;

use anyhow::Context;
use std::hint::black_box;
use wavegate::edges::EdgeMap;
use wavegate::edges::canny::{Canny, CannyOptions, CannyScratch};
use wavegate::edges::log::{LogDetector, LogOptions, LogScratch};
use wavegate::edges::prewitt::prewitt_into;
use wavegate::edges::roberts::{RobertsOptions, roberts_into};
use wavegate::edges::sobel::{GradientOptions, GradientScratch, sobel_into};
use wavegate::edges::wavelet_edges::{
    WaveletBinaryWorkspace, WaveletEdgeOptions, WaveletEdgeWorkspace, wavelet_binary_into,
    wavelet_edges_into,
};
use wavegate::imageio::{Limits, decode_grey, from_gray_image, read_grey, to_gray_image};
use wavegate::plane::Plane;
use wavegate::wavelet::{Boundary, Level2d, Wavelet, dwt2_into, lwt2_into};

/// The bundled photograph that `--size` resizes (BSDS500 val 253055, see tests/data/images).
const BUNDLED_JPEG: &[u8] = include_bytes!("../../tests/data/images/253055.jpg");
/// Its name in messages and in the report header.
const BUNDLED_NAME: &str = "tests/data/images/253055.jpg";

/// Arguments of `wavegate bench edges`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Every case runs on one thread (inside a one-thread rayon pool), on an \
    image decoded once before timing. Each case first runs its warm-up iterations, then \
    --repeat timed iterations, each timed alone; the buffers are allocated once and reused \
    (the `_into` functions). Iterations are timed by the wall clock, or with --clock cpu by \
    the thread's CPU time, which leaves out time spent preempted by other processes (use it \
    on a busy machine). The transforms (lwt-*, dwt-*) are one-level 2-D forward \
    transforms (periodization mode) of the image converted once to f32. canny and log are \
    the whole detectors (smoothing to 0/255 edges); sobel, prewitt, roberts and wavelet give \
    the grey strength with its gradient; wavelet-binary adds thinning and hysteresis.\n\n\
    With --size (default 640x480) the input is the bundled BSDS500 photograph 253055 \
    (481x321), converted to grey and resized to WxH with a bilinear (triangle) filter: a \
    deterministic natural image at any size. With --image the given file is used as it is.\n\n\
    --json prints [{\"name\", \"median_ms\", \"min_ms\", \"max_ms\"}, ...]; otherwise the \
    paper's two tables are printed: Table 1 the detectors, Table 2 the transforms."
)]
pub struct Args {
    /// Size of the synthetic input, as WIDTHxHEIGHT (the bundled photo, resized).
    #[arg(
        long,
        value_name = "WxH",
        default_value = "640x480",
        conflicts_with = "image"
    )]
    pub size: Size,

    /// Time on this image file instead (decoded once, converted to grey).
    #[arg(long, value_name = "FILE")]
    pub image: Option<PathBuf>,

    /// Timed iterations per case.
    #[arg(long, value_name = "N", default_value = "50")]
    pub repeat: NonZeroUsize,

    /// Untimed warm-up iterations per case [default: max(3, repeat / 10)].
    #[arg(long, value_name = "N")]
    pub warmup: Option<usize>,

    /// Clock of the iterations: wall time, or this thread's CPU time (steadier on a busy
    /// machine: time spent preempted by other processes is not counted).
    #[arg(long, value_enum, default_value_t = Clock::Wall)]
    pub clock: Clock,

    /// Time only these cases (comma-separated names, as --json prints them) [default: all].
    #[arg(long, value_name = "NAME,...", value_delimiter = ',')]
    pub only: Vec<String>,

    /// Also write the exact grey input that was timed as a PNG (for peer comparisons).
    #[arg(long, value_name = "FILE.png")]
    pub save_input: Option<PathBuf>,
}

/// An image size given as `WIDTHxHEIGHT`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Size {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl FromStr for Size {
    type Err = String;

    fn from_str(s: &str) -> Result<Size, String> {
        let limits = Limits::default();
        let (w, h) = s
            .split_once(['x', 'X'])
            .ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT, for example 640x480"))?;
        let parse = |v: &str, what: &str, max: u32| -> Result<u32, String> {
            let n: u32 = v
                .trim()
                .parse()
                .map_err(|_| format!("{s:?}: {what} {v:?} is not a whole number"))?;
            if n < 2 || n > max {
                return Err(format!("{s:?}: {what} {n} is outside 2..={max}"));
            }
            Ok(n)
        };
        Ok(Size {
            width: parse(w, "width", limits.max_width)?,
            height: parse(h, "height", limits.max_height)?,
        })
    }
}

/// The clock that times each iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Clock {
    /// Elapsed (monotonic) time.
    Wall,
    /// CPU time of the timing thread (`CLOCK_THREAD_CPUTIME_ID`; Unix only).
    Cpu,
}

impl Clock {
    /// A reading in seconds (only differences are meaningful).
    pub(crate) fn now(self, origin: Instant) -> anyhow::Result<f64> {
        match self {
            Clock::Wall => Ok(origin.elapsed().as_secs_f64()),
            Clock::Cpu => thread_cpu_seconds(),
        }
    }

    pub(crate) fn label(self) -> &'static str {
        match self {
            Clock::Wall => "wall clock",
            Clock::Cpu => "thread CPU time",
        }
    }
}

/// CPU time consumed so far by the calling thread.
fn thread_cpu_seconds() -> anyhow::Result<f64> {
    wavegate::eval::clock::thread_cpu_seconds().ok_or_else(|| {
        anyhow::anyhow!(
            "--clock cpu: cannot read the thread CPU clock: {} (use --clock wall)",
            std::io::Error::last_os_error()
        )
    })
}

/// Which of the paper's tables a case belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Table {
    /// Table 1: edge detectors.
    Detectors,
    /// Table 2: one-level 2-D transforms.
    Transforms,
}

/// One timed case: a name, its table, the paper's label and the work of one iteration.
struct Case<'a> {
    name: &'static str,
    table: Table,
    paper: &'static str,
    run: Box<dyn FnMut() -> wavegate::Result<()> + 'a>,
}

/// The timing of one case, as `--json` prints it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Timing {
    /// Case name (`sobel`, ..., `dwt-db2`).
    pub name: &'static str,
    /// Median over the timed iterations, in milliseconds.
    pub median_ms: f64,
    /// Fastest iteration, in milliseconds.
    pub min_ms: f64,
    /// Slowest iteration, in milliseconds.
    pub max_ms: f64,
}

/// Runs `wavegate bench edges`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let (input, source) = match &args.image {
        Some(path) => (
            read_grey(path, &Limits::default())?,
            path.display().to_string(),
        ),
        None => (
            synthetic(args.size)?,
            format!(
                "{BUNDLED_NAME} resized to {}x{}",
                args.size.width, args.size.height
            ),
        ),
    };
    if let Some(path) = &args.save_input {
        wavegate::imageio::write_png_grey(path, &input)?;
    }
    let repeat = args.repeat.get();
    let warmup = args.warmup.unwrap_or((repeat / 10).max(3));

    let input_f32 = input.to_f32();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .context("cannot build the one-thread pool")?;
    let (timings, tables) = pool.install(|| -> anyhow::Result<_> {
        let mut cases = cases(&input, &input_f32)?;
        if !args.only.is_empty() {
            if let Some(bad) = args
                .only
                .iter()
                .find(|n| !cases.iter().any(|c| c.name == *n))
            {
                let names: Vec<&str> = cases.iter().map(|c| c.name).collect();
                anyhow::bail!(
                    "--only {bad:?}: no such case (expected some of {})",
                    names.join(", ")
                );
            }
            cases.retain(|c| args.only.iter().any(|n| n == c.name));
        }
        let mut timings = Vec::with_capacity(cases.len());
        let mut tables = Vec::with_capacity(cases.len());
        for case in &mut cases {
            let t = time_case(case, warmup, repeat, args.clock)
                .with_context(|| format!("bench case {} failed", case.name))?;
            timings.push(t);
            tables.push((case.table, case.paper));
        }
        Ok((timings, tables))
    })?;

    if json {
        outln!("{}", serde_json::to_string(&timings)?);
    } else {
        let setup = Setup {
            source: &source,
            repeat,
            warmup,
            clock: args.clock,
        };
        print_tables(&input, &setup, &timings, &tables)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The bundled photograph, grey, resized to `size` with a bilinear filter.
pub(super) fn synthetic(size: Size) -> anyhow::Result<Plane<u8>> {
    let photo = decode_grey(BUNDLED_JPEG, Path::new(BUNDLED_NAME), &Limits::default())?;
    let resized = image::imageops::resize(
        &to_gray_image(&photo),
        size.width,
        size.height,
        image::imageops::FilterType::Triangle,
    );
    Ok(from_gray_image(&resized))
}

/// Every case, in the order `--json` lists them (issue 2's names). Setup that a real pipeline
/// does once (detector kernels, buffers, the f32 copy of the input) happens here, untimed.
fn cases<'a>(input: &'a Plane<u8>, input_f32: &'a Plane<f32>) -> anyhow::Result<Vec<Case<'a>>> {
    let mut out: Vec<Case<'a>> = Vec::new();
    let gradient = GradientOptions::default();

    let (mut scratch, mut map) = (GradientScratch::default(), EdgeMap::new(0, 0));
    out.push(Case {
        name: "sobel",
        table: Table::Detectors,
        paper: "Sobel",
        run: Box::new(move || {
            sobel_into(input, &gradient, &mut scratch, &mut map);
            black_box(&map);
            Ok(())
        }),
    });

    let (mut scratch, mut map) = (GradientScratch::default(), EdgeMap::new(0, 0));
    out.push(Case {
        name: "prewitt",
        table: Table::Detectors,
        paper: "Prewitt",
        run: Box::new(move || {
            prewitt_into(input, &gradient, &mut scratch, &mut map);
            black_box(&map);
            Ok(())
        }),
    });

    let roberts = RobertsOptions::default();
    let mut map = EdgeMap::new(0, 0);
    out.push(Case {
        name: "roberts",
        table: Table::Detectors,
        paper: "Roberts",
        run: Box::new(move || {
            roberts_into(input, &roberts, &mut map);
            black_box(&map);
            Ok(())
        }),
    });

    let canny = Canny::new(&CannyOptions::default())?;
    let (mut scratch, mut edges) = (CannyScratch::default(), Plane::new(0, 0));
    out.push(Case {
        name: "canny",
        table: Table::Detectors,
        paper: "Canny",
        run: Box::new(move || {
            black_box(canny.detect_into(input, &mut scratch, &mut edges));
            black_box(&edges);
            Ok(())
        }),
    });

    let log = LogDetector::new(&LogOptions::default())?;
    let (mut scratch, mut edges) = (LogScratch::default(), Plane::new(0, 0));
    out.push(Case {
        name: "log",
        table: Table::Detectors,
        paper: "zero-cross (LoG)",
        run: Box::new(move || {
            black_box(log.detect_into(input, &mut scratch, &mut edges));
            black_box(&edges);
            Ok(())
        }),
    });

    // The colour boundary detector on the grey input as R = G = B: the same work per pixel
    // as a colour photograph (every channel's bands are computed whatever their values).
    let rgb: Plane<[u8; 3]> = Plane::from_fn(input.width(), input.height(), |x, y| {
        let v = input.get(x, y);
        [v, v, v]
    });
    let options = wavegate::edges::boundary::BoundaryOptions::default();
    let (mut ws, mut map) = (
        wavegate::edges::boundary::BoundaryWorkspace::new(),
        EdgeMap::new(0, 0),
    );
    out.push(Case {
        name: "boundary",
        table: Table::Detectors,
        paper: "colour wavelet boundaries (fitted on BSDS train)",
        run: Box::new(move || {
            wavegate::edges::boundary::boundary_edges_into(&rgb, &options, &mut ws, &mut map)?;
            black_box(&map);
            Ok(())
        }),
    });

    let options = WaveletEdgeOptions::default();
    let (mut ws, mut map) = (WaveletEdgeWorkspace::new(), EdgeMap::new(0, 0));
    out.push(Case {
        name: "wavelet",
        table: Table::Detectors,
        paper: "proposed (grey strength)",
        run: Box::new(move || {
            wavelet_edges_into(input, &options, &mut ws, &mut map)?;
            black_box(&map);
            Ok(())
        }),
    });

    let options = WaveletEdgeOptions::default();
    let (mut ws, mut edges) = (WaveletBinaryWorkspace::new(), Plane::new(0, 0));
    out.push(Case {
        name: "wavelet-binary",
        table: Table::Detectors,
        paper: "proposed + thin + hysteresis",
        run: Box::new(move || {
            black_box(wavelet_binary_into(
                input, &options, None, &mut ws, &mut edges,
            )?);
            black_box(&edges);
            Ok(())
        }),
    });

    for (name, wavelet) in [
        ("lwt-lazy", Wavelet::Lazy),
        ("lwt-haar", Wavelet::Haar),
        ("lwt-db2", Wavelet::Db2),
        ("lwt-cdf53", Wavelet::Cdf53),
        ("lwt-cdf97", Wavelet::Cdf97),
    ] {
        let mut level = Level2d::new();
        out.push(Case {
            name,
            table: Table::Transforms,
            paper: paper_transform(name),
            run: Box::new(move || {
                lwt2_into(input_f32, wavelet, TRANSFORM_BOUNDARY, &mut level)?;
                black_box(&level);
                Ok(())
            }),
        });
    }
    for (name, wavelet) in [("dwt-haar", Wavelet::Haar), ("dwt-db2", Wavelet::Db2)] {
        let mut level = Level2d::new();
        out.push(Case {
            name,
            table: Table::Transforms,
            paper: paper_transform(name),
            run: Box::new(move || {
                dwt2_into(input_f32, wavelet, TRANSFORM_BOUNDARY, &mut level)?;
                black_box(&level);
                Ok(())
            }),
        });
    }
    Ok(out)
}

/// The boundary mode of the timed transforms (exact half-size bands, no redundancy).
const TRANSFORM_BOUNDARY: Boundary = Boundary::Periodization;

/// The paper's label of a transform case.
fn paper_transform(name: &str) -> &'static str {
    match name {
        "lwt-lazy" => "LWT lazy",
        "lwt-haar" => "LWT Haar",
        "lwt-db2" => "LWT db2",
        "lwt-cdf53" => "LWT CDF 5/3 (extra)",
        "lwt-cdf97" => "LWT CDF 9/7 (extra)",
        "dwt-haar" => "DWT Haar",
        "dwt-db2" => "DWT db2",
        _ => "",
    }
}

/// Warms up, then times `repeat` iterations one by one with `clock`.
fn time_case(
    case: &mut Case<'_>,
    warmup: usize,
    repeat: usize,
    clock: Clock,
) -> anyhow::Result<Timing> {
    time_run(case.name, &mut case.run, warmup, repeat, clock)
}

/// Runs `run` `warmup` times untimed, then times `repeat` runs one by one with `clock`.
pub(super) fn time_run(
    name: &'static str,
    run: &mut dyn FnMut() -> wavegate::Result<()>,
    warmup: usize,
    repeat: usize,
    clock: Clock,
) -> anyhow::Result<Timing> {
    for _ in 0..warmup {
        run()?;
    }
    let origin = Instant::now();
    let mut ms = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let start = clock.now(origin)?;
        run()?;
        ms.push((clock.now(origin)? - start) * 1e3);
    }
    let s = summarise(&mut ms);
    // A tenth of a microsecond is below the clock's noise; keep the JSON short.
    let round = |v: f64| (v * 1e4).round() / 1e4;
    Ok(Timing {
        name,
        median_ms: round(s.median),
        min_ms: round(s.min),
        max_ms: round(s.max),
    })
}

/// Median, minimum and maximum of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Spread {
    pub(crate) median: f64,
    pub(crate) min: f64,
    pub(crate) max: f64,
}

/// Sorts `ms` and summarises it; the median of an even count is the mean of the middle two.
pub(crate) fn summarise(ms: &mut [f64]) -> Spread {
    if ms.is_empty() {
        return Spread {
            median: f64::NAN,
            min: f64::NAN,
            max: f64::NAN,
        };
    }
    ms.sort_by(f64::total_cmp);
    let n = ms.len();
    let median = if n % 2 == 1 {
        ms[n / 2]
    } else {
        0.5 * (ms[n / 2 - 1] + ms[n / 2])
    };
    Spread {
        median,
        min: ms[0],
        max: ms[n - 1],
    }
}

/// How the timings were taken, for the report header.
struct Setup<'a> {
    source: &'a str,
    repeat: usize,
    warmup: usize,
    clock: Clock,
}

/// Prints the two tables in the paper's row order.
fn print_tables(
    input: &Plane<u8>,
    setup: &Setup<'_>,
    timings: &[Timing],
    tables: &[(Table, &'static str)],
) -> anyhow::Result<()> {
    outln!(
        "wavegate bench edges: {}x{} grey from {}; one thread; {} warm-up + {} timed runs per case; {}",
        input.width(),
        input.height(),
        setup.source,
        setup.warmup,
        setup.repeat,
        setup.clock.label()
    );
    for (table, title, order) in [
        (
            Table::Detectors,
            "Table 1: edge detectors",
            &[
                "sobel",
                "canny",
                "prewitt",
                "log",
                "roberts",
                "wavelet",
                "wavelet-binary",
                "boundary",
            ][..],
        ),
        (
            Table::Transforms,
            "Table 2: one-level 2-D transforms",
            &[
                "dwt-haar",
                "lwt-haar",
                "lwt-lazy",
                "dwt-db2",
                "lwt-db2",
                "lwt-cdf53",
                "lwt-cdf97",
            ][..],
        ),
    ] {
        let present = |name: &&str| timings.iter().any(|t| t.name == *name);
        if !order.iter().any(present) {
            continue;
        }
        outln!();
        outln!("{title}");
        outln!(
            "  {:<16} {:<30} {:>10} {:>10} {:>10}",
            "name",
            "paper",
            "median ms",
            "min ms",
            "max ms"
        );
        for name in order {
            let found = timings
                .iter()
                .zip(tables)
                .find(|(t, (tab, _))| t.name == *name && *tab == table);
            if let Some((t, (_, paper))) = found {
                outln!(
                    "  {:<16} {:<30} {:>10.3} {:>10.3} {:>10.3}",
                    t.name,
                    paper,
                    t.median_ms,
                    t.min_ms,
                    t.max_ms
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_parses_and_validates() {
        assert_eq!(
            "640x480".parse::<Size>(),
            Ok(Size {
                width: 640,
                height: 480
            })
        );
        assert_eq!(
            "1920X1080".parse::<Size>().map(|s| (s.width, s.height)),
            Ok((1920, 1080))
        );
        for bad in [
            "640", "x480", "640x", "0x10", "1x10", "-3x4", "20000x10", "axb",
        ] {
            let err = bad.parse::<Size>().unwrap_err();
            assert!(err.contains(bad), "{err}");
        }
    }

    #[cfg(unix)]
    #[test]
    fn thread_cpu_clock_advances_with_work_not_with_sleep() {
        let t0 = thread_cpu_seconds().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(30));
        let t1 = thread_cpu_seconds().unwrap();
        // A fixed amount of work (about 10 ms of CPU), however busy the machine is.
        let mut x = 0u64;
        for _ in 0..10_000_000 {
            x = black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
        let t2 = thread_cpu_seconds().unwrap();
        assert!(t1 - t0 < 0.02, "sleeping used {} s of CPU", t1 - t0);
        assert!(t2 - t1 > 0.001, "the work used only {} s of CPU", t2 - t1);
    }

    #[test]
    fn spread_of_odd_and_even_samples() {
        let s = summarise(&mut [5.0, 1.0, 3.0]);
        assert_eq!((s.median, s.min, s.max), (3.0, 1.0, 5.0));
        let s = summarise(&mut [4.0, 1.0, 2.0, 8.0]);
        assert_eq!((s.median, s.min, s.max), (3.0, 1.0, 8.0));
        assert!(summarise(&mut []).median.is_nan());
    }

    #[test]
    fn synthetic_input_is_deterministic_and_natural() {
        let a = synthetic(Size {
            width: 64,
            height: 48,
        })
        .unwrap();
        let b = synthetic(Size {
            width: 64,
            height: 48,
        })
        .unwrap();
        assert_eq!(a, b);
        assert_eq!(a.dims(), (64, 48));
        // A photograph, not a flat or constant test card: many distinct grey levels.
        let mut seen = [false; 256];
        for &v in a.data() {
            seen[usize::from(v)] = true;
        }
        assert!(seen.iter().filter(|&&s| s).count() > 50);
    }
}
