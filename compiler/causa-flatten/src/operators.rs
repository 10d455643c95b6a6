//! Operator overloading (MLS 14): binary and unary operators, `String` and
//! constructor calls on `operator record` values become calls of the
//! operator functions, under their qualified names
//! (`Complex.'+'`, `Complex.'-'.subtract`).
//!
//! The flattener has no general type checker, so this module infers just
//! enough of a translated expression's type ([`ETy`]: a base type and the
//! number of array dimensions) to match the operator functions' inputs
//! (MLS 14.1). Record-typed model variables stay split into fields; the
//! flat model only holds the resolved function calls.
//!
//! Invariants:
//! - An operation without an operator-record operand is left as it is.
//! - A failed or ambiguous resolution is a diagnostic naming the operator
//!   and the record, never a guess.

use crate::Ctx;
use crate::eval::Scope;
use crate::lookup::{ClassBody, ClassRef, CompMember, Found, Member, Prim, ScopeKind};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast::{BinaryOp, UnaryOp};
use causa_ir::{ast, flat};
use std::rc::Rc;

type R<T> = Result<T, ()>;

/// The element type of a value, as far as operator matching needs it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Base {
    Real,
    Int,
    Bool,
    Str,
    Enum,
    /// A record, by the qualified name of the operator record it is (an
    /// alias by short class definition is its base class, MLS 14) or of
    /// the plain record class.
    Record(String),
    /// Not inferred here; matches any non-record input.
    Unknown,
}

/// A base type and the number of array dimensions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct ETy {
    pub base: Base,
    pub dims: usize,
}

impl ETy {
    fn scalar(base: Base) -> ETy {
        ETy { base, dims: 0 }
    }

    fn unknown() -> ETy {
        ETy::scalar(Base::Unknown)
    }

    fn record(&self) -> Option<&str> {
        match &self.base {
            Base::Record(r) => Some(r),
            _ => None,
        }
    }

    fn element(&self) -> ETy {
        ETy {
            base: self.base.clone(),
            dims: 0,
        }
    }
}

/// The inputs of a function, for matching (MLS 14.1).
pub(crate) struct Sig {
    /// Name, type and whether the input has a default value.
    inputs: Vec<(String, ETy, bool)>,
}

/// A candidate operator function with the constructor conversions its
/// arguments need (MLS 14.4 item 3).
struct Pick<'a> {
    function: ClassRef<'a>,
    convert: [Option<ClassRef<'a>>; 2],
}

/// Whether an argument of type `arg` may be passed to an input of type
/// `input` (MLS 14.1 with the coercion of MLS 10.6.13: an Integer argument
/// for a Real input, not the reverse).
fn arg_matches(arg: &ETy, input: &ETy) -> bool {
    match (&arg.base, &input.base) {
        (Base::Unknown, Base::Record(_)) => false,
        (Base::Unknown, _) => true,
        _ if arg.dims != input.dims => false,
        (Base::Record(a), Base::Record(b)) => a == b,
        (Base::Int, Base::Real | Base::Int) => true,
        (Base::Real, Base::Real) => true,
        (a, b) => a == b && !matches!(a, Base::Unknown),
    }
}

/// A valid match of positional and named arguments (MLS 14.1): every
/// input gets a value from a positional argument, a named one or its
/// default, and the types match.
fn valid_match(sig: &Sig, positional: &[ETy], named: &[(String, ETy)]) -> bool {
    if positional.len() > sig.inputs.len() {
        return false;
    }
    let mut given = vec![false; sig.inputs.len()];
    for (k, a) in positional.iter().enumerate() {
        if !arg_matches(a, &sig.inputs[k].1) {
            return false;
        }
        given[k] = true;
    }
    for (n, a) in named {
        let Some(k) = sig.inputs.iter().position(|(i, _, _)| i == n) else {
            return false;
        };
        if given[k] || !arg_matches(a, &sig.inputs[k].1) {
            return false;
        }
        given[k] = true;
    }
    sig.inputs
        .iter()
        .zip(&given)
        .all(|((_, _, default), g)| *g || *default)
}

/// The operator class name of a binary operator (MLS 14.4); the
/// element-wise operators use the scalar operator.
fn binary_name(op: BinaryOp) -> &'static str {
    match op {
        BinaryOp::Add | BinaryOp::ElemAdd => "'+'",
        BinaryOp::Sub | BinaryOp::ElemSub => "'-'",
        BinaryOp::Mul | BinaryOp::ElemMul => "'*'",
        BinaryOp::Div | BinaryOp::ElemDiv => "'/'",
        BinaryOp::Pow | BinaryOp::ElemPow => "'^'",
        BinaryOp::Eq => "'=='",
        BinaryOp::Ne => "'<>'",
        BinaryOp::Lt => "'<'",
        BinaryOp::Le => "'<='",
        BinaryOp::Gt => "'>'",
        BinaryOp::Ge => "'>='",
        BinaryOp::And => "'and'",
        BinaryOp::Or => "'or'",
    }
}

/// Number of subscripts that select one index (and so drop a dimension).
fn scalar_subscripts(subs: &[flat::Subscript]) -> usize {
    subs.iter()
        .filter(|s| match s {
            flat::Subscript::Colon => false,
            flat::Subscript::Expr(e) => !matches!(
                e,
                flat::Expr::Range { .. } | flat::Expr::Array(_) | flat::Expr::Comprehension { .. }
            ),
        })
        .count()
}

