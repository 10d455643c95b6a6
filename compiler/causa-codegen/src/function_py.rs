//! Compiled Modelica functions ([`solve::Function`], MLS 12.4) in the
//! Python targets (casadi-mx, casadi-sx, sympy, jax; target option
//! `function_dialect` = `casadi`, `sympy` or `jax`): the body printed as
//! Python statements over `v` (a list of the backend's values: Python
//! floats, CasADi or SymPy expressions, jax arrays), *if-converted*, so
//! that the body is one expression graph of its inputs (a CasADi Function,
//! a SymPy expression, a jax trace):
//!
//! - every branch of an `if` runs, under its guard `g` (the conjunction of
//!   the conditions on its path); an assignment is `v[k] = _fn.sel(g,
//!   value, v[k])` (a select that does not short-circuit: the other branch
//!   may be NaN, it is never chosen);
//! - `return` sets `_ret` under its guard and `break` its loop's `_brk<n>`;
//!   the statements after them run under the guard refreshed with `not
//!   _ret` (`not _brk<n>`);
//! - a failure (a failed `assert`, an index out of range, an invalid `for`
//!   range, more than 10⁷ loop iterations in `while` loops) sets `_bad`
//!   under its guard, and the outputs are NaN where `_bad` holds, as
//!   causa-sim's `fninterp.rs` makes a failed call NaN;
//! - a `for` loop over a range known at code generation (constants and the
//!   ranges of enclosing such loops; [`known_ranges`]) is unrolled by a
//!   Python `for` over the range's values (`_fn.range`, fninterp's count
//!   `floor((z - a) / s + 1e-10) + 1`, MLS 10.4.2.2);
//! - `while` loops and `for` loops over ranges known only during
//!   simulation are `lax.while_loop`s in jax (the carry is the variables
//!   the loop assigns and the flags); CasADi and SymPy graphs cannot loop
//!   a run-time number of times, and those targets refuse such a body
//!   ([`refusal`]) with the diagnostic naming the function.
//!
//! The values of a body are shared: `v[k]` is one node however often it is
//! read, so the graph has the size of the body (the DAE's inliner, which
//! substitutes expressions into expressions, builds more than its
//! `COMPILE_SIZE` from Fluid's regFun3 and keeps it compiled). The
//! operations `_fn.*` are the template's (templates/casadi-mx/functions.jinja):
//! on Python floats they compute with numpy's IEEE semantics (NaN, not an
//! exception), so a value known at generation stays a Python float and a
//! `for` range of such values is a Python range.
//!
//! Invariant: a body the target cannot express is refused, never printed
//! as a guess: an external function (none is implemented in Python) is
//! refused by [`crate::function::check`] with [`PY_EXTERNALS`].

use crate::function::FunctionBody;
use causa_ir::solve::{BinaryOp, CmpOp, FnExpr, FnStmt, UnaryOp};
use std::collections::{BTreeSet, HashMap, HashSet};

/// The external functions the Python dialects implement: none (the random
/// generators' 64-bit integer arithmetic and kiss_fft's sums are not
/// expressions of CasADi, SymPy or jnp values).
pub const PY_EXTERNALS: &[&str] = &[];

/// A Python target's backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flavor {
    Casadi,
    Sympy,
    Jax,
}

impl Flavor {
    /// The flavor of a target's `function_dialect` option.
    pub fn of_dialect(dialect: Option<&str>) -> Option<Flavor> {
        match dialect {
            Some("casadi") => Some(Flavor::Casadi),
            Some("sympy") => Some(Flavor::Sympy),
            Some("jax") => Some(Flavor::Jax),
            _ => None,
        }
    }

    /// Whether the backend loops a run-time number of times.
    fn loops(self) -> bool {
        self == Flavor::Jax
    }
}

/// Why `flavor` cannot express the control flow of a body of `n_inputs`
/// inputs: a `while` loop, or a `for` loop whose range is known only
/// during simulation (CasADi and SymPy graphs are loop-free). `None` when
/// it can.
pub fn refusal(body: &[FnStmt], n_inputs: u32, n_vars: u32, flavor: Flavor) -> Option<String> {
    if flavor.loops() {
        return None;
    }
    let ranges = known_ranges(body, n_inputs, n_vars);
    let mut why = None;
    visit(body, &mut |s| {
        if why.is_some() {
            return;
        }
        match s {
            FnStmt::While { body, .. } if !once(body) => {
                why = Some("a `while` loop".to_owned());
            }
            FnStmt::For { .. } if !ranges.contains(&(s as *const FnStmt)) => {
                why = Some("a `for` loop over a range known only during simulation".to_owned());
            }
            _ => {}
        }
    });
    why
}

