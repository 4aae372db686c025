//! Rollback protection: the newest gallery version each gallery has had accepted, kept in a
//! state file outside the gallery, so that an older (correctly signed) version put back by
//! someone who can write the gallery directory is refused.
//!
//! The state file is JSON, `{"schema_version": 1, "galleries": {"<gallery dir>": {"version":
//! n}}}`, keyed by the gallery directory's canonical path. It is changed
//! under an exclusive lock on the file itself and replaced atomically (write beside,
//! fsync, rename), and only ever raised except by [`VersionState::accept_restore`].

use std::collections::BTreeMap;
use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::gallery::Gallery;
use crate::gallery::audit::{self, AuditRecord};
use crate::gallery::clock::now_rfc3339;

/// The environment variable naming the state file.
pub const STATE_ENV: &str = "WAVEGATE_STATE";

/// The state file's schema version.
const STATE_SCHEMA: u32 = 1;

/// The largest state file read (a few hundred bytes per gallery).
const MAX_STATE_BYTES: u64 = 4 << 20;

/// What the state file remembers of one gallery.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AcceptedVersion {
    /// The newest version accepted.
    pub version: u64,
}

#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StateFile {
    schema_version: u32,
    galleries: BTreeMap<String, AcceptedVersion>,
}

/// How a gallery's version compares with the state file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum VersionCheck {
    /// First time this gallery is seen: its version is now recorded.
    FirstSeen,
    /// The same version as accepted before.
    Same,
    /// Newer than accepted before: the new version is now recorded.
    Newer,
}

/// The rollback state file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VersionState {
    path: PathBuf,
}

impl VersionState {
    /// The state file at `path` (created when first needed).
    pub fn at(path: impl Into<PathBuf>) -> Self {
        VersionState { path: path.into() }
    }

    /// The per-user default: `$XDG_STATE_HOME/wavegate/versions.json`, else
    /// `$HOME/.local/state/wavegate/versions.json`; `None` when neither variable is set.
    pub fn default_path() -> Option<PathBuf> {
        let nonempty = |v: &str| std::env::var_os(v).filter(|s| !s.is_empty());
        let base = nonempty("XDG_STATE_HOME")
            .map(PathBuf::from)
            .or_else(|| nonempty("HOME").map(|h| PathBuf::from(h).join(".local/state")))?;
        Some(base.join("wavegate").join("versions.json"))
    }

    /// The state file given, else [`STATE_ENV`], else [`Self::default_path`]; an error when
    /// none can be found.
    pub fn resolve(path: Option<&Path>) -> Result<Self> {
        if let Some(p) = path {
            return Ok(VersionState::at(p));
        }
        if let Some(p) = std::env::var_os(STATE_ENV).filter(|s| !s.is_empty()) {
            return Ok(VersionState::at(p));
        }
        VersionState::default_path()
            .map(VersionState::at)
            .ok_or(Error::Parameter {
                name: "state file",
                value: "none".into(),
                expected: "WAVEGATE_STATE, XDG_STATE_HOME or HOME set to find it",
            })
    }

    /// The state file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The version accepted before for the gallery at `root`, `None` if never seen.
    pub fn accepted(&self, root: &Path) -> Result<Option<AcceptedVersion>> {
        let key = gallery_key(root)?;
        Ok(self.read()?.galleries.get(&key).cloned())
    }

    /// Refuses `gallery` ([`Error::Rollback`]) when its version is older than the newest
    /// accepted before; otherwise records its version when it is newer (or first seen).
    pub fn check(&self, gallery: &Gallery) -> Result<VersionCheck> {
        self.check_version(gallery.root(), gallery.version())
    }

    /// [`Self::check`] for version `version` of the gallery at `root` (for example the
    /// version a change just committed).
    pub fn check_version(&self, root: &Path, version: u64) -> Result<VersionCheck> {
        self.update(root, |old| match old {
            Some(a) if version < a.version => Err(Error::Rollback {
                path: root.to_path_buf(),
                version,
                accepted: a.version,
                state: PathBuf::new(),
            }),
            Some(a) if version == a.version => Ok((VersionCheck::Same, None)),
            Some(_) => Ok((VersionCheck::Newer, Some(version))),
            None => Ok((VersionCheck::FirstSeen, Some(version))),
        })
    }

    /// Records `gallery`'s version as accepted even when it is older than the one accepted
    /// before (a deliberate restore of a backup); returns the version recorded before.
    pub fn accept_restore(&self, gallery: &Gallery) -> Result<Option<u64>> {
        self.update(gallery.root(), |old| {
            Ok((old.map(|a| a.version), Some(gallery.version())))
        })
    }

    /// Read-modify-write under the file lock: `decide` sees the accepted version and
    /// returns its answer and the version to record (`None` = leave the file as it is).
    fn update<T>(
        &self,
        root: &Path,
        decide: impl FnOnce(Option<&AcceptedVersion>) -> Result<(T, Option<u64>)>,
    ) -> Result<T> {
        let key = gallery_key(root)?;
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let lock_path = self.path.with_extension("lock");
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(|e| Error::io(&lock_path, e))?;
        lock.lock().map_err(|e| Error::io(&lock_path, e))?;
        let mut state = self.read()?;
        let (answer, record) = decide(state.galleries.get(&key)).map_err(|e| match e {
            Error::Rollback {
                path,
                version,
                accepted,
                ..
            } => Error::Rollback {
                path,
                version,
                accepted,
                state: self.path.clone(),
            },
            e => e,
        })?;
        if let Some(version) = record {
            state.galleries.insert(key, AcceptedVersion { version });
            state.schema_version = STATE_SCHEMA;
            self.write(&state)?;
        }
        Ok(answer)
    }

