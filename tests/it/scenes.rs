//! Integration tests: face detection with the default options on composed scenes (AT&T
//! faces of 24-60 px pasted on BSDS500 photographs, `tests/data/scenes/`, made by
//! `scripts/face_scenes.py`): recall and precision against the scenes' `truth.csv`.

use std::collections::BTreeMap;
use std::path::PathBuf;

use wavegate::face::{DetectOptions, FaceBox, FaceDetector};
use wavegate::imageio::{Limits, read_grey};

fn scenes() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/scenes"))
}

/// A true face: the square a frontal detector reports for it.
#[derive(Clone, Copy, Debug)]
struct Truth {
    x: f64,
    y: f64,
    side: f64,
}

fn truth() -> BTreeMap<String, Vec<Truth>> {
    let text = std::fs::read_to_string(scenes().join("truth.csv"))
        .expect("tests/data/scenes/truth.csv is committed");
    let mut out: BTreeMap<String, Vec<Truth>> = BTreeMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 5, "truth.csv row {line:?}");
        let n = |i: usize| f[i].parse::<f64>().expect("a number in truth.csv");
        out.entry(f[0].to_string()).or_default().push(Truth {
            x: n(1),
            y: n(2),
            side: n(3),
        });
    }
    out
}

fn iou(b: &FaceBox, t: &Truth) -> f64 {
    let (bx0, by0) = (f64::from(b.x), f64::from(b.y));
    let (bx1, by1) = (bx0 + f64::from(b.width), by0 + f64::from(b.height));
    let ix = (bx1.min(t.x + t.side) - bx0.max(t.x)).max(0.0);
    let iy = (by1.min(t.y + t.side) - by0.max(t.y)).max(0.0);
    let inter = ix * iy;
    inter / (f64::from(b.width) * f64::from(b.height) + t.side * t.side - inter)
}

/// Detections matched to true faces greedily by score (intersection over union ≥ 0.3,
/// one detection per face); returns (true positives, false positives, misses).
fn score(boxes: &[FaceBox], truth: &[Truth]) -> (usize, usize, Vec<Truth>) {
    let mut order: Vec<&FaceBox> = boxes.iter().collect();
    order.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut used = vec![false; truth.len()];
    let (mut tp, mut fp) = (0, 0);
    for b in order {
        let best = (0..truth.len())
            .filter(|&k| !used[k])
            .map(|k| (k, iou(b, &truth[k])))
            .filter(|&(_, v)| v >= 0.3)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((k, _)) => {
                used[k] = true;
                tp += 1;
            }
            None => fp += 1,
        }
    }
    let misses = (0..truth.len())
        .filter(|&k| !used[k])
        .map(|k| truth[k])
        .collect();
    (tp, fp, misses)
}

#[test]
fn scoring_counts_hits_misses_and_false_alarms() {
    let t = [
        Truth {
            x: 10.0,
            y: 10.0,
            side: 30.0,
        },
        Truth {
            x: 100.0,
            y: 10.0,
            side: 30.0,
        },
    ];
    let b = |x, y, s, score| FaceBox {
        x,
        y,
        width: s,
        height: s,
        score,
    };
    // One good box, a duplicate of it, and one in empty space.
    let (tp, fp, miss) = score(
        &[b(12, 12, 30, 5.0), b(11, 10, 30, 4.0), b(300, 300, 30, 9.0)],
        &t,
    );
    assert_eq!((tp, fp, miss.len()), (1, 2, 1));
    assert_eq!(miss[0].x, 100.0);
}

#[test]
fn default_detection_finds_small_faces_in_scenes() {
    let truth = truth();
    assert_eq!(truth.len(), 10, "ten scenes in truth.csv");
    let mut detector = FaceDetector::new(DetectOptions::default()).unwrap();
    let (mut tp, mut fp, mut n) = (0, 0, 0);
    let mut misses = Vec::new();
    for (file, faces) in &truth {
        let frame = read_grey(scenes().join(file), &Limits::default()).unwrap();
        assert_eq!(frame.dims(), (640, 480), "{file}");
        let boxes = detector.detect(&frame).unwrap();
        let (t, f, m) = score(&boxes, faces);
        tp += t;
        fp += f;
        n += faces.len();
        misses.extend(m.into_iter().map(|m| format!("{file} {m:?}")));
    }
    let recall = tp as f64 / n as f64;
    let precision = tp as f64 / (tp + fp).max(1) as f64;
    assert!(
        recall >= 0.95 && precision >= 0.95,
        "recall {recall:.3} ({tp}/{n}), precision {precision:.3} ({fp} false); missed {misses:?}"
    );
}

