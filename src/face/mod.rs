//! Faces: detection in a frame, eye alignment to a canonical crop, Tan-Triggs illumination
//! normalisation, characteristic lines, and the feature vector the subspace model is fitted on.
//!
//! ```no_run
//! # fn main() -> wavegate::Result<()> {
//! use wavegate::face::{features, Acquisition, FacePipeline, PipelineOptions};
//! let frame = wavegate::imageio::read_grey("subject01.normal.png", &Default::default())?;
//! let mut pipeline = FacePipeline::new(PipelineOptions::default())?;
//! if let Some(face) = pipeline.normalise(&frame, Acquisition::Frame)? {
//!     let v = features(&face);
//!     println!("{} faces, used {:?}, {} features", face.faces_found, face.face, v.len());
//! }
//! # Ok(()) }
//! ```

pub mod align;
pub mod augment;
pub mod detect;
pub mod eyes;
pub mod feature;
mod funnel;
pub mod hausdorff;
pub mod illumination;
pub mod lines;
pub mod profiles;
mod resample;

pub use align::{CropGeometry, EyePair, Point};
pub use augment::{AugmentOptions, Mirror, augmented_crops};
pub use detect::{DetectOptions, FaceDetector};
pub use feature::{
    FEATURE_VERSION, FeatureChannel, FeatureLayout, FeatureOptions, enrolment_features,
    feature_layout, features, features_with,
};
pub use hausdorff::{LineHausdorffOptions, line_similarity, line_similarity_with};
pub use illumination::TanTriggsOptions;
pub use lines::{LineEdgeMap, LineOptions, Segment, line_edge_map, line_edge_map_with};
pub use profiles::{FeatureRows, LineProfiles, line_profiles};

use crate::error::{Error, Result};
use crate::plane::Plane;

/// `wavegate detect --repeat N --json`: the faces found and the median times of N runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DetectTiming {
    /// Version of this JSON shape ([`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The faces found, best first.
    pub faces: Vec<FaceBox>,
    /// Median milliseconds of decoding and detection.
    pub detect_ms_median: f64,
    /// Median milliseconds of decoding, detection, alignment, normalisation and features.
    pub pipeline_ms_median: f64,
}

/// The bundled SeetaFace frontal detector model file (BSD-2, see `src/face/model/`), for
/// callers that run another evaluator of it (the benchmark's peer).
pub static DETECTOR_MODEL: &[u8] = funnel::MODEL_BYTES;

/// `wavegate bench detect --json`: detection times per frame, ours and the peer's.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DetectBench {
    /// Version of this JSON shape ([`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// Smallest face side searched, in pixels (up to the whole frame).
    pub min_face: u32,
    /// One row per frame.
    pub rows: Vec<DetectBenchRow>,
    /// Median over the frames of our median milliseconds.
    pub median_ms: f64,
    /// The same for the peer (`None` when it was not run).
    pub peer_median_ms: Option<f64>,
}

/// One frame of [`DetectBench`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DetectBenchRow {
    /// The frame's path.
    pub image: String,
    /// Faces we found.
    pub faces: usize,
    /// Our median milliseconds per detection.
    pub median_ms: f64,
    /// Faces the peer (rustface) found.
    pub peer_faces: Option<usize>,
    /// The peer's median milliseconds.
    pub peer_median_ms: Option<f64>,
}

/// A face's box in frame pixels, clamped to the frame, with the detector's score.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FaceBox {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Detector confidence (higher = more face-like; SeetaFace cascade score). For
    /// [`Acquisition::Cropped`] input, where nothing is detected, it is 0.
    pub score: f32,
}

/// How the input was taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Acquisition {
    /// A whole camera frame: the face is detected first.
    Frame,
    /// A pre-cropped face (AT&T-like): no detection; the whole image is the face region.
    Cropped,
}

/// A face ready for description: where it was, the aligned and illumination-normalised
/// crop, and how many faces the frame held.
#[derive(Clone, Debug, PartialEq)]
pub struct NormalisedFace {
    /// The face region used (the largest face when there were several).
    pub face: FaceBox,
    /// The canonical crop after alignment and Tan-Triggs (values in (-τ, τ), τ = 10).
    pub crop: Plane<f32>,
    /// Faces found in the frame (1 for cropped input).
    pub faces_found: usize,
}

/// How the aligned crop's illumination is normalised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IlluminationMode {
    /// The Tan-Triggs chain (gamma, DoG, contrast equalisation); values in (-τ, τ).
    TanTriggs,
    /// Zero mean and unit standard deviation only (for comparison).
    Standardise,
}

/// Settings of the whole normalisation chain.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PipelineOptions {
    /// Which face sizes the detector searches.
    pub detect: DetectOptions,
    /// Eye search settings.
    pub eyes: eyes::EyeOptions,
    /// The canonical crop.
    pub crop: CropGeometry,
    /// Illumination normalisation method.
    pub illumination_mode: IlluminationMode,
    /// Tan-Triggs parameters (for [`IlluminationMode::TanTriggs`]).
    pub illumination: TanTriggsOptions,
    /// Smallest usable face side in frame pixels: smaller detections give `Ok(None)`.
    pub min_usable_face: u32,
}

/// The smallest face side, in pixels, that the recognition pipeline searches by default
/// (the checkpoint, enrolment and the HRI loop); lower it in [`PipelineOptions::detect`].
pub const RECOGNITION_MIN_FACE: u32 = 80;

