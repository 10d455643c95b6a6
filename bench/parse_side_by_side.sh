#!/usr/bin/env bash
# Parse throughput of Causa and Rumoca on the same MSL files, side by side.
#
#   bench/parse_side_by_side.sh [MSL_ROOT] [ROUNDS]
#
# Runs Causa's parse benchmark (parse, parse + lower, and the batch path
# `direct`: the direct parser with its tree-sitter fallback; one thread) and
# rumoca.validate_source / rumoca.format alternately for ROUNDS rounds (the
# machine is shared and noisy: alternating keeps both under the same load),
# then prints each side's median MB/s and the ratios. JSON of every run goes
# to bench/out/ (git-ignored).
set -euo pipefail
cd "$(dirname "$0")/.."
msl="${1:-${CAUSA_MSL:?give MSL_ROOT or set CAUSA_MSL}}"
rounds="${2:-3}"
mkdir -p bench/out
out="$(pwd)/bench/out"
cargo bench -p causa-lower --bench parse --no-run -q
for r in $(seq 1 "$rounds"); do
  cargo bench -q -p causa-lower --bench parse -- "$msl" --repeat 3 --json "$out/causa_parse_$r.json" >/dev/null
  python3 bench/rumoca_parse.py "$msl" --repeat 1 --json "bench/out/rumoca_validate_$r.json" >/dev/null
  python3 bench/rumoca_parse.py "$msl" --repeat 1 --api format --json "bench/out/rumoca_format_$r.json" >/dev/null
  echo "round $r of $rounds done" >&2
done
python3 - "$rounds" <<'PY'
import json, statistics, sys
rounds = int(sys.argv[1])
def load(kind, key):
    vals = []
    for r in range(1, rounds + 1):
        d = json.load(open(f"bench/out/{kind}_{r}.json"))
        vals.append(d[key])
    return statistics.median(vals)
def rumoca(kind):
    vals = []
    for r in range(1, rounds + 1):
        d = json.load(open(f"bench/out/{kind}_{r}.json"))
        vals.append(d.get("mb_per_s") or d.get("best_mb_per_s") or d["median_mb_per_s"])
    return statistics.median(vals)
parse = load("causa_parse", "parse_mb_per_s")
parse_lower = load("causa_parse", "parse_lower_mb_per_s")
direct = load("causa_parse", "direct_mb_per_s")
validate = rumoca("rumoca_validate")
fmt = rumoca("rumoca_format")
print("wall time (medians of the rounds)")
print(f"causa parse          {parse:6.1f} MB/s")
print(f"causa parse + lower  {parse_lower:6.1f} MB/s")
print(f"causa direct         {direct:6.1f} MB/s   (parse + lower, batch path)")
print(f"rumoca validate      {validate:6.2f} MB/s   ratio (parse + lower) {parse_lower / validate:5.1f}x   (direct) {direct / validate:5.1f}x")
print(f"rumoca format        {fmt:6.2f} MB/s   ratio (parse + lower) {parse_lower / fmt:5.1f}x   (direct) {direct / fmt:5.1f}x")
# CPU time: what each side spent on a core, without the time other
# processes held it (the machine is shared; wall time is noisy).
def rumoca_cpu(kind):
    vals = []
    for r in range(1, rounds + 1):
        d = json.load(open(f"bench/out/{kind}_{r}.json"))
        if d.get("cpu_seconds"):
            vals.append(d["mb"] / d["cpu_seconds"])
    return statistics.median(vals) if vals else float("nan")
try:
    parse_cpu = load("causa_parse", "parse_cpu_mb_per_s")
    parse_lower_cpu = load("causa_parse", "parse_lower_cpu_mb_per_s")
    direct_cpu = load("causa_parse", "direct_cpu_mb_per_s")
except KeyError:
    sys.exit(0)
validate_cpu = rumoca_cpu("rumoca_validate")
fmt_cpu = rumoca_cpu("rumoca_format")
print("CPU time (medians of the rounds)")
print(f"causa parse          {parse_cpu:6.1f} MB/s")
print(f"causa parse + lower  {parse_lower_cpu:6.1f} MB/s")
print(f"causa direct         {direct_cpu:6.1f} MB/s   (parse + lower, batch path)")
print(f"rumoca validate      {validate_cpu:6.2f} MB/s   ratio (parse + lower) {parse_lower_cpu / validate_cpu:5.1f}x   (direct) {direct_cpu / validate_cpu:5.1f}x")
print(f"rumoca format        {fmt_cpu:6.2f} MB/s   ratio (parse + lower) {parse_lower_cpu / fmt_cpu:5.1f}x   (direct) {direct_cpu / fmt_cpu:5.1f}x")
inc, inc_cpu = {}, {}
for r in range(1, rounds + 1):
    d = json.load(open(f"bench/out/causa_parse_{r}.json"))
    for e in d.get("incremental", []):
        inc.setdefault(e["kind"], []).append(e["median_ms"])
        if "cpu_median_ms" in e:
            inc_cpu.setdefault(e["kind"], []).append(e["cpu_median_ms"])
for kind, vals in inc.items():
    cpu = inc_cpu.get(kind)
    cpu = f"  (cpu {statistics.median(cpu):.3f} ms)" if cpu else ""
    print(f"incremental {kind:<13} median {statistics.median(vals):.3f} ms{cpu}")
PY
