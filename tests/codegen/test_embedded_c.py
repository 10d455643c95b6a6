"""embedded-c: gcc -std=c99 -Wall -Wextra -Werror compiles the generated
header and source, and a small harness evaluates the right-hand side at
five random points equal to causa's native evaluation (issue 7)."""

import shutil
import subprocess

import numpy as np
import pytest

from conftest import FIXTURES, causa, generate, max_relative_error, native_rhs, random_points

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1"]
STATES = ["x", "z", "theta", "vx", "vz", "omega"]

HARNESS = r"""
#include <stdio.h>
#include "PVTOL.h"

/* Reads points (t, x[NX], u[NU], p[NP]) from stdin; for each prints xdot,
   or with argv[1] = "rk4"/"euler" the state after N steps of size h. */
int main(int argc, char **argv)
{
    double t, x[PVTOL_NX], u[PVTOL_NU], p[PVTOL_NP], xdot[PVTOL_NX];
    int i;
    if (argc > 1) {
        double h;
        int n, k;
        if (scanf("%lf %d", &h, &n) != 2) return 2;
        PVTOL_start(x);
        PVTOL_default_parameters(p);
        for (i = 0; i < PVTOL_NU; ++i) if (scanf("%lf", &u[i]) != 1) return 2;
        t = 0.0;
        for (k = 0; k < n; ++k) {
            if (argv[1][0] == 'r') PVTOL_step_rk4(&t, x, u, p, h);
            else PVTOL_step_euler(&t, x, u, p, h);
        }
        printf("%.17g", t);
        for (i = 0; i < PVTOL_NX; ++i) printf(" %.17g", x[i]);
        printf("\n");
        return 0;
    }
    while (scanf("%lf", &t) == 1) {
        for (i = 0; i < PVTOL_NX; ++i) if (scanf("%lf", &x[i]) != 1) return 2;
        for (i = 0; i < PVTOL_NU; ++i) if (scanf("%lf", &u[i]) != 1) return 2;
        for (i = 0; i < PVTOL_NP; ++i) if (scanf("%lf", &p[i]) != 1) return 2;
        PVTOL_rhs(t, x, u, p, xdot);
        for (i = 0; i < PVTOL_NX; ++i) printf("%.17g ", xdot[i]);
        printf("\n");
    }
    return 0;
}
"""

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    root = tmp_path_factory.mktemp("embedded_c")
    out = generate(root, "PVTOL.mo", "embedded-c")
    assert sorted(p.name for p in out.iterdir()) == ["PVTOL.c", "PVTOL.h"]
    (out / "harness.c").write_text(HARNESS)
    exe = out / "harness"
    r = subprocess.run(["gcc", *CFLAGS, "-o", str(exe), str(out / "harness.c"), str(out / "PVTOL.c"), "-lm"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return root, exe


def test_rhs_equals_native_at_random_points(harness):
    root, exe = harness
    points = random_points(np.random.default_rng(2024))
    states, native = native_rhs(root, "PVTOL.mo", points)
    assert states == STATES
    text = "\n".join(" ".join(repr(pt[k]) for k in ["time", *STATES, "T", "M", "m", "J", "g"]) for pt in points)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    c = [[float(v) for v in line.split()] for line in r.stdout.splitlines()]
    err = max_relative_error(c, native)
    print(f"embedded-c vs native over 5 random points: max relative error {err:.3e}")
    assert err <= 1e-12


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_fixed_step_hover_and_climb(harness, method):
    """Hover trim stays at z = 0; 10 % over-thrust climbs as
    z(t) = 0.05 g t^2, which RK4 integrates exactly (a quadratic)."""
    _, exe = harness
    m, g = 2.496, 9.80665
    for thrust, expect in [(m * g, 0.0), (1.1 * m * g, 0.5 * 0.1 * g * 2.0**2)]:
        r = subprocess.run([str(exe), method], input=f"0.01 200 {thrust!r} 0.0", capture_output=True, text=True,
                           check=True)
        t, *x = (float(v) for v in r.stdout.split())
        assert abs(t - 2.0) < 1e-12
        if method == "rk4" or expect == 0.0:
            assert abs(x[1] - expect) <= 1e-9 * max(1.0, expect), (method, thrust, x)
        else:
            # Forward Euler lags by 0.05 g h t exactly.
            assert abs(x[1] - (expect - 0.5 * 0.1 * g * 0.01 * 2.0)) <= 1e-9


def test_header_compiles_alone_and_refusals(tmp_path):
    out = generate(tmp_path, "PVTOL.mo", "embedded-c")
    (tmp_path / "only.c").write_text('#include "PVTOL.h"\nint main(void) { return PVTOL_NX == 6 ? 0 : 1; }\n')
    r = subprocess.run(["gcc", *CFLAGS, "-I", str(out), "-o", str(tmp_path / "only"), str(tmp_path / "only.c")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for fixture, code in [("Thermostat.mo", "EC001"), ("SampledHold.mo", "EC001")]:
        r = causa("codegen", str(FIXTURES / fixture), "--target", "embedded-c", "-o", str(tmp_path / "x"))
        assert r.returncode == 1 and f"error[{code}]" in r.stderr and f"{fixture}:" in r.stderr, r.stderr


INIT_HARNESS = r"""
#include <stdio.h>
#include "InitialSteady.h"

int main(void)
{
    double x[InitialSteady_NX], u[1], p[InitialSteady_NP], t = 0.0;
    const char *message = 0;
    int k;
    InitialSteady_start(x);
    InitialSteady_default_parameters(p);
    if (InitialSteady_initialize(0.0, x, u, p, &message)) {
        printf("error %s\n", message);
        return 1;
    }
    printf("%.17g %.17g\n", x[0], x[1]);
    for (k = 0; k < 1000; ++k) InitialSteady_step_rk4(&t, x, u, p, 0.001);
    printf("%.17g %.17g %.17g\n", t, x[0], x[1]);
    return 0;
}
"""


def test_initial_equations_are_solved(tmp_path):
    """InitialSteady_initialize solves der(x) = 0 for x (not fixed): x0 =
    a y0 / k = 0.5; RK4 from there follows the closed form."""
    import math

    out = generate(tmp_path, "InitialSteady.mo", "embedded-c")
    (out / "main.c").write_text(INIT_HARNESS)
    exe = out / "init"
    r = subprocess.run(["gcc", *CFLAGS, "-I", str(out), str(out / "InitialSteady.c"), str(out / "main.c"),
                        "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    first, last = [list(map(float, line.split())) for line in r.stdout.strip().splitlines()]
    assert first == [pytest.approx(0.5, abs=1e-13), 1.0]
    t, x, y = last
    assert t == pytest.approx(1.0, abs=1e-12)
    assert x == pytest.approx(math.exp(-1) - 0.5 * math.exp(-2), rel=1e-10)
    assert y == pytest.approx(math.exp(-1), rel=1e-10)


EVENTS_HARNESS = r"""
#include <stdio.h>
#include "BouncingBall.h"

/* RK4 steps of 1 ms with event location to t = 1.5; prints each event
   (time, h, v), then the final (t, h, v). */
int main(void)
{
    double x[BouncingBall_NX], u[1], p[BouncingBall_NP], t = 0.0;
    int cond[BouncingBall_NB];
    const char *message = 0;
    int s;
    BouncingBall_start(x);
    BouncingBall_default_parameters(p);
    if (BouncingBall_initialize(0.0, x, u, p, &message)) return 1;
    BouncingBall_conditions(t, x, u, p, cond);
    while (t < 1.5 - 1e-12) {
        const double h = t + 0.001 > 1.5 ? 1.5 - t : 0.001;
        s = BouncingBall_step_rk4_events(&t, x, u, p, h, cond, &message);
        if (s & (BouncingBall_TERMINATE | BouncingBall_ASSERT)) return 3;
        if (s & BouncingBall_FIRED) printf("%.17g %.17g %.17g\n", t, x[0], x[1]);
    }
    printf("%.17g %.17g %.17g\n", t, x[0], x[1]);
    return 0;
}
"""


def test_bouncing_ball_events_are_located(tmp_path):
    """Zero crossings in fixed-step C (issue 7): the bounces of h < 0 are
    located by bisection to the closed-form times (1e-9), and reinit sets
    v = -e pre(v) there."""
    import math

    out = generate(tmp_path, "BouncingBall.mo", "embedded-c")
    (out / "main.c").write_text(EVENTS_HARNESS)
    exe = out / "events"
    r = subprocess.run(["gcc", *CFLAGS, "-I", str(out), str(out / "BouncingBall.c"), str(out / "main.c"),
                        "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [list(map(float, line.split())) for line in r.stdout.strip().splitlines()]
    *events, last = rows
    g, e = 9.81, 0.8
    t1 = math.sqrt(2 / g)
    v1 = e * g * t1
    t2 = t1 + 2 * v1 / g
    assert [ev[0] for ev in events] == [pytest.approx(t1, abs=1e-9), pytest.approx(t2, abs=1e-9)]
    for (t, h, v), v_expect in zip(events, [v1, e * v1]):
        assert abs(h) <= 1e-9 and v == pytest.approx(v_expect, rel=1e-9)
    t, h, v = last
    assert t == pytest.approx(1.5, abs=1e-12)
    assert h == pytest.approx(e * v1 * (1.5 - t2) - 0.5 * g * (1.5 - t2) ** 2, rel=1e-9)


LOOP_HARNESS = r"""
#include <stdio.h>
#include "AlgebraicLoop.h"

/* Reads (t, x, k) lines; prints the status of M_rhs and M_algebraics,
   der(x) and y. */
int main(void)
{
    double t, x[AlgebraicLoop_NX], u[1], p[AlgebraicLoop_NP], xdot[AlgebraicLoop_NX], z[AlgebraicLoop_NZ];
    while (scanf("%lf %lf %lf", &t, &x[0], &p[0]) == 3) {
        const int s = AlgebraicLoop_rhs(t, x, u, p, xdot);
        const int s2 = AlgebraicLoop_algebraics(t, x, u, p, z);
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
    (out / "main.c").write_text(LOOP_HARNESS)
    exe = out / "loop"
    r = subprocess.run(["gcc", *CFLAGS, "-I", str(out), str(out / "AlgebraicLoop.c"), str(out / "main.c"),
                        "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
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
#include "AlgebraicLoop.h"

/* Reads x, xdot, y; prints F(0, x, xdot, y) (M_NX + M_NR rows). */
int main(void)
{
    double x[AlgebraicLoop_NX], xdot[AlgebraicLoop_NX], y[AlgebraicLoop_NR], u[1], p[AlgebraicLoop_NP];
    double r[AlgebraicLoop_NX + AlgebraicLoop_NR];
    int i;
    AlgebraicLoop_default_parameters(p);
    if (scanf("%lf %lf %lf", &x[0], &xdot[0], &y[0]) != 3) return 2;
    if (AlgebraicLoop_residual(0.0, x, xdot, y, u, p, r)) return 3;
    for (i = 0; i < AlgebraicLoop_NX + AlgebraicLoop_NR; ++i) printf("%.17g ", r[i]);
    printf("\n");
    return 0;
}
"""


def test_residual_form_equals_the_solver_ir(tmp_path):
    """M_residual is the Solver IR's residual form F(t, x, xdot, y_r) (the
    function `causa codegen --time-rhs` times for a model with algebraic
    loops): the same rows and unknowns, equal values at its point."""
    import json

    r = causa("codegen", str(FIXTURES / "AlgebraicLoop.mo"), "--time-rhs", "10")
    assert r.returncode == 0, r.stderr
    native = json.loads(r.stdout)
    assert native["form"] == "residual" and native["unknown_names"] == ["y"]
    assert native["ns_per_call"]["interpreter"] > 0
    out = generate(tmp_path, "AlgebraicLoop.mo", "embedded-c")
    assert '"y",' in (out / "AlgebraicLoop.c").read_text()
    (out / "main.c").write_text(RESIDUAL_HARNESS)
    exe = out / "residual"
    r = subprocess.run(["gcc", *CFLAGS, "-I", str(out), str(out / "AlgebraicLoop.c"), str(out / "main.c"),
                        "-lm", "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    pt = native["point"]
    text = f"{pt['x'][0]!r} {pt['xdot'][0]!r} {pt['y'][0]!r}"
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    c = [float(v) for v in r.stdout.split()]
    assert len(c) == len(native["values"]) == 2
    assert max_relative_error([c], [native["values"]]) <= 1e-15
