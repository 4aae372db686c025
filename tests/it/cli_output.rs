//! Integration tests: no output failure panics. Every command runs with stdout as a closed
//! pipe (ends quietly with the exit code it has with a working stdout) and as `/dev/full`
//! (exit 2, one line on stderr), with and without `--json`; argument errors under `--json`
//! are one JSON document on stdout.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// The demo gallery's key (demo only, printed in the README).
pub const DEMO_KEY: &str = "wavegate-demo-key-not-a-secret-0123456789";

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn wg(args: &[String]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_wavegate"));
    c.env("WAVEGATE_KEY", DEMO_KEY);
    // Each command of the matrix passes --state where it takes one; the others must not
    // touch the user's state.
    c.env(
        "WAVEGATE_STATE",
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli-output-state.json"),
    );
    c.stdin(Stdio::null());
    c.args(args);
    c
}

fn show(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn no_panic(o: &Output, what: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !err.contains("panicked")
            && !err.contains("RUST_BACKTRACE")
            && o.status.code() != Some(101),
        "{what}: panicked\n{}",
        show(o)
    );
}

/// The commands of the matrix, each run against a fresh copy of the demo gallery.
fn commands(dir: &Path) -> Vec<Vec<String>> {
    let g = dir.join("g");
    copy_dir(&repo().join("gallery"), &g);
    let state = dir.join("state.json");
    let probe = repo().join("tests/data/probes/s12_9.pgm");
    let crop = repo().join("tests/data/checkpoint/s35/1.pgm");
    let s = |p: &Path| p.display().to_string();
    let gal = ["--gallery".to_string(), s(&g), "--state".into(), s(&state)];
    let out = |name: &str| s(&dir.join(name));
    let mut v: Vec<Vec<String>> = vec![
        ["verify", "--claim", "s12"].map(String::from).to_vec(),
        ["verify", "--claim", "s1"].map(String::from).to_vec(),
        ["identify", "--top", "3"].map(String::from).to_vec(),
        ["gallery", "list"].map(String::from).to_vec(),
        ["gallery", "show", "s1"].map(String::from).to_vec(),
        ["gallery", "check"].map(String::from).to_vec(),
    ];
    for c in &mut v {
        c.extend(gal.iter().cloned());
        if c[0] == "verify" || c[0] == "identify" {
            c.push(s(&probe));
        }
    }
    v.push(vec!["detect".into(), s(&crop)]);
    v.push(vec!["edges".into(), s(&crop), "-o".into(), out("e.png")]);
    v.push(vec!["wavelet".into(), s(&crop), "-o".into(), out("w.png")]);
    v.push(
        [
            "bench", "edges", "--size", "64x48", "--repeat", "1", "--warmup", "0", "--only",
            "sobel",
        ]
        .map(String::from)
        .to_vec(),
    );
    v.push(vec!["--help".into()]);
    v.push(vec!["--version".into()]);
    v.push(vec!["verify".into(), "--no-such-flag".into()]);
    v.push(vec!["verify".into(), "--gallery".into(), s(&g)]);
    v
}

/// Copies a directory tree.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let t = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &t);
        } else {
            std::fs::copy(e.path(), &t).unwrap();
        }
    }
}

