"""Hybrid models in the Python targets (template context 1.8): the
discretes as an argument of the right-hand side, the event iteration
`update` (when, pre, reinit, sample as time events), `initial_discretes`,
and algebraic loops in jax (lax.custom_root) and sympy (Newton on the
lambdified residual). Checked against closed forms, `causa codegen
--eval-rhs` and `causa simulate`, through the real consumers."""

import collections
import csv
import math

import numpy as np
import pytest

import hybrid_sim
from conftest import FIXTURES, causa, generate, load, max_relative_error

TARGETS = ["casadi-mx", "casadi-sx", "jax", "sympy"]

# A ball that bounces (reinit) and counts its impacts in a discrete
# Integer: the first impact is at sqrt(2 h0 / g), the count a step there.
BOUNCING_COUNTER = """model BouncingCounter
  parameter Real e = 0.8;
  parameter Real g = 9.81;
  Real h(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
  discrete Integer bounces(start = 0);
equation
  der(h) = v;
  der(v) = -g;
  when h < 0 then
    reinit(v, -e*pre(v));
    bounces = pre(bounces) + 1;
  end when;
end BouncingCounter;
"""


def emit(tmp_path, source, target):
    """The module of `source` (a fixture name or a Path) for `target`."""
    if target == "jax":
        jax_x64()
    path = source if not isinstance(source, str) else FIXTURES / source
    out = tmp_path / target
    r = causa("codegen", str(path), "--target", target, "-o", str(out))
    assert r.returncode == 0, r.stderr
    (py,) = out.glob("*.py")
    return load(py, f"{py.stem}_{target.replace('-', '_')}_{tmp_path.name}")


def jax_x64():
    import jax

    jax.config.update("jax_enable_x64", True)
    return jax


def rhs_of(mod, target):
    """rhs(t, x, d, u, p) and indicators(t, x, d, u, p) of the module."""
    if target.startswith("casadi"):
        names = mod.f.name_in()

        def call(fn, t, x, d, u, p):
            given = {"x": x, "u": u, "p": p, "t": t, "d": d}
            return np.array(fn(*[given[n] for n in fn.name_in()])).ravel()

        assert names[:3] == ["x", "u", "p"]
        zc = getattr(mod, "zero_crossings", None)
        return (lambda *a: call(mod.f, *a)), (lambda *a: call(zc, *a) if zc is not None else np.zeros(0))
    if target == "jax":
        jax = jax_x64()
        args = (lambda d, u, p: (np.asarray(p, float), np.asarray(u, float), np.asarray(d, float))) if mod.DISCRETES else (
            lambda d, u, p: (np.asarray(p, float), np.asarray(u, float)))
        f = jax.jit(lambda t, x, a: mod.ode_fn(t, x, a))
        z = jax.jit(lambda t, x, a: mod.zero_crossings(t, x, a))
        return (lambda t, x, d, u, p: np.asarray(f(t, np.asarray(x, float), args(d, u, p)))), (
            lambda t, x, d, u, p: np.asarray(z(t, np.asarray(x, float), args(d, u, p))))
    m = mod.Model()
    f, z = m.numeric(m.f), m.numeric(m.zero_crossings)
    nz = len(m.zp)
    return (lambda t, x, d, u, p: f(t, x, d, d, [0.0] * nz, u, p, math.nan, 0.0)), (
        lambda t, x, d, u, p: z(t, x, d, d, [0.0] * nz, u, p, math.nan, 0.0))


def api_of(mod, target):
    u = [mod.INPUT_START[n] for n in mod.INPUTS]
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    rhs, ind = rhs_of(mod, target)
    return hybrid_sim.Api(lambda t, x, d: rhs(t, x, d, u, p), lambda t, x, d: ind(t, x, d, u, p), mod, u, p)


def native_result(tmp_path, source, stop):
    path = source if not isinstance(source, str) else FIXTURES / source
    out = tmp_path / "native.csv"
    r = causa("simulate", str(path), "--stop", str(stop), "--tolerance", "1e-10", "-o", str(out))
    assert r.returncode == 0, r.stderr
    return list(csv.DictReader(open(out)))


def compare_with_native(mod, target, rows, stop):
    """max relative error (1 + |v|) of the states and discretes at the
    output points away from events (an output time within 1e-9 of an
    event instant may lie on either side of it)."""
    count = collections.Counter(float(r["time"]) for r in rows)
    events = [t for t, k in count.items() if k > 1]
    times = sorted(t for t in count if t <= stop)
    res = hybrid_sim.simulate(api_of(mod, target), [mod.START[n] for n in mod.STATES], 0.0, stop, 1e-2, times)
    last = {float(r["time"]): r for r in rows}
    worst, compared = 0.0, 0
    for t, (x, d) in zip(times, res):
        if any(abs(t - e) < 1e-9 for e in events):
            continue
        # The sample instants k Ts of the fixtures are events too.
        if "Ts" in mod.PARAMETER_VALUES and abs(t / mod.PARAMETER_VALUES["Ts"] - round(t / mod.PARAMETER_VALUES["Ts"])) < 1e-9:
            continue
        for n, v in list(zip(mod.STATES, x)) + list(zip(mod.DISCRETES, d)):
            worst = max(worst, abs(float(last[t][n]) - v) / (1 + abs(float(last[t][n]))))
            compared += 1
    assert compared > 20
    return worst


