//! The Canny edge detector: Gaussian smoothing, Sobel gradients, non-maximum suppression along
//! the gradient, then 8-connected hysteresis.
//!
//! The stages follow `imageproc::edges::canny` exactly up to the thinned strength: the blur is
//! imageproc's (`σ` default 1.4, radius `ceil(2σ)`, `f32` accumulation, truncated to `u8` after
//! each pass, replicated borders), the gradient is the integer Sobel of the blurred image, the
//! strength its L2 norm, and [`non_max_suppression`](crate::edges::nms::non_max_suppression) keeps ties and zeroes the frame as
//! imageproc does. The thinned planes are therefore equal.
//!
//! The one difference is the hysteresis: ours follows all eight neighbours
//! ([`hysteresis`](crate::edges::hysteresis::hysteresis)). imageproc 0.27's tracking loop visits only six — (x+1, y), (x+1, y+1),
//! (x, y+1), (x−1, y−1), (x−1, y), (x−1, y+1) — and so misses weak pixels reachable only
//! upwards or up-right, (x, y−1) and (x+1, y−1). Our edges are a superset of imageproc's, and
//! equal to them when its six-neighbour tracking is replayed on our thinned plane (a test does
//! both).

use crate::edges::gaussian::{BlurScratch, GaussianKernel, Reach, blur_u8_into};
use crate::edges::hysteresis::{HysteresisScratch, ThresholdChoice, Thresholds, hysteresis_with};
use crate::edges::nms::{NmsRing, stream_sectors};
use crate::edges::sobel::{GradientOptions, GradientScratch, map_row3, size_scratch, sobel_into};
use crate::edges::{EdgeMap, Norm};
use crate::error::Result;
use crate::plane::Plane;

/// Settings of the Canny detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CannyOptions {
    /// Standard deviation of the Gaussian smoothing, in pixels (default 1.4, imageproc's).
    pub sigma: f32,
    /// Hysteresis thresholds on the thinned Sobel strength of the smoothed image (whose L2
    /// maximum is `sqrt(2)·1020 ≈ 1442`). Default: automatic from each frame's histogram.
    pub thresholds: ThresholdChoice,
    /// How the gradient components combine into the strength (default L2, as imageproc).
    pub norm: Norm,
}

impl Default for CannyOptions {
    fn default() -> Self {
        CannyOptions {
            sigma: 1.4,
            thresholds: ThresholdChoice::default(),
            norm: Norm::L2,
        }
    }
}

/// A configured Canny detector (the Gaussian kernel is built once).
#[derive(Clone, Debug)]
pub struct Canny {
    options: CannyOptions,
    kernel: GaussianKernel,
}

/// Reusable per-frame buffers of [`Canny`]; after a run they hold its intermediate stages.
#[derive(Clone, Debug)]
pub struct CannyScratch {
    blur: BlurScratch,
    blurred: Plane<u8>,
    gradient: GradientScratch,
    ring: NmsRing,
    hysteresis: HysteresisScratch,
    thinned: Plane<f32>,
}

impl Default for CannyScratch {
    fn default() -> Self {
        CannyScratch {
            blur: BlurScratch::default(),
            blurred: Plane::new(0, 0),
            gradient: GradientScratch::default(),
            ring: NmsRing::default(),
            hysteresis: HysteresisScratch::default(),
            thinned: Plane::new(0, 0),
        }
    }
}

impl CannyScratch {
    /// The smoothed image of the last run.
    pub fn blurred(&self) -> &Plane<u8> {
        &self.blurred
    }

    /// The thinned strength of the last [`Canny::detect_into`].
    pub fn thinned(&self) -> &Plane<f32> {
        &self.thinned
    }
}

/// What [`canny`] gives: the binary map, the thinned strength it came from and the thresholds.
#[derive(Clone, Debug, PartialEq)]
pub struct CannyOutput {
    /// 0/255 edges.
    pub edges: Plane<u8>,
    /// Thinned (non-maximum suppressed) Sobel strength of the smoothed image.
    pub thinned: Plane<f32>,
    /// The hysteresis thresholds used.
    pub thresholds: Thresholds,
}

impl Canny {
    /// Validates the options and builds the kernel.
    pub fn new(options: &CannyOptions) -> Result<Self> {
        options.thresholds.validate()?;
        let kernel = GaussianKernel::new(options.sigma, Reach::TwoSigma)?;
        Ok(Canny {
            options: *options,
            kernel,
        })
    }

    /// The options this detector was built with.
    pub fn options(&self) -> &CannyOptions {
        &self.options
    }

    /// The pre-threshold response: the Sobel gradient and strength of the smoothed image
    /// (not yet thinned), into `out`.
    pub fn edge_map_into(&self, input: &Plane<u8>, scratch: &mut CannyScratch, out: &mut EdgeMap) {
        blur_u8_into(input, &self.kernel, &mut scratch.blur, &mut scratch.blurred);
        let options = GradientOptions {
            norm: self.options.norm,
        };
        sobel_into(&scratch.blurred, &options, &mut scratch.gradient, out);
    }

    /// The whole detector into `out` (0/255, resized); returns the thresholds used. The
    /// stages stay readable in `scratch`.
    pub fn detect_into(
        &self,
        input: &Plane<u8>,
        scratch: &mut CannyScratch,
        out: &mut Plane<u8>,
    ) -> Thresholds {
        blur_u8_into(input, &self.kernel, &mut scratch.blur, &mut scratch.blurred);
        // The Sobel map of the smoothed image is thinned three rows at a time: it never
        // exists as whole planes (the thinned plane equals non_max_suppression of
        // edge_map_into's map; a test checks it).
        let w = input.width();
        let CannyScratch {
            blurred,
            gradient,
            ring,
            thinned,
            ..
        } = scratch;
        size_scratch(gradient, w);
        thin_sobel(blurred, self.options.norm, gradient, ring, thinned);
        let thresholds = self.options.thresholds.resolve(&scratch.thinned);
        hysteresis_with(&scratch.thinned, thresholds, &mut scratch.hysteresis, out);
        thresholds
    }
}

