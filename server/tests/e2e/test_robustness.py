"""Robustness of `causa lsp`: malformed protocol traffic, an edit storm with
requests interleaved, and broken or missing libraries. A raw JSON-RPC client
(rawlsp.py), since a real client never sends most of this.

The storm's size: CAUSA_STORM_EDITS (default 400; the acceptance run uses
10000, with CAUSA_MSL set so the edits hit MSL files)."""

import os
import pathlib
import random
import time

import pytest

from conftest import ENV, FIXTURES, LIBS
from rawlsp import RawServer, position

PARSE_ERROR, INVALID_REQUEST, METHOD_NOT_FOUND, INVALID_PARAMS = -32700, -32600, -32601, -32602
SERVER_NOT_INITIALIZED = -32002
TANK = FIXTURES / "Tank.mo"


@pytest.fixture
def server():
    s = RawServer()
    yield s
    s.close()


def still_answers(s: RawServer):
    r = s.request("workspace/symbol", {"query": "Tank"}, timeout=5)
    assert "result" in r, r
    assert s.alive()


def test_requests_before_initialize_and_after_shutdown(server):
    r = server.request("textDocument/hover", {"textDocument": {"uri": TANK.as_uri()}, "position": {"line": 0, "character": 0}})
    assert r["error"]["code"] == SERVER_NOT_INITIALIZED
    server.open(TANK.as_uri(), TANK.read_text())  # a notification: dropped
    assert server.initialize(FIXTURES.as_uri())["result"]["capabilities"]
    again = server.request("initialize", {"processId": None, "capabilities": {}})
    assert again["error"]["code"] == INVALID_REQUEST
    still_answers(server)
    assert "result" in server.request("shutdown", None)
    r = server.request("textDocument/hover", {"textDocument": {"uri": TANK.as_uri()}, "position": {"line": 0, "character": 0}})
    assert r["error"]["code"] == INVALID_REQUEST
    assert server.alive()
    server.notify("exit", None)
    assert server.p.wait(5) == 0


def test_malformed_frames_are_answered_and_survived(server):
    server.initialize(FIXTURES.as_uri())
    # Not JSON, with a correct Content-Length.
    server.send_raw(b"Content-Length: 9\r\n\r\n{not json")
    assert server.response_to_null_id()["error"]["code"] == PARSE_ERROR
    still_answers(server)
    # Invalid UTF-8.
    server.send_raw(b"Content-Length: 4\r\n\r\n\xff\xfe\xfd\xfc")
    assert server.response_to_null_id()["error"]["code"] == PARSE_ERROR
    still_answers(server)
    # JSON, but not JSON-RPC 2.0: invalid request, with its id.
    server.send({"jsonrpc": "1.0", "id": 77, "method": "textDocument/hover"})
    r = server.wait(lambda m: m.get("id") == 77)
    assert r["error"]["code"] == INVALID_REQUEST
    server.send([1, 2, 3])
    assert server.response_to_null_id()["error"]["code"] == INVALID_REQUEST
    still_answers(server)
    # No Content-Length header at all, then garbage, then a valid message.
    body = b'{"jsonrpc":"2.0","id":5,"method":"shutdown"}'
    server.send_raw(b"Content-Type: application/vscode-jsonrpc\r\n\r\n" + body)
    assert server.response_to_null_id()["error"]["code"] == PARSE_ERROR
    server.send_raw(b"\x00garbage\r\n\r\n")
    still_answers(server)
    # A Content-Length that is not a number, or absurdly large.
    server.send_raw(b"Content-Length: twelve\r\n\r\n{}")
    assert server.response_to_null_id()["error"]["code"] == PARSE_ERROR
    server.send_raw(b"Content-Length: 99999999999999\r\n\r\n{}")
    assert server.response_to_null_id()["error"]["code"] == PARSE_ERROR
    still_answers(server)
    # A Content-Length too small: the body is cut, the rest is skipped.
    server.send_raw(b"Content-Length: 10\r\n\r\n" + body)
    assert server.response_to_null_id()["error"]["code"] == PARSE_ERROR
    still_answers(server)
    # A truncated body: it swallows the start of the next message.
    server.send_raw(b"Content-Length: 60\r\n\r\n" + body[:20])
    server.send(
        {"jsonrpc": "2.0", "id": 900, "method": "workspace/symbol", "params": {"query": "x"}}
    )
    assert server.response_to_null_id()["error"]["code"] == PARSE_ERROR
    still_answers(server)