#[test]
fn default_detection_finds_a_face_filling_the_frame() {
    // A Yale frame scaled 2.5x: its face (about 130 px) becomes about 325 px, as a webcam at
    // 50 cm sees it; the old default stopped at 240 px.
    let path = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/faces/yale/subject02.normal.png"
    ));
    let frame = read_grey(&path, &Limits::default()).unwrap();
    let big = image::imageops::resize(
        &wavegate::imageio::to_gray_image(&frame),
        800,
        608,
        image::imageops::FilterType::Triangle,
    );
    let big = wavegate::imageio::from_gray_image(&big);
    let mut detector = FaceDetector::new(DetectOptions::default()).unwrap();
    let boxes = detector.detect(&big).unwrap();
    assert!(!boxes.is_empty(), "no face found in the 800x608 frame");
    assert!(boxes[0].width > 250, "largest face {:?}", boxes[0]);
}

/// A frame enlarged by 40/24 (as the detector does for faces from 24 px), by `image`.
fn enlarged(path: &std::path::Path) -> wavegate::Plane<u8> {
    let frame = read_grey(path, &Limits::default()).unwrap();
    let (w, h) = frame.dims();
    let (sw, sh) = ((w * 5).div_ceil(3) as u32, (h * 5).div_ceil(3) as u32);
    let big = image::imageops::resize(
        &wavegate::imageio::to_gray_image(&frame),
        sw,
        sh,
        image::imageops::FilterType::Triangle,
    );
    wavegate::imageio::from_gray_image(&big)
}

/// rustface's faces in `frame` with our defaults (window 40 px, so no rescaling on either
/// side), clamped to the frame as ours are.
fn rustface_faces(frame: &wavegate::Plane<u8>) -> Vec<FaceBox> {
    let o = DetectOptions::default();
    let model = rustface::read_model(wavegate::face::DETECTOR_MODEL).unwrap();
    let mut d = rustface::create_detector_with_model(model);
    d.set_min_face_size(40);
    d.set_pyramid_scale_factor(o.pyramid_scale);
    d.set_slide_window_step(o.step, o.step);
    d.set_score_thresh(o.score_threshold);
    let (w, h) = frame.dims();
    d.set_max_face_size(w.min(h) as u32);
    let data = rustface::ImageData::new(frame.data(), w as u32, h as u32);
    d.detect(&data)
        .iter()
        .map(|f| {
            let b = f.bbox();
            let (x0, y0) = (b.x().max(0), b.y().max(0));
            let x1 = (b.x() + b.width() as i32).min(w as i32);
            let y1 = (b.y() + b.height() as i32).min(h as i32);
            FaceBox {
                x: x0 as u32,
                y: y0 as u32,
                width: (x1 - x0) as u32,
                height: (y1 - y0) as u32,
                score: f.score() as f32,
            }
        })
        .collect()
}

#[test]
fn our_cascade_gives_rustfaces_boxes_and_scores() {
    // Enlarged scenes (faces of 40-100 px) and the bundled Yale frames: our evaluator of the
    // SeetaFace model against the rustface port, window 40 px on both sides.
    let mut frames: Vec<PathBuf> = (1..=3)
        .map(|k| scenes().join(format!("scene{k:02}.jpg")))
        .collect();
    let faces = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/faces/yale"
    ));
    frames.push(faces.join("subject02.normal.png"));
    frames.push(faces.join("subject05.leftlight.png"));
    let mut ours = FaceDetector::new(DetectOptions {
        min_face: 40,
        ..DetectOptions::default()
    })
    .unwrap();
    let mut total = 0;
    for path in &frames {
        let frame = enlarged(path);
        let mut mine = ours.detect(&frame).unwrap();
        let theirs = rustface_faces(&frame);
        assert_eq!(mine.len(), theirs.len(), "{path:?}: {mine:?} vs {theirs:?}");
        for t in &theirs {
            let k = mine.iter().position(|m| {
                m.x.abs_diff(t.x) <= 1
                    && m.y.abs_diff(t.y) <= 1
                    && m.width.abs_diff(t.width) <= 1
                    && m.height.abs_diff(t.height) <= 1
                    && (m.score - t.score).abs() <= 1e-3 * t.score.abs().max(1.0)
            });
            let Some(k) = k else {
                panic!("{path:?}: rustface's {t:?} not among ours {mine:?}");
            };
            mine.swap_remove(k);
            total += 1;
        }
    }
    assert!(total >= 15, "only {total} faces compared");
}

#[test]
#[ignore = "the full Yale set (../shared/data/yalefaces, 164 frames)"]
fn default_detection_finds_every_yale_face() {
    let dir = crate::shared::shared_data("yalefaces");
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    frames.sort();
    assert_eq!(frames.len(), 164, "Yale frames in {}", dir.display());
    let mut detector = FaceDetector::new(DetectOptions::default()).unwrap();
    let missed: Vec<&PathBuf> = frames
        .iter()
        .filter(|p| {
            let frame = read_grey(p, &Limits::default()).unwrap();
            detector.detect(&frame).unwrap().is_empty()
        })
        .collect();
    assert!(missed.is_empty(), "no face found in {missed:?}");
}
