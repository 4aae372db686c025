//! Fuzzes image decoding with limits (PGM/PNM, PNG, JPEG, BMP, GIF, TIFF by their magic
//! bytes) through the two public doors, bytes and a stream: an error is fine, a panic, a
//! hang or an allocation past the limits is not.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use wavegate::imageio::{Limits, decode_grey, read_grey_from_reader};

/// Small limits so that a hostile header cannot make one run allocate much.
const LIMITS: Limits = Limits {
    max_width: 4096,
    max_height: 4096,
    max_decoded_bytes: 32 << 20,
    max_file_bytes: 1 << 20,
};

fuzz_target!(|data: &[u8]| {
    if let Ok(plane) = decode_grey(data, Path::new("fuzz.img"), &LIMITS) {
        assert!(plane.width() as u32 <= LIMITS.max_width.max(LIMITS.max_height));
        assert!(plane.height() as u32 <= LIMITS.max_width.max(LIMITS.max_height));
    }
    let _ = read_grey_from_reader(data, "<stdin>", &LIMITS);
});
