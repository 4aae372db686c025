//! The station's command half: the operators' inputs from the pages in, the datagrams for
//! the robot out, under the product's safety rules.
//!
//! [`CommandGate`] is fed events with the time (a [`Duration`] since the station started;
//! it never reads a clock) and answers each with at most one [`CommandDatagram`] to send:
//!
//! * **Dead man.** A drive command goes out only for an input with the enable control held
//!   (`input.enable`) while the link is up.
//! * **One driver.** The first page to *press* enable while no page drives takes control;
//!   the other pages' inputs are ignored (counted) until that page releases or closes.
//!   A press is an enable held after the same page showed it released: a page's first input
//!   must show enable released (the page sends its state at rest when it connects), so a
//!   page that opens with the control already held — a reconnection while a key or button
//!   is down — does not drive until it is released and pressed again.
//! * **Limits.** Velocities are clamped to `max_linear` and `max_angular`; a non-finite one
//!   is refused (and stops the robot, reason `invalid-input`, if that page was driving).
//!   An input whose `seq` is not above the page's last one is ignored (stale or replayed).
//! * **Stops.** Enable released → one stop `released`; the driving page closed →
//!   `page-closed`; no input from the driving page for `input_timeout` → `operator-silent`;
//!   no frame arrived for `link_timeout` → `link-lost` (before the first frame ever the link
//!   counts as down, so nobody drives blind); [`CommandGate::shutdown`] → `shutdown`. A stop
//!   is sent at once and then nothing until the operator drives again.
//! * **Re-arm.** After a safety stop (`operator-silent`, `link-lost`, `page-closed`,
//!   `invalid-input`) motion resumes only after enable is released and pressed again: a
//!   held enable does not restart the robot when the link comes back. An enable held while
//!   the link is down, or while another page drives, also needs a fresh press.
//! * **Shared control.** With `assist` on, each drive's linear speed goes through
//!   [`shared_control`] with the force of the last frame (`assist` in the datagram is the
//!   factor applied).
//! * **Datagrams.** `seq` increases by one per datagram from `first_seq`, `time` is the
//!   event's time in seconds, `schema_version` is [`crate::SCHEMA_VERSION`], and
//!   `operator_seq` is the input's `seq` for a drive and for a stop that answers an input
//!   (`released`, `invalid-input`).
//!
//! The watchdogs run in [`CommandGate::tick`], which must be called by
//! [`CommandGate::next_deadline`]; the event methods also check the driving page's own
//! deadlines, so a late tick never lets an expired driver go on. A frame that arrives
//! after the link's deadline passed without a tick does not hide the loss: the stop is
//! kept and the next tick (due at once) sends it.
//!
//! ```
//! use std::time::Duration;
//! use wavegate::robot::{Axes, Force};
//! use wavegate::station::command::{CommandReason, OperatorInput};
//! use wavegate::station::{CommandGate, GateOptions};
//!
//! let ms = Duration::from_millis;
//! let mut gate = CommandGate::new(GateOptions::default())?;
//! let input = |seq, enable| OperatorInput { seq, linear: 0.3, angular: 0.0, enable, t: 0.0 };
//! gate.frame_arrived(ms(0), Force::zero(Axes::Base), 1.0);
//! assert!(gate.input(7, &input(1, false), ms(10)).is_none()); // at rest: arms the page
//! let drive = gate.input(7, &input(2, true), ms(20)).expect("a drive");
//! assert_eq!((drive.linear, drive.stop), (0.3, false));
//! assert_eq!(gate.driving(), Some(7));
//! // The page goes quiet: the operator-silent watchdog stops the robot.
//! let due = gate.next_deadline().expect("a deadline while driving");
//! let stop = gate.tick(due).expect("a stop");
//! assert_eq!(stop.reason, CommandReason::OperatorSilent);
//! assert!(gate.tick(due + ms(100)).is_none()); // and then nothing
//! # Ok::<(), wavegate::Error>(())
//! ```

use std::collections::BTreeMap;
use std::time::Duration;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::robot::{Axes, Force};
use crate::station::assist::shared_control;
use crate::station::command::{CommandDatagram, CommandReason, OperatorInput};

/// The longest timeout the gate takes (a watchdog of more than a minute protects nothing).
const MAX_TIMEOUT: Duration = Duration::from_secs(60);

/// The settings of a [`CommandGate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GateOptions {
    /// The driving page's input watchdog: no input for this long stops the robot
    /// (`operator-silent`). Default 250 ms (the page sends every 50 ms while enable is held).
    pub input_timeout: Duration,
    /// The link watchdog: no frame for this long stops the robot (`link-lost`). Default
    /// 300 ms (9 frames at 30 fps).
    pub link_timeout: Duration,
    /// The fastest forward or backward speed sent, m/s. Default 0.5.
    pub max_linear: f32,
    /// The fastest turn rate sent, rad/s. Default 1.0.
    pub max_angular: f32,
    /// Whether shared control ([`shared_control`]) scales the drives. Default true. It
    /// acts only on a force in the robot's base frame ([`Axes::Base`], a heading known):
    /// a force in image or floor axes leaves the drives alone.
    pub assist: bool,
    /// The first datagram's `seq`. Default 1. A robot ignores a `seq` not above the last
    /// one it obeyed, so a station that restarts while its robot keeps running should start
    /// above the previous run (the command line passes the Unix time in microseconds).
    pub first_seq: u64,
}

