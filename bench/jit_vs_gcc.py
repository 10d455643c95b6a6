#!/usr/bin/env python3
"""The JIT's right-hand side against the same right-hand side compiled by
`gcc -O2` (issue 4: "JIT right-hand-side evaluation within 2x of the same
RHS compiled by gcc -O2 on three MSL models with >= 100 equations").

For each model:
  * causa: `causa codegen --lib MSL --model M --time-rhs N` times N
    evaluations of the Solver IR function at one point on the Cranelift
    JIT and on the interpreter (ns per call), and prints the point and the
    values there. The function is the explicit right-hand side
    `xdot = f(t, x, p)` (form `ode`) or, for a model with algebraic loops
    (no explicit ODE form), the residual form `F(t, x, xdot, y_r, p)` whose
    unknowns y_r are the iterated unknowns of the loops (form `residual`);
  * gcc:   `causa codegen --target embedded-c` emits the same function as
    C99 (`M_rhs`, or `M_residual` with the same rows and unknowns); a
    harness evaluates it at the same point (read by state and unknown
    name) N times, compiled with `gcc -O2 -std=c99`, and prints ns per call
    and the values.
The values of both sides must agree (max relative difference <= 1e-9,
printed) or the model is skipped: the benchmark times the same
mathematical function on both sides, in one process each; the ratio
JIT / gcc is the figure. Models are the examples of COVERAGE.json that
simulate with at least --min-equations scalar equations, largest first,
that the embedded-C target emits; the first --count are measured.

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

#define DIM(n) ((n) > 0 ? (n) : 1)
#define NOUT (%(residual)d ? %(M)s_NX + %(M)s_NR : %(M)s_NX)

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void eval(const double *x, const double *xdot, const double *y, const double *u, const double *p,
                 const double *d, double *out) {
#if %(residual)d
    %(M)s_residual(0.0, x, xdot, y, u, p, d, out);
#else
    (void)xdot;
    (void)y;
    %(M)s_rhs(0.0, x, u, p, d, out);
#endif
}

/* stdin: x[NX], xdot[NX], y[NR] (the point, in the C orders). Prints the
   values at the point, then ns per call. */
int main(void) {
    static double x[DIM(%(M)s_NX)], xdot[DIM(%(M)s_NX)], y[DIM(%(M)s_NR)], u[DIM(%(M)s_NU)], p[DIM(%(M)s_NP)];
    static double d[DIM(%(M)s_ND)];
    static double out[DIM(NOUT)];
    volatile double sink = 0.0;
    long n = %(calls)d, k;
    int i;
    double t0, t1;
    %(M)s_input_start(u);
    %(M)s_default_parameters(p);
    /* The discretes at their start values, as the native timing. */
    %(M)s_discrete_start(d);
    for (i = 0; i < %(M)s_NX; ++i) if (scanf("%%lf", &x[i]) != 1) return 2;
    for (i = 0; i < %(M)s_NX; ++i) if (scanf("%%lf", &xdot[i]) != 1) return 2;
    for (i = 0; i < %(M)s_NR; ++i) if (scanf("%%lf", &y[i]) != 1) return 2;
    eval(x, xdot, y, u, p, d, out);
    for (i = 0; i < NOUT; ++i) printf("%%.17g ", out[i]);
    printf("\n");
    for (k = 0; k < n / 10 + 1; k++) {
        eval(x, xdot, y, u, p, d, out);
        sink += out[0];
    }
    t0 = now();
    for (k = 0; k < n; k++) {
        eval(x, xdot, y, u, p, d, out);
        sink += out[k %% DIM(NOUT)];
    }
    t1 = now();
    printf("%%.3f\n", (t1 - t0) * 1e9 / (double)n);
    return sink == 12345.678 ? 1 : 0;
}
"""

NAMES = r"""
#include <stdio.h>
#include "%(header)s"

int main(void) {
    int i;
    for (i = 0; i < %(M)s_NX; ++i) printf("x %%s\n", %(M)s_STATE_NAMES[i]);
    for (i = 0; i < %(M)s_NR; ++i) printf("y %%s\n", %(M)s_RESIDUAL_UNKNOWN_NAMES[i]);
    return 0;
}
"""


