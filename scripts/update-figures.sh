#!/bin/sh
# Runs the documented commands on a build and writes the measured tables of docs/ from their
# JSON: docs/paper-experiments.md (`comocap bench paper`, its variants, `comocap bench uwb` and its
# options: scripts/paper_tables.py lists the commands), docs/performance.md (`comocap bench filter`
# and `comocap bench schedule`, scripts/perf_tables.py) and docs/stress.md (`comocap bench stress`,
# via scripts/update-stress-doc.sh) and docs/consistency.md (`comocap bench consistency`, via
# scripts/update-consistency-doc.sh: in the check, the rows of its `--quick` cases, which are the
# full run's rows). Accuracy figures are deterministic for a seed on a given build:
# the docs name the generic Release build (`make test` builds it in build/).
#   scripts/update-figures.sh [--check [--full]] [BUILD_DIR]
# Without --check: runs every command and writes the tables, and stores the JSON of the timed and
# the slow runs under docs/data/ (bench filter, bench schedule, bench paper --timing broadcast):
# the tables of those are rendered from the stored JSON, whose machine, date and load they print.
# Run it on an otherwise idle machine: the timings are whatever the machine gave.
# With --check: writes nothing and fails when a table in docs/ differs from what its JSON renders.
# The fast commands are run afresh (two at a time) and their tables compared exactly. The stored
# JSON is rendered as it is, and its deterministic parts (accuracy, agreement with the dense
# baselines, names; never a timing) are compared with a fresh run where that is cheap:
# `bench filter --only paper` for bench filter. With --full, also the stored runs are repeated and
# compared (bench filter in full, bench schedule, bench paper --timing broadcast: several minutes).
set -eu
check=
full=
while :; do
  case "${1:-}" in
    --check) check=--check; shift ;;
    --full) full=1; shift ;;
    *) break ;;
  esac
done
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(cd "$build/bin" && pwd)/comocap
out="$build/figures"
data="$root/docs/data"
mkdir -p "$out" "$data"
rm -f "$out"/*.json "$out/jobs"

# The runs the tables of paper-experiments.md read, and in the check the cheap repeat of bench filter.
python3 "$root/scripts/paper_tables.py" commands > "$out/commands"
stored=
while IFS="$(printf '\t')" read -r name slow args; do
  if [ "$slow" = 1 ]; then
    stored="$stored $name"
    if [ -n "$check" ] && [ -z "$full" ]; then cp "$data/$name.json" "$out/$name.json"; continue; fi
  fi
  echo "$bin $args --json $out/$name.json > $out/$name.txt" >> "$out/jobs"
done < "$out/commands"
if [ -n "$check" ]; then
  echo "$bin bench filter --only paper --json $out/bench-filter-paper.json > $out/bench-filter-paper.txt" >> "$out/jobs"
fi
# bench stress (docs/stress.md) alongside, and the runs above two at a time: every one of these is
# single-threaded and deterministic (no timing is read).
"$root/scripts/update-stress-doc.sh" $check "$build" > "$out/stress.log" 2>&1 &
stress=$!
xargs -P 2 -I CMD sh -c CMD < "$out/jobs" || { echo "update-figures: a command failed (see $out/*.txt)" >&2; exit 1; }
stress_rc=0
wait $stress || stress_rc=$?
cat "$out/stress.log"
consistency_rc=0
"$root/scripts/update-consistency-doc.sh" $check "$build" || consistency_rc=$?

fail=0
compare() {  # compare GENERATED DOC NAME
  if cmp -s "$1" "$2"; then echo "$3: tables match their JSON"; else
    diff "$2" "$1" >&2 || true
    echo "$3: tables differ from their commands' JSON (scripts/update-figures.sh $build)" >&2; fail=1; fi
}
same() {  # same STORED FRESH: the deterministic parts of a stored run against a fresh one
  if python3 "$root/scripts/bench_json.py" same "$1" "$2"; then echo "$1: deterministic parts match a fresh run"; else
    echo "$1: differs from a fresh run (rerun scripts/update-figures.sh $build on an idle machine)" >&2; fail=1; fi
}

# Timed runs, one at a time and alone (nothing else of this script runs meanwhile).
if [ -z "$check" ] || [ -n "$full" ]; then
  "$bin" bench filter --json "$out/bench-filter.json" > "$out/bench-filter.txt"
  "$bin" bench schedule --json "$out/bench-schedule.json" > "$out/bench-schedule.txt"
  stored="$stored bench-filter bench-schedule"
fi
for name in $stored; do
  if [ -z "$check" ]; then
    python3 "$root/scripts/bench_json.py" store "$out/$name.json" "$data/$name.json" "$root"
    echo "docs/data/$name.json: stored from $out/$name.json"
  elif [ -n "$full" ]; then
    same "$data/$name.json" "$out/$name.json"
  fi
done
[ -n "$check" ] && same "$data/bench-filter.json" "$out/bench-filter-paper.json"

for doc in paper-experiments performance; do
  if [ $doc = paper-experiments ]; then
    python3 "$root/scripts/paper_tables.py" render "$out" "$root/docs/$doc.md" "$out/$doc.md"
  else
    python3 "$root/scripts/perf_tables.py" "$data/bench-filter.json" "$data/bench-schedule.json" \
      "$root/docs/$doc.md" "$out/$doc.md"
  fi
  if [ -n "$check" ]; then compare "$out/$doc.md" "$root/docs/$doc.md" "docs/$doc.md"; else
    mv "$out/$doc.md" "$root/docs/$doc.md"
    echo "docs/$doc.md: tables written from the JSON in $out and docs/data"
  fi
done
[ "$fail" = 0 ] && [ "$stress_rc" = 0 ] && [ "$consistency_rc" = 0 ] || exit 1
