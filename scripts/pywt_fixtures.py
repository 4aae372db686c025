#!/usr/bin/env python3
"""Writes tests/data/pywt/fixtures.json: PyWavelets reference coefficients for the wavelet tests.

Run from the repository root:  pip install pywavelets numpy && python3 scripts/pywt_fixtures.py
The inputs are float32 values (so the Rust side sees exactly the same numbers); PyWavelets
computes in float64. CI only reads the JSON, it never runs this script.
"""
import json
import os
import warnings

import numpy as np
import pywt

WAVELETS = {"haar": "haar", "db2": "db2", "cdf53": "bior2.2", "cdf97": "bior4.4"}
MODES = ["symmetric", "periodization"]
rng = np.random.default_rng(20261213)
# wavedec2 warns that level 3 is deep for a 21x30 image; that is the point of the case.
warnings.simplefilter("ignore", UserWarning)


def signal(*shape):
    # Grey-level-like values with a few decimals, exactly representable as float32.
    return (rng.integers(0, 256 * 8, size=shape) / 8.0).astype(np.float32)


def lst(a):
    # Nine significant digits: far below the float32 tolerance the tests use.
    return [float("%.9g" % v) for v in np.asarray(a, dtype=np.float64).ravel()]


def plane(a):
    a = np.asarray(a, dtype=np.float64)
    return {"width": int(a.shape[1]), "height": int(a.shape[0]), "data": lst(a)}


out = {"pywt_version": pywt.__version__, "dwt": [], "dwt2": [], "wavedec2": []}
for name, pw in WAVELETS.items():
    for mode in MODES:
        for n in [1, 2, 3, 4, 5, 7, 8, 11, 16]:
            x = signal(n)
            ca, cd = pywt.dwt(x.astype(np.float64), pw, mode)
            rec = pywt.idwt(ca, cd, pw, mode)[:n]
            out["dwt"].append({"wavelet": name, "mode": mode, "x": lst(x), "ca": lst(ca),
                               "cd": lst(cd), "idwt": lst(rec)})
        for (h, w) in [(1, 3), (5, 7), (8, 8), (9, 12)]:
            x = signal(h, w)
            ca, (ch, cv, cd) = pywt.dwt2(x.astype(np.float64), pw, mode)
            out["dwt2"].append({"wavelet": name, "mode": mode, "x": plane(x), "ca": plane(ca),
                                "ch": plane(ch), "cv": plane(cv), "cd": plane(cd)})
        x = signal(21, 30)
        coeffs = pywt.wavedec2(x.astype(np.float64), pw, mode, level=3)
        out["wavedec2"].append({
            "wavelet": name, "mode": mode, "levels": 3, "x": plane(x),
            "ca": plane(coeffs[0]),
            # Coarsest level first, as PyWavelets lists them.
            "details": [{"ch": plane(c[0]), "cv": plane(c[1]), "cd": plane(c[2])}
                        for c in coeffs[1:]],
        })

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
path = os.path.join(root, "tests", "data", "pywt", "fixtures.json")
with open(path, "w") as f:
    json.dump(out, f, separators=(",", ":"))
print(f"wrote {path} ({os.path.getsize(path)} bytes)")