fn visit(body: &[FnStmt], f: &mut dyn FnMut(&FnStmt)) {
    for s in body {
        f(s);
        match s {
            FnStmt::If {
                branches,
                else_body,
            } => {
                for (_, b) in branches {
                    visit(b, f);
                }
                visit(else_body, f);
            }
            FnStmt::While { body, .. } | FnStmt::For { body, .. } => visit(body, f),
            _ => {}
        }
    }
}

/// The `for` statements (by address) whose range the printed Python
/// computes as Python floats: its start, step and stop read only
/// constants and variables every assignment of which is such a value
/// under such guards (flow-insensitive, to a fixpoint). The inputs are
/// not known; a variable not yet assigned is NaN, known; a callee's result
/// is not (a CasADi call node).
pub fn known_ranges(body: &[FnStmt], n_inputs: u32, n_vars: u32) -> HashSet<*const FnStmt> {
    let mut k = Known {
        known: (0..n_vars).map(|v| v >= n_inputs).collect(),
        ranges: HashSet::new(),
    };
    loop {
        let before = k.known.clone();
        k.ranges.clear();
        k.block(body, true);
        if k.known == before {
            return k.ranges;
        }
    }
}

struct Known {
    known: Vec<bool>,
    ranges: HashSet<*const FnStmt>,
}

impl Known {
    fn unknown(&mut self, v: u32) {
        if let Some(x) = self.known.get_mut(v as usize) {
            *x = false;
        }
    }

    fn expr(&self, e: &FnExpr) -> bool {
        match e {
            FnExpr::Const(_) => true,
            FnExpr::Var(k) => self.known.get(*k as usize).copied().unwrap_or(false),
            FnExpr::Unary(_, a) | FnExpr::PowI(a, _) => self.expr(a),
            FnExpr::Binary(_, a, b) | FnExpr::Compare(_, a, b) => self.expr(a) && self.expr(b),
            FnExpr::Select(c, a, b) => self.expr(c) && self.expr(a) && self.expr(b),
            FnExpr::Call { .. } => false,
            FnExpr::Index { index, items } => {
                self.expr(index) && items.iter().all(|x| self.expr(x))
            }
        }
    }

    /// Walks `body` under a guard known (`g`) or not; returns whether a
    /// `return` (first) or a `break` (second) may run under a guard not
    /// known, after which the guard is not known.
    fn block(&mut self, body: &[FnStmt], mut g: bool) -> (bool, bool) {
        let (mut ret, mut brk) = (false, false);
        for s in body {
            match s {
                FnStmt::Assign { var, value } => {
                    if !(g && self.expr(value)) {
                        self.unknown(*var);
                    }
                }
                FnStmt::AssignIndex { index, vars, value } => {
                    if !(g && self.expr(index) && self.expr(value)) {
                        vars.iter().for_each(|v| self.unknown(*v));
                    }
                }
                FnStmt::If {
                    branches,
                    else_body,
                } => {
                    let mut gb = g;
                    for (c, b) in branches {
                        gb = gb && self.expr(c);
                        let (r, k) = self.block(b, gb);
                        ret |= r;
                        brk |= k;
                    }
                    let (r, k) = self.block(else_body, gb);
                    ret |= r;
                    brk |= k;
                }
                FnStmt::While { condition, body } if once(body) => {
                    let (r, _) = self.block(body, g && self.expr(condition));
                    ret |= r;
                }
                FnStmt::While { body, .. } => {
                    // The variables it assigns are carried by a
                    // while_loop: traced values.
                    self.block(body, false);
                    ret |= contains_return(body);
                }
                FnStmt::For {
                    var,
                    start,
                    step,
                    stop,
                    body,
                } => {
                    let known = self.expr(start) && self.expr(step) && self.expr(stop);
                    if known {
                        self.ranges.insert(s as *const FnStmt);
                        let (r, k) = self.block(body, g);
                        // A later iteration runs under the guard an exit
                        // of an earlier one leaves.
                        if r || k {
                            self.block(body, false);
                        }
                        ret |= r;
                    } else {
                        self.unknown(*var);
                        self.block(body, false);
                        ret |= contains_return(body);
                    }
                }
                FnStmt::Break => brk |= !g,
                FnStmt::Return => ret |= !g,
                FnStmt::Assert { .. } => {}
                FnStmt::External { args, result, .. } => {
                    for a in args {
                        if let causa_ir::solve::FnExtArg::Out { vars, .. } = a {
                            vars.iter().for_each(|v| self.unknown(*v));
                        }
                    }
                    if let Some(r) = result {
                        self.unknown(*r);
                    }
                }
            }
            if ret || brk {
                g = false;
            }
        }
        (ret, brk)
    }
}

/// Whether a `while` body ends in a `break` or a `return` of its own: it
/// runs at most once (causa-dae lowers a `for` loop it unrolls, whose body
/// breaks, to `while true loop …; break; end while`), an `if` that the
/// body's `break`s leave.
fn once(body: &[FnStmt]) -> bool {
    matches!(body.last(), Some(FnStmt::Break | FnStmt::Return))
}

