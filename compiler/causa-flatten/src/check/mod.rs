//! Semantic checks the MLS requires beyond what instantiation needs.
//!
//! Each check reports a diagnostic with the span of the offending
//! construct and the MLS section it enforces. The checks run on what the
//! flattening actually uses: a class definition is checked once, when it
//! is first instantiated, used as a package or called as a function, so a
//! library class that no model uses is never reported.
//!
//! - `builtins.rs`: argument types, variabilities and values of builtin
//!   operators (MLS 3.7, 10.3.1, 15.2, 15.3).
//! - `classes.rs`: specialized-class rules (MLS 4.6), reserved and
//!   duplicate names (MLS 4.2, 4.8), enumeration literals (MLS 4.8.5),
//!   the kind of base classes (MLS 7.1.3) and function restrictions
//!   (MLS 12.2).
//! - `equations.rs`: `for` ranges, branch counts of if-equations with
//!   time-varying conditions, multi-output calls, cyclic bindings
//!   (MLS 8.3.1, 8.3.2, 8.3.4, 11.2.1.1, 11.2.2, 4.4.3).
//! - `prefixes.rs`: type prefixes of components (MLS 4.4.2.2), final and
//!   duplicate modifiers (MLS 7.2.6).
//! - `connections.rs`: variability, causality and values of connected
//!   variables, one signal source per connection set (MLS 9.3).
//! - `connectors.rs`: the balance of connector classes (MLS 9.3.1).
//! - `sections.rs`: where equations and statements may be written
//!   (MLS 8.3.5, 8.3.6, 8.6, 9.4, 11.2, 12.2).
//! - `subtype.rs`: redeclarations and `inner` elements are subtypes of
//!   the constraining or `outer` type (MLS 6.4, 7.3.2, 5.4).
//! - `types.rs`: operand shapes and types, Boolean conditions, binding
//!   types (MLS 6.7, 8.3.4, 10.6).
//! - `variability.rs`: the variability of expressions and of bindings
//!   (MLS 3.8, 4.4.4).

mod builtins;
mod classes;
mod connections;
mod connectors;
mod equations;
mod prefixes;
mod sections;
mod subtype;
mod types;
pub(crate) mod variability;

use causa_base::Span;
use causa_ir::ast;
use std::collections::HashSet;

/// Which class definitions have been checked, by address (the AST lives
/// as long as the flattening).
#[derive(Default)]
pub(crate) struct Checked<'a> {
    defs: HashSet<(usize, u8)>,
    bases: HashSet<(usize, u32)>,
    sections: HashSet<usize>,
    /// Subtype tests queued until the class tree is complete, and the
    /// pairs of type sources already queued (`subtype.rs`).
    pending: Vec<subtype::SubtypeCheck<'a>>,
    subtype_pairs: HashSet<(usize, usize)>,
    /// Connected causal variables (`connections.rs`).
    signal_links: Vec<(connections::End, connections::End, Span)>,
    /// Checks keyed by a definition, a span and which check it is.
    tagged: HashSet<(usize, u32, Tag)>,
}

/// Which check a [`Checked::first_tagged`] key belongs to.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Tag {
    ImportTwice,
    ImportUnqualified,
    ImportPackage,
    ImportElement,
    EnclosingComponent,
    ReplaceableBase,
    ClassExtension,
    DuplicateInherited,
}

impl Checked<'_> {
    /// True the first time `def` is seen as a class of kind `kind`.
    pub(crate) fn first(&mut self, def: &ast::ClassDef, kind: ast::ClassKind) -> bool {
        self.defs
            .insert((std::ptr::from_ref(def) as usize, kind as u8))
    }

    /// True the first time `section` is seen.
    pub(crate) fn first_section(&mut self, section: &ast::Section) -> bool {
        self.sections.insert(std::ptr::from_ref(section) as usize)
    }

    /// True the first time check `tag` meets `span` of `def`.
    pub(crate) fn first_tagged(&mut self, def: &ast::ClassDef, span: Span, tag: Tag) -> bool {
        self.tagged
            .insert((std::ptr::from_ref(def) as usize, span.start, tag))
    }

    /// True the first time the base class written at `span` of `def` is
    /// seen.
    pub(crate) fn first_base(&mut self, def: &ast::ClassDef, span: Span) -> bool {
        self.bases
            .insert((std::ptr::from_ref(def) as usize, span.start))
    }
}

/// The names of the predefined types, which no element may be given
/// (MLS 4.8).
pub(crate) const RESERVED: &[&str] = &["Real", "Integer", "Boolean", "String"];
