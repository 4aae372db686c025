//! Force feedback: the force the teleoperator feels on the joystick, from the robot's
//! clearance, by a documented repulsive law.
//!
//! The magnitude at clearance `d` (in the report's units) is, before the dead zone and cap:
//! * [`ForceLaw::Khatib`]: Khatib's repulsive potential gradient `k (1/d − 1/d0) / d²` for
//!   `d < d0` (O. Khatib, "Real-time obstacle avoidance for manipulators and mobile robots",
//!   1986), infinite at contact;
//! * [`ForceLaw::Ramp`]: the saturating linear ramp `k (d0 − d)` for `d < d0`;
//!
//! and 0 for `d ≥ d0`. Then the dead zone `z` is subtracted and the result capped:
//! `clamp(law(d) − z, 0, max)`, so that the force is zero beyond `d0`, grows as `d` falls,
//! never exceeds `max`, and is continuous in `d` (the subtraction, unlike a cut-off, leaves
//! no jump).
//!
//! # Direction
//! * [`Combine::Sectors`] (the default): the repulsion summed around the robot. Each of
//!   [`FORCE_BEARINGS`](crate::robot::FORCE_BEARINGS) sectors of 1° (fixed: the scan's K does not change the force) takes
//!   the strongest `magnitude(clearance)` of the obstacle cells seen across it, each cell
//!   seen over the angle it fills and weighted by the share of the sector it covers
//!   ([`Robot::sector_push_into`]), and pushes along the opposite of its bearing, weighted
//!   by its angular width over 2: the sum is a Riemann sum of
//!   `½ ∫ magnitude(clearance(θ)) (−cos θ, −sin θ) dθ`, so a wall filling the half-turn in
//!   front of the robot at one clearance pushes with the law's magnitude, an obstacle pushes
//!   in proportion to the angle it fills, and the vector moves continuously with the robot:
//!   across a symmetric corridor it passes through zero on the medial axis. Capped at `max`.
//! * [`Combine::Nearest`]: the nearest obstacle only, along the report's `away`. Its
//!   direction jumps where two obstacles are equally near (180° on a corridor's medial
//!   axis): which one counts is the feature transform's tie rule
//!   ([`crate::robot::distance`]).
//!
//! # Contact
//! With an obstacle touching or inside the footprint (`collision`), the force is full scale
//! (`max`), pushing: away from the nearest obstacle when it is not at the reference point;
//! else along the sectors' sum when it is at least 1% of full scale (the side the obstacle
//! lies on); else along the last direction pushed (kept in the [`ForceWorkspace`] from
//! earlier frames); else backwards (base frame) or towards the camera (image +y, floor −Y).
//!
//! The force is in the report's [`Axes`]: the robot's base frame (REP 103: x forward, y left)
//! when the robot has a heading, else the grid's axes; in the joystick's force unit, `max`
//! being full scale. A zero component is `+0.0`, never `-0.0`.

use crate::error::{Error, Result};
use crate::plane::Plane;
use crate::robot::frames::Axes;
use crate::robot::obstacles::{ObstacleReport, Robot};

/// Below this fraction of full scale, the sectors' sum gives no side at contact.
const SIDE_FRACTION: f32 = 0.01;

/// The repulsive law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ForceLaw {
    /// `k (1/d − 1/d0) / d²`: soft far away, very steep close in.
    Khatib,
    /// `k (d0 − d)`: linear in the distance.
    Ramp,
}

/// Which obstacles push (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Only the nearest obstacle, along the direction away from it (jumps where two are
    /// equally near).
    Nearest,
    /// The repulsion of every sector, weighted by its angular width (continuous).
    Sectors,
}

/// The force law's settings; distances are in the report's units (pixels or metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceOptions {
    /// The law.
    pub law: ForceLaw,
    /// The law's gain `k` (see [`ForceOptions::gain_saturating_at`] to choose it).
    pub gain: f32,
    /// Influence distance `d0`: no force at or beyond it.
    pub influence: f32,
    /// Subtracted from the law's magnitude (so that far obstacles give exactly zero without a
    /// jump), at least 0.
    pub dead_zone: f32,
    /// The largest magnitude (the joystick's full scale), positive.
    pub max: f32,
    /// Which obstacles push.
    pub combine: Combine,
}

impl Default for ForceOptions {
    /// Khatib, `d0` = 100 (pixels), full scale 1 reached at a quarter of `d0`, dead zone
    /// 0.01, every sector.
    fn default() -> Self {
        ForceOptions::for_influence(ForceLaw::Khatib, 100.0)
    }
}

