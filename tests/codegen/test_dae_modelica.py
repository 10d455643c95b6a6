"""dae-modelica (issue 7): the DAE after structural analysis, printed as
Modelica (states, algebraics, BLT blocks in causal order, initial
equations, when-clauses), is reparsed and re-simulated by causa to the
same result as the original model, on every simulation fixture of
test-fixtures/sim that reaches the DAE."""

import csv
import io
import re

import pytest

from conftest import ROOT, causa, model_of

SIM = ROOT / "test-fixtures" / "sim"


def settings(path):
    toml = path.with_suffix(".toml")
    out = {}
    for line in toml.read_text().splitlines() if toml.exists() else []:
        key, _, value = line.partition("=")
        if key.strip() in ("stop", "interval", "tolerance"):
            out[key.strip()] = value.strip()
    return out


def simulate(path, model_args, s):
    args = ["simulate", str(path), *model_args]
    for key, flag in [("stop", "--stop"), ("interval", "--interval"), ("tolerance", "--tolerance")]:
        if key in s:
            args += [flag, s[key]]
    r = causa(*args)
    return r, (list(csv.reader(io.StringIO(r.stdout))) if r.returncode == 0 else None)


def columns(rows):
    """{name: values}; the quoted names of the printed flat model
    (`'c.v'`, `der('x')`) read as the original's (`c.v`, `der(x)`)."""
    header = [h.strip().strip('"').replace("'", "") for h in rows[0]]
    data = [[float(v) for v in row] for row in rows[1:] if row]
    return {h: [row[i] for row in data] for i, h in enumerate(header)}


@pytest.mark.parametrize("path", sorted(SIM.glob("*.mo")), ids=lambda p: p.stem)
def test_round_trip_resimulates_to_the_same_result(tmp_path, path):
    model = model_of(path)
    s = settings(path)
    r, original = simulate(path, model, s)
    if original is None:
        pytest.skip("the original does not simulate: " + r.stderr.strip().splitlines()[-1])
    out = tmp_path / "dae"
    g = causa("codegen", str(path), *model, "--target", "dae-modelica", "-o", str(out))
    if g.returncode != 0 and "error[ED" in g.stderr and "error[EC" not in g.stderr:
        pytest.skip("the DAE of code generation is not built: " + g.stderr.splitlines()[0])
    # The features the Modelica targets refuse at their span, never print:
    # a ModelicaStandardTables object (only js/html list `tables`), a
    # function with run-time control flow (a compiled function in the DAE,
    # refused at its declaration), and an expression without a Modelica
    # translation (an external function call the DAE keeps, EC003).
    refused = g.returncode != 0 and (
        ("error[EC001]" in g.stderr and ("table objects" in g.stderr or "compiled function" in g.stderr))
        or "error[EC003]" in g.stderr
    )
    if refused:
        assert f"--> {path}:" in g.stderr, g.stderr
        pytest.skip("refused: " + g.stderr.splitlines()[0])
    assert g.returncode == 0, g.stderr
    (printed,) = out.glob("*.mo")
    text = printed.read_text()
    assert "equation" in text
    # Each BLT block the header counts is printed as a commented block (a
    # model of only discrete equations and when-clauses has none).
    blocks = re.search(r"(\d+) BLT blocks", text)
    assert blocks is not None, text
    if int(blocks.group(1)) > 0:
        assert "// Block 1:" in text
    # The printed model reparses and flattens without errors ...
    chk = causa("check", str(printed))
    assert chk.returncode == 0, chk.stderr + text
    # ... and simulates to the original's result (every variable both have).
    r2, again = simulate(printed, [], s)
    assert again is not None, r2.stderr + text
    a, b = columns(original), columns(again)
    assert a["time"] == pytest.approx(b["time"], rel=1e-12, abs=1e-12)
    common = [n for n in a if n != "time" and n in b]
    assert len(common) >= 1, (list(a), list(b))
    worst = 0.0
    for n in common:
        scale = max(max(abs(v) for v in a[n]), 1e-12)
        worst = max(worst, max(abs(x - y) for x, y in zip(a[n], b[n])) / scale)
    print(f"{path.stem}: {len(common)} variables, max difference {worst:.2e} of each range")
    tol = float(s.get("tolerance", "1e-6"))
    assert worst <= max(100 * tol, 1e-9)


