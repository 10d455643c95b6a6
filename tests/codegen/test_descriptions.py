"""A model's description goes into each target's header comment: one of
several lines holding the comment's own terminators (`*/`, `//`) must not
end the comment early, and a model without states must compile under the
check's warnings (EngineThrottleControl's two-line description broke the js
module; ShiftSample's event pass read an uninitialized state copy at -O1)."""

import shutil
import subprocess

import pytest

from conftest import FIXTURES, causa, generate


@pytest.mark.skipif(shutil.which("node") is None, reason="no node on PATH")
def test_js_module_with_a_two_line_description_parses(tmp_path):
    out = generate(tmp_path, "Described.mo", "js")
    (module,) = out.glob("*.js")
    r = subprocess.run(["node", "--check", str(module)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("level", ["-O1", "-O2"])
def test_embedded_c_without_states_compiles_cleanly(tmp_path, level):
    out = generate(tmp_path, "Described.mo", "embedded-c")
    for source in sorted(out.glob("*.c")):
        r = subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", level, "-c", str(source),
                            "-o", str(tmp_path / (source.stem + ".o"))], capture_output=True, text=True, cwd=out)
        assert r.returncode == 0, r.stderr


def test_julia_header_is_one_comment_line(tmp_path):
    # julia-mtk refuses `when`: the same description on a continuous model.
    text = (FIXTURES / "Described.mo").read_text()
    head = text[: text.index("  Real y;")]
    source = tmp_path / "Described.mo"
    source.write_text(head + "  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;\nend Described;\n")
    r = causa("codegen", str(source), "--target", "julia-mtk", "-o", str(tmp_path / "jl"))
    assert r.returncode == 0, r.stderr
    (model,) = (tmp_path / "jl").glob("*.jl")
    first = model.read_text().splitlines()[0]
    assert first.startswith("# Described: A description of two lines that holds */ and //")
