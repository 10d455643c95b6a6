//! Parsing Modelica text with the one grammar (`grammars/tree-sitter-modelica`).
//!
//! Input: a file's text. Output: a [`Parse`] — the tree-sitter concrete syntax
//! tree plus syntax diagnostics (`EP…`) in words a Modelica user understands.
//! Lowering to the AST is `causa-lower`'s job.
//!
//! Invariants:
//! - Parsing never fails and never panics: every input gives a tree, possibly
//!   with ERROR and MISSING nodes, and each of those becomes a diagnostic.
//! - This crate knows nothing about IR, LSP or tokio, so syntax-only features
//!   (folding, highlighting, formatting) work on broken code.
//! - Edits are incremental: [`Parse::edit`] then [`Parse::reparse`] reuses the
//!   unchanged parts of the old tree.
//! - tree-sitter allocates with mimalloc (`alloc.rs`), installed by
//!   [`language`] and this crate's parser before any tree-sitter object
//!   exists: make every tree-sitter object through them.

mod alloc;
mod errors;

pub use errors::KEYWORDS;
pub mod format;

use causa_base::{Diagnostic, FileId};
pub use format::format;
use std::cell::RefCell;
pub use tree_sitter::{Node, Tree};

/// The Modelica tree-sitter language.
pub fn language() -> tree_sitter::Language {
    // Every tree-sitter object is made with this language (or by this
    // crate's parser): install the allocator before the first one.
    alloc::install();
    tree_sitter_modelica::LANGUAGE.into()
}

/// The language exactly as generated (`tree_sitter_modelica::GENERATED_LANGUAGE`),
/// for the syntax-error messages: its lookahead iterator lists a state's
/// symbols in the generated tables' order. It parses the same trees as
/// [`language`], which has a dense copy of the parse table.
pub(crate) fn generated_language() -> &'static tree_sitter::Language {
    static GENERATED: std::sync::OnceLock<tree_sitter::Language> = std::sync::OnceLock::new();
    GENERATED.get_or_init(|| {
        alloc::install();
        tree_sitter_modelica::GENERATED_LANGUAGE.into()
    })
}

thread_local! {
    static PARSER: RefCell<tree_sitter::Parser> = RefCell::new(new_parser());
}

fn new_parser() -> tree_sitter::Parser {
    alloc::install();
    let mut parser = tree_sitter::Parser::new();
    parser
        .set_language(&language())
        .expect("the generated parser's ABI matches the tree-sitter crate");
    parser
}

/// One parsed file.
#[derive(Clone)]
pub struct Parse {
    pub file: FileId,
    pub tree: Tree,
    pub diagnostics: Vec<Diagnostic>,
    /// The smallest start of the edits recorded with [`Parse::edit`] since
    /// the parse (edits made on `tree` directly are not known here).
    edited_from: Option<usize>,
}

impl std::fmt::Debug for Parse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Parse")
            .field("file", &self.file)
            .field("diagnostics", &self.diagnostics)
            .finish_non_exhaustive()
    }
}

/// Parse a Modelica text. Never fails, never panics.
pub fn parse(file: FileId, text: &str) -> Parse {
    let tree = parse_tree(text, None);
    let diagnostics = errors::collect(file, text, &tree);
    Parse {
        file,
        tree,
        diagnostics,
        edited_from: None,
    }
}

/// Parses `text` (reusing `old`), giving up with `None` as soon as
/// `cancelled` says so; tree-sitter asks it every few hundred operations.
fn parse_tree_cancellable(
    text: &str,
    old: Option<&Tree>,
    cancelled: &dyn Fn() -> bool,
) -> Option<Tree> {
    PARSER.with(|p| {
        let mut parser = p.borrow_mut();
        let bytes = text.as_bytes();
        let mut progress = |_: &tree_sitter::ParseState| {
            if cancelled() {
                std::ops::ControlFlow::Break(())
            } else {
                std::ops::ControlFlow::Continue(())
            }
        };
        let options = tree_sitter::ParseOptions::new().progress_callback(&mut progress);
        let tree = parser.parse_with_options(
            &mut |at, _| bytes.get(at..).unwrap_or_default(),
            old,
            Some(options),
        );
        if tree.is_none() {
            // A cancelled parse would resume on the next call: start over.
            parser.reset();
        }
        tree
    })
}

