//! The translation pass: expressions, equations, statements and functions
//! from the AST, in the scope they were written in, to the Flat IR.
//!
//! Names become flat variable references (MLS 5.3 lookup, then the
//! instance path), package constants are inlined when they evaluate
//! (MLS 4.5) and kept as global constants otherwise, functions are kept as
//! functions under their qualified name (MLS 12), structural `if`-equations
//! with parameter conditions are resolved (MLS 8.3.4) and `for`-equations
//! are unrolled when they hold `connect` or index arrays of components
//! (MLS 8.3.2, 9.1).

use crate::Ctx;
use crate::connect::Connection;
use crate::eval::{Scope, Value};
use crate::instantiate::Node;
use crate::lookup::{ClassBody, ClassRef, Found, InstRef, Member, ScopeKind};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::{ast, flat};

type R<T> = Result<T, ()>;

/// Annotation entries kept in the Flat IR, printed as text.
pub(crate) fn selected_annotation(a: &ast::Annotation, keep: &[&str]) -> Option<String> {
    let kept: Vec<String> = a
        .modification
        .arguments
        .iter()
        .filter(|arg| match arg {
            ast::Argument::Modification(m) => m
                .name
                .parts
                .first()
                .is_some_and(|p| keep.contains(&p.name.as_str())),
            _ => false,
        })
        .map(|arg| arg.to_string())
        .collect();
    if kept.is_empty() {
        None
    } else {
        Some(format!("annotation({})", kept.join(", ")))
    }
}

/// Whether a declaration's annotation holds `Evaluate = true` (MLS 18.3).
pub(crate) fn evaluate_annotation(d: &ast::Description) -> bool {
    d.annotation.as_ref().is_some_and(|a| {
        a.modification.arguments.iter().any(|arg| match arg {
            ast::Argument::Modification(m) => {
                m.name.parts.len() == 1
                    && m.name.parts[0].name == "Evaluate"
                    && m.modification.as_ref().is_some_and(|m| {
                        m.value.as_ref().is_some_and(|v| {
                            matches!(
                                &v.value,
                                ast::ModificationExpr::Expr(e) if matches!(e.kind, ast::ExprKind::Bool(true))
                            )
                        })
                    })
            }
            _ => false,
        })
    })
}

/// `(e).a.b[1].c` for the field path `a.b[1].c` (empty: `e`).
pub(crate) fn member_path(e: &flat::Expr, path: &str) -> flat::Expr {
    let mut out = e.clone();
    if path.is_empty() {
        return out;
    }
    for seg in path.split('.') {
        let (name, idx) = match seg.find('[') {
            Some(k) => (&seg[..k], Some(&seg[k + 1..seg.len() - 1])),
            None => (seg, None),
        };
        out = flat::Expr::Member {
            base: Box::new(out),
            member: name.to_owned(),
        };
        if let Some(idx) = idx {
            out = flat::Expr::Index {
                base: Box::new(out),
                subscripts: idx
                    .split(',')
                    .filter_map(|i| i.trim().parse::<i64>().ok())
                    .map(|i| flat::Subscript::Expr(flat::Expr::Integer(i)))
                    .collect(),
            };
        }
    }
    out
}

pub(crate) fn subscript(e: flat::Expr, subs: Vec<flat::Subscript>) -> flat::Expr {
    if subs.is_empty() {
        return e;
    }
    match e {
        flat::Expr::Ref(mut r) => {
            if let Some(last) = r.parts.last_mut() {
                last.subscripts.extend(subs);
            }
            flat::Expr::Ref(r)
        }
        flat::Expr::Array(mut items)
            if subs.len() == 1
                && matches!(&subs[0], flat::Subscript::Expr(flat::Expr::Integer(i)) if *i >= 1 && (*i as usize) <= items.len()) =>
        {
            let flat::Subscript::Expr(flat::Expr::Integer(i)) = subs[0] else {
                unreachable!("checked by the guard")
            };
            items.swap_remove(i as usize - 1)
        }
        other => flat::Expr::Index {
            base: Box::new(other),
            subscripts: subs,
        },
    }
}

fn contains_connect(eqs: &[ast::Equation]) -> bool {
    eqs.iter().any(|e| match &e.kind {
        ast::EquationKind::Connect { .. } => true,
        ast::EquationKind::For { body, .. } => contains_connect(body),
        ast::EquationKind::If {
            branches,
            else_branch,
        } => {
            branches.iter().any(|b| contains_connect(&b.body))
                || else_branch.as_ref().is_some_and(|b| contains_connect(b))
        }
        ast::EquationKind::Call { function, .. } => function
            .parts
            .first()
            .is_some_and(|p| p.name.name == "Connections"),
        _ => false,
    })
}

/// Builtins whose first argument names a connector or record instance
/// rather than a value.
const INSTANCE_ARGUMENTS: &[&str] = &[
    "cardinality",
    "Connections.root",
    "Connections.potentialRoot",
    "Connections.branch",
    "Connections.isRoot",
    "Connections.rooted",
    "Connections.uniqueRoot",
    "Connections.uniqueRootIndices",
    "rooted",
];

impl<'a> Ctx<'a> {
    fn unsupported(&mut self, what: &str, span: Span) {
        self.diags.push(Diagnostic::error(
            codes::EI001,
            format!("not supported yet: {what}"),
            span,
        ));
    }

    pub(crate) fn expr(&mut self, e: &'a ast::Expr, sc: &Scope<'a>) -> R<flat::Expr> {
        use ast::ExprKind as K;
        Ok(match &e.kind {
            K::Integer(i) => match i64::try_from(*i) {
                Ok(i) => flat::Expr::Integer(i),
                Err(_) => flat::Expr::Real(*i as f64),
            },
            K::Real(r) => flat::Expr::Real(*r),
            K::Bool(b) => flat::Expr::Bool(*b),
            K::String(s) => flat::Expr::String(s.raw.clone()),
            K::Ref(r) => self.ref_expr(r, sc, false)?,
            K::Call {
                function,
                arguments,
            } => match function {
                ast::CallTarget::Builtin(i) => self.builtin_call(&i.name, arguments, sc)?,
                ast::CallTarget::Ref(r) => {
                    let call = self.call(r, arguments, sc, e.span)?;
                    if !self.check_call_has_result(&call, e.span) {
                        return Err(());
                    }
                    call
                }
            },
            // Operators on operator records are calls (MLS 14.4, 14.5).
            K::Unary { op, operand } => {
                let x = self.expr(operand, sc)?;
                return self.unary(*op, x, sc, e.span);
            }
            K::Binary { op, lhs, rhs } => {
                let l = self.expr(lhs, sc)?;
                let r = self.expr(rhs, sc)?;
                self.check_binary(*op, &l, &r, sc, e.span);
                return self.binary(*op, l, r, sc, e.span);
            }
            K::If {
                branches,
                else_value,
            } => {
                let mark = self.diags.len();
                let unroll = self.need_unroll;
                let mut out = Vec::new();
                let mut failed = false;
                for (c, v) in branches {
                    match (self.expr(c, sc), self.expr(v, sc)) {
                        (Ok(c), Ok(v)) => out.push((c, v)),
                        _ => failed = true,
                    }
                }
                let else_flat = self.expr(else_value, sc);
                match else_flat {
                    Ok(e) if !failed => flat::Expr::If {
                        branches: out,
                        else_value: Box::new(e),
                    },
                    _ => {
                        // A branch that cannot be translated is dropped
                        // when the conditions evaluate (an unrolled
                        // `if i == 1 then a else x[i - 1]` with `i = 1`):
                        // only the selected branch is part of the model.
                        let Some(live) = self.selected_branch(branches, else_value, sc) else {
                            return Err(());
                        };
                        self.diags.truncate(mark);
                        self.need_unroll = unroll;
                        return self.expr(live, sc);
                    }
                }
            }
            K::Range { start, step, stop } => flat::Expr::Range {
                start: Box::new(self.expr(start, sc)?),
                step: match step {
                    Some(s) => Some(Box::new(self.expr(s, sc)?)),
                    None => None,
                },
                stop: Box::new(self.expr(stop, sc)?),
            },
            K::Array(items) => {
                flat::Expr::Array(items.iter().map(|i| self.expr(i, sc)).collect::<R<_>>()?)
            }
            K::Matrix(rows) => flat::Expr::Matrix(
                rows.iter()
                    .map(|r| r.iter().map(|i| self.expr(i, sc)).collect::<R<_>>())
                    .collect::<R<_>>()?,
            ),
            K::Comprehension { element, indices } => {
                return self
                    .expanded_if_needed(indices, element, sc, |this, inner| {
                        let (iters, inner) = this.iterators(indices, inner)?;
                        Ok(flat::Expr::Comprehension {
                            element: Box::new(this.expr(element, &inner)?),
                            iterators: iters,
                        })
                    })
                    .map(|r| r.unwrap_or_else(empty_array));
            }
            K::Tuple(items) => flat::Expr::Tuple(
                items
                    .iter()
                    .map(|i| i.as_ref().map(|i| self.expr(i, sc)).transpose())
                    .collect::<R<_>>()?,
            ),
            K::Subscripted { base, subscripts } => {
                let b = self.expr(base, sc)?;
                let subs = self.subscripts(subscripts, sc)?;
                subscript(b, subs)
            }
            K::Member { base, member } => flat::Expr::Member {
                base: Box::new(self.expr(base, sc)?),
                member: member.name.clone(),
            },
            K::End => flat::Expr::End,
            K::PartialApplication {
                function,
                arguments,
            } => {
                let Some(class) = self.lookup_class_name(function, &sc.inst, false) else {
                    return Err(());
                };
                let name = self.ensure_function(&class, function.span)?;
                let mut named = Vec::new();
                for a in arguments {
                    named.push((a.name.name.clone(), self.expr(&a.value, sc)?));
                }
                flat::Expr::PartialApplication {
                    function: name,
                    named,
                }
            }
        })
    }