@pytest.mark.parametrize("target", TARGETS)
def test_bouncing_counter_closed_form_and_native(tmp_path, target):
    """The first impact at sqrt(2 h0 / g) (located on the emitted
    indicator), v+ = -e v-, the counter 1 after it; the whole run matches
    causa simulate."""
    src = tmp_path / "BouncingCounter.mo"
    src.write_text(BOUNCING_COUNTER)
    mod = emit(tmp_path, src, target)
    assert mod.DISCRETES == ["bounces"] and mod.DISCRETE_START == {"bounces": 0.0}
    e, g = mod.PARAMETER_VALUES["e"], mod.PARAMETER_VALUES["g"]
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    x, d, status = mod.initial_discretes(0.0, [1.0, 0.0], [], p)
    assert int(status) == 0 and list(np.asarray(d, float)) == [0.0]
    t_hit = math.sqrt(2 / g)
    before = [1e-9, -g * (t_hit - 1e-9)]  # just before the impact (h > 0)
    at = [-1e-12, -g * t_hit]
    cond = mod.conditions(t_hit - 1e-9, before, d, [], p)
    assert list(np.asarray(cond, float)) == [0.0]
    xn, dn, cn, status = mod.update(t_hit, at, d, [], p, cond, False)
    assert int(status) == 0
    assert abs(float(np.asarray(xn)[1]) - e * g * t_hit) < 1e-12 and float(np.asarray(dn)[0]) == 1.0
    assert list(np.asarray(cn, float)) == [1.0]
    # No event without a condition change: the same point again fires nothing.
    x2, d2, _c, status = mod.update(t_hit, xn, dn, [], p, cn, False)
    assert int(status) == 0 and float(np.asarray(d2)[0]) == 1.0 and float(np.asarray(x2)[1]) == float(np.asarray(xn)[1])
    rows = native_result(tmp_path, src, 1.3)
    assert compare_with_native(mod, target, rows, 1.3) < 1e-6


@pytest.mark.parametrize("target", TARGETS)
def test_sampled_controller_event_iteration(tmp_path, target):
    """SampledPI (sample(0, Ts), Real, Integer and Boolean discretes): the
    event at t = 0 computes e = r - y, I = Ts e, u = min(umax, Kp e + Ki I)
    and saturated, n = 1 (closed form); the sampled-data loop matches causa
    simulate over 1 s."""
    mod = emit(tmp_path, "SampledPI.mo", target)
    assert mod.DISCRETES == ["e", "I", "u", "saturated", "n"]
    pv = mod.PARAMETER_VALUES
    p = [pv[n] for n in mod.PARAMETERS]
    x, d, status = mod.initial_discretes(0.0, [0.0], [], p)
    assert int(status) == 0
    assert bool(mod.is_time_event(0.0, x, d, [], p)) and not bool(mod.is_time_event(0.05, x, d, [], p))
    assert abs(float(mod.next_time_event(0.0, x, d, [], p)) - pv["Ts"]) < 1e-15
    x, d, c, status = mod.update(0.0, x, d, [], p, mod.conditions(0.0, x, d, [], p), True)
    e = pv["r"] - 0.0
    integral = pv["Ts"] * e
    want = [e, integral, min(pv["umax"], pv["Kp"] * e + pv["Ki"] * integral), 1.0, 1.0]
    assert int(status) == 0 and np.allclose(np.asarray(d, float), want, rtol=0, atol=1e-15)
    # Outside a time event sample(...) is false: nothing fires.
    _x, d2, _c, _s = mod.update(0.05, x, d, [], p, c, False)
    assert np.array_equal(np.asarray(d2, float), np.asarray(d, float))
    rows = native_result(tmp_path, "SampledPI.mo", 1.0)
    assert compare_with_native(mod, target, rows, 1.0) < 1e-6


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("fixture", ["Thermostat.mo", "SampledHold.mo"])
def test_discrete_equations_and_pre_of_algebraics_match_native(tmp_path, target, fixture):
    """Thermostat (a Boolean discrete equation with hysteresis through
    pre(heating), the `when heating` counter) and SampledHold (pre of the
    algebraic v in a sampled `when`) simulate through the emitted
    interface to causa simulate's result."""
    mod = emit(tmp_path, fixture, target)
    rows = native_result(tmp_path, fixture, 2.0)
    assert compare_with_native(mod, target, rows, 2.0) < 1e-6


