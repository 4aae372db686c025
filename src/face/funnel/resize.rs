//! SeetaFace's bilinear resize (sample `x · src / dst`, no centre alignment, the last two
//! source columns and rows extrapolated from), evaluated exactly as the reference does in
//! `f64` but with the per-column and per-row weights computed once.
//!
//! The cascade was trained on windows made this way, and the detector's scores are checked
//! against `rustface`, so the same sampling is kept rather than a better filter.

/// One output coordinate's source index (`lo`, and `lo + 1`) and the weights of both.
#[derive(Clone, Copy, Debug)]
struct Tap {
    lo: usize,
    /// `1 - weight`, as the reference computes it.
    w_lo: f64,
    weight: f64,
}

fn taps(src: usize, dst: usize, out: &mut Vec<Tap>) {
    out.clear();
    let ratio = src as f64 / dst as f64;
    let last = src.saturating_sub(2);
    out.extend((0..dst).map(|i| {
        let s = ratio * i as f64;
        // The reference truncates, then clamps to the second-last sample (so the weight can
        // exceed 1 at the far edge: a slight extrapolation, kept for equality).
        let lo = (s as usize).min(last);
        let weight = s - lo as f64;
        Tap {
            lo,
            w_lo: 1.0 - weight,
            weight,
        }
    }));
}

/// Caller-kept tap tables and row buffers for [`resize_into`].
#[derive(Debug, Default)]
pub(crate) struct ResizeScratch {
    xs: Vec<Tap>,
    ys: Vec<Tap>,
    /// Two horizontally interpolated source rows and which rows they are.
    rows: [Vec<f64>; 2],
    row_ids: [usize; 2],
}

/// The horizontal half of the reference's expression for one source row.
fn horizontal(src_row: &[u8], xs: &[Tap], out: &mut [f64]) {
    for (o, t) in out.iter_mut().zip(xs) {
        *o = t.w_lo * f64::from(src_row[t.lo]) + t.weight * f64::from(src_row[t.lo + 1]);
    }
}

/// Resizes the `sw × sh` row-major `src` to `dw × dh` into `dst` (resized to fit). A same
/// size is a copy; sources under 2 × 2 (which the reference cannot sample) give zeros.
///
/// The reference computes `(1 - wy)((1 - wx) d1 + wx d2) + wy((1 - wx) d3 + wx d4)` per
/// pixel; the same operations in the same order are done here row by row (each source
/// row interpolated once across, then rows blended), so the bytes are identical.
pub(crate) fn resize_into(
    src: &[u8],
    sw: usize,
    sh: usize,
    dw: usize,
    dh: usize,
    dst: &mut Vec<u8>,
    scratch: &mut ResizeScratch,
) {
    dst.clear();
    if sw == dw && sh == dh {
        dst.extend_from_slice(&src[..sw * sh]);
        return;
    }
    dst.resize(dw * dh, 0);
    if sw < 2 || sh < 2 || dw == 0 || dh == 0 {
        return;
    }
    taps(sw, dw, &mut scratch.xs);
    taps(sh, dh, &mut scratch.ys);
    let ResizeScratch {
        xs,
        ys,
        rows,
        row_ids,
    } = scratch;
    for r in rows.iter_mut() {
        r.clear();
        r.resize(dw, 0.0);
    }
    *row_ids = [usize::MAX; 2];
    for (out, ty) in dst.chunks_exact_mut(dw).zip(ys.iter()) {
        // Interpolated rows lo and lo + 1 in slots lo % 2 and (lo + 1) % 2.
        for id in [ty.lo, ty.lo + 1] {
            let slot = id % 2;
            if row_ids[slot] != id {
                horizontal(&src[id * sw..(id + 1) * sw], xs, &mut rows[slot]);
                row_ids[slot] = id;
            }
        }
        blend(
            &rows[ty.lo % 2],
            &rows[(ty.lo + 1) % 2],
            ty.w_lo,
            ty.weight,
            out,
        );
    }
}

/// `out = (wa · top + wb · bottom) as u8`, the reference's truncating, saturating
/// conversion (written as a clamp and a truncation, which vectorises).
fn blend(top: &[f64], bottom: &[f64], wa: f64, wb: f64, out: &mut [u8]) {
    for ((o, &a), &b) in out.iter_mut().zip(top).zip(bottom) {
        *o = (wa * a + wb * b).clamp(0.0, 255.0) as i32 as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The reference's loop, written out per pixel.
    fn reference(src: &[u8], sw: usize, sh: usize, dw: usize, dh: usize) -> Vec<u8> {
        let (sx, sy) = (sw as f64 / dw as f64, sh as f64 / dh as f64);
        let mut out = Vec::new();
        for y in 0..dh {
            for x in 0..dw {
                let (fx, fy) = (sx * x as f64, sy * y as f64);
                let nx = (fx as usize).min(sw - 2);
                let ny = (fy as usize).min(sh - 2);
                let (wx, wy) = (fx - nx as f64, fy - ny as f64);
                let p = |x: usize, y: usize| f64::from(src[y * sw + x]);
                let v = (1.0 - wy) * ((1.0 - wx) * p(nx, ny) + wx * p(nx + 1, ny))
                    + wy * ((1.0 - wx) * p(nx, ny + 1) + wx * p(nx + 1, ny + 1));
                out.push(v as u8);
            }
        }
        out
    }

    #[test]
    fn equals_the_per_pixel_reference() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(40);
        let mut scratch = ResizeScratch::default();
        let mut out = Vec::new();
        for &(sw, sh, dw, dh) in &[
            (2, 2, 5, 3),
            (17, 9, 40, 40),
            (100, 80, 75, 60),
            (24, 31, 40, 40),
            (64, 48, 17, 13),
        ] {
            let src: Vec<u8> = (0..sw * sh).map(|_| rng.random()).collect();
            resize_into(&src, sw, sh, dw, dh, &mut out, &mut scratch);
            assert_eq!(out, reference(&src, sw, sh, dw, dh), "{sw}x{sh}->{dw}x{dh}");
        }
        resize_into(&[7, 8, 9], 3, 1, 3, 1, &mut out, &mut scratch);
        assert_eq!(out, [7, 8, 9]);
        resize_into(&[7, 8, 9], 3, 1, 5, 2, &mut out, &mut scratch);
        assert_eq!(out, [0; 10]);
    }
}
