"""embedded-c: gcc -std=c99 -Wall -Wextra -Werror compiles the generated
header and source; harnesses evaluate the right-hand side at random
points (with the discretes) equal to causa's native evaluation, and run
the caller-owned simulation state (M_init, M_step_rk4/M_step_euler with
events, discretes and sample) against `causa simulate` and closed forms
(issue 7)."""

import json
import math
import re
import shutil
import subprocess

import numpy as np
import pytest

from conftest import (FIXTURES, ROOT, causa, generate, max_relative_error, native_rhs, native_series, random_points,
                      simulate_rows)

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1"]
STATES = ["x", "z", "theta", "vx", "vz", "omega"]

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")


def compile_c(out, ident, main_source, exe_name):
    """Writes main_source beside the generated files of `ident` and
    compiles both with CFLAGS; returns the executable."""
    (out / f"{exe_name}.c").write_text(main_source.replace("MODEL", ident))
    exe = out / exe_name
    r = subprocess.run(["gcc", *CFLAGS, "-I", str(out), str(out / f"{ident}.c"), str(out / f"{exe_name}.c"),
                        "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return exe


# Reads points (t, x[NX], u[NU], p[NP], d[ND]) from stdin; prints the
# status of M_rhs and xdot for each.
RHS_HARNESS = r"""
#include <stdio.h>
#include "MODEL.h"

int main(void)
{
    double t, x[MODEL_NX + 1], u[MODEL_NU + 1], p[MODEL_NP + 1], d[MODEL_ND + 1], xdot[MODEL_NX + 1];
    int i;
    while (scanf("%lf", &t) == 1) {
        for (i = 0; i < MODEL_NX; ++i) if (scanf("%lf", &x[i]) != 1) return 2;
        for (i = 0; i < MODEL_NU; ++i) if (scanf("%lf", &u[i]) != 1) return 2;
        for (i = 0; i < MODEL_NP; ++i) if (scanf("%lf", &p[i]) != 1) return 2;
        for (i = 0; i < MODEL_ND; ++i) if (scanf("%lf", &d[i]) != 1) return 2;
        printf("%d", MODEL_rhs(t, x, u, p, MODEL_ND > 0 ? d : 0, xdot));
        for (i = 0; i < MODEL_NX; ++i) printf(" %.17g", xdot[i]);
        printf("\n");
    }
    return 0;
}
"""

# argv: method (rk4/euler), h, stop, dt[, inputs]. M_init, the inputs
# set (held), then steps of at most h to every output point k dt; prints
# the header (names) and a row per output point (after the event
# iteration at an event there), then the number of steps that ended at an
# event.
SIM_HARNESS = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "MODEL.h"

int main(int argc, char **argv)
{
    MODEL_state s;
    double h, stop, dt;
    int k, n, i, status, events = 0;
    if (argc < 5) return 2;
    h = atof(argv[2]);
    stop = atof(argv[3]);
    dt = atof(argv[4]);
    status = MODEL_init(&s, 0.0, 0);
    if (status & (MODEL_ASSERT | MODEL_TERMINATE)) {
        fprintf(stderr, "init: %s\n", s.message);
        return 3;
    }
    for (i = 0; i < MODEL_NU && 5 + i < argc; ++i) s.v[MODEL_VR_U + i] = atof(argv[5 + i]);
    printf("time");
    for (i = 0; i < MODEL_NX; ++i) printf(",%s", MODEL_STATE_NAMES[i]);
    for (i = 0; i < MODEL_NZ; ++i) printf(",%s", MODEL_ALGEBRAIC_NAMES[i]);
    for (i = 0; i < MODEL_ND; ++i) printf(",%s", MODEL_DISCRETE_NAMES[i]);
    printf("\n");
    n = (int)floor(stop / dt + 0.5);
    for (k = 0; k <= n; ++k) {
        const double tk = k == n ? stop : k * dt;
        while (s.v[MODEL_VR_TIME] < tk - 1e-12 * fmax(1.0, fabs(tk))) {
            const double step = fmin(h, tk - s.v[MODEL_VR_TIME]);
            status = argv[1][0] == 'r' ? MODEL_step_rk4(&s, step) : MODEL_step_euler(&s, step);
            if (status & (MODEL_ASSERT | MODEL_TERMINATE)) {
                fprintf(stderr, "t = %g: %s\n", s.v[MODEL_VR_TIME], s.message);
                return 4;
            }
            if (status & MODEL_EVENT) ++events;
        }
        printf("%.17g", s.v[MODEL_VR_TIME]);
        for (i = 0; i < MODEL_NX; ++i) printf(",%.17g", s.v[MODEL_VR_X + i]);
        for (i = 0; i < MODEL_NZ; ++i) printf(",%.17g", s.v[MODEL_VR_Z + i]);
        for (i = 0; i < MODEL_ND; ++i) printf(",%.17g", s.v[MODEL_VR_D + i]);
        printf("\n");
    }
    printf("events %d\n", events);
    return 0;
}
"""


def sim_program(tmp_path, name, text):
    """The embedded-c code of the model `name` (source `text`), compiled
    with the simulation harness."""
    src = tmp_path / f"{name}.mo"
    src.write_text(text)
    out = tmp_path / "c"
    r = causa("codegen", str(src), "--target", "embedded-c", "-o", str(out))
    assert r.returncode == 0, r.stderr
    return compile_c(out, name, SIM_HARNESS, "sim")


def c_simulate(exe, h, stop, dt, method="rk4", inputs=()):
    """The SIM_HARNESS result: ({name: [values]} with "time", events)."""
    r = subprocess.run([str(exe), method, repr(h), repr(stop), repr(dt), *map(repr, inputs)], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    names = lines[0].split(",")
    rows = [[float(v) for v in line.split(",")] for line in lines[1:-1]]
    return {n: [row[i] for row in rows] for i, n in enumerate(names)}, int(lines[-1].split()[1])


def deviation(result, ref, names):
    """Per name, max over the result's output points of |value - native|
    (the nearer of the native rows at that time), and the points compared."""
    worst = dict.fromkeys(names, 0.0)
    compared = 0
    for k, t in enumerate(result["time"]):
        rows = ref.get(round(t, 9))
        if not rows:
            continue
        compared += 1
        got = [result[n][k] for n in names]
        best = min(rows, key=lambda row: max(abs(g - w) for g, w in zip(got, row)))
        for n, g, w in zip(names, got, best):
            worst[n] = max(worst[n], abs(g - w))
    return worst, compared


def step_study(exe, fixture, names, h, stop, dt, floor=1e-8, model=None):
    """RK4 at h and h/1.7 against `causa simulate --tolerance 1e-10`: the
    error at h is bounded by the step-size study, |c(h) - exact| ~ r^4 /
    (r^4 - 1) |c(h) - c(h/r)| = 1.14 |c(h) - c(h/r)| for a 4th-order
    method and r = 1.7 (2x that, plus `floor` for the reference's own
    error at rtol 1e-10, is asserted), and the smaller step does not
    increase it. The ratio is not 2 so that the step shortened to end at
    an event differs between the two runs. Returns (error at h, |c(h) -
    c(h/r)|, events, c(h)) per name."""
    c1, ev1 = c_simulate(exe, h, stop, dt)
    c2, ev2 = c_simulate(exe, h / 1.7, stop, dt)
    assert ev1 == ev2 and len(c1["time"]) == len(c2["time"])
    ref = native_series(fixture, names, model=model)
    err1, compared = deviation(c1, ref, names)
    err2, _ = deviation(c2, ref, names)
    assert compared >= 0.9 * len(c1["time"]), (compared, len(c1["time"]))
    diff = {n: max(abs(a - b) for a, b in zip(c1[n], c2[n])) for n in names}
    for n in names:
        scale = max(1.0, max(abs(v) for v in c1[n]))
        assert err1[n] <= 2.0 * diff[n] + floor * scale, (n, err1[n], diff[n])
        assert err2[n] <= err1[n] + floor * scale, (n, err2[n], err1[n])
    print(f"{fixture}: RK4 h = {h}: max |c - native| {max(err1.values()):.2e}, "
          f"|c(h) - c(h/1.7)| {max(diff.values()):.2e}, {ev1} events")
    return err1, diff, ev1, c1


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    root = tmp_path_factory.mktemp("embedded_c")
    out = generate(root, "PVTOL.mo", "embedded-c")
    assert sorted(p.name for p in out.iterdir()) == ["PVTOL.c", "PVTOL.h"]
    return root, compile_c(out, "PVTOL", RHS_HARNESS, "rhs"), compile_c(out, "PVTOL", SIM_HARNESS, "sim")


def test_rhs_equals_native_at_random_points(harness):
    root, exe, _ = harness
    points = random_points(np.random.default_rng(2024))
    states, native = native_rhs(root, "PVTOL.mo", points)
    assert states == STATES
    text = "\n".join(" ".join(repr(pt[k]) for k in ["time", *STATES, "T", "M", "m", "J", "g"]) for pt in points)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    rows = [line.split() for line in r.stdout.splitlines()]
    assert all(row[0] == "0" for row in rows)
    err = max_relative_error([[float(v) for v in row[1:]] for row in rows], native)
    print(f"embedded-c vs native over 5 random points: max relative error {err:.3e}")
    assert err <= 1e-12


def test_fixed_step_hover_and_climb(harness):
    """The inputs set in the state are held over the steps: hover trim
    stays at z = 0; 10 % over-thrust climbs as z(t) = 0.05 g t^2, which
    RK4 integrates exactly (a quadratic) and forward Euler lags by 0.05 g
    h t."""
    _, _, exe = harness
    m, g, h = 2.496, 9.80665, 0.01
    for method in ["rk4", "euler"]:
        for thrust, gain in [(m * g, 0.0), (1.1 * m * g, 0.1)]:
            c, events = c_simulate(exe, h, 2.0, 0.5, method, inputs=(thrust, 0.0))
            assert events == 0 and c["time"][-1] == pytest.approx(2.0, abs=1e-12)
            for t, z in zip(c["time"], c["z"]):
                expect = 0.5 * gain * g * t * t - (0.5 * gain * g * h * t if method == "euler" else 0.0)
                assert abs(z - expect) <= 1e-9 * max(1.0, abs(expect)), (method, thrust, t, z, expect)


def test_header_compiles_alone_and_refusals(tmp_path):
    out = generate(tmp_path, "PVTOL.mo", "embedded-c")
    (tmp_path / "only.c").write_text('#include "PVTOL.h"\nint main(void) { PVTOL_state s; (void)s; '
                                     'return PVTOL_NX == 6 && PVTOL_ND == 0 ? 0 : 1; }\n')
    r = subprocess.run(["gcc", *CFLAGS, "-I", str(out), "-o", str(tmp_path / "only"), str(tmp_path / "only.c")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    # `delay` (a history of past values) is not expressed (the js target
    # has it; compiled functions are since session 20): refused naming
    # it, nothing written.
    r = causa("codegen", str(FIXTURES.parent / "sim" / "delay-sine.mo"), "--target", "embedded-c",
              "-o", str(tmp_path / "x"))
    assert r.returncode == 1 and "error[EC001]" in r.stderr and "`delay`" in r.stderr, r.stderr
    assert not (tmp_path / "x").exists()


INIT_HARNESS = r"""
#include <stdio.h>
#include "MODEL.h"

int main(void)
{
    MODEL_state s;
    int k;
    if (MODEL_init(&s, 0.0, 0)) {
        printf("error %s\n", s.message);
        return 1;
    }
    printf("%.17g %.17g\n", s.v[MODEL_VR_X], s.v[MODEL_VR_X + 1]);
    for (k = 0; k < 1000; ++k) MODEL_step_rk4(&s, 0.001);
    printf("%.17g %.17g %.17g\n", s.v[MODEL_VR_TIME], s.v[MODEL_VR_X], s.v[MODEL_VR_X + 1]);
    /* Another start value of the fixed y: reset, change, initialize. */
    MODEL_reset(&s, 0.0);
    s.v[MODEL_VR_X + 1] = 3.0;
    if (MODEL_initialize(&s)) return 1;
    printf("%.17g %.17g\n", s.v[MODEL_VR_X], s.v[MODEL_VR_X + 1]);
    return 0;
}
"""


def test_initial_equations_are_solved(tmp_path):
    """M_init solves der(x) = 0 for x (not fixed): x0 = a y0 / k = 0.5;
    RK4 from there follows the closed form. After M_reset a changed start
    value of the fixed y is kept and x0 follows it."""
    out = generate(tmp_path, "InitialSteady.mo", "embedded-c")
    exe = compile_c(out, "InitialSteady", INIT_HARNESS, "init")
    r = subprocess.run([str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    first, last, again = [list(map(float, line.split())) for line in r.stdout.strip().splitlines()]
    assert first == [pytest.approx(0.5, abs=1e-13), 1.0]
    t, x, y = last
    assert t == pytest.approx(1.0, abs=1e-12)
    assert x == pytest.approx(math.exp(-1) - 0.5 * math.exp(-2), rel=1e-10)
    assert y == pytest.approx(math.exp(-1), rel=1e-10)
    assert again == [pytest.approx(1.5, abs=1e-12), 3.0]


def test_bouncing_ball_events_are_located(tmp_path):
    """Zero crossings in fixed-step C: the bounces of h < 0 end the steps
    at the closed-form times, where reinit sets v = -e pre(v): the state
    at the stop time is the closed form's."""
    out = generate(tmp_path, "BouncingBall.mo", "embedded-c")
    exe = compile_c(out, "BouncingBall", SIM_HARNESS, "sim")
    # Two bounces; after each, h < 0 becomes false again as soon as h is
    # above zero (the step after the bounce ends there too): 4 events.
    c, events = c_simulate(exe, 0.001, 1.5, 0.5)
    assert events == 4
    g, e = 9.81, 0.8
    t1 = math.sqrt(2 / g)
    v1 = e * g * t1
    t2 = t1 + 2 * v1 / g
    t, h, v = c["time"][-1], c["h"][-1], c["v"][-1]
    assert t == pytest.approx(1.5, abs=1e-12)
    # Each bounce is located where the indicator shifted by its 1e-10
    # hysteresis crosses (h = -1e-10, about 3e-11 s late): v is off by
    # about g 3e-11 per bounce, RK4 is exact on the parabolas.
    assert h == pytest.approx(e * v1 * (1.5 - t2) - 0.5 * g * (1.5 - t2) ** 2, abs=1e-9)
    assert v == pytest.approx(e * v1 - g * (1.5 - t2), abs=1e-9)


LOCATE_HARNESS = r"""
#include <stdio.h>
#include "MODEL.h"

/* RK4 steps of 1 ms to t = 2.5; prints (t, h, v, bounces, vImpact) after
   every step that ended at an event where bounces changed. */
int main(void)
{
    MODEL_state s;
    int status;
    double before;
    if (MODEL_init(&s, 0.0, 0)) return 1;
    while (s.v[MODEL_VR_TIME] < 2.5 - 1e-12) {
        const double t = s.v[MODEL_VR_TIME];
        before = s.v[MODEL_VR_D];
        status = MODEL_step_rk4(&s, t + 0.001 > 2.5 ? 2.5 - t : 0.001);
        if (status & (MODEL_TERMINATE | MODEL_ASSERT)) return 3;
        if ((status & MODEL_EVENT) && s.v[MODEL_VR_D] != before)
            printf("%.17g %.17g %.17g %.17g %.17g\n", s.v[MODEL_VR_TIME], s.v[MODEL_VR_X], s.v[MODEL_VR_X + 1],
                   s.v[MODEL_VR_D], s.v[MODEL_VR_D + 1]);
    }
    return 0;
}
"""


def test_bouncing_ball_with_a_counter(tmp_path):
    """BouncingCounter: the `when h < 0` reinits v and assigns the
    discretes bounces = pre(bounces) + 1 and vImpact = -pre(v) at each
    located bounce (closed-form times and speeds, 1e-9), and the whole
    run matches `causa simulate` within the RK4 step-size study."""
    out = generate(tmp_path, "BouncingCounter.mo", "embedded-c")
    text = (out / "BouncingCounter.h").read_text()
    assert "#define BouncingCounter_ND 2" in text and "#define BouncingCounter_NE 1" in text
    exe = compile_c(out, "BouncingCounter", LOCATE_HARNESS, "locate")
    r = subprocess.run([str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [list(map(float, line.split())) for line in r.stdout.strip().splitlines()]
    g, e = 9.81, 0.8
    t1 = math.sqrt(2 / g)
    times = [t1 * (1 + 2 * sum(e**j for j in range(1, k))) for k in range(1, 5)]
    assert len(rows) == 4
    for k, (t, h, v, bounces, v_impact) in enumerate(rows):
        speed = e**k * g * t1
        assert t == pytest.approx(times[k], abs=1e-9)
        assert abs(h) <= 1e-9 and v == pytest.approx(e * speed, rel=1e-9)
        assert bounces == k + 1 and v_impact == pytest.approx(speed, rel=1e-9)
    sim = compile_c(out, "BouncingCounter", SIM_HARNESS, "sim")
    err, _, events, c = step_study(sim, "BouncingCounter", ["h", "v", "bounces", "vImpact"], 0.01, 2.5, 0.01)
    assert events == 8 and c["bounces"][-1] == 4
    # The trajectories are quadratics, which RK4 integrates exactly: what
    # is left is the event location (the indicator's 1e-10 hysteresis).
    assert max(err.values()) <= 1e-8


def test_discrete_equation_and_when_counter(tmp_path):
    """Thermostat: `heating` is a discrete equation with hysteresis through
    pre(heating), settled by the event iteration at each located crossing
    of Ton and Toff; `starts` = pre(starts) + 1 counts the switch-ons in
    `when heating`. RK4 reproduces `causa simulate` within its step-size
    study, the discretes exactly."""
    out = generate(tmp_path, "Thermostat.mo", "embedded-c")
    exe = compile_c(out, "Thermostat", SIM_HARNESS, "sim")
    err, diff, events, c = step_study(exe, "Thermostat", ["T", "P", "heating", "starts"], 0.05, 10.0, 0.05)
    assert err["heating"] == 0.0 and err["starts"] == 0.0
    assert c["starts"][0] == 0 and c["heating"][0] == 0.0 and c["starts"][-1] >= 3
    assert events >= 2 * c["starts"][-1] - 1
    assert 0.0 < diff["T"] <= 1e-6


def test_sampled_controller(tmp_path):
    """SampledPI: sample(0, Ts) is a time event every step lands on
    exactly (k Ts, k = 0 included); the `when` updates the Real, Integer
    and Boolean discretes once per instant from pre(I); y follows the
    closed form of the sampled-data loop and `causa simulate` within the
    RK4 step-size study, even with steps that do not divide Ts."""
    from test_fmi import sampled_pi_closed_form

    out = generate(tmp_path, "SampledPI.mo", "embedded-c")
    exe = compile_c(out, "SampledPI", SIM_HARNESS, "sim")
    names = ["y", "e", "I", "u", "n", "saturated"]
    for h, dt in [(0.01, 0.01), (0.007, 0.05)]:
        err, diff, events, c = step_study(exe, "SampledPI", names, h, 3.0, dt)
        assert events == 30  # the instants after the start's (k = 0, in M_init)
        assert err["n"] == 0.0 and err["saturated"] == 0.0
        closed = sampled_pi_closed_form(c["time"])
        worst = max(abs(y - row[0]) for y, row in zip(c["y"], closed))
        assert worst <= 2.0 * diff["y"] + 1e-12, (worst, diff["y"])
        for k in range(len(c["time"])):
            y, u, i, n, sat = closed[k]
            assert c["n"][k] == n and c["saturated"][k] == float(sat)
            assert abs(c["u"][k] - u) <= 1e-9 and abs(c["I"][k] - i) <= 1e-9
    assert c["n"][-1] == 31


def test_pre_of_an_algebraic(tmp_path):
    """SampledHold: vs = pre(v) of the algebraic v = 2 x is its value
    before the event (MLS 3.7.5), xs samples x and n counts the instants
    from k = 0; RK4 is exact here (der(x) = 1, der(y) = xs held)."""
    out = generate(tmp_path, "SampledHold.mo", "embedded-c")
    exe = compile_c(out, "SampledHold", SIM_HARNESS, "sim")
    c, events = c_simulate(exe, 0.01, 1.0, 0.025)
    assert events == 10
    for t, x, v, xs, n, vs in zip(c["time"], c["x"], c["v"], c["xs"], c["n"], c["vs"]):
        k = math.floor(t / 0.1 + 1e-9)
        assert x == pytest.approx(t, abs=1e-12) and v == pytest.approx(2 * t, abs=1e-12)
        assert n == k + 1 and xs == pytest.approx(0.1 * k, abs=1e-12) and vs == pytest.approx(0.2 * k, abs=1e-12)


def test_sample_trigger_and_held_relation(tmp_path):
    """SampledPWM (ChopperBuckBoost_DutyCycle's events): the Boolean
    `sampleTrigger = sample(0, 1/f)` is true at its instants only (MLS
    16.5.1, 3.7.5; false at every output point, as in `causa simulate`),
    and the relation `saw < duty` that switches the inductor's voltage
    holds its value from the last event within a step (MLS 8.5): RK4 keeps
    its 4th order across the located switches (the error at h / 4 is
    below 1/64 of the one at h, where evaluating the relation at every
    stage left an error of order h times the jump, 8.9e-2 at h = 1e-3)."""
    out = generate(tmp_path, "SampledPWM.mo", "embedded-c")
    exe = compile_c(out, "SampledPWM", SIM_HARNESS, "sim")
    names = ["iL", "vC", "sampleTrigger", "duty", "n", "fire"]
    err, diff, events, c = step_study(exe, "SampledPWM", names, 1e-3, 0.5, 1e-3)
    assert events == 50  # 25 sample instants after the start's, 25 switch-offs
    for n in ["sampleTrigger", "duty", "n", "fire"]:
        assert err[n] == 0.0, (n, err[n])
    assert not any(c["sampleTrigger"]) and c["n"][-1] == 26
    fine, _ = c_simulate(exe, 2.5e-4, 0.5, 1e-3)
    ref = native_series("SampledPWM", ["iL", "vC"])
    err_fine, _ = deviation(fine, ref, ["iL", "vC"])
    assert err["iL"] <= 1e-4 and err_fine["iL"] <= err["iL"] / 64, (err["iL"], err_fine["iL"])
    assert err_fine["vC"] <= err["vC"] / 64, (err["vC"], err_fine["vC"])


def test_rhs_with_discretes_equals_native_at_random_points(tmp_path):
    """M_rhs reads the discretes d: Thermostat's der(T) depends on the
    Boolean heating (P = if heating then q else 0), SampledPI's der(y) on
    the held Real u; at random states, parameters and discretes it equals
    `causa codegen --eval-rhs` given the same discretes."""
    rng = np.random.default_rng(12)
    cases = {
        "Thermostat": (["T"], ["Tenv", "a", "q", "Ton", "Toff"], ["heating", "starts"]),
        "SampledPI": (["y"], ["Ts", "Kp", "Ki", "r", "umax"], ["e", "I", "u", "saturated", "n"]),
    }
    for fixture, (states, params, discretes) in cases.items():
        out = generate(tmp_path / fixture, f"{fixture}.mo", "embedded-c")
        header = (out / f"{fixture}.h").read_text()
        exe = compile_c(out, fixture, RHS_HARNESS, "rhs")
        c_names = json.loads(subprocess.run(
            [str(compile_c(out, fixture, NAMES_HARNESS, "names"))], capture_output=True, text=True,
            check=True).stdout)
        assert c_names == {"states": states, "parameters": params, "discretes": discretes}, header
        points = []
        for k in range(6):
            pt = {"time": float(rng.uniform(0, 10))}
            for n in states + params:
                pt[n] = float(rng.uniform(0.5, 25.0))
            for n in discretes:
                pt[n] = float(k % 2) if n in ("heating", "saturated") else float(rng.uniform(-3, 3))
            points.append(pt)
        names, native = native_rhs(tmp_path / fixture, f"{fixture}.mo", points)
        assert names == states
        text = "\n".join(" ".join(repr(pt[k]) for k in ["time", *states, *params, *discretes]) for pt in points)
        r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
        rows = [line.split() for line in r.stdout.splitlines()]
        assert all(row[0] == "0" for row in rows)
        c = [[float(v) for v in row[1:]] for row in rows]
        err = max_relative_error(c, native)
        print(f"{fixture}: M_rhs vs --eval-rhs with the discretes over {len(points)} points: {err:.2e}")
        assert err <= 1e-14


NAMES_HARNESS = r"""
#include <stdio.h>
#include "MODEL.h"

static void list(const char *key, const char *const *names, int last)
{
    int i;
    printf("\"%s\": [", key);
    for (i = 0; names[i]; ++i) printf("%s\"%s\"", i ? ", " : "", names[i]);
    printf("]%s", last ? "}\n" : ", ");
}

int main(void)
{
    printf("{");
    list("states", MODEL_STATE_NAMES, 0);
    list("parameters", MODEL_PARAMETER_NAMES, 0);
    list("discretes", MODEL_DISCRETE_NAMES, 1);
    return 0;
}
"""


def test_readme_example_compiles_and_runs(tmp_path):
    """The usage example of the README's code generation section (the C
    block that includes SampledPI.h) compiles against the generated
    SampledPI and prints what its comment says: n = 31 instants in 3 s."""
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```c\n(.*?)```", readme, re.S)
    (example,) = [b for b in blocks if '#include "SampledPI.h"' in b]
    out = generate(tmp_path, "SampledPI.mo", "embedded-c")
    exe = compile_c(out, "SampledPI", example, "example")
    r = subprocess.run([str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    last = r.stdout.strip().splitlines()[-1].split()
    assert last[0] == "t=3" and last[2] == "n=31", r.stdout


LOOP_HARNESS = r"""
#include <stdio.h>
#include "MODEL.h"

/* Reads (t, x, k) lines; prints the status of M_rhs and M_algebraics,
   der(x) and y. */
int main(void)
{
    double t, x[MODEL_NX], u[1], p[MODEL_NP], xdot[MODEL_NX], z[MODEL_NZ];
    while (scanf("%lf %lf %lf", &t, &x[0], &p[0]) == 3) {
        const int s = MODEL_rhs(t, x, u, p, 0, xdot);
        const int s2 = MODEL_algebraics(t, x, u, p, 0, z);
        printf("%d %d %.17g %.17g\n", s, s2, xdot[0], z[0]);
    }
    return 0;
}
"""


def test_algebraic_loop_is_solved_by_newton(tmp_path):
    """An algebraic loop in C (issue 4/7): y + y^3 = x is solved by
    Newton's method on stack arrays: at x = y + y^3 for random y the C code
    gives y and der(x) = -k y to 1e-12; where the loop has no finite
    solution (x = NaN) M_rhs and M_algebraics return 1."""
    out = generate(tmp_path, "AlgebraicLoop.mo", "embedded-c")
    exe = compile_c(out, "AlgebraicLoop", LOOP_HARNESS, "loop")
    rng = np.random.default_rng(7)
    ys = rng.uniform(-5.0, 5.0, 5)
    ks = rng.uniform(0.5, 2.0, 5)
    text = "".join(f"0 {float(y + y**3)!r} {float(k)!r}\n" for y, k in zip(ys, ks)) + "0 nan 1\n"
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    rows = [line.split() for line in r.stdout.strip().splitlines()]
    assert len(rows) == 6
    for (s, s2, xdot, y), y_true, k in zip(rows, ys, ks):
        assert (s, s2) == ("0", "0")
        assert float(y) == pytest.approx(y_true, rel=1e-12, abs=1e-12)
        assert float(xdot) == pytest.approx(-k * y_true, rel=1e-12, abs=1e-12)
    assert rows[5][:2] == ["1", "1"]
    # The native reference (`--eval-rhs`) solves the Solver IR's residual
    # form for der(x): the same values.
    points = [{"time": 0.0, "x": float(y + y**3), "k": float(k)} for y, k in zip(ys, ks)]
    states, native = native_rhs(tmp_path, "AlgebraicLoop.mo", points)
    assert states == ["x"]
    assert max_relative_error([[float(row[2])] for row in rows[:5]], native) <= 1e-12


RESIDUAL_HARNESS = r"""
#include <stdio.h>
#include "MODEL.h"

/* Reads x, xdot, y; prints F(0, x, xdot, y) (M_NX + M_NR rows). */
int main(void)
{
    double x[MODEL_NX], xdot[MODEL_NX], y[MODEL_NR], u[1], p[MODEL_NP];
    double r[MODEL_NX + MODEL_NR];
    int i;
    MODEL_default_parameters(p);
    if (scanf("%lf %lf %lf", &x[0], &xdot[0], &y[0]) != 3) return 2;
    if (MODEL_residual(0.0, x, xdot, y, u, p, 0, r)) return 3;
    for (i = 0; i < MODEL_NX + MODEL_NR; ++i) printf("%.17g ", r[i]);
    printf("\n");
    return 0;
}
"""


def test_residual_form_equals_the_solver_ir(tmp_path):
    """M_residual is the Solver IR's residual form F(t, x, xdot, y_r) (the
    function `causa codegen --time-rhs` times for a model with algebraic
    loops): the same rows and unknowns, equal values at its point."""
    r = causa("codegen", str(FIXTURES / "AlgebraicLoop.mo"), "--time-rhs", "10")
    assert r.returncode == 0, r.stderr
    native = json.loads(r.stdout)
    assert native["form"] == "residual" and native["unknown_names"] == ["y"]
    assert native["ns_per_call"]["interpreter"] > 0
    out = generate(tmp_path, "AlgebraicLoop.mo", "embedded-c")
    assert '"y",' in (out / "AlgebraicLoop.c").read_text()
    exe = compile_c(out, "AlgebraicLoop", RESIDUAL_HARNESS, "residual")
    pt = native["point"]
    text = f"{pt['x'][0]!r} {pt['xdot'][0]!r} {pt['y'][0]!r}"
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    c = [float(v) for v in r.stdout.split()]
    assert len(c) == len(native["values"]) == 2
    assert max_relative_error([c], [native["values"]]) <= 1e-15


# An inverting amplifier with a limited op amp (MSL LimitedOpAmp's
# output: V0 (vp - vn) clipped to the supplies) in one algebraic loop;
# from vn = 0 the output starts saturated at vps.
LIMITED_OP_AMP = """model LimitedOpAmpLoop
  parameter Real V0 = 15000, vps = 15, vns = -15, R1 = 1000, R3 = 1000, vp = 2.5, v1 = 0;
  Real x(start = 0, fixed = true);
  Real vn(start = 0);
  Real vin, vout, r1v, r3v, i1, i3;
equation
  vin = vp - vn;
  vout = noEvent(if V0*vin > vps then vps else if V0*vin < vns then vns else V0*vin);
  r1v = R1*i1;
  r1v = v1 - vn;
  r3v = R3*i3;
  r3v = vout - vn;
  0 = -i1 - i3;
  der(x) = vout - x;
end LimitedOpAmpLoop;
"""


def test_piecewise_linear_loop_leaves_a_saturated_branch(tmp_path):
    """The loop's Newton in C takes the smallest halved step when none
    decreases the residual and goes on from it, as causa-sim's
    newton_from: the Jacobian of the saturated branch points past the
    kink, and the step of 1e-4 lands in the linear one, where Newton
    converges (before: stuck, "an algebraic loop did not converge" at
    M_init; MSL OpAmps.Subtracter at t = 0). With R1 = R3 and v1 = 0,
    vout = V0 (vp - vout/2) gives vout = 2 vp V0 / (V0 + 2), vn = vout/2,
    i1 = -vn/R1."""
    exe = sim_program(tmp_path, "LimitedOpAmpLoop", LIMITED_OP_AMP)
    res, _events = c_simulate(exe, 1e-3, 0.01, 0.005)
    vout = 2 * 2.5 * 15000 / 15002
    assert all(abs(v - vout) <= 1e-9 for v in res["vout"])
    assert all(abs(v - vout / 2) <= 1e-9 for v in res["vn"])
    assert all(abs(v + vout / 2 / 1000) <= 1e-12 for v in res["i1"])


# No states, an algebraic that a relation on time switches and a sampled
# feedback (MSL Clocked RealSignals.Sample3's shape).
NO_STATE_SAMPLED = """model NoStateSampled
  parameter Real k = 1.2, h = 1, t0 = 0.05;
  Real u, yc;
  discrete Real s1, s2, e, yd(start = 0);
equation
  u = if time < t0 then 0 else h;
  yc = yd;
  when sample(0, 0.02) then
    s1 = pre(u);
    s2 = pre(yc);
    e = s1 - s2;
    yd = k * e;
  end when;
end NoStateSampled;
"""


def test_model_without_states_compiles_at_o1_with_werror(tmp_path):
    """With no states the event pass's xn and the step's y are zeroed
    (before: gcc -O1 -Werror, the breadth's flags, stopped at "'xn' may be
    used uninitialized" in causa_event_pass; MSL Clocked Sample3,
    UpSample1, ShiftSample, HoldWithDAeffects1), and the sampled feedback
    yd_k = k (u(t_k-) - yd_(k-1)) runs: 1.2, -0.24, 1.488 after the ticks
    at 0.06, 0.08, 0.1."""
    exe = sim_program(tmp_path, "NoStateSampled", NO_STATE_SAMPLED)
    res, events = c_simulate(exe, 1e-3, 0.11, 0.01)
    assert events > 0
    for t, want in [(0.07, 1.2), (0.09, -0.24), (0.11, 1.488)]:
        i = min(range(len(res["time"])), key=lambda k: abs(res["time"][k] - t))
        assert abs(res["yd"][i] - want) <= 1e-12, (t, res["yd"][i], want)


def test_discretes_take_their_initial_equations(tmp_path):
    """InitialDiscrete (Modelica.Blocks.Math.SignalExtrema's pattern): the
    initial equations `y_min = u`, `y_max = u` give the discretes their
    values at the initialization (MLS 8.6; context `initial_discretes`),
    they are no equations of the states' initialization (there is no free
    state; M_init failed with 'the whole initialization system ... the
    states do not determine it'). At t = 0 both are u(0) = 1, then the
    running extrema of the sampled u, as `causa simulate` gives them."""
    out = generate(tmp_path, "InitialDiscrete.mo", "embedded-c")
    exe = compile_c(out, "InitialDiscrete", SIM_HARNESS, "sim")
    c, events = c_simulate(exe, 0.01, 2.0, 0.05)
    assert c["y_min"][0] == 1.0 and c["y_max"][0] == 1.0
    ref = native_series("InitialDiscrete", ["x", "u", "y_min", "y_max"])
    err, compared = deviation(c, ref, ["x", "u", "y_min", "y_max"])
    assert compared == len(c["time"]) and events >= 19
    # RK4 at h = 0.01 on der(x) = -x: ~1e-10; the extrema are the sampled u.
    assert max(err.values()) <= 1e-8, err
    assert min(c["y_min"]) < 0.5 and max(c["y_max"]) > 1.5


# A linear loop whose small coefficient c multiplies y2 beside terms of
# 1e4 (a capacitance's current beside a supply's, MSL DifferenceAmplifier's
# loop of currents and voltage derivatives): y2 = x / c, der(x) = -x.
CANCELLING_LOOP = """model CancellingLoop
  parameter Real c = 1e-9;
  Real x(start = 1, fixed = true);
  Real y1(start = 0);
  Real y2(start = 0);
equation
  y1 + c * y2 = 1e4 * (1 + x);
  y1 - c * y2 = 1e4 * (1 + x) - 2 * x;
  der(x) = -c * y2;
end CancellingLoop;
"""


def test_loop_jacobian_is_exact_where_differences_cancel(tmp_path):
    """The C loop's Newton takes its Jacobian from the block's tangents
    (context 1.12, as the js target): from y2 = 0 the difference step of
    1e-7 changes c y2 by 1e-16, below the rounding of the residuals' 1e4,
    so the difference Jacobian's y2 column is 0 and singular (before:
    M_rhs returned 1, "an algebraic loop did not converge"; fmpy's CVode on
    the FMUs of MSL DifferenceAmplifier stopped at the first trial point
    that moved the loop's warm start far from its solution). The reference
    is the closed form der(x) = -x: `--eval-rhs` differentiates the
    residual form by differences too and finds it singular here."""
    src = tmp_path / "CancellingLoop.mo"
    src.write_text(CANCELLING_LOOP)
    out = tmp_path / "c"
    r = causa("codegen", str(src), "--target", "embedded-c", "-o", str(out))
    assert r.returncode == 0, r.stderr
    exe = compile_c(out, "CancellingLoop", RHS_HARNESS, "rhs")
    xs = [1.0, 0.3, -2.5, 7.0]
    text = "".join(f"0 {x!r} 1e-9\n" for x in xs)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    rows = [line.split() for line in r.stdout.strip().splitlines()]
    assert [row[0] for row in rows] == ["0"] * len(xs), r.stdout
    for row, x in zip(rows, xs):
        # -x up to the rounding of the 1e4 (1 + x) terms that 2 x is the
        # difference of (ulp(8e4) = 1.5e-11).
        assert float(row[1]) == pytest.approx(-x, abs=3e-11), (row, x)


# A loop of a current i near 6e4 and a voltage v near 1, whose second
# equation is in units of 1e-6 (a conductance's current).
SCALED_LOOP = """model ScaledLoop
  Real x(start = 0, fixed = true);
  Real i(start = 6e4);
  Real v(start = 0);
equation
  (i / 6e4)^3 + 1e-8 * v^3 = (1 + 0.1 * x)^3;
  1e-6 * (v^3 + v) = 1e-6 * (2 + x) + 1e-20 * i^2;
  der(x) = 1 - v;
end ScaledLoop;
"""


def test_loop_converges_for_each_unknown_at_its_own_scale(tmp_path):
    """The C loop's Newton stops when a step moves every unknown by at most
    1e-12 of its own scale (max(|v|, nominal)), as `--eval-rhs` does:
    the residual test alone, 1e-10 (1 + |(i, v)|) = 6e-6 beside i = 6e4,
    accepted the 1e-6-scaled residual of v after the first step (before:
    der(x) = 1.8e-5 at x = 0 where it is -9.0e-6, -0.190 at x = 0.5 where
    it is -0.115; MSL IMC_DCBraking's loop of currents of 6e4 A). The
    reference is the loop solved to 40 digits (v^3 + v = 2 + x + 1e-14
    i^2, (i / 6e4)^3 = (1 + 0.1 x)^3 - 1e-8 v^3)."""
    src = tmp_path / "ScaledLoop.mo"
    src.write_text(SCALED_LOOP)
    out = tmp_path / "c"
    r = causa("codegen", str(src), "--target", "embedded-c", "-o", str(out))
    assert r.returncode == 0, r.stderr
    exe = compile_c(out, "ScaledLoop", RHS_HARNESS, "rhs")
    reference = {0.0: -8.999939190637057e-06, 0.5: -0.11475550435420716, -1.0: 0.31766002963871354,
                 2.0: -0.3788044336650043}
    text = "".join(f"0 {x!r}\n" for x in reference)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    rows = [line.split() for line in r.stdout.strip().splitlines()]
    assert [row[0] for row in rows] == ["0"] * len(reference), r.stdout
    for row, want in zip(rows, reference.values()):
        # v is near 1: a few 1e-11 of it (the step test's 1e-12 of each
        # unknown, after a line search that halves steps at the rounding
        # of the larger residual).
        assert abs(float(row[1]) - want) <= 1e-10, (row, want)


# Reads points (t, x[NX], d[ND]) from stdin with the default parameters;
# prints the status of M_rhs, xdot, then the status of M_algebraics and z.
TABLE_HARNESS = r"""
#include <stdio.h>
#include "MODEL.h"

int main(void)
{
    double t, x[MODEL_NX + 1], u[MODEL_NU + 1], p[MODEL_NP + 1], d[MODEL_ND + 1], xdot[MODEL_NX + 1];
    double z[MODEL_NZ + 1];
    int i;
    MODEL_default_parameters(p);
    MODEL_input_start(u);
    while (scanf("%lf", &t) == 1) {
        for (i = 0; i < MODEL_NX; ++i) if (scanf("%lf", &x[i]) != 1) return 2;
        for (i = 0; i < MODEL_ND; ++i) if (scanf("%lf", &d[i]) != 1) return 2;
        printf("%d", MODEL_rhs(t, x, u, p, d, xdot));
        for (i = 0; i < MODEL_NX; ++i) printf(" %.17g", xdot[i]);
        printf(" %d", MODEL_algebraics(t, x, u, p, d, z));
        for (i = 0; i < MODEL_NZ; ++i) printf(" %.17g", z[i]);
        printf("\n");
    }
    return 0;
}
"""

TABLE_STATES = ["x[1]", "x[2]", "x[3]", "x[4]"]
TABLE_DISCRETES = ["linear.nextTimeEvent", "akima.nextTimeEvent", "stairs.nextTimeEvent", "fritsch.nextTimeEvent"]


@pytest.fixture(scope="module")
def tables_c(tmp_path_factory):
    root = tmp_path_factory.mktemp("tables_c")
    out = generate(root, "Tables.mo", "embedded-c", model="Tables")
    return root, compile_c(out, "Tables", TABLE_HARNESS, "tables"), compile_c(out, "Tables", SIM_HARNESS, "sim")


def test_tables_rhs_equals_native_at_random_points(tables_c):
    """The table lookups of ModelicaStandardTables (MLS 12.9.7) in C
    (templates/embedded-c/tables.jinja, context 1.7 `tables`): der(x) of
    Tables.mo, whose right-hand side reads a CombiTimeTable of each of
    linear, Akima (periodic, shifted), constant (started late) and
    Fritsch-Butland segments (extrapolated by the last two points), a
    CombiTable1D of Steffen, modified Akima (held last point) and periodic
    linear interpolation and a bilinear and a constant-segment
    CombiTable2D, at random times inside and beyond the tables' ranges
    with each time table's pending event before or after the time (the
    segment kept until the event), equals `causa codegen --eval-rhs`."""
    root, exe, _ = tables_c
    rng = np.random.default_rng(19)
    points = []
    for k in range(40):
        t = float(rng.uniform(-1.0, 9.0))
        pt = {"time": t}
        for n in TABLE_STATES:
            pt[n] = float(rng.uniform(-2, 2))
        for j, n in enumerate(TABLE_DISCRETES):
            # Pending (next <= t) or ahead of t, a table point or not.
            pt[n] = float(t - rng.uniform(0, 0.5)) if (k + j) % 3 == 0 else float(t + rng.uniform(0, 1.5))
        points.append(pt)
    states, native = native_rhs(root, "Tables.mo", points, model="Tables")
    assert states == TABLE_STATES
    text = "\n".join(" ".join(repr(pt[n]) for n in ["time", *TABLE_STATES, *TABLE_DISCRETES]) for pt in points)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    rows = [line.split() for line in r.stdout.splitlines()]
    assert all(row[0] == "0" and row[5] == "0" for row in rows)
    err = max_relative_error([[float(v) for v in row[1:5]] for row in rows], native)
    print(f"Tables: M_rhs vs --eval-rhs over {len(points)} points: {err:.2e}")
    assert err <= 1e-13


def test_tables_outputs_equal_causa_simulate(tables_c):
    """Every table output of M_algebraics at the (time, discretes) of each
    row of `causa simulate` (both sides of its events) equals the native
    one: the lookups are causa-extfun's formulas."""
    root, exe, _ = tables_c
    r = causa("simulate", str(FIXTURES / "Tables.mo"), "--model", "Tables", "--tolerance", "1e-10")
    assert r.returncode == 0, r.stderr
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    header = [h.strip().strip('"') for h in rows[0]]
    ref = [dict(zip(header, map(float, row))) for row in rows[1:]]
    text = "\n".join(" ".join(repr(row[n]) for n in ["time", *TABLE_STATES, *TABLE_DISCRETES]) for row in ref)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    names = json.loads(subprocess.run([str(compile_c(root / "embedded-c", "Tables", NAMES_JSON_HARNESS, "names"))],
                                      capture_output=True, text=True, check=True).stdout)
    outputs = [n for n in names if ".y" in n]
    assert len(outputs) == 2 * 4 + 2 * 3 + 2, outputs
    worst = 0.0
    for row, line in zip(ref, r.stdout.splitlines()):
        got = line.split()
        assert got[5] == "0"
        z = dict(zip(names, map(float, got[6:])))
        for n in outputs:
            worst = max(worst, abs(z[n] - row[n]) / (1 + abs(row[n])))
    print(f"Tables: {len(outputs)} table outputs at {len(ref)} native rows: max relative deviation {worst:.2e}")
    assert len(ref) > 401 and worst <= 1e-13


# Prints the algebraics' names as a JSON list.
NAMES_JSON_HARNESS = r"""
#include <stdio.h>
#include "MODEL.h"

int main(void)
{
    int i;
    printf("[");
    for (i = 0; i < MODEL_NZ; ++i) printf("%s\"%s\"", i ? ", " : "", MODEL_ALGEBRAIC_NAMES[i]);
    printf("]\n");
    return 0;
}
"""


# M_init, then steps of at most h (argv[1]) to the stop time 4: prints
# the time after each step that ended at an event.
TABLE_EVENTS_HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "MODEL.h"

int main(int argc, char **argv)
{
    MODEL_state s;
    const double h = argc > 1 ? atof(argv[1]) : 0.01;
    int status = MODEL_init(&s, 0.0, 0);
    if (status & (MODEL_ASSERT | MODEL_TERMINATE)) return 3;
    while (s.v[MODEL_VR_TIME] < 4.0) {
        status = MODEL_step_rk4(&s, h);
        if (status & (MODEL_ASSERT | MODEL_TERMINATE)) return 4;
        if (status & MODEL_EVENT) printf("%.17g\n", s.v[MODEL_VR_TIME]);
    }
    return 0;
}
"""


def test_tables_time_events_are_stepped_to(tables_c):
    """A CombiTimeTable's `when time >= pre(nextTimeEvent)` compares time
    with a discrete (context 1.13 `time_event`): a time event (MLS 8.5),
    which M_step_rk4 ends its step at exactly (causa_time_events lowers
    t_next), not a zero crossing located by bisection: with a step of
    0.0123, which none of them is a multiple of, the events are exactly
    linear's points (Always), stairs' start 0.5 and its jump at 1
    (AtDiscontinuities), akima's shifted periodic points."""
    root, _, _ = tables_c
    exe = compile_c(root / "embedded-c", "Tables", TABLE_EVENTS_HARNESS, "events")
    r = subprocess.run([str(exe), "0.0123"], capture_output=True, text=True, check=True)
    events = [float(v) for v in r.stdout.split()]
    assert events == [0.2, 0.5, 0.7, 1.0, 1.4, 2.0, 2.2, 3.0, 3.2, 3.7], events


def test_tables_fixed_step_simulation(tables_c):
    """RK4 of Tables.mo against `causa simulate --tolerance 1e-10`: x[2]
    and x[3] (Akima segments whose points are time events the steps end
    at, continuously differentiable splines) within the step-size study's
    bound of a 4th-order method. x[1] and x[4] integrate jumps that are
    no events (stairs' constant segments at its points other than the
    repeated one, with timeEvents = AtDiscontinuities, as
    ModelicaStandardTables.c has it; a periodic CombiTable1D's wrap and a
    constant-segment CombiTable2D, which generate none): fixed steps
    converge at first order there."""
    _, _, sim = tables_c
    err, diff, events, _ = step_study(sim, "Tables", ["x[2]", "x[3]"], 1e-3, 4.0, 0.01, model="Tables")
    assert events == 10
    assert max(err.values()) <= 1e-6, err
    c1, _ = c_simulate(sim, 1e-3, 4.0, 0.01)
    c2, _ = c_simulate(sim, 2.5e-4, 4.0, 0.01)
    ref = native_series("Tables", ["x[1]", "x[4]"], model="Tables")
    e1, _ = deviation(c1, ref, ["x[1]", "x[4]"])
    e2, _ = deviation(c2, ref, ["x[1]", "x[4]"])
    print(f"Tables: x[1], x[4] max |c - native| {e1} at h = 1e-3, {e2} at h = 2.5e-4")
    for n in ["x[1]", "x[4]"]:
        assert e1[n] <= 1e-2 and e2[n] <= 0.5 * e1[n], (n, e1, e2)


NO_EXTRAPOLATION = """
model NoExt "A CombiTable1D without extrapolation read beyond its range"
  import TablesFixture.*;
  constant Real data[:, :] = [0, 0, 1; 0.5, 1, 0.5; 1.2, 0.3, 2];
  Table1D t(table = data, extrapolation = Extrapolation.NoExtrapolation, u = time);
  Real x(start = 0, fixed = true);
equation
  der(x) = t.y[1];
  annotation(experiment(StopTime = 2, Interval = 0.1));
end NoExt;
"""


def test_a_table_read_outside_its_range_without_extrapolation_fails(tmp_path):
    """Extrapolation.NoExtrapolation: a lookup outside the table's range
    fails. It is NaN, as `causa simulate`'s failed call, and the step
    that reaches it fails the way the C core reports a run-time error:
    status M_ASSERT with the message (causa simulate: "the right-hand side
    is not finite" at t = 1.2). Up to then the run equals the native one."""
    src = tmp_path / "NoExt.mo"
    src.write_text((FIXTURES / "Tables.mo").read_text() + NO_EXTRAPOLATION)
    r = causa("codegen", str(src), "--model", "NoExt", "--target", "embedded-c", "-o", str(tmp_path / "c"))
    assert r.returncode == 0, r.stderr
    exe = compile_c(tmp_path / "c", "NoExt", SIM_HARNESS, "sim")
    r = subprocess.run([str(exe), "rk4", "0.01", "2", "0.1"], capture_output=True, text=True)
    assert r.returncode == 4, (r.returncode, r.stderr)
    assert r.stderr.startswith("t = 1.2: the right-hand side is not a number (a table lookup is NaN"), r.stderr
    rows = [line.split(",") for line in r.stdout.strip().splitlines()]
    assert rows[0] == ["time", "x", "t.u", "t.y[1]", "t.y[2]"], rows[0]
    # The last output point before the failure: 1.1, y[1] linear on [0.5, 1.2].
    assert float(rows[-1][0]) == pytest.approx(1.1, abs=1e-12)
    assert float(rows[-1][3]) == pytest.approx(1.0 - 0.7 * 0.6 / 0.7, abs=1e-12)
    native = causa("simulate", str(tmp_path / "NoExt.mo"), "--model", "NoExt")
    assert native.returncode != 0 and "not finite" in native.stderr


def test_compiled_functions_rhs_equals_native_at_random_points(tmp_path):
    """Compiled Modelica functions in C (templates/embedded-c/functions.jinja,
    the `c` filter, context 1.7 `functions`): der(x) of CompiledFunctions.mo,
    whose right-hand side calls a while-loop Newton iteration with two
    outputs, a for loop with a run-time bound that calls a bisection
    (return from its loop, assert) and an array index chosen by a state,
    at random points equals `causa codegen --eval-rhs`; where the index is
    out of range the call fails and both give NaN (fninterp's Err)."""
    out = generate(tmp_path, "CompiledFunctions.mo", "embedded-c")
    exe = compile_c(out, "CompiledFunctions", TABLE_HARNESS, "rhs")
    rng = np.random.default_rng(20)
    points = [{"time": 0.0, "x1": float(rng.uniform(-3, 3)), "x2": float(rng.uniform(-1.9, 1.9))} for _ in range(40)]
    points.append({"time": 0.0, "x1": 0.5, "x2": 3.2})
    states, native = native_rhs(tmp_path, "CompiledFunctions.mo", points)
    assert states == ["x1", "x2"]
    text = "\n".join(f"{pt['time']!r} {pt['x1']!r} {pt['x2']!r}" for pt in points)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    rows = [line.split() for line in r.stdout.splitlines()]
    got = [[float(v) for v in row[1:3]] for row in rows]
    native = [[math.nan if v is None else v for v in row] for row in native]
    assert math.isnan(got[-1][1]) and math.isnan(native[-1][1])
    assert all(math.isnan(a) == math.isnan(b) for g, w in zip(got, native) for a, b in zip(g, w))
    err = max_relative_error(np.nan_to_num(got[:-1]), np.nan_to_num(native[:-1]))
    print(f"CompiledFunctions: M_rhs vs --eval-rhs over {len(points) - 1} points: {err:.2e}")
    assert err <= 1e-13


def test_external_random_generators_and_fft_equal_causa_simulate(tmp_path):
    """Externals: the xorshift generators of ModelicaRandom (64*, 128+,
    1024*), convertRealToIntegers and ModelicaFFT's real DFT called by
    compiled functions, which the C runtime implements (codegen's
    C_EXTERNALS, templates/embedded-c/functions.jinja): simulated by
    M_step_rk4, at every output point (after each sample) the Integer
    states and the random numbers equal `causa simulate`'s exactly (the
    64-bit words are uint64_t), the DFT's amplitudes and phases to 1e-12,
    and the state that integrates them to the step's error."""
    out = generate(tmp_path, "Externals.mo", "embedded-c")
    exe = compile_c(out, "Externals", SIM_HARNESS, "sim")
    got, events = c_simulate(exe, 0.001, 1.0, 0.1)
    ref = simulate_rows("Externals", model=None)
    discretes = [n for n in got if n.startswith(("s64", "s128", "s1024", "r64", "r128", "r1024", "bits"))]
    close = [n for n in got if n.startswith(("amplitudes", "phases"))]
    assert len(discretes) == 2 + 4 + 33 + 3 + 2 and len(close) == 10
    draws = set()
    for k, t in enumerate(got["time"]):
        rows = [row for row in ref[round(t, 9)] if all(row[n] == got[n][k] for n in discretes)]
        assert rows, (t, {n: got[n][k] for n in discretes})
        for n in close:
            assert abs(rows[-1][n] - got[n][k]) <= 1e-12 * (1 + abs(got[n][k])), (t, n)
        assert abs(rows[-1]["x"] - got["x"][k]) <= 1e-6, (t, got["x"][k], rows[-1]["x"])
        draws.add((got["r64"][k], got["r128"][k], got["r1024"][k]))
    # Samples at 0, 0.1, ..., 1, read after each: eleven draws.
    assert len(draws) == 11 and all(0 < r < 1 for draw in draws for r in draw)


def test_a_when_condition_reads_the_discrete_another_when_assigns(tmp_path):
    """The sim fixture when-condition-after-when (MLS 8.6: at an event all
    equations hold at once; 8.3.5: a `when` that is not activated keeps its
    targets at their pre values): at t = 1 the sample sets d = 1, so c =
    1 - 2 d = -1 at the instant and `when c > 0` never fires (n = 0, as
    causa simulate, which orders the `when`s by data flow). The C core's
    event pass fired it from d's old value (c = 1) and kept n = 1 when its
    next step no longer fired it (LogicalSample, RotationalSample: "the
    fixed step did not converge ... 2.00e+00")."""
    src = FIXTURES.parent / "sim" / "when-condition-after-when.mo"
    out = tmp_path / "c"
    r = causa("codegen", str(src), "--target", "embedded-c", "-o", str(out))
    assert r.returncode == 0, r.stderr
    exe = compile_c(out, "WhenConditionAfterWhen", SIM_HARNESS, "sim")
    res, events = c_simulate(exe, 0.01, 3.0, 0.1)
    assert events >= 1
    assert all(n == 0 for n in res["n"]), res["n"]
    # d is 0 before the sample at t = 1 and 1 after it (at t = 1 either).
    assert all(d == (t > 1.0) for t, d in zip(res["time"], res["d"]) if abs(t - 1.0) > 1e-9), res["d"]
    assert all(c == -1.0 for c in res["c"]), res["c"]
