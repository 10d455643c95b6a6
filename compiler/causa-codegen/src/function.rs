//! Compiled Modelica functions (`dae::Dae::functions`, MLS 12.4) in the
//! template context (1.7): a function whose control flow depends on values
//! known only during simulation is kept by the DAE as an imperative body
//! over scalar variables ([`solve::Function`]: `for`, `while`, `if`,
//! `break`, `return`, `assert`, indexing by run-time integers; arrays
//! row-major and records field by field). The `js` dialect prints the body
//! as a JavaScript function with the semantics of causa-sim's
//! `fninterp.rs`, which runs it natively: Booleans are `0`/`1`, a value is
//! true when it is not 0, `for` takes one iteration more than
//! `floor((stop - start) / step + 1e-10)`, a failure (an `assert`, an index
//! out of range, more than 10⁷ loop iterations) makes the call's outputs
//! NaN.
//!
//! Invariant: a body this printer cannot run faithfully (a call of an
//! external function, an impure function) is refused when the context is
//! built ([`check`]), never printed as a guess.

use causa_ir::solve::{self, BinaryOp, CmpOp, FnExpr, FnStmt, UnaryOp};
use serde::Serialize;
use std::collections::HashMap;
use std::fmt::Write;

/// A compiled function of the context (1.7).
#[derive(Clone, Debug, Serialize)]
pub struct FunctionInfo {
    pub index: usize,
    /// The specialisation's name (the Modelica name, `#n` for others).
    pub name: String,
    pub n_inputs: u32,
    pub n_vars: u32,
    /// The variable of each scalar output, in order.
    pub outputs: Vec<u32>,
    /// The body, printed by the `js` filter as JavaScript statements over
    /// `v` (the variables, inputs first) that `return _out()` where the
    /// body returns; `_out`, `_powi`, `_pos`, `_loop` and the other callees
    /// `_f<k>` are the template's.
    pub body: FunctionBody,
    pub span: Option<crate::context::SpanInfo>,
}

/// A compiled function's body as the templates see it.
#[derive(Clone, Debug)]
pub struct FunctionBody {
    pub name: String,
    pub n_inputs: u32,
    pub n_vars: u32,
    /// The variable of each scalar output, in order.
    pub outputs: Vec<u32>,
    pub body: std::sync::Arc<Vec<FnStmt>>,
    /// The index in the context's `functions` of each callee by name.
    pub callees: std::sync::Arc<HashMap<String, usize>>,
}

impl Serialize for FunctionBody {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if minijinja::value::serializing_for_value() {
            minijinja::Value::from_object(self.clone()).serialize(s)
        } else {
            s.serialize_str(&self.name)
        }
    }
}

impl minijinja::value::Object for FunctionBody {
    fn render(self: &std::sync::Arc<Self>, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "<the body of `{}`>", self.name)
    }
}

/// The external (C) functions the module's runtime implements (its
/// `_ext` table, templates/js), with causa-extfun's semantics: the
/// random number generators of `Modelica.Math.Random` (bit-identical
/// 64-bit words) and the real DFT of `Modelica.Math.FastFourierTransform`
/// (the same sums in the same order). They are pure; the impure ones
/// (`impureRandom`, `automaticGlobalSeed`, which reads the clock) and
/// those that read or write files stay refused.
pub const JS_EXTERNALS: &[&str] = &[
    "ModelicaRandom_xorshift64star",
    "ModelicaRandom_xorshift128plus",
    "ModelicaRandom_xorshift1024star",
    "ModelicaRandom_convertRealToIntegers",
    "ModelicaFFT_kiss_fftr",
    "ModelicaRandom_setInternalState_xorshift1024star",
];

/// The external functions the C runtime implements
/// (templates/embedded-c/functions.jinja `causa_ext_<name>`): those of
/// [`JS_EXTERNALS`], with causa-extfun's semantics.
pub const C_EXTERNALS: &[&str] = JS_EXTERNALS;

/// The external functions the Modelica targets print as Modelica
/// functions with an external clause (MLS 12.9), which causa runs
/// (causa-extfun): those of [`JS_EXTERNALS`].
pub const MODELICA_EXTERNALS: &[&str] = JS_EXTERNALS;

/// The effects of [`JS_EXTERNALS`] a compiled function may have: storing
/// the impure generator's state (`initializeImpureRandom`). It is
/// idempotent, the state set from the arguments alone, so the module may
/// run such a call more than once or keep its outputs (`_fnLast`) as it
/// does a pure function's. `impureRandom`, which draws a new number at
/// each call, is not among them: the module's event iteration runs a
/// firing `when` branch's actions again until the discretes settle, which
/// only actions without effects survive.
const JS_IDEMPOTENT_EFFECTS: &[&str] = &["ModelicaRandom_setInternalState_xorshift1024star"];

/// The external functions a target's dialect of compiled bodies
/// implements (the target option `function_dialect`: `js`, the default,
/// [`JS_EXTERNALS`]; `c`, [`C_EXTERNALS`]; `modelica`,
/// [`MODELICA_EXTERNALS`]; `casadi`, `sympy`, `jax`,
/// [`crate::function_py::PY_EXTERNALS`]).
pub fn externals_of(dialect: Option<&str>) -> &'static [&'static str] {
    match dialect {
        None | Some("js") => JS_EXTERNALS,
        Some("c") => C_EXTERNALS,
        Some("modelica") => MODELICA_EXTERNALS,
        Some("casadi" | "sympy" | "jax") => crate::function_py::PY_EXTERNALS,
        Some(_) => &[],
    }
}

/// Whether `f` can be printed: pure, and calling only the callables of
/// the compiled functions `index` names and the external functions of
/// `externals` (the target's, [`externals_of`]). The error names what
/// cannot.
pub fn check(
    f: &solve::Function,
    index: &HashMap<String, usize>,
    externals: &[&str],
) -> Result<(), String> {
    if f.impure && !only_idempotent_effects(f, index, externals) {
        return Err(format!(
            "the function `{}`, which has effects (it calls an impure external function)",
            f.name
        ));
    }
    let bad = std::cell::RefCell::new(None::<String>);
    let note = |what: String| {
        bad.borrow_mut().get_or_insert(what);
    };
    walk_stmts(
        &f.body,
        &mut |s| {
            if let FnStmt::External { function, .. } = s
                && !externals.contains(&function.as_str())
            {
                note(format!(
                    "the external function `{function}` called by the function `{}`",
                    f.name
                ));
            }
        },
        &mut |e| {
            if let FnExpr::Call { function, .. } = e {
                let known =
                    solve::split_callable(function).is_some_and(|(g, _)| index.contains_key(g));
                if !known {
                    note(format!(
                        "the function `{function}` called by the function `{}`",
                        f.name
                    ));
                }
            }
        },
    );
    let bad = bad.into_inner();
    match bad {
        Some(what) => Err(what),
        None => Ok(()),
    }
}

/// Whether every external function `f` calls is one of `externals` and
/// its callees are compiled functions: an impure `f` then has no effects
/// but [`JS_IDEMPOTENT_EFFECTS`] (an impure callee is checked on its own).
fn only_idempotent_effects(
    f: &solve::Function,
    index: &HashMap<String, usize>,
    externals: &[&str],
) -> bool {
    let ok = std::cell::Cell::new(true);
    let effect = std::cell::Cell::new(false);
    walk_stmts(
        &f.body,
        &mut |s| {
            if let FnStmt::External { function, .. } = s {
                ok.set(ok.get() && externals.contains(&function.as_str()));
                effect.set(effect.get() || JS_IDEMPOTENT_EFFECTS.contains(&function.as_str()));
            }
        },
        &mut |e| {
            if let FnExpr::Call { function, .. } = e {
                let known =
                    solve::split_callable(function).is_some_and(|(g, _)| index.contains_key(g));
                ok.set(ok.get() && known);
                effect.set(true);
            }
        },
    );
    ok.get() && effect.get()
}

