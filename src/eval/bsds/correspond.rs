//! Pixel correspondence between two boundary maps (the benchmark's `correspondPixels`):
//! a minimum-cost matching of on pixels within a distance, unmatched pixels paying an
//! outlier cost.
//!
//! As in the official code, with `D = max_dist × image diagonal` pixels: two on pixels may
//! be matched when their squared distance is at most `D²`, at the cost `round(100 × distance)`;
//! every pixel left unmatched costs `ceil(100 × outlier_cost × D)`, and the matching
//! minimises the total (see [`super::assign`] for the exact cost model). The official
//! matcher links outliers sparsely (six random outlier edges a node) and breaks ties at
//! random; here the outlier links are complete and ties break deterministically, so both give
//! optimal matchings of the same cost model and the number of matched pixels agrees.
//!
//! The human maps of an image are indexed once ([`TruthIndex`]): a padded map of which
//! annotators have a pixel at each position and a mask of which have one within the distance.
//! Each detected map is then matched against all annotators in one window scan of its pixels
//! near any human boundary. Per annotator, the bipartite graph is split into connected
//! components; each is oriented with its smaller side as the rows, and all are solved in one
//! exact assignment (they are disjoint, so one solve is the same as one per component).

use crate::error::{Error, Result};
use crate::plane::Plane;

use super::assign::{Assignment, AssignmentSolver, SparseCosts};

/// Settings of the correspondence, as in `correspondPixels(bmap1, bmap2, maxDist, outlierCost)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CorrespondOptions {
    /// Largest matching distance as a fraction of the image diagonal (official: 0.0075).
    pub max_dist: f64,
    /// Cost of leaving a pixel unmatched, as a multiple of the largest distance (official: 100).
    pub outlier_cost: f64,
}

impl Default for CorrespondOptions {
    /// The benchmark's settings: 0.0075 of the diagonal, outlier cost 100.
    fn default() -> Self {
        CorrespondOptions {
            max_dist: 0.0075,
            outlier_cost: 100.0,
        }
    }
}

impl CorrespondOptions {
    fn validate(&self) -> Result<()> {
        if !(self.max_dist >= 0.0 && self.max_dist.is_finite()) {
            return Err(Error::Parameter {
                name: "max_dist",
                value: self.max_dist.to_string(),
                expected: "a finite fraction of the diagonal >= 0",
            });
        }
        if !(self.outlier_cost > 1.0 && self.outlier_cost.is_finite()) {
            return Err(Error::Parameter {
                name: "outlier_cost",
                value: self.outlier_cost.to_string(),
                expected: "a finite multiple of the distance > 1",
            });
        }
        Ok(())
    }
}

/// A binary boundary map with the list of its on pixels (raster order).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BoundaryMap {
    width: usize,
    height: usize,
    mask: Vec<u8>,
    on: Vec<u32>,
}

impl BoundaryMap {
    /// A map of `plane`'s non-zero pixels.
    pub fn from_plane(plane: &Plane<u8>) -> Self {
        let mut m = BoundaryMap::default();
        m.set_from_plane(plane);
        m
    }

