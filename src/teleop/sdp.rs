//! Session descriptions (SDP, RFC 4566) of an RFC 4175 raw-video stream: the text the
//! sender writes and an independent receiver (ffmpeg, GStreamer's `sdpdemux`, our viewer)
//! opens, and a parser of untrusted text that returns the stream's geometry, sampling and
//! payload type.
//!
//! RFC 4175 carries neither the frame size nor the sampling in the packets: the media
//! type's parameters (§6.1) do, in the `fmtp` line of the payload type that `rtpmap` maps
//! to `raw/90000`:
//!
//! ```text
//! m=video 5004 RTP/AVP 96
//! a=rtpmap:96 raw/90000
//! a=fmtp:96 sampling=YCbCr-4:2:2; width=352; height=288; depth=8; colorimetry=BT601-5
//! ```
//! `sampling`, `width`, `height`, `depth` and `colorimetry` are required by RFC 4175; the
//! parser takes a description without `colorimetry` (ffmpeg writes none) and ignores its
//! value (a grey frame's luma does not depend on it), and refuses by name what the link
//! cannot carry: another sampling (`RGB`, `YCbCr-4:4:4`, ...), a depth other than 8,
//! `interlace`, another encoding than `raw`.

use std::fmt::Write as _;
use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};

use crate::teleop::jitter::VIDEO_CLOCK_HZ;
use crate::teleop::rfc4175::{Geometry, Sampling};

/// Largest session description read (bytes); real ones are a few hundred.
pub const MAX_SDP_BYTES: usize = 64 << 10;

/// Characters of an offending line or value quoted in an error.
const QUOTE: usize = 60;

/// Why a session description was refused.
#[derive(Debug, thiserror::Error)]
pub enum SdpError {
    /// The file could not be read.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        cause: std::io::Error,
    },
    /// Longer than [`MAX_SDP_BYTES`].
    #[error("session description of {len} bytes, expected at most {limit}")]
    TooLong {
        /// Its length.
        len: u64,
        /// The limit.
        limit: usize,
    },
    /// Not UTF-8 text.
    #[error("session description is not UTF-8 text")]
    NotText,
    /// The first line is not `v=0`.
    #[error("first line {got:?}: expected v=0 (RFC 4566)")]
    Version {
        /// The first line.
        got: String,
    },
    /// A line that does not have the shape its type needs.
    #[error("line {number} {text:?}: expected {expected}")]
    BadLine {
        /// 1-based line number.
        number: usize,
        /// The line.
        text: String,
        /// Its shape, in words.
        expected: &'static str,
    },
    /// No `m=video` section with a payload type mapped to RFC 4175 `raw/90000`.
    #[error(
        "no raw video: expected an m=video section whose payload type has \
         a=rtpmap:<pt> raw/90000 (RFC 4175){found}",
        found = found_encodings(.encodings)
    )]
    NoRawVideo {
        /// The video encodings found instead (`96 H264/90000`, ...).
        encodings: Vec<String>,
    },
    /// No connection address (`c=`) for the raw video section.
    #[error("no c= line for the video: expected c=IN IP4 <address> (or IP6)")]
    NoConnection,
    /// The raw payload type has no `fmtp` line, or it lacks a required parameter.
    #[error(
        "a=fmtp:{payload_type} has no {name}: RFC 4175 needs sampling, width, height and depth"
    )]
    MissingParameter {
        /// The payload type.
        payload_type: u8,
        /// The missing parameter (or `fmtp` for the whole line).
        name: &'static str,
    },
    /// A parameter whose value is not what the link takes.
    #[error("fmtp {name}={value:?}: expected {expected}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: String,
        /// What is taken, in words.
        expected: &'static str,
    },
    /// The stream's sampling is not one the link carries.
    #[error(
        "sampling {got:?} is not supported: expected YCbCr-4:2:0 or YCbCr-4:2:2 \
         (8-bit); send the stream as one of those (GStreamer: format=UYVY or I420)"
    )]
    Sampling {
        /// The `sampling=` value.
        got: String,
    },
    /// The frame size does not fit the sampling or the limits.
    #[error("fmtp size: {0}")]
    Geometry(#[source] crate::Error),
}

