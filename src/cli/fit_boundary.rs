//! `wavegate eval fit-boundary`: fits the colour boundary detector's logistic model on a
//! BSDS500 split (train) and prints it as the Rust constant `edges::boundary::FITTED` or
//! as JSON (which `eval edges --boundary-model` reads).

use super::out::outln;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use wavegate::edges::boundary::{FEATURES, LEVELS};
use wavegate::eval::bsds::fit::{BoundaryFitOptions, fit_boundary_model};

use super::eval_edges::{SplitArg, split_items};

/// Arguments of `wavegate eval fit-boundary`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Fit on train only and report val: `wavegate eval fit-boundary --bsds DIR \
        --split train` reproduces the committed model (fixed seed); paste its output over \
        `FITTED` in src/edges/boundary.rs, or save the --json output and score it with \
        `wavegate eval edges --method boundary --boundary-model FILE`."
)]
pub struct Args {
    /// BSDS500 folder: images/<split>/<id>.jpg and groundTruth/<split>/<id>_bnd<k>.png.
    #[arg(long, value_name = "DIR")]
    pub bsds: PathBuf,

    /// Which split to fit on (train; fitting on val or test spoils their scores).
    #[arg(long, value_enum)]
    pub split: SplitArg,

    /// Use only the first N images of the split (sorted by id) [default: all].
    #[arg(long, value_name = "N")]
    pub images: Option<usize>,

    /// Ridge pixels sampled per image.
    #[arg(long, value_name = "N", default_value_t = BoundaryFitOptions::default().samples_per_image)]
    pub samples: usize,

    /// A ridge pixel is a boundary for an annotator who drew one within this many pixels.
    #[arg(long, value_name = "PX", default_value_t = BoundaryFitOptions::default().radius)]
    pub radius: usize,

    /// Seed of the pixel sampling.
    #[arg(long, default_value_t = BoundaryFitOptions::default().seed)]
    pub seed: u64,
}

/// Runs `wavegate eval fit-boundary`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    if !args.bsds.is_dir() {
        bail!(
            "{}: not a directory (expected a BSDS500 folder with images/ and groundTruth/)",
            args.bsds.display()
        );
    }
    if args.samples == 0 {
        bail!("--samples 0: expected at least one pixel per image");
    }
    let split = wavegate::eval::bsds::Split::from(args.split);
    let items = split_items(&args.bsds, split, args.images)?;
    let options = BoundaryFitOptions {
        samples_per_image: args.samples,
        radius: args.radius,
        seed: args.seed,
        ..BoundaryFitOptions::default()
    };
    let fit = fit_boundary_model(&items, &options, &|_| {})
        .with_context(|| format!("fitting on the {} split", split.name()))?;
    if json {
        outln!("{}", serde_json::to_string(&fit)?);
        return Ok(ExitCode::SUCCESS);
    }
    outln!(
        "// `wavegate eval fit-boundary --bsds BSDS500 --split {} --samples {} --radius {} --seed {}{}`:",
        split.name(),
        args.samples,
        args.radius,
        args.seed,
        args.images
            .map(|n| format!(" --images {n}"))
            .unwrap_or_default()
    );
    outln!(
        "// {} images, {} samples, mean label {:.4}, log loss {:.5}, {} Newton iterations.",
        fit.images,
        fit.samples,
        fit.mean_label,
        fit.log_loss,
        fit.iterations
    );
    outln!("pub const FITTED: BoundaryModel = BoundaryModel {{");
    outln!("    bias: {:?},", fit.model.bias);
    outln!("    weights: [");
    for row in fit.model.weights.chunks(LEVELS) {
        let cells: Vec<String> = row.iter().map(|w| format!("{w:?}")).collect();
        outln!("        {}, //", cells.join(", "));
    }
    outln!("    ],");
    outln!("}};");
    debug_assert_eq!(fit.model.weights.len(), FEATURES);
    Ok(ExitCode::SUCCESS)
}