impl ForceOptions {
    /// The defaults for influence distance `d0` (full scale 1 reached at `d0 / 4`, dead zone
    /// 0.01, every sector).
    pub fn for_influence(law: ForceLaw, d0: f32) -> Self {
        let mut o = ForceOptions {
            law,
            gain: 1.0,
            influence: d0,
            dead_zone: 0.01,
            max: 1.0,
            combine: Combine::Sectors,
        };
        o.gain = o.gain_saturating_at(0.25 * d0);
        o
    }

    /// The gain with which the force reaches `max` (after the dead zone) at clearance
    /// `d_full` (in `(0, d0)`); NaN when `d_full` is outside that range.
    pub fn gain_saturating_at(&self, d_full: f32) -> f32 {
        let (d0, top) = (self.influence, self.max + self.dead_zone);
        if !(d_full > 0.0 && d_full < d0) {
            return f32::NAN;
        }
        match self.law {
            ForceLaw::Khatib => top * d_full * d_full / (1.0 / d_full - 1.0 / d0),
            ForceLaw::Ramp => top / (d0 - d_full),
        }
    }

    /// Checks every setting (positive gain, influence and maximum, dead zone at least 0).
    pub fn validate(&self) -> Result<()> {
        let positive = |name, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::Parameter {
                    name,
                    value: v.to_string(),
                    expected: "a positive, finite number",
                })
            }
        };
        // The gain is often derived from the others: report their faults first.
        positive("influence distance", self.influence)?;
        positive("maximum force", self.max)?;
        if !(self.dead_zone.is_finite() && self.dead_zone >= 0.0) {
            return Err(Error::Parameter {
                name: "force dead zone",
                value: self.dead_zone.to_string(),
                expected: "a finite number of at least 0",
            });
        }
        positive("force gain", self.gain)
    }

    /// The magnitude at clearance `d` (see the module docs); 0 for NaN.
    pub fn magnitude(&self, d: f32) -> f32 {
        let d0 = self.influence;
        if d.is_nan() || d >= d0 {
            return 0.0;
        }
        let d = d.max(0.0);
        let raw = match self.law {
            ForceLaw::Khatib => {
                if d == 0.0 {
                    f32::INFINITY
                } else {
                    self.gain * (1.0 / d - 1.0 / d0) / (d * d)
                }
            }
            ForceLaw::Ramp => self.gain * (d0 - d),
        };
        (raw - self.dead_zone).clamp(0.0, self.max)
    }

    /// The force of one frame: `report` is `robot`'s measure of `mask` (the grid's obstacle
    /// mask); `ws` keeps the sector buffer and the last direction pushed (see the module
    /// docs). Allocates nothing once `ws` has grown.
    pub fn force_into(
        &self,
        report: &ObstacleReport,
        robot: &Robot,
        mask: &Plane<u8>,
        ws: &mut ForceWorkspace,
    ) -> Force {
        let axes = robot.axes().axes;
        // The sum around the robot: the force with `Sectors`, the side of the obstacles at
        // contact; `Nearest` away from contact does not need it.
        let (mut sx, mut sy) = (0.0f32, 0.0f32);
        if self.combine == Combine::Sectors || report.collision {
            robot.sector_push_into(mask, |c| self.magnitude(c), &mut ws.push);
            let weight = 0.5 * std::f32::consts::TAU / ws.push.len().max(1) as f32;
            for (&m, &(cos, sin)) in ws.push.iter().zip(robot.force_directions()) {
                if m > 0.0 {
                    sx -= weight * m * cos;
                    sy -= weight * m * sin;
                }
            }
        }
        let (fx, fy) = match self.combine {
            Combine::Nearest => match (report.clearance, report.away) {
                (Some(d), Some(away)) => {
                    let m = self.magnitude(d);
                    (m * away.x, m * away.y)
                }
                _ => (0.0, 0.0),
            },
            Combine::Sectors => {
                let n = sx.hypot(sy);
                let scale = if n > self.max { self.max / n } else { 1.0 };
                (sx * scale, sy * scale)
            }
        };
        if !report.collision {
            let n = fx.hypot(fy);
            if n > 0.0 {
                ws.last_direction = Some((fx / n, fy / n));
            }
            return Force::new(fx, fy, axes);
        }
        // Contact: full scale, in the first direction that says which way is away.
        let side = sx.hypot(sy);
        let direction = if let Some(a) = report.away {
            (a.x, a.y)
        } else if side >= SIDE_FRACTION * self.max {
            (sx / side, sy / side)
        } else if let Some(d) = ws.last_direction {
            d
        } else {
            robot.axes().backwards()
        };
        ws.last_direction = Some(direction);
        Force::new(self.max * direction.0, self.max * direction.1, axes)
    }
}

