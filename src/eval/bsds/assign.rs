//! Exact minimum-cost bipartite assignment on a sparse graph where any node may stay
//! unmatched at an outlier cost (the cost model of the benchmark's `correspondPixels`).
//!
//! Rows and columns are joined by listed edges with non-negative integer costs. A matching
//! `M` costs `Σ_{e∈M} c(e) + outlier · (rows + cols − |M|)`: every node left unmatched pays
//! `outlier`, and so does each matched pair once (the official matcher's outlier-to-outlier
//! edges). Up to the constant `outlier · (rows + cols)` this is `Σ c(e) − outlier · |M|`,
//! the quantity [`Assignment::objective`] reports.
//!
//! The solver gives every row a private "unmatched" column of cost `outlier`, which makes the
//! problem a rectangular assignment in which every row is assigned, and inserts the rows one
//! at a time along shortest augmenting paths (Dijkstra on reduced costs with node potentials,
//! stopped at the first free column; the successive-shortest-path Hungarian method). Rows
//! that can take their cheapest column outright are assigned first, with matching potentials.
//! Each insertion keeps the partial assignment optimal, so the result is an exact optimum.
//! Searches only touch the nodes they reach, so disconnected parts cost nothing extra.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::error::{Error, Result};

/// One edge of a [`SparseCosts`] problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Edge {
    /// Row index.
    pub row: u32,
    /// Column index.
    pub col: u32,
    /// Non-negative cost of matching this row with this column.
    pub cost: u32,
}

/// A sparse assignment problem: the edges of each row, stored row by row (CSR).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SparseCosts {
    rows: usize,
    cols: usize,
    start: Vec<u32>,
    col: Vec<u32>,
    cost: Vec<u32>,
}

impl SparseCosts {
    /// An empty problem to fill with [`SparseCosts::push_row`].
    pub fn new(cols: usize) -> Self {
        SparseCosts {
            rows: 0,
            cols,
            start: vec![0],
            col: Vec::new(),
            cost: Vec::new(),
        }
    }

    /// Clears the problem, keeping the allocations.
    pub fn clear(&mut self, cols: usize) {
        self.rows = 0;
        self.cols = cols;
        self.start.clear();
        self.start.push(0);
        self.col.clear();
        self.cost.clear();
    }

    /// Appends a row with edges `(column, cost)`. Fails when a column is out of range.
    pub fn push_row(&mut self, edges: impl IntoIterator<Item = (u32, u32)>) -> Result<()> {
        for (c, w) in edges {
            if c as usize >= self.cols {
                return Err(Error::Parameter {
                    name: "column",
                    value: c.to_string(),
                    expected: "an index below the number of columns",
                });
            }
            self.col.push(c);
            self.cost.push(w);
        }
        self.start.push(self.col.len() as u32);
        self.rows += 1;
        Ok(())
    }

    /// Builds a problem from an edge list (in any order).
    pub fn from_edges(rows: usize, cols: usize, edges: &[Edge]) -> Result<Self> {
        let mut per_row: Vec<Vec<(u32, u32)>> = vec![Vec::new(); rows];
        for e in edges {
            let r = e.row as usize;
            if r >= rows {
                return Err(Error::Parameter {
                    name: "row",
                    value: e.row.to_string(),
                    expected: "an index below the number of rows",
                });
            }
            per_row[r].push((e.col, e.cost));
        }
        let mut p = SparseCosts::new(cols);
        for r in per_row {
            p.push_row(r)?;
        }
        Ok(p)
    }

