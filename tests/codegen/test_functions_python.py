"""Compiled Modelica functions (context 1.7, MLS 12.4) in the Python
targets (casadi-mx, casadi-sx, sympy, jax; codegen's function_py.rs and
templates/casadi-mx/functions.jinja, session 21, issue 7).

PyFunctions.mo calls two functions causa-dae keeps compiled: regPieces,
nested `if`s of many branches with an early `return` and an `assert`
(Fluid's regFun3 shape, too large to inline), and hornerBreak, a `for`
loop with a run-time `break` (two outputs), an index by a run-time
Integer and an `assert`. Every Python target prints them as if-converted
graphs: the right-hand side equals `causa codegen --eval-rhs` at random
points, its Jacobian (casadi's, sympy's, jax's) the native right-hand
side's central differences, and a failing call (an index out of range, a
failed assert) gives NaN outputs as the simulator's. CompiledFunctions.mo's
`while` loops and run-time `for` range are jax's lax.while_loop (jit and
jvp compose); casadi and sympy refuse them naming the function."""

import numpy as np
import pytest

from conftest import causa, generate, load, max_relative_error, native_rhs, FIXTURES

TARGETS = ["casadi-mx", "casadi-sx", "sympy", "jax"]


def _jax():
    import jax

    jax.config.update("jax_enable_x64", True)
    return jax


@pytest.fixture(scope="module")
def modules(tmp_path_factory):
    """(root, {target: module}) of PyFunctions.mo."""
    _jax()
    root = tmp_path_factory.mktemp("functions_py")
    mods = {}
    for target in TARGETS:
        out = generate(root, "PyFunctions.mo", target)
        mods[target] = load(out / "PyFunctions.py", "PyFunctions_" + target.replace("-", "_"))
    return root, mods


def parameters(mod):
    return [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]


_SYMPY = {}


def rhs(target, mod, x):
    """der(x) of the module at x and the parameters' values."""
    p = parameters(mod)
    if target.startswith("casadi"):
        return np.array(mod.f(x, [], p)).ravel()
    if target == "jax":
        jax = _jax()
        return np.asarray(jax.jit(mod.ode_fn)(0.0, np.asarray(x, dtype=float), (np.asarray(p, dtype=float), np.zeros(0))))
    if "f" not in _SYMPY:
        _SYMPY["model"] = mod.Model()
        _SYMPY["f"] = _SYMPY["model"].lambdify()
    return np.array([float(v) for v in _SYMPY["f"](x, [], p)])


def random_points(n, seed):
    """Points across regPieces' branches (x1 below, inside and above
    [-0.5, 0.8]; x3 = d1 of each sign, and below -1) and hornerBreak's
    index 1..5 and break positions."""
    rng = np.random.default_rng(seed)
    return [{"time": 0.0, "x1": float(rng.uniform(-1.5, 2.0)), "x2": float(rng.uniform(-1.5, 1.5)),
             "x3": float(rng.uniform(-1.8, 1.5))} for _ in range(n)]


STATES = ["x1", "x2", "x3"]


@pytest.fixture(scope="module")
def native_points(modules):
    root, _ = modules
    points = random_points(24, 21)
    states, native = native_rhs(root, "PyFunctions.mo", points)
    assert states == STATES
    return points, native


def test_the_functions_are_compiled_not_inlined(modules):
    """The fixture tests what it means to: regPieces and hornerBreak are
    compiled functions of every module (COMPILED_FUNCTIONS), called from
    the right-hand side."""
    _, mods = modules
    for target, mod in mods.items():
        assert sorted(mod.COMPILED_FUNCTIONS) == ["PyFunctions.hornerBreak", "PyFunctions.regPieces"], target


@pytest.mark.parametrize("target", TARGETS)
def test_functions_rhs_equals_native_at_random_points(modules, native_points, target):
    """der(x) at 24 random points equals `causa codegen --eval-rhs`."""
    _, mods = modules
    points, native = native_points
    got = [rhs(target, mods[target], [pt[n] for n in STATES]) for pt in points]
    err = max_relative_error(got, native)
    print(f"PyFunctions {target}: rhs vs --eval-rhs over {len(points)} points: {err:.2e}")
    assert err <= 1e-12


def jacobian(target, mod, x):
    """d der(x) / dx of the module (its own derivatives)."""
    p = parameters(mod)
    if target.startswith("casadi"):
        import casadi as ca

        sym = mod.SYMBOL.sym("x", len(x))
        jac = ca.Function("J", [sym], [ca.jacobian(mod.f(sym, [], p), sym)])
        return np.array(jac(x))
    if target == "jax":
        jax = _jax()
        f = jax.jit(jax.jacfwd(lambda y: mod.ode_fn(0.0, y, (np.asarray(p, dtype=float), np.zeros(0)))))
        return np.asarray(f(np.asarray(x, dtype=float)))
    if "J" not in _SYMPY:
        model = _SYMPY.setdefault("model", mod.Model())
        _SYMPY["J"] = model.numeric(model.jacobian_x())
    zp = [0.0] * len(_SYMPY["model"].zp)
    return _SYMPY["J"](0.0, x, [], [], zp, [], p, float("nan"), 0.0).reshape(len(x), len(x))


