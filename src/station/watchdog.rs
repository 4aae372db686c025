//! The robot's half of the command link: which of the station's datagrams to obey, and the
//! robot's own watchdog, which stops it when the commands stop coming.
//!
//! [`RobotWatchdog::datagram`] takes the bytes of one UDP datagram and returns the command
//! to obey, or why it is refused ([`CommandRefusal`]):
//! * at most [`MAX_COMMAND_BYTES`] bytes, one JSON [`CommandDatagram`];
//! * `schema_version` the one this build knows ([`crate::SCHEMA_VERSION`]);
//! * `time`, `linear` and `angular` finite;
//! * `seq` above the last command obeyed (UDP may reorder or duplicate; an older command
//!   must never override a newer stop).
//!
//! A datagram with `stop: true` is obeyed as a stop whatever its velocities say (they are
//! returned as zero). [`RobotWatchdog::tick`] gives one stop (reason `watchdog`, zero
//! velocity) when the robot is moving (the last command obeyed was a drive with a nonzero
//! velocity) and no command was obeyed for the timeout; it must be called by
//! [`RobotWatchdog::next_deadline`]. Time is passed in (a [`Duration`] since the robot
//! started); the watchdog never reads a clock.
//!
//! ```
//! use std::time::Duration;
//! use wavegate::station::RobotWatchdog;
//! use wavegate::station::command::CommandReason;
//!
//! let ms = Duration::from_millis;
//! let mut robot = RobotWatchdog::new(ms(300))?;
//! let bytes = br#"{"schema_version":1,"seq":5,"time":1.0,"linear":0.2,"angular":0.0,
//!     "stop":false,"reason":"drive","assist":1.0,"operator_seq":9}"#;
//! let command = robot.datagram(bytes, ms(1000)).expect("a valid command");
//! assert_eq!(command.linear, 0.2);
//! assert!(robot.datagram(bytes, ms(1010)).is_err()); // a duplicate: not above seq 5
//! let stop = robot.tick(ms(1300)).expect("the watchdog stops the robot");
//! assert_eq!((stop.reason, stop.linear), (CommandReason::Watchdog, 0.0));
//! # Ok::<(), wavegate::Error>(())
//! ```

use std::time::Duration;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::station::command::{CommandDatagram, CommandReason};

/// The largest command datagram taken, bytes (a command is about 150).
pub const MAX_COMMAND_BYTES: usize = 1024;

/// The longest watchdog timeout taken.
const MAX_TIMEOUT: Duration = Duration::from_secs(60);

/// Why a datagram was not obeyed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum CommandRefusal {
    /// Over [`MAX_COMMAND_BYTES`].
    #[error("datagram of {len} bytes: expected one JSON command of at most {max} bytes")]
    TooLong {
        /// Its length.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// Not the JSON of a [`CommandDatagram`].
    #[error(
        "not a command ({reason}): expected a JSON object with schema_version, seq, time, \
         linear, angular, stop, reason, assist and operator_seq"
    )]
    NotJson {
        /// What the JSON parser said.
        reason: String,
    },
    /// A `schema_version` this build does not know.
    #[error("schema_version {got}: expected {expected}")]
    Schema {
        /// The version in the datagram.
        got: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// A number that is not finite (JSON carries it as a number too large for its type).
    #[error("{field} is not finite: expected a finite number")]
    NonFinite {
        /// The field.
        field: &'static str,
    },
    /// A `seq` not above the last command obeyed (reordered or duplicated on the way).
    #[error("seq {seq} is not above {last}, the last command obeyed: expected a newer command")]
    Stale {
        /// The datagram's seq.
        seq: u64,
        /// The last seq obeyed.
        last: u64,
    },
}

impl CommandRefusal {
    /// A short name of the kind of refusal (`too-long`, `not-json`, `schema`, `non-finite`,
    /// `stale`): one log line per kind is enough.
    pub fn kind(&self) -> &'static str {
        match self {
            CommandRefusal::TooLong { .. } => "too-long",
            CommandRefusal::NotJson { .. } => "not-json",
            CommandRefusal::Schema { .. } => "schema",
            CommandRefusal::NonFinite { .. } => "non-finite",
            CommandRefusal::Stale { .. } => "stale",
        }
    }
}

