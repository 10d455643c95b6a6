"""The simulate-from-the-editor benchmark of issue 6 (not a test: prints
numbers). Drives `modelica/simulate` of the real `causa lsp` binary through
pytest-lsp's client (pygls, with VS Code's capabilities), as the extension
would:

    CAUSA_MSL=~/causa-data/msl python3 bench_simulate.py path/to/causa [RUNS] [--json OUT]
        [--models A,B,...] [--client pygls|raw]

`--client raw` drives the same requests through rawlsp.py's plain JSON-RPC
client instead (one `json.loads` per message, like vscode-jsonrpc's
`JSON.parse`): pygls structures every response three times (dumps, loads
with an object hook, cattrs), which for a 1.4 MB result costs it several
hundred milliseconds that the server does not spend.

For each MSL example (default: Rotational First, Translational Damper and
Oscillator, all under 100 equations), RUNS times (default 20):

1. a fresh server; the example's file is opened and its first diagnostics
   arrive; after 1 s (the semantic pass has flattened the model, as in an
   editor where the file has been open a moment) "Simulate" is pressed:
   the time from the request to the response holding the plot data
   (`payload`, decoded by the client) is *first simulate*;
2. the same request again, nothing changed: *simulate again*;
3. a parameter change (`parameters: {name: value}`, the results view's
   "Re-run"): *parameter re-run*, which must not compile anything
   (`rerun` is true and the report's only phase is `simulate`);
4. an edit of the document that leaves the model unchanged (a comment
   appended), then Simulate: *after an edit*.

Each figure is given at the client (what the user waits for) and in the
server (`seconds` of the response: from the request's start to the
payload built), as p50/p95 over the runs, with the server's phase times of
the first run.
"""

import asyncio
import json
import os
import pathlib
import statistics
import sys
import time

from lsprotocol import types
from pytest_lsp import client_capabilities
from pytest_lsp.client import make_test_lsp_client

args = [a for a in sys.argv[1:] if not a.startswith("--")]
flags = {a: sys.argv[i + 1] for i, a in enumerate(sys.argv) if a.startswith("--") and i + 1 < len(sys.argv)}
CAUSA = args[0] if args else os.environ.get("CAUSA_BIN", "causa")
RUNS = int(args[1]) if len(args) > 1 else 20
MSL = pathlib.Path(os.environ["CAUSA_MSL"]).expanduser()
os.environ["CAUSA_BIN"] = CAUSA  # rawlsp.py starts this binary

# (model, parameter changed for the re-run, its new value)
MODELS = {
    "Modelica.Mechanics.Rotational.Examples.First": ("damper.d", 10.0),
    "Modelica.Mechanics.Translational.Examples.Damper": ("damper1.d", 10.0),
    "Modelica.Mechanics.Translational.Examples.Oscillator": ("spring1.c", 20000.0),
    "Modelica.Electrical.Analog.Examples.ChuaCircuit": ("Ro.R", 0.02),
}
DEFAULT = list(MODELS)[:3]
chosen = flags.get("--models", ",".join(DEFAULT)).split(",")


def file_of(model: str) -> pathlib.Path:
    """The file that holds `model` in the MSL tree."""
    parts = model.split(".")
    for cut in range(len(parts), 0, -1):
        base = MSL.joinpath(*parts[:cut])
        if base.with_suffix(".mo").is_file():
            return base.with_suffix(".mo")
        if (base / "package.mo").is_file():
            return base / "package.mo"
    raise FileNotFoundError(model)


def value(obj, key):
    return obj[key] if isinstance(obj, dict) else getattr(obj, key)


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q / 100 * (len(xs) - 1)))]


async def start_client():
    # pytest-lsp's client with its default handlers (diagnostics,
    # configuration, progress), as the e2e tests use it.
    client = make_test_lsp_client()
    env = {k: v for k, v in os.environ.items() if k != "MODELICAPATH"}
    env["MODELICAPATH"] = str(MSL)

    @client.feature(types.CLIENT_REGISTER_CAPABILITY)
    def register(params):
        return None

    await client.start_io(CAUSA, "lsp", env=env)
    await client.initialize_session(
        types.InitializeParams(
            capabilities=client_capabilities("visual-studio-code"),
            root_uri=MSL.as_uri(),
        )
    )
    return client


