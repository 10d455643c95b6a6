"""Latency and memory figures for `causa lsp` (not a test: prints numbers).

    CAUSA_MSL=~/causa-data/msl python3 bench_latency.py path/to/causa [N] [--json OUT]

With the MSL on MODELICAPATH:
- startup: spawn to `initialize` answered, and to the first diagnostics of
  ChuaCircuit.mo; the first semantic diagnostics (the flattener, cold) of a
  copy of ChuaCircuit with an unknown name in it;
- a generated 3,000-line model: didChange to publishDiagnostics for N edits
  that alternately break and repair a statement (syntax), and N edits that
  alternately misspell and restore a variable (semantic: the flattener);
- hover, definition and completion round trips (N each) in ChuaCircuit.mo
  (MSL names) and in SingleGasesData.mo (650 KB);
- resident memory after opening 20 MSL example models and waiting for
  their semantic diagnostics.
A plain JSON-RPC client over pipes, so the timings hold no client overhead.
If a `rumoca-lsp` binary is on PATH, the same requests are timed on it.
"""

import json
import os
import pathlib
import random
import shutil
import statistics
import subprocess
import sys
import time

args = [a for a in sys.argv[1:] if not a.startswith("--")]
causa = args[0]
n = int(args[1]) if len(args) > 1 else 200
out_json = sys.argv[sys.argv.index("--json") + 1] if "--json" in sys.argv else None
msl = pathlib.Path(os.environ["CAUSA_MSL"]).expanduser()
results = {}


class Server:
    def __init__(self, command):
        env = dict(os.environ, MODELICAPATH=str(msl))
        self.t_spawn = time.perf_counter()
        self.p = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, env=env)
        self.next_id = 0
        self.pending = []

    def send(self, msg):
        body = json.dumps(msg).encode()
        self.p.stdin.write(b"Content-Length: %d\r\n\r\n" % len(body) + body)
        self.p.stdin.flush()

    def recv(self):
        headers = {}
        while True:
            line = self.p.stdout.readline()
            if line in (b"\r\n", b""):
                break
            key, value = line.decode().split(":", 1)
            headers[key.lower()] = value.strip()
        m = json.loads(self.p.stdout.read(int(headers["content-length"])))
        if m.get("method") == "workspace/configuration":
            self.send({"jsonrpc": "2.0", "id": m["id"], "result": [None]})
        return m

    def request(self, method, params):
        self.next_id += 1
        self.send({"jsonrpc": "2.0", "id": self.next_id, "method": method, "params": params})
        while True:
            m = self.recv()
            if m.get("id") == self.next_id and "method" not in m:
                return m
            if m.get("method") == "textDocument/publishDiagnostics":
                self.pending.append(m["params"])

    def notify(self, method, params):
        self.send({"jsonrpc": "2.0", "method": method, "params": params})

    def diagnostics(self, uri, predicate=lambda p: True):
        for i, params in enumerate(self.pending):
            if params["uri"] == uri and predicate(params):
                del self.pending[i]
                return params
        while True:
            m = self.recv()
            if m.get("method") == "textDocument/publishDiagnostics":
                if m["params"]["uri"] == uri and predicate(m["params"]):
                    return m["params"]
                self.pending.append(m["params"])

    def open(self, uri, text):
        self.notify("textDocument/didOpen", {"textDocument": {
            "uri": uri, "languageId": "modelica", "version": 1, "text": text}})

    def change(self, uri, version, line, col, end_col, text):
        self.notify("textDocument/didChange", {"textDocument": {"uri": uri, "version": version}, "contentChanges": [
            {"range": {"start": {"line": line, "character": col}, "end": {"line": line, "character": end_col}},
             "text": text}]})

    def rss_mb(self):
        for line in open(f"/proc/{self.p.pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
        return float("nan")

    def close(self):
        try:
            self.request("shutdown", None)
            self.notify("exit", None)
            self.p.wait(10)
        except Exception:
            self.p.kill()


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]