fn parse_tree(text: &str, old: Option<&Tree>) -> Tree {
    PARSER.with(|p| {
        let mut parser = p.borrow_mut();
        // No timeout or cancellation flag is ever set, so parsing always
        // returns a tree; should that change, fall back to a fresh parse.
        match parser.parse(text, old) {
            Some(tree) => tree,
            None => {
                parser.reset();
                new_parser()
                    .parse(text, None)
                    .expect("a parser without timeout always returns a tree")
            }
        }
    })
}

/// One text change: the bytes `start..old_end` of the old text were replaced
/// by `new_text`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TextEdit {
    pub start: usize,
    pub old_end: usize,
    pub new_text: String,
}

impl TextEdit {
    /// Apply the edit to `text`. Offsets are clamped to char boundaries of
    /// the text, so a bad edit never panics.
    pub fn apply(&self, text: &str) -> String {
        let start = floor_char_boundary(text, self.start);
        let end = floor_char_boundary(text, self.old_end.max(self.start));
        let mut out = String::with_capacity(text.len() + self.new_text.len());
        out.push_str(&text[..start]);
        out.push_str(&self.new_text);
        out.push_str(&text[end..]);
        out
    }
}

fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut i = offset.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The tree-sitter point (row, byte column) at `offset` of `text`.
fn point_at(text: &str, offset: usize) -> tree_sitter::Point {
    let before = &text.as_bytes()[..offset];
    let row = memchr::memchr_iter(b'\n', before).count();
    let line_start = memchr::memrchr(b'\n', before).map_or(0, |i| i + 1);
    tree_sitter::Point {
        row,
        column: offset - line_start,
    }
}

/// The point reached from `start` by writing `text` there.
fn point_after(start: tree_sitter::Point, text: &[u8]) -> tree_sitter::Point {
    match memchr::memrchr(b'\n', text) {
        Some(last) => tree_sitter::Point {
            row: start.row + memchr::memchr_iter(b'\n', text).count(),
            column: text.len() - last - 1,
        },
        None => tree_sitter::Point {
            row: start.row,
            column: start.column + text.len(),
        },
    }
}

/// Where the first token an edit at byte `at` may have changed starts: the
/// token before the edit, or the one before that (a token is relexed when
/// the edit is within its lexer lookahead, which can reach past the next
/// token's first character). Whitespace is skipped back over; 0 (search
/// the whole tree) when that takes long.
fn changed_token_start(tree: &Tree, text: &str, at: usize) -> usize {
    const MAX_BACK: usize = 4096;
    let root = tree.root_node();
    let bytes = text.as_bytes();
    let token_before = |at: usize| -> usize {
        let mut b = at.min(bytes.len());
        let stop = at.saturating_sub(MAX_BACK);
        loop {
            if b == 0 || b <= stop {
                return 0;
            }
            b -= 1;
            if !bytes[b].is_ascii_whitespace() {
                break;
            }
        }
        root.descendant_for_byte_range(b, b)
            .map_or(0, |n| n.start_byte().min(b))
    };
    token_before(token_before(at))
}

impl Parse {
    /// Record an edit of `old_text` in the tree so that the next
    /// [`Parse::reparse`] reuses the unchanged parts. Returns the new text.
    pub fn edit(&mut self, old_text: &str, edit: &TextEdit) -> String {
        let new_text = edit.apply(old_text);
        let start = floor_char_boundary(old_text, edit.start);
        let old_end = floor_char_boundary(old_text, edit.old_end.max(edit.start));
        let new_end = start + edit.new_text.len();
        // One scan up to the edit; the other points follow from the
        // (usually tiny) replaced and inserted texts.
        let start_position = point_at(old_text, start);
        self.edit_tree(&tree_sitter::InputEdit {
            start_byte: start,
            old_end_byte: old_end,
            new_end_byte: new_end,
            start_position,
            old_end_position: point_after(start_position, &old_text.as_bytes()[start..old_end]),
            new_end_position: point_after(start_position, edit.new_text.as_bytes()),
        });
        new_text
    }

