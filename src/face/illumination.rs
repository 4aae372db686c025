//! Tan-Triggs illumination normalisation: gamma correction, difference of Gaussians and
//! two-stage contrast equalisation with a tanh squash (Tan & Triggs, IEEE TIP 2010).

use crate::error::{Error, Result};
use crate::plane::Plane;

/// The parameters of the Tan-Triggs chain.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TanTriggsOptions {
    /// Gamma exponent applied to grey levels (0 < γ ≤ 1; the paper uses 0.2).
    pub gamma: f32,
    /// Standard deviation of the inner (fine) Gaussian, in pixels.
    pub sigma_inner: f32,
    /// Standard deviation of the outer (coarse) Gaussian, in pixels.
    pub sigma_outer: f32,
    /// Exponent of the robust contrast means (the paper's α = 0.1).
    pub alpha: f32,
    /// Clipping level of the second stage and scale of the tanh squash (τ = 10).
    pub tau: f32,
}

impl Default for TanTriggsOptions {
    /// The paper's values: γ 0.2, σ 1 and 2, α 0.1, τ 10.
    fn default() -> Self {
        TanTriggsOptions {
            gamma: 0.2,
            sigma_inner: 1.0,
            sigma_outer: 2.0,
            alpha: 0.1,
            tau: 10.0,
        }
    }
}

impl TanTriggsOptions {
    fn validate(&self) -> Result<()> {
        let bad = |name, value: f32, expected| {
            Err(Error::Parameter {
                name,
                value: value.to_string(),
                expected,
            })
        };
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return bad("gamma", self.gamma, "a value in (0, 1]");
        }
        if !(self.sigma_inner >= 0.0 && self.sigma_inner <= 20.0) {
            return bad("sigma_inner", self.sigma_inner, "0 to 20 pixels");
        }
        if !(self.sigma_outer > self.sigma_inner && self.sigma_outer <= 20.0) {
            return bad(
                "sigma_outer",
                self.sigma_outer,
                "above sigma_inner, at most 20",
            );
        }
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return bad("alpha", self.alpha, "a value in (0, 1]");
        }
        if !(self.tau > 0.0 && self.tau.is_finite()) {
            return bad("tau", self.tau, "a positive finite value");
        }
        Ok(())
    }
}

/// Normalised 1-D Gaussian taps for `sigma` (radius ⌈3σ⌉; σ = 0 gives the identity).
pub(crate) fn gaussian_taps(sigma: f32) -> Vec<f32> {
    if sigma <= 0.0 {
        return vec![1.0];
    }
    let radius = (3.0 * sigma).ceil() as i32;
    let mut taps: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = taps.iter().sum();
    taps.iter_mut().for_each(|t| *t /= sum);
    taps
}

/// Reflects an index into 0..n (symmetric about the edge sample: -1 → 0, n → n-1).
#[inline]
pub(crate) fn reflect(i: isize, n: usize) -> usize {
    let n = n as isize;
    let mut i = i;
    // Loop handles kernels wider than the image.
    loop {
        if i < 0 {
            i = -i - 1;
        } else if i >= n {
            i = 2 * n - i - 1;
        } else {
            return i as usize;
        }
    }
}

/// Separable convolution with symmetric borders, `tmp` and `out` reshaped as needed.
pub(crate) fn blur_into(
    src: &Plane<f32>,
    taps: &[f32],
    tmp: &mut Plane<f32>,
    out: &mut Plane<f32>,
) {
    let (w, h) = src.dims();
    let r = (taps.len() / 2) as isize;
    tmp.reshape(w, h, 0.0);
    out.reshape(w, h, 0.0);
    for y in 0..h {
        let s = src.row(y);
        let t = tmp.row_mut(y);
        for (x, tv) in t.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (k, &c) in taps.iter().enumerate() {
                acc += c * s[reflect(x as isize + k as isize - r, w)];
            }
            *tv = acc;
        }
    }
    for y in 0..h {
        for (k, &c) in taps.iter().enumerate() {
            let sy = reflect(y as isize + k as isize - r, h);
            for (o, &t) in out.row_mut(y).iter_mut().zip(tmp.row(sy)) {
                *o += c * t;
            }
        }
    }
}

