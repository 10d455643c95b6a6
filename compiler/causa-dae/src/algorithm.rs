//! Algorithm sections of the model (MLS 11.1): executed symbolically, an
//! algorithm becomes one equation per assigned scalar, `v = e`, where `e`
//! is the value the statements leave in `v`. Before the statements run,
//! an assigned variable holds its start value when it is continuous and
//! `pre(v)` when it is discrete (MLS 11.1.2). A `when`-statement at the top
//! level of the section becomes a `when` with one assignment per variable
//! its branch assigns (those are discrete, MLS 8.3.5) and its `reinit`s.

use crate::expand::{Expander, ScalarEq, WhenEq};
use crate::sym;
use crate::value::{VResult, Val};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::dae::{WhenAction, WhenBranch};
use causa_ir::flat::{self, Expr, StatementKind};
use std::collections::HashMap;

/// The variables (base names) a statement list assigns, in order.
pub(crate) fn targets(stmts: &[flat::Statement], out: &mut Vec<String>) {
    let add = |t: &Expr, out: &mut Vec<String>| {
        if let Expr::Ref(r) = t {
            let name = r.parts[0].name.clone();
            if !out.contains(&name) {
                out.push(name);
            }
        }
    };
    for s in stmts {
        match &s.kind {
            StatementKind::Assignment { target, .. } => add(target, out),
            StatementKind::MultiAssignment { targets: ts, .. } => {
                for t in ts.iter().flatten() {
                    add(t, out);
                }
            }
            StatementKind::If {
                branches,
                else_branch,
            } => {
                for (_, b) in branches {
                    targets(b, out);
                }
                targets(else_branch, out);
            }
            StatementKind::For { body, .. } | StatementKind::While { body, .. } => {
                targets(body, out)
            }
            StatementKind::When { branches } => {
                for (_, b) in branches {
                    targets(b, out);
                }
            }
            _ => {}
        }
    }
}

impl<'a> Expander<'a> {
    /// Whether the scalar `name` keeps its value between events.
    pub(crate) fn is_discrete_scalar(&self, name: &str) -> bool {
        self.index.get(name).is_some_and(|&i| {
            let s = &self.scalars[i];
            s.flat.variability <= flat::Variability::Discrete || s.flat.ty != flat::Type::Real
        })
    }

    /// The value of `base` before the statements: start or `pre`.
    fn initial_value(&self, base: &str, in_when: bool) -> VResult<Val> {
        let v = self.whole(base)?;
        v.map(&mut |e| {
            let Some(name) = sym::try_ref_name(&e) else {
                return Ok(e);
            };
            if in_when || self.is_discrete_scalar(name) {
                return Ok(sym::call("pre", vec![e.clone()]));
            }
            let &i = self
                .index
                .get(name)
                .ok_or_else(|| format!("unknown variable `{name}`"))?;
            Ok(self
                .element_attribute(&self.scalars[i], "start")
                .unwrap_or(Expr::Integer(0)))
        })
    }

    fn whole(&self, base: &str) -> VResult<Val> {
        self.val(&sym::var(base))
    }

    /// Runs `stmts` with the assigned variables as locals; their values after.
    fn run_section(&self, stmts: &[flat::Statement], in_when: bool) -> VResult<Vec<(String, Val)>> {
        let mut assigned = Vec::new();
        targets(stmts, &mut assigned);
        // A field of a record assigned as a whole (`vp := f(); vp.a := e`)
        // is part of that record's local, not a variable of its own: one
        // equation per scalar (MLS 11.1.2).
        let whole = assigned.clone();
        assigned.retain(|b| {
            !whole.iter().any(|a| {
                b.len() > a.len() && b.starts_with(a.as_str()) && b[a.len()..].starts_with('.')
            })
        });
        let mut frame = HashMap::new();
        for base in &assigned {
            frame.insert(base.clone(), self.initial_value(base, in_when)?);
        }
        *self.work.borrow_mut() = 0;
        *self.inline_nodes.borrow_mut() = 0;
        self.frames.borrow_mut().push(frame);
        let r = self.exec_section(stmts);
        let frame = self.frames.borrow_mut().pop().unwrap_or_default();
        r?;
        Ok(assigned
            .into_iter()
            .filter_map(|b| frame.get(&b).cloned().map(|v| (b, v)))
            .collect())
    }