def report(name, xs):
    results[name] = {"n": len(xs), "p50_ms": pct(xs, 50) * 1e3, "p95_ms": pct(xs, 95) * 1e3, "max_ms": max(xs) * 1e3}
    print(f"{name:44s} n={len(xs):4d}  p50={pct(xs, 50) * 1e3:7.2f} ms  p95={pct(xs, 95) * 1e3:7.2f} ms  max={max(xs) * 1e3:7.2f} ms")


def big_model(lines=3000):
    """A flat model of `lines` lines: parameters, states and their equations."""
    k = (lines - 4) // 3
    out = ["model Big \"A generated 3,000-line model\""]
    out += [f"  parameter Real k{i} = {1 + i % 7} \"gain {i}\";" for i in range(k)]
    out += [f"  Real x{i}(start = 1, fixed = true);" for i in range(k)]
    out.append("equation")
    out += [f"  der(x{i}) = -k{i} * x{i} + 0.01 * x{(i + 1) % k};" for i in range(k)]
    out.append("end Big;")
    return "\n".join(out) + "\n"


def bench_requests(s, label, uri, spots, methods):
    for method in methods:
        xs = []
        for k in range(n):
            line, col = spots[k % len(spots)]
            params = {"textDocument": {"uri": uri}, "position": {"line": line, "character": col}}
            t = time.perf_counter()
            r = s.request(method, params)
            xs.append(time.perf_counter() - t)
            assert "error" not in r, r
        report(f"{method.split('/')[-1]} ({label})", xs)


