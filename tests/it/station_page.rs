//! The operator's page in a real headless Chromium, end to end on loopback:
//! `wavegate teleop send` (the shared CIF Foreman frames) → `wavegate station` ← Chromium
//! (`browser.rs`). The page paints the sent frames (pixel for pixel), a key press with Shift
//! held becomes drive datagrams at `--cmd-to`, releasing Shift sends one stop and then
//! nothing, closing the page sends a stop. The latencies are measured and printed, never
//! asserted. `WAVEGATE_UPDATE_SCREENSHOT=1` rewrites `docs/station.png` from this run.

use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde_json::Value;
use wavegate::Plane;
use wavegate::imageio::{Limits, read_grey};

use crate::browser::{ARROW_UP, Browser, MOD_SHIFT, SHIFT};
use crate::shared::shared_data;
use crate::station::Station;

/// The CIF Foreman sequence (300 frames) of the shared data.
fn foreman_dir() -> PathBuf {
    shared_data("video_sequences/foreman_cif_y")
}

fn foreman() -> Vec<Plane<u8>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(foreman_dir())
        .expect("the Foreman frames")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 300, "the CIF Foreman frames");
    files
        .iter()
        .map(|p| read_grey(p, &Limits::default()).expect("a Foreman frame"))
        .collect()
}

fn unix_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64() * 1e3)
}

/// `wavegate --json station` for the CIF frames, its commands to `cmd_to`.
fn start_station(cmd_to: SocketAddr) -> Station {
    Station::start_with(&[
        "--robot",
        "176,250,20",
        "--heading",
        "90",
        "--cmd-to",
        &cmd_to.to_string(),
        // A loaded machine may starve the sender for a while: the link-lost stop is
        // tests/it/station.rs's subject, not this test's.
        "--link-timeout",
        "2000",
    ])
}

/// The robot's end of `--cmd-to`.
struct Robot(UdpSocket);

impl Robot {
    fn bind() -> Robot {
        let s = UdpSocket::bind("127.0.0.1:0").expect("a UDP port on 127.0.0.1");
        s.set_read_timeout(Some(Duration::from_millis(20)))
            .expect("a read timeout");
        Robot(s)
    }

    fn addr(&self) -> SocketAddr {
        self.0.local_addr().expect("its address")
    }

    /// The next datagram (with its arrival time) within `within`.
    fn next(&self, within: Duration) -> Option<(Value, f64)> {
        let end = Instant::now() + within;
        let mut buf = [0u8; 2048];
        while Instant::now() < end {
            if let Ok(n) = self.0.recv(&mut buf) {
                let at = unix_ms();
                return Some((
                    serde_json::from_slice(&buf[..n]).expect("a JSON datagram"),
                    at,
                ));
            }
        }
        None
    }

    /// The next datagram matching `want` within 10 s (others skipped).
    #[track_caller]
    fn until(&self, what: &str, want: impl Fn(&Value) -> bool) -> (Value, f64) {
        let end = Instant::now() + Duration::from_secs(10);
        let mut skipped = Vec::new();
        while Instant::now() < end {
            if let Some((d, at)) = self.next(Duration::from_millis(100)) {
                if want(&d) {
                    return (d, at);
                }
                skipped.push(d);
            }
        }
        panic!("no {what} datagram at --cmd-to in 10 s; skipped {skipped:?}");
    }

    /// Every datagram within `time`.
    fn take(&self, time: Duration) -> Vec<Value> {
        let end = Instant::now() + time;
        let mut got = Vec::new();
        while let Some((d, _)) = self.next(end.saturating_duration_since(Instant::now())) {
            got.push(d);
        }
        got
    }
}

/// A drive datagram (its speed may be scaled to 0 by shared control near an obstacle).
fn drive(d: &Value) -> bool {
    d["stop"] == false && d["reason"] == "drive"
}

fn median_max(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[v.len() - 1])
}

