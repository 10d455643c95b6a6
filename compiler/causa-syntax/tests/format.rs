//! Tests of the formatter (issue 5).
//!
//! - `format_fixtures`: every `test-fixtures/format/*.mo` is formatted and
//!   the result snapshotted; the properties below must hold for each.
//! - `every_msl_file_keeps_its_properties`: with `CAUSA_MSL` set, the same
//!   properties over every MSL file (skipped with a message otherwise).
//!
//! Properties, for any text the formatter accepts:
//! 1. idempotent: `format(format(x)) == format(x)`;
//! 2. meaning-preserving: the formatted text parses without errors to the
//!    same sequence of tokens (kind and text) — which implies the same CST and
//!    so the same AST (the AST comparison itself, through lowering, is in
//!    `compiler/causa-cli/tests/fmt.rs`: this crate may not depend on
//!    `causa-lower`);
//! 3. every comment survives, with its text, in order.
#![allow(
    clippy::disallowed_methods,
    reason = "tests read fixtures and the MSL from disk"
)]

use causa_base::FileId;
use causa_syntax::format::{FormatError, format, format_range};
use std::path::{Path, PathBuf};

/// The leaves of the CST as `(kind, text)`, comments apart.
fn tokens(text: &str) -> (Vec<(String, String)>, Vec<String>) {
    let parse = causa_syntax::parse(FileId(0), text);
    let mut code = Vec::new();
    let mut comments = Vec::new();
    let mut stack = vec![parse.root()];
    while let Some(node) = stack.pop() {
        let kind = node.kind();
        if node.child_count() == 0 || kind == "string" {
            let s = text[node.byte_range()].to_owned();
            if kind == "comment" {
                comments.push(s);
            } else {
                code.push((kind.to_owned(), s));
            }
            continue;
        }
        let mut cursor = node.walk();
        let children: Vec<_> = node.children(&mut cursor).collect();
        stack.extend(children.into_iter().rev());
    }
    (code, comments)
}

/// Checks properties 1–3 for one input; `Err` describes the first failure.
fn check_properties(text: &str) -> Result<String, String> {
    let once = format(text).map_err(|e| format!("refused: {e}"))?;
    let twice = format(&once).map_err(|e| format!("formatted text refused: {e}"))?;
    if twice != once {
        return Err(format!(
            "not idempotent:\n{}",
            first_difference(&once, &twice)
        ));
    }
    let parse = causa_syntax::parse(FileId(0), &once);
    if parse.root().has_error() {
        return Err("formatted text has syntax errors".into());
    }
    let (code_in, comments_in) = tokens(text);
    let (code_out, comments_out) = tokens(&once);
    if code_in != code_out {
        let at = code_in
            .iter()
            .zip(&code_out)
            .position(|(a, b)| a != b)
            .unwrap_or(code_in.len().min(code_out.len()));
        return Err(format!(
            "tokens differ at token {at}: {:?} became {:?}",
            code_in.get(at),
            code_out.get(at)
        ));
    }
    if comments_in != comments_out {
        return Err(format!(
            "comments differ: {} before, {} after",
            comments_in.len(),
            comments_out.len()
        ));
    }
    Ok(once)
}

fn first_difference(a: &str, b: &str) -> String {
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}:\n  once:  {x:?}\n  twice: {y:?}", i + 1);
        }
    }
    format!("{} lines vs {} lines", a.lines().count(), b.lines().count())
}

