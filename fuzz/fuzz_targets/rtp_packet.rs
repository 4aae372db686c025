//! Fuzzes the RTP / RFC 4175 parser and the jitter buffer behind it with untrusted
//! datagrams: any input must be accepted or counted as dropped, never a panic.
//! Each crash found becomes a regression test in `src/teleop/jitter/mod.rs`.
#![no_main]

use std::time::Instant;

use libfuzzer_sys::fuzz_target;
use wavegate::predict::Repeat;
use wavegate::teleop::rfc4175::{Geometry, Payload, Sampling, parse_payload_into};
use wavegate::teleop::rtp::parse;
use wavegate::teleop::{JitterBuffer, JitterOptions};

fuzz_target!(|data: &[u8]| {
    // The parsers on their own, against a fixed small geometry of either sampling.
    if let Ok(packet) = parse(data) {
        let mut payload = Payload::default();
        for sampling in Sampling::ALL {
            if let Ok(geometry) = Geometry::with_sampling(64, 48, sampling) {
                let _ = parse_payload_into(packet.payload, geometry, &mut payload);
            }
        }
    }
    // The whole receive path: the first bytes split the input into datagrams, with the
    // frame size learned from the stream (the probing path) or given.
    let learned = data.first().is_some_and(|b| b & 1 == 1);
    let options = JitterOptions {
        geometry: if learned { None } else { Geometry::new(64, 48).ok() },
        ..Default::default()
    };
    let Ok(mut buffer) = JitterBuffer::new(options, Repeat) else {
        return;
    };
    let now = Instant::now();
    let mut rest = data.get(1..).unwrap_or_default();
    while rest.len() >= 2 {
        let len = usize::from(u16::from_be_bytes([rest[0], rest[1]])).min(rest.len() - 2);
        let _ = buffer.push(&rest[2..2 + len], now);
        rest = &rest[2 + len..];
        let _ = buffer.show();
    }
});
