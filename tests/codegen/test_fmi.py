"""FMI 2.0 and 3.0 (issue 7 acceptance): `causa codegen --target fmi2/fmi3`
builds dual-mode (Model Exchange + Co-Simulation) FMUs with the system C
compiler; fmpy validates them and simulates PVTOL (hover trim, the 10 %
over-thrust climb against its closed form) and the bouncing ball (events)."""

import ctypes
import math
import shutil
import time
import zipfile

import numpy as np
import pytest

from conftest import FIXTURES, causa, generate, max_relative_error, native_rhs, native_series, simulate_rows

M_, G_ = 2.496, 9.80665
KINDS = ["ModelExchange", "CoSimulation"]
PLATFORM = {"fmi2": "linux64", "fmi3": "x86_64-linux"}

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """{(target, fixture stem): path of the .fmu}."""
    root = tmp_path_factory.mktemp("fmi")
    out = {}
    for target in ["fmi2", "fmi3"]:
        for fixture in ["PVTOL", "BouncingBall", "InitialSteady"]:
            d = generate(root / fixture, f"{fixture}.mo", target)
            assert sorted(p.name for p in d.iterdir()) == [f"{fixture}.fmu"]
            out[target, fixture] = d / f"{fixture}.fmu"
    return out


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_archive_layout_and_fmpy_validation(fmus, target):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    for fixture in ["PVTOL", "BouncingBall"]:
        path = fmus[target, fixture]
        names = zipfile.ZipFile(path).namelist()
        assert names[0] == "modelDescription.xml"
        assert f"binaries/{PLATFORM[target]}/{fixture}.so" in names
        assert f"sources/{fixture}.c" in names
        assert validate_fmu(str(path)) == [], (target, fixture)
        md = read_model_description(str(path))
        assert md.modelExchange is not None and md.coSimulation is not None
    md = read_model_description(str(fmus[target, "PVTOL"]))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["T"].causality == "input" and by_name["T"].unit == "N"
    assert by_name["m"].causality == "parameter" and float(by_name["m"].start) == M_
    assert by_name["z"].initial == "exact" and by_name["z"].unit == "m"
    # der(vx) = -T/m sin(theta) depends on theta and T; der(x) on vx only.
    deps = {d.variable.name: sorted(v.name for v in d.dependencies) for d in md.derivatives}
    assert deps["der(x)"] == ["vx"] and deps["der(vx)"] == ["T", "theta"]
    assert deps["der(omega)"] == ["M"]
    bb = read_model_description(str(fmus[target, "BouncingBall"]))
    assert bb.numberOfEventIndicators == 1


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_pvtol_hover_and_climb(fmus, target, kind):
    from fmpy import simulate_fmu

    path = str(fmus[target, "PVTOL"])
    tol = {"relative_tolerance": 1e-12} if kind == "ModelExchange" else {}
    hover = simulate_fmu(path, fmi_type=kind, stop_time=2.0, output_interval=0.01,
                         start_values={"T": M_ * G_}, output=["z", "theta", "x"], **tol)
    assert hover["time"][-1] == pytest.approx(2.0, abs=1e-12)
    assert abs(hover["z"][-1]) <= 1e-12 and np.max(np.abs(hover["x"])) == 0.0
    climb = simulate_fmu(path, fmi_type=kind, stop_time=2.0, output_interval=0.01,
                         start_values={"T": 1.1 * M_ * G_}, output=["z", "theta"], **tol)
    closed = 0.5 * (0.1 * G_) * climb["time"] ** 2
    err = float(np.max(np.abs(climb["z"] - closed)))
    print(f"{target} {kind}: hover z(2 s) = {hover['z'][-1]:.1e}, climb max |z - 0.05 g t^2| = {err:.2e}")
    assert err <= 1e-9
    assert np.all(climb["theta"] == 0.0)


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_bouncing_ball_events(fmus, target, kind):
    """The first impact at sqrt(2 h0 / g) is located (ME: by fmpy's event
    indicators, CS: by the FMU's own bisection) and the reinit rebounds with
    e times the impact speed: the second arc is the closed-form parabola."""
    from fmpy import simulate_fmu

    tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    r = simulate_fmu(str(fmus[target, "BouncingBall"]), fmi_type=kind, stop_time=1.5, output_interval=0.001,
                     output=["h", "v"], **tol)
    g, e = 9.81, 0.8
    t1 = np.sqrt(2.0 / g)
    v1 = g * t1
    t2 = t1 + 2 * e * v1 / g
    t = r["time"]
    arc = (t > t1 + 1e-6) & (t < t2 - 1e-6)
    closed = e * v1 * (t[arc] - t1) - 0.5 * g * (t[arc] - t1) ** 2
    err = float(np.max(np.abs(r["h"][arc] - closed)))
    print(f"{target} {kind}: bouncing ball second arc max error {err:.2e}")
    assert err <= 1e-6
    assert r["h"].min() > -1e-6
    assert np.any(r["v"] > 0)


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_cost_per_step(fmus, target):
    """The cost of one Model Exchange right-hand side (set states, get
    derivatives) and of one Co-Simulation step (10 internal RK4 steps of
    1 ms), through fmpy's ctypes calls."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model, FMU2Slave
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    path = str(fmus[target, "PVTOL"])
    md = read_model_description(path)
    unzipped = extract(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    n = 2000
    if target == "fmi2":
        me = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier,
                       instanceName="me")
        me.instantiate()
        me.setupExperiment(startTime=0.0)
    else:
        me = FMU3Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier,
                       instanceName="me")
        me.instantiate()
    me.enterInitializationMode()
    me.exitInitializationMode()
    me.enterContinuousTimeMode()
    x = np.zeros(6)
    dx = np.zeros(6)
    px = x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    pdx = dx.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    derivatives = me.getDerivatives if target == "fmi2" else me.getContinuousStateDerivatives
    t0 = time.perf_counter()
    for _ in range(n):
        me.setContinuousStates(px, 6)
        derivatives(pdx, 6)
    me_cost = (time.perf_counter() - t0) / n
    me.terminate()
    me.freeInstance()

    if target == "fmi2":
        cs = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName="cs")
        cs.instantiate()
        cs.setupExperiment(startTime=0.0)
    else:
        cs = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                       instanceName="cs")
        cs.instantiate()
    cs.enterInitializationMode()
    cs.setReal([vr["T"]], [1.1 * M_ * G_]) if target == "fmi2" else cs.setFloat64([vr["T"]], [1.1 * M_ * G_])
    cs.exitInitializationMode()
    h, steps = 0.01, 200
    t0 = time.perf_counter()
    for k in range(steps):
        cs.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
    cs_cost = (time.perf_counter() - t0) / steps
    z = (cs.getReal if target == "fmi2" else cs.getFloat64)([vr["z"]])[0]
    cs.terminate()
    cs.freeInstance()
    print(f"{target} PVTOL cost per step: ME rhs {me_cost * 1e6:.2f} us, CS doStep(10 ms = 10 RK4 steps) "
          f"{cs_cost * 1e6:.2f} us")
    assert abs(z - 0.5 * 0.1 * G_ * 4.0) <= 1e-9


def _me_initialized(path, target, name):
    """A Model Exchange instance of the FMU at `path` after its
    initialization (in event mode), and its model description."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi3 import FMU3Model

    md = read_model_description(path)
    cls = FMU2Model if target == "fmi2" else FMU3Model
    me = cls(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.modelExchange.modelIdentifier,
             instanceName=name)
    me.instantiate()
    if target == "fmi2":
        me.setupExperiment(startTime=0.0)
    me.enterInitializationMode()
    me.exitInitializationMode()
    return me, md


