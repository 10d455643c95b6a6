#!/usr/bin/env python3
"""Write the seed corpus for the fuzz targets into fuzz/corpus/<target>/.

Seeds are small Modelica snippets cut from the MSL plus the parse fixtures of
test-fixtures/parse. The corpus is generated, never committed (.gitignore).

    python3 fuzz/seed_corpus.py [MSL_DIR] [--count N]

MSL_DIR defaults to $CAUSA_MSL, then ~/causa-data/msl. Cuts are chosen with a
fixed random seed, so the same MSL gives the same corpus.
"""

import argparse
import hashlib
import os
import random
import re
from pathlib import Path

FUZZ = Path(__file__).resolve().parent
REPO = FUZZ.parent
TARGETS = ["parse_lower", "format"]
MAX_BYTES = 4096

# A line that opens a class definition: where a snippet is cut to start.
CLASS_START = re.compile(
    r"^\s*(?:(?:encapsulated|partial|final|replaceable|redeclare|inner|outer|expandable|impure|pure|operator)\s+)*"
    r"(?:model|block|connector|record|package|function|type|class)\s+\w+"
)


def msl_files(root: Path) -> list[Path]:
    files = []
    for part in ["Modelica", "ModelicaServices", "Complex.mo"]:
        p = root / part
        if p.is_file():
            files.append(p)
        elif p.is_dir():
            files.extend(sorted(p.rglob("*.mo")))
    return files


def snippets(path: Path, rng: random.Random):
    """Yield a few cuts from one file: a whole small class or a line window."""
    text = path.read_text(encoding="utf-8", errors="replace")
    if len(text.encode()) <= MAX_BYTES:
        yield text
        return
    lines = text.splitlines(keepends=True)
    starts = [i for i, line in enumerate(lines) if CLASS_START.match(line)]
    for start in rng.sample(starts, min(2, len(starts))):
        # The class up to its `end Name;`, or a window when it is too long.
        name = CLASS_START.match(lines[start]).group(0).split()[-1]
        end_re = re.compile(rf"^\s*end\s+{re.escape(name)}\s*;")
        out = []
        for line in lines[start:]:
            out.append(line)
            if end_re.match(line) or sum(map(len, out)) > MAX_BYTES:
                break
        yield "".join(out)
    # One arbitrary window: often cuts a construct in half, which is good.
    at = rng.randrange(len(lines))
    yield "".join(lines[at : at + rng.randrange(3, 40)])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("msl", nargs="?", default=os.environ.get("CAUSA_MSL", str(Path.home() / "causa-data/msl")))
    ap.add_argument("--count", type=int, default=400, help="MSL files to cut from")
    args = ap.parse_args()
    rng = random.Random(4_1_0)
    seeds = []
    for fixture in sorted((REPO / "test-fixtures").rglob("*.mo")):
        seeds.append(fixture.read_bytes())
    files = msl_files(Path(args.msl))
    if not files:
        print(f"no MSL under {args.msl}: seeding from test-fixtures only")
    for path in rng.sample(files, min(args.count, len(files))):
        for snippet in snippets(path, rng):
            seeds.append(snippet.encode()[:MAX_BYTES])
    for target in TARGETS:
        out = FUZZ / "corpus" / target
        out.mkdir(parents=True, exist_ok=True)
        for seed in seeds:
            (out / hashlib.sha1(seed).hexdigest()).write_bytes(seed)
    print(f"{len(set(seeds))} seeds in {FUZZ / 'corpus'}/{{{','.join(TARGETS)}}}")


if __name__ == "__main__":
    main()
