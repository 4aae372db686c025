//! Integration tests: faces (detection, alignment, lines, features) on bundled real data,
//! plus `#[ignore]` measurements on the full AT&T and Yale sets.

use std::path::{Path, PathBuf};
use std::time::Instant;

use wavegate::face::{
    Acquisition, FacePipeline, FeatureOptions, NormalisedFace, PipelineOptions, feature_layout,
    features, line_edge_map, line_similarity,
};
use wavegate::imageio::{Limits, read_grey};

use crate::shared::shared_data;

fn bundled(rel: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/faces")).join(rel)
}

#[test]
fn detects_the_face_in_a_yale_frame() {
    let mut pipeline = FacePipeline::new(PipelineOptions::default()).unwrap();
    for name in ["yale/subject02.normal.png", "yale/subject05.leftlight.png"] {
        let frame = read_grey(bundled(name), &Limits::default()).unwrap();
        let boxes = pipeline.detect(&frame).unwrap();
        assert_eq!(boxes.len(), 1, "{name}: {boxes:?}");
        let b = boxes[0];
        // The Yale faces sit in the middle of the frame and are 100-200 px wide.
        let (cx, cy) = (b.x + b.width / 2, b.y + b.height / 2);
        assert!(
            (100..220).contains(&cx) && (60..190).contains(&cy),
            "{name}: {b:?}"
        );
        assert!((80..220).contains(&b.width), "{name}: {b:?}");
        assert!(b.x + b.width <= 320 && b.y + b.height <= 243);
        let face = pipeline
            .normalise(&frame, Acquisition::Frame)
            .unwrap()
            .unwrap();
        assert_eq!(face.faces_found, 1);
        assert_eq!(face.face, b);
        assert_eq!(face.crop.dims(), (64, 80));
    }
}

#[test]
fn bundled_att_faces_are_recognised() {
    // Enrol images 1-2 of s1-s3, probe with 3-4: nearest neighbour on each channel of the
    // features (edge orientation, LBP) with no model. The orientation histograms get all
    // six; the raw LBP histograms (the model gives them their own LDA) get five.
    let mut pipeline = FacePipeline::new(PipelineOptions::default()).unwrap();
    let mut g = Vec::new();
    let mut p = Vec::new();
    let mut len = None;
    for s in 1..=3 {
        for i in 1..=4 {
            let img = read_grey(bundled(&format!("att/s{s}/{i}.pgm")), &Limits::default()).unwrap();
            let face = pipeline
                .normalise(&img, Acquisition::Cropped)
                .unwrap()
                .unwrap();
            assert_eq!(face.faces_found, 1);
            let f = features(&face);
            assert!(f.iter().all(|v| v.is_finite()));
            assert_eq!(
                *len.get_or_insert(f.len()),
                f.len(),
                "feature length is fixed"
            );
            if i <= 2 {
                g.push((s, f))
            } else {
                p.push((s, f))
            }
        }
    }
    let layout = feature_layout(64, 80, &FeatureOptions::default());
    assert_eq!(layout.len(), len.unwrap());
    let mut at = 0;
    let mut rates = Vec::new();
    for c in layout.channels() {
        let r = at..at + c.len;
        rates.push(rank1(&g, &p, |a, b| cosine(&a[r.clone()], &b[r.clone()])));
        at += c.len;
    }
    assert_eq!(rates.len(), 2);
    assert_eq!(rates[0], 1.0, "{rates:?}");
    assert!(rates[1] >= 5.0 / 6.0, "{rates:?}");
}

#[test]
fn line_edge_maps_of_bundled_faces() {
    let mut pipeline = FacePipeline::new(PipelineOptions::default()).unwrap();
    let img = read_grey(bundled("att/s1/1.pgm"), &Limits::default()).unwrap();
    let face = pipeline
        .normalise(&img, Acquisition::Cropped)
        .unwrap()
        .unwrap();
    let map = line_edge_map(&face);
    assert!(map.segments.len() > 20, "{} segments", map.segments.len());
    for s in &map.segments {
        for q in [s.a, s.b] {
            assert!(q.x >= 0.0 && q.y >= 0.0 && q.x < 64.0 && q.y < 80.0);
        }
    }
    assert!(line_similarity(&map, &map) > 0.9999);
    let other = read_grey(bundled("att/s2/1.pgm"), &Limits::default()).unwrap();
    let other = line_edge_map(
        &pipeline
            .normalise(&other, Acquisition::Cropped)
            .unwrap()
            .unwrap(),
    );
    assert!(line_similarity(&map, &other) < 0.9);
}

