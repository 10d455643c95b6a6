"""js (issue 7 acceptance): Node.js imports the generated ES module; its
rhs equals causa's native evaluation at five random PVTOL points within
1e-12 relative, its integrator reproduces the over-thrust climb, and the
bouncing ball's events fire where they should."""

import json
import math
import shutil
import subprocess

import numpy as np
import pytest

from conftest import FIXTURES, ROOT, causa, generate, max_relative_error, native_rhs, random_points, simulate_rows

pytestmark = pytest.mark.skipif(shutil.which("node") is None, reason="no node on PATH")
STATES = ["x", "z", "theta", "vx", "vz", "omega"]


def node(module, script):
    """Runs `script` (an ES module body with the generated module imported
    as `m`) and returns its JSON output."""
    code = f"import * as m from {json.dumps(module.as_uri())};\n{script}"
    r = subprocess.run(["node", "--input-type=module", "-e", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)



def run_with_algebraics(t1, interval, rtol, atol):
    """A script prelude for `node`: `sim`, the module's run to t1 at these
    settings, `z`, the algebraics at its output points, and `col(name)`,
    one algebraic's series."""
    return f"""
const u = m.inputStart();
const p = m.defaultParameters();
const sim = m.simulate({{ t1: {t1}, interval: {interval}, rtol: {rtol}, atol: {atol} }});
const z = sim.time.map((t, k) => m.outputAlgebraics(sim, k, u, p));
const col = (n) => z.map((zz) => zz[m.ALGEBRAICS.indexOf(n)]);
"""

def test_rhs_equals_native_at_random_points(tmp_path):
    mod = generate(tmp_path, "PVTOL.mo", "js") / "PVTOL.js"
    points = random_points(np.random.default_rng(4242))
    states, native = native_rhs(tmp_path, "PVTOL.mo", points)
    assert states == STATES
    script = f"""
const points = {json.dumps(points)};
const out = points.map((pt) => m.rhs(pt.time, m.STATES.map((n) => pt[n]), m.INPUTS.map((n) => pt[n]),
                                     m.PARAMETERS.map((n) => pt[n])));
console.log(JSON.stringify({{ states: m.STATES, inputs: m.INPUTS, parameters: m.PARAMETERS, out }}));
"""
    got = node(mod, script)
    assert got["states"] == STATES and got["inputs"] == ["T", "M"] and got["parameters"] == ["m", "J", "g"]
    err = max_relative_error(got["out"], native)
    print(f"js vs native over 5 random points: max relative error {err:.3e}")
    assert err <= 1e-12


def test_integrators_climb_and_hover(tmp_path):
    mod = generate(tmp_path, "PVTOL.mo", "js") / "PVTOL.js"
    m_, g = 2.496, 9.80665
    got = node(mod, f"""
const p = m.defaultParameters();
let x = m.start();
let t = 0;
for (let k = 0; k < 200; k++) {{ x = m.stepRK4(t, x, [{1.1 * m_ * g!r}, 0], p, 0.01); t += 0.01; }}
const sim = m.simulate({{ t1: 2, interval: 0.1, u: [{1.1 * m_ * g!r}, 0] }});
const hover = m.simulate({{ t1: 2, interval: 0.5, u: [{m_ * g!r}, 0] }});
console.log(JSON.stringify({{ rk4: x, time: sim.time, z: sim.x.map((s) => s[1]), hover: hover.x.at(-1) }}));
""")
    closed = 0.5 * 0.1 * g * 2.0**2
    assert abs(got["rk4"][1] - closed) <= 1e-9
    assert got["time"][-1] == 2.0 and len(got["time"]) == 21
    err = max(abs(z - 0.5 * 0.1 * g * t * t) for t, z in zip(got["time"], got["z"]))
    print(f"js Dormand-Prince climb: max |z - 0.05 g t^2| = {err:.2e}")
    assert err <= 1e-9
    assert abs(got["hover"][1]) <= 1e-12


def test_bouncing_ball_events(tmp_path):
    mod = generate(tmp_path, "BouncingBall.mo", "js") / "BouncingBall.js"
    got = node(mod, """
const sim = m.simulate({ t1: 1.5, interval: 0.01 });
console.log(JSON.stringify({ events: sim.events, x: sim.x, time: sim.time, ind: m.EVENT_INDICATORS }));
""")
    g, e = 9.81, 0.8
    t1 = math.sqrt(2 / g)
    assert abs(got["events"][0] - t1) <= 1e-9, got["events"]
    v1 = g * t1
    for t, (h, v) in zip(got["time"], got["x"]):
        if t1 < t < t1 + 2 * e * v1 / g:
            assert abs(h - (e * v1 * (t - t1) - 0.5 * g * (t - t1) ** 2)) <= 1e-7


def test_algebraic_loop_is_solved_by_newton(tmp_path):
    """y + y^3 = x is an implicit BLT block: rhs solves it by Newton (from
    the previous solution) to rounding (`causa codegen --eval-rhs` has no
    explicit form to evaluate here: the check is the loop's equation and
    der(x) = -k y); the simulation keeps the loop's equation and matches
    x(t) of `causa simulate`."""
    mod = generate(tmp_path, "AlgebraicLoop.mo", "js") / "AlgebraicLoop.js"
    points = [{"time": 0.0, "x": 1.0, "k": 1.0}, {"time": 0.3, "x": -2.5, "k": 0.7}, {"time": 1.0, "x": 7.0, "k": 2.0}]
    got = node(mod, f"""
const pts = {json.dumps(points)};
const xdot = pts.map((pt) => m.rhs(pt.time, [pt.x], [], [pt.k]));
const ys = pts.map((pt) => m.algebraics(pt.time, [pt.x], [], [pt.k]));
const sim = m.simulate({{ t1: 2, interval: 0.1 }});
const z = sim.time.map((t, k) => m.algebraics(t, sim.x[k], [], m.defaultParameters()));
console.log(JSON.stringify({{ xdot, ys, time: sim.time, x: sim.x.map((s) => s[0]), y: z.map((v) => v[0]), alg: m.ALGEBRAICS }}));
""")
    assert got["alg"] == ["y"]
    for pt, (y,), (xdot,) in zip(points, got["ys"], got["xdot"]):
        assert abs(y + y**3 - pt["x"]) <= 1e-12 * max(1.0, abs(pt["x"]))
        # rhs and algebraics solve the loop separately, each from its own
        # previous solution: the same y to rounding (one ulp).
        assert abs(xdot + pt["k"] * y) <= 2.3e-16 * abs(pt["k"] * y)
    for x, y in zip(got["x"], got["y"]):
        assert abs(y + y**3 - x) <= 1e-12
    r = causa("simulate", str(FIXTURES / "AlgebraicLoop.mo"), "--stop", "2", "--interval", "0.1", "--tolerance", "1e-10")
    assert r.returncode == 0, r.stderr
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    col = [h.strip().strip('"') for h in rows[0]].index("x")
    ref = [float(row[col]) for row in rows[1:]]
    assert len(ref) == len(got["x"])
    assert max(abs(a - b) for a, b in zip(got["x"], ref)) <= 1e-7


def test_initial_equations_are_solved(tmp_path):
    """der(x) = 0 at the start (x not fixed): initialize() finds x0 = a y0 / k
    by Newton, and simulate() starts there (closed form at t = 1)."""
    mod = generate(tmp_path, "InitialSteady.mo", "js") / "InitialSteady.js"
    got = node(mod, """
const x0 = m.initialize(0, m.start(), m.inputStart(), m.defaultParameters());
const sim = m.simulate({ t1: 1, interval: 0.5 });
console.log(JSON.stringify({ free: m.FREE_STATES, x0, x1: sim.x.at(-1),
  r: m.initialResiduals(0, x0, [], m.defaultParameters()) }));
""")
    assert got["free"] == [0]
    assert got["x0"] == [pytest.approx(0.5, abs=1e-13), 1.0]
    assert abs(got["r"][0]) <= 1e-12
    k, a = 2.0, 1.0
    x1 = a / (k - 1) * math.exp(-1) + (0.5 - a / (k - 1)) * math.exp(-k)
    assert got["x1"][0] == pytest.approx(x1, rel=1e-8)
    assert got["x1"][1] == pytest.approx(math.exp(-1), rel=1e-8)


def test_discretes_follow_the_event_iteration(tmp_path):
    """Thermostat: `heating` (a discrete equation with hysteresis through
    pre) switches where T crosses Ton and Toff, `starts` counts the
    switch-ons in a `when`, and T(t) matches `causa simulate`."""
    mod = generate(tmp_path, "Thermostat.mo", "js") / "Thermostat.js"
    got = node(mod, """
const sim = m.simulate({ t1: 10, interval: 0.05, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ discretes: m.DISCRETES, time: sim.time, x: sim.x.map((s) => s[0]),
  d: sim.d.map((d) => d.map(Number)), events: sim.events }));
""")
    assert got["discretes"] == ["heating", "starts"]
    Tenv, a, q, Ton, Toff = 10.0, 0.5, 8.0, 18.0, 22.0
    # Closed form: cooling from T = 19 towards Tenv until Ton (heating on:
    # starts = 1), heating towards Tenv + q/a = 26 until Toff, cooling ...
    t_on = math.log((19 - Tenv) / (Ton - Tenv)) / a
    t_off = t_on + math.log((Ton - 26) / (Toff - 26)) / a
    t_on2 = t_off + math.log((Toff - Tenv) / (Ton - Tenv)) / a
    # Each switch is an event (a relation may also cross back just after
    # one, an event that changes nothing).
    for te in [t_on, t_off, t_on2]:
        assert min(abs(e - te) for e in got["events"]) <= 1e-8, (te, got["events"])
    for t, T, (heating, starts) in zip(got["time"], got["x"], got["d"]):
        if t < t_on - 1e-9:
            assert (heating, starts) == (0, 0) and abs(T - (Tenv + 9 * math.exp(-a * t))) <= 1e-7
        elif t_on + 1e-9 < t < t_off - 1e-9:
            assert (heating, starts) == (1, 1) and abs(T - (26 + (Ton - 26) * math.exp(-a * (t - t_on)))) <= 1e-7
        elif t_off + 1e-9 < t < t_on2 - 1e-9:
            assert (heating, starts) == (0, 1)
    switches = sum(1 for a, b in zip(got["d"], got["d"][1:]) if a[0] != b[0])
    ons = sum(1 for a, b in zip(got["d"], got["d"][1:]) if (a[0], b[0]) == (0, 1))
    assert switches >= 5 and got["d"][-1][1] == ons
    r = causa("simulate", str(FIXTURES / "Thermostat.mo"), "--tolerance", "1e-10")
    assert r.returncode == 0, r.stderr
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    header = [h.strip().strip('"') for h in rows[0]]
    ref = {}
    for row in rows[1:]:
        ref.setdefault(round(float(row[0]), 9), []).append(float(row[header.index("T")]))
    worst = max(min(abs(T - v) for v in ref[round(t, 9)]) for t, T in zip(got["time"], got["x"]))
    assert worst <= 1e-6


def test_sample_is_a_time_event(tmp_path):
    """SampledHold: sample(0, Ts) fires at t = k Ts (k = 0 first), the
    `when` holds x in xs and counts n; y integrates the held xs, so
    y(k Ts) = Ts^2 k (k - 1) / 2; the same as `causa simulate`."""
    mod = generate(tmp_path, "SampledHold.mo", "js") / "SampledHold.js"
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.025, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ discretes: m.DISCRETES, time: sim.time, x: sim.x, d: sim.d, events: sim.events }));
""")
    assert got["discretes"] == ["xs", "n", "vs"]
    Ts = 0.1
    assert [round(e, 12) for e in got["events"]] == [round(k * Ts, 12) for k in range(11)]
    for t, (x, y), (xs, n, vs) in zip(got["time"], got["x"], got["d"]):
        k = math.floor(t / Ts + 1e-9)
        assert n == k + 1, (t, n)
        assert abs(vs - 2 * k * Ts) <= 1e-9, (t, vs)
        assert abs(xs - k * Ts) <= 1e-9, (t, xs)
        assert abs(x - t) <= 1e-9
        assert abs(y - (Ts * Ts * k * (k - 1) / 2 + k * Ts * (t - k * Ts))) <= 1e-9, (t, y)
    r = causa("simulate", str(FIXTURES / "SampledHold.mo"), "--tolerance", "1e-10")
    assert r.returncode == 0, r.stderr
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    header = [h.strip().strip('"') for h in rows[0]]
    ref = {}
    for row in rows[1:]:
        ref.setdefault(round(float(row[0]), 9), []).append([float(row[header.index(n)]) for n in ["y", "xs", "n"]])
    for t, (_, y), (xs, n, _vs) in zip(got["time"], got["x"], got["d"]):
        assert any(abs(a - y) <= 1e-7 and abs(b - xs) <= 1e-9 and c == n for a, b, c in ref[round(t, 9)]), (t, ref[round(t, 9)])


def generate_text(tmp_path, name, text, target="js"):
    """The `target` module of the model `name` written to a scratch file."""
    src = tmp_path / f"{name}.mo"
    src.write_text(text)
    out = tmp_path / target
    r = causa("codegen", str(src), "--target", target, "-o", str(out))
    assert r.returncode == 0, r.stderr
    return src, out / f"{name}.js"


def native_rows(src, *extra):
    """`causa simulate` of `src`: {rounded time: [row dicts]} (both sides of an event)."""
    r = causa("simulate", str(src), *extra)
    assert r.returncode == 0, r.stderr
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    header = [h.strip().strip('"') for h in rows[0]]
    ref = {}
    for row in rows[1:]:
        ref.setdefault(round(float(row[0]), 9), []).append(dict(zip(header, map(float, row))))
    return ref


BRIDGE = """
model IdealBridge "A diode bridge of ideal diodes (the MSL's IdealDiode) feeding R || C"
  parameter Real Ron = 1e-5;
  parameter Real Goff = 1e-5;
  parameter Real R = 100;
  parameter Real C = 1e-4;
  Real vs "source";
  Real vc(start = 0, fixed = true) "capacitor";
  Real s1(start = 0), s2(start = 0), s3(start = 0), s4(start = 0);
  Real v1, v2, v3, v4, i1, i2, i3, i4, vp, vn;
  Boolean off1(start = true), off2(start = true), off3(start = true), off4(start = true);
