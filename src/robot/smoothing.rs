//! Smoothing of the joystick force over frames: a One-Euro filter (Casiez, Roussel & Vogel,
//! "1€ Filter: A Simple Speed-based Low-pass Filter for Noisy Input in Interactive Systems",
//! CHI 2012) on the force vector, and an attack/release envelope on its magnitude.
//!
//! The One-Euro filter is a first-order low-pass whose cutoff rises with the signal's speed:
//! `cutoff = min_cutoff + beta · |dF/dt|` (the speed itself low-passed at
//! `derivative_cutoff`), so a steady force does not jitter while a sudden one is followed
//! with little lag. Both components share one cutoff (computed from the vector's speed), so
//! the direction is smoothed as a whole.
//!
//! A low-pass alone lags a rise too: at contact the operator must feel the full force at
//! once. So the output is the low-passed vector plus a top-up, never above the raw
//! magnitude's envelope (its peak, falling with the time constant `release_time`):
//! * when the raw magnitude grows (the attack), the top-up fills the gap to it along the raw
//!   force, within the frame (`attack_time` > 0: by a first-order step instead);
//! * when it falls, or stays below the output (the release), the top-up holds the output at the envelope along the
//!   low-passed vector: the output falls with the envelope's time constant, a smoothed
//!   fall, never a drop, and in the same time (in seconds) at any frame rate;
//! * when it holds, the top-up decays with the same time constant: a force that turns
//!   without growing (a reversal) follows the low-pass through zero, it does not flip.
//!
//! A force jittering around a level is felt a little above it (the attack follows its rises:
//! the safe side).
//!
//! Time is an input: [`ForceFilter::update_at`] takes each frame's timestamp and measures the
//! step from the previous frame's, so a skipped or late frame counts for the time it took
//! (the filter's constants are in seconds, not frames); [`ForceFilter::update`] takes the
//! step itself for a caller that measured it. The first frame only sets the state.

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
    /// Time constant of the magnitude's rise, in seconds; 0 (the default) rises within the
    /// frame: full force in one frame at contact.
    pub attack_time: f32,
    /// Time constant of the top-up's decay and of the envelope's fall, in seconds. Default
    /// 0.25.
    pub release_time: f32,
}

impl Default for SmoothingOptions {
    fn default() -> Self {
        SmoothingOptions {
            min_cutoff: 1.5,
            beta: 0.5,
            derivative_cutoff: 1.0,
            attack_time: 0.0,
            release_time: 0.25,
        }
    }
}

impl SmoothingOptions {
    /// Checks every setting: positive cutoffs and release time, beta and attack time at least
    /// 0.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("min cutoff", self.min_cutoff),
            ("derivative cutoff", self.derivative_cutoff),
            ("release time", self.release_time),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Parameter {
                    name,
                    value: v.to_string(),
                    expected: "a positive, finite number",
                });
            }
        }
        for (name, v) in [("beta", self.beta), ("attack time", self.attack_time)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Parameter {
                    name,
                    value: v.to_string(),
                    expected: "a finite number of at least 0",
                });
            }
        }
        Ok(())
    }
}

/// The low-passed force and speed, the raw magnitude's envelope, the top-up along the raw
/// direction, the last raw magnitude and direction, and the time of the last frame.
#[derive(Clone, Copy, Debug, PartialEq)]
struct State {
    low: (f32, f32),
    speed: (f32, f32),
    envelope: f32,
    top_up: f32,
    along: (f32, f32),
    raw: f32,
    direction: (f32, f32),
    time: Option<f64>,
}

/// The state of the force smoothing across frames.
#[derive(Clone, Debug)]
pub struct ForceFilter {
    options: SmoothingOptions,
    state: Option<State>,
    out: Force,
}

impl ForceFilter {
    /// A filter at rest.
    pub fn new(options: &SmoothingOptions) -> Result<Self> {
        options.validate()?;
        Ok(ForceFilter {
            options: *options,
            state: None,
            out: Force::zero(crate::robot::frames::Axes::Image),
        })
    }

