//! References, document highlight, rename, code actions, inlay hints and
//! code lenses: `causa_ide::ide::{references, actions}` converted to LSP.
//!
//! The files searched for references are the open documents and the
//! Modelica files of the workspace folders (found through the library
//! layout; files over [`MAX_SEARCHED_FILE_BYTES`] are skipped, so one huge
//! generated file cannot stall a rename). A file may be edited by a rename
//! when it is inside a workspace folder or outside every library root.

use crate::convert;
use crate::server::State;
use causa_base::FileId;
use causa_ide::AnalysisHost;
use causa_ide::ide::{actions, imports, references};
use std::collections::HashMap;
use std::path::PathBuf;
use tower_lsp_server::jsonrpc;
use tower_lsp_server::ls_types as lsp;

/// Workspace files larger than this are not searched for references.
const MAX_SEARCHED_FILE_BYTES: u64 = 4 << 20;

fn request_failed(message: impl Into<String>) -> jsonrpc::Error {
    jsonrpc::Error {
        // LSP `RequestFailed`: the request was valid but could not be done.
        code: jsonrpc::ErrorCode::ServerError(-32803),
        message: message.into().into(),
        data: None,
    }
}

/// The open documents' files, then every workspace file.
pub fn searched_files(state: &mut State) -> Vec<FileId> {
    let mut files: Vec<FileId> = state.docs.values().map(|d| d.file).collect();
    let dirs = state.workspace_dirs.clone();
    for dir in dirs {
        let loader = state.host.loader();
        let Ok(packages) = causa_ide::library::packages_in_root(loader, &dir) else {
            continue;
        };
        for package in packages {
            let listing = state.host.list_library(&package);
            for file in &listing.files {
                let small =
                    std::fs::metadata(&file.path).is_ok_and(|m| m.len() <= MAX_SEARCHED_FILE_BYTES);
                if !small && state.host.db().try_file_id(&file.path).is_none() {
                    continue;
                }
                if let Ok(id) = state.host.load_library_file(file)
                    && !files.contains(&id)
                {
                    files.push(id);
                }
            }
        }
    }
    files
}

/// Whether a rename may edit `file`.
pub fn editable(workspace_dirs: &[PathBuf]) -> impl Fn(&AnalysisHost, FileId) -> bool + '_ {
    move |host: &AnalysisHost, file: FileId| {
        let path = host.db().path(file);
        workspace_dirs.iter().any(|d| path.starts_with(d))
            || !host.roots().dirs().any(|d| path.starts_with(d))
    }
}

fn location(state: &State, file: FileId, range: std::ops::Range<usize>) -> Option<lsp::Location> {
    let uri = state.uri_of(file)?;
    let rope = state.rope_of(file);
    Some(lsp::Location::new(uri, convert::range_to_lsp(&rope, range)))
}

pub fn references(state: &mut State, params: &lsp::ReferenceParams) -> Option<Vec<lsp::Location>> {
    let at = &params.text_document_position;
    let doc = state.doc(&at.text_document.uri)?;
    let (file, offset) = (
        doc.file,
        convert::position_to_offset(&doc.rope, at.position),
    );
    let others = searched_files(state);
    let found = references::find_references(&mut state.host, file, offset, &others)?;
    let mut ropes = HashMap::new();
    let mut out = Vec::new();
    for reference in found {
        if reference.is_declaration && !params.context.include_declaration {
            continue;
        }
        let Some(uri) = state.uri_of(reference.file) else {
            continue;
        };
        let rope = ropes
            .entry(reference.file)
            .or_insert_with(|| state.rope_of(reference.file));
        out.push(lsp::Location::new(
            uri,
            convert::range_to_lsp(rope, reference.range),
        ));
    }
    Some(out)
}

pub fn document_highlight(
    state: &mut State,
    at: &lsp::TextDocumentPositionParams,
) -> Option<Vec<lsp::DocumentHighlight>> {
    let doc = state.doc(&at.text_document.uri)?;
    let (file, rope) = (doc.file, doc.rope.clone());
    let offset = convert::position_to_offset(&rope, at.position);
    let found = references::highlights(&mut state.host, file, offset);
    Some(
        found
            .into_iter()
            .map(|r| lsp::DocumentHighlight {
                range: convert::range_to_lsp(&rope, r.range),
                kind: Some(if r.is_declaration {
                    lsp::DocumentHighlightKind::WRITE
                } else {
                    lsp::DocumentHighlightKind::READ
                }),
            })
            .collect(),
    )
}

