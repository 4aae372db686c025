//! RTP sequence-number statistics of one source, after RFC 3550 appendix A.1
//! (`update_seq`: extended sequence numbers, resynchronisation after a large jump) and A.3
//! (packets expected and lost), with a window of recently seen numbers for duplicates.

/// A jump larger than this (forward) is not believed at once (RFC 3550 A.1).
const MAX_DROPOUT: u32 = 3000;
/// A packet at most this far behind the highest one is a reordered one. RFC 3550 A.1 says
/// 100; a video frame is a burst of a hundred packets or more, which a jittery link
/// reorders by more than that (and a larger value only delays believing a backward jump).
const MAX_MISORDER: u32 = 1000;
/// The extended numbers start one cycle up, so that a packet sent before the first one
/// received (reordered) still has one.
const FIRST_CYCLE: u64 = 1 << 16;
/// Sequence numbers behind the highest one remembered for duplicate detection.
const WINDOW: u64 = 1024;
const WORDS: usize = (WINDOW / 64) as usize;

/// What a sequence number means for the source's statistics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SeqVerdict {
    /// The next number, or a forward step within the dropout limit, or a reordered one.
    Valid {
        /// Extended (32 wrapped into 64) sequence number.
        extended: u64,
        /// True when it follows the highest number seen directly.
        sequential: bool,
    },
    /// Seen already (inside the window).
    Duplicate,
    /// A large jump, believed only if the next packet follows it (RFC 3550 A.1's
    /// `bad_seq`); the statistics restart then.
    Jump,
}

/// Sequence statistics of one source.
#[derive(Clone, Debug, Default)]
pub(crate) struct SequenceStats {
    started: bool,
    max_seq: u16,
    /// Count of wraps of the 16-bit number, shifted (as `cycles` in A.1).
    cycles: u64,
    base_seq: u64,
    /// The number after the last large jump (`RTP_SEQ_MOD + 1` in A.1 when none).
    bad_seq: Option<u16>,
    received: u64,
    /// Packets lost in runs that ended with a resynchronisation.
    lost_before: u64,
    duplicates: u64,
    /// Bit `i` of the window: extended number `max - i` was received.
    seen: [u64; WORDS],
}

impl SequenceStats {
    /// Forgets everything (a new source).
    pub(crate) fn reset(&mut self) {
        *self = SequenceStats::default();
    }

    fn extended_max(&self) -> u64 {
        self.cycles | u64::from(self.max_seq)
    }

    fn init(&mut self, seq: u16) {
        if self.started {
            self.lost_before += self.lost_in_run();
        }
        self.started = true;
        self.max_seq = seq;
        self.cycles = FIRST_CYCLE;
        self.base_seq = FIRST_CYCLE | u64::from(seq);
        self.bad_seq = None;
        self.received = 0;
        self.seen = [0; WORDS];
    }

    /// Classifies `seq` without recording it (a packet refused later is not counted).
    pub(crate) fn classify(&self, seq: u16) -> SeqVerdict {
        if !self.started {
            return SeqVerdict::Valid {
                extended: FIRST_CYCLE | u64::from(seq),
                sequential: true,
            };
        }
        let delta = u32::from(seq.wrapping_sub(self.max_seq));
        let max = self.extended_max();
        if delta == 0 {
            return SeqVerdict::Duplicate;
        }
        if delta < MAX_DROPOUT {
            let wrapped = seq < self.max_seq;
            let extended = if wrapped {
                self.cycles + (1 << 16)
            } else {
                self.cycles
            } | u64::from(seq);
            return SeqVerdict::Valid {
                extended,
                sequential: delta == 1,
            };
        }
        if delta <= (1 << 16) - MAX_MISORDER {
            return if self.bad_seq == Some(seq) {
                // Two in a row after the jump: the source restarted its numbering.
                SeqVerdict::Valid {
                    extended: FIRST_CYCLE | u64::from(seq),
                    sequential: true,
                }
            } else {
                SeqVerdict::Jump
            };
        }
        // Behind the highest: reordered or duplicated.
        let back = u64::from((1u32 << 16) - delta);
        let Some(extended) = max.checked_sub(back) else {
            return SeqVerdict::Valid {
                extended: 0,
                sequential: false,
            };
        };
        if back < WINDOW && self.bit(back) {
            return SeqVerdict::Duplicate;
        }
        SeqVerdict::Valid {
            extended,
            sequential: false,
        }
    }

    fn bit(&self, back: u64) -> bool {
        self.seen[(back / 64) as usize] & (1 << (back % 64)) != 0
    }

    fn set_bit(&mut self, back: u64) {
        if back < WINDOW {
            self.seen[(back / 64) as usize] |= 1 << (back % 64);
        }
    }

    /// Shifts the window by `by` numbers (the highest advanced).
    fn shift(&mut self, by: u64) {
        if by >= WINDOW {
            self.seen = [0; WORDS];
            return;
        }
        let (words, bits) = ((by / 64) as usize, by % 64);
        for i in (0..WORDS).rev() {
            let lo = i.checked_sub(words).map_or(0, |j| self.seen[j]);
            let below = i.checked_sub(words + 1).map_or(0, |j| self.seen[j]);
            self.seen[i] = if bits == 0 {
                lo
            } else {
                (lo << bits) | (below >> (64 - bits))
            };
        }
    }