def _me_instance(path, target):
    """A Model Exchange instance of the FMU at `path`, initialized, in
    continuous-time mode; and the value references by name."""
    me, md = _me_initialized(path, target, "dd")
    me.enterContinuousTimeMode()
    return me, md, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_directional_derivatives(fmus, target):
    """fmi2GetDirectionalDerivative / fmi3GetDirectionalDerivative (forward
    mode, context 1.6): at hover trim (theta = 0, T = m g, M = 0) the
    columns along each state and input are the textbook A and B exactly;
    at a random point they equal central finite differences of the
    derivatives (1e-6 relative)."""
    path = str(fmus[target, "PVTOL"])
    me, md, vr = _me_instance(path, target)
    flag = "providesDirectionalDerivative" if target == "fmi2" else "providesDirectionalDerivatives"
    xml = zipfile.ZipFile(path).read("modelDescription.xml").decode()
    assert xml.count(f'{flag}="true"') == 2  # Model Exchange and Co-Simulation
    states = ["x", "z", "theta", "vx", "vz", "omega"]
    inputs = ["T", "M"]
    set_real = me.setReal if target == "fmi2" else me.setFloat64
    get_real = me.getReal if target == "fmi2" else me.getFloat64
    der = [vr[f"der({s})"] for s in states]

    def set_point(x, u):
        me.setContinuousStates((ctypes.c_double * 6)(*x), 6)
        set_real([vr[k] for k in inputs], list(u))

    def f(x, u):
        set_point(x, u)
        return np.array(get_real(der))

    def columns(knowns):
        return np.array([me.getDirectionalDerivative(der, [vr[k]], [1.0]) for k in knowns]).T

    set_point([0.0] * 6, [M_ * G_, 0.0])
    A, B = columns(states), columns(inputs)
    A_ref = np.zeros((6, 6))
    A_ref[0:3, 3:6] = np.eye(3)
    A_ref[3, 2] = -G_
    B_ref = np.zeros((6, 2))
    B_ref[4, 0] = 1.0 / M_
    B_ref[5, 1] = 1.0 / 0.0344
    # Exact to rounding (T / m = g within an ulp); every zero is exactly 0.
    assert np.allclose(A, A_ref, rtol=1e-15, atol=0.0), A
    assert np.allclose(B, B_ref, rtol=1e-15, atol=0.0), B

    rng = np.random.default_rng(7)
    x0 = rng.uniform(-1.0, 1.0, 6)
    u0 = np.array([M_ * G_ * rng.uniform(0.8, 1.2), rng.uniform(-0.5, 0.5)])
    fd = np.zeros((6, 8))
    for j in range(8):
        h = 1e-6 * max(1.0, abs(np.r_[x0, u0][j]))
        e = np.zeros(8)
        e[j] = h
        fd[:, j] = (f(x0 + e[:6], u0 + e[6:]) - f(x0 - e[:6], u0 - e[6:])) / (2 * h)
    set_point(x0, u0)
    J = columns(states + inputs)
    assert np.allclose(J, fd, rtol=1e-6, atol=1e-8), np.abs(J - fd).max()
    # A seed on several knowns is the sum of their columns.
    both = me.getDirectionalDerivative(der, [vr["theta"], vr["T"]], [0.5, 2.0])
    assert np.allclose(both, 0.5 * J[:, 2] + 2.0 * J[:, 6], rtol=1e-14, atol=1e-14)
    me.terminate()
    me.freeInstance()


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_algebraic_loops_are_solved(tmp_path, target):
    """AlgebraicLoop (y + y^3 = x, implicit in y): the FMU solves the loop
    by Newton's method (warm-started from its previous solution); der(x) =
    -k y at random points equals `causa codegen --eval-rhs` (1e-9), fmpy validates it and both interfaces
    simulate it to `causa simulate` (1e-6). Without -o DIR the FMU targets
    are a usage error."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    path = str(generate(tmp_path, "AlgebraicLoop.mo", target) / "AlgebraicLoop.fmu")
    assert validate_fmu(path) == []
    me, md, vr = _me_instance(path, target)
    get_real = me.getReal if target == "fmi2" else me.getFloat64
    rng = np.random.default_rng(3)
    points = [{"time": 0.0, "x": float(v), "k": 1.0} for v in rng.uniform(-5.0, 5.0, 6)]
    states, native = native_rhs(tmp_path, "AlgebraicLoop.mo", points)
    got = []
    for pt in points:
        me.setContinuousStates((ctypes.c_double * 1)(pt["x"]), 1)
        got.append(get_real([vr["der(x)"]]))
    me.terminate()
    me.freeInstance()
    # Newton stops at the native simulator's tolerance (a residual of
    # 1e-10 (1 + |y|), from the previous solution): the breadth's 1e-9.
    assert states == ["x"] and max_relative_error(got, native) <= 1e-9, (got, native)
    ref = native_series("AlgebraicLoop", ["x", "y"])
    for kind in KINDS:
        tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
        res = simulate_fmu(path, fmi_type=kind, stop_time=1.0, output_interval=0.01, output=["x", "y"], **tol)
        worst, compared = worst_against(ref, res, ["x", "y"], {"x": 1.0, "y": 1.0})
        print(f"{target} {kind}: AlgebraicLoop max difference {worst:.2e} over {compared} points")
        assert compared >= 50 and worst <= 1e-6
    r = causa("codegen", str(FIXTURES / "PVTOL.mo"), "--target", target)
    assert r.returncode == 2 and "-o DIR" in r.stderr, r.stderr


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_initial_equations_are_solved(fmus, target, kind):
    """InitialSteady: der(x) = 0 at the start (x not fixed) is solved in
    ExitInitializationMode (x0 = a y0 / k = 0.5); the trajectory is the
    closed form x = e^-t + (x0 - 1) e^-2t."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    path = str(fmus[target, "InitialSteady"])
    assert validate_fmu(path) == []
    tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    r = simulate_fmu(path, fmi_type=kind, stop_time=1.0, output_interval=0.01, output=["x", "y"], **tol)
    t = r["time"]
    assert abs(r["x"][0] - 0.5) <= 1e-12
    err = float(np.max(np.abs(r["x"] - (np.exp(-t) - 0.5 * np.exp(-2 * t)))))
    print(f"{target} {kind}: initial equation, max error {err:.2e}")
    assert err <= 1e-6


