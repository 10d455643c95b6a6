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
///
/// A balance of two such `y` (`0 = -H_a - H_b + Q` of a component without
/// storage, with `Q = 0` an equation) makes them one `y` up to the sign,
/// so the chains through the component join (a pump with `m = 0`).
pub fn chains(d: &mut dae::Dae) {
    let mut found = Vec::new();
    for (k, e) in d.equations.iter().enumerate() {
        if let Some(l) = link(k, e) {
            found.push(l);
        }
    }
    let ys: std::collections::HashSet<String> =
        found.iter().map(|((_, y, _), _)| y.clone()).collect();
    // Variables an equation sets to 0.
    let zero: std::collections::HashSet<&str> = d
        .equations
        .iter()
        .filter(|e| matches!(e.rhs, Expr::Integer(0)) || e.rhs == Expr::Real(0.0))
        .filter_map(|e| sym::try_ref_name(&e.lhs))
        .collect();
    // y1 = sign · y2 from the two-term balances, as a union-find with the
    // sign relative to the root.
    let mut parent: HashMap<String, (String, bool)> = HashMap::new();
    fn root(p: &HashMap<String, (String, bool)>, y: &str) -> (String, bool) {
        let mut cur = (y.to_owned(), false);
        let mut guard = 0;
        while let Some((q, neg)) = p.get(&cur.0) {
            cur = (q.clone(), cur.1 ^ neg);
            guard += 1;
            if guard > 10_000 {
                break;
            }
        }
        cur
    }
    for e in &d.equations {
        let mut terms = Vec::new();
        if !signed_terms(&e.lhs, false, &mut terms) || !signed_terms(&e.rhs, true, &mut terms) {
            continue;
        }
        terms.retain(|(_, n)| !zero.contains(n.as_str()));
        let [(n1, a), (n2, b)] = terms.as_slice() else {
            continue;
        };
        if a == b || !ys.contains(a) || !ys.contains(b) {
            continue;
        }
        // s1·a + s2·b = 0: a = -(s1·s2)·b, so a is negated b when s1 == s2.
        let (ra, sa) = root(&parent, a);
        let (rb, sb) = root(&parent, b);
        if ra != rb {
            parent.insert(ra, (rb, sa ^ sb ^ (n1 == n2)));
        }
    }
    let mut groups: HashMap<(bool, String, String), Vec<Link>> = HashMap::new();
    let mut order = Vec::new();
    for ((neg, y, x), l) in found {
        let (r, s) = root(&parent, &y);
        let key = (neg ^ s, r, x);
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(l);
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

/// The terms of a sum of (negated) variables and zeros, with `neg` for
/// each; `false` for anything else.
fn signed_terms(e: &Expr, neg: bool, out: &mut Vec<(bool, String)>) -> bool {
    match e {
        Expr::Integer(0) => true,
        Expr::Real(r) if *r == 0.0 => true,
        Expr::Binary {
            op: BinaryOp::Add,
            lhs,
            rhs,
        } => signed_terms(lhs, neg, out) && signed_terms(rhs, neg, out),
        Expr::Binary {
            op: BinaryOp::Sub,
            lhs,
            rhs,
        } => signed_terms(lhs, neg, out) && signed_terms(rhs, !neg, out),
        Expr::Unary {
            op: UnaryOp::Minus,
            operand,
        } => signed_terms(operand, !neg, out),
        _ => match sym::try_ref_name(e) {
            Some(n) => {
                out.push((neg, n.to_owned()));
                true
            }
            None => false,
        },
    }
}
