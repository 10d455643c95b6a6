"""Events, the DAE residual form and refusals, through the real consumers
(CasADi) and the real `causa` binary."""

import json
import math
import os

import numpy as np
import pytest

from conftest import FIXTURES, causa, generate, load, native_rhs


def test_casadi_bouncing_ball_events(tmp_path):
    """Integrate f, locate the zero crossing of h, apply the reset map: the
    first impact is at sqrt(2 h0 / g) and the rebound speed is e times the
    impact speed."""
    import casadi as ca

    mod = load(generate(tmp_path, "BouncingBall.mo", "casadi-mx") / "BouncingBall.py", "BB_casadi")
    assert mod.STATES == ["h", "v"] and mod.PARAMETERS == ["e", "g"]
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    e, g = p
    x = ca.MX.sym("x", 2)
    dt = ca.MX.sym("dt")
    ode = {"x": x, "p": dt, "ode": dt * mod.f(x, [], p)}
    step = ca.integrator("step", "cvodes", ode, 0, 1, {"abstol": 1e-12, "reltol": 1e-12})
    ev = mod.EVENTS[0]
    assert ev["zero_crossing"] == 0 and ev["actions"] == ["reinit"]
    x0 = np.array([mod.START["h"], mod.START["v"]])
    # Bisect the event time on the indicator h - 0.
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = (lo + hi) / 2
        xm = np.array(step(x0=x0, p=mid)["xf"]).ravel()
        if float(mod.zero_crossings(xm, [], p)) > 0:
            lo = mid
        else:
            hi = mid
    t_hit = hi
    x_hit = np.array(step(x0=x0, p=t_hit)["xf"]).ravel()
    x_plus = np.array(ev["reset"](x_hit, [], p)).ravel()
    assert abs(t_hit - math.sqrt(2 * 1.0 / g)) < 1e-9
    assert abs(x_plus[1] + e * x_hit[1]) < 1e-12 and x_plus[1] > 0


def test_casadi_algebraic_loop_uses_the_residual(tmp_path):
    """y + y^3 = x is not solved by the BLT: a rootfinder on the emitted F
    gives xdot = -k y with y the real root; f and alg solve the loop
    themselves (casadi-mx: ca.rootfinder in the MX graph; casadi-sx: the
    tearing variable a symbol of the SX expressions, the rootfinder chained
    in an MX Function) to the same values, and their derivative is the
    implicit function's."""
    import casadi as ca

    for target in ["casadi-mx", "casadi-sx"]:
        mod = load(generate(tmp_path / target, "AlgebraicLoop.mo", target) / "AlgebraicLoop.py",
                   "AL_" + target.replace("-", "_"))
        k = mod.PARAMETER_VALUES["k"]
        assert mod.ALGEBRAICS == ["y"]
        w = ca.MX.sym("w", 2)  # (der(x), y)
        x = 2.0
        res = mod.F(w[0], x, w[1], [], [k])
        solve = ca.rootfinder("solve", "newton", ca.Function("r", [w], [res]))
        xdot, y = np.array(solve([0.0, 1.0])).ravel()
        assert abs(y + y**3 - x) < 1e-12 and abs(y - 1.0) < 1e-12
        assert abs(xdot + y) < 1e-12
        for x in [2.0, 10.0, -3.0]:
            y = float(mod.alg([x], [], [k]))
            # Newton stops at a residual below 1e-10 (1 + |y|) or a step
            # below 1e-12 (1 + |y|) (the template, causa simulate's tests):
            # |residual| / |d residual / dy| <= 1e-9.
            assert abs(y + y**3 - x) / (1 + 3 * y * y) < 1e-9, target
            assert abs(float(mod.f([x], [], [k])) + k * y) < 1e-12, target
            # d xdot / dx = -k dy/dx = -k / (1 + 3 y^2)
            X = ca.MX.sym("X")
            dfdx = ca.Function("d", [X], [ca.jacobian(mod.f(X, [], [k]), X)])
            assert abs(float(dfdx(x)) + k / (1 + 3 * y * y)) < 1e-9, target


