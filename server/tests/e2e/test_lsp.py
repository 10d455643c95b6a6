"""End-to-end tests: pytest-lsp drives the real `causa lsp` binary."""

import os
import pathlib

import pytest
from lsprotocol import types

from conftest import FIXTURES, open_file, position_of, wait_until

CIRCUIT = FIXTURES / "Circuit.mo"


def doc(uri: str) -> types.TextDocumentIdentifier:
    return types.TextDocumentIdentifier(uri=uri)


@pytest.mark.asyncio
async def test_diagnostics_follow_edits(client):
    uri = open_file(client, CIRCUIT)
    await wait_until(lambda: uri in client.diagnostics, what="first diagnostics")
    assert list(client.diagnostics[uri]) == []

    # Delete the `;` after `Real x(start = 1)`: a syntax error appears.
    at = position_of(CIRCUIT, "Real x(start = 1);", len("Real x(start = 1)"))
    end = types.Position(line=at.line, character=at.character + 1)
    client.text_document_did_change(
        types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=2),
            content_changes=[
                types.TextDocumentContentChangePartial(range=types.Range(start=at, end=end), text="")
            ],
        )
    )
    await wait_until(lambda: len(client.diagnostics[uri]) > 0, what="a syntax error")
    diagnostic = client.diagnostics[uri][0]
    assert diagnostic.code == "EP002"
    assert diagnostic.severity == types.DiagnosticSeverity.Error
    assert diagnostic.range.start.line == at.line

    # Put it back: the error goes away.
    client.text_document_did_change(
        types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=3),
            content_changes=[
                types.TextDocumentContentChangePartial(range=types.Range(start=at, end=at), text=";")
            ],
        )
    )
    await wait_until(lambda: len(client.diagnostics[uri]) == 0, what="the fix")


@pytest.mark.asyncio
async def test_document_symbols_are_nested(client):
    uri = open_file(client, CIRCUIT)
    symbols = await client.text_document_document_symbol_async(
        types.DocumentSymbolParams(text_document=doc(uri))
    )
    assert [s.name for s in symbols] == ["Circuit"]
    assert [c.name for c in symbols[0].children] == ["gain", "Decay"]
    decay = symbols[0].children[1]
    assert [c.name for c in decay.children] == ["tau", "x", "a", "z"]
    assert decay.kind == types.SymbolKind.Class


@pytest.mark.asyncio
async def test_hover_shows_the_declaration(client):
    uri = open_file(client, CIRCUIT)
    hover = await client.text_document_hover_async(
        types.HoverParams(text_document=doc(uri), position=position_of(CIRCUIT, "x / tau", 4))
    )
    assert hover is not None
    value = hover.contents.value
    assert 'parameter Real tau(unit = "s") = 0.5 "Time constant"' in value
    assert "unit: `s`" in value


@pytest.mark.asyncio
async def test_definition_reaches_library_files(client):
    uri = open_file(client, CIRCUIT)
    result = await client.text_document_definition_async(
        types.DefinitionParams(text_document=doc(uri), position=position_of(CIRCUIT, "Sub.A a", 4))
    )
    assert result, "a definition"
    target = result[0]
    assert target.target_uri.endswith("MiniLib/Sub/A.mo")
    assert target.target_selection_range.start.line == 1

    # A component used in an equation.
    result = await client.text_document_definition_async(
        types.DefinitionParams(text_document=doc(uri), position=position_of(CIRCUIT, "-x / tau", 1))
    )
    assert result[0].target_uri == uri
    assert result[0].target_selection_range.start == position_of(CIRCUIT, "x(start")


@pytest.mark.asyncio
async def test_completion_lists_scope_and_library_members(client):
    uri = open_file(client, CIRCUIT)
    items = await client.text_document_completion_async(
        types.CompletionParams(text_document=doc(uri), position=position_of(CIRCUIT, "z = a.y", 0))
    )
    labels = {i.label for i in items}
    assert {"tau", "x", "a", "gain", "der", "sin", "equation", "MiniLib"} <= labels
    snippet = next(i for i in items if i.label == "when" and i.kind == types.CompletionItemKind.Snippet)
    assert snippet.insert_text_format == types.InsertTextFormat.Snippet

    items = await client.text_document_completion_async(
        types.CompletionParams(text_document=doc(uri), position=position_of(CIRCUIT, "MiniLib.Sub", 8))
    )
    assert {"Sub", "Single", "Constants"} <= {i.label for i in items}


