"""The Python targets on conditions and loops of the MSL's machine
examples (issue 7, session 19): SMEE_LoadDump's voltage controller limits
a sum over its switched phases (sympy's Model() did not return in 300 s),
and its loop runs through an RMS sensor whose Jacobian at rest is not
finite (sympy and jax gave NaN where native gives a value)."""

import numpy as np

from conftest import generate, load, native_rhs


def test_a_relation_on_conditional_terms_stays_linear_in_size(tmp_path):
    """NestedConditions: the limiter's relation has 12 conditional
    expressions in its operand. It was spelled as the boolean of their
    pieces, 2^12 terms (82 thousand operations in der(x[1]), Model() 46 s);
    each is now one conditional operand (_Ite), and der(x) at points on
    both sides of every condition equals the native evaluation."""
    import sympy as sp

    out = generate(tmp_path, "NestedConditions.mo", "sympy")
    mod = load(out / "NestedConditions.py", "NestedConditions_sympy")
    m = mod.Model()
    assert sp.count_ops(m.f[0]) < 1000, sp.count_ops(m.f[0])
    f = m.lambdify()
    rng = np.random.default_rng(19)
    points = []
    for scale in [0.05, 0.2, 1.0]:
        x = rng.uniform(-scale, scale, 12)
        points.append({"time": 0.0, **{f"x[{i + 1}]": float(v) for i, v in enumerate(x)}})
    _, native = native_rhs(tmp_path, "NestedConditions.mo", points)
    p = [mod.PARAMETER_VALUES[n] for n in mod.PARAMETERS]
    for pt, ref in zip(points, native):
        got = [float(v) for v in f([pt[n] for n in mod.STATES], [], p)]
        assert np.allclose(got, ref, rtol=1e-12, atol=1e-15), (pt, got, ref)
    # Both sides of the limiter: saturated at the largest scale only.
    assert native[0][0] != native[2][0]


def test_a_loop_at_a_kink_of_its_jacobian_keeps_its_root(tmp_path):
    """KinkLoop: at rest the start values solve the loop and its Jacobian
    there is not finite (d sqrt(u)/du at u = 0). Newton took that step from
    the root (der(x) NaN); where the residual test holds, no step that is
    not finite is taken."""
    import jax

    jax.config.update("jax_enable_x64", True)
    points = [{"time": 0.0, "x": 0.0}, {"time": 0.0, "x": 0.3}]
    _, native, unc = native_rhs(tmp_path, "KinkLoop.mo", points, uncertainty=True)
    s = load(generate(tmp_path / "sympy", "KinkLoop.mo", "sympy") / "KinkLoop.py", "KinkLoop_sympy")
    j = load(generate(tmp_path / "jax", "KinkLoop.mo", "jax") / "KinkLoop.py", "KinkLoop_jax")
    f = s.Model().lambdify()
    p = [s.PARAMETER_VALUES[n] for n in s.PARAMETERS]
    for pt, ref, u in zip(points, native, unc):
        got_sympy = float(f([pt["x"]], [], p)[0])
        got_jax = float(j.ode_fn(0.0, np.array([pt["x"]]), (np.array(p), np.array([])))[0])
        for got in (got_sympy, got_jax):
            assert abs(got - ref[0]) <= u[0] + 4 * 2.2e-16 * abs(ref[0]), (pt, got, ref, u)
