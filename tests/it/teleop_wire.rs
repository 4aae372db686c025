//! Integration tests of the teleop wire format against independent peers: `YCbCr-4:2:2`
//! and `YCbCr-4:2:0` both ways with GStreamer byte for byte, ffmpeg opening the session
//! description `teleop send --sdp` writes (and our viewer opening ffmpeg's), GStreamer's `udpsrc` with its default receive
//! buffer taking a paced CIF stream undamaged, and streams the link cannot carry refused by
//! name.
//!
//! These tests FAIL (they do not skip) when their peer is missing: GStreamer as in
//! `tests/it/teleop.rs`; ffmpeg is the binary of PyPI's `imageio-ffmpeg`
//! (`pip install imageio-ffmpeg`, which `.ci/run` does), found through
//! `python3 -c "import imageio_ffmpeg; print(imageio_ffmpeg.get_ffmpeg_exe())"` or the
//! `WAVEGATE_FFMPEG` environment variable. Traffic stays on 127.0.0.1.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use wavegate::Plane;
use wavegate::imageio::{Limits, read_grey};
use wavegate::teleop::{Geometry, Packetizer, PacketizerOptions, Sampling, SessionDescription};

use super::teleop::{BIN, free_port, gst_launch, wait_bound, wait_bounded, write_frames};

const W: usize = 64;
const H: usize = 48;

fn frame(k: usize, w: usize, h: usize) -> Plane<u8> {
    Plane::from_fn(w, h, |x, y| ((x * 5 + y * 3 + 17 * k + x * y) % 256) as u8)
}

/// GStreamer's raw layout of grey frames: I420 (luma, then neutral chroma) for 4:2:0,
/// packed UYVY for 4:2:2.
fn raw(frames: &[Plane<u8>], sampling: Sampling) -> Vec<u8> {
    let mut bytes = Vec::new();
    for f in frames {
        match sampling {
            Sampling::Ycbcr420 => {
                bytes.extend_from_slice(f.data());
                bytes.extend(std::iter::repeat_n(128u8, f.data().len() / 2));
            }
            Sampling::Ycbcr422 => {
                for y in f.data().chunks_exact(2) {
                    bytes.extend_from_slice(&[128, y[0], 128, y[1]]);
                }
            }
        }
    }
    bytes
}

/// The luma of UYVY frames of `w`×`h`.
fn uyvy_luma(bytes: &[u8], w: usize, h: usize) -> Vec<Plane<u8>> {
    bytes
        .chunks_exact(w * h * 2)
        .map(|f| {
            let luma: Vec<u8> = f.iter().skip(1).step_by(2).copied().collect();
            Plane::from_fn(w, h, |x, y| luma[y * w + x])
        })
        .collect()
}

/// GStreamer's raw format name for the sampling.
fn gst_format(sampling: Sampling) -> &'static str {
    match sampling {
        Sampling::Ycbcr420 => "i420",
        Sampling::Ycbcr422 => "uyvy",
    }
}

fn ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// GStreamer's `rtpvrawpay` sends; `teleop view --sdp` (the description written by our
/// library for the stream GStreamer sends) rebuilds every frame.
fn gstreamer_to_view(sampling: Sampling) {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..6).map(|k| frame(k, W, H)).collect();
    let raw_path = tmp.path().join("in.raw");
    std::fs::write(&raw_path, raw(&frames, sampling)).unwrap();
    let out = tmp.path().join("shown");
    let port = free_port();
    let sdp = SessionDescription {
        destination: format!("127.0.0.1:{port}").parse().unwrap(),
        payload_type: 96,
        geometry: Geometry::with_sampling(W, H, sampling).unwrap(),
        frame_rate: Some(30.0),
        session_id: 1,
    };
    let sdp_path = tmp.path().join("stream.sdp");
    std::fs::write(&sdp_path, sdp.to_text()).unwrap();
    let mut view = Command::new(BIN)
        .args(["teleop", "view", "--listen", &format!("127.0.0.1:{port}")])
        .args([
            "--deadline",
            "200",
            "--idle",
            "5000",
            "--json",
            "--frames",
            "6",
        ])
        .arg("--sdp")
        .arg(&sdp_path)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate teleop view");
    wait_bound(port, &mut view);
    let gst = gst_launch()
        .arg("filesrc")
        .arg(format!("location={}", raw_path.display()))
        .args(["!", "rawvideoparse"])
        .arg(format!("format={}", gst_format(sampling)))
        .args([
            format!("width={W}"),
            format!("height={H}"),
            "framerate=30/1".into(),
        ])
        .args(["!", "rtpvrawpay", "!", "udpsink", "host=127.0.0.1"])
        .arg(format!("port={port}"))
        .spawn()
        .expect("start gst-launch-1.0");
    ok(
        &wait_bounded(gst, Duration::from_secs(30)),
        "gst-launch-1.0",
    );
    let viewed = wait_bounded(view, Duration::from_secs(30));
    ok(&viewed, "teleop view");
    let summary: serde_json::Value = serde_json::from_slice(&viewed.stdout).unwrap();
    assert_eq!(summary["frames"], 6, "{summary}");
    assert_eq!(summary["frames_concealed"], 0, "{summary}");
    assert_eq!(summary["frames_predicted"], 0, "{summary}");
    assert_eq!(summary["packets"]["dropped"], 0, "{summary}");
    for (k, truth) in frames.iter().enumerate() {
        let shown = read_grey(out.join(format!("frame_{k:05}.png")), &Limits::default()).unwrap();
        assert!(
            shown == *truth,
            "{sampling}: frame {k} differs from what GStreamer sent"
        );
    }
}

