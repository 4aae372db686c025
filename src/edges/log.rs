//! Marr–Hildreth edges: zero-crossings of the Laplacian of Gaussian, each with a strength (the
//! slope of the Laplacian across it) so that they can be thresholded or swept.
//!
//! Stages: Gaussian smoothing in `f32` (radius `ceil(3σ)`, replicated borders,
//! [`crate::edges::gaussian`]), the 5-point Laplacian `L = up + down + left + right − 4·centre`
//! (replicated borders), then [`zero_crossings_into`]: between every pixel and its right and
//! lower neighbours where `L` changes sign (`L >= 0` on one side, `L < 0` on the other), the
//! crossing is given to whichever of the two has the smaller `|L|` (the one nearer the zero;
//! the first on a tie) with strength `|L(p) − L(q)|`; a pixel keeps the largest strength given
//! to it. The result is a one-pixel-thin contour map, so it needs no non-maximum suppression;
//! the binary map is its hysteresis (8-connected, thresholds automatic unless fixed).

use crate::edges::EdgeMap;
use crate::edges::gaussian::{BlurScratch, GaussianKernel, Reach, blur_f32_into};
use crate::edges::hysteresis::{HysteresisScratch, ThresholdChoice, Thresholds, hysteresis_with};
use crate::error::Result;
use crate::plane::Plane;

/// Settings of the Laplacian-of-Gaussian zero-crossing detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogOptions {
    /// Standard deviation of the Gaussian, in pixels (default 2.0).
    pub sigma: f32,
    /// Hysteresis thresholds on the crossing strength. Default: automatic per frame.
    pub thresholds: ThresholdChoice,
}

impl Default for LogOptions {
    fn default() -> Self {
        LogOptions {
            sigma: 2.0,
            thresholds: ThresholdChoice::default(),
        }
    }
}

/// A configured zero-crossing detector (the Gaussian kernel is built once).
#[derive(Clone, Debug)]
pub struct LogDetector {
    options: LogOptions,
    kernel: GaussianKernel,
}

/// Reusable per-frame buffers of [`LogDetector`]; after a run they hold its stages.
#[derive(Clone, Debug)]
pub struct LogScratch {
    blur: BlurScratch,
    smoothed: Plane<f32>,
    laplacian: Plane<f32>,
    crossing_rows: CrossingRows,
    map: EdgeMap,
    hysteresis: HysteresisScratch,
}

impl Default for LogScratch {
    fn default() -> Self {
        LogScratch {
            blur: BlurScratch::default(),
            smoothed: Plane::new(0, 0),
            laplacian: Plane::new(0, 0),
            crossing_rows: CrossingRows::default(),
            map: EdgeMap::new(0, 0),
            hysteresis: HysteresisScratch::default(),
        }
    }
}

impl LogScratch {
    /// The Gaussian-smoothed image of the last run.
    pub fn smoothed(&self) -> &Plane<f32> {
        &self.smoothed
    }

    /// The Laplacian of the smoothed image of the last run.
    pub fn laplacian(&self) -> &Plane<f32> {
        &self.laplacian
    }

    /// The edge map of the last [`LogDetector::detect_into`]: its strength is the crossing
    /// strength; its gradient is all zero (the binary map does not need it, so
    /// `detect_into` skips it; [`LogDetector::edge_map_into`] computes it).
    pub fn edge_map(&self) -> &EdgeMap {
        &self.map
    }
}

/// What [`log_edges`] gives.
#[derive(Clone, Debug, PartialEq)]
pub struct LogOutput {
    /// 0/255 edges.
    pub edges: Plane<u8>,
    /// Zero-crossing strength (0 off the crossings).
    pub crossings: Plane<f32>,
    /// The hysteresis thresholds used.
    pub thresholds: Thresholds,
}

impl LogDetector {
    /// Validates the options and builds the kernel.
    pub fn new(options: &LogOptions) -> Result<Self> {
        options.thresholds.validate()?;
        let kernel = GaussianKernel::new(options.sigma, Reach::ThreeSigma)?;
        Ok(LogDetector {
            options: *options,
            kernel,
        })
    }

    /// The options this detector was built with.
    pub fn options(&self) -> &LogOptions {
        &self.options
    }

    /// The pre-threshold response into `out`: `strength` is the zero-crossing strength, `gx`,
    /// `gy` the central-difference gradient of the smoothed image (normal to the contours).
    pub fn edge_map_into(&self, input: &Plane<u8>, scratch: &mut LogScratch, out: &mut EdgeMap) {
        self.crossings_into(input, scratch, &mut out.strength);
        central_gradient_into(&scratch.smoothed, out);
    }

