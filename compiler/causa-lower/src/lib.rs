//! STUB — being written by the lead. API contract:
use causa_base::Diagnostic;
use causa_ir::ast;
use causa_syntax::Parse;

/// Lower a parsed file into the AST. Never fails; returns lowering diagnostics
/// (the parse diagnostics stay in `parse.diagnostics`).
pub fn lower(_parse: &Parse, _text: &str) -> (ast::StoredDefinition, Vec<Diagnostic>) {
    (ast::StoredDefinition::default(), Vec::new())
}
