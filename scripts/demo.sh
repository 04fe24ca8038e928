#!/usr/bin/env bash
# The main job of `make demo`: the filter demo on a synthetic two-person scene (until the
# handshake sample lands, this is what the demo shows).
set -euo pipefail
BUILD=${1:-build}
"$BUILD/bin/comocap" demo
