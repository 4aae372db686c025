//! `wavegate eval edges`: the BSDS500 boundary benchmark (ODS, OIS, AP) for detectors or for
//! precomputed soft boundary maps.

use super::out::outln;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use super::progress::Progress;
use anyhow::{Context, bail};
use wavegate::edges::boundary::{BoundaryModel, BoundaryOptions};
use wavegate::edges::{Method, soft_boundaries, soft_boundaries_rgb};
use wavegate::eval::bsds::dataset::{DatasetItem, Split, evaluate_dataset, list_split, quantize};
use wavegate::eval::bsds::{BenchmarkOptions, EdgeEvalSummary};
use wavegate::imageio::{Limits, read_grey, read_rgb};

use super::edges::MethodArg;

/// The dataset splits, as spelled on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SplitArg {
    /// The 100 validation images.
    Val,
    /// The 200 test images.
    Test,
    /// The 200 training images.
    Train,
}

impl From<SplitArg> for Split {
    fn from(s: SplitArg) -> Split {
        match s {
            SplitArg::Val => Split::Val,
            SplitArg::Test => Split::Test,
            SplitArg::Train => Split::Train,
        }
    }
}

/// Arguments of `wavegate eval edges`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// BSDS500 folder: images/<split>/<id>.jpg and groundTruth/<split>/<id>_bnd<k>.png.
    #[arg(long, value_name = "DIR")]
    pub bsds: PathBuf,

    /// Which split to score.
    #[arg(long, value_enum)]
    pub split: SplitArg,

    /// Detectors to score (repeat the flag or separate with commas). Default: all seven,
    /// unless --pb is given.
    #[arg(long = "method", value_name = "M", value_enum, value_delimiter = ',', num_args = 1..)]
    pub methods: Vec<MethodArg>,

    /// Score precomputed soft boundary maps instead: DIR/<id>.png (8-bit, value/255), only
    /// for the split's images present there. Reported as method "pb".
    #[arg(long, value_name = "DIR")]
    pub pb: Option<PathBuf>,

    /// Number of thresholds in the sweep, linspace(1/(N+1), 1-1/(N+1), N).
    #[arg(long, value_name = "N", default_value_t = 99)]
    pub thresholds: usize,

    /// Score only the first N images of the split (sorted by id), for quick tuning runs
    /// [default: all].
    #[arg(long, value_name = "N")]
    pub images: Option<usize>,

    /// The boundary detector's model as JSON (the output of `eval fit-boundary --json`, or
    /// its "model" field) instead of the committed fitted one.
    #[arg(long, value_name = "FILE")]
    pub boundary_model: Option<PathBuf>,
}

/// What one evaluation scores.
#[derive(Clone, Debug)]
enum Source {
    Pb(PathBuf),
    Detector(Method),
}

impl Source {
    fn name(&self) -> &'static str {
        match self {
            Source::Pb(_) => "pb",
            Source::Detector(m) => m.name(),
        }
    }
}

