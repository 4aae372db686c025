//! The commands of the operator's station: what the page sends (an [`OperatorInput`]) and
//! what goes to the robot (one [`CommandDatagram`] per UDP datagram, JSON).
//!
//! Velocities are in the robot's base frame (REP 103): `linear` forward in m/s, `angular`
//! counter-clockwise seen from above in rad/s, as in `geometry_msgs/Twist`'s `linear.x`
//! and `angular.z`.

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// The operator's input as the page sends it (`{"type": "input", ...}` on the WebSocket):
/// sent when it changes and at least every 50 ms while the enable control is held.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OperatorInput {
    /// The page's own counter, increasing by one per input sent.
    pub seq: u64,
    /// Commanded forward speed, m/s (clamped to the station's `max_linear`).
    pub linear: f32,
    /// Commanded turn rate, rad/s, counter-clockwise (clamped to `max_angular`).
    pub angular: f32,
    /// Whether the enable (dead-man) control is held: nothing moves without it.
    pub enable: bool,
    /// When the page read the input: milliseconds since the Unix epoch
    /// (`performance.timeOrigin + performance.now()`), for the command latency.
    pub t: f64,
}

/// Why a command was sent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CommandReason {
    /// The operator drives (enable held).
    Drive,
    /// Stop: the operator released the enable control.
    Released,
    /// Stop: the page that drove closed or lost its connection.
    PageClosed,
    /// Stop: the page sent no input for the input timeout while driving.
    OperatorSilent,
    /// Stop: no frame arrived for the link timeout.
    LinkLost,
    /// Stop: the driving page sent an input the station refused (a non-finite velocity).
    InvalidInput,
    /// Stop: the station is shutting down (Ctrl-C, SIGTERM, end of stream).
    Shutdown,
    /// Stop: the robot's own watchdog (`teleop send --cmd-listen`): no command came for its
    /// timeout.
    Watchdog,
}

/// One velocity command to the robot: the JSON of one UDP datagram to `--cmd-to`.
///
/// ```json
/// {"schema_version":1,"seq":42,"time":12.345,"linear":0.3,"angular":0.0,
///  "stop":false,"reason":"drive","assist":0.8,"operator_seq":311}
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CommandDatagram {
    /// Pins the field names (see [`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The station's counter, increasing by one per datagram: a robot ignores a datagram
    /// whose `seq` is not above the last one it obeyed (UDP may reorder).
    pub seq: u64,
    /// Seconds since the station started.
    pub time: f64,
    /// Forward speed, m/s (after shared control); 0 in a stop.
    pub linear: f32,
    /// Turn rate, rad/s; 0 in a stop.
    pub angular: f32,
    /// True for a stop command (zero velocity).
    pub stop: bool,
    /// Why it was sent.
    pub reason: CommandReason,
    /// The factor shared control applied to the motion toward the nearest obstacle (1 = none,
    /// 0 = that motion removed; 1 with `--assist off` and in a stop).
    pub assist: f32,
    /// The operator input it answers (`None` in a stop the station decided on its own).
    pub operator_seq: Option<u64>,
}

impl CommandDatagram {
    /// A stop: zero velocity, `stop: true`, no shared control (`assist` 1), this build's
    /// schema. The station's gate and the robot's watchdog both send one; only the caller
    /// knows the `seq` and whether an operator input asked for it.
    pub fn stop(
        seq: u64,
        time: Duration,
        reason: CommandReason,
        operator_seq: Option<u64>,
    ) -> CommandDatagram {
        CommandDatagram {
            schema_version: crate::SCHEMA_VERSION,
            seq,
            time: time.as_secs_f64(),
            linear: 0.0,
            angular: 0.0,
            stop: true,
            reason,
            assist: 1.0,
            operator_seq,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stop_has_zero_velocity_and_no_assist() {
        let stop = CommandDatagram::stop(
            7,
            Duration::from_millis(1500),
            CommandReason::Released,
            Some(3),
        );
        let json = serde_json::to_string(&stop).expect("a datagram serialises");
        assert_eq!(
            json,
            format!(
                "{{\"schema_version\":{},\"seq\":7,\"time\":1.5,\"linear\":0.0,\"angular\":0.0,\
                 \"stop\":true,\"reason\":\"released\",\"assist\":1.0,\"operator_seq\":3}}",
                crate::SCHEMA_VERSION
            )
        );
    }
}
