#!/usr/bin/env python3
"""Native flip check: simulate each MSL example with two causa binaries and
report, per binary, the wall time, the error if the run failed and the
MAP-LIB agreement (compare_msl.summary: max e_hat, agrees) on the
reference's output grid. A change to the simulator is measured by the
models whose error state or agreement differ between OLD and NEW.

  bench/native_flip.py OLD NEW MODELS.txt OUT.json

MODELS.txt: model names separated by commas or whitespace. MSL and
references: ~/causa-data/msl and ~/causa-data/refres (CAUSA_MSL,
CAUSA_REFRES override). Lines marked FLIP differ in error state or
agreement; OUT.json has every figure."""
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import compare_msl as cm  # noqa: E402


def main():
    old, new, models_file, out_json = sys.argv[1:5]
    models = [m for m in open(models_file).read().replace(",", "\n").split() if m]
    msl = os.environ.get("CAUSA_MSL", os.path.expanduser("~/causa-data/msl"))
    refs = os.environ.get("CAUSA_REFRES", os.path.expanduser("~/causa-data/refres"))
    rows = []
    for ex in models:
        parts = ex.split(".")
        refdir = os.path.join(refs, *parts)
        ref = os.path.join(refdir, parts[-1] + ".csv")
        sig = os.path.join(refdir, "comparisonSignals.txt")
        entry = {"model": ex}
        for tag, binary in (("old", old), ("new", new)):
            with tempfile.TemporaryDirectory() as tmp:
                out = os.path.join(tmp, "r.csv")
                cmd = [binary, "simulate", "--lib", msl, "--model", ex, "-o", out]
                if os.path.exists(ref):
                    _, cols = cm.read_csv(ref)
                    ts = sorted(set(cols["time"]))
                    if len(ts) > 1:
                        cmd += ["--interval", repr((ts[-1] - ts[0]) / (len(ts) - 1))]
                t0 = time.time()
                try:
                    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
                    ok = p.returncode == 0
                    lines = [l for l in p.stderr.splitlines() if l.startswith("error")]
                    err = None if ok else (lines or [f"exit {p.returncode}"])[0]
                except subprocess.TimeoutExpired:
                    ok, err = False, "timeout"
                e = {"wall": round(time.time() - t0, 2), "error": err}
                if ok and os.path.exists(ref) and os.path.exists(sig):
                    s = cm.summary(cm.compare(out, ref, cm.read_signals(sig)))
                    e.update({"agrees": s["agrees"], "e_hat": s["max_e_hat"]})
                entry[tag] = e
        rows.append(entry)
        o, n = entry["old"], entry["new"]
        same = (o["error"] is None) == (n["error"] is None) and o.get("agrees") == n.get("agrees")
        print(f"{ex:80s} old {o['wall']:7.2f}s {o.get('e_hat', o['error'])}  "
              f"new {n['wall']:7.2f}s {n.get('e_hat', n['error'])}{'' if same else '  <-- FLIP'}", flush=True)
        with open(out_json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
