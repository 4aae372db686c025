//! Integration tests: checkpoint (enrol, verify, identify, gallery maintenance, integrity,
//! crash safety, concurrency, audit log, bad input), through the real binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

const KEY: &str = "test-key-for-checkpoint-0123456789abcdef";
use super::cli_output::{DEMO_KEY, copy_dir};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_wavegate")
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn data() -> PathBuf {
    repo().join("tests/data/checkpoint")
}

fn probes() -> PathBuf {
    repo().join("tests/data/probes")
}

/// A fresh rollback state file for one command (tests of rollback pass `--state`).
fn fresh_state() -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("it-state");
    std::fs::create_dir_all(&dir).expect("target/tmp is writable");
    dir.join(format!(
        "{}-{}.json",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ))
}

/// The binary with the test key, no inherited key and a state file of its own.
fn wg(key: Option<&str>) -> Command {
    let mut c = Command::new(bin());
    c.env_remove("WAVEGATE_KEY");
    c.env("WAVEGATE_STATE", fresh_state());
    if let Some(k) = key {
        c.env("WAVEGATE_KEY", k);
    }
    c.stdin(Stdio::null());
    c
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("the wavegate binary runs")
}

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}", text(o)))
}

/// A fresh small gallery: s35, s37, s38, s39 with images 1-3 each, cropped mode.
fn small_gallery(dir: &Path) -> PathBuf {
    let g = dir.join("g");
    let o = run(wg(Some(KEY))
        .args(["enroll", "--cropped", "--gallery"])
        .arg(&g)
        .arg("--from-dir")
        .arg(data()));
    assert_eq!(code(&o), 0, "{}", text(&o));
    g
}

fn check(g: &Path, key: &str) -> Output {
    run(wg(Some(key)).args(["gallery", "check", "--gallery"]).arg(g))
}

fn staff_ids(g: &Path) -> Vec<String> {
    let o = run(wg(Some(KEY))
        .args(["--json", "gallery", "list", "--gallery"])
        .arg(g));
    assert_eq!(code(&o), 0, "{}", text(&o));
    json(&o)["staff"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["staff_id"].as_str().unwrap().to_string())
        .collect()
}

fn verify(g: &Path, key: &str, claim: &str, image: &Path, audit: &Path) -> Output {
    run(wg(Some(key))
        .args(["--json", "verify", "--gallery"])
        .arg(g)
        .args(["--claim", claim, "--audit"])
        .arg(audit)
        .arg(image))
}

/// Every file under `dir`, relative path → bytes.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn enrol_verify_identify_and_audit() {
    let tmp = tempfile::tempdir().unwrap();
    let g = small_gallery(tmp.path());
    assert_eq!(staff_ids(&g), ["s35", "s37", "s38", "s39"]);
    let o = check(&g, KEY);
    assert_eq!(code(&o), 0, "{}", text(&o));

    // An enrolled image of the claimed person is accepted, with the whole crop as the face.
    let audit = tmp.path().join("audit.log");
    let img = data().join("s37/2.pgm");
    let o = verify(&g, KEY, "s37", &img, &audit);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["decision"], "accepted");
    assert_eq!(v["claim"], "s37");
    assert!(v["score"].as_f64().unwrap() >= v["threshold"].as_f64().unwrap());
    assert_eq!(v["face"]["width"], 92);
    assert_eq!(v["face"]["height"], 112);

    // Claiming someone not enrolled is a rejection with a reason, not an error.
    let o = verify(&g, KEY, "nobody", &img, &audit);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["decision"], "rejected");
    assert!(
        v["reason"].as_str().unwrap().contains("not enrolled"),
        "{v}"
    );
    assert!(v["score"].is_null());

    // Identify finds the enrolled person first.
    let o = run(wg(Some(KEY))
        .args(["--json", "identify", "--gallery"])
        .arg(&g)
        .arg("--audit")
        .arg(&audit)
        .arg(data().join("s38/1.pgm")));
    assert_eq!(code(&o), 0, "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["decision"], "identified");
    assert_eq!(v["candidates"][0]["staff_id"], "s38");
    assert_eq!(v["candidates"][0]["name"], "s38");

    // One audit line per decision, with the image hash and the gallery version.
    let log = std::fs::read_to_string(&audit).unwrap();
    let lines: Vec<serde_json::Value> = log
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3, "{log}");
    let want = hex::encode(Sha256::digest(std::fs::read(&img).unwrap()));
    assert_eq!(lines[0]["image_sha256"], want.as_str());
    assert_eq!(lines[0]["command"], "verify");
    assert_eq!(lines[0]["decision"], "accepted");
    assert_eq!(lines[1]["decision"], "rejected");
    assert_eq!(lines[2]["command"], "identify");
    assert_eq!(lines[2]["gallery_version"], 1);
    assert!(lines[0]["time"].as_str().unwrap().ends_with('Z'));

    // Show reports the thresholds; too few impostor scores here, so the default is used and said.
    let o = run(wg(Some(KEY))
        .args(["--json", "gallery", "show", "s35", "--gallery"])
        .arg(&g));
    assert_eq!(code(&o), 0, "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["staff"]["images"].as_array().unwrap().len(), 3);
    assert_eq!(v["thresholds"]["source"], "conservative-default");
    assert!(
        v["thresholds"]["reason"]
            .as_str()
            .unwrap()
            .contains("needed")
    );

    // Re-enrolling the same image is skipped, nothing changes, exit 1.
    let o = run(wg(Some(KEY))
        .args(["--json", "enroll", "--gallery"])
        .arg(&g)
        .args(["--id", "s35"])
        .arg(data().join("s35/1.pgm")));
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert_eq!(json(&o)["changed"], false);

    // Remove and refit make new versions; the gallery stays valid.
    let o = run(wg(Some(KEY))
        .args(["gallery", "remove", "s39", "--gallery"])
        .arg(&g));
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(staff_ids(&g), ["s35", "s37", "s38"]);
    let o = run(wg(Some(KEY))
        .args(["gallery", "refit", "--gallery"])
        .arg(&g));
    assert_eq!(code(&o), 0, "{}", text(&o));
    let o = run(wg(Some(KEY))
        .args(["--json", "gallery", "check", "--gallery"])
        .arg(&g));
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(json(&o)["gallery_version"], 3);
}

