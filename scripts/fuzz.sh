#!/usr/bin/env bash
# Builds the libFuzzer targets with clang and runs each for a bounded time on its corpus.
#   scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 30; FUZZ_JOBS=2 runs two targets at a time)
# The build (build-fuzz/) is the library alone, instrumented with ASan + UBSan and libFuzzer's
# coverage, without the tests or the renderer. New interesting inputs go to
# build-fuzz/fuzz-corpus/<name>/; crashes to build-fuzz/fuzz-crashes/<name>/ and make the script
# fail. Copy the ones worth keeping into tests/fuzz/corpus/<name>/ (the layers' tests replay that
# corpus). The last lines print one summary row per target: executions, coverage (edges),
# features, corpus size and crashes, the figures docs/reliability.md quotes.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-30}
BUILD=build-fuzz
scripts/install-deps.sh
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
  -DCMAKE_CXX_COMPILER=clang++ -DCOMOCAP_FUZZ=ON -DCOMOCAP_BUILD_TESTS=OFF \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
  -DCOMOCAP_BUILD_RENDER=OFF > "$BUILD.configure.log" 2>&1 || { cat "$BUILD.configure.log"; exit 1; }
targets=$(cd tests/fuzz && ls fuzz_*.cpp 2>/dev/null | sed 's/\.cpp$//' || true)
[ -n "$targets" ] || { echo "fuzz: no targets"; exit 0; }
cmake --build "$BUILD" -j "$(nproc)" --target $targets
# One target: runs it, prints the tail of its log and writes its summary row; exit status 1 when
# it crashed (or libFuzzer failed).
run_target() {
  local t=$1 name=${1#fuzz_}
  local corpus="$BUILD/fuzz-corpus/$name" crashes="$BUILD/fuzz-crashes/$name" seeds="tests/fuzz/corpus/$name"
  mkdir -p "$corpus" "$crashes"
  [ -d "$seeds" ] || seeds=""
  # The structure-aware glTF mutator grows parent chains (to ~25,000 nodes) and nesting (to 100,000
  # levels): room for it. 4 MiB reaches kMaxGltfNodes too, at a third of the executions a second.
  local max_len=()
  [ "$name" = gltf_structure ] && max_len=(-max_len=1048576)
  local log="$BUILD/fuzz-$name.log" rc=0
  "$BUILD/bin/$t" "${max_len[@]}" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="$crashes/" -print_final_stats=1 "$corpus" $seeds > "$log" 2>&1 || rc=$?
  echo "fuzz: $t ($SECONDS_PER_TARGET s), last lines:"
  tail -n 12 "$log"
  local execs last cov ft ncorp ncrash
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -n 1 || true)
  cov=$(echo "$last" | sed -n 's/.*cov: \([0-9]*\).*/\1/p')
  ft=$(echo "$last" | sed -n 's/.*ft: \([0-9]*\).*/\1/p')
  ncorp=$(find "$corpus" -type f | wc -l)
  ncrash=$(find "$crashes" -type f | wc -l)
  printf '%-16s %5ss %12s execs  cov %6s  ft %7s  corpus %6s  crashes %s  exit %s\n' \
    "$name" "$SECONDS_PER_TARGET" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$ncorp" "$ncrash" "$rc" > "$BUILD/fuzz-$name.summary"
  [ "$rc" -eq 0 ] && [ "$ncrash" -eq 0 ]
}
# FUZZ_JOBS targets at a time (default 1; 2 on two cores halves a long run's wall time).
JOBS=${FUZZ_JOBS:-1}
failed=0
running=0
for t in $targets; do
  echo "fuzz: starting $t for ${SECONDS_PER_TARGET}s"
  run_target "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$JOBS" ]; then
    wait -n || failed=1
    running=$((running - 1))
  fi
done
while [ "$running" -gt 0 ]; do
  wait -n || failed=1
  running=$((running - 1))
done
echo "fuzz: summary (clang $(clang --version | sed -n 's/.*version \([0-9.]*\).*/\1/p;q'), $(nproc) cores, $JOBS at a time)"
for t in $targets; do cat "$BUILD/fuzz-${t#fuzz_}.summary"; done
if [ "$failed" -ne 0 ]; then
  echo "fuzz: a target crashed or failed: see the rows above and $BUILD/fuzz-crashes/" >&2
  exit 1
fi
echo "fuzz: all targets ran without a crash"
