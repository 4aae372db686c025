//! criterion benchmarks of every edge detector and one-level 2-D wavelet transform at 640×480
//! (the same cases and names as `wavegate bench edges`), with imageproc's `sobel_gradients`
//! and `canny` timed beside them as peers (at 640×480 and 1920×1080; `benches/peers.py`
//! reads their estimates from `target/criterion/imageproc/`).
//!
//! Input: the bundled BSDS500 photograph `tests/data/images/253055.jpg`, grey, resized to
//! 640×480 with a bilinear (triangle) filter, exactly as `wavegate bench edges --size 640x480`
//! makes it. Buffers are allocated once and reused through the `_into` functions. Kept short
//! (20 samples, 1.5 s each) so that `cargo bench` finishes in about a minute. Beyond the
//! command's cases, `sobel-dxdy-i16` times the integer Sobel components alone (issue 2's
//! "Sobel dx+dy" goal).

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use wavegate::edges::canny::{Canny, CannyOptions, CannyScratch};
use wavegate::edges::log::{LogDetector, LogOptions, LogScratch};
use wavegate::edges::prewitt::prewitt_into;
use wavegate::edges::roberts::{RobertsOptions, roberts_into};
use wavegate::edges::sobel::{GradientOptions, GradientScratch, sobel_gradients_into, sobel_into};
use wavegate::edges::wavelet_edges::{
    WaveletBinaryWorkspace, WaveletEdgeOptions, WaveletEdgeWorkspace, wavelet_binary_into,
    wavelet_edges_into,
};
use wavegate::edges::{EdgeMap, IntGradients};
use wavegate::imageio::{Limits, from_gray_image, read_grey, to_gray_image};
use wavegate::plane::Plane;
use wavegate::wavelet::{Boundary, Level2d, Wavelet, dwt2_into, lwt2_into};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;

/// The bundled photo, grey, resized to 640×480 (bilinear).
fn input() -> Plane<u8> {
    input_sized(WIDTH, HEIGHT)
}

/// The bundled photo, grey, resized to `width × height` (bilinear).
fn input_sized(width: u32, height: u32) -> Plane<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/images/253055.jpg");
    // The bundled image is part of the repository; a bench cannot run without it.
    let photo = read_grey(&path, &Limits::default()).expect("bundled image decodes");
    let resized = image::imageops::resize(
        &to_gray_image(&photo),
        width,
        height,
        image::imageops::FilterType::Triangle,
    );
    from_gray_image(&resized)
}

fn detectors(c: &mut Criterion) {
    let grey = input();
    let mut group = c.benchmark_group("detectors_640x480");
    let gradient = GradientOptions::default();

    let (mut scratch, mut ints) = (GradientScratch::default(), IntGradients::new(0, 0));
    group.bench_function("sobel-dxdy-i16", |b| {
        b.iter(|| sobel_gradients_into(black_box(&grey), &mut scratch, &mut ints))
    });
    let (mut scratch, mut map) = (GradientScratch::default(), EdgeMap::new(0, 0));
    group.bench_function("sobel", |b| {
        b.iter(|| sobel_into(black_box(&grey), &gradient, &mut scratch, &mut map))
    });
    group.bench_function("prewitt", |b| {
        b.iter(|| prewitt_into(black_box(&grey), &gradient, &mut scratch, &mut map))
    });
    let roberts = RobertsOptions::default();
    group.bench_function("roberts", |b| {
        b.iter(|| roberts_into(black_box(&grey), &roberts, &mut map))
    });

    // Kernels built once, as a pipeline would.
    let canny = Canny::new(&CannyOptions::default()).expect("default Canny options are valid");
    let (mut scratch, mut edges) = (CannyScratch::default(), Plane::new(0, 0));
    group.bench_function("canny", |b| {
        b.iter(|| black_box(canny.detect_into(black_box(&grey), &mut scratch, &mut edges)))
    });
    let log = LogDetector::new(&LogOptions::default()).expect("default LoG options are valid");
    let mut scratch = LogScratch::default();
    group.bench_function("log", |b| {
        b.iter(|| black_box(log.detect_into(black_box(&grey), &mut scratch, &mut edges)))
    });

    let options = WaveletEdgeOptions::default();
    let (mut ws, mut map) = (WaveletEdgeWorkspace::new(), EdgeMap::new(0, 0));
    group.bench_function("wavelet", |b| {
        b.iter(|| wavelet_edges_into(black_box(&grey), &options, &mut ws, &mut map))
    });
    let mut ws = WaveletBinaryWorkspace::new();
    group.bench_function("wavelet-binary", |b| {
        b.iter(|| wavelet_binary_into(black_box(&grey), &options, None, &mut ws, &mut edges))
    });
    group.finish();
}

fn transforms(c: &mut Criterion) {
    let grey = input().to_f32();
    let mut group = c.benchmark_group("transforms_640x480");
    let mut level = Level2d::new();
    for (name, wavelet) in [
        ("lwt-lazy", Wavelet::Lazy),
        ("lwt-haar", Wavelet::Haar),
        ("lwt-db2", Wavelet::Db2),
        ("lwt-cdf53", Wavelet::Cdf53),
        ("lwt-cdf97", Wavelet::Cdf97),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                lwt2_into(
                    black_box(&grey),
                    wavelet,
                    Boundary::Periodization,
                    &mut level,
                )
            })
        });
    }
    for (name, wavelet) in [("dwt-haar", Wavelet::Haar), ("dwt-db2", Wavelet::Db2)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                dwt2_into(
                    black_box(&grey),
                    wavelet,
                    Boundary::Periodization,
                    &mut level,
                )
            })
        });
    }
    group.finish();
}

fn peers(c: &mut Criterion) {
    let mut group = c.benchmark_group("imageproc");
    for (w, h) in [(WIDTH, HEIGHT), (1920, 1080)] {
        let grey = to_gray_image(&input_sized(w, h));
        group.bench_function(format!("sobel_gradients-{w}x{h}"), |b| {
            b.iter(|| black_box(imageproc::gradients::sobel_gradients(black_box(&grey))))
        });
        group.bench_function(format!("canny-50-150-{w}x{h}"), |b| {
            b.iter(|| black_box(imageproc::edges::canny(black_box(&grey), 50.0, 150.0)))
        });
    }
    group.finish();
}

fn short() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1500))
}

criterion_group! {
    name = benches;
    config = short();
    targets = detectors, transforms, peers
}
criterion_main!(benches);
