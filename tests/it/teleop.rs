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

#[test]
fn a_lossy_relay_is_concealed_and_counted() {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..10).map(frame).collect();
    let dir = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &frames);
    let (relay_port, view_port) = (free_port(), free_port());
    let mut view = Command::new(BIN)
        .args([
            "teleop",
            "view",
            "--listen",
            &format!("127.0.0.1:{view_port}"),
        ])
        .args([
            "--deadline",
            "150",
            "--idle",
            "3000",
            "--frames",
            "10",
            "--json",
        ])
        .args(["--size", &format!("{W}x{H}")])
        .arg("--truth")
        .arg(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_bound(view_port, &mut view);
    let mut relay = Command::new(BIN)
        .args([
            "teleop",
            "relay",
            "--listen",
            &format!("127.0.0.1:{relay_port}"),
        ])
        .args(["--to", &format!("127.0.0.1:{view_port}")])
        .args([
            "--loss", "20%", "--burst", "2", "--seed", "5", "--idle", "2000", "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_bound(relay_port, &mut relay);
    let sent = Command::new(BIN)
        .args([
            "teleop",
            "send",
            "--json",
            "--interleave",
            "--mtu",
            "200",
            "--dir",
        ])
        .arg(&dir)
        .args(["--to", &format!("127.0.0.1:{relay_port}")])
        .output()
        .unwrap();
    assert!(
        sent.status.success(),
        "{}",
        String::from_utf8_lossy(&sent.stderr)
    );
    let relayed = wait_bounded(relay, Duration::from_secs(30));
    let viewed = wait_bounded(view, Duration::from_secs(30));
    let relay: serde_json::Value = serde_json::from_slice(&relayed.stdout).unwrap();
    let view: serde_json::Value = serde_json::from_slice(&viewed.stdout).unwrap();
    let sent: serde_json::Value = serde_json::from_slice(&sent.stdout).unwrap();
    assert_eq!(relay["received"], sent["packets"], "{relay}");
    assert!(relay["lost"].as_u64().unwrap() > 0, "{relay}");
    assert_eq!(view["frames"], 10, "{view}");
    assert_eq!(
        view["packets"]["received"], relay["forwarded"],
        "{view} {relay}"
    );
    assert!(view["lines_concealed"].as_u64().unwrap() > 0, "{view}");
    let psnr = view["psnr_mean"].as_f64().unwrap();
    assert!(psnr > 10.0 && psnr <= 100.0, "{view}");
    for key in ["on_time", "frames_predicted", "ssim_mean"] {
        assert!(view.get(key).is_some(), "{key} missing from {view}");
    }
}

/// Asserts exit 2, one line on stderr naming `must_name`, no panic.
#[track_caller]
fn assert_one_line_error(out: &Output, must_name: &str) {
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
