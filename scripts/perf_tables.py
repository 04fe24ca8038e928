#!/usr/bin/env python3
"""Writes the measured tables of docs/performance.md from the committed JSON of `comocap bench
filter` and `comocap bench schedule` (docs/data/bench-filter.json, docs/data/bench-schedule.json).

    scripts/perf_tables.py FILTER_JSON SCHEDULE_JSON DOC OUT

Copies DOC to OUT with every block between "<!-- perf table NAME: begin" and
"<!-- perf table NAME: end -->" replaced by the table NAME rendered from the JSON. Timings cannot
be repeated run to run, so the tables come from one committed run, whose machine, build, date and
load are printed with them; scripts/update-figures.sh checks the deterministic parts of that run
against a fresh one (scripts/bench_json.py). Only the standard library.
"""
import json
import sys

import doc_markers

METHOD_ORDER = ["comocap", "ms-comocap", "env-only", "joint"]


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines).replace("|  |", "| |") + "\n"


def us(v):
    """A cycle time: one decimal below 1000 us, whole microseconds with thousands separators above."""
    if v is None:
        return "-"
    return "%.1f" % v if v < 1000 else "{:,.0f}".format(v)


def ratio(v):
    return "-" if v is None else "%.1f x" % v


def realtime(v):
    return "-" if v is None else ("%.1f" % v if v >= 10 else "%.2f" % v)


def rms(v):
    if v is None:
        return "-"
    if abs(v) < 1000:
        return "%.3f" % v
    mant, exp = ("%.2e" % v).split("e")
    return "%se%d" % (mant, int(exp))


def sci(v, digits=1):
    if v is None:
        return "-"
    mant, exp = ("%.*e" % (digits, v)).split("e")
    return "%se%d" % (mant, int(exp))


def pct(v, digits=1):
    return "%+.*f %%" % (digits, 100.0 * v)


def rows_of(j, workload=None):
    return [w for w in j["workloads"] if workload is None or w["name"] == workload]


def label(w):
    return "%s / %s" % (w["method"], w["structure"])


# ---- bench filter ------------------------------------------------------------------------------

def filter_run(j):
    r = j["run"]
    return ("Run: `comocap %s --json docs/data/bench-filter.json` on %s UTC; %s, %d cores, %s; %s; %s build, "
            "%s, assertions %s; load average (1, 5, 15 min) %s at the start, %s at the end; %.1f s of wall "
            "time.\n" % (r["command"], r["date_utc"].replace("T", " ").rstrip("Z"), r["cpu"], r["cores"], r["memory"],
                         r["os"], r["build_type"], r["compiler"] + ", " + r["arch"], "on" if r["assertions"] else "off",
                         r["loadavg_start"], r["loadavg_end"], r["wall_seconds"]))


def filter_main(j):
    rows = []
    for w in j["workloads"]:
        dense = w["dense_cycle_us_median"]
        dense_s = "-" if dense is None else "%s (%d)" % (us(dense), w["dense_cycles_measured"])
        if w["diverged"]:
            rows.append([w["name"], w["method"], w["structure"], us(w["cycle_us_median"]), "(%s)" % dense_s,
                         "diverged", "-", rms(w["rms_mm"]), "-"])
            continue
        s = w["speedup_vs_dense"]
        speed = "-" if s is None else ("**%.1f x**" % s if s >= 2 else "%.1f x" % s)
        rows.append([w["name"], w["method"], w["structure"], us(w["cycle_us_median"]), dense_s, speed,
                     realtime(w["realtime_factor"]), rms(w["rms_mm"]), sci(w["agreement"]["max_position_diff_m"])])
    return table(["workload", "method", "structure", "cycle_us_median", "dense_cycle_us_median (cycles)",
                  "speedup_vs_dense", "realtime_factor", "rms_mm", "agree_m"], rows)


def spread(q, median):
    return (q[1] - q[0]) / median if q and median else None


