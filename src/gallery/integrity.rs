//! The gallery's keyed integrity tag: HMAC-SHA256 over every stored file's path, length and SHA-256.
//!
//! The tag binds the whole content of one gallery version: adding, removing, renaming or
//! changing any file (manifest, model, templates, thresholds, crops) changes it. The key
//! comes from the `WAVEGATE_KEY` environment variable or a key file; it is never stored.
//! A short key id (an HMAC of a fixed label) is stored next to the tag so that "signed with
//! another key" can be told apart from "the content changed" without revealing the key.

use std::collections::BTreeMap;
use std::path::Path;

use hmac::{Hmac, Mac};
use sha2::{Digest, Sha256};

use crate::error::{Error, KeyError, Result};

type HmacSha256 = Hmac<Sha256>;

/// The environment variable holding the gallery key.
pub const KEY_ENV: &str = "WAVEGATE_KEY";

/// The shortest accepted key, in bytes: 32 bytes (256 bits) of random key material, so that
/// testing guesses offline against the stored key id is hopeless.
pub const MIN_KEY_BYTES: usize = 32;

/// Random bytes in a key made by [`Key::generate`] (written as twice as many hex digits).
pub const GENERATED_KEY_BYTES: usize = 32;

/// Domain separation prefix of the tagged message (bump the suffix if the layout changes).
const TAG_DOMAIN: &[u8] = b"wavegate-gallery-tag\0v1\0";
/// Label whose HMAC identifies a key.
const KEY_ID_LABEL: &[u8] = b"wavegate-gallery-key-id\0v1";

/// A secret gallery key (the bytes of `WAVEGATE_KEY` or of the key file, trailing newline removed).
#[derive(Clone)]
pub struct Key(Vec<u8>);

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Key(id {})", self.key_id())
    }
}

impl Key {
    /// Wraps key bytes; fails when shorter than [`MIN_KEY_BYTES`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        if bytes.len() < MIN_KEY_BYTES {
            return Err(Error::Parameter {
                name: "key",
                value: format!("{} bytes", bytes.len()),
                expected: "at least 32 bytes of random key material",
            });
        }
        Ok(Key(bytes.to_vec()))
    }

    /// A new random key from the operating system's generator: [`GENERATED_KEY_BYTES`]
    /// random bytes as lower-case hex (the text a key file holds).
    pub fn generate() -> Result<String> {
        let mut raw = [0u8; GENERATED_KEY_BYTES];
        getrandom::fill(&mut raw).map_err(|e| {
            Error::Internal(format!(
                "the operating system's random generator failed: {e}"
            ))
        })?;
        Ok(hex::encode(raw))
    }

    /// Reads a key file; one trailing `\n` or `\r\n` is removed. On Unix a file that the
    /// group or others may read or write is refused ([`KeyError::Exposed`]).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
            let mode = meta.permissions().mode() & 0o777;
            if mode & 0o077 != 0 {
                return Err(Error::Key(KeyError::Exposed {
                    path: path.to_path_buf(),
                    mode,
                }));
            }
        }
        let mut bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        if bytes.ends_with(b"\n") {
            bytes.pop();
            if bytes.ends_with(b"\r") {
                bytes.pop();
            }
        }
        Key::from_bytes(&bytes).map_err(|_| {
            Error::Key(KeyError::Short {
                from: format!("{}: key file", path.display()),
                bytes: bytes.len(),
                min: MIN_KEY_BYTES,
            })
        })
    }

    /// The key from `WAVEGATE_KEY`, `None` when the variable is unset or empty.
    pub fn from_env() -> Result<Option<Self>> {
        match std::env::var_os(KEY_ENV) {
            None => Ok(None),
            Some(v) if v.is_empty() => Ok(None),
            Some(v) => {
                let bytes = v.as_encoded_bytes();
                Key::from_bytes(bytes).map(Some).map_err(|_| {
                    Error::Key(KeyError::Short {
                        from: KEY_ENV.to_string(),
                        bytes: bytes.len(),
                        min: MIN_KEY_BYTES,
                    })
                })
            }
        }
    }

    /// The key file if one is given, else `WAVEGATE_KEY`; an error saying what to set if neither.
    pub fn resolve(key_file: Option<&Path>) -> Result<Self> {
        if let Some(path) = key_file {
            return Key::from_file(path);
        }
        Key::from_env()?.ok_or(Error::Key(KeyError::Missing { env: KEY_ENV }))
    }

    /// A public 16-hex-digit id of this key (HMAC of a fixed label), stored beside the tag.
    pub fn key_id(&self) -> String {
        let mut mac = self.mac();
        mac.update(KEY_ID_LABEL);
        hex::encode(&mac.finalize().into_bytes()[..8])
    }

    fn mac(&self) -> HmacSha256 {
        // HMAC accepts keys of any length, so new_from_slice cannot fail.
        HmacSha256::new_from_slice(&self.0).expect("HMAC takes keys of any length")
    }
}

