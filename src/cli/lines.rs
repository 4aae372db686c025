//! `wavegate lines`: draw a face's characteristic lines (line edge map and line profiles).

use super::out::{errln, outln};
use std::path::PathBuf;
use std::process::ExitCode;

use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;

use wavegate::face::lines::crop_to_u8;
use wavegate::face::{Acquisition, FacePipeline, PipelineOptions, line_edge_map, line_profiles};
use wavegate::imageio::Limits;

/// Arguments of `wavegate lines`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The image: a whole frame (the face is detected) or, with --cropped, a face crop; `-` reads one image from stdin.
    pub image: PathBuf,
    /// The input is already a face crop (AT&T-like): no detection.
    #[arg(long)]
    pub cropped: bool,
    /// Where to write the overlay PNG (the normalised face, enlarged, with its lines).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Enlargement of the crop in the overlay (1-16).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=16))]
    pub scale: u32,
}

/// What `lines --json` prints.
#[derive(serde::Serialize)]
struct Summary<'a> {
    schema_version: u32,
    /// The face found, or null (with `message`) when none was.
    face: Option<wavegate::face::FaceBox>,
    faces_found: usize,
    segments: usize,
    feature_rows: Option<wavegate::face::FeatureRows>,
    output: Option<&'a std::path::Path>,
    message: Option<&'static str>,
}

/// Runs the command: exit 0 when drawn, 1 when no face was found, 2 on error.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    super::picture::check_output(&args.output, json)?;
    let frame = super::input::read_grey_input(&args.image, &Limits::default())?;
    let options = PipelineOptions::default();
    let mut pipeline = FacePipeline::new(options)?;
    let acquisition = if args.cropped {
        Acquisition::Cropped
    } else {
        Acquisition::Frame
    };
    let Some(face) = pipeline.normalise(&frame, acquisition)? else {
        if json {
            let summary = Summary {
                schema_version: wavegate::SCHEMA_VERSION,
                face: None,
                faces_found: 0,
                segments: 0,
                feature_rows: None,
                output: None,
                message: Some("no face found"),
            };
            outln!("{}", serde_json::to_string(&summary)?);
        } else {
            errln!("wavegate: no face found in {}", args.image.display());
        }
        return Ok(ExitCode::from(1));
    };
    let map = line_edge_map(&face);
    let profiles = line_profiles(&face, &options.crop);
    let s = args.scale as f32;
    let grey = crop_to_u8(&face.crop);
    let (w, h) = grey.dims();
    let (ow, oh) = (w as u32 * args.scale, h as u32 * args.scale);
    let mut rgb = RgbImage::from_fn(ow, oh, |x, y| {
        // Dimmed face under the lines.
        let v = grey.get((x / args.scale) as usize, (y / args.scale) as usize) / 2 + 40;
        Rgb([v, v, v])
    });
    let rows = [
        (profiles.features.brows, Rgb([255, 160, 0])),
        (profiles.features.eyes, Rgb([0, 200, 255])),
        (profiles.features.nose, Rgb([200, 0, 255])),
        (profiles.features.mouth, Rgb([255, 60, 60])),
    ];
    for (row, colour) in rows {
        if let Some(y) = row {
            let yy = (y as f32 + 0.5) * s;
            draw_line_segment_mut(&mut rgb, (0.0, yy), (ow as f32 * 0.12, yy), colour);
            draw_line_segment_mut(&mut rgb, (ow as f32 * 0.88, yy), (ow as f32, yy), colour);
        }
    }
    for seg in &map.segments {
        let a = ((seg.a.x + 0.5) * s, (seg.a.y + 0.5) * s);
        let b = ((seg.b.x + 0.5) * s, (seg.b.y + 0.5) * s);
        draw_line_segment_mut(&mut rgb, a, b, Rgb([60, 255, 60]));
    }
    super::picture::write_rgb(&rgb, &args.output)?;
    if super::picture::on_stdout(&args.output) {
        return Ok(ExitCode::SUCCESS);
    }
    if json {
        let summary = Summary {
            schema_version: wavegate::SCHEMA_VERSION,
            face: Some(face.face),
            faces_found: face.faces_found,
            segments: map.segments.len(),
            feature_rows: Some(profiles.features),
            output: Some(&args.output),
            message: None,
        };
        outln!("{}", serde_json::to_string(&summary)?);
    } else {
        outln!(
            "{} line segments; rows: brows {} eyes {} nose {} mouth {}; faces found {}; wrote {}",
            map.segments.len(),
            row_text(profiles.features.brows),
            row_text(profiles.features.eyes),
            row_text(profiles.features.nose),
            row_text(profiles.features.mouth),
            face.faces_found,
            args.output.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// A feature row for people: its crop row, or "not found".
fn row_text(row: Option<impl std::fmt::Display>) -> String {
    row.map_or_else(|| "not found".to_string(), |r| r.to_string())
}
