//! Why packets were refused: the reasons of the jitter buffer (a packet's own faults from
//! the RTP and RFC 4175 parsers, duplicates, a size that cannot be learned) and their tally,
//! summed up in one line for the operator.

use crate::teleop::rtp::PacketError;

/// Why the buffer refused a packet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// The packet is malformed, of another payload type or source, or outside the frame.
    #[error(transparent)]
    Packet(#[from] PacketError),
    /// Its sequence number was received already.
    #[error("sequence number {sequence} received twice")]
    Duplicate {
        /// The repeated number.
        sequence: u16,
    },
    /// The frame size is unknown and the packets held to learn it fill the store (no
    /// packet with the marker bit came).
    #[error("frame size not learned: {held} packets held without a frame-ending marker")]
    ProbeFull {
        /// Packets held.
        held: usize,
    },
    /// The stream's frames are larger than [`JitterOptions::max_size`](super::JitterOptions::max_size).
    #[error("frames larger than the {width}x{height} limit")]
    TooLarge {
        /// Widest frame allowed.
        width: usize,
        /// Tallest frame allowed.
        height: usize,
    },
}

/// Kinds of [`Refusal`] tallied by [`Refusals`].
const REFUSAL_KINDS: usize = 14;

fn refusal_kind(r: &Refusal) -> usize {
    match r {
        Refusal::Packet(p) => match p {
            PacketError::TooShort { .. } => 0,
            PacketError::TooLong { .. } => 1,
            PacketError::Version(_) => 2,
            PacketError::Padding(_) => 3,
            PacketError::PayloadType { .. } => 4,
            PacketError::Ssrc { .. } => 5,
            PacketError::Length(_) => 6,
            PacketError::Line { .. } => 7,
            PacketError::Window { .. } => 8,
            PacketError::TooManyLines(_) => 9,
            #[allow(unreachable_patterns)]
            _ => 10,
        },
        Refusal::Duplicate { .. } => 11,
        Refusal::ProbeFull { .. } => 12,
        Refusal::TooLarge { .. } => 13,
    }
}

/// Refused packets by reason, with the latest example of each.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Refusals {
    counts: [u64; REFUSAL_KINDS],
    examples: [Option<Refusal>; REFUSAL_KINDS],
}

/// The most frequent reason packets were refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RefusalSummary {
    /// Packets refused in all.
    pub total: u64,
    /// Packets refused for the most frequent reason.
    pub count: u64,
    /// The latest packet refused for it.
    pub example: Refusal,
}

impl std::fmt::Display for RefusalSummary {
    /// One line: `3330 packets refused: payload type 97, expected 96`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} packets refused: {}", self.total, self.example)?;
        if self.count < self.total {
            write!(f, " ({} of them; other reasons too)", self.count)?;
        }
        Ok(())
    }
}

impl Refusals {
    /// Counts `n` refusals for the reason `r`.
    pub fn note(&mut self, r: Refusal, n: u64) {
        let k = refusal_kind(&r);
        self.counts[k] += n;
        self.examples[k] = Some(r);
    }

    /// The most frequent reason, if any packet was refused.
    pub fn summary(&self) -> Option<RefusalSummary> {
        let total = self.counts.iter().sum();
        let (k, &count) = self.counts.iter().enumerate().max_by_key(|(_, c)| **c)?;
        let example = self.examples[k]?;
        (count > 0).then_some(RefusalSummary {
            total,
            count,
            example,
        })
    }
}
