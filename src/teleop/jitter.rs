//! The jitter buffer: assembles frames from RFC 4175 packets, holds them until their
//! deadline, then shows one frame per slot (real, concealed or predicted), and lets late
//! packets overwrite their lines in the kept history.
//!
//! Time is passed in, so the logic is tested without a network or a clock. Playout: the
//! first accepted packet fixes the origin (its arrival instant and RTP timestamp); a frame
//! with timestamp `ts` is due at `origin + (ts - ts0) / 90 kHz + deadline`. Slots follow one
//! another by the frame period (learned from the timestamps: the smallest positive step
//! seen). A slot whose frame sent nothing is shown as the prediction from the history.

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

use crate::plane::Plane;
use crate::predict::Predictor;
use crate::teleop::conceal::{ConcealOptions, conceal_into};
use crate::teleop::rfc4175::{Geometry, MAX_SIDE, Payload, parse_payload_into, write_segment};
use crate::teleop::rtp::{PacketError, parse};
use crate::{Error, Result};

/// The RTP clock rate of video.
pub const VIDEO_CLOCK_HZ: u32 = 90_000;

/// Settings of a [`JitterBuffer`] (and of the network receiver built on it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JitterOptions {
    /// How long after a frame's nominal arrival it is shown.
    pub deadline: Duration,
    /// How much before the deadline the buffer stops waiting, to conceal and show in time.
    pub guard: Duration,
    /// Payload type the stream uses (GStreamer's default is 96).
    pub payload_type: u8,
    /// Frame size; `None` learns it from the first frame whose marker packet arrives.
    pub geometry: Option<Geometry>,
    /// Frame period in 90 kHz ticks; `None` learns it (3000, 30 fps, until two frames came).
    pub frame_period: Option<u32>,
    /// Most frames assembled ahead of the one shown (packets further ahead are dropped).
    pub max_pending: usize,
    /// Past shown frames kept for prediction and late overwrites (at least 1).
    pub history: usize,
    /// How lost lines are filled.
    pub conceal: ConcealOptions,
    /// Most whole frames predicted in a row while nothing arrives; then the buffer waits
    /// for the link to come back instead of extrapolating further (at least 1).
    pub max_predicted_run: usize,
}

impl Default for JitterOptions {
    /// Deadline 100 ms, guard 10 ms, payload type 96, learned size and period, 16 frames
    /// ahead, 4 kept, at most 10 frames predicted in a row.
    fn default() -> Self {
        JitterOptions {
            deadline: Duration::from_millis(100),
            guard: Duration::from_millis(10),
            payload_type: 96,
            geometry: None,
            frame_period: None,
            max_pending: 16,
            history: 4,
            conceal: ConcealOptions::default(),
            max_predicted_run: 10,
        }
    }
}

/// How a shown frame was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum FrameKind {
    /// Every pixel arrived by the deadline.
    Real,
    /// Some lines were lost or late and were filled.
    Concealed {
        /// Rows with at least one filled pixel.
        lines: usize,
    },
    /// Nothing of the frame arrived: the whole frame is the prediction.
    Predicted,
}

/// One frame shown at its slot.
#[derive(Debug)]
pub struct ShownFrame<'a> {
    /// Slot number, 0 for the first frame shown.
    pub index: u64,
    /// Frame number in the stream from its timestamp: frame periods since the first frame
    /// shown (equal to `index` unless slots of a silent link were skipped).
    pub position: u64,
    /// RTP timestamp of the slot.
    pub timestamp: u32,
    /// Real, concealed or predicted.
    pub kind: FrameKind,
    /// The instant the frame was due.
    pub due: Instant,
    /// Time spent predicting and concealing it.
    pub step: Duration,
    /// The picture.
    pub frame: &'a Plane<u8>,
}

/// Counters of the link as the buffer saw it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PacketCounts {
    /// Packets accepted (in time or late).
    pub received: u64,
    /// Accepted packets whose frame had already been shown.
    pub late: u64,
    /// Packets refused: malformed, wrong version, payload type, SSRC, size or line, or
    /// too far ahead of the shown frame.
    pub dropped: u64,
}