    /// Translates an iterator construct with `keep` (symbolic iterators).
    /// When its element indexes an array of components with an iterator,
    /// the iterations are expanded instead (MLS 10.4.1: an array
    /// constructor denotes the array of its iterations; MLS 10.3.4.1: a
    /// reduction reduces that array): the result is `Err` with the array of
    /// the translated elements, the last iterator varying slowest
    /// (MLS 10.4.1.2). When the ranges do not evaluate here the original
    /// diagnostic stands and the need to unroll is passed on, so an
    /// enclosing `for`-equation can still unroll.
    fn expanded_if_needed(
        &mut self,
        indices: &'a [ast::ForIndex],
        element: &'a ast::Expr,
        sc: &Scope<'a>,
        keep: impl FnOnce(&mut Self, &Scope<'a>) -> R<flat::Expr>,
    ) -> R<Result<flat::Expr, flat::Expr>> {
        let outer = std::mem::replace(&mut self.need_unroll, false);
        let mark = self.diags.len();
        let kept = keep(self, sc);
        if !self.need_unroll {
            self.need_unroll = outer;
            return kept.map(Ok);
        }
        let kept_diags = self.diags.split_off(mark);
        self.need_unroll = false;
        match self.expand_iterations(element, indices, sc) {
            Some(Ok(items)) if !self.need_unroll => {
                self.need_unroll = outer;
                Ok(Err(items))
            }
            Some(Err(())) if !self.need_unroll => {
                self.need_unroll = outer;
                Err(())
            }
            _ => {
                self.diags.truncate(mark);
                self.diags.extend(kept_diags);
                self.need_unroll = true;
                Err(())
            }
        }
    }

    /// The element of an iterator construct for every evaluated iteration,
    /// as nested arrays (one level per iterator, the last one outermost);
    /// `None` when a range does not evaluate.
    fn expand_iterations(
        &mut self,
        element: &'a ast::Expr,
        indices: &'a [ast::ForIndex],
        sc: &Scope<'a>,
    ) -> Option<R<flat::Expr>> {
        let Some((last, rest)) = indices.split_last() else {
            return Some(self.expr(element, sc));
        };
        let Value::Array(values) = self.eval(last.range.as_ref()?, sc)? else {
            return None;
        };
        let mut items = Vec::new();
        for v in values {
            let mut inner = sc.clone();
            inner.iters.push((last.name.name.clone(), Some(v)));
            match self.expand_iterations(element, rest, &inner)? {
                Ok(e) => items.push(e),
                Err(()) => return Some(Err(())),
            }
        }
        Some(Ok(flat::Expr::Array(items)))
    }

    /// The branch of an if-expression that its evaluated conditions
    /// select; `None` when a condition before it does not evaluate.
    fn selected_branch(
        &mut self,
        branches: &'a [(ast::Expr, ast::Expr)],
        else_value: &'a ast::Expr,
        sc: &Scope<'a>,
    ) -> Option<&'a ast::Expr> {
        for (c, v) in branches {
            if self.eval(c, sc)?.as_bool()? {
                return Some(v);
            }
        }
        Some(else_value)
    }

    fn iterators(
        &mut self,
        indices: &'a [ast::ForIndex],
        sc: &Scope<'a>,
    ) -> R<(Vec<(String, flat::Expr)>, Scope<'a>)> {
        let mut inner = sc.clone();
        let mut out = Vec::new();
        for i in indices {
            let Some(range) = &i.range else {
                self.unsupported("a `for` iterator without range (MLS 10.4.1.1)", i.span);
                return Err(());
            };
            let r = self.expr(range, &inner)?;
            inner.iters.push((i.name.name.clone(), None));
            out.push((i.name.name.clone(), r));
        }
        Ok((out, inner))
    }

    fn subscripts(
        &mut self,
        subs: &'a [ast::Subscript],
        sc: &Scope<'a>,
    ) -> R<Vec<flat::Subscript>> {
        subs.iter()
            .map(|s| match s {
                ast::Subscript::Colon { .. } => Ok(flat::Subscript::Colon),
                ast::Subscript::Expr(e) => {
                    // Literal indices stay literal; known iterators are
                    // substituted (unrolled loops).
                    if let ast::ExprKind::Ref(r) = &e.kind
                        && r.parts.len() == 1
                        && r.parts[0].subscripts.is_none()
                        && let Some(Some(v)) = sc.iter(&r.parts[0].name.name)
                        && let Some(x) = v.to_expr()
                    {
                        return Ok(flat::Subscript::Expr(x));
                    }
                    Ok(flat::Subscript::Expr(self.expr(e, sc)?))
                }
            })
            .collect()
    }

    /// A name as an expression. `instance` allows names of structured
    /// instances (connectors, records) as results.
    pub(crate) fn ref_expr(
        &mut self,
        r: &'a ast::ComponentRef,
        sc: &Scope<'a>,
        instance: bool,
    ) -> R<flat::Expr> {
        let first = &r.parts[0];
        let name = first.name.name.as_str();
        if r.parts.len() == 1 && !r.global {
            if let Some(v) = sc.iter(name) {
                let base = match v {
                    Some(v) => v.to_expr().ok_or(())?,
                    None => flat::Expr::Iterator(name.to_owned()),
                };
                let subs = match &first.subscripts {
                    Some(s) => self.subscripts(s, sc)?,
                    None => Vec::new(),
                };
                return Ok(subscript(base, subs));
            }
            if name == "time" {
                // `time` is a variable of models and blocks only
                // (MLS 3.6.7, 12.2).
                let kind = crate::Ctx::root_of(&sc.inst).def.kind;
                if matches!(
                    kind,
                    ast::ClassKind::Function
                        | ast::ClassKind::OperatorFunction
                        | ast::ClassKind::Record
                        | ast::ClassKind::OperatorRecord
                        | ast::ClassKind::Connector
                        | ast::ClassKind::ExpandableConnector
                ) {
                    self.diags.push(Diagnostic::error(
                        codes::ER001,
                        format!(
                            "`time` is not available in a {} (MLS 3.6.7)",
                            kind.keyword()
                        ),
                        first.name.span,
                    ));
                    return Err(());
                }
                return Ok(flat::Expr::var("time"));
            }
        }
        let found = if r.global {
            self.lookup_global(name)
        } else {
            self.lookup_first(&sc.inst, name)
        };
        let Some(found) = found else {
            self.unknown_name(name, &sc.inst, first.name.span, "name");
            return Err(());
        };
        match found {
            Found::Component { member, root } => {
                let local = crate::Ctx::root_of(&sc.inst);
                let in_instance = std::rc::Rc::ptr_eq(&root, &local);
                match root.kind {
                    ScopeKind::Function if in_instance => {
                        let mut parts = Vec::new();
                        for p in &r.parts {
                            parts.push(flat::RefPart {
                                name: p.name.name.clone(),
                                subscripts: match &p.subscripts {
                                    Some(s) => self.subscripts(s, sc)?,
                                    None => Vec::new(),
                                },
                            });
                        }
                        Ok(flat::Expr::Ref(flat::ComponentRef { parts }))
                    }
                    ScopeKind::Instance if in_instance => {
                        let prefix = root.prefix.clone().unwrap_or_default();
                        self.instance_ref(&prefix, &r.parts, sc, instance, r.span)
                    }
                    _ => self.constant_ref(&member, &root, &r.parts, sc, r.span),
                }
            }
            Found::Class(class) => self.class_path_ref(class, &r.parts[1..], sc, r.span),
        }
    }

    /// `A.B.c` where `A.B` is a class: an enumeration literal or a package
    /// constant.
    fn class_path_ref(
        &mut self,
        mut class: ClassRef<'a>,
        rest: &'a [ast::RefPart],
        sc: &Scope<'a>,
        span: Span,
    ) -> R<flat::Expr> {
        for (i, part) in rest.iter().enumerate() {
            let pname = &part.name.name;
            if let Some(Value::Enum { ty, name, .. }) = self.enum_literal(&class, pname) {
                if let Ok(resolved) = self.resolve_short(class.clone(), span).ok_or(())
                    && let Some(def) = resolved.def()
                    && let ast::ClassBody::Enumeration(e) = &def.body
                {
                    self.register_enum(&ty, e, def.span);
                }
                return Ok(flat::Expr::EnumLiteral { ty, literal: name });
            }
            if !self.lookup_into_protected_or_partial(&class, pname, &sc.inst, part.name.span) {
                self.check_lookup_into(&class, pname, part.name.span);
            }
            match self.class_member(&class, pname) {
                Some(Found::Class(c)) => class = c,
                Some(Found::Component { member, root }) => {
                    return self.constant_ref(&member, &root, &rest[i..], sc, span);
                }
                None => {
                    self.unknown_member(&class, pname, part.name.span);
                    return Err(());
                }
            }
        }
        self.diags.push(Diagnostic::error(
            codes::ER003,
            format!("`{}` is a class, not a value", class.qname),
            span,
        ));
        Err(())
    }