#[test]
fn bad_input_is_exit_2_one_line_and_changes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let g = small_gallery(tmp.path());
    let before = snapshot(&g);
    let audit = tmp.path().join("audit.log");
    let good = data().join("s35/1.pgm");

    let bad_dir = tmp.path().join("bad");
    std::fs::create_dir(&bad_dir).unwrap();
    let full = std::fs::read(&good).unwrap();
    let truncated = bad_dir.join("truncated.pgm");
    std::fs::write(&truncated, &full[..full.len() / 2]).unwrap();
    let text_file = bad_dir.join("notes.pgm");
    std::fs::write(&text_file, b"this is not an image at all").unwrap();
    let huge = bad_dir.join("huge.pgm");
    std::fs::write(&huge, b"P5\n100000 100000\n255\n\0\0\0\0").unwrap();
    let empty = bad_dir.join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    let missing = bad_dir.join("missing.pgm");

    let gs = g.to_str().unwrap();
    let au = audit.to_str().unwrap();
    let p = |p: &Path| p.to_str().unwrap().to_string();
    let (tr, tf, hu, em, mi, go) = (
        p(&truncated),
        p(&text_file),
        p(&huge),
        p(&empty),
        p(&missing),
        p(&good),
    );
    let s38 = p(&data().join("s38/1.pgm"));
    let verify_args = |claim: &str, img: &str| -> Vec<String> {
        [
            "verify",
            "--gallery",
            gs,
            "--audit",
            au,
            "--claim",
            claim,
            img,
        ]
        .map(String::from)
        .to_vec()
    };
    let cases: Vec<(&str, Vec<String>, &str)> = vec![
        ("truncated", verify_args("s35", &tr), "truncated.pgm"),
        (
            "wrong format",
            verify_args("s35", &tf),
            "unsupported image format",
        ),
        ("huge", verify_args("s35", &hu), "over the limit"),
        ("missing image", verify_args("s35", &mi), "missing.pgm"),
        ("bad claim", verify_args("../etc", &go), "invalid staff id"),
        (
            "empty",
            ["identify", "--gallery", gs, "--audit", au, em.as_str()]
                .map(String::from)
                .to_vec(),
            "empty",
        ),
        (
            "bad enrol id",
            ["enroll", "--gallery", gs, "--id", "a/b", go.as_str()]
                .map(String::from)
                .to_vec(),
            "invalid staff id",
        ),
        (
            "bad enrol image",
            [
                "enroll",
                "--gallery",
                gs,
                "--id",
                "newbie",
                s38.as_str(),
                tr.as_str(),
            ]
            .map(String::from)
            .to_vec(),
            "truncated.pgm",
        ),
        (
            "bad fmr",
            [
                "enroll",
                "--gallery",
                gs,
                "--id",
                "newbie",
                "--fmr",
                "2",
                s38.as_str(),
            ]
            .map(String::from)
            .to_vec(),
            "fmr",
        ),
        (
            "remove unknown",
            ["gallery", "remove", "ghost", "--gallery", gs]
                .map(String::from)
                .to_vec(),
            "not enrolled",
        ),
        (
            "show unknown",
            ["gallery", "show", "ghost", "--gallery", gs]
                .map(String::from)
                .to_vec(),
            "not enrolled",
        ),
    ];
    for (what, args, needle) in cases {
        let o = run(wg(Some(KEY)).args(&args));
        assert_eq!(code(&o), 2, "{what}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{what}: not one line: {err}"
        );
        assert!(err.starts_with("wavegate: error: "), "{what}: {err}");
        assert!(err.contains(needle), "{what}: expected {needle:?} in {err}");
    }
    // Errors with --json are a JSON object on stdout.
    let o = run(wg(Some(KEY))
        .args(["--json", "verify", "--gallery"])
        .arg(&g)
        .args(["--claim", "s35"])
        .arg(&truncated));
    assert_eq!(code(&o), 2);
    assert!(
        json(&o)["error"]
            .as_str()
            .unwrap()
            .contains("truncated.pgm")
    );

    // Missing gallery, missing key, wrong key.
    let o = verify(&tmp.path().join("nope"), KEY, "s35", &good, &audit);
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        json(&o)["error"]
            .as_str()
            .unwrap()
            .contains("does not exist")
    );
    let o = run(wg(None)
        .args(["verify", "--gallery"])
        .arg(&g)
        .args(["--claim", "s35"])
        .arg(&good));
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("WAVEGATE_KEY"),
        "{}",
        text(&o)
    );
    let o = verify(
        &g,
        "some-other-key-entirely-0123456789abcdef",
        "s35",
        &good,
        &audit,
    );
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        json(&o)["error"]
            .as_str()
            .unwrap()
            .contains("integrity tag does not match")
    );

    assert_eq!(snapshot(&g), before, "the gallery changed");
    assert!(!audit.exists(), "errors are not decisions: nothing audited");
}

