//! The DET picture: FNMR against FMR on normal-deviate (probit) axes, one polyline per
//! curve, drawn with imageproc and written as PNG.

use std::path::Path;

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_line_segment_mut};
use imageproc::rect::Rect;

use super::OperatingPoint;
use crate::error::{Error, Result};
use crate::font::{draw_text, text_width};

/// Lowest rate on the axes (0.01%); smaller rates, zero included, are drawn on the edge.
pub const DET_MIN_RATE: f64 = 1e-4;
/// Highest rate on the axes (50%).
pub const DET_MAX_RATE: f64 = 0.5;

const WIDTH: u32 = 720;
const HEIGHT: u32 = 640;
const LEFT: f32 = 80.0;
const RIGHT: f32 = 20.0;
const TOP: f32 = 30.0;
const BOTTOM: f32 = 70.0;
const TICKS: [f64; 12] = [
    1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 0.1, 0.2, 0.4,
];
const PALETTE: [Rgb<u8>; 6] = [
    Rgb([31, 119, 180]),
    Rgb([214, 39, 40]),
    Rgb([44, 160, 44]),
    Rgb([148, 103, 189]),
    Rgb([255, 127, 14]),
    Rgb([23, 190, 207]),
];

/// The inverse of the standard normal CDF (Acklam's rational approximation, relative
/// error under 1.2e-9), for `p` in (0, 1).
pub fn probit(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    const LOW: f64 = 0.02425;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p <= 1.0 - LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    }
}

fn label(rate: f64) -> String {
    let pct = rate * 100.0;
    if pct >= 1.0 {
        format!("{pct:.0}")
    } else if pct >= 0.1 {
        format!("{pct:.1}")
    } else {
        format!("{pct:.2}")
    }
}

/// Plot coordinates of a rate along one axis, 0 at the low end and 1 at the high end.
fn axis_fraction(rate: f64) -> f32 {
    let lo = probit(DET_MIN_RATE);
    let hi = probit(DET_MAX_RATE);
    let r = rate.clamp(DET_MIN_RATE, DET_MAX_RATE);
    ((probit(r) - lo) / (hi - lo)) as f32
}

/// Draws the DET curves (`(name, points)`, FMR across, FNMR up, both from 0.01% to 50% on
/// probit scales) with a legend, and writes the PNG to `path`.
pub fn write_det_png(path: impl AsRef<Path>, curves: &[(&str, &[OperatingPoint])]) -> Result<()> {
    let path = path.as_ref();
    let img = render_det(curves);
    img.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| match e {
            image::ImageError::IoError(io) => Error::io(path, io),
            other => Error::io(path, std::io::Error::other(other.to_string())),
        })
}

/// The DET picture as an image (what [`write_det_png`] writes).
pub fn render_det(curves: &[(&str, &[OperatingPoint])]) -> RgbImage {
    let mut img = RgbImage::from_pixel(WIDTH, HEIGHT, Rgb([255, 255, 255]));
    let (x0, x1) = (LEFT, WIDTH as f32 - RIGHT);
    let (y0, y1) = (HEIGHT as f32 - BOTTOM, TOP); // y0 = bottom edge
    let px = |fmr: f64| x0 + axis_fraction(fmr) * (x1 - x0);
    let py = |fnmr: f64| y0 + axis_fraction(fnmr) * (y1 - y0);
    let grid = Rgb([220, 220, 220]);
    let ink = Rgb([0, 0, 0]);
    for &t in &TICKS {
        let (x, y) = (px(t), py(t));
        draw_line_segment_mut(&mut img, (x, y0), (x, y1), grid);
        draw_line_segment_mut(&mut img, (x0, y), (x1, y), grid);
        let l = label(t);
        draw_text(
            &mut img,
            x as i64 - text_width(&l, 1) as i64 / 2,
            y0 as i64 + 6,
            &l,
            1,
            ink,
        );
        draw_text(
            &mut img,
            x0 as i64 - 6 - text_width(&l, 1) as i64,
            y as i64 - 3,
            &l,
            1,
            ink,
        );
    }
    // equal-error diagonal
    let mut r = DET_MIN_RATE;
    while r < DET_MAX_RATE {
        let next = (r * 1.25).min(DET_MAX_RATE);
        draw_line_segment_mut(
            &mut img,
            (px(r), py(r)),
            (px(next), py(next)),
            Rgb([170, 170, 170]),
        );
        r = next * 1.25;
    }
    // frame
    for (a, b) in [
        ((x0, y0), (x1, y0)),
        ((x1, y0), (x1, y1)),
        ((x1, y1), (x0, y1)),
        ((x0, y1), (x0, y0)),
    ] {
        draw_line_segment_mut(&mut img, a, b, ink);
    }
    let title_x = "FALSE MATCH RATE FMR (%)";
    draw_text(
        &mut img,
        ((x0 + x1) / 2.0) as i64 - text_width(title_x, 2) as i64 / 2,
        HEIGHT as i64 - 36,
        title_x,
        2,
        ink,
    );
    draw_text(&mut img, 8, 8, "FNMR (%)", 2, ink);
    for (k, (name, points)) in curves.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        for w in points.windows(2) {
            let a = (px(w[0].fmr), py(w[0].fnmr));
            let b = (px(w[1].fmr), py(w[1].fnmr));
            draw_line_segment_mut(&mut img, a, b, colour);
            draw_line_segment_mut(&mut img, (a.0, a.1 + 1.0), (b.0, b.1 + 1.0), colour);
        }
        let ly = TOP as i32 + 10 + 22 * k as i32;
        let lx = x1 as i32 - 250;
        draw_filled_rect_mut(&mut img, Rect::at(lx, ly).of_size(16, 12), colour);
        draw_text(&mut img, lx as i64 + 22, ly as i64 - 1, name, 2, ink);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probit_known_values() {
        for (p, z) in [
            (0.5, 0.0),
            (0.975, 1.959963984540054),
            (0.8413447460685429, 1.0),
            (1e-3, -3.090232306167813),
            (1e-4, -3.719016485455709),
            (0.01, -2.326347874040841),
        ] {
            assert!(
                (probit(p) - z).abs() < 1e-8,
                "probit({p}) = {} not {z}",
                probit(p)
            );
            assert!((probit(1.0 - p) + z).abs() < 1e-7);
        }
    }

    #[test]
    fn det_picture_has_the_curves_and_is_written() {
        let pts: Vec<OperatingPoint> = (0..50)
            .map(|i| {
                let f = i as f64 / 49.0;
                OperatingPoint {
                    threshold: f as f32,
                    fmr: 0.5 * (1.0 - f).powi(3),
                    fnmr: 0.5 * f.powi(3),
                }
            })
            .collect();
        let img = render_det(&[("subspace", &pts), ("lines", &pts[10..])]);
        assert_eq!(img.dimensions(), (WIDTH, HEIGHT));
        let count = |c: Rgb<u8>| img.pixels().filter(|&&p| p == c).count();
        assert!(count(PALETTE[0]) > 300);
        assert!(count(PALETTE[1]) > 200);
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("det.png");
        write_det_png(&out, &[("a", &pts)]).unwrap();
        let back = image::open(&out).unwrap();
        assert_eq!(back.width(), WIDTH);
        // a directory that does not exist is an i/o error, not a panic
        let bad = dir.path().join("missing").join("det.png");
        assert!(matches!(write_det_png(&bad, &[]), Err(Error::Io { .. })));
    }
}
