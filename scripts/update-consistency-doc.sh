#!/bin/sh
# Runs `comocap bench consistency` (the full evaluation set) and writes the tables it derives from
# its JSON into docs/consistency.md, between the "consistency tables" markers. With --check,
# writes nothing, runs only `--quick` (three of the cases, the same seeds, about 15 s) and fails
# unless every results row of that run is a row of the tables in docs/consistency.md: the quick
# cases' rows are the full run's rows (the figures are deterministic for the seeds on a given
# build: use the generic Release build the docs name). `--check --full` compares the whole tables
# with a full run instead (about 2 minutes).
#   scripts/update-consistency-doc.sh [--check [--full]] [BUILD_DIR]
set -eu
check=0
full=0
if [ "${1:-}" = "--check" ]; then check=1; shift; fi
if [ "${1:-}" = "--full" ]; then full=1; shift; fi
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
doc="$root/docs/consistency.md"
if [ "$check" = 1 ] && [ "$full" = 0 ]; then
  "$build/bin/comocap" bench consistency --quick --json "$build/consistency-quick.json" \
    --markdown "$build/consistency-quick.md" > /dev/null
  # The results rows: "| case | method | ..." with a case name of the form motion/per-person/timing.
  grep '^| [a-z0-9-]*/[0-9]*/[a-z-]* | [a-z-]* |' "$build/consistency-quick.md" > "$build/consistency-quick.rows"
  [ -s "$build/consistency-quick.rows" ] || { echo "bench consistency --quick: no results rows" >&2; exit 2; }
  missing=0
  while IFS= read -r row; do
    if ! grep -qxF -- "$row" "$doc"; then echo "not in docs/consistency.md: $row" >&2; missing=1; fi
  done < "$build/consistency-quick.rows"
  if [ "$missing" = 0 ]; then echo "docs/consistency.md: the quick cases' rows match the run"; else
    echo "docs/consistency.md: tables differ from the run (scripts/update-consistency-doc.sh $build)" >&2; exit 1; fi
  exit 0
fi
"$build/bin/comocap" bench consistency --json "$build/consistency.json" --markdown "$build/consistency.md"
flag=
if [ "$check" = 1 ]; then flag=--check; fi
"$root/scripts/paste-doc-tables.sh" $flag "$doc" consistency "$build/consistency.md" || {
  rc=$?; [ "$rc" = 1 ] && echo "(scripts/update-consistency-doc.sh $build writes them)" >&2; exit "$rc"; }
