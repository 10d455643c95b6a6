//! Symbolic helpers over scalar [`flat::Expr`] trees: references,
//! substitution, occurrence tests, partial derivatives, a small simplifier
//! and numeric evaluation of constant expressions.

use causa_ir::ast::{BinaryOp, UnaryOp};
use causa_ir::flat::{ComponentRef, Expr, RefPart};

/// A reference to the scalar `name`.
pub fn var(name: &str) -> Expr {
    Expr::Ref(ComponentRef {
        parts: vec![RefPart {
            name: name.to_owned(),
            subscripts: Vec::new(),
        }],
    })
}

/// `der(name)`.
pub fn der(name: &str) -> Expr {
    call("der", vec![var(name)])
}

pub fn call(function: &str, arguments: Vec<Expr>) -> Expr {
    Expr::Call {
        function: function.to_owned(),
        builtin: true,
        arguments,
        named: Vec::new(),
    }
}

/// The scalar name of a plain reference.
pub fn try_ref_name(e: &Expr) -> Option<&str> {
    match e {
        Expr::Ref(r) if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() => {
            Some(&r.parts[0].name)
        }
        _ => None,
    }
}

/// The state of `der(x)`.
pub fn try_der_name(e: &Expr) -> Option<&str> {
    match e {
        Expr::Call {
            function,
            builtin: true,
            arguments,
            ..
        } if function == "der" && arguments.len() == 1 => try_ref_name(&arguments[0]),
        _ => None,
    }
}

pub fn bin(op: BinaryOp, lhs: Expr, rhs: Expr) -> Expr {
    Expr::Binary {
        op,
        lhs: Box::new(lhs),
        rhs: Box::new(rhs),
    }
}

pub fn neg(e: Expr) -> Expr {
    match e {
        Expr::Unary {
            op: UnaryOp::Minus,
            operand,
        } => *operand,
        Expr::Integer(i) => Expr::Integer(-i),
        Expr::Real(r) => Expr::Real(-r),
        e => Expr::Unary {
            op: UnaryOp::Minus,
            operand: Box::new(e),
        },
    }
}

pub(crate) fn is_num(e: &Expr, v: f64) -> bool {
    match e {
        Expr::Integer(i) => *i as f64 == v,
        Expr::Real(r) => *r == v,
        _ => false,
    }
}

/// `a + b`, `a - b`, `a * b`, `a / b` with the obvious simplifications.
pub fn add(a: Expr, b: Expr) -> Expr {
    if is_num(&a, 0.0) {
        b
    } else if is_num(&b, 0.0) {
        a
    } else {
        bin(BinaryOp::Add, a, b)
    }
}

pub fn sub(a: Expr, b: Expr) -> Expr {
    if is_num(&b, 0.0) {
        a
    } else if is_num(&a, 0.0) {
        neg(b)
    } else {
        bin(BinaryOp::Sub, a, b)
    }
}

pub fn mul(a: Expr, b: Expr) -> Expr {
    if is_num(&a, 0.0) || is_num(&b, 0.0) {
        Expr::Integer(0)
    } else if is_num(&a, 1.0) {
        b
    } else if is_num(&b, 1.0) {
        a
    } else if is_num(&a, -1.0) {
        neg(b)
    } else if is_num(&b, -1.0) {
        neg(a)
    } else {
        bin(BinaryOp::Mul, a, b)
    }
}

pub fn div(a: Expr, b: Expr) -> Expr {
    if is_num(&a, 0.0) {
        Expr::Integer(0)
    } else if is_num(&b, 1.0) {
        a
    } else if is_num(&b, -1.0) {
        neg(a)
    } else {
        bin(BinaryOp::Div, a, b)
    }
}

/// The number of nodes of `e`.
pub fn size(e: &Expr) -> usize {
    let mut n = 0;
    walk(e, &mut |_| n += 1);
    n
}