equation
  vs = 100 * sin(2 * 3.141592653589793 * 50 * time);
  // diodes: 1 from vs to p, 2 from -vs... the bridge nodes a = vs, b = 0, p, n
  v1 = vs - vp; v2 = 0 - vp; v3 = vn - vs; v4 = vn - 0;
  off1 = s1 < 0; off2 = s2 < 0; off3 = s3 < 0; off4 = s4 < 0;
  v1 = s1 * (if off1 then 1 else Ron); i1 = s1 * (if off1 then Goff else 1);
  v2 = s2 * (if off2 then 1 else Ron); i2 = s2 * (if off2 then Goff else 1);
  v3 = s3 * (if off3 then 1 else Ron); i3 = s3 * (if off3 then Goff else 1);
  v4 = s4 * (if off4 then 1 else Ron); i4 = s4 * (if off4 then Goff else 1);
  vp - vn = vc;
  i1 + i2 = C * der(vc) + vc / R;
  i3 + i4 = i1 + i2;
  annotation(experiment(StopTime = 0.04, Interval = 1e-4));
end IdealBridge;
"""


def test_ideal_diode_bridge_loops_converge_and_stay_consistent(tmp_path):
    """A bridge of ideal diodes: each mode's algebraic loop is linear with
    conductances of 1e-5 beside 1, so Newton ends at a rounding residual
    (not 0) and must stop there (it reported "did not converge"); the
    stiff conducting mode (Ron C = 1e-9 s) runs on SDIRK4. At every output
    point each diode's mode agrees with its relation (off = s < 0, MLS
    8.5: the hybrid state is consistent after every event), the capacitor
    charges to the source's peak through two closed diodes (drop 2 Ron i)
    and decays through R between the peaks, and the diodes switch twice
    per half period. (`causa simulate` ends this circuit's first event
    with all four diodes closed and `s2 = -5e6`, inconsistent with off2 =
    s2 < 0, so it is no reference here.)"""
    src, mod = generate_text(tmp_path, "IdealBridge", BRIDGE)
    got = node(mod, """
const sim = m.simulate({ t1: 0.04, interval: 1e-4, rtol: 1e-10, atol: 1e-12 });
const p = m.defaultParameters();
const z = sim.time.map((t, k) => m.algebraics(t, sim.x[k], [], p, sim.d[k]));
console.log(JSON.stringify({ time: sim.time, vc: sim.x.map((s) => s[0]), events: sim.events,
  d: sim.d.map((d) => d.map(Number)), discretes: m.DISCRETES, z, algebraics: m.ALGEBRAICS, method: sim.method }));
""")
    assert got["method"] == "dp45+sdirk4"
    alg = {n: i for i, n in enumerate(got["algebraics"])}
    dis = {n: i for i, n in enumerate(got["discretes"])}
    for t, z, d in zip(got["time"], got["z"], got["d"]):
        for k in "1234":
            sk = z[alg[f"s{k}"]]
            # (s at rounding zero, at the start, has no sign to check)
            assert abs(sk) < 1e-12 or d[dis[f"off{k}"]] == (sk < 0), (t, k, sk)
    vc = dict(zip((round(t, 9) for t in got["time"]), got["vc"]))
    for peak in [0.005, 0.015, 0.025, 0.035]:
        assert 100 - 1e-3 <= vc[peak] <= 100, (peak, vc[peak])
        # The diodes open after the peak (at the event where their current
        # ends), at vc = |vs|; then vc decays with R C = 0.01 s (the open
        # diodes leak Goff |v|, 1e-3 A beside the load's 1 A).
        te = min(e for e in got["events"] if e > peak)
        v0 = 100 * abs(math.sin(2 * math.pi * 50 * te))
        for t in got["time"]:
            if te + 1e-4 <= t <= te + 2e-3:
                assert vc[round(t, 9)] == pytest.approx(v0 * math.exp(-(t - te) / 0.01), rel=2e-3), (t, te)
    # Each half period: the diodes open after the peak and close again.
    assert len(got["events"]) >= 7


TORN_START = """
model TornStart "A diode whose thermal voltage depends on its loss: the loop's unknowns start at 0, where v / vt is 0 / 0"
  parameter Real R = 10;
  parameter Real Is = 1e-9;
  parameter Real k = 0.025;
  parameter Real Rth = 0.001;
  Real x(start = 0, fixed = true);
  Real vs;
  Real v(start = 0);
  Real i(start = 0);
  Real vt(start = 0);
  Real T(start = 0);
equation
  vs = 1 + sin(10 * time);
  T = 1 + Rth * v * i;
  vt = k * T;
  i = Is * (exp(v / vt) - 1);
  vs = v + R * i;
  der(x) = i - x;
end TornStart;
"""


def test_loops_iterate_their_tearing_variables(tmp_path):
    """Newton iterates a loop's tearing variables and computes the torn
    unknowns from them, as the Solver IR's residual form: from the start
    values (all 0) the whole loop's residual is 0 / 0 at the first
    evaluation ("a non-finite residual at the start", as HeatingRectifier's
    vt_t), the torn one computes T = 1, vt = k, v = vs - R i from i = 0.
    The run from large first steps (h = 0.1, where a step with the previous
    point's Jacobian reached the loop's other root, i = 1429 with T < 0)
    matches `causa simulate` at every output point."""
    src, mod = generate_text(tmp_path, "TornStart", TORN_START)
    text = mod.read_text()
    assert "(iterated: i)" in text
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.1, rtol: 1e-10, atol: 1e-12 });
const p = m.defaultParameters();
const z = sim.time.map((t, k) => m.algebraics(t, sim.x[k], [], p));
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), i: z.map((v) => v[m.ALGEBRAICS.indexOf("i")]) }));
""")
    ref = native_rows(src, "--stop", "1", "--interval", "0.1", "--tolerance", "1e-10")
    assert len(got["time"]) == 11
    for t, x, i in zip(got["time"], got["x"], got["i"]):
        (row,) = ref[round(t, 9)]
        assert x == pytest.approx(row["x"], rel=1e-6, abs=1e-9), t
        assert i == pytest.approx(row["i"], rel=1e-6, abs=1e-9), t


STIFF = """
model Stiff "x follows cos(time) with the time constant 1/lam"
  parameter Real lam = 1e4;
  Real x(start = 0, fixed = true);
  Real y(start = 1, fixed = true);
equation
  der(x) = -lam * (x - cos(time));
  der(y) = -y;
end Stiff;
"""


def test_stiff_models_continue_with_sdirk4(tmp_path):
    """lam = 1e4: Dormand-Prince sits on its stability boundary, the
    stiffness test switches to SDIRK4, which steps at the accuracy of the
    slow solution (few steps) and meets the closed form."""
    _, mod = generate_text(tmp_path, "Stiff", STIFF)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.1, rtol: 1e-8, atol: 1e-10 });
const stiff = m.stepDP45(0.5, [Math.cos(0.5), Math.exp(-0.5)], [], m.defaultParameters(), 1e-3).stiff;
console.log(JSON.stringify({ time: sim.time, x: sim.x, method: sim.method, stiff }));
""")
    lam = 1e4
    assert got["method"] == "dp45+sdirk4"
    assert got["stiff"] == pytest.approx(lam * 1e-3, rel=1e-6)
    for t, (x, y) in zip(got["time"], got["x"]):
        exact = (lam * lam * math.cos(t) + lam * math.sin(t)) / (lam * lam + 1) - lam * lam / (lam * lam + 1) * math.exp(-lam * t)
        assert abs(x - exact) <= 1e-7, (t, x, exact)
        assert abs(y - math.exp(-t)) <= 1e-7


INTEGER_OPS = """
model IntegerOps
  discrete Integer n(start = 0);
  Integer m;
  Integer q;
  Integer r;
  discrete Integer changes(start = 0);
  discrete Integer rises(start = 0);
  Boolean odd;
  Real x(start = 0, fixed = true);
equation
  when sample(0, 0.1) then
    n = pre(n) + 1;
  end when;
  m = mod(n, 3);
  q = div(-n, 4);
  r = rem(-n, 3);
  odd = mod(n, 2) == 1;
  when change(m) then
    changes = pre(changes) + 1;
  end when;
  when edge(odd) then
    rises = pre(rises) + 1;
  end when;
  der(x) = m + q + r;