impl Default for GateOptions {
    fn default() -> Self {
        GateOptions {
            input_timeout: Duration::from_millis(250),
            link_timeout: Duration::from_millis(300),
            max_linear: 0.5,
            max_angular: 1.0,
            assist: true,
            first_seq: 1,
        }
    }
}

impl GateOptions {
    /// Checks every setting: timeouts above zero and at most a minute, speed limits
    /// positive and finite, `first_seq` below `u64::MAX`.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [
            ("input_timeout", self.input_timeout),
            ("link_timeout", self.link_timeout),
        ] {
            if value.is_zero() || value > MAX_TIMEOUT {
                return Err(Error::Parameter {
                    name,
                    value: format!("{value:?}"),
                    expected: "a timeout above 0 and at most 60 s",
                });
            }
        }
        for (name, value) in [
            ("max_linear", self.max_linear),
            ("max_angular", self.max_angular),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::Parameter {
                    name,
                    value: value.to_string(),
                    expected: "a positive finite speed",
                });
            }
        }
        if self.first_seq == u64::MAX {
            return Err(Error::Parameter {
                name: "first_seq",
                value: self.first_seq.to_string(),
                expected: "a sequence number below 2^64 - 1",
            });
        }
        Ok(())
    }
}

/// Inputs the gate did not act on, by why.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RefusedInputs {
    /// `seq` not above the page's last input (stale, duplicated or replayed).
    pub stale: u64,
    /// A non-finite velocity with enable held.
    pub non_finite: u64,
    /// Enable held while another page drives.
    pub other_page_driving: u64,
    /// Enable held without a press (held since the page opened, or since a safety stop).
    pub not_armed: u64,
    /// Enable pressed while the link is down (no frame for the link timeout, or none yet).
    pub link_down: u64,
    /// An input after [`CommandGate::shutdown`].
    pub shut_down: u64,
    /// An input that came when a stop was owed (a frame arrived after the link's deadline
    /// passed without a tick): the stop went out instead.
    pub stopping: u64,
}

/// Stops sent, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct StopCounts {
    /// The operator released enable.
    pub released: u64,
    /// The driving page closed.
    pub page_closed: u64,
    /// The driving page sent nothing for the input timeout.
    pub operator_silent: u64,
    /// No frame arrived for the link timeout.
    pub link_lost: u64,
    /// The driving page sent a non-finite velocity.
    pub invalid_input: u64,
    /// The station shut down.
    pub shutdown: u64,
}

/// What a [`CommandGate`] did so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct GateCounts {
    /// Operator inputs received, from every page.
    pub inputs: u64,
    /// Inputs not acted on, by why.
    pub refused: RefusedInputs,
    /// Times a page took control.
    pub takeovers: u64,
    /// Drive datagrams sent.
    pub drives: u64,
    /// Stop datagrams sent, by reason.
    pub stops: StopCounts,
    /// Frames reported by [`CommandGate::frame_arrived`].
    pub frames: u64,
}

/// What the gate remembers of one page.
#[derive(Clone, Copy, Debug)]
struct Page {
    last_seq: Option<u64>,
    /// Whether an enable held next is a press (the page showed enable released last).
    armed: bool,
}

#[derive(Clone, Copy, Debug)]
struct Driver {
    page: u64,
    last_input: Duration,
}

/// The station's command half (see the module docs for its rules): feed it the pages'
/// inputs, the frames' arrivals and the time; send what it returns to the robot.
#[derive(Clone, Debug)]
pub struct CommandGate {
    options: GateOptions,
    next_seq: u64,
    last_frame: Option<Duration>,
    force: Force,
    max_force: f32,
    pages: BTreeMap<u64, Page>,
    driver: Option<Driver>,
    /// A stop owed to the robot and when it became due (see the module docs).
    pending: Option<(CommandReason, Duration)>,
    shut: bool,
    counts: GateCounts,
}

impl CommandGate {
    /// A gate with no page, no frame yet (the link down) and nobody driving; fails with
    /// [`Error::Parameter`] on bad options.
    pub fn new(options: GateOptions) -> Result<Self> {
        options.validate()?;
        Ok(CommandGate {
            options,
            next_seq: options.first_seq,
            last_frame: None,
            force: Force::zero(Axes::Base),
            max_force: 1.0,
            pages: BTreeMap::new(),
            driver: None,
            pending: None,
            shut: false,
            counts: GateCounts::default(),
        })
    }

    /// The options it runs with.
    pub fn options(&self) -> &GateOptions {
        &self.options
    }

