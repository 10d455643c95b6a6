//! Lowering the Modelica concrete syntax tree into the typed AST.
//!
//! Input: a [`causa_syntax::Parse`] and its text. Output: an
//! [`ast::StoredDefinition`] plus lowering diagnostics (mismatched `end`
//! names, malformed literals, nesting limits). Syntax errors themselves are
//! already in `Parse::diagnostics`. [`parse_and_lower`] is the batch
//! entry from text: the direct parser ([`direct`]) where it reads the file,
//! `causa_syntax::parse` + [`lower`] where it gives up, the same result
//! either way.
//!
//! Invariants:
//! - Lowering never fails and never panics: ERROR nodes and constructs with
//!   missing parts are left out of the tree (they were reported by the
//!   parser), never filled in with invented values.
//! - Every AST node gets the span of the syntax node it came from.
//! - Recursion depth is bounded ([`MAX_DEPTH`]); deeper input is reported as
//!   EP006 instead of overflowing the stack.
//!
//! Later (issue 3) this crate also resolves names and instantiates classes;
//! this module is its syntax-facing entry.

mod cst;
pub mod direct;
mod reuse;
mod shift;

use causa_base::{Diagnostic, FileId, Span, codes};
use causa_ir::ast;
use causa_syntax::Parse;
use cst::{Child, Children, F, K, T};
use reuse::{Cat, Entry, Item, Prev};
pub use reuse::{Previous, Reuse};
use tree_sitter::Node;

/// Deepest nesting of expressions / classes lowered before giving up with
/// EP006. Real models nest a few dozen levels; this bounds stack use.
pub const MAX_DEPTH: u32 = 400;

/// Lower a parsed file into the AST. Returns lowering diagnostics (the parse
/// diagnostics stay in `parse.diagnostics`).
pub fn lower<'t>(parse: &'t Parse, text: &'t str) -> (ast::StoredDefinition, Vec<Diagnostic>) {
    let root = parse.tree.root_node();
    let mut l = Lowerer::new(parse, text, None, false);
    let def = l.stored_definition(root);
    (def, l.diags)
}

/// One file parsed and lowered by [`parse_and_lower`].
#[derive(Debug)]
pub struct Lowered {
    pub ast: ast::StoredDefinition,
    /// The lowering's diagnostics (the syntax ones are in `parse`).
    pub diagnostics: Vec<Diagnostic>,
    /// The tree-sitter parse, when the file went through it: the direct
    /// parser gave up (a syntax error, or something the lowering reports).
    /// `None` means the direct parser read the file, which then has no
    /// diagnostic at all.
    pub parse: Option<Parse>,
}

impl Lowered {
    /// The syntax diagnostics (`causa_syntax::parse`'s).
    pub fn syntax_diagnostics(&self) -> &[Diagnostic] {
        self.parse.as_ref().map_or(&[], |p| &p.diagnostics)
    }
}

/// Parses and lowers a whole file for batch use (a library load, `causa
/// check`): the direct parser ([`direct`]) when it reads the file, else
/// `causa_syntax::parse` and [`lower`]. Either way the AST and the
/// diagnostics are exactly those of `causa_syntax::parse` + [`lower`].
pub fn parse_and_lower(file: FileId, text: &str) -> Lowered {
    if let Some(ast) = direct::parse(file, text) {
        return Lowered {
            ast,
            diagnostics: Vec::new(),
            parse: None,
        };
    }
    let parse = causa_syntax::parse(file, text);
    let (ast, diagnostics) = lower(&parse, text);
    Lowered {
        ast,
        diagnostics,
        parse: Some(parse),
    }
}

/// Like [`lower`], for a file that is edited again and again (an editor
/// buffer): also returns a [`Reuse`] record, and given the `previous`
/// lowering of the same file (its text, AST and record), takes every
/// element, equation and statement the edit left alone from it instead of
/// lowering it again (see `reuse.rs` for when that is the same). The result
/// is exactly what [`lower`] gives.
pub fn lower_incremental<'t>(
    parse: &'t Parse,
    text: &'t str,
    previous: Option<Previous<'_>>,
) -> (ast::StoredDefinition, Vec<Diagnostic>, Reuse) {
    let prev = previous
        .filter(|p| p.ast.span.file == parse.file)
        .and_then(|p| Prev::new(p, text));
    let root = parse.tree.root_node();
    let mut l = Lowerer::new(parse, text, prev, true);
    let def = l.stored_definition(root);
    let reuse = Reuse::finish(
        l.record.take().unwrap_or_default(),
        l.diags.clone(),
        l.too_deep,
        l.reused,
    );
    (def, l.diags, reuse)
}

struct Lowerer<'t, 'p> {
    cursor: tree_sitter::TreeCursor<'t>,
    text: &'t str,
    file: FileId,
    diags: Vec<Diagnostic>,
    depth: u32,
    too_deep: bool,
    /// The deepest `depth` since the item being recorded began.
    max_depth: u32,
    /// Entries for the next incremental lowering, when recording.
    record: Option<Vec<Entry>>,
    prev: Option<Prev<'p>>,
    /// Items taken from `prev`.
    reused: usize,
}

/// An item being recorded: see [`Lowerer::begin`].
struct Mark {
    index: usize,
    depth: u32,
    saved_max: u32,
    diags: u32,
}

/// A node is usable when it is neither an ERROR nor a MISSING placeholder.
fn usable(n: &Node) -> bool {
    !n.is_error() && !n.is_missing()
}

impl<'t, 'p> Lowerer<'t, 'p> {
    fn new(
        parse: &'t Parse,
        text: &'t str,
        prev: Option<Prev<'p>>,
        record: bool,
    ) -> Lowerer<'t, 'p> {
        Lowerer {
            cursor: parse.tree.root_node().walk(),
            text,
            file: parse.file,
            diags: Vec::new(),
            depth: 0,
            too_deep: false,
            max_depth: 0,
            record: record.then(Vec::new),
            prev,
            reused: 0,
        }
    }

    /// Starts recording the item `n` (when recording, and when it has no
    /// error: only error-free items are ever reused).
    fn begin(&mut self, n: Node<'t>, cat: Cat) -> Option<Mark> {
        let record = self.record.as_mut()?;
        if n.has_error() {
            return None;
        }
        let index = record.len();
        record.push(Entry {
            start: n.start_byte() as u32,
            end: n.end_byte() as u32,
            cat,
            kind: n.kind_id(),
            descendants: n.descendant_count() as u32,
            produced: false,
            rel_depth: 0,
            diags: (0, 0),
            end_index: 0,
        });
        let mark = Mark {
            index,
            depth: self.depth,
            saved_max: self.max_depth,
            diags: self.diags.len() as u32,
        };
        self.max_depth = self.depth;
        Some(mark)
    }

