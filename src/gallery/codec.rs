//! Binary formats of the stored face crops and templates (little-endian, versioned, validated).
//!
//! Crops file (`crops/<staff id>.crops`), one per person:
//! ```text
//! "WGCROPS\0"  u32 version=1  u32 count
//! count × { u32 x, y, width, height  f32 score  u32 faces_found  u32 w, h  w*h × f32 }
//! ```
//! Templates file (`templates.bin`):
//! ```text
//! "WGTMPLS\0"  u32 version=1  u32 count  u32 dim
//! count × { u8 id_len  id bytes (UTF-8)  dim × f32 }
//! ```
//! Decoding never panics: short, oversized or non-finite content is [`Error::Corrupt`].

use std::path::Path;

use crate::error::{Error, Result};
use crate::plane::Plane;

const CROPS_MAGIC: &[u8; 8] = b"WGCROPS\0";
const TEMPLATES_MAGIC: &[u8; 8] = b"WGTMPLS\0";
const FORMAT_VERSION: u32 = 1;
/// Largest crop accepted when decoding, in samples.
const MAX_CROP_SAMPLES: usize = 1 << 20;
/// Largest template dimension accepted when decoding.
const MAX_TEMPLATE_DIM: usize = 1 << 16;

/// One stored normalised face: where it was found and the normalised crop itself.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredCrop {
    /// Face box left edge in the source image.
    pub x: u32,
    /// Face box top edge in the source image.
    pub y: u32,
    /// Face box width.
    pub width: u32,
    /// Face box height.
    pub height: u32,
    /// Detector score of the box (0 for cropped acquisition).
    pub score: f32,
    /// How many faces the source image held.
    pub faces_found: u32,
    /// The normalised crop the features are computed from.
    pub crop: Plane<f32>,
}

/// One stored template: a staff id (validated by the caller) and its vector.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct StoredTemplate {
    /// Staff id as stored.
    pub staff_id: String,
    /// Projected, normalised template.
    pub vector: Vec<f32>,
}