#[test]
fn closed_and_full_stdout_never_panic() {
    let dir = tempfile::tempdir().unwrap();
    for base in commands(dir.path()) {
        for json in [false, true] {
            let mut args = base.clone();
            if json {
                args.push("--json".into());
            }
            let what = args.join(" ");
            let normal = wg(&args).output().unwrap();
            no_panic(&normal, &what);
            let want = normal.status.code().unwrap();
            assert!(want <= 2, "{what}: {}", show(&normal));

            // A closed pipe: the reader end is dropped before the command starts.
            let (reader, writer) = std::io::pipe().unwrap();
            drop(reader);
            let closed = wg(&args)
                .stdout(writer)
                .stderr(Stdio::piped())
                .output()
                .unwrap();
            no_panic(&closed, &format!("{what} | (closed)"));
            assert_eq!(
                closed.status.code(),
                Some(want),
                "{what} | (closed): the exit code of the decision\n{}",
                show(&closed)
            );
            assert!(
                closed.stderr == normal.stderr || want == 2,
                "{what} | (closed): quiet (nothing on stderr but what it always says)\n{}",
                show(&closed)
            );

            #[cfg(target_os = "linux")]
            {
                let full = std::fs::OpenOptions::new()
                    .write(true)
                    .open("/dev/full")
                    .unwrap();
                let o = wg(&args)
                    .stdout(full)
                    .stderr(Stdio::piped())
                    .output()
                    .unwrap();
                no_panic(&o, &format!("{what} > /dev/full"));
                let err = String::from_utf8_lossy(&o.stderr);
                if normal.stdout.is_empty() {
                    assert_eq!(
                        o.status.code(),
                        Some(want),
                        "{what} > /dev/full\n{}",
                        show(&o)
                    );
                } else {
                    assert_eq!(o.status.code(), Some(2), "{what} > /dev/full\n{}", show(&o));
                    assert!(
                        err.contains("cannot write to stdout") || want == 2,
                        "{what} > /dev/full: says so\n{}",
                        show(&o)
                    );
                }
                if o.status.code() == Some(2) && !err.contains("Usage:") {
                    assert_eq!(
                        err.trim_end().lines().count(),
                        1,
                        "{what}: one line\n{}",
                        show(&o)
                    );
                }
            }
        }
    }
}