    /// Finishes the record that [`Lowerer::begin`] started.
    fn finish(&mut self, mark: Option<Mark>, produced: bool) {
        let (Some(mark), Some(record)) = (mark, self.record.as_mut()) else {
            return;
        };
        let end_index = record.len() as u32;
        let entry = &mut record[mark.index];
        entry.produced = produced;
        entry.rel_depth = self.max_depth - mark.depth;
        entry.diags = (mark.diags, self.diags.len() as u32);
        entry.end_index = end_index;
        self.max_depth = self.max_depth.max(mark.saved_max);
    }

    /// The item `n` taken from the previous lowering, when it may be (see
    /// `reuse.rs`): `Some(None)` when its lowering gave nothing.
    fn reused<T: shift::Shift>(
        &mut self,
        n: Node<'t>,
        cat: Cat,
        pick: fn(Item) -> Option<T>,
    ) -> Option<Option<T>> {
        let prev = self.prev.as_mut()?;
        if n.has_error() {
            return None;
        }
        let start = n.start_byte();
        let (old_start, old_end) = prev.old_range(start, n.end_byte())?;
        let &i = prev.reuse.by_range.get(&(old_start, old_end, cat))?;
        let entry = prev.reuse.entries[i as usize];
        if entry.kind != n.kind_id()
            || entry.descendants as usize != n.descendant_count()
            || self.depth + entry.rel_depth > MAX_DEPTH
        {
            return None;
        }
        let delta = start as i64 - i64::from(old_start);
        let item = if entry.produced {
            Some(reuse::moved(pick(prev.take(&entry)?)?, delta))
        } else {
            None
        };
        let reuse: &'p Reuse = prev.reuse;
        let diag_base = self.diags.len() as u32;
        let (d0, d1) = entry.diags;
        self.diags.extend(
            reuse.diagnostics[d0 as usize..d1 as usize]
                .iter()
                .map(|d| reuse::moved(d.clone(), delta)),
        );
        if let Some(record) = self.record.as_mut() {
            let base = record.len() as u32;
            record.extend(
                reuse.entries[i as usize..entry.end_index as usize]
                    .iter()
                    .map(|e| Entry {
                        start: (i64::from(e.start) + delta) as u32,
                        end: (i64::from(e.end) + delta) as u32,
                        diags: (e.diags.0 - d0 + diag_base, e.diags.1 - d0 + diag_base),
                        end_index: e.end_index - i + base,
                        ..*e
                    }),
            );
        }
        self.max_depth = self.max_depth.max(self.depth + entry.rel_depth);
        self.reused += 1;
        Some(item)
    }