#[test]
fn a_flipped_byte_anywhere_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let g = small_gallery(tmp.path());
    let audit = tmp.path().join("audit.log");
    let good = data().join("s35/1.pgm");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let files: Vec<PathBuf> = snapshot(&g)
        .into_iter()
        .map(|(p, _)| p)
        .filter(|p| p.starts_with("versions") || p == Path::new("CURRENT"))
        .collect();
    assert!(files.len() >= 9, "{files:?}");
    let mut refused = 0;
    for rel in &files {
        let path = g.join(rel);
        let orig = std::fs::read(&path).unwrap();
        for _ in 0..2 {
            let mut bytes = orig.clone();
            let i = rng.random_range(0..bytes.len());
            bytes[i] ^= 1 << rng.random_range(0..8);
            std::fs::write(&path, &bytes).unwrap();
            let v = verify(&g, KEY, "s35", &good, &audit);
            let c = check(&g, KEY);
            assert_eq!(code(&v), 2, "{}: byte {i}: {}", rel.display(), text(&v));
            assert_eq!(code(&c), 2, "{}: byte {i}: {}", rel.display(), text(&c));
            refused += 1;
        }
        std::fs::write(&path, &orig).unwrap();
    }
    let c = check(&g, KEY);
    assert_eq!(code(&c), 0, "restored: {}", text(&c));
    println!(
        "{refused} flipped bytes in {} files, all refused",
        files.len()
    );
}

/// Alternately enrols and removes one person, killing the command with SIGKILL at a random
/// moment; after every kill the gallery checks and holds the old or the new staff list.
fn kill_enrolments(rounds: usize, seed: u64) {
    let tmp = tempfile::tempdir().unwrap();
    let g = small_gallery(tmp.path());
    let extra: Vec<PathBuf> = ["s21_1", "s24_5", "s28_7"]
        .iter()
        .map(|p| probes().join(format!("{p}.pgm")))
        .collect();
    let enrol_cmd = || {
        let mut c = wg(Some(KEY));
        c.args(["enroll", "--gallery"])
            .arg(&g)
            .args(["--id", "extra"])
            .args(&extra);
        c.stdout(Stdio::null()).stderr(Stdio::null());
        c
    };
    let remove_cmd = || {
        let mut c = wg(Some(KEY));
        c.args(["gallery", "remove", "extra", "--gallery"]).arg(&g);
        c.stdout(Stdio::null()).stderr(Stdio::null());
        c
    };
    // Time one uncontended change to spread the kills over its whole length.
    let t0 = Instant::now();
    assert!(enrol_cmd().status().unwrap().success());
    let span = t0.elapsed().as_micros() as u64;
    assert!(remove_cmd().status().unwrap().success());

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let base: Vec<String> = staff_ids(&g);
    let mut with_extra = base.clone();
    with_extra.push("extra".into());
    with_extra.sort();
    let (mut old, mut new, mut killed) = (0, 0, 0);
    for round in 0..rounds {
        let before = staff_ids(&g);
        let adding = before == base;
        let mut child = if adding { enrol_cmd() } else { remove_cmd() }
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_micros(rng.random_range(0..span * 6 / 5)));
        if child.try_wait().unwrap().is_none() {
            killed += 1;
        }
        let _ = child.kill();
        let _ = child.wait();
        let c = check(&g, KEY);
        assert_eq!(
            code(&c),
            0,
            "round {round}: gallery broken after kill: {}",
            text(&c)
        );
        let after = staff_ids(&g);
        assert!(
            after == base || after == with_extra,
            "round {round}: {after:?}"
        );
        if after == before {
            old += 1;
        } else {
            new += 1;
        }
    }
    println!(
        "{rounds} rounds: {killed} killed while running; {old} left the old gallery, {new} the new one; all checked"
    );
    assert!(killed > 0, "no kill landed inside a change");
}

/// Stops an enrolment and a removal at every crash point in turn (the library's
/// `WAVEGATE_CRASH_AT` test hook ends the process there as `kill -9` would); after every
/// stop the gallery checks and holds the old or the new staff list. Deterministic: the same
/// steps are hit on a slow and a fast machine.
#[test]
fn killed_changes_leave_the_old_or_the_new_gallery() {
    const CRASH_EXIT: i32 = 86;
    let tmp = tempfile::tempdir().unwrap();
    let g = small_gallery(tmp.path());
    let extra: Vec<PathBuf> = ["s21_1", "s24_5", "s28_7"]
        .iter()
        .map(|p| probes().join(format!("{p}.pgm")))
        .collect();
    let base: Vec<String> = staff_ids(&g);
    let mut with_extra = base.clone();
    with_extra.push("extra".into());
    with_extra.sort();
    let mut stops = [0usize; 2];
    for (adding, stopped) in [true, false].into_iter().zip(stops.iter_mut()) {
        let (before, after) = if adding {
            (&base, &with_extra)
        } else {
            (&with_extra, &base)
        };
        let change = |adding: bool| {
            let mut c = wg(Some(KEY));
            if adding {
                c.args(["enroll", "--gallery"])
                    .arg(&g)
                    .args(["--id", "extra"])
                    .args(&extra);
            } else {
                c.args(["gallery", "remove", "extra", "--gallery"]).arg(&g);
            }
            c
        };
        for k in 1.. {
            assert!(k < 1000, "the change never completed");
            let o = run(change(adding).env("WAVEGATE_CRASH_AT", k.to_string()));
            let chk = check(&g, KEY);
            assert_eq!(code(&chk), 0, "stop {k}: gallery broken: {}", text(&chk));
            let now = staff_ids(&g);
            match code(&o) {
                CRASH_EXIT => {
                    assert!(&now == before || &now == after, "stop {k}: {now:?}");
                    if &now == after {
                        // Stopped after the switch (while cleaning up): undo, to stop the
                        // same change at the next point.
                        let undo = run(&mut change(!adding));
                        assert_eq!(code(&undo), 0, "undo after stop {k}: {}", text(&undo));
                    }
                }
                0 => {
                    assert_eq!(&now, after, "completed change");
                    break;
                }
                _ => panic!("stop {k}: {}", text(&o)),
            }
            *stopped += 1;
        }
    }
    println!(
        "stopped the enrolment at {} points, the removal at {}",
        stops[0], stops[1]
    );
    assert!(
        stops.iter().all(|&n| n >= 10),
        "too few crash points: {stops:?}"
    );
}

