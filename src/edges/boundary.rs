//! The colour boundary detector: undecimated Haar wavelet gradients of the CIELAB channels at
//! levels 1 to 4, combined by a logistic model fitted on the BSDS500 training split, into the
//! probability that a pixel lies on an object boundary (as Pb combines its brightness, colour
//! and texture gradients), with the orientation of the combined gradient for thinning.
//!
//! # What it computes
//! The image goes to 8-bit CIELAB ([`crate::edges::colour`]). For each channel `c` (L*, a*,
//! b*) and level `j = 1..=4` of the undecimated Haar transform (boxes of 2, 4, 8 and 16
//! pixels, the wavelet detector's filters, normalised so that a step of contrast `S` gives
//! magnitude `S` at every level), the detail pair `g_cj = (cV_j, cH_j)` gives the feature
//! `m_cj = |g_cj|`. Two more features measure a texture gradient: the texture energy
//! `E = min(255, TEXTURE_GAIN × m_L1)` (a byte plane: fine lightness detail, saturating) gets
//! the same Haar gradient at [`TEXTURE_LEVELS`] 3 and 4, whose magnitudes are features 12 and
//! 13 (a boundary between a textured and a smooth region, which Pb finds with its texton
//! histograms). Then
//!
//! * `strength = σ(bias + Σ_k w_k f_k)` over the features `f_k` with `σ(t) = 1 / (1 + e^(−t))`, the boundary
//!   probability of the fitted model ([`BoundaryModel`]);
//! * the orientation is the principal direction of the tensor `Σ w_cj g_cj g_cjᵀ / m_cj`
//!   (Di Zenzo's colour gradient, each term weighted as it counts in the strength), and
//!   `(gx, gy)` is that unit direction times the strength, so that
//!   [`crate::edges::nms`] thins along it. (The sign of the direction is arbitrary: a colour
//!   edge has no "rising" side.)
//!
//! # Where the weights come from
//! [`FITTED`] was fitted by `wavegate eval fit-boundary --bsds DIR --split train` (the
//! function [`crate::eval::bsds::fit::fit_boundary_model`]): a logistic regression by
//! Newton's method, on pixels sampled with a fixed seed from the ridges (non-maximum
//! suppression) of the 200 training images, each labelled with the fraction of annotators who
//! drew a boundary within two pixels. The validation split played no part in it.
//!
//! # How it is fast
//! One integral image per channel gives every level's details in six lookups per pixel
//! (as in [`crate::edges::wavelet_edges`]); the features are combined row by row as they are
//! made and never stored. A zero weight skips its level.

use crate::edges::EdgeMap;
use crate::edges::colour::{Lab8, lab8_into};
use crate::error::{Error, Result};
use crate::plane::Plane;
use crate::wavelet::edge_support::IntegralImage;

/// The Haar levels used, 1 ..= `LEVELS`.
pub const LEVELS: usize = 4;
/// The channels, in the order L*, a*, b*.
pub const CHANNELS: usize = 3;
/// Channel-level pairs `(c, j)`, indexed `c × LEVELS + (j − 1)`.
pub const TERMS: usize = CHANNELS * LEVELS;
/// The levels of the texture gradient (the wavelet gradient of the texture energy).
pub const TEXTURE_LEVELS: [usize; 2] = [3, 4];
/// Features per pixel: `m_cj` at the index of `(c, j)`, then the texture gradient
/// magnitudes at [`TEXTURE_LEVELS`].
pub const FEATURES: usize = TERMS + TEXTURE_LEVELS.len();
/// The texture energy is `min(255, TEXTURE_GAIN × m_L1)` (level-1 lightness gradient
/// magnitude), rounded to a byte.
pub const TEXTURE_GAIN: f32 = 16.0;

/// A logistic model over the [`FEATURES`] gradient magnitudes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoundaryModel {
    /// The intercept.
    pub bias: f32,
    /// One weight per feature (per grey level of gradient magnitude), `c × LEVELS + (j − 1)`.
    pub weights: [f32; FEATURES],
}

impl BoundaryModel {
    /// Checks that every coefficient is finite.
    pub fn validate(&self) -> Result<()> {
        if !self.bias.is_finite() || self.weights.iter().any(|w| !w.is_finite()) {
            return Err(Error::Parameter {
                name: "boundary model",
                value: format!("bias {} weights {:?}", self.bias, self.weights),
                expected: "finite coefficients",
            });
        }
        Ok(())
    }

