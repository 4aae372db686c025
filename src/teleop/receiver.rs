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
