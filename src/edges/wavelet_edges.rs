//! The wavelet edge detector: grey-level edge strength and gradient at full resolution from
//! the detail coefficients of several levels of the undecimated wavelet transform, combined
//! across scales by their geometric mean (a normalised multiscale product).
//!
//! # What it computes
//! For levels `j = first_level ..= first_level + levels - 1` of the undecimated ("à trous")
//! transform of the selected wavelet, the vertical detail `cV_j` (high-pass along x,
//! low-pass along y) is the horizontal gradient and the horizontal detail `cH_j` (high-pass
//! along y, low-pass along x) the vertical one, both at every pixel. The filters are
//! normalised so that a step edge of contrast `S` gives `|(cV_j, cH_j)| = S` at every level
//! (see the wavelet module's à trous filters), so that scales are comparable. Then
//!
//! * `strength = (Π_j |(cV_j, cH_j)|)^(1 / levels)`: the geometric mean of the per-level
//!   magnitudes, in grey levels;
//! * `(gx, gy) = mean_j (cV_j, cH_j)`: the gradient whose direction thinning follows.
//!
//! # Why
//! A true edge persists across scales while noise and fine texture decay quickly as the
//! scale grows (Mallat's "modulus maxima" observation, used by multiscale-product edge
//! detectors): the product is large only where every level responds, so it suppresses
//! noise much better than any single level, while the finest level keeps the localisation.
//! The geometric mean is a monotone function of the product (same ranking, same
//! thresholds-sweep results) that stays in grey levels: a clean step of contrast `S` gives
//! strength `S` whatever the number of levels. The undecimated transform is used rather
//! than the decimated one because decimation makes the response depend on where an edge
//! falls (a decimated Haar level misses half of all step edges); every level here runs at
//! full resolution, so no up-sampling is needed either.
//!
//! The diagonal detail is not used: it responds to corners and checkerboards, not to the
//! edge gradient, and adds noise. Boundaries are mirrored (PyWavelets' `'symmetric'`).
//!
//! # How it is fast
//! For Haar (the default) every level's details are box differences, read in six lookups
//! from one integral image of the mirror-padded input (see the wavelet module's box-sum
//! Haar), fused row by row with the scale combination: one pass over the input, one
//! over the output. (At the outermost `2^(levels)` pixels this mirrors the image rather
//! than each level's approximation; elsewhere it equals the separable engine.) The other
//! wavelets run the separable à trous engine, one plane pass per level.
//! With the Haar wavelet at level 1 the filters are 2×2 differences centred half a pixel
//! right of and below each pixel; deeper levels are centred on that same point.

use crate::edges::EdgeMap;
use crate::edges::haar_fine::{FineLevels, FineRows, PaddedImage, fine_plane, fine_row};
use crate::edges::hysteresis::{Thresholds, auto_thresholds, hysteresis_into};
use crate::edges::nms::{NmsRing, non_max_suppression_into, stream_sectors};
use crate::error::{Error, Result};
use crate::plane::Plane;
use crate::wavelet::Wavelet;
use crate::wavelet::edge_support::{IntegralImage, correlate_column, correlate_row, edge_filters};

/// The deepest level the detector goes to (a hole of 128 pixels).
pub const MAX_EDGE_LEVEL: usize = 8;

/// Settings of the wavelet edge detector.
#[derive(Clone, Debug, PartialEq)]
pub struct WaveletEdgeOptions {
    /// Which wavelet's detail coefficients measure the edges.
    pub wavelet: Wavelet,
    /// How many decomposition levels are combined (1 to 6).
    pub levels: usize,
    /// The finest level used (1 = the finest the image has). Levels below it are still
    /// computed, only for their approximation (they smooth the image first).
    pub first_level: usize,
}

