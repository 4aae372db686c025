//! The gallery: enrolled staff on disk, with crash-safe versioned storage, a keyed integrity
//! tag, calibrated thresholds and an append-only audit log of checkpoint decisions.
//!
//! On disk (the storage modules are private; every change takes the lock, writes the new
//! version beside the old, fsyncs and renames):
//! ```text
//! DIR/CURRENT                      "v<n>\n", the live version
//! DIR/LOCK                         writers' exclusive lock
//! DIR/audit.log                    decisions, one JSON line each (not tagged)
//! DIR/versions/v<n>/manifest.json  staff (id, name, role, enrolment time, image SHA-256s),
//!                                  acquisition mode, model summary, SHA-256 of every file
//! DIR/versions/v<n>/thresholds.json  calibrated threshold and how it was obtained
//! DIR/versions/v<n>/model.bin      SubspaceModel::to_bytes (absent when nobody is enrolled)
//! DIR/versions/v<n>/templates.bin  one template per enrolled image
//! DIR/versions/v<n>/crops/<id>.crops  the normalised face crops, for refitting
//! DIR/versions/v<n>/TAG            HMAC-SHA256 over all the files above, keyed by [`Key`]
//! ```
//!
//! ```no_run
//! # fn main() -> wavegate::Result<()> {
//! use wavegate::gallery::{Gallery, Key};
//! let key = Key::resolve(None)?; // WAVEGATE_KEY
//! let gallery = Gallery::open("gallery", &key)?;
//! println!("version {}, {} staff", gallery.version(), gallery.manifest().staff.len());
//! # Ok(()) }
//! ```

mod audit;
mod calibrate;
mod checkpoint;
mod clock;
mod codec;
mod enrol;
mod geometry;
mod integrity;
mod manifest;
mod rollback;
mod store;
mod summary;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use audit::{AUDIT_FILE, AuditRecord};
pub use calibrate::DEFAULT_TARGET_FMR;
pub use checkpoint::{
    AuditLog, AuditPolicy, Candidate, Checkpoint, CheckpointOptions, IdentifyDecision,
    IdentifyOutcome, Probe, RejectReason, VerifyDecision, VerifyOutcome, pixel_sha256,
};
pub use clock::now_rfc3339;
pub use codec::StoredCrop;
pub use enrol::{
    AcceptedImage, AddedImages, ChangeReport, EnrolOptions, PersonEnrolment, Prepared, ProbeImage,
    SkippedImage, enrol, fit_channels, prepare_image, probe_image_from_bytes, read_image, refit,
    remove,
};
pub use geometry::{CropSize, MAX_ASPECT_RATIO, MAX_SCALE};
pub use integrity::{GENERATED_KEY_BYTES, KEY_ENV, Key, MIN_KEY_BYTES, sha256_hex};
pub use manifest::{
    AcquisitionMode, ImageRecord, Manifest, ModelInfo, StaffRecord, ThresholdSource, Thresholds,
};
pub use rollback::{
    AcceptedVersion, RestoreReport, STATE_ENV, VersionCheck, VersionState, restore,
};
pub use summary::{
    CheckSummary, EnrolSummary, GalleryOverview, StaffEntry, StaffListing, natural_cmp,
};

use crate::error::{Error, Result};
use crate::face::{Acquisition, FaceBox, NormalisedFace};
use crate::matcher::{MatcherIndex, StaffId, Template};
use crate::subspace::SubspaceModel;
use store::{Snapshot, Store};

impl From<AcquisitionMode> for Acquisition {
    fn from(m: AcquisitionMode) -> Self {
        match m {
            AcquisitionMode::Frame => Acquisition::Frame,
            AcquisitionMode::Cropped => Acquisition::Cropped,
        }
    }
}

/// One loaded, integrity-checked gallery version, ready for verification and identification.
#[derive(Debug)]
pub struct Gallery {
    root: PathBuf,
    version: u64,
    manifest: Manifest,
    thresholds: Thresholds,
    model: Option<SubspaceModel>,
    index: MatcherIndex,
    files: BTreeMap<String, Vec<u8>>,
}

impl Gallery {
    /// Loads the live version of the gallery at `root` and checks everything: the tag under
    /// `key`, every file the manifest names and its SHA-256, the model, the templates.
    pub fn open(root: impl AsRef<Path>, key: &Key) -> Result<Self> {
        let store = Store::new(root.as_ref());
        let snap = store.read(key)?;
        Gallery::from_snapshot(&store, snap)
    }

