#!/usr/bin/env python3
"""Write the committed seed corpus under fuzz/corpus/ (run from the repository root).

    python3 scripts/fuzz_seeds.py target/debug/wavegate

- gallery_load: a real two-person cropped-mode gallery enrolled by the wavegate binary from
  two images each of s1 and s2 in tests/data/faces/att (signed with the fuzz key), packed in the archive layout of
  fuzz/src/lib.rs: signed, with its stored TAG, with its own CURRENT, and one-file variants.
- image_decode: small images in every format we read (Pillow), and the EXIF fixture.
- face_pipeline: width and height bytes then pixels: an AT&T face at 46x56, and a flat one.
"""
import io
import os
import shutil
import struct
import subprocess
import sys
import tempfile

from PIL import Image

FUZZ_KEY = "wavegate-fuzz-key-0123456789abcd"  # fuzz/src/lib.rs FUZZ_KEY
SIGN, OWN_CURRENT = 1, 2
MANIFEST, THRESHOLDS, MODEL, TEMPLATES, TAG, CURRENT = range(6)


def crops(i):
    return 6 + 8 * i  # selector of crops/s<i>.crops


def pack(flags, files):
    out = bytearray([flags])
    for selector, data in files:
        out += bytes([selector]) + struct.pack("<I", len(data)) + data
    return bytes(out)


def write(path, data):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data)


def gallery_seeds(wavegate, out):
    with tempfile.TemporaryDirectory() as tmp:
        faces = os.path.join(tmp, "faces")  # two people, two images each: small seeds
        for person in ("s1", "s2"):
            os.makedirs(os.path.join(faces, person))
            for shot in ("1.pgm", "2.pgm"):
                shutil.copy(f"tests/data/faces/att/{person}/{shot}", os.path.join(faces, person))
        g = os.path.join(tmp, "g")
        env = dict(os.environ, WAVEGATE_KEY=FUZZ_KEY)
        subprocess.run([wavegate, "enroll", "--cropped", "--gallery", g, "--from-dir", faces], check=True, env=env, stdout=subprocess.DEVNULL)
        v = os.path.join(g, "versions", "v1")
        read = lambda name: open(os.path.join(v, name), "rb").read()
        files = [(MANIFEST, read("manifest.json")), (THRESHOLDS, read("thresholds.json")),
                 (MODEL, read("model.bin")), (TEMPLATES, read("templates.bin"))]
        files += [(crops(i), read(f"crops/s{i}.crops")) for i in (1, 2)]
        write(f"{out}/signed_gallery", pack(SIGN, files))
        write(f"{out}/stored_tag", pack(0, files + [(TAG, read("TAG"))]))
        write(f"{out}/own_current", pack(SIGN | OWN_CURRENT, files + [(CURRENT, b"v1\n")]))
        write(f"{out}/manifest_only", pack(SIGN, files[:1]))
        write(f"{out}/no_model", pack(SIGN, files[:2] + files[3:]))
        print("gallery seed:", ", ".join(f"{n} {len(d)} B" for n, d in
                                          zip(["manifest", "thresholds", "model", "templates"], [f[1] for f in files])))


def image_seeds(out):
    grey = Image.frombytes("L", (13, 7), bytes((x * 7 + y * 13) % 256 for y in range(7) for x in range(13)))
    for name, fmt in [("grey.png", "PNG"), ("grey.jpg", "JPEG"), ("grey.bmp", "BMP"),
                      ("grey.gif", "GIF"), ("grey.tiff", "TIFF"), ("grey.pgm", "PPM")]:
        b = io.BytesIO()
        grey.save(b, fmt)
        write(f"{out}/{name}", b.getvalue())
    b = io.BytesIO()
    Image.merge("RGB", [grey, grey.transpose(Image.Transpose.FLIP_LEFT_RIGHT), grey]).save(b, "PNG")
    write(f"{out}/rgb.png", b.getvalue())
    write(f"{out}/ascii.pgm", b"P2\n# c\n3 2\n255\n0 1 2\n3 4 5\n")
    write(f"{out}/deep.pgm", b"P5\n2 1\n65535\n\x01\x02\x03\x04")
    shutil.copy("tests/data/images/yale02_orientation6.jpg", f"{out}/exif6.jpg")


def face_seeds(out):
    face = Image.open("tests/data/faces/att/s1/1.pgm").convert("L").resize((46, 56), Image.BILINEAR)
    write(f"{out}/att_face_46x56", bytes([45, 55]) + face.tobytes())
    write(f"{out}/flat_8x8", bytes([7, 7, 128]))


def main():
    wavegate = sys.argv[1] if len(sys.argv) > 1 else "target/debug/wavegate"
    gallery_seeds(wavegate, "fuzz/corpus/gallery_load")
    image_seeds("fuzz/corpus/image_decode")
    face_seeds("fuzz/corpus/face_pipeline")


if __name__ == "__main__":
    main()
