//! `wavegate station` end to end on loopback, with a plain WebSocket client as the page:
//! the robot's stream comes from `wavegate teleop send`, the page gets the hello, the
//! states and the frames (their pixels are the sent frames'), and the operator's inputs
//! become datagrams at `--cmd-to` under the dead-man rule: drive while the enable is held,
//! one stop when it is released, when the page closes, when the link is lost and when the
//! station is stopped by SIGTERM, and nothing after a stop.

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};
use wavegate::Plane;
use wavegate::imageio::{Limits, read_grey};
use wavegate::station::wire::decode_frame;

use crate::cli_edges::assert_one_line_error;

fn foreman() -> Vec<(PathBuf, Plane<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/foreman");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/data/foreman")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 8, "the bundled Foreman frames");
    files
        .into_iter()
        .map(|p| {
            let frame = read_grey(&p, &Limits::default()).expect("a Foreman frame");
            (p, frame)
        })
        .collect()
}

/// Milliseconds since the first call: the test's clock for the figures it reports.
fn clock_ms() -> f64 {
    static EPOCH: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    EPOCH.get_or_init(Instant::now).elapsed().as_secs_f64() * 1e3
}

fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free port")
        .port()
}

/// A running `wavegate --json station`, killed on drop; its ready line read.
pub(crate) struct Station {
    child: Child,
    pub(crate) http: SocketAddr,
    pub(crate) listen: SocketAddr,
    stdout: mpsc::Receiver<String>,
}

impl Station {
    /// For the bundled Foreman frames (128x96): the robot low in the middle, facing up.
    fn start(extra: &[&str]) -> Station {
        let mut args = vec!["--robot", "64,80,8", "--heading", "90", "--deadline", "100"];
        args.extend_from_slice(extra);
        Station::start_with(&args)
    }

    /// `wavegate --json station --listen (a free port) --http 127.0.0.1:0 args...`.
    pub(crate) fn start_with(args: &[&str]) -> Station {
        // Port 0: the ready line says which port the station bound (a port picked here and
        // released could be taken by a parallel test before the station binds it).
        let mut child = Command::new(env!("CARGO_BIN_EXE_wavegate"))
            .args(["--json", "station", "--listen", "127.0.0.1:0"])
            .args(["--http", "127.0.0.1:0"])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("the wavegate binary runs");
        let stdout: ChildStdout = child.stdout.take().expect("piped stdout");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let ready = rx
            .recv_timeout(Duration::from_secs(30))
            .expect("the station prints its ready line");
        let ready: serde_json::Value = serde_json::from_str(&ready).expect("a JSON ready line");
        assert!(ready.get("error").is_none(), "the station failed: {ready}");
        let http = ready["http"]
            .as_str()
            .expect("http")
            .parse()
            .expect("an address");
        let listen = ready["listen"]
            .as_str()
            .expect("listen")
            .parse()
            .expect("an address");
        Station {
            child,
            http,
            listen,
            stdout: rx,
        }
    }

    /// Sends SIGTERM and returns the summary line (the station must exit 0).
    pub(crate) fn terminate(mut self) -> serde_json::Value {
        let pid = i32::try_from(self.child.id()).expect("a pid");
        // SAFETY: kill(2) on our own child's pid, with a valid signal number.
        assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
        let status = self.child.wait().expect("the station exits");
        assert!(status.success(), "station exit: {status}");
        let summary = self
            .stdout
            .recv_timeout(Duration::from_secs(10))
            .expect("the summary line");
        serde_json::from_str(&summary).expect("a JSON summary")
    }
}

