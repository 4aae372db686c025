#!/usr/bin/env python3
"""Times OpenCV and PyWavelets on the same images as `wavegate bench edges` and prints the
ratio tables (ours / peer) in Markdown for the README. Outside CI.

Set-up (once):
    pip install opencv-python-headless pywavelets numpy
    cargo build --release
    cargo bench --bench edges        # optional: adds the imageproc column from criterion

Run from the repository root:
    python3 benches/peers.py [--sizes 640x480,1920x1080] [--repeat 50]

The 1:N table (`--match`, needs `pip install faiss-cpu`) times `wavegate bench match`
beside FAISS IndexFlatIP, one thread, at 1k, 10k, 100k and 1M templates.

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
    """The OpenCV and PyWavelets calls, as name -> (description, function).

    Every OpenCV call writes into an output array allocated once here (`dst=`), as ours
    write into reused buffers: a fresh NumPy array per call costs page faults (a 1.2 MB
    plane is above malloc's mmap threshold), which made the "Sobel → f32 + magnitude" row
    bimodal from image to image (0.3 ms or 1.4 ms) and timed the allocator, not OpenCV."""
    f32 = img.astype(np.float32)
    prewitt_x = np.array([[-1, 0, 1], [-1, 0, 1], [-1, 0, 1]], np.float32)
    roberts_x = np.array([[1, 0], [0, -1]], np.float32)
    roberts_y = np.array([[0, 1], [-1, 0]], np.float32)
    shape = img.shape
    i16 = [np.empty(shape, np.int16) for _ in range(2)]
    f32s = [np.empty(shape, np.float32) for _ in range(3)]
    u8 = np.empty(shape, np.uint8)
    blurred_u8 = np.empty(shape, np.uint8)

    def sobel_dxdy():
        cv2.Sobel(img, cv2.CV_16S, 1, 0, dst=i16[0], ksize=3)
        return cv2.Sobel(img, cv2.CV_16S, 0, 1, dst=i16[1], ksize=3)

    def sobel_mag16():
        # The CV_16S gradients, converted to f32 in place of the astype temporaries.
        cv2.Sobel(img, cv2.CV_16S, 1, 0, dst=i16[0], ksize=3)
        cv2.Sobel(img, cv2.CV_16S, 0, 1, dst=i16[1], ksize=3)
        np.copyto(f32s[0], i16[0], casting="unsafe")
        np.copyto(f32s[1], i16[1], casting="unsafe")
        return cv2.magnitude(f32s[0], f32s[1], magnitude=f32s[2])

    def sobel_mag():
        cv2.Sobel(img, cv2.CV_32F, 1, 0, dst=f32s[0], ksize=3)
        cv2.Sobel(img, cv2.CV_32F, 0, 1, dst=f32s[1], ksize=3)
        return cv2.magnitude(f32s[0], f32s[1], magnitude=f32s[2])

    def prewitt_mag():
        cv2.filter2D(img, cv2.CV_32F, prewitt_x, dst=f32s[0])
        cv2.filter2D(img, cv2.CV_32F, prewitt_x.T, dst=f32s[1])
        return cv2.magnitude(f32s[0], f32s[1], magnitude=f32s[2])

    def roberts_mag():
        cv2.filter2D(img, cv2.CV_32F, roberts_x, dst=f32s[0])
        cv2.filter2D(img, cv2.CV_32F, roberts_y, dst=f32s[1])
        return cv2.magnitude(f32s[0], f32s[1], magnitude=f32s[2])

    def log_response():
        cv2.GaussianBlur(f32, (0, 0), log_sigma, dst=f32s[0])
        return cv2.Laplacian(f32s[0], cv2.CV_32F, dst=f32s[1], ksize=1)

    def canny_blur():
        cv2.GaussianBlur(img, (0, 0), canny_sigma, dst=blurred_u8)
        return cv2.Canny(blurred_u8, 50, 150, edges=u8, L2gradient=True)

    return {
        "cv-sobel-dxdy": ("OpenCV Sobel dx+dy (CV_16S)", sobel_dxdy),
        "cv-sobel-mag16": ("OpenCV Sobel dx+dy (CV_16S) → f32 + magnitude", sobel_mag16),
        "cv-sobel-mag": ("OpenCV Sobel dx+dy (CV_32F) + magnitude", sobel_mag),
        "cv-prewitt-mag": ("OpenCV filter2D Prewitt dx+dy + magnitude", prewitt_mag),
        "cv-roberts-mag": ("OpenCV filter2D Roberts + magnitude", roberts_mag),
        "cv-canny": ("OpenCV Canny 50/150 (no pre-blur)", lambda: cv2.Canny(img, 50, 150, edges=u8)),
        "cv-canny-blur": (f"OpenCV GaussianBlur σ={canny_sigma} + Canny 50/150 L2", canny_blur),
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


# The goal rows of issue 11, timed on several photographs (ours, peer).
GOAL_PAIRS = [
    ("wavelet", "cv-sobel-mag"),
    ("wavelet-binary", "cv-canny"),
    ("canny", "cv-canny"),
    ("log", "cv-log"),
]


def run_images(exe, folder, count, size, repeat, warmup, tmp, log_sigma, canny_sigma, clock):
    """The goal rows on the first `count` photographs of `folder` (sorted by name), each
    converted to grey and resized to `size` (OpenCV INTER_AREA), ours with `bench edges
    --image`, OpenCV on the same file. Returns the Markdown table."""
    w, h = (int(v) for v in size.split("x"))
    files = sorted(f for f in os.listdir(folder) if f.lower().endswith((".jpg", ".png")))[:count]
    if not files:
        sys.exit(f"peers.py: no .jpg or .png images in {folder}")
    only = ",".join(sorted({a for a, _ in GOAL_PAIRS}))
    lines = [
        f"#### {len(files)} photographs of {folder}, grey, resized to {size}, one thread "
        f"(median ms, ours / peer)",
        "",
        "| image | " + " | ".join(f"`{a}` / {b}" for a, b in GOAL_PAIRS) + " |",
        "| --- |" + " ---: |" * len(GOAL_PAIRS),
    ]
    ratios = {pair: [] for pair in GOAL_PAIRS}
    for name in files:
        grey = cv2.imread(os.path.join(folder, name), cv2.IMREAD_GRAYSCALE)
        if grey is None:
            sys.exit(f"peers.py: cannot read {os.path.join(folder, name)}")
        png = os.path.join(tmp, f"photo-{name}.png")
        cv2.imwrite(png, cv2.resize(grey, (w, h), interpolation=cv2.INTER_AREA))
        cmd = [exe, "bench", "edges", "--image", png, "--repeat", str(repeat), "--json", "--clock", clock,
               "--only", only]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            sys.exit(f"peers.py: {' '.join(cmd)} failed: {proc.stderr.strip() or proc.stdout.strip()}")
        ours = {row["name"]: row for row in json.loads(proc.stdout)}
        img = cv2.imread(png, cv2.IMREAD_GRAYSCALE)
        cases = opencv_cases(img, log_sigma, canny_sigma)
        peers = {b: timed(cases[b][1], repeat, warmup, clock) for b in {b for _, b in GOAL_PAIRS}}
        cells = []
        for a, b in GOAL_PAIRS:
            r = ours[a]["median_ms"] / peers[b]["median_ms"]
            ratios[(a, b)].append(r)
            cells.append(f"{fmt(ours[a]['median_ms'])} / {fmt(peers[b]['median_ms'])} = {r:.2f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("| ratio range | " + " | ".join(
        f"{min(ratios[p]):.2f}-{max(ratios[p]):.2f}" for p in GOAL_PAIRS) + " |")
    return "\n".join(lines)


def run_match(exe, sizes, dims, top, queries, clock):
    """`wavegate bench match` beside FAISS IndexFlatIP (exact inner-product scan, one
    thread) at the same gallery sizes: random unit templates (ours from the binary's fixed
    seed, FAISS's from NumPy's; a flat scan's time does not depend on the values), top
    `top`, each query timed alone. Returns the Markdown table."""
    try:
        import faiss
    except ImportError as e:  # pragma: no cover - set-up problem
        sys.exit(f"peers.py: {e}; run: pip install faiss-cpu (or pass --match '')")
    faiss.omp_set_num_threads(1)
    cmd = [exe, "bench", "match", "--json", "--templates", ",".join(map(str, sizes)), "--dims", str(dims),
           "--top", str(top), "--queries", str(queries), "--clock", clock]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"peers.py: {' '.join(cmd)} failed: {proc.stderr.strip() or proc.stdout.strip()}")
    ours = {(r["name"], r["templates"]): r for r in json.loads(proc.stdout)}
    rng = np.random.default_rng(39)
    lines = [
        f"#### 1:N search, top {top} of {dims}-dimensional unit templates, one thread "
        f"(median ms per query; min-max in brackets)",
        "",
        "| templates | wavegate scan | wavegate tree | FAISS IndexFlatIP | scan / FAISS (median) | scan / FAISS (min) |",
        "| ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for n in sizes:
        xb = rng.uniform(-1, 1, size=(n, dims)).astype(np.float32)
        xb /= np.linalg.norm(xb, axis=1, keepdims=True)
        index = faiss.IndexFlatIP(dims)
        index.add(xb)
        del xb
        xq = rng.uniform(-1, 1, size=(queries + 3, dims)).astype(np.float32)
        xq /= np.linalg.norm(xq, axis=1, keepdims=True)
        now = CLOCKS[clock]
        for i in range(3):
            index.search(xq[i:i + 1], top)
        ms = []
        for i in range(3, queries + 3):
            q = xq[i:i + 1]
            t0 = now()
            index.search(q, top)
            ms.append((now() - t0) * 1e3)
        peer = {"median_ms": statistics.median(ms), "min_ms": min(ms), "max_ms": max(ms)}
        del index
        cell = lambda r: f"{fmt(r['median_ms'])} ({fmt(r['min_ms'])}-{fmt(r['max_ms'])})" if r else "—"
        scan, tree = ours.get(("scan", n)), ours.get(("tree", n))
        ratio = scan["median_ms"] / peer["median_ms"] if scan else float("nan")
        ratio_min = scan["min_ms"] / peer["min_ms"] if scan and peer["min_ms"] > 0 else float("nan")
        lines.append(f"| {n} | {cell(scan)} | {cell(tree)} | {cell(peer)} | {ratio:.2f} | {ratio_min:.2f} |")
    lines.append("")
    lines.append(f"(FAISS {faiss.__version__})")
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
    ap.add_argument("--photos", default=os.path.join(ROOT, "..", "shared", "data", "bsds500", "images", "val"),
                    help="folder of photographs for the per-image goal table ('' to skip)")
    ap.add_argument("--photos-count", type=int, default=5, help="how many of them (first by name)")
    ap.add_argument("--photos-size", default="640x480", help="size they are resized to")
    ap.add_argument("--match", default="1000,10000,100000,1000000",
                    help="gallery sizes of the 1:N table against FAISS ('' to skip)")
    ap.add_argument("--match-dims", type=int, default=39, help="template length of the 1:N table")
    ap.add_argument("--match-top", type=int, default=5, help="nearest templates per 1:N query")
    ap.add_argument("--match-queries", type=int, default=100, help="timed 1:N queries per size")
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
        for size in filter(None, (s.strip() for s in args.sizes.split(","))):
            ours, peers = run_size(
                args.wavegate, size.strip(), args.repeat, args.warmup, tmp, args.log_sigma, args.canny_sigma,
                args.clock,
            )
            print(markdown(size.strip(), ours, peers))
            print()
            raw[size] = {"wavegate": ours, "peers": {k: v[1] | {"label": v[0]} for k, v in peers.items()}}
        if args.photos:
            if not os.path.isdir(args.photos):
                sys.exit(f"peers.py: {args.photos} is not a folder of photographs (pass --photos '' to skip)")
            print(run_images(args.wavegate, args.photos, args.photos_count, args.photos_size, args.repeat,
                             args.warmup, tmp, args.log_sigma, args.canny_sigma, args.clock))
            print()
    if args.match:
        sizes = [int(n) for n in args.match.split(",")]
        print(run_match(args.wavegate, sizes, args.match_dims, args.match_top, args.match_queries, args.clock))
        print()
    if args.json:
        print(json.dumps(raw, indent=1))


# ---------------------------------------------------------------------------------------------
# `peers.py robot`: the exact distance transform against OpenCV and scipy (self-contained).
# ---------------------------------------------------------------------------------------------

ROBOT_DOC = """Times `wavegate bench robot` (exact EDT with feature transform, `edt-squared` without it,
the whole obstacle step)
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
    ("edt-squared", "cv-precise"),
    ("edt-squared", "cv-mask5"),
    ("edt-squared", "scipy-edt"),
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