dispatch_avx2! {
    /// The thinned Sobel strength of `blurred` (`gradient` sized for its width), streamed.
    fn thin_sobel(
        blurred: &Plane<u8>,
        norm: Norm,
        gradient: &mut GradientScratch,
        ring: &mut NmsRing,
        thinned: &mut Plane<f32>,
    ) {
        let (w, h) = blurred.dims();
        stream_sectors(
            w,
            h,
            ring,
            |y, s, gx, gy| map_row3::<2>(blurred, y, norm, gradient, s, gx, gy),
            thinned,
        );
    }
}

/// Canny edges of `input` with `options` (allocating; see [`Canny`] for the reusable form).
///
/// ```
/// use wavegate::edges::canny::{canny, CannyOptions};
/// use wavegate::edges::hysteresis::{ThresholdChoice, Thresholds};
/// use wavegate::Plane;
/// // A bright square on black: its outline is found, the flat inside is not.
/// let img = Plane::from_fn(32, 32, |x, y| if (8..24).contains(&x) && (8..24).contains(&y) { 200u8 } else { 0 });
/// let options = CannyOptions {
///     thresholds: ThresholdChoice::Fixed(Thresholds { low: 100.0, high: 300.0 }),
///     ..CannyOptions::default()
/// };
/// let out = canny(&img, &options)?;
/// assert_eq!(out.edges.get(16, 16), 0);
/// assert!((6..10).any(|x| out.edges.get(x, 16) == 255));
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn canny(input: &Plane<u8>, options: &CannyOptions) -> Result<CannyOutput> {
    let detector = Canny::new(options)?;
    let mut scratch = CannyScratch::default();
    let mut edges = Plane::new(0, 0);
    let thresholds = detector.detect_into(input, &mut scratch, &mut edges);
    Ok(CannyOutput {
        edges,
        thinned: scratch.thinned,
        thresholds,
    })
}

/// The Canny pre-threshold response (Sobel map of the smoothed image), allocating.
pub fn canny_edge_map(input: &Plane<u8>, options: &CannyOptions) -> Result<EdgeMap> {
    let detector = Canny::new(options)?;
    let mut out = EdgeMap::new(0, 0);
    detector.edge_map_into(input, &mut CannyScratch::default(), &mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Plane<u8> {
        Plane::from_fn(24, 20, |x, y| {
            if (6..18).contains(&x) && (5..15).contains(&y) {
                180
            } else {
                20
            }
        })
    }

    #[test]
    fn outline_of_a_square_is_one_closed_thin_contour() {
        let options = CannyOptions {
            thresholds: ThresholdChoice::Fixed(Thresholds {
                low: 50.0,
                high: 150.0,
            }),
            ..CannyOptions::default()
        };
        let out = canny(&square(), &options).unwrap();
        // Every row crossing the square has edges on its left and right sides only.
        for y in 7..13 {
            let row = out.edges.row(y);
            let xs: Vec<usize> = (0..24).filter(|&x| row[x] == 255).collect();
            assert!(!xs.is_empty() && xs.len() <= 4, "row {y}: {xs:?}");
            assert!(
                xs.iter()
                    .all(|&x| (4..8).contains(&x) || (16..20).contains(&x))
            );
        }
        assert_eq!(out.edges.get(12, 10), 0);
    }

    #[test]
    fn streamed_thinning_equals_the_plane_pipeline() {
        use crate::edges::nms::non_max_suppression;
        let mut seed = 3u32;
        for (w, h) in [(53, 41), (3, 3), (2, 8), (8, 2), (1, 1)] {
            let img = Plane::from_fn(w, h, |x, y| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let blob = 120.0 + 90.0 * ((x as f32 * 0.37).sin() * (y as f32 * 0.29).cos());
                (blob + f32::from((seed >> 26) as u8)) as u8
            });
            for norm in [Norm::L1, Norm::L2] {
                let options = CannyOptions {
                    norm,
                    ..CannyOptions::default()
                };
                let out = canny(&img, &options).unwrap();
                let want = non_max_suppression(&canny_edge_map(&img, &options).unwrap());
                assert_eq!(out.thinned, want, "{w}x{h} {norm:?}");
            }
        }
    }

    #[test]
    fn bad_options_are_errors() {
        let bad_sigma = CannyOptions {
            sigma: -1.0,
            ..CannyOptions::default()
        };
        assert!(canny(&square(), &bad_sigma).is_err());
        let bad_thresholds = CannyOptions {
            thresholds: ThresholdChoice::Fixed(Thresholds {
                low: 9.0,
                high: 3.0,
            }),
            ..CannyOptions::default()
        };
        assert!(Canny::new(&bad_thresholds).is_err());
    }

    #[test]
    fn flat_and_tiny_images_give_no_edges() {
        for (w, h) in [(0, 0), (1, 1), (2, 7), (16, 16)] {
            let out = canny(&Plane::filled(w, h, 77u8), &CannyOptions::default()).unwrap();
            assert_eq!(out.edges.dims(), (w, h));
            assert!(out.edges.data().iter().all(|&v| v == 0));
        }
    }
}