impl Drop for Station {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `wavegate teleop send` of the Foreman frames, `count` frames at 30 fps, on a thread.
pub(crate) fn send(to: SocketAddr, count: usize) -> std::thread::JoinHandle<()> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/foreman");
    std::thread::spawn(move || {
        let out = Command::new(env!("CARGO_BIN_EXE_wavegate"))
            .args(["teleop", "send", "--dir"])
            .arg(dir)
            .args(["--to", &to.to_string(), "--count", &count.to_string()])
            .output()
            .expect("teleop send runs");
        assert!(
            out.status.success(),
            "teleop send: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    })
}

/// The operator's page, played by a WebSocket client.
pub(crate) struct Page {
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    seq: u64,
    pub(crate) states: Vec<serde_json::Value>,
    frames: Vec<wavegate::station::wire::DecodedFrame>,
    commands: Vec<serde_json::Value>,
}

impl Page {
    pub(crate) fn open(http: SocketAddr) -> (Page, serde_json::Value) {
        let (mut ws, _) =
            tungstenite::connect(format!("ws://{http}/ws")).expect("the page's WebSocket");
        if let MaybeTlsStream::Plain(s) = ws.get_mut() {
            s.set_read_timeout(Some(Duration::from_millis(20)))
                .expect("a read timeout");
        }
        let hello = loop {
            match ws.read() {
                Ok(Message::Text(t)) => break serde_json::from_str(&t).expect("JSON hello"),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if e.kind() == std::io::ErrorKind::WouldBlock
                        || e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) => panic!("no hello: {e}"),
            }
        };
        let page = Page {
            ws,
            seq: 0,
            states: Vec::new(),
            frames: Vec::new(),
            commands: Vec::new(),
        };
        (page, hello)
    }

    /// Reads what came for `time`.
    pub(crate) fn pump(&mut self, time: Duration) {
        let end = Instant::now() + time;
        while Instant::now() < end {
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    let v: serde_json::Value = serde_json::from_str(&t).expect("JSON text");
                    match v["type"].as_str() {
                        Some("state") => {
                            let mut v = v;
                            v["_at_ms"] = clock_ms().into();
                            self.states.push(v);
                        }
                        Some("command") => self.commands.push(v),
                        _ => {}
                    }
                }
                Ok(Message::Binary(b)) => {
                    self.frames.push(decode_frame(&b).expect("a frame message"));
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if e.kind() == std::io::ErrorKind::WouldBlock
                        || e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) => panic!("the page's socket failed: {e}"),
            }
        }
    }

    fn input(&mut self, linear: f32, enable: bool) {
        self.seq += 1;
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .expect("after 1970")
            .as_secs_f64()
            * 1e3;
        let msg = serde_json::json!({
            "type": "input", "seq": self.seq, "linear": linear, "angular": 0.0,
            "enable": enable, "t": t,
        });
        self.ws
            .send(Message::text(msg.to_string()))
            .expect("the input is sent");
    }

    /// Holds the input for `time`, resending it every 50 ms as the page does.
    pub(crate) fn hold(&mut self, linear: f32, enable: bool, time: Duration) {
        let end = Instant::now() + time;
        while Instant::now() < end {
            self.input(linear, enable);
            self.pump(Duration::from_millis(50));
        }
    }

    /// Keeps the enable released (an input every 50 ms) until one of the states after the
    /// first `skip` is `wanted`; fails with `missing` after 20 s.
    fn wait_for_state(
        &mut self,
        skip: usize,
        wanted: impl Fn(&serde_json::Value) -> bool,
        missing: &str,
    ) {
        let waiting = Instant::now();
        while !self.states[skip..].iter().any(&wanted) {
            assert!(waiting.elapsed() < Duration::from_secs(20), "{missing}");
            self.hold(0.0, false, Duration::from_millis(50));
        }
    }

    pub(crate) fn close(mut self) {
        let _ = self.ws.close(None);
        let _ = self.ws.flush();
    }
}

/// The robot's end of `--cmd-to`: a thread receives the datagrams as they come (each
/// stamped with the test's clock in `_at_ms`).
struct Robot {
    addr: SocketAddr,
    got: std::sync::Arc<std::sync::Mutex<Vec<serde_json::Value>>>,
}