#[test]
fn view_with_an_sdp_rebuilds_gstreamer_uyvy_byte_for_byte() {
    gstreamer_to_view(Sampling::Ycbcr422);
}

#[test]
fn view_with_an_sdp_rebuilds_gstreamer_i420_byte_for_byte() {
    gstreamer_to_view(Sampling::Ycbcr420);
}

/// `teleop send --sampling S` sends; GStreamer's `rtpvrawdepay` rebuilds every frame.
fn send_to_gstreamer(sampling: Sampling, height: usize) {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..6).map(|k| frame(k, W, height)).collect();
    let dir = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &frames);
    let geometry = Geometry::with_sampling(W, height, sampling).unwrap();
    let mut packetizer = Packetizer::new(geometry, PacketizerOptions::default()).unwrap();
    let packets: usize = frames
        .iter()
        .map(|f| packetizer.packetize(f, 0).unwrap().len())
        .sum();
    let received = tmp.path().join("out.raw");
    let port = free_port();
    let caps = format!(
        "application/x-rtp,media=video,clock-rate=90000,encoding-name=RAW,\
         sampling={sampling},depth=(string)8,width=(string){W},height=(string){height},\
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
        .args(["teleop", "send", "--json", "--dir"])
        .arg(&dir)
        .args(["--to", &format!("127.0.0.1:{port}")])
        .args(["--sampling", &sampling.to_string()])
        .output()
        .expect("run wavegate teleop send");
    ok(&sent, "teleop send");
    let summary: serde_json::Value = serde_json::from_slice(&sent.stdout).unwrap();
    assert_eq!(summary["packets"], packets);
    ok(
        &wait_bounded(gst, Duration::from_secs(30)),
        "gst-launch-1.0",
    );
    let bytes = std::fs::read(&received).unwrap();
    assert_eq!(bytes.len(), frames.len() * geometry.raw_len());
    assert!(
        bytes == raw(&frames, sampling),
        "{sampling}: rtpvrawdepay's frames differ from the sent ones"
    );
}

#[test]
fn gstreamer_rtpvrawdepay_receives_send_422_byte_for_byte() {
    send_to_gstreamer(Sampling::Ycbcr422, H);
}

#[test]
fn gstreamer_rtpvrawdepay_receives_send_422_of_an_odd_height_byte_for_byte() {
    // Yale's faces are 243 rows high: 4:2:0 cannot carry them, 4:2:2 can.
    send_to_gstreamer(Sampling::Ycbcr422, 45);
}

#[test]
fn gstreamer_rtpvrawdepay_receives_send_420_byte_for_byte() {
    send_to_gstreamer(Sampling::Ycbcr420, H);
}

/// The ffmpeg binary: `WAVEGATE_FFMPEG`, else the one inside PyPI's `imageio-ffmpeg`.
fn ffmpeg() -> PathBuf {
    if let Some(path) = std::env::var_os("WAVEGATE_FFMPEG") {
        return PathBuf::from(path);
    }
    let found = Command::new("python3")
        .args([
            "-c",
            "import imageio_ffmpeg; print(imageio_ffmpeg.get_ffmpeg_exe())",
        ])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
    let path = found.filter(|p| p.is_file());
    path.expect(
        "ffmpeg not found: pip install imageio-ffmpeg (or set WAVEGATE_FFMPEG to an ffmpeg \
         binary); the ffmpeg interoperability test needs it",
    )
}

