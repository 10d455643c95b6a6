#!/usr/bin/env python3
"""Modelica-Compliance at `causa check --stage flatten`, per MLS chapter.

Reads the shouldPass labels from `bench/compliance_inventory.py --json`
and runs `causa check --stage flatten --model M --lib ROOT` for each test
(one process per test, in parallel). A shouldPass=true test is *accepted*
when the exit status is 0; a shouldPass=false test is *rejected* when the
exit status is 1 (the model has errors, diagnostics printed). Any other
status (101: a panic; 2: usage/I-O) is counted separately as a crash.

Usage:
    python3 bench/compliance_flatten.py --inventory INV.json [--causa BIN]
        [--jobs N] [--limit N] [--json OUT]
"""

from __future__ import annotations

import argparse
import collections
import concurrent.futures as cf
import json
import os
import subprocess
import sys
import time


# Rumoca 0.10.2 on the same suite through its DAE stage (issue 3's
# measurement): shouldPass accepted, shouldFail rejected, in percent.
RUMOCA = (67.0, 76.0)


def chapter(sections: list[str]) -> str:
    if not sections:
        return "?"
    return sections[0].split(".")[0]


def run(causa: str, root: str, model: str) -> tuple[int, str]:
    try:
        p = subprocess.run(
            [causa, "check", "--stage", "flatten", "--model", model, "--lib", root],
            capture_output=True,
            text=True,
            timeout=60,
        )
    except subprocess.TimeoutExpired:
        return -1, "timeout"
    first = next((l for l in p.stderr.splitlines() if l.startswith(("error", "thread"))), "")
    return p.returncode, first


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--inventory", required=True)
    ap.add_argument("--causa", default="target/release/causa")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--limit", type=int)
    ap.add_argument("--json")
    a = ap.parse_args()
    inv = json.load(open(a.inventory))
    suite = inv["suite"]
    root = os.path.dirname(suite.rstrip("/"))
    tests = inv["tests"][: a.limit] if a.limit else inv["tests"]
    t0 = time.perf_counter()
    with cf.ThreadPoolExecutor(a.jobs) as ex:
        results = list(ex.map(lambda t: run(a.causa, root, t["model"]), tests))
    rows: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    out = []
    for t, (rc, first) in zip(tests, results):
        ch = chapter(t["sections"])
        kind = "true" if t["shouldPass"] else "false"
        good = rc == 0 if t["shouldPass"] else rc == 1
        crash = rc not in (0, 1)
        for key in (ch, "total"):
            rows[key][f"{kind}_n"] += 1
            rows[key][f"{kind}_ok"] += int(good)
            rows[key]["crash"] += int(crash)
        out.append({"model": t["model"], "shouldPass": t["shouldPass"], "chapter": ch,
                    "exit": rc, "ok": good, "first_error": first})

    def pct(k, n):
        return f"{100 * k / n:5.1f}%" if n else "    -"

    keys = sorted((k for k in rows if k != "total"), key=lambda k: (not k.isdigit(), int(k) if k.isdigit() else 0, k))
    print(f"{'chapter':>8} {'pass n':>7} {'accepted':>9} {'fail n':>7} {'rejected':>9} {'crash':>6}")
    for k in keys + ["total"]:
        r = rows[k]
        print(f"{k:>8} {r['true_n']:>7} {pct(r['true_ok'], r['true_n']):>9} {r['false_n']:>7} "
              f"{pct(r['false_ok'], r['false_n']):>9} {r['crash']:>6}")
    r = rows["total"]
    print(f"{'rumoca':>8} {r['true_n']:>7} {RUMOCA[0]:>8.1f}% {r['false_n']:>7} {RUMOCA[1]:>8.1f}%"
          "   (rumoca 0.10.2 through its DAE stage, measured for issue 3; totals only)")
    print(f"{len(tests)} tests in {time.perf_counter() - t0:.1f} s")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": {k: dict(v) for k, v in rows.items()}, "tests": out}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
