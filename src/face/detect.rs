//! Face detection in a whole frame with the bundled SeetaFace funnel cascade (our evaluator
//! of it, `face::funnel`).
//!
//! The cascade scans 40 px windows over an image pyramid that starts at the frame's own
//! scale, so faces under 40 px are never found and every size above is searched. We bound
//! the search to the face sizes a checkpoint camera sees instead: the frame is first
//! rescaled so that [`DetectOptions::min_face`] becomes the 40 px window (smaller frames are
//! upscaled, larger ones downscaled, which also makes the scan cheaper), and the pyramid
//! stops at [`DetectOptions::max_face`]. Boxes are mapped back to frame pixels and clamped.

use image::imageops::FilterType;

use crate::error::{Error, Result};
use crate::face::funnel::{Funnel, ScanOptions};
use crate::face::{FaceBox, resample};
use crate::plane::Plane;

/// The cascade's fixed window side in pixels.
const WINDOW: u32 = 40;

/// Which faces the detector searches for.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DetectOptions {
    /// Smallest face side searched, in frame pixels (≥ 20).
    pub min_face: u32,
    /// Largest face side searched, in frame pixels (capped by the frame's shorter side;
    /// [`DetectOptions::WHOLE_FRAME`] for no other cap).
    pub max_face: u32,
    /// Ratio between adjacent pyramid scales, in (0.1, 0.99); larger is finer and slower.
    pub pyramid_scale: f32,
    /// Sliding-window step in pixels of the scanned scale (≥ 1).
    pub step: u32,
    /// Cascade score below which a window is not a face (> 0; SeetaFace suggests 2.0-4.5).
    pub score_threshold: f64,
    /// Largest frame accepted, in pixels (width × height); larger frames are an error.
    pub max_frame_pixels: u64,
}

impl Default for DetectOptions {
    /// The field's face sizes: from 24 px (a person several metres from a 640×480 camera,
    /// faces in a group photo) up to the whole frame ([`DetectOptions::WHOLE_FRAME`]: a
    /// face filling a webcam at 50 cm); pyramid ratio 0.75, step 4, threshold 2.0.
    ///
    /// Measured (`wavegate bench detect`: thread CPU time, release build, a 2-core machine at
    /// load 11): median 72 ms per 640×480 composed scene of `tests/data/scenes` (58 of 60
    /// faces of 24-60 px found, no false alarm) against 201 ms for `rustface` on the same
    /// frames in the same run, and 8.3 ms per 320×243 Yale frame (all 164 found; rustface
    /// 25 ms). The cost grows with (40 / `min_face`)²: a caller that only needs near
    /// faces raises `min_face` (80 px: 7 ms per scene).
    fn default() -> Self {
        DetectOptions {
            min_face: 24,
            max_face: DetectOptions::WHOLE_FRAME,
            pyramid_scale: 0.75,
            step: 4,
            score_threshold: 2.0,
            max_frame_pixels: 16 << 20,
        }
    }
}

impl DetectOptions {
    /// The [`DetectOptions::max_face`] that searches up to the whole frame (the search
    /// stops at the frame's shorter side whatever the value).
    pub const WHOLE_FRAME: u32 = u32::MAX;

    fn validate(&self) -> Result<()> {
        if self.min_face < 20 {
            return Err(Error::Parameter {
                name: "min_face",
                value: self.min_face.to_string(),
                expected: "at least 20 pixels",
            });
        }
        if self.max_face < self.min_face {
            return Err(Error::Parameter {
                name: "max_face",
                value: self.max_face.to_string(),
                expected: "at least min_face",
            });
        }
        if !(self.pyramid_scale > 0.1 && self.pyramid_scale < 0.99) {
            return Err(Error::Parameter {
                name: "pyramid_scale",
                value: self.pyramid_scale.to_string(),
                expected: "a ratio in (0.1, 0.99)",
            });
        }
        if self.step == 0 || self.step > WINDOW {
            return Err(Error::Parameter {
                name: "step",
                value: self.step.to_string(),
                expected: "1 to 40 pixels",
            });
        }
        if !(self.score_threshold > 0.0 && self.score_threshold.is_finite()) {
            return Err(Error::Parameter {
                name: "score_threshold",
                value: self.score_threshold.to_string(),
                expected: "a positive finite score",
            });
        }
        Ok(())
    }
}

