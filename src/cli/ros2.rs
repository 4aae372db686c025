//! `--ros2`: wavegate as a ROS 2 node. `hri --ros2` is the robot-side HRI node (camera
//! images in; scan, force, person and the annotated frame out); `station --ros2` also
//! sends the operator's commands as `cmd_vel` and the force as a wrench (see
//! `station/ros2.rs`).
//!
//! The options are always there, so that `--help` documents them; a binary built without
//! the `ros2` cargo feature refuses them with the command that builds one.

// Without the `ros2` feature only the options and their checks are used.
#![cfg_attr(not(feature = "ros2"), allow(dead_code))]

use std::time::Duration;

use anyhow::bail;

/// The options every `--ros2` mode shares: where the node lives on the DDS network.
#[derive(Debug, Clone, clap::Args)]
pub struct Ros2Args {
    /// Be a ROS 2 node on DDS (needs a binary built with `--features ros2`). Every topic
    /// is in the robot's base frame (REP 103), so --heading is needed.
    #[arg(long)]
    pub ros2: bool,
    /// DDS domain, 0 to 232 (default: the ROS_DOMAIN_ID environment variable, else 0).
    #[arg(long, value_name = "N", requires = "ros2", value_parser = clap::value_parser!(u16).range(0..=232))]
    pub ros_domain_id: Option<u16>,
    /// Keep discovery and data on the loopback interface (also on with
    /// ROS_LOCALHOST_ONLY=1 or ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
    #[arg(long, requires = "ros2")]
    pub ros_localhost_only: bool,
    /// The node's name (default wavegate_hri or wavegate_station).
    #[arg(long, value_name = "NAME", requires = "ros2")]
    pub node_name: Option<String>,
    /// Frame id of the scan and the force (the robot's base frame).
    #[arg(
        long,
        value_name = "ID",
        default_value = "base_link",
        requires = "ros2"
    )]
    pub frame_id: String,
    /// Topic of the joystick force (`geometry_msgs/WrenchStamped`, reliable).
    #[arg(
        long,
        value_name = "TOPIC",
        default_value = "/wavegate/force",
        requires = "ros2"
    )]
    pub force_topic: String,
}

/// `hri --ros2`'s topics.
#[derive(Debug, Clone, clap::Args)]
pub struct HriTopics {
    /// Camera topic read (`sensor_msgs/Image`, sensor-data QoS; mono8, rgb8, bgr8, rgba8,
    /// bgra8, yuv422, yuv422_yuy2 or yuyv).
    #[arg(
        long,
        value_name = "TOPIC",
        default_value = "/camera/image_raw",
        requires = "ros2"
    )]
    pub image_topic: String,
    /// Topic of the polar scan (`sensor_msgs/LaserScan`, sensor-data QoS).
    #[arg(
        long,
        value_name = "TOPIC",
        default_value = "/wavegate/scan",
        requires = "ros2"
    )]
    pub scan_topic: String,
    /// Topic of who stands in front (`vision_msgs/Detection2DArray`, reliable: one
    /// detection for the face used, its hypothesis the staff id and score when the
    /// smoothed answer names someone, none for a stranger).
    #[arg(
        long,
        value_name = "TOPIC",
        default_value = "/wavegate/person",
        requires = "ros2"
    )]
    pub person_topic: String,
    /// Also publish each frame annotated (face, edges, force arrow) as an rgb8
    /// `sensor_msgs/Image` on this topic (sensor-data QoS), e.g. /wavegate/image.
    #[arg(long, value_name = "TOPIC", requires = "ros2")]
    pub annotated_topic: Option<String>,
    /// QoS of the scan and the annotated frame: `sensor-data` (best effort, as ROS
    /// publishes sensors) or `reliable` (for a subscriber that asks for reliable, such as
    /// an RViz display left at its default: a reliable reader never matches a best-effort
    /// writer).
    #[arg(long, value_name = "sensor-data|reliable", default_value = "sensor-data", value_parser = ["sensor-data", "reliable"], requires = "ros2")]
    pub scan_qos: String,
}

impl HriTopics {
    /// The QoS of --scan-qos.
    #[cfg(feature = "ros2")]
    pub fn scan_qos(&self) -> wavegate::ros2::node::Qos {
        match self.scan_qos.as_str() {
            "reliable" => wavegate::ros2::node::Qos::Reliable,
            _ => wavegate::ros2::node::Qos::SensorData,
        }
    }
}

/// `station --ros2`'s topic.
#[derive(Debug, Clone, clap::Args)]
pub struct StationTopics {
    /// Topic of the operator's commands (`geometry_msgs/Twist`, reliable): linear.x
    /// forward m/s, angular.z counter-clockwise rad/s; a zero twist on every stop.
    #[arg(
        long,
        value_name = "TOPIC",
        default_value = "/cmd_vel",
        requires = "ros2"
    )]
    pub cmd_vel_topic: String,
}