fn walk_stmts(body: &[FnStmt], s: &mut dyn FnMut(&FnStmt), e: &mut dyn FnMut(&FnExpr)) {
    for st in body {
        s(st);
        match st {
            FnStmt::Assign { value, .. } => walk_expr(value, e),
            FnStmt::AssignIndex { index, value, .. } => {
                walk_expr(index, e);
                walk_expr(value, e);
            }
            FnStmt::If {
                branches,
                else_body,
            } => {
                for (c, b) in branches {
                    walk_expr(c, e);
                    walk_stmts(b, s, e);
                }
                walk_stmts(else_body, s, e);
            }
            FnStmt::While { condition, body } => {
                walk_expr(condition, e);
                walk_stmts(body, s, e);
            }
            FnStmt::For {
                start,
                step,
                stop,
                body,
                ..
            } => {
                walk_expr(start, e);
                walk_expr(step, e);
                walk_expr(stop, e);
                walk_stmts(body, s, e);
            }
            FnStmt::Assert { condition, .. } => walk_expr(condition, e),
            FnStmt::External { args, .. } => {
                for a in args {
                    if let solve::FnExtArg::In { items, .. } = a {
                        items.iter().for_each(|x| walk_expr(x, e));
                    }
                }
            }
            FnStmt::Break | FnStmt::Return => {}
        }
    }
}

fn walk_expr(x: &FnExpr, e: &mut dyn FnMut(&FnExpr)) {
    e(x);
    match x {
        FnExpr::Const(_) | FnExpr::Var(_) => {}
        FnExpr::Unary(_, a) | FnExpr::PowI(a, _) => walk_expr(a, e),
        FnExpr::Binary(_, a, b) | FnExpr::Compare(_, a, b) => {
            walk_expr(a, e);
            walk_expr(b, e);
        }
        FnExpr::Select(c, a, b) => {
            walk_expr(c, e);
            walk_expr(a, e);
            walk_expr(b, e);
        }
        FnExpr::Call { args, .. } => args.iter().for_each(|a| walk_expr(a, e)),
        FnExpr::Index { index, items } => {
            walk_expr(index, e);
            items.iter().for_each(|a| walk_expr(a, e));
        }
    }
}

/// What the dialects' printers share: indented lines and nested blocks
/// (each printer's `stmts` prints a body), and for the brace languages (js,
/// c) the `if` / `else if` / `else` chain.
trait Printer {
    /// One level of indentation.
    const INDENT: &'static str;

    /// The text so far and the current depth.
    fn out(&mut self) -> (&mut String, &mut usize);

    fn stmts(&mut self, body: &[FnStmt]) -> Result<(), String>;

    /// An expression of the dialect.
    fn expression(&self, e: &FnExpr) -> Result<String, String>;

    fn line(&mut self, s: &str) {
        let (out, depth) = self.out();
        for _ in 0..*depth {
            out.push_str(Self::INDENT);
        }
        out.push_str(s);
        out.push('\n');
    }

    fn block(&mut self, body: &[FnStmt]) -> Result<(), String> {
        *self.out().1 += 1;
        let r = self.stmts(body);
        *self.out().1 -= 1;
        r
    }

    /// `if (c <nonzero> 0) { … } else if … else { … }` (a body without
    /// branches is one block).
    fn brace_if(
        &mut self,
        branches: &[(FnExpr, Vec<FnStmt>)],
        else_body: &[FnStmt],
        nonzero: &str,
    ) -> Result<(), String> {
        for (k, (c, b)) in branches.iter().enumerate() {
            let c = self.expression(c)?;
            let head = if k == 0 { "if" } else { "} else if" };
            self.line(&format!("{head} ({c} {nonzero} 0) {{"));
            self.block(b)?;
        }
        if branches.is_empty() {
            self.line("{");
        } else if !else_body.is_empty() {
            self.line("} else {");
        }
        self.block(else_body)?;
        self.line("}");
        Ok(())
    }
}

/// The body as JavaScript statements (see [`FunctionInfo::body`]).
pub fn js(body: &FunctionBody) -> Result<String, String> {
    let mut p = Js {
        out: String::new(),
        callees: &body.callees,
        name: &body.name,
        depth: 1,
    };
    p.stmts(&body.body)?;
    Ok(p.out)
}

struct Js<'a> {
    out: String,
    callees: &'a HashMap<String, usize>,
    name: &'a str,
    depth: usize,
}

impl Printer for Js<'_> {
    const INDENT: &'static str = "  ";

    fn out(&mut self) -> (&mut String, &mut usize) {
        (&mut self.out, &mut self.depth)
    }

    fn stmts(&mut self, body: &[FnStmt]) -> Result<(), String> {
        for s in body {
            match s {
                FnStmt::Assign { var, value } => {
                    let v = self.expr(value)?;
                    self.line(&format!("v[{var}] = {v};"));
                }
                FnStmt::AssignIndex { index, vars, value } => {
                    let i = self.expr(index)?;
                    let v = self.expr(value)?;
                    let targets: Vec<String> = vars.iter().map(u32::to_string).collect();
                    self.line(&format!(
                        "v[[{}][_pos({i}, {})]] = {v};",
                        targets.join(", "),
                        vars.len()
                    ));
                }
                FnStmt::If {
                    branches,
                    else_body,
                } => self.brace_if(branches, else_body, "!==")?,
                FnStmt::While { condition, body } => {
                    let c = self.expr(condition)?;
                    self.line(&format!("while ({c} !== 0) {{"));
                    self.depth += 1;
                    self.line("_loop();");
                    self.depth -= 1;
                    self.block(body)?;
                    self.line("}");
                }
                FnStmt::For {
                    var,
                    start,
                    step,
                    stop,
                    body,
                } => {
                    // The range once, then floor((z - a) / s + 1e-10) + 1
                    // iterations of a + i s (causa-sim, MLS 10.4.2.2).
                    let (a, st, z) = (self.expr(start)?, self.expr(step)?, self.expr(stop)?);
                    let d = self.depth;
                    self.line(&format!(
                        "for (let _i{d} = 0, [_a{d}, _s{d}, _n{d}] = _range({a}, {st}, {z}); _i{d} < _n{d}; _i{d}++) {{"
                    ));
                    self.depth += 1;
                    self.line("_loop();");
                    self.line(&format!("v[{var}] = _a{d} + _i{d} * _s{d};"));
                    self.depth -= 1;
                    self.block(body)?;
                    self.line("}");
                }
                FnStmt::Break => self.line("break;"),
                FnStmt::Return => self.line("return _out();"),
                FnStmt::Assert {
                    condition, message, ..
                } => {
                    let c = self.expr(condition)?;
                    let msg = format!("assertion failed in `{}`: {message}", self.name);
                    self.line(&format!(
                        "if ({c} === 0) throw new Error({});",
                        crate::py_string(&msg)
                    ));
                }
                FnStmt::External {
                    function,
                    args,
                    result,
                } => self.external(function, args, *result)?,
            }
        }
        Ok(())
    }

    /// A call of an external function of [`JS_EXTERNALS`] as causa-sim's
    /// `fninterp` makes it: the arguments in the external clause's order
    /// (scalars as numbers, Integer scalars truncated and Booleans 0/1;
    /// arrays as arrays; an output as its current values, NaN as 0), the
    /// runtime's `_ext[function]` updating the outputs in place, then each
    /// output's values and the return value into their variables.
    fn expression(&self, e: &FnExpr) -> Result<String, String> {
        self.expr(e)
    }
}

