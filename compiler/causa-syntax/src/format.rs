//! The Modelica formatter, used by `causa fmt` and (later) the editor.
//!
//! Input: a file's text (and, for [`format_range`], a byte range). Output:
//! the formatted text, or a [`TextEdit`] that formats the smallest enclosing
//! elements, equations or statements.
//!
//! It works on the tree-sitter CST, not on the AST, so nothing the AST drops
//! is lost: every token, comment and description string is written out with
//! its exact text, and only the whitespace between tokens is rewritten.
//!
//! Style:
//! - Two spaces per nesting level: class bodies, the contents of sections
//!   (`equation`, `algorithm`, `public`, `protected`), and the bodies of
//!   `if`/`for`/`when`/`while` equations and statements. Section keywords,
//!   `else`/`elseif`/`elsewhen` and `end` stand at the level of the
//!   construct they belong to; a class annotation and an `external` clause
//!   are indented like elements (as in the MSL).
//! - One element, equation or statement per line.
//! - Spaces around binary operators, `=` and `:=`, and after commas and
//!   semicolons; none inside brackets, before `(` of a call or modification,
//!   before `[` of subscripts, after a unary operator, around `.` in names,
//!   around `^`/`.^` and around the `:` of a range (`1:n`, `x^2`, as the MSL
//!   writes them). `annotation (` keeps the MSL's space.
//! - The user's line breaks inside an element or equation are kept. Such a
//!   continuation line stays lined up when the input lined it up with the
//!   first token after the innermost open bracket or with a token of the
//!   line above (aligned arguments, matrices, `elseif a or` / `b then`);
//!   otherwise it is indented two spaces past the line that opened the
//!   innermost bracket still open, or past the unit's first line (four
//!   spaces in the head of an `if`/`for`/`when`/`while`, to set it off from
//!   the body). A line that starts with a closing bracket lines up with the
//!   line that opened it. So hand-made annotation layouts keep their shape.
//! - Blank lines are kept, runs of them collapsed to one. Trailing comments
//!   stay on their line, one space after the code; comments on their own
//!   line are indented like the code that follows them (like the body, when
//!   what follows is an `end`, `else` or section keyword).
//!
//! Invariants:
//! - Only whitespace changes: the sequence of tokens and comments, and the
//!   text of each, is the input's. The output reparses to the same tree.
//! - `format(format(x)) == format(x)`.
//! - Text with syntax errors is refused by [`format`]; [`format_range`]
//!   formats only units without errors, so error regions are never touched.

use crate::TextEdit;
use causa_base::FileId;
use std::fmt;
use std::ops::Range;
use tree_sitter::Node;

/// Why a text was not formatted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FormatError {
    /// The text has syntax errors; the range is the first one. Fix them (or
    /// format a range without errors) first.
    SyntaxError { range: Range<usize> },
    /// The text nests deeper than [`MAX_DEPTH`] syntax nodes.
    TooDeep,
    /// Something other than whitespace lies between two tokens (a byte order
    /// mark in the middle of the file, say); the text is left alone.
    UnexpectedText { range: Range<usize> },
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FormatError::SyntaxError { range } => {
                write!(
                    f,
                    "the text has a syntax error at byte {}; not formatted",
                    range.start
                )
            }
            FormatError::TooDeep => {
                write!(
                    f,
                    "the text nests deeper than {MAX_DEPTH} levels; not formatted"
                )
            }
            FormatError::UnexpectedText { range } => write!(
                f,
                "unexpected text between tokens at byte {}; not formatted",
                range.start
            ),
        }
    }
}

impl std::error::Error for FormatError {}

/// The deepest syntax tree the formatter walks (the walk is recursive).
pub const MAX_DEPTH: u32 = 1000;

const INDENT: usize = 2;

