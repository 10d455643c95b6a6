//! Index reduction: Pantelides' algorithm finds the equations that must be
//! differentiated, and the dummy derivative method selects which
//! derivatives become algebraic ("dummy") so that the augmented system is
//! an index-1 DAE of the form the rest of the phase handles.
//!
//! Sources:
//! - C. C. Pantelides, "The consistent initialization of
//!   differential-algebraic systems", SIAM J. Sci. Stat. Comput. 9(2),
//!   1988, pp. 213–231 (the augmenting-path algorithm with the `A`/`B`
//!   derivative maps, section 5).
//! - S. E. Mattsson and G. Söderlind, "Index reduction in
//!   differential-algebraic equations using dummy derivatives", SIAM J.
//!   Sci. Comput. 14(3), 1993, pp. 677–692 (the selection, section 3:
//!   highest differentiated equations first, then one differentiation
//!   less restricted to the selected columns).
//! - MLS 4.9.6 (`stateSelect`): `never` and `avoid` derivatives become
//!   dummies first, `prefer` and `always` last.
//!
//! The columns are a greedy basis that tries the preferred dummies first:
//! of the Jacobian's columns at the start point (parameter and start
//! values), so a dummy is one its equations can be solved for there (the
//! nonzero component of a unit quaternion), else, when that Jacobian has
//! no full-rank choice, of the transversal matroid (a structural
//! matching). The choice is made once: a choice that becomes singular
//! during the simulation (dynamic state selection) is not handled.
//!
//! Representation: derivatives of order `k` are nested `der` calls while
//! the algorithm runs. In the result, a dummy derivative is the algebraic
//! variable named `der(x)` (`der(der(x))` for order 2), a derivative that
//! is itself a state gets that name as a state with the equation
//! `der(prev) = der(x)`, and the other derivatives stay `der(state)`.

use crate::sym;
use causa_base::{Diagnostic, codes};
use causa_ir::ast::{BinaryOp, UnaryOp};
use causa_ir::dae::{self, Role};
use causa_ir::flat::Expr;
use std::collections::{HashMap, HashSet};

/// The highest differentiation order index reduction may reach.
const MAX_ORDER: usize = 6;

/// `der(der(…(x)))`: the variable and the number of `der`s.
fn der_order(e: &Expr) -> Option<(&str, usize)> {
    let mut k = 0;
    let mut cur = e;
    loop {
        if let Some(n) = sym::try_ref_name(cur) {
            return Some((n, k));
        }
        match cur {
            Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } if function == "der" && arguments.len() == 1 => {
                k += 1;
                cur = &arguments[0];
            }
            _ => return None,
        }
    }
}

fn nth_der(name: &str, k: usize) -> Expr {
    let mut e = sym::var(name);
    for _ in 0..k {
        e = sym::call("der", vec![e]);
    }
    e
}

fn nth_der_name(name: &str, k: usize) -> String {
    format!("{}{name}{}", "der(".repeat(k), ")".repeat(k))
}

