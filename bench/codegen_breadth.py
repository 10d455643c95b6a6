#!/usr/bin/env python3
"""Code generation breadth (issue 7 acceptance): every target on every MSL
example that reaches the DAE (the coverage file's `dae` phase passed,
whether or not it simulates). For each (model, target): does it emit or
refuse (with which diagnostic), and does the emitted code pass its
consumer's check:

  casadi-mx, casadi-sx, sympy, jax, onnx, js, embedded-c
      the right-hand side at two points (the initial point, the states of
      the native simulation's first row where it simulates, else the start
      values, and a perturbed one) equals `causa codegen --eval-rhs` within --rtol relative
      beyond an absolute 1e-12 of the point's largest reference der(x)
      (some 4500 ulps of it: the rounding of an exactly zero derivative,
      computed from terms of that size, is not a difference) and beyond
      the uncertainty --eval-rhs reports (a der(x) solved from a residual
      form is known to the rounding of that residual; an explicit one to
      the rounding of the terms it is computed from, twice the running
      error bound of its evaluation: a cancellation to zero at a steady
      state is rounding of its terms' size on every target)
      (embedded-c compiled first with gcc -std=c99 -Wall -Wextra -Werror,
      its discretes those of its own initialization at the point's
      parameters, passed to --eval-rhs too); for a model with events
      (zero crossings, `when`, discretes, sample) embedded-c also
      simulates itself (M_init, fixed RK4 steps with events) and matches
      `causa simulate` at its output points within --sim-tol of each
      series' range (or `causa simulate --tolerance 1e-10`) at some step
      size down to the output interval / 114; it fails when the step has
      converged (dividing it by 1.7 changes the result by less than a
      tenth of that) and still does not match; a model neither matched nor
      converged (stiff for an explicit fixed step) is noted, not decided
      by it); js on a model without states or without a native
      reference point (nothing to compare at the points) simulates itself
      in node (`simulate`, at causa simulate's output
      points and the experiment's tolerance) and its algebraics and
      discretes match `causa simulate` as the html page's must;
  fmi2, fmi3
      fmpy validates the FMU and simulates it (Model Exchange and
      Co-Simulation) to the experiment's stop time with finite results,
      and der(x) through fmpy's low-level API at the two points (set after
      the initialization, read in Event Mode, where the FMU evaluates its
      relations at the point) equals `--eval-rhs` within --rtol (and its
      uncertainty, as above);
  html
      headless chromium loads the page offline, it runs without error, and
      its states and algebraics match `causa simulate` at the output points
      within --sim-tol (1e-3) of each series' range (the page integrates
      at the experiment's tolerance, as `causa simulate`; when they do not
      match, against `causa simulate --tolerance 1e-10`, the accurate
      solution: the two integrators' errors at the experiment's tolerance
      may add up);
  base-modelica, dae-modelica
      causa reparses the output and simulates it to the original's result
      within --sim-tol of each series' range (both at the experiment's
      tolerance; when they do not, both at rtol 1e-10: the reanalysed
      model may step differently, e.g. near events);
  julia-mtk
      emitted only: no Julia toolchain here (README).

Run with the Python of the codegen consumers (tests/codegen/run.sh makes
target/codegen-venv):

  target/codegen-venv/bin/python bench/codegen_breadth.py \
      --coverage bench/out/coverage.json --json bench/out/codegen_breadth.json

Without --coverage it first runs `causa coverage --simulate` (slow) to
find the examples that reach the DAE. A model this build does not simulate
(`--wall-limit`, 60 s) stays in: the right-hand side targets are checked
against `--eval-rhs`, the simulation-based checks (html, base-modelica,
dae-modelica) are unchecked. `--every N` takes a deterministic sample:
every N-th of those models in the coverage file's order (the MSL's),
starting with the first (after --only and --skip). Prints the per-target table; --json
writes every (model, target) outcome.
"""

import argparse
import array
import collections
import csv
import faulthandler
import hashlib
import importlib.util
import json
import math
import os
import pathlib
import pickle
import re
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
TARGETS = ["casadi-mx", "casadi-sx", "sympy", "jax", "onnx", "js", "embedded-c",
           "fmi2", "fmi3", "html", "base-modelica", "dae-modelica", "julia-mtk"]
# The targets whose modules have the event iteration (update; context 1.8).
EVENT_TARGETS = {"casadi-mx", "casadi-sx", "sympy", "jax"}
RHS_TARGETS = {"casadi-mx", "casadi-sx", "sympy", "jax", "onnx", "js", "embedded-c"}


# --cpu-time: every time limit counts the CPU seconds of the process it
# bounds (RLIMIT_CPU for a subprocess, /proc for the worker) instead of
# wall time, so that an outcome does not depend on the machine's load (a
# run at nice 19 beside builds: session 20's fmpy and native runs timed out
# under a load of 13-20 and passed alone). Wall time then only bounds a
# process that waits without computing: WALL_BACKSTOP times the limit.
CPU_TIME = [False]
WALL_BACKSTOP = 50


def _cpu_limit(seconds):
    """A preexec_fn: the child's CPU time limited to `seconds` (SIGXCPU past
    it; the hard limit a few seconds later, SIGKILL)."""
    import resource

    soft = max(1, math.ceil(seconds))

    def limit():
        resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 5))

    return limit


def run(args, timeout=300, **kw):
    """`args` run to its end within `timeout` seconds (CPU seconds with
    --cpu-time): the CompletedProcess; past the limit one with exit 124
    whose stderr says so."""
    wall = timeout
    if CPU_TIME[0]:
        kw["preexec_fn"] = _cpu_limit(timeout)
        wall = timeout * WALL_BACKSTOP
    try:
        r = subprocess.run(args, capture_output=True, text=True, timeout=wall, **kw)
    except subprocess.TimeoutExpired:
        return subprocess.CompletedProcess(args, 124, "", f"timed out after {wall} s")
    if CPU_TIME[0] and r.returncode in (-signal.SIGXCPU, -signal.SIGKILL):
        return subprocess.CompletedProcess(args, 124, r.stdout, f"timed out after {timeout} s of CPU time")
    return r


class Causa:
    def __init__(self, binary, msl):
        self.binary, self.msl = binary, msl

    def __call__(self, *args, timeout=300):
        return run([self.binary, *args, "--lib", self.msl], timeout=timeout)


def first_error(stderr):
    for line in stderr.splitlines():
        if line.startswith("error"):
            return line
    lines = stderr.strip().splitlines()
    return lines[-1] if lines else "no output"


def relative_error(a, b, uncertainty=None, floor=0.0):
    """max over components of the part of |x - y| beyond the allowances,
    relative to max(|x|, |y|) (inf where one is not finite and the other
    is). The allowances are absolute: `uncertainty` (per component of b,
    the reference's uncertainty from `--eval-rhs`: a der(x) solved from a
    residual form is known to the rounding of that residual, an explicit
    one to twice the running error bound of its evaluation, the rounding
    of its terms, which another evaluation order rounds as much; None or
    null: unknown, none) and `floor` (point_floor: the rounding level of the
    point's derivatives). So the test is |x - y| <= rtol max(|x|, |y|) + u
    + floor, the mixed absolute-relative test: -3.6e-15 against 1.7e-27,
    both the rounding of a cancellation that is exactly zero, are equal.
    (Until session 14 the floor bounded the scale from below instead, so
    that an exactly zero derivative had to agree to rtol x 1e-12 of the
    largest, 1e-21 of it, far below its rounding: IMS_Start's zero-sequence
    der(aims.lszero.i), 1.1e-11 in sympy and 0 natively beside
    derivatives of 1.9e5, failed at 3.2e-5.)"""
    worst = 0.0
    allow = uncertainty if uncertainty is not None else [None] * len(b)
    for x, y, u in zip(a, b, allow):
        if x is None or y is None or not (math.isfinite(x) and math.isfinite(y)):
            if not (x is None and y is None) and x != y:
                return math.inf
            continue
        scale = max(abs(x), abs(y))
        excess = abs(x - y) - (u if u is not None and math.isfinite(u) else 0.0) - floor
        if scale > 0 and excess > 0:
            worst = max(worst, excess / scale)
    return worst


def point_floor(ref):
    """The magnitude below which a der(x) at a point is rounding: 1e-12
    (some 4500 ulps) of the largest reference der(x) there (normwise; at
    least 1e-300), an absolute allowance of relative_error. A derivative
    that is exactly zero is computed from values of the size of the
    others, and its rounding differs between evaluation orders (a Newton
    solve, a factored product). (Session 13 took the point's largest
    value, parameters included: a parameter at 1e60 made every comparison
    pass.)"""
    return 1e-12 * max([1e-300] + [abs(v) for v in ref if v is not None and math.isfinite(v)])


def worst_error(got, ref, uncertainty=None):
    """relative_error over the points (the floor of each, the reference's
    uncertainty where given)."""
    unc = uncertainty if uncertainty else [None] * len(ref)
    return max(relative_error(a, b, u, point_floor(b)) for a, b, u in zip(got, ref, unc))


