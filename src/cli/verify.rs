//! `wavegate verify`: checks a claimed identity against the gallery (exit 0 accepted, 1 rejected, 2 error).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use wavegate::face::FaceBox;
use wavegate::gallery::{
    AuditLog, Checkpoint, CheckpointOptions, Gallery, Key, VerifyDecision, VersionState,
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
    /// The probe image (a camera frame, or a face crop for a cropped-mode gallery); `-` reads one image from stdin.
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// File holding the gallery key (default: the WAVEGATE_KEY environment variable).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// Audit log to append the decision to (default: DIR/audit.log).
    #[arg(long, value_name = "FILE")]
    pub audit: Option<PathBuf>,
    #[command(flatten)]
    pub state: StateArg,
}

/// Where the rollback state lives (outside the gallery).
#[derive(Debug, clap::Args)]
pub struct StateArg {
    /// Rollback state file: the newest gallery version accepted, kept outside the gallery;
    /// an older gallery version is refused (exit 2). Default: the WAVEGATE_STATE environment
    /// variable, else $XDG_STATE_HOME/wavegate/versions.json, else
    /// ~/.local/state/wavegate/versions.json.
    #[arg(long = "state", value_name = "FILE")]
    pub state: Option<PathBuf>,
}

impl StateArg {
    /// The state file.
    pub(super) fn resolve(&self) -> anyhow::Result<VersionState> {
        VersionState::resolve(self.state.as_deref())
            .map_err(|e| anyhow::anyhow!("{e} (or pass --state FILE)"))
    }

    /// Refuses a gallery older than the newest version accepted before; records newer ones.
    pub(super) fn check(&self, gallery: &Gallery) -> anyhow::Result<()> {
        self.resolve()?
            .check(gallery)
            .map_err(|e| rollback_hint(e, gallery.root()))?;
        Ok(())
    }

    /// Before a change: checks the existing gallery (if any) against the state.
    pub(super) fn check_existing(&self, root: &Path, key: &Key) -> anyhow::Result<()> {
        if wavegate::gallery::peek_acquisition(root)?.is_some() {
            self.check(&Gallery::open(root, key)?)?;
        }
        Ok(())
    }

    /// After a change: records the committed version.
    pub(super) fn record(&self, root: &Path, version: u64) -> anyhow::Result<()> {
        self.resolve()?
            .check_version(root, version)
            .map_err(|e| rollback_hint(e, root))?;
        Ok(())
    }
}

fn rollback_hint(e: Error, root: &Path) -> anyhow::Error {
    match e {
        Error::Rollback { .. } => anyhow::anyhow!(
            "{e} (if an older version was restored deliberately, accept it with \
             `wavegate gallery restore --gallery {}`)",
            root.display()
        ),
        e => anyhow::Error::new(e),
    }
}

/// Resolves the gallery key, adding the command-line hint and the gallery's key hint to the
/// error when there is none.
pub(super) fn resolve_key(key_file: Option<&Path>, gallery: &Path) -> anyhow::Result<Key> {
    Key::resolve(key_file).map_err(|e| {
        let flag = match &e {
            Error::Key(KeyError::Missing { .. }) => " (or pass --key-file FILE)",
            Error::Key(KeyError::Short { .. }) => {
                " (make a random key with `wavegate key new -o FILE`)"
            }
            Error::Key(KeyError::Exposed { .. }) => " (chmod 600 it)",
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
    let mut out = super::out::stdout();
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
    args.state.check(&gallery)?;
    let image = super::input::read_probe_input(&args.image, &Limits::default())?;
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
        let mut stdout = super::out::stdout();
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
