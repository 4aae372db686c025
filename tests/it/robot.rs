//! The robot half end to end: known geometry through the obstacle step, the floor homography
//! against a pinhole camera whose truth is known, and `wavegate obstacles` on the built
//! binary (outputs, the frame stream and its UDP datagrams, and every kind of bad input
//! refused with one line and exit code 2).

use std::path::{Path, PathBuf};
use std::process::Output;

use wavegate::Plane;
use wavegate::robot::{
    Axes, FloorExtent, FloorGridOptions, FloorMap, Heading, Homography, RobotOptions,
};
use wavegate::robot::{Footprint, Point};
use wavegate::robot::{ForceLaw, ForceOptions};
use wavegate::robot::{ObstacleReading, ObstacleStep, ObstacleStepOptions, ObstacleWorkspace};

use crate::cli_edges::{assert_one_line_error, os, wavegate};

/// A wall of binary edges (strength 100) along column `x`.
fn wall(width: usize, height: usize, x: usize) -> (Plane<u8>, Plane<f32>) {
    let binary = Plane::from_fn(width, height, |c, _| u8::from(c == x) * 255);
    let strength = Plane::filled(width, height, 100.0);
    (binary, strength)
}

fn run_step(step: &ObstacleStep, binary: &Plane<u8>, strength: &Plane<f32>) -> ObstacleReading {
    let (mut ws, mut out) = (ObstacleWorkspace::new(), ObstacleReading::new());
    step.from_binary_into(binary, strength, &mut ws, &mut out)
        .expect("the step runs on a valid mask");
    out
}

#[test]
fn known_geometry_in_pixels() {
    let (binary, strength) = wall(120, 80, 90);
    let options = ObstacleStepOptions::default();
    // A circle of radius 10 at (40, 40): the wall is 50 px from the centre, 40 from the rim.
    let circle = Footprint::Circle {
        centre: Point::new(40.0, 40.0),
        radius: 10.0,
    };
    let step = ObstacleStep::new(&circle, 120, 80, None, &options).unwrap();
    let r = run_step(&step, &binary, &strength);
    assert_eq!(r.report.clearance, Some(40.0));
    assert_eq!(r.report.nearest, Some(Point::new(90.0, 40.0)));
    assert_eq!(r.report.away, Some(Point::new(-1.0, 0.0)));
    // Control point 0 is at angle 0 (facing the wall), 8 faces away.
    assert_eq!(r.report.distances[0], Some(40.0));
    assert_eq!(r.report.distances[8], Some(60.0));
    // The sector of bearing 0 (index K/2) sees the wall at 50 px from the centre.
    assert_eq!(r.report.scan.ranges[8], 50.0);
    assert!(r.force.fx < 0.0 && r.force.fy.abs() < 0.01 * r.force.fx.abs());
    // Beyond d0 = 100 there is no force at all.
    let far = Footprint::Point(Point::new(2.0, 40.0));
    let step = ObstacleStep::new(&far, 120, 80, None, &options).unwrap();
    let r = run_step(&step, &binary, &strength);
    assert_eq!(r.report.clearance, Some(88.0));
    let (binary, strength) = wall(220, 80, 210);
    let step = ObstacleStep::new(&far, 220, 80, None, &options).unwrap();
    let r = run_step(&step, &binary, &strength);
    assert_eq!(r.report.clearance, Some(208.0));
    assert_eq!(r.force.magnitude, 0.0);
    // A polygon: within one pixel.
    let poly = Footprint::Polygon(vec![
        Point::new(20.0, 20.0),
        Point::new(60.5, 25.0),
        Point::new(50.0, 60.0),
    ]);
    let (binary, strength) = wall(120, 80, 90);
    let step = ObstacleStep::new(&poly, 120, 80, None, &options).unwrap();
    let r = run_step(&step, &binary, &strength);
    let c = r.report.clearance.unwrap();
    assert!((c - 29.5).abs() <= 1.0, "polygon clearance {c}");
}

