//! Turning tree-sitter ERROR and MISSING nodes into diagnostics.
//!
//! tree-sitter names grammar symbols (`component_reference`, `';'`); users
//! think in Modelica terms ("a name", "`;`", "an expression"). This module
//! translates, using the parser's own lookahead tables to say what would have
//! been valid at the point of the error.

use causa_base::{Diagnostic, FileId, Span, codes};
use tree_sitter::{Node, Tree};

/// At most this many syntax errors are reported per file; the rest add
/// nothing a user can act on before fixing the first ones.
const MAX_ERRORS: usize = 100;

pub(crate) fn collect(file: FileId, text: &str, tree: &Tree) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let root = tree.root_node();
    if !root.has_error() {
        return out;
    }
    let mut cursor = root.walk();
    // Pre-order walk that only enters subtrees containing an error.
    'walk: loop {
        let node = cursor.node();
        let mut descend = node.has_error();
        if node.is_missing() {
            out.push(missing(file, text, node));
            descend = false;
        } else if node.is_error() {
            out.push(unexpected(file, text, node));
            descend = false;
        }
        if out.len() >= MAX_ERRORS {
            break;
        }
        if descend && cursor.goto_first_child() {
            continue;
        }
        loop {
            if cursor.goto_next_sibling() {
                continue 'walk;
            }
            if !cursor.goto_parent() {
                break 'walk;
            }
        }
    }
    out
}

fn missing(file: FileId, text: &str, node: Node) -> Diagnostic {
    let what = describe_symbol(node.kind(), node.is_named());
    // A MISSING node is zero-width; point just after the previous token so
    // the caret sits where the user must type.
    let at = previous_token_end(node).unwrap_or(node.start_byte());
    let span = Span::new(file, at..at);
    let after = previous_token_text(text, node)
        .map(|t| format!(" after `{t}`"))
        .unwrap_or_default();
    Diagnostic::error(codes::EP002, format!("expected {what}{after}"), span)
}

fn unexpected(file: FileId, text: &str, node: Node) -> Diagnostic {
    let first = first_leaf(node);
    let (start, end) = (first.start_byte(), first.end_byte());
    let span = Span::new(file, start..end);
    let message = if start >= text.len() {
        "unexpected end of file".to_string()
    } else {
        let token = text.get(start..end).unwrap_or("");
        format!("unexpected {}", describe_token(first, token))
    };
    let mut diag = Diagnostic::error(codes::EP001, message, span);
    if let Some(expected) = expected_before(node) {
        diag = diag.with_hint(format!("expected {expected}"));
    }
    if node.end_byte() > end + 1 {
        let rest = Span::new(file, end..node.end_byte());
        diag = diag.with_label(rest, "the parser skipped this text while recovering");
    }
    diag
}

/// How to name an offending token in a message.
fn describe_token(node: Node, token: &str) -> String {
    match node.kind() {
        "identifier" | "quoted_identifier" => format!("name `{token}`"),
        "unsigned_number" => format!("number `{token}`"),
        "string" => "string".to_string(),
        "comment" => "comment".to_string(),
        _ => {
            let short: String = token.chars().take(40).collect();
            if short.is_empty() {
                "text".to_string()
            } else {
                format!("`{short}`")
            }
        }
    }
}

/// Describe a grammar symbol in Modelica words.
fn describe_symbol(kind: &str, named: bool) -> String {
    if !named {
        return format!("`{kind}`");
    }
    match kind {
        "identifier" | "quoted_identifier" => "a name".into(),
        "unsigned_number" => "a number".into(),
        "string" => "a string".into(),
        "end_expression" => "`end`".into(),
        "boolean" => "`true` or `false`".into(),
        other => format!("{}", other.replace('_', " ")),
    }
}

/// Tokens that can start an expression: when several of them are valid we say
/// "an expression" instead of listing them.
const EXPRESSION_STARTS: &[&str] = &[
    "identifier",
    "unsigned_number",
    "string",
    "(",
    "{",
    "[",
    "true",
    "false",
    "der",
    "initial",
    "pure",
    "not",
    "-",
    "+",
];

