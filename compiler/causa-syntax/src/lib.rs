//! STUB — being written by the lead. API contract:
use causa_base::{Diagnostic, FileId};

/// One parsed file: the tree-sitter tree plus syntax diagnostics.
pub struct Parse {
    pub file: FileId,
    pub diagnostics: Vec<Diagnostic>,
}

/// Parse a Modelica text. Never fails, never panics.
pub fn parse(file: FileId, _text: &str) -> Parse {
    Parse { file, diagnostics: Vec::new() }
}
