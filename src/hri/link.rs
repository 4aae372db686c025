//! The force while the link delivers nothing: a force the operator feels comes only from
//! frames that arrived, never from the predictor's extrapolation.
//!
//! # The rule
//! A frame that arrived (real, or concealed with at most half its lines filled in: the HRI
//! loop decides which) measures the force and the link is [`LinkState::Up`]. Any other
//! frame measures nothing: for the first [`LinkLossOptions::hold_frames`] such frames in a
//! row the last measured force is held ([`LinkState::Predicting`]); from the next one the
//! link is [`LinkState::Lost`] and the held force falls linearly to zero, over
//! [`LinkLossOptions::decay`] of frame time counted from the last held frame or over
//! [`LinkLossOptions::fall_frames`] frames, whichever ends first. [`GuardedForce::scale`]
//! is what is left of it, for the caller to scale its smoothed output too, so that the
//! force felt reaches zero with it. The first frame that arrives again measures afresh.
//! Before any frame arrived, the force is zero.
//!
//! With the defaults (3 frames, 0.3 s, 6 frames) a dropout of 3 frames is bridged at full
//! force, and the force is zero on the 9th predicted frame in a row at most: before the
//! receiver's 10th and last ([`crate::teleop::JitterOptions::max_predicted_run`]), after
//! which no frame comes until the link is back.

use std::time::Duration;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::robot::{Axes, Force};
use crate::teleop::FrameKind;

/// Settings of the link-loss rule (see the module).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LinkLossOptions {
    /// Predicted frames in a row over which the last measured force is held. Default 3.
    pub hold_frames: usize,
    /// Frame time over which the held force then falls to zero (more than zero). Default
    /// 0.3 s.
    pub decay: Duration,
    /// Frames over which it falls to zero at the latest (at least 1), whatever the frame
    /// times say (a clock that stalls cannot hold the force). Default 6.
    pub fall_frames: usize,
}

impl Default for LinkLossOptions {
    fn default() -> Self {
        LinkLossOptions {
            hold_frames: 3,
            decay: Duration::from_millis(300),
            fall_frames: 6,
        }
    }
}

impl LinkLossOptions {
    /// Checks that the decay and the fall frames are not zero.
    pub fn validate(&self) -> Result<()> {
        if self.fall_frames == 0 {
            return Err(Error::Parameter {
                name: "link-loss fall frames",
                value: "0".into(),
                expected: "at least 1 frame",
            });
        }
        if self.decay.is_zero() {
            return Err(Error::Parameter {
                name: "link-loss decay",
                value: "0".into(),
                expected: "a time longer than zero",
            });
        }
        Ok(())
    }
}

/// The state of the link as the force sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinkState {
    /// The frame arrived (real or concealed): the force is measured on it.
    Up,
    /// Nothing of the frame arrived: the last measured force is held.
    Predicting,
    /// Too many frames in a row predicted: the held force falls to zero (`link-lost` in
    /// JSON).
    #[serde(rename = "link-lost")]
    Lost,
}

/// The force to use for one frame, with the link's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardedForce {
    /// Measured, held, or decaying.
    pub force: Force,
    /// Up, predicting or lost.
    pub state: LinkState,
    /// What is left of the held force: 1 while up or predicting, falling to 0 while lost.
    pub scale: f32,
}

/// Applies the rule of the module frame after frame.
#[derive(Clone, Debug)]
pub struct LinkGuard {
    options: LinkLossOptions,
    /// The last force measured on a frame that arrived (`None` before the first).
    last_measured: Option<Force>,
    /// Predicted frames in a row so far.
    predicted_run: usize,
    /// Frame time of the last frame that held the force at full scale.
    held_until: Duration,
}

impl LinkGuard {
    /// A guard with nothing measured yet.
    pub fn new(options: LinkLossOptions) -> Result<Self> {
        options.validate()?;
        Ok(LinkGuard {
            options,
            last_measured: None,
            predicted_run: 0,
            held_until: Duration::ZERO,
        })
    }

    /// Forgets the measured force (after a pause in the stream).
    pub fn reset(&mut self) {
        self.last_measured = None;
        self.predicted_run = 0;
        self.held_until = Duration::ZERO;
    }

    /// Whether a frame of `kind`, `height` rows high, is measured: real, or concealed with
    /// at most half its lines filled in. A frame mostly filled in is mostly the predictor's
    /// and, like a predicted one, decides nothing.
    pub fn arrived(kind: FrameKind, height: usize) -> bool {
        match kind {
            FrameKind::Real => true,
            FrameKind::Concealed { lines } => 2 * lines <= height,
            FrameKind::Predicted => false,
        }
    }

