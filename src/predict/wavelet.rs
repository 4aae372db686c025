//! The wavelet-domain predictor: motion fitted coarse to fine on the Haar lifting
//! approximation bands of frames t−1 and t−2, extrapolated at constant velocity and applied by
//! bilinear warping of frame t−1 at full resolution.
//!
//! # Steps
//! 1. The approximation pyramids of t−1 and t−2 ([`super::pyramid`]; the older one is kept
//!    from the previous call when the history has moved on by one frame).
//! 2. The motion field as a linear B-spline expansion ([`super::field`]), started at zero on
//!    the coarsest level with nodes `node_spacing` samples apart, fitted there by IRLS with a
//!    robust loss ([`super::estimate`], [`RobustLoss`]), refined to half the node spacing on
//!    the next finer level and fitted again (the finer fit adds the detail coefficients), down
//!    to `finest_level`.
//! 3. Scene cut: when the compensated residual stays above `scene_cut` grey levels on
//!    average, the history does not predict the frame; the output is frame t−1 (repeat).
//! 4. Static regions: a field cell whose motion is below `min_motion` pixels, or where the
//!    field explains t−1 from t−2 no better than zero motion does (by less than
//!    `static_margin`), is copied from t−1 unchanged (on still content repeating wins).
//! 5. The warp: `f[t](p) = f[t−1](p − v(p))`, bilinear; a source outside the frame (the
//!    holes that motion uncovers at the border) takes the nearest border sample.
//!
//! # Sign convention
//! `v(p)` is the velocity of the content at `p` in frame t−1, in pixels per frame, x to the
//! right and y down: the content that is at `p` in t−1 was at `p − v(p)` in t−2, so
//! `f[t−1](p) ≈ f[t−2](p − v(p))`, and at constant velocity it will be at `p + v(p)` in t,
//! which the backward warp writes as `f[t](p) ≈ f[t−1](p − v(p))` (the field is smooth, so
//! `v` at `p` in t is taken as `v(p)` in t−1). This is the opposite sign of the block
//! matcher's vectors ([`super::MotionVector`] points into t−2: `mv = −v`).

use super::estimate::{Bands, CellErrors, FitSettings, FitWorkspace};
use super::field::{Field, Tap};
use super::pyramid::Pyramid;
use super::robust::RobustLoss;
use super::{Predictor, check_history};
use crate::Result;
use crate::error::Error;
use crate::plane::Plane;

/// Settings of [`WaveletPredictor`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct WaveletOptions {
    /// The coarsest pyramid level the fit starts on (default 4: 22 × 18 for CIF); lowered
    /// automatically so that the level is at least 8 samples on each side.
    pub coarsest_level: usize,
    /// The finest level fitted (default 1: half resolution); at most `coarsest_level`.
    pub finest_level: usize,
    /// Node spacing of the field in samples of each level (default 8), so the field's
    /// resolution doubles with each finer level.
    pub node_spacing: usize,
    /// IRLS iterations on every level but the finest (default 2).
    pub iterations: usize,
    /// IRLS iterations on the finest level, the costly one (default 1; 2 gains about
    /// 0.2 dB on Foreman for a third more time).
    pub finest_iterations: usize,
    /// The robust loss (default Lorentzian).
    pub loss: RobustLoss,
    /// Smallest robust scale σ in grey levels (default 12): the scale is 1.25 × the mean
    /// absolute residual but never below this, so only residuals well beyond the frame's
    /// noise and aliasing are down-weighted (a small floor lost 0.2 dB on Foreman).
    pub sigma_min: f32,
    /// Weight of the smoothness between neighbour nodes, relative to the mean data term per
    /// node (default 0.01).
    pub smoothness: f32,
    /// A cell is static when its motion is below this many pixels per frame (default 0.25).
    pub min_motion: f32,
    /// A cell is static when the field lowers its residual by less than this fraction
    /// (default 0.02).
    pub static_margin: f32,
    /// Mean compensated absolute residual, in grey levels, above which the frame is taken
    /// as a scene cut (default 30).
    pub scene_cut: f32,
}

impl Default for WaveletOptions {
    fn default() -> Self {
        WaveletOptions {
            coarsest_level: 4,
            finest_level: 1,
            node_spacing: 8,
            iterations: 2,
            finest_iterations: 1,
            loss: RobustLoss::Lorentzian,
            sigma_min: 12.0,
            smoothness: 0.01,
            min_motion: 0.25,
            static_margin: 0.02,
            scene_cut: 30.0,
        }
    }
}

