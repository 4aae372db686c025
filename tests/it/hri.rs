//! The HRI loop end to end on a recorded sequence: a staff member (a Yale subject, enrolled
//! from whole frames in a temporary gallery) walks into view and out of it while an
//! obstacle approaches the robot. The identity appears, survives one corrupted frame,
//! disappears; the audit log gets a line only on each change; the force rises as the
//! obstacle comes closer. Also the refusals (cropped gallery, bad --robot) and `-o`.

use std::path::{Path, PathBuf};
use std::process::Command;

use wavegate::Plane;
use wavegate::imageio::{Limits, read_grey, write_png_grey};

use crate::cli_edges::{assert_one_line_error, os, wavegate};
use crate::shared::shared_data;

const KEY: &str = "wavegate-demo-key-not-a-secret-0123456789";
const W: usize = 640;
const H: usize = 480;
/// Frames 2..=9 show the face; frame 6 lost most of its face rows on the link.
const FRAMES: usize = 14;
const FACE_IN: std::ops::RangeInclusive<usize> = 2..=9;
const CORRUPTED: usize = 6;

fn yale(name: &str) -> PathBuf {
    shared_data(&format!("yalefaces/{name}.png"))
}

/// A whole-frame gallery of four Yale subjects (four images each) at a target FMR of 5 %.
fn gallery(dir: &Path) -> PathBuf {
    gallery_of(dir, &["02", "05", "07", "09"])
}

