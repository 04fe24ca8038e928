#!/bin/sh
# Writes the Markdown file TABLES into DOC between its "<!-- NAME tables: begin" and
# "<!-- NAME tables: end" marker lines (what a bench command's --markdown wrote from its JSON).
# With --check, writes nothing and fails when DOC's tables differ from TABLES. Used by
# scripts/update-stress-doc.sh and scripts/update-consistency-doc.sh.
#   scripts/paste-doc-tables.sh [--check] DOC NAME TABLES
set -eu
check=0
if [ "${1:-}" = "--check" ]; then check=1; shift; fi
doc=$1 name=$2 tables=$3
out="$tables.doc"
rel=docs/$(basename "$doc")
awk -v tables="$tables" -v begin="^<!-- $name tables: begin" -v end="^<!-- $name tables: end" '
  $0 ~ begin { print; while ((getline line < tables) > 0) print line; skip = 1; next }
  $0 ~ end { skip = 0 }
  !skip { print }' "$doc" > "$out"
grep -q "^<!-- $name tables: end" "$out" || { echo "$doc: no $name tables markers" >&2; exit 2; }
if [ "$check" = 1 ]; then
  if cmp -s "$out" "$doc"; then echo "$rel: tables match the run"; else
    diff "$doc" "$out" >&2 || true; echo "$rel: tables differ from the run" >&2; exit 1; fi
else
  mv "$out" "$doc"
  echo "$rel: tables written from $tables"
fi