    /// The linear response `bias + Σ w_k f_k` of one feature vector.
    pub fn response(&self, features: &[f32; FEATURES]) -> f32 {
        self.bias
            + self
                .weights
                .iter()
                .zip(features)
                .map(|(w, f)| w * f)
                .sum::<f32>()
    }
}

/// The model fitted on BSDS500 train (see the module docs for how to refit it), by
/// `wavegate eval fit-boundary --bsds BSDS500 --split train --samples 4000 --radius 2 --seed 20261215`:
/// 200 images, 800000 samples, mean label 0.1133, log loss 0.26047, 7 Newton iterations.
pub const FITTED: BoundaryModel = BoundaryModel {
    bias: -4.1418486,
    weights: [
        0.005447662,
        0.0072176675,
        0.0019415821,
        0.011799171, //
        -0.04438325,
        -0.0018049884,
        -0.0038354094,
        0.08400558, //
        -0.020292586,
        -0.025748681,
        0.030003296,
        0.06451321, //
        0.0020187432,
        0.013702125, //
    ],
};

/// Settings of the boundary detector.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryOptions {
    /// The logistic model combining the features.
    pub model: BoundaryModel,
}

impl Default for BoundaryOptions {
    /// The model fitted on BSDS500 train, [`FITTED`].
    fn default() -> Self {
        BoundaryOptions { model: FITTED }
    }
}

/// Buffers the detector reuses from frame to frame.
#[derive(Clone, Debug, Default)]
pub struct BoundaryWorkspace {
    lab: Option<Lab8>,
    texture: Option<Plane<u8>>,
    integrals: [IntegralImage; CHANNELS],
    texture_integral: IntegralImage,
    gx: Vec<f32>,
    gy: Vec<f32>,
    jxx: Vec<f32>,
    jxy: Vec<f32>,
    jyy: Vec<f32>,
}

impl BoundaryWorkspace {
    /// An empty workspace (buffers grow on first use).
    pub fn new() -> Self {
        Self::default()
    }

    /// Converts to Lab and builds the three integral images.
    fn prepare(&mut self, rgb: &Plane<[u8; 3]>) {
        let lab = self.lab.get_or_insert_with(|| Lab8::new(0, 0));
        lab8_into(rgb, lab);
        for (integral, channel) in self.integrals.iter_mut().zip(lab.channels()) {
            integral.build(channel, 1 << (LEVELS - 1));
        }
        let (w, h) = rgb.dims();
        for v in [
            &mut self.gx,
            &mut self.gy,
            &mut self.jxx,
            &mut self.jxy,
            &mut self.jyy,
        ] {
            v.resize(w, 0.0);
        }
        let texture = self.texture.get_or_insert_with(|| Plane::new(0, 0));
        crate::edges::fit(texture, w, h, 0);
        for y in 0..h {
            self.integrals[0].details_row(1, y, &mut self.gx, &mut self.gy);
            texture_energy(&self.gx, &self.gy, texture.row_mut(y));
        }
        self.texture_integral.build(texture, 1 << (LEVELS - 1));
    }
}

/// The boundary probability and its orientation (see the module docs).
///
/// ```
/// use wavegate::Plane;
/// use wavegate::edges::boundary::{BoundaryOptions, boundary_edges};
/// // A red–green edge of equal lightness is still a boundary.
/// let img = Plane::from_fn(48, 32, |x, _| if x >= 24 { [200u8, 60, 60] } else { [60, 130, 60] });
/// let map = boundary_edges(&img, &BoundaryOptions::default())?;
/// assert!(map.strength.get(23, 16) > 2.0 * map.strength.get(4, 16));
/// assert!(map.gx.get(23, 16).abs() > 10.0 * map.gy.get(23, 16).abs());
/// # Ok::<(), wavegate::Error>(())
/// ```
pub fn boundary_edges(rgb: &Plane<[u8; 3]>, options: &BoundaryOptions) -> Result<EdgeMap> {
    let mut map = EdgeMap::new(rgb.width(), rgb.height());
    boundary_edges_into(rgb, options, &mut BoundaryWorkspace::new(), &mut map)?;
    Ok(map)
}

