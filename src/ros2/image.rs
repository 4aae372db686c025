//! A `sensor_msgs/Image` to the grey plane every wavegate step reads, refusing what does not
//! add up: a robot's camera driver is another program, and its bytes are input.

use super::msg::Image;
use crate::plane::Plane;

/// The encodings read, by their `sensor_msgs/image_encodings` names. `yuyv` is the name
/// V4L2 camera drivers (`usb_cam`) publish for `yuv422_yuy2`.
pub const ENCODINGS: &str = "mono8, rgb8, bgr8, rgba8, bgra8, yuv422 (UYVY), yuv422_yuy2 or yuyv";

/// The largest image accepted, in pixels (a 16384 × 16384 frame, as the file reader's
/// default limit).
pub const MAX_PIXELS: u64 = 16_384 * 16_384;

/// How the pixels of one encoding are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Layout {
    /// One byte per pixel.
    Mono,
    /// Three or four bytes per pixel, red first (`rgb`) or blue first (`bgr`).
    Colour { channels: usize, red_first: bool },
    /// Two bytes per pixel, luma at byte 0 (YUYV) or 1 (UYVY) of each pair.
    Yuv422 { luma_at: usize },
}

impl Layout {
    fn of(encoding: &str) -> Option<Layout> {
        Some(match encoding {
            "mono8" | "8UC1" => Layout::Mono,
            "rgb8" => Layout::Colour {
                channels: 3,
                red_first: true,
            },
            "bgr8" | "8UC3" => Layout::Colour {
                channels: 3,
                red_first: false,
            },
            "rgba8" => Layout::Colour {
                channels: 4,
                red_first: true,
            },
            "bgra8" | "8UC4" => Layout::Colour {
                channels: 4,
                red_first: false,
            },
            "yuv422" | "uyvy" => Layout::Yuv422 { luma_at: 1 },
            "yuv422_yuy2" | "yuyv" => Layout::Yuv422 { luma_at: 0 },
            _ => return None,
        })
    }

    fn bytes_per_pixel(self) -> usize {
        match self {
            Layout::Mono => 1,
            Layout::Colour { channels, .. } => channels,
            Layout::Yuv422 { .. } => 2,
        }
    }
}

/// Why an image was not read: each a one-line message naming what was expected.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ImageRefusal {
    /// An encoding we do not convert (16-bit, Bayer, float...).
    #[error("encoding {0:?}: expected {ENCODINGS}")]
    Encoding(String),
    /// No pixels.
    #[error("a {width}x{height} image: expected at least 1x1")]
    Empty {
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// More pixels than [`MAX_PIXELS`].
    #[error("a {width}x{height} image: expected at most {MAX_PIXELS} pixels")]
    TooLarge {
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// `step` shorter than a row of pixels, or a YUV 4:2:2 row of an odd width.
    #[error("step {step} for {width} {encoding} pixels: expected at least {needed} bytes a row")]
    Step {
        /// The message's step.
        step: u32,
        /// Its width.
        width: u32,
        /// Its encoding.
        encoding: String,
        /// Bytes a row of pixels takes.
        needed: u64,
    },
    /// `data` is not `step × height` bytes.
    #[error("{got} bytes of data: expected step {step} x height {height} = {expected}")]
    DataLength {
        /// The message's step.
        step: u32,
        /// Its height.
        height: u32,
        /// `step × height`.
        expected: u64,
        /// `data.len()`.
        got: usize,
    },
}

impl ImageRefusal {
    /// A short name for counting refusals by kind: `encoding`, `empty`, `too-large`,
    /// `step`, `data-length`.
    pub fn kind(&self) -> &'static str {
        match self {
            ImageRefusal::Encoding(_) => "encoding",
            ImageRefusal::Empty { .. } => "empty",
            ImageRefusal::TooLarge { .. } => "too-large",
            ImageRefusal::Step { .. } => "step",
            ImageRefusal::DataLength { .. } => "data-length",
        }
    }
}

/// Whether the image can be read: a known encoding, a size within [`MAX_PIXELS`], a
/// `step` that holds a row, and exactly `step × height` bytes of data. Cheap: it reads no
/// pixel.
pub fn check(image: &Image) -> Result<(), ImageRefusal> {
    checked_layout(image).map(|_| ())
}

fn checked_layout(image: &Image) -> Result<Layout, ImageRefusal> {
    let layout = Layout::of(&image.encoding)
        .ok_or_else(|| ImageRefusal::Encoding(image.encoding.clone()))?;
    let (w, h) = (image.width, image.height);
    if w == 0 || h == 0 {
        return Err(ImageRefusal::Empty {
            width: w,
            height: h,
        });
    }
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(ImageRefusal::TooLarge {
            width: w,
            height: h,
        });
    }
    let row_bytes = u64::from(w) * layout.bytes_per_pixel() as u64;
    let odd_yuv = matches!(layout, Layout::Yuv422 { .. }) && w % 2 == 1;
    if u64::from(image.step) < row_bytes || odd_yuv {
        return Err(ImageRefusal::Step {
            step: image.step,
            width: w,
            encoding: image.encoding.clone(),
            needed: row_bytes + u64::from(odd_yuv) * 2,
        });
    }
    let expected = u64::from(image.step) * u64::from(h);
    if image.data.len() as u64 != expected {
        return Err(ImageRefusal::DataLength {
            step: image.step,
            height: h,
            expected,
            got: image.data.len(),
        });
    }
    Ok(layout)
}