    /// Refills the problem from `(row, column, cost)` triples in any order (counting sort by
    /// row, keeping the allocations). Fails when an index is out of range.
    pub fn fill_from_triples<I>(&mut self, rows: usize, cols: usize, triples: I) -> Result<()>
    where
        I: Iterator<Item = (u32, u32, u32)> + Clone,
    {
        self.rows = rows;
        self.cols = cols;
        self.start.clear();
        self.start.resize(rows + 2, 0);
        for (r, c, _) in triples.clone() {
            if r as usize >= rows || c as usize >= cols {
                return Err(Error::Parameter {
                    name: "edge",
                    value: format!("({r}, {c})"),
                    expected: "row and column indices below the problem's size",
                });
            }
            self.start[r as usize + 2] += 1;
        }
        for r in 0..rows {
            self.start[r + 2] += self.start[r + 1];
        }
        let m = self.start[rows + 1] as usize;
        self.col.clear();
        self.col.resize(m, 0);
        self.cost.clear();
        self.cost.resize(m, 0);
        // start[r + 1] is the fill position of row r; after filling it is row r's end.
        for (r, c, w) in triples {
            let slot = &mut self.start[r as usize + 1];
            self.col[*slot as usize] = c;
            self.cost[*slot as usize] = w;
            *slot += 1;
        }
        self.start.truncate(rows + 1);
        Ok(())
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of edges.
    pub fn edges(&self) -> usize {
        self.col.len()
    }

    /// The edges `(column, cost)` of row `r`.
    fn row(&self, r: usize) -> impl Iterator<Item = (u32, u32)> + '_ {
        let (a, b) = (self.start[r] as usize, self.start[r + 1] as usize);
        self.col[a..b]
            .iter()
            .copied()
            .zip(self.cost[a..b].iter().copied())
    }
}

/// The solved assignment.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Assignment {
    /// The column matched to each row, `None` when the row is unmatched.
    pub row_to_col: Vec<Option<u32>>,
    /// The row matched to each column, `None` when the column is unmatched.
    pub col_to_row: Vec<Option<u32>>,
    /// Number of matched pairs.
    pub matched: usize,
    /// Sum of the costs of the matched edges.
    pub edge_cost: i64,
}

impl Assignment {
    /// `Σ c(e) − outlier · |M|`: the minimised quantity, up to a constant.
    pub fn objective(&self, outlier: u32) -> i64 {
        self.edge_cost - i64::from(outlier) * self.matched as i64
    }
}

const UNASSIGNED: u32 = u32::MAX;
/// `row_match` value of a row parked on its private unmatched column.
const PARKED: u32 = u32::MAX - 1;
const INF: i64 = i64::MAX;

/// Reusable buffers for [`AssignmentSolver::solve_into`].
#[derive(Clone, Debug, Default)]
pub struct AssignmentSolver {
    /// Potentials: rows `[0, R)`, columns `[R, R + C)`, private columns `[R + C, 2R + C)`.
    pot: Vec<i64>,
    dist: Vec<i64>,
    done: Vec<bool>,
    touched: Vec<u32>,
    popped: Vec<u32>,
    pred: Vec<u32>,
    /// Cost of the edge from `pred[c]` to column `c`.
    pred_cost: Vec<u32>,
    row_match: Vec<u32>,
    /// Cost of each row's matched edge.
    row_cost: Vec<u32>,
    col_match: Vec<u32>,
    heap: BinaryHeap<Reverse<(i64, u32)>>,
}

impl AssignmentSolver {
    /// A solver with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Solves `problem` exactly, each unmatched node costing `outlier`; writes into `out`.
    pub fn solve_into(&mut self, problem: &SparseCosts, outlier: u32, out: &mut Assignment) {
        let (nr, nc) = (problem.rows, problem.cols);
        let nodes = 2 * nr + nc;
        self.pot.clear();
        self.pot.resize(nodes, 0);
        self.dist.clear();
        self.dist.resize(nodes, INF);
        self.done.clear();
        self.done.resize(nodes, false);
        self.pred.clear();
        self.pred.resize(nc, UNASSIGNED);
        self.pred_cost.clear();
        self.pred_cost.resize(nc, 0);
        self.row_match.clear();
        self.row_match.resize(nr, UNASSIGNED);
        self.row_cost.clear();
        self.row_cost.resize(nr, 0);
        self.col_match.clear();
        self.col_match.resize(nc, UNASSIGNED);
        let ow = i64::from(outlier);

        // Rows whose cheapest column is still free take it: with the row's potential at minus
        // that cost every reduced cost stays non-negative and the taken edges are tight.
        for r in 0..nr {
            let best = problem
                .row(r)
                .min_by_key(|&(c, w)| (w, c))
                .filter(|&(_, w)| i64::from(w) < ow);
            if let Some((c, w)) = best
                && self.col_match[c as usize] == UNASSIGNED
            {
                self.col_match[c as usize] = r as u32;
                self.row_match[r] = c;
                self.row_cost[r] = w;
                self.pot[r] = -i64::from(w);
            }
        }

        for r in 0..nr {
            if self.row_match[r] == UNASSIGNED {
                self.insert_row(problem, r, ow);
            }
        }

        out.row_to_col.clear();
        out.col_to_row.clear();
        out.matched = 0;
        out.edge_cost = 0;
        for r in 0..nr {
            let c = self.row_match[r];
            if c < PARKED {
                out.row_to_col.push(Some(c));
                out.matched += 1;
                out.edge_cost += i64::from(self.row_cost[r]);
            } else {
                out.row_to_col.push(None);
            }
        }
        out.col_to_row.extend(
            self.col_match
                .iter()
                .map(|&r| (r != UNASSIGNED).then_some(r)),
        );
    }

