//! The page's WebSocket protocol: one connection carries the pixels as binary messages and
//! everything else as JSON text messages.
//!
//! **Station → page**
//! * text `{"type": "hello", ...}` once on connect ([`Hello`]): frame size, limits, the
//!   session's person events so far (a page that connects late starts with the history);
//! * per shown frame, text `{"type": "state", ...}` ([`super::StationFrame`]) and then one
//!   binary frame message ([`encode_frame`]) with the same `frame` number;
//! * text `{"type": "event", ...}` when the smoothed person changes ([`PersonEvent`]);
//! * text `{"type": "command", ...}` for every datagram sent to the robot
//!   ([`super::command::CommandDatagram`]).
//!
//! **Page → station**
//! * text `{"type": "input", ...}` ([`super::command::OperatorInput`]);
//! * text `{"type": "painted", "frame": N, "t": MS}`: when the page painted frame `N`
//!   (milliseconds since the Unix epoch), for the station's latency figures.
//!
//! **Binary frame message** (little-endian), [`FRAME_HEADER_LEN`] bytes of header and then
//! the layers, each `width × height` bytes, row-major, in this order:
//!
//! | offset | type | field |
//! | --- | --- | --- |
//! | 0 | u8 | message type: 1 = frame |
//! | 1 | u8 | kind: 0 real, 1 concealed, 2 predicted |
//! | 2 | u16 | width |
//! | 4 | u16 | height |
//! | 6 | u8 | layers present: bit 0 grey frame, bit 1 obstacle edges, bit 2 distance |
//! | 7 | u8 | reserved, 0 |
//! | 8 | u64 | frame number |
//! | 16 | f64 | when the frame's last packet arrived, ms since the Unix epoch (0: unknown) |
//! | 24 | … | grey frame (mono8); obstacle edges (0 or 255); distance to the nearest obstacle edge, `min(255, round(255 · d / d0))` with `d0` the force's influence distance in pixels (255 also where none) |

use serde::{Deserialize, Serialize};

use crate::plane::Plane;
use crate::teleop::FrameKind;

/// Bytes before the first layer of a binary frame message.
pub const FRAME_HEADER_LEN: usize = 24;
/// The message type byte of a frame.
pub const FRAME_MESSAGE: u8 = 1;
/// Layer bit: the grey frame.
pub const LAYER_GREY: u8 = 1;
/// Layer bit: the obstacle edges.
pub const LAYER_EDGES: u8 = 2;
/// Layer bit: the distance field.
pub const LAYER_DISTANCE: u8 = 4;

/// The kind byte of a frame message.
pub fn kind_byte(kind: FrameKind) -> u8 {
    match kind {
        FrameKind::Real => 0,
        FrameKind::Concealed { .. } => 1,
        FrameKind::Predicted => 2,
    }
}

/// The layers of one frame message: the grey frame and, when the frame arrived, the
/// obstacle edges and the quantised distance field (same size as the frame).
#[derive(Clone, Copy, Debug)]
pub struct FrameLayers<'a> {
    /// Frame number (as in the state message).
    pub frame: u64,
    /// How it was made.
    pub kind: FrameKind,
    /// When its last packet arrived, ms since the Unix epoch; 0 when unknown.
    pub arrived_unix_ms: f64,
    /// The picture shown.
    pub grey: &'a Plane<u8>,
    /// Obstacle edges (0/255), or `None`.
    pub edges: Option<&'a Plane<u8>>,
    /// Quantised distances (see the module), or `None`.
    pub distance: Option<&'a Plane<u8>>,
}

