//! Folding ranges from the grammar's `folds.scm` query: classes, sections,
//! structured equations and statements, annotations, long modifiers and
//! block comments. Works on broken code (syntax only).

use causa_syntax::Parse;
use std::ops::Range;
use std::sync::OnceLock;
use tree_sitter::{Query, QueryCursor, StreamingIterator};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FoldKind {
    Comment,
    Region,
}

/// A foldable region: byte range of the node.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fold {
    pub range: Range<usize>,
    pub kind: FoldKind,
}

fn query() -> &'static Query {
    static QUERY: OnceLock<Query> = OnceLock::new();
    QUERY.get_or_init(|| {
        Query::new(&causa_syntax::language(), tree_sitter_modelica::FOLDS_QUERY)
            .expect("folds.scm compiles (tested in tree-sitter-modelica)")
    })
}

/// Folds that span more than one line, outermost first.
pub fn folding_ranges(parse: &Parse, text: &str) -> Vec<Fold> {
    let mut cursor = QueryCursor::new();
    let mut matches = cursor.matches(query(), parse.root(), text.as_bytes());
    let mut folds = Vec::new();
    while let Some(m) = matches.next() {
        for capture in m.captures() {
            let node = capture.node;
            if node.start_position().row == node.end_position().row {
                continue;
            }
            let kind = if node.kind() == "comment" {
                FoldKind::Comment
            } else {
                FoldKind::Region
            };
            folds.push(Fold {
                range: node.byte_range(),
                kind,
            });
        }
    }
    folds.sort_by_key(|f| (f.range.start, std::cmp::Reverse(f.range.end)));
    folds.dedup();
    folds
}

#[cfg(test)]
mod tests {
    use super::*;
    use causa_base::FileId;

    #[test]
    fn classes_sections_and_comments_fold() {
        let text = "/* a\n   b */\nmodel M\n  Real x;\nequation\n  x = 1;\n  when x > 1 then\n    reinit(x, 0);\n  end when;\nend M;\n";
        let parse = causa_syntax::parse(FileId(0), text);
        let folds: Vec<(String, FoldKind)> = folding_ranges(&parse, text)
            .into_iter()
            .map(|f| {
                (
                    text[f.range].lines().next().unwrap_or("").to_owned(),
                    f.kind,
                )
            })
            .collect();
        assert_eq!(
            folds,
            [
                ("/* a".to_owned(), FoldKind::Comment),
                ("model M".to_owned(), FoldKind::Region),
                ("equation".to_owned(), FoldKind::Region),
                ("when x > 1 then".to_owned(), FoldKind::Region),
            ]
        );
    }
}