#[test]
fn ffmpeg_opens_the_sdp_of_send_and_every_422_frame_is_exact() {
    let tmp = tempfile::tempdir().unwrap();
    let (w, h, count, wanted) = (176, 144, 40, 25);
    let frames: Vec<_> = (0..count).map(|k| frame(k, w, h)).collect();
    let dir = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &frames);
    let port = free_port();
    let sdp = tmp.path().join("stream.sdp");
    let send = |count: usize| {
        Command::new(BIN)
            .args(["teleop", "send", "--sampling", "4:2:2", "--dir"])
            .arg(&dir)
            .args(["--to", &format!("127.0.0.1:{port}")])
            .args(["--count", &count.to_string()])
            .arg("--sdp")
            .arg(&sdp)
            .output()
            .expect("run wavegate teleop send")
    };
    // --count 0 writes the description only, so the receiver can open it first.
    ok(&send(0), "teleop send --count 0 --sdp");
    let text = std::fs::read_to_string(&sdp).unwrap();
    assert!(
        text.contains(&format!(
            "a=fmtp:96 sampling=YCbCr-4:2:2; width={w}; height={h}; depth=8; \
             colorimetry=BT601-5"
        )),
        "{text}"
    );
    let received = tmp.path().join("out.uyvy");
    let ffmpeg = ffmpeg();
    let mut ff = Command::new(&ffmpeg)
        .args(["-hide_banner", "-loglevel", "error", "-nostdin"])
        .args(["-protocol_whitelist", "file,udp,rtp", "-i"])
        .arg(&sdp)
        .args(["-f", "rawvideo", "-c:v", "rawvideo", "-pix_fmt", "uyvy422"])
        .args(["-frames:v", &wanted.to_string(), "-y"])
        .arg(&received)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("start {}: {e}", ffmpeg.display()));
    wait_bound(port, &mut ff);
    ok(&send(count), "teleop send");
    ok(&wait_bounded(ff, Duration::from_secs(60)), "ffmpeg");
    let got = uyvy_luma(&std::fs::read(&received).unwrap(), w, h);
    assert_eq!(got.len(), wanted, "ffmpeg wrote {} frames", got.len());
    // ffmpeg may start at a later frame than the first (it probes); from there, every one.
    let first = frames
        .iter()
        .position(|f| *f == got[0])
        .expect("ffmpeg's first frame is none of the sent ones");
    assert!(first <= count - wanted, "ffmpeg started at frame {first}");
    for (i, g) in got.iter().enumerate() {
        assert!(
            *g == frames[first + i],
            "ffmpeg's frame {i} (sent {}) differs",
            first + i
        );
    }
}

#[test]
fn view_reads_ffmpegs_own_sdp_and_422_stream_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let frames: Vec<_> = (0..6).map(|k| frame(k, W, H)).collect();
    let input = tmp.path().join("in.uyvy");
    std::fs::write(&input, raw(&frames, Sampling::Ycbcr422)).unwrap();
    let port = free_port();
    let ffmpeg = ffmpeg();
    let sdp = tmp.path().join("ffmpeg.sdp");
    let ffmpeg_send = || {
        let out = Command::new(&ffmpeg)
            .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-re"])
            .args([
                "-f",
                "rawvideo",
                "-pix_fmt",
                "uyvy422",
                "-s",
                &format!("{W}x{H}"),
            ])
            .args(["-r", "30", "-i"])
            .arg(&input)
            .args(["-c:v", "rawvideo", "-f", "rtp", "-sdp_file"])
            .arg(&sdp)
            .arg(format!("rtp://127.0.0.1:{port}"))
            .output()
            .unwrap_or_else(|e| panic!("run {}: {e}", ffmpeg.display()));
        ok(&out, "ffmpeg -f rtp");
    };
    // ffmpeg writes its description as it starts sending: a first run (to nobody) writes
    // it, so the viewer can open it before the second run.
    ffmpeg_send();
    let text = std::fs::read_to_string(&sdp).unwrap();
    assert!(text.contains("sampling=YCbCr-4:2:2"), "{text}");
    let out = tmp.path().join("shown");
    let mut view = Command::new(BIN)
        .args(["teleop", "view", "--listen", &format!("127.0.0.1:{port}")])
        .args([
            "--deadline",
            "200",
            "--idle",
            "5000",
            "--json",
            "--frames",
            "6",
        ])
        .arg("--sdp")
        .arg(&sdp)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate teleop view");
    wait_bound(port, &mut view);
    ffmpeg_send();
    let viewed = wait_bounded(view, Duration::from_secs(30));
    ok(&viewed, "teleop view");
    let summary: serde_json::Value = serde_json::from_slice(&viewed.stdout).unwrap();
    assert_eq!(summary["frames"], 6, "{summary}");
    assert_eq!(summary["packets"]["dropped"], 0, "{summary}");
    for (k, truth) in frames.iter().enumerate() {
        let shown = read_grey(out.join(format!("frame_{k:05}.png")), &Limits::default()).unwrap();
        assert!(shown == *truth, "frame {k} differs from what ffmpeg sent");
    }
}

