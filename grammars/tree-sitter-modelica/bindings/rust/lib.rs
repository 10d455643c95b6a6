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
    fn tree_sitter_modelica_dense_build() -> *const ();
}

/// The language with every parse state as a dense row (`dense.c`), made on
/// the first call; the generated one if that copy cannot be made.
unsafe extern "C" fn tree_sitter_modelica_dense() -> *const () {
    static DENSE: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let dense = *DENSE.get_or_init(|| {
        // SAFETY: builds a copy of the static generated language; it reads
        // only that language's tables and is called once.
        let built = unsafe { tree_sitter_modelica_dense_build() };
        if built.is_null() {
            // SAFETY: the generated language is a static.
            unsafe { tree_sitter_modelica() as usize }
        } else {
            built as usize
        }
    });
    dense as *const ()
}

/// The tree-sitter [`LanguageFn`] for Modelica: the generated states,
/// symbols and actions with a dense parse table (one load per table lookup;
/// see `dense.c`).
pub const LANGUAGE: LanguageFn = unsafe { LanguageFn::from_raw(tree_sitter_modelica_dense) };

/// The language exactly as generated (the compact parse table). It parses
/// the same trees as [`LANGUAGE`], more slowly; its lookahead iterator
/// visits a state's symbols in the generated tables' order, which
/// [`LANGUAGE`]'s visits in symbol id order.
pub const GENERATED_LANGUAGE: LanguageFn = unsafe { LanguageFn::from_raw(tree_sitter_modelica) };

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
    /// The dense copy has the generated language's table: for every state
    /// and symbol the same successor (shift target or goto) and, per state,
    /// the same set of valid symbols with the same actions.
    #[test]
    fn the_dense_table_is_the_generated_one() {
        let dense: tree_sitter::Language = super::LANGUAGE.into();
        let generated: tree_sitter::Language = super::GENERATED_LANGUAGE.into();
        assert_eq!(dense.parse_state_count(), generated.parse_state_count());
        assert_eq!(dense.node_kind_count(), generated.node_kind_count());
        let symbols = generated.node_kind_count() as u16;
        for state in 0..generated.parse_state_count() as u16 {
            for symbol in 0..symbols {
                assert_eq!(
                    dense.next_state(state, symbol),
                    generated.next_state(state, symbol),
                    "state {state}, symbol {symbol}"
                );
            }
            let valid = |l: &tree_sitter::Language| {
                let mut v: Vec<u16> = l.lookahead_iterator(state).into_iter().flatten().collect();
                v.sort_unstable();
                v
            };
            assert_eq!(valid(&dense), valid(&generated), "state {state}");
        }
    }

    /// Every query finds the same captures with either language (a query
    /// is analysed against the parse table when it is compiled).
    #[test]
    fn the_queries_capture_the_same_nodes_with_both_languages() {
        use tree_sitter::StreamingIterator;
        let texts = [
            include_str!("../../test/highlight/classes.mo"),
            include_str!("../../test/highlight/components.mo"),
            include_str!("../../test/highlight/equations.mo"),
            include_str!("../../test/highlight/functions.mo"),
        ];
        let captures = |l: tree_sitter::Language, query: &str, text: &str| {
            let mut parser = tree_sitter::Parser::new();
            parser.set_language(&l).expect("ABI compatible");
            let tree = parser.parse(text, None).expect("a tree");
            let query = tree_sitter::Query::new(&l, query).expect("the query compiles");
            let mut cursor = tree_sitter::QueryCursor::new();
            let mut out = Vec::new();
            let mut matches = cursor.matches(&query, tree.root_node(), text.as_bytes());
            while let Some(m) = matches.next() {
                for c in m.captures() {
                    out.push((m.pattern_index, c.index, c.node.byte_range()));
                }
            }
            out
        };
        for query in [
            super::HIGHLIGHTS_QUERY,
            super::LOCALS_QUERY,
            super::FOLDS_QUERY,
            super::INDENTS_QUERY,
        ] {
            for text in texts {
                let dense = captures(super::LANGUAGE.into(), query, text);
                assert!(!dense.is_empty());
                assert_eq!(
                    dense,
                    captures(super::GENERATED_LANGUAGE.into(), query, text)
                );
            }
        }
    }

    #[test]
    fn both_languages_parse_the_same_tree() {
        let text = "within A; model M \"d\" parameter Real k(start = 1) = 2 annotation(x = {1, -2});\n\
                    Real x[2]; equation for i in 1:2 loop der(x[i]) = -k*x[i] + (if time > 1 then 1 else 0); \
                    end for; annotation(Documentation(info = \"<html></html>\")); end M;";
        let tree = |l: tree_sitter::Language| {
            let mut parser = tree_sitter::Parser::new();
            parser.set_language(&l).expect("ABI compatible");
            parser
                .parse(text, None)
                .expect("a tree")
                .root_node()
                .to_sexp()
        };
        let dense = tree(super::LANGUAGE.into());
        assert!(!dense.contains("ERROR"), "{dense}");
        assert_eq!(dense, tree(super::GENERATED_LANGUAGE.into()));
    }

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
