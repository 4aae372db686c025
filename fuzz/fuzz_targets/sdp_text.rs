//! Fuzzes the session description parser (`teleop::sdp::parse`, what `teleop view --sdp`
//! reads) with untrusted text: any input must give a description or a typed error, never
//! a panic; a description it accepts must write out and parse back to itself.
#![no_main]

use libfuzzer_sys::fuzz_target;
use wavegate::teleop::sdp::parse;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(sdp) = parse(text) {
        assert_eq!(parse(&sdp.to_text()).ok(), Some(sdp));
    }
});
