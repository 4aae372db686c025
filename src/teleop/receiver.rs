//! The network receiver: a UDP socket feeding a [`JitterBuffer`], yielding one shown frame
//! per deadline (the live source of the HRI loop and of `wavegate teleop view`).

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use crate::predict::Predictor;
use crate::teleop::jitter::{JitterBuffer, JitterOptions, PacketCounts, ShownFrame};
use crate::{Error, Result};

/// Receive buffer for one datagram: a packet filling it is longer than any we accept.
pub const MAX_PACKET: usize = 9000;

/// Settings of a [`Receiver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReceiverOptions {
    /// The jitter buffer's settings.
    pub jitter: JitterOptions,
    /// The stream ends after this long without any packet.
    pub idle: Duration,
}

impl Default for ReceiverOptions {
    /// The jitter buffer's defaults and 2 s idle.
    fn default() -> Self {
        ReceiverOptions {
            jitter: JitterOptions::default(),
            idle: Duration::from_secs(2),
        }
    }
}

/// A frame shown by the receiver, with whether it was shown by its deadline.
#[derive(Debug)]
pub struct Shown<'a> {
    /// The frame and how it was made.
    pub shown: ShownFrame<'a>,
    /// True when it was ready no later than its deadline.
    pub on_time: bool,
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

    /// Waits for the next slot's deadline, taking packets meanwhile, and shows it; `None`
    /// when no packet has come for the idle time (the stream ended).
    ///
    /// It stops waiting a guard before the deadline (see the module) so that the frame is
    /// ready by it even on a loaded machine.
    pub fn next_frame(&mut self) -> Result<Option<Shown<'_>>> {
        let mut planned;
        loop {
            let now = Instant::now();
            let quiet_since = self.buffer.last_packet().unwrap_or(self.started);
            let idle_end = quiet_since + self.options.idle;
            if now >= idle_end {
                return Ok(None);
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
            let until = wake.map_or(idle_end, |w| w.min(idle_end));
            let timeout = until.saturating_duration_since(now);
            if let Some(len) =
                crate::teleop::recv_timeout(&self.socket, &mut self.datagram, timeout)?
            {
                let bytes = &self.datagram[..len];
                if len == self.datagram.len() {
                    // Possibly truncated: refuse it like any other bad packet.
                    let _ = self.buffer.push(&[], Instant::now());
                } else {
                    let _ = self.buffer.push(bytes, Instant::now());
                }
            }
        }
        let shown = self.buffer.show()?;
        Ok(shown.map(|shown| {
            let ready = Instant::now();
            let on_time = ready <= shown.due;
            if let Some(planned) = planned {
                if self.overruns.len() == OVERRUN_WINDOW {
                    self.overruns.pop_front();
                }
                self.overruns
                    .push_back(ready.saturating_duration_since(planned));
            }
            Shown { shown, on_time }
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