    /// Expands a model algorithm section into equations and `when`s.
    pub fn algorithm(
        &mut self,
        alg: &'a flat::Algorithm,
        out: &mut Vec<ScalarEq>,
        whens: &mut Vec<WhenEq>,
    ) -> Result<(), Diagnostic> {
        let span = alg.span;
        let err = |m: String| {
            if m.starts_with(crate::eval::ASSERT_FAILED) {
                return Diagnostic::error(codes::ED001, m, span);
            }
            Diagnostic::error(
                codes::ED001,
                format!("{m} in an algorithm section is not supported in simulation yet"),
                span,
            )
        };
        let (when_stmts, plain): (Vec<_>, Vec<_>) = alg
            .statements
            .iter()
            .cloned()
            .partition(|s| matches!(s.kind, StatementKind::When { .. }));
        let mut nested = Vec::new();
        targets(&plain, &mut nested);
        let mut in_whens = Vec::new();
        targets(&when_stmts, &mut in_whens);
        if let Some(both) = nested.iter().find(|n| in_whens.contains(n)) {
            return Err(err(format!(
                "`{both}` assigned both inside and outside a when-statement"
            )));
        }
        if !plain.is_empty() {
            let values = self.run_section(&plain, false).map_err(&err)?;
            for (base, v) in values {
                let lhs = self.whole(&base).map_err(&err)?;
                for (l, r) in Val::pairs(lhs, v).map_err(&err)? {
                    out.push(ScalarEq {
                        lhs: l,
                        rhs: r,
                        span,
                    });
                }
            }
        }
        for s in &when_stmts {
            let StatementKind::When { branches } = &s.kind else {
                continue;
            };
            let mut out_branches = Vec::new();
            for (c, body) in branches {
                let items = self.expand(c).map_err(&err)?;
                if items.is_empty() {
                    return Err(err("an empty when condition".into()));
                }
                *self.when_actions.borrow_mut() = Some(Vec::new());
                let n_aux = self.aux.borrow().len();
                let values = self.run_section(body, true);
                let mut actions = self.when_actions.borrow_mut().take().unwrap_or_default();
                let values = values.map_err(&err)?;
                for (base, v) in values {
                    let lhs = self.whole(&base).map_err(&err)?;
                    for (l, r) in Val::pairs(lhs, v).map_err(&err)? {
                        let Some(name) = sym::try_ref_name(&l).map(str::to_owned) else {
                            return Err(err(format!("the assignment to `{l}`")));
                        };
                        // Unchanged elements keep their value (`pre`).
                        if r == sym::call("pre", vec![l.clone()]) {
                            continue;
                        }
                        if let Some(&i) = self.index.get(&name) {
                            self.scalars[i].when_assigned = true;
                        }
                        actions.push(WhenAction::Assign {
                            target: name,
                            value: r,
                            span: s.span,
                        });
                    }
                }
                self.when_aux(n_aux, &mut actions, s.span);
                // MLS 8.3.5.1: one branch per element of a vector
                // condition, each with its own edge (as for when-equations).
                for condition in items {
                    out_branches.push(WhenBranch {
                        condition,
                        actions: actions.clone(),
                        span: s.span,
                    });
                }
            }
            whens.push(WhenEq {
                branches: out_branches,
                span: s.span,
            });
        }
        Ok(())
    }

    fn exec_section(&self, stmts: &[flat::Statement]) -> VResult<()> {
        self.exec_statements("the algorithm section", stmts)
    }

    /// A `reinit`, `terminate` or `assert` inside a when-statement of an
    /// algorithm, guarded by `dead` (true where an earlier `return` or the
    /// enclosing `if` excludes it).
    pub(crate) fn when_action(
        &self,
        function: &str,
        arguments: &[Expr],
        span: Span,
        dead: &Expr,
    ) -> VResult<bool> {
        // A statement of a function being compiled (its own body or a
        // callee inlined into it, `Modelica.Utilities.Streams.error` in a
        // run-time branch of `Files.removeFile`) belongs to the compiled
        // body: its assert runs there, under that body's branches.
        if self.when_actions.borrow().is_none() || self.compiling() {
            return Ok(false);
        }
        // Where the statement happens: the enclosing `if` branches, and
        // no earlier `return`.
        let mut cond = self.path_condition();
        if !matches!(dead, Expr::Bool(false)) {
            cond = Some(match cond {
                Some(p) => sym::bin(causa_ir::ast::BinaryOp::And, p, not(dead.clone())),
                None => not(dead.clone()),
            });
        }
        let action = match (function, arguments) {
            ("reinit", [x, v]) => {
                let x = self.val(x)?.into_scalar()?;
                let v = self.val(v)?.into_scalar()?;
                let Some(state) = sym::try_ref_name(&x).map(str::to_owned) else {
                    return Err(format!("reinit of `{x}`"));
                };
                let value = match &cond {
                    None => v,
                    Some(c) => Expr::If {
                        branches: vec![(c.clone(), v)],
                        else_value: Box::new(x.clone()),
                    },
                };
                WhenAction::Reinit { state, value, span }
            }
            ("assert", [c, ..]) => {
                let (message, level) = self.assert_parts(arguments, &[]);
                let c = self.val(c)?.into_scalar()?;
                WhenAction::Assert {
                    condition: match &cond {
                        None => c,
                        Some(g) => Expr::If {
                            branches: vec![(g.clone(), c)],
                            else_value: Box::new(Expr::Bool(true)),
                        },
                    },
                    message,
                    level,
                    span,
                }
            }
            ("terminate", args) => {
                if cond.is_some() {
                    return Err("a conditional terminate".into());
                }
                WhenAction::Terminate {
                    message: match args.first() {
                        Some(Expr::String(s)) => s.clone(),
                        _ => String::new(),
                    },
                    span,
                }
            }
            _ => return Ok(false),
        };
        if let Some(list) = self.when_actions.borrow_mut().as_mut() {
            list.push(action);
        }
        Ok(true)
    }
}

fn not(e: Expr) -> Expr {
    Expr::Unary {
        op: causa_ir::ast::UnaryOp::Not,
        operand: Box::new(e),
    }
}