/// Calls `f` on every sub-expression, parents first.
pub fn walk<'e>(e: &'e Expr, f: &mut dyn FnMut(&'e Expr)) {
    f(e);
    match e {
        Expr::Call {
            arguments, named, ..
        } => {
            for a in arguments {
                walk(a, f);
            }
            for (_, a) in named {
                walk(a, f);
            }
        }
        Expr::Reduction {
            element, iterators, ..
        }
        | Expr::Comprehension { element, iterators } => {
            walk(element, f);
            for (_, r) in iterators {
                walk(r, f);
            }
        }
        Expr::Unary { operand, .. } => walk(operand, f),
        Expr::Binary { lhs, rhs, .. } => {
            walk(lhs, f);
            walk(rhs, f);
        }
        Expr::If {
            branches,
            else_value,
        } => {
            for (c, v) in branches {
                walk(c, f);
                walk(v, f);
            }
            walk(else_value, f);
        }
        Expr::Range { start, step, stop } => {
            walk(start, f);
            if let Some(s) = step {
                walk(s, f);
            }
            walk(stop, f);
        }
        Expr::Array(items) => items.iter().for_each(|i| walk(i, f)),
        Expr::Matrix(rows) => rows.iter().flatten().for_each(|i| walk(i, f)),
        Expr::Tuple(items) => items.iter().flatten().for_each(|i| walk(i, f)),
        Expr::Index { base, .. } | Expr::Member { base, .. } => walk(base, f),
        _ => {}
    }
}

/// Rebuilds `e` bottom-up, replacing each node for which `f` returns
/// `Some` (children of a replaced node are not visited).
pub fn map(e: &Expr, f: &mut dyn FnMut(&Expr) -> Option<Expr>) -> Expr {
    if let Some(r) = f(e) {
        return r;
    }
    match e {
        Expr::Call {
            function,
            builtin,
            arguments,
            named,
        } => Expr::Call {
            function: function.clone(),
            builtin: *builtin,
            arguments: arguments.iter().map(|a| map(a, f)).collect(),
            named: named.iter().map(|(n, a)| (n.clone(), map(a, f))).collect(),
        },
        Expr::Unary { op, operand } => Expr::Unary {
            op: *op,
            operand: Box::new(map(operand, f)),
        },
        Expr::Binary { op, lhs, rhs } => Expr::Binary {
            op: *op,
            lhs: Box::new(map(lhs, f)),
            rhs: Box::new(map(rhs, f)),
        },
        Expr::If {
            branches,
            else_value,
        } => Expr::If {
            branches: branches
                .iter()
                .map(|(c, v)| (map(c, f), map(v, f)))
                .collect(),
            else_value: Box::new(map(else_value, f)),
        },
        Expr::Array(items) => Expr::Array(items.iter().map(|i| map(i, f)).collect()),
        other => other.clone(),
    }
}

/// Whether `atom` (a reference or `der(x)`) occurs in `e`.
pub fn contains(e: &Expr, atom: &Expr) -> bool {
    let mut found = false;
    walk(e, &mut |s| found |= s == atom);
    found
}