/// The time derivative of `e` (MLS 3.7.4 `der` of an expression), where
/// `continuous` tells which names are continuous-time variables; other
/// names (parameters, constants, discrete variables) are constant between
/// events. `Err` names what has no known derivative.
pub fn time_derivative(e: &Expr, continuous: &dyn Fn(&str) -> bool) -> Result<Expr, String> {
    if let Some((name, k)) = der_order(e) {
        if name == "time" {
            return Ok(Expr::Integer(if k == 0 { 1 } else { 0 }));
        }
        return Ok(if continuous(name) {
            nth_der(name, k + 1)
        } else if k == 0 {
            Expr::Integer(0)
        } else {
            return Err(format!("the derivative of `{e}`"));
        });
    }
    let d = |x: &Expr| time_derivative(x, continuous);
    Ok(match e {
        Expr::Integer(_) | Expr::Real(_) | Expr::Bool(_) | Expr::EnumLiteral { .. } => {
            Expr::Integer(0)
        }
        Expr::Unary {
            op: UnaryOp::Minus | UnaryOp::ElemMinus,
            operand,
        } => sym::neg(d(operand)?),
        Expr::Unary {
            op: UnaryOp::Plus | UnaryOp::ElemPlus,
            operand,
        } => d(operand)?,
        Expr::Binary { op, lhs, rhs } => {
            let (a, b) = (lhs.as_ref(), rhs.as_ref());
            match op {
                BinaryOp::Add | BinaryOp::ElemAdd => sym::add(d(a)?, d(b)?),
                BinaryOp::Sub | BinaryOp::ElemSub => sym::sub(d(a)?, d(b)?),
                BinaryOp::Mul | BinaryOp::ElemMul => {
                    sym::add(sym::mul(d(a)?, b.clone()), sym::mul(a.clone(), d(b)?))
                }
                BinaryOp::Div | BinaryOp::ElemDiv => {
                    let (da, db) = (d(a)?, d(b)?);
                    if matches!(db, Expr::Integer(0)) {
                        sym::div(da, b.clone())
                    } else {
                        sym::div(
                            sym::sub(sym::mul(da, b.clone()), sym::mul(a.clone(), db)),
                            sym::bin(BinaryOp::Pow, b.clone(), Expr::Integer(2)),
                        )
                    }
                }
                BinaryOp::Pow | BinaryOp::ElemPow => {
                    let (da, db) = (d(a)?, d(b)?);
                    // d(a^b) = b a^(b-1) da + a^b log(a) db
                    let first = sym::mul(
                        sym::mul(
                            b.clone(),
                            sym::bin(
                                BinaryOp::Pow,
                                a.clone(),
                                sym::sub(b.clone(), Expr::Integer(1)),
                            ),
                        ),
                        da,
                    );
                    if matches!(db, Expr::Integer(0)) {
                        first
                    } else {
                        sym::add(
                            first,
                            sym::mul(sym::mul(e.clone(), sym::call("log", vec![a.clone()])), db),
                        )
                    }
                }
                // Relations and logic are piecewise constant.
                _ => Expr::Integer(0),
            }
        }
        Expr::If {
            branches,
            else_value,
        } => Expr::If {
            branches: branches
                .iter()
                .map(|(c, v)| Ok((c.clone(), d(v)?)))
                .collect::<Result<_, String>>()?,
            else_value: Box::new(d(else_value)?),
        },
        Expr::Call {
            function,
            builtin: true,
            arguments,
            named,
        } => {
            let args: Vec<&Expr> = arguments
                .iter()
                .chain(named.iter().map(|(_, a)| a))
                .collect();
            builtin_derivative(function, &args, continuous)?
        }
        // A compiled function's output: its derivative function (MLS 12.7.1).
        Expr::Call {
            function,
            builtin: false,
            arguments,
            named,
        } if named.is_empty() && causa_ir::solve::split_callable(function).is_some() => {
            let dargs = arguments.iter().map(d).collect::<Result<Vec<_>, _>>()?;
            crate::fnderiv::time_derivative_call(function, arguments, dargs)
                .ok_or_else(|| format!("the derivative of `{function}`"))?
        }
        other => return Err(format!("the derivative of `{other}`")),
    })
}