    /// Refills this map from `plane`, keeping the allocations.
    pub fn set_from_plane(&mut self, plane: &Plane<u8>) {
        self.width = plane.width();
        self.height = plane.height();
        self.mask.clear();
        self.mask
            .extend(plane.data().iter().map(|&v| u8::from(v != 0)));
        self.on.clear();
        self.on.extend(
            self.mask
                .iter()
                .enumerate()
                .filter(|&(_, &v)| v != 0)
                .map(|(i, _)| i as u32),
        );
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of on pixels.
    pub fn count(&self) -> usize {
        self.on.len()
    }

    /// Linear indices (`y * width + x`) of the on pixels, ascending.
    pub fn on_pixels(&self) -> &[u32] {
        &self.on
    }

    /// Whether pixel `index` (`y * width + x`) is on.
    pub fn is_on(&self, index: usize) -> bool {
        self.mask.get(index).is_some_and(|&v| v != 0)
    }
}

/// The largest number of annotators a [`TruthIndex`] holds (one bit each).
pub const MAX_ANNOTATORS: usize = 64;

const UNSET: u32 = u32::MAX;

/// The matching geometry of one image size and one set of options.
#[derive(Clone, Debug, PartialEq)]
struct Geometry {
    width: usize,
    height: usize,
    radius: usize,
    stride: usize,
    /// Window offsets `(delta in the padded buffer, cost)` within the distance, cheapest first.
    offsets: Vec<(isize, u32)>,
    outlier: u32,
}

impl Geometry {
    fn new(width: usize, height: usize, opts: &CorrespondOptions) -> Self {
        let diag = ((width * width + height * height) as f64).sqrt();
        let max_dist = opts.max_dist * diag;
        let radius = max_dist.ceil() as usize;
        let stride = width + 2 * radius;
        let r = radius as isize;
        let mut offsets = Vec::new();
        for dy in -r..=r {
            for dx in -r..=r {
                let d2 = (dx * dx + dy * dy) as f64;
                if d2 <= max_dist * max_dist {
                    let cost = (d2.sqrt() * 100.0).round() as u32;
                    offsets.push((dy, dx, cost));
                }
            }
        }
        offsets.sort_by_key(|&(dy, dx, w)| (w, dy, dx));
        Geometry {
            width,
            height,
            radius,
            stride,
            offsets: offsets
                .into_iter()
                .map(|(dy, dx, w)| (dy * stride as isize + dx, w))
                .collect(),
            // Capped so that sums of path costs cannot overflow.
            outlier: (opts.outlier_cost * max_dist * 100.0)
                .ceil()
                .min(f64::from(u32::MAX / 4)) as u32,
        }
    }

    /// Position of pixel `p` (`y * width + x`) in the padded buffers.
    #[inline]
    fn padded(&self, p: u32) -> usize {
        let (x, y) = (p as usize % self.width, p as usize / self.width);
        (y + self.radius) * self.stride + x + self.radius
    }

    fn padded_len(&self) -> usize {
        self.stride * (self.height + 2 * self.radius)
    }
}

/// The human boundary maps of one image, indexed for repeated matching.
#[derive(Clone, Debug)]
pub struct TruthIndex {
    geometry: Geometry,
    options: CorrespondOptions,
    /// On pixels of each annotator (linear indices).
    pixels: Vec<Vec<u32>>,
    /// Per annotator, the node id (rank in `pixels`) at each padded position, UNSET elsewhere.
    ids: Vec<Vec<u32>>,
    /// Per padded position, bit k set when annotator k has a pixel there.
    bits: Vec<u64>,
    /// Per image pixel, bit k set when annotator k has a pixel within the distance.
    near: Vec<u64>,
}

impl TruthIndex {
    /// Indexes `annotators` (all of one size, at most [`MAX_ANNOTATORS`]) for matching with
    /// `opts`.
    pub fn new(annotators: &[BoundaryMap], opts: &CorrespondOptions) -> Result<Self> {
        opts.validate()?;
        if annotators.len() > MAX_ANNOTATORS {
            return Err(Error::Parameter {
                name: "annotators",
                value: annotators.len().to_string(),
                expected: "at most 64 boundary maps per image",
            });
        }
        let (w, h) = annotators
            .first()
            .map(|a| (a.width, a.height))
            .unwrap_or((0, 0));
        for a in annotators {
            if (a.width, a.height) != (w, h) {
                return Err(Error::Shape {
                    what: "annotator boundary maps",
                    expected: format!("{w}x{h}"),
                    got: format!("{}x{}", a.width, a.height),
                });
            }
        }
        let geometry = Geometry::new(w, h, opts);
        let len = geometry.padded_len();
        let mut bits = vec![0u64; len];
        let mut ids = Vec::with_capacity(annotators.len());
        for (k, a) in annotators.iter().enumerate() {
            let mut id = vec![UNSET; len];
            for (rank, &p) in a.on.iter().enumerate() {
                let q = geometry.padded(p);
                id[q] = rank as u32;
                bits[q] |= 1 << k;
            }
            ids.push(id);
        }
        // Dilate: a pixel is near annotator k when some window offset reaches its pixels.
        let mut near = vec![0u64; w * h];
        let mut near_padded = vec![0u64; len];
        for (k, a) in annotators.iter().enumerate() {
            for &p in &a.on {
                let q = geometry.padded(p) as isize;
                for &(delta, _) in &geometry.offsets {
                    near_padded[(q + delta) as usize] |= 1 << k;
                }
            }
        }
        for y in 0..h {
            for x in 0..w {
                near[y * w + x] = near_padded[geometry.padded((y * w + x) as u32)];
            }
        }
        Ok(TruthIndex {
            geometry,
            options: *opts,
            pixels: annotators.iter().map(|a| a.on.clone()).collect(),
            ids,
            bits,
            near,
        })
    }

