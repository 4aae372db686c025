//! clap definitions and dispatch; one file per command.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod bench_detect;
mod bench_edges;
mod bench_match;
mod bench_robot;
mod detect;
mod edges;
mod enroll;
mod eval_edges;
mod eval_faces;
mod fit_boundary;
mod floor_args;
mod footprint;
mod gallery_cmd;
mod hri;
#[cfg(feature = "ros2")]
mod hri_ros2;
mod identify;
mod input;
mod key;
mod lines;
mod obstacles;
pub mod out;
mod picture;
mod predict;
mod progress;
mod replay;
mod ros2;
mod station;
mod teleop;
mod verify;
mod wavelet;

/// wavegate: face verification for security checkpoints, built on a fast lifting-wavelet
/// edge detector.
///
/// Exit codes: 0 success (or accepted / identified), 1 rejected / unknown, 2 error.
#[derive(Debug, Parser)]
#[command(name = "wavegate", version, about, long_about = None)]
pub struct Cli {
    /// Print machine-readable JSON on stdout (errors too, as {"error": "..."}).
    #[arg(long, global = true)]
    pub json: bool,

    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Check a claimed identity against the gallery (exit 0 accepted, 1 rejected, 2 error).
    Verify(verify::Args),
    /// Find who is in the image among enrolled staff (exit 0 identified, 1 unknown).
    Identify(identify::Args),
    /// Enrol staff into a gallery (refits the model and recalibrates the threshold).
    Enroll(enroll::Args),
    /// Inspect and maintain a gallery: list, show, remove, check, refit.
    Gallery(gallery_cmd::Args),
    /// Make gallery keys: `key new -o FILE` writes a random key readable only by you.
    Key(key::Args),
    /// Find faces in a whole frame and print (and optionally draw) their boxes.
    Detect(detect::Args),
    /// Draw the characteristic lines of a face over it.
    Lines(lines::Args),
    /// Write the edge map of an image as an 8-bit grey PNG.
    Edges(edges::Args),
    /// Write the wavelet decomposition of an image as the classic mosaic picture.
    Wavelet(wavelet::Args),
    /// Robot clearance, distance matrix, polar scan and joystick force from the edges.
    Obstacles(obstacles::Args),
    /// The human-robot interaction loop: who stands in front, clearance and force, per frame.
    Hri(hri::Args),
    /// The operator's station: the robot's live video, obstacles, force and identity in a
    /// browser page at --http; the operator's commands back to the robot; --record FILE.mcap.
    Station(station::Args),
    /// Play a station's recording (MCAP) back into the operator's page.
    Replay(replay::Args),
    /// Predict each frame of a sequence from the ones before it and score every predictor.
    Predict(predict::Args),
    /// The teleoperation video link: send, relay (lossy) and view (concealing) RTP video.
    #[command(subcommand)]
    Teleop(teleop::Command),
    /// Measure accuracy on real datasets (BSDS500 edges, AT&T / Yale faces).
    #[command(subcommand)]
    Eval(EvalCommand),
    /// Time detectors and transforms (single thread, decoding excluded).
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// BSDS500 boundary benchmark: ODS, OIS and AP per detector.
    Edges(eval_edges::Args),
    /// Face recognition protocols: att-5-5, att-open, loo, split:K.
    Faces(eval_faces::Args),
    /// Fit the colour boundary detector's logistic model on a BSDS500 split (train).
    FitBoundary(fit_boundary::Args),
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Time every edge detector and wavelet transform on one image.
    Edges(bench_edges::Args),
    /// Time the distance transform, the obstacle step and the force (single thread).
    Robot(bench_robot::Args),
    /// Time exact 1:N search (scan and k-d tree) at several gallery sizes.
    Match(bench_match::Args),
    /// Time face detection per frame, against rustface in the same run (single thread).
    Detect(bench_detect::Args),
}

/// Runs the parsed command after [`check`]; `Err` means exit code 2.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    check(&cli)?;
    let json = cli.json;
    match cli.command {
        Command::Verify(a) => verify::run(a, json),
        Command::Identify(a) => identify::run(a, json),
        Command::Enroll(a) => enroll::run(a, json),
        Command::Gallery(a) => gallery_cmd::run(a, json),
        Command::Key(a) => key::run(a, json),
        Command::Detect(a) => detect::run(a, json),
        Command::Lines(a) => lines::run(a, json),
        Command::Edges(a) => edges::run(a, json),
        Command::Wavelet(a) => wavelet::run(a, json),
        Command::Teleop(c) => teleop::run(c, json),
        Command::Predict(a) => predict::run(a, json),
        Command::Eval(EvalCommand::Edges(a)) => eval_edges::run(a, json),
        Command::Eval(EvalCommand::Faces(a)) => eval_faces::run(a, json),
        Command::Eval(EvalCommand::FitBoundary(a)) => fit_boundary::run(a, json),
        Command::Bench(BenchCommand::Edges(a)) => bench_edges::run(a, json),
        Command::Bench(BenchCommand::Robot(a)) => bench_robot::run(a, json),
        Command::Obstacles(a) => obstacles::run(a, json),
        Command::Bench(BenchCommand::Match(a)) => bench_match::run(a, json),
        Command::Bench(BenchCommand::Detect(a)) => bench_detect::run(a, json),
        Command::Hri(a) => hri::run(a, json),
        Command::Station(a) => station::run(a, json),
        Command::Replay(a) => replay::run(a, json),
    }
}

/// The argument checks that need no file, socket or gallery: a bad value fails here, before
/// any I/O, with the same message as when the command itself meets it. [`run`] calls it
/// first; the `cli_args` fuzz target drives it after clap.
pub fn check(cli: &Cli) -> anyhow::Result<()> {
    match &cli.command {
        Command::Verify(a) => {
            wavegate::StaffId::new(a.claim.as_str())?;
        }
        Command::Obstacles(a) => obstacles::check(a, cli.json)?,
        Command::Hri(a) => {
            hri::check(a)?;
        }
        Command::Station(a) => station::check(a)?,
        _ => {}
    }
    Ok(())
}

/// The JSON document printed on stdout for every error under `--json`.
#[derive(Debug, serde::Serialize)]
pub struct ErrorOutput {
    /// The error, one line.
    pub error: String,
}

/// clap's error as one line: its first line without the "error: " prefix, plus the
/// tip about `--` or a similar flag when clap gives one.
pub fn one_line_clap_error(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"));
    let first = lines.next().unwrap_or("invalid arguments");
    let mut out = first.strip_prefix("error: ").unwrap_or(first).to_string();
    let rest: Vec<&str> = lines.collect();
    if out.ends_with(':') && !rest.is_empty() {
        // "the following required arguments were not provided:" and its list.
        out.push(' ');
        out.push_str(&rest.join(", "));
    } else if let Some(t) = rest.iter().find_map(|l| l.strip_prefix("tip: ")) {
        out.push_str(&format!(" ({t})"));
    }
    out
}
