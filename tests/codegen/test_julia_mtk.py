"""julia-mtk: no Julia toolchain can be installed from the package
registries here, so the emitted ModelingToolkit file is tested
structurally (README): its declarations list every state, input and
parameter with their values, and its equations, read back by a small
translator into Python, give causa's native der(x) at five random points.
When `julia` with ModelingToolkit is on PATH, the file is also loaded."""

import math
import re
import shutil
import subprocess

import numpy as np
import pytest

from conftest import FIXTURES, causa, generate, max_relative_error, native_rhs, random_points

STATES = ["x", "z", "theta", "vx", "vz", "omega"]
IDENTS = {"x": "x_", "z": "z_"}  # `x` and `z` are reserved names (CONTEXT.md)


def equations(text):
    body = text.split("_equations = [\n", 1)[1].split("\n]\n", 1)[0]
    return [line.strip().rstrip(",").split(" ~ ") for line in body.splitlines()]


def test_declarations_and_equations(tmp_path):
    text = (generate(tmp_path, "PVTOL.mo", "julia-mtk") / "PVTOL.jl").read_text()
    assert "using ModelingToolkit" in text and "@named PVTOL = ODESystem(_equations, t)" in text
    for name in STATES:
        assert re.search(rf"^    {IDENTS.get(name, name)}\(t\) = 0\.0$", text, re.M), name
    assert "    T(t) = 0.0, [input = true]" in text and "    M(t) = 0.0, [input = true]" in text
    assert "    m = 2.496" in text and "    J = 0.0344" in text and "    g = 9.80665" in text
    eqs = equations(text)
    assert len(eqs) == 6
    # The balance of begin/end and brackets.
    assert text.count("begin") == text.count("\nend")
    assert text.count("[") == text.count("]") and text.count("(") == text.count(")")

    points = random_points(np.random.default_rng(99))
    states, native = native_rhs(tmp_path, "PVTOL.mo", points)
    lhs_index = {f"der_{IDENTS.get(n, n)}": i for i, n in enumerate(states)}
    env = {f: getattr(math, f) for f in ["sin", "cos", "tan", "exp", "log", "sqrt", "atan", "asin", "acos"]}
    env["ifelse"] = lambda c, a, b: a if c else b
    got = []
    for pt in points:
        scope = dict(env, **{IDENTS.get(k, k): v for k, v in pt.items()})
        xdot = [0.0] * len(states)
        for lhs, rhs in eqs:
            xdot[lhs_index[lhs]] = eval(rhs.replace("^", "**"), {"__builtins__": {}}, scope)
        got.append(xdot)
    err = max_relative_error(got, native)
    print(f"julia-mtk equations (read back) vs native: max relative error {err:.3e}")
    assert err <= 1e-12


def test_algebraic_loops_stay_implicit_and_events_are_refused(tmp_path):
    text = (generate(tmp_path, "AlgebraicLoop.mo", "julia-mtk") / "AlgebraicLoop.jl").read_text()
    assert ["y_ + y_ ^ 3.0", "x_"] in equations(text) or ["y + y ^ 3.0", "x_"] in equations(text)
    r = causa("codegen", str(FIXTURES / "BouncingBall.mo"), "--target", "julia-mtk", "-o", str(tmp_path / "bb"))
    assert r.returncode == 1 and "error[EC001]" in r.stderr, r.stderr


@pytest.mark.skipif(shutil.which("julia") is None, reason="no Julia toolchain (none installable here)")
def test_julia_loads_the_model(tmp_path):
    path = generate(tmp_path, "PVTOL.mo", "julia-mtk") / "PVTOL.jl"
    r = subprocess.run(["julia", "-e", f'include("{path}"); println(length(equations(sys)))'],
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip().endswith("6"), r.stderr
