//! The ROS 2 adapter (cargo feature `ros2-msg`, and `ros2` for the node): wavegate's
//! inputs and outputs as the standard ROS messages, so that a camera driver, a robot base
//! and a haptic device driver on ROS 2 talk to it with no glue code.
//!
//! It sits at the edge: it converts to and from the library's types, and no module below
//! depends on it.
//! - [`msg`]: the message types, in `.msg` field order;
//! - [`cdr`]: their encoding on DDS;
//! - [`image`]: a `sensor_msgs/Image` to a grey plane, refusing what does not add up;
//! - [`convert`]: the scan, the force, the person and the commands as messages;
//! - `node` (feature `ros2`): a node on DDS, its publishers and subscriptions.

pub mod cdr;
pub mod convert;
pub mod image;
pub mod msg;
#[cfg(feature = "ros2")]
pub mod node;

/// The ROS time of `t` (seconds and nanoseconds since the Unix epoch), as nodes stamp
/// their headers with the system clock.
pub fn stamp(t: std::time::SystemTime) -> msg::Time {
    msg::Time::from_duration(t.duration_since(std::time::UNIX_EPOCH).unwrap_or_default())
}