impl Js<'_> {
    fn external(
        &mut self,
        function: &str,
        args: &[solve::FnExtArg],
        result: Option<u32>,
    ) -> Result<(), String> {
        if !JS_EXTERNALS.contains(&function) {
            return Err(format!("the external function `{function}`"));
        }
        let mut xs = Vec::with_capacity(args.len());
        for a in args {
            xs.push(match a {
                solve::FnExtArg::In { kind, dims, items } => {
                    let items = items
                        .iter()
                        .map(|x| self.expr(x))
                        .collect::<Result<Vec<_>, _>>()?;
                    if dims.is_empty() {
                        let x = items.first().cloned().unwrap_or_else(|| "NaN".into());
                        match kind {
                            solve::FnExtKind::Real => x,
                            solve::FnExtKind::Integer => format!("_extInt({x})"),
                            solve::FnExtKind::Boolean => format!("({x} !== 0 ? 1 : 0)"),
                        }
                    } else {
                        format!("[{}]", items.join(", "))
                    }
                }
                solve::FnExtArg::Str(s) => crate::py_string(s),
                solve::FnExtArg::Out { dims, vars, .. } => {
                    let now: Vec<String> =
                        vars.iter().map(|k| format!("_extNow(v[{k}])")).collect();
                    if dims.is_empty() {
                        now.first().cloned().unwrap_or_else(|| "0".into())
                    } else {
                        format!("[{}]", now.join(", "))
                    }
                }
            });
        }
        self.line("{");
        self.depth += 1;
        self.line(&format!("const _x = [{}];", xs.join(", ")));
        let call = format!("_ext[{}](_x)", crate::py_string(function));
        match result {
            Some(_) => self.line(&format!("const _r = {call};")),
            None => self.line(&format!("{call};")),
        }
        for (i, a) in args.iter().enumerate() {
            if let solve::FnExtArg::Out { vars, .. } = a {
                let targets: Vec<String> = vars.iter().map(|k| format!("v[{k}]")).collect();
                self.line(&format!(
                    "[{}] = _extOut(_x[{i}], {}, {});",
                    targets.join(", "),
                    vars.len(),
                    crate::py_string(function)
                ));
            }
        }
        if let Some(k) = result {
            self.line(&format!(
                "v[{k}] = _extRet(_r, {});",
                crate::py_string(function)
            ));
        }
        self.depth -= 1;
        self.line("}");
        Ok(())
    }

    fn expr(&self, e: &FnExpr) -> Result<String, String> {
        Ok(match e {
            FnExpr::Const(v) => number(*v),
            FnExpr::Var(k) => format!("v[{k}]"),
            FnExpr::Unary(op, a) => {
                let a = self.expr(a)?;
                match op {
                    UnaryOp::Neg => format!("(-{a})"),
                    UnaryOp::Not => format!("({a} !== 0 ? 0 : 1)"),
                    UnaryOp::Abs => format!("Math.abs({a})"),
                    UnaryOp::Sign => format!("_sgn({a})"),
                    UnaryOp::Sqrt => format!("Math.sqrt({a})"),
                    UnaryOp::Floor => format!("Math.floor({a})"),
                    UnaryOp::Ceil => format!("Math.ceil({a})"),
                    UnaryOp::Sin => format!("Math.sin({a})"),
                    UnaryOp::Cos => format!("Math.cos({a})"),
                    UnaryOp::Tan => format!("Math.tan({a})"),
                    UnaryOp::Asin => format!("Math.asin({a})"),
                    UnaryOp::Acos => format!("Math.acos({a})"),
                    UnaryOp::Atan => format!("Math.atan({a})"),
                    UnaryOp::Sinh => format!("Math.sinh({a})"),
                    UnaryOp::Cosh => format!("Math.cosh({a})"),
                    UnaryOp::Tanh => format!("Math.tanh({a})"),
                    UnaryOp::Exp => format!("Math.exp({a})"),
                    UnaryOp::Log => format!("Math.log({a})"),
                    UnaryOp::Log10 => format!("Math.log10({a})"),
                }
            }
            FnExpr::Binary(op, a, b) => {
                let (a, b) = (self.expr(a)?, self.expr(b)?);
                match op {
                    BinaryOp::Add => format!("({a} + {b})"),
                    BinaryOp::Sub => format!("({a} - {b})"),
                    BinaryOp::Mul => format!("({a} * {b})"),
                    BinaryOp::Div => format!("({a} / {b})"),
                    BinaryOp::Pow => format!("Math.pow({a}, {b})"),
                    BinaryOp::Atan2 => format!("Math.atan2({a}, {b})"),
                    BinaryOp::Min => format!("_min({a}, {b})"),
                    BinaryOp::Max => format!("_max({a}, {b})"),
                    BinaryOp::DivTrunc => format!("Math.trunc({a} / {b})"),
                    BinaryOp::Mod => format!("_mod({a}, {b})"),
                    BinaryOp::Rem => format!("_rem({a}, {b})"),
                    BinaryOp::And => format!("({a} !== 0 && {b} !== 0 ? 1 : 0)"),
                    BinaryOp::Or => format!("({a} !== 0 || {b} !== 0 ? 1 : 0)"),
                }
            }
            FnExpr::PowI(a, n) => format!("_powi({}, {n})", self.expr(a)?),
            FnExpr::Compare(op, a, b) => {
                let (a, b) = (self.expr(a)?, self.expr(b)?);
                let sym = match op {
                    CmpOp::Lt => "<",
                    CmpOp::Le => "<=",
                    CmpOp::Gt => ">",
                    CmpOp::Ge => ">=",
                    CmpOp::Eq => "===",
                    CmpOp::Ne => "!==",
                };
                format!("({a} {sym} {b} ? 1 : 0)")
            }
            FnExpr::Select(c, a, b) => {
                format!(
                    "({} !== 0 ? {} : {})",
                    self.expr(c)?,
                    self.expr(a)?,
                    self.expr(b)?
                )
            }
            FnExpr::Call { function, args } => {
                let Some((g, k)) = solve::split_callable(function) else {
                    return Err(format!("the function `{function}`"));
                };
                let Some(j) = self.callees.get(g) else {
                    return Err(format!("the function `{function}`"));
                };
                let args = args
                    .iter()
                    .map(|a| self.expr(a))
                    .collect::<Result<Vec<_>, _>>()?;
                format!("_f{j}({})[{k}]", args.join(", "))
            }
            FnExpr::Index { index, items } => {
                let i = self.expr(index)?;
                let items = items
                    .iter()
                    .map(|a| self.expr(a))
                    .collect::<Result<Vec<_>, _>>()?;
                format!("[{}][_pos({i}, {})]", items.join(", "), items.len())
            }
        })
    }
}