    /// Assigns row `i` along a shortest augmenting path, keeping the assignment optimal.
    fn insert_row(&mut self, problem: &SparseCosts, i: usize, ow: i64) {
        let (nr, nc) = (problem.rows, problem.cols);
        let col_node = |c: u32| nr as u32 + c;
        let dummy_node = |r: usize| (nr + nc + r) as u32;
        self.heap.clear();
        self.touched.clear();
        self.popped.clear();
        self.dist[i] = 0;
        self.touched.push(i as u32);
        self.heap.push(Reverse((0, i as u32)));
        let mut terminal = None;
        while let Some(Reverse((d, node))) = self.heap.pop() {
            let n = node as usize;
            if self.done[n] || d > self.dist[n] {
                continue;
            }
            self.done[n] = true;
            self.popped.push(node);
            if n < nr {
                // A row: relax its edges to columns other than its own, and its private column.
                let pr = self.pot[n];
                let own = self.row_match[n];
                for (c, w) in problem.row(n) {
                    if c == own {
                        continue;
                    }
                    let v = col_node(c) as usize;
                    if self.done[v] {
                        continue;
                    }
                    let nd = d + i64::from(w) + pr - self.pot[v];
                    if nd < self.dist[v] {
                        if self.dist[v] == INF {
                            self.touched.push(v as u32);
                        }
                        self.dist[v] = nd;
                        self.pred[c as usize] = n as u32;
                        self.pred_cost[c as usize] = w;
                        self.heap.push(Reverse((nd, v as u32)));
                    }
                }
                let v = dummy_node(n) as usize;
                let nd = d + ow + pr - self.pot[v];
                if nd < self.dist[v] {
                    if self.dist[v] == INF {
                        self.touched.push(v as u32);
                    }
                    self.dist[v] = nd;
                    self.heap.push(Reverse((nd, v as u32)));
                }
            } else if n < nr + nc {
                let c = n - nr;
                let r = self.col_match[c];
                if r == UNASSIGNED {
                    terminal = Some((d, node));
                    break;
                }
                // Follow the matched edge back to its row (reduced cost 0 by tightness).
                let r = r as usize;
                let w = i64::from(self.row_cost[r]);
                let nd = d - w + self.pot[n] - self.pot[r];
                if !self.done[r] && nd < self.dist[r] {
                    if self.dist[r] == INF {
                        self.touched.push(r as u32);
                    }
                    self.dist[r] = nd;
                    self.heap.push(Reverse((nd, r as u32)));
                }
            } else {
                // A private column is free by construction (only its row reaches it).
                terminal = Some((d, node));
                break;
            }
        }
        // Row i's own private column is always pushed, so the search always ends at a
        // terminal; should it not, the row simply stays unmatched.
        let Some((big_d, term)) = terminal else {
            self.reset_search();
            return;
        };

        // Potentials: p(x) += d(x) − D for every node settled closer than D.
        for &x in &self.popped {
            let x = x as usize;
            if self.dist[x] < big_d {
                self.pot[x] += self.dist[x] - big_d;
            }
        }

        // Augment along the predecessor chain.
        let term = term as usize;
        let (mut r, mut cur) = if term >= nr + nc {
            (term - nr - nc, PARKED)
        } else {
            let c = (term - nr) as u32;
            (self.pred[c as usize] as usize, c)
        };
        loop {
            let old = self.row_match[r];
            self.row_match[r] = cur;
            if cur < PARKED {
                self.col_match[cur as usize] = r as u32;
                self.row_cost[r] = self.pred_cost[cur as usize];
            }
            if r == i {
                break;
            }
            cur = old;
            r = self.pred[old as usize] as usize;
        }
        self.reset_search();
    }