def load_module(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


# ── the consumers of the right-hand side ────────────────────────────────

def vectors(meta, pt):
    return ([pt[n] for n in meta["states"]], [pt[n] for n in meta["inputs"]], [pt[n] for n in meta["parameters"]])


def discrete_vector(meta, pt):
    """d in DISCRETES order: the point's values (the discretes' start values
    unless the point gives others)."""
    return [pt.get(n, meta["values"].get(n, 0.0)) for n in meta.get("discretes", [])]


# The emitted Python modules loaded so far (in the check worker: the
# current model's), by file: the metadata, the right-hand side, the
# initialization and the event checks of a target share one execution of
# its module (until session 15 each loaded it again: a casadi module builds
# its graph, a jax one its functions, on every load).
_MODULES = {}


def python_module(out, ident, target):
    path = out / f"{ident}.py"
    key = str(path.resolve())
    if key not in _MODULES:
        if target == "jax":
            # Before the module runs: its constants are then doubles.
            import jax
            jax.config.update("jax_enable_x64", True)
        stage(f"{target}: loading the module")
        _MODULES[key] = load_module(path, f"b_{ident}_{target.replace('-', '_')}")
    return _MODULES[key]


# Where the check worker writes what it is doing (stage()), read when a
# check overruns its time limit.
STAGE_FILE = [None]


def stage(what):
    """Record the check's current stage (in the worker; a no-op elsewhere)."""
    if STAGE_FILE[0]:
        with open(STAGE_FILE[0], "w") as f:
            f.write(what)


def rhs_casadi(out, ident, meta, points, target="casadi-mx"):
    mod = python_module(out, ident, target)
    if not hasattr(mod, "f"):
        return None  # an implicit DAE: F only
    import numpy as np
    stage(f"{target}: f at the points")
    res = []
    names = mod.f.name_in()
    for pt in points:
        x, u, p = vectors(meta, pt)
        given = {"x": x, "u": u, "p": p, "t": pt["time"], "d": discrete_vector(meta, pt)}
        res.append(np.array(mod.f(*[given[n] for n in names])).ravel().tolist())
    return res


def rhs_sympy(out, ident, meta, points, target="sympy"):
    mod = python_module(out, ident, target)
    stage("sympy: Model()")
    # The module keeps the Model() its initialize and event iteration
    # build their functions from (`_M["model"]`, made on first use): the
    # check's right-hand side takes that one, so Model(), sympy's
    # construction of the whole model's expressions, runs once per check
    # instead of twice (until session 15: once here, once in initialize).
    cache = getattr(mod, "_M", None)
    if isinstance(cache, dict) and "model" in cache:
        m = cache["model"]
    else:
        m = mod.Model()
        if isinstance(cache, dict):
            cache["model"] = m
    stage("sympy: Model().lambdify()")
    f = m.lambdify()
    stage("sympy: evaluating f")
    import inspect
    # f(x, u, p[, t][, d]): lambdify names list arguments by dummies.
    has_d = bool(getattr(mod, "DISCRETES", []))
    uses_t = len(inspect.signature(f).parameters) - 3 - has_d == 1
    res = []
    for pt in points:
        x, u, p = vectors(meta, pt)
        args = [x, u, p] + ([pt["time"]] if uses_t else []) + ([discrete_vector(meta, pt)] if has_d else [])
        res.append([float(v) for v in f(*args)])
    return res


def rhs_jax(out, ident, meta, points, target="jax"):
    import jax
    jax.config.update("jax_enable_x64", True)
    import numpy as np
    mod = python_module(out, ident, target)
    stage("jax: ode_fn at the points")
    res = []
    for pt in points:
        x, u, p = vectors(meta, pt)
        args = (np.array(p, dtype=float), np.array(u, dtype=float))
        if getattr(mod, "DISCRETES", []):
            args += (np.array(discrete_vector(meta, pt), dtype=float),)
        y = mod.ode_fn(pt["time"], np.array(x, dtype=float), args)
        res.append(np.asarray(y, dtype=float).ravel().tolist())
    return res


def check_events(out, ident, target, native):
    """The emitted event iteration against `causa simulate` (MLS 8.6): at the
    start, initial_discretes (and the event iteration at a sample(...)
    instant there) gives the discretes of the result's last row at t0; at
    the result's first event after t0 (a time given twice: the values
    before and after it), update from the values before it, with the `when`
    conditions of the output point before it (the discretes of the event's
    left side), gives the states and discretes after it. Returns (ok,
    detail), or None when the module has no events or the result none."""
    import numpy as np
    if target == "jax":
        import jax
        jax.config.update("jax_enable_x64", True)
    mod = python_module(out, ident, target)
    if not hasattr(mod, "update") or native is None:
        return None
    cols = native.columns(list(mod.STATES) + list(mod.DISCRETES))
    if any(n not in cols for n in mod.STATES):
        return False, "causa simulate's result lacks the state " + next(n for n in mod.STATES if n not in cols)
    # The discretes the result has (not the DAE's auxiliary ones, `$aux0`):
    # compared; the others are the module's own, held from the start to the
    # first event.
    shown = [k for k, n in enumerate(mod.DISCRETES) if n in cols]
    times = [float(t) for t in cols["time"]]
    if not times:
        return None
    u = [mod.INPUT_START[n] for n in mod.INPUTS]
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]

    def row(k, d_own):
        d = np.array(d_own, dtype=float)
        for j in shown:
            d[j] = cols[mod.DISCRETES[j]][k]
        return np.array([cols[n][k] for n in mod.STATES]), d

    def worst(x, d, k):
        xr, dr = row(k, d)
        a = np.append(np.asarray(x, dtype=float), np.asarray(d, dtype=float)[shown])
        b = np.append(xr, dr[shown])
        return float(np.max(np.abs(a - b) / (1 + np.abs(b)), initial=0.0))

    t0 = times[0]
    last0 = max(k for k, t in enumerate(times) if t == t0)
    x0 = np.array([cols[n][0] for n in mod.STATES])
    stage(f"{target}: initial_discretes")
    x, d, status = mod.initial_discretes(t0, x0, u, p)
    if int(status) != 0:
        return False, f"initial_discretes: status {int(status)}"
    if bool(mod.is_time_event(t0, x, d, u, p)):
        stage(f"{target}: update at t0")
        x, d, _c, status = mod.update(t0, x, d, u, p, mod.conditions(t0, x, d, u, p), True)
        if int(status) != 0:
            return False, f"the event iteration at t0: status {int(status)}"
    e0 = worst(x, d, last0)
    detail = f"initial discretes {e0:.1e}"
    if e0 > 1e-6:
        return False, detail
    event = next((k for k in range(last0 + 1, len(times) - 1) if times[k + 1] == times[k]), None)
    if event is None:
        return True, detail + "; no event after t0"
    te = times[event]
    after = max(k for k in range(event, len(times)) if times[k] == te)
    xb, db = row(event, np.asarray(d, dtype=float))
    xp, _ = row(event - 1, db)
    stage(f"{target}: update at the first event (t = {te:.6g})")
    cond = mod.conditions(times[event - 1], xp, db, u, p)
    time_event = bool(mod.is_time_event(te, xb, db, u, p))
    xn, dn, _c, status = mod.update(te, xb, db, u, p, cond, time_event)
    if int(status) != 0:
        return False, detail + f"; the event iteration at t = {te}: status {int(status)}"
    e1 = worst(xn, dn, after)
    kind = "time" if time_event else "state"
    detail += f"; the first event ({kind}, t = {te:.6g}) {e1:.1e}"
    return e1 <= 1e-6, detail


def check_initialize(out, ident, target, native):
    """The emitted initialization against `causa simulate` (MLS 8.6):
    initialize(t0, START, u, p) (and the event iteration at a sample(...)
    instant at t0) gives the states and discretes of the result's last row
    at t0 within 1e-6 (1 + |v|). Returns (ok, detail), or None when the
    module has no initialize or there is no result."""
    import numpy as np
    if target == "jax":
        import jax
        jax.config.update("jax_enable_x64", True)
    mod = python_module(out, ident, target)
    if not hasattr(mod, "initialize") or native is None:
        return None
    discretes = list(getattr(mod, "DISCRETES", []))
    cols = native.columns(list(mod.STATES) + discretes)
    if any(n not in cols for n in mod.STATES):
        return None
    times = [float(t) for t in cols["time"]]
    if not times:
        return None
    t0 = times[0]
    last0 = max(k for k, t in enumerate(times) if t == t0)
    u = [mod.INPUT_START[n] for n in mod.INPUTS]
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    stage(f"{target}: initialize")
    x, d, status, message = mod.initialize(t0, [mod.START[n] for n in mod.STATES], u, p)
    if int(status) != 0:
        return False, f"initialize: status {int(status)} ({message})"
    if discretes and bool(mod.is_time_event(t0, x, d, u, p)):
        x, d, _c, status = mod.update(t0, x, d, u, p, mod.conditions(t0, x, d, u, p), True)
        if int(status) != 0:
            return False, f"initialize: the event iteration at t0: status {int(status)}"
    names = list(mod.STATES) + [n for n in discretes if n in cols]
    got = list(np.asarray(x, dtype=float)) + [float(v) for n, v in zip(discretes, np.asarray(d, dtype=float)) if n in cols]
    worst, at = 0.0, None
    for n, v in zip(names, got):
        ref = float(cols[n][last0])
        e = abs(v - ref) / (1 + abs(ref))
        if not e <= worst:
            worst, at = e, n
    detail = f"initialize {worst:.1e} ({len(mod.FREE_STATES)} free states)" + (f" at {at}" if worst > 1e-6 else "")
    return worst <= 1e-6, detail


def rhs_onnx(out, ident, meta, points):
    import numpy as np
    import onnx
    import onnxruntime as ort
    model = onnx.load(str(out / f"{ident}.onnx"))
    stage("onnx: check_model")
    onnx.checker.check_model(model, full_check=True)
    stage("onnx: onnxruntime session and run")
    sess = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    inputs = {i.name for i in sess.get_inputs()}
    res = []
    for pt in points:
        x, u, p = vectors(meta, pt)
        feed = {"t": np.array([pt["time"]]), "x": np.array(x, dtype=float),
                "u": np.array(u, dtype=float), "p": np.array(p, dtype=float)}
        if "d" in inputs:
            # The discretes (session 20), as rhs_casadi feeds f's d.
            feed["d"] = np.array(discrete_vector(meta, pt), dtype=float)
        res.append(sess.run(["xdot"], feed)[0].tolist())
    return res


def rhs_js(out, ident, meta, points):
    module = (out / f"{ident}.js").resolve().as_uri()
    script = f"""import * as m from {json.dumps(module)};
const pts = {json.dumps(points)};
console.log(JSON.stringify(pts.map((pt) => m.rhs(pt.time, m.STATES.map((n) => pt[n]),
  m.INPUTS.map((n) => pt[n]), m.PARAMETERS.map((n) => pt[n])).map((v) => Number.isFinite(v) ? v : null))));"""
    r = run_node(out, "rhs-check.mjs", script)
    if r.returncode != 0:
        raise RuntimeError(node_error(r.stderr))
    return json.loads(r.stdout)


def run_node(out, name, script, timeout=120):
    """Node on `script`, written to out/name (an ES module): as `node -e`
    the script, which holds the points, exceeded the kernel's limit of one
    argument (128 kB) on large models ("Argument list too long":
    LightningSegmentedTransmissionLine, CCCV_Stack failed in session 16)."""
    path = out / name
    path.write_text(script)
    return run(["node", str(path)], timeout=timeout)


def node_error(stderr):
    """Node's exception line ("SyntaxError: ...") and where it was (the
    first line, "file:line"), or first_error's line (Node's last line is
    its version, "Node.js v20...", which was the detail before)."""
    lines = stderr.strip().splitlines()
    # Playwright's time-outs print without an error name
    # ("page.waitForFunction: Timeout 60000ms exceeded.").
    error = next((ln.strip() for ln in lines
                  if re.match(r"^\w*(Error|Exception)\b", ln) or re.search(r"Timeout \d+ms exceeded", ln)), None)
    if error is None:
        return first_error(stderr) if lines else "no output"
    where = lines[0].strip() if re.search(r":\d+$", lines[0]) else ""
    return error + (f" (at {where.rsplit('/', 1)[-1]})" if where else "")


C_HARNESS = r"""
#include <stdio.h>
#include "{M}.h"
/* Prints the discretes' names ("name ..." lines), then reads points (t,
   x, u, p) from stdin; for each: M_init with the point's parameters (the
   discretes after the initialization: its discrete equations and initial
   event iteration), then der(x) at the point with those discretes ("x"
   line; NaN when an algebraic loop did not converge) and the discretes
   ("d" line; their start values when the initialization failed). */
int main(void)
{{
    static {M}_state s;
    double t, x[{M}_NX + 1], u[{M}_NU + 1], p[{M}_NP + 1], xdot[{M}_NX + 1], d[{M}_ND + 1];
    int i;
    for (i = 0; i < {M}_ND; ++i) printf("name %s\n", {M}_DISCRETE_NAMES[i]);
    while (scanf("%lf", &t) == 1) {{
        for (i = 0; i < {M}_NX; ++i) if (scanf("%lf", &x[i]) != 1) return 2;
        for (i = 0; i < {M}_NU; ++i) if (scanf("%lf", &u[i]) != 1) return 2;
        for (i = 0; i < {M}_NP; ++i) if (scanf("%lf", &p[i]) != 1) return 2;
        if ({M}_ND > 0) {{
            if ({M}_init(&s, 0.0, p) & {M}_ASSERT) {M}_discrete_start(d);
            else for (i = 0; i < {M}_ND; ++i) d[i] = s.v[{M}_VR_D + i];
        }}
        if ({M}_rhs(t, x, u, p, d, xdot)) for (i = 0; i < {M}_NX; ++i) xdot[i] = 0.0 / 0.0;
        printf("x");
        for (i = 0; i < {M}_NX; ++i) printf(" %.17g", xdot[i]);
        printf("\nd");
        for (i = 0; i < {M}_ND; ++i) printf(" %.17g", d[i]);
        printf("\n");
    }}
    return 0;
}}
"""

C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1"]


def c_program(out, ident, name, source, flags=C_FLAGS):
    """Compile the small program `source` (name.c) and link it with the
    emitted model, compiled once per model (model.o, with C_FLAGS: the
    check's -Werror compilation): the right-hand side harness, the
    simulation and the metadata program share it (until session 15 each
    compiled the model's C again, the simulation at -O2: two or three gcc
    runs of a file of up to some MB). Returns the executable."""
    obj = out / "model.o"
    if not obj.exists():
        r = run(["gcc", *C_FLAGS, "-I", str(out), "-c", str(out / f"{ident}.c"), "-o", str(obj)], timeout=300)
        if r.returncode != 0:
            raise RuntimeError("gcc: " + gcc_error(r.stderr))
    (out / f"{name}.c").write_text(source.replace("{M}", ident).replace("{{", "{").replace("}}", "}"))
    exe = out / name
    r = run(["gcc", *flags, "-I", str(out), str(out / f"{name}.c"), str(obj), "-lm", "-o", str(exe)], timeout=300)
    if r.returncode != 0:
        raise RuntimeError(f"gcc ({name}.c): " + gcc_error(r.stderr))
    return exe


def gcc_error(stderr):
    """gcc's first error line (its first line is often only the function's
    context, "In function 'f',"), with the function when given."""
    lines = stderr.strip().splitlines()
    context = next((ln.strip().rstrip(",:") for ln in lines if "In function" in ln), "")
    error = next((ln.strip() for ln in lines if "error:" in ln), lines[0] if lines else "failed")
    error = re.sub(r"\S*/([^/\s]+:\d+)", r"\1", error)  # the file's name, not its folder
    return error + (f" ({context})" if context and context not in error else "")


