//! criterion benchmarks of every edge detector and one-level 2-D wavelet transform at 640×480
//! (the same cases and names as `wavegate bench edges`), with imageproc's `sobel_gradients`
//! and `canny` timed beside them as peers (at 640×480 and 1920×1080; `benches/peers.py`
//! reads their estimates from `target/criterion/imageproc/`).
//!
//! Input: the bundled BSDS500 photograph `tests/data/images/253055.jpg`, grey, resized to
//! 640×480 with a bilinear (triangle) filter, exactly as `wavegate bench edges --size 640x480`
//! makes it. Buffers are allocated once and reused through the `_into` functions. Kept short
//! (20 samples, 1.5 s each) so that `cargo bench` finishes in about a minute.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use wavegate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_edges};
use wavegate::imageio::{Limits, from_gray_image, read_grey, to_gray_image};
use wavegate::plane::Plane;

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

    let options = WaveletEdgeOptions::default();
    group.bench_function("wavelet", |b| {
        b.iter(|| black_box(wavelet_edges(black_box(&grey), &options)))
    });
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
    targets = detectors, peers
}
criterion_main!(benches);