    /// A constant of a package (or a constant reached from an enclosing
    /// scope): inlined when it evaluates, a global constant otherwise.
    fn constant_ref(
        &mut self,
        member: &crate::lookup::CompMember<'a>,
        root: &InstRef<'a>,
        parts: &'a [ast::RefPart],
        sc: &Scope<'a>,
        span: Span,
    ) -> R<flat::Expr> {
        let first = &parts[0];
        let mut idx = Vec::new();
        let mut symbolic = Vec::new();
        if let Some(subs) = &first.subscripts {
            match self.eval_indices(subs, sc) {
                Some(i) => idx = i,
                None => symbolic = self.subscripts(subs, sc)?,
            }
        }
        let mut value = self.member_value(member, root, &idx);
        for p in &parts[1..] {
            let sel = match &p.subscripts {
                Some(s) => match self.eval_indices(s, sc) {
                    Some(i) => i,
                    None => {
                        value = None;
                        break;
                    }
                },
                None => Vec::new(),
            };
            value = value.and_then(|v| field_value(v, &p.name.name, &sel));
        }
        // `fluidConstants[:].molarMass` selects every element anyway.
        if symbolic.iter().all(|s| matches!(s, flat::Subscript::Colon)) {
            symbolic.clear();
        }
        if let Some(v) = &value
            && let Some(e) = v.to_expr()
        {
            return Ok(subscript(e, symbolic));
        }
        if parts.len() > 1 {
            self.unsupported(
                &format!(
                    "a field of the non-constant record `{}` in a package",
                    member.name
                ),
                span,
            );
            return Err(());
        }
        // A global constant (MCP-0031 keeps them beside the model).
        let qname = format!("{}.{}", root.qname, member.name);
        if !self.constants.contains_key(&qname) {
            self.constants.insert(qname.clone(), None);
            let var = self.global_constant(member, root, &qname)?;
            self.constants.insert(qname.clone(), Some(var));
        }
        let mut subs: Vec<flat::Subscript> = idx
            .iter()
            .map(|&i| flat::Subscript::Expr(flat::Expr::Integer(i as i64)))
            .collect();
        subs.extend(symbolic);
        Ok(subscript(flat::Expr::var(qname), subs))
    }

    fn global_constant(
        &mut self,
        member: &crate::lookup::CompMember<'a>,
        root: &InstRef<'a>,
        qname: &str,
    ) -> R<flat::Variable> {
        let (class, _) = self.type_dims(member).ok_or(())?;
        let ty = self.value_type(&class, member.decl.span)?;
        let dims = match self.member_dims(member, root) {
            Some(d) => d.into_iter().map(|d| flat::Dim::Fixed(d as u64)).collect(),
            None => Vec::new(),
        };
        let mods = self.effective_mod(member);
        let binding = match &mods.binding {
            Some(b) => Some(self.binding_expr(b)?),
            // A record constant given by modifiers only (MSL's
            // `SingleGasesData.H2O(name = "H2O", MM = …)`): the record
            // constructor call of the value they build (MLS 12.6, 4.5).
            None => match (&ty, self.member_value(member, root, &[])) {
                (flat::Type::Record(record), Some(Value::Record(fields))) => {
                    record_constructor(record, &fields)
                }
                _ => None,
            },
        };
        Ok(flat::Variable {
            name: qname.to_owned(),
            ty,
            dims,
            variability: if member.variability() == Some(ast::Variability::Parameter) {
                flat::Variability::Parameter
            } else {
                flat::Variability::Constant
            },
            causality: flat::Causality::None,
            connector: None,
            is_final: false,
            evaluate: evaluate_annotation(&member.decl.description),
            protected: false,
            binding,
            attributes: Vec::new(),
            description: crate::instantiate::description(&member.decl.description.strings),
            span: member.decl.span,
        })
    }

    /// The flat type of a value of class `class` (functions, constants).
    pub(crate) fn value_type(&mut self, class: &ClassRef<'a>, span: Span) -> R<flat::Type> {
        use crate::lookup::Prim;
        Ok(match class.body {
            ClassBody::Builtin(p) => match p {
                Prim::Real => flat::Type::Real,
                Prim::Integer => flat::Type::Integer,
                Prim::Boolean => flat::Type::Boolean,
                Prim::String => flat::Type::String,
                Prim::Clock => flat::Type::Clock,
                Prim::StateSelect => flat::Type::Enumeration("StateSelect".into()),
                Prim::AssertionLevel => flat::Type::Enumeration("AssertionLevel".into()),
                Prim::ExternalObject => flat::Type::ExternalObject(class.qname.clone()),
            },
            ClassBody::Ast(def) => {
                if let ast::ClassBody::Enumeration(e) = &def.body {
                    self.register_enum(&class.qname, e, def.span);
                    return Ok(flat::Type::Enumeration(class.qname.clone()));
                }
                for (e, _) in crate::lookup::elements(def) {
                    if let ast::Element::Extends(ext) = e
                        && let [p] = ext.base.parts.as_slice()
                    {
                        match p.name.as_str() {
                            "Real" => return Ok(flat::Type::Real),
                            "Integer" => return Ok(flat::Type::Integer),
                            "Boolean" => return Ok(flat::Type::Boolean),
                            "String" => return Ok(flat::Type::String),
                            "ExternalObject" => {
                                return Ok(flat::Type::ExternalObject(class.qname.clone()));
                            }
                            _ => {}
                        }
                    }
                }
                if matches!(
                    def.kind,
                    ast::ClassKind::Record | ast::ClassKind::OperatorRecord
                ) {
                    self.op_record(class);
                    self.register_record(class, span)?;
                    return Ok(flat::Type::Record(class.qname.clone()));
                }
                // A function-typed argument or other class: kept by name.
                flat::Type::Record(class.qname.clone())
            }
        })
    }

    fn register_record(&mut self, class: &ClassRef<'a>, span: Span) -> R<()> {
        if self.types.contains_key(&class.qname) {
            return Ok(());
        }
        // Placeholder first: records may refer to themselves indirectly.
        self.types.insert(
            class.qname.clone(),
            flat::TypeDef::Record {
                name: class.qname.clone(),
                fields: Vec::new(),
                span,
            },
        );
        let inst = self
            .new_inst(class, Some(String::new()), ScopeKind::Function)
            .ok_or(())?;
        let fields = self.function_variables(&inst)?;
        self.types.insert(
            class.qname.clone(),
            flat::TypeDef::Record {
                name: class.qname.clone(),
                fields,
                span: class.def().map_or(span, |d| d.span),
            },
        );
        Ok(())
    }

    /// A name inside an instance: a flat variable, an element of an array
    /// of components, or (with `instance`) a structured instance.
    fn instance_ref(
        &mut self,
        prefix: &str,
        parts: &'a [ast::RefPart],
        sc: &Scope<'a>,
        instance: bool,
        span: Span,
    ) -> R<flat::Expr> {
        let mut path = prefix.to_owned();
        for (i, part) in parts.iter().enumerate() {
            let last = i + 1 == parts.len();
            path = if path.is_empty() {
                part.name.name.clone()
            } else {
                format!("{path}.{}", part.name.name)
            };
            if self.conditional.contains(&path) {
                self.diags.push(Diagnostic::error(
                    codes::EF003,
                    format!(
                        "`{}` is a conditional component; it may only be modified or used in `connect` (MLS 4.4.5)",
                        part.name.name
                    ),
                    part.name.span,
                ));
                return Err(());
            }
            if i > 0 && self.protected.contains(&path) {
                self.diags.push(Diagnostic::error(
                    codes::ER005,
                    format!(
                        "`{}` is protected and cannot be accessed with a dot (MLS 4.1)",
                        part.name.name
                    ),
                    part.name.span,
                ));
                return Err(());
            }
            // A local reference to an `inner outer` element is to its
            // outer part (MLS 5.4).
            if i == 0
                && let Some(t) = self.outer_parts.get(&path)
            {
                path = t.clone();
            }
            // Follow `outer` aliases.
            let mut guard = 0;
            while let Some(Node::Alias(t)) = self.nodes.get(&path) {
                path = t.clone();
                guard += 1;
                if guard > 16 {
                    break;
                }
            }
            match self.nodes.get(&path) {
                Some(Node::Var(_)) => {
                    let mut subs = match &part.subscripts {
                        Some(s) => self.subscripts(s, sc)?,
                        None => Vec::new(),
                    };
                    if !last {
                        // A record field behind a primitive? Not possible.
                        self.unsupported(
                            &format!("member access on the scalar `{}`", part.name.name),
                            span,
                        );
                        return Err(());
                    }
                    if !self.expandable.is_empty() {
                        // Checked once the present members are known
                        // (MLS 9.1.3).
                        self.bus_reads.push((path.clone(), span));
                    }
                    let e = flat::Expr::var(path);
                    let e = subscript(e, std::mem::take(&mut subs));
                    return Ok(e);
                }
                Some(Node::Array { dims }) => {
                    let dims = dims.clone();
                    let subs = part.subscripts.as_deref().unwrap_or_default();
                    if let Some(idx) = self.eval_indices(subs, sc)
                        && idx.len() == dims.len()
                    {
                        let parts: Vec<String> = idx.iter().map(usize::to_string).collect();
                        path = format!("{path}[{}]", parts.join(","));
                    } else {
                        // A slice (`pin[:].v`, `a[{1, 3}]`) or the whole
                        // array (`a.x`, MLS 10.6.1): the array of the
                        // selected elements' members (MLS 10.5).
                        let Some(sets) = self.index_sets(subs, &dims, sc) else {
                            self.need_unroll = true;
                            self.unsupported(
                                &format!(
                                    "a non-constant index into the array of components `{}`",
                                    part.name.name
                                ),
                                span,
                            );
                            return Err(());
                        };
                        return self.component_slice(
                            &path,
                            &sets,
                            &mut Vec::new(),
                            &parts[i + 1..],
                            sc,
                            instance,
                            span,
                        );
                    }
                    if last {
                        if instance {
                            return Ok(flat::Expr::var(path));
                        }
                        return Ok(flat::Expr::var(path));
                    }
                }
                Some(Node::Struct { .. }) => {
                    if let Some(s) = &part.subscripts
                        && !s.is_empty()
                    {
                        self.diags.push(Diagnostic::error(
                            codes::ET001,
                            format!("`{}` is not an array", part.name.name),
                            span,
                        ));
                        return Err(());
                    }
                    if last {
                        // A whole record or connector: kept as one name.
                        return Ok(flat::Expr::var(path));
                    }
                }
                Some(Node::Alias(_)) => return Err(()),
                None => {
                    if self.disabled.contains(&path) {
                        self.diags.push(Diagnostic::error(
                            codes::ER001,
                            format!(
                                "`{}` is a disabled conditional component; it may only be used in `connect` (MLS 4.4.5)",
                                part.name.name
                            ),
                            span,
                        ));
                        return Err(());
                    }
                    // Constants of a component's class (`medium.nX`) and
                    // other names that are not variables.
                    return self.instance_member_constant(&path, parts, i, sc, span);
                }
            }
        }
        Ok(flat::Expr::var(path))
    }

