//! Integration tests: the classical detectors against imageproc on random images.

use image::GrayImage;
use imageproc::filter::filter_clamped;
use imageproc::gradients::{
    horizontal_prewitt, horizontal_sobel, prewitt_gradients, sobel_gradients, vertical_prewitt,
    vertical_sobel,
};
use imageproc::kernel::{ROBERTS_HORIZONTAL_2X2, ROBERTS_VERTICAL_2X2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use wavegate::Plane;
use wavegate::edges::prewitt::{prewitt, prewitt_gradients as our_prewitt_gradients};
use wavegate::edges::roberts::{RobertsOptions, roberts, roberts_cross};
use wavegate::edges::sobel::{GradientOptions, sobel, sobel_gradients as our_sobel_gradients};
use wavegate::imageio::{from_gray_image, to_gray_image};

/// Random images of assorted sizes (odd, tiny, wide), some noise, some blocky so that edges
/// and ties occur.
fn random_images(seed: u64) -> Vec<Plane<u8>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sizes = [(1, 1), (2, 3), (5, 1), (17, 13), (64, 48), (101, 37)];
    let mut out = Vec::new();
    for &(w, h) in &sizes {
        out.push(Plane::from_fn(w, h, |_, _| rng.random::<u8>()));
        let cell = rng.random_range(2..6);
        let levels: Vec<u8> = (0..64).map(|_| rng.random()).collect();
        out.push(Plane::from_fn(w, h, |x, y| {
            levels[((x / cell) * 7 + (y / cell) * 3) % 64]
        }));
    }
    out
}

fn i16_plane(img: &image::ImageBuffer<image::Luma<i16>, Vec<i16>>) -> Plane<i16> {
    Plane::from_vec(
        img.width() as usize,
        img.height() as usize,
        img.as_raw().clone(),
    )
    .unwrap()
}

#[test]
fn sobel_equals_imageproc() {
    for img in random_images(1) {
        let gray: GrayImage = to_gray_image(&img);
        let ours = our_sobel_gradients(&img);
        assert_eq!(ours.gx, i16_plane(&horizontal_sobel(&gray)));
        assert_eq!(ours.gy, i16_plane(&vertical_sobel(&gray)));
        let magnitude = sobel_gradients(&gray);
        let map = sobel(&img, &GradientOptions::default());
        let truncated: Vec<u16> = map.strength.data().iter().map(|&v| v as u16).collect();
        assert_eq!(truncated.as_slice(), magnitude.as_raw().as_slice());
    }
}

#[test]
fn prewitt_equals_imageproc() {
    for img in random_images(2) {
        let gray = to_gray_image(&img);
        let ours = our_prewitt_gradients(&img);
        assert_eq!(ours.gx, i16_plane(&horizontal_prewitt(&gray)));
        assert_eq!(ours.gy, i16_plane(&vertical_prewitt(&gray)));
        let magnitude = prewitt_gradients(&gray);
        let map = prewitt(&img, &GradientOptions::default());
        let truncated: Vec<u16> = map.strength.data().iter().map(|&v| v as u16).collect();
        assert_eq!(truncated.as_slice(), magnitude.as_raw().as_slice());
    }
}

#[test]
fn roberts_equals_imageproc_kernels() {
    for img in random_images(3) {
        let gray = to_gray_image(&img);
        let ours = roberts_cross(&img);
        let d1: image::ImageBuffer<image::Luma<i16>, Vec<i16>> =
            filter_clamped(&gray, ROBERTS_HORIZONTAL_2X2);
        let d2: image::ImageBuffer<image::Luma<i16>, Vec<i16>> =
            filter_clamped(&gray, ROBERTS_VERTICAL_2X2);
        assert_eq!(ours.d1, i16_plane(&d1));
        assert_eq!(ours.d2, i16_plane(&d2));
        let map = roberts(&img, &RobertsOptions::default());
        for ((&s, &a), &b) in map.strength.data().iter().zip(d1.as_raw()).zip(d2.as_raw()) {
            assert_eq!(s, f32::from(a).hypot(f32::from(b)));
        }
    }
}

#[test]
fn round_trip_through_gray_image_keeps_pixels() {
    // Guards the helpers above: the comparison is only meaningful if conversion is lossless.
    for img in random_images(4) {
        assert_eq!(from_gray_image(&to_gray_image(&img)), img);
    }
}

/// imageproc 0.27's hysteresis loop, replayed verbatim (six neighbours, interior seeds), so
/// that the comparison isolates the stages before it.
fn imageproc_six_neighbour_hysteresis(thinned: &Plane<f32>, low: f32, high: f32) -> Plane<u8> {
    let (w, h) = thinned.dims();
    let mut out = Plane::new(w, h);
    if w < 2 || h < 2 {
        return out;
    }
    let mut stack = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            if thinned.get(x, y) >= high && out.get(x, y) == 0 {
                out.set(x, y, 255);
                stack.push((x, y));
                while let Some((nx, ny)) = stack.pop() {
                    let near = [
                        (nx + 1, ny),
                        (nx + 1, ny + 1),
                        (nx, ny + 1),
                        (nx - 1, ny - 1),
                        (nx - 1, ny),
                        (nx - 1, ny + 1),
                    ];
                    for (qx, qy) in near {
                        if thinned.get(qx, qy) >= low && out.get(qx, qy) == 0 {
                            out.set(qx, qy, 255);
                            stack.push((qx, qy));
                        }
                    }
                }
            }
        }
    }
    out
}

/// Smooth-ish random images (random blocks plus noise) so that Canny finds real contours.
fn canny_images(seed: u64) -> Vec<Plane<u8>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for &(w, h) in &[(3, 3), (9, 4), (40, 30), (97, 61), (128, 96)] {
        let cell = rng.random_range(4..12);
        let levels: Vec<u8> = (0..97).map(|_| rng.random()).collect();
        out.push(Plane::from_fn(w, h, |x, y| {
            let base = levels[((x / cell) * 13 + (y / cell) * 5) % 97];
            base.saturating_add(rng.random_range(0..24))
        }));
        out.push(Plane::from_fn(w, h, |_, _| rng.random::<u8>()));
    }
    out
}

#[test]
fn canny_equals_imageproc_up_to_the_documented_hysteresis_difference() {
    use wavegate::edges::canny::{CannyOptions, canny};
    use wavegate::edges::hysteresis::{ThresholdChoice, Thresholds};
    let mut extra_pixels = 0usize;
    for img in canny_images(5) {
        for (low, high) in [(20.0f32, 60.0f32), (50.0, 150.0), (100.0, 120.0)] {
            let options = CannyOptions {
                thresholds: ThresholdChoice::Fixed(Thresholds { low, high }),
                ..CannyOptions::default()
            };
            let ours = canny(&img, &options).unwrap();
            let theirs = from_gray_image(&imageproc::edges::canny(&to_gray_image(&img), low, high));
            // Same blur, Sobel and NMS: replaying imageproc's hysteresis gives its output.
            let replay = imageproc_six_neighbour_hysteresis(&ours.thinned, low, high);
            assert_eq!(replay, theirs, "{:?} {low}/{high}", img.dims());
            // Full 8-connectivity only adds pixels.
            for (&a, &b) in ours.edges.data().iter().zip(theirs.data()) {
                assert!(a >= b, "imageproc edge missing from ours");
                extra_pixels += usize::from(a > b);
            }
        }
    }
    // The difference is real on these images (otherwise the test would not show it).
    assert!(extra_pixels > 0);
}
