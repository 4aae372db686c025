//! `wavegate eval faces`: face recognition protocols (att-5-5, att-open, loo, split:K) on a
//! dataset folder, with the subspace or the line edge map matcher.

use super::out::outln;
use std::path::PathBuf;
use std::process::ExitCode;

use super::progress::Progress;
use anyhow::Context;

use wavegate::eval::biometric::faces::{
    Described, Descriptions, FaceReport, Layout, Protocol, RawPixelOptions, describe_all,
    describe_all_augmented, evaluate, raw_pixels, scan,
};
use wavegate::eval::biometric::write_det_png;
use wavegate::face::{
    Acquisition, AugmentOptions, FacePipeline, LineEdgeMap, NormalisedFace, PipelineOptions,
    enrolment_features, features, line_edge_map, line_similarity,
};
use wavegate::imageio::Limits;
use wavegate::subspace::{Projection, SubspaceOptions, Whitening};

/// Which matcher compares probes with the gallery.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MatcherArg {
    /// Features of the normalised face, PCA/LDA subspace, cosine in the kiddo index.
    Subspace,
    /// Line edge maps compared by the line-segment Hausdorff distance.
    Lines,
}

/// What the subspace matcher is fitted on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FeaturesArg {
    /// The face pipeline: detection (frames), eye alignment, Tan-Triggs, face features.
    Face,
    /// The whole image shrunk to --raw-size, standardised (no detection, no alignment).
    Raw,
}