#[test]
fn bad_inputs_give_none_or_errors() {
    let mut pipeline = FacePipeline::new(PipelineOptions::default()).unwrap();
    // Tiny.
    for (w, h) in [(1, 1), (10, 10), (23, 400), (400, 3)] {
        let img = wavegate::Plane::<u8>::filled(w, h, 128);
        assert!(
            pipeline
                .normalise(&img, Acquisition::Frame)
                .unwrap()
                .is_none()
        );
        assert!(
            pipeline
                .normalise(&img, Acquisition::Cropped)
                .unwrap()
                .is_none()
        );
    }
    // Empty.
    let img = wavegate::Plane::<u8>::new(0, 0);
    assert!(
        pipeline
            .normalise(&img, Acquisition::Frame)
            .unwrap()
            .is_none()
    );
    // No face: flat, noise and stripes.
    let mut seed = 7u32;
    let noise = wavegate::Plane::from_fn(320, 243, |_, _| {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (seed >> 24) as u8
    });
    for img in [
        wavegate::Plane::<u8>::filled(320, 243, 200),
        noise,
        wavegate::Plane::from_fn(320, 243, |x, _| if x % 16 < 8 { 0 } else { 255 }),
    ] {
        assert!(
            pipeline
                .normalise(&img, Acquisition::Frame)
                .unwrap()
                .is_none()
        );
        // A cropped input is taken as a face whatever it holds, and stays finite.
        let f = pipeline
            .normalise(&img, Acquisition::Cropped)
            .unwrap()
            .unwrap();
        assert!(features(&f).iter().all(|v| v.is_finite()));
    }
    // Huge: over the detector's pixel limit is an error, not a long scan.
    let big = wavegate::Plane::<u8>::filled(4200, 4100, 90);
    assert!(pipeline.normalise(&big, Acquisition::Frame).is_err());
}

#[test]
fn eye_search_rebuilds_known_eyes_on_a_warped_synthetic_face() {
    use wavegate::face::eyes::{EyeMode, EyeOptions, EyeSource, Region, find_eyes};
    use wavegate::face::{EyePair, FaceBox, Point};
    // A synthetic face in a 92×112 frame: bright oval head on a dark background, dark
    // eyes, brows above them, a mouth, drawn through a known similarity (rotation, scale,
    // shift) so that the true eye positions are known exactly.
    for (angle_deg, scale, dx, dy) in [
        (0.0f32, 1.0f32, 0.0f32, 0.0f32),
        (8.0, 1.1, 3.0, -2.0),
        (-10.0, 0.9, -4.0, 3.0),
    ] {
        let (sa, ca) = angle_deg.to_radians().sin_cos();
        let centre = (46.0f32, 56.0f32);
        let fwd = |x: f32, y: f32| {
            let (u, v) = (x - centre.0, y - centre.1);
            (
                centre.0 + dx + scale * (ca * u - sa * v),
                centre.1 + dy + scale * (sa * u + ca * v),
            )
        };
        // Model coordinates of the features (before the warp).
        let eyes_model = [(29.0f32, 47.0f32), (63.0, 47.0)];
        let img = wavegate::Plane::from_fn(92, 112, |x, y| {
            // Inverse warp to model coordinates.
            let (u, v) = (x as f32 - centre.0 - dx, y as f32 - centre.1 - dy);
            let (mx, my) = (
                centre.0 + (ca * u + sa * v) / scale,
                centre.1 + (-sa * u + ca * v) / scale,
            );
            let mut g: f32 = if ((mx - 46.0) / 34.0).powi(2) + ((my - 58.0) / 46.0).powi(2) < 1.0 {
                190.0
            } else {
                30.0
            };
            for (ex, ey) in eyes_model {
                g -= 150.0
                    * (-((mx - ex).powi(2) + (my - ey).powi(2)) / (2.0 * 2.2f32.powi(2))).exp();
                // Brow: an elongated darker band 9 px above.
                g -= 60.0 * (-((mx - ex) / 7.0).powi(2) - ((my - ey + 9.0) / 1.5).powi(2)).exp();
            }
            g -= 90.0 * (-((mx - 46.0) / 9.0).powi(2) - ((my - 82.0) / 2.0).powi(2)).exp();
            g.clamp(0.0, 255.0) as u8
        });
        let truth = EyePair {
            left: {
                let p = fwd(eyes_model[0].0, eyes_model[0].1);
                Point::new(p.0, p.1)
            },
            right: {
                let p = fwd(eyes_model[1].0, eyes_model[1].1);
                Point::new(p.0, p.1)
            },
        };
        let options = EyeOptions {
            mode: EyeMode::Locate,
            ..EyeOptions::default()
        };
        let whole = FaceBox {
            x: 0,
            y: 0,
            width: 92,
            height: 112,
            score: 0.0,
        };
        let found = find_eyes(&img, &whole, Region::Cropped, &options).unwrap();
        assert_eq!(found.source, EyeSource::Located, "angle {angle_deg}");
        for (f, t) in [
            (found.eyes.left, truth.left),
            (found.eyes.right, truth.right),
        ] {
            let err = (f.x - t.x).hypot(f.y - t.y);
            assert!(
                err < 1.0,
                "angle {angle_deg}: found {f:?}, truth {t:?}, error {err}"
            );
        }
        // Aligning with the found eyes puts the dark eye blobs at the canonical points.
        let geometry = wavegate::face::CropGeometry::default();
        let crop = wavegate::face::align::align_crop(&img, &found.eyes, &geometry).unwrap();
        for target in [geometry.eyes.left, geometry.eyes.right] {
            let (mut best, mut at) = (f32::INFINITY, (0, 0));
            for y in (target.y as usize - 4)..=(target.y as usize + 4) {
                for x in (target.x as usize - 4)..=(target.x as usize + 4) {
                    if crop.get(x, y) < best {
                        best = crop.get(x, y);
                        at = (x, y);
                    }
                }
            }
            assert!(
                (at.0 as f32 - target.x).abs() <= 1.0 && (at.1 as f32 - target.y).abs() <= 1.0,
                "angle {angle_deg}: darkest at {at:?}, eye expected at {target:?}"
            );
        }
    }
}

fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f32 = a.iter().map(|x| x * x).sum::<f32>().sqrt();
    let nb: f32 = b.iter().map(|x| x * x).sum::<f32>().sqrt();
    dot / (na * nb).max(1e-12)
}

/// Rank-1 rate of nearest neighbour under `sim` (higher = more alike).
fn rank1<T>(gallery: &[(usize, T)], probes: &[(usize, T)], sim: impl Fn(&T, &T) -> f32) -> f64 {
    let mut ok = 0;
    for (label, p) in probes {
        let best = gallery
            .iter()
            .map(|(l, g)| (*l, sim(p, g)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|b| b.0);
        if best == Some(*label) {
            ok += 1;
        }
    }
    ok as f64 / probes.len() as f64
}

/// Options for the measurements: `WAVEGATE_EYES=locate` turns the eye search on,
/// `WAVEGATE_ILLUM=std` replaces Tan-Triggs by standardisation.
fn probe_options() -> PipelineOptions {
    let mut o = PipelineOptions::default();
    if std::env::var("WAVEGATE_EYES").as_deref() == Ok("locate") {
        o.eyes.mode = wavegate::face::eyes::EyeMode::Locate;
    }
    if std::env::var("WAVEGATE_ILLUM").as_deref() == Ok("std") {
        o.illumination_mode = wavegate::face::IlluminationMode::Standardise;
    }
    o
}

/// Feature options from `WAVEGATE_FEAT=pixel_weight,orientation_weight,pixel_sigma`.
fn probe_features(f: &NormalisedFace) -> Vec<f32> {
    let mut o = wavegate::face::FeatureOptions::default();
    if let Ok(v) = std::env::var("WAVEGATE_FEAT") {
        let p: Vec<f32> = v.split(',').map(|x| x.parse().unwrap()).collect();
        o.pixel_weight = p[0];
        o.orientation_weight = p[1];
        o.pixel_sigma = p[2];
        if p.len() > 3 {
            o.cell = p[3] as usize;
            o.bins = p[4] as usize;
            o.coarse_cell = p[5] as usize;
        }
    }
    if let Ok(v) = std::env::var("WAVEGATE_LBP") {
        let p: Vec<f32> = v.split(',').map(|x| x.parse().unwrap()).collect();
        o.lbp_weight = p[0];
        o.lbp_cell = p[1] as usize;
    }
    if let Ok(v) = std::env::var("WAVEGATE_LEVELS") {
        o.edges.levels = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("WAVEGATE_POW") {
        o.power = v.parse().unwrap();
    }
    wavegate::face::features_with(f, &o)
}

/// A small Fisherfaces (PCA to n − c, then LDA) on nalgebra, only to compare feature
/// choices before the `subspace` model is merged; returns the projected vectors.
fn fisher_project(
    train: &[(usize, Vec<f32>)],
    test: &[(usize, Vec<f32>)],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    use nalgebra::{DMatrix, DVector, SymmetricEigen};
    let n = train.len();
    let d = train[0].1.len();
    let mut labels: Vec<usize> = train.iter().map(|t| t.0).collect();
    labels.sort();
    labels.dedup();
    let c = labels.len();
    let x = DMatrix::from_fn(n, d, |i, j| f64::from(train[i].1[j]));
    let mean = x.row_mean();
    let xc = DMatrix::from_fn(n, d, |i, j| x[(i, j)] - mean[j]);
    let gram = &xc * xc.transpose();
    let eig = SymmetricEigen::new(gram);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let k = std::env::var("WAVEGATE_PCA")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(n - c)
        .min(n - c);
    // PCA basis d × k.
    let mut u = DMatrix::zeros(d, k);
    for (col, &o) in order.iter().take(k).enumerate() {
        let lam = eig.eigenvalues[o].max(1e-12);
        let v = eig.eigenvectors.column(o);
        let uc = xc.transpose() * v / lam.sqrt();
        u.set_column(col, &uc);
    }
    let y = &xc * &u; // n × k
    let gm = y.row_mean();
    let mut sw = DMatrix::zeros(k, k);
    let mut sb = DMatrix::zeros(k, k);
    for &l in &labels {
        let rows: Vec<usize> = (0..n).filter(|&i| train[i].0 == l).collect();
        let mut m = DVector::zeros(k);
        for &i in &rows {
            m += y.row(i).transpose();
        }
        m /= rows.len() as f64;
        for &i in &rows {
            let dv = y.row(i).transpose() - &m;
            sw += &dv * dv.transpose();
        }
        let db = &m - gm.transpose();
        sb += (&db * db.transpose()) * rows.len() as f64;
    }
    let sw_copy = sw.clone();
    let ew = SymmetricEigen::new(sw);
    let mut w1 = ew.eigenvectors.clone();
    for j in 0..k {
        let s = 1.0 / ew.eigenvalues[j].max(1e-9).sqrt();
        let mut col = w1.column_mut(j);
        col *= s;
    }
    if std::env::var("WAVEGATE_CHECK").is_ok() {
        let i = w1.transpose() * &sw_copy * &w1;
        println!(
            "whitened Sw diag {:?} off {:?}",
            (i[(0, 0)], i[(5, 5)]),
            i[(0, 1)]
        );
        println!(
            "sw eigen range {:?}",
            (ew.eigenvalues.min(), ew.eigenvalues.max())
        );
    }
    let sbw = w1.transpose() * sb * &w1;
    let eb = SymmetricEigen::new(sbw);
    let mut ord: Vec<usize> = (0..k).collect();
    ord.sort_by(|&a, &b| eb.eigenvalues[b].total_cmp(&eb.eigenvalues[a]));
    let mut f = DMatrix::zeros(k, c - 1);
    for (col, &o) in ord.iter().take(c - 1).enumerate() {
        f.set_column(col, &eb.eigenvectors.column(o));
    }
    let p = u * w1 * f; // d × (c-1)
    let proj = |v: &[f32]| -> Vec<f64> {
        let xv = DVector::from_fn(d, |j, _| f64::from(v[j]) - mean[j]);
        (p.transpose() * xv).iter().copied().collect()
    };
    (
        train.iter().map(|t| proj(&t.1)).collect(),
        test.iter().map(|t| proj(&t.1)).collect(),
    )
}

fn cosine64(a: &[f64], b: &[f64]) -> f32 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    (dot / (na * nb).max(1e-12)) as f32
}

/// Rank-1 with the test Fisherfaces and cosine.
fn fisher_rank1(g: &[(usize, Vec<f32>)], p: &[(usize, Vec<f32>)]) -> f64 {
    let (pg, pp) = fisher_project(g, p);
    let g2: Vec<(usize, Vec<f64>)> = g.iter().map(|t| t.0).zip(pg).collect();
    let p2: Vec<(usize, Vec<f64>)> = p.iter().map(|t| t.0).zip(pp).collect();
    rank1(&g2, &p2, |a, b| cosine64(a, b))
}

fn load_att(dir: &Path, pipeline: &mut FacePipeline) -> Vec<(usize, usize, NormalisedFace)> {
    let mut out = Vec::new();
    for s in 1..=40 {
        for i in 1..=10 {
            let p = dir.join(format!("s{s}/{i}.pgm"));
            let img = read_grey(&p, &Limits::default()).unwrap();
            let face = pipeline
                .normalise(&img, Acquisition::Cropped)
                .unwrap()
                .expect("cropped input always gives a face");
            out.push((s, i, face));
        }
    }
    out
}

#[test]
#[ignore = "measurement on the full AT&T set (../shared/data)"]
fn att_5_5_nearest_neighbour() {
    let data = shared_data("");
    let mut pipeline = FacePipeline::new(probe_options()).unwrap();
    let raw = |enrol: bool| -> Vec<(usize, Vec<f32>)> {
        let mut v = Vec::new();
        for s in 1..=40 {
            for i in 1..=10 {
                if (i <= 5) == enrol {
                    let img = read_grey(
                        data.join(format!("att_faces/s{s}/{i}.pgm")),
                        &Limits::default(),
                    )
                    .unwrap();
                    v.push((s, img.data().iter().map(|&x| f32::from(x)).collect()));
                }
            }
        }
        v
    };
    let (rg, rp) = (raw(true), raw(false));
    println!(
        "raw pixels: rank-1 {:.3}, fisher {:.3}",
        rank1(&rg, &rp, |a, b| cosine(a, b)),
        fisher_rank1(&rg, &rp)
    );
    let t = Instant::now();
    let faces = load_att(&data.join("att_faces"), &mut pipeline);
    println!("normalised 400 in {:?}", t.elapsed());
    let split = |enrol: bool| -> Vec<(usize, Vec<f32>)> {
        faces
            .iter()
            .filter(|(_, i, _)| (*i <= 5) == enrol)
            .map(|(s, _, f)| (*s, probe_features(f)))
            .collect()
    };
    let (g, p) = (split(true), split(false));
    println!("features: rank-1 {:.3}", rank1(&g, &p, |a, b| cosine(a, b)));
    let t = Instant::now();
    println!(
        "features + fisher: rank-1 {:.3} ({:?})",
        fisher_rank1(&g, &p),
        t.elapsed()
    );
    for k in [2usize, 4, 8] {
        let pool = |enrol: bool| -> Vec<(usize, Vec<f32>)> {
            faces
                .iter()
                .filter(|(_, i, _)| (*i <= 5) == enrol)
                .map(|(s, _, f)| {
                    let (w, h) = f.crop.dims();
                    let mut v = vec![0.0f32; (w / k) * (h / k)];
                    for y in 0..h / k * k {
                        for x in 0..w / k * k {
                            v[(y / k) * (w / k) + x / k] += f.crop.get(x, y);
                        }
                    }
                    (*s, v)
                })
                .collect()
        };
        let (g, p) = (pool(true), pool(false));
        println!(
            "pooled {k}: rank-1 {:.3}",
            rank1(&g, &p, |a, b| cosine(a, b))
        );
    }
    let lsplit = |enrol: bool| -> Vec<(usize, _)> {
        faces
            .iter()
            .filter(|(_, i, _)| (*i <= 5) == enrol)
            .map(|(s, _, f)| (*s, line_edge_map(f)))
            .collect()
    };
    if std::env::var("WAVEGATE_LINES").is_err() {
        return;
    }
    let (g, p) = (lsplit(true), lsplit(false));
    let t = Instant::now();
    println!(
        "lines: rank-1 {:.3} ({:?})",
        rank1(&g, &p, line_similarity),
        t.elapsed()
    );
}

#[test]
#[ignore = "measurement on the full Yale set (../shared/data)"]
fn yale_loo_nearest_neighbour() {
    let data = shared_data("");
    let dir = data.join("yalefaces");
    let mut pipeline = FacePipeline::new(probe_options()).unwrap();
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "png").then_some(p)
        })
        .collect();
    entries.sort();
    let mut items = Vec::new();
    let mut missing = 0;
    let mut located = 0;
    let mut multi = 0;
    let mut total = std::time::Duration::ZERO;
    for p in &entries {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let subject: usize = name[7..9].parse().unwrap();
        let img = read_grey(p, &Limits::default()).unwrap();
        let t = Instant::now();
        let loc = pipeline.locate(&img, Acquisition::Frame).unwrap();
        let face = pipeline.normalise(&img, Acquisition::Frame).unwrap();
        total += t.elapsed();
        match (loc, face) {
            (Some(l), Some(f)) => {
                if l.eye_source == wavegate::face::eyes::EyeSource::Located {
                    located += 1;
                }
                if l.faces_found > 1 {
                    multi += 1;
                }
                items.push((subject, f));
            }
            _ => {
                println!("no face: {name}");
                missing += 1;
            }
        }
    }
    println!(
        "yale: {} faces, {missing} missing, {located} eyes located, {multi} multi, {:?}/frame (locate+normalise)",
        items.len(),
        total / entries.len() as u32
    );
    let feats: Vec<(usize, Vec<f32>)> =
        items.iter().map(|(s, f)| (*s, probe_features(f))).collect();
    // Half split for a Fisher figure: alternate images of each subject.
    let (mut g, mut p) = (Vec::new(), Vec::new());
    for (k, f) in feats.iter().enumerate() {
        if k % 2 == 0 {
            g.push(f.clone())
        } else {
            p.push(f.clone())
        }
    }
    println!(
        "features + fisher half split rank-1 {:.3}",
        fisher_rank1(&g, &p)
    );
    let lines: Vec<(usize, _)> = items.iter().map(|(s, f)| (*s, line_edge_map(f))).collect();
    let loo = |n: usize, sim: &dyn Fn(usize, usize) -> f32| {
        let mut ok = 0;
        for i in 0..n {
            let best = (0..n)
                .filter(|&j| j != i)
                .max_by(|&a, &b| sim(i, a).total_cmp(&sim(i, b)))
                .unwrap();
            if items[best].0 == items[i].0 {
                ok += 1;
            }
        }
        ok as f64 / entries.len() as f64
    };
    println!(
        "features loo rank-1 {:.3}",
        loo(items.len(), &|i, j| cosine(&feats[i].1, &feats[j].1))
    );
    if std::env::var("WAVEGATE_LINES").is_err() {
        return;
    }
    println!(
        "lines loo rank-1 {:.3}",
        loo(items.len(), &|i, j| line_similarity(
            &lines[i].1,
            &lines[j].1
        ))
    );
}

