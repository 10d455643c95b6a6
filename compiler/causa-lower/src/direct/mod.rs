//! The batch parser: Modelica text straight to the AST, without a
//! tree-sitter tree (issue 2's throughput route).
//!
//! [`parse`] gives exactly the AST that `causa_syntax::parse` followed by
//! [`crate::lower`] gives, when the file is one it reads from start to end
//! without a syntax error and without anything the lowering would report;
//! otherwise `None`, and [`crate::parse_and_lower`] runs tree-sitter and
//! the lowering instead, so every diagnostic and every error recovery is
//! theirs. There are no partial results.
//!
//! `lex.rs` splits the text into tokens, `parse.rs` reads them by recursive
//! descent, one function per production of the grammar.

mod lex;
mod parse;

use causa_base::FileId;
use causa_ir::ast;
use std::cell::RefCell;

thread_local! {
    /// The token buffer, reused from file to file.
    static TOKENS: RefCell<Vec<lex::Token>> = const { RefCell::new(Vec::new()) };
}

/// The AST of `text`, or `None` where the direct parser gives up (see the
/// module doc).
pub fn parse(file: FileId, text: &str) -> Option<ast::StoredDefinition> {
    TOKENS.with(|cell| {
        // A reentrant call (not made today) gets a buffer of its own.
        let mut own = Vec::new();
        let mut borrowed = cell.try_borrow_mut().ok();
        let toks = borrowed.as_deref_mut().unwrap_or(&mut own);
        lex::lex(text, toks).ok()?;
        let result = parse::Parser::new(file, text, toks)
            .stored_definition()
            .ok();
        if toks.capacity() > 1 << 20 {
            // Do not keep a huge file's buffer for the rest of the thread.
            *toks = Vec::new();
        }
        result
    })
}
