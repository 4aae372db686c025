//! Integration tests: the BSDS500 boundary benchmark against the official results.

use std::path::{Path, PathBuf};

use wavegate::eval::bsds::{BenchmarkOptions, Split, evaluate_dataset, list_split};
use wavegate::imageio::{Limits, read_grey};

/// The shared BSDS500 folder (with the official bench sample); its absence is a failure.
#[track_caller]
fn bsds_root() -> PathBuf {
    crate::shared::shared_data("bsds500/bench_sample/pb_png");
    crate::shared::shared_data("bsds500")
}

/// Rows of whitespace-separated numbers.
fn read_table(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn reproduces_the_official_bench_sample() {
    let root = bsds_root();
    let pb = root.join("bench_sample/pb_png");
    let expected = root.join("bench_sample/expected_boundary_eval");
    let items: Vec<_> = list_split(&root, Split::Test)
        .unwrap()
        .into_iter()
        .filter(|i| pb.join(format!("{}.png", i.id)).is_file())
        .collect();
    assert_eq!(items.len(), 5);
    let opts = BenchmarkOptions {
        thresholds: 5,
        ..BenchmarkOptions::default()
    };
    let report = evaluate_dataset(
        &items,
        |item| read_grey(pb.join(format!("{}.png", item.id)), &Limits::default()),
        &opts,
        &|_| {},
    )
    .unwrap();

    let summary = read_table(&expected.join("eval_bdry.txt"))[0].clone();
    eprintln!("official: {summary:?}");
    eprintln!(
        "ours:     ODS t {:.6} R {:.6} P {:.6} F {:.6}  OIS R {:.6} P {:.6} F {:.6}  AP {:.6}",
        report.ods.threshold,
        report.ods.recall,
        report.ods.precision,
        report.ods.f,
        report.ois.recall,
        report.ois.precision,
        report.ois.f,
        report.ap
    );
    for (row, ours) in read_table(&expected.join("eval_bdry_thr.txt"))
        .iter()
        .zip(&report.curve)
    {
        eprintln!(
            "t {:.6}: official R {:.6} P {:.6} F {:.6} | ours R {:.6} P {:.6} F {:.6}",
            row[0], row[1], row[2], row[3], ours.recall, ours.precision, ours.f
        );
    }
    for (row, ours) in read_table(&expected.join("eval_bdry_img.txt"))
        .iter()
        .zip(&report.per_image)
    {
        eprintln!(
            "image {}: official t {:.6} R {:.6} P {:.6} F {:.6} | ours t {:.6} R {:.6} P {:.6} F {:.6}",
            ours.id,
            row[1],
            row[2],
            row[3],
            row[4],
            ours.best.threshold,
            ours.best.recall,
            ours.best.precision,
            ours.best.f
        );
    }

    // The summary: the brief's figures and the official file agree; ours within 0.005 on F
    // (in practice within 0.0002: the official matcher's sparse random outlier links leave
    // it slightly short of the maximum matching, so our recall is a few 1e-4 higher).
    assert!((summary[3] - 0.7046).abs() < 5e-5 && (summary[6] - 0.7087).abs() < 5e-5);
    assert!((report.ods.threshold - summary[0]).abs() < 1e-5);
    assert!(
        (report.ods.f - summary[3]).abs() < 0.005,
        "ODS F {}",
        report.ods.f
    );
    assert!(
        (report.ois.f - summary[6]).abs() < 0.005,
        "OIS F {}",
        report.ois.f
    );
    assert!((report.ap - summary[7]).abs() < 0.005, "AP {}", report.ap);
    // Each per-threshold row and each image's best point, closely.
    let thr = read_table(&expected.join("eval_bdry_thr.txt"));
    assert_eq!(thr.len(), report.curve.len());
    for (row, ours) in thr.iter().zip(&report.curve) {
        assert!((row[0] - ours.threshold).abs() < 1e-5);
        for (a, b) in [
            (row[1], ours.recall),
            (row[2], ours.precision),
            (row[3], ours.f),
        ] {
            assert!(
                (a - b).abs() < 0.002,
                "threshold {}: {row:?} vs {ours:?}",
                row[0]
            );
        }
    }
    let img = read_table(&expected.join("eval_bdry_img.txt"));
    assert_eq!(img.len(), report.per_image.len());
    for (row, ours) in img.iter().zip(&report.per_image) {
        let b = &ours.best;
        assert!((row[1] - b.threshold).abs() < 1e-5, "image {}", ours.id);
        for (x, y) in [(row[2], b.recall), (row[3], b.precision), (row[4], b.f)] {
            assert!((x - y).abs() < 0.002, "image {}: {row:?} vs {b:?}", ours.id);
        }
    }
}

fn wavegate(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .args(args)
        .output()
        .expect("run wavegate")
}

#[test]
fn cli_scores_pb_maps_as_json() {
    let root = bsds_root();
    let pb = root.join("bench_sample/pb_png");
    let out = wavegate(&[
        "--json",
        "eval",
        "edges",
        "--bsds",
        root.to_str().unwrap(),
        "--split",
        "test",
        "--pb",
        pb.to_str().unwrap(),
        "--thresholds",
        "5",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 1);
    let r = &arr[0];
    assert_eq!(r["method"], "pb");
    assert_eq!(r["images"], 5);
    let f = |x: &serde_json::Value| x.as_f64().unwrap();
    assert!((f(&r["ods"]["f"]) - 0.7046).abs() < 0.005);
    assert!((f(&r["ods"]["threshold"]) - 1.0 / 6.0).abs() < 1e-6);
    assert!((f(&r["ois"]["f"]) - 0.7087).abs() < 0.005);
    assert!((f(&r["ap"]) - 0.3076).abs() < 0.005);
    for key in ["recall", "precision"] {
        assert!(f(&r["ods"][key]) > 0.0 && f(&r["ois"][key]) > 0.0);
    }
    assert!(f(&r["seconds"]) >= 0.0);
}

#[test]
fn cli_table_without_json() {
    let root = bsds_root();
    let pb = root.join("bench_sample/pb_png");
    let out = wavegate(&[
        "eval",
        "edges",
        "--bsds",
        root.to_str().unwrap(),
        "--split",
        "test",
        "--pb",
        pb.to_str().unwrap(),
        "--thresholds",
        "3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("ODS-F") && text.lines().any(|l| l.starts_with("pb ")),
        "{text}"
    );
}

#[test]
fn cli_bad_inputs_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope");
    let out = wavegate(&[
        "eval",
        "edges",
        "--bsds",
        missing.to_str().unwrap(),
        "--split",
        "val",
        "--pb",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("wavegate: error:") && err.contains("nope"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");

    // A folder without images.
    let out = wavegate(&[
        "--json",
        "eval",
        "edges",
        "--bsds",
        dir.path().to_str().unwrap(),
        "--split",
        "val",
        "--method",
        "sobel",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["error"].as_str().unwrap().contains("images"), "{v}");

    // Zero thresholds.
    let root = bsds_root();
    let out = wavegate(&[
        "eval",
        "edges",
        "--bsds",
        root.to_str().unwrap(),
        "--split",
        "test",
        "--pb",
        dir.path().to_str().unwrap(),
        "--thresholds",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
    // No maps for the split in --pb.
    let out = wavegate(&[
        "eval",
        "edges",
        "--bsds",
        root.to_str().unwrap(),
        "--split",
        "test",
        "--pb",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no soft maps"));
    // A corrupt map names its file.
    std::fs::write(dir.path().join("2018.png"), b"not a png").unwrap();
    let out = wavegate(&[
        "eval",
        "edges",
        "--bsds",
        root.to_str().unwrap(),
        "--split",
        "test",
        "--pb",
        dir.path().to_str().unwrap(),
        "--thresholds",
        "3",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("2018.png"));
}

/// The committed boundary model is what `eval fit-boundary --split train` gives (the fit is
/// deterministic: fixed seed, results independent of the thread count).
#[test]
#[ignore = "refits on the 200 BSDS train images (~20 s in release); run with --ignored"]
fn committed_boundary_model_is_the_train_fit() {
    use wavegate::edges::boundary::FITTED;
    use wavegate::eval::bsds::fit::{BoundaryFitOptions, fit_boundary_model};
    let items = list_split(&bsds_root(), Split::Train).unwrap();
    assert_eq!(items.len(), 200, "the full train split");
    let fit = fit_boundary_model(&items, &BoundaryFitOptions::default(), &|_| {}).unwrap();
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-5 * a.abs().max(1e-2);
    assert!(close(fit.model.bias, FITTED.bias), "{:?}", fit.model);
    for (a, b) in fit.model.weights.iter().zip(FITTED.weights) {
        assert!(
            close(*a, b),
            "refit {:?} vs committed {FITTED:?}",
            fit.model
        );
    }
}

/// A fit on a few train images already points the same way as the committed one (a cheap
/// check of its provenance, and that the fitter is not degenerate).
#[test]
fn boundary_fit_on_a_train_subset_resembles_the_committed_model() {
    use wavegate::edges::boundary::FITTED;
    use wavegate::eval::bsds::fit::{BoundaryFitOptions, fit_boundary_model};
    let items: Vec<_> = list_split(&bsds_root(), Split::Train)
        .unwrap()
        .into_iter()
        .take(6)
        .collect();
    let options = BoundaryFitOptions {
        samples_per_image: 1500,
        rounds: 1,
        ..BoundaryFitOptions::default()
    };
    let fit = fit_boundary_model(&items, &options, &|_| {}).unwrap();
    let dot: f32 = fit
        .model
        .weights
        .iter()
        .zip(FITTED.weights)
        .map(|(a, b)| a * b)
        .sum();
    let norm = |w: &[f32]| w.iter().map(|v| v * v).sum::<f32>().sqrt();
    let cosine = dot / (norm(&fit.model.weights) * norm(&FITTED.weights));
    eprintln!("subset fit {:?}, cosine {cosine}", fit.model);
    assert!(cosine > 0.5, "cosine {cosine}: {:?}", fit.model);
    assert!(fit.model.bias < 0.0 && fit.samples == 6 * 1500);
}
