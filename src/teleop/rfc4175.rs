//! RFC 4175 uncompressed video payload, `YCbCr-4:2:0` 8-bit: packing grey frames into RTP
//! packets under an MTU, and parsing untrusted payloads back into line segments.
//!
//! A 4:2:0 pixel group (pgroup) is 6 bytes covering 2×2 pixels, `Y00 Y01 Y10 Y11 Cb Cr`
//! (RFC 4175 §4.3); grey frames travel with neutral chroma (Cb = Cr = 128). A line header
//! names the first luma line of a line pair (so line numbers are even) and an offset in
//! pixels; its length is in bytes. The payload is laid out as GStreamer's `rtpvrawpay` does:
//!
//! ```text
//! | extended sequence number (16) | length (16)   |F| line no (15) |C| offset (15) | ...
//! ```
//! then the data of every segment in order. `C` says another line header follows.

use crate::plane::Plane;
use crate::teleop::rtp::{PacketError, RTP_HEADER_LEN, RtpHeader};
use crate::{Error, Result};

/// Bytes per pixel group in 4:2:0 8-bit.
pub const PGROUP: usize = 6;
/// Pixels per pixel group horizontally.
pub const XINC: usize = 2;
/// Luma lines per pixel group (a line pair).
pub const YINC: usize = 2;
/// Chroma value of a grey frame.
pub const NEUTRAL_CHROMA: u8 = 128;
/// The default largest RTP packet (header included), as GStreamer's payloaders use.
pub const DEFAULT_MTU: usize = 1400;
/// Bytes of one line header.
const LINE_HEADER: usize = 6;
/// Bytes of the extended sequence number.
const ESN_LEN: usize = 2;
/// Largest width or height a stream may announce (the line number field has 15 bits; the
/// bound keeps one frame buffer under 16 MiB).
pub const MAX_SIDE: usize = 4096;

/// The size of the frames of a stream (both even, as 4:2:0 needs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Geometry {
    width: usize,
    height: usize,
}

impl Geometry {
    /// Validates a frame size: even, non-zero, at most [`MAX_SIDE`].
    pub fn new(width: usize, height: usize) -> Result<Self> {
        let ok = |side: usize| side > 0 && side.is_multiple_of(2) && side <= MAX_SIDE;
        if !ok(width) || !ok(height) {
            return Err(Error::Parameter {
                name: "frame size",
                value: format!("{width}x{height}"),
                expected: "even width and height from 2 to 4096 (YCbCr-4:2:0)",
            });
        }
        Ok(Geometry { width, height })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Bytes of one frame as I420 (Y plane, then Cb, then Cr), GStreamer's raw layout for
    /// these sizes (strides equal to the widths when the width is a multiple of 8).
    pub fn i420_len(&self) -> usize {
        self.width * self.height * 3 / 2
    }
}

/// In which order the line pairs of a frame go into packets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LineOrder {
    /// Top to bottom (as GStreamer's payloader sends).
    #[default]
    Progressive,
    /// Even line pairs first, then odd ones, never both in one packet: a lost packet
    /// leaves line pairs whose neighbours above and below arrived.
    Interleaved,
}

/// Settings of a [`Packetizer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PacketizerOptions {
    /// Largest RTP packet in bytes, header included (at least 32).
    pub mtu: usize,
    /// Order of the line pairs.
    pub order: LineOrder,
    /// RTP payload type (dynamic, 96..=127).
    pub payload_type: u8,
    /// Synchronisation source of the stream.
    pub ssrc: u32,
    /// The 32-bit sequence number of the first packet (low 16 bits in RTP, high 16 in the
    /// extended sequence number).
    pub first_sequence: u32,
}

impl Default for PacketizerOptions {
    /// MTU 1400, progressive, payload type 96, SSRC and sequence 0 (set them at random).
    fn default() -> Self {
        PacketizerOptions {
            mtu: DEFAULT_MTU,
            order: LineOrder::Progressive,
            payload_type: 96,
            ssrc: 0,
            first_sequence: 0,
        }
    }
}

