//! `wavegate gallery`: list, show, remove, check and refit a gallery.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Subcommand;
use serde_json::json;
use wavegate::gallery as enrol;
use wavegate::gallery::{EnrolOptions, Gallery};
use wavegate::matcher::StaffId;

use super::enroll::{print_report, threshold_text};
use super::verify::resolve_key;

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
    Check(Common),
    /// Refit the model and recalibrate the threshold from the stored crops.
    Refit {
        #[command(flatten)]
        common: Common,
        /// New target false-match rate (default: keep the gallery's).
        #[arg(long, value_name = "RATE")]
        fmr: Option<f64>,
    },
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    match args.command {
        GalleryCommand::List(c) => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let g = Gallery::open(&c.gallery, &key)?;
            let m = g.manifest();
            if json {
                let staff: Vec<_> = m
                    .staff
                    .iter()
                    .map(|s| {
                        json!({"staff_id": s.id, "name": s.name, "role": s.role,
                               "images": s.images.len(), "enrolled": s.enrolled})
                    })
                    .collect();
                println!(
                    "{}",
                    json!({"gallery_version": g.version(), "acquisition": m.acquisition, "staff": staff})
                );
            } else {
                println!(
                    "gallery version {} ({} mode): {} staff",
                    g.version(),
                    m.acquisition,
                    m.staff.len()
                );
                for s in &m.staff {
                    println!(
                        "{:<16} {:<24} {:<12} {:>3} image(s)  enrolled {}",
                        s.id,
                        s.name,
                        s.role.as_deref().unwrap_or("-"),
                        s.images.len(),
                        s.enrolled
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        GalleryCommand::Show { id, common: c } => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let g = Gallery::open(&c.gallery, &key)?;
            let m = g.manifest();
            let t = g.thresholds();
            let person = match &id {
                None => None,
                Some(id) => {
                    let id = StaffId::new(id.as_str())?;
                    Some(g.staff(&id).cloned().ok_or_else(|| {
                        anyhow::anyhow!("{}: staff id {id} is not enrolled", c.gallery.display())
                    })?)
                }
            };
            if json {
                println!(
                    "{}",
                    json!({
                        "gallery_version": g.version(),
                        "acquisition": m.acquisition,
                        "created": m.created,
                        "updated": m.updated,
                        "model": m.model,
                        "staff_count": m.staff.len(),
                        "staff": person,
                        "thresholds": t,
                    })
                );
            } else {
                if let Some(s) = &person {
                    println!("staff id   {}", s.id);
                    println!("name       {}", s.name);
                    println!("role       {}", s.role.as_deref().unwrap_or("-"));
                    println!("enrolled   {}", s.enrolled);
                    println!("images     {}", s.images.len());
                    for i in &s.images {
                        println!("  {}  {}  {}", i.sha256, i.enrolled, i.source);
                    }
                }
                println!(
                    "gallery    version {}, {} mode, {} staff, created {}, updated {}",
                    g.version(),
                    m.acquisition,
                    m.staff.len(),
                    m.created,
                    m.updated
                );
                if let Some(model) = &m.model {
                    println!(
                        "model      {} {}→{} fitted on {} images of {} people",
                        model.projection,
                        model.input_dim,
                        model.output_dim,
                        model.samples,
                        model.classes
                    );
                }
                println!("threshold  {}", threshold_text(t));
            }
            Ok(ExitCode::SUCCESS)
        }
        GalleryCommand::Remove { id, common: c } => {
            let id = StaffId::new(id.as_str())?;
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let report = enrol::remove(&c.gallery, &key, &id, &EnrolOptions::default())?;
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                println!("removed {id}");
                print_report(&report);
            }
            Ok(ExitCode::SUCCESS)
        }
        GalleryCommand::Check(c) => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let report = wavegate::gallery::check(&c.gallery, &key)?;
            if json {
                println!(
                    "{}",
                    json!({"ok": true, "gallery_version": report.gallery_version,
                           "staff": report.staff, "images": report.images, "files": report.files,
                           "key_id": report.key_id, "leftovers": report.leftovers})
                );
            } else {
                println!(
                    "ok: gallery version {}: {} staff, {} images, {} files; integrity tag valid (key id {})",
                    report.gallery_version,
                    report.staff,
                    report.images,
                    report.files,
                    report.key_id
                );
                if !report.leftovers.is_empty() {
                    println!(
                        "note: {} leftover(s) of an interrupted change (ignored; removed by the next change): {}",
                        report.leftovers.len(),
                        report.leftovers.join(", ")
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        GalleryCommand::Refit { common: c, fmr } => {
            let key = resolve_key(c.key_file.as_deref(), &c.gallery)?;
            let options = EnrolOptions {
                target_fmr: fmr,
                ..EnrolOptions::default()
            };
            let report = enrol::refit(&c.gallery, &key, &options)?;
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                println!("refitted");
                print_report(&report);
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