    /// Record an edit given with its positions (an editor that keeps the
    /// text itself, e.g. in a rope). Prefer this to `tree.edit`: the next
    /// [`Parse::reparse`] then also knows where the text changed and looks
    /// for syntax errors only from there.
    pub fn edit_tree(&mut self, edit: &tree_sitter::InputEdit) {
        let start = edit.start_byte;
        self.edited_from = Some(self.edited_from.map_or(start, |f| f.min(start)));
        self.tree.edit(edit);
    }

    /// Parse `new_text` reusing this (edited) tree.
    pub fn reparse(&self, new_text: &str) -> Parse {
        let tree = parse_tree(new_text, Some(&self.tree));
        self.finish_reparse(new_text, tree)
    }

    /// The reparse's diagnostics, searched from the first edit when the
    /// old tree had no syntax error.
    fn finish_reparse(&self, new_text: &str, tree: Tree) -> Parse {
        let from = match self.edited_from {
            // The old tree had no syntax error, so the new one parses as
            // the old did up to the first token the edit changed: errors
            // end after it, and a big file's nodes before it need not be
            // visited.
            Some(at) if !self.tree.root_node().has_error() => {
                Some(changed_token_start(&tree, new_text, at))
            }
            _ => None,
        };
        let diagnostics = errors::collect_in(self.file, new_text, &tree, from);
        Parse {
            file: self.file,
            tree,
            diagnostics,
            edited_from: None,
        }
    }

    /// Like [`Parse::reparse`], but stops and returns `None` once
    /// `cancelled` says so (a newer edit made the result useless): a
    /// reparse of a big file full of syntax errors costs tens of
    /// milliseconds of error recovery, which a superseded reader should not
    /// spend.
    pub fn reparse_cancellable(
        &self,
        new_text: &str,
        cancelled: &dyn Fn() -> bool,
    ) -> Option<Parse> {
        let tree = parse_tree_cancellable(new_text, Some(&self.tree), cancelled)?;
        Some(self.finish_reparse(new_text, tree))
    }

    /// Like [`parse`], stopping with `None` once `cancelled` says so.
    pub fn parse_cancellable(
        file: FileId,
        text: &str,
        cancelled: &dyn Fn() -> bool,
    ) -> Option<Parse> {
        let tree = parse_tree_cancellable(text, None, cancelled)?;
        let diagnostics = errors::collect(file, text, &tree);
        Some(Parse {
            file,
            tree,
            diagnostics,
            edited_from: None,
        })
    }

