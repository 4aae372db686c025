#!/usr/bin/env python3
"""Write tests/data/images/yale02_orientation6.jpg: a face frame stored on its side with EXIF
orientation 6 ("rotate 90 degrees clockwise to display"), as a phone held upright writes it.

The upright frame is tests/data/faces/yale/subject02.normal.png (320x243); the stored pixels
are that frame turned 90 degrees counter-clockwise (243x320), so a reader that applies the
orientation gets the upright 320x243 frame back and one that ignores it gets a sideways face.
Usage: python3 scripts/exif_orientation_fixture.py
"""
from PIL import Image

upright = Image.open("tests/data/faces/yale/subject02.normal.png").convert("L")
stored = upright.transpose(Image.Transpose.ROTATE_90)  # counter-clockwise
exif = Image.Exif()
exif[0x0112] = 6  # Orientation
stored.save("tests/data/images/yale02_orientation6.jpg", quality=92, exif=exif.tobytes())