    /// A frame arrived (real or concealed; not a predicted one) at `now`: the link is up
    /// until `now + link_timeout`. `force` is the frame's smoothed force and `max_force`
    /// the force law's full scale, for shared control (a non-finite force, or a full scale
    /// that is not a positive number, stops the linear motion of the drives that follow: see
    /// [`shared_control`]).
    pub fn frame_arrived(&mut self, now: Duration, force: Force, max_force: f32) {
        self.counts.frames += 1;
        // A frame after the deadline passed does not undo the loss (see the module docs).
        if self.pending.is_none()
            && let Some(reason) = self.expired(now)
        {
            self.drop_driver();
            self.pending = Some((reason, now));
        }
        self.last_frame = Some(self.last_frame.map_or(now, |t| t.max(now)));
        self.force = force;
        self.max_force = max_force;
    }

    /// One operator input from `page` (the caller's id of the page's connection)
    /// at `now`: the datagram to send, if any (a drive, or a stop when it releases enable
    /// or carries a non-finite velocity while driving); an input not acted on is counted in
    /// [`GateCounts::refused`].
    pub fn input(
        &mut self,
        page: u64,
        input: &OperatorInput,
        now: Duration,
    ) -> Option<CommandDatagram> {
        self.counts.inputs += 1;
        if self.shut {
            self.counts.refused.shut_down += 1;
            return None;
        }
        let state = self.pages.entry(page).or_insert(Page {
            last_seq: None,
            armed: false,
        });
        if state.last_seq.is_some_and(|last| input.seq <= last) {
            self.counts.refused.stale += 1;
            return None;
        }
        state.last_seq = Some(input.seq);
        let driving = self.driving() == Some(page);
        if driving && let Some(reason) = self.expired(now) {
            // The tick came late: the page's watchdog (or the link's) ran out first.
            self.drop_driver();
            self.set_armed(page, !input.enable);
            return Some(self.stop(reason, now, None));
        }
        if let Some((reason, _)) = self.pending.take() {
            self.counts.refused.stopping += 1;
            self.set_armed(page, !input.enable);
            return Some(self.stop(reason, now, None));
        }
        if !input.enable {
            self.set_armed(page, true);
            if driving {
                self.driver = None;
                return Some(self.stop(CommandReason::Released, now, Some(input.seq)));
            }
            return None;
        }
        if !(input.linear.is_finite() && input.angular.is_finite()) {
            self.counts.refused.non_finite += 1;
            self.set_armed(page, false);
            if driving {
                self.driver = None;
                return Some(self.stop(CommandReason::InvalidInput, now, Some(input.seq)));
            }
            return None;
        }
        if !driving {
            let armed = self.pages.get(&page).is_some_and(|p| p.armed);
            let refusal = if self.driver.is_some() {
                Some(&mut self.counts.refused.other_page_driving)
            } else if !armed {
                Some(&mut self.counts.refused.not_armed)
            } else if !self.link_up(now) {
                Some(&mut self.counts.refused.link_down)
            } else {
                None
            };
            if let Some(count) = refusal {
                *count += 1;
                self.set_armed(page, false);
                return None;
            }
            self.counts.takeovers += 1;
        }
        self.driver = Some(Driver {
            page,
            last_input: now,
        });
        Some(self.drive(input, now))
    }

    /// The connection of `page` closed at `now`: a stop (`page-closed`) if it was driving.
    pub fn page_closed(&mut self, page: u64, now: Duration) -> Option<CommandDatagram> {
        self.pages.remove(&page);
        if self.shut || self.driving() != Some(page) {
            return None;
        }
        let reason = self.expired(now).unwrap_or(CommandReason::PageClosed);
        self.driver = None;
        Some(self.stop(reason, now, None))
    }

    /// The watchdogs at `now`: a stop (`operator-silent` or `link-lost`) when the driving
    /// page's input or the link ran out. Call it by [`CommandGate::next_deadline`].
    pub fn tick(&mut self, now: Duration) -> Option<CommandDatagram> {
        if self.shut {
            return None;
        }
        if let Some((reason, _)) = self.pending.take() {
            return Some(self.stop(reason, now, None));
        }
        let reason = self.expired(now)?;
        self.drop_driver();
        Some(self.stop(reason, now, None))
    }

    /// The station stops at `now`: always a stop (`shutdown`), and nothing after it.
    pub fn shutdown(&mut self, now: Duration) -> CommandDatagram {
        self.shut = true;
        self.driver = None;
        self.pending = None;
        self.stop(CommandReason::Shutdown, now, None)
    }

    /// The page in control, if any.
    pub fn driving(&self) -> Option<u64> {
        self.driver.map(|d| d.page)
    }

    /// When [`CommandGate::tick`] must run next (`None`: no watchdog is armed, nobody
    /// drives). It may be in the past: then tick at once.
    pub fn next_deadline(&self) -> Option<Duration> {
        if self.shut {
            return None;
        }
        if let Some((_, due)) = self.pending {
            return Some(due);
        }
        let driver = self.driver?;
        let silent = driver.last_input.saturating_add(self.options.input_timeout);
        Some(match self.link_deadline() {
            Some(link) => silent.min(link),
            // Cannot happen (a driver needs a frame), but the answer must be safe.
            None => driver.last_input,
        })
    }

    /// What it did so far.
    pub fn counts(&self) -> GateCounts {
        self.counts
    }