impl Default for WaveletEdgeOptions {
    /// Haar, two levels from level 1: fine scales, for small images such as face crops (a
    /// one-pixel feature stays visible). For object boundaries in photographs use
    /// [`WaveletEdgeOptions::boundaries`].
    fn default() -> Self {
        WaveletEdgeOptions {
            wavelet: Wavelet::Haar,
            levels: 2,
            first_level: 1,
        }
    }
}

impl WaveletEdgeOptions {
    /// Haar, three levels from level 2 (boxes of 4, 8 and 16 pixels): the best of the
    /// settings measured on BSDS500 val (481×321 photographs, 33 thresholds): ODS F 0.579,
    /// OIS 0.620, AP 0.511, against 0.523 for the default (levels 1-2), 0.547 for levels 1-3,
    /// 0.564 for 1-4 and 2-3, 0.577 for 2-5, 0.517 for CDF 9/7 levels 1-3, and 0.572 for our
    /// Canny on the same run.
    pub fn boundaries() -> Self {
        WaveletEdgeOptions {
            wavelet: Wavelet::Haar,
            levels: 3,
            first_level: 2,
        }
    }

    /// Checks the level settings.
    pub fn validate(&self) -> Result<()> {
        if self.levels == 0 || self.levels > 6 {
            return Err(Error::Parameter {
                name: "levels",
                value: self.levels.to_string(),
                expected: "a number of levels from 1 to 6",
            });
        }
        if self.first_level == 0 || self.first_level + self.levels - 1 > MAX_EDGE_LEVEL {
            return Err(Error::Parameter {
                name: "first_level",
                value: self.first_level.to_string(),
                expected: "at least 1, with first_level + levels - 1 at most 8",
            });
        }
        Ok(())
    }
}

/// Buffers the detector reuses from frame to frame.
#[derive(Clone, Debug)]
pub struct WaveletEdgeWorkspace {
    approx: Plane<f32>,
    low_x: Plane<f32>,
    high_x: Plane<f32>,
    product: Plane<f32>,
    row_gx: Vec<f32>,
    row_gy: Vec<f32>,
    row_p: Vec<f32>,
    integral: IntegralImage,
    padded: PaddedImage,
    fine_rows: FineRows,
}

impl Default for WaveletEdgeWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl WaveletEdgeWorkspace {
    /// An empty workspace (buffers grow on first use).
    pub fn new() -> Self {
        WaveletEdgeWorkspace {
            approx: Plane::new(0, 0),
            low_x: Plane::new(0, 0),
            high_x: Plane::new(0, 0),
            product: Plane::new(0, 0),
            row_gx: Vec::new(),
            row_gy: Vec::new(),
            row_p: Vec::new(),
            integral: IntegralImage::default(),
            padded: PaddedImage::default(),
            fine_rows: FineRows::default(),
        }
    }
}

fn fit(p: &mut Plane<f32>, w: usize, h: usize) {
    if p.dims() != (w, h) {
        p.reshape(w, h, 0.0);
    }
}

/// Squared magnitudes are divided by this before multiplying levels (keeps products of up
/// to six levels far from f32 overflow and underflow).
const E_SCALE: f32 = 1.0 / 256.0;
/// Normalised squared magnitudes below this count as zero (no denormals in the product).
const E_FLOOR: f32 = 1e-6;

/// Grey-level edge strength and gradient at full resolution (see the module docs).
///
/// ```
/// use wavegate::Plane;
/// use wavegate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_edges};
/// let img = Plane::from_fn(32, 16, |x, _| if x >= 16 { 200u8 } else { 50 });
/// let map = wavelet_edges(&img, &WaveletEdgeOptions::default())?;
/// assert!((map.strength.get(15, 8) - 150.0).abs() < 1e-3);
/// assert!(map.gx.get(15, 8) > 0.0 && map.strength.get(4, 8) == 0.0);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn wavelet_edges(input: &Plane<u8>, options: &WaveletEdgeOptions) -> Result<EdgeMap> {
    let mut map = EdgeMap::new(input.width(), input.height());
    let mut ws = WaveletEdgeWorkspace::new();
    wavelet_edges_into(input, options, &mut ws, &mut map)?;
    Ok(map)
}

