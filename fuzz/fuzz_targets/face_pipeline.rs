//! Fuzzes the face pipeline on hostile pixels and sizes: a small grey image from the fuzzed
//! bytes (first two bytes: width and height, 1-128 px) goes through detection, alignment,
//! illumination normalisation and the feature vector, as a frame and as a crop.
#![no_main]

use std::cell::RefCell;

use libfuzzer_sys::fuzz_target;
use wavegate::face::{Acquisition, DetectOptions, FacePipeline, PipelineOptions, features};
use wavegate::plane::Plane;

thread_local! {
    static PIPELINE: RefCell<Option<FacePipeline>> = const { RefCell::new(None) };
}

fuzz_target!(|data: &[u8]| {
    let [w, h, pixels @ ..] = data else {
        return;
    };
    let (w, h) = (usize::from(w % 128) + 1, usize::from(h % 128) + 1);
    if pixels.is_empty() {
        return;
    }
    let plane = Plane::from_fn(w, h, |x, y| pixels[(y * w + x) % pixels.len()]);
    PIPELINE.with(|p| {
        let mut p = p.borrow_mut();
        let pipeline = p.get_or_insert_with(|| {
            let options = PipelineOptions {
                detect: DetectOptions {
                    min_face: 24,
                    ..DetectOptions::default()
                },
                ..PipelineOptions::default()
            };
            FacePipeline::new(options).expect("default pipeline options are valid")
        });
        for mode in [Acquisition::Frame, Acquisition::Cropped] {
            if let Ok(Some(face)) = pipeline.normalise(&plane, mode) {
                let v = features(&face);
                assert!(v.iter().all(|x| x.is_finite()), "non-finite feature");
            }
        }
    });
});
