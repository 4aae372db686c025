//! When each slot is shown: the frame period (given, or learned from arrived frames), the
//! nominal arrival of each frame (skew-corrected), its deadline, the low-latency release
//! of a complete frame that is next in order, predicted slots for missing frames, and the
//! resynchronisation after the link was down.

use std::time::{Duration, Instant};

use crate::teleop::jitter::period::{MAX_PERIOD_TICKS, PeriodEstimator};
use crate::teleop::jitter::skew::SkewEstimator;

/// When a frame is shown.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Playout {
    /// A complete frame that is next in order is shown as soon as its last packet is in;
    /// an incomplete one waits for its deadline (the default: least glass-to-glass delay).
    #[default]
    LowLatency,
    /// Every frame waits for its deadline (a steady pace, the latency of the deadline).
    Deadline,
}

/// The earliest frame in progress, as the schedule sees it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Candidate {
    /// Relative timestamp.
    pub rel: i64,
    /// All its packets came.
    pub complete: bool,
    /// When its last packet came.
    pub last_arrival: Instant,
}

/// The next slot to show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Next {
    /// Its relative timestamp.
    pub rel: i64,
    /// Its deadline.
    pub deadline: Instant,
    /// When to show it: the deadline, or at once for a complete frame in low-latency mode.
    pub release: Instant,
    /// It is the earliest frame in progress (not a predicted slot).
    pub pending: bool,
    /// It is complete and released before its deadline.
    pub ready: bool,
}

/// The playout schedule of one stream.
#[derive(Clone, Debug)]
pub(crate) struct Schedule {
    mode: Playout,
    deadline: Duration,
    hint: Option<i64>,
    max_predicted_run: usize,
    period: PeriodEstimator,
    skew: SkewEstimator,
    last_shown: Option<i64>,
    predicted_run: usize,
}

impl Schedule {
    /// A schedule showing frames `deadline` after their nominal arrival; `hint` is the
    /// period when known beforehand; at most `max_predicted_run` predicted slots in a row.
    pub(crate) fn new(
        mode: Playout,
        deadline: Duration,
        hint: Option<u32>,
        max_predicted_run: usize,
    ) -> Self {
        Schedule {
            mode,
            deadline,
            hint: hint.map(i64::from),
            max_predicted_run,
            period: PeriodEstimator::default(),
            skew: SkewEstimator::default(),
            last_shown: None,
            predicted_run: 0,
        }
    }

    /// The frame period in ticks, given or learned.
    pub(crate) fn period(&self) -> Option<i64> {
        self.hint.or(self.period.period())
    }

    /// The last shown slot.
    pub(crate) fn last_shown(&self) -> Option<i64> {
        self.last_shown
    }

    /// Predicted slots shown since the last frame that arrived.
    pub(crate) fn predicted_run(&self) -> usize {
        self.predicted_run
    }

    /// How far from the last shown slot a frame may be and still be taken as part of the
    /// same run: `slots` periods (10 s of the clock while the period is unknown).
    pub(crate) fn horizon(&self, slots: usize) -> i64 {
        self.period()
            .map_or(MAX_PERIOD_TICKS, |p| p.saturating_mul(slots as i64))
    }

    /// The first packet of the frame `rel` arrived at `now`.
    pub(crate) fn arrived(&mut self, rel: i64, now: Instant) {
        self.period.arrived(rel);
        self.skew.observe(rel, now);
    }

    /// Slot `rel` was shown, `predicted` when nothing of it had arrived.
    pub(crate) fn shown(&mut self, rel: i64, predicted: bool) {
        self.last_shown = Some(rel);
        self.predicted_run = if predicted { self.predicted_run + 1 } else { 0 };
    }

    /// Starts over after the link was down (same source): the next frame that comes is
    /// shown first and becomes the clock's base; the period stays.
    pub(crate) fn resync(&mut self) {
        self.last_shown = None;
        self.predicted_run = 0;
        self.skew.reset();
    }

    /// Starts over for a new source: also the period is learned again.
    pub(crate) fn reset(&mut self) {
        self.resync();
        self.period.reset();
    }

    /// The deadline of slot `rel`, once a frame has come.
    pub(crate) fn deadline_of(&self, rel: i64) -> Option<Instant> {
        let nominal = self.skew.nominal(rel)?;
        Some(nominal.checked_add(self.deadline).unwrap_or(nominal))
    }

    /// The next slot, given the earliest frame in progress.
    pub(crate) fn next(&self, first: Option<Candidate>) -> Option<Next> {
        let pending = |c: Candidate| {
            let deadline = self.deadline_of(c.rel)?;
            let ready = self.mode == Playout::LowLatency && c.complete;
            let release = if ready {
                c.last_arrival.min(deadline)
            } else {
                deadline
            };
            Some(Next {
                rel: c.rel,
                deadline,
                release,
                pending: true,
                ready,
            })
        };
        let predicted = |rel: i64| {
            let deadline = self.deadline_of(rel)?;
            Some(Next {
                rel,
                deadline,
                release: deadline,
                pending: false,
                ready: false,
            })
        };
        let (Some(last), Some(period)) = (self.last_shown, self.period()) else {
            // Nothing shown yet, or no period to schedule a missing frame by: show frames
            // as they come, never a made-up one.
            return first.and_then(pending);
        };
        let expected = last + period;
        let may_predict = self.predicted_run < self.max_predicted_run;
        match first {
            // A frame within half a period of the expected slot is that slot's frame
            // (senders round their timestamps).
            Some(c) if c.rel <= expected + period / 2 => pending(c),
            // The link was silent too long: resume at the first frame that came.
            Some(c) if !may_predict => pending(c),
            _ if may_predict => predicted(expected),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(rel: i64, complete: bool, last_arrival: Instant) -> Candidate {
        Candidate {
            rel,
            complete,
            last_arrival,
        }
    }

    #[test]
    fn a_complete_frame_is_released_at_its_last_packet_an_incomplete_one_at_its_deadline() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut s = Schedule::new(Playout::LowLatency, ms(100), None, 10);
        s.arrived(0, t0);
        let next = s.next(Some(candidate(0, true, t0 + ms(3)))).unwrap();
        assert_eq!((next.release, next.deadline), (t0 + ms(3), t0 + ms(100)));
        let next = s.next(Some(candidate(0, false, t0 + ms(3)))).unwrap();
        assert_eq!(next.release, t0 + ms(100));
        let steady = Schedule::new(Playout::Deadline, ms(100), None, 10);
        let mut steady = steady;
        steady.arrived(0, t0);
        let next = steady.next(Some(candidate(0, true, t0))).unwrap();
        assert_eq!(next.release, t0 + ms(100));
    }

    #[test]
    fn no_slot_is_predicted_before_the_period_is_known_then_up_to_the_run() {
        let t0 = Instant::now();
        let mut s = Schedule::new(Playout::LowLatency, Duration::ZERO, None, 2);
        s.arrived(0, t0);
        s.shown(0, false);
        assert_eq!(s.next(None), None, "one frame: no period, no prediction");
        s.arrived(90_000, t0 + Duration::from_secs(1));
        s.shown(90_000, false);
        for k in 2..4 {
            let next = s.next(None).unwrap();
            assert_eq!((next.rel, next.pending), (k * 90_000, false));
            s.shown(next.rel, true);
        }
        assert_eq!(s.next(None), None, "the run is over");
        // A frame far ahead resumes the stream at once.
        let far = s.next(Some(candidate(900_000, true, t0))).unwrap();
        assert_eq!((far.rel, far.pending), (900_000, true));
    }
}