/// Encodes crops to the crops file format.
pub(super) fn encode_crops(crops: &[StoredCrop]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(CROPS_MAGIC);
    put_u32(&mut out, FORMAT_VERSION);
    put_u32(&mut out, crops.len() as u32);
    for c in crops {
        for v in [c.x, c.y, c.width, c.height] {
            put_u32(&mut out, v);
        }
        out.extend_from_slice(&c.score.to_le_bytes());
        put_u32(&mut out, c.faces_found);
        put_u32(&mut out, c.crop.width() as u32);
        put_u32(&mut out, c.crop.height() as u32);
        for v in c.crop.data() {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

/// Decodes a crops file; `path` is only used in messages.
pub(super) fn decode_crops(bytes: &[u8], path: &Path) -> Result<Vec<StoredCrop>> {
    let mut r = Cursor::new(bytes, path);
    r.magic(CROPS_MAGIC)?;
    r.version()?;
    let count = r.u32()? as usize;
    // Each crop takes at least 40 bytes, so a count larger than that is a damaged header.
    if count > bytes.len() / 40 {
        return Err(r.corrupt(format!("crop count {count} does not fit the file")));
    }
    let mut crops = Vec::with_capacity(count);
    for _ in 0..count {
        let (x, y, width, height) = (r.u32()?, r.u32()?, r.u32()?, r.u32()?);
        let score = r.f32()?;
        let faces_found = r.u32()?;
        let (w, h) = (r.u32()? as usize, r.u32()? as usize);
        if w == 0 || h == 0 || w.saturating_mul(h) > MAX_CROP_SAMPLES {
            return Err(r.corrupt(format!("crop size {w}x{h} is out of range")));
        }
        let data = r.f32s(w * h)?;
        let crop = Plane::from_vec(w, h, data)?;
        crops.push(StoredCrop {
            x,
            y,
            width,
            height,
            score,
            faces_found,
            crop,
        });
    }
    r.end()?;
    Ok(crops)
}

/// Encodes templates (all of dimension `dim`) to the templates file format.
pub(super) fn encode_templates(templates: &[StoredTemplate], dim: usize) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    out.extend_from_slice(TEMPLATES_MAGIC);
    put_u32(&mut out, FORMAT_VERSION);
    put_u32(&mut out, templates.len() as u32);
    put_u32(&mut out, dim as u32);
    for t in templates {
        let id = t.staff_id.as_bytes();
        if id.is_empty() || id.len() > 255 || t.vector.len() != dim {
            return Err(Error::Internal(format!(
                "template {:?} has id length {} and dimension {}, expected 1..=255 and {dim}",
                t.staff_id,
                id.len(),
                t.vector.len()
            )));
        }
        out.push(id.len() as u8);
        out.extend_from_slice(id);
        for v in &t.vector {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(out)
}

/// Decodes a templates file; returns the templates and their dimension.
pub(super) fn decode_templates(bytes: &[u8], path: &Path) -> Result<(Vec<StoredTemplate>, usize)> {
    let mut r = Cursor::new(bytes, path);
    r.magic(TEMPLATES_MAGIC)?;
    r.version()?;
    let count = r.u32()? as usize;
    let dim = r.u32()? as usize;
    if dim > MAX_TEMPLATE_DIM || count > bytes.len() / (2 + 4 * dim) {
        return Err(r.corrupt(format!(
            "{count} templates of dimension {dim} do not fit the file"
        )));
    }
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        let len = r.take(1)?[0] as usize;
        let id = std::str::from_utf8(r.take(len)?)
            .map_err(|_| r.corrupt("staff id is not UTF-8"))?
            .to_string();
        let vector = r.f32s(dim)?;
        out.push(StoredTemplate {
            staff_id: id,
            vector,
        });
    }
    r.end()?;
    Ok((out, dim))
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8], path: &'a Path) -> Self {
        Cursor {
            bytes,
            pos: 0,
            path,
        }
    }

    fn corrupt(&self, reason: impl Into<String>) -> Error {
        Error::Corrupt {
            path: self.path.to_path_buf(),
            reason: reason.into(),
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(self.corrupt(format!(
                "file is truncated: needs {n} more bytes at offset {}, has {}",
                self.pos,
                self.bytes.len().saturating_sub(self.pos)
            )));
        };
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn magic(&mut self, magic: &[u8; 8]) -> Result<()> {
        let got = self
            .take(8)
            .map_err(|_| self.corrupt("file is too short"))?;
        if got != magic {
            return Err(self.corrupt(format!(
                "wrong file type (expected {:?} header)",
                String::from_utf8_lossy(&magic[..7])
            )));
        }
        Ok(())
    }

    fn version(&mut self) -> Result<()> {
        let v = self.u32()?;
        if v != FORMAT_VERSION {
            return Err(self.corrupt(format!(
                "format version {v}, this build reads version {FORMAT_VERSION}"
            )));
        }
        Ok(())
    }

    fn u32(&mut self) -> Result<u32> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn f32(&mut self) -> Result<f32> {
        let v = f32::from_bits(self.u32()?);
        if !v.is_finite() {
            return Err(self.corrupt(format!("non-finite value at offset {}", self.pos - 4)));
        }
        Ok(v)
    }

    fn f32s(&mut self, n: usize) -> Result<Vec<f32>> {
        let b = self.take(
            n.checked_mul(4)
                .ok_or_else(|| self.corrupt("size overflow"))?,
        )?;
        let v: Vec<f32> = b
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(self.corrupt(format!("non-finite value at sample {i}")));
        }
        Ok(v)
    }

    fn end(&self) -> Result<()> {
        if self.pos != self.bytes.len() {
            return Err(self.corrupt(format!(
                "{} unexpected bytes after the end",
                self.bytes.len() - self.pos
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crops() -> Vec<StoredCrop> {
        (0..3)
            .map(|i| StoredCrop {
                x: i,
                y: 2 * i,
                width: 92,
                height: 112,
                score: 1.5,
                faces_found: 1,
                crop: Plane::from_fn(5, 4, |x, y| (x * 10 + y) as f32 * 0.25 - i as f32),
            })
            .collect()
    }

    fn templates() -> Vec<StoredTemplate> {
        ["s1", "s2", "staff.long-id_9"]
            .iter()
            .enumerate()
            .map(|(i, id)| StoredTemplate {
                staff_id: id.to_string(),
                vector: vec![i as f32, -0.5, 0.25],
            })
            .collect()
    }

    #[test]
    fn round_trips() {
        let p = Path::new("x");
        assert_eq!(decode_crops(&encode_crops(&crops()), p).unwrap(), crops());
        let bytes = encode_templates(&templates(), 3).unwrap();
        assert_eq!(decode_templates(&bytes, p).unwrap(), (templates(), 3));
        assert_eq!(decode_crops(&encode_crops(&[]), p).unwrap(), vec![]);
    }

    /// Every truncation and every single-byte change of the header decodes to Ok or Err, never a panic;
    /// every truncation is an error.
    #[test]
    fn damaged_bytes_never_panic() {
        let p = Path::new("x");
        let c = encode_crops(&crops());
        let t = encode_templates(&templates(), 3).unwrap();
        for n in 0..c.len() {
            assert!(decode_crops(&c[..n], p).is_err(), "crops truncated at {n}");
        }
        for n in 0..t.len() {
            assert!(
                decode_templates(&t[..n], p).is_err(),
                "templates truncated at {n}"
            );
        }
        for i in 0..c.len().min(200) {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut d = c.clone();
                d[i] ^= flip;
                let _ = decode_crops(&d, p);
                let mut d = t.clone();
                if i < d.len() {
                    d[i] ^= flip;
                    let _ = decode_templates(&d, p);
                }
            }
        }
        let mut extra = c.clone();
        extra.push(0);
        assert!(decode_crops(&extra, p).is_err());
    }

    #[test]
    fn non_finite_values_are_refused() {
        let mut c = crops();
        c[1].crop.data_mut()[3] = f32::NAN;
        let err = decode_crops(&encode_crops(&c), Path::new("a.crops")).unwrap_err();
        assert!(err.to_string().contains("non-finite"), "{err}");
    }
}
