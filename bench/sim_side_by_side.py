#!/usr/bin/env python3
"""Causa and Rumoca side by side on MSL examples: compile-to-runnable and
simulation time, each in a fresh process, run alternately so that machine
load hits both alike. Reports per-model times and the ratios, binned by
scalar equations (Causa's count).

Measurement only: Rumoca 0.10.2 (pip) is the peer; no code is taken from it.

  causa: `causa simulate --lib MSL --model M --report R.json` in a fresh
         process; compile = the report's parse + flatten + dae + solve
         phases, simulate = init + simulate; total = process wall time.
  rumoca: a fresh `python -c` that creates `rumoca.Session(roots=[MSL])`,
         `load`s the model's file, then `simulate(t=stop, dt=interval)` with the
         span, output interval and relative tolerance causa's report says it used
         (Rumoca 0.10.2's own default is 0..1 s whatever the annotation); compile =
         up to the loaded model, simulate = the `simulate` call.

  --warm: compile in a warm session as well. rumoca: one process, one
         Session, Blocks.Examples.PID_Controller loaded first untimed (the
         library is then loaded), then each model's `load` timed; causa: the same models'
         flatten + dae + solve seconds from COVERAGE.json, which `causa
         coverage` measures in one session.

Usage:
    python3 bench/sim_side_by_side.py --coverage COVERAGE.json [--msl DIR]
        [--causa target/release/causa] [--max N] [--per-bin K] [--timeout S]
        [--warm] [--json OUT]
The model list is the examples that simulate in COVERAGE.json
(`causa coverage --simulate --json`).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

RUMOCA = r"""
import json, sys, time
t0 = time.perf_counter()
import rumoca
msl, path, model = sys.argv[1], sys.argv[2], sys.argv[3]
s = rumoca.Session(roots=[msl])
m = s.load(path, model=model)
t1 = time.perf_counter()
stop = float(sys.argv[4]) if len(sys.argv) > 4 and sys.argv[4] != "-" else None
dt = float(sys.argv[5]) if len(sys.argv) > 5 and sys.argv[5] != "-" else None
# Rumoca 0.10.2's simulate() runs 0..1 s whatever the experiment annotation
# says: pass the span and output interval causa used, so both do the same work.
tol = float(sys.argv[6]) if len(sys.argv) > 6 and sys.argv[6] != "-" else None
m.simulate(t=stop, dt=dt, config=rumoca.SimConfig(rtol=tol) if tol else None)
t2 = time.perf_counter()
print(json.dumps({"compile": t1 - t0, "simulate": t2 - t1}))
"""

RUMOCA_WARM = r"""
import json, sys, time
import rumoca
msl, items = sys.argv[1], json.loads(sys.argv[2])
s = rumoca.Session(roots=[msl])
out = {}
# The library is loaded by a first model that is not timed.
try:
    s.load(sys.argv[3], model=sys.argv[4])
except Exception:
    pass
for path, model in items:
    t = time.perf_counter()
    try:
        s.load(path, model=model)
        out[model] = time.perf_counter() - t
    except Exception as e:
        out[model] = None
