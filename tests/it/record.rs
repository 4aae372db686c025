//! `wavegate replay` on the built binary: a recording written here with the `mcap` crate
//! (by the format's spec, not by our recorder) plays into the page's WebSocket frame by frame,
//! and bad files (missing, foreign, empty, cut short, without the station's state channel)
//! are refused with one line and exit code 2.
//!
//! Traffic stays on 127.0.0.1; every process is bounded in time (`wait_bounded`).

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, BufWriter};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use base64::Engine as _;
use serde_json::{Value, json};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;
use wavegate::Plane;
use wavegate::station::wire::decode_frame;

use crate::teleop::{BIN, wait_bounded};

const W: usize = 24;
const H: usize = 16;

fn picture(n: u64) -> Plane<u8> {
    Plane::from_fn(W, H, |x, y| (x * 3 + y * 11 + 40 * n as usize) as u8)
}

/// A recording as `wavegate station --record` lays it out (the two channels replay needs,
/// `foxglove.RawImage` by Foxglove's JSON form), 33 ms apart; `state` false leaves the state
/// channel out.
fn write_recording(path: &Path, frames: u64, state: bool) {
    let file = std::fs::File::create(path).expect("create the recording");
    let mut w = mcap::Writer::new(BufWriter::new(file)).expect("an MCAP writer");
    let schema = |w: &mut mcap::Writer<_>, name: &str| {
        w.add_schema(name, "jsonschema", br#"{"type":"object"}"#)
            .expect("a schema")
    };
    let s = schema(&mut w, "wavegate.StationFrame");
    let topic = if state { "/wavegate/state" } else { "/other" };
    let state_ch = w
        .add_channel(s, topic, "json", &BTreeMap::new())
        .expect("a channel");
    let i = schema(&mut w, "foxglove.RawImage");
    let image_ch = w
        .add_channel(i, "/wavegate/image", "json", &BTreeMap::new())
        .expect("a channel");
    for n in 0..frames {
        let t = 1_700_000_000_000_000_000 + n * 33_000_000;
        let header = |channel_id, sequence| mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: t,
            publish_time: t,
        };
        let st = json!({"type": "state", "frame": n, "shown": "real", "concealed_lines": 0,
            "arrived_unix_ms": null, "force": {"fx": 0.0, "fy": 0.0, "magnitude": 0.0}});
        w.write_to_known_channel(&header(state_ch, 2 * n as u32), st.to_string().as_bytes())
            .expect("a state");
        let image = json!({"timestamp": {"sec": t / 1_000_000_000, "nsec": t % 1_000_000_000},
            "frame_id": "camera", "width": W, "height": H, "encoding": "mono8", "step": W,
            "data": base64::engine::general_purpose::STANDARD.encode(picture(n).data())});
        w.write_to_known_channel(
            &header(image_ch, 2 * n as u32 + 1),
            image.to_string().as_bytes(),
        )
        .expect("an image");
    }
    w.finish().expect("finish the recording");
}

/// Runs `wavegate replay` on `file` with `extra` arguments; it must fail with exit 2 and
/// one line on stderr containing `expected`.
fn refused(file: &Path, extra: &[&str], expected: &str) {
    let child = Command::new(BIN)
        .arg("replay")
        .arg(file)
        .args(["--http", "127.0.0.1:0", "--start", "now"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate replay");
    let out = wait_bounded(child, Duration::from_secs(30));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}: {stderr}", file.display());
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains(expected),
        "expected {expected:?} in {stderr}"
    );
}

/// Runs `wavegate replay` on `file` at `speed` with no page (`--start now`) to its end; it
/// must succeed within 60 s. Its `--json` summary.
fn replay_to_the_end(file: &Path, speed: &str) -> Value {
    let child = Command::new(BIN)
        .arg("replay")
        .arg(file)
        .args([
            "--http",
            "127.0.0.1:0",
            "--start",
            "now",
            "--speed",
            speed,
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate replay");
    let out = wait_bounded(child, Duration::from_secs(60));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the --json summary")
}

#[test]
fn replay_refuses_bad_files_with_one_line() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let good = tmp.path().join("good.mcap");
    write_recording(&good, 6, true);
    let bytes = std::fs::read(&good).expect("the recording");

    refused(
        &tmp.path().join("missing.mcap"),
        &[],
        "cannot open the recording",
    );
    let foreign = tmp.path().join("foreign.mcap");
    std::fs::write(&foreign, b"GIF89a, not a recording").expect("write");
    refused(&foreign, &[], "is not an MCAP file");
    let empty = tmp.path().join("empty.mcap");
    std::fs::write(&empty, b"").expect("write");
    refused(&empty, &[], "is not an MCAP file");
    for keep in [bytes.len() - 1, bytes.len() / 2, 9] {
        let cut = tmp.path().join(format!("cut{keep}.mcap"));
        std::fs::write(&cut, &bytes[..keep]).expect("write");
        refused(&cut, &[], "cut short");
    }
    let other = tmp.path().join("other.mcap");
    write_recording(&other, 2, false);
    refused(&other, &[], "no /wavegate/state channel");
    refused(&good, &["--speed", "0"], "--speed 0: expected a factor");
    refused(&good, &["--speed", "NaN"], "expected a factor");
}

#[test]
fn replay_without_a_page_plays_to_the_end_and_says_what_it_played() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let file = tmp.path().join("session.mcap");
    write_recording(&file, 8, true);
    let v = replay_to_the_end(&file, "20");
    assert_eq!(v["frames"], 8);
    assert_eq!(v["unpaired"], 0);
    assert_eq!(v["passes"], 1);
    assert_eq!(v["ended"], "end");
    assert!((v["recording_s"].as_f64().expect("seconds") - 0.231).abs() < 1e-9);
}

