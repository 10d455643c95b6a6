"""The initialization of the Python targets (MLS 8.6): `initialize(t, x0,
u, p) -> (x, d, status, message)` solves the initial equations for the
free states (FREE_STATES) by Newton's method, with the discretes of the
initialization and its initial event, and gives causa simulate's first
output row; an initialization without a solution is status 2 with the
reason, never a silently unsolved start."""

import csv

import numpy as np
import pytest

from conftest import FIXTURES, causa, load

TARGETS = ["casadi-mx", "casadi-sx", "jax", "sympy"]

# Nonlinear steady state: der(x) = 0 gives x = sqrt((a + w) / k) from the
# start 1 (Newton), y is fixed, w an algebraic of it.
NONLINEAR = """model InitialNonlinear
  parameter Real k = 2;
  parameter Real a = 3;
  Real x(start = 1);
  Real y(start = 0.5, fixed = true);
  Real w;
initial equation
  der(x) = 0;
equation
  der(x) = a - k * x * x + w;
  w = 0.1 * y;
  der(y) = -y;
end InitialNonlinear;
"""

# Discretes at the initialization: pre(n) = 3 gives n (initial_discretes),
# x = x0 n then reads it, der(v) = 0 is solved with m at its start (0),
# and the initial event sets m = 2 n (when initial()), as causa simulate.
HYBRID = """model InitialHybrid
  parameter Real x0 = 2;
  Real x;
  Real v(start = 1);
  discrete Integer n(start = 0);
  discrete Real m(start = 0);
initial equation
  x = x0 * n;
  pre(n) = 3;
  der(v) = 0;
equation
  der(x) = -0.5 * x + n;
  der(v) = m - v;
  when x > 9 then
    n = pre(n) + 1;
  end when;
  when initial() then
    m = 2 * n;
  end when;
end InitialHybrid;
"""

# No real solution: x * x = -1.
UNSOLVABLE = """model InitialUnsolvable
  Real x(start = 1);
initial equation
  x * x = -1;
equation
  der(x) = -x;
end InitialUnsolvable;
"""


def emit(tmp_path, source, target):
    if target == "jax":
        import jax

        jax.config.update("jax_enable_x64", True)
    out = tmp_path / target
    r = causa("codegen", str(source), "--target", target, "-o", str(out))
    assert r.returncode == 0, r.stderr
    (py,) = out.glob("*.py")
    return load(py, f"{py.stem}_{target.replace('-', '_')}_{tmp_path.name}")


def fixture(tmp_path, text):
    if text.endswith(".mo"):
        return FIXTURES / text
    path = tmp_path / (text.split()[1] + ".mo")
    path.write_text(text)
    return path


def first_row(tmp_path, source):
    out = tmp_path / "native.csv"
    r = causa("simulate", str(source), "--stop", "0.1", "-o", str(out))
    assert r.returncode == 0, r.stderr
    return next(csv.DictReader(open(out)))


def initialize(mod):
    u = [mod.INPUT_START[n] for n in mod.INPUTS]
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    return mod.initialize(0.0, [mod.START[n] for n in mod.STATES], u, p)


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("text", ["InitialSteady.mo", NONLINEAR, HYBRID])
def test_initialize_matches_native_first_row(tmp_path, target, text):
    source = fixture(tmp_path, text)
    mod = emit(tmp_path, source, target)
    x, d, status, message = initialize(mod)
    assert int(status) == 0, message
    row = first_row(tmp_path, source)
    assert mod.FREE_STATES, "the fixture has free states"
    for n, v in list(zip(mod.STATES, x)) + list(zip(mod.DISCRETES, d)):
        assert abs(float(row[n]) - float(v)) <= 1e-9 * (1 + abs(float(row[n]))), (n, v, row[n])
    # The free states solve the initial equations at the result (the
    # hybrid fixture: with the discretes before its initial event, m = 0).
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    if mod.DISCRETES:
        before = np.array(d, dtype=float)
        before[mod.DISCRETES.index("m")] = mod.DISCRETE_START["m"]
        res = mod.initial_residuals(0.0, x, [], p, before)
        assert list(d) == [3.0, 6.0]
    else:
        res = mod.initial_residuals(0.0, x, [], p)
    assert np.max(np.abs(res), initial=0.0) <= 1e-9


def test_nonlinear_steady_state_closed_form(tmp_path):
    mod = emit(tmp_path, fixture(tmp_path, NONLINEAR), "casadi-mx")
    x, _d, status, _message = initialize(mod)
    assert int(status) == 0
    assert mod.FREE_STATES == [mod.STATES.index("x")]
    assert x[mod.STATES.index("x")] == pytest.approx(np.sqrt((3 + 0.05) / 2), rel=1e-12)
    assert x[mod.STATES.index("y")] == 0.5


@pytest.mark.parametrize("target", TARGETS)
def test_unsolvable_initialization_is_a_failure_with_its_reason(tmp_path, target):
    mod = emit(tmp_path, fixture(tmp_path, UNSOLVABLE), target)
    x, _d, status, message = initialize(mod)
    assert int(status) == 2
    assert "did not converge" in message or "singular" in message, message
    assert list(x) == [mod.START[n] for n in mod.STATES]


@pytest.mark.parametrize("target", TARGETS)
def test_the_whole_initialization_system_when_the_free_states_alone_fail(tmp_path, target):
    """A gas volume whose initial equations fix the algebraics p and T
    (the sim fixture init-algebraic-start-guess): over its free states m
    and U alone the initialization is singular at m = U = 0 and not real
    at the nominal guesses, so causa simulate solves the whole
    initialization system (every state derivative and algebraic too, from
    their start values, MLS 8.6; causa-sim `init.rs` `solve_whole`) and
    refines it over the free states. `initialize` does the same (context
    1.11 `initial_blocks`, block by block) and gives causa simulate's first
    row; before, it was status 2 ("the initialization system is
    singular")."""
    source = FIXTURES.parent / "sim" / "init-algebraic-start-guess.mo"
    mod = emit(tmp_path, source, target)
    x, _d, status, message = initialize(mod)
    assert int(status) == 0, message
    # The analytic initial state: m = p0 V / (R T0), U = m cv T0.
    m0 = 3e5 * 0.1 / (287 * 300)
    assert abs(x[mod.STATES.index("m")] - m0) <= 1e-12 * m0, x
    assert abs(x[mod.STATES.index("U")] - m0 * 718 * 300) <= 1e-9 * m0 * 718 * 300, x
    row = first_row(tmp_path, source)
    for n, v in zip(mod.STATES, x):
        assert abs(float(row[n]) - float(v)) <= 1e-9 * (1 + abs(float(row[n]))), (n, v, row[n])
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    assert np.max(np.abs(mod.initial_residuals(0.0, x, [], p))) <= 1e-6
