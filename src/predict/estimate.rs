//! The robust fit of the motion field's coefficients at one pyramid level: Gauss–Newton on
//! the brightness-constancy residual, iteratively reweighted least squares for the M-estimator,
//! and block Gauss–Seidel on the sparse normal equations of the hat-function expansion.
//!
//! The model at level l (samples 2^l full-resolution pixels apart) is
//! `A(i) ≈ B(i − v(P(i)) / 2^l)`, with `A` the newer frame's approximation band, `B` the
//! older one's, `P(i)` the full-resolution position of sample `i` and `v` the [`Field`] in
//! full-resolution pixels. Linearising around the current field, the residual after an
//! update `δ` is `r0 + ∇B·δ / 2^l`; each IRLS step solves the weighted normal equations
//! `(JᵀWJ + λS + μD) δ = −JᵀW r0 − λS c` (S: first-difference smoothness between neighbour
//! nodes on the total coefficients `c`, D: Levenberg–Marquardt damping on the diagonal).
//! Samples whose source falls outside the older band get no weight.

use super::field::{Field, Tap};
use super::pyramid::level_position;
use super::robust::RobustLoss;
use crate::plane::Plane;

/// Settings of one level's fit (validated by the predictor).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FitSettings {
    /// IRLS (Gauss–Newton) iterations.
    pub(crate) iterations: usize,
    /// Gauss–Seidel sweeps per iteration.
    pub(crate) sweeps: usize,
    /// The robust loss.
    pub(crate) loss: RobustLoss,
    /// Smallest robust scale σ, in grey levels.
    pub(crate) sigma_min: f32,
    /// Smoothness weight relative to the mean data term per node.
    pub(crate) smoothness: f32,
    /// Levenberg–Marquardt damping relative to each node's data term.
    pub(crate) damping: f32,
}

/// Per-cell sums of absolute residuals, with zero motion and with the fitted field.
#[derive(Clone, Debug, Default)]
pub(crate) struct CellErrors {
    /// Σ|A − B| per field cell (row-major, `field.cells()`).
    pub(crate) zero_motion: Vec<f32>,
    /// Σ|A − B(i − v)| per field cell.
    pub(crate) compensated: Vec<f32>,
    /// Samples per cell.
    pub(crate) count: Vec<u32>,
}

/// Per-pixel and per-node buffers of the fit, kept between frames.
#[derive(Clone, Debug, Default)]
pub(crate) struct FitWorkspace {
    taps_x: Vec<Tap>,
    taps_y: Vec<Tap>,
    r: Vec<f32>,
    jx: Vec<f32>,
    jy: Vec<f32>,
    valid: Vec<bool>,
    cells: Vec<[f32; ACC]>,
    h: Vec<[[f32; 3]; 9]>,
    b: Vec<[f32; 2]>,
    delta: Vec<[f32; 2]>,
    row_vx: Vec<f32>,
    row_vy: Vec<f32>,
}

/// Accumulators per cell: 10 corner pairs × 3 entries of JJᵀ, then 4 corners × 2 of J r.
const ACC: usize = 38;
const PAIRS: [(usize, usize); 10] = [
    (0, 0),
    (0, 1),
    (0, 2),
    (0, 3),
    (1, 1),
    (1, 2),
    (1, 3),
    (2, 2),
    (2, 3),
    (3, 3),
];
/// Index of the node itself among its 3 × 3 neighbourhood.
const SELF: usize = 4;

/// A bilinear sample of three planes at one position, with the position clamped inside.
struct Sample {
    value: f32,
    gx: f32,
    gy: f32,
    inside: bool,
}

