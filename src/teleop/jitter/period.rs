//! The frame period of a stream, learned from the timestamps of frames that arrived: the
//! median of the steps between the recent ones (a lost frame makes one step of two
//! periods, outvoted by the others).

/// Recent frames whose timestamps are kept.
const RECENT: usize = 16;

/// Longest step taken as a period: 10 s of the 90 kHz clock (0.1 fps).
pub(crate) const MAX_PERIOD_TICKS: i64 = 900_000;

/// The period estimate from arrived frames' relative timestamps.
#[derive(Clone, Debug, Default)]
pub(crate) struct PeriodEstimator {
    /// Relative timestamps of the most recent distinct frames, in arrival order (a ring).
    recent: [i64; RECENT],
    len: usize,
    next: usize,
    period: Option<i64>,
}

impl PeriodEstimator {
    /// Forgets every frame.
    pub(crate) fn reset(&mut self) {
        *self = PeriodEstimator::default();
    }

    /// The period in ticks, once two frames with a plausible step came.
    pub(crate) fn period(&self) -> Option<i64> {
        self.period
    }

    /// A frame with relative timestamp `rel` arrived (its first packet).
    pub(crate) fn arrived(&mut self, rel: i64) {
        if self.recent[..self.len].contains(&rel) {
            return;
        }
        self.recent[self.next] = rel;
        self.next = (self.next + 1) % RECENT;
        self.len = (self.len + 1).min(RECENT);
        let mut sorted = self.recent;
        let sorted = &mut sorted[..self.len];
        sorted.sort_unstable();
        let mut steps = [0i64; RECENT];
        let mut n = 0;
        for pair in sorted.windows(2) {
            let step = pair[1] - pair[0];
            if step > 0 && step <= MAX_PERIOD_TICKS {
                steps[n] = step;
                n += 1;
            }
        }
        if n > 0 {
            let steps = &mut steps[..n];
            steps.sort_unstable();
            // The lower median: with two candidates, the shorter step.
            self.period = Some(steps[(n - 1) / 2]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_period_is_the_median_step_of_arrived_frames_whatever_the_rate() {
        for period in [90_000i64, 11_250, 6000, 3000, 1500] {
            let mut p = PeriodEstimator::default();
            p.arrived(0);
            assert_eq!(p.period(), None, "one frame says nothing");
            p.arrived(period);
            assert_eq!(p.period(), Some(period));
            // Losses (steps of 2 periods) and a reordered frame do not move it.
            for k in [2, 3, 5, 4, 6, 7, 9, 10, 12, 13] {
                p.arrived(k * period);
                assert_eq!(p.period(), Some(period), "after frame {k}");
            }
        }
    }

    #[test]
    fn a_rate_change_is_followed_and_rounded_timestamps_stay_close() {
        let mut p = PeriodEstimator::default();
        for k in 0..16 {
            p.arrived(k * 3000);
        }
        for k in 1..=16 {
            p.arrived(45_000 + k * 1500);
        }
        assert_eq!(p.period(), Some(1500));
        // 29.97 fps: steps of 3003 and 3004 ticks.
        let mut q = PeriodEstimator::default();
        for k in 0..10i64 {
            q.arrived((k as f64 * 90_000.0 / 29.97).round() as i64);
        }
        assert!(matches!(q.period(), Some(3003 | 3004)));
    }
}