/// Format a whole file. Refuses text with syntax errors.
pub fn format(text: &str) -> Result<String, FormatError> {
    let parse = crate::parse(FileId(0), text);
    let root = parse.tree.root_node();
    if root.has_error() {
        return Err(FormatError::SyntaxError {
            range: first_error(root).unwrap_or(0..text.len()),
        });
    }
    let layout = Layout::build(text, root)?;
    if let Some(gap) = layout.bad_gap {
        return Err(FormatError::UnexpectedText { range: gap });
    }
    Ok(layout.render().text)
}

/// Format the smallest elements, equations or statements that enclose
/// `range` (several siblings when the range spans them, a whole class or the
/// whole file when nothing smaller encloses it). Returns the edit to apply;
/// text outside the edit's range is unchanged. Works on files with syntax
/// errors elsewhere, but refuses when the units to format contain one.
pub fn format_range(text: &str, range: Range<usize>) -> Result<TextEdit, FormatError> {
    let parse = crate::parse(FileId(0), text);
    let root = parse.tree.root_node();
    let layout = Layout::build(text, root)?;
    let range =
        range.start.min(text.len())..range.end.clamp(range.start.min(text.len()), text.len());
    let (first, last) = match layout.enclosing_units(root, range) {
        Some(units) => units,
        None => {
            // Nothing smaller than the file encloses the range.
            if root.has_error() {
                return Err(FormatError::SyntaxError {
                    range: first_error(root).unwrap_or(0..text.len()),
                });
            }
            if let Some(gap) = layout.bad_gap {
                return Err(FormatError::UnexpectedText { range: gap });
            }
            let formatted = layout.render().text;
            return Ok(TextEdit {
                start: 0,
                old_end: text.len(),
                new_text: formatted,
            });
        }
    };
    let (start_byte, end_byte) = (layout.tokens[first].start, layout.tokens[last].end);
    let region = root
        .descendant_for_byte_range(start_byte, end_byte)
        .unwrap_or(root);
    if has_error_in(root, start_byte..end_byte) || region.is_error() {
        return Err(FormatError::SyntaxError {
            range: first_error(region).unwrap_or(start_byte..end_byte),
        });
    }
    if let Some(gap) = &layout.bad_gap
        && gap.start < end_byte
        && gap.end > layout.gap_start(first)
    {
        return Err(FormatError::UnexpectedText { range: gap.clone() });
    }
    let rendered = layout.render();
    // Replace the whitespace before the first token too, so the first line
    // gets its indentation.
    let old_start = layout.gap_start(first);
    let new_start = match first {
        // The byte order mark is kept, before `old_start`.
        0 if layout.bom => '\u{feff}'.len_utf8(),
        0 => 0,
        _ => rendered.token_out[first - 1].1,
    };
    let new_end = rendered.token_out[last].1;
    Ok(TextEdit {
        start: old_start,
        old_end: end_byte,
        new_text: rendered.text[new_start..new_end].to_owned(),
    })
}

fn first_error(node: Node<'_>) -> Option<Range<usize>> {
    // A loop, not recursion: erroneous input may nest deeply.
    let mut node = node;
    loop {
        if node.is_error() || node.is_missing() {
            return Some(node.byte_range());
        }
        if !node.has_error() {
            return None;
        }
        let mut cursor = node.walk();
        let next = node
            .children(&mut cursor)
            .find(|c| c.has_error() || c.is_error() || c.is_missing());
        node = next?;
    }
}

/// Whether an ERROR or MISSING node overlaps `range`.
fn has_error_in(node: Node<'_>, range: Range<usize>) -> bool {
    let mut stack = vec![node];
    while let Some(node) = stack.pop() {
        if !node.has_error() || node.end_byte() < range.start || node.start_byte() > range.end {
            continue;
        }
        if node.is_error() || node.is_missing() {
            return true;
        }
        let mut cursor = node.walk();
        stack.extend(node.children(&mut cursor));
    }
    false
}

