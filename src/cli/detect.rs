//! `wavegate detect`: find faces in a whole frame, print their boxes, optionally draw them.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use image::Rgb;
use imageproc::drawing::draw_hollow_rect_mut;
use imageproc::rect::Rect;

use wavegate::face::{DetectOptions, FaceBox, FaceDetector};
use wavegate::imageio::{Limits, read_grey, to_gray_image, write_png_rgb};

/// Arguments of `wavegate detect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The frame to search (PNG, JPEG, PGM, BMP, GIF or TIFF).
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
}

/// Runs the command: exit 0 with faces, 1 when none was found, 2 on error.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let options = DetectOptions {
        min_face: args.min_face,
        max_face: args.max_face,
        ..DetectOptions::default()
    };
    let frame = read_grey(&args.image, &Limits::default())?;
    let mut detector = FaceDetector::new(options)?;
    let boxes = detector.detect(&frame)?;
    if let Some(out) = &args.output {
        draw(&frame, &boxes, out)?;
    }
    if json {
        println!("{}", serde_json::to_string(&boxes)?);
    } else if boxes.is_empty() {
        eprintln!(
            "wavegate: no face found in {} (searched faces of {}-{} px)",
            args.image.display(),
            options.min_face,
            options.max_face
        );
    } else {
        for (i, b) in boxes.iter().enumerate() {
            println!(
                "face {}: x {} y {} width {} height {} score {:.2}",
                i + 1,
                b.x,
                b.y,
                b.width,
                b.height,
                b.score
            );
        }
    }
    Ok(if boxes.is_empty() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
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
    write_png_rgb(out, &rgb).with_context(|| format!("writing {}", out.display()))?;
    Ok(())
}
