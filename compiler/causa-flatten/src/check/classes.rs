//! Rules on class definitions: specialized classes (MLS 4.6), reserved
//! and duplicate names (MLS 4.2, 4.8), enumeration literals (MLS 4.8.5.1),
//! base-class kinds (MLS 7.1.3) and function restrictions (MLS 12.2).

use super::RESERVED;
use crate::Ctx;
use crate::lookup::{ClassBody, ClassRef, InstRef, Members, elements};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast::{self, ClassKind};
use std::collections::HashMap;

/// The attributes of an enumeration type, which no literal may be named
/// (MLS 4.8.5.1).
const ENUM_ATTRIBUTES: &[&str] = &["quantity", "min", "max", "start", "fixed"];

fn is_record(k: ClassKind) -> bool {
    matches!(k, ClassKind::Record | ClassKind::OperatorRecord)
}

fn is_connector(k: ClassKind) -> bool {
    matches!(k, ClassKind::Connector | ClassKind::ExpandableConnector)
}

fn is_function(k: ClassKind) -> bool {
    matches!(k, ClassKind::Function | ClassKind::OperatorFunction)
}

/// Whether a class of kind `derived` may extend one of kind `base`
/// (MLS 7.1.3, table 7.1). A base declared `class` is always allowed.
fn base_allowed(derived: ClassKind, base: ClassKind) -> bool {
    use ClassKind as K;
    if base == K::Class || derived == K::Class {
        return true;
    }
    match derived {
        K::Package => base == K::Package,
        K::Operator => base == K::Operator,
        K::Function => base == K::Function,
        K::OperatorFunction => is_function(base),
        K::Type => base == K::Type,
        K::Record => base == K::Record,
        K::OperatorRecord => base == K::OperatorRecord,
        K::ExpandableConnector => base == K::ExpandableConnector,
        K::Connector => matches!(base, K::Type | K::Record | K::OperatorRecord | K::Connector),
        K::Block => matches!(base, K::Record | K::Block),
        K::Model => matches!(base, K::Record | K::Block | K::Model),
        K::Class => true,
    }
}

/// The sections of a long class definition.
fn sections(def: &ast::ClassDef) -> &[ast::Section] {
    match &def.body {
        ast::ClassBody::Long(l) => &l.composition.sections,
        _ => &[],
    }
}

impl<'a> Ctx<'a> {
    /// Checks the class of an instance and its inherited parts, each
    /// definition once per kind it is used as.
    pub(crate) fn check_instance_class(&mut self, inst: &InstRef<'a>, members: &Members<'a>) {
        let kind = inst.def.kind;
        for part in std::iter::once(inst).chain(members.parts.iter()) {
            self.check_class_def(part.def, kind);
        }
    }

    /// Checks one class definition used as a class of kind `kind` (its
    /// own kind, or that of the class that inherits it when it is a plain
    /// `class`).
    pub(crate) fn check_class_def(&mut self, def: &'a ast::ClassDef, kind: ClassKind) {
        let kind = if def.kind == ClassKind::Class {
            kind
        } else {
            def.kind
        };
        if !self.checked.first(def, kind) {
            return;
        }
        self.check_names(def);
        self.check_sections(def, kind);
        self.check_elements(def, kind);
    }

    /// No element is named after a predefined type (MLS 4.8), and no name
    /// is declared twice in one class (MLS 4.2).
    fn check_names(&mut self, def: &'a ast::ClassDef) {
        if RESERVED.contains(&def.name.name.as_str()) {
            self.diags.push(Diagnostic::error(
                codes::EI008,
                format!(
                    "`{}` is the name of a predefined type and cannot name a class (MLS 4.8)",
                    def.name.name
                ),
                def.name.span,
            ));
        }
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for (e, _) in elements(def) {
            let names: Vec<&ast::Ident> = match e {
                ast::Element::Component(c) => c.clause.components.iter().map(|d| &d.name).collect(),
                ast::Element::Class(c) => vec![&c.class.name],
                _ => Vec::new(),
            };
            for n in names {
                if RESERVED.contains(&n.name.as_str()) && !matches!(e, ast::Element::Class(_)) {
                    self.diags.push(Diagnostic::error(
                        codes::EI008,
                        format!(
                            "`{}` is the name of a predefined type and cannot name an element (MLS 4.8)",
                            n.name
                        ),
                        n.span,
                    ));
                }
                if seen.insert(n.name.as_str(), n.span).is_some() {
                    self.diags.push(Diagnostic::error(
                        codes::EI008,
                        format!(
                            "`{}` is declared twice in `{}` (MLS 4.2)",
                            n.name, def.name.name
                        ),
                        n.span,
                    ));
                }
            }
        }
    }

