//! `wavegate identify`: finds who is in the image among enrolled staff (exit 0 identified, 1 unknown, 2 error).

use std::io::Write;
use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;

use wavegate::gallery::{Checkpoint, Gallery, IdentifyDecision};
use wavegate::imageio::Limits;

use super::verify::{StateArg, checkpoint_options, face_text, print_json, resolve_key};

/// Arguments of `wavegate identify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Gallery directory.
    #[arg(long, value_name = "DIR")]
    pub gallery: PathBuf,
    /// The probe image (a camera frame, or a face crop for a cropped-mode gallery); `-` reads one image from stdin.
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// Candidates listed: the K best scores, each marked passes / below threshold.
    #[arg(long, value_name = "K", default_value = "5")]
    pub top: NonZeroUsize,
    /// File holding the gallery key (default: the WAVEGATE_KEY environment variable).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    /// Audit log to append the decision to (default: DIR/audit.log).
    #[arg(long, value_name = "FILE")]
    pub audit: Option<PathBuf>,
    #[command(flatten)]
    pub state: StateArg,
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let key = resolve_key(args.key_file.as_deref(), &args.gallery)?;
    let gallery = Gallery::open(&args.gallery, &key)?;
    args.state.check(&gallery)?;
    let image = super::input::read_probe_input(&args.image, &Limits::default())?;
    let mut checkpoint = Checkpoint::new(gallery, checkpoint_options(args.audit.as_deref()))?;
    let out = checkpoint.identify(&image.probe(), args.top)?;
    if json {
        print_json(&out)?;
    } else {
        let face = face_text(out.face.as_ref(), out.faces_found);
        let mut stdout = super::out::stdout();
        match out.decision {
            IdentifyDecision::Identified => {
                writeln!(
                    stdout,
                    "identified: {} candidate(s) at or above threshold {:.4}; {face}",
                    out.candidates.iter().filter(|c| c.passes).count(),
                    out.threshold
                )?;
                for (i, c) in out.candidates.iter().enumerate() {
                    writeln!(
                        stdout,
                        "  {}. {} ({}) score {:.4} {}",
                        i + 1,
                        c.staff_id,
                        c.name,
                        c.score,
                        if c.passes {
                            "passes"
                        } else {
                            "below threshold"
                        }
                    )?;
                }
            }
            IdentifyDecision::Unknown => {
                let closest = out.best.as_ref().map_or(String::new(), |b| {
                    format!(" (closest: {}, score {:.4})", b.staff_id, b.score)
                });
                let reason = out.reason.map(|r| r.to_string());
                writeln!(
                    stdout,
                    "unknown: {}{closest}, threshold {:.4}; {face}",
                    reason.as_deref().unwrap_or("nobody matches"),
                    out.threshold
                )?;
                for (i, c) in out.candidates.iter().enumerate() {
                    writeln!(
                        stdout,
                        "  {}. {} ({}) score {:.4} below threshold",
                        i + 1,
                        c.staff_id,
                        c.name,
                        c.score
                    )?;
                }
            }
        }
    }
    Ok(match out.decision {
        IdentifyDecision::Identified => ExitCode::SUCCESS,
        IdentifyDecision::Unknown => ExitCode::from(1),
    })
}