#[test]
#[ignore = "debug pictures of crops into $WAVEGATE_DEBUG_DIR"]
fn debug_crops() {
    let data = shared_data("");
    let out = std::env::var("WAVEGATE_DEBUG_DIR").unwrap_or_else(|_| {
        std::env::temp_dir()
            .join("face_debug")
            .display()
            .to_string()
    });
    std::fs::create_dir_all(&out).unwrap();
    let mut pipeline = FacePipeline::new(PipelineOptions::default()).unwrap();
    let mut tiles = Vec::new();
    for s in 1..=8 {
        for i in 1..=10 {
            let img = read_grey(
                data.join(format!("att_faces/s{s}/{i}.pgm")),
                &Limits::default(),
            )
            .unwrap();
            tiles.push(
                pipeline
                    .normalise(&img, Acquisition::Cropped)
                    .unwrap()
                    .unwrap()
                    .crop,
            );
        }
    }
    for s in 1..=8 {
        for c in [
            "glasses",
            "happy",
            "leftlight",
            "noglasses",
            "normal",
            "rightlight",
            "sad",
            "sleepy",
            "surprised",
            "wink",
        ] {
            let img = read_grey(
                data.join(format!("yalefaces/subject{s:02}.{c}.png")),
                &Limits::default(),
            )
            .unwrap();
            tiles.push(
                pipeline
                    .normalise(&img, Acquisition::Frame)
                    .unwrap()
                    .unwrap()
                    .crop,
            );
        }
    }
    let (w, h) = tiles[0].dims();
    let mut m = wavegate::Plane::<u8>::new(w * 10, h * 16);
    for (k, t) in tiles.iter().enumerate() {
        let g = wavegate::face::lines::crop_to_u8(t);
        for y in 0..h {
            for x in 0..w {
                m.set((k % 10) * w + x, (k / 10) * h + y, g.get(x, y));
            }
        }
    }
    wavegate::imageio::write_png_grey(format!("{out}/crops.png"), &m).unwrap();
}

