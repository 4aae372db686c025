//! `wavegate obstacles`: the robot's clearance, distance matrix, polar scan and joystick force
//! from the wavelet edges of one image or a sequence, with an optional picture of the field.

use std::io::Write;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};

use super::floor_args::FloorArgs;
use super::footprint::FootprintArgs;
use wavegate::imageio::{Limits, read_grey};
use wavegate::robot::ObstacleMaskOptions;
use wavegate::robot::RobotOptions;
use wavegate::robot::render;
use wavegate::robot::{Combine, ForceLaw, ForceOptions};
use wavegate::robot::{ForceFilter, SmoothingOptions};
use wavegate::robot::{ForceSample, HapticDatagram};
use wavegate::robot::{ObstacleReading, ObstacleStep, ObstacleStepOptions, ObstacleWorkspace};

/// The force laws, as spelled on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LawArg {
    /// Khatib's repulsive potential: k (1/d - 1/d0) / d².
    Khatib,
    /// Saturating linear ramp: k (d0 - d).
    Ramp,
}

/// Which obstacles push, as spelled on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CombineArg {
    /// The nearest obstacle only (its direction jumps where two are equally near).
    Nearest,
    /// Every scan sector's repulsion, weighted by its angular width (continuous; capped at
    /// the maximum).
    Sectors,
}

/// Arguments of `wavegate obstacles`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Obstacles are the wavelet detector's binary edges (boundary preset: Haar, \
    levels 2-4, thinned, automatic hysteresis) whose strength is at least --min-strength and \
    whose 8-connected chain has at least --min-length pixels. Their exact Euclidean distance \
    transform gives: the clearance (distance from the footprint to the nearest obstacle, 0 on \
    contact), the nearest obstacle point and the unit vector away from it, the distances of \
    --points control points spaced along the footprint's outline (the distance matrix), and \
    a polar scan of --sectors sectors around the footprint's centre, shaped like a ROS \
    LaserScan (angle_min -π; a range is +inf, written null in JSON, when its sector sees no \
    obstacle: REP 117's no return).\n\n\
    Axes: with --heading DEG the scan, `away` and the force are in the robot's base frame \
    (REP 103: x forward, y left, angles counter-clockwise from forward) and \"axes\" is \
    \"base\"; without it they are in the image's axes (x right, y down, angles from +x \
    towards +y, that is clockwise on the screen: \"image\") or the floor's (\"floor\"). \
    Points (nearest, the footprint) are always grid coordinates.\n\n\
    Units: without --homography, coordinates and distances are image pixels. With \
    --homography FILE (nine numbers, a row-major 3x3 image-to-floor matrix in metres, for \
    example from OpenCV's findHomography) and --cell M, the obstacles are mapped onto a \
    bird's-eye floor grid of M-metre cells, the footprint is given in floor metres, and every \
    distance is in metres. The grid covers the image's floor footprint, or --floor-rect \
    (needed when the horizon is in view; it may hold the robot outside the view). Pixels on \
    or above the horizon are clipped (the side of the floor is decided at --floor-pixel, the \
    bottom centre by default); with a perspective homography only the lowest obstacle pixel \
    of each image column is projected (--ground-contact: where the obstacle meets the \
    floor; a table's top edge would be projected beyond its foot).\n\n\
    Force: magnitude clamp(law(d) - dead zone, 0, max) for clearance d below --d0 (0 beyond); \
    --combine sectors (the default) sums it over the sectors along their bearings, each \
    weighted by its angular width (continuous as the robot moves; K does not change it), \
    --combine nearest points away from the nearest obstacle only. At contact the force is \
    full scale, away from the obstacle. --gain defaults to the gain reaching full scale at \
    d0/4.\n\n\
    --json prints {\"clearance\", \"units\", \"collision\", \"nearest\", \"away\", \"axes\", \
    \"distances\", \"scan\", \"force\", \"mask\"}. With --frames, one JSON line per frame \
    ({\"frame\", \"path\", \"t\", \"force\", \"raw\", \"clearance\", \"units\"}) with the force \
    smoothed over frames (One-Euro filter; the full force at once, a smoothed fall) on the \
    frames' times at --fps; --udp also sends {\"frame\", \"t\", \"fx\", \"fy\", \"magnitude\", \
    \"axes\"} as one UDP datagram per frame.\n\n\
    -o writes the distance field as a colour map (red near, blue at d0 and beyond) with \
    obstacles in white, the footprint in magenta, the sector rays in green and the force as \
    a cyan arrow (on the floor grid with --homography)."
)]
pub struct Args {
    /// Input image (any PNG, JPEG, PGM/PPM, BMP, GIF or TIFF file); `-` reads one image from stdin.
    #[arg(required_unless_present = "frames", conflicts_with = "frames")]
    pub image: Option<PathBuf>,

