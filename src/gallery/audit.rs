//! The append-only audit log: one JSON line per checkpoint decision, fsynced before returning.
//!
//! The log lives outside the versioned, tagged gallery content (it is appended by every
//! `verify` and `identify`, including concurrent ones, and never rewritten), so the integrity
//! tag does not cover it. Each line is written with a single `write` on a file opened in
//! append mode, so concurrent writers never interleave within a line.

use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The default audit log file name inside a gallery directory.
pub const AUDIT_FILE: &str = "audit.log";

/// One audit line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AuditRecord {
    /// When the decision was made, RFC 3339 UTC.
    pub time: String,
    /// `"verify"` or `"identify"`.
    pub command: String,
    /// The claimed staff id (verify), `null` for identify.
    pub claim: Option<String>,
    /// `"accepted"`, `"rejected"`, `"identified"` or `"unknown"`.
    pub decision: String,
    /// The best score, `null` when none was computed (no face, claim not enrolled).
    pub score: Option<f32>,
    /// The threshold the score was compared with.
    pub threshold: f32,
    /// For identify: the staff id of the best candidate above the threshold.
    pub identified: Option<String>,
    /// Why, in words, for rejections and unknowns.
    pub reason: Option<String>,
    /// SHA-256 of the probe image file's bytes, lower-case hex.
    pub image_sha256: String,
    /// The probe image path as given.
    pub image: String,
    /// The gallery version the decision was made against.
    pub gallery_version: u64,
}

/// Appends `record` as one JSON line to `path` (created if needed), then flushes and fsyncs.
pub(super) fn append(path: &Path, record: &AuditRecord) -> Result<()> {
    let mut line = serde_json::to_vec(record)
        .map_err(|e| Error::Internal(format!("cannot serialise audit record: {e}")))?;
    line.push(b'\n');
    let mut file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    file.write_all(&line).map_err(|e| Error::io(path, e))?;
    file.flush().map_err(|e| Error::io(path, e))?;
    file.sync_all().map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(i: u64) -> AuditRecord {
        AuditRecord {
            time: "2026-12-13T23:52:37Z".into(),
            command: "verify".into(),
            claim: Some("s7".into()),
            decision: "accepted".into(),
            score: Some(0.5),
            threshold: 0.25,
            identified: None,
            reason: None,
            image_sha256: "00".repeat(32),
            image: format!("probe{i}.pgm"),
            gallery_version: i,
        }
    }

    #[test]
    fn appends_parseable_lines_from_many_threads() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(AUDIT_FILE);
        std::thread::scope(|s| {
            for t in 0..4u64 {
                let path = &path;
                s.spawn(move || {
                    for i in 0..25 {
                        append(path, &rec(t * 100 + i)).unwrap();
                    }
                });
            }
        });
        let text = std::fs::read_to_string(&path).unwrap();
        let mut versions: Vec<u64> = text
            .lines()
            .map(|l| {
                serde_json::from_str::<AuditRecord>(l)
                    .unwrap()
                    .gallery_version
            })
            .collect();
        versions.sort();
        let want: Vec<u64> = (0..4)
            .flat_map(|t| (0..25).map(move |i| t * 100 + i))
            .collect();
        assert_eq!(versions, want);
    }

    #[test]
    fn unwritable_path_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let err = append(&dir.path().join("no/such/dir/audit.log"), &rec(1)).unwrap_err();
        assert!(err.to_string().contains("audit.log"), "{err}");
    }
}
