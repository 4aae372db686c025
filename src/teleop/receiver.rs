//! The network receiver: a UDP socket feeding a [`JitterBuffer`], yielding one shown frame
//! per deadline (the live source of the HRI loop and of `wavegate teleop view`).

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use crate::predict::Predictor;
use crate::teleop::jitter::{
    JitterBuffer, JitterOptions, PacketCounts, RefusalSummary, Refusals, ShownFrame,
};
use crate::teleop::rtp::PacketError;
use crate::{Error, Result};

/// Receive buffer for one datagram: a packet filling it is longer than any we accept.
pub const MAX_PACKET: usize = 9000;

/// Settings of a [`Receiver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReceiverOptions {
    /// The jitter buffer's settings.
    pub jitter: JitterOptions,
    /// The stream ends after this long without an accepted packet (refused packets and
    /// packets of a source not locked yet are no sign of life).
    pub idle: Duration,
    /// How long to wait for the first packet; `None` waits as long as it takes. Refused
    /// packets alone end the wait after `idle`.
    pub wait: Option<Duration>,
}

impl Default for ReceiverOptions {
    /// The jitter buffer's defaults, 2 s idle, waiting for the first packet for ever.
    fn default() -> Self {
        ReceiverOptions {
            jitter: JitterOptions::default(),
            idle: Duration::from_secs(2),
            wait: None,
        }
    }
}

/// A frame shown by the receiver, with whether it was shown by its deadline and the delay
/// the receiver added to it.
#[derive(Debug)]
pub struct ReceivedFrame<'a> {
    /// The frame and how it was made.
    pub shown: ShownFrame<'a>,
    /// True when it was ready no later than its deadline.
    pub on_time: bool,
    /// Added latency: from the frame's last packet in to the frame ready to show (`None`
    /// for a predicted frame).
    pub latency: Option<Duration>,
}

/// Receives an RTP/RFC 4175 stream on UDP and shows one frame per deadline.
///
/// ```no_run
/// # fn main() -> wavegate::Result<()> {
/// use wavegate::predict::Repeat;
/// use wavegate::teleop::{FrameKind, Receiver, ReceiverOptions};
///
/// let listen = "127.0.0.1:5006".parse().expect("a literal address");
/// let mut receiver = Receiver::bind(listen, ReceiverOptions::default(), Repeat)?;
/// while let Some(shown) = receiver.next_frame()? {
///     if let FrameKind::Concealed { lines } = shown.shown.kind {
///         println!("frame {}: {lines} lines concealed", shown.shown.index);
///     }
/// }
/// # Ok(()) }
/// ```
pub struct Receiver<P: Predictor> {
    socket: UdpSocket,
    buffer: JitterBuffer<P>,
    options: ReceiverOptions,
    datagram: Vec<u8>,
    started: Instant,
    /// How long after the planned wake-up the last frames were ready (scheduling delay of
    /// a loaded machine plus the concealment step), newest last.
    overruns: std::collections::VecDeque<Duration>,
    /// The last accepted packet, kept across a re-lock (which forgets the old source's).
    last_accepted: Option<Instant>,
}

/// Frames shown with a cautious guard (a quarter of the deadline, doubled) before the
/// measured overruns take over.
const WARM_UP_FRAMES: usize = 8;

/// Frames over which the wake-up overrun is remembered.
const OVERRUN_WINDOW: usize = 64;

impl<P: Predictor> Receiver<P> {
    /// Binds `listen` (errors when the port is in use) and conceals with `predictor`.
    pub fn bind(listen: SocketAddr, options: ReceiverOptions, predictor: P) -> Result<Self> {
        let buffer = JitterBuffer::new(options.jitter, predictor)?;
        let socket = crate::teleop::bind_udp(listen)?;
        Ok(Receiver {
            socket,
            buffer,
            options,
            datagram: vec![0; MAX_PACKET],
            started: Instant::now(),
            overruns: std::collections::VecDeque::with_capacity(OVERRUN_WINDOW),
            last_accepted: None,
        })
    }

    /// The address the receiver listens on (useful after binding port 0).
    pub fn local_addr(&self) -> Result<SocketAddr> {
        self.socket.local_addr().map_err(|cause| Error::Socket {
            address: "receiver socket".into(),
            cause,
        })
    }

    /// Packet counters so far.
    pub fn counts(&self) -> PacketCounts {
        self.buffer.counts()
    }

    /// Why packets were refused, by reason.
    pub fn refusals(&self) -> &Refusals {
        self.buffer.refusals()
    }

    /// The most frequent reason packets were refused, as one line.
    pub fn refusal_summary(&self) -> Option<RefusalSummary> {
        self.buffer.refusals().summary()
    }

    /// True once a packet of the stream was accepted.
    pub fn heard(&self) -> bool {
        self.buffer.last_accepted().is_some()
    }

    /// When the stream ends for lack of packets: `idle` after the last accepted packet;
    /// before any, `idle` after the first refused one, or `wait` after the start (`None`:
    /// never, as is a time too far to represent).
    fn idle_end(&self) -> Option<Instant> {
        if let Some(at) = self.buffer.last_accepted().or(self.last_accepted) {
            return at.checked_add(self.options.idle);
        }
        if let Some(first) = self.buffer.first_packet() {
            return first.checked_add(self.options.idle);
        }
        self.options.wait.and_then(|w| self.started.checked_add(w))
    }

