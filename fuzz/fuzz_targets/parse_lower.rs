//! Fuzz target over parse + lower (issue 2).
//!
//! Input: arbitrary bytes, decoded as lossy UTF-8 the way `causa-ide` decodes
//! files that are not UTF-8. The target parses and lowers the text, prints
//! the AST and parses and lowers the printed text again. For every input:
//! - nothing panics (parse, lower, print, reparse);
//! - every diagnostic span, primary and label, lies inside the text it
//!   reports on, with `start <= end`, on char boundaries;
//! - lowering terminates (libFuzzer's `-timeout` turns a hang into a crash);
//! - the batch path, `causa_lower::parse_and_lower` (the direct parser,
//!   falling back to tree-sitter where it gives up), gives exactly the AST
//!   and diagnostics of `causa_syntax::parse` + `causa_lower::lower`.
#![no_main]

use causa_base::{Diagnostic, FileId};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let ast = check(&text);
    // The printer must not panic on any AST lowering produced, and its output
    // must itself parse and lower without a panic. (Printed text of a broken
    // file need not be error-free: lowering leaves unreadable parts out.)
    let printed = ast.to_string();
    check(&printed);
});

fn check(text: &str) -> causa_ir::ast::StoredDefinition {
    let parse = causa_syntax::parse(FileId(0), text);
    let (ast, lowered) = causa_lower::lower(&parse, text);
    for d in parse.diagnostics.iter().chain(&lowered) {
        check_spans(text, d);
    }
    let batch = causa_lower::parse_and_lower(FileId(0), text);
    assert!(batch.ast == ast, "parse_and_lower gives another AST");
    assert_eq!(batch.syntax_diagnostics(), parse.diagnostics.as_slice());
    assert_eq!(batch.diagnostics, lowered);
    ast
}

fn check_spans(text: &str, d: &Diagnostic) {
    let spans = d.span.into_iter().chain(d.labels.iter().map(|l| l.span));
    for span in spans {
        let (start, end) = (span.start as usize, span.end as usize);
        assert!(
            start <= end && end <= text.len(),
            "{} span {start}..{end} outside the text of {} bytes: {}",
            d.code,
            text.len(),
            d.message
        );
        assert!(
            text.is_char_boundary(start) && text.is_char_boundary(end),
            "{} span {start}..{end} not on char boundaries: {}",
            d.code,
            d.message
        );
    }
}