    pub(crate) fn from_snapshot(store: &Store, snap: Snapshot) -> Result<Self> {
        let vdir = store
            .root()
            .join(store::VERSIONS_DIR)
            .join(format!("v{}", snap.version));
        let corrupt = |file: &str, reason: String| Error::Corrupt {
            path: vdir.join(file),
            reason,
        };
        let get = |file: &str| {
            snap.files
                .get(file)
                .ok_or_else(|| corrupt(file, "file is missing".into()))
        };
        let manifest = Manifest::from_json(
            get(manifest::MANIFEST_FILE)?,
            &vdir.join(manifest::MANIFEST_FILE),
        )?;
        if manifest.gallery_version != snap.version {
            return Err(corrupt(
                manifest::MANIFEST_FILE,
                format!(
                    "manifest says gallery version {}, the pointer says {}",
                    manifest.gallery_version, snap.version
                ),
            ));
        }
        let problems = manifest.check_files(&snap.digests);
        if let Some(first) = problems.first() {
            return Err(Error::Corrupt {
                path: vdir.clone(),
                reason: format!("{first} ({} problem(s) in all)", problems.len()),
            });
        }
        for s in &manifest.staff {
            StaffId::new(s.id.as_str())
                .map_err(|e| corrupt(manifest::MANIFEST_FILE, e.to_string()))?;
        }
        let thresholds = Thresholds::from_json(
            get(manifest::THRESHOLDS_FILE)?,
            &vdir.join(manifest::THRESHOLDS_FILE),
        )?;
        let model = match &manifest.model {
            None => None,
            Some(info) => {
                let m = SubspaceModel::from_bytes(get(manifest::MODEL_FILE)?).map_err(|e| {
                    corrupt(manifest::MODEL_FILE, format!("cannot load the model: {e}"))
                })?;
                if m.input_dim() != info.input_dim || m.output_dim() != info.output_dim {
                    return Err(corrupt(
                        manifest::MODEL_FILE,
                        format!(
                            "model is {}→{}, manifest says {}→{}",
                            m.input_dim(),
                            m.output_dim(),
                            info.input_dim,
                            info.output_dim
                        ),
                    ));
                }
                Some(m)
            }
        };
        let (stored, dim) = codec::decode_templates(
            get(manifest::TEMPLATES_FILE)?,
            &vdir.join(manifest::TEMPLATES_FILE),
        )?;
        let expected_dim = model.as_ref().map_or(0, SubspaceModel::output_dim);
        if !stored.is_empty() && dim != expected_dim {
            return Err(corrupt(
                manifest::TEMPLATES_FILE,
                format!("templates have dimension {dim}, the model gives {expected_dim}"),
            ));
        }
        let mut per_staff: BTreeMap<&str, usize> = BTreeMap::new();
        let mut templates = Vec::with_capacity(stored.len());
        for t in stored {
            let id = StaffId::new(t.staff_id.as_str())
                .map_err(|e| corrupt(manifest::TEMPLATES_FILE, e.to_string()))?;
            templates.push(Template {
                staff_id: id,
                vector: t.vector,
            });
        }
        for t in &templates {
            *per_staff.entry(t.staff_id.as_str()).or_default() += 1;
        }
        let want: BTreeMap<&str, usize> = manifest
            .staff
            .iter()
            .map(|s| (s.id.as_str(), s.images.len()))
            .collect();
        if per_staff != want {
            return Err(corrupt(
                manifest::TEMPLATES_FILE,
                "templates do not match the manifest's staff and image counts".into(),
            ));
        }
        let index = MatcherIndex::build(templates)
            .map_err(|e| corrupt(manifest::TEMPLATES_FILE, e.to_string()))?;
        Ok(Gallery {
            root: store.root().to_path_buf(),
            version: snap.version,
            manifest,
            thresholds,
            model,
            index,
            files: snap.files,
        })
    }

    /// The gallery root directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The live version number (raised by every change).
    pub fn version(&self) -> u64 {
        self.version
    }

    /// The manifest.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The calibrated thresholds.
    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }

    /// The decision threshold (accept when score >= threshold).
    pub fn threshold(&self) -> f32 {
        self.thresholds.threshold
    }

    /// How faces are acquired for this gallery.
    pub fn acquisition(&self) -> AcquisitionMode {
        self.manifest.acquisition
    }

    /// The fitted model, `None` when nobody is enrolled.
    pub fn model(&self) -> Option<&SubspaceModel> {
        self.model.as_ref()
    }

    /// The matcher index over all templates.
    pub fn index(&self) -> &MatcherIndex {
        &self.index
    }

    /// The record of one person, `None` when not enrolled.
    pub fn staff(&self, id: &StaffId) -> Option<&StaffRecord> {
        self.manifest.staff(id.as_str())
    }

    /// The stored normalised crops of one person (empty when not enrolled).
    pub fn crops(&self, id: &StaffId) -> Result<Vec<StoredCrop>> {
        let file = manifest::crops_file(id.as_str());
        match self.files.get(&file) {
            None => Ok(Vec::new()),
            Some(bytes) => codec::decode_crops(bytes, &self.version_dir().join(&file)),
        }
    }

    fn version_dir(&self) -> PathBuf {
        self.root
            .join(store::VERSIONS_DIR)
            .join(format!("v{}", self.version))
    }
}

