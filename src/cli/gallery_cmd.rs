//! `wavegate gallery`: list, show, remove, check and refit a gallery.

use super::out::outln;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Subcommand;
use wavegate::gallery as enrol;
use wavegate::gallery::{CheckSummary, EnrolOptions, Gallery, GalleryOverview, StaffListing};
use wavegate::matcher::StaffId;

use super::enroll::{print_report, threshold_text};
use super::verify::{StateArg, resolve_key};

/// Arguments of `wavegate gallery`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: GalleryCommand,
}

/// Options every gallery subcommand takes.
#[derive(Debug, clap::Args)]
pub struct Common {
    /// Gallery directory.
    #[arg(long, value_name = "DIR")]
    pub gallery: PathBuf,
    /// File holding the gallery key (default: the WAVEGATE_KEY environment variable).
    #[arg(long, value_name = "FILE")]
    pub key_file: Option<PathBuf>,
    #[command(flatten)]
    pub state: StateArg,
}

/// The gallery subcommands.
#[derive(Debug, Subcommand)]
pub enum GalleryCommand {
    /// List enrolled staff.
    List(Common),
    /// Show one person (or, without ID, the gallery) and the calibrated thresholds.
    Show {
        /// Staff id.
        id: Option<String>,
        #[command(flatten)]
        common: Common,
    },
    /// Remove one person, refit and recalibrate.
    Remove {
        /// Staff id.
        id: String,
        #[command(flatten)]
        common: Common,
    },
    /// Check integrity: the tag, every file the manifest names and its SHA-256, model, templates, crops.
    Check {
        #[command(flatten)]
        common: Common,
        /// Also exit 1 when the threshold is not usable as calibrated (too few impostor
        /// scores, or a cross-validated FMR above the target).
        #[arg(long)]
        strict: bool,
    },
    /// Refit the model and recalibrate the threshold from the stored crops.
    Refit {
        #[command(flatten)]
        common: Common,
        /// New target false-match rate (default: keep the gallery's).
        #[arg(long, value_name = "RATE")]
        fmr: Option<f64>,
    },
    /// Accept the gallery's live version although it is older than the newest accepted
    /// before (after deliberately putting a backup back): records it in the state file and
    /// appends a "restore" line to the audit log.
    Restore {
        #[command(flatten)]
        common: Common,
        /// Audit log to record the restore in (default: DIR/audit.log).
        #[arg(long, value_name = "FILE")]
        audit: Option<PathBuf>,
    },
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    match args.command {
        GalleryCommand::List(c) => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let g = Gallery::open(&c.gallery, &key)?;
            c.state.check(&g)?;
            let listing = StaffListing::of(&g);
            if json {
                outln!("{}", serde_json::to_string(&listing)?);
            } else {
                outln!(
                    "gallery version {} ({} mode): {} staff",
                    listing.gallery_version,
                    listing.acquisition,
                    listing.staff.len()
                );
                for s in &listing.staff {
                    outln!(
                        "{:<16} {:<24} {:<12} {:>3} image(s)  enrolled {}",
                        s.staff_id,
                        s.name,
                        s.role.as_deref().unwrap_or("-"),
                        s.images,
                        s.enrolled
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        GalleryCommand::Show { id, common: c } => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let g = Gallery::open(&c.gallery, &key)?;
            c.state.check(&g)?;
            let person = id.as_deref().map(StaffId::new).transpose()?;
            let overview = GalleryOverview::of(&g, person.as_ref())?;
            let (m, t, person) = (g.manifest(), g.thresholds(), &overview.staff);
            if json {
                outln!("{}", serde_json::to_string(&overview)?);
            } else {
                if let Some(s) = person {
                    outln!("staff id   {}", s.id);
                    outln!("name       {}", s.name);
                    outln!("role       {}", s.role.as_deref().unwrap_or("-"));
                    outln!("enrolled   {}", s.enrolled);
                    outln!("images     {}", s.images.len());
                    for i in &s.images {
                        outln!("  {}  {}  {}", i.sha256, i.enrolled, i.source);
                    }
                }
                outln!(
                    "gallery    version {}, {} mode, {} staff, created {}, updated {}",
                    g.version(),
                    m.acquisition,
                    m.staff.len(),
                    m.created,
                    m.updated
                );
                if let Some(model) = &m.model {
                    outln!(
                        "model      {} {}→{} fitted on {} images of {} people",
                        model.projection,
                        model.input_dim,
                        model.output_dim,
                        model.samples,
                        model.classes
                    );
                }
                let text = threshold_text(t);
                outln!(
                    "threshold  {}",
                    text.strip_prefix("threshold ").unwrap_or(&text)
                );
                if let Some(w) = t.warning() {
                    outln!("warning    {w}");
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        GalleryCommand::Remove { id, common: c } => {
            let id = StaffId::new(id.as_str())?;
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            c.state.check_existing(&c.gallery, &key)?;
            let report = enrol::remove(&c.gallery, &key, &id, &EnrolOptions::default())?;
            c.state.record(&c.gallery, report.gallery_version)?;
            if json {
                outln!("{}", serde_json::to_string(&report)?);
            } else {
                outln!("removed {id}");
                print_report(&report)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        GalleryCommand::Check { common: c, strict } => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            c.state.check_existing(&c.gallery, &key)?;
            let report = wavegate::gallery::check(&c.gallery, &key)?;
            let warning = Gallery::open(&c.gallery, &key)?.thresholds().warning();
            if json {
                outln!(
                    "{}",
                    serde_json::to_string(&CheckSummary::new(report, warning.clone()))?
                );
            } else {
                outln!(
                    "ok: gallery version {}: {} staff, {} images, {} files; integrity tag valid (key id {})",
                    report.gallery_version,
                    report.staff,
                    report.images,
                    report.files,
                    report.key_id
                );
                if !report.leftovers.is_empty() {
                    outln!(
                        "note: {} leftover(s) of an interrupted change (ignored; removed by the next change): {}",
                        report.leftovers.len(),
                        report.leftovers.join(", ")
                    );
                }
                if let Some(w) = &warning {
                    outln!("warning: {w}");
                }
            }
            Ok(if strict && warning.is_some() {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            })
        }
        GalleryCommand::Refit { common: c, fmr } => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let options = EnrolOptions {
                target_fmr: fmr,
                ..EnrolOptions::default()
            };
            c.state.check_existing(&c.gallery, &key)?;
            let report = enrol::refit(&c.gallery, &key, &options)?;
            c.state.record(&c.gallery, report.gallery_version)?;
            if json {
                outln!("{}", serde_json::to_string(&report)?);
            } else {
                outln!("refitted");
                print_report(&report)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        GalleryCommand::Restore { common: c, audit } => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let g = Gallery::open(&c.gallery, &key)?;
            let state = c.state.resolve()?;
            let audit = audit.unwrap_or_else(|| c.gallery.join(wavegate::gallery::AUDIT_FILE));
            let report = wavegate::gallery::restore(&g, &state, &audit)?;
            if json {
                outln!("{}", serde_json::to_string(&report)?);
            } else {
                let before = report
                    .previous_version
                    .map_or_else(|| "none".to_string(), |v| format!("version {v}"));
                outln!(
                    "restored: gallery version {} accepted (before: {before}); recorded in {} and {}",
                    report.gallery_version,
                    report.state.display(),
                    report.audit_log.display()
                );
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
