//! The funnel's later stages: SURF-like gradient features of a 40 × 40 window (eight
//! signed and absolute gradient channels summed over 2 × 2 cells of a patch, L2
//! normalised) fed to a multilayer perceptron that gives a score and a box correction.
//!
//! The channels per pixel, with `dx`, `dy` the central differences (one-sided and doubled
//! at the border): `dx, |dx|` where `dy ≥ 0`, `dx, |dx|` where `dy < 0`, `dy, |dy|` where
//! `dx ≥ 0`, `dy, |dy|` where `dx < 0`. The feature pool is SeetaFace's: patches of 1 × 1,
//! 1 × 2, 2 × 1, 2 × 3 and 3 × 2 units from 16 px up to the window, placed every 16 px.

use super::model::{Layer, SurfStage};

/// The window side the stages see.
pub(crate) const WINDOW: usize = 40;
/// Gradient channels.
const CHANNELS: usize = 8;
/// Values per feature: 2 × 2 cells × 8 channels.
pub(crate) const FEATURE_DIM: usize = 4 * CHANNELS;

/// One pooled feature: a patch of the window split in 2 × 2 cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Patch {
    x: usize,
    y: usize,
    width: usize,
    height: usize,
}

/// SeetaFace's pool, in its order.
fn pool() -> Vec<Patch> {
    const FORMATS: [(usize, usize); 5] = [(1, 1), (1, 2), (2, 1), (2, 3), (3, 2)];
    const MIN: usize = 16;
    const STEP: usize = 16;
    let mut out = Vec::new();
    for (fw, fh) in FORMATS {
        for height in MIN..=WINDOW {
            if height % 2 != 0 || height % fh != 0 {
                continue;
            }
            let width = height / fh * fw;
            if width % 2 != 0 || !(MIN..=WINDOW).contains(&width) {
                continue;
            }
            for y in (0..=WINDOW - height).step_by(STEP) {
                for x in (0..=WINDOW - width).step_by(STEP) {
                    out.push(Patch {
                        x,
                        y,
                        width,
                        height,
                    });
                }
            }
        }
    }
    out
}

/// How many features the pool holds (model feature ids run from 1 to this).
pub(crate) fn pool_size() -> usize {
    pool().len()
}

/// The gradient channels' integral image of one window, and the pool.
#[derive(Debug)]
pub(crate) struct SurfMap {
    pool: Vec<Patch>,
    /// `(WINDOW + 1)² × CHANNELS` inclusive integral with a zero first row and column.
    integral: Vec<i32>,
    dx: Vec<i32>,
    dy: Vec<i32>,
}

impl Default for SurfMap {
    fn default() -> Self {
        SurfMap {
            pool: pool(),
            integral: vec![0; (WINDOW + 1) * (WINDOW + 1) * CHANNELS],
            dx: vec![0; WINDOW * WINDOW],
            dy: vec![0; WINDOW * WINDOW],
        }
    }
}

impl SurfMap {
    /// Builds the map of a `WINDOW × WINDOW` row-major window.
    pub(crate) fn compute(&mut self, window: &[u8]) {
        let n = WINDOW;
        let row = |y: usize| &window[y * n..(y + 1) * n];
        for (y, (dx, dy)) in self
            .dx
            .chunks_exact_mut(n)
            .zip(self.dy.chunks_exact_mut(n))
            .enumerate()
        {
            let r = row(y);
            dx[0] = (i32::from(r[1]) - i32::from(r[0])) * 2;
            dx[n - 1] = (i32::from(r[n - 1]) - i32::from(r[n - 2])) * 2;
            for ((d, &a), &b) in dx[1..n - 1].iter_mut().zip(&r[..n - 2]).zip(&r[2..]) {
                *d = i32::from(b) - i32::from(a);
            }
            let (up, down, twice) = match y {
                0 => (row(0), row(1), 2),
                _ if y == n - 1 => (row(n - 2), row(n - 1), 2),
                _ => (row(y - 1), row(y + 1), 1),
            };
            for ((d, &a), &b) in dy.iter_mut().zip(up).zip(down) {
                *d = (i32::from(b) - i32::from(a)) * twice;
            }
        }
        integrate(&self.dx, &self.dy, &mut self.integral);
    }

