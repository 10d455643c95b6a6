"""Generate each target's module for the fixtures with the real `causa`
binary and import it: the consumers (CasADi, SymPy, JAX) are the test.

CAUSA_BIN names the binary (default: target/debug/causa of this checkout).
"""

import importlib.util
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "test-fixtures" / "codegen"
CAUSA = os.environ.get("CAUSA_BIN", str(ROOT / "target" / "debug" / "causa"))


def causa(*args):
    return subprocess.run([CAUSA, *args], capture_output=True, text=True)


def generate(tmp_root, fixture, target, model=None):
    out = tmp_root / target
    args = ["codegen", str(FIXTURES / fixture), "--target", target, "-o", str(out)]
    if model:
        args += ["--model", model]
    r = causa(*args)
    assert r.returncode == 0, r.stderr
    return out


def load(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def pvtol(tmp_path_factory):
    """{target: module} of PVTOL for the Python targets."""
    root = tmp_path_factory.mktemp("pvtol")
    mods = {}
    for target in ["casadi-mx", "casadi-sx", "sympy", "jax"]:
        out = generate(root, "PVTOL.mo", target)
        mods[target] = load(out / "PVTOL.py", "PVTOL_" + target.replace("-", "_"))
    return mods


def native_rhs(tmp_root, fixture, points, model=None, uncertainty=False):
    """der(x) at `points` ([{name: value, "time": t}]) evaluated natively by
    `causa codegen --eval-rhs` (the simulator's path, no template): the
    reference for the generated code. Returns (state names, [xdot]), and
    with `uncertainty` its per-point absolute uncertainty too."""
    import json

    path = tmp_root / "points.json"
    path.write_text(json.dumps(points))
    args = ["codegen", str(FIXTURES / fixture), "--eval-rhs", str(path)]
    if model:
        args += ["--model", model]
    r = causa(*args)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    if uncertainty:
        return out["states"], out["xdot"], out["uncertainty"]
    return out["states"], out["xdot"]


def random_points(rng, n=5):
    """n random PVTOL points: states, inputs and parameters by name."""
    points = []
    for _ in range(n):
        pt = {"time": float(rng.uniform(0, 10))}
        for name in ["x", "z", "theta", "vx", "vz", "omega"]:
            pt[name] = float(rng.uniform(-2, 2))
        pt["T"] = float(rng.uniform(0, 50))
        pt["M"] = float(rng.uniform(-1, 1))
        for name, value in [("m", 2.496), ("J", 0.0344), ("g", 9.80665)]:
            pt[name] = float(value * rng.uniform(0.5, 1.5))
        points.append(pt)
    return points


def max_relative_error(a, b):
    """max |a - b| / max(|a|, |b|) elementwise (0 where both are 0)."""
    import numpy as np

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = np.maximum(np.abs(a), np.abs(b))
    err = np.where(scale > 0, np.abs(a - b) / np.where(scale > 0, scale, 1), 0.0)
    return float(np.max(err))


def model_of(path):
    """`--model NAME` for a fixture of test-fixtures/sim: the `model` of its
    .toml when it names one, else the last model of a file that holds
    several top-level classes (the fixtures declare their parts first),
    else none (the file's one top-level class; classes nested in it, as
    outer-function-defaults' `Body`, are not candidates)."""
    import re

    toml = path.with_suffix(".toml")
    for line in toml.read_text().splitlines() if toml.exists() else []:
        key, _, value = line.partition("=")
        if key.strip() == "model":
            return ["--model", value.strip().strip('"')]
    text = path.read_text()
    classes = re.findall(r"^(?:partial\s+)?(?:model|connector|block|record|package|function|class)\s+(\w+)", text, re.M)
    models = re.findall(r"^model\s+(\w+)", text, re.M)
    if len(classes) > 1 and models:
        return ["--model", models[-1]]
    return []


def simulate_rows(fixture, tolerance="1e-10", model=None):
    """`causa simulate` of the fixture (its class `model` when it holds
    several): {rounded time: [rows as {name: value}]} (an event instant
    has the rows before and after it)."""
    r = causa("simulate", str(FIXTURES / f"{fixture}.mo"), "--tolerance", tolerance,
              *(["--model", model] if model else []))
    assert r.returncode == 0, r.stderr
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    header = [h.strip().strip('"') for h in rows[0]]
    ref = {}
    for row in rows[1:]:
        ref.setdefault(round(float(row[0]), 9), []).append(dict(zip(header, map(float, row))))
    return ref


def native_series(fixture, names, tolerance="1e-10", model=None):
    """simulate_rows with each row the values of `names`, in order."""
    return {t: [[row[n] for n in names] for row in rows]
            for t, rows in simulate_rows(fixture, tolerance, model).items()}
