"""html (issue 6 acceptance): the standalone HTML simulators of the
bouncing ball and PVTOL, loaded offline in Debian's headless chromium
(playwright-core), simulate on load, draw every shown series on the uPlot
canvas, match `causa simulate` at the output points, and re-run when a
slider moves."""

import csv
import io
import json
import os
import pathlib
import shutil
import subprocess

import pytest

from conftest import FIXTURES, ROOT, causa, generate

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
PLAYWRIGHT = ROOT / "webview" / "node_modules" / "playwright-core"
pytestmark = pytest.mark.skipif(
    shutil.which("node") is None or not pathlib.Path(CHROMIUM).exists() or not PLAYWRIGHT.exists(),
    reason="needs node, /usr/bin/chromium and webview/node_modules (npm ci in webview/)",
)
CHECK = pathlib.Path(__file__).with_name("html_check.mjs")


def drive(page, slider=None):
    args = ["node", str(CHECK), str(page)] + ([slider] if slider else [])
    r = subprocess.run(args, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["errors"] == [], out["errors"]
    assert out["requests"] == [], "the page must work offline"
    return out


def native(fixture, names, stop, interval, extra=()):
    """`causa simulate` of the fixture at the page's output points: {name: [values]}."""
    r = causa("simulate", str(FIXTURES / fixture), "--stop", repr(stop), "--interval", repr(interval),
              "--tolerance", "1e-10", *extra)
    assert r.returncode == 0, r.stderr
    rows = list(csv.reader(io.StringIO(r.stdout)))
    header = [h.strip().strip('"') for h in rows[0]]
    data = [[float(v) for v in row] for row in rows[1:] if row]
    cols = {h: [row[i] for row in data] for i, h in enumerate(header)}
    return cols["time"], {n: cols[n] for n in names}


def agree(page_result, fixture, stop, interval):
    """Max over series of max_k |page - native| / max_k |native| at the
    output points both have."""
    names = page_result["names"]
    t_nat, nat = native(fixture, names, stop, interval)
    index = {round(t, 9): k for k, t in enumerate(t_nat)}
    worst = 0.0
    compared = 0
    for i, name in enumerate(names):
        scale = max(abs(v) for v in nat[name]) or 1.0
        for t, v in zip(page_result["time"], page_result["columns"][i]):
            k = index.get(round(t, 9))
            if k is None:
                continue
            compared += 1
            worst = max(worst, abs(v - nat[name][k]) / scale)
    assert compared >= len(names) * 10, "too few common output points"
    return worst


def test_bouncing_ball_page_matches_causa_simulate_and_reruns(tmp_path):
    page = generate(tmp_path, "BouncingBall.mo", "html") / "BouncingBall.html"
    text = page.read_text()
    assert "<script src" not in text and "<link" not in text and "http" not in text.split("</script>")[-1]
    out = drive(page, slider="e")
    first = out["first"]
    assert first["title"].startswith("BouncingBall")
    assert set(first["sliders"]) == set(first["parameters"]) == {"e", "g"}
    res = first["result"]
    assert res["events"], "the ball bounces"
    # Every shown series is drawn: pixels of its colour on the canvas.
    assert first["drawn"] and all(n > 50 for n in first["drawn"].values()), first["drawn"]
    err = agree(res, "BouncingBall.mo", res["time"][-1], res["time"][1] - res["time"][0])
    print(f"bouncing ball: HTML simulator vs causa simulate: max error {err:.2e} of each series' range; "
          f"first run {out['first_run_ms']} ms, re-run {out['rerun_ms']} ms")
    assert err <= 1e-6
    second = out["second"]["result"]
    i = out["second"]["parameters"].index("e")
    assert second["p"][i] == pytest.approx(out["moved"])
    assert second["columns"] != res["columns"], "moving the slider re-ran the model"
    assert all(n > 50 for n in out["second"]["drawn"].values())


def test_pvtol_page_matches_causa_simulate_and_the_climb(tmp_path):
    page = generate(tmp_path, "PVTOL.mo", "html") / "PVTOL.html"
    out = drive(page, slider="T")
    res = out["first"]["result"]
    err = agree(res, "PVTOL.mo", res["time"][-1], res["time"][1] - res["time"][0])
    print(f"PVTOL: HTML simulator vs causa simulate: max error {err:.2e} of each series' range")
    assert err <= 1e-6
    # After the thrust slider moved: theta stays 0, z = (T/m - g) t^2 / 2.
    second = out["second"]["result"]
    T = second["u"][0]
    assert T == pytest.approx(out["moved"]) and T != 0
    m, g = 2.496, 9.80665
    z = second["columns"][second["names"].index("z")]
    worst = max(abs(zz - 0.5 * (T / m - g) * t * t) for t, zz in zip(second["time"], z))
    assert worst <= 1e-9 * max(1.0, max(abs(v) for v in z))
