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
