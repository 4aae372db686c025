//! Integration tests of `wavegate teleop` on the built binary: byte-exact interoperability
//! with GStreamer's RFC 4175 payloader and depayloader, a lossy run through the relay, and
//! bad input refused with one line and exit code 2.
//!
//! The GStreamer tests FAIL (they do not skip) when `gst-launch-1.0` is missing: install
//! `gstreamer1.0-tools gstreamer1.0-plugins-base gstreamer1.0-plugins-good` (`.ci/run`
//! does). Traffic stays on 127.0.0.1, every process is bounded in frames and time, and
//! ports are picked free by binding port 0.

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use wavegate::Plane;
use wavegate::imageio::{Limits, read_grey, write_png_grey};
use wavegate::teleop::{Geometry, Packetizer, PacketizerOptions};

pub(crate) const BIN: &str = env!("CARGO_BIN_EXE_wavegate");
const W: usize = 64;
const H: usize = 48;
const FRAMES: usize = 6;

fn frame(k: usize) -> Plane<u8> {
    Plane::from_fn(W, H, |x, y| ((x * 5 + y * 3 + 17 * k + x * y) % 256) as u8)
}

/// A free UDP port on 127.0.0.1 (bound, read, released).
pub(crate) fn free_port() -> u16 {
    let socket = UdpSocket::bind("127.0.0.1:0").expect("bind a free port");
    socket.local_addr().expect("local address").port()
}

/// Waits until some process has bound `port` (our own bind then fails), at most 20 s.
pub(crate) fn wait_bound(port: u16, child: &mut Child) {
    let start = Instant::now();
    while UdpSocket::bind(("127.0.0.1", port)).is_ok() {
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the receiver exited before binding port {port}: {status}");
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "port {port} never bound"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits for `child` at most `limit`, killing it past that.
pub(crate) fn wait_bounded(mut child: Child, limit: Duration) -> Output {
    let start = Instant::now();
    loop {
        if let Ok(Some(_)) = child.try_wait() {
            return child.wait_with_output().expect("collect the output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("collect the output");
            panic!(
                "process ran over {limit:?}; stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub(crate) fn gst_launch() -> Command {
    let found = Command::new("gst-launch-1.0")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        found,
        "gst-launch-1.0 not found: install gstreamer1.0-tools gstreamer1.0-plugins-base \
         gstreamer1.0-plugins-good (the GStreamer interoperability tests need it)"
    );
    let mut c = Command::new("gst-launch-1.0");
    c.arg("-q").stdout(Stdio::piped()).stderr(Stdio::piped());
    c
}

/// I420 bytes of grey frames: the luma, then neutral chroma.
fn i420(frames: &[Plane<u8>]) -> Vec<u8> {
    let mut bytes = Vec::new();
    for f in frames {
        bytes.extend_from_slice(f.data());
        bytes.extend(std::iter::repeat_n(128u8, f.data().len() / 2));
    }
    bytes
}

pub(crate) fn write_frames(dir: &Path, frames: &[Plane<u8>]) {
    for (k, f) in frames.iter().enumerate() {
        write_png_grey(dir.join(format!("f{k:03}.png")), f).unwrap();
    }
}

#[test]
fn view_rebuilds_gstreamer_rtpvrawpay_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..FRAMES).map(frame).collect();
    let raw = tmp.path().join("in.yuv");
    std::fs::write(&raw, i420(&frames)).unwrap();
    let out = tmp.path().join("shown");
    let port = free_port();
    let mut view = Command::new(BIN)
        .args(["teleop", "view", "--listen", &format!("127.0.0.1:{port}")])
        .args(["--deadline", "200", "--idle", "5000", "--json"])
        .args(["--frames", &FRAMES.to_string()])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate teleop view");
    wait_bound(port, &mut view);
    let gst = gst_launch()
        .arg("filesrc")
        .arg(format!("location={}", raw.display()))
        .args(["!", "rawvideoparse", "format=i420"])
        .args([
            format!("width={W}"),
            format!("height={H}"),
            "framerate=30/1".into(),
        ])
        .args(["!", "rtpvrawpay", "!", "udpsink", "host=127.0.0.1"])
        .arg(format!("port={port}"))
        .spawn()
        .expect("start gst-launch-1.0");
    let gst = wait_bounded(gst, Duration::from_secs(30));
    assert!(
        gst.status.success(),
        "{}",
        String::from_utf8_lossy(&gst.stderr)
    );
    let viewed = wait_bounded(view, Duration::from_secs(30));
    let stdout = String::from_utf8_lossy(&viewed.stdout);
    assert_eq!(
        viewed.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&viewed.stderr)
    );
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["frames"], FRAMES, "{stdout}");
    assert_eq!(summary["frames_concealed"], 0, "{stdout}");
    assert_eq!(summary["frames_predicted"], 0, "{stdout}");
    assert_eq!(summary["packets"]["dropped"], 0, "{stdout}");
    for (k, truth) in frames.iter().enumerate() {
        let shown = read_grey(out.join(format!("frame_{k:05}.png")), &Limits::default()).unwrap();
        assert!(
            shown == *truth,
            "frame {k} differs from what GStreamer sent"
        );
    }
}

#[test]
fn gstreamer_rtpvrawdepay_receives_send_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..FRAMES).map(frame).collect();
    let dir = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &frames);
    // udpsrc stops after exactly the packets `send` will send (the same packetizer).
    let geometry = Geometry::new(W, H).unwrap();
    let mut packetizer = Packetizer::new(geometry, PacketizerOptions::default()).unwrap();
    let packets: usize = frames
        .iter()
        .map(|f| packetizer.packetize(f, 0).unwrap().len())
        .sum();
    let received = tmp.path().join("out.yuv");
    let port = free_port();
    let caps = format!(
        "application/x-rtp,media=video,clock-rate=90000,encoding-name=RAW,\
         sampling=YCbCr-4:2:0,depth=(string)8,width=(string){W},height=(string){H},\
         colorimetry=(string)BT601-5,payload=96"
    );
    let mut gst = gst_launch()
        .arg("udpsrc")
        .arg(format!("port={port}"))
        .arg("address=127.0.0.1")
        .arg(format!("num-buffers={packets}"))
        .arg(format!("caps={caps}"))
        .args(["!", "rtpvrawdepay", "!", "filesink"])
        .arg(format!("location={}", received.display()))
        .spawn()
        .expect("start gst-launch-1.0");
    wait_bound(port, &mut gst);
    let sent = Command::new(BIN)
        .args(["teleop", "send", "--dir"])
        .arg(&dir)
        .args([
            "--to",
            &format!("127.0.0.1:{port}"),
            "--fps",
            "30",
            "--json",
        ])
        .output()
        .expect("run wavegate teleop send");
    assert!(
        sent.status.success(),
        "{}",
        String::from_utf8_lossy(&sent.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&sent.stdout).unwrap();
    assert_eq!(summary["packets"], packets);
    let gst = wait_bounded(gst, Duration::from_secs(30));
    assert!(
        gst.status.success(),
        "{}",
        String::from_utf8_lossy(&gst.stderr)
    );
    let bytes = std::fs::read(&received).unwrap();
    assert_eq!(bytes.len(), FRAMES * geometry.i420_len());
    assert!(
        bytes == i420(&frames),
        "rtpvrawdepay's frames differ from the sent ones"
    );
}

