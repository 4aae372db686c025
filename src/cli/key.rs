//! `wavegate key new`: writes a new random gallery key to a file only its owner can read.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Subcommand;
use wavegate::gallery::{GENERATED_KEY_BYTES, Key};

use super::out::outln;

/// Arguments of `wavegate key`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    pub command: KeyCommand,
}

/// The key subcommands.
#[derive(Debug, Subcommand)]
pub enum KeyCommand {
    /// Write a new random key (32 random bytes as 64 hex digits) to FILE, mode 0600; an
    /// existing file is never overwritten. Use it with --key-file FILE.
    New {
        /// The key file to create.
        #[arg(short, long, value_name = "FILE")]
        output: PathBuf,
    },
}

#[derive(serde::Serialize)]
struct KeyOutput {
    schema_version: u32,
    wrote: PathBuf,
    key_id: String,
    random_bytes: usize,
}

pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    let KeyCommand::New { output } = args.command;
    let text = Key::generate()?;
    let key = Key::from_bytes(text.as_bytes())?;
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.mode(0o600);
    }
    let io = |e: std::io::Error| wavegate::Error::io(&output, e);
    let mut file = options.open(&output).map_err(io)?;
    file.write_all(text.as_bytes()).map_err(io)?;
    file.write_all(b"\n").map_err(io)?;
    file.sync_all().map_err(io)?;
    if json {
        let doc = KeyOutput {
            schema_version: wavegate::SCHEMA_VERSION,
            wrote: output,
            key_id: key.key_id(),
            random_bytes: GENERATED_KEY_BYTES,
        };
        outln!("{}", serde_json::to_string(&doc)?);
    } else {
        outln!(
            "wrote {} (mode 0600, key id {}); use it with --key-file",
            output.display(),
            key.key_id()
        );
    }
    Ok(ExitCode::SUCCESS)
}
