//! Argument checks of builtin operators (MLS 3.7, 10.3, 15.2, 15.3): the
//! types, variabilities and values their arguments must have. A check
//! only fires on what is known here (a type `Ctx::ety` infers, a literal
//! value, a variability `expr_variability` can tell).

use super::variability::Var;
use crate::Ctx;
use crate::eval::Scope;
use crate::instantiate::Node;
use crate::operators::Base;
use causa_base::{Diagnostic, Span, codes};
use causa_ir::{ast, flat};

/// A literal number, also under unary minus.
fn literal(e: &flat::Expr) -> Option<f64> {
    match e {
        flat::Expr::Integer(n) => Some(*n as f64),
        flat::Expr::Real(x) => Some(*x),
        flat::Expr::Unary {
            op: ast::UnaryOp::Minus,
            operand,
        } => literal(operand).map(|x| -x),
        _ => None,
    }
}

impl<'a> Ctx<'a> {
    /// Checks the arguments of a call of builtin `name` (`args` as
    /// written, `flat_args` translated); false when one is in error.
    pub(crate) fn check_builtin_call(
        &mut self,
        name: &str,
        args: &'a ast::CallArguments,
        flat_args: &[flat::Expr],
        sc: &Scope<'a>,
    ) -> bool {
        let span = |k: usize| args.positional.get(k).map(|a| a.span);
        let problem: Option<(String, Option<Span>)> = match name {
            "der" => self.der_problem(flat_args, sc).map(|m| (m, span(0))),
            "abs" | "sign" => flat_args.first().and_then(|a| {
                let t = self.ety(a, sc);
                matches!(t.base, Base::Bool | Base::Str | Base::Enum).then(|| {
                    (
                        format!("`{name}` needs a Real or Integer argument (MLS 3.7.1)"),
                        span(0),
                    )
                })
            }),
            "sqrt" | "log" | "log10" | "asin" | "acos" => {
                let x = flat_args.first().and_then(literal);
                let bad = x.is_some_and(|x| match name {
                    "sqrt" => x < 0.0,
                    "log" | "log10" => x <= 0.0,
                    _ => !(-1.0..=1.0).contains(&x),
                });
                bad.then(|| {
                    (
                        format!(
                            "`{name}({})` is outside the domain of `{name}` (MLS 3.7.1.2)",
                            x.unwrap_or_default()
                        ),
                        span(0),
                    )
                })
            }
            "size" => self.size_arg_problem(flat_args, sc).map(|m| (m, span(1))),
            "cardinality" => self.cardinality_problem(flat_args).map(|m| (m, span(0))),
            "inStream" | "actualStream" => {
                self.stream_problem(name, flat_args).map(|m| (m, span(0)))
            }
            "sample" if args.positional.len() == 2 => {
                // `sample(start, interval)`: both parameter expressions
                // (MLS 3.7.5); `sample(u, clock)` is the clocked form.
                let real_interval = matches!(
                    flat_args.get(1).map(|a| self.ety(a, sc).base),
                    Some(Base::Real | Base::Int)
                );
                let varying = real_interval
                    && self.expr_variability(&args.positional[0], sc) == Some(Var::Variable);
                varying.then(|| {
                    (
                        "the start time of `sample(start, interval)` must be a parameter expression (MLS 3.7.5)"
                            .to_owned(),
                        span(0),
                    )
                })
            }
            "delay" => self.delay_problem(args, flat_args, sc),
            _ => None,
        };
        match problem {
            Some((message, at)) => {
                let at = at.or(args.span);
                match at {
                    Some(at) => self
                        .diags
                        .push(Diagnostic::error(codes::ET001, message, at)),
                    None => return true,
                }
                false
            }
            None => true,
        }
    }

    /// `der(e)`: `e` a Real expression, and not a discrete-time variable
    /// (MLS 3.7.4, 3.8.3).
    fn der_problem(&mut self, flat_args: &[flat::Expr], sc: &Scope<'a>) -> Option<String> {
        let a = flat_args.first()?;
        let t = self.ety(a, sc);
        if matches!(t.base, Base::Int | Base::Bool | Base::Str | Base::Enum) {
            return Some("`der` needs a Real argument (MLS 3.7.4)".to_owned());
        }
        if let flat::Expr::Ref(r) = a
            && let [p] = r.parts.as_slice()
            && let Some(Node::Var(i)) = self.nodes.get(&p.name)
        {
            let v = &self.vars[*i];
            if v.ty == flat::Type::Real && v.variability == flat::Variability::Discrete {
                return Some(format!(
                    "`der({})`: a discrete-time variable has no derivative (MLS 3.7.4, 3.8.3)",
                    v.name
                ));
            }
        }
        None
    }