/// The image's grey plane (colour through the same BT.709 luma weights as the file reader;
/// YUV through its luma bytes), written into `grey` (resized as needed, so a stream of one
/// size allocates once), after [`check`]. The row padding `step` allows is skipped.
pub fn grey_into(image: &Image, grey: &mut Plane<u8>) -> Result<(), ImageRefusal> {
    let layout = checked_layout(image)?;
    let (w, h) = (image.width, image.height);
    let (w, h, step) = (w as usize, h as usize, image.step as usize);
    grey.reshape(w, h, 0);
    for (y, row) in image.data.chunks_exact(step).take(h).enumerate() {
        let out = grey.row_mut(y);
        match layout {
            Layout::Mono => out.copy_from_slice(&row[..w]),
            Layout::Colour {
                channels,
                red_first,
            } => {
                for (o, px) in out.iter_mut().zip(row.chunks_exact(channels)) {
                    let (r, b) = if red_first {
                        (px[0], px[2])
                    } else {
                        (px[2], px[0])
                    };
                    *o = luma(r, px[1], b);
                }
            }
            Layout::Yuv422 { luma_at } => {
                for (o, pair) in out.iter_mut().zip(row.chunks_exact(2)) {
                    *o = pair[luma_at];
                }
            }
        }
    }
    Ok(())
}

/// The grey plane of an image (see [`grey_into`]).
pub fn grey(image: &Image) -> Result<Plane<u8>, ImageRefusal> {
    let mut plane = Plane::new(0, 0);
    grey_into(image, &mut plane)?;
    Ok(plane)
}

/// Rec. 709 luma, rounded, as the `image` crate's `into_luma8` computes it, so that a frame
/// read from a ROS topic and the same frame read from a PNG file give the same grey (the
/// test checks 256 colours against it).
fn luma(r: u8, g: u8, b: u8) -> u8 {
    let l = 2126 * u32::from(r) + 7152 * u32::from(g) + 722 * u32::from(b);
    ((l + 5_000) / 10_000) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msg::Header;

    fn image(encoding: &str, width: u32, height: u32, step: u32, data: Vec<u8>) -> Image {
        Image {
            header: Header::default(),
            height,
            width,
            encoding: encoding.into(),
            is_bigendian: 0,
            step,
            data,
        }
    }

    #[test]
    fn mono8_rows_are_copied_and_their_padding_skipped() {
        let img = image("mono8", 3, 2, 4, vec![1, 2, 3, 99, 4, 5, 6, 99]);
        assert_eq!(grey(&img).unwrap().data(), &[1, 2, 3, 4, 5, 6]);
    }

    #[test]
    fn colour_matches_the_image_crate_pixel_for_pixel() {
        let mut rgb = Vec::new();
        for k in 0..=255u8 {
            rgb.extend_from_slice(&[k, k.wrapping_mul(7), 255 - k]);
        }
        let reference = image::RgbImage::from_raw(256, 1, rgb.clone()).unwrap();
        let expected = image::DynamicImage::ImageRgb8(reference)
            .into_luma8()
            .into_raw();
        assert_eq!(
            grey(&image("rgb8", 256, 1, 768, rgb.clone()))
                .unwrap()
                .data(),
            &expected[..]
        );
        let bgr: Vec<u8> = rgb.chunks(3).flat_map(|p| [p[2], p[1], p[0]]).collect();
        assert_eq!(
            grey(&image("bgr8", 256, 1, 768, bgr)).unwrap().data(),
            &expected[..]
        );
    }

    #[test]
    fn yuv422_takes_the_luma_bytes_of_either_order() {
        let uyvy = image("yuv422", 2, 1, 4, vec![128, 10, 128, 20]);
        assert_eq!(grey(&uyvy).unwrap().data(), &[10, 20]);
        let yuyv = image("yuyv", 2, 1, 4, vec![10, 128, 20, 128]);
        assert_eq!(grey(&yuyv).unwrap().data(), &[10, 20]);
    }

    #[test]
    fn what_does_not_add_up_is_refused_by_name() {
        let cases = [
            (image("mono16", 2, 2, 4, vec![0; 8]), "encoding"),
            (image("mono8", 0, 2, 0, vec![]), "empty"),
            (
                image("mono8", 100_000, 100_000, 100_000, vec![]),
                "too-large",
            ),
            (image("rgb8", 4, 2, 8, vec![0; 16]), "step"),
            (image("yuyv", 3, 1, 8, vec![0; 8]), "step"),
            (image("mono8", 4, 2, 4, vec![0; 7]), "data-length"),
            (image("mono8", 4, 2, u32::MAX, vec![0; 8]), "data-length"),
        ];
        for (img, kind) in cases {
            let refusal = grey(&img).unwrap_err();
            assert_eq!(refusal.kind(), kind, "{refusal}");
            assert!(!refusal.to_string().contains('\n'));
        }
        let named = grey(&image("bayer_rggb8", 2, 2, 2, vec![0; 4])).unwrap_err();
        assert!(named.to_string().contains("\"bayer_rggb8\""), "{named}");
    }
}