/// A frame being assembled.
#[derive(Debug)]
struct Assembly {
    frame: Plane<u8>,
    mask: Plane<u8>,
}

/// A shown frame kept for prediction.
#[derive(Debug)]
struct Kept {
    rel: i64,
    frame: Plane<u8>,
    mask: Plane<u8>,
}

/// Packets held before the frame size is known (bounded).
const MAX_PROBE_PACKETS: usize = 4096;

/// The jitter buffer and concealing viewer, without the socket.
pub struct JitterBuffer<P: Predictor> {
    options: JitterOptions,
    predictor: P,
    geometry: Option<Geometry>,
    ssrc: Option<u32>,
    /// Arrival instant and timestamp of the first accepted packet.
    origin: Option<(Instant, u32)>,
    /// Relative timestamp (ticks since the origin) of the last shown slot.
    last_shown: Option<i64>,
    period: Option<u32>,
    pending: BTreeMap<i64, Assembly>,
    history: VecDeque<Kept>,
    probe: Vec<(Instant, Vec<u8>)>,
    shown: Plane<u8>,
    prediction: Plane<u8>,
    payload: Payload,
    counts: PacketCounts,
    slots: u64,
    last_packet: Option<Instant>,
    predicted_run: usize,
}

impl<P: Predictor> JitterBuffer<P> {
    /// A buffer that conceals with `predictor`; errors on an unusable option.
    pub fn new(options: JitterOptions, predictor: P) -> Result<Self> {
        if options.history == 0 || options.max_pending == 0 || options.max_predicted_run == 0 {
            return Err(Error::Parameter {
                name: "history / max_pending / max_predicted_run",
                value: format!(
                    "{} / {} / {}",
                    options.history, options.max_pending, options.max_predicted_run
                ),
                expected: "at least 1 frame each",
            });
        }
        if options.frame_period == Some(0) {
            return Err(Error::Parameter {
                name: "frame period",
                value: "0".into(),
                expected: "at least one 90 kHz tick",
            });
        }
        Ok(JitterBuffer {
            options,
            predictor,
            geometry: options.geometry,
            ssrc: None,
            origin: None,
            last_shown: None,
            period: options.frame_period,
            pending: BTreeMap::new(),
            history: VecDeque::new(),
            probe: Vec::new(),
            shown: Plane::new(0, 0),
            prediction: Plane::new(0, 0),
            payload: Payload::default(),
            counts: PacketCounts::default(),
            slots: 0,
            last_packet: None,
            predicted_run: 0,
        })
    }

    /// The packet counters so far.
    pub fn counts(&self) -> PacketCounts {
        self.counts
    }

    /// The frame size, once known.
    pub fn geometry(&self) -> Option<Geometry> {
        self.geometry
    }

    /// When the last packet came (accepted or not).
    pub fn last_packet(&self) -> Option<Instant> {
        self.last_packet
    }

    /// The frame period in ticks (learned or given; 3000 until known).
    pub fn period(&self) -> u32 {
        self.period.unwrap_or(VIDEO_CLOCK_HZ / 30)
    }

    /// Takes one datagram that arrived at `now`. A refused packet is counted as dropped and
    /// its reason returned; it never changes the frames.
    pub fn push(&mut self, bytes: &[u8], now: Instant) -> Result<(), PacketError> {
        self.last_packet = Some(now);
        let outcome = self.accept(bytes, now);
        if outcome.is_err() {
            self.counts.dropped += 1;
        }
        outcome
    }