/// [`boundary_edges`] into caller-kept buffers (`out` is resized to the input's size).
pub fn boundary_edges_into(
    rgb: &Plane<[u8; 3]>,
    options: &BoundaryOptions,
    ws: &mut BoundaryWorkspace,
    out: &mut EdgeMap,
) -> Result<()> {
    let model = &options.model;
    model.validate()?;
    let (w, h) = rgb.dims();
    for p in [&mut out.strength, &mut out.gx, &mut out.gy] {
        crate::edges::fit(p, w, h, 0.0);
    }
    if w == 0 || h == 0 {
        return Ok(());
    }
    ws.prepare(rgb);
    for y in 0..h {
        let s = out.strength.row_mut(y);
        s.fill(model.bias);
        ws.jxx.fill(0.0);
        ws.jxy.fill(0.0);
        ws.jyy.fill(0.0);
        for (k, integral, level) in sources(&ws.integrals, &ws.texture_integral) {
            let weight = model.weights[k];
            if weight == 0.0 {
                continue;
            }
            integral.details_row(level, y, &mut ws.gx, &mut ws.gy);
            accumulate(
                weight,
                &ws.gx,
                &ws.gy,
                s,
                &mut ws.jxx,
                &mut ws.jxy,
                &mut ws.jyy,
            );
        }
        finish(
            s,
            &ws.jxx,
            &ws.jxy,
            &ws.jyy,
            out.gx.row_mut(y),
            out.gy.row_mut(y),
        );
    }
    Ok(())
}

dispatch_avx2! {
/// Adds one level of one channel: `weight × |g|` to the response, `weight g gᵀ / |g|` to the
/// tensor.
#[inline]
fn accumulate(
    weight: f32,
    gx: &[f32],
    gy: &[f32],
    s: &mut [f32],
    jxx: &mut [f32],
    jxy: &mut [f32],
    jyy: &mut [f32],
) {
    let n = s.len();
    let (gx, gy, jxx, jxy, jyy) = (&gx[..n], &gy[..n], &mut jxx[..n], &mut jxy[..n], &mut jyy[..n]);
    for i in 0..n {
        let (a, b) = (gx[i], gy[i]);
        let m = (a * a + b * b).sqrt();
        s[i] += weight * m;
        let k = weight / m.max(1e-6);
        jxx[i] += k * a * a;
        jxy[i] += k * a * b;
        jyy[i] += k * b * b;
    }
}
}

dispatch_avx2! {
/// `min(255, round(TEXTURE_GAIN × |g|))` per pixel.
#[inline]
fn texture_energy(gx: &[f32], gy: &[f32], out: &mut [u8]) {
    let n = out.len();
    let (gx, gy) = (&gx[..n], &gy[..n]);
    for i in 0..n {
        let m = (gx[i] * gx[i] + gy[i] * gy[i]).sqrt();
        out[i] = (TEXTURE_GAIN * m + 0.5).min(255.0) as u8;
    }
}
}

/// `σ(t)`, clamped so that `exp` cannot overflow.
#[inline(always)]
fn sigmoid(t: f32) -> f32 {
    1.0 / (1.0 + (-t.clamp(-80.0, 80.0)).exp())
}

/// The unit principal direction `(cos θ, sin θ)` of the symmetric tensor
/// `[[jxx, jxy], [jxy, jyy]]` (`(1, 0)` when it is isotropic).
#[inline(always)]
fn principal_direction(jxx: f32, jxy: f32, jyy: f32) -> (f32, f32) {
    let d = jxx - jyy;
    let e = 2.0 * jxy;
    let r = (d * d + e * e).sqrt();
    if r <= 0.0 || !r.is_finite() {
        return (1.0, 0.0);
    }
    let c2 = d / r;
    let cos = ((1.0 + c2) * 0.5).max(0.0).sqrt();
    let sin = ((1.0 - c2) * 0.5).max(0.0).sqrt();
    (cos, if e < 0.0 { -sin } else { sin })
}

dispatch_avx2! {
/// Response → probability; tensor → direction scaled by the probability.
#[inline]
fn finish(s: &mut [f32], jxx: &[f32], jxy: &[f32], jyy: &[f32], gx: &mut [f32], gy: &mut [f32]) {
    let n = s.len();
    let (jxx, jxy, jyy, gx, gy) = (&jxx[..n], &jxy[..n], &jyy[..n], &mut gx[..n], &mut gy[..n]);
    for i in 0..n {
        let p = sigmoid(s[i]);
        let (c, si) = principal_direction(jxx[i], jxy[i], jyy[i]);
        s[i] = p;
        gx[i] = p * c;
        gy[i] = p * si;
    }
}
}