    /// Smoothing, Laplacian and zero-crossing strength into `strength` (resized).
    fn crossings_into(
        &self,
        input: &Plane<u8>,
        scratch: &mut LogScratch,
        strength: &mut Plane<f32>,
    ) {
        blur_f32_into(
            input,
            &self.kernel,
            &mut scratch.blur,
            &mut scratch.smoothed,
        );
        laplacian_into(&scratch.smoothed, &mut scratch.laplacian);
        zero_crossings_with(&scratch.laplacian, &mut scratch.crossing_rows, strength);
    }

    /// The whole detector into `out` (0/255, resized); returns the thresholds used.
    pub fn detect_into(
        &self,
        input: &Plane<u8>,
        scratch: &mut LogScratch,
        out: &mut Plane<u8>,
    ) -> Thresholds {
        let mut map = std::mem::replace(&mut scratch.map, EdgeMap::new(0, 0));
        self.crossings_into(input, scratch, &mut map.strength);
        // Zero once when the size changes; detect_into never writes the gradient.
        let (w, h) = input.dims();
        crate::edges::fit(&mut map.gx, w, h, 0.0);
        crate::edges::fit(&mut map.gy, w, h, 0.0);
        let thresholds = self.options.thresholds.resolve(&map.strength);
        hysteresis_with(&map.strength, thresholds, &mut scratch.hysteresis, out);
        scratch.map = map;
        thresholds
    }
}

/// Zero-crossing edges of `input` (allocating; see [`LogDetector`] for the reusable form).
///
/// ```
/// use wavegate::edges::log::{log_edges, LogOptions};
/// use wavegate::Plane;
/// // A vertical step: the crossing lies on the step, nowhere else.
/// let img = Plane::from_fn(20, 8, |x, _| if x >= 10 { 200u8 } else { 40 });
/// let out = log_edges(&img, &LogOptions::default())?;
/// let row = out.crossings.row(4);
/// let strongest = (0..20).max_by(|&a, &b| row[a].total_cmp(&row[b])).unwrap();
/// assert!(strongest == 9 || strongest == 10);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn log_edges(input: &Plane<u8>, options: &LogOptions) -> Result<LogOutput> {
    let detector = LogDetector::new(options)?;
    let mut scratch = LogScratch::default();
    let mut edges = Plane::new(0, 0);
    let thresholds = detector.detect_into(input, &mut scratch, &mut edges);
    Ok(LogOutput {
        edges,
        crossings: scratch.map.strength,
        thresholds,
    })
}

/// The zero-crossing edge map (pre-threshold response), allocating.
pub fn log_edge_map(input: &Plane<u8>, options: &LogOptions) -> Result<EdgeMap> {
    let detector = LogDetector::new(options)?;
    let mut out = EdgeMap::new(0, 0);
    detector.edge_map_into(input, &mut LogScratch::default(), &mut out);
    Ok(out)
}

/// The 5-point Laplacian of `input` with replicated borders, into `out` (resized).
pub fn laplacian_into(input: &Plane<f32>, out: &mut Plane<f32>) {
    laplacian_rows(input, out);
}