    /// The indices each subscript of an array of components selects, and
    /// whether it keeps its dimension (a colon, a vector) or not (a
    /// scalar index); missing trailing subscripts select everything.
    /// `None` when a subscript does not evaluate.
    fn index_sets(
        &mut self,
        subs: &'a [ast::Subscript],
        dims: &[usize],
        sc: &Scope<'a>,
    ) -> Option<Vec<(Vec<usize>, bool)>> {
        if subs.len() > dims.len() {
            return None;
        }
        let mut sets = Vec::new();
        for (k, sub) in subs.iter().enumerate() {
            sets.push(match sub {
                ast::Subscript::Colon { .. } => ((1..=dims[k]).collect(), true),
                ast::Subscript::Expr(e) => match self.eval(e, sc)? {
                    Value::Array(items) => (
                        items
                            .iter()
                            .map(|v| usize::try_from(v.as_i64()?).ok())
                            .collect::<Option<_>>()?,
                        true,
                    ),
                    v => (vec![usize::try_from(v.as_i64()?).ok()?], false),
                },
            });
        }
        for &d in &dims[subs.len()..] {
            sets.push(((1..=d).collect(), true));
        }
        Some(sets)
    }

    /// The nested array of `rest` in each selected element of the array of
    /// components `path`.
    #[allow(clippy::too_many_arguments, reason = "a private recursive helper")]
    fn component_slice(
        &mut self,
        path: &str,
        sets: &[(Vec<usize>, bool)],
        idx: &mut Vec<usize>,
        rest: &'a [ast::RefPart],
        sc: &Scope<'a>,
        instance: bool,
        span: Span,
    ) -> R<flat::Expr> {
        let Some(((set, keep), more)) = sets.split_first() else {
            let parts: Vec<String> = idx.iter().map(usize::to_string).collect();
            let elem = format!("{path}[{}]", parts.join(","));
            return self.instance_ref(&elem, rest, sc, instance, span);
        };
        let mut items = Vec::new();
        for &k in set {
            idx.push(k);
            let item = self.component_slice(path, more, idx, rest, sc, instance, span);
            idx.pop();
            items.push(item?);
        }
        if *keep {
            Ok(flat::Expr::Array(items))
        } else {
            items.pop().ok_or(())
        }
    }

    /// `comp.c` where `c` is a constant or a class element of the
    /// component's class, not instantiated as a variable.
    fn instance_member_constant(
        &mut self,
        path: &str,
        parts: &'a [ast::RefPart],
        i: usize,
        sc: &Scope<'a>,
        span: Span,
    ) -> R<flat::Expr> {
        // Walk the declarations again to find the element.
        let mut found = self.lookup_first(&sc.inst, &parts[0].name.name);
        for p in &parts[1..=i] {
            found = match found {
                Some(Found::Component { member, root }) => {
                    let idx = if member.subscripts().next().is_some() {
                        vec![1]
                    } else {
                        Vec::new()
                    };
                    self.component_inst(&member, &root, &idx)
                        .and_then(|(inst, _)| self.inst_member(&inst, &p.name.name))
                }
                Some(Found::Class(c)) => self.class_member(&c, &p.name.name),
                None => None,
            };
        }
        match found {
            Some(Found::Component { member, root }) => {
                if let Some(v) = self.member_value(&member, &root, &[])
                    && let Some(e) = v.to_expr()
                {
                    let subs = match &parts[i].subscripts {
                        Some(s) => self.subscripts(s, sc)?,
                        None => Vec::new(),
                    };
                    return Ok(subscript(e, subs));
                }
                // A constant whose value has no literal form (an empty
                // array): its binding, translated where it was written.
                let mods = self.effective_mod(&member);
                if member.variability() == Some(ast::Variability::Constant)
                    && let Some(b) = mods.binding.filter(|_| !mods.broken)
                {
                    let e = self.binding_expr(&b)?;
                    let subs = match &parts[i].subscripts {
                        Some(s) => self.subscripts(s, sc)?,
                        None => Vec::new(),
                    };
                    return Ok(subscript(e, subs));
                }
                self.diags.push(Diagnostic::error(
                    codes::ER001,
                    format!("`{path}` is not a variable of the flat model"),
                    span,
                ));
                Err(())
            }
            Some(Found::Class(c)) => self.class_path_ref(c, &parts[i + 1..], sc, span),
            None => {
                let name = &parts[i].name;
                let mut d = Diagnostic::error(
                    codes::ER001,
                    format!("unknown name `{}`", name.name),
                    name.span,
                );
                let prefix = path.rsplit_once('.').map_or("", |p| p.0);
                let siblings = self
                    .nodes
                    .keys()
                    .filter_map(|k| {
                        let rest = if prefix.is_empty() {
                            Some(k.as_str())
                        } else {
                            k.strip_prefix(prefix).and_then(|r| r.strip_prefix('.'))
                        };
                        rest.filter(|r| !r.contains('.'))
                    })
                    .collect::<Vec<_>>();
                if let Some(best) = crate::did_you_mean(&name.name, siblings.into_iter()) {
                    d = d.with_hint(format!("did you mean `{best}`?"));
                }
                self.diags.push(d);
                Err(())
            }
        }
    }

    fn call(
        &mut self,
        r: &'a ast::ComponentRef,
        args: &'a ast::CallArguments,
        sc: &Scope<'a>,
        span: Span,
    ) -> R<flat::Expr> {
        let dotted: String = r
            .parts
            .iter()
            .map(|p| p.name.name.as_str())
            .collect::<Vec<_>>()
            .join(".");
        let first = &r.parts[0].name.name;
        let found = if r.global {
            self.lookup_global(first)
        } else {
            self.lookup_first(&sc.inst, first)
        };
        let Some(found) = found else {
            if crate::BUILTIN_FUNCTIONS.contains(&dotted.as_str())
                || dotted.starts_with("Connections.")
            {
                return self.builtin_call(&dotted, args, sc);
            }
            self.unknown_name(first, &sc.inst, r.parts[0].name.span, "function");
            return Err(());
        };
        let mut found = found;
        for (i, p) in r.parts[1..].iter().enumerate() {
            found = match found {
                Found::Class(c) => match self.class_member(&c, &p.name.name) {
                    Some(f) => f,
                    None => {
                        self.unknown_member(&c, &p.name.name, p.name.span);
                        return Err(());
                    }
                },
                Found::Component { member, root } => {
                    // `medium.f(...)`: a function of a component's class;
                    // through an `outer` component, of its `inner`, also
                    // for a local `inner outer` one (MLS 5.4).
                    let (member, root) =
                        if member.prefixes.outer && (!member.prefixes.inner || i == 0) {
                            self.find_inner(&member, &root).unwrap_or((member, root))
                        } else {
                            (member, root)
                        };
                    match self
                        .component_inst(&member, &root, &[])
                        .and_then(|(inst, _)| self.inst_member(&inst, &p.name.name))
                    {
                        Some(f) => f,
                        None => {
                            self.unsupported(&format!("calling `{dotted}`"), span);
                            return Err(());
                        }
                    }
                }
            };
        }
        match found {
            Found::Class(class) => {
                if let ClassBody::Builtin(_) = class.body {
                    // `Real(x)`, `Integer(e)`, `String(x)`: conversions.
                    return self.builtin_call(&class.qname, args, sc);
                }
                // `ensure_function` follows short definitions itself and
                // needs the name as written (an `outer function`).
                let written = class.clone();
                let class = self.resolve_short(class, span).ok_or(())?;
                let def = class.def().ok_or(())?;
                let fname = match def.kind {
                    ast::ClassKind::Function | ast::ClassKind::OperatorFunction => {
                        self.ensure_function(&written, span)?
                    }
                    ast::ClassKind::OperatorRecord => {
                        // MLS 14.2: a `'constructor'` function when the
                        // record has one, else the record constructor.
                        let (arguments, named, _) = self.call_arguments(args, sc)?;
                        self.register_record(&class, span)?;
                        let function = self
                            .overloaded_constructor(&class, &arguments, &named, sc, span)?
                            .unwrap_or_else(|| class.qname.clone());
                        return Ok(flat::Expr::Call {
                            function,
                            builtin: false,
                            arguments,
                            named,
                        });
                    }
                    ast::ClassKind::Record => {
                        self.register_record(&class, span)?;
                        class.qname.clone()
                    }
                    _ => {
                        // An external object's constructor (MLS 12.9.7).
                        match self.class_member(&class, "constructor") {
                            Some(Found::Class(ctor)) => self.ensure_function(&ctor, span)?,
                            _ => {
                                self.diags.push(Diagnostic::error(
                                    codes::ER003,
                                    format!(
                                        "`{dotted}` is a {}, not a function",
                                        def.kind.keyword()
                                    ),
                                    r.span,
                                ));
                                return Err(());
                            }
                        }
                    }
                };
                let (arguments, mut named, red) = self.call_arguments(args, sc)?;
                if red.is_none() {
                    self.instance_defaults(&class, &fname, arguments.len(), &mut named)?;
                }
                if let Some((iters, element)) = red {
                    return Ok(flat::Expr::Reduction {
                        function: flat::quote(&fname),
                        element: Box::new(element),
                        iterators: iters,
                    });
                }
                if let Some(v) = self.vectorized_call(&fname, &arguments, &named, sc) {
                    return Ok(v);
                }
                Ok(flat::Expr::Call {
                    function: fname,
                    builtin: false,
                    arguments,
                    named,
                })
            }
            Found::Component { member, root } => {
                // A functional argument inside a function (MLS 12.4.2).
                if root.kind == ScopeKind::Function {
                    let (arguments, named, _) = self.call_arguments(args, sc)?;
                    return Ok(flat::Expr::Call {
                        function: member.name.clone(),
                        builtin: false,
                        arguments,
                        named,
                    });
                }
                self.diags.push(Diagnostic::error(
                    codes::ER003,
                    format!("`{dotted}` is a component, not a function"),
                    r.span,
                ));
                Err(())
            }
        }
    }