async def wait_for(predicate, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        await asyncio.sleep(0.005)
    raise TimeoutError("no diagnostics")


async def simulate(client, **params):
    elapsed, answer = await client.simulate(**params)
    if value(answer, "ok") is not True:
        raise RuntimeError(f"simulate failed: {value(answer, 'report')}")
    payload = value(answer, "payload")
    assert len(value(payload, "time")) > 1, "no plot data"
    return elapsed, answer


async def one_run(model, parameter, new_value):
    path = file_of(model)
    text = path.read_text()
    uri = path.as_uri()
    client = RawClient() if flags.get("--client") == "raw" else PyglsClient(await start_client())
    try:
        await client.open(uri, text)
        await asyncio.sleep(1.0)
        doc = {"uri": uri}
        out = {}
        out["first"], first = await simulate(client, textDocument=doc, model=model)
        out["again"], again = await simulate(client, textDocument=doc, model=model)
        out["rerun"], rerun = await simulate(client, textDocument=doc, model=model, parameters={parameter: new_value})
        assert value(rerun, "rerun") is True, "the parameter change compiled again"
        phases = [value(p, "phase") for p in value(value(rerun, "report"), "phases")]
        assert phases == ["simulate"], phases
        params = {value(p, "name"): value(p, "value") for p in value(value(rerun, "payload"), "parameters")}
        assert params[parameter] == new_value, params.get(parameter)
        await client.change(uri, 2, text.count("\n"), "// edited\n")
        out["edited"], edited = await simulate(client, textDocument=doc, model=model)
        server = {
            "first": value(first, "seconds"),
            "again": value(again, "seconds"),
            "rerun": value(rerun, "seconds"),
            "edited": value(edited, "seconds"),
        }
        info = {
            "equations": value(value(value(first, "report"), "sizes"), "scalar_equations"),
            "points": len(value(value(first, "payload"), "time")),
            "variables": len(value(value(first, "payload"), "variables")),
            "phases": {value(p, "phase"): value(p, "seconds") for p in value(value(first, "report"), "phases")},
            "edited_phases": [value(p, "phase") for p in value(value(edited, "report"), "phases")],
            "again_phases": [value(p, "phase") for p in value(value(again, "report"), "phases")],
            "again_rerun": value(again, "rerun"),
        }
        return out, server, info
    finally:
        await client.close()


class RawClient:
    """The same calls over rawlsp.RawServer (blocking, in a thread)."""

    def __init__(self):
        from rawlsp import RawServer

        env = {k: v for k, v in os.environ.items() if k != "MODELICAPATH"}
        env["MODELICAPATH"] = str(MSL)
        self.s = RawServer(env)
        self.s.initialize(MSL.as_uri())

    async def open(self, uri, text):
        self.s.open(uri, text)
        await asyncio.to_thread(self.s.diagnostics, uri, 30)

    async def change(self, uri, version, line, text):
        pos = {"line": line, "character": 0}
        self.s.notify("textDocument/didChange", {
            "textDocument": {"uri": uri, "version": version},
            "contentChanges": [{"range": {"start": pos, "end": pos}, "text": text}]})

    async def simulate(self, **params):
        t = time.perf_counter()
        r = await asyncio.to_thread(self.s.request, "modelica/simulate", params, 120)
        return time.perf_counter() - t, r["result"]

    async def close(self):
        self.s.close()


class PyglsClient:
    def __init__(self, client):
        self.client = client

    async def open(self, uri, text):
        self.client.text_document_did_open(
            types.DidOpenTextDocumentParams(
                text_document=types.TextDocumentItem(uri=uri, language_id="modelica", version=1, text=text)
            )
        )
        await wait_for(lambda: uri in self.client.diagnostics)

    async def change(self, uri, version, line, text):
        at = types.Position(line=line, character=0)
        self.client.text_document_did_change(
            types.DidChangeTextDocumentParams(
                text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
                content_changes=[types.TextDocumentContentChangePartial(range=types.Range(start=at, end=at), text=text)],
            )
        )

    async def simulate(self, **params):
        t = time.perf_counter()
        answer = await self.client.protocol.send_request_async("modelica/simulate", params)
        return time.perf_counter() - t, answer

    async def close(self):
        await self.client.shutdown_session()
        await self.client.stop()


async def main():
    results = {}
    labels = {"first": "first simulate", "again": "simulate again", "rerun": "parameter re-run",
              "edited": "after an edit"}
    for model in chosen:
        parameter, new_value = MODELS[model]
        client_times = {k: [] for k in labels}
        server_times = {k: [] for k in labels}
        info = None
        for _ in range(RUNS):
            out, server, run_info = await one_run(model, parameter, new_value)
            info = info or run_info
            for k in labels:
                client_times[k].append(out[k])
                server_times[k].append(server[k])
        print(f"{model} [{flags.get('--client', 'pygls')} client] ({info['equations']} equations, {info['variables']} variables x "
              f"{info['points']} points), {RUNS} runs:")
        entry = {"client": flags.get("--client", "pygls"), "equations": info["equations"], "variables": info["variables"], "points": info["points"], "runs": RUNS,
                 "first_run_phases_ms": {k: v * 1e3 for k, v in info["phases"].items()}}
        for k, label in labels.items():
            c, s = client_times[k], server_times[k]
            print(f"  {label:18s} client p50 {pct(c, 50) * 1e3:6.0f} ms  p95 {pct(c, 95) * 1e3:6.0f} ms"
                  f"   server p50 {pct(s, 50) * 1e3:6.0f} ms  p95 {pct(s, 95) * 1e3:6.0f} ms")
            entry[k] = {"client_p50_ms": pct(c, 50) * 1e3, "client_p95_ms": pct(c, 95) * 1e3,
                        "server_p50_ms": pct(s, 50) * 1e3, "server_p95_ms": pct(s, 95) * 1e3,
                        "client_mean_ms": statistics.mean(c) * 1e3}
        print("  first run's phases in the server: "
              + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in info["phases"].items())
              + f"; simulate again: {', '.join(info['again_phases'])}"
              + (" (the last run's compiled model)" if info["again_rerun"] else "")
              + f"; after an edit: {', '.join(info['edited_phases'])}")
        results[model] = entry
    if "--json" in flags:
        pathlib.Path(flags["--json"]).write_text(json.dumps(results, indent=2))


asyncio.run(main())
