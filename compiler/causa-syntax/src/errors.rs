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
    collect_in(file, text, tree, None)
}

/// Like [`collect`], looking for ERROR and MISSING nodes only among the
/// nodes that end at or after byte `from` when given. After an incremental
/// reparse of a tree without syntax errors, the parse before the first
/// changed token is the old, error-free one, so every error ends after it;
/// the thousands of nodes of a big file before the edit are not visited.
pub(crate) fn collect_in(
    file: FileId,
    text: &str,
    tree: &Tree,
    from: Option<usize>,
) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let root = tree.root_node();
    if !root.has_error() {
        return out;
    }
    // An unterminated comment, string or quoted name swallows the rest of
    // the file; say that once instead of reporting the debris after it.
    // With `from` (a token start, after an error-free prefix) the scan can
    // start there: every token before it ends before it.
    let unterminated = match from.and_then(|f| Some((f, text.get(f..)?))) {
        Some((f, rest)) => unterminated_token(rest).map(|(at, what)| (at + f, what)),
        None => unterminated_token(text),
    };
    if let Some((at, what)) = unterminated {
        let len = if what == "block comment" { 2 } else { 1 };
        out.push(
            Diagnostic::error(
                codes::EP004,
                format!("unterminated {what}"),
                Span::new(file, at..at + len),
            )
            .with_hint(match what {
                "block comment" => "close it with `*/`",
                "string" => "close it with `\"`",
                _ => "close it with `'`",
            }),
        );
    }
    let cutoff = unterminated.map_or(usize::MAX, |(at, _)| at);
    let from = from.unwrap_or(0);
    let mut cursor = root.walk();
    // Pre-order walk that only enters subtrees containing an error.
    'walk: loop {
        let node = cursor.node();
        if node.start_byte() >= cutoff {
            break;
        }
        // Zero-width MISSING nodes at `from` count.
        let relevant = node.end_byte() >= from;
        let mut descend = relevant && node.has_error();
        if relevant && node.is_missing() {
            out.push(missing(file, text, node));
            descend = false;
        } else if relevant && node.is_error() {
            let d = unexpected(file, text, node);
            if d.span.is_none_or(|s| (s.start as usize) < cutoff) {
                out.push(d);
            }
            descend = false;
        }
        if out.len() >= MAX_ERRORS {
            break;
        }
        if descend {
            // Start at the first child that ends at or after `from`: the
            // ones before it are skipped without a visit each.
            let entered = if from == 0 {
                cursor.goto_first_child()
            } else {
                cursor.goto_first_child_for_byte(from - 1).is_some()
            };
            if entered {
                continue;
            }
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

/// The start of a comment, string or quoted identifier that never ends
/// (MLS 2.3 and 2.4), found by a small scan of the text. The scan jumps
/// between the bytes that matter with `memchr`: it runs on every parse of a
/// file with a syntax error, so on every keystroke that breaks a big file.
fn unterminated_token(text: &str) -> Option<(usize, &'static str)> {
    let b = text.as_bytes();
    let mut i = 0;
    while let Some(off) = memchr::memchr3(b'/', b'"', b'\'', &b[i..]) {
        i += off;
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                i = memchr::memchr(b'\n', &b[i..]).map_or(b.len(), |o| i + o);
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                let start = i;
                match memchr::memmem::find(&b[i + 2..], b"*/") {
                    Some(o) => i += 2 + o + 2,
                    None => return Some((start, "block comment")),
                }
                continue;
            }
            q @ (b'"' | b'\'') => {
                let start = i;
                i += 1;
                loop {
                    // A quoted identifier cannot span lines; a stray `'` is
                    // a different error, reported by the parser.
                    let next = if q == b'"' {
                        b.get(i..).and_then(|rest| memchr::memchr2(b'\\', q, rest))
                    } else {
                        b.get(i..)
                            .and_then(|rest| memchr::memchr3(b'\\', q, b'\n', rest))
                    };
                    let Some(o) = next else {
                        let what = if q == b'"' { "string" } else { "quoted name" };
                        return Some((start, what));
                    };
                    i += o;
                    if b[i] == b'\\' {
                        i += 2;
                        continue;
                    }
                    break;
                }
            }
            _ => {}
        }
        i += 1;
        if i >= b.len() {
            break;
        }
    }
    None
}

