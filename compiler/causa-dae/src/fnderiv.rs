//! Derivatives of compiled functions (MLS 12.7.1: a tool may differentiate
//! a function's algorithm where no `derivative` annotation gives one).
//!
//! Index reduction differentiates `F@k(a1, …, an)`, output `k` of the
//! compiled function `F`, to `F$der@k(a1, …, an, der(a1), …, der(an))`
//! ([`time_derivative_call`]). The function `F$der` is made here by
//! forward-mode differentiation of `F`'s body as a source transformation:
//! every variable `v` gets a tangent `v'`, each assignment `v := e` first
//! assigns `v' := e'` (the chain rule, on the values before the
//! assignment) and then `v := e`; control flow is kept, so the tangent of
//! a loop that iterates to convergence is the tangent of its iterates.
//! The inputs of `F$der` are `F`'s inputs followed by their tangents, its
//! outputs the tangents of `F`'s outputs. A call of another compiled
//! function `G@k` in the body differentiates to `G$der@k`, made the same
//! way. A call of an external function has no derivative here (an error
//! naming it). [`complete`] makes every `F$der` the DAE calls.

use causa_base::{Diagnostic, codes};
use causa_ir::dae;
use causa_ir::flat::Expr;
use causa_ir::solve::{self, BinaryOp, CmpOp, FnExpr, FnExtArg, FnExtKind, FnStmt, UnaryOp};
use std::collections::{HashMap, HashSet};

/// The suffix of a derivative function's name.
const DER: &str = "$der";

/// The time derivative of a call of a compiled function's output
/// (`F@k(args)`), given the arguments' derivatives; `None` when `function`
/// is not a compiled function's callable.
pub fn time_derivative_call(function: &str, args: &[Expr], dargs: Vec<Expr>) -> Option<Expr> {
    let (f, k) = solve::split_callable(function)?;
    let mut arguments = args.to_vec();
    arguments.extend(dargs);
    Some(Expr::Call {
        function: solve::callable_name(&format!("{f}{DER}"), k),
        builtin: false,
        arguments,
        named: Vec::new(),
    })
}

/// Adds to `dae.functions` every derivative function (`F$der`) that the
/// DAE's expressions, or the functions' bodies, call and that is not there
/// yet. A function that cannot be differentiated is `ED003`.
pub fn complete(dae: &mut dae::Dae, diagnostics: &mut Vec<Diagnostic>) {
    let mut wanted: Vec<String> = Vec::new();
    let mut seen = HashSet::new();
    {
        let mut note = |e: &Expr| {
            crate::sym::walk(e, &mut |x| {
                if let Expr::Call {
                    function,
                    builtin: false,
                    ..
                } = x
                    && let Some((f, _)) = solve::split_callable(function)
                    && f.ends_with(DER)
                    && seen.insert(f.to_owned())
                {
                    wanted.push(f.to_owned());
                }
            });
        };
        for e in dae
            .equations
            .iter()
            .chain(&dae.initial_equations)
            .chain(&dae.discrete_equations)
        {
            note(&e.lhs);
            note(&e.rhs);
        }
        for b in &dae.blocks {
            match b {
                dae::Block::Solved { solution, .. } => note(solution),
                dae::Block::Implicit { torn, .. } => torn.iter().for_each(|t| note(&t.solution)),
            }
        }
    }
    let mut have: HashMap<String, usize> = dae
        .functions
        .iter()
        .enumerate()
        .map(|(i, f)| (f.name.clone(), i))
        .collect();
    for name in wanted {
        if let Err(m) = ensure(&mut dae.functions, &mut have, &name, 0) {
            diagnostics.push(Diagnostic::error(
                codes::ED003,
                format!("index reduction must differentiate the function `{name}`, but {m}"),
                dae.span,
            ));
        }
    }
}

/// Makes the function `name` exist when it is a derivative (`F$der`) of
/// one that exists (or can be made).
fn ensure(
    functions: &mut Vec<solve::Function>,
    have: &mut HashMap<String, usize>,
    name: &str,
    depth: usize,
) -> Result<usize, String> {
    if let Some(&i) = have.get(name) {
        return Ok(i);
    }
    let Some(base) = name.strip_suffix(DER) else {
        return Err(format!("`{name}` is not a compiled function"));
    };
    if depth > 64 {
        return Err(format!("`{name}` differentiates too deeply"));
    }
    let i = ensure(functions, have, base, depth + 1)?;
    let mut callees = Vec::new();
    let f = differentiate(&functions[i], &mut callees)?;
    let index = functions.len();
    functions.push(f);
    have.insert(name.to_owned(), index);
    for c in callees {
        ensure(functions, have, &c, depth + 1)?;
    }
    Ok(index)
}

