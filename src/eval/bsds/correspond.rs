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
//! The bipartite graph is split into connected components, each solved exactly with the
//! smaller side as rows.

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

/// Which on pixels of each map found a partner.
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

const UNSET: u32 = u32::MAX;

/// Reusable buffers and the distance table for [`Corresponder::correspond_into`].
#[derive(Clone, Debug, Default)]
pub struct Corresponder {
    /// Cached geometry: (width, height, options) the tables below were built for.
    key: Option<(usize, usize, u64, u64)>,
    radius: usize,
    /// Window offsets `(dx, dy, cost)` within the distance, cheapest first.
    offsets: Vec<(isize, isize, u32)>,
    outlier: u32,
    /// Node id of each pixel of the scanned-against map, padded by `radius` on every side.
    ids: Vec<u32>,
    /// Edges `(node of the first map, node of the second map, cost)`.
    edges: Vec<(u32, u32, u32)>,
    parent: Vec<u32>,
    comp_start: Vec<u32>,
    comp_nodes: Vec<u32>,
    local: Vec<u32>,
    adjacency_start1: Vec<u32>,
    adjacency1: Vec<(u32, u32)>,
    adjacency_start2: Vec<u32>,
    adjacency2: Vec<(u32, u32)>,
    problem: SparseCosts,
    solver: AssignmentSolver,
    assignment: Assignment,
    rows: Vec<u32>,
    cols: Vec<u32>,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

impl Corresponder {
    /// A corresponder with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    fn prepare(&mut self, width: usize, height: usize, opts: &CorrespondOptions) {
        let key = (
            width,
            height,
            opts.max_dist.to_bits(),
            opts.outlier_cost.to_bits(),
        );
        if self.key == Some(key) {
            return;
        }
        self.key = Some(key);
        let diag = ((width * width + height * height) as f64).sqrt();
        let max_dist = opts.max_dist * diag;
        let r = max_dist.ceil() as usize;
        self.radius = r;
        self.offsets.clear();
        let ri = r as isize;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let d2 = (dx * dx + dy * dy) as f64;
                if d2 <= max_dist * max_dist {
                    self.offsets
                        .push((dx, dy, (d2.sqrt() * 100.0).round() as u32));
                }
            }
        }
        self.offsets.sort_by_key(|&(dx, dy, w)| (w, dy, dx));
        self.outlier = (opts.outlier_cost * max_dist * 100.0)
            .ceil()
            .min(u32::MAX as f64 / 4.0) as u32;
        self.ids.clear();
        self.ids.resize((width + 2 * r) * (height + 2 * r), UNSET);
    }

    /// Matches the on pixels of `map1` with those of `map2`; writes into `out`.
    ///
    /// Fails when the maps differ in size or the options are out of range.
    pub fn correspond_into(
        &mut self,
        map1: &BoundaryMap,
        map2: &BoundaryMap,
        opts: &CorrespondOptions,
        out: &mut Correspondence,
    ) -> Result<()> {
        opts.validate()?;
        if (map1.width, map1.height) != (map2.width, map2.height) {
            return Err(Error::Shape {
                what: "boundary maps to correspond",
                expected: format!("{}x{}", map1.width, map1.height),
                got: format!("{}x{}", map2.width, map2.height),
            });
        }
        let (w, h) = (map1.width, map1.height);
        let (n1, n2) = (map1.count(), map2.count());
        out.matched1.clear();
        out.matched1.resize(n1, false);
        out.matched2.clear();
        out.matched2.resize(n2, false);
        out.matched = 0;
        out.distance_cost = 0;
        if n1 == 0 || n2 == 0 {
            return Ok(());
        }
        self.prepare(w, h, opts);
        let r = self.radius;
        let stride = w + 2 * r;

        // Index the larger map's pixels, scan the window around each pixel of the smaller.
        let swap = n1 < n2;
        let (indexed, scanned) = if swap { (map2, map1) } else { (map1, map2) };
        let padded = |p: u32| {
            let (x, y) = (p as usize % w, p as usize / w);
            (y + r) * stride + x + r
        };
        for (k, &p) in indexed.on.iter().enumerate() {
            self.ids[padded(p)] = k as u32;
        }
        self.edges.clear();
        for (s, &p) in scanned.on.iter().enumerate() {
            // The padding keeps every window inside the buffer, holding UNSET outside the image.
            let base = padded(p) as isize;
            for &(dx, dy, cost) in &self.offsets {
                let id = self.ids[(base + dy * stride as isize + dx) as usize];
                if id != UNSET {
                    let e = if swap {
                        (s as u32, id, cost)
                    } else {
                        (id, s as u32, cost)
                    };
                    self.edges.push(e);
                }
            }
        }
        for &p in &indexed.on {
            self.ids[padded(p)] = UNSET;
        }
        if self.edges.is_empty() {
            return Ok(());
        }

        // Connected components over nodes [0, n1) ∪ [n1, n1 + n2).
        let n = n1 + n2;
        self.parent.clear();
        self.parent.extend(0..n as u32);
        for &(a, b, _) in &self.edges {
            let ra = find(&mut self.parent, a);
            let rb = find(&mut self.parent, b + n1 as u32);
            if ra != rb {
                self.parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
        // Group the nodes that have edges by component root (counting sort).
        self.comp_start.clear();
        self.comp_start.resize(n + 1, 0);
        let mut has_edge = std::mem::take(&mut self.local);
        has_edge.clear();
        has_edge.resize(n, 0);
        for &(a, b, _) in &self.edges {
            has_edge[a as usize] = 1;
            has_edge[b as usize + n1] = 1;
        }
        for (v, &flag) in has_edge.iter().enumerate() {
            if flag == 1 {
                let root = find(&mut self.parent, v as u32);
                self.comp_start[root as usize + 1] += 1;
            }
        }
        for v in 0..n {
            self.comp_start[v + 1] += self.comp_start[v];
        }
        self.comp_nodes.clear();
        self.comp_nodes.resize(self.comp_start[n] as usize, 0);
        {
            let mut fill = self.comp_start.clone();
            for (v, &flag) in has_edge.iter().enumerate() {
                if flag == 1 {
                    let root = find(&mut self.parent, v as u32) as usize;
                    self.comp_nodes[fill[root] as usize] = v as u32;
                    fill[root] += 1;
                }
            }
        }
        // Node → local index within its component's side (reuses the flag buffer).
        let mut local = has_edge;

        // Adjacency from both sides (CSR), edge lists already hold the costs.
        build_adjacency(
            n1,
            self.edges.iter().map(|&(a, b, c)| (a, b, c)),
            &mut self.adjacency_start1,
            &mut self.adjacency1,
        );
        build_adjacency(
            n2,
            self.edges.iter().map(|&(a, b, c)| (b, a, c)),
            &mut self.adjacency_start2,
            &mut self.adjacency2,
        );

        for root in 0..n {
            let (a, b) = (
                self.comp_start[root] as usize,
                self.comp_start[root + 1] as usize,
            );
            if a == b {
                continue;
            }
            self.rows.clear();
            self.cols.clear();
            let side1_count = self.comp_nodes[a..b]
                .iter()
                .filter(|&&v| (v as usize) < n1)
                .count();
            let side2_count = (b - a) - side1_count;
            // Rows are the smaller side: fewer insertions, fewer rows left unmatched.
            let rows_are_1 = side1_count <= side2_count;
            for &v in &self.comp_nodes[a..b] {
                let is1 = (v as usize) < n1;
                if is1 == rows_are_1 {
                    local[v as usize] = self.rows.len() as u32;
                    self.rows.push(v);
                } else {
                    local[v as usize] = self.cols.len() as u32;
                    self.cols.push(v);
                }
            }
            self.problem.clear(self.cols.len());
            for &v in &self.rows {
                let (start, adj, offset) = if rows_are_1 {
                    (&self.adjacency_start1, &self.adjacency1, n1)
                } else {
                    (&self.adjacency_start2, &self.adjacency2, 0)
                };
                let own = if rows_are_1 {
                    v as usize
                } else {
                    v as usize - n1
                };
                let (s, e) = (start[own] as usize, start[own + 1] as usize);
                let local = &local;
                // Local column ids are in range by construction: pushing cannot fail.
                self.problem.push_row(
                    adj[s..e]
                        .iter()
                        .map(|&(other, cost)| (local[other as usize + offset], cost)),
                )?;
            }
            self.solver
                .solve_into(&self.problem, self.outlier, &mut self.assignment);
            out.matched += self.assignment.matched;
            out.distance_cost += self.assignment.edge_cost;
            for (lr, c) in self.assignment.row_to_col.iter().enumerate() {
                if let Some(lc) = *c {
                    let (vr, vc) = (self.rows[lr] as usize, self.cols[lc as usize] as usize);
                    let (v1, v2) = if rows_are_1 { (vr, vc) } else { (vc, vr) };
                    out.matched1[v1] = true;
                    out.matched2[v2 - n1] = true;
                }
            }
        }
        self.local = local;
        Ok(())
    }
}

/// CSR adjacency of `nodes` nodes from `(node, other, cost)` triples.
fn build_adjacency(
    nodes: usize,
    edges: impl Iterator<Item = (u32, u32, u32)> + Clone,
    start: &mut Vec<u32>,
    adj: &mut Vec<(u32, u32)>,
) {
    start.clear();
    start.resize(nodes + 1, 0);
    for (v, _, _) in edges.clone() {
        start[v as usize + 1] += 1;
    }
    for v in 0..nodes {
        start[v + 1] += start[v];
    }
    adj.clear();
    adj.resize(start[nodes] as usize, (0, 0));
    let mut fill: Vec<u32> = start[..nodes].to_vec();
    for (v, other, cost) in edges {
        adj[fill[v as usize] as usize] = (other, cost);
        fill[v as usize] += 1;
    }
}

/// Matches two boundary planes (non-zero = on) with fresh buffers;
/// see [`Corresponder::correspond_into`].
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
    let mut out = Correspondence::default();
    Corresponder::new().correspond_into(
        &BoundaryMap::from_plane(map1),
        &BoundaryMap::from_plane(map2),
        opts,
        &mut out,
    )?;
    Ok(out)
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
        let mut out = Correspondence::default();
        for case in 0..200 {
            let w = rng.random_range(5..60);
            let h = rng.random_range(5..60);
            let da: f64 = rng.random_range(0.0..0.3);
            let db: f64 = rng.random_range(0.0..0.3);
            let a = Plane::from_fn(w, h, |_, _| u8::from(rng.random_bool(da)));
            let b = Plane::from_fn(w, h, |_, _| u8::from(rng.random_bool(db)));
            let opts = CorrespondOptions {
                max_dist: rng.random_range(0.0..0.08),
                ..CorrespondOptions::default()
            };
            let (ma, mb) = (BoundaryMap::from_plane(&a), BoundaryMap::from_plane(&b));
            corr.correspond_into(&ma, &mb, &opts, &mut out).unwrap();
            let (matched, cost) = reference(&a, &b, &opts);
            assert_eq!(
                (out.matched, out.distance_cost),
                (matched, cost),
                "case {case}"
            );
            assert_eq!(out.matched1.iter().filter(|&&m| m).count(), matched);
            assert_eq!(out.matched2.iter().filter(|&&m| m).count(), matched);
        }
    }
}
