//! The sender: paces grey frames in real time onto UDP as RTP/RFC 4175 packets, spreading
//! the packets of each frame over part of the frame period, and describes the stream as
//! SDP.
//!
//! Why spread: a CIF frame is about 111 packets (148 in 4:2:2); sent back to back they
//! arrive as one burst that overflows a receiver's default socket buffer (Linux's
//! `net.core.rmem_default`, about 208 KiB, holds some 90 such datagrams) whenever the
//! receiving thread is not scheduled at that moment: GStreamer's `udpsrc` without
//! `buffer-size` lost the bottom lines of most frames. Spread over a fraction of the period,
//! the queue holds a few packets at a time. SMPTE ST 2110-21 asks the same of professional
//! senders (packets spaced over the frame period). The cost is latency: the last packet of
//! a frame leaves `pace` × the period after the first.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use crate::plane::Plane;
use crate::teleop::jitter::VIDEO_CLOCK_HZ;
use crate::teleop::relay::SplitMix64;
use crate::teleop::rfc4175::{
    Geometry, LineOrder, PacketBatch, Packetizer, PacketizerOptions, Sampling,
};
use crate::teleop::sdp::SessionDescription;
use crate::{Error, Result};

/// The default share of the frame period over which a frame's packets are spread.
pub const DEFAULT_PACE: f64 = 0.5;

/// Most packets a late sender sends back to back to catch up with its pace.
const BURST_CREDIT: u32 = 8;

/// Settings of [`send`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SenderOptions {
    /// Frames per second (the pace and the 90 kHz timestamp step).
    pub fps: f64,
    /// Frames to send; the sequence repeats from its start when it is shorter.
    pub count: usize,
    /// Order of the lines (line pairs) in packets.
    pub order: LineOrder,
    /// Chroma sampling on the wire (the frames' luma travels exactly either way).
    pub sampling: Sampling,
    /// Share of the frame period over which the packets of a frame are spread evenly, from
    /// 0 (back to back, one burst) to 1 (the whole period).
    pub pace: f64,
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
    /// 30 fps, `count` frames, progressive, 4:2:0, packets spread over half the frame period
    /// ([`DEFAULT_PACE`]), MTU 1400, payload type 96, and SSRC, first timestamp and
    /// sequence number drawn from the clock and the process id (RFC 3550 asks for random
    /// ones).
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
            sampling: Sampling::default(),
            pace: DEFAULT_PACE,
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

/// Checks the frames and the options and returns the stream's geometry: an empty
/// sequence, frames of different sizes, a size the sampling cannot carry, a rate or a pace
/// out of range are errors.
fn validate(frames: &[Plane<u8>], options: &SenderOptions) -> Result<Geometry> {
    let first = frames.first().ok_or(Error::Parameter {
        name: "frames",
        value: "0".into(),
        expected: "at least one frame to send",
    })?;
    // The lower bound keeps the period a Duration (a rate of 1e-300 would overflow it).
    if !(options.fps.is_finite() && (1e-3..=1000.0).contains(&options.fps)) {
        return Err(Error::Parameter {
            name: "fps",
            value: options.fps.to_string(),
            expected: "a rate from 0.001 to 1000 frames per second",
        });
    }
    if !(0.0..=1.0).contains(&options.pace) {
        return Err(Error::Parameter {
            name: "pace",
            value: options.pace.to_string(),
            expected: "a share of the frame period from 0 (back to back) to 1",
        });
    }
    let geometry = Geometry::with_sampling(first.width(), first.height(), options.sampling)?;
    if let Some(other) = frames.iter().find(|f| f.dims() != first.dims()) {
        return Err(Error::Shape {
            what: "frames of one sequence",
            expected: format!("{}x{}", first.width(), first.height()),
            got: format!("{}x{}", other.width(), other.height()),
        });
    }
    Ok(geometry)
}

/// The session description (SDP) of the stream [`send`] sends to `to` with these frames
/// and options: write it where the receiver (ffmpeg, GStreamer, `teleop view --sdp`) opens
/// it. Errors as [`send`] does on bad frames or options.
pub fn session_description(
    to: SocketAddr,
    frames: &[Plane<u8>],
    options: &SenderOptions,
) -> Result<SessionDescription> {
    Ok(SessionDescription {
        destination: to,
        payload_type: options.payload_type,
        geometry: validate(frames, options)?,
        frame_rate: Some(options.fps),
        session_id: u64::from(options.ssrc),
    })
}

