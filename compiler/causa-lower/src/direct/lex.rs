//! The direct parser's lexer: one loop over the bytes, giving the tokens of
//! MLS 3.6 chapter 2 exactly as the tree-sitter grammar splits them
//! (`grammars/tree-sitter-modelica/grammar.js`): the longest token at each
//! place, keywords reserved (MLS 2.3.3), whitespace and comments skipped.
//!
//! It only has to be right on text it accepts: anything it is not sure the
//! grammar reads the same way (a byte outside ASCII between tokens, a
//! form feed, a NUL, an unterminated string or comment, an escape the
//! lowering would report) ends the lexing with `Err`, and the caller falls
//! back to tree-sitter, whose diagnostics and recovery then apply.

/// A token kind. Keywords are their own kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tok {
    Eof,
    Ident,
    QIdent,
    Number,
    String,
    LParen,
    RParen,
    LBracket,
    RBracket,
    LBrace,
    RBrace,
    Comma,
    Semi,
    Dot,
    Colon,
    /// `:=`
    Assign,
    /// `=`
    Equals,
    EqEq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    DotPlus,
    DotMinus,
    DotStar,
    DotSlash,
    DotCaret,
    Algorithm,
    And,
    Annotation,
    Block,
    Break,
    Class,
    Connect,
    Connector,
    Constant,
    Constrainedby,
    Der,
    Discrete,
    Each,
    Else,
    Elseif,
    Elsewhen,
    Encapsulated,
    End,
    Enumeration,
    Equation,
    Expandable,
    Extends,
    External,
    False,
    Final,
    Flow,
    For,
    Function,
    If,
    Import,
    Impure,
    In,
    Initial,
    Inner,
    Input,
    Loop,
    Model,
    Not,
    Operator,
    Or,
    Outer,
    Output,
    Package,
    Parameter,
    Partial,
    Protected,
    Public,
    Pure,
    Record,
    Redeclare,
    Replaceable,
    Return,
    Stream,
    Then,
    True,
    Type,
    When,
    While,
    Within,
}

/// One token: its kind and byte range.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Token {
    pub(crate) kind: Tok,
    pub(crate) start: u32,
    pub(crate) end: u32,
}

/// The reserved words of MLS 2.3.3 (the grammar's `reserved` list).
fn keyword(s: &[u8]) -> Option<Tok> {
    use Tok::*;
    Some(match s {
        b"algorithm" => Algorithm,
        b"and" => And,
        b"annotation" => Annotation,
        b"block" => Block,
        b"break" => Break,
        b"class" => Class,
        b"connect" => Connect,
        b"connector" => Connector,
        b"constant" => Constant,
        b"constrainedby" => Constrainedby,
        b"der" => Der,
        b"discrete" => Discrete,
        b"each" => Each,
        b"else" => Else,
        b"elseif" => Elseif,
        b"elsewhen" => Elsewhen,
        b"encapsulated" => Encapsulated,
        b"end" => End,
        b"enumeration" => Enumeration,
        b"equation" => Equation,
        b"expandable" => Expandable,
        b"extends" => Extends,
        b"external" => External,
        b"false" => False,
        b"final" => Final,
        b"flow" => Flow,
        b"for" => For,
        b"function" => Function,
        b"if" => If,
        b"import" => Import,
        b"impure" => Impure,
        b"in" => In,
        b"initial" => Initial,
        b"inner" => Inner,
        b"input" => Input,
        b"loop" => Loop,
        b"model" => Model,
        b"not" => Not,
        b"operator" => Operator,
        b"or" => Or,
        b"outer" => Outer,
        b"output" => Output,
        b"package" => Package,
        b"parameter" => Parameter,
        b"partial" => Partial,
        b"protected" => Protected,
        b"public" => Public,
        b"pure" => Pure,
        b"record" => Record,
        b"redeclare" => Redeclare,
        b"replaceable" => Replaceable,
        b"return" => Return,
        b"stream" => Stream,
        b"then" => Then,
        b"true" => True,
        b"type" => Type,
        b"when" => When,
        b"while" => While,
        b"within" => Within,
        _ => return None,
    })
}

/// The escapes MLS 2.4.6 allows after a backslash; any other is reported
/// by the lowering (EP004), so the lexer gives up on it.
fn valid_escape(b: u8) -> bool {
    matches!(
        b,
        b'\'' | b'"' | b'?' | b'\\' | b'a' | b'b' | b'f' | b'n' | b'r' | b't' | b'v'
    )
}