    /// Back to rest (for example after a pause in the stream).
    pub fn reset(&mut self) {
        self.state = None;
        self.out = Force::zero(self.out.axes);
    }

    /// The last output (zero at rest).
    pub fn output(&self) -> Force {
        self.out
    }

    /// Feeds the raw force of the frame taken at `time` seconds (its timestamp, on any clock
    /// that goes forward); the step is measured from the previous frame's timestamp. Fails
    /// when `time` is not finite or not after the previous frame's.
    pub fn update_at(&mut self, raw: Force, time: f64) -> Result<Force> {
        let last = self.state.and_then(|s| s.time);
        let dt = match last {
            Some(t0) => time - t0,
            None => f64::INFINITY,
        };
        if !time.is_finite() || dt.is_nan() || dt <= 0.0 {
            return Err(Error::Parameter {
                name: "frame time",
                value: format!("{time} s (previous frame {last:?} s)"),
                expected: "a finite time after the previous frame's",
            });
        }
        let out = self.step(raw, last.map(|_| dt as f32));
        if let Some(s) = self.state.as_mut() {
            s.time = Some(time);
        }
        Ok(out)
    }

    /// Feeds the raw force of a frame `dt` seconds after the previous one (measured by the
    /// caller: skipped frames included); gives the smoothed force. Fails when `dt` is not a
    /// positive, finite time.
    pub fn update(&mut self, raw: Force, dt: f32) -> Result<Force> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::Parameter {
                name: "frame interval",
                value: dt.to_string(),
                expected: "a positive time in seconds",
            });
        }
        let first = self.state.is_none();
        Ok(self.step(raw, (!first).then_some(dt)))
    }

    /// One frame; `dt` is `None` for the first one.
    fn step(&mut self, raw: Force, dt: Option<f32>) -> Force {
        let x = (raw.fx, raw.fy);
        let o = self.options;
        let direction_of = |v: (f32, f32), fallback: (f32, f32)| {
            let n = v.0.hypot(v.1);
            if n > 0.0 {
                (v.0 / n, v.1 / n)
            } else {
                fallback
            }
        };
        let felt = self.out.magnitude;
        let state = match (self.state, dt) {
            (Some(prev), Some(dt)) => {
                let alpha = |cutoff: f32| {
                    let tau = 1.0 / (std::f32::consts::TAU * cutoff);
                    1.0 / (1.0 + tau / dt)
                };
                let raw_speed = ((x.0 - prev.low.0) / dt, (x.1 - prev.low.1) / dt);
                let ad = alpha(o.derivative_cutoff);
                let speed = (
                    prev.speed.0 + ad * (raw_speed.0 - prev.speed.0),
                    prev.speed.1 + ad * (raw_speed.1 - prev.speed.1),
                );
                let a = alpha(o.min_cutoff + o.beta * speed.0.hypot(speed.1));
                let low = (
                    prev.low.0 + a * (x.0 - prev.low.0),
                    prev.low.1 + a * (x.1 - prev.low.1),
                );
                let (target, low_len) = (raw.magnitude, low.0.hypot(low.1));
                let decay = (-dt / o.release_time).exp();
                let envelope = target.max(prev.envelope * decay);
                let direction = direction_of(x, prev.direction);
                let (mut top_up, mut along) = (prev.top_up * decay, prev.along);
                if target > prev.raw {
                    // A rise (the attack): top the output up to the raw magnitude, along the
                    // raw force.
                    let deficit = (target - low_len).max(0.0);
                    let gain = if o.attack_time > 0.0 {
                        1.0 - (-dt / o.attack_time).exp()
                    } else {
                        1.0
                    };
                    top_up += gain * (deficit - top_up);
                    along = direction;
                } else if target < prev.raw || target < felt {
                    // A fall, or the output still above the raw force (the release): held
                    // at the envelope along the low-pass, so that the output falls with the
                    // envelope's time constant.
                    top_up = (envelope - low_len).max(0.0);
                    along = direction_of(low, along);
                }
                // Never above the envelope.
                top_up = top_up.min((envelope - low_len).max(0.0));
                State {
                    low,
                    speed,
                    envelope,
                    top_up,
                    along,
                    raw: target,
                    direction,
                    time: prev.time,
                }
            }
            _ => State {
                low: x,
                speed: (0.0, 0.0),
                envelope: raw.magnitude,
                top_up: 0.0,
                along: direction_of(x, (0.0, 0.0)),
                raw: raw.magnitude,
                direction: direction_of(x, (0.0, 0.0)),
                time: None,
            },
        };
        self.state = Some(state);
        let (low, u, up) = (state.low, state.along, state.top_up);
        self.out = Force::new(low.0 + up * u.0, low.1 + up * u.1, raw.axes);
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::frames::Axes;

    fn f(x: f32, y: f32) -> Force {
        Force::new(x, y, Axes::Image)
    }

    #[test]
    fn a_steady_force_is_reached_at_once_and_held() {
        let mut filter = ForceFilter::new(&SmoothingOptions::default()).unwrap();
        let target = f(0.6, -0.3);
        let mut t = 0.0;
        filter.update_at(Force::zero(Axes::Image), t).unwrap();
        for i in 0..120 {
            t += 1.0 / 30.0;
            let out = filter.update_at(target, t).unwrap();
            assert!(
                out.magnitude <= target.magnitude + 1e-5,
                "frame {i}: past the target"
            );
            assert!(
                (out.fx - 0.6).abs() < 1e-3 && (out.fy + 0.3).abs() < 1e-3,
                "frame {i}: {out:?}"
            );
        }
    }

    #[test]
    fn jitter_is_reduced() {
        // A force of 0.5 with ±0.1 alternating noise: the smoothed output, once settled,
        // swings far less than the input, near the peaks (the attack follows them).
        let mut filter = ForceFilter::new(&SmoothingOptions::default()).unwrap();
        let mut outs = Vec::new();
        for i in 0..200 {
            let noise = if i % 2 == 0 { 0.1 } else { -0.1 };
            outs.push(filter.update(f(0.5 + noise, 0.0), 1.0 / 30.0).unwrap().fx);
        }
        let tail = &outs[100..];
        let (lo, hi) = tail
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi - lo < 0.4 * 0.2, "swing {}", hi - lo);
        assert!(lo >= 0.45 && hi <= 0.6 + 1e-5, "{lo}..{hi}");
    }

    /// Seconds from the step until the output is within 10% of the step from its end value,
    /// at `fps` with every `skip`-th frame missing (its time still passes).
    fn time_to_90(from: f32, to: f32, fps: f64, skip: usize) -> f64 {
        let mut filter = ForceFilter::new(&SmoothingOptions::default()).unwrap();
        let mut frame = 0usize;
        let feed = |filter: &mut ForceFilter, v: f32, frame: &mut usize| {
            *frame += 1;
            if skip > 0 && (*frame).is_multiple_of(skip) {
                return None;
            }
            let t = *frame as f64 / fps;
            Some((t, filter.update_at(f(v, 0.0), t).unwrap().fx))
        };
        for _ in 0..(2.0 * fps) as usize {
            feed(&mut filter, from, &mut frame);
        }
        let start = frame as f64 / fps;
        for _ in 0..(5.0 * fps) as usize {
            if let Some((t, out)) = feed(&mut filter, to, &mut frame)
                && (out - to).abs() <= 0.1 * (to - from).abs()
            {
                return t - start;
            }
        }
        f64::INFINITY
    }

    #[test]
    fn full_force_in_one_frame_and_a_bounded_smoothed_fall() {
        for fps in [15.0, 30.0, 60.0] {
            let period = 1.0 / fps;
            // Attack: within the first frame.
            let rise = time_to_90(0.0, 1.0, fps, 0);
            assert!(rise <= period + 1e-9, "{fps} fps: rise {rise} s");
            // Release: smoothed (more than two frames at 30 fps and up), bounded: within a
            // frame of the envelope's 0.25 s · ln 10 = 0.58 s.
            let fall = time_to_90(1.0, 0.0, fps, 0);
            assert!(
                fall <= 0.25 * 10f64.ln() + period + 1e-6,
                "{fps} fps: fall {fall} s"
            );
            assert!(
                fall >= 0.09,
                "{fps} fps: fall {fall} s is a drop, not a release"
            );
            // Measured time: skipping every third frame changes the fall by at most a frame.
            let skipped = time_to_90(1.0, 0.0, fps, 3);
            assert!(
                (skipped - fall).abs() <= 2.0 * period + 1e-9,
                "{fps} fps: {skipped} s with skipped frames, {fall} s without"
            );
        }
        // The fall takes the same time (within a frame) whatever the frame rate.
        let (a, b) = (time_to_90(1.0, 0.0, 15.0, 0), time_to_90(1.0, 0.0, 60.0, 0));
        assert!(
            (a - b).abs() <= 1.0 / 15.0 + 1e-9,
            "{a} s at 15 fps, {b} s at 60 fps"
        );
    }

    #[test]
    fn timestamps_measure_the_step() {
        let mut a = ForceFilter::new(&SmoothingOptions::default()).unwrap();
        let mut b = ForceFilter::new(&SmoothingOptions::default()).unwrap();
        // Frames 0, 1, 4 (two skipped) at 30 fps: the same as steps of 1/30 and 3/30 s.
        let forces = [f(0.2, 0.1), f(0.9, 0.0), f(0.1, -0.4)];
        let times = [0.0, 1.0 / 30.0, 4.0 / 30.0];
        let dts = [1.0 / 30.0f32, 1.0 / 30.0, 3.0 / 30.0];
        for ((&force, &t), &dt) in forces.iter().zip(&times).zip(&dts) {
            let x = a.update_at(force, t).unwrap();
            let y = b.update(force, dt).unwrap();
            assert!((x.fx - y.fx).abs() < 1e-6 && (x.fy - y.fy).abs() < 1e-6);
        }
        assert!(
            a.update_at(f(0.0, 0.0), 4.0 / 30.0).is_err(),
            "time must advance"
        );
        assert!(a.update_at(f(0.0, 0.0), f64::NAN).is_err());
    }

    #[test]
    fn a_reversal_passes_through_zero() {
        let mut filter = ForceFilter::new(&SmoothingOptions::default()).unwrap();
        let mut last = filter.update(f(0.5, 0.0), 1.0 / 30.0).unwrap();
        for i in 0..60 {
            let raw = if i < 20 { f(0.5, 0.0) } else { f(-0.5, 0.0) };
            let out = filter.update(raw, 1.0 / 30.0).unwrap();
            let jump = (out.fx - last.fx).hypot(out.fy - last.fy);
            assert!(jump <= 0.5, "frame {i}: jump {jump}");
            last = out;
        }
        assert!((last.fx + 0.5).abs() < 1e-2);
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
                release_time: f32::NAN,
                ..d
            },
            SmoothingOptions {
                attack_time: -0.1,
                ..d
            },
        ] {
            assert!(ForceFilter::new(&bad).is_err());
        }
        let mut filter = ForceFilter::new(&d).unwrap();
        let zero = Force::zero(Axes::Image);
        assert!(filter.update(zero, 0.0).is_err());
        assert!(filter.update(zero, -1.0).is_err());
        filter.update(f(1.0, 0.0), 0.1).unwrap();
        filter.reset();
        assert_eq!(filter.update(zero, 0.1).unwrap(), zero);
    }
}
