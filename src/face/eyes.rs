//! Eye localisation inside a face region: the region is first warped to a small working
//! crop using the eye positions expected for that kind of region, then each eye is the
//! strongest dark blob (a difference of Gaussians: surround minus centre) near its expected
//! place, refined to sub-pixel precision and checked for a plausible pair.

use nalgebra::Point2;

use crate::error::Result;
use crate::face::FaceBox;
use crate::face::align::{CropGeometry, EyePair, Point, align_crop, eye_similarity};
use crate::face::illumination::{blur_into, gaussian_taps};
use crate::plane::Plane;

/// What kind of face region the eyes are searched in (the prior eye positions differ).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Region {
    /// A box from the detector.
    Detected,
    /// A whole pre-cropped face image (AT&T-like framing: head and some shoulders).
    Cropped,
}

/// Whether to search for the eyes or trust the region's geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EyeMode {
    /// Search for dark blobs near the expected places; fall back to them when implausible.
    Locate,
    /// Use the expected places from the region's geometry only.
    RegionGeometry,
}

/// How the eyes of a face were obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EyeSource {
    /// Found in the image.
    Located,
    /// Taken from the region's geometry (search disabled or result implausible).
    RegionGeometry,
}

/// Eye positions expected in a region, as fractions of its width and height.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EyePrior {
    /// Left eye (x, y) as fractions of the region.
    pub left: (f32, f32),
    /// Right eye (x, y) as fractions of the region.
    pub right: (f32, f32),
}

impl EyePrior {
    fn in_box(&self, b: &FaceBox) -> EyePair {
        let at = |(fx, fy): (f32, f32)| {
            Point::new(
                b.x as f32 + fx * b.width as f32 - 0.5,
                b.y as f32 + fy * b.height as f32 - 0.5,
            )
        };
        EyePair {
            left: at(self.left),
            right: at(self.right),
        }
    }
}

/// Settings of the eye search.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EyeOptions {
    /// Search or geometry only.
    pub mode: EyeMode,
    /// Expected eyes in a detector box.
    pub detected_prior: EyePrior,
    /// Expected eyes in a pre-cropped image.
    pub cropped_prior: EyePrior,
    /// Half-size of the search window around each expected eye, as a fraction of the
    /// expected eye distance (x, y).
    pub search: (f32, f32),
    /// Largest accepted tilt of the eye line, in degrees.
    pub max_tilt_degrees: f32,
    /// Accepted eye distance, as a range of fractions of the expected distance.
    pub distance_range: (f32, f32),
}

impl Default for EyeOptions {
    fn default() -> Self {
        EyeOptions {
            mode: EyeMode::RegionGeometry,
            detected_prior: EyePrior {
                left: (0.31, 0.38),
                right: (0.69, 0.38),
            },
            cropped_prior: EyePrior {
                left: (0.31, 0.42),
                right: (0.69, 0.42),
            },
            search: (0.3, 0.25),
            max_tilt_degrees: 20.0,
            distance_range: (0.7, 1.4),
        }
    }
}

/// Eyes found in a region, with how.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FoundEyes {
    /// The eye centres in image pixels.
    pub eyes: EyePair,
    /// Located or taken from the geometry.
    pub source: EyeSource,
}

/// Working crop: the expected eyes are placed 24 px apart.
const WORK: CropGeometry = CropGeometry {
    width: 48,
    height: 48,
    eyes: EyePair {
        left: Point { x: 12.0, y: 18.0 },
        right: Point { x: 36.0, y: 18.0 },
    },
};

/// Finds the eyes of the face in `region` of `image`.
pub fn find_eyes(
    image: &Plane<u8>,
    face: &FaceBox,
    region: Region,
    options: &EyeOptions,
) -> Result<FoundEyes> {
    let prior = match region {
        Region::Detected => options.detected_prior,
        Region::Cropped => options.cropped_prior,
    }
    .in_box(face);
    let fallback = FoundEyes {
        eyes: prior,
        source: EyeSource::RegionGeometry,
    };
    if options.mode == EyeMode::RegionGeometry {
        return Ok(fallback);
    }
    let work = align_crop(image, &prior, &WORK)?;
    let response = dark_blob_response(&work);
    let d = WORK.eyes.distance();
    let (hx, hy) = (options.search.0 * d, options.search.1 * d);
    let l = best_in_window(&response, WORK.eyes.left, hx, hy);
    let r = best_in_window(&response, WORK.eyes.right, hx, hy);
    let (Some(l), Some(r)) = (l, r) else {
        return Ok(fallback);
    };
    let found_work = EyePair { left: l, right: r };
    let dist = found_work.distance() / d;
    let tilt = (r.y - l.y).atan2(r.x - l.x).to_degrees().abs();
    if !(dist >= options.distance_range.0
        && dist <= options.distance_range.1
        && tilt <= options.max_tilt_degrees)
    {
        return Ok(fallback);
    }
    // Map back to image coordinates.
    let to_work = eye_similarity(&prior, &WORK.eyes)?;
    let back = |p: Point| {
        let q = to_work.inverse_transform_point(&Point2::new(f64::from(p.x), f64::from(p.y)));
        Point::new(q.x as f32, q.y as f32)
    };
    Ok(FoundEyes {
        eyes: EyePair {
            left: back(l),
            right: back(r),
        },
        source: EyeSource::Located,
    })
}

/// Surround minus centre: large where a small dark blob sits on a brighter surround.
fn dark_blob_response(work: &Plane<f32>) -> Plane<f32> {
    let (w, h) = work.dims();
    let mut tmp = Plane::new(w, h);
    let mut centre = Plane::new(w, h);
    let mut surround = Plane::new(w, h);
    blur_into(work, &gaussian_taps(1.2), &mut tmp, &mut centre);
    blur_into(work, &gaussian_taps(3.5), &mut tmp, &mut surround);
    Plane::from_fn(w, h, |x, y| surround.get(x, y) - centre.get(x, y))
}

/// The response maximum in the window around `at`, refined by a 3×3 parabola fit.
fn best_in_window(r: &Plane<f32>, at: Point, hx: f32, hy: f32) -> Option<Point> {
    let (w, h) = r.dims();
    let x0 = ((at.x - hx).floor().max(1.0)) as usize;
    let x1 = ((at.x + hx).ceil() as usize).min(w.saturating_sub(2));
    let y0 = ((at.y - hy).floor().max(1.0)) as usize;
    let y1 = ((at.y + hy).ceil() as usize).min(h.saturating_sub(2));
    let mut best: Option<(usize, usize, f32)> = None;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let v = r.get(x, y);
            if best.is_none_or(|(_, _, b)| v > b) {
                best = Some((x, y, v));
            }
        }
    }
    let (bx, by, bv) = best?;
    if bv.is_nan() || bv <= 0.0 {
        return None;
    }
    let refine = |m: f32, c: f32, p: f32| {
        let den = m - 2.0 * c + p;
        if den < 0.0 {
            (0.5 * (m - p) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        }
    };
    let dx = refine(r.get(bx - 1, by), bv, r.get(bx + 1, by));
    let dy = refine(r.get(bx, by - 1), bv, r.get(bx, by + 1));
    Some(Point::new(bx as f32 + dx, by as f32 + dy))
}
