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
flag=
if [ "$check" = 1 ]; then flag=--check; fi
"$root/scripts/paste-doc-tables.sh" $flag "$doc" stress "$build/stress.md" || {
  rc=$?; [ "$rc" = 1 ] && echo "(scripts/update-stress-doc.sh $build writes them)" >&2; exit "$rc"; }
