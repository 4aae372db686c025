#!/usr/bin/env python3
"""Writes a nearly static sequence for `wavegate predict`: one still frame with fresh
sensor-like noise per frame (Gaussian, sigma 2 grey levels, plus a little shot noise).

    python3 benches/make_static_sequence.py STILL.png OUTDIR [--frames 30] [--seed 1]

The static-scene concealment runs use frame 0 of Foreman (shared/data/video_sequences) as the still.
"""
import argparse
import os

import numpy as np
from PIL import Image

ap = argparse.ArgumentParser()
ap.add_argument("still")
ap.add_argument("outdir")
ap.add_argument("--frames", type=int, default=30)
ap.add_argument("--seed", type=int, default=1)
a = ap.parse_args()
rng = np.random.default_rng(a.seed)
still = np.asarray(Image.open(a.still).convert("L"), dtype=np.float64)
os.makedirs(a.outdir, exist_ok=True)
for k in range(a.frames):
    shot = rng.normal(0.0, 1.0, still.shape) * np.sqrt(still / 64.0)
    frame = still + rng.normal(0.0, 2.0, still.shape) + shot
    out = np.clip(np.rint(frame), 0, 255).astype(np.uint8)
    Image.fromarray(out).save(os.path.join(a.outdir, "frame_%03d.png" % k))
print("wrote", a.frames, "frames to", a.outdir)