    /// `size(a, i)`: `i` a scalar Integer between 1 and `ndims(a)`
    /// (MLS 10.3.1).
    fn size_arg_problem(&mut self, flat_args: &[flat::Expr], sc: &Scope<'a>) -> Option<String> {
        let [a, i] = flat_args else { return None };
        let ti = self.ety(i, sc);
        if ti.base != Base::Unknown && (ti.dims > 0 || ti.base != Base::Int) {
            return Some(
                "the dimension of `size(a, i)` must be a scalar Integer (MLS 10.3.1)".to_owned(),
            );
        }
        let flat::Expr::Integer(k) = i else {
            return None;
        };
        let ta = self.ety(a, sc);
        if ta.base == Base::Unknown {
            return None;
        }
        (*k < 1 || *k as usize > ta.dims).then(|| {
            format!(
                "`size(a, {k})` of an array with {} dimensions (MLS 10.3.1 needs 1 <= i <= ndims(a))",
                ta.dims
            )
        })
    }

    /// `cardinality(c)`: `c` a connector (MLS 3.7.4.3).
    fn cardinality_problem(&self, flat_args: &[flat::Expr]) -> Option<String> {
        let flat::Expr::Ref(r) = flat_args.first()? else {
            return None;
        };
        let [p] = r.parts.as_slice() else { return None };
        let Some(Node::Var(i)) = self.nodes.get(&p.name) else {
            return None;
        };
        let base = p.name.split('[').next().unwrap_or(&p.name);
        let connector = self.connector_paths.contains(&p.name)
            || self.connector_paths.contains(base)
            || self.causal_vars.contains_key(i)
            || self.vars[*i].connector.is_some();
        (!connector).then(|| {
            format!(
                "`cardinality({})`: the argument must be a connector (MLS 3.7.4.3)",
                p.name
            )
        })
    }

    /// `inStream(v)`, `actualStream(v)`: `v` a stream variable (MLS 15.2,
    /// 15.3).
    fn stream_problem(&self, name: &str, flat_args: &[flat::Expr]) -> Option<String> {
        let flat::Expr::Ref(r) = flat_args.first()? else {
            return None;
        };
        let [p] = r.parts.as_slice() else { return None };
        let section = if name == "inStream" { "15.2" } else { "15.3" };
        // A variable of a record inside a connector takes the record
        // component's prefix; only direct connector members are told.
        let direct = p
            .name
            .rsplit_once('.')
            .is_some_and(|(parent, _)| self.connector_paths.contains(parent));
        match self.nodes.get(&p.name)? {
            Node::Var(i)
                if direct && self.vars[*i].connector != Some(flat::ConnectorKind::Stream) =>
            {
                Some(format!(
                    "`{name}({})`: the argument must be a stream variable (MLS {section})",
                    p.name
                ))
            }
            Node::Struct { .. } => Some(format!(
                "`{name}({})`: the argument must be a stream variable of a connector, not the connector (MLS {section})",
                p.name
            )),
            _ => None,
        }
    }

    /// `delay(e, delayTime, delayMax)`: `delayMax` a parameter expression
    /// (`delayTime` when there is no `delayMax`), and `0 <= delayTime <=
    /// delayMax` when both are literals (MLS 3.7.4).
    fn delay_problem(
        &mut self,
        args: &'a ast::CallArguments,
        flat_args: &[flat::Expr],
        sc: &Scope<'a>,
    ) -> Option<(String, Option<Span>)> {
        let fixed = match args.positional.len() {
            2 => 1,
            3 => 2,
            _ => return None,
        };
        let e = &args.positional[fixed];
        if self.expr_variability(e, sc) == Some(Var::Variable) {
            let what = if fixed == 1 { "delayTime" } else { "delayMax" };
            return Some((
                format!("`{what}` of `delay` must be a parameter expression (MLS 3.7.4)"),
                Some(e.span),
            ));
        }
        if let (Some(t), Some(m)) = (
            flat_args.get(1).and_then(literal),
            flat_args.get(2).and_then(literal),
        ) && !(0.0 <= t && t <= m)
        {
            return Some((
                format!("`delay`: delayTime {t} must lie in 0..delayMax = {m} (MLS 3.7.4)"),
                Some(args.positional[1].span),
            ));
        }
        None
    }
}
