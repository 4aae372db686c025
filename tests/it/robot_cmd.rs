//! Integration tests of the stand-in robot, `wavegate teleop send --cmd-listen`, on the
//! built binary: the station's command datagrams (made by the library's `CommandGate`)
//! arrive from a test socket and are printed as obeyed; a silent station is stopped once
//! by the robot's watchdog; garbage is counted and refused without a panic. Everything
//! stays on 127.0.0.1; each process is bounded in frames and time.

use std::net::UdpSocket;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use wavegate::Plane;
use wavegate::imageio::write_png_grey;
use wavegate::robot::{Axes, Force};
use wavegate::station::command::{CommandDatagram, CommandReason, OperatorInput};
use wavegate::station::{CommandGate, GateOptions};

use crate::teleop::{BIN, assert_one_line_error, free_port, wait_bound, wait_bounded};

/// Starts `teleop send --cmd-listen` of one small frame repeated `frames` times at 30 fps
/// (so it runs about `frames / 30` s) to a sink socket; returns the process, the command
/// address and the sink (kept open so the video has somewhere to go).
fn start_robot(dir: &Path, frames: usize, args: &[&str]) -> (Child, String, UdpSocket) {
    let frame = Plane::from_fn(64, 48, |x, y| ((x * 3 + y * 5) % 256) as u8);
    write_png_grey(dir.join("f000.png"), &frame).unwrap();
    let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = free_port();
    let listen = format!("127.0.0.1:{port}");
    let mut child = Command::new(BIN)
        .args(["teleop", "send", "--dir"])
        .arg(dir)
        .args(["--to", &sink.local_addr().unwrap().to_string()])
        .args(["--count", &frames.to_string(), "--cmd-listen", &listen])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start wavegate teleop send");
    wait_bound(port, &mut child);
    (child, listen, sink)
}

/// The JSON lines of a finished run that exited 0.
fn lines(out: &Output) -> Vec<serde_json::Value> {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l:?}")))
        .collect()
}

fn commands(lines: &[serde_json::Value]) -> Vec<CommandDatagram> {
    lines
        .iter()
        .filter(|l| l["type"] == "command")
        .map(|l| serde_json::from_value(l.clone()).expect("a command line"))
        .collect()
}

fn op(seq: u64, enable: bool, linear: f32) -> OperatorInput {
    OperatorInput {
        seq,
        linear,
        angular: -0.25,
        enable,
        t: 0.0,
    }
}

#[test]
fn the_stand_in_robot_prints_each_command_the_station_sends() {
    let tmp = tempfile::tempdir().unwrap();
    let (robot, listen, _sink) = start_robot(tmp.path(), 45, &["--json"]);
    // The station's datagrams, from the gate itself: a press, four drives, a release.
    let ms = Duration::from_millis;
    let mut gate = CommandGate::new(GateOptions::default()).unwrap();
    gate.frame_arrived(ms(0), Force::new(-0.5, 0.0, Axes::Base), 1.0);
    assert!(gate.input(1, &op(1, false, 0.0), ms(1)).is_none());
    let mut sent: Vec<CommandDatagram> = (2..6u64)
        .filter_map(|k| gate.input(1, &op(k, true, 0.1 * k as f32), ms(10 * k)))
        .collect();
    sent.extend(gate.input(1, &op(6, false, 0.0), ms(70)));
    assert_eq!(sent.len(), 5);
    let station = UdpSocket::bind("127.0.0.1:0").unwrap();
    for d in &sent {
        station
            .send_to(&serde_json::to_vec(d).unwrap(), &listen)
            .unwrap();
    }
    let out = wait_bounded(robot, Duration::from_secs(30));
    let lines = lines(&out);
    let obeyed = commands(&lines);
    // Every datagram as sent, in order (the assist factor of 0.5 and all), then the last
    // stop when sending ended; no watchdog stop, since the station's last word was a stop.
    assert_eq!(obeyed[..5], sent[..], "{lines:#?}");
    assert_eq!(obeyed.len(), 6, "{lines:#?}");
    let last = obeyed[5];
    assert_eq!(
        (last.reason, last.stop, last.linear, last.seq),
        (CommandReason::Shutdown, true, 0.0, sent[4].seq)
    );
    let summary = lines.last().unwrap();
    assert_eq!(summary["type"], "summary");
    assert_eq!(summary["frames"], 45);
    assert_eq!(summary["commands"]["drives"], 4);
    assert_eq!(summary["commands"]["stops"], 1);
    assert_eq!(summary["commands"]["refused"]["stale"], 0);
}

