//! Integration tests: the BSDS500 boundary benchmark against the official results.

use std::path::{Path, PathBuf};

use wavegate::eval::bsds::{BenchmarkOptions, Split, evaluate_dataset, list_split};
use wavegate::imageio::{Limits, read_grey};

/// The shared BSDS500 folder, or `None` (with a message) when it is absent.
fn bsds_root() -> Option<PathBuf> {
    let candidates = [
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/data/bsds500"
        )),
        PathBuf::from("/work/shared/data/bsds500"),
    ];
    let found = candidates
        .into_iter()
        .find(|p| p.join("bench_sample/pb_png").is_dir());
    if found.is_none() {
        eprintln!("skipping: BSDS500 data not found at ../shared/data/bsds500");
    }
    found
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
    let Some(root) = bsds_root() else { return };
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