/// A pinhole camera at height 1 m looking horizontally along the floor's +Y (focal 100 px,
/// principal point (80, -40), so the horizon is 40 px above the image): floor (X, Y) is seen
/// at u = 80 + 100 X / Y, v = -40 + 100 / Y.
fn floor_to_image() -> [f64; 9] {
    [100.0, 80.0, 0.0, 0.0, -40.0, 100.0, 0.0, 1.0, 0.0]
}

fn image_to_floor() -> Homography {
    let g = nalgebra::Matrix3::from_row_slice(&floor_to_image());
    let h = g.try_inverse().expect("the camera matrix is invertible");
    let mut coefficients = [0.0; 9];
    for (i, c) in coefficients.iter_mut().enumerate() {
        *c = h[(i / 3, i % 3)];
    }
    Homography::new(coefficients).unwrap()
}

#[test]
fn homography_maps_the_camera_truth() {
    let h = image_to_floor();
    for (x, y) in [(0.0, 2.0), (0.5, 1.0), (-1.2, 0.8)] {
        let u = 80.0 + 100.0 * x / y;
        let v = -40.0 + 100.0 / y;
        let (fx, fy) = h.image_to_floor(u, v).unwrap();
        assert!((fx - x).abs() < 1e-9 && (fy - y).abs() < 1e-9);
        let (bu, bv) = h.floor_to_image(x, y).unwrap();
        assert!((bu - u).abs() < 1e-9 && (bv - v).abs() < 1e-9);
    }
}

#[test]
fn metric_distance_is_within_one_floor_cell() {
    // A wall across the floor at Y = 2 m is image row v = 10; the robot stands at (0, 1) m.
    let (w, h) = (160, 120);
    let binary = Plane::from_fn(w, h, |_, v| u8::from(v == 10) * 255);
    let strength = Plane::filled(w, h, 100.0);
    let cell = 0.02;
    let map = FloorMap::new(
        &image_to_floor(),
        w,
        h,
        &FloorGridOptions::new(cell, FloorExtent::Image),
    )
    .unwrap();
    for footprint in [
        Footprint::Point(Point::new(0.0, 1.0)),
        Footprint::Circle {
            centre: Point::new(0.3, 1.0),
            radius: 0.25,
        },
    ] {
        let truth = match &footprint {
            Footprint::Circle { radius, .. } => 1.0 - radius,
            _ => 1.0,
        };
        let options = ObstacleStepOptions {
            force: ForceOptions::for_influence(ForceLaw::Khatib, 1.5),
            ..Default::default()
        };
        let step = ObstacleStep::new(&footprint, w, h, Some(map.clone()), &options).unwrap();
        let r = run_step(&step, &binary, &strength);
        assert_eq!(r.report.units.symbol(), "m");
        let c = r.report.clearance.unwrap();
        assert!(
            (c - truth).abs() <= cell as f32 + 1e-4,
            "{footprint:?}: {c} m, truth {truth} m"
        );
        // The wall is ahead (+Y): the force pushes back (−Y).
        assert!(r.force.fy < 0.0, "{:?}", r.force);
    }
}

/// A forward camera 1 m above the floor looking along +Y with the horizon inside the image
/// (row 40 of 120): floor (X, Y) is seen at u = 80 + 100 X / Y, v = 40 + 100 / Y.
fn forward_camera() -> Homography {
    let g = nalgebra::Matrix3::new(100.0, 80.0, 0.0, 0.0, 40.0, 100.0, 0.0, 1.0, 0.0);
    let h = g.try_inverse().expect("the camera matrix is invertible");
    let mut coefficients = [0.0; 9];
    for (i, c) in coefficients.iter_mut().enumerate() {
        *c = h[(i / 3, i % 3)];
    }
    Homography::new(coefficients).unwrap()
}

