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

from conftest import FIXTURES, causa, generate, max_relative_error, native_rhs, random_points

pytestmark = pytest.mark.skipif(shutil.which("node") is None, reason="no node on PATH")
STATES = ["x", "z", "theta", "vx", "vz", "omega"]


def node(module, script):
    """Runs `script` (an ES module body with the generated module imported
    as `m`) and returns its JSON output."""
    code = f"import * as m from {json.dumps(module.as_uri())};\n{script}"
    r = subprocess.run(["node", "--input-type=module", "-e", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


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


def test_js_refuses_algebraic_loops(tmp_path):
    r = causa("codegen", str(FIXTURES / "AlgebraicLoop.mo"), "--target", "js", "-o", str(tmp_path))
    assert r.returncode == 1 and "error[EC002]" in r.stderr, r.stderr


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
