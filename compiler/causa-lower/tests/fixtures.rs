//! Fixture tests for parsing and lowering: every `test-fixtures/parse/*.mo`
//! is parsed and lowered; the diagnostics must match the file's inline
//! expectations (`// error[EP001]` on the line where the error is reported),
//! and their rendered text is snapshotted. New fixtures need no Rust code.
#![allow(clippy::disallowed_methods, reason = "tests read fixtures from disk")]

use causa_base::{FileId, LineIndex};
use std::collections::BTreeSet;
use std::fmt::Write;

/// `(line, severity, code)` expectations from trailing comments.
fn expectations(text: &str) -> BTreeSet<(usize, String, String)> {
    let mut out = BTreeSet::new();
    for (i, line) in text.lines().enumerate() {
        for severity in ["error", "warning"] {
            let marker = format!("{severity}[");
            let mut rest = line;
            while let Some(at) = rest.find(&marker) {
                let after = &rest[at + marker.len()..];
                if let Some(end) = after.find(']') {
                    out.insert((i + 1, severity.to_string(), after[..end].to_string()));
                }
                rest = &rest[at + marker.len()..];
            }
        }
    }
    out
}

#[test]
fn parse_fixtures() {
    insta::glob!("../../../test-fixtures", "parse/*.mo", |path| {
        let text = std::fs::read_to_string(path).expect("fixture is readable");
        let parse = causa_syntax::parse(FileId(0), &text);
        let (ast, lowered) = causa_lower::lower(&parse, &text);
        let index = LineIndex::new(&text);
        let mut actual = BTreeSet::new();
        let mut rendered = String::new();
        for d in parse.diagnostics.iter().chain(&lowered) {
            let pos = d.span.map(|s| index.line_col(s.start as usize));
            let (line, col) = pos.map_or((0, 0), |p| (p.line as usize + 1, p.col as usize + 1));
            let severity = if d.is_error() { "error" } else { "warning" };
            actual.insert((line, severity.to_string(), d.code.to_string()));
            writeln!(
                rendered,
                "{line}:{col} {severity}[{}] {}",
                d.code, d.message
            )
            .ok();
            for hint in &d.hints {
                writeln!(rendered, "    hint: {hint}").ok();
            }
            for label in &d.labels {
                let lc = index.line_col(label.span.start as usize);
                writeln!(
                    rendered,
                    "    {}:{} {}",
                    lc.line + 1,
                    lc.col + 1,
                    label.message
                )
                .ok();
            }
        }
        let expected = expectations(&text);
        assert_eq!(
            actual,
            expected,
            "{}: diagnostics (left) differ from inline expectations (right)\n{rendered}",
            path.display()
        );
        if rendered.is_empty() {
            // A valid fixture: snapshot the printed AST instead, so every
            // construct's lowering is visible in review.
            rendered = ast.to_string();
        }
        insta::assert_snapshot!(rendered);
    });
}