    fn accept(&mut self, bytes: &[u8], now: Instant) -> Result<(), PacketError> {
        let packet = parse(bytes)?;
        packet.check(self.options.payload_type, self.ssrc)?;
        let Some(geometry) = self.geometry else {
            return self.probe(bytes, now, packet.header.marker, packet.header.timestamp);
        };
        parse_payload_into(packet.payload, geometry, &mut self.payload)?;
        let ts = packet.header.timestamp;
        self.ssrc.get_or_insert(packet.header.ssrc);
        let &mut (_, ts0) = self.origin.get_or_insert((now, ts));
        // Relative timestamp, unwrapped near the last shown slot (or the origin).
        let anchor = self.last_shown.unwrap_or(0);
        let anchor_ts = ts0.wrapping_add(anchor as u32);
        let rel = anchor + i64::from(ts.wrapping_sub(anchor_ts) as i32);
        if self.last_shown.is_some_and(|last| rel <= last) {
            return self.overwrite_history(rel, packet.payload);
        }
        if rel < 0 && self.last_shown.is_none() {
            // Older than the first packet before anything was shown: move the origin back.
            self.rebase(rel);
            return self.accept(bytes, now);
        }
        let horizon = i64::from(self.period()) * self.options.max_pending as i64;
        if rel - self.last_shown.unwrap_or(rel) > horizon {
            return Err(PacketError::Window {
                ahead: rel - self.last_shown.unwrap_or(rel),
            });
        }
        self.learn_period(rel);
        if !self.pending.contains_key(&rel) && self.pending.len() >= self.options.max_pending {
            return Err(PacketError::Window {
                ahead: rel - self.last_shown.unwrap_or(0),
            });
        }
        let (w, h) = (geometry.width(), geometry.height());
        let assembly = self.pending.entry(rel).or_insert_with(|| Assembly {
            frame: Plane::new(w, h),
            mask: Plane::new(w, h),
        });
        for segment in &self.payload.segments {
            write_segment(
                packet.payload,
                segment,
                &mut assembly.frame,
                &mut assembly.mask,
            );
        }
        self.counts.received += 1;
        Ok(())
    }

    /// Moves the origin so that relative timestamp `rel` becomes 0.
    fn rebase(&mut self, rel: i64) {
        if let Some((at, ts0)) = self.origin {
            let ticks = (-rel) as u64;
            let back = Duration::from_nanos(ticks * 1_000_000_000 / u64::from(VIDEO_CLOCK_HZ));
            let at = at.checked_sub(back).unwrap_or(at);
            self.origin = Some((at, ts0.wrapping_add(rel as u32)));
            self.pending = std::mem::take(&mut self.pending)
                .into_iter()
                .map(|(k, v)| (k - rel, v))
                .collect();
        }
    }

    fn learn_period(&mut self, rel: i64) {
        if self.options.frame_period.is_some() {
            return;
        }
        let neighbours = [
            self.pending.range(..rel).next_back().map(|(&k, _)| k),
            self.pending.range(rel + 1..).next().map(|(&k, _)| k),
            self.last_shown,
        ];
        for other in neighbours.into_iter().flatten() {
            let step = (rel - other).unsigned_abs();
            if step > 0 && step <= u64::from(VIDEO_CLOCK_HZ) {
                let step = step as u32;
                self.period = Some(self.period.map_or(step, |p| p.min(step)));
            }
        }
    }

    /// A late packet: its lines overwrite the kept frame, so the next prediction starts
    /// from the truth.
    fn overwrite_history(&mut self, rel: i64, payload: &[u8]) -> Result<(), PacketError> {
        self.counts.received += 1;
        self.counts.late += 1;
        if let Some(kept) = self.history.iter_mut().find(|k| k.rel == rel) {
            for segment in &self.payload.segments {
                write_segment(payload, segment, &mut kept.frame, &mut kept.mask);
            }
        }
        Ok(())
    }

    /// Before the size is known: hold packets until a marker packet closes a frame, then
    /// take the size from that frame's line headers and replay them all.
    fn probe(
        &mut self,
        bytes: &[u8],
        now: Instant,
        marker: bool,
        ts: u32,
    ) -> Result<(), PacketError> {
        if self.probe.len() >= MAX_PROBE_PACKETS {
            self.probe.remove(0);
            self.counts.dropped += 1;
        }
        self.probe.push((now, bytes.to_vec()));
        if !marker {
            return Ok(());
        }
        let loose = Geometry::new(MAX_SIDE, MAX_SIDE).ok();
        let (mut width, mut height) = (0, 0);
        let mut payload = Payload::default();
        for (_, held) in &self.probe {
            let Ok(p) = parse(held) else { continue };
            if p.header.timestamp != ts {
                continue;
            }
            let Some(loose) = loose else { continue };
            if parse_payload_into(p.payload, loose, &mut payload).is_ok() {
                for s in &payload.segments {
                    width = width.max(s.offset + s.pixels);
                    height = height.max(s.line + 2);
                }
            }
        }
        let Ok(geometry) = Geometry::new(width, height) else {
            return Ok(());
        };
        self.geometry = Some(geometry);
        for (at, held) in std::mem::take(&mut self.probe) {
            let _ = self.push(&held, at);
        }
        // This packet was counted by its replay, not by the call that brought it.
        self.last_packet = Some(now);
        Ok(())
    }

