//! Rules on equations and loops that need the translated model: `for`
//! ranges (MLS 8.3.2, 11.2.2), if-equations with time-varying conditions
//! (MLS 8.3.4), the number of outputs a multi-output call has
//! (MLS 8.3.1, 11.2.1.1) and cyclic bindings of parameters and constants
//! (MLS 4.4.3).

use super::variability::Var;
use crate::Ctx;
use crate::eval::Scope;
use crate::instantiate::Node;
use crate::operators::Base;
use causa_base::{Diagnostic, Span, codes};
use causa_ir::{ast, flat};
use std::collections::HashMap;

impl<'a> Ctx<'a> {
    /// The range of each `for` index is a vector (MLS 8.3.2, 11.2.2) and,
    /// in an equation, a parameter expression (MLS 8.3.2). False when one
    /// is in error.
    pub(crate) fn check_for_ranges(
        &mut self,
        indices: &'a [ast::ForIndex],
        sc: &Scope<'a>,
        equation: bool,
    ) -> bool {
        let section = if equation { "8.3.2" } else { "11.2.2" };
        let Some(range) = indices.first().and_then(|i| i.range.as_ref()) else {
            return true;
        };
        let mark = self.diags.len();
        let translated = self.expr(range, sc);
        self.diags.truncate(mark);
        if let Ok(r) = &translated
            && !matches!(r, flat::Expr::Range { .. })
        {
            let t = self.ety(r, sc);
            if matches!(t.base, Base::Int | Base::Real | Base::Bool | Base::Enum) && t.dims != 1 {
                let what = if t.dims == 0 {
                    "a scalar".to_owned()
                } else {
                    format!("an array of {} dimensions", t.dims)
                };
                self.diags.push(Diagnostic::error(
                    codes::EF003,
                    format!(
                        "the range of a `for` loop must be a vector, not {what} (MLS {section})"
                    ),
                    range.span,
                ));
                return false;
            }
        }
        if equation && self.expr_variability(range, sc) == Some(Var::Variable) {
            self.diags.push(Diagnostic::error(
                codes::EF003,
                "the range of a `for`-equation must be a parameter expression (MLS 8.3.2)",
                range.span,
            ));
            return false;
        }
        true
    }

