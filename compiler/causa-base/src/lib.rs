//! Causa's foundation types: [`FileId`], [`Span`], [`LineIndex`] and the single
//! [`Diagnostic`] type every phase reports through.
//!
//! Input: nothing. Output: plain data used by every other crate.
//!
//! Invariant: this crate does no IO and knows nothing about Modelica syntax,
//! IR, LSP or tokio.

mod diagnostic;
mod line_index;
mod span;

pub use diagnostic::{Code, Diagnostic, Label, Severity, codes};
pub use line_index::{LineCol, LineIndex};
pub use span::{FileId, Span};
