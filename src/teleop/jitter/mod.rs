//! The jitter buffer: assembles frames from RFC 4175 packets of one source, shows one
//! frame per slot (real, concealed or predicted), and lets late packets overwrite their
//! lines in the kept history.
//!
//! Time is passed in, so the logic is tested without a network or a clock. Each concern
//! lives in its own module and is tested alone:
//! - the source: `source` (SSRC lock and re-lock, RFC 3550 §8.2 / §6.3.5),
//!   `sequence` (RFC 3550 A.1 `update_seq`, A.3 loss, duplicates) and `probe` (the
//!   frame size when it was not given, within a cap);
//! - assembly: `assembly` (frames in progress, received masks, completeness from the
//!   sequence numbers, a plane pool);
//! - playout: `period` (median step between arrived frames), `skew` (GStreamer's
//!   `calculate_skew`), `playout` (deadlines, low-latency release, predicted slots).
//!
//! Rules: a frame is due [`JitterOptions::deadline`] after its nominal arrival (the
//! skew-corrected arrival of the least-delayed frames); in [`Playout::LowLatency`] a
//! complete frame that is next in order is shown as soon as its last packet is in. A slot
//! whose frame sent nothing is shown as the prediction from the history, at most
//! [`JitterOptions::max_predicted_run`] in a row, and never before the period is known.
//! A frame far ahead of the last shown one after the link was down (or in sequence with
//! the last packet) restarts the schedule there (RFC 3550 A.1's resynchronisation).
//! Another source takes over once the locked one has been silent for
//! [`JitterOptions::source_timeout`] and the new one delivered a complete frame.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::plane::Plane;
use crate::predict::Predictor;
use crate::teleop::conceal::{ConcealOptions, conceal_into};
use crate::teleop::rfc4175::{Geometry, Payload, parse_payload_into, write_segment};
use crate::teleop::rtp::{PacketError, parse};
use crate::{Error, Result};

mod assembly;
mod held;
mod period;
mod playout;
mod probe;
mod refusal;
mod sequence;
mod skew;
mod source;

use assembly::{Frames, PacketInfo, Slot};
use playout::{Candidate, Schedule};
use probe::{GeometryProbe, Learned};
use sequence::{SeqVerdict, SequenceStats};
use source::{Foreign, SourceLock, SourceVerdict};

pub use playout::Playout;
pub use refusal::{Refusal, RefusalSummary, Refusals};

/// The RTP clock rate of video.
pub const VIDEO_CLOCK_HZ: u32 = 90_000;

/// The frame period in 90 kHz ticks of a stream at `fps` frames per second (at least one
/// tick; the caller checks the rate is finite and positive).
pub fn frame_period_ticks(fps: f64) -> u32 {
    (f64::from(VIDEO_CLOCK_HZ) / fps).round().max(1.0) as u32
}

/// Past frames handed to the predictor at most.
pub const MAX_HISTORY: usize = 8;

/// Packets of the locked source refused for their line numbers in a row, with a learned
/// frame size, before the size is learned again (the sender changed it).
pub const RELEARN_AFTER: u32 = 32;

/// The largest frame a stream may announce, when its size is learned (a forged line number
/// must not make the buffers grow).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MaxSize {
    /// Widest frame, in pixels (even).
    pub width: usize,
    /// Tallest frame, in pixels (even).
    pub height: usize,
}

impl Default for MaxSize {
    /// 1920 × 1088 (1080p rounded up to whole 16-line blocks).
    fn default() -> Self {
        MaxSize {
            width: 1920,
            height: 1088,
        }
    }
}