#[inline]
fn sample3(b: &Plane<f32>, gx: &Plane<f32>, gy: &Plane<f32>, x: f32, y: f32) -> Sample {
    let (w, h) = b.dims();
    let (maxx, maxy) = ((w - 1) as f32, (h - 1) as f32);
    let inside = x >= 0.0 && y >= 0.0 && x <= maxx && y <= maxy;
    let (x, y) = (x.clamp(0.0, maxx), y.clamp(0.0, maxy));
    let (x0, y0) = (x as usize, y as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (ax, ay) = (x - x0 as f32, y - y0 as f32);
    let (i00, i10, i01, i11) = (y0 * w + x0, y0 * w + x1, y1 * w + x0, y1 * w + x1);
    let blend = |p: &[f32]| {
        let top = p[i00] + ax * (p[i10] - p[i00]);
        let bottom = p[i01] + ax * (p[i11] - p[i01]);
        top + ay * (bottom - top)
    };
    Sample {
        value: blend(b.data()),
        gx: blend(gx.data()),
        gy: blend(gy.data()),
        inside,
    }
}

impl FitWorkspace {
    /// Taps of every sample position of a `w × h` level on the field's axes.
    fn prepare(&mut self, w: usize, h: usize, level: usize, field: &Field) {
        self.taps_x.clear();
        self.taps_x
            .extend((0..w).map(|i| field.tap(level_position(i, level), field.nx)));
        self.taps_y.clear();
        self.taps_y
            .extend((0..h).map(|j| field.tap(level_position(j, level), field.ny)));
        let n = w * h;
        self.r.resize(n, 0.0);
        self.jx.resize(n, 0.0);
        self.jy.resize(n, 0.0);
        self.valid.resize(n, false);
    }

    /// Residuals and Jacobians of every sample under the current field; returns the robust
    /// scale estimate (1.2533 × mean |r| over valid samples, the Gaussian σ).
    fn residuals(&mut self, a: &Plane<f32>, bands: Bands<'_>, level: usize, field: &Field) -> f32 {
        let (w, h) = a.dims();
        let inv = 1.0 / (1usize << level) as f32;
        let (mut sum, mut count) = (0.0f64, 0usize);
        for j in 0..h {
            field.blend_row(self.taps_y[j], &mut self.row_vx, &mut self.row_vy);
            let row = a.row(j);
            for (i, (&ai, &tx)) in row.iter().zip(&self.taps_x).enumerate() {
                let vx = Field::along(&self.row_vx, tx);
                let vy = Field::along(&self.row_vy, tx);
                let s = sample3(
                    bands.b,
                    bands.gx,
                    bands.gy,
                    i as f32 - vx * inv,
                    j as f32 - vy * inv,
                );
                let k = j * w + i;
                let r = ai - s.value;
                self.r[k] = r;
                self.jx[k] = s.gx * inv;
                self.jy[k] = s.gy * inv;
                self.valid[k] = s.inside;
                if s.inside {
                    sum += f64::from(r.abs());
                    count += 1;
                }
            }
        }
        if count == 0 {
            return 0.0;
        }
        1.2533 * (sum / count as f64) as f32
    }

    /// Accumulates the weighted normal equations per cell, then scatters them to nodes.
    fn normal_equations(
        &mut self,
        w: usize,
        h: usize,
        field: &Field,
        loss: RobustLoss,
        sigma: f32,
    ) {
        let (cx, cy) = field.cells();
        self.cells.clear();
        self.cells.resize(cx * cy, [0.0; ACC]);
        for j in 0..h {
            let ty = self.taps_y[j];
            let (wy0, wy1) = (1.0 - ty.frac, ty.frac);
            for i in 0..w {
                let k = j * w + i;
                if !self.valid[k] {
                    continue;
                }
                let tx = self.taps_x[i];
                let (wx0, wx1) = (1.0 - tx.frac, tx.frac);
                let phi = [wx0 * wy0, wx1 * wy0, wx0 * wy1, wx1 * wy1];
                let (r, jx, jy) = (self.r[k], self.jx[k], self.jy[k]);
                let wgt = loss.weight(r, sigma);
                let (xx, xy, yy) = (wgt * jx * jx, wgt * jx * jy, wgt * jy * jy);
                let (xr, yr) = (wgt * jx * r, wgt * jy * r);
                let acc = &mut self.cells[ty.cell * cx + tx.cell];
                for (p, &(a, b)) in PAIRS.iter().enumerate() {
                    let f = phi[a] * phi[b];
                    acc[3 * p] += f * xx;
                    acc[3 * p + 1] += f * xy;
                    acc[3 * p + 2] += f * yy;
                }
                for (c, &f) in phi.iter().enumerate() {
                    acc[30 + 2 * c] += f * xr;
                    acc[30 + 2 * c + 1] += f * yr;
                }
            }
        }
        let nodes = field.nx * field.ny;
        self.h.clear();
        self.h.resize(nodes, [[0.0; 3]; 9]);
        self.b.clear();
        self.b.resize(nodes, [0.0; 2]);
        for cj in 0..cy {
            for ci in 0..cx {
                let acc = &self.cells[cj * cx + ci];
                let node = |c: usize| (cj + (c >> 1)) * field.nx + ci + (c & 1);
                for (p, &(a, b)) in PAIRS.iter().enumerate() {
                    let block = [acc[3 * p], acc[3 * p + 1], acc[3 * p + 2]];
                    let dx = (b & 1) as isize - (a & 1) as isize;
                    let dy = (b >> 1) as isize - (a >> 1) as isize;
                    let fwd = ((dy + 1) * 3 + dx + 1) as usize;
                    add3(&mut self.h[node(a)][fwd], block);
                    if a != b {
                        add3(&mut self.h[node(b)][8 - fwd], block);
                    }
                }
                for c in 0..4 {
                    let n = node(c);
                    self.b[n][0] -= acc[30 + 2 * c];
                    self.b[n][1] -= acc[30 + 2 * c + 1];
                }
            }
        }
    }

    /// Adds smoothness and damping, then runs block Gauss–Seidel for `δ`.
    fn solve(&mut self, field: &Field, s: &FitSettings) {
        let (nx, ny) = (field.nx, field.ny);
        let nodes = nx * ny;
        let trace: f32 = self.h.iter().map(|h| h[SELF][0] + h[SELF][2]).sum();
        let mean_diag = (trace / (2 * nodes) as f32).max(1e-6);
        let lambda = s.smoothness * mean_diag;
        for j in 0..ny {
            for i in 0..nx {
                let n = j * nx + i;
                for (di, dj, fwd) in [(1usize, 0usize, 5usize), (0, 1, 7)] {
                    let (mi, mj) = (i + di, j + dj);
                    if mi >= nx || mj >= ny {
                        continue;
                    }
                    let m = mj * nx + mi;
                    for (a, other) in [(n, m), (m, n)] {
                        self.h[a][SELF][0] += lambda;
                        self.h[a][SELF][2] += lambda;
                        self.b[a][0] -= lambda * (field.vx[a] - field.vx[other]);
                        self.b[a][1] -= lambda * (field.vy[a] - field.vy[other]);
                    }
                    self.h[n][fwd][0] -= lambda;
                    self.h[n][fwd][2] -= lambda;
                    self.h[m][8 - fwd][0] -= lambda;
                    self.h[m][8 - fwd][2] -= lambda;
                }
                let d = &mut self.h[n][SELF];
                d[0] += s.damping * d[0] + 1e-3 * mean_diag;
                d[2] += s.damping * d[2] + 1e-3 * mean_diag;
            }
        }
        self.delta.clear();
        self.delta.resize(nodes, [0.0; 2]);
        for _ in 0..s.sweeps {
            for j in 0..ny {
                for i in 0..nx {
                    let n = j * nx + i;
                    let [mut rx, mut ry] = self.b[n];
                    for (nb, blk) in self.h[n].iter().enumerate() {
                        if nb == SELF {
                            continue;
                        }
                        let (di, dj) = ((nb % 3) as isize - 1, (nb / 3) as isize - 1);
                        let (mi, mj) = (i as isize + di, j as isize + dj);
                        if mi < 0 || mj < 0 || mi >= nx as isize || mj >= ny as isize {
                            continue;
                        }
                        let d = self.delta[mj as usize * nx + mi as usize];
                        rx -= blk[0] * d[0] + blk[1] * d[1];
                        ry -= blk[1] * d[0] + blk[2] * d[1];
                    }
                    let [a, b, c] = self.h[n][SELF];
                    let det = a * c - b * b;
                    if det.abs() > 1e-12 {
                        self.delta[n] = [(c * rx - b * ry) / det, (a * ry - b * rx) / det];
                    }
                }
            }
        }
    }

    /// Runs the IRLS fit at one level, updating `field` in place.
    pub(crate) fn fit(
        &mut self,
        a: &Plane<f32>,
        bands: Bands<'_>,
        level: usize,
        field: &mut Field,
        s: &FitSettings,
    ) {
        let (w, h) = a.dims();
        self.prepare(w, h, level, field);
        // A step longer than two samples of this level is not trusted in one go.
        let max_step = 2.0 * (1usize << level) as f32;
        for _ in 0..s.iterations {
            // A floor above zero keeps the weights finite when every residual is zero.
            let sigma = self
                .residuals(a, bands, level, field)
                .max(s.sigma_min)
                .max(1e-3);
            self.normal_equations(w, h, field, s.loss, sigma);
            self.solve(field, s);
            for (n, d) in self.delta.iter().enumerate() {
                field.vx[n] += d[0].clamp(-max_step, max_step);
                field.vy[n] += d[1].clamp(-max_step, max_step);
            }
        }
    }

    /// Absolute residuals per field cell with zero motion and with the field of the last
    /// iteration of [`FitWorkspace::fit`] (before its final update: the pass is not repeated
    /// for it), which must have run on this level just before.
    pub(crate) fn cell_errors(
        &mut self,
        a: &Plane<f32>,
        bands: Bands<'_>,
        field: &Field,
        out: &mut CellErrors,
    ) {
        let (w, h) = a.dims();
        let (cx, cy) = field.cells();
        for v in [&mut out.zero_motion, &mut out.compensated] {
            v.clear();
            v.resize(cx * cy, 0.0);
        }
        out.count.clear();
        out.count.resize(cx * cy, 0);
        for j in 0..h {
            let ty = self.taps_y[j];
            let (ra, rb) = (a.row(j), bands.b.row(j));
            for i in 0..w {
                let c = ty.cell * cx + self.taps_x[i].cell;
                out.zero_motion[c] += (ra[i] - rb[i]).abs();
                out.compensated[c] += self.r[j * w + i].abs();
                out.count[c] += 1;
            }
        }
    }
}

/// The older frame's band at one level with its gradients.
#[derive(Clone, Copy)]
pub(crate) struct Bands<'a> {
    /// Samples.
    pub(crate) b: &'a Plane<f32>,
    /// Horizontal gradient.
    pub(crate) gx: &'a Plane<f32>,
    /// Vertical gradient.
    pub(crate) gy: &'a Plane<f32>,
}

