//! The template index: a kiddo k-d tree over the leading template coordinates, with exact
//! rescoring on the full templates, for 1:N identification (best score per staff, ranked)
//! and 1:1 verification.
//!
//! kiddo trees are const-generic in their dimension, so the tree dimension `K` is the
//! largest of [`TREE_DIMS`] not above the template length, and templates are *truncated*
//! to their first `K` coordinates in the tree (never zero-padded, so no axis is constant).
//! The squared distance over the first `K` coordinates is a lower bound of the full one,
//! which makes the search exact: candidates come out of the tree in order of that bound,
//! are rescored on the full vectors, and the search widens until no unseen template can
//! beat the ranked answer.

use std::collections::HashMap;
use std::num::NonZero;

use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;

use super::scan::{Neighbour, TemplateMatrix};
use super::{Match, StaffId, Template};
use crate::error::{Error, Result};

/// Template length from which [`SearchPath::Auto`] scans the blocked template matrix
/// instead of querying the k-d tree. Measured with `wavegate bench match` (10k and 100k
/// random unit templates, top 5, thread CPU time; README, 1:N search table): the tree wins at 2 to 8
/// coordinates (at 100k templates of 8: 0.034 ms against 0.096 ms), the two are close at 10,
/// and the scan wins from 12 up (at 12: 0.16 ms against 0.51 ms; at 39: 0.54 ms against
/// 8.4 ms).
pub const SCAN_MIN_DIMS: usize = 12;

/// How a 1:N query finds its nearest templates. Both are exact.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SearchPath {
    /// The scan from [`SCAN_MIN_DIMS`] coordinates up, the tree below.
    #[default]
    Auto,
    /// Score every template in the blocked matrix ([`super::scan`]).
    Scan,
    /// The kiddo k-d tree over the leading coordinates, rescored on the full templates.
    Tree,
}

/// The tree dimensions available (templates longer than 64 use the first 64 in the tree).
pub const TREE_DIMS: [usize; 7] = [1, 2, 4, 8, 16, 32, 64];

/// Items per leaf bucket.
const BUCKET: usize = 32;

/// Slack on the stopping test, for the f32 rounding of tree distances.
const BOUND_SLACK: f32 = 1e-5;

type Tree<const K: usize> = ImmutableKdTree<f32, u32, K, BUCKET>;

/// The tree of each dimension (boxed: the arrays of leaf columns differ in size).
#[derive(Clone, Debug)]
enum AnyTree {
    K1(Box<Tree<1>>),
    K2(Box<Tree<2>>),
    K4(Box<Tree<4>>),
    K8(Box<Tree<8>>),
    K16(Box<Tree<16>>),
    K32(Box<Tree<32>>),
    K64(Box<Tree<64>>),
}

fn build_tree<const K: usize>(flat: &[f32], dim: usize) -> Tree<K> {
    let points: Vec<[f32; K]> = flat
        .chunks_exact(dim)
        .map(|t| {
            let mut p = [0.0f32; K];
            p.copy_from_slice(&t[..K]);
            p
        })
        .collect();
    Tree::<K>::new_from_slice(&points)
}

fn query_tree<const K: usize>(tree: &Tree<K>, probe: &[f32], n: NonZero<usize>) -> Vec<(f32, u32)> {
    let mut q = [0.0f32; K];
    q.copy_from_slice(&probe[..K]);
    tree.nearest_n::<SquaredEuclidean>(&q, n)
        .into_iter()
        .map(|nn| (nn.distance, nn.item))
        .collect()
}

impl AnyTree {
    fn build(flat: &[f32], dim: usize) -> Self {
        match TREE_DIMS.iter().rev().find(|&&k| k <= dim).copied() {
            Some(64) => AnyTree::K64(Box::new(build_tree::<64>(flat, dim))),
            Some(32) => AnyTree::K32(Box::new(build_tree::<32>(flat, dim))),
            Some(16) => AnyTree::K16(Box::new(build_tree::<16>(flat, dim))),
            Some(8) => AnyTree::K8(Box::new(build_tree::<8>(flat, dim))),
            Some(4) => AnyTree::K4(Box::new(build_tree::<4>(flat, dim))),
            Some(2) => AnyTree::K2(Box::new(build_tree::<2>(flat, dim))),
            // dim ≥ 1 is checked by the caller, so this is K = 1
            _ => AnyTree::K1(Box::new(build_tree::<1>(flat, dim))),
        }
    }