pub fn prepare_rename(
    state: &mut State,
    at: &lsp::TextDocumentPositionParams,
) -> jsonrpc::Result<Option<lsp::PrepareRenameResponse>> {
    let Some(doc) = state.doc(&at.text_document.uri) else {
        return Ok(None);
    };
    let (file, rope) = (doc.file, doc.rope.clone());
    let offset = convert::position_to_offset(&rope, at.position);
    let dirs = state.workspace_dirs.clone();
    let (range, placeholder) =
        references::prepare_rename(&mut state.host, file, offset, &editable(&dirs))
            .map_err(|e| request_failed(e.0))?;
    Ok(Some(lsp::PrepareRenameResponse::RangeWithPlaceholder {
        range: convert::range_to_lsp(&rope, range),
        placeholder,
    }))
}

pub fn rename(
    state: &mut State,
    params: &lsp::RenameParams,
) -> jsonrpc::Result<Option<lsp::WorkspaceEdit>> {
    let at = &params.text_document_position;
    let Some(doc) = state.doc(&at.text_document.uri) else {
        return Ok(None);
    };
    let (file, offset) = (
        doc.file,
        convert::position_to_offset(&doc.rope, at.position),
    );
    let others = searched_files(state);
    let dirs = state.workspace_dirs.clone();
    let found = references::rename(
        &mut state.host,
        file,
        offset,
        &params.new_name,
        &others,
        &editable(&dirs),
    )
    .map_err(|e| {
        let message = e.0;
        if message.contains("identifier") || message.contains("keyword") {
            jsonrpc::Error::invalid_params(message)
        } else {
            request_failed(message)
        }
    })?;
    let mut changes: HashMap<lsp::Uri, Vec<lsp::TextEdit>> = HashMap::new();
    for reference in found {
        let Some(location) = location(state, reference.file, reference.range) else {
            continue;
        };
        changes
            .entry(location.uri)
            .or_default()
            .push(lsp::TextEdit::new(location.range, params.new_name.clone()));
    }
    Ok(Some(lsp::WorkspaceEdit {
        changes: Some(changes),
        ..lsp::WorkspaceEdit::default()
    }))
}

pub fn code_actions(
    state: &mut State,
    params: &lsp::CodeActionParams,
) -> Option<lsp::CodeActionResponse> {
    let uri = &params.text_document.uri;
    let imports = import_fixes(state, params);
    let doc = state.doc(uri)?;
    let edit = |edits: Vec<(std::ops::Range<usize>, String)>| {
        let edits = edits
            .into_iter()
            .map(|(range, text)| lsp::TextEdit::new(convert::range_to_lsp(&doc.rope, range), text))
            .collect();
        lsp::WorkspaceEdit {
            changes: Some(HashMap::from([(uri.clone(), edits)])),
            ..lsp::WorkspaceEdit::default()
        }
    };
    let mut out = Vec::new();
    for diagnostic in &params.context.diagnostics {
        let code = match &diagnostic.code {
            Some(lsp::NumberOrString::String(code)) => code.as_str(),
            _ => "",
        };
        let range = convert::range_from_lsp(&doc.rope, diagnostic.range);
        if let Some(fix) = actions::fix_for_diagnostic(&doc.text, range, code, &diagnostic.message)
        {
            out.push(lsp::CodeActionOrCommand::CodeAction(lsp::CodeAction {
                title: fix.title,
                kind: Some(lsp::CodeActionKind::QUICKFIX),
                diagnostics: Some(vec![diagnostic.clone()]),
                edit: Some(edit(fix.edits)),
                is_preferred: Some(fix.preferred),
                ..lsp::CodeAction::default()
            }));
        }
    }
    for (diagnostic, fix) in imports {
        out.push(lsp::CodeActionOrCommand::CodeAction(lsp::CodeAction {
            title: fix.title,
            kind: Some(lsp::CodeActionKind::QUICKFIX),
            diagnostics: Some(vec![diagnostic]),
            edit: Some(edit(fix.edits)),
            is_preferred: Some(fix.preferred),
            ..lsp::CodeAction::default()
        }));
    }
    for fix in actions::missing_end_fixes(&doc.parse, &doc.text) {
        out.push(lsp::CodeActionOrCommand::CodeAction(lsp::CodeAction {
            title: fix.title,
            kind: Some(lsp::CodeActionKind::QUICKFIX),
            edit: Some(edit(fix.edits)),
            is_preferred: Some(fix.preferred),
            ..lsp::CodeAction::default()
        }));
    }
    Some(out)
}

