//! The BSDS500 boundary benchmark, reimplemented after the official MATLAB/C++ code.
//!
//! - [`thin`]: `bwmorph(..., 'thin', Inf)`;
//! - [`assign`]: exact minimum-cost bipartite assignment with an outlier cost;
//! - [`correspond`]: `correspondPixels`, matching two boundary maps within a distance;
//! - [`image`]: one image's counts over the threshold sweep (`evaluation_bdry_image`);
//! - [`dataset`]: the dataset layout, accumulation and ODS / OIS / AP (`collect_eval_bdry`).

pub mod assign;
pub mod correspond;
pub mod dataset;
pub mod image;
pub mod thin;

pub use correspond::{
    BoundaryMap, CorrespondOptions, Correspondence, Corresponder, Matching, TruthIndex,
};
pub use dataset::{
    BenchmarkReport, DatasetItem, OisScore, PrPoint, Split, evaluate_dataset, list_split, quantize,
};
pub use image::{
    BenchmarkOptions, GroundTruth, ImageCounts, ImageEvaluator, Thinning, evaluate_image,
    thresholds,
};
