//! The ROS 2 adapter against an independent peer: `tests/ros2_peer.py`, on Eclipse Cyclone
//! DDS (PyPI `cyclonedds`), with the message types declared from the ROS `.msg` files.
//!
//! - both directions, every field compared exactly (bits of each float: infinities, a NaN,
//!   -0.0, a subnormal; UTF-8 strings; a covariance; an image);
//! - `wavegate hri --ros2`: each camera image answered with the scan and force `hri
//!   --frames` gives for the same frames, in four encodings; bad images refused one line
//!   each and counted, good ones answered after them;
//! - `wavegate station --ros2`: the operator's commands as `cmd_vel` twists, a zero twist
//!   on release and on page close.
//!
//! DDS discovery multicasts on every interface: each test re-runs itself inside a private
//! network namespace holding only loopback (`unshare --net`, as root) and fails, never
//! skips, when it cannot. No timing is asserted; measured times are printed as `figure:`.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;
use wavegate::hri::{FrameInfo, Hri, HriOptions};
use wavegate::imageio::{Limits, read_grey_sequence};
use wavegate::robot::{Footprint, Heading, Point as GridPoint};
use wavegate::ros2::msg::{
    BoundingBox2D, Detection2D, Detection2DArray, Header, Image, LaserScan, ObjectHypothesis,
    ObjectHypothesisWithPose, Point, Point2D, Pose, Pose2D, PoseWithCovariance, Quaternion, Time,
    Twist, Vector3, Wrench, WrenchStamped,
};
use wavegate::ros2::node::{NodeSettings, Qos, Received, RosNode, Subscription};

// --- a private network ------------------------------------------------------------------

/// Set in the re-executed test binary, inside the namespace.
const NETNS_ENV: &str = "WAVEGATE_TEST_PRIVATE_NETNS";

/// The network interfaces of this process's network namespace. (Not `/sys/class/net`:
/// sysfs shows the namespace of whoever mounted it, so after `unshare --net` alone it
/// still lists the host's interfaces; `/proc/self/net/dev` is the process's own.)
fn interfaces() -> Vec<String> {
    let dev = std::fs::read_to_string("/proc/self/net/dev").expect("/proc/self/net/dev");
    let mut names: Vec<String> = dev
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next())
        .map(|n| n.trim().to_string())
        .collect();
    names.sort();
    names
}

/// Whether to run the test body here: `true` inside a private network namespace (only
/// `lo`); otherwise re-runs test `ros2::<name>` alone in a new one, asserts it passed and
/// returns `false`.
fn isolated(name: &str) -> bool {
    if std::env::var_os(NETNS_ENV).is_some() {
        let seen = interfaces();
        assert_eq!(
            seen,
            ["lo"],
            "{NETNS_ENV} is set but this is not a private network namespace (interfaces {seen:?})"
        );
        return true;
    }
    let test = format!("ros2::{name}");
    let exe = std::env::current_exe().expect("the test binary's path");
    let setup = "ip link set lo up && ip link set lo multicast on && \
                 ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";
    let out = Command::new("unshare")
        .args(["--net", "sh", "-c", setup])
        .arg(&exe)
        // --include-ignored: the measurements (ignored tests) run when asked for.
        .args([
            &test,
            "--exact",
            "--include-ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(NETNS_ENV, "1")
        .stdin(Stdio::null())
        .output()
        .expect("unshare runs (util-linux)");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("--- {test} in a private network namespace ---\n{stdout}{stderr}");
    assert!(
        stdout.contains("running 1 test"),
        "{test} could not run in a private network namespace (DDS discovery must not leave \
         the machine): `unshare --net` needs root. Run as root, e.g. \
         `sudo -E cargo test --features ros2 --test it ros2`, or by hand: \
         unshare --net sh -c 'ip link set lo up && ip link set lo multicast on && ip route add \
         224.0.0.0/4 dev lo && exec \"$0\" \"$@\"' {} {test} --exact --nocapture\n{stderr}",
        exe.display()
    );
    assert!(
        out.status.success() && stdout.contains("test result: ok. 1 passed"),
        "{test} failed in its private network namespace ({})",
        out.status
    );
    false
}

/// CLOCK_MONOTONIC in ns, the clock the peer stamps arrivals with (`time.monotonic_ns`).
fn monotonic_ns() -> i64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec, which we own.
    assert_eq!(
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) },
        0
    );
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