@pytest.fixture(scope="module")
def native_jacobians(modules):
    """8 points and the native right-hand side's central differences
    there (step 1e-6)."""
    root, _ = modules
    points = random_points(8, 5)
    h = 1e-6
    shifted = [dict(pt, **{n: pt[n] + s}) for pt in points for n in STATES for s in (h, -h)]
    _, xdot = native_rhs(root, "PyFunctions.mo", shifted)
    xdot = np.asarray(xdot).reshape(len(points), len(STATES), 2, len(STATES))
    return points, (xdot[:, :, 0, :] - xdot[:, :, 1, :]).transpose(0, 2, 1) / (2 * h)


@pytest.mark.parametrize("target", TARGETS)
def test_functions_jacobian_equals_native_central_differences(modules, native_jacobians, target):
    """The Jacobian through the if-converted bodies (the selects pass the
    chosen branch's derivative) equals the native central differences."""
    _, mods = modules
    points, fd = native_jacobians
    for pt, ref in zip(points, fd):
        got = jacobian(target, mods[target], [pt[n] for n in STATES])
        assert np.allclose(got, ref, rtol=1e-5, atol=1e-7), (target, pt, got, ref)


@pytest.mark.parametrize("target", TARGETS)
def test_a_failing_call_gives_nan_outputs(modules, target):
    """hornerBreak at an index out of range (u = 7: c[7] of 6) or with tol
    <= 0 (its assert) returns NaN outputs, as fninterp's failed call; at
    valid arguments, numbers."""
    _, mods = modules
    f = mods[target].COMPILED_FUNCTIONS["PyFunctions.hornerBreak"]
    c = [1, 0.5, 0.25, 0.125, 0.0625, 0.03125]

    def call(*args):
        return [float(np.asarray(v, dtype=float).ravel()[0]) for v in f(*[float(a) for a in args])]

    ok = call(*c, 0.5, 1e-3, 3.0)
    assert np.all(np.isfinite(ok)) and abs(ok[0] - (sum(ci * 0.5**i for i, ci in enumerate(c)) + 0.25)) < 1e-12
    assert np.all(np.isnan(call(*c, 0.5, 1e-3, 7.0)))
    assert np.all(np.isnan(call(*c, 0.5, -1.0, 3.0)))


@pytest.fixture(scope="module")
def compiled_jax(tmp_path_factory):
    """CompiledFunctions.mo's jax module (while loops, a run-time range)."""
    _jax()
    root = tmp_path_factory.mktemp("functions_jax")
    out = generate(root, "CompiledFunctions.mo", "jax")
    return root, load(out / "CompiledFunctions.py", "CompiledFunctions_jax")


def test_jax_while_loops_equal_native_under_jit(compiled_jax):
    """CompiledFunctions.mo's `while` loops and run-time `for` are
    lax.while_loop: the jitted right-hand side at 20 random points equals
    `--eval-rhs`."""
    jax = _jax()
    root, mod = compiled_jax
    rng = np.random.default_rng(3)
    points = [{"time": 0.0, "x1": float(rng.uniform(-2, 2)), "x2": float(rng.uniform(-2, 2))} for _ in range(20)]
    states, native = native_rhs(root, "CompiledFunctions.mo", points)
    p = np.asarray(parameters(mod), dtype=float)
    f = jax.jit(lambda y: mod.ode_fn(0.0, y, (p, np.zeros(0))))
    got = [np.asarray(f(np.asarray([pt[n] for n in states]))) for pt in points]
    err = max_relative_error(got, native)
    print(f"CompiledFunctions jax (jit): rhs vs --eval-rhs over {len(points)} points: {err:.2e}")
    assert err <= 1e-12


def test_jax_while_loops_differentiate_forward(compiled_jax):
    """jax.jvp (forward mode, which lax.while_loop supports; reverse mode
    does not) through the while loops equals the native central
    differences along random directions."""
    jax = _jax()
    root, mod = compiled_jax
    rng = np.random.default_rng(9)
    h = 1e-6
    p = np.asarray(parameters(mod), dtype=float)
    f = jax.jit(lambda y: mod.ode_fn(0.0, y, (p, np.zeros(0))))
    for _ in range(4):
        x = rng.uniform(-2, 2, 2)
        d = rng.normal(size=2)
        pts = [{"time": 0.0, "x1": float(x[0] + s * d[0]), "x2": float(x[1] + s * d[1])} for s in (h, -h)]
        _, xdot = native_rhs(root, "CompiledFunctions.mo", pts)
        fd = (np.asarray(xdot[0]) - np.asarray(xdot[1])) / (2 * h)
        _, tangent = jax.jvp(f, (x,), (d,))
        assert np.allclose(np.asarray(tangent), fd, rtol=1e-5, atol=1e-7), (x, d, tangent, fd)


@pytest.mark.parametrize("target", ["casadi-mx", "casadi-sx", "sympy"])
def test_loop_free_targets_refuse_while_loops_naming_the_function(tmp_path, target):
    """casadi and sympy graphs cannot loop a run-time number of times:
    CompiledFunctions.mo is refused with EC001 naming the function and its
    span, the reason in the hint."""
    r = causa("codegen", str(FIXTURES / "CompiledFunctions.mo"), "--target", target, "-o", str(tmp_path / "out"))
    assert r.returncode == 1
    assert "error[EC001]" in r.stderr
    assert f"target `{target}` cannot express the function `CompiledFunctions.cbrtNewton`" in r.stderr
    assert "CompiledFunctions.mo:8:3" in r.stderr
    assert "a `while` loop" in r.stderr
