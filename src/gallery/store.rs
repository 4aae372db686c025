//! Crash-safe versioned storage of a gallery directory: exclusive lock, new version beside the
//! old, fsync, atomic pointer rename, and integrity-checked reads.
//!
//! Layout under the gallery root:
//! ```text
//! CURRENT            "v<n>\n": the one live version (replaced by an atomic rename)
//! LOCK               empty; writers hold an exclusive lock on it for the whole change
//! versions/v<n>/     the files of version n, plus TAG (HMAC over all of them)
//! audit.log          append-only decision log (not part of any version, not tagged)
//! ```
//! A change writes `versions/.staging-*`, fsyncs every file and directory, renames it to
//! `versions/v<n+1>`, writes and fsyncs `CURRENT.tmp`, renames it over `CURRENT`, fsyncs the
//! root, and only then deletes the old version. A crash at any point leaves `CURRENT` naming
//! a complete, signed version (the old or the new one); leftovers are removed by the next
//! change. Readers take no lock: they read `CURRENT` once and load that version into memory;
//! if a concurrent change deletes it meanwhile they read the pointer again.

use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::gallery::integrity::{self, FileDigest, Key, TagRecord};

/// Name of the pointer file.
pub(super) const CURRENT_FILE: &str = "CURRENT";
/// Name of the lock file.
pub(super) const LOCK_FILE: &str = "LOCK";
/// Name of the directory holding versions.
pub(super) const VERSIONS_DIR: &str = "versions";
/// Name of the tag file inside a version directory.
pub(super) const TAG_FILE: &str = "TAG";
/// Largest stored file accepted when reading (a damaged size must not exhaust memory).
pub(super) const MAX_FILE_BYTES: u64 = 256 << 20;
/// The largest gallery version read, all files together (checked before reading any).
pub(super) const MAX_GALLERY_BYTES: u64 = 1 << 30;
/// Deepest directory nesting inside a version.
const MAX_DEPTH: usize = 3;
/// How often a reader re-reads the pointer when its version vanished under it.
const READ_RETRIES: usize = 8;

/// A gallery directory on disk.
#[derive(Clone, Debug)]
pub(crate) struct Store {
    root: PathBuf,
}

/// One version's files as read from disk (relative `/`-separated path → bytes), `TAG` excluded.
#[derive(Clone, Debug)]
pub(crate) struct Snapshot {
    /// The version number (the `n` of `versions/v<n>`).
    pub version: u64,
    /// Every file of the version except `TAG`.
    pub files: BTreeMap<String, Vec<u8>>,
    /// Length and SHA-256 of every file in `files` (each hashed once).
    pub digests: BTreeMap<String, FileDigest>,
    /// The parsed `TAG` file, if it exists and parses.
    pub tag: Option<TagRecord>,
}

/// What a read found wrong with the tag, when reading without requiring it to match.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum TagStatus {
    /// The tag matches the content under the given key.
    Valid,
    /// The tag is missing or does not match; the text says why.
    Invalid(String),
}

impl Snapshot {
    /// Checks the tag against the content under `key`.
    pub(crate) fn tag_status(&self, key: &Key) -> TagStatus {
        match &self.tag {
            None => TagStatus::Invalid("integrity tag does not match: TAG file is missing".into()),
            Some(rec) => match integrity::check(key, &self.digests, rec) {
                Ok(()) => TagStatus::Valid,
                Err(why) => TagStatus::Invalid(why.to_string()),
            },
        }
    }
}

/// Proof of holding the gallery's exclusive lock; released on drop.
#[derive(Debug)]
pub(crate) struct WriteGuard<'a> {
    store: &'a Store,
    _lock: File,
}

impl Store {
    /// A store rooted at `root` (nothing is touched until a read or a lock).
    pub(crate) fn new(root: impl Into<PathBuf>) -> Self {
        Store { root: root.into() }
    }

    /// The gallery root directory.
    pub(crate) fn root(&self) -> &Path {
        &self.root
    }