fn call(function: String, arguments: Vec<flat::Expr>) -> flat::Expr {
    flat::Expr::Call {
        function,
        builtin: false,
        arguments,
        named: Vec::new(),
    }
}

impl<'a> Ctx<'a> {
    /// The operator record a class is (its base class for an alias by a
    /// short class definition, MLS 14), by qualified name; `None` for
    /// other classes. `class` has its short definitions followed.
    pub(crate) fn op_record(&mut self, class: &ClassRef<'a>) -> Option<String> {
        let def = class.def()?;
        if def.kind != ast::ClassKind::OperatorRecord {
            return None;
        }
        if let Some(b) = self.op_bases.get(&class.qname) {
            return b.clone();
        }
        // After short classes are followed the body and scope are the
        // base class's; its own name comes from its enclosing scope.
        let qname = match &class.scope {
            Some(s) => format!("{}.{}", Ctx::root_of(s).qname, def.name.name),
            None => def.name.name.clone(),
        };
        self.op_classes
            .entry(qname.clone())
            .or_insert_with(|| ClassRef {
                body: class.body,
                qname: qname.clone(),
                scope: class.scope.clone(),
                mods: Default::default(),
            });
        self.op_bases
            .insert(class.qname.clone(), Some(qname.clone()));
        self.op_bases.insert(qname.clone(), Some(qname.clone()));
        Some(qname)
    }

    /// A flat record type name as the operator record it is.
    fn normal_record(&self, name: &str) -> String {
        match self.op_bases.get(name) {
            Some(Some(b)) => b.clone(),
            _ => name.to_owned(),
        }
    }

    fn class_base(&mut self, class: &ClassRef<'a>) -> Base {
        match class.body {
            ClassBody::Builtin(p) => match p {
                Prim::Real => Base::Real,
                Prim::Integer => Base::Int,
                Prim::Boolean => Base::Bool,
                Prim::String => Base::Str,
                Prim::StateSelect | Prim::AssertionLevel => Base::Enum,
                Prim::Clock | Prim::ExternalObject => Base::Unknown,
            },
            ClassBody::Ast(def) => {
                if let ast::ClassBody::Enumeration(_) = &def.body {
                    return Base::Enum;
                }
                for (e, _) in crate::lookup::elements(def) {
                    if let ast::Element::Extends(ext) = e
                        && let [p] = ext.base.parts.as_slice()
                    {
                        match p.name.as_str() {
                            "Real" => return Base::Real,
                            "Integer" => return Base::Int,
                            "Boolean" => return Base::Bool,
                            "String" => return Base::Str,
                            _ => {}
                        }
                    }
                }
                if let Some(r) = self.op_record(class) {
                    return Base::Record(r);
                }
                if def.kind == ast::ClassKind::Record {
                    return Base::Record(class.qname.clone());
                }
                Base::Unknown
            }
        }
    }

    fn flat_type_base(&self, ty: &flat::Type) -> Base {
        match ty {
            flat::Type::Real => Base::Real,
            flat::Type::Integer => Base::Int,
            flat::Type::Boolean => Base::Bool,
            flat::Type::String => Base::Str,
            flat::Type::Enumeration(_) => Base::Enum,
            flat::Type::Record(r) => Base::Record(self.normal_record(r)),
            flat::Type::Clock | flat::Type::ExternalObject(_) => Base::Unknown,
        }
    }

    /// The type of a declared component and its (short-class-followed)
    /// class.
    fn member_ety(&mut self, m: &CompMember<'a>) -> Option<(ETy, ClassRef<'a>)> {
        let (class, tdims) = self.type_dims(m)?;
        let dims = m.subscripts().count() + tdims.len();
        let base = self.class_base(&class);
        Some((ETy { base, dims }, class))
    }

    /// The type of a translated expression, as far as it can be told.
    pub(crate) fn ety(&mut self, e: &flat::Expr, sc: &Scope<'a>) -> ETy {
        self.ety_depth(e, sc, 0)
    }

