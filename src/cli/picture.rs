//! Pictures a command writes with `-o`: the format the file's extension names, or PNG on
//! stdout for `-` (then the picture is all that stdout carries).

use std::path::Path;

use anyhow::Context;
use image::ImageFormat;
use wavegate::Plane;
use wavegate::imageio::{to_gray_image, write_png_grey, write_png_rgb};

/// True when `-o -` asks for the picture on stdout.
pub(super) fn on_stdout(out: &Path) -> bool {
    out.as_os_str() == "-"
}

/// Checks `-o` before any work: a known picture extension, or `-` without `--json` (both
/// would be written to stdout).
pub(super) fn check_output(out: &Path, json: bool) -> anyhow::Result<()> {
    if on_stdout(out) {
        if json {
            anyhow::bail!(
                "-o - writes the picture to stdout, which --json also needs: give a file"
            );
        }
        return Ok(());
    }
    format_of(out).map(|_| ())
}

/// The format `out`'s extension names, among those we write.
fn format_of(out: &Path) -> anyhow::Result<ImageFormat> {
    ImageFormat::from_path(out)
        .ok()
        .filter(|f| {
            matches!(
                f,
                ImageFormat::Png
                    | ImageFormat::Jpeg
                    | ImageFormat::Bmp
                    | ImageFormat::Tiff
                    | ImageFormat::Gif
                    | ImageFormat::Pnm
            )
        })
        .with_context(|| {
            format!(
                "{}: unknown picture format (expected .png, .jpg, .jpeg, .bmp, .tif, .tiff, \
                 .gif, .pgm/.ppm, or - for PNG on stdout)",
                out.display()
            )
        })
}

/// Writes a grey picture (see [`write_rgb`] for the formats).
pub(super) fn write_grey(picture: &Plane<u8>, out: &Path) -> anyhow::Result<()> {
    if !on_stdout(out) && format_of(out)? == ImageFormat::Png {
        return Ok(write_png_grey(out, picture)?);
    }
    write_encoded(&to_gray_image(picture), out)
}

/// Writes `picture` in the format `out`'s extension names (PNG, JPEG, BMP, TIFF, GIF,
/// PGM/PPM), or as PNG on stdout for `-`; any other extension is refused before writing.
pub(super) fn write_rgb(picture: &image::RgbImage, out: &Path) -> anyhow::Result<()> {
    if !on_stdout(out) && format_of(out)? == ImageFormat::Png {
        return Ok(write_png_rgb(out, picture)?);
    }
    write_encoded(picture, out)
}

/// The formats other than a PNG file: PNG on stdout for `-`, else the extension's format.
fn write_encoded<P>(picture: &image::ImageBuffer<P, Vec<u8>>, out: &Path) -> anyhow::Result<()>
where
    P: image::PixelWithColorType<Subpixel = u8>,
{
    if on_stdout(out) {
        let mut bytes = Vec::new();
        picture
            .write_to(&mut std::io::Cursor::new(&mut bytes), ImageFormat::Png)
            .context("encoding the picture as PNG")?;
        std::io::Write::write_all(&mut super::out::stdout(), &bytes)?;
        return Ok(());
    }
    picture
        .save_with_format(out, format_of(out)?)
        .with_context(|| format!("writing {}", out.display()))
}