end IntegerOps;
"""


def test_mod_div_rem_change_and_edge(tmp_path):
    """mod floors, div and rem truncate towards zero (MLS 3.7.2);
    change(m) and edge(odd) fire `when`s (MLS 3.7.5): the discretes and x
    as closed forms and as `causa simulate`."""
    src, mod = generate_text(tmp_path, "IntegerOps", INTEGER_OPS)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.05, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d.map((d) => d.map(Number)),
  discretes: m.DISCRETES }));
""")
    names = got["discretes"]
    for t, d in zip(got["time"], got["d"]):
        v = dict(zip(names, d))
        n = math.floor(t / 0.1 + 1e-9) + 1
        assert v["n"] == n, (t, v)
        assert v["m"] == n % 3
        assert v["q"] == -(n // 4)
        assert v["r"] == -(n % 3)
        assert v["odd"] == n % 2
    ref = native_rows(src, "--stop", "1", "--interval", "0.05", "--tolerance", "1e-10")
    for t, x, d in zip(got["time"], got["x"], got["d"]):
        rows = ref[round(t, 9)]
        assert any(abs(r["x"] - x) <= 1e-8 and all(r[n] == v for n, v in zip(names, d)) for r in rows), (t, d, rows)


INITIAL_EVENT = """
model InitialEvent "initial() in when conditions, a discrete equation and a continuous one"
  parameter Real a = 2;
  Real x(start = 1, fixed = true);
  discrete Real k(start = 0);
  Integer n(start = 0);
  Boolean first;
  Real y;
equation
  der(x) = -k * x;
  when initial() then
    k = a;
  end when;
  when {initial(), sample(0.25, 0.25)} then
    n = pre(n) + 1;
  end when;
  first = initial();
  y = if initial() then 10 else x;
  annotation(experiment(StopTime = 1, Interval = 0.05));
end InitialEvent;
"""


def test_initial_fires_at_the_initialization_only(tmp_path):
    """`when initial()` fires at the initialization (MLS 8.6), initial()
    is false after the initial event (MLS 3.7.5): k = a from the start, n
    counts the initial event and the samples, `first` and the algebraic y
    read initial() as false during the run; as closed forms and as
    `causa simulate`."""
    src, mod = generate_text(tmp_path, "InitialEvent", INITIAL_EVENT)
    got = node(mod, """
const p = m.defaultParameters();
const sim = m.simulate({ t1: 1, interval: 0.05, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d.map((d) => d.map(Number)),
  y: sim.time.map((t, i) => m.algebraics(t, sim.x[i], [], p, sim.d[i])[0]), discretes: m.DISCRETES }));
""")
    names = got["discretes"]
    for t, x, y, d in zip(got["time"], got["x"], got["y"], got["d"]):
        v = dict(zip(names, d))
        assert v["k"] == 2 and v["first"] == 0, (t, v)
        assert v["n"] == 1 + math.floor(t / 0.25 + 1e-9), (t, v)
        assert abs(x - math.exp(-2 * t)) <= 1e-9 and y == x, (t, x, y)
    ref = native_rows(src, "--tolerance", "1e-10")
    for t, x, d in zip(got["time"], got["x"], got["d"]):
        rows = ref[round(t, 9)]
        assert any(abs(r["x"] - x) <= 1e-8 and all(r[n] == v for n, v in zip(names, d)) for r in rows), (t, d, rows)


DELAYS = """
model Delays "delay of a continuous signal and of a discrete one"
  parameter Real T = 0.3;
  Real y "sin(time) delayed";
  Real x(start = 0, fixed = true);
  Integer n(start = 0);
  Integer m "n delayed";
equation
  y = delay(sin(10 * time), T);
  der(x) = y;
  when sample(0.1, 0.25) then
    n = pre(n) + 1;
  end when;
  m = integer(delay(n, 0.05));
  annotation(experiment(StopTime = 1, Interval = 0.01));
end Delays;
"""


def test_delay_reads_the_history(tmp_path):
    """delay(e, T) (MLS 3.7.4.1) is e at time - T (its start value
    before T), so x = ∫ sin(10 (t - T)); a delayed discrete changes at
    the event instant + T (a time event); as closed forms and as `causa
    simulate`."""
    src, mod = generate_text(tmp_path, "Delays", DELAYS)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.01, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d.map((d) => d.map(Number)),
  events: sim.events, discretes: m.DISCRETES }));
""")
    names = got["discretes"]
    for t, x, d in zip(got["time"], got["x"], got["d"]):
        v = dict(zip(names, d))
        want = 0.0 if t <= 0.3 else (1 - math.cos(10 * (t - 0.3))) / 10
        # The history is interpolated between accepted steps (cubic, as
        # causa-sim's): ~1e-5 here.
        assert abs(x - want) <= 1e-4, (t, x, want)
        n = 0 if t < 0.1 - 1e-9 else 1 + math.floor((t - 0.1) / 0.25 + 1e-9)
        k = 0 if t < 0.15 - 1e-9 else 1 + math.floor((t - 0.15) / 0.25 + 1e-9)
        # At the delayed instants (0.1 + 0.05 rounds above the output time
        # 0.15) either side; causa simulate's row decides below.
        at_change = abs((t - 0.15) / 0.25 - round((t - 0.15) / 0.25)) < 1e-9
        assert v["n"] == n and (v["m"] == k or at_change and v["m"] == k - 1), (t, v)
    assert any(abs(e - 0.4) <= 1e-9 for e in got["events"]), got["events"]
    # causa simulate's x is as far from the closed form (its history is
    # interpolated between BDF steps): x within 1e-4, the discretes equal.
    ref = native_rows(src, "--tolerance", "1e-10")
    for t, x, d in zip(got["time"], got["x"], got["d"]):
        rows = ref[round(t, 9)]
        assert any(abs(r["x"] - x) <= 1e-4 and all(r[n] == v for n, v in zip(names, d)) for r in rows), (t, d, rows)


DELAYED_PULSE = """
model DelayedPulse "A discrete step delayed twice: the first delay's output jumps at the instant the step's event schedules"
  discrete Real u(start = 0, fixed = true);
  Real z = delay(u, 0.25);
  Real w = delay(z, 0.25);
equation
  when time >= 0.25 then
    u = 1;
  end when;
end DelayedPulse;
"""


def test_a_delayed_jump_keeps_both_sides_in_the_history(tmp_path):
    """z = delay(u, T) jumps at 0.5, the time event u's step at 0.25
    schedules: the history of z holds its left limit there (0, read from
    u's history before 0.25) and its right one (1), so w = delay(z, T) is
    the same step at 0.75 (MLS 3.7.4.1), as `causa simulate` has it. The
    left side read as the right one made z's history ramp from the point
    before to 0.5 and w overshoot to 1.33 (a lossless line's reflections,
    CompareLosslessLines)."""
    src, mod = generate_text(tmp_path, "DelayedPulse", DELAYED_PULSE)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.05, rtol: 1e-6, atol: 1e-8 });
const z = sim.time.map((t, k) => m.outputAlgebraics(sim, k, m.inputStart(), m.defaultParameters()));
console.log(JSON.stringify({ time: sim.time, z, algebraics: m.ALGEBRAICS }));
""")
    ref = native_rows(src, "--stop", "1", "--interval", "0.05")
    for t, z in zip(got["time"], got["z"]):
        v = dict(zip(got["algebraics"], z))
        assert v == {"z": float(t >= 0.5 - 1e-9), "w": float(t >= 0.75 - 1e-9)}, (t, v)
        assert any(abs(r["z"] - v["z"]) + abs(r["w"] - v["w"]) <= 1e-12 for r in ref[round(t, 9)]), (t, v)


def test_tables_match_causa_simulate(tmp_path):
    """The table objects of ModelicaStandardTables (MLS 12.9.7) run in the
    module (template context 1.7 `tables`): CombiTimeTable with linear,
    Akima, constant and Fritsch-Butland segments, periodic, shifted,
    started late and with each `timeEvents` option; CombiTable1D with Steffen, modified Akima and
    periodic linear interpolation; CombiTable2D bilinear and by constant
    segments, each extrapolating. Every table output equals `causa
    simulate`'s at every output point (both are causa-extfun's formulas)
    and the integrals agree; the time events at the table points fire."""
    mod = generate(tmp_path, "Tables.mo", "js", model="Tables") / "Tables.js"
    got = node(mod, """
const p = m.defaultParameters();
const u = m.inputStart();
const sim = m.simulate({ t1: 4, interval: 0.01, rtol: 1e-10, atol: 1e-12 });
const z = sim.time.map((t, k) => m.algebraics(t, sim.x[k], u, p, sim.d[k]));
console.log(JSON.stringify({ time: sim.time, x: sim.x, z, events: sim.events,
  states: m.STATES, algebraics: m.ALGEBRAICS }));
""")
    outputs = [n for n in got["algebraics"] if ".y" in n]
    assert len(outputs) == 2 * 4 + 2 * 3 + 2, outputs
    ref = simulate_rows("Tables", model="Tables")
    compared = 0
    for t, x, z in zip(got["time"], got["x"], got["z"]):
        rows_t = ref.get(round(t, 9))
        assert rows_t, t
        mine = dict(zip(got["algebraics"], z))
        states = dict(zip(got["states"], x))

        def agrees(row):
            return all(abs(row[n] - mine[n]) <= 1e-12 * (1 + abs(mine[n])) for n in outputs) and all(
                abs(row[n] - v) <= 1e-7 * (1 + abs(v)) for n, v in states.items())
        # At an event instant causa simulate has both sides: either.
        assert any(agrees(row) for row in rows_t), (t, mine, states, rows_t)
        compared += 1
    assert compared == 401
    # The time events of the tables: linear's points (Always), the jump
    # at 1 of stairs (AtDiscontinuities, after its start 0.5), akima's
    # shifted periodic points.
    for te in [0.2, 0.5, 0.7, 1.0, 1.4, 2.0, 2.2, 3.0, 3.2, 3.7]:
        assert any(abs(e - te) <= 1e-9 for e in got["events"]), (te, got["events"])


def js_against_native(tmp_path, src, model, t1, interval, atol_states=1e-6):
    """Generates `src`'s js module, simulates it in node at rtol 1e-10 and
    compares every state and algebraic with `causa simulate --tolerance
    1e-10` at the output points (either side of an event); returns the
    number of compared points."""
    out = tmp_path / "js"
    r = causa("codegen", str(src), "--model", model, "--target", "js", "-o", str(out))
    assert r.returncode == 0, r.stderr
    got = node(out / (model.replace(".", "_") + ".js"), f"""
const p = m.defaultParameters();
const u = m.inputStart();
const sim = m.simulate({{ t1: {t1}, interval: {interval}, rtol: 1e-10, atol: 1e-12 }});
const z = sim.time.map((t, k) => m.algebraics(t, sim.x[k], u, p, sim.d[k]));
console.log(JSON.stringify({{ time: sim.time, x: sim.x, z, states: m.STATES, algebraics: m.ALGEBRAICS,
  error: m.lastFunctionError ?? null }}));
""")
    # A failed call (NaN outputs, as native) may happen at a trial point of
    # an iteration and be harmless: its message only explains a mismatch.
    ref = native_rows(src, "--model", model, "--tolerance", "1e-10", "--stop", str(t1), "--interval", str(interval))
    for t, x, z in zip(got["time"], got["x"], got["z"]):
        mine = {**dict(zip(got["states"], x)), **dict(zip(got["algebraics"], z))}
        rows = ref[round(t, 9)]
        assert any(all(abs(row[n] - v) <= atol_states * (1 + abs(v)) for n, v in mine.items() if n in row)
                   for row in rows), (t, mine, rows, got["error"])
    return len(got["time"])