/// The body as C99 statements over `double *v` (the variables, inputs
/// first) in a `void` function whose `jmp_buf jb` a failure jumps to (an
/// `assert`, an index out of range, more than 10⁷ loop iterations: the
/// caller's `causa_f<k>` then returns NaN, as fninterp's `Err`), with the
/// iteration counter `long _it`; `return;` where the body returns. The
/// helpers `causa_fn_*` and the callees `causa_f<k>(output, args)` are
/// the template's (templates/embedded-c/functions.jinja).
///
/// A callee `j` is called through the body's own last-call cache `_c<j>`
/// (`causa_fc<j>`, which runs the body once for all its outputs): a call
/// with several outputs is printed once per output used, and a Newton
/// loop calling a property function for each of its outputs ran it once
/// per output (the js module keeps the last call for the same reason).
pub fn c(body: &FunctionBody) -> Result<String, String> {
    let mut p = C {
        out: String::new(),
        callees: &body.callees,
        depth: 1,
        called: std::cell::RefCell::new(std::collections::BTreeSet::new()),
    };
    p.stmts(&body.body)?;
    let mut head = String::new();
    for j in p.called.borrow().iter() {
        let _ = writeln!(head, "    causa_fm{j} _c{j};");
        let _ = writeln!(head, "    _c{j}.valid = 0;");
    }
    Ok(head + &p.out)
}

struct C<'a> {
    out: String,
    callees: &'a HashMap<String, usize>,
    depth: usize,
    /// The callees the body calls (each has its cache `_c<j>`).
    called: std::cell::RefCell<std::collections::BTreeSet<usize>>,
}

impl Printer for C<'_> {
    const INDENT: &'static str = "    ";

    fn out(&mut self) -> (&mut String, &mut usize) {
        (&mut self.out, &mut self.depth)
    }

    fn stmts(&mut self, body: &[FnStmt]) -> Result<(), String> {
        for s in body {
            match s {
                FnStmt::Assign { var, value } => {
                    let v = self.expr(value)?;
                    self.line(&format!("v[{var}] = {v};"));
                }
                FnStmt::AssignIndex { index, vars, value } => {
                    let i = self.expr(index)?;
                    let v = self.expr(value)?;
                    let targets: Vec<String> = vars.iter().map(u32::to_string).collect();
                    self.line(&format!(
                        "v[((const int[]){{{}}})[causa_fn_pos({i}, {}, jb)]] = {v};",
                        targets.join(", "),
                        vars.len()
                    ));
                }
                FnStmt::If {
                    branches,
                    else_body,
                } => self.brace_if(branches, else_body, "!=")?,
                FnStmt::While { condition, body } => {
                    let c = self.expr(condition)?;
                    self.line(&format!("while ({c} != 0) {{"));
                    self.depth += 1;
                    self.line("causa_fn_loop(&_it, jb);");
                    self.depth -= 1;
                    self.block(body)?;
                    self.line("}");
                }
                FnStmt::For {
                    var,
                    start,
                    step,
                    stop,
                    body,
                } => {
                    // The range once, then floor((z - a) / s + 1e-10) + 1
                    // iterations of a + i s (causa-sim, MLS 10.4.2.2).
                    let (a, st, z) = (self.expr(start)?, self.expr(step)?, self.expr(stop)?);
                    let d = self.depth;
                    self.line("{");
                    self.depth += 1;
                    self.line(&format!("const double _a{d} = {a}, _s{d} = {st};"));
                    self.line(&format!(
                        "const long _n{d} = causa_fn_range(_a{d}, _s{d}, {z}, jb);"
                    ));
                    self.line(&format!("long _i{d};"));
                    self.line(&format!("for (_i{d} = 0; _i{d} < _n{d}; ++_i{d}) {{"));
                    self.depth += 1;
                    self.line("causa_fn_loop(&_it, jb);");
                    self.line(&format!("v[{var}] = _a{d} + (double)_i{d} * _s{d};"));
                    self.depth -= 1;
                    self.block(body)?;
                    self.line("}");
                    self.depth -= 1;
                    self.line("}");
                }
                FnStmt::Break => self.line("break;"),
                FnStmt::Return => self.line("return;"),
                FnStmt::Assert { condition, .. } => {
                    let c = self.expr(condition)?;
                    self.line(&format!("if ({c} == 0) longjmp(jb, 1);"));
                }
                FnStmt::External {
                    function,
                    args,
                    result,
                } => self.external(function, args, *result)?,
            }
        }
        Ok(())
    }

    /// A call of an external function of [`C_EXTERNALS`] as causa-sim's
    /// `fninterp` makes it: each argument an array `_x<i>` (a scalar one
    /// value; Integer scalars truncated, NaN as 0, Booleans 0/1; an output
    /// its current values, NaN as 0), the runtime's
    /// `causa_ext_<function>(x, n, jb)` updating the outputs in place,
    /// then each output's values and the return value into their
    /// variables.
    fn expression(&self, e: &FnExpr) -> Result<String, String> {
        self.expr(e)
    }
}