    fn link_deadline(&self) -> Option<Duration> {
        self.last_frame
            .map(|t| t.saturating_add(self.options.link_timeout))
    }

    fn link_up(&self, now: Duration) -> bool {
        self.link_deadline().is_some_and(|due| now < due)
    }

    /// The reason the driver must stop at `now`, if one of its deadlines passed (the
    /// earlier one; the link's on a tie).
    fn expired(&self, now: Duration) -> Option<CommandReason> {
        let driver = self.driver?;
        let silent = driver.last_input.saturating_add(self.options.input_timeout);
        let link = self.link_deadline().unwrap_or(Duration::ZERO);
        if now >= link && link <= silent {
            Some(CommandReason::LinkLost)
        } else if now >= silent {
            Some(CommandReason::OperatorSilent)
        } else {
            None
        }
    }

    /// Ends the driver's control after a safety stop: its page must press enable again.
    fn drop_driver(&mut self) {
        if let Some(driver) = self.driver.take() {
            self.set_armed(driver.page, false);
        }
    }

    fn set_armed(&mut self, page: u64, armed: bool) {
        if let Some(p) = self.pages.get_mut(&page) {
            p.armed = armed;
        }
    }

    fn next_seq(&mut self) -> u64 {
        let seq = self.next_seq;
        // Validated below u64::MAX; 2^64 datagrams is beyond any run.
        self.next_seq = self.next_seq.saturating_add(1);
        seq
    }

    fn drive(&mut self, input: &OperatorInput, now: Duration) -> CommandDatagram {
        let (max_v, max_w) = (self.options.max_linear, self.options.max_angular);
        let linear = input.linear.clamp(-max_v, max_v);
        let angular = input.angular.clamp(-max_w, max_w);
        let (linear, factor) = if self.options.assist {
            let a = shared_control(linear, angular, self.force, self.max_force);
            (a.linear, a.factor)
        } else {
            (linear, 1.0)
        };
        self.counts.drives += 1;
        CommandDatagram {
            schema_version: crate::SCHEMA_VERSION,
            seq: self.next_seq(),
            time: now.as_secs_f64(),
            // `+ 0.0` makes a negative zero positive (nothing prints `-0`).
            linear: linear + 0.0,
            angular: angular + 0.0,
            stop: false,
            reason: CommandReason::Drive,
            assist: factor,
            operator_seq: Some(input.seq),
        }
    }

