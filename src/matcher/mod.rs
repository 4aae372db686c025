//! Matching templates: staff ids and the kiddo index for 1:N identification and 1:1
//! verification. The decision (threshold, outcome, audit) is the
//! [`Checkpoint`](crate::gallery::Checkpoint)'s.
//!
//! Scores are similarities, higher = more alike: the cosine of the two L2-normalised
//! templates, in `[-1, 1]` (1 = same direction). On unit vectors the squared Euclidean
//! distance the tree uses is `2 − 2·cosine`, so nearest = most similar.

mod index;
pub mod scan;
mod staff_id;
mod timing;

use serde::{Deserialize, Serialize};

pub use index::{MatcherIndex, SCAN_MIN_DIMS, SearchPath, TREE_DIMS};
pub use staff_id::{MAX_STAFF_ID_LEN, StaffId};
pub use timing::SearchTiming;

/// One enrolled template: whose it is and the vector (normalised by the index).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Template {
    /// Who the template belongs to (several templates per staff are allowed).
    pub staff_id: StaffId,
    /// The template vector, typically a [`SubspaceModel`](crate::subspace::SubspaceModel)
    /// projection.
    pub vector: Vec<f32>,
}

/// A candidate identity with its similarity to the probe.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Match {
    /// The enrolled staff member.
    pub staff_id: StaffId,
    /// Cosine similarity of the probe to that member's closest template, in `[-1, 1]`;
    /// higher = more alike.
    pub score: f32,
}