ROUNDTRIP = ROOT / "test-fixtures" / "roundtrip"


@pytest.mark.parametrize("target", ["base-modelica", "dae-modelica"])
@pytest.mark.parametrize("path", sorted(ROUNDTRIP.glob("*.mo")), ids=lambda p: p.stem)
def test_dummy_derivative_round_trip_is_the_same_system(tmp_path, path, target):
    """A model whose index reduction introduces a dummy derivative (issue 7,
    session 19): both Modelica targets print it as the variable 'der(x)',
    and re-analysing the printed text must give the system the original
    integrates: the same tearing (a dummy derivative stays a tearing
    variable) and the same local error test (a dummy derivative is left
    out of it), hence the same steps and, to rounding, the same result.
    Before, 'der(x)' was an ordinary algebraic there: StarInductors' currents
    differed by 6e-6 of their range and its star point voltage (zero but
    for rounding) by all of it; MSL's SMEE_Generator's zero-sequence voltage
    was 0.45 V instead of 1e-18 V, DifferenceAmplifier's re-simulation
    failed."""
    s = settings(path)
    r, original = simulate(path, [], s)
    assert original is not None, r.stderr
    out = tmp_path / target
    g = causa("codegen", str(path), "--target", target, "-o", str(out))
    assert g.returncode == 0, g.stderr
    (printed,) = out.glob("*.mo")
    text = printed.read_text()
    # The dummy derivative is printed as a variable of its own.
    assert re.search(r"^\s*Real 'der\(", text, re.M), text
    r2, again = simulate(printed, [], s)
    assert again is not None, r2.stderr + text
    a, b = columns(original), columns(again)
    assert a["time"] == pytest.approx(b["time"], rel=1e-12, abs=1e-12)
    common = [n for n in a if n != "time" and n in b]
    assert len(common) == len(a) - 1, (list(a), list(b))
    worst = 0.0
    for n in common:
        scale = max(max(abs(v) for v in a[n]), 1e-12)
        worst = max(worst, max(abs(x - y) for x, y in zip(a[n], b[n])) / scale)
    print(f"{path.stem} via {target}: {len(common)} variables, max difference {worst:.2e} of each range")
    assert worst <= 1e-12


@pytest.mark.parametrize("target", ["base-modelica", "dae-modelica"])
@pytest.mark.parametrize("fixture", ["CompiledFunctions", "Externals"])
def test_compiled_functions_resimulate_to_the_same_result(tmp_path, target, fixture):
    """Compiled functions (context 1.7) printed as Modelica functions, one
    per output (the `modelica` filter): while loops, a for loop with a
    run-time bound, return, assert, run-time indexing, and the external
    functions of ModelicaRandom and ModelicaFFT as functions with an
    external clause. causa reparses the text and simulates it to the
    original's result: every variable equal to the last bit (the same
    bodies, run by the same interpreter)."""
    from conftest import FIXTURES

    path = FIXTURES / f"{fixture}.mo"
    s = {"stop": "1", "interval": "0.1", "tolerance": "1e-10"}
    r, original = simulate(path, [], s)
    assert original is not None, r.stderr
    out = tmp_path / target
    g = causa("codegen", str(path), "--target", target, "-o", str(out))
    assert g.returncode == 0, g.stderr
    (printed,) = out.glob("*.mo")
    text = printed.read_text()
    assert f"function '{fixture}." in text
    r2, again = simulate(printed, [], s)
    assert again is not None, r2.stderr + text
    a, b = columns(original), columns(again)
    common = [n for n in a if n in b]
    assert len(common) == len(a), sorted(set(a) - set(b))
    assert all(a[n] == b[n] for n in common), [n for n in common if a[n] != b[n]]
