#!/usr/bin/env python3
"""Writes the measured tables of docs/paper-experiments.md from the JSON of `comocap bench paper`
and `comocap bench uwb`.

    scripts/paper_tables.py commands          # the runs the tables need: NAME<TAB>SLOW<TAB>ARGS
    scripts/paper_tables.py render JSON_DIR DOC OUT

`commands` lists every command (arguments after `comocap`, without `--json`) whose JSON a table
reads; scripts/update-figures.sh runs each with `--json JSON_DIR/NAME.json`. SLOW is 1 for a run
too long for the CI check (its JSON is committed under docs/data/ and the check renders from it).
`render` copies DOC to OUT with every block between "<!-- paper table NAME: begin" and
"<!-- paper table NAME: end -->" replaced by the table NAME rendered from the JSON. Only the
standard library: the figures come from the JSON and nothing here is typed.
"""
import json
import os
import re
import sys

import doc_markers

METHODS = ["comocap", "ms-comocap", "env-only", "joint"]

# `bench paper` variants: (name, options added to `bench paper --json F`, slow).
VARIANTS = [
    ("variant-room8", "--env room8", False),
    ("variant-headset", "--headset", False),
    ("variant-broadcast", "--timing broadcast", True),
    ("variant-nlos-dropout", "--nlos 0.02 --dropout 0.05", False),
    ("variant-nlos", "--nlos 0.02", False),
    ("variant-dropout", "--dropout 0.05", False),
    ("variant-body-occlusion", "--body-occlusion", False),
]

# `bench uwb` options table: (options, what they are); each row runs with the default segment
# and with `--calibration-start-s 60`.
UWB_OPTIONS = [
    ("--bias-model constant", "24 per-link medians, the earlier model"),
    ("--bias-model affine", "per link, affine in the distance: 48"),
    ("--bias-model device", "default: antenna delays, 10"),
    ("--bias-model device-scale", "delays and one range scale, 11"),
    ("--bias-model constant --online-bias-s 20", ""),
    ("--online-bias-s 20", "device"),
    ("--bias-model device-scale --online-bias-s 20", ""),
    ("--gate-chi2 9", "device"),
]
# More EKF-side options, default segment only.
UWB_MORE = ["--q 1", "--q 0.1", "--height-sigma 0.03", "--gate-chi2 6.25", "--gate-chi2 25",
            "--calibration-s 20", "--calibration-s 30"]
UWB_LATE = "--calibration-start-s 60"


def slug(options):
    return re.sub(r"[^a-z0-9.]+", "-", options.lower()).strip("-")


def uwb_name(options):
    """The JSON of `bench uwb OPTIONS`; the default model named is the plain command's run."""
    return "uwb-" + slug(options) if options and options != "--bias-model device" else "uwb"


def commands():
    runs = [("paper", False, "bench paper"), ("paper2", False, "bench paper --env paper2")]
    runs += [(name, slow, "bench paper " + opts) for name, opts, slow in VARIANTS]
    runs.append(("uwb", False, "bench uwb"))
    for opts, _ in UWB_OPTIONS:
        if uwb_name(opts) != "uwb":
            runs.append((uwb_name(opts), False, "bench uwb " + opts))
        runs.append((uwb_name(opts + " " + UWB_LATE), False, "bench uwb " + opts + " " + UWB_LATE))
    for opts in UWB_MORE:
        runs.append((uwb_name(opts), False, "bench uwb " + opts))
    return runs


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


def targets(j):
    report = j["paper"]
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
    return table(["target", "measured", ""], rows)


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines).replace("|  |", "| |") + "\n"


def methods_table(name, report):
    cols = TABLES[name]
    rows = []
    for m in METHODS:
        row = report["methods"].get(m)
        if row is not None:
            rows.append([m] + [fmt(row.get(c), row) for c, fmt in cols])
    return table(["method"] + [c for c, _ in cols], rows)


# ---- the variants ------------------------------------------------------------------------------

def mm(v):
    """A millimetre figure: three decimals below 100 mm, one above."""
    if v is None:
        return "n/a"
    return "%.3f" % v if abs(v) < 100 else "%.1f" % v


def span(values, fmt="%.1f"):
    lo, hi = min(values), max(values)
    return fmt % lo if fmt % lo == fmt % hi else (fmt % lo) + "-" + (fmt % hi)