    /// Writes the normalised vector of pool feature `index` (0-based) into `out`
    /// ([`FEATURE_DIM`] values: cells row by row, channels within a cell).
    fn feature(&self, index: usize, out: &mut [f32]) {
        let f = self.pool[index];
        let (cw, ch) = (f.width / 2, f.height / 2);
        let stride = (WINDOW + 1) * CHANNELS;
        let mut raw = [0i32; FEATURE_DIM];
        for cy in 0..2 {
            for cx in 0..2 {
                let (x0, y0) = (f.x + cx * cw, f.y + cy * ch);
                let (x1, y1) = (x0 + cw, y0 + ch);
                for c in 0..CHANNELS {
                    let at = |x: usize, y: usize| self.integral[y * stride + x * CHANNELS + c];
                    raw[(cy * 2 + cx) * CHANNELS + c] =
                        at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
                }
            }
        }
        let norm: f64 = raw
            .iter()
            .map(|&v| (i64::from(v) * i64::from(v)) as f64)
            .sum();
        if norm == 0.0 {
            out.fill(0.0);
        } else {
            let norm = norm.sqrt() as f32;
            for (o, &v) in out.iter_mut().zip(&raw) {
                *o = v as f32 / norm;
            }
        }
    }
}

/// The eight channels' inclusive integral (zero first row and column) from the
/// window's gradients.
fn integrate(dx: &[i32], dy: &[i32], integral: &mut [i32]) {
    let n = WINDOW;
    let stride = (n + 1) * CHANNELS;
    for y in 0..n {
        let mut acc = [0i32; CHANNELS];
        let (above, here) = integral.split_at_mut((y + 1) * stride);
        let above = &above[y * stride..];
        let dxs = &dx[y * n..(y + 1) * n];
        let dys = &dy[y * n..(y + 1) * n];
        for (((&dx, &dy), out), prev) in dxs
            .iter()
            .zip(dys)
            .zip(here[CHANNELS..stride].chunks_exact_mut(CHANNELS))
            .zip(above[CHANNELS..stride].chunks_exact(CHANNELS))
        {
            // All ones where negative, for branch-free channel selection.
            let (ny, nx) = (-i32::from(dy < 0), -i32::from(dx < 0));
            let (ax, ay) = (dx.abs(), dy.abs());
            let v = [
                dx & !ny,
                ax & !ny,
                dx & ny,
                ax & ny,
                dy & !nx,
                ay & !nx,
                dy & nx,
                ay & nx,
            ];
            for c in 0..CHANNELS {
                acc[c] += v[c];
                out[c] = prev[c] + acc[c];
            }
        }
    }
}

/// The outputs of a SURF-MLP stage for one window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MlpOutput {
    /// Face score in (0, 1).
    pub score: f32,
    /// Box correction: x shift, y shift and size, each in (0, 1) (0.5 = unchanged).
    pub regression: [f32; 3],
}

/// Buffers for [`evaluate`].
#[derive(Debug, Default)]
pub(crate) struct MlpScratch {
    a: Vec<f32>,
    b: Vec<f32>,
}

/// `out[j] = Σ w[j][i] · x[i] + bias[j]`, in eight partial sums per row.
fn affine(layer: &Layer, x: &[f32], out: &mut Vec<f32>) {
    out.clear();
    out.extend(
        layer
            .weights
            .chunks_exact(layer.input)
            .zip(&layer.bias)
            .map(|(row, &b)| {
                let mut acc = [0.0f32; 8];
                let (rc, xc) = (row.chunks_exact(8), x.chunks_exact(8));
                let (rr, xr) = (rc.remainder(), xc.remainder());
                for (r, v) in rc.zip(xc) {
                    for k in 0..8 {
                        acc[k] += r[k] * v[k];
                    }
                }
                let tail: f32 = rr.iter().zip(xr).map(|(a, b)| a * b).sum();
                acc.iter().sum::<f32>() + tail + b
            }),
    );
}

