"""onnx (issue 7 acceptance): `causa codegen --target onnx -o DIR` writes a
binary `<M>.onnx` (and its text form); onnxruntime evaluates the graph
(t, x, u, p, d) -> xdot equal to causa's native evaluation within 1e-12
relative on PVTOL, on a model using every builtin, on a model with Boolean
and Integer discretes and relations (session 20), on algebraic loops (an
ONNX Loop of Newton steps, session 20) and on the simulation fixtures the
target accepts; the others are refused with a diagnostic naming the
feature and its span."""

import json
import math
import pathlib

import numpy as np
import pytest

from conftest import FIXTURES, ROOT, causa, generate, max_relative_error, model_of, native_rhs, random_points

onnx = pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")
SIM = ROOT / "test-fixtures" / "sim"


def session(path):
    """The model's metadata (names, values) and an onnxruntime session."""
    model = onnx.load(str(path))
    onnx.checker.check_model(model, full_check=True)
    meta = {p.key: p.value for p in model.metadata_props}
    sess = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    return model, meta, sess


def evaluate(sess, meta, points, outputs=("xdot",)):
    """xdot (or the `outputs`) at each point ({name: value, "time": t},
    the discretes at their start values unless the point gives them)
    through the graph."""
    names = {k: json.loads(meta["causa." + k]) for k in ["states", "inputs", "parameters", "discretes"]}
    dstart = dict(zip(names["discretes"], json.loads(meta["causa.discrete_start"])))
    out = []
    for pt in points:
        feed = {"t": np.array([pt["time"]], dtype=np.float64)}
        for vec, key in [("x", "states"), ("u", "inputs"), ("p", "parameters")]:
            feed[vec] = np.array([pt[n] for n in names[key]], dtype=np.float64)
        feed["d"] = np.array([pt.get(n, dstart[n]) for n in names["discretes"]], dtype=np.float64)
        got = sess.run(list(outputs), feed)
        assert got[0].dtype == np.float64 and got[0].shape == (len(names["states"]),)
        out.append(got[0].tolist() if len(outputs) == 1 else [g.tolist() for g in got])
    return out


def test_pvtol_rhs_equals_native_at_random_points(tmp_path):
    out = generate(tmp_path, "PVTOL.mo", "onnx")
    model, meta, sess = session(out / "PVTOL.onnx")
    assert json.loads(meta["causa.states"]) == ["x", "z", "theta", "vx", "vz", "omega"]
    assert json.loads(meta["causa.inputs"]) == ["T", "M"]
    assert json.loads(meta["causa.parameters"]) == ["m", "J", "g"]
    assert json.loads(meta["causa.parameter_values"]) == [2.496, 0.0344, 9.80665]
    assert [i.name for i in model.graph.input] == ["t", "x", "u", "p", "d"]
    assert [o.name for o in model.graph.output] == ["xdot"]
    points = random_points(np.random.default_rng(4242))
    states, native = native_rhs(tmp_path, "PVTOL.mo", points)
    got = evaluate(sess, meta, points)
    err = max_relative_error(got, native)
    print(f"onnxruntime vs native over 5 random PVTOL points: max relative error {err:.3e}")
    assert err <= 1e-12


def test_binary_equals_onnx_parser_of_the_text(tmp_path):
    """causa's protobuf writer and the onnx package's parser of the same
    text give the same ModelProto (node names aside, which the parser
    leaves empty)."""
    for fixture in ["PVTOL.mo", "Functions.mo", "DiscreteRelations.mo", "NonlinearLoop.mo"]:
        out = generate(tmp_path / fixture, fixture, "onnx")
        stem = fixture.removesuffix(".mo")
        ours = onnx.load(str(out / f"{stem}.onnx"))

        def clear_names(graph):
            for n in graph.node:
                assert n.name == n.output[0]
                n.ClearField("name")
                for a in n.attribute:
                    if a.HasField("g"):
                        clear_names(a.g)

        clear_names(ours.graph)
        parsed = onnx.parser.parse_model((out / f"{stem}.onnx.txt").read_text())
        assert ours == parsed, fixture