/// The [`FEATURES`] gradient-magnitude planes, `m_cj` at index `c × LEVELS + (j − 1)` (what
/// the model is fitted on).
pub fn boundary_features(rgb: &Plane<[u8; 3]>) -> Vec<Plane<f32>> {
    let (w, h) = rgb.dims();
    let mut planes = vec![Plane::new(w, h); FEATURES];
    if w == 0 || h == 0 {
        return planes;
    }
    let mut ws = BoundaryWorkspace::new();
    ws.prepare(rgb);
    for y in 0..h {
        for (k, integral, level) in sources(&ws.integrals, &ws.texture_integral) {
            integral.details_row(level, y, &mut ws.gx, &mut ws.gy);
            magnitudes(&ws.gx, &ws.gy, planes[k].row_mut(y));
        }
    }
    planes
}

/// Every feature as `(index, integral image, level)`: the channels' levels, then the texture
/// gradient's.
fn sources<'a>(
    channels: &'a [IntegralImage; CHANNELS],
    texture: &'a IntegralImage,
) -> impl Iterator<Item = (usize, &'a IntegralImage, usize)> {
    let channel_levels = channels
        .iter()
        .flat_map(|integral| (1..=LEVELS).map(move |level| (integral, level)));
    let texture_levels = TEXTURE_LEVELS.iter().map(move |&level| (texture, level));
    channel_levels
        .chain(texture_levels)
        .enumerate()
        .map(|(k, (integral, level))| (k, integral, level))
}