/// Datagrams refused, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RefusalCounts {
    /// Over [`MAX_COMMAND_BYTES`].
    pub too_long: u64,
    /// Not the JSON of a command.
    pub not_json: u64,
    /// An unknown schema version.
    pub schema: u64,
    /// A non-finite number.
    pub non_finite: u64,
    /// A `seq` not above the last obeyed.
    pub stale: u64,
}

impl RefusalCounts {
    /// Every refusal.
    pub fn total(&self) -> u64 {
        self.too_long + self.not_json + self.schema + self.non_finite + self.stale
    }
}

/// What a [`RobotWatchdog`] did so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct WatchdogCounts {
    /// Datagrams received.
    pub datagrams: u64,
    /// Drive commands obeyed.
    pub drives: u64,
    /// Stop commands obeyed (from the station).
    pub stops: u64,
    /// Stops the watchdog made (no command for the timeout while moving).
    pub watchdog_stops: u64,
    /// Datagrams refused, by kind.
    pub refused: RefusalCounts,
}

/// The robot's side of the command link (see the module docs).
#[derive(Clone, Debug)]
pub struct RobotWatchdog {
    timeout: Duration,
    last_seq: Option<u64>,
    last_command: Option<Duration>,
    moving: bool,
    counts: WatchdogCounts,
}

impl RobotWatchdog {
    /// A robot at rest that has obeyed nothing yet; `timeout` must be above zero and at
    /// most 60 s ([`Error::Parameter`] otherwise).
    pub fn new(timeout: Duration) -> Result<Self> {
        if timeout.is_zero() || timeout > MAX_TIMEOUT {
            return Err(Error::Parameter {
                name: "timeout",
                value: format!("{timeout:?}"),
                expected: "a timeout above 0 and at most 60 s",
            });
        }
        Ok(RobotWatchdog {
            timeout,
            last_seq: None,
            last_command: None,
            moving: false,
            counts: WatchdogCounts::default(),
        })
    }

    /// One datagram's bytes, received at `now`: the command to obey, or why not.
    pub fn datagram(
        &mut self,
        bytes: &[u8],
        now: Duration,
    ) -> Result<CommandDatagram, CommandRefusal> {
        self.counts.datagrams += 1;
        let result = self.check(bytes);
        let r = &mut self.counts.refused;
        match &result {
            Ok(command) => {
                self.last_seq = Some(command.seq);
                self.last_command = Some(now);
                self.moving = !command.stop && (command.linear != 0.0 || command.angular != 0.0);
                if command.stop {
                    self.counts.stops += 1;
                } else {
                    self.counts.drives += 1;
                }
            }
            Err(CommandRefusal::TooLong { .. }) => r.too_long += 1,
            Err(CommandRefusal::NotJson { .. }) => r.not_json += 1,
            Err(CommandRefusal::Schema { .. }) => r.schema += 1,
            Err(CommandRefusal::NonFinite { .. }) => r.non_finite += 1,
            Err(CommandRefusal::Stale { .. }) => r.stale += 1,
        }
        result
    }

    fn check(&self, bytes: &[u8]) -> Result<CommandDatagram, CommandRefusal> {
        if bytes.len() > MAX_COMMAND_BYTES {
            return Err(CommandRefusal::TooLong {
                len: bytes.len(),
                max: MAX_COMMAND_BYTES,
            });
        }
        let mut command: CommandDatagram =
            serde_json::from_slice(bytes).map_err(|e| CommandRefusal::NotJson {
                reason: e.to_string(),
            })?;
        if command.schema_version != crate::SCHEMA_VERSION {
            return Err(CommandRefusal::Schema {
                got: command.schema_version,
                expected: crate::SCHEMA_VERSION,
            });
        }
        for (field, finite) in [
            ("time", command.time.is_finite()),
            ("linear", command.linear.is_finite()),
            ("angular", command.angular.is_finite()),
            ("assist", command.assist.is_finite()),
        ] {
            if !finite {
                return Err(CommandRefusal::NonFinite { field });
            }
        }
        if let Some(last) = self.last_seq
            && command.seq <= last
        {
            return Err(CommandRefusal::Stale {
                seq: command.seq,
                last,
            });
        }
        if command.stop {
            // A stop is a stop, whatever velocity came with it.
            command.linear = 0.0;
            command.angular = 0.0;
        }
        Ok(command)
    }

