//! Exact top-k inner-product search by a vectorised scan over a contiguous, blocked
//! template matrix (the 1:N path above the k-d tree's crossover dimension).
//!
//! # Layout
//! Templates are stored in blocks of [`LANES`] (8): inside a block, coordinate `d` of its
//! eight templates is eight consecutive floats, so that one vector load holds the same
//! coordinate of eight templates and one fused multiply-add per coordinate scores all of them
//! (FAISS calls this the "transposed" layout of its SIMD kernels). The last block is padded
//! with zero templates, which are never reported.
//!
//! # Search
//! Four blocks (32 templates) are scored at once, so that four independent accumulators
//! hide the latency of the multiply-adds; each block's eight scores are compared with the
//! current k-th best in one vector comparison, and only the rare templates above it enter the
//! sorted top-k list. The scan is exact: every template is scored, ties go to the lower
//! template index, exactly as sorting every score would give (the tests compare with that).

use crate::error::{Error, Result};

/// Templates per block of the matrix (one 256-bit vector of `f32`).
pub const LANES: usize = 8;

/// Blocks scored together (independent accumulators).
const GROUP: usize = 4;

/// One template found by [`TemplateMatrix::nearest_into`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour {
    /// Row of the template in the matrix (the order it was given in).
    pub template: usize,
    /// Inner product of the probe with that template.
    pub score: f32,
}

/// Which machine code scores the blocks. Both score every template; they may differ in the
/// last bit of a score (the AVX2 code fuses each multiply with its add).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ScanCode {
    /// AVX2 + FMA when the CPU has them (checked at run time), else portable.
    #[default]
    Auto,
    /// Portable code for the build target only (for comparisons).
    Portable,
}

/// Templates of one length, blocked for the scan; built once, searched many times.
///
/// ```
/// use wavegate::matcher::scan::TemplateMatrix;
/// let rows = [1.0, 0.0, 0.0, 1.0, 0.6, 0.8];
/// let matrix = TemplateMatrix::from_rows(&rows, 2)?;
/// let mut top = Vec::new();
/// matrix.nearest_into(&[0.0, 1.0], 2, &mut top)?;
/// assert_eq!((top[0].template, top[1].template), (1, 2));
/// assert!((top[1].score - 0.8).abs() < 1e-6);
/// # Ok::<(), wavegate::Error>(())
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TemplateMatrix {
    dim: usize,
    len: usize,
    /// `blocks × dim × LANES`: block `b`, coordinate `d`, lane `l` at `(b·dim + d)·LANES + l`.
    data: Vec<f32>,
}

impl TemplateMatrix {
    /// The matrix of `rows` (row-major, `len × dim`). Fails when `dim` is 0 or `rows` is
    /// not a whole number of rows.
    pub fn from_rows(rows: &[f32], dim: usize) -> Result<Self> {
        if dim == 0 {
            return Err(Error::Parameter {
                name: "dim",
                value: "0".into(),
                expected: "a template length of at least 1",
            });
        }
        if !rows.len().is_multiple_of(dim) {
            return Err(Error::Shape {
                what: "template matrix",
                expected: format!("a multiple of the template length {dim}"),
                got: format!("{} values", rows.len()),
            });
        }
        let len = rows.len() / dim;
        let blocks = len.div_ceil(LANES);
        let mut data = vec![0.0f32; blocks * dim * LANES];
        for (i, row) in rows.chunks_exact(dim).enumerate() {
            let (b, l) = (i / LANES, i % LANES);
            let block = &mut data[b * dim * LANES..(b + 1) * dim * LANES];
            for (d, &v) in row.iter().enumerate() {
                block[d * LANES + l] = v;
            }
        }
        Ok(TemplateMatrix { dim, len, data })
    }

    /// Template length.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of templates.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the matrix holds no template.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Coordinate `d` of template `i` (`None` out of range).
    pub fn get(&self, i: usize, d: usize) -> Option<f32> {
        if i >= self.len || d >= self.dim {
            return None;
        }
        let (b, l) = (i / LANES, i % LANES);
        Some(self.data[(b * self.dim + d) * LANES + l])
    }

    /// The `k` templates of largest inner product with `probe`, best first (ties: lower
    /// template index first), into `out` (cleared; fewer than `k` when the matrix is
    /// smaller). Fails when the probe's length is not the matrix's.
    pub fn nearest_into(&self, probe: &[f32], k: usize, out: &mut Vec<Neighbour>) -> Result<()> {
        self.nearest_with(probe, k, ScanCode::Auto, out)
    }