/// Starts `teleop view` on a free port with `args`; returns it and its address.
fn start_view(args: &[&str], truth: Option<&Path>) -> (Child, String) {
    let port = free_port();
    let listen = format!("127.0.0.1:{port}");
    let mut c = Command::new(BIN);
    c.args(["teleop", "view", "--listen", &listen, "--json"])
        .args(args);
    if let Some(dir) = truth {
        c.arg("--truth").arg(dir);
    }
    let mut view = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate teleop view");
    wait_bound(port, &mut view);
    (view, listen)
}

/// Runs `teleop send` of `dir` to `to` with `args`; returns its JSON summary.
fn run_send(dir: &Path, to: &str, args: &[&str]) -> serde_json::Value {
    let sent = Command::new(BIN)
        .args(["teleop", "send", "--json", "--dir"])
        .arg(dir)
        .args(["--to", to])
        .args(args)
        .output()
        .expect("run wavegate teleop send");
    assert!(
        sent.status.success(),
        "{}",
        String::from_utf8_lossy(&sent.stderr)
    );
    serde_json::from_slice(&sent.stdout).expect("send's JSON summary")
}

/// The JSON summary of a viewer that exited 0.
fn view_summary(view: Child) -> serde_json::Value {
    let viewed = wait_bounded(view, Duration::from_secs(60));
    assert_eq!(
        viewed.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&viewed.stderr)
    );
    serde_json::from_slice(&viewed.stdout).expect("view's JSON summary")
}