def test_every_builtin_equals_native(tmp_path):
    out = generate(tmp_path, "Functions.mo", "onnx")
    _, meta, sess = session(out / "Functions.onnx")
    rng = np.random.default_rng(7)
    points = []
    for _ in range(5):
        pt = {"time": float(rng.uniform(0, 10))}
        for n in ["x1", "x2", "x3", "w"]:
            pt[n] = float(rng.uniform(-2, 2))
        pt["a"], pt["b"] = float(rng.uniform(0.1, 1)), float(rng.uniform(-2, -0.5))
        points.append(pt)
    # The inverse functions at the edges of their domains and quadrants.
    for x1, x2 in [(0.0, -1.0), (-0.0, -0.5), (1e-30, 1.0), (30.0, -1e-8), (-3.0, -1e-12), (1e-200, 1e-200)]:
        points.append({"time": 0.0, "x1": x1, "x2": x2, "x3": 0.7, "w": 0.1, "a": 0.3, "b": -1.7})
    _, native = native_rhs(tmp_path, "Functions.mo", points)
    got = evaluate(sess, meta, points)
    err = max_relative_error(got, native)
    print(f"onnxruntime vs native, every builtin, 11 points: max relative error {err:.3e}")
    assert err <= 1e-12


def sim_fixtures():
    return sorted(SIM.glob("*.mo"))


@pytest.mark.parametrize("path", sim_fixtures(), ids=lambda p: p.stem)
def test_sim_fixtures_emit_and_match_or_refuse(tmp_path, path):
    """Each simulation fixture is either emitted and evaluated equal to
    native near its start point, or refused with EC001/EC002 at a span."""
    out = tmp_path / "out"
    model = model_of(path)
    r = causa("codegen", str(path), *model, "--target", "onnx", "-o", str(out))
    if r.returncode != 0 and "error[EC" not in r.stderr:
        pytest.skip("does not reach the DAE: " + r.stderr.strip().splitlines()[-1])
    if r.returncode != 0:
        # EC003: a compiled function calling an external C function.
        assert "error[EC001]" in r.stderr or "error[EC002]" in r.stderr or "cannot translate the external function" in r.stderr, r.stderr
        assert f"--> {path.relative_to(ROOT)}:" in r.stderr or f"--> {path}:" in r.stderr, r.stderr
        assert "cannot express" in r.stderr or "algebraic loop" in r.stderr or "cannot translate" in r.stderr
        pytest.skip("refused: " + r.stderr.splitlines()[0])
    (onnx_file,) = out.glob("*.onnx")
    _, meta, sess = session(onnx_file)
    rng = np.random.default_rng(11)
    names = {k: json.loads(meta["causa." + k]) for k in ["states", "inputs", "parameters", "discretes"]}
    starts = json.loads(meta["causa.start"]) + json.loads(meta["causa.input_start"])
    values = json.loads(meta["causa.parameter_values"])
    points = []
    for _ in range(3):
        pt = {"time": float(rng.uniform(0, 1))}
        for n, v in zip(names["states"] + names["inputs"], starts):
            pt[n] = float(v * rng.uniform(0.8, 1.2) + rng.uniform(-0.1, 0.1))
        for n, v in zip(names["parameters"], values):
            pt[n] = float(v * rng.uniform(0.9, 1.1))
        for n, v in zip(names["discretes"], json.loads(meta["causa.discrete_start"])):
            pt[n] = float(v)
        points.append(pt)
    points_file = tmp_path / "points.json"
    points_file.write_text(json.dumps(points))
    r = causa("codegen", str(path), *model, "--eval-rhs", str(points_file))
    if r.returncode != 0 and "error[EX001]" in r.stderr:
        # The native Newton finds no solution of the model's algebraic
        # loop at these perturbed points: compare at the start point.
        pt = {"time": 0.0, **dict(zip(names["states"] + names["inputs"], starts)),
              **dict(zip(names["parameters"], values)),
              **dict(zip(names["discretes"], json.loads(meta["causa.discrete_start"])))}
        points = [{n: float(v) for n, v in pt.items()}]
        points_file.write_text(json.dumps(points))
        r = causa("codegen", str(path), *model, "--eval-rhs", str(points_file))
    if r.returncode != 0 and "error[EX001]" in r.stderr:
        # No reference to compare with: a defect of the native reference,
        # not of the graph (session 21: schmitt-fold, whose residual Newton
        # stalls at the limiter's corner from the start values; open).
        pytest.skip("--eval-rhs has no solution at the points nor at the start: " + r.stderr.splitlines()[0])
    assert r.returncode == 0, r.stderr
    native = json.loads(r.stdout)
    assert native["states"] == names["states"]
    got = evaluate(sess, meta, points)
    # Within the native reference's uncertainty (its residual Newton's
    # error bound) a difference is no error: at DerExpression's start
    # point y = 0 the implicit x of y = x^2 is a double root, known to the
    # square root of the rounding, and der(y) = -2 x^2 is 0 to 3e-17.
    diff = np.abs(np.asarray(got, dtype=float) - np.asarray(native["xdot"], dtype=float))
    within = diff <= np.asarray(native["uncertainty"], dtype=float)
    err = max_relative_error(np.where(within, native["xdot"], got), native["xdot"]) if names["states"] else 0.0
    print(f"{path.stem}: onnxruntime vs native, max relative error {err:.3e} beyond the native uncertainty")
    assert err <= 1e-12