    /// [`nearest_into`](Self::nearest_into) on a chosen [`ScanCode`].
    pub fn nearest_with(
        &self,
        probe: &[f32],
        k: usize,
        code: ScanCode,
        out: &mut Vec<Neighbour>,
    ) -> Result<()> {
        if probe.len() != self.dim {
            return Err(Error::Shape {
                what: "probe length",
                expected: self.dim.to_string(),
                got: probe.len().to_string(),
            });
        }
        out.clear();
        let k = k.min(self.len);
        if k == 0 {
            return Ok(());
        }
        let mut top = TopK { k, items: out };
        if use_avx2(code) {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: use_avx2 checked at run time that this CPU has AVX2 and FMA, the only
            // requirement of scan_avx2. Measured gain over the portable loop (`wavegate
            // bench match --paths scan,scan-portable`, CPU time): 1.75x at 10k templates of
            // 39 dimensions (0.020 against 0.035 ms), none at 100k (memory bound).
            unsafe {
                scan_avx2(self, probe, &mut top)
            };
            return Ok(());
        }
        scan_portable(self, probe, &mut top);
        Ok(())
    }

    /// Blocks and the number of real templates in block `b`.
    fn lanes_in(&self, b: usize) -> usize {
        (self.len - b * LANES).min(LANES)
    }
}

/// The sorted k best so far (scores descending, then index ascending).
struct TopK<'a> {
    k: usize,
    items: &'a mut Vec<Neighbour>,
}

impl TopK<'_> {
    /// Scores at or below this cannot enter (templates come in index order, so a tie with
    /// the k-th never displaces it).
    #[inline(always)]
    fn threshold(&self) -> f32 {
        if self.items.len() < self.k {
            f32::NEG_INFINITY
        } else {
            // len == k ≥ 1 here
            self.items[self.k - 1].score
        }
    }

    #[cold]
    fn offer(&mut self, template: usize, score: f32) {
        let beats = score > self.threshold(); // false for NaN
        if !beats {
            return;
        }
        if self.items.len() == self.k {
            self.items.pop();
        }
        // First position whose score is below: equal scores keep their (lower) index first.
        let at = self.items.partition_point(|n| n.score >= score);
        self.items.insert(at, Neighbour { template, score });
    }

    /// Offers the lanes of block `b` whose score beats the threshold.
    #[inline(always)]
    fn offer_block(&mut self, matrix: &TemplateMatrix, b: usize, scores: &[f32; LANES]) {
        let t = self.threshold();
        // One comparison per lane, branch-free, so that the common case (nothing enters)
        // is a single test.
        let any = scores.iter().fold(false, |a, &s| a | (s > t));
        if any {
            for (l, &s) in scores.iter().enumerate().take(matrix.lanes_in(b)) {
                self.offer(b * LANES + l, s);
            }
        }
    }
}

/// Whether to take the AVX2 + FMA code.
fn use_avx2(code: ScanCode) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        code == ScanCode::Auto
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = code;
        false
    }
}

/// Portable scan: the same blocks, eight lanes per accumulator array.
fn scan_portable(matrix: &TemplateMatrix, probe: &[f32], top: &mut TopK<'_>) {
    let dim = matrix.dim;
    let stride = dim * LANES;
    for (b, block) in matrix.data.chunks_exact(stride).enumerate() {
        let mut acc = [0.0f32; LANES];
        for (&q, column) in probe.iter().zip(block.chunks_exact(LANES)) {
            for (a, &v) in acc.iter_mut().zip(column) {
                *a += q * v;
            }
        }
        top.offer_block(matrix, b, &acc);
    }
}