fn wavegate_cmd() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_wavegate"))
}

#[test]
fn cli_detect_prints_boxes_and_exit_codes() {
    let tmp = tempfile::tempdir().unwrap();
    let out_png = tmp.path().join("boxes.png");
    let out = wavegate_cmd()
        .args(["--json", "detect"])
        .arg(bundled("yale/subject02.normal.png"))
        .arg("-o")
        .arg(&out_png)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let boxes: Vec<wavegate::face::FaceBox> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(boxes.len(), 1);
    let drawn = image::open(&out_png).unwrap();
    assert_eq!((drawn.width(), drawn.height()), (320, 243));

    // No face: exit 1 with a message.
    let blank = tmp.path().join("blank.png");
    wavegate::imageio::write_png_grey(&blank, &wavegate::Plane::filled(320, 243, 180u8)).unwrap();
    let out = wavegate_cmd().arg("detect").arg(&blank).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no face found"));

    // Not an image: exit 2.
    let junk = tmp.path().join("junk.png");
    std::fs::write(&junk, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let out = wavegate_cmd()
        .args(["--json", "detect"])
        .arg(&junk)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stdout).contains("error"));
}

#[test]
fn cli_lines_draws_an_overlay() {
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("lines.png");
    let out = wavegate_cmd()
        .args(["--json", "lines", "--cropped"])
        .arg(bundled("att/s2/1.pgm"))
        .arg("-o")
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["segments"].as_u64().unwrap() > 20);
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (256, 320));
}

