#!/usr/bin/env python3
"""OpenCV peers of `wavegate predict`: frame t predicted from t-1 and t-2 with the dense flow
from t-1 to t-2 (Farneback, DIS medium, DIS fast), warped by cv2.remap (bilinear, border
replicate): pred(x) = f[t-1](x + flow(x)), where f[t-1](x) ~ f[t-2](x + flow(x)).

    pip install opencv-python-headless scikit-image numpy pillow
    python3 benches/peers_predict.py DIR [--from 2] [--to N]

One OpenCV thread; the time is the thread CPU time of flow + remap, median per frame.
PSNR is scikit-image's (data_range=255); gains are over repeating frame t-1.
"""
import argparse
import glob
import os
import time

import cv2
import numpy as np
from PIL import Image
from skimage.metrics import peak_signal_noise_ratio as psnr

ap = argparse.ArgumentParser()
ap.add_argument("dir")
ap.add_argument("--from", dest="first", type=int, default=2)
ap.add_argument("--to", dest="last", type=int, default=None)
a = ap.parse_args()
cv2.setNumThreads(1)
paths = sorted(p for p in glob.glob(os.path.join(a.dir, "*")) if p.lower().endswith((".png", ".pgm")))
frames = [np.asarray(Image.open(p).convert("L")) for p in paths]
last = len(frames) - 1 if a.last is None else a.last
h, w = frames[0].shape
gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))


def farneback(f1, f2):
    return cv2.calcOpticalFlowFarneback(f1, f2, None, 0.5, 3, 15, 3, 5, 1.2, 0)


def dis(preset):
    d = cv2.DISOpticalFlow_create(preset)
    return lambda f1, f2: d.calc(f1, f2, None)


methods = {
    "farneback": farneback,
    "dis-medium": dis(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM),
    "dis-fast": dis(cv2.DISOPTICAL_FLOW_PRESET_FAST),
}
rep = np.mean([psnr(frames[t], frames[t - 1], data_range=255) for t in range(a.first, last + 1)])
print(f"{last - a.first + 1} target frames ({a.first}..={last}) of {len(frames)} from {a.dir}")
print(f"{'method':<12} {'PSNR dB':>8} {'gain dB':>8} {'ms/frame':>9}")
print(f"{'repeat':<12} {rep:8.2f} {0:+8.2f} {0:9.2f}")
for name, flow in methods.items():
    scores, ms = [], []
    for t in range(a.first, last + 1):
        f1, f2 = frames[t - 1], frames[t - 2]
        start = time.thread_time()
        fl = flow(f1, f2)
        pred = cv2.remap(f1, gx + fl[..., 0], gy + fl[..., 1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)
        ms.append((time.thread_time() - start) * 1e3)
        scores.append(psnr(frames[t], pred, data_range=255))
    m = np.mean(scores)
    print(f"{name:<12} {m:8.2f} {m - rep:+8.2f} {np.median(ms):9.2f}")