#[test]
fn a_station_that_goes_silent_is_stopped_once_by_the_robots_watchdog() {
    let tmp = tempfile::tempdir().unwrap();
    // 1.5 s of sending against a 100 ms watchdog.
    let (robot, listen, _sink) = start_robot(tmp.path(), 45, &["--cmd-timeout", "100"]);
    let ms = Duration::from_millis;
    let mut gate = CommandGate::new(GateOptions::default()).unwrap();
    gate.frame_arrived(ms(0), Force::zero(Axes::Base), 1.0);
    gate.input(1, &op(1, false, 0.0), ms(1));
    let station = UdpSocket::bind("127.0.0.1:0").unwrap();
    for k in 2..5u64 {
        let d = gate.input(1, &op(k, true, 0.3), ms(10 * k)).unwrap();
        station
            .send_to(&serde_json::to_vec(&d).unwrap(), &listen)
            .unwrap();
    }
    // Then nothing: the station has crashed without a stop.
    let out = wait_bounded(robot, Duration::from_secs(30));
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let text: Vec<&str> = stdout.lines().collect();
    let summary = text.last().expect("a summary line");
    assert!(
        summary.contains("obeyed 3 drives and 0 stops, 1 watchdog stops, refused 0 of 3"),
        "{summary}"
    );
    let lines: Vec<serde_json::Value> = text[..text.len() - 1]
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let obeyed = commands(&lines);
    let reasons: Vec<CommandReason> = obeyed.iter().map(|c| c.reason).collect();
    use CommandReason::{Drive, Shutdown, Watchdog};
    assert_eq!(
        reasons,
        [Drive, Drive, Drive, Watchdog, Shutdown],
        "{stdout}"
    );
    let stop = obeyed[3];
    assert_eq!((stop.stop, stop.linear, stop.angular), (true, 0.0, 0.0));
    assert_eq!(
        stop.seq, obeyed[2].seq,
        "the watchdog's stop carries the last seq"
    );
    assert!(stop.time < obeyed[4].time);
}

#[test]
fn garbage_datagrams_are_counted_and_refused_with_one_line_per_kind() {
    let tmp = tempfile::tempdir().unwrap();
    let (robot, listen, _sink) = start_robot(tmp.path(), 30, &["--json"]);
    let good = CommandDatagram {
        schema_version: wavegate::SCHEMA_VERSION,
        seq: 7,
        time: 1.0,
        linear: 0.2,
        angular: 0.0,
        stop: false,
        reason: CommandReason::Drive,
        assist: 1.0,
        operator_seq: Some(3),
    };
    let good_text = serde_json::to_string(&good).unwrap();
    let station = UdpSocket::bind("127.0.0.1:0").unwrap();
    let garbage: Vec<Vec<u8>> = vec![
        b"garbage".to_vec(),
        vec![0xff; 40],
        b"{\"seq\":1}".to_vec(),
        vec![b'{'; 2000],
        vec![b' '; 1025],
        good_text
            .replace("\"schema_version\":1", "\"schema_version\":2")
            .into_bytes(),
        good_text.replace("0.2", "1e39").into_bytes(),
        good_text.clone().into_bytes(),
        // A duplicate of the good one: stale.
        good_text.clone().into_bytes(),
        Vec::new(),
    ];
    for g in &garbage {
        station.send_to(g, &listen).unwrap();
    }
    let out = wait_bounded(robot, Duration::from_secs(30));
    let lines = lines(&out);
    let obeyed = commands(&lines);
    assert_eq!(obeyed.first(), Some(&good), "{lines:#?}");
    assert!(
        obeyed[1..].iter().all(|c| c.stop),
        "only the good one drove: {lines:#?}"
    );
    let refused = &lines.last().unwrap()["commands"]["refused"];
    assert_eq!(
        *refused,
        serde_json::json!({"too_long": 2, "not_json": 4, "schema": 1, "non_finite": 1, "stale": 1})
    );
    assert_eq!(lines.last().unwrap()["commands"]["datagrams"], 10);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let told: Vec<&str> = stderr.lines().collect();
    assert_eq!(told.len(), 5, "one line per kind: {told:#?}");
    for kind in ["too-long", "not-json", "schema", "non-finite", "stale"] {
        assert_eq!(
            told.iter()
                .filter(|l| l.contains(&format!("further {kind} ones")))
                .count(),
            1,
            "{kind}: {told:#?}"
        );
    }
}

#[test]
fn bad_robot_flags_and_a_taken_command_port_are_one_line_errors() {
    let tmp = tempfile::tempdir().unwrap();
    write_png_grey(tmp.path().join("f000.png"), &Plane::new(64, 48)).unwrap();
    let dir = tmp.path().to_str().unwrap();
    let send = |args: &[&str]| {
        Command::new(BIN)
            .args([
                "teleop",
                "send",
                "--dir",
                dir,
                "--to",
                "127.0.0.1:9",
                "--count",
                "1",
            ])
            .args(args)
            .output()
            .unwrap()
    };
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    assert_one_line_error(&send(&["--cmd-listen", &addr]), &addr);
    for (args, names) in [
        (
            &["--cmd-listen", "127.0.0.1:0", "--cmd-timeout", "0"][..],
            "--cmd-timeout",
        ),
        (&["--cmd-timeout", "100"][..], "--cmd-listen"),
        (&["--cmd-listen", "nowhere"][..], "nowhere"),
    ] {
        let out = send(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(names), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}