/// Where a token must start a line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LineStart {
    /// Nesting level: the indentation is `level * INDENT`.
    level: usize,
    /// An `end`, `else` or section keyword: a comment just
    /// before it belongs to the body, one level deeper.
    closes_body: bool,
    /// The head of an `if`/`for`/`when`/`while` (or `elseif`/`elsewhen`)
    /// whose body follows: its continuation lines are indented twice, so
    /// they stand apart from the body.
    header: bool,
}

/// One token (a leaf of the CST, a string or a comment) and what the layout
/// needs to know about it.
#[derive(Clone, Debug)]
struct Token<'a> {
    start: usize,
    end: usize,
    kind: &'a str,
    parent: &'a str,
    line_start: Option<LineStart>,
    /// Column (in chars) of the token's start in the input.
    col: usize,
    /// An ERROR node or a MISSING token: written verbatim with the
    /// whitespace around it.
    verbatim: bool,
}

impl Token<'_> {
    fn is_comment(&self) -> bool {
        self.kind == "comment"
    }
}

/// Elements of a class body.
const ELEMENTS: &[&str] = &[
    "component_element",
    "class_element",
    "extends_clause",
    "import_clause",
];

/// Equations and statements.
const UNITS: &[&str] = &[
    "simple_equation",
    "connect_equation",
    "call_equation",
    "for_equation",
    "if_equation",
    "when_equation",
    "assignment_statement",
    "call_statement",
    "multi_assignment_statement",
    "break_statement",
    "return_statement",
    "for_statement",
    "if_statement",
    "when_statement",
    "while_statement",
];

/// Units and clauses with a condition or indices before a body.
const HEADERS: &[&str] = &[
    "for_equation",
    "if_equation",
    "when_equation",
    "for_statement",
    "if_statement",
    "when_statement",
    "while_statement",
    "elseif_equation_clause",
    "elsewhen_equation_clause",
    "elseif_statement_clause",
    "elsewhen_statement_clause",
];

const SECTIONS: &[&str] = &[
    "public_section",
    "protected_section",
    "equation_section",
    "algorithm_section",
];

const CLAUSES: &[&str] = &[
    "elseif_equation_clause",
    "else_equation_clause",
    "elsewhen_equation_clause",
    "elseif_statement_clause",
    "else_statement_clause",
    "elsewhen_statement_clause",
];

/// Nodes whose text is one token for the formatter.
const ATOMIC: &[&str] = &["string", "comment", "quoted_identifier", "unsigned_number"];

struct Layout<'t> {
    text: &'t str,
    tokens: Vec<Token<'t>>,
    /// Formatting units (elements, equations, statements, class
    /// definitions, `within` clauses): node id → first and last token.
    units: Vec<(usize, usize, usize)>,
    /// The first gap between tokens that holds more than whitespace.
    bad_gap: Option<Range<usize>>,
    /// The byte order mark at the start, if any.
    bom: bool,
    newline: &'static str,
}

struct Rendered {
    text: String,
    /// Output byte range of each token.
    token_out: Vec<(usize, usize)>,
}

struct Walker<'t> {
    tokens: Vec<Token<'t>>,
    units: Vec<(usize, usize, usize)>,
    pending: Option<LineStart>,
}

