//! The line edge map of a face (Gao & Leung 2002): wavelet edges of the normalised crop,
//! thinned by the edge detector's non-maximum suppression and hysteresis (`crate::edges`),
//! linked into 8-connected pixel chains
//! and approximated by polygons (Douglas-Peucker), whose sides are the line segments.

use crate::edges::hysteresis::{
    AutoThresholdOptions, Thresholds, auto_thresholds_with, hysteresis,
};
use crate::edges::nms::non_max_suppression;
use crate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_edges};
use crate::face::NormalisedFace;
use crate::face::align::Point;
use crate::plane::Plane;

/// One straight segment of the line edge map, in crop pixels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Segment {
    /// First end.
    pub a: Point,
    /// Second end.
    pub b: Point,
}

impl Segment {
    /// Length in pixels.
    pub fn length(&self) -> f32 {
        (self.b.x - self.a.x).hypot(self.b.y - self.a.y)
    }

    /// Midpoint.
    pub fn midpoint(&self) -> Point {
        Point::new(0.5 * (self.a.x + self.b.x), 0.5 * (self.a.y + self.b.y))
    }
}

/// A face's line edge map: the segments and the crop size they live in.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LineEdgeMap {
    /// Crop width in pixels.
    pub width: usize,
    /// Crop height in pixels.
    pub height: usize,
    /// The line segments.
    pub segments: Vec<Segment>,
}

/// Settings of the line edge map.
#[derive(Clone, Debug, PartialEq)]
pub struct LineOptions {
    /// Wavelet edge detector settings.
    pub edges: WaveletEdgeOptions,
    /// Fraction of thinned edge pixels kept as strong seeds (the top fraction by strength,
    /// from the histogram of [`auto_thresholds_with`]).
    pub strong_fraction: f32,
    /// Weak threshold as a fraction of the strong one (hysteresis).
    pub weak_ratio: f32,
    /// Douglas-Peucker tolerance in pixels.
    pub tolerance: f32,
    /// Chains with fewer pixels are dropped.
    pub min_chain: usize,
}

impl Default for LineOptions {
    fn default() -> Self {
        LineOptions {
            edges: WaveletEdgeOptions::default(),
            strong_fraction: 0.3,
            weak_ratio: 0.5,
            tolerance: 1.0,
            min_chain: 4,
        }
    }
}

/// The line edge map of a normalised face with default options.
pub fn line_edge_map(face: &NormalisedFace) -> LineEdgeMap {
    line_edge_map_with(face, &LineOptions::default())
}

/// Maps the Tan-Triggs crop (values in (-τ, τ)) to 8-bit grey for the edge detector.
pub fn crop_to_u8(crop: &Plane<f32>) -> Plane<u8> {
    let lo = crop.data().iter().copied().fold(f32::INFINITY, f32::min);
    let hi = crop
        .data()
        .iter()
        .copied()
        .fold(f32::NEG_INFINITY, f32::max);
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return Plane::new(crop.width(), crop.height());
    }
    crop.map(|v| ((v - lo) / span * 255.0).round().clamp(0.0, 255.0) as u8)
}

/// The line edge map with explicit options.
pub fn line_edge_map_with(face: &NormalisedFace, options: &LineOptions) -> LineEdgeMap {
    let (w, h) = face.crop.dims();
    let grey = crop_to_u8(&face.crop);
    let Ok(edges) = wavelet_edges(&grey, &options.edges) else {
        return LineEdgeMap {
            width: w,
            height: h,
            segments: Vec::new(),
        };
    };
    let thin = non_max_suppression(&edges);
    let auto = auto_thresholds_with(
        &thin,
        &AutoThresholdOptions {
            high_quantile: 1.0 - options.strong_fraction.clamp(0.0, 1.0),
            low_ratio: options.weak_ratio,
        },
    );
    // A zero weak threshold would grow edges through the suppressed (zero) pixels.
    let t = Thresholds {
        low: auto.low.max(f32::MIN_POSITIVE),
        high: auto.high.max(f32::MIN_POSITIVE),
    };
    let binary = hysteresis(&thin, t);
    let chains = link_chains(&binary);
    let mut segments = Vec::new();
    for chain in chains.iter().filter(|c| c.len() >= options.min_chain) {
        let poly = douglas_peucker(chain, options.tolerance);
        for pair in poly.windows(2) {
            let s = Segment {
                a: pair[0],
                b: pair[1],
            };
            if s.length() > 0.0 {
                segments.push(s);
            }
        }
    }
    LineEdgeMap {
        width: w,
        height: h,
        segments,
    }
}

/// The 8 neighbours of (x, y) inside a w×h grid, 4-neighbours first.
fn neighbours(x: usize, y: usize, w: usize, h: usize) -> impl Iterator<Item = (usize, usize)> {
    const OFFS: [(isize, isize); 8] = [
        (1, 0),
        (0, 1),
        (-1, 0),
        (0, -1),
        (1, 1),
        (-1, 1),
        (-1, -1),
        (1, -1),
    ];
    OFFS.iter().filter_map(move |&(dx, dy)| {
        let nx = x as isize + dx;
        let ny = y as isize + dy;
        (nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h)
            .then_some((nx as usize, ny as usize))
    })
}

