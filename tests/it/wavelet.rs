//! Integration tests: wavelet transforms against PyWavelets fixtures, perfect reconstruction
//! as property tests, and lifting against the filter bank.

use proptest::prelude::*;
use serde_json::Value;
use wavegate::Plane;
use wavegate::wavelet::{
    Boundary, Level1d, Wavelet, dwt, dwt2, idwt, ilwt, ilwt2, ilwt2_53_int, ilwt53_int, lwt, lwt2,
    lwt2_53_int, lwt53_int, wavedec2, waverec2,
};

fn fixtures() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pywt/fixtures.json");
    let text = std::fs::read_to_string(path).expect("tests/data/pywt/fixtures.json is committed");
    serde_json::from_str(&text).expect("fixtures are valid JSON")
}

fn floats(v: &Value) -> Vec<f32> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number") as f32)
        .collect()
}

fn plane(v: &Value) -> Plane<f32> {
    let w = v["width"].as_u64().expect("width") as usize;
    let h = v["height"].as_u64().expect("height") as usize;
    Plane::from_vec(w, h, floats(&v["data"])).expect("fixture plane size")
}

fn case_params(case: &Value) -> (Wavelet, Boundary) {
    let w: Wavelet = case["wavelet"].as_str().unwrap().parse().unwrap();
    let b: Boundary = case["mode"].as_str().unwrap().parse().unwrap();
    (w, b)
}

/// Asserts `got` equals `want` to 1e-5 relative to the largest magnitude of the band or of
/// the input it came from (`input_scale`): float32 arithmetic on inputs of size S leaves
/// errors of about 1e-7 S even in bands that are nearly zero.
fn assert_close(got: &[f32], want: &[f32], input_scale: f32, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: coefficient count");
    let scale = want
        .iter()
        .fold(input_scale.max(1.0), |m, v| m.max(v.abs()));
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-5 * scale,
            "{what}: index {i}: got {g}, PyWavelets {w}"
        );
    }
}

fn assert_plane(got: &Plane<f32>, want: &Plane<f32>, input_scale: f32, what: &str) {
    assert_eq!(got.dims(), want.dims(), "{what}: band size");
    assert_close(got.data(), want.data(), input_scale, what);
}

#[test]
fn lifting_and_filter_bank_match_pywt_dwt() {
    let fx = fixtures();
    let cases = fx["dwt"].as_array().unwrap();
    assert!(cases.len() >= 50);
    for case in cases {
        let (w, b) = case_params(case);
        let x = floats(&case["x"]);
        let what = format!("dwt {w} {} n={}", b.name(), x.len());
        let sc = max_abs(&x);
        for (engine, level) in [
            ("lifting", lwt(&x, w, b).unwrap()),
            ("filter bank", dwt(&x, w, b).unwrap()),
        ] {
            assert_close(
                &level.approx,
                &floats(&case["ca"]),
                sc,
                &format!("{what} {engine} cA"),
            );
            assert_close(
                &level.detail,
                &floats(&case["cd"]),
                sc,
                &format!("{what} {engine} cD"),
            );
        }
        // The inverses rebuild what pywt.idwt rebuilds from PyWavelets' own coefficients.
        let theirs = Level1d {
            approx: floats(&case["ca"]),
            detail: floats(&case["cd"]),
            len: x.len(),
        };
        let rec = floats(&case["idwt"]);
        assert_close(
            &ilwt(&theirs, w, b).unwrap(),
            &rec,
            sc,
            &format!("{what} ilwt"),
        );
        assert_close(
            &idwt(&theirs, w, b).unwrap(),
            &rec,
            sc,
            &format!("{what} idwt"),
        );
    }
}

#[test]
fn lifting_and_filter_bank_match_pywt_dwt2() {
    let fx = fixtures();
    for case in fx["dwt2"].as_array().unwrap() {
        let (w, b) = case_params(case);
        let x = plane(&case["x"]);
        let what = format!("dwt2 {w} {} {}x{}", b.name(), x.width(), x.height());
        let sc = max_abs(x.data());
        for (engine, level) in [
            ("lifting", lwt2(&x, w, b).unwrap()),
            ("filter bank", dwt2(&x, w, b).unwrap()),
        ] {
            for (key, band) in ["ca", "ch", "cv", "cd"].iter().zip(level.bands()) {
                assert_plane(
                    band,
                    &plane(&case[*key]),
                    sc,
                    &format!("{what} {engine} {key}"),
                );
            }
        }
    }
}