#[test]
fn a_forward_camera_with_the_horizon_in_view_measures_the_foot_of_an_obstacle() {
    // A box on the floor: its foot along Y = 2 m (row 90) for X in -0.5..0.5 m (columns
    // 55..105), its vertical edges up to its top edge at row 65 (which, read as floor, would
    // be Y = 4 m), and sky texture above the horizon (rows 0..40).
    let (w, h) = (160, 120);
    let binary = Plane::from_fn(w, h, |u, v| {
        let foot = v == 90 && (55..=105).contains(&u);
        let sides = (u == 55 || u == 105) && (65..=90).contains(&v);
        let top = v == 65 && (55..=105).contains(&u);
        let sky = v < 40 && (u + v) % 7 == 0;
        u8::from(foot || sides || top || sky) * 255
    });
    let strength = Plane::filled(w, h, 100.0);
    // The grid holds the robot 1 m behind the camera's nearest visible floor (Y = 1.25 m at
    // the bottom row), out of view.
    let cell = 0.02;
    let rect = FloorExtent::Rect {
        x_min: -2.0,
        y_min: -0.5,
        x_max: 2.0,
        y_max: 6.0,
    };
    let map = FloorMap::new(&forward_camera(), w, h, &FloorGridOptions::new(cell, rect))
        .expect("a forward camera with a floor rectangle");
    assert!(
        map.lowest_in_column(),
        "a perspective homography takes the ground contact"
    );
    // The image's own floor footprint is unbounded: it needs the rectangle, and says so.
    let err = FloorMap::new(
        &forward_camera(),
        w,
        h,
        &FloorGridOptions::new(cell, FloorExtent::Image),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("--floor-rect"), "{err}");
    let robot = Footprint::Circle {
        centre: Point::new(0.0, 0.0),
        radius: 0.25,
    };
    let options = ObstacleStepOptions {
        robot: RobotOptions {
            heading: Some(Heading::from_degrees(90.0).unwrap()),
            ..Default::default()
        },
        force: ForceOptions::for_influence(ForceLaw::Ramp, 3.0),
        ..Default::default()
    };
    let step = ObstacleStep::new(&robot, w, h, Some(map), &options).unwrap();
    let (mut ws, mut r) = (ObstacleWorkspace::new(), ObstacleReading::new());
    step.from_binary_into(&binary, &strength, &mut ws, &mut r)
        .unwrap();
    // The foot is 2 m ahead of the centre: clearance 1.75 m within a cell or two (the foot
    // row's floor points are 2 m away only in the middle; its ends at X = ±0.5 m).
    let c = r.report.clearance.expect("the box is seen");
    assert!((c - 1.75).abs() <= 2.0 * cell as f32, "clearance {c} m");
    let nearest = r.report.nearest.unwrap();
    assert!((nearest.y - 2.0).abs() <= 2.0 * cell as f32, "{nearest:?}");
    // Nothing of the box is beyond its foot on the floor grid (the top edge and the sides
    // above the foot are not floor), and nothing of the sky.
    let grid = *step.floor().unwrap().grid();
    let mask = ws.grid_mask(&step);
    let marked: Vec<f32> = (0..grid.height)
        .flat_map(|j| (0..grid.width).map(move |i| (i, j)))
        .filter(|&(i, j)| mask.get(i, j) != 0)
        .map(|(_, j)| grid.origin.y + j as f32 * grid.cell)
        .collect();
    assert!(!marked.is_empty());
    assert!(
        marked.iter().all(|&y| (y - 2.0).abs() <= 2.0 * grid.cell),
        "floor cells marked at Y {:?}..{:?}",
        marked.iter().cloned().fold(f32::MAX, f32::min),
        marked.iter().cloned().fold(f32::MIN, f32::max)
    );
    // The scan and the force in the robot's base frame: the box is straight ahead (bearing
    // 0, sector K/2) and the force pushes backwards (−x).
    assert_eq!(r.report.axes, Axes::Base);
    let ahead = r.report.scan.ranges[r.report.scan.ranges.len() / 2];
    assert!(
        (ahead - 2.0).abs() <= 2.0 * cell as f32,
        "range ahead {ahead} m"
    );
    assert!(
        r.force.fx < 0.0 && r.force.fy.abs() < 0.1 * r.force.fx.abs(),
        "{:?}",
        r.force
    );
    assert_eq!(r.force.axes, Axes::Base);
}

// ----- the command line -----

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary directory")
}

/// A 96x64 PNG, dark with a bright block from column `edge` on: its boundary is a wall.
fn scene(dir: &Path, name: &str, edge: u32) -> PathBuf {
    let img = image::GrayImage::from_fn(96, 64, |x, _| {
        image::Luma([if x >= edge { 210 } else { 40 }])
    });
    let p = dir.join(name);
    img.save(&p).expect("write the test scene");
    p
}