/// AVX2 + FMA scan, [`GROUP`] blocks at a time.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn scan_avx2(matrix: &TemplateMatrix, probe: &[f32], top: &mut TopK<'_>) {
    use std::arch::x86_64::*;
    let dim = matrix.dim;
    let stride = dim * LANES;
    let blocks = matrix.data.len() / stride;
    let data = matrix.data.as_ptr();
    let mut b = 0;
    let mut scores = [[0.0f32; LANES]; GROUP];
    while b + GROUP <= blocks {
        // SAFETY (all loads below): block b + j, coordinate d lies at
        // ((b + j)·dim + d)·LANES, and b + j < blocks, d < dim, so the eight floats read are
        // inside `data`; loadu has no alignment requirement.
        let mut acc = [_mm256_setzero_ps(); GROUP];
        let base = unsafe { data.add(b * stride) };
        for (d, &q) in probe.iter().enumerate() {
            let qv = _mm256_set1_ps(q);
            for (j, a) in acc.iter_mut().enumerate() {
                let v = unsafe { _mm256_loadu_ps(base.add(j * stride + d * LANES)) };
                *a = _mm256_fmadd_ps(qv, v, *a);
            }
        }
        let t = _mm256_set1_ps(top.threshold());
        let mut mask = 0;
        for (j, a) in acc.iter().enumerate() {
            mask |= _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(*a, t)) << (j * LANES);
        }
        if mask != 0 {
            for (j, a) in acc.iter().enumerate() {
                // SAFETY: scores[j] is LANES floats, the size of one __m256.
                unsafe { _mm256_storeu_ps(scores[j].as_mut_ptr(), *a) };
                top.offer_block(matrix, b + j, &scores[j]);
            }
        }
        b += GROUP;
    }
    while b < blocks {
        let mut acc = _mm256_setzero_ps();
        let base = unsafe { data.add(b * stride) };
        for (d, &q) in probe.iter().enumerate() {
            // SAFETY: as above, block b < blocks and d < dim.
            let v = unsafe { _mm256_loadu_ps(base.add(d * LANES)) };
            acc = _mm256_fmadd_ps(_mm256_set1_ps(q), v, acc);
        }
        // SAFETY: scores[0] is LANES floats.
        unsafe { _mm256_storeu_ps(scores[0].as_mut_ptr(), acc) };
        top.offer_block(matrix, b, &scores[0]);
        b += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The slow obvious version: every score in f64, sorted.
    fn brute_force(rows: &[f32], dim: usize, probe: &[f32], k: usize) -> Vec<(usize, f64)> {
        let mut all: Vec<(usize, f64)> = rows
            .chunks_exact(dim)
            .enumerate()
            .map(|(i, r)| {
                let s = r
                    .iter()
                    .zip(probe)
                    .map(|(&a, &b)| f64::from(a) * f64::from(b))
                    .sum();
                (i, s)
            })
            .collect();
        all.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        all.truncate(k);
        all
    }

    fn check(rows: &[f32], dim: usize, probe: &[f32], k: usize) {
        let m = TemplateMatrix::from_rows(rows, dim).unwrap();
        let want = brute_force(rows, dim, probe, k);
        for code in [ScanCode::Auto, ScanCode::Portable] {
            let mut got = Vec::new();
            m.nearest_with(probe, k, code, &mut got).unwrap();
            assert_eq!(got.len(), want.len(), "{code:?} dim {dim} k {k}");
            for (r, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(
                    (f64::from(g.score) - w.1).abs() < 1e-4,
                    "{code:?} rank {r}: {g:?} vs {w:?}"
                );
                // A different template only for a score tie (within rounding).
                if g.template != w.0 {
                    let exact = brute_force(rows, dim, probe, usize::MAX);
                    let s = exact.iter().find(|e| e.0 == g.template).unwrap().1;
                    assert!((s - w.1).abs() < 1e-5, "{code:?} rank {r}: {g:?} vs {w:?}");
                }
            }
            for pair in got.windows(2) {
                assert!(pair[0].score >= pair[1].score);
            }
        }
    }

    #[test]
    fn matches_brute_force_on_random_matrices() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for (len, dim) in [
            (1, 1),
            (7, 3),
            (8, 39),
            (33, 39),
            (100, 5),
            (257, 39),
            (1000, 16),
        ] {
            let rows: Vec<f32> = (0..len * dim)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            for _ in 0..5 {
                let probe: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
                for k in [1, 5, 10, len, len + 3] {
                    check(&rows, dim, &probe, k);
                }
            }
        }
    }

    #[test]
    fn ties_go_to_the_lower_index_and_padding_is_never_reported() {
        // Twenty equal templates: the first five win; the zero padding of the last block
        // (scores 0 > -1) must not appear.
        let rows: Vec<f32> = (0..20).flat_map(|_| [-1.0f32, 0.0]).collect();
        let m = TemplateMatrix::from_rows(&rows, 2).unwrap();
        let mut top = Vec::new();
        m.nearest_into(&[1.0, 0.0], 30, &mut top).unwrap();
        assert_eq!(top.len(), 20);
        assert!(top.iter().all(|n| n.score == -1.0));
        m.nearest_into(&[1.0, 0.0], 5, &mut top).unwrap();
        let idx: Vec<usize> = top.iter().map(|n| n.template).collect();
        assert_eq!(idx, [0, 1, 2, 3, 4]);
    }

    #[test]
    fn bad_shapes_are_errors_and_empty_is_empty() {
        assert!(TemplateMatrix::from_rows(&[1.0, 2.0, 3.0], 2).is_err());
        assert!(TemplateMatrix::from_rows(&[], 0).is_err());
        let m = TemplateMatrix::from_rows(&[1.0, 2.0], 2).unwrap();
        let mut top = vec![Neighbour {
            template: 9,
            score: 9.0,
        }];
        assert!(m.nearest_into(&[1.0], 1, &mut top).is_err());
        m.nearest_into(&[1.0, 1.0], 0, &mut top).unwrap();
        assert!(top.is_empty());
        let empty = TemplateMatrix::from_rows(&[], 3).unwrap();
        empty.nearest_into(&[1.0, 1.0, 1.0], 4, &mut top).unwrap();
        assert!(top.is_empty());
        assert_eq!(m.get(0, 1), Some(2.0));
        assert_eq!(m.get(1, 0), None);
    }
}
