//! Subtyping of redeclarations and of `inner`/`outer` pairs (MLS 6.4,
//! 7.3.2, 5.4).
//!
//! A replacing class must be a subtype of the constraining type of the
//! element it replaces (its `constrainedby` class, else the declared
//! type), and an `inner` element a subtype of its `outer` one. The test is
//! the structural one of MLS 6.4: every public component of the supertype
//! has a public component of the same name in the subtype, whose type is a
//! subtype in turn (two levels deep); predefined types are subtypes only
//! of themselves and enumerations need the same literals. What cannot be
//! looked up is never an error.
//!
//! Lookups while the class tree is being built could see members that are
//! still being collected, so the checks are queued (`Checked::queue`) and
//! run once the tree is complete (`run_subtype_checks`).

use crate::Ctx;
use crate::lookup::{ClassBody, ClassRef, InstRef, Member, ScopeKind};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast;

/// Where a type comes from: a name looked up in a scope, or a class
/// definition declared in one.
#[derive(Clone)]
pub(crate) enum TypeSrc<'a> {
    Name(&'a ast::Name, InstRef<'a>),
    Def(&'a ast::ClassDef, InstRef<'a>),
}

impl TypeSrc<'_> {
    fn key(&self) -> usize {
        match self {
            TypeSrc::Name(n, _) => std::ptr::from_ref(*n) as usize,
            TypeSrc::Def(d, _) => std::ptr::from_ref(*d) as usize,
        }
    }
}

/// One queued test: `sub` must be a subtype of `sup`; `what` opens the
/// message.
pub(crate) struct SubtypeCheck<'a> {
    pub sub: TypeSrc<'a>,
    pub sup: TypeSrc<'a>,
    pub what: String,
    pub section: &'static str,
    pub span: Span,
}

impl<'a> Ctx<'a> {
    /// Queues a subtype test, once per pair of sources.
    pub(crate) fn queue_subtype(&mut self, check: SubtypeCheck<'a>) {
        let key = (check.sub.key(), check.sup.key());
        if self.checked.subtype_pairs.insert(key) {
            self.checked.pending.push(check);
        }
    }

    /// Runs the queued subtype tests (the class tree is complete).
    pub(crate) fn run_subtype_checks(&mut self) {
        while !self.checked.pending.is_empty() {
            for c in std::mem::take(&mut self.checked.pending) {
                let (Some(sub), Some(sup)) = (self.type_of_src(&c.sub), self.type_of_src(&c.sup))
                else {
                    continue;
                };
                if let Some(gap) = self.subtype_gap(&sub, &sup, 0) {
                    self.diags.push(Diagnostic::error(
                        codes::EI009,
                        format!(
                            "{}: `{}` is not a subtype of `{}`: {gap} (MLS {})",
                            c.what, sub.qname, sup.qname, c.section
                        ),
                        c.span,
                    ));
                }
            }
        }
    }

