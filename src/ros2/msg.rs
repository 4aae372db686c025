//! The ROS 2 messages wavegate reads and writes, as serde types in the field order of their
//! `.msg` definitions (ROS 2 Humble and later; `vision_msgs` 4): serialised by CDR (see
//! [`super::cdr`]) they are byte for byte what an `rclcpp` or `rclpy` node sends.
//!
//! Each type names its ROS interface ([`RosMessage`]); DDS matches topics by that name
//! (`sensor_msgs::msg::dds_::LaserScan_`), so a wrong name is a silent "no match".

use serde::{Deserialize, Serialize};

/// A ROS 2 message type: its package and name (`sensor_msgs`, `LaserScan`).
pub trait RosMessage: Serialize + for<'de> Deserialize<'de> {
    /// The interface package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// The message name in the package, e.g. `LaserScan`.
    const NAME: &'static str;

    /// The DDS type name ROS 2's middleware registers: `sensor_msgs::msg::dds_::LaserScan_`.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

macro_rules! ros_message {
    ($ty:ident, $package:literal, $name:literal) => {
        impl RosMessage for $ty {
            const PACKAGE: &'static str = $package;
            const NAME: &'static str = $name;
        }
    };
}

/// `builtin_interfaces/Time`: seconds and nanoseconds since the clock's epoch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// `int32 sec`
    pub sec: i32,
    /// `uint32 nanosec` (below 10⁹).
    pub nanosec: u32,
}

impl Time {
    /// The time `d` after the epoch (saturating at `i32::MAX` seconds, the year 2038).
    pub fn from_duration(d: std::time::Duration) -> Self {
        Time {
            sec: i32::try_from(d.as_secs()).unwrap_or(i32::MAX),
            nanosec: d.subsec_nanos(),
        }
    }

    /// The time since the epoch as a duration (`None` before it, or with nanoseconds
    /// ≥ 10⁹, which no valid stamp has).
    pub fn to_duration(self) -> Option<std::time::Duration> {
        let sec = u64::try_from(self.sec).ok()?;
        (self.nanosec < 1_000_000_000).then(|| std::time::Duration::new(sec, self.nanosec))
    }
}

/// `std_msgs/Header`: when the data was taken and in which coordinate frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// `builtin_interfaces/Time stamp`
    pub stamp: Time,
    /// `string frame_id`
    pub frame_id: String,
}
ros_message!(Header, "std_msgs", "Header");

/// `sensor_msgs/Image`: an uncompressed image, rows of `step` bytes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// `std_msgs/Header header`
    pub header: Header,
    /// `uint32 height` (rows).
    pub height: u32,
    /// `uint32 width` (columns).
    pub width: u32,
    /// `string encoding`: `mono8`, `rgb8`, `bgr8`, `yuv422`, ...
    pub encoding: String,
    /// `uint8 is_bigendian`
    pub is_bigendian: u8,
    /// `uint32 step`: bytes per row.
    pub step: u32,
    /// `uint8[] data`: `step × height` bytes (one copy, not a byte at a time).
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}
ros_message!(Image, "sensor_msgs", "Image");

/// `sensor_msgs/LaserScan`: ranges at equal angles (REP 117: `+inf` for no return).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    /// `std_msgs/Header header`
    pub header: Header,
    /// `float32 angle_min` (rad)
    pub angle_min: f32,
    /// `float32 angle_max` (rad)
    pub angle_max: f32,
    /// `float32 angle_increment` (rad)
    pub angle_increment: f32,
    /// `float32 time_increment` (s between measurements; 0 for a camera)
    pub time_increment: f32,
    /// `float32 scan_time` (s between scans)
    pub scan_time: f32,
    /// `float32 range_min` (m)
    pub range_min: f32,
    /// `float32 range_max` (m)
    pub range_max: f32,
    /// `float32[] ranges` (m)
    pub ranges: Vec<f32>,
    /// `float32[] intensities` (empty: a camera has none)
    pub intensities: Vec<f32>,
}
ros_message!(LaserScan, "sensor_msgs", "LaserScan");

/// `geometry_msgs/Vector3`
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// `float64 x`
    pub x: f64,
    /// `float64 y`
    pub y: f64,
    /// `float64 z`
    pub z: f64,
}
ros_message!(Vector3, "geometry_msgs", "Vector3");

