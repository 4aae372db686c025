//! Enrolment and maintenance: add people or images, remove people, refit; each change
//! refits the model, recalibrates the threshold and commits a new signed version under the
//! exclusive lock.
//!
//! Images are read and normalised *before* the lock is taken ([`prepare_image`]), so a bad
//! image fails the command before anything is stored, and slow face processing does not
//! hold other writers up. Under the lock the live version is re-read and tag-checked (a
//! change is never built on a tampered gallery), merged with the new images, refitted and
//! committed.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::face::{
    AugmentOptions, FEATURE_VERSION, FacePipeline, FeatureOptions, NormalisedFace,
    enrolment_features, feature_layout,
};
use crate::gallery::calibrate::{self, DEFAULT_TARGET_FMR};
use crate::gallery::checkpoint::Probe;
use crate::gallery::clock::now_rfc3339;
use crate::gallery::codec::{self, StoredCrop, StoredTemplate};
use crate::gallery::integrity::{Key, sha256_hex};
use crate::gallery::manifest::{
    self, AcquisitionMode, FORMAT, FORMAT_VERSION, ImageRecord, Manifest, ModelInfo, StaffRecord,
    Thresholds,
};
use crate::gallery::store::Store;
use crate::gallery::{CropSize, Gallery};
use crate::imageio::{Limits, decode_grey};
use crate::matcher::StaffId;
use crate::plane::Plane;
use crate::subspace::{ChannelSpec, Projection, SubspaceModel, SubspaceOptions, Whitening};

/// Settings of a gallery change.
#[derive(Clone, Debug)]
pub struct EnrolOptions {
    /// Target false-match rate for the threshold; `None` keeps the gallery's current target
    /// ([`DEFAULT_TARGET_FMR`] for a new gallery).
    pub target_fmr: Option<f64>,
    /// How the model is fitted (default: the gallery's LDA settings, with regularisation).
    pub subspace: SubspaceOptions,
    /// Replaces the gallery's key hint (shown when no key is set); `None` keeps it.
    pub key_hint: Option<String>,
}

impl Default for EnrolOptions {
    fn default() -> Self {
        EnrolOptions {
            target_fmr: None,
            subspace: calibrate::gallery_subspace_options(),
            key_hint: None,
        }
    }
}

/// An image file read for a checkpoint decision or an enrolment.
#[derive(Clone, Debug)]
pub struct ProbeImage {
    /// The decoded grey image.
    pub grey: Plane<u8>,
    /// SHA-256 of the file's bytes, lower-case hex.
    pub sha256: String,
    /// The file's path as given (recorded in the audit log).
    pub source: String,
}

impl ProbeImage {
    /// The probe a [`Checkpoint`](crate::gallery::Checkpoint) decides on.
    pub fn probe(&self) -> Probe<'_> {
        Probe {
            image: &self.grey,
            source: &self.source,
            sha256: Some(&self.sha256),
        }
    }
}

/// Reads an image file within `limits` (see [`crate::imageio::read_grey`]), keeping the
/// SHA-256 of its bytes.
pub fn read_image(path: &Path, limits: &Limits) -> Result<ProbeImage> {
    let bytes = crate::imageio::read_bytes(path, limits)?;
    probe_image_from_bytes(&bytes, &path.display().to_string(), limits)
}

/// Decodes an image already read (from a stream, for example a camera pipeline's stdin)
/// within `limits`, keeping the SHA-256 of its bytes; `source` names it in messages and in
/// the audit log.
pub fn probe_image_from_bytes(bytes: &[u8], source: &str, limits: &Limits) -> Result<ProbeImage> {
    let grey = decode_grey(bytes, Path::new(source), limits)?;
    Ok(ProbeImage {
        grey,
        sha256: sha256_hex(bytes),
        source: source.to_string(),
    })
}

/// An image whose face was found, ready to enrol.
#[derive(Clone, Debug)]
pub struct AcceptedImage {
    /// The file it came from, as given.
    pub source: String,
    /// SHA-256 of the file's bytes.
    pub sha256: String,
    /// The normalised face.
    pub face: NormalisedFace,
}

