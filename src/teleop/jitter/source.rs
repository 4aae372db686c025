//! The source a stream is locked to (RFC 3550 §8.2: one SSRC at a time) and when another
//! one takes over: after the locked source has been silent for a timeout (RFC 3550
//! §6.3.5's timed-out member) and the new one has delivered one complete frame, whose
//! packets are held meanwhile and then replayed.

use std::time::{Duration, Instant};

use crate::teleop::jitter::held::Held;

/// Packets of a new source held while its first complete frame comes in.
const MAX_CANDIDATE_PACKETS: usize = 4096;

/// What to do with a packet, from its SSRC.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum SourceVerdict {
    /// From the locked source (or the first source seen, now locked).
    Locked,
    /// From another source: held until it proves itself.
    Held,
    /// From another source whose packets cannot be held (the store is full): refused.
    Refused,
    /// Another source delivered a complete frame after the locked one timed out: it is
    /// locked now; replay [`SourceLock::take_held`] as if it had just arrived.
    Relocked,
}

/// What the lock needs to know of a packet from another source.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Foreign {
    /// Its SSRC.
    pub ssrc: u32,
    /// Its sequence number.
    pub sequence: u16,
    /// The marker bit (last packet of a frame).
    pub marker: bool,
    /// True when its first line segment starts the frame (line 0, offset 0).
    pub starts_frame: bool,
}

/// A source that is not the locked one, and its frame in progress.
#[derive(Debug, Default)]
struct Candidate {
    ssrc: u32,
    /// Sequence number expected next in the current frame, when its start is known and
    /// no packet of it is missing so far.
    next: Option<u16>,
    /// Packets of the current frame (held for the replay).
    held: Held,
}

/// The SSRC lock of one stream.
#[derive(Debug)]
pub(crate) struct SourceLock {
    timeout: Duration,
    ssrc: Option<u32>,
    last_accepted: Option<Instant>,
    candidate: Option<Candidate>,
    /// Packets of candidates dropped (not replayed) since the last call to
    /// [`SourceLock::take_discarded`].
    discarded: u64,
}

impl SourceLock {
    /// A lock that lets another source take over after `timeout` of silence.
    pub(crate) fn new(timeout: Duration) -> Self {
        SourceLock {
            timeout,
            ssrc: None,
            last_accepted: None,
            candidate: None,
            discarded: 0,
        }
    }

    /// The locked SSRC.
    pub(crate) fn ssrc(&self) -> Option<u32> {
        self.ssrc
    }

    /// When the last packet of the locked source was accepted.
    pub(crate) fn last_accepted(&self) -> Option<Instant> {
        self.last_accepted
    }

    /// A packet of the locked source was accepted at `now` (a sign of life).
    pub(crate) fn accepted(&mut self, now: Instant) {
        self.last_accepted = Some(now);
    }

    /// Packets of other sources given up since the last call (count them as refused).
    pub(crate) fn take_discarded(&mut self) -> u64 {
        std::mem::take(&mut self.discarded)
    }

    /// Decides on a packet with `ssrc`; `foreign` describes it when it is not the locked
    /// source's (called only then), `bytes` are held for the replay.
    pub(crate) fn check(
        &mut self,
        ssrc: u32,
        now: Instant,
        bytes: &[u8],
        foreign: impl FnOnce() -> Foreign,
    ) -> SourceVerdict {
        match self.ssrc {
            None => {
                self.ssrc = Some(ssrc);
                return SourceVerdict::Locked;
            }
            Some(locked) if locked == ssrc => return SourceVerdict::Locked,
            Some(_) => {}
        }
        let f = foreign();
        let candidate = match &mut self.candidate {
            Some(c) if c.ssrc == f.ssrc => c,
            other => {
                if let Some(old) = other.as_mut() {
                    self.discarded += old.held.clear() as u64;
                }
                let c = other.get_or_insert_with(Candidate::default);
                c.ssrc = f.ssrc;
                c.next = None;
                c
            }
        };
        if f.starts_frame {
            // A new frame: what was held of an earlier, incomplete one is of no use.
            self.discarded += candidate.held.clear() as u64;
            candidate.next = Some(f.sequence);
        }
        if candidate.next != Some(f.sequence) {
            candidate.next = None;
        }
        if !candidate.held.push(bytes, now, MAX_CANDIDATE_PACKETS) {
            self.discarded += candidate.held.clear() as u64;
            candidate.next = None;
            return SourceVerdict::Refused;
        }
        let complete = f.marker && candidate.next.is_some();
        candidate.next = candidate.next.map(|s| s.wrapping_add(1));
        if f.marker {
            if !complete {
                self.discarded += candidate.held.clear() as u64;
            }
            // The packet after a marker starts the next frame.
            candidate.next = Some(f.sequence.wrapping_add(1));
        }
        let timed_out = self
            .last_accepted
            .is_none_or(|at| now.saturating_duration_since(at) >= self.timeout);
        if complete && timed_out {
            self.ssrc = Some(f.ssrc);
            self.last_accepted = None;
            return SourceVerdict::Relocked;
        }
        if complete {
            // The locked source is not timed out yet: wait for a later frame.
            self.discarded += candidate.held.clear() as u64;
        }
        SourceVerdict::Held
    }

