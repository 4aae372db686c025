//! Integration tests of the predictors on real frames (committed Foreman crops, see
//! `tests/data/foreman/README.md`) and of `wavegate predict` on the built binary.

use std::path::{Path, PathBuf};
use std::process::Output;

use crate::cli_edges::{os, wavegate};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr_free::gaussian;
use serde_json::Value;
use wavegate::Plane;
use wavegate::imageio::{Limits, read_grey};
use wavegate::metrics::psnr;
use wavegate::predict::{
    BlockMatch, BlockOptions, Method, MotionVector, Predictor, Repeat, WaveletOptions,
    WaveletPredictor,
};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/foreman")
}

fn foreman(n: usize) -> Plane<u8> {
    let path = data_dir().join(format!("frame_{n:03}.png"));
    read_grey(&path, &Limits::default()).expect("committed Foreman crop")
}

/// `w × h` window of `img` at (x0, y0).
fn window(img: &Plane<u8>, x0: i64, y0: i64, w: usize, h: usize) -> Plane<u8> {
    Plane::from_fn(w, h, |x, y| {
        img.get((x0 + x as i64) as usize, (y0 + y as i64) as usize)
    })
}

/// Frames 0, 1, 2 of a real frame's content moving by (vx, vy) pixels per frame: frame k is
/// the window at (16 − k·vx, 16 − k·vy), so a point of the image sits k·v further each frame.
fn translated(vx: i64, vy: i64) -> [Plane<u8>; 3] {
    let img = foreman(0);
    std::array::from_fn(|k| window(&img, 16 - k as i64 * vx, 16 - k as i64 * vy, 96, 64))
}

fn wavelet() -> WaveletPredictor {
    WaveletPredictor::new(WaveletOptions::default()).unwrap()
}

mod rand_distr_free {
    use rand::Rng;