/// One lossy run through the relay (10% loss, seed 5) viewed with `conceal` arguments:
/// the viewer's and the relay's summaries.
fn lossy_run(dir: &Path, conceal: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let size = format!("{W}x{H}");
    let mut args = vec!["--deadline", "150", "--idle", "3000", "--frames", "10"];
    args.extend(["--size", &size]);
    args.extend(conceal);
    let (view, view_at) = start_view(&args, Some(dir));
    let relay_port = free_port();
    let mut relay = Command::new(BIN)
        .args([
            "teleop",
            "relay",
            "--listen",
            &format!("127.0.0.1:{relay_port}"),
        ])
        .args(["--to", &view_at])
        .args([
            "--loss", "10%", "--burst", "2", "--seed", "5", "--idle", "2000", "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_bound(relay_port, &mut relay);
    let sent = run_send(
        dir,
        &format!("127.0.0.1:{relay_port}"),
        &["--interleave", "--mtu", "200"],
    );
    let relayed = wait_bounded(relay, Duration::from_secs(30));
    let relay: serde_json::Value = serde_json::from_slice(&relayed.stdout).unwrap();
    let view = view_summary(view);
    assert_eq!(relay["received"], sent["packets"], "{relay}");
    (view, relay)
}

/// Smooth content panning 2 pixels a frame (what a camera on a moving robot sees).
fn panning(k: usize) -> Plane<u8> {
    Plane::from_fn(W, H, |x, y| {
        let (x, y) = ((x + 2 * k) as f64, y as f64);
        (128.0 + 50.0 * (x / 5.0).sin() * (y / 7.0).cos() + 30.0 * (x / 11.0 + y / 9.0).sin())
            .round() as u8
    })
}

#[test]
fn a_lossy_relay_is_concealed_and_counted_and_beats_a_plain_decoder_by_2_db() {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..10).map(panning).collect();
    let dir = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &frames);
    let (view, relay) = lossy_run(&dir, &[]);
    assert!(relay["lost"].as_u64().unwrap() > 0, "{relay}");
    assert_eq!(view["frames"], 10, "{view}");
    assert_eq!(
        view["packets"]["received"], relay["forwarded"],
        "{view} {relay}"
    );
    assert!(view["lines_concealed"].as_u64().unwrap() > 0, "{view}");
    // RFC 3550 A.3 from the sequence numbers: what the relay dropped.
    assert_eq!(view["packets"]["lost"], relay["lost"], "{view} {relay}");
    for key in ["on_time", "frames_predicted", "ssim_mean", "latency_ms"] {
        assert!(view.get(key).is_some(), "{key} missing from {view}");
    }
    // The same losses (same seed, same packets) shown as a plain decoder would.
    let (plain, plain_relay) = lossy_run(&dir, &["--conceal", "repeat", "--fill", "temporal"]);
    assert_eq!(plain_relay["lost"], relay["lost"], "same seed, same losses");
    let (ours, theirs) = (
        view["psnr_mean"].as_f64().unwrap(),
        plain["psnr_mean"].as_f64().unwrap(),
    );
    assert!(
        ours >= theirs + 2.0,
        "concealment {ours:.2} dB vs repeat {theirs:.2} dB: {view} {plain}"
    );
}

#[test]
fn a_lossless_90_frame_run_scores_90_frames_and_no_prediction_after_the_end() {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..90).map(frame).collect();
    let dir = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &frames);
    let (view, at) = start_view(&["--deadline", "200", "--idle", "1500"], Some(&dir));
    run_send(&dir, &at, &["--fps", "30"]);
    let view = view_summary(view);
    assert_eq!(view["frames"], 90, "{view}");
    assert_eq!(view["frames_predicted"], 0, "{view}");
    assert_eq!(view["frames_without_truth"], 0, "{view}");
    assert!(
        view["predicted_after_end"].as_u64().unwrap() <= 10,
        "{view}"
    );
    // Loopback loses nothing; a loaded machine may conceal a frame or two.
    let psnr = view["psnr_mean"].as_f64().unwrap();
    assert!(psnr > 90.0, "{view}");
    let latency = view["latency_ms"]["median"].as_f64().unwrap();
    assert!(latency < 50.0, "added latency {latency} ms median: {view}");
}

#[test]
fn a_restarted_sender_is_viewed_again_through_real_sockets() {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..30).map(frame).collect();
    let dir = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &frames);
    let (view, at) = start_view(&["--deadline", "100", "--idle", "4000"], None);
    let first = run_send(&dir, &at, &["--fps", "30"]);
    std::thread::sleep(Duration::from_millis(1500));
    let second = run_send(&dir, &at, &["--fps", "30"]);
    let view = view_summary(view);
    let sent = first["packets"].as_u64().unwrap() + second["packets"].as_u64().unwrap();
    assert_eq!(view["packets"]["received"], sent, "{view}");
    assert_eq!(view["packets"]["dropped"], 0, "{view}");
    assert_eq!(view["packets"]["relocks"], 1, "{view}");
    let shown = view["frames"].as_u64().unwrap();
    let made_up =
        view["frames_predicted"].as_u64().unwrap() + view["frames_concealed"].as_u64().unwrap();
    // Both runs' 60 frames real (a loaded machine may conceal one or two), at most the
    // longest predicted run between them.
    assert!(shown - made_up >= 57, "{view}");
    assert!(view["frames_predicted"].as_u64().unwrap() <= 10, "{view}");
}

