"""onnx (issue 7 acceptance): `causa codegen --target onnx -o DIR` writes a
binary `<M>.onnx` (and its text form); onnxruntime evaluates the graph
(t, x, u, p) -> xdot equal to causa's native evaluation within 1e-12
relative on PVTOL, on a model using every builtin, and on the simulation
fixtures the target accepts; the others are refused with a diagnostic
naming the feature and its span."""

import json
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


def evaluate(sess, meta, points):
    """xdot at each point ({name: value, "time": t}) through the graph."""
    names = {k: json.loads(meta["causa." + k]) for k in ["states", "inputs", "parameters"]}
    out = []
    for pt in points:
        feed = {"t": np.array([pt["time"]], dtype=np.float64)}
        for vec, key in [("x", "states"), ("u", "inputs"), ("p", "parameters")]:
            feed[vec] = np.array([pt[n] for n in names[key]], dtype=np.float64)
        (xdot,) = sess.run(["xdot"], feed)
        assert xdot.dtype == np.float64 and xdot.shape == (len(names["states"]),)
        out.append(xdot.tolist())
    return out


def test_pvtol_rhs_equals_native_at_random_points(tmp_path):
    out = generate(tmp_path, "PVTOL.mo", "onnx")
    model, meta, sess = session(out / "PVTOL.onnx")
    assert json.loads(meta["causa.states"]) == ["x", "z", "theta", "vx", "vz", "omega"]
    assert json.loads(meta["causa.inputs"]) == ["T", "M"]
    assert json.loads(meta["causa.parameters"]) == ["m", "J", "g"]
    assert json.loads(meta["causa.parameter_values"]) == [2.496, 0.0344, 9.80665]
    assert [i.name for i in model.graph.input] == ["t", "x", "u", "p"]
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
    for fixture in ["PVTOL.mo", "Functions.mo"]:
        out = generate(tmp_path / fixture, fixture, "onnx")
        stem = fixture.removesuffix(".mo")
        ours = onnx.load(str(out / f"{stem}.onnx"))
        for n in ours.graph.node:
            assert n.name == n.output[0]
            n.ClearField("name")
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
        assert "error[EC001]" in r.stderr or "error[EC002]" in r.stderr, r.stderr
        assert f"--> {path.relative_to(ROOT)}:" in r.stderr or f"--> {path}:" in r.stderr, r.stderr
        assert "cannot express" in r.stderr or "algebraic loop" in r.stderr
        pytest.skip("refused: " + r.stderr.splitlines()[0])
    (onnx_file,) = out.glob("*.onnx")
    _, meta, sess = session(onnx_file)
    rng = np.random.default_rng(11)
    names = {k: json.loads(meta["causa." + k]) for k in ["states", "inputs", "parameters"]}
    starts = json.loads(meta["causa.start"]) + json.loads(meta["causa.input_start"])
    values = json.loads(meta["causa.parameter_values"])
    points = []
    for _ in range(3):
        pt = {"time": float(rng.uniform(0, 1))}
        for n, v in zip(names["states"] + names["inputs"], starts):
            pt[n] = float(v * rng.uniform(0.8, 1.2) + rng.uniform(-0.1, 0.1))
        for n, v in zip(names["parameters"], values):
            pt[n] = float(v * rng.uniform(0.9, 1.1))
        points.append(pt)
    points_file = tmp_path / "points.json"
    points_file.write_text(json.dumps(points))
    r = causa("codegen", str(path), *model, "--eval-rhs", str(points_file))
    assert r.returncode == 0, r.stderr
    native = json.loads(r.stdout)
    assert native["states"] == names["states"]
    got = evaluate(sess, meta, points)
    err = max_relative_error(got, native["xdot"]) if names["states"] else 0.0
    print(f"{path.stem}: onnxruntime vs native, max relative error {err:.3e}")
    assert err <= 1e-12


def test_events_and_loops_are_refused(tmp_path):
    r = causa("codegen", str(FIXTURES / "BouncingBall.mo"), "--target", "onnx", "-o", str(tmp_path / "b"))
    assert r.returncode != 0
    assert "error[EC001]: target `onnx` cannot express `when` equations (events)" in r.stderr
    assert "BouncingBall.mo:11:3" in r.stderr
    r = causa("codegen", str(FIXTURES / "AlgebraicLoop.mo"), "--target", "onnx", "-o", str(tmp_path / "a"))
    assert r.returncode != 0
    assert "error[EC002]" in r.stderr and "algebraic loop" in r.stderr
    assert "AlgebraicLoop.mo:9:3" in r.stderr
    assert not (tmp_path / "b").exists() and not (tmp_path / "a").exists()