/// `∂e/∂atom` treating `atom` (a reference or `der(x)`) as a symbol, or
/// `None` where the rule is not known.
pub fn partial(e: &Expr, atom: &Expr) -> Option<Expr> {
    if e == atom {
        return Some(Expr::Integer(1));
    }
    if !contains(e, atom) {
        return Some(Expr::Integer(0));
    }
    Some(match e {
        Expr::Unary {
            op: UnaryOp::Minus,
            operand,
        } => neg(partial(operand, atom)?),
        Expr::Unary {
            op: UnaryOp::Plus,
            operand,
        } => partial(operand, atom)?,
        Expr::Binary { op, lhs, rhs } => {
            let (a, b) = (lhs.as_ref(), rhs.as_ref());
            match op {
                BinaryOp::Add | BinaryOp::ElemAdd => add(partial(a, atom)?, partial(b, atom)?),
                BinaryOp::Sub | BinaryOp::ElemSub => sub(partial(a, atom)?, partial(b, atom)?),
                BinaryOp::Mul | BinaryOp::ElemMul => add(
                    mul(partial(a, atom)?, b.clone()),
                    mul(a.clone(), partial(b, atom)?),
                ),
                BinaryOp::Div | BinaryOp::ElemDiv => {
                    let pa = partial(a, atom)?;
                    if !contains(b, atom) {
                        div(pa, b.clone())
                    } else {
                        let pb = partial(b, atom)?;
                        div(
                            sub(mul(pa, b.clone()), mul(a.clone(), pb)),
                            bin(BinaryOp::Pow, b.clone(), Expr::Integer(2)),
                        )
                    }
                }
                BinaryOp::Pow | BinaryOp::ElemPow if !contains(b, atom) => mul(
                    mul(
                        b.clone(),
                        bin(BinaryOp::Pow, a.clone(), sub(b.clone(), Expr::Integer(1))),
                    ),
                    partial(a, atom)?,
                ),
                _ => return None,
            }
        }
        Expr::If {
            branches,
            else_value,
        } => {
            if branches.iter().any(|(c, _)| contains(c, atom)) {
                return None;
            }
            Expr::If {
                branches: branches
                    .iter()
                    .map(|(c, v)| Some((c.clone(), partial(v, atom)?)))
                    .collect::<Option<_>>()?,
                else_value: Box::new(partial(else_value, atom)?),
            }
        }
        Expr::Call {
            function,
            builtin: true,
            arguments,
            ..
        } if arguments.len() == 1 => {
            let u = &arguments[0];
            let du = partial(u, atom)?;
            let c = |f: &str| call(f, vec![u.clone()]);
            let outer = match function.as_str() {
                "sin" => c("cos"),
                "cos" => neg(c("sin")),
                "exp" => c("exp"),
                "log" => div(Expr::Integer(1), u.clone()),
                "sqrt" => div(Expr::Real(0.5), c("sqrt")),
                "tan" => div(
                    Expr::Integer(1),
                    bin(BinaryOp::Pow, c("cos"), Expr::Integer(2)),
                ),
                "sinh" => c("cosh"),
                "cosh" => c("sinh"),
                "noEvent" | "smooth" => return Some(call(function, vec![du])),
                _ => return None,
            };
            mul(outer, du)
        }
        _ => return None,
    })
}

/// Replaces every occurrence of `atom` by `with`.
pub fn substitute(e: &Expr, atom: &Expr, with: &Expr) -> Expr {
    map(e, &mut |s| (s == atom).then(|| with.clone()))
}

/// The 1-based index of a `StateSelect` literal (MLS 4.9.6).
pub fn state_select_index(literal: &str) -> Option<f64> {
    ["never", "avoid", "default", "prefer", "always"]
        .iter()
        .position(|l| *l == literal)
        .map(|i| (i + 1) as f64)
}

