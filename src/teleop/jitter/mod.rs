//! The jitter buffer: assembles frames from RFC 4175 packets of one source, shows one
//! frame per slot (real, concealed or predicted), and lets late packets overwrite their
//! lines in the kept history.
//!
//! Time is passed in, so the logic is tested without a network or a clock. Each concern
//! lives in its own module and is tested alone:
//! - the source: [`source`] (SSRC lock and re-lock, RFC 3550 §8.2 / §6.3.5),
//!   [`sequence`] (RFC 3550 A.1 `update_seq`, A.3 loss, duplicates) and [`probe`] (the
//!   frame size when it was not given, within a cap);
//! - assembly: [`assembly`] (frames in progress, received masks, completeness from the
//!   sequence numbers, a plane pool);
//! - playout: [`period`] (median step between arrived frames), [`skew`] (GStreamer's
//!   `calculate_skew`), [`playout`] (deadlines, low-latency release, predicted slots).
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
mod sequence;
mod skew;
mod source;

use assembly::{Frames, PacketInfo, Slot};
use playout::{Candidate, Schedule};
use probe::{GeometryProbe, Learned};
use sequence::{SeqVerdict, SequenceStats};
use source::{Foreign, SourceLock, SourceVerdict};

pub use playout::Playout;

/// The RTP clock rate of video.
pub const VIDEO_CLOCK_HZ: u32 = 90_000;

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
    /// The stream's frames are larger than [`JitterOptions::max_size`].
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
        let given_up = self.source.take_discarded();
        if given_up > 0 {
            self.counts.dropped += given_up;
            let expected = self.source.ssrc().unwrap_or_default();
            let got = parse(bytes).map_or(0, |p| p.header.ssrc);
            self.refusals
                .note(PacketError::Ssrc { got, expected }.into(), given_up);
        }
        outcome
    }

    /// True when the first segment of `payload` starts a frame (line 0, offset 0).
    fn starts_frame(&mut self, payload: &[u8]) -> bool {
        let geometry = self.geometry.unwrap_or(self.probe.cap());
        parse_payload_into(payload, geometry, &mut self.scratch).is_ok()
            && self
                .scratch
                .segments
                .first()
                .is_some_and(|s| s.line == 0 && s.offset == 0)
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
            match self.source.check(header.ssrc, now, bytes, foreign) {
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
        let starts_frame = self
            .payload
            .segments
            .first()
            .is_some_and(|s| s.line == 0 && s.offset == 0);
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
        let period = self
            .schedule
            .period()
            .unwrap_or(i64::from(VIDEO_CLOCK_HZ / 30));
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
mod tests {
    use super::*;
    use crate::predict::Repeat;
    use crate::teleop::rfc4175::{LineOrder, PacketBatch, Packetizer, PacketizerOptions};
    use crate::teleop::sender::frame_timestamp;

    const W: usize = 16;
    const H: usize = 12;

    fn frame(k: usize) -> Plane<u8> {
        Plane::from_fn(W, H, |x, y| (x * 3 + y * y * 7 + 11 * k) as u8)
    }

    fn packetizer(ssrc: u32, first_sequence: u32, order: LineOrder) -> Packetizer {
        let options = PacketizerOptions {
            mtu: 80, // a few pixel groups per packet: many packets per frame
            order,
            ssrc,
            first_sequence,
            ..Default::default()
        };
        Packetizer::new(Geometry::new(W, H).unwrap(), options).unwrap()
    }

    fn packets(order: LineOrder) -> Vec<PacketBatch> {
        let mut p = packetizer(42, 0, order);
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

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    /// A frame as the simulation saw it shown.
    #[derive(Debug)]
    struct Seen {
        kind: FrameKind,
        position: u64,
        at: Instant,
        due: Instant,
        arrived: Option<Instant>,
        frame: Plane<u8>,
    }

    /// Simulated time: every slot is shown at the instant the buffer asks for.
    struct Sim<P: Predictor> {
        jb: JitterBuffer<P>,
        now: Instant,
        seen: Vec<Seen>,
    }

    impl<P: Predictor> Sim<P> {
        fn new(jb: JitterBuffer<P>, now: Instant) -> Self {
            Sim {
                jb,
                now,
                seen: Vec::new(),
            }
        }

        /// Shows every slot due by `to`, then moves the clock there.
        fn advance(&mut self, to: Instant) {
            while let Some(due) = self.jb.next_due() {
                if due > to {
                    break;
                }
                self.now = self.now.max(due);
                let s = self.jb.show().unwrap().unwrap();
                self.seen.push(Seen {
                    kind: s.kind,
                    position: s.position,
                    at: self.now,
                    due: s.due,
                    arrived: s.arrived,
                    frame: s.frame.clone(),
                });
            }
            self.now = self.now.max(to);
        }

        fn push_batch(&mut self, batch: &PacketBatch, at: Instant) {
            self.advance(at);
            for bytes in batch.iter() {
                let _ = self.jb.push(bytes, at);
            }
        }
    }

    #[test]
    fn complete_frames_are_shown_real_in_order_with_a_learned_size_and_period() {
        let t0 = Instant::now();
        let options = JitterOptions {
            playout: Playout::Deadline,
            ..Default::default()
        };
        let mut jb = JitterBuffer::new(options, Repeat).unwrap();
        for (k, batch) in packets(LineOrder::Progressive).iter().enumerate() {
            let at = t0 + Duration::from_nanos(k as u64 * 100_000_000 / 3);
            for bytes in batch.iter() {
                jb.push(bytes, at).unwrap();
            }
        }
        assert_eq!(jb.geometry(), Geometry::new(W, H).ok());
        assert_eq!(jb.period(), 3000);
        for k in 0..4 {
            let due = jb.next_due().unwrap();
            let offset = Duration::from_nanos(k as u64 * 100_000_000 / 3);
            assert_eq!(due, t0 + ms(100) + offset);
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
        // Frame 2's packets never came: the sequence numbers say how many.
        assert_eq!(jb.counts().lost, batches[2].len() as u64);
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
        // A frame 13 periods on: the silent slots are skipped.
        let mut p = packetizer(42, 500, LineOrder::Progressive);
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
        // Another source is held, not taken, while the locked one is alive.
        assert!(jb.push(&other_ssrc, t0).is_ok());
        let mut other_pt = good.clone();
        other_pt[1] = 97;
        let mut v1 = good.clone();
        v1[0] = 0x40;
        let mut bad_line = good.clone();
        bad_line[3] ^= 1; // another sequence number, not a duplicate
        bad_line[16] = 0x7f; // line number high byte
        for bytes in [&other_pt, &v1, &bad_line, &good[..13].to_vec(), &good] {
            assert!(jb.push(bytes, t0).is_err());
        }
        assert_eq!(jb.counts().dropped, 5);
        // The cut packet and the repeated one carry a number received already.
        assert_eq!(jb.counts().duplicates, 2);
        assert_eq!(jb.counts().received, 1);
    }

    #[test]
    fn refused_packets_are_summed_up_in_one_line_with_the_reason() {
        let t0 = Instant::now();
        let mut jb = buffer(None);
        for batch in packets(LineOrder::Progressive) {
            for bytes in batch.iter() {
                let mut bytes = bytes.to_vec();
                bytes[1] = (bytes[1] & 0x80) | 97;
                assert!(jb.push(&bytes, t0).is_err());
            }
        }
        let n = jb.counts().dropped;
        assert!(n > 0 && jb.counts().received == 0);
        assert_eq!(
            jb.last_accepted(),
            None,
            "refused packets are no sign of life"
        );
        let line = jb.refusals().summary().unwrap().to_string();
        assert_eq!(
            line,
            format!("{n} packets refused: payload type 97, expected 96")
        );
    }

    /// A sender of `W × H` frames at `fps` from `ssrc`, frame `k` showing `frame(base + k)`.
    struct Sender {
        p: Packetizer,
        first_ts: u32,
        fps: f64,
        base: usize,
    }

    impl Sender {
        fn new(ssrc: u32, first_ts: u32, first_sequence: u32, fps: f64, base: usize) -> Self {
            Sender {
                p: packetizer(ssrc, first_sequence, LineOrder::Progressive),
                first_ts,
                fps,
                base,
            }
        }

        fn batch(&mut self, k: usize) -> PacketBatch {
            let ts = frame_timestamp(self.first_ts, k, self.fps);
            self.p.packetize(&frame(self.base + k), ts).unwrap()
        }
    }

    #[test]
    fn a_restarted_sender_is_shown_again_within_a_second_of_its_first_complete_frame() {
        let t0 = Instant::now();
        let mut sim = Sim::new(buffer(None), t0);
        let mut first = Sender::new(0x1111, 0xffff_0000, 65_500, 30.0, 0);
        for k in 0..30 {
            let b = first.batch(k);
            sim.push_batch(&b, t0 + Duration::from_secs_f64(k as f64 / 30.0));
        }
        // 1.5 s after the first run, a new process: new SSRC, timestamps and numbers.
        let restart = t0 + Duration::from_secs_f64(29.0 / 30.0 + 1.5);
        let mut second = Sender::new(0x2222, 12_345, 7, 30.0, 100);
        let mut complete_at = None;
        for k in 0..30 {
            let b = second.batch(k);
            let at = restart + Duration::from_secs_f64(k as f64 / 30.0);
            complete_at.get_or_insert(at);
            sim.push_batch(&b, at);
        }
        sim.advance(restart + Duration::from_secs(3));
        let complete_at = complete_at.unwrap();
        let new: Vec<&Seen> = sim
            .seen
            .iter()
            .filter(|s| s.kind == FrameKind::Real && s.at >= restart)
            .collect();
        assert_eq!(new.len(), 30, "every frame of the new sender shown real");
        assert!(new[0].at <= complete_at + Duration::from_secs(1));
        for (k, s) in new.iter().enumerate() {
            assert_eq!(s.frame, frame(100 + k), "frame {k} of the new sender");
        }
        assert_eq!(sim.jb.counts().relocks, 1);
        let old_real = sim
            .seen
            .iter()
            .filter(|s| s.at < restart && s.kind == FrameKind::Real);
        assert_eq!(old_real.count(), 30);
    }

    #[test]
    fn a_100_period_dropout_is_recovered_at_the_first_complete_frame() {
        let t0 = Instant::now();
        let mut sim = Sim::new(buffer(None), t0);
        let mut sender = Sender::new(7, 1000, 0, 30.0, 0);
        let at = |k: usize| t0 + Duration::from_secs_f64(k as f64 / 30.0);
        for k in 0..130 {
            let b = sender.batch(k);
            // Frames 10 to 109 are lost in the network (100 periods).
            if !(10..110).contains(&k) {
                sim.push_batch(&b, at(k));
            }
        }
        sim.advance(at(140));
        let after: Vec<&Seen> = sim.seen.iter().filter(|s| s.at >= at(110)).collect();
        let kinds: Vec<FrameKind> = after.iter().map(|s| s.kind).collect();
        // The 20 frames after the gap are real (predictions follow the end of the stream).
        assert!(
            kinds[..20].iter().all(|k| *k == FrameKind::Real),
            "{kinds:?}"
        );
        assert!(
            kinds[20..].iter().all(|k| *k == FrameKind::Predicted),
            "{kinds:?}"
        );
        assert_eq!(after[0].at, at(110), "shown at its last packet");
        assert_eq!(after[0].arrived, Some(at(110)));
        assert!(
            after[..20].iter().all(|s| s.at <= s.due),
            "before the deadlines"
        );
        assert_eq!(after[0].position, 110);
        assert_eq!(after[0].frame, frame(110));
        let gap = sim.seen.iter().filter(|s| s.at < at(110));
        let predicted = gap.filter(|s| s.kind == FrameKind::Predicted);
        assert_eq!(
            predicted.count(),
            10,
            "the longest predicted run, then waiting"
        );
    }

    /// Delivers `n` frames at `fps` with a little deterministic jitter; returns what the
    /// simulation showed.
    fn run_rate(fps: f64, n: usize, playout: Playout) -> Vec<Seen> {
        let t0 = Instant::now();
        let options = JitterOptions {
            playout,
            ..Default::default()
        };
        let mut sim = Sim::new(JitterBuffer::new(options, Repeat).unwrap(), t0);
        let mut sender = Sender::new(9, 0xffff_f000, 65_000, fps, 0);
        for k in 0..n {
            let jitter = ((k * 7919) % 4) as f64 * 1e-3;
            let b = sender.batch(k);
            sim.push_batch(&b, t0 + Duration::from_secs_f64(k as f64 / fps + jitter));
        }
        sim.advance(t0 + Duration::from_secs_f64(n as f64 / fps + 1.0));
        sim.seen
    }

    #[test]
    fn every_frame_is_shown_real_at_1_8_15_30_and_60_fps_without_a_hint() {
        for fps in [1.0, 8.0, 15.0, 30.0, 60.0] {
            for playout in [Playout::LowLatency, Playout::Deadline] {
                let n = 24;
                let seen = run_rate(fps, n, playout);
                // After the last frame the link is silent: predictions may follow it.
                let real: Vec<&Seen> = seen.iter().take(n).collect();
                let kinds: Vec<FrameKind> = real.iter().map(|s| s.kind).collect();
                assert!(
                    kinds.iter().all(|k| *k == FrameKind::Real) && real.len() == n,
                    "{fps} fps {playout:?}: {kinds:?}"
                );
                for (k, s) in real.iter().enumerate() {
                    assert_eq!((s.position, &s.frame), (k as u64, &frame(k)), "{fps} fps");
                }
            }
        }
    }

    #[test]
    fn an_hour_at_100_ppm_either_way_keeps_every_frame_on_time() {
        let geometry = Geometry::new(8, 4).unwrap();
        let picture = Plane::from_fn(8, 4, |x, y| (x + 8 * y) as u8);
        for rate in [1.0001, 0.9999] {
            let t0 = Instant::now();
            let options = JitterOptions {
                playout: Playout::Deadline,
                geometry: Some(geometry),
                ..Default::default()
            };
            let mut jb = JitterBuffer::new(options, Repeat).unwrap();
            let mut p = Packetizer::new(geometry, PacketizerOptions::default()).unwrap();
            let mut batch = PacketBatch::new();
            let frames = 30 * 3600;
            let mut worst_wait = Duration::ZERO;
            let mut shown = 0;
            for k in 0..=frames {
                let jitter = ((k * 7919) % 6) as f64 * 1e-3;
                let arrival = t0 + Duration::from_secs_f64(k as f64 / 30.0 * rate + jitter);
                while let Some(due) = jb.next_due() {
                    if due > arrival {
                        break;
                    }
                    let s = jb.show().unwrap().unwrap();
                    assert_eq!(s.kind, FrameKind::Real, "rate {rate}, frame {}", s.index);
                    let waited = s.due - s.arrived.unwrap();
                    worst_wait = worst_wait.max(waited);
                    shown += 1;
                }
                if k == frames {
                    break;
                }
                p.packetize_into(&picture, (k * 3000) as u32, &mut batch)
                    .unwrap();
                for bytes in batch.iter() {
                    jb.push(bytes, arrival).unwrap();
                }
            }
            assert!(shown >= frames - 4, "rate {rate}: {shown} shown");
            // On time, and no later than the deadline after the least-delayed arrival.
            assert!(worst_wait <= ms(110), "rate {rate}: waited {worst_wait:?}");
        }
    }

    #[test]
    fn a_complete_frame_is_released_at_its_last_packet_in_low_latency_mode() {
        let t0 = Instant::now();
        let batches = packets(LineOrder::Progressive);
        for (playout, expected) in [(Playout::LowLatency, ms(3)), (Playout::Deadline, ms(100))] {
            let options = JitterOptions {
                playout,
                ..Default::default()
            };
            let mut jb = JitterBuffer::new(options, Repeat).unwrap();
            let n = batches[0].len() as u32;
            for (i, bytes) in batches[0].iter().enumerate() {
                jb.push(bytes, t0 + ms(3) * i as u32 / (n - 1)).unwrap();
            }
            assert_eq!(jb.next_due(), Some(t0 + expected), "{playout:?}");
            assert_eq!(jb.next_ready(), playout == Playout::LowLatency);
            let shown = jb.show().unwrap().unwrap();
            assert_eq!(shown.arrived, Some(t0 + ms(3)));
            assert_eq!(shown.due, t0 + ms(100));
        }
        // An incomplete frame waits for its deadline.
        let mut jb = buffer(None);
        for bytes in batches[0].iter().skip(1) {
            jb.push(bytes, t0).unwrap();
        }
        assert_eq!(jb.next_due(), Some(t0 + ms(100)));
        assert!(!jb.next_ready());
    }

    /// Repeat, counting its calls.
    struct Counting(std::rc::Rc<std::cell::Cell<usize>>);

    impl Predictor for Counting {
        fn name(&self) -> &'static str {
            "counting"
        }
        fn history_len(&self) -> usize {
            1
        }
        fn predict_into(&mut self, history: &[&Plane<u8>], out: &mut Plane<u8>) -> Result<()> {
            self.0.set(self.0.get() + 1);
            Repeat.predict_into(history, out)
        }
    }

    #[test]
    fn complete_frames_never_run_the_predictor() {
        let t0 = Instant::now();
        let calls = std::rc::Rc::new(std::cell::Cell::new(0));
        let mut jb = JitterBuffer::new(JitterOptions::default(), Counting(calls.clone())).unwrap();
        let batches = packets(LineOrder::Progressive);
        for batch in &batches[..3] {
            for bytes in batch.iter() {
                jb.push(bytes, t0).unwrap();
            }
        }
        for _ in 0..3 {
            assert_eq!(jb.show().unwrap().unwrap().kind, FrameKind::Real);
        }
        assert_eq!(calls.get(), 0);
        for bytes in batches[3].iter().skip(1) {
            jb.push(bytes, t0).unwrap();
        }
        assert!(matches!(
            jb.show().unwrap().unwrap().kind,
            FrameKind::Concealed { .. }
        ));
        assert_eq!(calls.get(), 1, "a frame with holes is predicted");
    }

    /// A marker packet whose one segment is a pixel pair at (`offset`, `line`).
    fn forged(line: u16, offset: u16, seq: u16, ts: u32) -> Vec<u8> {
        let mut bytes = vec![0x80, 0x80 | 96];
        bytes.extend_from_slice(&seq.to_be_bytes());
        bytes.extend_from_slice(&ts.to_be_bytes());
        bytes.extend_from_slice(&42u32.to_be_bytes());
        bytes.extend_from_slice(&[0, 0]); // extended sequence number
        bytes.extend_from_slice(&6u16.to_be_bytes()); // one pixel group
        bytes.extend_from_slice(&line.to_be_bytes());
        bytes.extend_from_slice(&offset.to_be_bytes());
        bytes.extend_from_slice(&[9; 6]);
        bytes
    }

    #[test]
    fn a_forged_line_4094_packet_does_not_grow_the_buffers() {
        let t0 = Instant::now();
        let mut jb = buffer(None);
        assert!(jb.push(&forged(4094, 4092, 60_000, 1), t0).is_ok());
        assert_eq!(jb.geometry(), None, "4094x4096 is over the 1920x1088 cap");
        let summary = jb.refusals().summary().unwrap().to_string();
        assert!(
            summary.contains("larger than the 1920x1088 limit"),
            "{summary}"
        );
        for batch in packets(LineOrder::Progressive) {
            for bytes in batch.iter() {
                jb.push(bytes, t0).unwrap();
            }
        }
        assert_eq!(jb.geometry(), Geometry::new(W, H).ok());
        // Once the size is known, the forged packet is refused outright.
        assert!(jb.push(&forged(4094, 4092, 60_001, 5000), t0).is_err());
        assert_eq!(jb.geometry(), Geometry::new(W, H).ok());
        assert_eq!(jb.show().unwrap().unwrap().frame, &frame(0));
        // A forged size within the cap, given the size: refused too.
        let mut given = buffer(Geometry::new(W, H).ok());
        assert!(given.push(&forged(1000, 0, 1, 1), t0).is_err());
    }

    #[test]
    fn the_size_is_learned_again_when_the_sender_changes_it() {
        let t0 = Instant::now();
        let mut sim = Sim::new(buffer(None), t0);
        let mut small = Sender::new(42, 0, 0, 30.0, 0);
        let at = |k: usize| t0 + Duration::from_secs_f64(k as f64 / 30.0);
        for k in 0..5 {
            let b = small.batch(k);
            sim.push_batch(&b, at(k));
        }
        assert_eq!(sim.jb.geometry(), Geometry::new(W, H).ok());
        // The same source now sends 32 x 24 frames, numbering on.
        let big = Geometry::new(32, 24).unwrap();
        let options = PacketizerOptions {
            mtu: 80,
            ssrc: 42,
            first_sequence: small.p.next_sequence(),
            ..Default::default()
        };
        let mut p = Packetizer::new(big, options).unwrap();
        let picture = Plane::from_fn(32, 24, |x, y| (x * 5 + y) as u8);
        for k in 5..15 {
            let b = p.packetize(&picture, (k * 3000) as u32).unwrap();
            sim.push_batch(&b, at(k));
        }
        sim.advance(at(16));
        assert_eq!(sim.jb.geometry(), Some(big));
        let last = sim
            .seen
            .iter()
            .rev()
            .find(|s| s.kind == FrameKind::Real)
            .unwrap();
        assert_eq!(last.frame, picture);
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
                    let _ = jb.push(&bytes, t0 + ms(k as u64 * 33));
                }
                // A mutated line header may teach a wrong size: frames still have the size
                // the buffer believes in, never above the cap.
                let geometry = jb.geometry().map(|g| (g.width(), g.height()));
                if let Some((w, h)) = geometry {
                    proptest::prop_assert!(w <= 1920 && h <= 1088);
                }
                if let Ok(Some(shown)) = jb.show() {
                    proptest::prop_assert_eq!(Some(shown.frame.dims()), geometry);
                }
            }
        }
    }
}
