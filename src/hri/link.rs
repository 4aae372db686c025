//! The force while the link delivers nothing: a force the operator feels comes only from
//! frames that arrived, never from the predictor's extrapolation.
//!
//! # The rule
//! A frame that arrived (real, or concealed: most of its lines came) measures the force and
//! the link is [`LinkState::Up`]. A predicted frame (nothing of it came) measures nothing:
//! for the first [`LinkLossOptions::hold_frames`] predicted frames in a row the last
//! measured force is held ([`LinkState::Predicting`]); from the next one the link is
//! [`LinkState::Lost`] and the held force falls linearly to zero over
//! [`LinkLossOptions::decay`] of frame time, counted from the last held frame. The first
//! frame that arrives again measures afresh. Before any frame arrived, the force is zero.
//!
//! With the defaults (3 frames, 0.3 s) at 30 fps a dropout of 100 ms is bridged at full
//! force, and the force is gone 0.4 s after the last frame that arrived.

use std::time::Duration;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::robot::Force;
use crate::teleop::FrameKind;

/// Settings of the link-loss rule (see the module).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LinkLossOptions {
    /// Predicted frames in a row over which the last measured force is held. Default 3.
    pub hold_frames: usize,
    /// Frame time over which the held force then falls to zero (more than zero). Default
    /// 0.3 s.
    pub decay: Duration,
}

impl Default for LinkLossOptions {
    fn default() -> Self {
        LinkLossOptions {
            hold_frames: 3,
            decay: Duration::from_millis(300),
        }
    }
}

impl LinkLossOptions {
    /// Checks that the decay is not zero.
    pub fn validate(&self) -> Result<()> {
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
    /// Too many frames in a row predicted: the held force falls to zero.
    Lost,
}

/// The force to use for one frame, with the link's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardedForce {
    /// Measured, held, or decaying.
    pub force: Force,
    /// Up, predicting or lost.
    pub state: LinkState,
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

    /// Whether a frame of `kind` is measured (it arrived) or not (it was predicted).
    pub fn arrived(kind: FrameKind) -> bool {
        !matches!(kind, FrameKind::Predicted)
    }

    /// The force for a frame of `kind` at frame time `time`: `measured` (the force of the
    /// frame, used only when it arrived; on a predicted frame only its axes are used) or the
    /// held, decaying one.
    pub fn update(&mut self, kind: FrameKind, time: Duration, measured: Force) -> GuardedForce {
        if Self::arrived(kind) {
            self.last_measured = Some(measured);
            self.predicted_run = 0;
            self.held_until = time;
            return GuardedForce {
                force: measured,
                state: LinkState::Up,
            };
        }
        self.predicted_run += 1;
        let held = self
            .last_measured
            .unwrap_or_else(|| Force::zero(measured.axes));
        if self.predicted_run <= self.options.hold_frames {
            self.held_until = time;
            return GuardedForce {
                force: held,
                state: LinkState::Predicting,
            };
        }
        let since = time.saturating_sub(self.held_until).as_secs_f32();
        let left = (1.0 - since / self.options.decay.as_secs_f32()).clamp(0.0, 1.0);
        GuardedForce {
            force: Force::new(held.fx * left, held.fy * left, held.axes),
            state: LinkState::Lost,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Axes;

    const PERIOD: Duration = Duration::from_micros(33_333);

    fn at(frame: u32) -> Duration {
        PERIOD * frame
    }

    #[test]
    fn arrived_frames_measure_predicted_ones_hold_then_decay_to_zero() {
        let mut guard = LinkGuard::new(LinkLossOptions::default()).unwrap();
        let push = Force::new(-0.6, 0.8, Axes::Base);
        let up = guard.update(FrameKind::Real, at(0), push);
        assert_eq!((up.force, up.state), (push, LinkState::Up));
        // Three predicted frames: held at full scale.
        for k in 1..=3 {
            let g = guard.update(
                FrameKind::Predicted,
                at(k),
                Force::new(9.0, 9.0, Axes::Base),
            );
            assert_eq!(
                (g.force, g.state),
                (push, LinkState::Predicting),
                "frame {k}"
            );
        }
        // Then lost: falling linearly, never growing, zero 0.3 s after the last held frame.
        let mut last = push.magnitude;
        for k in 4..=20 {
            let g = guard.update(FrameKind::Predicted, at(k), push);
            assert_eq!(g.state, LinkState::Lost);
            assert!(
                g.force.magnitude < last || g.force.magnitude == 0.0,
                "frame {k}"
            );
            let expected = (1.0 - (k - 3) as f32 * PERIOD.as_secs_f32() / 0.3).max(0.0);
            assert!(
                (g.force.magnitude - expected).abs() < 1e-4,
                "frame {k}: {g:?}"
            );
            last = g.force.magnitude;
        }
        assert_eq!(last, 0.0);
        // The link is back: the frame measures afresh.
        let back = Force::new(0.1, 0.0, Axes::Base);
        let g = guard.update(FrameKind::Concealed { lines: 4 }, at(21), back);
        assert_eq!((g.force, g.state), (back, LinkState::Up));
    }

    #[test]
    fn nothing_measured_yet_is_no_force() {
        let mut guard = LinkGuard::new(LinkLossOptions::default()).unwrap();
        let g = guard.update(
            FrameKind::Predicted,
            at(0),
            Force::new(1.0, 0.0, Axes::Base),
        );
        assert_eq!(g.force, Force::zero(Axes::Base));
        assert_eq!(g.state, LinkState::Predicting);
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
