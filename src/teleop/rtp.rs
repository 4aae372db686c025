//! The RTP fixed header (RFC 3550 §5.1): parsing untrusted bytes and writing it.
//!
//! ```text
//!  0                   1                   2                   3
//!  0 1 2 3 4 5 6 7 8 9 0 1 2 3 4 5 6 7 8 9 0 1 2 3 4 5 6 7 8 9 0 1
//! +-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+-+
//! |V=2|P|X|  CC   |M|     PT      |       sequence number         |
//! |                           timestamp                           |
//! |           synchronization source (SSRC) identifier            |
//! |            contributing source (CSRC) identifiers  (CC × 32)  |
//! ```
//! The parser skips CSRCs and a header extension, removes padding, and never reads past
//! the buffer: every fault is a [`PacketError`], never a panic.

/// Length of the fixed header without CSRCs.
pub const RTP_HEADER_LEN: usize = 12;

/// Why a datagram was refused (counted as dropped by the receiver).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PacketError {
    /// Shorter than the header it announces (or than the payload's own headers).
    #[error("packet too short: {len} bytes, needed {needed}")]
    TooShort {
        /// Bytes received.
        len: usize,
        /// Bytes the headers need.
        needed: usize,
    },
    /// Longer than the receive buffer (the datagram was truncated).
    #[error("packet longer than the {limit}-byte receive buffer")]
    TooLong {
        /// The buffer's size.
        limit: usize,
    },
    /// The RTP version is not 2.
    #[error("RTP version {0}, expected 2")]
    Version(u8),
    /// The padding count is zero or longer than the payload.
    #[error("bad RTP padding of {0} bytes")]
    Padding(u8),
    /// The payload type is not the one the stream uses.
    #[error("payload type {got}, expected {expected}")]
    PayloadType {
        /// What the packet carries.
        got: u8,
        /// What the receiver accepts.
        expected: u8,
    },
    /// The packet comes from another source than the stream's.
    #[error("SSRC {got:#010x}, expected {expected:#010x}")]
    Ssrc {
        /// What the packet carries.
        got: u32,
        /// The stream's source.
        expected: u32,
    },
    /// A line header's length is not a whole number of pixel groups, or runs past the packet.
    #[error("line segment of {0} bytes does not fit the packet or the pixel group")]
    Length(usize),
    /// A segment that cannot be of the stream's sampling: a length that is not whole pixel
    /// groups, or an odd line number in 4:2:0 (which numbers line pairs). The stream is
    /// most likely of another sampling than the receiver was told (GStreamer's `UYVY` is
    /// `YCbCr-4:2:2`, `RGB` has 3-byte groups); its session description names it.
    #[error(
        "line {line}, {length} bytes: not a {sampling} segment (that sampling has          {pgroup}-byte pixel groups{odd}); the stream is of another sampling          (YCbCr-4:2:2 is GStreamer's UYVY, RGB has 3-byte groups): give its SDP file          (--sdp) or its sampling",
        pgroup = pgroup_bytes(.sampling),
        odd = even_lines_note(.sampling)
    )]
    Sampling {
        /// The sampling the receiver expects.
        sampling: crate::teleop::rfc4175::Sampling,
        /// Line number from the header.
        line: u16,
        /// Segment length from the header, in bytes.
        length: usize,
    },
    /// A line number or offset outside the frame, an odd offset, or a second field.
    #[error("line {line} offset {offset} is outside the {width}x{height} frame")]
    Line {
        /// Line number from the header.
        line: u16,
        /// Pixel offset from the header.
        offset: u16,
        /// The stream's width.
        width: usize,
        /// The stream's height.
        height: usize,
    },
    /// The frame is too far ahead of the one shown (or too many frames are pending).
    #[error("frame {ahead} ticks ahead of the shown one, outside the jitter buffer")]
    Window {
        /// Distance in 90 kHz ticks from the last shown frame.
        ahead: i64,
    },
    /// More line headers than a packet this size can hold.
    #[error("more than {0} line headers in one packet")]
    TooManyLines(usize),
}

/// Bytes of a pixel group of `sampling` (for [`PacketError::Sampling`]'s message).
fn pgroup_bytes(sampling: &crate::teleop::rfc4175::Sampling) -> usize {
    sampling.pgroup_bytes()
}

/// ` and even line numbers` for a sampling whose line headers name line pairs.
fn even_lines_note(sampling: &crate::teleop::rfc4175::Sampling) -> &'static str {
    if sampling.rows_per_line() == 2 {
        " and even line numbers"
    } else {
        ""
    }
}

/// The fields of an RTP header that the link uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtpHeader {
    /// Marker bit: set on the last packet of a frame (RFC 4175).
    pub marker: bool,
    /// Payload type (7 bits; dynamic types are 96..=127).
    pub payload_type: u8,
    /// Low 16 bits of the sequence number.
    pub sequence: u16,
    /// Media timestamp (90 kHz for video).
    pub timestamp: u32,
    /// Synchronisation source of the stream.
    pub ssrc: u32,
}

/// A parsed packet: the header and where the payload lies in the datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtpPacket<'a> {
    /// The fixed header.
    pub header: RtpHeader,
    /// The payload, padding removed.
    pub payload: &'a [u8],
}