    fn corrupt(&self, path: impl AsRef<Path>, reason: impl Into<String>) -> Error {
        Error::Corrupt {
            path: self.root.join(path.as_ref()),
            reason: reason.into(),
        }
    }

    /// The live version number; `None` when the directory holds no gallery yet.
    pub(crate) fn current_version(&self) -> Result<Option<u64>> {
        let path = self.root.join(CURRENT_FILE);
        let text = match fs::read(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == ErrorKind::NotFound => {
                if !self.root.exists() {
                    return Ok(None);
                }
                if !self.root.is_dir() {
                    return Err(Error::PathKind {
                        path: self.root.clone(),
                        expected: "a gallery directory, not a file",
                    });
                }
                return Ok(None);
            }
            Err(e) => return Err(Error::io(&path, e)),
        };
        parse_pointer(&text)
            .map(Some)
            .ok_or_else(|| self.corrupt(CURRENT_FILE, "pointer file is not of the form v<number>"))
    }

    /// Reads the live version without checking its tag; `None` when there is no gallery.
    pub(crate) fn read_unchecked(&self) -> Result<Option<Snapshot>> {
        let mut last_version = None;
        for _ in 0..READ_RETRIES {
            let Some(version) = self.current_version()? else {
                return Ok(None);
            };
            match self.read_version(version) {
                Ok(s) => return Ok(Some(s)),
                Err(ReadError::Vanished(path)) => {
                    // A concurrent change may have replaced this version: read the pointer again.
                    if last_version == Some(version) && self.current_version()? == Some(version) {
                        return Err(self.corrupt(&path, "file named by the gallery is missing"));
                    }
                    last_version = Some(version);
                }
                Err(ReadError::Other(e)) => return Err(e),
            }
        }
        Err(Error::Busy {
            path: self.root.clone(),
            reason: "gallery kept changing while being read",
        })
    }

    /// Reads the live version and checks its tag under `key`; missing gallery and any
    /// mismatch are errors (the message says the integrity tag does not match).
    pub(crate) fn read(&self, key: &Key) -> Result<Snapshot> {
        let snap = self.read_unchecked()?.ok_or_else(|| self.not_a_gallery())?;
        match snap.tag_status(key) {
            TagStatus::Valid => Ok(snap),
            TagStatus::Invalid(why) => Err(self.corrupt(
                format!("{VERSIONS_DIR}/v{}", snap.version),
                format!("{why}; refusing to use this gallery"),
            )),
        }
    }

    /// The error for a directory that holds no gallery.
    pub(crate) fn not_a_gallery(&self) -> Error {
        Error::NotAGallery {
            path: self.root.clone(),
            reason: if self.root.exists() {
                "not a gallery (no CURRENT file); enrol someone to create one"
            } else {
                "gallery directory does not exist"
            },
        }
    }

    fn read_version(&self, version: u64) -> std::result::Result<Snapshot, ReadError> {
        let rel = format!("{VERSIONS_DIR}/v{version}");
        let dir = self.root.join(&rel);
        let mut files = BTreeMap::new();
        // First only the sizes, so that an oversized gallery is refused before reading.
        let mut total = 0;
        self.walk(&dir, "", 0, None, &mut total)?;
        let mut total = 0;
        self.walk(&dir, "", 0, Some(&mut files), &mut total)?;
        let tag = files.remove(TAG_FILE).map(|bytes| {
            serde_json::from_slice::<TagRecord>(&bytes).unwrap_or(TagRecord {
                algorithm: "unreadable TAG file".into(),
                key_id: String::new(),
                tag: String::new(),
            })
        });
        let digests = integrity::digests(&files);
        Ok(Snapshot {
            version,
            files,
            digests,
            tag,
        })
    }

