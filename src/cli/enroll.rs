//! `wavegate enroll`: adds staff (or more images of them) to a gallery, refits the model and
//! recalibrates the threshold.

use super::out::{errln, outln};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::progress::Progress;
use anyhow::Context;

use wavegate::face::{FacePipeline, PipelineOptions};
use wavegate::gallery::{self as gallery, ChangeReport, PersonEnrolment, Prepared, SkippedImage};
use wavegate::gallery::{AcquisitionMode, EnrolOptions, EnrolSummary, ThresholdSource, Thresholds};
use wavegate::imageio::Limits;
use wavegate::matcher::StaffId;

use super::verify::{StateArg, resolve_key};

/// Arguments of `wavegate enroll`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Gallery directory (created on first enrolment).
    #[arg(long, value_name = "DIR")]
    pub gallery: PathBuf,
    /// Staff id of the person enrolled: 1-64 characters of A-Z a-z 0-9 . _ -.
    #[arg(
        long,
        value_name = "ID",
        required_unless_present = "from_dir",
        conflicts_with = "from_dir"
    )]
    pub id: Option<String>,
    /// Display name (default: the id; kept when adding images).
    #[arg(long, value_name = "NAME", conflicts_with = "from_dir")]
    pub name: Option<String>,
    /// Role, e.g. "security" (with --from-dir: the role of everyone enrolled).
    #[arg(long, value_name = "ROLE")]
    pub role: Option<String>,
    /// Images are pre-cropped faces (AT&T-like): no face detection. Fixed when the gallery is
    /// created; later enrolments and all probes use the gallery's mode.
    #[arg(long)]
    pub cropped: bool,
    /// Enrol one person per subfolder of ROOT (subfolder name = staff id = name).
    #[arg(long, value_name = "ROOT")]
    pub from_dir: Option<PathBuf>,
    /// Target false-match rate of the threshold (default 1e-3 for a new gallery; an existing
    /// gallery keeps its target unless given).
    #[arg(long, value_name = "RATE")]
    pub fmr: Option<f64>,
    /// File holding the gallery key (default: the WAVEGATE_KEY environment variable).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// Text shown when a command finds no key (e.g. for a demo gallery); never put a real key here.
    #[arg(long, value_name = "TEXT")]
    pub key_hint: Option<String>,
    #[command(flatten)]
    pub state: StateArg,
    /// Image files of the person (with --id).
    #[arg(
        value_name = "IMAGE",
        required_unless_present = "from_dir",
        conflicts_with = "from_dir"
    )]
    pub images: Vec<PathBuf>,
}

/// Image files directly in `dir`, in natural order (`2.pgm` before `10.pgm`).
fn images_in(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).with_context(|| format!("{}", dir.display()))? {
        let path = entry.with_context(|| format!("{}", dir.display()))?.path();
        if path.is_file() && wavegate::imageio::has_image_extension(&path) {
            files.push(path);
        }
    }
    files.sort_by_key(|p| natural_key(p));
    Ok(files)
}

fn natural_key(p: &Path) -> (u64, String) {
    let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let num = stem.parse::<u64>().unwrap_or(u64::MAX);
    (num, p.display().to_string())
}

/// One person to enrol before the images are processed.
struct PersonFiles {
    id: StaffId,
    name: Option<String>,
    images: Vec<PathBuf>,
}

/// The people to enrol.
fn people(args: &Args) -> anyhow::Result<Vec<PersonFiles>> {
    if let Some(root) = &args.from_dir {
        let mut dirs = Vec::new();
        for entry in std::fs::read_dir(root).with_context(|| format!("{}", root.display()))? {
            let path = entry.with_context(|| format!("{}", root.display()))?.path();
            if path.is_dir() {
                dirs.push(path);
            }
        }
        dirs.sort_by_key(|p| {
            let name = p
                .file_name()
                .and_then(|s| s.to_str())
                .unwrap_or("")
                .to_string();
            let digits: String = name.chars().filter(char::is_ascii_digit).collect();
            (
                name.trim_end_matches(|c: char| c.is_ascii_digit())
                    .to_string(),
                digits.parse::<u64>().unwrap_or(0),
                name,
            )
        });
        let mut out = Vec::new();
        for dir in dirs {
            let name = dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let id = StaffId::new(name.as_str()).with_context(|| {
                format!("{}: folder name is not a valid staff id", dir.display())
            })?;
            let images = images_in(&dir)?;
            if images.is_empty() {
                errln!("wavegate: note: {}: no image files, skipped", dir.display());
                continue;
            }
            out.push(PersonFiles {
                id,
                name: None,
                images,
            });
        }
        if out.is_empty() {
            anyhow::bail!("{}: no subfolder with image files to enrol", root.display());
        }
        Ok(out)
    } else {
        // clap makes --id required without --from-dir.
        let id = args
            .id
            .as_deref()
            .context("--id is required without --from-dir")?;
        Ok(vec![PersonFiles {
            id: StaffId::new(id)?,
            name: args.name.clone(),
            images: args.images.clone(),
        }])
    }
}

