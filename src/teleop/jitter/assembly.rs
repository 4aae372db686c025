//! Frames in progress: each frame's picture and received-pixel mask (planes taken from a
//! pool and given back, so that a warmed-up buffer allocates nothing), and whether its
//! packets are all in, from their RTP sequence numbers.

use std::time::Instant;

use crate::plane::Plane;

/// Frame-sized planes kept for reuse.
#[derive(Debug, Default)]
pub(crate) struct PlanePool {
    free: Vec<Plane<u8>>,
}

impl PlanePool {
    /// A plane of `width × height` (contents unspecified unless `fill` is given).
    pub(crate) fn take(&mut self, width: usize, height: usize, fill: Option<u8>) -> Plane<u8> {
        match self.free.pop() {
            Some(mut plane) => {
                if plane.dims() != (width, height) {
                    plane.reshape(width, height, 0);
                }
                if let Some(v) = fill {
                    plane.data_mut().fill(v);
                }
                plane
            }
            None => Plane::filled(width, height, fill.unwrap_or(0)),
        }
    }

    /// Gives a plane back.
    pub(crate) fn give(&mut self, plane: Plane<u8>) {
        self.free.push(plane);
    }

    /// Drops every kept plane (the frame size changed).
    pub(crate) fn clear(&mut self) {
        self.free.clear();
    }
}

/// One frame being assembled.
#[derive(Debug)]
pub(crate) struct Assembly {
    /// Timestamp relative to the stream's origin.
    pub rel: i64,
    /// The picture so far (pixels not received are unspecified).
    pub frame: Plane<u8>,
    /// 1 where a pixel was received.
    pub mask: Plane<u8>,
    /// When its last packet came.
    pub last_arrival: Instant,
    /// Packets written into it.
    pub packets: u64,
    /// Lowest extended sequence number among its packets.
    pub first_seq: u64,
    /// Extended sequence number of its first packet, once known (a segment at line 0,
    /// offset 0, or the packet after the previous frame's marker).
    pub start_seq: Option<u64>,
    /// Extended sequence number of its marker packet, once it came.
    pub marker_seq: Option<u64>,
}

impl Assembly {
    /// True when its packets from the first to the marker all came (no duplicate is ever
    /// counted: the buffer refuses them).
    pub(crate) fn complete(&self) -> bool {
        match (self.start_seq, self.marker_seq) {
            (Some(start), Some(end)) => {
                end >= start && self.first_seq == start && self.packets == end - start + 1
            }
            _ => false,
        }
    }
}

/// What a packet brings to a frame besides its pixels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PacketInfo {
    /// Extended sequence number.
    pub seq: u64,
    /// The marker bit.
    pub marker: bool,
    /// Its first segment starts the frame.
    pub starts_frame: bool,
    /// Arrival.
    pub now: Instant,
}

/// The frames in progress, at most `limit`.
#[derive(Debug)]
pub(crate) struct Frames {
    pending: Vec<Assembly>,
    limit: usize,
    pool: PlanePool,
    /// Relative timestamp and marker sequence number of the newest frame that was shown
    /// (the frame after it starts right after that marker).
    shown_marker: Option<(i64, u64)>,
}

/// The frame a packet goes into.
pub(crate) enum Slot {
    /// An existing frame, by index.
    Existing(usize),
    /// A new frame was started (its first packet), by index.
    New(usize),
    /// No room: every slot holds an earlier frame.
    Full,
}

impl Frames {
    /// Room for `limit` frames in progress.
    pub(crate) fn new(limit: usize) -> Self {
        Frames {
            pending: Vec::with_capacity(limit),
            limit,
            pool: PlanePool::default(),
            shown_marker: None,
        }
    }

    /// The plane pool (for the shown history).
    pub(crate) fn pool(&mut self) -> &mut PlanePool {
        &mut self.pool
    }

