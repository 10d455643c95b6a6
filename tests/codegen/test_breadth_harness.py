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


BUSY = "import time\nt = time.time()\nwhile time.time() - t < 30: pass\n"


def test_cpu_time_limit_stops_a_computing_process_not_a_waiting_one():
    """--cpu-time: run's limit is the child's CPU seconds. A busy loop of
    30 s is stopped after its 1 s of CPU (exit 124, the stderr saying so);
    a process that sleeps 2 s (no CPU) outlives a 1 s limit and ends
    normally."""
    import sys
    import time

    h = harness()
    h.CPU_TIME[0] = True
    try:
        t0 = time.monotonic()
        r = h.run([sys.executable, "-c", BUSY], timeout=1)
        assert r.returncode == 124, (r.returncode, r.stderr)
        assert "of CPU time" in r.stderr
        assert time.monotonic() - t0 < 25
        r = h.run([sys.executable, "-c", "import time; time.sleep(2); print('slept')"], timeout=1)
        assert r.returncode == 0 and r.stdout.strip() == "slept", (r.returncode, r.stderr)
    finally:
        h.CPU_TIME[0] = False
    # Without --cpu-time the same limit is wall time.
    r = h.run([sys.executable, "-c", "import time; time.sleep(3)"], timeout=1)
    assert r.returncode == 124 and "timed out after 1 s" in r.stderr


def test_worker_cpu_seconds_grow_with_its_computation():
    """The worker's CPU seconds from /proc (its --check-timeout budget with
    --cpu-time) grow while it computes and not while it waits."""
    import subprocess
    import sys
    import time

    h = harness()
    w = h.Worker("/tmp")
    # 1 s of CPU (whatever the load), then a line, then a wait.
    w.proc = subprocess.Popen([sys.executable, "-c", "import time\nwhile time.process_time() < 1.0: pass\n"
                               "print('busy', flush=True)\ntime.sleep(3)\n"], stdout=subprocess.PIPE, text=True)
    try:
        assert w.proc.stdout.readline().strip() == "busy"
        busy = w._cpu()
        time.sleep(1.0)
        idle = w._cpu()
        assert 0.95 <= busy <= 1.5, busy
        assert idle - busy < 0.2, (busy, idle)
    finally:
        w.proc.kill()
        w.proc.wait()


def test_a_jump_sampled_from_opposite_sides_agrees_a_slope_does_not():
    """An angle through its branch cut (atan2 of a rounding zero: SMPM_NoLoad's
    toDeg.u at t = 0.015 is +π natively, -π re-simulated): b holds +π at the
    jump's sample, a -π; either is the value there, so they agree. A value
    at neither side's limit differs; so does a wrong sample of a steep
    continuous series (tanh over a few samples: its one-sided
    extrapolations differ, but b's sample is at neither, it is between)."""
    import math

    import numpy as np

    h = harness()
    t = [k * 1e-4 for k in range(300)]
    k0 = 150
    ang = [((tk - t[k0]) * 100.0) % (2 * math.pi) - math.pi for tk in t]
    ang[k0] = math.pi  # b: the right-hand limit at the cut
    b = {"time": t, "u": list(ang), "s": [math.tanh((tk - t[k0]) * 1e4) for tk in t]}
    a = {"time": t, "u": list(ang), "s": list(b["s"])}
    a["u"][k0] = -math.pi  # a: the left-hand limit
    worst, compared = h.compare_results(a, b, ["u"], 1e-3)
    assert compared == 300 and worst == 0.0, worst
    # A value at neither side's limit still differs.
    a["u"][k0] = 0.5
    worst, _ = h.compare_results(a, b, ["u"], 1e-3)
    assert worst > 0.1
    # A steep continuous series: a wrong sample differs.
    a["s"][k0] = b["s"][k0] + 0.5
    worst, _ = h.compare_results(a, b, ["s"], 1e-3)
    assert worst > 0.1, worst
    assert not np.any(h.jump_sides(np.array(a["s"]), np.array(b["s"]),
                                   np.arange(300).reshape(300, 1), 1e-3, 0.1))


def test_the_worst_difference_is_located():
    """compare_results' stats name the series, time and both values of
    the worst difference (the details' "worst ... at t = ...")."""
    h = harness()
    t = [0.0, 0.1, 0.2, 0.3]
    b = {"time": t, "x": [0.0, 1.0, 2.0, 3.0], "y": [1.0, 1.0, 1.0, 1.0]}
    a = {"time": t, "x": [0.0, 1.0, 2.0, 3.0], "y": [1.0, 1.0, 1.5, 1.0]}
    stats = {}
    worst, compared = h.compare_results(a, b, ["x", "y"], 1e-3, stats=stats)
    assert worst == 0.5 and compared == 8
    assert stats["worst_at"] == ("y", 0.2, 1.5, 1.0)
    assert h.worst_at(stats) == " (worst y at t = 0.2: 1.5 against 1)"