/// The variables of the derivative function: `F`'s inputs, their tangents,
/// then `F`'s other variables and their tangents.
struct Layout {
    n_inputs: u32,
    n_vars: u32,
}

impl Layout {
    fn primal(&self, v: u32) -> u32 {
        if v < self.n_inputs {
            v
        } else {
            v + self.n_inputs
        }
    }

    fn tangent(&self, v: u32) -> u32 {
        if v < self.n_inputs {
            self.n_inputs + v
        } else {
            self.n_vars + v
        }
    }
}

/// `F$der` of `f`; `callees` receives the derivative functions its body
/// calls.
pub fn differentiate(
    f: &solve::Function,
    callees: &mut Vec<String>,
) -> Result<solve::Function, String> {
    let l = Layout {
        n_inputs: f.n_inputs,
        n_vars: f.n_vars,
    };
    let mut cx = Cx { l: &l, callees };
    let body = cx.stmts(&f.body)?;
    Ok(solve::Function {
        name: format!("{}{DER}", f.name),
        n_inputs: 2 * f.n_inputs,
        n_vars: 2 * f.n_vars,
        outputs: f.outputs.iter().map(|&o| l.tangent(o)).collect(),
        body,
        span: f.span,
        impure: f.impure,
    })
}

struct Cx<'a> {
    l: &'a Layout,
    callees: &'a mut Vec<String>,
}

fn zero() -> FnExpr {
    FnExpr::Const(0.0)
}

fn is_zero(e: &FnExpr) -> bool {
    matches!(e, FnExpr::Const(c) if *c == 0.0)
}

fn bin(op: BinaryOp, a: FnExpr, b: FnExpr) -> FnExpr {
    FnExpr::Binary(op, Box::new(a), Box::new(b))
}

fn un(op: UnaryOp, a: FnExpr) -> FnExpr {
    FnExpr::Unary(op, Box::new(a))
}

fn mul(a: FnExpr, b: FnExpr) -> FnExpr {
    if is_zero(&a) || is_zero(&b) {
        zero()
    } else {
        bin(BinaryOp::Mul, a, b)
    }
}

fn add(a: FnExpr, b: FnExpr) -> FnExpr {
    if is_zero(&a) {
        b
    } else if is_zero(&b) {
        a
    } else {
        bin(BinaryOp::Add, a, b)
    }
}

fn sub(a: FnExpr, b: FnExpr) -> FnExpr {
    if is_zero(&b) {
        a
    } else if is_zero(&a) {
        un(UnaryOp::Neg, b)
    } else {
        bin(BinaryOp::Sub, a, b)
    }
}

fn div(a: FnExpr, b: FnExpr) -> FnExpr {
    if is_zero(&a) {
        zero()
    } else {
        bin(BinaryOp::Div, a, b)
    }
}

/// `if d <> 0 then term else 0`: a term of the chain rule that is not
/// evaluated where its tangent is zero (the factor may be infinite or
/// undefined there: `sqrt` at 0, `log` of a negative base of `^`), as the
/// interpreter's dual numbers do.
fn guarded(d: &FnExpr, term: FnExpr) -> FnExpr {
    if is_zero(d) || is_zero(&term) {
        return zero();
    }
    if matches!(d, FnExpr::Const(_)) {
        return term;
    }
    FnExpr::Select(
        Box::new(FnExpr::Compare(
            CmpOp::Ne,
            Box::new(d.clone()),
            Box::new(zero()),
        )),
        Box::new(term),
        Box::new(zero()),
    )
}

