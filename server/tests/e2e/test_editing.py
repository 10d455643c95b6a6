"""End-to-end tests of references, rename, highlights, code actions, inlay
hints, code lenses and semantic diagnostics (pytest-lsp, the real binary)."""

import pytest
from lsprotocol import types

from conftest import FIXTURES, open_file, position_of, wait_until

TANK = FIXTURES / "Tank.mo"
CIRCUIT = FIXTURES / "Circuit.mo"


def doc(uri: str) -> types.TextDocumentIdentifier:
    return types.TextDocumentIdentifier(uri=uri)


def edit(client, uri, version, start, end, text):
    client.text_document_did_change(
        types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
            content_changes=[
                types.TextDocumentContentChangePartial(range=types.Range(start=start, end=end), text=text)
            ],
        )
    )


def after(pos: types.Position, n: int) -> types.Position:
    return types.Position(line=pos.line, character=pos.character + n)


def codes(client, uri):
    return [d.code for d in client.diagnostics.get(uri, [])]


@pytest.mark.asyncio
async def test_references_include_modifiers_and_arguments(client):
    uri = open_file(client, TANK)
    refs = await client.text_document_references_async(
        types.ReferenceParams(
            text_document=doc(uri),
            position=position_of(TANK, "Real area = 0.01", 6),
            context=types.ReferenceContext(include_declaration=True),
        )
    )
    lines = sorted(r.range.start.line for r in refs)
    assert lines == sorted(
        [
            position_of(TANK, "Real area = 0.01").line,
            position_of(TANK, "outflow(level, area)").line,
            position_of(TANK, "tank(area").line,
        ]
    ), refs
    # The function's own `area` input is another declaration.
    assert position_of(TANK, "q := area").line not in lines


@pytest.mark.asyncio
async def test_rename_across_the_file_and_refusals(client):
    uri = open_file(client, TANK)
    at = position_of(TANK, "Height level", 8)
    prepared = await client.text_document_prepare_rename_async(
        types.PrepareRenameParams(text_document=doc(uri), position=at)
    )
    assert prepared.placeholder == "level"
    result = await client.text_document_rename_async(
        types.RenameParams(text_document=doc(uri), position=at, new_name="height")
    )
    edits = result.changes[uri]
    assert len(edits) == 3, edits  # the declaration, der(level), outflow(level, ...)
    assert all(e.new_text == "height" for e in edits)

    with pytest.raises(Exception, match="keyword"):
        await client.text_document_rename_async(
            types.RenameParams(text_document=doc(uri), position=at, new_name="equation")
        )
    # Built-in and library classes cannot be renamed.
    with pytest.raises(Exception, match="built-in"):
        await client.text_document_prepare_rename_async(
            types.PrepareRenameParams(text_document=doc(uri), position=position_of(TANK, "Real area", 1))
        )
    circuit = open_file(client, CIRCUIT)
    with pytest.raises(Exception, match="outside the workspace"):
        await client.text_document_prepare_rename_async(
            types.PrepareRenameParams(text_document=doc(circuit), position=position_of(CIRCUIT, "Sub.A a", 4))
        )


@pytest.mark.asyncio
async def test_document_highlight(client):
    uri = open_file(client, TANK)
    highlights = await client.text_document_document_highlight_async(
        types.DocumentHighlightParams(text_document=doc(uri), position=position_of(TANK, "der(level)", 5))
    )
    assert len(highlights) == 3
    kinds = sorted(h.kind for h in highlights)
    assert types.DocumentHighlightKind.Write in kinds


@pytest.mark.asyncio
async def test_semantic_diagnostics_and_did_you_mean(client):
    uri = open_file(client, TANK)
    await wait_until(lambda: uri in client.diagnostics, what="first diagnostics")
    at = position_of(TANK, "outflow(level, area)", len("outflow("))
    edit(client, uri, 2, at, after(at, len("level")), "levl")
    await wait_until(lambda: "ER001" in codes(client, uri), what="an unknown name")
    diagnostic = next(d for d in client.diagnostics[uri] if d.code == "ER001")
    assert "did you mean `level`" in diagnostic.message
    assert diagnostic.range.start == at
    actions = await client.text_document_code_action_async(
        types.CodeActionParams(
            text_document=doc(uri),
            range=diagnostic.range,
            context=types.CodeActionContext(diagnostics=[diagnostic]),
        )
    )
    fix = next(a for a in actions if a.title == "Change `levl` to `level`")
    assert fix.kind == types.CodeActionKind.QuickFix
    (text_edit,) = fix.edit.changes[uri]
    assert text_edit.new_text == "level"
    edit(client, uri, 3, text_edit.range.start, text_edit.range.end, text_edit.new_text)
    await wait_until(lambda: codes(client, uri) == [], what="the fix")


