#!/usr/bin/env python3
"""The committed benchmark JSON of docs/data/: storing a run, and checking a fresh run against it.

    scripts/bench_json.py store IN OUT ROOT     # copy IN to OUT, paths under ROOT made relative
    scripts/bench_json.py same COMMITTED FRESH  # exit 1 when the deterministic parts differ

`same` leaves out what a run cannot repeat (timings, the load, the date, wall times, absolute
paths) and compares everything else exactly: accuracy, agreement with the dense baselines, gating
shares, structure and method names. FRESH may be a subset of COMMITTED (`bench filter --only
paper`): only what FRESH has is compared, and FRESH may not have anything COMMITTED lacks.
Only the standard library.
"""
import json
import sys

# Keys whose values are timings or depend on the machine's load, at any depth.
TIMED = {
    "run", "cores", "source", "ranges_file", "truth_file",
    "wall_seconds", "tracker_seconds", "bounds_seconds",
    "cycle_us_median", "cycle_us_quartiles", "dense_cycle_us_median", "dense_cycle_us_quartiles",
    "speedup_vs_dense", "realtime_factor", "joint_cycle_us_median", "speed_ratio",
    "cycle_us_median_one_thread", "realtime_factor_one_thread", "speedup_vs_one_thread",
    "cost_s_per_s", "exponent",
    "tracker_cycle_us_median", "decision_us_median", "decision_us_per_slot_median",
}
# Fields that name an entry of a list of objects (the entry's key instead of its index).
NAMING = ("name", "method", "structure", "fraction", "users", "slots_per_s", "policy")


def flatten(value, path, out):
    if isinstance(value, dict):
        for k, v in value.items():
            if k not in TIMED:
                flatten(v, path + "." + k, out)
    elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        for i, v in enumerate(value):
            key = ",".join("%s=%s" % (n, v[n]) for n in NAMING if n in v) or str(i)
            flatten(v, "%s[%s]" % (path, key), out)
    else:
        out[path] = value
    return out


def store(src, dst, root):
    with open(src) as fh:
        data = json.load(fh)
    prefix = root.rstrip("/") + "/"

    def rel(v):
        if isinstance(v, str):
            return v.replace(prefix, "")
        if isinstance(v, list):
            return [rel(x) for x in v]
        if isinstance(v, dict):
            return {k: rel(x) for k, x in v.items()}
        return v

    with open(dst, "w") as fh:
        json.dump(rel(data), fh, indent=2, sort_keys=True)
        fh.write("\n")


def same(committed_path, fresh_path):
    with open(committed_path) as fh:
        committed = flatten(json.load(fh), "", {})
    with open(fresh_path) as fh:
        fresh = flatten(json.load(fh), "", {})
    bad = []
    for path, v in sorted(fresh.items()):
        if path not in committed:
            bad.append("%s: %r in the fresh run, not in %s" % (path, v, committed_path))
        elif committed[path] != v:
            bad.append("%s: %r committed, %r now" % (path, committed[path], v))
    for line in bad[:40]:
        print(line, file=sys.stderr)
    if len(bad) > 40:
        print("... and %d more" % (len(bad) - 40), file=sys.stderr)
    return 1 if bad else 0


def main():
    if sys.argv[1:2] == ["store"] and len(sys.argv) == 5:
        store(*sys.argv[2:5])
    elif sys.argv[1:2] == ["same"] and len(sys.argv) == 4:
        sys.exit(same(*sys.argv[2:4]))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