dispatch_avx2! {
    fn laplacian_rows(input: &Plane<f32>, out: &mut Plane<f32>) {
    let (w, h) = input.dims();
    crate::edges::fit(out, w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    for y in 0..h {
        let up = input.row(y.saturating_sub(1));
        let cur = input.row(y);
        let down = input.row((y + 1).min(h - 1));
        let o = out.row_mut(y);
        for (((o, &u), &d), &c) in o.iter_mut().zip(up).zip(down).zip(cur) {
            *o = u + d - 4.0 * c;
        }
        // Horizontal neighbours, replicated at both ends.
        if w == 1 {
            o[0] += 2.0 * cur[0];
            continue;
        }
        o[0] += cur[0] + cur[1];
        o[w - 1] += cur[w - 2] + cur[w - 1];
        for ((o, &l), &r) in o[1..w - 1].iter_mut().zip(&cur[..w - 2]).zip(&cur[2..]) {
            *o += l + r;
        }
    }
}
}

/// Zero-crossing strength of `laplacian` into `out` (resized); see the module docs.
pub fn zero_crossings_into(laplacian: &Plane<f32>, out: &mut Plane<f32>) {
    zero_crossings_with(laplacian, &mut CrossingRows::default(), out);
}

/// Row buffers of [`zero_crossings_with`].
#[derive(Clone, Debug, Default)]
pub struct CrossingRows {
    /// What the pair (x, x + 1) gives to x, and to x + 1.
    to_left: Vec<f32>,
    to_right: Vec<f32>,
    /// What the pair (row y, row y + 1) gives to row y, and to row y + 1.
    to_upper: Vec<f32>,
    to_lower: Vec<f32>,
}

/// The crossing between `a` (first) and `b`: its strength as given to `a` and to `b` (0
/// when there is none or it goes to the other one). Branch-free, so that loops vectorise.
#[inline(always)]
fn crossing(a: f32, b: f32) -> (f32, f32) {
    // NaN on either side: no crossing (a NaN comparison is false, and so is `crosses`).
    let crosses = ((a >= 0.0) != (b >= 0.0)) & !a.is_nan() & !b.is_nan();
    let slope = if crosses { (a - b).abs() } else { 0.0 };
    let to_a = a.abs() <= b.abs();
    (
        if to_a { slope } else { 0.0 },
        if to_a { 0.0 } else { slope },
    )
}

/// [`zero_crossings_into`] with caller-kept row buffers. Row by row: the crossings of the
/// horizontal pairs of row `y` and of the vertical pairs between rows `y` and `y + 1` are
/// computed as whole rows (vectorised), then each pixel keeps the largest strength given to
/// it, which is the same maximum the pairwise definition gives, in any order.
pub fn zero_crossings_with(laplacian: &Plane<f32>, rows: &mut CrossingRows, out: &mut Plane<f32>) {
    crossings_rows(laplacian, rows, out);
}

dispatch_avx2! {
    fn crossings_rows(laplacian: &Plane<f32>, rows: &mut CrossingRows, out: &mut Plane<f32>) {
    let (w, h) = laplacian.dims();
    crate::edges::fit(out, w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    let CrossingRows {
        to_left,
        to_right,
        to_upper,
        to_lower,
    } = rows;
    to_left.resize(w, 0.0);
    to_right.resize(w, 0.0);
    to_upper.resize(w, 0.0);
    // to_lower holds, on entry to row y, what the pair (y - 1, y) gave to row y.
    to_lower.clear();
    to_lower.resize(w, 0.0);
    for y in 0..h {
        let cur = laplacian.row(y);
        for (((l, r), &a), &b) in to_left[..w - 1]
            .iter_mut()
            .zip(&mut to_right[1..])
            .zip(cur)
            .zip(&cur[1..])
        {
            (*l, *r) = crossing(a, b);
        }
        to_left[w - 1] = 0.0;
        to_right[0] = 0.0;
        let o = out.row_mut(y);
        // What the pair (y - 1, y) gave to row y, before to_lower is overwritten.
        o.copy_from_slice(to_lower);
        if y + 1 < h {
            let below = laplacian.row(y + 1);
            for (((u, d), &a), &b) in to_upper
                .iter_mut()
                .zip(to_lower.iter_mut())
                .zip(cur)
                .zip(below)
            {
                (*u, *d) = crossing(a, b);
            }
        } else {
            to_upper.fill(0.0);
        }
        for (((o, &l), &r), &u) in o
            .iter_mut()
            .zip(to_left.iter())
            .zip(to_right.iter())
            .zip(to_upper.iter())
        {
            *o = o.max(l).max(r).max(u);
        }
    }
}
}

/// `gx`, `gy` of `out` as half the central differences of `smoothed` (replicated borders).
fn central_gradient_into(smoothed: &Plane<f32>, out: &mut EdgeMap) {
    let (w, h) = smoothed.dims();
    crate::edges::fit(&mut out.gx, w, h, 0.0);
    crate::edges::fit(&mut out.gy, w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    for y in 0..h {
        let up = smoothed.row(y.saturating_sub(1));
        let down = smoothed.row((y + 1).min(h - 1));
        for ((o, &u), &d) in out.gy.row_mut(y).iter_mut().zip(up).zip(down) {
            *o = 0.5 * (d - u);
        }
        let cur = smoothed.row(y);
        let gx = out.gx.row_mut(y);
        for x in 0..w {
            gx[x] = 0.5 * (cur[(x + 1).min(w - 1)] - cur[x.saturating_sub(1)]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_goes_to_the_pixel_nearer_zero_with_the_slope() {
        let l = Plane::from_vec(4, 1, vec![3.0, 1.0, -4.0, -5.0]).unwrap();
        let mut z = Plane::new(0, 0);
        zero_crossings_into(&l, &mut z);
        assert_eq!(z.row(0), &[0.0, 5.0, 0.0, 0.0]);
        // Vertical pair, the lower one nearer zero.
        let l = Plane::from_vec(1, 3, vec![-6.0, 0.5, 2.0]).unwrap();
        zero_crossings_into(&l, &mut z);
        assert_eq!(z.data(), &[0.0, 6.5, 0.0]);
    }

    #[test]
    fn a_pixel_keeps_its_strongest_crossing() {
        #[rustfmt::skip]
        let l = Plane::from_vec(2, 2, vec![
            -0.5, 2.0,
            9.0, 1.0,
        ]).unwrap();
        let mut z = Plane::new(0, 0);
        zero_crossings_into(&l, &mut z);
        // (0,0) is nearer zero than both its right (2.0) and lower (9.0) neighbours.
        assert_eq!(z.data(), &[9.5, 0.0, 0.0, 0.0]);
    }

    /// Slow obvious reference: per pixel, look at its four neighbours.
    fn zero_crossings_reference(l: &Plane<f32>) -> Plane<f32> {
        let (w, h) = l.dims();
        Plane::from_fn(w, h, |x, y| {
            let a = l.get(x, y);
            let mut best = 0.0f32;
            let neighbours = [
                (x.wrapping_sub(1), y, false),
                (x + 1, y, true),
                (x, y.wrapping_sub(1), false),
                (x, y + 1, true),
            ];
            for (qx, qy, p_first) in neighbours {
                if qx >= w || qy >= h {
                    continue;
                }
                let b = l.get(qx, qy);
                let crosses = (a >= 0.0) != (b >= 0.0);
                let mine = a.abs() < b.abs() || (a.abs() == b.abs() && p_first);
                if crosses && mine {
                    best = best.max((a - b).abs());
                }
            }
            best
        })
    }

    #[test]
    fn zero_crossings_match_reference_on_random_planes() {
        let mut state = 99u32;
        let mut z = Plane::new(0, 0);
        for (w, h) in [(1, 1), (1, 6), (7, 1), (13, 11), (32, 9)] {
            let l = Plane::from_fn(w, h, |_, _| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                // Few levels, so that ties and exact zeros occur.
                f32::from((state >> 28) as u8) - 7.0
            });
            zero_crossings_into(&l, &mut z);
            assert_eq!(z, zero_crossings_reference(&l), "{w}x{h}");
        }
    }

    #[test]
    fn flat_laplacian_has_no_crossings() {
        let mut z = Plane::new(0, 0);
        zero_crossings_into(&Plane::filled(5, 4, 0.0), &mut z);
        assert!(z.data().iter().all(|&v| v == 0.0));
    }

    #[test]
    fn laplacian_matches_direct_formula() {
        let img = Plane::from_fn(5, 4, |x, y| ((x * 7 + y * 3) % 5) as f32 * 1.5);
        let mut l = Plane::new(0, 0);
        laplacian_into(&img, &mut l);
        let at = |x: isize, y: isize| img.get(x.clamp(0, 4) as usize, y.clamp(0, 3) as usize);
        for y in 0..4isize {
            for x in 0..5isize {
                let expect =
                    at(x - 1, y) + at(x + 1, y) + at(x, y - 1) + at(x, y + 1) - 4.0 * at(x, y);
                assert!((l.get(x as usize, y as usize) - expect).abs() < 1e-5);
            }
        }
        let mut one = Plane::new(0, 0);
        laplacian_into(&Plane::filled(1, 1, 3.0), &mut one);
        assert_eq!(one.data(), &[0.0]);
    }

    #[test]
    fn a_bright_disc_gives_a_closed_ring() {
        let img = Plane::from_fn(40, 40, |x, y| {
            let (dx, dy) = (x as f32 - 19.5, y as f32 - 19.5);
            if dx * dx + dy * dy < 100.0 { 220u8 } else { 30 }
        });
        let out = log_edges(&img, &LogOptions::default()).unwrap();
        // Along the middle row, edges near x = 10 and x = 29, none in the middle.
        let row = out.edges.row(20);
        assert!((8..12).any(|x| row[x] == 255), "{row:?}");
        assert!((28..32).any(|x| row[x] == 255), "{row:?}");
        assert!((14..26).all(|x| row[x] == 0));
        // The ring is thin: at most two edge pixels per side on the middle row.
        assert!(row.iter().filter(|&&v| v == 255).count() <= 4);
    }
}