    /// Number of annotators.
    pub fn annotators(&self) -> usize {
        self.pixels.len()
    }

    /// Number of boundary pixels of annotator `k` (0 when out of range).
    pub fn count(&self, k: usize) -> usize {
        self.pixels.get(k).map_or(0, Vec::len)
    }

    /// `(width, height)`.
    pub fn dims(&self) -> (usize, usize) {
        (self.geometry.width, self.geometry.height)
    }

    /// The options the index was built with.
    pub fn options(&self) -> &CorrespondOptions {
        &self.options
    }
}

/// The matching of one detected map against every annotator of a [`TruthIndex`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Matching {
    /// For each detected on pixel ([`BoundaryMap::on_pixels`] order): bit k set when it is
    /// matched to a pixel of annotator k.
    pub detected: Vec<u64>,
    /// Per annotator, for each of its pixels: matched?
    pub truth: Vec<Vec<bool>>,
    /// Per annotator, the number of matched pairs.
    pub matched: Vec<usize>,
    /// Per annotator, the sum of the matched pairs' costs, `round(100 × distance)` each.
    pub distance_cost: Vec<i64>,
}

/// Which on pixels of two maps found a partner (the two-map form of [`Matching`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Correspondence {
    /// For each on pixel of the first map (in [`BoundaryMap::on_pixels`] order): matched?
    pub matched1: Vec<bool>,
    /// For each on pixel of the second map: matched?
    pub matched2: Vec<bool>,
    /// Number of matched pairs.
    pub matched: usize,
    /// Sum of the matched pairs' costs, `round(100 × distance)` each.
    pub distance_cost: i64,
}

/// Reusable buffers for [`Corresponder::match_into`].
#[derive(Clone, Debug, Default)]
pub struct Corresponder {
    /// Per annotator: edges `(local detected node, human pixel rank, cost)`.
    edges: Vec<Vec<(u32, u32, u32)>>,
    /// Per annotator: local detected node → index among the detected on pixels.
    detected_nodes: Vec<Vec<u32>>,
    /// Per annotator: last detected pixel given a local node, and that node.
    last: Vec<(u32, u32)>,
    parent: Vec<u32>,
    /// Per component root: (detected nodes, human nodes) counts, then the orientation.
    sides: Vec<(u32, u32)>,
    /// Node → row or column id in the combined problem.
    slot: Vec<u32>,
    /// Row id → node, column id → node.
    row_nodes: Vec<u32>,
    col_nodes: Vec<u32>,
    problem: SparseCosts,
    solver: AssignmentSolver,
    assignment: Assignment,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[parent[x as usize] as usize];
        parent[x as usize] = p;
        x = p;
    }
    x
}