/// All four protocols through the `subspace` harness, for both matchers:
/// `cargo test --release --test it faces::protocols -- --ignored --nocapture`.
/// `WAVEGATE_PCA=k` sets the PCA dimension before LDA (default N − c),
/// `WAVEGATE_LINES=1` adds the line matcher (slow: pairwise Hausdorff).
#[test]
#[ignore = "measurement on the full AT&T and Yale sets (../shared/data)"]
fn protocols() {
    use wavegate::eval::biometric::faces::{
        Descriptions, Layout, Protocol, describe_all, evaluate, scan,
    };
    let data = shared_data("");
    let mut options = wavegate::subspace::SubspaceOptions::default();
    if let Ok(k) = std::env::var("WAVEGATE_PCA") {
        options.pca_components = Some(k.parse().unwrap());
    }
    if let Ok(r) = std::env::var("WAVEGATE_REG") {
        options.regularisation = r.parse().unwrap();
    }
    if std::env::var("WAVEGATE_WHITEN").is_ok() {
        options.whitening = wavegate::subspace::Whitening::Whiten;
    }
    if std::env::var("WAVEGATE_PROJ").as_deref() == Ok("pca") {
        options.projection = wavegate::subspace::Projection::Pca;
    }
    println!("subspace options {options:?}");
    let runs = [
        (
            "att_faces",
            Layout::Att,
            Acquisition::Cropped,
            vec![Protocol::Att55, Protocol::AttOpen],
        ),
        (
            "yalefaces",
            Layout::Yale,
            Acquisition::Frame,
            vec![Protocol::Loo],
        ),
    ];
    for (dir, layout, acquisition, protocols) in runs {
        let images = scan(&data.join(dir), layout).unwrap();
        let mut pipeline = FacePipeline::new(probe_options()).unwrap();
        let described = describe_all(
            &images,
            &Limits::default(),
            |p| {
                Ok(pipeline
                    .normalise(p, acquisition)?
                    .map(|f| probe_features(&f)))
            },
            &mut |_, _| {},
        )
        .unwrap();
        let mut pipeline = FacePipeline::new(probe_options()).unwrap();
        let lines = describe_all(
            &images,
            &Limits::default(),
            |p| {
                Ok(pipeline
                    .normalise(p, acquisition)?
                    .map(|f| line_edge_map(&f)))
            },
            &mut |_, _| {},
        )
        .unwrap();
        for protocol in protocols {
            let d: Descriptions<'_, ()> = Descriptions::Subspace {
                described: &described,
                options: &options,
            };
            let r = evaluate(protocol, &images, &d, &mut |_, _| {}).unwrap();
            println!("subspace {}", serde_json::to_string(&r).unwrap());
            if std::env::var("WAVEGATE_LINES").is_ok() {
                let d = Descriptions::Pairwise {
                    described: &lines,
                    similarity: &line_similarity,
                };
                let r = evaluate(protocol, &images, &d, &mut |_, _| {}).unwrap();
                println!("lines {}", serde_json::to_string(&r).unwrap());
            }
        }
    }
}