/// What [`ForceOptions::force_into`] keeps from frame to frame: the per-sector repulsion
/// buffer and the last direction pushed (for contact).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForceWorkspace {
    push: Vec<f32>,
    last_direction: Option<(f32, f32)>,
}

impl ForceWorkspace {
    /// An empty workspace, with no direction pushed yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The unit direction of the last nonzero force, in the force's axes.
    pub fn last_direction(&self) -> Option<(f32, f32)> {
        self.last_direction
    }

    /// Forgets the last direction (for example when the robot was moved by hand).
    pub fn forget_direction(&mut self) {
        self.last_direction = None;
    }
}

/// A force on the joystick.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Force {
    /// First component: forward in the base frame (image or floor +x without a heading).
    pub fx: f32,
    /// Second component: left in the base frame (image +y, that is down, or floor +Y
    /// without a heading).
    pub fy: f32,
    /// Length of `(fx, fy)`.
    pub magnitude: f32,
    /// The axes of `fx` and `fy`.
    pub axes: Axes,
}

impl Force {
    /// The force `(fx, fy)` in `axes`, with its magnitude; a zero component is stored as
    /// `+0.0` (so that nothing prints `-0`).
    pub fn new(fx: f32, fy: f32, axes: Axes) -> Self {
        // `-0.0 + 0.0` is `+0.0`; every other value is unchanged.
        let (fx, fy) = (fx + 0.0, fy + 0.0);
        Force {
            fx,
            fy,
            magnitude: fx.hypot(fy),
            axes,
        }
    }