impl C<'_> {
    fn external(
        &mut self,
        function: &str,
        args: &[solve::FnExtArg],
        result: Option<u32>,
    ) -> Result<(), String> {
        if !C_EXTERNALS.contains(&function) {
            return Err(format!("the external function `{function}`"));
        }
        self.line("{");
        self.depth += 1;
        let mut lens = Vec::with_capacity(args.len());
        for (i, a) in args.iter().enumerate() {
            let values: Vec<String> = match a {
                solve::FnExtArg::In { kind, dims, items } => {
                    let items = items
                        .iter()
                        .map(|x| self.expr(x))
                        .collect::<Result<Vec<_>, _>>()?;
                    if dims.is_empty() {
                        let x = items.first().cloned().unwrap_or_else(|| "NAN".into());
                        vec![match kind {
                            solve::FnExtKind::Real => x,
                            solve::FnExtKind::Integer => format!("causa_fn_int({x})"),
                            solve::FnExtKind::Boolean => format!("({x} != 0 ? 1.0 : 0.0)"),
                        }]
                    } else {
                        items
                    }
                }
                solve::FnExtArg::Str(_) => {
                    return Err(format!(
                        "the external function `{function}` (a String argument)"
                    ));
                }
                solve::FnExtArg::Out { dims, vars, .. } => {
                    let now: Vec<String> = vars
                        .iter()
                        .map(|k| format!("causa_fn_now(v[{k}])"))
                        .collect();
                    if dims.is_empty() && now.is_empty() {
                        vec!["0.0".into()]
                    } else {
                        now
                    }
                }
            };
            lens.push(values.len());
            if values.is_empty() {
                self.line(&format!("double _x{i}[1] = {{0.0}};"));
            } else {
                self.line(&format!("double _x{i}[] = {{{}}};", values.join(", ")));
            }
        }
        let ptrs: Vec<String> = (0..args.len()).map(|i| format!("_x{i}")).collect();
        let ns: Vec<String> = lens.iter().map(usize::to_string).collect();
        if args.is_empty() {
            self.line("double *const _x[1] = {0};");
            self.line("const int _n[1] = {0};");
        } else {
            self.line(&format!("double *const _x[] = {{{}}};", ptrs.join(", ")));
            self.line(&format!("const int _n[] = {{{}}};", ns.join(", ")));
        }
        let call = format!("causa_ext_{function}(_x, _n, jb)");
        match result {
            Some(_) => self.line(&format!("const double _r = {call};")),
            None => self.line(&format!("(void){call};")),
        }
        for (i, a) in args.iter().enumerate() {
            if let solve::FnExtArg::Out { vars, .. } = a {
                for (j, k) in vars.iter().enumerate() {
                    self.line(&format!("v[{k}] = _x{i}[{j}];"));
                }
            }
        }
        if let Some(k) = result {
            self.line(&format!("v[{k}] = _r;"));
        }
        self.depth -= 1;
        self.line("}");
        Ok(())
    }

    fn expr(&self, e: &FnExpr) -> Result<String, String> {
        Ok(match e {
            FnExpr::Const(v) => c_number(*v),
            FnExpr::Var(k) => format!("v[{k}]"),
            FnExpr::Unary(op, a) => {
                let a = self.expr(a)?;
                let f = match op {
                    UnaryOp::Neg => return Ok(format!("(-{a})")),
                    UnaryOp::Not => return Ok(format!("({a} != 0 ? 0.0 : 1.0)")),
                    UnaryOp::Abs => "fabs",
                    UnaryOp::Sign => "causa_fn_sgn",
                    // The others are the C99 <math.h> functions of their names.
                    _ => op.name(),
                };
                format!("{f}({a})")
            }
            FnExpr::Binary(op, a, b) => {
                let (a, b) = (self.expr(a)?, self.expr(b)?);
                match op {
                    BinaryOp::Add => format!("({a} + {b})"),
                    BinaryOp::Sub => format!("({a} - {b})"),
                    BinaryOp::Mul => format!("({a} * {b})"),
                    BinaryOp::Div => format!("({a} / {b})"),
                    BinaryOp::Pow => format!("pow({a}, {b})"),
                    BinaryOp::Atan2 => format!("atan2({a}, {b})"),
                    BinaryOp::Min => format!("causa_fn_min({a}, {b})"),
                    BinaryOp::Max => format!("causa_fn_max({a}, {b})"),
                    BinaryOp::DivTrunc => format!("trunc({a} / {b})"),
                    BinaryOp::Mod => format!("causa_fn_mod({a}, {b})"),
                    BinaryOp::Rem => format!("causa_fn_rem({a}, {b})"),
                    BinaryOp::And => format!("({a} != 0 && {b} != 0 ? 1.0 : 0.0)"),
                    BinaryOp::Or => format!("({a} != 0 || {b} != 0 ? 1.0 : 0.0)"),
                }
            }
            FnExpr::PowI(a, n) => format!("causa_fn_powi({}, {n})", self.expr(a)?),
            FnExpr::Compare(op, a, b) => {
                let (a, b) = (self.expr(a)?, self.expr(b)?);
                let sym = match op {
                    CmpOp::Lt => "<",
                    CmpOp::Le => "<=",
                    CmpOp::Gt => ">",
                    CmpOp::Ge => ">=",
                    CmpOp::Eq => "==",
                    CmpOp::Ne => "!=",
                };
                format!("({a} {sym} {b} ? 1.0 : 0.0)")
            }
            FnExpr::Select(c, a, b) => {
                format!(
                    "({} != 0 ? {} : {})",
                    self.expr(c)?,
                    self.expr(a)?,
                    self.expr(b)?
                )
            }
            FnExpr::Call { function, args } => {
                let Some((g, k)) = solve::split_callable(function) else {
                    return Err(format!("the function `{function}`"));
                };
                let Some(j) = self.callees.get(g) else {
                    return Err(format!("the function `{function}`"));
                };
                let args = args
                    .iter()
                    .map(|a| self.expr(a))
                    .collect::<Result<Vec<_>, _>>()?;
                self.called.borrow_mut().insert(*j);
                format!("causa_fc{j}(&_c{j}, {k}, {})", c_args(&args))
            }
            FnExpr::Index { index, items } => {
                let i = self.expr(index)?;
                let items = items
                    .iter()
                    .map(|a| self.expr(a))
                    .collect::<Result<Vec<_>, _>>()?;
                format!(
                    "((const double[]){{{}}})[causa_fn_pos({i}, {}, jb)]",
                    items.join(", "),
                    items.len()
                )
            }
        })
    }
}

/// The arguments of a compiled function's C call `causa_f<k>(output, a)`:
/// a compound literal of the values (C99), or a null pointer for none.
pub(crate) fn c_args(args: &[String]) -> String {
    if args.is_empty() {
        "0".into()
    } else {
        format!("(const double[]){{{}}}", args.join(", "))
    }
}

/// A C double literal (parenthesised when negative).
fn c_number(v: f64) -> String {
    float_literal(v, ["NAN", "INFINITY", "(-INFINITY)"])
}

/// A double literal of a dialect: `v`'s shortest round-trip digits,
/// parenthesised when negative (`-0.0` too), and the dialect's spellings
/// of NaN, +infinity and -infinity (`special`).
pub(crate) fn float_literal(v: f64, special: [&str; 3]) -> String {
    if v.is_nan() {
        special[0].into()
    } else if v.is_infinite() {
        if v > 0.0 { special[1] } else { special[2] }.into()
    } else if v.is_sign_negative() {
        format!("({v:?})")
    } else {
        format!("{v:?}")
    }
}

/// The function as Modelica function definitions, one per output `k`
/// named `'<name>@k'` (the DAE's callable, which the `modelica` dialect
/// prints as the call): inputs `'a<i>'` copied into the variables `'v<i>'`
/// (a Modelica input is read-only, MLS 12.2), the output `'v<o_k>'`, every
/// other variable protected, all Real (Booleans 0/1, as fninterp). The
/// statements keep fninterp's semantics when causa compiles the text
/// again: a condition is `<> 0`, a relation `if a < b then 1.0 else
/// 0.0`, a for loop runs on an Integer counter over fninterp's count
/// `floor((z - a) / s + 1e-10) + 1` (its range checked by an `assert`),
/// an index out of range fails an `assert`.
pub fn modelica(body: &FunctionBody) -> Result<String, String> {
    let mut p = Mo {
        out: String::new(),
        callees: &body.callees,
        name: &body.name,
        depth: 2,
        loops: 0,
        externals: Vec::new(),
        temps: Vec::new(),
    };
    p.stmts(&body.body)?;
    let stmts = p.out;
    let q = |s: &str| crate::flat::quote(s);
    let mut out = p.externals.concat();
    for (k, &o) in body.outputs.iter().enumerate() {
        let _ = writeln!(
            out,
            "  function {}",
            q(&solve::callable_name(&body.name, k))
        );
        for i in 0..body.n_inputs {
            let _ = writeln!(out, "    input Real {};", q(&format!("a{i}")));
        }
        let _ = writeln!(out, "    output Real {};", q(&format!("v{o}")));
        let locals: Vec<u32> = (0..body.n_vars).filter(|&v| v != o).collect();
        if !locals.is_empty() || p.loops > 0 || !p.temps.is_empty() {
            out.push_str("  protected\n");
        }
        for t in &p.temps {
            let _ = writeln!(out, "    {t};");
        }
        for v in locals {
            let _ = writeln!(out, "    Real {};", q(&format!("v{v}")));
        }
        for l in 1..=p.loops {
            let _ = writeln!(
                out,
                "    Real {}, {};\n    Integer {};",
                q(&format!("_a{l}")),
                q(&format!("_s{l}")),
                q(&format!("_n{l}"))
            );
        }
        out.push_str("  algorithm\n");
        for i in 0..body.n_inputs {
            let _ = writeln!(
                out,
                "    {} := {};",
                q(&format!("v{i}")),
                q(&format!("a{i}"))
            );
        }
        out.push_str(&stmts);
        let _ = writeln!(out, "  end {};", q(&solve::callable_name(&body.name, k)));
    }
    Ok(out)
}

struct Mo<'a> {
    out: String,
    callees: &'a HashMap<String, usize>,
    name: &'a str,
    depth: usize,
    /// The for loops printed so far (each has its own temporaries).
    loops: usize,
    /// The external functions called so far: each a definition with its
    /// external clause (printed before the function), and the
    /// declarations of the arrays its outputs are read from.
    externals: Vec<String>,
    temps: Vec<String>,
}

fn mv(k: u32) -> String {
    crate::flat::quote(&format!("v{k}"))
}