/// The packets of one frame, stored back to back in one buffer the caller keeps.
#[derive(Clone, Debug, Default)]
pub struct PacketBatch {
    bytes: Vec<u8>,
    ends: Vec<usize>,
}

impl PacketBatch {
    /// An empty batch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of packets.
    pub fn len(&self) -> usize {
        self.ends.len()
    }

    /// True when there is no packet.
    pub fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }

    /// The packets in sending order.
    pub fn iter(&self) -> impl Iterator<Item = &[u8]> {
        let starts = std::iter::once(0).chain(self.ends.iter().copied());
        starts
            .zip(self.ends.iter())
            .map(|(s, &e)| &self.bytes[s..e])
    }

    fn clear(&mut self) {
        self.bytes.clear();
        self.ends.clear();
    }
}

/// One segment to write: a line pair and a run of pixels in it.
#[derive(Clone, Copy, Debug)]
struct Span {
    line: usize,
    offset: usize,
    pixels: usize,
}

/// Packs grey frames into RTP/RFC 4175 packets, numbering them as a stream.
#[derive(Clone, Debug)]
pub struct Packetizer {
    geometry: Geometry,
    options: PacketizerOptions,
    sequence: u32,
    spans: Vec<Span>,
}

impl Packetizer {
    /// A packetizer for frames of one size; errors when the MTU cannot hold one pixel group.
    pub fn new(geometry: Geometry, options: PacketizerOptions) -> Result<Self> {
        if options.mtu < RTP_HEADER_LEN + ESN_LEN + LINE_HEADER + PGROUP + 1 || options.mtu > 65_507
        {
            return Err(Error::Parameter {
                name: "mtu",
                value: options.mtu.to_string(),
                expected: "27 to 65507 bytes",
            });
        }
        if options.payload_type > 127 {
            return Err(Error::Parameter {
                name: "payload type",
                value: options.payload_type.to_string(),
                expected: "0 to 127",
            });
        }
        Ok(Packetizer {
            geometry,
            options,
            sequence: options.first_sequence,
            spans: Vec::new(),
        })
    }

    /// The 32-bit sequence number the next packet will carry.
    pub fn next_sequence(&self) -> u32 {
        self.sequence
    }

    /// Packs `frame` with RTP timestamp `timestamp` into `out` (cleared first); the last
    /// packet has the marker bit. Errors when the frame's size is not the stream's.
    pub fn packetize_into(
        &mut self,
        frame: &Plane<u8>,
        timestamp: u32,
        out: &mut PacketBatch,
    ) -> Result<()> {
        let (width, height) = (self.geometry.width, self.geometry.height);
        if frame.dims() != (width, height) {
            return Err(Error::Shape {
                what: "frame sent on the stream",
                expected: format!("{width}x{height}"),
                got: format!("{}x{}", frame.width(), frame.height()),
            });
        }
        out.clear();
        let pairs = height / YINC;
        let order: Vec<usize> = match self.options.order {
            LineOrder::Progressive => (0..pairs).collect(),
            LineOrder::Interleaved => (0..pairs).step_by(2).chain((1..pairs).step_by(2)).collect(),
        };
        let budget = self.options.mtu - RTP_HEADER_LEN - ESN_LEN;
        let mut index = 0; // position in `order`
        let mut offset = 0; // pixel offset in the current pair
        while index < order.len() {
            // First pass: choose the segments that fit (GStreamer's rule: keep room for a
            // header and at least one pixel group).
            self.spans.clear();
            let mut left = budget;
            let parity = order[index] % 2;
            while index < order.len() && left > LINE_HEADER + PGROUP {
                let pair = order[index];
                if self.options.order == LineOrder::Interleaved && pair % 2 != parity {
                    break;
                }
                left -= LINE_HEADER;
                let remaining = width - offset;
                let whole = remaining / XINC * PGROUP;
                let pixels = if whole <= left {
                    remaining
                } else {
                    left / PGROUP * XINC
                };
                left -= pixels / XINC * PGROUP;
                self.spans.push(Span {
                    line: pair * YINC,
                    offset,
                    pixels,
                });
                if pixels == remaining {
                    index += 1;
                    offset = 0;
                } else {
                    offset += pixels;
                }
            }
            let header = RtpHeader {
                marker: index == order.len(),
                payload_type: self.options.payload_type,
                sequence: self.sequence as u16,
                timestamp,
                ssrc: self.options.ssrc,
            };
            let start = out.bytes.len();
            header.write(&mut out.bytes);
            out.bytes
                .extend_from_slice(&((self.sequence >> 16) as u16).to_be_bytes());
            for (i, span) in self.spans.iter().enumerate() {
                let length = (span.pixels / XINC * PGROUP) as u16;
                let continues = if i + 1 < self.spans.len() { 0x8000 } else { 0 };
                out.bytes.extend_from_slice(&length.to_be_bytes());
                out.bytes
                    .extend_from_slice(&(span.line as u16).to_be_bytes());
                out.bytes
                    .extend_from_slice(&(span.offset as u16 | continues).to_be_bytes());
            }
            for span in &self.spans {
                let top = &frame.row(span.line)[span.offset..span.offset + span.pixels];
                let bottom = &frame.row(span.line + 1)[span.offset..span.offset + span.pixels];
                for (t, b) in top.chunks_exact(2).zip(bottom.chunks_exact(2)) {
                    out.bytes.extend_from_slice(&[
                        t[0],
                        t[1],
                        b[0],
                        b[1],
                        NEUTRAL_CHROMA,
                        NEUTRAL_CHROMA,
                    ]);
                }
            }
            debug_assert!(out.bytes.len() - start <= self.options.mtu);
            out.ends.push(out.bytes.len());
            self.sequence = self.sequence.wrapping_add(1);
        }
        Ok(())
    }

