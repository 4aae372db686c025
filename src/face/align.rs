//! Eye-based alignment: the similarity transform taking two eye points to fixed canonical
//! points, and the bilinear warp of a frame into the canonical crop.

use nalgebra::{Point2, Similarity2, Vector2};

use crate::error::{Error, Result};
use crate::plane::Plane;

/// A point in pixel coordinates (x to the right, y down; pixel centres at integers).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Point {
    /// Column.
    pub x: f32,
    /// Row.
    pub y: f32,
}

impl Point {
    /// A point at (x, y).
    pub fn new(x: f32, y: f32) -> Self {
        Point { x, y }
    }
}

/// The two eye centres, `left` being the one with the smaller x in the image.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EyePair {
    /// The eye on the image's left (the subject's right eye).
    pub left: Point,
    /// The eye on the image's right.
    pub right: Point,
}

impl EyePair {
    /// Distance between the eye centres in pixels.
    pub fn distance(&self) -> f32 {
        (self.right.x - self.left.x).hypot(self.right.y - self.left.y)
    }
}

/// The canonical crop: its size and where the eyes land in it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CropGeometry {
    /// Crop width in pixels.
    pub width: usize,
    /// Crop height in pixels.
    pub height: usize,
    /// Where the eyes are placed in the crop.
    pub eyes: EyePair,
}

impl Default for CropGeometry {
    /// 64×80 with the eyes at (21.5, 34) and (42.5, 34), 21 px apart: AT&T-like framing,
    /// the whole head with hair line and jaw (both carry identity).
    fn default() -> Self {
        CropGeometry {
            width: 64,
            height: 80,
            eyes: EyePair {
                left: Point::new(21.5, 34.0),
                right: Point::new(42.5, 34.0),
            },
        }
    }
}

impl CropGeometry {
    /// Checks that the crop has pixels and distinct eye points.
    pub fn validate(&self) -> Result<()> {
        if self.width < 8 || self.height < 8 || self.width > 1024 || self.height > 1024 {
            return Err(Error::Parameter {
                name: "crop size",
                value: format!("{}x{}", self.width, self.height),
                expected: "8 to 1024 pixels a side",
            });
        }
        if self.eyes.distance().is_nan() || self.eyes.distance() < 2.0 {
            return Err(Error::Parameter {
                name: "crop eyes",
                value: format!("{:?}", self.eyes),
                expected: "two eye points at least 2 px apart",
            });
        }
        Ok(())
    }
}

/// The similarity transform (rotation, uniform scale, translation) taking `from` eyes to
/// `to` eyes exactly.
pub(crate) fn eye_similarity(from: &EyePair, to: &EyePair) -> Result<Similarity2<f64>> {
    let f = Vector2::new(
        f64::from(from.right.x - from.left.x),
        f64::from(from.right.y - from.left.y),
    );
    let t = Vector2::new(
        f64::from(to.right.x - to.left.x),
        f64::from(to.right.y - to.left.y),
    );
    let (fl, tl) = (f.norm(), t.norm());
    if !(fl > 1e-6 && tl > 1e-6 && fl.is_finite() && tl.is_finite()) {
        return Err(Error::Degenerate {
            what: format!("eye points {from:?} -> {to:?}"),
            reason: "do not define a transform (eyes coincide)".into(),
        });
    }
    let scale = tl / fl;
    let angle = t.y.atan2(t.x) - f.y.atan2(f.x);
    let rot = Similarity2::new(Vector2::zeros(), angle, scale);
    let src = Point2::new(f64::from(from.left.x), f64::from(from.left.y));
    let dst = Point2::new(f64::from(to.left.x), f64::from(to.left.y));
    let moved = rot.transform_point(&src);
    Ok(Similarity2::new(dst - moved, angle, scale))
}

