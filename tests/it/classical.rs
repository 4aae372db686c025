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

/// One real BSDS500 image as grey; missing data is a failure.
#[track_caller]
fn bsds_image() -> Plane<u8> {
    let path = crate::shared::shared_data("bsds500/images/test/2018.jpg");
    wavegate::imageio::read_grey(&path, &Default::default())
        .unwrap_or_else(|e| panic!("cannot read the shared image: {e}"))
}

#[test]
fn dispatcher_outputs_have_the_promised_ranges() {
    use wavegate::edges::{Method, binary, detect, soft_boundaries};
    let mut images = canny_images(9);
    images.push(bsds_image());
    for img in &images {
        for method in Method::ALL {
            let map = detect(method, img).unwrap();
            assert_eq!(map.strength.dims(), img.dims(), "{method:?}");
            assert!(map.strength.data().iter().all(|&v| v >= 0.0));
            let bin = binary(method, img).unwrap();
            assert_eq!(bin.dims(), img.dims());
            assert!(bin.data().iter().all(|&v| v == 0 || v == 255));
            let soft = soft_boundaries(method, img).unwrap();
            assert_eq!(soft.dims(), img.dims());
            assert!(soft.data().iter().all(|&v| (0.0..=1.0).contains(&v)));
        }
    }
}

#[test]
fn real_image_gives_plausible_edge_densities() {
    use wavegate::edges::{Method, binary, soft_boundaries};
    let img = bsds_image();
    let n = img.data().len() as f32;
    for method in Method::ALL {
        let bin = binary(method, &img).unwrap();
        let density = bin.data().iter().filter(|&&v| v == 255).count() as f32 / n;
        // A natural scene: some edges, far from everything.
        assert!((0.005..0.35).contains(&density), "{method:?}: {density}");
        let soft = soft_boundaries(method, &img).unwrap();
        let saturated = soft.data().iter().filter(|&&v| v == 1.0).count() as f32;
        let nonzero = soft.data().iter().filter(|&&v| v > 0.0).count() as f32;
        // About 1 % of the ridge pixels saturate (the 0.99 quantile maps to 1).
        assert!(
            saturated / nonzero < 0.03,
            "{method:?}: {saturated}/{nonzero}"
        );
    }
}

/// CPU time this thread has run, in ns (`CLOCK_THREAD_CPUTIME_ID`), so that timings on a
/// shared, loaded machine do not count the time other processes took.
fn thread_cpu_ns() -> Option<u64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then(|| ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
}

/// Minimum wall time and median thread CPU time of `repeat` runs of `f`, in ms (the CPU
/// median falls back to the wall median where schedstat is missing).
fn median_ms(repeat: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut wall = Vec::with_capacity(repeat);
    let mut cpu = Vec::with_capacity(repeat);
    for _ in 0..repeat {
        let c0 = thread_cpu_ns();
        let t = std::time::Instant::now();
        f();
        wall.push(t.elapsed().as_secs_f64() * 1e3);
        if let (Some(a), Some(b)) = (c0, thread_cpu_ns()) {
            cpu.push((b - a) as f64 / 1e6);
        }
    }
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    let cpu_median = if cpu.len() == repeat {
        cpu[repeat / 2]
    } else {
        wall[repeat / 2]
    };
    (wall[0], cpu_median)
}