    /// `(a, b, c) = f(x)`: `f` has at least as many outputs as there are
    /// targets (MLS 8.3.1, 11.2.1.1).
    pub(crate) fn check_output_count(&mut self, targets: usize, call: &flat::Expr, span: Span) {
        let flat::Expr::Call {
            function,
            builtin: false,
            ..
        } = call
        else {
            return;
        };
        let Some(Some(f)) = self.functions.get(function) else {
            return;
        };
        let outputs = f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Output)
            .count();
        if targets > outputs {
            self.diags.push(Diagnostic::error(
                codes::EF003,
                format!(
                    "{targets} results are taken from `{function}`, which has {outputs} outputs (MLS 8.3.1, 11.2.1.1)"
                ),
                span,
            ));
        }
    }

    /// A function called in an expression has an output (MLS 12.4.3);
    /// false when it has none.
    pub(crate) fn check_call_has_result(&mut self, call: &flat::Expr, span: Span) -> bool {
        let flat::Expr::Call {
            function,
            builtin: false,
            ..
        } = call
        else {
            return true;
        };
        let Some(Some(f)) = self.functions.get(function) else {
            return true;
        };
        if f.external.is_some()
            || f.variables.is_empty()
            || f.variables
                .iter()
                .any(|v| v.causality == flat::Causality::Output)
        {
            return true;
        }
        self.diags.push(Diagnostic::error(
            codes::EF003,
            format!("`{function}` has no output and cannot be used in an expression (MLS 12.4.3)"),
            span,
        ));
        false
    }

    /// The scalar size of an expression when it is known here.
    fn scalar_size(&self, e: &flat::Expr) -> Option<u64> {
        match e {
            flat::Expr::Integer(_) | flat::Expr::Real(_) | flat::Expr::Bool(_) => Some(1),
            flat::Expr::Ref(r) => {
                let [p] = r.parts.as_slice() else { return None };
                let Some(Node::Var(i)) = self.nodes.get(&p.name) else {
                    return None;
                };
                let v = &self.vars[*i];
                if p.subscripts.is_empty() {
                    return v.dims.iter().try_fold(1u64, |n, d| match d {
                        flat::Dim::Fixed(k) => Some(n * k),
                        _ => None,
                    });
                }
                let scalar_index = |s: &flat::Subscript| {
                    matches!(s, flat::Subscript::Expr(x)
                        if !matches!(x, flat::Expr::Range { .. } | flat::Expr::Array(_)))
                };
                (p.subscripts.len() == v.dims.len() && p.subscripts.iter().all(scalar_index))
                    .then_some(1)
            }
            flat::Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } if function == "der" || function == "pre" => self.scalar_size(arguments.first()?),
            flat::Expr::Unary { operand, .. } => self.scalar_size(operand),
            _ => None,
        }
    }

    /// The number of scalar equations of `eqs`, when it is known here.
    fn equation_count(&self, eqs: &[flat::Equation]) -> Option<u64> {
        let mut n = 0;
        for e in eqs {
            n += match &e.kind {
                flat::EquationKind::Simple { lhs, rhs } => {
                    self.scalar_size(lhs).or_else(|| self.scalar_size(rhs))?
                }
                flat::EquationKind::Call { .. } => 0,
                flat::EquationKind::If {
                    branches,
                    else_branch,
                } => {
                    let first = self.equation_count(&branches.first()?.1)?;
                    let other = self.equation_count(else_branch)?;
                    if first != other {
                        return None;
                    }
                    first
                }
                _ => return None,
            };
        }
        Some(n)
    }

    /// An if-equation whose conditions vary with time has as many
    /// equations in each branch, with the `else` branch counted as empty
    /// when missing (MLS 8.3.4). `eqs` are the model's equations outside
    /// `when`.
    pub(crate) fn check_if_equation_counts(&mut self, eqs: &[flat::Equation]) {
        for e in eqs {
            let flat::EquationKind::If {
                branches,
                else_branch,
            } = &e.kind
            else {
                continue;
            };
            for (_, b) in branches {
                self.check_if_equation_counts(b);
            }
            self.check_if_equation_counts(else_branch);
            let varying = branches.iter().any(|(c, _)| {
                let mut refs = Vec::new();
                collect_refs(c, &mut refs);
                refs.iter().any(|n| {
                    n == "time"
                        || matches!(self.nodes.get(n), Some(Node::Var(i))
                            if matches!(self.vars[*i].variability,
                                flat::Variability::Continuous | flat::Variability::Discrete))
                })
            });
            if !varying {
                continue;
            }
            let mut counts = Vec::new();
            for (_, b) in branches {
                counts.push(self.equation_count(b));
            }
            counts.push(self.equation_count(else_branch));
            let known: Vec<u64> = counts.iter().flatten().copied().collect();
            if known.len() == counts.len() && known.iter().any(|&k| k != known[0]) {
                let shown = known
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(", ");
                let missing = if else_branch.is_empty() {
                    " (a missing `else` has none)"
                } else {
                    ""
                };
                self.diags.push(Diagnostic::error(
                    codes::EF003,
                    format!(
                        "the branches of an if-equation with time-varying conditions have {shown} equations{missing}; they need as many each (MLS 8.3.4)"
                    ),
                    e.span,
                ));
            }
        }
    }

    /// A `discrete` Real variable is assigned in `when` clauses, so it has
    /// no binding equation (MLS 4.4.4).
    pub(crate) fn check_discrete_bindings(&mut self) {
        let bad: Vec<(String, Span)> = self
            .vars
            .iter()
            .filter(|v| {
                v.ty == flat::Type::Real
                    && v.variability == flat::Variability::Discrete
                    && v.binding.is_some()
            })
            .map(|v| (v.name.clone(), v.span))
            .collect();
        for (name, span) in bad {
            self.diags.push(Diagnostic::error(
                codes::ET002,
                format!(
                    "the discrete Real `{name}` has a binding equation; a discrete-time Real is assigned in `when` clauses (MLS 4.4.4)"
                ),
                span,
            ));
        }
    }

    /// A parameter or constant whose binding depends on itself
    /// (MLS 4.4.3: bindings of parameters and constants are acyclic).
    pub(crate) fn check_binding_cycles(&mut self) {
        let fixed: HashMap<&str, usize> = self
            .vars
            .iter()
            .enumerate()
            .filter(|(_, v)| {
                v.binding.is_some()
                    && matches!(
                        v.variability,
                        flat::Variability::Parameter | flat::Variability::Constant
                    )
            })
            .map(|(i, v)| (v.name.as_str(), i))
            .collect();
        if fixed.is_empty() {
            return;
        }
        let mut edges: HashMap<usize, Vec<usize>> = HashMap::new();
        for &i in fixed.values() {
            let mut refs = Vec::new();
            if let Some(b) = &self.vars[i].binding {
                collect_unconditional_refs(b, &mut refs);
            }
            let out: Vec<usize> = refs
                .iter()
                .filter_map(|n| fixed.get(n.as_str()).copied())
                .collect();
            edges.insert(i, out);
        }
        // Depth-first search with colours: 1 on the stack, 2 done.
        let mut colour: HashMap<usize, u8> = HashMap::new();
        let mut cyclic: Vec<usize> = Vec::new();
        let mut order: Vec<usize> = fixed.values().copied().collect();
        order.sort_unstable();
        for &start in &order {
            if colour.contains_key(&start) {
                continue;
            }
            let mut stack: Vec<(usize, usize)> = vec![(start, 0)];
            colour.insert(start, 1);
            while let Some(&mut (v, ref mut k)) = stack.last_mut() {
                let next = edges.get(&v).and_then(|e| e.get(*k)).copied();
                *k += 1;
                match next {
                    Some(w) => match colour.get(&w) {
                        None => {
                            colour.insert(w, 1);
                            stack.push((w, 0));
                        }
                        Some(1) => cyclic.push(w),
                        _ => {}
                    },
                    None => {
                        colour.insert(v, 2);
                        stack.pop();
                    }
                }
            }
        }
        cyclic.sort_unstable();
        cyclic.dedup();
        for i in cyclic {
            let v = &self.vars[i];
            let message = format!(
                "the binding of `{}` depends on itself (MLS 4.4.3: bindings of parameters and constants are acyclic)",
                v.name
            );
            let span = v.span;
            self.diags
                .push(Diagnostic::error(codes::ET002, message, span));
        }
    }
}