STIFF = """model StiffRelaxation "x relaxes to cos(time) at the rate k"
  parameter Real k = 5000;
  Real x(start = 0, fixed = true);
equation
  der(x) = -k * (x - cos(time));
end StiffRelaxation;
"""


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_cosimulation_step_is_error_controlled(tmp_path, target):
    """Co-Simulation integrates with adaptive steps at the importer's
    tolerance: at k = 5000 the largest step (1 ms) is outside every
    explicit method's stability region (RK4's fixed 1 ms steps grew
    without bound), the controller takes stable Dormand-Prince steps until
    the stiffness test switches to SDIRK4, and the result is
    the closed form x = k (k cos t + sin t) / (k^2 + 1) - k^2 e^(-k t) /
    (k^2 + 1) within the tolerance (both tolerances: the experiment's
    default and a tight one)."""
    from fmpy import simulate_fmu

    src = tmp_path / "StiffRelaxation.mo"
    src.write_text(STIFF)
    path = str(generate(tmp_path, src, target) / "StiffRelaxation.fmu")
    k = 5000.0
    errs = {}
    for rtol in [1e-6, 1e-10]:
        r = simulate_fmu(path, fmi_type="CoSimulation", stop_time=1.0, output_interval=0.01, output=["x"],
                         relative_tolerance=rtol)
        t = r["time"]
        exact = k * (k * np.cos(t) + np.sin(t)) / (k * k + 1) - k * k * np.exp(-k * t) / (k * k + 1)
        errs[rtol] = float(np.max(np.abs(r["x"] - exact)))
        assert len(t) == 101 and np.all(np.isfinite(r["x"]))
    print(f"{target}: StiffRelaxation CS max error {errs}")
    assert errs[1e-6] <= 1e-5 and errs[1e-10] <= 1e-9
    assert errs[1e-10] < errs[1e-6]