    /// The watchdog at `now`: one stop (reason `watchdog`) when the robot is moving and no
    /// command was obeyed for the timeout. Its `seq` is the last one obeyed (so the
    /// station's next command is still above it) and its `time` is `now` in seconds, on the
    /// robot's clock.
    pub fn tick(&mut self, now: Duration) -> Option<CommandDatagram> {
        let due = self.next_deadline()?;
        if now < due {
            return None;
        }
        self.counts.watchdog_stops += 1;
        Some(self.stop(CommandReason::Watchdog, now))
    }

    /// The robot stops for good at `now` (its program ends): a stop (reason `shutdown`),
    /// made like the watchdog's.
    pub fn shutdown(&mut self, now: Duration) -> CommandDatagram {
        self.stop(CommandReason::Shutdown, now)
    }

    /// When [`RobotWatchdog::tick`] must run next: while moving, the last command's time
    /// plus the timeout; `None` at rest.
    pub fn next_deadline(&self) -> Option<Duration> {
        if !self.moving {
            return None;
        }
        let last = self.last_command?;
        Some(last.saturating_add(self.timeout))
    }

    /// Whether the last command obeyed moves the robot (and no stop came since).
    pub fn moving(&self) -> bool {
        self.moving
    }

    /// What it did so far.
    pub fn counts(&self) -> WatchdogCounts {
        self.counts
    }