    fn dims(&self) -> usize {
        match self {
            AnyTree::K1(_) => 1,
            AnyTree::K2(_) => 2,
            AnyTree::K4(_) => 4,
            AnyTree::K8(_) => 8,
            AnyTree::K16(_) => 16,
            AnyTree::K32(_) => 32,
            AnyTree::K64(_) => 64,
        }
    }

    /// The `n` templates nearest over the tree coordinates: (partial squared distance,
    /// template index), nearest first.
    fn nearest(&self, probe: &[f32], n: NonZero<usize>) -> Vec<(f32, u32)> {
        match self {
            AnyTree::K1(t) => query_tree(t, probe, n),
            AnyTree::K2(t) => query_tree(t, probe, n),
            AnyTree::K4(t) => query_tree(t, probe, n),
            AnyTree::K8(t) => query_tree(t, probe, n),
            AnyTree::K16(t) => query_tree(t, probe, n),
            AnyTree::K32(t) => query_tree(t, probe, n),
            AnyTree::K64(t) => query_tree(t, probe, n),
        }
    }
}

/// Enrolled templates, indexed once for fast 1:N search.
///
/// ```
/// # fn main() -> wavegate::Result<()> {
/// use wavegate::matcher::{MatcherIndex, StaffId, Template};
/// let t = |id: &str, v: Vec<f32>| Ok::<_, wavegate::Error>(Template { staff_id: id.parse()?, vector: v });
/// let index = MatcherIndex::build(vec![
///     t("ann", vec![1.0, 0.0, 0.0])?,
///     t("bob", vec![0.0, 1.0, 0.0])?,
///     t("bob", vec![0.0, 0.8, 0.6])?,
/// ])?;
/// let top = index.identify(&[0.1, 0.9, 0.1], 2);
/// assert_eq!(top[0].staff_id.as_str(), "bob");
/// assert!(index.verify(&"ann".parse()?, &[1.0, 0.0, 0.0]).unwrap() > 0.999);
/// assert_eq!(index.verify(&"eve".parse()?, &[1.0, 0.0, 0.0]), None);
/// # Ok(()) }
/// ```
#[derive(Clone, Debug)]
pub struct MatcherIndex {
    dim: usize,
    /// Normalised templates, row-major `len × dim`.
    vectors: Vec<f32>,
    /// Staff index of each template.
    owner: Vec<u32>,
    staff: Vec<StaffId>,
    /// Template indices of each staff member.
    staff_templates: Vec<Vec<u32>>,
    lookup: HashMap<StaffId, u32>,
    max_per_staff: usize,
    tree: Option<AnyTree>,
    /// The same templates, blocked for the vectorised scan.
    matrix: TemplateMatrix,
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `v / |v|`, or an error naming `what` when `v` is zero or not finite.
fn normalised(v: &[f32], what: &str) -> Result<Vec<f32>> {
    let norm = dot(v, v).sqrt();
    if !norm.is_finite() {
        return Err(Error::Degenerate {
            what: what.to_string(),
            reason: "has non-finite values".into(),
        });
    }
    if norm == 0.0 {
        return Err(Error::Degenerate {
            what: what.to_string(),
            reason: "is all zeros (no direction)".into(),
        });
    }
    Ok(v.iter().map(|x| x / norm).collect())
}

impl MatcherIndex {
    /// Builds the index. Every template must have the same, non-zero length, finite
    /// values and a non-zero norm; vectors are L2-normalised here. An empty list gives an
    /// empty index (every identification is empty).
    pub fn build(templates: Vec<Template>) -> Result<Self> {
        if templates.len() >= u32::MAX as usize {
            return Err(Error::Parameter {
                name: "template count",
                value: templates.len().to_string(),
                expected: "at most 4294967294 (u32::MAX - 1)",
            });
        }
        let dim = templates.first().map_or(0, |t| t.vector.len());
        if !templates.is_empty() && dim == 0 {
            return Err(Error::Empty {
                what: "template vectors",
                expected: "at least one dimension",
            });
        }
        let mut vectors = Vec::with_capacity(templates.len() * dim);
        let mut owner = Vec::with_capacity(templates.len());
        let mut staff = Vec::new();
        let mut staff_templates: Vec<Vec<u32>> = Vec::new();
        let mut lookup: HashMap<StaffId, u32> = HashMap::new();
        for (i, t) in templates.into_iter().enumerate() {
            if t.vector.len() != dim {
                return Err(Error::Shape {
                    what: "template length",
                    expected: dim.to_string(),
                    got: format!("{} (template {i}, staff {})", t.vector.len(), t.staff_id),
                });
            }
            let v = normalised(&t.vector, &format!("template {i} of staff {}", t.staff_id))?;
            vectors.extend_from_slice(&v);
            let s = match lookup.get(&t.staff_id) {
                Some(&s) => s,
                None => {
                    let s = staff.len() as u32;
                    lookup.insert(t.staff_id.clone(), s);
                    staff.push(t.staff_id);
                    staff_templates.push(Vec::new());
                    s
                }
            };
            staff_templates[s as usize].push(i as u32);
            owner.push(s);
        }
        let max_per_staff = staff_templates.iter().map(Vec::len).max().unwrap_or(0);
        let tree = (!owner.is_empty()).then(|| AnyTree::build(&vectors, dim));
        let matrix = if owner.is_empty() {
            TemplateMatrix::default()
        } else {
            TemplateMatrix::from_rows(&vectors, dim)?
        };
        Ok(MatcherIndex {
            dim,
            vectors,
            owner,
            staff,
            staff_templates,
            lookup,
            max_per_staff,
            tree,
            matrix,
        })
    }