fn missing(file: FileId, text: &str, node: Node) -> Diagnostic {
    let in_expression = node
        .parent()
        .is_some_and(|p| p.kind() == "component_reference");
    let what = if in_expression && node.kind() == "identifier" {
        "an expression".to_string()
    } else {
        describe_symbol(node.kind(), node.is_named())
    };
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
    let language = node.language();
    let culprit = first_invalid_leaf(&language, node);
    let (leaf, expected) = match culprit {
        Some(leaf) => {
            // After `end`, the useful answer is which block it closes (`end`
            // could also start an expression, which is never what was meant).
            let closes = previous_leaf(leaf)
                .filter(|p| text.get(p.start_byte()..p.end_byte()) == Some("end"))
                .and_then(|_| block_keyword_in_state(&language, leaf.parse_state()));
            let expected = match closes {
                Some(kw) => Some(format!("`{kw}` (this `end` closes an `{kw}` block)")),
                None => expected_in_state(leaf.parse_state()),
            };
            (Some(leaf), expected)
        }
        None => (None, None),
    };
    let at_eof = only_trivia_after(node);
    let (span, message) = match leaf {
        Some(leaf) => {
            let token = text.get(leaf.start_byte()..leaf.end_byte()).unwrap_or("");
            (
                Span::new(file, leaf.start_byte()..leaf.end_byte()),
                format!("unexpected {}", describe_token(leaf, token)),
            )
        }
        None if at_eof => {
            // Every token was acceptable where it stood: the text simply
            // stops before the construct is complete.
            let end = node.end_byte();
            let what = unclosed_class(text, node)
                .map(|name| format!("; `{name}` is missing its `end {name};`"))
                .unwrap_or_default();
            (
                Span::new(file, end..end),
                format!("unexpected end of file{what}"),
            )
        }
        None => {
            let first = first_leaf(node);
            let token = text.get(first.start_byte()..first.end_byte()).unwrap_or("");
            (
                Span::new(file, first.start_byte()..first.end_byte()),
                format!("unexpected {}", describe_token(first, token)),
            )
        }
    };
    let mut diag = Diagnostic::error(codes::EP001, message, span);
    if let Some(expected) = expected.or_else(|| expected_before(node)) {
        diag = diag.with_hint(format!("expected {expected}"));
    }
    diag
}

/// The block keyword (`if`, `for`, `when`, `while`) valid in `state`, if
/// exactly one is.
fn block_keyword_in_state(
    language: &tree_sitter::LanguageRef<'_>,
    state: u16,
) -> Option<&'static str> {
    let mut found = None;
    for sym in language.lookahead_iterator(state)? {
        let name = symbol_name(sym);
        if !language.node_kind_is_named(sym) && matches!(name, "if" | "for" | "when" | "while") {
            if found.is_some() {
                return None;
            }
            found = Some(name);
        }
    }
    found
}

/// Whether nothing but comments follows `node` in the file.
fn only_trivia_after(node: Node) -> bool {
    let mut current = node;
    loop {
        let mut sibling = current.next_sibling();
        while let Some(s) = sibling {
            if !s.is_extra() && s.start_byte() < s.end_byte() {
                return false;
            }
            sibling = s.next_sibling();
        }
        match current.parent() {
            Some(p) => current = p,
            None => return true,
        }
    }
}

/// The name of the last class opened inside an ERROR node, for "missing
/// `end`" messages on truncated files.
fn unclosed_class(text: &str, error: Node) -> Option<String> {
    let mut cursor = error.walk();
    let mut last = None;
    let mut stack = vec![error];
    while let Some(n) = stack.pop() {
        if n.kind() == "class_prefixes"
            && let Some(next) = n.next_sibling()
        {
            let id = if matches!(next.kind(), "identifier" | "quoted_identifier") {
                Some(next)
            } else {
                next.child(0)
                    .filter(|id| matches!(id.kind(), "identifier" | "quoted_identifier"))
            };
            if let Some(id) = id {
                last = text.get(id.start_byte()..id.end_byte()).map(str::to_string);
            }
        }
        let kids: Vec<Node> = n.children(&mut cursor).collect();
        stack.extend(kids.into_iter().rev());
    }
    last
}