/// [`wavelet_edges`] into caller-kept buffers (`out` is reshaped to the input's size).
pub fn wavelet_edges_into(
    input: &Plane<u8>,
    options: &WaveletEdgeOptions,
    ws: &mut WaveletEdgeWorkspace,
    out: &mut EdgeMap,
) -> Result<()> {
    options.validate()?;
    let (w, h) = input.dims();
    for p in [&mut out.strength, &mut out.gx, &mut out.gy] {
        fit(p, w, h);
    }
    if w == 0 || h == 0 {
        return Ok(());
    }
    ws.row_gx.resize(w, 0.0);
    ws.row_gy.resize(w, 0.0);
    if options.wavelet == Wavelet::Haar {
        haar_fast(input, options, ws, out);
    } else {
        separable(input, options, ws, out);
    }
    Ok(())
}

dispatch_avx2! {
/// Squared magnitudes of one level into the running sums (`first`: assign instead).
#[inline]
fn accumulate(first: bool, gx: &[f32], gy: &[f32], ox: &mut [f32], oy: &mut [f32], p: &mut [f32]) {
    let n = gx.len();
    let (gy, ox, oy, p) = (&gy[..n], &mut ox[..n], &mut oy[..n], &mut p[..n]);
    if first {
        for i in 0..n {
            ox[i] = gx[i];
            oy[i] = gy[i];
            let e = (gx[i] * gx[i] + gy[i] * gy[i]) * E_SCALE;
            p[i] = if e < E_FLOOR { 0.0 } else { e };
        }
    } else {
        for i in 0..n {
            ox[i] += gx[i];
            oy[i] += gy[i];
            let e = (gx[i] * gx[i] + gy[i] * gy[i]) * E_SCALE;
            p[i] *= if e < E_FLOOR { 0.0 } else { e };
        }
    }
}
}

/// Cube root for non-negative `x` (bit-trick start, three Newton steps; vectorises).
#[inline(always)]
fn cbrt_fast(x: f32) -> f32 {
    if x <= 0.0 {
        return 0.0;
    }
    let mut y = f32::from_bits(x.to_bits() / 3 + 0x2a51_37a0);
    for _ in 0..3 {
        y = (2.0 * y + x / (y * y)) * (1.0 / 3.0);
    }
    y
}

dispatch_avx2! {
/// Strength = geometric mean of the level magnitudes; gradient = mean over levels.
#[inline]
fn finish(levels: usize, p: &[f32], strength: &mut [f32], gx: &mut [f32], gy: &mut [f32]) {
    let unscale = E_SCALE.recip().sqrt();
    // p is a product of `levels` squared magnitudes: strength = p^(1 / (2 levels)).
    #[inline(always)]
    fn apply(strength: &mut [f32], p: &[f32], unscale: f32, root: impl Fn(f32) -> f32) {
        for (s, p) in strength.iter_mut().zip(p) {
            *s = unscale * root(*p);
        }
    }
    match levels {
        1 => apply(strength, p, unscale, |p| p.sqrt()),
        2 => apply(strength, p, unscale, |p| p.sqrt().sqrt()),
        3 => apply(strength, p, unscale, |p| cbrt_fast(p).sqrt()),
        4 => apply(strength, p, unscale, |p| p.sqrt().sqrt().sqrt()),
        6 => apply(strength, p, unscale, |p| cbrt_fast(p).sqrt().sqrt()),
        n => apply(strength, p, unscale, |p| p.powf(0.5 / n as f32)),
    }
    if levels > 1 {
        let inv = 1.0 / levels as f32;
        for g in gx.iter_mut() {
            *g *= inv;
        }
        for g in gy.iter_mut() {
            *g *= inv;
        }
    }
}
}