fn contains_return(body: &[FnStmt]) -> bool {
    let mut found = false;
    visit(body, &mut |s| found |= matches!(s, FnStmt::Return));
    found
}

/// Whether `body` (a loop's) may leave its iteration: a `return`
/// anywhere, or a `break` not inside an inner loop.
fn exits_loop(body: &[FnStmt]) -> bool {
    contains_return(body) || breaks(body)
}

/// A `break` of the enclosing loop (not inside an inner loop).
fn breaks(body: &[FnStmt]) -> bool {
    body.iter().any(|s| match s {
        FnStmt::Break => true,
        FnStmt::If {
            branches,
            else_body,
        } => branches.iter().any(|(_, b)| breaks(b)) || breaks(else_body),
        _ => false,
    })
}

/// The variables `body` assigns (loop variables included).
fn assigned(body: &[FnStmt]) -> BTreeSet<u32> {
    let mut out = BTreeSet::new();
    visit(body, &mut |s| match s {
        FnStmt::Assign { var, .. } | FnStmt::For { var, .. } => {
            out.insert(*var);
        }
        FnStmt::AssignIndex { vars, .. } => out.extend(vars.iter().copied()),
        FnStmt::External { args, result, .. } => {
            for a in args {
                if let causa_ir::solve::FnExtArg::Out { vars, .. } = a {
                    out.extend(vars.iter().copied());
                }
            }
            out.extend(*result);
        }
        _ => {}
    });
    out
}

/// The body as Python statements (indented one level) of a function of
/// the arguments `*a` that returns the list of its outputs (see the
/// module's documentation).
///
/// `v` holds the variables, then the flags `return` (`v[R]`, R =
/// `n_vars`) and failed (`v[R + 1]`), then one `break` flag per loop. An
/// `if` runs each branch on a copy of `v` from the guard true (`None`),
/// and merges the copies after it (`_fn.merge`: a select per slot some
/// branch changed, by identity): a variable a branch assigns many times is
/// selected once, so a SymPy tree does not double per assignment.
pub fn python(body: &FunctionBody, flavor: Flavor) -> Result<String, String> {
    if let Some(why) = refusal(&body.body, body.n_inputs, body.n_vars, flavor) {
        return Err(format!("the function `{}` ({why})", body.name));
    }
    let ranges = known_ranges(&body.body, body.n_inputs, body.n_vars);
    let mut p = Py {
        out: String::new(),
        depth: 1,
        callees: &body.callees,
        ranges: &ranges,
        flavor,
        next: 0,
        guard: None,
        loops: Vec::new(),
        outputs: &body.outputs,
        r: body.n_vars as usize,
        flags: 0,
        nest: 0,
    };
    if !p.stmts(&body.body)? {
        p.line(&p.ret_line());
    }
    let head = format!(
        "    v = list(a) + [_fn.nan] * {} + [False] * {}\n    _it = 0\n",
        body.n_vars.saturating_sub(body.n_inputs),
        2 + p.flags
    );
    Ok(head + &p.out)
}

struct Py<'a> {
    out: String,
    depth: usize,
    callees: &'a HashMap<String, usize>,
    ranges: &'a HashSet<*const FnStmt>,
    flavor: Flavor,
    next: usize,
    /// The guard of the statement being printed within its block (`None`:
    /// true).
    guard: Option<String>,
    /// The slot of the `break` flag of each enclosing loop, innermost last.
    loops: Vec<usize>,
    outputs: &'a [u32],
    /// The slot of the `return` flag (the failed flag is the next).
    r: usize,
    /// The loops' `break` flags so far.
    flags: usize,
    /// The enclosing branches and loops.
    nest: usize,
}

/// `a and b` of guards (`None` true).
fn gand(a: &Option<String>, b: &str) -> String {
    match a {
        None => b.to_owned(),
        Some(a) => format!("_fn.gand({a}, {b})"),
    }
}