impl<'t> Layout<'t> {
    fn build(text: &'t str, root: Node<'t>) -> Result<Layout<'t>, FormatError> {
        let mut walker = Walker {
            tokens: Vec::new(),
            units: Vec::new(),
            pending: None,
        };
        walker.walk(root, "", 0, 0)?;
        let bom = text.starts_with('\u{feff}');
        let mut bad_gap = None;
        let mut prev_end = if bom { '\u{feff}'.len_utf8() } else { 0 };
        for token in &walker.tokens {
            if token.start < prev_end {
                // Overlapping leaves would mean a broken tree; never guess.
                bad_gap = bad_gap.or(Some(token.start..prev_end));
                break;
            }
            let gap = &text[prev_end..token.start];
            if !gap.chars().all(char::is_whitespace) && bad_gap.is_none() {
                bad_gap = Some(prev_end..token.start);
            }
            prev_end = token.end;
        }
        if bad_gap.is_none()
            && !text[prev_end.min(text.len())..]
                .chars()
                .all(char::is_whitespace)
        {
            bad_gap = Some(prev_end..text.len());
        }
        // Input columns, in one pass.
        let mut col = 0usize;
        let mut at = 0usize;
        for token in &mut walker.tokens {
            if token.start < at {
                break;
            }
            col = advance(col, &text[at..token.start]);
            token.col = col;
            col = advance(col, &text[token.start..token.end]);
            at = token.end;
        }
        let newline = match text.find('\n') {
            Some(i) if i > 0 && text.as_bytes()[i - 1] == b'\r' => "\r\n",
            _ => "\n",
        };
        Ok(Layout {
            text,
            tokens: walker.tokens,
            units: walker.units,
            bad_gap,
            bom,
            newline,
        })
    }

    fn gap_start(&self, token: usize) -> usize {
        if token == 0 {
            if self.bom { '\u{feff}'.len_utf8() } else { 0 }
        } else {
            self.tokens[token - 1].end
        }
    }

    fn gap(&self, token: usize) -> &str {
        &self.text[self.gap_start(token)..self.tokens[token].start]
    }

    fn newlines_before(&self, token: usize) -> usize {
        self.gap(token).matches('\n').count()
    }

    /// The first and last token of the smallest run of sibling units that
    /// encloses `range`, or `None` when only the whole file does.
    fn enclosing_units(&self, root: Node<'_>, range: Range<usize>) -> Option<(usize, usize)> {
        if self.tokens.is_empty() {
            return None;
        }
        // The tokens the range touches (or the nearest one).
        let first = self
            .tokens
            .iter()
            .position(|t| t.end > range.start)
            .unwrap_or(self.tokens.len() - 1);
        let last = self
            .tokens
            .iter()
            .rposition(|t| t.start < range.end)
            .unwrap_or(first)
            .max(first);
        let unit_of = |token: usize| -> Vec<Node<'_>> {
            // The unit ancestors of a token, innermost first.
            let t = &self.tokens[token];
            let mut node = root.descendant_for_byte_range(t.start, t.end);
            let mut out = Vec::new();
            while let Some(n) = node {
                if self.units.iter().any(|u| u.0 == n.id()) {
                    out.push(n);
                }
                node = n.parent();
            }
            out
        };
        let starts = unit_of(first);
        let ends = unit_of(last);
        // The innermost pair of units that are the same node or siblings.
        for s in &starts {
            for e in &ends {
                let same_parent = match (s.parent(), e.parent()) {
                    (Some(a), Some(b)) => a.id() == b.id(),
                    _ => false,
                };
                if s.id() == e.id() || (same_parent && s.start_byte() <= e.start_byte()) {
                    let a = self.units.iter().find(|u| u.0 == s.id())?;
                    let b = self.units.iter().find(|u| u.0 == e.id())?;
                    return Some((a.1, b.2));
                }
            }
        }
        None
    }

    fn render(&self) -> Rendered {
        let mut out = String::with_capacity(self.text.len() + self.text.len() / 8);
        let mut token_out = Vec::with_capacity(self.tokens.len());
        if self.bom {
            out.push('\u{feff}');
        }
        let mut ctx = Context {
            brackets: Vec::new(),
            base: INDENT,
            anchors: Vec::new(),
        };
        // Indentation of the current output line, and the output column.
        let mut line_indent = 0usize;
        let mut col = 0usize;
        // The bracket just written, whose alignment the next token sets.
        let mut just_opened = false;
        for (i, token) in self.tokens.iter().enumerate() {
            if let Some(ls) = token.line_start {
                ctx.brackets.clear();
                ctx.base = (ls.level + if ls.header { 2 } else { 1 }) * INDENT;
            }
            let mut new_line = false;
            if i > 0 {
                let prev = &self.tokens[i - 1];
                if prev.verbatim || token.verbatim {
                    let gap = self.gap(i);
                    out.push_str(gap);
                    if gap.contains('\n') {
                        let line_start = out.rfind('\n').map_or(0, |n| n + 1);
                        line_indent = out[line_start..].len()
                            - out[line_start..].trim_start_matches(' ').len();
                        ctx.anchors.clear();
                        new_line = true;
                    }
                    col = advance(col, gap);
                } else {
                    match self.separator(i, &ctx) {
                        Sep::None => {}
                        Sep::Space => {
                            out.push(' ');
                            col += 1;
                        }
                        Sep::Lines(n, indent) => {
                            for _ in 0..n {
                                out.push_str(self.newline);
                            }
                            out.extend(std::iter::repeat_n(' ', indent));
                            line_indent = indent;
                            col = indent;
                            ctx.anchors.clear();
                            new_line = true;
                        }
                    }
                }
            } else {
                new_line = true;
                if let Some(ls) = token.line_start {
                    out.extend(std::iter::repeat_n(' ', ls.level * INDENT));
                    line_indent = ls.level * INDENT;
                    col = line_indent;
                }
            }
            if !token.is_comment() && (!new_line || (i > 0 && token.line_start.is_none())) {
                // Continuation lines may line up with this token: any token
                // but the first of a unit's first line (lining up with that
                // is no alignment, just a missing indentation).
                ctx.anchors.push((token.col, col));
            }
            if just_opened {
                just_opened = false;
                if !new_line && !token.is_comment() && self.newlines_before(i) == 0 {
                    // Continuation lines may line up with this token.
                    if let Some(b) = ctx.brackets.last_mut() {
                        b.align = Some((token.col, col));
                    }
                }
            }
            let start = out.len();
            out.push_str(&self.text[token.start..token.end]);
            token_out.push((start, out.len()));
            let token_text = &out[start..];
            if token_text.contains('\n') {
                // A multi-line string or comment: columns count from its
                // last line, and nothing before it is an anchor.
                ctx.anchors.clear();
            }
            col = advance(col, token_text);
            if !token.is_comment() && !token.verbatim {
                match token.kind {
                    "(" | "[" | "{" => {
                        ctx.brackets.push(Bracket {
                            line_indent,
                            align: None,
                        });
                        just_opened = true;
                    }
                    ")" | "]" | "}" => {
                        ctx.brackets.pop();
                    }
                    _ => {}
                }
            }
        }
        if !self.tokens.is_empty() {
            out.push_str(self.newline);
        }
        Rendered {
            text: out,
            token_out,
        }
    }

    /// The whitespace to write before token `i` (`i > 0`).
    fn separator(&self, i: usize, ctx: &Context) -> Sep {
        let prev = &self.tokens[i - 1];
        let next = &self.tokens[i];
        let newlines = self.newlines_before(i);
        let lines = newlines.clamp(1, 2);
        let line_comment = prev.is_comment() && self.text[prev.start..prev.end].starts_with("//");
        if next.is_comment() {
            if newlines == 0 && !line_comment {
                return Sep::Space;
            }
            return Sep::Lines(lines, self.comment_indent(i, ctx));
        }
        if let Some(ls) = next.line_start {
            return Sep::Lines(lines, ls.level * INDENT);
        }
        if line_comment || (newlines > 0 && (prev.is_comment() || !matches!(next.kind, ";" | ",")))
        {
            return Sep::Lines(lines, self.continuation_indent(i, ctx));
        }
        if prev.is_comment() {
            return Sep::Space;
        }
        if space_between(prev, next) {
            Sep::Space
        } else {
            Sep::None
        }
    }

    /// Indentation of a comment that starts a line: that of the code after
    /// it, or of the body when that code closes one.
    fn comment_indent(&self, i: usize, ctx: &Context) -> usize {
        let Some(next) = self.tokens[i..].iter().find(|t| !t.is_comment()) else {
            return 0;
        };
        match next.line_start {
            Some(ls) if ls.closes_body => (ls.level + 1) * INDENT,
            Some(ls) => ls.level * INDENT,
            None if matches!(next.kind, ")" | "]" | "}") => ctx
                .brackets
                .last()
                .map_or(ctx.base, |b| b.line_indent + INDENT),
            None => self.continuation_indent(i, ctx),
        }
    }

    /// Indentation of token `i` on a continuation line. A closing bracket
    /// lines up with the line that opened it. Otherwise, when the input
    /// lined the token up with the first token after the innermost open
    /// bracket, or with a token of the line above, it stays lined up; else
    /// it goes two spaces past the line that opened the innermost bracket,
    /// or, outside brackets, to the unit's continuation indentation.
    fn continuation_indent(&self, i: usize, ctx: &Context) -> usize {
        let token = &self.tokens[i];
        let starts_line = self.newlines_before(i) > 0;
        // Lined up in the input with a token of the line above.
        let anchored = ctx
            .anchors
            .iter()
            .find(|a| starts_line && a.0 == token.col)
            .map(|a| a.1);
        match ctx.brackets.last() {
            Some(b) if matches!(token.kind, ")" | "]" | "}") => b.line_indent,
            Some(b) => match b.align {
                Some((input, output)) if starts_line && token.col == input => output,
                _ => anchored.unwrap_or(b.line_indent + INDENT),
            },
            None => anchored.unwrap_or(ctx.base),
        }
    }
}

