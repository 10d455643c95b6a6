"""sympy on a branch that divides by zero (issue 7: the CascadeControlledDrive
examples' KinematicPTP2, 'TypeError: Invalid comparison of non-real zoo'):
the degenerate branch's `sdd_max = 0` makes `sqrt(1/sdd_max)` 1/0, which
sympy folds to zoo; spelling the relation `time < Ta + Ta` piece by piece
compared zoo, and lambdify's numpy printer knew no ComplexInfinity. The
right-hand side equals `causa codegen --eval-rhs` at points on both sides
of the event, in the motion's and in the degenerate case."""

import numpy as np

from conftest import generate, load, native_rhs


def test_a_branch_dividing_by_zero_evaluates_as_natively(tmp_path):
    out = generate(tmp_path, "ZeroDivisionBranch.mo", "sympy")
    mod = load(out / "ZeroDivisionBranch.py", "ZeroDivisionBranch_sympy")
    f = mod.Model().lambdify()
    assert list(mod.PARAMETERS) == ["q_begin", "q_end", "qdd_max"]
    points = []
    for t in [0.0, 1.0, 2.5, 4.0]:
        for q_end in [2.0, 0.5, 0.0]:
            points.append({"time": t, "v": 0.3, "q_begin": 0.0, "q_end": q_end, "qdd_max": 1.5})
    _, native = native_rhs(tmp_path, "ZeroDivisionBranch.mo", points)
    got = [[float(v) for v in f([pt["v"]], [], [pt["q_begin"], pt["q_end"], pt["qdd_max"]], pt["time"])]
           for pt in points]
    assert np.allclose(got, native, rtol=1e-12, atol=0.0), (got, native)
    # Both sides of the event: Ta = sqrt(|q_end - q_begin| / qdd_max).
    assert got[0][0] > 0 and got[9][0] < 0