#[test]
#[ignore = "long: 200 SIGKILLs at random moments (timing-dependent; the deterministic test is above)"]
fn killed_changes_leave_the_old_or_the_new_gallery_200() {
    kill_enrolments(200, 2);
}

#[test]
fn concurrent_enrolments_all_arrive() {
    let tmp = tempfile::tempdir().unwrap();
    let g = small_gallery(tmp.path());
    let people = [
        ("p21", "s21_1"),
        ("p24", "s24_5"),
        ("p28", "s28_7"),
        ("p33", "s33_2"),
    ];
    let children: Vec<_> = people
        .iter()
        .map(|(id, img)| {
            wg(Some(KEY))
                .args(["enroll", "--gallery"])
                .arg(&g)
                .args(["--id", id])
                .arg(probes().join(format!("{img}.pgm")))
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert_eq!(code(&o), 0, "{}", text(&o));
    }
    let ids = staff_ids(&g);
    for (id, _) in people {
        assert!(ids.iter().any(|i| i == id), "{id} lost: {ids:?}");
    }
    assert_eq!(ids.len(), 8);
    let o = run(wg(Some(KEY))
        .args(["--json", "gallery", "check", "--gallery"])
        .arg(&g));
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(json(&o)["gallery_version"], 5, "one version per enrolment");
    assert_eq!(json(&o)["schema_version"], 1, "typed: {}", text(&o));
}

/// The bundled demo gallery (committed in `gallery/`); its absence is a failure.
fn demo_gallery() -> PathBuf {
    let g = repo().join("gallery");
    assert!(
        g.join("CURRENT").exists(),
        "the demo gallery is expected at {} (committed in the repository)",
        g.display()
    );
    g
}

#[test]
fn demo_gallery_verifies_and_decides() {
    let g = demo_gallery();
    let tmp = tempfile::tempdir().unwrap();
    let audit = tmp.path().join("audit.log");
    let o = check(&g, DEMO_KEY);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let o = verify(&g, DEMO_KEY, "s7", &probes().join("s7_8.pgm"), &audit);
    assert_eq!(code(&o), 0, "genuine probe: {}", text(&o));
    let o = verify(&g, DEMO_KEY, "s7", &probes().join("s21_1.pgm"), &audit);
    assert_eq!(code(&o), 1, "impostor probe: {}", text(&o));
    assert_eq!(json(&o)["decision"], "rejected");
    // Without a key, the error names the variable and the demo hint.
    let o = run(wg(None)
        .args(["verify", "--gallery"])
        .arg(&g)
        .args(["--claim", "s7", "--audit"])
        .arg(&audit)
        .arg(probes().join("s7_8.pgm")));
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("WAVEGATE_KEY=wavegate-demo-key-not-a-secret-0123456789"),
        "{}",
        text(&o)
    );
}

/// The AT&T faces; their absence is a failure (only `#[ignore]`d tests use them).
fn att_dir() -> PathBuf {
    let d = repo().join("../shared/data/att_faces");
    assert!(
        d.join("s1/1.pgm").exists(),
        "the AT&T faces are expected at {} (s1/1.pgm ... s40/10.pgm)",
        d.display()
    );
    d
}

