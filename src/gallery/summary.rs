//! What the gallery commands report, as typed documents (`--json` prints them): the staff
//! list, the overview of one version (or one person), the full check and an enrolment.

use serde::Serialize;

use crate::SCHEMA_VERSION;
use crate::error::{Error, Result};
use crate::gallery::{
    AcquisitionMode, AddedImages, ChangeReport, CheckReport, Gallery, ModelInfo, SkippedImage,
    StaffRecord, Thresholds,
};
use crate::matcher::StaffId;

/// One enrolled person in a [`StaffListing`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StaffEntry {
    /// The staff id.
    pub staff_id: String,
    /// The person's name.
    pub name: String,
    /// The person's role, if one was given.
    pub role: Option<String>,
    /// Enrolled images.
    pub images: usize,
    /// When the person was first enrolled (RFC 3339).
    pub enrolled: String,
}

/// The people of a gallery version, in natural id order (s1, s2, s10).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StaffListing {
    /// Version of this document's shape ([`SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The live version.
    pub gallery_version: u64,
    /// Whole frames or face crops.
    pub acquisition: AcquisitionMode,
    /// The staff, in natural id order.
    pub staff: Vec<StaffEntry>,
}

impl StaffListing {
    /// The listing of `gallery`.
    pub fn of(gallery: &Gallery) -> StaffListing {
        let m = gallery.manifest();
        let mut staff: Vec<&StaffRecord> = m.staff.iter().collect();
        staff.sort_by(|a, b| natural_cmp(&a.id, &b.id));
        StaffListing {
            schema_version: SCHEMA_VERSION,
            gallery_version: gallery.version(),
            acquisition: m.acquisition,
            staff: staff
                .into_iter()
                .map(|s| StaffEntry {
                    staff_id: s.id.clone(),
                    name: s.name.clone(),
                    role: s.role.clone(),
                    images: s.images.len(),
                    enrolled: s.enrolled.clone(),
                })
                .collect(),
        }
    }
}

/// A gallery version at a glance, and one person's record when asked.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GalleryOverview {
    /// Version of this document's shape ([`SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// The live version.
    pub gallery_version: u64,
    /// Whole frames or face crops.
    pub acquisition: AcquisitionMode,
    /// When the gallery was created (RFC 3339).
    pub created: String,
    /// When this version was written (RFC 3339).
    pub updated: String,
    /// The fitted model, absent while nobody is enrolled.
    pub model: Option<ModelInfo>,
    /// Enrolled people.
    pub staff_count: usize,
    /// The person asked about.
    pub staff: Option<StaffRecord>,
    /// The thresholds in force.
    pub thresholds: Thresholds,
    /// Why the threshold is not usable as calibrated, if it is not.
    pub warning: Option<String>,
}

impl GalleryOverview {
    /// The overview of `gallery`, with the record of `person` ([`Error::NotEnrolled`] when
    /// that id is not enrolled).
    pub fn of(gallery: &Gallery, person: Option<&StaffId>) -> Result<GalleryOverview> {
        let m = gallery.manifest();
        let staff = match person {
            None => None,
            Some(id) => Some(
                gallery
                    .staff(id)
                    .cloned()
                    .ok_or_else(|| Error::NotEnrolled {
                        path: gallery.root().to_path_buf(),
                        staff_id: id.to_string(),
                    })?,
            ),
        };
        Ok(GalleryOverview {
            schema_version: SCHEMA_VERSION,
            gallery_version: gallery.version(),
            acquisition: m.acquisition,
            created: m.created.clone(),
            updated: m.updated.clone(),
            model: m.model.clone(),
            staff_count: m.staff.len(),
            staff,
            thresholds: gallery.thresholds().clone(),
            warning: gallery.thresholds().warning(),
        })
    }
}

/// The outcome of a full check ([`crate::gallery::check`]) that passed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckSummary {
    /// Version of this document's shape ([`SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// Always true: a failed check is an error, not a summary.
    pub ok: bool,
    /// What was checked.
    #[serde(flatten)]
    pub report: CheckReport,
    /// Why the threshold is not usable as calibrated, if it is not.
    pub warning: Option<String>,
}

