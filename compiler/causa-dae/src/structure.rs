//! Structural analysis: alias elimination, states, matching, BLT, zero
//! crossings and samples, and the initialization plan.

use crate::{index, sym};
use causa_base::{Diagnostic, Severity, Span, codes};
use causa_ir::ast::BinaryOp;
use causa_ir::dae::{self, Block, Role};
use causa_ir::flat::Expr;
use std::collections::{HashMap, HashSet};

fn map_all(d: &mut dae::Dae, f: &mut dyn FnMut(&Expr) -> Expr) {
    for e in d
        .equations
        .iter_mut()
        .chain(d.discrete_equations.iter_mut())
        .chain(d.initial_equations.iter_mut())
    {
        e.lhs = f(&e.lhs);
        e.rhs = f(&e.rhs);
    }
    for a in &mut d.assertions {
        a.condition = f(&a.condition);
    }
    for w in &mut d.whens {
        for b in &mut w.branches {
            b.condition = f(&b.condition);
            for a in &mut b.actions {
                match a {
                    dae::WhenAction::Assign { value, .. } => *value = f(value),
                    dae::WhenAction::Reinit { state, value, .. } => {
                        *value = f(value);
                        // A reinit of an alias reinitialises its target.
                        if let Some(n) = sym::try_ref_name(&f(&sym::var(state))) {
                            *state = n.to_owned();
                        }
                    }
                    dae::WhenAction::Assert { condition, .. } => *condition = f(condition),
                    dae::WhenAction::Terminate { .. } => {}
                }
            }
        }
    }
}

/// Terms `±v` of `e`, or `None` if `e` is not such a sum.
fn terms(e: &Expr, sign: bool, out: &mut Vec<(bool, String)>) -> bool {
    if let Some(n) = sym::try_ref_name(e) {
        out.push((sign, n.to_owned()));
        return true;
    }
    match e {
        Expr::Integer(0) => true,
        Expr::Real(r) if *r == 0.0 => true,
        Expr::Unary {
            op: causa_ir::ast::UnaryOp::Minus,
            operand,
        } => terms(operand, !sign, out),
        Expr::Binary {
            op: BinaryOp::Add,
            lhs,
            rhs,
        } => terms(lhs, sign, out) && terms(rhs, sign, out),
        Expr::Binary {
            op: BinaryOp::Sub,
            lhs,
            rhs,
        } => terms(lhs, sign, out) && terms(rhs, !sign, out),
        _ => false,
    }
}

fn diffed(d: &dae::Dae) -> HashSet<String> {
    let mut set = HashSet::new();
    for e in &d.equations {
        for side in [&e.lhs, &e.rhs] {
            sym::walk(side, &mut |s| {
                if let Some(n) = sym::try_der_name(s) {
                    set.insert(n.to_owned());
                }
            });
        }
    }
    set
}

/// Alias elimination: continuous equations `a = ±b` between two
/// continuous unknowns remove one of them (the representative prefers a
/// differentiated variable, then a fixed start, then any start, then a
/// dummy derivative, then the shorter path). A dummy derivative is a
/// variable here only in a model read back from the Modelica targets'
/// text (`'der(x)'`, [`dae::is_derivative_name`]): the original's alias
/// elimination ran before index reduction, where `a = der(x)` is no alias,
/// and kept `a` beside the dummy derivative, the unknown its tearing and
/// error test treat as a derivative; keeping `'der(x)'` keeps it (issue
/// #7: DCPM_Drive's `inertiaRotor.a = der(inertiaRotor.w)`). A variable
/// with a start value stays first: it is the unknown the original solved
/// for (der-expression's dummy state `x`, `x = -'der(x)'` in the text).
pub fn eliminate_aliases(d: &mut dae::Dae) {
    let candidates: HashMap<String, usize> = d
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.role == Role::Algebraic)
        .map(|(i, v)| (v.name.clone(), i))
        .collect();
    let differentiated = diffed(d);
    // name → (parent, negated relative to parent)
    let mut parent: HashMap<String, (String, bool)> = HashMap::new();
    fn find(parent: &HashMap<String, (String, bool)>, x: &str) -> (String, bool) {
        let mut cur = x.to_owned();
        let mut neg = false;
        while let Some((p, n)) = parent.get(&cur) {
            neg ^= *n;
            cur = p.clone();
        }
        (cur, neg)
    }
    let score = |name: &str| {
        let v = &d.variables[candidates[name]];
        (
            differentiated.contains(name),
            v.fixed == Some(true),
            v.start.is_some(),
            dae::is_derivative_name(name),
            std::cmp::Reverse(name.matches('.').count()),
            std::cmp::Reverse(name.to_owned()),
        )
    };
    let mut keep = Vec::new();
    let mut aliases = Vec::new();
    for e in std::mem::take(&mut d.equations) {
        let mut t = Vec::new();
        let is_alias = terms(&e.lhs, true, &mut t)
            && terms(&e.rhs, false, &mut t)
            && t.len() == 2
            && t[0].1 != t[1].1
            && t.iter().all(|(_, n)| candidates.contains_key(n));
        if !is_alias {
            keep.push(e);
            continue;
        }
        let (ra, na) = find(&parent, &t[0].1);
        let (rb, nb) = find(&parent, &t[1].1);
        if ra == rb {
            keep.push(e);
            continue;
        }
        // s0 a + s1 b = 0  ⇒  a = -(s1/s0) b; negated when the signs agree.
        let rel_neg = t[0].0 == t[1].0;
        // ra = (±) rb: a = na·ra, b = nb·rb, a = rel·b ⇒ ra = na·rel·nb·rb.
        let neg = na ^ rel_neg ^ nb;
        let (child, root) = if score(&ra) >= score(&rb) {
            (rb, ra)
        } else {
            (ra, rb)
        };
        parent.insert(child.clone(), (root, neg));
        aliases.push((child, e.span));
    }
    d.equations = keep;
    let mut resolved: HashMap<String, (String, bool)> = HashMap::new();
    for (child, span) in &aliases {
        let (root, neg) = find(&parent, child);
        resolved.insert(child.clone(), (root.clone(), neg));
        d.aliases.push(dae::Alias {
            name: child.clone(),
            target: root,
            negated: neg,
            span: *span,
        });
    }
    d.aliases.sort_by(|a, b| a.name.cmp(&b.name));
    // Start values move to the representative when it has none.
    for a in &d.aliases {
        let (ci, ri) = (candidates[&a.name], candidates[&a.target]);
        let (start, start_value, fixed) = {
            let c = &d.variables[ci];
            (c.start.clone(), c.start_value, c.fixed)
        };
        let r = &mut d.variables[ri];
        let takes = (r.start.is_none() && start.is_some())
            || (r.fixed != Some(true) && fixed == Some(true));
        if takes {
            r.start = start.map(|s| if a.negated { sym::neg(s) } else { s });
            r.start_value = start_value.map(|v| if a.negated { -v } else { v });
            if fixed.is_some() {
                r.fixed = fixed;
            }
        }
    }
    let mut subst = |e: &Expr| {
        sym::map(e, &mut |s| {
            if let Some(n) = sym::try_ref_name(s)
                && let Some((root, neg)) = resolved.get(n)
            {
                let r = sym::var(root);
                return Some(if *neg { sym::neg(r) } else { r });
            }
            if let Some(n) = sym::try_der_name(s)
                && let Some((root, neg)) = resolved.get(n)
            {
                let r = sym::der(root);
                return Some(if *neg { sym::neg(r) } else { r });
            }
            None
        })
    };
    map_all(d, &mut subst);
    let removed: HashSet<&str> = d.aliases.iter().map(|a| a.name.as_str()).collect();
    d.variables.retain(|v| !removed.contains(v.name.as_str()));
}