/// Parses an RTP datagram (no check of payload type or SSRC: see [`RtpPacket::check`]).
pub fn parse(bytes: &[u8]) -> Result<RtpPacket<'_>, PacketError> {
    let too_short = |needed| PacketError::TooShort {
        len: bytes.len(),
        needed,
    };
    if bytes.len() < RTP_HEADER_LEN {
        return Err(too_short(RTP_HEADER_LEN));
    }
    let version = bytes[0] >> 6;
    if version != 2 {
        return Err(PacketError::Version(version));
    }
    let padding = bytes[0] & 0x20 != 0;
    let extension = bytes[0] & 0x10 != 0;
    let csrc_count = usize::from(bytes[0] & 0x0f);
    let mut start = RTP_HEADER_LEN + 4 * csrc_count;
    if extension {
        // 16-bit profile word, 16-bit length in 32-bit words, then the words.
        if bytes.len() < start + 4 {
            return Err(too_short(start + 4));
        }
        let words = usize::from(u16::from_be_bytes([bytes[start + 2], bytes[start + 3]]));
        start += 4 + 4 * words;
    }
    if bytes.len() < start {
        return Err(too_short(start));
    }
    let mut end = bytes.len();
    if padding {
        let count = bytes[end - 1];
        if count == 0 || usize::from(count) > end - start {
            return Err(PacketError::Padding(count));
        }
        end -= usize::from(count);
    }
    let header = RtpHeader {
        marker: bytes[1] & 0x80 != 0,
        payload_type: bytes[1] & 0x7f,
        sequence: u16::from_be_bytes([bytes[2], bytes[3]]),
        timestamp: u32::from_be_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]),
        ssrc: u32::from_be_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]),
    };
    Ok(RtpPacket {
        header,
        payload: &bytes[start..end],
    })
}

impl RtpPacket<'_> {
    /// Checks the payload type, and the SSRC when the stream's is known.
    pub fn check(&self, payload_type: u8, ssrc: Option<u32>) -> Result<(), PacketError> {
        if self.header.payload_type != payload_type {
            return Err(PacketError::PayloadType {
                got: self.header.payload_type,
                expected: payload_type,
            });
        }
        match ssrc {
            Some(expected) if expected != self.header.ssrc => Err(PacketError::Ssrc {
                got: self.header.ssrc,
                expected,
            }),
            _ => Ok(()),
        }
    }
}

impl RtpHeader {
    /// Appends the 12-byte header (version 2, no padding, extension or CSRC) to `out`.
    pub fn write(&self, out: &mut Vec<u8>) {
        out.push(0x80);
        out.push(u8::from(self.marker) << 7 | (self.payload_type & 0x7f));
        out.extend_from_slice(&self.sequence.to_be_bytes());
        out.extend_from_slice(&self.timestamp.to_be_bytes());
        out.extend_from_slice(&self.ssrc.to_be_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> RtpHeader {
        RtpHeader {
            marker: true,
            payload_type: 96,
            sequence: 0xbeef,
            timestamp: 0x0102_0304,
            ssrc: 0xdead_cafe,
        }
    }

    #[test]
    fn written_header_has_the_rfc_3550_layout_and_parses_back() {
        let mut bytes = Vec::new();
        header().write(&mut bytes);
        bytes.extend_from_slice(&[1, 2, 3]);
        assert_eq!(
            &bytes[..12],
            &[
                0x80,
                0x80 | 96,
                0xbe,
                0xef,
                1,
                2,
                3,
                4,
                0xde,
                0xad,
                0xca,
                0xfe
            ]
        );
        let packet = parse(&bytes).unwrap();
        assert_eq!(packet.header, header());
        assert_eq!(packet.payload, &[1, 2, 3]);
        assert!(packet.check(96, Some(0xdead_cafe)).is_ok());
        assert!(matches!(
            packet.check(97, None),
            Err(PacketError::PayloadType { got: 96, .. })
        ));
        assert!(matches!(
            packet.check(96, Some(1)),
            Err(PacketError::Ssrc { .. })
        ));
    }

    #[test]
    fn csrcs_extension_and_padding_are_skipped() {
        let mut bytes = Vec::new();
        header().write(&mut bytes);
        bytes[0] = 0x80 | 0x20 | 0x10 | 2; // padding, extension, 2 CSRCs
        bytes.extend_from_slice(&[0; 8]); // CSRCs
        bytes.extend_from_slice(&[0xbe, 0xde, 0, 1, 9, 9, 9, 9]); // extension, one word
        bytes.extend_from_slice(&[7, 8]); // payload
        bytes.extend_from_slice(&[0, 0, 3]); // three bytes of padding
        assert_eq!(parse(&bytes).unwrap().payload, &[7, 8]);
    }

    #[test]
    fn bad_headers_are_errors() {
        let mut bytes = Vec::new();
        header().write(&mut bytes);
        assert!(matches!(
            parse(&bytes[..11]),
            Err(PacketError::TooShort { .. })
        ));
        let mut v1 = bytes.clone();
        v1[0] = 0x40;
        assert_eq!(parse(&v1), Err(PacketError::Version(1)));
        let mut many_csrc = bytes.clone();
        many_csrc[0] = 0x8f;
        assert!(matches!(
            parse(&many_csrc),
            Err(PacketError::TooShort { .. })
        ));
        let mut pad = bytes.clone();
        pad[0] = 0xa0;
        pad.push(200);
        assert_eq!(parse(&pad), Err(PacketError::Padding(200)));
        let mut ext = bytes;
        ext[0] = 0x90;
        ext.extend_from_slice(&[0, 0, 0xff, 0xff]);
        assert!(matches!(parse(&ext), Err(PacketError::TooShort { .. })));
    }
}
