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
    for fixture, code in [("BouncingBall.mo", "EC001"), ("AlgebraicLoop.mo", "EC002")]:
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