def test_unknown_methods_wrong_params_and_positions(server):
    server.initialize(FIXTURES.as_uri())
    uri = TANK.as_uri()
    server.open(uri, TANK.read_text())
    assert server.request("modelica/noSuchThing", {})["error"]["code"] == METHOD_NOT_FOUND
    server.notify("modelica/noSuchNotification", {"x": 1})
    server.notify("textDocument/didChange", {"textDocument": 5})  # wrong params, a notification
    for params in [
        {"textDocument": 5, "position": "here"},
        {"textDocument": {"uri": uri}, "position": {"line": -1, "character": 0}},
        {"textDocument": {"uri": uri}, "position": {"line": 2**40, "character": 0}},
        None,
        [1, 2],
    ]:
        r = server.request("textDocument/hover", params)
        assert r["error"]["code"] == INVALID_PARAMS, (params, r)
    for method in ["textDocument/hover", "textDocument/completion", "textDocument/definition",
                   "textDocument/references", "textDocument/rename", "textDocument/signatureHelp",
                   "textDocument/documentHighlight", "textDocument/prepareRename"]:
        params = {"textDocument": {"uri": uri}, "position": {"line": 2**32 - 1, "character": 2**32 - 1},
                  "newName": "x"}
        if method == "textDocument/references":
            params["context"] = {"includeDeclaration": True}
        r = server.request(method, params)
        assert "result" in r or r["error"]["code"] == -32803, (method, r)
    r = server.request("textDocument/inlayHint", {"textDocument": {"uri": uri}, "range": {
        "start": {"line": 99999, "character": 0}, "end": {"line": 0, "character": 0}}})
    assert "result" in r, r
    # A document that is not open.
    r = server.request("textDocument/hover", {"textDocument": {"uri": "file:///nowhere.mo"}, "position": {"line": 0, "character": 0}})
    assert r.get("result") is None and "error" not in r
    still_answers(server)


def test_a_flood_of_cancellations(server):
    server.initialize(FIXTURES.as_uri())
    server.open(TANK.as_uri(), TANK.read_text())
    flood = bytearray()
    for i in range(10_000):
        body = (
            b'{"jsonrpc":"2.0","method":"$/cancelRequest","params":{"id":%d}}' % random.randrange(10**6)
            if i % 3
            else b'{"jsonrpc":"2.0","method":"$/cancelRequest","params":{"id":"x%d"}}' % i
        )
        flood += b"Content-Length: %d\r\n\r\n" % len(body) + body
    no_params = b'{"jsonrpc":"2.0","method":"$/cancelRequest"}'
    flood += b"Content-Length: %d\r\n\r\n" % len(no_params) + no_params
    t = time.monotonic()
    server.send_raw(bytes(flood))
    still_answers(server)
    assert time.monotonic() - t < 5
    assert "panicked" not in server.log()


def storm_files():
    msl = os.environ.get("CAUSA_MSL")
    if msl:
        root = pathlib.Path(msl) / "Modelica"
        names = [
            "Blocks/Continuous.mo",
            "Electrical/Analog/Examples/ChuaCircuit.mo",
            "Mechanics/Rotational/Components/Inertia.mo",
            "Math/package.mo",
            "Fluid/Vessels/ClosedVolume.mo",
        ]
        return [root / n for n in names if (root / n).exists()]
    return [FIXTURES / "Circuit.mo", TANK, LIBS / "MiniLib" / "Sub" / "A.mo"]


SNIPPETS = ["x", ";", " ", "\n", "end ", "model M ", "(", ")", "\"", "/*", "*/", "=", "der(", ".", ",",
            "'q'", "Ä", "𝄞", "annotation(", "equation\n", "Real y;", "{", "}", "[", "]", "1e", "//"]