/// For the note: FMR and FNMR of the demo gallery at its stored threshold, on every AT&T image
/// it was not enrolled with (s1-s20 images 6-10 as genuine and as impostor claims of the
/// other 19 staff; all of s21-s40 as impostor claims of every staff), and the demo probes.
#[test]
#[ignore = "measurement for the note (needs the AT&T data and the demo gallery)"]
fn demo_gallery_accuracy() {
    use wavegate::face::{FacePipeline, PipelineOptions, features};
    use wavegate::gallery::{AuditLog, Checkpoint, CheckpointOptions, Gallery, Key, Probe};
    let (g, att) = (demo_gallery(), att_dir());
    let key = Key::from_bytes(DEMO_KEY.as_bytes()).unwrap();
    let gallery = Gallery::open(&g, &key).unwrap();
    let t = gallery.threshold();
    let model = gallery.model().unwrap().clone();
    let index = gallery.index().clone();
    let mut pipe = FacePipeline::new(PipelineOptions::default()).unwrap();
    let mut scores = |s: usize, i: usize| -> Vec<(String, f32)> {
        let grey =
            wavegate::imageio::read_grey(att.join(format!("s{s}/{i}.pgm")), &Default::default())
                .unwrap();
        let face = pipe
            .normalise(&grey, gallery.acquisition().into())
            .unwrap()
            .unwrap();
        let p = model.project(&features(&face)).unwrap();
        index
            .staff()
            .iter()
            .map(|id| id.to_string())
            .zip(index.scores_per_staff(&p).unwrap())
            .collect()
    };
    let (mut genuine, mut known_imp, mut unknown_imp) = (Vec::new(), Vec::new(), Vec::new());
    let (mut rank1_ok, mut open_ok, mut unknown_rejected) = (0, 0, 0);
    for s in 1..=20 {
        for i in 6..=10 {
            let sc = scores(s, i);
            let best = sc
                .iter()
                .cloned()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            if best.0 == format!("s{s}") {
                rank1_ok += 1;
                if best.1 >= t {
                    open_ok += 1;
                }
            }
            for (id, v) in sc {
                if id == format!("s{s}") {
                    genuine.push(v)
                } else {
                    known_imp.push(v)
                }
            }
        }
    }
    for s in 21..=40 {
        for i in 1..=10 {
            let sc = scores(s, i);
            if sc.iter().all(|x| x.1 < t) {
                unknown_rejected += 1;
            }
            unknown_imp.extend(sc.into_iter().map(|x| x.1));
        }
    }
    let rate = |v: &[f32], accept: bool| {
        v.iter().filter(|&&x| (x >= t) == accept).count() as f64 / v.len() as f64
    };
    println!(
        "threshold {t:.4} ({:?}, target FMR {})",
        gallery.thresholds().source,
        gallery.thresholds().target_fmr
    );
    println!(
        "FNMR {:.4} ({} genuine claims)",
        rate(&genuine, false),
        genuine.len()
    );
    println!(
        "FMR staff-vs-staff {:.5} ({} claims); non-staff {:.5} ({} claims)",
        rate(&known_imp, true),
        known_imp.len(),
        rate(&unknown_imp, true),
        unknown_imp.len()
    );
    println!(
        "identify: rank-1 {rank1_ok}/100 staff probes, identified correctly above threshold {open_ok}/100; non-staff unknown {unknown_rejected}/200"
    );
    let tmp = tempfile::tempdir().unwrap();
    let options = CheckpointOptions {
        audit_log: AuditLog::File(tmp.path().join("audit.log")),
        ..CheckpointOptions::default()
    };
    let mut cp = Checkpoint::new(gallery, options).unwrap();
    let mut names: Vec<_> = std::fs::read_dir(probes())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "pgm"))
        .collect();
    names.sort();
    for p in names {
        let stem = p.file_stem().unwrap().to_str().unwrap().to_string();
        let subject = stem.split('_').next().unwrap().to_string();
        let grey = wavegate::imageio::read_grey(&p, &Default::default()).unwrap();
        let claim = if subject[1..].parse::<u32>().unwrap() <= 20 {
            subject.clone()
        } else {
            "s7".into()
        };
        let v = cp
            .verify(&Probe::frame(&grey, &stem), &claim.parse().unwrap())
            .unwrap();
        println!(
            "probe {stem:7} claim {claim:4}: {:?} score {:.4}",
            v.decision,
            v.score.unwrap_or(f32::NAN)
        );
    }
}

/// A frame-mode gallery detects the face: the box is inside the frame, a blank frame is a
/// failure to enrol (reported, counted, skipped) and a rejection at verify, never an error.
#[test]
fn frame_mode_detects_faces_and_reports_no_face() {
    let yale = repo().join("tests/data/faces/yale");
    assert!(
        yale.join("subject02.normal.png").exists(),
        "the bundled Yale frames are expected in {} (committed)",
        yale.display()
    );
    let tmp = tempfile::tempdir().unwrap();
    let g = tmp.path().join("g");
    let blank = tmp.path().join("blank.pgm");
    let mut pgm = b"P5\n320 243\n255\n".to_vec();
    pgm.extend(std::iter::repeat_n(128u8, 320 * 243));
    std::fs::write(&blank, &pgm).unwrap();
    let o = run(wg(Some(KEY))
        .args(["--json", "enroll", "--gallery"])
        .arg(&g)
        .args(["--id", "y02", "--name", "Subject Two", "--role", "guard"])
        .arg(yale.join("subject02.normal.png"))
        .arg(&blank));
    assert_eq!(code(&o), 2, "one image cannot fit a model: {}", text(&o));
    assert!(
        json(&o)["error"]
            .as_str()
            .unwrap()
            .contains("needs at least 2")
    );
    assert!(!g.join("CURRENT").exists(), "nothing stored");
    let o = run(wg(Some(KEY))
        .args(["--json", "enroll", "--gallery"])
        .arg(&g)
        .args(["--id", "y05"])
        .arg(&blank));
    assert_eq!(code(&o), 1, "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["failures_to_enrol"], 1);
    assert_eq!(v["changed"], false);
    assert!(
        v["skipped"][0]["reason"]
            .as_str()
            .unwrap()
            .contains("no usable face")
    );
    let o = run(wg(Some(KEY))
        .args(["--json", "enroll", "--gallery"])
        .arg(&g)
        .args(["--id", "y02"])
        .arg(yale.join("subject02.normal.png"))
        .arg(yale.join("subject05.leftlight.png")));
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(
        json(&o)["model"]["projection"],
        "pca",
        "one person: LDA falls back to PCA"
    );
    let audit = tmp.path().join("audit.log");
    let o = verify(&g, KEY, "y02", &yale.join("subject02.normal.png"), &audit);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let v = json(&o);
    let (x, w) = (
        v["face"]["x"].as_u64().unwrap(),
        v["face"]["width"].as_u64().unwrap(),
    );
    assert!(w > 40 && w < 320 && x + w <= 320, "face box {v}");
    let o = verify(&g, KEY, "y02", &blank, &audit);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let v = json(&o);
    assert_eq!(v["decision"], "rejected");
    assert!(
        v["reason"].as_str().unwrap().contains("no usable face"),
        "{v}"
    );
    assert!(v["face"].is_null());
    // The mode is fixed at creation.
    let o = run(wg(Some(KEY))
        .args(["enroll", "--cropped", "--gallery"])
        .arg(&g)
        .args(["--id", "y09"])
        .arg(data().join("s35/1.pgm")));
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("frame mode"));
}

