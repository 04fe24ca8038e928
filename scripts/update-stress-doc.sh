#!/bin/sh
# Runs `comocap bench stress` (full set) and writes the tables it derives from its JSON into
# docs/stress.md, between the "stress tables" markers. With --check, writes nothing and fails when
# the tables in docs/stress.md differ from the run's (the figures are deterministic for the seeds
# on a given build: use the generic Release build the docs name).
#   scripts/update-stress-doc.sh [--check] [BUILD_DIR]
set -eu
check=0
if [ "${1:-}" = "--check" ]; then check=1; shift; fi
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
doc="$root/docs/stress.md"
"$build/bin/comocap" bench stress --json "$build/stress.json" --markdown "$build/stress.md"
out="$build/stress-doc.md"
awk -v tables="$build/stress.md" '
  /^<!-- stress tables: begin/ { print; while ((getline line < tables) > 0) print line; skip = 1; next }
  /^<!-- stress tables: end/ { skip = 0 }
  !skip { print }' "$doc" > "$out"
grep -q '^<!-- stress tables: end' "$out" || { echo "$doc: no stress tables markers" >&2; exit 2; }
if [ "$check" = 1 ]; then
  if cmp -s "$out" "$doc"; then echo "docs/stress.md: tables match the run"; else
    diff "$doc" "$out" >&2 || true; echo "docs/stress.md: tables differ from the run (scripts/update-stress-doc.sh $build)" >&2; exit 1; fi
else
  mv "$out" "$doc"
  echo "docs/stress.md: tables written from $build/stress.json"
fi
