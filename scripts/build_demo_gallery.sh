#!/bin/sh
# Rebuilds the bundled demo gallery in gallery/ with the real enrolment command:
# AT&T subjects s1-s20, images 1-5 each, cropped mode, signed with the demo key
# WAVEGATE_KEY=wavegate-demo-key-not-a-secret-0123456789 (demo only: anyone can re-sign this gallery).
#
# Usage: scripts/build_demo_gallery.sh [ATT_FACES_DIR]
# (WAVEGATE_BIN=path/to/wavegate uses that binary instead of building the release one.)
set -eu
cd "$(dirname "$0")/.."
att=${1:-}
if [ -z "$att" ]; then
    for d in ../shared/data/att_faces /work/shared/data/att_faces; do
        if [ -d "$d/s1" ]; then att=$d; break; fi
    done
fi
if [ -z "$att" ] || [ ! -d "$att/s1" ]; then
    echo "build_demo_gallery: AT&T faces not found; pass the att_faces directory" >&2
    exit 2
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for s in $(seq 1 20); do
    mkdir "$tmp/s$s"
    for i in 1 2 3 4 5; do
        cp "$att/s$s/$i.pgm" "$tmp/s$s/$i.pgm"
    done
done
rm -rf gallery/versions gallery/CURRENT gallery/LOCK gallery/audit.log
bin=${WAVEGATE_BIN:-}
if [ -z "$bin" ]; then
    cargo build --release --quiet
    bin=./target/release/wavegate
fi
WAVEGATE_STATE="$tmp/state.json" WAVEGATE_KEY=wavegate-demo-key-not-a-secret-0123456789 "$bin" enroll --cropped \
    --gallery gallery --from-dir "$tmp" --fmr 1e-3 \
    --key-hint "the bundled demo gallery is signed with WAVEGATE_KEY=wavegate-demo-key-not-a-secret-0123456789 (demo only, not a secret)"
rm -f gallery/LOCK
WAVEGATE_STATE="$tmp/state.json" WAVEGATE_KEY=wavegate-demo-key-not-a-secret-0123456789 "$bin" gallery check --gallery gallery