pub(super) fn threshold_text(t: &Thresholds) -> String {
    let measured = match (t.measured_fmr, t.measured_fnmr) {
        (Some(f), Some(n)) => format!("; cross-validated FMR {f:.4}, FNMR {n:.4}"),
        (Some(f), None) => format!("; cross-validated FMR {f:.4}"),
        _ => String::new(),
    };
    match t.source {
        ThresholdSource::Calibrated => format!(
            "threshold {:.4}, calibrated at FMR {} from {} impostor and {} genuine scores ({} folds){measured}",
            t.threshold, t.target_fmr, t.impostor_scores, t.genuine_scores, t.folds
        ),
        ThresholdSource::ConservativeDefault => format!(
            "threshold {:.4}, conservative default: {}{measured}",
            t.threshold,
            t.reason.as_deref().unwrap_or("too few impostor scores")
        ),
    }
}

pub(super) fn print_report(report: &ChangeReport) -> anyhow::Result<()> {
    if let Some(note) = &report.note {
        outln!("note: {note}");
    }
    outln!(
        "gallery version {}: {} staff, {} images; {}",
        report.gallery_version,
        report.staff,
        report.images,
        threshold_text(&report.thresholds)
    );
    if let Some(w) = report.thresholds.warning() {
        outln!("warning: {w}");
    }
    Ok(())
}

/// Largest side of an image that looks like a face crop rather than a camera frame.
const CROP_LIKE_MAX_SIDE: u32 = 256;

/// For a frame-mode gallery where no image had a face: the face sizes searched, and
/// `--cropped` when every image is small like a face crop.
fn crop_hint(
    mode: AcquisitionMode,
    skipped: &[SkippedImage],
    total: usize,
    images: &[PathBuf],
) -> Option<String> {
    let failures = skipped.iter().filter(|s| s.failure_to_enrol).count();
    if mode != AcquisitionMode::Frame || total == 0 || failures < total {
        return None;
    }
    let d = wavegate::face::PipelineOptions::default().detect;
    let upper = if d.max_face == wavegate::face::DetectOptions::WHOLE_FRAME {
        "the whole frame".to_string()
    } else {
        format!("{} px", d.max_face)
    };
    let searched = format!(
        "no face found in any image; faces from {} px up to {upper} were searched in whole frames",
        d.min_face
    );
    let crop_like = images
        .iter()
        .all(|p| image::image_dimensions(p).is_ok_and(|(w, h)| w.max(h) <= CROP_LIKE_MAX_SIDE));
    Some(if crop_like {
        format!(
            "{searched}; every image is at most {CROP_LIKE_MAX_SIDE} px a side, like a face \
             crop: for pre-cropped faces enrol into a new gallery with --cropped"
        )
    } else {
        searched
    })
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let people = people(&args)?;
    let key = resolve_key(args.key_file.as_deref(), &args.gallery)?;
    args.state.check_existing(&args.gallery, &key)?;
    let mode = match wavegate::gallery::peek_acquisition(&args.gallery)? {
        Some(AcquisitionMode::Frame) if args.cropped => anyhow::bail!(
            "{}: the gallery is in frame mode (faces are detected); --cropped does not apply",
            args.gallery.display()
        ),
        Some(m) => m,
        None if args.cropped => AcquisitionMode::Cropped,
        None => AcquisitionMode::Frame,
    };
    let total: usize = people.iter().map(|p| p.images.len()).sum();
    let all_images: Vec<PathBuf> = people.iter().flat_map(|p| p.images.clone()).collect();
    let bar = Progress::new(total as u64, "enroll", "images");
    let mut pipeline = FacePipeline::new(PipelineOptions::default())?;
    let limits = Limits::default();
    let mut skipped: Vec<SkippedImage> = Vec::new();
    let mut enrolments = Vec::with_capacity(people.len());
    for PersonFiles { id, name, images } in people {
        bar.set_message(id.as_str());
        let mut accepted = Vec::new();
        for path in images {
            match gallery::prepare_image(&mut pipeline, &path, mode, &limits)? {
                Prepared::Accepted(a) => accepted.push(a),
                Prepared::Skipped(s) => {
                    if !json {
                        bar.suspend(|| errln!("skipped {}: {}", s.image, s.reason));
                    }
                    skipped.push(s);
                }
            }
            bar.inc(1);
        }
        enrolments.push(PersonEnrolment {
            id,
            name,
            role: args.role.clone(),
            images: accepted,
        });
    }
    bar.finish();
    let options = EnrolOptions {
        target_fmr: args.fmr,
        key_hint: args.key_hint.clone(),
        ..EnrolOptions::default()
    };
    let report = gallery::enrol(&args.gallery, &key, mode, enrolments, &options)?;
    if report.changed {
        args.state.record(&args.gallery, report.gallery_version)?;
    }
    if !json {
        for s in &report.skipped {
            errln!("skipped {}: {}", s.image, s.reason);
        }
    }
    let hint = crop_hint(mode, &skipped, total, &all_images);
    let summary = EnrolSummary::new(report.clone(), skipped, total, hint);
    if json {
        outln!("{}", serde_json::to_string(&summary)?);
    } else {
        for a in &summary.enrolled {
            outln!(
                "enrolled {}: {} image(s) added, {} in all{}",
                a.staff_id,
                a.added,
                a.total,
                if a.new_person { " (new)" } else { "" }
            );
        }
        outln!(
            "failures to enrol (no usable face): {} of {total} image(s)",
            summary.failures_to_enrol
        );
        if let Some(h) = &summary.hint {
            outln!("hint: {h}");
        }
        if report.changed {
            print_report(&report)?;
        } else {
            outln!("nothing enrolled; the gallery is unchanged");
        }
    }
    Ok(if report.changed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