def rhs_c_discretes(out, ident, meta, points):
    """der(x) of the C target at the points, and the discretes it used
    there ({name: value} per point, from M_init with the point's
    parameters)."""
    exe = c_program(out, ident, "harness", C_HARNESS)
    # The C target's own vectors: the Python targets, whose metadata the
    # points follow, hold a table object's data as constants (session 20),
    # the C targets as parameters (CCCV_CellRC: the harness read too few
    # values and exited 2); those take the C target's values.
    own = metadata(out, "embedded-c", ident)
    lines = []
    for pt in points:
        names = own["states"] + own["inputs"] + own["parameters"]
        values = [pt["time"], *(pt.get(n, own["values"][n]) for n in names)]
        lines.append(" ".join(repr(float(v)) for v in values))
    r = run([str(exe)], input="\n".join(lines) + "\n", timeout=120)
    if r.returncode != 0:
        raise RuntimeError(f"harness exit {r.returncode}")
    out_lines = r.stdout.splitlines()
    names = [line[5:] for line in out_lines if line.startswith("name ")]
    xdot = [[float(v) for v in line.split()[1:]] for line in out_lines if line.startswith("x")]
    discretes = [dict(zip(names, (float(v) for v in line.split()[1:]))) for line in out_lines if line.startswith("d")]
    return xdot, discretes


def rhs_c(out, ident, meta, points):
    return rhs_c_discretes(out, ident, meta, points)[0]


C_SIM = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "{M}.h"
/* argv: h, stop, dt. M_init, then M_step_rk4 steps of at most h to every
   output point k dt (after the event iteration at an event there): a CSV
   of the states and discretes (a model with neither: of its algebraics,
   the only trajectories it has). Exit 3: the initialization failed, 4: a
   step failed (the rows so far are printed), 5: terminate(). */
