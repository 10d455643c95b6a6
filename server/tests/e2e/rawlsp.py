"""A plain JSON-RPC client over the server's stdio, for traffic that a real
LSP client would never send (and for timings without client overhead)."""

import itertools
import json
import os
import queue
import subprocess
import tempfile
import threading
import time

from conftest import CAUSA, ENV


class RawServer:
    def __init__(self, env=None):
        self.stderr = tempfile.TemporaryFile()
        self.p = subprocess.Popen(
            [CAUSA, "lsp"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.stderr,
            env=env if env is not None else ENV,
        )
        self.inbox = queue.Queue()
        self.ids = itertools.count(1)
        self.notifications = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        out = self.p.stdout
        while True:
            headers = {}
            while True:
                line = out.readline()
                if not line:
                    self.inbox.put(None)
                    return
                if line == b"\r\n":
                    break
                key, _, value = line.decode("ascii").partition(":")
                headers[key.strip().lower()] = value.strip()
            body = out.read(int(headers["content-length"]))
            self.inbox.put(json.loads(body))

    def alive(self):
        return self.p.poll() is None

    def send_raw(self, data: bytes):
        self.p.stdin.write(data)
        self.p.stdin.flush()

    def send(self, message):
        body = json.dumps(message).encode()
        self.send_raw(b"Content-Length: %d\r\n\r\n" % len(body) + body)

    def notify(self, method, params):
        self.send({"jsonrpc": "2.0", "method": method, "params": params})

    def wait(self, predicate, timeout=10.0):
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no matching message")
            try:
                m = self.inbox.get(timeout=left)
            except queue.Empty:
                raise TimeoutError("no matching message") from None
            if m is None:
                raise EOFError("the server closed stdout")
            if m.get("method") == "workspace/configuration" and "id" in m:
                self.send({"jsonrpc": "2.0", "id": m["id"], "result": [None]})
                continue
            if predicate(m):
                return m
            if "method" in m:
                self.notifications.append(m)

    def request(self, method, params, timeout=10.0):
        rid = next(self.ids)
        self.send({"jsonrpc": "2.0", "id": rid, "method": method, "params": params})
        return self.wait(lambda m: m.get("id") == rid and "method" not in m, timeout)

    def response_to_null_id(self, timeout=5.0):
        return self.wait(lambda m: "method" not in m and m.get("id") is None, timeout)

    def initialize(self, root_uri=None, options=None):
        r = self.request(
            "initialize",
            {"processId": os.getpid(), "capabilities": {}, "rootUri": root_uri, "initializationOptions": options},
        )
        self.notify("initialized", {})
        return r

    def open(self, uri, text, version=1):
        self.notify(
            "textDocument/didOpen",
            {"textDocument": {"uri": uri, "languageId": "modelica", "version": version, "text": text}},
        )

    def diagnostics(self, uri, timeout=10.0, version=None):
        def match(m):
            return (
                m.get("method") == "textDocument/publishDiagnostics"
                and m["params"]["uri"] == uri
                and (version is None or m["params"].get("version") == version)
            )

        for i, m in enumerate(self.notifications):
            if match(m):
                del self.notifications[i]
                return m["params"]
        return self.wait(match, timeout)["params"]

    def log(self):
        self.stderr.seek(0)
        return self.stderr.read().decode(errors="replace")

    def close(self):
        if self.alive():
            try:
                self.request("shutdown", None, timeout=5)
                self.notify("exit", None)
                self.p.wait(5)
            except Exception:
                self.p.kill()
                self.p.wait(5)


def position(text: str, offset: int):
    """The LSP position (UTF-16 column) of a character offset in `text`."""
    line = text.count("\n", 0, offset)
    start = text.rfind("\n", 0, offset) + 1
    column = len(text[start:offset].encode("utf-16-le")) // 2
    return {"line": line, "character": column}