    /// The inputs of a function whose (short) class definition modifies
    /// them with values of a component's instance, such as MultiBody's
    /// `world.gravityAcceleration(r)` with `gravityType = gravityType`,
    /// `mu = mu` of that `world`: those values are the inputs' defaults
    /// for calls through that instance (MLS 12.4.1, 7.2), so a call that
    /// does not give the input gets them as named arguments, translated
    /// in the instance (the flat function is shared by every instance).
    fn instance_defaults(
        &mut self,
        class: &ClassRef<'a>,
        fname: &str,
        n_positional: usize,
        named: &mut Vec<(String, flat::Expr)>,
    ) -> R<()> {
        let bound: Vec<(&String, &crate::modify::Binding<'a>)> = class
            .mods
            .subs
            .iter()
            .filter_map(|(n, m)| Some((n, m.binding.as_ref()?)))
            .filter(|(_, b)| b.scope.prefix.is_some() && b.index.is_empty())
            .collect();
        if bound.is_empty() {
            return Ok(());
        }
        let Some(Some(f)) = self.functions.get(fname) else {
            return Ok(());
        };
        let inputs: Vec<String> = f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Input)
            .map(|v| v.name.clone())
            .collect();
        for (name, b) in bound {
            let Some(pos) = inputs.iter().position(|i| i == name) else {
                continue;
            };
            if pos < n_positional || named.iter().any(|(n, _)| n == name) {
                continue;
            }
            let value = self.expr(b.expr, &Scope::new(&b.scope))?;
            named.push((name.clone(), value));
        }
        Ok(())
    }

    #[allow(clippy::type_complexity, reason = "a private helper's tuple")]
    fn call_arguments(
        &mut self,
        args: &'a ast::CallArguments,
        sc: &Scope<'a>,
    ) -> R<(
        Vec<flat::Expr>,
        Vec<(String, flat::Expr)>,
        Option<(Vec<(String, flat::Expr)>, flat::Expr)>,
    )> {
        if let Some(iters) = &args.iterators {
            let (its, inner) = self.iterators(iters, sc)?;
            let element = args.positional.first().ok_or(())?;
            let e = self.expr(element, &inner)?;
            return Ok((Vec::new(), Vec::new(), Some((its, e))));
        }
        let mut positional = Vec::new();
        for a in &args.positional {
            positional.push(self.expr(a, sc)?);
        }
        let mut named = Vec::new();
        for a in &args.named {
            named.push((a.name.name.clone(), self.expr(&a.value, sc)?));
        }
        Ok((positional, named, None))
    }

    fn builtin_call(
        &mut self,
        name: &str,
        args: &'a ast::CallArguments,
        sc: &Scope<'a>,
    ) -> R<flat::Expr> {
        if name == "getInstanceName" && args.positional.is_empty() && args.named.is_empty() {
            return Ok(flat::Expr::String(self.instance_name(sc)));
        }
        if name == "cardinality" {
            // Counts connections: a conditional connector is allowed here
            // as in `connect` (MLS 4.4.5, 3.7.4.3).
            let saved = std::mem::take(&mut self.conditional);
            let r = self.builtin_call_inner(name, args, sc);
            self.conditional = saved;
            return r;
        }
        self.builtin_call_inner(name, args, sc)
    }

    /// `getInstanceName()` (MLS 3.7.4.7): the name of the simulated model
    /// (its last identifier, as in the specification's example
    /// `Vehicle.engine.controller`) followed by the instance path of the
    /// component the call is in.
    fn instance_name(&self, sc: &Scope<'a>) -> String {
        let top = self
            .top
            .as_ref()
            .map(|t| t.qname.rsplit('.').next().unwrap_or(&t.qname).to_owned())
            .unwrap_or_default();
        match crate::Ctx::root_of(&sc.inst).prefix.as_deref() {
            Some(p) if !p.is_empty() => format!("{top}.{p}"),
            _ => top,
        }
    }

    fn builtin_call_inner(
        &mut self,
        name: &str,
        args: &'a ast::CallArguments,
        sc: &Scope<'a>,
    ) -> R<flat::Expr> {
        if let Some(iters) = &args.iterators {
            let element = args.positional.first().ok_or(())?;
            let r = self.expanded_if_needed(iters, element, sc, |this, sc| {
                let (its, inner) = this.iterators(iters, sc)?;
                let e = this.expr(element, &inner)?;
                Ok(flat::Expr::Reduction {
                    function: name.to_owned(),
                    element: Box::new(e),
                    iterators: its,
                })
            })?;
            // `sum(c[k] for k in 1:n)` of operator records (MLS 10.3.4.1).
            if name == "sum" && !self.op_classes.is_empty() {
                let array = match &r {
                    Ok(flat::Expr::Reduction { element: el, .. })
                        if matches!(self.ety(el, sc).base, crate::operators::Base::Record(_)) =>
                    {
                        match self.expand_iterations(element, iters, sc) {
                            Some(Ok(a)) => Some(a),
                            Some(Err(())) => return Err(()),
                            None => None,
                        }
                    }
                    Err(a) => Some(a.clone()),
                    _ => None,
                };
                if let Some(a) = array
                    && let Some(done) = self.overloaded_sum(&a, sc, element.span)
                {
                    return done;
                }
            }
            return match r {
                Ok(e) => Ok(e),
                // The reduction of the expanded iterations (MLS 10.3.4.1).
                Err(flat::Expr::Array(items)) if items.is_empty() => match name {
                    "sum" => Ok(flat::Expr::Integer(0)),
                    "product" => Ok(flat::Expr::Integer(1)),
                    _ => {
                        self.diags.push(Diagnostic::error(
                            codes::EI002,
                            format!("`{name}` reduction over an empty range (MLS 10.3.4.1)"),
                            element.span,
                        ));
                        Err(())
                    }
                },
                Err(array) => Ok(flat::Expr::Call {
                    function: name.to_owned(),
                    builtin: true,
                    arguments: vec![array],
                    named: Vec::new(),
                }),
            };
        }
        let mut arguments = Vec::new();
        for (k, a) in args.positional.iter().enumerate() {
            if k == 0
                && INSTANCE_ARGUMENTS.contains(&name)
                && let ast::ExprKind::Ref(r) = &a.kind
            {
                arguments.push(self.ref_expr(r, sc, true)?);
                continue;
            }
            if name == "Connections.branch"
                && k == 1
                && let ast::ExprKind::Ref(r) = &a.kind
            {
                arguments.push(self.ref_expr(r, sc, true)?);
                continue;
            }
            arguments.push(self.expr(a, sc)?);
        }
        let mut named = Vec::new();
        for a in &args.named {
            named.push((a.name.name.clone(), self.expr(&a.value, sc)?));
        }
        if name == "sum"
            && !self.op_classes.is_empty()
            && let [arg] = arguments.as_slice()
            && named.is_empty()
            && matches!(self.ety(arg, sc).base, crate::operators::Base::Record(_))
        {
            // The elements of a comprehension of operator records are
            // added one by one (MLS 10.3.4.1), so its range must evaluate.
            let mut array = arg.clone();
            if let Some(a) = args.positional.first()
                && let ast::ExprKind::Comprehension { element, indices } = &a.kind
            {
                match self.expand_iterations(element, indices, sc) {
                    Some(Ok(x)) => array = x,
                    Some(Err(())) => return Err(()),
                    None => {}
                }
            }
            let span = args.positional[0].span;
            if let Some(done) = self.overloaded_sum(&array, sc, span) {
                return done;
            }
        }
        if name == "String"
            && let Some(first) = args.positional.first()
            && let Some(f) = self.overloaded_string(&arguments, &named, sc, first.span)?
        {
            return Ok(flat::Expr::Call {
                function: f,
                builtin: false,
                arguments,
                named,
            });
        }
        // `sum(ports.m_flow)` over zero ports: the sum of an empty array
        // is zero and its product one (MLS 10.3.4), and `{}` is not an
        // expression.
        if let [flat::Expr::Array(items)] = arguments.as_slice()
            && items.is_empty()
            && named.is_empty()
        {
            match name {
                "sum" => return Ok(flat::Expr::Integer(0)),
                "product" => return Ok(flat::Expr::Integer(1)),
                _ => {}
            }
        }
        if !self.check_builtin_call(name, args, &arguments, sc) {
            return Err(());
        }
        Ok(flat::Expr::Call {
            function: name.to_owned(),
            builtin: true,
            arguments,
            named,
        })
    }

    // ── Equations ───────────────────────────────────────────────────────

