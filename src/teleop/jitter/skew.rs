//! The receiver's clock against the sender's: when a frame nominally arrives, estimated as
//! GStreamer's `rtpjitterbuffer` (`calculate_skew`) does. Each new frame's first arrival
//! less its nominal time since a base gives a delay; the skew is the minimum delay over a
//! window of recent frames (the least-delayed frame is the one closest to the sender's
//! clock), slid slowly once the window is full. Deadlines then follow a sender whose clock
//! runs faster or slower than ours, and a slow first packet does not delay every frame.

use std::time::{Duration, Instant};

use crate::teleop::jitter::VIDEO_CLOCK_HZ;

/// Frames in the window of the minimum.
const WINDOW: usize = 32;
/// Weight of the old skew when the full window slides it (GStreamer: 124/125).
const SLIDE: i64 = 124;
/// A delay this far from the estimate restarts it (a jump of either clock).
const RESET_NS: i64 = 1_000_000_000;

/// Nanoseconds of `ticks` of the 90 kHz clock.
pub(crate) fn ticks_to_ns(ticks: i64) -> i64 {
    let ns = i128::from(ticks) * 1_000_000_000 / i128::from(VIDEO_CLOCK_HZ);
    ns.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
}

/// `base` moved by `ns` nanoseconds (either way), saturating at the base.
pub(crate) fn offset(base: Instant, ns: i64) -> Instant {
    let d = Duration::from_nanos(ns.unsigned_abs());
    if ns >= 0 {
        base.checked_add(d).unwrap_or(base)
    } else {
        base.checked_sub(d).unwrap_or(base)
    }
}

/// Signed nanoseconds from `from` to `to`.
fn signed_ns(from: Instant, to: Instant) -> i64 {
    match to.checked_duration_since(from) {
        Some(d) => i64::try_from(d.as_nanos()).unwrap_or(i64::MAX),
        None => -i64::try_from(from.duration_since(to).as_nanos()).unwrap_or(i64::MAX),
    }
}

/// The skew estimate of one stream.
#[derive(Clone, Debug, Default)]
pub(crate) struct SkewEstimator {
    /// Arrival instant and relative timestamp of the base frame.
    base: Option<(Instant, i64)>,
    /// Delays (ns) of the recent frames, a ring.
    window: [i64; WINDOW],
    len: usize,
    next: usize,
    skew: i64,
}

impl SkewEstimator {
    /// Forgets the base (the next frame becomes it).
    pub(crate) fn reset(&mut self) {
        *self = SkewEstimator::default();
    }

    /// The first packet of the frame with relative timestamp `rel` arrived at `now`.
    pub(crate) fn observe(&mut self, rel: i64, now: Instant) {
        let Some((at, base_rel)) = self.base else {
            self.base = Some((now, rel));
            self.skew = 0;
            self.window[0] = 0;
            (self.len, self.next) = (1, 1);
            return;
        };
        let delay = signed_ns(at, now).saturating_sub(ticks_to_ns(rel - base_rel));
        if (delay - self.skew).abs() > RESET_NS {
            self.reset();
            self.observe(rel, now);
            return;
        }
        self.window[self.next] = delay;
        self.next = (self.next + 1) % WINDOW;
        let filling = self.len < WINDOW;
        self.len = (self.len + 1).min(WINDOW);
        let min = self.window[..self.len]
            .iter()
            .copied()
            .min()
            .unwrap_or(delay);
        self.skew = if filling {
            min
        } else {
            (min + SLIDE * self.skew) / (SLIDE + 1)
        };
    }

    /// When the frame with relative timestamp `rel` nominally arrives (its least-delayed
    /// arrival), once a frame has come.
    pub(crate) fn nominal(&self, rel: i64) -> Option<Instant> {
        let (at, base_rel) = self.base?;
        Some(offset(
            at,
            ticks_to_ns(rel - base_rel).saturating_add(self.skew),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Simulates `frames` frames at 30 fps arriving at `rate` × the sender's pace plus a
    /// delay pattern; returns the worst |nominal − least possible arrival| in ms.
    fn worst_error(rate: f64, frames: i64, delay_ms: impl Fn(i64) -> f64) -> f64 {
        let t0 = Instant::now();
        let mut s = SkewEstimator::default();
        let mut worst = 0.0f64;
        for k in 0..frames {
            let ideal = k as f64 / 30.0 * rate;
            let arrival = t0 + Duration::from_secs_f64(ideal + delay_ms(k) / 1e3);
            s.observe(k * 3000, arrival);
            if k > 64 {
                let nominal = s.nominal(k * 3000).unwrap();
                let ideal_at = t0 + Duration::from_secs_f64(ideal);
                let err = signed_ns(ideal_at, nominal) as f64 / 1e6;
                worst = worst.max(err.abs());
            }
        }
        worst
    }

    #[test]
    fn the_nominal_time_follows_a_drifting_sender_for_an_hour() {
        for rate in [1.0001, 0.9999, 1.0] {
            let worst = worst_error(rate, 30 * 3600, |_| 0.0);
            assert!(worst < 2.0, "rate {rate}: off by {worst} ms");
        }
    }

    #[test]
    fn jitter_is_ignored_and_a_slow_first_packet_is_forgotten() {
        // Frame 0 is 80 ms late, then every frame 0-20 ms late: the nominal time is the
        // least-delayed arrival, within the jitter's floor.
        let worst = worst_error(1.0, 3000, |k| {
            if k == 0 {
                80.0
            } else {
                ((k * 7919) % 21) as f64
            }
        });
        assert!(worst < 1.0, "off by {worst} ms");
    }
}
