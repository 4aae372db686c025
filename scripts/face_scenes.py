#!/usr/bin/env python3
"""Compose the face-detection test scenes in tests/data/scenes/ (small faces on real scenes).

Each scene is a BSDS500 train photograph without people, turned grey and scaled to 640x480,
with six AT&T (ORL) face images pasted on it at face sizes from 24 to 60 px, blended in with
a feathered ellipse so that the crop's rectangle leaves no edge. `truth.csv` gives, per face,
the square a frontal detector reports for it (side = 0.9 of the crop width, centred 10% of
the crop height below the crop's centre, measured on the bundled detector's boxes).

Usage: python3 scripts/face_scenes.py ../shared/data tests/data/scenes
Fixed seed: the same inputs give the same bytes (Pillow 13, libjpeg-turbo).
"""
import csv
import os
import random
import sys

import numpy as np
from PIL import Image

BACKGROUNDS = ["163062", "353013", "118020", "140055", "12003",
               "113016", "112082", "78019", "71046", "232038"]
FACES_PER_SCENE = 6
SIDE_MIN, SIDE_MAX = 24, 60  # face square side in scene pixels
BOX_OF_CROP = 0.9            # face square side / crop width
BOX_DROP = 0.10              # square centre below the crop centre, in crop heights


def feathered_ellipse(w, h):
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    r = np.sqrt(((xx + 0.5 - w / 2) / (w / 2)) ** 2 + ((yy + 0.5 - h / 2) / (h / 2)) ** 2)
    return np.clip((1.0 - r) / 0.2, 0.0, 1.0)  # 1 inside, fading to 0 over the outer 20%


def main():
    data, out = sys.argv[1], sys.argv[2]
    rng = random.Random(20261215)
    os.makedirs(out, exist_ok=True)
    rows = []
    for n, bg_id in enumerate(BACKGROUNDS, 1):
        bg = Image.open(os.path.join(data, "bsds500/images/train", bg_id + ".jpg")).convert("L")
        bg = bg.resize((721, 481), Image.BICUBIC).crop((40, 0, 680, 480))
        scene = np.asarray(bg, dtype=np.float64).copy()
        placed = []
        while len(placed) < FACES_PER_SCENE:
            side = rng.uniform(SIDE_MIN, SIDE_MAX)
            cw = max(1, round(side / BOX_OF_CROP))
            ch = max(1, round(cw * 112 / 92))
            x, y = rng.randrange(0, 640 - cw), rng.randrange(0, 480 - ch)
            if any(x < px + pw + 8 and px < x + cw + 8 and y < py + ph + 8 and py < y + ch + 8
                   for px, py, pw, ph in placed):
                continue
            subject, shot = rng.randrange(1, 41), rng.randrange(1, 11)
            face = Image.open(os.path.join(data, f"att_faces/s{subject}/{shot}.pgm"))
            face = np.asarray(face.resize((cw, ch), Image.LANCZOS), dtype=np.float64)
            a = feathered_ellipse(cw, ch)
            patch = scene[y:y + ch, x:x + cw]
            scene[y:y + ch, x:x + cw] = a * face + (1 - a) * patch
            placed.append((x, y, cw, ch))
            s = BOX_OF_CROP * cw
            cx, cy = x + cw / 2, y + ch / 2 + BOX_DROP * ch
            rows.append([f"scene{n:02}.jpg", round(cx - s / 2), round(cy - s / 2), round(s),
                         f"s{subject}/{shot}.pgm"])
        Image.fromarray(np.clip(scene + 0.5, 0, 255).astype(np.uint8)).save(
            os.path.join(out, f"scene{n:02}.jpg"), quality=90)
    with open(os.path.join(out, "truth.csv"), "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["file", "x", "y", "side", "att_face"])
        w.writerows(rows)


if __name__ == "__main__":
    main()
