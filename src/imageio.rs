//! Image decoding with limits, grey conversion and PNG writing: the library's only door to files.
//!
//! Input is treated as hostile: the header is read first and the size limits are checked
//! before any pixel is decoded, and every failure is an [`Error`] naming the file.

use std::io::{Cursor, Read};
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader};

use crate::error::{Error, Result};
use crate::plane::Plane;

/// Size limits checked before an image is decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest accepted width in pixels.
    pub max_width: u32,
    /// Largest accepted height in pixels.
    pub max_height: u32,
    /// Largest accepted decoded size in bytes, counted in the file's own colour type and
    /// bit depth: width × height × channels × bytes per channel (1 for 8-bit, 2 for
    /// 16-bit). The grey plane returned adds width × height bytes on top.
    pub max_decoded_bytes: u64,
    /// Largest accepted file size in bytes.
    pub max_file_bytes: u64,
}

impl Default for Limits {
    /// 16384 × 16384 pixels, 512 MiB decoded, 256 MiB on disk: a 16384 × 16384 8-bit grey
    /// image (256 MiB) or 8-bit RGB image up to about 13377 × 13377 passes; 16-bit RGBA is
    /// accepted up to 67 Mpixel (for example 8192 × 8192).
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

/// Reads an image from a stream (a camera pipeline's stdin, a socket) and converts it to an
/// 8-bit grey plane; `name` stands for the source in messages (for example `"<stdin>"`).
///
/// At most [`Limits::max_file_bytes`] are read: a longer stream is refused without reading
/// the rest. The stream is read to its end, so one call takes one image.
///
/// ```no_run
/// # fn main() -> wavegate::Result<()> {
/// use wavegate::imageio::{Limits, read_grey_from_reader};
/// let grey = read_grey_from_reader(std::io::stdin().lock(), "<stdin>", &Limits::default())?;
/// println!("{}x{}", grey.width(), grey.height());
/// # Ok(()) }
/// ```
pub fn read_grey_from_reader(reader: impl Read, name: &str, limits: &Limits) -> Result<Plane<u8>> {
    let bytes = read_bytes_from_reader(reader, name, limits)?;
    decode_grey(&bytes, Path::new(name), limits)
}

/// Reads a whole stream's bytes, at most [`Limits::max_file_bytes`] (a longer stream is
/// refused without reading the rest); `name` stands for the source in messages. For callers
/// that also hash the bytes, as [`read_bytes`] is for files.
pub fn read_bytes_from_reader(reader: impl Read, name: &str, limits: &Limits) -> Result<Vec<u8>> {
    let path = Path::new(name);
    let mut bytes = Vec::new();
    reader
        .take(limits.max_file_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.is_empty() {
        return Err(Error::Decode {
            path: path.into(),
            reason: "no bytes (the stream was empty)".into(),
        });
    }
    if bytes.len() as u64 > limits.max_file_bytes {
        return Err(Error::TooLarge {
            path: path.into(),
            width: 0,
            height: 0,
            limit: format!(
                "{} bytes of input (the stream is longer)",
                limits.max_file_bytes
            ),
        });
    }
    Ok(bytes)
}

/// Decodes image bytes to an 8-bit grey plane; `path` is only used in messages.
///
/// The header is read first: width, height and the decoded size in the file's own colour
/// type and bit depth (width × height × channels × bytes per channel, so a 16384 × 16384
/// 8-bit grey image is 256 MiB and a 16-bit RGBA one 2 GiB) are checked against `limits`
/// before any pixel is decoded. An EXIF orientation (JPEG, TIFF) is applied, so a portrait
/// phone photo comes out upright; an unreadable EXIF block is ignored as cameras write
/// broken ones, and the image is then returned as stored.
pub fn decode_grey(bytes: &[u8], path: &Path, limits: &Limits) -> Result<Plane<u8>> {
    let luma = decode_image(bytes, path, limits)?.into_luma8();
    let (w, h) = luma.dimensions();
    Plane::from_vec(w as usize, h as usize, luma.into_raw())
}

/// Reads an image file as 8-bit sRGB, one `[r, g, b]` sample per pixel (grey files give
/// three equal channels), with the checks and EXIF handling of [`decode_grey`].
pub fn read_rgb(path: impl AsRef<Path>, limits: &Limits) -> Result<Plane<[u8; 3]>> {
    let path = path.as_ref();
    let bytes = read_bytes(path, limits)?;
    decode_rgb(&bytes, path, limits)
}

/// Decodes image bytes to 8-bit sRGB (see [`read_rgb`]); `path` is only used in messages.
pub fn decode_rgb(bytes: &[u8], path: &Path, limits: &Limits) -> Result<Plane<[u8; 3]>> {
    let rgb = decode_image(bytes, path, limits)?.into_rgb8();
    let (w, h) = rgb.dimensions();
    let data = rgb
        .as_raw()
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Plane::from_vec(w as usize, h as usize, data)
}

/// The decoding both [`decode_grey`] and [`decode_rgb`] share: limits, truncation, EXIF.
fn decode_image(bytes: &[u8], path: &Path, limits: &Limits) -> Result<DynamicImage> {
    let format =
        image::guess_format(bytes).map_err(|_| Error::UnsupportedFormat { path: path.into() })?;
    let decode_error = |e: image::ImageError, width: u32, height: u32| match e {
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
    };
    let mut reader = ImageReader::with_format(Cursor::new(bytes), format);
    let mut decoder_limits = image::Limits::default();
    decoder_limits.max_image_width = Some(limits.max_width);
    decoder_limits.max_image_height = Some(limits.max_height);
    // The decoder's own working buffers; the output buffer is checked below.
    decoder_limits.max_alloc = Some(limits.max_decoded_bytes);
    reader.limits(decoder_limits);
    let mut decoder = match reader.into_decoder() {
        Ok(d) => d,
        // A header over the limits fails here; read its size again without our limits so
        // that the message can say it.
        Err(e) => {
            let (width, height) = ImageReader::with_format(Cursor::new(bytes), format)
                .into_dimensions()
                .unwrap_or((0, 0));
            return Err(decode_error(e, width, height));
        }
    };
    let (width, height) = decoder.dimensions();
    check_limits(path, width, height, decoder.total_bytes(), limits)?;
    if format == ImageFormat::Jpeg && !jpeg_has_end_marker(bytes) {
        // The JPEG decoder pads a scan that was cut short with grey rows instead of failing.
        return Err(Error::Decode {
            path: path.into(),
            reason: "JPEG is truncated (no end-of-image marker after the last scan)".into(),
        });
    }
    let orientation = decoder
        .orientation()
        .unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut decoded =
        DynamicImage::from_decoder(decoder).map_err(|e| decode_error(e, width, height))?;
    decoded.apply_orientation(orientation);
    Ok(decoded)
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

/// Checks the header's facts: pixels on each side, and `decoded_bytes`, the decoder's output
/// in the file's own colour type and depth.
fn check_limits(
    path: &Path,
    width: u32,
    height: u32,
    decoded_bytes: u64,
    limits: &Limits,
) -> Result<()> {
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
    if decoded_bytes > limits.max_decoded_bytes {
        return Err(Error::TooLarge {
            path: path.into(),
            width,
            height,
            limit: format!(
                "{} decoded bytes (this image decodes to {decoded_bytes})",
                limits.max_decoded_bytes
            ),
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

/// The file extensions taken as images when a directory is listed (enrolment, frame
/// sequences, evaluation sets): every format this build decodes, any letter case.
pub const IMAGE_EXTENSIONS: [&str; 10] = [
    "png", "jpg", "jpeg", "pgm", "ppm", "pnm", "bmp", "gif", "tif", "tiff",
];

/// Whether `path` ends in one of the [`IMAGE_EXTENSIONS`].
pub fn has_image_extension(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

/// Reads a sequence of frames: the image files of `dir` (PNG, PGM/PPM, JPEG, BMP, TIFF, by
/// extension) in name order, each converted to grey. Errors naming the file when one cannot be read or differs in size from the
/// first, and when there are fewer than `min_frames`.
///
/// The files read are those with an [`IMAGE_EXTENSIONS`] extension.
pub fn read_grey_sequence(
    dir: impl AsRef<Path>,
    limits: &Limits,
    min_frames: usize,
) -> Result<Vec<Plane<u8>>> {
    let dir = dir.as_ref();
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        if has_image_extension(&path) && path.is_file() {
            paths.push(path);
        }
    }
    paths.sort();
    if paths.len() < min_frames {
        return Err(Error::Parameter {
            name: "frames",
            value: format!("{} image files in {}", paths.len(), dir.display()),
            expected: if min_frames <= 1 {
                "at least one frame"
            } else {
                "at least two frames"
            },
        });
    }
    read_grey_frames(&paths, limits)
}

/// Reads the frames of one sequence from `paths`, in the order given, each converted to grey.
/// Errors naming the file when one cannot be read or differs in size from the first.
pub fn read_grey_frames(paths: &[PathBuf], limits: &Limits) -> Result<Vec<Plane<u8>>> {
    let mut frames: Vec<Plane<u8>> = Vec::with_capacity(paths.len());
    for path in paths {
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

    /// A PNG whose header claims `width` x `height` in `colour` (IHDR colour type and bit
    /// depth), with no pixel data behind it: only the header decides.
    fn png_header(width: u32, height: u32, colour_type: u8, bit_depth: u8) -> Vec<u8> {
        fn crc32(bytes: &[u8]) -> u32 {
            let mut crc = 0xFFFF_FFFFu32;
            for &b in bytes {
                crc ^= u32::from(b);
                for _ in 0..8 {
                    crc = if crc & 1 == 1 {
                        (crc >> 1) ^ 0xEDB8_8320
                    } else {
                        crc >> 1
                    };
                }
            }
            !crc
        }
        let mut chunk = b"IHDR".to_vec();
        chunk.extend(width.to_be_bytes());
        chunk.extend(height.to_be_bytes());
        chunk.extend([bit_depth, colour_type, 0, 0, 0]);
        let mut v = b"\x89PNG\r\n\x1a\n".to_vec();
        v.extend(13u32.to_be_bytes());
        v.extend(&chunk);
        v.extend(crc32(&chunk).to_be_bytes());
        let idat = b"IDAT".to_vec();
        v.extend(0u32.to_be_bytes());
        v.extend(&idat);
        v.extend(crc32(&idat).to_be_bytes());
        v
    }

    #[test]
    fn decoded_size_counts_the_real_colour_type_and_depth() {
        let limits = Limits::default();
        // 16384 x 16384 16-bit RGBA is 2 GiB decoded: refused from its header.
        let err = decode_grey(
            &png_header(16_384, 16_384, 6, 16),
            Path::new("rgba16.png"),
            &limits,
        )
        .unwrap_err();
        assert!(matches!(err, Error::TooLarge { .. }), "{err}");
        assert!(err.to_string().contains("2147483648"), "{err}");
        // 8192 x 8192 16-bit RGBA is exactly 512 MiB: passes the size check and only then
        // fails, on the missing pixel data.
        let err = decode_grey(
            &png_header(8_192, 8_192, 6, 16),
            Path::new("ok.png"),
            &limits,
        )
        .unwrap_err();
        assert!(matches!(err, Error::Decode { .. }), "{err}");
        // One more row is over.
        let err = decode_grey(
            &png_header(8_192, 8_193, 6, 16),
            Path::new("over.png"),
            &limits,
        )
        .unwrap_err();
        assert!(matches!(err, Error::TooLarge { .. }), "{err}");
        // 16384 x 16384 8-bit grey is 256 MiB: within the limit (the old check assumed
        // 8 bytes a pixel and refused it).
        let err = decode_grey(
            &png_header(16_384, 16_384, 0, 8),
            Path::new("grey.png"),
            &limits,
        )
        .unwrap_err();
        assert!(matches!(err, Error::Decode { .. }), "{err}");
    }

    #[test]
    fn a_16384_square_8_bit_grey_png_decodes() {
        use image::ImageEncoder;
        use image::codecs::png::{CompressionType, FilterType, PngEncoder};
        let side = 16_384u32;
        let mut pixels = vec![0u8; (side * side) as usize];
        pixels[(side * side - 1) as usize] = 200; // last pixel, to see the data came through
        let mut png = Vec::new();
        PngEncoder::new_with_quality(&mut png, CompressionType::Fast, FilterType::NoFilter)
            .write_image(&pixels, side, side, image::ExtendedColorType::L8)
            .unwrap();
        drop(pixels);
        let plane = decode_grey(&png, Path::new("big.png"), &Limits::default()).unwrap();
        assert_eq!(plane.dims(), (16_384, 16_384));
        assert_eq!(plane.get(16_383, 16_383), 200);
        assert_eq!(plane.get(0, 0), 0);
    }

    #[test]
    fn exif_orientation_6_is_applied() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
        let upright = read_grey(
            dir.join("faces/yale/subject02.normal.png"),
            &Limits::default(),
        )
        .unwrap();
        let turned = read_grey(
            dir.join("images/yale02_orientation6.jpg"),
            &Limits::default(),
        )
        .unwrap();
        // Stored 243 x 320 on its side; shown upright as 320 x 243.
        assert_eq!(turned.dims(), upright.dims());
        let mean_abs: f64 = upright
            .data()
            .iter()
            .zip(turned.data())
            .map(|(&a, &b)| (f64::from(a) - f64::from(b)).abs())
            .sum::<f64>()
            / upright.data().len() as f64;
        // JPEG at quality 92 stays within a few grey levels; a wrong rotation is tens off.
        assert!(mean_abs < 3.0, "mean |difference| {mean_abs}");
    }

    #[test]
    fn reads_from_a_stream_with_limits() {
        let bytes = pgm(7, 4);
        let p = read_grey_from_reader(&bytes[..], "<stdin>", &Limits::default()).unwrap();
        assert_eq!(p.dims(), (7, 4));
        let err = read_grey_from_reader(&b""[..], "<stdin>", &Limits::default()).unwrap_err();
        assert!(matches!(err, Error::Decode { .. }), "{err}");
        assert!(err.to_string().starts_with("<stdin>: "), "{err}");
        let small = Limits {
            max_file_bytes: 20,
            ..Limits::default()
        };
        let err = read_grey_from_reader(&bytes[..], "<stdin>", &small).unwrap_err();
        assert!(matches!(err, Error::TooLarge { .. }), "{err}");
        assert!(err.to_string().contains("20 bytes of input"), "{err}");
    }
}