/// Writes one binary frame message into `out` (cleared first, its capacity reused). A frame
/// wider or taller than 65 535 pixels, or a layer of another size, is refused.
pub fn encode_frame(layers: &FrameLayers<'_>, out: &mut Vec<u8>) -> crate::Result<()> {
    let (w, h) = layers.grey.dims();
    let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
        return Err(crate::Error::Parameter {
            name: "frame size",
            value: format!("{w}x{h}"),
            expected: "at most 65535 pixels a side",
        });
    };
    let mut present = LAYER_GREY;
    for (layer, bit) in [
        (layers.edges, LAYER_EDGES),
        (layers.distance, LAYER_DISTANCE),
    ] {
        if let Some(p) = layer {
            if p.dims() != (w, h) {
                return Err(crate::Error::Parameter {
                    name: "frame layer",
                    value: format!("{}x{}", p.width(), p.height()),
                    expected: "the frame's size",
                });
            }
            present |= bit;
        }
    }
    out.clear();
    out.push(FRAME_MESSAGE);
    out.push(kind_byte(layers.kind));
    out.extend_from_slice(&w16.to_le_bytes());
    out.extend_from_slice(&h16.to_le_bytes());
    out.push(present);
    out.push(0);
    out.extend_from_slice(&layers.frame.to_le_bytes());
    out.extend_from_slice(&layers.arrived_unix_ms.to_le_bytes());
    out.extend_from_slice(layers.grey.data());
    for p in [layers.edges, layers.distance].into_iter().flatten() {
        out.extend_from_slice(p.data());
    }
    Ok(())
}

/// A decoded binary frame message (for tests and tools; the page decodes it in JS).
#[derive(Clone, Debug, PartialEq)]
pub struct DecodedFrame {
    /// Frame number.
    pub frame: u64,
    /// The kind byte (0 real, 1 concealed, 2 predicted).
    pub kind: u8,
    /// When its last packet arrived, ms since the Unix epoch.
    pub arrived_unix_ms: f64,
    /// The grey frame.
    pub grey: Plane<u8>,
    /// The obstacle edges, when present.
    pub edges: Option<Plane<u8>>,
    /// The distance layer, when present.
    pub distance: Option<Plane<u8>>,
}

/// Reads a binary frame message; `None` when it is not one (wrong type, short, sizes that
/// disagree with its length).
pub fn decode_frame(bytes: &[u8]) -> Option<DecodedFrame> {
    let header = bytes.get(..FRAME_HEADER_LEN)?;
    if header[0] != FRAME_MESSAGE {
        return None;
    }
    let w = usize::from(u16::from_le_bytes([header[2], header[3]]));
    let h = usize::from(u16::from_le_bytes([header[4], header[5]]));
    let present = header[6];
    let frame = u64::from_le_bytes(header[8..16].try_into().ok()?);
    let arrived_unix_ms = f64::from_le_bytes(header[16..24].try_into().ok()?);
    let n = w * h;
    let count =
        1 + usize::from(present & LAYER_EDGES != 0) + usize::from(present & LAYER_DISTANCE != 0);
    if present & LAYER_GREY == 0 || bytes.len() != FRAME_HEADER_LEN + count * n {
        return None;
    }
    let mut layers = bytes[FRAME_HEADER_LEN..].chunks_exact(n.max(1));
    let mut plane =
        || Plane::from_vec(w, h, layers.next().map_or_else(Vec::new, <[u8]>::to_vec)).ok();
    let grey = plane()?;
    let edges = if present & LAYER_EDGES != 0 {
        Some(plane()?)
    } else {
        None
    };
    let distance = if present & LAYER_DISTANCE != 0 {
        Some(plane()?)
    } else {
        None
    };
    Some(DecodedFrame {
        frame,
        kind: header[1],
        arrived_unix_ms,
        grey,
        edges,
        distance,
    })
}

/// A change of who stands in front, by the smoothed answer (what the audit log records).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PersonEvent {
    /// Frame number where it changed.
    pub frame: u64,
    /// Stream time, seconds.
    pub time: f64,
    /// `identified` (someone is named) or `nobody` (the named person is gone or was never
    /// there).
    pub what: String,
    /// The staff id, when identified.
    pub staff_id: Option<String>,
    /// The name, when identified.
    pub name: Option<String>,
    /// The mean score of the votes, when identified.
    pub score: Option<f32>,
}