def bench_causa():
    s = Server([causa, "lsp"])
    s.request("initialize", {"capabilities": {}, "processId": None, "rootUri": None})
    t_init = time.perf_counter()
    s.notify("initialized", {})
    example = msl / "Modelica/Electrical/Analog/Examples/ChuaCircuit.mo"
    text = example.read_text()
    uri = example.as_uri()
    # The editor's buffer has an unknown name in it: the syntax diagnostics
    # come first, then the flattener's (cold: every MSL class it needs is
    # read and parsed).
    broken = text.replace("Basic.Ground Gnd", "Basic.Ground Gnd;\n  Real probe = unknownName")
    s.open(uri, broken)
    s.diagnostics(uri)
    t_first = time.perf_counter()
    s.diagnostics(uri, lambda p: any(d["code"] == "ER001" for d in p["diagnostics"]))
    t_semantic = time.perf_counter()
    results["initialize_ms"] = 1e3 * (t_init - s.t_spawn)
    results["first_diagnostics_ms"] = 1e3 * (t_first - s.t_spawn)
    results["first_semantic_diagnostics_ms"] = 1e3 * (t_semantic - s.t_spawn)
    print(f"startup: initialize answered {results['initialize_ms']:.1f} ms after spawn; "
          f"first diagnostics (ChuaCircuit.mo) {results['first_diagnostics_ms']:.1f} ms, "
          f"first semantic diagnostics (flattened, cold) {results['first_semantic_diagnostics_ms']:.1f} ms after spawn")
    s.notify("textDocument/didChange", {"textDocument": {"uri": uri, "version": 2},
                                         "contentChanges": [{"text": text}]})
    s.diagnostics(uri, lambda p: p["version"] == 2 and not p["diagnostics"])

    # The 3,000-line model.
    big = big_model()
    big_uri = "untitled:Big.mo"
    s.open(big_uri, big)
    s.diagnostics(big_uri)
    lines = big.split("\n")
    eqs = [i for i, l in enumerate(lines) if l.startswith("  der(")]
    version = 1
    xs = []
    for k in range(n):
        line = eqs[(k // 2) % len(eqs)]
        col = len(lines[line]) - 1
        version += 1
        if k % 2 == 0:
            s.change(big_uri, version, line, col, col + 1, "")
        else:
            s.change(big_uri, version, line, col, col, ";")
        t = time.perf_counter()
        p = s.diagnostics(big_uri, lambda p, v=version: p["version"] == v)
        xs.append(time.perf_counter() - t)
        assert bool(p["diagnostics"]) == (k % 2 == 0), p["diagnostics"][:1]
    report("keystroke -> syntax diagnostics (3,000 lines)", xs)
    xs = []
    for k in range(n):
        line = eqs[(k // 2) % len(eqs)]
        col = lines[line].index("* x") + 3  # `x12` -> `xq12`, then back
        version += 1
        if k % 2 == 0:
            s.change(big_uri, version, line, col, col, "q")
        else:
            s.change(big_uri, version, line, col, col + 1, "")
        t = time.perf_counter()
        want_error = k % 2 == 0
        s.diagnostics(big_uri, lambda p, v=version, e=want_error: p["version"] == v
                      and any(d["code"] == "ER001" for d in p["diagnostics"]) == e)
        xs.append(time.perf_counter() - t)
    report("keystroke -> semantic diagnostics (3,000 lines)", xs)
    # Requests in the big model.
    spots = [(eqs[i], lines[eqs[i]].index("k")) for i in range(0, len(eqs), 7)]
    bench_requests(s, "3,000 lines", big_uri, spots,
                   ["textDocument/hover", "textDocument/definition", "textDocument/completion"])

    # MSL names in ChuaCircuit.
    chua = text.split("\n")
    spots = [(i, l.index("Basic.") + 8) for i, l in enumerate(chua) if "Basic." in l]
    bench_requests(s, "ChuaCircuit", uri, spots,
                   ["textDocument/hover", "textDocument/definition", "textDocument/completion"])

    gases = msl / "Modelica/Media/IdealGases/Common/SingleGasesData.mo"
    gtext = gases.read_text()
    guri = gases.as_uri()
    t = time.perf_counter()
    s.open(guri, gtext)
    s.diagnostics(guri)
    print(f"open SingleGasesData.mo ({len(gtext) // 1024} KB): first diagnostics after "
          f"{1e3 * (time.perf_counter() - t):.1f} ms")
    glines = gtext.split("\n")
    spots = [(i, l.index("DataRecord") + 3) for i, l in enumerate(glines) if "IdealGases.Common.DataRecord " in l]
    bench_requests(s, "SingleGasesData", guri, spots,
                   ["textDocument/hover", "textDocument/definition", "textDocument/completion"])
    s.close()


def bench_memory():
    s = Server([causa, "lsp"])
    s.request("initialize", {"capabilities": {}, "processId": None, "rootUri": None})
    s.notify("initialized", {})
    examples = sorted((msl / "Modelica").rglob("Examples/*.mo"))
    examples = [e for e in examples if e.name != "package.mo"]
    random.Random(7).shuffle(examples)
    examples = examples[:20]
    t = time.perf_counter()
    for e in examples:
        s.open(e.as_uri(), e.read_text())
    for e in examples:
        s.diagnostics(e.as_uri())
    # Let the semantic phase (the flattener) finish: ask until the RSS settles.
    last = 0
    for _ in range(120):
        time.sleep(0.5)
        s.request("workspace/symbol", {"query": "zzz"})
        rss = s.rss_mb()
        if abs(rss - last) < 1:
            break
        last = rss
    results["rss_20_examples_mb"] = s.rss_mb()
    results["open_20_examples_s"] = time.perf_counter() - t
    print(f"resident memory after opening 20 MSL examples: {results['rss_20_examples_mb']:.0f} MB "
          f"(settled after {results['open_20_examples_s']:.1f} s)")
    s.close()


def bench_rumoca():
    binary = shutil.which("rumoca-lsp")
    if not binary:
        print("rumoca-lsp: not on PATH (the rumoca 0.10.2 wheel ships no server binary); not measured")
        results["rumoca"] = None
        return
    s = Server([binary])
    s.request("initialize", {"capabilities": {}, "processId": None, "rootUri": None})
    s.notify("initialized", {})
    example = msl / "Modelica/Electrical/Analog/Examples/ChuaCircuit.mo"
    text = example.read_text()
    s.open(example.as_uri(), text)
    chua = text.split("\n")
    spots = [(i, l.index("Basic.") + 8) for i, l in enumerate(chua) if "Basic." in l]
    bench_requests(s, "rumoca-lsp ChuaCircuit", example.as_uri(), spots,
                   ["textDocument/hover", "textDocument/definition", "textDocument/completion"])
    s.close()


bench_causa()
bench_memory()
bench_rumoca()
if out_json:
    pathlib.Path(out_json).write_text(json.dumps(results, indent=2))