/// `; found A, B` for the encodings found instead of raw video, or nothing.
fn found_encodings(encodings: &[String]) -> String {
    if encodings.is_empty() {
        String::new()
    } else {
        format!("; found {}", encodings.join(", "))
    }
}

/// What a receiver needs of a stream, and what a sender announces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SessionDescription {
    /// Where the stream goes: the `c=` address and the `m=video` port.
    pub destination: SocketAddr,
    /// The RTP payload type mapped to `raw/90000`.
    pub payload_type: u8,
    /// Frame size and sampling (`fmtp` `width`, `height`, `sampling`; depth is 8).
    pub geometry: Geometry,
    /// Frames per second (`a=framerate`, or SMPTE 2110's `exactframerate` in `fmtp`).
    pub frame_rate: Option<f64>,
    /// The session id of the `o=` line (RFC 4566 §5.2: unique per session; the sender
    /// uses its SSRC).
    pub session_id: u64,
}

impl SessionDescription {
    /// The description as RFC 4566 text, lines ended by CRLF.
    pub fn to_text(&self) -> String {
        let ip = self.destination.ip();
        let family = if ip.is_ipv4() { "IP4" } else { "IP6" };
        let pt = self.payload_type;
        let g = &self.geometry;
        let mut text = String::new();
        // Writing to a String cannot fail.
        let _ = write!(
            text,
            "v=0\r\n\
             o=- {id} 1 IN {family} {ip}\r\n\
             s=wavegate teleop\r\n\
             c=IN {family} {ip}\r\n\
             t=0 0\r\n\
             m=video {port} RTP/AVP {pt}\r\n\
             a=rtpmap:{pt} raw/{VIDEO_CLOCK_HZ}\r\n\
             a=fmtp:{pt} sampling={sampling}; width={w}; height={h}; depth=8; \
             colorimetry=BT601-5\r\n",
            id = self.session_id,
            port = self.destination.port(),
            sampling = g.sampling(),
            w = g.width(),
            h = g.height(),
        );
        if let Some(fps) = self.frame_rate {
            let _ = write!(text, "a=framerate:{fps}\r\n");
        }
        text
    }
}

impl std::fmt::Display for SessionDescription {
    /// [`SessionDescription::to_text`].
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.to_text())
    }
}