/// The SHA-256 of some bytes as lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// The tag file's content: algorithm, key id and tag.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TagRecord {
    /// Always `"HMAC-SHA256"`.
    pub algorithm: String,
    /// [`Key::key_id`] of the key that signed.
    pub key_id: String,
    /// Hex HMAC-SHA256 over the files (see [`compute_tag`]).
    pub tag: String,
}

/// The algorithm name stored in [`TagRecord::algorithm`].
pub(super) const ALGORITHM: &str = "HMAC-SHA256";

/// Length and SHA-256 of one stored file: what the tag binds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FileDigest {
    /// Length in bytes.
    pub len: u64,
    /// SHA-256 of the content.
    pub sha256: [u8; 32],
}

impl FileDigest {
    /// The digest of some bytes.
    pub fn of(bytes: &[u8]) -> Self {
        FileDigest {
            len: bytes.len() as u64,
            sha256: Sha256::digest(bytes).into(),
        }
    }

    /// The SHA-256 as lower-case hex.
    pub fn hex(&self) -> String {
        hex::encode(self.sha256)
    }
}

/// The digest of every file (each file is hashed once, for the tag and the manifest check).
pub(super) fn digests(files: &BTreeMap<String, Vec<u8>>) -> BTreeMap<String, FileDigest> {
    files
        .iter()
        .map(|(p, c)| (p.clone(), FileDigest::of(c)))
        .collect()
}

/// The raw tag over files given by their digests (relative path → digest): HMAC-SHA256 of a
/// domain prefix followed, for each file in path order, by the path, a NUL, the length as
/// u64 little-endian and the SHA-256 of the content.
pub(super) fn compute_tag(key: &Key, files: &BTreeMap<String, FileDigest>) -> [u8; 32] {
    mac_over(key, files).finalize().into_bytes().into()
}

fn mac_over(key: &Key, files: &BTreeMap<String, FileDigest>) -> HmacSha256 {
    let mut mac = key.mac();
    mac.update(TAG_DOMAIN);
    for (path, d) in files {
        mac.update(path.as_bytes());
        mac.update(&[0]);
        mac.update(&d.len.to_le_bytes());
        mac.update(&d.sha256);
    }
    mac
}

/// Signs the files with these digests: the record to store beside them.
pub(super) fn sign(key: &Key, files: &BTreeMap<String, FileDigest>) -> TagRecord {
    TagRecord {
        algorithm: ALGORITHM.to_string(),
        key_id: key.key_id(),
        tag: hex::encode(compute_tag(key, files)),
    }
}

/// Why a tag check failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) enum TagMismatch {
    /// The record was made with another key (its key id differs from ours).
    OtherKey {
        /// Key id stored with the tag.
        stored: String,
        /// Key id of the key we hold.
        ours: String,
    },
    /// Same key, but the content is not what was signed.
    ContentChanged,
    /// The record itself is malformed (bad algorithm or hex).
    Malformed(String),
}

impl std::fmt::Display for TagMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TagMismatch::OtherKey { stored, ours } => write!(
                f,
                "integrity tag does not match: the gallery was signed with another key \
                 (key id {stored}, yours is {ours})"
            ),
            TagMismatch::ContentChanged => write!(
                f,
                "integrity tag does not match: the gallery content was changed after it was signed"
            ),
            TagMismatch::Malformed(why) => {
                write!(
                    f,
                    "integrity tag does not match: tag record is malformed ({why})"
                )
            }
        }
    }
}

