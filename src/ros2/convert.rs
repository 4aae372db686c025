//! wavegate's results as ROS messages, in the robot's base frame (REP 103: x forward,
//! y left, angles counter-clockwise from forward).

use super::msg::{
    BoundingBox2D, Detection2D, Detection2DArray, Header, LaserScan, ObjectHypothesis,
    ObjectHypothesisWithPose, Point2D, Pose2D, Twist, Vector3, Wrench, WrenchStamped,
};
use crate::hri::HriFrame;
use crate::robot::{Force, PolarScan};
use crate::station::command::CommandDatagram;

/// The polar scan as a `LaserScan`: the same sectors, angles and ranges (`+inf` for a
/// sector with no return, as REP 117 asks), no intensities. `scan_time` is the time
/// between frames.
pub fn laser_scan(scan: &PolarScan, header: Header, scan_time: f32) -> LaserScan {
    LaserScan {
        header,
        angle_min: scan.angle_min,
        angle_max: scan.angle_max,
        angle_increment: scan.angle_increment,
        time_increment: 0.0,
        scan_time,
        range_min: scan.range_min,
        range_max: scan.range_max,
        ranges: scan.ranges.clone(),
        intensities: Vec::new(),
    }
}

/// The joystick force as a wrench: `force.x` forward, `force.y` left, no torque.
pub fn wrench(force: &Force, header: Header) -> WrenchStamped {
    WrenchStamped {
        header,
        wrench: Wrench {
            force: Vector3 {
                x: f64::from(force.fx),
                y: f64::from(force.fy),
                z: 0.0,
            },
            torque: Vector3::default(),
        },
    }
}

/// A command to the robot as `cmd_vel`: forward speed on `linear.x`, turn rate
/// (counter-clockwise) on `angular.z`; a stop is the zero twist.
pub fn twist(command: &CommandDatagram) -> Twist {
    let (linear, angular) = if command.stop {
        (0.0, 0.0)
    } else {
        (f64::from(command.linear), f64::from(command.angular))
    };
    Twist {
        linear: Vector3 {
            x: linear,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: angular,
        },
    }
}

/// Who stands in front as a `Detection2DArray`, in image pixels: one detection for the face
/// the loop used, with one hypothesis (class = staff id, score = match score) only when the
/// smoothed answer names someone enrolled. A stranger is a detection with no hypothesis: a
/// match below the threshold is never a name. No face, no detection.
pub fn person(frame: &HriFrame, header: Header) -> Detection2DArray {
    let detections = frame
        .face
        .iter()
        .map(|face| {
            let results = frame
                .person
                .iter()
                .map(|p| ObjectHypothesisWithPose {
                    hypothesis: ObjectHypothesis {
                        class_id: p.staff_id.to_string(),
                        score: f64::from(p.score),
                    },
                    pose: Default::default(),
                })
                .collect();
            Detection2D {
                header: header.clone(),
                results,
                bbox: BoundingBox2D {
                    center: Pose2D {
                        position: Point2D {
                            x: f64::from(face.x) + f64::from(face.width) / 2.0,
                            y: f64::from(face.y) + f64::from(face.height) / 2.0,
                        },
                        theta: 0.0,
                    },
                    size_x: f64::from(face.width),
                    size_y: f64::from(face.height),
                },
                id: String::new(),
            }
        })
        .collect();
    Detection2DArray { header, detections }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Axes;
    use crate::station::command::CommandReason;

    #[test]
    fn a_stop_is_the_zero_twist_whatever_it_carries() {
        let mut command = CommandDatagram {
            schema_version: 1,
            seq: 3,
            time: 1.0,
            linear: 0.4,
            angular: -0.5,
            stop: false,
            reason: CommandReason::Drive,
            assist: 1.0,
            operator_seq: Some(9),
        };
        let drive = twist(&command);
        assert_eq!((drive.linear.x, drive.angular.z), (0.4f32 as f64, -0.5));
        command.stop = true;
        assert_eq!(twist(&command), Twist::default());
    }

    #[test]
    fn the_force_keeps_its_base_frame_axes() {
        let w = wrench(&Force::new(0.25, -0.5, Axes::Base), Header::default());
        assert_eq!(
            w.wrench.force,
            Vector3 {
                x: 0.25,
                y: -0.5,
                z: 0.0
            }
        );
        assert_eq!(w.wrench.torque, Vector3::default());
    }
}