    fn ety_depth(&mut self, e: &flat::Expr, sc: &Scope<'a>, depth: usize) -> ETy {
        use flat::Expr as E;
        if depth > 12 {
            return ETy::unknown();
        }
        match e {
            E::Integer(_) => ETy::scalar(Base::Int),
            E::Real(_) => ETy::scalar(Base::Real),
            E::Bool(_) => ETy::scalar(Base::Bool),
            E::String(_) => ETy::scalar(Base::Str),
            E::EnumLiteral { .. } => ETy::scalar(Base::Enum),
            E::Ref(r) => self.ref_ety(r, sc).unwrap_or_else(ETy::unknown),
            E::Call {
                function,
                builtin: true,
                arguments,
                ..
            } => match function.as_str() {
                "der" | "pre" | "noEvent" | "delay" | "homotopy" | "previous" | "hold" => {
                    match arguments.first() {
                        Some(a) => self.ety_depth(a, sc, depth + 1),
                        None => ETy::unknown(),
                    }
                }
                "smooth" => match arguments.get(1) {
                    Some(a) => self.ety_depth(a, sc, depth + 1),
                    None => ETy::unknown(),
                },
                "fill" => match arguments.first() {
                    Some(a) => {
                        let t = self.ety_depth(a, sc, depth + 1);
                        ETy {
                            dims: t.dims + arguments.len() - 1,
                            ..t
                        }
                    }
                    None => ETy::unknown(),
                },
                "size" | "ndims" | "integer" | "div" | "mod" | "rem" | "Integer" => {
                    ETy::scalar(Base::Int)
                }
                "initial" | "terminal" | "edge" | "change" => ETy::scalar(Base::Bool),
                "zeros" | "ones" => ETy {
                    base: Base::Int,
                    dims: arguments.len(),
                },
                "sin" | "cos" | "tan" | "asin" | "acos" | "atan" | "atan2" | "sinh" | "cosh"
                | "tanh" | "exp" | "log" | "log10" | "sqrt" | "Real" => ETy::scalar(Base::Real),
                _ => ETy::unknown(),
            },
            E::Call { function, .. } => match self.functions.get(function) {
                Some(Some(f)) => {
                    let out = f
                        .variables
                        .iter()
                        .find(|v| v.causality == flat::Causality::Output)
                        .map(|v| (v.ty.clone(), v.dims.len()));
                    match out {
                        Some((ty, dims)) => ETy {
                            base: self.flat_type_base(&ty),
                            dims,
                        },
                        None => ETy::unknown(),
                    }
                }
                Some(None) => ETy::unknown(),
                None if self.types.contains_key(function) => {
                    ETy::scalar(Base::Record(self.normal_record(function)))
                }
                None => ETy::unknown(),
            },
            E::Unary { operand, .. } => self.ety_depth(operand, sc, depth + 1),
            E::Binary { op, lhs, rhs } => match op {
                BinaryOp::And
                | BinaryOp::Or
                | BinaryOp::Lt
                | BinaryOp::Le
                | BinaryOp::Gt
                | BinaryOp::Ge
                | BinaryOp::Eq
                | BinaryOp::Ne => ETy::scalar(Base::Bool),
                _ => {
                    let l = self.ety_depth(lhs, sc, depth + 1);
                    let r = self.ety_depth(rhs, sc, depth + 1);
                    let base = match (&l.base, &r.base) {
                        (Base::Str, Base::Str) => Base::Str,
                        // `/` and `^` of Integers are Real (MLS 10.6.5, 10.6.7).
                        (Base::Int, Base::Int)
                            if !matches!(
                                op,
                                BinaryOp::Div
                                    | BinaryOp::ElemDiv
                                    | BinaryOp::Pow
                                    | BinaryOp::ElemPow
                            ) =>
                        {
                            Base::Int
                        }
                        (Base::Unknown, _) | (_, Base::Unknown) => Base::Unknown,
                        _ => Base::Real,
                    };
                    let dims = match op {
                        // Matrix products (MLS 10.6.4) contract a dimension.
                        BinaryOp::Mul if l.dims > 0 && r.dims > 0 => (l.dims + r.dims) - 2,
                        _ => l.dims.max(r.dims),
                    };
                    ETy { base, dims }
                }
            },
            E::If { branches, .. } => match branches.first() {
                Some((_, v)) => self.ety_depth(v, sc, depth + 1),
                None => ETy::unknown(),
            },
            E::Array(items) => match items.first() {
                Some(x) => {
                    let t = self.ety_depth(x, sc, depth + 1);
                    ETy {
                        dims: t.dims + 1,
                        ..t
                    }
                }
                None => ETy::unknown(),
            },
            E::Matrix(rows) => match rows.first().and_then(|r| r.first()) {
                Some(x) => {
                    let t = self.ety_depth(x, sc, depth + 1);
                    ETy {
                        dims: t.dims.max(2),
                        ..t
                    }
                }
                None => ETy::unknown(),
            },
            E::Comprehension { element, iterators } => {
                let t = self.ety_depth(element, sc, depth + 1);
                ETy {
                    dims: t.dims + iterators.len(),
                    ..t
                }
            }
            E::Reduction { element, .. } => self.ety_depth(element, sc, depth + 1),
            E::Range { .. } => ETy {
                base: Base::Int,
                dims: 1,
            },
            E::Index { base, subscripts } => {
                let t = self.ety_depth(base, sc, depth + 1);
                ETy {
                    dims: t.dims.saturating_sub(scalar_subscripts(subscripts)),
                    ..t
                }
            }
            E::Member { base, member } => {
                let t = self.ety_depth(base, sc, depth + 1);
                match t.record().map(str::to_owned) {
                    Some(r) => match self.field_ety(&r, member) {
                        Some(f) => ETy {
                            dims: f.dims + t.dims,
                            ..f
                        },
                        None => ETy::unknown(),
                    },
                    None => ETy::unknown(),
                }
            }
            E::Iterator(_) | E::Tuple(_) | E::End | E::PartialApplication { .. } => ETy::unknown(),
        }
    }

    /// The type of field `name` of the record `record`.
    fn field_ety(&mut self, record: &str, name: &str) -> Option<ETy> {
        if let Some(class) = self.op_classes.get(record).cloned()
            && let Some(Found::Component { member, .. }) = self.class_member(&class, name)
        {
            return self.member_ety(&member).map(|(t, _)| t);
        }
        match self.types.get(record) {
            Some(flat::TypeDef::Record { fields, .. }) => {
                let f = fields.iter().find(|f| f.name == name)?;
                let (ty, dims) = (f.ty.clone(), f.dims.len());
                Some(ETy {
                    base: self.flat_type_base(&ty),
                    dims,
                })
            }
            _ => None,
        }
    }