/// What the last prediction found (for reports and tests).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct WaveletReport {
    /// The frame was taken as a scene cut and repeated.
    pub scene_cut: bool,
    /// Fraction of the field's cells copied from t−1 as static.
    pub static_fraction: f32,
    /// Mean |t−1 − t−2| on the finest fitted level, grey levels.
    pub residual_zero_motion: f32,
    /// Mean |t−1 − warped t−2| on the finest fitted level, grey levels.
    pub residual_compensated: f32,
    /// The field at the frame's centre, pixels per frame (see the sign convention).
    pub centre_velocity: [f32; 2],
}

/// The wavelet-domain motion predictor with its kept workspace.
#[derive(Clone, Debug, Default)]
pub struct WaveletPredictor {
    options: WaveletOptions,
    newer: Pyramid,
    older: Pyramid,
    /// The frame `newer` was built from, to reuse it as `older` on the next call.
    cached: Option<Plane<u8>>,
    cached_depth: usize,
    coarse: Field,
    fine: Field,
    fit: FitWorkspace,
    errors: CellErrors,
    static_cells: Vec<bool>,
    taps_x: Vec<Tap>,
    report: WaveletReport,
}

impl WaveletPredictor {
    /// A predictor with `options`; errors on settings outside their ranges.
    pub fn new(options: WaveletOptions) -> Result<Self> {
        let bad = |name, value: String, expected| {
            Err(Error::Parameter {
                name,
                value,
                expected,
            })
        };
        if !(1..=8).contains(&options.coarsest_level) {
            return bad(
                "coarsest level",
                options.coarsest_level.to_string(),
                "1 to 8",
            );
        }
        if options.finest_level == 0 || options.finest_level > options.coarsest_level {
            return bad(
                "finest level",
                options.finest_level.to_string(),
                "1 to the coarsest level",
            );
        }
        if !(2..=64).contains(&options.node_spacing) {
            return bad(
                "node spacing",
                options.node_spacing.to_string(),
                "2 to 64 samples",
            );
        }
        for (name, n) in [
            ("iterations", options.iterations),
            ("finest iterations", options.finest_iterations),
        ] {
            if !(1..=50).contains(&n) {
                return bad(name, n.to_string(), "1 to 50");
            }
        }
        for (name, v) in [
            ("smoothness", options.smoothness),
            ("minimum robust scale", options.sigma_min),
            ("minimum motion", options.min_motion),
            ("static margin", options.static_margin),
            ("scene cut", options.scene_cut),
        ] {
            if !v.is_finite() || v < 0.0 {
                return bad(name, v.to_string(), "a finite number at least 0");
            }
        }
        Ok(WaveletPredictor {
            options,
            ..Self::default()
        })
    }

    /// The settings.
    pub fn options(&self) -> &WaveletOptions {
        &self.options
    }

    /// What the last prediction found.
    pub fn report(&self) -> &WaveletReport {
        &self.report
    }

    /// The velocity field of the last prediction at full-resolution position (x, y), pixels
    /// per frame (zero before the first two-frame prediction).
    pub fn velocity_at(&self, x: f32, y: f32) -> [f32; 2] {
        if self.fine.vx.is_empty() {
            return [0.0; 2];
        }
        let (vx, vy) = self.fine.at(x, y);
        [vx, vy]
    }

    /// Builds or reuses the two pyramids.
    fn pyramids(&mut self, newest: &Plane<u8>, older: &Plane<u8>, depth: usize) -> Result<()> {
        let reuse = self.cached_depth == depth && self.cached.as_ref().is_some_and(|c| c == older);
        if reuse {
            std::mem::swap(&mut self.newer, &mut self.older);
        } else {
            self.older.build(older, depth)?;
        }
        self.newer.build(newest, depth)?;
        match &mut self.cached {
            Some(c) if c.dims() == newest.dims() => c.data_mut().copy_from_slice(newest.data()),
            slot => *slot = Some(newest.clone()),
        }
        self.cached_depth = depth;
        Ok(())
    }

    /// Fits the field coarse to fine; leaves it in `self.fine` and the finest level's
    /// per-cell errors in `self.errors`.
    fn fit_field(&mut self, width: usize, height: usize, coarsest: usize, finest: usize) {
        let o = &self.options;
        let settings = FitSettings {
            iterations: o.iterations,
            sweeps: 6,
            loss: o.loss,
            sigma_min: o.sigma_min,
            smoothness: o.smoothness,
            damping: 0.05,
        };
        let spacing = (o.node_spacing << coarsest) as f32;
        self.fine.reset(width, height, spacing);
        for level in (finest..=coarsest).rev() {
            if level < coarsest {
                std::mem::swap(&mut self.coarse, &mut self.fine);
                self.fine.refine_from(&self.coarse, width, height);
            }
            let (a, _, _) = self.newer.level(level);
            let (b, gx, gy) = self.older.level(level);
            let bands = Bands { b, gx, gy };
            let settings = FitSettings {
                iterations: if level == finest {
                    o.finest_iterations
                } else {
                    o.iterations
                },
                ..settings
            };
            self.fit.fit(a, bands, level, &mut self.fine, &settings);
        }
        let (a, _, _) = self.newer.level(finest);
        let (b, gx, gy) = self.older.level(finest);
        self.fit
            .cell_errors(a, Bands { b, gx, gy }, &self.fine, &mut self.errors);
    }
}

