//! A dense motion field written as a linear B-spline (hat-function) expansion on a node grid:
//! the scaling functions of the linear-spline wavelet, refined dyadically coarse to fine.
//!
//! Node `(i, j)` sits at the full-resolution position `(i·s, j·s)` for the grid spacing `s`;
//! the field at `p` is the bilinear blend of the four nodes around it (clamped to the grid
//! at its ends). Halving `s` puts the new nodes on the old ones and on the midpoints between
//! them, where the refined expansion takes the coarse field's values, so it represents the
//! coarse field exactly: the finer level's fit then adds only the detail.
//!
//! Values are displacements in full-resolution pixels; [`super::wavelet`] documents their
//! sign.

/// The field's coefficients: one (vx, vy) per node.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Field {
    /// Nodes per row.
    pub(crate) nx: usize,
    /// Nodes per column.
    pub(crate) ny: usize,
    /// Node spacing in full-resolution pixels.
    pub(crate) spacing: f32,
    /// Horizontal components, row-major by node.
    pub(crate) vx: Vec<f32>,
    /// Vertical components.
    pub(crate) vy: Vec<f32>,
}

/// The cell and fractional position of a coordinate on a node axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Tap {
    /// Index of the node at or before the position (the cell).
    pub(crate) cell: usize,
    /// Weight of the next node, in [0, 1].
    pub(crate) frac: f32,
}

impl Field {
    /// Nodes needed along an axis of `len` samples at `spacing`: enough that every sample
    /// has a node on either side.
    fn nodes(len: usize, spacing: f32) -> usize {
        ((len.saturating_sub(1)) as f32 / spacing).floor() as usize + 2
    }

    /// A zero field over a `width × height` frame at `spacing` pixels.
    pub(crate) fn reset(&mut self, width: usize, height: usize, spacing: f32) {
        self.spacing = spacing;
        self.nx = Self::nodes(width, spacing);
        self.ny = Self::nodes(height, spacing);
        let n = self.nx * self.ny;
        self.vx.clear();
        self.vx.resize(n, 0.0);
        self.vy.clear();
        self.vy.resize(n, 0.0);
    }

    /// Where full-resolution coordinate `p` falls on an axis of `n` nodes.
    #[inline]
    pub(crate) fn tap(&self, p: f32, n: usize) -> Tap {
        let t = (p / self.spacing).clamp(0.0, (n - 1) as f32);
        let cell = (t as usize).min(n.saturating_sub(2));
        Tap {
            cell,
            frac: (t - cell as f32).clamp(0.0, 1.0),
        }
    }

    /// The field at full-resolution position (x, y).
    #[inline]
    pub(crate) fn at(&self, x: f32, y: f32) -> (f32, f32) {
        let (tx, ty) = (self.tap(x, self.nx), self.tap(y, self.ny));
        self.at_taps(tx, ty)
    }

    /// The field at a position given by its taps on both axes.
    #[inline]
    pub(crate) fn at_taps(&self, tx: Tap, ty: Tap) -> (f32, f32) {
        let i = ty.cell * self.nx + tx.cell;
        let (ax, ay) = (tx.frac, ty.frac);
        let blend = |v: &[f32]| {
            let top = v[i] + ax * (v[i + 1] - v[i]);
            let bottom = v[i + self.nx] + ax * (v[i + self.nx + 1] - v[i + self.nx]);
            top + ay * (bottom - top)
        };
        (blend(&self.vx), blend(&self.vy))
    }

    /// The field along node row position `ty` (blended between its two node rows), one
    /// value per node column, for [`Field::along`] to finish per sample.
    pub(crate) fn blend_row(&self, ty: Tap, vx: &mut Vec<f32>, vy: &mut Vec<f32>) {
        let top = ty.cell * self.nx;
        let bottom = top + self.nx;
        for (dst, src) in [(vx, &self.vx), (vy, &self.vy)] {
            dst.clear();
            dst.extend(
                src[top..bottom]
                    .iter()
                    .zip(&src[bottom..bottom + self.nx])
                    .map(|(&a, &b)| a + ty.frac * (b - a)),
            );
        }
    }

    /// One component at column position `tx` of a row made by [`Field::blend_row`].
    #[inline]
    pub(crate) fn along(row: &[f32], tx: Tap) -> f32 {
        let a = row[tx.cell];
        a + tx.frac * (row[tx.cell + 1] - a)
    }

    /// Sets `self` to `coarse` refined to half its spacing over a `width × height` frame.
    pub(crate) fn refine_from(&mut self, coarse: &Field, width: usize, height: usize) {
        self.reset(width, height, coarse.spacing * 0.5);
        for j in 0..self.ny {
            for i in 0..self.nx {
                let (vx, vy) = coarse.at(i as f32 * self.spacing, j as f32 * self.spacing);
                self.vx[j * self.nx + i] = vx;
                self.vy[j * self.nx + i] = vy;
            }
        }
    }

    /// The largest displacement length over the four nodes of cell (i, j).
    pub(crate) fn cell_max_norm(&self, i: usize, j: usize) -> f32 {
        let k = j * self.nx + i;
        [k, k + 1, k + self.nx, k + self.nx + 1]
            .into_iter()
            .map(|n| self.vx[n].hypot(self.vy[n]))
            .fold(0.0, f32::max)
    }

    /// Cells per row and per column (one fewer than nodes).
    pub(crate) fn cells(&self) -> (usize, usize) {
        (self.nx - 1, self.ny - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refinement_keeps_a_bilinear_field_exactly() {
        let mut coarse = Field::default();
        coarse.reset(100, 60, 32.0);
        for (k, (vx, vy)) in coarse.vx.iter_mut().zip(&mut coarse.vy).enumerate() {
            *vx = (k * 7 % 5) as f32 - 2.0;
            *vy = (k * 3 % 4) as f32 * 0.5;
        }
        let mut fine = Field::default();
        fine.refine_from(&coarse, 100, 60);
        assert_eq!(fine.spacing, 16.0);
        for y in 0..60 {
            for x in 0..100 {
                let (a, b) = coarse.at(x as f32, y as f32);
                let (c, d) = fine.at(x as f32, y as f32);
                assert!((a - c).abs() < 1e-4 && (b - d).abs() < 1e-4, "({x},{y})");
            }
        }
    }

    #[test]
    fn the_field_covers_the_frame() {
        let mut f = Field::default();
        f.reset(33, 17, 16.0);
        assert_eq!((f.nx, f.ny), (4, 3));
        let t = f.tap(32.0, f.nx);
        assert_eq!((t.cell, t.frac), (2, 0.0));
    }
}
