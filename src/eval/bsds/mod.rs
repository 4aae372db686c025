//! The BSDS500 boundary benchmark, reimplemented after the official MATLAB/C++ code
//! (`boundaryBench`, `evaluation_bdry_image`, `correspondPixels`, `collect_eval_bdry`).
//!
//! - [`thin`]: `bwmorph(..., 'thin', Inf)`, the two-subiteration thinning;
//! - [`assign`]: exact minimum-cost bipartite assignment with an outlier cost;
//! - [`correspond`]: `correspondPixels`, matching boundary pixels within 0.0075 × diagonal;
//! - [`image`]: one image's counts over the threshold sweep (`evaluation_bdry_image`);
//! - [`dataset`]: the folder layout, parallel evaluation, ODS / OIS / AP (`collect_eval_bdry`).
//!
//! What it does, as the official code: read the soft map as `value / 255`; for each threshold
//! of `linspace(1/(n+1), 1 − 1/(n+1), n)` (computed as MATLAB does, which decides the side of
//! soft values that fall on a threshold) thin `pb >= t`, match it against each annotator
//! separately, sum the matched human pixels over annotators (recall) and count the detected
//! pixels matched to at least one annotator (precision); summarise as ODS, OIS and AP.
//!
//! Where it differs, and why the numbers still agree: the official matcher (Goldberg's CSA)
//! links unmatched pixels to outlier nodes through six random edges each, and breaks ties at
//! random; here every pixel may stay unmatched at the outlier cost and ties break
//! deterministically. Both solve the same cost model exactly; the sparse random outlier links
//! occasionally keep the official matcher from the maximum matching, so our recall comes out a
//! few 1e-4 higher. On the official sample (`bench_sample`, 5 thresholds) we get ODS F 0.7047
//! (official 0.7046), OIS F 0.7088 (0.7087), AP 0.3076 (0.3076).
//!
//! Speed: the human maps are indexed once per image, one window scan per threshold finds the
//! candidate pairs of all annotators, the matching is solved per connected component with
//! its smaller side as rows, a thresholded map equal to the previous one reuses its counts,
//! and images run in parallel (rayon).
//!
//! ```no_run
//! use std::path::Path;
//! use wavegate::eval::bsds::{BenchmarkOptions, Split, evaluate_dataset, list_split, quantize};
//! use wavegate::edges::{Method, soft_boundaries};
//! use wavegate::imageio::{Limits, read_grey};
//! # fn main() -> wavegate::Result<()> {
//! let items = list_split(Path::new("../shared/data/bsds500"), Split::Val)?;
//! let report = evaluate_dataset(
//!     &items,
//!     |item| Ok(quantize(&soft_boundaries(Method::Sobel, &read_grey(&item.image, &Limits::default())?)?)),
//!     &BenchmarkOptions::default(),
//!     &|_id| {},
//! )?;
//! println!("ODS F {:.3}, OIS F {:.3}, AP {:.3}", report.ods.f, report.ois.f, report.ap);
//! # Ok(()) }
//! ```

pub mod assign;
pub mod correspond;
pub mod dataset;
pub mod fit;
pub mod image;
pub mod thin;

pub use correspond::{
    BoundaryMap, CorrespondOptions, Correspondence, Corresponder, Matching, TruthIndex,
};
pub use dataset::{
    BenchmarkReport, DatasetItem, EdgeEvalSummary, OisScore, PrPoint, Split, evaluate_dataset,
    list_split, quantize,
};
pub use image::{
    BenchmarkOptions, GroundTruth, ImageCounts, ImageEvaluator, Thinning, evaluate_image,
    thresholds,
};