impl Printer for Mo<'_> {
    const INDENT: &'static str = "  ";

    fn out(&mut self) -> (&mut String, &mut usize) {
        (&mut self.out, &mut self.depth)
    }

    fn stmts(&mut self, body: &[FnStmt]) -> Result<(), String> {
        for s in body {
            match s {
                FnStmt::Assign { var, value } => {
                    let v = self.expr(value)?;
                    self.line(&format!("{} := {v};", mv(*var)));
                }
                FnStmt::AssignIndex { index, vars, value } => {
                    // The target chosen by the index (1-based), an index
                    // out of range a failure.
                    let i = self.expr(index)?;
                    let v = self.expr(value)?;
                    for (k, t) in vars.iter().enumerate() {
                        let head = if k == 0 { "if" } else { "elseif" };
                        self.line(&format!("{head} {i} == {} then", k + 1));
                        self.depth += 1;
                        self.line(&format!("{} := {v};", mv(*t)));
                        self.depth -= 1;
                    }
                    if vars.is_empty() {
                        self.line("assert(false, \"an index out of range\");");
                    } else {
                        self.line("else");
                        self.depth += 1;
                        self.line("assert(false, \"an index out of range\");");
                        self.depth -= 1;
                        self.line("end if;");
                    }
                }
                FnStmt::If {
                    branches,
                    else_body,
                } => {
                    if branches.is_empty() {
                        self.stmts(else_body)?;
                        continue;
                    }
                    for (k, (c, b)) in branches.iter().enumerate() {
                        let c = self.expr(c)?;
                        let head = if k == 0 { "if" } else { "elseif" };
                        self.line(&format!("{head} {c} <> 0 then"));
                        self.block(b)?;
                    }
                    if !else_body.is_empty() {
                        self.line("else");
                        self.block(else_body)?;
                    }
                    self.line("end if;");
                }
                FnStmt::While { condition, body } => {
                    let c = self.expr(condition)?;
                    self.line(&format!("while {c} <> 0 loop"));
                    self.block(body)?;
                    self.line("end while;");
                }
                FnStmt::For {
                    var,
                    start,
                    step,
                    stop,
                    body,
                } => {
                    // fninterp's range (MLS 10.4.2.2): a, s and z once,
                    // finite and s nonzero, then floor((z - a) / s +
                    // 1e-10) + 1 iterations of a + i s.
                    let (a, st, z) = (self.expr(start)?, self.expr(step)?, self.expr(stop)?);
                    self.loops += 1;
                    let l = self.loops;
                    let q = |n: &str| crate::flat::quote(&format!("{n}{l}"));
                    let (qa, qs, qn) = (q("_a"), q("_s"), q("_n"));
                    let i = q("_i");
                    let finite = |x: &str| format!("abs({x}) <= 1.7976931348623157e308");
                    self.line(&format!("{qa} := {a};"));
                    self.line(&format!("{qs} := {st};"));
                    self.line(&format!(
                        "assert({qs} <> 0 and {} and {} and {}, \"the for-loop range is not valid\");",
                        finite(&qa),
                        finite(&qs),
                        finite(&z)
                    ));
                    self.line(&format!(
                        "{qn} := integer(min(max(floor(({z} - {qa}) / {qs} + 1e-10) + 1, 0), 10000001));"
                    ));
                    self.line(&format!("for {i} in 0:{qn} - 1 loop"));
                    self.depth += 1;
                    self.line(&format!("{} := {qa} + {i} * {qs};", mv(*var)));
                    self.depth -= 1;
                    self.block(body)?;
                    self.line("end for;");
                }
                FnStmt::Break => self.line("break;"),
                FnStmt::Return => self.line("return;"),
                FnStmt::Assert {
                    condition, message, ..
                } => {
                    let c = self.expr(condition)?;
                    self.line(&format!("assert({c} <> 0, {});", modelica_string(message)));
                }
                FnStmt::External {
                    function,
                    args,
                    result,
                } => self.external(function, args, *result)?,
            }
        }
        Ok(())
    }

    /// A call of an external function as a call of a Modelica function
    /// `'<name>#ext<j>'` with its external clause (MLS 12.9), which causa
    /// runs as fninterp runs the original: the inputs in the clause's
    /// order (Integers `integer(x)`, Booleans `x <> 0`), the outputs into
    /// arrays `'_e<j>_<i>'` and from them into their variables, the return
    /// value (Real) last.
    fn expression(&self, e: &FnExpr) -> Result<String, String> {
        self.expr(e)
    }
}

