//! The feature vector of a normalised face, the input of the PCA/LDA subspace model.
//!
//! Currently the Tan-Triggs-normalised crop pixels, scaled to unit L2 norm.

use crate::face::NormalisedFace;

/// Which descriptors make up the feature vector.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeatureOptions {
    /// Weight of the normalised pixel block (0 leaves it out).
    pub pixel_weight: f32,
}

impl Default for FeatureOptions {
    fn default() -> Self {
        FeatureOptions { pixel_weight: 1.0 }
    }
}

/// The feature vector with the default options (fixed length for a given crop size).
pub fn features(face: &NormalisedFace) -> Vec<f32> {
    features_with(face, &FeatureOptions::default())
}

/// The feature vector with explicit options.
pub fn features_with(face: &NormalisedFace, options: &FeatureOptions) -> Vec<f32> {
    let mut out = Vec::new();
    if options.pixel_weight > 0.0 {
        push_normalised(&mut out, face.crop.data(), options.pixel_weight);
    }
    out
}

/// Appends `block` scaled to L2 norm `weight` (zeros stay zeros).
fn push_normalised(out: &mut Vec<f32>, block: &[f32], weight: f32) {
    let norm = block
        .iter()
        .map(|&v| f64::from(v) * f64::from(v))
        .sum::<f64>()
        .sqrt();
    let s = if norm > 0.0 {
        weight / norm as f32
    } else {
        0.0
    };
    out.extend(block.iter().map(|&v| v * s));
}