/// Runs the benchmark for every requested source and prints the table or the JSON array.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let options = BenchmarkOptions {
        thresholds: args.thresholds,
        ..BenchmarkOptions::default()
    };
    options.validate()?;
    if !args.bsds.is_dir() {
        bail!(
            "{}: not a directory (expected a BSDS500 folder with images/ and groundTruth/)",
            args.bsds.display()
        );
    }
    let split = Split::from(args.split);
    let items = split_items(&args.bsds, split, args.images)?;
    let boundary = match &args.boundary_model {
        None => BoundaryOptions::default(),
        Some(path) => BoundaryOptions {
            model: read_model(path)?,
        },
    };

    let mut sources = Vec::new();
    if let Some(pb) = &args.pb {
        if !pb.is_dir() {
            bail!(
                "{}: not a directory (expected --pb DIR with <id>.png maps)",
                pb.display()
            );
        }
        sources.push(Source::Pb(pb.clone()));
    }
    let methods: Vec<Method> = if args.methods.is_empty() && args.pb.is_none() {
        Method::ALL.to_vec()
    } else {
        args.methods.iter().map(|&m| m.into()).collect()
    };
    let mut seen = Vec::new();
    for m in methods {
        if !seen.contains(&m) {
            seen.push(m);
            sources.push(Source::Detector(m));
        }
    }

    let mut results = Vec::new();
    for source in &sources {
        let chosen: Vec<DatasetItem> = match source {
            Source::Pb(dir) => items
                .iter()
                .filter(|i| dir.join(format!("{}.png", i.id)).is_file())
                .cloned()
                .collect(),
            Source::Detector(_) => items.clone(),
        };
        if chosen.is_empty() {
            bail!(
                "no soft maps for the {} split in {}: expected <id>.png files such as {}.png",
                split.name(),
                match source {
                    Source::Pb(d) => d.display().to_string(),
                    Source::Detector(_) => String::new(),
                },
                items[0].id
            );
        }
        let bar = Progress::new(
            chosen.len() as u64,
            &format!("eval edges {}", source.name()),
            "images",
        );
        let limits = Limits::default();
        let start = Instant::now();
        let report = evaluate_dataset(
            &chosen,
            |item| match source {
                Source::Pb(dir) => read_grey(dir.join(format!("{}.png", item.id)), &limits),
                Source::Detector(Method::Boundary) => {
                    let rgb = read_rgb(&item.image, &limits)?;
                    Ok(quantize(&soft_boundaries_rgb(&rgb, &boundary)?))
                }
                Source::Detector(m) => {
                    let grey = read_grey(&item.image, &limits)?;
                    Ok(quantize(&soft_boundaries(*m, &grey)?))
                }
            },
            &options,
            &|_id| bar.inc(1),
        )
        .with_context(|| format!("scoring {}", source.name()))?;
        let seconds = start.elapsed().as_secs_f64();
        bar.finish();
        results.push(EdgeEvalSummary::new(source.name(), &report, seconds));
    }

    if json {
        outln!("{}", serde_json::to_string(&results)?);
    } else {
        outln!(
            "BSDS500 {} boundary benchmark, {} thresholds, tolerance 0.0075 of the diagonal",
            split.name(),
            options.thresholds
        );
        outln!(
            "{:<9} {:>6}  {:>6} {:>6} {:>6} {:>6}  {:>6} {:>6} {:>6}  {:>6} {:>8}",
            "method",
            "images",
            "ODS-t",
            "ODS-R",
            "ODS-P",
            "ODS-F",
            "OIS-R",
            "OIS-P",
            "OIS-F",
            "AP",
            "seconds"
        );
        for r in &results {
            outln!(
                "{:<9} {:>6}  {:>6.3} {:>6.3} {:>6.3} {:>6.3}  {:>6.3} {:>6.3} {:>6.3}  {:>6.3} {:>8.1}",
                r.method,
                r.images,
                r.ods.threshold,
                r.ods.recall,
                r.ods.precision,
                r.ods.f,
                r.ois.recall,
                r.ois.precision,
                r.ois.f,
                r.ap,
                r.seconds
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The images of `split` under `bsds`, only the first `images` when given (`--images`).
pub(super) fn split_items(
    bsds: &std::path::Path,
    split: Split,
    images: Option<usize>,
) -> anyhow::Result<Vec<DatasetItem>> {
    let mut items = list_split(bsds, split)
        .with_context(|| format!("reading the {} split of {}", split.name(), bsds.display()))?;
    if let Some(n) = images {
        if n == 0 {
            bail!("--images 0: expected at least one image");
        }
        items.truncate(n);
    }
    Ok(items)
}

/// A boundary model from JSON: a bare model or a fit report with a "model" field.
fn read_model(path: &std::path::Path) -> anyhow::Result<BoundaryModel> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the boundary model {}", path.display()))?;
    let value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let model = value.get("model").cloned().unwrap_or(value);
    let model: BoundaryModel = serde_json::from_value(model).with_context(|| {
        format!(
            "{}: expected {{\"bias\": number, \"weights\": [{} numbers]}}",
            path.display(),
            wavegate::edges::boundary::FEATURES
        )
    })?;
    model.validate()?;
    Ok(model)
}
