#!/usr/bin/env python3
"""Baseline: time rumoca's per-file parse of the Modelica Standard Library.

The file set is exactly:
  * every ``*.mo`` under ``<root>/Modelica/``
  * every ``*.mo`` under ``<root>/ModelicaServices/``
  * ``<root>/Complex.mo``

All texts are read into memory first; only the rumoca calls are timed, one
file after another on the calling thread.  Each file is handed to
``rumoca.validate_source(text, filename=...)`` without a ``model=`` argument,
which in rumoca 0.10.2 parses the file and runs its lint pass
(naming-convention / missing-documentation / magic-number / external-purity
warnings); no name lookup or flattening happens without a model.  rumoca's
Python API has no parse-only entry point.  ``--api format`` instead times
``rumoca.format(text, filename=...)`` (parse + pretty-print, raises on a
syntax error), a second data point for the parser's cost.

MB means 10**6 bytes of UTF-8 source.

Usage:
    python3 bench/rumoca_parse.py [MSL_ROOT] [--json OUT] [--repeat N]
                                  [--api validate_source|format]

MSL_ROOT defaults to $CAUSA_MSL.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path


def msl_files(root: Path) -> list[Path]:
    files: list[Path] = []
    for sub in ("Modelica", "ModelicaServices"):
        d = root / sub
        if not d.is_dir():
            sys.exit(f"error: {d} is not a directory (is {root} an MSL root?)")
        files.extend(p for p in d.rglob("*.mo") if p.is_file())
    complex_mo = root / "Complex.mo"
    if not complex_mo.is_file():
        sys.exit(f"error: {complex_mo} not found")
    files.append(complex_mo)
    return sorted(files)


def diag_headline(msg: str) -> str:
    """The headline of a miette-rendered rumoca message (the wrapped "×" text)."""
    lines = msg.splitlines()
    for i, line in enumerate(lines):
        s = line.strip()
        if s.startswith("×"):
            parts = [s.lstrip("× ").strip()]
            for cont in lines[i + 1:]:
                c = cont.strip()
                if c.startswith("│ ") and len(c) > 2 and not c[2:].lstrip()[:1] in ("", "·"):
                    parts.append(c[2:].strip())  # wrapped continuation of the headline
                else:
                    break
            return " ".join(parts)
    return msg.strip().splitlines()[0] if msg.strip() else ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", nargs="?", default=os.environ.get("CAUSA_MSL"),
                    help="MSL root directory (default: $CAUSA_MSL)")
    ap.add_argument("--json", metavar="OUT", help="write figures as JSON to OUT")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run the whole timed pass N times; report the fastest "
                         "(and the median) (default 1)")
    ap.add_argument("--api", choices=("validate_source", "format"), default="validate_source",
                    help="rumoca entry point to time (default validate_source)")
    args = ap.parse_args()
    if not args.root:
        ap.error("no MSL root given and $CAUSA_MSL is unset")

    import rumoca  # imported here so --help works without it

    root = Path(args.root).resolve()
    paths = msl_files(root)

    # Read everything up front so I/O is not timed.
    sources: list[tuple[str, str]] = []
    total_bytes = 0
    for p in paths:
        raw = p.read_bytes()
        total_bytes += len(raw)
        text = raw.decode("utf-8")
        if text.startswith("\ufeff"):
            text = text[1:]
        sources.append((p.relative_to(root).as_posix(), text))

    # Warm-up on a tiny input so lazy initialisation inside the extension is not timed.
    rumoca.validate_source("model W Real x; end W;", filename="W.mo")

    best_wall = None
    best_cpu = None
    passes: list[float] = []
    error_files: dict[str, str] = {}
    for _ in range(max(1, args.repeat)):
        wall = 0.0
        cpu = 0.0
        errs: dict[str, str] = {}
        validate = rumoca.validate_source
        fmt = rumoca.format
        use_format = args.api == "format"
        for rel, text in sources:
            if use_format:
                err = None
                c0 = time.process_time()
                t0 = time.perf_counter()
                try:
                    fmt(text, filename=rel)
                except Exception as e:  # rumoca raises RuntimeError on syntax errors
                    err = e
                t1 = time.perf_counter()
                c1 = time.process_time()
                if err is not None:
                    errs[rel] = diag_headline(str(err))
            else:
                c0 = time.process_time()
                t0 = time.perf_counter()
                diags = validate(text, filename=rel)
                t1 = time.perf_counter()
                c1 = time.process_time()
                bad = [d for d in diags if str(d.level).lower() == "error"]
                if bad:
                    errs[rel] = diag_headline(bad[0].message)
            wall += t1 - t0
            cpu += c1 - c0
        passes.append(wall)
        if best_wall is None or wall < best_wall:
            best_wall, best_cpu = wall, cpu
        error_files = errs

    mb = total_bytes / 1e6
    result = {
        "tool": "rumoca",
        "rumoca_version": rumoca.version(),
        "api": f"rumoca.{args.api}(text, filename=rel)",
        "root": str(root),
        "files": len(sources),
        "bytes": total_bytes,
        "mb": round(mb, 3),
        "seconds": round(best_wall, 4),
        "cpu_seconds": round(best_cpu, 4),
        "mb_per_s": round(mb / best_wall, 3) if best_wall else None,
        "repeat": max(1, args.repeat),
        "pass_seconds": [round(x, 4) for x in passes],
        "median_mb_per_s": round(mb / statistics.median(passes), 3),
        "files_with_errors": len(error_files),
        "error_files": error_files,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
    }

    print(f"rumoca {result['rumoca_version']}  api={args.api}  root={root}")
    print(f"files:             {result['files']}")
    print(f"total MB:          {mb:.3f}  ({total_bytes} bytes)")
    print(f"seconds:           {best_wall:.4f}  (cpu {best_cpu:.4f})"
          + (f"  best of {args.repeat}" if args.repeat > 1 else ""))
    print(f"MB/s:              {result['mb_per_s']}"
          + (f"  (median pass {result['median_mb_per_s']})" if len(passes) > 1 else ""))
    print(f"files with errors: {len(error_files)}")
    for rel, msg in sorted(error_files.items()):
        print(f"  {rel}: {msg}")

    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