/// Settings of a [`JitterBuffer`] (and of the network receiver built on it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JitterOptions {
    /// How long after a frame's nominal arrival it is shown at the latest.
    pub deadline: Duration,
    /// How much before the deadline the buffer stops waiting, to conceal and show in time.
    pub guard: Duration,
    /// When complete frames are shown.
    pub playout: Playout,
    /// Payload type the stream uses (GStreamer's default is 96).
    pub payload_type: u8,
    /// Frame size; `None` learns it from the first frame whose marker packet arrives.
    pub geometry: Option<Geometry>,
    /// The largest learned frame size.
    pub max_size: MaxSize,
    /// Frame period in 90 kHz ticks; `None` learns it from the frames that arrive (no
    /// frame is predicted until two have come).
    pub frame_period: Option<u32>,
    /// Most frames assembled ahead of the one shown (packets further ahead are dropped).
    pub max_pending: usize,
    /// Past shown frames kept for prediction and late overwrites (1 to [`MAX_HISTORY`]).
    pub history: usize,
    /// How lost lines are filled.
    pub conceal: ConcealOptions,
    /// Most whole frames predicted in a row while nothing arrives; then the buffer waits
    /// for the link to come back instead of extrapolating further (at least 1).
    pub max_predicted_run: usize,
    /// Silence of the locked source after which another source may take over (with its
    /// first complete frame).
    pub source_timeout: Duration,
}

