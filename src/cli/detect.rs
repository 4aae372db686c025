//! `wavegate detect`: find faces in a whole frame, print their boxes, optionally draw them.

use super::out::{errln, outln};
use std::path::PathBuf;
use std::process::ExitCode;

use image::Rgb;
use imageproc::drawing::draw_hollow_rect_mut;
use imageproc::rect::Rect;

use wavegate::face::{DetectOptions, FaceBox, FaceDetector};
use wavegate::imageio::{Limits, read_grey, to_gray_image};

/// Arguments of `wavegate detect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The frame to search (PNG, JPEG, PGM, BMP, GIF or TIFF); `-` reads one image from stdin.
    pub image: PathBuf,
    /// Write the frame with the boxes drawn (largest face in green, others in red).
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Smallest face side searched, in pixels (at least 20).
    #[arg(long, default_value_t = DetectOptions::default().min_face)]
    pub min_face: u32,
    /// Largest face side searched, in pixels.
    #[arg(long, default_value_t = DetectOptions::default().max_face)]
    pub max_face: u32,
    /// Also time N runs (decode + detect, and decode + detect + align + normalise +
    /// features) by this thread's CPU time and print the medians in milliseconds on stderr
    /// (or in the JSON).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub repeat: Option<u32>,
}

/// Runs the command: exit 0 with faces, 1 when none was found, 2 on error.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let options = DetectOptions {
        min_face: args.min_face,
        max_face: args.max_face,
        ..DetectOptions::default()
    };
    if let Some(out) = &args.output {
        super::picture::check_output(out, json)?;
    }
    if args.repeat.is_some() && super::input::is_stdin(&args.image) {
        anyhow::bail!("--repeat reads the image again for every run: give a file, not `-` (stdin)");
    }
    let frame = super::input::read_grey_input(&args.image, &Limits::default())?;
    let mut detector = FaceDetector::new(options)?;
    let boxes = detector.detect(&frame)?;
    let to_stdout = args.output.as_deref().is_some_and(|o| o.as_os_str() == "-");
    if let Some(out) = &args.output {
        draw(&frame, &boxes, out)?;
        if !json && !to_stdout {
            outln!("wrote {}", out.display());
        }
    }
    let timing = match args.repeat {
        Some(n) => Some(time_runs(&args.image, options, n)?),
        None => None,
    };
    if json {
        match timing {
            Some(t) => {
                let report = wavegate::face::DetectTiming {
                    schema_version: wavegate::SCHEMA_VERSION,
                    faces: boxes.clone(),
                    detect_ms_median: t.0,
                    pipeline_ms_median: t.1,
                };
                outln!("{}", serde_json::to_string(&report)?)
            }
            None => outln!("{}", serde_json::to_string(&boxes)?),
        }
    } else if let Some(t) = timing {
        errln!(
            "median over {} runs: decode+detect {:.2} ms, decode+detect+align+normalise+features {:.2} ms",
            args.repeat.unwrap_or(1),
            t.0,
            t.1
        );
    }
    if !json && boxes.is_empty() {
        errln!(
            "wavegate: no face found in {} (searched faces from {} px up to {})",
            args.image.display(),
            options.min_face,
            if options.max_face == DetectOptions::WHOLE_FRAME {
                "the whole frame".to_string()
            } else {
                format!("{} px", options.max_face)
            }
        );
    } else if !json && to_stdout {
        for (i, b) in boxes.iter().enumerate() {
            errln!("{}", face_line(i, b));
        }
    } else if !json {
        for (i, b) in boxes.iter().enumerate() {
            outln!("{}", face_line(i, b));
        }
    }
    Ok(if boxes.is_empty() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Median milliseconds of (decode + detect) and (decode + whole face chain + features), by
/// the thread's CPU time (the wall clock where there is none).
fn time_runs(path: &std::path::Path, options: DetectOptions, n: u32) -> anyhow::Result<(f64, f64)> {
    use super::bench_edges::{Clock, time_run};
    use wavegate::face::{Acquisition, FacePipeline, PipelineOptions, features};
    let clock = if wavegate::eval::clock::thread_cpu_seconds().is_some() {
        Clock::Cpu
    } else {
        Clock::Wall
    };
    let mut detector = FaceDetector::new(options)?;
    let mut pipeline = FacePipeline::new(PipelineOptions {
        detect: options,
        ..PipelineOptions::default()
    })?;
    let mut detect = || {
        let frame = read_grey(path, &Limits::default())?;
        std::hint::black_box(detector.detect(&frame)?);
        Ok(())
    };
    let a = time_run("detect", &mut detect, 0, n as usize, clock)?;
    let mut chain = || {
        let frame = read_grey(path, &Limits::default())?;
        if let Some(face) = pipeline.normalise(&frame, Acquisition::Frame)? {
            std::hint::black_box(features(&face));
        }
        Ok(())
    };
    let b = time_run("chain", &mut chain, 0, n as usize, clock)?;
    Ok((a.median_ms, b.median_ms))
}

fn draw(
    frame: &wavegate::Plane<u8>,
    boxes: &[FaceBox],
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let mut rgb = image::DynamicImage::ImageLuma8(to_gray_image(frame)).to_rgb8();
    for (i, b) in boxes.iter().enumerate() {
        let colour = if i == 0 {
            Rgb([0, 220, 0])
        } else {
            Rgb([230, 0, 0])
        };
        // Two nested rectangles for a 2 px line.
        for inset in 0..2u32 {
            let (w, h) = (
                b.width.saturating_sub(2 * inset),
                b.height.saturating_sub(2 * inset),
            );
            if w > 0 && h > 0 {
                let r = Rect::at((b.x + inset) as i32, (b.y + inset) as i32).of_size(w, h);
                draw_hollow_rect_mut(&mut rgb, r, colour);
            }
        }
    }
    super::picture::write_rgb(&rgb, out)
}

/// One found face as the text output prints it (`face 1: x .. y .. width .. height ..`).
fn face_line(index: usize, b: &FaceBox) -> String {
    format!(
        "face {}: x {} y {} width {} height {} score {:.2}",
        index + 1,
        b.x,
        b.y,
        b.width,
        b.height,
        b.score
    )
}