def cosimulation_statistics(path, **kw):
    """fmpy's Co-Simulation run of the FMU with the FMU's logging on: the
    result and the "logStatistics" message of its terminate (the trial
    steps, the method, the Jacobians)."""
    from fmpy import simulate_fmu

    messages = []

    def logger(*args):
        category, message = args[-2], args[-1]
        if category == b"logStatistics":
            messages.append(message.decode())

    r = simulate_fmu(path, fmi_type="CoSimulation", debug_logging=True, logger=logger, **kw)
    assert len(messages) == 1, messages
    return r, messages[0]


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_cosimulation_switches_to_sdirk4_when_stiff(tmp_path, target):
    """At k = 1e8 Dormand-Prince's stability limits its steps to 3.3 / k
    (3e7 steps to t = 1, 13 s with the explicit method alone):
    Hairer's test finds the model stiff after 15 such steps and SDIRK4
    (L-stable) continues with the step the 1 ms limit allows, and one
    finite-difference Jacobian (no event). The result is the closed form
    within the tolerance; k = 1 stays with Dormand-Prince."""
    src = tmp_path / "StiffRelaxation.mo"
    src.write_text(STIFF)
    path = str(generate(tmp_path, src, target) / "StiffRelaxation.fmu")
    for rtol in [1e-6, 1e-10]:
        k = 1e8
        r, stats = cosimulation_statistics(path, stop_time=1.0, output_interval=0.01, output=["x"],
                                           relative_tolerance=rtol, start_values={"k": k})
        t = r["time"]
        exact = k * (k * np.cos(t) + np.sin(t)) / (k * k + 1) - k * k * np.exp(-k * t) / (k * k + 1)
        err = float(np.max(np.abs(r["x"] - exact)))
        steps = int(stats.split()[1])
        print(f"{target} k = 1e8, rtol {rtol}: max error {err:.2e}; {stats}")
        assert "SDIRK4" in stats and stats.endswith(", 1 Jacobians"), stats
        # 1000 steps of the 1 ms limit, the explicit start, the rejected.
        assert 1000 <= steps <= 1500, stats
        assert len(t) == 101 and err <= 10 * rtol
    r, stats = cosimulation_statistics(path, stop_time=1.0, output_interval=0.01, output=["x"],
                                       start_values={"k": 1.0})
    assert "(not stiff)" in stats, stats
    exact = (np.cos(r["time"]) + np.sin(r["time"]) - np.exp(-r["time"])) / 2
    assert float(np.max(np.abs(r["x"] - exact))) <= 1e-5


# ── discrete-time variables and sample (issue 7, session 10) ───────────

DISCRETE_FIXTURES = ["SampledPI", "Thermostat", "SampledHold", "SampledPWM"]


@pytest.fixture(scope="module")
def discrete_fmus(tmp_path_factory):
    """{(target, fixture): path of the .fmu} of the models with discretes."""
    root = tmp_path_factory.mktemp("fmi-discrete")
    out = {}
    for target in ["fmi2", "fmi3"]:
        for fixture in DISCRETE_FIXTURES:
            d = generate(root / fixture, f"{fixture}.mo", target)
            out[target, fixture] = d / f"{fixture}.fmu"
    return out


