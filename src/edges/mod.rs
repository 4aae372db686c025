//! Edge detectors: the wavelet edge detector (grey-level strength and orientation from
//! lifting-wavelet detail coefficients) and the classical detectors beside it.
//!
//! Every detector gives an [`EdgeMap`] (strength plus gradient components, so the
//! orientation is `gy.atan2(gx)`); the binary map is a second step
//! ([`nms`] thinning, then [`hysteresis`]).

/// Defines `fn $name(args) -> ret { body }` whose body is compiled twice, for AVX2 and for
/// the build target, and runs the AVX2 copy when the CPU has it (checked at run time). For
/// the hot loops of the detectors: the default x86-64 target has only SSE2, so the same
/// loops vectorise over 8 lanes instead of 4 (helpers they call must be `#[inline(always)]`
/// to be compiled into the AVX2 copy). Both copies run the same operations in the same order,
/// so they give identical results.
macro_rules! dispatch_avx2 {
    ($(#[$meta:meta])* fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            fn avx2($($arg: $ty),*) $(-> $ret)? $body
            #[cfg_attr(target_arch = "x86_64", inline(never))]
            fn portable($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked on the line above), the only
                // requirement of the avx2 copy.
                return unsafe { avx2($($arg),*) };
            }
            portable($($arg),*)
        }
    };
}

pub mod boundary;
pub mod canny;
pub mod colour;
pub mod gaussian;
mod haar_fine;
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
    /// The colour boundary detector ([`boundary`]): CIELAB wavelet gradients, levels 1-4,
    /// combined by a logistic model fitted on BSDS500 train (a grey input is read as R = G = B).
    Boundary,
}

impl Method {
    /// All methods, in the order reports list them.
    pub const ALL: [Method; 7] = [
        Method::Wavelet,
        Method::Sobel,
        Method::Prewitt,
        Method::Roberts,
        Method::Canny,
        Method::Log,
        Method::Boundary,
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
            Method::Boundary => "boundary",
        }
    }
}

/// Gives `plane` the size `width × height`; its contents are unspecified unless the size
/// changed (then every sample is `fill`). For `_into` functions that overwrite every sample:
/// unlike [`Plane::reshape`] it does not clear a buffer that already has the right size.
pub(crate) fn fit<T: Copy>(plane: &mut Plane<T>, width: usize, height: usize, fill: T) {
    if plane.dims() != (width, height) {
        plane.reshape(width, height, fill);
    }
}

/// The Sobel-family detectors' default options, shared by the dispatcher.
fn gradient_defaults() -> sobel::GradientOptions {
    sobel::GradientOptions::default()
}

/// The edge map of `method` with its default options.
///
/// For Sobel, Prewitt and Roberts the gradient and its L2 strength; for Canny the
/// pre-threshold response, the Sobel map of the Gaussian-smoothed image (not yet thinned, so
/// that [`nms::non_max_suppression`] of it is Canny's thinned strength); for LoG the
/// zero-crossing strength with the gradient of the smoothed image; for the wavelet detector
/// [`wavelet_edges::wavelet_edges`] with its defaults.
///
/// ```
/// use wavegate::edges::{detect, Method};
/// use wavegate::Plane;
/// let img = Plane::from_fn(16, 16, |x, _| if x >= 8 { 255u8 } else { 0 });
/// let map = detect(Method::Sobel, &img)?;
/// assert!(map.strength.get(8, 8) > 0.0 && map.strength.get(2, 8) == 0.0);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn detect(method: Method, input: &Plane<u8>) -> crate::Result<EdgeMap> {
    Ok(match method {
        Method::Wavelet => wavelet_edges::wavelet_edges(input, &Default::default())?,
        Method::Sobel => sobel::sobel(input, &gradient_defaults()),
        Method::Prewitt => prewitt::prewitt(input, &gradient_defaults()),
        Method::Roberts => roberts::roberts(input, &roberts::RobertsOptions::default()),
        Method::Canny => canny::canny_edge_map(input, &canny::CannyOptions::default())?,
        Method::Log => log::log_edge_map(input, &log::LogOptions::default())?,
        Method::Boundary => boundary::boundary_edges(&input.map(|v| [v; 3]), &Default::default())?,
    })
}

/// The 0/255 edge map of `method` with its default options.
///
/// Canny and LoG run their own pipelines ([`canny::canny`], [`log::log_edges`]); the others
/// (wavelet included) are thinned with [`nms::non_max_suppression`] and thresholded by
/// [`hysteresis::hysteresis`] with [`hysteresis::auto_thresholds`].
pub fn binary(method: Method, input: &Plane<u8>) -> crate::Result<Plane<u8>> {
    match method {
        Method::Canny => Ok(canny::canny(input, &canny::CannyOptions::default())?.edges),
        Method::Log => Ok(log::log_edges(input, &log::LogOptions::default())?.edges),
        _ => {
            let thinned = nms::non_max_suppression(&detect(method, input)?);
            let t = hysteresis::auto_thresholds(&thinned);
            Ok(hysteresis::hysteresis(&thinned, t))
        }
    }
}