/// The chain rule for the builtin functions (MLS 3.7.1–3.7.4).
fn builtin_derivative(
    function: &str,
    args: &[&Expr],
    continuous: &dyn Fn(&str) -> bool,
) -> Result<Expr, String> {
    let d = |x: &Expr| time_derivative(x, continuous);
    let c = |f: &str, u: &Expr| sym::call(f, vec![u.clone()]);
    let one = || Expr::Integer(1);
    let sq = |u: Expr| sym::bin(BinaryOp::Pow, u, Expr::Integer(2));
    Ok(match (function, args) {
        // Piecewise constant or event-related: zero between events.
        (
            "pre" | "sample" | "initial" | "terminal" | "edge" | "change" | "sign" | "floor"
            | "ceil" | "integer" | "div" | "Integer",
            _,
        ) => Expr::Integer(0),
        ("noEvent", [u]) => c("noEvent", &d(u)?),
        ("smooth", [p, u]) => sym::call("smooth", vec![(*p).clone(), d(u)?]),
        ("homotopy", [a, s]) => sym::call("homotopy", vec![d(a)?, d(s)?]),
        ("sin", [u]) => sym::mul(c("cos", u), d(u)?),
        ("cos", [u]) => sym::mul(sym::neg(c("sin", u)), d(u)?),
        ("tan", [u]) => sym::div(d(u)?, sq(c("cos", u))),
        ("asin", [u]) => sym::div(d(u)?, c("sqrt", &sym::sub(one(), sq((*u).clone())))),
        ("acos", [u]) => sym::neg(sym::div(
            d(u)?,
            c("sqrt", &sym::sub(one(), sq((*u).clone()))),
        )),
        ("atan", [u]) => sym::div(d(u)?, sym::add(one(), sq((*u).clone()))),
        ("atan2", [y, x]) => sym::div(
            sym::sub(sym::mul(d(y)?, (*x).clone()), sym::mul((*y).clone(), d(x)?)),
            sym::add(sq((*x).clone()), sq((*y).clone())),
        ),
        ("sinh", [u]) => sym::mul(c("cosh", u), d(u)?),
        ("cosh", [u]) => sym::mul(c("sinh", u), d(u)?),
        ("tanh", [u]) => sym::div(d(u)?, sq(c("cosh", u))),
        ("exp", [u]) => sym::mul(c("exp", u), d(u)?),
        ("log", [u]) => sym::div(d(u)?, (*u).clone()),
        ("log10", [u]) => sym::div(
            d(u)?,
            sym::mul((*u).clone(), Expr::Real(std::f64::consts::LN_10)),
        ),
        ("sqrt", [u]) => sym::div(d(u)?, sym::mul(Expr::Integer(2), c("sqrt", u))),
        ("abs", [u]) => sym::mul(c("sign", u), d(u)?),
        ("min" | "max", [a, b]) => {
            let op = if function == "min" {
                BinaryOp::Lt
            } else {
                BinaryOp::Gt
            };
            Expr::If {
                branches: vec![(sym::bin(op, (*a).clone(), (*b).clone()), d(a)?)],
                else_value: Box::new(d(b)?),
            }
        }
        _ => return Err(format!("the derivative of `{function}`")),
    })
}

/// One variable of the augmented system: `der^order(base)`.
struct PVar {
    base: String,
    order: usize,
    /// The variable one order higher, once it exists (`A` in Pantelides).
    deriv: Option<usize>,
}

/// One equation of the augmented system.
struct PEq {
    lhs: Expr,
    rhs: Expr,
    span: causa_base::Span,
    order: usize,
    /// The equation one differentiation higher (`B` in Pantelides).
    deriv: Option<usize>,
    /// The equation it is the derivative of.
    prev: Option<usize>,
    vars: Vec<usize>,
}

struct Graph {
    vars: Vec<PVar>,
    index: HashMap<(String, usize), usize>,
    eqs: Vec<PEq>,
    assign: Vec<Option<usize>>,
}

impl Graph {
    fn var(&mut self, base: &str, order: usize) -> usize {
        if let Some(&j) = self.index.get(&(base.to_owned(), order)) {
            return j;
        }
        let j = self.vars.len();
        self.vars.push(PVar {
            base: base.to_owned(),
            order,
            deriv: None,
        });
        self.assign.push(None);
        self.index.insert((base.to_owned(), order), j);
        j
    }

    fn incidence(&mut self, lhs: &Expr, rhs: &Expr, continuous: &HashSet<String>) -> Vec<usize> {
        let mut found: Vec<(String, usize)> = Vec::new();
        for side in [lhs, rhs] {
            sym::walk(side, &mut |s| {
                if let Some((n, k)) = der_order(s)
                    && continuous.contains(n)
                    && !found.iter().any(|(m, j)| m == n && *j == k)
                {
                    found.push((n.to_owned(), k));
                }
            });
        }
        let mut out = Vec::new();
        for (n, k) in found {
            // Only derivatives count as unknowns of a state: a state at a
            // lower order than its highest derivative is known.
            let j = self.var(&n, k);
            if !out.contains(&j) {
                out.push(j);
            }
        }
        out
    }

    /// Augmenting path from equation `i` over the highest derivatives,
    /// colouring what it visits (Pantelides, procedure AUGMENTPATH).
    fn augment(&mut self, i: usize, ceq: &mut Vec<bool>, cvar: &mut Vec<bool>) -> bool {
        ceq[i] = true;
        let vars = self.eqs[i].vars.clone();
        for &j in &vars {
            if self.vars[j].deriv.is_none() && self.assign[j].is_none() {
                self.assign[j] = Some(i);
                return true;
            }
        }
        for &j in &vars {
            if self.vars[j].deriv.is_none() && !cvar[j] {
                cvar[j] = true;
                let Some(k) = self.assign[j] else { continue };
                if self.augment(k, ceq, cvar) {
                    self.assign[j] = Some(i);
                    return true;
                }
            }
        }
        false
    }
}

