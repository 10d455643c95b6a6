//! Fixture tests for flattening: every `test-fixtures/flatten/*.mo` is
//! loaded as a standalone file and its last class is flattened. Its
//! diagnostics must match the inline expectations (`// error[ER001]` on the
//! line where the error is reported); the diagnostics and the Base Modelica
//! text are snapshotted. New fixtures need no Rust code.
#![allow(clippy::disallowed_methods, reason = "tests read fixtures from disk")]

use causa_base::LineIndex;
use causa_ide::{AnalysisHost, Change, Flattener, FsLoader, LibraryRoots};
use std::collections::BTreeSet;
use std::fmt::Write;
use std::sync::Arc;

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
fn flatten_fixtures() {
    insta::glob!("../../../test-fixtures", "flatten/*.mo", |path| {
        let text = std::fs::read_to_string(path).expect("fixture is readable");
        let mut host = AnalysisHost::new(Arc::new(FsLoader), LibraryRoots::new());
        let name = "fixture.mo";
        let mut change = Change::new();
        change.set_file_text(name, text.as_str());
        host.apply_change(change);
        let file = host.load_file(name.as_ref()).expect("overlay");
        let model = host
            .analysis()
            .file(file)
            .ast
            .class_names()
            .last()
            .expect("a class")
            .to_owned();
        let mut flattener = Flattener::new();
        flattener.add_standalone(file);
        let result = flattener.flatten(&mut host, &model);
        let index = LineIndex::new(&text);
        let mut actual = BTreeSet::new();
        let mut rendered = String::new();
        for d in &result.diagnostics {
            let pos = d
                .span
                .filter(|s| s.file == file)
                .map(|s| index.line_col(s.start as usize));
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
        }
        assert_eq!(
            actual,
            expectations(&text),
            "{}: diagnostics (left) differ from inline expectations (right)\n{rendered}",
            path.display()
        );
        if let Some(m) = &result.model {
            let flat = m.to_string();
            if !result.has_errors() {
                assert!(
                    causa_ide::coverage::reparses_cleanly(&flat).is_ok(),
                    "the flat output must parse again:\n{flat}"
                );
            }
            rendered.push_str(&flat);
        }
        insta::assert_snapshot!(rendered);
    });
}
