//! The line-segment Hausdorff distance between two line edge maps (Gao & Leung 2002) and
//! the similarity derived from it.
//!
//! For segments m and t the shorter one is turned about its midpoint until parallel to the
//! longer; then d(m, t)² = d_θ² + d∥² + d⊥², with d_θ = w·θ² for the angle θ ∈ [0, π/2]
//! between the lines, d⊥ the distance between the parallel lines and d∥ the smaller of the
//! two end displacements along them (zero when one segment lies within the other).
//! The directed distance h(M, T) is the length-weighted mean over m ∈ M of min over t ∈ T
//! of d(m, t), and H = max(h(M, T), h(T, M)).

use crate::face::lines::{LineEdgeMap, Segment};

/// Weights of the line-segment Hausdorff distance.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LineHausdorffOptions {
    /// Orientation weight w in pixels per radian², so that d_θ = w·θ² (4 makes a right
    /// angle cost about 10 px).
    pub orientation_weight: f32,
    /// Distance given to a map compared with an empty one, in pixels.
    pub empty_distance: f32,
}

impl Default for LineHausdorffOptions {
    fn default() -> Self {
        LineHausdorffOptions {
            orientation_weight: 4.0,
            empty_distance: 100.0,
        }
    }
}

/// A segment prepared once: midpoint, unit direction, length.
#[derive(Clone, Copy, Debug)]
struct Prepared {
    mx: f32,
    my: f32,
    ux: f32,
    uy: f32,
    len: f32,
    /// Line angle in [0, π).
    angle: f32,
}

fn prepare(s: &Segment) -> Prepared {
    let (dx, dy) = (s.b.x - s.a.x, s.b.y - s.a.y);
    let len = dx.hypot(dy);
    let (ux, uy) = if len > 0.0 {
        (dx / len, dy / len)
    } else {
        (1.0, 0.0)
    };
    let mut angle = uy.atan2(ux);
    if angle < 0.0 {
        angle += std::f32::consts::PI;
    }
    if angle >= std::f32::consts::PI {
        angle -= std::f32::consts::PI;
    }
    Prepared {
        mx: 0.5 * (s.a.x + s.b.x),
        my: 0.5 * (s.a.y + s.b.y),
        ux,
        uy,
        len,
        angle,
    }
}

/// The orientation term d_θ² of two prepared segments.
#[inline]
fn orientation2(m: &Prepared, t: &Prepared, w: f32) -> f32 {
    let mut theta = (m.angle - t.angle).abs();
    if theta > std::f32::consts::FRAC_PI_2 {
        theta = std::f32::consts::PI - theta;
    }
    let d = w * theta * theta;
    d * d
}

/// Squared segment distance d(m, t)² (symmetric in its arguments).
#[inline]
fn distance2(m: &Prepared, t: &Prepared, w: f32) -> f32 {
    let (long, short) = if m.len >= t.len { (m, t) } else { (t, m) };
    let d_theta2 = orientation2(m, t, w);
    // Offset of the short segment's midpoint in the long line's frame.
    let (ox, oy) = (short.mx - long.mx, short.my - long.my);
    let along = ox * long.ux + oy * long.uy;
    let perp = -ox * long.uy + oy * long.ux;
    // Projections of both segments on the long line (short one turned parallel).
    let (hl, hs) = (0.5 * long.len, 0.5 * short.len);
    let left = (along - hs) - (-hl);
    let right = (along + hs) - hl;
    let d_par = if left >= 0.0 && right <= 0.0 {
        0.0
    } else {
        left.abs().min(right.abs())
    };
    d_theta2 + d_par * d_par + perp * perp
}

fn directed(from: &[Prepared], to: &[Prepared], w: f32) -> f32 {
    let mut num = 0.0f64;
    let mut den = 0.0f64;
    for m in from {
        let mut best = f32::INFINITY;
        for t in to {
            // Cheap lower bounds first: the orientation term, then the midpoint gap
            // minus the half lengths (the segments cannot be closer than that).
            if orientation2(m, t, w) >= best {
                continue;
            }
            let gap = (m.mx - t.mx).hypot(m.my - t.my) - 0.5 * (m.len + t.len);
            if gap > 0.0 && gap * gap >= best {
                continue;
            }
            best = best.min(distance2(m, t, w));
        }
        num += f64::from(m.len) * f64::from(best.sqrt());
        den += f64::from(m.len);
    }
    if den > 0.0 { (num / den) as f32 } else { 0.0 }
}

/// The line-segment Hausdorff distance H(a, b) in pixels (0 for identical maps).
pub fn line_hausdorff(a: &LineEdgeMap, b: &LineEdgeMap, options: &LineHausdorffOptions) -> f32 {
    let pa: Vec<Prepared> = a
        .segments
        .iter()
        .map(prepare)
        .filter(|p| p.len > 0.0)
        .collect();
    let pb: Vec<Prepared> = b
        .segments
        .iter()
        .map(prepare)
        .filter(|p| p.len > 0.0)
        .collect();
    match (pa.is_empty(), pb.is_empty()) {
        (true, true) => 0.0,
        (true, false) | (false, true) => options.empty_distance,
        (false, false) => {
            let w = options.orientation_weight;
            directed(&pa, &pb, w).max(directed(&pb, &pa, w))
        }
    }
}

/// Similarity of two line edge maps: 1 / (1 + H) with the default weights, in (0, 1],
/// higher = more alike (1 for identical maps).
pub fn line_similarity(a: &LineEdgeMap, b: &LineEdgeMap) -> f32 {
    line_similarity_with(a, b, &LineHausdorffOptions::default())
}