    fn ref_ety(&mut self, r: &flat::ComponentRef, sc: &Scope<'a>) -> Option<ETy> {
        let first = r.parts.first()?;
        let root = Ctx::root_of(&sc.inst);
        // In a function, names are its own variables, never the model's.
        if r.parts.len() == 1 && root.kind != ScopeKind::Function {
            if let Some(rec) = self.op_vars.get(&first.name) {
                let dims = match self.nodes.get(&first.name) {
                    Some(crate::instantiate::Node::Array { dims }) => dims.len(),
                    _ => 0,
                };
                return Some(ETy {
                    base: Base::Record(rec.clone()),
                    dims: dims.saturating_sub(scalar_subscripts(&first.subscripts)),
                });
            }
            if let Some(crate::instantiate::Node::Var(i)) = self.nodes.get(&first.name) {
                let v = &self.vars[*i];
                let dims = v.dims.len();
                let base = self.flat_type_base(&v.ty.clone());
                return Some(ETy {
                    base,
                    dims: dims.saturating_sub(scalar_subscripts(&first.subscripts)),
                });
            }
            if let Some(Some(v)) = self.constants.get(&first.name) {
                let (ty, dims) = (v.ty.clone(), v.dims.len());
                return Some(ETy {
                    base: self.flat_type_base(&ty),
                    dims: dims.saturating_sub(scalar_subscripts(&first.subscripts)),
                });
            }
        }
        if root.kind != ScopeKind::Function {
            return None;
        }
        // A function's variable and the fields of records below it.
        let members = self.members(&root);
        let Some(Member::Component(c)) = members.get(&first.name).cloned() else {
            return None;
        };
        let (mut t, mut class) = self.member_ety(&c)?;
        t.dims = t.dims.saturating_sub(scalar_subscripts(&first.subscripts));
        for p in &r.parts[1..] {
            let Some(Found::Component { member, .. }) = self.class_member(&class, &p.name) else {
                return None;
            };
            let (f, fclass) = self.member_ety(&member)?;
            t = ETy {
                dims: t.dims + f.dims.saturating_sub(scalar_subscripts(&p.subscripts)),
                ..f
            };
            class = fclass;
        }
        Some(t)
    }

    /// The inputs of the function `f` (cached by name).
    fn signature(&mut self, f: &ClassRef<'a>) -> Option<Rc<Sig>> {
        if let Some(s) = self.sigs.get(&f.qname) {
            return s.clone();
        }
        self.sigs.insert(f.qname.clone(), None);
        let span = f.def().map(|d| d.span)?;
        let class = self.resolve_short(f.clone(), span)?;
        let inst = self.new_inst(&class, Some(String::new()), ScopeKind::Function)?;
        let members = self.members(&inst);
        let mut inputs = Vec::new();
        for m in &members.list {
            let Member::Component(c) = m else { continue };
            let Some((t, _)) = self.member_ety(c) else {
                continue;
            };
            if c.clause.prefix.causality == Some(ast::Causality::Input) {
                let mods = self.effective_mod(c);
                let default = mods.binding.is_some() && !mods.broken;
                inputs.push((c.name.clone(), t, default));
            }
        }
        let sig = Rc::new(Sig { inputs });
        self.sigs.insert(f.qname.clone(), Some(sig.clone()));
        Some(sig)
    }

