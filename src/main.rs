//! The `wavegate` command line: checkpoint verification, gallery enrollment, edges and benchmarks.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    let json = args.json;
    match cli::run(args) {
        Ok(code) => code,
        Err(err) => {
            let message = format!("{err:#}");
            if json {
                println!("{}", serde_json::json!({ "error": message }));
            } else {
                eprintln!("wavegate: error: {message}");
            }
            ExitCode::from(2)
        }
    }
}