impl Robot {
    fn bind() -> Robot {
        let socket = UdpSocket::bind("127.0.0.1:0").expect("a UDP socket");
        let addr = socket.local_addr().expect("bound");
        let got = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let sink = std::sync::Arc::clone(&got);
        std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            while let Ok(n) = socket.recv(&mut buf) {
                let mut v: serde_json::Value =
                    serde_json::from_slice(&buf[..n]).expect("a JSON datagram");
                v["_at_ms"] = clock_ms().into();
                sink.lock().expect("the robot's list").push(v);
            }
        });
        Robot { addr, got }
    }

    fn addr(&self) -> String {
        self.addr.to_string()
    }

    /// The datagrams that came so far and within `time` more.
    fn take(&self, time: Duration) -> Vec<serde_json::Value> {
        std::thread::sleep(time);
        std::mem::take(&mut *self.got.lock().expect("the robot's list"))
    }
}

fn reasons(datagrams: &[serde_json::Value]) -> Vec<&str> {
    datagrams
        .iter()
        .map(|d| d["reason"].as_str().expect("a reason"))
        .collect()
}

#[test]
fn the_page_gets_the_stream_and_drives_only_while_the_enable_is_held() {
    let robot = Robot::bind();
    let station = Station::start(&["--cmd-to", &robot.addr()]);
    let sender = send(station.listen, 150);
    let (mut page, hello) = Page::open(station.http);
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["mode"], "live");
    assert_eq!(hello["commands"], true);
    page.pump(Duration::from_millis(1500));
    assert!(!page.frames.is_empty(), "no frame reached the page");
    assert!(!page.states.is_empty(), "no state reached the page");

    // The pixels the page gets are the frames that were sent (luma travels exactly).
    let sent = foreman();
    let real: Vec<_> = page.frames.iter().filter(|f| f.kind == 0).collect();
    assert!(!real.is_empty(), "no real frame");
    for f in &real {
        assert_eq!(f.grey.dims(), (128, 96));
        assert!(
            sent.iter().any(|(_, s)| *s == f.grey),
            "frame {} is none of the frames sent",
            f.frame
        );
        assert!(
            f.edges.is_some() && f.distance.is_some(),
            "a real frame's layers"
        );
    }
    let state = &page.states[page.states.len() - 1];
    for key in [
        "shown", "link", "force", "packets", "frames", "overlay", "scan",
    ] {
        assert!(!state[key].is_null(), "state without {key}: {state}");
    }

    // Nothing moves without the enable.
    page.hold(0.3, false, Duration::from_millis(300));
    assert!(robot.take(Duration::from_millis(100)).is_empty());

    // Held: drive commands, clamped, in order; released: one stop, then nothing.
    page.hold(0.3, true, Duration::from_millis(500));
    let driving = robot.take(Duration::from_millis(50));
    assert!(driving.len() >= 3, "{driving:?}");
    assert!(
        reasons(&driving).iter().all(|r| *r == "drive"),
        "{driving:?}"
    );
    let seqs: Vec<u64> = driving.iter().map(|d| d["seq"].as_u64().unwrap()).collect();
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "{seqs:?}");
    for d in &driving {
        let linear = d["linear"].as_f64().unwrap();
        assert!((0.0..=0.3 + 1e-6).contains(&linear), "{d}");
        assert_eq!(d["stop"], false);
    }
    page.hold(0.3, false, Duration::from_millis(400));
    let after = robot.take(Duration::from_millis(100));
    assert_eq!(reasons(&after), ["released"], "{after:?}");
    assert_eq!(after[0]["linear"], 0.0);
    assert_eq!(after[0]["stop"], true);

    // The page sees the datagrams it caused.
    assert!(page.commands.iter().any(|c| c["reason"] == "released"));

    // Driving again, then the page closes: one stop.
    page.hold(0.2, true, Duration::from_millis(300));
    let closed_at = clock_ms();
    page.close();
    let closing = robot.take(Duration::from_millis(400));
    let r = reasons(&closing);
    assert_eq!(r.last(), Some(&"page-closed"), "{closing:?}");
    let stop_at = closing
        .last()
        .and_then(|d| d["_at_ms"].as_f64())
        .unwrap_or(f64::NAN);
    eprintln!(
        "figure: page closed -> stop datagram {:.1} ms",
        stop_at - closed_at
    );
    assert!(
        r[..r.len() - 1].iter().all(|r| *r == "drive"),
        "{closing:?}"
    );

    let summary = station.terminate();
    assert_eq!(summary["stopped_by"], "signal");
    assert!(summary["frames"]["real"].as_u64().unwrap() > 0);
    // Stopped by SIGTERM: a last stop went out.
    let last = robot.take(Duration::from_millis(200));
    assert_eq!(reasons(&last), ["shutdown"], "{last:?}");
    sender.join().expect("the sender");
}