/// The checkpoint called from Rust (no binary involved in the decision) writes its audit
/// line; `ChangesOnly` writes one line per change of decision, `EveryDecision` one per call.
#[test]
fn library_checkpoint_audits_every_decision_or_changes_only() {
    use std::num::NonZeroUsize;
    use wavegate::gallery::{
        AuditLog, AuditPolicy, AuditRecord, Checkpoint, CheckpointOptions, Gallery, Key,
        VerifyDecision, read_image,
    };
    let tmp = tempfile::tempdir().unwrap();
    let g = small_gallery(tmp.path());
    let key = Key::from_bytes(KEY.as_bytes()).unwrap();
    let genuine = read_image(&data().join("s35/1.pgm"), &Default::default()).unwrap();
    let impostor = read_image(&probes().join("s21_1.pgm"), &Default::default()).unwrap();
    let s35 = "s35".parse().unwrap();
    let lines = |p: &Path| -> Vec<AuditRecord> {
        std::fs::read_to_string(p)
            .unwrap_or_default()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    for (policy, want) in [
        (AuditPolicy::EveryDecision, 5),
        (AuditPolicy::ChangesOnly, 3),
    ] {
        let log = tmp.path().join(format!("{policy:?}.log"));
        let options = CheckpointOptions {
            audit_log: AuditLog::File(log.clone()),
            audit_policy: policy,
            ..CheckpointOptions::default()
        };
        let mut cp = Checkpoint::new(Gallery::open(&g, &key).unwrap(), options).unwrap();
        let a = cp.verify(&genuine.probe(), &s35).unwrap();
        assert_eq!(a.decision, VerifyDecision::Accepted, "{a:?}");
        assert_eq!(
            lines(&log).len(),
            1,
            "{policy:?}: the first decision is written"
        );
        cp.verify(&genuine.probe(), &s35).unwrap();
        let r = cp.verify(&impostor.probe(), &s35).unwrap();
        assert_eq!(r.decision, VerifyDecision::Rejected, "{r:?}");
        cp.verify(&impostor.probe(), &s35).unwrap();
        cp.identify(&genuine.probe(), NonZeroUsize::MIN).unwrap();
        let got = lines(&log);
        assert_eq!(got.len(), want, "{policy:?}: {got:?}");
        let first = &got[0];
        assert_eq!(
            (first.command.as_str(), first.decision.as_str()),
            ("verify", "accepted")
        );
        assert_eq!(first.claim.as_deref(), Some("s35"));
        assert_eq!(first.image_sha256, genuine.sha256);
        assert_eq!(first.image, genuine.source);
        assert_eq!(first.score, a.score);
        let last = got.last().unwrap();
        assert_eq!(
            (last.command.as_str(), last.identified.as_deref()),
            ("identify", Some("s35"))
        );
    }
    // The default log is audit.log in the gallery.
    let mut cp = Checkpoint::new(Gallery::open(&g, &key).unwrap(), Default::default()).unwrap();
    cp.verify(&genuine.probe(), &s35).unwrap();
    assert_eq!(lines(&g.join("audit.log")).len(), 1);
}

/// The JSON field names of `verify`, `identify` and `detect` are those `docs/formats.md`
/// documents, in order.
#[test]
fn json_field_names_match_the_formats_guide() {
    let readme = std::fs::read_to_string(repo().join("docs/formats.md")).unwrap();
    // The documented names: the quoted words of the command's bullet, before the first
    // nested object closes the list for that level.
    let documented = |command: &str| -> Vec<String> {
        let start = readme
            .find(&format!("- `{command} --json`"))
            .unwrap_or_else(|| panic!("docs/formats.md documents `{command} --json`"));
        let rest = &readme[start..];
        let end = rest[2..].find("\n- ").map_or(rest.len(), |e| e + 2);
        let bullet = &rest[..end];
        let body = &bullet[bullet.find('{').unwrap()..];
        // Top-level names only: skip quoted words inside nested {...} or [...].
        let (mut depth, mut names, mut cur, mut quoted) = (0i32, Vec::new(), String::new(), false);
        for ch in body.chars() {
            match ch {
                '"' if quoted => {
                    quoted = false;
                    if depth == 1 {
                        names.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                }
                '"' => quoted = true,
                c if quoted => cur.push(c),
                '{' | '[' => depth += 1,
                '}' | ']' => {
                    depth -= 1;
                    if depth == 0 {
                        break;
                    }
                }
                _ => {}
            }
        }
        // "accepted"|"rejected" are values, not names.
        let values = ["accepted", "rejected", "identified", "unknown"];
        names.retain(|n| !values.contains(&n.as_str()));
        names
    };
    let tmp = tempfile::tempdir().unwrap();
    let g = small_gallery(tmp.path());
    let audit = tmp.path().join("audit.log");
    let keys =
        |o: &Output| -> Vec<String> { json(o).as_object().unwrap().keys().cloned().collect() };
    let mut want = documented("verify");
    want.sort();
    let o = verify(&g, KEY, "s35", &data().join("s35/1.pgm"), &audit);
    let mut got = keys(&o);
    got.sort();
    assert_eq!(got, want, "verify --json vs docs/formats.md");
    let o = run(wg(Some(KEY))
        .args(["--json", "identify", "--gallery"])
        .arg(&g)
        .args(["--audit"])
        .arg(&audit)
        .arg(data().join("s35/1.pgm")));
    let mut got = keys(&o);
    got.sort();
    let mut want = documented("identify");
    want.sort();
    assert_eq!(got, want, "identify --json vs docs/formats.md");
    assert_eq!(json(&o)["schema_version"], wavegate::SCHEMA_VERSION);
}

/// Rollback: an older, correctly signed version put back behind the checkpoint's back is
/// refused (exit 2) by every command that reads the gallery, until an administrator
/// accepts it with `gallery restore`, which is audited.
#[test]
fn rolled_back_gallery_is_refused_until_restored() {
    let dir = tempfile::tempdir().unwrap();
    let g = small_gallery(dir.path());
    let state = dir.path().join("state/versions.json");
    let st = |c: &mut Command| {
        c.arg("--state").arg(&state);
    };
    let probe = data().join("s35/1.pgm");
    let audit = dir.path().join("audit.log");
    let verify_st = || {
        let mut c = wg(Some(KEY));
        c.args(["verify", "--claim", "s35", "--gallery"])
            .arg(&g)
            .arg("--audit")
            .arg(&audit)
            .arg(&probe);
        st(&mut c);
        run(&mut c)
    };
    // The checkpoint accepts version 1 and remembers it.
    assert_eq!(code(&verify_st()), 0);
    // Keep a copy of version 1, then remove s39 (version 2) through the checkpoint's state.
    let v1 = dir.path().join("v1-copy");
    copy_dir(&g.join("versions/v1"), &v1);
    let mut c = wg(Some(KEY));
    c.args(["gallery", "remove", "s39", "--gallery"]).arg(&g);
    st(&mut c);
    let o = run(&mut c);
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert_eq!(code(&verify_st()), 0);
    // Behind its back: versions/v1 restored and CURRENT pointed at it (s39 enrolled again).
    copy_dir(&v1, &g.join("versions/v1"));
    std::fs::write(g.join("CURRENT"), "v1\n").unwrap();
    assert_eq!(code(&check(&g, KEY)), 0, "version 1 is correctly signed");
    let o = verify_st();
    assert_eq!(code(&o), 2, "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("version 1 is older than version 2") && err.contains("gallery restore"),
        "{}",
        text(&o)
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{}", text(&o));
    for args in [
        &["identify"][..],
        &["gallery", "list"],
        &["gallery", "check"],
        &["gallery", "refit"],
        &["enroll", "--id", "s40"],
    ] {
        let mut c = wg(Some(KEY));
        c.args(args).arg("--gallery").arg(&g);
        if args[0] == "identify" || args[0] == "enroll" {
            c.arg(&probe);
        }
        st(&mut c);
        let o = run(&mut c);
        assert_eq!(code(&o), 2, "{args:?}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("older than"),
            "{args:?}: {}",
            text(&o)
        );
    }
    // JSON too.
    let mut c = wg(Some(KEY));
    c.args(["verify", "--json", "--claim", "s35", "--gallery"])
        .arg(&g)
        .arg(&probe);
    st(&mut c);
    let o = run(&mut c);
    assert_eq!(code(&o), 2);
    assert!(json(&o)["error"].as_str().unwrap().contains("older than"));
    // The deliberate restore: audited, then accepted.
    let mut c = wg(Some(KEY));
    c.args(["gallery", "restore", "--gallery"])
        .arg(&g)
        .arg("--audit")
        .arg(&audit);
    st(&mut c);
    let o = run(&mut c);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let log = std::fs::read_to_string(&audit).unwrap();
    let last: serde_json::Value = serde_json::from_str(log.lines().last().unwrap()).unwrap();
    assert_eq!(last["command"], "restore");
    assert_eq!(last["gallery_version"], 1);
    assert!(last["reason"].as_str().unwrap().contains("after version 2"));
    assert_eq!(code(&verify_st()), 0);
}

/// Keys: short keys (the old 8-byte minimum, the old demo key) are refused, `key new`
/// writes a 0600 file of 32 random bytes that works, and key files others can read are
/// refused.
#[test]
fn weak_and_exposed_keys_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for weak in [
        "12345678",
        "demo-key-not-secret",
        "0123456789abcdef0123456789abcde",
    ] {
        let o = run(wg(Some(weak))
            .args(["gallery", "list", "--gallery"])
            .arg(repo().join("gallery")));
        assert_eq!(code(&o), 2, "{weak}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("expected at least 32") && err.contains("key new"),
            "{}",
            text(&o)
        );
    }
    let kf = dir.path().join("gallery.key");
    let o = run(wg(None).args(["key", "new", "-o"]).arg(&kf));
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("wrote "));
    let o = run(wg(None).args(["key", "new", "-o"]).arg(&kf));
    assert_eq!(code(&o), 2, "never overwrites: {}", text(&o));
    let g = dir.path().join("g");
    let enrol = |kf: &Path| {
        run(wg(None)
            .args(["enroll", "--cropped", "--id", "s35", "--gallery"])
            .arg(&g)
            .arg("--key-file")
            .arg(kf)
            .arg(data().join("s35/1.pgm"))
            .arg(data().join("s35/2.pgm")))
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&kf).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(std::fs::read_to_string(&kf).unwrap().trim().len(), 64);
        let o = enrol(&kf);
        assert_eq!(code(&o), 0, "{}", text(&o));
        std::fs::set_permissions(&kf, std::fs::Permissions::from_mode(0o644)).unwrap();
        let o = enrol(&kf);
        assert_eq!(code(&o), 2, "{}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("readable by other users"),
            "{}",
            text(&o)
        );
    }
}

