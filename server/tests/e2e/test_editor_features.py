"""The editor features of the second round, end to end: the add-import
quick fix, `modelica/codegenTargets` and `modelica/codegen`, files changed
on disk (`workspace/didChangeWatchedFiles`), a cancelled simulation whose
thread stops (the server's CPU time stops growing), and Restricted Mode
(`initializationOptions.trusted = false`)."""

import os
import pathlib
import time

import pytest
from lsprotocol import types
from pytest_lsp import LanguageClient

from conftest import FIXTURES, LIBS, REPO, open_file, wait_until
from rawlsp import RawServer

BALL = REPO / "test-fixtures" / "sim" / "bouncing-ball.mo"


def value(obj, key):
    return obj[key] if isinstance(obj, dict) else getattr(obj, key)


@pytest.mark.asyncio
async def test_add_import_for_an_unknown_class(client: LanguageClient):
    uri = "untitled:imports.mo"
    text = 'model UsesA "uses a library class without importing it"\n  A a;\nend UsesA;\n'
    client.text_document_did_open(
        types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(uri=uri, language_id="modelica", version=1, text=text)
        )
    )
    # The registration of the file watchers arrived meanwhile.
    await wait_until(lambda: client.registrations, what="client/registerCapability")
    assert client.registrations[0].method == "workspace/didChangeWatchedFiles"

    def unknown():
        return [d for d in client.diagnostics.get(uri, []) if d.code == "ER001"]

    await wait_until(lambda: unknown(), timeout=20, what="ER001 for `A`")
    diagnostic = unknown()[0]
    actions = await client.text_document_code_action_async(
        types.CodeActionParams(
            text_document=types.TextDocumentIdentifier(uri=uri),
            range=diagnostic.range,
            context=types.CodeActionContext(diagnostics=[diagnostic]),
        )
    )
    titles = [a.title for a in actions]
    assert "Add `import MiniLib.Sub.A;`" in titles, titles
    add = next(a for a in actions if a.title == "Add `import MiniLib.Sub.A;`")
    assert add.is_preferred
    [edit] = add.edit.changes[uri]
    assert edit.new_text == "\n  import MiniLib.Sub.A;"
    assert (edit.range.start.line, edit.range.start.character) == (0, len(text.split("\n")[0]))
    assert "Change to `MiniLib.Sub.A`" in titles


@pytest.mark.asyncio
async def test_codegen_targets_and_files(client: LanguageClient):
    targets = await client.protocol.send_request_async("modelica/codegenTargets", {})
    by_name = {value(t, "name"): t for t in targets}
    assert "js" in by_name and "fmi2" in by_name, list(by_name)
    assert value(by_name["fmi2"], "binary") is True
    assert value(by_name["js"], "binary") is False
    uri = open_file(client, BALL)
    t = time.monotonic()
    answer = await client.protocol.send_request_async(
        "modelica/codegen", {"textDocument": {"uri": uri}, "target": "js"}
    )
    seconds = time.monotonic() - t
    assert value(answer, "ok") is True, value(answer, "diagnostics")
    [file] = value(answer, "files")
    assert value(file, "name") == "BouncingBall.js"
    assert "export" in value(file, "text") and "simulate" in value(file, "text")
    print(f"modelica/codegen js of BouncingBall: {seconds * 1e3:.0f} ms")
    # A target that cannot express the model answers with its diagnostics
    # (julia-mtk: the bounce's zero crossing; onnx expresses relations
    # since session 20).
    refused = await client.protocol.send_request_async(
        "modelica/codegen", {"textDocument": {"uri": uri}, "target": "julia-mtk"}
    )
    assert value(refused, "ok") is False
    assert any(value(d, "code") == "EC001" for d in value(refused, "diagnostics"))
    with pytest.raises(Exception, match="unknown target"):
        await client.protocol.send_request_async(
            "modelica/codegen", {"textDocument": {"uri": uri}, "target": "no-such-target"}
        )


def test_files_changed_on_disk_update_the_diagnostics_of_dependents(tmp_path):
    lib = tmp_path / "TmpLib"
    lib.mkdir()
    (lib / "package.mo").write_text("package TmpLib\nend TmpLib;\n")
    b = lib / "B.mo"
    b.write_text("within TmpLib;\nmodel B\n  Real x;\nequation\n  x = 1;\nend B;\n")
    server = RawServer()
    try:
        server.initialize(FIXTURES.as_uri(), {"libraries": [str(tmp_path)]})
        uri = "untitled:uses-b.mo"
        server.open(uri, "model M\n  TmpLib.B b;\n  Real y;\nequation\n  y = b.x;\nend M;\n")
        first = server.diagnostics(uri, timeout=20)
        assert not [d for d in first["diagnostics"] if d["code"] == "ER001"], first
        time.sleep(1.0)  # the semantic phase flattened M (with B as it was)
        b.write_text("within TmpLib;\nmodel B\n  Real z;\nequation\n  z = 1;\nend B;\n")
        server.notify("workspace/didChangeWatchedFiles", {"changes": [{"uri": b.as_uri(), "type": 2}]})

        def unknown_x(m):
            return (
                m.get("method") == "textDocument/publishDiagnostics"
                and m["params"]["uri"] == uri
                and any(d["code"] == "ER001" and "x" in d["message"] for d in m["params"]["diagnostics"])
            )

        server.wait(unknown_x, timeout=20)
        # Deleted: nothing resolves to it any more.
        b.unlink()
        server.notify("workspace/didChangeWatchedFiles", {"changes": [{"uri": b.as_uri(), "type": 3}]})
        server.wait(
            lambda m: m.get("method") == "textDocument/publishDiagnostics"
            and m["params"]["uri"] == uri
            and any("TmpLib.B" in d["message"] or "`B`" in d["message"] for d in m["params"]["diagnostics"]),
            timeout=20,
        )
        assert server.alive()
        assert "panicked" not in server.log()
    finally:
        server.close()