def test_casadi_loop_converges_at_the_rounding_of_off_state_rows(tmp_path):
    """An ideal switch's off state (OffStateLoop: 1e4 A through 1e-6 S, v
    near 1e10 V): at the root the residual is at the rounding of its 1e4 A
    terms and the next Newton step 1e-6 V, so CasADi's absolute tests
    (max |G| <= 1e-14, max |step| <= 1e-9) were never met and its line
    search failed at the solution ("rootfinder process failed":
    ThyristorBridge2mPulse_RLV's bridge). The loop's tests are causa
    simulate's, relative to the unknowns' scale (1e-10 (1 + |v|) for the
    residual, 1e-12 (1 + |v|) for the step): f and alg give the root, which
    a bisection finds to the last bits, and the implicit function's
    derivative."""
    import casadi as ca

    def residual(v, x):
        return 1e4 * (1 + x) + 3.7e3 * math.sin(x) - 1e-6 * v * (2 + math.tanh(v / 1e9))

    def root(x):
        lo, hi = 0.0, 1e11  # residual(lo) > 0 > residual(hi): increasing in v
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if residual(mid, x) > 0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    for target in ["casadi-mx", "casadi-sx"]:
        mod = load(generate(tmp_path / target, "OffStateLoop.mo", target) / "OffStateLoop.py",
                   "OSL_" + target.replace("-", "_"))
        p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
        for x in [1.0, 0.3, -0.7, 2.0, 5.0]:
            v = float(mod.alg([x], [], p))
            ref = root(x)
            assert abs(v - ref) <= 1e-12 * abs(ref), (target, x, v, ref)
            assert abs(float(mod.f([x], [], p)) - (-1e-10 * ref - 0.1 * x)) <= 1e-12, (target, x)
            # d xdot / dx = -1e-10 dv/dx, dv/dx = -(dG/dx) / (dG/dv)
            h = 1e-6 * ref
            dgdv = (residual(ref + h, x) - residual(ref - h, x)) / (2 * h)
            dgdx = 1e4 + 3.7e3 * math.cos(x)
            X = ca.MX.sym("X")
            dfdx = ca.Function("d", [X], [ca.jacobian(mod.f(X, [], p), X)])
            assert abs(float(dfdx(x)) - (-0.1 - 1e-10 * (-dgdx / dgdv))) <= 1e-6, (target, x)


def test_casadi_loop_takes_the_step_its_rootfinder_leaves(tmp_path):
    """OffStateTriac (MSL IdealTriacCircuit's loop: two ideal thyristors
    off, 1e-5 S rows beside 1 and 100 ohm ones): CasADi's Newton stops,
    without taking it, at a step of at most abstolStep, which left the
    thyristors' s 1e-13 off and der(vC) at t = 0, exactly a balance of
    1e-5 A currents, 1.1e-15 against the native 0 +- 8.3e-19 (the
    breadth's casadi fail on IdealTriacCircuit, SinglePhaseTwoLevel_R and
    Utilities.Transistor). The loop solver takes that last step."""
    points = [{"time": 0.0, "vC": 0.0}, {"time": 0.0, "vC": 0.3}, {"time": 0.1, "vC": -0.2}]
    _, ref, unc = native_rhs(tmp_path, "OffStateTriac.mo", points, uncertainty=True)
    for target in ["casadi-mx", "casadi-sx"]:
        mod = load(generate(tmp_path / target, "OffStateTriac.mo", target) / "OffStateTriac.py",
                   "OST_" + target.replace("-", "_"))
        p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
        d = [mod.DISCRETE_START[n] for n in mod.DISCRETES]
        for pt, r, u in zip(points, ref, unc):
            got = float(mod.f([pt["vC"]], [], p, pt["time"], d))
            assert abs(got - r[0]) <= u[0] + 4 * 2.2e-16 * abs(r[0]), (target, pt, got, r[0], u[0])


