#!/usr/bin/env python3
"""FMU Co-Simulation cost and accuracy on named MSL models: for each model,
`causa codegen --target fmi2|fmi3` builds the FMU, fmpy runs its
Co-Simulation to the experiment's stop time (the FMU's DefaultExperiment:
communication steps of the experiment's Interval, its tolerance; the
FMU's logging on), and the states are compared with `causa simulate` of the same
model at the output times (max |FMU - native| / the native series' range).
Prints per model: the wall time of the fmpy run, the communication steps
(doStep calls) and the wall time per doStep, the FMU's `logStatistics`
line (its integrator's trial steps, the method, the Jacobians) and the
deviation; --json writes the records.

  target/codegen-venv/bin/python bench/fmu_cosim.py --causa target/release/causa \\
      --models Modelica.Electrical.Analog.Examples.Rectifier,Modelica.Electrical.Analog.Examples.CauerLowPassSC

A run longer than --timeout (s) is stopped and reported as such.
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile

RUN = r"""
import json, sys, time
import numpy as np
from fmpy import simulate_fmu, read_model_description
fmu, native, out = sys.argv[1:4]
import csv
rows = list(csv.reader(open(native)))
hdr = [h.strip().strip('"') for h in rows[0]]
data = np.array([[float(v) for v in r] for r in rows[1:]])
md = read_model_description(fmu)
names = [v.derivative.name for v in md.modelVariables if v.derivative is not None]
names = [n for n in names if n in hdr]
stats, errors = [], []
def logger(*args):
    (stats if args[-2] == b"logStatistics" else errors).append(args[-1].decode(errors="replace"))
rec = {"states": len(names)}
t0 = time.perf_counter()
try:
    de = md.defaultExperiment
    kw = {"output_interval": float(de.stepSize)} if de is not None and de.stepSize else {}
    r = simulate_fmu(fmu, fmi_type="CoSimulation", output=names, debug_logging=True, logger=logger, **kw)
except Exception as e:
    rec.update(error=str(e)[:300], messages=errors[-3:])
    json.dump(rec, open(out, "w")); raise SystemExit
rec["wall"] = time.perf_counter() - t0
rec["do_steps"] = len(r) - 1
rec["statistics"] = stats[-1] if stats else None
worst, where = 0.0, None
for n in names:
    col = data[:, hdr.index(n)]
    rng = max(float(np.ptp(col)), 1e-12)
    for k, t in enumerate(r["time"]):
        idx = np.where(np.abs(data[:, 0] - t) <= 1e-9 * max(1.0, abs(t)))[0]
        if len(idx):
            e = min(abs(float(r[n][k]) - data[i, hdr.index(n)]) for i in idx) / rng
            if e > worst:
                worst, where = e, [n, float(t)]
rec.update(max_of_range=worst, at=where)
json.dump(rec, open(out, "w"))
"""


def experiment(causa, msl, model, work):
    """The native result (causa simulate at the experiment's settings)."""
    native = work / "native.csv"
    r = subprocess.run([causa, "simulate", "--model", model, "--lib", msl, "-o", str(native)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        return None, r.stderr.strip().splitlines()[-1:] or ["causa simulate failed"]
    return native, None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--causa", default=os.environ.get("CAUSA_BIN", "target/release/causa"))
    ap.add_argument("--msl", default=os.path.expanduser("~/causa-data/msl"))
    ap.add_argument("--models", required=True, help="comma-separated model names")
    ap.add_argument("--targets", default="fmi2,fmi3")
    ap.add_argument("--timeout", type=int, default=600)
    ap.add_argument("--json")
    args = ap.parse_args()
    records = []
    with tempfile.TemporaryDirectory(prefix="fmu_cosim_") as tmp:
        for model in args.models.split(","):
            work = pathlib.Path(tmp) / model.replace(".", "_")
            work.mkdir()
            ref, why = experiment(args.causa, args.msl, model, work)
            for target in args.targets.split(","):
                rec = {"model": model, "target": target}
                if ref is None:
                    rec["error"] = "native: " + " ".join(why)[:300]
                else:
                    native = ref
                    out = work / target
                    r = subprocess.run([args.causa, "codegen", "--model", model, "--lib", args.msl,
                                        "--target", target, "-o", str(out)], capture_output=True, text=True)
                    fmus = list(out.glob("*.fmu"))
                    if r.returncode != 0 or not fmus:
                        rec["error"] = "codegen: " + (r.stderr.strip().splitlines() or ["failed"])[0][:300]
                    else:
                        res = work / f"{target}.json"
                        try:
                            subprocess.run([sys.executable, "-c", RUN, str(fmus[0]), str(native), str(res)],
                                           timeout=args.timeout, check=False)
                            rec.update(json.loads(res.read_text()))
                        except subprocess.TimeoutExpired:
                            rec["error"] = f"Co-Simulation ran past {args.timeout} s"
                records.append(rec)
                if "error" in rec:
                    print(f"{model} {target}: {rec['error']}")
                else:
                    print(f"{model} {target}: {rec['wall']:.2f} s, {rec['do_steps']} doSteps, "
                          f"{1e3 * rec['wall'] / max(rec['do_steps'], 1):.3f} ms per doStep, "
                          f"max {rec['max_of_range']:.2e} of range vs causa simulate; {rec['statistics']}")
                sys.stdout.flush()
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(records, indent=1))


if __name__ == "__main__":
    main()
