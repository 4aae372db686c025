//! Concealment of lost lines: each run of missing pixels in a column is filled from the
//! temporal prediction or by linear interpolation between the received pixels above and
//! below it, whichever matches the received rows bounding the run better.
//!
//! The choice (boundary matching): over a window of columns around the run, on the two
//! received rows that bound it, `e_t` is the mean absolute error of the prediction against
//! what arrived, and `e_s` is half the mean absolute difference between the two rows (the
//! error linear interpolation makes in the middle of the gap when a horizontal edge crosses
//! it). The prediction is used when `e_t <= e_s`: on still or well-predicted content it
//! wins, across motion the received neighbours do. A run touching the top or bottom border
//! has one neighbour only and takes the prediction when there is one.

use crate::plane::Plane;
use crate::{Error, Result};

/// Where missing pixels come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Fill {
    /// Per run, the better of the prediction and the spatial interpolation (see the module).
    #[default]
    Best,
    /// Always the prediction (what a plain decoder does with `Repeat`).
    Temporal,
    /// Always interpolation between the received neighbours (the prediction only where a
    /// column has no received pixel).
    Spatial,
}

/// Settings of [`conceal_into`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConcealOptions {
    /// Where missing pixels come from.
    pub fill: Fill,
    /// Half-width in columns of the window on which the choice is judged.
    pub window: usize,
}

impl Default for ConcealOptions {
    /// [`Fill::Best`], window ±8 columns.
    fn default() -> Self {
        ConcealOptions {
            fill: Fill::Best,
            window: 8,
        }
    }
}

/// What [`conceal_into`] filled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ConcealReport {
    /// Rows that had at least one missing pixel.
    pub lines: usize,
    /// Pixels filled.
    pub pixels: usize,
    /// Column runs filled from the prediction.
    pub temporal_runs: usize,
    /// Column runs filled by spatial interpolation.
    pub spatial_runs: usize,
}

/// Fills the pixels of `frame` whose `mask` is 0 (1 = received), in place. `prediction` is
/// the temporal prediction of the whole frame (`None` when there is no past frame: then
/// only interpolation, and mid-grey where a column has nothing). Errors when the sizes differ.
pub fn conceal_into(
    frame: &mut Plane<u8>,
    mask: &Plane<u8>,
    prediction: Option<&Plane<u8>>,
    options: &ConcealOptions,
) -> Result<ConcealReport> {
    let dims = frame.dims();
    for (what, other) in [
        ("received-pixel mask", Some(mask)),
        ("prediction", prediction),
    ] {
        if let Some(other) = other
            && other.dims() != dims
        {
            return Err(Error::Shape {
                what,
                expected: format!("{}x{}", dims.0, dims.1),
                got: format!("{}x{}", other.width(), other.height()),
            });
        }
    }
    let (width, height) = dims;
    let mut report = ConcealReport {
        lines: (0..height).filter(|&y| mask.row(y).contains(&0)).count(),
        ..Default::default()
    };
    if report.lines == 0 {
        return Ok(report);
    }
    for x in 0..width {
        let mut y = 0;
        while y < height {
            if mask.get(x, y) != 0 {
                y += 1;
                continue;
            }
            let start = y;
            while y < height && mask.get(x, y) == 0 {
                y += 1;
            }
            let above = start.checked_sub(1);
            let below = (y < height).then_some(y);
            let temporal = match (options.fill, prediction) {
                (_, None) => false,
                (Fill::Temporal, Some(_)) => true,
                (Fill::Spatial, Some(_)) => above.is_none() && below.is_none(),
                (Fill::Best, Some(p)) => match (above, below) {
                    (Some(a), Some(b)) => {
                        let (e_t, e_s) = boundary_errors(frame, mask, p, x, a, b, options.window);
                        e_t <= e_s
                    }
                    _ => true,
                },
            };
            report.pixels += y - start;
            if temporal {
                report.temporal_runs += 1;
                // The branch is only taken with a prediction.
                if let Some(p) = prediction {
                    for yy in start..y {
                        frame.set(x, yy, p.get(x, yy));
                    }
                }
                continue;
            }
            report.spatial_runs += 1;
            match (above, below) {
                (Some(a), Some(b)) => {
                    let (va, vb) = (f32::from(frame.get(x, a)), f32::from(frame.get(x, b)));
                    let span = (b - a) as f32;
                    for yy in start..y {
                        let t = (yy - a) as f32 / span;
                        frame.set(x, yy, (va + (vb - va) * t).round() as u8);
                    }
                }
                (Some(edge), None) | (None, Some(edge)) => {
                    let v = frame.get(x, edge);
                    for yy in start..y {
                        frame.set(x, yy, v);
                    }
                }
                (None, None) => {
                    for yy in start..y {
                        frame.set(x, yy, 128);
                    }
                }
            }
        }
    }
    Ok(report)
}