def cpu_seconds(pid: int) -> float:
    fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


SPIN = """model Spin "integrates a fast oscillation for a very long time"
  Real x(start = 0);
equation
  der(x) = cos(1000 * time);
  annotation(experiment(StopTime = 1e6, Interval = 100, Tolerance = 1e-10));
end Spin;
"""


def test_a_cancelled_simulation_stops_its_thread():
    server = RawServer()
    try:
        server.initialize(FIXTURES.as_uri(), {"libraries": [str(LIBS)]})
        uri = (FIXTURES / "Spin.mo").as_uri()
        server.open(uri, SPIN)
        server.diagnostics(uri, timeout=20)
        server.send({"jsonrpc": "2.0", "id": 900, "method": "modelica/simulate", "params": {"textDocument": {"uri": uri}}})
        time.sleep(2.0)
        pid = server.p.pid
        c0 = cpu_seconds(pid)
        time.sleep(1.0)
        busy = cpu_seconds(pid) - c0
        # (A loaded machine gives the server a fraction of a core.)
        assert busy > 0.03, f"the simulation is running ({busy:.2f} s of CPU in 1 s)"
        t = time.monotonic()
        server.notify("$/cancelRequest", {"id": 900})
        answer = server.wait(lambda m: m.get("id") == 900, timeout=10)
        assert answer["error"]["code"] == -32800, answer
        answered = time.monotonic() - t
        time.sleep(0.5)
        c1 = cpu_seconds(pid)
        time.sleep(1.5)
        idle = cpu_seconds(pid) - c1
        print(f"cancel answered in {answered * 1e3:.0f} ms; CPU in the 1.5 s after: {idle:.2f} s (before: {busy:.2f} s/s)")
        assert idle < 0.1 and idle < busy, f"the simulation thread still runs: {idle:.2f} s of CPU in 1.5 s"
        # And the server simulates again.
        ball = (FIXTURES / "ball-after-cancel.mo").as_uri()
        server.open(ball, BALL.read_text())
        again = server.request("modelica/simulate", {"textDocument": {"uri": ball}, "stop": 1.0}, timeout=60)
        assert again["result"]["ok"] is True
    finally:
        server.close()


EXTERNAL = """model UsesExternal
  function f
    input Real u;
    output Real y;
  external "C" y = workspace_f(u) annotation(Library = "workspacef");
  end f;
  Real x(start = 1);
equation
  der(x) = -f(x);
end UsesExternal;
"""


def test_restricted_mode_refuses_workspace_external_code_and_native_targets():
    server = RawServer()
    try:
        server.initialize(FIXTURES.as_uri(), {"libraries": [str(LIBS)], "trusted": False})
        uri = (FIXTURES / "UsesExternal.mo").as_uri()
        server.open(uri, EXTERNAL)
        server.diagnostics(uri, timeout=20)
        refused = server.request("modelica/simulate", {"textDocument": {"uri": uri}}, timeout=60)
        assert "untrusted" in refused["error"]["message"], refused
        assert "f" in refused["error"]["message"]
        ball = (FIXTURES / "ball-restricted.mo").as_uri()
        server.open(ball, BALL.read_text())
        native = server.request("modelica/codegen", {"textDocument": {"uri": ball}, "target": "fmi2"}, timeout=60)
        assert "untrusted" in native["error"]["message"], native
        # Editing features and pure-Modelica work go on.
        text = server.request("modelica/codegen", {"textDocument": {"uri": ball}, "target": "js"}, timeout=60)
        assert text["result"]["ok"] is True
        ok = server.request("modelica/simulate", {"textDocument": {"uri": ball}, "stop": 1.0}, timeout=60)
        assert ok["result"]["ok"] is True
        symbols = server.request("textDocument/documentSymbol", {"textDocument": {"uri": uri}})
        assert symbols["result"][0]["name"] == "UsesExternal"
    finally:
        server.close()
    # Trusted (the default), the external function is not refused for trust.
    server = RawServer()
    try:
        server.initialize(FIXTURES.as_uri(), {"libraries": [str(LIBS)]})
        uri = (FIXTURES / "UsesExternal.mo").as_uri()
        server.open(uri, EXTERNAL)
        answer = server.request("modelica/simulate", {"textDocument": {"uri": uri}}, timeout=60)
        assert "untrusted" not in str(answer)
    finally:
        server.close()