    /// Template length (0 for an empty index).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of templates.
    pub fn len(&self) -> usize {
        self.owner.len()
    }

    /// True when nothing is enrolled.
    pub fn is_empty(&self) -> bool {
        self.owner.is_empty()
    }

    /// Number of distinct staff members.
    pub fn staff_count(&self) -> usize {
        self.staff.len()
    }

    /// The enrolled staff ids, in first-enrolled order.
    pub fn staff(&self) -> &[StaffId] {
        &self.staff
    }

    /// Coordinates the k-d tree uses (the rest are only used when rescoring).
    pub fn tree_dims(&self) -> usize {
        self.tree.as_ref().map_or(0, AnyTree::dims)
    }

    /// 1:N identification: the best score per staff member, highest first (ties by staff
    /// id), at most `top` entries. Empty when `top` is 0, the index is empty, or the probe
    /// is invalid (see [`try_identify`](Self::try_identify) for the reason).
    pub fn identify(&self, probe: &[f32], top: usize) -> Vec<Match> {
        self.try_identify(probe, top).unwrap_or_default()
    }

    /// [`identify`](Self::identify), with an error for a probe of the wrong length, with
    /// non-finite values, or of zero norm.
    pub fn try_identify(&self, probe: &[f32], top: usize) -> Result<Vec<Match>> {
        self.identify_with(probe, top, SearchPath::Auto)
    }

    /// [`try_identify`](Self::try_identify) through a chosen [`SearchPath`] (both give the
    /// same answer; for measurements).
    pub fn identify_with(&self, probe: &[f32], top: usize, path: SearchPath) -> Result<Vec<Match>> {
        if self.is_empty() || top == 0 {
            return Ok(Vec::new());
        }
        let q = self.check_probe(probe)?;
        let top = top.min(self.staff.len());
        // Each staff member has at most max_per_staff templates, and every template scoring
        // above the top-th member's best belongs to one of the top members, so this many
        // nearest templates hold the best template of each of the top members.
        let wanted = (top * self.max_per_staff).clamp(1, self.len());
        let mut best: HashMap<u32, f32> = HashMap::new();
        for n in self.nearest_normalised(&q, wanted, path) {
            let e = best
                .entry(self.owner[n.template])
                .or_insert(f32::NEG_INFINITY);
            if n.score > *e {
                *e = n.score;
            }
        }
        let mut ranked: Vec<(u32, f32)> = best.into_iter().collect();
        self.rank(&mut ranked);
        Ok(self.to_matches(&ranked, top))
    }

