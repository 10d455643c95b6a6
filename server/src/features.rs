//! Feature handlers: call `causa_ide::ide` on the session and convert the
//! results to LSP types (positions through [`crate::convert`] only).

use crate::convert;
use crate::server::State;
use causa_ide::ide::folding::{self, FoldKind};
use causa_ide::ide::highlight::{self, Modifier, TokenKind};
use causa_ide::ide::symbols::{self, SymbolKind};
use ropey::Rope;
use tower_lsp_server::ls_types as lsp;

fn symbol_kind(kind: SymbolKind) -> lsp::SymbolKind {
    match kind {
        SymbolKind::Package => lsp::SymbolKind::PACKAGE,
        SymbolKind::Model | SymbolKind::Class | SymbolKind::Block => lsp::SymbolKind::CLASS,
        SymbolKind::Connector => lsp::SymbolKind::INTERFACE,
        SymbolKind::Record => lsp::SymbolKind::STRUCT,
        SymbolKind::Type => lsp::SymbolKind::TYPE_PARAMETER,
        SymbolKind::Function => lsp::SymbolKind::FUNCTION,
        SymbolKind::Operator => lsp::SymbolKind::OPERATOR,
        SymbolKind::Enumeration => lsp::SymbolKind::ENUM,
        SymbolKind::EnumLiteral => lsp::SymbolKind::ENUM_MEMBER,
        SymbolKind::Component => lsp::SymbolKind::VARIABLE,
        SymbolKind::Parameter => lsp::SymbolKind::PROPERTY,
        SymbolKind::Constant => lsp::SymbolKind::CONSTANT,
    }
}

fn to_lsp_symbol(rope: &Rope, symbol: &symbols::DocumentSymbol) -> lsp::DocumentSymbol {
    #[allow(deprecated, reason = "`deprecated` is a required field of the struct")]
    lsp::DocumentSymbol {
        name: symbol.name.clone(),
        detail: (!symbol.detail.is_empty()).then(|| symbol.detail.clone()),
        kind: symbol_kind(symbol.kind),
        tags: None,
        deprecated: None,
        range: convert::span_to_range(rope, symbol.span),
        selection_range: convert::span_to_range(rope, symbol.name_span),
        children: Some(
            symbol
                .children
                .iter()
                .map(|child| to_lsp_symbol(rope, child))
                .collect(),
        ),
    }
}

pub fn document_symbols(state: &State, uri: &lsp::Uri) -> Option<Vec<lsp::DocumentSymbol>> {
    let doc = state.doc(uri)?;
    let analysis = state.host.analysis().file(doc.file);
    Some(
        symbols::document_symbols(&analysis.ast)
            .iter()
            .map(|symbol| to_lsp_symbol(&doc.rope, symbol))
            .collect(),
    )
}

pub fn folding_ranges(state: &State, uri: &lsp::Uri) -> Option<Vec<lsp::FoldingRange>> {
    let doc = state.doc(uri)?;
    let mut out = Vec::new();
    for fold in folding::folding_ranges(&doc.parse, &doc.text) {
        let start = convert::offset_to_position(&doc.rope, fold.range.start);
        let end = convert::offset_to_position(&doc.rope, fold.range.end);
        // Keep the closing line (`end M;`, `end when;`) visible.
        let end_line = match fold.kind {
            FoldKind::Comment => end.line,
            FoldKind::Region => end.line.saturating_sub(1),
        };
        if end_line <= start.line {
            continue;
        }
        out.push(lsp::FoldingRange {
            start_line: start.line,
            start_character: None,
            end_line,
            end_character: None,
            kind: Some(match fold.kind {
                FoldKind::Comment => lsp::FoldingRangeKind::Comment,
                FoldKind::Region => lsp::FoldingRangeKind::Region,
            }),
            collapsed_text: None,
        });
    }
    Some(out)
}