/// The preference of a derivative as a dummy (smaller first): orders
/// above one first (their integral is already a derivative), then by
/// `stateSelect` (MLS 4.9.6), then variables that were not states.
fn dummy_key(
    v: &PVar,
    state_select: &HashMap<String, (usize, bool)>,
) -> (usize, usize, usize, String) {
    let (ss, was_state) = state_select.get(&v.base).copied().unwrap_or((2, false));
    (
        usize::from(v.order < 2),
        ss,
        usize::from(was_state),
        nth_der_name(&v.base, v.order),
    )
}

/// A maximum matching of `rows` into `cols` that tries the columns in
/// order (a greedy basis); returns the matched columns.
fn select_columns(rows: &[Vec<usize>], cols: &[usize]) -> Option<Vec<usize>> {
    let allowed: HashSet<usize> = cols.iter().copied().collect();
    let mut row_of: HashMap<usize, usize> = HashMap::new();
    let mut col_of: Vec<Option<usize>> = vec![None; rows.len()];
    let mut col_rows: HashMap<usize, Vec<usize>> = HashMap::new();
    for (r, cs) in rows.iter().enumerate() {
        for &c in cs {
            if allowed.contains(&c) {
                col_rows.entry(c).or_default().push(r);
            }
        }
    }
    fn try_col(
        c: usize,
        col_rows: &HashMap<usize, Vec<usize>>,
        row_of: &mut HashMap<usize, usize>,
        col_of: &mut [Option<usize>],
        seen: &mut HashSet<usize>,
    ) -> bool {
        for &r in col_rows.get(&c).map_or(&[][..], Vec::as_slice) {
            if !seen.insert(r) {
                continue;
            }
            let free = match col_of[r] {
                None => true,
                Some(other) => try_col(other, col_rows, row_of, col_of, seen),
            };
            if free {
                col_of[r] = Some(c);
                row_of.insert(c, r);
                return true;
            }
        }
        false
    }
    let mut chosen = Vec::new();
    for &c in cols {
        if chosen.len() == rows.len() {
            break;
        }
        let mut seen = HashSet::new();
        if try_col(c, &col_rows, &mut row_of, &mut col_of, &mut seen) {
            chosen.push(c);
        }
    }
    (chosen.len() == rows.len()).then_some(chosen)
}