    pub(crate) fn equation(
        &mut self,
        e: &'a ast::Equation,
        sc: &Scope<'a>,
        out: &mut Vec<flat::Equation>,
    ) {
        use ast::EquationKind as K;
        let span = e.span;
        match &e.kind {
            K::Simple { lhs, rhs } => {
                if let (Ok(l), Ok(r)) = (self.expr(lhs, sc), self.expr(rhs, sc)) {
                    if let flat::Expr::Tuple(items) = &l {
                        self.check_output_count(items.len(), &r, span);
                    }
                    out.push(flat::Equation {
                        kind: flat::EquationKind::Simple { lhs: l, rhs: r },
                        span,
                    });
                }
            }
            K::Connect { from, to } => self.connect(from, to, sc, span),
            K::If {
                branches,
                else_branch,
            } => {
                // A structural `if` with parameter conditions is resolved
                // here (MLS 8.3.4); otherwise it is kept.
                let mut chosen: Option<Option<&'a Vec<ast::Equation>>> = None;
                for b in branches {
                    match self.eval(&b.condition, sc).and_then(|v| v.as_bool()) {
                        Some(true) => {
                            chosen = Some(Some(&b.body));
                            break;
                        }
                        Some(false) => continue,
                        None => {
                            chosen = None;
                            break;
                        }
                    }
                }
                let all_false = branches
                    .iter()
                    .all(|b| self.eval(&b.condition, sc).and_then(|v| v.as_bool()) == Some(false));
                if all_false {
                    chosen = Some(else_branch.as_ref());
                }
                if let Some(body) = chosen {
                    for e in body.into_iter().flatten() {
                        self.equation(e, sc, out);
                    }
                    return;
                }
                let has_connect = branches.iter().any(|b| contains_connect(&b.body))
                    || else_branch.as_ref().is_some_and(|b| contains_connect(b));
                if has_connect {
                    let cond = &branches[0].condition;
                    self.diags.push(Diagnostic::error(
                        codes::EI002,
                        "cannot evaluate the condition of an `if` with `connect` inside (MLS 8.3.4 needs a parameter expression)",
                        cond.span,
                    ));
                    return;
                }
                let mut fb = Vec::new();
                for b in branches {
                    let Ok(c) = self.expr(&b.condition, sc) else {
                        return;
                    };
                    self.check_condition(&c, sc, b.condition.span);
                    let mut body = Vec::new();
                    for e in &b.body {
                        self.equation(e, sc, &mut body);
                    }
                    fb.push((c, body));
                }
                let mut eb = Vec::new();
                for e in else_branch.iter().flatten() {
                    self.equation(e, sc, &mut eb);
                }
                out.push(flat::Equation {
                    kind: flat::EquationKind::If {
                        branches: fb,
                        else_branch: eb,
                    },
                    span,
                });
            }
            K::For { indices, body } => self.for_equation(indices, body, sc, out, span),
            K::When { branches } => {
                let mut fb = Vec::new();
                for b in branches {
                    let Ok(c) = self.expr(&b.condition, sc) else {
                        return;
                    };
                    let mut body = Vec::new();
                    for e in &b.body {
                        self.equation(e, sc, &mut body);
                    }
                    fb.push((c, body));
                }
                out.push(flat::Equation {
                    kind: flat::EquationKind::When { branches: fb },
                    span,
                });
            }
            K::Call {
                function,
                arguments,
            } => {
                let name: String = function
                    .parts
                    .iter()
                    .map(|p| p.name.name.as_str())
                    .collect::<Vec<_>>()
                    .join(".");
                if name.starts_with("Connections.") {
                    if let Ok(flat::Expr::Call { arguments, .. }) =
                        self.builtin_call(&name, arguments, sc)
                    {
                        self.graph.record(&name, arguments, span);
                    }
                    return;
                }
                if let Ok(flat::Expr::Call {
                    function,
                    arguments,
                    named,
                    ..
                }) = self.call(function, arguments, sc, span)
                {
                    if function == "assert" {
                        self.check_assert(&arguments, sc, span);
                    }
                    out.push(flat::Equation {
                        kind: flat::EquationKind::Call {
                            function,
                            arguments,
                            named,
                        },
                        span,
                    });
                }
            }
        }
    }

    /// A `for`-equation is kept as a loop when it can be (MLS 8.3.2
    /// defines it by its expansion, which a later phase may do); it is
    /// unrolled here when it holds `connect` or its body indexes an array
    /// of components with the iterator, since the flat model has no
    /// arrays of components.
    fn for_equation(
        &mut self,
        indices: &'a [ast::ForIndex],
        body: &'a [ast::Equation],
        sc: &Scope<'a>,
        out: &mut Vec<flat::Equation>,
        span: Span,
    ) {
        if !self.check_for_ranges(indices, sc, true) {
            return;
        }
        let outer = std::mem::replace(&mut self.need_unroll, false);
        if !contains_connect(body) {
            // Try to keep the loop.
            let mark = self.diags.len();
            if let Ok((iters, inner)) = self.iterators(indices, sc) {
                let mut fb = Vec::new();
                for e in body {
                    self.equation(e, &inner, &mut fb);
                }
                if !self.need_unroll {
                    self.need_unroll = outer;
                    out.push(flat::Equation {
                        kind: flat::EquationKind::For {
                            iterators: iters,
                            body: fb,
                        },
                        span,
                    });
                    return;
                }
            }
            if !self.need_unroll {
                self.need_unroll = outer;
                return;
            }
            self.diags.truncate(mark);
            self.need_unroll = false;
        }
        self.unroll(indices, body, sc, out);
        self.need_unroll |= outer;
    }

    fn unroll(
        &mut self,
        indices: &'a [ast::ForIndex],
        body: &'a [ast::Equation],
        sc: &Scope<'a>,
        out: &mut Vec<flat::Equation>,
    ) {
        let Some((first, rest)) = indices.split_first() else {
            for e in body {
                self.equation(e, sc, out);
            }
            return;
        };
        let Some(range) = &first.range else {
            self.unsupported("a `for` iterator without range (MLS 10.4.1.1)", first.span);
            return;
        };
        let Some(Value::Array(values)) = self.eval(range, sc) else {
            self.diags.push(Diagnostic::error(
                codes::EI002,
                "cannot evaluate the range of a `for` loop that must be unrolled (MLS 8.3.2)",
                range.span,
            ));
            // A range that depends on an enclosing loop's iterator
            // evaluates once that loop is unrolled.
            if sc.iters.iter().any(|(_, v)| v.is_none()) {
                self.need_unroll = true;
            }
            return;
        };
        for v in values {
            let mut inner = sc.clone();
            inner.iters.push((first.name.name.clone(), Some(v)));
            self.unroll(rest, body, &inner, out);
        }
    }

    fn connect(
        &mut self,
        from: &'a ast::ComponentRef,
        to: &'a ast::ComponentRef,
        sc: &Scope<'a>,
        span: Span,
    ) {
        if !self.check_connect_argument(from, sc) || !self.check_connect_argument(to, sc) {
            return;
        }
        let Some(a) = self.connector_paths(from, sc) else {
            return;
        };
        let Some(b) = self.connector_paths(to, sc) else {
            return;
        };
        if a.is_empty() || b.is_empty() {
            // A disabled conditional connector (MLS 4.4.5).
            return;
        }
        if a.len() != b.len() {
            self.diags.push(Diagnostic::error(
                codes::EF001,
                format!(
                    "`connect` of arrays of different sizes ({} and {}: `{}` and `{}`)",
                    a.len(),
                    b.len(),
                    a.first().map_or(String::new(), |p| element_name(p)),
                    b.first().map_or(String::new(), |p| element_name(p))
                ),
                span,
            ));
            return;
        }
        // A member of an expandable connector of this instance is part of
        // an outside connector (MLS 9.1.3, 9.2).
        let prefix = crate::Ctx::root_of(&sc.inst)
            .prefix
            .clone()
            .unwrap_or_default();
        let first_path = |r: &ast::ComponentRef| {
            let first = &r.parts[0].name.name;
            if prefix.is_empty() {
                first.clone()
            } else {
                format!("{prefix}.{first}")
            }
        };
        let bus = |r: &ast::ComponentRef| r.parts.len() > 1 && self.is_expandable(&first_path(r));
        // A connector of this instance, or a connector inside one (e.g.
        // `plug_p.pin[j]` of a polyphase plug), is an outside connector
        // (MLS 9.1.2).
        let own_connector = |r: &ast::ComponentRef| self.connector_paths.contains(&first_path(r));
        let a_outside = from.parts.len() == 1 || bus(from) || own_connector(from);
        let b_outside = to.parts.len() == 1 || bus(to) || own_connector(to);
        for (pa, pb) in a.into_iter().zip(b) {
            if !self.expandable.is_empty() && !self.expandable_pair(&pa, &pb, span) {
                continue;
            }
            self.connections.push(Connection {
                a: pa,
                b: pb,
                a_outside,
                b_outside,
                span,
            });
        }
    }