def test_table_read_from_a_file(tmp_path):
    """A CombiTimeTable whose data is the matrix `tab1` of a file in the
    MSL text format, relative to the model's file: read at code generation
    as `causa simulate` reads it (the DAE phase), periodic."""
    text = (FIXTURES / "Tables.mo").read_text()
    model = """
model TableFile "A periodic CombiTimeTable read from TableFile.txt"
  TablesFixture.TimeTable tab(tableName = "tab1", fileName = "TableFile.txt", table = fill(0.0, 0, 3),
    extrapolation = TablesFixture.Extrapolation.Periodic);
  Real x(start = 0, fixed = true);
equation
  der(x) = tab.y[1] - tab.y[2];
end TableFile;
"""
    (tmp_path / "TableFile.txt").write_text("""#1
double other(1,1)   # a matrix the model does not use
  5
double tab1(5,3)    # time, two columns
0    1    0
0.7  2   -1
1.5  0.5  1
2.2  1    3
3    1    0.5
""")
    src = tmp_path / "TableFile.mo"
    src.write_text(text + model)
    assert js_against_native(tmp_path, src, "TableFile", 7, 0.01) == 701


@pytest.mark.parametrize("fixture", ["function-while-newton", "function-bisection-return", "function-for-runtime-bound",
                                     "compiled-function-record-parameter", "function-derivative-index"])
def test_compiled_functions_run_as_javascript(tmp_path, fixture):
    """Modelica functions whose control flow depends on run-time values
    (a while loop on a state, a return on some paths, a for loop to a
    run-time bound, records, a derivative function of index reduction)
    are compiled by the DAE phase and run in the module as JavaScript
    functions (template context 1.7 `functions`): every state and
    algebraic equals `causa simulate`'s."""
    import tomllib

    src = FIXTURES.parent / "sim" / f"{fixture}.mo"
    spec = tomllib.loads(src.with_suffix(".toml").read_text())
    model = spec.get("model") or [line.split()[1] for line in src.read_text().splitlines()
                                  if line.startswith("model ")][-1]
    stop = spec.get("stop", 1.0)
    interval = spec.get("interval", stop / 100)
    assert js_against_native(tmp_path, src, model, stop, interval) == round(stop / interval) + 1



def test_external_random_generators_and_fft_equal_causa_simulate(tmp_path):
    """Externals: the xorshift generators of ModelicaRandom (64*, 128+,
    1024*), convertRealToIntegers and ModelicaFFT's real DFT, which the
    module's runtime implements (codegen's JS_EXTERNALS): at every output
    point (either side of each sample) the Integer states and the random
    numbers equal `causa simulate`'s exactly (the 64-bit words are
    BigInts), the DFT's amplitudes and phases to 1e-12, and the state
    that integrates them to the integration's tolerance."""
    mod = generate(tmp_path, "Externals.mo", "js") / "Externals.js"
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.1, rtol: 1e-10, atol: 1e-12 });
const z = sim.time.map((t, k) => m.outputAlgebraics(sim, k, m.inputStart(), m.defaultParameters()));
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d.map((d) => d.map(Number)), z,
  algebraics: m.ALGEBRAICS, discretes: m.DISCRETES, error: m.lastFunctionError ?? null }));
""")
    assert got["error"] is None
    ref = native_rows(FIXTURES / "Externals.mo", "--tolerance", "1e-10", "--stop", "1", "--interval", "0.1")
    draws = set()
    for t, x, d, z in zip(got["time"], got["x"], got["d"], got["z"]):
        exact = dict(zip(got["discretes"], d))
        close = dict(zip(got["algebraics"], z))
        rows = [row for row in ref[round(t, 9)] if all(row[n] == v for n, v in exact.items())]
        assert rows, (t, exact, ref[round(t, 9)])
        for n, v in close.items():
            assert abs(rows[0][n] - v) <= 1e-12 * (1 + abs(v)), (t, n, v, rows[0][n])
        assert abs(rows[0]["x"] - x) <= 1e-7 * (1 + abs(x)), (t, x, rows[0]["x"])
        draws.add((exact["r64"], exact["r128"], exact["r1024"]))
    # Eleven samples at 0, 0.1, ..., 1: eleven draws of each generator.
    assert len(draws) == 11 and all(0 < r < 1 for draw in draws for r in draw)



TERMINAL = """
model Terminal "terminal() (MLS 3.7.5): true in one last event iteration at the end of the run"
  Real x(start = 1, fixed = true);
  discrete Real xEnd(start = 0, fixed = true);
  discrete Integer n(start = 0, fixed = true);
equation
  der(x) = -x;
  when terminal() then
    xEnd = x;
  end when;
  when {sample(0, 0.25), terminal()} then
    n = pre(n) + 1;
  end when;
end Terminal;
"""


def test_terminal_fires_once_at_the_end(tmp_path):
    """`terminal()` is true in one last event iteration at the stop time
    (MLS 3.7.5, causa-sim's terminal event): `xEnd` takes x(1) and `n`
    counts the five samples and the terminal event, in one more row at the
    end time; before it both are as `causa simulate` has them."""
    src, mod = generate_text(tmp_path, "Terminal", TERMINAL)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.25, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d, discretes: m.DISCRETES }));
""")
    assert got["discretes"] == ["xEnd", "n"]
    assert got["time"] == [0, 0.25, 0.5, 0.75, 1, 1]
    assert [d[0] for d in got["d"][:-1]] == [0] * 5 and [d[1] for d in got["d"]] == [1, 2, 3, 4, 5, 6]
    assert got["d"][-1][0] == got["x"][-1] and abs(got["x"][-1] - math.exp(-1)) <= 1e-9
    ref = native_rows(src, "--tolerance", "1e-10", "--stop", "1", "--interval", "0.25")
    last = ref[1.0][-1]
    assert (last["n"], abs(last["xEnd"] - got["d"][-1][0]) <= 1e-9) == (6, True)


INITIAL_DISCRETE = """
model InitialDiscrete "Initial equations that give discretes their values (MLS 8.6)"
  parameter Real x0 = 2;
  Real x(start = x0, fixed = true);
  discrete Real m "the sampled running minimum of x";
  discrete Real n;
initial equation
  m = x;
  pre(n) = 3 * x;
equation
  der(x) = cos(3 * time);
  when sample(0.1, 0.1) then
    m = min(pre(m), x);
    n = pre(n) + 1;
  end when;
end InitialDiscrete;
"""


def test_initial_equations_of_discretes(tmp_path):
    """`m = x` and `pre(n) = 3 x` in the initial equations give the
    discretes their values at the initialization (MLS 8.6, as causa-solve's
    initial discretes): not unknowns of the states' Newton iteration (the
    page refused the model before: 2 initial equations for 0 free states);
    the run equals `causa simulate`."""
    src, mod = generate_text(tmp_path, "InitialDiscrete", INITIAL_DISCRETE)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.05, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d, discretes: m.DISCRETES }));
""")
    names = got["discretes"]
    first = dict(zip(names, got["d"][0]))
    assert first["m"] == 2.0 and first["n"] == 6.0, first
    ref = native_rows(src, "--tolerance", "1e-10", "--interval", "0.05")
    for t, x, d in zip(got["time"], got["x"], got["d"]):
        v = dict(zip(names, d))
        rows = ref[round(t, 9)]
        assert any(abs(r["x"] - x) <= 1e-8 and all(abs(r[n] - v[n]) <= 1e-8 for n in names) for r in rows), (t, x, v, rows)


FAST_RAMP = """
model FastRamp "A ramp that starts at each state event of a 1e-8 s period (as the MSL's TrapezoidVoltage)"
  parameter Real period = 1e-8;
  parameter Real rising = 1.3e-10;
  discrete Real T0(start = 0, fixed = true);
  Integer count(start = 0, fixed = true);
  Real x(start = 0, fixed = true);
  Real y;
equation
  when integer(time / period + 0.35) > pre(count) then
    count = pre(count) + 1;
    T0 = time;
  end when;
  y = if time < T0 + rising then (time - T0) / rising else 1;
  der(x) = (y - x) / 1e-9;
end FastRamp;
"""


def test_events_and_steps_of_a_fast_model(tmp_path):
    """A run of 5e-8 s: the event times (T0) are located to causa-sim's
    1e-13 (the Illinois method; bisection to an absolute 1e-12 left them up
    to 6e-13 s late, and the ramp that starts at them 3e-3 of its range
    off), and a step that ends within rounding of an output time is the
    only one that reaches it (an absolute 1e-12 took a step ending 1e-12 s
    short for one that reached it: x was 5 % off at 3e-11 s); every state
    and algebraic equals `causa simulate` (both at rtol 1e-10) within 1e-3
    of its range at every output point."""
    src, mod = generate_text(tmp_path, "FastRamp", FAST_RAMP)
    got = node(mod, """
const sim = m.simulate({ t1: 5e-8, interval: 7e-11, rtol: 1e-10, atol: 1e-12 });
const p = m.defaultParameters();
const z = sim.time.map((t, k) => m.algebraics(t, sim.x[k], [], p, sim.d[k]));
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), y: z.map((v) => v[m.ALGEBRAICS.indexOf("y")]),
  T0: sim.d.map((d) => d[m.DISCRETES.indexOf("T0")]), events: sim.events }));
""")
    events = sorted(set(got["T0"]) - {0.0})
    assert len(events) == 5, events
    for k, te in enumerate(events):
        assert abs(te - (k + 0.65) * 1e-8) <= 1e-13, (k, te)
    r = causa("simulate", str(src), "--tolerance", "1e-10", "--stop", "5e-8", "--interval", "7e-11")
    assert r.returncode == 0, r.stderr
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    header = [h.strip().strip('"') for h in rows[0]]
    ref = {}
    for row in rows[1:]:
        v = dict(zip(header, map(float, row)))
        ref.setdefault(round(v["time"] * 1e14), []).append(v)
    assert len(got["time"]) == 716, len(got["time"])  # 715 of the grid and the stop time
    for t, x, y in zip(got["time"], got["x"], got["y"]):
        near = ref[round(t * 1e14)]
        assert any(abs(v["x"] - x) <= 1e-3 and abs(v["y"] - y) <= 1e-3 for v in near), (t, x, y, near)


OSCILLATOR = """
model Oscillator "x'' = -x from x = 1: x = cos(time)"
  Real x(start = 1, fixed = true);
  Real v(start = 0, fixed = true);
equation
  der(x) = v;
  der(v) = -x;