    fn walk(
        &self,
        dir: &Path,
        prefix: &str,
        depth: usize,
        mut out: Option<&mut BTreeMap<String, Vec<u8>>>,
        total: &mut u64,
    ) -> std::result::Result<(), ReadError> {
        let entries = fs::read_dir(dir).map_err(|e| ReadError::from_io(dir, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| ReadError::from_io(dir, e))?;
            let path = entry.path();
            let name = entry.file_name();
            let Some(name) = name.to_str() else {
                return Err(ReadError::Other(Error::Corrupt {
                    path,
                    reason: "file name is not UTF-8".into(),
                }));
            };
            let rel = format!("{prefix}{name}");
            let ft = entry
                .file_type()
                .map_err(|e| ReadError::from_io(&path, e))?;
            if ft.is_dir() {
                if depth + 1 >= MAX_DEPTH {
                    return Err(ReadError::Other(Error::Corrupt {
                        path,
                        reason: "directories nested too deep".into(),
                    }));
                }
                self.walk(
                    &path,
                    &format!("{rel}/"),
                    depth + 1,
                    out.as_deref_mut(),
                    total,
                )?;
            } else if ft.is_file() {
                let len = entry
                    .metadata()
                    .map_err(|e| ReadError::from_io(&path, e))?
                    .len();
                if len > MAX_FILE_BYTES {
                    return Err(ReadError::Other(Error::Corrupt {
                        path,
                        reason: format!("file has {len} bytes, over the limit of {MAX_FILE_BYTES}"),
                    }));
                }
                *total = total.saturating_add(len);
                if *total > MAX_GALLERY_BYTES {
                    return Err(ReadError::Other(Error::Corrupt {
                        path: dir.to_path_buf(),
                        reason: format!(
                            "gallery version holds more than {MAX_GALLERY_BYTES} bytes in all, \
                             over the limit"
                        ),
                    }));
                }
                if let Some(out) = out.as_deref_mut() {
                    let bytes = fs::read(&path).map_err(|e| ReadError::from_io(&path, e))?;
                    out.insert(rel, bytes);
                }
            } else {
                return Err(ReadError::Other(Error::Corrupt {
                    path,
                    reason: "not a regular file or directory (symlinks are refused)".into(),
                }));
            }
        }
        Ok(())
    }