def worst_against(ref, result, names, scale):
    """max over the result's points of the smallest (over the native rows
    at that time) max |value - native| / scale[name]; and how many points
    were compared."""
    worst, compared = 0.0, 0
    for k, t in enumerate(result["time"]):
        rows = ref.get(round(float(t), 9))
        if not rows:
            continue
        compared += 1
        got = [float(result[n][k]) for n in names]
        worst = max(worst, min(max(abs(g - w) / scale[n] for g, w, n in zip(got, row, names)) for row in rows))
    return worst, compared


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_discrete_variables_in_the_model_description(discrete_fmus, target):
    """Discretes are declared with their FMI type and variability
    "discrete": Real as Float64/Real, Integer as Int32/Integer, Boolean as
    Boolean; the ones the `when` assigns start at their start value
    (initial exact), the ones a discrete equation computes are
    calculated; fmpy validates every FMU."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    for fixture in DISCRETE_FIXTURES:
        assert validate_fmu(str(discrete_fmus[target, fixture])) == [], (target, fixture)
    md = read_model_description(str(discrete_fmus[target, "SampledPI"]))
    by_name = {v.name: v for v in md.modelVariables}
    integer = "Integer" if target == "fmi2" else "Int32"
    real = "Real" if target == "fmi2" else "Float64"
    for name, ty in [("e", real), ("I", real), ("u", real), ("saturated", "Boolean"), ("n", integer)]:
        v = by_name[name]
        assert (v.type, v.variability, v.initial) == (ty, "discrete", "exact"), (name, v.type, v.variability)
    assert by_name["n"].causality == "output" and by_name["u"].causality == "local"
    assert [o.variable.name for o in md.outputs] == ["n"]
    th = {v.name: v for v in read_model_description(str(discrete_fmus[target, "Thermostat"])).modelVariables}
    assert (th["heating"].type, th["heating"].variability, th["heating"].initial) == ("Boolean", "discrete", "calculated")
    assert th["heating"].start is None and th["starts"].type == integer


def sampled_pi_closed_form(times, Ts=0.1, Kp=2.0, Ki=1.5, r=1.0, umax=1.5):
    """SampledPI exactly: at t_k = k Ts the controller samples y, between
    instants der(y) = u - y with u held, so y(t) = u + (y_k - u) e^-(t - t_k).
    Returns (y, u, I, n, saturated) at `times` (right limits at instants)."""
    out = []
    y_k, I, u, n, sat = 0.0, 0.0, 0.0, 0, False
    k = 0
    for t in times:
        while k * Ts <= t + 1e-12:
            y_at = u + (y_k - u) * math.exp(-(k * Ts - (k - 1) * Ts)) if k > 0 else y_k
            e = r - y_at
            I = I + Ts * e
            v = Kp * e + Ki * I
            u, sat, n = min(umax, v), v > umax, n + 1
            y_k = y_at
            k += 1
        tk = (k - 1) * Ts
        out.append((u + (y_k - u) * math.exp(-(t - tk)), u, I, n, sat))
    return out


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_sampled_controller(discrete_fmus, target, kind):
    """SampledPI: sample(0, Ts) is a time event (Model Exchange: the
    FMU's nextEventTime; Co-Simulation: its steps end at the instants), the
    `when` updates the Real, Integer and Boolean discretes once per
    instant (k = 0 included), and y follows the closed form of the
    sampled-data loop and `causa simulate`."""
    from fmpy import simulate_fmu

    names = ["y", "e", "I", "u", "n", "saturated"]
    tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    res = simulate_fmu(str(discrete_fmus[target, "SampledPI"]), fmi_type=kind, stop_time=3.0, output_interval=0.01,
                       output=names, **tol)
    t = res["time"]
    assert t[-1] == pytest.approx(3.0, abs=1e-12)
    closed = sampled_pi_closed_form([float(v) for v in t])
    # Away from the instants (where a result may hold either side).
    away = [k for k, v in enumerate(t) if abs(v / 0.1 - round(v / 0.1)) > 1e-6]
    err = max(abs(float(res["y"][k]) - closed[k][0]) for k in away)
    for k in away:
        y, u, I, n, sat = closed[k]
        # u and I read y at the instants (integrated to about 1e-9 in ME).
        assert abs(float(res["u"][k]) - u) <= 1e-8 and abs(float(res["I"][k]) - I) <= 1e-8, (t[k], res["u"][k], u)
        assert int(res["n"][k]) == n and bool(res["saturated"][k]) == sat, (t[k], res["n"][k], n)
    print(f"{target} {kind}: SampledPI max |y - closed form| {err:.2e}, n(3 s) = {int(res['n'][-1])}")
    assert err <= 1e-8
    assert any(c[4] for c in closed) and not closed[-1][4]  # the limit is hit, then left
    ref = native_series("SampledPI", names)
    worst, compared = worst_against(ref, res, names, {n: 1.0 for n in names})
    assert compared >= 250 and worst <= 1e-7, (worst, compared)


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_discrete_equation_and_when_counter(discrete_fmus, target, kind):
    """Thermostat: `heating` is a discrete equation with hysteresis through
    pre(heating) (settled by the event iteration at each crossing of Ton
    and Toff), `starts` = pre(starts) + 1 in `when heating`; the FMUs
    reproduce `causa simulate` (T within 1e-6, the discretes exactly)."""
    from fmpy import simulate_fmu

    names = ["T", "heating", "starts"]
    tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    res = simulate_fmu(str(discrete_fmus[target, "Thermostat"]), fmi_type=kind, stop_time=10.0,
                       output_interval=0.05, output=names, **tol)
    ref = native_series("Thermostat", names)
    worst, compared = worst_against(ref, res, names, {"T": 1.0, "heating": 1.0, "starts": 1.0})
    ons = int(res["starts"][-1])
    print(f"{target} {kind}: Thermostat max difference {worst:.2e} over {compared} points, {ons} switch-ons")
    assert compared >= 150 and worst <= 1e-6
    assert ons >= 3 and int(res["starts"][0]) == 0 and not bool(res["heating"][0])


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_pre_of_an_algebraic(discrete_fmus, target, kind):
    """SampledHold: vs = pre(v) of the algebraic v = 2 x is its value
    before the event (MLS 3.7.5), n counts the instants from k = 0."""
    from fmpy import simulate_fmu

    tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    res = simulate_fmu(str(discrete_fmus[target, "SampledHold"]), fmi_type=kind, stop_time=1.0,
                       output_interval=0.025, output=["x", "y", "xs", "n", "vs"], **tol)
    Ts = 0.1
    for t, x, y, xs, n, vs in zip(res["time"], res["x"], res["y"], res["xs"], res["n"], res["vs"]):
        if abs(t / Ts - round(t / Ts)) < 1e-6:
            continue
        k = math.floor(t / Ts + 1e-9)
        assert int(n) == k + 1 and abs(xs - k * Ts) <= 1e-9 and abs(vs - 2 * k * Ts) <= 1e-9, (t, n, xs, vs)
        assert abs(y - (Ts * Ts * k * (k - 1) / 2 + k * Ts * (t - k * Ts))) <= 1e-9, (t, y)


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_sample_trigger_and_held_relation(discrete_fmus, target, kind):
    """SampledPWM: `sampleTrigger = sample(0, 1/f)` is true at its instants
    only (MLS 16.5.1, 3.7.5: false at every output point, as `causa
    simulate` has it), the discretes equal the native ones, and the
    currents and voltages too: the relation `saw < duty` in the inductor's
    equation holds its value from the last event between events (MLS
    8.5), so the Co-Simulation integrator's steps never straddle its
    switch (4.98e-5 of error before, when every stage evaluated it)."""
    from fmpy import simulate_fmu

    names = ["iL", "vC", "sampleTrigger", "duty", "n", "fire"]
    tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    res = simulate_fmu(str(discrete_fmus[target, "SampledPWM"]), fmi_type=kind, stop_time=0.5,
                       output_interval=1e-3, output=names, **tol)
    assert not any(bool(v) for v in res["sampleTrigger"])
    for n in ["duty", "n", "fire"]:
        worst, compared = worst_against(native_series("SampledPWM", [n]), res, [n], {n: 1.0})
        assert compared >= 500 and worst == 0.0, (n, worst)
    worst, compared = worst_against(native_series("SampledPWM", ["iL", "vC"]), res, ["iL", "vC"],
                                    {"iL": 1.0, "vC": 1.0})
    print(f"{target} {kind}: SampledPWM max |iL, vC - native| {worst:.2e} over {compared} points")
    assert compared >= 500 and worst <= 1e-6
    assert int(res["n"][-1]) == 26


WHEN_TRUE_AT_START = """model WhenTrueAtStart
  "b is true from the initialization on: `when b` fires at its next rising edge, not at t = 0"
  Boolean b;
  discrete Integer n(start = 0);
equation
  b = time < 0.5 or time >= 0.7;
  when b then
    n = pre(n) + 1;
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.01));
end WhenTrueAtStart;
"""


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_a_when_true_after_the_initialization_does_not_fire_at_the_start(tmp_path, target, kind):
    """MLS 8.6 (a when-equation is not active at the initialization unless
    its condition calls initial()) and 8.3.5 (its body is activated when the
    condition becomes true): b is already true after the initialization, so
    n counts only the rising edge at t = 0.7, as causa simulate (whose
    initial event masks the branch in its first pass and records its
    condition there) and the MSL reference of Blocks.Examples.IntegerNetwork1
    (triggeredAdd.y 0 at t = 0). The C core's conditions' pre values were
    read at the discretes' start values (b false): n was 1 at t = 0 and 2
    after 0.7."""
    from fmpy import simulate_fmu

    src = tmp_path / "WhenTrueAtStart.mo"
    src.write_text(WHEN_TRUE_AT_START)
    out = tmp_path / target
    r = causa("codegen", str(src), "--target", target, "-o", str(out))
    assert r.returncode == 0, r.stderr
    res = simulate_fmu(str(out / "WhenTrueAtStart.fmu"), fmi_type=kind, stop_time=1.0, output_interval=0.01,
                       output=["n", "b"])
    for t, n in zip(res["time"], res["n"]):
        if t < 0.69:
            assert int(n) == 0, (t, n)
        elif t > 0.71:
            assert int(n) == 1, (t, n)
    r = causa("simulate", str(src), "-o", str(tmp_path / "native.csv"))
    assert r.returncode == 0, r.stderr
    rows = (tmp_path / "native.csv").read_text().splitlines()
    header = rows[0].split(",")
    native = [(float(line.split(",")[0]), float(line.split(",")[header.index("n")])) for line in rows[1:]]
    assert native[0] == (0.0, 0.0) and native[-1] == (1.0, 1.0), (native[0], native[-1])


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_the_whole_initialization_system_when_the_free_states_alone_fail(tmp_path, target, kind):
    """A gas volume whose initial equations fix the algebraics p and T
    (the sim fixture init-algebraic-start-guess): over its free states m
    and U alone the initialization is singular at m = U = 0 (T = U / (m
    cv) is 0/0) and not real at the nominal guesses, so causa simulate
    solves the whole initialization system (every der(x) and algebraic
    too, from their start values, MLS 8.6; causa-sim `init.rs`
    `solve_whole`) block by block and refines it over the free states. The
    C core does the same (context 1.11 `initial_blocks`); before, the FMU
    failed in ExitInitializationMode ("the initial equations are
    singular")."""
    from fmpy import simulate_fmu

    src = FIXTURES.parent / "sim" / "init-algebraic-start-guess.mo"
    out = tmp_path / target
    r = causa("codegen", str(src), "--target", target, "-o", str(out))
    assert r.returncode == 0, r.stderr
    res = simulate_fmu(str(out / "InitAlgebraicStartGuess.fmu"), fmi_type=kind, stop_time=0.01,
                       output_interval=0.005, output=["m", "U", "p", "T"])
    m0 = 3e5 * 0.1 / (287 * 300)
    assert abs(res["m"][0] - m0) <= 1e-12 * m0 and abs(res["U"][0] - m0 * 718 * 300) <= 1e-9 * m0 * 718 * 300
    assert abs(res["p"][0] - 3e5) <= 1e-6 and abs(res["T"][0] - 300) <= 1e-9


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_an_unsolvable_point_in_continuous_time_is_discarded(tmp_path, target):
    """Where an algebraic loop has no solution at the point the importer
    set (AlgebraicLoop's y + y^3 = x at x = NaN) in Continuous-Time Mode, the
    derivatives and the Real getters (and the event indicators) return Discard
    (FMI 2.0.4 2.1.3, FMI 3.0 2.2.3: a trial point that a smaller step may
    avoid; before: Error, after which the instance may not be used), and
    the instance evaluates the next point: der(x) = -y at x = 2 (y = 1)."""
    from fmpy.fmi1 import FMICallException

    path = str(generate(tmp_path, "AlgebraicLoop.mo", target) / "AlgebraicLoop.fmu")
    me, md, vr = _me_instance(path, target)
    get_real = me.getReal if target == "fmi2" else me.getFloat64
    get_der = me.getDerivatives if target == "fmi2" else me.getContinuousStateDerivatives
    me.setContinuousStates((ctypes.c_double * 1)(float("nan")), 1)
    calls = [lambda: get_der((ctypes.c_double * 1)(), 1), lambda: get_real([vr["der(x)"]])]
    for call in calls:
        with pytest.raises(FMICallException) as e:
            call()
        assert e.value.status == 2, e.value
    me.setContinuousStates((ctypes.c_double * 1)(2.0), 1)
    assert get_real([vr["der(x)"], vr["y"]]) == pytest.approx([-1.0, 1.0], rel=1e-12)
    me.terminate()
    me.freeInstance()


# The time events of Tables.mo: linear's points (Always), stairs' start
# 0.5 and its jump at 1 (AtDiscontinuities), akima's shifted periodic
# points.
TABLE_EVENTS = [0.2, 0.5, 0.7, 1.0, 1.4, 2.0, 2.2, 3.0, 3.2, 3.7]


@pytest.fixture(scope="module")
def table_fmus(tmp_path_factory):
    """{target: path of the .fmu} of Tables.mo's model Tables."""
    root = tmp_path_factory.mktemp("fmi-tables")
    return {target: generate(root, "Tables.mo", target, model="Tables") / "Tables.fmu" for target in ["fmi2", "fmi3"]}


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_tables_match_causa_simulate(table_fmus, target, kind):
    """The table objects of ModelicaStandardTables (MLS 12.9.7) in the FMUs
    (templates/embedded-c/tables.jinja): CombiTimeTable with linear,
    Akima (periodic, shifted), constant (started late) and Fritsch-Butland
    segments, CombiTable1D with Steffen, modified Akima and periodic
    linear interpolation, CombiTable2D bilinear and by constant segments.
    Every table output equals `causa simulate`'s at every output point
    (either side of an event), the integrals agree; the time tables'
    `time >= pre(nextTimeEvent)` are time events (context 1.13
    `time_event`): Model Exchange is told them as the next event time and
    records each at its exact instant, Co-Simulation steps end there."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    path = str(table_fmus[target])
    assert validate_fmu(path) == []
    ref = simulate_rows("Tables", model="Tables")
    header = list(next(iter(ref.values()))[0])
    outputs = [n for n in header if ".y" in n]
    states = ["x[1]", "x[2]", "x[3]", "x[4]"]
    assert len(outputs) == 16
    tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    res = simulate_fmu(path, fmi_type=kind, stop_time=4.0, output_interval=0.01, output=outputs + states, **tol)
    worst_out, worst_x, compared = 0.0, 0.0, 0
    for k, t in enumerate(res["time"]):
        rows_t = ref.get(round(float(t), 9))
        assert rows_t, t
        best = min(rows_t, key=lambda row: max(abs(row[n] - res[n][k]) for n in outputs))
        worst_out = max(worst_out, max(abs(best[n] - res[n][k]) / (1 + abs(best[n])) for n in outputs))
        worst_x = max(worst_x, max(abs(best[n] - res[n][k]) for n in states))
        compared += 1
    print(f"{target} {kind}: {compared} points, table outputs {worst_out:.1e}, states {worst_x:.1e}")
    assert worst_out <= 1e-12 and worst_x <= 1e-6
    times = [float(t) for t in res["time"]]
    if kind == "ModelExchange":
        # Each event is recorded twice at its instant (before, after).
        twice = sorted({t for t in times if times.count(t) == 2})
        assert twice == pytest.approx(TABLE_EVENTS, abs=1e-12), twice
        assert compared == 411
    else:
        assert compared == 401


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_table_events_are_the_next_event_time(table_fmus, target):
    """Model Exchange: after the initial event and after each time event,
    the event update reports the tables' next event (context 1.13
    `time_event`: `time >= pre(nextTimeEvent)` changes only there) as
    nextEventTime, so the importer steps to it: the sequence is the
    tables' events, then 4.2 (akima's next period), exactly."""
    me, _ = _me_initialized(str(table_fmus[target]), target, "tables")

    def update():
        while True:
            more, _, _, _, defined, te = me.newDiscreteStates() if target == "fmi2" else me.updateDiscreteStates()
            if not more:
                return te if defined else None

    seen = []
    te = update()
    while te is not None and te <= 4.5:
        seen.append(te)
        me.enterContinuousTimeMode()
        me.setTime(te)
        me.enterEventMode()
        te = update()
    me.terminate()
    me.freeInstance()
    assert seen == pytest.approx(TABLE_EVENTS + [4.2], abs=1e-15), seen


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_compiled_functions_match_causa_simulate(tmp_path, target, kind):
    """Compiled Modelica functions (a while-loop Newton iteration with two
    outputs, a for loop with a run-time bound calling a bisection, a
    run-time array index; context 1.7 `functions`) in the FMUs' C core
    (templates/embedded-c/functions.jinja): the states and the functions'
    outputs equal `causa simulate`'s at every output point."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    path = str(generate(tmp_path, "CompiledFunctions.mo", target) / "CompiledFunctions.fmu")
    assert validate_fmu(path) == []
    ref = simulate_rows("CompiledFunctions")
    names = ["x1", "x2", "r", "r2", "s", "q"]
    tol = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    res = simulate_fmu(path, fmi_type=kind, stop_time=2.0, output_interval=0.01, output=names, **tol)
    worst, compared = 0.0, 0
    for k, t in enumerate(res["time"]):
        rows_t = ref.get(round(float(t), 9))
        assert rows_t, t
        worst = max(worst, min(max(abs(row[n] - res[n][k]) / (1 + abs(row[n])) for n in names) for row in rows_t))
        compared += 1
    print(f"{target} {kind}: {compared} points, max relative deviation {worst:.1e}")
    assert compared == 201 and worst <= 1e-6


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_external_random_generators_and_fft_match_causa_simulate(tmp_path, target, kind):
    """Externals (the xorshift generators, convertRealToIntegers and the
    real DFT that compiled functions call; codegen's C_EXTERNALS) in the
    FMUs: at every output point the Integer states and random numbers
    equal one of `causa simulate`'s rows there exactly, the DFT's outputs
    to 1e-12."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    path = str(generate(tmp_path, "Externals.mo", target) / "Externals.fmu")
    assert validate_fmu(path) == []
    ref = simulate_rows("Externals")
    header = list(next(iter(ref.values()))[0])
    discretes = [n for n in header if n.startswith(("s64", "s128", "s1024", "r64", "r128", "r1024", "bits"))]
    close = [n for n in header if n.startswith(("amplitudes", "phases"))]
    assert len(discretes) == 44 and len(close) == 10
    res = simulate_fmu(path, fmi_type=kind, stop_time=1.0, output_interval=0.1, output=discretes + close)
    draws = set()
    for k, t in enumerate(res["time"]):
        rows = [row for row in ref[round(float(t), 9)] if all(row[n] == float(res[n][k]) for n in discretes)]
        assert rows, (t, kind)
        assert all(abs(rows[-1][n] - float(res[n][k])) <= 1e-12 * (1 + abs(rows[-1][n])) for n in close), t
        draws.add(tuple(float(res[n][k]) for n in ["r64", "r128", "r1024"]))
    assert len(draws) == 11 and all(0 < r < 1 for draw in draws for r in draw)


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
@pytest.mark.parametrize("kind", KINDS)
def test_a_when_condition_reads_the_discrete_another_when_assigns(tmp_path, target, kind):
    """The sim fixture when-condition-after-when (MLS 8.6: at an event all
    equations hold at once; 8.3.5: a `when` that is not activated keeps its
    targets at their pre values): at t = 1 the sample sets d = 1, so c =
    1 - 2 d = -1 at the instant and `when c > 0` never fires (n = 0, as
    causa simulate, which orders the `when`s by data flow). The C core's
    event pass fired it from d's old value (c = 1) and kept n = 1 when its
    next step no longer fired it (Clocked LogicalSample, RotationalSample:
    "Mo vs causa simulate max 2.00e+00 of range")."""
    from fmpy import simulate_fmu

    src = FIXTURES.parent / "sim" / "when-condition-after-when.mo"
    out = tmp_path / target
    r = causa("codegen", str(src), "--target", target, "-o", str(out))
    assert r.returncode == 0, r.stderr
    res = simulate_fmu(str(out / "WhenConditionAfterWhen.fmu"), fmi_type=kind, stop_time=3.0, output_interval=0.1,
                       output=["n", "d", "c"])
    assert all(int(n) == 0 for n in res["n"]), list(res["n"])
    # d is 0 before the sample at t = 1 and 1 after it (at t = 1 either).
    assert all(d == (t > 1.0) for t, d in zip(res["time"], res["d"]) if abs(t - 1.0) > 1e-9), list(res["d"])
    assert all(c == -1.0 for c in res["c"]), list(res["c"])


HELD_BRANCH_PAST_CROSSING = """
model HeldBranchPastCrossing
  Real x(start = 1, fixed = true);
  Real y(start = 0.5);