// --- the peer ---------------------------------------------------------------------------

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A running `tests/ros2_peer.py`, killed on drop; its stdout lines on a channel.
struct Peer {
    child: Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl Peer {
    fn start(args: &[&str]) -> Peer {
        let probe = Command::new("python3")
            .args(["-c", "import cyclonedds"])
            .output()
            .expect("python3 runs");
        assert!(
            probe.status.success(),
            "the ROS 2 peer needs PyPI's cyclonedds: python3 -m pip install cyclonedds\n{}",
            String::from_utf8_lossy(&probe.stderr)
        );
        let mut child = Command::new("python3")
            .arg(repo().join("tests/ros2_peer.py"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("python3 runs");
        let stdout = child.stdout.take().expect("piped stdout");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Peer {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// The next line within `wait`, numbers kept exact (see [`exact_json`]).
    fn line(&mut self, wait: Duration) -> Option<Value> {
        let line = self.lines.recv_timeout(wait).ok()?;
        self.seen.push(line.clone());
        Some(exact_json(&line))
    }

    /// Waits for the ready line (every endpoint matched).
    fn ready(&mut self) {
        let line = self
            .line(Duration::from_secs(60))
            .expect("the peer's ready line");
        assert_eq!(line["ready"], "true", "the peer did not match: {line}");
    }

    /// Every line until the peer exits.
    fn rest(&mut self, wait: Duration) -> Vec<Value> {
        let mut all = Vec::new();
        while let Some(line) = self.line(wait) {
            all.push(line);
        }
        all
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A JSON line with every number as the string it was written as (`"1e-45"`), so that it
/// is parsed later by Rust's correctly rounded `str::parse` (serde_json's own float parsing
/// is best-effort without its `float_roundtrip` feature). The peer writes non-finite
/// floats as the strings `"inf"`, `"-inf"`, `"nan"`, which parse the same way; `true`,
/// `false` and `null` become strings too.
fn exact_json(line: &str) -> Value {
    let mut quoted = String::with_capacity(line.len() + 64);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '"' {
            quoted.push(c);
            while let Some(s) = chars.next() {
                quoted.push(s);
                match s {
                    '\\' => quoted.extend(chars.next()),
                    '"' => break,
                    _ => {}
                }
            }
        } else if c == '-' || c.is_ascii_alphanumeric() {
            quoted.push('"');
            quoted.push(c);
            while let Some(&n) = chars.peek() {
                if n.is_ascii_alphanumeric() || matches!(n, '.' | '+' | '-') {
                    quoted.push(n);
                    chars.next();
                } else {
                    break;
                }
            }
            quoted.push('"');
        } else {
            quoted.push(c);
        }
    }
    serde_json::from_str(&quoted).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
}

// --- messages as plain trees, compared exactly ------------------------------------------

/// A message's fields as the peer prints them: the test compares these, field by field.
#[derive(Clone, Debug)]
enum P {
    /// A float (float32 fields hold their value widened, as Python holds them).
    F(f64),
    /// An integer.
    I(i64),
    /// A string.
    S(String),
    /// A sequence or array.
    L(Vec<P>),
    /// A message, its fields by their `.msg` names.
    O(Vec<(&'static str, P)>),
}

fn f32s(v: &[f32]) -> P {
    P::L(v.iter().map(|&x| P::F(f64::from(x))).collect())
}

fn time(t: &Time) -> P {
    P::O(vec![
        ("sec", P::I(t.sec.into())),
        ("nanosec", P::I(t.nanosec.into())),
    ])
}

fn header(h: &Header) -> P {
    P::O(vec![
        ("stamp", time(&h.stamp)),
        ("frame_id", P::S(h.frame_id.clone())),
    ])
}

fn vector3(v: &Vector3) -> P {
    P::O(vec![("x", P::F(v.x)), ("y", P::F(v.y)), ("z", P::F(v.z))])
}

fn laser_scan(m: &LaserScan) -> P {
    P::O(vec![
        ("header", header(&m.header)),
        ("angle_min", P::F(m.angle_min.into())),
        ("angle_max", P::F(m.angle_max.into())),
        ("angle_increment", P::F(m.angle_increment.into())),
        ("time_increment", P::F(m.time_increment.into())),
        ("scan_time", P::F(m.scan_time.into())),
        ("range_min", P::F(m.range_min.into())),
        ("range_max", P::F(m.range_max.into())),
        ("ranges", f32s(&m.ranges)),
        ("intensities", f32s(&m.intensities)),
    ])
}

fn twist(m: &Twist) -> P {
    P::O(vec![
        ("linear", vector3(&m.linear)),
        ("angular", vector3(&m.angular)),
    ])
}

fn wrench_stamped(m: &WrenchStamped) -> P {
    P::O(vec![
        ("header", header(&m.header)),
        (
            "wrench",
            P::O(vec![
                ("force", vector3(&m.wrench.force)),
                ("torque", vector3(&m.wrench.torque)),
            ]),
        ),
    ])
}

fn detections(m: &Detection2DArray) -> P {
    let hypothesis = |h: &ObjectHypothesisWithPose| {
        let p = &h.pose.pose;
        P::O(vec![
            (
                "hypothesis",
                P::O(vec![
                    ("class_id", P::S(h.hypothesis.class_id.clone())),
                    ("score", P::F(h.hypothesis.score)),
                ]),
            ),
            (
                "pose",
                P::O(vec![
                    (
                        "pose",
                        P::O(vec![
                            (
                                "position",
                                P::O(vec![
                                    ("x", P::F(p.position.x)),
                                    ("y", P::F(p.position.y)),
                                    ("z", P::F(p.position.z)),
                                ]),
                            ),
                            (
                                "orientation",
                                P::O(vec![
                                    ("x", P::F(p.orientation.x)),
                                    ("y", P::F(p.orientation.y)),
                                    ("z", P::F(p.orientation.z)),
                                    ("w", P::F(p.orientation.w)),
                                ]),
                            ),
                        ]),
                    ),
                    (
                        "covariance",
                        P::L(h.pose.covariance.iter().map(|&c| P::F(c)).collect()),
                    ),
                ]),
            ),
        ])
    };
    let detection = |d: &Detection2D| {
        let b = &d.bbox;
        P::O(vec![
            ("header", header(&d.header)),
            ("results", P::L(d.results.iter().map(hypothesis).collect())),
            (
                "bbox",
                P::O(vec![
                    (
                        "center",
                        P::O(vec![
                            (
                                "position",
                                P::O(vec![
                                    ("x", P::F(b.center.position.x)),
                                    ("y", P::F(b.center.position.y)),
                                ]),
                            ),
                            ("theta", P::F(b.center.theta)),
                        ]),
                    ),
                    ("size_x", P::F(b.size_x)),
                    ("size_y", P::F(b.size_y)),
                ]),
            ),
            ("id", P::S(d.id.clone())),
        ])
    };
    P::O(vec![
        ("header", header(&m.header)),
        (
            "detections",
            P::L(m.detections.iter().map(detection).collect()),
        ),
    ])
}

fn image(m: &Image) -> P {
    P::O(vec![
        ("header", header(&m.header)),
        ("height", P::I(m.height.into())),
        ("width", P::I(m.width.into())),
        ("encoding", P::S(m.encoding.clone())),
        ("is_bigendian", P::I(m.is_bigendian.into())),
        ("step", P::I(m.step.into())),
        (
            "data",
            P::L(m.data.iter().map(|&b| P::I(b.into())).collect()),
        ),
    ])
}

/// Two floats are the same when their bits are (any NaN equals any NaN: the peer prints
/// NaN as "nan", without its payload).
fn same_float(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// `got` (a line from [`exact_json`]) against `want`, every field; the differences by path.
fn diff_json(path: &str, want: &P, got: &Value, out: &mut Vec<String>) {
    match (want, got) {
        (P::F(w), Value::String(s)) => match s.parse::<f64>() {
            Ok(g) if same_float(*w, g) => {}
            _ => out.push(format!("{path}: {s} (expected {w:?})")),
        },
        (P::I(w), Value::String(s)) if s.parse::<i64>().ok() == Some(*w) => {}
        (P::S(w), Value::String(s)) if w == s => {}
        (P::L(w), Value::Array(g)) if w.len() == g.len() => {
            for (k, (w, g)) in w.iter().zip(g).enumerate() {
                diff_json(&format!("{path}[{k}]"), w, g, out);
            }
        }
        (P::O(w), Value::Object(g)) => {
            for (name, w) in w {
                match g.get(*name) {
                    Some(g) => diff_json(&format!("{path}.{name}"), w, g, out),
                    None => out.push(format!("{path}.{name}: missing")),
                }
            }
            for name in g.keys() {
                if !w.iter().any(|(n, _)| n == name) {
                    out.push(format!("{path}.{name}: not a field of the message"));
                }
            }
        }
        (w, g) => out.push(format!("{path}: {g} (expected {w:?})")),
    }
}

/// `got` against `want`, both built from messages.
fn diff(path: &str, want: &P, got: &P, out: &mut Vec<String>) {
    match (want, got) {
        (P::F(w), P::F(g)) if same_float(*w, *g) => {}
        (P::I(w), P::I(g)) if w == g => {}
        (P::S(w), P::S(g)) if w == g => {}
        (P::L(w), P::L(g)) if w.len() == g.len() => {
            for (k, (w, g)) in w.iter().zip(g).enumerate() {
                diff(&format!("{path}[{k}]"), w, g, out);
            }
        }
        (P::O(w), P::O(g)) if w.len() == g.len() => {
            for ((name, w), (_, g)) in w.iter().zip(g) {
                diff(&format!("{path}.{name}"), w, g, out);
            }
        }
        (w, g) => out.push(format!("{path}: {g:?} (expected {w:?})")),
    }
}

#[track_caller]
fn assert_same_json(what: &str, want: &P, got: &Value) {
    let mut out = Vec::new();
    diff_json(what, want, got, &mut out);
    assert!(out.is_empty(), "{what} differs:\n  {}", out.join("\n  "));
}

#[track_caller]
fn assert_same(what: &str, want: &P, got: &P) {
    let mut out = Vec::new();
    diff(what, want, got, &mut out);
    assert!(out.is_empty(), "{what} differs:\n  {}", out.join("\n  "));
}

/// A message as the JSON the peer reads: floats written by Rust's shortest round-trip
/// formatting (parsed exactly by Python), non-finite ones as "inf"/"-inf"/"nan".
fn to_json(p: &P) -> String {
    match p {
        P::F(x) if x.is_nan() => "\"nan\"".into(),
        P::F(x) if x.is_infinite() => if *x > 0.0 { "\"inf\"" } else { "\"-inf\"" }.into(),
        P::F(x) => format!("{x:?}"),
        P::I(i) => i.to_string(),
        P::S(s) => serde_json::to_string(s).expect("a string"),
        P::L(v) => format!("[{}]", v.iter().map(to_json).collect::<Vec<_>>().join(",")),
        P::O(fields) => format!(
            "{{{}}}",
            fields
                .iter()
                .map(|(n, v)| format!("\"{n}\":{}", to_json(v)))
                .collect::<Vec<_>>()
                .join(",")
        ),
    }
}

// --- the messages sent both ways --------------------------------------------------------

const SUBNORMAL: f32 = f32::from_bits(1); // 1.4e-45, the smallest

fn sample_scan() -> LaserScan {
    LaserScan {
        header: Header {
            stamp: Time {
                sec: 1_700_000_123,
                nanosec: 999_999_999,
            },
            // Long (over the small-string sizes of any implementation), and UTF-8.
            frame_id: format!("bäse_link/Kamera-Ω-{}-✓", "x".repeat(300)),
        },
        angle_min: -std::f32::consts::PI,
        angle_max: std::f32::consts::PI - 0.1,
        angle_increment: 0.1,
        time_increment: 0.0,
        scan_time: 1.0 / 30.0,
        range_min: 0.0,
        range_max: f32::INFINITY,
        ranges: vec![
            f32::INFINITY,
            f32::NAN,
            -0.0,
            SUBNORMAL,
            f32::MIN_POSITIVE,
            f32::MAX,
            1.0 / 3.0,
            -7.25,
            f32::NEG_INFINITY,
        ],
        intensities: vec![0.5, 100.0],
    }
}

fn sample_wrench() -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp: Time {
                sec: 42,
                nanosec: 1,
            },
            frame_id: "base_link".into(),
        },
        wrench: Wrench {
            force: Vector3 {
                x: 0.1,
                y: -1.0 / 3.0,
                z: 5e-324,
            },
            torque: Vector3 {
                x: -0.0,
                y: f64::MAX,
                z: 1e300,
            },
        },
    }
}

fn sample_twist() -> Twist {
    Twist {
        linear: Vector3 {
            x: 0.3,
            y: 0.0,
            z: -0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: -std::f64::consts::FRAC_PI_4,
        },
    }
}

fn sample_person() -> Detection2DArray {
    let head = |n| Header {
        stamp: Time { sec: 7, nanosec: n },
        frame_id: "camera".into(),
    };
    let mut covariance = [0.0; 36];
    for (k, c) in covariance.iter_mut().enumerate() {
        *c = (k as f64 - 17.5) / 7.0;
    }
    covariance[35] = f64::INFINITY;
    let hypothesis = |id: &str, score, covariance| ObjectHypothesisWithPose {
        hypothesis: ObjectHypothesis {
            class_id: id.into(),
            score,
        },
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: 1.5,
                    y: -2.25,
                    z: 0.1,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: std::f64::consts::FRAC_1_SQRT_2,
                    w: std::f64::consts::FRAC_1_SQRT_2,
                },
            },
            covariance,
        },
    };
    Detection2DArray {
        header: head(100),
        detections: vec![
            Detection2D {
                header: head(101),
                results: vec![
                    hypothesis("1042", 0.875, covariance),
                    hypothesis("Zoë-7", 0.0625, [0.0; 36]),
                ],
                bbox: BoundingBox2D {
                    center: Pose2D {
                        position: Point2D { x: 64.5, y: 40.0 },
                        theta: 0.01,
                    },
                    size_x: 33.0,
                    size_y: 41.0,
                },
                id: "face-0".into(),
            },
            Detection2D {
                header: head(102),
                results: vec![],
                bbox: BoundingBox2D {
                    center: Pose2D {
                        position: Point2D { x: 10.0, y: 12.0 },
                        theta: -0.0,
                    },
                    size_x: 8.0,
                    size_y: 9.5,
                },
                id: String::new(),
            },
        ],
    }
}

fn sample_image() -> Image {
    let (width, height, step) = (37u32, 5u32, 40u32);
    Image {
        header: Header {
            stamp: Time { sec: 3, nanosec: 4 },
            frame_id: "camera_optical".into(),
        },
        height,
        width,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step,
        data: (0..step * height).map(|k| (k * 37 % 256) as u8).collect(),
    }
}

/// The topics of the both-ways tests: name, peer type, QoS.
const SCAN: (&str, &str, Qos) = ("/test/scan", "sensor_msgs/LaserScan", Qos::SensorData);
const WRENCH: (&str, &str, Qos) = ("/test/wrench", "geometry_msgs/WrenchStamped", Qos::Reliable);
const TWIST: (&str, &str, Qos) = ("/test/cmd_vel", "geometry_msgs/Twist", Qos::Reliable);
const PERSON: (&str, &str, Qos) = (
    "/test/person",
    "vision_msgs/Detection2DArray",
    Qos::Reliable,
);
const IMAGE: (&str, &str, Qos) = ("/test/image", "sensor_msgs/Image", Qos::SensorData);

fn peer_topic((name, kind, qos): (&str, &str, Qos)) -> String {
    let qos = match qos {
        Qos::SensorData => "best-effort",
        Qos::Reliable => "reliable",
    };
    format!("{name}:{kind}:{qos}")
}

fn node(name: &str) -> RosNode {
    RosNode::new(&NodeSettings {
        name: name.into(),
        domain_id: 0,
        localhost_only: true,
    })
    .expect("a ROS 2 node")
}

#[test]
fn rust_messages_reach_cyclone_dds_field_for_field() {
    if !isolated("rust_messages_reach_cyclone_dds_field_for_field") {
        return;
    }
    let mut node = node("wavegate_test_publisher");
    let scan = node.publisher::<LaserScan>(SCAN.0, SCAN.2).unwrap();
    let wrench = node.publisher::<WrenchStamped>(WRENCH.0, WRENCH.2).unwrap();
    let cmd = node.publisher::<Twist>(TWIST.0, TWIST.2).unwrap();
    let person = node
        .publisher::<Detection2DArray>(PERSON.0, PERSON.2)
        .unwrap();
    let img = node.publisher::<Image>(IMAGE.0, IMAGE.2).unwrap();
    let topics = [SCAN, WRENCH, TWIST, PERSON, IMAGE].map(peer_topic);
    let mut args = vec!["listen", "--seconds", "60"];
    for t in &topics {
        args.extend(["--topic", t.as_str()]);
    }
    let mut peer = Peer::start(&args);
    peer.ready();

    // The peer's readers have matched our writers; our writers may not yet know the
    // readers (discovery is not symmetric in time), so what has not arrived is sent again.
    let mut got: BTreeMap<String, Value> = BTreeMap::new();
    let mut rounds = 0;
    let started = Instant::now();
    while got.len() < 5 {
        rounds += 1;
        assert!(
            rounds <= 100,
            "after 100 sends the peer has only {:?}",
            got.keys()
        );
        let missing = |t: &str| !got.contains_key(t);
        if missing(SCAN.0) {
            scan.publish(sample_scan()).unwrap();
        }
        if missing(WRENCH.0) {
            wrench.publish(sample_wrench()).unwrap();
        }
        if missing(TWIST.0) {
            cmd.publish(sample_twist()).unwrap();
        }
        if missing(PERSON.0) {
            person.publish(sample_person()).unwrap();
        }
        if missing(IMAGE.0) {
            img.publish(sample_image()).unwrap();
        }
        let until = Instant::now() + Duration::from_millis(200);
        while let Some(line) = peer.line(until.saturating_duration_since(Instant::now())) {
            if let Some(Value::String(topic)) = line.get("topic") {
                got.entry(topic.clone()).or_insert(line["msg"].clone());
            }
        }
    }
    eprintln!(
        "figure: ready line -> all five received: {} send rounds, {:.0} ms",
        rounds,
        started.elapsed().as_secs_f64() * 1e3
    );
    assert_same_json("LaserScan", &laser_scan(&sample_scan()), &got[SCAN.0]);
    assert_same_json(
        "WrenchStamped",
        &wrench_stamped(&sample_wrench()),
        &got[WRENCH.0],
    );
    assert_same_json("Twist", &twist(&sample_twist()), &got[TWIST.0]);
    assert_same_json(
        "Detection2DArray",
        &detections(&sample_person()),
        &got[PERSON.0],
    );
    assert_same_json("Image", &image(&sample_image()), &got[IMAGE.0]);
}

/// Takes the first message of `sub` if none yet.
fn first<T: wavegate::ros2::msg::RosMessage + 'static>(
    sub: &mut Subscription<T>,
    slot: &mut Option<T>,
) {
    if slot.is_none() {
        match sub.next(Duration::from_millis(5)) {
            Received::Message(m) => *slot = Some(m),
            Received::Malformed(why) => panic!("{}: a malformed sample: {why}", sub.topic()),
            Received::TimedOut => {}
        }
    }
}

#[test]
fn cyclone_dds_messages_reach_rust_field_for_field() {
    if !isolated("cyclone_dds_messages_reach_rust_field_for_field") {
        return;
    }
    let mut node = node("wavegate_test_subscriber");
    let mut scan = node.subscription::<LaserScan>(SCAN.0, SCAN.2).unwrap();
    let mut wrench = node
        .subscription::<WrenchStamped>(WRENCH.0, WRENCH.2)
        .unwrap();
    let mut cmd = node.subscription::<Twist>(TWIST.0, TWIST.2).unwrap();
    let mut person = node
        .subscription::<Detection2DArray>(PERSON.0, PERSON.2)
        .unwrap();
    let mut img = node.subscription::<Image>(IMAGE.0, IMAGE.2).unwrap();

    let dir = tempfile::tempdir().expect("a temporary directory");
    let messages = dir.path().join("messages.jsonl");
    let mut file = std::fs::File::create(&messages).expect("a file");
    for (topic, msg) in [
        (SCAN.0, laser_scan(&sample_scan())),
        (WRENCH.0, wrench_stamped(&sample_wrench())),
        (TWIST.0, twist(&sample_twist())),
        (PERSON.0, detections(&sample_person())),
        (IMAGE.0, image(&sample_image())),
    ] {
        writeln!(file, "{{\"topic\":\"{topic}\",\"msg\":{}}}", to_json(&msg)).unwrap();
    }
    drop(file);
    let topics = [SCAN, WRENCH, TWIST, PERSON, IMAGE].map(peer_topic);
    // Best-effort has no repair: the peer sends the list every 100 ms for up to 30 s, and
    // the first copy of each is compared (the peer is stopped once all have come).
    let mut args = vec!["publish", "--repeat", "300", "--interval", "0.1", "--json"];
    args.push(messages.to_str().expect("a UTF-8 path"));
    for t in &topics {
        args.extend(["--topic", t.as_str()]);
    }
    let mut peer = Peer::start(&args);
    peer.ready();
    let started = Instant::now();
    let (mut s, mut w, mut c, mut p, mut i) = (None, None, None, None, None);
    while s.is_none() || w.is_none() || c.is_none() || p.is_none() || i.is_none() {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "after 30 s: scan {} wrench {} twist {} person {} image {}",
            s.is_some(),
            w.is_some(),
            c.is_some(),
            p.is_some(),
            i.is_some()
        );
        first(&mut scan, &mut s);
        first(&mut wrench, &mut w);
        first(&mut cmd, &mut c);
        first(&mut person, &mut p);
        first(&mut img, &mut i);
        while peer.line(Duration::ZERO).is_some() {}
    }
    eprintln!(
        "figure: ready line -> all five received in Rust: {:.0} ms",
        started.elapsed().as_secs_f64() * 1e3
    );
    assert_same(
        "LaserScan",
        &laser_scan(&sample_scan()),
        &laser_scan(&s.unwrap()),
    );
    assert_same(
        "WrenchStamped",
        &wrench_stamped(&sample_wrench()),
        &wrench_stamped(&w.unwrap()),
    );
    assert_same("Twist", &twist(&sample_twist()), &twist(&c.unwrap()));
    assert_same(
        "Detection2DArray",
        &detections(&sample_person()),
        &detections(&p.unwrap()),
    );
    assert_same("Image", &image(&sample_image()), &image(&i.unwrap()));
}

// --- wavegate hri --ros2 ----------------------------------------------------------------

/// Frame 0's stamp, in seconds (nanoseconds 0): the node's frame time is the stamp minus
/// the first stamp, so frame k stamped EPOCH + Duration::try_from_secs_f64(k / 30) has the
/// time `hri --frames` gives it, to the nanosecond.
const EPOCH: i32 = 1_700_000_000;
const FPS: f64 = 30.0;
/// The bundled 128x96 Foreman crops, a robot inside the frame.
const ROBOT: [&str; 4] = ["--robot", "64,80,6", "--heading", "-90"];

fn foreman_dir() -> PathBuf {
    repo().join("tests/data/foreman")
}

fn stamp_of(k: u64) -> Time {
    let d = Duration::try_from_secs_f64(k as f64 / FPS).expect("a duration");
    Time {
        sec: EPOCH + i32::try_from(d.as_secs()).expect("seconds"),
        nanosec: d.subsec_nanos(),
    }
}

fn stamp_in(line: &Value) -> (String, String) {
    let s = &line["header"]["stamp"];
    (
        s["sec"].as_str().unwrap_or("?").to_string(),
        s["nanosec"].as_str().unwrap_or("?").to_string(),
    )
}

fn key(t: &Time) -> (String, String) {
    (t.sec.to_string(), t.nanosec.to_string())
}

/// What `hri --frames` prints for the Foreman frames, and the library's scan of each.
struct Reference {
    lines: Vec<Value>,
    scans: Vec<wavegate::robot::PolarScan>,
}

fn reference() -> Reference {
    let out = Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .args(["--json", "hri", "--frames"])
        .arg(foreman_dir())
        .args(ROBOT)
        .args(["--fps", "30"])
        .output()
        .expect("wavegate runs");
    assert!(
        out.status.success(),
        "hri --frames: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(exact_json)
        .collect();
    let frames = read_grey_sequence(foreman_dir(), &Limits::default(), 1).expect("the frames");
    assert_eq!(
        (lines.len(), frames.len()),
        (8, 8),
        "the bundled Foreman frames"
    );
    // As src/cli/hri.rs sets the loop up for --fps 30 --heading -90, no gallery.
    let footprint = Footprint::Circle {
        centre: GridPoint::new(64.0, 80.0),
        radius: 6.0,
    };
    let mut options = HriOptions {
        frame_interval: 1.0 / 30.0,
        ..HriOptions::default()
    };
    options.obstacles.robot.heading = Some(Heading::from_degrees(-90.0).expect("a heading"));
    options.identity.window = 5;
    options.identity.min_votes = 3;
    let (w, h) = frames[0].dims();
    let mut hri = Hri::without_gallery(&footprint, w, h, &options).expect("the loop");
    let scans = frames
        .iter()
        .enumerate()
        .map(|(k, f)| {
            hri.step(f, FrameInfo::recorded(k as u64, FPS))
                .expect("a step");
            hri.reading().report.scan.clone()
        })
        .collect();
    Reference { lines, scans }
}

/// What one run of `hri --ros2` said and what the peer saw.
struct NodeRun {
    ready: Value,
    frames: Vec<Value>,
    summary: Value,
    stderr: Vec<String>,
    /// The peer's lines: published, published_bad, topic samples, done.
    peer: Vec<Value>,
}

/// `wavegate --json hri --ros2 ... --count 8`, fed by `publish-images` (lockstep, the
/// scan and force read in the same participant) with `peer_extra` options.
fn run_hri_node(peer_extra: &[&str]) -> NodeRun {
    let mut node = Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .args(["--json", "hri", "--ros2", "--ros-localhost-only"])
        .args(ROBOT)
        .args(["--fps", "30", "--count", "8", "--idle", "60000"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("wavegate runs");
    let stdout = node.stdout.take().expect("stdout");
    let stderr = node.stderr.take().expect("stderr");
    let (tx, lines) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let errors = std::thread::spawn(move || {
        BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
            .collect::<Vec<_>>()
    });
    let ready = exact_json(
        &lines
            .recv_timeout(Duration::from_secs(60))
            .expect("the node's ready line"),
    );
    let dir = foreman_dir();
    let mut args = vec!["publish-images", "--frames", dir.to_str().expect("UTF-8")];
    args.extend(["--rate", "30", "--epoch", "1700000000", "--lockstep"]);
    args.extend([
        "--listen",
        "/wavegate/scan:sensor_msgs/LaserScan:best-effort",
    ]);
    args.extend([
        "--listen",
        "/wavegate/force:geometry_msgs/WrenchStamped:reliable",
    ]);
    args.extend(["--after", "0.5"]);
    args.extend_from_slice(peer_extra);
    let mut peer = Peer::start(&args);
    peer.ready();
    let peer_lines = peer.rest(Duration::from_secs(120));
    let status = node.wait().expect("the node exits");
    let stderr = errors.join().expect("stderr read");
    assert!(
        status.success(),
        "hri --ros2: {status}\n{}",
        stderr.join("\n")
    );
    let mut out: Vec<Value> = lines.try_iter().map(|l| exact_json(&l)).collect();
    let summary = out.pop().expect("the summary line");
    NodeRun {
        ready,
        frames: out,
        summary,
        stderr,
        peer: peer_lines,
    }
}

/// Checks the node's answers to the 8 Foreman frames against `hri --frames` and the
/// library; returns how many the peer had to wait for (none expected) for the report.
fn check_answers(run: &NodeRun, reference: &Reference, what: &str) {
    // The peer stamped the frames as Rust's Duration does (a precondition of the rest).
    let published: Vec<&Value> = run
        .peer
        .iter()
        .filter(|l| l.get("published").is_some())
        .collect();
    assert_eq!(
        published.len(),
        8,
        "{what}: the peer published {}",
        published.len()
    );
    for (k, line) in published.iter().enumerate() {
        let s = &line["stamp"];
        assert_eq!(
            (s["sec"].as_str().unwrap(), s["nanosec"].as_str().unwrap()),
            (
                stamp_of(k as u64).sec.to_string().as_str(),
                stamp_of(k as u64).nanosec.to_string().as_str()
            ),
            "{what}: the peer's stamp of frame {k}"
        );
    }
    // The JSON lines: the same objects as hri --frames prints (all but the step time).
    assert_eq!(run.frames.len(), 8, "{what}: {:?}", run.frames);
    for (k, (got, want)) in run.frames.iter().zip(&reference.lines).enumerate() {
        let (mut got, mut want) = (got.clone(), want.clone());
        got.as_object_mut().unwrap().remove("ms");
        want.as_object_mut().unwrap().remove("ms");
        assert_eq!(
            got, want,
            "{what}: frame {k}'s line differs from hri --frames'"
        );
    }
    let samples = |topic: &str| -> BTreeMap<(String, String), Value> {
        run.peer
            .iter()
            .filter(|l| l["topic"] == topic)
            .map(|l| (stamp_in(&l["msg"]), l["msg"].clone()))
            .collect()
    };
    let scans = samples("/wavegate/scan");
    let forces = samples("/wavegate/force");
    // One answer per image: none stepped twice (a frame is sent again only when nothing
    // answered it), none lost (the force is reliable; a scan lost is reported here).
    for topic in ["/wavegate/scan", "/wavegate/force"] {
        let n = run.peer.iter().filter(|l| l["topic"] == topic).count();
        assert_eq!(n, 8, "{what}: {n} messages on {topic} for 8 images");
    }
    let again = run
        .peer
        .iter()
        .filter(|l| l.get("republished").is_some())
        .count();
    eprintln!("figure: {what}: {again} images sent again (dropped before the node knew the peer)");
    for k in 0..8u64 {
        let header = Header {
            stamp: stamp_of(k),
            frame_id: "base_link".into(),
        };
        let polar = &reference.scans[k as usize];
        let scan = LaserScan {
            header: header.clone(),
            angle_min: polar.angle_min,
            angle_max: polar.angle_max,
            angle_increment: polar.angle_increment,
            time_increment: 0.0,
            scan_time: 1.0 / 30.0f32,
            range_min: polar.range_min,
            range_max: polar.range_max,
            ranges: polar.ranges.clone(),
            intensities: vec![],
        };
        let got = scans
            .get(&key(&header.stamp))
            .unwrap_or_else(|| panic!("{what}: no scan for frame {k}"));
        assert_same_json(
            &format!("{what}: frame {k}'s LaserScan"),
            &laser_scan(&scan),
            got,
        );
        // The force exactly as hri --frames prints it (an f32, widened).
        let printed = &reference.lines[k as usize]["force"];
        let component = |c: &str| -> f64 {
            let text = printed[c].as_str().expect("a number");
            f64::from(text.parse::<f32>().expect("an f32"))
        };
        let wrench = WrenchStamped {
            header: header.clone(),
            wrench: Wrench {
                force: Vector3 {
                    x: component("fx"),
                    y: component("fy"),
                    z: 0.0,
                },
                torque: Vector3::default(),
            },
        };
        let got = forces
            .get(&key(&header.stamp))
            .unwrap_or_else(|| panic!("{what}: no force for frame {k}"));
        let mut differences = Vec::new();
        diff_json(
            "WrenchStamped",
            &wrench_stamped(&wrench),
            got,
            &mut differences,
        );
        if !differences.is_empty() {
            // Report by how much, in units in the last place of the f32 printed.
            for (c, axis) in [("fx", "x"), ("fy", "y")] {
                let want = component(c);
                let got: f64 = got["wrench"]["force"][axis]
                    .as_str()
                    .unwrap()
                    .parse()
                    .unwrap();
                eprintln!(
                    "{what}: frame {k} force.{axis} {got:e} vs printed {want:e}: {:.3} f32 ulps",
                    (got - want)
                        / f64::from(f32::EPSILON * (want.abs() as f32).max(f32::MIN_POSITIVE))
                );
            }
            panic!(
                "{what}: frame {k}'s force differs:\n  {}",
                differences.join("\n  ")
            );
        }
    }
    let extra_scans = scans.len().saturating_sub(8);
    assert_eq!(
        extra_scans, 0,
        "{what}: answers to images not sent: {scans:?}"
    );
}

#[test]
fn hri_node_answers_each_image_as_hri_frames_does() {
    if !isolated("hri_node_answers_each_image_as_hri_frames_does") {
        return;
    }
    let reference = reference();
    for encoding in ["mono8", "rgb8", "bgr8", "yuyv"] {
        let started = Instant::now();
        let run = run_hri_node(&["--encoding", encoding]);
        let what = format!("hri --ros2 ({encoding})");
        let r = &run.ready;
        assert_eq!(r["message"], "ready", "{r}");
        assert_eq!(r["schema_version"], "1", "{r}");
        assert_eq!(r["node"], "wavegate_hri", "{r}");
        assert_eq!(r["domain_id"], "0", "{r}");
        assert_eq!(r["localhost_only"], "true", "{r}");
        assert_eq!(
            r["subscribed"],
            serde_json::json!([{"topic": "/camera/image_raw", "type": "sensor_msgs/Image",
                                "qos": "sensor-data"}]),
            "{r}"
        );
        let publishing: Vec<(&str, &str, &str)> = r["publishing"]
            .as_array()
            .expect("publishing")
            .iter()
            .map(|e| {
                (
                    e["topic"].as_str().unwrap(),
                    e["type"].as_str().unwrap(),
                    e["qos"].as_str().unwrap(),
                )
            })
            .collect();
        assert_eq!(
            publishing,
            [
                ("/wavegate/scan", "sensor_msgs/LaserScan", "sensor-data"),
                ("/wavegate/force", "geometry_msgs/WrenchStamped", "reliable"),
                (
                    "/wavegate/person",
                    "vision_msgs/Detection2DArray",
                    "reliable"
                ),
            ],
            "{r}"
        );
        check_answers(&run, &reference, &what);
        let s = &run.summary;
        assert_eq!(s["message"], "summary", "{s}");
        assert_eq!(
            (&s["images"], &s["stepped"]),
            (&"8".into(), &"8".into()),
            "{s}"
        );
        assert_eq!(s["refused"], serde_json::json!({}), "{s}");
        assert_eq!(s["malformed"], "0", "{s}");
        assert_eq!(s["publish_errors"], "0", "{s}");
        assert!(run.stderr.is_empty(), "{what} said: {:?}", run.stderr);
        eprintln!(
            "figure: {what}: 8 images answered in lockstep in {:.0} ms (node start included)",
            started.elapsed().as_secs_f64() * 1e3
        );
    }
}

#[test]
fn hri_node_refuses_bad_images_in_one_line_each_and_goes_on() {
    if !isolated("hri_node_refuses_bad_images_in_one_line_each_and_goes_on") {
        return;
    }
    let reference = reference();
    // The three bad images come between frames 3 and 4.
    let run = run_hri_node(&["--encoding", "mono8", "--bad-before", "4"]);
    let bad: Vec<&str> = run
        .peer
        .iter()
        .filter_map(|l| l.get("published_bad").and_then(Value::as_str))
        .collect();
    assert_eq!(bad, ["data-length", "encoding", "too-large"]);
    // Refusals do not move the node's clock: frames 4..7 are answered as without them.
    check_answers(&run, &reference, "hri --ros2 with bad images");
    let s = &run.summary;
    assert_eq!(
        (&s["images"], &s["stepped"]),
        (&"11".into(), &"8".into()),
        "{s}"
    );
    assert_eq!(
        s["refused"],
        serde_json::json!({"data-length": "1", "encoding": "1", "too-large": "1"}),
        "{s}"
    );
    assert_eq!(s["malformed"], "0", "{s}");
    assert_eq!(
        run.stderr.len(),
        3,
        "one line per refused image: {:?}",
        run.stderr
    );
    for (line, names) in run.stderr.iter().zip([
        ["image 4 ", "12283 bytes of data"],
        ["image 5 ", "\"mono16\""],
        ["image 6 ", "20000x20000"],
    ]) {
        assert!(line.contains("refused"), "{line}");
        for n in names {
            assert!(line.contains(n), "{line:?} does not say {n:?}");
        }
    }
}

// --- wavegate station --ros2 ------------------------------------------------------------

fn is_zero_twist(msg: &Value) -> bool {
    ["linear", "angular"].iter().all(|part| {
        ["x", "y", "z"].iter().all(|axis| {
            msg[*part][*axis]
                .as_str()
                .and_then(|s| s.parse::<f64>().ok())
                == Some(0.0)
        })
    })
}

/// A station with --ros2, the peer on cmd_vel and force, the Foreman stream and a page:
/// the enable held (drive twists), released (a zero twist), held, the page closed (a zero
/// twist). `cycles` press-and-close rounds, one page each; returns the close -> zero
/// twist times (ms).
fn station_close_cycles(cycles: usize) -> Vec<f64> {
    use crate::station::{Page, Station, send};
    let station = Station::start_with(&[
        "--robot",
        "64,80,8",
        "--heading",
        "90",
        "--deadline",
        "100",
        "--ros2",
        "--ros-localhost-only",
    ]);
    let mut peer = Peer::start(&[
        "listen",
        "--seconds",
        "600",
        "--topic",
        "/cmd_vel:geometry_msgs/Twist:reliable",
        "--topic",
        "/wavegate/force:geometry_msgs/WrenchStamped:reliable",
    ]);
    peer.ready();
    let sender = send(station.listen, 150 + 90 * cycles);
    let mut twists: Vec<(i64, Value)> = Vec::new();
    let mut forces = 0;
    let mut drain = |peer: &mut Peer, wait: Duration, twists: &mut Vec<(i64, Value)>| {
        let until = Instant::now() + wait;
        while let Some(l) = peer.line(until.saturating_duration_since(Instant::now())) {
            match l["topic"].as_str() {
                Some("/cmd_vel") => twists.push((
                    l["mono_ns"].as_str().unwrap().parse().unwrap(),
                    l["msg"].clone(),
                )),
                Some("/wavegate/force") => forces += 1,
                _ => {}
            }
        }
    };
    let mut figures = Vec::new();
    for cycle in 0..cycles {
        let (mut page, hello) = Page::open(station.http);
        assert_eq!(hello["commands"], true, "{hello}");
        let waiting = Instant::now();
        while page.states.is_empty() {
            assert!(
                waiting.elapsed() < Duration::from_secs(20),
                "no frame reached the page"
            );
            page.hold(0.0, false, Duration::from_millis(50));
        }
        page.hold(0.0, false, Duration::from_millis(200));
        twists.clear();
        page.hold(0.3, true, Duration::from_millis(500));
        drain(&mut peer, Duration::from_millis(100), &mut twists);
        let driving = std::mem::take(&mut twists);
        assert!(
            driving.iter().any(|(_, m)| !is_zero_twist(m)),
            "cycle {cycle}: no non-zero twist while the enable was held: {driving:?}"
        );
        for (_, m) in &driving {
            let x: f64 = m["linear"]["x"].as_str().unwrap().parse().unwrap();
            assert!((0.0..=0.3 + 1e-6).contains(&x), "cycle {cycle}: {m}");
        }
        page.hold(0.3, false, Duration::from_millis(300));
        drain(&mut peer, Duration::from_millis(200), &mut twists);
        let released = std::mem::take(&mut twists);
        assert!(
            released.last().is_some_and(|(_, m)| is_zero_twist(m)),
            "cycle {cycle}: no zero twist on release: {released:?}"
        );
        page.hold(0.2, true, Duration::from_millis(300));
        drain(&mut peer, Duration::ZERO, &mut twists);
        twists.clear();
        let closed_at = monotonic_ns();
        page.close();
        drain(&mut peer, Duration::from_millis(1000), &mut twists);
        let zero = twists
            .iter()
            .find(|(at, m)| *at >= closed_at && is_zero_twist(m))
            .unwrap_or_else(|| {
                panic!("cycle {cycle}: no zero twist after the page closed: {twists:?}")
            });
        assert!(
            twists.last().is_some_and(|(_, m)| is_zero_twist(m)),
            "cycle {cycle}: the robot was left moving: {twists:?}"
        );
        let ms = (zero.0 - closed_at) as f64 / 1e6;
        eprintln!("figure: station --ros2 page closed -> zero cmd_vel at the peer {ms:.2} ms");
        figures.push(ms);
    }
    drain(&mut peer, Duration::ZERO, &mut twists);
    assert!(forces > 0, "no force on /wavegate/force");
    let summary = station.terminate();
    assert_eq!(summary["stopped_by"], "signal", "{summary}");
    let _ = sender.join();
    figures
}

#[test]
fn station_node_sends_twists_and_a_zero_twist_when_the_page_closes() {
    if !isolated("station_node_sends_twists_and_a_zero_twist_when_the_page_closes") {
        return;
    }
    station_close_cycles(1);
}

/// The figure for the note: page close -> zero cmd_vel at the peer, several runs
/// (`cargo test --release --features ros2 --test it ros2 -- --ignored --nocapture`).
#[test]
#[ignore = "a measurement: run by hand"]
fn station_node_close_to_zero_twist_figures() {
    if !isolated("station_node_close_to_zero_twist_figures") {
        return;
    }
    let mut ms = station_close_cycles(8);
    ms.sort_by(f64::total_cmp);
    eprintln!(
        "figure: page closed -> zero cmd_vel, {} runs: min {:.2} median {:.2} max {:.2} ms; load {}",
        ms.len(),
        ms[0],
        ms[ms.len() / 2],
        ms[ms.len() - 1],
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
}