    fn stop(&mut self, reason: CommandReason, now: Duration) -> CommandDatagram {
        self.moving = false;
        CommandDatagram::stop(self.last_seq.unwrap_or(0), now, reason, None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    fn command(seq: u64, linear: f32, stop: bool) -> CommandDatagram {
        CommandDatagram {
            schema_version: crate::SCHEMA_VERSION,
            seq,
            time: seq as f64 * 0.05,
            linear,
            angular: 0.0,
            stop,
            reason: if stop {
                CommandReason::Released
            } else {
                CommandReason::Drive
            },
            assist: 1.0,
            operator_seq: None,
        }
    }

    fn bytes(c: &CommandDatagram) -> Vec<u8> {
        serde_json::to_vec(c).unwrap()
    }

    #[test]
    fn bad_timeouts_are_parameter_errors() {
        assert!(matches!(
            RobotWatchdog::new(Duration::ZERO),
            Err(Error::Parameter { .. })
        ));
        assert!(RobotWatchdog::new(Duration::from_secs(61)).is_err());
        assert!(RobotWatchdog::new(ms(300)).is_ok());
    }

    #[test]
    fn commands_the_station_makes_are_obeyed_in_seq_order_only() {
        let mut w = RobotWatchdog::new(ms(300)).unwrap();
        let c = command(5, 0.2, false);
        assert_eq!(w.datagram(&bytes(&c), ms(0)), Ok(c));
        assert_eq!(
            w.datagram(&bytes(&c), ms(1)),
            Err(CommandRefusal::Stale { seq: 5, last: 5 })
        );
        assert!(w.datagram(&bytes(&command(4, 0.3, false)), ms(2)).is_err());
        // A gap is fine (UDP loses datagrams).
        assert!(w.datagram(&bytes(&command(9, 0.3, false)), ms(3)).is_ok());
        let c = w.counts();
        assert_eq!((c.datagrams, c.drives, c.refused.stale), (4, 2, 2));
    }

    #[test]
    fn the_watchdog_stops_a_moving_robot_once_after_the_timeout() {
        let mut w = RobotWatchdog::new(ms(300)).unwrap();
        assert_eq!(w.next_deadline(), None, "at rest: nothing to watch");
        assert!(w.tick(ms(10_000)).is_none());
        w.datagram(&bytes(&command(1, 0.2, false)), ms(10_000))
            .unwrap();
        assert_eq!(w.next_deadline(), Some(ms(10_300)));
        w.datagram(&bytes(&command(2, 0.2, false)), ms(10_100))
            .unwrap();
        assert!(w.tick(ms(10_399)).is_none());
        let stop = w.tick(ms(10_400)).unwrap();
        assert_eq!(
            (stop.reason, stop.stop, stop.linear, stop.angular, stop.seq),
            (CommandReason::Watchdog, true, 0.0, 0.0, 2)
        );
        assert_eq!(stop.time, 10.4);
        assert!(w.tick(ms(10_401)).is_none());
        assert!(w.tick(ms(99_999)).is_none());
        assert_eq!(w.counts().watchdog_stops, 1);
        // A station stop leaves nothing to watch; a zero-velocity drive neither.
        w.datagram(&bytes(&command(3, 0.2, false)), ms(20_000))
            .unwrap();
        w.datagram(&bytes(&command(4, 0.0, true)), ms(20_010))
            .unwrap();
        assert_eq!(w.next_deadline(), None);
        w.datagram(&bytes(&command(5, 0.0, false)), ms(20_020))
            .unwrap();
        assert_eq!(w.next_deadline(), None);
    }

    #[test]
    fn minutes_of_commands_every_50_ms_never_trip_the_watchdog() {
        let mut w = RobotWatchdog::new(ms(300)).unwrap();
        for k in 1..=2400u64 {
            let now = ms(50 * k);
            assert!(w.tick(now).is_none());
            w.datagram(&bytes(&command(k, 0.3, false)), now).unwrap();
        }
        // Then the station goes silent.
        assert!(w.tick(ms(50 * 2400 + 299)).is_none());
        assert!(w.tick(ms(50 * 2400 + 300)).is_some());
        assert_eq!(w.counts().drives, 2400);
    }

    #[test]
    fn a_stop_is_a_stop_whatever_velocity_it_carries() {
        let mut w = RobotWatchdog::new(ms(300)).unwrap();
        let mut odd = command(1, 0.4, true);
        odd.angular = 1.0;
        let obeyed = w.datagram(&bytes(&odd), ms(0)).unwrap();
        assert_eq!(
            (obeyed.linear, obeyed.angular, obeyed.stop),
            (0.0, 0.0, true)
        );
        assert!(!w.moving());
    }

    #[test]
    fn hostile_datagrams_are_refused_by_kind_and_change_nothing() {
        let mut w = RobotWatchdog::new(ms(300)).unwrap();
        w.datagram(&bytes(&command(10, 0.2, false)), ms(0)).unwrap();
        let good = String::from_utf8(bytes(&command(11, 0.2, false))).unwrap();
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (vec![b' '; MAX_COMMAND_BYTES + 1], "too-long"),
            (b"".to_vec(), "not-json"),
            (vec![0xff, 0xfe, 0x00], "not-json"),
            (b"{\"seq\":11}".to_vec(), "not-json"),
            (b"[1,2,3]".to_vec(), "not-json"),
            (
                good.replace("\"drive\"", "\"fly\"").into_bytes(),
                "not-json",
            ),
            (
                good.replace("\"seq\":11", "\"seq\":-1").into_bytes(),
                "not-json",
            ),
            (
                good.replace("\"schema_version\":1", "\"schema_version\":99")
                    .into_bytes(),
                "schema",
            ),
            (good.replace("0.2", "1e39").into_bytes(), "non-finite"),
            (bytes(&command(10, 0.2, false)), "stale"),
        ];
        for (i, (datagram, kind)) in cases.iter().enumerate() {
            let refusal = w.datagram(datagram, ms(1 + i as u64)).unwrap_err();
            assert_eq!(refusal.kind(), *kind, "{refusal}");
            // Each says what it expected.
            assert!(refusal.to_string().contains("expected"), "{refusal}");
        }
        let r = w.counts().refused;
        assert_eq!(
            (
                r.too_long,
                r.not_json,
                r.schema,
                r.non_finite,
                r.stale,
                r.total()
            ),
            (1, 6, 1, 1, 1, 10)
        );
        // The refusals did not feed the watchdog: it still runs from the command at 0.
        assert_eq!(w.next_deadline(), Some(ms(300)));
        assert_eq!(w.datagram(good.as_bytes(), ms(20)).map(|c| c.seq), Ok(11));
    }

    #[test]
    fn shutdown_is_a_stop_with_the_last_seq() {
        let mut w = RobotWatchdog::new(ms(300)).unwrap();
        assert_eq!(w.shutdown(ms(5)).seq, 0);
        w.datagram(&bytes(&command(7, 0.2, false)), ms(10)).unwrap();
        let stop = w.shutdown(ms(20));
        assert_eq!(
            (stop.reason, stop.seq, stop.linear),
            (CommandReason::Shutdown, 7, 0.0)
        );
        assert!(w.tick(ms(10_000)).is_none());
    }
}