/// A loaded face detector; build once, then call [`FaceDetector::detect`] per frame (it
/// keeps its buffers between frames, so use one per thread).
pub struct FaceDetector {
    funnel: Funnel,
    options: DetectOptions,
    /// The frame scaled for the search, kept between calls.
    scaled: Vec<u8>,
}

impl std::fmt::Debug for FaceDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaceDetector")
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

impl FaceDetector {
    /// Loads the bundled model and applies `options`.
    pub fn new(options: DetectOptions) -> Result<Self> {
        options.validate()?;
        Ok(FaceDetector {
            funnel: Funnel::new()?,
            options,
            scaled: Vec::new(),
        })
    }

    /// The options this detector was built with.
    pub fn options(&self) -> &DetectOptions {
        &self.options
    }

    /// All faces found in `frame`, largest first, boxes clamped to the frame.
    pub fn detect(&mut self, frame: &Plane<u8>) -> Result<Vec<FaceBox>> {
        let (w, h) = frame.dims();
        if w == 0 || h == 0 {
            return Ok(Vec::new());
        }
        if (w as u64) * (h as u64) > self.options.max_frame_pixels {
            return Err(Error::TooLarge {
                path: "frame".into(),
                width: w as u32,
                height: h as u32,
                limit: format!(
                    "{} pixels of the face detector",
                    self.options.max_frame_pixels
                ),
            });
        }
        let short = w.min(h) as f32;
        // Scale so that a face of min_face pixels fills the 40 px window.
        let scale = WINDOW as f32 / self.options.min_face as f32;
        let sw = ((w as f32 * scale).round() as u32).max(1);
        let sh = ((h as f32 * scale).round() as u32).max(1);
        if u64::from(sw) * u64::from(sh) > self.options.max_frame_pixels {
            return Err(Error::TooLarge {
                path: "frame".into(),
                width: w as u32,
                height: h as u32,
                limit: format!(
                    "{} pixels of the face detector once scaled to {sw}x{sh} for faces from \
                     {} px (raise min_face)",
                    self.options.max_frame_pixels, self.options.min_face
                ),
            });
        }
        if sw.min(sh) < WINDOW || short < self.options.min_face as f32 {
            // No face of the searched sizes fits in this frame.
            return Ok(Vec::new());
        }
        if scale >= 1.0 {
            // Enlarging (faces under 40 px searched): bilinear in fixed point.
            resample::bilinear_into(frame, sw as usize, sh as usize, &mut self.scaled);
        } else {
            // Shrinking: an area-like filter, so that fine texture does not alias.
            let grey = crate::imageio::to_gray_image(frame);
            self.scaled = image::imageops::resize(&grey, sw, sh, FilterType::Triangle).into_raw();
        }
        // In scanned pixels, at most the scanned frame's shorter side.
        let max_face = ((self.options.max_face as f32 * scale).round() as u32).min(sw.min(sh));
        let scan = ScanOptions {
            max_face: max_face.max(WINDOW) as usize,
            pyramid_scale: self.options.pyramid_scale,
            step: self.options.step as usize,
            score_threshold: self.options.score_threshold,
        };
        let found = self
            .funnel
            .detect(&self.scaled, sw as usize, sh as usize, &scan);
        let mut boxes: Vec<FaceBox> = found
            .iter()
            .filter_map(|f| {
                let (bx, by, side) = (f.x as f32, f.y as f32, f.side as f32);
                let x0 = (bx / scale).max(0.0);
                let y0 = (by / scale).max(0.0);
                let x1 = ((bx + side) / scale).min(w as f32);
                let y1 = ((by + side) / scale).min(h as f32);
                if x1 - x0 < 1.0 || y1 - y0 < 1.0 {
                    return None;
                }
                Some(FaceBox {
                    x: x0.round() as u32,
                    y: y0.round() as u32,
                    width: (x1 - x0).round() as u32,
                    height: (y1 - y0).round() as u32,
                    score: f.score as f32,
                })
            })
            .collect();
        boxes.sort_by(|a, b| {
            (b.width as u64 * b.height as u64)
                .cmp(&(a.width as u64 * a.height as u64))
                .then(b.score.total_cmp(&a.score))
        });
        Ok(boxes)
    }
}