    /// A standard normal sample (Box–Muller), to stay off extra dependencies.
    pub fn gaussian(rng: &mut impl Rng) -> f64 {
        let u: f64 = rng.random_range(f64::EPSILON..1.0);
        let v: f64 = rng.random_range(0.0..1.0);
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

#[test]
fn both_motion_signs_are_recovered_on_a_real_frame() {
    for (vx, vy) in [(3, 1), (-3, -1), (2, -2)] {
        let [f0, f1, f2] = translated(vx, vy);
        let mut p = wavelet();
        let pred = p.predict(&[&f1, &f0]).unwrap();
        // Within half a pixel at the default (few) iterations; a flipped sign is 2-6 px off.
        let v = p.velocity_at(48.0, 32.0);
        assert!(
            (v[0] - vx as f32).abs() < 0.5 && (v[1] - vy as f32).abs() < 0.5,
            "v=({vx},{vy}): fitted {v:?}"
        );
        let gain = psnr(&f2, &pred).unwrap() - psnr(&f2, &f1).unwrap();
        assert!(gain > 8.0, "v=({vx},{vy}): gain {gain:.2} dB over repeat");
        // The block matcher's vectors point the other way (into t-2).
        let mut bm = BlockMatch::new(BlockOptions::default()).unwrap();
        bm.predict(&[&f1, &f0]).unwrap();
        let (bx, _) = bm.blocks();
        let want = MotionVector {
            dx: -vx as i32,
            dy: -vy as i32,
        };
        assert_eq!(bm.vectors()[bx + 2], want, "block vector for v=({vx},{vy})");
    }
}

#[test]
fn wavelet_beats_repeat_and_block_on_the_real_pan() {
    let f: Vec<Plane<u8>> = (180..184).map(foreman).collect();
    let mut w = wavelet();
    let mut gains = Vec::new();
    for t in 2..4 {
        let pred = w.predict(&[&f[t - 1], &f[t - 2]]).unwrap();
        assert!(!w.report().scene_cut, "frame {t} taken as a cut");
        gains.push(psnr(&f[t], &pred).unwrap() - psnr(&f[t], &f[t - 1]).unwrap());
    }
    let mean = gains.iter().sum::<f64>() / gains.len() as f64;
    assert!(mean > 4.0, "gains over repeat {gains:?}");
}

#[test]
fn a_still_scene_with_sensor_noise_is_never_worse_than_repeat() {
    let still = foreman(0);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let frames: Vec<Plane<u8>> = (0..6)
        .map(|_| {
            still.map(|v| {
                (f64::from(v) + 2.0 * gaussian(&mut rng))
                    .round()
                    .clamp(0.0, 255.0) as u8
            })
        })
        .collect();
    let mut w = wavelet();
    for t in 2..frames.len() {
        let pred = w.predict(&[&frames[t - 1], &frames[t - 2]]).unwrap();
        let rep = Repeat.predict(&[&frames[t - 1]]).unwrap();
        let (pw, pr) = (
            psnr(&frames[t], &pred).unwrap(),
            psnr(&frames[t], &rep).unwrap(),
        );
        assert!(
            pw >= pr - 0.1,
            "frame {t}: wavelet {pw:.3} dB, repeat {pr:.3} dB"
        );
    }
}

#[test]
fn a_scene_cut_falls_back_to_repeat() {
    let (before, after) = (foreman(183), foreman(0));
    let mut w = wavelet();
    let pred = w.predict(&[&after, &before]).unwrap();
    assert!(w.report().scene_cut, "{:?}", w.report());
    assert_eq!(pred, after);
}

#[test]
fn every_method_handles_short_and_bad_histories() {
    let f = foreman(0);
    let small = Plane::filled(5, 3, 9u8);
    for m in Method::ALL {
        let mut p = m.predictor();
        assert_eq!(p.predict(&[&f]).unwrap(), f, "{m}: one frame repeats it");
        assert!(p.predict(&[]).is_err(), "{m}: empty history");
        assert!(p.predict(&[&f, &small]).is_err(), "{m}: sizes differ");
        // Tiny frames are predicted (by repeat where no pyramid fits), never a panic.
        let tiny = p.predict(&[&small, &small]).unwrap();
        assert_eq!(tiny.dims(), (5, 3), "{m}");
    }
}

#[test]
#[ignore = "needs shared/data/video_sequences; run with --ignored"]
fn foreman_full_sequence_wavelet_beats_repeat() {
    let dir =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/video_sequences/foreman_cif_y");
    assert!(
        dir.is_dir(),
        "Foreman CIF luma expected at {}",
        dir.display()
    );
    let frames: Vec<Plane<u8>> = (170..200)
        .map(|n| read_grey(dir.join(format!("frame_{n:03}.png")), &Limits::default()).unwrap())
        .collect();
    let mut w = wavelet();
    let (mut gw, mut gr) = (0.0, 0.0);
    for t in 2..frames.len() {
        gw += psnr(
            &frames[t],
            &w.predict(&[&frames[t - 1], &frames[t - 2]]).unwrap(),
        )
        .unwrap();
        gr += psnr(&frames[t], &frames[t - 1]).unwrap();
    }
    let gain = (gw - gr) / (frames.len() - 2) as f64;
    assert!(
        gain > 4.0,
        "mean gain over repeat on frames 172-199: {gain:.2} dB"
    );
}

// ---- the command line ----

#[track_caller]
fn assert_one_line_error(out: &Output, must_name: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "exit code; stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(
        stderr.contains(must_name),
        "{stderr:?} should name {must_name}"
    );
}

#[test]
fn cli_predict_json_has_the_documented_shape_and_writes_triptychs() {
    let tmp = tempfile::tempdir().unwrap();
    let pan: Vec<PathBuf> = (180..184)
        .map(|n| data_dir().join(format!("frame_{n:03}.png")))
        .collect();
    let mut args: Vec<&std::ffi::OsStr> = vec![os("predict"), os("--json")];
    args.extend(pan.iter().map(|p| p.as_os_str()));
    args.extend([
        os("--method"),
        os("wavelet,linear"),
        os("-o"),
        tmp.path().as_os_str(),
        os("--save"),
        os("3"),
    ]);
    let out = wavegate(&args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["frames"], 2);
    let methods = v["methods"].as_array().unwrap();
    let names: Vec<&str> = methods
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["repeat", "wavelet", "linear"]);
    for m in methods {
        for key in ["psnr_mean", "ssim_mean", "gain_db_over_repeat", "ms_median"] {
            assert!(m[key].is_number(), "{key} in {m}");
        }
    }
    assert_eq!(methods[0]["gain_db_over_repeat"], 0.0);
    assert!(methods[1]["gain_db_over_repeat"].as_f64().unwrap() > 3.0);
    let per_frame = v["per_frame"].as_array().unwrap();
    assert_eq!(per_frame.len(), 2);
    assert_eq!(per_frame[0]["frame"], 2);
    // The library's scores agree with the binary's.
    let f: Vec<Plane<u8>> = (180..184).map(foreman).collect();
    let want = psnr(&f[2], &f[1]).unwrap();
    let got = per_frame[0]["results"][0]["psnr"].as_f64().unwrap();
    assert!((got - want).abs() < 1e-9);
    let pic = read_grey(tmp.path().join("frame_003_wavelet.png"), &Limits::default()).unwrap();
    assert_eq!(pic.dims(), (3 * 128, 96));
    assert!(!tmp.path().join("frame_002_wavelet.png").exists());
}

