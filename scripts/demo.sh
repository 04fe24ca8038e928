#!/usr/bin/env bash
# The main job of `make demo`: the handshake sample (samples/handshake) headless on the whole CMU
# handshake, comocap and env-only side by side, then the filter demo of `comocap demo`.
set -euo pipefail
BUILD=${1:-build}
OUT=${OUT:-out/handshake}
mkdir -p "$(dirname "$OUT")"
"$BUILD/bin/handshake" --side-by-side --every 2 --out "$OUT"
echo "demo: frames $OUT/frame_*.png, contact sheet $OUT/contact_sheet.png, summary $OUT/summary.txt"
"$BUILD/bin/comocap" demo
