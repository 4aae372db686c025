//! `wavegate identify`: finds who is in the image among enrolled staff (exit 0 identified, 1 unknown, 2 error).

use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;

use serde_json::json;
use wavegate::face::PipelineOptions;
use wavegate::gallery::audit::AuditRecord;
use wavegate::gallery::clock::now_rfc3339;
use wavegate::gallery::enrol::read_image;
use wavegate::gallery::{Checkpoint, Gallery, IdentifyDecision};
use wavegate::imageio::Limits;

use super::verify::{face_json, face_text, resolve_key, write_audit};

/// Arguments of `wavegate identify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Gallery directory.
    #[arg(long, value_name = "DIR")]
    pub gallery: PathBuf,
    /// The probe image (a camera frame, or a face crop for a cropped-mode gallery).
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// Most candidates listed.
    #[arg(long, value_name = "K", default_value = "5")]
    pub top: NonZeroUsize,
    /// File holding the gallery key (default: the WAVEGATE_KEY environment variable).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// Audit log to append the decision to (default: DIR/audit.log).
    #[arg(long, value_name = "FILE")]
    pub audit: Option<PathBuf>,
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let key = resolve_key(args.key_file.as_deref(), &args.gallery)?;
    let gallery = Gallery::open(&args.gallery, &key)?;
    let image = read_image(&args.image, &Limits::default())?;
    let version = gallery.version();
    let mut checkpoint = Checkpoint::new(gallery, PipelineOptions::default())?;
    let out = checkpoint.identify(&image.grey, args.top)?;
    let decision = match out.decision {
        IdentifyDecision::Identified => "identified",
        IdentifyDecision::Unknown => "unknown",
    };
    let reason = out.reason.map(|r| r.to_string());
    write_audit(
        args.audit.as_deref(),
        &args.gallery,
        &AuditRecord {
            time: now_rfc3339(),
            command: "identify".into(),
            claim: None,
            decision: decision.into(),
            score: out.best.as_ref().map(|b| b.score),
            threshold: out.threshold,
            identified: out.candidates.first().map(|c| c.staff_id.to_string()),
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
                "candidates": out.candidates,
                "threshold": out.threshold,
                "reason": reason,
                "best": out.best,
                "face": face_json(out.face.as_ref()),
                "faces_found": out.faces_found,
                "gallery_version": version,
                "image_sha256": image.sha256,
            })
        );
    } else {
        let face = face_text(out.face.as_ref(), out.faces_found);
        match out.decision {
            IdentifyDecision::Identified => {
                println!(
                    "identified: {} candidate(s) at or above threshold {:.4}; {face}",
                    out.candidates.len(),
                    out.threshold
                );
                for (i, c) in out.candidates.iter().enumerate() {
                    println!(
                        "  {}. {} ({}) score {:.4}",
                        i + 1,
                        c.staff_id,
                        c.name,
                        c.score
                    );
                }
            }
            IdentifyDecision::Unknown => {
                let closest = out.best.as_ref().map_or(String::new(), |b| {
                    format!(" (closest: {}, score {:.4})", b.staff_id, b.score)
                });
                println!(
                    "unknown: {}{closest}, threshold {:.4}; {face}",
                    reason.as_deref().unwrap_or("nobody matches"),
                    out.threshold
                );
            }
        }
    }
    Ok(match out.decision {
        IdentifyDecision::Identified => ExitCode::SUCCESS,
        IdentifyDecision::Unknown => ExitCode::from(1),
    })
}