    /// A sequence instead: a directory (its image files in name order) or image files.
    #[arg(long, value_name = "DIR|FILES", num_args = 1..)]
    pub frames: Vec<PathBuf>,

    /// The robot: --robot, --footprint, --heading.
    #[command(flatten)]
    pub robot: FootprintArgs,

    /// Sectors of the polar scan.
    #[arg(
        long,
        value_name = "K",
        default_value = "16",
        allow_hyphen_values = true
    )]
    pub sectors: i64,

    /// Control points on the footprint's outline (the distance matrix).
    #[arg(
        long,
        value_name = "N",
        default_value = "16",
        allow_hyphen_values = true
    )]
    pub points: i64,

    /// The floor map: --homography, --cell, --floor-rect, --floor-pixel, --ground-contact.
    #[command(flatten)]
    pub floor: FloorArgs,

    /// Write the picture of the distance field (single image only).
    #[arg(short, long, value_name = "FIELD.png", conflicts_with = "frames")]
    pub output: Option<PathBuf>,

    /// Also send each frame's smoothed force as one JSON datagram to this address.
    #[arg(long, value_name = "HOST:PORT", requires = "frames")]
    pub udp: Option<String>,

    /// Frame rate of the sequence (for the smoothing), frames per second.
    #[arg(
        long,
        value_name = "FPS",
        default_value = "30",
        allow_hyphen_values = true
    )]
    pub fps: f64,

    /// Force law.
    #[arg(long, value_enum, default_value_t = LawArg::Khatib)]
    pub law: LawArg,

    /// Which obstacles push.
    #[arg(long, value_enum, default_value_t = CombineArg::Sectors)]
    pub combine: CombineArg,

    /// Influence distance d0: no force at or beyond it [default: 100 px, or 1 m]
    #[arg(long, value_name = "D", allow_hyphen_values = true)]
    pub d0: Option<f32>,

    /// Gain k of the law [default: the gain that reaches full scale at d0/4]
    #[arg(long, value_name = "K", allow_hyphen_values = true)]
    pub gain: Option<f32>,

    /// Full-scale (largest) force magnitude.
    #[arg(
        long,
        value_name = "F",
        default_value = "1",
        allow_hyphen_values = true
    )]
    pub max_force: f32,

    /// Dead zone subtracted from the law's magnitude.
    #[arg(
        long,
        value_name = "Z",
        default_value = "0.01",
        allow_hyphen_values = true
    )]
    pub dead_zone: f32,

    /// Weakest edge strength (grey levels) that counts as an obstacle.
    #[arg(
        long,
        value_name = "S",
        default_value = "16",
        allow_hyphen_values = true
    )]
    pub min_strength: f32,

    /// Shortest 8-connected edge chain (pixels) that counts as an obstacle.
    #[arg(
        long,
        value_name = "N",
        default_value = "12",
        allow_hyphen_values = true
    )]
    pub min_length: i64,
}

/// A count option: at least 1.
fn count(flag: &str, v: i64) -> anyhow::Result<usize> {
    if v < 1 {
        bail!("{flag} {v}: expected a whole number of at least 1");
    }
    usize::try_from(v).with_context(|| format!("{flag} {v}: too large"))
}

