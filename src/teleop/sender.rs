//! The sender: paces grey frames in real time onto UDP as RTP/RFC 4175 packets.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use crate::plane::Plane;
use crate::teleop::jitter::VIDEO_CLOCK_HZ;
use crate::teleop::relay::SplitMix64;
use crate::teleop::rfc4175::{Geometry, LineOrder, PacketBatch, Packetizer, PacketizerOptions};
use crate::{Error, Result};

/// Settings of [`send`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SenderOptions {
    /// Frames per second (the pace and the 90 kHz timestamp step).
    pub fps: f64,
    /// Frames to send; the sequence repeats from its start when it is shorter.
    pub count: usize,
    /// Order of the line pairs in packets.
    pub order: LineOrder,
    /// Largest RTP packet, header included.
    pub mtu: usize,
    /// RTP payload type.
    pub payload_type: u8,
    /// Synchronisation source.
    pub ssrc: u32,
    /// RTP timestamp of the first frame.
    pub first_timestamp: u32,
    /// Sequence number of the first packet.
    pub first_sequence: u32,
}

impl SenderOptions {
    /// 30 fps, `count` frames, progressive, MTU 1400, payload type 96, and SSRC, first
    /// timestamp and sequence number drawn from the clock and the process id (RFC 3550 asks
    /// for random ones).
    pub fn new(count: usize) -> Self {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let mut rng = SplitMix64::new(nanos ^ (u64::from(std::process::id()) << 32));
        let mut next = || (rng.next_u64() >> 32) as u32;
        SenderOptions {
            fps: 30.0,
            count,
            order: LineOrder::Progressive,
            mtu: crate::teleop::rfc4175::DEFAULT_MTU,
            payload_type: 96,
            ssrc: next(),
            first_timestamp: next(),
            first_sequence: next() & 0xffff,
        }
    }
}

/// What [`send`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SendSummary {
    /// Frames sent.
    pub frames: usize,
    /// Packets sent.
    pub packets: u64,
    /// Bytes sent (RTP headers included).
    pub bytes: u64,
    /// Frames whose sending started more than one frame period late (a slow machine).
    pub late_frames: usize,
    /// Seconds from the first packet to the last.
    pub seconds: f64,
}

/// The RTP timestamp of frame `k` at `fps` from `first`.
pub fn frame_timestamp(first: u32, k: usize, fps: f64) -> u32 {
    let ticks = (k as f64 * f64::from(VIDEO_CLOCK_HZ) / fps).round() as u64;
    first.wrapping_add(ticks as u32)
}

/// Sends `frames` (all one size) to `to` from `socket`, frame `k` at `k / fps` seconds
/// after the start, packets of a frame back to back. Errors on an empty sequence, frames of
/// different sizes, a bad option, or a failing socket.
pub fn send(
    socket: &UdpSocket,
    to: SocketAddr,
    frames: &[Plane<u8>],
    options: &SenderOptions,
) -> Result<SendSummary> {
    let first = frames.first().ok_or(Error::Parameter {
        name: "frames",
        value: "0".into(),
        expected: "at least one frame to send",
    })?;
    if !(options.fps.is_finite() && options.fps > 0.0 && options.fps <= 1000.0) {
        return Err(Error::Parameter {
            name: "fps",
            value: options.fps.to_string(),
            expected: "a rate above 0 and at most 1000 frames per second",
        });
    }
    let geometry = Geometry::new(first.width(), first.height())?;
    if let Some(other) = frames.iter().find(|f| f.dims() != first.dims()) {
        return Err(Error::Shape {
            what: "frames of one sequence",
            expected: format!("{}x{}", first.width(), first.height()),
            got: format!("{}x{}", other.width(), other.height()),
        });
    }
    let mut packetizer = Packetizer::new(
        geometry,
        PacketizerOptions {
            mtu: options.mtu,
            order: options.order,
            payload_type: options.payload_type,
            ssrc: options.ssrc,
            first_sequence: options.first_sequence,
        },
    )?;
    let period = Duration::from_secs_f64(1.0 / options.fps);
    let mut batch = PacketBatch::new();
    let mut summary = SendSummary::default();
    let start = Instant::now();
    for k in 0..options.count {
        let at = start + Duration::from_secs_f64(k as f64 / options.fps);
        let now = Instant::now();
        if at > now {
            std::thread::sleep(at - now);
        } else if now - at > period {
            summary.late_frames += 1;
        }
        let ts = frame_timestamp(options.first_timestamp, k, options.fps);
        packetizer.packetize_into(&frames[k % frames.len()], ts, &mut batch)?;
        for packet in batch.iter() {
            crate::teleop::send_datagram(socket, packet, to)?;
            summary.packets += 1;
            summary.bytes += packet.len() as u64;
        }
        summary.frames += 1;
    }
    summary.seconds = start.elapsed().as_secs_f64();
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_step_by_the_90_khz_period() {
        assert_eq!(frame_timestamp(10, 0, 30.0), 10);
        assert_eq!(frame_timestamp(10, 2, 30.0), 6010);
        assert_eq!(frame_timestamp(u32::MAX, 1, 30.0), 2999);
        assert_eq!(frame_timestamp(0, 3, 29.97), 9009);
    }

    #[test]
    fn bad_sequences_are_refused_before_anything_is_sent() {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = socket.local_addr().unwrap();
        let options = SenderOptions::new(2);
        assert!(send(&socket, to, &[], &options).is_err());
        let mixed = [Plane::new(4, 4), Plane::new(6, 4)];
        assert!(matches!(
            send(&socket, to, &mixed, &options),
            Err(Error::Shape { .. })
        ));
        assert!(send(&socket, to, &[Plane::new(5, 4)], &options).is_err());
        let slow = SenderOptions {
            fps: 0.0,
            ..options
        };
        assert!(send(&socket, to, &[Plane::new(4, 4)], &slow).is_err());
    }
}