    /// Frames in progress.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.pending.len()
    }

    /// Gives every frame's planes back and forgets the last marker.
    pub(crate) fn clear(&mut self) {
        for a in self.pending.drain(..) {
            self.pool.give(a.frame);
            self.pool.give(a.mask);
        }
        self.shown_marker = None;
    }

    /// The slot of the frame `rel`, starting one of `width × height` if needed. When full,
    /// the frame furthest ahead gives way to an earlier one.
    pub(crate) fn slot(&mut self, rel: i64, width: usize, height: usize, now: Instant) -> Slot {
        if let Some(i) = self.pending.iter().position(|a| a.rel == rel) {
            return Slot::Existing(i);
        }
        if self.pending.len() >= self.limit {
            let Some((far, _)) = self.pending.iter().enumerate().max_by_key(|(_, a)| a.rel) else {
                return Slot::Full;
            };
            if self.pending[far].rel < rel {
                return Slot::Full;
            }
            let gone = self.pending.swap_remove(far);
            self.pool.give(gone.frame);
            self.pool.give(gone.mask);
        }
        let frame = self.pool.take(width, height, None);
        let mask = self.pool.take(width, height, Some(0));
        self.pending.push(Assembly {
            rel,
            frame,
            mask,
            last_arrival: now,
            packets: 0,
            first_seq: u64::MAX,
            start_seq: None,
            marker_seq: None,
        });
        Slot::New(self.pending.len() - 1)
    }

    /// The frame at `index` (from [`Frames::slot`]).
    pub(crate) fn get_mut(&mut self, index: usize) -> &mut Assembly {
        &mut self.pending[index]
    }

    /// Notes a packet written into the frame at `index`.
    pub(crate) fn note(&mut self, index: usize, info: PacketInfo) {
        let a = &mut self.pending[index];
        a.packets += 1;
        a.last_arrival = info.now;
        a.first_seq = a.first_seq.min(info.seq);
        if info.starts_frame {
            a.start_seq = Some(info.seq);
        }
        if info.marker {
            a.marker_seq = Some(info.seq);
        }
    }

    /// The earliest frame in progress, with whether it is complete.
    pub(crate) fn first(&self) -> Option<(&Assembly, bool)> {
        let a = self.pending.iter().min_by_key(|a| a.rel)?;
        Some((a, self.is_complete(a)))
    }

    fn is_complete(&self, a: &Assembly) -> bool {
        if a.complete() {
            return true;
        }
        // Its start follows the marker of the frame before it (in progress or shown).
        let before = self
            .pending
            .iter()
            .filter(|b| b.rel < a.rel)
            .max_by_key(|b| b.rel)
            .map(|b| (b.rel, b.marker_seq))
            .or(self.shown_marker.map(|(rel, seq)| (rel, Some(seq))));
        let Some((_, Some(marker))) = before else {
            return false;
        };
        let start = marker + 1;
        matches!(a.marker_seq, Some(end) if end >= start
            && a.first_seq == start
            && a.packets == end - start + 1)
    }

    /// Removes the frame `rel` (to show it), with whether it is complete.
    pub(crate) fn remove(&mut self, rel: i64) -> Option<(Assembly, bool)> {
        let i = self.pending.iter().position(|a| a.rel == rel)?;
        let complete = self.is_complete(&self.pending[i]);
        let a = self.pending.swap_remove(i);
        if let Some(seq) = a.marker_seq {
            self.shown_marker = Some((a.rel, seq));
        }
        Some((a, complete))
    }

    /// Notes that slot `rel` was shown without a frame (predicted): the marker before it
    /// no longer tells where the next frame starts.
    pub(crate) fn skipped(&mut self, rel: i64) {
        if self.shown_marker.is_some_and(|(r, _)| r < rel) {
            self.shown_marker = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(seq: u64, marker: bool, starts_frame: bool, now: Instant) -> PacketInfo {
        PacketInfo {
            seq,
            marker,
            starts_frame,
            now,
        }
    }

    #[test]
    fn a_frame_is_complete_when_every_packet_from_its_start_to_its_marker_came() {
        let t = Instant::now();
        let mut frames = Frames::new(4);
        let Slot::New(i) = frames.slot(0, 4, 2, t) else {
            panic!("a new frame")
        };
        frames.note(i, info(10, false, true, t));
        frames.note(i, info(12, true, false, t));
        assert!(!frames.first().unwrap().1, "11 missing");
        frames.note(i, info(11, false, false, t));
        assert!(frames.first().unwrap().1);
        // The next frame has no start segment but follows the shown one's marker.
        let (shown, complete) = frames.remove(0).unwrap();
        assert!(complete);
        frames.pool().give(shown.frame);
        frames.pool().give(shown.mask);
        let Slot::New(j) = frames.slot(3000, 4, 2, t) else {
            panic!("a new frame")
        };
        frames.note(j, info(14, true, false, t));
        frames.note(j, info(13, false, false, t));
        assert!(frames.first().unwrap().1);
        assert_eq!(
            frames.first().unwrap().0.mask,
            Plane::new(4, 2),
            "reused mask cleared"
        );
    }

    #[test]
    fn a_full_buffer_lets_the_furthest_frame_give_way_to_an_earlier_one() {
        let t = Instant::now();
        let mut frames = Frames::new(2);
        assert!(matches!(frames.slot(6000, 2, 2, t), Slot::New(_)));
        assert!(matches!(frames.slot(9000, 2, 2, t), Slot::New(_)));
        assert!(matches!(frames.slot(12_000, 2, 2, t), Slot::Full));
        assert!(matches!(frames.slot(3000, 2, 2, t), Slot::New(_)));
        assert_eq!(frames.len(), 2);
        assert_eq!(frames.first().unwrap().0.rel, 3000);
    }
}