def test_loop_started_at_a_kink(tmp_path):
    """KinkStart: the loop's start values (m = 0, so a = b = 0) are a kink
    of sqrt(a^2 + b^2), whose Jacobian there is NaN, and not its solution
    m = 0.2 / (1 - sqrt((x + c)^2 + x^2)). CasADi's rootfinder stopped at
    the start (SMEE_LoadDump at rest: der(x) 1.0 off, then reported
    unsolved), sympy's and jax's Newton gave NaN; each now starts again
    beside it. der(x) and its derivative are the closed form's."""
    import casadi as ca
    import jax

    jax.config.update("jax_enable_x64", True)

    def closed(x, c):
        s = math.hypot(x + c, x)
        return 1 - x - 0.2 / (1 - s), -1 - 0.2 * ((x + c) + x) / s / (1 - s) ** 2

    s = load(generate(tmp_path / "sympy", "KinkStart.mo", "sympy") / "KinkStart.py", "KS_sympy")
    j = load(generate(tmp_path / "jax", "KinkStart.mo", "jax") / "KinkStart.py", "KS_jax")
    f = s.Model().lambdify()
    p = [s.PARAMETER_VALUES[n] for n in s.PARAMETERS]
    args = (np.array(p), np.array([]))
    for x in [0.0, 0.3, -0.7]:
        xdot, dxdot = closed(x, s.PARAMETER_VALUES["c"])
        assert abs(float(f([x], [], p)[0]) - xdot) <= 1e-14, ("sympy", x)
        assert abs(float(j.ode_fn(0.0, np.array([x]), args)[0]) - xdot) <= 1e-14, ("jax", x)
        g = float(jax.grad(lambda y: j.ode_fn(0.0, y, args)[0])(np.array([x]))[0])
        assert abs(g - dxdot) <= 1e-9 * abs(dxdot), ("jax grad", x, g, dxdot)

    for target in ["casadi-mx", "casadi-sx"]:
        mod = load(generate(tmp_path / target, "KinkStart.mo", target) / "KinkStart.py",
                   "KS_" + target.replace("-", "_"))
        p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
        c = mod.PARAMETER_VALUES["c"]
        X = ca.MX.sym("X")
        dfdx = ca.Function("d", [X], [ca.jacobian(mod.f(X, [], p), X)])
        for x in [0.0, 0.3, -0.7]:
            xdot, dxdot = closed(x, c)
            assert abs(float(mod.f([x], [], p)) - xdot) <= 1e-14, (target, x)
            assert abs(float(dfdx(x)) - dxdot) <= 1e-9 * abs(dxdot), (target, x)


@pytest.mark.skipif(not os.environ.get("CAUSA_MSL"),
                    reason="CAUSA_MSL is unset (the MSL 4.1.0 tree): PolyphaseTwoLevel_RL is an MSL example")