/// The columns of a greedy basis of the Jacobian `∂rows/∂cols` at the
/// start point (`start`), trying the columns in order: the dummies whose
/// equations can be solved for them there, e.g. the component of a unit
/// quaternion that is not zero (Mattsson–Söderlind, section 3, ask for a
/// nonsingular submatrix; a structurally regular one can be singular at
/// the point the simulation starts from). An entry that cannot be
/// evaluated there (it reads a derivative, or a function without a known
/// partial) counts as a generic nonzero. `None` when the Jacobian there
/// has no full-rank choice (the structural choice is used then).
fn select_columns_at_start(
    g: &Graph,
    rows: &[usize],
    cols: &[usize],
    start: &HashMap<&str, f64>,
) -> Option<Vec<usize>> {
    let n = rows.len();
    let allowed: HashSet<usize> = cols.iter().copied().collect();
    // Column vectors, sparse by row position.
    let mut entries: HashMap<usize, Vec<(usize, f64)>> = HashMap::new();
    for (r, &l) in rows.iter().enumerate() {
        let e = &g.eqs[l];
        let residual = sym::sub(e.lhs.clone(), e.rhs.clone());
        for &j in &e.vars {
            if !allowed.contains(&j) {
                continue;
            }
            let atom = nth_der(&g.vars[j].base, g.vars[j].order);
            let value = sym::partial(&residual, &atom)
                .and_then(|p| {
                    sym::eval(&sym::simplify(&p), &mut |name| start.get(name).copied()).ok()
                })
                .filter(|x| x.is_finite())
                .unwrap_or_else(|| generic_value(l, j));
            if value != 0.0 {
                entries.entry(j).or_default().push((r, value));
            }
        }
    }
    // Forward elimination with partial pivoting against the accepted
    // columns, in the order they were accepted: each accepted column is
    // kept sparse, reduced by the earlier ones and scaled to 1 at its
    // pivot row, so reducing a candidate costs the pivots it meets (a
    // dense Gram–Schmidt was cubic in the rows: 5 s of a SPICE model's
    // DAE phase). A candidate is accepted when what is left of it is
    // not negligible against the column itself.
    let mut pivots: Vec<(usize, Vec<(usize, f64)>)> = Vec::new();
    let mut chosen = Vec::new();
    let mut v = vec![0.0; n];
    for &c in cols {
        if chosen.len() == n {
            break;
        }
        let Some(col) = entries.get(&c) else { continue };
        for &(r, x) in col {
            v[r] = x;
        }
        let norm0 = col.iter().map(|(_, x)| x * x).sum::<f64>().sqrt();
        for (p, b) in &pivots {
            let f = v[*p];
            if f != 0.0 {
                for &(r, x) in b {
                    v[r] -= f * x;
                }
                v[*p] = 0.0;
            }
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let pivot = v
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .map(|(r, _)| r);
        if let Some(p) = pivot
            && norm > 1e-9 * norm0
            && norm > 0.0
        {
            let scale = v[p];
            let b: Vec<(usize, f64)> = v
                .iter()
                .enumerate()
                .filter(|&(_, &x)| x != 0.0)
                .map(|(r, &x)| (r, x / scale))
                .collect();
            pivots.push((p, b));
            chosen.push(c);
        }
        v.iter_mut().for_each(|x| *x = 0.0);
    }
    (chosen.len() == n).then_some(chosen)
}

/// A deterministic value in [1, 2) standing for an entry whose value is
/// not known before simulation (a structural nonzero).
fn generic_value(row: usize, col: usize) -> f64 {
    let mut h = (row as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (col as u64);
    h ^= h >> 33;
    h = h.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    h ^= h >> 33;
    1.0 + (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Reduces the index of `d` when its continuous equations are as many as
/// its unknowns but structurally singular because of constraints between
/// states. Does nothing when no equation needs differentiating; leaves
/// the DAE unchanged (for `order` to diagnose) when the singularity is
/// not one that differentiation removes.
pub fn reduce_index(d: &mut dae::Dae, diagnostics: &mut Vec<Diagnostic>) {
    let continuous: HashSet<String> = d
        .variables
        .iter()
        .filter(|v| matches!(v.role, Role::State | Role::Algebraic))
        .map(|v| v.name.clone())
        .collect();
    let n_unknowns = continuous.len();
    if d.equations.len() != n_unknowns || n_unknowns == 0 {
        return;
    }
    let mut g = Graph {
        vars: Vec::new(),
        index: HashMap::new(),
        eqs: Vec::new(),
        assign: Vec::new(),
    };
    for v in &d.variables {
        match v.role {
            Role::State => {
                let x = g.var(&v.name, 0);
                let dx = g.var(&v.name, 1);
                g.vars[x].deriv = Some(dx);
            }
            Role::Algebraic => {
                g.var(&v.name, 0);
            }
            _ => {}
        }
    }
    for e in &d.equations {
        let vars = g.incidence(&e.lhs, &e.rhs, &continuous);
        g.eqs.push(PEq {
            lhs: e.lhs.clone(),
            rhs: e.rhs.clone(),
            span: e.span,
            order: 0,
            deriv: None,
            prev: None,
            vars,
        });
    }
    // States constant in time, `der(p) = 0` (a parameter computed at
    // initialization, `fixed = false`, MLS 8.6: a state for the
    // initialization, constant afterwards): differentiated equations read
    // them with a zero derivative, so index reduction never makes one a
    // dummy state solved from a differentiated equation (MSL
    // DemonstrateLightning: the impulse amplitude `eta`, solved from the
    // source's `v = y` that does not read it before the start time, a
    // singular Jacobian at t = 0).
    let constant: HashSet<&str> = d
        .equations
        .iter()
        .filter(|e| matches!(e.rhs, Expr::Integer(0)) || matches!(e.rhs, Expr::Real(v) if v == 0.0))
        .filter_map(|e| match der_order(&e.lhs) {
            Some((name, 1)) if continuous.contains(name) => Some(name),
            _ => None,
        })
        .collect();
    let is_cont = |n: &str| continuous.contains(n) && !constant.contains(n);
    let n_orig = g.eqs.len();
    for k in 0..n_orig {
        let mut i = k;
        loop {
            let mut ceq = vec![false; g.eqs.len()];
            let mut cvar = vec![false; g.vars.len()];
            if g.augment(i, &mut ceq, &mut cvar) {
                break;
            }
            // Differentiate every coloured equation, and give every
            // coloured variable its derivative (Pantelides, step 3b).
            let colored_vars: Vec<usize> = (0..cvar.len()).filter(|&j| cvar[j]).collect();
            let colored_eqs: Vec<usize> = (0..ceq.len()).filter(|&l| ceq[l]).collect();
            if colored_eqs.iter().any(|&l| g.eqs[l].order >= MAX_ORDER) {
                return;
            }
            for &j in &colored_vars {
                let (base, order) = (g.vars[j].base.clone(), g.vars[j].order);
                let nj = g.var(&base, order + 1);
                g.vars[j].deriv = Some(nj);
            }
            for &l in &colored_eqs {
                let (lhs, rhs) = {
                    let e = &g.eqs[l];
                    match (
                        time_derivative(&e.lhs, &is_cont),
                        time_derivative(&e.rhs, &is_cont),
                    ) {
                        (Ok(a), Ok(b)) => (sym::simplify(&a), sym::simplify(&b)),
                        (Err(m), _) | (_, Err(m)) => {
                            diagnostics.push(Diagnostic::error(
                                codes::ED003,
                                format!(
                                    "index reduction must differentiate this equation, but {m} is not known"
                                ),
                                e.span,
                            ));
                            return;
                        }
                    }
                };
                let vars = g.incidence(&lhs, &rhs, &continuous);
                let new = g.eqs.len();
                let (span, order) = (g.eqs[l].span, g.eqs[l].order + 1);
                g.eqs.push(PEq {
                    lhs,
                    rhs,
                    span,
                    order,
                    deriv: None,
                    prev: Some(l),
                    vars,
                });
                g.eqs[l].deriv = Some(new);
            }
            for &j in &colored_vars {
                if let (Some(nj), Some(l)) = (g.vars[j].deriv, g.assign[j]) {
                    g.assign[nj] = g.eqs[l].deriv;
                }
            }
            i = g.eqs[i].deriv.unwrap_or(i);
        }
    }
    if g.eqs.len() == n_orig {
        return;
    }
    // Dummy derivatives (Mattsson–Söderlind, section 3).
    let state_select: HashMap<String, (usize, bool)> = d
        .variables
        .iter()
        .map(|v| {
            let ss = match v.state_select.as_deref() {
                Some("never") => 0,
                Some("avoid") => 1,
                Some("prefer") => 3,
                Some("always") => 4,
                _ => 2,
            };
            (v.name.clone(), (ss, v.role == Role::State))
        })
        .collect();
    // The point the numeric choice of dummies is made at: parameter
    // values and start values (a Real without `start` starts at 0, MLS
    // 4.9.4).
    let start: HashMap<&str, f64> = d
        .variables
        .iter()
        .filter_map(|v| {
            let x = match v.role {
                Role::Parameter | Role::Constant => v.value?,
                _ => v.start_value.unwrap_or(0.0),
            };
            Some((v.name.as_str(), x))
        })
        .collect();
    let mut dummies: HashSet<usize> = HashSet::new();
    // h: the highest derivative of every differentiated equation.
    let mut h: Vec<usize> = (0..g.eqs.len())
        .filter(|&l| g.eqs[l].deriv.is_none() && g.eqs[l].order > 0)
        .collect();
    let mut z: Vec<usize> = (0..g.vars.len())
        .filter(|&j| g.vars[j].deriv.is_none())
        .collect();
    while !h.is_empty() {
        let rows: Vec<Vec<usize>> = h.iter().map(|&l| g.eqs[l].vars.clone()).collect();
        let mut cols: Vec<usize> = z
            .iter()
            .copied()
            .filter(|&j| g.vars[j].order > 0 && rows.iter().any(|r| r.contains(&j)))
            .collect();
        cols.sort_by_key(|&j| dummy_key(&g.vars[j], &state_select));
        let numeric = select_columns_at_start(&g, &h, &cols, &start);
        let Some(chosen) = numeric.or_else(|| select_columns(&rows, &cols)) else {
            diagnostics.push(Diagnostic::error(
                codes::ED003,
                "index reduction found no regular choice of dummy derivatives for these equations",
                g.eqs[h[0]].span,
            ));
            return;
        };
        dummies.extend(chosen.iter().copied());
        // One differentiation less, restricted to differentiated equations
        // and to the chosen columns.
        h = h
            .iter()
            .filter_map(|&l| g.eqs[l].prev)
            .filter(|&l| g.eqs[l].order > 0)
            .collect();
        z = chosen
            .iter()
            .filter_map(|&j| {
                let v = &g.vars[j];
                g.index.get(&(v.base.clone(), v.order - 1)).copied()
            })
            .filter(|&j| g.vars[j].order > 0)
            .collect();
    }
    apply(d, &g, &dummies);
}

/// Writes the augmented, index-1 system back into the DAE.
fn apply(d: &mut dae::Dae, g: &Graph, dummies: &HashSet<usize>) {
    // Highest order of each base variable.
    let mut top: HashMap<&str, usize> = HashMap::new();
    for v in &g.vars {
        let t = top.entry(v.base.as_str()).or_insert(0);
        *t = (*t).max(v.order);
    }
    let is_dummy = |base: &str, k: usize| {
        g.index
            .get(&(base.to_owned(), k))
            .is_some_and(|j| dummies.contains(j))
    };
    // The representation of der^k(base), and the new variables.
    let mut rep: HashMap<(String, usize), Expr> = HashMap::new();
    let mut new_vars: Vec<dae::Variable> = Vec::new();
    let mut extra_eqs: Vec<dae::Equation> = Vec::new();
    let mut roles: HashMap<String, Role> = HashMap::new();
    let mut bases: Vec<(&str, usize)> = top.iter().map(|(b, t)| (*b, *t)).collect();
    bases.sort();
    for (base, m) in bases {
        let Some(var) = d.try_variable(base) else {
            continue;
        };
        let is_state = |k: usize| k < m && !is_dummy(base, k + 1);
        roles.insert(
            base.to_owned(),
            if is_state(0) {
                Role::State
            } else {
                Role::Algebraic
            },
        );
        rep.insert((base.to_owned(), 0), sym::var(base));
        for k in 1..=m {
            let name = nth_der_name(base, k);
            let prev = rep[&(base.to_owned(), k - 1)].clone();
            let make = |role: Role| dae::Variable::introduced(name.clone(), role, None, var.span);
            let e = if is_dummy(base, k) {
                new_vars.push(make(Role::Algebraic));
                sym::var(&name)
            } else if is_state(k) {
                new_vars.push(make(Role::State));
                extra_eqs.push(dae::Equation {
                    lhs: sym::call("der", vec![prev]),
                    rhs: sym::var(&name),
                    span: var.span,
                });
                sym::var(&name)
            } else {
                sym::call("der", vec![prev])
            };
            rep.insert((base.to_owned(), k), e);
        }
    }
    let rewrite = |e: &Expr| {
        sym::map(e, &mut |s| {
            let (n, k) = der_order(s)?;
            if k == 0 {
                return None;
            }
            rep.get(&(n.to_owned(), k)).cloned()
        })
    };
    d.equations = g
        .eqs
        .iter()
        .map(|e| dae::Equation {
            lhs: rewrite(&e.lhs),
            rhs: rewrite(&e.rhs),
            span: e.span,
        })
        .chain(extra_eqs)
        .collect();
    for e in d
        .discrete_equations
        .iter_mut()
        .chain(&mut d.initial_equations)
    {
        e.lhs = rewrite(&e.lhs);
        e.rhs = rewrite(&e.rhs);
    }
    // A state that became a dummy keeps a fixed start as an initial
    // equation (MLS 8.6: `fixed = true` is the condition `v = start`).
    for v in &mut d.variables {
        if let Some(&role) = roles.get(&v.name) {
            if v.role == Role::State
                && role == Role::Algebraic
                && v.fixed == Some(true)
                && let Some(start) = v.start.clone()
            {
                d.initial_equations.push(dae::Equation {
                    lhs: sym::var(&v.name),
                    rhs: start,
                    span: v.span,
                });
            }
            v.role = role;
        }
    }
    d.variables.extend(new_vars);
    d.variables.sort_by_key(|v| v.role);
}
