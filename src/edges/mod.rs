//! Edge detectors: the wavelet edge detector (grey-level strength and orientation from
//! lifting-wavelet detail coefficients) and the classical detectors beside it.
//!
//! Every detector gives an [`EdgeMap`] (strength plus gradient components, so the
//! orientation is `gy.atan2(gx)`); the binary map is a second step
//! ([`nms`] thinning, then [`hysteresis`]).

pub mod canny;
pub mod gaussian;
pub mod hysteresis;
pub mod log;
pub mod nms;
pub mod prewitt;
pub mod roberts;
pub mod sobel;
pub mod wavelet_edges;

use crate::plane::Plane;

/// How a gradient's two components combine into one strength.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Norm {
    /// `|gx| + |gy|` (cheaper; OpenCV's default for Canny).
    L1,
    /// `sqrt(gx² + gy²)` (the Euclidean length; imageproc's choice).
    #[default]
    L2,
}

impl Norm {
    /// The strength of the gradient `(gx, gy)` under this norm.
    #[inline]
    pub fn of(self, gx: f32, gy: f32) -> f32 {
        match self {
            Norm::L1 => gx.abs() + gy.abs(),
            Norm::L2 => (gx * gx + gy * gy).sqrt(),
        }
    }
}

/// Integer gradient components of an 8-bit image (Sobel, Prewitt), as OpenCV's `CV_16S`
/// output of `Sobel(dx=1)` and `Sobel(dy=1)`.
#[derive(Clone, Debug, PartialEq)]
pub struct IntGradients {
    /// Horizontal component (positive when intensity grows to the right).
    pub gx: Plane<i16>,
    /// Vertical component (positive when intensity grows downwards).
    pub gy: Plane<i16>,
}

impl IntGradients {
    /// Zero gradients of the given size, for `_into` functions to fill.
    pub fn new(width: usize, height: usize) -> Self {
        IntGradients {
            gx: Plane::new(width, height),
            gy: Plane::new(width, height),
        }
    }
}

/// Grey-level edge strength with the gradient that gives its orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeMap {
    /// Edge strength per pixel (non-negative; its scale depends on the detector).
    pub strength: Plane<f32>,
    /// Horizontal gradient component (positive when intensity grows to the right).
    pub gx: Plane<f32>,
    /// Vertical gradient component (positive when intensity grows downwards).
    pub gy: Plane<f32>,
}

impl EdgeMap {
    /// An empty map of the given size, for `_into` functions to fill.
    pub fn new(width: usize, height: usize) -> Self {
        EdgeMap {
            strength: Plane::new(width, height),
            gx: Plane::new(width, height),
            gy: Plane::new(width, height),
        }
    }

    /// Orientation of the gradient in radians, in (-π, π].
    pub fn orientation(&self) -> Plane<f32> {
        Plane::from_fn(self.gx.width(), self.gx.height(), |x, y| {
            self.gy.get(x, y).atan2(self.gx.get(x, y))
        })
    }
}

/// The detectors wavegate offers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The wavelet edge detector ([`wavelet_edges`]).
    Wavelet,
    /// Sobel 3×3 gradient magnitude.
    Sobel,
    /// Prewitt 3×3 gradient magnitude.
    Prewitt,
    /// Roberts cross 2×2 gradient magnitude.
    Roberts,
    /// Canny: Gaussian smoothing, Sobel, thinning, hysteresis.
    Canny,
    /// Zero-crossings of the Laplacian of Gaussian.
    Log,
}

impl Method {
    /// All methods, in the order reports list them.
    pub const ALL: [Method; 6] = [
        Method::Wavelet,
        Method::Sobel,
        Method::Prewitt,
        Method::Roberts,
        Method::Canny,
        Method::Log,
    ];

    /// The lower-case name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Wavelet => "wavelet",
            Method::Sobel => "sobel",
            Method::Prewitt => "prewitt",
            Method::Roberts => "roberts",
            Method::Canny => "canny",
            Method::Log => "log",
        }
    }
}
