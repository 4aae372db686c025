//! The joystick's stream: one record per frame with the smoothed force, and the small datagram
//! a haptics client receives.

use std::path::PathBuf;

use crate::robot::force::Force;
use crate::robot::frames::Axes;
use crate::robot::obstacles::Units;

/// One frame of a sequence: the smoothed force the joystick renders, beside the raw one.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ForceSample {
    /// Frame number, from 0.
    pub frame: usize,
    /// The frame's file.
    pub path: PathBuf,
    /// Time of the frame in seconds from the first (its timestamp; frame / frame rate for
    /// files).
    pub t: f64,
    /// The smoothed, rate-limited force (what the joystick renders).
    pub force: Force,
    /// The frame's own force, before smoothing.
    pub raw: Force,
    /// The frame's clearance; `None` without an obstacle.
    pub clearance: Option<f32>,
    /// Units of the clearance.
    pub units: Units,
}

/// The datagram sent to a haptics client for each frame (one small JSON object).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HapticDatagram {
    /// Frame number, from 0.
    pub frame: usize,
    /// Time of the frame in seconds from the first.
    pub t: f64,
    /// First force component (forward in the base frame; image or floor +x without a
    /// heading).
    pub fx: f32,
    /// Second force component (left in the base frame; image or floor +y without a heading).
    pub fy: f32,
    /// Force magnitude.
    pub magnitude: f32,
    /// The axes of `fx` and `fy`.
    pub axes: Axes,
}

impl HapticDatagram {
    /// The datagram of a sample.
    pub fn of(sample: &ForceSample) -> Self {
        HapticDatagram {
            frame: sample.frame,
            t: sample.t,
            fx: sample.force.fx,
            fy: sample.force.fy,
            magnitude: sample.force.magnitude,
            axes: sample.force.axes,
        }
    }
}
