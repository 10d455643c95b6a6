//! One open editor buffer: its text as a rope (for incremental sync and
//! position conversion) and as a string, plus the syntax tree that each edit
//! updates incrementally (`Parse::edit`, then one `Parse::reparse` per
//! `didChange`).

use crate::convert;
use causa_base::FileId;
use causa_syntax::{Parse, TextEdit};
use ropey::Rope;
use std::path::PathBuf;
use std::sync::Arc;
use tower_lsp_server::ls_types::TextDocumentContentChangeEvent;

pub struct Document {
    pub path: PathBuf,
    pub file: FileId,
    pub version: i32,
    pub rope: Rope,
    pub text: Arc<str>,
    pub parse: Parse,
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
        }
    }

    /// Applies the changes of one `didChange`, in order, to the rope, the
    /// text and the tree, then reparses once, reusing the unchanged parts
    /// of the old tree.
    pub fn apply_changes(&mut self, version: i32, changes: Vec<TextDocumentContentChangeEvent>) {
        let mut text = self.text.to_string();
        let mut full = false;
        for change in changes {
            match change.range {
                None => {
                    self.rope = Rope::from_str(&change.text);
                    text = change.text;
                    full = true;
                }
                Some(range) => {
                    let bytes = convert::range_from_lsp(&self.rope, range);
                    let start_char = self.rope.byte_to_char(bytes.start);
                    let end_char = self.rope.byte_to_char(bytes.end);
                    self.rope.remove(start_char..end_char);
                    self.rope.insert(start_char, &change.text);
                    let edit = TextEdit {
                        start: bytes.start,
                        old_end: bytes.end,
                        new_text: change.text,
                    };
                    text = self.parse.edit(&text, &edit);
                }
            }
        }
        self.parse = if full {
            causa_syntax::parse(self.file, &text)
        } else {
            self.parse.reparse(&text)
        };
        debug_assert_eq!(self.rope.len_bytes(), text.len());
        self.text = Arc::from(text);
        self.version = version;
    }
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
        assert_eq!(&*doc.text, "model B\n  Real x;\n  Real y;\nend B;\n");
        assert_eq!(doc.rope.to_string(), &*doc.text);
        let fresh = causa_syntax::parse(FileId(0), &doc.text);
        assert_eq!(doc.parse.root().to_sexp(), fresh.root().to_sexp());
        assert!(
            doc.parse.diagnostics.is_empty(),
            "{:?}",
            doc.parse.diagnostics
        );

        doc.apply_changes(3, vec![change(None, "model C end C;")]);
        assert_eq!(doc.rope.to_string(), "model C end C;");
        assert_eq!(doc.version, 3);
    }

    #[test]
    fn out_of_range_changes_are_clamped() {
        let mut doc = Document::new("a.mo".into(), FileId(0), 1, "model A end A;");
        doc.apply_changes(2, vec![change(Some(((5, 0), (9, 9))), " x")]);
        assert_eq!(&*doc.text, "model A end A; x");
        assert_eq!(doc.rope.to_string(), &*doc.text);
    }
}