/// Reads and parses a session description file (at most [`MAX_SDP_BYTES`]).
pub fn read(path: &Path) -> Result<SessionDescription, SdpError> {
    use std::io::Read;
    let io = |cause| SdpError::Io {
        path: path.to_path_buf(),
        cause,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(MAX_SDP_BYTES as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() > MAX_SDP_BYTES {
        let len = std::fs::metadata(path).map_or(bytes.len() as u64, |m| m.len());
        return Err(SdpError::TooLong {
            len,
            limit: MAX_SDP_BYTES,
        });
    }
    let text = String::from_utf8(bytes).map_err(|_| SdpError::NotText)?;
    parse(&text)
}

/// The first `QUOTE` characters of `text`.
fn quote(text: &str) -> String {
    text.chars().take(QUOTE).collect()
}

/// One `m=` section as far as the parser needs it.
#[derive(Debug, Default)]
struct Media {
    line: usize,
    video: bool,
    port: u16,
    formats: Vec<u8>,
    connection: Option<IpAddr>,
    rtpmaps: Vec<(u8, String)>,
    fmtps: Vec<(u8, String)>,
    frame_rate: Option<f64>,
}

/// Parses the address of a `c=` line: `IN IP4 <address>[/ttl[/count]]` or `IN IP6 ...`.
fn connection(value: &str) -> Option<IpAddr> {
    let mut parts = value.split_ascii_whitespace();
    let (net, family, address) = (parts.next()?, parts.next()?, parts.next()?);
    if net != "IN" || parts.next().is_some() {
        return None;
    }
    let address = address.split('/').next()?;
    let ip: IpAddr = address.parse().ok()?;
    match (family, ip) {
        ("IP4", IpAddr::V4(_)) | ("IP6", IpAddr::V6(_)) => Some(ip),
        _ => None,
    }
}

/// Parses an `m=` line: `<media> <port>[/<count>] <proto> <fmt> ...`.
fn media(value: &str) -> Option<Media> {
    let mut parts = value.split_ascii_whitespace();
    let kind = parts.next()?;
    let port: u16 = parts.next()?.split('/').next()?.parse().ok()?;
    let proto = parts.next()?;
    let video = kind == "video" && matches!(proto, "RTP/AVP" | "RTP/AVPF");
    let mut formats = Vec::new();
    for f in parts {
        // Non-RTP sections may list other format tokens; only RTP's are numbers.
        match f.parse::<u8>() {
            Ok(pt) if pt <= 127 => formats.push(pt),
            _ if video => return None,
            _ => {}
        }
    }
    if video && formats.is_empty() {
        return None;
    }
    Some(Media {
        video,
        port,
        formats,
        ..Media::default()
    })
}

/// Splits `<pt> <rest>` of an `rtpmap`/`fmtp` attribute.
fn payload_attribute(value: &str) -> Option<(u8, String)> {
    let (pt, rest) = value.split_once(|c: char| c.is_ascii_whitespace())?;
    let pt: u8 = pt.parse().ok()?;
    (pt <= 127).then(|| (pt, rest.trim().to_string()))
}

/// A frame rate: a decimal (`30`, `29.97`) or a ratio (`30000/1001`), from 0 to 1000.
fn frame_rate(text: &str) -> Option<f64> {
    let text = text.trim();
    let rate = match text.split_once('/') {
        Some((n, d)) => {
            let (n, d): (f64, f64) = (n.trim().parse().ok()?, d.trim().parse().ok()?);
            n / d
        }
        None => text.parse().ok()?,
    };
    (rate.is_finite() && rate > 0.0 && rate <= 1000.0).then_some(rate)
}

/// Parses untrusted SDP text (LF or CRLF line ends, at most [`MAX_SDP_BYTES`]) into what
/// the link needs: the first `m=video` section with an RTP payload type mapped to
/// `raw/90000`, its `fmtp` parameters and its connection address. Other sections and
/// attributes are ignored. Never panics: any fault is an [`SdpError`].
pub fn parse(text: &str) -> Result<SessionDescription, SdpError> {
    if text.len() > MAX_SDP_BYTES {
        return Err(SdpError::TooLong {
            len: text.len() as u64,
            limit: MAX_SDP_BYTES,
        });
    }
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end()))
        .filter(|(_, l)| !l.is_empty());
    match lines.next() {
        Some((_, "v=0")) => {}
        first => {
            return Err(SdpError::Version {
                got: quote(first.map_or("", |(_, l)| l)),
            });
        }
    }
    let mut session_connection = None;
    let mut session_id = 0;
    let mut sections: Vec<Media> = Vec::new();
    for (number, line) in lines {
        let bad = |expected| SdpError::BadLine {
            number,
            text: quote(line),
            expected,
        };
        let Some((kind, value)) = line.split_once('=') else {
            return Err(bad("<type>=<value>"));
        };
        match kind {
            "o" => {
                let id = value.split_ascii_whitespace().nth(1);
                session_id = id.and_then(|id| id.parse().ok()).unwrap_or(0);
            }
            "c" => {
                let ip = connection(value)
                    .ok_or_else(|| bad("c=IN IP4 <address> or c=IN IP6 <address>"))?;
                match sections.last_mut() {
                    Some(m) => m.connection = Some(ip),
                    None => session_connection = Some(ip),
                }
            }
            "m" => {
                let m =
                    media(value).ok_or_else(|| bad("m=video <port> RTP/AVP <payload type> ..."))?;
                sections.push(Media { line: number, ..m });
            }
            "a" => {
                let Some(m) = sections.last_mut() else {
                    continue; // session-level attributes say nothing the link needs
                };
                let (name, rest) = value.split_once(':').unwrap_or((value, ""));
                match name {
                    "rtpmap" => m.rtpmaps.push(
                        payload_attribute(rest)
                            .ok_or_else(|| bad("a=rtpmap:<pt> <encoding>/<clock rate>"))?,
                    ),
                    "fmtp" => m.fmtps.push(
                        payload_attribute(rest).ok_or_else(|| bad("a=fmtp:<pt> <parameters>"))?,
                    ),
                    "framerate" => {
                        m.frame_rate = Some(
                            frame_rate(rest)
                                .ok_or_else(|| bad("a=framerate:<frames per second>"))?,
                        );
                    }
                    _ => {}
                }
            }
            k if k.len() == 1 => {}
            _ => return Err(bad("<one-letter type>=<value>")),
        }
    }
    let mut encodings = Vec::new();
    for m in sections.iter().filter(|m| m.video) {
        for &pt in &m.formats {
            let Some((_, map)) = m.rtpmaps.iter().find(|(p, _)| *p == pt) else {
                continue;
            };
            let mut parts = map.split('/');
            let (encoding, clock) = (parts.next().unwrap_or(""), parts.next());
            if !encoding.eq_ignore_ascii_case("raw")
                || clock.and_then(|c| c.trim().parse::<u32>().ok()) != Some(VIDEO_CLOCK_HZ)
            {
                encodings.push(format!("{pt} {}", quote(map)));
                continue;
            }
            let ip = m
                .connection
                .or(session_connection)
                .ok_or(SdpError::NoConnection)?;
            let fmtp = m
                .fmtps
                .iter()
                .find(|(p, _)| *p == pt)
                .map(|(_, f)| f.as_str())
                .ok_or(SdpError::MissingParameter {
                    payload_type: pt,
                    name: "fmtp",
                })?;
            let (geometry, exact_rate) = raw_parameters(pt, fmtp)?;
            if m.port == 0 {
                return Err(SdpError::BadLine {
                    number: m.line,
                    text: format!("m=video 0 RTP/AVP {pt}"),
                    expected: "a port from 1 to 65535 (port 0 disables the stream)",
                });
            }
            return Ok(SessionDescription {
                destination: SocketAddr::new(ip, m.port),
                payload_type: pt,
                geometry,
                frame_rate: m.frame_rate.or(exact_rate),
                session_id,
            });
        }
    }
    Err(SdpError::NoRawVideo { encodings })
}

