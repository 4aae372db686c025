//! `wavegate verify`: checks a claimed identity against the gallery (exit 0 accepted, 1 rejected, 2 error).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use serde_json::json;
use wavegate::face::{FaceBox, PipelineOptions};
use wavegate::gallery::audit::{self, AUDIT_FILE, AuditRecord};
use wavegate::gallery::clock::now_rfc3339;
use wavegate::gallery::enrol::read_image;
use wavegate::gallery::integrity::Key;
use wavegate::gallery::{Checkpoint, Gallery, VerifyDecision};
use wavegate::imageio::Limits;
use wavegate::matcher::StaffId;

/// Arguments of `wavegate verify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Gallery directory.
    #[arg(long, value_name = "DIR")]
    pub gallery: PathBuf,
    /// The staff id the person claims to be.
    #[arg(long, value_name = "ID")]
    pub claim: String,
    /// The probe image (a camera frame, or a face crop for a cropped-mode gallery).
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// File holding the gallery key (default: the WAVEGATE_KEY environment variable).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// Audit log to append the decision to (default: DIR/audit.log).
    #[arg(long, value_name = "FILE")]
    pub audit: Option<PathBuf>,
}

/// Resolves the gallery key, adding the gallery's key hint to the error when there is none.
pub(super) fn resolve_key(key_file: Option<&Path>, gallery: &Path) -> anyhow::Result<Key> {
    Key::resolve(key_file).map_err(|e| match wavegate::gallery::peek_key_hint(gallery) {
        Some(hint) => anyhow::anyhow!("{e} ({hint})"),
        None => anyhow::Error::new(e),
    })
}

/// The face box as the JSON objects show it.
pub(super) fn face_json(face: Option<&FaceBox>) -> serde_json::Value {
    match face {
        Some(f) => json!({"x": f.x, "y": f.y, "width": f.width, "height": f.height}),
        None => serde_json::Value::Null,
    }
}

/// Human text for the face used.
pub(super) fn face_text(face: Option<&FaceBox>, faces_found: usize) -> String {
    match face {
        Some(f) => format!(
            "face at {},{} {}x{}{}",
            f.x,
            f.y,
            f.width,
            f.height,
            if faces_found > 1 {
                format!(" (largest of {faces_found} faces)")
            } else {
                String::new()
            }
        ),
        None => "no face".into(),
    }
}

/// Appends the audit record, to `audit` or DIR/audit.log.
pub(super) fn write_audit(
    audit: Option<&Path>,
    gallery: &Path,
    record: &AuditRecord,
) -> anyhow::Result<()> {
    let path = audit.map_or_else(|| gallery.join(AUDIT_FILE), Path::to_path_buf);
    audit::append(&path, record).context("cannot write the audit log")
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let claim = StaffId::new(args.claim.as_str())?;
    let key = resolve_key(args.key_file.as_deref(), &args.gallery)?;
    let gallery = Gallery::open(&args.gallery, &key)?;
    let image = read_image(&args.image, &Limits::default())?;
    let version = gallery.version();
    let mut checkpoint = Checkpoint::new(gallery, PipelineOptions::default())?;
    let out = checkpoint.verify(&image.grey, &claim)?;
    let name = checkpoint.gallery().staff(&claim).map(|s| s.name.clone());
    let decision = match out.decision {
        VerifyDecision::Accepted => "accepted",
        VerifyDecision::Rejected => "rejected",
    };
    let reason = out.reason.map(|r| r.to_string());
    write_audit(
        args.audit.as_deref(),
        &args.gallery,
        &AuditRecord {
            time: now_rfc3339(),
            command: "verify".into(),
            claim: Some(claim.to_string()),
            decision: decision.into(),
            score: out.score,
            threshold: out.threshold,
            identified: None,
            reason: reason.clone(),
            image_sha256: image.sha256.clone(),
            image: args.image.display().to_string(),
            gallery_version: version,
        },
    )?;
    if json {
        println!(
            "{}",
            json!({
                "decision": decision,
                "claim": claim,
                "name": name,
                "score": out.score,
                "threshold": out.threshold,
                "reason": reason,
                "face": face_json(out.face.as_ref()),
                "faces_found": out.faces_found,
                "gallery_version": version,
                "image_sha256": image.sha256,
            })
        );
    } else {
        let who = match &name {
            Some(n) if n != claim.as_str() => format!("{claim} ({n})"),
            _ => claim.to_string(),
        };
        let face = face_text(out.face.as_ref(), out.faces_found);
        match (out.decision, out.score) {
            (VerifyDecision::Accepted, Some(s)) => println!(
                "accepted: {who}: score {s:.4} >= threshold {:.4}; {face}",
                out.threshold
            ),
            (_, Some(s)) => println!(
                "rejected: claim {who}: score {s:.4} < threshold {:.4}; {face}",
                out.threshold
            ),
            (_, None) => println!(
                "rejected: claim {who}: {}; {face}",
                reason.as_deref().unwrap_or("rejected")
            ),
        }
    }
    Ok(match out.decision {
        VerifyDecision::Accepted => ExitCode::SUCCESS,
        VerifyDecision::Rejected => ExitCode::from(1),
    })
}