def test_casadi_loop_at_a_root_its_line_search_cannot_refine(tmp_path):
    """PolyphaseTwoLevel_RL at the breadth's perturbed point (its values in
    PolyphaseTwoLevel_RL.point.json): a bridge leg's loop, thyristors and
    diodes off, 1e-5 S rows beside 1 V rows. CasADi's refining rootfinder
    stopped there: its line search needs the residual norm to fall, but the
    2.4e-12 step the small row's 2.4e-17 residual asks for leaves the 1 V
    rows at their rounding, a larger norm; every evaluation of f raised
    ("rootfinder process failed"). The loop is now solved where causa
    simulate's Newton accepts a point, and der(x) is the native one."""
    msl = os.environ["CAUSA_MSL"]
    model = "Modelica.Electrical.PowerConverters.Examples.DCAC.PolyphaseTwoLevel.PolyphaseTwoLevel_RL"
    pt = json.loads((FIXTURES / "PolyphaseTwoLevel_RL.point.json").read_text())
    (tmp_path / "points.json").write_text(json.dumps([pt]))
    r = causa("codegen", "--lib", msl, "--model", model, "--eval-rhs", str(tmp_path / "points.json"))
    assert r.returncode == 0, r.stderr
    native = json.loads(r.stdout)
    ref, unc = np.array(native["xdot"][0]), np.array(native["uncertainty"][0])
    for target in ["casadi-mx", "casadi-sx"]:
        out = tmp_path / target
        r = causa("codegen", "--lib", msl, "--model", model, "--target", target, "-o", str(out))
        assert r.returncode == 0, r.stderr
        ident = model.replace(".", "_")
        mod = load(out / f"{ident}.py", "PTL_" + target.replace("-", "_"))
        given = {"x": [pt[n] for n in mod.STATES], "u": [pt[n] for n in mod.INPUTS],
                 "p": [pt[n] for n in mod.PARAMETERS], "t": pt["time"],
                 "d": [pt.get(n, mod.DISCRETE_START[n]) for n in mod.DISCRETES]}
        got = np.array(mod.f(*[given[n] for n in mod.f.name_in()])).ravel()
        excess = np.abs(got - ref) - unc - 1e-9 * np.maximum(np.abs(got), np.abs(ref))
        assert np.all(excess <= 0), (target, float(np.max(excess)))


def test_base_modelica_round_trip_simulates_the_same(tmp_path):
    """The emitted Base Modelica text is read back by causa and simulates
    like the source model."""
    for fixture, model in [("BouncingBall.mo", "BouncingBall"), ("AlgebraicLoop.mo", "AlgebraicLoop")]:
        out = generate(tmp_path, fixture, "base-modelica")
        emitted = out / f"{model}.mo"
        a = causa("simulate", str(FIXTURES / fixture), "--stop", "2", "-o", str(tmp_path / "a.csv"))
        b = causa("simulate", str(emitted), "--stop", "2", "-o", str(tmp_path / "b.csv"))
        assert a.returncode == 0, a.stderr
        assert b.returncode == 0, b.stderr
        ha = (tmp_path / "a.csv").read_text().splitlines()[0].split(",")
        hb = (tmp_path / "b.csv").read_text().splitlines()[0].split(",")
        # Quoted names stay quoted (`'h'`): the same variables, in order.
        assert [n.replace("'", "") for n in hb] == ha
        ta = np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1)
        tb = np.loadtxt(tmp_path / "b.csv", delimiter=",", skiprows=1)
        assert ta.shape == tb.shape and ta.shape[0] > 10
        np.testing.assert_allclose(ta, tb, rtol=0, atol=1e-9, err_msg=fixture)


DIODE_LOOP = """model DiodeLoop "A loop whose full Newton step from its start values overflows exp"
  parameter Real V = 30 "source voltage";
  parameter Real R = 1 "series resistance";
  parameter Real Is = 1e-12 "saturation current";
  parameter Real Vt = 0.025 "thermal voltage";
  Real x(start = 0, fixed = true);
  Real v "diode voltage";
  Real i(start = 29.5) "diode current";
equation
  i = Is * (exp(v / Vt) - 1);
  V = v + R * i;
  der(x) = i - x;
end DiodeLoop;
"""