def variant_note(name, j):
    """The note of a variant row: prose, every figure from the JSON of the runs named."""
    r = j[name]
    m = r["methods"]
    c, ms, env, joint = m["comocap"], m["ms-comocap"], m["env-only"], m["joint"]
    if name == "variant-broadcast":
        same = all(c[k] == ms[k] for k in ("rms_mm", "rel_wrist_rms_mm_near", "nees_mean"))
        note = ("NEES %.1f (joint %.1f): the filter takes each range as instantaneous at its arrival, the emitter "
                "moved during the acoustic time of flight" % (c["nees_mean"], joint["nees_mean"]))
        if same:
            note += ("; ms-comocap = comocap because every arrival is its own filter step with one candidate")
        else:
            note += "; ms-comocap %s / %s / %.2f" % (mm(ms["rms_mm"]), mm(ms["rel_wrist_rms_mm_near"]), ms["nees_mean"])
        return note
    if name == "variant-nlos-dropout":
        bad = [(k, m[k]) for k in METHODS if m[k]["rms_mm"] > 10 * c["rms_mm"]]
        first = [m[k]["first_frame_rms_mm"] for k in METHODS if m[k].get("first_frame_rms_mm") is not None]
        alone = j["variant-nlos"]["methods"]
        drop = j["variant-dropout"]["methods"]
        parts = []
        if bad:
            parts.append(" and ".join("%s %.0f mm" % (k, v["rms_mm"]) for k, v in bad) +
                         " absolute (relative wrist still " + span([v["rel_wrist_rms_mm_near"] for _, v in bad]) +
                         " mm): lost track, where comocap recovers")
        if first:
            parts.append("it starts at the tracker's multilateration: with an NLOS range among the first ones the "
                         "start is %s mm off (`first_frame_rms_mm`, RMS over transceivers at frame 1, all methods)"
                         % span(first, "%.0f"))
        parts.append("with `--nlos 0.02` alone (row below) joint ends at %s mm, with `--dropout 0.05` alone every "
                     "method's `rms_mm` is %s mm" % ("%.0f" % alone["joint"]["rms_mm"],
                                                     span([drop[k]["rms_mm"] for k in METHODS], "%.2f")))
        return "; ".join(parts)
    if name == "variant-body-occlusion":
        s = r["simulated"]
        blocked = s["body_occluded"] / float(s["body_occluded"] + s["ranges"])
        note = "%.0f %% of links blocked" % (100 * blocked)
        if r["initialisation"].startswith("from the truth"):
            note += "; starts from the truth (multilateration needs four environment ranges)"
        return note
    return ""


def variants(j):
    rows = []
    for name, opts, _ in VARIANTS:
        r = j[name]
        c, env = r["methods"]["comocap"], r["methods"]["env-only"]
        bounds = "%.3f / %.3f" % (r["crlb_rms_mm"], r["pcrlb_rms_mm"])
        if r["crlb_null_modes"]:
            bounds += " (%d null mode%s)" % (r["crlb_null_modes"], "s" if r["crlb_null_modes"] > 1 else "")
        rows.append(["`%s`" % opts, bounds,
                     "%s / %s / %.2f" % (mm(c["rms_mm"]), mm(c["rel_wrist_rms_mm_near"]), c["nees_mean"]),
                     "%s / %s" % (mm(env["rms_mm"]), mm(env["rel_wrist_rms_mm_near"])),
                     variant_note(name, j)])
    return table(["command (added to `bench paper --json F`)", "crlb / pcrlb (mm)",
                  "comocap rms / rel_near / nees", "env-only rms / rel_near", "note"], rows)


# ---- bench uwb ---------------------------------------------------------------------------------

def uwb_estimators(j):
    u = j["uwb"]
    raw = u["uncalibrated"]
    rows = []
    for label, key in (("least squares (`ls_rms_m`)", "ls"), ("EKF env-only (`ekf_rms_m`)", "ekf"),
                       ("EKF + rigid distances (`ekf_rigid_rms_m`)", "ekf_rigid")):
        rows.append([label, "%.3f" % u[key + "_rms_m"], "%.3f" % u[key + "_rms_3d_m"],
                     "%.3f / %.3f" % (raw[key + "_rms_m"], raw[key + "_rms_3d_m"])])
    return table(["estimator", "`*_rms_m` horizontal", "3-D", "without the bias correction (horizontal / 3-D)"], rows)


def uwb_triple(u):
    return "%.3f / %.3f / %.3f" % (u["ls_rms_m"], u["ekf_rms_m"], u["ekf_rigid_rms_m"])


def uwb_ratios(u):
    return "%.2f, %.2f" % (u["ekf_over_ls"], u["ekf_rigid_over_ls"])


def uwb_options(j):
    rows = []
    for opts, what in UWB_OPTIONS:
        a, b = j[uwb_name(opts)], j[uwb_name(opts + " " + UWB_LATE)]
        default = opts == "--bias-model device"
        bold = (lambda s: "**" + s + "**") if default else (lambda s: s)
        rows.append(["`%s`" % opts + (" (%s)" % what if what else ""),
                     "%.3f / %.3f" % (a["range_sigma_m"], b["range_sigma_m"]),
                     bold(uwb_triple(a)), bold(uwb_ratios(a)), uwb_triple(b), uwb_ratios(b)])
    return table(["options", "sigma (m), 0-10 s / 60-70 s", "ls / ekf / ekf_rigid (m), 0-10 s", "ekf / ls, rigid / ls",
                  "ls / ekf / ekf_rigid (m), 60-70 s", "ekf / ls, rigid / ls"], rows)