    /// Takes the exclusive write lock (waits for other writers), creating the root if needed.
    pub(crate) fn lock(&self) -> Result<WriteGuard<'_>> {
        if !self.root.exists() {
            fs::create_dir_all(&self.root).map_err(|e| Error::io(&self.root, e))?;
            if let Some(parent) = self.root.parent() {
                // Best effort: make the new directory's own entry durable.
                let _ = sync_dir(if parent.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    parent
                });
            }
        } else if !self.root.is_dir() {
            return Err(Error::PathKind {
                path: self.root.clone(),
                expected: "a gallery directory, not a file",
            });
        }
        let path = self.root.join(LOCK_FILE);
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        file.lock().map_err(|e| Error::io(&path, e))?;
        Ok(WriteGuard {
            store: self,
            _lock: file,
        })
    }

    /// Entries under `versions/` that are not the live version (left by an interrupted change).
    pub(crate) fn leftovers(&self) -> Result<Vec<String>> {
        let current = self.current_version()?;
        let dir = self.root.join(VERSIONS_DIR);
        let mut out = Vec::new();
        let entries = match fs::read_dir(&dir) {
            Ok(e) => e,
            Err(e) if e.kind() == ErrorKind::NotFound => return Ok(out),
            Err(e) => return Err(Error::io(&dir, e)),
        };
        for entry in entries {
            let entry = entry.map_err(|e| Error::io(&dir, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if current.is_none_or(|v| name != format!("v{v}")) {
                out.push(name);
            }
        }
        for entry in fs::read_dir(&self.root).map_err(|e| Error::io(&self.root, e))? {
            let entry = entry.map_err(|e| Error::io(&self.root, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with("CURRENT.tmp") {
                out.push(name);
            }
        }
        out.sort();
        Ok(out)
    }
}

impl WriteGuard<'_> {
    /// The live version, read and tag-checked under the lock; `None` when there is no gallery yet.
    pub(crate) fn read(&self, key: &Key) -> Result<Option<Snapshot>> {
        match self.store.current_version()? {
            None => Ok(None),
            Some(_) => self.store.read(key).map(Some),
        }
    }

    /// The number the next committed version will get.
    pub(crate) fn next_version(&self) -> Result<u64> {
        Ok(self.store.current_version()?.unwrap_or(0) + 1)
    }

    /// Writes `files` as version `version` (which must be [`Self::next_version`]), signs it with
    /// `key`, makes it live atomically and removes older versions and leftovers.
    pub(crate) fn commit(
        &self,
        version: u64,
        files: &BTreeMap<String, Vec<u8>>,
        key: &Key,
    ) -> Result<()> {
        let expected = self.next_version()?;
        if version != expected {
            return Err(Error::Internal(format!(
                "commit of version {version}, expected {expected}"
            )));
        }
        for name in files.keys() {
            check_rel_path(name)?;
        }
        let root = &self.store.root;
        let versions = root.join(VERSIONS_DIR);
        fs::create_dir_all(&versions).map_err(|e| Error::io(&versions, e))?;
        self.remove_leftovers()?;

        // 1. Stage the new version beside the old one.
        let staging = versions.join(format!(".staging-{}", std::process::id()));
        fs::create_dir(&staging).map_err(|e| Error::io(&staging, e))?;
        let mut dirs = vec![staging.clone()];
        for (name, bytes) in files {
            let path = staging.join(name);
            if let Some(parent) = path.parent()
                && !parent.exists()
            {
                fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
                dirs.push(parent.to_path_buf());
            }
            write_synced(&path, bytes)?;
        }
        let tag = integrity::sign(key, &integrity::digests(files));
        let tag_bytes = serde_json::to_vec_pretty(&tag)
            .map_err(|e| Error::Internal(format!("cannot serialise tag: {e}")))?;
        write_synced(&staging.join(TAG_FILE), &tag_bytes)?;
        for d in dirs.iter().rev() {
            sync_dir(d)?;
        }

        // 2. Give it its final name.
        let final_dir = versions.join(format!("v{version}"));
        fs::rename(&staging, &final_dir).map_err(|e| Error::io(&final_dir, e))?;
        crash_point();
        sync_dir(&versions)?;
        crash_point();

        // 3. Switch the pointer atomically.
        let tmp = root.join(format!("CURRENT.tmp-{}", std::process::id()));
        write_synced(&tmp, format!("v{version}\n").as_bytes())?;
        let current = root.join(CURRENT_FILE);
        fs::rename(&tmp, &current).map_err(|e| Error::io(&current, e))?;
        crash_point();
        sync_dir(root)?;
        crash_point();

        // 4. The old version is no longer reachable: remove it.
        self.remove_leftovers()
    }

    /// Removes every entry of `versions/` other than the live version, and stale pointer files.
    fn remove_leftovers(&self) -> Result<()> {
        let root = &self.store.root;
        let mut removed = false;
        for name in self.store.leftovers()? {
            let path = if name.starts_with("CURRENT.tmp") {
                root.join(&name)
            } else {
                root.join(VERSIONS_DIR).join(&name)
            };
            crash_point();
            let res = if path.is_dir() {
                fs::remove_dir_all(&path)
            } else {
                fs::remove_file(&path)
            };
            match res {
                Ok(()) => removed = true,
                Err(e) if e.kind() == ErrorKind::NotFound => {}
                Err(e) => return Err(Error::io(&path, e)),
            }
        }
        if removed {
            let versions = root.join(VERSIONS_DIR);
            if versions.exists() {
                sync_dir(&versions)?;
            }
            sync_dir(root)?;
        }
        Ok(())
    }
}

/// A relative path inside a version: `/`-separated parts of `[A-Za-z0-9._-]`, not starting
/// with `.`, at most [`MAX_DEPTH`] parts, and not the tag file.
fn check_rel_path(name: &str) -> Result<()> {
    let parts: Vec<&str> = name.split('/').collect();
    let ok = !parts.is_empty()
        && parts.len() <= MAX_DEPTH
        && name != TAG_FILE
        && parts.iter().all(|p| {
            !p.is_empty()
                && !p.starts_with('.')
                && p.bytes()
                    .all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'_' || b == b'-')
        });
    if ok {
        Ok(())
    } else {
        Err(Error::Internal(format!("bad stored file name {name:?}")))
    }
}

fn parse_pointer(text: &[u8]) -> Option<u64> {
    let text = std::str::from_utf8(text).ok()?;
    let text = text.strip_suffix('\n').unwrap_or(text);
    let digits = text.strip_prefix('v')?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) || digits.len() > 19 {
        return None;
    }
    digits.parse().ok().filter(|&v| v >= 1)
}

