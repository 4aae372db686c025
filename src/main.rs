//! The `wavegate` command line: checkpoint verification, gallery enrollment, edges and benchmarks.

mod cli;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;
use clap::error::ErrorKind;

use cli::out::{errln, outln};

/// Whether `--json` is anywhere on the command line (before `--`), so that even an
/// argument error is reported as JSON.
fn json_requested() -> bool {
    std::env::args_os()
        .skip(1)
        .take_while(|a| a != "--")
        .any(|a| a == "--json")
}

/// Prints `message` as the error document on stdout (JSON) or one line on stderr.
fn report_error(json: bool, message: &str) {
    if json && !cli::out::stdout_failed() {
        let doc = cli::ErrorOutput {
            error: message.to_string(),
        };
        let printed = (|| -> anyhow::Result<()> {
            outln!("{}", serde_json::to_string(&doc)?);
            cli::out::finish()?;
            Ok(())
        })();
        if printed.is_err() {
            errln!("wavegate: error: {message}");
        }
    } else {
        errln!("wavegate: error: {message}");
    }
}

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) => {
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let text = e.render().to_string();
                let printed =
                    write!(cli::out::stdout(), "{text}").and_then(|()| cli::out::finish());
                return match printed {
                    Ok(()) => ExitCode::SUCCESS,
                    Err(err) => {
                        errln!("wavegate: error: {err}");
                        ExitCode::from(2)
                    }
                };
            }
            if json_requested() {
                report_error(true, &cli::one_line_clap_error(&e));
                return ExitCode::from(2);
            }
            // clap's own text (with usage and the "--help" hint); stderr failures ignored.
            let _ = e.print();
            return ExitCode::from(2);
        }
    };
    let json = args.json;
    let result = cli::run(args).and_then(|code| {
        cli::out::finish()?;
        Ok(code)
    });
    match result {
        Ok(code) => code,
        Err(err) => {
            report_error(json, &format!("{err:#}"));
            ExitCode::from(2)
        }
    }
}
