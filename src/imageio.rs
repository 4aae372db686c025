//! Image decoding with limits, grey conversion and PNG writing: the library's only door to files.
//!
//! Input is treated as hostile: the header is read first and the size limits are checked
//! before any pixel is decoded, and every failure is an [`Error`] naming the file.

use std::io::{BufReader, Cursor};
use std::path::Path;

use image::{ImageFormat, ImageReader};

use crate::error::{Error, Result};
use crate::plane::Plane;

/// Size limits checked before an image is decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest accepted width in pixels.
    pub max_width: u32,
    /// Largest accepted height in pixels.
    pub max_height: u32,
    /// Largest accepted number of decoded bytes (all channels, all bit depths).
    pub max_decoded_bytes: u64,
    /// Largest accepted file size in bytes.
    pub max_file_bytes: u64,
}

impl Default for Limits {
    /// 16384 × 16384 pixels, 512 MiB decoded, 256 MiB on disk.
    fn default() -> Self {
        Limits {
            max_width: 16_384,
            max_height: 16_384,
            max_decoded_bytes: 512 << 20,
            max_file_bytes: 256 << 20,
        }
    }
}

/// Reads an image file and converts it to an 8-bit grey plane (ITU-R BT.601 luma).
///
/// ```no_run
/// # fn main() -> wavegate::Result<()> {
/// let grey = wavegate::imageio::read_grey("face.pgm", &wavegate::imageio::Limits::default())?;
/// println!("{}x{}", grey.width(), grey.height());
/// # Ok(()) }
/// ```
pub fn read_grey(path: impl AsRef<Path>, limits: &Limits) -> Result<Plane<u8>> {
    let path = path.as_ref();
    let bytes = read_bytes(path, limits)?;
    decode_grey(&bytes, path, limits)
}

/// Reads an image file's bytes after the checks that need no decoding: a file, not empty,
/// at most `limits.max_file_bytes` (for callers that also hash the bytes).
pub fn read_bytes(path: impl AsRef<Path>, limits: &Limits) -> Result<Vec<u8>> {
    let path = path.as_ref();
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::PathKind {
            path: path.into(),
            expected: "an image file, not a directory",
        });
    }
    if meta.len() == 0 {
        return Err(Error::Decode {
            path: path.into(),
            reason: "file is empty".into(),
        });
    }
    if meta.len() > limits.max_file_bytes {
        return Err(Error::TooLarge {
            path: path.into(),
            width: 0,
            height: 0,
            limit: format!(
                "{} bytes on disk (file has {})",
                limits.max_file_bytes,
                meta.len()
            ),
        });
    }
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// Decodes image bytes to an 8-bit grey plane; `path` is only used in messages.
pub fn decode_grey(bytes: &[u8], path: &Path, limits: &Limits) -> Result<Plane<u8>> {
    let format =
        image::guess_format(bytes).map_err(|_| Error::UnsupportedFormat { path: path.into() })?;
    let header = ImageReader::with_format(BufReader::new(Cursor::new(bytes)), format);
    let (width, height) = header.into_dimensions().map_err(|e| Error::Decode {
        path: path.into(),
        reason: one_line(&e.to_string()),
    })?;
    check_limits(path, width, height, limits)?;
    if format == ImageFormat::Jpeg && !jpeg_has_end_marker(bytes) {
        // The JPEG decoder pads a scan that was cut short with grey rows instead of failing.
        return Err(Error::Decode {
            path: path.into(),
            reason: "JPEG is truncated (no end-of-image marker after the last scan)".into(),
        });
    }

    let mut reader = ImageReader::with_format(BufReader::new(Cursor::new(bytes)), format);
    let mut decoder_limits = image::Limits::default();
    decoder_limits.max_image_width = Some(limits.max_width);
    decoder_limits.max_image_height = Some(limits.max_height);
    decoder_limits.max_alloc = Some(limits.max_decoded_bytes);
    reader.limits(decoder_limits);
    let decoded = reader.decode().map_err(|e| match e {
        image::ImageError::Limits(_) => Error::TooLarge {
            path: path.into(),
            width,
            height,
            limit: format!("{} decoded bytes", limits.max_decoded_bytes),
        },
        image::ImageError::Unsupported(u) => Error::Decode {
            path: path.into(),
            reason: one_line(&format!("unsupported variant of {format:?}: {u}")),
        },
        other => Error::Decode {
            path: path.into(),
            reason: one_line(&other.to_string()),
        },
    })?;
    let luma = decoded.into_luma8();
    let (w, h) = luma.dimensions();
    Plane::from_vec(w as usize, h as usize, luma.into_raw())
}

/// True when an end-of-image marker (FF D9) follows the last start-of-scan (FF DA).
///
/// Inside entropy-coded data every FF byte is stuffed (FF 00), so an FF D9 after the last
/// scan header can only be the real end marker; an embedded thumbnail's marker comes before.
fn jpeg_has_end_marker(bytes: &[u8]) -> bool {
    let last = |marker: u8| bytes.windows(2).rposition(|w| w == [0xFF, marker]);
    match (last(0xDA), last(0xD9)) {
        (Some(scan), Some(end)) => end > scan,
        _ => false,
    }
}