/// `geometry_msgs/Twist`: velocity, linear (m/s) and angular (rad/s), in the base frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// `Vector3 linear`
    pub linear: Vector3,
    /// `Vector3 angular`
    pub angular: Vector3,
}
ros_message!(Twist, "geometry_msgs", "Twist");

/// `geometry_msgs/Wrench`: force and torque.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// `Vector3 force`
    pub force: Vector3,
    /// `Vector3 torque`
    pub torque: Vector3,
}
ros_message!(Wrench, "geometry_msgs", "Wrench");

/// `geometry_msgs/WrenchStamped`
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// `std_msgs/Header header`
    pub header: Header,
    /// `Wrench wrench`
    pub wrench: Wrench,
}
ros_message!(WrenchStamped, "geometry_msgs", "WrenchStamped");

/// `geometry_msgs/Point`
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// `float64 x`
    pub x: f64,
    /// `float64 y`
    pub y: f64,
    /// `float64 z`
    pub z: f64,
}

/// `geometry_msgs/Quaternion` (the identity is `w = 1`, as the `.msg` default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// `float64 x`
    pub x: f64,
    /// `float64 y`
    pub y: f64,
    /// `float64 z`
    pub z: f64,
    /// `float64 w`
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/Pose`
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// `Point position`
    pub position: Point,
    /// `Quaternion orientation`
    pub orientation: Quaternion,
}

/// `geometry_msgs/PoseWithCovariance`
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// `Pose pose`
    pub pose: Pose,
    /// `float64[36] covariance` (a fixed array: no length on the wire).
    #[serde(with = "fixed_36")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        PoseWithCovariance {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `vision_msgs/ObjectHypothesis`: a class and its score.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObjectHypothesis {
    /// `string class_id`: here the staff id.
    pub class_id: String,
    /// `float64 score`: here the match score.
    pub score: f64,
}

/// `vision_msgs/ObjectHypothesisWithPose`
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ObjectHypothesisWithPose {
    /// `ObjectHypothesis hypothesis`
    pub hypothesis: ObjectHypothesis,
    /// `geometry_msgs/PoseWithCovariance pose` (unused by a 2-D face: identity, zero
    /// covariance).
    pub pose: PoseWithCovariance,
}

/// `vision_msgs/Point2D`
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point2D {
    /// `float64 x`
    pub x: f64,
    /// `float64 y`
    pub y: f64,
}

/// `vision_msgs/Pose2D`
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2D {
    /// `Point2D position`
    pub position: Point2D,
    /// `float64 theta`
    pub theta: f64,
}

/// `vision_msgs/BoundingBox2D`: a box by its centre and size, in pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox2D {
    /// `vision_msgs/Pose2D center`
    pub center: Pose2D,
    /// `float64 size_x`
    pub size_x: f64,
    /// `float64 size_y`
    pub size_y: f64,
}

/// `vision_msgs/Detection2D`
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Detection2D {
    /// `std_msgs/Header header`
    pub header: Header,
    /// `ObjectHypothesisWithPose[] results`
    pub results: Vec<ObjectHypothesisWithPose>,
    /// `BoundingBox2D bbox`
    pub bbox: BoundingBox2D,
    /// `string id`
    pub id: String,
}

/// `vision_msgs/Detection2DArray`
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Detection2DArray {
    /// `std_msgs/Header header`
    pub header: Header,
    /// `Detection2D[] detections`
    pub detections: Vec<Detection2D>,
}
ros_message!(Detection2DArray, "vision_msgs", "Detection2DArray");

/// `float64[36]` as CDR writes a fixed array: 36 values, no length (serde's own arrays
/// stop at 32).
mod fixed_36 {
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeTuple;
    use serde::{Deserializer, Serializer};

    pub(super) fn serialize<S: Serializer>(v: &[f64; 36], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for x in v {
            t.serialize_element(x)?;
        }
        t.end()
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 36], D::Error> {
        struct Fixed;
        impl<'de> Visitor<'de> for Fixed {
            type Value = [f64; 36];
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("36 float64 values")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; 36], A::Error> {
                let mut v = [0.0; 36];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = seq
                        .next_element()?
                        .ok_or_else(|| A::Error::invalid_length(k, &self))?;
                }
                Ok(v)
            }
        }
        d.deserialize_tuple(36, Fixed)
    }
}