    /// Which sections a specialized class may have (MLS 4.6, 12.2).
    fn check_sections(&mut self, def: &'a ast::ClassDef, kind: ClassKind) {
        for s in sections(def) {
            let (what, span) = match s {
                ast::Section::Public { .. } => continue,
                ast::Section::Protected { span, .. } => {
                    if !(is_record(kind) || is_connector(kind)) {
                        continue;
                    }
                    ("a protected section", *span)
                }
                ast::Section::Equation { initial, span, .. } => {
                    if !(is_record(kind)
                        || is_connector(kind)
                        || is_function(kind)
                        || matches!(kind, ClassKind::Package | ClassKind::Type))
                    {
                        continue;
                    }
                    if *initial {
                        ("an initial equation section", *span)
                    } else {
                        ("an equation section", *span)
                    }
                }
                ast::Section::Algorithm { initial, span, .. } => {
                    if is_function(kind) && !*initial {
                        // Counted over the inherited parts too, in
                        // `check_function`.
                        continue;
                    } else if is_function(kind)
                        || is_record(kind)
                        || is_connector(kind)
                        || matches!(kind, ClassKind::Package | ClassKind::Type)
                    {
                        if *initial {
                            ("an initial algorithm section", *span)
                        } else {
                            ("an algorithm section", *span)
                        }
                    } else {
                        continue;
                    }
                }
            };
            let section = if is_function(kind) { "12.2" } else { "4.6" };
            self.diags.push(Diagnostic::error(
                codes::EI006,
                format!(
                    "a {} cannot have {what} (`{}`, MLS {section})",
                    kind.keyword(),
                    def.name.name
                ),
                span,
            ));
        }
    }

    /// The elements a specialized class may declare (MLS 4.6, 12.2).
    fn check_elements(&mut self, def: &'a ast::ClassDef, kind: ClassKind) {
        for (e, _) in elements(def) {
            match e {
                ast::Element::Component(c) => {
                    let p = &c.clause.prefix;
                    let mut bad: Vec<&str> = Vec::new();
                    if is_record(kind) {
                        if let Some(cz) = p.causality {
                            bad.push(causality_word(cz));
                        }
                        if let Some(cp) = p.connector {
                            bad.push(connector_word(cp));
                        }
                    }
                    if is_record(kind) || is_connector(kind) || is_function(kind) {
                        if c.prefixes.inner {
                            bad.push("inner");
                        }
                        if c.prefixes.outer {
                            bad.push("outer");
                        }
                    }
                    let section = if is_function(kind) { "12.2" } else { "4.6" };
                    for word in bad {
                        self.diags.push(Diagnostic::error(
                            codes::EI006,
                            format!(
                                "an element of a {} cannot be `{word}` (`{}`, MLS {section})",
                                kind.keyword(),
                                def.name.name
                            ),
                            c.clause.span,
                        ));
                    }
                    if kind == ClassKind::Package
                        && p.variability != Some(ast::Variability::Constant)
                    {
                        self.diags.push(Diagnostic::error(
                            codes::EI006,
                            format!(
                                "a package can only declare classes and constants (`{}`, MLS 4.6)",
                                def.name.name
                            ),
                            c.clause.span,
                        ));
                    }
                    if kind == ClassKind::Operator {
                        self.diags.push(Diagnostic::error(
                            codes::EI006,
                            format!(
                                "an operator can only declare functions (`{}`, MLS 4.6)",
                                def.name.name
                            ),
                            c.clause.span,
                        ));
                    }
                }
                ast::Element::Class(ce)
                    if kind == ClassKind::Operator && !is_function(ce.class.kind) =>
                {
                    self.diags.push(Diagnostic::error(
                        codes::EI006,
                        format!(
                            "an operator can only declare functions, not the {} `{}` (MLS 4.6)",
                            ce.class.kind.keyword(),
                            ce.class.name.name
                        ),
                        ce.class.name.span,
                    ));
                }
                // The operators of an operator record are checked with it
                // (MLS 4.6).
                ast::Element::Class(ce)
                    if kind == ClassKind::OperatorRecord
                        && ce.class.kind == ClassKind::Operator =>
                {
                    self.check_class_def(&ce.class, ClassKind::Operator);
                }
                _ => {}
            }
        }
    }

