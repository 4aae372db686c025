//! RFC 4175 uncompressed video payload, 8-bit `YCbCr-4:2:0` or `YCbCr-4:2:2`: packing grey
//! frames into RTP packets under an MTU, and parsing untrusted payloads back into line
//! segments.
//!
//! A pixel group (pgroup, RFC 4175 §4.3) of 4:2:0 is 6 bytes covering 2×2 pixels,
//! `Y00 Y01 Y10 Y11 Cb Cr`, and a line header names the first luma line of a line pair (so
//! line numbers are even); a pgroup of 4:2:2 is 4 bytes covering 2 pixels of one line,
//! `Cb Y0 Cr Y1`, and line numbers are every line. Grey frames travel with neutral chroma
//! (Cb = Cr = 128). A line header's offset is in pixels, its length in bytes. The payload is
//! laid out as GStreamer's `rtpvrawpay` does:
//!
//! ```text
//! | extended sequence number (16) | length (16)   |F| line no (15) |C| offset (15) | ...
//! ```
//! then the data of every segment in order. `C` says another line header follows.
//!
//! RFC 4175 carries neither the size nor the sampling in the packets: both come from the
//! session description ([`crate::teleop::sdp`]), so a receiver told the wrong sampling
//! refuses the packets with [`PacketError::Sampling`], which names the sampling it expected.

use crate::plane::Plane;
use crate::teleop::rtp::{PacketError, RTP_HEADER_LEN, RtpHeader};
use crate::{Error, Result};

/// Bytes per pixel group in 4:2:0 8-bit.
pub const PGROUP: usize = 6;
/// Pixels per pixel group horizontally (4:2:0 and 4:2:2 alike).
pub const XINC: usize = 2;
/// Luma lines per pixel group in 4:2:0 (a line pair).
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

/// The chroma sampling of a stream, 8 bits per sample (RFC 4175 §4.3 and the `sampling`
/// parameter of its media type, §6.1).
///
/// 4:2:0 is the default: our receivers assume it when no session description names the
/// sampling (RFC 4175 has no sampling in the packets), and it is a quarter fewer bytes than
/// 4:2:2 for the same frame. 4:2:2 is what most RFC 4175 equipment and ffmpeg decode, and
/// the one that takes odd heights; the session description tells a receiver which it is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Sampling {
    /// `YCbCr-4:2:0`: 6-byte pgroups `Y00 Y01 Y10 Y11 Cb Cr` over 2×2 pixels.
    #[default]
    Ycbcr420,
    /// `YCbCr-4:2:2`: 4-byte pgroups `Cb Y0 Cr Y1` over 2 pixels of one line (GStreamer's
    /// `UYVY`, ffmpeg's `uyvy422`).
    Ycbcr422,
}

impl Sampling {
    /// Both samplings, 4:2:0 first.
    pub const ALL: [Sampling; 2] = [Sampling::Ycbcr420, Sampling::Ycbcr422];

    /// The name in an SDP `fmtp` line and in GStreamer caps (`YCbCr-4:2:0`, `YCbCr-4:2:2`).
    pub const fn sdp_name(self) -> &'static str {
        match self {
            Sampling::Ycbcr420 => "YCbCr-4:2:0",
            Sampling::Ycbcr422 => "YCbCr-4:2:2",
        }
    }

    /// The sampling an SDP `sampling=` value names (exact, as RFC 4175 §6.1 spells it);
    /// `None` for the others (`RGB`, `YCbCr-4:4:4`, ...).
    pub fn from_sdp_name(name: &str) -> Option<Sampling> {
        Sampling::ALL.into_iter().find(|s| s.sdp_name() == name)
    }

    /// Luma rows one line header covers: 2 for 4:2:0 (a line pair), 1 for 4:2:2.
    pub const fn rows_per_line(self) -> usize {
        match self {
            Sampling::Ycbcr420 => 2,
            Sampling::Ycbcr422 => 1,
        }
    }

    /// Bytes of one pixel group: 6 for 4:2:0, 4 for 4:2:2.
    pub const fn pgroup_bytes(self) -> usize {
        match self {
            Sampling::Ycbcr420 => 6,
            Sampling::Ycbcr422 => 4,
        }
    }

    /// Pixels of one line a pixel group covers (2 for both).
    pub const fn pgroup_pixels(self) -> usize {
        XINC
    }
}