    /// Allocating twin of [`Packetizer::packetize_into`].
    pub fn packetize(&mut self, frame: &Plane<u8>, timestamp: u32) -> Result<PacketBatch> {
        let mut out = PacketBatch::new();
        self.packetize_into(frame, timestamp, &mut out)?;
        Ok(out)
    }
}

/// One line segment of a parsed payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segment {
    /// First luma line of the line pair (even).
    pub line: usize,
    /// First pixel (even).
    pub offset: usize,
    /// Number of pixels (even).
    pub pixels: usize,
    /// Where the segment's pixel groups start in the payload.
    pub data_start: usize,
}

/// The most line headers a payload of `len` bytes can hold.
fn max_segments(len: usize) -> usize {
    len.saturating_sub(ESN_LEN) / (LINE_HEADER + PGROUP)
}

/// A parsed payload: the high 16 bits of the sequence number and the segments.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Payload {
    /// Extended sequence number (GStreamer's payloader leaves it 0).
    pub extended_sequence: u16,
    /// Line segments, in the packet's order.
    pub segments: Vec<Segment>,
}

/// Parses an RFC 4175 4:2:0 payload into `out` (cleared first), checking every segment
/// against `geometry`. Never reads outside `payload`; any fault is an error and nothing of
/// the packet should be used.
pub fn parse_payload_into(
    payload: &[u8],
    geometry: Geometry,
    out: &mut Payload,
) -> Result<(), PacketError> {
    out.segments.clear();
    out.extended_sequence = 0;
    let needed = ESN_LEN + LINE_HEADER + PGROUP;
    if payload.len() < needed {
        return Err(PacketError::TooShort {
            len: payload.len(),
            needed,
        });
    }
    out.extended_sequence = u16::from_be_bytes([payload[0], payload[1]]);
    let limit = max_segments(payload.len());
    let mut pos = ESN_LEN;
    loop {
        if out.segments.len() == limit {
            return Err(PacketError::TooManyLines(limit));
        }
        let Some(h) = payload.get(pos..pos + LINE_HEADER) else {
            return Err(PacketError::TooShort {
                len: payload.len(),
                needed: pos + LINE_HEADER,
            });
        };
        let length = usize::from(u16::from_be_bytes([h[0], h[1]]));
        let field_line = u16::from_be_bytes([h[2], h[3]]);
        let cont_offset = u16::from_be_bytes([h[4], h[5]]);
        let line = field_line & 0x7fff;
        let offset = cont_offset & 0x7fff;
        if length == 0 || length % PGROUP != 0 {
            return Err(PacketError::Length(length));
        }
        let pixels = length / PGROUP * XINC;
        let (l, o) = (usize::from(line), usize::from(offset));
        if field_line & 0x8000 != 0
            || l % YINC != 0
            || l + YINC > geometry.height
            || o % XINC != 0
            || o + pixels > geometry.width
        {
            return Err(PacketError::Line {
                line: field_line,
                offset,
                width: geometry.width,
                height: geometry.height,
            });
        }
        out.segments.push(Segment {
            line: l,
            offset: o,
            pixels,
            data_start: length, // the length for now; turned into a start below
        });
        pos += LINE_HEADER;
        if cont_offset & 0x8000 == 0 {
            break;
        }
    }
    for segment in &mut out.segments {
        let length = segment.data_start;
        if pos + length > payload.len() {
            return Err(PacketError::Length(length));
        }
        segment.data_start = pos;
        pos += length;
    }
    Ok(())
}

