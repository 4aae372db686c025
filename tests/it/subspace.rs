//! Integration tests: subspace model, matcher, biometric metrics and `wavegate eval faces`.

use std::path::PathBuf;
use std::process::Command;

use wavegate::eval::biometric::faces::{
    Descriptions, Layout, Protocol, RawPixelOptions, describe_all, evaluate, raw_pixels, scan,
};
use wavegate::imageio::{Limits, read_grey};
use wavegate::matcher::{MatcherIndex, StaffId, Template};
use wavegate::subspace::{Projection, SubspaceModel, SubspaceOptions};

use crate::shared::shared_data as shared;

/// The small AT&T subset bundled for the checkpoint tests (4 subjects × 3 images).
fn bundled() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/checkpoint"
    ))
}

fn wavegate(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .args(args)
        .output()
        .expect("the wavegate binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const RAW: RawPixelOptions = RawPixelOptions {
    width: 23,
    height: 28,
};

#[test]
fn model_and_index_on_bundled_faces() {
    let images = scan(&bundled(), Layout::Att).unwrap();
    assert_eq!(images.len(), 12);
    let mut samples = Vec::new();
    let mut labels = Vec::new();
    let mut ids = Vec::new();
    for im in &images {
        let p = read_grey(&im.path, &Limits::default()).unwrap();
        samples.push(raw_pixels(&p, &RAW).unwrap());
        labels.push(im.subject.trim_start_matches('s').parse::<usize>().unwrap());
        ids.push(StaffId::new(im.subject.clone()).unwrap());
    }
    let model = SubspaceModel::fit(&samples, &labels, &SubspaceOptions::default()).unwrap();
    assert_eq!(model.projection(), Projection::PcaLda);
    assert_eq!(model.output_dim(), 3);
    let back = SubspaceModel::from_bytes(&model.to_bytes()).unwrap();
    assert_eq!(back, model);
    let templates: Vec<Template> = samples
        .iter()
        .zip(&ids)
        .map(|(s, id)| Template {
            staff_id: id.clone(),
            vector: model.project(s).unwrap(),
        })
        .collect();
    let index = MatcherIndex::build(templates).unwrap();
    // training images identify themselves (score 1) and verify against their own id
    for (s, id) in samples.iter().zip(&ids) {
        let t = back.project(s).unwrap();
        let top = index.identify(&t, 4);
        assert_eq!(top.len(), 4);
        assert_eq!(&top[0].staff_id, id);
        assert!(top[0].score > 0.999);
        assert!(top.windows(2).all(|w| w[0].score >= w[1].score));
        assert!((index.verify(id, &t).unwrap() - top[0].score).abs() < 1e-6);
    }
}

#[test]
fn split_protocol_on_bundled_faces() {
    let images = scan(&bundled(), Layout::Att).unwrap();
    let described = describe_all(
        &images,
        &Limits::default(),
        |p| Ok(raw_pixels(p, &RAW)),
        &mut |_, _| {},
    )
    .unwrap();
    let opts = SubspaceOptions::default();
    let d: Descriptions<'_, ()> = Descriptions::Subspace {
        described: &described,
        options: &opts,
    };
    let r = evaluate("split:2".parse().unwrap(), &images, &d, &mut |_, _| {}).unwrap();
    assert_eq!(r.probes, 4);
    assert!(r.rank1.unwrap() >= 0.75, "{r:?}");
    assert!(r.eer.is_some());
    assert_eq!(r.ir_at_fpir_001, None);
}