fn add3(dst: &mut [f32; 3], v: [f32; 3]) {
    dst[0] += v[0];
    dst[1] += v[1];
    dst[2] += v[2];
}

#[cfg(test)]
mod tests {
    use super::*;

    fn smooth(x: f32, y: f32) -> f32 {
        128.0 + 50.0 * (x / 5.0).sin() * (y / 7.0).cos() + 30.0 * ((x + y) / 11.0).cos()
    }

    #[test]
    fn recovers_a_constant_subpixel_translation() {
        // A = B shifted by v = (1.3, -0.7): A(i) = B(i - v).
        let (w, h) = (48, 40);
        let b = Plane::from_fn(w, h, |x, y| smooth(x as f32, y as f32));
        let a = Plane::from_fn(w, h, |x, y| smooth(x as f32 - 1.3, y as f32 + 0.7));
        let mut gx = Plane::new(0, 0);
        let mut gy = Plane::new(0, 0);
        super::super::pyramid::gradients(&b, &mut gx, &mut gy);
        let mut field = Field::default();
        field.reset(w, h, 16.0);
        let settings = FitSettings {
            iterations: 8,
            sweeps: 10,
            loss: RobustLoss::Lorentzian,
            sigma_min: 1.0,
            smoothness: 0.1,
            damping: 0.1,
        };
        let mut ws = FitWorkspace::default();
        let bands = Bands {
            b: &b,
            gx: &gx,
            gy: &gy,
        };
        ws.fit(&a, bands, 0, &mut field, &settings);
        let (vx, vy) = field.at(24.0, 20.0);
        assert!(
            (vx - 1.3).abs() < 0.05 && (vy + 0.7).abs() < 0.05,
            "({vx}, {vy})"
        );
    }
}