/// [`line_similarity`] with explicit weights.
pub fn line_similarity_with(
    a: &LineEdgeMap,
    b: &LineEdgeMap,
    options: &LineHausdorffOptions,
) -> f32 {
    1.0 / (1.0 + line_hausdorff(a, b, options))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::align::Point;

    /// The obvious version: rotate the shorter segment's end points about its midpoint
    /// with an explicit rotation, then measure end-to-end and point-to-line distances.
    fn slow_distance(m: &Segment, t: &Segment, w: f64) -> f64 {
        let len = |s: &Segment| f64::from(s.length());
        let (long, short) = if len(m) >= len(t) { (m, t) } else { (t, m) };
        let ang = |s: &Segment| f64::from(s.b.y - s.a.y).atan2(f64::from(s.b.x - s.a.x));
        let (al, as_) = (ang(long), ang(short));
        // Rotate short by the smallest angle that makes it parallel to long.
        let mut delta = al - as_;
        while delta > std::f64::consts::FRAC_PI_2 {
            delta -= std::f64::consts::PI;
        }
        while delta < -std::f64::consts::FRAC_PI_2 {
            delta += std::f64::consts::PI;
        }
        let theta = delta.abs();
        let (cx, cy) = (
            0.5 * f64::from(short.a.x + short.b.x),
            0.5 * f64::from(short.a.y + short.b.y),
        );
        let rot = |p: Point| {
            let (x, y) = (f64::from(p.x) - cx, f64::from(p.y) - cy);
            (
                cx + x * delta.cos() - y * delta.sin(),
                cy + x * delta.sin() + y * delta.cos(),
            )
        };
        let (s0, s1) = (rot(short.a), rot(short.b));
        let (l0, l1) = (
            (f64::from(long.a.x), f64::from(long.a.y)),
            (f64::from(long.b.x), f64::from(long.b.y)),
        );
        let (ux, uy) = ((l1.0 - l0.0) / len(long), (l1.1 - l0.1) / len(long));
        // Perpendicular: distance of a rotated end from the long line.
        let perp = ((s0.0 - l0.0) * uy - (s0.1 - l0.1) * ux).abs();
        // Parallel: order the ends along the long line, compare left ends and right ends.
        let proj = |p: (f64, f64)| (p.0 - l0.0) * ux + (p.1 - l0.1) * uy;
        let (mut a0, mut a1) = (proj(l0), proj(l1));
        let (mut b0, mut b1) = (proj(s0), proj(s1));
        if a0 > a1 {
            std::mem::swap(&mut a0, &mut a1);
        }
        if b0 > b1 {
            std::mem::swap(&mut b0, &mut b1);
        }
        let par = if b0 >= a0 && b1 <= a1 {
            0.0
        } else {
            (b0 - a0).abs().min((b1 - a1).abs())
        };
        let dt = w * theta * theta;
        (dt * dt + par * par + perp * perp).sqrt()
    }

    fn slow_hausdorff(a: &LineEdgeMap, b: &LineEdgeMap, w: f64) -> f64 {
        let h = |x: &LineEdgeMap, y: &LineEdgeMap| {
            let mut num = 0.0;
            let mut den = 0.0;
            for m in &x.segments {
                let best = y
                    .segments
                    .iter()
                    .map(|t| slow_distance(m, t, w))
                    .fold(f64::INFINITY, f64::min);
                num += f64::from(m.length()) * best;
                den += f64::from(m.length());
            }
            num / den
        };
        h(a, b).max(h(b, a))
    }

    fn random_map(seed: u64, n: usize) -> LineEdgeMap {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((s >> 33) % 6400) as f32 / 100.0
        };
        let segments = (0..n)
            .map(|_| Segment {
                a: Point::new(next(), next()),
                b: Point::new(next(), next()),
            })
            .collect();
        LineEdgeMap {
            width: 64,
            height: 64,
            segments,
        }
    }

    #[test]
    fn matches_slow_version() {
        let o = LineHausdorffOptions::default();
        for seed in 0..20 {
            let a = random_map(seed, 3 + seed as usize);
            let b = random_map(seed + 100, 5 + seed as usize / 2);
            let fast = line_hausdorff(&a, &b, &o);
            let slow = slow_hausdorff(&a, &b, f64::from(o.orientation_weight));
            assert!(
                (f64::from(fast) - slow).abs() < 1e-3 * (1.0 + slow),
                "{fast} vs {slow}"
            );
        }
    }

    #[test]
    fn identical_is_zero_and_shift_is_measured() {
        let o = LineHausdorffOptions::default();
        let a = random_map(7, 12);
        assert!(line_hausdorff(&a, &a, &o) < 1e-4);
        assert!(line_similarity(&a, &a) > 0.9999);
        // A pure perpendicular shift of one horizontal segment by 3 px costs 3 px.
        let h = |y| LineEdgeMap {
            width: 64,
            height: 64,
            segments: vec![Segment {
                a: Point::new(10.0, y),
                b: Point::new(30.0, y),
            }],
        };
        assert!((line_hausdorff(&h(5.0), &h(8.0), &o) - 3.0).abs() < 1e-5);
        assert!(line_similarity(&h(5.0), &h(6.0)) > line_similarity(&h(5.0), &h(9.0)));
    }

    #[test]
    fn empty_maps_do_not_produce_nan() {
        let o = LineHausdorffOptions::default();
        let e = LineEdgeMap {
            width: 64,
            height: 64,
            segments: vec![],
        };
        let a = random_map(1, 4);
        assert_eq!(line_hausdorff(&e, &e, &o), 0.0);
        assert_eq!(line_hausdorff(&e, &a, &o), o.empty_distance);
        assert!(line_similarity(&e, &a).is_finite());
    }
}