/// Runs `stage` on the window whose map is `map`.
pub(crate) fn evaluate(stage: &SurfStage, map: &SurfMap, scratch: &mut MlpScratch) -> MlpOutput {
    let MlpScratch { a, b } = scratch;
    a.clear();
    a.resize(stage.feature_ids.len() * FEATURE_DIM, 0.0);
    for (&id, out) in stage
        .feature_ids
        .iter()
        .zip(a.chunks_exact_mut(FEATURE_DIM))
    {
        map.feature(id - 1, out);
    }
    let last = stage.layers.len() - 1;
    for (k, layer) in stage.layers.iter().enumerate() {
        affine(layer, a, b);
        if k < last {
            b.iter_mut().for_each(|v| *v = v.max(0.0));
        } else {
            b.iter_mut().for_each(|v| *v = 1.0 / (1.0 + (-*v).exp()));
        }
        std::mem::swap(a, b);
    }
    MlpOutput {
        score: a[0],
        regression: [a[1], a[2], a[3]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_pool_has_seetaface_size_and_every_patch_fits() {
        let p = pool();
        // 1x1: 16..40 step 2 (13 sizes), etc.; the total SeetaFace's code builds.
        assert!(
            p.iter()
                .all(|f| f.x + f.width <= WINDOW && f.y + f.height <= WINDOW)
        );
        assert!(p.iter().all(|f| f.width % 2 == 0 && f.height % 2 == 0));
        assert_eq!(
            p[0],
            Patch {
                x: 0,
                y: 0,
                width: 16,
                height: 16
            }
        );
        assert_eq!(p.len(), pool_size());
    }

    #[test]
    fn cell_sums_equal_direct_sums() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
        let win: Vec<u8> = (0..WINDOW * WINDOW).map(|_| rng.random()).collect();
        let mut map = SurfMap::default();
        map.compute(&win);
        // Direct channel values per pixel.
        let ch = |x: usize, y: usize, c: usize| -> i64 {
            let (dx, dy) = (map.dx[y * WINDOW + x], map.dy[y * WINDOW + x]);
            let v = match c {
                0 | 1 if dy < 0 => 0,
                2 | 3 if dy >= 0 => 0,
                4 | 5 if dx < 0 => 0,
                6 | 7 if dx >= 0 => 0,
                0 | 2 => dx,
                1 | 3 => dx.abs(),
                4 | 6 => dy,
                _ => dy.abs(),
            };
            i64::from(v)
        };
        let mut out = [0.0f32; FEATURE_DIM];
        for index in [0, 7, 20, pool_size() - 1] {
            map.feature(index, &mut out);
            let f = map.pool[index];
            let (cw, chh) = (f.width / 2, f.height / 2);
            let mut raw = [0i64; FEATURE_DIM];
            for cell in 0..4 {
                let (x0, y0) = (f.x + (cell % 2) * cw, f.y + (cell / 2) * chh);
                for c in 0..CHANNELS {
                    raw[cell * CHANNELS + c] = (y0..y0 + chh)
                        .flat_map(|y| (x0..x0 + cw).map(move |x| (x, y)))
                        .map(|(x, y)| ch(x, y, c))
                        .sum();
                }
            }
            let norm = raw.iter().map(|&v| (v * v) as f64).sum::<f64>().sqrt();
            for (k, (&o, &r)) in out.iter().zip(&raw).enumerate() {
                assert!(
                    (f64::from(o) - r as f64 / norm).abs() < 1e-6,
                    "feature {index} {k}"
                );
            }
        }
        // Central differences inside, doubled one-sided differences at the border.
        let p = |x: usize, y: usize| i32::from(win[y * WINDOW + x]);
        assert_eq!(map.dx[5 * WINDOW + 7], p(8, 5) - p(6, 5));
        assert_eq!(map.dx[5 * WINDOW], 2 * (p(1, 5) - p(0, 5)));
        assert_eq!(
            map.dy[(WINDOW - 1) * WINDOW + 3],
            2 * (p(3, WINDOW - 1) - p(3, WINDOW - 2))
        );
    }

    #[test]
    fn affine_equals_a_plain_dot_product() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(43);
        let layer = Layer {
            input: 21,
            weights: (0..63).map(|_| rng.random_range(-1.0..1.0)).collect(),
            bias: vec![0.5, -0.25, 0.0],
        };
        let x: Vec<f32> = (0..21).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut out = Vec::new();
        affine(&layer, &x, &mut out);
        for (j, &o) in out.iter().enumerate() {
            let want: f64 = (0..21)
                .map(|i| f64::from(layer.weights[j * 21 + i]) * f64::from(x[i]))
                .sum::<f64>()
                + f64::from(layer.bias[j]);
            assert!((f64::from(o) - want).abs() < 1e-5);
        }
        assert_eq!(out.len(), 3);
    }
}