/// Leaves inside an ERROR node keep the parse state they were read in. The
/// first leaf that the grammar does not accept in its own state is where the
/// text went wrong.
fn first_invalid_leaf<'t>(
    language: &tree_sitter::LanguageRef<'_>,
    error: Node<'t>,
) -> Option<Node<'t>> {
    const MAX_LEAVES: usize = 20_000;
    let mut cursor = error.walk();
    let mut seen = 0;
    'walk: loop {
        let node = cursor.node();
        if node.child_count() == 0 && !node.is_extra() && node.start_byte() < node.end_byte() {
            seen += 1;
            if seen > MAX_LEAVES {
                return None;
            }
            let state = node.parse_state();
            let symbol = node.grammar_id();
            // A shift action is the common case and a table lookup; only
            // otherwise scan the state's whole lookahead set (reductions).
            let accepted = language.next_state(state, symbol) != 0
                || language
                    .lookahead_iterator(state)
                    .is_some_and(|mut it| it.any(|s| s == symbol));
            if !accepted {
                return Some(node);
            }
        }
        if cursor.goto_first_child() {
            continue;
        }
        loop {
            if cursor.node() == error {
                return None;
            }
            if cursor.goto_next_sibling() {
                continue 'walk;
            }
            if !cursor.goto_parent() {
                break 'walk;
            }
        }
    }
    None
}

/// How to name an offending token in a message.
fn describe_token(node: Node, token: &str) -> String {
    let is_word = token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    match node.kind() {
        _ if is_word && KEYWORDS.contains(&token) => format!("keyword `{token}`"),
        "identifier" | "quoted_identifier" => format!("name `{token}`"),
        "unsigned_number" => format!("number `{token}`"),
        "string" => "string".to_string(),
        "comment" => "comment".to_string(),
        _ if token.starts_with('\'') => "malformed quoted name".to_string(),
        _ => {
            // Text the lexer could not read as any token can run on; show
            // its first word only.
            let short: String = token
                .split_whitespace()
                .next()
                .unwrap_or("")
                .chars()
                .take(40)
                .collect();
            if short.is_empty() {
                "text".to_string()
            } else {
                format!("`{short}`")
            }
        }
    }
}

/// Modelica's reserved words (MLS 2.3.3), as the grammar reserves them.
pub const KEYWORDS: &[&str] = &[
    "algorithm",
    "and",
    "annotation",
    "block",
    "break",
    "class",
    "connect",
    "connector",
    "constant",
    "constrainedby",
    "der",
    "discrete",
    "each",
    "else",
    "elseif",
    "elsewhen",
    "encapsulated",
    "end",
    "enumeration",
    "equation",
    "expandable",
    "extends",
    "external",
    "false",
    "final",
    "flow",
    "for",
    "function",
    "if",
    "import",
    "impure",
    "in",
    "initial",
    "inner",
    "input",
    "loop",
    "model",
    "not",
    "operator",
    "or",
    "outer",
    "output",
    "package",
    "parameter",
    "partial",
    "protected",
    "public",
    "pure",
    "record",
    "redeclare",
    "replaceable",
    "return",
    "stream",
    "then",
    "true",
    "type",
    "when",
    "while",
    "within",
];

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
        other => other.replace('_', " "),
    }
}

/// Tokens that can start an expression: when several of them are valid we say
/// "an expression" instead of listing them.
const EXPRESSION_STARTS: &[&str] = &[
    "identifier",
    "quoted_identifier",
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
    ".-",
    ".+",
    "end",
    ".",
];

const OPERATORS: &[&str] = &[
    "+", "-", ".+", ".-", "*", "/", ".*", "./", "^", ".^", "<", "<=", ">", ">=", "==", "<>", "and",
    "or", ":",
];

/// Named symbols that are tokens (the rest are nonterminals).
const NAMED_TOKENS: &[&str] = &[
    "identifier",
    "quoted_identifier",
    "unsigned_number",
    "string",
];

/// What the parser would have accepted just before `error`, from the parse
/// state after the last good token.
fn expected_before(error: Node) -> Option<String> {
    let prev = previous_leaf(error)?;
    expected_in_state(prev.next_parse_state())
}