    /// No force, in `axes`.
    pub fn zero(axes: Axes) -> Self {
        Force::new(0.0, 0.0, axes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn options(law: ForceLaw, d0: f32, dead: f32, max: f32) -> ForceOptions {
        let mut o = ForceOptions {
            law,
            gain: 1.0,
            influence: d0,
            dead_zone: dead,
            max,
            combine: Combine::Nearest,
        };
        o.gain = o.gain_saturating_at(0.25 * d0);
        o
    }

    fn law() -> impl Strategy<Value = ForceLaw> {
        prop_oneof![Just(ForceLaw::Khatib), Just(ForceLaw::Ramp)]
    }

    proptest! {
        #[test]
        fn zero_beyond_influence(l in law(), d0 in 0.1f32..500.0, extra in 0.0f32..1000.0,
                                 dead in 0.0f32..0.5, max in 0.1f32..10.0) {
            let o = options(l, d0, dead, max);
            prop_assert_eq!(o.magnitude(d0 + extra), 0.0);
        }

        #[test]
        fn monotone_and_bounded(l in law(), d0 in 0.1f32..500.0, a in 0.0f32..1.2, b in 0.0f32..1.2,
                                dead in 0.0f32..0.5, max in 0.1f32..10.0) {
            let o = options(l, d0, dead, max);
            let (near, far) = (a.min(b) * d0, a.max(b) * d0);
            let (mn, mf) = (o.magnitude(near), o.magnitude(far));
            prop_assert!(mn >= mf, "{} at {} < {} at {}", mn, near, mf, far);
            prop_assert!((0.0..=max).contains(&mn) && (0.0..=max).contains(&mf));
        }

        #[test]
        fn continuous(l in law(), d0 in 1.0f32..500.0, t in 0.001f32..1.5,
                      dead in 0.0f32..0.5, max in 0.1f32..10.0) {
            // Within a steepness bound: the largest slope below the cap is at d0 / 4 (the
            // cap) for Khatib, k everywhere for the ramp; a step of 1e-4 · d0 changes the
            // magnitude by at most that slope times the step.
            let o = options(l, d0, dead, max);
            let h = 1e-4 * d0;
            let d = t * d0;
            let slope = match l {
                ForceLaw::Khatib => {
                    let s = 0.25 * d0;
                    o.gain * (3.0 / s.powi(4) - 2.0 / (d0 * s.powi(3)))
                }
                ForceLaw::Ramp => o.gain,
            };
            let jump = (o.magnitude(d) - o.magnitude(d + h)).abs();
            prop_assert!(jump <= slope * h * 1.01 + 1e-5 * max, "jump {} at {}", jump, d);
        }
    }

    #[test]
    fn saturation_point_and_contact() {
        for l in [ForceLaw::Khatib, ForceLaw::Ramp] {
            let o = options(l, 80.0, 0.05, 2.0);
            assert!((o.magnitude(20.0) - 2.0).abs() < 1e-4, "{l:?}");
            assert!(o.magnitude(21.0) < 2.0);
            assert_eq!(o.magnitude(0.0), 2.0);
            assert_eq!(o.magnitude(-3.0), 2.0);
            assert_eq!(o.magnitude(f32::NAN), 0.0);
            assert!(o.magnitude(79.0) < 0.05);
        }
        // The Khatib formula itself, without cap or dead zone.
        let o = ForceOptions {
            law: ForceLaw::Khatib,
            gain: 3.0,
            influence: 10.0,
            dead_zone: 0.0,
            max: 1e9,
            combine: Combine::Nearest,
        };
        assert!((o.magnitude(2.0) - 3.0 * (0.5 - 0.1) / 4.0).abs() < 1e-6);
    }

    #[test]
    fn bad_options_are_refused() {
        let good = ForceOptions::default();
        good.validate().unwrap();
        for bad in [
            ForceOptions { gain: 0.0, ..good },
            ForceOptions {
                influence: -1.0,
                ..good
            },
            ForceOptions { max: 0.0, ..good },
            ForceOptions {
                dead_zone: -0.1,
                ..good
            },
            ForceOptions {
                gain: f32::NAN,
                ..good
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}

#[cfg(test)]
mod direction_tests {
    //! The force's direction: continuity across a corridor, independence of K, contact.
    use super::*;
    use crate::robot::footprint::{Footprint, Point};
    use crate::robot::frames::Heading;
    use crate::robot::obstacles::RobotOptions;
    use crate::robot::step::{
        ObstacleReading, ObstacleStep, ObstacleStepOptions, ObstacleWorkspace,
    };

    /// The ramp law (linear: its slope is the gain), d0 = `d0` px, full scale at d0 / 4.
    fn ramp(d0: f32, combine: Combine) -> ForceOptions {
        ForceOptions {
            combine,
            ..ForceOptions::for_influence(ForceLaw::Ramp, d0)
        }
    }

    fn force_with(
        footprint: &Footprint,
        mask: &Plane<u8>,
        force: ForceOptions,
        robot: RobotOptions,
        ws: &mut ObstacleWorkspace,
    ) -> ObstacleReading {
        let options = ObstacleStepOptions {
            force,
            robot,
            ..Default::default()
        };
        let step = ObstacleStep::new(footprint, mask.width(), mask.height(), None, &options)
            .expect("a valid step");
        let strength = Plane::filled(mask.width(), mask.height(), 100.0f32);
        let mut out = ObstacleReading::new();
        step.from_binary_into(mask, &strength, ws, &mut out)
            .expect("a valid frame");
        out
    }

    fn force_of(footprint: &Footprint, mask: &Plane<u8>, force: ForceOptions, k: usize) -> Force {
        let robot = RobotOptions {
            sectors: k,
            ..Default::default()
        };
        force_with(footprint, mask, force, robot, &mut ObstacleWorkspace::new()).force
    }

    /// Walls at x = 30 and x = 70 (the medial axis at x = 50), 121 rows.
    fn corridor() -> Plane<u8> {
        Plane::from_fn(101, 121, |x, _| u8::from(x == 30 || x == 70) * 255)
    }

    /// The largest change of the force between steps of `h` px along y = 60 from x = 40 to
    /// 60, across the corridor.
    fn largest_jump(options: ForceOptions, h: f32) -> (f32, f32) {
        let mask = corridor();
        let (mut worst, mut at, mut prev) = (0.0f32, 0.0f32, None::<Force>);
        let mut x = 40.0f32;
        while x <= 60.0 {
            let f = force_of(&Footprint::Point(Point::new(x, 60.0)), &mask, options, 16);
            if let Some(p) = prev {
                let jump = (f.fx - p.fx).hypot(f.fy - p.fy);
                if jump > worst {
                    (worst, at) = (jump, x);
                }
            }
            prev = Some(f);
            x += h;
        }
        (worst, at)
    }

    #[test]
    fn the_default_force_is_lipschitz_across_a_symmetric_corridor() {
        let options = ForceOptions::for_influence(ForceLaw::Ramp, 40.0);
        assert_eq!(
            options.combine,
            Combine::Sectors,
            "the continuous combination is the default"
        );
        // The two walls' laws change by at most gain · h each per step of h; allow the
        // sectors' reweighting as much again.
        let h = 0.5;
        let bound = 2.0 * 2.0 * options.gain * h;
        let (jump, at) = largest_jump(options, h);
        assert!(jump <= bound, "jump {jump} at x = {at}, bound {bound}");
        // On the medial axis the two walls cancel.
        let mid = force_of(
            &Footprint::Point(Point::new(50.0, 60.0)),
            &corridor(),
            options,
            16,
        );
        assert!(mid.magnitude < 1e-4, "{mid:?}");
        // The nearest-only law flips there (documented): its jump is the whole force twice.
        let nearest = ramp(40.0, Combine::Nearest);
        let (jump, at) = largest_jump(nearest, h);
        assert!(
            jump > 1.0 && (49.0..=51.0).contains(&at),
            "nearest: {jump} at {at}"
        );
    }

    #[test]
    fn sixteen_and_thirty_two_sectors_agree_within_five_percent() {
        let corner = Plane::from_fn(101, 121, |x, y| u8::from(x == 80 || y == 20) * 255);
        let wall = Plane::from_fn(101, 121, |x, _| u8::from(x == 80) * 255);
        for (name, mask, at, d0) in [
            ("wall at 70 px", &wall, Point::new(10.0, 60.0), 100.0),
            ("wall at 70 px d0 200", &wall, Point::new(10.0, 60.0), 200.0),
            ("wall at 20 px", &wall, Point::new(60.0, 60.0), 100.0),
            ("wall at 40 px", &wall, Point::new(40.0, 60.0), 100.0),
            ("corner", &corner, Point::new(20.0, 90.0), 100.0),
            (
                "corridor, off axis",
                &corridor(),
                Point::new(44.0, 60.0),
                40.0,
            ),
        ] {
            let options = ramp(d0, Combine::Sectors);
            let fp = Footprint::Point(at);
            let (a, b) = (
                force_of(&fp, mask, options, 16),
                force_of(&fp, mask, options, 32),
            );
            assert!(
                a.magnitude > 0.05 && a.magnitude < options.max,
                "{name}: {a:?} saturated or zero"
            );
            let diff = (a.fx - b.fx).hypot(a.fy - b.fy) / a.magnitude.max(b.magnitude);
            assert!(diff <= 0.05, "{name}: K=16 {a:?}, K=32 {b:?}: {diff}");
        }
    }

    #[test]
    fn contact_pushes_at_full_scale_away_from_the_obstacle() {
        // A wall along x = 50, and a short segment ending at (50, 60).
        let wall = Plane::from_fn(101, 121, |x, _| u8::from(x == 50) * 255);
        let segment = Plane::from_fn(101, 121, |x, y| u8::from(x == 50 && y <= 60) * 255);
        let khatib = ForceOptions::for_influence(ForceLaw::Khatib, 40.0);
        for law in [khatib, ramp(40.0, Combine::Sectors)] {
            for combine in [Combine::Nearest, Combine::Sectors] {
                let options = ForceOptions { combine, ..law };
                let name = format!("{:?} {combine:?}", law.law);
                // A circle straddling the wall, its centre left of it: full scale, to the left.
                let circle = Footprint::Circle {
                    centre: Point::new(47.0, 60.0),
                    radius: 5.0,
                };
                let f = force_of(&circle, &wall, options, 16);
                assert!(
                    (f.magnitude - 1.0).abs() < 1e-5 && f.fx < -0.99,
                    "{name}: {f:?}"
                );
                // On the end of a segment (the obstacle at the reference point): away from the
                // segment's side, downwards.
                let end = Footprint::Point(Point::new(50.0, 60.0));
                let f = force_of(&end, &segment, options, 16);
                assert!(
                    (f.magnitude - 1.0).abs() < 1e-5 && f.fy > 0.9,
                    "{name}: {f:?}"
                );
                // On a straight wall through the reference point, both sides alike: the last
                // direction pushed (here: from a frame left of the wall), ...
                let mut ws = ObstacleWorkspace::new();
                let left = Footprint::Point(Point::new(40.0, 60.0));
                let robot = RobotOptions::default();
                let before = force_with(&left, &wall, options, robot, &mut ws).force;
                assert!(before.fx < 0.0, "{name}: {before:?}");
                let on = Footprint::Point(Point::new(50.0, 60.0));
                let f = force_with(&on, &wall, options, robot, &mut ws).force;
                assert!(
                    (f.magnitude - 1.0).abs() < 1e-5 && f.fx < -0.99,
                    "{name}: {f:?}"
                );
                // ... and without any: backwards (towards the camera, image +y).
                let f = force_of(&on, &wall, options, 16);
                assert!(
                    (f.magnitude - 1.0).abs() < 1e-5 && f.fy > 0.99,
                    "{name}: {f:?}"
                );
                // With a heading facing up the image, backwards is the base frame's −x.
                let facing_up = RobotOptions {
                    heading: Some(Heading::from_degrees(90.0).unwrap()),
                    ..RobotOptions::default()
                };
                let f = force_with(
                    &on,
                    &wall,
                    options,
                    facing_up,
                    &mut ObstacleWorkspace::new(),
                )
                .force;
                assert_eq!(f.axes, Axes::Base);
                assert!((f.fx + 1.0).abs() < 1e-5, "{name}: {f:?}");
            }
        }
    }

    #[test]
    fn a_zero_force_has_no_negative_zero() {
        // The wall is beyond d0 and left of the robot: `away` is (1, 0)... and right of it:
        // (−1, 0), so 0 · (−1) would be −0.
        let wall = Plane::from_fn(300, 20, |x, _| u8::from(x == 299) * 255);
        for combine in [Combine::Nearest, Combine::Sectors] {
            let f = force_of(
                &Footprint::Point(Point::new(5.0, 10.0)),
                &wall,
                ForceOptions {
                    combine,
                    ..ForceOptions::default()
                },
                16,
            );
            assert_eq!(f.magnitude, 0.0);
            let json = serde_json::to_string(&f).unwrap();
            assert!(!json.contains("-0"), "{combine:?}: {json}");
        }
        assert!(Force::new(-0.0, -0.0, Axes::Image).fx.is_sign_positive());
    }
}

#[cfg(test)]
mod integral_tests {
    use super::*;
    use crate::robot::footprint::{Footprint, Point};
    use crate::robot::step::{
        ObstacleReading, ObstacleStep, ObstacleStepOptions, ObstacleWorkspace,
    };

    /// Slow obvious reference: `½ ∫ m(d / cos θ) cos θ dθ` in fine steps, for a point robot
    /// `d` from an infinite straight wall (the push is along the wall's normal).
    fn wall_integral(options: &ForceOptions, d: f32) -> f32 {
        let n = 200_000;
        let step = std::f64::consts::PI / n as f64;
        let mut sum = 0.0f64;
        for i in 0..n {
            let theta = -std::f64::consts::FRAC_PI_2 + (i as f64 + 0.5) * step;
            let c = theta.cos();
            sum += f64::from(options.magnitude((f64::from(d) / c) as f32)) * c * step;
        }
        (0.5 * sum).min(f64::from(options.max)) as f32
    }

    #[test]
    fn the_sector_sum_is_the_integral_of_the_law_around_the_robot() {
        // A wall at x = 100, 241 rows: within d0 it spans every bearing that reaches it.
        let mask = Plane::from_fn(121, 241, |x, _| u8::from(x == 100) * 255);
        let strength = Plane::filled(121, 241, 100.0f32);
        for law in [ForceLaw::Ramp, ForceLaw::Khatib] {
            for d in [15.0f32, 30.0, 45.0] {
                let options = ForceOptions::for_influence(law, 60.0);
                let step_options = ObstacleStepOptions {
                    force: options,
                    ..Default::default()
                };
                let fp = Footprint::Point(Point::new(100.0 - d, 120.0));
                let step = ObstacleStep::new(&fp, 121, 241, None, &step_options).unwrap();
                let (mut ws, mut out) = (ObstacleWorkspace::new(), ObstacleReading::new());
                step.from_binary_into(&mask, &strength, &mut ws, &mut out)
                    .unwrap();
                let want = wall_integral(&options, d);
                let got = -out.force.fx;
                assert!(
                    (got - want).abs() <= 0.03 * want + 1e-3,
                    "{law:?} at {d} px: {got}, integral {want}"
                );
                assert!(out.force.fy.abs() <= 1e-3, "{:?}", out.force);
            }
        }
    }
}
