//! The jitter buffer's per-frame path: `push` of every packet and `show` allocate nothing
//! once warmed up, complete frames, frames with lost packets (concealed with the
//! prediction) and lost frames (predicted) alike.

use std::time::{Duration, Instant};

use wavegate::Plane;
use wavegate::predict::Repeat;
use wavegate::teleop::rfc4175::{PacketBatch, Packetizer, PacketizerOptions};
use wavegate::teleop::{FrameKind, Geometry, JitterBuffer, JitterOptions};

use crate::allocations_in;

#[test]
fn push_and_show_allocate_nothing_per_frame_with_or_without_loss() {
    let (w, h) = (64, 48);
    let frames: Vec<Plane<u8>> = (0..4)
        .map(|k| Plane::from_fn(w, h, |x, y| (x * 3 + y * 5 + 17 * k) as u8))
        .collect();
    let options = JitterOptions {
        history: 2,
        ..Default::default()
    };
    let mut jb = JitterBuffer::new(options, Repeat).expect("valid options");
    let geometry = Geometry::new(w, h).expect("even size");
    let mut packetizer = Packetizer::new(
        geometry,
        PacketizerOptions {
            mtu: 400,
            ssrc: 5,
            ..Default::default()
        },
    )
    .expect("valid packetizer");
    // The packets are made beforehand: the sender's allocations are not counted here.
    let batches: Vec<PacketBatch> = (0..200)
        .map(|k| {
            packetizer
                .packetize(&frames[k % 4], (k * 3000) as u32)
                .expect("packetize")
        })
        .collect();
    let t0 = Instant::now();
    let mut kinds = [0usize; 3];
    // Frame k: every 7th loses a packet (concealed), every 11th is lost (predicted).
    let mut step = |k: usize, jb: &mut JitterBuffer<Repeat>| {
        let at = t0 + Duration::from_nanos(k as u64 * 33_333_333);
        let batch = &batches[k];
        if k % 11 != 5 {
            for (i, bytes) in batch.iter().enumerate() {
                if !(k % 7 == 3 && i == 2) {
                    let _ = jb.push(bytes, at);
                }
            }
        }
        while let Some(due) = jb.next_due() {
            if due > at {
                break;
            }
            let shown = jb.show().expect("show").expect("a slot");
            kinds[match shown.kind {
                FrameKind::Real => 0,
                FrameKind::Concealed { .. } => 1,
                FrameKind::Predicted => 2,
            }] += 1;
        }
    };
    for k in 0..100 {
        step(k, &mut jb);
    }
    let counted = allocations_in(|| {
        for k in 100..200 {
            step(k, &mut jb);
        }
    });
    assert_eq!(counted, 0, "allocations in 100 warmed-up frames");
    assert!(
        kinds.iter().all(|&n| n > 0),
        "real, concealed, predicted: {kinds:?}"
    );
}
