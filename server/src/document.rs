//! One open editor buffer: its text as a rope (for incremental sync and
//! position conversion) and as a string, plus the syntax tree.
//!
//! Edits are cheap and lazy: a `didChange` only edits the rope and tells
//! the tree where the text moved (`Tree::edit`, from rope positions, no
//! scan of the text). The string and the reparse wait for [`Document::sync`],
//! which the server calls when something reads the document (a request, a
//! diagnostics run), so a burst of edits costs one copy of the text and one
//! incremental reparse, and the message loop never parses.

use crate::convert;
use causa_base::FileId;
use causa_syntax::Parse;
use ropey::Rope;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicI32, Ordering};
use tower_lsp_server::ls_types::TextDocumentContentChangeEvent;

#[derive(Clone)]
pub struct Document {
    pub path: PathBuf,
    pub file: FileId,
    pub version: i32,
    pub rope: Rope,
    /// The text and the tree as of the last [`sync`](Self::sync); both
    /// lag behind `rope` while `dirty`.
    pub text: Arc<str>,
    pub parse: Parse,
    /// The rope as of the last [`sync`](Self::sync): the text the session
    /// holds for this document (a request about another document converts
    /// this one's spans with it).
    pub synced_rope: Rope,
    dirty: Dirty,
    /// The newest version edited into any copy of this document (copies
    /// taken for a reparse share it): a reparse of an older version is
    /// superseded.
    latest: Arc<AtomicI32>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Dirty {
    No,
    /// Edits were applied to the rope and (as positions) to the tree.
    Edited,
    /// The whole text was replaced: parse from scratch.
    Replaced,
}

impl Document {
    pub fn new(path: PathBuf, file: FileId, version: i32, text: &str) -> Document {
        Document {
            path,
            file,
            version,
            rope: Rope::from_str(text),
            text: Arc::from(text),
            parse: causa_syntax::parse(file, text),
            synced_rope: Rope::from_str(text),
            dirty: Dirty::No,
            latest: Arc::new(AtomicI32::new(version)),
        }
    }

    /// Whether edits arrived since the last [`sync`](Self::sync).
    pub fn is_dirty(&self) -> bool {
        self.dirty != Dirty::No
    }

    /// Applies the changes of one `didChange`, in order, to the rope, and
    /// their positions to the old tree (`Parse::edit_tree`: the next
    /// reparse reuses its unchanged parts and looks for syntax errors only
    /// from the first edit on). Out-of-range positions are clamped.
    pub fn apply_changes(&mut self, version: i32, changes: Vec<TextDocumentContentChangeEvent>) {
        for change in changes {
            match change.range {
                None => {
                    self.rope = Rope::from_str(&change.text);
                    self.dirty = Dirty::Replaced;
                }
                Some(range) => {
                    let bytes = convert::range_from_lsp(&self.rope, range);
                    let start_position = point(&self.rope, bytes.start);
                    let old_end_position = point(&self.rope, bytes.end);
                    let start_char = self.rope.byte_to_char(bytes.start);
                    let end_char = self.rope.byte_to_char(bytes.end);
                    self.rope.remove(start_char..end_char);
                    self.rope.insert(start_char, &change.text);
                    let new_end = bytes.start + change.text.len();
                    if self.dirty != Dirty::Replaced {
                        self.parse.edit_tree(&tree_sitter::InputEdit {
                            start_byte: bytes.start,
                            old_end_byte: bytes.end,
                            new_end_byte: new_end,
                            start_position,
                            old_end_position,
                            new_end_position: point(&self.rope, new_end),
                        });
                        self.dirty = Dirty::Edited;
                    }
                }
            }
        }
        self.version = version;
        self.latest.store(version, Ordering::SeqCst);
    }

    /// Says whether a newer version was edited into another copy of this
    /// document since now (for [`sync_until`](Self::sync_until)).
    pub fn superseded(&self) -> impl Fn() -> bool + use<> {
        let latest = Arc::clone(&self.latest);
        let version = self.version;
        move || latest.load(Ordering::SeqCst) != version
    }

    /// Brings the text and the tree up to the rope: one copy of the text
    /// and one reparse for every edit since the last call. Returns whether
    /// anything changed.
    pub fn sync(&mut self) -> bool {
        self.sync_until(&|| false) == Some(true)
    }

