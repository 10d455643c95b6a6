"""Fixtures for the end-to-end tests: the real `causa lsp` binary driven by
pytest-lsp's client (emulating VS Code's capabilities)."""

import asyncio
import os
import pathlib
import time

import pytest_lsp
from lsprotocol import types
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities

HERE = pathlib.Path(__file__).parent
REPO = HERE.parents[2]
FIXTURES = HERE / "fixtures"
LIBS = REPO / "test-fixtures" / "lib"
CAUSA = os.environ.get("CAUSA_BIN", str(REPO / "target" / "debug" / "causa"))

ENV = {k: v for k, v in os.environ.items() if k != "MODELICAPATH"}
if os.environ.get("CAUSA_MSL"):
    ENV["MODELICAPATH"] = os.environ["CAUSA_MSL"]


@pytest_lsp.fixture(
    config=ClientServerConfig(server_command=[CAUSA, "lsp"], server_env=ENV),
)
async def client(lsp_client: LanguageClient):
    # The server registers file watchers dynamically, as VS Code lets it;
    # the registrations are kept to check them.
    lsp_client.registrations = []

    @lsp_client.feature(types.CLIENT_REGISTER_CAPABILITY)
    def register(params: types.RegistrationParams):
        lsp_client.registrations.extend(params.registrations)
        return None

    params = types.InitializeParams(
        capabilities=client_capabilities("visual-studio-code"),
        root_uri=FIXTURES.as_uri(),
        initialization_options={"libraries": [str(LIBS)]},
    )
    lsp_client.initialize_result = await lsp_client.initialize_session(params)
    yield
    await lsp_client.shutdown_session()


async def wait_until(predicate, timeout=10.0, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        await asyncio.sleep(0.01)
    raise AssertionError(f"timed out waiting for {what}")


def open_file(client: LanguageClient, path: pathlib.Path, version: int = 1) -> str:
    uri = path.as_uri()
    client.text_document_did_open(
        types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(
                uri=uri, language_id="modelica", version=version, text=path.read_text()
            )
        )
    )
    return uri


def position_of(path: pathlib.Path, needle: str, offset: int = 0) -> types.Position:
    """The position of `needle` (plus `offset` characters) in the file."""
    text = path.read_text()
    at = text.index(needle) + offset
    line = text.count("\n", 0, at)
    column = at - (text.rfind("\n", 0, at) + 1)
    return types.Position(line=line, character=column)