pub fn semantic_tokens_legend() -> lsp::SemanticTokensLegend {
    let token_type = |kind: TokenKind| match kind {
        TokenKind::Namespace => lsp::SemanticTokenType::NAMESPACE,
        TokenKind::Type => lsp::SemanticTokenType::TYPE,
        TokenKind::Function => lsp::SemanticTokenType::FUNCTION,
        TokenKind::Variable => lsp::SemanticTokenType::VARIABLE,
        TokenKind::Parameter => lsp::SemanticTokenType::PARAMETER,
        TokenKind::Property => lsp::SemanticTokenType::PROPERTY,
        TokenKind::EnumMember => lsp::SemanticTokenType::ENUM_MEMBER,
        TokenKind::Keyword => lsp::SemanticTokenType::KEYWORD,
        TokenKind::Comment => lsp::SemanticTokenType::COMMENT,
        TokenKind::String => lsp::SemanticTokenType::STRING,
        TokenKind::Number => lsp::SemanticTokenType::NUMBER,
        TokenKind::Operator => lsp::SemanticTokenType::OPERATOR,
        TokenKind::Decorator => lsp::SemanticTokenType::DECORATOR,
    };
    let modifier = |m: Modifier| match m {
        Modifier::Declaration => lsp::SemanticTokenModifier::DECLARATION,
        Modifier::Readonly => lsp::SemanticTokenModifier::READONLY,
        Modifier::DefaultLibrary => lsp::SemanticTokenModifier::DEFAULT_LIBRARY,
        Modifier::Documentation => lsp::SemanticTokenModifier::DOCUMENTATION,
    };
    lsp::SemanticTokensLegend {
        token_types: TokenKind::ALL.iter().map(|&k| token_type(k)).collect(),
        token_modifiers: Modifier::ALL.iter().map(|&m| modifier(m)).collect(),
    }
}

/// Semantic tokens, delta-encoded; tokens that span lines (block comments,
/// long strings) are split per line.
pub fn semantic_tokens(
    state: &State,
    uri: &lsp::Uri,
    range: Option<lsp::Range>,
) -> Option<lsp::SemanticTokens> {
    let doc = state.doc(uri)?;
    let bytes = range.map(|r| convert::range_from_lsp(&doc.rope, r));
    let tokens = highlight::highlight(&doc.parse, &doc.text, bytes);
    let mut data = Vec::with_capacity(tokens.len());
    let (mut prev_line, mut prev_start) = (0u32, 0u32);
    let mut push = |line: u32, start: u32, length: u32, kind: TokenKind, modifiers: u32| {
        if length == 0 {
            return;
        }
        let delta_line = line - prev_line;
        let delta_start = if delta_line == 0 {
            start - prev_start
        } else {
            start
        };
        data.push(lsp::SemanticToken {
            delta_line,
            delta_start,
            length,
            token_type: kind as u32,
            token_modifiers_bitset: modifiers,
        });
        prev_line = line;
        prev_start = start;
    };
    for token in tokens {
        let start = convert::offset_to_position(&doc.rope, token.range.start);
        let end = convert::offset_to_position(&doc.rope, token.range.end);
        for line in start.line..=end.line {
            let from = if line == start.line {
                start.character
            } else {
                0
            };
            let to = if line == end.line {
                end.character
            } else {
                let line_end =
                    convert::position_to_offset(&doc.rope, lsp::Position::new(line, u32::MAX));
                convert::offset_to_position(&doc.rope, line_end).character
            };
            push(
                line,
                from,
                to.saturating_sub(from),
                token.kind,
                token.modifiers,
            );
        }
    }
    Some(lsp::SemanticTokens {
        result_id: None,
        data,
    })
}

/// The open document and the byte offset of a position in it.
fn doc_offset<'s>(
    state: &'s State,
    at: &lsp::TextDocumentPositionParams,
) -> Option<(&'s crate::document::Document, usize)> {
    let doc = state.doc(&at.text_document.uri)?;
    Some((doc, convert::position_to_offset(&doc.rope, at.position)))
}

