"""The native reference's rounding allowance (issue 7): `causa codegen
--eval-rhs` reports, per der(x) of an explicit ODE, twice the running error
bound of its evaluation, so a der(x) that cancels to zero at a steady state
(Modelica.Blocks.Examples.Filter's initial point) is compared to the
rounding of its terms, the same on every target, and not relative to its
own rounding-size value."""

import subprocess

import numpy as np

from conftest import generate, load, native_rhs
from test_embedded_c import RHS_HARNESS, compile_c

STATES = ["x1", "x2", "x3"]
PARAMS = ["r", "a", "b", "ku", "u"]


def steady_points(rng, n=40):
    """SteadyFilter at random parameters, each at its steady state (x1 = u,
    and the section's x2, x3 from a x2 - b x3 + ku x1 = 0 = b x2 + a x3),
    rounded to doubles: every der(x) cancels to the rounding of its terms."""
    points = []
    for _ in range(n):
        r, a = -rng.uniform(5, 15), -rng.uniform(1, 5)
        b, ku, u = rng.uniform(5, 15), rng.uniform(5, 15), rng.uniform(0.05, 2)
        x3 = ku * u * b / (a * a + b * b)
        points.append({"time": 0.0, "r": r, "a": a, "b": b, "ku": ku, "u": u,
                       "x1": u, "x2": -a * x3 / b, "x3": x3})
    return points


def python_rhs(tmp_path, target, points):
    out = generate(tmp_path, "SteadyFilter.mo", target)
    mod = load(out / "SteadyFilter.py", "SteadyFilter_" + target.replace("-", "_"))
    assert list(mod.STATES) == STATES and list(mod.PARAMETERS) == PARAMS
    rows = []
    for pt in points:
        x, p = [pt[n] for n in STATES], [pt[n] for n in PARAMS]
        if target.startswith("casadi"):
            rows.append(np.array(mod.f(x, [], p)).ravel().tolist())
        elif target == "sympy":
            rows.append([float(v) for v in mod.Model().lambdify()(x, [], p)])
        else:
            import jax

            jax.config.update("jax_enable_x64", True)
            y = mod.ode_fn(0.0, np.array(x), (np.array(p), np.array([])))
            rows.append(np.asarray(y, dtype=float).tolist())
    return rows


def c_rhs(tmp_path, points):
    out = generate(tmp_path, "SteadyFilter.mo", "embedded-c")
    exe = compile_c(out, "SteadyFilter", RHS_HARNESS, "rhs")
    text = "\n".join(" ".join(repr(pt[k]) for k in ["time", *STATES, *PARAMS]) for pt in points)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    rows = [line.split() for line in r.stdout.splitlines()]
    assert all(row[0] == "0" for row in rows)
    return [[float(v) for v in row[1:]] for row in rows]


def test_a_steady_state_cancellation_is_compared_to_the_rounding_of_its_terms(tmp_path):
    points = steady_points(np.random.default_rng(18))
    names, native, unc = native_rhs(tmp_path, "SteadyFilter.mo", points, uncertainty=True)
    assert names == STATES
    # The allowance is the rounding of the terms (each of size ~1..30):
    # nonzero where der(x) is computed from rounded values, and some ulps
    # of the terms, nowhere near a tolerance.
    for pt, u in zip(points, unc):
        terms = [abs(pt["r"]) * 2 * pt["u"], abs(pt["a"] * pt["x2"]) + abs(pt["b"] * pt["x3"]) + pt["ku"] * pt["u"],
                 abs(pt["b"] * pt["x2"]) + abs(pt["a"] * pt["x3"])]
        assert all(0.0 < v <= 8 * np.finfo(float).eps * t for v, t in zip(u[1:], terms[1:])), (u, terms)
        assert u[0] <= 8 * np.finfo(float).eps * terms[0], (u, terms)
    got = {t: python_rhs(tmp_path, t, points) for t in ["casadi-mx", "casadi-sx", "sympy", "jax"]}
    got["embedded-c"] = c_rhs(tmp_path, points)
    differ = 0
    for target, rows in got.items():
        for pt, g, n, u in zip(points, rows, native, unc):
            for k in range(3):
                d = abs(g[k] - n[k])
                differ += d > 0
                assert d <= 1e-9 * max(abs(g[k]), abs(n[k])) + u[k], (target, STATES[k], g[k], n[k], u[k], pt)
    # The evaluation orders do round differently: the allowance is needed.
    print(f"{differ} of {3 * len(points) * len(got)} der(x) differ from the native one by rounding")
    assert differ > 0