fn obstacles(args: &[&std::ffi::OsStr]) -> Output {
    let mut all = vec![os("obstacles")];
    all.extend_from_slice(args);
    wavegate(&all)
}

#[test]
fn obstacles_json_and_picture() {
    let dir = tmp();
    let img = scene(dir.path(), "wall.png", 70);
    let png = dir.path().join("field.png");
    let out = obstacles(&[
        img.as_os_str(),
        os("--robot"),
        os("30,32,8"),
        os("--sectors"),
        os("8"),
        os("--json"),
        os("-o"),
        png.as_os_str(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["units"], "px");
    let clearance = v["clearance"].as_f64().unwrap();
    assert!((31.0..=32.0).contains(&clearance), "{clearance}");
    assert!(v["force"]["fx"].as_f64().unwrap() < 0.0);
    assert!(v["force"]["magnitude"].as_f64().unwrap() > 0.0);
    assert_eq!(v["scan"]["ranges"].as_array().unwrap().len(), 8);
    assert_eq!(v["distances"].as_array().unwrap().len(), 16);
    for key in ["nearest", "away"] {
        assert!(v[key]["x"].is_number() && v[key]["y"].is_number(), "{key}");
    }
    assert!(v["scan"]["angle_min"].is_number() && v["scan"]["angle_increment"].is_number());
    let picture = image::open(&png)
        .expect("the field picture decodes")
        .to_rgb8();
    assert_eq!(picture.dimensions(), (96, 64));
    // Obstacles are white, the footprint magenta.
    assert!(picture.pixels().any(|p| p.0 == [255, 255, 255]));
    assert!(picture.pixels().any(|p| p.0 == [255, 0, 255]));
}

#[test]
fn obstacles_frames_stream_and_udp() {
    let dir = tmp();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    // The wall comes closer frame by frame.
    for (i, edge) in [80u32, 70, 60, 50].iter().enumerate() {
        scene(&frames, &format!("{i:03}.png"), *edge);
    }
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").expect("a local UDP socket");
    socket
        .set_read_timeout(Some(std::time::Duration::from_secs(20)))
        .unwrap();
    let addr = socket.local_addr().unwrap().to_string();
    let out = obstacles(&[
        os("--frames"),
        frames.as_os_str(),
        os("--robot"),
        os("20,32,5"),
        os("--udp"),
        os(&addr),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line per frame"))
        .collect();
    assert_eq!(lines.len(), 4);
    let mut last = 0.0;
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["frame"], i);
        let m = l["force"]["magnitude"].as_f64().unwrap();
        assert!(m >= last, "the smoothed force grows as the wall nears");
        assert!(m <= l["raw"]["magnitude"].as_f64().unwrap() + 1e-6);
        last = m;
    }
    let mut buf = [0u8; 512];
    for (i, line) in lines.iter().enumerate() {
        let n = socket.recv(&mut buf).expect("one datagram per frame");
        let d: serde_json::Value = serde_json::from_slice(&buf[..n]).expect("a JSON datagram");
        assert_eq!(d["frame"], i);
        assert_eq!(d["magnitude"], line["force"]["magnitude"]);
    }
}

#[test]
fn obstacles_bad_input_is_one_line_and_exit_2() {
    let dir = tmp();
    let img = scene(dir.path(), "wall.png", 70);
    let singular = dir.path().join("singular.txt");
    std::fs::write(&singular, "1 2 3\n2 4 6\n0 0 1\n").unwrap();
    let short = dir.path().join("short.txt");
    std::fs::write(&short, "1 0 0 0 1 0").unwrap();
    let good_h = dir.path().join("h.txt");
    std::fs::write(&good_h, "0.01 0 0\n0 0.01 0\n0 0 1\n").unwrap();
    let missing = dir.path().join("missing.png");
    let cases: Vec<(Vec<&std::ffi::OsStr>, &str)> = vec![
        (
            vec![img.as_os_str(), os("--robot"), os("500,10,5")],
            "footprint",
        ),
        (
            vec![img.as_os_str(), os("--robot"), os("-3,10")],
            "footprint",
        ),
        (
            vec![img.as_os_str(), os("--footprint"), os("10,10,20,20,30,30")],
            "polygon",
        ),
        (
            vec![img.as_os_str(), os("--footprint"), os("10,10,20,20")],
            "--footprint",
        ),
        (
            vec![
                img.as_os_str(),
                os("--footprint"),
                os("0,0,30,10,30,0,0,20"),
            ],
            "simple polygon",
        ),
        (
            vec![img.as_os_str(), os("--robot"), os("10,10,0")],
            "radius",
        ),
        (
            vec![img.as_os_str(), os("--robot"), os("10,10,-4")],
            "radius",
        ),
        (vec![img.as_os_str(), os("--robot"), os("10,x")], "--robot"),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("10,10"),
                os("--sectors"),
                os("0"),
            ],
            "--sectors",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("10,10"),
                os("--points"),
                os("-2"),
            ],
            "--points",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("10,10"),
                os("--d0"),
                os("0"),
            ],
            "--d0",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("10,10"),
                os("--max-force"),
                os("-1"),
            ],
            "maximum force",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("10,10"),
                os("--gain"),
                os("0"),
            ],
            "gain",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("10,10"),
                os("--min-length"),
                os("0"),
            ],
            "--min-length",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("10,10"),
                os("--min-strength"),
                os("-5"),
            ],
            "min_strength",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("10,10"),
                os("--fps"),
                os("0"),
            ],
            "--fps",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("0.1,0.1"),
                os("--homography"),
                singular.as_os_str(),
                os("--cell"),
                os("0.01"),
            ],
            "singular.txt",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("0.1,0.1"),
                os("--homography"),
                short.as_os_str(),
                os("--cell"),
                os("0.01"),
            ],
            "short.txt",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("0.1,0.1"),
                os("--homography"),
                good_h.as_os_str(),
                os("--cell"),
                os("0"),
            ],
            "cell",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("0.1,0.1"),
                os("--homography"),
                good_h.as_os_str(),
                os("--cell"),
                os("-1"),
            ],
            "cell",
        ),
        (
            vec![
                img.as_os_str(),
                os("--robot"),
                os("5,5"),
                os("--homography"),
                good_h.as_os_str(),
                os("--cell"),
                os("0.01"),
            ],
            "footprint",
        ),
        (
            vec![missing.as_os_str(), os("--robot"), os("10,10")],
            "missing.png",
        ),
    ];
    for (args, name) in &cases {
        let out = obstacles(args);
        assert_one_line_error(&out, name, &[]);
    }
}