impl std::fmt::Display for Sampling {
    /// The SDP name.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.sdp_name())
    }
}

impl std::str::FromStr for Sampling {
    type Err = Error;

    /// `4:2:0` or `4:2:2`, or the SDP names `YCbCr-4:2:0` and `YCbCr-4:2:2`.
    fn from_str(text: &str) -> Result<Self> {
        let text = text.trim();
        let short = text.strip_prefix("YCbCr-").unwrap_or(text);
        Sampling::ALL
            .into_iter()
            .find(|s| s.sdp_name().strip_prefix("YCbCr-") == Some(short))
            .ok_or_else(|| Error::Parameter {
                name: "sampling",
                value: text.to_string(),
                expected: "4:2:0 or 4:2:2 (YCbCr-4:2:0, YCbCr-4:2:2, 8-bit)",
            })
    }
}

/// The size and sampling of the frames of a stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Geometry {
    width: usize,
    height: usize,
    sampling: Sampling,
}

impl Geometry {
    /// Validates a 4:2:0 frame size: even, non-zero, at most [`MAX_SIDE`].
    pub fn new(width: usize, height: usize) -> Result<Self> {
        Geometry::with_sampling(width, height, Sampling::Ycbcr420)
    }

    /// Validates a frame size for `sampling`: the width even (a pixel group covers two
    /// pixels), the height even for 4:2:0 (line pairs) and any for 4:2:2, both from 1 to
    /// [`MAX_SIDE`].
    pub fn with_sampling(width: usize, height: usize, sampling: Sampling) -> Result<Self> {
        let rows = sampling.rows_per_line();
        let ok =
            |side: usize, step: usize| side > 0 && side.is_multiple_of(step) && side <= MAX_SIDE;
        if !ok(width, XINC) || !ok(height, rows) {
            return Err(Error::Parameter {
                name: "frame size",
                value: format!("{width}x{height}"),
                expected: match sampling {
                    Sampling::Ycbcr420 => {
                        "even width and height from 2 to 4096 (YCbCr-4:2:0 pairs lines; \
                         an odd height can go as YCbCr-4:2:2, --sampling 4:2:2)"
                    }
                    Sampling::Ycbcr422 => {
                        "an even width from 2 to 4096 and a height from 1 to 4096 (YCbCr-4:2:2)"
                    }
                },
            });
        }
        Ok(Geometry {
            width,
            height,
            sampling,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The sampling on the wire.
    pub fn sampling(&self) -> Sampling {
        self.sampling
    }

    /// Bytes of one frame as I420 (Y plane, then Cb, then Cr), GStreamer's raw layout for
    /// 4:2:0 at these sizes (strides equal to the widths when the width is a multiple of 8).
    pub fn i420_len(&self) -> usize {
        self.width * self.height * 3 / 2
    }

    /// Bytes of one frame in GStreamer's raw layout for the sampling: I420 for 4:2:0,
    /// packed `UYVY` (2 bytes a pixel) for 4:2:2.
    pub fn raw_len(&self) -> usize {
        match self.sampling {
            Sampling::Ycbcr420 => self.i420_len(),
            Sampling::Ycbcr422 => self.width * self.height * 2,
        }
    }
}

/// In which order the lines (4:2:0: line pairs) of a frame go into packets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LineOrder {
    /// Top to bottom (as GStreamer's payloader sends).
    #[default]
    Progressive,
    /// Even lines (line pairs) first, then odd ones, never both in one packet: a lost
    /// packet leaves lines whose neighbours above and below arrived.
    Interleaved,
}

/// Settings of a [`Packetizer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PacketizerOptions {
    /// Largest RTP packet in bytes, header included (at least 32).
    pub mtu: usize,
    /// Order of the lines (line pairs).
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

/// One segment to write: a line (4:2:0: a line pair) and a run of pixels in it.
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
    /// A packetizer for frames of one size and sampling; errors when the MTU cannot hold
    /// one pixel group.
    pub fn new(geometry: Geometry, options: PacketizerOptions) -> Result<Self> {
        let pgroup = geometry.sampling.pgroup_bytes();
        if options.mtu < RTP_HEADER_LEN + ESN_LEN + LINE_HEADER + pgroup + 1 || options.mtu > 65_507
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

    /// The stream's geometry (size and sampling).
    pub fn geometry(&self) -> Geometry {
        self.geometry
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
        let sampling = self.geometry.sampling;
        let (rows, pgroup) = (sampling.rows_per_line(), sampling.pgroup_bytes());
        // A unit is what one line header names: a line pair (4:2:0) or a line (4:2:2).
        let units = height / rows;
        let evens = units.div_ceil(2);
        let order = self.options.order;
        let unit_at = |i: usize| match order {
            LineOrder::Progressive => i,
            LineOrder::Interleaved if i < evens => 2 * i,
            LineOrder::Interleaved => 2 * (i - evens) + 1,
        };
        let budget = self.options.mtu - RTP_HEADER_LEN - ESN_LEN;
        let mut index = 0; // position in the sending order
        let mut offset = 0; // pixel offset in the current unit
        while index < units {
            // First pass: choose the segments that fit (GStreamer's rule: keep room for a
            // header and at least one pixel group).
            self.spans.clear();
            let mut left = budget;
            let parity = unit_at(index) % 2;
            while index < units && left > LINE_HEADER + pgroup {
                let unit = unit_at(index);
                if order == LineOrder::Interleaved && unit % 2 != parity {
                    break;
                }
                left -= LINE_HEADER;
                let remaining = width - offset;
                let whole = remaining / XINC * pgroup;
                let pixels = if whole <= left {
                    remaining
                } else {
                    left / pgroup * XINC
                };
                left -= pixels / XINC * pgroup;
                self.spans.push(Span {
                    line: unit * rows,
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
                marker: index == units,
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
                let length = (span.pixels / XINC * pgroup) as u16;
                let continues = if i + 1 < self.spans.len() { 0x8000 } else { 0 };
                out.bytes.extend_from_slice(&length.to_be_bytes());
                out.bytes
                    .extend_from_slice(&(span.line as u16).to_be_bytes());
                out.bytes
                    .extend_from_slice(&(span.offset as u16 | continues).to_be_bytes());
            }
            for span in &self.spans {
                let run = span.offset..span.offset + span.pixels;
                let top = &frame.row(span.line)[run.clone()];
                match sampling {
                    Sampling::Ycbcr420 => {
                        let bottom = &frame.row(span.line + 1)[run];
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
                    Sampling::Ycbcr422 => {
                        for y in top.chunks_exact(2) {
                            out.bytes.extend_from_slice(&[
                                NEUTRAL_CHROMA,
                                y[0],
                                NEUTRAL_CHROMA,
                                y[1],
                            ]);
                        }
                    }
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

/// One line segment of a parsed payload, checked against the geometry it was parsed for.
/// Only [`parse_payload_into`] makes one (its fields are the crate's), so a segment always
/// lies inside its payload and its frame. A segment cannot be built by hand (it used to
/// be, and writing one that lay outside the frame panicked):
///
/// ```compile_fail
/// let forged = wavegate::teleop::rfc4175::Segment { line: 4094, offset: 0, pixels: 2, data_start: 0 };
/// ```
/// and writing segments into frames is the jitter buffer's own business:
///
/// ```compile_fail
/// use wavegate::teleop::rfc4175::write_segment;
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segment {
    /// First luma line (even in 4:2:0, where it names a line pair).
    pub(crate) line: usize,
    /// First pixel (even).
    pub(crate) offset: usize,
    /// Number of pixels (even).
    pub(crate) pixels: usize,
    /// Where the segment's pixel groups start in the payload.
    pub(crate) data_start: usize,
    /// The sampling of its pixel groups.
    pub(crate) sampling: Sampling,
}

impl Segment {
    /// First luma line it covers.
    pub fn line(&self) -> usize {
        self.line
    }

    /// Luma rows it covers from [`Segment::line`] (2 in 4:2:0, 1 in 4:2:2).
    pub fn rows(&self) -> usize {
        self.sampling.rows_per_line()
    }

    /// First pixel it covers.
    pub fn offset(&self) -> usize {
        self.offset
    }

    /// Number of pixels it covers on each of its rows.
    pub fn pixels(&self) -> usize {
        self.pixels
    }

    /// The sampling of its pixel groups.
    pub fn sampling(&self) -> Sampling {
        self.sampling
    }
}

/// The most line headers a payload of `len` bytes can hold.
fn max_segments(len: usize, pgroup: usize) -> usize {
    len.saturating_sub(ESN_LEN) / (LINE_HEADER + pgroup)
}

/// A parsed payload: the high 16 bits of the sequence number and the segments.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Payload {
    /// Extended sequence number (GStreamer's payloader leaves it 0).
    pub extended_sequence: u16,
    /// Line segments, in the packet's order.
    pub segments: Vec<Segment>,
}

impl Payload {
    /// True when the first segment starts a frame (line 0, offset 0).
    pub(crate) fn starts_frame(&self) -> bool {
        self.segments
            .first()
            .is_some_and(|s| s.line == 0 && s.offset == 0)
    }
}

/// Parses an RFC 4175 payload of `geometry`'s sampling into `out` (cleared first), checking
/// every segment against `geometry`. Never reads outside `payload`; any fault is an error
/// and nothing of the packet should be used. A segment that cannot be of the sampling (a
/// partial pixel group, an odd line in 4:2:0) is [`PacketError::Sampling`].
pub fn parse_payload_into(
    payload: &[u8],
    geometry: Geometry,
    out: &mut Payload,
) -> Result<(), PacketError> {
    out.segments.clear();
    out.extended_sequence = 0;
    let sampling = geometry.sampling;
    let (rows, pgroup) = (sampling.rows_per_line(), sampling.pgroup_bytes());
    let needed = ESN_LEN + LINE_HEADER + pgroup;
    if payload.len() < needed {
        return Err(PacketError::TooShort {
            len: payload.len(),
            needed,
        });
    }
    out.extended_sequence = u16::from_be_bytes([payload[0], payload[1]]);
    let limit = max_segments(payload.len(), pgroup);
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
        if length == 0 {
            return Err(PacketError::Length(length));
        }
        let (l, o) = (usize::from(line), usize::from(offset));
        if !length.is_multiple_of(pgroup) || (field_line & 0x8000 == 0 && !l.is_multiple_of(rows)) {
            return Err(PacketError::Sampling {
                sampling,
                line,
                length,
            });
        }
        let pixels = length / pgroup * XINC;
        if field_line & 0x8000 != 0
            || l + rows > geometry.height
            || !o.is_multiple_of(XINC)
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
            sampling,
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
/// The crate's own: a segment is only valid with the payload and the frame size it was
/// parsed for.
pub(crate) fn write_segment(
    payload: &[u8],
    segment: &Segment,
    frame: &mut Plane<u8>,
    mask: &mut Plane<u8>,
) {
    let sampling = segment.sampling;
    let pgroup = sampling.pgroup_bytes();
    let data = &payload[segment.data_start..segment.data_start + segment.pixels / XINC * pgroup];
    let range = segment.offset..segment.offset + segment.pixels;
    for dy in 0..sampling.rows_per_line() {
        let row = &mut frame.row_mut(segment.line + dy)[range.clone()];
        // Where the two luma samples of a pixel pair sit in its pgroup.
        let (first, second) = match sampling {
            Sampling::Ycbcr420 => (2 * dy, 2 * dy + 1),
            Sampling::Ycbcr422 => (1, 3),
        };
        for (pair, group) in row.chunks_exact_mut(2).zip(data.chunks_exact(pgroup)) {
            pair[0] = group[first];
            pair[1] = group[second];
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
        let sizes = [(352, 288), (2, 2), (64, 6), (700, 10)];
        let odd = [(320, 243), (2, 1), (64, 7)]; // 4:2:2 only
        for (w, h, sampling) in sizes
            .iter()
            .flat_map(|&(w, h)| Sampling::ALL.map(|s| (w, h, s)))
            .chain(odd.iter().map(|&(w, h)| (w, h, Sampling::Ycbcr422)))
        {
            let geometry = Geometry::with_sampling(w, h, sampling).unwrap();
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
                assert_eq!(got, truth, "{w}x{h} {sampling} {order:?}");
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
    fn interleaved_packets_never_mix_even_and_odd_lines() {
        for sampling in Sampling::ALL {
            let geometry = Geometry::with_sampling(64, 40, sampling).unwrap();
            let options = PacketizerOptions {
                order: LineOrder::Interleaved,
                mtu: 300,
                ..Default::default()
            };
            let mut p = Packetizer::new(geometry, options).unwrap();
            let batch = p.packetize(&frame(64, 40), 0).unwrap();
            let mut payload = Payload::default();
            let rows = sampling.rows_per_line();
            for bytes in batch.iter() {
                let pk = parse(bytes).unwrap();
                parse_payload_into(pk.payload, geometry, &mut payload).unwrap();
                let parities: Vec<_> = payload.segments.iter().map(|s| s.line / rows % 2).collect();
                assert!(parities.windows(2).all(|w| w[0] == w[1]), "{parities:?}");
            }
        }
    }

    #[test]
    fn ycbcr_422_packets_have_rfc_4175_pgroups_and_a_header_per_line() {
        // RFC 4175 §4.3: a 4:2:2 8-bit pgroup is `Cb Y0 Cr Y1` for two pixels of one line,
        // and line numbers count every line. 1386 payload bytes after the ESN hold one
        // header + 64 bytes of line 0, then headers and whole lines 1.. until full.
        let geometry = Geometry::with_sampling(32, 3, Sampling::Ycbcr422).unwrap();
        let truth = frame(32, 3);
        let mut p = Packetizer::new(geometry, PacketizerOptions::default()).unwrap();
        let batch = p.packetize(&truth, 0).unwrap();
        assert_eq!(batch.len(), 1);
        let pk = parse(batch.iter().next().unwrap()).unwrap();
        let headers = &pk.payload[2..2 + 18];
        assert_eq!(
            headers,
            &[
                0, 64, 0, 0, 0x80, 0, 0, 64, 0, 1, 0x80, 0, 0, 64, 0, 2, 0, 0
            ]
        );
        let data = &pk.payload[20..];
        assert_eq!(data.len(), 3 * 64);
        for y in 0..3 {
            for x in (0..32).step_by(2) {
                let g = &data[y * 64 + x * 2..][..4];
                assert_eq!(g, &[128, truth.get(x, y), 128, truth.get(x + 1, y)]);
            }
        }
    }

    #[test]
    fn a_stream_of_the_other_sampling_is_refused_naming_the_expected_one() {
        // A 4:2:2 CIF line (704 bytes) is not whole 6-byte groups, and line 1 is odd.
        let g422 = Geometry::with_sampling(352, 288, Sampling::Ycbcr422).unwrap();
        let g420 = Geometry::new(352, 288).unwrap();
        let mut payload = Payload::default();
        for (sent, told) in [(g422, g420), (g420, g422)] {
            let mut p = Packetizer::new(sent, PacketizerOptions::default()).unwrap();
            let batch = p.packetize(&frame(352, 288), 0).unwrap();
            let refused: Vec<_> = batch
                .iter()
                .map(|b| parse_payload_into(parse(b).unwrap().payload, told, &mut payload))
                .collect();
            assert!(
                refused.iter().all(|r| r.is_err()),
                "{sent:?} read as {told:?}"
            );
            if told == g420 {
                let first = refused[0].unwrap_err();
                assert_eq!(
                    first,
                    PacketError::Sampling {
                        sampling: Sampling::Ycbcr420,
                        line: 0,
                        length: 704
                    }
                );
                let text = first.to_string();
                assert!(
                    text.contains("YCbCr-4:2:0") && text.contains("UYVY"),
                    "{text}"
                );
            }
        }
    }

    #[test]
    fn sampling_names_parse_and_odd_heights_name_the_way_out() {
        for s in Sampling::ALL {
            assert_eq!(Sampling::from_sdp_name(s.sdp_name()), Some(s));
            assert_eq!(s.to_string().parse::<Sampling>().unwrap(), s);
        }
        assert_eq!("4:2:2".parse::<Sampling>().unwrap(), Sampling::Ycbcr422);
        assert_eq!(" 4:2:0".parse::<Sampling>().unwrap(), Sampling::Ycbcr420);
        assert!(
            "RGB"
                .parse::<Sampling>()
                .unwrap_err()
                .to_string()
                .contains("RGB")
        );
        assert_eq!(Sampling::from_sdp_name("ycbcr-4:2:2"), None);
        let yale = Geometry::new(320, 243).unwrap_err().to_string();
        assert!(yale.contains("320x243") && yale.contains("4:2:2"), "{yale}");
        let g = Geometry::with_sampling(320, 243, Sampling::Ycbcr422).unwrap();
        assert_eq!(
            (g.raw_len(), g.sampling()),
            (320 * 243 * 2, Sampling::Ycbcr422)
        );
        assert!(Geometry::with_sampling(321, 243, Sampling::Ycbcr422).is_err());
        assert!(Geometry::with_sampling(2, 0, Sampling::Ycbcr422).is_err());
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]

        /// Any bytes: an error or segments inside the payload and the frame, never a panic;
        /// writing what parsed stays inside the frame.
        #[test]
        fn hostile_payloads_give_errors_or_segments_inside_the_frame(
            bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..200),
            w in 1usize..20,
            h in 1usize..20,
            s422 in proptest::prelude::any::<bool>(),
        ) {
            let sampling = if s422 { Sampling::Ycbcr422 } else { Sampling::Ycbcr420 };
            let rows = sampling.rows_per_line();
            let Ok(geometry) = Geometry::with_sampling(2 * w, rows * h, sampling) else {
                return Err(proptest::test_runner::TestCaseError::fail("size"));
            };
            let mut payload = Payload::default();
            if parse_payload_into(&bytes, geometry, &mut payload).is_ok() {
                let mut frame = Plane::new(geometry.width(), geometry.height());
                let mut mask = Plane::new(geometry.width(), geometry.height());
                for seg in &payload.segments {
                    proptest::prop_assert!(seg.line() + seg.rows() <= geometry.height());
                    proptest::prop_assert!(seg.offset() + seg.pixels() <= geometry.width());
                    let end = seg.data_start + seg.pixels() / XINC * sampling.pgroup_bytes();
                    proptest::prop_assert!(end <= bytes.len());
                    write_segment(&bytes, seg, &mut frame, &mut mask);
                }
            }
        }

        /// Any size, sampling, order and MTU: the packets rebuild the frame exactly.
        #[test]
        fn any_frame_round_trips(
            w in 1usize..40,
            h in 1usize..30,
            s422 in proptest::prelude::any::<bool>(),
            interleave in proptest::prelude::any::<bool>(),
            mtu in 27usize..400,
        ) {
            let sampling = if s422 { Sampling::Ycbcr422 } else { Sampling::Ycbcr420 };
            let (w, h) = (2 * w, sampling.rows_per_line() * h);
            let geometry = Geometry::with_sampling(w, h, sampling).unwrap();
            let order = if interleave { LineOrder::Interleaved } else { LineOrder::Progressive };
            let options = PacketizerOptions { mtu, order, ..Default::default() };
            let mut p = Packetizer::new(geometry, options).unwrap();
            let truth = frame(w, h);
            let batch = p.packetize(&truth, 7).unwrap();
            proptest::prop_assert!(batch.iter().all(|b| b.len() <= mtu));
            let (got, mask) = rebuild(&batch, geometry);
            proptest::prop_assert!(got == truth);
            proptest::prop_assert!(mask.data().iter().all(|&m| m == 1));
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