    /// `extends B` (or `class A = B`) is allowed by the kinds of both
    /// classes (MLS 7.1.3), and an operator record is only extended by a
    /// short class definition (MLS 4.6).
    pub(crate) fn check_base_kind(
        &mut self,
        derived: &'a ast::ClassDef,
        base: &ClassRef<'a>,
        span: Span,
    ) {
        let base_kind = match base.body {
            ClassBody::Builtin(_) => ClassKind::Type,
            ClassBody::Ast(d) => d.kind,
        };
        if !self.checked.first_base(derived, span) {
            return;
        }
        // A base that is a predefined type, an array type or has a base
        // prefix is the only element of the class (MLS 4.5.2 in the
        // suite's numbering: combining base classes and other elements).
        let special = match base.body {
            ClassBody::Builtin(p) => p != crate::lookup::Prim::ExternalObject,
            ClassBody::Ast(d) => match &d.body {
                ast::ClassBody::Short(s) => s.subscripts.is_some() || s.base_prefix.is_some(),
                _ => false,
            },
        };
        if special && matches!(derived.body, ast::ClassBody::Long(_)) {
            let (mut comps, mut exts) = (0, 0);
            for (e, _) in elements(derived) {
                match e {
                    ast::Element::Component(_) => comps += 1,
                    ast::Element::Extends(_) => exts += 1,
                    _ => {}
                }
            }
            if comps > 0 || exts > 1 {
                self.diags.push(Diagnostic::error(
                    codes::EI006,
                    format!(
                        "`{}` extends `{}` (a predefined type, an array type or a class with a base prefix) \
                         and so cannot have other components or base classes (MLS 4.5.2)",
                        derived.name.name, base.qname
                    ),
                    span,
                ));
            }
        }
        if !base_allowed(derived.kind, base_kind) {
            self.diags.push(Diagnostic::error(
                codes::EI006,
                format!(
                    "a {} cannot extend the {} `{}` (MLS 7.1.3)",
                    derived.kind.keyword(),
                    base_kind.keyword(),
                    base.qname
                ),
                span,
            ));
        } else if base_kind == ClassKind::OperatorRecord
            && matches!(derived.body, ast::ClassBody::Long(_))
        {
            self.diags.push(Diagnostic::error(
                codes::EI006,
                format!(
                    "the operator record `{}` can only be extended by a short class definition (MLS 4.6)",
                    base.qname
                ),
                span,
            ));
        }
    }

    /// The literals of an enumeration are distinct and not named after its
    /// attributes (MLS 4.8.5.1).
    pub(crate) fn check_enum_literals(&mut self, e: &ast::EnumerationClass) {
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for l in e.literals.iter().flatten() {
            let n = l.name.name.as_str();
            if ENUM_ATTRIBUTES.contains(&n) {
                self.diags.push(Diagnostic::error(
                    codes::EI008,
                    format!("`{n}` is an attribute of enumerations and cannot be a literal (MLS 4.8.5.1)"),
                    l.name.span,
                ));
            }
            if seen.insert(n, l.name.span).is_some() {
                self.diags.push(Diagnostic::error(
                    codes::EI008,
                    format!("the enumeration literal `{n}` is declared twice (MLS 4.8.5.1)"),
                    l.name.span,
                ));
            }
        }
    }

