//! Fuzzes the command line's argument-to-configuration step: the input is split into
//! arguments at NUL bytes and parsed by the binary's own clap definitions (every value
//! parser: loss percentages, frame sizes, number lists, ranges, enums), then the checks that
//! need no file, socket or gallery (`cli::check`), and every error is rendered as the
//! one-line message `--json` prints. Nothing is run: no file is read or written.
#![no_main]

// The binary's command-line module, compiled into this target as `main.rs` does.
#[path = "../../src/cli/mod.rs"]
#[allow(dead_code, unused_imports)]
mod cli;

use clap::Parser;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let args = std::iter::once("wavegate").chain(text.split('\0').take(32));
    match cli::Cli::try_parse_from(args) {
        Ok(parsed) => {
            if let Err(e) = cli::check(&parsed) {
                let line = format!("{e:#}");
                assert!(!line.contains('\n'), "a multi-line error: {line:?}");
            }
        }
        Err(e) => {
            let line = cli::one_line_clap_error(&e);
            assert!(!line.is_empty());
        }
    }
});
