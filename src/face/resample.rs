//! Bilinear upscaling of an 8-bit grey plane (pixel centres aligned, edges clamped), in
//! 8-bit fixed point: the detector's enlargement of a frame so that small faces fill its
//! 40 px window, about ten times cheaper than `image`'s general separable resampler.

use crate::plane::Plane;

/// One output coordinate's two source samples and the weight of the second, in 1/256.
#[derive(Clone, Copy, Debug)]
struct Tap {
    lo: usize,
    hi: usize,
    weight: u32,
}

/// Taps for `dst` outputs over `src` inputs: the centre of output `i` sits at source
/// coordinate `(i + 0.5) * src / dst - 0.5`, clamped to the first and last input.
fn taps(src: usize, dst: usize) -> Vec<Tap> {
    let ratio = src as f64 / dst as f64;
    (0..dst)
        .map(|i| {
            let c = ((i as f64 + 0.5) * ratio - 0.5).clamp(0.0, (src - 1) as f64);
            let lo = c.floor() as usize;
            let hi = (lo + 1).min(src - 1);
            let weight = ((c - lo as f64) * 256.0).round() as u32;
            Tap { lo, hi, weight }
        })
        .collect()
}

/// Resizes `src` to `width` × `height` into `out` (resized to fit), by bilinear
/// interpolation. Meant for enlargement: shrinking by more than 2 aliases (use an area
/// filter then). An empty source or target leaves `out` empty.
pub(crate) fn bilinear_into(src: &Plane<u8>, width: usize, height: usize, out: &mut Vec<u8>) {
    out.clear();
    let (w, h) = src.dims();
    if w == 0 || h == 0 || width == 0 || height == 0 {
        return;
    }
    out.resize(width * height, 0);
    let xs = taps(w, width);
    let ys = taps(h, height);
    // One source-width row blended vertically, in 1/256 (values up to 255 * 256).
    let mut blended = vec![0u32; w];
    for (out_row, ty) in out.chunks_exact_mut(width).zip(&ys) {
        let (a, b) = (src.row(ty.lo), src.row(ty.hi));
        let (wa, wb) = (256 - ty.weight, ty.weight);
        for ((v, &pa), &pb) in blended.iter_mut().zip(a).zip(b) {
            *v = u32::from(pa) * wa + u32::from(pb) * wb;
        }
        for (o, tx) in out_row.iter_mut().zip(&xs) {
            let v = blended[tx.lo] * (256 - tx.weight) + blended[tx.hi] * tx.weight;
            // v <= 255 * 65536, so the rounded quotient fits a byte.
            *o = ((v + 32_768) >> 16) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The slow obvious version in f64.
    fn reference(src: &Plane<u8>, width: usize, height: usize) -> Vec<u8> {
        let (w, h) = src.dims();
        let at = |x: usize, y: usize| f64::from(src.get(x, y));
        let coord = |i: usize, n: usize, m: usize| {
            ((i as f64 + 0.5) * n as f64 / m as f64 - 0.5).clamp(0.0, (n - 1) as f64)
        };
        let mut out = Vec::with_capacity(width * height);
        for j in 0..height {
            let cy = coord(j, h, height);
            let (y0, fy) = (cy.floor() as usize, cy - cy.floor());
            let y1 = (y0 + 1).min(h - 1);
            for i in 0..width {
                let cx = coord(i, w, width);
                let (x0, fx) = (cx.floor() as usize, cx - cx.floor());
                let x1 = (x0 + 1).min(w - 1);
                let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
                let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
                out.push((top * (1.0 - fy) + bottom * fy).round() as u8);
            }
        }
        out
    }

    #[test]
    fn matches_the_obvious_version_within_one_level() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10);
        for &(w, h, ow, oh) in &[
            (1, 1, 3, 2),
            (2, 3, 5, 7),
            (17, 9, 29, 15),
            (64, 48, 107, 80),
        ] {
            let src = Plane::from_fn(w, h, |_, _| rng.random::<u8>());
            let mut out = Vec::new();
            bilinear_into(&src, ow, oh, &mut out);
            let want = reference(&src, ow, oh);
            assert_eq!(out.len(), want.len());
            for (k, (&a, &b)) in out.iter().zip(&want).enumerate() {
                assert!(a.abs_diff(b) <= 1, "{w}x{h}->{ow}x{oh} at {k}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn same_size_is_a_copy_and_flat_stays_flat() {
        let src = Plane::from_fn(7, 5, |x, y| (x * 30 + y) as u8);
        let mut out = Vec::new();
        bilinear_into(&src, 7, 5, &mut out);
        assert_eq!(out, src.data());
        let flat = Plane::filled(4, 4, 93u8);
        bilinear_into(&flat, 11, 9, &mut out);
        assert!(out.iter().all(|&v| v == 93));
        bilinear_into(&Plane::filled(0, 0, 0u8), 5, 5, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn agrees_with_image_triangle_upscaling() {
        // An independent implementation: `image`'s Triangle filter is bilinear when enlarging.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let src = Plane::from_fn(40, 30, |_, _| rng.random::<u8>());
        let mut out = Vec::new();
        bilinear_into(&src, 67, 50, &mut out);
        let theirs = image::imageops::resize(
            &crate::imageio::to_gray_image(&src),
            67,
            50,
            image::imageops::FilterType::Triangle,
        );
        let worst = out
            .iter()
            .zip(theirs.as_raw())
            .map(|(&a, &b)| a.abs_diff(b))
            .max()
            .unwrap_or(0);
        assert!(worst <= 2, "largest difference {worst}");
    }
}