    /// The `k` templates most similar to `probe` (cosine of the normalised vectors), best
    /// first, ties to the lower template index (the order of [`build`](Self::build)'s list);
    /// fewer when fewer are enrolled. Errors as [`try_identify`](Self::try_identify).
    pub fn nearest_templates(
        &self,
        probe: &[f32],
        k: usize,
        path: SearchPath,
    ) -> Result<Vec<Neighbour>> {
        if self.is_empty() || k == 0 {
            return Ok(Vec::new());
        }
        let q = self.check_probe(probe)?;
        Ok(self.nearest_normalised(&q, k.min(self.len()), path))
    }

    /// [`nearest_templates`](Self::nearest_templates) of a checked, normalised probe,
    /// `1 <= k <= len`.
    fn nearest_normalised(&self, q: &[f32], k: usize, path: SearchPath) -> Vec<Neighbour> {
        let scan = match path {
            SearchPath::Auto => self.dim >= SCAN_MIN_DIMS,
            SearchPath::Scan => true,
            SearchPath::Tree => false,
        };
        match (&self.tree, scan) {
            (Some(tree), false) => self.tree_nearest(tree, q, k),
            _ => {
                let mut out = Vec::with_capacity(k);
                // The probe has the index's length (check_probe), so this cannot fail; an
                // error would leave `out` empty, which is still a valid (empty) answer.
                let _ = self.matrix.nearest_into(q, k, &mut out);
                out
            }
        }
    }

    /// The exact `k` nearest through the tree: candidates in order of their distance over
    /// the tree coordinates (a lower bound of the full one), rescored on the full vectors,
    /// widened until no unseen template can enter the top `k`.
    fn tree_nearest(&self, tree: &AnyTree, q: &[f32], k: usize) -> Vec<Neighbour> {
        let total = self.len();
        // A few more than k, so that the bound (the last candidate's distance) is usually
        // strictly beyond the k-th and one query suffices.
        let mut wanted = (2 * k + 8).min(total);
        loop {
            // wanted ≥ k ≥ 1
            let n = NonZero::new(wanted).unwrap_or(NonZero::<usize>::MIN);
            let candidates = tree.nearest(q, n);
            let mut scored: Vec<Neighbour> = candidates
                .iter()
                .map(|&(_, item)| {
                    let i = item as usize;
                    Neighbour {
                        template: i,
                        score: dot(q, &self.vectors[i * self.dim..(i + 1) * self.dim]),
                    }
                })
                .collect();
            scored.sort_by(|a, b| {
                b.score
                    .total_cmp(&a.score)
                    .then(a.template.cmp(&b.template))
            });
            // every unseen template has partial distance ≥ bound, so full cosine ≤ 1 − bound/2
            let bound = candidates.last().map_or(0.0, |c| c.0);
            let unseen_best = 1.0 - bound / 2.0;
            if wanted >= total
                || (scored.len() >= k && scored[k - 1].score >= unseen_best + BOUND_SLACK)
            {
                scored.truncate(k);
                return scored;
            }
            wanted = (wanted * 4).min(total);
        }
    }

    /// 1:1 verification: the best score of the probe against the claimed member's
    /// templates, or `None` when that id is not enrolled (or the probe is invalid; see
    /// [`try_verify`](Self::try_verify)).
    pub fn verify(&self, claim: &StaffId, probe: &[f32]) -> Option<f32> {
        self.try_verify(claim, probe).ok().flatten()
    }

    /// [`verify`](Self::verify), with an error for an invalid probe.
    pub fn try_verify(&self, claim: &StaffId, probe: &[f32]) -> Result<Option<f32>> {
        let Some(&s) = self.lookup.get(claim) else {
            return Ok(None);
        };
        let q = self.check_probe(probe)?;
        let best = self.staff_templates[s as usize]
            .iter()
            .map(|&i| {
                let i = i as usize;
                dot(&q, &self.vectors[i * self.dim..(i + 1) * self.dim])
            })
            .fold(f32::NEG_INFINITY, f32::max);
        Ok(Some(best))
    }

