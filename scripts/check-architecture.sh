#!/usr/bin/env bash
# scripts/check-architecture.sh [BUILD]: the layer table of docs/architecture.md (between
# `<!-- architecture table layers: begin -->` and `... end -->`) against the CMake targets.
# Runs `cmake --graphviz` on the configured build directory BUILD (default: build) and compares,
# for every layer target (comocap_layer_*, comocap_render, the umbrella comocap_core) and the lab
# (comocap_lab), the targets it links and its third-party libraries with the table's "links" and
# "third-party" columns. Without the renderer, a documented link to comocap_render is not expected.
# Fails (exit 1), printing both, on any difference; called by scripts/build-docs.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-${BUILD:-build}}
DOC=docs/architecture.md
fail() { echo "check-architecture: $*" >&2; exit 1; }
[ -f "$BUILD/CMakeCache.txt" ] || fail "$BUILD is not a configured build directory (run cmake -S . -B $BUILD)"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --graphviz="$tmp/graph.dot" "$BUILD" > "$tmp/cmake.log" 2>&1 ||
  { cat "$tmp/cmake.log" >&2; fail "cmake --graphviz $BUILD failed"; }
python3 - "$tmp/graph.dot" "$DOC" "$BUILD" <<'PY'
import re, sys

dot_path, doc_path = sys.argv[1], sys.argv[2]
LAYER = re.compile(r"^(comocap_layer_\w+|comocap_render|comocap_core|comocap_lab)$")
# cmake --graphviz: solid = PUBLIC, dotted = PRIVATE, dashed = INTERFACE; `// from -> to` names them.
OPTIONAL = {"comocap_render"}  # COMOCAP_BUILD_RENDER=OFF builds no renderer
KIND = {"": "", "dotted": " (private)", "dashed": " (interface)"}
edges = {}
for line in open(dot_path):
    m = re.match(r'\s*"node\d+" -> "node\d+"\s*(?:\[ style = (\w+) \])?\s*// (\S+) -> (\S+)\s*$', line)
    if not m:
        continue
    style, src, dst = m.group(1) or "", m.group(2), m.group(3)
    if not LAYER.match(src) or dst == "comocap_warnings":
        continue
    cell = "links" if dst.startswith("comocap_") else "third-party"
    edges.setdefault(src, {"links": set(), "third-party": set()})[cell].add(dst + KIND[style])
for line in open(dot_path):
    m = re.match(r'\s*"node\d+" \[ label = "([^"]+)"', line)
    if m and LAYER.match(m.group(1)):
        edges.setdefault(m.group(1), {"links": set(), "third-party": set()})

doc = open(doc_path).read()
m = re.search(r"<!-- architecture table layers: begin[^\n]*\n(.*?)<!-- architecture table layers: end -->", doc, re.S)
if not m:
    sys.exit("check-architecture: %s has no `architecture table layers` markers" % doc_path)
rows = [l for l in m.group(1).splitlines() if l.startswith("|")]
header = [c.strip() for c in rows[0].strip("|").split("|")]
need = ["target", "folder", "links", "third-party", "holds"]
if header != need:
    sys.exit("check-architecture: the table's columns are %s, expected %s" % (header, need))

def items(cell):
    cell = cell.strip()
    if cell in ("", "-", "—"):
        return set()
    return {re.sub(r"`([^`]+)`", r"\1", x.strip()) for x in cell.split(",")}

documented = {}
for row in rows[2:]:
    cells = [c.strip() for c in row.strip().strip("|").split("|")]
    target = cells[0].strip("`")
    documented[target] = {"links": items(cells[2]), "third-party": items(cells[3])}

for target in OPTIONAL - set(edges):  # not built: no target links it either
    for row in documented.values():
        row["links"] = {l for l in row["links"] if re.sub(r" \(\w+\)$", "", l) != target}

bad = False
for target in sorted(set(edges) | set(documented)):
    if target not in documented:
        print("check-architecture: %s is a layer target of the build but has no row in %s" % (target, doc_path), file=sys.stderr)
        bad = True
        continue
    if target not in edges and target in OPTIONAL:
        print("check-architecture: %s is not built in this configuration; its row is not checked" % target)
        continue
    if target not in edges:
        print("check-architecture: %s has a row in %s but is no target of the build" % (target, doc_path), file=sys.stderr)
        bad = True
        continue
    for cell in ("links", "third-party"):
        if documented[target][cell] != edges[target][cell]:
            print("check-architecture: %s, %s: the table says [%s], CMake says [%s]" % (
                target, cell, ", ".join(sorted(documented[target][cell])),
                ", ".join(sorted(edges[target][cell]))), file=sys.stderr)
            bad = True
if bad:
    sys.exit("check-architecture: %s is out of step with the CMake targets" % doc_path)
print("check-architecture: %s lists the %d layer targets of %s and their links as CMake has them" % (doc_path, len(edges), sys.argv[3]))
PY
