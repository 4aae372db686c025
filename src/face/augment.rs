//! Extra enrolment copies of a normalised face crop: its mirror image and copies shifted by
//! a pixel or two (edge pixels repeated), so that the model and the templates see more of
//! each person than the few enrolled images.

use crate::plane::Plane;

/// Whether the mirror image is one of the copies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mirror {
    /// No mirror copy.
    Off,
    /// Add the crop flipped left to right.
    On,
}

/// Which copies [`augmented_crops`] makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct AugmentOptions {
    /// The mirror copy.
    pub mirror: Mirror,
    /// Shift in pixels of the four shifted copies (left, right, up, down); 0 = none.
    pub shift: usize,
}

impl Default for AugmentOptions {
    /// The mirror and four 1-pixel shifts. Chosen on a tuning split of AT&T images 1-5
    /// only (enrol 1-3, probe 4-5, all 40 subjects; the att protocols' probes 6-10 were not
    /// looked at): rank-1 95.0% → 98.75% (mirror) → 97.5% and FNMR at FMR 1e-3 6.25% →
    /// 1.25% (mirror and shifts), with the edge-orientation features alone.
    fn default() -> Self {
        AugmentOptions {
            mirror: Mirror::On,
            shift: 1,
        }
    }
}

/// The copies of `crop` that `options` asks for (not `crop` itself), mirror first, then
/// the shifts left, right, up and down.
pub fn augmented_crops(crop: &Plane<f32>, options: &AugmentOptions) -> Vec<Plane<f32>> {
    let mut out = Vec::new();
    if options.mirror == Mirror::On {
        out.push(shifted(crop, 0, 0, Mirror::On));
    }
    if options.shift > 0 {
        let s = options.shift as isize;
        for (dx, dy) in [(-s, 0), (s, 0), (0, -s), (0, s)] {
            out.push(shifted(crop, dx, dy, Mirror::Off));
        }
    }
    out
}

/// `crop` (mirrored first if asked) moved by `(dx, dy)`: output pixel `(x, y)` takes the
/// input at `(x − dx, y − dy)`, clamped to the crop.
pub fn shifted(crop: &Plane<f32>, dx: isize, dy: isize, mirror: Mirror) -> Plane<f32> {
    let (w, h) = crop.dims();
    let mut out = Plane::new(w, h);
    if w == 0 || h == 0 {
        return out;
    }
    let (wi, hi) = (w as isize, h as isize);
    for y in 0..h {
        let sy = (y as isize - dy).clamp(0, hi - 1) as usize;
        let src = crop.row(sy);
        let dst = out.row_mut(y);
        for (x, d) in dst.iter_mut().enumerate() {
            let mx = match mirror {
                Mirror::On => wi - 1 - x as isize,
                Mirror::Off => x as isize,
            };
            *d = src[(mx - dx).clamp(0, wi - 1) as usize];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_match_a_slow_version() {
        let crop = Plane::from_fn(5, 4, |x, y| (x * 10 + y) as f32);
        let copies = augmented_crops(&crop, &AugmentOptions::default());
        assert_eq!(copies.len(), 5);
        // mirror: column x holds column 4 - x
        for y in 0..4 {
            for x in 0..5 {
                assert_eq!(copies[0].get(x, y), crop.get(4 - x, y));
            }
        }
        // shift left by 1: (x, y) takes (x + 1, y), the last column repeated
        for y in 0..4 {
            for x in 0..5 {
                assert_eq!(copies[1].get(x, y), crop.get((x + 1).min(4), y));
                assert_eq!(copies[2].get(x, y), crop.get(x.saturating_sub(1), y));
                assert_eq!(copies[3].get(x, y), crop.get(x, (y + 1).min(3)));
                assert_eq!(copies[4].get(x, y), crop.get(x, y.saturating_sub(1)));
            }
        }
        let none = AugmentOptions {
            mirror: Mirror::Off,
            shift: 0,
        };
        assert!(augmented_crops(&crop, &none).is_empty());
        assert_eq!(shifted(&Plane::new(0, 0), 1, 1, Mirror::On).dims(), (0, 0));
    }
}