equation
  der(x) = -1;
  0 = if x > 0 then y^3 + y - sqrt(x + 1e-3) else y - x;
  annotation(experiment(StopTime = 2, Interval = 0.01));
end HeldBranchPastCrossing;
"""


@pytest.mark.parametrize("target", ["fmi2", "fmi3"])
def test_a_point_past_a_crossing_is_evaluated_with_the_relations_there(tmp_path, target):
    """Between events the relations are held (MLS 8.5), but CVode's steps
    evaluate der(x) past a crossing before locating it: here x > 0 held
    true at x < -1e-3, where the held branch's loop y^3 + y = sqrt(x +
    1e-3) has no real solution. The C core evaluates such a point with the
    relations' values there (the held value holds only up to the crossing,
    which the indicator then locates); before, fmi2GetDerivatives
    discarded it ("an algebraic loop did not converge"), which fmpy's
    CVode took as an unrecoverable right-hand side failure in
    HeatingRectifier (its diode's exponential branch past the linear
    extension's switch)."""
    from fmpy import simulate_fmu

    src = tmp_path / "HeldBranchPastCrossing.mo"
    src.write_text(HELD_BRANCH_PAST_CROSSING)
    out = tmp_path / target
    r = causa("codegen", str(src), "--target", target, "-o", str(out))
    assert r.returncode == 0, r.stderr
    messages = []

    def logger(component, instance, status, category, message):
        messages.append(message.decode() if isinstance(message, bytes) else str(message))

    res = simulate_fmu(str(out / "HeldBranchPastCrossing.fmu"), fmi_type="ModelExchange", output_interval=0.01,
                       output=["x", "y"], debug_logging=True, logger=logger)
    assert not [m for m in messages if "did not converge" in m], messages[:3]
    for t, x, y in zip(res["time"], res["x"], res["y"]):
        assert abs(x - (1 - t)) <= 1e-6, (t, x)
        if t > 1.0 + 1e-6:
            assert abs(y - x) <= 1e-6, (t, x, y)
        elif t < 1.0 - 1e-6:
            assert abs(y**3 + y - math.sqrt(x + 1e-3)) <= 1e-6, (t, x, y)