    /// The functions of the operator `op` (`'+'`, `'constructor'`) of the
    /// operator record `record`: an `operator function` itself, or the
    /// functions of an `operator` class (MLS 14).
    fn operator_functions(&mut self, record: &str, op: &str) -> Vec<ClassRef<'a>> {
        let Some(class) = self.op_classes.get(record).cloned() else {
            return Vec::new();
        };
        let Some(Found::Class(c)) = self.class_member(&class, op) else {
            return Vec::new();
        };
        let Some(def) = c.def() else {
            return Vec::new();
        };
        match def.kind {
            ast::ClassKind::Function | ast::ClassKind::OperatorFunction => vec![c],
            ast::ClassKind::Operator | ast::ClassKind::Package => {
                let Some(inst) = self.package_inst(&c) else {
                    return Vec::new();
                };
                let members = self.members(&inst);
                let names: Vec<String> = members
                    .list
                    .iter()
                    .filter_map(|m| match m {
                        Member::Class(cm)
                            if matches!(
                                cm.def.kind,
                                ast::ClassKind::Function | ast::ClassKind::OperatorFunction
                            ) =>
                        {
                            Some(cm.def.name.name.clone())
                        }
                        _ => None,
                    })
                    .collect();
                names
                    .iter()
                    .filter_map(|n| match self.inst_member(&inst, n) {
                        Some(Found::Class(f)) => Some(f),
                        _ => None,
                    })
                    .collect()
            }
            _ => Vec::new(),
        }
    }

    /// The functions of `candidates` that match the arguments.
    fn matching(
        &mut self,
        candidates: &[ClassRef<'a>],
        positional: &[ETy],
        named: &[(String, ETy)],
    ) -> Vec<ClassRef<'a>> {
        let mut out = Vec::new();
        for f in candidates {
            if let Some(sig) = self.signature(f)
                && valid_match(&sig, positional, named)
            {
                out.push(f.clone());
            }
        }
        out
    }

    fn no_unique(&mut self, what: String, found: usize, section: &str, span: Span) {
        let msg = if found == 0 {
            format!("no operator function matches {what} (MLS {section})")
        } else {
            format!("{found} operator functions match {what}: ambiguous (MLS {section})")
        };
        self.diags.push(Diagnostic::error(codes::ET001, msg, span));
    }

    fn describe(t: &ETy) -> String {
        let base = match &t.base {
            Base::Real => "Real".to_owned(),
            Base::Int => "Integer".to_owned(),
            Base::Bool => "Boolean".to_owned(),
            Base::Str => "String".to_owned(),
            Base::Enum => "an enumeration".to_owned(),
            Base::Record(r) => format!("`{r}`"),
            Base::Unknown => "?".to_owned(),
        };
        if t.dims == 0 {
            base
        } else {
            format!("{base}[{}]", vec![":"; t.dims].join(","))
        }
    }

    /// The unique operator function for `a op b` on scalars or as
    /// declared (MLS 14.4 items 2 and 3); `Ok(None)` when no function
    /// matches.
    fn pick_binary(&mut self, op: &str, ta: &ETy, tb: &ETy, span: Span) -> R<Option<Pick<'a>>> {
        let mut set_a = Vec::new();
        if let Some(r) = ta.record() {
            set_a = self.operator_functions(r, op);
        }
        let mut set_b = Vec::new();
        if let Some(r) = tb.record() {
            set_b = self.operator_functions(r, op);
        }
        let mut union = set_a.clone();
        for f in &set_b {
            if !union.iter().any(|g| g.qname == f.qname) {
                union.push(f.clone());
            }
        }
        // Item 2: a direct match in the union of both operators.
        let direct = self.matching(&union, &[ta.clone(), tb.clone()], &[]);
        match direct.len() {
            1 => {
                return Ok(Some(Pick {
                    function: direct.into_iter().next().expect("one match"),
                    convert: [None, None],
                }));
            }
            0 => {}
            n => {
                self.no_unique(
                    format!(
                        "`{}` of {} and {}",
                        op.trim_matches('\''),
                        Self::describe(ta),
                        Self::describe(tb)
                    ),
                    n,
                    "14.4",
                    span,
                );
                return Err(());
            }
        }
        // Item 3: one operand converted by a constructor of the record
        // class the other operand's operator takes there.
        let mut picks = Vec::new();
        for (side, set) in [(1usize, &set_a), (0usize, &set_b)] {
            let (keep, conv) = if side == 1 { (ta, tb) } else { (tb, ta) };
            for f in set {
                let Some(sig) = self.signature(f) else {
                    continue;
                };
                if sig.inputs.len() < 2 || !sig.inputs[2..].iter().all(|i| i.2) {
                    continue;
                }
                let want = &sig.inputs[side].1;
                let Some(c) = want.record().map(str::to_owned) else {
                    continue;
                };
                if want.dims != 0 || conv.record() == Some(c.as_str()) {
                    continue;
                }
                if !arg_matches(keep, &sig.inputs[1 - side].1) {
                    continue;
                }
                let ctors = self.operator_functions(&c, "'constructor'");
                for g in self.matching(&ctors, std::slice::from_ref(conv), &[]) {
                    let mut convert = [None, None];
                    convert[side] = Some(g);
                    picks.push(Pick {
                        function: f.clone(),
                        convert,
                    });
                }
            }
        }
        match picks.len() {
            0 => Ok(None),
            1 => Ok(picks.pop()),
            n => {
                self.no_unique(
                    format!(
                        "`{}` of {} and {} with a constructor conversion",
                        op.trim_matches('\''),
                        Self::describe(ta),
                        Self::describe(tb)
                    ),
                    n,
                    "14.4",
                    span,
                );
                Err(())
            }
        }
    }

    fn apply_pick(&mut self, pick: &Pick<'a>, args: Vec<flat::Expr>, span: Span) -> R<flat::Expr> {
        let mut out = Vec::with_capacity(args.len());
        for (k, a) in args.into_iter().enumerate() {
            match pick.convert.get(k).and_then(Option::as_ref) {
                Some(g) => {
                    let g = self.ensure_function(g, span)?;
                    out.push(call(g, vec![a]));
                }
                None => out.push(a),
            }
        }
        let f = self.ensure_function(&pick.function, span)?;
        Ok(call(f, out))
    }

    /// `a op b`: the builtin operation, or the operator function of an
    /// operator-record operand (MLS 14.4).
    pub(crate) fn binary(
        &mut self,
        op: BinaryOp,
        a: flat::Expr,
        b: flat::Expr,
        sc: &Scope<'a>,
        span: Span,
    ) -> R<flat::Expr> {
        // No operator record met so far: no operand can be one (their
        // types are registered before any expression uses them).
        if self.op_classes.is_empty() {
            return Ok(flat::Expr::Binary {
                op,
                lhs: Box::new(a),
                rhs: Box::new(b),
            });
        }
        let ta = self.ety(&a, sc);
        let tb = self.ety(&b, sc);
        if ta.record().is_none() && tb.record().is_none() {
            return Ok(flat::Expr::Binary {
                op,
                lhs: Box::new(a),
                rhs: Box::new(b),
            });
        }
        let name = binary_name(op);
        let elementwise = matches!(
            op,
            BinaryOp::ElemAdd
                | BinaryOp::ElemSub
                | BinaryOp::ElemMul
                | BinaryOp::ElemDiv
                | BinaryOp::ElemPow
        );
        // Items 2 and 3 on the operands as they are (an operator may take
        // arrays, as `Complex.'*'.scalarProduct`); `.op` skips them.
        if !elementwise && let Some(pick) = self.pick_binary(name, &ta, &tb, span)? {
            return self.apply_pick(&pick, vec![a, b], span);
        }
        if ta.dims == 0 && tb.dims == 0 {
            self.no_unique(
                format!(
                    "`{}` of {} and {}",
                    name.trim_matches('\''),
                    Self::describe(&ta),
                    Self::describe(&tb)
                ),
                0,
                "14.4",
                span,
            );
            return Err(());
        }
        // Item 4: arrays, element by element (MLS 10.6). Products of two
        // arrays and powers of arrays are not element-wise.
        let allowed = match op {
            BinaryOp::Add | BinaryOp::Sub => ta.dims == tb.dims || ta.dims == 0 || tb.dims == 0,
            BinaryOp::Mul | BinaryOp::Div => tb.dims == 0 || (op == BinaryOp::Mul && ta.dims == 0),
            _ => elementwise,
        };
        if !allowed {
            self.unsupported_op(
                &format!(
                    "`{}` of {} and {} on operator records (MLS 14.4)",
                    op.symbol(),
                    Self::describe(&ta),
                    Self::describe(&tb)
                ),
                span,
            );
            return Err(());
        }
        let Some(pick) = self.pick_binary(name, &ta.element(), &tb.element(), span)? else {
            self.no_unique(
                format!(
                    "`{}` of {} and {}",
                    name.trim_matches('\''),
                    Self::describe(&ta.element()),
                    Self::describe(&tb.element())
                ),
                0,
                "14.4",
                span,
            );
            return Err(());
        };
        let function = self.ensure_function(&pick.function, span)?;
        let mut conv = [None, None];
        for (k, c) in pick.convert.iter().enumerate() {
            if let Some(g) = c {
                conv[k] = Some(self.ensure_function(g, span)?);
            }
        }
        let mut apply = |x: flat::Expr, y: flat::Expr| {
            let x = match &conv[0] {
                Some(g) => call(g.clone(), vec![x]),
                None => x,
            };
            let y = match &conv[1] {
                Some(g) => call(g.clone(), vec![y]),
                None => y,
            };
            call(function.clone(), vec![x, y])
        };
        self.map2(a, ta.dims, b, tb.dims, &mut apply, span)
    }

    fn unsupported_op(&mut self, what: &str, span: Span) {
        self.diags.push(Diagnostic::error(
            codes::EI001,
            format!("not supported yet: {what}"),
            span,
        ));
    }

    /// A fresh iterator for an element-wise application.
    fn fresh_iterator(&mut self) -> String {
        self.op_iters += 1;
        format!("$op{}", self.op_iters)
    }

    /// Element `k` (0-based) of the array `e`.
    fn element_of(e: &flat::Expr, k: usize) -> flat::Expr {
        match e {
            flat::Expr::Array(items) if k < items.len() => items[k].clone(),
            _ => crate::expr::subscript(
                e.clone(),
                vec![flat::Subscript::Expr(flat::Expr::Integer(k as i64 + 1))],
            ),
        }
    }

    /// `f` applied element by element to `a` and `b` (a scalar operand is
    /// paired with every element): an array constructor when a size is
    /// known from an array literal, an array comprehension over
    /// `1:size(a, 1)` otherwise (MLS 10.6.1, 10.4.1).
    fn map2(
        &mut self,
        a: flat::Expr,
        da: usize,
        b: flat::Expr,
        db: usize,
        f: &mut dyn FnMut(flat::Expr, flat::Expr) -> flat::Expr,
        span: Span,
    ) -> R<flat::Expr> {
        if da == 0 && db == 0 {
            return Ok(f(a, b));
        }
        let len = |e: &flat::Expr, d: usize| match e {
            flat::Expr::Array(items) if d > 0 => Some(items.len()),
            _ => None,
        };
        let (la, lb) = (len(&a, da), len(&b, db));
        if let (Some(x), Some(y)) = (la, lb)
            && x != y
        {
            self.diags.push(Diagnostic::error(
                codes::ET001,
                format!("element-wise operation on arrays of sizes {x} and {y} (MLS 10.6)"),
                span,
            ));
            return Err(());
        }
        let (na, nb) = (da.saturating_sub(1), db.saturating_sub(1));
        if let Some(n) = la.or(lb) {
            let mut items = Vec::with_capacity(n);
            for k in 0..n {
                let x = if da > 0 {
                    Self::element_of(&a, k)
                } else {
                    a.clone()
                };
                let y = if db > 0 {
                    Self::element_of(&b, k)
                } else {
                    b.clone()
                };
                items.push(self.map2(x, na, y, nb, f, span)?);
            }
            return Ok(flat::Expr::Array(items));
        }
        let it = self.fresh_iterator();
        let index = vec![flat::Subscript::Expr(flat::Expr::Iterator(it.clone()))];
        let sized = if da > 0 { a.clone() } else { b.clone() };
        let x = if da > 0 {
            crate::expr::subscript(a, index.clone())
        } else {
            a
        };
        let y = if db > 0 {
            crate::expr::subscript(b, index)
        } else {
            b
        };
        let element = self.map2(x, na, y, nb, f, span)?;
        Ok(flat::Expr::Comprehension {
            element: Box::new(element),
            iterators: vec![(it, size_range(sized))],
        })
    }

    /// `op a`: the builtin operation, or the operator function of an
    /// operator-record operand (MLS 14.5), element-wise on arrays.
    pub(crate) fn unary(
        &mut self,
        op: UnaryOp,
        a: flat::Expr,
        sc: &Scope<'a>,
        span: Span,
    ) -> R<flat::Expr> {
        if self.op_classes.is_empty() {
            return Ok(flat::Expr::Unary {
                op,
                operand: Box::new(a),
            });
        }
        let ta = self.ety(&a, sc);
        let Some(record) = ta.record().map(str::to_owned) else {
            return Ok(flat::Expr::Unary {
                op,
                operand: Box::new(a),
            });
        };
        let name = match op {
            UnaryOp::Plus | UnaryOp::ElemPlus => return Ok(a),
            UnaryOp::Minus | UnaryOp::ElemMinus => "'-'",
            UnaryOp::Not => "'not'",
        };
        let set = self.operator_functions(&record, name);
        if op != UnaryOp::ElemMinus {
            let direct = self.matching(&set, std::slice::from_ref(&ta), &[]);
            if direct.len() > 1 {
                self.no_unique(
                    format!("unary `{}` of {}", op.symbol(), Self::describe(&ta)),
                    direct.len(),
                    "14.5",
                    span,
                );
                return Err(());
            }
            if let Some(f) = direct.into_iter().next() {
                let f = self.ensure_function(&f, span)?;
                return Ok(call(f, vec![a]));
            }
        }
        let direct = self.matching(&set, &[ta.element()], &[]);
        if direct.len() != 1 || ta.dims == 0 {
            self.no_unique(
                format!("unary `{}` of {}", op.symbol(), Self::describe(&ta)),
                direct.len(),
                "14.5",
                span,
            );
            return Err(());
        }
        let f = self.ensure_function(&direct[0], span)?;
        let mut apply = |x: flat::Expr, _: flat::Expr| call(f.clone(), vec![x]);
        self.map2(a, ta.dims, flat::Expr::Integer(0), 0, &mut apply, span)
    }

    /// `C(args)` for an operator record `C`: the unique matching function
    /// of `C.'constructor'` (MLS 14.2 item 1); `Ok(None)` when `C` has no
    /// `'constructor'`, so the record constructor applies (item 2).
    pub(crate) fn overloaded_constructor(
        &mut self,
        class: &ClassRef<'a>,
        arguments: &[flat::Expr],
        named: &[(String, flat::Expr)],
        sc: &Scope<'a>,
        span: Span,
    ) -> R<Option<String>> {
        let Some(record) = self.op_record(class) else {
            return Ok(None);
        };
        let ctors = self.operator_functions(&record, "'constructor'");
        if ctors.is_empty() {
            return Ok(None);
        }
        let pos: Vec<ETy> = arguments.iter().map(|a| self.ety(a, sc)).collect();
        let nam: Vec<(String, ETy)> = named
            .iter()
            .map(|(n, a)| (n.clone(), self.ety(a, sc)))
            .collect();
        let found = self.matching(&ctors, &pos, &nam);
        if found.len() != 1 {
            let args: Vec<String> = pos
                .iter()
                .map(Self::describe)
                .chain(
                    nam.iter()
                        .map(|(n, t)| format!("{n} = {}", Self::describe(t))),
                )
                .collect();
            self.no_unique(
                format!(
                    "`{record}({})` in `{record}.'constructor'`",
                    args.join(", ")
                ),
                found.len(),
                "14.2",
                span,
            );
            return Err(());
        }
        self.ensure_function(&found[0], span).map(Some)
    }

    /// `String(c, ...)` of an operator record (MLS 14.3); `Ok(None)` when
    /// the first argument is not one.
    pub(crate) fn overloaded_string(
        &mut self,
        arguments: &[flat::Expr],
        named: &[(String, flat::Expr)],
        sc: &Scope<'a>,
        span: Span,
    ) -> R<Option<String>> {
        let Some(first) = arguments.first() else {
            return Ok(None);
        };
        if self.op_classes.is_empty() {
            return Ok(None);
        }
        let t = self.ety(first, sc);
        let Some(record) = t.record().map(str::to_owned) else {
            return Ok(None);
        };
        let set = self.operator_functions(&record, "'String'");
        let pos: Vec<ETy> = arguments.iter().map(|a| self.ety(a, sc)).collect();
        let nam: Vec<(String, ETy)> = named
            .iter()
            .map(|(n, a)| (n.clone(), self.ety(a, sc)))
            .collect();
        let found = self.matching(&set, &pos, &nam);
        if found.len() != 1 {
            self.no_unique(format!("`String` of `{record}`"), found.len(), "14.3", span);
            return Err(());
        }
        self.ensure_function(&found[0], span).map(Some)
    }

    /// `sum` of an array of operator records: the elements added with the
    /// record's `'+'`, `'0'` for no elements (MLS 10.3.4.1 applies the
    /// reduction's operator; MLS 14.2 defines `'0'`). `None` when the
    /// elements are not operator records; the array must be a literal.
    pub(crate) fn overloaded_sum(
        &mut self,
        array: &flat::Expr,
        sc: &Scope<'a>,
        span: Span,
    ) -> Option<R<flat::Expr>> {
        if self.op_classes.is_empty() {
            return None;
        }
        let t = self.ety(array, sc);
        let record = t.record()?.to_owned();
        let mut items = Vec::new();
        if !flatten_literal(array, &mut items) {
            self.unsupported_op(
                &format!("`sum` of an array of `{record}` whose size is not known here"),
                span,
            );
            return Some(Err(()));
        }
        let elem = ETy::scalar(Base::Record(record.clone()));
        let mut items = items.into_iter();
        let Some(mut acc) = items.next() else {
            let zero = self.operator_functions(&record, "'0'");
            let Some(z) = zero.first() else {
                self.no_unique(
                    format!("`'0'` of `{record}` for an empty `sum`"),
                    0,
                    "14.2",
                    span,
                );
                return Some(Err(()));
            };
            return Some(self.ensure_function(z, span).map(|z| call(z, Vec::new())));
        };
        let pick = match self.pick_binary("'+'", &elem, &elem, span) {
            Ok(Some(p)) => p,
            Ok(None) => {
                self.no_unique(format!("`+` of `{record}` in `sum`"), 0, "10.3.4.1", span);
                return Some(Err(()));
            }
            Err(()) => return Some(Err(())),
        };
        for x in items {
            acc = match self.apply_pick(&pick, vec![acc, x], span) {
                Ok(e) => e,
                Err(()) => return Some(Err(())),
            };
        }
        Some(Ok(acc))
    }
}

