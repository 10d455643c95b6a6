"""The breadth harness's own helpers (bench/codegen_breadth.py)."""

import importlib.util
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]


def harness():
    spec = importlib.util.spec_from_file_location("codegen_breadth", ROOT / "bench" / "codegen_breadth.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_output_interval_is_the_grid_not_an_event_cluster():
    """A 2e-4 s grid over 0.1 s whose first rows hold clusters of events
    2.4e-11 to 2.9e-11 s apart (SinglePhaseTwoLevel_RL's commutations, each
    instant twice): the interval is the grid's, though the clusters
    outnumber it in the first 200 rows."""
    grid = [k * 2e-4 for k in range(501)]
    events = []
    for k in range(1, 40):
        t0 = k * 2e-4 + 1e-4
        for j in range(4):
            t = t0 + j * (2.4e-11 + 1e-12 * (j % 3))
            events += [t, t]
    times = sorted(grid + events)
    h = harness()
    assert h.output_interval(times) == 2e-4
    assert h.output_interval([0.0, 1.0]) == 1.0
    assert h.output_interval([0.0]) == 0.0