/// Haar: levels 1 and 2 from a 4×4 window of the padded image
/// ([`crate::edges::haar_fine`]), deeper ones from the integral image.
fn haar_fast(
    input: &Plane<u8>,
    options: &WaveletEdgeOptions,
    ws: &mut WaveletEdgeWorkspace,
    out: &mut EdgeMap,
) {
    let last = options.first_level + options.levels - 1;
    if let Some(levels) = FineLevels::of(options.first_level, last) {
        ws.padded.build(input);
        fine_plane(
            &ws.padded,
            levels,
            &mut ws.fine_rows,
            &mut out.strength,
            &mut out.gx,
            &mut out.gy,
        );
        return;
    }
    haar_integral(input, options, ws, out);
}

/// Haar: every level from one integral image, row by row, everything fused.
fn haar_integral(
    input: &Plane<u8>,
    options: &WaveletEdgeOptions,
    ws: &mut WaveletEdgeWorkspace,
    out: &mut EdgeMap,
) {
    let (w, h) = input.dims();
    let last = options.first_level + options.levels - 1;
    ws.integral.build(input, 1 << (last - 1));
    let mut product = std::mem::take(&mut ws.row_p);
    product.resize(w, 0.0);
    for y in 0..h {
        let (ox, oy) = (out.gx.row_mut(y), out.gy.row_mut(y));
        for level in options.first_level..=last {
            ws.integral
                .details_row(level, y, &mut ws.row_gx, &mut ws.row_gy);
            accumulate(
                level == options.first_level,
                &ws.row_gx,
                &ws.row_gy,
                ox,
                oy,
                &mut product,
            );
        }
        finish(
            options.levels,
            &product,
            out.strength.row_mut(y),
            out.gx.row_mut(y),
            out.gy.row_mut(y),
        );
    }
    ws.row_p = product;
}

/// Any wavelet: the separable à trous engine, one plane pass per level.
fn separable(
    input: &Plane<u8>,
    options: &WaveletEdgeOptions,
    ws: &mut WaveletEdgeWorkspace,
    out: &mut EdgeMap,
) {
    let (w, h) = input.dims();
    fit(&mut ws.approx, w, h);
    fit(&mut ws.low_x, w, h);
    fit(&mut ws.high_x, w, h);
    fit(&mut ws.product, w, h);
    for (a, s) in ws.approx.data_mut().iter_mut().zip(input.data()) {
        *a = f32::from(*s);
    }
    let last = options.first_level + options.levels - 1;
    for level in 1..=last {
        let f = edge_filters(options.wavelet, level);
        let used = level >= options.first_level;
        for y in 0..h {
            correlate_row(ws.approx.row(y), ws.low_x.row_mut(y), f.lo.as_slice());
            if used {
                correlate_row(ws.approx.row(y), ws.high_x.row_mut(y), f.hi.as_slice());
            }
        }
        for y in 0..h {
            if used {
                correlate_column(&ws.high_x, y, &mut ws.row_gx, f.lo.as_slice());
                correlate_column(&ws.low_x, y, &mut ws.row_gy, f.hi.as_slice());
                accumulate(
                    level == options.first_level,
                    &ws.row_gx,
                    &ws.row_gy,
                    out.gx.row_mut(y),
                    out.gy.row_mut(y),
                    ws.product.row_mut(y),
                );
            }
            if level < last {
                // The row pass is done, so the approximation can be overwritten in place.
                correlate_column(&ws.low_x, y, ws.approx.row_mut(y), f.lo.as_slice());
            }
        }
    }
    for y in 0..h {
        finish(
            options.levels,
            ws.product.row(y),
            out.strength.row_mut(y),
            out.gx.row_mut(y),
            out.gy.row_mut(y),
        );
    }
}

/// Buffers [`wavelet_binary_into`] reuses from frame to frame.
#[derive(Clone, Debug)]
pub struct WaveletBinaryWorkspace {
    edges: WaveletEdgeWorkspace,
    map: EdgeMap,
    ring: NmsRing,
    thinned: Plane<f32>,
}