/// Writes the luma of `segment` (parsed from `payload` by [`parse_payload_into`] against a
/// geometry of `frame`'s size) into `frame`, and marks its pixels in `mask` (1 = received).
pub fn write_segment(
    payload: &[u8],
    segment: &Segment,
    frame: &mut Plane<u8>,
    mask: &mut Plane<u8>,
) {
    let data = &payload[segment.data_start..segment.data_start + segment.pixels / XINC * PGROUP];
    let range = segment.offset..segment.offset + segment.pixels;
    for dy in 0..YINC {
        let row = &mut frame.row_mut(segment.line + dy)[range.clone()];
        for (pair, group) in row.chunks_exact_mut(2).zip(data.chunks_exact(PGROUP)) {
            pair[0] = group[2 * dy];
            pair[1] = group[2 * dy + 1];
        }
        mask.row_mut(segment.line + dy)[range.clone()].fill(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::teleop::rtp::parse;

    fn frame(width: usize, height: usize) -> Plane<u8> {
        Plane::from_fn(width, height, |x, y| (x * 7 + y * 13 + x * y) as u8)
    }

    /// Slow obvious depacketizer: every packet parsed, every segment written.
    fn rebuild(batch: &PacketBatch, geometry: Geometry) -> (Plane<u8>, Plane<u8>) {
        let mut out = Plane::new(geometry.width(), geometry.height());
        let mut mask = Plane::new(geometry.width(), geometry.height());
        let mut payload = Payload::default();
        for bytes in batch.iter() {
            let packet = parse(bytes).unwrap();
            parse_payload_into(packet.payload, geometry, &mut payload).unwrap();
            for s in &payload.segments {
                write_segment(packet.payload, s, &mut out, &mut mask);
            }
        }
        (out, mask)
    }

    #[test]
    fn both_orders_rebuild_the_frame_under_the_mtu_with_one_marker() {
        for (w, h) in [(352, 288), (2, 2), (64, 6), (700, 10)] {
            let geometry = Geometry::new(w, h).unwrap();
            let truth = frame(w, h);
            for order in [LineOrder::Progressive, LineOrder::Interleaved] {
                let options = PacketizerOptions {
                    order,
                    first_sequence: 0xffff,
                    ..Default::default()
                };
                let mut p = Packetizer::new(geometry, options).unwrap();
                let batch = p.packetize(&truth, 1234).unwrap();
                let (got, mask) = rebuild(&batch, geometry);
                assert_eq!(got, truth, "{w}x{h} {order:?}");
                assert!(mask.data().iter().all(|&m| m == 1));
                let packets: Vec<_> = batch.iter().map(|b| parse(b).unwrap()).collect();
                for (i, pk) in packets.iter().enumerate() {
                    assert_eq!(pk.header.marker, i + 1 == packets.len());
                    assert_eq!(pk.header.timestamp, 1234);
                }
                assert!(batch.iter().all(|b| b.len() <= DEFAULT_MTU));
                // Sequence numbers continue across the 16-bit wrap into the extension.
                assert_eq!(packets[0].header.sequence, 0xffff);
                if packets.len() > 1 {
                    assert_eq!(packets[1].header.sequence, 0);
                    assert_eq!(&packets[1].payload[..2], &[0, 1]);
                }
                assert_eq!(p.next_sequence(), 0xffff + packets.len() as u32);
            }
        }
    }

    #[test]
    fn cif_packets_are_filled_like_gstreamers_payloader() {
        // 1400 - 12 (RTP) - 2 (ESN) = 1386 bytes: one header + 1056 bytes of pair 0, then a
        // second header and (1386 - 1062 - 6) / 6 = 53 pgroups = 106 pixels of pair 1.
        let geometry = Geometry::new(352, 288).unwrap();
        let mut p = Packetizer::new(geometry, PacketizerOptions::default()).unwrap();
        let batch = p.packetize(&frame(352, 288), 0).unwrap();
        let first = parse(batch.iter().next().unwrap()).unwrap();
        let mut payload = Payload::default();
        parse_payload_into(first.payload, geometry, &mut payload).unwrap();
        let spans: Vec<_> = payload
            .segments
            .iter()
            .map(|s| (s.line, s.offset, s.pixels))
            .collect();
        assert_eq!(spans, vec![(0, 0, 352), (2, 0, 106)]);
        assert_eq!(first.payload.len(), 2 + 6 + 1056 + 6 + 53 * 6);
    }

    #[test]
    fn interleaved_packets_never_mix_even_and_odd_pairs() {
        let geometry = Geometry::new(64, 40).unwrap();
        let options = PacketizerOptions {
            order: LineOrder::Interleaved,
            mtu: 300,
            ..Default::default()
        };
        let mut p = Packetizer::new(geometry, options).unwrap();
        let batch = p.packetize(&frame(64, 40), 0).unwrap();
        let mut payload = Payload::default();
        for bytes in batch.iter() {
            let pk = parse(bytes).unwrap();
            parse_payload_into(pk.payload, geometry, &mut payload).unwrap();
            let parities: Vec<_> = payload.segments.iter().map(|s| s.line / 2 % 2).collect();
            assert!(parities.windows(2).all(|w| w[0] == w[1]), "{parities:?}");
        }
    }

    #[test]
    fn wrong_sizes_and_lines_are_refused() {
        let geometry = Geometry::new(8, 4).unwrap();
        assert!(Geometry::new(7, 4).is_err());
        assert!(Geometry::new(0, 4).is_err());
        assert!(Geometry::new(8, 5000).is_err());
        let mut p = Packetizer::new(geometry, PacketizerOptions::default()).unwrap();
        assert!(p.packetize(&frame(8, 6), 0).is_err());
        let mut payload = Payload::default();
        let seg = |len: u16, line: u16, off: u16| {
            let mut v = vec![0, 0];
            v.extend_from_slice(&len.to_be_bytes());
            v.extend_from_slice(&line.to_be_bytes());
            v.extend_from_slice(&off.to_be_bytes());
            v.extend(std::iter::repeat_n(9, usize::from(len)));
            v
        };
        assert!(parse_payload_into(&seg(24, 2, 0), geometry, &mut payload).is_ok());
        let cases = [
            (seg(24, 4, 0), "line past the frame"),
            (seg(24, 1, 0), "odd line"),
            (seg(24, 0x8000, 0), "second field"),
            (seg(6, 0, 7), "odd offset"),
            (seg(18, 0, 4), "segment past the right edge"),
            (seg(5, 0, 0), "length not a pgroup multiple"),
        ];
        for (bytes, what) in cases {
            assert!(
                parse_payload_into(&bytes, geometry, &mut payload).is_err(),
                "{what}"
            );
        }
        let mut short = seg(24, 0, 0);
        short.truncate(20);
        assert!(matches!(
            parse_payload_into(&short, geometry, &mut payload),
            Err(PacketError::Length(24))
        ));
        let mut dangling = seg(6, 0, 0);
        dangling[6] |= 0x80; // continuation but no second header: bytes read as one
        assert!(parse_payload_into(&dangling, geometry, &mut payload).is_err());
    }
}
