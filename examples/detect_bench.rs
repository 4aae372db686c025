//! Times face detection per frame (thread CPU time) and prints the boxes found.
//!
//! `cargo run --release --example detect_bench -- [--min-face N] [--max-face N] [--step N]
//! [--scale R] [--repeat N] FILE...`
//! prints one line per face (`file x y width height score`) and, per file, the median thread
//! CPU milliseconds of one `FaceDetector::detect` call over the repeats.

use wavegate::face::{DetectOptions, FaceDetector};
use wavegate::imageio::{Limits, read_grey};

fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec that outlives the call and
    // CLOCK_THREAD_CPUTIME_ID exists on every Unix this example builds on.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut options = DetectOptions::default();
    let mut repeat = 1usize;
    let mut files = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--min-face" => options.min_face = args.next().ok_or("--min-face N")?.parse()?,
            "--max-face" => options.max_face = args.next().ok_or("--max-face N")?.parse()?,
            "--step" => options.step = args.next().ok_or("--step N")?.parse()?,
            "--scale" => options.pyramid_scale = args.next().ok_or("--scale R")?.parse()?,
            "--repeat" => repeat = args.next().ok_or("--repeat N")?.parse()?,
            _ => files.push(a),
        }
    }
    let mut detector = FaceDetector::new(options)?;
    let mut all = Vec::new();
    for f in &files {
        let frame = read_grey(f, &Limits::default())?;
        let mut times = Vec::new();
        let mut boxes = Vec::new();
        for _ in 0..repeat.max(1) {
            let t0 = thread_cpu_seconds();
            boxes = detector.detect(&frame)?;
            times.push((thread_cpu_seconds() - t0) * 1e3);
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        all.push(median);
        for b in &boxes {
            println!(
                "{f} {} {} {} {} {:.2}",
                b.x, b.y, b.width, b.height, b.score
            );
        }
        eprintln!(
            "{f}: {}x{} {} faces, {median:.2} ms",
            frame.width(),
            frame.height(),
            boxes.len()
        );
    }
    all.sort_by(f64::total_cmp);
    if !all.is_empty() {
        eprintln!("median over files: {:.2} ms", all[all.len() / 2]);
    }
    Ok(())
}
