#!/usr/bin/env python3
"""Compare Causa simulation results with the MAP-LIB reference results.

Two modes:

  compare_msl.py compare RESULT.csv REF.csv --signals-file comparisonSignals.txt
      Compares one result with one reference.

  compare_msl.py run Modelica.A.B.Example [...] [--msl DIR] [--refs DIR] [--causa BIN]
      Simulates each example with `causa simulate` (the experiment
      annotation's settings) and compares it with
      REFS/Modelica/A/B/Example/Example.csv on its comparisonSignals.txt.

For every comparison signal the simulated value is interpolated linearly at
the reference times (at an event time, where the result has two rows, the
right limit is used) and two figures are reported:

  max_rel   max over the reference times of |sim - ref| / max(|ref|, floor),
            with the floor 1e-3 * max|ref| over the signal (+ 1e-12), so a
            signal crossing zero is not blown up by a tiny denominator.
  e_hat     the MAP-LIB metric of the simulation issue: the time-averaged
            absolute deviation divided by the reference's 5-95 % span,
            e, mapped to e / (1 + e); high <= 0.05, near <= 0.20.

Standard library only (no numpy), so it runs anywhere Python 3 does.
"""

import argparse
import bisect
import csv
import json
import os
import subprocess
import sys
import tempfile


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.strip().strip('"') for h in rows[0]]
    header = ["time" if h.lower() == "time" else h for h in header]
    cols = {h: [] for h in header}
    for row in rows[1:]:
        if not row:
            continue
        for h, v in zip(header, row):
            cols[h].append(float(v))
    return header, cols


def interp(ts, vs, t):
    """Linear interpolation; at a repeated time the last row (right limit)."""
    if t <= ts[0]:
        return vs[0]
    if t >= ts[-1]:
        return vs[-1]
    i = bisect.bisect_right(ts, t)  # ts[i-1] <= t < ts[i]
    t0, t1 = ts[i - 1], ts[i]
    if t1 == t0:
        return vs[i]
    w = (t - t0) / (t1 - t0)
    return vs[i - 1] * (1 - w) + vs[i] * w


def percentile(sorted_vals, q):
    if not sorted_vals:
        return 0.0
    k = (len(sorted_vals) - 1) * q
    lo = int(k)
    hi = min(lo + 1, len(sorted_vals) - 1)
    return sorted_vals[lo] + (sorted_vals[hi] - sorted_vals[lo]) * (k - lo)


def compare(result_path, ref_path, signals):
    _, res = read_csv(result_path)
    _, ref = read_csv(ref_path)
    rt = ref["time"]
    st = res["time"]
    out = {}
    for name in signals:
        if name == "time":
            continue
        if name not in ref:
            out[name] = {"error": "not in the reference"}
            continue
        if name not in res:
            out[name] = {"error": "not in the result"}
            continue
        rv = ref[name]
        sv = [interp(st, res[name], t) for t in rt]
        peak = max(abs(v) for v in rv)
        floor = 1e-3 * peak + 1e-12
        max_rel = 0.0
        worst_t = rt[0]
        for t, a, b in zip(rt, sv, rv):
            rel = abs(a - b) / max(abs(b), floor)
            if rel > max_rel:
                max_rel, worst_t = rel, t
        # Time-averaged absolute deviation (trapezoidal), over the span.
        dur = rt[-1] - rt[0]
        if dur > 0:
            acc = 0.0
            for k in range(1, len(rt)):
                acc += 0.5 * (abs(sv[k] - rv[k]) + abs(sv[k - 1] - rv[k - 1])) * (rt[k] - rt[k - 1])
            mean_dev = acc / dur
        else:
            mean_dev = abs(sv[0] - rv[0])
        srt = sorted(rv)
        span = percentile(srt, 0.95) - percentile(srt, 0.05)
        e = mean_dev / span if span > 0 else (0.0 if mean_dev <= 1e-12 else mean_dev / (peak + 1e-12))
        out[name] = {"max_rel": max_rel, "at": worst_t, "e_hat": e / (1 + e)}
    return out


