//! Type checks on translated expressions (MLS 6, 10.6): operand shapes of
//! array arithmetic, Boolean conditions, the types of bindings.
//!
//! The types come from the flattener's small inference (`Ctx::ety`: a base
//! type and the number of dimensions) and, for sizes, from literal arrays
//! and variables with fixed dimensions. A check only fires when both
//! sides are known; an unknown type is never an error.

use crate::Ctx;
use crate::eval::Scope;
use crate::operators::{Base, ETy};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast::BinaryOp;
use causa_ir::flat;

fn base_name(b: &Base) -> &'static str {
    match b {
        Base::Real => "Real",
        Base::Int => "Integer",
        Base::Bool => "Boolean",
        Base::Str => "String",
        Base::Enum => "an enumeration",
        Base::Record(_) => "a record",
        Base::Unknown => "unknown",
    }
}

fn numeric(b: &Base) -> bool {
    matches!(b, Base::Real | Base::Int)
}

impl<'a> Ctx<'a> {
    /// The sizes of `e` when they are known here: literal arrays and
    /// references to variables with fixed dimensions.
    fn known_shape(&self, e: &flat::Expr) -> Option<Vec<u64>> {
        match e {
            flat::Expr::Integer(_) | flat::Expr::Real(_) | flat::Expr::Bool(_) => Some(Vec::new()),
            flat::Expr::Array(items) => {
                let first = self.known_shape(items.first()?)?;
                for i in &items[1..] {
                    if self.known_shape(i)? != first {
                        return None;
                    }
                }
                let mut s = vec![items.len() as u64];
                s.extend(first);
                Some(s)
            }
            // `zeros(n, m)`, `ones(n)` and `fill(v, n)` with literal sizes.
            flat::Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } if matches!(function.as_str(), "zeros" | "ones" | "fill") => {
                let (element, sizes) = match function.as_str() {
                    "fill" => {
                        let (first, rest) = arguments.split_first()?;
                        (self.known_shape(first)?, rest)
                    }
                    _ => (Vec::new(), arguments.as_slice()),
                };
                let mut shape = Vec::new();
                for a in sizes {
                    match a {
                        flat::Expr::Integer(n) if *n >= 0 => shape.push(*n as u64),
                        _ => return None,
                    }
                }
                shape.extend(element);
                Some(shape)
            }
            flat::Expr::Ref(r) => {
                let [p] = r.parts.as_slice() else { return None };
                if !p.subscripts.is_empty() {
                    return None;
                }
                match self.nodes.get(&p.name) {
                    Some(crate::instantiate::Node::Var(i)) => self.vars[*i]
                        .dims
                        .iter()
                        .map(|d| match d {
                            flat::Dim::Fixed(n) => Some(*n),
                            _ => None,
                        })
                        .collect(),
                    _ => None,
                }
            }
            _ => None,
        }
    }

    /// The operands of an arithmetic or logical operator fit it
    /// (MLS 10.6, 3.5).
    pub(crate) fn check_binary(
        &mut self,
        op: BinaryOp,
        a: &flat::Expr,
        b: &flat::Expr,
        sc: &Scope<'a>,
        span: Span,
    ) {
        let ta = self.ety(a, sc);
        let tb = self.ety(b, sc);
        if ta.base == Base::Unknown || tb.base == Base::Unknown {
            return;
        }
        if matches!(ta.base, Base::Record(_)) || matches!(tb.base, Base::Record(_)) {
            return;
        }
        // Sizes are known for the model's variables, not a function's.
        let sizes = Ctx::root_of(&sc.inst).kind != crate::lookup::ScopeKind::Function;
        let message = self.binary_problem(op, &ta, &tb, a, b, sizes);
        if let Some(m) = message {
            self.diags.push(Diagnostic::error(codes::ET001, m, span));
        }
    }

    fn binary_problem(
        &self,
        op: BinaryOp,
        ta: &ETy,
        tb: &ETy,
        a: &flat::Expr,
        b: &flat::Expr,
        sizes: bool,
    ) -> Option<String> {
        use BinaryOp as B;
        let sym = op.symbol();
        match op {
            B::And | B::Or => {
                if ta.base != Base::Bool || tb.base != Base::Bool {
                    return Some(format!(
                        "`{sym}` needs Boolean operands, not {} and {} (MLS 3.5)",
                        base_name(&ta.base),
                        base_name(&tb.base)
                    ));
                }
                None
            }
            B::Lt | B::Le | B::Gt | B::Ge | B::Eq | B::Ne => {
                let ok = (numeric(&ta.base) && numeric(&tb.base)) || ta.base == tb.base;
                if !ok {
                    return Some(format!(
                        "`{sym}` cannot compare {} with {} (MLS 3.5, 4.8.5.4)",
                        base_name(&ta.base),
                        base_name(&tb.base)
                    ));
                }
                if ta.dims > 0 || tb.dims > 0 {
                    return Some(format!("`{sym}` compares scalars, not arrays (MLS 3.5)"));
                }
                None
            }
            _ => {
                let string_concat = matches!(op, B::Add | B::ElemAdd)
                    && ta.base == Base::Str
                    && tb.base == Base::Str;
                if !string_concat && (!numeric(&ta.base) || !numeric(&tb.base)) {
                    return Some(format!(
                        "`{sym}` needs numeric operands, not {} and {} (MLS 10.6)",
                        base_name(&ta.base),
                        base_name(&tb.base)
                    ));
                }
                match op {
                    B::Add | B::Sub => {
                        if ta.dims != tb.dims {
                            return Some(format!(
                                "`{sym}` needs operands of the same shape; use `.{sym}` for a scalar and an array (MLS 10.6.2)"
                            ));
                        }
                        if sizes {
                            self.size_problem(sym, a, b)
                        } else {
                            None
                        }
                    }
                    B::ElemAdd | B::ElemSub | B::ElemMul | B::ElemDiv | B::ElemPow => {
                        if ta.dims > 0 && tb.dims > 0 && sizes {
                            return self.size_problem(sym, a, b);
                        }
                        None
                    }
                    B::Div if tb.dims > 0 => Some(
                        "the divisor of `/` must be a scalar; use `./` element-wise (MLS 10.6.5)"
                            .to_owned(),
                    ),
                    B::Pow => {
                        if tb.dims > 0 {
                            return Some(
                                "the exponent of `^` must be a scalar (MLS 10.6.7)".to_owned(),
                            );
                        }
                        if ta.dims == 1 || ta.dims > 2 {
                            return Some(
                                "`^` raises a scalar or a square matrix; use `.^` element-wise (MLS 10.6.7)"
                                    .to_owned(),
                            );
                        }
                        if ta.dims == 2 && tb.base != Base::Int {
                            return Some(
                                "a matrix power needs an Integer exponent (MLS 10.6.7)".to_owned(),
                            );
                        }
                        if sizes
                            && let Some(s) = self.known_shape(a)
                            && s.len() == 2
                            && s[0] != s[1]
                        {
                            return Some(format!(
                                "`^` needs a square matrix, not {}x{} (MLS 10.6.7)",
                                s[0], s[1]
                            ));
                        }
                        None
                    }
                    _ => None,
                }
            }
        }
    }

    fn size_problem(&self, sym: &str, a: &flat::Expr, b: &flat::Expr) -> Option<String> {
        let (Some(sa), Some(sb)) = (self.known_shape(a), self.known_shape(b)) else {
            return None;
        };
        if sa != sb {
            let show = |s: &[u64]| s.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
            return Some(format!(
                "`{sym}` needs operands of equal sizes, not [{}] and [{}] (MLS 10.6)",
                show(&sa),
                show(&sb)
            ));
        }
        None
    }

    /// A condition (`if`, `elseif`, `while`, `assert`) is a Boolean scalar
    /// (MLS 8.3.4, 11.2.6, 8.3.7).
    pub(crate) fn check_condition(&mut self, c: &flat::Expr, sc: &Scope<'a>, span: Span) {
        let t = self.ety(c, sc);
        if matches!(t.base, Base::Unknown | Base::Record(_)) {
            return;
        }
        if t.base != Base::Bool {
            self.diags.push(Diagnostic::error(
                codes::ET001,
                format!(
                    "a condition must be Boolean, not {} (MLS 8.3.4)",
                    base_name(&t.base)
                ),
                span,
            ));
        } else if t.dims > 0 {
            self.diags.push(Diagnostic::error(
                codes::ET001,
                "a condition must be a Boolean scalar, not an array (MLS 8.3.4)",
                span,
            ));
        }
    }

    /// `assert(condition, message, level)` (MLS 8.3.7).
    pub(crate) fn check_assert(&mut self, args: &[flat::Expr], sc: &Scope<'a>, span: Span) {
        if let Some(c) = args.first() {
            self.check_condition(c, sc, span);
        }
        if let Some(m) = args.get(1) {
            self.check_string(m, sc, span);
        }
    }

    /// An expression that must be a String scalar (an assert message,
    /// MLS 8.3.7).
    pub(crate) fn check_string(&mut self, e: &flat::Expr, sc: &Scope<'a>, span: Span) {
        let t = self.ety(e, sc);
        if matches!(t.base, Base::Unknown | Base::Record(_) | Base::Str) {
            return;
        }
        self.diags.push(Diagnostic::error(
            codes::ET001,
            format!(
                "the message of `assert` must be a String, not {} (MLS 8.3.7)",
                base_name(&t.base)
            ),
            span,
        ));
    }

    /// The binding of a variable has a type the variable accepts
    /// (MLS 6.7): an Integer from a Real, a Boolean, String or enumeration
    /// from another type, a number from an enumeration are errors.
    pub(crate) fn check_binding_type(
        &mut self,
        var: usize,
        e: &flat::Expr,
        sc: &Scope<'a>,
        span: Span,
    ) {
        // A range has the type of its bounds (`L.'U':L.'-'` is a vector
        // of enumeration literals, MLS 3.4.4.1).
        let t = match e {
            flat::Expr::Range { start, .. } => self.ety(start, sc),
            _ => self.ety(e, sc),
        };
        if matches!(t.base, Base::Unknown | Base::Record(_)) {
            return;
        }
        let v = &self.vars[var];
        // A scalar bound to an array (MLS 6.7, 10.6).
        if v.dims.is_empty() && t.dims > 0 {
            let name = v.name.clone();
            self.diags.push(Diagnostic::error(
                codes::ET001,
                format!("`{name}` is a scalar but its binding is an array (MLS 6.7)"),
                span,
            ));
            return;
        }
        // Enumeration types match by their literals (MLS 4.8.5, 6.4).
        if let (flat::Type::Enumeration(a), flat::Expr::EnumLiteral { ty: b, .. }) = (&v.ty, e)
            && a != b
        {
            let literals = |n: &str| match self.types.get(n) {
                Some(flat::TypeDef::Enumeration { literals, .. }) => Some(literals),
                _ => None,
            };
            if let (Some(x), Some(y)) = (literals(a), literals(b))
                && x != y
            {
                let message = format!(
                    "`{}` is of enumeration `{a}` but its binding is a literal of `{b}` (MLS 4.8.5, 6.7)",
                    v.name
                );
                self.diags
                    .push(Diagnostic::error(codes::ET001, message, span));
                return;
            }
        }
        let ok = match &v.ty {
            flat::Type::Real => numeric(&t.base),
            flat::Type::Integer => t.base == Base::Int,
            flat::Type::Boolean => t.base == Base::Bool,
            flat::Type::String => t.base == Base::Str,
            flat::Type::Enumeration(_) => t.base == Base::Enum,
            _ => true,
        };
        if !ok {
            let want = match &v.ty {
                flat::Type::Real => "Real",
                flat::Type::Integer => "Integer",
                flat::Type::Boolean => "Boolean",
                flat::Type::String => "String",
                _ => "an enumeration",
            };
            let name = v.name.clone();
            self.diags.push(Diagnostic::error(
                codes::ET001,
                format!(
                    "`{name}` is {want} but its binding is {} (MLS 6.7)",
                    base_name(&t.base)
                ),
                span,
            ));
        }
    }
}