    fn kids(&mut self, n: Node<'t>) -> Children<'t> {
        Children::collect(&mut self.cursor, n)
    }

    fn span(&self, n: Node<'t>) -> Span {
        Span::new(self.file, n.start_byte()..n.end_byte())
    }

    fn text(&self, n: Node<'t>) -> &'t str {
        self.text.get(n.start_byte()..n.end_byte()).unwrap_or("")
    }

    /// Enter one level of recursion; `false` (and one EP006) when too deep.
    fn enter(&mut self, n: Node<'t>) -> bool {
        if self.depth >= MAX_DEPTH {
            if !self.too_deep {
                self.too_deep = true;
                self.diags.push(Diagnostic::error(
                    codes::EP006,
                    format!("nesting deeper than {MAX_DEPTH} levels"),
                    self.span(n),
                ));
            }
            return false;
        }
        self.depth += 1;
        self.max_depth = self.max_depth.max(self.depth);
        true
    }

    fn leave(&mut self) {
        self.depth -= 1;
    }

    // ── Stored definition and classes ────────────────────────────────────

    fn stored_definition(&mut self, root: Node<'t>) -> ast::StoredDefinition {
        let mut within = None;
        let mut classes = Vec::new();
        let mut pending_final = false;
        for c in self.kids(root) {
            let child = c.node;
            match (c.field, c.kind) {
                (Some(F::Within), _) => within = Some(self.within(child)),
                (Some(F::Final), _) => pending_final = true,
                (Some(F::Class), K::ClassDefinition) => {
                    if let Some(class) = self.class_definition(child) {
                        classes.push(ast::StoredClass {
                            is_final: pending_final,
                            class,
                        });
                    }
                    pending_final = false;
                }
                _ => {}
            }
        }
        ast::StoredDefinition {
            within,
            classes,
            span: self.span(root),
        }
    }

    fn within(&mut self, n: Node<'t>) -> ast::Within {
        let name = self
            .kids(n)
            .field(F::Name)
            .and_then(|c| self.name(c, false));
        ast::Within {
            name,
            span: self.span(n),
        }
    }

    fn class_definition(&mut self, n: Node<'t>) -> Option<ast::ClassDef> {
        if !self.enter(n) {
            return None;
        }
        let r = self.class_definition_inner(n);
        self.leave();
        r
    }

    fn class_definition_inner(&mut self, n: Node<'t>) -> Option<ast::ClassDef> {
        let mut encapsulated = false;
        let mut prefixes = None;
        let mut specifier = None;
        for c in self.kids(n) {
            match c.field {
                Some(F::Encapsulated) => encapsulated = true,
                Some(F::Prefixes) => prefixes = Some(c.node),
                Some(F::Specifier) => specifier = Some(c.node),
                _ => {}
            }
        }
        let (partial, purity, kind) = self.class_prefixes(prefixes?)?;
        let spec = specifier?;
        let (name, body) = self.class_specifier(spec)?;
        Some(ast::ClassDef {
            encapsulated,
            partial,
            purity,
            kind,
            name,
            body,
            span: self.span(n),
        })
    }

    fn class_prefixes(
        &mut self,
        n: Node<'t>,
    ) -> Option<(bool, Option<ast::Purity>, ast::ClassKind)> {
        let mut partial = false;
        let mut purity = None;
        let mut operator = false;
        let mut expandable = false;
        let mut kind = None;
        for c in self.kids(n) {
            if !c.usable {
                continue;
            }
            match c.tok {
                T::Partial => partial = true,
                T::Pure => purity = Some(ast::Purity::Pure),
                T::Impure => purity = Some(ast::Purity::Impure),
                T::Operator => operator = true,
                T::Expandable => expandable = true,
                T::Class => kind = Some(ast::ClassKind::Class),
                T::Model => kind = Some(ast::ClassKind::Model),
                T::Record => kind = Some(ast::ClassKind::Record),
                T::Block => kind = Some(ast::ClassKind::Block),
                T::Connector => kind = Some(ast::ClassKind::Connector),
                T::Type => kind = Some(ast::ClassKind::Type),
                T::Package => kind = Some(ast::ClassKind::Package),
                T::Function => kind = Some(ast::ClassKind::Function),
                _ => {}
            }
        }
        let kind = match (kind, operator, expandable) {
            (Some(ast::ClassKind::Record), true, _) => ast::ClassKind::OperatorRecord,
            (Some(ast::ClassKind::Function), true, _) => ast::ClassKind::OperatorFunction,
            (Some(ast::ClassKind::Connector), _, true) => ast::ClassKind::ExpandableConnector,
            (Some(k), _, _) => k,
            (None, true, _) => ast::ClassKind::Operator,
            (None, false, _) => return None,
        };
        Some((partial, purity, kind))
    }

    fn class_specifier(&mut self, n: Node<'t>) -> Option<(ast::Ident, ast::ClassBody)> {
        let kids = self.kids(n);
        let name = self.ident(kids.field(F::Name)?)?;
        let body = match K::of(n) {
            K::LongClassSpecifier | K::ExtendsClassSpecifier => {
                let extends =
                    (K::of(n) == K::ExtendsClassSpecifier).then(|| ast::ExtendsSpecifier {
                        modification: kids
                            .field(F::Modification)
                            .map(|m| self.class_modification(m)),
                    });
                let description = kids
                    .field(F::Description)
                    .map(|d| self.description_string(d))
                    .unwrap_or_default();
                let composition = self.composition(&kids);
                let end_name = kids.field(F::EndName).and_then(|e| self.ident(e));
                // `end` without a name was reported by the parser.
                let end_name = end_name?;
                if end_name.name != name.name {
                    self.diags.push(
                        Diagnostic::error(
                            codes::EP003,
                            format!("`end {}` closes class `{}`", end_name.name, name.name),
                            end_name.span,
                        )
                        .with_label(name.span, "the class is declared here")
                        .with_hint(format!("write `end {};`", name.name)),
                    );
                }
                ast::ClassBody::Long(Box::new(ast::LongClass {
                    extends,
                    description,
                    composition,
                    end_name,
                }))
            }
            K::ShortClassSpecifier => {
                let base_prefix = kids.field_child(F::BasePrefix).map(|p| match p.tok {
                    T::Input => ast::Causality::Input,
                    _ => ast::Causality::Output,
                });
                let base = self.type_specifier(kids.field(F::Type)?)?;
                let subscripts = kids.field(F::Subscripts).map(|s| self.subscripts(s));
                let modification = kids
                    .field(F::Modification)
                    .map(|m| self.class_modification(m));
                ast::ClassBody::Short(Box::new(ast::ShortClass {
                    base_prefix,
                    base,
                    subscripts,
                    modification,
                    description: self.description(&kids),
                }))
            }
            K::EnumerationClassSpecifier => {
                let literals = if kids.field(F::Unspecified).is_some() {
                    None
                } else {
                    Some(
                        kids.fields(F::Literal)
                            .filter_map(|lit| self.enum_literal(lit))
                            .collect(),
                    )
                };
                ast::ClassBody::Enumeration(Box::new(ast::EnumerationClass {
                    literals,
                    description: self.description(&kids),
                }))
            }
            K::DerClassSpecifier => {
                let function = self.type_specifier(kids.field(F::Type)?)?;
                let variables = kids
                    .fields(F::Variable)
                    .filter_map(|v| self.ident(v))
                    .collect();
                ast::ClassBody::Der(Box::new(ast::DerClass {
                    function,
                    variables,
                    description: self.description(&kids),
                }))
            }
            _ => return None,
        };
        Some((name, body))
    }

    fn enum_literal(&mut self, n: Node<'t>) -> Option<ast::EnumLiteral> {
        let kids = self.kids(n);
        Some(ast::EnumLiteral {
            name: self.ident(kids.field(F::Name)?)?,
            description: self.description(&kids),
            span: self.span(n),
        })
    }

    /// The composition: the children of a long class specifier.
    fn composition(&mut self, kids: &Children<'t>) -> ast::Composition {
        let mut comp = ast::Composition {
            elements: Vec::new(),
            sections: Vec::new(),
            external: None,
            annotation: None,
        };
        for c in kids.iter() {
            if !c.usable {
                continue;
            }
            let child = c.node;
            match (c.field, c.kind) {
                (Some(F::External), _) => comp.external = self.external(child),
                (Some(F::Annotation), _) => comp.annotation = self.annotation(child),
                (_, K::PublicSection) => comp.sections.push(ast::Section::Public {
                    elements: self.element_list(child),
                    span: self.span(child),
                }),
                (_, K::ProtectedSection) => comp.sections.push(ast::Section::Protected {
                    elements: self.element_list(child),
                    span: self.span(child),
                }),
                (_, K::EquationSection) => {
                    let kids = self.kids(child);
                    let initial = kids.field(F::Initial).is_some();
                    let equations = self.equations(kids.iter());
                    comp.sections.push(ast::Section::Equation {
                        initial,
                        equations,
                        span: self.span(child),
                    });
                }
                (_, K::AlgorithmSection) => {
                    let kids = self.kids(child);
                    let initial = kids.field(F::Initial).is_some();
                    let statements = self.statements(kids.iter());
                    comp.sections.push(ast::Section::Algorithm {
                        initial,
                        statements,
                        span: self.span(child),
                    });
                }
                (_, k) if k.is_element() => {
                    if let Some(e) = self.element(child) {
                        comp.elements.push(e);
                    }
                }
                _ => {}
            }
        }
        comp
    }

    fn element_list(&mut self, n: Node<'t>) -> Vec<ast::Element> {
        let mut out = Vec::new();
        for c in self.kids(n) {
            if c.usable
                && c.kind.is_element()
                && let Some(e) = self.element(c.node)
            {
                out.push(e);
            }
        }
        out
    }

    fn external(&mut self, n: Node<'t>) -> Option<ast::External> {
        let kids = self.kids(n);
        let language = kids
            .field(F::Language)
            .and_then(|l| self.kids(l).first_of(K::String))
            .map(|s| self.string(s));
        let call = kids.field(F::Call).and_then(|c| {
            let ck = self.kids(c);
            Some(ast::ExternalCall {
                output: ck.field(F::Output).and_then(|o| self.component_ref(o)),
                function: self.ident(ck.field(F::Function)?)?,
                arguments: ck
                    .field(F::Arguments)
                    .map(|a| self.expression_list(a))
                    .unwrap_or_default(),
                span: self.span(c),
            })
        });
        Some(ast::External {
            language,
            call,
            annotation: kids.field(F::Annotation).and_then(|a| self.annotation(a)),
            span: self.span(n),
        })
    }

    // ── Elements ─────────────────────────────────────────────────────────

    fn element(&mut self, n: Node<'t>) -> Option<ast::Element> {
        let pick = |item| match item {
            Item::Element(e) => Some(e),
            _ => None,
        };
        if let Some(reused) = self.reused(n, Cat::Element, pick) {
            return reused;
        }
        let mark = self.begin(n, Cat::Element);
        let r = self.element_inner(n);
        self.finish(mark, r.is_some());
        r
    }

    fn element_inner(&mut self, n: Node<'t>) -> Option<ast::Element> {
        match K::of(n) {
            K::ImportClause => self.import(n).map(ast::Element::Import),
            K::ExtendsClause => self.extends(n).map(ast::Element::Extends),
            K::ClassElement => {
                let kids = self.kids(n);
                let prefixes = element_prefixes(&kids);
                let class = self.class_definition(kids.field(F::Definition)?)?;
                let constraint = self.constraint(&kids);
                Some(ast::Element::Class(ast::ClassElement {
                    prefixes,
                    class: Box::new(class),
                    constraint,
                    span: self.span(n),
                }))
            }
            K::ComponentElement => {
                let kids = self.kids(n);
                let prefixes = element_prefixes(&kids);
                let clause = self.component_clause(kids.field(F::Clause)?)?;
                let constraint = self.constraint(&kids);
                Some(ast::Element::Component(ast::ComponentElement {
                    prefixes,
                    clause,
                    constraint,
                    span: self.span(n),
                }))
            }
            _ => None,
        }
    }

    /// The constraining clause of an element, with the description that
    /// follows it.
    fn constraint(&mut self, kids: &Children<'t>) -> Option<ast::Constraint> {
        let c = kids.field(F::Constraint)?;
        let mut constraint = self.constraining_clause(c)?;
        constraint.description = self.description(kids);
        Some(constraint)
    }

    fn constraining_clause(&mut self, n: Node<'t>) -> Option<ast::Constraint> {
        let kids = self.kids(n);
        Some(ast::Constraint {
            base: self.type_specifier(kids.field(F::Type)?)?,
            modification: kids
                .field(F::Modification)
                .map(|m| self.class_modification(m)),
            description: ast::Description::default(),
            span: self.span(n),
        })
    }

    fn import(&mut self, n: Node<'t>) -> Option<ast::Import> {
        let kids = self.kids(n);
        let description = self.description(&kids);
        let kind = if let Some(alias) = kids.field(F::Alias) {
            ast::ImportKind::Renaming {
                alias: self.ident(alias)?,
                name: self.name(kids.field(F::Name)?, false)?,
            }
        } else {
            let parts: Vec<ast::Ident> = kids
                .fields(F::Part)
                .map(|p| self.ident(p))
                .collect::<Option<_>>()?;
            let first = kids.field(F::Part)?;
            let last = kids.fields(F::Part).last()?;
            let name = ast::Name {
                global: false,
                parts,
                span: Span::new(self.file, first.start_byte()..last.end_byte()),
            };
            if kids.field(F::Wildcard).is_some() {
                ast::ImportKind::Unqualified(name)
            } else if let Some(list) = kids.field(F::Imports) {
                let imports = self
                    .kids(list)
                    .iter()
                    .filter(|c| c.usable && c.kind.is_ident())
                    .filter_map(|c| self.ident(c.node))
                    .collect();
                ast::ImportKind::Multiple { name, imports }
            } else {
                ast::ImportKind::Qualified(name)
            }
        };
        Some(ast::Import {
            kind,
            description,
            span: self.span(n),
        })
    }

    fn extends(&mut self, n: Node<'t>) -> Option<ast::Extends> {
        let kids = self.kids(n);
        Some(ast::Extends {
            base: self.type_specifier(kids.field(F::Type)?)?,
            modification: kids
                .field(F::Modification)
                .map(|m| self.class_modification(m)),
            annotation: kids.field(F::Annotation).and_then(|a| self.annotation(a)),
            span: self.span(n),
        })
    }

    fn component_clause(&mut self, n: Node<'t>) -> Option<ast::ComponentClause> {
        let kids = self.kids(n);
        let prefix = kids.field(F::Prefix).map(type_prefix).unwrap_or_default();
        let type_name = self.type_specifier(kids.field(F::Type)?)?;
        let subscripts = kids.field(F::Subscripts).map(|s| self.subscripts(s));
        let components: Vec<_> = kids
            .fields(F::Component)
            .filter_map(|c| self.component_declaration(c))
            .collect();
        if components.is_empty() {
            return None;
        }
        Some(ast::ComponentClause {
            prefix,
            type_name,
            subscripts,
            components,
            span: self.span(n),
        })
    }

    fn component_declaration(&mut self, n: Node<'t>) -> Option<ast::ComponentDecl> {
        let kids = self.kids(n);
        let decl = kids.field(F::Declaration)?;
        let dk = self.kids(decl);
        let name = self.ident(dk.field(F::Name)?)?;
        let subscripts = dk.field(F::Subscripts).map(|s| self.subscripts(s));
        let modification = dk.field(F::Modification).and_then(|m| self.modification(m));
        let condition = kids
            .field(F::Condition)
            .and_then(|c| self.kids(c).field(F::Condition))
            .and_then(|e| self.expr(e));
        Some(ast::ComponentDecl {
            name,
            subscripts,
            modification,
            condition,
            description: self.description(&kids),
            span: self.span(n),
        })
    }

    // ── Modifications ────────────────────────────────────────────────────

    fn modification(&mut self, n: Node<'t>) -> Option<ast::Modification> {
        let kids = self.kids(n);
        let class_modification = kids
            .field(F::ClassModification)
            .map(|m| self.class_modification(m));
        let value = match kids.field(F::Value) {
            Some(v) => {
                let assign = kids.iter().any(|c| c.tok == T::Assign);
                let value = if K::of(v) == K::Break {
                    ast::ModificationExpr::Break { span: self.span(v) }
                } else {
                    ast::ModificationExpr::Expr(self.expr(v)?)
                };
                Some(ast::ModificationValue { assign, value })
            }
            None => None,
        };
        if class_modification.is_none() && value.is_none() {
            return None;
        }
        Some(ast::Modification {
            class_modification,
            value,
            span: self.span(n),
        })
    }

    fn class_modification(&mut self, n: Node<'t>) -> ast::ClassModification {
        let mut arguments = Vec::new();
        if self.enter(n) {
            for c in self.kids(n) {
                if !c.usable {
                    continue;
                }
                if let Some(a) = self.argument(c.node) {
                    arguments.push(a);
                }
            }
            self.leave();
        }
        ast::ClassModification {
            arguments,
            span: self.span(n),
        }
    }

    fn argument(&mut self, n: Node<'t>) -> Option<ast::Argument> {
        let kids = self.kids(n);
        match K::of(n) {
            K::ElementModification => Some(ast::Argument::Modification(ast::ElementModification {
                each: kids.field(F::Each).is_some(),
                is_final: kids.field(F::Final).is_some(),
                name: self.name(kids.field(F::Name)?, false)?,
                modification: kids
                    .field(F::Modification)
                    .and_then(|m| self.modification(m)),
                description: kids
                    .field(F::Description)
                    .map(|d| self.description_string(d))
                    .unwrap_or_default(),
                span: self.span(n),
            })),
            K::ElementRedeclaration | K::ElementReplaceable => {
                let element = if let Some(c) = kids.field(F::Class) {
                    let prefixes = self.kids(c);
                    let (partial, purity, kind) =
                        self.class_prefixes(prefixes.field(F::Prefixes)?)?;
                    let (name, body) = self.class_specifier(prefixes.field(F::Specifier)?)?;
                    ast::RedeclaredElement::Class(Box::new(ast::ClassDef {
                        encapsulated: false,
                        partial,
                        purity,
                        kind,
                        name,
                        body,
                        span: self.span(c),
                    }))
                } else {
                    let c = kids.field(F::Component)?;
                    ast::RedeclaredElement::Component(self.component_clause1(c)?)
                };
                Some(ast::Argument::Redeclaration(ast::ElementRedeclaration {
                    redeclare: K::of(n) == K::ElementRedeclaration,
                    each: kids.field(F::Each).is_some(),
                    is_final: kids.field(F::Final).is_some(),
                    replaceable: kids.field(F::Replaceable).is_some()
                        || K::of(n) == K::ElementReplaceable,
                    element,
                    constraint: kids
                        .field(F::Constraint)
                        .and_then(|c| self.constraining_clause(c)),
                    span: self.span(n),
                }))
            }
            K::InheritanceModification => {
                if let Some(c) = kids.field(F::Connect) {
                    let ck = self.kids(c);
                    Some(ast::Argument::Break(ast::InheritanceBreak::Connect {
                        from: self.component_ref(ck.field(F::From)?)?,
                        to: self.component_ref(ck.field(F::To)?)?,
                        span: self.span(c),
                    }))
                } else {
                    Some(ast::Argument::Break(ast::InheritanceBreak::Element(
                        self.ident(kids.field(F::Name)?)?,
                    )))
                }
            }
            _ => None,
        }
    }

    /// A component-clause1 (one declaration) as a component clause.
    fn component_clause1(&mut self, n: Node<'t>) -> Option<ast::ComponentClause> {
        let kids = self.kids(n);
        let prefix = kids.field(F::Prefix).map(type_prefix).unwrap_or_default();
        let type_name = self.type_specifier(kids.field(F::Type)?)?;
        let c = kids.field(F::Component)?;
        let ck = self.kids(c);
        let decl = ck.field(F::Declaration)?;
        let dk = self.kids(decl);
        let component = ast::ComponentDecl {
            name: self.ident(dk.field(F::Name)?)?,
            subscripts: dk.field(F::Subscripts).map(|s| self.subscripts(s)),
            modification: dk.field(F::Modification).and_then(|m| self.modification(m)),
            condition: None,
            description: self.description(&ck),
            span: self.span(c),
        };
        Some(ast::ComponentClause {
            prefix,
            type_name,
            subscripts: None,
            components: vec![component],
            span: self.span(n),
        })
    }

    // ── Descriptions ─────────────────────────────────────────────────────

    fn description(&mut self, kids: &Children<'t>) -> ast::Description {
        ast::Description {
            strings: kids
                .field(F::Description)
                .map(|d| self.description_string(d))
                .unwrap_or_default(),
            annotation: kids.field(F::Annotation).and_then(|a| self.annotation(a)),
        }
    }

    fn description_string(&mut self, n: Node<'t>) -> Vec<ast::StringLit> {
        self.kids(n)
            .iter()
            .filter(|c| c.usable && c.kind == K::String)
            .map(|c| self.string(c.node))
            .collect()
    }

    fn annotation(&mut self, n: Node<'t>) -> Option<ast::Annotation> {
        let m = self.kids(n).field(F::Modification)?;
        Some(ast::Annotation {
            modification: self.class_modification(m),
            span: self.span(n),
        })
    }

    // ── Equations ────────────────────────────────────────────────────────

    fn equations(&mut self, nodes: impl Iterator<Item = Child<'t>>) -> Vec<ast::Equation> {
        let mut out = Vec::new();
        for c in nodes {
            if c.usable
                && c.kind.is_equation()
                && let Some(eq) = self.equation(c.node)
            {
                out.push(eq);
            }
        }
        out
    }

    fn equation(&mut self, n: Node<'t>) -> Option<ast::Equation> {
        let pick = |item| match item {
            Item::Equation(e) => Some(e),
            _ => None,
        };
        if let Some(reused) = self.reused(n, Cat::Equation, pick) {
            return reused;
        }
        let mark = self.begin(n, Cat::Equation);
        let r = if self.enter(n) {
            let r = self.equation_inner(n);
            self.leave();
            r
        } else {
            None
        };
        self.finish(mark, r.is_some());
        r
    }

    fn equation_inner(&mut self, n: Node<'t>) -> Option<ast::Equation> {
        let kids = self.kids(n);
        let kind = match K::of(n) {
            K::SimpleEquation => ast::EquationKind::Simple {
                lhs: self.expr(kids.field(F::Left)?)?,
                rhs: self.expr(kids.field(F::Right)?)?,
            },
            K::CallEquation => ast::EquationKind::Call {
                function: self.component_ref(kids.field(F::Function)?)?,
                arguments: self.call_arguments(kids.field(F::Arguments)?)?,
            },
            K::ConnectEquation => ast::EquationKind::Connect {
                from: self.component_ref(kids.field(F::From)?)?,
                to: self.component_ref(kids.field(F::To)?)?,
            },
            K::ForEquation => ast::EquationKind::For {
                indices: self.for_indices(kids.field(F::Indices)?),
                body: self.equations(kids.iter()),
            },
            K::IfEquation => {
                let mut branches = vec![ast::EquationBranch {
                    condition: self.expr(kids.field(F::Condition)?)?,
                    body: self.equations(kids.iter()),
                }];
                for clause in kids.fields(F::Elseif) {
                    let ck = self.kids(clause);
                    branches.push(ast::EquationBranch {
                        condition: self.expr(ck.field(F::Condition)?)?,
                        body: self.equations(ck.iter()),
                    });
                }
                let else_branch = kids.field(F::Else).map(|e| {
                    let ek = self.kids(e);
                    self.equations(ek.iter())
                });
                ast::EquationKind::If {
                    branches,
                    else_branch,
                }
            }
            K::WhenEquation => {
                let mut branches = vec![ast::EquationBranch {
                    condition: self.expr(kids.field(F::Condition)?)?,
                    body: self.equations(kids.iter()),
                }];
                for clause in kids.fields(F::Elsewhen) {
                    let ck = self.kids(clause);
                    branches.push(ast::EquationBranch {
                        condition: self.expr(ck.field(F::Condition)?)?,
                        body: self.equations(ck.iter()),
                    });
                }
                ast::EquationKind::When { branches }
            }
            _ => return None,
        };
        Some(ast::Equation {
            kind,
            description: self.description(&kids),
            span: self.span(n),
        })
    }

    fn statements(&mut self, nodes: impl Iterator<Item = Child<'t>>) -> Vec<ast::Statement> {
        let mut out = Vec::new();
        for c in nodes {
            if c.usable
                && c.kind.is_statement()
                && let Some(s) = self.statement(c.node)
            {
                out.push(s);
            }
        }
        out
    }

    fn statement(&mut self, n: Node<'t>) -> Option<ast::Statement> {
        let pick = |item| match item {
            Item::Statement(s) => Some(s),
            _ => None,
        };
        if let Some(reused) = self.reused(n, Cat::Statement, pick) {
            return reused;
        }
        let mark = self.begin(n, Cat::Statement);
        let r = if self.enter(n) {
            let r = self.statement_inner(n);
            self.leave();
            r
        } else {
            None
        };
        self.finish(mark, r.is_some());
        r
    }

    fn statement_inner(&mut self, n: Node<'t>) -> Option<ast::Statement> {
        let kids = self.kids(n);
        let kind = match K::of(n) {
            K::AssignmentStatement => ast::StatementKind::Assignment {
                target: self.component_ref(kids.field(F::Target)?)?,
                value: self.expr(kids.field(F::Value)?)?,
            },
            K::CallStatement => ast::StatementKind::Call {
                function: self.component_ref(kids.field(F::Function)?)?,
                arguments: self.call_arguments(kids.field(F::Arguments)?)?,
            },
            K::MultiAssignmentStatement => ast::StatementKind::MultiAssignment {
                targets: self.output_list(kids.field(F::Targets)?)?,
                function: self.component_ref(kids.field(F::Function)?)?,
                arguments: self.call_arguments(kids.field(F::Arguments)?)?,
            },
            K::BreakStatement => ast::StatementKind::Break,
            K::ReturnStatement => ast::StatementKind::Return,
            K::ForStatement => ast::StatementKind::For {
                indices: self.for_indices(kids.field(F::Indices)?),
                body: self.statements(kids.iter()),
            },
            K::WhileStatement => ast::StatementKind::While {
                condition: self.expr(kids.field(F::Condition)?)?,
                body: self.statements(kids.iter()),
            },
            K::IfStatement => {
                let mut branches = vec![ast::StatementBranch {
                    condition: self.expr(kids.field(F::Condition)?)?,
                    body: self.statements(kids.iter()),
                }];
                for clause in kids.fields(F::Elseif) {
                    let ck = self.kids(clause);
                    branches.push(ast::StatementBranch {
                        condition: self.expr(ck.field(F::Condition)?)?,
                        body: self.statements(ck.iter()),
                    });
                }
                let else_branch = kids.field(F::Else).map(|e| {
                    let ek = self.kids(e);
                    self.statements(ek.iter())
                });
                ast::StatementKind::If {
                    branches,
                    else_branch,
                }
            }
            K::WhenStatement => {
                let mut branches = vec![ast::StatementBranch {
                    condition: self.expr(kids.field(F::Condition)?)?,
                    body: self.statements(kids.iter()),
                }];
                for clause in kids.fields(F::Elsewhen) {
                    let ck = self.kids(clause);
                    branches.push(ast::StatementBranch {
                        condition: self.expr(ck.field(F::Condition)?)?,
                        body: self.statements(ck.iter()),
                    });
                }
                ast::StatementKind::When { branches }
            }
            _ => return None,
        };
        Some(ast::Statement {
            kind,
            description: self.description(&kids),
            span: self.span(n),
        })
    }

    fn for_indices(&mut self, n: Node<'t>) -> Vec<ast::ForIndex> {
        let mut out = Vec::new();
        for c in self.kids(n) {
            if !c.usable || c.kind != K::ForIndex {
                continue;
            }
            let idx = c.node;
            let ik = self.kids(idx);
            let Some(name) = ik.field(F::Name).and_then(|i| self.ident(i)) else {
                continue;
            };
            let range = match ik.field(F::Range) {
                Some(r) => match self.expr(r) {
                    Some(e) => Some(e),
                    None => continue,
                },
                None => None,
            };
            out.push(ast::ForIndex {
                name,
                range,
                span: self.span(idx),
            });
        }
        out
    }

    // ── Expressions ──────────────────────────────────────────────────────

    fn expr(&mut self, n: Node<'t>) -> Option<ast::Expr> {
        if !usable(&n) || !self.enter(n) {
            return None;
        }
        let r = self.expr_inner(n);
        self.leave();
        r
    }

    fn boxed(&mut self, n: Option<Node<'t>>) -> Option<Box<ast::Expr>> {
        self.expr(n?).map(Box::new)
    }

    fn expr_inner(&mut self, n: Node<'t>) -> Option<ast::Expr> {
        let kind = match K::of(n) {
            K::UnsignedNumber => self.number(n)?,
            K::String => ast::ExprKind::String(self.string(n)),
            K::Boolean => ast::ExprKind::Bool(self.text(n) == "true"),
            K::EndExpression => ast::ExprKind::End,
            K::ComponentReference => ast::ExprKind::Ref(self.component_ref(n)?),
            K::FunctionCall => {
                let kids = self.kids(n);
                let f = kids.field(F::Function)?;
                let function = if K::of(f) == K::BuiltinFunction {
                    ast::CallTarget::Builtin(ast::Ident {
                        name: self.text(f).to_string(),
                        span: self.span(f),
                    })
                } else {
                    ast::CallTarget::Ref(self.component_ref(f)?)
                };
                ast::ExprKind::Call {
                    function,
                    arguments: self.call_arguments(kids.field(F::Arguments)?)?,
                }
            }
            K::OrExpression
            | K::AndExpression
            | K::RelationalExpression
            | K::AdditiveExpression
            | K::MultiplicativeExpression
            | K::PowerExpression => {
                let kids = self.kids(n);
                let op = binary_op(kids.field_child(F::Operator)?.tok)?;
                ast::ExprKind::Binary {
                    op,
                    lhs: self.boxed(kids.field(F::Left))?,
                    rhs: self.boxed(kids.field(F::Right))?,
                }
            }
            K::NotExpression | K::UnaryExpression => {
                let kids = self.kids(n);
                let op = match kids.field_child(F::Operator)?.tok {
                    T::Not => ast::UnaryOp::Not,
                    T::Minus => ast::UnaryOp::Minus,
                    T::Plus => ast::UnaryOp::Plus,
                    T::ElemMinus => ast::UnaryOp::ElemMinus,
                    T::ElemPlus => ast::UnaryOp::ElemPlus,
                    _ => return None,
                };
                ast::ExprKind::Unary {
                    op,
                    operand: self.boxed(kids.field(F::Operand))?,
                }
            }
            K::IfExpression => {
                let kids = self.kids(n);
                let mut branches = vec![(
                    self.expr(kids.field(F::Condition)?)?,
                    self.expr(kids.field(F::Then)?)?,
                )];
                for clause in kids.fields(F::Elseif) {
                    let ck = self.kids(clause);
                    branches.push((
                        self.expr(ck.field(F::Condition)?)?,
                        self.expr(ck.field(F::Then)?)?,
                    ));
                }
                ast::ExprKind::If {
                    branches,
                    else_value: self.boxed(kids.field(F::Else))?,
                }
            }
            K::RangeExpression => {
                let kids = self.kids(n);
                let step = match kids.field(F::Step) {
                    Some(s) => Some(Box::new(self.expr(s)?)),
                    None => None,
                };
                ast::ExprKind::Range {
                    start: self.boxed(kids.field(F::Start))?,
                    step,
                    stop: self.boxed(kids.field(F::Stop))?,
                }
            }
            K::ArrayExpression => {
                let kids = self.kids(n);
                let elements: Option<Vec<_>> =
                    kids.fields(F::Element).map(|e| self.expr(e)).collect();
                ast::ExprKind::Array(elements?)
            }
            K::ArrayComprehension => {
                let kids = self.kids(n);
                ast::ExprKind::Comprehension {
                    element: self.boxed(kids.field(F::Element))?,
                    indices: self.for_indices(kids.field(F::Indices)?),
                }
            }
            K::MatrixExpression => {
                let kids = self.kids(n);
                let rows: Option<Vec<_>> = kids
                    .fields(F::Row)
                    .map(|r| Some(self.expression_list(r)))
                    .collect();
                ast::ExprKind::Matrix(rows?)
            }
            K::ParenthesizedExpression => {
                let kids = self.kids(n);
                let list = self.output_list(kids.field(F::List)?)?;
                let base = match <[_; 1]>::try_from(list) {
                    Ok([Some(single)]) => single,
                    // Not produced by `output_list` (an omitted element
                    // needs a comma), but keep the tree faithful if it were.
                    Ok([None]) => ast::Expr {
                        kind: ast::ExprKind::Tuple(vec![None]),
                        span: self.span(n),
                    },
                    Err(list) => ast::Expr {
                        kind: ast::ExprKind::Tuple(list),
                        span: self.span(kids.field(F::List)?),
                    },
                };
                if let Some(s) = kids.field(F::Subscripts) {
                    ast::ExprKind::Subscripted {
                        base: Box::new(base),
                        subscripts: self.subscripts(s),
                    }
                } else if let Some(m) = kids.field(F::Member) {
                    ast::ExprKind::Member {
                        base: Box::new(base),
                        member: self.ident(m)?,
                    }
                } else {
                    // `(e)`: the grouping is already in the tree's shape;
                    // keep the parenthesized span for the editor.
                    return Some(ast::Expr {
                        kind: base.kind,
                        span: self.span(n),
                    });
                }
            }
            K::FunctionPartialApplication => {
                let kids = self.kids(n);
                let function = self.type_specifier(kids.field(F::Function)?)?;
                let arguments: Option<Vec<_>> = kids
                    .fields(F::Argument)
                    .map(|a| self.named_argument(a))
                    .collect();
                ast::ExprKind::PartialApplication {
                    function,
                    arguments: arguments?,
                }
            }
            _ => return None,
        };
        Some(ast::Expr {
            kind,
            span: self.span(n),
        })
    }

    fn number(&mut self, n: Node<'t>) -> Option<ast::ExprKind> {
        let text = self.text(n);
        let is_integer = text.bytes().all(|b| b.is_ascii_digit());
        if is_integer {
            match text.parse::<u64>() {
                Ok(v) => return Some(ast::ExprKind::Integer(v)),
                Err(_) => {
                    self.diags.push(Diagnostic::error(
                        codes::EP004,
                        "integer literal is too large",
                        self.span(n),
                    ).with_hint("write it as a Real literal, e.g. with a trailing `.0`, if a Real is meant"));
                    return None;
                }
            }
        }
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Some(ast::ExprKind::Real(v)),
            _ => {
                self.diags.push(Diagnostic::error(
                    codes::EP004,
                    "real literal is out of range",
                    self.span(n),
                ));
                None
            }
        }
    }

    fn output_list(&mut self, n: Node<'t>) -> Option<Vec<Option<ast::Expr>>> {
        // Elements are separated by commas; an omitted element is a comma
        // with no expression before it.
        let mut out = Vec::new();
        let mut current: Option<ast::Expr> = None;
        let mut seen_any = false;
        for c in self.kids(n) {
            match (c.field, c.tok) {
                (Some(F::Element), _) => {
                    current = Some(self.expr(c.node)?);
                    seen_any = true;
                }
                (_, T::Comma) => {
                    out.push(current.take());
                    seen_any = true;
                }
                _ => {}
            }
        }
        if seen_any {
            out.push(current);
        }
        Some(out)
    }

    fn expression_list(&mut self, n: Node<'t>) -> Vec<ast::Expr> {
        self.kids(n)
            .iter()
            .filter(|c| c.usable && c.kind != K::Other)
            .filter_map(|c| self.expr(c.node))
            .collect()
    }

    fn call_arguments(&mut self, n: Node<'t>) -> Option<ast::CallArguments> {
        let kids = self.kids(n);
        let mut args = ast::CallArguments {
            span: Some(self.span(n)),
            ..Default::default()
        };
        for a in kids.fields(F::Argument) {
            if K::of(a) == K::NamedArgument {
                args.named.push(self.named_argument(a)?);
            } else {
                args.positional.push(self.expr(a)?);
            }
        }
        if let Some(ix) = kids.field(F::Indices) {
            args.iterators = Some(self.for_indices(ix));
        }
        Some(args)
    }

    fn named_argument(&mut self, n: Node<'t>) -> Option<ast::NamedArgument> {
        let kids = self.kids(n);
        Some(ast::NamedArgument {
            name: self.ident(kids.field(F::Name)?)?,
            value: self.expr(kids.field(F::Value)?)?,
            span: self.span(n),
        })
    }

    fn subscripts(&mut self, n: Node<'t>) -> Vec<ast::Subscript> {
        let mut out = Vec::new();
        for c in self.kids(n) {
            if !c.usable || c.kind == K::Other {
                continue;
            }
            if c.kind == K::Colon {
                out.push(ast::Subscript::Colon {
                    span: self.span(c.node),
                });
            } else if let Some(e) = self.expr(c.node) {
                out.push(ast::Subscript::Expr(e));
            }
        }
        out
    }

    // ── Names and literals ───────────────────────────────────────────────

    fn ident(&mut self, n: Node<'t>) -> Option<ast::Ident> {
        if !usable(&n) || n.start_byte() == n.end_byte() {
            return None;
        }
        if K::of(n) == K::QuotedIdentifier {
            self.check_escapes(n, 1);
        }
        Some(ast::Ident {
            name: self.text(n).to_string(),
            span: self.span(n),
        })
    }

    fn name(&mut self, n: Node<'t>, global: bool) -> Option<ast::Name> {
        if !usable(&n) {
            return None;
        }
        // Most names are one identifier: take it without collecting the
        // children through the cursor.
        if let Some(only) = only_child(n)
            && K::of(only).is_ident()
        {
            return Some(ast::Name {
                global,
                parts: vec![self.ident(only)?],
                span: self.span(n),
            });
        }
        let parts: Vec<ast::Ident> = self
            .kids(n)
            .iter()
            .filter(|c| c.kind.is_ident())
            .map(|c| self.ident(c.node))
            .collect::<Option<_>>()?;
        if parts.is_empty() {
            return None;
        }
        Some(ast::Name {
            global,
            parts,
            span: self.span(n),
        })
    }

    fn type_specifier(&mut self, n: Node<'t>) -> Option<ast::Name> {
        if let Some(only) = only_child(n)
            && K::of(only) == K::Name
        {
            // No leading dot: the one child is the name.
            let mut name = self.name(only, false)?;
            name.span = self.span(n);
            return Some(name);
        }
        let kids = self.kids(n);
        let global = kids.field(F::Global).is_some();
        let mut name = self.name(kids.field(F::Name)?, global)?;
        name.span = self.span(n);
        Some(name)
    }

    fn component_ref(&mut self, n: Node<'t>) -> Option<ast::ComponentRef> {
        if !usable(&n) {
            return None;
        }
        if let Some(only) = only_child(n)
            && K::of(only).is_ident()
        {
            return Some(ast::ComponentRef {
                global: false,
                parts: vec![ast::RefPart {
                    name: self.ident(only)?,
                    subscripts: None,
                }],
                span: self.span(n),
            });
        }
        let mut global = false;
        let mut parts: Vec<ast::RefPart> = Vec::new();
        for c in self.kids(n) {
            if c.field == Some(F::Global) {
                global = true;
            } else if c.kind.is_ident() {
                parts.push(ast::RefPart {
                    name: self.ident(c.node)?,
                    subscripts: None,
                });
            } else if c.kind == K::ArraySubscripts {
                let subs = self.subscripts(c.node);
                parts.last_mut()?.subscripts = Some(subs);
            }
        }
        if parts.is_empty() {
            return None;
        }
        Some(ast::ComponentRef {
            global,
            parts,
            span: self.span(n),
        })
    }

    fn string(&mut self, n: Node<'t>) -> ast::StringLit {
        self.check_escapes(n, 1);
        let text = self.text(n);
        let raw = text
            .get(1..text.len().saturating_sub(1).max(1))
            .unwrap_or("")
            .to_string();
        ast::StringLit {
            raw,
            span: self.span(n),
        }
    }

    /// MLS 2.4.6: the only escapes are `\' \" \? \\ \a \b \f \n \r \t \v`.
    fn check_escapes(&mut self, n: Node<'t>, quote_len: usize) {
        let text = self.text(n);
        if !text.contains('\\') {
            return;
        }
        let bytes = text.as_bytes();
        let mut i = quote_len;
        while i + 1 < bytes.len() {
            if bytes[i] == b'\\' {
                let next = bytes[i + 1];
                if !matches!(
                    next,
                    b'\'' | b'"' | b'?' | b'\\' | b'a' | b'b' | b'f' | b'n' | b'r' | b't' | b'v'
                ) {
                    let start = n.start_byte() + i;
                    let ch_len = text[i + 1..].chars().next().map_or(1, char::len_utf8);
                    self.diags.push(
                        Diagnostic::error(
                            codes::EP004,
                            "unknown escape sequence",
                            Span::new(self.file, start..start + 1 + ch_len),
                        )
                        .with_hint(
                            "valid escapes are \\' \\\" \\? \\\\ \\a \\b \\f \\n \\r \\t \\v",
                        ),
                    );
                }
                i += 2;
            } else {
                i += 1;
            }
        }
    }
}

/// The child of a node with exactly one, found without a cursor walk.
fn only_child(n: Node<'_>) -> Option<Node<'_>> {
    if n.child_count() == 1 {
        n.child(0)
    } else {
        None
    }
}

fn element_prefixes(kids: &Children<'_>) -> ast::ElementPrefixes {
    ast::ElementPrefixes {
        redeclare: kids.field(F::Redeclare).is_some(),
        is_final: kids.field(F::Final).is_some(),
        inner: kids.field(F::Inner).is_some(),
        outer: kids.field(F::Outer).is_some(),
        replaceable: kids.field(F::Replaceable).is_some(),
    }
}

fn type_prefix(n: Node<'_>) -> ast::TypePrefix {
    let mut p = ast::TypePrefix::default();
    for c in Children::new(n) {
        match c.tok {
            T::Flow => p.connector = Some(ast::ConnectorPrefix::Flow),
            T::Stream => p.connector = Some(ast::ConnectorPrefix::Stream),
            T::Discrete => p.variability = Some(ast::Variability::Discrete),
            T::Parameter => p.variability = Some(ast::Variability::Parameter),
            T::Constant => p.variability = Some(ast::Variability::Constant),
            T::Input => p.causality = Some(ast::Causality::Input),
            T::Output => p.causality = Some(ast::Causality::Output),
            _ => {}
        }
    }
    p
}

fn binary_op(token: T) -> Option<ast::BinaryOp> {
    use ast::BinaryOp as B;
    Some(match token {
        T::Or => B::Or,
        T::And => B::And,
        T::Lt => B::Lt,
        T::Le => B::Le,
        T::Gt => B::Gt,
        T::Ge => B::Ge,
        T::Eq => B::Eq,
        T::Ne => B::Ne,
        T::Plus => B::Add,
        T::Minus => B::Sub,
        T::ElemPlus => B::ElemAdd,
        T::ElemMinus => B::ElemSub,
        T::Star => B::Mul,
        T::Slash => B::Div,
        T::ElemStar => B::ElemMul,
        T::ElemSlash => B::ElemDiv,
        T::Caret => B::Pow,
        T::ElemCaret => B::ElemPow,
        _ => return None,
    })
}