def test_python_targets_damp_newton_where_a_full_step_overflows(tmp_path):
    """The loop's first full Newton step from i = 29.5 lands at v = 29.4 V,
    where exp(v / Vt) overflows: sympy's and jax's Newton halve the step
    until the residual decreases (as the C core and causa simulate do) and
    reach the root that bisection gives; undamped they returned NaN
    (SimpleTriacCircuit's thyristors at the breadth's perturbed point)."""
    import warnings

    src = tmp_path / "DiodeLoop.mo"
    src.write_text(DIODE_LOOP)
    V, R, Is, Vt = 30.0, 1.0, 1e-12, 0.025
    lo, hi = 0.0, V  # v + R Is (exp(v / Vt) - 1) - V is increasing in v
    for _ in range(200):
        mid = (lo + hi) / 2
        if mid + R * Is * math.expm1(mid / Vt) - V < 0:
            lo = mid
        else:
            hi = mid
    i_root = (V - lo) / R
    for target in ["sympy", "jax"]:
        out = tmp_path / target
        r = causa("codegen", str(src), "--target", target, "-o", str(out))
        assert r.returncode == 0, r.stderr
        mod = load(out / "DiodeLoop.py", "DL_" + target)
        p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # exp's overflow at the rejected trial steps
            if target == "jax":
                import jax

                jax.config.update("jax_enable_x64", True)
                xdot = float(np.asarray(mod.ode_fn(0.0, np.array([0.0]), (np.array(p), np.array([])))).ravel()[0])
            else:
                xdot = float(np.asarray(mod.Model().lambdify()([0.0], [], p), dtype=float).ravel()[0])
        assert abs(xdot - i_root) <= 1e-9 * i_root, (target, xdot, i_root)


# AlgebraicLoop with Modelica names that are Python builtins: `len` and
# `range` as parameters, `sum` as the loop's unknown.
BUILTIN_NAMES = """model BuiltinNames
  parameter Real len = 1;
  parameter Real range = 1;
  Real x(start = 1, fixed = true);
  Real sum(start = 0.5);
equation
  der(x) = -len*sum;
  sum + range*sum^3 = x;
end BuiltinNames;
"""


def test_python_targets_keep_builtins_the_templates_call(tmp_path):
    """A Modelica variable named like a Python builtin gets its own
    identifier (`len_`), so the module-level `len = _p[0]` of casadi-sx
    does not shadow the `len(...)` its loop functions call (before: "'SX'
    object is not callable" at import, LightningSegmentedTransmissionLine's
    parameter `len`). der(x) = -sum with sum + sum^3 = 1."""
    src = tmp_path / "BuiltinNames.mo"
    src.write_text(BUILTIN_NAMES)
    lo, hi = 0.0, 1.0
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if mid + mid**3 < 1 else (lo, mid)
    for target in ["casadi-mx", "casadi-sx", "sympy", "jax"]:
        out = tmp_path / target
        r = causa("codegen", str(src), "--target", target, "-o", str(out))
        assert r.returncode == 0, r.stderr
        mod = load(out / "BuiltinNames.py", "BN_" + target.replace("-", "_"))
        assert mod.PARAMETERS == ["len", "range"]
        p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
        if target == "jax":
            import jax

            jax.config.update("jax_enable_x64", True)
            xdot = float(np.asarray(mod.ode_fn(0.0, np.array([1.0]), (np.array(p), np.array([])))).ravel()[0])
        elif target == "sympy":
            xdot = float(np.asarray(mod.Model().lambdify()([1.0], [], p), dtype=float).ravel()[0])
        else:
            xdot = float(mod.f([1.0], [], p))
        assert abs(xdot + lo) <= 1e-9, (target, xdot, -lo)


# Angle wraps that nest (MSL's rotor displacement angle of
# SMR_Inverter_Polyphase): each condition compares a variable bound to the
# conditional expression before it.
NESTED_WRAPS = """model NestedWraps
  constant Real pi = 3.141592653589793;
  Real phi(start = 0, fixed = true);
  Real w(start = 0, fixed = true);
  Real a1, a2, a3, a4, a5;
equation
  der(phi) = 10;
  a1 = phi - floor(phi/(2*pi))*(2*pi);
  a2 = if a1 > pi then a1 - 2*pi else a1;
  a3 = if a2 > pi/2 then a2 - pi else if a2 < -pi/2 then a2 + pi else a2;
  a4 = if a3 > pi/4 then a3 - pi/2 else if a3 < -pi/4 then a3 + pi/2 else a3;
  a5 = if a4 > pi/8 then a4 - pi/4 else if a4 < -pi/8 then a4 + pi/4 else a4;
  der(w) = if a5 > 0 then sin(a5) else cos(a5);
end NestedWraps;
"""