def summary(per_signal):
    ok = [v for v in per_signal.values() if "error" not in v]
    missing = [k for k, v in per_signal.items() if "error" in v]
    if not ok:
        return {"max_rel": None, "missing": missing}
    high = sum(1 for v in ok if v["e_hat"] <= 0.05)
    near = sum(1 for v in ok if v["e_hat"] <= 0.20)
    n = len(ok) + len(missing)
    deviating = n - near
    agrees = (high >= 0.8 * n and deviating <= 0.01 * n) or (near >= 0.9 * n and deviating <= 0.1 * n)
    worst = max(ok, key=lambda v: v["max_rel"])
    return {
        "max_rel": worst["max_rel"],
        "worst_signal": [k for k, v in per_signal.items() if v is worst][0],
        "max_e_hat": max(v["e_hat"] for v in ok),
        "high": high,
        "near": near,
        "channels": n,
        "agrees": agrees,
        "missing": missing,
    }


def read_signals(path):
    with open(path) as f:
        return [l.strip() for l in f if l.strip()]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compare")
    c.add_argument("result")
    c.add_argument("reference")
    c.add_argument("--signals-file", required=True)
    c.add_argument("--json", action="store_true")
    r = sub.add_parser("run")
    r.add_argument("examples", nargs="+")
    r.add_argument("--msl", default=os.path.expanduser("~/causa-data/msl"))
    r.add_argument("--refs", default=os.path.expanduser("~/causa-data/refres"))
    r.add_argument("--causa", default="target/release/causa")
    r.add_argument("--timeout", type=float, default=120)
    r.add_argument("--json", action="store_true")
    args = ap.parse_args()

    if args.cmd == "compare":
        per = compare(args.result, args.reference, read_signals(args.signals_file))
        s = summary(per)
        if args.json:
            print(json.dumps({"signals": per, "summary": s}, indent=1))
        else:
            for k, v in per.items():
                if "error" in v:
                    print(f"{k:40s} {v['error']}")
                else:
                    print(f"{k:40s} max_rel {v['max_rel']:.3e} (t = {v['at']:g})  e_hat {v['e_hat']:.2e}")
            print(json.dumps(s))
        return 0

    rows = []
    for ex in args.examples:
        parts = ex.split(".")
        refdir = os.path.join(args.refs, *parts)
        name = parts[-1]
        entry = {"model": ex}
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, "result.csv")
            ref = os.path.join(refdir, name + ".csv")
            sig = os.path.join(refdir, "comparisonSignals.txt")
            cmd = [args.causa, "simulate", "--lib", args.msl, "--model", ex, "-o", out]
            if os.path.exists(ref):
                # Output on the reference's grid, so interpolation between
                # coarser output points does not count as an error.
                _, refcols = read_csv(ref)
                times = sorted(set(refcols["time"]))
                if len(times) > 1:
                    cmd += ["--interval", repr((times[-1] - times[0]) / (len(times) - 1))]
            try:
                p = subprocess.run(
                    cmd,
                    capture_output=True, text=True, timeout=args.timeout,
                )
                ok = p.returncode == 0 and os.path.exists(out)
                if not ok:
                    err = [l for l in p.stderr.splitlines() if l.startswith("error")]
                    entry["error"] = err[0] if err else f"exit {p.returncode}"
            except subprocess.TimeoutExpired:
                ok = False
                entry["error"] = f"timeout after {args.timeout:g} s"
            if ok:
                if os.path.exists(ref) and os.path.exists(sig):
                    entry.update(summary(compare(out, ref, read_signals(sig))))
                else:
                    entry["note"] = "no reference"
        rows.append(entry)
        if args.json:
            continue
        if "error" in entry:
            print(f"{ex:60s} FAIL  {entry['error']}")
        elif "max_rel" in entry and entry["max_rel"] is not None:
            print(f"{ex:60s} ok    max_rel {entry['max_rel']:.2e} ({entry['worst_signal']})  "
                  f"max e_hat {entry['max_e_hat']:.1e}  agrees {entry['agrees']}"
                  + (f"  missing {entry['missing']}" if entry["missing"] else ""))
        else:
            print(f"{ex:60s} ok    {entry.get('note', entry)}")
    if args.json:
        print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