#[test]
fn format_fixtures() {
    insta::glob!("../../../test-fixtures", "format/*.mo", |path| {
        let text = std::fs::read_to_string(path).expect("fixture is readable");
        let formatted =
            check_properties(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        insta::assert_snapshot!(formatted);
    });
}

#[test]
fn text_with_syntax_errors_is_refused_and_range_formatting_skips_errors() {
    let text = "model A\nReal x=1;\nReal y = ;\nend A;\n";
    assert!(matches!(format(text), Err(FormatError::SyntaxError { .. })));
    // The first element has no error: it is formatted, the rest untouched.
    let edit = format_range(text, 9..10).expect("an element without errors");
    assert_eq!(
        edit.apply(text),
        "model A\n  Real x = 1;\nReal y = ;\nend A;\n"
    );
    // A range in the error region is refused (its enclosing unit, the
    // class, has the error).
    let error = text.find("= ;").unwrap();
    assert!(format_range(text, error..error + 1).is_err());
}

#[test]
fn range_formatting_formats_the_smallest_enclosing_units() {
    let text = "model A\nReal x=1;\nReal y=2;\nReal z=3;\nequation\nx=y;\nif x>0 then\ny=z;\nend if;\nend A;\n";
    // A range inside `y`'s declaration formats that element only.
    let y = text.find("y=2").unwrap();
    let edit = format_range(text, y..y + 1).unwrap();
    assert_eq!(
        edit.apply(text),
        "model A\nReal x=1;\n  Real y = 2;\nReal z=3;\nequation\nx=y;\nif x>0 then\ny=z;\nend if;\nend A;\n"
    );
    // A range over two declarations formats both.
    let edit = format_range(text, y..text.find("z=3").unwrap()).unwrap();
    assert_eq!(
        edit.apply(text),
        "model A\nReal x=1;\n  Real y = 2;\n  Real z = 3;\nequation\nx=y;\nif x>0 then\ny=z;\nend if;\nend A;\n"
    );
    // Inside a nested equation: just that equation, at its depth.
    let inner = text.find("y=z").unwrap();
    let edit = format_range(text, inner..inner).unwrap();
    assert!(edit.apply(text).contains("\n    y = z;\nend if;"));
    // A range covering the whole file is the whole formatted file.
    let edit = format_range(text, 0..text.len()).unwrap();
    assert_eq!(edit.apply(text), format(text).unwrap());
    // Range formatting agrees with whole-file formatting.
    let whole = format(text).unwrap();
    for at in 0..text.len() {
        let once = format_range(text, at..at).unwrap().apply(text);
        assert_eq!(format(&once).unwrap(), whole, "range at {at}");
    }
}

#[test]
fn line_endings_and_a_byte_order_mark_are_kept() {
    let crlf = "model A\r\nReal x;\r\n\r\n\r\nend A;\r\n";
    assert_eq!(
        format(crlf).unwrap(),
        "model A\r\n  Real x;\r\n\r\nend A;\r\n"
    );
    let bom = "\u{feff}model A Real x; end A;";
    assert_eq!(format(bom).unwrap(), "\u{feff}model A\n  Real x;\nend A;\n");
    // Anything but whitespace between tokens is refused, not dropped.
    let inner_bom = "model A\u{feff} Real x; end A;";
    assert!(matches!(
        format(inner_bom),
        Err(FormatError::UnexpectedText { .. }) | Err(FormatError::SyntaxError { .. })
    ));
    // Range formatting the class keeps the mark too (and adds no newline
    // after the range).
    let edit = format_range(bom, 5..6).unwrap();
    assert_eq!(edit.apply(bom), "\u{feff}model A\n  Real x;\nend A;");
    assert_eq!(format("").unwrap(), "");
    assert_eq!(format("  \n\n").unwrap(), "");
}

#[test]
fn deep_nesting_is_refused_not_a_stack_overflow() {
    let deep = format!(
        "model A Real x = {}1{}; end A;",
        "(".repeat(5000),
        ")".repeat(5000)
    );
    assert!(format(&deep).is_err());
    let _ = format_range(&deep, 10..20);
}

fn msl_files() -> Option<Vec<PathBuf>> {
    let Some(root) = std::env::var_os("CAUSA_MSL").map(PathBuf::from) else {
        eprintln!("skipped: set CAUSA_MSL to an MSL 4.1.0 checkout to run the MSL formatter test");
        return None;
    };
    let mut files = Vec::new();
    for part in ["Modelica", "ModelicaServices"] {
        collect(&root.join(part), &mut files);
    }
    files.push(root.join("Complex.mo"));
    assert!(
        files.len() > 2500,
        "CAUSA_MSL holds only {} files",
        files.len()
    );
    Some(files)
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(Result::ok)
        .map(|e| e.path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|e| e == "mo") {
            out.push(p);
        }
    }
}

#[test]
fn every_msl_file_keeps_its_properties() {
    let Some(files) = msl_files() else { return };
    let mut failures = Vec::new();
    // Each property counted on its own, so a report says which one fails.
    let (mut idempotent, mut same_tokens, mut same_comments) = (0, 0, 0);
    let (mut changed, mut comments) = (0, 0);
    for path in &files {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let once = match format(&text) {
            Ok(once) => once,
            Err(e) => {
                failures.push(format!("{}: refused: {e}", path.display()));
                continue;
            }
        };
        changed += usize::from(once != text);
        idempotent += usize::from(format(&once).as_ref() == Ok(&once));
        let (code_in, comments_in) = tokens(&text);
        let (code_out, comments_out) = tokens(&once);
        same_tokens += usize::from(code_in == code_out);
        same_comments += usize::from(comments_in == comments_out);
        comments += comments_in.len();
        if let Err(e) = check_properties(&text) {
            failures.push(format!("{}: {e}", path.display()));
        }
    }
    eprintln!(
        "{} MSL files ({changed} changed by formatting): {idempotent} idempotent, \
         {same_tokens} with the same tokens, {same_comments} with the same comments \
         ({comments} comments in all); {} failures",
        files.len(),
        failures.len()
    );
    assert!(
        failures.is_empty(),
        "{} of {} files fail:\n{}",
        failures.len(),
        files.len(),
        failures[..failures.len().min(20)].join("\n")
    );
}