/// The tokens valid in `state`, in words: punctuation first (the usual fix),
/// then keywords, then "a name"/"an expression", then "an operator".
/// The symbols come in the generated tables' order (which decides the
/// words kept when there are many), from the generated language: the
/// parser's dense copy of it lists them in id order.
fn expected_in_state(state: u16) -> Option<String> {
    let language = crate::generated_language();
    let lookahead = language.lookahead_iterator(state)?;
    let mut tokens: Vec<(&'static str, bool)> = Vec::new();
    for sym in lookahead {
        if !language.node_kind_is_visible(sym) {
            continue;
        }
        let name = symbol_name(sym);
        let named = language.node_kind_is_named(sym);
        if named && !NAMED_TOKENS.contains(&name) {
            continue;
        }
        if !tokens.contains(&(name, named)) {
            tokens.push((name, named));
        }
    }
    if tokens.is_empty() {
        return None;
    }
    let starts = tokens
        .iter()
        .filter(|(n, _)| EXPRESSION_STARTS.contains(n))
        .count();
    let expression = starts >= 4;
    let operators = tokens.iter().filter(|(n, _)| OPERATORS.contains(n)).count();
    let operator_word = operators >= 3;
    let mut punctuation = Vec::new();
    let mut keywords = Vec::new();
    let mut names = Vec::new();
    for &(name, named) in &tokens {
        if expression && EXPRESSION_STARTS.contains(&name) {
            continue;
        }
        if operator_word && OPERATORS.contains(&name) {
            continue;
        }
        if named {
            // A description string is allowed almost everywhere; naming it
            // would only add noise.
            if name != "string" || tokens.len() <= 3 {
                names.push(describe_symbol(name, true));
            }
        } else if name.chars().all(|c| c.is_ascii_alphabetic()) {
            keywords.push(format!("`{name}`"));
        } else {
            punctuation.push(format!("`{name}`"));
        }
    }
    let mut words = punctuation;
    words.extend(keywords);
    words.extend(names);
    if expression {
        words.push("an expression".into());
    }
    if operator_word {
        words.push("an operator".into());
    }
    if words.is_empty() {
        return None;
    }
    const MAX_WORDS: usize = 6;
    let many = words.len() > MAX_WORDS;
    words.truncate(MAX_WORDS);
    Some(join_words(&words, many))
}

/// Every symbol name of the grammar, indexed by symbol id, so messages can
/// hold `&'static str` without a lookup per lookahead symbol.
fn symbol_name(id: u16) -> &'static str {
    use std::sync::OnceLock;
    static NAMES: OnceLock<Vec<&'static str>> = OnceLock::new();
    let names = NAMES.get_or_init(|| {
        let language = crate::language();
        (0..language.node_kind_count() as u16)
            .map(|id| {
                let name = language.node_kind_for_id(id).unwrap_or("symbol");
                &*Box::leak(name.to_owned().into_boxed_str())
            })
            .collect()
    });
    names.get(id as usize).copied().unwrap_or("symbol")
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
        match node.child(node.child_count() - 1) {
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

#[cfg(test)]
mod tests {
    use super::unterminated_token;

    #[test]
    fn unterminated_tokens_are_found_where_they_start() {
        let cases: &[(&str, Option<(usize, &str)>)] = &[
            ("model A end A;", None),
            ("a = \"x\\\"y\"; // \"not a string\n b = 'q\\'n';", None),
            ("/* a \" ' */ x", None),
            ("/*/ x", Some((0, "block comment"))),
            ("x /* never closed *", Some((2, "block comment"))),
            ("s = \"abc\\\"", Some((4, "string"))),
            ("s = \"ab\nc", Some((4, "string"))),
            ("s = \"ends with a backslash\\", Some((4, "string"))),
            ("'q' + 'open", Some((6, "quoted name"))),
            // A quoted name stops at the line end; the parser reports it.
            ("'a\nb' = 1;", Some((4, "quoted name"))),
            ("x = 1; // \"comment at the end", None),
            ("x = 1; /", None),
        ];
        for (text, want) in cases {
            assert_eq!(unterminated_token(text), *want, "{text:?}");
        }
    }
}
