//! Semantic tokens from the grammar's `highlights.scm` query (the same
//! captures neovim and `tree-sitter highlight` use), mapped to a small set
//! of token kinds. When several patterns capture one node the last pattern
//! wins, as the query's header says. Syntax only: works on broken code.

use causa_syntax::Parse;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::OnceLock;
use tree_sitter::{Query, QueryCursor, StreamingIterator};

/// Token kinds, in the order of the server's legend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TokenKind {
    Namespace,
    Type,
    Function,
    Variable,
    Parameter,
    Property,
    EnumMember,
    Keyword,
    Comment,
    String,
    Number,
    Operator,
    Decorator,
}

impl TokenKind {
    pub const ALL: [TokenKind; 13] = [
        TokenKind::Namespace,
        TokenKind::Type,
        TokenKind::Function,
        TokenKind::Variable,
        TokenKind::Parameter,
        TokenKind::Property,
        TokenKind::EnumMember,
        TokenKind::Keyword,
        TokenKind::Comment,
        TokenKind::String,
        TokenKind::Number,
        TokenKind::Operator,
        TokenKind::Decorator,
    ];
}

/// Token modifiers, as bits: `1 << index` in [`Modifier::ALL`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Modifier {
    Declaration,
    Readonly,
    DefaultLibrary,
    Documentation,
}

impl Modifier {
    pub const ALL: [Modifier; 4] = [
        Modifier::Declaration,
        Modifier::Readonly,
        Modifier::DefaultLibrary,
        Modifier::Documentation,
    ];