/// `json` with `"type": kind` as its first field: how the station tags the JSON of a
/// [`PersonEvent`] or a [`super::command::CommandDatagram`] for the page, without parsing it
/// again. `{}` becomes `{"type":kind}`; anything that is not an object (it does not start
/// with `{`) has no field to add and is returned as it is. `kind` is written as a JSON string
/// (escaped).
pub fn tagged(kind: &str, json: &str) -> String {
    let Some(fields) = json.strip_prefix('{') else {
        return json.to_string();
    };
    let kind = serde_json::Value::from(kind);
    match fields.trim_start().strip_prefix('}') {
        Some(after) => format!("{{\"type\":{kind}}}{after}"),
        None => format!("{{\"type\":{kind},{fields}"),
    }
}

/// The first message on a connection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// Pins the field names.
    pub schema_version: u32,
    /// `live` for a station, `replay` for `wavegate replay`.
    pub mode: String,
    /// Frame size, when known (0 before the first frame).
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Largest forward speed the station forwards, m/s.
    pub max_linear: f32,
    /// Largest turn rate the station forwards, rad/s.
    pub max_angular: f32,
    /// Whether shared control scales the motion toward obstacles.
    pub assist: bool,
    /// Whether commands go anywhere (`--cmd-to` given, not a replay).
    pub commands: bool,
    /// Whether a gallery identifies people.
    pub gallery: bool,
    /// The force's influence distance `d0`, in the distances' units.
    pub d0: f32,
    /// Units of distances: `px` or `m`.
    pub units: String,
    /// The person events so far.
    pub events: Vec<PersonEvent>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_message_reads_back_as_written() {
        let grey = Plane::from_fn(5, 3, |x, y| (x + 10 * y) as u8);
        let edges = Plane::from_fn(5, 3, |x, _| if x == 2 { 255 } else { 0 });
        let layers = FrameLayers {
            frame: 77,
            kind: FrameKind::Concealed { lines: 2 },
            arrived_unix_ms: 1.5e12,
            grey: &grey,
            edges: Some(&edges),
            distance: None,
        };
        let mut out = Vec::new();
        encode_frame(&layers, &mut out).expect("small frame");
        assert_eq!(out.len(), FRAME_HEADER_LEN + 2 * 15);
        let back = decode_frame(&out).expect("a frame message");
        assert_eq!(back.frame, 77);
        assert_eq!(back.kind, 1);
        assert_eq!(back.arrived_unix_ms, 1.5e12);
        assert_eq!(back.grey, grey);
        assert_eq!(back.edges, Some(edges));
        assert_eq!(back.distance, None);
        assert!(decode_frame(&out[..out.len() - 1]).is_none());
    }

    #[test]
    fn a_layer_of_another_size_is_refused() {
        let grey = Plane::from_fn(5, 3, |_, _| 0);
        let edges = Plane::from_fn(4, 3, |_, _| 0);
        let layers = FrameLayers {
            frame: 0,
            kind: FrameKind::Real,
            arrived_unix_ms: 0.0,
            grey: &grey,
            edges: Some(&edges),
            distance: None,
        };
        assert!(encode_frame(&layers, &mut Vec::new()).is_err());
    }

    #[test]
    fn tagging_puts_the_type_first_and_keeps_the_rest() {
        assert_eq!(
            tagged("command", r#"{"seq":1,"stop":true}"#),
            r#"{"type":"command","seq":1,"stop":true}"#
        );
        let event = PersonEvent {
            frame: 3,
            time: 0.1,
            what: "nobody".into(),
            staff_id: None,
            name: None,
            score: None,
        };
        let json = serde_json::to_string(&event).expect("an event serialises");
        assert_eq!(
            tagged("event", &json),
            format!("{{\"type\":\"event\",{}", &json[1..])
        );
    }

    #[test]
    fn tagging_an_empty_object_or_not_an_object_never_panics() {
        assert_eq!(tagged("event", "{}"), r#"{"type":"event"}"#);
        assert_eq!(tagged("event", "{ }"), r#"{"type":"event"}"#);
        for json in ["", "[1,2]", "\"é\"", "é{", " {\"a\":1}", "null"] {
            assert_eq!(tagged("event", json), json);
        }
        assert_eq!(tagged("a\"b", "{}"), r#"{"type":"a\"b"}"#);
    }
}