#[test]
fn replay_plays_into_the_page_websocket_frame_by_frame() {
    const FRAMES: u64 = 8;
    let tmp = tempfile::tempdir().expect("tempdir");
    let file = tmp.path().join("session.mcap");
    write_recording(&file, FRAMES, true);
    let mut child = Command::new(BIN)
        .arg("replay")
        .arg(&file)
        .args(["--http", "127.0.0.1:0", "--speed", "4", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate replay");
    // Its first stderr line names the address (port 0: the system chose one).
    let mut stderr = BufReader::new(child.stderr.take().expect("stderr"));
    let mut line = String::new();
    stderr.read_line(&mut line).expect("the first line");
    let addr: SocketAddr = line
        .split("http://")
        .nth(1)
        .and_then(|rest| rest.split('/').next())
        .and_then(|a| a.parse().ok())
        .unwrap_or_else(|| panic!("no address in {line:?}"));
    assert!(addr.ip().is_loopback());
    let req = format!("ws://{addr}/ws")
        .into_client_request()
        .expect("a request");
    let stream = TcpStream::connect(addr).expect("connect to the replay");
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .expect("a timeout");
    let (mut ws, _) = tungstenite::client(req, stream)
        .map_err(|e| format!("{e}"))
        .expect("a WebSocket");
    let hello = match ws.read().expect("the hello") {
        Message::Text(t) => serde_json::from_str::<Value>(t.as_str()).expect("JSON"),
        other => panic!("expected the hello, got {other:?}"),
    };
    assert_eq!(hello["mode"], "replay");
    assert_eq!(hello["commands"], false);
    let mut frames = Vec::new();
    let mut state: Option<Value> = None;
    while frames.last() != Some(&(FRAMES - 1)) {
        match ws.read().expect("a message") {
            Message::Text(t) => state = Some(serde_json::from_str(t.as_str()).expect("JSON")),
            Message::Binary(b) => {
                let f = decode_frame(&b).expect("a frame message");
                let s = state.take().expect("the state before its frame");
                assert_eq!(s["frame"], f.frame);
                assert_eq!(f.grey, picture(f.frame));
                assert!(frames.last().is_none_or(|&l| l < f.frame));
                frames.push(f.frame);
            }
            _ => {}
        }
    }
    ws.close(None).expect("close");
    while ws.read().is_ok() {}
    // Drain stderr so the process never blocks on it, then collect it.
    std::thread::spawn(move || for _ in stderr.lines() {});
    let out = wait_bounded(child, Duration::from_secs(30));
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).expect("the --json summary");
    assert_eq!(v["frames"], FRAMES);
    assert_eq!(v["ended"], "end");
}

/// A live session recorded by the binary: `teleop send` (the bundled Foreman frames) →
/// `station --record --count N --cmd-to` (the stop sent at the end is recorded); the file is
/// read back by the `mcap` crate (every channel with its schema, the frames' pixels are the
/// sent frames'), by PyPI's `mcap` (`tests/mcap_check.py`; it fails, not skips, without
/// `pip install mcap`) and by `wavegate replay` (every recorded frame plays).
#[test]
fn a_live_station_recording_reads_back_everywhere() {
    const SHOWN: u64 = 12;
    let tmp = tempfile::tempdir().expect("tempdir");
    let record = tmp.path().join("live.mcap");
    let robot = std::net::UdpSocket::bind("127.0.0.1:0").expect("a robot socket");
    let listen = format!("127.0.0.1:{}", crate::teleop::free_port());
    let station = Command::new(BIN)
        .args([
            "--json",
            "station",
            "--listen",
            &listen,
            "--http",
            "127.0.0.1:0",
        ])
        .args(["--robot", "64,80,8", "--heading", "90", "--deadline", "100"])
        .args(["--count", &SHOWN.to_string(), "--idle", "20000"])
        .arg("--cmd-to")
        .arg(robot.local_addr().expect("an address").to_string())
        .arg("--record")
        .arg(&record)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate station");
    let foreman = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/foreman");
    let mut station = station;
    crate::teleop::wait_bound(
        listen
            .rsplit(':')
            .next()
            .and_then(|p| p.parse().ok())
            .expect("a port"),
        &mut station,
    );
    let sender = Command::new(BIN)
        .args(["teleop", "send", "--dir"])
        .arg(&foreman)
        .args(["--to", &listen, "--count", "300"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start wavegate teleop send");
    let out = wait_bounded(station, Duration::from_secs(60));
    let _ = wait_bounded(sender, Duration::from_secs(30));
    assert!(
        out.status.success(),
        "station: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = String::from_utf8_lossy(&out.stdout)
        .lines()
        .last()
        .and_then(|l| serde_json::from_str(l).ok())
        .expect("the station's summary line");
    let recorded = &summary["recording"];
    assert_eq!(recorded["frames"], SHOWN, "{summary}");
    assert_eq!(recorded["dropped"], 0);

    // The mcap crate: every channel, its schema, and the pixels.
    let frames: Vec<Plane<u8>> = std::fs::read_dir(&foreman)
        .expect("tests/data/foreman")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .map(|p| {
            wavegate::imageio::read_grey(&p, &wavegate::imageio::Limits::default())
                .expect("a Foreman frame")
        })
        .collect();
    assert_eq!(frames.len(), 8);
    let bytes = std::fs::read(&record).expect("the recording");
    let mut counts = BTreeMap::<String, u64>::new();
    let mut real_matched = 0;
    let mut last_state: Option<Value> = None;
    for m in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let m = m.expect("a whole message");
        let schema = m.channel.schema.as_ref().expect("a schema");
        assert_eq!(
            (
                schema.encoding.as_str(),
                m.channel.message_encoding.as_str()
            ),
            ("jsonschema", "json")
        );
        *counts.entry(m.channel.topic.clone()).or_default() += 1;
        let v: Value = serde_json::from_slice(&m.data).expect("JSON");
        match m.channel.topic.as_str() {
            "/wavegate/state" => last_state = Some(v),
            "/wavegate/image" => {
                assert_eq!(schema.name, "foxglove.RawImage");
                let data = base64::engine::general_purpose::STANDARD
                    .decode(v["data"].as_str().expect("data"))
                    .expect("base64");
                let picture = Plane::from_vec(128, 96, data).expect("128x96 mono8");
                let state = last_state.take().expect("the state before its picture");
                if state["shown"] == "real" {
                    assert!(frames.contains(&picture), "a real frame that was not sent");
                    real_matched += 1;
                }
            }
            "/wavegate/scan" => assert_eq!(v["frame_id"], "base_link"),
            _ => {}
        }
    }
    assert!(real_matched > 0, "no real frame in the recording");
    for topic in ["image", "scan", "force", "person", "link", "state"] {
        assert_eq!(
            counts[&format!("/wavegate/{topic}")],
            SHOWN,
            "{topic}: {counts:?}"
        );
    }
    let commands = counts.get("/wavegate/command").copied().unwrap_or(0);
    assert_eq!(commands, recorded["messages"]["/wavegate/command"]);
    assert!(commands >= 1, "the shutdown stop was not recorded");

    // PyPI's mcap.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mcap_check.py");
    let py = Command::new("python3")
        .arg(&script)
        .arg(&record)
        .args([
            "--frames",
            &SHOWN.to_string(),
            "--commands",
            &commands.to_string(),
        ])
        .output()
        .expect("python3 runs (install Python 3 and `pip install mcap`)");
    assert!(
        py.status.success(),
        "tests/mcap_check.py (`pip install mcap` if missing): {}",
        String::from_utf8_lossy(&py.stderr)
    );
    let checked: Value = serde_json::from_slice(&py.stdout).expect("the script's JSON");
    assert_eq!(checked["frames"], SHOWN);
    assert_eq!(checked["metadata"]["wavegate"]["mode"], "live");

    // wavegate replay plays every recorded frame.
    let v = replay_to_the_end(&record, "50");
    assert_eq!(v["frames"], SHOWN);
    assert_eq!(v["commands"], commands);
    assert_eq!(v["unpaired"], 0);
}