end Oscillator;
"""


def test_output_points_are_interpolated(tmp_path):
    """Dormand-Prince's steps are not capped by the output interval: the
    100001 points of 10 s at 1e-4 come from its continuous extension (4th
    order, as causa-sim's dense output) in a few hundred steps, each equal
    to the closed form to 1e-8 (the steps ended at every output point
    before: 100000 steps, DCPM_Cooling's page timed out in the browser)."""
    _, mod = generate_text(tmp_path, "Oscillator", OSCILLATOR)
    got = node(mod, """
const sim = m.simulate({ t1: 10, interval: 1e-4, rtol: 1e-10, atol: 1e-12 });
let worst = 0;
sim.time.forEach((t, k) => {
  worst = Math.max(worst, Math.abs(sim.x[k][0] - Math.cos(t)), Math.abs(sim.x[k][1] + Math.sin(t)));
});
console.log(JSON.stringify({ n: sim.time.length, last: sim.time[sim.time.length - 1], steps: sim.steps, worst,
  method: sim.method }));
""")
    assert got["n"] == 100001 and got["last"] == 10, got
    assert got["method"] == "dp45" and 10 < got["steps"] < 2000, got
    assert got["worst"] <= 1e-8, got


SNAP_AT_STOP = """
model SnapAtStop "A sample instant rounded 1 ulp before the stop time; a sine's zero at the stop time"
  Real x(start = 0, fixed = true);
  Boolean pos(start = false, fixed = true);
  discrete Integer n(start = 0, fixed = true);
equation
  der(x) = 1;
  pos = sin(2 * 3.141592653589793 * 50 * time) > 0;
  when sample(0.01, 0.03) then
    n = pre(n) + 1;
  end when;
  annotation(experiment(StopTime = 0.1, Interval = 0.001));
end SnapAtStop;
"""


def test_a_stop_within_rounding_is_reached_without_a_step(tmp_path):
    """The third sample instant 0.01 + 3 * 0.03 rounds to 0.09999999999999999,
    1 ulp before the stop time: causa simulate reaches the stop from it
    without a step (x unchanged: its steppers snap), as the page does, and
    the sine's floating-point sign change in that ulp (-1.2e-15 to
    +2.3e-15), an indicator of time alone, is an event at the stop time in
    both (pos false before it, true after)."""
    src, mod = generate_text(tmp_path, "SnapAtStop", SNAP_AT_STOP)
    got = node(mod, """
const sim = m.simulate({ t1: 0.1, interval: 0.001, rtol: 1e-6, atol: 1e-8 });
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d.map((d) => d.map(Number)),
  events: sim.events, names: m.DISCRETES }));
""")
    pos, n = got["names"].index("pos"), got["names"].index("n")
    assert got["events"][-2:] == [0.09999999999999999, 0.1], got["events"][-3:]
    assert got["time"][-1] == 0.1 and got["d"][-1][pos] == 1 and got["d"][-1][n] == 4
    rows = [r for near in native_rows(src).values() for r in near]
    last = [r for r in rows if r["time"] == 0.1]
    assert [r["pos"] for r in last] == [0.0, 1.0], last
    assert all(r["n"] == 4 for r in last)
    before = [r for r in rows if r["time"] == 0.09999999999999999]
    assert before and all(r["x"] == last[0]["x"] for r in before)
    assert abs(got["x"][-1] - last[-1]["x"]) <= 1e-12


LOOP_AT_STOP = """
model LoopAtStop "A loop unknown at a sine's zero at the stop time; a sample instant 1 ulp before it"
  Real s(start = 0);
  Real x(start = 0, fixed = true);
  Boolean neg(start = false, fixed = true);
  discrete Integer n(start = 0, fixed = true);
equation
  s + 0.1 * s ^ 3 = sin(2 * 3.141592653589793 * 50 * time);
  neg = s < 0;
  der(x) = if neg then -1 else 1;
  when sample(0.01, 0.03) then
    n = pre(n) + 1;
  end when;
  annotation(experiment(StopTime = 0.1, Interval = 0.001));
end LoopAtStop;
"""


NANOSECONDS = """
model Nanoseconds "A forced RC circuit on a nanosecond scale beside a femtosecond one (stiff)"
  parameter Real tau = 1e-9;
  parameter Real w = 2e9;
  Real v(start = 0, fixed = true);
  Real u(start = 0, fixed = true);
equation
  tau * der(v) = sin(w * time) - v;
  1e-15 * der(u) = v - u;
end Nanoseconds;
"""


def test_no_step_leaves_a_rest_within_the_coincidence(tmp_path):
    """A step that would end within the coincidence of instants (1e-12
    max(|t|, 1): 1e-12 s here, 5 % of the 2e-11 s output interval) before
    its stop takes half the way: the rest, reached without a step, lost
    its change of the states (SDIRK4's steps end at the output points;
    v off by 1e-3 at rtol 1e-8, DifferenceAmplifier's C1.v at 2.72e-9).
    v equals the closed form at every output point."""
    _, mod = generate_text(tmp_path, "Nanoseconds", NANOSECONDS)
    got = node(mod, """
const out = {};
for (const rtol of [1e-6, 1e-8]) {
  const sim = m.simulate({ t1: 2e-8, interval: 2e-11, rtol, atol: rtol * 1e-2 });
  out[rtol] = { time: sim.time, v: sim.x.map((s) => s[0]), method: sim.method };
}
console.log(JSON.stringify(out));
""")
    tau, w = 1e-9, 2e9
    a = w * tau
    for rtol, run in got.items():
        assert run["method"] == "dp45+sdirk4" and len(run["time"]) == 1001
        worst = max(abs(v - (math.sin(w * t) - a * math.cos(w * t) + a * math.exp(-t / tau)) / (1 + a * a))
                    for t, v in zip(run["time"], run["v"]))
        assert worst <= 1e-7, (rtol, worst)


def test_a_snapped_stop_keeps_the_loop_solution(tmp_path):
    """As above, with the sign change in an algebraic loop's unknown s: at
    the snapped stop causa simulate's residual form carries s from the
    sample instant (-1.2e-15), so neg stays true; the page keeps the loop's
    solution there, which still solves it to its convergence test (it
    re-solved the loop at the new time, found s = +2.3e-15 and ended with
    neg false after an event at the stop time)."""
    src, mod = generate_text(tmp_path, "LoopAtStop", LOOP_AT_STOP)
    got = node(mod, """
const sim = m.simulate({ t1: 0.1, interval: 0.001, rtol: 1e-6, atol: 1e-8 });
console.log(JSON.stringify({ time: sim.time, d: sim.d.map((d) => d.map(Number)), events: sim.events,
  names: m.DISCRETES }));
""")
    neg, n = got["names"].index("neg"), got["names"].index("n")
    rows = [r for near in native_rows(src).values() for r in near]
    last = [r for r in rows if r["time"] == 0.1]
    assert last and all(r["neg"] == 1 and r["n"] == 4 for r in last), last
    assert 0.1 not in got["events"], got["events"][-3:]
    assert got["time"][-1] == 0.1 and got["d"][-1][neg] == 1 and got["d"][-1][n] == 4


def test_friction_sticks_with_the_discrete_refresh(tmp_path):
    """The stuck-mode logic of the MSL's PartialFriction (the fixture
    sim/friction-sticks): `locked` reads only discretes and pre(mode)
    (context `discrete_refresh`), so each pass of the discrete equations
    computes it before the algebraics; without it the pass after the stop
    at t = 0.05 solved the stuck mass as sliding and its mode chattered
    (the discrete equations did not settle). The page sticks where causa
    simulate does: s = 0.025, v = 0 from t = 0.05 on, at every output
    point equal to causa simulate's."""
    src = ROOT / "test-fixtures" / "sim" / "friction-sticks.mo"
    r = causa("codegen", str(src), "--target", "js", "-o", str(tmp_path / "js"))
    assert r.returncode == 0, r.stderr
    assert js_against_native(tmp_path, src, "FrictionSticks", 0.2, 0.025) == 9
    got = node(tmp_path / "js" / "FrictionSticks.js", """
const sim = m.simulate({ t1: 0.2, interval: 0.025, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ x: sim.x.at(-1), d: sim.d.at(-1).map(Number), names: m.DISCRETES }));
""")
    assert abs(got["x"][0] - 0.025) <= 1e-9 and abs(got["x"][1]) <= 1e-9, got
    assert got["d"][got["names"].index("locked")] == 1


SAMPLE_AFTER_CROSSING = """
model SampleAfterCrossing "A state event 1e-11 s before each sample instant"
  Real x(start = 0, fixed = true);
  Boolean b(start = false, fixed = true);
  discrete Integer n(start = 0, fixed = true);
  discrete Integer m(start = 0, fixed = true);
equation
  der(x) = 1;
  b = x > 0.3 - 1e-11;
  when b then
    m = pre(m) + 1;
  end when;
  when sample(0.1, 0.1) then
    n = pre(n) + 1;
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.01));
end SampleAfterCrossing;
"""


def test_a_sample_instant_right_after_a_state_event_fires(tmp_path):
    """The sample instants are consumed by their own time events only, as
    causa-sim's schedule counts them (MLS 16.5.1): the instant 0.3 that
    follows the crossing of `b` by 1e-11 s (more than causa-sim's
    coincidence of 1e-12, so two events) fires. Recomputing the next
    instant from the time of the state event with a rounding allowance of
    1e-10 relative skipped it (n ended at 9; a Mean block of the MSL's
    rectifiers then integrated over two periods)."""
    src, mod = generate_text(tmp_path, "SampleAfterCrossing", SAMPLE_AFTER_CROSSING)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.01, rtol: 1e-6, atol: 1e-8 });
console.log(JSON.stringify({ time: sim.time, d: sim.d.map((d) => d.map(Number)), events: sim.events,
  names: m.DISCRETES }));
""")
    n, mm = got["names"].index("n"), got["names"].index("m")
    assert any(abs(e - (0.3 - 1e-11)) <= 1e-13 for e in got["events"]), got["events"]
    assert sum(abs(e - 0.3) <= 1e-12 for e in got["events"]) == 1, got["events"]
    ref = native_rows(src)
    for t, d in zip(got["time"], got["d"]):
        assert any(r["n"] == d[n] and r["m"] == d[mm] for r in ref[round(t, 9)]), (t, d, ref[round(t, 9)])
    assert got["d"][-1][n] == 10 and got["d"][-1][mm] == 1, got["d"][-1]


KINK = """
model Kink "x rises at 1, then at 2 from x = 0.5 on (an event-generating relation)"
  Real x(start = 0, fixed = true);
  Real y;
equation
  der(x) = if x > 0.5 then 2 else 1;
  y = if x > 0.5 then 1 else 0;
  annotation(experiment(StopTime = 1, Interval = 0.1, Tolerance = 1e-3));
end Kink;
"""


def test_relations_are_held_between_events(tmp_path):
    """MLS 8.5: between events a relation keeps its value from the last
    event, as causa simulate holds it (causa-sim `hold_relations`): the
    step that crosses x = 0.5 integrates der(x) = 1 to its end, the
    crossing is located on that straight line (at 0.5 to rounding, at the
    loose tolerance 1e-3 too) and the event switches to der(x) = 2; the
    held values at each output point give the page's algebraics
    (`outputAlgebraics`). Evaluated literally, the stages past the
    switching point saw der(x) = 2 before the event: the step's solution
    was a blend of both sides and the crossing time off by the tolerance."""
    src, mod = generate_text(tmp_path, "Kink", KINK)
    got = node(mod, """