/// Links the set pixels of a binary map into chains of 8-connected pixels: chains start at
/// end points (pixels with one set neighbour) and follow unvisited neighbours; closed
/// curves left over are then traced from any of their pixels. Every set pixel ends up in
/// exactly one chain.
pub fn link_chains(binary: &Plane<u8>) -> Vec<Vec<Point>> {
    let (w, h) = binary.dims();
    let mut visited = Plane::<u8>::new(w, h);
    let mut chains = Vec::new();
    let set = |x: usize, y: usize| binary.get(x, y) != 0;
    let degree = |x: usize, y: usize| neighbours(x, y, w, h).filter(|&(a, b)| set(a, b)).count();
    for pass in 0..2 {
        for y in 0..h {
            for x in 0..w {
                if !set(x, y) || visited.get(x, y) != 0 || (pass == 0 && degree(x, y) > 1) {
                    continue;
                }
                let mut chain = vec![Point::new(x as f32, y as f32)];
                visited.set(x, y, 1);
                let (mut cx, mut cy) = (x, y);
                while let Some((nx, ny)) =
                    neighbours(cx, cy, w, h).find(|&(a, b)| set(a, b) && visited.get(a, b) == 0)
                {
                    visited.set(nx, ny, 1);
                    chain.push(Point::new(nx as f32, ny as f32));
                    (cx, cy) = (nx, ny);
                }
                chains.push(chain);
            }
        }
    }
    chains
}

/// Distance from `p` to the segment `a`-`b`.
pub fn point_segment_distance(p: Point, a: Point, b: Point) -> f32 {
    let (vx, vy) = (b.x - a.x, b.y - a.y);
    let len2 = vx * vx + vy * vy;
    let t = if len2 > 0.0 {
        (((p.x - a.x) * vx + (p.y - a.y) * vy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.x - (a.x + t * vx)).hypot(p.y - (a.y + t * vy))
}

/// Douglas-Peucker polygonal approximation: keeps the end points and, recursively, the
/// point farthest from the chord while that distance exceeds `tolerance`. Iterative, so
/// long chains cannot overflow the stack.
pub fn douglas_peucker(points: &[Point], tolerance: f32) -> Vec<Point> {
    if points.len() < 3 {
        return points.to_vec();
    }
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut stack = vec![(0usize, points.len() - 1)];
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let (mut far, mut dmax) = (i, -1.0f32);
        for (k, &p) in points.iter().enumerate().take(j).skip(i + 1) {
            let d = point_segment_distance(p, points[i], points[j]);
            if d > dmax {
                dmax = d;
                far = k;
            }
        }
        if dmax > tolerance {
            keep[far] = true;
            stack.push((i, far));
            stack.push((far, j));
        }
    }
    points
        .iter()
        .zip(&keep)
        .filter_map(|(&p, &k)| k.then_some(p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook recursive Douglas-Peucker.
    fn dp_recursive(points: &[Point], tol: f32) -> Vec<Point> {
        if points.len() < 3 {
            return points.to_vec();
        }
        let (a, b) = (points[0], points[points.len() - 1]);
        let (mut far, mut dmax) = (0, -1.0);
        for (k, &p) in points.iter().enumerate().take(points.len() - 1).skip(1) {
            let d = point_segment_distance(p, a, b);
            if d > dmax {
                dmax = d;
                far = k;
            }
        }
        if dmax > tol {
            let mut left = dp_recursive(&points[..=far], tol);
            let right = dp_recursive(&points[far..], tol);
            left.pop();
            left.extend(right);
            left
        } else {
            vec![a, b]
        }
    }

    fn wiggly(n: usize, seed: u64) -> Vec<Point> {
        let mut s = seed;
        let mut p = Point::new(0.0, 0.0);
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                let dx = ((s >> 33) % 3) as f32 - 0.5;
                let dy = ((s >> 40) % 3) as f32 - 1.0;
                p = Point::new(p.x + dx, p.y + dy);
                p
            })
            .collect()
    }

    #[test]
    fn douglas_peucker_matches_recursive_and_bounds_error() {
        for seed in 0..30 {
            let pts = wiggly(5 + seed as usize * 7, seed);
            for tol in [0.5f32, 1.0, 2.5] {
                let fast = douglas_peucker(&pts, tol);
                assert_eq!(fast, dp_recursive(&pts, tol), "seed {seed} tol {tol}");
                // Brute force: every input point lies within tol of the polyline.
                for &p in &pts {
                    let d = fast
                        .windows(2)
                        .map(|s| point_segment_distance(p, s[0], s[1]))
                        .fold(f32::INFINITY, f32::min);
                    assert!(d <= tol + 1e-4, "point {p:?} is {d} from the polyline");
                }
            }
        }
    }

    #[test]
    fn straight_chain_is_one_segment() {
        let pts: Vec<Point> = (0..20).map(|i| Point::new(i as f32, 3.0)).collect();
        assert_eq!(douglas_peucker(&pts, 0.5), vec![pts[0], pts[19]]);
    }

    #[test]
    fn chains_cover_every_pixel_once() {
        let mut b = Plane::<u8>::new(20, 20);
        for i in 2..18 {
            b.set(i, 5, 1); // a line
            b.set(10, i, 1); // a crossing line
        }
        for (x, y) in [(3, 14), (4, 14), (4, 15), (3, 15)] {
            b.set(x, y, 1); // a closed blob
        }
        let chains = link_chains(&b);
        let total: usize = chains.iter().map(Vec::len).sum();
        let set = b.data().iter().filter(|&&v| v != 0).count();
        assert_eq!(total, set);
        let mut seen = std::collections::HashSet::new();
        for c in &chains {
            for w in c.windows(2) {
                let (dx, dy) = ((w[1].x - w[0].x).abs(), (w[1].y - w[0].y).abs());
                assert!(dx <= 1.0 && dy <= 1.0, "chain jumps");
            }
            for p in c {
                assert!(seen.insert((p.x as i32, p.y as i32)));
            }
        }
    }
}