/// Writes a `w`×`h` grey PGM (a smooth gradient) at `path`.
fn write_pgm(path: &Path, w: usize, h: usize) {
    let mut bytes = format!("P5\n{w} {h}\n255\n").into_bytes();
    bytes.extend((0..w * h).map(|i| ((i % w) * 255 / w) as u8));
    std::fs::write(path, bytes).unwrap();
}

/// Mode guards: a cropped-mode gallery refuses whole frames (exit 2, naming the mode) for
/// verify, identify and enroll, and changes nothing; enrolling crops into a whole-frame
/// gallery says which face sizes were searched and suggests --cropped.
#[test]
fn mode_guards_refuse_frames_as_crops_and_suggest_cropped() {
    let dir = tempfile::tempdir().unwrap();
    let g = small_gallery(dir.path());
    let frame = dir.path().join("frame.pgm");
    write_pgm(&frame, 320, 243);
    let before = snapshot(&g);
    let audit = dir.path().join("audit.log");
    for args in [&["verify", "--claim", "s35"][..], &["identify"]] {
        for json_flag in [false, true] {
            let mut c = wg(Some(KEY));
            c.args(args)
                .arg("--gallery")
                .arg(&g)
                .arg("--audit")
                .arg(&audit)
                .arg(&frame);
            if json_flag {
                c.arg("--json");
            }
            let o = run(&mut c);
            assert_eq!(code(&o), 2, "{args:?}: {}", text(&o));
            let msg = if json_flag {
                json(&o)["error"].as_str().unwrap().to_string()
            } else {
                String::from_utf8_lossy(&o.stderr).into_owned()
            };
            assert!(
                msg.contains("cropped mode") && msg.contains("320x243") && msg.contains("92x112"),
                "{args:?}: {}",
                text(&o)
            );
        }
    }
    let o = run(wg(Some(KEY))
        .args(["enroll", "--id", "s35", "--gallery"])
        .arg(&g)
        .arg(&frame));
    assert_eq!(code(&o), 2, "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("cropped mode"),
        "{}",
        text(&o)
    );
    assert_eq!(snapshot(&g), before, "nothing changed");
    assert!(!audit.exists(), "no decision was made");

    // The converse: face crops offered to a whole-frame gallery.
    let fg = dir.path().join("frames");
    let o = run(wg(Some(KEY))
        .args(["enroll", "--json", "--id", "s35", "--gallery"])
        .arg(&fg)
        .arg(data().join("s35/1.pgm"))
        .arg(data().join("s35/2.pgm")));
    assert_eq!(code(&o), 1, "{}", text(&o));
    let hint = json(&o)["hint"].as_str().unwrap_or_default().to_string();
    assert!(
        hint.contains("were searched") && hint.contains("--cropped"),
        "{}",
        text(&o)
    );
}