const u = m.inputStart(), p = m.defaultParameters();
const sim = m.simulate({ t1: 1, interval: 0.1, u, p, rtol: 1e-3, atol: 1e-5 });
const y = sim.time.map((t, k) => m.outputAlgebraics(sim, k, u, p)[m.ALGEBRAICS.indexOf("y")]);
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), y, events: sim.events, rel: sim.rel }));
""")
    assert len(got["events"]) == 1 and abs(got["events"][0] - 0.5) <= 1e-12, got["events"]
    for t, x, y, rel in zip(got["time"], got["x"], got["y"], got["rel"]):
        exact = t if t < 0.5 else 0.5 + 2 * (t - 0.5)
        assert abs(x - exact) <= 1e-12, (t, x)
        if abs(t - 0.5) > 1e-9:
            assert rel == [t > 0.5] and y == (1 if t > 0.5 else 0), (t, rel, y)
    ref = native_rows(src, "--tolerance", "1e-10")
    for t, x in zip(got["time"], got["x"]):
        assert any(abs(r["x"] - x) <= 1e-6 for r in ref[round(t, 9)]), (t, x, ref[round(t, 9)])


DOUBLE_CROSSING = """
model DoubleCrossing "An indicator of time alone that crosses zero and back within a step the state allows"
  Real x(start = 0, fixed = true);
  Boolean neg(start = false, fixed = true);
  discrete Integer n(start = 0, fixed = true);
equation
  der(x) = 1;
  neg = sin(2 * 3.141592653589793 * time) < -0.5;
  when neg then
    n = pre(n) + 1;
  end when;
  annotation(experiment(StopTime = 3, Interval = 0.01));
end DoubleCrossing;
"""


def test_a_crossing_and_back_within_a_step_is_found(tmp_path):
    """der(x) = 1 lets Dormand-Prince step over whole periods of the sine
    (its error is 0), so the indicator has the same sign at both ends of
    a step that spans a negative half-wave: the indicators at the output
    points the step covers find the crossing (the CharacteristicThyristors
    page missed a thyristor's turn-off this way and conducted backwards).
    neg is true from 7/12 + k to 11/12 + k, n counts 3 periods, as causa
    simulate."""
    src, mod = generate_text(tmp_path, "DoubleCrossing", DOUBLE_CROSSING)
    got = node(mod, """
const sim = m.simulate({ t1: 3, interval: 0.01, rtol: 1e-6, atol: 1e-8 });
console.log(JSON.stringify({ time: sim.time, d: sim.d.map((d) => d.map(Number)), events: sim.events,
  names: m.DISCRETES }));
""")
    expected = sorted(k + f for k in range(3) for f in (7 / 12, 11 / 12))
    assert len(got["events"]) == 6 and all(abs(a - b) <= 1e-9 for a, b in zip(got["events"], expected)), got["events"]
    ref = native_rows(src)
    neg, n = got["names"].index("neg"), got["names"].index("n")
    for t, d in zip(got["time"], got["d"]):
        assert any(r["neg"] == d[neg] and r["n"] == d[n] for r in ref[round(t, 9)]), (t, d, ref[round(t, 9)])
    assert got["d"][-1][n] == 3


ZERO_AFTER_EVENT = """
model ZeroAfterEvent "An event leaves the indicator of `x < 0` at an exact 0"
  Real x(start = 1, fixed = true);
  Boolean neg(start = false, fixed = true);
equation
  der(x) = -1;
  neg = x < 0;
  when time >= 0.5 then
    reinit(x, 0);
  end when;
  annotation(experiment(StopTime = 1, Interval = 0.1));
end ZeroAfterEvent;
"""


def test_an_indicator_at_an_exact_zero_is_on_its_relations_side(tmp_path):
    """After the reinit at t = 0.5 the indicator x of `x < 0` is exactly 0,
    where the relation is false: the side of a positive indicator
    (causa-solve's `zero_side`), so x falling below 0 right after is a
    crossing, as in causa simulate. Taken for the negative side, it was
    not one: neg stayed false while x < 0 (ThyristorCenterTapmPulse_RLV's
    firing pulse missed a sine's zero left exact by another phase's
    event)."""
    src, mod = generate_text(tmp_path, "ZeroAfterEvent", ZERO_AFTER_EVENT)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.1, rtol: 1e-6, atol: 1e-8 });
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d.map((d) => d.map(Number)),
  events: sim.events, names: m.DISCRETES }));
""")
    neg = got["names"].index("neg")
    assert len(got["events"]) == 2 and all(abs(e - 0.5) <= 1e-12 for e in got["events"]), got["events"]
    ref = native_rows(src)
    for t, x, d in zip(got["time"], got["x"], got["d"]):
        assert d[neg] == (1 if t > 0.5 else 0), (t, d)
        assert any(r["neg"] == d[neg] and abs(r["x"] - x) <= 1e-9 for r in ref[round(t, 9)]), (t, x, d, ref[round(t, 9)])


def test_the_whole_initialization_system_when_the_free_states_alone_fail(tmp_path):
    """A gas volume whose initial equations fix the algebraics p and T
    (the sim fixture init-algebraic-start-guess): over its free states m
    and U alone the initialization is singular at m = U = 0 and not real
    at the nominal guesses, so causa simulate solves the whole
    initialization system (every state derivative and algebraic too, from
    their start values, MLS 8.6) and refines it over the free states. The
    page does the same (causa-sim `init.rs` `solve_whole`) and starts
    where causa simulate does; before, it failed with "the initialization
    system is singular"."""
    src = ROOT / "test-fixtures" / "sim" / "init-algebraic-start-guess.mo"
    out = tmp_path / "js"
    r = causa("codegen", str(src), "--target", "js", "-o", str(out))
    assert r.returncode == 0, r.stderr
    got = node(out / "InitAlgebraicStartGuess.js", run_with_algebraics(0.01, 0.005, 1e-10, 1e-12) + """
console.log(JSON.stringify({ time: sim.time, x: sim.x, z, states: m.STATES, algebraics: m.ALGEBRAICS }));
""")
    ref = native_rows(src, "--tolerance", "1e-10", "--interval", "0.005")
    # The analytic initial state: m = p0 V / (R T0), U = m cv T0.
    m0 = 3e5 * 0.1 / (287 * 300)
    assert abs(got["x"][0][got["states"].index("m")] - m0) <= 1e-12 * m0, got["x"][0]
    assert abs(got["x"][0][got["states"].index("U")] - m0 * 718 * 300) <= 1e-9 * m0 * 718 * 300, got["x"][0]
    assert len(got["time"]) == 3
    for t, x, z in zip(got["time"], got["x"], got["z"]):
        mine = {**dict(zip(got["states"], x)), **dict(zip(got["algebraics"], z))}
        (row,) = ref[round(t, 9)]
        for n, v in mine.items():
            assert abs(row[n] - v) <= 1e-8 * (1 + abs(v)), (t, n, v, row[n])


TWO_BRANCHES = """
model TwoBranches "(y - x)^2 = 1 has the branches y = x + 1 and y = x - 1; y's start picks the first"
  Real x(start = 0, fixed = true);
  Real y(start = 1);
equation
  (y - x)^2 = 1;
  der(x) = x - y;
  annotation(experiment(StopTime = 3, Interval = 0.1));
end TwoBranches;
"""


def test_output_algebraics_stay_on_the_integrated_branch(tmp_path):
    """A loop with two solutions (a four-bar's two assembly modes): the
    integration follows y = x + 1 from y's start, and the output points'
    algebraics are the loop's solutions there, as causa simulate writes
    them. Solved from the loop's last solution of the run (y = -2 at
    t = 3) instead, the first output point's Newton went to y = -1, the
    other branch, and the following ones stayed on it (PlanarFourbar's
    page was 7.3 of range off)."""
    src, mod = generate_text(tmp_path, "TwoBranches", TWO_BRANCHES)
    got = node(mod, run_with_algebraics(3, 0.1, 1e-10, 1e-12) + """
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), y: z.map((a) => a[m.ALGEBRAICS.indexOf("y")]) }));
""")
    ref = native_rows(src, "--tolerance", "1e-10")
    assert len(got["time"]) == 31
    for t, x, y in zip(got["time"], got["x"], got["y"]):
        (row,) = ref[round(t, 9)]
        assert abs(y - (x + 1)) <= 1e-9 and abs(row["y"] - y) <= 1e-7 and abs(row["x"] - x) <= 1e-7, (t, x, y, row)


SETTLE_KEEPS_INIT = """
model SettleKeepsInit "The initialization leaves x free once the discrete stuck is true"
  Real x(start = 3);
  Boolean stuck(start = false);
initial equation
  (if stuck then 0 else 1) * (x - 1) = 0;
equation
  stuck = x < 2;
  der(x) = 0;
  annotation(experiment(StopTime = 1, Interval = 0.5));
end SettleKeepsInit;
"""


def test_settled_discretes_keep_states_that_satisfy_the_initialization(tmp_path):
    """With stuck's start value false the initial equation gives x = 1,
    where stuck = x < 2 becomes true, and with stuck true the initial
    equation holds for any x (a stuck friction's torque): x = 1 still
    satisfies it and is kept, as causa simulate keeps its initialization
    through the initial event. Initialized again from the start value,
    the page took x = 3 there (RobotR3.FullRobot's motor currents)."""
    src, mod = generate_text(tmp_path, "SettleKeepsInit", SETTLE_KEEPS_INIT)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.5, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ time: sim.time, x: sim.x.map((s) => s[0]), d: sim.d.map((d) => d.map(Number)) }));
""")
    ref = native_rows(src, "--tolerance", "1e-10")
    assert len(got["time"]) == 3
    for t, x, d in zip(got["time"], got["x"], got["d"]):
        (row,) = ref[round(t, 9)]
        assert abs(x - 1) <= 1e-12 and d == [1], (t, x, d)
        assert abs(row["x"] - x) <= 1e-12 and row["stuck"] == 1, (t, x, row)
def chain_of_functions(depth):
    """A model whose right-hand side calls g<depth>, each g<k> calling
    g<k-1> for its three outputs (a `while` on its input keeps each a
    compiled function, context 1.7), g0 a Newton iteration for the cube
    root of x."""
    funcs = ['''function g0 "The cube root of x by Newton, and two multiples"
  input Real x;
  output Real a;
  output Real b;
  output Real c;
protected
  Real y;
algorithm
  y := 1 + abs(x);
  while abs(y^3 - x) > 1e-12 * (1 + abs(x)) loop
    y := y - (y^3 - x) / (3 * y^2);
  end while;
  a := y;
  b := 2 * y;
  c := 3 * y;
end g0;
''']
    for k in range(1, depth + 1):
        funcs.append(f'''function g{k} "Three outputs from the three of g{k - 1}"
  input Real x;
  output Real a;
  output Real b;
  output Real c;
algorithm
  (a, b, c) := g{k - 1}(x);
  while a > 1e300 loop
    a := a / 2;
  end while;
  a := (a + b + c) / 6;
  b := 2 * a;
  c := 3 * a;
end g{k};
''')
    return f'''model Chain "der(x) = -cuberoot(x) through a chain of {depth} functions of three outputs"
''' + "\n".join(funcs) + '''
  Real x(start = 8, fixed = true);
  Real a, b, c;
equation
  (a, b, c) = g''' + str(depth) + '''(x);
  der(x) = -a;
  annotation(experiment(StopTime = 1, Interval = 0.01));
end Chain;
'''


def test_a_call_with_several_outputs_runs_its_body_once(tmp_path):
    """A call of a function with several outputs is printed once per output
    (`_f<k>(args)[output]`), so g13's three outputs ran g12 three times, and
    so on down the chain: 3^13 runs of g0's Newton loop per evaluation
    (ReferenceAir's Inverse_sh_T ran for minutes before its first step).
    The module keeps each function's last call (the functions are pure):
    the chain runs once per level, the run ends in well under a second
    (it took minutes), and x(1) is causa simulate's (x' = -x^(1/3) from 8:
    x = (4 - 2 t / 3)^(3/2))."""
    src, mod = generate_text(tmp_path, "Chain", chain_of_functions(13))
    code = f"""import * as m from {json.dumps(mod.as_uri())};