def uwb_more(j):
    rows = []
    for opts in UWB_MORE:
        u = j[uwb_name(opts)]
        rows.append(["`%s`" % opts, uwb_triple(u), "%.3f" % u["ekf_rms_3d_m"], uwb_ratios(u)])
    return table(["options (device, default segment)", "ls / ekf / ekf_rigid (m), horizontal", "ekf 3-D (m)",
                  "ekf / ls, rigid / ls"], rows)


def uwb_calibration(j):
    u = j["uwb"]
    q = u["quaternion_check_calibrated_sigma_m"]
    cv = u["bias_model_cv_ls_rms_m"]
    rows = [
        ["quaternion convention (`quaternion_convention`)", u["quaternion_convention"]],
        ["calibrated residual spread, chosen / plain (w,x,y,z) / plain (x,y,z,w) (`quaternion_check_calibrated_sigma_m`)",
         "%.4f / %.4f / %.4f m" % (q[u["quaternion_convention"]], q["w,x,y,z"], q["x,y,z,w"])],
        ["`anchor_delay_m`", "%.2f to %.2f m" % (min(u["anchor_delay_m"]), max(u["anchor_delay_m"]))],
        ["`tag_delay_m`", "%+.2f to %+.2f m" % (min(u["tag_delay_m"]), max(u["tag_delay_m"]))],
        ["mean of `per_link_bias_m`", "%.2f m" % (sum(u["per_link_bias_m"]) / len(u["per_link_bias_m"]))],
        ["`range_sigma_m` (1.4826 MAD of the calibrated residuals on the segment)", "%.3f m" % u["range_sigma_m"]],
        ["`bias_model_cv_ls_rms_m` (two-fold cross-validation of least squares in the segment)",
         ", ".join("%s %.3f" % (k, v) for k, v in sorted(cv.items(), key=lambda kv: kv[1])) + " m"],
    ]
    return table(["fitted on 0-10 s (`bench uwb`, default options)", "value"], rows)


def uwb_target(j):
    u = j["uwb"]
    ok = u["ekf_over_ls"] <= 0.8
    return table(["target", "measured", ""], [[
        "real UWB `ekf_rms_m` <= 0.8 x `ls_rms_m` (both calibrated alike, fitted on the first 10 s, scored after)",
        "%.2f x (plain: %.3f against %.3f m, would need %.3f), %.2f x (with rigid distances)"
        % (u["ekf_over_ls"], u["ekf_rms_m"], u["ls_rms_m"], 0.8 * u["ls_rms_m"], u["ekf_rigid_over_ls"]),
        "met" if ok else "**missed** (see below)"]])


def run_line(r):
    a = r["alignment"]
    null = r["crlb_null_modes"]
    return ("Bounds: `crlb_rms_mm` = %.3f with `crlb_null_modes` = %d, `pcrlb_rms_mm` = %s; %d frames, %d of them "
            "near (`near_frames`); B shifted %.3f m (closest wrist-joint distance %.3f m -> %.3f m).\n"
            % (r["crlb_rms_mm"], null, mm(r["pcrlb_rms_mm"]), r["frames"], r["methods"]["comocap"]["near_frames"],
               r["alignment_shift_m"], a["closest_wrist_distance_before_m"], a["closest_wrist_distance_after_m"]))


RENDER = {
    "default-run": lambda j: run_line(j["paper"]),
    "paper2-run": lambda j: run_line(j["paper2"]),
    "default": lambda j: methods_table("default", j["paper"]),
    "occlusion": lambda j: methods_table("occlusion", j["paper"]),
    "paper2": lambda j: methods_table("paper2", j["paper2"]),
    "targets": targets,
    "variants": variants,
    "uwb": uwb_estimators,
    "uwb-calibration": uwb_calibration,
    "uwb-options": uwb_options,
    "uwb-more": uwb_more,
    "uwb-target": uwb_target,
}


def render(json_dir, doc_path, out_path):
    j = {}
    for name, _, _ in commands():
        with open(os.path.join(json_dir, name + ".json")) as fh:
            j[name] = json.load(fh)
    with open(doc_path) as fh:
        doc = fh.read()
    doc = doc_markers.fill(doc, "paper", RENDER, lambda name: j, doc_path)
    with open(out_path, "w") as fh:
        fh.write(doc)


def main():
    if sys.argv[1:2] == ["commands"]:
        for name, slow, args in commands():
            print("%s\t%d\t%s" % (name, 1 if slow else 0, args))
    elif sys.argv[1:2] == ["render"] and len(sys.argv) == 5:
        render(*sys.argv[2:5])
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
