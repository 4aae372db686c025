//! The lossy relay: a network between sender and viewer, with seeded Gilbert–Elliott
//! packet loss (Bernoulli when the mean burst is 1) and a delay with uniform jitter.
//!
//! Loss model (two states, losses only in the bad one, Gilbert's form of the
//! Gilbert–Elliott channel): from good, go bad with probability `p`; from bad, go good
//! with probability `r = 1 / L`. Bursts of losses then have mean length `L`, and the
//! long-run loss rate is `p / (p + r) = loss`, so `p = loss · r / (1 − loss)`.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use crate::{Error, Result};

/// A small seeded generator (SplitMix64): reproducible runs, no dependency.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A uniform number in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Settings of the loss model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossOptions {
    /// Long-run fraction of packets lost, in [0, 1).
    pub loss: f64,
    /// Mean burst length in packets (at least 1; exactly 1 means independent losses).
    pub burst: f64,
    /// Seed of the generator.
    pub seed: u64,
}

/// The loss channel: decides, packet by packet, which are lost.
#[derive(Clone, Debug)]
pub struct GilbertElliott {
    to_bad: f64,
    to_good: f64,
    bernoulli: bool,
    bad: bool,
    loss: f64,
    rng: SplitMix64,
}

impl GilbertElliott {
    /// Validates the options: loss in [0, 1), burst ≥ 1 and small enough that the good →
    /// bad probability stays ≤ 1 (`burst ≥ loss / (1 − loss)`).
    pub fn new(options: LossOptions) -> Result<Self> {
        let LossOptions { loss, burst, seed } = options;
        if !(0.0..1.0).contains(&loss) {
            return Err(Error::Parameter {
                name: "loss",
                value: loss.to_string(),
                expected: "a fraction in [0, 1)",
            });
        }
        if !(burst.is_finite() && burst >= 1.0) {
            return Err(Error::Parameter {
                name: "burst",
                value: burst.to_string(),
                expected: "a mean burst length of at least 1 packet",
            });
        }
        let to_good = 1.0 / burst;
        let to_bad = loss * to_good / (1.0 - loss);
        if to_bad > 1.0 {
            return Err(Error::Parameter {
                name: "burst",
                value: burst.to_string(),
                expected: "at least loss / (1 - loss) packets at this loss rate",
            });
        }
        Ok(GilbertElliott {
            to_bad,
            to_good,
            bernoulli: burst == 1.0,
            bad: false,
            loss,
            rng: SplitMix64::new(seed),
        })
    }

    /// True when the next packet is lost.
    pub fn lose(&mut self) -> bool {
        if self.bernoulli {
            return self.rng.next_f64() < self.loss;
        }
        let u = self.rng.next_f64();
        self.bad = if self.bad {
            u >= self.to_good
        } else {
            u < self.to_bad
        };
        self.bad
    }
}

/// Settings of [`Relay`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelayOptions {
    /// The loss channel.
    pub loss: LossOptions,
    /// Mean one-way delay added to every packet.
    pub delay: Duration,
    /// Each packet's delay is `delay` plus a uniform draw in [−jitter, +jitter] (at least
    /// zero), so packets may be reordered.
    pub jitter: Duration,
    /// Stop after this long without a packet (`None`: run until `max_packets`).
    pub idle: Option<Duration>,
    /// Stop after this many packets received (`None`: no limit).
    pub max_packets: Option<u64>,
}

/// What the relay did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RelaySummary {
    /// Datagrams received.
    pub received: u64,
    /// Datagrams forwarded.
    pub forwarded: u64,
    /// Datagrams the loss channel dropped.
    pub lost: u64,
    /// Datagrams dropped because the delay queue was full or they were over-long.
    pub overflow: u64,
}

/// Most datagrams held in the delay queue.
const MAX_QUEUE: usize = 1 << 16;
/// Receive buffer: larger than any UDP payload on loopback that we forward.
const MAX_DATAGRAM: usize = 65_536;

/// A UDP relay with a lossy, delaying channel in between.
pub struct Relay {
    socket: UdpSocket,
    to: SocketAddr,
    options: RelayOptions,
    channel: GilbertElliott,
}

impl Relay {
    /// Binds `listen` and prepares to forward to `to`; errors when the port is taken or an
    /// option is bad.
    pub fn bind(listen: SocketAddr, to: SocketAddr, options: RelayOptions) -> Result<Self> {
        let channel = GilbertElliott::new(options.loss)?;
        let socket = crate::teleop::bind_udp(listen)?;
        Ok(Relay {
            socket,
            to,
            options,
            channel,
        })
    }

    /// The address the relay listens on (useful after binding port 0).
    pub fn local_addr(&self) -> Result<SocketAddr> {
        self.socket.local_addr().map_err(|cause| Error::Socket {
            address: "relay socket".into(),
            cause,
        })
    }