/// Where the node lives: the options, then ROS's environment variables.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct NodePlace {
    /// The node's name.
    #[serde(rename = "node")]
    pub name: String,
    /// The DDS domain.
    pub domain_id: u16,
    /// Loopback only.
    pub localhost_only: bool,
}

/// What `station --ros2`'s ready line says of the node.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StationNode {
    /// Where the node lives.
    #[serde(flatten)]
    pub place: NodePlace,
    /// The commands' topic.
    pub cmd_vel: String,
    /// The force's topic.
    pub force: String,
}

impl Ros2Args {
    /// The checks that need no network; `heading_given` is whether --heading was given.
    pub fn check(&self, heading_given: bool) -> anyhow::Result<()> {
        if !self.ros2 {
            return Ok(());
        }
        if !cfg!(feature = "ros2") {
            bail!(
                "--ros2: this wavegate was built without ROS 2; build one with \
                 `cargo build --release --features ros2`"
            );
        }
        if !heading_given {
            bail!(
                "--ros2 publishes in the robot's base frame (REP 103: x forward, y left): \
                 give --heading DEG, the robot's forward direction in the image"
            );
        }
        if self.frame_id.is_empty() {
            bail!("--frame-id '': expected a frame id such as base_link");
        }
        Ok(())
    }

    /// The node's place, from the options and the environment (`default_name` when no
    /// --node-name).
    pub fn place(&self, default_name: &str) -> anyhow::Result<NodePlace> {
        let domain_id = match self.ros_domain_id {
            Some(d) => d,
            None => match std::env::var("ROS_DOMAIN_ID") {
                Ok(v) if !v.trim().is_empty() => match v.trim().parse::<u16>() {
                    Ok(d) if d <= 232 => d,
                    _ => bail!("ROS_DOMAIN_ID={v:?}: expected a DDS domain from 0 to 232"),
                },
                _ => 0,
            },
        };
        let env_is = |name: &str, value: &str| {
            std::env::var(name).is_ok_and(|v| v.trim().eq_ignore_ascii_case(value))
        };
        let localhost_only = self.ros_localhost_only
            || env_is("ROS_LOCALHOST_ONLY", "1")
            || env_is("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST");
        Ok(NodePlace {
            name: self
                .node_name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            domain_id,
            localhost_only,
        })
    }
}

/// Frame times from header stamps: time since the first stamp. A stamp that does not
/// move forward (a driver that stamps nothing, or a restarted one) or jumps more than 10 s
/// counts as one nominal frame, so the force filter's time step stays positive and sane.
#[derive(Debug)]
pub struct StampClock {
    first: Option<Duration>,
    last: Duration,
    time: Duration,
    nominal: Duration,
}

impl StampClock {
    const MAX_STEP: Duration = Duration::from_secs(10);

    /// A clock whose nominal frame lasts `1 / fps` s.
    pub fn new(fps: f32) -> Self {
        let fps = if fps.is_finite() && fps > 0.0 {
            fps
        } else {
            30.0
        };
        StampClock {
            first: None,
            last: Duration::ZERO,
            time: Duration::ZERO,
            nominal: Duration::from_secs_f64(1.0 / f64::from(fps)),
        }
    }

    /// The frame's time from the start of the stream, given its stamp (`None` for a stamp
    /// that is not a time).
    pub fn time(&mut self, stamp: Option<Duration>) -> Duration {
        match (self.first, stamp) {
            (None, Some(s)) => {
                self.first = Some(s);
                self.last = s;
            }
            (None, None) => self.first = Some(Duration::ZERO),
            (Some(_), Some(s)) if s > self.last && s - self.last <= Self::MAX_STEP => {
                self.time += s - self.last;
                self.last = s;
            }
            (Some(_), s) => {
                self.time += self.nominal;
                if let Some(s) = s {
                    self.last = s;
                }
            }
        }
        self.time
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_give_times_from_the_first_and_bad_ones_a_nominal_frame() {
        let mut clock = StampClock::new(25.0);
        let at = |s: f64| Some(Duration::from_secs_f64(1000.0 + s));
        assert_eq!(clock.time(at(0.0)), Duration::ZERO);
        assert_eq!(
            clock.time(at(0.1)),
            Duration::from_secs_f64(1000.1) - Duration::from_secs(1000)
        );
        let t = clock.time(at(0.1));
        assert_eq!(
            t,
            Duration::from_secs_f64(1000.1) - Duration::from_secs(1000) + Duration::from_millis(40)
        );
        let t2 = clock.time(None);
        assert_eq!(t2, t + Duration::from_millis(40));
        let t3 = clock.time(at(500.0));
        assert_eq!(
            t3,
            t2 + Duration::from_millis(40),
            "a jump of minutes is a restart"
        );
    }
}