/// Sends `count` CIF frames at 30 fps with `--pace pace` to GStreamer's `udpsrc` with its
/// default receive buffer (no `buffer-size`) and returns how many of the sent frames
/// `rtpvrawdepay` did not rebuild exactly (damaged or missing).
fn damaged_frames_at_default_udpsrc(pace: &str, count: usize) -> usize {
    let tmp = tempfile::tempdir().unwrap();
    let (w, h) = (352, 288);
    let frames: Vec<_> = (0..count).map(|k| frame(k, w, h)).collect();
    let dir = tmp.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    write_frames(&dir, &frames);
    let geometry = Geometry::new(w, h).unwrap();
    let mut packetizer = Packetizer::new(geometry, PacketizerOptions::default()).unwrap();
    let packets: usize = frames
        .iter()
        .map(|f| packetizer.packetize(f, 0).unwrap().len())
        .sum();
    let received = tmp.path().join("out.yuv");
    let port = free_port();
    let caps = format!(
        "application/x-rtp,media=video,clock-rate=90000,encoding-name=RAW,\
         sampling=YCbCr-4:2:0,depth=(string)8,width=(string){w},height=(string){h},\
         colorimetry=(string)BT601-5,payload=96"
    );
    let mut gst = gst_launch()
        .arg("-e") // EOS on SIGINT, so that what arrived is written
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
        // A host name, as `obstacles --udp` takes (resolved to 127.0.0.1).
        .args([
            "--to",
            &format!("localhost:{port}"),
            "--fps",
            "30",
            "--pace",
            pace,
        ])
        .output()
        .expect("run wavegate teleop send");
    ok(&sent, "teleop send");
    // Lost packets leave udpsrc short of num-buffers: interrupt it after a grace period.
    let start = Instant::now();
    while gst.try_wait().ok().flatten().is_none() && start.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(50));
    }
    if gst.try_wait().ok().flatten().is_none() {
        // SAFETY: kill(2) on the pid of a child we spawned and have not reaped.
        unsafe {
            libc::kill(gst.id() as libc::pid_t, libc::SIGINT);
        }
    }
    wait_bounded(gst, Duration::from_secs(20));
    let bytes = std::fs::read(&received).unwrap_or_default();
    // By content, not position: a lost marker packet merges two frames and shifts the rest.
    let rebuilt: std::collections::HashSet<&[u8]> = bytes
        .chunks_exact(geometry.i420_len())
        .map(|f| &f[..w * h])
        .collect();
    frames
        .iter()
        .filter(|f| !rebuilt.contains(f.data()))
        .count()
}

#[test]
fn default_udpsrc_receives_paced_cif_at_30_fps_undamaged() {
    // The issue measured 279 of 299 frames damaged with the packets of a frame in one burst.
    let damaged = damaged_frames_at_default_udpsrc("0.5", 90);
    assert_eq!(damaged, 0, "{damaged} of 90 frames damaged");
}

/// Asserts exit 2 and one line on stderr naming every one of `names`.
#[track_caller]
fn assert_refused(out: &Output, names: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    for name in names {
        assert!(stderr.contains(name), "{stderr:?} does not name {name:?}");
    }
}

fn view_with_sdp(sdp: &Path) -> Output {
    Command::new(BIN)
        .args([
            "teleop",
            "view",
            "--listen",
            &format!("127.0.0.1:{}", free_port()),
        ])
        .args(["--deadline", "100", "--idle", "100", "--sdp"])
        .arg(sdp)
        .output()
        .unwrap()
}

#[test]
fn view_refuses_sdps_of_streams_it_cannot_carry_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let sdp = tmp.path().join("s.sdp");
    let with = |fmtp: &str| {
        format!(
            "v=0\r\no=- 0 0 IN IP4 127.0.0.1\r\ns=x\r\nc=IN IP4 127.0.0.1\r\nt=0 0\r\n\
             m=video 5004 RTP/AVP 97\r\na=rtpmap:97 raw/90000\r\na=fmtp:97 {fmtp}\r\n"
        )
    };
    // What GStreamer's rtpvrawpay sends for format=RGB, and a 10-bit 4:2:2 stream.
    std::fs::write(&sdp, with("sampling=RGB; width=64; height=48; depth=8")).unwrap();
    assert_refused(&view_with_sdp(&sdp), &["--sdp", "RGB", "YCbCr-4:2:2"]);
    std::fs::write(
        &sdp,
        with("sampling=YCbCr-4:2:2; width=64; height=48; depth=10"),
    )
    .unwrap();
    assert_refused(&view_with_sdp(&sdp), &["depth", "10"]);
    assert_refused(&view_with_sdp(&tmp.path().join("none.sdp")), &["none.sdp"]);
}