/// Evaluates a constant expression; `lookup` gives the values of names.
pub fn eval(e: &Expr, lookup: &mut dyn FnMut(&str) -> Option<f64>) -> Result<f64, String> {
    let b = |v: bool| if v { 1.0 } else { 0.0 };
    Ok(match e {
        Expr::Integer(i) => *i as f64,
        Expr::Real(r) => *r,
        Expr::Bool(v) => b(*v),
        Expr::Ref(_) => {
            let name = try_ref_name(e).ok_or_else(|| format!("`{e}` is not a scalar"))?;
            lookup(name).ok_or_else(|| format!("`{name}` has no known value"))?
        }
        Expr::EnumLiteral { ty, literal } => {
            if ty == "StateSelect" {
                state_select_index(literal).ok_or_else(|| format!("unknown `{literal}`"))?
            } else {
                lookup(&format!("{ty}.{literal}"))
                    .ok_or_else(|| format!("unknown enumeration literal `{literal}`"))?
            }
        }
        Expr::Unary { op, operand } => {
            let v = eval(operand, lookup)?;
            match op {
                UnaryOp::Not => b(v == 0.0),
                UnaryOp::Minus | UnaryOp::ElemMinus => -v,
                UnaryOp::Plus | UnaryOp::ElemPlus => v,
            }
        }
        Expr::Binary { op, lhs, rhs } => {
            let a = eval(lhs, lookup)?;
            // Short-circuit so `c and x` with a false `c` needs no `x`.
            if *op == BinaryOp::And && a == 0.0 {
                return Ok(0.0);
            }
            if *op == BinaryOp::Or && a != 0.0 {
                return Ok(1.0);
            }
            let c = eval(rhs, lookup)?;
            match op {
                BinaryOp::Or => b(c != 0.0),
                BinaryOp::And => b(c != 0.0),
                BinaryOp::Lt => b(a < c),
                BinaryOp::Le => b(a <= c),
                BinaryOp::Gt => b(a > c),
                BinaryOp::Ge => b(a >= c),
                BinaryOp::Eq => b(a == c),
                BinaryOp::Ne => b(a != c),
                BinaryOp::Add | BinaryOp::ElemAdd => a + c,
                BinaryOp::Sub | BinaryOp::ElemSub => a - c,
                BinaryOp::Mul | BinaryOp::ElemMul => a * c,
                BinaryOp::Div | BinaryOp::ElemDiv => a / c,
                BinaryOp::Pow | BinaryOp::ElemPow => a.powf(c),
            }
        }
        Expr::If {
            branches,
            else_value,
        } => {
            for (cond, v) in branches {
                if eval(cond, lookup)? != 0.0 {
                    return eval(v, lookup);
                }
            }
            eval(else_value, lookup)?
        }
        Expr::Call {
            function,
            builtin: true,
            arguments,
            ..
        } => {
            let args = arguments
                .iter()
                .map(|a| eval(a, lookup))
                .collect::<Result<Vec<f64>, String>>()?;
            math(function, &args).ok_or_else(|| format!("cannot evaluate `{function}(…)` here"))?
        }
        other => return Err(format!("cannot evaluate `{other}` here")),
    })
}

/// The builtin scalar functions (MLS 3.7.1, 3.7.3) on numbers.
pub fn math(function: &str, a: &[f64]) -> Option<f64> {
    Some(match (function, a) {
        ("sin", [x]) => x.sin(),
        ("cos", [x]) => x.cos(),
        ("tan", [x]) => x.tan(),
        ("asin", [x]) => x.asin(),
        ("acos", [x]) => x.acos(),
        ("atan", [x]) => x.atan(),
        ("sinh", [x]) => x.sinh(),
        ("cosh", [x]) => x.cosh(),
        ("tanh", [x]) => x.tanh(),
        ("exp", [x]) => x.exp(),
        ("log", [x]) => x.ln(),
        ("log10", [x]) => x.log10(),
        ("sqrt", [x]) => x.sqrt(),
        ("abs", [x]) => x.abs(),
        ("sign", [x]) => {
            if *x > 0.0 {
                1.0
            } else if *x < 0.0 {
                -1.0
            } else {
                0.0
            }
        }
        ("floor" | "integer", [x]) => x.floor(),
        ("ceil", [x]) => x.ceil(),
        ("noEvent" | "smooth", [.., x]) => *x,
        ("homotopy", [x, _]) => *x,
        ("atan2", [y, x]) => y.atan2(*x),
        ("min", [x, y]) => x.min(*y),
        ("max", [x, y]) => x.max(*y),
        ("div", [x, y]) => (x / y).trunc(),
        ("mod", [x, y]) => x - (x / y).floor() * y,
        ("rem", [x, y]) => x - (x / y).trunc() * y,
        _ => return None,
    })
}

/// Folds the trivial cases of `+ - * /` and unary minus, bottom-up.
pub fn simplify(e: &Expr) -> Expr {
    match e {
        Expr::Binary { op, lhs, rhs } => {
            let (a, b) = (simplify(lhs), simplify(rhs));
            match op {
                BinaryOp::Add => add(a, b),
                BinaryOp::Sub => sub(a, b),
                BinaryOp::Mul => mul(a, b),
                BinaryOp::Div => div(a, b),
                _ => bin(*op, a, b),
            }
        }
        Expr::Unary {
            op: UnaryOp::Minus,
            operand,
        } => neg(simplify(operand)),
        other => map(other, &mut |s| (s != other).then(|| simplify(s))),
    }
}