/// What the renderer knows at one point: the open brackets and the
/// indentation of continuation lines outside brackets.
struct Context {
    brackets: Vec<Bracket>,
    base: usize,
    /// Input and output columns of the tokens on the current output line
    /// (but a unit's first token): a continuation line that the input lined
    /// up with one of them stays lined up.
    anchors: Vec<(usize, usize)>,
}

struct Bracket {
    /// Indentation of the line that opened the bracket.
    line_indent: usize,
    /// The input and output columns of the token after the bracket, when it
    /// is on the bracket's line.
    align: Option<(usize, usize)>,
}

enum Sep {
    None,
    Space,
    /// Newlines, then spaces of indentation.
    Lines(usize, usize),
}

/// The column after writing `s` at column `col`.
fn advance(col: usize, s: &str) -> usize {
    match s.rfind('\n') {
        Some(n) => s[n + 1..].chars().count(),
        None => col + s.chars().count(),
    }
}

fn is_name(token: &Token) -> bool {
    matches!(
        token.kind,
        "identifier" | "quoted_identifier" | "builtin_function"
    )
}

/// Whether two tokens on one line are separated by a space.
fn space_between(prev: &Token, next: &Token) -> bool {
    let unary =
        |t: &Token| t.parent == "unary_expression" && matches!(t.kind, "+" | "-" | ".+" | ".-");
    let tight = |t: &Token| {
        matches!(t.kind, "^" | ".^") || (t.kind == ":" && t.parent == "range_expression")
    };
    if matches!(next.kind, "," | ";" | ")" | "]" | "}") || matches!(prev.kind, "(" | "[" | "{") {
        return false;
    }
    if prev.kind == "." || unary(prev) || tight(prev) || tight(next) {
        return false;
    }
    if next.kind == "." {
        return !(is_name(prev) || matches!(prev.kind, "]" | ")"));
    }
    if next.parent == "import_clause" && matches!(next.kind, ".*" | "*") {
        return false;
    }
    match next.kind {
        // A call, a modification, a declaration's subscripts; not the
        // parenthesized expression after an operator or keyword.
        "(" => {
            !(is_name(prev)
                || matches!(
                    prev.kind,
                    "der" | "initial" | "pure" | "connect" | "enumeration" | "end"
                ))
        }
        "[" => !(is_name(prev) || matches!(prev.kind, "]" | ")" | "end")),
        _ => true,
    }
}

