#!/usr/bin/env bash
# Builds the plugin and its threaded tests with ThreadSanitizer in build-tsan/ and runs them:
# one producer ("network") thread feeding a tracker's inbox while the main thread drains,
# advances and reads once a frame (tests labelled tsan); and the tracker's worker threads (each
# user's step on its own worker). Any reported race fails the script.
#   scripts/tsan-test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=build-tsan
JOBS=${JOBS:-2}
scripts/install-deps.sh
# -O1 with line tables (-g1): about two thirds of the compile time of -O2 -g, the same reports.
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOMOCAP_BUILD_RENDER=OFF \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" \
  -DCMAKE_C_FLAGS="-fsanitize=thread -fno-omit-frame-pointer" \
  -DCMAKE_CXX_FLAGS="-fsanitize=thread -fno-omit-frame-pointer" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=thread" -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=thread" \
  > "$BUILD.configure.log" 2>&1 || { cat "$BUILD.configure.log"; exit 1; }
cmake --build "$BUILD" -j "$JOBS" --target comocap_plugin plugin_host test_plugin_inbox_threads test_filter_tracker
# halt_on_error: the first race ends the run with a failure; exitcode makes that explicit.
export TSAN_OPTIONS="halt_on_error=1 exitcode=66 second_deadlock_stack=1 ${TSAN_OPTIONS:-}"
cd "$BUILD" && ctest -L tsan --output-on-failure --timeout 600
bin/test_filter_tracker --gtest_filter='Decoupled.WorkerThreads*'
echo "tsan-test: no data race reported"
