//! Tests of the whole buffer in simulated time: the restart, dropout, frame-rate, drift,
//! latency, geometry and hostile-input cases of the jitter buffer's rules.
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
