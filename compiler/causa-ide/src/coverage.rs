//! The MSL coverage benchmark: which example models pass which phase.
//!
//! The example set is every non-partial model or block under
//! `Modelica.*.Examples.*` that has no unbound top-level input, inherited
//! inputs included (e.g. the `u` of an `extends Interfaces.SISO`). Each is run
//! through the phases in order (`parse`, then `flatten`); a model counts
//! for a phase only if it passed every phase before it, so the shares are
//! non-increasing from left to right. Later phases add columns.

use crate::flatten::Flattener;
use crate::host::AnalysisHost;
use causa_base::Diagnostic;
use causa_ir::ast;
use std::time::Instant;

/// The phases of the table, in order.
pub const PHASES: &[&str] = &["parse", "flatten"];

/// One example model's outcome.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ModelOutcome {
    pub name: String,
    pub library: String,
    /// How many of [`PHASES`] it passed, in order.
    pub passed: usize,
    /// Whether the flat output parses again with zero diagnostics.
    pub reparse: bool,
    pub flatten_seconds: f64,
    /// The first error of the first failing phase.
    pub error: Option<OutcomeError>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct OutcomeError {
    pub phase: String,
    pub code: String,
    pub message: String,
}

/// The library column of the table: `Blocks`, `Electrical.Analog`, ...
pub fn library_of(model: &str) -> String {
    let parts: Vec<&str> = model.split('.').collect();
    match parts.get(1) {
        Some(&two @ ("Electrical" | "Mechanics" | "Magnetic" | "Thermal" | "Fluid"))
            if parts.get(2).is_some_and(|p| *p != "Examples") =>
        {
            format!("{two}.{}", parts[2])
        }
        Some(two) => (*two).to_owned(),
        None => model.to_owned(),
    }
}

/// The example models of the library `top` (e.g. `Modelica`), sorted.
pub fn example_models(host: &mut AnalysisHost, top: &str) -> Vec<String> {
    let Some(package) = host.roots().try_find_top_level(host.loader(), top) else {
        return Vec::new();
    };
    let listing = host.list_library(&package);
    let mut out = Vec::new();
    for file in &listing.files {
        let Ok(id) = host.load_library_file(file) else {
            continue;
        };
        let analysis = host.analysis().file(id);
        let within = analysis.ast.within_name().unwrap_or_default();
        for c in &analysis.ast.classes {
            let q = if within.is_empty() {
                c.class.name.name.clone()
            } else {
                format!("{within}.{}", c.class.name.name)
            };
            collect_examples(&c.class, &q, &mut out);
        }
    }
    out.sort();
    out.dedup();
    // Inherited inputs: ask the flattener for the members of each candidate.
    let mut flattener = Flattener::new();
    out.retain(|name| {
        flattener
            .unbound_inputs(host, name)
            .is_none_or(|inputs| inputs.is_empty())
    });
    out
}

fn collect_examples(def: &ast::ClassDef, qname: &str, out: &mut Vec<String>) {
    let in_examples = qname.split('.').rev().skip(1).any(|p| p == "Examples");
    if in_examples
        && !def.partial
        && matches!(def.kind, ast::ClassKind::Model | ast::ClassKind::Block)
        && !has_unbound_inputs(def)
    {
        out.push(qname.to_owned());
    }
    let ast::ClassBody::Long(l) = &def.body else {
        return;
    };
    let sections = l.composition.sections.iter().filter_map(|s| match s {
        ast::Section::Public { elements, .. } | ast::Section::Protected { elements, .. } => {
            Some(elements)
        }
        _ => None,
    });
    for element in std::iter::once(&l.composition.elements)
        .chain(sections)
        .flatten()
    {
        if let ast::Element::Class(c) = element {
            collect_examples(&c.class, &format!("{qname}.{}", c.class.name.name), out);
        }
    }
}

/// Top-level inputs declared in the class itself without a binding (a
/// cheap first filter; inherited inputs are checked by the flattener).
fn has_unbound_inputs(def: &ast::ClassDef) -> bool {
    let ast::ClassBody::Long(l) = &def.body else {
        return false;
    };
    let public = l.composition.sections.iter().filter_map(|s| match s {
        ast::Section::Public { elements, .. } => Some(elements),
        _ => None,
    });
    std::iter::once(&l.composition.elements)
        .chain(public)
        .flatten()
        .any(|e| match e {
            ast::Element::Component(c) => {
                let input = c.clause.prefix.causality == Some(ast::Causality::Input)
                    || c.clause
                        .type_name
                        .parts
                        .last()
                        .is_some_and(|p| p.name.ends_with("Input"));
                input
                    && c.clause
                        .components
                        .iter()
                        .any(|d| d.modification.as_ref().is_none_or(|m| m.value.is_none()))
            }
            _ => false,
        })
}

/// Whether Base Modelica text parses and lowers with no diagnostics.
pub fn reparses_cleanly(text: &str) -> Result<(), Vec<Diagnostic>> {
    let parse = causa_syntax::parse(causa_base::FileId(u32::MAX), text);
    let (_, lowered) = causa_lower::lower(&parse, text);
    let mut all: Vec<Diagnostic> = parse.diagnostics.clone();
    all.extend(lowered);
    if all.is_empty() { Ok(()) } else { Err(all) }
}

/// Runs one example through the phases.
pub fn run_model(host: &mut AnalysisHost, flattener: &mut Flattener, name: &str) -> ModelOutcome {
    let library = library_of(name);
    let mut outcome = ModelOutcome {
        name: name.to_owned(),
        library,
        passed: 0,
        reparse: false,
        flatten_seconds: 0.0,
        error: None,
    };
    // parse: the files that store the class and its packages.
    if let Some(report) = host.check_class(name) {
        let first = report.diagnostics().find(|d| d.is_error()).cloned();
        if let Some(d) =
            first.or_else(|| report.load_errors.first().map(|e| (*e.diagnostic).clone()))
        {
            outcome.error = Some(OutcomeError {
                phase: "parse".into(),
                code: d.code.to_string(),
                message: d.message,
            });
            return outcome;
        }
    } else {
        outcome.error = Some(OutcomeError {
            phase: "parse".into(),
            code: "ER004".into(),
            message: format!("cannot locate `{name}`"),
        });
        return outcome;
    }
    outcome.passed = 1;
    let start = Instant::now();
    let result = flattener.flatten(host, name);
    outcome.flatten_seconds = start.elapsed().as_secs_f64();
    if let Some(d) = result.diagnostics.iter().find(|d| d.is_error()) {
        outcome.error = Some(OutcomeError {
            phase: "flatten".into(),
            code: d.code.to_string(),
            message: d.message.clone(),
        });
        return outcome;
    }
    let Some(model) = &result.model else {
        return outcome;
    };
    outcome.passed = 2;
    outcome.reparse = reparses_cleanly(&model.to_string()).is_ok();
    outcome
}
