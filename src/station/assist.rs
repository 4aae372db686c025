//! Shared control: the force slows the commanded motion toward the nearest obstacle, to
//! zero at full-scale force, so that an operator without force feedback still feels the wall.
//!
//! The force ([`Force`]) points away from the nearest obstacles, in the robot's base frame
//! (REP 103: x forward, y left). With `u = −(fx, fy) / |f|` the unit vector toward the
//! obstacle and the robot moving along ±x,
//!
//! ```text
//! toward = max(0, sign(linear) · u.x)        (how much of the motion heads at the obstacle)
//! factor = 1 − min(|f| / max, 1) · toward     (in [0, 1])
//! linear' = linear · factor,   angular' = angular
//! ```
//!
//! so forward motion toward a wall straight ahead stops at full scale (contact, or closer
//! than the force law's full-scale distance), motion away from it is never slowed, and
//! turning is left alone (turning away must stay possible). A force in image or floor
//! axes (no heading known) is not the robot's frame: it leaves the command alone (factor 1).
//! A force that is unusable in base axes (a non-finite component, or a full scale that is
//! not a positive finite number) stops the linear motion (factor 0): nothing is known of
//! the obstacles then.

use crate::robot::{Axes, Force};

/// A command after shared control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Assisted {
    /// Forward speed after shared control, m/s.
    pub linear: f32,
    /// Turn rate, rad/s (unchanged).
    pub angular: f32,
    /// The factor applied to `linear`: 1 = untouched, 0 = motion removed.
    pub factor: f32,
}

/// Applies shared control (see the module docs) to the command `linear` (m/s forward) and
/// `angular` (rad/s counter-clockwise), given the smoothed `force` and the force law's full
/// scale `max_force`.
///
/// ```
/// use wavegate::robot::{Axes, Force};
/// use wavegate::station::assist::shared_control;
///
/// // A wall straight ahead at half scale: the force pushes back (−x).
/// let force = Force::new(-0.5, 0.0, Axes::Base);
/// let forward = shared_control(0.4, 0.3, force, 1.0);
/// assert!((forward.linear - 0.2).abs() < 1e-6);
/// assert_eq!(forward.angular, 0.3);
/// // Backing away is not slowed.
/// assert_eq!(shared_control(-0.4, 0.0, force, 1.0).factor, 1.0);
/// ```
pub fn shared_control(linear: f32, angular: f32, force: Force, max_force: f32) -> Assisted {
    let factor = factor(linear, force, max_force);
    Assisted {
        linear: linear * factor,
        angular,
        factor,
    }
}