    /// The relative timestamp of the next slot, if one can be scheduled.
    fn next_slot(&self) -> Option<i64> {
        let first_pending = self.pending.keys().next().copied();
        if self.predicted_run >= self.options.max_predicted_run {
            // The link was silent: resume at the first frame that came, skipping the slots
            // of the silence (none is scheduled until one comes).
            return first_pending;
        }
        match self.last_shown {
            None => first_pending,
            Some(last) => {
                // A frame whose timestamp is within half a period of the expected one is
                // that slot's frame (senders round their timestamps).
                let period = i64::from(self.period());
                let expected = last + period;
                Some(match first_pending {
                    Some(p) if p <= expected + period / 2 => p,
                    _ => expected,
                })
            }
        }
    }

    /// The instant the next slot is due (its deadline), if one is scheduled.
    pub fn next_due(&self) -> Option<Instant> {
        let (at, _) = self.origin?;
        let rel = self.next_slot()?;
        let offset = Duration::from_nanos(
            (rel.max(0) as u64).saturating_mul(1_000_000_000) / u64::from(VIDEO_CLOCK_HZ),
        );
        Some(at + offset + self.options.deadline)
    }

    /// The instant the buffer should stop waiting and show (the deadline less the guard).
    pub fn next_wake(&self) -> Option<Instant> {
        let due = self.next_due()?;
        Some(due.checked_sub(self.options.guard).unwrap_or(due))
    }