impl Mo<'_> {
    fn external(
        &mut self,
        function: &str,
        args: &[solve::FnExtArg],
        result: Option<u32>,
    ) -> Result<(), String> {
        if !MODELICA_EXTERNALS.contains(&function) {
            return Err(format!("the external function `{function}`"));
        }
        let j = self.externals.len() + 1;
        let helper = crate::flat::quote(&format!("{}#ext{j}", self.name));
        let q = |s: String| crate::flat::quote(&s);
        let ty = |k: &solve::FnExtKind| match k {
            solve::FnExtKind::Real => "Real",
            solve::FnExtKind::Integer => "Integer",
            solve::FnExtKind::Boolean => "Boolean",
        };
        let dims_of = |d: &[u32]| {
            if d.is_empty() {
                String::new()
            } else {
                let d: Vec<String> = d.iter().map(u32::to_string).collect();
                format!("[{}]", d.join(", "))
            }
        };
        let mut def = format!("  function {helper}\n");
        let (mut clause, mut ins, mut outs, mut reads) = (vec![], vec![], vec![], vec![]);
        for (i, a) in args.iter().enumerate() {
            let x = q(format!("x{i}"));
            match a {
                solve::FnExtArg::In { kind, dims, items } => {
                    let _ = writeln!(def, "    input {} {x}{};", ty(kind), dims_of(dims));
                    let items = items
                        .iter()
                        .map(|x| {
                            self.expr(x).map(|x| match kind {
                                solve::FnExtKind::Real => x,
                                solve::FnExtKind::Integer => format!("integer({x})"),
                                solve::FnExtKind::Boolean => format!("{x} <> 0"),
                            })
                        })
                        .collect::<Result<Vec<_>, _>>()?;
                    ins.push(if dims.is_empty() {
                        items.first().cloned().unwrap_or_else(|| "0".into())
                    } else {
                        nested(&items, dims)
                    });
                    clause.push(x);
                }
                solve::FnExtArg::Str(text) => clause.push(modelica_string(text)),
                solve::FnExtArg::Out { kind, dims, vars } => {
                    let _ = writeln!(def, "    output {} {x}{};", ty(kind), dims_of(dims));
                    let t = q(format!("_e{j}_{i}"));
                    self.temps
                        .push(format!("{} {t}{}", ty(kind), dims_of(dims)));
                    for (k, v) in vars.iter().enumerate() {
                        let sub = if dims.is_empty() {
                            String::new()
                        } else {
                            subscript(k, dims)
                        };
                        reads.push(format!("{} := {t}{sub};", mv(*v)));
                    }
                    outs.push(t);
                    clause.push(x);
                }
            }
        }
        let call = format!("{function}({})", clause.join(", "));
        if let Some(r) = result {
            let _ = writeln!(def, "    output Real {};", q("_r".into()));
            let _ = writeln!(def, "    external \"C\" {} = {call};", q("_r".into()));
            let t = q(format!("_e{j}_r"));
            self.temps.push(format!("Real {t}"));
            reads.push(format!("{} := {t};", mv(r)));
            outs.push(t);
        } else {
            let _ = writeln!(def, "    external \"C\" {call};");
        }
        let _ = writeln!(def, "  end {helper};");
        self.externals.push(def);
        let lhs = match outs.len() {
            0 => String::new(),
            1 => format!("{} := ", outs[0]),
            _ => format!("({}) := ", outs.join(", ")),
        };
        self.line(&format!("{lhs}{helper}({});", ins.join(", ")));
        for r in reads {
            self.line(&r);
        }
        Ok(())
    }

    fn expr(&self, e: &FnExpr) -> Result<String, String> {
        let rel = |c: String| format!("(if {c} then 1.0 else 0.0)");
        Ok(match e {
            FnExpr::Const(v) => modelica_number(*v),
            FnExpr::Var(k) => mv(*k),
            FnExpr::Unary(op, a) => {
                let a = self.expr(a)?;
                let f = match op {
                    UnaryOp::Neg => return Ok(format!("(-{a})")),
                    UnaryOp::Not => return Ok(format!("(if {a} <> 0 then 0.0 else 1.0)")),
                    // The other operations are the Modelica functions of
                    // their names (MLS 3.7.1, 3.7.3).
                    _ => op.name(),
                };
                format!("{f}({a})")
            }
            FnExpr::Binary(op, a, b) => {
                let (a, b) = (self.expr(a)?, self.expr(b)?);
                match op {
                    BinaryOp::Add => format!("({a} + {b})"),
                    BinaryOp::Sub => format!("({a} - {b})"),
                    BinaryOp::Mul => format!("({a} * {b})"),
                    BinaryOp::Div => format!("({a} / {b})"),
                    BinaryOp::Pow => format!("({a} ^ {b})"),
                    BinaryOp::Atan2 => format!("atan2({a}, {b})"),
                    BinaryOp::Min => format!("min({a}, {b})"),
                    BinaryOp::Max => format!("max({a}, {b})"),
                    BinaryOp::DivTrunc => format!("div({a}, {b})"),
                    BinaryOp::Mod => format!("mod({a}, {b})"),
                    BinaryOp::Rem => format!("rem({a}, {b})"),
                    BinaryOp::And => rel(format!("{a} <> 0 and {b} <> 0")),
                    BinaryOp::Or => rel(format!("{a} <> 0 or {b} <> 0")),
                }
            }
            FnExpr::PowI(a, n) => format!("({} ^ ({n}))", self.expr(a)?),
            FnExpr::Compare(op, a, b) => {
                let (a, b) = (self.expr(a)?, self.expr(b)?);
                let sym = match op {
                    CmpOp::Lt => "<",
                    CmpOp::Le => "<=",
                    CmpOp::Gt => ">",
                    CmpOp::Ge => ">=",
                    CmpOp::Eq => "==",
                    CmpOp::Ne => "<>",
                };
                rel(format!("{a} {sym} {b}"))
            }
            FnExpr::Select(c, a, b) => {
                format!(
                    "(if {} <> 0 then {} else {})",
                    self.expr(c)?,
                    self.expr(a)?,
                    self.expr(b)?
                )
            }
            FnExpr::Call { function, args } => {
                let Some((g, _)) = solve::split_callable(function) else {
                    return Err(format!("the function `{function}`"));
                };
                if !self.callees.contains_key(g) {
                    return Err(format!("the function `{function}`"));
                }
                let args = args
                    .iter()
                    .map(|a| self.expr(a))
                    .collect::<Result<Vec<_>, _>>()?;
                format!("{}({})", crate::flat::quote(function), args.join(", "))
            }
            FnExpr::Index { index, items } => {
                // Indexing an array constructor (MLS 10.5; a failure
                // outside 1..n, as fninterp). The index is an Integer
                // expression of the function (MLS 10.5), whose value
                // `integer` keeps.
                let i = self.expr(index)?;
                let items = items
                    .iter()
                    .map(|a| self.expr(a))
                    .collect::<Result<Vec<_>, _>>()?;
                format!("({{{}}})[integer({i})]", items.join(", "))
            }
        })
    }
}

/// Row-major `items` of the shape `dims` as nested array constructors.
fn nested(items: &[String], dims: &[u32]) -> String {
    match dims.split_first() {
        None => items.first().cloned().unwrap_or_default(),
        Some((&n, rest)) => {
            let inner = rest.iter().product::<u32>().max(1) as usize;
            let parts: Vec<String> = (0..n as usize)
                .map(|k| {
                    let end = ((k + 1) * inner).min(items.len());
                    nested(&items[(k * inner).min(end)..end], rest)
                })
                .collect();
            format!("{{{}}}", parts.join(", "))
        }
    }
}

/// The 1-based subscripts of the row-major position `k` in `dims`.
fn subscript(mut k: usize, dims: &[u32]) -> String {
    let mut subs = vec![0; dims.len()];
    for (s, &d) in subs.iter_mut().zip(dims).rev() {
        *s = k % d.max(1) as usize + 1;
        k /= d.max(1) as usize;
    }
    let subs: Vec<String> = subs.iter().map(usize::to_string).collect();
    format!("[{}]", subs.join(", "))
}

/// A Modelica string literal.
fn modelica_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A Modelica Real literal (NaN and the infinities as expressions).
fn modelica_number(v: f64) -> String {
    float_literal(v, ["(0.0 / 0.0)", "(1e308 * 10)", "(-1e308 * 10)"])
}