/// How [`soft_boundaries_with`] scales the thinned strength into [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftOptions {
    /// The strength at this quantile of the image's nonzero thinned strengths maps to 1
    /// (everything above saturates at 1). Default 0.99: robust to a few outliers, unlike the
    /// maximum, and per image, so that one threshold suits images of different contrast.
    pub saturation_quantile: f32,
}

impl Default for SoftOptions {
    fn default() -> Self {
        SoftOptions {
            saturation_quantile: 0.99,
        }
    }
}

/// [`soft_boundaries_with`] with the default options: the map the BSDS benchmark scores.
pub fn soft_boundaries(method: Method, input: &Plane<u8>) -> crate::Result<Plane<f32>> {
    soft_boundaries_with(method, input, &SoftOptions::default())
}

/// A thin soft boundary map in [0, 1] for `method`.
///
/// The thinned strength — [`nms::non_max_suppression`] of [`detect`] (for Canny: of the
/// smoothed Sobel map, so the benchmark's threshold sweep plays the role of Canny's
/// thresholds; for the wavelet detector: of [`wavelet_edges::wavelet_edges`] with the
/// [`wavelet_edges::WaveletEdgeOptions::boundaries`] preset), and for LoG the zero-crossing strength, already thin — divided by its
/// `saturation_quantile` among the nonzero pixels (from the 1024-bin histogram of
/// [`hysteresis::auto_thresholds_with`]) and clamped to 1. A map without any edge is all 0.
/// The boundary detector's thinned probability is not scaled (see [`soft_boundaries_rgb`]).
pub fn soft_boundaries_with(
    method: Method,
    input: &Plane<u8>,
    options: &SoftOptions,
) -> crate::Result<Plane<f32>> {
    let q = check_quantile(options)?;
    // Natural-image boundaries are coarser than face features: the benchmark scores the
    // wavelet detector with its boundary preset (levels 2-4), which measured ODS 0.579 on
    // BSDS val against 0.523 for the face-oriented default (levels 1-2).
    let map = match method {
        Method::Wavelet => {
            wavelet_edges::wavelet_edges(input, &wavelet_edges::WaveletEdgeOptions::boundaries())?
        }
        _ => detect(method, input)?,
    };
    let thin = match method {
        Method::Log => map.strength,
        // Already a probability (see soft_boundaries_rgb).
        Method::Boundary => return Ok(probability_ridges(&map)),
        _ => nms::non_max_suppression(&map),
    };
    Ok(scale_soft(thin, q))
}

/// The thin soft boundary map of the colour boundary detector on a colour image: the
/// non-maximum suppression of [`boundary::boundary_edges`] (the BSDS benchmark scores it with
/// the default, fitted model). Its values are the model's boundary probabilities, used as
/// they are: unlike the other detectors' strengths they are calibrated on the training set,
/// so one threshold means the same on every image (per-image scaling measured ODS F 0.590
/// against 0.616 on 40 BSDS train images).
pub fn soft_boundaries_rgb(
    rgb: &Plane<[u8; 3]>,
    boundary: &boundary::BoundaryOptions,
) -> crate::Result<Plane<f32>> {
    let map = boundary::boundary_edges(rgb, boundary)?;
    Ok(probability_ridges(&map))
}

/// The non-maximum suppression of a probability map, NaN mapped to 0.
fn probability_ridges(map: &EdgeMap) -> Plane<f32> {
    let mut thin = nms::non_max_suppression(map);
    for v in thin.data_mut() {
        *v = v.clamp(0.0, 1.0).max(0.0);
    }
    thin
}

/// The validated saturation quantile.
fn check_quantile(options: &SoftOptions) -> crate::Result<f32> {
    let q = options.saturation_quantile;
    if !(q > 0.0 && q <= 1.0) {
        return Err(crate::Error::Parameter {
            name: "saturation_quantile",
            value: q.to_string(),
            expected: "a fraction in (0, 1]",
        });
    }
    Ok(q)
}

/// Divides a thinned strength by its `q` quantile among the nonzero pixels, clamped to 1.
fn scale_soft(mut thin: Plane<f32>, q: f32) -> Plane<f32> {
    let scale = hysteresis::auto_thresholds_with(
        &thin,
        &hysteresis::AutoThresholdOptions {
            high_quantile: q,
            low_ratio: 1.0,
        },
    )
    .high;
    let inverse = if scale.is_finite() && scale > 0.0 {
        1.0 / scale
    } else {
        0.0
    };
    for v in thin.data_mut() {
        // max(0) also maps NaN to 0.
        *v = (*v * inverse).clamp(0.0, 1.0).max(0.0);
    }
    thin
}
