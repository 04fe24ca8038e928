#!/bin/sh
# Re-baselines the renderer's golden images (tests/golden/*.png) on purpose: builds the golden test,
# runs it with COMOCAP_REBASELINE_GOLDEN=1 (which writes the goldens instead of comparing), then
# runs it again normally. Review the new images (git diff --stat tests/golden) before committing.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j2 --target test_render_golden
COMOCAP_REBASELINE_GOLDEN=1 "$build/bin/test_render_golden" --gtest_filter='Golden.*'
"$build/bin/test_render_golden"
git -C "$root" status --short tests/golden
