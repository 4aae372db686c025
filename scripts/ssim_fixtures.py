#!/usr/bin/env python3
"""Writes tests/data/ssim/fixtures.json: scikit-image SSIM and PSNR of small 8-bit image pairs.

Run from the repository root:
    pip install scikit-image numpy pillow && python3 scripts/ssim_fixtures.py
Reads two committed Foreman crops (tests/data/foreman/) for the real-image cases; the other
cases are drawn from a seeded generator. CI only reads the JSON, it never runs this script.
"""
import json
import os

import numpy as np
from PIL import Image
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

rng = np.random.default_rng(20261215)
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def foreman(n):
    path = os.path.join(ROOT, "tests", "data", "foreman", "frame_%03d.png" % n)
    return np.asarray(Image.open(path).convert("L"), dtype=np.uint8)


def noisy(a, sigma):
    return np.clip(np.rint(a + rng.normal(0, sigma, a.shape)), 0, 255).astype(np.uint8)


cases = []


def case(name, a, b):
    a = np.asarray(a, dtype=np.uint8)
    b = np.asarray(b, dtype=np.uint8)
    assert a.shape == b.shape
    s = structural_similarity(a, b, data_range=255)
    p = peak_signal_noise_ratio(a, b, data_range=255)
    cases.append({
        "name": name,
        "width": int(a.shape[1]),
        "height": int(a.shape[0]),
        "a": a.ravel().tolist(),
        "b": b.ravel().tolist(),
        "ssim": float(s),
        "psnr": float(p),
    })


r7 = rng.integers(0, 256, (7, 7))
case("random 7x7 vs random", r7, rng.integers(0, 256, (7, 7)))
r = rng.integers(0, 256, (9, 13))
case("random 13x9 vs noisy copy", r, noisy(r, 12))
g = np.add.outer(np.arange(20) * 6, np.arange(17) * 4) % 256
case("gradient 17x20 vs noisy copy", g, noisy(g, 5))
flat = np.full((10, 11), 128)
case("flat 11x10 vs flat offset", flat, flat + 3)
f0, f1 = foreman(0)[16:64, 32:96], foreman(1)[16:64, 32:96]
case("foreman crop frame 0 vs 1", f0, f1)
case("foreman crop vs shifted by 2 px", f0[:, 2:], f0[:, :-2])
case("foreman crop vs saturated noise", f0, noisy(f0, 40))

out = os.path.join(ROOT, "tests", "data", "ssim", "fixtures.json")
with open(out, "w") as fh:
    json.dump({"skimage": __import__("skimage").__version__, "cases": cases}, fh)
    fh.write("\n")
print("wrote", out, len(cases), "cases")
