//! Acceptance tests over the Modelica Standard Library (issue 2): every file
//! parses and lowers without a diagnostic, printing and reparsing gives the
//! same AST, and truncated files never panic and always get a diagnostic.
//!
//! They need the MSL 4.1.0 sources: set `CAUSA_MSL` to the directory holding
//! `Modelica/`, `ModelicaServices/` and `Complex.mo`. Without it each test
//! prints that it skipped and passes; CI has no MSL.
#![allow(
    clippy::disallowed_methods,
    reason = "tests read the MSL corpus from disk"
)]

mod common;

use causa_base::FileId;
use common::msl_files;

/// The AST as JSON with every `span` field removed: equality "modulo spans".
fn without_spans(ast: &causa_ir::ast::StoredDefinition) -> serde_json::Value {
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(map) => {
                map.remove("span");
                map.values_mut().for_each(strip);
            }
            serde_json::Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v = serde_json::to_value(ast).expect("the AST serialises");
    strip(&mut v);
    v
}

#[test]
fn every_msl_file_parses_without_diagnostics() {
    let Some(files) = msl_files() else { return };
    let mut failures = Vec::new();
    for (i, (path, text)) in files.iter().enumerate() {
        let parse = causa_syntax::parse(FileId(i as u32), text);
        let (_, lower) = causa_lower::lower(&parse, text);
        for d in parse.diagnostics.iter().chain(&lower) {
            let line = text[..d.span.map_or(0, |s| s.start as usize)]
                .lines()
                .count();
            failures.push(format!(
                "{}:{line}: {} {}",
                path.display(),
                d.code,
                d.message
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} diagnostics:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn printing_and_reparsing_gives_the_same_ast() {
    let Some(files) = msl_files() else { return };
    let mut failures = Vec::new();
    for (i, (path, text)) in files.iter().enumerate() {
        let parse = causa_syntax::parse(FileId(i as u32), text);
        let (ast, _) = causa_lower::lower(&parse, text);
        let printed = ast.to_string();
        let reparse = causa_syntax::parse(FileId(i as u32), &printed);
        let (again, diags) = causa_lower::lower(&reparse, &printed);
        if !reparse.diagnostics.is_empty() || !diags.is_empty() {
            let d = reparse
                .diagnostics
                .iter()
                .chain(&diags)
                .next()
                .expect("one");
            let at = d.span.map_or(0, |s| s.start as usize);
            let line = printed[..at].lines().count();
            let context = printed.lines().nth(line.saturating_sub(1)).unwrap_or("");
            failures.push(format!(
                "{}: printed text has {} at line {line}: {context}",
                path.display(),
                d.message
            ));
        } else if without_spans(&ast) != without_spans(&again) {
            failures.push(format!("{}: reparsed AST differs", path.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} files do not round-trip:\n{}",
        failures.len(),
        files.len(),
        failures[..failures.len().min(30)].join("\n")
    );
}

#[test]
fn truncated_msl_files_never_panic_and_always_get_a_diagnostic() {
    let Some(files) = msl_files() else { return };
    const POINTS: usize = 100;
    let mut silent = Vec::new();
    let mut parses = 0usize;
    for (i, (path, text)) in files.iter().enumerate() {
        // Offsets after which the prefix is a complete stored definition:
        // the end of the `within` clause and of each top-level class's `;`. A cut in the trivia after those is valid Modelica.
        let full = causa_syntax::parse(FileId(i as u32), text);
        let root = full.root();
        let mut complete_ends: Vec<usize> = Vec::new();
        let mut cursor = root.walk();
        for child in root.children(&mut cursor) {
            if child.kind() == ";" || child.kind() == "within_clause" {
                complete_ends.push(child.end_byte());
            }
        }
        for k in 1..=POINTS {
            let mut cut = text.len() * k / (POINTS + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            let prefix = &text[..cut];
            let parse = causa_syntax::parse(FileId(i as u32), prefix);
            let (_, lower) = causa_lower::lower(&parse, prefix);
            parses += 1;
            let trimmed = prefix.trim_end().len();
            // An empty prefix (a short file cut at its start) is valid too.
            let complete = trimmed == 0
                || complete_ends.contains(&trimmed)
                || ends_in_trailing_comment(prefix, &complete_ends);
            if parse.diagnostics.is_empty() && lower.is_empty() && !complete {
                silent.push(format!("{} cut at byte {cut}", path.display()));
            }
        }
    }
    eprintln!("{parses} truncated parses");
    assert!(
        silent.is_empty(),
        "{} truncated files got no diagnostic:\n{}",
        silent.len(),
        silent[..silent.len().min(30)].join("\n")
    );
}

/// A cut inside a line comment that follows a complete class is still valid
/// (a cut inside a block comment leaves it unterminated, which is an error).
fn ends_in_trailing_comment(prefix: &str, complete_ends: &[usize]) -> bool {
    complete_ends.iter().any(|&e| {
        e <= prefix.len() && {
            let rest = prefix[e..].trim_start();
            rest.starts_with("//") && !rest.contains('\n')
        }
    })
}

/// Incremental lowering (the editor's path) gives what a full lowering
/// gives, spans and diagnostics included: every 10th MSL file, 12 chained
/// edits each at spread-out points (inserting a space, a letter or a `;`,
/// deleting a few bytes), each lowered from the previous result.
#[test]
fn incremental_lowering_of_edited_msl_files_matches_full_lowering() {
    let Some(files) = msl_files() else { return };
    let mut reused = 0;
    for (i, (path, text)) in files.iter().enumerate().step_by(10) {
        let mut text = text.clone();
        let mut parse = causa_syntax::parse(FileId(i as u32), &text);
        let (mut ast, _, mut reuse) = causa_lower::lower_incremental(&parse, &text, None);
        for k in 0..12usize {
            let mut at = text.len() * (2 * k + 1) / 24;
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            let (old_end, insert) = match k % 4 {
                0 => (at, " "),
                1 => (at, "q"),
                2 => (at, ";"),
                _ => ((at + 3).min(text.len()), ""),
            };
            let mut old_end = old_end;
            while !text.is_char_boundary(old_end) {
                old_end -= 1;
            }
            let edit = causa_syntax::TextEdit {
                start: at,
                old_end,
                new_text: insert.into(),
            };
            let mut edited = parse.clone();
            let new_text = edited.edit(&text, &edit);
            let new_parse = edited.reparse(&new_text);
            let previous = causa_lower::Previous {
                text: &text,
                ast: std::borrow::Cow::Owned(ast),
                reuse: &reuse,
            };
            let (new_ast, diags, new_reuse) =
                causa_lower::lower_incremental(&new_parse, &new_text, Some(previous));
            let (want_ast, want_diags) = causa_lower::lower(&new_parse, &new_text);
            assert!(new_ast == want_ast, "{}: {edit:?}", path.display());
            assert_eq!(diags, want_diags, "{}: {edit:?}", path.display());
            reused += new_reuse.reused();
            (text, parse, ast, reuse) = (new_text, new_parse, new_ast, new_reuse);
        }
    }
    assert!(reused > 10_000, "only {reused} items were reused");
}