#[test]
fn the_page_shows_the_robots_frames_and_drives_it_under_the_dead_man_rule() {
    let frames = foreman();
    let robot = Robot::bind();
    let station = start_station(robot.addr());
    let listen = station.listen;
    // Long enough for the whole test; the station outlives the stream (no --idle).
    let sender = std::thread::spawn(move || {
        Command::new(env!("CARGO_BIN_EXE_wavegate"))
            .args(["teleop", "send", "--dir"])
            .arg(foreman_dir())
            .args(["--to", &listen.to_string(), "--count", "1800"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("teleop send runs")
    });
    let mut sender = sender.join().expect("the sender starts");

    let mut b = Browser::launch();
    let page = b.new_page();
    b.navigate(&page, &format!("http://{}/", station.http));
    b.wait_for(&page, "window.wavegate && wavegate.framesPainted > 30");

    // The canvas (overlays off) is one of the sent frames, pixel for pixel, when the frame
    // on it is real (a predicted one is made up; on a loaded machine some are).
    let mut shown = Value::Null;
    for _ in 0..200 {
        shown = b.eval(
            &page,
            "(() => { wavegate.setOverlays({edges: false, distance: false, nearest: false, \
             rays: false, force: false, footprint: false, face: false}); \
             const c = document.getElementById('view'); \
             const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; \
             const g = []; for (let i = 0; i < d.length; i += 4) g.push(d[i]); \
             const s = wavegate.paintedState; \
             return {w: c.width, h: c.height, grey: g, shown: s && s.shown}; })()",
        );
        if shown["shown"] == "real" {
            break;
        }
        std::thread::sleep(Duration::from_millis(30));
    }
    assert_eq!(
        shown["shown"], "real",
        "no real frame on the canvas in 200 tries"
    );
    assert_eq!(
        (shown["w"].as_u64(), shown["h"].as_u64()),
        (Some(352), Some(288))
    );
    let grey: Vec<u8> = shown["grey"]
        .as_array()
        .expect("pixels")
        .iter()
        .map(|v| v.as_u64().unwrap_or(999) as u8)
        .collect();
    let best = frames
        .iter()
        .map(|f| f.data().iter().zip(&grey).filter(|(a, b)| a != b).count())
        .min()
        .expect("the frames");
    assert_eq!(best, 0, "the canvas is no sent frame");

    // Shift held, the up arrow: drive datagrams; the key press → datagram time is measured.
    b.eval(&page, "wavegate.setOverlays({edges: true, nearest: true, force: true, footprint: true, face: true, rays: true})");
    b.key(&page, "keyDown", SHIFT, MOD_SHIFT);
    let mut key_to_datagram = Vec::new();
    for _ in 0..10 {
        // The datagram that answers the press answers an input after the last one sent.
        let before = b
            .eval(&page, "wavegate.lastInput ? wavegate.lastInput.seq : 0")
            .as_u64()
            .expect("a sequence number");
        let pressed = unix_ms();
        b.key(&page, "keyDown", ARROW_UP, MOD_SHIFT);
        let (_, at) = robot.until("drive", |d| {
            drive(d) && d["operator_seq"].as_u64().is_some_and(|s| s > before)
        });
        key_to_datagram.push(at - pressed);
        let input = b.eval(&page, "wavegate.lastInput");
        assert!(input["enable"] == true && input["linear"] == 0.5, "{input}");
        b.key(&page, "keyUp", ARROW_UP, MOD_SHIFT);
    }
    b.key(&page, "keyDown", ARROW_UP, MOD_SHIFT);
    robot.until("drive", drive);
    let png = b.screenshot(&page);
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "a PNG screenshot");
    if std::env::var_os("WAVEGATE_UPDATE_SCREENSHOT").is_some() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/station.png");
        std::fs::write(&path, &png).expect("docs/station.png written");
    }

    // Shift released: one stop, then nothing.
    b.key(&page, "keyUp", SHIFT, 0);
    let (stop, _) = robot.until("stop", |d| d["stop"] == true);
    assert_eq!(stop["reason"], "released", "{stop}");
    let after = robot.take(Duration::from_millis(600));
    assert!(after.is_empty(), "datagrams after the stop: {after:?}");
    b.key(&page, "keyUp", ARROW_UP, 0);

    // Driving again, then the page closes: a stop, then nothing.
    b.key(&page, "keyDown", SHIFT, MOD_SHIFT);
    b.key(&page, "keyDown", ARROW_UP, MOD_SHIFT);
    robot.until("drive", drive);
    let urls = b.request_urls();
    b.close(&page);
    let (stop, _) = robot.until("stop", |d| d["stop"] == true);
    // A closing tab is hidden first, and the page releases its controls then: the stop is
    // `released` when that input makes it out before the socket closes, else `page-closed`.
    assert!(
        stop["reason"] == "released" || stop["reason"] == "page-closed",
        "{stop}"
    );
    let after = robot.take(Duration::from_millis(600));
    assert!(after.is_empty(), "datagrams after the stop: {after:?}");

    // Nothing the page loaded came from anywhere but the station.
    let http = station.http;
    assert!(urls.len() >= 4, "{urls:?}");
    for url in &urls {
        let here = url.starts_with(&format!("http://{http}/"))
            || url.starts_with(&format!("ws://{http}/"))
            || url.starts_with("data:");
        assert!(here, "a request left the station: {url}");
    }

    let _ = sender.kill();
    let _ = sender.wait();
    let summary = station.terminate();
    let (median, max) = median_max(key_to_datagram);
    eprintln!(
        "key press (DevTools dispatch) -> datagram at --cmd-to: median {median:.2} ms, \
         max {max:.2} ms (10 presses); station summary: {summary}"
    );
}