    /// The flat paths of the connectors a `connect` argument names (several
    /// for an array of connectors); empty for a disabled one.
    fn connector_paths(&mut self, r: &'a ast::ComponentRef, sc: &Scope<'a>) -> Option<Vec<String>> {
        let prefix = crate::Ctx::root_of(&sc.inst)
            .prefix
            .clone()
            .unwrap_or_default();
        let mut paths = vec![prefix];
        for (i, part) in r.parts.iter().enumerate() {
            let mut next = Vec::new();
            for p in &paths {
                let mut path = if p.is_empty() {
                    part.name.name.clone()
                } else {
                    format!("{p}.{}", part.name.name)
                };
                // A local `inner outer` element: its outer part (MLS 5.4).
                if i == 0
                    && let Some(t) = self.outer_parts.get(&path)
                {
                    path = t.clone();
                }
                let mut guard = 0;
                while let Some(Node::Alias(t)) = self.nodes.get(&path) {
                    path = t.clone();
                    guard += 1;
                    if guard > 16 {
                        break;
                    }
                }
                if self.disabled.contains(&path) {
                    continue;
                }
                match self.nodes.get(&path) {
                    Some(Node::Array { dims }) => {
                        let dims = dims.clone();
                        let idx: Vec<Vec<usize>> = match &part.subscripts {
                            Some(s) => {
                                let mut sets = Vec::new();
                                for (k, sub) in s.iter().enumerate() {
                                    match sub {
                                        ast::Subscript::Colon { .. } => {
                                            sets.push((1..=dims[k]).collect::<Vec<_>>())
                                        }
                                        ast::Subscript::Expr(e) => match self.eval(e, sc) {
                                            Some(Value::Int(i)) => sets.push(vec![i as usize]),
                                            Some(Value::Array(items)) => sets.push(
                                                items
                                                    .iter()
                                                    .filter_map(|v| v.as_i64().map(|i| i as usize))
                                                    .collect(),
                                            ),
                                            _ => {
                                                self.diags.push(Diagnostic::error(
                                                    codes::EI002,
                                                    "cannot evaluate the index of a connector in `connect`",
                                                    e.span,
                                                ));
                                                return None;
                                            }
                                        },
                                    }
                                }
                                for &d in &dims[s.len().min(dims.len())..] {
                                    sets.push((1..=d).collect());
                                }
                                cartesian(&sets)
                            }
                            None => crate::instantiate::index_tuples(&dims),
                        };
                        for t in idx {
                            let s: Vec<String> = t.iter().map(usize::to_string).collect();
                            next.push(format!("{path}[{}]", s.join(",")));
                        }
                    }
                    Some(&Node::Var(v)) => {
                        // A primitive array connector is an array of scalar
                        // connectors, connected element-wise (MLS 9.1), so
                        // `connect(sensor.i, i)` with `sensor[3]` and
                        // `RealOutput i[3]` pairs `sensor[k].i` with `i[k]`.
                        let dims: Option<Vec<usize>> = self.vars[v]
                            .dims
                            .iter()
                            .map(|d| match d {
                                flat::Dim::Fixed(n) => usize::try_from(*n).ok(),
                                _ => None,
                            })
                            .collect();
                        let Some(dims) = dims else {
                            next.push(path);
                            continue;
                        };
                        let mut sets = Vec::new();
                        for (k, sub) in part.subscripts.iter().flatten().enumerate() {
                            let full = (1..=dims.get(k).copied().unwrap_or(0)).collect();
                            match sub {
                                ast::Subscript::Colon { .. } => sets.push(full),
                                ast::Subscript::Expr(e) => match self.eval(e, sc) {
                                    Some(Value::Int(i)) if i >= 1 => sets.push(vec![i as usize]),
                                    Some(Value::Array(items)) => sets.push(
                                        items
                                            .iter()
                                            .filter_map(|v| v.as_i64().map(|i| i as usize))
                                            .collect(),
                                    ),
                                    _ => {
                                        self.diags.push(Diagnostic::error(
                                            codes::EI002,
                                            "cannot evaluate the index of a connector in `connect`",
                                            r.span,
                                        ));
                                        return None;
                                    }
                                },
                            }
                        }
                        let given = part.subscripts.as_ref().map_or(0, Vec::len);
                        for &d in &dims[given.min(dims.len())..] {
                            sets.push((1..=d).collect());
                        }
                        if sets.is_empty() {
                            next.push(path);
                            continue;
                        }
                        for t in cartesian(&sets) {
                            let s: Vec<String> = t.iter().map(usize::to_string).collect();
                            next.push(format!("{path}#{}", s.join(",")));
                        }
                    }
                    Some(_) => next.push(path),
                    // An undeclared member of an expandable connector: it
                    // is added by `connect` (MLS 9.1.3).
                    None if self.is_expandable(p) => {
                        if part.subscripts.is_some() {
                            self.unsupported(
                                "an array element added to an expandable connector (MLS 9.1.3)",
                                r.span,
                            );
                            return None;
                        }
                        next.push(path);
                    }
                    None => {
                        self.diags.push(Diagnostic::error(
                            codes::EF001,
                            format!(
                                "`connect` argument `{}` is not a connector of the model",
                                r.parts
                                    .iter()
                                    .map(|p| p.name.name.as_str())
                                    .collect::<Vec<_>>()
                                    .join(".")
                            ),
                            r.span,
                        ));
                        return None;
                    }
                }
            }
            paths = next;
        }
        Some(paths)
    }

    // ── Statements ──────────────────────────────────────────────────────

    pub(crate) fn statements(
        &mut self,
        stmts: &'a [ast::Statement],
        sc: &Scope<'a>,
    ) -> Vec<flat::Statement> {
        let mut out = Vec::new();
        for s in stmts {
            if let ast::StatementKind::For { indices, body } = &s.kind {
                self.for_statement(indices, body, sc, s.span, &mut out);
            } else if let Ok(s) = self.statement(s, sc) {
                out.push(s);
            }
        }
        out
    }

    /// A `for`-statement is kept as a loop unless its body indexes an
    /// array of components with the iterator; then it is unrolled, which
    /// executes the same assignments in the same order (MLS 11.2.2.1),
    /// unless a `break` leaves it.
    fn for_statement(
        &mut self,
        indices: &'a [ast::ForIndex],
        body: &'a [ast::Statement],
        sc: &Scope<'a>,
        span: Span,
        out: &mut Vec<flat::Statement>,
    ) {
        if !self.check_for_ranges(indices, sc, false) {
            return;
        }
        let outer = std::mem::replace(&mut self.need_unroll, false);
        let mark = self.diags.len();
        if let Ok((iterators, inner)) = self.iterators(indices, sc) {
            let body = self.statements(body, &inner);
            if !self.need_unroll {
                self.need_unroll = outer;
                out.push(flat::Statement {
                    kind: flat::StatementKind::For { iterators, body },
                    span,
                });
                return;
            }
        }
        if !self.need_unroll || breaks(body) {
            self.need_unroll |= outer;
            return;
        }
        let kept = self.diags.split_off(mark);
        self.need_unroll = false;
        let mut unrolled = Vec::new();
        if self.unroll_statements(indices, body, sc, &mut unrolled) && !self.need_unroll {
            self.need_unroll = outer;
            out.extend(unrolled);
        } else {
            self.diags.truncate(mark);
            self.diags.extend(kept);
            self.need_unroll = true;
        }
    }

    /// The body of a `for`-statement for every evaluated iteration;
    /// `false` when a range does not evaluate.
    fn unroll_statements(
        &mut self,
        indices: &'a [ast::ForIndex],
        body: &'a [ast::Statement],
        sc: &Scope<'a>,
        out: &mut Vec<flat::Statement>,
    ) -> bool {
        let Some((first, rest)) = indices.split_first() else {
            out.extend(self.statements(body, sc));
            return true;
        };
        let Some(Value::Array(values)) = first.range.as_ref().and_then(|r| self.eval(r, sc)) else {
            return false;
        };
        for v in values {
            let mut inner = sc.clone();
            inner.iters.push((first.name.name.clone(), Some(v)));
            if !self.unroll_statements(rest, body, &inner, out) {
                return false;
            }
        }
        true
    }

    fn statement(&mut self, s: &'a ast::Statement, sc: &Scope<'a>) -> R<flat::Statement> {
        use ast::StatementKind as K;
        let kind = match &s.kind {
            K::Assignment { target, value } => flat::StatementKind::Assignment {
                target: self.ref_expr(target, sc, true)?,
                value: self.expr(value, sc)?,
            },
            K::Call {
                function,
                arguments,
            } => match self.call(function, arguments, sc, s.span)? {
                flat::Expr::Call {
                    function,
                    arguments,
                    named,
                    ..
                } => {
                    if function == "assert" {
                        self.check_assert(&arguments, sc, s.span);
                    }
                    flat::StatementKind::Call {
                        function,
                        arguments,
                        named,
                    }
                }
                _ => return Err(()),
            },
            K::MultiAssignment {
                targets,
                function,
                arguments,
            } => {
                let mut ts = Vec::new();
                for t in targets {
                    ts.push(match t {
                        Some(t) => Some(self.expr(t, sc)?),
                        None => None,
                    });
                }
                let value = self.call(function, arguments, sc, s.span)?;
                self.check_output_count(ts.len(), &value, s.span);
                flat::StatementKind::MultiAssignment { targets: ts, value }
            }
            K::Break => flat::StatementKind::Break,
            K::Return => flat::StatementKind::Return,
            K::If {
                branches,
                else_branch,
            } => {
                let mut fb = Vec::new();
                for b in branches {
                    let c = self.expr(&b.condition, sc)?;
                    self.check_condition(&c, sc, b.condition.span);
                    fb.push((c, self.statements(&b.body, sc)));
                }
                flat::StatementKind::If {
                    branches: fb,
                    else_branch: else_branch
                        .as_ref()
                        .map(|b| self.statements(b, sc))
                        .unwrap_or_default(),
                }
            }
            K::For { indices, body } => {
                let (iters, inner) = self.iterators(indices, sc)?;
                flat::StatementKind::For {
                    iterators: iters,
                    body: self.statements(body, &inner),
                }
            }
            K::While { condition, body } => {
                let c = self.expr(condition, sc)?;
                self.check_condition(&c, sc, condition.span);
                flat::StatementKind::While {
                    condition: c,
                    body: self.statements(body, sc),
                }
            }
            K::When { branches } => {
                let mut fb = Vec::new();
                for b in branches {
                    let c = self.expr(&b.condition, sc)?;
                    fb.push((c, self.statements(&b.body, sc)));
                }
                flat::StatementKind::When { branches: fb }
            }
        };
        Ok(flat::Statement { kind, span: s.span })
    }

    // ── Functions ───────────────────────────────────────────────────────