impl<'a> Ctx<'a> {
    /// A call of a function with record inputs or outputs whose positional
    /// arguments have one dimension more than the inputs: the function
    /// applied element by element (MLS 12.4.6), as an array constructor
    /// over literal arrays or a comprehension over `1:size(a, 1)`.
    /// `None` for other calls, which stay as they are.
    pub(crate) fn vectorized_call(
        &mut self,
        function: &str,
        arguments: &[flat::Expr],
        named: &[(String, flat::Expr)],
        sc: &Scope<'a>,
    ) -> Option<flat::Expr> {
        if self.op_classes.is_empty() || arguments.is_empty() {
            return None;
        }
        let Some(Some(f)) = self.functions.get(function) else {
            return None;
        };
        if !f
            .variables
            .iter()
            .any(|v| matches!(v.ty, flat::Type::Record(_)) && v.causality != flat::Causality::None)
        {
            return None;
        }
        let formal: Vec<usize> = f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Input)
            .map(|v| v.dims.len())
            .collect();
        if formal.len() < arguments.len() {
            return None;
        }
        let mut vectorized = Vec::with_capacity(arguments.len());
        for (a, &d) in arguments.iter().zip(&formal) {
            let t = self.ety(a, sc);
            if t.base == Base::Unknown {
                vectorized.push(false);
                continue;
            }
            match t.dims.checked_sub(d) {
                Some(0) => vectorized.push(false),
                Some(1) => vectorized.push(true),
                _ => return None,
            }
        }
        if !vectorized.iter().any(|v| *v) {
            return None;
        }
        let make = |args: Vec<flat::Expr>| flat::Expr::Call {
            function: function.to_owned(),
            builtin: false,
            arguments: args,
            named: named.to_vec(),
        };
        let literal = arguments
            .iter()
            .zip(&vectorized)
            .filter(|(_, v)| **v)
            .find_map(|(a, _)| match a {
                flat::Expr::Array(items) => Some(items.len()),
                _ => None,
            });
        if let Some(n) = literal {
            let mut items = Vec::with_capacity(n);
            for k in 0..n {
                let args = arguments
                    .iter()
                    .zip(&vectorized)
                    .map(|(a, v)| {
                        if *v {
                            Self::element_of(a, k)
                        } else {
                            a.clone()
                        }
                    })
                    .collect();
                items.push(make(args));
            }
            return Some(flat::Expr::Array(items));
        }
        let it = self.fresh_iterator();
        let index = vec![flat::Subscript::Expr(flat::Expr::Iterator(it.clone()))];
        let sized = arguments
            .iter()
            .zip(&vectorized)
            .find(|(_, v)| **v)
            .map(|(a, _)| a.clone())?;
        let args = arguments
            .iter()
            .zip(&vectorized)
            .map(|(a, v)| {
                if *v {
                    crate::expr::subscript(a.clone(), index.clone())
                } else {
                    a.clone()
                }
            })
            .collect();
        Some(flat::Expr::Comprehension {
            element: Box::new(make(args)),
            iterators: vec![(it, size_range(sized))],
        })
    }
}

/// The elements of a nested array literal, in order; `false` when a part
/// of it is not a literal.
fn flatten_literal(e: &flat::Expr, out: &mut Vec<flat::Expr>) -> bool {
    match e {
        flat::Expr::Array(items) => items.iter().all(|i| match i {
            flat::Expr::Array(_) => flatten_literal(i, out),
            x => {
                out.push(x.clone());
                true
            }
        }),
        _ => false,
    }
}

/// `1:size(e, 1)`.
fn size_range(e: flat::Expr) -> flat::Expr {
    flat::Expr::Range {
        start: Box::new(flat::Expr::Integer(1)),
        step: None,
        stop: Box::new(flat::Expr::Call {
            function: "size".into(),
            builtin: true,
            arguments: vec![e, flat::Expr::Integer(1)],
            named: Vec::new(),
        }),
    }
}