#[test]
fn a_lost_link_stops_the_robot_and_a_held_enable_does_not_restart_it() {
    let robot = Robot::bind();
    let station = Station::start(&["--cmd-to", &robot.addr(), "--link-timeout", "300"]);
    // About 1.3 s of video, then the robot's sender is gone.
    let sender = send(station.listen, 40);
    let (mut page, _) = Page::open(station.http);
    // The enable pressed once frames come (pressed before, it would need a re-press).
    page.wait_for_state(0, |_| true, "no frame reached the page");
    let start = Instant::now();
    let mut got = Vec::new();
    // The operator holds the enable all along.
    while start.elapsed() < Duration::from_secs(4) {
        page.hold(0.4, true, Duration::from_millis(100));
        got.extend(robot.take(Duration::from_millis(1)));
    }
    sender.join().expect("the sender");
    let r = reasons(&got);
    let lost = r
        .iter()
        .position(|r| *r == "link-lost")
        .unwrap_or_else(|| panic!("no link-lost stop: {r:?}"));
    assert!(lost > 0 && r[..lost].iter().all(|r| *r == "drive"), "{r:?}");
    // After the stop, nothing: the held enable does not restart the robot.
    assert_eq!(r.len(), lost + 1, "{r:?}");
    // When the stop came after the last frame the page got (reported, not asserted).
    let last_real = page
        .states
        .iter()
        .rev()
        .find(|s| s["shown"] != "predicted")
        .and_then(|s| s["_at_ms"].as_f64());
    if let (Some(t), Some(stop)) = (last_real, got[lost]["_at_ms"].as_f64()) {
        eprintln!(
            "figure: last frame on the page -> link-lost stop {:.1} ms",
            stop - t
        );
    }
    drop(station);
}

#[test]
fn bad_station_arguments_are_one_line_and_exit_2() {
    let robot = "--robot=64,80,8";
    for (args, flag) in [
        (
            vec!["station", "--listen", "127.0.0.1:0", robot],
            "--heading",
        ),
        (
            vec![
                "station",
                "--listen",
                "127.0.0.1:0",
                robot,
                "--assist",
                "off",
                "--max-linear=-1",
            ],
            "--max-linear",
        ),
        (
            vec![
                "station",
                "--listen",
                "127.0.0.1:0",
                robot,
                "--heading",
                "90",
                "--fps",
                "0",
            ],
            "--fps",
        ),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_wavegate"))
            .args(&args)
            .output()
            .expect("the wavegate binary runs");
        assert_one_line_error(&out, flag, &[]);
    }
    // A taken HTTP port is refused before anything runs.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("a TCP port");
    let addr = taken.local_addr().expect("bound").to_string();
    let out = Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .args([
            "station",
            "--listen",
            "127.0.0.1:0",
            robot,
            "--assist",
            "off",
        ])
        .args(["--http", &addr])
        .output()
        .expect("the wavegate binary runs");
    assert_one_line_error(&out, "--http", &[]);
}