/// A whole-frame gallery of the Yale `subjects` (four images each) at a target FMR of 5 %.
fn gallery_of(dir: &Path, subjects: &[&str]) -> PathBuf {
    let g = dir.join("staff");
    for &s in subjects {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_wavegate"));
        cmd.env("WAVEGATE_KEY", KEY)
            .args(["enroll", "--fmr", "0.05", "--gallery"])
            .arg(&g)
            .args(["--id", &format!("yale{s}"), "--name", &format!("Yale {s}")]);
        for c in ["normal", "happy", "sad", "sleepy"] {
            cmd.arg(yale(&format!("subject{s}.{c}")));
        }
        let out = cmd.output().expect("the wavegate binary runs");
        assert!(
            out.status.success(),
            "enrol: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    g
}

/// The sequence: a flat background, the (not enrolled) Yale frame of subject 02 pasted at
/// a moving position in frames 2..=9 (its face rows flattened to the background grey in frame 6, as after a burst of
/// lost packets), and a bright block whose left edge approaches the robot at (80, 440).
fn sequence(dir: &Path) -> PathBuf {
    let face = read_grey(yale("subject02.noglasses"), &Limits::default()).unwrap();
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    for k in 0..FRAMES {
        let block_x = 300 - 13 * k;
        let mut f = Plane::from_fn(
            W,
            H,
            |x, y| if y >= 380 && x >= block_x { 255u8 } else { 40 },
        );
        if FACE_IN.contains(&k) {
            let x0 = 300 - 10 * (k - 2);
            for y in 0..face.height() {
                for x in 0..face.width() {
                    let blank = k == CORRUPTED && (40..200).contains(&y);
                    f.set(x0 + x, y, if blank { 40 } else { face.get(x, y) });
                }
            }
        }
        write_png_grey(frames.join(format!("f{k:03}.png")), &f).unwrap();
    }
    frames
}

fn hri(
    gallery: &Path,
    frames: &Path,
    audit: &Path,
    extra: &[&std::ffi::OsStr],
) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .env("WAVEGATE_KEY", KEY)
        .args([
            "--json",
            "hri",
            "--min-face",
            "80",
            "--robot",
            "80,440,20",
            "--gallery",
        ])
        .arg(gallery)
        .arg("--frames")
        .arg(frames)
        .arg("--audit")
        .arg(audit)
        .args(extra)
        .output()
        .expect("the wavegate binary runs")
}

#[test]
fn a_staff_member_walks_in_and_out_while_an_obstacle_approaches() {
    let tmp = tempfile::tempdir().unwrap();
    let g = gallery(tmp.path());
    let frames = sequence(tmp.path());
    let audit = tmp.path().join("audit.log");
    let pictures = tmp.path().join("annotated");
    let out = hri(&g, &frames, &audit, &[os("-o"), pictures.as_os_str()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "hri: {stderr}");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    assert_eq!(lines.len(), FRAMES);

    // Per frame: the raw answer, then the smoothed person.
    let raw: Vec<Option<String>> = lines
        .iter()
        .map(|l| l["frame_identity"]["staff_id"].as_str().map(str::to_string))
        .collect();
    let person: Vec<Option<String>> = lines
        .iter()
        .map(|l| l["person"]["staff_id"].as_str().map(str::to_string))
        .collect();
    for (k, l) in lines.iter().enumerate() {
        assert_eq!(l["frame"], k as u64);
        assert_eq!(l["shown"], "real");
        for field in ["faces_found", "force", "clearance", "ms", "person"] {
            assert!(l.get(field).is_some(), "frame {k} lacks {field}: {l}");
        }
        let expect_face = FACE_IN.contains(&k) && k != CORRUPTED;
        assert_eq!(
            l["faces_found"].as_u64().unwrap() > 0,
            expect_face,
            "frame {k}: {l}"
        );
    }
    let yale02 = Some("yale02".to_string());
    // Alone, the face frames identify yale02 (a frame may fall under the threshold at some
    // position: that is what the smoothing is for), the corrupted one nobody.
    let matched = FACE_IN.filter(|&k| raw[k] == yale02).count();
    assert!(matched >= 6, "raw answers {raw:?}");
    assert!(raw.iter().all(|r| r.is_none() || *r == yale02), "{raw:?}");
    assert_eq!(raw[CORRUPTED], None);
    // Window 5, 3 votes, counted the obvious way from the raw answers.
    let expected: Vec<Option<String>> = (0..FRAMES)
        .map(|k| {
            let votes = raw[k.saturating_sub(4)..=k]
                .iter()
                .filter(|r| **r == yale02)
                .count();
            (votes >= 3).then(|| yale02.clone()).flatten()
        })
        .collect();
    assert_eq!(person, expected, "raw {raw:?}");
    // It appears, holds through the corrupted frame and is gone at the end.
    assert_eq!(person[CORRUPTED], yale02, "{person:?}");
    assert_eq!(person[FRAMES - 1], None);
    let appear = person.iter().position(|p| p.is_some()).unwrap();
    let gone = appear + person[appear..].iter().position(|p| p.is_none()).unwrap();
    assert!(person[gone..].iter().all(Option::is_none), "{person:?}");
    assert_eq!(lines[CORRUPTED]["person"]["name"], "Yale 02");
    assert_eq!(lines[CORRUPTED]["person"]["decision"], "identified");

    // The audit log: one line per change of the smoothed answer (nobody, yale02, nobody).
    let log = std::fs::read_to_string(&audit).unwrap();
    let records: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let decisions: Vec<(String, Option<String>, String)> = records
        .iter()
        .map(|r| {
            (
                r["decision"].as_str().unwrap().to_string(),
                r["identified"].as_str().map(str::to_string),
                r["image"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(
        decisions,
        [
            ("unknown".into(), None, "hri frame 0".into()),
            (
                "identified".into(),
                yale02.clone(),
                format!("hri frame {appear}")
            ),
            ("unknown".into(), None, format!("hri frame {gone}")),
        ]
    );

    // The force: zero while the block is beyond the influence distance, then rising as it
    // approaches; the clearance falls by the block's 13 px per frame.
    let clearance: Vec<f64> = lines
        .iter()
        .map(|l| l["clearance"].as_f64().unwrap())
        .collect();
    let force: Vec<f64> = lines
        .iter()
        .map(|l| l["force"]["magnitude"].as_f64().unwrap())
        .collect();
    for k in 1..FRAMES {
        assert!(clearance[k] < clearance[k - 1], "clearance {clearance:?}");
        assert!(force[k] >= force[k - 1], "force {force:?}");
    }
    assert_eq!(force[0], 0.0);
    assert!(force[FRAMES - 1] > 0.1, "force {force:?}");
    // It pushes away from the block (to the left).
    assert!(lines[FRAMES - 1]["force"]["fx"].as_f64().unwrap() < 0.0);

    // The annotated frames: one PNG per frame, the frame's size.
    for k in 0..FRAMES {
        let p = pictures.join(format!("hri_{k:05}.png"));
        let img = read_grey(&p, &Limits::default()).unwrap();
        assert_eq!(img.dims(), (W, H), "{}", p.display());
    }
}

/// Frames of a 640×480 scene with the Yale frame `subjectNN.condition` pasted at (200, 0), one
/// per `(subject, condition)`, in order.
fn walk_past(dir: &Path, faces: &[(&str, &str)]) -> PathBuf {
    let frames = dir.join("walk");
    std::fs::create_dir_all(&frames).unwrap();
    for (k, (subject, condition)) in faces.iter().enumerate() {
        let face = read_grey(
            yale(&format!("subject{subject}.{condition}")),
            &Limits::default(),
        )
        .unwrap();
        let mut f = Plane::filled(W, H, 40u8);
        for y in 0..face.height() {
            for x in 0..face.width() {
                f.set(200 + x, y, face.get(x, y));
            }
        }
        write_png_grey(frames.join(format!("f{k:03}.png")), &f).unwrap();
    }
    frames
}

/// Runs `hri --json` over the `faces` walking past a gallery of the Yale `staff`; returns the
/// JSON line of each frame and the audit records.
fn walk(
    staff: &[&str],
    faces: &[(&str, &str)],
) -> (Vec<serde_json::Value>, Vec<serde_json::Value>) {
    let tmp = tempfile::tempdir().unwrap();
    let g = gallery_of(tmp.path(), staff);
    let frames = walk_past(tmp.path(), faces);
    let audit = tmp.path().join("audit.log");
    let out = hri(&g, &frames, &audit, &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let parse = |l: &str| serde_json::from_str::<serde_json::Value>(l).expect("JSON lines");
    let lines: Vec<_> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(parse)
        .collect();
    assert_eq!(lines.len(), faces.len());
    let log = std::fs::read_to_string(&audit).unwrap();
    (lines, log.lines().map(parse).collect())
}

/// Four people who are not enrolled, four Yale frames each.
fn strangers() -> Vec<(&'static str, &'static str)> {
    let mut faces = Vec::new();
    for stranger in ["03", "04", "06", "08"] {
        for condition in ["glasses", "noglasses", "surprised", "wink"] {
            faces.push((stranger, condition));
        }
    }
    faces
}

/// The frame number of an audit record written by the HRI loop (`hri frame N`).
fn audit_frame(record: &serde_json::Value) -> usize {
    let image = record["image"].as_str().unwrap();
    image.trim_start_matches("hri frame ").parse().unwrap()
}

/// Issue 15, item 1 (b): the README's own example gallery (yale02 alone) and four people who
/// are not enrolled walking past. Before the fix every frame voted for its nearest enrolled
/// person, whatever its score, and 14 of 16 frames named yale02.
#[test]
fn strangers_walking_past_a_one_person_gallery_are_nobody() {
    let faces = strangers();
    let (lines, audit) = walk(&["02"], &faces);
    for (k, l) in lines.iter().enumerate() {
        assert!(l["person"].is_null(), "frame {k} names a stranger: {l}");
        assert!(l["frame_identity"]["staff_id"].is_null(), "frame {k}: {l}");
    }
    // The faces were seen and scored: the test is not passing for want of a face.
    let scored = lines
        .iter()
        .filter(|l| l["frame_identity"]["score"].is_number());
    assert!(scored.count() >= 12, "{lines:?}");
    assert!(
        audit.iter().all(|r| r["decision"] == "unknown"),
        "{audit:?}"
    );
}

/// Issue 15, item 1 (a): a staff member, then strangers. The staff member's votes leave the
/// default window (5 frames, 3 votes) after at most window − votes = 2 frames; from then on
/// nobody is named and no audit line says `identified`.
#[test]
fn strangers_after_a_staff_member_are_never_named() {
    let staff = ["glasses", "noglasses", "wink", "centerlight", "rightlight"];
    let mut faces: Vec<(&str, &str)> = staff.iter().map(|&c| ("02", c)).collect();
    let first_stranger = faces.len();
    faces.extend(strangers());
    let (lines, audit) = walk(&["02", "05", "07", "09"], &faces);
    let grace = 5 - 3;
    assert_eq!(lines[first_stranger - 1]["person"]["staff_id"], "yale02");
    for (k, l) in lines.iter().enumerate().skip(first_stranger) {
        let own = &l["frame_identity"];
        if own["decision"] == "unknown" {
            assert!(own["staff_id"].is_null(), "frame {k}: {own}");
        }
        if k >= first_stranger + grace {
            assert!(l["person"].is_null(), "frame {k} names a stranger: {l}");
        }
    }
    for r in &audit {
        if audit_frame(r) >= first_stranger + grace {
            assert_ne!(r["decision"], "identified", "{r}");
        }
    }
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let frames = tmp.path().join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    write_png_grey(frames.join("a.png"), &Plane::filled(64, 48, 9u8)).unwrap();
    let audit = tmp.path().join("audit.log");
    // The demo gallery is cropped-mode: it cannot identify whole frames.
    let demo = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/gallery"));
    let out = Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .env("WAVEGATE_KEY", KEY)
        .args(["hri", "--robot", "30,40,5", "--gallery"])
        .arg(&demo)
        .arg("--frames")
        .arg(&frames)
        .arg("--audit")
        .arg(&audit)
        .output()
        .expect("the wavegate binary runs");
    assert_one_line_error(&out, "cropped", &["frame"]);
    // A robot that is not X,Y,R.
    let out = wavegate(&[
        os("hri"),
        os("--gallery"),
        demo.as_os_str(),
        os("--robot"),
        os("1,x,3"),
        os("--frames"),
        frames.as_os_str(),
    ]);
    assert_one_line_error(&out, "--robot", &[]);
    // A wait beyond any deadline the receiver can represent (it panicked), a rate far
    // outside a camera's.
    for (flag, value) in [("--wait", "18446744073709551615"), ("--fps", "1e-20")] {
        let out = wavegate(&[
            os("hri"),
            os("--gallery"),
            demo.as_os_str(),
            os("--robot"),
            os("30,40,5"),
            os("--listen"),
            os("127.0.0.1:9"),
            os(flag),
            os(value),
        ]);
        // clap's own message for a value out of range, ours for the rate: exit 2, no panic.
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {stderr}");
        assert!(
            stderr.contains(flag) && !stderr.contains("panicked"),
            "{stderr}"
        );
    }
    assert!(!audit.exists(), "nothing decided, nothing audited");
}

/// Waits until some process has bound UDP `port` on 127.0.0.1 (our own bind then fails).
fn wait_bound(port: u16, child: &mut std::process::Child) {
    let start = std::time::Instant::now();
    while std::net::UdpSocket::bind(("127.0.0.1", port)).is_ok() {
        if let Ok(Some(status)) = child.try_wait() {
            panic!("wavegate hri exited before binding port {port}: {status}");
        }
        assert!(
            start.elapsed() < std::time::Duration::from_secs(20),
            "nothing bound {port}"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// `wavegate teleop send --dir frames --to listen extra...`, which must succeed.
fn send(frames: &Path, listen: &str, extra: &[&str]) {
    let mut args = vec![os("teleop"), os("send"), os("--dir"), frames.as_os_str()];
    args.extend([os("--to"), os(listen)]);
    args.extend(extra.iter().copied().map(os));
    let sent = wavegate(&args);
    let stderr = String::from_utf8_lossy(&sent.stderr);
    assert!(sent.status.success(), "teleop send: {stderr}");
}

#[test]
fn live_frames_from_the_teleop_link_say_how_they_were_shown() {
    let tmp = tempfile::tempdir().unwrap();
    let g = gallery(tmp.path());
    let frames = sequence(tmp.path());
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free port")
        .port();
    let listen = format!("127.0.0.1:{port}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wavegate"))
        .env("WAVEGATE_KEY", KEY)
        .args(["--json", "hri", "--robot", "80,440,20", "--gallery"])
        .arg(&g)
        .args([
            "--listen",
            &listen,
            // Generous: a loaded CI machine may starve the sender or the loop for a while.
            "--deadline",
            "400",
            "--idle",
            "2500",
            "--fps",
            "4",
        ])
        .args(["--count", &FRAMES.to_string(), "--audit"])
        .arg(tmp.path().join("audit.log"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the wavegate binary runs");
    wait_bound(port, &mut child);
    send(&frames, &listen, &["--fps", "4"]);
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect();
    assert!(
        !lines.is_empty() && lines.len() <= FRAMES,
        "{} lines",
        lines.len()
    );
    let mut real = 0;
    for l in &lines {
        let shown = l["shown"].as_str().unwrap();
        assert!(["real", "concealed", "predicted"].contains(&shown), "{l}");
        assert_eq!(
            l["concealed_lines"].as_u64().unwrap() > 0,
            shown == "concealed",
            "{l}"
        );
        real += usize::from(shown == "real");
    }
    // Loopback loses nothing: most frames arrive whole (a loaded machine may make one late).
    let kinds: Vec<&str> = lines.iter().map(|l| l["shown"].as_str().unwrap()).collect();
    assert!(
        2 * real >= lines.len(),
        "{real} real of {}: {kinds:?}",
        lines.len()
    );
}

/// Issue 15, item 14: a live loop that got nothing says so and exits 2 (it used to exit 0
/// printing nothing), naming why packets were refused when some came.
#[test]
fn a_live_loop_that_received_nothing_exits_2() {
    let tmp = tempfile::tempdir().unwrap();
    let g = gallery_of(tmp.path(), &["02", "05"]);
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free port")
        .port();
    let listen = format!("127.0.0.1:{port}");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_wavegate"));
    cmd.env("WAVEGATE_KEY", KEY)
        .args(["hri", "--robot", "80,440,20", "--gallery"])
        .arg(&g)
        .args(["--listen", &listen, "--wait", "300", "--idle", "300"])
        .arg("--audit")
        .arg(tmp.path().join("audit.log"));
    let out = cmd.output().expect("the wavegate binary runs");
    assert_one_line_error(&out, "no frame came", &[&listen]);
    // Packets of another payload type: refused, and the reason is named.
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the wavegate binary runs");
    wait_bound(port, &mut child);
    let frames = walk_past(tmp.path(), &[("02", "glasses"), ("02", "wink")]);
    send(&frames, &listen, &["--payload-type", "97"]);
    let out = child.wait_with_output().unwrap();
    assert_one_line_error(&out, "payload type 97", &[]);
}