    /// The margin before a deadline at which the receiver stops waiting: the configured
    /// guard, or twice the worst recent overrun (time from the planned wake-up to the frame
    /// being ready) when that is larger (a quarter of the deadline for the first frames),
    /// at most half the deadline.
    fn guard(&self) -> Duration {
        // Until a few frames have shown how late this machine wakes, be cautious.
        let worst = if self.overruns.len() < WARM_UP_FRAMES {
            self.options.jitter.deadline / 4
        } else {
            self.overruns.iter().max().copied().unwrap_or_default()
        };
        let adaptive = worst * 2;
        let cap = self.options.jitter.deadline / 2;
        self.options.jitter.guard.max(adaptive).min(cap)
    }

    /// Waits for the next slot, taking packets meanwhile, and shows it; `None` when no
    /// packet was accepted for the idle time (the stream ended) or none came within the
    /// wait.
    ///
    /// A complete frame next in order (low-latency playout) is shown at once; otherwise it
    /// stops waiting a guard before the deadline (see the module) so that the frame is ready
    /// by it even on a loaded machine.
    pub fn next_frame(&mut self) -> Result<Option<ReceivedFrame<'_>>> {
        let mut planned;
        loop {
            let now = Instant::now();
            let idle_end = self.idle_end();
            if idle_end.is_some_and(|end| now >= end) {
                return Ok(None);
            }
            if self.buffer.next_ready() {
                planned = None;
                break;
            }
            let guard = self.guard();
            let wake = self
                .buffer
                .next_due()
                .map(|due| due.checked_sub(guard).unwrap_or(due));
            planned = wake;
            if wake.is_some_and(|w| now >= w) {
                break;
            }
            // Without a slot or an end in sight, wake now and then to look again.
            let until = match (wake, idle_end) {
                (Some(w), Some(e)) => w.min(e),
                (Some(t), None) | (None, Some(t)) => t,
                (None, None) => now + Duration::from_millis(500),
            };
            let timeout = until.saturating_duration_since(now);
            if let Some(len) =
                crate::teleop::recv_timeout(&self.socket, &mut self.datagram, timeout)?
            {
                let bytes = &self.datagram[..len];
                if len == self.datagram.len() {
                    // Possibly truncated: refuse it like any other bad packet.
                    let limit = self.datagram.len();
                    self.buffer
                        .refuse(PacketError::TooLong { limit }.into(), Instant::now());
                } else {
                    let _ = self.buffer.push(bytes, Instant::now());
                }
            }
        }
        if let Some(at) = self.buffer.last_accepted() {
            self.last_accepted = Some(at);
        }
        let shown = self.buffer.show()?;
        Ok(shown.map(|shown| {
            let ready = Instant::now();
            let latency = shown.arrived.map(|at| ready.saturating_duration_since(at));
            let on_time = ready <= shown.due;
            if let Some(planned) = planned {
                if self.overruns.len() == OVERRUN_WINDOW {
                    self.overruns.pop_front();
                }
                self.overruns
                    .push_back(ready.saturating_duration_since(planned));
            }
            ReceivedFrame {
                shown,
                on_time,
                latency,
            }
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plane::Plane;
    use crate::predict::Repeat;
    use crate::teleop::jitter::FrameKind;
    use crate::teleop::sender::{SenderOptions, send};

    #[test]
    fn frames_sent_over_loopback_are_shown_real_then_the_stream_ends() {
        let frames: Vec<Plane<u8>> = (0..4)
            .map(|k| Plane::from_fn(32, 16, |x, y| (x * 7 + y * 3 + 40 * k) as u8))
            .collect();
        let options = ReceiverOptions {
            jitter: JitterOptions {
                deadline: Duration::from_millis(300),
                ..Default::default()
            },
            idle: Duration::from_millis(1500),
            wait: Some(Duration::from_secs(20)),
        };
        let listen = "127.0.0.1:0".parse().unwrap();
        let mut receiver = Receiver::bind(listen, options, Repeat).unwrap();
        let to = receiver.local_addr().unwrap();
        let sent = frames.clone();
        let sender = std::thread::spawn(move || {
            let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
            let options = SenderOptions {
                fps: 50.0,
                ..SenderOptions::new(sent.len())
            };
            send(&socket, to, &sent, &options).unwrap()
        });
        let mut shown = Vec::new();
        while let Some(frame) = receiver.next_frame().unwrap() {
            shown.push((frame.shown.kind, frame.shown.frame.clone()));
            if shown.len() == frames.len() {
                break;
            }
        }
        let summary = sender.join().unwrap();
        assert_eq!(summary.frames, 4);
        assert_eq!(receiver.counts().received, summary.packets);
        for (k, (kind, frame)) in shown.iter().enumerate() {
            assert_eq!(*kind, FrameKind::Real, "frame {k}");
            assert_eq!(frame, &frames[k], "frame {k}");
        }
        // Nothing more comes: at most `max_predicted_run` predictions, then the end.
        let mut extra = 0;
        while let Some(frame) = receiver.next_frame().unwrap() {
            assert_eq!(frame.shown.kind, FrameKind::Predicted);
            extra += 1;
        }
        assert!(extra <= 10, "{extra} predicted frames after the stream");
    }
}