/// An image that was not enrolled, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SkippedImage {
    /// The file, as given.
    pub image: String,
    /// Why, in words.
    pub reason: String,
    /// True when the reason is that no usable face was found (a failure to enrol).
    pub failure_to_enrol: bool,
}

/// The result of [`prepare_image`].
#[derive(Clone, Debug)]
pub enum Prepared {
    /// A face was found.
    Accepted(AcceptedImage),
    /// No usable face: reported and skipped (a failure to enrol).
    Skipped(SkippedImage),
}

/// Reads `path` and normalises its face in `mode`. Unreadable or invalid images are
/// errors; an image without a usable face is [`Prepared::Skipped`].
pub fn prepare_image(
    pipeline: &mut FacePipeline,
    path: &Path,
    mode: AcquisitionMode,
    limits: &Limits,
) -> Result<Prepared> {
    let image = read_image(path, limits)?;
    let source = path.display().to_string();
    Ok(match pipeline.normalise(&image.grey, mode.into())? {
        Some(face) => Prepared::Accepted(AcceptedImage {
            source,
            sha256: image.sha256,
            face,
        }),
        None => Prepared::Skipped(SkippedImage {
            image: source,
            reason: "no usable face found".into(),
            failure_to_enrol: true,
        }),
    })
}

/// One person to enrol (or to add images to).
#[derive(Clone, Debug)]
pub struct PersonEnrolment {
    /// Staff id.
    pub id: StaffId,
    /// Display name; `None` keeps the current one (the id for a new person).
    pub name: Option<String>,
    /// Role; `None` keeps the current one.
    pub role: Option<String>,
    /// Prepared images with a face.
    pub images: Vec<AcceptedImage>,
}

/// Images added for one person.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AddedImages {
    /// Staff id.
    pub staff_id: StaffId,
    /// Images added now.
    pub added: usize,
    /// Images enrolled for this person in all.
    pub total: usize,
    /// True when the person is new to the gallery.
    pub new_person: bool,
}

/// What a change did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChangeReport {
    /// The live version after the change (unchanged when nothing was committed).
    pub gallery_version: u64,
    /// Whether a new version was committed.
    pub changed: bool,
    /// Images added, per person.
    pub added: Vec<AddedImages>,
    /// The person removed, if any.
    pub removed: Option<StaffId>,
    /// Images not enrolled now (duplicates; no-face ones are reported by the caller).
    pub skipped: Vec<SkippedImage>,
    /// People and images in the gallery after the change.
    pub staff: usize,
    /// Enrolled images in all.
    pub images: usize,
    /// The thresholds in force after the change.
    pub thresholds: Thresholds,
    /// The model in force after the change.
    pub model: Option<ModelInfo>,
    /// A note on the fit (e.g. LDA fell back to PCA), if any.
    pub note: Option<String>,
}

/// The people of a gallery being changed: record and crops per id.
type Working = BTreeMap<String, (StaffRecord, Vec<StoredCrop>)>;

struct Base {
    mode: AcquisitionMode,
    created: String,
    key_hint: Option<String>,
    target_fmr: f64,
    working: Working,
}

fn load_base(gallery: Option<&Gallery>, mode: AcquisitionMode) -> Result<Base> {
    let Some(g) = gallery else {
        return Ok(Base {
            mode,
            created: now_rfc3339(),
            key_hint: None,
            target_fmr: DEFAULT_TARGET_FMR,
            working: Working::new(),
        });
    };
    let mut working = Working::new();
    for s in &g.manifest().staff {
        let id = StaffId::new(s.id.as_str())?;
        working.insert(s.id.clone(), (s.clone(), g.crops(&id)?));
    }
    Ok(Base {
        mode: g.acquisition(),
        created: g.manifest().created.clone(),
        key_hint: g.manifest().key_hint.clone(),
        target_fmr: g.thresholds().target_fmr,
        working,
    })
}

fn check_fmr(fmr: f64) -> Result<f64> {
    if fmr.is_finite() && fmr > 0.0 && fmr < 1.0 {
        Ok(fmr)
    } else {
        Err(Error::Parameter {
            name: "fmr",
            value: fmr.to_string(),
            expected: "a false-match rate in (0, 1), e.g. 1e-3",
        })
    }
}

