#!/bin/sh
# Re-baselines the renderer's golden images (tests/golden/*.png) in two steps, so that no golden is
# replaced without a look at the difference:
#   scripts/rebaseline-golden.sh                 renders every golden scene with
#       COMOCAP_REBASELINE_GOLDEN=1: for each it writes <build>/golden-candidates/NAME.png, a
#       review image NAME.review.png (golden | new | 4x difference) and NAME.txt (pixels over the
#       tolerance), and prints them. tests/golden/ is not touched.
#   scripts/rebaseline-golden.sh --accept NAME [NAME...]   after looking at NAME.review.png:
#       copies those candidates over their goldens, then runs the golden tests normally.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
candidates="$build/golden-candidates"
tests="test_render_golden test_render_avatar_render"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
if [ "${1:-}" = "--accept" ]; then
  shift
  [ $# -gt 0 ] || { echo "rebaseline-golden: --accept needs the names of reviewed candidates" >&2; exit 2; }
  for name in "$@"; do
    for f in "$name.png" "$name.review.png" "$name.txt"; do
      [ -f "$candidates/$f" ] || { echo "rebaseline-golden: $candidates/$f is missing: run the script without --accept first and review it" >&2; exit 2; }
    done
    echo "accepting $name: $(cat "$candidates/$name.txt")"
    cp "$candidates/$name.png" "$root/tests/golden/$name.png"
  done
  cmake --build "$build" -j2 --target $tests
  for t in $tests; do "$build/bin/$t"; done
  git -C "$root" status --short tests/golden
  exit 0
fi
cmake --build "$build" -j2 --target $tests
rm -rf "$candidates"
for t in $tests; do
  COMOCAP_REBASELINE_GOLDEN=1 "$build/bin/$t" --gtest_filter='Golden.*:*.Golden*'
done
echo "rebaseline-golden: candidates in $candidates (tests/golden/ unchanged):"
for f in "$candidates"/*.txt; do echo "  $(basename "$f" .txt): $(cat "$f")"; done
echo "look at each NAME.review.png, then: scripts/rebaseline-golden.sh --accept NAME ..."