impl CheckSummary {
    /// The summary of a passed check, with the threshold warning of the version checked.
    pub fn new(report: CheckReport, warning: Option<String>) -> CheckSummary {
        CheckSummary {
            schema_version: SCHEMA_VERSION,
            ok: true,
            report,
            warning,
        }
    }
}

/// What an enrolment did, with the images refused before it (no usable face).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EnrolSummary {
    /// Version of this document's shape ([`SCHEMA_VERSION`]).
    pub schema_version: u32,
    /// Whether a new version was committed.
    pub changed: bool,
    /// The live version after the enrolment.
    pub gallery_version: u64,
    /// Images added, per person.
    pub enrolled: Vec<AddedImages>,
    /// Every image not enrolled, and why.
    pub skipped: Vec<SkippedImage>,
    /// Images refused because no usable face was found in them.
    pub failures_to_enrol: usize,
    /// Images given.
    pub images_given: usize,
    /// People in the gallery after the enrolment.
    pub staff: usize,
    /// Enrolled images in all.
    pub images: usize,
    /// The thresholds in force after the enrolment.
    pub thresholds: Thresholds,
    /// The model in force after the enrolment.
    pub model: Option<ModelInfo>,
    /// A note on the fit (e.g. LDA fell back to PCA), if any.
    pub note: Option<String>,
    /// Advice when the images look like another acquisition mode, if any.
    pub hint: Option<String>,
    /// Why the threshold is not usable as calibrated, if it is not.
    pub warning: Option<String>,
}

impl EnrolSummary {
    /// The summary of `report`; `refused` are the images refused before the enrolment (they
    /// come first in `skipped`).
    pub fn new(
        report: ChangeReport,
        mut refused: Vec<SkippedImage>,
        images_given: usize,
        hint: Option<String>,
    ) -> EnrolSummary {
        let failures_to_enrol = refused.iter().filter(|s| s.failure_to_enrol).count();
        let warning = report.thresholds.warning();
        refused.extend(report.skipped);
        EnrolSummary {
            schema_version: SCHEMA_VERSION,
            changed: report.changed,
            gallery_version: report.gallery_version,
            enrolled: report.added,
            skipped: refused,
            failures_to_enrol,
            images_given,
            staff: report.staff,
            images: report.images,
            thresholds: report.thresholds,
            model: report.model,
            note: report.note,
            hint,
            warning,
        }
    }
}

/// Compares ids with runs of digits compared as numbers ("s2" < "s10"), the order of
/// [`StaffListing`].
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    fn parts(s: &str) -> Vec<(bool, &str)> {
        let mut out = Vec::new();
        let mut start = 0;
        let bytes = s.as_bytes();
        for i in 1..=bytes.len() {
            if i == bytes.len() || bytes[i].is_ascii_digit() != bytes[start].is_ascii_digit() {
                out.push((bytes[start].is_ascii_digit(), &s[start..i]));
                start = i;
            }
        }
        out
    }
    let (pa, pb) = (parts(a), parts(b));
    for (x, y) in pa.iter().zip(&pb) {
        let o = match (x, y) {
            ((true, x), (true, y)) => {
                let (tx, ty) = (x.trim_start_matches('0'), y.trim_start_matches('0'));
                tx.len()
                    .cmp(&ty.len())
                    .then_with(|| tx.cmp(ty))
                    .then_with(|| x.len().cmp(&y.len()))
            }
            ((_, x), (_, y)) => x.cmp(y),
        };
        if o.is_ne() {
            return o;
        }
    }
    pa.len().cmp(&pb.len()).then_with(|| a.cmp(b))
}

#[cfg(test)]
mod tests {
    use super::natural_cmp;

    #[test]
    fn ids_sort_naturally() {
        let mut ids = vec!["s10", "s2", "s1", "a", "s02", "s1b", "s1a", "b7", "b10", ""];
        ids.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            ids,
            ["", "a", "b7", "b10", "s1", "s1a", "s1b", "s2", "s02", "s10"]
        );
    }
}