/// Sends 6 frames with payload type `pt` from a plain socket to `to`, at 30 fps.
fn send_with_payload_type(to: &str, pt: u8) {
    let geometry = Geometry::new(W, H).unwrap();
    let options = PacketizerOptions {
        payload_type: pt,
        ssrc: 77,
        ..Default::default()
    };
    let mut packetizer = Packetizer::new(geometry, options).unwrap();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    for k in 0..FRAMES {
        let batch = packetizer.packetize(&frame(k), 3000 * k as u32).unwrap();
        for bytes in batch.iter() {
            socket.send_to(bytes, to).unwrap();
        }
        std::thread::sleep(Duration::from_millis(33));
    }
}

#[test]
fn view_waits_for_its_sender_and_says_why_packets_are_refused() {
    // Nothing comes within --wait: an error naming the wait.
    let (view, _) = start_view(&["--deadline", "100", "--wait", "300"], None);
    let out = wait_bounded(view, Duration::from_secs(30));
    assert_json_error(&out, "no packet arrived within 300 ms");
    // GStreamer's rtpvrawpay pt=97 to a viewer expecting 96: refused, and said so.
    let (view, at) = start_view(&["--deadline", "100", "--idle", "800"], None);
    send_with_payload_type(&at, 97);
    let out = wait_bounded(view, Duration::from_secs(30));
    assert_json_error(&out, "packets refused: payload type 97, expected 96");
    // The viewer started first waits longer than its idle time for the sender.
    let (view, at) = start_view(
        &["--deadline", "100", "--idle", "800", "--payload-type", "97"],
        None,
    );
    std::thread::sleep(Duration::from_millis(1500));
    send_with_payload_type(&at, 97);
    let summary = view_summary(view);
    assert_eq!(summary["frames"], FRAMES, "{summary}");
    assert_eq!(summary["packets"]["dropped"], 0, "{summary}");
}

/// Asserts exit 2 and, with `--json`, one JSON object on stdout whose error names
/// `must_name`.
#[track_caller]
fn assert_json_error(out: &Output, must_name: &str) {
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(2), "stdout: {stdout}");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
    let value: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON object");
    let error = value["error"].as_str().unwrap_or_default();
    assert!(
        error.contains(must_name),
        "{error:?} does not name {must_name:?}"
    );
}

/// Asserts exit 2, one line on stderr naming `must_name`, no panic.
#[track_caller]
pub(crate) fn assert_one_line_error(out: &Output, must_name: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(
        lines[0].contains(must_name),
        "{:?} does not name {must_name:?}",
        lines[0]
    );
}

fn wavegate(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

#[test]
fn bad_frames_and_taken_ports_are_one_line_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let dir: PathBuf = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    let send = |dir: &Path| {
        wavegate(&[
            "teleop".as_ref(),
            "send".as_ref(),
            "--dir".as_ref(),
            dir.as_os_str(),
            "--to".as_ref(),
            "127.0.0.1:9".as_ref(),
        ])
    };
    assert_one_line_error(&send(&dir), "0 image files");
    write_frames(&dir, &[frame(0)]);
    write_png_grey(dir.join("f001.png"), &Plane::new(32, 32)).unwrap();
    assert_one_line_error(&send(&dir), "f001.png");
    std::fs::write(dir.join("f001.png"), b"not a png").unwrap();
    assert_one_line_error(&send(&dir), "f001.png");
    std::fs::remove_file(dir.join("f001.png")).unwrap();
    write_png_grey(dir.join("f000.png"), &Plane::new(31, 32)).unwrap();
    assert_one_line_error(&send(&dir), "31x32");

    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let view = wavegate(&[
        "teleop".as_ref(),
        "view".as_ref(),
        "--listen".as_ref(),
        addr.as_ref(),
        "--deadline".as_ref(),
        "100".as_ref(),
    ]);
    assert_one_line_error(&view, &addr);
    let relay = wavegate(&[
        "teleop".as_ref(),
        "relay".as_ref(),
        "--listen".as_ref(),
        addr.as_ref(),
        "--to".as_ref(),
        "127.0.0.1:9".as_ref(),
        "--loss".as_ref(),
        "0.1".as_ref(),
    ]);
    assert_one_line_error(&relay, &addr);
}
