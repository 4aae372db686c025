#!/usr/bin/env python3
"""Times OpenCV and PyWavelets on the same images as `wavegate bench edges` and prints the
ratio tables (ours / peer) in Markdown for the README. Outside CI.

Set-up (once):
    pip install opencv-python-headless pywavelets numpy
    cargo build --release
    cargo bench --bench edges        # optional: adds the imageproc column from criterion

Run from the repository root:
    python3 benches/peers.py [--sizes 640x480,1920x1080] [--repeat 50]

For each size it runs `target/release/wavegate bench edges --size WxH --json
--save-input FILE`, which times our detectors and transforms (one thread, buffers reused)
and writes the exact grey input it timed; OpenCV (cv2.setNumThreads(1)) and PyWavelets are
then timed on that same file, each call timed alone after a warm-up, median/min/max in ms.
A ratio below 1 means wavegate is faster. The min column is the steadier one on a busy
machine (it compares the runs least disturbed by other processes), and `--clock cpu` times every call by the
thread's CPU time (wavegate's `--clock cpu`, Python's time.thread_time), which leaves out
time spent preempted. The imageproc rows come from criterion (wall clock), whose "min-max"
is the confidence interval of its median.
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

try:
    import cv2
    import numpy as np
    import pywt
except ImportError as e:  # pragma: no cover - set-up problem, not a bench result
    sys.exit(f"peers.py: {e}; run: pip install opencv-python-headless pywavelets numpy")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}


def timed(fn, repeat, warmup, clock):
    """Median, min, max in ms of `repeat` calls of fn(), after `warmup` untimed calls."""
    now = CLOCKS[clock]
    for _ in range(warmup):
        fn()
    ms = []
    for _ in range(repeat):
        t0 = now()
        fn()
        ms.append((now() - t0) * 1e3)
    return {"median_ms": statistics.median(ms), "min_ms": min(ms), "max_ms": max(ms)}


def opencv_cases(img, log_sigma, canny_sigma):
    """The OpenCV and PyWavelets calls, as name -> (description, function)."""
    f32 = img.astype(np.float32)
    prewitt_x = np.array([[-1, 0, 1], [-1, 0, 1], [-1, 0, 1]], np.float32)
    roberts_x = np.array([[1, 0], [0, -1]], np.float32)
    roberts_y = np.array([[0, 1], [-1, 0]], np.float32)

    def sobel_dxdy():
        return cv2.Sobel(img, cv2.CV_16S, 1, 0, ksize=3), cv2.Sobel(img, cv2.CV_16S, 0, 1, ksize=3)

    def sobel_mag16():
        dx = cv2.Sobel(img, cv2.CV_16S, 1, 0, ksize=3).astype(np.float32)
        dy = cv2.Sobel(img, cv2.CV_16S, 0, 1, ksize=3).astype(np.float32)
        return cv2.magnitude(dx, dy)

    def sobel_mag():
        dx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3)
        dy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3)
        return cv2.magnitude(dx, dy)

    def prewitt_mag():
        dx = cv2.filter2D(img, cv2.CV_32F, prewitt_x)
        dy = cv2.filter2D(img, cv2.CV_32F, prewitt_x.T)
        return cv2.magnitude(dx, dy)

    def roberts_mag():
        dx = cv2.filter2D(img, cv2.CV_32F, roberts_x)
        dy = cv2.filter2D(img, cv2.CV_32F, roberts_y)
        return cv2.magnitude(dx, dy)

    def log_response():
        blurred = cv2.GaussianBlur(f32, (0, 0), log_sigma)
        return cv2.Laplacian(blurred, cv2.CV_32F, ksize=1)

    return {
        "cv-sobel-dxdy": ("OpenCV Sobel dx+dy (CV_16S)", sobel_dxdy),
        "cv-sobel-mag16": ("OpenCV Sobel dx+dy (CV_16S) → f32 + magnitude", sobel_mag16),
        "cv-sobel-mag": ("OpenCV Sobel dx+dy (CV_32F) + magnitude", sobel_mag),
        "cv-prewitt-mag": ("OpenCV filter2D Prewitt dx+dy + magnitude", prewitt_mag),
        "cv-roberts-mag": ("OpenCV filter2D Roberts + magnitude", roberts_mag),
        "cv-canny": ("OpenCV Canny 50/150 (no pre-blur)", lambda: cv2.Canny(img, 50, 150)),
        "cv-canny-blur": (
            f"OpenCV GaussianBlur σ={canny_sigma} + Canny 50/150 L2",
            lambda: cv2.Canny(cv2.GaussianBlur(img, (0, 0), canny_sigma), 50, 150, L2gradient=True),
        ),
        "cv-log": (f"OpenCV GaussianBlur σ={log_sigma} + Laplacian (no zero-crossings)", log_response),
        "pywt-haar": ("PyWavelets dwt2 haar (f32, periodization)", lambda: pywt.dwt2(f32, "haar", mode="periodization")),
        "pywt-db2": ("PyWavelets dwt2 db2 (f32, periodization)", lambda: pywt.dwt2(f32, "db2", mode="periodization")),
        "pywt-bior2.2": ("PyWavelets dwt2 bior2.2 (f32, periodization)", lambda: pywt.dwt2(f32, "bior2.2", mode="periodization")),
        "pywt-bior4.4": ("PyWavelets dwt2 bior4.4 (f32, periodization)", lambda: pywt.dwt2(f32, "bior4.4", mode="periodization")),
    }


# (ours, peer): the rows of the ratio table, in the paper's order.
PAIRS = [
    ("sobel", "cv-sobel-dxdy"),
    ("sobel", "cv-sobel-mag16"),
    ("sobel", "cv-sobel-mag"),
    ("prewitt", "cv-prewitt-mag"),
    ("roberts", "cv-roberts-mag"),
    ("canny", "cv-canny"),
    ("canny", "cv-canny-blur"),
    ("log", "cv-log"),
    ("wavelet", "cv-sobel-mag16"),
    ("wavelet", "cv-sobel-mag"),
    ("wavelet-binary", "cv-canny"),
    ("wavelet-binary", "cv-canny-blur"),
    ("lwt-haar", "pywt-haar"),
    ("dwt-haar", "pywt-haar"),
    ("lwt-lazy", "pywt-haar"),
    ("lwt-db2", "pywt-db2"),
    ("dwt-db2", "pywt-db2"),
    ("lwt-cdf53", "pywt-bior2.2"),
    ("lwt-cdf97", "pywt-bior4.4"),
    ("sobel", "imageproc-sobel_gradients"),
    ("canny", "imageproc-canny-50-150"),
    ("wavelet-binary", "imageproc-canny-50-150"),
]


def imageproc_from_criterion(size):
    """imageproc timings from `cargo bench --bench edges` (criterion), when present."""
    out = {}
    for name, label in [
        ("sobel_gradients", "imageproc sobel_gradients (criterion)"),
        ("canny-50-150", "imageproc canny 50/150 (criterion)"),
    ]:
        path = os.path.join(ROOT, "target", "criterion", "imageproc", f"{name}-{size}", "new", "estimates.json")
        try:
            with open(path) as f:
                est = json.load(f)
        except OSError:
            continue
        median = est["median"]["point_estimate"] / 1e6
        low = est["median"]["confidence_interval"]["lower_bound"] / 1e6
        high = est["median"]["confidence_interval"]["upper_bound"] / 1e6
        out[f"imageproc-{name}"] = (label, {"median_ms": median, "min_ms": low, "max_ms": high})
    return out


def run_size(exe, size, repeat, warmup, tmp, log_sigma, canny_sigma, clock):
    png = os.path.join(tmp, f"input-{size}.png")
    cmd = [exe, "bench", "edges", "--size", size, "--repeat", str(repeat), "--json", "--save-input", png,
           "--clock", clock]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"peers.py: {' '.join(cmd)} failed: {proc.stderr.strip() or proc.stdout.strip()}")
    ours = {row["name"]: row for row in json.loads(proc.stdout)}
    img = cv2.imread(png, cv2.IMREAD_GRAYSCALE)
    if img is None:
        sys.exit(f"peers.py: cannot read {png}")
    peers = {}
    for name, (label, fn) in opencv_cases(img, log_sigma, canny_sigma).items():
        peers[name] = (label, timed(fn, repeat, warmup, clock))
    peers.update(imageproc_from_criterion(size))
    return ours, peers


def fmt(ms):
    return f"{ms:.3f}" if ms < 10 else f"{ms:.1f}"


def markdown(size, ours, peers):
    lines = [
        f"#### {size}, one thread (median ms; min-max in brackets)",
        "",
        "| wavegate | ms | peer | ms | ours / peer (median) | ours / peer (min) |",
        "| --- | ---: | --- | ---: | ---: | ---: |",
    ]
    for a, b in PAIRS:
        if a not in ours or b not in peers:
            continue
        o = ours[a]
        label, p = peers[b]
        ratio = o["median_ms"] / p["median_ms"]
        ratio_min = o["min_ms"] / p["min_ms"] if p["min_ms"] > 0 else float("nan")
        lines.append(
            f"| `{a}` | {fmt(o['median_ms'])} ({fmt(o['min_ms'])}-{fmt(o['max_ms'])}) "
            f"| {label} | {fmt(p['median_ms'])} ({fmt(p['min_ms'])}-{fmt(p['max_ms'])}) "
            f"| {ratio:.2f} | {ratio_min:.2f} |"
        )
    missing = sorted({a for a, _ in PAIRS} - set(ours))
    if missing:
        lines.append("")
        lines.append(f"(not timed by this wavegate build: {', '.join(missing)})")
    return "\n".join(lines)


def cpu_model():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--wavegate", default=os.path.join(ROOT, "target", "release", "wavegate"))
    ap.add_argument("--sizes", default="640x480,1920x1080")
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--log-sigma", type=float, default=2.0, help="σ of the OpenCV LoG peer (match ours)")
    ap.add_argument("--canny-sigma", type=float, default=1.4, help="σ of the blurred OpenCV Canny peer (match ours)")
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="wall",
                    help="wall time, or the thread's CPU time (steadier on a busy machine)")
    ap.add_argument("--json", action="store_true", help="also print all raw timings as JSON")
    args = ap.parse_args()
    if not os.path.exists(args.wavegate):
        sys.exit(f"peers.py: {args.wavegate} not found; run cargo build --release first")

    cv2.setNumThreads(1)
    raw = {}
    print(f"Machine: {cpu_model()}; {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; "
          f"OpenCV {cv2.__version__}, PyWavelets {pywt.__version__}, NumPy {np.__version__}, "
          f"Python {platform.python_version()}; {args.repeat} timed runs per case; "
          f"{'thread CPU time' if args.clock == 'cpu' else 'wall clock'}; load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs.")
    print()
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.sizes.split(","):
            ours, peers = run_size(
                args.wavegate, size.strip(), args.repeat, args.warmup, tmp, args.log_sigma, args.canny_sigma,
                args.clock,
            )
            print(markdown(size.strip(), ours, peers))
            print()
            raw[size] = {"wavegate": ours, "peers": {k: v[1] | {"label": v[0]} for k, v in peers.items()}}
    if args.json:
        print(json.dumps(raw, indent=1))


# ---------------------------------------------------------------------------------------------
# `peers.py robot`: the exact distance transform against OpenCV and scipy (self-contained).
# ---------------------------------------------------------------------------------------------

ROBOT_DOC = """Times `wavegate bench robot` (exact EDT with feature transform, the whole obstacle step)
against OpenCV's distanceTransform (DIST_L2 with DIST_MASK_PRECISE, and the 5x5 mask) and
scipy.ndimage.distance_transform_edt (plain, and with return_indices, the feature transform
ours always computes), all on the same obstacle mask, which wavegate writes with --save-mask.
One thread (cv2.setNumThreads(1); scipy's EDT is single-threaded). Also prints how far each
peer's distances are from scipy's exact ones (max abs error, px).

Set-up: pip install opencv-python-headless scipy numpy; cargo build --release
Run:    python3 benches/peers.py robot [--sizes 640x480,1920x1080] [--repeat 50] [--clock cpu]
"""


def robot_cases(mask):
    """name -> (label, function): each computes the distance to the nearest obstacle pixel."""
    from scipy import ndimage

    edge = mask != 0
    not_edge = ~edge
    # OpenCV measures the distance of every nonzero pixel to the nearest zero pixel.
    src = np.where(edge, 0, 255).astype(np.uint8)
    return {
        "cv-precise": ("OpenCV distanceTransform DIST_L2 + DIST_MASK_PRECISE",
                       lambda: cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)),
        "cv-mask5": ("OpenCV distanceTransform DIST_L2, 5x5 mask (approximate)",
                     lambda: cv2.distanceTransform(src, cv2.DIST_L2, 5)),
        "scipy-edt": ("scipy distance_transform_edt", lambda: ndimage.distance_transform_edt(not_edge)),
        "scipy-edt-indices": ("scipy distance_transform_edt, return_indices=True",
                              lambda: ndimage.distance_transform_edt(not_edge, return_indices=True)),
    }


ROBOT_PAIRS = [
    ("edt", "cv-precise"),
    ("edt", "cv-mask5"),
    ("edt", "scipy-edt"),
    ("edt", "scipy-edt-indices"),
]


def robot_size(exe, size, repeat, warmup, tmp, clock):
    png = os.path.join(tmp, f"mask-{size}.png")
    cmd = [exe, "bench", "robot", "--size", size, "--repeat", str(repeat), "--json", "--save-mask", png,
           "--clock", clock]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"peers.py: {' '.join(cmd)} failed: {proc.stderr.strip() or proc.stdout.strip()}")
    ours = {row["name"]: row for row in json.loads(proc.stdout)}
    mask = cv2.imread(png, cv2.IMREAD_GRAYSCALE)
    if mask is None:
        sys.exit(f"peers.py: cannot read {png}")
    cases = robot_cases(mask)
    peers = {name: (label, timed(fn, repeat, warmup, clock)) for name, (label, fn) in cases.items()}
    exact = cases["scipy-edt"][1]()
    errors = {name: float(np.abs(cases[name][1]().astype(np.float64) - exact).max())
              for name in ("cv-precise", "cv-mask5")}
    return ours, peers, errors, float((mask != 0).mean())


def robot_markdown(size, ours, peers, errors, density):
    lines = [
        f"#### distance transform, {size} obstacle mask ({100 * density:.1f}% obstacle pixels), one thread "
        "(median ms; min-max in brackets)",
        "",
        "| wavegate | ms | peer | ms | max error of peer (px) | ours / peer (median) | ours / peer (min) |",
        "| --- | ---: | --- | ---: | ---: | ---: | ---: |",
    ]
    for a, b in ROBOT_PAIRS:
        if a not in ours or b not in peers:
            continue
        o = ours[a]
        label, p = peers[b]
        err = errors.get(b, 0.0)
        lines.append(
            f"| `{a}` | {fmt(o['median_ms'])} ({fmt(o['min_ms'])}-{fmt(o['max_ms'])}) "
            f"| {label} | {fmt(p['median_ms'])} ({fmt(p['min_ms'])}-{fmt(p['max_ms'])}) | {err:.3f} "
            f"| {o['median_ms'] / p['median_ms']:.2f} | {o['min_ms'] / p['min_ms']:.2f} |"
        )
    for name in ("obstacles", "obstacles-from-edges", "force"):
        if name in ours:
            o = ours[name]
            lines.append(f"| `{name}` | {fmt(o['median_ms'])} ({fmt(o['min_ms'])}-{fmt(o['max_ms'])}) "
                         "| (no peer) | | | | |")
    return "\n".join(lines)


def robot_main(argv):
    ap = argparse.ArgumentParser(prog="peers.py robot", description=ROBOT_DOC,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--wavegate", default=os.path.join(ROOT, "target", "release", "wavegate"))
    ap.add_argument("--sizes", default="640x480,1920x1080")
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="cpu")
    ap.add_argument("--json", action="store_true", help="also print all raw timings as JSON")
    args = ap.parse_args(argv)
    try:
        import scipy
    except ImportError as e:  # pragma: no cover - set-up problem
        sys.exit(f"peers.py robot: {e}; run: pip install scipy")
    if not os.path.exists(args.wavegate):
        sys.exit(f"peers.py: {args.wavegate} not found; run cargo build --release first")
    cv2.setNumThreads(1)
    print(f"Machine: {cpu_model()}; {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; "
          f"OpenCV {cv2.__version__}, scipy {scipy.__version__}, NumPy {np.__version__}; "
          f"{args.repeat} timed runs per case; {'thread CPU time' if args.clock == 'cpu' else 'wall clock'}; "
          f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs.")
    print()
    raw = {}
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.sizes.split(","):
            ours, peers, errors, density = robot_size(args.wavegate, size.strip(), args.repeat, args.warmup,
                                                      tmp, args.clock)
            print(robot_markdown(size.strip(), ours, peers, errors, density))
            print()
            raw[size] = {"wavegate": ours, "peers": {k: v[1] | {"label": v[0]} for k, v in peers.items()},
                         "max_error_px": errors}
    if args.json:
        print(json.dumps(raw, indent=1))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "robot":
        robot_main(sys.argv[2:])
    else:
        main()
