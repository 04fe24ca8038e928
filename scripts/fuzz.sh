#!/usr/bin/env bash
# Builds the libFuzzer targets and runs each for a bounded time on its corpus.
#   scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 30)
# The targets live in the instrumented configuration `make sanitize` uses (clang, ASan + UBSan,
# libFuzzer coverage inside the library: build-sanitize/, or $SANITIZE_BUILD), so CI compiles the
# library once for both. New interesting inputs go to <build>/fuzz-corpus/<name>/; crashes to
# <build>/fuzz-crashes/<name>/ and make the script fail. Copy the ones worth keeping into
# tests/fuzz/corpus/<name>/ (the layers' tests replay that corpus).
# The last lines print one summary row per target: executions, coverage (edges), features, corpus
# size and crashes, the figures docs/reliability.md quotes.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-30}
BUILD=${SANITIZE_BUILD:-build-sanitize}
make --no-print-directory sanitize-configure SANITIZE_BUILD="$BUILD"
targets=$(cd tests/fuzz && ls fuzz_*.cpp 2>/dev/null | sed 's/\.cpp$//' || true)
[ -n "$targets" ] || { echo "fuzz: no targets"; exit 0; }
cmake --build "$BUILD" -j "$(nproc)" --target $targets
summary=()
for t in $targets; do
  name=${t#fuzz_}
  corpus="$BUILD/fuzz-corpus/$name"
  crashes="$BUILD/fuzz-crashes/$name"
  seeds="tests/fuzz/corpus/$name"
  mkdir -p "$corpus" "$crashes"
  [ -d "$seeds" ] || seeds=""
  # The structure-aware glTF mutator grows parent chains (to ~25,000 nodes) and nesting (to 100,000
  # levels): room for it. 4 MiB reaches kMaxGltfNodes too, at a third of the executions a second.
  max_len=()
  [ "$name" = gltf_structure ] && max_len=(-max_len=1048576)
  echo "fuzz: $t for ${SECONDS_PER_TARGET}s"
  log="$BUILD/fuzz-$name.log"
  rc=0
  "$BUILD/bin/$t" "${max_len[@]}" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="$crashes/" -print_final_stats=1 "$corpus" $seeds > "$log" 2>&1 || rc=$?
  tail -n 12 "$log"
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -n 1 || true)
  cov=$(echo "$last" | sed -n 's/.*cov: \([0-9]*\).*/\1/p')
  ft=$(echo "$last" | sed -n 's/.*ft: \([0-9]*\).*/\1/p')
  ncorp=$(find "$corpus" -type f | wc -l)
  ncrash=$(find "$crashes" -type f | wc -l)
  summary+=("$(printf '%-22s %6ss %12s execs  cov %6s  ft %7s  corpus %6s  crashes %s' \
    "$name" "$SECONDS_PER_TARGET" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$ncorp" "$ncrash")")
  if [ "$rc" -ne 0 ] || [ "$ncrash" -ne 0 ]; then
    printf '%s\n' "${summary[@]}"
    echo "fuzz: $t failed (exit $rc, $ncrash crash file(s) in $crashes)" >&2
    exit 1
  fi
done
echo "fuzz: summary (clang $(clang --version | sed -n 's/.*version \([0-9.]*\).*/\1/p;q'), $(nproc) cores)"
printf '%s\n' "${summary[@]}"
echo "fuzz: all targets ran without a crash"
