//! `station --ros2`: the session's commands and force on ROS 2. Every datagram the command
//! gate sends the robot is also a `geometry_msgs/Twist` on `cmd_vel` (a stop, for any
//! reason, is the zero twist), and every frame's force a `WrenchStamped`, so a ROS robot
//! base and a ROS haptic driver need no glue.

use std::sync::Mutex;
use std::time::SystemTime;

use wavegate::plane::Plane;
use wavegate::ros2::convert;
use wavegate::ros2::msg::{Header, Twist, WrenchStamped};
use wavegate::ros2::node::{NodeSettings, Publisher, Qos, RosNode};
use wavegate::station::StationFrame;
use wavegate::station::command::{CommandDatagram, OperatorInput};
use wavegate::station::wire::PersonEvent;

use super::super::out::errln;
use super::super::ros2::{Ros2Args, StationNode, StationTopics};
use super::{SessionLog, lock};

/// The node and its two publishers.
pub(super) struct RosBridge {
    /// Kept for the publishers' sake: dropping the node leaves the DDS domain.
    _node: Mutex<RosNode>,
    cmd_vel: Publisher<Twist>,
    force: Publisher<WrenchStamped>,
    frame_id: String,
    described: StationNode,
    errors: Mutex<u64>,
}

impl RosBridge {
    /// Joins the domain and creates the publishers.
    pub(super) fn start(ros: &Ros2Args, topics: &StationTopics) -> anyhow::Result<RosBridge> {
        let place = ros.place("wavegate_station")?;
        let mut node = RosNode::new(&NodeSettings {
            name: place.name.clone(),
            domain_id: place.domain_id,
            localhost_only: place.localhost_only,
        })?;
        let cmd_vel = node.publisher(&topics.cmd_vel_topic, Qos::Reliable)?;
        let force = node.publisher(&ros.force_topic, Qos::Reliable)?;
        let described = StationNode {
            place,
            cmd_vel: cmd_vel.topic().to_string(),
            force: force.topic().to_string(),
        };
        Ok(RosBridge {
            _node: Mutex::new(node),
            cmd_vel,
            force,
            frame_id: ros.frame_id.clone(),
            described,
            errors: Mutex::new(0),
        })
    }

    /// The node, its domain and topics, for the ready line.
    pub(super) fn described(&self) -> &StationNode {
        &self.described
    }

    fn failed(&self, e: wavegate::ros2::node::Ros2Error) {
        let mut errors = lock(&self.errors);
        *errors += 1;
        if *errors <= 10 {
            errln!("wavegate station: {e}");
        }
    }
}

impl SessionLog for RosBridge {
    fn frame(&self, t: SystemTime, _grey: &Plane<u8>, state: &StationFrame) {
        let header = Header {
            stamp: wavegate::ros2::stamp(t),
            frame_id: self.frame_id.clone(),
        };
        if let Err(e) = self
            .force
            .publish(convert::wrench(&state.hri.force, header))
        {
            self.failed(e);
        }
    }

    fn command(&self, _t: SystemTime, command: &CommandDatagram) {
        if let Err(e) = self.cmd_vel.publish(convert::twist(command)) {
            self.failed(e);
        }
    }

    fn input(&self, _: SystemTime, _: &OperatorInput) {}

    fn event(&self, _: SystemTime, _: &PersonEvent) {}
}
