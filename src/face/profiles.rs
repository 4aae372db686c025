//! Line profiles of a normalised face: the row projection of horizontal edge strength (brows,
//! eyes, nostrils and mouth are horizontal lines) and the column projection of vertical edge
//! strength, with the rows of brows, eyes, nose and mouth located as profile peaks inside
//! bands set by the canonical eye row.

use crate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_edges};
use crate::face::lines::crop_to_u8;
use crate::face::{CropGeometry, NormalisedFace};

/// The rows of the main horizontal features, in crop pixels (`None` when the band is flat).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeatureRows {
    /// Eyebrows.
    pub brows: Option<usize>,
    /// Eyes.
    pub eyes: Option<usize>,
    /// Base of the nose (nostrils).
    pub nose: Option<usize>,
    /// Mouth.
    pub mouth: Option<usize>,
}

/// Row and column profiles of a face and the feature rows found on them.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LineProfiles {
    /// Per row: summed strength of mostly horizontal edges over the central columns.
    pub rows: Vec<f32>,
    /// Per column: summed strength of mostly vertical edges over the face rows.
    pub columns: Vec<f32>,
    /// The located feature rows.
    pub features: FeatureRows,
}

/// Computes the profiles of `face`, whose crop has the given canonical `geometry`.
pub fn line_profiles(face: &NormalisedFace, geometry: &CropGeometry) -> LineProfiles {
    let (w, h) = face.crop.dims();
    let grey = crop_to_u8(&face.crop);
    let mut rows = vec![0.0f32; h];
    let mut columns = vec![0.0f32; w];
    if let Ok(e) = wavelet_edges(&grey, &WaveletEdgeOptions::default()) {
        let d = geometry.eyes.distance().max(1.0);
        let mid = 0.5 * (geometry.eyes.left.x + geometry.eyes.right.x);
        let x0 = (mid - 0.9 * d).max(0.0) as usize;
        let x1 = ((mid + 0.9 * d) as usize).min(w);
        for (y, r) in rows.iter_mut().enumerate() {
            for x in x0..x1 {
                let (gx, gy) = (e.gx.get(x, y), e.gy.get(x, y));
                if gy.abs() > gx.abs() {
                    *r += e.strength.get(x, y);
                }
            }
        }
        for y in 0..h {
            for (x, c) in columns.iter_mut().enumerate() {
                let (gx, gy) = (e.gx.get(x, y), e.gy.get(x, y));
                if gx.abs() > gy.abs() {
                    *c += e.strength.get(x, y);
                }
            }
        }
    }
    let eye_y = 0.5 * (geometry.eyes.left.y + geometry.eyes.right.y);
    let d = geometry.eyes.distance();
    let band = |a: f32, b: f32| peak(&rows, eye_y + a * d, eye_y + b * d);
    let features = FeatureRows {
        brows: band(-0.75, -0.25),
        eyes: band(-0.15, 0.25),
        nose: band(0.45, 0.95),
        mouth: band(0.95, 1.5),
    };
    LineProfiles {
        rows,
        columns,
        features,
    }
}

/// The row of the largest profile value in [from, to], if that band is not flat.
fn peak(profile: &[f32], from: f32, to: f32) -> Option<usize> {
    let lo = from.round().max(0.0) as usize;
    let hi = (to.round().max(0.0) as usize).min(profile.len().checked_sub(1)?);
    if lo > hi {
        return None;
    }
    let (mut best, mut at) = (0.0f32, None);
    for (y, &v) in profile.iter().enumerate().take(hi + 1).skip(lo) {
        if v > best {
            best = v;
            at = Some(y);
        }
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::FaceBox;
    use crate::plane::Plane;

    #[test]
    fn finds_synthetic_feature_rows() {
        let g = CropGeometry::default();
        // Dark horizontal bars at brow, eye, nostril and mouth rows on a flat face.
        let bars = [27usize, 34, 46, 57];
        let crop = Plane::from_fn(g.width, g.height, |x, y| {
            if bars.contains(&y) && (14..50).contains(&x) {
                -5.0
            } else {
                1.0
            }
        });
        let face = NormalisedFace {
            face: FaceBox {
                x: 0,
                y: 0,
                width: 64,
                height: 80,
                score: 0.0,
            },
            crop,
            faces_found: 1,
        };
        let p = line_profiles(&face, &g);
        let f = p.features;
        // The edge of a one-pixel bar lies on the bar's row or the one next to it.
        for (found, want) in [(f.brows, 27), (f.eyes, 34), (f.nose, 46), (f.mouth, 57)] {
            let found = found.expect("band has a peak");
            assert!(found.abs_diff(want) <= 1, "found {found}, want {want}");
        }
    }
}