    /// Forwards until idle or the packet limit; returns the counts.
    pub fn run(&mut self) -> Result<RelaySummary> {
        let mut summary = RelaySummary::default();
        let mut queue: BinaryHeap<Reverse<(Instant, u64, Vec<u8>)>> = BinaryHeap::new();
        let mut buf = vec![0u8; MAX_DATAGRAM];
        let mut rng = SplitMix64::new(self.options.loss.seed ^ 0x6a09_e667_f3bc_c908);
        let mut last = Instant::now();
        let mut done = false;
        loop {
            let now = Instant::now();
            while let Some(Reverse((at, _, _))) = queue.peek() {
                if *at > now {
                    break;
                }
                if let Some(Reverse((_, _, bytes))) = queue.pop() {
                    crate::teleop::send_datagram(&self.socket, &bytes, self.to)?;
                    summary.forwarded += 1;
                }
            }
            let idle_over = self.options.idle.is_some_and(|idle| now - last >= idle);
            if done || idle_over {
                if queue.is_empty() {
                    return Ok(summary);
                }
                done = true;
            }
            let next_release = queue.peek().map(|Reverse((at, _, _))| *at);
            let mut timeout = Duration::from_millis(50);
            if let Some(at) = next_release {
                timeout = timeout.min(at.saturating_duration_since(now));
            }
            if let Some(idle) = self.options.idle {
                timeout = timeout.min((last + idle).saturating_duration_since(now));
            }
            if done {
                std::thread::sleep(timeout);
                continue;
            }
            let received = crate::teleop::recv_timeout(&self.socket, &mut buf, timeout)?;
            let Some(len) = received else { continue };
            last = Instant::now();
            summary.received += 1;
            if self
                .options
                .max_packets
                .is_some_and(|m| summary.received >= m)
            {
                done = true;
            }
            if self.channel.lose() {
                summary.lost += 1;
                continue;
            }
            if queue.len() >= MAX_QUEUE || len == buf.len() {
                summary.overflow += 1;
                continue;
            }
            let jitter = self.options.jitter.as_secs_f64();
            let delay = self.options.delay.as_secs_f64() + jitter * (2.0 * rng.next_f64() - 1.0);
            let at = last + Duration::from_secs_f64(delay.max(0.0));
            queue.push(Reverse((at, summary.received, buf[..len].to_vec())));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Measured loss rate and mean burst length over `n` packets.
    fn measure(options: LossOptions, n: usize) -> (f64, f64) {
        let mut channel = GilbertElliott::new(options).unwrap();
        let (mut lost, mut bursts, mut previous) = (0usize, 0usize, false);
        for _ in 0..n {
            let l = channel.lose();
            lost += usize::from(l);
            bursts += usize::from(l && !previous);
            previous = l;
        }
        (lost as f64 / n as f64, lost as f64 / bursts.max(1) as f64)
    }

    #[test]
    fn loss_rate_and_mean_burst_match_the_model() {
        for (loss, burst) in [(0.05, 3.0), (0.1, 3.0), (0.2, 3.0), (0.1, 1.5)] {
            let (rate, mean) = measure(
                LossOptions {
                    loss,
                    burst,
                    seed: 7,
                },
                400_000,
            );
            assert!((rate - loss).abs() < 0.1 * loss, "{rate} vs {loss}");
            assert!((mean - burst).abs() < 0.05 * burst, "{mean} vs {burst}");
        }
    }

    #[test]
    fn burst_one_is_bernoulli() {
        // Independent losses: bursts of mean length 1 / (1 - loss), not 1.
        let (rate, mean) = measure(
            LossOptions {
                loss: 0.2,
                burst: 1.0,
                seed: 3,
            },
            400_000,
        );
        assert!((rate - 0.2).abs() < 0.005, "{rate}");
        assert!((mean - 1.25).abs() < 0.02, "{mean}");
    }

    #[test]
    fn the_same_seed_gives_the_same_losses_and_bad_options_are_refused() {
        let options = LossOptions {
            loss: 0.1,
            burst: 3.0,
            seed: 11,
        };
        let draw = |o| {
            let mut c = GilbertElliott::new(o).unwrap();
            (0..1000).map(|_| c.lose()).collect::<Vec<_>>()
        };
        assert_eq!(draw(options), draw(options));
        assert_ne!(
            draw(options),
            draw(LossOptions {
                seed: 12,
                ..options
            })
        );
        let zero = LossOptions {
            loss: 0.0,
            ..options
        };
        assert!(draw(zero).iter().all(|&l| !l));
        for (loss, burst) in [
            (1.0, 3.0),
            (-0.1, 3.0),
            (0.1, 0.5),
            (0.9, 2.0),
            (0.1, f64::NAN),
        ] {
            assert!(
                GilbertElliott::new(LossOptions {
                    loss,
                    burst,
                    seed: 0
                })
                .is_err()
            );
        }
    }

    #[test]
    fn the_relay_forwards_over_loopback_and_stops_when_idle() {
        let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
        let options = RelayOptions {
            loss: LossOptions {
                loss: 0.0,
                burst: 1.0,
                seed: 0,
            },
            delay: Duration::from_millis(2),
            jitter: Duration::from_millis(1),
            idle: Some(Duration::from_millis(300)),
            max_packets: Some(5),
        };
        let mut relay = Relay::bind(
            "127.0.0.1:0".parse().unwrap(),
            sink.local_addr().unwrap(),
            options,
        )
        .unwrap();
        let at = relay.local_addr().unwrap();
        let handle = std::thread::spawn(move || relay.run());
        let source = UdpSocket::bind("127.0.0.1:0").unwrap();
        for i in 0..5u8 {
            source.send_to(&[i; 10], at).unwrap();
        }
        let summary = handle.join().unwrap().unwrap();
        assert_eq!((summary.received, summary.forwarded), (5, 5));
        sink.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut got = Vec::new();
        let mut buf = [0u8; 64];
        for _ in 0..5 {
            let (n, _) = sink.recv_from(&mut buf).unwrap();
            assert_eq!(n, 10);
            got.push(buf[0]);
        }
        got.sort_unstable();
        assert_eq!(got, vec![0, 1, 2, 3, 4]);
    }
}