def filter_summary(j):
    ok = [w for w in j["workloads"] if not w["diverged"] and w["dense_cycle_us_median"] is not None]
    pos = max(w["agreement"]["max_position_diff_m"] for w in ok)
    cov = max(w["agreement"]["covariance_diff_rel"] for w in ok)
    fast = [spread(w["cycle_us_quartiles"], w["cycle_us_median"]) for w in j["workloads"]]
    paper = [spread(w["dense_cycle_us_quartiles"], w["dense_cycle_us_median"]) for w in ok if w["name"] == "paper"]
    bcast = [spread(w["dense_cycle_us_quartiles"], w["dense_cycle_us_median"]) for w in ok if w["name"] != "paper"]

    def span(v):
        v = [x for x in v if x is not None]
        return "%.0f-%.0f %%" % (100 * min(v), 100 * max(v)) if v else "-"

    return ("- agreement with the dense baselines, over every row that did not diverge: positions within %s m at "
            "every cycle both ran, covariances at the last such cycle within %s of their largest entry;\n"
            "- interquartile range of the cycle times, relative to the median: the tracker's %s; the baselines' "
            "%s on `paper`, %s on the broadcast workloads.\n" % (sci(pos), sci(cov), span(fast), span(paper), span(bcast)))


def filter_diverged(j):
    rows = []
    for w in j["workloads"]:
        if not w["diverged"]:
            continue
        rows.append([w["name"], label(w), rms(w["rms_mm"]), "%.0f %%" % (100 * w["gated_share"]),
                     "%.1f %% / %.1f %%" % (100 * w["gated_share_over_dense_cycles"], 100 * w["dense_gated_share"]),
                     "%s / %s" % (sci(w["covariance_min_eigenvalue"], 2), sci(w["dense_covariance_min_eigenvalue"], 2))])
    return table(["workload", "method / structure", "rms_mm", "gated_share", "gated over the baseline's cycles: "
                  "tracker / baseline", "covariance_min_eigenvalue: tracker / baseline (m^2)"], rows)


def filter_cross(j):
    rows = []
    for c in j["cross_structure"]:
        speed = "diverged" if c["diverged"] else ratio(c["speed_ratio"])
        rows.append([c["name"], "%s / %s" % (c["method"], c["structure"]), us(c["cycle_us_median"]),
                     us(c["joint_cycle_us_median"]), speed, rms(c["rms_mm"]), rms(c["joint_rms_mm"]),
                     "-" if c["diverged"] else "%.3f" % c["rms_ratio"]])
    return table(["workload", "method / structure", "cycle_us", "joint cycle_us", "speed vs joint", "rms_mm",
                  "joint rms_mm", "rms ratio"], rows)


def filter_threads(j):
    rows = []
    for t in j.get("threaded", []):
        rows.append([t["name"], "%s / %s" % (t["method"], t["structure"]), str(t["threads"]),
                     us(t["cycle_us_median_one_thread"]), us(t["cycle_us_median"]), "%.2f x" % t["speedup_vs_one_thread"],
                     "yes" if t["identical_to_one_thread"] else "**no**"])
    return table(["workload", "method / structure", "threads", "cycle_us, one thread", "cycle_us, threads",
                  "speed-up", "identical_to_one_thread"], rows)


def filter_scaling(j):
    s = j["scaling_exponent"]
    methods = [m for m in ("ms-comocap", "comocap") if m in s]
    users = [p["users"] for p in s[methods[0]]["points"]]
    rows = []
    for m in methods:
        rows.append([m] + ["%.4f" % p["cost_s_per_s"] for p in s[m]["points"]] + ["%.2f" % s[m]["exponent"]])
    return table(["method (decoupled, broadcast)"] + ["%d users (s/s)" % u for u in users] + ["exponent"], rows)


def find(j, workload, method, structure):
    for w in j["workloads"]:
        if (w["name"], w["method"], w["structure"]) == (workload, method, structure):
            return w
    return None


def filter_targets(j):
    rows = []
    c = find(j, "paper", "comocap", "decoupled")
    if c:
        rows.append(["`paper` comocap `cycle_us_median` <= 500", us(c["cycle_us_median"]),
                     "met" if c["cycle_us_median"] <= 500 else "**missed**"])
        s = c["speedup_vs_dense"]
        rows.append(["`paper` comocap >= 10 x its dense baseline", ratio(s),
                     "met" if s >= 10 else "**missed** by %.0f %%" % (100 * (1 - s / 10))])
    for workload, need in (("room8", 2.0), ("arena16", 1.0)):
        m = find(j, workload, "ms-comocap", "decoupled")
        if m:
            rows.append(["`%s` ms-comocap `realtime_factor` >= %g" % (workload, need), realtime(m["realtime_factor"]),
                         "met" if m["realtime_factor"] >= need else "**missed**"])
    s = j["scaling_exponent"].get("ms-comocap")
    if s:
        rows.append(["ms-comocap scaling exponent <= 1.3", "%.2f" % s["exponent"],
                     "met" if s["exponent"] <= 1.3 else "**missed**"])
    return table(["target", "measured", ""], rows)