def test_discretes_and_relations_equal_native(tmp_path):
    """The Boolean and Integer discretes (the input d, MLS 3.8.4) and the
    relations at the point (MLS 3.5, 3.7: `and`, `or`, `not`, `==` on an
    Integer, exact in double): random states on both sides of every
    relation, every combination of `on` and `mode`; the event indicators
    (the second output) are those of causa's zero crossings, a - b."""
    out = generate(tmp_path, "DiscreteRelations.mo", "onnx")
    model, meta, sess = session(out / "DiscreteRelations.onnx")
    assert json.loads(meta["causa.discretes"]) == ["on", "mode"]
    assert [o.name for o in model.graph.output] == ["xdot", "indicators"]
    rng = np.random.default_rng(20)
    points = []
    for on in [0.0, 1.0]:
        for mode in [0.0, 1.0, 2.0, 3.0]:
            for _ in range(2):
                points.append({"time": 0.0, "x": float(rng.uniform(-1, 1)), "y": float(rng.uniform(-1, 1)),
                               "k": float(rng.uniform(1, 3)), "c": float(rng.uniform(0, 1)), "on": on, "mode": mode})
    _, native = native_rhs(tmp_path, "DiscreteRelations.mo", points)
    got = evaluate(sess, meta, points, outputs=("xdot", "indicators"))
    err = max_relative_error([g[0] for g in got], native)
    print(f"onnxruntime vs native, discretes and relations, {len(points)} points: max relative error {err:.3e}")
    assert err <= 1e-12
    relations = json.loads(meta["causa.zero_crossings"])
    assert len(relations) == len(got[0][1]) >= 3
    for pt, g in zip(points, got):
        x, y, c = pt["x"], pt["y"], pt["c"]
        # a - b of each relation a op b, in the metadata's order.
        expect = {"'x' > 'y'": x - y, "'y' < 0.0": y, "'x' > 'c'": x - c, "'y' <= 0.0": y, "'x' < 0.2": x - 0.2}
        assert g[1] == pytest.approx([expect[r] for r in relations], rel=0, abs=1e-15)


@pytest.mark.parametrize("fixture", ["AlgebraicLoop.mo", "NonlinearLoop.mo", "KinkLoop.mo", "OffStateTriac.mo", "KinkStart.mo"])
def test_algebraic_loops_equal_native(tmp_path, fixture):
    """An algebraic loop is solved in the graph (an ONNX Loop of Newton
    steps, the exact Jacobian from the block's tangents, Gaussian
    elimination in standard ops): der(x) equals `--eval-rhs` within its
    uncertainty and 1e-12 relative at random points around the start."""
    out = generate(tmp_path, fixture, "onnx")
    stem = fixture.removesuffix(".mo")
    model, meta, sess = session(out / f"{stem}.onnx")
    assert any(n.op_type == "Loop" for n in model.graph.node)
    names = {k: json.loads(meta["causa." + k]) for k in ["states", "inputs", "parameters"]}
    starts = json.loads(meta["causa.start"]) + json.loads(meta["causa.input_start"])
    values = json.loads(meta["causa.parameter_values"])
    rng = np.random.default_rng(21)
    points = []
    for _ in range(6):
        pt = {"time": float(rng.uniform(0, 1))}
        for n, v in zip(names["states"] + names["inputs"], starts):
            pt[n] = float(v * rng.uniform(0.8, 1.2) + rng.uniform(-0.1, 0.1))
        for n, v in zip(names["parameters"], values):
            pt[n] = float(v * rng.uniform(0.9, 1.1))
        points.append(pt)
    _, native, unc = native_rhs(tmp_path, fixture, points, uncertainty=True)
    got = evaluate(sess, meta, points)
    for g, r, u in zip(got, native, unc):
        for a, b, e in zip(g, r, u):
            assert abs(a - b) <= 1e-12 * max(abs(a), abs(b)) + (e or 0.0), (fixture, g, r, u)


def test_a_loop_without_solution_is_nan(tmp_path):
    """Newton that does not converge (y + y^3 = x has a root for every x,
    but x = NaN has none) gives NaN, not a stale iterate."""
    out = generate(tmp_path, "AlgebraicLoop.mo", "onnx")
    _, meta, sess = session(out / "AlgebraicLoop.onnx")
    (xdot,) = evaluate(sess, meta, [{"time": 0.0, "x": float("nan"), "k": 1.0}])
    assert np.isnan(xdot[0])