/// Adds `people` to the gallery at `root` (creating it in `mode` if it does not exist),
/// refits, recalibrates and commits. Images already enrolled (same SHA-256) are skipped.
/// Nothing is committed when no image is new.
pub fn enrol(
    root: &Path,
    key: &Key,
    mode: AcquisitionMode,
    people: Vec<PersonEnrolment>,
    options: &EnrolOptions,
) -> Result<ChangeReport> {
    if let Some(f) = options.target_fmr {
        check_fmr(f)?;
    }
    let store = Store::new(root);
    let guard = store.lock()?;
    let current = match guard.read(key)? {
        Some(snap) => Some(Gallery::from_snapshot(&store, snap)?),
        None => None,
    };
    let mut base = load_base(current.as_ref(), mode)?;
    if base.mode != mode {
        return Err(Error::Mode {
            path: root.to_path_buf(),
            gallery: base.mode.to_string(),
            images: mode.to_string(),
        });
    }
    if mode == AcquisitionMode::Cropped {
        // The crops must look like the enrolled ones (or, for a new gallery, like the
        // first one given): a whole frame must not be enrolled as a crop.
        let reference = match current.as_ref().map(CropSize::of_gallery).transpose()? {
            Some(Some(g)) => Some(g),
            _ => people
                .iter()
                .flat_map(|p| &p.images)
                .next()
                .map(|a| CropSize {
                    width: a.face.face.width,
                    height: a.face.face.height,
                }),
        };
        if let Some(g) = reference {
            for a in people.iter().flat_map(|p| &p.images) {
                g.check(root, &a.source, a.face.face.width, a.face.face.height)?;
            }
        }
    }
    let mut owner_of: HashMap<String, String> = HashMap::new();
    for (id, (rec, _)) in &base.working {
        for img in &rec.images {
            owner_of.insert(img.sha256.clone(), id.clone());
        }
    }
    let now = now_rfc3339();
    let mut added = Vec::new();
    let mut skipped = Vec::new();
    for person in people {
        let key_id = person.id.as_str().to_string();
        let new_person = !base.working.contains_key(&key_id);
        let mut count = 0;
        for img in person.images {
            if let Some(owner) = owner_of.get(&img.sha256) {
                skipped.push(SkippedImage {
                    image: img.source,
                    reason: format!("the same image is already enrolled for {owner}"),
                    failure_to_enrol: false,
                });
                continue;
            }
            owner_of.insert(img.sha256.clone(), key_id.clone());
            let entry = base.working.entry(key_id.clone()).or_insert_with(|| {
                (
                    StaffRecord {
                        id: key_id.clone(),
                        name: person.name.clone().unwrap_or_else(|| key_id.clone()),
                        role: person.role.clone(),
                        enrolled: now.clone(),
                        images: Vec::new(),
                    },
                    Vec::new(),
                )
            });
            entry.0.images.push(ImageRecord {
                sha256: img.sha256,
                source: Path::new(&img.source)
                    .file_name()
                    .map_or_else(|| img.source.clone(), |n| n.to_string_lossy().into_owned()),
                enrolled: now.clone(),
            });
            entry.1.push(StoredCrop::from_normalised_face(&img.face));
            count += 1;
        }
        if let Some((rec, _)) = base.working.get_mut(&key_id) {
            if let Some(n) = &person.name {
                rec.name = n.clone();
            }
            if let Some(r) = &person.role {
                rec.role = Some(r.clone());
            }
            if count > 0 {
                added.push(AddedImages {
                    staff_id: person.id.clone(),
                    added: count,
                    total: rec.images.len(),
                    new_person,
                });
            }
        }
    }
    if added.is_empty() {
        return unchanged(current.as_ref(), skipped, base.target_fmr);
    }
    let target_fmr = options.target_fmr.unwrap_or(base.target_fmr);
    let key_hint = options.key_hint.clone().or(base.key_hint.take());
    let version = guard.next_version()?;
    let built = rebuild(
        &base.working,
        &Header {
            mode: base.mode,
            created: &base.created,
            key_hint,
            version,
            target_fmr,
        },
        &options.subspace,
    )?;
    guard.commit(version, &built.files, key)?;
    Ok(built.report(version, added, None, skipped))
}