/// The names an expression reads outside the branches of if-expressions:
/// `T_start = if use_T_start then T0 else f(h_start)` with `h_start`
/// bound the other way round is no cycle when the conditions exclude each
/// other, which is told only once they are evaluated.
fn collect_unconditional_refs(e: &flat::Expr, out: &mut Vec<String>) {
    match e {
        flat::Expr::If { branches, .. } => {
            for (c, _) in branches {
                collect_refs(c, out);
            }
        }
        flat::Expr::Binary { lhs, rhs, .. } => {
            collect_unconditional_refs(lhs, out);
            collect_unconditional_refs(rhs, out);
        }
        flat::Expr::Unary { operand, .. } => collect_unconditional_refs(operand, out),
        flat::Expr::Call {
            arguments, named, ..
        } => {
            for a in arguments {
                collect_unconditional_refs(a, out);
            }
            for (_, a) in named {
                collect_unconditional_refs(a, out);
            }
        }
        flat::Expr::Array(items) => items
            .iter()
            .for_each(|x| collect_unconditional_refs(x, out)),
        _ => collect_refs(e, out),
    }
}

/// The variable names an expression reads, subscripts included.
fn collect_refs(e: &flat::Expr, out: &mut Vec<String>) {
    use flat::Expr as E;
    let subs = |subs: &[flat::Subscript], out: &mut Vec<String>| {
        for s in subs {
            if let flat::Subscript::Expr(x) = s {
                collect_refs(x, out);
            }
        }
    };
    match e {
        E::Ref(r) => {
            if let [p] = r.parts.as_slice() {
                out.push(p.name.clone());
            }
            for p in &r.parts {
                subs(&p.subscripts, out);
            }
        }
        E::Call {
            arguments, named, ..
        } => {
            for a in arguments {
                collect_refs(a, out);
            }
            for (_, a) in named {
                collect_refs(a, out);
            }
        }
        E::Reduction {
            element, iterators, ..
        }
        | E::Comprehension { element, iterators } => {
            collect_refs(element, out);
            for (_, r) in iterators {
                collect_refs(r, out);
            }
        }
        E::Unary { operand, .. } => collect_refs(operand, out),
        E::Binary { lhs, rhs, .. } => {
            collect_refs(lhs, out);
            collect_refs(rhs, out);
        }
        E::If {
            branches,
            else_value,
        } => {
            for (c, v) in branches {
                collect_refs(c, out);
                collect_refs(v, out);
            }
            collect_refs(else_value, out);
        }
        E::Range { start, step, stop } => {
            collect_refs(start, out);
            if let Some(s) = step {
                collect_refs(s, out);
            }
            collect_refs(stop, out);
        }
        E::Array(items) => items.iter().for_each(|x| collect_refs(x, out)),
        E::Matrix(rows) => rows.iter().flatten().for_each(|x| collect_refs(x, out)),
        E::Tuple(items) => items.iter().flatten().for_each(|x| collect_refs(x, out)),
        E::Index { base, subscripts } => {
            collect_refs(base, out);
            subs(subscripts, out);
        }
        E::Member { base, .. } => collect_refs(base, out),
        E::PartialApplication { named, .. } => {
            for (_, a) in named {
                collect_refs(a, out);
            }
        }
        E::Integer(_)
        | E::Real(_)
        | E::Bool(_)
        | E::String(_)
        | E::Iterator(_)
        | E::EnumLiteral { .. }
        | E::End => {}
    }
}
