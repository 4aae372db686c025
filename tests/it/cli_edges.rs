//! Integration tests of `wavegate edges`, `wavegate wavelet` and `wavegate bench edges` on the
//! built binary: outputs checked against the library, and every kind of bad input refused with
//! one line on stderr naming the file, exit code 2 and no panic.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use wavegate::edges::wavelet_edges::{WaveletEdgeOptions, wavelet_edges};
use wavegate::edges::{Method, binary, detect};
use wavegate::imageio::{Limits, read_grey};
use wavegate::wavelet::{Boundary, MosaicOptions, Wavelet, mosaic, wavedec2};

const BIN: &str = env!("CARGO_BIN_EXE_wavegate");

fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/images")
        .join(name)
}

pub(crate) fn wavegate(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect("the wavegate binary runs")
}

pub(crate) fn os(s: &(impl AsRef<std::ffi::OsStr> + ?Sized)) -> &std::ffi::OsStr {
    s.as_ref()
}

/// Asserts the error contract: exit 2, exactly one non-empty line on stderr that names
/// `must_name` (and contains every `also` fragment), no panic, nothing on stdout.
#[track_caller]
pub(crate) fn assert_one_line_error(out: &Output, must_name: &str, also: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "exit code; stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "expected one line on stderr, got {lines:?}");
    let line = lines[0];
    assert!(line.starts_with("wavegate: error: "), "{line}");
    assert!(
        line.contains(must_name),
        "{line:?} does not name {must_name:?}"
    );
    for fragment in also {
        assert!(line.contains(fragment), "{line:?} lacks {fragment:?}");
    }
    assert!(out.stdout.is_empty(), "stdout: {:?}", out.stdout);
}

/// Runs `wavegate edges INPUT -o tmp/out.png`, returning the output and the output path.
fn edges_on(input: &Path, dir: &Path) -> (Output, PathBuf) {
    let png = dir.join("out.png");
    let out = wavegate(&[os("edges"), input.as_os_str(), os("-o"), png.as_os_str()]);
    (out, png)
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary directory")
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write test input");
    p
}

/// A small valid PNG made by the image crate (independent of our writer).
fn small_png(width: u32, height: u32) -> Vec<u8> {
    let img = image::GrayImage::from_fn(width, height, |x, y| image::Luma([(x * 7 + y * 3) as u8]));
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .expect("encode PNG in memory");
    bytes
}

fn read_png(path: &Path) -> image::GrayImage {
    let img = image::open(path).expect("output is a readable image");
    assert_eq!(
        img.color(),
        image::ColorType::L8,
        "output must be 8-bit grey"
    );
    img.into_luma8()
}

// ---------------------------------------------------------------- outputs

/// The view scaling, recomputed the slow obvious way: sort, take the 99th percentile.
fn reference_view(strength: &wavegate::Plane<f32>) -> Vec<u8> {
    let mut sorted: Vec<f32> = strength.data().iter().map(|v| v.max(0.0)).collect();
    sorted.sort_by(f32::total_cmp);
    let mut white = sorted[((sorted.len() - 1) as f32 * 0.99).round() as usize];
    if white <= 0.0 {
        white = *sorted.last().unwrap();
    }
    assert!(white > 0.0, "a real photo has edges");
    strength
        .data()
        .iter()
        .map(|&s| (s * 255.0 / white).round().clamp(0.0, 255.0) as u8)
        .collect()
}