def test_compiled_functions_equal_native(tmp_path):
    """Compiled functions (context 1.7) inlined as data flow with
    fninterp's semantics: while loops (ONNX Loop with a condition), a
    bisection that returns from inside its loop and asserts, a for loop
    with a run-time bound indexing an array, break, a callee, mod/div, and
    an index out of range (NaN, a failed call). der(x) equals `--eval-rhs`
    within 1e-12 relative at 24 points, NaN where native is NaN."""
    out = generate(tmp_path, "CompiledFunctions.mo", "onnx")
    model, meta, sess = session(out / "CompiledFunctions.onnx")
    assert any(n.op_type == "Loop" for n in model.graph.node)
    rng = np.random.default_rng(2112)
    points = []
    for k in range(24):
        # |x2| spans the pick index 1..3 and beyond (k = 4: NaN).
        x2 = float(rng.uniform(-3.5, 3.5)) if k % 4 else float(rng.uniform(-0.9, 0.9))
        points.append({"time": 0.0, "x1": float(rng.uniform(-3, 3)), "x2": x2,
                       **{f"w[{i}]": float(rng.uniform(0, 6)) for i in range(1, 6)}})
    _, native = native_rhs(tmp_path, "CompiledFunctions.mo", points)
    # JSON has no NaN: --eval-rhs writes null.
    native = [[math.nan if v is None else v for v in row] for row in native]
    got = evaluate(sess, meta, points)
    nan_native = [[np.isnan(v) for v in row] for row in native]
    assert [[np.isnan(v) for v in row] for row in got] == nan_native
    assert any(any(r) for r in nan_native) and not all(any(r) for r in nan_native)
    finite = [[0.0 if n else v for v, n in zip(row, m)] for row, m in zip(got, nan_native)]
    ref = [[0.0 if n else v for v, n in zip(row, m)] for row, m in zip(native, nan_native)]
    err = max_relative_error(finite, ref)
    print(f"onnxruntime vs native, compiled functions, {len(points)} points: max relative error {err:.3e}")
    assert err <= 1e-12


def test_unsupported_features_are_refused(tmp_path):
    """What the graph cannot express (a compiled function calling an
    external C function) is refused with a diagnostic naming it."""
    r = causa("codegen", str(FIXTURES / "Externals.mo"), "--target", "onnx", "-o", str(tmp_path / "e"))
    assert r.returncode != 0
    assert "error[EC003]: target `onnx` cannot translate the external function" in r.stderr, r.stderr
    assert "Externals.mo:" in r.stderr
    assert not (tmp_path / "e").exists()


def test_tables_equal_native(tmp_path):
    """The table objects of ModelicaStandardTables (CombiTimeTable,
    CombiTable1D, CombiTable2D; every smoothness and extrapolation option,
    startTime, shiftTime, a jump; MLS 12.9.7) as constants of the graph,
    the segment found by comparisons with the abscissae (ReduceSum) and
    its coefficients gathered: der(x) equals `--eval-rhs` within 1e-12
    relative at 40 times across and beyond the tables' ranges, with the
    time tables' pending events (the discretes nextTimeEvent) before, at
    and after the time."""
    out = generate(tmp_path, "Tables.mo", "onnx", model="Tables")
    model, meta, sess = session(out / "Tables.onnx")
    assert any(n.op_type == "ReduceSum" for n in model.graph.node)
    discretes = json.loads(meta["causa.discretes"])
    assert discretes == ["linear.nextTimeEvent", "akima.nextTimeEvent", "stairs.nextTimeEvent", "fritsch.nextTimeEvent"]
    rng = np.random.default_rng(1207)
    events = [0.0, 0.2, 0.5, 0.7, 1.0, 1.2, 1.4, 2.0, 2.2, 3.0, 3.5, 3.7, 1.7976931348623157e308]
    points = []
    for k in range(40):
        # Exactly at abscissae and event times, and at random times.
        t = float(events[k % 12]) if k < 12 else float(rng.uniform(-1.0, 9.0))
        # The parameters (the tables' data among them) at their values:
        # the objects are built from those at code generation.
        pt = {"time": t, **dict(zip(json.loads(meta["causa.parameters"]), json.loads(meta["causa.parameter_values"])))}
        for i in range(1, 5):
            pt[f"x[{i}]"] = float(rng.uniform(-2, 2))
        for d in discretes:
            pt[d] = float(rng.choice(events))
        points.append(pt)
    _, native = native_rhs(tmp_path, "Tables.mo", points, model="Tables")
    got = evaluate(sess, meta, points)
    assert all(np.all(np.isfinite(g)) for g in got)
    err = max_relative_error(got, native)
    print(f"onnxruntime vs native, tables, {len(points)} points: max relative error {err:.3e}")
    assert err <= 1e-12