    /// The force for a frame at frame time `time`: `measured` (the force of a frame that
    /// [`arrived`](LinkGuard::arrived)) or, when `measured` is `None`, the held, decaying one
    /// in the axes of `axes`.
    pub fn update(&mut self, time: Duration, measured: Option<Force>, axes: Axes) -> GuardedForce {
        if let Some(measured) = measured {
            self.last_measured = Some(measured);
            self.predicted_run = 0;
            self.held_until = time;
            return GuardedForce {
                force: measured,
                state: LinkState::Up,
                scale: 1.0,
            };
        }
        self.predicted_run += 1;
        let held = self.last_measured.unwrap_or_else(|| Force::zero(axes));
        if self.predicted_run <= self.options.hold_frames {
            self.held_until = time;
            return GuardedForce {
                force: held,
                state: LinkState::Predicting,
                scale: 1.0,
            };
        }
        let since = time.saturating_sub(self.held_until).as_secs_f32();
        let by_time = 1.0 - since / self.options.decay.as_secs_f32();
        let fallen = self.predicted_run - self.options.hold_frames;
        let by_frames = 1.0 - fallen as f32 / self.options.fall_frames as f32;
        let left = by_time.min(by_frames).clamp(0.0, 1.0);
        GuardedForce {
            force: Force::new(held.fx * left, held.fy * left, held.axes),
            state: LinkState::Lost,
            scale: left,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: Duration = Duration::from_micros(33_333);

    fn at(frame: u32) -> Duration {
        PERIOD * frame
    }

    #[test]
    fn arrived_frames_measure_predicted_ones_hold_then_decay_to_zero() {
        let mut guard = LinkGuard::new(LinkLossOptions::default()).unwrap();
        let push = Force::new(-0.6, 0.8, Axes::Base);
        let up = guard.update(at(0), Some(push), Axes::Base);
        assert_eq!((up.force, up.state), (push, LinkState::Up));
        // Three predicted frames: held at full scale.
        for k in 1..=3 {
            let g = guard.update(at(k), None, Axes::Base);
            assert_eq!(
                (g.force, g.state),
                (push, LinkState::Predicting),
                "frame {k}"
            );
        }
        // Then lost: falling linearly, never growing, zero 0.3 s after the last held frame.
        let mut last = push.magnitude;
        for k in 4..=20 {
            let g = guard.update(at(k), None, Axes::Base);
            assert_eq!(g.state, LinkState::Lost);
            assert!(
                g.force.magnitude < last || g.force.magnitude == 0.0,
                "frame {k}"
            );
            let by_time = 1.0 - (k - 3) as f32 * PERIOD.as_secs_f32() / 0.3;
            let by_frames = 1.0 - (k - 3) as f32 / 6.0;
            let expected = by_time.min(by_frames).max(0.0);
            assert!(
                (g.force.magnitude - expected).abs() < 1e-4,
                "frame {k}: {g:?}"
            );
            last = g.force.magnitude;
        }
        assert_eq!(last, 0.0);
        // The link is back: the frame measures afresh.
        let back = Force::new(0.1, 0.0, Axes::Base);
        let g = guard.update(at(21), Some(back), Axes::Base);
        assert_eq!((g.force, g.state), (back, LinkState::Up));
    }

    #[test]
    fn a_stalled_clock_still_lets_the_force_fall_within_the_fall_frames() {
        let mut guard = LinkGuard::new(LinkLossOptions::default()).unwrap();
        let push = Force::new(1.0, 0.0, Axes::Base);
        guard.update(at(0), Some(push), Axes::Base);
        // Every predicted frame at the same time: only the frame count makes it fall.
        let last = (1..=9)
            .map(|_| guard.update(at(0), None, Axes::Base))
            .last()
            .unwrap();
        assert_eq!((last.state, last.scale), (LinkState::Lost, 0.0));
        assert_eq!(last.force.magnitude, 0.0);
    }

    #[test]
    fn nothing_measured_yet_is_no_force() {
        let mut guard = LinkGuard::new(LinkLossOptions::default()).unwrap();
        let g = guard.update(at(0), None, Axes::Base);
        assert_eq!(g.force, Force::zero(Axes::Base));
        assert_eq!(g.state, LinkState::Predicting);
    }

    #[test]
    fn a_frame_arrived_when_real_or_at_most_half_filled_in() {
        assert!(LinkGuard::arrived(FrameKind::Real, 480));
        assert!(LinkGuard::arrived(FrameKind::Concealed { lines: 240 }, 480));
        assert!(!LinkGuard::arrived(
            FrameKind::Concealed { lines: 241 },
            480
        ));
        assert!(!LinkGuard::arrived(FrameKind::Predicted, 480));
    }

    #[test]
    fn a_zero_decay_is_refused() {
        let options = LinkLossOptions {
            decay: Duration::ZERO,
            ..Default::default()
        };
        assert!(LinkGuard::new(options).is_err());
    }
}