def test_sympy_model_with_nested_conditions_is_built_promptly(tmp_path):
    """sympy's Model() of conditions on conditional expressions returns
    (in a child process, within 60 s; before: sympy folded each condition
    that held a Piecewise into an ITE and simplified its conjunctive
    normal form, over 120 s here and no end for SMR_Inverter_Polyphase),
    and its der(w) equals the closed form at points in every branch."""
    import subprocess
    import sys

    src = tmp_path / "NestedWraps.mo"
    src.write_text(NESTED_WRAPS)
    out = tmp_path / "sympy"
    r = causa("codegen", str(src), "--target", "sympy", "-o", str(out))
    assert r.returncode == 0, r.stderr
    phis = [0.3, 1.0, 2.0, 2.9, 3.5, 4.4, 5.2, 6.0, 7.1]
    script = (
        "import sys, json; sys.path.insert(0, sys.argv[1]); import NestedWraps as m\n"
        "M = m.Model()\n"
        "k = m.STATES.index('w')\n"
        "print(json.dumps([float(M.f[k].subs({M.x[m.STATES.index('phi')]: v, M.x[k]: 0.0})) for v in "
        + repr(phis) + "]))\n"
    )
    run = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    got = json.loads(run.stdout)
    pi = 3.141592653589793
    for phi, g in zip(phis, got):
        a = phi - math.floor(phi / (2 * pi)) * (2 * pi)
        a = a - 2 * pi if a > pi else a
        a = a - pi if a > pi / 2 else (a + pi if a < -pi / 2 else a)
        a = a - pi / 2 if a > pi / 4 else (a + pi / 2 if a < -pi / 4 else a)
        a = a - pi / 4 if a > pi / 8 else (a + pi / 4 if a < -pi / 8 else a)
        want = math.sin(a) if a > 0 else math.cos(a)
        assert abs(g - want) <= 1e-12, (phi, g, want)


def test_python_loop_newton_takes_the_levenberg_marquardt_step_at_a_singular_jacobian(tmp_path):
    """sympy's and jax's loop Newton (_newton_step of the emitted module):
    the Newton step where the Jacobian is regular; where a pivot is at
    rounding of its row (causa-sim lu_solve's test), the
    Levenberg-Marquardt step (J^T J + mu I) s = J^T r with mu = 1e-6 of the
    mean of J^T J's diagonal, as causa-sim's newton_from (before: sympy
    returned NaN at a singular Jacobian, jax's solve gave inf/NaN;
    SMR_Inverter_Polyphase's loops at their start values)."""
    regular = np.array([[2.0, 1.0], [1.0, 3.0]])
    singular = np.array([[1.0, 2.0], [2.0, 4.0]])
    r = np.array([1.0, 2.0])
    jtj = singular.T @ singular
    lm = np.linalg.solve(jtj + 1e-6 * np.trace(jtj) / 2 * np.eye(2), singular.T @ r)
    for target in ["sympy", "jax"]:
        out = tmp_path / target
        res = causa("codegen", str(FIXTURES / "AlgebraicLoop.mo"), "--target", target, "-o", str(out))
        assert res.returncode == 0, res.stderr
        mod = load(out / "AlgebraicLoop.py", "ALS_" + target)
        if target == "jax":
            import jax

            jax.config.update("jax_enable_x64", True)
        step = lambda J: np.asarray(mod._newton_step(J, r), dtype=float)  # noqa: E731
        assert np.allclose(step(regular), np.linalg.solve(regular, r), rtol=1e-14, atol=0)
        assert np.allclose(step(singular), lm, rtol=1e-9, atol=0), (target, step(singular), lm)
        # The least-squares direction: J s reproduces r (consistent system).
        assert np.allclose(singular @ step(singular), r, rtol=1e-5)