const sim = m.simulate({{ t1: 1, interval: 0.01, rtol: 1e-10, atol: 1e-12 }});
console.log(JSON.stringify({{ x: sim.x[sim.x.length - 1][0], error: m.lastFunctionError }}));
"""
    r = subprocess.run(["node", "--input-type=module", "-e", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["error"] is None, got
    assert abs(got["x"] - (4 - 2 / 3) ** 1.5) <= 1e-8, got
    ref = native_rows(src, "--tolerance", "1e-10")
    assert abs(ref[1.0][-1]["x"] - got["x"]) <= 1e-8, (ref[1.0], got)


JUNCTION_CAPACITANCES = """
model Caps "Junction capacitances of 1e-12 F in an algebraic loop with a diode: der(v) of 1e6 V/s"
  parameter Real C1 = 1e-12;
  parameter Real C2 = 2e-12;
  parameter Real C3 = 1.5e-12;
  parameter Real Is = 1e-14;
  parameter Real Vt = 0.025;
  Real v1(start = 0.6, fixed = true);
  Real v2(start = 0.1, fixed = true);
  Real v3;
  Real i1, i2, i3, id;
equation
  v3 = v1 - v2;
  i1 = C1 * der(v1);
  i2 = C2 * der(v2);
  i3 = C3 * der(v3);
  id = Is * (exp(v3 / Vt) - 1);
  i1 + i3 = 1e-6 * sin(1000 * time) - id;
  i2 - i3 = id - v2 / 1e3;
end Caps;
"""


def test_a_loop_of_unlike_row_scales_is_solved_to_rounding(tmp_path):
    """The loop of der(v1), der(v2), der(v3) has rows of currents (1e-12
    times der(v)) beside the row der(v3) = der(v1) - der(v2) of 1e6 V/s:
    a full Newton step with the finite-difference Jacobian leaves more in
    the large row than the small ones had, the Euclidean residual rises,
    and the step was damped to nothing, so the loop was accepted far from
    its solution (the residual test is 1e-10 (1 + |v|) in any units): der(x)
    at one point differed by 140 % between evaluations (from the previous
    solutions of other points), and SDIRK4's stage Newton stalled on it
    (Spice3's Oscillator never finished). With the natural monotonicity
    test (the next Newton step smaller) the steps are taken: der(x) is
    the loop's solution to 1e-9 at every point, from any previous
    solution."""
    src, mod = generate_text(tmp_path, "Caps", JUNCTION_CAPACITANCES)
    rng = np.random.default_rng(3)
    points = [{"time": float(rng.uniform(0, 0.01)), "v2": float(rng.uniform(0.2, 0.8)), "v3": float(rng.uniform(0.2, 0.6))}
              for _ in range(20)]
    got = node(mod, f"""
const pts = {json.dumps(points)};
const u = m.inputStart();
const p = m.defaultParameters();
const at = (q) => m.rhs(q.time, m.STATES.map((n) => q[n]), u, p);
// Each point twice: after the previous point's solution, and after all of them.
const first = pts.map(at);
console.log(JSON.stringify({{ states: m.STATES, first, again: pts.map(at) }}));
""")
    # The loop is linear in the derivatives: C1 d1 + C3 d3 = s - id,
    # C2 d2 - C3 d3 = id - v2 / 1e3, d1 = d2 + d3 (native's --eval-rhs
    # takes the 1e-12 rows for a singular Jacobian).
    assert got["states"] == ["v2", "v3"]
    c1, c2, c3 = 1e-12, 2e-12, 1.5e-12
    for q, a, b in zip(points, got["first"], got["again"]):
        i_d = 1e-14 * (math.exp(q["v3"] / 0.025) - 1)
        want = np.linalg.solve([[c1, c1 + c3], [c2, -c3]],
                               [1e-6 * math.sin(1000 * q["time"]) - i_d, i_d - q["v2"] / 1e3])
        for w, x, y in zip(want, a, b):
            assert abs(x - w) <= 1e-9 * abs(w) and abs(y - w) <= 1e-9 * abs(w), (q, list(want), a, b)


OPAMP_SUBTRACTER = """
model OpAmpSub "An inverting subtracter (the MSL's OpAmps.Subtracter): a limited op-amp's gain of 15000 in its feedback loop"
  parameter Real V0 = 15000;
  parameter Real Vps = 15;
  parameter Real Vns = -15;
  parameter Real R1 = 1000;
  parameter Real R3 = 1000;
  Real v1 = 5 * sin(2 * 3.141592653589793 * 10 * time);
  Real vp = 2.5;
  Real vn, v_in, v_out, r1v, r3v, r3i, i1;
equation
  v_in = vp - vn;
  v_out = smooth(0, noEvent(if V0 * v_in > Vps then Vps else if V0 * v_in < Vns then Vns else V0 * v_in));
  r1v = v1 - vn;
  i1 = r1v / R1;
  r3v = v_out - vn;
  r3i = r3v / R3;
  i1 + r3i = 0;
end OpAmpSub;
"""


def test_the_damping_takes_steps_that_lower_the_residual(tmp_path):
    """The op-amp's loop at its first instant: Newton's full step crosses
    the limits (the output is 15000 times the input between them, flat
    beyond). With the natural monotonicity test in the damping (and for
    the steps with an earlier Jacobian), full steps that doubled the
    residual (0.015 to 0.03) were accepted because the next simplified
    step was the smaller one: Newton cycled between two points and gave
    up after 50 iterations (MSL's Subtracter failed at its start, residual
    30). The damping halves the step until the residual falls; the test
    decides only in the polishing steps, after convergence (b15d4a4).
    Every output point is the loop's solution (the linear region: v_out =
    V0 (vp - v1/2) / (1 + V0/2))."""
    src, mod = generate_text(tmp_path, "OpAmpSub", OPAMP_SUBTRACTER)
    got = node(mod, run_with_algebraics(0.2, 0.001, 1e-6, 1e-8) + """
console.log(JSON.stringify({ time: sim.time, v_out: z.map((zz) => zz[m.ALGEBRAICS.indexOf("v_out")]) }));
""")
    assert len(got["time"]) == 201
    v0 = 15000.0
    for t, v in zip(got["time"], got["v_out"]):
        want = v0 * (2.5 - 2.5 * math.sin(2 * math.pi * 10 * t)) / (1 + v0 / 2)
        assert abs(v - want) <= 1e-9 * max(1.0, abs(want)), (t, v, want)


CENTER_TAP = """
model CenterTap "Two ideal diodes (the MSL's IdealDiode) from a center-tapped source of two opposite sines feeding R"
  parameter Real Ron = 1e-5;
  parameter Real Goff = 1e-5;
  parameter Real R = 10;
  Real vs1, vs2, vp;
  Real s1(start = 0), s2(start = 0), v1, v2, i1, i2;
  Boolean off1(start = true), off2(start = true);
  Real x(start = 0, fixed = true) "the integral of vp";
equation
  vs1 = 100 * sin(2 * 3.141592653589793 * 50 * time);
  vs2 = -vs1;
  v1 = vs1 - vp; v2 = vs2 - vp;
  off1 = s1 < 0; off2 = s2 < 0;
  v1 = s1 * (if off1 then 1 else Ron); i1 = s1 * (if off1 then Goff else 1);
  v2 = s2 * (if off2 then 1 else Ron); i2 = s2 * (if off2 then Goff else 1);
  i1 + i2 = vp / R;
  der(x) = vp;