    /// Like [`sync`](Self::sync), but gives up (`None`, the copy left as it
    /// was) once `cancelled` says so, for a reader whose result a newer
    /// edit makes useless.
    pub fn sync_until(&mut self, cancelled: &dyn Fn() -> bool) -> Option<bool> {
        if self.dirty == Dirty::No {
            return Some(false);
        }
        let text = self.rope.to_string();
        // Tree positions came from the rope, which (like LSP) also ends
        // lines at a lone `\r`; tree-sitter counts `\n` only, so such a
        // text is parsed afresh to keep rows exact.
        let lone_cr = has_lone_cr(&text);
        self.parse = if self.dirty == Dirty::Replaced || lone_cr {
            causa_syntax::Parse::parse_cancellable(self.file, &text, cancelled)?
        } else {
            self.parse.reparse_cancellable(&text, cancelled)?
        };
        self.text = Arc::from(text);
        self.synced_rope = self.rope.clone();
        self.dirty = Dirty::No;
        Some(true)
    }
}

/// The tree-sitter point (row, byte column) of a byte offset of the rope.
fn point(rope: &Rope, offset: usize) -> tree_sitter::Point {
    let row = rope.byte_to_line(offset);
    tree_sitter::Point {
        row,
        column: offset - rope.line_to_byte(row),
    }
}

/// Whether `text` has a `\r` not followed by `\n` (std's `match_indices`
/// searches with memchr, fast in every build profile).
fn has_lone_cr(text: &str) -> bool {
    let bytes = text.as_bytes();
    text.match_indices('\r')
        .any(|(i, _)| bytes.get(i + 1) != Some(&b'\n'))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tower_lsp_server::ls_types::{Position, Range};

    fn change(
        range: Option<((u32, u32), (u32, u32))>,
        text: &str,
    ) -> TextDocumentContentChangeEvent {
        TextDocumentContentChangeEvent {
            range: range.map(|((l0, c0), (l1, c1))| {
                Range::new(Position::new(l0, c0), Position::new(l1, c1))
            }),
            range_length: None,
            text: text.to_owned(),
        }
    }

    #[test]
    fn incremental_changes_match_a_fresh_parse() {
        let mut doc = Document::new("a.mo".into(), FileId(0), 1, "model Ä\n  Real x;\nend Ä;\n");
        doc.apply_changes(
            2,
            vec![
                change(Some(((1, 9), (1, 9))), "\n  Real y"),
                change(Some(((2, 8), (2, 8))), ";"),
                change(Some(((0, 6), (0, 7))), "B"),
                change(Some(((3, 4), (3, 5))), "B"),
            ],
        );
        assert_eq!(
            &*doc.text, "model Ä\n  Real x;\nend Ä;\n",
            "edits wait for sync"
        );
        assert!(doc.is_dirty());
        assert!(doc.sync());
        assert!(!doc.sync(), "nothing new");
        assert_eq!(&*doc.text, "model B\n  Real x;\n  Real y;\nend B;\n");
        assert_eq!(doc.rope.to_string(), &*doc.text);
        let fresh = causa_syntax::parse(FileId(0), &doc.text);
        assert_eq!(doc.parse.root().to_sexp(), fresh.root().to_sexp());
        assert_eq!(
            doc.parse.root().end_position(),
            fresh.root().end_position(),
            "rows and columns follow the edits"
        );
        assert!(
            doc.parse.diagnostics.is_empty(),
            "{:?}",
            doc.parse.diagnostics
        );

        doc.apply_changes(3, vec![change(None, "model C end C;")]);
        doc.sync();
        assert_eq!(doc.rope.to_string(), "model C end C;");
        assert_eq!(doc.version, 3);
    }

    #[test]
    fn a_lone_carriage_return_is_parsed_afresh() {
        let mut doc = Document::new("a.mo".into(), FileId(0), 1, "model A\n  Real x;\nend A;");
        doc.apply_changes(2, vec![change(Some(((1, 9), (1, 9))), "\r  Real y;")]);
        doc.sync();
        let fresh = causa_syntax::parse(FileId(0), &doc.text);
        assert_eq!(doc.parse.root().to_sexp(), fresh.root().to_sexp());
        assert_eq!(doc.parse.root().end_position(), fresh.root().end_position());
    }

    #[test]
    fn out_of_range_changes_are_clamped() {
        let mut doc = Document::new("a.mo".into(), FileId(0), 1, "model A end A;");
        doc.apply_changes(2, vec![change(Some(((5, 0), (9, 9))), " x")]);
        doc.sync();
        assert_eq!(&*doc.text, "model A end A; x");
        assert_eq!(doc.rope.to_string(), &*doc.text);
    }
}