/// What the parser would have accepted just before `error`, from the parse
/// state after the last good token.
fn expected_before(error: Node) -> Option<String> {
    let prev = previous_leaf(error)?;
    let state = prev.next_parse_state();
    let language = error.language();
    let mut lookahead = language.lookahead_iterator(state)?;
    let mut symbols: Vec<(&'static str, bool)> = Vec::new();
    for sym in &mut lookahead {
        if !language.node_kind_is_visible(sym) {
            continue;
        }
        let Some(name) = language.node_kind_for_id(sym) else {
            continue;
        };
        // Leak-free: names are 'static in the generated parser; re-borrow
        // through the language table.
        let name: &'static str = static_name(name);
        let named = language.node_kind_is_named(sym);
        if matches!(name, "comment" | "ERROR" | "end") && named {
            continue;
        }
        if !symbols.contains(&(name, named)) {
            symbols.push((name, named));
        }
    }
    if symbols.is_empty() {
        return None;
    }
    let expr_hits = symbols
        .iter()
        .filter(|(n, _)| EXPRESSION_STARTS.contains(n))
        .count();
    let mut words: Vec<String> = Vec::new();
    let expression = expr_hits >= 4;
    for (name, named) in &symbols {
        if expression && EXPRESSION_STARTS.contains(name) {
            continue;
        }
        words.push(describe_symbol(name, *named));
    }
    if expression {
        words.push("an expression".into());
    }
    words.dedup();
    const MAX_WORDS: usize = 6;
    let many = words.len() > MAX_WORDS;
    words.truncate(MAX_WORDS);
    Some(join_words(&words, many))
}

fn static_name(name: &str) -> &'static str {
    // Every symbol name the grammar can produce, so messages can hold
    // `&'static str` without allocation per lookahead symbol.
    match tree_sitter_modelica_names().iter().find(|n| **n == name) {
        Some(n) => n,
        None => "symbol",
    }
}

fn tree_sitter_modelica_names() -> &'static [&'static str] {
    use std::sync::OnceLock;
    static NAMES: OnceLock<Vec<&'static str>> = OnceLock::new();
    NAMES.get_or_init(|| {
        let language = crate::language();
        (0..language.node_kind_count() as u16)
            .filter_map(|id| language.node_kind_for_id(id))
            .map(|n| &*Box::leak(n.to_owned().into_boxed_str()))
            .collect()
    })
}

fn join_words(words: &[String], more: bool) -> String {
    match words {
        [] => String::new(),
        [one] if !more => one.clone(),
        _ if more => format!("{}, …", words.join(", ")),
        [init @ .., last] => format!("{} or {}", init.join(", "), last),
    }
}

fn first_leaf(mut node: Node) -> Node {
    while let Some(child) = node.child(0) {
        node = child;
    }
    node
}

fn last_leaf(mut node: Node) -> Node {
    while node.child_count() > 0 {
        match node.child(node.child_count() as u32 - 1) {
            Some(child) => node = child,
            None => break,
        }
    }
    node
}

/// The last token before `node` that is not an extra (comment) nor missing.
fn previous_leaf(node: Node) -> Option<Node> {
    let mut current = node;
    loop {
        if let Some(prev) = current.prev_sibling() {
            let leaf = last_leaf(prev);
            if leaf.is_extra() || leaf.is_missing() || leaf.end_byte() == leaf.start_byte() {
                current = prev;
                continue;
            }
            return Some(leaf);
        }
        current = current.parent()?;
    }
}

fn previous_token_end(node: Node) -> Option<usize> {
    previous_leaf(node).map(|n| n.end_byte())
}

fn previous_token_text<'t>(text: &'t str, node: Node) -> Option<&'t str> {
    let leaf = previous_leaf(node)?;
    let t = text.get(leaf.start_byte()..leaf.end_byte())?;
    (t.len() <= 40 && !t.contains('\n')).then_some(t)
}