/// identify --top K lists the K best with scores and a pass flag (the decision unchanged);
/// a small gallery warns in enroll, gallery show and gallery check (exit 1 with --strict),
/// in JSON too; gallery list sorts ids naturally; gallery show says "threshold" once.
#[test]
fn top_k_small_gallery_warning_natural_sort() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("g");
    let o = run(wg(Some(KEY))
        .args(["enroll", "--cropped", "--gallery"])
        .arg(&g)
        .arg("--from-dir")
        .arg(data()));
    assert_eq!(code(&o), 0, "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("warning: the gallery is too small"),
        "{}",
        text(&o)
    );
    let audit = dir.path().join("audit.log");
    let o = run(wg(Some(KEY))
        .args(["identify", "--json", "--top", "3", "--gallery"])
        .arg(&g)
        .arg("--audit")
        .arg(&audit)
        .arg(data().join("s35/1.pgm")));
    let v = json(&o);
    let c = v["candidates"].as_array().unwrap();
    assert_eq!(c.len(), 3, "{}", text(&o));
    let scores: Vec<f64> = c.iter().map(|c| c["score"].as_f64().unwrap()).collect();
    assert!(scores.windows(2).all(|w| w[0] >= w[1]));
    let t = v["threshold"].as_f64().unwrap();
    for c in c {
        assert_eq!(
            c["passes"].as_bool().unwrap(),
            c["score"].as_f64().unwrap() >= t
        );
    }
    assert_eq!(
        v["decision"] == "identified",
        c.iter().any(|c| c["passes"] == true)
    );
    let o = run(wg(Some(KEY)).args(["gallery", "show", "--gallery"]).arg(&g));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(!out.contains("threshold  threshold"), "{out}");
    assert!(out.contains("warning    the gallery is too small"), "{out}");
    let o = run(wg(Some(KEY))
        .args(["gallery", "show", "--json", "--gallery"])
        .arg(&g));
    assert!(json(&o)["warning"].as_str().unwrap().contains("too small"));
    let o = run(wg(Some(KEY))
        .args(["gallery", "check", "--gallery"])
        .arg(&g));
    assert_eq!(code(&o), 0, "{}", text(&o));
    let o = run(wg(Some(KEY))
        .args(["gallery", "check", "--strict", "--json", "--gallery"])
        .arg(&g));
    assert_eq!(code(&o), 1, "{}", text(&o));
    assert!(json(&o)["warning"].as_str().unwrap().contains("too small"));
    // The demo gallery's threshold is calibrated: no warning, --strict passes.
    let o = run(wg(Some(DEMO_KEY))
        .args(["gallery", "check", "--strict", "--gallery"])
        .arg(repo().join("gallery")));
    assert_eq!(code(&o), 0, "{}", text(&o));
    let o = run(wg(Some(DEMO_KEY))
        .args(["gallery", "list", "--json", "--gallery"])
        .arg(repo().join("gallery")));
    let ids: Vec<String> = json(&o)["staff"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["staff_id"].as_str().unwrap().to_string())
        .collect();
    let want: Vec<String> = (1..=20).map(|i| format!("s{i}")).collect();
    assert_eq!(ids, want);
}