pub fn hover(state: &mut State, at: &lsp::TextDocumentPositionParams) -> Option<lsp::Hover> {
    let (doc, offset) = doc_offset(state, at)?;
    let (file, rope) = (doc.file, doc.rope.clone());
    let result = causa_ide::ide::hover::hover(&mut state.host, file, offset)?;
    Some(lsp::Hover {
        contents: lsp::HoverContents::Markup(lsp::MarkupContent {
            kind: lsp::MarkupKind::Markdown,
            value: result.markdown,
        }),
        range: Some(convert::range_to_lsp(&rope, result.range)),
    })
}

pub fn definition(
    state: &mut State,
    at: &lsp::TextDocumentPositionParams,
) -> Option<lsp::GotoDefinitionResponse> {
    let (doc, offset) = doc_offset(state, at)?;
    let file = doc.file;
    let target = causa_ide::ide::resolve::goto_definition(&mut state.host, file, offset)?;
    let uri = state.uri_of(target.file)?;
    let rope = state.rope_of(target.file);
    Some(lsp::GotoDefinitionResponse::Link(vec![lsp::LocationLink {
        origin_selection_range: None,
        target_uri: uri,
        target_range: convert::span_to_range(&rope, target.full_span),
        target_selection_range: convert::span_to_range(&rope, target.focus_span),
    }]))
}

pub fn completion(
    state: &mut State,
    at: &lsp::TextDocumentPositionParams,
) -> Option<lsp::CompletionResponse> {
    use causa_ide::ide::completion::{self, CompletionKind};
    let (doc, offset) = doc_offset(state, at)?;
    let file = doc.file;
    let items = completion::completions(&mut state.host, file, offset)
        .into_iter()
        .map(|item| lsp::CompletionItem {
            kind: Some(match item.kind {
                CompletionKind::Keyword => lsp::CompletionItemKind::KEYWORD,
                CompletionKind::Snippet => lsp::CompletionItemKind::SNIPPET,
                CompletionKind::Function => lsp::CompletionItemKind::FUNCTION,
                CompletionKind::Class => lsp::CompletionItemKind::CLASS,
                CompletionKind::Package => lsp::CompletionItemKind::MODULE,
                CompletionKind::Type => lsp::CompletionItemKind::TYPE_PARAMETER,
                CompletionKind::Component => lsp::CompletionItemKind::VARIABLE,
                CompletionKind::EnumLiteral => lsp::CompletionItemKind::ENUM_MEMBER,
            }),
            detail: item.detail,
            documentation: item.documentation.map(|value| {
                lsp::Documentation::MarkupContent(lsp::MarkupContent {
                    kind: lsp::MarkupKind::Markdown,
                    value,
                })
            }),
            insert_text_format: Some(if item.is_snippet {
                lsp::InsertTextFormat::SNIPPET
            } else {
                lsp::InsertTextFormat::PLAIN_TEXT
            }),
            insert_text: item.insert_text,
            label: item.label,
            ..lsp::CompletionItem::default()
        })
        .collect();
    Some(lsp::CompletionResponse::Array(items))
}

pub fn signature_help(
    state: &mut State,
    at: &lsp::TextDocumentPositionParams,
) -> Option<lsp::SignatureHelp> {
    let (doc, offset) = doc_offset(state, at)?;
    let file = doc.file;
    let info = causa_ide::ide::signature::signature_help(&mut state.host, file, offset)?;
    let markdown = |value: String| {
        lsp::Documentation::MarkupContent(lsp::MarkupContent {
            kind: lsp::MarkupKind::Markdown,
            value,
        })
    };
    Some(lsp::SignatureHelp {
        signatures: vec![lsp::SignatureInformation {
            label: info.label,
            documentation: info.documentation.map(markdown),
            parameters: Some(
                info.parameters
                    .into_iter()
                    .map(|p| lsp::ParameterInformation {
                        label: lsp::ParameterLabel::Simple(p.label),
                        documentation: p.documentation.map(markdown),
                    })
                    .collect(),
            ),
            active_parameter: Some(info.active_parameter as u32),
        }],
        active_signature: Some(0),
        active_parameter: Some(info.active_parameter as u32),
    })
}

