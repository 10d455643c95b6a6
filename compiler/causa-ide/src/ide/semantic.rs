//! Semantic diagnostics for an editor buffer: the models of a file are
//! flattened (through [`Flattener`], which caches each model until a file
//! it read changes) and their diagnostics (unknown names, type errors, the
//! balanced-model check) are returned per model.
//!
//! Which classes are checked: the non-partial `model`, `block` and `class`
//! definitions of the file, nested ones included, in source order, at most
//! `max` of them. A file with syntax errors is not checked: its AST lacks
//! what the parser could not read, so the flattener would report names as
//! unknown that are only unreadable.

use crate::{AnalysisHost, Flattener};
use causa_base::{Diagnostic, FileId, Span};
use causa_ir::ast;

/// A class of the file that semantic checks flatten.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CheckedModel {
    /// The qualified name the flattener is asked for.
    pub name: String,
    pub name_span: Span,
    pub class_span: Span,
}

/// The models of `file` that semantic checks flatten, with their
/// qualified names (from the file's library place or its `within`
/// clause).
pub fn models_in_file(host: &AnalysisHost, file: FileId) -> Vec<CheckedModel> {
    let analysis = host.analysis().file(file);
    let prefix = match host.db().file(file).place() {
        Some(place) => place
            .class_name()
            .rsplit_once('.')
            .map(|(p, _)| p.to_owned())
            .unwrap_or_default(),
        None => analysis.ast.within_name().unwrap_or_default(),
    };
    let mut out = Vec::new();
    for stored in &analysis.ast.classes {
        collect(&stored.class, &prefix, &mut out);
    }
    out
}

fn collect(class: &ast::ClassDef, prefix: &str, out: &mut Vec<CheckedModel>) {
    let name = if prefix.is_empty() {
        class.name.name.clone()
    } else {
        format!("{prefix}.{}", class.name.name)
    };
    let checked = !class.partial
        && matches!(
            class.kind,
            ast::ClassKind::Model | ast::ClassKind::Block | ast::ClassKind::Class
        )
        && matches!(class.body, ast::ClassBody::Long(_));
    if checked {
        out.push(CheckedModel {
            name: name.clone(),
            name_span: class.name.span,
            class_span: class.span,
        });
    }
    for inner in super::resolve::nested_classes(class) {
        collect(inner, &name, out);
    }
}

/// The diagnostics of flattening one model.
#[derive(Clone, Debug)]
pub struct ModelDiagnostics {
    pub model: CheckedModel,
    pub diagnostics: Vec<Diagnostic>,
}

/// Flattens the models of `file` (at most `max`) and returns their
/// diagnostics; `None` when `cancelled()` turned true, between two models
/// or while one was flattened (asked at each class the flattener loads).
/// Models the flattener cannot find (a `within` clause naming a package
/// that is on no library path) are left out.
pub fn check_file(
    host: &mut AnalysisHost,
    flattener: &mut Flattener,
    file: FileId,
    max: usize,
    cancelled: &dyn Fn() -> bool,
) -> Option<Vec<ModelDiagnostics>> {
    let analysis = host.analysis().file(file);
    if analysis.diagnostics.iter().any(Diagnostic::is_error) {
        return Some(Vec::new());
    }
    if host.db().file(file).place().is_none() {
        flattener.add_standalone(file);
    }
    let mut out = Vec::new();
    let path = host.db().path(file).to_owned();
    for model in models_in_file(host, file).into_iter().take(max) {
        if cancelled() {
            return None;
        }
        // A file outside the libraries whose `within` names a library
        // package: the name leads to the library's class, not this one.
        if model.name.contains('.')
            && let Some(source) = host.try_locate_class(&model.name)
            && source.file.path != path
        {
            continue;
        }
        // Interrupted inside the flattener too, at its next class load.
        let result = flattener.flatten_interruptible(host, &model.name, cancelled)?;
        if result.model.is_none() && result.diagnostics.iter().all(|d| d.span.is_none()) {
            continue;
        }
        out.push(ModelDiagnostics {
            diagnostics: result.diagnostics.clone(),
            model,
        });
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;
    use causa_base::codes;

    #[test]
    fn models_are_flattened_and_their_errors_reported() {
        let text = "package P\n  model A\n    Real x;\n  equation\n    der(x) = -y;\n  end A;\n  partial model B end B;\n  model C\n    Real u;\n    Real v;\n  equation\n    u = 1;\n  end C;\n  function f end f;\nend P;";
        let (mut host, file, _) = fixture::open(text);
        let names: Vec<String> = models_in_file(&host, file)
            .into_iter()
            .map(|m| m.name)
            .collect();
        assert_eq!(names, ["P.A", "P.C"]);
        let mut flattener = Flattener::new();
        let results = check_file(&mut host, &mut flattener, file, 10, &|| false).expect("ran");
        assert_eq!(results.len(), 2);
        let unknown = &results[0].diagnostics;
        assert!(
            unknown
                .iter()
                .any(|d| d.code == codes::ER001 && d.span.map(|s| &text[s.range()]) == Some("y")),
            "{unknown:?}"
        );
        let balance = &results[1].diagnostics;
        assert!(
            balance.iter().any(|d| d.code == codes::WF001),
            "{balance:?}"
        );
        // Cancelled before the first model.
        assert!(check_file(&mut host, &mut flattener, file, 10, &|| true).is_none());
    }

    #[test]
    fn flattening_is_interrupted_at_a_class_load_and_not_cached() {
        let text = "package P\n  model Base\n    Real x;\n  equation\n    der(x) = -x;\n  end Base;\n  model A\n    extends Base;\n  end A;\nend P;";
        let (mut host, file, _) = fixture::open(text);
        let mut flattener = Flattener::new();
        let asked = std::cell::Cell::new(0);
        // Not cancelled before the first model, but at the flattener's
        // first class load.
        let cancel_inside = || {
            asked.set(asked.get() + 1);
            asked.get() > 1
        };
        assert!(check_file(&mut host, &mut flattener, file, 1, &cancel_inside).is_none());
        assert_eq!(asked.get(), 2, "asked once between models, once inside");
        // Nothing half-done was cached: a full run reports the model clean.
        let results = check_file(&mut host, &mut flattener, file, 10, &|| false).expect("ran");
        assert!(
            results
                .iter()
                .all(|r| !r.diagnostics.iter().any(Diagnostic::is_error)),
            "{results:?}"
        );
    }

    #[test]
    fn files_with_syntax_errors_are_not_flattened() {
        let (mut host, file, _) = fixture::open("model A\n  Real x\nend A;");
        let mut flattener = Flattener::new();
        let results = check_file(&mut host, &mut flattener, file, 10, &|| false).expect("ran");
        assert!(results.is_empty());
    }
}
