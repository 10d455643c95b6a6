//! Variability of expressions and the rules on bindings (MLS 3.8, 4.4.4).

use crate::Ctx;
use crate::eval::Scope;
use crate::lookup::{CompMember, Found, ScopeKind};
use crate::modify::Binding;
use causa_base::{Diagnostic, codes};
use causa_ir::ast;

/// The variability of an expression, coarsened to what the binding rules
/// need (MLS 3.8): constant, parameter, or anything that varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Var {
    Constant,
    Parameter,
    Variable,
}

/// Builtin operators whose result varies with time whatever their
/// arguments (MLS 3.7.4, 3.7.5, 16).
const TIME_VARYING: &[&str] = &[
    "sample", "pre", "edge", "change", "initial", "terminal", "delay", "der", "reinit",
];

/// Builtin operators whose result is a parameter expression whatever
/// their arguments (MLS 3.8.2: `size` and `cardinality`).
const STRUCTURAL: &[&str] = &["size", "ndims", "cardinality"];

/// Combines the variabilities of the parts of an expression: anything that
/// varies makes it vary; otherwise one unknown part makes it unknown.
#[derive(Default)]
struct Acc {
    max: Option<Var>,
    unknown: bool,
}

impl Acc {
    fn add(&mut self, v: Option<Var>) {
        match v {
            Some(v) => self.max = Some(self.max.map_or(v, |m| m.max(v))),
            None => self.unknown = true,
        }
    }

    fn result(self) -> Option<Var> {
        match self.max {
            Some(Var::Variable) => Some(Var::Variable),
            _ if self.unknown => None,
            m => Some(m.unwrap_or(Var::Constant)),
        }
    }
}

impl<'a> Ctx<'a> {
    /// The variability of `e` in `sc`; `None` when it is not known (a name
    /// that does not resolve, a member of a structured component without a
    /// prefix, a reduction).
    pub(crate) fn expr_variability(&mut self, e: &'a ast::Expr, sc: &Scope<'a>) -> Option<Var> {
        use ast::ExprKind as K;
        let mut acc = Acc::default();
        match &e.kind {
            K::Integer(_) | K::Real(_) | K::String(_) | K::Bool(_) | K::End => {
                return Some(Var::Constant);
            }
            K::Ref(r) => return self.ref_variability(r, sc),
            K::Call {
                function,
                arguments,
            } => {
                let name = match function {
                    ast::CallTarget::Builtin(id) => id.name.clone(),
                    ast::CallTarget::Ref(r) => r
                        .parts
                        .iter()
                        .map(|p| p.name.name.as_str())
                        .collect::<Vec<_>>()
                        .join("."),
                };
                if TIME_VARYING.contains(&name.as_str()) {
                    return Some(Var::Variable);
                }
                if STRUCTURAL.contains(&name.as_str()) || name.starts_with("Connections.") {
                    return Some(Var::Parameter);
                }
                if arguments.iterators.is_some() {
                    return None;
                }
                for a in &arguments.positional {
                    acc.add(self.expr_variability(a, sc));
                }
                for a in &arguments.named {
                    acc.add(self.expr_variability(&a.value, sc));
                }
            }
            K::Unary { operand, .. } => return self.expr_variability(operand, sc),
            K::Binary { lhs, rhs, .. } => {
                acc.add(self.expr_variability(lhs, sc));
                acc.add(self.expr_variability(rhs, sc));
            }
            K::If {
                branches,
                else_value,
            } => {
                for (c, v) in branches {
                    acc.add(self.expr_variability(c, sc));
                    acc.add(self.expr_variability(v, sc));
                }
                acc.add(self.expr_variability(else_value, sc));
            }
            K::Range { start, step, stop } => {
                acc.add(self.expr_variability(start, sc));
                if let Some(s) = step {
                    acc.add(self.expr_variability(s, sc));
                }
                acc.add(self.expr_variability(stop, sc));
            }
            K::Array(items) => {
                for i in items {
                    acc.add(self.expr_variability(i, sc));
                }
            }
            K::Matrix(rows) => {
                for i in rows.iter().flatten() {
                    acc.add(self.expr_variability(i, sc));
                }
            }
            K::Tuple(items) => {
                for i in items.iter().flatten() {
                    acc.add(self.expr_variability(i, sc));
                }
            }
            K::Subscripted { base, subscripts } => {
                acc.add(self.expr_variability(base, sc));
                for s in subscripts {
                    if let ast::Subscript::Expr(x) = s {
                        acc.add(self.expr_variability(x, sc));
                    }
                }
            }
            K::Member { base, .. } => return self.expr_variability(base, sc),
            K::Comprehension { .. } | K::PartialApplication { .. } => return None,
        }
        acc.result()
    }