/// The geometry (and SMPTE 2110 `exactframerate`) of RFC 4175 `fmtp` parameters,
/// `name=value` pairs separated by `;` (names case-insensitive, values as RFC 4175 spells
/// them).
fn raw_parameters(pt: u8, fmtp: &str) -> Result<(Geometry, Option<f64>), SdpError> {
    let (mut sampling, mut width, mut height, mut depth, mut rate) = (None, None, None, None, None);
    for parameter in fmtp.split(';').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = parameter.split_once('=').unwrap_or((parameter, ""));
        let (name, value) = (name.trim().to_ascii_lowercase(), value.trim());
        let size = |name: &'static str| {
            value.parse::<usize>().map_err(|_| SdpError::Parameter {
                name,
                value: quote(value),
                expected: "a whole number of pixels",
            })
        };
        match name.as_str() {
            "sampling" => {
                sampling = Some(
                    Sampling::from_sdp_name(value)
                        .ok_or_else(|| SdpError::Sampling { got: quote(value) })?,
                );
            }
            "width" => width = Some(size("width")?),
            "height" => height = Some(size("height")?),
            "depth" => {
                if value != "8" {
                    return Err(SdpError::Parameter {
                        name: "depth",
                        value: quote(value),
                        expected: "8 (bits per sample)",
                    });
                }
                depth = Some(8);
            }
            "interlace" => {
                return Err(SdpError::Parameter {
                    name: "interlace",
                    value: quote(value),
                    expected: "progressive video (no interlace parameter)",
                });
            }
            "exactframerate" => {
                rate = Some(frame_rate(value).ok_or_else(|| SdpError::Parameter {
                    name: "exactframerate",
                    value: quote(value),
                    expected: "frames per second, like 30 or 30000/1001",
                })?);
            }
            _ => {}
        }
    }
    let missing = |name| SdpError::MissingParameter {
        payload_type: pt,
        name,
    };
    let sampling = sampling.ok_or_else(|| missing("sampling"))?;
    let width = width.ok_or_else(|| missing("width"))?;
    let height = height.ok_or_else(|| missing("height"))?;
    depth.ok_or_else(|| missing("depth"))?;
    let geometry = Geometry::with_sampling(width, height, sampling).map_err(SdpError::Geometry)?;
    Ok((geometry, rate))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ours(sampling: Sampling) -> SessionDescription {
        SessionDescription {
            destination: "127.0.0.1:5004".parse().unwrap(),
            payload_type: 96,
            geometry: Geometry::with_sampling(352, 288, sampling).unwrap(),
            frame_rate: Some(30.0),
            session_id: 0xdead_beef,
        }
    }

    #[test]
    fn written_text_has_the_rfc_4175_lines_and_parses_back() {
        let sdp = ours(Sampling::Ycbcr422);
        let text = sdp.to_text();
        assert!(text.starts_with("v=0\r\n"), "{text}");
        assert!(text.contains("\r\nm=video 5004 RTP/AVP 96\r\n"), "{text}");
        assert!(text.contains("\r\na=rtpmap:96 raw/90000\r\n"), "{text}");
        assert!(
            text.contains(
                "\r\na=fmtp:96 sampling=YCbCr-4:2:2; width=352; height=288; depth=8; \
                 colorimetry=BT601-5\r\n"
            ),
            "{text}"
        );
        assert!(text.lines().all(|l| l.len() < 100));
        assert_eq!(parse(&text).unwrap(), sdp);
        let v6 = SessionDescription {
            destination: "[::1]:6000".parse().unwrap(),
            frame_rate: None,
            ..ours(Sampling::Ycbcr420)
        };
        assert!(v6.to_text().contains("c=IN IP6 ::1\r\n"));
        assert_eq!(parse(&v6.to_text()).unwrap(), v6);
    }

    #[test]
    fn ffmpegs_own_description_is_read() {
        // Written by ffmpeg 9 (`-f rtp -sdp_file`) for a uyvy422 rawvideo stream: no
        // colorimetry, the frame rate before the rtpmap.
        let text = "v=0\r\no=- 0 0 IN IP4 127.0.0.1\r\ns=No Name\r\nc=IN IP4 127.0.0.1\r\n\
                    t=0 0\r\na=tool:libavformat 63.1.102\r\nm=video 5999 RTP/AVP 96\r\n\
                    b=AS:1474\r\na=framerate:30\r\na=rtpmap:96 raw/90000\r\n\
                    a=fmtp:96 sampling=YCbCr-4:2:2; width=64; height=48; depth=8\r\n";
        let sdp = parse(text).unwrap();
        assert_eq!(sdp.destination, "127.0.0.1:5999".parse().unwrap());
        assert_eq!(sdp.payload_type, 96);
        assert_eq!(
            sdp.geometry,
            Geometry::with_sampling(64, 48, Sampling::Ycbcr422).unwrap()
        );
        assert_eq!(sdp.frame_rate, Some(30.0));
    }

    #[test]
    fn the_rfc_4175_example_and_other_streams_are_refused_by_name() {
        // RFC 4175 §6.3's example (10-bit 4:2:2, 1280x720), made 8-bit, on a second pt.
        let base = "v=0\no=- 1 1 IN IP4 10.0.0.1\ns=x\nt=0 0\nm=audio 4000 RTP/AVP 0\n\
                    m=video 49170 RTP/AVP 111 112\nc=IN IP4 10.0.0.2/127\n\
                    a=rtpmap:111 H264/90000\na=rtpmap:112 raw/90000\n";
        let with = |fmtp: &str| format!("{base}a=fmtp:112 {fmtp}\n");
        let good = with(
            "sampling=YCbCr-4:2:2; width=1280; height=720; depth=8; colorimetry=BT709-2; \
             chroma-position=1",
        );
        let sdp = parse(&good).unwrap();
        assert_eq!(sdp.payload_type, 112);
        assert_eq!(sdp.destination, "10.0.0.2:49170".parse().unwrap());
        assert_eq!(sdp.session_id, 1);
        let refused = |fmtp: &str| parse(&with(fmtp)).unwrap_err().to_string();
        let e = refused("sampling=YCbCr-4:2:2; width=1280; height=720; depth=10");
        assert!(e.contains("depth") && e.contains("10"), "{e}");
        let e = refused("sampling=RGB; width=64; height=48; depth=8");
        assert!(e.contains("\"RGB\"") && e.contains("YCbCr-4:2:2"), "{e}");
        let e = refused("sampling=YCbCr-4:2:0; width=64; height=47; depth=8");
        assert!(e.contains("64x47") && e.contains("4:2:2"), "{e}");
        let e = refused("sampling=YCbCr-4:2:0; width=64; height=48; depth=8; interlace");
        assert!(e.contains("interlace"), "{e}");
        let e = refused("sampling=YCbCr-4:2:0; width=64; depth=8");
        assert!(e.contains("height"), "{e}");
        let e = refused("sampling=YCbCr-4:2:0; width=99999999999999999999; height=4; depth=8");
        assert!(e.contains("width"), "{e}");
        let h264 = base.replace("raw/90000", "VP8/90000");
        let e = parse(&h264).unwrap_err().to_string();
        assert!(e.contains("H264") && e.contains("VP8"), "{e}");
        let e = parse(&base.replace("c=IN IP4 10.0.0.2/127\n", "")).unwrap_err();
        assert!(matches!(e, SdpError::NoConnection), "{e}");
        let e = parse(&good.replace("c=IN IP4 10.0.0.2/127", "c=IN IP4 robot.local"));
        assert!(
            matches!(e, Err(SdpError::BadLine { number: 7, .. })),
            "{e:?}"
        );
        assert!(matches!(parse("v=1\n"), Err(SdpError::Version { .. })));
        assert!(matches!(parse(""), Err(SdpError::Version { .. })));
        assert!(matches!(
            parse(&good.replace("49170", "0")),
            Err(SdpError::BadLine { number: 6, .. })
        ));
        let long = "v=0\n".to_string() + &"a=x\n".repeat(MAX_SDP_BYTES / 4);
        assert!(matches!(parse(&long), Err(SdpError::TooLong { .. })));
    }

    #[test]
    fn read_refuses_missing_huge_and_binary_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.sdp");
        assert!(matches!(read(&path), Err(SdpError::Io { .. })));
        std::fs::write(&path, vec![b'x'; MAX_SDP_BYTES + 10]).unwrap();
        assert!(matches!(read(&path), Err(SdpError::TooLong { .. })));
        std::fs::write(&path, [b'v', b'=', b'0', b'\n', 0xff, 0xfe]).unwrap();
        assert!(matches!(read(&path), Err(SdpError::NotText)));
        std::fs::write(&path, ours(Sampling::Ycbcr420).to_text()).unwrap();
        assert_eq!(read(&path).unwrap(), ours(Sampling::Ycbcr420));
    }

    /// Lines an SDP might hold, some broken, for the property below.
    fn sdp_line() -> impl Strategy<Value = String> {
        prop_oneof![
            Just("m=video 5004 RTP/AVP 96".to_string()),
            Just("a=rtpmap:96 raw/90000".to_string()),
            Just("c=IN IP4 127.0.0.1".to_string()),
            "a=fmtp:96 (sampling|width|height|depth|interlace|exactframerate)=[0-9A-Za-z:/;= -]{0,20}",
            "[vocmat]=[ -~]{0,30}",
            "[a-z:=/ 0-9]{0,20}",
            any::<String>(),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Hostile text: a description or a typed error, never a panic.
        #[test]
        fn hostile_text_never_panics(lines in proptest::collection::vec(sdp_line(), 0..12)) {
            let text = format!("v=0\n{}", lines.join("\n"));
            if let Ok(sdp) = parse(&text) {
                prop_assert!(sdp.payload_type <= 127);
                prop_assert!(sdp.geometry.width() <= crate::teleop::rfc4175::MAX_SIDE);
            }
            let _ = parse(&lines.join("\r\n"));
        }

        /// What the sender writes, the parser reads back.
        #[test]
        fn written_descriptions_parse_back(
            w in 1usize..2048,
            h in 1usize..2048,
            s422 in any::<bool>(),
            pt in 96u8..=127,
            port in 1u16..,
            fps in 1u32..240,
        ) {
            let sampling = if s422 { Sampling::Ycbcr422 } else { Sampling::Ycbcr420 };
            let geometry = Geometry::with_sampling(2 * w, sampling.rows_per_line() * h, sampling)
                .unwrap();
            let sdp = SessionDescription {
                destination: SocketAddr::new([127, 0, 0, 1].into(), port),
                payload_type: pt,
                geometry,
                frame_rate: Some(f64::from(fps) / 1.001),
                session_id: u64::from(port) << 20,
            };
            prop_assert_eq!(parse(&sdp.to_text()).unwrap(), sdp);
        }
    }
}
