//! The [`Receiver`] on a thread of its own: the socket is read and every slot shown at its
//! deadline however long the consumer spends on each frame (the HRI step takes tens of
//! milliseconds); a consumer slower than the stream gets the newest frame and the number of
//! frames it missed, instead of a socket overflowing behind it.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::plane::Plane;
use crate::predict::Predictor;
use crate::teleop::jitter::{FrameKind, PacketCounts, RefusalSummary};
use crate::teleop::receiver::{Receiver, ReceiverOptions};
use crate::{Error, Result};

/// A frame the background receiver showed, owned by the consumer.
#[derive(Clone, Debug)]
pub struct LiveFrame {
    /// Slot number, 0 for the first frame shown.
    pub index: u64,
    /// The frame's RTP timestamp (90 kHz): the sender's clock, so differences between frames
    /// measure their time apart, slots a silent link skipped included.
    pub timestamp: u32,
    /// Real, concealed or predicted.
    pub kind: FrameKind,
    /// True when it was ready no later than its deadline.
    pub on_time: bool,
    /// Time the receiver spent predicting and concealing it.
    pub step: Duration,
    /// When the frame's last packet came (`None` for a predicted frame).
    pub arrived: Option<Instant>,
    /// Added latency: from the frame's last packet in to the frame ready to show (`None`
    /// for a predicted frame).
    pub latency: Option<Duration>,
    /// Frames shown since the previous one handed out that the consumer never took (it was
    /// busy): 0 when it keeps up.
    pub missed: u64,
    /// The picture.
    pub frame: Plane<u8>,
}

/// What [`BackgroundReceiver::next_frame_until`] got.
#[derive(Debug)]
pub enum Wait {
    /// The newest frame not yet taken.
    Frame(LiveFrame),
    /// The time given ran out first.
    TimedOut,
    /// The stream ended and every frame was taken.
    Ended,
}

/// What the receiving thread leaves for the consumer.
#[derive(Default)]
struct Mailbox {
    /// The newest frame not yet taken.
    newest: Option<LiveFrame>,
    /// Frames replaced before they were taken, since the last one taken.
    missed: u64,
    /// Set when the thread stopped: `Ok` at the end of the stream, or its error (taken once).
    ended: Option<Result<()>>,
    /// The link's counters after the newest frame.
    counts: PacketCounts,
    /// Why packets were refused, so far (the most frequent reason).
    refused: Option<RefusalSummary>,
}

/// The mailbox and the signal that it changed.
type Shared = (Mutex<Mailbox>, Condvar);

/// A lock that a panicked holder does not poison for us: the mailbox stays consistent
/// (every update is a plain assignment).
fn lock(shared: &Shared) -> MutexGuard<'_, Mailbox> {
    shared.0.lock().unwrap_or_else(|e| e.into_inner())
}

/// Receives an RTP/RFC 4175 stream on a thread of its own and hands the consumer the
/// newest shown frame.
///
/// ```no_run
/// # fn main() -> wavegate::Result<()> {
/// use wavegate::predict::Repeat;
/// use wavegate::teleop::{BackgroundReceiver, ReceiverOptions};
///
/// let listen = "127.0.0.1:5006".parse().expect("a literal address");
/// let receiver = BackgroundReceiver::spawn(listen, ReceiverOptions::default(), Repeat)?;
/// while let Some(live) = receiver.next_frame()? {
///     // A slow step here does not stall the socket: `missed` counts the frames skipped.
///     println!("frame {} ({} missed)", live.index, live.missed);
/// }
/// # Ok(()) }
/// ```
pub struct BackgroundReceiver {
    shared: Arc<Shared>,
    stop: Arc<AtomicBool>,
    local: SocketAddr,
}

impl std::fmt::Debug for BackgroundReceiver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BackgroundReceiver")
            .field("local", &self.local)
            .finish_non_exhaustive()
    }
}