#[test]
fn obstacles_metric_json_says_metres() {
    let dir = tmp();
    let img = scene(dir.path(), "wall.png", 70);
    // 1 px = 1 cm; the wall at column 69/70 is 0.4 m right of the robot at (0.3, 0.32).
    let h = dir.path().join("h.txt");
    std::fs::write(&h, "0.01 0 0\n0 0.01 0\n0 0 1\n").unwrap();
    let out = obstacles(&[
        img.as_os_str(),
        os("--robot"),
        os("0.3,0.32"),
        os("--homography"),
        h.as_os_str(),
        os("--cell"),
        os("0.01"),
        os("--json"),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["units"], "m");
    let c = v["clearance"].as_f64().unwrap();
    assert!((0.38..=0.41).contains(&c), "{c}");
}

#[test]
fn obstacles_heading_gives_the_base_frame_and_no_negative_zero() {
    let dir = tmp();
    let img = scene(dir.path(), "wall.png", 70);
    // The wall is right of the robot on the screen; facing up the image (90°), that is the
    // robot's right: the force pushes left (+y), no forward part.
    let out = obstacles(&[
        img.as_os_str(),
        os("--robot"),
        os("30,32,8"),
        os("--heading"),
        os("90"),
        os("--json"),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["axes"], "base");
    assert_eq!(v["scan"]["axes"], "base");
    assert_eq!(v["force"]["axes"], "base");
    let (fx, fy) = (
        v["force"]["fx"].as_f64().unwrap(),
        v["force"]["fy"].as_f64().unwrap(),
    );
    assert!(fy > 0.0 && fx.abs() < 0.05 * fy, "{fx}, {fy}");
    // The sector ahead of a right-hand wall (bearing -90°, index K/4) sees it; without a
    // heading the scan says it is in image axes.
    let ranges = v["scan"]["ranges"].as_array().unwrap();
    assert!(ranges[ranges.len() / 4].is_number());
    // Far from everything: a zero force, printed without a sign, in text and JSON.
    let far = obstacles(&[
        img.as_os_str(),
        os("--robot"),
        os("5,32"),
        os("--d0"),
        os("10"),
    ]);
    let text = String::from_utf8_lossy(&far.stdout);
    assert_eq!(
        far.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&far.stderr)
    );
    assert!(
        text.contains("force (0.0000, 0.0000) in the image axes"),
        "{text}"
    );
    assert!(!text.contains("-0.0"), "{text}");
    let far = obstacles(&[
        img.as_os_str(),
        os("--robot"),
        os("5,32"),
        os("--d0"),
        os("10"),
        os("--json"),
    ]);
    let json = String::from_utf8_lossy(&far.stdout);
    assert!(
        json.contains("\"axes\":\"image\"") && !json.contains("-0.0"),
        "{json}"
    );
    // A circle leaving the image is refused like a polygon vertex outside it.
    let out = obstacles(&[img.as_os_str(), os("--robot"), os("3,32,8")]);
    assert_one_line_error(&out, "wholly inside", &[]);
}

#[test]
fn obstacles_forward_camera_with_a_floor_rect() {
    let dir = tmp();
    // The camera of `forward_camera`: a bright box standing on the floor, its foot at row 90
    // (Y = 2 m), its top at row 65; the robot 0.25 m in radius at the floor's origin, out of
    // view (the grid's rectangle holds it).
    let img = image::GrayImage::from_fn(160, 120, |u, v| {
        let inside = (55..=105).contains(&u) && (65..=90).contains(&v);
        image::Luma([if inside { 220 } else { 50 }])
    });
    let path = dir.path().join("forward.png");
    img.save(&path).unwrap();
    let g = nalgebra::Matrix3::new(100.0, 80.0, 0.0, 0.0, 40.0, 100.0, 0.0, 1.0, 0.0);
    let h = g.try_inverse().unwrap();
    let text: Vec<String> = (0..9).map(|i| format!("{:e}", h[(i / 3, i % 3)])).collect();
    let hfile = dir.path().join("h.txt");
    std::fs::write(&hfile, text.join(" ")).unwrap();
    let out = obstacles(&[
        path.as_os_str(),
        os("--robot"),
        os("0,0,0.25"),
        os("--heading"),
        os("90"),
        os("--homography"),
        hfile.as_os_str(),
        os("--cell"),
        os("0.02"),
        os("--floor-rect"),
        os("-2,-0.5,2,6"),
        os("--d0"),
        os("3"),
        os("--json"),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["units"], "m");
    assert_eq!(v["axes"], "base");
    let c = v["clearance"].as_f64().unwrap();
    assert!(
        (1.6..=1.9).contains(&c),
        "clearance {c} m (the foot is 1.75 m from the rim)"
    );
    assert!(
        v["force"]["fx"].as_f64().unwrap() < 0.0,
        "pushed back: {}",
        v["force"]
    );
    // Without the rectangle the horizon in view is refused, naming the option.
    let out = obstacles(&[
        path.as_os_str(),
        os("--robot"),
        os("0,2,0.25"),
        os("--homography"),
        hfile.as_os_str(),
        os("--cell"),
        os("0.02"),
    ]);
    assert_one_line_error(&out, "--floor-rect", &[]);
    let out = obstacles(&[
        path.as_os_str(),
        os("--robot"),
        os("0,2,0.25"),
        os("--homography"),
        hfile.as_os_str(),
        os("--cell"),
        os("0.02"),
        os("--floor-rect"),
        os("1,0,0,1"),
    ]);
    assert_one_line_error(&out, "--floor-rect", &[]);
}
