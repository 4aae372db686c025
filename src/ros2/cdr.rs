//! CDR, the encoding of every ROS 2 message on DDS: a 4-byte encapsulation header (the
//! representation: `00 01` little-endian CDR, `00 00` big-endian; two option bytes), then
//! the fields in order, each aligned to its own size from the end of the header.
//!
//! The field encoding is `cdr-encoding`'s, the crate RustDDS itself serialises with, so
//! what is decoded and fuzzed here is what a subscription decodes.

use byteorder::{BigEndian, LittleEndian};
use serde::{Deserialize, Serialize};

/// Bytes of the encapsulation header before the fields.
pub const HEADER_BYTES: usize = 4;

/// Why a payload is not a message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// Shorter than the encapsulation header.
    #[error("a {0}-byte payload: expected at least the 4-byte CDR header")]
    Short(usize),
    /// A representation other than plain CDR (XCDR2, parameter lists...).
    #[error("representation {0:#06x}: expected plain CDR (0x0000 or 0x0001)")]
    Representation(u16),
    /// The fields do not decode (cut short, a bad length or string).
    #[error("malformed CDR: {0}")]
    Malformed(String),
}

/// The message as a little-endian CDR payload, header included (what `rclcpp` sends on
/// x86 and ARM).
pub fn encode<T: Serialize>(message: &T) -> Result<Vec<u8>, CdrError> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(message)
        .map_err(|e| CdrError::Malformed(e.to_string()))?;
    let mut payload = Vec::with_capacity(HEADER_BYTES + body.len());
    payload.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    payload.extend_from_slice(&body);
    Ok(payload)
}

/// A message from a CDR payload, header included, either byte order. Bytes after the
/// message (alignment padding) are allowed, as DDS allows them.
pub fn decode<T: for<'de> Deserialize<'de>>(payload: &[u8]) -> Result<T, CdrError> {
    if payload.len() < HEADER_BYTES {
        return Err(CdrError::Short(payload.len()));
    }
    let representation = u16::from_be_bytes([payload[0], payload[1]]);
    let body = &payload[HEADER_BYTES..];
    let decoded = match representation {
        0x0001 => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        0x0000 => cdr_encoding::from_bytes::<T, BigEndian>(body),
        other => return Err(CdrError::Representation(other)),
    };
    decoded
        .map(|(message, _)| message)
        .map_err(|e| CdrError::Malformed(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msg::{Header, Image, LaserScan, Time, Twist, Vector3};

    /// Hand-encoded from the CDR rules: Time (int32, uint32), then the string's uint32
    /// length counting its NUL, its bytes and the NUL.
    #[test]
    fn a_header_is_encoded_as_cdr_spells_it() {
        let header = Header {
            stamp: Time {
                sec: 7,
                nanosec: 500,
            },
            frame_id: "base_link".into(),
        };
        let mut expected = vec![0, 1, 0, 0];
        expected.extend_from_slice(&7i32.to_le_bytes());
        expected.extend_from_slice(&500u32.to_le_bytes());
        expected.extend_from_slice(&10u32.to_le_bytes());
        expected.extend_from_slice(b"base_link\0");
        assert_eq!(encode(&header).unwrap(), expected);
        assert_eq!(decode::<Header>(&expected).unwrap(), header);
    }

    /// Twist is six float64; the first is aligned to 8 from the end of the 4-byte header,
    /// so no padding follows it.
    #[test]
    fn a_twist_is_six_doubles() {
        let twist = Twist {
            linear: Vector3 {
                x: 0.5,
                y: 0.0,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: -1.25,
            },
        };
        let bytes = encode(&twist).unwrap();
        assert_eq!(bytes.len(), 4 + 48);
        assert_eq!(&bytes[4..12], &0.5f64.to_le_bytes());
        assert_eq!(&bytes[44..52], &(-1.25f64).to_le_bytes());
        assert_eq!(decode::<Twist>(&bytes).unwrap(), twist);
    }

    /// After the header's string (4 + 4 + 4 + 2 bytes: "a" and its NUL) the uint32 height
    /// is aligned to 4: two bytes of padding.
    #[test]
    fn an_image_pads_after_the_frame_id() {
        let image = Image {
            header: Header {
                stamp: Time::default(),
                frame_id: "a".into(),
            },
            height: 2,
            width: 3,
            encoding: "mono8".into(),
            is_bigendian: 0,
            step: 3,
            data: vec![1, 2, 3, 4, 5, 6],
        };
        let bytes = encode(&image).unwrap();
        assert_eq!(&bytes[4 + 14..4 + 16], &[0, 0], "padding before height");
        assert_eq!(&bytes[4 + 16..4 + 20], &2u32.to_le_bytes());
        assert_eq!(&bytes[bytes.len() - 6..], &[1, 2, 3, 4, 5, 6]);
        assert_eq!(decode::<Image>(&bytes).unwrap(), image);
    }

    #[test]
    fn big_endian_payloads_decode_too() {
        let mut bytes = vec![0, 0, 0, 0];
        bytes.extend_from_slice(&(-3i32).to_be_bytes());
        bytes.extend_from_slice(&9u32.to_be_bytes());
        bytes.extend_from_slice(&1u32.to_be_bytes());
        bytes.push(0);
        let header: Header = decode(&bytes).unwrap();
        assert_eq!(header.stamp.sec, -3);
        assert_eq!(header.stamp.nanosec, 9);
        assert_eq!(header.frame_id, "");
    }

    #[test]
    fn short_cut_and_foreign_payloads_are_errors() {
        assert_eq!(decode::<Header>(&[0, 1]), Err(CdrError::Short(2)));
        assert!(matches!(
            decode::<Header>(&[0, 0x0a, 0, 0, 1, 2, 3, 4]),
            Err(CdrError::Representation(0x000a))
        ));
        let scan = encode(&LaserScan {
            ranges: vec![1.0; 10],
            ..LaserScan::default()
        })
        .unwrap();
        for cut in 4..scan.len() {
            assert!(
                decode::<LaserScan>(&scan[..cut]).is_err(),
                "a scan cut at {cut} bytes decoded"
            );
        }
        // A sequence length far past the payload: an error, no huge allocation.
        let mut hostile = encode(&Image::default()).unwrap();
        let n = hostile.len();
        hostile[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode::<Image>(&hostile).is_err());
    }
}