#[test]
fn argument_errors_under_json_are_json() {
    for args in [
        &["--json", "verify", "--gallery", "g", "x.png"][..],
        &["verify", "--gallery", "g", "x.png", "--json"][..],
        &["verify", "--no-such-flag", "--json"][..],
        &["--json", "no-such-command"][..],
        &[
            "identify",
            "--top",
            "0",
            "--gallery",
            "g",
            "x.png",
            "--json",
        ][..],
    ] {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        let o = wg(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}\n{}", show(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout)
            .unwrap_or_else(|e| panic!("{args:?}: not JSON ({e})\n{}", show(&o)));
        let msg = v["error"]
            .as_str()
            .unwrap_or_else(|| panic!("{args:?}: no error\n{}", show(&o)));
        assert!(
            !msg.is_empty() && !msg.contains('\n'),
            "{args:?}: one line: {msg:?}"
        );
        assert_eq!(
            String::from_utf8_lossy(&o.stdout)
                .trim_end()
                .lines()
                .count(),
            1
        );
    }
    // Without --json, clap's text stays (with its usage line), still exit 2.
    let o = wg(&["verify".into(), "--no-such-flag".into()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty());
    assert!(String::from_utf8_lossy(&o.stderr).contains("Usage:"));
}

/// detect -o: says "wrote", writes the format the extension names, `-` is PNG on stdout,
/// an unknown extension is refused (exit 2, nothing written).
#[test]
fn detect_output_format_by_extension_and_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let frame = dir.path().join("frame.pgm");
    let (w, h) = (160usize, 120usize);
    let mut bytes = format!("P5\n{w} {h}\n255\n").into_bytes();
    bytes.extend((0..w * h).map(|i| (i % 251) as u8));
    std::fs::write(&frame, bytes).unwrap();
    let s = |p: &Path| p.display().to_string();
    let jpg = dir.path().join("boxes.jpg");
    let o = wg(&["detect".into(), s(&frame), "-o".into(), s(&jpg)])
        .output()
        .unwrap();
    assert!(
        o.status.code() == Some(0) || o.status.code() == Some(1),
        "{}",
        show(&o)
    );
    assert!(
        String::from_utf8_lossy(&o.stdout).contains(&format!("wrote {}", s(&jpg))),
        "{}",
        show(&o)
    );
    assert_eq!(
        &std::fs::read(&jpg).unwrap()[..2],
        &[0xFF, 0xD8],
        "JPEG bytes"
    );
    let o = wg(&["detect".into(), s(&frame), "-o".into(), "-".into()])
        .output()
        .unwrap();
    assert_eq!(&o.stdout[..8], b"\x89PNG\r\n\x1a\n", "{}", show(&o));
    assert!(!Path::new("-").exists());
    let bad = dir.path().join("boxes.xyz");
    let o = wg(&["detect".into(), s(&frame), "-o".into(), s(&bad)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", show(&o));
    assert!(!bad.exists());
}

/// Runs `args` with `input` piped on stdin.
fn wg_stdin(args: &[String], input: &[u8]) -> Output {
    use std::io::Write as _;
    let mut child = wg(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // A command that fails before reading closes its stdin: a broken pipe here is fine.
    let _ = stdin.write_all(input);
    drop(stdin);
    child.wait_with_output().unwrap()
}

/// An image argument of `-` reads the image from stdin (a camera pipeline): `verify` decides
/// the same as from the file and audits the source as `<stdin>`; `detect -` finds the same
/// faces; an empty or truncated stream is exit 2 with one line naming `<stdin>`.
#[test]
fn image_from_stdin() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g");
    copy_dir(&repo().join("gallery"), &g);
    let s = |p: &Path| p.display().to_string();
    let probe = repo().join("tests/data/probes/s7_8.pgm");
    let bytes = std::fs::read(&probe).unwrap();
    let audit = dir.path().join("audit.log");
    let verify = |image: &str| -> Vec<String> {
        [
            "--json",
            "verify",
            "--gallery",
            &s(&g),
            "--state",
            &s(&dir.path().join("state.json")),
            "--audit",
            &s(&audit),
            "--claim",
            "s7",
            image,
        ]
        .map(String::from)
        .to_vec()
    };
    let from_file = wg(&verify(&s(&probe))).output().unwrap();
    let from_stdin = wg_stdin(&verify("-"), &bytes);
    assert_eq!(from_stdin.status.code(), Some(0), "{}", show(&from_stdin));
    let score = |o: &Output| {
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (v["decision"].clone(), v["score"].clone())
    };
    assert_eq!(score(&from_stdin), score(&from_file));
    let log = std::fs::read_to_string(&audit).unwrap();
    assert!(log.lines().last().unwrap().contains("<stdin>"), "{log}");

    let scene = repo().join("tests/data/scenes/scene01.jpg");
    let detect = |image: &str| ["--json".to_string(), "detect".into(), image.into()].to_vec();
    let a = wg(&detect(&s(&scene))).output().unwrap();
    let b = wg_stdin(&detect("-"), &std::fs::read(&scene).unwrap());
    assert_eq!(b.status.code(), Some(0), "{}", show(&b));
    assert_eq!(a.stdout, b.stdout);

    for input in [&b""[..], &bytes[..40]] {
        let o = wg_stdin(&["detect".into(), "-".into()], input);
        no_panic(&o, "detect - with a bad stream");
        assert_eq!(o.status.code(), Some(2), "{}", show(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("<stdin>") && err.trim().lines().count() == 1,
            "{err}"
        );
    }
}

/// Long work prints a progress line on stderr when stderr is not a terminal (here every
/// unit, through the tests' knob; every 5 s in the field): `enroll --from-dir`,
/// `eval edges` and `eval faces`, with and without `--json`, and stdout keeps only the result.
#[test]
fn progress_lines_when_stderr_is_not_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let s = |p: &Path| p.display().to_string();
    let g = dir.path().join("g");
    let mut enroll = wg(&[
        "--json".into(),
        "enroll".into(),
        "--gallery".into(),
        s(&g),
        "--state".into(),
        s(&dir.path().join("state.json")),
        "--cropped".into(),
        "--from-dir".into(),
        s(&repo().join("tests/data/checkpoint")),
    ]);
    let o = enroll.env("WAVEGATE_PROGRESS_EVERY", "0").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("enroll: ")).collect();
    assert!(!lines.is_empty(), "{}", show(&o));
    let last = lines.last().unwrap();
    assert!(last.contains("images (100%)"), "{last}");
    serde_json::from_slice::<serde_json::Value>(&o.stdout).expect("stdout is the JSON alone");

    let bsds = crate::shared::shared_data("bsds500");
    let mut eval = wg(&[
        "eval".into(),
        "edges".into(),
        "--bsds".into(),
        s(&bsds),
        "--split".into(),
        "test".into(),
        "--pb".into(),
        s(&bsds.join("bench_sample/pb_png")),
        "--thresholds".into(),
        "3".into(),
    ]);
    let o = eval.env("WAVEGATE_PROGRESS_EVERY", "0").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("eval edges pb: 5/5 images (100%)"),
        "{}",
        show(&o)
    );
    assert!(!String::from_utf8_lossy(&o.stdout).contains("eval edges pb:"));

    let mut faces = wg(&[
        "--json".into(),
        "eval".into(),
        "faces".into(),
        "--dir".into(),
        s(&repo().join("tests/data/checkpoint")),
        "--layout".into(),
        "att".into(),
        "--protocol".into(),
        "split:2".into(),
        "--features".into(),
        "raw".into(),
        "--raw-size".into(),
        "23x28".into(),
    ]);
    let o = faces.env("WAVEGATE_PROGRESS_EVERY", "0").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", show(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("eval faces: describe: ") && err.contains("(100%)"),
        "{}",
        show(&o)
    );
    serde_json::from_slice::<serde_json::Value>(&o.stdout).expect("stdout is the JSON alone");
}

