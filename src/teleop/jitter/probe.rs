//! The frame size of a stream that did not announce it: packets are held until a marker
//! packet closes a frame, and the size is the extent of that frame's line segments, within
//! a cap (a forged line number must not make the buffers grow).

use std::time::Instant;

use crate::teleop::jitter::held::Held;
use crate::teleop::rfc4175::{Geometry, Payload, Segment, parse_payload_into};
use crate::teleop::rtp::{PacketError, parse};

/// Packets held before the frame size is known (bounded).
pub(crate) const MAX_PROBE_PACKETS: usize = 4096;

/// The first row below `segment`: a 4:2:0 segment covers a pair of luma lines, a 4:2:2 one
/// a single line. (The sampling itself is not in the packets: it is the cap's, from the
/// session description; without one, 4:2:0.)
pub(crate) fn segment_bottom(segment: &Segment) -> usize {
    segment.line + segment.sampling().rows_per_line()
}

/// What the packets of one frame say about the size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Learned {
    /// The frame's extent.
    Size(Geometry),
    /// No usable segment.
    Nothing,
    /// A segment lies outside the cap.
    TooLarge,
}

/// Learns the frame size from the packets of one complete frame.
#[derive(Debug)]
pub(crate) struct GeometryProbe {
    /// The largest frame accepted: segments outside it are refused.
    cap: Geometry,
    held: Held,
    payload: Payload,
}

impl GeometryProbe {
    /// A probe that learns sizes up to `cap`.
    pub(crate) fn new(cap: Geometry) -> Self {
        GeometryProbe {
            cap,
            held: Held::default(),
            payload: Payload::default(),
        }
    }

    /// The largest size it learns.
    pub(crate) fn cap(&self) -> Geometry {
        self.cap
    }

    /// Holds a packet; returns false when the store was full (the packet is refused).
    pub(crate) fn hold(&mut self, bytes: &[u8], now: Instant) -> bool {
        self.held.push(bytes, now, MAX_PROBE_PACKETS)
    }

    /// Forgets the held packets; returns how many there were.
    pub(crate) fn clear(&mut self) -> usize {
        self.held.clear()
    }

    /// The size of the frame with timestamp `ts` from its held packets.
    pub(crate) fn learn(&mut self, ts: u32) -> Learned {
        let (mut width, mut height) = (0, 0);
        for (_, bytes) in self.held.iter() {
            let Ok(p) = parse(bytes) else { continue };
            if p.header.timestamp != ts {
                continue;
            }
            match parse_payload_into(p.payload, self.cap, &mut self.payload) {
                Ok(()) => {
                    for s in &self.payload.segments {
                        width = usize::max(width, s.offset + s.pixels);
                        height = usize::max(height, segment_bottom(s));
                    }
                }
                Err(PacketError::Line { .. }) => return Learned::TooLarge,
                Err(_) => {}
            }
        }
        Geometry::new(width, height).map_or(Learned::Nothing, Learned::Size)
    }

    /// Takes the held packets out (to replay them), leaving an empty store.
    pub(crate) fn take(&mut self) -> Held {
        std::mem::take(&mut self.held)
    }

    /// Gives back a store taken by [`GeometryProbe::take`] (emptied), keeping its buffers
    /// unless packets were held meanwhile.
    pub(crate) fn give_back(&mut self, mut held: Held) {
        if self.held.len() == 0 {
            held.clear();
            self.held = held;
        }
    }
}
