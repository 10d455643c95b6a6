//! Editor features over syntax, the AST and library lookup. The server
//! converts these results to LSP; nothing here knows the protocol, and all
//! positions are UTF-8 byte offsets into the file's text.
//!
//! Name lookup for hover, definition, completion and signature help is the
//! modest scope resolver in [`resolve`]: enclosing classes, local
//! components, imports, `extends` (a few levels), the `within` package and
//! the library top-level names (MLS 5.3, simplified). FIXME: the flattener's
//! semantic lookup (modifiers, redeclarations, full inheritance) replaces
//! it once `causa-flatten` has it.

pub mod actions;
pub mod builtins;
pub mod completion;
pub mod folding;
pub mod highlight;
pub mod hover;
pub mod imports;
pub mod links;
pub mod references;
pub mod resolve;
pub mod semantic;
pub mod signature;
pub mod symbols;

#[cfg(test)]
pub(crate) mod fixture;

use causa_base::{FileId, Span};

/// A place to jump to: the whole declaration and the name inside it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NavigationTarget {
    pub file: FileId,
    pub full_span: Span,
    pub focus_span: Span,
    pub name: String,
}
