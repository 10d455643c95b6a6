"""The table objects of ModelicaStandardTables (MLS 12.9.7) in the Python
targets (casadi-mx, casadi-sx, sympy, jax; templates/casadi-mx/tables.jinja,
session 20): Tables.mo, whose right-hand side reads a CombiTimeTable of
each of linear, Akima (periodic, shifted), constant (started late) and
Fritsch-Butland segments (extrapolated by the last two points), a
CombiTable1D of Steffen, modified Akima (held last point) and periodic
linear interpolation and a bilinear and a constant-segment CombiTable2D.
The lookups are expressions of each target: their values equal `causa
codegen --eval-rhs`, their derivatives (casadi's Jacobian, sympy's diff,
jax.grad) the native right-hand side's finite differences, and the
tables' time events are the module's time events."""

import numpy as np
import pytest

from conftest import generate, load, max_relative_error, native_rhs

STATES = ["x[1]", "x[2]", "x[3]", "x[4]"]
DISCRETES = ["linear.nextTimeEvent", "akima.nextTimeEvent", "stairs.nextTimeEvent", "fritsch.nextTimeEvent"]
TARGETS = ["casadi-mx", "casadi-sx", "sympy", "jax"]
# The time events of Tables.mo (test_fmi.py's TABLE_EVENTS): linear's
# points (Always), stairs' start 0.5 and its jump at 1
# (AtDiscontinuities), akima's shifted periodic points.
TABLE_EVENTS = [0.2, 0.5, 0.7, 1.0, 1.4, 2.0, 2.2, 3.0, 3.2, 3.7]


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    """(root, {target: module}) of Tables.mo's model Tables."""
    import jax

    jax.config.update("jax_enable_x64", True)
    root = tmp_path_factory.mktemp("tables_py")
    mods = {}
    for target in TARGETS:
        out = generate(root, "Tables.mo", target, model="Tables")
        mods[target] = load(out / "Tables.py", "Tables_" + target.replace("-", "_"))
    return root, mods


def parameters(mod):
    return [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]


def rhs(target, mod, t, x, d):
    """der(x) of the module at (t, x, d) and the parameters' values."""
    p = parameters(mod)
    if target.startswith("casadi"):
        return np.array(mod.f(x, [], p, t, d)).ravel()
    if target == "jax":
        return np.asarray(mod.ode_fn(t, np.asarray(x, dtype=float), (np.asarray(p, dtype=float), np.zeros(0), np.asarray(d, dtype=float))))
    cache = mod._M
    if "model" not in cache:
        cache["model"] = mod.Model()
    return np.array([float(v) for v in cache["model"].lambdify()(x, [], p, t, d)])


def random_points(rng, n):
    """Random times inside and beyond the tables' ranges with each time
    table's pending event before or after the time (the segment kept
    until the event)."""
    points = []
    for k in range(n):
        t = float(rng.uniform(-1.0, 9.0))
        pt = {"time": t}
        for name in STATES:
            pt[name] = float(rng.uniform(-2, 2))
        for j, name in enumerate(DISCRETES):
            pt[name] = float(t - rng.uniform(0, 0.5)) if (k + j) % 3 == 0 else float(t + rng.uniform(0, 1.5))
        points.append(pt)
    return points


def test_tables_module_does_not_present_table_data_as_parameters(tables):
    """A table's data is fixed at code generation (the lookups read the
    constructor's values): it is not among the module's PARAMETERS."""
    _, mods = tables
    for target, mod in mods.items():
        assert not [n for n in mod.PARAMETERS if ".table[" in n], target


@pytest.fixture(scope="module")
def native_points(tables):
    """40 random points and `causa codegen --eval-rhs` there."""
    root, _ = tables
    points = random_points(np.random.default_rng(20), 40)
    states, native = native_rhs(root, "Tables.mo", points, model="Tables")
    assert states == STATES
    return points, native


@pytest.mark.parametrize("target", TARGETS)
def test_tables_rhs_equals_native_at_random_points(tables, native_points, target):
    """der(x) at 40 random points equals `causa codegen --eval-rhs`."""
    _, mods = tables
    mod = mods[target]
    points, native = native_points
    got = [rhs(target, mod, pt["time"], [pt[n] for n in STATES], [pt[n] for n in DISCRETES]) for pt in points]
    err = max_relative_error(got, native)
    print(f"Tables {target}: rhs vs --eval-rhs over {len(points)} points: {err:.2e}")
    assert err <= 1e-12