impl Corresponder {
    /// A corresponder with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Matches the on pixels of `detected` against each annotator of `truth` separately;
    /// writes into `out`. Fails when the sizes differ.
    pub fn match_into(
        &mut self,
        truth: &TruthIndex,
        detected: &BoundaryMap,
        out: &mut Matching,
    ) -> Result<()> {
        let g = &truth.geometry;
        if (detected.width, detected.height) != (g.width, g.height) {
            return Err(Error::Shape {
                what: "detected boundary map against the ground truth",
                expected: format!("{}x{}", g.width, g.height),
                got: format!("{}x{}", detected.width, detected.height),
            });
        }
        let na = truth.annotators();
        out.detected.clear();
        out.detected.resize(detected.count(), 0);
        out.truth.resize_with(na, Vec::new);
        for (t, px) in out.truth.iter_mut().zip(&truth.pixels) {
            t.clear();
            t.resize(px.len(), false);
        }
        out.matched.clear();
        out.matched.resize(na, 0);
        out.distance_cost.clear();
        out.distance_cost.resize(na, 0);
        self.edges.resize_with(na, Vec::new);
        self.detected_nodes.resize_with(na, Vec::new);
        self.last.clear();
        self.last.resize(na, (UNSET, UNSET));
        for k in 0..na {
            self.edges[k].clear();
            self.detected_nodes[k].clear();
        }

        // One window scan of the detected pixels near some human boundary gives the edges
        // for every annotator, grouped by detected pixel, cheapest first.
        for (i, &p) in detected.on.iter().enumerate() {
            let near = truth.near[p as usize];
            if near == 0 {
                continue;
            }
            let q = g.padded(p) as isize;
            for &(delta, cost) in &g.offsets {
                let pos = (q + delta) as usize;
                let mut b = truth.bits[pos] & near;
                while b != 0 {
                    let k = b.trailing_zeros() as usize;
                    b &= b - 1;
                    let (last_i, last_node) = &mut self.last[k];
                    if *last_i != i as u32 {
                        *last_i = i as u32;
                        *last_node = self.detected_nodes[k].len() as u32;
                        self.detected_nodes[k].push(i as u32);
                    }
                    self.edges[k].push((*last_node, truth.ids[k][pos], cost));
                }
            }
        }

        for k in 0..na {
            self.solve_annotator(k, truth, out)?;
        }
        Ok(())
    }