/// Reusable buffers for [`tan_triggs_into`].
#[derive(Clone, Debug)]
pub struct TanTriggsScratch {
    gamma: Plane<f32>,
    tmp: Plane<f32>,
    inner: Plane<f32>,
    outer: Plane<f32>,
}

impl Default for TanTriggsScratch {
    fn default() -> Self {
        TanTriggsScratch {
            gamma: Plane::new(0, 0),
            tmp: Plane::new(0, 0),
            inner: Plane::new(0, 0),
            outer: Plane::new(0, 0),
        }
    }
}

/// Runs the Tan-Triggs chain on grey levels in 0..=255, giving values in (-τ, τ).
pub fn tan_triggs(input: &Plane<f32>, options: &TanTriggsOptions) -> Result<Plane<f32>> {
    let mut out = Plane::new(input.width(), input.height());
    tan_triggs_into(input, options, &mut TanTriggsScratch::default(), &mut out)?;
    Ok(out)
}

/// [`tan_triggs`] writing into `out` with caller-kept scratch buffers.
pub fn tan_triggs_into(
    input: &Plane<f32>,
    options: &TanTriggsOptions,
    scratch: &mut TanTriggsScratch,
    out: &mut Plane<f32>,
) -> Result<()> {
    options.validate()?;
    let (w, h) = input.dims();
    if w == 0 || h == 0 {
        return Err(Error::Empty {
            what: "image to normalise",
            expected: "at least 1x1 pixels",
        });
    }
    scratch.gamma.reshape(w, h, 0.0);
    for (g, &v) in scratch.gamma.data_mut().iter_mut().zip(input.data()) {
        *g = v.max(0.0).powf(options.gamma);
    }
    let inner_taps = gaussian_taps(options.sigma_inner);
    let outer_taps = gaussian_taps(options.sigma_outer);
    blur_into(
        &scratch.gamma,
        &inner_taps,
        &mut scratch.tmp,
        &mut scratch.inner,
    );
    blur_into(
        &scratch.gamma,
        &outer_taps,
        &mut scratch.tmp,
        &mut scratch.outer,
    );
    out.reshape(w, h, 0.0);
    for ((o, &a), &b) in out
        .data_mut()
        .iter_mut()
        .zip(scratch.inner.data())
        .zip(scratch.outer.data())
    {
        *o = a - b;
    }
    equalise_contrast(out.data_mut(), options.alpha, options.tau);
    Ok(())
}

/// Robust DoG contrast under which the image counts as flat (gamma-corrected grey levels
/// span 0..=3.03, so real texture gives contrasts around 1e-2).
const FLAT: f64 = 1e-5;

