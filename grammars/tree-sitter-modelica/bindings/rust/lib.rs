//! The Modelica 3.6 grammar for [tree-sitter](https://tree-sitter.github.io/),
//! written from the Modelica Language Specification 3.6, Appendix A.
//!
//! ```
//! let mut parser = tree_sitter::Parser::new();
//! parser.set_language(&tree_sitter_modelica::LANGUAGE.into()).unwrap();
//! let tree = parser.parse("model M Real x; equation der(x) = -x; end M;", None).unwrap();
//! assert!(!tree.root_node().has_error());
//! ```

use tree_sitter_language::LanguageFn;

unsafe extern "C" {
    fn tree_sitter_modelica() -> *const ();
}

/// The tree-sitter [`LanguageFn`] for Modelica.
pub const LANGUAGE: LanguageFn = unsafe { LanguageFn::from_raw(tree_sitter_modelica) };

/// The content of the generated `node-types.json`.
pub const NODE_TYPES: &str = include_str!("../../src/node-types.json");

/// Syntax highlighting query (neovim, helix, `tree-sitter highlight`).
pub const HIGHLIGHTS_QUERY: &str = include_str!("../../queries/highlights.scm");
/// Local scopes, definitions and references.
pub const LOCALS_QUERY: &str = include_str!("../../queries/locals.scm");
/// Foldable regions.
pub const FOLDS_QUERY: &str = include_str!("../../queries/folds.scm");
/// Indentation (nvim-treesitter / helix conventions).
pub const INDENTS_QUERY: &str = include_str!("../../queries/indents.scm");

#[cfg(test)]
mod tests {
    #[test]
    fn loads_the_grammar_and_its_queries() {
        let language: tree_sitter::Language = super::LANGUAGE.into();
        let mut parser = tree_sitter::Parser::new();
        parser.set_language(&language).expect("ABI compatible");
        for (name, q) in [
            ("highlights", super::HIGHLIGHTS_QUERY),
            ("locals", super::LOCALS_QUERY),
            ("folds", super::FOLDS_QUERY),
            ("indents", super::INDENTS_QUERY),
        ] {
            if let Err(e) = tree_sitter::Query::new(&language, q) {
                panic!("{name}.scm does not compile: {e}");
            }
        }
    }
}