/// Speed at 640×480, one thread. Run with
/// `cargo test --release --test it classical::timing -- --ignored --nocapture`.
#[test]
#[ignore = "timing; run in release by hand"]
fn timing_640x480() {
    use std::hint::black_box;
    use wavegate::edges::canny::{Canny, CannyOptions, CannyScratch};
    use wavegate::edges::log::{LogDetector, LogOptions, LogScratch};
    use wavegate::edges::sobel::{GradientScratch, sobel_gradients_into, sobel_into};
    use wavegate::edges::{EdgeMap, IntGradients, nms, prewitt, roberts};
    // Tile the real image to 640×480 so that the edge content is natural.
    let b = bsds_image();
    let img = Plane::from_fn(640, 480, |x, y| b.get(x % b.width(), y % b.height()));
    let repeat = 200;
    let mut scratch = GradientScratch::default();
    let mut grads = IntGradients::new(0, 0);
    let mut map = EdgeMap::new(0, 0);
    let mut thin = Plane::new(0, 0);
    let mut bin = Plane::new(0, 0);
    let options = GradientOptions::default();
    let report = |name: &str, (min, median): (f64, f64)| {
        println!("{name:<28} wall min {min:8.3} ms   cpu median {median:8.3} ms")
    };
    report(
        "sobel dx+dy (i16)",
        median_ms(repeat, || {
            sobel_gradients_into(black_box(&img), &mut scratch, &mut grads)
        }),
    );
    report(
        "sobel EdgeMap (f32 + L2)",
        median_ms(repeat, || {
            sobel_into(black_box(&img), &options, &mut scratch, &mut map)
        }),
    );
    report(
        "prewitt EdgeMap",
        median_ms(repeat, || {
            prewitt::prewitt_into(black_box(&img), &options, &mut scratch, &mut map)
        }),
    );
    let ro = RobertsOptions::default();
    report(
        "roberts EdgeMap",
        median_ms(repeat, || {
            roberts::roberts_into(black_box(&img), &ro, &mut map)
        }),
    );
    sobel_into(&img, &options, &mut scratch, &mut map);
    report(
        "nms",
        median_ms(repeat, || {
            nms::non_max_suppression_into(black_box(&map), &mut thin)
        }),
    );
    let t = wavegate::edges::hysteresis::auto_thresholds(&thin);
    report(
        "auto thresholds",
        median_ms(repeat, || {
            black_box(wavegate::edges::hysteresis::auto_thresholds(black_box(
                &thin,
            )));
        }),
    );
    let mut hs = wavegate::edges::hysteresis::HysteresisScratch::default();
    report(
        "hysteresis",
        median_ms(repeat, || {
            wavegate::edges::hysteresis::hysteresis_with(black_box(&thin), t, &mut hs, &mut bin)
        }),
    );
    let canny = Canny::new(&CannyOptions::default()).unwrap();
    let mut cs = CannyScratch::default();
    report(
        "canny (auto thresholds)",
        median_ms(repeat, || {
            canny.detect_into(black_box(&img), &mut cs, &mut bin);
        }),
    );
    let fixed = CannyOptions {
        thresholds: wavegate::edges::hysteresis::ThresholdChoice::Fixed(
            wavegate::edges::hysteresis::Thresholds {
                low: 50.0,
                high: 150.0,
            },
        ),
        ..CannyOptions::default()
    };
    let canny_fixed = Canny::new(&fixed).unwrap();
    report(
        "canny 50/150",
        median_ms(repeat, || {
            canny_fixed.detect_into(black_box(&img), &mut cs, &mut bin);
        }),
    );
    report(
        "canny edge map only",
        median_ms(repeat, || {
            canny.edge_map_into(black_box(&img), &mut cs, &mut map);
        }),
    );
    {
        use wavegate::edges::gaussian::{
            BlurScratch, CodePath, GaussianKernel, Reach, blur_u8_with,
        };
        let k = GaussianKernel::new(1.4, Reach::TwoSigma).unwrap();
        let mut bs = BlurScratch::default();
        let mut blurred = Plane::new(0, 0);
        for (name, path) in [
            ("blur u8 σ1.4 auto", CodePath::Auto),
            ("blur u8 σ1.4 portable", CodePath::Portable),
        ] {
            report(
                name,
                median_ms(repeat, || {
                    blur_u8_with(black_box(&img), &k, path, &mut bs, &mut blurred)
                }),
            );
        }
    }
    let log = LogDetector::new(&LogOptions::default()).unwrap();
    let mut ls = LogScratch::default();
    report(
        "log zero-cross binary",
        median_ms(repeat, || {
            log.detect_into(black_box(&img), &mut ls, &mut bin);
        }),
    );
    let gray = to_gray_image(&img);
    report(
        "imageproc sobel_gradients",
        median_ms(10, || {
            black_box(sobel_gradients(black_box(&gray)));
        }),
    );
    report(
        "imageproc canny 50/150",
        median_ms(10, || {
            black_box(imageproc::edges::canny(black_box(&gray), 50.0, 150.0));
        }),
    );
}