/// Creates `path` (which must not exist), writes `bytes` and fsyncs it.
fn write_synced(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| Error::io(path, e))?;
    let (first, rest) = bytes.split_at(bytes.len() / 2);
    f.write_all(first).map_err(|e| Error::io(path, e))?;
    crash_point(); // a torn file
    f.write_all(rest).map_err(|e| Error::io(path, e))?;
    f.sync_all().map_err(|e| Error::io(path, e))?;
    crash_point();
    Ok(())
}

/// The environment variable of the crash test hook (see [`crash_point`]).
pub(crate) const CRASH_AT_ENV: &str = "WAVEGATE_CRASH_AT";

/// The exit code of a process stopped by the crash test hook.
pub(crate) const CRASH_EXIT_CODE: i32 = 86;

/// Test hook for the crash-safety test: when `WAVEGATE_CRASH_AT=k` is set, the process
/// ends at the k-th crash point (k ≥ 1) of its gallery changes, as `kill -9` would at that
/// moment: with `exit`, so no further write, rename or fsync of ours runs (gallery files are
/// written unbuffered), and no core file is left. Crash points sit between every durable
/// step of a change (inside and after each file write, after each rename, before each
/// removal), so a test that runs k = 1, 2, ... until a change completes has stopped it at
/// every step, the same way on a slow and a fast machine. Unset (always, in production), the
/// cost is one relaxed atomic load.
fn crash_point() {
    use std::sync::OnceLock;
    use std::sync::atomic::{AtomicU64, Ordering};
    static AT: OnceLock<Option<u64>> = OnceLock::new();
    static SEEN: AtomicU64 = AtomicU64::new(0);
    let at = AT.get_or_init(|| {
        std::env::var(CRASH_AT_ENV)
            .ok()
            .and_then(|v| v.parse().ok())
    });
    if let Some(at) = *at
        && SEEN.fetch_add(1, Ordering::Relaxed) + 1 == at
    {
        std::process::exit(CRASH_EXIT_CODE);
    }
}

/// fsyncs a directory so that the entries created or renamed in it are durable.
fn sync_dir(dir: &Path) -> Result<()> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| Error::io(dir, e))
}

enum ReadError {
    /// A file or directory disappeared (possibly removed by a concurrent change).
    Vanished(PathBuf),
    Other(Error),
}