def native_time_derivative(root, points, h=1e-6):
    """d der(x) / dt at the points by central differences of `--eval-rhs`
    (the discretes held)."""
    shifted = [dict(pt, time=pt["time"] + s) for pt in points for s in (h, -h)]
    _, xdot = native_rhs(root, "Tables.mo", shifted, model="Tables")
    xdot = np.asarray(xdot)
    return (xdot[0::2] - xdot[1::2]) / (2 * h)


def smooth_points(n):
    """Points where no time table's event is pending (each 10 ahead of the
    time), so that the lookups are their segment polynomials within the
    finite-difference step (a table point within 1e-6 of a lookup's
    abscissa at 12 random points: not at this seed)."""
    rng = np.random.default_rng(7)
    points = random_points(rng, n)
    for pt in points:
        for name in DISCRETES:
            pt[name] = pt["time"] + 10.0
    return points


@pytest.fixture(scope="module")
def native_slopes(tables):
    """12 smooth points and d der(x) / dt there by central differences of
    `--eval-rhs`."""
    root, _ = tables
    points = smooth_points(12)
    return points, native_time_derivative(root, points)


@pytest.mark.parametrize("target", TARGETS)
def test_tables_derivative_equals_native_finite_differences(tables, native_slopes, target):
    """The derivative of der(x) with respect to time through the lookups
    (casadi's Jacobian of f, sympy's diff of Model().f, jax.grad of
    ode_fn, jit and vmap composed) equals the native right-hand side's
    central differences: the segment polynomials are differentiated."""
    import jax

    _, mods = tables
    mod = mods[target]
    points, ref = native_slopes
    p = parameters(mod)
    got = []
    if target.startswith("casadi"):
        import casadi as ca

        names = mod.f.name_in()
        sym = {n: ca.MX.sym(n, mod.f.sparsity_in(i)) for i, n in enumerate(names)}
        out = mod.f.call(sym)["xdot"]
        jac = ca.Function("J", [sym[n] for n in names], [ca.jacobian(out, sym["t"])], names, ["J"])
        for pt in points:
            given = {"x": [pt[n] for n in STATES], "u": [], "p": p, "t": pt["time"], "d": [pt[n] for n in DISCRETES]}
            got.append(np.array(jac(*[given[n] for n in names])).ravel())
    elif target == "sympy":
        import sympy as sp

        m = mod.Model()
        dfdt = m.numeric(sp.diff(m.f, m.t))
        for pt in points:
            d = [pt[n] for n in DISCRETES]
            got.append(np.asarray(dfdt(pt["time"], [pt[n] for n in STATES], d, d, [0.0] * len(mod.ALGEBRAICS), [], p, float("nan"), 0.0), dtype=float).ravel())
    else:
        args = (np.asarray(p, dtype=float), np.zeros(0))

        def component(k):
            return jax.jit(jax.vmap(jax.grad(lambda t, x, d: mod.ode_fn(t, x, args + (d,))[k]), in_axes=(0, 0, 0)))

        ts = np.array([pt["time"] for pt in points])
        xs = np.array([[pt[n] for n in STATES] for pt in points])
        ds = np.array([[pt[n] for n in DISCRETES] for pt in points])
        got = np.stack([np.asarray(component(k)(ts, xs, ds)) for k in range(len(STATES))], axis=1)
    got = np.asarray(got)
    scale = np.maximum(np.abs(ref), 1.0)
    err = float(np.max(np.abs(got - ref) / scale))
    print(f"Tables {target}: d der(x)/dt vs native central differences over {len(points)} points: {err:.2e}")
    assert err <= 1e-6


@pytest.mark.parametrize("target", TARGETS)
def test_tables_time_events_are_the_module_time_events(tables, target):
    """From initial_discretes, next_time_event and update walk the tables'
    time events (MLS 8.5; context 1.13 `time_event`): each is a time
    event (is_time_event) and the sequence is the FMUs'."""
    _, mods = tables
    mod = mods[target]
    p = parameters(mod)
    x, d, status = mod.initial_discretes(0.0, [mod.START[n] for n in STATES], [], p)
    assert int(status) == 0
    assert not bool(mod.is_time_event(0.05, x, d, [], p))
    seen, t = [], 0.0
    while True:
        te = float(mod.next_time_event(t, x, d, [], p))
        if te > 4.0:
            break
        assert bool(mod.is_time_event(te, x, d, [], p)), te
        cond = mod.conditions(te - 1e-9, x, d, [], p)
        x, d, _c, status = mod.update(te, x, d, [], p, cond, True)
        assert int(status) == 0
        seen.append(te)
        t = te
    assert seen == pytest.approx(TABLE_EVENTS, abs=1e-12), seen
    assert float(mod.next_time_event(t, x, d, [], p)) == pytest.approx(4.2, abs=1e-12)