/// The acquisition mode recorded in the gallery at `root`, read without checking the tag
/// (to choose how to process images before the locked, checked change); `None` when there
/// is no gallery yet.
pub fn peek_acquisition(root: impl AsRef<Path>) -> Result<Option<AcquisitionMode>> {
    Ok(peek_manifest(root)?.map(|m| m.acquisition))
}

/// The key hint recorded in the gallery at `root` (unchecked; only for error messages).
pub fn peek_key_hint(root: impl AsRef<Path>) -> Option<String> {
    peek_manifest(root).ok().flatten().and_then(|m| m.key_hint)
}

fn peek_manifest(root: impl AsRef<Path>) -> Result<Option<Manifest>> {
    let store = Store::new(root.as_ref());
    let Some(snap) = store.read_unchecked()? else {
        return Ok(None);
    };
    let path = store.root().join(manifest::MANIFEST_FILE);
    let bytes = snap
        .files
        .get(manifest::MANIFEST_FILE)
        .ok_or_else(|| Error::Corrupt {
            path: path.clone(),
            reason: "file is missing".into(),
        })?;
    Manifest::from_json(bytes, &path).map(Some)
}

/// What `gallery check` found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CheckReport {
    /// The live version.
    pub gallery_version: u64,
    /// Enrolled people.
    pub staff: usize,
    /// Enrolled images (= templates = crops).
    pub images: usize,
    /// Files covered by the tag and the manifest.
    pub files: usize,
    /// Key id of the key that signed (ours).
    pub key_id: String,
    /// Leftovers of interrupted changes (harmless; removed by the next change).
    pub leftovers: Vec<String>,
}

/// Checks the gallery at `root` completely: the tag, every file the manifest names and its
/// SHA-256, the model and templates, and every crops file against the manifest.
/// Any problem is an error.
pub fn check(root: impl AsRef<Path>, key: &Key) -> Result<CheckReport> {
    let store = Store::new(root.as_ref());
    let gallery = Gallery::open(store.root(), key)?;
    let mut images = 0;
    for s in &gallery.manifest.staff {
        // Ids were validated when the gallery was opened.
        let id = StaffId::new(s.id.as_str())?;
        let crops = gallery.crops(&id)?;
        if crops.len() != s.images.len() {
            return Err(Error::Corrupt {
                path: gallery
                    .version_dir()
                    .join(manifest::crops_file(id.as_str())),
                reason: format!(
                    "{} crops stored, the manifest lists {} images",
                    crops.len(),
                    s.images.len()
                ),
            });
        }
        images += crops.len();
    }
    Ok(CheckReport {
        gallery_version: gallery.version,
        staff: gallery.manifest.staff.len(),
        images,
        files: gallery.files.len(),
        key_id: key.key_id(),
        leftovers: store.leftovers()?,
    })
}

impl StoredCrop {
    /// The normalised face this crop was stored from.
    pub fn to_normalised_face(&self) -> NormalisedFace {
        NormalisedFace {
            face: FaceBox {
                x: self.x,
                y: self.y,
                width: self.width,
                height: self.height,
                score: self.score,
            },
            crop: self.crop.clone(),
            faces_found: self.faces_found as usize,
        }
    }

    /// Stores a normalised face.
    pub fn from_normalised_face(face: &NormalisedFace) -> Self {
        StoredCrop {
            x: face.face.x,
            y: face.face.y,
            width: face.face.width,
            height: face.face.height,
            score: face.face.score,
            faces_found: face.faces_found.min(u32::MAX as usize) as u32,
            crop: face.crop.clone(),
        }
    }
}

/// The bytes of a `TAG` file signing `files` (path within the version directory → contents)
/// with `key`, as the store writes it. For tools that build gallery directories outside the
/// store, such as the fuzz targets; a gallery written this way is checked like any other.
#[doc(hidden)]
pub fn tag_file_for(key: &Key, files: &BTreeMap<String, Vec<u8>>) -> Result<Vec<u8>> {
    let record = integrity::sign(key, &integrity::digests(files));
    serde_json::to_vec(&record)
        .map_err(|e| Error::Internal(format!("cannot serialise a tag record: {e}")))
}
