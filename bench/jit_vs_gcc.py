#!/usr/bin/env python3
"""The JIT's right-hand side against the same right-hand side compiled by
`gcc -O2` (issue 4: "JIT right-hand-side evaluation within 2x of the same
RHS compiled by gcc -O2 on three MSL models with >= 100 equations").

For each model:
  * causa: `causa codegen --lib MSL --model M --time-rhs N` times N
    evaluations of the Solver IR right-hand side at the start point on the
    Cranelift JIT and on the interpreter (ns per call);
  * gcc:   `causa codegen --target embedded-c` emits the same right-hand
    side as C99; a harness calls `M_rhs(t, x, u, p, xdot)` N times at the
    start point (`M_start`, `M_default_parameters`), compiled with
    `gcc -O2 -std=c99`, and prints ns per call.
Both evaluate the whole explicit right-hand side (algebraics included) at
the same point, repeated, in one process each; the ratio JIT / gcc is the
figure. Models are the examples of COVERAGE.json that simulate with at
least --min-equations scalar equations, largest first, whose ODE form the
embedded-C target emits; the first --count are measured.

Usage:
    python3 bench/jit_vs_gcc.py --coverage COVERAGE.json [--msl DIR]
        [--causa target/release/causa] [--count 3] [--min-equations 100]
        [--calls 200000] [--json OUT]
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import subprocess
import sys
import tempfile

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "%(header)s"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(void) {
    static double x[%(M)s_NX + 1], u[%(M)s_NU + 1], p[%(M)s_NP + 1], xdot[%(M)s_NX + 1];
    volatile double sink = 0.0;
    long n = %(calls)d, k;
    double t0, t1;
    %(M)s_start(x);
    %(M)s_input_start(u);
    %(M)s_default_parameters(p);
    for (k = 0; k < n / 10 + 1; k++) {
        %(M)s_rhs(0.0, x, u, p, xdot);
        sink += xdot[0];
    }
    t0 = now();
    for (k = 0; k < n; k++) {
        %(M)s_rhs(0.0, x, u, p, xdot);
        sink += xdot[k %% (%(M)s_NX > 0 ? %(M)s_NX : 1)];
    }
    t1 = now();
    printf("%%.3f\n", (t1 - t0) * 1e9 / (double)n);
    return sink == 12345.678 ? 1 : 0;
}
"""


def run(cmd: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def measure(causa: str, msl: str, model: str, calls: int, work: str) -> dict | None:
    out = os.path.join(work, model.replace(".", "_"))
    r = run([causa, "codegen", "--lib", msl, "--model", model, "--target", "embedded-c", "-o", out])
    if r.returncode != 0:
        return None
    headers = glob.glob(os.path.join(out, "*.h"))
    sources = glob.glob(os.path.join(out, "*.c"))
    if not headers or not sources:
        return None
    text = open(headers[0]).read()
    m = re.search(r"void (\w+)_rhs\(", text)
    if not m:
        return None
    ident = m.group(1)
    harness = os.path.join(out, "harness.c")
    with open(harness, "w") as f:
        f.write(HARNESS % {"header": os.path.basename(headers[0]), "M": ident, "calls": calls})
    exe = os.path.join(out, "harness")
    r = run(["gcc", "-O2", "-std=c99", "-o", exe, harness, *sources, "-lm"])
    if r.returncode != 0:
        print(f"  gcc failed on {model}: {r.stderr[:300]}", file=sys.stderr)
        return None
    r = run([exe])
    if r.returncode != 0:
        return None
    gcc_ns = float(r.stdout.strip())
    r = run([causa, "codegen", "--lib", msl, "--model", model, "--time-rhs", str(calls)])
    if r.returncode != 0:
        return None
    t = json.loads(r.stdout)
    per = t["ns_per_call"]
    jit = per.get("cranelift")
    interp = per.get("interpreter")
    if jit is None:
        return None
    return {
        "model": model,
        "states": t["states"],
        "instructions": t["instructions"],
        "gcc_O2_ns": gcc_ns,
        "jit_ns": jit,
        "interpreter_ns": interp,
        "jit_over_gcc": jit / gcc_ns,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--coverage", required=True)
    ap.add_argument("--msl", default=os.environ.get("CAUSA_MSL"))
    ap.add_argument("--causa", default="target/release/causa")
    ap.add_argument("--count", type=int, default=3)
    ap.add_argument("--min-equations", type=int, default=100)
    ap.add_argument("--calls", type=int, default=200000)
    ap.add_argument("--json")
    a = ap.parse_args()
    if not a.msl:
        print("give --msl or set CAUSA_MSL", file=sys.stderr)
        return 2
    cov = json.load(open(a.coverage))
    candidates = sorted(
        (m for m in cov["models"] if m.get("passed", 0) >= 6 and (m.get("equations") or 0) >= a.min_equations),
        key=lambda m: -m["equations"],
    )
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for m in candidates:
            if len(rows) >= a.count:
                break
            row = measure(a.causa, a.msl, m["name"], a.calls, work)
            if row is None:
                continue
            row["equations"] = m["equations"]
            rows.append(row)
            print(
                f"{row['model']:<70} n={row['equations']:>5} states={row['states']:>4} "
                f"gcc -O2 {row['gcc_O2_ns']:9.1f} ns  JIT {row['jit_ns']:9.1f} ns  "
                f"interp {row['interpreter_ns']:9.1f} ns  JIT/gcc {row['jit_over_gcc']:5.2f}x",
                flush=True,
            )
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