pub fn document_links(state: &mut State, uri: &lsp::Uri) -> Option<Vec<lsp::DocumentLink>> {
    let doc = state.doc(uri)?;
    let links = causa_ide::ide::links::document_links(&state.host, doc.file);
    Some(
        links
            .into_iter()
            .filter_map(|link| {
                Some(lsp::DocumentLink {
                    range: convert::range_to_lsp(&doc.rope, link.range),
                    target: Some(lsp::Uri::from_file_path(&link.target)?),
                    tooltip: None,
                    data: None,
                })
            })
            .collect(),
    )
}

/// Symbols of the open documents and the workspace files matching
/// `query`, then the library top-level packages (found from directory
/// listings only).
pub fn workspace_symbols(state: &mut State, query: &str) -> Vec<lsp::WorkspaceSymbol> {
    let mut out = Vec::new();
    for file in crate::navigation::searched_files(state) {
        let analysis = state.host.analysis().file(file);
        let outline = symbols::document_symbols(&analysis.ast);
        let mut found = Vec::new();
        symbols::flatten_matching(&outline, query, None, &mut found);
        if found.is_empty() {
            continue;
        }
        let (Some(uri), rope) = (state.uri_of(file), state.rope_of(file)) else {
            continue;
        };
        for (symbol, container) in found {
            out.push(lsp::WorkspaceSymbol {
                name: symbol.name.clone(),
                kind: symbol_kind(symbol.kind),
                tags: None,
                container_name: container,
                location: lsp::OneOf::Left(lsp::Location::new(
                    uri.clone(),
                    convert::span_to_range(&rope, symbol.name_span),
                )),
                data: None,
            });
        }
    }
    let query = query.to_lowercase();
    let roots = state.host.roots().clone();
    for package in roots.top_level_packages(state.host.loader()) {
        if !package.name.to_lowercase().contains(&query) {
            continue;
        }
        let Some(uri) = lsp::Uri::from_file_path(package.file()) else {
            continue;
        };
        out.push(lsp::WorkspaceSymbol {
            name: package.name.clone(),
            kind: lsp::SymbolKind::PACKAGE,
            tags: None,
            container_name: Some("library".to_owned()),
            location: lsp::OneOf::Right(lsp::WorkspaceLocation { uri }),
            data: None,
        });
    }
    out
}

/// Document or range formatting with `causa_syntax::format` (the code
/// `causa fmt` uses). Text with syntax errors is refused with a message.
pub fn format(
    state: &State,
    uri: &lsp::Uri,
    range: Option<lsp::Range>,
) -> tower_lsp_server::jsonrpc::Result<Option<Vec<lsp::TextEdit>>> {
    let Some(doc) = state.doc(uri) else {
        return Ok(None);
    };
    let refused = |error: causa_syntax::format::FormatError| tower_lsp_server::jsonrpc::Error {
        // LSP `RequestFailed`.
        code: tower_lsp_server::jsonrpc::ErrorCode::ServerError(-32803),
        message: error.to_string().into(),
        data: None,
    };
    let edit = match range {
        None => {
            let formatted = causa_syntax::format(&doc.text).map_err(refused)?;
            if formatted == *doc.text {
                return Ok(Some(Vec::new()));
            }
            causa_syntax::TextEdit {
                start: 0,
                old_end: doc.text.len(),
                new_text: formatted,
            }
        }
        Some(range) => {
            let bytes = convert::range_from_lsp(&doc.rope, range);
            causa_syntax::format::format_range(&doc.text, bytes).map_err(refused)?
        }
    };
    Ok(Some(vec![lsp::TextEdit {
        range: convert::range_to_lsp(&doc.rope, edit.start..edit.old_end),
        new_text: edit.new_text,
    }]))
}