#[test]
fn edges_strength_png_is_the_library_strength_scaled_at_the_99th_percentile() {
    let dir = tmp();
    let input = bundled("253055.jpg");
    let grey = read_grey(&input, &Limits::default()).unwrap();
    for method in Method::ALL {
        let png = dir.path().join(format!("{}.png", method.name()));
        let out = wavegate(&[
            os("edges"),
            input.as_os_str(),
            os("-o"),
            png.as_os_str(),
            os("--method"),
            os(method.name()),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let got = read_png(&png);
        assert_eq!(got.dimensions(), (481, 321));
        let want = reference_view(&detect(method, &grey).unwrap().strength);
        let mismatches = want
            .iter()
            .zip(got.as_raw())
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(
            mismatches,
            0,
            "{}: pixels off the reference scaling",
            method.name()
        );
        // About 1% of the pixels clip to white (LoG's crossings are sparse: fewer).
        let white_px = got.as_raw().iter().filter(|&&v| v == 255).count();
        assert!(
            white_px > 0 && white_px < got.as_raw().len() / 50,
            "{white_px}"
        );
    }
}

#[test]
fn edges_binary_png_is_the_library_binary_map() {
    let dir = tmp();
    let input = bundled("189080.jpg");
    let grey = read_grey(&input, &Limits::default()).unwrap();
    for method in Method::ALL {
        let png = dir.path().join(format!("{}-binary.png", method.name()));
        let out = wavegate(&[
            os("edges"),
            input.as_os_str(),
            os("-o"),
            png.as_os_str(),
            os("--method"),
            os(method.name()),
            os("--binary"),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let got = read_png(&png);
        let want = binary(method, &grey).unwrap();
        assert_eq!(got.as_raw(), want.data(), "{}", method.name());
        let on = got.as_raw().iter().filter(|&&v| v == 255).count();
        assert!(got.as_raw().iter().all(|&v| v == 0 || v == 255));
        assert!(
            on > 100 && on < got.as_raw().len() / 4,
            "{}: {on}",
            method.name()
        );
    }
}

#[test]
// The options struct may gain fields: set the two the CLI controls, keep the rest default.
#[allow(clippy::field_reassign_with_default)]
fn edges_wavelet_options_reach_the_detector() {
    let dir = tmp();
    let input = bundled("253055.jpg");
    let grey = read_grey(&input, &Limits::default()).unwrap();
    let png = dir.path().join("lazy1.png");
    let out = wavegate(&[
        os("edges"),
        input.as_os_str(),
        os("-o"),
        png.as_os_str(),
        os("--wavelet"),
        os("lazy"),
        os("--levels"),
        os("1"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut options = WaveletEdgeOptions::default();
    options.wavelet = Wavelet::Lazy;
    options.levels = 1;
    let want = reference_view(&wavelet_edges(&grey, &options).unwrap().strength);
    assert_eq!(read_png(&png).as_raw(), &want);
    let default = reference_view(&detect(Method::Wavelet, &grey).unwrap().strength);
    assert_ne!(want, default, "the options changed nothing");

    // Settings the detector refuses are reported before the image is read.
    for (flag, value) in [("--levels", "7"), ("--first-level", "8")] {
        let out = wavegate(&[
            os("edges"),
            input.as_os_str(),
            os("-o"),
            png.as_os_str(),
            os(flag),
            os(value),
        ]);
        assert_one_line_error(&out, value, &["invalid parameter"]);
    }
}

#[test]
fn edges_json_summary_and_wavelet_options() {
    let dir = tmp();
    let png = dir.path().join("e.png");
    let input = bundled("189080.jpg");
    let out = wavegate(&[
        os("--json"),
        os("edges"),
        input.as_os_str(),
        os("-o"),
        png.as_os_str(),
        os("--wavelet"),
        os("lazy"),
        os("--levels"),
        os("1"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert_eq!(v["method"], "wavelet");
    assert_eq!(v["wavelet"], "lazy");
    assert_eq!(v["levels"], 1);
    assert_eq!(v["map"], "strength");
    assert_eq!(v["width"], 321);
    assert_eq!(v["height"], 481);
    assert!(v["white_at"].as_f64().unwrap() > 0.0);
    assert_eq!(read_png(&png).dimensions(), (321, 481));
}

#[test]
fn edges_help_explains_methods_and_scaling() {
    let out = wavegate(&[os("edges"), os("--help")]);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for word in [
        "wavelet",
        "sobel",
        "prewitt",
        "roberts",
        "canny",
        "log",
        "lazy",
        "cdf97",
        "--levels",
        "--binary",
        "99th percentile",
    ] {
        assert!(help.contains(word), "--help lacks {word:?}:\n{help}");
    }
}

#[test]
fn wavelet_options_with_another_method_are_refused() {
    let dir = tmp();
    let png = dir.path().join("e.png");
    let input = bundled("253055.jpg");
    let out = wavegate(&[
        os("edges"),
        input.as_os_str(),
        os("-o"),
        png.as_os_str(),
        os("--method"),
        os("sobel"),
        os("--levels"),
        os("2"),
    ]);
    assert_one_line_error(&out, "--levels", &["sobel"]);
    assert!(!png.exists());
}

// ---------------------------------------------------------------- bad input

#[test]
fn missing_input() {
    let dir = tmp();
    let input = dir.path().join("no-such-image.png");
    let (out, png) = edges_on(&input, dir.path());
    assert_one_line_error(&out, "no-such-image.png", &[]);
    assert!(!png.exists());
}

#[test]
fn empty_input() {
    let dir = tmp();
    let input = write(dir.path(), "empty.png", b"");
    let (out, _) = edges_on(&input, dir.path());
    assert_one_line_error(&out, "empty.png", &["empty"]);
}

#[test]
fn directory_as_input() {
    let dir = tmp();
    let sub = dir.path().join("a-folder.png");
    std::fs::create_dir(&sub).unwrap();
    let (out, _) = edges_on(&sub, dir.path());
    assert_one_line_error(&out, "a-folder.png", &["directory"]);
}

#[test]
fn truncated_png() {
    let dir = tmp();
    let full = small_png(200, 150);
    for cut in [8, 33, full.len() / 2, full.len() - 13] {
        let input = write(dir.path(), "truncated.png", &full[..cut]);
        let (out, _) = edges_on(&input, dir.path());
        assert_one_line_error(&out, "truncated.png", &[]);
    }
}

#[test]
fn truncated_jpeg_header() {
    let dir = tmp();
    let full = std::fs::read(bundled("253055.jpg")).unwrap();
    for cut in [1, 2] {
        let input = write(dir.path(), "cut.jpg", &full[..cut]);
        let (out, _) = edges_on(&input, dir.path());
        assert_one_line_error(&out, "cut.jpg", &[]);
    }
}

/// A JPEG cut inside its entropy-coded data still decodes (the decoder pads the missing
/// rows), and some decoder messages end in a newline (two lines on stderr). Both are in
/// `imageio` (not this area); un-ignore when it checks for the JPEG end-of-image marker and
/// trims decoder messages.
#[test]
fn truncated_jpeg_data() {
    let dir = tmp();
    let full = std::fs::read(bundled("253055.jpg")).unwrap();
    for cut in [100, 400, 700, 5_000, full.len() / 2, full.len() - 2] {
        let input = write(dir.path(), "cut.jpg", &full[..cut]);
        let (out, _) = edges_on(&input, dir.path());
        assert_one_line_error(&out, "cut.jpg", &[]);
    }
}

#[test]
fn corrupt_png() {
    let dir = tmp();
    let good = small_png(64, 48);
    // Broken header checksum.
    let mut bad_crc = good.clone();
    bad_crc[20] ^= 0xff;
    let input = write(dir.path(), "bad-crc.png", &bad_crc);
    let (out, _) = edges_on(&input, dir.path());
    assert_one_line_error(&out, "bad-crc.png", &[]);
    // Garbage where the compressed pixels should be.
    let mut garbled = good.clone();
    let n = garbled.len();
    for b in &mut garbled[60..n - 20] {
        *b ^= 0x5a;
    }
    let input = write(dir.path(), "garbled.png", &garbled);
    let (out, _) = edges_on(&input, dir.path());
    assert_one_line_error(&out, "garbled.png", &[]);
}

#[test]
fn corrupt_jpeg_header() {
    let dir = tmp();
    let mut bytes = std::fs::read(bundled("253055.jpg")).unwrap();
    // Overwrite everything after the SOI marker up to the scan with garbage.
    for b in &mut bytes[2..600] {
        *b = 0xA5;
    }
    let input = write(dir.path(), "garbage.jpg", &bytes);
    let (out, _) = edges_on(&input, dir.path());
    assert_one_line_error(&out, "garbage.jpg", &[]);
}

#[test]
fn unsupported_formats() {
    let dir = tmp();
    let text = write(dir.path(), "notes.png", b"these are not pixels\n");
    let (out, _) = edges_on(&text, dir.path());
    assert_one_line_error(&out, "notes.png", &["unsupported"]);
    // A real format we do not read (WebP is recognised by its magic, not decoded).
    let mut webp = b"RIFF\x24\x00\x00\x00WEBPVP8 ".to_vec();
    webp.extend([0u8; 40]);
    let webp = write(dir.path(), "photo.webp", &webp);
    let (out, _) = edges_on(&webp, dir.path());
    assert_one_line_error(&out, "photo.webp", &["WebP"]);
}

#[test]
fn over_the_size_limits() {
    let dir = tmp();
    // A header that claims 100000 × 100000 pixels with nothing behind it: refused by header.
    let huge = write(dir.path(), "huge.pgm", b"P5\n100000 100000\n255\n\0\0\0\0");
    let (out, _) = edges_on(&huge, dir.path());
    assert_one_line_error(&out, "huge.pgm", &["100000x100000", "limit"]);
    // A real, complete image one pixel wider than the 16384 limit.
    let wide = write(dir.path(), "wide.png", &small_png(16_385, 1));
    let (out, _) = edges_on(&wide, dir.path());
    assert_one_line_error(&out, "wide.png", &["16385x1", "limit"]);
}

#[test]
fn unwritable_output() {
    let dir = tmp();
    let input = bundled("253055.jpg");
    // Into a folder that does not exist.
    let png = dir.path().join("missing-folder").join("edges.png");
    let out = wavegate(&[os("edges"), input.as_os_str(), os("-o"), png.as_os_str()]);
    assert_one_line_error(&out, "missing-folder", &[]);
    // Onto a directory.
    let out = wavegate(&[
        os("edges"),
        input.as_os_str(),
        os("-o"),
        dir.path().as_os_str(),
    ]);
    assert_one_line_error(&out, &dir.path().display().to_string(), &[]);
}

#[test]
fn json_errors_are_one_json_object() {
    let dir = tmp();
    let input = dir.path().join("gone.jpg");
    let png = dir.path().join("out.png");
    let out = wavegate(&[
        os("--json"),
        os("edges"),
        input.as_os_str(),
        os("-o"),
        png.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert!(v["error"].as_str().unwrap().contains("gone.jpg"), "{v}");
}

// ---------------------------------------------------------------- wavelet

#[test]
fn wavelet_mosaic_png_is_the_library_mosaic() {
    let dir = tmp();
    let input = bundled("189080.jpg");
    let grey = read_grey(&input, &Limits::default()).unwrap();
    for (wavelet, boundary, levels) in [
        (Wavelet::Haar, Boundary::Periodization, 3),
        (Wavelet::Cdf97, Boundary::Symmetric, 2),
        (Wavelet::Db2, Boundary::Periodization, 5),
    ] {
        let png = dir.path().join("mosaic.png");
        let out = wavegate(&[
            os("--json"),
            os("wavelet"),
            input.as_os_str(),
            os("-o"),
            png.as_os_str(),
            os("--wavelet"),
            os(wavelet.name()),
            os("--boundary"),
            os(boundary.name()),
            os("--levels"),
            os(&levels.to_string()),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
        assert_eq!(v["levels"], levels);
        assert_eq!(v["wavelet"], wavelet.name());
        let dec = wavedec2(&grey.to_f32(), wavelet, boundary, levels).unwrap();
        let want = mosaic(&dec, &MosaicOptions::default());
        let got = read_png(&png);
        assert_eq!(
            (got.width() as usize, got.height() as usize),
            want.dims(),
            "{wavelet:?}"
        );
        assert_eq!(
            got.as_raw(),
            want.data(),
            "{wavelet:?} {boundary:?} {levels}"
        );
    }
}

#[test]
fn wavelet_bad_input_and_levels() {
    let dir = tmp();
    let missing = dir.path().join("absent.pgm");
    let png = dir.path().join("m.png");
    let out = wavegate(&[
        os("wavelet"),
        missing.as_os_str(),
        os("-o"),
        png.as_os_str(),
    ]);
    assert_one_line_error(&out, "absent.pgm", &[]);
    let corrupt = write(dir.path(), "corrupt.png", &small_png(40, 30)[..50]);
    let out = wavegate(&[
        os("wavelet"),
        corrupt.as_os_str(),
        os("-o"),
        png.as_os_str(),
    ]);
    assert_one_line_error(&out, "corrupt.png", &[]);
    // 481 x 321 allows 8 levels, not 9.
    let input = bundled("253055.jpg");
    let out = wavegate(&[
        os("wavelet"),
        input.as_os_str(),
        os("-o"),
        png.as_os_str(),
        os("--levels"),
        os("9"),
    ]);
    assert_one_line_error(&out, "253055.jpg", &["--levels 9", "at most 8"]);
    assert!(!png.exists());
    let unwritable = dir.path().join("no-dir").join("m.png");
    let out = wavegate(&[
        os("wavelet"),
        input.as_os_str(),
        os("-o"),
        unwritable.as_os_str(),
    ]);
    assert_one_line_error(&out, "no-dir", &[]);
}

// ---------------------------------------------------------------- bench edges

/// Issue 2's names, in its order.
const BENCH_NAMES: [&str; 15] = [
    "sobel",
    "prewitt",
    "roberts",
    "canny",
    "log",
    "boundary",
    "wavelet",
    "wavelet-binary",
    "lwt-lazy",
    "lwt-haar",
    "lwt-db2",
    "lwt-cdf53",
    "lwt-cdf97",
    "dwt-haar",
    "dwt-db2",
];

#[test]
fn bench_edges_json_has_every_case_with_a_consistent_spread() {
    let dir = tmp();
    let saved = dir.path().join("timed.png");
    let out = wavegate(&[
        os("--json"),
        os("bench"),
        os("edges"),
        os("--size"),
        os("96x64"),
        os("--repeat"),
        os("3"),
        os("--warmup"),
        os("1"),
        os("--save-input"),
        saved.as_os_str(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    let rows = v.as_array().expect("a JSON array");
    let names: Vec<&str> = rows.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, BENCH_NAMES);
    for r in rows {
        let obj = r.as_object().unwrap();
        assert_eq!(obj.len(), 4, "{r}");
        let (med, min, max) = (
            r["median_ms"].as_f64().unwrap(),
            r["min_ms"].as_f64().unwrap(),
            r["max_ms"].as_f64().unwrap(),
        );
        assert!(min >= 0.0 && min <= med && med <= max, "{r}");
    }
    // The saved input is the bundled photo resized, at the requested size.
    let img = read_png(&saved);
    assert_eq!(img.dimensions(), (96, 64));
}

#[test]
fn bench_edges_only_some_cases() {
    let out = wavegate(&[
        os("--json"),
        os("bench"),
        os("edges"),
        os("--size"),
        os("40x30"),
        os("--repeat"),
        os("2"),
        os("--only"),
        os("lwt-haar,sobel"),
        os("--clock"),
        os("cpu"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["sobel", "lwt-haar"],
        "issue order, not the order asked"
    );
}

#[test]
fn bench_edges_tables_on_a_given_image() {
    let input = bundled("189080.jpg");
    let out = wavegate(&[
        os("bench"),
        os("edges"),
        os("--image"),
        input.as_os_str(),
        os("--repeat"),
        os("1"),
        os("--warmup"),
        os("0"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("321x481"), "{text}");
    let t1 = text.find("Table 1").expect("Table 1");
    let t2 = text.find("Table 2").expect("Table 2");
    for name in BENCH_NAMES {
        let at = text
            .find(&format!("  {name} "))
            .unwrap_or_else(|| panic!("{name} missing:\n{text}"));
        let in_t1 = at > t1 && at < t2;
        assert_eq!(
            in_t1,
            !name.starts_with("lwt-") && !name.starts_with("dwt-"),
            "{name}"
        );
    }
}

#[test]
fn bench_edges_bad_arguments() {
    let dir = tmp();
    let missing = dir.path().join("nothing-here.png");
    let out = wavegate(&[os("bench"), os("edges"), os("--image"), missing.as_os_str()]);
    assert_one_line_error(&out, "nothing-here.png", &[]);
    let out = wavegate(&[os("bench"), os("edges"), os("--only"), os("sobel,fft")]);
    assert_one_line_error(&out, "\"fft\"", &["no such case", "lwt-haar"]);
    // --size and --image together, and a malformed size, are refused by the parser.
    let photo = bundled("253055.jpg");
    for args in [
        vec![
            os("bench"),
            os("edges"),
            os("--size"),
            os("64x64"),
            os("--image"),
            photo.as_os_str(),
        ],
        vec![os("bench"), os("edges"), os("--size"), os("64by64")],
        vec![os("bench"), os("edges"), os("--repeat"), os("0")],
    ] {
        let out = wavegate(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
    }
}