#[test]
fn wavedec2_matches_pywt() {
    let fx = fixtures();
    for case in fx["wavedec2"].as_array().unwrap() {
        let (w, b) = case_params(case);
        let x = plane(&case["x"]);
        let levels = case["levels"].as_u64().unwrap() as usize;
        let dec = wavedec2(&x, w, b, levels).unwrap();
        let what = format!("wavedec2 {w} {}", b.name());
        let sc = max_abs(x.data());
        assert_plane(&dec.approx, &plane(&case["ca"]), sc, &format!("{what} cA"));
        // PyWavelets lists the coarsest level first; ours are finest first.
        let theirs = case["details"].as_array().unwrap();
        assert_eq!(theirs.len(), dec.details.len());
        for (k, (t, ours)) in theirs.iter().rev().zip(&dec.details).enumerate() {
            assert_plane(
                &ours.horizontal,
                &plane(&t["ch"]),
                sc,
                &format!("{what} L{k} cH"),
            );
            assert_plane(
                &ours.vertical,
                &plane(&t["cv"]),
                sc,
                &format!("{what} L{k} cV"),
            );
            assert_plane(
                &ours.diagonal,
                &plane(&t["cd"]),
                sc,
                &format!("{what} L{k} cD"),
            );
        }
        let back = waverec2(&dec, w, b).unwrap();
        assert_close(back.data(), x.data(), sc, &format!("{what} waverec2"));
    }
}

fn any_wavelet() -> impl Strategy<Value = Wavelet> {
    prop::sample::select(Wavelet::ALL.to_vec())
}

fn any_boundary() -> impl Strategy<Value = Boundary> {
    prop::sample::select(vec![Boundary::Symmetric, Boundary::Periodization])
}

fn any_plane() -> impl Strategy<Value = Plane<f32>> {
    (1usize..24, 1usize..24).prop_flat_map(|(w, h)| {
        prop::collection::vec(-1000.0f32..1000.0, w * h)
            .prop_map(move |data| Plane::from_vec(w, h, data).unwrap())
    })
}