/// The deepest level at which both sides still have at least 8 samples (0 if none).
fn usable_depth(width: usize, height: usize, wanted: usize) -> usize {
    (1..=wanted)
        .take_while(|&l| width.div_ceil(1 << l) >= 8 && height.div_ceil(1 << l) >= 8)
        .last()
        .unwrap_or(0)
}

impl Predictor for WaveletPredictor {
    fn name(&self) -> &'static str {
        "wavelet"
    }

    fn history_len(&self) -> usize {
        2
    }

    fn predict_into(&mut self, history: &[&Plane<u8>], out: &mut Plane<u8>) -> Result<()> {
        let (w, h) = check_history(history)?;
        out.reshape(w, h, 0);
        let newest = history[0];
        self.report = WaveletReport::default();
        let coarsest = usable_depth(w, h, self.options.coarsest_level);
        let finest = self.options.finest_level.min(coarsest);
        let Some(older) = history.get(1).filter(|_| coarsest >= 1) else {
            out.data_mut().copy_from_slice(newest.data());
            self.fine = Field::default();
            return Ok(());
        };
        self.pyramids(newest, older, coarsest)?;
        self.fit_field(w, h, coarsest, finest);

        let e = &self.errors;
        let samples: u32 = e.count.iter().sum();
        let n = samples.max(1) as f32;
        self.report.residual_zero_motion = e.zero_motion.iter().sum::<f32>() / n;
        self.report.residual_compensated = e.compensated.iter().sum::<f32>() / n;
        let centre = self.fine.at(w as f32 / 2.0, h as f32 / 2.0);
        self.report.centre_velocity = [centre.0, centre.1];
        if self.report.residual_compensated > self.options.scene_cut {
            self.report.scene_cut = true;
            out.data_mut().copy_from_slice(newest.data());
            return Ok(());
        }
        let (cx, cy) = self.fine.cells();
        self.static_cells.clear();
        for j in 0..cy {
            for i in 0..cx {
                let c = j * cx + i;
                let small = self.fine.cell_max_norm(i, j) < self.options.min_motion;
                let no_gain =
                    e.compensated[c] >= (1.0 - self.options.static_margin) * e.zero_motion[c];
                self.static_cells.push(small || no_gain);
            }
        }
        let statics = self.static_cells.iter().filter(|&&s| s).count();
        self.report.static_fraction = statics as f32 / self.static_cells.len().max(1) as f32;
        warp(
            newest,
            &self.fine,
            &self.static_cells,
            &mut self.taps_x,
            out,
        );
        Ok(())
    }
}

/// `out(p) = src(p − v(p))` bilinear, clamped to the frame; cells marked static copy `src`.
fn warp(
    src: &Plane<u8>,
    field: &Field,
    static_cells: &[bool],
    taps_x: &mut Vec<Tap>,
    out: &mut Plane<u8>,
) {
    let (w, h) = src.dims();
    let (cx, _) = field.cells();
    let (maxx, maxy) = ((w - 1) as f32, (h - 1) as f32);
    let data = src.data();
    taps_x.clear();
    taps_x.extend((0..w).map(|x| field.tap(x as f32, field.nx)));
    let (mut row_vx, mut row_vy) = (Vec::new(), Vec::new());
    for y in 0..h {
        let ty = field.tap(y as f32, field.ny);
        field.blend_row(ty, &mut row_vx, &mut row_vy);
        let row = out.row_mut(y);
        for ((x, o), &tx) in row.iter_mut().enumerate().zip(taps_x.iter()) {
            if static_cells[ty.cell * cx + tx.cell] {
                *o = data[y * w + x];
                continue;
            }
            let (vx, vy) = (Field::along(&row_vx, tx), Field::along(&row_vy, tx));
            let sx = (x as f32 - vx).clamp(0.0, maxx);
            let sy = (y as f32 - vy).clamp(0.0, maxy);
            let (x0, y0) = (sx as usize, sy as usize);
            let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
            let (ax, ay) = (sx - x0 as f32, sy - y0 as f32);
            let p = |xx: usize, yy: usize| f32::from(data[yy * w + xx]);
            let top = p(x0, y0) + ax * (p(x1, y0) - p(x0, y0));
            let bottom = p(x0, y1) + ax * (p(x1, y1) - p(x0, y1));
            // Samples are in 0..=255, so the blend is too: +0.5 and truncation round it.
            *o = (top + ay * (bottom - top) + 0.5) as u8;
        }
    }
}