@pytest.mark.asyncio
async def test_balance_check_and_edits_in_a_used_file(client):
    tank = open_file(client, TANK)
    user_uri = "untitled:UseTank"
    client.text_document_did_open(
        types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(
                uri=user_uri,
                language_id="modelica",
                version=1,
                text="model UseTank\n  Tank.Level t;\n  Real extra;\nend UseTank;\n",
            )
        )
    )
    await wait_until(lambda: "WF001" in codes(client, user_uri), what="the balance warning")
    warning = next(d for d in client.diagnostics[user_uri] if d.code == "WF001")
    assert "1 equations for 2 unknowns" in warning.message or "not balanced" in warning.message
    assert warning.range.start.line == 0  # on the model's name, not the whole class

    # Break `Tank.Level` in its own file: the user's diagnostics follow.
    at = position_of(TANK, "-outflow(level, area)", len("-outflow(level, "))
    edit(client, tank, 2, at, after(at, len("area")), "areaa")
    await wait_until(lambda: "ER001" in codes(client, user_uri), what="the error from Tank.mo")
    error = next(d for d in client.diagnostics[user_uri] if d.code == "ER001")
    assert error.message.startswith("in Tank.mo:")
    assert error.related_information[0].location.uri.endswith("Tank.mo")


@pytest.mark.asyncio
async def test_end_name_and_missing_end_fixes(client):
    uri = open_file(client, TANK)
    at = position_of(TANK, "end Level;", 4)
    edit(client, uri, 2, at, after(at, 5), "Levle")
    await wait_until(lambda: "EP003" in codes(client, uri), what="a mismatched end name")
    diagnostic = next(d for d in client.diagnostics[uri] if d.code == "EP003")
    actions = await client.text_document_code_action_async(
        types.CodeActionParams(
            text_document=doc(uri), range=diagnostic.range, context=types.CodeActionContext(diagnostics=[diagnostic])
        )
    )
    assert any(a.title == "Change the end name to `Level`" for a in actions), actions

    broken = "untitled:Broken"
    client.text_document_did_open(
        types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(
                uri=broken, language_id="modelica", version=1, text="model M\n  Real x;\nequation\n  x = 1;\n"
            )
        )
    )
    zero = types.Position(line=0, character=0)
    actions = await client.text_document_code_action_async(
        types.CodeActionParams(
            text_document=doc(broken), range=types.Range(start=zero, end=zero), context=types.CodeActionContext(diagnostics=[])
        )
    )
    fix = next(a for a in actions if a.title == "Add missing `end M;`")
    assert fix.edit.changes[broken][0].new_text == "end M;\n"


@pytest.mark.asyncio
async def test_inlay_hints_and_code_lenses(client):
    uri = open_file(client, TANK)
    lines = TANK.read_text().count("\n")
    hints = await client.text_document_inlay_hint_async(
        types.InlayHintParams(
            text_document=doc(uri),
            range=types.Range(start=types.Position(line=0, character=0), end=types.Position(line=lines, character=0)),
        )
    )
    labels = [h.label for h in hints]
    assert "h:" in labels and "[m]" in labels, labels
    assert "area:" not in labels  # the argument is already named `area`
    h = next(h for h in hints if h.label == "h:")
    assert h.position == position_of(TANK, "level, area)")

    lenses = await client.text_document_code_lens_async(types.CodeLensParams(text_document=doc(uri)))
    assert [lens.command.command for lens in lenses] == ["modelica.simulate", "modelica.codegen"]
    assert list(lenses[0].command.arguments) == [uri, "Tank.Level"]
    assert lenses[0].range.start == position_of(TANK, "Level\n", 0)


@pytest.mark.asyncio
async def test_workspace_symbols_reach_unopened_workspace_files(client):
    symbols = await client.workspace_symbol_async(types.WorkspaceSymbolParams(query="UsesLev"))
    assert [s.name for s in symbols] == ["UsesLevel"]
    assert symbols[0].location.uri.endswith("Tank.mo")