int main(int argc, char **argv)
{{
    static {M}_state s;
    double h, stop, dt;
    int k, n, i, status;
    if (argc < 4) return 2;
    h = atof(argv[1]);
    stop = atof(argv[2]);
    dt = atof(argv[3]);
    status = {M}_init(&s, 0.0, 0);
    if (status & {M}_ASSERT) {{
        fprintf(stderr, "%s\n", s.message);
        return 3;
    }}
    printf("time");
    for (i = 0; i < {M}_NX; ++i) printf(",%s", {M}_STATE_NAMES[i]);
    for (i = 0; i < {M}_ND; ++i) printf(",%s", {M}_DISCRETE_NAMES[i]);
    if ({M}_NX + {M}_ND == 0) for (i = 0; i < {M}_NZ; ++i) printf(",%s", {M}_ALGEBRAIC_NAMES[i]);
    printf("\n");
    n = (int)floor(stop / dt + 0.5);
    for (k = 0; k <= n && !(status & {M}_TERMINATE); ++k) {{
        const double tk = k == n ? stop : k * dt;
        while (s.v[{M}_VR_TIME] < tk - 1e-12 * fmax(1.0, fabs(tk)) && !(status & {M}_TERMINATE)) {{
            status = {M}_step_rk4(&s, fmin(h, tk - s.v[{M}_VR_TIME]));
            if (status & {M}_ASSERT) {{
                fprintf(stderr, "t = %.17g: %s\n", s.v[{M}_VR_TIME], s.message);
                return 4;
            }}
        }}
        printf("%.17g", s.v[{M}_VR_TIME]);
        for (i = 0; i < {M}_NX; ++i) printf(",%.17g", s.v[{M}_VR_X + i]);
        for (i = 0; i < {M}_ND; ++i) printf(",%.17g", s.v[{M}_VR_D + i]);
        if ({M}_NX + {M}_ND == 0) for (i = 0; i < {M}_NZ; ++i) printf(",%.17g", s.v[{M}_VR_Z + i]);
        printf("\n");
    }}
    return status & {M}_TERMINATE ? 5 : 0;
}}
"""


def c_simulate(exe, h, stop, dt, timeout):
    """The C_SIM result as {name: [values]}, or a string saying why not."""
    r = run([str(exe), *(repr(float(v)) for v in (h, stop, dt))], timeout=timeout)
    if r.returncode == 124 and "timed out after" in r.stderr:
        return f"over {timeout} s"
    if r.returncode not in (0, 5):
        return f"exit {r.returncode}: {r.stderr.strip()[:150]}"
    lines = r.stdout.strip().splitlines()
    names = lines[0].split(",")
    rows = [[float(v) for v in line.split(",")] for line in lines[1:]]
    return {n: [row[i] for row in rows] for i, n in enumerate(names)}


def output_interval(times):
    """The output interval of a result's times: the most frequent spacing
    of the whole result (event instants add rows between the output
    points; in the first 200 rows of SinglePhaseTwoLevel_RL, all that was
    counted until session 20, a cluster of commutation events 2.4e-11 s
    apart outnumbered the 2e-4 s grid, and h = 3e-12 s left no common
    output point). The last time when there is no spacing."""
    steps = collections.Counter(round(b - a, 12) for a, b in zip(times, times[1:]) if b > a)
    return steps.most_common(1)[0][0] if steps else float(times[-1])


def sim_c(out, ident, native_sim, tol, tight=None, timeout=60):
    """The C target's own simulation (M_init, fixed RK4 steps with events)
    against `causa simulate` at its output points (states and discretes,
    the algebraics of a model with neither,
    within tol of each series' range; when they differ, against `causa
    simulate --tolerance 1e-10` too: the native result's own error at the
    experiment's tolerance may exceed tol), at h and h/1.7 from h = the
    output interval / 8, divided by 1.7 at most four more times: the finer
    result matches (pass), or the two differ by less than tol / 10 (the
    fixed step's error is then about that: converged) and the finer one
    does not match (fail). Returns (ok, detail): ok None when no step size decided
    (a stiff model for an explicit fixed step, or one slower than
    `timeout`)."""
    exe = c_program(out, ident, "sim", C_SIM)
    times = native_sim.columns([])["time"]
    stop = float(times[-1])
    dt = output_interval(times)
    # Successive step sizes in the ratio 1.7, not 2: the last step before
    # a located event (shortened to end there) then differs between the
    # two (with halved steps on the output grid it is often the same
    # step, whose error the comparison would not see).
    ratio = 1.7
    h = dt / 8
    fine = c_simulate(exe, h, stop, dt, timeout)
    why = ""
    for _ in range(5):
        coarse, fine = fine, c_simulate(exe, h / ratio, stop, dt, timeout)
        if isinstance(coarse, str) or isinstance(fine, str):
            why = coarse if isinstance(coarse, str) else fine
            if why.startswith("exit 3"):
                return False, "M_init: " + why
            if why.startswith("over"):
                break  # a smaller step only takes longer
            h /= ratio
            continue
        names = [n for n in fine if n != "time"]
        study, _ = compare_results(coarse, fine, names, tol)
        first = {}
        worst, compared = compare_results(fine, native_sim.columns(names), names, tol, stats=first)
        if compared == 0:
            return False, "no common output points with causa simulate"
        against, note = "causa simulate", worst_at(first)
        if worst > tol and tight is not None and tight() is not None:
            stats = {}
            skip = tight.unresolved(names, tol) if hasattr(tight, "unresolved") else None
            w2, c2 = compare_results(fine, tight().columns(names), names, tol, floor=TIGHT_ATOL, atol=TIGHT_ATOL,
                                     skip=skip, stats=stats)
            if c2 and w2 < worst:
                worst, compared, against = w2, c2, "causa simulate --tolerance 1e-10"
                note = worst_at(stats) + resolved_note(stats)
        detail = (f"RK4 h = {h / ratio:.3g}: max {worst:.2e} of range vs {against} ({compared} values; "
                  f"h vs h/{ratio} {study:.1e}){note}")
        if worst <= tol:
            return True, detail
        if study <= tol / 10:
            return False, detail
        why = f"h {h:.3g} vs h/{ratio} differ by {study:.2e} of range, {worst:.2e} from {against}"
        h /= ratio
    return None, f"the fixed step did not converge down to h = {h:.3g} ({why})"


RHS = {"casadi-mx": rhs_casadi, "casadi-sx": lambda *a: rhs_casadi(*a, target="casadi-sx"), "sympy": rhs_sympy, "jax": rhs_jax,
       "onnx": rhs_onnx, "js": rhs_js, "embedded-c": rhs_c}


def metadata(out, target, ident):
    """Names and values in vector order from an emitted module."""
    if target in ("casadi-mx", "casadi-sx", "sympy", "jax"):
        mod = python_module(out, ident, target)
        return {"states": list(mod.STATES), "inputs": list(mod.INPUTS), "parameters": list(mod.PARAMETERS),
                "discretes": list(getattr(mod, "DISCRETES", [])),
                "values": {**{n: mod.START.get(n) for n in mod.STATES}, **{n: mod.INPUT_START.get(n) for n in mod.INPUTS},
                           **dict(mod.PARAMETER_VALUES), **dict(getattr(mod, "DISCRETE_START", {}))}}
    if target == "onnx":
        import onnx
        m = onnx.load(str(out / f"{ident}.onnx"))
        meta = {p.key: p.value for p in m.metadata_props}
        names = {k: json.loads(meta["causa." + k]) for k in ["states", "inputs", "parameters"]}
        values = dict(zip(names["states"], json.loads(meta["causa.start"])))
        values.update(zip(names["inputs"], json.loads(meta["causa.input_start"])))
        values.update(zip(names["parameters"], json.loads(meta["causa.parameter_values"])))
        # The discretes, the graph's input d (session 20), at their start values.
        names["discretes"] = json.loads(meta.get("causa.discretes", "[]"))
        values.update(zip(names["discretes"], json.loads(meta.get("causa.discrete_start", "[]"))))
        return {**names, "values": values}
    if target == "embedded-c":
        # The C arrays of names, start and parameter values, printed by a
        # small program (the breadth's own metadata for models that only
        # the C target of these emits).
        exe = c_program(out, ident, "meta", C_META)
        meta = {"states": [], "inputs": [], "parameters": [], "values": {}}
        for line in run([str(exe)], timeout=60).stdout.splitlines():
            kind, value, name = line.split(" ", 2)
            meta[kind].append(name)
            meta["values"][name] = float(value)
        return meta
    if target == "js":
        # The module's own name lists and values (models with discrete
        # variables, which only the js target of these emits).
        module = (out / f"{ident}.js").resolve().as_uri()
        script = f"""import * as m from {json.dumps(module)};
console.log(JSON.stringify({{states: m.STATES, inputs: m.INPUTS, parameters: m.PARAMETERS,
  values: {{...m.START, ...m.INPUT_START, ...m.PARAMETER_VALUES}}}}));"""
        r = run_node(out, "metadata.mjs", script)
        if r.returncode != 0:
            raise RuntimeError(node_error(r.stderr))
        return json.loads(r.stdout)
    return None


C_META = r"""
#include <stdio.h>
#include "{M}.h"
int main(void)
{{
    double x[{M}_NX + 1], u[{M}_NU + 1], p[{M}_NP + 1];
    int i;
    {M}_start(x);
    {M}_input_start(u);
    {M}_default_parameters(p);
    for (i = 0; i < {M}_NX; ++i) printf("states %.17g %s\n", x[i], {M}_STATE_NAMES[i]);
    for (i = 0; i < {M}_NU; ++i) printf("inputs %.17g %s\n", u[i], {M}_INPUT_NAMES[i]);
    for (i = 0; i < {M}_NP; ++i) printf("parameters %.17g %s\n", p[i], {M}_PARAMETER_NAMES[i]);
    return 0;
}}
"""


def points_for(meta, model, initial=None, draws=1):
    """The initial point and one perturbed by up to 5 % (+ 0.01), seeded by
    the model name so reruns are identical. The states of the initial
    point (and its time) are `initial` (the native simulation's first row,
    the model's initialization, MLS 8.6) where it gives them: a state's start value
    need not be in the model's domain when the initial equations fix it
    (a tank's mass from its level: `T = H / (m * cp)` at the start m = 0).
    A perturbation that overflows (a parameter at `Modelica.Constants.inf`,
    the largest double) keeps the value. `draws` > 1: that many perturbed
    points, each of half the previous one's perturbation (the candidates
    of `reference_points`)."""
    import random
    rng = random.Random(int(hashlib.sha256(model.encode()).hexdigest()[:8], 16))
    base = {"time": 0.0}
    for n, v in meta["values"].items():
        base[n] = float(v) if v is not None else 0.0
    for n, v in (initial or {}).items():
        if n in base and math.isfinite(v):
            base[n] = v

    def perturbed(v, rel, absolute):
        p = v * (1 + rng.uniform(-rel, rel)) + (rng.uniform(-absolute, absolute) if absolute else 0.0)
        return p if math.isfinite(p) else v

    points = [base]
    for k in range(draws):
        f = 0.5 ** k
        pert = {"time": base["time"] + 0.1 * f}
        for n in meta["states"] + meta["inputs"]:
            pert[n] = perturbed(base[n], 0.05 * f, 0.01 * f)
        for n in meta["parameters"]:
            pert[n] = perturbed(base[n], 0.02 * f, 0.0)
        # The discretes (Python targets, template context 1.8) at their start
        # values in both points: an argument of the right-hand side.
        for n in meta.get("discretes", []):
            pert[n] = base[n]
        points.append(pert)
    return points


def reference_points(meta, model, initial, native_at):
    """The check's points and `--eval-rhs` there: (points, xdot,
    uncertainty, note). The initial point and the perturbed one of
    points_for; where the native residual form has no solution for der(x)
    at the perturbed point (ideal switches: a piecewise-linear residual
    whose branches, the relations at the point, admit no consistent
    solution there; ThyristorBridge2mPulse_RLV's Newton stalls at a
    residual of 237), the next of two more draws with half the
    perturbation each that has one, else the initial point alone: the
    right-hand side is compared where it is defined, and the detail says
    which points were used. (points, None, [], note) when the initial
    point has none either."""
    unc = []
    # The draws are seeded by the model: the first two are points_for's.
    cands = points_for(meta, model, initial, draws=3)
    pts = cands[:2]
    xdot = native_at(pts, unc)
    if xdot is not None:
        return pts, xdot, unc, ""
    base_xdot = native_at(cands[:1], unc)
    if base_xdot is None:
        return pts, None, [], ""
    base_unc = list(unc)
    for k, pert in enumerate(cands[2:], start=1):
        xdot = native_at([cands[0], pert], unc)
        if xdot is not None:
            return [cands[0], pert], xdot, unc, (f"; no native der(x) at the perturbed point, checked at one with "
                                                f"{0.5 ** k:g} of its perturbation")
    return cands[:1], base_xdot, base_unc, "; no native der(x) at the perturbed points: checked at the initial point only"


# ── simulation-based consumers ──────────────────────────────────────────

class CsvResult:
    """A `causa simulate -o FILE.csv` result. Its values are read once, as
    one matrix of doubles (numpy's parser), and every `columns` call
    returns views of it: a large example's result (IMS_Start: 15,000 rows
    of 1,307 signals, 250 MB of text) was parsed again by the csv module
    for every check (some twenty passes of 14 s each per model). A result
    too large to hold (over CACHE_BYTES of text) is read as a stream, only
    the columns asked for."""

    CACHE_BYTES = 600_000_000

    def __init__(self, path):
        self.path = pathlib.Path(path)
        with open(self.path, newline="") as f:
            first = next(csv.reader(f), [])
        self.header = [h.strip().strip('"').replace("'", "") for h in first]
        self.index = {h: i for i, h in enumerate(self.header)}
        self._matrix = None

    def __contains__(self, name):
        return name in self.index

    def names(self):
        return [h for h in self.header if h != "time"]

    def matrix(self):
        """Every value as a (rows, columns) array, or None when the file is
        too large to hold (or not numeric text numpy reads)."""
        if self._matrix is None and self.path.stat().st_size <= self.CACHE_BYTES:
            import numpy as np
            import warnings
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # an empty result: no rows
                    m = np.loadtxt(self.path, delimiter=",", skiprows=1, ndmin=2, dtype=float)
            except ValueError:
                m = None
            if m is not None and m.size == 0:
                m = np.zeros((0, len(self.header)))
            if m is not None and m.shape[1] == len(self.header):
                self._matrix = m
        return self._matrix

    def columns(self, names):
        """{"time": ..., name: ...} for those of `names` the result has
        (arrays of doubles)."""
        keep = ["time"] + [n for n in dict.fromkeys(names) if n in self.index and n != "time"]
        keep = [n for n in keep if n in self.index]
        m = self.matrix()
        if m is not None:
            return {n: m[:, self.index[n]] for n in keep}
        cols = {n: array.array("d") for n in keep}
        pick = [(self.index[n], cols[n]) for n in cols]
        with open(self.path, newline="") as f:
            rows = csv.reader(f)
            next(rows, None)
            for row in rows:
                if row:
                    for i, col in pick:
                        col.append(float(row[i]))
        return cols

    def first_row(self, names):
        """{name: value} of the first row (the initial point) for those of
        `names` the result has."""
        with open(self.path, newline="") as f:
            rows = csv.reader(f)
            next(rows, None)
            row = next(rows, None)
        if not row:
            return {}
        return {n: float(row[self.index[n]]) for n in names if n in self.index}


def wall_limit_args(wall_limit):
    """causa simulate's `--wall-limit`: the limit itself, or with --cpu-time
    its wall backstop (the CPU limit is the process's, sim_timeout)."""
    return ["--wall-limit", str(wall_limit * WALL_BACKSTOP if CPU_TIME[0] else wall_limit)]


def sim_timeout(wall_limit):
    """run's limit of a `causa simulate` bounded by `wall_limit`: 300 s of
    wall time beyond causa's own limit, or with --cpu-time `wall_limit` CPU
    seconds plus the translation's (a few seconds)."""
    return wall_limit + 10 if CPU_TIME[0] else 300


def simulate_to(causa, model, path, *extra, wall_limit=120):
    """`causa simulate` of `model` into `path` (CSV): the CsvResult, or the
    failed process."""
    r = causa("simulate", "--model", model, *extra, *wall_limit_args(wall_limit), "-o", str(path),
              timeout=sim_timeout(wall_limit))
    return CsvResult(path) if r.returncode == 0 else r


def compare_results(a, b, names, tol, floor=1e-12, atol=0.0, skip=None, stats=None):
    """max over names of max |a - b| / scale at the common times, the scale
    of a series its largest magnitude in b, at least `floor`; a difference
    of at most `atol` (the absolute error bound of b: its run's absolute
    tolerance) counts as 0. At an event
    instant a result may hold the values before and after the event (two
    rows of one time): either matches. Times are matched to 1e-9 of b's
    span (NandGate's 1e-7 s at 1e-11 steps: rounded to 1e-9 s, a hundred
    output points were one time and any of them matched). Returns (worst,
    compared values). Vectorized over each series (session 14: IMS_Start's
    12 million values took minutes in a Python loop). `skip` ({name:
    boolean array over b's rows}, TightReference.unresolved) leaves out the
    values of a whose every row of b at that time is marked; `stats`
    (a dict) receives their count ("skipped", and per series in
    "skipped_names")."""
    import numpy as np
    pairs = common_points(a["time"], b["time"])
    ia, ib = pairs
    worst, compared = 0.0, 0
    for n in names:
        if n not in a or n not in b or not len(ia):
            continue
        bn = np.asarray(b[n], dtype=float)
        scale = max(float(np.max(np.abs(bn))) if len(bn) else 0.0, floor)
        va = np.asarray(a[n], dtype=float)[ia]
        wb, rows = bn[ib], ib
        if skip is not None and n in skip:
            keep = ~np.all(skip[n][ib], axis=1)
            if stats is not None and not np.all(keep):
                stats["skipped"] = stats.get("skipped", 0) + int(np.sum(~keep))
                stats.setdefault("skipped_names", {})[n] = int(np.sum(~keep))
            va, wb, rows = va[keep], wb[keep], rows[keep]
        compared += len(va)
        if not (np.all(np.isfinite(va)) and np.all(np.isfinite(wb))):
            return math.inf, compared
        diff = np.min(np.abs(va[:, None] - wb), axis=1)
        diff[jump_sides(va, bn, rows, tol * scale, 0.1 * scale)] = 0.0
        diff[diff <= atol] = 0.0
        if len(diff):
            k = int(np.argmax(diff))
            if diff[k] / scale > worst:
                worst = float(diff[k]) / scale
                if stats is not None:
                    # Where the worst difference is (the detail's "at").
                    stats["worst_at"] = (n, float(b["time"][rows[k, 0]]), float(va[k]), float(wb[k, 0]))
    return worst, compared


def worst_at(stats):
    """The detail's note on where a comparison's worst difference is."""
    if "worst_at" not in stats:
        return ""
    n, t, va, vb = stats["worst_at"]
    return f" (worst {n} at t = {t:.9g}: {va:.6g} against {vb:.6g})"


def jump_sides(va, bn, ib, tol, jump):
    """Where a and b sample a jump of b from opposite sides: a boolean
    array over va. A series that jumps between two output points (an angle
    through its branch cut at ±π, atan2 of a rounding zero: session 21,
    SMPM_NoLoad's dae-modelica re-simulation has toDeg.u = -π at t = 0.015
    where causa simulate has +π, the neighbours -3.11 and +3.11 in both)
    sampled at one of them holds one side's limit there; either is the
    series' value at that instant. Each side's limit is b's linear
    extrapolation from its two samples on that side (L from rows k-2, k-1
    before the first row at that time, R from k+1, k+2 after the last);
    where L and R differ by more than `jump` (a jump, not a slope: for a
    continuous series both are b's value within the grid's curvature) and
    a matches one of them and b the other within `tol`, they agree.
    `ib` is common_points' array of b's rows at a's points."""
    import numpy as np
    n = len(bn)
    first, last = ib[:, 0], ib[:, -1]
    ok = (first >= 2) & (last + 2 < n)
    out = np.zeros(len(va), dtype=bool)
    if n < 5 or not np.any(ok):
        return out
    f, l_, v = first[ok], last[ok], va[ok]
    left = 2.0 * bn[f - 1] - bn[f - 2]
    right = 2.0 * bn[l_ + 1] - bn[l_ + 2]
    here = bn[f]
    sides = (np.abs(left - right) > jump) & (
        ((np.abs(v - left) <= tol) & (np.abs(here - right) <= tol))
        | ((np.abs(v - right) <= tol) & (np.abs(here - left) <= tol)))
    out[np.flatnonzero(ok)[sides]] = True
    return out


def common_points(ta, tb):
    """The output times of a that b has (matched to 1e-9 of b's span):
    (indices into a, an array of b's rows at each, padded by repeating the
    first where b has fewer rows at that time than at another)."""
    import numpy as np
    times = list(tb)
    span = (max(times) - min(times)) if len(times) else 0.0
    span = span if span > 0 else 1.0

    def key(t):
        return round(t / span, 9)

    index = collections.defaultdict(list)
    for k, t in enumerate(times):
        index[key(t)].append(k)
    ia, rows = [], []
    for k, t in enumerate(ta):
        ks = index.get(key(t))
        if ks:
            ia.append(k)
            rows.append(ks)
    width = max((len(r) for r in rows), default=1)
    ib = np.array([r + [r[0]] * (width - len(r)) for r in rows], dtype=int).reshape(len(rows), width)
    return np.array(ia, dtype=int), ib


def check_fmu(out, target, meta=None, points=None, native_xdot=None, native_at=None, native_sim=None, tol=1e-3,
              tight=None, native_unc=None):
    """fmpy validates the FMU and simulates it (ME and CS) to finite
    results; with a native simulation, both results match it at the common
    output points within `tol` of each series' range (the variables both
    have: states, algebraics, discretes; when they do not at the
    experiment's tolerance, against `causa simulate --tolerance 1e-10`,
    the FMU then at rtol 1e-10 too, in both interfaces); with a native reference, der(x) through fmpy's low-level API
    at the points (parameters set before initialization, then the states,
    inputs and time) equals it within --rtol, beyond the reference's
    uncertainty as for the other right-hand side targets (`native_unc`).
    With discrete variables the FMU's values after the initialization (its
    discrete equations at the start) are part of the point:
    `native_at(points, unc)` evaluates the native right-hand side at the
    points with them (and its uncertainty there into the list `unc`)."""
    (fmu,) = out.glob("*.fmu")
    sim = None
    if native_sim is not None:
        times = native_sim.columns([])["time"]
        stop = float(times[-1]) if len(times) else None
        # The output interval: the most frequent gap between the first
        # native output times (the experiment's Interval; the smallest gap
        # is one to an event row, whose multiples miss the native output
        # times: Rectifier's 3.2e-7 s gave 315,818 communication steps that
        # met the native grid at a few points only).
        gaps = collections.Counter(round(b - a, 12) for a, b in zip(times[:50], times[1:51]) if b > a)
        interval = max(gaps, key=lambda g: (gaps[g], g)) if gaps else None
        sim = out / "fmu_sim.json"
        sim.write_text(json.dumps({"names": native_sim.names(), "stop": stop, "interval": interval}))
    ref = None
    if meta is not None and native_xdot is not None and meta["states"]:
        ref = out / "fmu_points.json"
        ref.write_text(json.dumps({"meta": meta, "points": points}))
    code = f"""
import json, math, numpy as np
from fmpy import simulate_fmu, extract, read_model_description
from fmpy.validation import validate_fmu
problems = validate_fmu({str(fmu)!r})
if problems:
    print(json.dumps({{"ok": False, "why": "fmpy validation: " + str(problems[0])[:200]}})); raise SystemExit
sim = {str(sim) if sim else None!r}
md0 = read_model_description({str(fmu)!r})
kw, names = {{}}, None
if sim:
    spec = json.load(open(sim))
    # The states and the discretes (what the event iteration changes).
    states = {{v.derivative.name for v in md0.modelVariables if v.derivative is not None}}
    have = {{v.name for v in md0.modelVariables if v.causality in ("local", "output")
             and (v.variability == "discrete" or v.name in states)}}
    names = [n for n in spec["names"] if n in have]
    kw = {{"stop_time": spec["stop"], "output": names}}
    if spec["interval"]:
        kw["output_interval"] = spec["interval"]
tight = {bool(tight)!r} and len(__import__("sys").argv) > 1
for kind in ["ModelExchange", "CoSimulation"]:
    extra = {{"relative_tolerance": 1e-10}} if tight else {{}}
    r = simulate_fmu({str(fmu)!r}, fmi_type=kind, **kw, **extra)
    values = np.array([list(row)[1:] for row in r], dtype=float)
    if values.size and not np.all(np.isfinite(values)):
        print(json.dumps({{"ok": False, "why": kind + ": non-finite results"}})); raise SystemExit
    if names:
        cols = {{"time": [float(v) for v in r["time"]]}}
        for n in names:
            cols[n] = [float(v) for v in r[n]]
        json.dump(cols, open({str(out)!r} + "/fmu-" + kind + ".json", "w"))
ref = {str(ref) if ref else None!r}
xdot = None
discretes = None
if ref:
    import ctypes
    d = json.load(open(ref))
    meta = d["meta"]
    md = read_model_description({str(fmu)!r})
    vr = {{v.name: v.valueReference for v in md.modelVariables}}
    unzipped = extract({str(fmu)!r})
    xdot = []
    discretes = []
    for pt in d["points"]:
        if {target!r} == "fmi2":
            from fmpy.fmi2 import FMU2Model as Model
        else:
            from fmpy.fmi3 import FMU3Model as Model
        me = Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier,
                   instanceName="breadth")
        me.instantiate()
        set_real = me.setReal if {target!r} == "fmi2" else me.setFloat64
        get_real = me.getReal if {target!r} == "fmi2" else me.getFloat64
        if {target!r} == "fmi2":
            me.setupExperiment(startTime=0.0)
        if meta["parameters"]:
            set_real([vr[n] for n in meta["parameters"]], [pt[n] for n in meta["parameters"]])
        me.enterInitializationMode()
        me.exitInitializationMode()
        me.enterContinuousTimeMode()
        me.setTime(pt["time"])
        n = len(meta["states"])
        me.setContinuousStates((ctypes.c_double * n)(*[pt[s] for s in meta["states"]]), n)
        if meta["inputs"]:
            set_real([vr[k] for k in meta["inputs"]], [pt[k] for k in meta["inputs"]])
        # Event Mode: the point is a jump from the initialization, so the
        # FMU evaluates its relations there (Continuous-Time Mode holds them
        # at their values of the last event, MLS 8.5), as --eval-rhs does.
        me.enterEventMode()
        xdot.append([float(v) for v in get_real([vr["der(" + s + ")"] for s in meta["states"]])])
        values = {{}}
        for v in md.modelVariables:
            if v.variability != "discrete" or v.causality not in ("local", "output"):
                continue
            if v.type in ("Real", "Float64"):
                values[v.name] = float(get_real([v.valueReference])[0])
            elif v.type == "Boolean":
                values[v.name] = float(bool(me.getBoolean([v.valueReference])[0]))
            else:
                get_int = me.getInteger if {target!r} == "fmi2" else me.getInt32
                values[v.name] = float(get_int([v.valueReference])[0])
        discretes.append(values)
        me.terminate()
        me.freeInstance()
has_discretes = any(v.variability == "discrete" and v.causality in ("local", "output") for v in md0.modelVariables)
print(json.dumps({{"ok": True, "why": "validated; ME and CS simulated", "xdot": xdot, "discretes": discretes,
                  "has_discretes": has_discretes}}))
"""
    r = run([sys.executable, "-c", code], timeout=FMU_TIMEOUT[0])
    if r.returncode != 0 or not r.stdout.strip():
        return False, "fmpy: " + (r.stderr.strip().splitlines() or ["crashed"])[-1][:200]
    d = json.loads(r.stdout.strip().splitlines()[-1])
    if not d["ok"]:
        return False, d["why"]
    note = ""
    if sim is not None:
        rerun = []
        for kind in ["ModelExchange", "CoSimulation"]:
            path = out / f"fmu-{kind}.json"
            if not path.exists():
                continue
            got = json.loads(path.read_text())
            names = [n for n in got if n != "time"]
            first = {}
            worst, compared = compare_results(got, native_sim.columns(names), names, tol, stats=first)
            at = worst_at(first)
            if worst > tol and tight is not None and tight() is not None:
                ref_t = tight()
                # Both at rtol 1e-10: the FMU runs again (argv flag), Model
                # Exchange under CVode and Co-Simulation under the FMU's own
                # error-controlled integrator (both results rewritten).
                if not rerun:
                    rerun.append(run([sys.executable, "-c", code, "tight"], timeout=FMU_TIMEOUT[0]))
                if rerun[0].returncode == 0 and path.exists():
                    got = json.loads(path.read_text())
                stats = {}
                skip = tight.unresolved(names, tol) if hasattr(tight, "unresolved") else None
                w2, c2 = compare_results(got, ref_t.columns(names), names, tol, floor=TIGHT_ATOL, atol=TIGHT_ATOL,
                                         skip=skip, stats=stats)
                if c2 and w2 < worst:
                    worst, compared, kept, at = w2, c2, resolved_note(stats), worst_at(stats)
                else:
                    kept = ""
            else:
                kept = ""
            if compared == 0:
                return False, f"{kind}: no common output points with causa simulate"
            note += f"; {kind[:2]} vs causa simulate max {worst:.2e} of range ({compared} values{kept}){at}"
            # Decisive for models with discretes, whose event iteration the
            # points do not exercise; else informative (a chaotic model's
            # trajectories part whatever the integrator).
            if worst > tol and d.get("has_discretes"):
                return False, d["why"] + note
    if d.get("xdot") is None:
        if d.get("has_discretes") and sim is not None:
            return True, d["why"] + note
        return True, d["why"] + note + "; no native reference point"
    if any(d.get("discretes") or []) and native_at is not None:
        native_unc = []
        native_xdot = native_at([{**pt, **dv} for pt, dv in zip(points, d["discretes"])], native_unc)
        if native_xdot is None:
            return False, d["why"] + "; --eval-rhs failed at the points with the FMU's discretes"
    err = worst_error(d["xdot"], native_xdot, native_unc)
    return err <= RTOL[0], d["why"] + note + f"; der(x) at the points: max relative error {err:.2e}"


RTOL = [1e-9]
# The wall time of one fmpy run of an FMU (validation, Model Exchange and
# Co-Simulation to the stop time, the points), in seconds (--fmu-timeout).
FMU_TIMEOUT = [600]


def page_rtol(page):
    """The relative tolerance the page integrates at (its RUN_DEFAULTS.rtol:
    the experiment annotation's Tolerance, else 1e-6, as causa simulate)."""
    text = page.read_text()
    # RUN_DEFAULTS since session 21 (the js module it includes exports the
    # annotation itself as EXPERIMENT); EXPERIMENT in older pages.
    marker = "const RUN_DEFAULTS = {" if "const RUN_DEFAULTS = {" in text else "const EXPERIMENT = {"
    block = text[text.index(marker):]
    return float(block[block.index("rtol:") + 5:].split(",", 1)[0])


def check_html(out, ident, native, tol, tight=None):
    (page,) = out.glob("*.html")
    r = run(["node", str(ROOT / "tests" / "codegen" / "html_check.mjs"), str(page)], timeout=240)
    if r.returncode != 0:
        return False, "chromium: " + node_error(r.stderr)[:200]
    d = json.loads(r.stdout)
    if d["errors"]:
        return False, "page error: " + d["errors"][0][:200]
    if d["requests"]:
        return False, "network request: " + d["requests"][0]
    res = d["first"]["result"]
    if res.get("error"):
        return False, "simulation: " + res["error"][:200]
    page_cols = {"time": res["time"], **dict(zip(res["names"], res["columns"]))}
    ok, why = compare_simulation(page_cols, list(res["names"]), native, tol, page_rtol(page), tight)
    return ok, f"{why} ({d['first_run_ms']} ms)"


def compare_simulation(page_cols, states, native, tol, rtol, tight=None):
    """A simulation's series (`page_cols`: {"time": [...], name: [...]},
    the names `states`) against causa simulate's (`native`), both at the
    relative tolerance `rtol`: (matches, detail). The html page's and the
    js module's own simulations (check_html, check_js_sim)."""
    # A series whose magnitude stays below the reference run's absolute
    # tolerance (causa simulate's rtol x nominal, nominal 1: the page's
    # rtol, the experiment's Tolerance or 1e-6 as causa simulate's) is
    # rounding noise of a quantity 0 in exact arithmetic (a ground
    # current, a zero-sequence current: 1e-15 against a floor of 1e-12
    # failed at 1e-3): it is measured against that tolerance, which the
    # reference is accurate to, instead of its own magnitude. And a
    # difference below that absolute tolerance is no difference: causa
    # simulate controls each unknown's local error to rtol |v| + rtol x
    # nominal, so a series 0 in exact arithmetic drifts up to it (a star
    # point's voltage 5.9e-7 at 1e-6 where the page has 1e-14; 5.2e-10 at
    # 1e-10): the reference does not know the value better than that.
    first = {}
    worst, compared = compare_results(page_cols, native.columns(states), states, tol, floor=rtol, atol=rtol,
                                      stats=first)
    if compared == 0:
        return False, "no common output points with causa simulate"
    note = ""
    if worst > tol and tight is not None:
        # Both integrate at the experiment's tolerance, with different
        # methods (Dormand-Prince/SDIRK4 against BDF): either may be the
        # less accurate one; compare with the accurate solution (1e-10).
        # As the FMU, re-simulation and embedded-c checks' 1e-10 stage:
        # only where that reference knows the value (its 1e-8 run agrees
        # to tol; `TightReference.unresolved`): an angle of a phasor that
        # is zero, a `mod` at its jump, decided by rounding, is no
        # function of the model's solution, and no page matches it.
        ref = tight()
        if ref is not None:
            stats = {}
            skip = tight.unresolved(states, tol) if hasattr(tight, "unresolved") else None
            w2, c2 = compare_results(page_cols, ref.columns(states), states, tol, floor=min(rtol, TIGHT_ATOL),
                                     atol=min(rtol, TIGHT_ATOL), skip=skip, stats=stats)
            if c2:
                note = (f"{worst_at(stats)}; {worst:.2e} vs the experiment's tolerance{worst_at(first)}"
                        + resolved_note(stats))
                worst, compared = w2, c2
    if worst <= tol:
        # What the floor and the absolute tolerance changed (reported: a
        # pass only through them), on the reference the pass is against.
        against = ref if note else native
        w12, _ = compare_results(page_cols, against.columns(states), states, tol)
        if w12 > tol:
            note += f"; {w12:.2e} with a floor of 1e-12"
    elif not note:
        note = worst_at(first)
    return worst <= tol, f"max {worst:.2e} of range over {compared} values{note}"


def check_js_sim(out, ident, native, tol, tight=None):
    """The js module's own simulation (`simulate`, node) of a model without
    states or without a native reference point (a delay's history, a point
    `--eval-rhs` cannot solve), where no right-hand side is compared: its
    states, algebraics and discretes at causa simulate's output points (the native result's
    span and output interval), at the experiment's tolerance
    (`EXPERIMENT.tolerance`, else 1e-6, as causa simulate; the absolute
    tolerance 1e-2 of it, as the html page), against causa simulate, as
    check_html does the page's (compare_simulation)."""
    times = native.columns([])["time"]
    module = (out / f"{ident}.js").resolve().as_uri()
    t0, t1, h = float(times[0]), float(times[-1]), float(output_interval(times))
    script = f"""import * as m from {json.dumps(module)};
const rtol = m.EXPERIMENT.tolerance ?? 1e-6;
const u = m.inputStart(), p = m.defaultParameters();
const sim = m.simulate({{ t0: {t0!r}, t1: {t1!r}, interval: {h!r}, u, p, rtol, atol: rtol * 1e-2 }});
const z = sim.time.map((t, k) => m.outputAlgebraics(sim, k, u, p));
const num = (v) => (Number.isFinite(v) ? v : null);
const columns = [...m.STATES.map((_, i) => sim.x.map((x) => num(x[i]))),
  ...m.ALGEBRAICS.map((_, j) => z.map((zz) => num(zz[j]))),
  ...m.DISCRETES.map((_, j) => sim.d.map((d) => num(Number(d[j]))))];
console.log(JSON.stringify({{ time: sim.time, names: [...m.STATES, ...m.ALGEBRAICS, ...m.DISCRETES], columns, rtol,
  events: sim.events.length, terminated: sim.terminated }}));"""
    r = run_node(out, "sim-check.mjs", script, timeout=240)
    if r.returncode != 0:
        return False, "node: " + node_error(r.stderr)[:200]
    res = json.loads(r.stdout)
    cols = {"time": res["time"], **dict(zip(res["names"], [[math.nan if v is None else v for v in c]
                                                           for c in res["columns"]]))}
    names = [n for n in res["names"] if n in native]
    if not names:
        return False, "no series in common with causa simulate"
    ok, why = compare_simulation(cols, names, native, tol, res["rtol"], tight)
    return ok, f"simulated, {res['events']} events: {why}"


def check_remodel(out, causa_bin, native, tol, wall_limit, tight=None):
    (mo,) = out.glob("*.mo")
    path = out / "again.csv"
    r = run([causa_bin, "simulate", str(mo), *wall_limit_args(wall_limit), "-o", str(path)],
            timeout=sim_timeout(wall_limit))
    if r.returncode != 0:
        return False, "re-simulation: " + first_error(r.stderr)[:200]
    again = CsvResult(path)
    names = [n for n in native.names() if n in again]
    first = {}
    worst, compared = compare_results(again.columns(names), native.columns(names), names, tol, stats=first)
    path.unlink()
    if compared == 0:
        return False, "no common variables"
    note = ""
    if worst > tol and tight is not None:
        # The reanalysed model steps differently: at the experiment's
        # tolerance the two integrations may differ by more than tol (near
        # events); compare both at rtol 1e-10.
        ref = tight()
        path = out / "again-tight.csv"
        r = run([causa_bin, "simulate", str(mo), "--tolerance", "1e-10", *wall_limit_args(wall_limit),
                 "-o", str(path)], timeout=sim_timeout(wall_limit))
        if ref is not None and r.returncode == 0:
            stats = {}
            skip = tight.unresolved(names, tol) if hasattr(tight, "unresolved") else None
            w2, c2 = compare_results(CsvResult(path).columns(names), ref.columns(names), names, tol,
                                     floor=TIGHT_ATOL, atol=TIGHT_ATOL, skip=skip, stats=stats)
            path.unlink()
            if c2:
                note = (f"{worst_at(stats)}; {worst:.2e} at the experiment's tolerance{worst_at(first)}"
                        + resolved_note(stats))
                worst, compared = w2, c2
    if not note:
        note = worst_at(first)
    return worst <= tol, f"max {worst:.2e} of range over {compared} values{note}"


# The absolute error bound of the 1e-10 reference (causa simulate controls
# each unknown's local error to rtol |v| + rtol x nominal, nominal 1): in the
# 1e-10 stage of the FMU, re-simulation and embedded-c checks a difference
# below it is none, and a series whose magnitude stays below it is measured
# against it, as the html check does since session 13 (session 14:
# IMS_Start's rotor zero-sequence current, below 1e-12 A and exactly 0 in
# both runs before the supply switches on, is resolved there and noise
# after: 8.9e-3 "of its range" of 1e-12 A).
TIGHT_ATOL = 1e-10


class TightReference:
    """`causa simulate --tolerance 1e-10` of a model, run once when a check
    first asks (`tight()`: the CsvResult, or None), and which of its values
    it resolves (`unresolved`). Its clock entry "tight" counts both runs."""

    def __init__(self, causa, model, mdir, wall_limit, clock):
        self.causa, self.model, self.mdir, self.wall_limit, self.clock = causa, model, mdir, wall_limit, clock
        self.runs = {}
        self.masks = {}

    def run(self, tolerance):
        if tolerance not in self.runs:
            t0 = time.time()
            ref = simulate_to(self.causa, self.model, self.mdir / f"tight-{tolerance}.csv", "--tolerance", tolerance,
                              wall_limit=self.wall_limit)
            self.clock["tight"] = self.clock.get("tight", 0.0) + time.time() - t0
            self.runs[tolerance] = ref if isinstance(ref, CsvResult) else None
        return self.runs[tolerance]

    def __call__(self):
        return self.run("1e-10")

    def unresolved(self, names, tol):
        """{name: boolean array over the 1e-10 result's rows}: True where
        that result is not known to `tol` of the series' range, because
        `causa simulate --tolerance 1e-8` differs from it there by more
        (the closer of the rows at that time; a row the 1e-8 result lacks
        is taken as known), and at every row of a series unknown at most of
        its common output times. Tightening the tolerance a hundredfold
        moves a converged solution by far less than tol; what it moves by
        more is not a function of the model's solution at these tolerances
        but rounding noise or a quantity that amplifies it: the angle of a
        phasor that is zero (IMS_Start's `ToPolar1.y[2]` before its supply
        switches on at 0.1 s, known after), a zero-sequence current below
        1e-12 A, the loss power v i of an ideal switch, the difference of
        two equal temperatures (TwoTanks' `pipe.dT`, 1e-8 K beside 313 K,
        unknown at 468 of its 501 points: the two runs agree within 1e-3
        of its range at the others by chance, hence the whole series), or
        an event row whose instant the two runs locate apart (IMS_Start's
        voltages at t = 4.8e-12 s, 6 of 15,000 rows). A check compares a
        result with the reference only where the reference knows it
        (session 14). None when either run fails."""
        import numpy as np
        ref, coarse = self(), self.run("1e-8")
        if ref is None or coarse is None:
            return None
        key = (tuple(names), tol)
        if key not in self.masks:
            ia, ib = common_points(ref.columns([])["time"], coarse.columns([])["time"])
            rc, cc = ref.columns(names), coarse.columns(names)
            masks = {}
            for n in names:
                if n not in rc or n not in cc:
                    continue
                r = np.asarray(rc[n], dtype=float)
                scale = max(float(np.max(np.abs(r))) if len(r) else 0.0, 1e-12)
                mask = np.zeros(len(r), dtype=bool)
                if len(ia):
                    with np.errstate(invalid="ignore"):
                        d = np.min(np.abs(r[ia][:, None] - np.asarray(cc[n], dtype=float)[ib]), axis=1)
                    mask[ia] = ~(d <= tol * scale)
                    if 2 * int(np.sum(mask[ia])) > len(ia):
                        mask[:] = True
                masks[n] = mask
            self.masks[key] = masks
        return self.masks[key]


def resolved_note(stats):
    """The detail's note on the values a comparison left out."""
    if not stats.get("skipped"):
        return ""
    names = sorted(stats["skipped_names"], key=lambda n: -stats["skipped_names"][n])
    return (f"; {stats['skipped']} values the 1e-10 reference does not resolve (its 1e-8 run differs by more than"
            f" the tolerance) left out, in {len(names)} series: " + ", ".join(names[:3]) + (" ..." if len(names) > 3 else ""))


# ── the in-process Python checks, in a worker process with a time limit ─

# The targets whose checks import and run the emitted module in Python
# (casadi, sympy, jax, onnxruntime): they run in the check worker.
WORKER_TARGETS = {"casadi-mx", "casadi-sx", "sympy", "jax", "onnx"}


class CheckTimeout(Exception):
    """A check past its time limit (--check-timeout): a failure, its
    message the stage it was in and where (the worker's stack then)."""


class WorkerError(Exception):
    """A check in the worker raised (the message: "Type: message"), or the
    worker process died."""


def stack_where(text):
    """Where a faulthandler stack (most recent call first) was: the
    innermost frame outside the Python installation (the emitted module or
    this script) and the library call it was in, as "file:line in f (in
    lib/file.py:line in g)"."""
    frames = re.findall(r'File "([^"]+)", line (\d+) in (\S+)', text)

    def library(path):
        return "site-packages" in path or "/lib/python3" in path

    for k, (path, line, func) in enumerate(frames):
        if not library(path):
            where = f"{pathlib.Path(path).name}:{line} in {func}"
            if k > 0:
                lpath, lline, lfunc = frames[k - 1]
                short = lpath.split("site-packages/", 1)[-1]
                where += f" (in {short}:{lline} in {lfunc})"
            return where
    return ""


class Worker:
    """This script run with --worker: the checks of WORKER_TARGETS run
    there, one call at a time ((function name, arguments) pickled to its
    stdin, the result pickled back on its original stdout; the checks'
    own output goes to stderr), so that a check that does not end (a sympy
    construction that simplifies without end, an XLA compilation) is
    stopped at its time limit instead of holding the run (session 15: a
    breadth run hung over 20 minutes inside one). Past the limit the
    worker's stack is dumped (faulthandler, SIGUSR1) and the worker
    killed; the next call starts another. One worker serves every model
    (the consumers are imported once); `reset` drops the previous model's
    modules."""

    def __init__(self, scratch):
        self.scratch = pathlib.Path(scratch)
        self.proc = None
        self.starts = 0
        # With --cpu-time: the CPU seconds the calls have taken (the
        # budget of one target's several calls, --check-timeout).
        self.spent = 0.0

    def _start(self):
        self.stack = self.scratch / "worker-stack.txt"
        self.stage = self.scratch / "worker-stage.txt"
        self.proc = subprocess.Popen([sys.executable, str(pathlib.Path(__file__).resolve()), "--worker",
                                      str(self.stack), str(self.stage)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE)
        self.starts += 1

    def stop(self):
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None

    def reset(self):
        if self.proc is not None and self.proc.poll() is None:
            self.call("worker_reset", timeout=60, phase="reset")

    def call(self, fname, *args, timeout, phase):
        """fname(*args) in the worker: its value. Raises WorkerError when it
        raised (or the worker died), CheckTimeout past `timeout` seconds."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        self.stage.write_text(phase)
        data = pickle.dumps((fname, args))
        try:
            self.proc.stdin.write(struct.pack("<Q", len(data)) + data)
            self.proc.stdin.flush()
        except BrokenPipeError:
            return self._died(phase)
        limit = max(timeout, 0.1)
        deadline = time.monotonic() + (limit * WALL_BACKSTOP if CPU_TIME[0] else limit)
        cpu0 = self._cpu() if CPU_TIME[0] else None
        try:
            return self._wait(limit, deadline, cpu0, timeout, phase)
        finally:
            if cpu0 is not None:
                self.spent += (self._cpu() if self.proc is not None else cpu0 + limit) - cpu0

    def _wait(self, limit, deadline, cpu0, timeout, phase):
        cpu_deadline = cpu0 + limit if cpu0 is not None else None
        fd = self.proc.stdout.fileno()
        buf, need = b"", None
        while True:
            if need is None and len(buf) >= 8:
                need = 8 + struct.unpack("<Q", buf[:8])[0]
            if need is not None and len(buf) >= need:
                reply = pickle.loads(buf[8:need])
                break
            left = deadline - time.monotonic()
            if cpu_deadline is not None:
                cpu_left = cpu_deadline - self._cpu()
                if cpu_left <= 0:
                    self._timeout(timeout, phase, "of CPU time ")
                # The CPU time is polled: at most once a second.
                left = min(left, max(cpu_left, 0.05), 1.0)
            elif left <= 0:
                self._timeout(timeout, phase)
            if left <= 0:
                self._timeout(timeout * WALL_BACKSTOP, phase)
            ready, _, _ = select.select([fd], [], [], left)
            if ready:
                chunk = os.read(fd, 1 << 20)
                if not chunk:
                    return self._died(phase)
                buf += chunk
        if reply[0] == "ok":
            return reply[1]
        raise WorkerError(f"{reply[1]}: {reply[2]}")

    def _stage(self, phase):
        try:
            return self.stage.read_text().strip() or phase
        except OSError:
            return phase

    def _died(self, phase):
        where = self._stage(phase)
        code = self.proc.wait()
        self.proc = None
        how = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit {code}"
        raise WorkerError(f"the check's Python process ended ({how}) in {where}")

    def _cpu(self):
        """The worker's CPU seconds (its threads' user and system time and
        that of its waited-for children), from /proc."""
        try:
            fields = pathlib.Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            return 0.0
        # utime, stime, cutime, cstime: fields 14-17 of stat(5), the
        # 12th-15th after the command name.
        return sum(int(v) for v in fields[11:15]) / os.sysconf("SC_CLK_TCK")

    def _timeout(self, limit, phase, unit=""):
        where = self._stage(phase)
        os.kill(self.proc.pid, signal.SIGUSR1)
        time.sleep(1.0)
        self.stop()
        try:
            at = stack_where(self.stack.read_text())
        except OSError:
            at = ""
        raise CheckTimeout(f"time limit {limit:g} s {unit}in {where}" + (f", at {at}" if at else ""))


# The worker's side: the functions the driver calls there.
_NATIVE = {}


def native_result(path):
    """The CsvResult of a native result file (read once per model)."""
    if path is None:
        return None
    if path not in _NATIVE:
        _NATIVE.clear()
        _NATIVE[path] = CsvResult(path)
    return _NATIVE[path]


def worker_reset():
    for key in list(_MODULES):
        sys.modules.pop(_MODULES[key].__name__, None)
    _MODULES.clear()
    _NATIVE.clear()
    if "jax" in sys.modules:
        sys.modules["jax"].clear_caches()


def worker_metadata(out, target, ident):
    return metadata(out, target, ident)


def worker_rhs(target, out, ident, meta, points):
    return RHS[target](out, ident, meta, points)


def worker_initialize(out, ident, target, native_path):
    return check_initialize(out, ident, target, native_result(native_path))


def worker_events(out, ident, target, native_path):
    return check_events(out, ident, target, native_result(native_path))


WORKER_CALLS = {"worker_reset", "worker_metadata", "worker_rhs", "worker_initialize", "worker_events"}


def worker_main(stack_path, stage_path):
    """The --worker loop (Worker's other end)."""
    try:
        # Ends with the driver (Linux: PR_SET_PDEATHSIG), even in a long call.
        import ctypes
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)
    except (OSError, AttributeError):
        pass
    reply_to = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # what the checks print goes to stderr
    stack_file = open(stack_path, "w")
    faulthandler.register(signal.SIGUSR1, file=stack_file, all_threads=True)
    STAGE_FILE[0] = stage_path
    requests = sys.stdin.buffer
    while True:
        head = requests.read(8)
        if len(head) < 8:
            return
        fname, args = pickle.loads(requests.read(struct.unpack("<Q", head)[0]))
        try:
            if fname not in WORKER_CALLS:
                raise ValueError(f"not a worker call: {fname}")
            reply = ("ok", globals()[fname](*args))
        except Exception as e:  # noqa: BLE001 - the check's failure, reported by the driver
            reply = ("err", type(e).__name__, str(e)[:400])
        data = pickle.dumps(reply)
        reply_to.write(struct.pack("<Q", len(data)) + data)
        reply_to.flush()


# ── the driver ──────────────────────────────────────────────────────────

def simulated_models(args, causa):
    if args.coverage and pathlib.Path(args.coverage).exists():
        data = json.loads(pathlib.Path(args.coverage).read_text())
    else:
        out = args.coverage or str(pathlib.Path(tempfile.mkdtemp()) / "coverage.json")
        print(f"running causa coverage --simulate (writes {out}) ...", file=sys.stderr)
        r = run([args.causa, "coverage", "--msl", args.msl, "--simulate", "--json", out], timeout=7200)
        if r.returncode not in (0, 1):
            sys.exit("causa coverage failed: " + r.stderr[-500:])
        data = json.loads(pathlib.Path(out).read_text())
    # The acceptance set: every example that reaches the DAE (its `dae`
    # phase passed), whether or not it initializes and simulates.
    reach = data["phases"].index("dae") + 1
    names = [m["name"] for m in data["models"] if m["passed"] >= reach]
    if args.only:
        names = [n for n in names if n.startswith(args.only)]
    if args.models:
        wanted = set(args.models.split(","))
        names = [n for n in names if n in wanted]
    names = names[args.skip:]
    if args.every > 1:
        # A deterministic sample: every N-th model of the coverage file's
        # order (the MSL's order), starting with the first.
        names = names[:: args.every]
    return names[: args.limit] if args.limit else names


def check_c(out, ident, meta, points, native_xdot, native_at, native_sim, args, tight=None, native_unc=None):
    """embedded-c: der(x) at the points with the discretes the C
    initialization gives (M_init with the point's parameters) equals
    `--eval-rhs` at the same points and discretes within --rtol, with the
    reference's uncertainty as for the Python targets (`native_unc`; at
    other discretes the uncertainty `--eval-rhs` reports there); and for
    a model with events (event indicators, `when`, discretes, sample) its
    own fixed-step simulation matches `causa simulate` (sim_c). The
    outcome: fail when either fails, pass when one passes, else
    unchecked."""
    header = (out / f"{ident}.h").read_text()

    def count(key):
        m = re.search(rf"#define {re.escape(ident)}_{key} (\d+)", header)
        return int(m.group(1)) if m else 0

    rec, notes, verdicts = {}, [], []
    if native_xdot is None or points is None:
        notes.append("rhs: no native reference point")
    elif not meta["states"]:
        notes.append("rhs: no states")
    else:
        got, discretes = rhs_c_discretes(out, ident, meta, points)
        ref, unc = native_xdot, native_unc
        if any(discretes):
            unc = []
            ref = native_at([{**pt, **dv} for pt, dv in zip(points, discretes)], unc)
        if ref is None:
            verdicts.append(False)
            notes.append("rhs: --eval-rhs failed at the points with the C initialization's discretes")
        else:
            err = worst_error(got, ref, unc)
            rec["error"] = err
            verdicts.append(err <= args.rtol)
            notes.append(f"rhs: max relative error {err:.2e}" + (" (with the discretes)" if any(discretes) else ""))
    if any(count(k) for k in ["NE", "NB", "ND", "NS"]):
        if native_sim is None:
            notes.append("sim: no native simulation")
        else:
            ok, why = sim_c(out, ident, native_sim, args.sim_tol, tight)
            rec["sim"] = {True: "pass", False: "fail", None: "unconverged"}[ok]
            notes.append("sim: " + why)
            if ok is not None:
                verdicts.append(ok)
    check = "fail" if False in verdicts else ("pass" if verdicts else "unchecked")
    rec.update(check=check, detail="; ".join(notes))
    return rec


def main():
    # `kill -USR1 PID` prints every thread's stack (a check that hangs).
    faulthandler.register(signal.SIGUSR1)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--msl", default=os.path.expanduser("~/causa-data/msl"))
    ap.add_argument("--causa", default=os.environ.get("CAUSA_BIN", str(ROOT / "target" / "debug" / "causa")))
    ap.add_argument("--coverage", help="a `causa coverage --simulate --json` file (made if missing)")
    ap.add_argument("--only", help="only models whose name starts with this")
    ap.add_argument("--models", help="only these models (comma-separated; of those that simulate)")
    ap.add_argument("--skip", type=int, default=0, help="leave out the first N models of the list")
    ap.add_argument("--every", type=int, default=1,
                    help="a deterministic sample: every N-th model of the list (after --only and --skip)")
    ap.add_argument("--limit", type=int, default=0)
    ap.add_argument("--wall-limit", type=int, default=60, help="causa simulate's wall-time limit (s)")
    ap.add_argument("--targets", default=",".join(TARGETS))
    ap.add_argument("--rtol", type=float, default=1e-9, help="right-hand side agreement (relative)")
    ap.add_argument("--sim-tol", type=float, default=1e-3,
                    help="html, base-modelica, dae-modelica vs causa simulate (of each series' range)")
    ap.add_argument("--fmu-timeout", type=int, default=600,
                    help="wall time of one fmpy run of an FMU (s); past it the FMU check fails")
    ap.add_argument("--check-timeout", type=float, default=300,
                    help="wall time of one target's in-process Python checks of a model (casadi, sympy, jax, onnx:"
                         " its module's import, the right-hand side, initialize, the event iteration; s); past it"
                         " the check fails")
    ap.add_argument("--cpu-time", action="store_true",
                    help="every time limit (--wall-limit, --fmu-timeout, --check-timeout, the compilers' and"
                         " executables') counts the CPU seconds of the process it bounds, not wall time: outcomes"
                         " that do not depend on the machine's load (wall time is bounded at"
                         f" {WALL_BACKSTOP} times the limit)")
    ap.add_argument("--json", help="write every outcome here")
    ap.add_argument("--resume", action="store_true",
                    help="keep the models complete in --json (of the same binary and targets) and run the rest")
    ap.add_argument("--keep", help="keep the generated files under this folder")
    args = ap.parse_args()
    if args.targets.startswith("ALL-EXCEPT-"):
        left_out = args.targets[len("ALL-EXCEPT-"):].split(",")
        targets = [t for t in TARGETS if t not in left_out]
    else:
        targets = args.targets.split(",")
    unknown = [t for t in targets if t not in TARGETS]
    if unknown:
        sys.exit(f"unknown targets: {', '.join(unknown)} (of {', '.join(TARGETS)})")
    RTOL[0] = args.rtol
    CPU_TIME[0] = args.cpu_time
    FMU_TIMEOUT[0] = args.fmu_timeout
    causa = Causa(args.causa, args.msl)
    models = simulated_models(args, causa)
    work = pathlib.Path(args.keep) if args.keep else pathlib.Path(tempfile.mkdtemp(prefix="codegen_breadth_"))
    work.mkdir(parents=True, exist_ok=True)
    worker = Worker(work)
    outcomes = []
    skipped = []
    clocks = []
    started = time.time()
    identity = binary_identity(args.causa)
    run_info = {"binary": identity, "harness": harness_identity(), "targets": targets,
                "selection": {k: getattr(args, k) for k in ("coverage", "only", "models", "skip", "every", "limit")},
                "options": {k: getattr(args, k) for k in ("wall_limit", "rtol", "sim_tol", "fmu_timeout",
                                                          "check_timeout", "cpu_time")}}
    finished, earlier = [], 0.0
    if args.resume and args.json and pathlib.Path(args.json).exists():
        # The models complete in the file (their clock written: every
        # target's outcome is there) are kept and not run again.
        prior = json.loads(pathlib.Path(args.json).read_text())
        if (prior.get("binary") or {}).get("sha256") != identity["sha256"]:
            sys.exit(f"--resume: {args.json} was written by another causa binary ({prior.get('binary')}; this is "
                     f"{identity}): use another --json")
        if prior.get("targets") not in (None, targets):
            sys.exit(f"--resume: {args.json} has the targets {prior.get('targets')}, not {targets}")
        finished = [c["model"] for c in prior.get("clocks", [])]
        kept = set(finished)
        outcomes = [o for o in prior["outcomes"] if o["model"] in kept]
        skipped = [k for k in prior["skipped"] if k["model"] in kept]
        clocks = list(prior["clocks"])
        earlier = float(prior.get("seconds", 0.0))
        print(f"--resume: {len(finished)} models complete in {args.json}, {len([m for m in models if m not in kept])}"
              f" of {len(models)} to run", file=sys.stderr)
        models = [m for m in models if m not in kept]
    run_info["earlier_seconds"] = earlier
    for i, model in enumerate(models):
        ident = model.replace(".", "_")
        mdir = work / ident
        shutil.rmtree(mdir, ignore_errors=True)
        mdir.mkdir(parents=True)
        # The population is what this build simulates (the coverage file
        # may come from another build); the result is also the reference
        # of html, base-modelica and dae-modelica.
        # Seconds per part of the model's run (the native simulations and
        # each target's emission plus check), written with the outcomes.
        clock = {"model": model}
        t_part = time.time()
        native_sim = simulate_to(causa, model, mdir / "native.csv", wall_limit=args.wall_limit)
        clock["native"] = time.time() - t_part
        if not isinstance(native_sim, CsvResult):
            # Kept: the right-hand side targets are checked against
            # --eval-rhs; the simulation-based checks have no reference.
            skipped.append({"model": model, "why": first_error(native_sim.stderr)[:200]})
            native_sim = None
        emitted = {}
        for target in targets:
            out = mdir / target
            t_part = time.time()
            r = causa("codegen", "--model", model, "--target", target, "-o", str(out))
            clock[target] = time.time() - t_part
            if r.returncode == 0:
                emitted[target] = out
            else:
                line = first_error(r.stderr)
                code = line.split("[", 1)[1].split("]", 1)[0] if line.startswith("error[") else "error"
                # EC001/EC002: a feature the target cannot express; EC003:
                # an expression without a translation (both name it, at its
                # span); anything else is a failure.
                status = "refused" if code in ("EC001", "EC002", "EC003") else "failed"
                outcomes.append({"model": model, "target": target, "status": status, "code": code,
                                 "detail": line[:300]})
        # The reference: the native right-hand side and simulation.
        t_part = time.time()
        meta = None
        worker.reset()
        for t in ["casadi-mx", "onnx", "sympy", "jax", "casadi-sx", "embedded-c", "js"]:
            if t in emitted:
                try:
                    if t in WORKER_TARGETS:
                        meta = worker.call("worker_metadata", emitted[t], t, ident, timeout=args.check_timeout,
                                           phase=f"{t}: the metadata")
                    else:
                        meta = metadata(emitted[t], t, ident)
                    break
                except Exception as e:  # noqa: BLE001 - reported below
                    print(f"  metadata from {t} failed: {e}", file=sys.stderr)
        def native_at(points, pfile, model=model, uncertainty=None):
            """`causa codegen --eval-rhs` at the points: [xdot], or None;
            its per-point uncertainty into the list `uncertainty`."""
            pfile.write_text(json.dumps(points))
            r = causa("codegen", "--model", model, "--eval-rhs", str(pfile))
            if r.returncode != 0:
                return None
            out = json.loads(r.stdout)
            if uncertainty is not None:
                uncertainty[:] = out.get("uncertainty") or [None] * len(out["xdot"])
            return out["xdot"]

        native_xdot, native_unc, points_note = None, [], ""
        if meta is not None:
            pts, native_xdot, native_unc, points_note = reference_points(
                meta, model, native_sim.first_row(["time"] + meta["states"]) if native_sim else None,
                lambda points, unc: native_at(points, mdir / "points.json", uncertainty=unc))
        clock["eval_rhs"] = time.time() - t_part
        tight = TightReference(causa, model, mdir, args.wall_limit, clock)

        for target, out in emitted.items():
            rec = {"model": model, "target": target, "status": "emitted"}
            t_part, had_tight = time.time(), "tight" in clock
            try:
                if target == "embedded-c":
                    rec.update(check_c(out, ident, meta, pts if meta is not None else None, native_xdot,
                                       lambda points, unc=None: native_at(points, mdir / "points-c.json",
                                                                          uncertainty=unc),
                                       native_sim, args, tight, native_unc=native_unc))
                elif target in RHS_TARGETS:
                    deadline = time.monotonic() + args.check_timeout
                    spent0 = worker.spent
                    native_path = str(native_sim.path) if native_sim is not None else None

                    def call(fname, *a, what, target=target, deadline=deadline, spent0=spent0):
                        # --check-timeout bounds the target's calls together:
                        # their CPU seconds with --cpu-time, else wall time.
                        left = (args.check_timeout - (worker.spent - spent0) if CPU_TIME[0]
                                else deadline - time.monotonic())
                        return worker.call(fname, *a, timeout=left, phase=f"{target}: {what}")

                    if target == "js" and native_sim is not None and (native_xdot is None or not meta["states"]):
                        # Nothing to compare at the points (no states, or no
                        # native reference point: a delay's history, a point
                        # --eval-rhs cannot solve): the module's own
                        # simulation is the check.
                        ok, why = check_js_sim(out, ident, native_sim, args.sim_tol, tight)
                        why = ("no states; " if not meta["states"] else "no native reference point; ") + why
                        rec.update(check="pass" if ok else "fail", detail=why)
                    elif native_xdot is None:
                        rec.update(check="unchecked", detail="no native reference point")
                    elif not meta["states"]:
                        ev = (call("worker_events", out, ident, target, native_path, what="the event check")
                              if target in EVENT_TARGETS else None)
                        if ev is None:
                            rec.update(check="unchecked", detail="no states: no right-hand side")
                        else:
                            # A discrete-time model: its event iteration is the check.
                            rec.update(check="pass" if ev[0] else "fail", events="pass" if ev[0] else "fail",
                                       detail="no states; events: " + ev[1])
                    else:
                        if target in WORKER_TARGETS:
                            got = call("worker_rhs", target, out, ident, meta, pts, what="the right-hand side")
                        else:
                            got = RHS[target](out, ident, meta, pts)
                        if got is None:
                            rec.update(check="unchecked", detail="implicit DAE: residual F only")
                        else:
                            err = worst_error(got, native_xdot, native_unc)
                            rec.update(check="pass" if err <= args.rtol else "fail", error=err,
                                       detail=f"max relative error {err:.2e}")
                            if target in EVENT_TARGETS:
                                # The initialization against causa simulate.
                                ini = call("worker_initialize", out, ident, target, native_path,
                                           what="the initialization check")
                                if ini is not None:
                                    rec["init"] = "pass" if ini[0] else "fail"
                                    rec["detail"] += "; " + ini[1]
                                    if not ini[0]:
                                        rec["check"] = "fail"
                                # The event iteration against causa simulate.
                                ev = call("worker_events", out, ident, target, native_path, what="the event check")
                                if ev is not None:
                                    ok, why = ev
                                    rec["events"] = "pass" if ok else "fail"
                                    rec["detail"] += "; events: " + why
                                    if not ok:
                                        rec["check"] = "fail"
                                elif native_sim is None:
                                    rec["events"] = "unchecked"
                elif target in ("html", "base-modelica", "dae-modelica") and native_sim is None:
                    rec.update(check="unchecked", detail="no native simulation: " + skipped[-1]["why"][:150])
                elif target in ("fmi2", "fmi3"):
                    ok, why = check_fmu(out, target, meta, pts if meta is not None else None, native_xdot,
                                        lambda points, unc=None: native_at(points, mdir / f"points-{target}.json",
                                                                           uncertainty=unc),
                                        native_sim, args.sim_tol, tight, native_unc=native_unc)
                    native_why = skipped[-1]["why"] if native_sim is None and skipped else ""
                    if not ok and "ExitInitializationMode failed" in why and "initializ" in native_why:
                        # The FMU refuses to initialize where causa simulate
                        # cannot either: no reference to check against.
                        rec.update(check="unchecked", detail="no native initialization either: " + native_why[:150])
                    else:
                        rec.update(check="pass" if ok else "fail", detail=why)
                elif target == "html":
                    ok, why = check_html(out, ident, native_sim, args.sim_tol, tight)
                    rec.update(check="pass" if ok else "fail", detail=why)
                elif target in ("base-modelica", "dae-modelica"):
                    ok, why = check_remodel(out, args.causa, native_sim, args.sim_tol, args.wall_limit, tight)
                    rec.update(check="pass" if ok else "fail", detail=why)
                else:
                    rec.update(check="unchecked", detail="no consumer here (julia)")
            except CheckTimeout as e:
                # A measured outcome: the check did not end in its time.
                rec.update(check="fail", timeout=True, detail=str(e)[:400])
            except WorkerError as e:
                rec.update(check="fail", detail=str(e)[:300])
            except Exception as e:  # noqa: BLE001 - a consumer failure is the measurement
                rec.update(check="fail", detail=f"{type(e).__name__}: {str(e)[:250]}")
            # The check's own time, less the shared reference runs it
            # started (counted once, under "tight").
            clock[target] += time.time() - t_part - (clock["tight"] if "tight" in clock and not had_tight else 0.0)
            if points_note and target in RHS_TARGETS | {"fmi2", "fmi3"} and rec.get("check") in ("pass", "fail"):
                rec["detail"] = rec.get("detail", "") + points_note
            outcomes.append(rec)
        clocks.append({k: (round(v, 2) if isinstance(v, float) else v) for k, v in clock.items()})
        if args.json:
            # Written after every model, so a long run can be read (or
            # stopped) part way.
            write_json(args.json, finished + models[: i + 1], skipped, outcomes, started, clocks, run_info)
        if not args.keep:
            shutil.rmtree(mdir, ignore_errors=True)
        done = [o for o in outcomes if o["model"] == model]
        summary = " ".join(f"{o['target']}:{o.get('check', o['status'])}" for o in done)
        print(f"[{i + 1}/{len(models)}] {model} ({time.time() - started:.0f} s) {summary}", file=sys.stderr)

    worker.stop()
    table = collections.OrderedDict((t, collections.Counter()) for t in targets)
    for o in outcomes:
        c = table[o["target"]]
        if o["status"] == "emitted":
            c["emitted"] += 1
            c[o["check"]] += 1
            if "events" in o:
                c["ev_" + o["events"]] += 1
            if "init" in o:
                c["init_" + o["init"]] += 1
        else:
            c[o["status"]] += 1
    print(f"\n{len(finished) + len(models)} MSL examples that reach the DAE ({len(skipped)} of them not simulated by this build: "
          "their simulation-based checks are unchecked); per target:\n")
    # ev: of the passes and fails, the models whose event iteration
    # (update, initial_discretes) was checked against causa simulate;
    # init: those whose initialize (the Python targets) was.
    print(f"{'target':<14} {'emit':>5} {'pass':>5} {'fail':>5} {'unchk':>5} {'refuse':>6} {'error':>5} {'ev-ok':>5} {'ev-bad':>6}"
          f" {'init-ok':>7} {'init-bad':>8}")
    for t, c in table.items():
        print(f"{t:<14} {c['emitted']:>5} {c['pass']:>5} {c['fail']:>5} {c['unchecked']:>5} {c['refused']:>6} {c['failed']:>5}"
              f" {c['ev_pass']:>5} {c['ev_fail']:>6} {c['init_pass']:>7} {c['init_fail']:>8}")
    reasons = collections.Counter()
    for o in outcomes:
        if o["status"] == "refused":
            why = o["detail"].split(": ", 1)[-1]
            reasons[why.split(" cannot express ")[-1].split(" cannot translate ")[-1][:70]] += 1
    print("\nrefusal reasons (all targets):")
    for why, k in reasons.most_common(12):
        print(f"  {k:4}  {why}")
    total = collections.Counter()
    for c in clocks:
        total.update({k: v for k, v in c.items() if k != "model"})
    print("\nwall seconds per part (all models): " + ", ".join(f"{k} {v:.0f}" for k, v in total.most_common()))
    slow = sorted(clocks, key=lambda c: -sum(v for k, v in c.items() if k != "model"))[:5]
    for c in slow:
        parts = sorted(((k, v) for k, v in c.items() if k != "model"), key=lambda kv: -kv[1])[:4]
        print(f"  {sum(v for _, v in parts):6.0f} s  {c['model']}: " + ", ".join(f"{k} {v:.0f}" for k, v in parts))
    if args.json:
        write_json(args.json, finished + models, skipped, outcomes, started, clocks, run_info)


def write_json(path, models, skipped, outcomes, started, clocks=(), run_info=None):
    """The outcomes so far. `seconds` counts the runs --resume continued
    (`earlier_seconds` in run_info) too."""
    run_info = dict(run_info or {})
    earlier = run_info.pop("earlier_seconds", 0.0)
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(str(path) + ".tmp")
    tmp.write_text(json.dumps({**run_info, "models": models, "skipped": skipped, "outcomes": outcomes,
                               "seconds": earlier + time.time() - started, "clocks": list(clocks)}, indent=1))
    tmp.replace(path)


def binary_identity(binary):
    """The causa binary's identity: `causa --version`, the SHA-256 of the
    file, and the git commit of the checkout it sits in when it sits in
    one (target/release/causa), else None. --resume refuses a JSON of
    another binary; bench/breadth_merge.py warns when shards differ."""
    path = pathlib.Path(binary).resolve()
    version = run([str(path), "--version"], timeout=60).stdout.strip()
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    r = run(["git", "-C", str(path.parent), "rev-parse", "HEAD"], timeout=60)
    commit = r.stdout.strip() if r.returncode == 0 else None
    return {"path": str(path), "version": version, "sha256": digest, "commit": commit}


def harness_identity():
    """This script's git commit (and whether its file differs from it)."""
    r = run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], timeout=60)
    if r.returncode != 0:
        return None
    dirty = run(["git", "-C", str(ROOT), "diff", "--quiet", "HEAD", "--", "bench/codegen_breadth.py"], timeout=60)
    return {"commit": r.stdout.strip(), "modified": dirty.returncode != 0}


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        worker_main(*sys.argv[2:4])
    else:
        main()