/// Every command that draws a picture with `-o` writes the format the extension names,
/// refuses an unknown extension before any work (exit 2, nothing written), writes PNG on
/// stdout for `-` (no file named `-`, nothing else on stdout), and refuses `-o -` with
/// `--json`, which needs stdout too.
#[test]
fn picture_outputs_follow_the_extension_and_dash() {
    let dir = tempfile::tempdir().unwrap();
    let s = |p: &Path| p.display().to_string();
    let photo = s(&repo().join("tests/data/images/253055.jpg"));
    let crop = s(&repo().join("tests/data/probes/s7_8.pgm"));
    let commands: Vec<Vec<String>> = vec![
        vec!["edges".into(), photo.clone()],
        vec!["wavelet".into(), photo.clone()],
        vec!["lines".into(), crop.clone(), "--cropped".into()],
        vec![
            "obstacles".into(),
            photo,
            "--robot".into(),
            "240,300,20".into(),
        ],
        vec!["detect".into(), crop],
    ];
    for base in commands {
        let with = |json: bool, out: &str| {
            let mut v: Vec<String> = if json { vec!["--json".into()] } else { vec![] };
            v.extend(base.iter().cloned());
            v.extend(["-o".to_string(), out.to_string()]);
            let o = wg(&v).current_dir(dir.path()).output().unwrap();
            no_panic(&o, &v.join(" "));
            o
        };
        let what = &base[0];
        let jpg = dir.path().join(format!("{what}.jpg"));
        let o = with(false, &s(&jpg));
        assert!(
            matches!(o.status.code(), Some(0 | 1)),
            "{what}: {}",
            show(&o)
        );
        assert_eq!(
            &std::fs::read(&jpg).unwrap()[..2],
            &[0xFF, 0xD8],
            "{what}: JPEG"
        );
        let bad = dir.path().join(format!("{what}.xyz"));
        let o = with(false, &s(&bad));
        assert_eq!(o.status.code(), Some(2), "{what}: {}", show(&o));
        assert!(!bad.exists(), "{what}: nothing written");
        let o = with(false, "-");
        assert!(
            matches!(o.status.code(), Some(0 | 1)),
            "{what}: {}",
            show(&o)
        );
        assert_eq!(
            &o.stdout[..8],
            b"\x89PNG\r\n\x1a\n",
            "{what}: PNG on stdout"
        );
        image::load_from_memory(&o.stdout).expect("stdout is the PNG alone");
        assert!(!dir.path().join("-").exists(), "{what}: no file named -");
        let o = with(true, "-");
        assert_eq!(o.status.code(), Some(2), "{what}: {}", show(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(v["error"].as_str().unwrap().contains("-o -"), "{v}");
    }
}