    fn ref_variability(&mut self, r: &'a ast::ComponentRef, sc: &Scope<'a>) -> Option<Var> {
        let first = &r.parts[0];
        let name = first.name.name.as_str();
        let mut acc = Acc::default();
        for p in &r.parts {
            for s in p.subscripts.iter().flatten() {
                if let ast::Subscript::Expr(x) = s {
                    acc.add(self.expr_variability(x, sc));
                }
            }
        }
        if !r.global && r.parts.len() == 1 {
            if sc.iter(name).is_some() {
                // A for-loop iterator ranges over a parameter expression
                // (MLS 8.3.2.1, 11.2.2).
                acc.add(Some(Var::Parameter));
                return acc.result();
            }
            if name == "time" {
                return Some(Var::Variable);
            }
        }
        let found = if r.global {
            self.lookup_global(name)
        } else {
            let n = self.diags.len();
            let f = self.lookup_first(&sc.inst, name);
            self.diags.truncate(n);
            f
        };
        let v = match found? {
            Found::Class(_) => Some(Var::Constant),
            Found::Component { member, root } => {
                if root.kind == ScopeKind::Package {
                    Some(Var::Constant)
                } else if matches!(
                    root.def.kind,
                    ast::ClassKind::Record | ast::ClassKind::OperatorRecord
                ) && member.variability().is_none()
                {
                    // A field of a record takes the record's variability.
                    None
                } else {
                    member_variability(&member, r.parts.len() == 1)
                }
            }
        };
        acc.add(v);
        acc.result()
    }

    /// A constant or parameter bound to an expression of a higher
    /// variability (MLS 3.8); a constant without a binding (MLS 4.4.4).
    pub(crate) fn check_binding_variability(
        &mut self,
        c: &CompMember<'a>,
        variability: Option<ast::Variability>,
        binding: Option<&Binding<'a>>,
    ) {
        let allowed = match variability {
            Some(ast::Variability::Constant) => Var::Constant,
            Some(ast::Variability::Parameter) => Var::Parameter,
            _ => return,
        };
        let Some(b) = binding else {
            let in_record = matches!(
                c.owner.def.kind,
                ast::ClassKind::Record | ast::ClassKind::OperatorRecord
            );
            if c.variability() == Some(ast::Variability::Constant) && !in_record {
                self.diags.push(Diagnostic::error(
                    codes::ET002,
                    format!(
                        "the constant `{}` has no binding equation (MLS 4.4.4)",
                        c.name
                    ),
                    c.decl.span,
                ));
            }
            return;
        };
        let sc = Scope::new(&b.scope);
        if let Some(v) = self.expr_variability(b.expr, &sc)
            && v > allowed
        {
            let (what, needed) = match allowed {
                Var::Constant => ("constant", "a constant expression"),
                _ => ("parameter", "a parameter expression"),
            };
            let got = match v {
                Var::Parameter => "a parameter expression",
                _ => "an expression that varies with time",
            };
            self.diags.push(Diagnostic::error(
                codes::ET002,
                format!(
                    "the {what} `{}` must be bound to {needed}, not {got} (MLS 3.8)",
                    c.name
                ),
                b.expr.span,
            ));
        }
    }
}

/// The variability a component reference has by the component's own
/// prefix; a member of a structured component without a prefix is not
/// known here (its elements may be parameters).
fn member_variability(m: &CompMember<'_>, simple: bool) -> Option<Var> {
    // A member of a parameter record may be a constant: only a constant
    // prefix says what `r.x` is.
    match m.variability() {
        Some(ast::Variability::Constant) => Some(Var::Constant),
        Some(ast::Variability::Parameter) if simple => Some(Var::Parameter),
        Some(ast::Variability::Discrete) if simple => Some(Var::Variable),
        None if simple && !m.prefixes.outer => Some(Var::Variable),
        _ => None,
    }
}