impl Default for PipelineOptions {
    fn default() -> Self {
        PipelineOptions {
            // Recognition searches from RECOGNITION_MIN_FACE, not from the detector's 24 px:
            // measured on the HRI walk-in test and Yale leave-one-out, the 24 px search
            // shifts the boxes of large faces enough to change the templates (a false match
            // at FMR 0.05, one Yale miss) at 11 times the cost, and a face under 80 px is too
            // small to recognise reliably anyway. `detect` still finds faces from 24 px.
            detect: DetectOptions {
                min_face: RECOGNITION_MIN_FACE,
                ..DetectOptions::default()
            },
            eyes: eyes::EyeOptions::default(),
            crop: CropGeometry::default(),
            illumination_mode: IlluminationMode::TanTriggs,
            illumination: TanTriggsOptions::default(),
            min_usable_face: 24,
        }
    }
}

/// Detection, alignment and normalisation, set up once. Holds the detector (whose
/// `detect` needs `&mut self`), so keep one pipeline per thread.
#[derive(Debug)]
pub struct FacePipeline {
    detector: FaceDetector,
    options: PipelineOptions,
    scratch: illumination::TanTriggsScratch,
    aligned: Plane<f32>,
}

/// The result of locating the face and eyes, before normalisation (for overlays).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceLocation {
    /// The face region used.
    pub face: FaceBox,
    /// Where the eyes were placed in the frame.
    pub eyes: EyePair,
    /// How the eyes were found.
    pub eye_source: eyes::EyeSource,
    /// Faces found in the frame.
    pub faces_found: usize,
}

impl FacePipeline {
    /// Loads the detector model and checks the options.
    pub fn new(options: PipelineOptions) -> Result<Self> {
        options.crop.validate()?;
        let detector = FaceDetector::new(options.detect)?;
        Ok(FacePipeline {
            detector,
            options,
            scratch: illumination::TanTriggsScratch::default(),
            aligned: Plane::new(options.crop.width, options.crop.height),
        })
    }

    /// The options in force.
    pub fn options(&self) -> &PipelineOptions {
        &self.options
    }

    /// All faces in a frame, largest first.
    pub fn detect(&mut self, image: &Plane<u8>) -> Result<Vec<FaceBox>> {
        self.detector.detect(image)
    }

    /// Finds the face region and the eyes; `Ok(None)` when there is no usable face.
    pub fn locate(
        &mut self,
        image: &Plane<u8>,
        acquisition: Acquisition,
    ) -> Result<Option<FaceLocation>> {
        let (w, h) = image.dims();
        let min = self.options.min_usable_face as usize;
        if w < min || h < min {
            return Ok(None);
        }
        let (face, faces_found, region) = match acquisition {
            Acquisition::Cropped => {
                let face = FaceBox {
                    x: 0,
                    y: 0,
                    width: w as u32,
                    height: h as u32,
                    score: 0.0,
                };
                (face, 1, eyes::Region::Cropped)
            }
            Acquisition::Frame => {
                let boxes = self.detector.detect(image)?;
                let Some(&first) = boxes.first() else {
                    return Ok(None);
                };
                if first.width.min(first.height) < self.options.min_usable_face {
                    return Ok(None);
                }
                (first, boxes.len(), eyes::Region::Detected)
            }
        };
        let found = eyes::find_eyes(image, &face, region, &self.options.eyes)?;
        Ok(Some(FaceLocation {
            face,
            eyes: found.eyes,
            eye_source: found.source,
            faces_found,
        }))
    }

    /// Detects (for [`Acquisition::Frame`]), aligns and normalises the face.
    ///
    /// `Ok(None)` means no usable face. With several faces the largest is used and
    /// [`NormalisedFace::faces_found`] says how many there were.
    pub fn normalise(
        &mut self,
        image: &Plane<u8>,
        acquisition: Acquisition,
    ) -> Result<Option<NormalisedFace>> {
        let Some(loc) = self.locate(image, acquisition)? else {
            return Ok(None);
        };
        let crop = self.normalise_at(image, &loc.eyes)?;
        Ok(Some(NormalisedFace {
            face: loc.face,
            crop,
            faces_found: loc.faces_found,
        }))
    }

    /// Aligns the given eye positions to the canonical crop and normalises illumination.
    pub fn normalise_at(&mut self, image: &Plane<u8>, eyes: &EyePair) -> Result<Plane<f32>> {
        if image.width() == 0 || image.height() == 0 {
            return Err(Error::Empty {
                what: "image to normalise",
                expected: "at least 1x1 pixels",
            });
        }
        align::align_crop_into(image, eyes, &self.options.crop, &mut self.aligned)?;
        let mut out = Plane::new(self.options.crop.width, self.options.crop.height);
        match self.options.illumination_mode {
            IlluminationMode::TanTriggs => illumination::tan_triggs_into(
                &self.aligned,
                &self.options.illumination,
                &mut self.scratch,
                &mut out,
            )?,
            IlluminationMode::Standardise => {
                let n = self.aligned.data().len() as f64;
                let mean = self
                    .aligned
                    .data()
                    .iter()
                    .map(|&v| f64::from(v))
                    .sum::<f64>()
                    / n;
                let var = self
                    .aligned
                    .data()
                    .iter()
                    .map(|&v| (f64::from(v) - mean).powi(2))
                    .sum::<f64>()
                    / n;
                let inv = if var > 1e-12 { 1.0 / var.sqrt() } else { 0.0 };
                for (o, &v) in out.data_mut().iter_mut().zip(self.aligned.data()) {
                    *o = ((f64::from(v) - mean) * inv) as f32;
                }
            }
        }
        Ok(out)
    }
}