/// How the images were taken (only matters for --layout dirs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AcquisitionArg {
    /// Whole frames: detect the face first.
    Frame,
    /// Pre-cropped faces.
    Cropped,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LayoutArg {
    /// `sN/M.pgm` (AT&T / ORL), pre-cropped.
    Att,
    /// `subjectNN.condition.png` (Yale), whole frames.
    Yale,
    /// One folder per person.
    Dirs,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ProjectionArg {
    /// Eigenfaces.
    Pca,
    /// Fisherfaces.
    PcaLda,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum WhiteningArg {
    /// Keep the axes' scale.
    None,
    /// Unit variance (PCA) / unit within-class scatter (LDA).
    Whiten,
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset folder.
    #[arg(long)]
    pub dir: PathBuf,
    /// How the folder is organised.
    #[arg(long, value_enum, default_value = "att")]
    pub layout: LayoutArg,
    /// att-5-5, att-open, loo or split:K.
    #[arg(long)]
    pub protocol: String,
    /// Which matcher.
    #[arg(long, value_enum, default_value = "subspace")]
    pub matcher: MatcherArg,
    /// Write the DET curve picture here (protocols with verification: att-5-5, split:K).
    #[arg(long)]
    pub det: Option<PathBuf>,
    /// What the subspace model is fitted on.
    #[arg(long, value_enum, default_value = "face")]
    pub features: FeaturesArg,
    /// Size for --features raw, as WxH.
    #[arg(long, default_value = "46x56")]
    pub raw_size: String,
    /// For --layout dirs: whole frames or pre-cropped faces.
    #[arg(long, value_enum, default_value = "frame")]
    pub acquisition: AcquisitionArg,
    /// Subspace projection.
    #[arg(long, value_enum, default_value = "pca-lda")]
    pub projection: ProjectionArg,
    /// PCA components (default: all for pca, N - c for pca-lda).
    #[arg(long)]
    pub pca_components: Option<usize>,
    /// Axis scaling before L2 normalisation.
    #[arg(long, value_enum, default_value = "none")]
    pub whitening: WhiteningArg,
    /// LDA ridge (fraction of the mean within-class variance added to S_w).
    #[arg(long, default_value_t = wavegate::subspace::DEFAULT_REGULARISATION)]
    pub regularisation: f64,
}

fn parse_size(s: &str) -> anyhow::Result<RawPixelOptions> {
    let (w, h) = s
        .split_once('x')
        .with_context(|| format!("invalid --raw-size {s:?}: expected WxH, e.g. 46x56"))?;
    let width: usize = w
        .parse()
        .with_context(|| format!("invalid --raw-size width {w:?}"))?;
    let height: usize = h
        .parse()
        .with_context(|| format!("invalid --raw-size height {h:?}"))?;
    anyhow::ensure!(
        width > 0 && height > 0,
        "invalid --raw-size {s:?}: sides must be at least 1"
    );
    Ok(RawPixelOptions { width, height })
}

fn opt(v: Option<f64>, pct: bool) -> String {
    match v {
        Some(x) if pct => format!("{:.2}%", 100.0 * x),
        Some(x) => format!("{x:.3}"),
        None => "-".into(),
    }
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let protocol: Protocol = args.protocol.parse()?;
    let layout = match args.layout {
        LayoutArg::Att => Layout::Att,
        LayoutArg::Yale => Layout::Yale,
        LayoutArg::Dirs => Layout::Dirs,
    };
    let acquisition = match (layout, args.acquisition) {
        (Layout::Att, _) => Acquisition::Cropped,
        (Layout::Yale, _) => Acquisition::Frame,
        (Layout::Dirs, AcquisitionArg::Frame) => Acquisition::Frame,
        (Layout::Dirs, AcquisitionArg::Cropped) => Acquisition::Cropped,
    };
    let raw = parse_size(&args.raw_size)?;
    let mut options = SubspaceOptions {
        projection: match args.projection {
            ProjectionArg::Pca => Projection::Pca,
            ProjectionArg::PcaLda => Projection::PcaLda,
        },
        pca_components: args.pca_components,
        whitening: match args.whitening {
            WhiteningArg::None => Whitening::None,
            WhiteningArg::Whiten => Whitening::Whiten,
        },
        regularisation: args.regularisation,
        ..SubspaceOptions::default()
    };
    let images = scan(&args.dir, layout)?;
    let limits = Limits::default();

    let pb = Progress::new(images.len() as u64, "eval faces: describe", "images");
    let mut tick = |done: usize, total: usize| pb.set_position(done as u64, total as u64);
    let report: FaceReport = match args.matcher {
        MatcherArg::Subspace => {
            let described: Described<Vec<f32>> = match args.features {
                FeaturesArg::Raw => {
                    describe_all(&images, &limits, |p| Ok(raw_pixels(p, &raw)), &mut tick)?
                }
                FeaturesArg::Face => {
                    let pipeline_options = PipelineOptions::default();
                    // one projection per feature channel, as the gallery fits it
                    options.channels = wavegate::gallery::fit_channels(
                        pipeline_options.crop.width,
                        pipeline_options.crop.height,
                    );
                    let mut pipeline = FacePipeline::new(pipeline_options)?;
                    // enrolled images also give their mirrored and shifted copies
                    describe_all_augmented(
                        &images,
                        &limits,
                        |p| pipeline.normalise(p, acquisition),
                        features,
                        |f: &NormalisedFace| {
                            enrolment_features(f, &AugmentOptions::default())
                                .into_iter()
                                .skip(1)
                                .collect()
                        },
                        &mut tick,
                    )?
                }
            };
            pb.finish();
            let d: Descriptions<'_, ()> = Descriptions::Subspace {
                described: &described,
                options: &options,
            };
            run_protocol(protocol, &images, &d)?
        }
        MatcherArg::Lines => {
            anyhow::ensure!(
                args.features == FeaturesArg::Face,
                "--matcher lines works on the face pipeline only (drop --features raw)"
            );
            let mut pipeline = FacePipeline::new(PipelineOptions::default())?;
            let described: Described<LineEdgeMap> = describe_all(
                &images,
                &limits,
                |p| {
                    Ok(pipeline
                        .normalise(p, acquisition)?
                        .map(|f| line_edge_map(&f)))
                },
                &mut tick,
            )?;
            pb.finish();
            let sim = |a: &LineEdgeMap, b: &LineEdgeMap| line_similarity(a, b);
            let d = Descriptions::Pairwise {
                described: &described,
                similarity: &sim,
            };
            run_protocol(protocol, &images, &d)?
        }
    };

    if let Some(path) = &args.det {
        anyhow::ensure!(
            !report.det.is_empty(),
            "protocol {protocol} has no verification scores to draw a DET curve from"
        );
        let name = match args.matcher {
            MatcherArg::Subspace => "subspace",
            MatcherArg::Lines => "lines",
        };
        write_det_png(path, &[(name, &report.det)])?;
    }
    if json {
        outln!("{}", serde_json::to_string(&report)?);
    } else {
        outln!("protocol             {}", report.protocol);
        outln!("probes               {}", report.probes);
        outln!("rank-1               {}", opt(report.rank1, true));
        outln!("eer                  {}", opt(report.eer, true));
        outln!(
            "fnmr at fmr 1e-2     {}",
            opt(report.fnmr_at_fmr.at_1e2, true)
        );
        outln!(
            "fnmr at fmr 1e-3     {}",
            opt(report.fnmr_at_fmr.at_1e3, true)
        );
        outln!("ir at fpir 1%        {}", opt(report.ir_at_fpir_001, true));
        outln!("failures to acquire  {}", report.failures_to_acquire);
        outln!("fit ms               {}", opt(report.fit_ms, false));
        outln!(
            "probe ms (median)    {}",
            opt(report.probe_ms_median, false)
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn run_protocol<T>(
    protocol: Protocol,
    images: &[wavegate::eval::biometric::faces::FaceImage],
    d: &Descriptions<'_, T>,
) -> anyhow::Result<FaceReport> {
    let pb = Progress::new(0, "eval faces: match", "steps");
    let report = evaluate(protocol, images, d, &mut |done, total| {
        pb.set_position(done as u64, total as u64);
    })?;
    pb.finish();
    Ok(report)
}