/// Sends `frames` (all one size) to `to` from `socket`, frame `k` at `k / fps` seconds
/// after the start, its packets spread evenly over `pace` × the frame period. Errors on an
/// empty sequence, frames of different sizes, a bad option, or a failing socket.
pub fn send(
    socket: &UdpSocket,
    to: SocketAddr,
    frames: &[Plane<u8>],
    options: &SenderOptions,
) -> Result<SendSummary> {
    let geometry = validate(frames, options)?;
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
    let spread = period.mul_f64(options.pace);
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
        // Packet i is due i/n of the spread after the first. A sender scheduled late (a
        // busy machine) catches up at most BURST_CREDIT packets at once, then keeps the
        // pace, so a late wake-up does not become the burst pacing avoids.
        let gap = spread.div_f64(batch.len().max(1) as f64);
        let mut due = Instant::now();
        for packet in batch.iter() {
            if !gap.is_zero() {
                let now = Instant::now();
                due = due.max(now.checked_sub(gap * BURST_CREDIT).unwrap_or(now));
                if due > now {
                    std::thread::sleep(due - now);
                }
                due += gap;
            }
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
        let glacial = SenderOptions {
            fps: 1e-300,
            ..options
        };
        assert!(send(&socket, to, &[Plane::new(4, 4)], &glacial).is_err());
        let over = SenderOptions {
            pace: 1.5,
            ..options
        };
        let e = send(&socket, to, &[Plane::new(4, 4)], &over).unwrap_err();
        assert!(e.to_string().contains("pace"), "{e}");
        // Yale's 320x243 frames: refused as 4:2:0 (naming the way out), sent as 4:2:2.
        let yale = [Plane::new(320, 243)];
        let e = send(&socket, to, &yale, &options).unwrap_err().to_string();
        assert!(
            e.contains("320x243") && e.contains("--sampling 4:2:2"),
            "{e}"
        );
        let s422 = SenderOptions {
            sampling: Sampling::Ycbcr422,
            ..SenderOptions::new(1)
        };
        assert_eq!(send(&socket, to, &yale, &s422).unwrap().frames, 1);
        let sdp = session_description(to, &yale, &s422).unwrap();
        assert_eq!(sdp.geometry.sampling(), Sampling::Ycbcr422);
        assert!(session_description(to, &yale, &options).is_err());
    }

    /// The packets of a frame, received on a socket: arrival instants, and packets sent.
    fn arrivals(options: &SenderOptions, frame: &Plane<u8>) -> (Vec<Instant>, u64) {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let to = rx.local_addr().unwrap();
        let reader = std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            let mut at = Vec::new();
            while rx.recv(&mut buf).is_ok() {
                at.push(Instant::now());
            }
            at
        });
        let summary = send(&socket, to, std::slice::from_ref(frame), options).unwrap();
        (reader.join().unwrap(), summary.packets)
    }

    #[test]
    fn a_frames_packets_are_spread_over_the_pace_share_of_the_period() {
        // CIF at 10 fps: 111 packets; paced at 0.5 they span about 50 ms, in a burst < 5 ms.
        let frame = Plane::new(352, 288);
        let paced = SenderOptions {
            fps: 10.0,
            ..SenderOptions::new(1)
        };
        assert_eq!(paced.pace, DEFAULT_PACE, "pacing is on by default");
        let (at, sent) = arrivals(&paced, &frame);
        assert_eq!(at.len() as u64, sent, "paced packets all arrive");
        let span = *at.last().unwrap() - at[0];
        assert!(
            span >= Duration::from_millis(45) && span < Duration::from_millis(100),
            "{span:?}"
        );
        // No more than a few packets arrive within any 1 ms.
        let most = at
            .iter()
            .map(|&t| {
                at.iter()
                    .filter(|&&u| u >= t && u - t < Duration::from_millis(1))
                    .count()
            })
            .max()
            .unwrap();
        assert!(most <= 12, "{most} packets within 1 ms");
        // Back to back (some may overflow the default receive buffer).
        let burst = SenderOptions { pace: 0.0, ..paced };
        let (at, _) = arrivals(&burst, &frame);
        assert!(*at.last().unwrap() - at[0] < Duration::from_millis(20));
    }
}
