"""A small fixed-step simulator of the Python targets' hybrid interface
(template context 1.8): the right-hand side with the discretes held,
zero crossings located by bisection, sample(...) instants hit exactly and
the emitted event iteration (`update`) at every event. It drives the
emitted functions only, so its result compared with `causa simulate`
checks the interface end to end (tests/codegen/test_hybrid.py)."""

import math

import numpy as np


class Api:
    """The emitted module seen through one signature: rhs(t, x, d) and
    indicators(t, x, d) at fixed u, p; the event functions as emitted."""

    def __init__(self, rhs, indicators, mod, u, p):
        self.rhs, self.indicators, self.mod, self.u, self.p = rhs, indicators, mod, u, p

    def conditions(self, t, x, d):
        return np.asarray(self.mod.conditions(t, x, d, self.u, self.p), dtype=float).ravel()

    def update(self, t, x, d, cond, time_event):
        x, d, cond, status = self.mod.update(t, x, d, self.u, self.p, cond, time_event)
        assert int(status) == 0, f"the event iteration at t = {t} ended with status {int(status)}"
        return np.asarray(x, dtype=float).ravel(), np.asarray(d, dtype=float).ravel()

    def initial(self, t, x):
        # The initialization (MLS 8.6): the initial equations solved from
        # the start values x, the discretes and the initial event.
        x, d, status, message = self.mod.initialize(t, x, self.u, self.p)
        assert int(status) == 0, message
        return np.asarray(x, dtype=float).ravel(), np.asarray(d, dtype=float).ravel()

    def is_time_event(self, t, x, d):
        return bool(self.mod.is_time_event(t, x, d, self.u, self.p))

    def next_time_event(self, t, x, d):
        return float(self.mod.next_time_event(t, x, d, self.u, self.p))


def _rk4(api, t, x, d, h):
    k1 = api.rhs(t, x, d)
    k2 = api.rhs(t + h / 2, x + h / 2 * k1, d)
    k3 = api.rhs(t + h / 2, x + h / 2 * k2, d)
    k4 = api.rhs(t + h, x + h * k3, d)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def simulate(api, x0, t0, t1, h, outputs):
    """(x, d) at each output time (the values after any event there)."""
    x, d = api.initial(t0, np.asarray(x0, dtype=float))
    cond = api.conditions(t0, x, d)
    if api.is_time_event(t0, x, d):
        x, d = api.update(t0, x, d, cond, True)
        cond = api.conditions(t0, x, d)
    t = t0
    out = []
    outputs = list(outputs)
    k = 0
    while k < len(outputs) and outputs[k] <= t0:
        out.append((x.copy(), d.copy()))
        k += 1
    tnext = api.next_time_event(t, x, d)
    while k < len(outputs):
        target = min(t + h, tnext, outputs[k])
        xn = _rk4(api, t, x, d, target - t)
        e0, e1 = api.indicators(t, x, d), api.indicators(target, xn, d)
        changed = (np.any((e0 > 0) != (e1 > 0)) if len(e0) else False) or not np.array_equal(
            api.conditions(target, xn, d), cond)
        if changed:
            # The first instant where a relation changes, to 1e-12.
            lo, hi = t, target
            while hi - lo > 1e-12 * max(1.0, abs(hi)):
                mid = (lo + hi) / 2
                xm = _rk4(api, t, x, d, mid - t)
                em = api.indicators(mid, xm, d)
                if (len(em) and np.any((e0 > 0) != (em > 0))) or not np.array_equal(api.conditions(mid, xm, d), cond):
                    hi = mid
                else:
                    lo = mid
            xe = _rk4(api, t, x, d, hi - t)
            x, d = api.update(hi, xe, d, cond, api.is_time_event(hi, xe, d))
            t = hi
        else:
            x, t = xn, target
            if t == tnext or api.is_time_event(t, x, d):
                x, d = api.update(t, x, d, cond, True)
        cond = api.conditions(t, x, d)
        tnext = api.next_time_event(t, x, d)
        while k < len(outputs) and outputs[k] <= t + 1e-13:
            out.append((x.copy(), d.copy()))
            k += 1
    return out
