//! Smoothing of the joystick force over frames: a One-Euro filter (Casiez, Roussel & Vogel,
//! "1€ Filter: A Simple Speed-based Low-pass Filter for Noisy Input in Interactive Systems",
//! CHI 2012) on the force vector, then a rate limit.
//!
//! The One-Euro filter is a first-order low-pass whose cutoff rises with the signal's speed:
//! `cutoff = min_cutoff + beta · |dF/dt|` (the speed itself low-passed at
//! `derivative_cutoff`), so a steady force does not jitter while a sudden one is followed
//! with little lag. Both components share one cutoff (computed from the vector's speed), so
//! the direction is smoothed as a whole. The rate limit then caps how fast the output may
//! change (`max_rate` force units per second), so the operator never feels a jolt; it starts
//! from zero force (the joystick at rest). The output is always a convex combination of
//! inputs, so it never exceeds the largest input magnitude.

use crate::error::{Error, Result};
use crate::robot::force::Force;

/// Settings of [`ForceFilter`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothingOptions {
    /// Cutoff frequency at rest, in Hz (lower = smoother, more lag). Default 1.5.
    pub min_cutoff: f32,
    /// How fast the cutoff rises with speed, in Hz per (force unit per second). Default 0.5.
    pub beta: f32,
    /// Cutoff of the speed estimate, in Hz. Default 1.
    pub derivative_cutoff: f32,
    /// The largest change of the output, in force units per second. Default 8 (full scale 1
    /// in an eighth of a second).
    pub max_rate: f32,
}

impl Default for SmoothingOptions {
    fn default() -> Self {
        SmoothingOptions {
            min_cutoff: 1.5,
            beta: 0.5,
            derivative_cutoff: 1.0,
            max_rate: 8.0,
        }
    }
}

impl SmoothingOptions {
    /// Checks every setting: positive cutoffs and rate, beta at least 0.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("min cutoff", self.min_cutoff),
            ("derivative cutoff", self.derivative_cutoff),
            ("max rate", self.max_rate),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Parameter {
                    name,
                    value: v.to_string(),
                    expected: "a positive, finite number",
                });
            }
        }
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return Err(Error::Parameter {
                name: "beta",
                value: self.beta.to_string(),
                expected: "a finite number of at least 0",
            });
        }
        Ok(())
    }
}

/// The state of the force smoothing across frames.
#[derive(Clone, Debug)]
pub struct ForceFilter {
    options: SmoothingOptions,
    /// The low-passed force and speed, once a sample was seen.
    state: Option<((f32, f32), (f32, f32))>,
    out: (f32, f32),
}

impl ForceFilter {
    /// A filter at rest.
    pub fn new(options: &SmoothingOptions) -> Result<Self> {
        options.validate()?;
        Ok(ForceFilter {
            options: *options,
            state: None,
            out: (0.0, 0.0),
        })
    }

    /// Back to rest (for example after a pause in the stream).
    pub fn reset(&mut self) {
        self.state = None;
        self.out = (0.0, 0.0);
    }

    /// Feeds the raw force of a frame `dt` seconds after the previous one; gives the smoothed
    /// force. Fails when `dt` is not a positive, finite time.
    pub fn update(&mut self, raw: Force, dt: f32) -> Result<Force> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::Parameter {
                name: "frame interval",
                value: dt.to_string(),
                expected: "a positive time in seconds",
            });
        }
        let x = (raw.fx, raw.fy);
        let o = &self.options;
        let alpha = |cutoff: f32| {
            let tau = 1.0 / (std::f32::consts::TAU * cutoff);
            1.0 / (1.0 + tau / dt)
        };
        let filtered = match self.state {
            None => {
                self.state = Some((x, (0.0, 0.0)));
                x
            }
            Some((prev, speed)) => {
                let raw_speed = ((x.0 - prev.0) / dt, (x.1 - prev.1) / dt);
                let ad = alpha(o.derivative_cutoff);
                let speed = (
                    speed.0 + ad * (raw_speed.0 - speed.0),
                    speed.1 + ad * (raw_speed.1 - speed.1),
                );
                let cutoff = o.min_cutoff + o.beta * speed.0.hypot(speed.1);
                let a = alpha(cutoff);
                let next = (prev.0 + a * (x.0 - prev.0), prev.1 + a * (x.1 - prev.1));
                self.state = Some((next, speed));
                next
            }
        };
        let (dx, dy) = (filtered.0 - self.out.0, filtered.1 - self.out.1);
        let step = dx.hypot(dy);
        let limit = o.max_rate * dt;
        let scale = if step > limit { limit / step } else { 1.0 };
        self.out = (self.out.0 + dx * scale, self.out.1 + dy * scale);
        Ok(Force::new(self.out.0, self.out.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_force_is_reached_and_held() {
        let mut f = ForceFilter::new(&SmoothingOptions::default()).unwrap();
        let target = Force::new(0.6, -0.3);
        let mut last = Force::ZERO;
        for i in 0..120 {
            let out = f.update(target, 1.0 / 30.0).unwrap();
            // Never faster than the rate limit, never past the target.
            let step = (out.fx - last.fx).hypot(out.fy - last.fy);
            assert!(step <= 8.0 / 30.0 + 1e-5, "frame {i}: step {step}");
            assert!(out.magnitude <= target.magnitude + 1e-5);
            last = out;
        }
        assert!((last.fx - 0.6).abs() < 1e-3 && (last.fy + 0.3).abs() < 1e-3);
    }

    #[test]
    fn jitter_is_reduced() {
        // A force of 0.5 with ±0.1 alternating noise: the smoothed output, once settled,
        // swings far less than the input.
        let mut f = ForceFilter::new(&SmoothingOptions::default()).unwrap();
        let mut outs = Vec::new();
        for i in 0..200 {
            let noise = if i % 2 == 0 { 0.1 } else { -0.1 };
            outs.push(
                f.update(Force::new(0.5 + noise, 0.0), 1.0 / 30.0)
                    .unwrap()
                    .fx,
            );
        }
        let tail = &outs[100..];
        let (lo, hi) = tail
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi - lo < 0.05, "swing {}", hi - lo);
        assert!(((lo + hi) / 2.0 - 0.5).abs() < 0.05);
    }

    #[test]
    fn bad_settings_and_intervals_are_refused() {
        let d = SmoothingOptions::default();
        for bad in [
            SmoothingOptions {
                min_cutoff: 0.0,
                ..d
            },
            SmoothingOptions { beta: -1.0, ..d },
            SmoothingOptions {
                max_rate: f32::NAN,
                ..d
            },
        ] {
            assert!(ForceFilter::new(&bad).is_err());
        }
        let mut f = ForceFilter::new(&d).unwrap();
        assert!(f.update(Force::ZERO, 0.0).is_err());
        assert!(f.update(Force::ZERO, -1.0).is_err());
        f.update(Force::new(1.0, 0.0), 0.1).unwrap();
        f.reset();
        assert_eq!(f.update(Force::ZERO, 0.1).unwrap(), Force::ZERO);
    }
}