/// A stand-in robot: `wavegate teleop send --cmd-listen`, sending `count` Foreman frames to
/// `to` and obeying the station's commands on `cmd`; its stdout lines when it is done.
fn robot_sender(
    to: SocketAddr,
    cmd: SocketAddr,
    count: usize,
) -> std::thread::JoinHandle<Vec<serde_json::Value>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/foreman");
    std::thread::spawn(move || {
        let out = Command::new(env!("CARGO_BIN_EXE_wavegate"))
            .args(["--json", "teleop", "send", "--dir"])
            .arg(dir)
            .args(["--to", &to.to_string(), "--count", &count.to_string()])
            .args(["--cmd-listen", &cmd.to_string()])
            .output()
            .expect("teleop send runs");
        assert!(
            out.status.success(),
            "teleop send: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| serde_json::from_str(l).expect("JSON lines"))
            .collect()
    })
}

/// Issue 16's chain on loopback: the stand-in robot → a relay losing 10% → the station ←
/// the page; the robot obeys the page's commands; then the robot's sender stops (the
/// station sends link-lost) and a new one starts: the page gets real frames again and
/// drives again after a re-press; the recording is finished when the station stops.
#[test]
fn robot_relay_station_and_page_survive_loss_and_a_sender_restart() {
    let tmp = tempfile::tempdir().expect("a temporary directory");
    let record = tmp.path().join("session.mcap");
    let cmd: SocketAddr = format!("127.0.0.1:{}", free_udp_port())
        .parse()
        .expect("an address");
    let station = Station::start(&[
        "--cmd-to",
        &cmd.to_string(),
        "--record",
        record.to_str().expect("a UTF-8 path"),
    ]);
    let relay_in: SocketAddr = format!("127.0.0.1:{}", free_udp_port())
        .parse()
        .expect("an address");
    let mut relay = Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .args(["teleop", "relay", "--listen", &relay_in.to_string()])
        .args([
            "--to",
            &station.listen.to_string(),
            "--loss",
            "10%",
            "--seed",
            "7",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the relay runs");
    std::thread::sleep(Duration::from_millis(300));

    let (mut page, _) = Page::open(station.http);
    let first = robot_sender(relay_in, cmd, 75);
    page.wait_for_state(0, |_| true, "no frame reached the page");
    page.hold(0.25, true, Duration::from_millis(1200));
    page.hold(0.0, false, Duration::from_millis(100));
    let obeyed = first.join().expect("the first sender");
    let drives = obeyed
        .iter()
        .filter(|l| l["type"] == "command" && l["reason"] == "drive")
        .count();
    assert!(drives >= 5, "the robot obeyed {drives} drives: {obeyed:?}");
    assert!(
        obeyed.iter().any(|l| l["reason"] == "released"),
        "{obeyed:?}"
    );
    let states_before = page.states.len();

    // A new sender (a new SSRC, its timestamps anywhere) after a second of silence.
    page.hold(0.0, false, Duration::from_millis(1000));
    let second = robot_sender(relay_in, cmd, 75);
    page.wait_for_state(
        states_before,
        |s| s["shown"] == "real" && s["link"] == "up",
        "the page got no real frame after the restart",
    );
    // The new stream settles (a press while the link is down would need a re-press).
    page.hold(0.0, false, Duration::from_millis(200));
    page.hold(0.25, true, Duration::from_millis(800));
    page.hold(0.0, false, Duration::from_millis(100));
    let obeyed = second.join().expect("the second sender");
    let relocks = page.states.last().expect("states")["packets"]["relocks"]
        .as_u64()
        .expect("relocks");
    let summary = station.terminate();
    assert!(
        obeyed.iter().any(|l| l["reason"] == "drive"),
        "the restarted robot obeyed no drive: {obeyed:?}; station: {summary}"
    );
    assert!(relocks >= 1, "the station did not take the new sender over");

    let _ = relay.kill();
    let _ = relay.wait();
    assert!(
        summary["recording"]["frames"].as_u64().unwrap_or(0) > 0,
        "{summary}"
    );
    // A finished MCAP file starts and ends with the format's magic.
    let bytes = std::fs::read(&record).expect("the recording");
    let magic = b"\x89MCAP0\r\n";
    assert!(
        bytes.starts_with(magic) && bytes.ends_with(magic),
        "an unfinished recording"
    );
}