impl<'t> Walker<'t> {
    fn walk(
        &mut self,
        node: Node<'t>,
        parent: &'t str,
        level: usize,
        depth: u32,
    ) -> Result<(), FormatError> {
        if depth > MAX_DEPTH {
            return Err(FormatError::TooDeep);
        }
        let kind = node.kind();
        if node.is_error() || node.is_missing() {
            self.push(node, parent, true);
            return Ok(());
        }
        if node.child_count() == 0 || ATOMIC.contains(&kind) {
            // An empty file's root is a leaf with no text: no token.
            if node.start_byte() < node.end_byte() {
                self.push(node, parent, false);
            }
            return Ok(());
        }
        let first_token = self.tokens.len();
        let mut cursor = node.walk();
        let children: Vec<Node<'t>> = node.children(&mut cursor).collect();
        let mut after_final = false;
        for child in children {
            let ck = child.kind();
            let (child_level, line) = match kind {
                "stored_definition" => {
                    let starts = matches!(ck, "within_clause" | "class_definition" | "final")
                        && !after_final;
                    after_final = ck == "final";
                    (0, starts.then_some((0, false)))
                }
                "long_class_specifier" | "extends_class_specifier" => {
                    if ELEMENTS.contains(&ck) || ck == "annotation_clause" {
                        (level + 1, Some((level + 1, false)))
                    } else if ck == "external_clause" {
                        // Indented like an element, as the MSL writes it.
                        (level + 1, Some((level + 1, false)))
                    } else if SECTIONS.contains(&ck) || ck == "end" {
                        (level, Some((level, true)))
                    } else {
                        (level, None)
                    }
                }
                k if SECTIONS.contains(&k) => {
                    if ELEMENTS.contains(&ck) || UNITS.contains(&ck) {
                        (level + 1, Some((level + 1, false)))
                    } else {
                        (level, None)
                    }
                }
                k if UNITS.contains(&k) || CLAUSES.contains(&k) => {
                    if UNITS.contains(&ck) {
                        (level + 1, Some((level + 1, false)))
                    } else if CLAUSES.contains(&ck) || (ck == "end" && UNITS.contains(&k)) {
                        (level, Some((level, true)))
                    } else {
                        (level, None)
                    }
                }
                _ => (level, None),
            };
            if let Some((level, closes_body)) = line {
                let header = HEADERS.contains(&ck);
                self.pending = Some(LineStart {
                    level,
                    closes_body,
                    header,
                });
            }
            self.walk(child, kind, child_level, depth + 1)?;
        }
        let is_unit = ELEMENTS.contains(&kind)
            || UNITS.contains(&kind)
            || matches!(kind, "class_definition" | "within_clause");
        if is_unit && self.tokens.len() > first_token {
            self.units
                .push((node.id(), first_token, self.tokens.len() - 1));
        }
        Ok(())
    }

    fn push(&mut self, node: Node<'t>, parent: &'t str, verbatim: bool) {
        let kind = node.kind();
        let line_start = if kind == "comment" {
            None
        } else {
            self.pending.take()
        };
        self.tokens.push(Token {
            start: node.start_byte(),
            end: node.end_byte(),
            kind,
            parent,
            line_start,
            col: 0,
            verbatim,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_a_small_model() {
        let text = "model A \"doc\" Real x(start=1);equation der(x)=-x;end A;";
        assert_eq!(
            format(text).unwrap(),
            "model A \"doc\"\n  Real x(start = 1);\nequation\n  der(x) = -x;\nend A;\n"
        );
    }

    #[test]
    fn refuses_syntax_errors() {
        assert!(matches!(
            format("model A Real x equation end A;"),
            Err(FormatError::SyntaxError { .. })
        ));
    }
}