/// Removes one person from the gallery at `root`, refits, recalibrates and commits.
pub fn remove(
    root: &Path,
    key: &Key,
    id: &StaffId,
    options: &EnrolOptions,
) -> Result<ChangeReport> {
    change_existing(root, key, options, |working| {
        if working.remove(id.as_str()).is_none() {
            return Err(Error::NotEnrolled {
                path: root.to_path_buf(),
                staff_id: id.to_string(),
            });
        }
        Ok(Some(id.clone()))
    })
}

/// Refits the model and recalibrates the threshold of the gallery at `root` from its stored
/// crops (with this build's features), and commits.
pub fn refit(root: &Path, key: &Key, options: &EnrolOptions) -> Result<ChangeReport> {
    change_existing(root, key, options, |_| Ok(None))
}

fn change_existing(
    root: &Path,
    key: &Key,
    options: &EnrolOptions,
    edit: impl FnOnce(&mut Working) -> Result<Option<StaffId>>,
) -> Result<ChangeReport> {
    if let Some(f) = options.target_fmr {
        check_fmr(f)?;
    }
    let store = Store::new(root);
    let guard = store.lock()?;
    let snap = guard.read(key)?.ok_or_else(|| store.not_a_gallery())?;
    let current = Gallery::from_snapshot(&store, snap)?;
    let mut base = load_base(Some(&current), current.acquisition())?;
    let removed = edit(&mut base.working)?;
    let version = guard.next_version()?;
    let built = rebuild(
        &base.working,
        &Header {
            mode: base.mode,
            created: &base.created,
            key_hint: options.key_hint.clone().or(base.key_hint.take()),
            version,
            target_fmr: options.target_fmr.unwrap_or(base.target_fmr),
        },
        &options.subspace,
    )?;
    guard.commit(version, &built.files, key)?;
    Ok(built.report(version, Vec::new(), removed, Vec::new()))
}

fn unchanged(
    current: Option<&Gallery>,
    skipped: Vec<SkippedImage>,
    target_fmr: f64,
) -> Result<ChangeReport> {
    let (version, staff, images, thresholds, model) = match current {
        Some(g) => (
            g.version(),
            g.manifest().staff.len(),
            g.index().len(),
            g.thresholds().clone(),
            g.manifest().model.clone(),
        ),
        None => (
            0,
            0,
            0,
            calibrate::choose_threshold(&Default::default(), target_fmr),
            None,
        ),
    };
    Ok(ChangeReport {
        gallery_version: version,
        changed: false,
        added: Vec::new(),
        removed: None,
        skipped,
        staff,
        images,
        thresholds,
        model,
        note: None,
    })
}

struct Header<'a> {
    mode: AcquisitionMode,
    created: &'a str,
    key_hint: Option<String>,
    version: u64,
    target_fmr: f64,
}

struct Built {
    files: BTreeMap<String, Vec<u8>>,
    thresholds: Thresholds,
    model: Option<ModelInfo>,
    note: Option<String>,
    staff: usize,
    images: usize,
}

impl Built {
    fn report(
        self,
        version: u64,
        added: Vec<AddedImages>,
        removed: Option<StaffId>,
        skipped: Vec<SkippedImage>,
    ) -> ChangeReport {
        ChangeReport {
            gallery_version: version,
            changed: true,
            added,
            removed,
            skipped,
            staff: self.staff,
            images: self.images,
            thresholds: self.thresholds,
            model: self.model,
            note: self.note,
        }
    }
}

