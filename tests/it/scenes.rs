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