/// Validated settings of the step (the footprint's units are decided by the floor map).
fn step_options(args: &Args, metric: bool) -> anyhow::Result<ObstacleStepOptions> {
    let d0 = args.d0.unwrap_or(if metric { 1.0 } else { 100.0 });
    if !(d0.is_finite() && d0 > 0.0) {
        bail!("--d0 {d0}: expected a positive influence distance");
    }
    let law = match args.law {
        LawArg::Khatib => ForceLaw::Khatib,
        LawArg::Ramp => ForceLaw::Ramp,
    };
    let mut force = ForceOptions::for_influence(law, d0);
    force.max = args.max_force;
    force.dead_zone = args.dead_zone;
    force.combine = match args.combine {
        CombineArg::Nearest => Combine::Nearest,
        CombineArg::Sectors => Combine::Sectors,
    };
    force.gain = args
        .gain
        .unwrap_or_else(|| force.gain_saturating_at(0.25 * d0));
    let mask = ObstacleMaskOptions {
        min_strength: args.min_strength,
        min_length: count("--min-length", args.min_length)?,
        ..Default::default()
    };
    Ok(ObstacleStepOptions {
        mask,
        robot: RobotOptions {
            control_points: count("--points", args.points)?,
            sectors: count("--sectors", args.sectors)?,
            heading: args.robot.heading()?,
        },
        force,
    })
}

/// The frames of `--frames`: a directory's image files in name order, or the files given.
fn frame_files(inputs: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .with_context(|| format!("{}: cannot list the directory", input.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| wavegate::imageio::has_image_extension(p))
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("{}: no image files in the directory", input.display());
            }
            files.extend(found);
        } else {
            files.push(input.clone());
        }
    }
    Ok(files)
}

/// Prepares the step for frames of `width × height`.
fn prepare(args: &Args, width: usize, height: usize) -> anyhow::Result<ObstacleStep> {
    let floor = match args.floor.spec()? {
        Some(spec) => Some(spec.map(width, height)?),
        None => None,
    };
    let options = step_options(args, floor.is_some())?;
    Ok(ObstacleStep::new(
        &args.robot.footprint()?,
        width,
        height,
        floor,
        &options,
    )?)
}

/// The checks of the options that need no image, so that bad values fail fast.
pub(super) fn check(args: &Args, json: bool) -> anyhow::Result<()> {
    if let Some(out) = &args.output {
        super::picture::check_output(out, json)?;
    }
    args.robot.footprint()?;
    step_options(args, args.floor.homography.is_some())?;
    args.floor.check()?;
    if !(args.fps.is_finite() && args.fps > 0.0) {
        bail!("--fps {}: expected a positive frame rate", args.fps);
    }
    Ok(())
}

/// Runs `wavegate obstacles`.
pub fn run(args: Args, json: bool) -> anyhow::Result<ExitCode> {
    match &args.image {
        Some(image) => single(&args, image, json),
        None => sequence(&args),
    }
}

fn single(args: &Args, image: &Path, json: bool) -> anyhow::Result<ExitCode> {
    let grey = super::input::read_grey_input(image, &Limits::default())?;
    let step = prepare(args, grey.width(), grey.height())?;
    let (mut ws, mut reading) = (ObstacleWorkspace::new(), ObstacleReading::new());
    step.from_frame_into(&grey, &mut ws, &mut reading)?;
    if let Some(path) = &args.output {
        let cell = step.robot().frame().cell;
        let force = &step.options().force;
        let picture = render(
            step.robot(),
            ws.field(),
            ws.grid_mask(&step),
            &reading,
            force.influence / cell,
            force.max,
        );
        super::picture::write_rgb(&picture, path)?;
        if super::picture::on_stdout(path) {
            return Ok(ExitCode::SUCCESS);
        }
    }
    let text = if json {
        serde_json::to_string(&reading)?
    } else {
        describe(&reading, &step, args.output.as_deref())
    };
    let mut stdout = std::io::stdout().lock();
    match writeln!(stdout, "{text}") {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        other => other.context("cannot write to stdout")?,
    }
    Ok(ExitCode::SUCCESS)
}

