//! `causa fmt`: exit codes, `--check`, writing in place, refusing broken
//! files; and the formatter's meaning-preserving property checked through
//! lowering (issue 5): the AST of a formatted file, compared as JSON without
//! spans, is the AST of the original. That check lives here because
//! `causa-syntax`, the formatter's crate, may not depend on `causa-lower`;
//! the CLI reaches both through `causa-ide`.
//!
//! With `CAUSA_MSL` set, the AST check runs over every MSL file too.
#![allow(
    clippy::disallowed_methods,
    reason = "tests copy fixtures to a scratch directory and read the MSL"
)]

use causa_ide::{AnalysisHost, Change, FsLoader, LibraryRoots};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn causa(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_causa"))
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("causa runs")
}

fn code(output: &Output) -> i32 {
    output.status.code().expect("exit code")
}

/// A fresh scratch directory holding copies of the named fixtures.
fn scratch(name: &str, fixtures: &[&str]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("causa-fmt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory");
    for fixture in fixtures {
        let from = repo_root().join("test-fixtures").join(fixture);
        let to = dir.join(Path::new(fixture).file_name().expect("file name"));
        std::fs::copy(&from, &to).unwrap_or_else(|e| panic!("{}: {e}", from.display()));
    }
    dir
}

#[test]
fn check_lists_files_that_would_change_and_writes_nothing() {
    let dir = scratch("check", &["format/basic.mo"]);
    let before = std::fs::read(dir.join("basic.mo")).unwrap();
    let output = causa(&dir, &["fmt", "--check", "basic.mo"]);
    assert_eq!(code(&output), 1);
    assert_eq!(String::from_utf8_lossy(&output.stdout), "basic.mo\n");
    assert_eq!(std::fs::read(dir.join("basic.mo")).unwrap(), before);
}

#[test]
fn fmt_writes_in_place_and_then_check_passes() {
    let dir = scratch("write", &["format/basic.mo", "format/comments.mo"]);
    let output = causa(&dir, &["fmt", "basic.mo", "comments.mo"]);
    assert_eq!(
        code(&output),
        0,
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(output.stdout.is_empty());
    let text = std::fs::read_to_string(dir.join("basic.mo")).unwrap();
    assert_eq!(
        text,
        causa_ide::format(&text).unwrap(),
        "written text is formatted"
    );
    let output = causa(&dir, &["fmt", "--check", "basic.mo", "comments.mo"]);
    assert_eq!(code(&output), 0);
    assert!(output.stdout.is_empty());
}

#[test]
fn files_with_syntax_errors_or_bad_encoding_are_left_alone() {
    let dir = scratch("broken", &["cli/syntax-error.mo", "cli/not-utf8.mo"]);
    let before = std::fs::read(dir.join("syntax-error.mo")).unwrap();
    let latin1 = std::fs::read(dir.join("not-utf8.mo")).unwrap();
    let output = causa(&dir, &["fmt", "syntax-error.mo", "not-utf8.mo"]);
    assert_eq!(code(&output), 1);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("error[EP002]"), "{stderr}");
    assert!(stderr.contains("error[EP005]"), "{stderr}");
    assert!(stderr.contains("`syntax-error.mo` has syntax errors; not formatted"));
    assert_eq!(std::fs::read(dir.join("syntax-error.mo")).unwrap(), before);
    assert_eq!(std::fs::read(dir.join("not-utf8.mo")).unwrap(), latin1);
}

#[test]
fn a_missing_file_or_no_file_is_a_usage_error() {
    let dir = scratch("missing", &[]);
    assert_eq!(code(&causa(&dir, &["fmt", "missing.mo"])), 2);
    assert_eq!(code(&causa(&dir, &["fmt"])), 2);
}

/// The AST as JSON with every `span` field removed.
fn ast_without_spans(host: &mut AnalysisHost, path: &Path, text: &str) -> serde_json::Value {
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
    let mut change = Change::new();
    change.set_file_text(path, text);
    host.apply_change(change);
    let file = host.db().try_file_id(path).expect("the text was set");
    let analysis = host.analysis().file(file);
    assert!(
        analysis.diagnostics.iter().all(|d| !d.is_error()),
        "{}: {:?}",
        path.display(),
        analysis.diagnostics
    );
    let mut v = serde_json::to_value(&analysis.ast).expect("the AST serialises");
    strip(&mut v);
    v
}

/// Formats each file and compares the ASTs; returns the files that differ.
fn meaning_changes(files: &[PathBuf]) -> Vec<String> {
    let mut host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
    let mut failures = Vec::new();
    for path in files {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let Ok(formatted) = causa_ide::format(&text) else {
            failures.push(format!("{}: refused", path.display()));
            continue;
        };
        let before = ast_without_spans(&mut host, Path::new("/scratch/before.mo"), &text);
        let after = ast_without_spans(&mut host, Path::new("/scratch/after.mo"), &formatted);
        if before != after {
            failures.push(format!("{}: the AST changed", path.display()));
        }
    }
    failures
}

#[test]
fn formatting_the_fixtures_keeps_their_ast() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_root().join("test-fixtures/format"))
        .expect("fixtures")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "mo"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    let failures = meaning_changes(&files);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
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
fn formatting_the_msl_keeps_every_ast() {
    let Some(root) = std::env::var_os("CAUSA_MSL").map(PathBuf::from) else {
        eprintln!("skipped: set CAUSA_MSL to an MSL 4.1.0 checkout to run the MSL formatter test");
        return;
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
    let failures = meaning_changes(&files);
    eprintln!(
        "{} MSL files formatted: {} keep their AST, {} do not",
        files.len(),
        files.len() - failures.len(),
        failures.len()
    );
    assert!(
        failures.is_empty(),
        "{} files:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
}