/// A JavaScript number literal (parenthesised when negative).
fn number(v: f64) -> String {
    float_literal(v, ["NaN", "Infinity", "(-Infinity)"])
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn loops_branches_and_indexing_print_as_javascript() {
        // v2 := 0; for v3 in 1:1:v0 loop v2 := v2 + v3 ^ 2; if v2 > v1
        // then break; end for; v4 := {v2, v3}[v0 - 1]
        let body = vec![
            FnStmt::Assign {
                var: 2,
                value: FnExpr::Const(0.0),
            },
            FnStmt::For {
                var: 3,
                start: FnExpr::Const(1.0),
                step: FnExpr::Const(1.0),
                stop: FnExpr::Var(0),
                body: vec![
                    FnStmt::Assign {
                        var: 2,
                        value: FnExpr::Binary(
                            BinaryOp::Add,
                            Box::new(FnExpr::Var(2)),
                            Box::new(FnExpr::PowI(Box::new(FnExpr::Var(3)), 2)),
                        ),
                    },
                    FnStmt::If {
                        branches: vec![(
                            FnExpr::Compare(
                                CmpOp::Gt,
                                Box::new(FnExpr::Var(2)),
                                Box::new(FnExpr::Var(1)),
                            ),
                            vec![FnStmt::Break],
                        )],
                        else_body: vec![],
                    },
                ],
            },
            FnStmt::Assign {
                var: 4,
                value: FnExpr::Index {
                    index: Box::new(FnExpr::Binary(
                        BinaryOp::Sub,
                        Box::new(FnExpr::Var(0)),
                        Box::new(FnExpr::Const(1.0)),
                    )),
                    items: vec![FnExpr::Var(2), FnExpr::Const(-2.5)],
                },
            },
        ];
        let fb = FunctionBody {
            name: "F".into(),
            n_inputs: 1,
            n_vars: 5,
            outputs: vec![4],
            body: Arc::new(body),
            callees: Arc::new(HashMap::new()),
        };
        let js = js(&fb).unwrap();
        assert_eq!(
            js,
            "  v[2] = 0.0;\n\
             \x20 for (let _i1 = 0, [_a1, _s1, _n1] = _range(1.0, 1.0, v[0]); _i1 < _n1; _i1++) {\n\
             \x20   _loop();\n\
             \x20   v[3] = _a1 + _i1 * _s1;\n\
             \x20   v[2] = (v[2] + _powi(v[3], 2));\n\
             \x20   if ((v[2] > v[1] ? 1 : 0) !== 0) {\n\
             \x20     break;\n\
             \x20   }\n\
             \x20 }\n\
             \x20 v[4] = [v[2], (-2.5)][_pos((v[0] - 1.0), 2)];\n"
        );
    }

    #[test]
    fn a_for_loop_an_index_and_a_callee_print_as_c_and_modelica() {
        // for v1 in 1:1:v0 loop v2 := G@1(v1); end for;
        // v3 := {v2, 2}[v0]; assert(v3 > 0)
        let body = vec![
            FnStmt::For {
                var: 1,
                start: FnExpr::Const(1.0),
                step: FnExpr::Const(1.0),
                stop: FnExpr::Var(0),
                body: vec![FnStmt::Assign {
                    var: 2,
                    value: FnExpr::Call {
                        function: "G@1".into(),
                        args: vec![FnExpr::Var(1)],
                    },
                }],
            },
            FnStmt::Assign {
                var: 3,
                value: FnExpr::Index {
                    index: Box::new(FnExpr::Var(0)),
                    items: vec![FnExpr::Var(2), FnExpr::Const(2.0)],
                },
            },
            FnStmt::Assert {
                condition: FnExpr::Compare(
                    CmpOp::Gt,
                    Box::new(FnExpr::Var(3)),
                    Box::new(FnExpr::Const(0.0)),
                ),
                message: "positive".into(),
                span: None,
            },
        ];
        let fb = FunctionBody {
            name: "F".into(),
            n_inputs: 1,
            n_vars: 4,
            outputs: vec![3],
            body: Arc::new(body),
            callees: Arc::new(HashMap::from([("G".to_owned(), 7)])),
        };
        assert_eq!(
            c(&fb).unwrap(),
            "    causa_fm7 _c7;\n\
             \x20   _c7.valid = 0;\n\
             \x20   {\n\
             \x20       const double _a1 = 1.0, _s1 = 1.0;\n\
             \x20       const long _n1 = causa_fn_range(_a1, _s1, v[0], jb);\n\
             \x20       long _i1;\n\
             \x20       for (_i1 = 0; _i1 < _n1; ++_i1) {\n\
             \x20           causa_fn_loop(&_it, jb);\n\
             \x20           v[1] = _a1 + (double)_i1 * _s1;\n\
             \x20           v[2] = causa_fc7(&_c7, 1, (const double[]){v[1]});\n\
             \x20       }\n\
             \x20   }\n\
             \x20   v[3] = ((const double[]){v[2], 2.0})[causa_fn_pos(v[0], 2, jb)];\n\
             \x20   if ((v[3] > 0.0 ? 1.0 : 0.0) == 0) longjmp(jb, 1);\n"
        );
        let mo = modelica(&fb).unwrap();
        assert!(mo.starts_with(
            "  function 'F@0'\n    input Real 'a0';\n    output Real 'v3';\n  protected\n"
        ));
        for line in [
            "    Real '_a1', '_s1';\n    Integer '_n1';\n",
            "    'v0' := 'a0';\n",
            "    '_n1' := integer(min(max(floor(('v0' - '_a1') / '_s1' + 1e-10) + 1, 0), 10000001));\n",
            "    for '_i1' in 0:'_n1' - 1 loop\n      'v1' := '_a1' + '_i1' * '_s1';\n      'v2' := 'G@1'('v1');\n    end for;\n",
            "    'v3' := ({'v2', 2.0})[integer('v0')];\n",
            "    assert((if 'v3' > 0.0 then 1.0 else 0.0) <> 0, \"positive\");\n",
        ] {
            assert!(mo.contains(line), "{line}\n{mo}");
        }
    }

    #[test]
    fn external_calls_and_unknown_functions_are_refused() {
        let f = solve::Function {
            name: "G".into(),
            n_inputs: 1,
            n_vars: 2,
            outputs: vec![1],
            body: vec![FnStmt::Assign {
                var: 1,
                value: FnExpr::Call {
                    function: "H@0".into(),
                    args: vec![FnExpr::Var(0)],
                },
            }],
            span: None,
            impure: false,
        };
        let mut index = HashMap::new();
        assert!(
            check(&f, &index, JS_EXTERNALS)
                .unwrap_err()
                .contains("`H@0`")
        );
        index.insert("H".to_owned(), 0);
        assert_eq!(check(&f, &index, JS_EXTERNALS), Ok(()));
        // An impure function whose effects are its callees' (each checked
        // on its own) prints; one with no visible effect, or calling an
        // impure external function the runtime does not implement, not.
        let impure = solve::Function { impure: true, ..f };
        assert_eq!(check(&impure, &index, JS_EXTERNALS), Ok(()));
        let external = |function: &str| solve::Function {
            body: vec![FnStmt::External {
                function: function.into(),
                args: vec![solve::FnExtArg::In {
                    kind: solve::FnExtKind::Integer,
                    dims: vec![],
                    items: vec![FnExpr::Var(0)],
                }],
                result: Some(1),
            }],
            ..impure.clone()
        };
        let draw = external("ModelicaRandom_impureRandom_xorshift1024star");
        assert!(
            check(&draw, &index, JS_EXTERNALS)
                .unwrap_err()
                .contains("effects")
        );
        let set = external("ModelicaRandom_setInternalState_xorshift1024star");
        assert_eq!(check(&set, &index, JS_EXTERNALS), Ok(()));
        let silent = solve::Function {
            body: vec![],
            ..impure.clone()
        };
        assert!(
            check(&silent, &index, JS_EXTERNALS)
                .unwrap_err()
                .contains("effects")
        );
    }

    #[test]
    fn external_calls_print_as_calls_of_the_runtime() {
        // (info, a[2]) := fft(u = {v0, 2}, nu = v0, out a) as fninterp:
        // the outputs' current values (NaN as 0) in, then out.
        let body = vec![FnStmt::External {
            function: "ModelicaFFT_kiss_fftr".into(),
            args: vec![
                solve::FnExtArg::In {
                    kind: solve::FnExtKind::Real,
                    dims: vec![2],
                    items: vec![FnExpr::Var(0), FnExpr::Const(2.0)],
                },
                solve::FnExtArg::In {
                    kind: solve::FnExtKind::Integer,
                    dims: vec![],
                    items: vec![FnExpr::Var(0)],
                },
                solve::FnExtArg::Out {
                    kind: solve::FnExtKind::Real,
                    dims: vec![2],
                    vars: vec![2, 3],
                },
            ],
            result: Some(1),
        }];
        let fb = FunctionBody {
            name: "F".into(),
            n_inputs: 1,
            n_vars: 5,
            outputs: vec![4],
            body: Arc::new(body),
            callees: Arc::new(HashMap::new()),
        };
        assert_eq!(
            js(&fb).unwrap(),
            "  {\n\
             \x20   const _x = [[v[0], 2.0], _extInt(v[0]), [_extNow(v[2]), _extNow(v[3])]];\n\
             \x20   const _r = _ext['ModelicaFFT_kiss_fftr'](_x);\n\
             \x20   [v[2], v[3]] = _extOut(_x[2], 2, 'ModelicaFFT_kiss_fftr');\n\
             \x20   v[1] = _extRet(_r, 'ModelicaFFT_kiss_fftr');\n\
             \x20 }\n"
        );
        let other = FunctionBody {
            body: Arc::new(vec![FnStmt::External {
                function: "ModelicaStreams_print".into(),
                args: vec![],
                result: None,
            }]),
            ..fb
        };
        assert!(js(&other).unwrap_err().contains("ModelicaStreams_print"));
    }
}