def filter_accuracy(j):
    joint = find(j, "paper", "joint", "joint")
    rows = [["joint", rms(joint["rms_mm"]), "", "0", ""]]
    for method, structure, text in (("comocap", "decoupled", "comocap, decoupled"),
                                    ("ms-comocap", "decoupled", "ms-comocap, decoupled (paper's 2/3)"),
                                    ("env-only", "decoupled", "env-only"),
                                    ("comocap", "aggregate", "comocap, aggregate"),
                                    ("ms-comocap", "aggregate", "ms-comocap, aggregate")):
        w = find(j, "paper", method, structure)
        if w is None:
            continue
        cost = w["rms_mm"] / joint["rms_mm"] - 1
        if method == "env-only":
            verdict = "(uses no body ranges)"
        elif cost <= 0.05:
            verdict = "met"
        else:
            verdict = "**missed** by %.1f points" % (100 * cost - 5)
        rows.append([text, rms(w["rms_mm"]), pct(cost), "%.3f" % w["rms_mm_vs_joint"], verdict])
    return table(["variant (`bench filter`, `paper`)", "rms_mm", "vs joint", "rms_mm_vs_joint",
                  "target: within 5 % of joint"], rows)


def filter_selection(j):
    rows = []
    for s in j["selection_fraction"]:
        fr = s["fraction"]
        name = "2/3 (default, the paper's)" if abs(fr - 2.0 / 3.0) < 1e-9 else "%.2f" % fr
        rows.append([name, "%.0f %%" % (100 * s["kept_share"]), rms(s["rms_mm"]), pct(s["rms_ratio_to_joint"] - 1),
                     us(s["cycle_us_median"])])
    return table(["selection_fraction", "share of ranges kept", "rms_mm", "vs joint", "cycle_us_median"], rows)


# ---- bench schedule ----------------------------------------------------------------------------

POLICY = {"round-robin": "round-robin", "info-gain": "info-gain (chain)", "info-gain-sum": "info-gain (sum)"}


def schedule_run(j):
    r = j["run"]
    return ("Run: `comocap %s --json docs/data/bench-schedule.json` on %s UTC; %s, %d cores; %s build, %s, "
            "assertions %s; load average %s at the start, %s at the end; %.1f s of wall time. %d seeds x %g s, "
            "medians.\n" % (r["command"], r["date_utc"].replace("T", " ").rstrip("Z"), r["cpu"], r["cores"],
                            r["build_type"], r["compiler"] + ", " + r["arch"], "on" if r["assertions"] else "off",
                            r["loadavg_start"], r["loadavg_end"], r["wall_seconds"], len(j["seeds"]), j["duration_s"]))


def schedule(j):
    rows = []
    for r in j["results"]:
        rr = r["policy"] == "round-robin"
        rows.append(["%.0f" % r["slots_per_s"], POLICY.get(r["policy"], r["policy"]), "%.3f" % r["rms_mm_median"],
                     "%.3f" % r["worst_transceiver_rms_mm_median"], "1" if rr else "%.3f" % r["rms_ratio_to_round_robin"],
                     us(r["tracker_cycle_us_median"]),
                     "-" if rr else us(r["decision_us_median"]), "-" if rr else us(r["decision_us_per_slot_median"])])
    return table(["slots/s", "policy", "rms_mm", "worst transceiver rms_mm", "vs round-robin",
                  "tracker cycle_us", "planning us per cycle", "planning us per slot"], rows)


RENDER = {
    "filter-run": filter_run, "filter": filter_main, "filter-summary": filter_summary,
    "filter-diverged": filter_diverged, "filter-cross": filter_cross, "filter-threads": filter_threads,
    "filter-scaling": filter_scaling, "filter-targets": filter_targets, "filter-accuracy": filter_accuracy,
    "filter-selection": filter_selection, "schedule-run": schedule_run, "schedule": schedule,
}


def main():
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    filter_path, schedule_path, doc_path, out_path = sys.argv[1:5]
    with open(filter_path) as fh:
        data = {"filter": json.load(fh)}
    with open(schedule_path) as fh:
        data["schedule"] = json.load(fh)
    with open(doc_path) as fh:
        doc = fh.read()
    doc = doc_markers.fill(doc, "perf", RENDER,
                           lambda name: data["schedule"] if name.startswith("schedule") else data["filter"], doc_path)
    with open(out_path, "w") as fh:
        fh.write(doc)


if __name__ == "__main__":
    main()