/// Fits the model on every stored crop, makes the templates, calibrates, and lays out all
/// files of the new version (the manifest listing the SHA-256 of the others).
fn rebuild(working: &Working, header: &Header<'_>, subspace: &SubspaceOptions) -> Result<Built> {
    let mut ids = Vec::with_capacity(working.len());
    let mut samples = Vec::new();
    let mut extra = Vec::new();
    let mut people = Vec::new();
    let mut crop_dims = None;
    for (p, (id, (_, crops))) in working.iter().enumerate() {
        ids.push(StaffId::new(id.as_str())?);
        for c in crops {
            let face = c.to_normalised_face();
            crop_dims.get_or_insert(face.crop.dims());
            let mut all = enrolment_features(&face, &AugmentOptions::default()).into_iter();
            // enrolment_features always gives the face's own vector first
            samples.push(all.next().unwrap_or_default());
            extra.push(all.collect::<Vec<_>>());
            people.push(p);
        }
    }
    // One projection per feature channel (orientation, LBP), cosines averaged.
    let mut subspace = subspace.clone();
    if let Some((w, h)) = crop_dims {
        subspace.channels = fit_channels(w, h);
    }
    let subspace = &subspace;
    if samples.len() == 1 {
        return Err(Error::TooFew {
            what: "enrolled images in the gallery (for the model)",
            needed: 2,
            got: samples.len(),
        });
    }
    let mut files = BTreeMap::new();
    let (model_info, templates, dim, note, thresholds) = if samples.is_empty() {
        let t = calibrate::choose_threshold(&Default::default(), header.target_fmr);
        (None, Vec::new(), 0, None, t)
    } else {
        // The model is fitted on the mirrored and shifted copies too; the templates are
        // the enrolled images only (one per image, as the manifest lists them).
        let mut fit_x = Vec::with_capacity(samples.len() * 6);
        let mut fit_y = Vec::with_capacity(samples.len() * 6);
        for ((x, e), &p) in samples.iter().zip(&extra).zip(&people) {
            for v in std::iter::once(x).chain(e) {
                fit_x.push(v.clone());
                fit_y.push(p);
            }
        }
        let model = SubspaceModel::fit(&fit_x, &fit_y, subspace)?;
        let mut templates = Vec::with_capacity(samples.len());
        for (x, &p) in samples.iter().zip(&people) {
            templates.push(StoredTemplate {
                staff_id: ids[p].to_string(),
                vector: model.project(x)?,
            });
        }
        let scores = calibrate::cross_validated_scores(&samples, &extra, &people, &ids, subspace)?;
        let thresholds = calibrate::choose_threshold(&scores, header.target_fmr);
        let info = ModelInfo {
            projection: match model.projection() {
                Projection::Pca => "pca".into(),
                Projection::PcaLda => "pca-lda".into(),
            },
            whitening: match model.whitening() {
                Whitening::None => "none".into(),
                Whitening::Whiten => "whiten".into(),
            },
            regularisation: subspace.regularisation,
            input_dim: model.input_dim(),
            output_dim: model.output_dim(),
            feature_version: FEATURE_VERSION,
            samples: samples.len(),
            classes: ids.len(),
        };
        let note = model.fallback().map(|f| f.to_string());
        files.insert(manifest::MODEL_FILE.to_string(), model.to_bytes());
        let dim = model.output_dim();
        (Some(info), templates, dim, note, thresholds)
    };
    files.insert(
        manifest::TEMPLATES_FILE.to_string(),
        codec::encode_templates(&templates, dim)?,
    );
    files.insert(manifest::THRESHOLDS_FILE.to_string(), thresholds.to_json());
    let mut staff = Vec::with_capacity(working.len());
    for (id, (rec, crops)) in working {
        files.insert(manifest::crops_file(id), codec::encode_crops(crops));
        staff.push(rec.clone());
    }
    let images = samples.len();
    let manifest = Manifest {
        format: FORMAT.into(),
        format_version: FORMAT_VERSION,
        gallery_version: header.version,
        created: header.created.to_string(),
        updated: now_rfc3339(),
        acquisition: header.mode,
        key_hint: header.key_hint.clone(),
        model: model_info.clone(),
        staff,
        files: files
            .iter()
            .map(|(name, bytes)| (name.clone(), sha256_hex(bytes)))
            .collect(),
    };
    files.insert(manifest::MANIFEST_FILE.to_string(), manifest.to_json());
    Ok(Built {
        files,
        thresholds,
        model: model_info,
        note,
        staff: working.len(),
        images,
    })
}

/// The projections a gallery fits for face crops of `width × height`: one PCA→LDA per
/// feature channel (edge orientation, LBP), with the channels' fusion weights.
pub fn fit_channels(width: usize, height: usize) -> Vec<ChannelSpec> {
    feature_layout(width, height, &FeatureOptions::default())
        .channels()
        .into_iter()
        .map(|c| ChannelSpec {
            len: c.len,
            weight: c.weight,
        })
        .collect()
}