/// `|(gx, gy)|` per pixel.
fn magnitudes(gx: &[f32], gy: &[f32], out: &mut [f32]) {
    for ((m, a), b) in out.iter_mut().zip(gx).zip(gy) {
        *m = (a * a + b * b).sqrt();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::edges::colour::{Lab8, lab8};

    /// A textured colour test image (fixed formula, no randomness).
    fn image(w: usize, h: usize) -> Plane<[u8; 3]> {
        Plane::from_fn(w, h, |x, y| {
            let r = if (x as i32 - 9).pow(2) + (y as i32 - 7).pow(2) < 30 {
                200
            } else {
                40
            };
            let g = ((x * 37 + y * 91 + x * y * 7) % 97) as u8 + 60;
            let b = if x + y > 20 { 180 } else { 30 + (x * 5) as u8 };
            [r, g, b]
        })
    }

    /// Mirror index (PyWavelets' `'symmetric'`: `-1 → 0`, `n → n - 1`).
    fn mirror(i: isize, n: usize) -> usize {
        let n = n as isize;
        let period = 2 * n;
        let mut i = i.rem_euclid(period);
        if i >= n {
            i = period - 1 - i;
        }
        i as usize
    }

    /// Level-`j` Haar details of one plane, straight from their definition: the difference
    /// of the two halves of the `2h × 2h` box at `(x, y)`, `h = 2^(j-1)`, over `2h²`.
    fn slow_details(p: &Plane<u8>, level: usize, x: usize, y: usize) -> (f32, f32) {
        let h = 1isize << (level - 1);
        let (w, ht) = p.dims();
        let at = |dx: isize, dy: isize| {
            f64::from(p.get(mirror(x as isize + dx, w), mirror(y as isize + dy, ht)))
        };
        let (mut gx, mut gy) = (0.0, 0.0);
        for dy in (1 - h)..=h {
            for dx in (1 - h)..=h {
                let v = at(dx, dy);
                gx += if dx >= 1 { v } else { -v };
                gy += if dy >= 1 { v } else { -v };
            }
        }
        let scale = 1.0 / (2 * h * h) as f64;
        ((gx * scale) as f32, (gy * scale) as f32)
    }

    /// The texture energy plane from its definition, and all features of pixel `(x, y)`
    /// with their gradient vectors.
    fn slow_texture(lab: &Lab8) -> Plane<u8> {
        let (w, h) = lab.l.dims();
        Plane::from_fn(w, h, |x, y| {
            let (gx, gy) = slow_details(&lab.l, 1, x, y);
            (TEXTURE_GAIN * (gx * gx + gy * gy).sqrt() + 0.5).min(255.0) as u8
        })
    }

    fn slow_gradients(lab: &Lab8, texture: &Plane<u8>, x: usize, y: usize) -> Vec<(f32, f32)> {
        let mut g = Vec::new();
        for channel in lab.channels() {
            for level in 1..=LEVELS {
                g.push(slow_details(channel, level, x, y));
            }
        }
        for level in TEXTURE_LEVELS {
            g.push(slow_details(texture, level, x, y));
        }
        g
    }

    #[test]
    fn features_equal_the_box_definition() {
        let img = image(23, 19);
        let lab = lab8(&img);
        let texture = slow_texture(&lab);
        let planes = boundary_features(&img);
        assert_eq!(planes.len(), FEATURES);
        for y in 0..19 {
            for x in 0..23 {
                for (k, (gx, gy)) in slow_gradients(&lab, &texture, x, y).into_iter().enumerate() {
                    let want = gx.hypot(gy);
                    let got = planes[k].get(x, y);
                    assert!(
                        (got - want).abs() < 1e-3,
                        "feature {k} ({x},{y}): {got} {want}"
                    );
                }
            }
        }
        // The texture features are not trivially zero on this image.
        assert!(planes[TERMS].data().iter().any(|&v| v > 1.0));
    }

    #[test]
    fn detector_equals_a_per_pixel_computation() {
        let img = image(21, 17);
        let lab = lab8(&img);
        let texture = slow_texture(&lab);
        let mut weights = [0.0; FEATURES];
        for (k, w) in weights.iter_mut().enumerate() {
            // Mixed signs and zeros, to exercise the skipping and the tensor.
            *w = [0.05, -0.01, 0.03, 0.0, 0.02, 0.07, 0.0][k % 7];
        }
        let model = BoundaryModel {
            bias: -2.5,
            weights,
        };
        let map = boundary_edges(&img, &BoundaryOptions { model }).unwrap();
        for y in 0..17 {
            for x in 0..21 {
                let (mut t, mut jxx, mut jxy, mut jyy) = (f64::from(model.bias), 0.0, 0.0, 0.0);
                for (k, (gx, gy)) in slow_gradients(&lab, &texture, x, y).into_iter().enumerate() {
                    let wt = f64::from(model.weights[k]);
                    if wt == 0.0 {
                        continue;
                    }
                    let (gx, gy) = (f64::from(gx), f64::from(gy));
                    let m = gx.hypot(gy);
                    t += wt * m;
                    let k = wt / m.max(1e-6);
                    jxx += k * gx * gx;
                    jxy += k * gx * gy;
                    jyy += k * gy * gy;
                }
                let p = 1.0 / (1.0 + (-t).exp());
                let s = f64::from(map.strength.get(x, y));
                assert!((s - p).abs() < 1e-5, "({x},{y}) strength {s} vs {p}");
                // The direction maximises uᵀ J u over unit vectors u.
                let (ux, uy) = (
                    f64::from(map.gx.get(x, y)) / p,
                    f64::from(map.gy.get(x, y)) / p,
                );
                assert!((ux.hypot(uy) - 1.0).abs() < 1e-3, "({x},{y}) not unit");
                let q = |a: f64| {
                    let (c, s) = (a.cos(), a.sin());
                    c * c * jxx + 2.0 * c * s * jxy + s * s * jyy
                };
                let best = (0..360)
                    .map(|i| q(f64::from(i) * std::f64::consts::PI / 360.0))
                    .fold(f64::MIN, f64::max);
                let got = ux * ux * jxx + 2.0 * ux * uy * jxy + uy * uy * jyy;
                assert!(
                    got >= best - 1e-3 * best.abs().max(1e-3),
                    "({x},{y}) {got} < {best}"
                );
            }
        }
    }

    #[test]
    fn equiluminant_colour_edge_is_found_with_its_orientation() {
        // Horizontal edge (vertical gradient) between two colours.
        let img = Plane::from_fn(40, 40, |_, y| {
            if y >= 20 {
                [200u8, 60, 60]
            } else {
                [60, 130, 60]
            }
        });
        let map = boundary_edges(&img, &BoundaryOptions::default()).unwrap();
        let (edge, flat) = (map.strength.get(20, 19), map.strength.get(20, 4));
        assert!(edge > 2.0 * flat, "{edge} vs {flat}");
        assert!(map.gy.get(20, 19).abs() > 10.0 * map.gx.get(20, 19).abs());
    }

    #[test]
    fn into_reuses_buffers_tiny_and_invalid() {
        let img = image(20, 15);
        let opts = BoundaryOptions::default();
        let mut ws = BoundaryWorkspace::new();
        let mut map = EdgeMap::new(2, 2);
        boundary_edges_into(&img, &opts, &mut ws, &mut map).unwrap();
        assert_eq!(map, boundary_edges(&img, &opts).unwrap());
        for (w, h) in [(1, 1), (1, 6), (4, 1), (0, 3)] {
            let m = boundary_edges(&image(w, h), &opts).unwrap();
            assert_eq!(m.strength.dims(), (w, h));
            assert!(m.strength.data().iter().all(|v| v.is_finite() && *v >= 0.0));
        }
        let mut bad = opts.clone();
        bad.model.weights[3] = f32::NAN;
        assert!(boundary_edges(&img, &bad).is_err());
    }
}