    /// The packets of the newly locked source's first complete frame (after
    /// [`SourceVerdict::Relocked`]); the candidate is forgotten.
    pub(crate) fn take_held(&mut self) -> Option<Held> {
        self.candidate.take().map(|c| c.held)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn foreign(ssrc: u32, sequence: u16, marker: bool, starts_frame: bool) -> Foreign {
        Foreign {
            ssrc,
            sequence,
            marker,
            starts_frame,
        }
    }

    #[test]
    fn the_first_source_is_locked_and_others_wait_for_its_timeout_and_a_whole_frame() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut lock = SourceLock::new(ms(500));
        assert_eq!(
            lock.check(1, t0, b"a", || unreachable!()),
            SourceVerdict::Locked
        );
        lock.accepted(t0);
        // Source 2 sends a whole frame 100 ms later: source 1 is not timed out.
        let t = t0 + ms(100);
        assert_eq!(
            lock.check(2, t, b"x", || foreign(2, 7, false, true)),
            SourceVerdict::Held
        );
        assert_eq!(
            lock.check(2, t, b"y", || foreign(2, 8, true, false)),
            SourceVerdict::Held
        );
        assert_eq!(lock.ssrc(), Some(1));
        // 600 ms after source 1's last packet, a frame of source 2 with a hole (9 lost).
        let t = t0 + ms(600);
        lock.check(2, t, b"p", || foreign(2, 10, false, false));
        assert_eq!(
            lock.check(2, t, b"q", || foreign(2, 11, true, false)),
            SourceVerdict::Held
        );
        // Then a whole one: taken over, its packets replayed.
        assert_eq!(
            lock.check(2, t, b"r", || foreign(2, 12, false, true)),
            SourceVerdict::Held
        );
        assert_eq!(
            lock.check(2, t, b"s", || foreign(2, 13, true, false)),
            SourceVerdict::Relocked
        );
        assert_eq!(lock.ssrc(), Some(2));
        let held = lock.take_held().unwrap();
        let replay: Vec<&[u8]> = held.iter().map(|(_, b)| b).collect();
        assert_eq!(replay, [&b"r"[..], &b"s"[..]]);
        // x, y (source 1 alive), then p, q (incomplete) were given up.
        assert_eq!(lock.take_discarded(), 4);
    }

    #[test]
    fn a_frame_following_a_marker_is_whole_without_a_start_segment() {
        let t0 = Instant::now();
        let mut lock = SourceLock::new(Duration::ZERO);
        lock.check(1, t0, b"a", || unreachable!());
        lock.accepted(t0);
        // Joined mid-frame: the end of frame 1, then frame 2 whose first segment is not
        // at line 0 (interleaved or another payloader), complete by sequence numbers.
        lock.check(3, t0, b"m", || foreign(3, 50, true, false));
        lock.check(3, t0, b"n", || foreign(3, 51, false, false));
        assert_eq!(
            lock.check(3, t0, b"o", || foreign(3, 52, true, false)),
            SourceVerdict::Relocked
        );
    }
}
