#!/usr/bin/env python3
"""Peer for the face-detection scenes: OpenCV's Haar cascade on tests/data/scenes/, with the
same matching as tests/it/scenes.rs (greedy by confidence, IoU >= 0.3 with truth.csv), and
the thread CPU time per 640x480 scene (one thread: cv2.setNumThreads(1)).

    pip install --target /tmp/cv4 "opencv-python-headless<5"
    PYTHONPATH=/tmp/cv4 python3 benches/scene_peers.py [../shared/data/opencv_haarcascade/haarcascade_frontalface_default.xml]
"""
import csv
import collections
import sys
import time

import cv2  # OpenCV 4.x: OpenCV 5 no longer ships the Haar CascadeClassifier

cv2.setNumThreads(1)
cascade_path = sys.argv[1] if len(sys.argv) > 1 else \
    "../shared/data/opencv_haarcascade/haarcascade_frontalface_default.xml"
cascade = cv2.CascadeClassifier(cascade_path)
truth = collections.defaultdict(list)
for r in csv.DictReader(open("tests/data/scenes/truth.csv")):
    truth[r["file"]].append((int(r["x"]), int(r["y"]), int(r["side"])))


def iou(a, g):
    ax, ay, aw, ah = a
    gx, gy, gs = g
    ix = max(0, min(ax + aw, gx + gs) - max(ax, gx))
    iy = max(0, min(ay + ah, gy + gs) - max(ay, gy))
    i = ix * iy
    return i / (aw * ah + gs * gs - i)


for neighbours in (3, 5, 8):
    tp = fp = n = 0
    times = []
    for f, gts in sorted(truth.items()):
        img = cv2.imread("tests/data/scenes/" + f, cv2.IMREAD_GRAYSCALE)
        best = None
        for _ in range(3):
            t0 = time.thread_time()
            rects, _, weights = cascade.detectMultiScale3(img, scaleFactor=1.1, minNeighbors=neighbours,
                                                          minSize=(24, 24), outputRejectLevels=True)
            dt = time.thread_time() - t0
            best = dt if best is None else min(best, dt)
        times.append(best * 1e3)
        dets = sorted(zip([tuple(r) for r in rects], [float(w) for w in weights]), key=lambda d: -d[1])
        used = set()
        for d, _ in dets:
            cands = [(iou(d, g), k) for k, g in enumerate(gts) if k not in used]
            cands = [c for c in cands if c[0] >= 0.3]
            if cands:
                used.add(max(cands)[1])
                tp += 1
            else:
                fp += 1
        n += len(gts)
    times.sort()
    print(f"haar minNeighbors={neighbours}: recall {tp / n:.3f} ({tp}/{n}), precision "
          f"{tp / max(1, tp + fp):.3f} ({fp} false), median {times[len(times) // 2]:.1f} ms CPU per scene")