#[test]
fn cli_eval_faces_json_on_bundled_faces() {
    let dir = bundled();
    let tmp = tempfile::tempdir().unwrap();
    let det = tmp.path().join("det.png");
    let (code, out, err) = wavegate(&[
        "--json",
        "eval",
        "faces",
        "--dir",
        dir.to_str().unwrap(),
        "--layout",
        "att",
        "--protocol",
        "split:2",
        "--features",
        "raw",
        "--raw-size",
        "23x28",
        "--det",
        det.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "stdout {out} stderr {err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in [
        "protocol",
        "probes",
        "rank1",
        "eer",
        "fnmr_at_fmr",
        "ir_at_fpir_0.01",
        "failures_to_acquire",
        "fit_ms",
        "probe_ms_median",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {out}");
    }
    assert_eq!(v["protocol"], "split:2");
    assert_eq!(v["probes"], 4);
    assert!(v["ir_at_fpir_0.01"].is_null());
    assert!(v["fnmr_at_fmr"]["0.01"].is_null());
    assert!(image::open(&det).is_ok());
}

#[test]
fn cli_eval_faces_bad_input_exits_2() {
    let dir = bundled();
    let d = dir.to_str().unwrap();
    for args in [
        vec!["eval", "faces", "--dir", d, "--protocol", "split:0"],
        vec!["eval", "faces", "--dir", d, "--protocol", "nonsense"],
        vec![
            "eval",
            "faces",
            "--dir",
            "/nonexistent/dir",
            "--protocol",
            "loo",
        ],
        vec![
            "eval",
            "faces",
            "--dir",
            d,
            "--protocol",
            "loo",
            "--raw-size",
            "0x5",
            "--features",
            "raw",
        ],
        // loo has no verification scores to draw
        vec![
            "eval",
            "faces",
            "--dir",
            d,
            "--protocol",
            "loo",
            "--features",
            "raw",
            "--det",
            "never-written-det.png",
        ],
    ] {
        let (code, _, err) = wavegate(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.starts_with("wavegate: error:"), "{args:?}: {err}");
    }
    let (code, out, _) = wavegate(&["--json", "eval", "faces", "--dir", d, "--protocol", "bad"]);
    assert_eq!(code, 2);
    assert!(serde_json::from_str::<serde_json::Value>(&out).unwrap()["error"].is_string());
}

/// The full AT&T att-5-5 protocol on raw pixels (a baseline; reads the shared data).
#[test]
fn att_5_5_raw_pixels_baseline() {
    let att = shared("att_faces");
    let images = scan(&att, Layout::Att).unwrap();
    assert_eq!(images.len(), 400);
    let described = describe_all(
        &images,
        &Limits::default(),
        |p| Ok(raw_pixels(p, &RAW)),
        &mut |_, _| {},
    )
    .unwrap();
    let opts = SubspaceOptions::default();
    let d: Descriptions<'_, ()> = Descriptions::Subspace {
        described: &described,
        options: &opts,
    };
    let r = evaluate(Protocol::Att55, &images, &d, &mut |_, _| {}).unwrap();
    println!("att-5-5 raw pixels fisherfaces: {r:?}");
    assert_eq!(r.probes, 200);
    // Fisherfaces on raw pixels: OpenCV's reaches 81.5% here
    assert!(r.rank1.unwrap() > 0.8, "{r:?}");
    assert!(r.eer.unwrap() < 0.1);
    let r = evaluate(Protocol::AttOpen, &images, &d, &mut |_, _| {}).unwrap();
    assert_eq!(r.probes, 300);
    assert!(r.ir_at_fpir_001.is_some());
}

/// Speed figures (run in release: `cargo test --release --test it subspace::timing --
/// --ignored --nocapture`): fit on 200 AT&T-sized vectors, 1:N over 10,000 templates.
#[test]
#[ignore]
fn timing_fit_and_search() {
    use rand::{Rng, SeedableRng};
    use std::time::Instant;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // fit: 40 people × 5 images of 92 × 112 = 10,304 values
    let d = 92 * 112;
    let centres: Vec<Vec<f32>> = (0..40)
        .map(|_| (0..d).map(|_| rng.random_range(0.0..1.0)).collect())
        .collect();
    let mut samples = Vec::new();
    let mut labels = Vec::new();
    for (c, centre) in centres.iter().enumerate() {
        for _ in 0..5 {
            samples.push(
                centre
                    .iter()
                    .map(|v| v + rng.random_range(-0.3..0.3))
                    .collect(),
            );
            labels.push(c);
        }
    }
    for projection in [Projection::Pca, Projection::PcaLda] {
        let opts = SubspaceOptions {
            projection,
            ..Default::default()
        };
        let t0 = Instant::now();
        let model = SubspaceModel::fit(&samples, &labels, &opts).unwrap();
        let fit = t0.elapsed();
        let t0 = Instant::now();
        let reps = 200;
        let mut out = Vec::new();
        for s in samples.iter().take(reps) {
            model.project_into(s, &mut out).unwrap();
        }
        let proj = t0.elapsed() / reps as u32;
        println!(
            "fit {projection:?} on 200 × {d}: {:.1} ms; project one: {:.3} ms ({} dims)",
            fit.as_secs_f64() * 1e3,
            proj.as_secs_f64() * 1e3,
            model.output_dim()
        );
    }
    // search: 10,000 templates (2,000 staff × 5) of 39 and 64 and 100 dimensions
    for dim in [39usize, 64, 100] {
        let mut templates = Vec::new();
        for s in 0..2000 {
            let centre: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            for _ in 0..5 {
                templates.push(Template {
                    staff_id: StaffId::new(format!("staff{s}")).unwrap(),
                    vector: centre
                        .iter()
                        .map(|v| v + rng.random_range(-0.3..0.3))
                        .collect(),
                });
            }
        }
        let probes: Vec<Vec<f32>> = (0..200)
            .map(|i| {
                templates[i * 37 % templates.len()]
                    .vector
                    .iter()
                    .map(|v| v + rng.random_range(-0.3..0.3))
                    .collect()
            })
            .collect();
        let index = MatcherIndex::build(templates).unwrap();
        let t0 = Instant::now();
        for p in &probes {
            std::hint::black_box(index.identify(p, 1));
        }
        let tree = t0.elapsed() / probes.len() as u32;
        let t0 = Instant::now();
        for p in &probes {
            std::hint::black_box(index.scores_per_staff(p).unwrap());
        }
        let scan = t0.elapsed() / probes.len() as u32;
        println!(
            "identify top-1 over 10,000 templates of {dim} dims (tree {} dims): {:.3} ms; full scan {:.3} ms",
            index.tree_dims(),
            tree.as_secs_f64() * 1e3,
            scan.as_secs_f64() * 1e3
        );
    }
}