fn max_abs(v: &[f32]) -> f32 {
    v.iter().fold(1.0f32, |m, x| m.max(x.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn lifting_1d_reconstructs(x in prop::collection::vec(-1000.0f32..1000.0, 1..80),
                              w in any_wavelet(), b in any_boundary()) {
        let back = ilwt(&lwt(&x, w, b).unwrap(), w, b).unwrap();
        let tol = 1e-5 * max_abs(&x);
        for (a, c) in x.iter().zip(&back) {
            prop_assert!((a - c).abs() <= tol, "{} vs {}", a, c);
        }
    }

    #[test]
    fn lifting_2d_reconstructs(img in any_plane(), w in any_wavelet(), b in any_boundary()) {
        let back = ilwt2(&lwt2(&img, w, b).unwrap(), w, b).unwrap();
        prop_assert_eq!(back.dims(), img.dims());
        let tol = 1e-5 * max_abs(img.data());
        for (a, c) in img.data().iter().zip(back.data()) {
            prop_assert!((a - c).abs() <= tol, "{} vs {}", a, c);
        }
    }

    #[test]
    fn multilevel_2d_reconstructs(img in any_plane(), w in any_wavelet(), b in any_boundary(),
                                  levels in 1usize..5) {
        let back = waverec2(&wavedec2(&img, w, b, levels).unwrap(), w, b).unwrap();
        let tol = 1e-5 * max_abs(img.data());
        for (a, c) in img.data().iter().zip(back.data()) {
            prop_assert!((a - c).abs() <= tol, "{} vs {}", a, c);
        }
    }

    #[test]
    fn filter_bank_agrees_with_lifting(img in any_plane(), w in any_wavelet(),
                                       b in any_boundary()) {
        let f = dwt2(&img, w, b).unwrap();
        let l = lwt2(&img, w, b).unwrap();
        let tol = 1e-5 * 4.0 * max_abs(img.data());
        for (p, q) in f.bands().iter().zip(l.bands()) {
            prop_assert_eq!(p.dims(), q.dims());
            for (a, c) in p.data().iter().zip(q.data()) {
                prop_assert!((a - c).abs() <= tol, "{} vs {}", a, c);
            }
        }
    }

    #[test]
    fn integer_53_is_bit_exact(x in prop::collection::vec(any::<i32>(), 1..80),
                               b in any_boundary()) {
        let level = lwt53_int(&x, b).unwrap();
        prop_assert_eq!(ilwt53_int(&level, b).unwrap(), x);
    }

    #[test]
    fn integer_53_2d_is_bit_exact(w in 1usize..20, h in 1usize..20, seed in any::<u64>(),
                                  b in any_boundary()) {
        let img = Plane::from_fn(w, h, |x, y| {
            let v = (x as u64 * 0x9E37_79B9 + y as u64 * 0x85EB_CA6B) ^ seed;
            (v % 65536) as i32 - 32768
        });
        let level = lwt2_53_int(&img, b).unwrap();
        prop_assert_eq!(ilwt2_53_int(&level, b).unwrap(), img);
    }
}

#[test]
fn integer_53_tracks_float_53() {
    // Same steps without the floors and the √2 scaling: approx ≈ float/√2.
    let x: Vec<i32> = (0..64).map(|i| ((i * 37) % 101) * 10).collect();
    let xf: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    for b in [Boundary::Symmetric, Boundary::Periodization] {
        let li = lwt53_int(&x, b).unwrap();
        let lf = lwt(&xf, Wavelet::Cdf53, b).unwrap();
        for (i, f) in li.approx.iter().zip(&lf.approx) {
            assert!((*i as f32 - f / std::f32::consts::SQRT_2).abs() <= 1.5);
        }
        for (i, f) in li.detail.iter().zip(&lf.detail) {
            assert!((*i as f32 + f * std::f32::consts::SQRT_2).abs() <= 1.0);
        }
    }
}

/// BSDS500 val scores of wavelet detector settings (a long measurement, not a check):
/// `WAVEGATE_TUNE="haar:2:1 cdf97:3:1" cargo test --release --test it bsds_tuning -- --ignored
/// --nocapture` (wavelet:levels:first_level, plus `canny` for the baseline).
#[test]
#[ignore = "long BSDS measurement; run in release with --ignored --nocapture"]
fn bsds_tuning() {
    use wavegate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_edges};
    use wavegate::edges::{Method, hysteresis, nms, soft_boundaries};
    use wavegate::eval::bsds::BenchmarkOptions;
    use wavegate::eval::bsds::dataset::{Split, evaluate_dataset, list_split, quantize};
    use wavegate::imageio::{Limits, read_grey};

    let root = crate::shared::shared_data("bsds500");
    let items = list_split(&root, Split::Val).unwrap();
    let thresholds: usize = std::env::var("WAVEGATE_TUNE_THRESHOLDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(99);
    let options = BenchmarkOptions {
        thresholds,
        ..Default::default()
    };
    let configs = std::env::var("WAVEGATE_TUNE").unwrap_or_else(|_| "haar:2:1".into());
    for config in configs.split_whitespace() {
        let start = std::time::Instant::now();
        let report = if config == "canny" {
            evaluate_dataset(
                &items,
                |item| {
                    let grey = read_grey(&item.image, &Limits::default())?;
                    Ok(quantize(&soft_boundaries(Method::Canny, &grey)?))
                },
                &options,
                &|_| {},
            )
        } else {
            let parts: Vec<&str> = config.split(':').collect();
            let opts = WaveletEdgeOptions {
                wavelet: parts[0].parse().unwrap(),
                levels: parts[1].parse().unwrap(),
                first_level: parts[2].parse().unwrap(),
            };
            evaluate_dataset(
                &items,
                |item| {
                    let grey = read_grey(&item.image, &Limits::default())?;
                    let map = wavelet_edges(&grey, &opts)?;
                    let thin = nms::non_max_suppression(&map);
                    let q = hysteresis::auto_thresholds_with(
                        &thin,
                        &hysteresis::AutoThresholdOptions {
                            high_quantile: 0.99,
                            low_ratio: 1.0,
                        },
                    )
                    .high;
                    let inv = if q > 0.0 { 1.0 / q } else { 0.0 };
                    Ok(quantize(&thin.map(|v| (v * inv).min(1.0))))
                },
                &options,
                &|_| {},
            )
        }
        .unwrap();
        println!(
            "{config:14} ODS {:.4} (t {:.2}) OIS {:.4} AP {:.4}  [{} images, {:.0} s]",
            report.ods.f,
            report.ods.threshold,
            report.ois.f,
            report.ap,
            report.images,
            start.elapsed().as_secs_f64()
        );
    }
}