    /// A function that is called: not partial, and its components are not
    /// models or blocks (MLS 12.2).
    pub(crate) fn check_function(
        &mut self,
        inst: &InstRef<'a>,
        members: &Members<'a>,
        span: Span,
        outer: bool,
    ) {
        for part in std::iter::once(inst).chain(members.parts.iter()) {
            self.check_class_def(part.def, ClassKind::Function);
        }
        if !self.checked.first(inst.def, ClassKind::OperatorFunction) {
            return;
        }
        if inst.def.partial && !outer {
            self.diags.push(Diagnostic::error(
                codes::EI004,
                format!(
                    "the partial function `{}` cannot be called (MLS 12.2)",
                    inst.qname
                ),
                span,
            ));
        }
        let algorithms: usize = std::iter::once(inst)
            .chain(members.parts.iter())
            .map(|p| {
                sections(p.def)
                    .iter()
                    .filter(|s| matches!(s, ast::Section::Algorithm { initial: false, .. }))
                    .count()
            })
            .sum();
        if algorithms > 1 {
            self.diags.push(Diagnostic::error(
                codes::EI006,
                format!(
                    "the function `{}` has more than one algorithm section (MLS 12.2)",
                    inst.qname
                ),
                inst.def.name.span,
            ));
        }
        for m in &members.list {
            let crate::lookup::Member::Component(c) = m else {
                continue;
            };
            let Some(class) = self.lookup_class_name_quiet(&c.clause.type_name, &c.type_scope)
            else {
                continue;
            };
            // `type InArgument = input Real` gives the causality too.
            let causality = c.causality().or_else(|| self.short_causality(c));
            let message = match (c.protected, causality) {
                (false, None) => {
                    Some("a public component of a function must be `input` or `output` (MLS 12.2)")
                }
                (true, Some(_)) => Some(
                    "a protected component of a function cannot be `input` or `output` (MLS 12.2)",
                ),
                _ => None,
            };
            if let Some(m) = message {
                self.diags
                    .push(Diagnostic::error(codes::EI006, m, c.clause.span));
            }
            if let Some(d) = class.def()
                && matches!(d.kind, ClassKind::Model | ClassKind::Block)
            {
                self.diags.push(Diagnostic::error(
                    codes::EI006,
                    format!(
                        "a function cannot have a component of the {} `{}` (MLS 12.2)",
                        d.kind.keyword(),
                        class.qname
                    ),
                    c.clause.type_name.span,
                ));
            }
        }
    }
}

impl<'a> Ctx<'a> {
    /// Whether `class` is declared `outer` where it is found
    /// (`outer function fc = A`): the lookup does not bind outer classes
    /// to their inner ones yet, so the partial class found says nothing.
    pub(crate) fn declared_outer(&self, class: &ClassRef<'a>) -> bool {
        let (Some(scope), Some(def)) = (&class.scope, class.def()) else {
            return false;
        };
        let root = Ctx::root_of(scope);
        elements(root.def).any(|(e, _)| match e {
            ast::Element::Class(ce) => ce.prefixes.outer && std::ptr::eq(&*ce.class, def),
            _ => false,
        })
    }
}

pub(crate) fn causality_word(c: ast::Causality) -> &'static str {
    match c {
        ast::Causality::Input => "input",
        ast::Causality::Output => "output",
    }
}

pub(crate) fn connector_word(c: ast::ConnectorPrefix) -> &'static str {
    match c {
        ast::ConnectorPrefix::Flow => "flow",
        ast::ConnectorPrefix::Stream => "stream",
    }
}

impl<'a> Ctx<'a> {
    /// A redeclaration of `name` (declared with `prefixes`) in `def`: the
    /// element must be replaceable, neither final nor constant, and keep
    /// its visibility (MLS 7.3, 7.3.2, 4.1).
    pub(crate) fn check_redeclaration(
        &mut self,
        def: &'a ast::ClassDef,
        name: &str,
        prefixes: ast::ElementPrefixes,
        constant: bool,
        visibility_changed: bool,
        span: Span,
    ) {
        if !self.checked.first_base(def, span) {
            return;
        }
        let problem = if prefixes.is_final {
            Some("is final and cannot be redeclared (MLS 7.3)")
        } else if constant {
            Some("is a constant and cannot be redeclared (MLS 7.3)")
        } else if !prefixes.replaceable {
            Some("is not replaceable and cannot be redeclared (MLS 7.3)")
        } else if visibility_changed {
            Some("cannot change between public and protected when redeclared (MLS 7.3.2)")
        } else {
            None
        };
        if let Some(p) = problem {
            self.diags.push(Diagnostic::error(
                codes::EI009,
                format!("`{name}` {p}"),
                span,
            ));
        }
    }
}

