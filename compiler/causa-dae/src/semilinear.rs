//! `semiLinear` at zero flow (MLS 3.7.4, semiLinear, rule 1): the
//! equations
//!
//! ```text
//! y = semiLinear(x, sa, s1); y = semiLinear(x, s1, s2); …; y = semiLinear(x, sN, sb)
//! ```
//!
//! do not determine `s1 … sN` when `x = 0` (every one is `0 = 0` there), so
//! the Jacobian of a fluid network is singular whenever a flow stops. They
//! are replaced by `s1 = if x >= 0 then sa else sb`, `s2 = s1`, …,
//! `sN = sN-1` and `y = semiLinear(x, sa, sb)`, which have the same
//! solutions where `x ≠ 0` and one meaningful solution where `x = 0`.
//!
//! Connected ports give the chain after alias elimination: a port's
//! `H_flow = semiLinear(m_flow, h, h_a)` beside the other port's
//! `-H_flow = semiLinear(-m_flow, h, h_b)`, which is
//! `H_flow = semiLinear(m_flow, h_b, h)` by
//! `semiLinear(x, a, b) = -semiLinear(-x, b, a)`.

use crate::sym;
use causa_ir::ast::{BinaryOp, UnaryOp};
use causa_ir::dae::{self, Equation};
use causa_ir::flat::Expr;
use std::collections::HashMap;

/// `sign · y = semiLinear(x, a, b)` with `y` and `x` variables.
struct Link {
    eq: usize,
    a: Expr,
    b: Expr,
}

/// `(sign, y, x)` and the link of an equation `±y = semiLinear(±x, a, b)`
/// (either side), normalised to a positive `x`.
fn link(k: usize, e: &Equation) -> Option<((bool, String, String), Link)> {
    let (side, call) = match (&e.lhs, &e.rhs) {
        (l, r) if is_semilinear(r) => (l, r),
        (l, r) if is_semilinear(l) => (r, l),
        _ => return None,
    };
    let Expr::Call { arguments, .. } = call else {
        return None;
    };
    let [x, a, b] = arguments.as_slice() else {
        return None;
    };
    let (y_neg, y) = signed_ref(side)?;
    let (x_neg, x) = signed_ref(x)?;
    // -semiLinear(x, a, b) = semiLinear(-x, b, a).
    let (neg, a, b) = if x_neg {
        (!y_neg, b.clone(), a.clone())
    } else {
        (y_neg, a.clone(), b.clone())
    };
    Some(((neg, y.to_owned(), x.to_owned()), Link { eq: k, a, b }))
}

fn is_semilinear(e: &Expr) -> bool {
    matches!(e, Expr::Call { function, builtin: true, arguments, .. }
        if function == "semiLinear" && arguments.len() == 3)
}

/// `v` or `-v` of a variable `v`: whether negated, and the name.
fn signed_ref(e: &Expr) -> Option<(bool, &str)> {
    match e {
        Expr::Unary {
            op: UnaryOp::Minus,
            operand,
        } => sym::try_ref_name(operand).map(|n| (true, n)),
        _ => sym::try_ref_name(e).map(|n| (false, n)),
    }
}

/// Applies rule 1 to every chain of `semiLinear` equations with the same
/// `y` and `x` whose inner arguments are variables shared by consecutive
/// links.
pub fn chains(d: &mut dae::Dae) {
    let mut groups: HashMap<(bool, String, String), Vec<Link>> = HashMap::new();
    let mut order = Vec::new();
    for (k, e) in d.equations.iter().enumerate() {
        if let Some((key, l)) = link(k, e) {
            if !groups.contains_key(&key) {
                order.push(key.clone());
            }
            groups.entry(key).or_default().push(l);
        }
    }
    for key in order {
        let links = &groups[&key];
        if links.len() < 2 {
            continue;
        }
        let Some(chain) = chain_order(links) else {
            continue;
        };
        let (neg, y, x) = &key;
        let xv = sym::var(x);
        let sa = links[chain[0]].a.clone();
        let sb = links[chain[chain.len() - 1]].b.clone();
        let first = &links[chain[0]];
        let span = d.equations[first.eq].span;
        let yv = if *neg {
            sym::neg(sym::var(y))
        } else {
            sym::var(y)
        };
        d.equations[first.eq] = Equation {
            lhs: yv,
            rhs: Expr::Call {
                function: "semiLinear".into(),
                builtin: true,
                arguments: vec![xv.clone(), sa.clone(), sb.clone()],
                named: Vec::new(),
            },
            span,
        };
        // s1 = if x >= 0 then sa else sb; s_k = s_(k-1).
        for (i, &c) in chain.iter().enumerate().skip(1) {
            let l = &links[c];
            let s = l.a.clone();
            let rhs = if i == 1 {
                Expr::If {
                    // Like semiLinear itself, no event at the reversal.
                    branches: vec![(
                        Expr::Call {
                            function: "noEvent".into(),
                            builtin: true,
                            arguments: vec![sym::bin(BinaryOp::Ge, xv.clone(), Expr::Integer(0))],
                            named: Vec::new(),
                        },
                        sa.clone(),
                    )],
                    else_value: Box::new(sb.clone()),
                }
            } else {
                links[chain[i - 1]].a.clone()
            };
            let span = d.equations[l.eq].span;
            d.equations[l.eq] = Equation { lhs: s, rhs, span };
        }
    }
}

/// The links in chain order (`b` of each is a variable and the `a` of the
/// next), when they form one chain.
fn chain_order(links: &[Link]) -> Option<Vec<usize>> {
    let n = links.len();
    let next = |i: usize| -> Option<usize> {
        sym::try_ref_name(&links[i].b)?;
        let mut found = None;
        for (j, l) in links.iter().enumerate() {
            if j != i && l.a == links[i].b {
                if found.is_some() {
                    return None;
                }
                found = Some(j);
            }
        }
        found
    };
    // The start is the one whose `a` is no other's `b`.
    let starts: Vec<usize> = (0..n)
        .filter(|&i| !links.iter().any(|l| l.b == links[i].a))
        .collect();
    let [start] = starts.as_slice() else {
        return None;
    };
    let mut chain = vec![*start];
    while chain.len() < n {
        let j = next(*chain.last()?)?;
        if chain.contains(&j) {
            return None;
        }
        chain.push(j);
    }
    Some(chain)
}