    /// Records an accepted packet classified by [`SequenceStats::classify`] as `verdict`
    /// (a [`SeqVerdict::Jump`] only remembers where the jump went).
    pub(crate) fn record(&mut self, seq: u16, verdict: SeqVerdict) {
        match verdict {
            SeqVerdict::Duplicate => self.duplicates += 1,
            SeqVerdict::Jump => self.bad_seq = Some(seq.wrapping_add(1)),
            SeqVerdict::Valid { extended, .. } => {
                let delta = u32::from(seq.wrapping_sub(self.max_seq));
                let restart = self.started
                    && self.bad_seq == Some(seq)
                    && (MAX_DROPOUT..=(1 << 16) - MAX_MISORDER).contains(&delta);
                if !self.started || restart {
                    // The packet before (the jump) belongs to the new run too.
                    self.init(seq.wrapping_sub(u16::from(restart)));
                    if restart {
                        self.received = 1;
                        self.set_bit(0);
                    }
                    let delta = u64::from(u32::from(seq.wrapping_sub(self.max_seq)));
                    self.shift(delta);
                    self.max_seq = seq;
                    self.received += 1;
                    self.set_bit(0);
                    return;
                }
                let max = self.extended_max();
                if extended > max {
                    self.shift(extended - max);
                    self.cycles = extended & !0xffff;
                    self.max_seq = seq;
                    self.set_bit(0);
                } else {
                    self.set_bit(max - extended);
                    // Sent before the first one received: the run starts there (A.1 takes
                    // the first packet received as the base).
                    self.base_seq = self.base_seq.min(extended);
                }
                self.received += 1;
            }
        }
    }

    fn lost_in_run(&self) -> u64 {
        // Saturating: a restart at number 0 puts the jump's packet (65535) at the base.
        let expected = (self.extended_max() + 1).saturating_sub(self.base_seq);
        expected.saturating_sub(self.received)
    }

    /// Packets lost (RFC 3550 A.3: expected less received, never negative here because
    /// duplicates are not counted as received), over every run of the source.
    pub(crate) fn lost(&self) -> u64 {
        self.lost_before + if self.started { self.lost_in_run() } else { 0 }
    }

    /// Duplicated packets seen.
    pub(crate) fn duplicates(&self) -> u64 {
        self.duplicates
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feed(stats: &mut SequenceStats, seq: u16) -> SeqVerdict {
        let verdict = stats.classify(seq);
        stats.record(seq, verdict);
        verdict
    }

    #[test]
    fn in_order_numbers_extend_across_the_wrap_and_lose_nothing() {
        let mut s = SequenceStats::default();
        for k in 0..200u32 {
            let seq = (0xff80 + k) as u16;
            let v = feed(&mut s, seq);
            assert_eq!(
                v,
                SeqVerdict::Valid {
                    extended: FIRST_CYCLE + u64::from(0xff80 + k),
                    sequential: true
                }
            );
        }
        assert_eq!((s.lost(), s.duplicates()), (0, 0));
    }

    #[test]
    fn gaps_are_lost_reordered_fill_them_duplicates_are_caught() {
        let mut s = SequenceStats::default();
        for seq in [10u16, 11, 14, 15] {
            feed(&mut s, seq);
        }
        assert_eq!(s.lost(), 2);
        assert_eq!(
            feed(&mut s, 12),
            SeqVerdict::Valid {
                extended: FIRST_CYCLE | 12,
                sequential: false
            }
        );
        assert_eq!(s.lost(), 1);
        assert_eq!(feed(&mut s, 12), SeqVerdict::Duplicate);
        assert_eq!(feed(&mut s, 15), SeqVerdict::Duplicate);
        assert_eq!((s.lost(), s.duplicates()), (1, 2));
    }

    #[test]
    fn a_large_jump_is_believed_when_the_next_packet_follows_it() {
        let mut s = SequenceStats::default();
        for seq in 0..10u16 {
            feed(&mut s, seq);
        }
        assert_eq!(feed(&mut s, 20_000), SeqVerdict::Jump);
        assert!(matches!(
            feed(&mut s, 20_001),
            SeqVerdict::Valid {
                sequential: true,
                ..
            }
        ));
        assert_eq!(
            feed(&mut s, 20_002),
            SeqVerdict::Valid {
                extended: FIRST_CYCLE | 20_002,
                sequential: true
            }
        );
        // Nothing is lost in either run: 0..10, then 20_000..=20_002.
        assert_eq!(s.lost(), 0);
        assert_eq!(feed(&mut s, 20_000), SeqVerdict::Duplicate);
    }

    #[test]
    fn a_video_burst_reordered_by_a_jittery_link_loses_nothing() {
        // A frame of 300 packets from 65_400 (across the wrap) arrives in blocks of 50
        // taken from the end first: reordered by up to 250, nothing lost.
        let mut s = SequenceStats::default();
        for block in (0..6u16).rev() {
            for i in 0..50u16 {
                let v = feed(&mut s, 65_400u16.wrapping_add(block * 50 + i));
                assert!(matches!(v, SeqVerdict::Valid { .. }), "{v:?}");
            }
        }
        assert_eq!((s.lost(), s.duplicates()), (0, 0));
        feed(&mut s, 65_400u16.wrapping_add(305)); // 300..=304 lost
        assert_eq!(s.lost(), 5);
    }

    proptest::proptest! {
        /// Any order of any numbers: no panic, and never more lost than the numbers span.
        #[test]
        fn arbitrary_numbers_never_panic(seqs in proptest::collection::vec(proptest::num::u16::ANY, 0..300)) {
            let mut s = SequenceStats::default();
            for seq in seqs {
                feed(&mut s, seq);
            }
            proptest::prop_assert!(s.lost() <= 300 * 65_536);
        }
    }
}