    fn stop(
        &mut self,
        reason: CommandReason,
        now: Duration,
        operator_seq: Option<u64>,
    ) -> CommandDatagram {
        let s = &mut self.counts.stops;
        match reason {
            CommandReason::Released => s.released += 1,
            CommandReason::PageClosed => s.page_closed += 1,
            CommandReason::OperatorSilent => s.operator_silent += 1,
            CommandReason::LinkLost => s.link_lost += 1,
            CommandReason::InvalidInput => s.invalid_input += 1,
            CommandReason::Shutdown => s.shutdown += 1,
            // Not stops the gate makes.
            CommandReason::Drive | CommandReason::Watchdog => {}
        }
        CommandDatagram::stop(self.next_seq(), now, reason, operator_seq)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    fn input(seq: u64, enable: bool, linear: f32, angular: f32) -> OperatorInput {
        OperatorInput {
            seq,
            linear,
            angular,
            enable,
            t: 0.0,
        }
    }

    fn gate() -> CommandGate {
        CommandGate::new(GateOptions {
            assist: false,
            ..GateOptions::default()
        })
        .unwrap()
    }

    /// A gate with a frame at 0 and page 1 driving from an input at 10 ms (seq 2).
    fn driving_gate() -> CommandGate {
        let mut g = gate();
        g.frame_arrived(ms(0), Force::zero(Axes::Base), 1.0);
        assert!(g.input(1, &input(1, false, 0.0, 0.0), ms(5)).is_none());
        let d = g.input(1, &input(2, true, 0.2, 0.1), ms(10)).unwrap();
        assert!(!d.stop);
        assert_eq!(g.driving(), Some(1));
        g
    }

    fn reason(d: Option<CommandDatagram>) -> Option<CommandReason> {
        d.map(|d| d.reason)
    }

    #[test]
    fn bad_options_are_parameter_errors() {
        for bad in [
            GateOptions {
                input_timeout: Duration::ZERO,
                ..Default::default()
            },
            GateOptions {
                link_timeout: Duration::from_secs(61),
                ..Default::default()
            },
            GateOptions {
                max_linear: f32::NAN,
                ..Default::default()
            },
            GateOptions {
                max_angular: -1.0,
                ..Default::default()
            },
            GateOptions {
                first_seq: u64::MAX,
                ..Default::default()
            },
        ] {
            assert!(matches!(
                CommandGate::new(bad),
                Err(Error::Parameter { .. })
            ));
        }
        assert!(CommandGate::new(GateOptions::default()).is_ok());
    }

    #[test]
    fn nobody_drives_before_the_first_frame_and_a_held_enable_needs_a_fresh_press() {
        let mut g = gate();
        assert!(g.input(1, &input(1, false, 0.0, 0.0), ms(0)).is_none());
        assert!(g.input(1, &input(2, true, 0.3, 0.0), ms(10)).is_none());
        assert_eq!(g.counts().refused.link_down, 1);
        assert_eq!(g.driving(), None);
        g.frame_arrived(ms(20), Force::zero(Axes::Base), 1.0);
        // Still held since before the link came up: not a press.
        assert!(g.input(1, &input(3, true, 0.3, 0.0), ms(30)).is_none());
        assert_eq!(g.counts().refused.not_armed, 1);
        assert!(g.input(1, &input(4, false, 0.0, 0.0), ms(40)).is_none());
        let d = g.input(1, &input(5, true, 0.3, 0.0), ms(50)).unwrap();
        assert_eq!(
            (d.reason, d.linear, d.operator_seq),
            (CommandReason::Drive, 0.3, Some(5))
        );
        assert_eq!(g.counts().takeovers, 1);
    }

    #[test]
    fn a_page_that_opens_with_enable_held_does_not_drive() {
        let mut g = gate();
        g.frame_arrived(ms(0), Force::zero(Axes::Base), 1.0);
        assert!(g.input(1, &input(1, true, 0.3, 0.0), ms(10)).is_none());
        assert_eq!(g.counts().refused.not_armed, 1);
        assert_eq!(g.driving(), None);
    }

    #[test]
    fn releasing_enable_sends_one_stop_and_then_nothing() {
        let mut g = driving_gate();
        let d = g.input(1, &input(3, true, 0.2, 0.0), ms(20)).unwrap();
        assert_eq!(d.reason, CommandReason::Drive);
        let stop = g.input(1, &input(4, false, 0.2, 0.0), ms(30)).unwrap();
        assert_eq!(
            (
                stop.reason,
                stop.stop,
                stop.linear,
                stop.angular,
                stop.operator_seq
            ),
            (CommandReason::Released, true, 0.0, 0.0, Some(4))
        );
        assert_eq!(g.driving(), None);
        assert!(g.input(1, &input(5, false, 0.0, 0.0), ms(40)).is_none());
        assert_eq!(g.next_deadline(), None);
        assert!(g.tick(ms(10_000)).is_none());
        assert_eq!(g.counts().stops.released, 1);
        // Pressed again after the release: drives again once the link is up.
        assert!(
            g.input(1, &input(6, true, 0.1, 0.0), ms(10_000)).is_none(),
            "link down by now"
        );
        g.frame_arrived(ms(10_010), Force::zero(Axes::Base), 1.0);
        assert!(g.input(1, &input(7, false, 0.0, 0.0), ms(10_020)).is_none());
        assert!(g.input(1, &input(8, true, 0.1, 0.0), ms(10_030)).is_some());
    }

    #[test]
    fn one_page_drives_at_a_time() {
        let mut g = driving_gate();
        assert!(g.input(2, &input(1, false, 0.0, 0.0), ms(12)).is_none());
        assert!(g.input(2, &input(2, true, -0.4, 0.0), ms(15)).is_none());
        assert_eq!(g.counts().refused.other_page_driving, 1);
        assert_eq!(g.driving(), Some(1));
        // Page 2 releasing while page 1 drives sends nothing either.
        assert!(g.input(2, &input(3, false, 0.0, 0.0), ms(16)).is_none());
        assert!(g.input(2, &input(4, true, -0.4, 0.0), ms(17)).is_none());
        // Page 1 releases; page 2 still holds: it must press again to take control.
        assert_eq!(
            reason(g.input(1, &input(3, false, 0.0, 0.0), ms(20))),
            Some(CommandReason::Released)
        );
        assert!(g.input(2, &input(5, true, -0.4, 0.0), ms(25)).is_none());
        assert!(g.input(2, &input(6, false, 0.0, 0.0), ms(30)).is_none());
        let d = g.input(2, &input(7, true, -0.4, 0.0), ms(35)).unwrap();
        assert_eq!((d.linear, d.operator_seq), (-0.4, Some(7)));
        assert_eq!(g.driving(), Some(2));
        // Now page 1 is the one ignored.
        assert!(g.input(1, &input(4, true, 0.4, 0.0), ms(40)).is_none());
        assert_eq!(g.driving(), Some(2));
    }

    #[test]
    fn velocities_are_clamped_and_non_finite_ones_refused_with_a_stop() {
        let mut g = driving_gate();
        let d = g.input(1, &input(3, true, 9.0, -9.0), ms(20)).unwrap();
        assert_eq!((d.linear, d.angular), (0.5, -1.0));
        let d = g.input(1, &input(4, true, -0.7, 3.0), ms(25)).unwrap();
        assert_eq!((d.linear, d.angular), (-0.5, 1.0));
        let stop = g.input(1, &input(5, true, f32::NAN, 0.0), ms(30)).unwrap();
        assert_eq!(
            (stop.reason, stop.linear),
            (CommandReason::InvalidInput, 0.0)
        );
        assert_eq!(g.driving(), None);
        // A safety stop: the held enable does not restart the robot.
        assert!(g.input(1, &input(6, true, 0.1, 0.0), ms(35)).is_none());
        // A non-driving page's non-finite input is refused and sends nothing.
        assert!(
            g.input(1, &input(7, true, 0.1, f32::INFINITY), ms(40))
                .is_none()
        );
        assert_eq!(g.counts().refused.non_finite, 2);
        assert!(g.input(1, &input(8, false, 0.0, 0.0), ms(45)).is_none());
        assert!(g.input(1, &input(9, true, 0.1, 0.0), ms(50)).is_some());
    }

    #[test]
    fn inputs_not_above_the_pages_last_seq_are_ignored() {
        let mut g = driving_gate();
        assert!(g.input(1, &input(2, true, 0.2, 0.0), ms(20)).is_none());
        assert!(
            g.input(1, &input(1, false, 0.0, 0.0), ms(25)).is_none(),
            "a stale release"
        );
        assert_eq!(g.driving(), Some(1));
        assert_eq!(g.counts().refused.stale, 2);
        // Each page has its own counter.
        assert!(g.input(2, &input(1, false, 0.0, 0.0), ms(30)).is_none());
        assert_eq!(g.counts().refused.stale, 2);
    }

    #[test]
    fn the_driving_page_closing_stops_the_robot_others_closing_do_not() {
        let mut g = driving_gate();
        assert!(g.input(2, &input(1, false, 0.0, 0.0), ms(12)).is_none());
        assert!(g.page_closed(2, ms(15)).is_none());
        assert_eq!(
            reason(g.page_closed(1, ms(20))),
            Some(CommandReason::PageClosed)
        );
        assert!(g.page_closed(1, ms(21)).is_none());
        assert!(g.tick(ms(10_000)).is_none());
        assert_eq!(g.counts().stops.page_closed, 1);
    }

    #[test]
    fn a_silent_operator_is_stopped_at_the_input_timeout_once() {
        let mut g = driving_gate();
        g.frame_arrived(ms(100), Force::zero(Axes::Base), 1.0);
        g.frame_arrived(ms(200), Force::zero(Axes::Base), 1.0);
        // The last input at 10 ms: due at 260 ms.
        assert_eq!(g.next_deadline(), Some(ms(260)));
        assert!(g.tick(ms(259)).is_none());
        let stop = g.tick(ms(260)).unwrap();
        assert_eq!(
            (stop.reason, stop.operator_seq),
            (CommandReason::OperatorSilent, None)
        );
        assert!(g.tick(ms(261)).is_none());
        assert_eq!(g.next_deadline(), None);
        // The operator comes back still holding enable: no restart until a fresh press.
        assert!(g.input(1, &input(3, true, 0.2, 0.0), ms(280)).is_none());
        assert!(g.input(1, &input(4, false, 0.0, 0.0), ms(290)).is_none());
        assert!(g.input(1, &input(5, true, 0.2, 0.0), ms(295)).is_some());
        assert_eq!(g.counts().stops.operator_silent, 1);
    }

    #[test]
    fn a_late_tick_still_stops_an_expired_driver_on_its_next_input() {
        let mut g = driving_gate();
        g.frame_arrived(ms(200), Force::zero(Axes::Base), 1.0);
        // Input at 400 ms, past the 260 ms deadline; no tick ran.
        let stop = g.input(1, &input(3, true, 0.2, 0.0), ms(400)).unwrap();
        assert_eq!(stop.reason, CommandReason::OperatorSilent);
        assert_eq!(g.driving(), None);
    }

    #[test]
    fn no_frame_for_the_link_timeout_is_a_link_lost_stop_and_a_held_enable_stays_stopped() {
        let mut g = driving_gate();
        // The operator keeps sending every 50 ms; the last frame was at 0.
        for k in 1..6u64 {
            assert_eq!(
                reason(g.input(1, &input(2 + k, true, 0.2, 0.0), ms(10 + 50 * k))),
                Some(CommandReason::Drive)
            );
        }
        assert_eq!(g.next_deadline(), Some(ms(300)));
        let stop = g.tick(ms(300)).unwrap();
        assert_eq!(stop.reason, CommandReason::LinkLost);
        assert!(g.tick(ms(301)).is_none());
        // Inputs while the link is down: nothing; frames come back with enable held: nothing.
        assert!(g.input(1, &input(20, true, 0.2, 0.0), ms(310)).is_none());
        g.frame_arrived(ms(320), Force::zero(Axes::Base), 1.0);
        assert!(g.input(1, &input(21, true, 0.2, 0.0), ms(330)).is_none());
        assert!(g.input(1, &input(22, false, 0.0, 0.0), ms(340)).is_none());
        assert_eq!(
            reason(g.input(1, &input(23, true, 0.2, 0.0), ms(350))),
            Some(CommandReason::Drive)
        );
        assert_eq!(g.counts().stops.link_lost, 1);
    }

    #[test]
    fn a_frame_after_the_link_deadline_does_not_hide_the_loss() {
        let mut g = driving_gate();
        for (seq, t) in [(3, 200), (4, 290)] {
            assert_eq!(
                reason(g.input(1, &input(seq, true, 0.2, 0.0), ms(t))),
                Some(CommandReason::Drive)
            );
        }
        // No tick at 300 ms; a frame comes at 320 ms.
        g.frame_arrived(ms(320), Force::zero(Axes::Base), 1.0);
        assert_eq!(g.driving(), None);
        assert_eq!(g.next_deadline(), Some(ms(320)));
        assert_eq!(reason(g.tick(ms(321))), Some(CommandReason::LinkLost));
        assert!(g.tick(ms(322)).is_none());
        // And through the input path: the owed stop (the earlier deadline, the operator's
        // at 260 ms) goes out instead of the input.
        let mut g = driving_gate();
        g.frame_arrived(ms(500), Force::zero(Axes::Base), 1.0);
        assert!(
            g.input(2, &input(1, false, 0.0, 0.0), ms(501))
                .is_some_and(|d| d.reason == CommandReason::OperatorSilent)
        );
        assert_eq!(g.counts().refused.stopping, 1);
        assert!(g.tick(ms(502)).is_none());
    }

    #[test]
    fn shutdown_is_always_a_stop_and_then_nothing() {
        let mut g = gate();
        assert_eq!(g.shutdown(ms(5)).reason, CommandReason::Shutdown);
        let mut g = driving_gate();
        let stop = g.shutdown(ms(20));
        assert_eq!(
            (stop.reason, stop.stop, stop.linear),
            (CommandReason::Shutdown, true, 0.0)
        );
        g.frame_arrived(ms(30), Force::zero(Axes::Base), 1.0);
        assert!(g.input(1, &input(3, false, 0.0, 0.0), ms(40)).is_none());
        assert!(g.input(1, &input(4, true, 0.2, 0.0), ms(50)).is_none());
        assert!(g.page_closed(1, ms(60)).is_none());
        assert!(g.tick(ms(10_000)).is_none());
        assert_eq!(g.next_deadline(), None);
        assert_eq!(g.counts().refused.shut_down, 2);
    }

    #[test]
    fn datagrams_count_up_by_one_with_the_time_and_the_schema() {
        let mut g = CommandGate::new(GateOptions {
            first_seq: 1000,
            ..GateOptions::default()
        })
        .unwrap();
        g.frame_arrived(ms(0), Force::zero(Axes::Base), 1.0);
        let mut out = Vec::new();
        g.input(3, &input(1, false, 0.0, 0.0), ms(1)); // nothing
        g.frame_arrived(ms(1400), Force::zero(Axes::Base), 1.0);
        out.extend(g.input(3, &input(2, true, 0.1, 0.0), ms(1500)));
        out.extend(g.input(3, &input(3, false, 0.0, 0.0), ms(1510)));
        out.push(g.shutdown(ms(2250)));
        let seqs: Vec<u64> = out.iter().map(|d| d.seq).collect();
        assert_eq!(seqs, [1000, 1001, 1002]);
        let times: Vec<f64> = out.iter().map(|d| d.time).collect();
        assert_eq!(times, [1.5, 1.51, 2.25]);
        assert!(
            out.iter()
                .all(|d| d.schema_version == crate::SCHEMA_VERSION)
        );
    }

    #[test]
    fn shared_control_scales_drives_toward_the_obstacle_only_with_assist_on() {
        let wall = Force::new(-0.5, 0.0, Axes::Base);
        let mut on = CommandGate::new(GateOptions::default()).unwrap();
        on.frame_arrived(ms(0), wall, 1.0);
        on.input(1, &input(1, false, 0.0, 0.0), ms(1));
        let d = on.input(1, &input(2, true, 0.4, 0.5), ms(2)).unwrap();
        assert!(
            (d.linear - 0.2).abs() < 1e-6 && (d.assist - 0.5).abs() < 1e-6,
            "{d:?}"
        );
        assert_eq!(d.angular, 0.5);
        let back = on.input(1, &input(3, true, -0.4, 0.0), ms(3)).unwrap();
        assert_eq!((back.linear, back.assist), (-0.4, 1.0));
        // Clamped first, then scaled: 9 m/s asked is 0.5 clamped, 0.25 at half scale.
        let fast = on.input(1, &input(4, true, 9.0, 0.0), ms(4)).unwrap();
        assert!((fast.linear - 0.25).abs() < 1e-6, "{fast:?}");
        let mut off = gate();
        off.frame_arrived(ms(0), wall, 1.0);
        off.input(1, &input(1, false, 0.0, 0.0), ms(1));
        let d = off.input(1, &input(2, true, 0.4, 0.0), ms(2)).unwrap();
        assert_eq!((d.linear, d.assist), (0.4, 1.0));
    }

    #[test]
    fn ten_minutes_of_driving_at_50_ms_with_frames_at_30_fps_never_stops() {
        let mut g = gate();
        g.frame_arrived(ms(0), Force::zero(Axes::Base), 1.0);
        g.input(1, &input(1, false, 0.0, 0.0), ms(0));
        let (mut next_frame, mut next_input, mut seq) = (0u64, 10u64, 2u64);
        let mut last_datagram = None;
        while next_input < 600_000 {
            if next_frame <= next_input {
                next_frame += 33;
                g.frame_arrived(ms(next_frame), Force::zero(Axes::Base), 1.0);
            } else {
                assert!(g.tick(ms(next_input)).is_none());
                let d = g
                    .input(1, &input(seq, true, 0.3, 0.0), ms(next_input))
                    .unwrap();
                assert_eq!(d.reason, CommandReason::Drive);
                if let Some(last) = last_datagram {
                    assert_eq!(d.seq, last + 1);
                }
                last_datagram = Some(d.seq);
                seq += 1;
                next_input += 50;
            }
        }
        let c = g.counts();
        assert_eq!(
            (c.drives, c.stops, c.takeovers),
            (12_000, StopCounts::default(), 1)
        );
    }

    #[derive(Clone, Debug)]
    enum Event {
        Frame,
        Input {
            page: u64,
            enable: bool,
            linear: f32,
            stale: bool,
        },
        Close {
            page: u64,
        },
        Tick,
    }

    fn event() -> impl Strategy<Value = Event> {
        prop_oneof![
            Just(Event::Frame),
            (
                0u64..3,
                any::<bool>(),
                prop_oneof![Just(f32::NAN), -2.0f32..2.0],
                prop::bool::weighted(0.1)
            )
                .prop_map(|(page, enable, linear, stale)| Event::Input {
                    page,
                    enable,
                    linear,
                    stale
                }),
            (0u64..3).prop_map(|page| Event::Close { page }),
            Just(Event::Tick),
        ]
    }

    proptest! {
        /// The rules checked against a plain model on random event streams: every datagram
        /// counts up by one; a drive answers an enable-held finite input from the page in
        /// control, with the link up and within the limits, and never follows a safety stop
        /// of that page without a release in between; no two stops in a row.
        #[test]
        fn random_event_streams_keep_the_rules(
            events in prop::collection::vec((event(), 0u64..120), 1..200),
        ) {
            let mut g = gate();
            let mut now = 0u64;
            let mut seqs = [0u64; 3];
            let mut last_frame: Option<u64> = None;
            let mut last_seq: Option<u64> = None;
            let mut last_was_stop = true; // the robot starts at rest
            // The model: who drives, and which pages must show enable released before their
            // enable counts as a press (a page opens that way).
            let mut driver: Option<usize> = None;
            let mut must_release = [true; 3];
            for (e, step) in events {
                now += step;
                let t = ms(now);
                // What the event was, for the model after the datagram: (page, enable).
                let mut held = None;
                let out = match e {
                    Event::Frame => {
                        g.frame_arrived(t, Force::zero(Axes::Base), 1.0);
                        last_frame = Some(now);
                        None
                    }
                    Event::Input { page, enable, linear, stale } => {
                        let p = page as usize;
                        // A repeat of the page's last seq (none yet: not a repeat).
                        let stale = stale && seqs[p] > 0;
                        if !stale {
                            seqs[p] += 1;
                            held = Some((p, enable));
                        }
                        let i = input(seqs[p], enable, linear, 0.0);
                        let out = g.input(page, &i, t);
                        if let Some(d) = out.filter(|d| !d.stop) {
                            prop_assert!(enable && linear.is_finite() && !stale);
                            prop_assert_eq!(g.driving(), Some(page));
                            prop_assert!(last_frame.is_some_and(|f| now < f + 300), "drove blind");
                            prop_assert!(d.linear.abs() <= 0.5);
                            prop_assert!(
                                driver == Some(p) || (driver.is_none() && !must_release[p]),
                                "drove without control or a fresh press"
                            );
                            prop_assert_eq!(d.operator_seq, Some(i.seq));
                        }
                        out
                    }
                    Event::Close { page } => {
                        let out = g.page_closed(page, t);
                        seqs[page as usize] = 0;
                        must_release[page as usize] = true;
                        out
                    }
                    Event::Tick => g.tick(t),
                };
                let mut emitted = out.into_iter().collect::<Vec<_>>();
                // Whenever a deadline has passed, a tick right now must stop the robot.
                let late = g.next_deadline().is_some_and(|due| due <= t);
                let ticked = g.tick(t);
                prop_assert_eq!(late, ticked.is_some_and(|d| d.stop));
                emitted.extend(ticked);
                for d in emitted {
                    if let Some(last) = last_seq {
                        prop_assert_eq!(d.seq, last + 1);
                    }
                    last_seq = Some(d.seq);
                    prop_assert!(!(d.stop && last_was_stop), "a second stop in a row: {:?}", d);
                    prop_assert_eq!(d.time, t.as_secs_f64());
                    last_was_stop = d.stop;
                    if d.stop {
                        if d.reason != CommandReason::Released && let Some(p) = driver {
                            must_release[p] = true;
                        }
                        driver = None;
                    } else if let Some((p, _)) = held {
                        driver = Some(p);
                    }
                }
                // An enable held that did not drive needs a fresh press; a release arms.
                match held {
                    Some((p, true)) if driver != Some(p) => must_release[p] = true,
                    Some((p, false)) => must_release[p] = false,
                    _ => {}
                }
                prop_assert_eq!(g.driving(), driver.map(|p| p as u64));
            }
        }
    }
}