@pytest.mark.asyncio
async def test_signature_help_for_a_function(client):
    uri = open_file(client, CIRCUIT)
    help = await client.text_document_signature_help_async(
        types.SignatureHelpParams(text_document=doc(uri), position=position_of(CIRCUIT, "gain(x, 3)", 8))
    )
    assert help.signatures[0].label == "gain(Real u, Real k) -> Real y"
    assert help.active_parameter == 1


@pytest.mark.asyncio
async def test_semantic_tokens_and_folding(client):
    uri = open_file(client, CIRCUIT)
    legend = client.initialize_result.capabilities.semantic_tokens_provider.legend
    tokens = await client.text_document_semantic_tokens_full_async(
        types.SemanticTokensParams(text_document=doc(uri))
    )
    data = tokens.data
    assert len(data) % 5 == 0 and len(data) > 50
    # Decode: the first token is `within`, a keyword.
    assert (data[0], data[1], data[2]) == (0, 0, len("within"))
    assert legend.token_types[data[3]] == "keyword"

    folds = await client.text_document_folding_range_async(
        types.FoldingRangeParams(text_document=doc(uri))
    )
    starts = {f.start_line for f in folds}
    assert position_of(CIRCUIT, "package Circuit").line in starts
    assert position_of(CIRCUIT, "model Decay").line in starts
    assert position_of(CIRCUIT, "equation").line in starts


@pytest.mark.asyncio
async def test_workspace_symbols(client):
    open_file(client, CIRCUIT)
    symbols = await client.workspace_symbol_async(types.WorkspaceSymbolParams(query="deca"))
    assert [s.name for s in symbols][:1] == ["Decay"]
    symbols = await client.workspace_symbol_async(types.WorkspaceSymbolParams(query="MiniLib"))
    assert "MiniLib" in [s.name for s in symbols]


@pytest.mark.asyncio
async def test_out_of_range_positions_are_harmless(client):
    uri = open_file(client, CIRCUIT)
    far = types.Position(line=10_000, character=10_000)
    hover = await client.text_document_hover_async(types.HoverParams(text_document=doc(uri), position=far))
    assert hover is None
    # The server is still answering.
    symbols = await client.text_document_document_symbol_async(
        types.DocumentSymbolParams(text_document=doc(uri))
    )
    assert symbols


MSL = os.environ.get("CAUSA_MSL")


@pytest.mark.asyncio
@pytest.mark.skipif(not MSL, reason="CAUSA_MSL is not set: the MSL tests need Modelica 4.1.0")
async def test_msl_example_opens_clean_and_resolves(client):
    path = pathlib.Path(MSL) / "Modelica" / "Electrical" / "Analog" / "Examples" / "ChuaCircuit.mo"
    uri = open_file(client, path)
    await wait_until(lambda: uri in client.diagnostics, what="MSL diagnostics")
    assert list(client.diagnostics[uri]) == []
    result = await client.text_document_definition_async(
        types.DefinitionParams(
            text_document=doc(uri), position=position_of(path, "Basic.Resistor", len("Basic.R"))
        )
    )
    assert result and result[0].target_uri.endswith("Analog/Basic/Resistor.mo"), result
    hover = await client.text_document_hover_async(
        types.HoverParams(text_document=doc(uri), position=position_of(path, "Basic.Resistor", 7))
    )
    assert "model Modelica.Electrical.Analog.Basic.Resistor" in hover.contents.value


@pytest.mark.asyncio
async def test_formatting_uses_the_causa_formatter(client):
    path = FIXTURES / "Circuit.mo"
    uri = open_file(client, path)
    edits = await client.text_document_formatting_async(
        types.DocumentFormattingParams(
            text_document=doc(uri), options=types.FormattingOptions(tab_size=2, insert_spaces=True)
        )
    )
    # The fixture is already formatted, or the edit keeps every token.
    if edits:
        tokens = lambda s: "".join(s.split())
        assert tokens(edits[0].new_text) == tokens(path.read_text())
