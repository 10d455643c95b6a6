#!/usr/bin/env python3
"""Join shards of bench/codegen_breadth.py (--json files of --skip K
--every N runs, or any runs of disjoint models) into the per-target table
of issue 7's breadth acceptance and the fails by target.

  python3 bench/breadth_merge.py A.json B.json ... [--html H.json ...] [--json OUT]

Every file gives the outcomes of the models it completed (those with a
clock entry: a shard stopped part way counts what it finished). --html
files (runs of the html target alone, e.g. the lead's) contribute their
html outcomes only. A (model, target) given twice keeps the later file's
outcome, with a warning. Warns when the files come from different causa
binaries (their SHA-256; files before session 16 have no identity).

Per target, of the models where it was tried: pass / fail / unchecked
(emitted, with no consumer check possible: no native reference, no
consumer here) / refused (a diagnostic naming the feature it cannot
express) / error (codegen failed without such a diagnostic); shares in
percent of that count. Then every fail and error, by target, with its
detail. Standard library only.
"""

import argparse
import collections
import json
import pathlib
import sys

COLUMNS = ["pass", "fail", "unchecked", "refused", "error"]


def kind(o):
    """The outcome's column."""
    if o["status"] == "emitted":
        return o.get("check", "unchecked")
    return "refused" if o["status"] == "refused" else "error"


def load(path, only=None):
    """(identity, {model: [outcomes]}, {model: clock}, [skipped]) of the
    models the file completed."""
    d = json.loads(pathlib.Path(path).read_text())
    complete = {c["model"]: c for c in d.get("clocks", [])}
    if not complete and d.get("models") and d.get("seconds"):
        # A file without clocks (older harness): its models list is what it ran.
        complete = {m: {"model": m} for m in d["models"]}
    by_model = collections.defaultdict(list)
    for o in d["outcomes"]:
        if o["model"] in complete and (only is None or o["target"] in only):
            by_model[o["model"]].append(o)
    skipped = [k for k in d.get("skipped", []) if k["model"] in complete]
    return d.get("binary"), d.get("targets"), by_model, complete, skipped


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("shards", nargs="+", help="codegen_breadth.py --json files")
    ap.add_argument("--html", nargs="*", default=[], help="files whose html outcomes are taken (only those)")
    ap.add_argument("--json", help="write the merged outcomes and the table here")
    ap.add_argument("--fails", type=int, default=0, help="list at most this many fails per target (0: all)")
    args = ap.parse_args()

    outcomes = {}  # (model, target) -> outcome
    models, skipped, seconds = {}, {}, collections.Counter()
    binaries = {}
    order = []
    for path, only in [(p, None) for p in args.shards] + [(p, {"html"}) for p in args.html]:
        identity, targets, by_model, complete, skip = load(path, only)
        key = (identity or {}).get("sha256") or "(no identity: written before session 16)"
        binaries.setdefault(key, []).append(path)
        for t in targets or []:
            if t not in order and (only is None or t in only):
                order.append(t)
        for model, outs in by_model.items():
            models.setdefault(model, path)
            for o in outs:
                k = (model, o["target"])
                if k in outcomes:
                    print(f"warning: {model} {o['target']} in two files; {path}'s outcome kept", file=sys.stderr)
                outcomes[k] = o
                if o["target"] not in order:
                    order.append(o["target"])
        for model, clock in complete.items():
            for t, v in clock.items():
                if t != "model" and isinstance(v, (int, float)) and (only is None or t in only):
                    seconds[t] += v
        for k in skip:
            skipped[k["model"]] = k["why"]
    if len(binaries) > 1:
        print("warning: the files come from different causa binaries:", file=sys.stderr)
        for key, paths in binaries.items():
            print(f"  {key[:16] if len(key) == 64 else key}: {', '.join(paths)}", file=sys.stderr)

    table = collections.OrderedDict((t, collections.Counter()) for t in order)
    fails = collections.defaultdict(list)
    for (model, target), o in sorted(outcomes.items()):
        c = kind(o)
        table[target][c] += 1
        if c in ("fail", "error"):
            fails[target].append((model, c, o.get("detail", "")))
    print(f"{len(models)} models ({len(skipped)} not simulated natively: their simulation-based checks are "
          f"unchecked), {len(args.shards) + len(args.html)} files\n")
    print(f"{'target':<14} {'tried':>5} " + " ".join(f"{c:>14}" for c in COLUMNS) + f" {'seconds':>8}")
    for t, c in table.items():
        n = sum(c.values())
        cells = " ".join(f"{c[k]:>5} {100 * c[k] / n if n else 0:>6.1f} %" for k in COLUMNS)
        print(f"{t:<14} {n:>5} {cells} {seconds.get(t, 0):>8.0f}")
    for t in order:
        if not fails[t]:
            continue
        print(f"\n{t}: {len(fails[t])} fail/error")
        for model, c, detail in fails[t][: args.fails or None]:
            print(f"  {c:<5} {model}: {detail[:300]}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({
            "files": args.shards + args.html, "binaries": {k: v for k, v in binaries.items()},
            "models": sorted(models), "skipped": skipped,
            "table": {t: dict(c) for t, c in table.items()}, "seconds": dict(seconds),
            "outcomes": [outcomes[k] for k in sorted(outcomes)]}, indent=1))


if __name__ == "__main__":
    main()