/// The human-readable report of one image.
fn describe(r: &ObstacleReading, step: &ObstacleStep, picture: Option<&Path>) -> String {
    let u = r.report.units.symbol();
    let opt = |v: Option<f32>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    let range = |v: f32| opt(v.is_finite().then_some(v));
    let axes = match r.report.axes {
        wavegate::robot::Axes::Base => "base frame: x forward, y left",
        wavegate::robot::Axes::Image => "image axes: x right, y down",
        wavegate::robot::Axes::Floor => "floor axes: X, Y",
    };
    let mut s = String::new();
    match (r.report.clearance, r.report.nearest) {
        (Some(c), Some(n)) => {
            s += &format!(
                "clearance {c:.2} {u}, nearest obstacle at ({:.2}, {:.2})",
                n.x, n.y
            );
            if let Some(a) = r.report.away {
                s += &format!(", away ({}, {})", fixed(a.x, 3), fixed(a.y, 3));
            }
            if r.report.collision {
                s += " (collision)";
            }
        }
        _ => s += "no obstacle in view",
    }
    s += &format!(
        "\nforce ({}, {}) in the {axes}, magnitude {} of {} (d0 {} {u})",
        fixed(r.force.fx, 4),
        fixed(r.force.fy, 4),
        fixed(r.force.magnitude, 4),
        step.options().force.max,
        step.options().force.influence
    );
    let d: Vec<String> = r.report.distances.iter().map(|&v| opt(v)).collect();
    s += &format!(
        "\ndistances of {} control points ({u}): {}",
        d.len(),
        d.join(" ")
    );
    let scan: Vec<String> = r.report.scan.ranges.iter().map(|&v| range(v)).collect();
    s += &format!(
        "\nscan of {} sectors from {:.1}° every {:.1}° ({axes}; {u}, - = no return): {}",
        scan.len(),
        r.report.scan.angle_min.to_degrees(),
        r.report.scan.angle_increment.to_degrees(),
        scan.join(" ")
    );
    s += &format!(
        "\nobstacle pixels {} of {} edge pixels",
        r.mask.obstacle_pixels, r.mask.edge_pixels
    );
    if let Some(p) = picture {
        s += &format!("\nwrote {}", p.display());
    }
    s
}

/// `v` with `digits` decimals, a value that rounds to zero written without a sign.
fn fixed(v: f32, digits: usize) -> String {
    let text = format!("{v:.digits$}");
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_string()
    } else {
        text
    }
}

/// The sequence: one JSON line per frame with the smoothed force, and the datagrams.
fn sequence(args: &Args) -> anyhow::Result<ExitCode> {
    let files = frame_files(&args.frames)?;
    let udp = match &args.udp {
        Some(addr) => Some(open_udp(addr)?),
        None => None,
    };
    let mut filter = ForceFilter::new(&SmoothingOptions::default())?;
    let (mut ws, mut reading) = (ObstacleWorkspace::new(), ObstacleReading::new());
    let mut step: Option<(ObstacleStep, (usize, usize))> = None;
    let mut stdout = std::io::stdout().lock();
    for (i, path) in files.iter().enumerate() {
        let grey = read_grey(path, &Limits::default())?;
        if step.is_none() {
            step = Some((prepare(args, grey.width(), grey.height())?, grey.dims()));
        }
        let Some((step, dims)) = &step else {
            unreachable!("the step was prepared just above")
        };
        if grey.dims() != *dims {
            bail!(
                "{}: frame is {}x{}, expected {}x{} like the first frame",
                path.display(),
                grey.width(),
                grey.height(),
                dims.0,
                dims.1
            );
        }
        step.from_frame_into(&grey, &mut ws, &mut reading)?;
        // The frame's timestamp: its number over the frame rate (files carry no clock).
        let t = i as f64 / args.fps;
        let smoothed = filter.update_at(reading.force, t)?;
        let sample = ForceSample {
            frame: i,
            path: path.clone(),
            t,
            force: smoothed,
            raw: reading.force,
            clearance: reading.report.clearance,
            units: reading.report.units,
        };
        if let Some((socket, to)) = &udp {
            let datagram = serde_json::to_vec(&HapticDatagram::of(&sample))?;
            socket
                .send_to(&datagram, to)
                .with_context(|| format!("--udp {to}: cannot send the force datagram"))?;
        }
        match writeln!(stdout, "{}", serde_json::to_string(&sample)?) {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => break,
            other => other.context("cannot write to stdout")?,
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// An unconnected UDP socket and the resolved client address.
fn open_udp(addr: &str) -> anyhow::Result<(UdpSocket, SocketAddr)> {
    let to = addr
        .to_socket_addrs()
        .with_context(|| format!("--udp {addr:?}: expected HOST:PORT"))?
        .next()
        .with_context(|| format!("--udp {addr:?}: the host has no address"))?;
    let local = if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
    let socket = UdpSocket::bind(local)
        .with_context(|| format!("--udp {addr}: cannot open a UDP socket"))?;
    Ok((socket, to))
}