impl Cx<'_> {
    /// `e` on the derivative function's variables.
    fn primal(&self, e: &FnExpr) -> FnExpr {
        let p = |x: &FnExpr| Box::new(self.primal(x));
        match e {
            FnExpr::Const(c) => FnExpr::Const(*c),
            FnExpr::Var(v) => FnExpr::Var(self.l.primal(*v)),
            FnExpr::Unary(op, a) => FnExpr::Unary(*op, p(a)),
            FnExpr::Binary(op, a, b) => FnExpr::Binary(*op, p(a), p(b)),
            FnExpr::PowI(a, n) => FnExpr::PowI(p(a), *n),
            FnExpr::Compare(op, a, b) => FnExpr::Compare(*op, p(a), p(b)),
            FnExpr::Select(c, a, b) => FnExpr::Select(p(c), p(a), p(b)),
            FnExpr::Call { function, args } => FnExpr::Call {
                function: function.clone(),
                args: args.iter().map(|a| self.primal(a)).collect(),
            },
            FnExpr::Index { index, items } => FnExpr::Index {
                index: p(index),
                items: items.iter().map(|a| self.primal(a)).collect(),
            },
        }
    }

    /// The tangent of `e` (forward mode, the chain rule of each operation).
    fn tangent(&mut self, e: &FnExpr) -> Result<FnExpr, String> {
        Ok(match e {
            FnExpr::Const(_) | FnExpr::Compare(..) => zero(),
            FnExpr::Var(v) => FnExpr::Var(self.l.tangent(*v)),
            FnExpr::Unary(op, a) => {
                let da = self.tangent(a)?;
                if is_zero(&da) {
                    return Ok(zero());
                }
                let x = self.primal(a);
                let u = |op: UnaryOp| un(op, x.clone());
                let c = FnExpr::Const;
                match op {
                    UnaryOp::Neg => un(UnaryOp::Neg, da),
                    UnaryOp::Not | UnaryOp::Sign | UnaryOp::Floor | UnaryOp::Ceil => zero(),
                    UnaryOp::Abs => mul(u(UnaryOp::Sign), da),
                    UnaryOp::Sqrt => guarded(&da, div(da.clone(), mul(c(2.0), u(UnaryOp::Sqrt)))),
                    UnaryOp::Sin => mul(u(UnaryOp::Cos), da),
                    UnaryOp::Cos => mul(un(UnaryOp::Neg, u(UnaryOp::Sin)), da),
                    UnaryOp::Tan => div(da, FnExpr::PowI(Box::new(u(UnaryOp::Cos)), 2)),
                    UnaryOp::Asin | UnaryOp::Acos => {
                        let r = div(
                            da.clone(),
                            un(
                                UnaryOp::Sqrt,
                                sub(c(1.0), FnExpr::PowI(Box::new(x.clone()), 2)),
                            ),
                        );
                        let r = if *op == UnaryOp::Acos {
                            un(UnaryOp::Neg, r)
                        } else {
                            r
                        };
                        guarded(&da, r)
                    }
                    UnaryOp::Atan => div(da, add(c(1.0), FnExpr::PowI(Box::new(x.clone()), 2))),
                    UnaryOp::Sinh => mul(u(UnaryOp::Cosh), da),
                    UnaryOp::Cosh => mul(u(UnaryOp::Sinh), da),
                    UnaryOp::Tanh => {
                        mul(sub(c(1.0), FnExpr::PowI(Box::new(u(UnaryOp::Tanh)), 2)), da)
                    }
                    UnaryOp::Exp => mul(u(UnaryOp::Exp), da),
                    UnaryOp::Log => guarded(&da, div(da.clone(), x.clone())),
                    UnaryOp::Log10 => guarded(
                        &da,
                        div(da.clone(), mul(x.clone(), c(std::f64::consts::LN_10))),
                    ),
                }
            }
            FnExpr::Binary(op, a, b) => {
                let (da, db) = (self.tangent(a)?, self.tangent(b)?);
                if is_zero(&da) && is_zero(&db) {
                    return Ok(zero());
                }
                let (pa, pb) = (self.primal(a), self.primal(b));
                match op {
                    BinaryOp::Add => add(da, db),
                    BinaryOp::Sub => sub(da, db),
                    BinaryOp::Mul => add(mul(da, pb), mul(pa, db)),
                    BinaryOp::Div => {
                        let q = bin(BinaryOp::Div, pa, pb.clone());
                        div(sub(da, mul(q, db)), pb)
                    }
                    BinaryOp::Pow => {
                        // d(a^b) = b a^(b-1) da + a^b log(a) db
                        let first = mul(
                            mul(
                                pb.clone(),
                                bin(
                                    BinaryOp::Pow,
                                    pa.clone(),
                                    sub(pb.clone(), FnExpr::Const(1.0)),
                                ),
                            ),
                            da.clone(),
                        );
                        let second = mul(
                            mul(bin(BinaryOp::Pow, pa.clone(), pb), un(UnaryOp::Log, pa)),
                            db.clone(),
                        );
                        add(guarded(&da, first), guarded(&db, second))
                    }
                    BinaryOp::Atan2 => div(
                        sub(mul(pb.clone(), da), mul(pa.clone(), db)),
                        add(FnExpr::PowI(Box::new(pa), 2), FnExpr::PowI(Box::new(pb), 2)),
                    ),
                    BinaryOp::Min | BinaryOp::Max => {
                        let cmp = if *op == BinaryOp::Min {
                            CmpOp::Lt
                        } else {
                            CmpOp::Gt
                        };
                        FnExpr::Select(
                            Box::new(FnExpr::Compare(cmp, Box::new(pa), Box::new(pb))),
                            Box::new(da),
                            Box::new(db),
                        )
                    }
                    BinaryOp::Mod => {
                        sub(da, mul(un(UnaryOp::Floor, bin(BinaryOp::Div, pa, pb)), db))
                    }
                    BinaryOp::Rem => sub(da, mul(bin(BinaryOp::DivTrunc, pa, pb), db)),
                    BinaryOp::DivTrunc | BinaryOp::And | BinaryOp::Or => zero(),
                }
            }
            FnExpr::PowI(a, n) => {
                let da = self.tangent(a)?;
                if *n == 0 {
                    zero()
                } else if *n == 1 {
                    da
                } else {
                    let pa = self.primal(a);
                    mul(
                        mul(
                            FnExpr::Const(f64::from(*n)),
                            FnExpr::PowI(Box::new(pa), n - 1),
                        ),
                        da,
                    )
                }
            }
            FnExpr::Select(c, a, b) => {
                let (da, db) = (self.tangent(a)?, self.tangent(b)?);
                if is_zero(&da) && is_zero(&db) {
                    return Ok(zero());
                }
                FnExpr::Select(Box::new(self.primal(c)), Box::new(da), Box::new(db))
            }
            FnExpr::Call { function, args } => {
                let dargs = args
                    .iter()
                    .map(|a| self.tangent(a))
                    .collect::<Result<Vec<_>, _>>()?;
                if dargs.iter().all(is_zero) {
                    return Ok(zero());
                }
                let Some((g, k)) = solve::split_callable(function) else {
                    return Err(format!(
                        "the derivative of the external function `{function}` is not known"
                    ));
                };
                let name = format!("{g}{DER}");
                if !self.callees.contains(&name) {
                    self.callees.push(name.clone());
                }
                let mut all: Vec<FnExpr> = args.iter().map(|a| self.primal(a)).collect();
                all.extend(dargs);
                FnExpr::Call {
                    function: solve::callable_name(&name, k),
                    args: all,
                }
            }
            FnExpr::Index { index, items } => {
                let ditems = items
                    .iter()
                    .map(|a| self.tangent(a))
                    .collect::<Result<Vec<_>, _>>()?;
                if ditems.iter().all(is_zero) {
                    return Ok(zero());
                }
                FnExpr::Index {
                    index: Box::new(self.primal(index)),
                    items: ditems,
                }
            }
        })
    }

    fn stmts(&mut self, body: &[FnStmt]) -> Result<Vec<FnStmt>, String> {
        let mut out = Vec::with_capacity(2 * body.len());
        for s in body {
            match s {
                FnStmt::Assign { var, value } => {
                    // The tangent first: it reads the values before the
                    // assignment (`x := x * x`).
                    out.push(FnStmt::Assign {
                        var: self.l.tangent(*var),
                        value: self.tangent(value)?,
                    });
                    out.push(FnStmt::Assign {
                        var: self.l.primal(*var),
                        value: self.primal(value),
                    });
                }
                FnStmt::AssignIndex { index, vars, value } => {
                    out.push(FnStmt::AssignIndex {
                        index: self.primal(index),
                        vars: vars.iter().map(|&v| self.l.tangent(v)).collect(),
                        value: self.tangent(value)?,
                    });
                    out.push(FnStmt::AssignIndex {
                        index: self.primal(index),
                        vars: vars.iter().map(|&v| self.l.primal(v)).collect(),
                        value: self.primal(value),
                    });
                }
                FnStmt::If {
                    branches,
                    else_body,
                } => out.push(FnStmt::If {
                    branches: branches
                        .iter()
                        .map(|(c, b)| Ok((self.primal(c), self.stmts(b)?)))
                        .collect::<Result<_, String>>()?,
                    else_body: self.stmts(else_body)?,
                }),
                FnStmt::While { condition, body } => out.push(FnStmt::While {
                    condition: self.primal(condition),
                    body: self.stmts(body)?,
                }),
                FnStmt::For {
                    var,
                    start,
                    step,
                    stop,
                    body,
                } => {
                    // The loop variable is piecewise constant.
                    let mut inner = vec![FnStmt::Assign {
                        var: self.l.tangent(*var),
                        value: zero(),
                    }];
                    inner.extend(self.stmts(body)?);
                    out.push(FnStmt::For {
                        var: self.l.primal(*var),
                        start: self.primal(start),
                        step: self.primal(step),
                        stop: self.primal(stop),
                        body: inner,
                    });
                }
                FnStmt::External {
                    function,
                    args,
                    result,
                } => {
                    // No derivative is known for an external function: it
                    // may only be called with Real inputs that do not vary,
                    // and its outputs' tangents are zero then.
                    let mut outs = Vec::new();
                    let mut pargs = Vec::with_capacity(args.len());
                    for a in args {
                        pargs.push(match a {
                            FnExtArg::In { kind, dims, items } => {
                                if *kind == FnExtKind::Real {
                                    for item in items {
                                        if !is_zero(&self.tangent(item)?) {
                                            return Err(format!(
                                                "the derivative of the external function `{function}` is not known"
                                            ));
                                        }
                                    }
                                }
                                FnExtArg::In {
                                    kind: *kind,
                                    dims: dims.clone(),
                                    items: items.iter().map(|i| self.primal(i)).collect(),
                                }
                            }
                            FnExtArg::Str(t) => FnExtArg::Str(t.clone()),
                            FnExtArg::Out { kind, dims, vars } => {
                                outs.extend(vars.iter().copied());
                                FnExtArg::Out {
                                    kind: *kind,
                                    dims: dims.clone(),
                                    vars: vars.iter().map(|&v| self.l.primal(v)).collect(),
                                }
                            }
                        });
                    }
                    outs.extend(result.iter().copied());
                    out.push(FnStmt::External {
                        function: function.clone(),
                        args: pargs,
                        result: result.map(|r| self.l.primal(r)),
                    });
                    for v in outs {
                        out.push(FnStmt::Assign {
                            var: self.l.tangent(v),
                            value: zero(),
                        });
                    }
                }
                FnStmt::Break => out.push(FnStmt::Break),
                FnStmt::Return => out.push(FnStmt::Return),
                FnStmt::Assert {
                    condition,
                    message,
                    span,
                } => out.push(FnStmt::Assert {
                    condition: self.primal(condition),
                    message: message.clone(),
                    span: *span,
                }),
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(k: u32) -> FnExpr {
        FnExpr::Var(k)
    }

    #[test]
    fn tangents_follow_assignments_and_loops() {
        // f(x, n): y := 1; for i in 1:n loop y := y * x; end for
        // (x^n); the derivative function returns n x^(n-1) dx.
        let f = solve::Function {
            name: "f".into(),
            n_inputs: 2,
            n_vars: 4,
            outputs: vec![2],
            body: vec![
                FnStmt::Assign {
                    var: 2,
                    value: FnExpr::Const(1.0),
                },
                FnStmt::For {
                    var: 3,
                    start: FnExpr::Const(1.0),
                    step: FnExpr::Const(1.0),
                    stop: v(1),
                    body: vec![FnStmt::Assign {
                        var: 2,
                        value: bin(BinaryOp::Mul, v(2), v(0)),
                    }],
                },
            ],
            span: None,
            impure: false,
        };
        let mut callees = Vec::new();
        let d = differentiate(&f, &mut callees).unwrap();
        assert_eq!(d.name, "f$der");
        assert_eq!((d.n_inputs, d.n_vars), (4, 8));
        // Inputs x, n, dx, dn; y at 4, i at 5, dy at 6, di at 7.
        assert_eq!(d.outputs, vec![6]);
        assert!(callees.is_empty());
        let FnStmt::For { var, body, .. } = &d.body[2] else {
            panic!("no loop: {:?}", d.body);
        };
        assert_eq!(*var, 5);
        assert_eq!(
            body[1],
            FnStmt::Assign {
                var: 6,
                value: bin(
                    BinaryOp::Add,
                    bin(BinaryOp::Mul, v(6), v(0)),
                    bin(BinaryOp::Mul, v(4), v(2))
                ),
            }
        );
    }

    #[test]
    fn external_calls_have_no_derivative() {
        let f = solve::Function {
            name: "g".into(),
            n_inputs: 1,
            n_vars: 2,
            outputs: vec![1],
            body: vec![FnStmt::Assign {
                var: 1,
                value: FnExpr::Call {
                    function: "ModelicaStrings_length".into(),
                    args: vec![v(0)],
                },
            }],
            span: None,
            impure: false,
        };
        let err = differentiate(&f, &mut Vec::new()).unwrap_err();
        assert!(err.contains("ModelicaStrings_length"), "{err}");
    }
}