    /// Solves annotator `k`'s matching exactly, component by component in one problem.
    fn solve_annotator(&mut self, k: usize, truth: &TruthIndex, out: &mut Matching) -> Result<()> {
        let edges = &self.edges[k];
        if edges.is_empty() {
            return Ok(());
        }
        let n1 = self.detected_nodes[k].len();
        let n2 = truth.pixels[k].len();
        let n = n1 + n2;
        // Components over detected nodes [0, n1) and human nodes [n1, n1 + n2).
        self.parent.clear();
        self.parent.extend(0..n as u32);
        for &(a, b, _) in edges {
            let ra = find(&mut self.parent, a);
            let rb = find(&mut self.parent, b + n1 as u32);
            if ra != rb {
                self.parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
        // Count each component's sides: every detected node has an edge; human nodes count
        // once, when first seen.
        self.sides.clear();
        self.sides.resize(n, (0, 0));
        self.slot.clear();
        self.slot.resize(n, UNSET);
        for v in 0..n1 {
            let root = find(&mut self.parent, v as u32) as usize;
            self.sides[root].0 += 1;
        }
        for &(_, b, _) in edges {
            let v = b as usize + n1;
            if self.slot[v] == UNSET {
                self.slot[v] = 0;
                let root = find(&mut self.parent, v as u32) as usize;
                self.sides[root].1 += 1;
            }
        }
        // Rows are each component's smaller side: fewer insertions, fewer rows unmatched.
        let rows_are_detected = |sides: &[(u32, u32)], root: usize| {
            let (d, h) = sides[root];
            d <= h
        };
        self.row_nodes.clear();
        self.col_nodes.clear();
        for v in 0..n {
            let is_detected = v < n1;
            if !is_detected && self.slot[v] == UNSET {
                continue;
            }
            let root = find(&mut self.parent, v as u32) as usize;
            if rows_are_detected(&self.sides, root) == is_detected {
                self.slot[v] = self.row_nodes.len() as u32;
                self.row_nodes.push(v as u32);
            } else {
                self.slot[v] = self.col_nodes.len() as u32;
                self.col_nodes.push(v as u32);
            }
        }
        let (slot, parent, sides) = (&self.slot, &self.parent, &self.sides);
        let root_of = |mut x: u32| {
            while parent[x as usize] != x {
                x = parent[x as usize];
            }
            x as usize
        };
        self.problem.fill_from_triples(
            self.row_nodes.len(),
            self.col_nodes.len(),
            edges.iter().map(|&(a, b, c)| {
                let hb = b + n1 as u32;
                if rows_are_detected(sides, root_of(a)) {
                    (slot[a as usize], slot[hb as usize], c)
                } else {
                    (slot[hb as usize], slot[a as usize], c)
                }
            }),
        )?;
        self.solver
            .solve_into(&self.problem, truth.geometry.outlier, &mut self.assignment);
        out.matched[k] = self.assignment.matched;
        out.distance_cost[k] = self.assignment.edge_cost;
        for (r, c) in self.assignment.row_to_col.iter().enumerate() {
            if let Some(c) = *c {
                let (vr, vc) = (
                    self.row_nodes[r] as usize,
                    self.col_nodes[c as usize] as usize,
                );
                let (d, h) = if vr < n1 { (vr, vc) } else { (vc, vr) };
                out.detected[self.detected_nodes[k][d] as usize] |= 1 << k;
                out.truth[k][h - n1] = true;
            }
        }
        Ok(())
    }
}

/// Matches two boundary planes (non-zero = on); see [`Corresponder::match_into`].
///
/// ```
/// use wavegate::{Plane, eval::bsds::correspond::{correspond_pixels, CorrespondOptions}};
/// # fn main() -> wavegate::Result<()> {
/// // Two vertical lines one pixel apart in a 100×100 image (tolerance 1.06 pixels).
/// let a = Plane::from_fn(100, 100, |x, y| u8::from(x == 50 && y < 20));
/// let b = Plane::from_fn(100, 100, |x, y| u8::from(x == 51 && y < 30));
/// let c = correspond_pixels(&a, &b, &CorrespondOptions::default())?;
/// assert_eq!(c.matched, 20);
/// # Ok(()) }
/// ```
pub fn correspond_pixels(
    map1: &Plane<u8>,
    map2: &Plane<u8>,
    opts: &CorrespondOptions,
) -> Result<Correspondence> {
    let (m1, m2) = (BoundaryMap::from_plane(map1), BoundaryMap::from_plane(map2));
    let truth = TruthIndex::new(std::slice::from_ref(&m2), opts)?;
    let mut m = Matching::default();
    Corresponder::new().match_into(&truth, &m1, &mut m)?;
    Ok(Correspondence {
        matched1: m.detected.iter().map(|&b| b != 0).collect(),
        matched2: m.truth.pop().unwrap_or_default(),
        matched: m.matched[0],
        distance_cost: m.distance_cost[0],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::bsds::assign::{Edge, solve};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The obvious version: every pair of on pixels within the distance, one global problem.
    fn reference(a: &Plane<u8>, b: &Plane<u8>, opts: &CorrespondOptions) -> (usize, i64) {
        let (w, h) = a.dims();
        let d = opts.max_dist * ((w * w + h * h) as f64).sqrt();
        let on = |p: &Plane<u8>| -> Vec<(i64, i64)> {
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .filter(|&(x, y)| p.get(x, y) != 0)
                .map(|(x, y)| (x as i64, y as i64))
                .collect()
        };
        let (pa, pb) = (on(a), on(b));
        let mut edges = Vec::new();
        for (i, &(xa, ya)) in pa.iter().enumerate() {
            for (j, &(xb, yb)) in pb.iter().enumerate() {
                let d2 = ((xa - xb).pow(2) + (ya - yb).pow(2)) as f64;
                if d2 <= d * d {
                    edges.push(Edge {
                        row: i as u32,
                        col: j as u32,
                        cost: (d2.sqrt() * 100.0).round() as u32,
                    });
                }
            }
        }
        let p = SparseCosts::from_edges(pa.len(), pb.len(), &edges).unwrap();
        let outlier = (opts.outlier_cost * d * 100.0).ceil() as u32;
        let s = solve(&p, outlier);
        (s.matched, s.edge_cost)
    }

    #[test]
    fn identical_maps_match_fully_at_zero_cost() {
        let a = Plane::from_fn(50, 40, |x, y| u8::from((x * 7 + y * 3) % 11 == 0));
        let c = correspond_pixels(&a, &a, &CorrespondOptions::default()).unwrap();
        assert_eq!(c.matched, c.matched1.len());
        assert_eq!(c.distance_cost, 0);
    }

    #[test]
    fn far_apart_pixels_do_not_match() {
        let a = Plane::from_fn(100, 100, |x, y| u8::from(x == 10 && y == 10));
        let b = Plane::from_fn(100, 100, |x, y| u8::from(x == 12 && y == 10));
        // Tolerance 0.0075 * 141.4 = 1.06 pixels: 2 pixels apart is too far.
        let c = correspond_pixels(&a, &b, &CorrespondOptions::default()).unwrap();
        assert_eq!(c.matched, 0);
        let loose = CorrespondOptions {
            max_dist: 0.015,
            ..CorrespondOptions::default()
        };
        let c = correspond_pixels(&a, &b, &loose).unwrap();
        assert_eq!((c.matched, c.distance_cost), (1, 200));
    }

    #[test]
    fn bad_arguments_are_errors() {
        let a = Plane::<u8>::new(4, 4);
        let b = Plane::<u8>::new(5, 4);
        assert!(correspond_pixels(&a, &b, &CorrespondOptions::default()).is_err());
        let bad = CorrespondOptions {
            outlier_cost: 1.0,
            ..CorrespondOptions::default()
        };
        assert!(correspond_pixels(&a, &a, &bad).is_err());
        let bad = CorrespondOptions {
            max_dist: f64::NAN,
            ..CorrespondOptions::default()
        };
        assert!(correspond_pixels(&a, &a, &bad).is_err());
    }

    #[test]
    fn agrees_with_the_global_all_pairs_problem() {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let mut corr = Corresponder::new();
        let mut out = Matching::default();
        for case in 0..150 {
            let w = rng.random_range(5..60);
            let h = rng.random_range(5..60);
            let da: f64 = rng.random_range(0.0..0.3);
            let a = Plane::from_fn(w, h, |_, _| u8::from(rng.random_bool(da)));
            let truth: Vec<Plane<u8>> = (0..rng.random_range(1..5))
                .map(|_| {
                    let db: f64 = rng.random_range(0.0..0.3);
                    Plane::from_fn(w, h, |_, _| u8::from(rng.random_bool(db)))
                })
                .collect();
            let opts = CorrespondOptions {
                max_dist: rng.random_range(0.0..0.08),
                ..CorrespondOptions::default()
            };
            let maps: Vec<BoundaryMap> = truth.iter().map(BoundaryMap::from_plane).collect();
            let index = TruthIndex::new(&maps, &opts).unwrap();
            let ma = BoundaryMap::from_plane(&a);
            corr.match_into(&index, &ma, &mut out).unwrap();
            for (k, b) in truth.iter().enumerate() {
                let (matched, cost) = reference(&a, b, &opts);
                assert_eq!(
                    (out.matched[k], out.distance_cost[k]),
                    (matched, cost),
                    "case {case} annotator {k}"
                );
                let bit = 1u64 << k;
                assert_eq!(
                    out.detected.iter().filter(|&&m| m & bit != 0).count(),
                    matched
                );
                assert_eq!(out.truth[k].iter().filter(|&&m| m).count(), matched);
            }
            // The two-map form agrees.
            let c = correspond_pixels(&a, &truth[0], &opts).unwrap();
            assert_eq!(
                (c.matched, c.distance_cost),
                (out.matched[0], out.distance_cost[0])
            );
        }
    }

    #[test]
    fn matched_pairs_are_within_the_distance() {
        // Check the actual pairs through a one-pixel-per-row layout: a diagonal against a
        // shifted diagonal; every matched pixel has a partner within the tolerance.
        let (w, h) = (300, 200);
        let a = Plane::from_fn(w, h, |x, y| u8::from(x == y + 10));
        let b = Plane::from_fn(w, h, |x, y| u8::from(x == y + 13 || (x == 250 && y > 150)));
        let c = correspond_pixels(&a, &b, &CorrespondOptions::default()).unwrap();
        // Tolerance 0.0075 × 360.6 = 2.7 pixels. The shifted diagonal's pixels are 3 apart
        // horizontally but √5 = 2.24 apart along (2, −1): all match except near the ends,
        // each at cost 224, and none of the vertical segment's pixels far to the right.
        assert!(c.matched >= 180, "{}", c.matched);
        assert_eq!(c.distance_cost, c.matched as i64 * 224);
        assert!(c.matched <= 200);
    }
}