/// Bilinear sample of `image` at (x, y), replicating the border.
#[inline]
fn sample(image: &Plane<u8>, x: f64, y: f64) -> f32 {
    let (w, h) = image.dims();
    let xc = x.clamp(0.0, (w - 1) as f64);
    let yc = y.clamp(0.0, (h - 1) as f64);
    let x0 = xc.floor() as usize;
    let y0 = yc.floor() as usize;
    let x1 = (x0 + 1).min(w - 1);
    let y1 = (y0 + 1).min(h - 1);
    let fx = (xc - x0 as f64) as f32;
    let fy = (yc - y0 as f64) as f32;
    let r0 = image.row(y0);
    let r1 = image.row(y1);
    let top = f32::from(r0[x0]) * (1.0 - fx) + f32::from(r0[x1]) * fx;
    let bottom = f32::from(r1[x0]) * (1.0 - fx) + f32::from(r1[x1]) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// Warps `image` so that `eyes` land on `geometry.eyes`, giving a `geometry` sized crop
/// (grey levels 0..=255 as `f32`).
///
/// When the crop is much smaller than the source region (downscaling by more than 1.5),
/// the source is box-averaged over the footprint of each crop pixel to avoid aliasing.
pub fn align_crop(
    image: &Plane<u8>,
    eyes: &EyePair,
    geometry: &CropGeometry,
) -> Result<Plane<f32>> {
    let mut out = Plane::new(geometry.width, geometry.height);
    align_crop_into(image, eyes, geometry, &mut out)?;
    Ok(out)
}

/// [`align_crop`] into a caller buffer (reshaped to the crop size).
pub fn align_crop_into(
    image: &Plane<u8>,
    eyes: &EyePair,
    geometry: &CropGeometry,
    out: &mut Plane<f32>,
) -> Result<()> {
    geometry.validate()?;
    if image.width() == 0 || image.height() == 0 {
        return Err(Error::Empty {
            what: "image to align",
            expected: "at least 1x1 pixels",
        });
    }
    let to_crop = eye_similarity(eyes, &geometry.eyes)?;
    let back = to_crop.inverse();
    // Source pixels per crop pixel.
    let step = 1.0 / to_crop.scaling();
    // Supersampling: n×n sub-samples per crop pixel when shrinking.
    let n = if step > 1.5 {
        (step.round() as usize).min(8)
    } else {
        1
    };
    out.reshape(geometry.width, geometry.height, 0.0);
    let inv_n2 = 1.0 / (n * n) as f32;
    for y in 0..geometry.height {
        let row = out.row_mut(y);
        for (x, v) in row.iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for sy in 0..n {
                for sx in 0..n {
                    let ox = (sx as f64 + 0.5) / n as f64 - 0.5;
                    let oy = (sy as f64 + 0.5) / n as f64 - 0.5;
                    let p = back.transform_point(&Point2::new(x as f64 + ox, y as f64 + oy));
                    acc += sample(image, p.x, p.y);
                }
            }
            *v = acc * inv_n2;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn similarity_maps_eyes_exactly() {
        let from = EyePair {
            left: Point::new(100.0, 80.0),
            right: Point::new(150.0, 95.0),
        };
        let to = CropGeometry::default().eyes;
        let s = eye_similarity(&from, &to).unwrap();
        for (a, b) in [(from.left, to.left), (from.right, to.right)] {
            let p = s.transform_point(&Point2::new(f64::from(a.x), f64::from(a.y)));
            assert!((p.x - f64::from(b.x)).abs() < 1e-9 && (p.y - f64::from(b.y)).abs() < 1e-9);
        }
    }

    #[test]
    fn coincident_eyes_are_an_error() {
        let p = Point::new(3.0, 3.0);
        let e = EyePair { left: p, right: p };
        assert!(eye_similarity(&e, &CropGeometry::default().eyes).is_err());
    }

    #[test]
    fn identity_warp_copies_pixels() {
        let img = Plane::from_fn(64, 80, |x, y| ((x * 3 + y * 7) % 256) as u8);
        let g = CropGeometry::default();
        let crop = align_crop(&img, &g.eyes, &g).unwrap();
        for y in 0..80 {
            for x in 0..64 {
                assert!((crop.get(x, y) - f32::from(img.get(x, y))).abs() < 1e-3);
            }
        }
    }
}