    fn reset_search(&mut self) {
        for &x in &self.touched {
            self.dist[x as usize] = INF;
            self.done[x as usize] = false;
        }
    }
}

/// Solves `problem` with fresh buffers; see [`AssignmentSolver::solve_into`].
///
/// ```
/// use wavegate::eval::bsds::assign::{solve, Edge, SparseCosts};
/// # fn main() -> wavegate::Result<()> {
/// // Two rows competing for column 0; row 1 can also take column 1.
/// let edges = [
///     Edge { row: 0, col: 0, cost: 1 },
///     Edge { row: 1, col: 0, cost: 1 },
///     Edge { row: 1, col: 1, cost: 3 },
/// ];
/// let problem = SparseCosts::from_edges(2, 2, &edges)?;
/// let a = solve(&problem, 100);
/// assert_eq!(a.row_to_col, vec![Some(0), Some(1)]);
/// assert_eq!(a.edge_cost, 4);
/// # Ok(()) }
/// ```
pub fn solve(problem: &SparseCosts, outlier: u32) -> Assignment {
    let mut out = Assignment::default();
    AssignmentSolver::new().solve_into(problem, outlier, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The best `Σ c − outlier · |M|` over all matchings, by exhaustive search.
    fn brute_force(rows: usize, cols: usize, cost: &[Vec<Option<u32>>], outlier: u32) -> i64 {
        fn go(
            r: usize,
            rows: usize,
            used: &mut Vec<bool>,
            cost: &[Vec<Option<u32>>],
            outlier: i64,
        ) -> i64 {
            if r == rows {
                return 0;
            }
            // Row r unmatched.
            let mut best = go(r + 1, rows, used, cost, outlier);
            for c in 0..used.len() {
                if let Some(w) = cost[r][c]
                    && !used[c]
                {
                    used[c] = true;
                    let v = i64::from(w) - outlier + go(r + 1, rows, used, cost, outlier);
                    used[c] = false;
                    best = best.min(v);
                }
            }
            best
        }
        let mut used = vec![false; cols];
        go(0, rows, &mut used, cost, i64::from(outlier))
    }

    fn check_valid(p: &SparseCosts, a: &Assignment, cost: &[Vec<Option<u32>>]) {
        let mut seen = vec![false; p.cols()];
        let mut total = 0i64;
        let mut matched = 0;
        for (r, c) in a.row_to_col.iter().enumerate() {
            if let Some(c) = *c {
                let c = c as usize;
                assert!(!seen[c], "column {c} used twice");
                seen[c] = true;
                let w = cost[r][c].expect("matched along a listed edge");
                total += i64::from(w);
                matched += 1;
                assert_eq!(a.col_to_row[c], Some(r as u32));
            }
        }
        assert_eq!(a.matched, matched);
        assert_eq!(a.edge_cost, total);
        assert_eq!(a.col_to_row.iter().filter(|x| x.is_some()).count(), matched);
    }

    #[test]
    fn empty_and_edgeless_problems() {
        let p = SparseCosts::from_edges(0, 0, &[]).unwrap();
        let a = solve(&p, 10);
        assert_eq!(a.matched, 0);
        let p = SparseCosts::from_edges(3, 2, &[]).unwrap();
        let a = solve(&p, 10);
        assert_eq!(a.row_to_col, vec![None, None, None]);
        assert_eq!(a.col_to_row, vec![None, None]);
    }

    #[test]
    fn out_of_range_edges_are_errors() {
        assert!(
            SparseCosts::from_edges(
                1,
                1,
                &[Edge {
                    row: 0,
                    col: 1,
                    cost: 0
                }]
            )
            .is_err()
        );
        assert!(
            SparseCosts::from_edges(
                1,
                1,
                &[Edge {
                    row: 1,
                    col: 0,
                    cost: 0
                }]
            )
            .is_err()
        );
    }

    #[test]
    fn greedy_is_not_enough() {
        // Greedy takes (0,0) at cost 0 and leaves row 1 unmatched; the optimum matches both.
        let edges = [
            Edge {
                row: 0,
                col: 0,
                cost: 0,
            },
            Edge {
                row: 0,
                col: 1,
                cost: 5,
            },
            Edge {
                row: 1,
                col: 0,
                cost: 1,
            },
        ];
        let p = SparseCosts::from_edges(2, 2, &edges).unwrap();
        let a = solve(&p, 100);
        assert_eq!(a.row_to_col, vec![Some(1), Some(0)]);
        assert_eq!(a.objective(100), 6 - 200);
    }

    #[test]
    fn matches_brute_force_on_random_instances() {
        let mut rng = ChaCha8Rng::seed_from_u64(2024);
        let mut solver = AssignmentSolver::new();
        let mut a = Assignment::default();
        for case in 0..3000 {
            let rows = rng.random_range(0..7);
            let cols = rng.random_range(0..7);
            let density: f64 = rng.random_range(0.1..1.0);
            // Small cost ranges make many ties; the outlier is sometimes below edge costs.
            let max_cost = *[3u32, 10, 500].get(rng.random_range(0..3)).unwrap();
            let outlier = if rng.random_bool(0.7) {
                max_cost + rng.random_range(1..50)
            } else {
                rng.random_range(0..=max_cost)
            };
            let cost: Vec<Vec<Option<u32>>> = (0..rows)
                .map(|_| {
                    (0..cols)
                        .map(|_| {
                            rng.random_bool(density)
                                .then(|| rng.random_range(0..=max_cost))
                        })
                        .collect()
                })
                .collect();
            let mut edges = Vec::new();
            for (r, row) in cost.iter().enumerate() {
                for (c, w) in row.iter().enumerate() {
                    if let Some(w) = *w {
                        edges.push(Edge {
                            row: r as u32,
                            col: c as u32,
                            cost: w,
                        });
                    }
                }
            }
            // Shuffle the edge order: the answer must not depend on it.
            for k in (1..edges.len()).rev() {
                edges.swap(k, rng.random_range(0..=k));
            }
            let p = SparseCosts::from_edges(rows, cols, &edges).unwrap();
            solver.solve_into(&p, outlier, &mut a);
            check_valid(&p, &a, &cost);
            let best = brute_force(rows, cols, &cost, outlier);
            assert_eq!(
                a.objective(outlier),
                best,
                "case {case}: {cost:?} outlier {outlier}"
            );
        }
    }

    #[test]
    fn triples_build_the_same_problem_as_rows() {
        let edges = [
            (1u32, 0u32, 5u32),
            (0, 1, 2),
            (1, 1, 3),
            (0, 0, 7),
            (2, 1, 1),
        ];
        let mut a = SparseCosts::new(0);
        a.fill_from_triples(3, 2, edges.iter().copied()).unwrap();
        let mut b = SparseCosts::new(2);
        b.push_row([(1, 2), (0, 7)]).unwrap();
        b.push_row([(0, 5), (1, 3)]).unwrap();
        b.push_row([(1, 1)]).unwrap();
        assert_eq!(a, b);
        assert!(a.fill_from_triples(1, 2, [(1, 0, 0)].into_iter()).is_err());
        assert!(a.fill_from_triples(2, 1, [(1, 1, 0)].into_iter()).is_err());
    }

    #[test]
    fn long_augmenting_chains() {
        // A chain where every row's cheapest column is its left neighbour's: inserting the
        // rows in order forces augmenting paths through the whole chain.
        let n = 200u32;
        let mut edges = Vec::new();
        for r in 0..n {
            edges.push(Edge {
                row: r,
                col: r,
                cost: 2,
            });
            edges.push(Edge {
                row: r,
                col: r + 1,
                cost: 1,
            });
        }
        let p = SparseCosts::from_edges(n as usize, n as usize + 1, &edges).unwrap();
        let a = solve(&p, 1000);
        assert_eq!(a.matched, n as usize);
        assert_eq!(a.edge_cost, i64::from(n));
    }
}
