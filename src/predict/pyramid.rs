//! The approximation pyramid of a frame: the Haar lifting approximation band of each level
//! (`wavelet::lwt2_into`), scaled back to grey levels, with its spatial gradient.
//!
//! Level 0 is the frame itself; level l is `ceil(w / 2^l) × ceil(h / 2^l)`. The sample
//! `(i, j)` of level l is the mean of the 2^l × 2^l block it covers, so it sits at the
//! full-resolution position `((i + ½)·2^l − ½, (j + ½)·2^l − ½)` (see [`level_position`]).

use crate::Result;
use crate::plane::Plane;
use crate::wavelet::{Boundary, Level2d, Wavelet, lwt2_into};

/// Full-resolution coordinate of sample `i` of pyramid level `level`.
#[inline]
pub(crate) fn level_position(i: usize, level: usize) -> f32 {
    let s = (1usize << level) as f32;
    (i as f32 + 0.5) * s - 0.5
}

/// One frame's pyramid: the approximation bands (levels 1..=deepest) and their gradients.
#[derive(Clone, Debug)]
pub(crate) struct Pyramid {
    /// `approx[l - 1]` is level l, in grey levels.
    approx: Vec<Plane<f32>>,
    /// Central-difference gradients (x, y) of each level, one-sided at the borders.
    grad_x: Vec<Plane<f32>>,
    grad_y: Vec<Plane<f32>>,
    levels: Vec<Level2d>,
    full: Plane<f32>,
}

impl Default for Pyramid {
    fn default() -> Self {
        Pyramid {
            approx: Vec::new(),
            grad_x: Vec::new(),
            grad_y: Vec::new(),
            levels: Vec::new(),
            full: Plane::new(0, 0),
        }
    }
}

impl Pyramid {
    /// Rebuilds the pyramid of `frame` down to level `deepest` (≥ 1), reusing buffers.
    pub(crate) fn build(&mut self, frame: &Plane<u8>, deepest: usize) -> Result<()> {
        let (w, h) = frame.dims();
        self.full.reshape(w, h, 0.0);
        for (o, &v) in self.full.data_mut().iter_mut().zip(frame.data()) {
            *o = f32::from(v);
        }
        self.levels.resize_with(deepest, Level2d::new);
        self.approx.resize_with(deepest, || Plane::new(0, 0));
        self.grad_x.resize_with(deepest, || Plane::new(0, 0));
        self.grad_y.resize_with(deepest, || Plane::new(0, 0));
        for l in 0..deepest {
            let input = if l == 0 {
                &self.full
            } else {
                &self.approx[l - 1]
            };
            lwt2_into(
                input,
                Wavelet::Haar,
                Boundary::Periodization,
                &mut self.levels[l],
            )?;
            // The orthonormal Haar approximation is twice the block mean.
            let band = &self.levels[l].approx;
            let (bw, bh) = band.dims();
            let dst = &mut self.approx[l];
            dst.reshape(bw, bh, 0.0);
            for (o, &v) in dst.data_mut().iter_mut().zip(band.data()) {
                *o = 0.5 * v;
            }
            gradients(&self.approx[l], &mut self.grad_x[l], &mut self.grad_y[l]);
        }
        Ok(())
    }

    /// Level `level` (1-based) as (samples, gradient x, gradient y).
    pub(crate) fn level(&self, level: usize) -> (&Plane<f32>, &Plane<f32>, &Plane<f32>) {
        (
            &self.approx[level - 1],
            &self.grad_x[level - 1],
            &self.grad_y[level - 1],
        )
    }
}

/// Central differences, one-sided at the borders (zero for a one-sample axis).
pub(crate) fn gradients(src: &Plane<f32>, gx: &mut Plane<f32>, gy: &mut Plane<f32>) {
    let (w, h) = src.dims();
    gx.reshape(w, h, 0.0);
    gy.reshape(w, h, 0.0);
    for y in 0..h {
        let row = src.row(y);
        let out = gx.row_mut(y);
        if w >= 2 {
            out[0] = row[1] - row[0];
            out[w - 1] = row[w - 1] - row[w - 2];
            for x in 1..w - 1 {
                out[x] = 0.5 * (row[x + 1] - row[x - 1]);
            }
        }
        if h >= 2 {
            let (up, down, scale) = match y {
                0 => (0, 1, 1.0),
                _ if y == h - 1 => (h - 2, h - 1, 1.0),
                _ => (y - 1, y + 1, 0.5),
            };
            let (ru, rd) = (src.row(up), src.row(down));
            let out = gy.row_mut(y);
            for x in 0..w {
                out[x] = scale * (rd[x] - ru[x]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_are_block_means_with_their_gradients() {
        let frame = Plane::from_fn(8, 4, |x, y| (10 * x + y) as u8);
        let mut p = Pyramid::default();
        p.build(&frame, 2).unwrap();
        let (a1, gx1, gy1) = p.level(1);
        assert_eq!(a1.dims(), (4, 2));
        // Block (0,0): samples 0, 10, 1, 11 → mean 5.5.
        assert!((a1.get(0, 0) - 5.5).abs() < 1e-5);
        assert!((gx1.get(1, 0) - 20.0).abs() < 1e-4);
        assert!((gy1.get(0, 0) - 2.0).abs() < 1e-4);
        assert_eq!(p.level(2).0.dims(), (2, 1));
        assert!((level_position(0, 1) - 0.5).abs() < 1e-6);
    }
}