/// Decoder messages can span lines; errors are printed on one.
fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn check_limits(path: &Path, width: u32, height: u32, limits: &Limits) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::Decode {
            path: path.into(),
            reason: format!("image has no pixels ({width}x{height})"),
        });
    }
    if width > limits.max_width || height > limits.max_height {
        return Err(Error::TooLarge {
            path: path.into(),
            width,
            height,
            limit: format!("{}x{} pixels", limits.max_width, limits.max_height),
        });
    }
    // Four 16-bit channels is the widest layout we decode.
    let worst_bytes = u64::from(width) * u64::from(height) * 8;
    if worst_bytes > limits.max_decoded_bytes.saturating_mul(2) {
        return Err(Error::TooLarge {
            path: path.into(),
            width,
            height,
            limit: format!("{} decoded bytes", limits.max_decoded_bytes),
        });
    }
    Ok(())
}

/// Writes an 8-bit grey plane as PNG.
pub fn write_png_grey(path: impl AsRef<Path>, plane: &Plane<u8>) -> Result<()> {
    let path = path.as_ref();
    let img = image::GrayImage::from_raw(
        plane.width() as u32,
        plane.height() as u32,
        plane.data().to_vec(),
    )
    .ok_or_else(|| {
        Error::Internal(format!(
            "{}: plane size does not match its data",
            path.display()
        ))
    })?;
    img.save_with_format(path, ImageFormat::Png)
        .map_err(|e| match e {
            image::ImageError::IoError(io) => Error::io(path, io),
            other => Error::Encode {
                path: path.into(),
                reason: other.to_string(),
            },
        })
}

/// Writes an RGB image as PNG (for overlays: boxes, lines, curves).
pub fn write_png_rgb(path: impl AsRef<Path>, img: &image::RgbImage) -> Result<()> {
    let path = path.as_ref();
    img.save_with_format(path, ImageFormat::Png)
        .map_err(|e| match e {
            image::ImageError::IoError(io) => Error::io(path, io),
            other => Error::Encode {
                path: path.into(),
                reason: other.to_string(),
            },
        })
}

/// Reads a sequence of frames: the PNG and PGM files of `dir` in name order, each converted
/// to grey. Errors naming the file when one cannot be read or differs in size from the
/// first, and when there are fewer than `min_frames`.
pub fn read_grey_sequence(
    dir: impl AsRef<Path>,
    limits: &Limits,
    min_frames: usize,
) -> Result<Vec<Plane<u8>>> {
    let dir = dir.as_ref();
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        let frame_like = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("png") || e.eq_ignore_ascii_case("pgm"));
        if frame_like && path.is_file() {
            paths.push(path);
        }
    }
    paths.sort();
    if paths.len() < min_frames {
        return Err(Error::Parameter {
            name: "frames",
            value: format!("{} PNG/PGM files in {}", paths.len(), dir.display()),
            expected: if min_frames <= 1 {
                "at least one frame"
            } else {
                "at least two frames"
            },
        });
    }
    let mut frames: Vec<Plane<u8>> = Vec::with_capacity(paths.len());
    for path in &paths {
        let frame = read_grey(path, limits)?;
        if let Some(first) = frames.first()
            && first.dims() != frame.dims()
        {
            return Err(Error::Corrupt {
                path: path.clone(),
                reason: format!(
                    "frame is {}x{}, but the sequence's first frame ({}) is {}x{}",
                    frame.width(),
                    frame.height(),
                    paths[0].display(),
                    first.width(),
                    first.height()
                ),
            });
        }
        frames.push(frame);
    }
    Ok(frames)
}

/// Converts a grey plane to an `image` buffer (for drawing with imageproc).
pub fn to_gray_image(plane: &Plane<u8>) -> image::GrayImage {
    // The buffer length is width * height by Plane's invariant, so from_raw cannot fail.
    image::GrayImage::from_raw(
        plane.width() as u32,
        plane.height() as u32,
        plane.data().to_vec(),
    )
    .expect("plane length equals width * height")
}

/// Converts an `image` grey buffer to a plane.
pub fn from_gray_image(img: &image::GrayImage) -> Plane<u8> {
    let (w, h) = img.dimensions();
    Plane::from_fn(w as usize, h as usize, |x, y| {
        img.get_pixel(x as u32, y as u32)[0]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pgm(width: u32, height: u32) -> Vec<u8> {
        let mut v = format!("P5\n# a comment\n{width} {height}\n255\n").into_bytes();
        v.extend((0..width * height).map(|i| (i % 251) as u8));
        v
    }

    #[test]
    fn decodes_pgm_with_comment() {
        let p = decode_grey(&pgm(5, 3), Path::new("x.pgm"), &Limits::default()).unwrap();
        assert_eq!(p.dims(), (5, 3));
        assert_eq!(p.get(1, 0), 1);
    }

    #[test]
    fn truncated_is_an_error() {
        let bytes = pgm(50, 50);
        let err = decode_grey(&bytes[..100], Path::new("t.pgm"), &Limits::default()).unwrap_err();
        assert!(err.to_string().contains("t.pgm"), "{err}");
    }

    #[test]
    fn limits_checked_before_decode() {
        let limits = Limits {
            max_width: 10,
            ..Limits::default()
        };
        let err = decode_grey(&pgm(50, 5), Path::new("big.pgm"), &limits).unwrap_err();
        assert!(matches!(err, Error::TooLarge { .. }), "{err}");
        // A header that claims a huge image with no data behind it is refused by its header.
        let huge = b"P5\n100000 100000\n255\n".to_vec();
        let err = decode_grey(&huge, Path::new("huge.pgm"), &Limits::default()).unwrap_err();
        assert!(matches!(err, Error::TooLarge { .. }), "{err}");
    }

    #[test]
    fn unknown_format_is_unsupported() {
        let err = decode_grey(
            b"hello world, not an image",
            Path::new("a.txt"),
            &Limits::default(),
        )
        .unwrap_err();
        assert!(matches!(err, Error::UnsupportedFormat { .. }), "{err}");
    }
}