impl Py<'_> {
    fn line(&mut self, s: &str) {
        for _ in 0..self.depth {
            self.out.push_str("    ");
        }
        self.out.push_str(s);
        self.out.push('\n');
    }

    fn fresh(&mut self) -> usize {
        self.next += 1;
        self.next
    }

    fn ret(&self) -> String {
        format!("v[{}]", self.r)
    }

    fn bad(&self) -> String {
        format!("v[{}]", self.r + 1)
    }

    /// A new loop's `break` flag slot.
    fn flag(&mut self) -> usize {
        self.flags += 1;
        self.r + 1 + self.flags
    }

    fn ret_line(&self) -> String {
        let outs: Vec<String> = self.outputs.iter().map(|o| format!("v[{o}]")).collect();
        format!("return _fn.out({}, [{}])", self.bad(), outs.join(", "))
    }

    /// The failed flag set where the guard and each failure hold.
    fn fail(&mut self, fails: &[String]) {
        let bad = self.bad();
        for f in fails {
            let c = gand(&self.guard, f);
            self.line(&format!("{bad} = _fn.gor({bad}, {c})"));
        }
    }

    fn assign(&mut self, target: &str, value: &str) {
        match &self.guard {
            None => self.line(&format!("{target} = {value}")),
            Some(g) => {
                let g = g.clone();
                self.line(&format!("{target} = _fn.sel({g}, {value}, {target})"));
            }
        }
    }

    /// The guard refreshed after a statement that may return (`ret`) or
    /// break the innermost loop (`brk`).
    fn refresh(&mut self, ret: bool, brk: bool) {
        let mut alive = Vec::new();
        if ret {
            alive.push(format!("_fn.gnot({})", self.ret()));
        }
        if brk && let Some(l) = self.loops.last() {
            alive.push(format!("_fn.gnot(v[{l}])"));
        }
        if alive.is_empty() {
            return;
        }
        let mut g = self.guard.clone();
        for a in alive {
            g = Some(gand(&g, &a));
        }
        let n = self.fresh();
        let name = format!("_g{n}");
        self.line(&format!("{name} = {}", g.unwrap_or_default()));
        self.guard = Some(name);
    }

    /// Prints `body`. Returns whether the block returned unconditionally
    /// at the top level (the rest is not printed).
    fn stmts(&mut self, body: &[FnStmt]) -> Result<bool, String> {
        for s in body {
            match s {
                FnStmt::Assign { var, value } => {
                    let mut fails = Vec::new();
                    let v = self.expr(value, &[], &mut fails)?;
                    self.fail(&fails);
                    self.assign(&format!("v[{var}]"), &v);
                }
                FnStmt::AssignIndex { index, vars, value } => {
                    let mut fails = Vec::new();
                    let i = self.expr(index, &[], &mut fails)?;
                    let x = self.expr(value, &[], &mut fails)?;
                    fails.push(format!("_fn.oob({i}, {})", vars.len()));
                    self.fail(&fails);
                    let n = self.fresh();
                    self.line(&format!("_i{n} = {i}"));
                    self.line(&format!("_x{n} = {x}"));
                    let cur = self.guard.clone();
                    for (k, t) in vars.iter().enumerate() {
                        self.guard =
                            Some(gand(&cur, &format!("_fn.truth(_fn.eq(_i{n}, {}))", k + 1)));
                        self.assign(&format!("v[{t}]"), &format!("_x{n}"));
                    }
                    self.guard = cur;
                }
                FnStmt::If {
                    branches,
                    else_body,
                } => {
                    if self.if_(branches, else_body, None)? {
                        return Ok(true);
                    }
                }
                FnStmt::While { condition, body } if once(body) => {
                    let l = self.flag();
                    self.line(&format!("v[{l}] = False"));
                    self.loops.push(l);
                    let r = self.if_(&[(condition.clone(), body.clone())], &[], Some(l));
                    self.loops.pop();
                    r?;
                    self.refresh(contains_return(body), false);
                }
                FnStmt::While { condition, body } => {
                    if !self.flavor.loops() {
                        return Err("a `while` loop".into());
                    }
                    self.while_(condition, body, None)?;
                }
                FnStmt::For {
                    var,
                    start,
                    step,
                    stop,
                    body,
                } => {
                    if self.ranges.contains(&(s as *const FnStmt)) {
                        self.unrolled(*var, start, step, stop, body)?;
                    } else if self.flavor.loops() {
                        self.run_time_for(*var, start, step, stop, body)?;
                    } else {
                        return Err("a `for` loop over a range known only during simulation".into());
                    }
                }
                FnStmt::Break => {
                    let Some(l) = self.loops.last().copied() else {
                        return Err("a `break` outside a loop".into());
                    };
                    let g = self.guard.clone().unwrap_or_else(|| "True".into());
                    self.line(&format!("v[{l}] = _fn.gor(v[{l}], {g})"));
                    return Ok(false);
                }
                FnStmt::Return => {
                    if self.guard.is_none() && self.nest == 0 {
                        self.line(&self.ret_line());
                        return Ok(true);
                    }
                    let g = self.guard.clone().unwrap_or_else(|| "True".into());
                    let r = self.ret();
                    self.line(&format!("{r} = _fn.gor({r}, {g})"));
                    return Ok(false);
                }
                FnStmt::Assert { condition, .. } => {
                    let mut fails = Vec::new();
                    let c = self.expr(condition, &[], &mut fails)?;
                    fails.push(format!("_fn.gnot(_fn.truth({c}))"));
                    self.fail(&fails);
                }
                FnStmt::External { function, .. } => {
                    return Err(format!("the external function `{function}`"));
                }
            }
        }
        Ok(false)
    }

    /// An `if` (or, with `once`, a `while` loop whose body runs at most
    /// once, [`once`], its `break` flag that slot): each branch on its
    /// copy of `v` from the guard true, the copies merged under the
    /// branches' conditions and the guard.
    fn if_(
        &mut self,
        branches: &[(FnExpr, Vec<FnStmt>)],
        else_body: &[FnStmt],
        once: Option<usize>,
    ) -> Result<bool, String> {
        let cur = self.guard.clone();
        if branches.is_empty() {
            // The else body alone runs under the guard itself.
            let done = self.stmts(else_body)?;
            if !done {
                self.guard = cur;
                self.refresh(contains_return(else_body), breaks(else_body));
            }
            return Ok(done);
        }
        let n = self.fresh();
        // The slots before (a guard not true keeps them).
        if cur.is_some() {
            self.line(&format!("_e{n} = list(v)"));
        }
        let mut conds = Vec::new();
        let mut envs = Vec::new();
        let mut rest: Option<String> = None;
        let (mut ret, mut brk) = (false, false);
        for (k, (c, b)) in branches.iter().enumerate() {
            // A condition is evaluated where no earlier one held.
            let mut fails = Vec::new();
            let cs = self.expr(c, &[], &mut fails)?;
            self.guard = match (&cur, &rest) {
                (Some(g), Some(r)) => Some(format!("_fn.gand({g}, {r})")),
                (g, r) => g.clone().or_else(|| r.clone()),
            };
            self.fail(&fails);
            let t = format!("_t{n}_{k}");
            self.line(&format!("{t} = _fn.truth({cs})"));
            conds.push(gand(&cur, &t));
            rest = Some(gand(&rest, &format!("_fn.gnot({t})")));
            self.line(&format!("_s{n} = v"));
            self.line("v = list(v)");
            self.guard = None;
            self.nest += 1;
            let r = self.stmts(b);
            self.nest -= 1;
            r?;
            self.line(&format!("_e{n}_{k} = v"));
            self.line(&format!("v = _s{n}"));
            envs.push(format!("_e{n}_{k}"));
            ret |= contains_return(b);
            brk |= breaks(b);
        }
        let default = if cur.is_some() {
            // The else body on its own copy, chosen under the guard.
            self.line(&format!("_s{n} = v"));
            self.line("v = list(v)");
            self.guard = None;
            self.nest += 1;
            let r = self.stmts(else_body);
            self.nest -= 1;
            r?;
            self.line(&format!("_e{n}_e = v"));
            conds.push(cur.clone().unwrap_or_default());
            envs.push(format!("_e{n}_e"));
            format!("_e{n}")
        } else {
            self.guard = None;
            self.nest += 1;
            let r = self.stmts(else_body);
            self.nest -= 1;
            r?;
            "v".to_owned()
        };
        ret |= contains_return(else_body);
        brk |= breaks(else_body);
        self.line(&format!(
            "v = _fn.merge([{}], [{}], {default}, {})",
            conds.join(", "),
            envs.join(", "),
            self.r
        ));
        self.guard = cur;
        if once.is_none() {
            self.refresh(ret, brk && !self.loops.is_empty());
        }
        Ok(false)
    }

    /// A `for` range's start, step and stop, their failures (an index out
    /// of range in them) set first.
    fn range(
        &mut self,
        start: &FnExpr,
        step: &FnExpr,
        stop: &FnExpr,
    ) -> Result<(String, String, String), String> {
        let mut fails = Vec::new();
        let a = self.expr(start, &[], &mut fails)?;
        let s = self.expr(step, &[], &mut fails)?;
        let z = self.expr(stop, &[], &mut fails)?;
        self.fail(&fails);
        Ok((a, s, z))
    }

    /// A `for` over a range known at generation: a Python loop over its
    /// values (`_fn.range`: None for a range fninterp refuses).
    fn unrolled(
        &mut self,
        var: u32,
        start: &FnExpr,
        step: &FnExpr,
        stop: &FnExpr,
        body: &[FnStmt],
    ) -> Result<(), String> {
        let (a, s, z) = self.range(start, step, stop)?;
        let n = self.fresh();
        self.line(&format!("_r{n} = _fn.range({a}, {s}, {z})"));
        self.line(&format!("if _r{n} is None:"));
        self.depth += 1;
        let g = self.guard.clone().unwrap_or_else(|| "True".into());
        let bad = self.bad();
        self.line(&format!("{bad} = _fn.gor({bad}, {g})"));
        self.line(&format!("_r{n} = ()"));
        self.depth -= 1;
        let exits = exits_loop(body);
        let l = self.flag();
        self.line(&format!("v[{l}] = False"));
        self.line(&format!("for _i{n} in _r{n}:"));
        self.depth += 1;
        // The loop variable is the loop's own (MLS 11.2.2.1): not read
        // after it, so set whatever the guard.
        self.line(&format!("v[{var}] = _i{n}"));
        let cur = self.guard.clone();
        self.loops.push(l);
        if exits {
            let g = gand(
                &Some(gand(&cur, &format!("_fn.gnot(v[{l}])"))),
                &format!("_fn.gnot({})", self.ret()),
            );
            let m = self.fresh();
            self.line(&format!("_g{m} = {g}"));
            self.guard = Some(format!("_g{m}"));
        }
        self.nest += 1;
        let r = self.stmts(body);
        self.nest -= 1;
        self.loops.pop();
        self.guard = cur;
        self.depth -= 1;
        r?;
        self.refresh(contains_return(body), false);
        Ok(())
    }

    /// A `while` loop (jax): `lax.while_loop` over the slots the body
    /// assigns, the flags and the iteration count `_it`; `counter` is a
    /// run-time `for`'s (its id, variable, start and step: `_j<id>` <
    /// `_n<id>`, carried).
    fn while_(
        &mut self,
        condition: &FnExpr,
        body: &[FnStmt],
        counter: Option<(usize, u32, String, String)>,
    ) -> Result<(), String> {
        let l = self.flag();
        self.line(&format!("v[{l}] = False"));
        let n = self.fresh();
        // The body's own flags (its inner loops') are allocated as it is
        // printed: print it first, then the carry.
        let saved = std::mem::take(&mut self.out);
        let depth = self.depth;
        self.depth += 1;
        let cur = self.guard.clone();
        self.guard = None;
        let mut cfails = Vec::new();
        let cond = self.expr(condition, &[], &mut cfails)?;
        self.fail(&cfails);
        self.line("_it = _it + 1");
        if let Some((c, var, a, s)) = &counter {
            self.line(&format!("v[{var}] = {a} + _j{c} * {s}"));
            self.line(&format!("_j{c} = _j{c} + 1.0"));
        }
        let flags_before = self.flags;
        self.loops.push(l);
        self.nest += 1;
        let r = self.stmts(body);
        self.nest -= 1;
        self.loops.pop();
        self.guard = cur.clone();
        self.depth = depth;
        let body_text = std::mem::replace(&mut self.out, saved);
        r?;
        let mut slots: BTreeSet<usize> = assigned(body).into_iter().map(|k| k as usize).collect();
        if let Some((_, var, _, _)) = &counter {
            slots.insert(*var as usize);
        }
        slots.extend([self.r, self.r + 1, l]);
        slots.extend((flags_before + 1..=self.flags).map(|f| self.r + 1 + f));
        let mut carry: Vec<String> = slots.iter().map(|k| format!("v[{k}]")).collect();
        carry.push("_it".into());
        if let Some((c, ..)) = &counter {
            carry.push(format!("_j{c}"));
        }
        let carry = format!("({},)", carry.join(", "));
        let alive = format!("_fn.alive({}, v[{l}], _it)", self.ret());
        self.line(&format!("def _wc{n}(_k, v=v):"));
        self.depth += 1;
        self.line("v = list(v)");
        self.line(&format!("{carry} = _k"));
        let test = match &counter {
            Some((c, ..)) => format!("_fn.truth(_fn.lt(_j{c}, _n{c}))"),
            None => format!("_fn.truth({cond})"),
        };
        self.line(&format!(
            "return {}",
            gand(&Some(gand(&cur, &alive)), &test)
        ));
        self.depth -= 1;
        self.line(&format!("def _wb{n}(_k, v=v):"));
        self.depth += 1;
        self.line("v = list(v)");
        self.line(&format!("{carry} = _k"));
        self.out.push_str(&body_text);
        self.line(&format!("return {carry}"));
        self.depth -= 1;
        self.line(&format!(
            "{carry} = _fn.while_loop(_wc{n}, _wb{n}, {carry})"
        ));
        // The condition's failures where it was evaluated last, and the
        // iteration budget (fninterp's MAX_ITERATIONS).
        let ended = gand(&cur, &format!("_fn.gnot(v[{l}])"));
        let bad = self.bad();
        for f in &cfails {
            self.line(&format!("{bad} = _fn.gor({bad}, _fn.gand({ended}, {f}))"));
        }
        self.line(&format!(
            "{bad} = _fn.gor({bad}, {})",
            gand(&cur, "_fn.exhausted(_it)")
        ));
        self.refresh(contains_return(body), false);
        Ok(())
    }

    /// A `for` over a range known only during simulation (jax): the
    /// range's count as fninterp takes it, then a while_loop.
    fn run_time_for(
        &mut self,
        var: u32,
        start: &FnExpr,
        step: &FnExpr,
        stop: &FnExpr,
        body: &[FnStmt],
    ) -> Result<(), String> {
        let (a, s, z) = self.range(start, step, stop)?;
        let c = self.fresh();
        self.line(&format!("_a{c}, _s{c}, _z{c} = {a}, {s}, {z}"));
        self.line(&format!("_n{c} = _fn.count(_a{c}, _s{c}, _z{c})"));
        let g = gand(
            &self.guard,
            &format!("_fn.gnot(_fn.range_ok(_a{c}, _s{c}, _z{c}))"),
        );
        let bad = self.bad();
        self.line(&format!("{bad} = _fn.gor({bad}, {g})"));
        self.line(&format!("_j{c} = 0.0"));
        self.while_(
            &FnExpr::Const(1.0),
            body,
            Some((c, var, format!("_a{c}"), format!("_s{c}"))),
        )
    }

    /// An expression; `path` the conditions of the selects it is in, and
    /// `fails` gets the failures (an index out of range) under them.
    fn expr(&self, e: &FnExpr, path: &[String], fails: &mut Vec<String>) -> Result<String, String> {
        Ok(match e {
            FnExpr::Const(v) => number(*v),
            FnExpr::Var(k) => format!("v[{k}]"),
            FnExpr::Unary(op, a) => {
                let a = self.expr(a, path, fails)?;
                match op {
                    UnaryOp::Neg => format!("(-{a})"),
                    UnaryOp::Not => format!("_fn.not_({a})"),
                    UnaryOp::Abs => format!("_fn.abs({a})"),
                    _ => format!("_fn.{}({a})", op.name()),
                }
            }
            FnExpr::Binary(op, a, b) => {
                let (a, b) = (self.expr(a, path, fails)?, self.expr(b, path, fails)?);
                match op {
                    BinaryOp::Add => format!("({a} + {b})"),
                    BinaryOp::Sub => format!("({a} - {b})"),
                    BinaryOp::Mul => format!("({a} * {b})"),
                    BinaryOp::Div => format!("_fn.div({a}, {b})"),
                    BinaryOp::Pow => format!("_fn.pow({a}, {b})"),
                    BinaryOp::Atan2 => format!("_fn.atan2({a}, {b})"),
                    BinaryOp::Min => format!("_fn.min({a}, {b})"),
                    BinaryOp::Max => format!("_fn.max({a}, {b})"),
                    BinaryOp::DivTrunc => format!("_fn.divtrunc({a}, {b})"),
                    BinaryOp::Mod => format!("_fn.mod({a}, {b})"),
                    BinaryOp::Rem => format!("_fn.rem({a}, {b})"),
                    BinaryOp::And => format!("_fn.and_({a}, {b})"),
                    BinaryOp::Or => format!("_fn.or_({a}, {b})"),
                }
            }
            FnExpr::PowI(a, n) => format!("_fn.powi({}, {n})", self.expr(a, path, fails)?),
            FnExpr::Compare(op, a, b) => {
                let (a, b) = (self.expr(a, path, fails)?, self.expr(b, path, fails)?);
                let f = match op {
                    CmpOp::Lt => "lt",
                    CmpOp::Le => "le",
                    CmpOp::Gt => "gt",
                    CmpOp::Ge => "ge",
                    CmpOp::Eq => "eq",
                    CmpOp::Ne => "ne",
                };
                format!("_fn.{f}({a}, {b})")
            }
            FnExpr::Select(c, a, b) => {
                let c = self.expr(c, path, fails)?;
                let t = format!("_fn.truth({c})");
                let mut pa = path.to_vec();
                pa.push(t.clone());
                let a = self.expr(a, &pa, fails)?;
                let mut pb = path.to_vec();
                pb.push(format!("_fn.gnot({t})"));
                let b = self.expr(b, &pb, fails)?;
                format!("_fn.sel({t}, {a}, {b})")
            }
            FnExpr::Call { function, args } => {
                let Some((g, k)) = causa_ir::solve::split_callable(function) else {
                    return Err(format!("the function `{function}`"));
                };
                let Some(j) = self.callees.get(g) else {
                    return Err(format!("the function `{function}`"));
                };
                let args = args
                    .iter()
                    .map(|a| self.expr(a, path, fails))
                    .collect::<Result<Vec<_>, _>>()?;
                format!("_f{j}({})[{k}]", args.join(", "))
            }
            FnExpr::Index { index, items } => {
                let i = self.expr(index, path, fails)?;
                let items = items
                    .iter()
                    .map(|a| self.expr(a, path, fails))
                    .collect::<Result<Vec<_>, _>>()?;
                let mut f = format!("_fn.oob({i}, {})", items.len());
                for c in path.iter().rev() {
                    f = format!("_fn.gand({c}, {f})");
                }
                fails.push(f);
                format!("_fn.index({i}, [{}])", items.join(", "))
            }
        })
    }
}