impl BackgroundReceiver {
    /// Binds `listen` here (so that a taken port is an error now) and starts receiving on a
    /// new thread, concealing with `predictor`.
    pub fn spawn<P>(listen: SocketAddr, options: ReceiverOptions, predictor: P) -> Result<Self>
    where
        P: Predictor + Send + 'static,
    {
        let mut receiver = Receiver::bind(listen, options, predictor)?;
        let local = receiver.local_addr()?;
        let shared: Arc<Shared> = Arc::new((Mutex::new(Mailbox::default()), Condvar::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (to_consumer, stopping) = (Arc::clone(&shared), Arc::clone(&stop));
        std::thread::Builder::new()
            .name("wavegate-receiver".into())
            .spawn(move || {
                let ended = loop {
                    if stopping.load(Ordering::Relaxed) {
                        break Ok(());
                    }
                    let shown = match receiver.next_frame() {
                        Ok(Some(s)) => LiveFrame {
                            index: s.shown.index,
                            timestamp: s.shown.timestamp,
                            kind: s.shown.kind,
                            on_time: s.on_time,
                            step: s.shown.step,
                            arrived: s.shown.arrived,
                            latency: s.latency,
                            missed: 0,
                            frame: s.shown.frame.clone(),
                        },
                        Ok(None) => break Ok(()),
                        Err(e) => break Err(e),
                    };
                    let mut mailbox = lock(&to_consumer);
                    if mailbox.newest.replace(shown).is_some() {
                        mailbox.missed += 1;
                    }
                    mailbox.counts = receiver.counts();
                    mailbox.refused = receiver.refusal_summary();
                    to_consumer.1.notify_all();
                };
                let mut mailbox = lock(&to_consumer);
                mailbox.counts = receiver.counts();
                mailbox.refused = receiver.refusal_summary();
                mailbox.ended = Some(ended);
                to_consumer.1.notify_all();
            })
            .map_err(|e| Error::Internal(format!("cannot start the receiving thread: {e}")))?;
        Ok(BackgroundReceiver {
            shared,
            stop,
            local,
        })
    }

    /// The address the receiver listens on (useful after binding port 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// The link's counters so far.
    pub fn counts(&self) -> PacketCounts {
        lock(&self.shared).counts
    }

    /// Why packets were refused so far (the most frequent reason), if any were: after the
    /// stream ended, what a receiver that showed nothing tells its user.
    pub fn refusal_summary(&self) -> Option<RefusalSummary> {
        lock(&self.shared).refused
    }

    /// Waits for the newest frame not yet taken; `None` once the stream has ended (no packet
    /// for the idle time) and every frame was taken, or the receiver's error once.
    pub fn next_frame(&self) -> Result<Option<LiveFrame>> {
        loop {
            match self.next_frame_until(None)? {
                Wait::Frame(frame) => return Ok(Some(frame)),
                Wait::Ended => return Ok(None),
                Wait::TimedOut => {}
            }
        }
    }

    /// As [`BackgroundReceiver::next_frame`], but gives up at `until` (`None`: never), so
    /// that a consumer can also watch for its own stop.
    pub fn next_frame_until(&self, until: Option<Instant>) -> Result<Wait> {
        let mut mailbox = lock(&self.shared);
        loop {
            if let Some(mut frame) = mailbox.newest.take() {
                frame.missed = std::mem::take(&mut mailbox.missed);
                return Ok(Wait::Frame(frame));
            }
            match mailbox.ended.take() {
                Some(Err(e)) => {
                    mailbox.ended = Some(Ok(()));
                    return Err(e);
                }
                Some(Ok(())) => {
                    mailbox.ended = Some(Ok(()));
                    return Ok(Wait::Ended);
                }
                None => {}
            }
            mailbox = match until {
                None => self
                    .shared
                    .1
                    .wait(mailbox)
                    .unwrap_or_else(|e| e.into_inner()),
                Some(until) => {
                    let Some(left) = until.checked_duration_since(Instant::now()) else {
                        return Ok(Wait::TimedOut);
                    };
                    self.shared
                        .1
                        .wait_timeout(mailbox, left)
                        .unwrap_or_else(|e| e.into_inner())
                        .0
                }
            };
        }
    }
}

impl Drop for BackgroundReceiver {
    /// Asks the thread to stop after its current slot (it ends by the idle time at most).
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predict::Repeat;
    use crate::teleop::jitter::JitterOptions;
    use crate::teleop::sender::{SenderOptions, send};
    use std::net::UdpSocket;

    /// A consumer far slower than the stream still gets whole, current frames and is told
    /// how many it missed: every shown slot is either taken or counted as missed.
    #[test]
    fn a_slow_consumer_gets_the_newest_frame_and_the_count_missed() {
        let frames: Vec<Plane<u8>> = (0..12)
            .map(|k| Plane::from_fn(32, 16, |x, y| (x * 7 + y * 3 + 20 * k) as u8))
            .collect();
        let options = ReceiverOptions {
            jitter: JitterOptions {
                deadline: Duration::from_millis(200),
                ..Default::default()
            },
            idle: Duration::from_millis(1200),
            wait: Some(Duration::from_secs(20)),
        };
        let receiver =
            BackgroundReceiver::spawn("127.0.0.1:0".parse().unwrap(), options, Repeat).unwrap();
        let to = receiver.local_addr();
        let sent = frames.clone();
        let sender = std::thread::spawn(move || {
            let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
            let options = SenderOptions {
                fps: 40.0,
                ..SenderOptions::new(sent.len())
            };
            send(&socket, to, &sent, &options).unwrap();
        });
        let mut taken = Vec::new();
        let mut missed = 0;
        while let Some(live) = receiver.next_frame().unwrap() {
            missed += live.missed;
            taken.push(live);
            // A step three frame periods long: the receiver must not wait for it.
            std::thread::sleep(Duration::from_millis(75));
        }
        sender.join().unwrap();
        let last = taken.last().expect("at least one frame");
        assert!(missed > 0, "a slow consumer misses frames");
        assert_eq!(
            taken.len() as u64 + missed,
            last.index + 1,
            "each slot taken or missed"
        );
        let real: Vec<&LiveFrame> = taken.iter().filter(|f| f.kind == FrameKind::Real).collect();
        assert!(real.len() >= 2, "{} real frames taken", real.len());
        for f in real {
            assert_eq!(
                f.frame, frames[f.index as usize],
                "frame {} intact",
                f.index
            );
        }
        assert!(
            receiver.next_frame().unwrap().is_none(),
            "ended stays ended"
        );
    }
}