/// `der(x)` makes `x` a state (MLS B.1); states go first.
pub fn assign_states(d: &mut dae::Dae, diagnostics: &mut Vec<Diagnostic>) {
    let differentiated = diffed(d);
    for v in &mut d.variables {
        if differentiated.contains(&v.name) {
            match v.role {
                Role::Algebraic => v.role = Role::State,
                Role::State => {}
                other => diagnostics.push(Diagnostic::error(
                    codes::ED001,
                    format!(
                        "`der` of the {} `{}` is not supported yet",
                        other.name(),
                        v.name
                    ),
                    v.span,
                )),
            }
        }
    }
    d.variables.sort_by_key(|v| v.role);
}

/// Matching (augmenting paths) and BLT (Tarjan) of the continuous
/// equations, with single equations solved symbolically where linear.
pub fn order(d: &mut dae::Dae, diagnostics: &mut Vec<Diagnostic>) {
    let mut unknowns: Vec<String> = Vec::new();
    let mut atoms: Vec<Expr> = Vec::new();
    for v in &d.variables {
        match v.role {
            Role::State => {
                unknowns.push(format!("der({})", v.name));
                atoms.push(sym::der(&v.name));
            }
            Role::Algebraic => {
                unknowns.push(v.name.clone());
                atoms.push(sym::var(&v.name));
            }
            _ => {}
        }
    }
    let uindex: HashMap<String, usize> = unknowns
        .iter()
        .enumerate()
        .map(|(i, n)| (n.clone(), i))
        .collect();
    let adj: Vec<Vec<usize>> = d
        .equations
        .iter()
        .map(|e| incidence(e, &|k| uindex.get(k).copied()))
        .collect();
    let (eq_of, var_of) = matching(&adj, unknowns.len());
    let unmatched_eqs: Vec<usize> = (0..adj.len()).filter(|&i| var_of[i].is_none()).collect();
    let unmatched_vars: Vec<usize> = (0..unknowns.len())
        .filter(|&j| eq_of[j].is_none())
        .collect();
    if !unmatched_eqs.is_empty() || !unmatched_vars.is_empty() {
        let n_eq = adj.len();
        let n_var = unknowns.len();
        let names = |list: &[usize]| {
            list.iter()
                .take(10)
                .map(|&j| format!("`{}`", unknowns[j]))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let (code, message) = if n_eq > n_var {
            (
                codes::ED002,
                format!("the system is over-determined: {n_eq} equations for {n_var} unknowns"),
            )
        } else if n_eq < n_var {
            (
                codes::ED002,
                format!(
                    "the system is under-determined: {n_eq} equations for {n_var} unknowns; no equation determines {}",
                    names(&unmatched_vars)
                ),
            )
        } else {
            let states: Vec<&String> = unmatched_vars
                .iter()
                .map(|&j| &unknowns[j])
                .filter(|n| n.starts_with("der("))
                .collect();
            (
                codes::ED003,
                if states.is_empty() {
                    format!(
                        "the system is structurally singular: no equation is left for {}",
                        names(&unmatched_vars)
                    )
                } else {
                    format!(
                        "the system is structurally singular and index reduction could not resolve it: the states' derivatives {} are constrained",
                        names(&unmatched_vars)
                    )
                },
            )
        };
        let span = unmatched_eqs
            .first()
            .map(|&i| d.equations[i].span)
            .or_else(|| {
                unmatched_vars.first().and_then(|&j| {
                    let name = unknowns[j].trim_start_matches("der(").trim_end_matches(')');
                    d.try_variable(name).map(|v| v.span)
                })
            })
            .unwrap_or(d.span);
        let mut diag = Diagnostic::error(code, message, span);
        for &i in unmatched_eqs.iter().skip(1).take(5) {
            diag = diag.with_label(d.equations[i].span, "this equation is not needed");
        }
        if !unmatched_eqs.is_empty() {
            diag = diag.with_hint(format!(
                "{} equations have no unknown left to determine",
                unmatched_eqs.len()
            ));
        }
        diagnostics.push(diag);
        return;
    }
    // Tarjan over equations: i depends on the equation matched to each of
    // its unknowns. SCCs come out dependencies first.
    let deps: Vec<Vec<usize>> = adj
        .iter()
        .enumerate()
        .map(|(i, us)| {
            us.iter()
                .filter_map(|&u| eq_of[u])
                .filter(|&j| j != i)
                .collect()
        })
        .collect();
    for scc in tarjan(&deps) {
        if let [i] = scc.as_slice() {
            let u = var_of[*i].unwrap_or(0);
            let name = &unknowns[u];
            let atom = atoms[u].clone();
            let e = &d.equations[*i];
            match solve_for(&e.lhs, &e.rhs, &atom) {
                Some(solution) => d.blocks.push(Block::Solved {
                    unknown: name.clone(),
                    equation: *i,
                    solution,
                }),
                None => d.blocks.push(Block::Implicit {
                    unknowns: vec![name.clone()],
                    equations: vec![*i],
                    torn: Vec::new(),
                }),
            }
        } else {
            let mut eqs = scc.clone();
            eqs.sort_unstable();
            let block_unknowns: Vec<String> = eqs
                .iter()
                .map(|&i| unknowns[var_of[i].unwrap_or(0)].clone())
                .collect();
            let torn = tear(d, &eqs, &block_unknowns);
            d.blocks.push(Block::Implicit {
                unknowns: block_unknowns,
                equations: eqs,
                torn,
            });
        }
    }
}

/// The unknowns an equation mentions, once each in order of appearance:
/// `lookup` maps a variable name or `der(x)` to its index.
fn incidence(e: &dae::Equation, lookup: &dyn Fn(&str) -> Option<usize>) -> Vec<usize> {
    let mut set = Vec::new();
    for side in [&e.lhs, &e.rhs] {
        sym::walk(side, &mut |s| {
            let key = if let Some(n) = sym::try_der_name(s) {
                format!("der({n})")
            } else if let Some(n) = sym::try_ref_name(s) {
                n.to_owned()
            } else {
                return;
            };
            if let Some(u) = lookup(&key)
                && !set.contains(&u)
            {
                set.push(u);
            }
        });
    }
    set
}

/// Tearing of an algebraic loop: which of its algebraic unknowns can be
/// computed one after another from the others. Greedy (in the manner of
/// Elmqvist and Otter): an equation with one unknown left that it gives
/// explicitly is assigned to it; when none is left, the unknown occurring in
/// most of the remaining equations becomes a tearing variable. State
/// derivatives always stay tearing variables (the residual form reads them
/// from `xdot`), and so do dummy derivatives ([`dae::is_derivative_name`],
/// also when read back from Causa's Base Modelica text). An equation only gives an unknown whose coefficient is a
/// nonzero expression of parameters and constants, so computing it cannot
/// divide by a value that is zero at some point (a start value of 0): the
/// torn order is as well-defined as the loop.
fn tear(d: &dae::Dae, eqs: &[usize], unknowns: &[String]) -> Vec<dae::Torn> {
    let index: HashMap<&str, usize> = unknowns
        .iter()
        .enumerate()
        .map(|(k, u)| (u.as_str(), k))
        .collect();
    // The unknowns each equation mentions.
    let occurs: Vec<Vec<usize>> = eqs
        .iter()
        .map(|&i| incidence(&d.equations[i], &|k| index.get(k).copied()))
        .collect();
    let known_coefficient = |a: &Expr| {
        let mut ok = true;
        sym::walk(a, &mut |s| {
            if sym::try_der_name(s).is_some() {
                ok = false;
            } else if let Some(n) = sym::try_ref_name(s) {
                ok &= d
                    .try_variable(n)
                    .is_some_and(|v| matches!(v.role, Role::Parameter | Role::Constant));
            } else if let Expr::Call { function, .. } = s {
                ok &= !matches!(function.as_str(), "pre" | "sample" | "initial" | "der");
            }
        });
        ok && !sym::eval(a, &mut |n| d.try_variable(n).and_then(|v| v.value))
            .is_ok_and(|x| x == 0.0)
    };
    let value = |a: &Expr| {
        sym::eval(a, &mut |n| d.try_variable(n).and_then(|v| v.value))
            .ok()
            .filter(|x| x.is_finite())
    };
    // A coefficient that is zero to rounding beside the equation's other
    // coefficients (`N.re = N·cos(π/2)` of a winding in quadrature, 6e-17·N
    // beside the 1 of `V_m.re`) is no pivot: dividing by it turns rounding
    // noise into the unknown's value.
    let negligible = |r: &Expr, atom: &Expr, a: f64| {
        let mut scale = 0.0f64;
        let mut seen: Vec<&Expr> = Vec::new();
        sym::walk(r, &mut |s| {
            let unknown = sym::try_der_name(s).is_some()
                || sym::try_ref_name(s).is_some_and(|n| {
                    d.try_variable(n)
                        .is_some_and(|v| !matches!(v.role, Role::Parameter | Role::Constant))
                });
            if unknown && s != atom && !seen.contains(&s) {
                seen.push(s);
                if let Some(c) = sym::partial(r, s).as_ref().and_then(value) {
                    scale = scale.max(c.abs());
                }
            }
        });
        a.abs() <= NEGLIGIBLE_PIVOT * scale
    };
    let n = unknowns.len();
    // 0: unknown, 1: tearing variable, 2: computed.
    let mut state = vec![0u8; n];
    for (k, u) in unknowns.iter().enumerate() {
        if dae::is_derivative_name(u) || d.try_variable(u).is_none_or(|v| v.role != Role::Algebraic)
        {
            state[k] = 1;
        }
    }
    let mut done = vec![false; eqs.len()];
    let mut torn = Vec::new();
    loop {
        let mut progress = false;
        for (q, &i) in eqs.iter().enumerate() {
            if done[q] {
                continue;
            }
            let open: Vec<usize> = occurs[q]
                .iter()
                .copied()
                .filter(|&k| state[k] == 0)
                .collect();
            let [k] = open.as_slice() else {
                continue;
            };
            let e = &d.equations[i];
            // An equation that reads a state derivative stays a residual:
            // the torn values are computed from `x` and the tearing
            // variables only, so the mass matrix sees the residuals alone.
            let mut reads_der = false;
            for side in [&e.lhs, &e.rhs] {
                sym::walk(side, &mut |s| reads_der |= sym::try_der_name(s).is_some());
            }
            if reads_der {
                continue;
            }
            let atom = sym::var(&unknowns[*k]);
            let r = sym::sub(e.lhs.clone(), e.rhs.clone());
            let Some(a) = sym::partial(&r, &atom) else {
                continue;
            };
            if sym::contains(&a, &atom) || !known_coefficient(&a) {
                continue;
            }
            if value(&a).is_some_and(|c| negligible(&r, &atom, c)) {
                continue;
            }
            let Some(solution) = solve_for(&e.lhs, &e.rhs, &atom) else {
                continue;
            };
            state[*k] = 2;
            done[q] = true;
            torn.push(dae::Torn {
                unknown: unknowns[*k].clone(),
                equation: i,
                solution,
            });
            progress = true;
        }
        if done.iter().all(|&x| x) {
            break;
        }
        if progress {
            continue;
        }
        // A new tearing variable: the open unknown in most open equations.
        let mut count = vec![0usize; n];
        for (q, occ) in occurs.iter().enumerate() {
            if !done[q] {
                for &k in occ {
                    if state[k] == 0 {
                        count[k] += 1;
                    }
                }
            }
        }
        let Some(best) = (0..n)
            .filter(|&k| state[k] == 0)
            .max_by_key(|&k| (count[k], n - k))
        else {
            break;
        };
        state[best] = 1;
    }
    // The residuals must match the tearing variables one to one, each
    // residual equation mentioning some tearing variable: otherwise (a
    // structurally odd loop) the block is iterated whole.
    let residuals = done.iter().filter(|&&x| !x).count();
    let tearing = state.iter().filter(|&&s| s != 2).count();
    if residuals != tearing {
        return Vec::new();
    }
    torn
}

/// The ratio below which a torn unknown's coefficient counts as zero
/// beside the largest coefficient of its equation: a pivot that small only
/// amplifies the rounding of the other terms.
const NEGLIGIBLE_PIVOT: f64 = 1e-10;

/// Solves `lhs = rhs` for `atom` when it is linear in it.
pub fn solve_for(lhs: &Expr, rhs: &Expr, atom: &Expr) -> Option<Expr> {
    if lhs == atom && !sym::contains(rhs, atom) {
        return Some(rhs.clone());
    }
    if rhs == atom && !sym::contains(lhs, atom) {
        return Some(lhs.clone());
    }
    let r = sym::sub(lhs.clone(), rhs.clone());
    let a = sym::partial(&r, atom)?;
    if sym::contains(&a, atom) || matches!(a, Expr::Integer(0)) {
        return None;
    }
    let b = sym::simplify(&sym::substitute(&r, atom, &Expr::Integer(0)));
    Some(sym::simplify(&sym::div(sym::neg(b), a)))
}

/// Maximum matching by augmenting paths: `(eq_of[var], var_of[eq])`.
pub(crate) fn matching(
    adj: &[Vec<usize>],
    n_vars: usize,
) -> (Vec<Option<usize>>, Vec<Option<usize>>) {
    let mut eq_of = vec![None; n_vars];
    let mut var_of = vec![None; adj.len()];
    // Cheap greedy pass first.
    for (i, us) in adj.iter().enumerate() {
        if let Some(&u) = us.iter().find(|&&u| eq_of[u].is_none()) {
            eq_of[u] = Some(i);
            var_of[i] = Some(u);
        }
    }
    let mut visited = vec![0usize; n_vars];
    let mut stamp = 0;
    for i in 0..adj.len() {
        if var_of[i].is_some() {
            continue;
        }
        stamp += 1;
        augment(i, adj, &mut eq_of, &mut var_of, &mut visited, stamp);
    }
    (eq_of, var_of)
}

/// One augmenting-path search from equation `start` (iterative DFS).
fn augment(
    start: usize,
    adj: &[Vec<usize>],
    eq_of: &mut [Option<usize>],
    var_of: &mut [Option<usize>],
    visited: &mut [usize],
    stamp: usize,
) -> bool {
    // Stack of (equation, next neighbour position); path of chosen vars.
    let mut stack: Vec<(usize, usize)> = vec![(start, 0)];
    let mut path: Vec<usize> = Vec::new();
    while let Some(&mut (eq, ref mut pos)) = stack.last_mut() {
        if *pos >= adj[eq].len() {
            stack.pop();
            path.pop();
            continue;
        }
        let u = adj[eq][*pos];
        *pos += 1;
        if visited[u] == stamp {
            continue;
        }
        visited[u] = stamp;
        path.push(u);
        match eq_of[u] {
            None => {
                // Flip the path.
                for (k, &(e, _)) in stack.iter().enumerate() {
                    let v = path[k];
                    eq_of[v] = Some(e);
                    var_of[e] = Some(v);
                }
                return true;
            }
            Some(next) => stack.push((next, 0)),
        }
    }
    false
}

/// Tarjan's strongly connected components (iterative), dependencies first.
pub(crate) fn tarjan(deps: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let n = deps.len();
    let mut index = vec![usize::MAX; n];
    let mut low = vec![0; n];
    let mut on_stack = vec![false; n];
    let mut stack = Vec::new();
    let mut out = Vec::new();
    let mut next = 0;
    for root in 0..n {
        if index[root] != usize::MAX {
            continue;
        }
        let mut call: Vec<(usize, usize)> = vec![(root, 0)];
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(&mut (v, ref mut pos)) = call.last_mut() {
            if *pos < deps[v].len() {
                let w = deps[v][*pos];
                *pos += 1;
                if index[w] == usize::MAX {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    call.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                call.pop();
                if let Some(&(parent, _)) = call.last() {
                    low[parent] = low[parent].min(low[v]);
                }
                if low[v] == index[v] {
                    let mut scc = Vec::new();
                    while let Some(w) = stack.pop() {
                        on_stack[w] = false;
                        scc.push(w);
                        if w == v {
                            break;
                        }
                    }
                    out.push(scc);
                }
            }
        }
    }
    out
}

/// Zero crossings of event-generating relations (MLS 8.5) and samples.
pub fn events(d: &mut dae::Dae, diagnostics: &mut Vec<Diagnostic>) {
    let continuous: HashSet<String> = d
        .variables
        .iter()
        .filter(|v| matches!(v.role, Role::State | Role::Algebraic))
        .map(|v| v.name.clone())
        .collect();
    let mut found: Vec<dae::ZeroCrossing> = Vec::new();
    let mut samples: Vec<dae::Sample> = Vec::new();
    let values: HashMap<String, f64> = d
        .variables
        .iter()
        .filter_map(|v| v.value.map(|x| (v.name.clone(), x)))
        .collect();
    let mut visit = |e: &Expr, span: causa_base::Span, diagnostics: &mut Vec<Diagnostic>| {
        relations(e, &mut |rel| {
            let mut dynamic = false;
            sym::walk(rel, &mut |s| {
                if let Some(n) = sym::try_ref_name(s) {
                    dynamic |= n == "time" || continuous.contains(n);
                }
            });
            if dynamic && !found.iter().any(|z| z.relation == *rel) {
                found.push(dae::ZeroCrossing {
                    relation: rel.clone(),
                    span,
                });
            }
        });
        sym::walk(e, &mut |s| {
            if let Expr::Call {
                function,
                arguments,
                ..
            } = s
                && function == "sample"
            {
                let ev = |k: usize| {
                    arguments
                        .get(k)
                        .ok_or_else(|| "`sample` needs a start and an interval".to_owned())
                        .and_then(|a| sym::eval(a, &mut |n| values.get(n).copied()))
                };
                match (ev(0), ev(1)) {
                    (Ok(start), Ok(interval)) if interval > 0.0 => {
                        if !samples.iter().any(|x| x.call == *s) {
                            samples.push(dae::Sample {
                                call: s.clone(),
                                start,
                                interval,
                                span,
                            });
                        }
                    }
                    (Err(m), _) | (_, Err(m)) => diagnostics.push(Diagnostic::error(
                        codes::ED001,
                        format!("this sample cannot be scheduled: {m}"),
                        span,
                    )),
                    _ => diagnostics.push(Diagnostic::error(
                        codes::ED001,
                        "the interval of sample must be positive",
                        span,
                    )),
                }
            }
        });
    };
    for e in d.equations.iter().chain(&d.discrete_equations) {
        visit(&e.lhs, e.span, diagnostics);
        visit(&e.rhs, e.span, diagnostics);
    }
    for w in &d.whens {
        for b in &w.branches {
            visit(&b.condition, b.span, diagnostics);
        }
    }
    d.zero_crossings = found;
    d.samples = samples;
}

/// Calls `f` on each `<`, `<=`, `>`, `>=` relation outside `noEvent`.
fn relations(e: &Expr, f: &mut dyn FnMut(&Expr)) {
    match e {
        Expr::Call { function, .. } if function == "noEvent" || function == "sample" => {}
        Expr::Binary { op, lhs, rhs } => {
            if matches!(
                op,
                BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge
            ) {
                f(e);
            }
            relations(lhs, f);
            relations(rhs, f);
        }
        Expr::Unary { operand, .. } => relations(operand, f),
        Expr::Call { arguments, .. } => arguments.iter().for_each(|a| relations(a, f)),
        Expr::If {
            branches,
            else_value,
        } => {
            for (c, v) in branches {
                relations(c, f);
                relations(v, f);
            }
            relations(else_value, f);
        }
        _ => {}
    }
}

/// `der(v)` of an algebraic `v` in the initial equations (a steady state
/// `der(i) = 0` of a current that index reduction did not keep as a state):
/// the time derivative of the expression its BLT block computes `v` from,
/// repeated until only derivatives of states (and dummy derivatives) are
/// left (MLS 8.6: the initialization problem includes the derivatives).
/// A derivative that cannot be expressed so (an unknown of an algebraic
/// loop, a second derivative of a state) stays and the lowering reports it.
pub fn differentiate_initial(d: &mut dae::Dae, diagnostics: &mut Vec<Diagnostic>) {
    let solutions: HashMap<&str, &Expr> = d
        .blocks
        .iter()
        .flat_map(|b| -> Vec<(&str, &Expr)> {
            match b {
                Block::Solved {
                    unknown, solution, ..
                } => vec![(unknown.as_str(), solution)],
                Block::Implicit { torn, .. } => torn
                    .iter()
                    .map(|t| (t.unknown.as_str(), &t.solution))
                    .collect(),
            }
        })
        .collect();
    let role = |n: &str| d.try_variable(n).map(|v| v.role);
    let continuous = |n: &str| matches!(role(n), Some(Role::State | Role::Algebraic));
    // The unknowns an algebraic loop computes without tearing: their
    // derivatives come from the loop's differentiated equations.
    let loops: HashMap<&str, usize> = d
        .blocks
        .iter()
        .enumerate()
        .flat_map(|(k, b)| match b {
            Block::Implicit { unknowns, .. } => {
                unknowns.iter().map(|u| (u.as_str(), k)).collect::<Vec<_>>()
            }
            Block::Solved { .. } => Vec::new(),
        })
        .collect();
    let mut loop_ders: HashMap<usize, Result<Vec<Expr>, String>> = HashMap::new();
    // Bounds the work: each round replaces every derivative of an
    // algebraic once.
    const ROUNDS: usize = 64;
    let mut changed_any = Vec::new();
    for (q, e) in d.initial_equations.iter().enumerate() {
        let mut sides = [e.lhs.clone(), e.rhs.clone()];
        let mut error = None;
        let mut changed = false;
        for _ in 0..ROUNDS {
            let mut again = false;
            for side in &mut sides {
                *side = sym::map(side, &mut |s| {
                    // `der(der(x))` (a derivative differentiated here) is
                    // the dummy derivative of that name when index
                    // reduction made one.
                    if let Expr::Call {
                        function,
                        builtin: true,
                        arguments,
                        ..
                    } = s
                        && function == "der"
                        && let [inner] = arguments.as_slice()
                        && let Some(x) = sym::try_der_name(inner)
                    {
                        let dummy = format!("der(der({x}))");
                        return d.try_variable(&dummy).map(|_| sym::var(&dummy));
                    }
                    let v = sym::try_der_name(s)?;
                    if role(v) != Some(Role::Algebraic) {
                        return None;
                    }
                    let dummy = format!("der({v})");
                    if d.try_variable(&dummy).is_some() {
                        return Some(sym::var(&dummy));
                    }
                    let derivative = match solutions.get(v) {
                        Some(solution) => index::time_derivative(solution, &continuous),
                        None => {
                            let k = *loops.get(v)?;
                            let Block::Implicit {
                                unknowns,
                                equations,
                                ..
                            } = &d.blocks[k]
                            else {
                                return None;
                            };
                            let ders = loop_ders.entry(k).or_insert_with(|| {
                                loop_derivatives(d, unknowns, equations, &continuous)
                            });
                            let j = unknowns.iter().position(|u| u == v)?;
                            ders.as_ref().map(|x| x[j].clone()).map_err(Clone::clone)
                        }
                    };
                    match derivative {
                        Ok(r) => {
                            again = true;
                            Some(r)
                        }
                        Err(m) => {
                            error.get_or_insert(m);
                            None
                        }
                    }
                });
            }
            changed |= again;
            if !again {
                break;
            }
        }
        if let Some(m) = error {
            diagnostics.push(Diagnostic::error(
                codes::ED001,
                format!("{m} in an initial equation is not supported in simulation yet"),
                e.span,
            ));
        }
        if changed {
            let [lhs, rhs] = sides;
            changed_any.push((q, lhs, rhs));
        }
    }
    for (q, lhs, rhs) in changed_any {
        d.initial_equations[q].lhs = lhs;
        d.initial_equations[q].rhs = rhs;
    }
}

/// The time derivatives of the unknowns of an algebraic loop: its
/// equations differentiated are linear in them, `A·der(u) = b`. Unknowns
/// are eliminated one at a time where an equation has one of them left (or
/// an unknown is in one equation only), else by Gaussian elimination, each
/// on a coefficient that is a nonzero number or parameter expression (a
/// pivot that cannot vanish); what is left, up to three unknowns with
/// coefficients that depend on the states, is solved by Cramer's rule.
fn loop_derivatives(
    d: &dae::Dae,
    unknowns: &[String],
    equations: &[usize],
    continuous: &dyn Fn(&str) -> bool,
) -> Result<Vec<Expr>, String> {
    let n = unknowns.len();
    let too_large = |m: usize| {
        Err(format!(
            "the derivatives of an algebraic loop with a coupled core of {m} unknowns (`{}`)",
            unknowns.join("`, `")
        ))
    };
    if equations.len() != n || n > 200 {
        return too_large(n);
    }
    let ders: Vec<Expr> = unknowns.iter().map(|u| sym::der(u)).collect();
    let zero = Expr::Integer(0);
    let is_zero =
        |e: &Expr| matches!(e, Expr::Integer(0)) || matches!(e, Expr::Real(r) if *r == 0.0);
    let mut a = vec![vec![zero.clone(); n]; n];
    let mut b = vec![zero.clone(); n];
    for (i, &q) in equations.iter().enumerate() {
        let e = &d.equations[q];
        let r = index::time_derivative(&sym::sub(e.lhs.clone(), e.rhs.clone()), continuous)?;
        let mut rest = r.clone();
        for (j, x) in ders.iter().enumerate() {
            if !sym::contains(&r, x) {
                continue;
            }
            a[i][j] = sym::simplify(
                &sym::partial(&r, x).ok_or_else(|| format!("the derivative of `{r}`"))?,
            );
            rest = sym::substitute(&rest, x, &zero);
        }
        b[i] = sym::simplify(&sym::neg(rest));
    }
    // A coefficient that is nonzero whatever the states: a number or a
    // parameter expression with a nonzero value.
    let safe = |e: &Expr| {
        !is_zero(e)
            && sym::eval(e, &mut |name| {
                d.try_variable(name)
                    .filter(|v| matches!(v.role, Role::Parameter | Role::Constant))
                    .and_then(|v| v.value)
            })
            .is_ok_and(|v| v != 0.0 && v.is_finite())
    };
    let mut rows: Vec<usize> = (0..n).collect();
    let mut cols: Vec<usize> = (0..n).collect();
    let mut solved: Vec<Option<Expr>> = vec![None; n];
    // Column singletons, solved from their row after the others.
    let mut deferred: Vec<(usize, usize)> = Vec::new();
    loop {
        let active = |i: usize, a: &[Vec<Expr>], cols: &[usize]| -> Vec<usize> {
            cols.iter()
                .copied()
                .filter(|&j| !is_zero(&a[i][j]))
                .collect()
        };
        let row_single = rows
            .iter()
            .copied()
            .find_map(|i| match active(i, &a, &cols)[..] {
                [j] if safe(&a[i][j]) => Some((i, j)),
                _ => None,
            });
        if let Some((i, j)) = row_single {
            let x = sym::simplify(&sym::div(b[i].clone(), a[i][j].clone()));
            for &k in &rows {
                if k != i && !is_zero(&a[k][j]) {
                    b[k] = sym::sub(b[k].clone(), sym::mul(a[k][j].clone(), x.clone()));
                    a[k][j] = zero.clone();
                }
            }
            solved[j] = Some(x);
            rows.retain(|&k| k != i);
            cols.retain(|&c| c != j);
            continue;
        }
        let col_single = cols.iter().copied().find_map(|j| {
            let mut it = rows.iter().copied().filter(|&i| !is_zero(&a[i][j]));
            match (it.next(), it.next()) {
                (Some(i), None) if safe(&a[i][j]) => Some((i, j)),
                _ => None,
            }
        });
        if let Some((i, j)) = col_single {
            deferred.push((i, j));
            rows.retain(|&k| k != i);
            cols.retain(|&c| c != j);
            continue;
        }
        // Gaussian elimination on a safe pivot of least fill-in (Markowitz
        // cost), the pivot row solved for its unknown after the others.
        let count_row = |i: usize| cols.iter().filter(|&&c| !is_zero(&a[i][c])).count();
        let count_col = |j: usize| rows.iter().filter(|&&r| !is_zero(&a[r][j])).count();
        let pivot = rows
            .iter()
            .flat_map(|&i| cols.iter().map(move |&j| (i, j)))
            .filter(|&(i, j)| !is_zero(&a[i][j]) && safe(&a[i][j]))
            .min_by_key(|&(i, j)| (count_row(i) - 1) * (count_col(j) - 1));
        let Some((i, j)) = pivot else {
            break;
        };
        if cols.len() <= 3 && rows.len() == cols.len() {
            break;
        }
        for &k in &rows {
            if k == i || is_zero(&a[k][j]) {
                continue;
            }
            let f = sym::div(a[k][j].clone(), a[i][j].clone());
            for &c in &cols {
                if c != j && !is_zero(&a[i][c]) {
                    a[k][c] = sym::simplify(&sym::sub(
                        a[k][c].clone(),
                        sym::mul(f.clone(), a[i][c].clone()),
                    ));
                }
            }
            b[k] = sym::simplify(&sym::sub(b[k].clone(), sym::mul(f, b[i].clone())));
            a[k][j] = zero.clone();
        }
        deferred.push((i, j));
        rows.retain(|&k| k != i);
        cols.retain(|&c| c != j);
    }
    let m = cols.len();
    if m > 3 || rows.len() != m {
        return too_large(m);
    }
    if m > 0 {
        let sub: Vec<Vec<Expr>> = rows
            .iter()
            .map(|&i| cols.iter().map(|&j| a[i][j].clone()).collect())
            .collect();
        let rhs: Vec<Expr> = rows.iter().map(|&i| b[i].clone()).collect();
        let den = det(&sub);
        for (c, &j) in cols.iter().enumerate() {
            let mut mj = sub.clone();
            for (row, bi) in mj.iter_mut().zip(&rhs) {
                row[c] = bi.clone();
            }
            solved[j] = Some(sym::simplify(&sym::div(det(&mj), den.clone())));
        }
    }
    for &(i, j) in deferred.iter().rev() {
        let mut rhs = b[i].clone();
        for (k, x) in solved.iter().enumerate() {
            if k != j
                && !is_zero(&a[i][k])
                && let Some(x) = x
            {
                rhs = sym::sub(rhs, sym::mul(a[i][k].clone(), x.clone()));
            }
        }
        solved[j] = Some(sym::simplify(&sym::div(rhs, a[i][j].clone())));
    }
    solved
        .into_iter()
        .enumerate()
        .map(|(j, x)| x.ok_or_else(|| format!("the derivative of `{}`", unknowns[j])))
        .collect()
}

/// The determinant of a symbolic matrix of up to three rows.
fn det(m: &[Vec<Expr>]) -> Expr {
    match m.len() {
        1 => m[0][0].clone(),
        2 => sym::sub(
            sym::mul(m[0][0].clone(), m[1][1].clone()),
            sym::mul(m[0][1].clone(), m[1][0].clone()),
        ),
        _ => {
            let minor = |r: usize, c: usize| -> Expr {
                let rows: Vec<usize> = (0..3).filter(|&k| k != r).collect();
                let cols: Vec<usize> = (0..3).filter(|&k| k != c).collect();
                sym::sub(
                    sym::mul(m[rows[0]][cols[0]].clone(), m[rows[1]][cols[1]].clone()),
                    sym::mul(m[rows[0]][cols[1]].clone(), m[rows[1]][cols[0]].clone()),
                )
            };
            sym::add(
                sym::sub(
                    sym::mul(m[0][0].clone(), minor(0, 0)),
                    sym::mul(m[0][1].clone(), minor(0, 1)),
                ),
                sym::mul(m[0][2].clone(), minor(0, 2)),
            )
        }
    }
}

/// The initialization plan (MLS 8.6). The initialization problem is its own
/// system: its unknowns are the states that are not fixed, the state
/// derivatives and the algebraics at the start time; its equations are the
/// model's continuous equations and the initial equations (a fixed state's
/// `x = x.start` makes `x` known). It is matched structurally, starting from
/// the model's own matching (each continuous equation to its derivative or
/// algebraic, from the BLT blocks) and augmenting it with the initial
/// equations, so an initial equation may determine an algebraic or a
/// derivative (`der(x) = 0`, a volume's `medium.p = p_start`) through a
/// path that passes a state on. An initial equation left unmatched makes the
/// initialization over-determined: a warning names it with the equations
/// and unknowns its alternating paths reach, and it moves to
/// `redundant_equations`, which the simulator checks after the
/// initialization (a consistent redundant equation is allowed; index
/// reduction makes them). A state left unmatched starts at its `start`
/// value (under-determined: a warning names them). Augmenting paths keep
/// every matched unknown matched, so only states are left over.
///
/// The initial equations that set a discrete variable are decided here,
/// once, for every consumer ([`dae::Initialization::discrete_equations`]).
pub fn initialization(d: &mut dae::Dae, diagnostics: &mut Vec<Diagnostic>) {
    let discrete_equations = initial_discrete_equations(d);
    let states: Vec<&dae::Variable> = d
        .variables
        .iter()
        .filter(|v| v.role == Role::State)
        .collect();
    let fixed: Vec<String> = states
        .iter()
        .filter(|v| v.fixed == Some(true))
        .map(|v| v.name.clone())
        .collect();
    // The unknowns: the free states first, then the derivatives and the
    // algebraics (a dummy derivative is an algebraic named `der(x)`).
    let mut names: Vec<String> = states
        .iter()
        .filter(|v| v.fixed != Some(true))
        .map(|v| v.name.clone())
        .collect();
    let n_free = names.len();
    names.extend(states.iter().map(|v| format!("der({})", v.name)));
    names.extend(
        d.variables
            .iter()
            .filter(|v| v.role == Role::Algebraic)
            .map(|v| v.name.clone()),
    );
    let index: HashMap<&str, usize> = names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i))
        .collect();
    let lookup = |n: &str| index.get(n).copied();
    // A state read only inside `der(x)` is not an unknown of the equation.
    let incidence = |e: &dae::Equation| -> Vec<usize> {
        mentions(e).iter().filter_map(|n| lookup(n)).collect()
    };
    // The continuous equations with the model's matching (a block's
    // equations matched among its own unknowns).
    let mut rows: Vec<(Vec<usize>, Span, Option<usize>)> = Vec::new();
    for b in &d.blocks {
        let (unknowns, equations): (Vec<&String>, Vec<usize>) = match b {
            Block::Solved {
                unknown, equation, ..
            } => (vec![unknown], vec![*equation]),
            Block::Implicit {
                unknowns,
                equations,
                ..
            } => (unknowns.iter().collect(), equations.clone()),
        };
        let own: Vec<usize> = unknowns.iter().filter_map(|u| lookup(u)).collect();
        let adj: Vec<Vec<usize>> = equations
            .iter()
            .map(|&q| d.equations.get(q).map(incidence).unwrap_or_default())
            .collect();
        let local: Vec<Vec<usize>> = adj
            .iter()
            .map(|a| {
                a.iter()
                    .filter_map(|u| own.iter().position(|o| o == u))
                    .collect()
            })
            .collect();
        let (_, var_of) = matching(&local, own.len());
        for ((a, &q), v) in adj.into_iter().zip(&equations).zip(var_of) {
            let span = d.equations.get(q).map_or(d.span, |e| e.span);
            rows.push((a, span, v.map(|k| own[k])));
        }
    }
    let n_model = rows.len();
    let model_rows: Vec<usize> = d
        .blocks
        .iter()
        .flat_map(|b| match b {
            Block::Solved { equation, .. } => vec![*equation],
            Block::Implicit { equations, .. } => equations.clone(),
        })
        .collect();
    let for_states: Vec<usize> = (0..d.initial_equations.len())
        .filter(|k| !discrete_equations.iter().any(|i| i.equation == *k))
        .collect();
    for &k in &for_states {
        let e = &d.initial_equations[k];
        rows.push((incidence(e), e.span, None));
    }
    let adj: Vec<Vec<usize>> = rows.iter().map(|(a, _, _)| a.clone()).collect();
    let mut eq_of: Vec<Option<usize>> = vec![None; names.len()];
    let mut var_of: Vec<Option<usize>> = vec![None; adj.len()];
    for (i, (_, _, v)) in rows.iter().enumerate() {
        if let Some(u) = *v
            && eq_of[u].is_none()
        {
            eq_of[u] = Some(i);
            var_of[i] = Some(u);
        }
    }
    let mut visited = vec![0usize; names.len()];
    let mut extra = Vec::new();
    for i in n_model..adj.len() {
        if !augment(i, &adj, &mut eq_of, &mut var_of, &mut visited, i + 1) {
            extra.push(i);
        }
    }
    // An initial equation left over: the initialization is over-determined
    // (MLS 8.6). Index reduction makes consistent redundant sets (an initial
    // equation on a state beside one on the derivative that its constraint
    // fixes), so each is a warning, left out of the system and checked
    // after the initialization by the simulator (an inconsistent one fails
    // there, at its span).
    for &first in &extra {
        // The part of the system the extra equation competes in: the
        // equations and unknowns its alternating paths reach.
        let (eqs, vars) = alternating_reach(first, &adj, &eq_of);
        let initial: Vec<usize> = eqs.iter().copied().filter(|&i| i >= n_model).collect();
        let list = |v: &[usize]| {
            let mut out: Vec<String> = v
                .iter()
                .take(10)
                .map(|&u| format!("`{}`", names[u]))
                .collect();
            if v.len() > 10 {
                out.push(format!("and {} more", v.len() - 10));
            }
            out.join(", ")
        };
        let message = if adj[first].is_empty() {
            "the initialization is over-determined: this initial equation has no unknown to determine (it mentions only parameters, constants, discretes or fixed states); it is left out and checked after the initialization".to_owned()
        } else {
            format!(
                "the initialization is over-determined: {} equations (of them {} initial) for the {} unknowns {}; this one is left out and checked after the initialization",
                eqs.len(),
                initial.len(),
                vars.len(),
                list(&vars)
            )
        };
        let mut diag = Diagnostic::warning(codes::WD003, message, rows[first].1);
        for &i in eqs.iter().filter(|&&i| i != first).take(10) {
            diag = diag.with_label(
                rows[i].1,
                if i >= n_model {
                    "an initial equation of the same unknowns"
                } else {
                    "an equation of the same unknowns"
                },
            );
        }
        if !fixed.is_empty() {
            diag = diag.with_hint(format!(
                "fixed states (each counts as an initial equation `x = x.start`): {}",
                fixed
                    .iter()
                    .take(10)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        diagnostics.push(diag);
    }
    let defaulted: Vec<String> = (0..n_free)
        .filter(|&k| eq_of[k].is_none())
        .map(|k| names[k].clone())
        .collect();
    if !defaulted.is_empty() {
        let first = d.try_variable(&defaulted[0]).map_or(d.span, |v| v.span);
        let list = defaulted
            .iter()
            .take(10)
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ");
        diagnostics.push(Diagnostic::new(
            codes::WD001,
            Severity::Warning,
            format!("the initialization is under-determined: {list} start at their start values"),
            Some(first),
        ));
    }
    // The BLT of the initialization system: each equation after those
    // computing the other unknowns it reads.
    // (An extra equation has no unknown: a block of its own without one,
    // left out.)
    let deps: Vec<Vec<usize>> = adj
        .iter()
        .zip(&var_of)
        .map(|(a, v)| {
            a.iter()
                .filter(|&&u| Some(u) != *v)
                .filter_map(|&u| eq_of[u])
                .collect()
        })
        .collect();
    // The redundant equations leave `initial_equations`: indices past each
    // move down.
    let removed: Vec<usize> = extra.iter().map(|&i| for_states[i - n_model]).collect();
    let renumber = |k: usize| k - removed.iter().filter(|&&r| r < k).count();
    let blocks: Vec<dae::InitBlock> = tarjan(&deps)
        .into_iter()
        .filter(|scc| !scc.iter().all(|i| extra.contains(i)))
        .map(|scc| dae::InitBlock {
            equations: scc
                .iter()
                .filter(|i| !extra.contains(i))
                .map(|&i| {
                    if i < n_model {
                        dae::InitEquation::Model(model_rows[i])
                    } else {
                        dae::InitEquation::Initial(renumber(for_states[i - n_model]))
                    }
                })
                .collect(),
            unknowns: scc
                .iter()
                .filter_map(|&i| var_of[i].map(|u| names[u].clone()))
                .collect(),
        })
        .collect();
    let mut redundant_equations = Vec::new();
    let mut kept = Vec::new();
    for (k, e) in std::mem::take(&mut d.initial_equations)
        .into_iter()
        .enumerate()
    {
        if removed.contains(&k) {
            redundant_equations.push(e);
        } else {
            kept.push(e);
        }
    }
    d.initial_equations = kept;
    let discrete_equations = discrete_equations
        .into_iter()
        .map(|mut i| {
            i.equation = renumber(i.equation);
            i
        })
        .collect();
    d.initialization = dae::Initialization {
        fixed_states: fixed,
        defaulted_states: defaulted,
        discrete_equations,
        blocks,
        redundant_equations,
    };
}

/// The equations and unknowns reachable from the unmatched equation `start`
/// by alternating paths (an unknown it mentions, the equation matched to
/// that unknown, …): the over-determined part of the system (Dulmage and
/// Mendelsohn), in the order reached.
fn alternating_reach(
    start: usize,
    adj: &[Vec<usize>],
    eq_of: &[Option<usize>],
) -> (Vec<usize>, Vec<usize>) {
    let mut eqs = vec![start];
    let mut vars = Vec::new();
    let mut seen_eq: HashSet<usize> = HashSet::from([start]);
    let mut seen_var: HashSet<usize> = HashSet::new();
    let mut k = 0;
    while k < eqs.len() {
        for &u in &adj[eqs[k]] {
            if seen_var.insert(u) {
                vars.push(u);
                if let Some(q) = eq_of[u]
                    && seen_eq.insert(q)
                {
                    eqs.push(q);
                }
            }
        }
        k += 1;
    }
    (eqs, vars)
}

/// The initial equations that give a discrete variable its value (MLS 8.6):
/// `v = e`, `e = v`, `pre(v) = e` or `e = pre(v)` of a discrete `v` that is
/// not fixed (a fixed discrete's `pre(v) = v.start` is already its initial
/// equation), each variable by its first such equation, left side tried
/// first; `pre(v)` is set with `v` (no when-equation is active before the
/// initial event).
fn initial_discrete_equations(d: &dae::Dae) -> Vec<dae::InitialDiscrete> {
    let mut out: Vec<dae::InitialDiscrete> = Vec::new();
    for (k, e) in d.initial_equations.iter().enumerate() {
        for (side, value_on_left) in [(&e.lhs, false), (&e.rhs, true)] {
            let target = match side {
                Expr::Call {
                    function,
                    arguments,
                    ..
                } if function == "pre" && arguments.len() == 1 => &arguments[0],
                other => other,
            };
            let Some(n) = sym::try_ref_name(target) else {
                continue;
            };
            let Some(v) = d.try_variable(n) else {
                continue;
            };
            if v.role != Role::Discrete
                || v.fixed == Some(true)
                || out.iter().any(|i| i.variable == n)
            {
                continue;
            }
            out.push(dae::InitialDiscrete {
                equation: k,
                variable: n.to_owned(),
                value_on_left,
            });
            break;
        }
    }
    out
}

/// The variables and state derivatives (`der(x)`) an equation mentions,
/// once each; a state read only inside `der(x)` is not mentioned by itself.
fn mentions(e: &dae::Equation) -> Vec<String> {
    let mut ders: HashMap<&str, usize> = HashMap::new();
    let mut refs: Vec<(&str, usize)> = Vec::new();
    for side in [&e.lhs, &e.rhs] {
        sym::walk(side, &mut |s| {
            if let Some(n) = sym::try_der_name(s) {
                *ders.entry(n).or_default() += 1;
            } else if let Some(n) = sym::try_ref_name(s) {
                match refs.iter_mut().find(|(m, _)| *m == n) {
                    Some((_, c)) => *c += 1,
                    None => refs.push((n, 1)),
                }
            }
        });
    }
    let mut out: Vec<String> = ders.keys().map(|n| format!("der({n})")).collect();
    out.sort_unstable();
    out.extend(
        refs.into_iter()
            .filter(|(n, c)| *c > ders.get(n).copied().unwrap_or(0))
            .map(|(n, _)| n.to_owned()),
    );
    out
}

/// Orients the discrete equations (MLS 8.3.5 b): each is matched to a
/// discrete variable that no `when` assigns and solved for it (a connection
/// `a = b` of two discrete signals assigns the one the other equations do
/// not), then ordered so that an equation follows those whose variables it
/// reads. Left as written when no complete matching exists.
pub fn orient_discrete(d: &mut dae::Dae) {
    let assigned: HashSet<&str> = d
        .whens
        .iter()
        .flat_map(|w| &w.branches)
        .flat_map(|b| &b.actions)
        .filter_map(|a| match a {
            dae::WhenAction::Assign { target, .. } => Some(target.as_str()),
            _ => None,
        })
        .collect();
    let unknowns: Vec<&str> = d
        .variables
        .iter()
        .filter(|v| v.role == Role::Discrete && !assigned.contains(v.name.as_str()))
        .map(|v| v.name.as_str())
        .collect();
    let index: HashMap<&str, usize> = unknowns.iter().enumerate().map(|(i, n)| (*n, i)).collect();
    // The unknowns an equation reads, outside `pre`.
    let reads = |e: &dae::Equation| {
        let mut out = Vec::new();
        for side in [&e.lhs, &e.rhs] {
            let side = sym::map(side, &mut |s| match s {
                Expr::Call { function, .. } if function == "pre" => Some(Expr::Integer(0)),
                _ => None,
            });
            sym::walk(&side, &mut |s| {
                if let Some(&k) = sym::try_ref_name(s).and_then(|n| index.get(n)) {
                    out.push(k);
                }
            });
        }
        out.sort_unstable();
        out.dedup();
        out
    };
    let adj: Vec<Vec<usize>> = d.discrete_equations.iter().map(reads).collect();
    let (eq_of, var_of) = matching(&adj, unknowns.len());
    if var_of.iter().any(Option::is_none) {
        return;
    }
    let mut oriented = Vec::with_capacity(adj.len());
    for (e, v) in d.discrete_equations.iter().zip(&var_of) {
        let name = unknowns[v.expect("matched")];
        let atom = sym::var(name);
        oriented.push(if e.lhs == atom {
            e.clone()
        } else {
            match solve_for(&e.lhs, &e.rhs, &atom) {
                Some(rhs) => dae::Equation {
                    lhs: atom,
                    rhs,
                    span: e.span,
                },
                None => return,
            }
        });
    }
    let deps: Vec<Vec<usize>> = adj
        .iter()
        .zip(&var_of)
        .map(|(a, v)| {
            a.iter()
                .filter(|&&k| Some(k) != *v)
                .filter_map(|&k| eq_of[k])
                .collect()
        })
        .collect();
    let mut slots: Vec<Option<dae::Equation>> = oriented.into_iter().map(Some).collect();
    d.discrete_equations = tarjan(&deps)
        .into_iter()
        .flatten()
        .filter_map(|i| slots[i].take())
        .collect();
}
