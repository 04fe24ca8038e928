#!/bin/sh
# Runs the documented commands on a build and writes the measured tables of docs/ from their
# JSON: docs/paper-experiments.md (`comocap bench paper`, seed 1, and `--env paper2`), docs/stress.md
# (`comocap bench stress`, via scripts/update-stress-doc.sh) and docs/consistency.md (`comocap bench
# consistency`, via scripts/update-consistency-doc.sh). With --check, writes nothing and fails when
# a table in docs/ differs from its command's output (for docs/consistency.md: the rows of the
# `--quick` cases, which are the full run's rows; scripts/update-consistency-doc.sh --check --full
# compares all of it). Accuracy figures are
# deterministic for a seed on a given build: the docs name the generic Release build
# (`make test` builds it in build/), so the check compares exactly.
#   scripts/update-figures.sh [--check] [BUILD_DIR]
set -eu
check=
if [ "${1:-}" = "--check" ]; then check=--check; shift; fi
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
doc="$root/docs/paper-experiments.md"
"$build/bin/comocap" bench paper --json "$build/paper.json" > "$build/paper.txt"
"$build/bin/comocap" bench paper --json "$build/paper2.json" --env paper2 > "$build/paper2.txt"
python3 "$root/scripts/paper_tables.py" "$build/paper.json" "$build/paper2.json" "$doc" "$build/paper-experiments.md"
if [ -n "$check" ]; then
  if cmp -s "$build/paper-experiments.md" "$doc"; then echo "docs/paper-experiments.md: tables match the run"; else
    diff "$doc" "$build/paper-experiments.md" >&2 || true
    echo "docs/paper-experiments.md: tables differ from the run (scripts/update-figures.sh $build)" >&2; exit 1; fi
else
  mv "$build/paper-experiments.md" "$doc"
  echo "docs/paper-experiments.md: tables written from $build/paper.json"
fi
"$root/scripts/update-stress-doc.sh" $check "$build"
"$root/scripts/update-consistency-doc.sh" $check "$build"