def test_storm_of_random_edits_with_requests():
    edits = int(os.environ.get("CAUSA_STORM_EDITS", "400"))
    seed = int(os.environ.get("CAUSA_STORM_SEED", "1"))
    rng = random.Random(seed)
    env = dict(ENV)
    server = RawServer(env)
    try:
        server.initialize(FIXTURES.as_uri(), {"libraries": [str(LIBS)]})
        docs = {}
        for path in storm_files():
            text = path.read_text(encoding="utf-8").replace("\r\n", "\n").replace("\r", "\n")
            # A copy under a path of its own: the edits must not reach the real file.
            uri = f"untitled:storm/{path.name}"
            server.open(uri, text)
            docs[uri] = [text, 1]
        slowest = 0.0
        answered = 0
        times, slow = [], []
        for k in range(edits):
            uri = rng.choice(list(docs))
            text, version = docs[uri]
            if rng.random() < 0.55 or len(text) < 50:
                at = rng.randrange(len(text) + 1)
                new = rng.choice(SNIPPETS)
                start = end = position(text, at)
                text = text[:at] + new + text[at:]
            else:
                a = rng.randrange(len(text))
                b = min(len(text), a + rng.randrange(1, 40))
                start, end = position(text, a), position(text, b)
                new = ""
                text = text[:a] + text[b:]
            version += 1
            docs[uri] = [text, version]
            server.notify("textDocument/didChange", {
                "textDocument": {"uri": uri, "version": version},
                "contentChanges": [{"range": {"start": start, "end": end}, "text": new}]})
            if k % 4 == 3:
                method = rng.choice(["textDocument/hover", "textDocument/completion", "textDocument/hover",
                                     "textDocument/completion", "textDocument/definition",
                                     "textDocument/codeAction", "textDocument/documentSymbol"])
                p = position(text, rng.randrange(len(text) + 1))
                params = {"textDocument": {"uri": uri}, "position": p}
                if method == "textDocument/codeAction":
                    params = {"textDocument": {"uri": uri}, "range": {"start": p, "end": p},
                              "context": {"diagnostics": []}}
                t = time.monotonic()
                r = server.request(method, params, timeout=5)
                elapsed = time.monotonic() - t
                slowest = max(slowest, elapsed)
                answered += 1
                assert "error" not in r, (method, r)
                times.append(elapsed)
                if elapsed >= 1.0:
                    off = sum(len(l) + 1 for l in text.split("\n")[: p["line"]]) + p["character"]
                    context = text[max(0, off - 60): off] + "<|>" + text[off: off + 30]
                    slow.append(f"{method} took {elapsed:.3f} s after edit {k} in {uri}: {context!r}")
            assert server.alive(), f"the server died at edit {k}"
        times.sort()
        print(f"storm: {edits} edits, {answered} requests, p50 {times[len(times) // 2] * 1e3:.1f} ms, "
              f"p95 {times[int(len(times) * 0.95)] * 1e3:.1f} ms, "
              f"p99 {times[int(len(times) * 0.99)] * 1e3:.1f} ms, slowest {slowest * 1e3:.1f} ms, "
              f"{len(slow)} over 1 s", flush=True)
        # The server's text matches ours: once it is idle, the last syntax
        # diagnostics published equal those of the same text opened fresh.
        # (Identical diagnostics are not published again, so the last ones
        # may carry an older version.)
        uri = next(iter(docs))
        text, version = docs[uri]
        still_answers_quickly = server.request("workspace/symbol", {"query": "zz"}, timeout=30)
        assert "result" in still_answers_quickly
        time.sleep(2)
        server.request("workspace/symbol", {"query": "zz"}, timeout=30)
        published = [m["params"] for m in server.notifications
                     if m.get("method") == "textDocument/publishDiagnostics" and m["params"]["uri"] == uri]
        server.open("untitled:storm/fresh.mo", text)
        fresh = server.diagnostics("untitled:storm/fresh.mo", timeout=30)
        key = lambda d: (d["range"]["start"]["line"], d["range"]["start"]["character"], d["code"])
        syntax = lambda ds: sorted(key(d) for d in ds if d["code"].startswith("EP"))
        assert published and syntax(published[-1]["diagnostics"]) == syntax(fresh["diagnostics"])
        log = server.log()
        assert "panicked" not in log and "internal error" not in log, log[-2000:]
        assert not slow, "\n".join(slow)
    finally:
        server.close()


def test_missing_and_broken_libraries(tmp_path):
    broken = tmp_path / "broken"
    (broken / "Broken").mkdir(parents=True)
    (broken / "Broken" / "package.mo").write_text("package Broken\n  model M\n    Real x\n  equation x = ;\nend Broken;\n")
    (broken / "Broken" / "package.order").write_text("M\nMissing\n")
    workspace = tmp_path / "workspace"
    workspace.mkdir()
    # A 100 MB file in the workspace.
    line = "  Real x%d = %d;\n"
    with open(workspace / "Huge.mo", "w") as f:
        f.write("model Huge\n")
        written, i = 0, 0
        chunk = "".join(line % (j, j) for j in range(10_000))
        while written < 100 * 2**20:
            f.write(chunk)
            written += len(chunk)
        f.write("end Huge;\n")
    (workspace / "Small.mo").write_text("model Small\n  Broken.M m;\n  Real y = 1;\nend Small;\n")
    env = dict(ENV, MODELICAPATH=f"{tmp_path / 'deleted'}:{broken}")
    server = RawServer(env)
    try:
        t = time.monotonic()
        r = server.initialize(workspace.as_uri(), {"libraries": [str(tmp_path / "gone"), str(broken)]})
        assert "result" in r and time.monotonic() - t < 2, r
        small = workspace / "Small.mo"
        uri = small.as_uri()
        server.open(uri, small.read_text())
        server.diagnostics(uri, timeout=5)
        for method in ["textDocument/hover", "textDocument/definition", "textDocument/completion"]:
            t = time.monotonic()
            r = server.request(method, {"textDocument": {"uri": uri}, "position": {"line": 1, "character": 10}}, timeout=5)
            assert "error" not in r, r
            assert time.monotonic() - t < 1
        t = time.monotonic()
        r = server.request("workspace/symbol", {"query": "Small"}, timeout=10)
        assert [s["name"] for s in r["result"]][:1] == ["Small"], r
        assert time.monotonic() - t < 2, "the huge file is not searched"
        refs = server.request("textDocument/references", {"textDocument": {"uri": uri}, "position": {"line": 2, "character": 7},
                                                           "context": {"includeDeclaration": True}}, timeout=10)
        assert len(refs["result"]) == 1, refs
        assert server.alive()
    finally:
        server.close()