    fn read(&self) -> Result<StateFile> {
        let corrupt = |reason: String| Error::Corrupt {
            path: self.path.clone(),
            reason,
        };
        match fs::metadata(&self.path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(StateFile {
                    schema_version: STATE_SCHEMA,
                    galleries: BTreeMap::new(),
                });
            }
            Err(e) => return Err(Error::io(&self.path, e)),
            Ok(m) if m.len() > MAX_STATE_BYTES => {
                return Err(corrupt(format!(
                    "state file has {} bytes, over the limit of {MAX_STATE_BYTES}",
                    m.len()
                )));
            }
            Ok(_) => {}
        }
        let bytes = fs::read(&self.path).map_err(|e| Error::io(&self.path, e))?;
        let state: StateFile = serde_json::from_slice(&bytes)
            .map_err(|e| corrupt(format!("not a wavegate state file: {e}")))?;
        if state.schema_version != STATE_SCHEMA {
            return Err(corrupt(format!(
                "state file schema version {}, expected {STATE_SCHEMA}",
                state.schema_version
            )));
        }
        Ok(state)
    }

    fn write(&self, state: &StateFile) -> Result<()> {
        let bytes = serde_json::to_vec_pretty(state)
            .map_err(|e| Error::Internal(format!("cannot serialise the state file: {e}")))?;
        let tmp = self
            .path
            .with_extension(format!("tmp-{}", std::process::id()));
        let mut f = fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        f.write_all(&bytes).map_err(|e| Error::io(&tmp, e))?;
        f.write_all(b"\n").map_err(|e| Error::io(&tmp, e))?;
        f.sync_all().map_err(|e| Error::io(&tmp, e))?;
        fs::rename(&tmp, &self.path).map_err(|e| Error::io(&self.path, e))
    }
}

/// What [`restore`] did.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct RestoreReport {
    /// The JSON schema version ([`crate::SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The version now accepted (the gallery's live version).
    pub gallery_version: u64,
    /// The version accepted before, `None` when the gallery was not known.
    pub previous_version: Option<u64>,
    /// The state file changed.
    pub state: PathBuf,
    /// The audit log the restore was recorded in.
    pub audit_log: PathBuf,
}

/// A deliberate restore: accepts `gallery`'s live version in `state` even when it is older
/// than the one accepted before, and appends a `"restore"` line to the audit log at
/// `audit_log` (fsynced) first.
pub fn restore(gallery: &Gallery, state: &VersionState, audit_log: &Path) -> Result<RestoreReport> {
    let previous = state.accepted(gallery.root())?.map(|a| a.version);
    audit::append(
        audit_log,
        &AuditRecord {
            time: now_rfc3339(),
            command: "restore".into(),
            claim: None,
            decision: "restored".into(),
            score: None,
            threshold: gallery.threshold(),
            identified: None,
            reason: Some(match previous {
                Some(p) => format!(
                    "gallery version {} accepted by an administrator after version {p}",
                    gallery.version()
                ),
                None => format!(
                    "gallery version {} accepted by an administrator",
                    gallery.version()
                ),
            }),
            image_sha256: String::new(),
            image: String::new(),
            gallery_version: gallery.version(),
        },
    )?;
    let previous = state.accept_restore(gallery)?;
    Ok(RestoreReport {
        schema_version: crate::SCHEMA_VERSION,
        gallery_version: gallery.version(),
        previous_version: previous,
        state: state.path().to_path_buf(),
        audit_log: audit_log.to_path_buf(),
    })
}

/// The state file's key for a gallery directory: its canonical path.
fn gallery_key(root: &Path) -> Result<String> {
    let canon = fs::canonicalize(root).map_err(|e| Error::io(root, e))?;
    Ok(canon.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_only_go_up_unless_restored() {
        let dir = tempfile::tempdir().unwrap();
        let g = dir.path().join("g");
        fs::create_dir(&g).unwrap();
        let state = VersionState::at(dir.path().join("s/versions.json"));
        let v = |n: u64| state.check_version(&g, n);
        assert_eq!(v(3).unwrap(), VersionCheck::FirstSeen);
        assert_eq!(v(5).unwrap(), VersionCheck::Newer);
        assert_eq!(v(5).unwrap(), VersionCheck::Same);
        let e = v(4).unwrap_err();
        assert!(
            matches!(&e, Error::Rollback { version: 4, accepted: 5, state, .. } if *state == state_path(&dir)),
            "{e}"
        );
        assert_eq!(
            state.accepted(&g).unwrap(),
            Some(AcceptedVersion { version: 5 })
        );
    }

    fn state_path(dir: &tempfile::TempDir) -> PathBuf {
        dir.path().join("s/versions.json")
    }

    #[test]
    fn damaged_state_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("versions.json");
        fs::write(&p, b"{not json").unwrap();
        let e = VersionState::at(&p).accepted(dir.path()).unwrap_err();
        assert!(matches!(e, Error::Corrupt { .. }), "{e}");
    }
}