    fn type_of_src(&mut self, src: &TypeSrc<'a>) -> Option<ClassRef<'a>> {
        let class = match src {
            TypeSrc::Name(n, scope) => self.lookup_class_name_quiet(n, scope)?,
            TypeSrc::Def(d, scope) => ClassRef {
                body: ClassBody::Ast(d),
                qname: format!("{}.{}", scope.qname, d.name.name),
                scope: Some(scope.clone()),
                mods: crate::modify::Mod::default(),
            },
        };
        match class.def() {
            Some(d) => {
                let span = d.name.span;
                self.resolve_short_quiet(class, span)
            }
            None => Some(class),
        }
    }

    fn resolve_short_quiet(&mut self, class: ClassRef<'a>, span: Span) -> Option<ClassRef<'a>> {
        let n = self.diags.len();
        let r = self.resolve_short(class, span);
        self.diags.truncate(n);
        r
    }

    /// Why `sub` is not a subtype of `sup` (MLS 6.4), or `None` when it is
    /// or that cannot be told.
    pub(crate) fn subtype_gap(
        &mut self,
        sub: &ClassRef<'a>,
        sup: &ClassRef<'a>,
        depth: usize,
    ) -> Option<String> {
        match (sub.body, sup.body) {
            (ClassBody::Builtin(a), ClassBody::Builtin(b)) => {
                (a != b).then(|| format!("`{}` is not `{}`", sub.qname, sup.qname))
            }
            (ClassBody::Ast(a), ClassBody::Ast(b)) => {
                if std::ptr::eq(a, b) {
                    return None;
                }
                match (&a.body, &b.body) {
                    (ast::ClassBody::Enumeration(x), ast::ClassBody::Enumeration(y)) => {
                        let names = |e: &ast::EnumerationClass| {
                            e.literals
                                .as_ref()
                                .map(|l| l.iter().map(|l| l.name.name.clone()).collect::<Vec<_>>())
                        };
                        match (names(x), names(y)) {
                            (Some(p), Some(q)) if p != q => Some(format!(
                                "the enumerations `{}` and `{}` have different literals",
                                sub.qname, sup.qname
                            )),
                            _ => None,
                        }
                    }
                    (ast::ClassBody::Enumeration(_), ast::ClassBody::Long(_))
                    | (ast::ClassBody::Long(_), ast::ClassBody::Enumeration(_)) => None,
                    (ast::ClassBody::Long(_), ast::ClassBody::Long(_)) => {
                        self.structural_gap(sub, sup, depth)
                    }
                    _ => None,
                }
            }
            (ClassBody::Builtin(p), ClassBody::Ast(d))
            | (ClassBody::Ast(d), ClassBody::Builtin(p)) => {
                // An enumeration is no predefined type; other classes may
                // extend one (`type T extends Real`), which is not told here.
                matches!(d.body, ast::ClassBody::Enumeration(_))
                    .then(|| format!("an enumeration is not `{p:?}`"))
            }
        }
    }

    /// Every public component of `sup` has a public counterpart in `sub`.
    fn structural_gap(
        &mut self,
        sub: &ClassRef<'a>,
        sup: &ClassRef<'a>,
        depth: usize,
    ) -> Option<String> {
        if depth > 1 {
            return None;
        }
        let sub_inst = self.new_inst(sub, None, ScopeKind::Package)?;
        let sup_inst = self.new_inst(sup, None, ScopeKind::Package)?;
        let n = self.diags.len();
        let sub_members = self.members(&sub_inst);
        let sup_members = self.members(&sup_inst);
        self.diags.truncate(n);
        for m in &sup_members.list {
            let Member::Component(want) = m else { continue };
            if want.protected {
                continue;
            }
            let have = match sub_members.get(&want.name) {
                Some(Member::Component(c)) if !c.protected => c.clone(),
                _ => return Some(format!("it has no public component `{}`", want.name)),
            };
            let (Some(t_have), Some(t_want)) = (
                self.lookup_class_name_quiet(&have.clause.type_name, &have.type_scope),
                self.lookup_class_name_quiet(&want.clause.type_name, &want.type_scope),
            ) else {
                continue;
            };
            let span = want.decl.name.span;
            let (Some(t_have), Some(t_want)) = (
                self.resolve_short_quiet(t_have, span),
                self.resolve_short_quiet(t_want, span),
            ) else {
                continue;
            };
            if let Some(gap) = self.subtype_gap(&t_have, &t_want, depth + 1) {
                return Some(format!("component `{}`: {gap}", want.name));
            }
        }
        None
    }

    /// Queues the tests for a component declared or redeclared in `part`
    /// (MLS 7.3.2): a replaceable declaration's type against its
    /// `constrainedby` class, a redeclaration's type against the
    /// constraining type of the declaration it replaces.
    pub(crate) fn queue_component_redeclaration(
        &mut self,
        part: &InstRef<'a>,
        element: &'a ast::ComponentElement,
        replacing: Option<(&'a ast::ComponentClause, InstRef<'a>)>,
    ) {
        let constraint = match &element.constraint {
            Some(c) => TypeSrc::Name(&c.base, part.clone()),
            None => TypeSrc::Name(&element.clause.type_name, part.clone()),
        };
        match replacing {
            Some((clause, scope)) => self.queue_subtype(SubtypeCheck {
                sub: TypeSrc::Name(&clause.type_name, scope),
                sup: constraint,
                what: "the redeclared component".into(),
                section: "7.3.2",
                span: clause.type_name.span,
            }),
            None if element.constraint.is_some() => self.queue_subtype(SubtypeCheck {
                sub: TypeSrc::Name(&element.clause.type_name, part.clone()),
                sup: constraint,
                what: "the replaceable component".into(),
                section: "7.3.2",
                span: element.clause.type_name.span,
            }),
            None => {}
        }
    }

    /// Queues the tests for a class declared or redeclared in `part`
    /// (MLS 7.3.2), as for components.
    pub(crate) fn queue_class_redeclaration(
        &mut self,
        part: &InstRef<'a>,
        element: &'a ast::ClassElement,
        replacing: Option<(&'a ast::ClassDef, InstRef<'a>)>,
    ) {
        let constraint = match &element.constraint {
            Some(c) => TypeSrc::Name(&c.base, part.clone()),
            None => TypeSrc::Def(&element.class, part.clone()),
        };
        match replacing {
            Some((def, scope)) => self.queue_subtype(SubtypeCheck {
                sub: TypeSrc::Def(def, scope),
                sup: constraint,
                what: "the redeclared class".into(),
                section: "7.3.2",
                span: def.name.span,
            }),
            None if element.constraint.is_some() => self.queue_subtype(SubtypeCheck {
                sub: TypeSrc::Def(&element.class, part.clone()),
                sup: constraint,
                what: "the replaceable class".into(),
                section: "7.3.2",
                span: element.class.name.span,
            }),
            None => {}
        }
    }

    /// An `outer` element bound to `inner` (MLS 5.4): no modifications,
    /// the same array dimensions, and the inner type a subtype of the
    /// outer one. Whether an error was reported at once.
    pub(crate) fn check_outer(
        &mut self,
        outer: &crate::lookup::CompMember<'a>,
        inner: &crate::lookup::CompMember<'a>,
    ) -> bool {
        let modified = outer
            .decl
            .modification
            .as_ref()
            .map(|m| m.span)
            .or_else(|| {
                (!outer.modifier.is_empty())
                    .then_some(outer.modifier.span.unwrap_or(outer.decl.span))
            });
        if let Some(span) = modified {
            self.diags.push(Diagnostic::error(
                codes::EI005,
                format!(
                    "`outer {}` cannot have a modification; it is given at the `inner` element (MLS 5.4)",
                    outer.name
                ),
                span,
            ));
            return true;
        }
        // Dimensions from the declarations and from array types
        // (`type T = Real[10]`).
        let type_rank = |this: &mut Self, m: &crate::lookup::CompMember<'a>| {
            this.type_dims(m).map(|(_, d)| d.len())
        };
        let (ta, tb) = (type_rank(self, outer), type_rank(self, inner));
        let (a, b) = (
            outer.subscripts().count() + ta.unwrap_or(0),
            inner.subscripts().count() + tb.unwrap_or(0),
        );
        let literal = |s: &ast::Subscript| match s {
            ast::Subscript::Expr(e) => match &e.kind {
                ast::ExprKind::Integer(n) => Some(*n as i64),
                _ => None,
            },
            ast::Subscript::Colon { .. } => None,
        };
        let sizes_a: Vec<Option<i64>> = outer.subscripts().map(literal).collect();
        let sizes_b: Vec<Option<i64>> = inner.subscripts().map(literal).collect();
        let sizes_differ = sizes_a.len() == sizes_b.len()
            && sizes_a
                .iter()
                .zip(&sizes_b)
                .any(|(x, y)| matches!((x, y), (Some(x), Some(y)) if x != y));
        if sizes_differ {
            self.diags.push(Diagnostic::error(
                codes::EI005,
                format!(
                    "`outer {}` and its `inner` element have different array sizes (MLS 5.4)",
                    outer.name
                ),
                outer.decl.name.span,
            ));
            return true;
        }
        if ta.is_some() && tb.is_some() && a != b {
            self.diags.push(Diagnostic::error(
                codes::EI005,
                format!(
                    "`outer {}` has {a} array dimensions but its `inner` element has {b} (MLS 5.4)",
                    outer.name
                ),
                outer.decl.name.span,
            ));
            return true;
        }
        self.queue_subtype(SubtypeCheck {
            sub: TypeSrc::Name(&inner.clause.type_name, inner.type_scope.clone()),
            sup: TypeSrc::Name(&outer.clause.type_name, outer.type_scope.clone()),
            what: format!("the `inner` element of `outer {}`", outer.name),
            section: "5.4",
            span: outer.decl.name.span,
        });
        false
    }
}
