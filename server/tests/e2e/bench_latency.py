"""Latency figures for `causa lsp` (not a test: prints numbers).

    CAUSA_MSL=~/causa-data/msl python3 bench_latency.py path/to/causa [N]

- startup: spawn to `initialize` answered, and to the first diagnostics of
  an MSL example, with the MSL on MODELICAPATH;
- didChange to publishDiagnostics on SingleGasesData.mo (650 KB): N edits
  that alternately break and repair a statement, so every edit changes the
  diagnostics and is published;
- hover, definition and completion round trips (N each) in that file.
A plain JSON-RPC client over pipes, so the timings hold no client overhead.
"""

import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

causa = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 200
msl = pathlib.Path(os.environ["CAUSA_MSL"])
env = dict(os.environ, MODELICAPATH=str(msl))

t_spawn = time.perf_counter()
p = subprocess.Popen([causa, "lsp"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
next_id = 0


def send(msg):
    body = json.dumps(msg).encode()
    p.stdin.write(b"Content-Length: %d\r\n\r\n" % len(body) + body)
    p.stdin.flush()


def recv():
    headers = {}
    while True:
        line = p.stdout.readline()
        if line in (b"\r\n", b""):
            break
        key, value = line.decode().split(":", 1)
        headers[key.lower()] = value.strip()
    return json.loads(p.stdout.read(int(headers["content-length"])))


def request(method, params):
    global next_id
    next_id += 1
    send({"jsonrpc": "2.0", "id": next_id, "method": method, "params": params})
    while True:
        m = recv()
        if m.get("id") == next_id and "method" not in m:
            return m
        if m.get("method") == "workspace/configuration":
            send({"jsonrpc": "2.0", "id": m["id"], "result": [None]})


def wait_diagnostics(uri):
    while True:
        m = recv()
        if m.get("method") == "workspace/configuration":
            send({"jsonrpc": "2.0", "id": m["id"], "result": [None]})
        elif m.get("method") == "textDocument/publishDiagnostics" and m["params"]["uri"] == uri:
            return m["params"]


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]


def report(name, xs):
    print(f"{name:38s} n={len(xs):4d}  p50={pct(xs, 50) * 1e3:7.2f} ms  p95={pct(xs, 95) * 1e3:7.2f} ms  max={max(xs) * 1e3:7.2f} ms")


request("initialize", {"capabilities": {}, "processId": None, "rootUri": None})
t_init = time.perf_counter()
send({"jsonrpc": "2.0", "method": "initialized", "params": {}})

example = msl / "Modelica/Electrical/Analog/Examples/ChuaCircuit.mo"
example_uri = example.as_uri()
send({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {
    "uri": example_uri, "languageId": "modelica", "version": 1, "text": example.read_text()}}})
wait_diagnostics(example_uri)
t_first = time.perf_counter()
print(f"startup: initialize answered {1e3 * (t_init - t_spawn):.1f} ms after spawn; "
      f"first diagnostics (ChuaCircuit.mo) {1e3 * (t_first - t_spawn):.1f} ms after spawn")

big = msl / "Modelica/Media/IdealGases/Common/SingleGasesData.mo"
text = big.read_text()
uri = big.as_uri()
t0 = time.perf_counter()
send({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {
    "uri": uri, "languageId": "modelica", "version": 1, "text": text}}})
wait_diagnostics(uri)
print(f"open SingleGasesData.mo ({len(text) // 1024} KB, {text.count(chr(10))} lines): "
      f"first diagnostics after {1e3 * (time.perf_counter() - t0):.1f} ms")

lines = text.split("\n")
# Lines that end a declaration: `... );` — deleting the `;` breaks the file.
targets = [i for i, l in enumerate(lines) if l.rstrip().endswith(");")][: max(1, n // 2)]
latencies = []
version = 1
for k in range(n):
    line = targets[(k // 2) % len(targets)]
    col = len(lines[line].rstrip()) - 1
    version += 1
    if k % 2 == 0:
        change = {"range": {"start": {"line": line, "character": col}, "end": {"line": line, "character": col + 1}}, "text": ""}
    else:
        change = {"range": {"start": {"line": line, "character": col}, "end": {"line": line, "character": col}}, "text": ";"}
    t = time.perf_counter()
    send({"jsonrpc": "2.0", "method": "textDocument/didChange", "params": {
        "textDocument": {"uri": uri, "version": version}, "contentChanges": [change]}})
    params = wait_diagnostics(uri)
    latencies.append(time.perf_counter() - t)
    assert params["version"] == version, (params["version"], version)
    assert bool(params["diagnostics"]) == (k % 2 == 0), params["diagnostics"][:1]
report("didChange -> publishDiagnostics", latencies)

# Hover/definition on the type name `DataRecord` of each constant declaration.
spots = [(i, l.index("DataRecord") + 3) for i, l in enumerate(lines) if "IdealGases.Common.DataRecord " in l][:n]
for method, extra in [("textDocument/hover", {}), ("textDocument/definition", {}), ("textDocument/completion", {})]:
    xs = []
    for k in range(n):
        line, col = spots[k % len(spots)]
        t = time.perf_counter()
        r = request(method, {"textDocument": {"uri": uri}, "position": {"line": line, "character": col}, **extra})
        xs.append(time.perf_counter() - t)
        assert "error" not in r, r
    report(method, xs)
    print("   sample result:", json.dumps(r.get("result"))[:160])

request("shutdown", None)
send({"jsonrpc": "2.0", "method": "exit"})
p.wait(10)
