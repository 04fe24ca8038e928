#!/usr/bin/env bash
# `make docs`: builds the C API reference with Doxygen into build/docs/api and checks the docs.
# Fails (exit 1) when Doxygen prints any warning, when a relative link in docs/*.md or README.md
# points at a file that does not exist, or when the guide's example (docs/examples/*.c) does not
# compile warning-free as C99 against the built library or does not run successfully, or when the
# layer table of docs/architecture.md differs from the CMake targets (scripts/check-architecture.sh).
# Works on a clean clone: configures and builds the shared library into $BUILD if it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
JOBS=${JOBS:-2}
DOCS_OUT=build/docs   # fixed in docs/Doxyfile (OUTPUT_DIRECTORY, WARN_LOGFILE)
CC=${CC:-cc}

fail() { echo "build-docs: $*" >&2; exit 1; }

# 1) The reference. The warning log is written by Doxygen itself (WARN_LOGFILE).
command -v doxygen >/dev/null || fail "doxygen is not installed (scripts/install-deps.sh installs it)"
rm -rf "$DOCS_OUT/api"
mkdir -p "$DOCS_OUT"
: > "$DOCS_OUT/doxygen-warnings.log"
doxygen docs/Doxyfile
if [ -s "$DOCS_OUT/doxygen-warnings.log" ]; then
  cat "$DOCS_OUT/doxygen-warnings.log" >&2
  fail "doxygen printed $(wc -l < "$DOCS_OUT/doxygen-warnings.log") warning line(s); fix the header doc comments"
fi
[ -f "$DOCS_OUT/api/html/index.html" ] || fail "doxygen wrote no $DOCS_OUT/api/html/index.html"
echo "build-docs: reference in $DOCS_OUT/api/html/index.html, no warnings"

# 2) Relative links of the markdown pages (http(s) links and pure #anchors are not checked).
broken=0
for page in README.md docs/*.md; do
  [ -f "$page" ] || continue
  dir=$(dirname "$page")
  while IFS= read -r target; do
    target=${target%%#*}
    [ -n "$target" ] || continue
    case "$target" in http://*|https://*|mailto:*) continue ;; esac
    if [ ! -e "$dir/$target" ]; then
      echo "build-docs: $page links to $target, which does not exist" >&2
      broken=1
    fi
  done < <(grep -o '\](\([^)]*\))' "$page" | sed 's/^\](//; s/)$//; s/ .*//')
done
[ "$broken" -eq 0 ] || fail "broken links in the docs"
echo "build-docs: every relative link in README.md and docs/*.md resolves"

# 3) Every limit of sdk/src/core/limits.hpp is in the limits table (docs/limits.md).
missing=0
for name in $(sed -n 's/^inline constexpr [a-z_0-9]* \(k[A-Za-z0-9]*\) =.*/\1/p' sdk/src/core/limits.hpp); do
  grep -q "\`$name\`" docs/limits.md || { echo "build-docs: $name (sdk/src/core/limits.hpp) is not in docs/limits.md" >&2; missing=1; }
done
[ "$missing" -eq 0 ] || fail "docs/limits.md is out of step with sdk/src/core/limits.hpp"
echo "build-docs: docs/limits.md lists every constant of sdk/src/core/limits.hpp"

# 4) The guide's examples, compiled and run against the built library.
if [ ! -e "$BUILD/lib/libcomocap.so" ]; then
  echo "build-docs: $BUILD/lib/libcomocap.so is missing; building it"
  if [ ! -f "$BUILD/CMakeCache.txt" ]; then
    cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release > "$BUILD.configure.log" 2>&1 ||
      { cat "$BUILD.configure.log" >&2; fail "cmake configure failed"; }
  fi
  cmake --build "$BUILD" -j "$JOBS" --target comocap
fi
mkdir -p "$DOCS_OUT/examples"
for example in docs/examples/*.c; do
  name=$(basename "$example" .c)
  "$CC" -std=c99 -Wall -Wextra -Wpedantic -Werror -Isdk/include "$example" \
    -L"$BUILD/lib" -lcomocap -Wl,-rpath,"$PWD/$BUILD/lib" -lm -o "$DOCS_OUT/examples/$name" ||
    fail "$example does not compile"
  "$DOCS_OUT/examples/$name" || fail "$example failed when run (exit $?)"
  echo "build-docs: $example compiled and ran"
done
# 5) The layer table of docs/architecture.md against the CMake targets of $BUILD.
scripts/check-architecture.sh "$BUILD" || fail "docs/architecture.md is out of step with CMakeLists.txt"
echo "build-docs: done"