fn is_ident_continue(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// The tokens of `text`, ending with one `Eof`, into `out` (cleared
/// first); `Err` where the text is not plainly valid (see the module doc).
pub(crate) fn lex(text: &str, out: &mut Vec<Token>) -> Result<(), ()> {
    out.clear();
    let bytes = text.as_bytes();
    let n = bytes.len();
    if u32::try_from(n).is_err() {
        return Err(());
    }
    let mut i = 0usize;
    loop {
        // Whitespace, the byte order mark and comments (the grammar's extras).
        let b = loop {
            let Some(&b) = bytes.get(i) else {
                out.push(Token {
                    kind: Tok::Eof,
                    start: n as u32,
                    end: n as u32,
                });
                return Ok(());
            };
            match b {
                b' ' | b'\t' | b'\n' | b'\r' => i += 1,
                0xEF if bytes.get(i + 1..i + 3) == Some(&[0xBB, 0xBF]) => i += 3,
                b'/' if bytes.get(i + 1) == Some(&b'/') => {
                    i += 2;
                    while let Some(&c) = bytes.get(i) {
                        if c == b'\n' {
                            break;
                        }
                        if c == 0 {
                            return Err(());
                        }
                        i += 1;
                    }
                }
                b'/' if bytes.get(i + 1) == Some(&b'*') => {
                    i += 2;
                    loop {
                        match bytes.get(i) {
                            None | Some(0) => return Err(()),
                            Some(b'*') if bytes.get(i + 1) == Some(&b'/') => {
                                i += 2;
                                break;
                            }
                            Some(_) => i += 1,
                        }
                    }
                }
                _ => break b,
            }
        };
        let start = i;
        let kind = match b {
            b'a'..=b'z' | b'A'..=b'Z' | b'_' => {
                i += 1;
                while i < n && is_ident_continue(bytes[i]) {
                    i += 1;
                }
                keyword(&bytes[start..i]).unwrap_or(Tok::Ident)
            }
            b'0'..=b'9' => {
                while i < n && bytes[i].is_ascii_digit() {
                    i += 1;
                }
                if bytes.get(i) == Some(&b'.') {
                    i += 1;
                    while i < n && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                }
                if matches!(bytes.get(i), Some(b'e' | b'E')) {
                    // An exponent only when digits follow; otherwise the
                    // number ends before the `e` (the longest match).
                    let mut j = i + 1;
                    if matches!(bytes.get(j), Some(b'+' | b'-')) {
                        j += 1;
                    }
                    if bytes.get(j).is_some_and(u8::is_ascii_digit) {
                        i = j;
                        while i < n && bytes[i].is_ascii_digit() {
                            i += 1;
                        }
                    }
                }
                // `1.5e3x` and `2x` are one number then an identifier in
                // the grammar too; the parser rejects what follows.
                Tok::Number
            }
            b'"' => {
                i += 1;
                loop {
                    match bytes.get(i) {
                        None | Some(0) => return Err(()),
                        Some(b'"') => {
                            i += 1;
                            break;
                        }
                        Some(b'\\') => {
                            if !bytes.get(i + 1).is_some_and(|&c| valid_escape(c)) {
                                return Err(());
                            }
                            i += 2;
                        }
                        Some(_) => i += 1,
                    }
                }
                Tok::String
            }
            b'\'' => {
                i += 1;
                loop {
                    match bytes.get(i) {
                        None | Some(0 | b'\r' | b'\n') => return Err(()),
                        Some(b'\'') => break,
                        Some(b'\\') => {
                            if !bytes.get(i + 1).is_some_and(|&c| valid_escape(c)) {
                                return Err(());
                            }
                            i += 2;
                        }
                        Some(_) => i += 1,
                    }
                }
                if i == start + 1 {
                    // `''`: a Q-IDENT has at least one character.
                    return Err(());
                }
                i += 1;
                Tok::QIdent
            }
            b'(' => one(&mut i, Tok::LParen),
            b')' => one(&mut i, Tok::RParen),
            b'[' => one(&mut i, Tok::LBracket),
            b']' => one(&mut i, Tok::RBracket),
            b'{' => one(&mut i, Tok::LBrace),
            b'}' => one(&mut i, Tok::RBrace),
            b',' => one(&mut i, Tok::Comma),
            b';' => one(&mut i, Tok::Semi),
            b'+' => one(&mut i, Tok::Plus),
            b'-' => one(&mut i, Tok::Minus),
            b'*' => one(&mut i, Tok::Star),
            b'/' => one(&mut i, Tok::Slash),
            b'^' => one(&mut i, Tok::Caret),
            b'.' => {
                i += 1;
                match bytes.get(i) {
                    Some(b'+') => one(&mut i, Tok::DotPlus),
                    Some(b'-') => one(&mut i, Tok::DotMinus),
                    Some(b'*') => one(&mut i, Tok::DotStar),
                    Some(b'/') => one(&mut i, Tok::DotSlash),
                    Some(b'^') => one(&mut i, Tok::DotCaret),
                    _ => Tok::Dot,
                }
            }
            b':' => {
                i += 1;
                if bytes.get(i) == Some(&b'=') {
                    one(&mut i, Tok::Assign)
                } else {
                    Tok::Colon
                }
            }
            b'=' => {
                i += 1;
                if bytes.get(i) == Some(&b'=') {
                    one(&mut i, Tok::EqEq)
                } else {
                    Tok::Equals
                }
            }
            b'<' => {
                i += 1;
                match bytes.get(i) {
                    Some(b'=') => one(&mut i, Tok::Le),
                    Some(b'>') => one(&mut i, Tok::Ne),
                    _ => Tok::Lt,
                }
            }
            b'>' => {
                i += 1;
                if bytes.get(i) == Some(&b'=') {
                    one(&mut i, Tok::Ge)
                } else {
                    Tok::Gt
                }
            }
            _ => return Err(()),
        };
        out.push(Token {
            kind,
            start: start as u32,
            end: i as u32,
        });
    }
}

fn one(i: &mut usize, kind: Tok) -> Tok {
    *i += 1;
    kind
}
