//! The crop geometry guard of a cropped-mode gallery: a probe or an enrolment image must
//! have about the size and shape of the crops already enrolled, so that a whole camera
//! frame is never scored (or enrolled) as if it were a face crop.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::gallery::{AcquisitionMode, Gallery};
use crate::matcher::StaffId;

/// Largest accepted ratio between the image's aspect (width / height) and the crops'.
pub const MAX_ASPECT_RATIO: f64 = 1.25;
/// Largest accepted scale between the image's sides and the crops' (either way).
pub const MAX_SCALE: f64 = 2.0;

/// The size of the face crops a cropped-mode gallery was enrolled with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CropSize {
    /// Crop width in pixels.
    pub width: u32,
    /// Crop height in pixels.
    pub height: u32,
}

impl CropSize {
    /// The geometry of `gallery`'s enrolled crops (those of the first enrolled person);
    /// `None` for a frame-mode gallery or an empty one.
    pub fn of_gallery(gallery: &Gallery) -> Result<Option<Self>> {
        if gallery.acquisition() != AcquisitionMode::Cropped {
            return Ok(None);
        }
        let Some(first) = gallery.manifest().staff.first() else {
            return Ok(None);
        };
        let id = StaffId::new(first.id.as_str())?;
        Ok(gallery.crops(&id)?.first().map(|c| CropSize {
            width: c.width,
            height: c.height,
        }))
    }

    /// Whether a `width`×`height` image has about this size and shape (aspect within
    /// [`MAX_ASPECT_RATIO`], each side within [`MAX_SCALE`]).
    pub fn fits(&self, width: u32, height: u32) -> bool {
        if width == 0 || height == 0 || self.width == 0 || self.height == 0 {
            return false;
        }
        let aspect = (f64::from(width) / f64::from(height))
            / (f64::from(self.width) / f64::from(self.height));
        let sx = f64::from(width) / f64::from(self.width);
        let sy = f64::from(height) / f64::from(self.height);
        let within = |r: f64, m: f64| r <= m && r >= 1.0 / m;
        within(aspect, MAX_ASPECT_RATIO) && within(sx, MAX_SCALE) && within(sy, MAX_SCALE)
    }

    /// [`Error::CropGeometry`] unless the image fits.
    pub fn check(&self, gallery: &Path, image: &str, width: u32, height: u32) -> Result<()> {
        if self.fits(width, height) {
            return Ok(());
        }
        Err(Error::CropGeometry {
            path: PathBuf::from(gallery),
            image: image.to_string(),
            width,
            height,
            crop_width: self.width,
            crop_height: self.height,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn att_crops_fit_and_whole_frames_do_not() {
        let g = CropSize {
            width: 92,
            height: 112,
        };
        assert!(g.fits(92, 112));
        assert!(g.fits(100, 120));
        assert!(g.fits(184, 224));
        assert!(!g.fits(320, 243), "a Yale frame");
        assert!(!g.fits(640, 480));
        assert!(!g.fits(112, 92), "aspect 0.82 vs 1.22");
        assert!(!g.fits(40, 50), "too small");
        assert!(!g.fits(0, 112));
    }
}