/// `(e_t, e_s)` on rows `a` and `b` over columns `x ± window` where both rows arrived.
fn boundary_errors(
    frame: &Plane<u8>,
    mask: &Plane<u8>,
    prediction: &Plane<u8>,
    x: usize,
    a: usize,
    b: usize,
    window: usize,
) -> (f32, f32) {
    let lo = x.saturating_sub(window);
    let hi = (x + window + 1).min(frame.width());
    let (fa, fb) = (&frame.row(a)[lo..hi], &frame.row(b)[lo..hi]);
    let (ma, mb) = (&mask.row(a)[lo..hi], &mask.row(b)[lo..hi]);
    let (pa, pb) = (&prediction.row(a)[lo..hi], &prediction.row(b)[lo..hi]);
    let (mut e_t, mut e_s, mut n) = (0u32, 0u32, 0u32);
    for i in 0..fa.len() {
        if ma[i] != 0 && mb[i] != 0 {
            e_t += u32::from(fa[i].abs_diff(pa[i])) + u32::from(fb[i].abs_diff(pb[i]));
            e_s += u32::from(fa[i].abs_diff(fb[i]));
            n += 1;
        }
    }
    if n == 0 {
        return (0.0, f32::INFINITY);
    }
    // e_t averages two rows; e_s is half the mean row difference.
    (e_t as f32 / (2 * n) as f32, e_s as f32 / (2 * n) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> Plane<u8> {
        Plane::from_fn(20, 12, |x, y| (10 * y + x) as u8)
    }

    fn lose_rows(mask: &mut Plane<u8>, rows: std::ops::Range<usize>) {
        for y in rows {
            mask.row_mut(y).fill(0);
        }
    }

    #[test]
    fn a_vertical_ramp_is_rebuilt_exactly_by_interpolation() {
        let truth = ramp();
        let mut mask = Plane::filled(20, 12, 1u8);
        lose_rows(&mut mask, 4..7);
        let mut frame = truth.clone();
        lose_rows(&mut frame, 4..7); // garbage where lost
        let bad_prediction = Plane::filled(20, 12, 255u8);
        let report = conceal_into(
            &mut frame,
            &mask,
            Some(&bad_prediction),
            &Default::default(),
        )
        .unwrap();
        assert_eq!(frame, truth);
        assert_eq!(report.lines, 3);
        assert_eq!(report.pixels, 60);
        assert_eq!(report.spatial_runs, 20);
    }

    #[test]
    fn a_good_prediction_wins_over_interpolation_across_an_edge() {
        // A horizontal edge inside the gap: interpolation smears it, the prediction has it.
        let truth = Plane::from_fn(20, 12, |_, y| if y < 5 { 20u8 } else { 220 });
        let mut mask = Plane::filled(20, 12, 1u8);
        lose_rows(&mut mask, 3..7);
        let mut frame = truth.clone();
        lose_rows(&mut frame, 3..7);
        let report = conceal_into(&mut frame, &mask, Some(&truth), &Default::default()).unwrap();
        assert_eq!(frame, truth);
        assert_eq!(report.temporal_runs, 20);
        // Forced spatial fill smears the edge.
        let mut spatial = truth.clone();
        let options = ConcealOptions {
            fill: Fill::Spatial,
            ..Default::default()
        };
        conceal_into(&mut spatial, &mask, Some(&truth), &options).unwrap();
        assert_ne!(spatial, truth);
    }

    #[test]
    fn borders_lone_columns_and_no_history() {
        let truth = ramp();
        let mut mask = Plane::filled(20, 12, 1u8);
        lose_rows(&mut mask, 0..2); // top border: one neighbour only
        for y in 0..12 {
            mask.set(7, y, 0); // a column with nothing received
        }
        let mut frame = truth.clone();
        let prediction = Plane::filled(20, 12, 3u8);
        conceal_into(&mut frame, &mask, Some(&prediction), &Default::default()).unwrap();
        assert_eq!(frame.get(3, 0), 3, "border run takes the prediction");
        assert_eq!(frame.get(7, 9), 3, "empty column takes the prediction");
        assert_eq!(
            frame.get(3, 5),
            truth.get(3, 5),
            "received pixels untouched"
        );
        let mut alone = truth.clone();
        conceal_into(&mut alone, &mask, None, &Default::default()).unwrap();
        assert_eq!(alone.get(3, 0), truth.get(3, 2), "held from the row below");
        assert_eq!(alone.get(7, 4), 128, "nothing to go on: mid-grey");
    }

    #[test]
    fn nothing_missing_changes_nothing_and_sizes_must_agree() {
        let truth = ramp();
        let mask = Plane::filled(20, 12, 1u8);
        let mut frame = truth.clone();
        let report = conceal_into(&mut frame, &mask, None, &Default::default()).unwrap();
        assert_eq!((frame == truth, report.lines), (true, 0));
        let small = Plane::filled(4, 4, 1u8);
        assert!(conceal_into(&mut frame, &small, None, &Default::default()).is_err());
        assert!(conceal_into(&mut frame, &mask, Some(&small), &Default::default()).is_err());
    }
}
