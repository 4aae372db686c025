//! Fuzzes what `hri --ros2` does with a camera sample from the network: the CDR decoding of
//! a `sensor_msgs/Image` (either byte order, any length fields) and its conversion to grey,
//! which must refuse what does not add up rather than panic or allocate what the sample
//! only claims.
#![no_main]

use libfuzzer_sys::fuzz_target;
use wavegate::ros2::cdr::decode;
use wavegate::ros2::image::grey;
use wavegate::ros2::msg::Image;

fuzz_target!(|data: &[u8]| {
    if let Ok(image) = decode::<Image>(data) {
        match grey(&image) {
            Ok(plane) => {
                assert_eq!(plane.width() as u32, image.width);
                assert_eq!(plane.height() as u32, image.height);
            }
            Err(refusal) => assert!(!refusal.to_string().contains('\n')),
        }
    }
});
