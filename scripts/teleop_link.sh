#!/usr/bin/env bash
# Measures the teleop link on loopback: Foreman CIF luma at 30 fps through the lossy relay
# (mean burst 3 packets, fixed seed), viewer with best-of concealment from the wavelet
# predictor and, for the same losses (same seed, same packets), the repeat baseline
# (--fill temporal --conceal repeat).
# Usage: scripts/teleop_link.sh [BIN] [OUT_DIR]   (one JSON line per run on stdout)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release/wavegate}
OUT=${2:-/tmp/teleop_link}
DATA=../shared/data/video_sequences/foreman_cif_y
[ -d "$DATA" ] || { echo "Foreman frames expected in $DATA" >&2; exit 1; }
mkdir -p "$OUT"
RELAY_PORT=${RELAY_PORT:-25004}
VIEW_PORT=${VIEW_PORT:-25006}
for interleave in "--interleave" ""; do
  for loss in 0 5 10 20; do
    for fill in best temporal; do
      tag="loss${loss}_${fill}${interleave:+_il}"
      rm -rf "${OUT:?}/$tag"
      conceal=wavelet
      if [ "$fill" = temporal ]; then conceal=repeat; fi
      out_args=()
      if [ "$loss" = 20 ]; then out_args=(--out "$OUT/$tag"); fi
      "$BIN" teleop view --listen 127.0.0.1:$VIEW_PORT --deadline 100 --frames 300 \
        --idle 3000 --truth "$DATA" --fill "$fill" --conceal "$conceal" --json "${out_args[@]}" >"$OUT/$tag.view.json" &
      view=$!
      "$BIN" teleop relay --listen 127.0.0.1:$RELAY_PORT --to 127.0.0.1:$VIEW_PORT \
        --loss "$loss%" --burst 3 --delay 20 --jitter 5 --seed 9 --idle 2000 --json \
        >"$OUT/$tag.relay.json" &
      relay=$!
      sleep 0.5
      "$BIN" teleop send --dir "$DATA" --to 127.0.0.1:$RELAY_PORT --fps 30 $interleave --json \
        >"$OUT/$tag.send.json"
      wait "$view" "$relay"
      echo "{\"run\":\"$tag\",\"view\":$(cat "$OUT/$tag.view.json"),\"relay\":$(cat "$OUT/$tag.relay.json")}"
    done
  done
done
