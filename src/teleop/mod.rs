//! The teleoperation video link: RTP (RFC 3550) with the uncompressed-video payload
//! (RFC 4175, `YCbCr-4:2:0` or `YCbCr-4:2:2` 8-bit, neutral chroma) over UDP, so that
//! standard tools such as GStreamer's `rtpvrawpay` / `rtpvrawdepay` and ffmpeg interoperate.
//!
//! - [`rtp`] and [`rfc4175`]: packets, written and parsed from untrusted bytes;
//! - [`sdp`]: the session description (RFC 4566) naming the size, sampling and payload type;
//! - [`sender`]: paces frames in real time, spreading each frame's packets;
//! - [`relay`]: a lossy network (seeded Gilbert–Elliott loss, delay, jitter);
//! - [`jitter`] and [`conceal`]: the jitter buffer (source lock and re-lock, sequence
//!   statistics, frame assembly, playout with skew and low-latency release) and the
//!   concealing viewer;
//! - [`receiver`]: the socket-side receiver yielding one shown frame per deadline, marked
//!   real, concealed (with how many lines) or predicted;
//! - [`background`]: that receiver on a thread of its own, for a consumer slower than the
//!   stream (the HRI loop).

use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use crate::{Error, Result};

pub mod background;
pub mod conceal;
pub mod jitter;
pub mod receiver;
pub mod relay;
pub mod rfc4175;
pub mod rtp;
pub mod sdp;
pub mod sender;
pub mod view;

pub use background::{BackgroundReceiver, LiveFrame, Wait};
pub use conceal::{ConcealOptions, ConcealReport, Fill, conceal_into};
pub use jitter::{
    FrameKind, JitterBuffer, JitterOptions, MaxSize, PacketCounts, Playout, Refusal,
    RefusalSummary, Refusals, ShownFrame, frame_period_ticks,
};
pub use receiver::{ReceivedFrame, Receiver, ReceiverOptions};
pub use relay::{GilbertElliott, LossOptions, Relay, RelayOptions, RelaySummary};
pub use rfc4175::{Geometry, LineOrder, Packetizer, PacketizerOptions, Sampling};
pub use sdp::{SdpError, SessionDescription};
pub use sender::{DEFAULT_PACE, SendSummary, SenderOptions, send, session_description};
pub use view::{LatencyMs, ViewStats, ViewSummary};

/// Socket receive buffer asked for: a few CIF frames, so bursts are not lost in the kernel.
const RECV_BUFFER_BYTES: i32 = 8 << 20;

/// Binds a UDP socket with a large receive buffer; a taken port is an [`Error::Socket`].
pub fn bind_udp(address: SocketAddr) -> Result<UdpSocket> {
    let socket = UdpSocket::bind(address).map_err(|cause| Error::Socket {
        address: address.to_string(),
        cause,
    })?;
    enlarge_receive_buffer(&socket);
    Ok(socket)
}

#[cfg(unix)]
fn enlarge_receive_buffer(socket: &UdpSocket) {
    use std::os::fd::AsRawFd;
    let size = RECV_BUFFER_BYTES;
    // SAFETY: setsockopt reads `size_of::<i32>()` bytes from a valid i32 on our stack and
    // the descriptor belongs to `socket`, alive for the call. Failure only leaves the
    // system's default buffer, so its result is ignored.
    unsafe {
        libc::setsockopt(
            socket.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&size as *const i32).cast(),
            std::mem::size_of::<i32>() as libc::socklen_t,
        );
    }
}

#[cfg(not(unix))]
fn enlarge_receive_buffer(_socket: &UdpSocket) {}

/// Resolves `HOST:PORT` (a name, an IPv4 address, or `[IPv6]:port`) to one address,
/// IPv4 first when the name has both (most receivers listen on IPv4). A name that does not
/// resolve, or has no address, is an [`Error::Socket`] naming it.
pub fn resolve_address(text: &str) -> Result<SocketAddr> {
    use std::net::ToSocketAddrs;
    let socket_error = |cause| Error::Socket {
        address: text.to_string(),
        cause,
    };
    let addresses: Vec<SocketAddr> = text.to_socket_addrs().map_err(socket_error)?.collect();
    addresses
        .iter()
        .find(|a| a.is_ipv4())
        .or(addresses.first())
        .copied()
        .ok_or_else(|| {
            socket_error(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "the host has no address (expected HOST:PORT)",
            ))
        })
}

/// Sends one datagram; a refused destination (nobody listening yet, or any more: the ICMP
/// of an earlier datagram) is not an error for a UDP stream, and is reported as `false`.
pub(crate) fn send_datagram(socket: &UdpSocket, bytes: &[u8], to: SocketAddr) -> Result<bool> {
    match socket.send_to(bytes, to) {
        Ok(_) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(false),
        Err(cause) => Err(Error::Socket {
            address: to.to_string(),
            cause,
        }),
    }
}

/// Receives one datagram within `timeout` (`None` when none came); other errors are
/// [`Error::Socket`].
pub(crate) fn recv_timeout(
    socket: &UdpSocket,
    buf: &mut [u8],
    timeout: Duration,
) -> Result<Option<usize>> {
    let socket_error = |cause| Error::Socket {
        address: socket
            .local_addr()
            .map_or_else(|_| "socket".to_string(), |a| a.to_string()),
        cause,
    };
    // A zero timeout means "block forever" to the OS: wait at least a microsecond.
    let timeout = timeout.max(Duration::from_micros(1));
    socket
        .set_read_timeout(Some(timeout))
        .map_err(socket_error)?;
    match socket.recv(buf) {
        Ok(len) => Ok(Some(len)),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock
                    | std::io::ErrorKind::TimedOut
                    | std::io::ErrorKind::Interrupted
            ) =>
        {
            Ok(None)
        }
        // A previous send to a closed port (ICMP unreachable) shows up on Linux here.
        Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(None),
        Err(e) => Err(socket_error(e)),
    }
}
