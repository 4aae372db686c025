//! `Hri::step`: allocations per warmed-up frame, a documented constant per path. Measured
//! (2026-12-18): 3 on a predicted frame (the reported person's id and name, the vote
//! tally), 12 on a frame without a face (the checkpoint's outcome: hashes, source, the
//! detector's candidate list), 135 with a face (alignment, normalisation and the template of
//! the face pipeline). The bounds leave about 20% for work that another thread may steal.

use std::path::Path;

use wavegate::gallery::{
    AcquisitionMode, AuditLog, AuditPolicy, Checkpoint, CheckpointOptions, EnrolOptions, Gallery,
    Key, PersonEnrolment, Prepared, enrol, prepare_image,
};
use wavegate::hri::{FrameInfo, Hri, HriOptions};
use wavegate::imageio::{Limits, read_grey};
use wavegate::robot::{Footprint, Point};
use wavegate::teleop::FrameKind;
use wavegate::{Plane, StaffId};

use crate::allocations_in;

const W: usize = 640;
const H: usize = 480;

fn yale(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/faces/yale/{name}.png"))
}

fn hri(dir: &Path) -> Hri {
    let key = Key::from_bytes(b"wavegate-demo-key-not-a-secret-0123456789").unwrap();
    let mut pipeline = wavegate::face::FacePipeline::new(Default::default()).unwrap();
    let mut people = Vec::new();
    for (id, file) in [
        ("yale02", "subject02.normal"),
        ("yale05", "subject05.leftlight"),
    ] {
        let limits = Limits::default();
        let prepared = prepare_image(&mut pipeline, &yale(file), AcquisitionMode::Frame, &limits);
        let Ok(Prepared::Accepted(image)) = prepared else {
            panic!("no face in the bundled Yale frame {file}");
        };
        people.push(PersonEnrolment {
            id: StaffId::new(id).unwrap(),
            name: None,
            role: None,
            images: vec![image],
        });
    }
    let root = dir.join("staff");
    enrol(
        &root,
        &key,
        AcquisitionMode::Frame,
        people,
        &EnrolOptions::default(),
    )
    .unwrap();
    let options = CheckpointOptions {
        audit_log: AuditLog::File(dir.join("audit.log")),
        audit_policy: AuditPolicy::ChangesOnly,
        ..Default::default()
    };
    let checkpoint = Checkpoint::new(Gallery::open(&root, &key).unwrap(), options).unwrap();
    let robot = Footprint::Circle {
        centre: Point::new(80.0, 440.0),
        radius: 20.0,
    };
    Hri::new(checkpoint, &robot, W, H, &HriOptions::default()).unwrap()
}

/// Steps 100 frames after 10 of warm-up; returns the allocations of the 100.
fn count(hri: &mut Hri, frame: &Plane<u8>, kind: FrameKind) -> u64 {
    let info = |k| FrameInfo {
        kind,
        ..FrameInfo::recorded(k, 30.0)
    };
    for k in 0..10 {
        hri.step(frame, info(k)).unwrap();
    }
    allocations_in(|| {
        for k in 10..110 {
            std::hint::black_box(hri.step(frame, info(k)).unwrap());
        }
    })
}

#[test]
fn hri_step_allocations_per_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let mut hri = hri(tmp.path());
    let face = read_grey(yale("subject02.normal"), &Limits::default()).unwrap();
    let mut frame = Plane::from_fn(W, H, |x, y| if y >= 380 && x >= 130 { 255 } else { 40 });
    for y in 0..face.height() {
        for x in 0..face.width() {
            frame.set(200 + x, y, face.get(x, y));
        }
    }
    let blank = Plane::from_fn(W, H, |x, y| if y >= 380 && x >= 130 { 255 } else { 40 });
    let no_face = count(&mut hri, &blank, FrameKind::Real);
    let with_face = count(&mut hri, &frame, FrameKind::Real);
    let predicted = count(&mut hri, &frame, FrameKind::Predicted);
    eprintln!(
        "hri step, allocations in 100 frames: {no_face} without a face, {with_face} with one, \
         {predicted} predicted"
    );
    // A predicted frame runs only the force; what it allocates is the person it reports
    // (the smoothed answer's id and name, and the vote tally).
    assert!(
        predicted <= 3 * 100,
        "{predicted} allocations in 100 predicted frames"
    );
    assert!(
        no_face <= 15 * 100,
        "{no_face} allocations in 100 frames without a face"
    );
    assert!(
        with_face <= 160 * 100,
        "{with_face} allocations in 100 frames with a face"
    );
}