impl Default for JitterOptions {
    /// Deadline 100 ms, guard 10 ms, low-latency playout, payload type 96, learned size (at
    /// most 1920 × 1088) and period, 16 frames ahead, 4 kept, at most 10 frames predicted
    /// in a row, another source after 500 ms of silence.
    fn default() -> Self {
        JitterOptions {
            deadline: Duration::from_millis(100),
            guard: Duration::from_millis(10),
            playout: Playout::LowLatency,
            payload_type: 96,
            geometry: None,
            max_size: MaxSize::default(),
            frame_period: None,
            max_pending: 16,
            history: 4,
            conceal: ConcealOptions::default(),
            max_predicted_run: 10,
            source_timeout: Duration::from_millis(500),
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
    /// shown (equal to `index` unless slots of a silent link were skipped; a new source
    /// continues after the last position).
    pub position: u64,
    /// RTP timestamp of the slot.
    pub timestamp: u32,
    /// Real, concealed or predicted.
    pub kind: FrameKind,
    /// The slot's deadline.
    pub due: Instant,
    /// When the frame's last packet came (`None` for a predicted frame): the added
    /// latency is the time from it to the frame being shown.
    pub arrived: Option<Instant>,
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
    /// Packets refused (see [`JitterBuffer::refusals`] for why).
    pub dropped: u64,
    /// Packets never received, from the sequence numbers (RFC 3550 A.3).
    pub lost: u64,
    /// Packets received twice (refused, and counted in `dropped` too).
    pub duplicates: u64,
    /// Times another source took over the stream.
    pub relocks: u64,
    /// Times the schedule restarted after the link was down.
    pub resyncs: u64,
}

/// A shown frame kept for prediction and late overwrites.
#[derive(Debug)]
struct Kept {
    rel: i64,
    frame: Plane<u8>,
    mask: Plane<u8>,
}

/// The jitter buffer and concealing viewer, without the socket.
pub struct JitterBuffer<P: Predictor> {
    options: JitterOptions,
    predictor: P,
    geometry: Option<Geometry>,
    /// The size was learned (not given): it may be learned again.
    learned: bool,
    probe: GeometryProbe,
    line_refusals: u32,
    source: SourceLock,
    sequence: SequenceStats,
    /// RTP timestamp of relative timestamp 0.
    origin_ts: Option<u32>,
    /// Highest relative timestamp seen (the anchor of the unwrapping).
    max_rel: i64,
    schedule: Schedule,
    frames: Frames,
    /// Shown frames, newest first.
    history: VecDeque<Kept>,
    prediction: Plane<u8>,
    /// Fills the unused entries of the predictor's history array.
    empty: Plane<u8>,
    payload: Payload,
    scratch: Payload,
    counts: PacketCounts,
    /// Packets lost from the sequence numbers of sources before the current one.
    lost_before: u64,
    duplicates_before: u64,
    refusals: Refusals,
    slots: u64,
    /// Stream position and relative timestamp of the first frame shown since the source
    /// was locked.
    position_base: Option<(u64, i64)>,
    next_position: u64,
    last_packet: Option<Instant>,
    first_packet: Option<Instant>,
}

impl<P: Predictor> JitterBuffer<P> {
    /// A buffer that conceals with `predictor`; errors on an unusable option.
    pub fn new(options: JitterOptions, predictor: P) -> Result<Self> {
        if options.history == 0
            || options.history > MAX_HISTORY
            || options.max_pending == 0
            || options.max_predicted_run == 0
        {
            return Err(Error::Parameter {
                name: "history / max_pending / max_predicted_run",
                value: format!(
                    "{} / {} / {}",
                    options.history, options.max_pending, options.max_predicted_run
                ),
                expected: "1 to 8 frames of history, at least 1 frame for the others",
            });
        }
        if options.frame_period == Some(0) {
            return Err(Error::Parameter {
                name: "frame period",
                value: "0".into(),
                expected: "at least one 90 kHz tick",
            });
        }
        let cap = Geometry::new(options.max_size.width, options.max_size.height)?;
        Ok(JitterBuffer {
            options,
            predictor,
            geometry: options.geometry,
            learned: false,
            probe: GeometryProbe::new(cap),
            line_refusals: 0,
            source: SourceLock::new(options.source_timeout),
            sequence: SequenceStats::default(),
            origin_ts: None,
            max_rel: 0,
            schedule: Schedule::new(
                options.playout,
                options.deadline,
                options.frame_period,
                options.max_predicted_run,
            ),
            frames: Frames::new(options.max_pending),
            history: VecDeque::with_capacity(options.history + 1),
            prediction: Plane::new(0, 0),
            empty: Plane::new(0, 0),
            payload: Payload::default(),
            scratch: Payload::default(),
            counts: PacketCounts::default(),
            lost_before: 0,
            duplicates_before: 0,
            refusals: Refusals::default(),
            slots: 0,
            position_base: None,
            next_position: 0,
            last_packet: None,
            first_packet: None,
        })
    }

    /// The packet counters so far.
    pub fn counts(&self) -> PacketCounts {
        PacketCounts {
            lost: self.lost_before + self.sequence.lost(),
            duplicates: self.duplicates_before + self.sequence.duplicates(),
            ..self.counts
        }
    }

    /// Why packets were refused.
    pub fn refusals(&self) -> &Refusals {
        &self.refusals
    }

    /// The frame size, once known.
    pub fn geometry(&self) -> Option<Geometry> {
        self.geometry
    }

    /// When the last packet came (accepted or not).
    pub fn last_packet(&self) -> Option<Instant> {
        self.last_packet
    }

    /// When the first packet came (accepted or not).
    pub fn first_packet(&self) -> Option<Instant> {
        self.first_packet
    }

    /// When the last packet of the locked source was accepted: the link's sign of life
    /// (refused packets, and packets of a source not locked yet, are not).
    pub fn last_accepted(&self) -> Option<Instant> {
        self.source.last_accepted()
    }

    /// The frame period in ticks (given or learned; 3000 until known).
    pub fn period(&self) -> u32 {
        self.schedule
            .period()
            .and_then(|p| u32::try_from(p).ok())
            .unwrap_or(VIDEO_CLOCK_HZ / 30)
    }

    /// Counts a packet refused before it reached the buffer (a truncated datagram).
    pub fn refuse(&mut self, refusal: Refusal, now: Instant) {
        self.last_packet = Some(now);
        self.first_packet.get_or_insert(now);
        self.counts.dropped += 1;
        self.refusals.note(refusal, 1);
    }

    /// Takes one datagram that arrived at `now`. A refused packet is counted as dropped and
    /// its reason returned; it never changes the frames. A packet of another source than
    /// the locked one is held (`Ok`) until that source takes over or is given up.
    pub fn push(&mut self, bytes: &[u8], now: Instant) -> Result<(), Refusal> {
        self.last_packet = Some(now);
        self.first_packet.get_or_insert(now);
        let outcome = self.accept(bytes, now);
        if let Err(r) = outcome {
            self.counts.dropped += 1;
            self.refusals.note(r, 1);
        }
        outcome
    }

    /// True when the first segment of `payload` starts a frame (line 0, offset 0).
    fn starts_frame(&mut self, payload: &[u8]) -> bool {
        let geometry = self.geometry.unwrap_or(self.probe.cap());
        parse_payload_into(payload, geometry, &mut self.scratch).is_ok()
            && self.scratch.starts_frame()
    }

    fn accept(&mut self, bytes: &[u8], now: Instant) -> Result<(), Refusal> {
        let packet = parse(bytes)?;
        packet.check(self.options.payload_type, None)?;
        let header = packet.header;
        if self.source.ssrc() != Some(header.ssrc) {
            let starts_frame = self.source.ssrc().is_some() && self.starts_frame(packet.payload);
            let foreign = || Foreign {
                ssrc: header.ssrc,
                sequence: header.sequence,
                marker: header.marker,
                starts_frame,
            };
            let verdict = self.source.check(header.ssrc, now, bytes, foreign);
            // Packets of a waiting source that the check gave up on are refused too.
            let given_up = self.source.take_discarded();
            if given_up > 0 {
                self.counts.dropped += given_up;
                let expected = self.source.ssrc().unwrap_or_default();
                let got = header.ssrc;
                self.refusals
                    .note(PacketError::Ssrc { got, expected }.into(), given_up);
            }
            match verdict {
                SourceVerdict::Locked => {}
                SourceVerdict::Held => return Ok(()),
                SourceVerdict::Refused => {
                    return Err(PacketError::Ssrc {
                        got: header.ssrc,
                        expected: self.source.ssrc().unwrap_or_default(),
                    }
                    .into());
                }
                SourceVerdict::Relocked => {
                    self.relock();
                    if let Some(held) = self.source.take_held() {
                        for (at, held_bytes) in held.iter() {
                            let _ = self.push(held_bytes, at);
                        }
                    }
                    self.last_packet = Some(now);
                    return Ok(());
                }
            }
        }
        let verdict = self.sequence.classify(header.sequence);
        if verdict == SeqVerdict::Duplicate {
            self.sequence.record(header.sequence, verdict);
            return Err(Refusal::Duplicate {
                sequence: header.sequence,
            });
        }
        let Some(geometry) = self.geometry else {
            return self.probe(bytes, now, header.marker, header.timestamp);
        };
        if let Err(e) = parse_payload_into(packet.payload, geometry, &mut self.payload) {
            if matches!(e, PacketError::Line { .. }) && self.learned {
                self.line_refusals += 1;
                if self.line_refusals >= RELEARN_AFTER {
                    self.forget_geometry();
                }
            }
            return Err(e.into());
        }
        self.line_refusals = 0;
        let ts0 = *self.origin_ts.get_or_insert(header.timestamp);
        let anchor_ts = ts0.wrapping_add(self.max_rel as u32);
        let rel = self.max_rel + i64::from(header.timestamp.wrapping_sub(anchor_ts) as i32);
        let (extended, sequential) = match verdict {
            SeqVerdict::Valid {
                extended,
                sequential,
            } => (extended, sequential),
            _ => (u64::from(header.sequence), false),
        };
        if let Some(last) = self.schedule.last_shown() {
            let ahead = rel - last;
            let horizon = self.schedule.horizon(self.options.max_pending);
            if ahead.abs() > horizon {
                if !self.link_was_down(now) && !sequential {
                    return Err(PacketError::Window { ahead }.into());
                }
                self.resync();
            } else if ahead <= 0 {
                self.sequence.record(header.sequence, verdict);
                self.source.accepted(now);
                return self.overwrite_history(rel, packet.payload);
            }
        }
        let (w, h) = (geometry.width(), geometry.height());
        let index = match self.frames.slot(rel, w, h, now) {
            Slot::Full => {
                let ahead = rel - self.schedule.last_shown().unwrap_or(rel);
                return Err(PacketError::Window { ahead }.into());
            }
            Slot::New(i) => {
                self.schedule.arrived(rel, now);
                i
            }
            Slot::Existing(i) => i,
        };
        self.max_rel = self.max_rel.max(rel);
        let assembly = self.frames.get_mut(index);
        for segment in &self.payload.segments {
            write_segment(
                packet.payload,
                segment,
                &mut assembly.frame,
                &mut assembly.mask,
            );
        }
        let starts_frame = self.payload.starts_frame();
        self.frames.note(
            index,
            PacketInfo {
                seq: extended,
                marker: header.marker,
                starts_frame,
                now,
            },
        );
        self.sequence.record(header.sequence, verdict);
        self.source.accepted(now);
        self.counts.received += 1;
        Ok(())
    }

    /// The link counts as down when slots were predicted for lack of frames, or when the
    /// locked source was silent for longer than the deadline.
    fn link_was_down(&self, now: Instant) -> bool {
        self.schedule.predicted_run() > 0
            || self
                .source
                .last_accepted()
                .is_none_or(|at| now.saturating_duration_since(at) > self.options.deadline)
    }

    /// Restarts the schedule at the next frame (same source, the link came back).
    fn resync(&mut self) {
        self.counts.resyncs += 1;
        self.frames.clear();
        self.schedule.resync();
    }

    /// Forgets the stream's state for a new source (its packets are replayed next).
    fn relock(&mut self) {
        self.counts.relocks += 1;
        self.frames.clear();
        self.schedule.reset();
        self.lost_before += self.sequence.lost();
        self.duplicates_before += self.sequence.duplicates();
        self.sequence.reset();
        self.origin_ts = None;
        self.max_rel = 0;
        self.position_base = None;
        if self.learned {
            self.forget_geometry();
        }
    }

    /// Learns the frame size again from the next complete frame.
    fn forget_geometry(&mut self) {
        self.geometry = None;
        self.learned = false;
        self.line_refusals = 0;
        self.frames.clear();
        self.frames.pool().clear();
        self.history.clear();
        let held = self.probe.clear() as u64;
        if held > 0 {
            self.counts.dropped += held;
            let cap = self.probe.cap();
            self.refusals.note(
                Refusal::TooLarge {
                    width: cap.width(),
                    height: cap.height(),
                },
                held,
            );
        }
    }

    /// A late packet: its lines overwrite the kept frame, so the next prediction starts
    /// from the truth.
    fn overwrite_history(&mut self, rel: i64, payload: &[u8]) -> Result<(), Refusal> {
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
    fn probe(&mut self, bytes: &[u8], now: Instant, marker: bool, ts: u32) -> Result<(), Refusal> {
        if !self.probe.hold(bytes, now) {
            return Err(Refusal::ProbeFull {
                held: probe::MAX_PROBE_PACKETS,
            });
        }
        if !marker {
            return Ok(());
        }
        let geometry = match self.probe.learn(ts) {
            Learned::Size(g) => g,
            Learned::Nothing => return Ok(()),
            Learned::TooLarge => {
                // A frame reaching outside the cap: its packets are refused.
                self.forget_geometry();
                return Ok(());
            }
        };
        self.geometry = Some(geometry);
        self.learned = true;
        self.frames.pool().clear();
        self.history.clear();
        let held = self.probe.take();
        for (at, held_bytes) in held.iter() {
            let _ = self.push(held_bytes, at);
        }
        self.probe.give_back(held);
        // This packet was counted by its replay, not by the call that brought it.
        self.last_packet = Some(now);
        Ok(())
    }

    /// The earliest frame in progress, for the schedule.
    fn first_candidate(&self) -> Option<Candidate> {
        self.frames.first().map(|(a, complete)| Candidate {
            rel: a.rel,
            complete,
            last_arrival: a.last_arrival,
        })
    }

    /// The instant the next slot should be shown, if one is scheduled: at once for a
    /// complete frame next in order in low-latency playout, else its deadline.
    pub fn next_due(&self) -> Option<Instant> {
        self.geometry?;
        Some(self.schedule.next(self.first_candidate())?.release)
    }

    /// True when the next slot is a complete frame released before its deadline (show it
    /// now; no guard is needed).
    pub fn next_ready(&self) -> bool {
        self.geometry.is_some()
            && self
                .schedule
                .next(self.first_candidate())
                .is_some_and(|n| n.ready)
    }

    /// The instant the buffer should stop waiting and show (the due instant less the
    /// guard).
    pub fn next_wake(&self) -> Option<Instant> {
        let due = self.next_due()?;
        Some(due.checked_sub(self.options.guard).unwrap_or(due))
    }

    /// Predicts the next frame into `self.prediction` from the history; false without one.
    fn predict(&mut self) -> Result<bool> {
        if self.history.is_empty() {
            return Ok(false);
        }
        let n = self
            .predictor
            .history_len()
            .clamp(1, MAX_HISTORY)
            .min(self.history.len());
        let mut past: [&Plane<u8>; MAX_HISTORY] = [&self.empty; MAX_HISTORY];
        for (slot, kept) in past.iter_mut().zip(self.history.iter()) {
            *slot = &kept.frame;
        }
        self.predictor
            .predict_into(&past[..n], &mut self.prediction)?;
        Ok(true)
    }

    /// Shows the next slot now, whatever has arrived: returns `None` when no slot is
    /// scheduled yet (nothing received). Errors only if the predictor fails. The predictor
    /// runs only for a frame with holes or a missing one.
    pub fn show(&mut self) -> Result<Option<ShownFrame<'_>>> {
        let Some(geometry) = self.geometry else {
            return Ok(None);
        };
        let Some(next) = self.schedule.next(self.first_candidate()) else {
            return Ok(None);
        };
        let started = Instant::now();
        let (w, h) = (geometry.width(), geometry.height());
        let taken = if next.pending {
            self.frames.remove(next.rel)
        } else {
            None
        };
        let (frame, mask, kind, arrived) = match taken {
            Some((a, true)) => (a.frame, a.mask, FrameKind::Real, Some(a.last_arrival)),
            Some((mut a, false)) => {
                let prediction = self.predict()?.then_some(&self.prediction);
                let report =
                    conceal_into(&mut a.frame, &a.mask, prediction, &self.options.conceal)?;
                let kind = match report.lines {
                    0 => FrameKind::Real,
                    lines => FrameKind::Concealed { lines },
                };
                (a.frame, a.mask, kind, Some(a.last_arrival))
            }
            None => {
                let mut frame = self.frames.pool().take(w, h, None);
                if self.predict()? && self.prediction.dims() == (w, h) {
                    std::mem::swap(&mut frame, &mut self.prediction);
                } else {
                    frame.data_mut().fill(128);
                }
                let mask = self.frames.pool().take(w, h, Some(0));
                self.frames.skipped(next.rel);
                (frame, mask, FrameKind::Predicted, None)
            }
        };
        if self.history.len() >= self.options.history
            && let Some(old) = self.history.pop_back()
        {
            self.frames.pool().give(old.frame);
            self.frames.pool().give(old.mask);
        }
        self.history.push_front(Kept {
            rel: next.rel,
            frame,
            mask,
        });
        self.schedule.shown(next.rel, kind == FrameKind::Predicted);
        let period = i64::from(self.period());
        let (base_position, base_rel) = match self.position_base {
            Some((p, r)) if next.rel >= r => (p, r),
            _ => {
                self.position_base = Some((self.next_position, next.rel));
                (self.next_position, next.rel)
            }
        };
        let position = base_position + ((next.rel - base_rel + period / 2) / period) as u64;
        self.next_position = position + 1;
        let index = self.slots;
        self.slots += 1;
        let ts0 = self.origin_ts.unwrap_or(0);
        let Some(kept) = self.history.front() else {
            return Err(Error::Internal("the shown frame was not kept".into()));
        };
        Ok(Some(ShownFrame {
            index,
            position,
            timestamp: ts0.wrapping_add(next.rel as u32),
            kind,
            due: next.deadline,
            arrived,
            step: started.elapsed(),
            frame: &kept.frame,
        }))
    }
}

#[cfg(test)]
mod tests;