/// The two contrast-equalisation stages and the tanh squash, in place.
fn equalise_contrast(v: &mut [f32], alpha: f32, tau: f32) {
    let n = v.len() as f64;
    let a = f64::from(alpha);
    let m1: f64 = v.iter().map(|&x| f64::from(x.abs()).powf(a)).sum::<f64>() / n;
    let d1 = m1.powf(1.0 / a);
    // A flat image leaves only rounding noise after the DoG: do not amplify it.
    if !(d1 > FLAT && d1.is_finite()) {
        v.iter_mut().for_each(|x| *x = 0.0);
        return;
    }
    let s = (1.0 / d1) as f32;
    v.iter_mut().for_each(|x| *x *= s);
    let t = f64::from(tau);
    let m2: f64 = v
        .iter()
        .map(|&x| f64::from(x.abs()).min(t).powf(a))
        .sum::<f64>()
        / n;
    let d2 = m2.powf(1.0 / a);
    if d2 > 0.0 && d2.is_finite() {
        let s = (1.0 / d2) as f32;
        v.iter_mut().for_each(|x| *x *= s);
    }
    v.iter_mut().for_each(|x| *x = tau * (*x / tau).tanh());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The obvious version: direct 2-D Gaussians with the same symmetric border, f64.
    fn slow_tan_triggs(input: &Plane<f32>, o: &TanTriggsOptions) -> Vec<f64> {
        let (w, h) = input.dims();
        let g: Vec<f64> = input
            .data()
            .iter()
            .map(|&v| f64::from(v).powf(f64::from(o.gamma)))
            .collect();
        let blur2d = |sigma: f64| -> Vec<f64> {
            let r = (3.0 * sigma).ceil() as isize;
            let mut k = vec![];
            for dy in -r..=r {
                for dx in -r..=r {
                    k.push((
                        dx,
                        dy,
                        (-((dx * dx + dy * dy) as f64) / (2.0 * sigma * sigma)).exp(),
                    ));
                }
            }
            // Separable normalisation: (sum of 1-D taps)^2.
            let s1: f64 = (-r..=r)
                .map(|i| (-((i * i) as f64) / (2.0 * sigma * sigma)).exp())
                .sum();
            let mut out = vec![0.0; w * h];
            for y in 0..h {
                for x in 0..w {
                    let mut acc = 0.0;
                    for &(dx, dy, c) in &k {
                        let sx = reflect(x as isize + dx, w);
                        let sy = reflect(y as isize + dy, h);
                        acc += c * g[sy * w + sx];
                    }
                    out[y * w + x] = acc / (s1 * s1);
                }
            }
            out
        };
        let a = blur2d(f64::from(o.sigma_inner));
        let b = blur2d(f64::from(o.sigma_outer));
        let mut d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
        let al = f64::from(o.alpha);
        let tau = f64::from(o.tau);
        let m: f64 = d.iter().map(|x| x.abs().powf(al)).sum::<f64>() / d.len() as f64;
        d.iter_mut().for_each(|x| *x /= m.powf(1.0 / al));
        let m: f64 = d.iter().map(|x| x.abs().min(tau).powf(al)).sum::<f64>() / d.len() as f64;
        d.iter_mut().for_each(|x| *x /= m.powf(1.0 / al));
        d.iter_mut().for_each(|x| *x = tau * (*x / tau).tanh());
        d
    }

    #[test]
    fn matches_slow_version() {
        // A lit "face": a gradient ramp (side light) plus structure, fixed pseudo-random.
        let mut seed = 12345u32;
        let img = Plane::from_fn(37, 29, |x, y| {
            seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            let noise = ((seed >> 16) % 40) as f32;
            (x as f32 * 5.0 + y as f32 * 2.0 + noise).min(255.0)
        });
        let o = TanTriggsOptions::default();
        let fast = tan_triggs(&img, &o).unwrap();
        let slow = slow_tan_triggs(&img, &o);
        for (f, s) in fast.data().iter().zip(&slow) {
            assert!((f64::from(*f) - s).abs() < 2e-3, "{f} vs {s}");
        }
        assert!(fast.data().iter().all(|v| v.abs() < o.tau));
    }

    #[test]
    fn removes_multiplicative_light() {
        // Tan-Triggs is invariant (up to float error) to a global gain on the input:
        // the gamma turns it into a factor that both contrast stages remove.
        let img = Plane::from_fn(32, 32, |x, y| 20.0 + ((x * 13 + y * 7) % 50) as f32 * 2.0);
        let bright = img.map(|v| v * 2.5);
        let o = TanTriggsOptions::default();
        let a = tan_triggs(&img, &o).unwrap();
        let b = tan_triggs(&bright, &o).unwrap();
        for (x, y) in a.data().iter().zip(b.data()) {
            assert!((x - y).abs() < 1e-3);
        }
    }

    #[test]
    fn flat_image_gives_zeros_not_nan() {
        let img = Plane::filled(10, 10, 100.0f32);
        let out = tan_triggs(&img, &TanTriggsOptions::default()).unwrap();
        assert!(out.data().iter().all(|v| v.is_finite() && v.abs() < 1e-3));
    }

    #[test]
    fn bad_options_are_errors() {
        let img = Plane::filled(4, 4, 1.0f32);
        let o = TanTriggsOptions {
            gamma: 0.0,
            ..TanTriggsOptions::default()
        };
        assert!(tan_triggs(&img, &o).is_err());
    }
}