fn factor(linear: f32, force: Force, max_force: f32) -> f32 {
    if force.axes != Axes::Base {
        return 1.0;
    }
    let usable = force.fx.is_finite()
        && force.fy.is_finite()
        && force.magnitude.is_finite()
        && max_force.is_finite()
        && max_force > 0.0;
    if !usable {
        return 0.0;
    }
    // Recomputed rather than trusting `magnitude`: a hand-built Force may disagree with it.
    let length = force.fx.hypot(force.fy);
    if length == 0.0 || linear == 0.0 || linear.is_nan() {
        return 1.0;
    }
    let toward_x = -force.fx / length;
    let toward = (linear.signum() * toward_x).max(0.0);
    let scale = (length / max_force).min(1.0);
    (1.0 - scale * toward).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn base(fx: f32, fy: f32) -> Force {
        Force::new(fx, fy, Axes::Base)
    }

    #[test]
    fn full_scale_straight_ahead_stops_forward_motion_and_keeps_the_turn() {
        let a = shared_control(0.5, -0.7, base(-1.0, 0.0), 1.0);
        assert_eq!(a.linear, 0.0);
        assert_eq!(a.factor, 0.0);
        assert_eq!(a.angular, -0.7);
        // Over full scale (a law with max 2, force at 3) is still capped at 0.
        assert_eq!(shared_control(0.5, 0.0, base(-3.0, 0.0), 2.0).factor, 0.0);
    }

    #[test]
    fn half_scale_halves_and_a_side_obstacle_does_not_slow() {
        let a = shared_control(0.4, 0.0, base(-0.5, 0.0), 1.0);
        assert!((a.factor - 0.5).abs() < 1e-6);
        assert!((a.linear - 0.2).abs() < 1e-6);
        // A wall on the left (force pushing right, −y): no x component toward it.
        assert_eq!(shared_control(0.4, 0.0, base(0.0, -1.0), 1.0).factor, 1.0);
        // A wall behind at full scale slows backing up, not going forward.
        assert_eq!(shared_control(-0.3, 0.0, base(1.0, 0.0), 1.0).linear, 0.0);
        assert_eq!(shared_control(0.3, 0.0, base(1.0, 0.0), 1.0).factor, 1.0);
        // Ahead and to the left at full scale: u = (0.6, 0.8), so 0.6 of the motion goes.
        let diagonal = shared_control(1.0, 0.0, base(-0.6, -0.8), 1.0);
        assert!((diagonal.factor - 0.4).abs() < 1e-6, "{diagonal:?}");
    }

    #[test]
    fn image_axes_leave_the_command_alone_and_an_unusable_force_stops_linear_motion() {
        let image = Force::new(-1.0, 0.0, Axes::Image);
        assert_eq!(shared_control(0.5, 0.1, image, 1.0).linear, 0.5);
        let floor = Force::new(-1.0, 0.0, Axes::Floor);
        assert_eq!(shared_control(0.5, 0.1, floor, 1.0).factor, 1.0);
        for (force, max) in [
            (base(f32::NAN, 0.0), 1.0),
            (base(f32::INFINITY, 0.0), 1.0),
            (base(-0.5, 0.0), 0.0),
            (base(-0.5, 0.0), f32::NAN),
            (base(-0.5, 0.0), -1.0),
        ] {
            let a = shared_control(0.5, 0.2, force, max);
            assert_eq!(
                (a.linear, a.angular, a.factor),
                (0.0, 0.2, 0.0),
                "{force:?} {max}"
            );
        }
        // No force at all: untouched.
        assert_eq!(
            shared_control(0.5, 0.0, Force::zero(Axes::Base), 1.0).factor,
            1.0
        );
    }

    proptest! {
        #[test]
        fn factor_is_in_0_1_and_never_speeds_up(
            linear in -2.0f32..2.0, angular in -3.0f32..3.0,
            fx in -3.0f32..3.0, fy in -3.0f32..3.0, max in 0.01f32..3.0,
        ) {
            let a = shared_control(linear, angular, base(fx, fy), max);
            prop_assert!((0.0..=1.0).contains(&a.factor), "{a:?}");
            prop_assert!(a.linear.abs() <= linear.abs(), "{a:?}");
            prop_assert!(a.linear == 0.0 || a.linear.signum() == linear.signum(), "{a:?}");
            prop_assert_eq!(a.angular, angular);
        }

        #[test]
        fn backing_away_from_an_obstacle_ahead_is_never_scaled(
            linear in -2.0f32..0.0, fx in -3.0f32..=0.0, fy in -3.0f32..3.0, max in 0.01f32..3.0,
        ) {
            // fx ≤ 0: the force pushes back, the obstacle is ahead (or beside).
            let a = shared_control(linear, 0.0, base(fx, fy), max);
            prop_assert_eq!(a.factor, 1.0);
            prop_assert_eq!(a.linear, linear);
        }

        #[test]
        fn full_scale_straight_ahead_is_zero_forward_motion(
            linear in 0.001f32..2.0, max in 0.01f32..3.0, over in 1.0f32..4.0,
        ) {
            let a = shared_control(linear, 0.0, base(-max * over, 0.0), max);
            prop_assert_eq!(a.linear, 0.0);
        }
    }
}
