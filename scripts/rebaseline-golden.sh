#!/bin/sh
# Re-baselines the renderer's golden images (tests/golden/*.png) on purpose: builds the golden tests,
# runs them with COMOCAP_REBASELINE_GOLDEN=1 (which writes the goldens instead of comparing), then
# runs them again normally. Review the new images (git diff --stat tests/golden) before committing.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j2 --target test_render_golden test_render_avatar_render
for t in test_render_golden test_render_avatar_render; do
  COMOCAP_REBASELINE_GOLDEN=1 "$build/bin/$t" --gtest_filter='Golden.*:*.Golden*'
  "$build/bin/$t"
done
git -C "$root" status --short tests/golden