    /// Flattens the function `class` once; returns its flat name.
    pub(crate) fn ensure_function(&mut self, class: &ClassRef<'a>, span: Span) -> R<String> {
        let outer = self.declared_outer(class);
        let class = self.resolve_short(class.clone(), span).ok_or(())?;
        let qname = class.qname.clone();
        if self.functions.contains_key(&qname) {
            return Ok(qname);
        }
        self.functions.insert(qname.clone(), None);
        let def = class.def().ok_or(())?;
        let inst = self
            .new_inst(&class, Some(String::new()), ScopeKind::Function)
            .ok_or(())?;
        let variables = self.function_variables(&inst).unwrap_or_default();
        let members = self.members(&inst);
        self.check_function(&inst, &members, span, outer);
        let sc = Scope::new(&inst);
        let mut algorithms = Vec::new();
        let mut external = None;
        let mut annotation = None;
        let parts: Vec<InstRef<'a>> = members
            .parts
            .iter()
            .rev()
            .cloned()
            .chain(std::iter::once(inst.clone()))
            .collect();
        for part in &parts {
            let psc = Scope::new(part);
            let _ = &sc;
            if let ast::ClassBody::Long(l) = &part.def.body {
                for s in &l.composition.sections {
                    if let ast::Section::Algorithm { statements, .. } = s {
                        self.check_section(part, s, true);
                        algorithms.push(self.statements(statements, &psc));
                    }
                }
                if let Some(ext) = &l.composition.external {
                    external = Some(self.external(ext, &psc));
                }
                if let Some(a) = &l.composition.annotation
                    && let Some(text) = selected_annotation(
                        a,
                        &[
                            "derivative",
                            "inverse",
                            "Inline",
                            "LateInline",
                            "smoothOrder",
                            "InlineAfterIndexReduction",
                            "GenerateEvents",
                        ],
                    )
                {
                    annotation = Some(text);
                }
            }
        }
        let f = flat::Function {
            name: qname.clone(),
            impure: def.purity == Some(ast::Purity::Impure),
            variables,
            algorithms,
            external,
            annotation,
            span: def.span,
        };
        self.functions.insert(qname.clone(), Some(f));
        Ok(qname)
    }

    fn external(&mut self, ext: &'a ast::External, sc: &Scope<'a>) -> flat::External {
        let (output, function, arguments) = match &ext.call {
            Some(call) => {
                let output = call
                    .output
                    .as_ref()
                    .and_then(|o| self.ref_expr(o, sc, true).ok());
                let args = call
                    .arguments
                    .iter()
                    .filter_map(|a| self.expr(a, sc).ok())
                    .collect();
                (output, Some(call.function.name.clone()), args)
            }
            None => (None, None, Vec::new()),
        };
        flat::External {
            language: ext.language.as_ref().map(|l| l.raw.clone()),
            output,
            function,
            arguments,
            annotation: ext.annotation.as_ref().and_then(|a| {
                selected_annotation(
                    a,
                    &["Library", "Include", "IncludeDirectory", "LibraryDirectory"],
                )
            }),
        }
    }

    /// The components of a function or record, as flat variables named by
    /// their simple names.
    pub(crate) fn function_variables(&mut self, inst: &InstRef<'a>) -> R<Vec<flat::Variable>> {
        let members = self.members(inst);
        // An input's binding is a default for a missing argument (MLS
        // 12.4.1), not its value: a size that reads an input with a
        // default (`fA[n, if size(phases, 1) == 0 then 2 else 3]` with
        // `phases[:] = fill(0.0, 0)`) depends on the call.
        let defaults: Vec<String> = members
            .list
            .iter()
            .filter_map(|m| match m {
                Member::Component(c)
                    if c.causality() == Some(ast::Causality::Input)
                        && c.modifier.binding.is_some() =>
                {
                    Some(c.name.clone())
                }
                _ => None,
            })
            .collect();
        let mut out = Vec::new();
        for m in &members.list {
            let Member::Component(c) = m else { continue };
            let Some((class, tdims)) = self.type_dims(c) else {
                self.lookup_class_name(&c.clause.type_name, &c.type_scope, false);
                continue;
            };
            let Ok(ty) = self.value_type(&class, c.decl.span) else {
                continue;
            };
            let sc = Scope::new(&c.owner);
            let mut masked = Scope::new(&c.owner);
            for d in &defaults {
                masked
                    .iters
                    .push((d.clone(), Some(crate::eval::Value::Undef)));
            }
            let mut dims = Vec::new();
            for s in c.subscripts() {
                dims.push(match s {
                    ast::Subscript::Colon { .. } => flat::Dim::Colon,
                    ast::Subscript::Expr(e) => match self.eval_dim(e, &masked) {
                        Some(n) => flat::Dim::Fixed(n as u64),
                        None => match self.expr(e, &sc) {
                            Ok(x) => flat::Dim::Expr(x),
                            Err(()) => continue,
                        },
                    },
                });
            }
            dims.extend(tdims.into_iter().map(|d| flat::Dim::Fixed(d as u64)));
            let mods = crate::modify::Mod::merge(&c.modifier, &class.mods);
            let binding = match &mods.binding {
                Some(b) if !mods.broken => self.binding_expr(b).ok(),
                _ => self.field_binding(&ty, &mods),
            };
            let mut attributes = Vec::new();
            for (n, m) in &mods.subs {
                if crate::instantiate::ATTRIBUTES.contains(&n.as_str())
                    && let Some(b) = &m.binding
                    && let Ok(e) = self.binding_expr(b)
                {
                    attributes.push((n.clone(), e));
                }
            }
            let causality = c.causality().or_else(|| self.short_causality(c));
            out.push(flat::Variable {
                name: c.name.clone(),
                ty,
                dims,
                variability: match c.variability() {
                    Some(ast::Variability::Constant) => flat::Variability::Constant,
                    Some(ast::Variability::Parameter) => flat::Variability::Parameter,
                    Some(ast::Variability::Discrete) => flat::Variability::Discrete,
                    None => flat::Variability::Continuous,
                },
                // A redeclaration keeps the original's direction (MLS 7.3)
                // and `type T = output Real` gives one (MLS 4.5.1).
                causality: match causality {
                    Some(ast::Causality::Input) => flat::Causality::Input,
                    Some(ast::Causality::Output) => flat::Causality::Output,
                    None => flat::Causality::None,
                },
                connector: None,
                is_final: false,
                evaluate: evaluate_annotation(&c.decl.description),
                protected: c.protected,
                binding,
                attributes,
                description: crate::instantiate::description(&c.decl.description.strings),
                span: c.decl.span,
            });
        }
        // Protected variables last, so the printer needs one `protected`.
        out.sort_by_key(|v| v.protected);
        Ok(out)
    }
}

impl<'a> Ctx<'a> {
    /// `output Complex result(re = re, im = im)`: a record variable of a
    /// function whose modifiers bind its fields has the record
    /// constructor of those fields as its binding (MLS 12.6, 7.2), when
    /// every field without a default is bound.
    fn field_binding(
        &mut self,
        ty: &flat::Type,
        mods: &crate::modify::Mod<'a>,
    ) -> Option<flat::Expr> {
        let flat::Type::Record(name) = ty else {
            return None;
        };
        let mut named = Vec::new();
        for (n, m) in &mods.subs {
            if let Some(b) = &m.binding
                && !m.broken
            {
                named.push((n.clone(), self.binding_expr(b).ok()?));
            }
        }
        if named.is_empty() {
            return None;
        }
        let Some(flat::TypeDef::Record { fields, .. }) = self.types.get(name) else {
            return None;
        };
        let complete = fields
            .iter()
            .all(|f| f.binding.is_some() || named.iter().any(|(n, _)| *n == f.name));
        let known = named
            .iter()
            .all(|(n, _)| fields.iter().any(|f| f.name == *n));
        (complete && known).then(|| flat::Expr::Call {
            function: name.clone(),
            builtin: false,
            arguments: Vec::new(),
            named,
        })
    }
}

/// The field `name` (element `sel` of it) of a record value, or of each
/// record of an array of records (`fluidConstants[:].molarMass`, MLS 10.6.1).
fn field_value(v: Value, name: &str, sel: &[usize]) -> Option<Value> {
    match v {
        Value::Record(fields) => {
            let mut f = fields.into_iter().find(|(n, _)| n == name)?.1;
            for &k in sel {
                f = match f {
                    Value::Array(items) => items.into_iter().nth(k.checked_sub(1)?)?,
                    _ => return None,
                };
            }
            Some(f)
        }
        Value::Array(items) => Some(Value::Array(
            items
                .into_iter()
                .map(|x| field_value(x, name, sel))
                .collect::<Option<_>>()?,
        )),
        _ => None,
    }
}

/// Whether a loop body has a `break` that leaves this loop.
/// An expanded array constructor; over an empty range it is
/// `fill(0.0, 0)`, since `{}` is not an expression (MLS 10.4) and the Flat
/// IR has no typed empty array (the element type is taken as Real).
fn empty_array(expanded: flat::Expr) -> flat::Expr {
    match expanded {
        flat::Expr::Array(items) if items.is_empty() => flat::Expr::Call {
            function: "fill".into(),
            builtin: true,
            arguments: vec![flat::Expr::Real(0.0), flat::Expr::Integer(0)],
            named: Vec::new(),
        },
        e => e,
    }
}

/// `x#2` (element 2 of the primitive array connector `x`) as `x[2]`.
fn element_name(path: &str) -> String {
    match path.split_once('#') {
        Some((v, i)) => format!("{v}[{i}]"),
        None => path.to_owned(),
    }
}

fn breaks(stmts: &[ast::Statement]) -> bool {
    stmts.iter().any(|s| match &s.kind {
        ast::StatementKind::Break => true,
        ast::StatementKind::If {
            branches,
            else_branch,
        } => branches.iter().any(|b| breaks(&b.body)) || else_branch.as_deref().is_some_and(breaks),
        ast::StatementKind::When { branches } => branches.iter().any(|b| breaks(&b.body)),
        _ => false,
    })
}

fn cartesian(sets: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new()];
    for s in sets {
        let mut next = Vec::new();
        for t in &out {
            for &i in s {
                let mut t = t.clone();
                t.push(i);
                next.push(t);
            }
        }
        out = next;
    }
    out
}

/// `R(field = value, …)` for a record value whose fields are all literals
/// (arrays of literals included); `None` when one is not (a nested record).
fn record_constructor(record: &str, fields: &[(String, Value)]) -> Option<flat::Expr> {
    let named = fields
        .iter()
        .map(|(n, v)| Some((n.clone(), v.to_expr()?)))
        .collect::<Option<Vec<_>>>()?;
    Some(flat::Expr::Call {
        function: record.to_owned(),
        builtin: false,
        arguments: Vec::new(),
        named,
    })
}