@pytest.mark.parametrize("target", TARGETS)
def test_rhs_reads_the_discretes_like_native(tmp_path, target):
    """der(T) of Thermostat with heating on and off equals the native
    right-hand side at the same discretes (`--eval-rhs` takes them as
    point entries)."""
    import json

    mod = emit(tmp_path, "Thermostat.mo", target)
    rhs, _ind = rhs_of(mod, target)
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    points = [{"time": 0.0, "T": T, "heating": h, "starts": s} for T, h, s in [(19.0, 0.0, 0.0), (17.5, 1.0, 3.0), (25.0, 1.0, 1.0)]]
    path = tmp_path / "points.json"
    path.write_text(json.dumps(points))
    r = causa("codegen", str(FIXTURES / "Thermostat.mo"), "--eval-rhs", str(path))
    assert r.returncode == 0, r.stderr
    native = json.loads(r.stdout)["xdot"]
    got = [rhs(pt["time"], [pt["T"]], [pt[n] for n in mod.DISCRETES], [], p) for pt in points]
    assert max_relative_error(got, native) < 1e-14
    q, a, Tenv = (mod.PARAMETER_VALUES[n] for n in ["q", "a", "Tenv"])
    assert abs(got[1][0] - (q - a * (17.5 - Tenv))) < 1e-12 and abs(got[0][0] + a * (19.0 - Tenv)) < 1e-12


def test_jax_algebraic_loop_newton_and_implicit_derivative(tmp_path):
    """y + y^3 = x solved in lax.custom_root: der(x) = -k y at the real
    root, its derivative the implicit function's -k / (1 + 3 y^2); jit and
    vmap compose."""
    jax = jax_x64()
    import jax.numpy as jnp

    mod = emit(tmp_path, "AlgebraicLoop.mo", "jax")
    p, u = mod.default_args()
    k = float(p[0])

    def f(x):
        return mod.ode_fn(0.0, jnp.array([x]), (p, u))[0]

    for x in [2.0, 10.0, -3.0]:
        y = -float(f(x)) / k
        assert abs(y + y**3 - x) < 1e-12
        assert abs(float(jax.grad(f)(x)) + k / (1 + 3 * y * y)) < 1e-12
    assert np.allclose(np.asarray(jax.vmap(f)(jnp.array([2.0, 10.0]))), [-k * 1.0, -k * 2.0], atol=1e-12)
    assert abs(float(jax.jit(f)(2.0)) + k) < 1e-12
    z = mod.algebraics(0.0, jnp.array([10.0]), (p, u))
    assert abs(float(z[0]) - 2.0) < 1e-12


def test_sympy_algebraic_loop_stays_symbolic(tmp_path):
    """The loop's tearing variable is a symbol of f; lambdify solves it by
    Newton; jacobian_x is the total derivative -k / (1 + 3 y^2) (implicit
    function theorem) and linearize evaluates it at the loop's solution."""
    import sympy as sp

    mod = emit(tmp_path, "AlgebraicLoop.mo", "sympy")
    m = mod.Model()
    ((v, g, guess),) = m.loops
    assert guess == [0.5] and sp.simplify(g[0] - (v[0] + v[0] ** 3 - m.x[0])) == 0
    k = mod.PARAMETER_VALUES["k"]
    f = m.lambdify()
    for x in [2.0, 10.0, -3.0]:
        y = -float(f([x], [], [k])[0]) / k
        assert abs(y + y**3 - x) < 1e-12
    jx = m.jacobian_x()
    assert sp.simplify(jx[0, 0] + m.p[0] / (1 + 3 * v[0] ** 2)) == 0
    A, _B = m.linearize([2.0], [], [k])
    assert abs(float(A[0, 0]) + k / 4) < 1e-12


@pytest.mark.parametrize("target", ["jax", "sympy"])
def test_loop_rhs_matches_native(tmp_path, target):
    """The loop targets' right-hand side equals `--eval-rhs` (which solves
    the residual form) at several states."""
    import json

    mod = emit(tmp_path, "AlgebraicLoop.mo", target)
    rhs, _ = rhs_of(mod, target)
    points = [{"time": 0.0, "x": x, "k": 1.3} for x in [0.5, 2.0, -7.0]]
    path = tmp_path / "points.json"
    path.write_text(json.dumps(points))
    r = causa("codegen", str(FIXTURES / "AlgebraicLoop.mo"), "--eval-rhs", str(path))
    assert r.returncode == 0, r.stderr
    native = json.loads(r.stdout)["xdot"]
    got = [rhs(0.0, [pt["x"]], [], [], [pt["k"]]) for pt in points]
    assert max_relative_error(got, native) < 1e-10


@pytest.mark.parametrize("target", TARGETS)
def test_bound_top_level_inputs_are_not_free(tmp_path, target):
    """BoundInput: a top-level input with a declaration equation is given
    by that equation (MLS 4.4.2.2, 4.7), not set from outside: `gain` is an
    algebraic, `color` discretes their equations assign (before, they
    were inputs and the discrete equations had no discrete to assign: a
    template error); only `u` is an input. The run matches causa simulate."""
    mod = emit(tmp_path, "BoundInput.mo", target)
    assert mod.INPUTS == ["u"]
    assert "gain" in mod.ALGEBRAICS
    assert {"color[1]", "color[2]", "color[3]", "c"} <= set(mod.DISCRETES)
    rows = native_result(tmp_path, "BoundInput.mo", 1.0)
    assert compare_with_native(mod, target, rows, 1.0) < 1e-6