    pub fn bit(self) -> u32 {
        1 << (self as u32)
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HighlightToken {
    pub range: Range<usize>,
    pub kind: TokenKind,
    /// Bits of [`Modifier`].
    pub modifiers: u32,
}

/// A capture's token kind and modifier bits, if it becomes a token.
type Classified = Option<(TokenKind, u32)>;

fn query() -> &'static Query {
    static QUERY: OnceLock<Query> = OnceLock::new();
    QUERY.get_or_init(|| {
        Query::new(
            &causa_syntax::language(),
            tree_sitter_modelica::HIGHLIGHTS_QUERY,
        )
        .expect("highlights.scm compiles (tested in tree-sitter-modelica)")
    })
}

/// The kind and modifiers of a capture name, or `None` for captures the
/// editor's own bracket and punctuation colouring handles.
fn classify(capture: &str) -> Classified {
    use Modifier as M;
    use TokenKind as K;
    let token = match capture {
        "module" => (K::Namespace, 0),
        "module.builtin" => (K::Namespace, M::DefaultLibrary.bit()),
        "type" => (K::Type, 0),
        "type.builtin" => (K::Type, M::DefaultLibrary.bit()),
        "type.definition" => (K::Type, M::Declaration.bit()),
        "function" => (K::Function, M::Declaration.bit()),
        "function.call" => (K::Function, 0),
        "function.builtin" => (K::Function, M::DefaultLibrary.bit()),
        "variable" => (K::Variable, 0),
        "variable.builtin" => (K::Variable, M::DefaultLibrary.bit()),
        "variable.member" => (K::Property, 0),
        "variable.parameter" => (K::Parameter, 0),
        "property" => (K::Property, 0),
        "constant" => (K::EnumMember, M::Readonly.bit()),
        "constant.builtin" => (K::Keyword, M::DefaultLibrary.bit()),
        "attribute" => (K::Decorator, 0),
        "comment" => (K::Comment, 0),
        "string" | "string.special" => (K::String, 0),
        "string.documentation" => (K::String, M::Documentation.bit()),
        "number" | "number.float" => (K::Number, 0),
        "boolean" => (K::Keyword, 0),
        "operator" | "keyword.operator" => (K::Operator, 0),
        _ if capture.starts_with("keyword") => (K::Keyword, 0),
        _ => return None,
    };
    Some(token)
}

/// Non-overlapping tokens in source order. `range`, when given, limits the
/// work to that byte range.
pub fn highlight(parse: &Parse, text: &str, range: Option<Range<usize>>) -> Vec<HighlightToken> {
    let query = query();
    let kinds: Vec<Classified> = query
        .capture_names()
        .iter()
        .map(|name| classify(name))
        .collect();
    let mut cursor = QueryCursor::new();
    if let Some(range) = range {
        cursor.set_byte_range(range);
    }
    // Per node: the capture of the highest pattern index wins.
    let mut best: HashMap<(usize, usize), (usize, Classified)> = HashMap::new();
    let mut matches = cursor.matches(query, parse.root(), text.as_bytes());
    while let Some(m) = matches.next() {
        for capture in m.captures() {
            let node = capture.node;
            let key = (node.start_byte(), node.end_byte());
            let entry = best.entry(key).or_insert((m.pattern_index, None));
            if m.pattern_index >= entry.0 || entry.1.is_none() {
                *entry = (m.pattern_index, kinds[capture.index as usize]);
            }
        }
    }
    let mut tokens: Vec<HighlightToken> = best
        .into_iter()
        .filter_map(|((start, end), (_, kind))| {
            let (kind, modifiers) = kind?;
            (start < end).then_some(HighlightToken {
                range: start..end,
                kind,
                modifiers,
            })
        })
        .collect();
    tokens.sort_by_key(|t| (t.range.start, std::cmp::Reverse(t.range.end)));
    // Keep the outer token where captures nest (a string inside a
    // description keeps the description's kind).
    let mut out: Vec<HighlightToken> = Vec::with_capacity(tokens.len());
    for token in tokens {
        if out
            .last()
            .is_some_and(|last| token.range.start < last.range.end)
        {
            continue;
        }
        out.push(token);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use causa_base::FileId;

    fn tokens(text: &str) -> Vec<(String, TokenKind, u32)> {
        let parse = causa_syntax::parse(FileId(0), text);
        highlight(&parse, text, None)
            .into_iter()
            .map(|t| (text[t.range].to_owned(), t.kind, t.modifiers))
            .collect()
    }

    #[test]
    fn the_last_pattern_wins() {
        use Modifier as M;
        use TokenKind as K;
        let text = "model M \"doc\"\n  parameter Real k = 1.5 \"gain\"; // c\nequation\n  der(x) = sin(time);\nend M;";
        let got = tokens(text);
        let find = |s: &str| {
            got.iter()
                .find(|(t, _, _)| t == s)
                .map(|(_, k, m)| (*k, *m))
                .unwrap_or_else(|| panic!("no token {s:?} in {got:?}"))
        };
        assert_eq!(find("model"), (K::Keyword, 0));
        assert_eq!(find("M"), (K::Type, M::Declaration.bit()));
        assert_eq!(find("parameter"), (K::Keyword, 0));
        assert_eq!(find("Real"), (K::Type, M::DefaultLibrary.bit()));
        assert_eq!(find("k"), (K::Variable, 0));
        assert_eq!(find("1.5"), (K::Number, 0));
        assert_eq!(find("\"gain\""), (K::String, M::Documentation.bit()));
        assert_eq!(find("// c"), (K::Comment, 0));
        assert_eq!(find("der"), (K::Function, M::DefaultLibrary.bit()));
        assert_eq!(find("sin"), (K::Function, M::DefaultLibrary.bit()));
        assert_eq!(find("time"), (K::Variable, M::DefaultLibrary.bit()));
        // Sorted and disjoint.
        let parse = causa_syntax::parse(FileId(0), text);
        let all = highlight(&parse, text, None);
        assert!(all.windows(2).all(|w| w[0].range.end <= w[1].range.start));
    }

    #[test]
    fn broken_code_is_still_highlighted() {
        let got = tokens("model M\n  Real x\nend M;");
        assert!(
            got.iter()
                .any(|(t, k, _)| t == "Real" && *k == TokenKind::Type)
        );
    }
}