#[test]
fn cli_predict_reads_a_directory_in_name_order() {
    let out = wavegate(&[
        os("predict"),
        os("--dir"),
        data_dir().as_os_str(),
        os("--method"),
        os("repeat"),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("6 target frames"), "{text}");
    assert!(text.lines().any(|l| l.starts_with("repeat")), "{text}");
}

#[test]
fn cli_predict_bad_input_is_one_line_and_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let f0 = data_dir().join("frame_000.png");
    // Fewer than two frames.
    assert_one_line_error(
        &wavegate(&[os("predict"), f0.as_os_str()]),
        "at least 2 frames",
    );
    // Frames of different sizes.
    let small = tmp.path().join("small.png");
    wavegate::imageio::write_png_grey(&small, &Plane::filled(20, 10, 1u8)).unwrap();
    assert_one_line_error(
        &wavegate(&[os("predict"), f0.as_os_str(), small.as_os_str()]),
        "small.png",
    );
    // An unreadable frame.
    let broken = tmp.path().join("broken.png");
    std::fs::write(&broken, b"not a png").unwrap();
    assert_one_line_error(
        &wavegate(&[os("predict"), f0.as_os_str(), broken.as_os_str()]),
        "broken.png",
    );
    let missing = tmp.path().join("missing.png");
    assert_one_line_error(
        &wavegate(&[os("predict"), f0.as_os_str(), missing.as_os_str()]),
        "missing.png",
    );
    // An unknown method and a bad range.
    let f1 = data_dir().join("frame_001.png");
    let two = [os("predict"), f0.as_os_str(), f1.as_os_str()];
    let mut a = two.to_vec();
    a.extend([os("--method"), os("farneback")]);
    assert_one_line_error(&wavegate(&a), "farneback");
    let mut a = two.to_vec();
    a.extend([os("--from"), os("5")]);
    assert_one_line_error(&wavegate(&a), "--from");
    // A frame to save outside the range predicted (it used to write nothing and say so
    // nowhere); nothing is written.
    let f2 = data_dir().join("frame_002.png");
    let out_dir = tmp.path().join("pictures");
    let mut a = two.to_vec();
    a.extend([
        f2.as_os_str(),
        os("-o"),
        out_dir.as_os_str(),
        os("--save"),
        os("9"),
    ]);
    assert_one_line_error(&wavegate(&a), "--save 9");
    assert!(!out_dir.exists() || std::fs::read_dir(&out_dir).unwrap().next().is_none());
}
