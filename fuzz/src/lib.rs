//! Shared helpers of the wavegate fuzz targets: the gallery archive that the `gallery_load`
//! target unpacks into a gallery directory, and its writer (for the seed corpus).
//!
//! Archive layout (all integers little-endian):
//! - byte 0: flags. Bit 0: sign the unpacked version with [`FUZZ_KEY`] (so that the loader
//!   gets past the integrity tag and parses the files); bit 1: write `CURRENT` from the
//!   archive's entry instead of `v1`.
//! - then entries until the input ends: one byte selecting the file (see [`file_name`]),
//!   a `u32` length (clamped to what is left), and that many bytes of content.

use std::collections::BTreeMap;

/// The key the fuzz targets sign and open galleries with (32 bytes, as issue 10 asks).
pub const FUZZ_KEY: &[u8] = b"wavegate-fuzz-key-0123456789abcd";

/// Flag bit 0: sign the files with [`FUZZ_KEY`].
pub const SIGN: u8 = 1;
/// Flag bit 1: take `CURRENT` from the archive.
pub const OWN_CURRENT: u8 = 2;

/// The file an entry selector names, relative to the version directory (`CURRENT` is the
/// gallery root's pointer).
pub fn file_name(selector: u8) -> String {
    match selector % 8 {
        0 => "manifest.json".into(),
        1 => "thresholds.json".into(),
        2 => "model.bin".into(),
        3 => "templates.bin".into(),
        4 => "TAG".into(),
        5 => "CURRENT".into(),
        // Crops of staff s0..s31, and an odd name now and then.
        6 => format!("crops/s{}.crops", selector / 8),
        _ => format!("crops/{}", selector / 8),
    }
}

/// An unpacked archive: flags and files by name (the last entry for a name wins).
#[derive(Debug, Default)]
pub struct Unpacked {
    /// The flag byte.
    pub flags: u8,
    /// Contents by [`file_name`].
    pub files: BTreeMap<String, Vec<u8>>,
}

/// Splits fuzzer bytes into files; never fails (short input gives fewer files).
pub fn unpack(data: &[u8]) -> Unpacked {
    let mut out = Unpacked::default();
    let Some((&flags, mut rest)) = data.split_first() else {
        return out;
    };
    out.flags = flags;
    while let Some((&selector, tail)) = rest.split_first() {
        let (len, tail) = match tail.split_first_chunk::<4>() {
            Some((l, t)) => (u32::from_le_bytes(*l) as usize, t),
            None => (tail.len(), &[][..]),
        };
        let len = len.min(tail.len());
        out.files.insert(file_name(selector), tail[..len].to_vec());
        rest = &tail[len..];
    }
    out
}

/// Packs files (named as [`file_name`] names them) into an archive (`scripts/fuzz_seeds.py` writes the same layout).
pub fn pack(flags: u8, files: &[(u8, &[u8])]) -> Vec<u8> {
    let mut v = vec![flags];
    for (selector, bytes) in files {
        v.push(*selector);
        v.extend((bytes.len() as u32).to_le_bytes());
        v.extend_from_slice(bytes);
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_then_unpack() {
        let a = pack(SIGN, &[(0, b"{}"), (6 + 8 * 3, b"xyz")]);
        let u = unpack(&a);
        assert_eq!(u.flags, SIGN);
        assert_eq!(u.files["manifest.json"], b"{}");
        assert_eq!(u.files["crops/s3.crops"], b"xyz");
    }
}
