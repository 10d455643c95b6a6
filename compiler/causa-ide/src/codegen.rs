//! Code generation in the session: flatten (through [`Flattener`]) →
//! `causa_dae::build_dae` → `causa_codegen` with the templates embedded in
//! the binary (`templates/<target>/`).
//!
//! Invariant: phases never call each other; this module chains them. It
//! returns the files as text: writing them is the caller's business.

use crate::flatten::Flattener;
use crate::host::AnalysisHost;
use causa_base::{Diagnostic, FileId};
pub use causa_codegen::{OutputFile, TargetSet};

/// A target's name and one-line description, for `causa codegen --list`.
pub fn targets() -> Vec<(String, String)> {
    TargetSet::builtin()
        .targets()
        .iter()
        .map(|t| (t.name.clone(), t.description.clone()))
        .collect()
}

/// The outcome of [`codegen`]: the files when it succeeded, and every
/// diagnostic of every phase that ran.
#[derive(Default)]
pub struct CodegenRun {
    pub files: Option<Vec<OutputFile>>,
    pub diagnostics: Vec<Diagnostic>,
}

/// Flattens `model`, builds its DAE and renders `target`. `file` is a
/// standalone file already added to `flattener`. `None` for an unknown
/// target name (a usage error, not a model error).
pub fn codegen(
    host: &mut AnalysisHost,
    flattener: &mut Flattener,
    file: Option<FileId>,
    model: &str,
    target: &str,
) -> Option<CodegenRun> {
    let set = TargetSet::builtin();
    let spec = set.try_target(target)?;
    let mut run = CodegenRun::default();
    if let Some(file) = file {
        let analysis = host.analysis().file(file);
        run.diagnostics.extend(analysis.diagnostics.iter().cloned());
        if analysis.diagnostics.iter().any(Diagnostic::is_error) {
            return Some(run);
        }
    }
    let flat = flattener.flatten(host, model);
    run.diagnostics.extend(flat.diagnostics.iter().cloned());
    let Some(flat_model) = flat.model.as_ref().filter(|_| !flat.has_errors()) else {
        return Some(run);
    };
    let (dae, diagnostics) = causa_dae::build_dae(flat_model, &causa_dae::Config::default());
    run.diagnostics.extend(diagnostics);
    let Some(dae) = dae.filter(|_| !run.diagnostics.iter().any(Diagnostic::is_error)) else {
        return Some(run);
    };
    match set.generate(spec, &dae, Some(flat_model)) {
        Ok(files) => run.files = Some(files),
        Err(diagnostics) => run.diagnostics.extend(diagnostics),
    }
    Some(run)
}
