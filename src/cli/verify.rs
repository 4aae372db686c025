//! `wavegate verify`: checks a claimed identity against the gallery (exit 0 accepted, 1 rejected, 2 error).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use wavegate::face::FaceBox;
use wavegate::gallery::{
    AuditLog, Checkpoint, CheckpointOptions, Gallery, Key, VerifyDecision, read_image,
};
use wavegate::imageio::Limits;
use wavegate::matcher::StaffId;
use wavegate::{Error, KeyError};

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

/// Resolves the gallery key, adding the command-line hint and the gallery's key hint to the
/// error when there is none.
pub(super) fn resolve_key(key_file: Option<&Path>, gallery: &Path) -> anyhow::Result<Key> {
    Key::resolve(key_file).map_err(|e| {
        let flag = match &e {
            Error::Key(KeyError::Missing { .. }) => " (or pass --key-file FILE)",
            _ => "",
        };
        match wavegate::gallery::peek_key_hint(gallery) {
            Some(hint) => anyhow::anyhow!("{e}{flag} ({hint})"),
            None if flag.is_empty() => anyhow::Error::new(e),
            None => anyhow::anyhow!("{e}{flag}"),
        }
    })
}

/// The checkpoint options for the audit log flag.
pub(super) fn checkpoint_options(audit: Option<&Path>) -> CheckpointOptions {
    CheckpointOptions {
        audit_log: audit.map_or(AuditLog::InGallery, |p| AuditLog::File(p.to_path_buf())),
        ..CheckpointOptions::default()
    }
}

/// Prints one JSON document on stdout; a closed pipe is not a panic.
pub(super) fn print_json(value: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    serde_json::to_writer(&mut out, value)?;
    writeln!(out)?;
    Ok(())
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

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let claim = StaffId::new(args.claim.as_str())?;
    let key = resolve_key(args.key_file.as_deref(), &args.gallery)?;
    let gallery = Gallery::open(&args.gallery, &key)?;
    let image = read_image(&args.image, &Limits::default())?;
    let mut checkpoint = Checkpoint::new(gallery, checkpoint_options(args.audit.as_deref()))?;
    let out = checkpoint.verify(&image.probe(), &claim)?;
    if json {
        print_json(&out)?;
    } else {
        let who = match &out.name {
            Some(n) if n != claim.as_str() => format!("{claim} ({n})"),
            _ => claim.to_string(),
        };
        let face = face_text(out.face.as_ref(), out.faces_found);
        let reason = out.reason.map(|r| r.to_string());
        let mut stdout = std::io::stdout().lock();
        match (out.decision, out.score) {
            (VerifyDecision::Accepted, Some(s)) => writeln!(
                stdout,
                "accepted: {who}: score {s:.4} >= threshold {:.4}; {face}",
                out.threshold
            )?,
            (_, Some(s)) => writeln!(
                stdout,
                "rejected: claim {who}: score {s:.4} < threshold {:.4}; {face}",
                out.threshold
            )?,
            (_, None) => writeln!(
                stdout,
                "rejected: claim {who}: {}; {face}",
                reason.as_deref().unwrap_or("rejected")
            )?,
        }
    }
    Ok(match out.decision {
        VerifyDecision::Accepted => ExitCode::SUCCESS,
        VerifyDecision::Rejected => ExitCode::from(1),
    })
}
