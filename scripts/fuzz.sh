#!/usr/bin/env bash
# Builds the libFuzzer targets with clang and runs each for a bounded time on its corpus.
#   scripts/fuzz.sh [SECONDS_PER_TARGET]   (default 30)
# New interesting inputs go to build-fuzz/corpus/<name>/; crashes to build-fuzz/crashes/<name>/
# and make the script fail. Copy the ones worth keeping into tests/fuzz/corpus/<name>/.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-30}
scripts/install-deps.sh
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
  -DCMAKE_CXX_COMPILER=clang++ -DCOMOCAP_FUZZ=ON -DCOMOCAP_BUILD_TESTS=OFF \
  -DCOMOCAP_BUILD_RENDER=OFF > build-fuzz.configure.log 2>&1 || { cat build-fuzz.configure.log; exit 1; }
targets=$(cd tests/fuzz && ls fuzz_*.cpp 2>/dev/null | sed 's/\.cpp$//' || true)
[ -n "$targets" ] || { echo "fuzz: no targets"; exit 0; }
cmake --build build-fuzz -j "$(nproc)" --target $targets
for t in $targets; do
  name=${t#fuzz_}
  mkdir -p "build-fuzz/corpus/$name" "build-fuzz/crashes/$name" "tests/fuzz/corpus/$name"
  # The structure-aware glTF mutator grows parent chains (to ~25,000 nodes) and nesting (to 100,000
  # levels): room for it. 4 MiB reaches kMaxGltfNodes too, at a third of the executions a second.
  max_len=()
  [ "$name" = gltf_structure ] && max_len=(-max_len=1048576)
  echo "fuzz: $t for ${SECONDS_PER_TARGET}s"
  "build-fuzz/bin/$t" "${max_len[@]}" -max_total_time="$SECONDS_PER_TARGET" -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="build-fuzz/crashes/$name/" -print_final_stats=1 \
    "build-fuzz/corpus/$name" "tests/fuzz/corpus/$name" 2>&1 | tail -n 12
done
echo "fuzz: all targets ran without a crash"