print(json.dumps(out))
"""

BINS = [(1, 9), (10, 24), (25, 49), (50, 99), (100, 249), (250, 10**9)]


def file_of(msl: str, model: str) -> str:
    parts = model.split(".")
    for k in range(len(parts), 0, -1):
        base = os.path.join(msl, *parts[:k])
        if os.path.isfile(base + ".mo"):
            return base + ".mo"
        if os.path.isfile(os.path.join(base, "package.mo")) and k < len(parts):
            cand = os.path.join(base, parts[k] + ".mo")
            if os.path.isfile(cand):
                return cand
            return os.path.join(base, "package.mo")
    return os.path.join(msl, "Modelica", "package.mo")


def run_causa(causa, msl, model, timeout):
    with tempfile.TemporaryDirectory() as tmp:
        rep = os.path.join(tmp, "r.json")
        t = time.perf_counter()
        p = subprocess.run(
            [causa, "simulate", "--lib", msl, "--model", model, "-o", os.path.join(tmp, "o.csv"),
             "--report", rep, "--wall-limit", str(timeout)],
            capture_output=True, text=True, timeout=timeout + 30,
        )
        wall = time.perf_counter() - t
        if p.returncode != 0 or not os.path.exists(rep):
            return None
        r = json.load(open(rep))
        ph = {x["phase"]: x["seconds"] for x in r.get("phases", [])}
        exp = r.get("experiment") or {}
        stop, interval, tol = exp.get("stop"), exp.get("interval"), exp.get("tolerance")
        return {
            "compile": sum(ph.get(k, 0) for k in ("parse", "flatten", "dae", "solve")),
            "simulate": ph.get("init", 0) + ph.get("simulate", 0),
            "wall": wall,
            "stop": stop,
            "interval": interval,
            "tolerance": tol,
        }


def run_rumoca(msl, model, stop, interval, tol, timeout):
    t = time.perf_counter()
    try:
        p = subprocess.run(
            [sys.executable, "-c", RUMOCA, msl, file_of(msl, model), model,
             *("-" if v is None else repr(v) for v in (stop, interval, tol))],
            capture_output=True, text=True, timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return {"error": "timeout"}
    wall = time.perf_counter() - t
    if p.returncode != 0:
        tail = (p.stderr.strip().splitlines() or ["?"])[-1]
        return {"error": tail[:200]}
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["wall"] = wall
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--coverage", required=True)
    ap.add_argument("--msl", default=os.path.expanduser("~/causa-data/msl"))
    ap.add_argument("--causa", default="target/release/causa")
    ap.add_argument("--max", type=int, default=1000)
    ap.add_argument(
        "--per-bin",
        type=int,
        help="take at most this many simulating examples from each equation bin (spread over the list) instead of the first --max",
    )
    ap.add_argument("--min-equations", type=int, default=0, help="only examples with at least this many scalar equations")
    ap.add_argument("--timeout", type=float, default=120)
    ap.add_argument("--warm", action="store_true", help="also compare compile times in a warm session")
    ap.add_argument("--json")
    a = ap.parse_args()
    cov = json.load(open(a.coverage))
    n_phases = len(cov["phases"])
    models = [m for m in cov["models"] if m["passed"] == n_phases and (m.get("equations") or 0) >= a.min_equations]
    if a.per_bin:
        picked = []
        for lo, hi in BINS:
            b = [m for m in models if lo <= (m.get("equations") or 0) <= hi]
            step = max(1, len(b) // a.per_bin)
            picked += b[::step][: a.per_bin]
        models = picked
    models = models[: a.max]
    rows = []
    for m in models:
        c = run_causa(a.causa, a.msl, m["name"], a.timeout)
        if c is None:
            continue
        if c.get("stop") is None:
            sys.exit("the causa report has no `experiment` (an older causa): the span to give rumoca is unknown")
        r = run_rumoca(a.msl, m["name"], c["stop"], c.get("interval"), c.get("tolerance"), a.timeout)
        row = {"model": m["name"], "equations": m.get("equations") or 0, "causa": c, "rumoca": r}
        rows.append(row)
        ok = "error" not in r
        print(
            f"{m['name']:70s} n={row['equations']:5d} causa {c['wall']:7.3f}s "
            + (f"rumoca {r['wall']:7.3f}s ratio {r['wall'] / c['wall']:6.1f}x" if ok else f"rumoca: {r['error'][:60]}"),
            flush=True,
        )
    both = [r for r in rows if "error" not in r["rumoca"]]
    print(f"\n{len(rows)} simulated by causa, {len(both)} of them by rumoca too")
    for lo, hi in BINS:
        b = [r for r in both if lo <= r["equations"] <= hi]
        if not b:
            continue
        cold = statistics.median(r["rumoca"]["wall"] / r["causa"]["wall"] for r in b)
        sim = statistics.median(
            r["rumoca"]["simulate"] / max(r["causa"]["simulate"], 1e-6) for r in b
        )
        print(f"  {lo:>4}-{hi if hi < 10**9 else '':<4} n={len(b):3d}  fresh-process ratio (rumoca/causa) median {cold:7.1f}x  simulate-call ratio median {sim:7.1f}x")
    if a.warm and both:
        items = [[file_of(a.msl, r["model"]), r["model"]] for r in both]
        warmup = "Modelica.Blocks.Examples.PID_Controller"
        p = subprocess.run([sys.executable, "-c", RUMOCA_WARM, a.msl, json.dumps(items),
                            file_of(a.msl, warmup), warmup],
                           capture_output=True, text=True, timeout=a.timeout * len(items))
        warm = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 else {}
        by_name = {m["name"]: m for m in cov["models"]}
        print("\nwarm session compile (rumoca Session.load vs causa coverage flatten + dae + solve):")
        for r in both:
            m = by_name[r["model"]]
            ph = dict((k, v) for k, v in m.get("phase_seconds", []))
            c = (m.get("flatten_seconds") or 0) + ph.get("dae", 0) + ph.get("solve", 0)
            r["warm"] = {"causa": c, "rumoca": warm.get(r["model"])}
            print(f"  {r['model']:70s} causa {c:8.4f}s rumoca {warm.get(r['model']) or float('nan'):8.3f}s")
        for lo, hi in BINS:
            b = [r for r in both if lo <= r["equations"] <= hi and r["warm"]["rumoca"] and r["warm"]["causa"] > 0]
            if not b:
                continue
            ratio = statistics.median(r["warm"]["rumoca"] / r["warm"]["causa"] for r in b)
            print(f"  {lo:>4}-{hi if hi < 10**9 else '':<4} n={len(b):3d}  warm compile ratio (rumoca/causa) median {ratio:7.1f}x")
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
