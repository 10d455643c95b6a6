#!/usr/bin/env python3
"""Rumoca's flatten time on MSL examples, for the ratio beside `causa flatten`.

Measurement only: Rumoca 0.10.2 (pip) is the peer; no code is taken from it.

Cold: a fresh `python -c` process per model that creates a `rumoca.Session`
with the MSL root, compiles the model and calls `to_json("flat")`, as a CLI
user runs it (library loading included). Warm: one process, one Session, the
first model compiled once to load the library, then each model timed
(`Session.load` + `to_json("flat")`).

Usage:
    python3 bench/rumoca_flatten.py [--msl DIR] [--cold MODEL] [--cold-runs N]
        [--warm MODEL ...] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

DEFAULT_WARM = [
    "Modelica.Electrical.Analog.Examples.ChuaCircuit",
    "Modelica.Mechanics.Rotational.Examples.CoupledClutches",
    "Modelica.Blocks.Examples.PID_Controller",
    "Modelica.Thermal.HeatTransfer.Examples.TwoMasses",
    "Modelica.Mechanics.Translational.Examples.Damper",
    "Modelica.Electrical.Analog.Examples.CauerLowPassAnalog",
]

ONE = r"""
import sys, time, rumoca
msl, model = sys.argv[1], sys.argv[2]
t = time.perf_counter()
s = rumoca.Session(roots=[msl])
pkg = model.split('.')[0]
path = msl + '/' + pkg + '/package.mo'
try:
    m = s.load(path, model=model)
    m.to_json('flat')
    ok = True
except Exception as e:
    ok = False
    print(type(e).__name__, str(e)[:200], file=sys.stderr)
print(ok, time.perf_counter() - t)
"""


def cold(msl: str, model: str, runs: int) -> dict:
    times = []
    ok = False
    for _ in range(runs):
        t = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-c", ONE, msl, model],
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - t
        ok = out.stdout.strip().startswith("True")
        times.append(wall)
        if not ok:
            sys.stderr.write(out.stderr[-400:])
    return {"model": model, "ok": ok, "seconds": statistics.median(times), "runs": times}


def warm(msl: str, models: list[str]) -> dict:
    import rumoca

    s = rumoca.Session(roots=[msl])
    path = os.path.join(msl, "Modelica", "package.mo")
    out = []
    # First call loads the library; not counted.
    try:
        s.load(path, model=models[0]).to_json("flat")
    except Exception:
        pass
    for m in models:
        t = time.perf_counter()
        try:
            s.load(path, model=m).to_json("flat")
            ok = True
        except Exception:
            ok = False
        out.append({"model": m, "ok": ok, "seconds": time.perf_counter() - t})
    oks = [r["seconds"] for r in out if r["ok"]]
    return {
        "models": out,
        "median_seconds": statistics.median(oks) if oks else None,
    }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--msl", default=os.environ.get("CAUSA_MSL", os.path.expanduser("~/causa-data/msl")))
    ap.add_argument("--cold", default="Modelica.Fluid.Examples.HeatingSystem")
    ap.add_argument("--cold-runs", type=int, default=1)
    ap.add_argument("--warm", nargs="*", default=DEFAULT_WARM)
    ap.add_argument("--json")
    a = ap.parse_args()
    import rumoca

    report = {
        "rumoca_version": rumoca.version(),
        "cold": cold(a.msl, a.cold, a.cold_runs),
        "warm": warm(a.msl, a.warm),
    }
    print(json.dumps(report, indent=2))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(report, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