/// Checks `record` against `files` in constant time; `Err` says why it does not match.
pub(super) fn check(
    key: &Key,
    files: &BTreeMap<String, FileDigest>,
    record: &TagRecord,
) -> std::result::Result<(), TagMismatch> {
    if record.algorithm != ALGORITHM {
        return Err(TagMismatch::Malformed(format!(
            "algorithm {:?}, expected {ALGORITHM:?}",
            record.algorithm
        )));
    }
    let tag = hex::decode(&record.tag)
        .map_err(|e| TagMismatch::Malformed(format!("tag is not hex: {e}")))?;
    if mac_over(key, files).verify_slice(&tag).is_ok() {
        return Ok(());
    }
    let ours = key.key_id();
    if record.key_id != ours {
        Err(TagMismatch::OtherKey {
            stored: record.key_id.clone(),
            ours,
        })
    } else {
        Err(TagMismatch::ContentChanged)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files() -> BTreeMap<String, Vec<u8>> {
        let mut f = BTreeMap::new();
        f.insert("manifest.json".to_string(), b"{\"a\": 1}".to_vec());
        f.insert("crops/s1.crops".to_string(), vec![1, 2, 3, 4]);
        f
    }

    /// The tag equals an HMAC built by hand from the documented message layout.
    #[test]
    fn tag_matches_documented_layout() {
        let key = Key::from_bytes(b"unit-test-key-0123456789abcdefghijk").unwrap();
        let mut msg = TAG_DOMAIN.to_vec();
        for (p, c) in [
            ("crops/s1.crops", &[1u8, 2, 3, 4][..]),
            ("manifest.json", b"{\"a\": 1}"),
        ] {
            msg.extend_from_slice(p.as_bytes());
            msg.push(0);
            msg.extend_from_slice(&(c.len() as u64).to_le_bytes());
            msg.extend_from_slice(&Sha256::digest(c));
        }
        let mut mac = HmacSha256::new_from_slice(b"unit-test-key-0123456789abcdefghijk").unwrap();
        mac.update(&msg);
        let want: [u8; 32] = mac.finalize().into_bytes().into();
        assert_eq!(compute_tag(&key, &digests(&files())), want);
    }

    /// RFC 4231 test case 2 checks that the HMAC itself is the standard one.
    #[test]
    fn hmac_is_rfc4231() {
        let mut mac = HmacSha256::new_from_slice(b"Jefe").unwrap();
        mac.update(b"what do ya want for nothing?");
        assert_eq!(
            hex::encode(mac.finalize().into_bytes()),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"
        );
    }

    #[test]
    fn any_change_is_detected() {
        let key = Key::from_bytes(b"unit-test-key-0123456789abcdefghijk").unwrap();
        let rec = sign(&key, &digests(&files()));
        let check =
            |k: &Key, f: &BTreeMap<String, Vec<u8>>, r: &TagRecord| check(k, &digests(f), r);
        assert_eq!(check(&key, &files(), &rec), Ok(()));

        let mut f = files();
        f.get_mut("crops/s1.crops").unwrap()[2] ^= 1;
        assert_eq!(check(&key, &f, &rec), Err(TagMismatch::ContentChanged));

        let mut f = files();
        f.insert("crops/s2.crops".into(), vec![]);
        assert_eq!(check(&key, &f, &rec), Err(TagMismatch::ContentChanged));

        let mut f = files();
        let c = f.remove("crops/s1.crops").unwrap();
        f.insert("crops/s9.crops".into(), c);
        assert_eq!(check(&key, &f, &rec), Err(TagMismatch::ContentChanged));

        let other = Key::from_bytes(b"another-unit-test-key-0123456789abc").unwrap();
        assert!(matches!(
            check(&other, &files(), &rec),
            Err(TagMismatch::OtherKey { .. })
        ));
        let mut bad = rec.clone();
        bad.tag.replace_range(0..2, "zz");
        assert!(matches!(
            check(&key, &files(), &bad),
            Err(TagMismatch::Malformed(_))
        ));
    }

    #[test]
    fn short_keys_are_refused() {
        assert!(Key::from_bytes(b"short").is_err());
        // The old minimum (8) and the old demo key (19 bytes) are refused now.
        assert!(Key::from_bytes(b"longenough").is_err());
        assert!(Key::from_bytes(b"demo-key-not-secret").is_err());
        assert!(Key::from_bytes(&[b'k'; 31]).is_err());
        assert!(Key::from_bytes(&[b'k'; 32]).is_ok());
    }

    #[test]
    fn key_file_trailing_newline_is_trimmed() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k");
        std::fs::write(&p, b"unit-test-key-0123456789abcdefghijk\r\n").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        }
        let a = Key::from_file(&p).unwrap();
        let b = Key::from_bytes(b"unit-test-key-0123456789abcdefghijk").unwrap();
        assert_eq!(a.key_id(), b.key_id());
    }

    #[cfg(unix)]
    #[test]
    fn key_files_others_can_read_are_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k");
        std::fs::write(&p, Key::generate().unwrap()).unwrap();
        for mode in [0o644, 0o640, 0o604, 0o660, 0o602] {
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
            let e = Key::from_file(&p).unwrap_err();
            assert!(
                matches!(e, Error::Key(KeyError::Exposed { .. })),
                "{mode:o}: {e}"
            );
        }
        for mode in [0o600, 0o400] {
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
            assert!(Key::from_file(&p).is_ok(), "{mode:o}");
        }
    }

    #[test]
    fn generated_keys_are_long_random_and_distinct() {
        let a = Key::generate().unwrap();
        let b = Key::generate().unwrap();
        assert_eq!(a.len(), 2 * GENERATED_KEY_BYTES);
        assert!(a.bytes().all(|c| c.is_ascii_hexdigit()));
        assert_ne!(a, b);
        assert!(Key::from_bytes(a.as_bytes()).is_ok());
    }
}
