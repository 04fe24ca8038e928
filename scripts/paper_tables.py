#!/usr/bin/env python3
"""Writes the measured tables of docs/paper-experiments.md from `comocap bench paper --json` output.

    scripts/paper_tables.py PAPER_JSON PAPER2_JSON DOC OUT

Copies DOC to OUT with every block between "<!-- paper table NAME: begin" and
"<!-- paper table NAME: end -->" replaced by the table NAME rendered from the JSON: "default",
"occlusion" and "targets" from the default run (room4), "paper2" from `--env paper2`. Only the
standard library: the figures come from the JSON and nothing here is typed.
"""
import json
import re
import sys

METHODS = ["comocap", "ms-comocap", "env-only", "joint"]


def f(fmt):
    return lambda v, row: "n/a" if v is None else fmt % v


def flagged(v, row):
    if v is None:
        return "n/a"
    share = row.get("occluded_flagged_fraction")
    return ("yes" if v else "no") + ("" if share is None else " (%.0f %% of frames)" % (100.0 * share))


TABLES = {
    "default": [
        ("rms_mm", f("%.3f")), ("shape_rms_mm", f("%.3f")), ("wrist_rms_mm", f("%.3f")),
        ("rel_wrist_rms_mm_near", f("%.3f")), ("measurements_per_cycle", f("%.1f")),
        ("nees_mean", f("%.2f")),
    ],
    "paper2": [
        ("rms_mm", f("%.1f")), ("shape_rms_mm", f("%.3f")), ("rel_wrist_rms_mm_near", f("%.2f")),
        ("nees_mean", f("%.2f")), ("flagged_fraction", lambda v, row: "n/a" if v is None else "%.0f %%" % (100 * v)),
        ("occluded_shape_rms_mm", f("%.3f")), ("headset_occluded_rms_mm", f("%.3f")),
    ],
    "occlusion": [
        ("occluded_rms_mm", f("%.1f")), ("occluded_shape_rms_mm", f("%.3f")),
        ("occluded_rel_wrist_rms_mm_near", f("%.2f")), ("occluded_nees_mean", f("%.2f")),
        ("occluded_flagged", flagged), ("headset_occluded_rms_mm", f("%.3f")),
        ("headset_occluded_shape_rms_mm", f("%.3f")),
        ("headset_occluded_rel_wrist_rms_mm_near", f("%.3f")),
    ],
}


def verdict(ok, miss=""):
    return "met" if ok else "**missed**" + (" " + miss if miss else "")


def targets(report):
    m = report["methods"]
    c, ms, env, joint = m["comocap"], m["ms-comocap"], m["env-only"], m["joint"]
    crlb, pcrlb = report["crlb_rms_mm"], report["pcrlb_rms_mm"]
    rows = []
    rows.append(("comocap `rms_mm` <= 1.6", "%.3f" % c["rms_mm"], verdict(c["rms_mm"] <= 1.6)))
    rows.append(("comocap `rms_mm` <= 1.0 x `crlb_rms_mm` (%.3f)" % crlb, "%.2f x" % (c["rms_mm"] / crlb),
                 verdict(c["rms_mm"] <= crlb)))
    rows.append(("comocap `rms_mm` <= 1.15 x `pcrlb_rms_mm` (%.3f)" % pcrlb, "%.2f x" % (c["rms_mm"] / pcrlb),
                 verdict(c["rms_mm"] <= 1.15 * pcrlb)))
    rows.append(("comocap `rel_wrist_rms_mm_near` <= 2.0", "%.3f" % c["rel_wrist_rms_mm_near"],
                 verdict(c["rel_wrist_rms_mm_near"] <= 2.0)))
    ratio = env["rel_wrist_rms_mm_near"] / c["rel_wrist_rms_mm_near"]
    rows.append(("env-only `rel_wrist_rms_mm_near` >= 2 x comocap",
                 "%.3f = %.2f x" % (env["rel_wrist_rms_mm_near"], ratio), verdict(ratio >= 2.0)))
    cost = 100.0 * (ms["rms_mm"] / c["rms_mm"] - 1.0)
    rows.append(("ms-comocap `rms_mm` within 15 % of comocap", "%.3f = %+.0f %%" % (ms["rms_mm"], cost),
                 verdict(cost <= 15.0, "by %.0f points (see below)" % (cost - 15.0))))
    shapes = [c["occluded_shape_rms_mm"], ms["occluded_shape_rms_mm"], joint["occluded_shape_rms_mm"]]
    rows.append(("`occluded_shape_rms_mm` <= 3", "%.3f (comocap), %.3f (ms), %.3f (joint)" % tuple(shapes),
                 verdict(max(shapes) <= 3.0)))
    nees = [c["occluded_nees_mean"], joint["occluded_nees_mean"]]
    flags = [c["occluded_flagged"], joint["occluded_flagged"]]
    rows.append(("`occluded_nees_mean` <= 9 for comocap and joint, flag raised",
                 "%.2f (comocap), %.2f (joint); flagged in %.0f %% / %.0f %% of frames"
                 % (nees[0], nees[1], 100 * c["occluded_flagged_fraction"], 100 * joint["occluded_flagged_fraction"]),
                 verdict(max(nees) <= 9.0 and all(flags))))
    rows.append(("`headset_occluded_rms_mm` <= 5", "%.3f" % c["headset_occluded_rms_mm"],
                 verdict(c["headset_occluded_rms_mm"] <= 5.0)))
    lines = ["| target | measured | |", "| --- | --- | --- |"]
    lines += ["| %s | %s | %s |" % r for r in rows]
    return "\n".join(lines) + "\n"


def render(name, report):
    if name == "targets":
        return targets(report)
    cols = TABLES[name]
    lines = ["| method | " + " | ".join(c for c, _ in cols) + " |",
             "| --- | " + " | ".join("---" for _ in cols) + " |"]
    for m in METHODS:
        row = report["methods"].get(m)
        if row is None:
            continue
        lines.append("| " + m + " | " + " | ".join(fmt(row.get(c), row) for c, fmt in cols) + " |")
    return "\n".join(lines) + "\n"


def main():
    report_path, paper2_path, doc_path, out_path = sys.argv[1:5]
    with open(report_path) as fh:
        report = json.load(fh)
    with open(paper2_path) as fh:
        paper2 = json.load(fh)
    with open(doc_path) as fh:
        doc = fh.read()
    found = set()

    def replace(match):
        name = match.group(1)
        if name not in TABLES and name != "targets":
            sys.exit("%s: unknown paper table %r" % (doc_path, name))
        found.add(name)
        source = paper2 if name == "paper2" else report
        return match.group(0).split("\n", 1)[0] + "\n" + render(name, source) + match.group(2)

    doc = re.sub(r"<!-- paper table (\w+): begin[^\n]*\n.*?(<!-- paper table \1: end -->)", replace, doc,
                 flags=re.S)
    missing = (set(TABLES) | {"targets"}) - found
    if missing:
        sys.exit("%s: no markers for the paper tables %s" % (doc_path, ", ".join(sorted(missing))))
    with open(out_path, "w") as fh:
        fh.write(doc)


if __name__ == "__main__":
    main()