end CenterTap;
"""


def test_a_relation_leaving_its_held_side_is_a_crossing(tmp_path):
    """At t = 0 both sines are 0 and both diodes conduct (off = s < 0 is
    false at s = 0). Held so, the loop puts s2 at -2e-47 (rounding) at the
    first step's start; the crossing test took that step's start side from
    that value (negative, already the side of `s2 < 0` true), so s2's
    falling to -6e5 at its end (both diodes conducting, 1e6 A from one
    source into the other) was no crossing, and the page ran the whole
    0.1 s so (MSL's DiodeCenterTap2Pulse: 5e9 of range). The side a step
    starts on is the held relation's (MLS 8.5), as causa-sim's signs from
    the last event: diode 2 opens right after t = 0, as in causa simulate.
    At the page's settings (rtol 1e-6, the first step one interval),
    every output point has each diode's mode on its relation's side, one
    diode conducting and vp = |vs| - Ron i to 1e-6."""
    src, mod = generate_text(tmp_path, "CenterTap", CENTER_TAP)
    got = node(mod, run_with_algebraics(0.1, 2e-4, 1e-6, 1e-8) + """
console.log(JSON.stringify({ time: sim.time, events: sim.events, vp: col("vp"), s1: col("s1"), s2: col("s2"),
  i1: col("i1"), i2: col("i2"), off: sim.d.map((d) => [Number(d[m.DISCRETES.indexOf("off1")]), Number(d[m.DISCRETES.indexOf("off2")])]) }));
""")
    assert len(got["time"]) == 501
    assert 0 < got["events"][0] < 1e-12, got["events"][:3]
    for k, t in enumerate(got["time"]):
        vs = 100 * math.sin(2 * math.pi * 50 * t)
        for s, off in zip((got["s1"][k], got["s2"][k]), got["off"][k]):
            assert abs(s) < 1e-9 or off == (s < 0), (t, s, off)
        assert min(abs(got["i1"][k]), abs(got["i2"][k])) <= 1e-3 * (1 + abs(vs)), (t, got["i1"][k], got["i2"][k])
        assert got["vp"][k] == pytest.approx(abs(vs), rel=1e-5, abs=1e-3), (t, got["vp"][k], vs)


STAR_BRIDGE = """
model StarBridge "A three-phase bridge of ideal diodes (MSL's DiodeBridge2mPulse): a star source grounded through 1e7 ohm, a resistive load"
  parameter Real Ron = 1e-5;
  parameter Real Goff = 1e-5;
  parameter Real R0 = 1e7 "the star point's resistance to ground";
  parameter Real R = 20;
  parameter Real V = 100;
  parameter Real f = 50;
  constant Real pi = 3.141592653589793;
  Real vn "star point", va1, va2, va3, vp, vm;
  Real sp1(start = 0), sp2(start = 0), sp3(start = 0), sn1(start = 0), sn2(start = 0), sn3(start = 0);
  Real ip1, ip2, ip3, in1, in2, in3, i;
  Boolean offp1(start = true), offp2(start = true), offp3(start = true), offn1(start = true), offn2(start = true), offn3(start = true);
  Real x(start = 0, fixed = true) "the integral of the load voltage";
equation
  va1 = vn + V * sin(2 * pi * f * time);
  va2 = vn + V * sin(2 * pi * f * time - 2 * pi / 3);
  va3 = vn + V * sin(2 * pi * f * time - 4 * pi / 3);
  offp1 = sp1 < 0; offp2 = sp2 < 0; offp3 = sp3 < 0;
  offn1 = sn1 < 0; offn2 = sn2 < 0; offn3 = sn3 < 0;
  va1 - vp = sp1 * (if offp1 then 1 else Ron); ip1 = sp1 * (if offp1 then Goff else 1);
  va2 - vp = sp2 * (if offp2 then 1 else Ron); ip2 = sp2 * (if offp2 then Goff else 1);
  va3 - vp = sp3 * (if offp3 then 1 else Ron); ip3 = sp3 * (if offp3 then Goff else 1);
  vm - va1 = sn1 * (if offn1 then 1 else Ron); in1 = sn1 * (if offn1 then Goff else 1);
  vm - va2 = sn2 * (if offn2 then 1 else Ron); in2 = sn2 * (if offn2 then Goff else 1);
  vm - va3 = sn3 * (if offn3 then 1 else Ron); in3 = sn3 * (if offn3 then Goff else 1);
  ip1 + ip2 + ip3 = i;
  in1 + in2 + in3 = i;
  vp - vm = R * i;
  vn = R0 * ((ip1 - in1) + (ip2 - in2) + (ip3 - in3));
  der(x) = vp - vm;
end StarBridge;
"""


def test_loops_take_the_exact_jacobian(tmp_path):
    """The star point's equation reads 1e7 ohm times a sum of currents that
    is 0 in exact arithmetic. Forward differences of the loop read its
    rounding, 1e-14 A, as entries of 1e7 x 1e-14 / 1e-7 = 1 where
    the exact ones are 0, beside the off diodes' conductances of 1e-5:
    Newton stalled at a residual of 2e-5 and the page failed at its first
    steps ("did not converge", as MSL's DiodeBridge2mPulse with its 1e6-ohm
    MultiStarResistance). The Jacobian now comes from the block's tangents
    (context 1.12): the run ends, the load sees the bridge's line-to-line
    envelope max(va) - min(va) less the two conducting diodes' drop, the
    star point stays at 0 (to the rounding of 1e7 x 1e-14) and the
    diodes' modes agree with their relations at every output point."""
    src, mod = generate_text(tmp_path, "StarBridge", STAR_BRIDGE)
    got = node(mod, run_with_algebraics(0.1, 2e-4, 1e-6, 1e-8) + """
const names = ["vp", "vm", "vn", "i", "sp1", "sp2", "sp3", "sn1", "sn2", "sn3"];
console.log(JSON.stringify({ time: sim.time, events: sim.events.length, ...Object.fromEntries(names.map((n) => [n, col(n)])),
  off: sim.d.map((d) => ["offp1", "offp2", "offp3", "offn1", "offn2", "offn3"].map((n) => Number(d[m.DISCRETES.indexOf(n)]))) }));
""")
    assert len(got["time"]) == 501
    assert got["events"] >= 50
    for k, t in enumerate(got["time"]):
        w = 2 * math.pi * 50 * t
        vs = [100 * math.sin(w - 2 * math.pi * j / 3) for j in range(3)]
        envelope = max(vs) - min(vs)
        i = envelope / (20 + 2e-5)
        assert got["vp"][k] - got["vm"][k] == pytest.approx(envelope - 2e-5 * i, rel=1e-5, abs=1e-3), (t, got["vp"][k] - got["vm"][k], envelope)
        assert abs(got["vn"][k]) <= 1e-3, (t, got["vn"][k])
        for s, off in zip([got[n][k] for n in ["sp1", "sp2", "sp3", "sn1", "sn2", "sn3"]], got["off"][k]):
            assert abs(s) < 1e-6 or off == (s < 0), (t, s, off)


CURVED_CROSSING = """
model CurvedCrossing
  Real x(start = 0, fixed = true);
  Integer k(start = 0, fixed = true);
equation
  der(x) = 1;
  when time * time * time >= 0.027 then
    k = pre(k) + 1;
  end when;
end CurvedCrossing;
"""


def test_events_are_located_to_the_steps_resolution(tmp_path):
    """As causa-sim's `locate` (session 17): the trial points keep the
    step's time resolution from the bracket's ends and the bracket narrows
    until none is left, and a zero on the relation's new side ends it. So
    `time > 0` and `x > 0`, false at the start and true right after it,
    give a first event at a normal time within 1e-12 s of the start (a
    secant point from a crossing function exactly 0 at t = 0 was a
    subnormal time in causa-sim, 4.6e-313 s in an MSL thyristor bridge),
    and the pulse `time >= pre(tp) + 0.25` fires exactly at the output
    points 0.25, 0.5, 0.75 (bracketed to a fixed 1e-13 max(|t|, 1), its
    events were anywhere within that after them; LogicalSample's clock
    ticks one double apart from native's)."""
    src = FIXTURES.parent / "sim" / "start-crossing.mo"
    _, mod = generate_text(tmp_path, "StartCrossing", src.read_text())
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.05, rtol: 1e-6, atol: 1e-8 });
console.log(JSON.stringify({ events: sim.events, time: sim.time, d: sim.d.map((d) => d.map(Number)), names: m.DISCRETES }));
""")
    events = got["events"]
    # causa simulate's: the two crossings right after the start, the
    # pulses, and the pulse at the stop time.
    r = causa("simulate", str(src), "--interval", "0.05", "-o", str(tmp_path / "native.json"))
    assert r.returncode == 0, r.stderr
    native = json.loads((tmp_path / "native.json").read_text())["events"]
    assert len(events) == len(native) == 6, (events, native)
    assert all(2.2250738585072014e-308 <= e <= 1e-12 for e in events[:2]), events
    assert events[2:] == native[2:] == [0.25, 0.5, 0.75, 1.0], (events, native)
    k = got["names"].index("k")
    ref = native_rows(src, "--interval", "0.05")
    for t, d in zip(got["time"], got["d"]):
        assert any(r["k"] == d[k] for r in ref[round(t, 9)]), (t, d, ref[round(t, 9)])


def test_a_curved_crossing_is_located_to_the_double(tmp_path):
    """time^3 reaches 0.027 near 0.3, along a curve (no secant point
    lands on the root): narrowed until the step resolves no point between
    its ends, the bracket ends at the first double where the relation
    `>=` has changed, in the page as in causa simulate (the same time to
    the bit); narrowed to 1e-13 the page's event was anywhere within that
    after the root."""
    src, mod = generate_text(tmp_path, "CurvedCrossing", CURVED_CROSSING)
    got = node(mod, """
const sim = m.simulate({ t1: 1, interval: 0.1, rtol: 1e-8, atol: 1e-10 });
console.log(JSON.stringify({ events: sim.events }));
""")
    r = causa("simulate", str(src), "--interval", "0.1", "-o", str(tmp_path / "native.json"))
    assert r.returncode == 0, r.stderr
    native = json.loads((tmp_path / "native.json").read_text())["events"]
    assert len(got["events"]) == len(native) == 1, (got, native)
    assert got["events"][0] == native[0], (got, native)
    t, before = native[0], math.nextafter(native[0], 0.0)
    assert t * t * t >= 0.027 and before * before * before < 0.027, native


def test_experiment_annotation_is_exported(tmp_path):
    """The module exports the experiment annotation (MLS 18.4) as
    EXPERIMENT, null where the annotation says nothing: Tables.mo has
    StopTime 4, Interval 0.01, Tolerance 1e-10 and no StartTime; PVTOL.mo
    has no annotation. (The breadth simulates a stateless model's module at
    its tolerance. The html page includes the module; its own first-run
    settings are RUN_DEFAULTS: test_html loads the pages.)"""
    mod = generate(tmp_path / "t", "Tables.mo", "js", model="Tables") / "Tables.js"
    got = node(mod, "console.log(JSON.stringify(m.EXPERIMENT));")
    assert got == {"t0": None, "t1": 4, "interval": 0.01, "tolerance": 1e-10}
    mod = generate(tmp_path / "p", "PVTOL.mo", "js") / "PVTOL.js"
    got = node(mod, "console.log(JSON.stringify(m.EXPERIMENT));")
    assert got == {"t0": None, "t1": None, "interval": None, "tolerance": None}


def test_a_delay_does_not_interpolate_across_an_event_instant(tmp_path):
    """DelayedLag.mo: z = delay(y, 0.3) of a lag y that starts rising at
    the time event 0.5 s at 1e6/s (its value continuous there, its
    derivative not). Exactly z = 0 before 0.8 s and 1 - exp(-(t - 0.8)/1e-6)
    after. The history holds the event instant twice (both sides), so the
    cubic that reads it takes no point across it: before, the module's
    z swung to -5.4e4 within [0.76, 0.8) (the cubic through the long
    quiet steps and the first rising point); now it is 0 there, as causa
    simulate's."""
    mod = generate(tmp_path, "DelayedLag.mo", "js") / "DelayedLag.js"
    got = node(mod, run_with_algebraics(1, 0.001, 1e-6, 1e-8) + """
console.log(JSON.stringify({ time: sim.time, z: col("z") }));
""")
    t = np.array(got["time"])
    z = np.array(got["z"])
    quiet = t < 0.8 - 1e-9
    assert np.max(np.abs(z[quiet])) <= 1e-9, np.max(np.abs(z[quiet]))
    late = t > 0.81
    assert np.max(np.abs(z[late] - 1.0)) <= 1e-6
    ref = simulate_rows("DelayedLag", tolerance="1e-6")
    diffs = [min(abs(zk - r["z"]) for r in ref[round(tk, 9)]) for tk, zk in zip(got["time"], got["z"])
             if round(tk, 9) in ref]
    assert len(diffs) > 900
    assert max(diffs) <= 1e-3, max(diffs)


def test_a_when_condition_reads_the_discrete_another_when_assigns(tmp_path):
    """The sim fixture when-condition-after-when (MLS 8.6: at an event all
    equations hold at once; 8.3.5: a `when` that is not activated keeps its
    targets at their pre values): at t = 1 the sample sets d = 1, so c =
    1 - 2 d = -1 at the instant and `when c > 0` never fires (n = 0, as
    causa simulate, which orders the `when`s by data flow). The event
    update's steps fired it from d's old value (c = 1) and kept n = 1 when
    the next step no longer fired it."""
    src = FIXTURES.parent / "sim" / "when-condition-after-when.mo"
    out = tmp_path / "js"
    r = causa("codegen", str(src), "--target", "js", "-o", str(out))
    assert r.returncode == 0, r.stderr
    got = node(out / "WhenConditionAfterWhen.js", """
const sim = m.simulate({ t1: 3, interval: 0.1, rtol: 1e-10, atol: 1e-12 });
console.log(JSON.stringify({ discretes: m.DISCRETES, time: sim.time, d: sim.d.map((d) => d.map(Number)) }));
""")
    n = got["discretes"].index("n")
    d = got["discretes"].index("d")
    assert all(row[n] == 0 for row in got["d"]), got["d"]
    assert [row[d] for t, row in zip(got["time"], got["d"]) if t > 1.05] == [1.0] * sum(t > 1.05 for t in got["time"])
    ref = native_rows(src, "--stop", "3", "--interval", "0.1")
    assert all(row["n"] == 0 for rows in ref.values() for row in rows)