impl ReadError {
    fn from_io(path: &Path, e: std::io::Error) -> Self {
        if e.kind() == ErrorKind::NotFound {
            ReadError::Vanished(path.to_path_buf())
        } else {
            ReadError::Other(Error::io(path, e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key() -> Key {
        Key::from_bytes(b"store-test-key-0123456789abcdefghij").unwrap()
    }

    fn files(n: u8) -> BTreeMap<String, Vec<u8>> {
        let mut f = BTreeMap::new();
        f.insert("manifest.json".into(), vec![n; 10]);
        f.insert("crops/a.crops".into(), vec![n, 1, 2]);
        f
    }

    #[test]
    fn commit_then_read_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path().join("g"));
        assert!(store.read_unchecked().unwrap().is_none());
        assert!(store.read(&key()).is_err());
        {
            let g = store.lock().unwrap();
            assert!(g.read(&key()).unwrap().is_none());
            assert_eq!(g.next_version().unwrap(), 1);
            g.commit(1, &files(1), &key()).unwrap();
            assert!(
                g.commit(1, &files(1), &key()).is_err(),
                "stale version number"
            );
            g.commit(2, &files(2), &key()).unwrap();
        }
        let snap = store.read(&key()).unwrap();
        assert_eq!(snap.version, 2);
        assert_eq!(snap.files, files(2));
        assert_eq!(store.leftovers().unwrap(), Vec::<String>::new());
        assert!(!store.root().join("versions/v1").exists());
    }

    #[test]
    fn flipped_byte_extra_file_and_other_key_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path());
        store.lock().unwrap().commit(1, &files(1), &key()).unwrap();
        let other = Key::from_bytes(b"another-store-key-0123456789abcdefgh").unwrap();
        let err = store.read(&other).unwrap_err().to_string();
        assert!(err.contains("another key"), "{err}");

        let p = dir.path().join("versions/v1/crops/a.crops");
        let mut b = fs::read(&p).unwrap();
        b[1] ^= 0x10;
        fs::write(&p, &b).unwrap();
        let err = store.read(&key()).unwrap_err().to_string();
        assert!(err.contains("integrity tag does not match"), "{err}");
        b[1] ^= 0x10;
        fs::write(&p, &b).unwrap();
        store.read(&key()).unwrap();

        fs::write(dir.path().join("versions/v1/extra.bin"), b"x").unwrap();
        assert!(store.read(&key()).is_err());
        fs::remove_file(dir.path().join("versions/v1/extra.bin")).unwrap();

        fs::remove_file(dir.path().join("versions/v1/TAG")).unwrap();
        let err = store.read(&key()).unwrap_err().to_string();
        assert!(err.contains("TAG file is missing"), "{err}");
    }

    #[test]
    fn leftovers_of_an_interrupted_change_are_ignored_then_removed() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path());
        store.lock().unwrap().commit(1, &files(1), &key()).unwrap();
        // Simulate a writer killed after staging and after renaming but before the pointer.
        fs::create_dir_all(dir.path().join("versions/.staging-99/crops")).unwrap();
        fs::create_dir_all(dir.path().join("versions/v2")).unwrap();
        fs::write(dir.path().join("CURRENT.tmp-99"), b"v2\n").unwrap();
        assert_eq!(store.read(&key()).unwrap().files, files(1));
        assert_eq!(store.leftovers().unwrap().len(), 3);
        let g = store.lock().unwrap();
        g.commit(2, &files(2), &key()).unwrap();
        drop(g);
        assert_eq!(store.read(&key()).unwrap().files, files(2));
        assert!(store.leftovers().unwrap().is_empty());
    }

    #[test]
    fn pointer_parsing() {
        assert_eq!(parse_pointer(b"v12\n"), Some(12));
        assert_eq!(parse_pointer(b"v1"), Some(1));
        for bad in [
            &b"v0\n"[..],
            b"12",
            b"v",
            b"v1\n\n",
            b"v-1",
            b"v99999999999999999999",
            b"\xff",
        ] {
            assert_eq!(parse_pointer(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn bad_names_are_refused_before_writing() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path());
        for bad in [
            "../x", "/abs", "a//b", ".hidden", "TAG", "a/b/c/d", "sp ace",
        ] {
            let mut f = files(1);
            f.insert(bad.into(), vec![]);
            assert!(
                store.lock().unwrap().commit(1, &f, &key()).is_err(),
                "{bad}"
            );
        }
        assert!(store.current_version().unwrap().is_none());
    }

    /// Regression: the whole-gallery size is capped, checked from the sizes before any
    /// file is read (sparse files: no disk used).
    #[test]
    fn oversized_gallery_is_refused_before_reading() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::new(dir.path());
        store.lock().unwrap().commit(1, &files(1), &key()).unwrap();
        let vdir = dir.path().join(VERSIONS_DIR).join("v1");
        for i in 0..5 {
            let f = fs::File::create(vdir.join(format!("big{i}"))).unwrap();
            f.set_len(MAX_FILE_BYTES - 1).unwrap();
        }
        let e = store.read(&key()).unwrap_err();
        assert!(
            e.to_string().contains("bytes in all, over the limit"),
            "{e}"
        );
    }
}