def run(cmd: list[str], timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def measure(causa: str, msl: str, model: str, calls: int, work: str) -> dict | None:
    out = os.path.join(work, model.replace(".", "_"))
    r = run([causa, "codegen", "--lib", msl, "--model", model, "--target", "embedded-c", "-o", out])
    if r.returncode != 0:
        return None
    r = run([causa, "codegen", "--lib", msl, "--model", model, "--time-rhs", str(calls)])
    if r.returncode != 0:
        return None
    t = json.loads(r.stdout)
    residual = t.get("form") == "residual"
    headers = glob.glob(os.path.join(out, "*.h"))
    sources = glob.glob(os.path.join(out, "*.c"))
    if not headers or not sources:
        return None
    text = open(headers[0]).read()
    m = re.search(r"int (\w+)_rhs\(", text)
    if not m:
        return None
    ident = m.group(1)
    args = {"header": os.path.basename(headers[0]), "M": ident, "calls": calls, "residual": int(residual)}
    # The C orders of the states and unknowns, to pass the native point.
    names_c = os.path.join(out, "names.c")
    with open(names_c, "w") as f:
        f.write(NAMES % args)
    exe = os.path.join(out, "names")
    r = run(["gcc", "-O0", "-std=c99", "-o", exe, names_c, *sources, "-lm"])
    if r.returncode != 0:
        print(f"  gcc failed on {model}: {r.stderr[:300]}", file=sys.stderr)
        return None
    listed = run([exe]).stdout.splitlines()
    c_states = [line[2:] for line in listed if line.startswith("x ")]
    c_unknowns = [line[2:] for line in listed if line.startswith("y ")]
    point = t["point"]
    xs = dict(zip(t["state_names"], point["x"]))
    xds = dict(zip(t["state_names"], point["xdot"] or [0.0] * len(t["state_names"])))
    ys = dict(zip(t["unknown_names"], point["y"]))
    if sorted(c_states) != sorted(xs) or (residual and c_unknowns != t["unknown_names"]):
        print(f"  {model}: the C unknowns differ from the Solver IR's, skipped", file=sys.stderr)
        return None
    stdin = " ".join(repr(v) for v in [*(xs[n] for n in c_states), *(xds[n] for n in c_states),
                                       *(ys[n] for n in c_unknowns)])
    harness = os.path.join(out, "harness.c")
    with open(harness, "w") as f:
        f.write(HARNESS % args)
    exe = os.path.join(out, "harness")
    r = run(["gcc", "-O2", "-std=c99", "-o", exe, harness, *sources, "-lm"])
    if r.returncode != 0:
        print(f"  gcc failed on {model}: {r.stderr[:300]}", file=sys.stderr)
        return None
    r = subprocess.run([exe], input=stdin, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        return None
    values_line, ns_line = r.stdout.strip().splitlines()
    c_values = [float(v) for v in values_line.split()]
    native = t["values"]
    if not residual:
        # xdot in the Solver IR's state order.
        by_name = dict(zip(c_states, c_values))
        c_values = [by_name[n] for n in t["state_names"]]
    diff = max(
        (abs(a - b) / max(abs(a), abs(b), 1e-12) for a, b in zip(c_values, native)),
        default=0.0,
    )
    if len(c_values) != len(native) or not diff <= 1e-9:
        print(f"  {model}: the C values differ from the Solver IR's (max relative {diff:.2e}), skipped",
              file=sys.stderr)
        return None
    gcc_ns = float(ns_line)
    per = t["ns_per_call"]
    jit = per.get("cranelift")
    interp = per.get("interpreter")
    if jit is None:
        return None
    return {
        "model": model,
        "form": t.get("form", "ode"),
        "states": t["states"],
        "rows": len(native),
        "instructions": t["instructions"],
        "max_relative_difference": diff,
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
                f"{row['model']:<70} n={row['equations']:>5} {row['form']:<8} rows={row['rows']:>4} "
                f"gcc -O2 {row['gcc_O2_ns']:9.1f} ns  JIT {row['jit_ns']:9.1f} ns  "
                f"interp {row['interpreter_ns']:9.1f} ns  JIT/gcc {row['jit_over_gcc']:5.2f}x",
                flush=True,
            )
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