/// A Python float literal (NaN and the infinities as `_fn`'s).
fn number(v: f64) -> String {
    crate::function::float_literal(v, ["_fn.nan", "_fn.inf", "(-_fn.inf)"])
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    fn fb(body: Vec<FnStmt>, n_inputs: u32, n_vars: u32, outputs: Vec<u32>) -> FunctionBody {
        FunctionBody {
            name: "F".into(),
            n_inputs,
            n_vars,
            outputs,
            body: Arc::new(body),
            callees: Arc::new(HashMap::new()),
        }
    }

    fn cmp(op: CmpOp, a: FnExpr, b: FnExpr) -> FnExpr {
        FnExpr::Compare(op, Box::new(a), Box::new(b))
    }

    #[test]
    fn branches_and_returns_are_if_converted() {
        // if v0 > 0 then v1 := 1; return; end if; v1 := 2
        let body = vec![
            FnStmt::If {
                branches: vec![(
                    cmp(CmpOp::Gt, FnExpr::Var(0), FnExpr::Const(0.0)),
                    vec![
                        FnStmt::Assign {
                            var: 1,
                            value: FnExpr::Const(1.0),
                        },
                        FnStmt::Return,
                    ],
                )],
                else_body: vec![],
            },
            FnStmt::Assign {
                var: 1,
                value: FnExpr::Const(2.0),
            },
        ];
        let py = python(&fb(body, 1, 2, vec![1]), Flavor::Casadi).unwrap();
        assert_eq!(
            py,
            "    v = list(a) + [_fn.nan] * 1 + [False] * 2\n\
             \x20   _it = 0\n\
             \x20   _t1_0 = _fn.truth(_fn.gt(v[0], 0.0))\n\
             \x20   _s1 = v\n\
             \x20   v = list(v)\n\
             \x20   v[1] = 1.0\n\
             \x20   v[2] = _fn.gor(v[2], True)\n\
             \x20   _e1_0 = v\n\
             \x20   v = _s1\n\
             \x20   v = _fn.merge([_t1_0], [_e1_0], v, 2)\n\
             \x20   _g2 = _fn.gnot(v[2])\n\
             \x20   v[1] = _fn.sel(_g2, 2.0, v[1])\n\
             \x20   return _fn.out(v[3], [v[1]])\n"
        );
    }

    #[test]
    fn loops_known_at_generation_unroll_and_others_are_refused_but_by_jax() {
        // for v1 in 1:3 loop v2 := v2 + v1; end for; for v3 in 1:v0 ...
        let sum = |var| FnStmt::Assign {
            var: 2,
            value: FnExpr::Binary(
                BinaryOp::Add,
                Box::new(FnExpr::Var(2)),
                Box::new(FnExpr::Var(var)),
            ),
        };
        let known = FnStmt::For {
            var: 1,
            start: FnExpr::Const(1.0),
            step: FnExpr::Const(1.0),
            stop: FnExpr::Const(3.0),
            body: vec![sum(1)],
        };
        let body = vec![known.clone()];
        assert_eq!(refusal(&body, 1, 4, Flavor::Sympy), None);
        let py = python(&fb(body, 1, 4, vec![2]), Flavor::Sympy).unwrap();
        assert!(py.contains("    _r1 = _fn.range(1.0, 1.0, 3.0)\n"), "{py}");
        assert!(
            py.contains("    for _i1 in _r1:\n        v[1] = _i1\n        v[2] = (v[2] + v[1])\n"),
            "{py}"
        );
        let run_time = vec![FnStmt::For {
            var: 3,
            start: FnExpr::Const(1.0),
            step: FnExpr::Const(1.0),
            stop: FnExpr::Var(0),
            body: vec![sum(3)],
        }];
        assert!(
            refusal(&run_time, 1, 4, Flavor::Casadi)
                .unwrap()
                .contains("range known only during simulation")
        );
        let py = python(&fb(run_time, 1, 4, vec![2]), Flavor::Jax).unwrap();
        assert!(py.contains("_fn.while_loop(_wc2, _wb2, "), "{py}");
        // A range read from a variable assigned a constant is known; one
        // assigned under a run-time condition is not.
        let via = |guarded: bool| {
            let set = FnStmt::Assign {
                var: 3,
                value: FnExpr::Const(4.0),
            };
            let set = if guarded {
                FnStmt::If {
                    branches: vec![(FnExpr::Var(0), vec![set])],
                    else_body: vec![],
                }
            } else {
                set
            };
            vec![
                set,
                FnStmt::For {
                    var: 1,
                    start: FnExpr::Const(1.0),
                    step: FnExpr::Const(1.0),
                    stop: FnExpr::Var(3),
                    body: vec![sum(1)],
                },
            ]
        };
        assert_eq!(refusal(&via(false), 1, 4, Flavor::Casadi), None);
        assert!(refusal(&via(true), 1, 4, Flavor::Casadi).is_some());
        let w = vec![FnStmt::While {
            condition: FnExpr::Var(0),
            body: vec![],
        }];
        assert_eq!(refusal(&w, 1, 1, Flavor::Casadi).unwrap(), "a `while` loop");
    }
}