impl Default for WaveletBinaryWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl WaveletBinaryWorkspace {
    /// An empty workspace (buffers grow on first use).
    pub fn new() -> Self {
        WaveletBinaryWorkspace {
            edges: WaveletEdgeWorkspace::new(),
            map: EdgeMap::new(0, 0),
            ring: NmsRing::default(),
            thinned: Plane::new(0, 0),
        }
    }
}

/// The binary (0/255) wavelet edge map: [`wavelet_edges`], thinned by non-maximum
/// suppression along the gradient ([`crate::edges::nms`]), then hysteresis
/// ([`crate::edges::hysteresis`]) with `thresholds`, or with thresholds chosen from the
/// histogram of the thinned strength ([`crate::edges::hysteresis::auto_thresholds`]) when
/// `None`.
///
/// ```
/// use wavegate::Plane;
/// use wavegate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_binary};
/// let img = Plane::from_fn(32, 16, |x, _| if x >= 16 { 200u8 } else { 50 });
/// let edges = wavelet_binary(&img, &WaveletEdgeOptions::default(), None)?;
/// assert_eq!(edges.get(15, 8), 255);
/// assert_eq!(edges.get(4, 8), 0);
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn wavelet_binary(
    input: &Plane<u8>,
    options: &WaveletEdgeOptions,
    thresholds: Option<Thresholds>,
) -> Result<Plane<u8>> {
    let mut ws = WaveletBinaryWorkspace::new();
    let mut out = Plane::new(0, 0);
    wavelet_binary_into(input, options, thresholds, &mut ws, &mut out)?;
    Ok(out)
}