    /// Shows the next slot now, whatever has arrived: returns `None` when no slot is
    /// scheduled yet (nothing received). Errors only if the predictor fails.
    pub fn show(&mut self) -> Result<Option<ShownFrame<'_>>> {
        let (Some(rel), Some(due), Some(geometry)) =
            (self.next_slot(), self.next_due(), self.geometry)
        else {
            return Ok(None);
        };
        let started = Instant::now();
        let (w, h) = (geometry.width(), geometry.height());
        let (ts0, history_len) = (
            self.origin.map_or(0, |(_, ts)| ts),
            self.predictor.history_len().max(1),
        );
        let has_history = !self.history.is_empty();
        if has_history {
            let past: Vec<&Plane<u8>> = self
                .history
                .iter()
                .take(history_len)
                .map(|k| &k.frame)
                .collect();
            self.predictor.predict_into(&past, &mut self.prediction)?;
        }
        let prediction = has_history.then_some(&self.prediction);
        let (kind, mask) = match self.pending.remove(&rel) {
            Some(assembly) => {
                let Assembly { frame, mask } = assembly;
                self.shown = frame;
                let report =
                    conceal_into(&mut self.shown, &mask, prediction, &self.options.conceal)?;
                let kind = if report.lines == 0 {
                    FrameKind::Real
                } else {
                    FrameKind::Concealed {
                        lines: report.lines,
                    }
                };
                (kind, mask)
            }
            None => {
                match prediction {
                    Some(p) => self.shown.clone_from(p),
                    None => self.shown = Plane::filled(w, h, 128),
                }
                (FrameKind::Predicted, Plane::new(w, h))
            }
        };
        if self.history.len() >= self.options.history {
            self.history.pop_back();
        }
        self.history.push_front(Kept {
            rel,
            frame: self.shown.clone(),
            mask,
        });
        self.last_shown = Some(rel);
        self.predicted_run = match kind {
            FrameKind::Predicted => self.predicted_run + 1,
            _ => 0,
        };
        let index = self.slots;
        let period = i64::from(self.period());
        let position = ((rel.max(0) + period / 2) / period) as u64;
        self.slots += 1;
        Ok(Some(ShownFrame {
            index,
            position,
            timestamp: ts0.wrapping_add(rel as u32),
            kind,
            due,
            step: started.elapsed(),
            frame: &self.shown,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predict::Repeat;
    use crate::teleop::rfc4175::{LineOrder, PacketBatch, Packetizer, PacketizerOptions};

    const W: usize = 16;
    const H: usize = 12;

    fn frame(k: usize) -> Plane<u8> {
        Plane::from_fn(W, H, |x, y| (x * 3 + y * y * 7 + 11 * k) as u8)
    }

    fn packets(order: LineOrder) -> Vec<PacketBatch> {
        let geometry = Geometry::new(W, H).unwrap();
        let options = PacketizerOptions {
            mtu: 80, // a few pixel groups per packet: many packets per frame
            order,
            ssrc: 42,
            ..Default::default()
        };
        let mut p = Packetizer::new(geometry, options).unwrap();
        (0..4)
            .map(|k| p.packetize(&frame(k), 5000 + 3000 * k as u32).unwrap())
            .collect()
    }

    fn buffer(geometry: Option<Geometry>) -> JitterBuffer<Repeat> {
        let options = JitterOptions {
            geometry,
            ..Default::default()
        };
        JitterBuffer::new(options, Repeat).unwrap()
    }

    #[test]
    fn complete_frames_are_shown_real_in_order_with_a_learned_size_and_period() {
        let t0 = Instant::now();
        let mut jb = buffer(None);
        for batch in packets(LineOrder::Progressive) {
            for bytes in batch.iter() {
                jb.push(bytes, t0).unwrap();
            }
        }
        assert_eq!(jb.geometry(), Geometry::new(W, H).ok());
        assert_eq!(jb.period(), 3000);
        for k in 0..4 {
            let due = jb.next_due().unwrap();
            let offset = Duration::from_nanos(k as u64 * 100_000_000 / 3);
            assert_eq!(due, t0 + Duration::from_millis(100) + offset);
            let shown = jb.show().unwrap().unwrap();
            assert_eq!((shown.index, shown.kind), (k as u64, FrameKind::Real));
            assert_eq!(shown.timestamp, 5000 + 3000 * k as u32);
            assert_eq!(shown.frame, &frame(k));
        }
        assert_eq!(jb.counts().dropped, 0);
    }

    #[test]
    fn lost_packets_are_concealed_lost_frames_predicted_late_packets_overwrite() {
        let t0 = Instant::now();
        let mut jb = buffer(Geometry::new(W, H).ok());
        let batches = packets(LineOrder::Interleaved);
        let mut late = Vec::new();
        for (k, batch) in batches.iter().enumerate() {
            for (i, bytes) in batch.iter().enumerate() {
                match (k, i) {
                    (1, 1) => late.push(bytes.to_vec()), // held back: arrives after its slot
                    (2, _) => {}                         // frame 2 lost entirely
                    _ => jb.push(bytes, t0).unwrap(),
                }
            }
        }
        assert_eq!(jb.show().unwrap().unwrap().kind, FrameKind::Real);
        let second = jb.show().unwrap().unwrap();
        assert!(matches!(second.kind, FrameKind::Concealed { lines } if lines > 0));
        assert_ne!(second.frame, &frame(1));
        // The late packet overwrites frame 1 in the history: frame 2 (lost) is predicted by
        // repeat from the corrected frame 1, equal to the truth.
        jb.push(&late[0], t0).unwrap();
        assert_eq!(jb.counts().late, 1);
        let third = jb.show().unwrap().unwrap();
        assert_eq!(third.kind, FrameKind::Predicted);
        assert_eq!(third.timestamp, 5000 + 6000);
        assert_eq!(third.frame, &frame(1));
        let fourth = jb.show().unwrap().unwrap();
        assert_eq!((fourth.kind, fourth.frame), (FrameKind::Real, &frame(3)));
    }

    #[test]
    fn prediction_stops_after_the_longest_run_and_resumes_with_the_link() {
        let t0 = Instant::now();
        let options = JitterOptions {
            geometry: Geometry::new(W, H).ok(),
            frame_period: Some(3000),
            max_predicted_run: 2,
            ..Default::default()
        };
        let mut jb = JitterBuffer::new(options, Repeat).unwrap();
        let batches = packets(LineOrder::Progressive);
        for bytes in batches[0].iter() {
            jb.push(bytes, t0).unwrap();
        }
        assert_eq!(jb.show().unwrap().unwrap().kind, FrameKind::Real);
        for _ in 0..2 {
            assert_eq!(jb.show().unwrap().unwrap().kind, FrameKind::Predicted);
        }
        assert!(jb.next_due().is_none());
        assert!(jb.show().unwrap().is_none(), "no third prediction in a row");
        // Frame 3 is the slot after the two predicted ones; send a later one instead by
        // shifting its timestamp 10 periods on: the silent slots are skipped.
        let mut p = Packetizer::new(
            Geometry::new(W, H).unwrap(),
            PacketizerOptions {
                mtu: 80,
                ssrc: 42,
                ..Default::default()
            },
        )
        .unwrap();
        for bytes in p.packetize(&frame(3), 5000 + 3000 * 13).unwrap().iter() {
            jb.push(bytes, t0).unwrap();
        }
        let back = jb.show().unwrap().unwrap();
        assert_eq!((back.kind, back.frame), (FrameKind::Real, &frame(3)));
        assert_eq!(back.timestamp, 5000 + 3000 * 13);
        assert_eq!((back.index, back.position), (3, 13));
    }

    #[test]
    fn foreign_and_broken_packets_are_dropped_and_counted() {
        let t0 = Instant::now();
        let mut jb = buffer(Geometry::new(W, H).ok());
        let batches = packets(LineOrder::Progressive);
        let good: Vec<u8> = batches[0].iter().next().unwrap().to_vec();
        jb.push(&good, t0).unwrap();
        let mut other_ssrc = good.clone();
        other_ssrc[11] ^= 1;
        let mut other_pt = good.clone();
        other_pt[1] = 97;
        let mut v1 = good.clone();
        v1[0] = 0x40;
        let mut bad_line = good.clone();
        bad_line[16] = 0x7f; // line number high byte
        for bytes in [&other_ssrc, &other_pt, &v1, &bad_line, &good[..13].to_vec()] {
            assert!(jb.push(bytes, t0).is_err());
        }
        assert_eq!(jb.counts().dropped, 5);
        assert_eq!(jb.counts().received, 1);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(512))]

        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..1600)) {
            let mut learned = buffer(None);
            let mut known = buffer(Geometry::new(W, H).ok());
            let t0 = Instant::now();
            let _ = learned.push(&bytes, t0);
            let _ = known.push(&bytes, t0);
            let _ = known.show();
        }

        #[test]
        fn mutated_valid_packets_never_panic(
            edits in proptest::collection::vec((0usize..200, proptest::num::u8::ANY), 1..8),
            cut in 0usize..200,
        ) {
            let t0 = Instant::now();
            let mut jb = buffer(None);
            for (k, batch) in packets(LineOrder::Interleaved).iter().enumerate() {
                for (i, bytes) in batch.iter().enumerate() {
                    let mut bytes = bytes.to_vec();
                    if (k + i) % 3 == 0 {
                        for &(at, value) in &edits {
                            if let Some(b) = bytes.get_mut(at) {
                                *b = value;
                            }
                        }
                        bytes.truncate(cut.max(1));
                    }
                    let _ = jb.push(&bytes, t0);
                }
                // A mutated line header may teach a wrong size: frames still have the size
                // the buffer believes in.
                let geometry = jb.geometry().map(|g| (g.width(), g.height()));
                if let Ok(Some(shown)) = jb.show() {
                    proptest::prop_assert_eq!(Some(shown.frame.dims()), geometry);
                }
            }
        }
    }
}