    /// The best score against every staff member (in [`staff`](Self::staff) order), by a
    /// full scan; for evaluation, where all scores are needed.
    pub fn scores_per_staff(&self, probe: &[f32]) -> Result<Vec<f32>> {
        if self.is_empty() {
            return Ok(Vec::new());
        }
        let q = self.check_probe(probe)?;
        let mut best = vec![f32::NEG_INFINITY; self.staff.len()];
        for (t, &s) in self.vectors.chunks_exact(self.dim).zip(&self.owner) {
            let v = dot(&q, t);
            let b = &mut best[s as usize];
            if v > *b {
                *b = v;
            }
        }
        Ok(best)
    }

    fn check_probe(&self, probe: &[f32]) -> Result<Vec<f32>> {
        if probe.len() != self.dim {
            return Err(Error::Shape {
                what: "probe template length",
                expected: self.dim.to_string(),
                got: probe.len().to_string(),
            });
        }
        normalised(probe, "probe template")
    }

    fn rank(&self, ranked: &mut [(u32, f32)]) {
        ranked.sort_by(|a, b| {
            b.1.total_cmp(&a.1)
                .then_with(|| self.staff[a.0 as usize].cmp(&self.staff[b.0 as usize]))
        });
    }

    fn to_matches(&self, ranked: &[(u32, f32)], top: usize) -> Vec<Match> {
        ranked
            .iter()
            .take(top)
            .map(|&(s, score)| Match {
                staff_id: self.staff[s as usize].clone(),
                score,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_templates(staff: usize, per: usize, dim: usize, seed: u64) -> Vec<Template> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        for s in 0..staff {
            let centre: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            for _ in 0..rng.random_range(1..=per) {
                out.push(Template {
                    staff_id: StaffId::new(format!("s{s:03}")).unwrap(),
                    vector: centre
                        .iter()
                        .map(|c| c + rng.random_range(-0.5..0.5))
                        .collect(),
                });
            }
        }
        out
    }

    /// The slow obvious version: score every template, keep the best per staff, sort.
    fn brute_force(templates: &[Template], probe: &[f32], top: usize) -> Vec<Match> {
        let q = normalised(probe, "probe").unwrap();
        let mut best: HashMap<StaffId, f32> = HashMap::new();
        for t in templates {
            let v = normalised(&t.vector, "t").unwrap();
            let s = dot(&q, &v);
            let e = best.entry(t.staff_id.clone()).or_insert(f32::NEG_INFINITY);
            *e = e.max(s);
        }
        let mut all: Vec<Match> = best
            .into_iter()
            .map(|(staff_id, score)| Match { staff_id, score })
            .collect();
        all.sort_by(|a, b| {
            b.score
                .total_cmp(&a.score)
                .then(a.staff_id.cmp(&b.staff_id))
        });
        all.truncate(top);
        all
    }

    fn same_ranking(fast: &[Match], slow: &[Match]) {
        assert_eq!(fast.len(), slow.len());
        for (i, (f, s)) in fast.iter().zip(slow).enumerate() {
            assert!((f.score - s.score).abs() < 1e-5, "rank {i}: {f:?} vs {s:?}");
            if f.staff_id != s.staff_id {
                // only acceptable for a tie in score
                assert!((f.score - s.score).abs() < 1e-6, "rank {i}: {f:?} vs {s:?}");
            }
        }
    }

    #[test]
    fn identify_matches_brute_force_for_every_query() {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        // dims around every tree size, including truncated ones
        for (dim, staff) in [(1, 5), (3, 20), (8, 40), (13, 60), (39, 80), (100, 50)] {
            let templates = random_templates(staff, 4, dim, dim as u64);
            let index = MatcherIndex::build(templates.clone()).unwrap();
            assert!(index.tree_dims() <= dim);
            for _ in 0..40 {
                let probe: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
                for top in [1, 3, 10, 1000] {
                    let slow = brute_force(&templates, &probe, top);
                    same_ranking(&index.identify(&probe, top), &slow);
                    for path in [SearchPath::Scan, SearchPath::Tree] {
                        let fast = index.identify_with(&probe, top, path).unwrap();
                        same_ranking(&fast, &slow);
                    }
                }
            }
        }
    }

    #[test]
    fn nearest_templates_match_brute_force_on_both_paths() {
        let mut rng = ChaCha8Rng::seed_from_u64(41);
        for (dim, staff) in [(2, 300), (8, 200), (16, 100), (39, 300)] {
            let templates = random_templates(staff, 4, dim, 7 + dim as u64);
            let index = MatcherIndex::build(templates.clone()).unwrap();
            let unit: Vec<Vec<f32>> = templates
                .iter()
                .map(|t| normalised(&t.vector, "t").unwrap())
                .collect();
            for _ in 0..20 {
                let probe: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
                let q = normalised(&probe, "probe").unwrap();
                let mut all: Vec<(usize, f32)> =
                    unit.iter().map(|v| dot(&q, v)).enumerate().collect();
                all.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
                for k in [1, 5, 64] {
                    for path in [SearchPath::Auto, SearchPath::Scan, SearchPath::Tree] {
                        let got = index.nearest_templates(&probe, k, path).unwrap();
                        assert_eq!(got.len(), k.min(all.len()));
                        for (r, (g, w)) in got.iter().zip(&all).enumerate() {
                            assert!(
                                (g.score - w.1).abs() < 1e-5,
                                "{path:?} dim {dim} rank {r}: {g:?} vs {w:?}"
                            );
                        }
                    }
                }
            }
        }
        let empty = MatcherIndex::build(vec![]).unwrap();
        assert!(
            empty
                .nearest_templates(&[1.0], 5, SearchPath::Scan)
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn verify_matches_brute_force() {
        let templates = random_templates(30, 5, 20, 5);
        let index = MatcherIndex::build(templates.clone()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for _ in 0..20 {
            let probe: Vec<f32> = (0..20).map(|_| rng.random_range(-1.0..1.0)).collect();
            let all = brute_force(&templates, &probe, usize::MAX);
            for m in &all {
                let v = index.verify(&m.staff_id, &probe).unwrap();
                assert!((v - m.score).abs() < 1e-5);
            }
            let per = index.scores_per_staff(&probe).unwrap();
            for (id, s) in index.staff().iter().zip(&per) {
                assert!((index.verify(id, &probe).unwrap() - s).abs() < 1e-6);
            }
        }
        assert_eq!(
            index.verify(&StaffId::new("nobody").unwrap(), &[0.0; 20]),
            None
        );
    }

    #[test]
    fn duplicates_and_identical_templates_are_fine() {
        let id = |s: &str| StaffId::new(s).unwrap();
        let mut templates = Vec::new();
        for i in 0..200 {
            templates.push(Template {
                staff_id: id(&format!("p{}", i % 7)),
                vector: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
            });
        }
        let index = MatcherIndex::build(templates.clone()).unwrap();
        let top = index.identify(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0], 3);
        assert_eq!(top.len(), 3);
        assert!(top.iter().all(|m| (m.score - 1.0).abs() < 1e-5));
        same_ranking(
            &top,
            &brute_force(
                &templates,
                &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
                3,
            ),
        );
    }

    #[test]
    fn bad_input_is_reported_not_panicked() {
        let id = StaffId::new("a").unwrap();
        let t = |v: Vec<f32>| Template {
            staff_id: id.clone(),
            vector: v,
        };
        assert!(MatcherIndex::build(vec![t(vec![1.0, 0.0]), t(vec![1.0])]).is_err());
        assert!(MatcherIndex::build(vec![t(vec![0.0, 0.0])]).is_err());
        assert!(MatcherIndex::build(vec![t(vec![f32::NAN, 1.0])]).is_err());
        assert!(MatcherIndex::build(vec![t(vec![])]).is_err());
        let empty = MatcherIndex::build(vec![]).unwrap();
        assert!(empty.identify(&[1.0], 5).is_empty());
        let index = MatcherIndex::build(vec![t(vec![1.0, 0.0])]).unwrap();
        assert!(index.identify(&[1.0, 0.0], 0).is_empty());
        assert!(index.try_identify(&[1.0], 1).is_err());
        assert!(index.try_identify(&[0.0, 0.0], 1).is_err());
        assert!(index.try_verify(&id, &[f32::NAN, 0.0]).is_err());
        assert_eq!(index.identify(&[1.0, 0.0, 0.0], 1), vec![]);
    }
}