/// [`wavelet_binary`] into caller-kept buffers; returns the thresholds used.
pub fn wavelet_binary_into(
    input: &Plane<u8>,
    options: &WaveletEdgeOptions,
    thresholds: Option<Thresholds>,
    ws: &mut WaveletBinaryWorkspace,
    out: &mut Plane<u8>,
) -> Result<Thresholds> {
    if let Some(t) = thresholds
        && !(t.low.is_finite() && t.high.is_finite() && t.low >= 0.0 && t.high >= 0.0)
    {
        return Err(Error::Parameter {
            name: "thresholds",
            value: format!("low {} high {}", t.low, t.high),
            expected: "finite, non-negative strengths",
        });
    }
    options.validate()?;
    let last = options.first_level + options.levels - 1;
    match FineLevels::of(options.first_level, last) {
        Some(levels) if options.wavelet == Wavelet::Haar => {
            // The fine Haar levels stream into the thinning three rows at a time: the map
            // never exists as whole planes (same result; a test checks it).
            let (w, h) = input.dims();
            let WaveletEdgeWorkspace {
                padded, fine_rows, ..
            } = &mut ws.edges;
            padded.build(input);
            let padded = &*padded;
            stream_sectors(
                w,
                h,
                &mut ws.ring,
                |y, s, gx, gy| fine_row(padded, levels, y, fine_rows, s, gx, gy),
                &mut ws.thinned,
            );
        }
        _ => {
            wavelet_edges_into(input, options, &mut ws.edges, &mut ws.map)?;
            non_max_suppression_into(&ws.map, &mut ws.thinned);
        }
    }
    let t = thresholds.unwrap_or_else(|| auto_thresholds(&ws.thinned));
    hysteresis_into(&ws.thinned, t, out);
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(w: usize, h: usize, at: usize) -> Plane<u8> {
        Plane::from_fn(w, h, |x, _| if x >= at { 200u8 } else { 10 })
    }

    /// Slow, obvious version of one undecimated Haar level: 2×2 block differences.
    fn haar_level1_reference(img: &Plane<u8>) -> (Plane<f32>, Plane<f32>) {
        let (w, h) = img.dims();
        let at = |x: usize, y: usize| f32::from(img.get(x.min(w - 1), y.min(h - 1)));
        let gx = Plane::from_fn(w, h, |x, y| {
            0.5 * (at(x + 1, y) + at(x + 1, y + 1) - at(x, y) - at(x, y + 1))
        });
        let gy = Plane::from_fn(w, h, |x, y| {
            0.5 * (at(x, y + 1) + at(x + 1, y + 1) - at(x, y) - at(x + 1, y))
        });
        (gx, gy)
    }

    #[test]
    fn one_haar_level_equals_block_differences() {
        let img = Plane::from_fn(13, 9, |x, y| ((x * 37 + y * 91 + x * y * 7) % 256) as u8);
        let opts = WaveletEdgeOptions {
            levels: 1,
            first_level: 1,
            ..Default::default()
        };
        let map = wavelet_edges(&img, &opts).unwrap();
        let (gx, gy) = haar_level1_reference(&img);
        for i in 0..img.data().len() {
            let (a, b) = (map.gx.data()[i], gx.data()[i]);
            let (c, d) = (map.gy.data()[i], gy.data()[i]);
            assert!((a - b).abs() < 1e-3 && (c - d).abs() < 1e-3, "pixel {i}");
            let s = map.strength.data()[i];
            let want = b.hypot(d);
            assert!(want < 1e-3 * 16.0 || (s - want).abs() < 1e-3 * want.max(1.0));
        }
    }

    #[test]
    fn step_edge_strength_is_its_contrast_for_every_wavelet() {
        for wavelet in Wavelet::ALL {
            for levels in 1..4 {
                let opts = WaveletEdgeOptions {
                    wavelet,
                    levels,
                    first_level: 1,
                };
                let map = wavelet_edges(&step(64, 12, 32), &opts).unwrap();
                let row: Vec<f32> = map.strength.row(6).to_vec();
                let peak = row.iter().copied().fold(0.0, f32::max);
                let argmax = row.iter().position(|&v| v == peak).unwrap();
                // db2 is asymmetric (its levels peak a fraction of a pixel apart) and the CDF
                // low-passes have negative taps (the approximation overshoots a little).
                let tol = match wavelet {
                    Wavelet::Lazy | Wavelet::Haar => 0.5,
                    _ => 20.0,
                };
                assert!(
                    (peak - 190.0).abs() < tol,
                    "{wavelet} L{levels}: peak {peak}"
                );
                assert!(
                    (30..=32).contains(&argmax),
                    "{wavelet} L{levels}: at {argmax}"
                );
                assert!(map.gx.get(argmax, 6) > 0.0 && map.gy.get(argmax, 6).abs() < 1e-3);
                assert_eq!(map.strength.get(2, 6), 0.0, "{wavelet} flat region");
            }
        }
    }

    #[test]
    fn more_levels_suppress_noise_relative_to_edges() {
        // A step plus deterministic pseudo-random noise: the ratio of edge strength to
        // the mean strength in the flat part must grow with the number of levels.
        let mut seed = 12345u32;
        let img = Plane::from_fn(96, 64, |x, _| {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let noise = (seed >> 24) as i32 % 31 - 15;
            ((if x >= 48 { 170 } else { 80 }) + noise).clamp(0, 255) as u8
        });
        let ratio = |levels| {
            let opts = WaveletEdgeOptions {
                levels,
                ..Default::default()
            };
            let m = wavelet_edges(&img, &opts).unwrap();
            let edge: f32 = (8..56).map(|y| m.strength.get(47, y)).sum::<f32>() / 48.0;
            let flat: f32 = (8..56)
                .flat_map(|y| (8..30).map(move |x| (x, y)))
                .map(|(x, y)| m.strength.get(x, y))
                .sum::<f32>()
                / (48.0 * 22.0);
            edge / flat
        };
        let (r1, r2, r3) = (ratio(1), ratio(2), ratio(3));
        assert!(r2 > 1.3 * r1 && r3 > r2, "ratios {r1} {r2} {r3}");
    }

    #[test]
    fn haar_box_sums_equal_the_separable_engine() {
        let img = Plane::from_fn(37, 23, |x, y| ((x * 37 + y * 91 + x * y * 7) % 256) as u8);
        for (levels, first_level) in [(1, 1), (2, 1), (3, 1), (2, 2), (1, 3)] {
            let opts = WaveletEdgeOptions {
                wavelet: Wavelet::Haar,
                levels,
                first_level,
            };
            let mut ws = WaveletEdgeWorkspace::new();
            let fast = wavelet_edges(&img, &opts).unwrap();
            let mut slow = EdgeMap::new(37, 23);
            ws.row_gx.resize(37, 0.0);
            ws.row_gy.resize(37, 0.0);
            separable(&img, &opts, &mut ws, &mut slow);
            for (name, a, b) in [
                ("strength", &fast.strength, &slow.strength),
                ("gx", &fast.gx, &slow.gx),
                ("gy", &fast.gy, &slow.gy),
            ] {
                // Away from the borders: the box sums mirror the image, the separable engine
                // mirrors each level's approximation, so the outermost pixels differ.
                let m = 1usize << (first_level + levels - 1);
                for y in m..23 - m {
                    for x in m..37 - m {
                        let (p, q) = (a.get(x, y), b.get(x, y));
                        assert!(
                            (p - q).abs() < 1e-3,
                            "{name} L{levels}/{first_level} ({x},{y})"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn fine_levels_equal_the_integral_image_bit_for_bit() {
        // Odd sizes and tiny ones (the mirror reaches across the whole image), levels 1, 2
        // and 1-2, on pseudo-random pixels with every extreme value.
        let mut seed = 99u32;
        for (w, h) in [(37, 23), (64, 48), (1, 1), (2, 3), (5, 1), (17, 2)] {
            let img = Plane::from_fn(w, h, |_, _| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                match seed >> 28 {
                    0 => 0,
                    1 => 255,
                    _ => (seed >> 20) as u8,
                }
            });
            for (levels, first_level) in [(1, 1), (2, 1), (1, 2)] {
                let opts = WaveletEdgeOptions {
                    wavelet: Wavelet::Haar,
                    levels,
                    first_level,
                };
                let fast = wavelet_edges(&img, &opts).unwrap();
                let mut slow = EdgeMap::new(w, h);
                let mut ws = WaveletEdgeWorkspace::new();
                ws.row_gx.resize(w, 0.0);
                ws.row_gy.resize(w, 0.0);
                haar_integral(&img, &opts, &mut ws, &mut slow);
                assert_eq!(fast, slow, "{w}x{h} L{levels}/{first_level}");
            }
        }
    }

    #[test]
    fn into_reuses_buffers_and_matches() {
        let img = Plane::from_fn(20, 15, |x, y| ((x * y * 3 + x) % 256) as u8);
        let opts = WaveletEdgeOptions::default();
        let mut ws = WaveletEdgeWorkspace::new();
        let mut map = EdgeMap::new(3, 3);
        wavelet_edges_into(&img, &opts, &mut ws, &mut map).unwrap();
        assert_eq!(map, wavelet_edges(&img, &opts).unwrap());
        wavelet_edges_into(&img, &opts, &mut ws, &mut map).unwrap();
        assert_eq!(map, wavelet_edges(&img, &opts).unwrap());
    }

    #[test]
    fn binary_map_is_thin_and_matches_the_pipeline() {
        use crate::edges::hysteresis::hysteresis;
        use crate::edges::nms::non_max_suppression;
        let img = Plane::from_fn(40, 30, |x, y| {
            if (x as i32 - 20).pow(2) + (y as i32 - 15).pow(2) < 100 {
                220u8
            } else {
                30
            }
        });
        let opts = WaveletEdgeOptions::default();
        let edges = wavelet_binary(&img, &opts, None).unwrap();
        let thin = non_max_suppression(&wavelet_edges(&img, &opts).unwrap());
        let want = hysteresis(&thin, auto_thresholds(&thin));
        assert_eq!(edges, want);
        let on = edges.data().iter().filter(|&&v| v == 255).count();
        // A circle of radius 10 has a perimeter of about 63 pixels; thin edges, not blobs.
        assert!((40..=110).contains(&on), "{on} edge pixels");
        assert!(edges.data().iter().all(|&v| v == 0 || v == 255));
        let fixed = Thresholds {
            low: 1e9,
            high: 1e9,
        };
        let none = wavelet_binary(&img, &opts, Some(fixed)).unwrap();
        assert!(none.data().iter().all(|&v| v == 0));
        let bad = Thresholds {
            low: f32::NAN,
            high: 1.0,
        };
        assert!(wavelet_binary(&img, &opts, Some(bad)).is_err());
    }

    #[test]
    fn streamed_binary_map_equals_the_plane_pipeline() {
        use crate::edges::hysteresis::hysteresis;
        use crate::edges::nms::non_max_suppression;
        let mut seed = 7u32;
        for (w, h) in [(61, 47), (3, 3), (2, 9), (9, 2), (1, 1), (40, 4)] {
            // Smooth blobs plus noise: ridges in every direction, ties on flat parts.
            let img = Plane::from_fn(w, h, |x, y| {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                let blob = 120.0 + 90.0 * ((x as f32 * 0.31).sin() * (y as f32 * 0.23).cos());
                (blob + f32::from((seed >> 27) as u8)) as u8
            });
            for (levels, first_level) in [(2, 1), (1, 1), (1, 2), (3, 2)] {
                let opts = WaveletEdgeOptions {
                    wavelet: Wavelet::Haar,
                    levels,
                    first_level,
                };
                let mut ws = WaveletBinaryWorkspace::new();
                let mut edges = Plane::new(0, 0);
                let t = wavelet_binary_into(&img, &opts, None, &mut ws, &mut edges).unwrap();
                let thin = non_max_suppression(&wavelet_edges(&img, &opts).unwrap());
                assert_eq!(ws.thinned, thin, "{w}x{h} L{levels}/{first_level}");
                assert_eq!(t, auto_thresholds(&thin));
                assert_eq!(
                    edges,
                    hysteresis(&thin, t),
                    "{w}x{h} L{levels}/{first_level}"
                );
            }
        }
    }

    #[test]
    fn fast_cube_root_is_accurate() {
        for i in 0..2000 {
            let x = (i as f32 * 0.37).powi(3) * 1e-3;
            let want = x.cbrt();
            assert!((cbrt_fast(x) - want).abs() <= 1e-5 * want.max(1e-3), "{x}");
        }
        assert_eq!(cbrt_fast(0.0), 0.0);
    }

    #[test]
    fn odd_tiny_and_invalid_inputs() {
        for (w, h) in [(1, 1), (1, 7), (5, 1), (3, 2)] {
            let img = Plane::from_fn(w, h, |x, y| (x * 40 + y * 70) as u8);
            let map = wavelet_edges(&img, &WaveletEdgeOptions::default()).unwrap();
            assert_eq!(map.strength.dims(), (w, h));
            assert!(map.strength.data().iter().all(|v| v.is_finite()));
        }
        let empty = Plane::<u8>::new(0, 4);
        assert_eq!(
            wavelet_edges(&empty, &Default::default())
                .unwrap()
                .strength
                .dims(),
            (0, 4)
        );
        for (levels, first_level) in [(0, 1), (7, 1), (2, 0), (3, 7)] {
            let opts = WaveletEdgeOptions {
                levels,
                first_level,
                ..Default::default()
            };
            assert!(wavelet_edges(&step(8, 8, 4), &opts).is_err());
        }
    }
}