    pub fn root(&self) -> Node<'_> {
        self.tree.root_node()
    }

    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incremental_reparse_matches_fresh_parse() {
        let text = "model A\n  Real x;\nequation\n  der(x) = -x;\nend A;\n";
        let mut p = parse(FileId(0), text);
        assert!(p.diagnostics.is_empty(), "{:?}", p.diagnostics);
        let edit = TextEdit {
            start: 17,
            old_end: 17,
            new_text: "\n  Real y;".into(),
        };
        let new_text = p.edit(text, &edit);
        assert_eq!(
            new_text,
            "model A\n  Real x;\n  Real y;\nequation\n  der(x) = -x;\nend A;\n"
        );
        let q = p.reparse(&new_text);
        let fresh = parse(FileId(0), &new_text);
        assert_eq!(q.root().to_sexp(), fresh.root().to_sexp());
        assert!(q.diagnostics.is_empty());
    }

    #[test]
    fn a_cancelled_reparse_gives_nothing_and_the_next_parse_starts_afresh() {
        let mut text = String::from("model A\n");
        for i in 0..2000 {
            text.push_str(&format!("  Real x{i} = ;\n"));
        }
        text.push_str("end A;\n");
        let mut p = parse(FileId(0), &text);
        let edit = TextEdit {
            start: 8,
            old_end: 8,
            new_text: "  Real y;\n".into(),
        };
        let new_text = p.edit(&text, &edit);
        let asked = std::cell::Cell::new(0);
        let stop_at_once = || {
            asked.set(asked.get() + 1);
            true
        };
        assert!(p.reparse_cancellable(&new_text, &stop_at_once).is_none());
        assert!(asked.get() > 0, "the parser asked");
        assert!(Parse::parse_cancellable(FileId(0), &new_text, &stop_at_once).is_none());
        // The parser does not resume the abandoned parse on another text.
        let other = "model B end B;\n";
        let fresh_other = parse(FileId(0), other);
        assert!(
            fresh_other.diagnostics.is_empty(),
            "{:?}",
            fresh_other.diagnostics
        );
        assert_eq!(fresh_other.root().end_byte(), other.len());
        let never = || false;
        let q = p
            .reparse_cancellable(&new_text, &never)
            .expect("not cancelled");
        let fresh = parse(FileId(0), &new_text);
        assert_eq!(q.root().to_sexp(), fresh.root().to_sexp());
        assert_eq!(q.diagnostics, fresh.diagnostics);
        assert!(!q.diagnostics.is_empty());
    }

    #[test]
    fn diagnostics_after_a_reparse_are_those_of_a_full_walk() {
        // After an edit of a file without errors only the changed ranges
        // are searched; on the same tree that must find what the full walk
        // finds, for every kind of one-character edit anywhere.
        let mut text = String::from("within P;\npackage Q \"doc\"\n");
        for i in 0..3 {
            text.push_str(&format!(
                "  model M{i}\n    parameter Real k{i}(min = 0) = {i}.5e-1 \"gain\";\n    \
                 Real x[2](each start = 1);\n  equation\n    der(x) = -k{i} * x;\n    \
                 annotation(Icon(graphics = {{Line(points = {{{{0, 0}}, {{1, 1}}}})}}));\n  \
                 end M{i};\n"
            ));
        }
        text.push_str("end Q;\n");
        let base = parse(FileId(0), &text);
        assert!(base.diagnostics.is_empty(), "{:?}", base.diagnostics);
        let mut checked_errors = 0;
        for at in 0..text.len() {
            let deletion = (at + 1..=text.len()).find(|&e| text.is_char_boundary(e));
            let edits = [" ", "\"", "(", ";", "x", "'", "/*", "1e", "."]
                .into_iter()
                .map(|insert| (at, insert))
                .chain(deletion.map(|e| (e, "")));
            for (old_end, insert) in edits {
                let mut p = base.clone();
                let edit = TextEdit {
                    start: at,
                    old_end,
                    new_text: insert.into(),
                };
                let new_text = p.edit(&text, &edit);
                let q = p.reparse(&new_text);
                let full = errors::collect(FileId(0), &new_text, &q.tree);
                assert_eq!(q.diagnostics, full, "{edit:?}");
                checked_errors += usize::from(!full.is_empty());
            }
        }
        assert!(
            checked_errors > 50,
            "only {checked_errors} edits broke the text"
        );
    }

    #[test]
    fn points_follow_from_the_edit() {
        let text = "ab\ncd\nef";
        let start = point_at(text, 4);
        assert_eq!((start.row, start.column), (1, 1));
        let after = point_after(start, b"x\nyz");
        assert_eq!((after.row, after.column), (2, 2));
        let same_line = point_after(start, b"xy");
        assert_eq!((same_line.row, same_line.column), (1, 3));
    }

    #[test]
    fn edits_out_of_range_do_not_panic() {
        let text = "model Ä end Ä;";
        let mut p = parse(FileId(0), text);
        let edit = TextEdit {
            start: 7,
            old_end: 1000,
            new_text: String::new(),
        };
        let new_text = p.edit(text, &edit);
        let q = p.reparse(&new_text);
        assert!(!q.diagnostics.is_empty());
    }
}