/// "Add import" fixes for the unknown class and function names (`ER001`)
/// among the request's diagnostics: the classes of that name in the
/// libraries and workspace packages (`causa_ide::ide::imports`).
fn import_fixes(
    state: &mut State,
    params: &lsp::CodeActionParams,
) -> Vec<(lsp::Diagnostic, actions::Fix)> {
    let Some(doc) = state.doc(&params.text_document.uri) else {
        return Vec::new();
    };
    let (file, rope) = (doc.file, doc.rope.clone());
    let mut out = Vec::new();
    for diagnostic in &params.context.diagnostics {
        let is_er001 =
            matches!(&diagnostic.code, Some(lsp::NumberOrString::String(c)) if c == "ER001");
        let name = ["unknown class `", "unknown function `"]
            .iter()
            .find_map(|p| diagnostic.message.strip_prefix(p))
            .and_then(|rest| rest.split('`').next());
        let (true, Some(name)) = (is_er001, name) else {
            continue;
        };
        let range = convert::range_from_lsp(&rope, diagnostic.range);
        for fix in imports::add_import_fixes(&mut state.host, file, range, name) {
            out.push((diagnostic.clone(), fix));
        }
    }
    out
}

pub fn inlay_hints(
    state: &mut State,
    params: &lsp::InlayHintParams,
) -> Option<Vec<lsp::InlayHint>> {
    let doc = state.doc(&params.text_document.uri)?;
    let (file, rope) = (doc.file, doc.rope.clone());
    let range = convert::range_from_lsp(&rope, params.range);
    let hints = actions::inlay_hints(&mut state.host, file, range);
    Some(
        hints
            .into_iter()
            .map(|hint| {
                let unit = hint.kind == actions::InlayKind::Unit;
                lsp::InlayHint {
                    position: convert::offset_to_position(&rope, hint.offset),
                    label: lsp::InlayHintLabel::String(hint.label),
                    kind: Some(if unit {
                        lsp::InlayHintKind::TYPE
                    } else {
                        lsp::InlayHintKind::PARAMETER
                    }),
                    text_edits: None,
                    tooltip: None,
                    padding_left: Some(unit),
                    padding_right: Some(!unit),
                    data: None,
                }
            })
            .collect(),
    )
}

/// "Simulate" and "Generate code…" on classes with an `experiment`
/// annotation. The commands (`modelica.simulate`, `modelica.codegen`, with
/// the document URI and the model name) are the client's to run.
pub fn code_lenses(state: &State, uri: &lsp::Uri) -> Option<Vec<lsp::CodeLens>> {
    let doc = state.doc(uri)?;
    let analysis = state.host.analysis().file(doc.file);
    let mut out = Vec::new();
    for class in actions::simulatable_classes(&analysis.ast) {
        let range = convert::range_to_lsp(&doc.rope, class.name_range);
        let arguments = Some(vec![
            serde_json::Value::String(uri.as_str().to_owned()),
            serde_json::Value::String(class.model.clone()),
        ]);
        for (title, command) in [
            ("▶ Simulate", "modelica.simulate"),
            ("Generate code…", "modelica.codegen"),
        ] {
            out.push(lsp::CodeLens {
                range,
                command: Some(lsp::Command {
                    title: title.to_owned(),
                    command: command.to_owned(),
                    arguments: arguments.clone(),
                }),
                data: None,
            });
        }
    }
    Some(out)
}