impl<'a> Ctx<'a> {
    /// `A.B` where `B` is a protected class of `A`, written outside `A`
    /// (MLS 4.1: protected elements are not accessed with a dot from
    /// outside the class).
    pub(crate) fn check_protected_class(
        &mut self,
        class: &ClassRef<'a>,
        name: &str,
        scope: &InstRef<'a>,
        span: Span,
    ) {
        let Some(inst) = self.package_inst(class) else {
            return;
        };
        let members = self.members(&inst);
        let Some(crate::lookup::Member::Class(m)) = members.get(name) else {
            return;
        };
        if !m.protected {
            return;
        }
        let mut cur = Some(scope.clone());
        while let Some(s) = cur {
            if Ctx::root_of(&s).qname == class.qname {
                return;
            }
            cur = s.parent.clone();
        }
        self.diags.push(Diagnostic::error(
            codes::ER005,
            format!(
                "`{name}` is protected in `{}` and cannot be accessed with a dot (MLS 4.1)",
                class.qname
            ),
            span,
        ));
    }
}

impl<'a> Ctx<'a> {
    /// `A.b` looked up inside the class `A` (MLS 5.3.2): unless `A` is a
    /// package or satisfies the restrictions of one (only classes and
    /// constants, no equations or algorithms), `b` must be an
    /// encapsulated class.
    pub(crate) fn check_lookup_into(&mut self, class: &ClassRef<'a>, name: &str, span: Span) {
        let Some(def) = class.def() else { return };
        if def.kind == ClassKind::Package || matches!(def.body, ast::ClassBody::Enumeration(_)) {
            return;
        }
        let Some(inst) = self.package_inst(class) else {
            return;
        };
        let members = self.members(&inst);
        let package_like = members.list.iter().all(|m| match m {
            crate::lookup::Member::Component(c) => {
                c.variability() == Some(ast::Variability::Constant)
            }
            crate::lookup::Member::Class(_) => true,
        }) && std::iter::once(&inst).chain(members.parts.iter()).all(|p| {
            sections(p.def).iter().all(|s| {
                matches!(
                    s,
                    ast::Section::Public { .. } | ast::Section::Protected { .. }
                )
            })
        });
        if package_like {
            return;
        }
        let encapsulated = match members.get(name) {
            Some(crate::lookup::Member::Class(m)) => m.def.encapsulated,
            Some(crate::lookup::Member::Component(_)) => false,
            None => return,
        };
        if !encapsulated {
            self.diags.push(Diagnostic::error(
                codes::ER005,
                format!(
                    "`{name}` cannot be looked up in `{}`: it is not a package, and `{name}` is not an encapsulated class (MLS 5.3.2)",
                    class.qname
                ),
                span,
            ));
        }
    }

    /// A value `A.b.c` through classes: a protected element through a dot
    /// from outside its class (MLS 4.1), or a component looked up inside a
    /// partial class (MLS 5.3.2); whether one was reported.
    pub(crate) fn lookup_into_protected_or_partial(
        &mut self,
        class: &ClassRef<'a>,
        name: &str,
        scope: &InstRef<'a>,
        span: Span,
    ) -> bool {
        let Some(inst) = self.package_inst(class) else {
            return false;
        };
        let members = self.members(&inst);
        let (protected, component) = match members.get(name) {
            Some(crate::lookup::Member::Component(c)) => (c.protected, true),
            Some(crate::lookup::Member::Class(c)) => (c.protected, false),
            None => return false,
        };
        let mut inside = false;
        let mut cur = Some(scope.clone());
        while let Some(s) = cur {
            if Ctx::root_of(&s).qname == class.qname {
                inside = true;
                break;
            }
            cur = s.parent.clone();
        }
        if protected && !inside {
            self.diags.push(Diagnostic::error(
                codes::ER005,
                format!(
                    "`{name}` is protected in `{}` and cannot be accessed with a dot (MLS 4.1)",
                    class.qname
                ),
                span,
            ));
            return true;
        }
        let partial = Self::root_of(&inst).def.partial;
        if component && partial {
            self.diags.push(Diagnostic::error(
                codes::ER005,
                format!(
                    "`{name}` cannot be looked up in `{}`, which is partial (MLS 5.3.2)",
                    class.qname
                ),
                span,
            ));
            return true;
        }
        false
    }
}
