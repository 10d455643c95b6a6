//! The solve phase: hybrid DAE → Solver IR.
//!
//! Input: a [`dae::Dae`] (index ≤ 1, with its BLT blocks). Output: a
//! [`solve::Model`] from [`lower`], or diagnostics (`ES…`).
//!
//! - When every BLT block is solved explicitly, the model gets the
//!   explicit ODE form: the right-hand side evaluates the blocks in causal
//!   order and stores `der(x)`; the algebraics program does the same and
//!   stores the algebraic variables. Otherwise (algebraic loops, equations
//!   not linear in their unknown) it gets the linear-implicit residual form
//!   over `[x; y]`, one row per equation, which the BDF integrators solve
//!   with the mass matrix derived by AD.
//! - Each event-generating relation of the DAE (MLS 8.5) is a
//!   [`solve::Relation::Event`] naming its zero crossing `a - b`.
//! - `when` conditions become internal discretes `$when…`; a branch is
//!   active when its condition becomes true (`c and not pre(c)`, MLS 8.3.5)
//!   and no earlier branch is. `sample(...)` reads an indicator discrete the
//!   simulator sets on the first pass of event iteration; `initial()` reads
//!   `$initial`, true only in the first pass of the initial event.
//! - Outputs: `der(x)` of every state, every alias and every parameter, so
//!   results hold all variables by Modelica name.
//!
//! Invariants:
//! - No IO; failures are diagnostics with the span of the equation.
//! - Depends only on `causa-base` and `causa-ir`.

mod external;
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast::{self, BinaryOp as AstOp};
use causa_ir::dae::{self, Role};
use causa_ir::flat::Expr;
use causa_ir::solve::{
    self, BinaryOp, CmpOp, DaeForm, Inst, OdeForm, Op, Program, Reg, Relation, Slot, UnaryOp,
};
use std::cell::RefCell;
use std::collections::{HashMap, HashSet};

/// Options of [`lower`].
#[derive(Clone, Debug, Default)]
pub struct Config {
    /// Emit the residual form even when the ODE form is possible.
    pub force_dae: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Access {
    X(u32),
    Y(u32),
    P(u32),
    D(u32),
    Const(f64),
}

/// How algebraics and derivatives are read in a program.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// From registers computed earlier in the same program (ODE form).
    Causal,
    /// From the `y` and `xdot` slots.
    Loads,
    /// The residual form over `[x; y_r]`: the first `n` algebraics (the
    /// unknowns of algebraic loops) and `xdot` from their slots, the other
    /// algebraics from registers computed earlier in BLT order.
    Mixed(u32),
}

struct Names {
    access: HashMap<String, Access>,
    /// State name → index, for `der(x)`.
    states: HashMap<String, u32>,
    /// States whose derivative the residual form reads through an
    /// algebraic unknown `w = der(x)` (index into `y`): their derivatives
    /// enter an algebraic loop with a coefficient that is not constant.
    der_unknowns: HashMap<String, u32>,
    zero_crossings: Vec<Expr>,
    samples: Vec<(Expr, u32)>,
    initial: u32,
    /// The discrete `terminal()` reads, when the model uses it.
    terminal: Option<u32>,
    /// External functions and objects the programs call (`external.rs`).
    externals: external::Externals,
    /// The expressions `delay` delays, each with the `delayMax` (or the
    /// `delayTime`) of every call (see [`solve::Delays`]).
    delays: RefCell<Vec<DelayEntry>>,
    /// The compiled functions with effects (MLS 12.3): their callables
    /// take the guard of the call as a leading argument
    /// ([`solve::Function::impure`]).
    impure: HashSet<String>,
}

struct DelayEntry {
    expr: Expr,
    limits: Vec<Expr>,
    /// The `delayTime` of every call.
    times: Vec<Expr>,
    span: Option<Span>,
}

impl Names {
    /// The index of the delayed expression `x` (MLS 3.7.4.1), recording
    /// the largest delay `limit` a call of it asks for.
    fn delay_index(&self, x: &Expr, time: &Expr, limit: &Expr, span: Option<Span>) -> usize {
        let mut delays = self.delays.borrow_mut();
        let k = match delays.iter().position(|e| &e.expr == x) {
            Some(k) => k,
            None => {
                delays.push(DelayEntry {
                    expr: x.clone(),
                    limits: Vec::new(),
                    times: Vec::new(),
                    span,
                });
                delays.len() - 1
            }
        };
        delays[k].limits.push(limit.clone());
        delays[k].times.push(time.clone());
        k
    }
}

struct Emitter<'n> {
    program: Program,
    names: &'n Names,
    mode: Mode,
    /// Causal mode: unknown (`v` or `der(x)`) → register.
    computed: HashMap<String, Reg>,
    span: Option<Span>,
    no_event: usize,
    /// Whether the value being emitted is used (the `when` branch that
    /// assigns it is active); the guard calls of functions with effects
    /// get, since programs evaluate both sides of a `select`.
    guard: Option<Reg>,
    /// Loads of these discrete slots read the register instead (the
    /// values initial equations give discretes at the initial event).
    d_override: HashMap<u32, Reg>,
    /// The event update computes these algebraics from their explicit
    /// solutions where it reads them (they depend on discrete variables the
    /// update may just have changed), instead of loading the values from
    /// before the event; `inline_memo` holds those computed since the last
    /// change of a discrete value.
    inline_alg: Option<&'n HashMap<String, &'n Expr>>,
    inline_memo: HashMap<String, Reg>,
    /// The homotopy parameter λ, in the whole initialization system only:
    /// `homotopy(actual, simplified)` is `λ·actual + (1 - λ)·simplified`
    /// there (MLS 3.7.4.4), `actual` everywhere else.
    lambda: Option<Reg>,
}

impl<'n> Emitter<'n> {
    fn new(name: &str, n_out: usize, names: &'n Names, mode: Mode) -> Emitter<'n> {
        Emitter {
            program: Program::new(name, n_out as u32),
            names,
            mode,
            computed: HashMap::new(),
            span: None,
            no_event: 0,
            guard: None,
            d_override: HashMap::new(),
            inline_alg: None,
            inline_memo: HashMap::new(),
            lambda: None,
        }
    }

    fn push(&mut self, op: Op) -> Reg {
        let r = Reg(self.program.insts.len() as u32);
        self.program.insts.push(Inst {
            op,
            span: self.span,
        });
        r
    }

    fn c(&mut self, v: f64) -> Reg {
        self.push(Op::Const(v))
    }

    fn load(&mut self, slot: Slot, index: u32) -> Reg {
        if slot == Slot::D
            && let Some(&r) = self.d_override.get(&index)
        {
            return r;
        }
        self.push(Op::Load { slot, index })
    }

    fn store(&mut self, index: usize, src: Reg) {
        self.push(Op::Store {
            index: index as u32,
            src,
        });
    }

    fn bin(&mut self, op: BinaryOp, a: Reg, b: Reg) -> Reg {
        self.push(Op::Binary(op, a, b))
    }

    fn un(&mut self, op: UnaryOp, a: Reg) -> Reg {
        self.push(Op::Unary(op, a))
    }

    fn name(&mut self, name: &str) -> Result<Reg, String> {
        if name == "time" {
            return Ok(self.load(Slot::Time, 0));
        }
        if let Some(&r) = self.computed.get(name) {
            return Ok(r);
        }
        if let Some(&r) = self.inline_memo.get(name) {
            return Ok(r);
        }
        if let Some(solution) = self.inline_alg.and_then(|m| m.get(name)) {
            let r = self.expr(solution)?;
            self.inline_memo.insert(name.to_owned(), r);
            return Ok(r);
        }
        match self.names.access.get(name) {
            Some(Access::X(i)) => Ok(self.load(Slot::X, *i)),
            Some(Access::Y(i)) => match self.mode {
                Mode::Causal => Err(format!("`{name}` is used before it is computed")),
                Mode::Mixed(n) if *i >= n => Err(format!("`{name}` is used before it is computed")),
                _ => Ok(self.load(Slot::Y, *i)),
            },
            Some(Access::P(i)) => Ok(self.load(Slot::P, *i)),
            Some(Access::D(i)) => Ok(self.load(Slot::D, *i)),
            Some(Access::Const(v)) => Ok(self.c(*v)),
            None => Err(format!("unknown variable `{name}`")),
        }
    }

    /// `pre(v)`: in every program the `d` slot holds the values before the
    /// current event iteration pass.
    fn pre_name(&mut self, name: &str) -> Result<Reg, String> {
        match self.names.access.get(name) {
            Some(Access::D(i)) => Ok(self.load(Slot::D, *i)),
            _ => {
                // The value before the event: neither computed here nor
                // from this event's discrete values (`inline_alg`).
                let saved = self.computed.remove(name);
                let inline = self.inline_alg.take();
                let memo = std::mem::take(&mut self.inline_memo);
                let r = self.name(name);
                self.inline_memo = memo;
                self.inline_alg = inline;
                if let Some(s) = saved {
                    self.computed.insert(name.to_owned(), s);
                }
                r
            }
        }
    }

    fn der(&mut self, name: &str) -> Result<Reg, String> {
        let key = format!("der({name})");
        if let Some(&r) = self.computed.get(&key) {
            return Ok(r);
        }
        let Some(&i) = self.names.states.get(name) else {
            return Err(format!("`der({name})` of a variable that is not a state"));
        };
        if let (Mode::Mixed(_), Some(&w)) = (self.mode, self.names.der_unknowns.get(name)) {
            return Ok(self.load(Slot::Y, w));
        }
        if self.mode == Mode::Causal {
            return Err(format!("`{key}` is used before it is computed"));
        }
        Ok(self.load(Slot::Xdot, i))
    }

    fn expr(&mut self, e: &Expr) -> Result<Reg, String> {
        Ok(match e {
            Expr::Integer(i) => self.c(*i as f64),
            Expr::Real(r) => self.c(*r),
            Expr::Bool(b) => self.c(if *b { 1.0 } else { 0.0 }),
            Expr::Ref(_) => {
                let name = causa_dae_name(e).ok_or_else(|| format!("the reference `{e}`"))?;
                self.name(name)?
            }
            Expr::Unary { op, operand } => {
                let a = self.expr(operand)?;
                match op {
                    ast::UnaryOp::Not => self.un(UnaryOp::Not, a),
                    ast::UnaryOp::Minus | ast::UnaryOp::ElemMinus => self.un(UnaryOp::Neg, a),
                    ast::UnaryOp::Plus | ast::UnaryOp::ElemPlus => a,
                }
            }
            Expr::Binary { op, lhs, rhs } => {
                let cmp = match op {
                    AstOp::Lt => Some(CmpOp::Lt),
                    AstOp::Le => Some(CmpOp::Le),
                    AstOp::Gt => Some(CmpOp::Gt),
                    AstOp::Ge => Some(CmpOp::Ge),
                    AstOp::Eq => Some(CmpOp::Eq),
                    AstOp::Ne => Some(CmpOp::Ne),
                    _ => None,
                };
                if let Some(cmp) = cmp {
                    let relation = match self.names.zero_crossings.iter().position(|z| z == e) {
                        Some(z) if self.no_event == 0 => Relation::Event(z as u32),
                        _ => Relation::NoEvent,
                    };
                    let a = self.expr(lhs)?;
                    let b = self.expr(rhs)?;
                    return Ok(self.push(Op::Compare {
                        op: cmp,
                        a,
                        b,
                        relation,
                    }));
                }
                if matches!(op, AstOp::Pow | AstOp::ElemPow)
                    && let Expr::Integer(n) = rhs.as_ref()
                    && n.unsigned_abs() <= 64
                {
                    let a = self.expr(lhs)?;
                    return Ok(self.push(Op::PowI(a, *n as i32)));
                }
                let a = self.expr(lhs)?;
                let b = self.expr(rhs)?;
                let op = match op {
                    AstOp::Or => BinaryOp::Or,
                    AstOp::And => BinaryOp::And,
                    AstOp::Add | AstOp::ElemAdd => BinaryOp::Add,
                    AstOp::Sub | AstOp::ElemSub => BinaryOp::Sub,
                    AstOp::Mul | AstOp::ElemMul => BinaryOp::Mul,
                    AstOp::Div | AstOp::ElemDiv => BinaryOp::Div,
                    _ => BinaryOp::Pow,
                };
                self.bin(op, a, b)
            }
            Expr::If {
                branches,
                else_value,
            } => {
                let mut acc = self.expr(else_value)?;
                for (c, v) in branches.iter().rev() {
                    let c = self.expr(c)?;
                    let v = self.expr(v)?;
                    acc = self.push(Op::Select {
                        cond: c,
                        a: v,
                        b: acc,
                    });
                }
                acc
            }
            Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } => self.builtin(e, function, arguments)?,
            Expr::Call {
                function,
                builtin: false,
                arguments,
                ..
            } => self.external_call(function, arguments)?,
            other => return Err(format!("the expression `{other}`")),
        })
    }

    /// A call of an external function: objects as their handles (MLS 12.9).
    fn external_call(&mut self, function: &str, args: &[Expr]) -> Result<Reg, String> {
        let mut regs = Vec::with_capacity(args.len() + 1);
        if solve::split_callable(function).is_some_and(|(f, _)| self.names.impure.contains(f)) {
            let g = match self.guard {
                Some(g) => g,
                None => self.c(1.0),
            };
            regs.push(g);
        }
        for a in args {
            regs.push(match self.names.externals.try_object(a, self.span)? {
                Some(handle) => self.c(handle),
                None => self.expr(a)?,
            });
        }
        let function = self
            .names
            .externals
            .function(function, regs.len(), self.span);
        Ok(self.push(Op::Call {
            function,
            args: regs,
        }))
    }

    fn builtin(&mut self, call: &Expr, function: &str, args: &[Expr]) -> Result<Reg, String> {
        let unary = UnaryOp::of_builtin(function);
        if let (Some(op), [a]) = (unary, args) {
            let a = self.expr(a)?;
            return Ok(self.un(op, a));
        }
        let binary = BinaryOp::of_builtin(function);
        if let (Some(op), [a, b]) = (binary, args) {
            let a = self.expr(a)?;
            let b = self.expr(b)?;
            return Ok(self.bin(op, a, b));
        }
        match (function, args) {
            ("der", [x]) => {
                let name = causa_dae_name(x).ok_or_else(|| format!("`der({x})`"))?;
                self.der(name)
            }
            ("pre", [x]) => {
                let name = causa_dae_name(x).ok_or_else(|| format!("`pre({x})`"))?;
                self.pre_name(name)
            }
            ("edge", [x]) => {
                let name = causa_dae_name(x).ok_or_else(|| format!("`edge({x})`"))?;
                let b = self.name(name)?;
                let p = self.pre_name(name)?;
                let np = self.un(UnaryOp::Not, p);
                Ok(self.bin(BinaryOp::And, b, np))
            }
            ("change", [x]) => {
                let name = causa_dae_name(x).ok_or_else(|| format!("`change({x})`"))?;
                let a = self.name(name)?;
                let b = self.pre_name(name)?;
                Ok(self.push(Op::Compare {
                    op: CmpOp::Ne,
                    a,
                    b,
                    relation: Relation::NoEvent,
                }))
            }
            ("noEvent", [x]) => {
                self.no_event += 1;
                let r = self.expr(x);
                self.no_event -= 1;
                r
            }
            ("homotopy", [x, s]) if self.lambda.is_some() => {
                let lambda = self.lambda.expect("checked");
                let a = self.expr(x)?;
                let b = self.expr(s)?;
                // b + λ (a - b)
                let d = self.bin(BinaryOp::Sub, a, b);
                let t = self.bin(BinaryOp::Mul, lambda, d);
                Ok(self.bin(BinaryOp::Add, b, t))
            }
            ("smooth", [_, x]) | ("homotopy", [x, _]) => self.expr(x),
            ("semiLinear", [x, a, b]) => {
                let xv = self.expr(x)?;
                let zero = self.c(0.0);
                let relation = Relation::NoEvent;
                let c = self.push(Op::Compare {
                    op: CmpOp::Ge,
                    a: xv,
                    b: zero,
                    relation,
                });
                let a = self.expr(a)?;
                let b = self.expr(b)?;
                let xa = self.bin(BinaryOp::Mul, xv, a);
                let xb = self.bin(BinaryOp::Mul, xv, b);
                Ok(self.push(Op::Select {
                    cond: c,
                    a: xa,
                    b: xb,
                }))
            }
            // MLS 3.7.4.1: `expr(time - delayTime)` from the simulator's
            // history of `expr` (see `solve::Delays`).
            ("delay", [x, dt, rest @ ..]) if rest.len() <= 1 => {
                let limit = rest.first().unwrap_or(dt);
                let k = self.names.delay_index(x, dt, limit, self.span);
                let k = self.c(k as f64);
                let t = self.load(Slot::Time, 0);
                let dt = self.expr(dt)?;
                let max = match rest.first() {
                    Some(m) => self.expr(m)?,
                    None => self.c(f64::INFINITY),
                };
                let x = self.expr(x)?;
                let function = self
                    .names
                    .externals
                    .function(solve::DELAY_FUNCTION, 5, self.span);
                Ok(self.push(Op::Call {
                    function,
                    args: vec![k, t, dt, max, x],
                }))
            }
            ("initial", []) => Ok(self.load(Slot::D, self.names.initial)),
            ("terminal", []) => match self.names.terminal {
                Some(d) => Ok(self.load(Slot::D, d)),
                None => Ok(self.c(0.0)),
            },
            ("sample", _) => match self.names.samples.iter().find(|(s, _)| s == call) {
                Some(&(_, d)) => Ok(self.load(Slot::D, d)),
                None => Err("a `sample` outside a when condition".into()),
            },
            (f, _) => Err(format!("the builtin `{f}` with {} arguments", args.len())),
        }
    }
}

fn causa_dae_name(e: &Expr) -> Option<&str> {
    match e {
        Expr::Ref(r) if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() => {
            Some(&r.parts[0].name)
        }
        _ => None,
    }
}

fn var(name: &str, start: f64, nominal: Option<f64>, span: Span) -> solve::Variable {
    solve::Variable {
        name: name.to_owned(),
        start,
        nominal: nominal
            .filter(|n| *n != 0.0 && n.is_finite())
            .unwrap_or(1.0),
        span: Some(span),
    }
}

/// Whether an equation reads the derivative of a state that `keep` says
/// is read from `xdot` (a differential row).
/// Per algebraic of the residual form: is it a time derivative (see
/// [`DaeForm::derivative_unknowns`]): a dummy derivative, which the DAE
/// names `der(x)` (`der(der(x))` for order 2; `'der(x)'` read back from
/// Base Modelica text, [`dae::is_derivative_name`]), or `$der.x`. Empty when
/// there is none.
fn derivative_unknowns(algebraics: &[solve::Variable]) -> Vec<bool> {
    let marks: Vec<bool> = algebraics
        .iter()
        .map(|v| dae::is_derivative_name(&v.name) || v.name.starts_with("$der."))
        .collect();
    if marks.contains(&true) {
        marks
    } else {
        Vec::new()
    }
}

fn reads_der_of(e: &dae::Equation, keep: &dyn Fn(&str) -> bool) -> bool {
    let mut found = false;
    for side in [&e.lhs, &e.rhs] {
        walk(side, &mut |s| {
            if let Expr::Call {
                function,
                arguments,
                ..
            } = s
                && function == "der"
            {
                found |= arguments.first().and_then(causa_dae_name).is_none_or(keep);
            }
        });
    }
    found
}

/// Whether `e` is affine in the state derivatives with constant
/// coefficients (`known` names the parameters and constants): sums,
/// differences and negations of such terms, products and quotients of one
/// by an expression of known values.
fn der_affine(e: &Expr, known: &dyn Fn(&str) -> bool) -> bool {
    fn has_der(e: &Expr) -> bool {
        let mut found = false;
        walk(e, &mut |s| {
            found |= matches!(s, Expr::Call { function, .. } if function == "der");
        });
        found
    }
    fn constant(e: &Expr, known: &dyn Fn(&str) -> bool) -> bool {
        let mut ok = true;
        walk(e, &mut |s| match s {
            Expr::Ref(_) => ok &= causa_dae_name(s).is_some_and(known),
            Expr::Call { function, .. } => {
                ok &= !matches!(function.as_str(), "der" | "pre" | "sample" | "initial")
            }
            _ => {}
        });
        ok
    }
    if !has_der(e) {
        return true;
    }
    match e {
        Expr::Call { function, .. } if function == "der" => true,
        Expr::Unary {
            op:
                ast::UnaryOp::Minus
                | ast::UnaryOp::Plus
                | ast::UnaryOp::ElemMinus
                | ast::UnaryOp::ElemPlus,
            operand,
        } => der_affine(operand, known),
        Expr::Binary { op, lhs, rhs } => match op {
            ast::BinaryOp::Add
            | ast::BinaryOp::Sub
            | ast::BinaryOp::ElemAdd
            | ast::BinaryOp::ElemSub => der_affine(lhs, known) && der_affine(rhs, known),
            ast::BinaryOp::Mul | ast::BinaryOp::ElemMul => {
                (!has_der(lhs) && constant(lhs, known) && der_affine(rhs, known))
                    || (!has_der(rhs) && constant(rhs, known) && der_affine(lhs, known))
            }
            ast::BinaryOp::Div | ast::BinaryOp::ElemDiv => {
                !has_der(rhs) && constant(rhs, known) && der_affine(lhs, known)
            }
            _ => false,
        },
        _ => false,
    }
}

/// The explicit assignments `(unknown, equation, solution)` of a BLT
/// block in evaluation order: a solved block's one, or the torn unknowns
/// of a loop (computed from its tearing variables; none in the ODE form,
/// which has no loops).
fn assignments(b: &dae::Block) -> Vec<(&String, usize, &Expr)> {
    match b {
        dae::Block::Solved {
            unknown,
            equation,
            solution,
        } => vec![(unknown, *equation, solution)],
        dae::Block::Implicit { torn, .. } => torn
            .iter()
            .map(|t| (&t.unknown, t.equation, &t.solution))
            .collect(),
    }
}

fn fail(message: String, span: Span) -> Diagnostic {
    Diagnostic::error(codes::ES001, message, span)
}

/// Discrete variables whose equation outside `when` reads only other
/// discrete values, parameters and constants (a friction element's
/// `locked = not free and not (pre(mode) == Forward or startForward or
/// ...)`), for `Model::discrete_refresh`: name, slot, value, span. Left
/// out: those whose previous value the model reads (`pre`, `edge`,
/// `change`, a `when` condition's edge), which must stay the previous
/// pass's value for the next one.
fn pure_discretes<'d>(d: &'d dae::Dae, names: &Names) -> Vec<(String, u32, &'d Expr, Span)> {
    let remembered: HashSet<String> = {
        let mut out = HashSet::new();
        let mut see = |e: &Expr, all: bool| {
            walk(e, &mut |x| match x {
                Expr::Call {
                    function,
                    arguments,
                    ..
                } if matches!(function.as_str(), "pre" | "edge" | "change") => {
                    for a in arguments {
                        walk(a, &mut |y| {
                            if let Some(n) = causa_dae_name(y) {
                                out.insert(n.to_owned());
                            }
                        });
                    }
                }
                _ if all => {
                    if let Some(n) = causa_dae_name(x) {
                        out.insert(n.to_owned());
                    }
                }
                _ => {}
            });
        };
        for e in d
            .equations
            .iter()
            .chain(&d.discrete_equations)
            .chain(&d.initial_equations)
        {
            see(&e.lhs, false);
            see(&e.rhs, false);
        }
        for w in &d.whens {
            for b in &w.branches {
                see(&b.condition, true);
                for a in &b.actions {
                    match a {
                        dae::WhenAction::Assign { value, .. }
                        | dae::WhenAction::Reinit { value, .. } => see(value, false),
                        dae::WhenAction::Assert { condition, .. } => see(condition, false),
                        dae::WhenAction::Terminate { .. } => {}
                    }
                }
            }
        }
        out
    };
    d.discrete_equations
        .iter()
        .filter_map(|e| {
            let name = causa_dae_name(&e.lhs)?;
            let Some(&Access::D(slot)) = names.access.get(name) else {
                return None;
            };
            if remembered.contains(name) {
                return None;
            }
            let mut pure = true;
            walk(&e.rhs, &mut |x| {
                if let Some(n) = causa_dae_name(x) {
                    pure &= n != name
                        && matches!(
                            names.access.get(n),
                            Some(Access::D(_) | Access::P(_) | Access::Const(_))
                        );
                }
            });
            pure.then(|| (name.to_owned(), slot, &e.rhs, e.span))
        })
        .collect()
}

/// Lowers a DAE to the Solver IR.
pub fn lower(d: &dae::Dae, config: &Config) -> Result<solve::Model, Vec<Diagnostic>> {
    let mut diagnostics = Vec::new();
    let mut states = Vec::new();
    let mut algebraics = Vec::new();
    let mut parameters = Vec::new();
    let mut discretes = Vec::new();
    let mut access = HashMap::new();
    let mut state_index = HashMap::new();
    let values: HashMap<&str, f64> = d
        .variables
        .iter()
        .filter_map(|v| v.value.map(|x| (v.name.as_str(), x)))
        .collect();
    // Initial equations `x = e(parameters)` give start values (MLS 8.6);
    // the others form the initialization system the simulator solves.
    let mut initial_starts: HashMap<String, f64> = HashMap::new();
    let mut initial_residuals: Vec<&dae::Equation> = Vec::new();
    // Their indices in `initial_equations`.
    let mut initial_residual_index: Vec<usize> = Vec::new();
    // The initial equations of discretes, as causa-dae decided them
    // (`Initialization::discrete_equations`, MLS 8.6): a value known from
    // the parameters is the discrete's start; one only known at
    // initialization is computed then, and `v` (and its `pre`, since no
    // when-equation is active before the initial event) takes it.
    let mut initial_discretes: Vec<(String, &Expr, Span)> = Vec::new();
    for (k, e) in d.initial_equations.iter().enumerate() {
        if let Some(i) = d
            .initialization
            .discrete_equations
            .iter()
            .find(|i| i.equation == k)
        {
            let value = if i.value_on_left { &e.lhs } else { &e.rhs };
            match eval(value, &values) {
                Ok(v) => {
                    initial_starts.insert(i.variable.clone(), v);
                }
                Err(_) => initial_discretes.push((i.variable.clone(), value, e.span)),
            }
            continue;
        }
        // A state's `x = e(parameters)` is its start value.
        let solved = [(&e.lhs, &e.rhs), (&e.rhs, &e.lhs)]
            .into_iter()
            .find_map(|(a, b)| {
                let name = causa_dae_name(a)?;
                let v = d.try_variable(name)?;
                if v.role != Role::State
                    || v.fixed == Some(true)
                    || initial_starts.contains_key(name)
                {
                    return None;
                }
                let value = eval(b, &values).ok()?;
                Some((name.to_owned(), value))
            });
        match solved {
            Some((n, v)) => {
                initial_starts.insert(n, v);
            }
            None => {
                initial_residuals.push(e);
                initial_residual_index.push(k);
            }
        }
    }
    // The residual form keeps as unknowns only the algebraics of algebraic
    // loops (implicit blocks), numbered first; the others are computed in
    // BLT order inside the programs (`Mode::Mixed`).
    let explicit = !config.force_dae
        && d.blocks
            .iter()
            .all(|b| matches!(b, dae::Block::Solved { .. }));
    let mixed = !explicit && !config.force_dae;
    let looped: HashSet<&str> = if mixed {
        d.blocks
            .iter()
            .filter_map(|b| match b {
                dae::Block::Implicit { unknowns, torn, .. } => Some(
                    unknowns
                        .iter()
                        .filter(move |u| !torn.iter().any(|t| &t.unknown == *u)),
                ),
                dae::Block::Solved { .. } => None,
            })
            .flatten()
            .map(String::as_str)
            // A state's derivative is read from `xdot`; a dummy derivative
            // (an algebraic named `der(x)`) is an unknown like the others.
            .filter(|u| d.try_variable(u).is_some_and(|v| v.role == Role::Algebraic))
            .collect()
    } else {
        HashSet::new()
    };
    let in_loop = |v: &dae::Variable| v.role == Role::Algebraic && looped.contains(v.name.as_str());
    let ordered = d
        .variables
        .iter()
        .filter(|v| in_loop(v))
        .chain(d.variables.iter().filter(|v| !in_loop(v)));
    for v in ordered {
        let start = initial_starts
            .get(&v.name)
            .copied()
            .or(v.start_value)
            .unwrap_or(0.0);
        match v.role {
            Role::State => {
                let i = states.len() as u32;
                access.insert(v.name.clone(), Access::X(i));
                state_index.insert(v.name.clone(), i);
                states.push(var(&v.name, start, v.nominal, v.span));
            }
            Role::Algebraic => {
                access.insert(v.name.clone(), Access::Y(algebraics.len() as u32));
                algebraics.push(var(&v.name, start, v.nominal, v.span));
            }
            Role::Discrete => {
                access.insert(v.name.clone(), Access::D(discretes.len() as u32));
                discretes.push(var(&v.name, start, None, v.span));
            }
            Role::Parameter => {
                if let Some(value) = v.value {
                    access.insert(v.name.clone(), Access::P(parameters.len() as u32));
                    parameters.push(var(&v.name, value, None, v.span));
                }
            }
            Role::Constant => {
                if let Some(value) = v.value {
                    access.insert(v.name.clone(), Access::Const(value));
                }
            }
        }
    }
    // Derivatives that are unknowns of algebraic loops and enter them with
    // a coefficient that is not constant (`C(v)·der(v)`, `if on then
    // der(x) else 0`, `der(x)·der(y)`): read through algebraic unknowns
    // `w = der(x)` with the rows `xdot - w = 0`, so the mass matrix stays
    // constant (the integrators take `M = ∂F/∂xdot` once).
    let mut der_unknowns: HashMap<String, u32> = HashMap::new();
    if mixed {
        let is_known = |n: &str| {
            d.try_variable(n)
                .is_some_and(|v| matches!(v.role, Role::Parameter | Role::Constant))
        };
        let mut chosen: Vec<String> = Vec::new();
        for b in &d.blocks {
            let dae::Block::Implicit {
                unknowns,
                equations,
                torn,
            } = b
            else {
                continue;
            };
            let ders: HashSet<&str> = unknowns
                .iter()
                .filter_map(|u| u.strip_prefix("der(").and_then(|u| u.strip_suffix(')')))
                .filter(|x| state_index.contains_key(*x))
                .collect();
            if ders.is_empty() {
                continue;
            }
            for &k in equations {
                if torn.iter().any(|t| t.equation == k) {
                    continue;
                }
                let e = &d.equations[k];
                let affine = der_affine(&e.lhs, &is_known) && der_affine(&e.rhs, &is_known);
                if affine {
                    continue;
                }
                for side in [&e.lhs, &e.rhs] {
                    walk(side, &mut |x| {
                        if let Expr::Call {
                            function,
                            arguments,
                            ..
                        } = x
                            && function == "der"
                            && let Some(n) = arguments.first().and_then(causa_dae_name)
                            && ders.contains(n)
                            && !chosen.iter().any(|c| c == n)
                        {
                            chosen.push(n.to_owned());
                        }
                    });
                }
            }
        }
        if !chosen.is_empty() {
            // Numbered right after the loops' algebraics, before the
            // algebraics computed in BLT order.
            let at = looped.len() as u32;
            let k = chosen.len() as u32;
            for a in access.values_mut() {
                if let Access::Y(i) = a
                    && *i >= at
                {
                    *i += k;
                }
            }
            for (c, x) in chosen.iter().enumerate() {
                let state = &states[state_index[x.as_str()] as usize];
                let w = solve::Variable {
                    name: format!("$der.{x}"),
                    start: 0.0,
                    nominal: state.nominal,
                    span: state.span,
                };
                algebraics.insert(at as usize + c, w);
                der_unknowns.insert(x.clone(), at + c as u32);
            }
        }
    }
    let mut when_conds = Vec::new();
    for (w, when) in d.whens.iter().enumerate() {
        for (k, b) in when.branches.iter().enumerate() {
            when_conds.push(discretes.len() as u32);
            discretes.push(var(&format!("$when{w}.{k}"), 0.0, None, b.span));
        }
    }
    // Run-time checks (MLS 8.3.7, 8.3.8): each `assert`/`terminate` of a
    // `when` sets a flag (a discrete variable) in the event update; the
    // `assert` equations are checked from the continuous values.
    let mut assertions: Vec<solve::Assertion> = Vec::new();
    let mut check_flags: HashMap<(usize, usize), u32> = HashMap::new();
    // The flags' slots, in the order of their checks.
    let mut flag_slots: Vec<u32> = Vec::new();
    for (k, b) in d.whens.iter().flat_map(|w| &w.branches).enumerate() {
        for (i, a) in b.actions.iter().enumerate() {
            let (kind, message, span) = match a {
                dae::WhenAction::Assert {
                    level,
                    message,
                    span,
                    ..
                } => (assertion_kind(*level), message, span),
                dae::WhenAction::Terminate { message, span } => {
                    (solve::AssertionKind::Terminate, message, span)
                }
                _ => continue,
            };
            check_flags.insert((k, i), discretes.len() as u32);
            flag_slots.push(discretes.len() as u32);
            discretes.push(var(
                &format!("$check{}", assertions.len()),
                0.0,
                None,
                *span,
            ));
            assertions.push(solve::Assertion {
                kind,
                message: message.clone(),
                span: Some(*span),
                continuous: false,
                checked: true,
            });
        }
    }
    let mut samples = Vec::new();
    let mut time_events = Vec::new();
    for (k, s) in d.samples.iter().enumerate() {
        let ind = discretes.len() as u32;
        discretes.push(var(&format!("$sample{k}"), 0.0, None, s.span));
        samples.push((s.call.clone(), ind));
        time_events.push(solve::TimeEvent {
            start: s.start,
            interval: Some(s.interval),
            indicator: Some(ind),
            span: Some(s.span),
        });
    }
    let initial = discretes.len() as u32;
    discretes.push(var("$initial", 1.0, None, d.span));
    // `terminal()` (MLS 3.7.5): a discrete the simulator raises for one last
    // event iteration at the end of the run; kept by the update program.
    let terminal = uses_terminal(d).then(|| {
        discretes.push(var("$terminal", 0.0, None, d.span));
        (discretes.len() - 1) as u32
    });
    let names = Names {
        access,
        states: state_index,
        der_unknowns,
        zero_crossings: d
            .zero_crossings
            .iter()
            .map(|z| z.relation.clone())
            .collect(),
        samples,
        terminal,
        initial,
        externals: external::Externals::default(),
        delays: RefCell::new(Vec::new()),
        impure: d
            .functions
            .iter()
            .filter(|f| f.impure)
            .map(|f| f.name.clone())
            .collect(),
    };
    let (nx, ny, nd) = (states.len(), algebraics.len(), discretes.len());
    let nr = if mixed {
        looped.len() + names.der_unknowns.len()
    } else {
        ny
    };

    let mut guard = |r: Result<(), String>, span: Span| {
        if let Err(m) = r {
            diagnostics.push(fail(
                format!("{m} is not supported by the solver lowering yet"),
                span,
            ));
        }
    };
    // The causal sequence, for the ODE form.
    let causal = |name: &str,
                  n_out: usize,
                  store_alg: bool,
                  mode: Mode,
                  guard: &mut dyn FnMut(Result<(), String>, Span)| {
        let mut em = Emitter::new(name, n_out, &names, mode);
        for b in &d.blocks {
            for (unknown, equation, solution) in assignments(b) {
                let span = d.equations[equation].span;
                em.span = Some(span);
                match em.expr(solution) {
                    Ok(r) => {
                        em.computed.insert(unknown.clone(), r);
                    }
                    Err(m) => guard(Err(m), span),
                }
            }
        }
        em.span = None;
        let keys: Vec<String> = if store_alg {
            algebraics.iter().map(|v| v.name.clone()).collect()
        } else {
            states.iter().map(|v| format!("der({})", v.name)).collect()
        };
        for (i, k) in keys.iter().enumerate() {
            if let Some(&r) = em.computed.get(k) {
                em.store(i, r);
            } else if let (Mode::Mixed(n), true) = (mode, store_alg && i < nr) {
                // An unknown of the residual form: as given.
                debug_assert_eq!(n as usize, nr);
                let r = em.load(Slot::Y, i as u32);
                em.store(i, r);
            }
        }
        em.program
    };
    let (ode, dae_form) = if explicit {
        let rhs = causal("rhs", nx, false, Mode::Causal, &mut guard);
        let alg = causal("algebraics", ny, true, Mode::Causal, &mut guard);
        (
            Some(OdeForm {
                rhs,
                algebraics: alg,
            }),
            None,
        )
    } else if mixed {
        let mode = Mode::Mixed(nr as u32);
        let mut em = Emitter::new("residual", nx + nr, &names, mode);
        let mut differential = Vec::new();
        let mut row = 0;
        for b in &d.blocks {
            match b {
                dae::Block::Solved {
                    unknown,
                    equation,
                    solution,
                } => {
                    let span = d.equations[*equation].span;
                    em.span = Some(span);
                    let r = match em.expr(solution) {
                        Ok(r) => r,
                        Err(m) => {
                            guard(Err(m), span);
                            continue;
                        }
                    };
                    // A differential row `xdot - solution` for a state's
                    // derivative; a dummy derivative (index reduction) is an
                    // algebraic like any other.
                    let state = unknown
                        .strip_prefix("der(")
                        .and_then(|u| u.strip_suffix(')'))
                        .and_then(|x| names.states.get(x));
                    if let Some(&i) = state {
                        let xd = em.load(Slot::Xdot, i);
                        let res = em.bin(BinaryOp::Sub, xd, r);
                        em.store(row, res);
                        row += 1;
                        differential.push(true);
                    }
                    em.computed.insert(unknown.clone(), r);
                }
                dae::Block::Implicit {
                    equations, torn, ..
                } => {
                    // Torn unknowns first, in order, then one row per
                    // residual equation.
                    for t in torn {
                        let span = d.equations[t.equation].span;
                        em.span = Some(span);
                        match em.expr(&t.solution) {
                            Ok(r) => {
                                em.computed.insert(t.unknown.clone(), r);
                            }
                            Err(m) => guard(Err(m), span),
                        }
                    }
                    for &k in equations {
                        if torn.iter().any(|t| t.equation == k) {
                            continue;
                        }
                        let e = &d.equations[k];
                        em.span = Some(e.span);
                        let r = em.expr(&e.lhs).and_then(|a| {
                            let b = em.expr(&e.rhs)?;
                            Ok(em.bin(BinaryOp::Sub, a, b))
                        });
                        match r {
                            Ok(r) => em.store(row, r),
                            Err(m) => guard(Err(m), e.span),
                        }
                        row += 1;
                        differential
                            .push(reads_der_of(e, &|x| !names.der_unknowns.contains_key(x)));
                    }
                }
            }
        }
        // `xdot - w = 0` for the derivatives read through unknowns.
        let mut ws: Vec<(&String, &u32)> = names.der_unknowns.iter().collect();
        ws.sort_by_key(|(_, w)| **w);
        for (x, &w) in ws {
            let xd = em.load(Slot::Xdot, names.states[x.as_str()]);
            let wr = em.load(Slot::Y, w);
            let res = em.bin(BinaryOp::Sub, xd, wr);
            em.store(row, res);
            row += 1;
            differential.push(true);
        }
        if row != nx + nr {
            guard(
                Err(format!(
                    "a residual form with {row} rows for {} unknowns",
                    nx + nr
                )),
                d.span,
            );
        }
        let alg = causal("algebraics", ny, true, mode, &mut guard);
        (
            None,
            Some(DaeForm {
                residual: em.program,
                differential,
                n_residual_algebraics: Some(nr as u32),
                solved_algebraics: Some(alg),
                derivative_unknowns: derivative_unknowns(&algebraics[..nr]),
            }),
        )
    } else {
        let mut em = Emitter::new("residual", nx + ny, &names, Mode::Loads);
        let mut differential = Vec::new();
        if d.equations.len() != nx + ny {
            guard(
                Err(format!(
                    "a residual form with {} equations for {} unknowns",
                    d.equations.len(),
                    nx + ny
                )),
                d.span,
            );
        }
        for (i, e) in d.equations.iter().enumerate() {
            em.span = Some(e.span);
            let r = em.expr(&e.lhs).and_then(|a| {
                let b = em.expr(&e.rhs)?;
                Ok(em.bin(BinaryOp::Sub, a, b))
            });
            match r {
                Ok(r) => em.store(i, r),
                Err(m) => guard(Err(m), e.span),
            }
            differential.push(reads_der_of(e, &|_| true));
        }
        (
            None,
            Some(DaeForm {
                residual: em.program,
                differential,
                n_residual_algebraics: None,
                solved_algebraics: None,
                derivative_unknowns: derivative_unknowns(&algebraics),
            }),
        )
    };

    // Zero crossings.
    let mut zc = Emitter::new(
        "zero_crossings",
        d.zero_crossings.len(),
        &names,
        Mode::Loads,
    );
    for (i, z) in d.zero_crossings.iter().enumerate() {
        zc.span = Some(z.span);
        let r = match &z.relation {
            Expr::Binary { lhs, rhs, .. } => zc.expr(lhs).and_then(|a| {
                let b = zc.expr(rhs)?;
                Ok(zc.bin(BinaryOp::Sub, a, b))
            }),
            other => Err(format!("the relation `{other}`")),
        };
        match r {
            Ok(r) => zc.store(i, r),
            Err(m) => guard(Err(m), z.span),
        }
    }

    // The run-time checks: 1 while each holds. Relations are evaluated as
    // written (no event semantics): the simulator locates where a
    // condition stops holding between events.
    for a in &d.assertions {
        assertions.push(solve::Assertion {
            kind: assertion_kind(a.level),
            message: a.message.clone(),
            span: Some(a.span),
            continuous: true,
            checked: true,
        });
    }
    let mut ck = Emitter::new("assertions", assertions.len(), &names, Mode::Loads);
    ck.no_event = 1;
    let n_flags = flag_slots.len();
    for (i, slot) in flag_slots.into_iter().enumerate() {
        ck.span = assertions[i].span;
        let flag = ck.load(Slot::D, slot);
        let holds = ck.un(UnaryOp::Not, flag);
        ck.store(i, holds);
    }
    for (j, a) in d.assertions.iter().enumerate() {
        let i = n_flags + j;
        ck.span = Some(a.span);
        match ck.expr(&a.condition) {
            Ok(r) => ck.store(i, r),
            Err(_) => {
                // Reported as not checked, never as holding silently.
                assertions[i].checked = false;
                let one = ck.c(1.0);
                ck.store(i, one);
            }
        }
    }

    // The algebraics the event update computes where it reads them: the
    // explicitly solved ones that depend (through others) on a discrete
    // variable, which the same event may change (MLS 8.6: at an event all
    // equations hold at once; a when-equation reading `y = f(r)` must see
    // `r`'s new value, not `y` from before the event).
    let discrete_dependent: HashMap<String, &Expr> = d.discrete_dependent(
        &|n| matches!(names.access.get(n), Some(Access::Y(_))),
        &|n| matches!(names.access.get(n), Some(Access::D(_))),
    );
    let mut up = Emitter::new("update", nx + nd, &names, Mode::Loads);
    up.inline_alg = Some(&discrete_dependent);
    let mut x_new: Vec<Reg> = (0..nx).map(|i| up.load(Slot::X, i as u32)).collect();
    let mut d_new: Vec<Reg> = (0..nd).map(|i| up.load(Slot::D, i as u32)).collect();
    let pure_list = pure_discretes(d, &names);
    let pure_discrete: HashMap<String, &Expr> = pure_list
        .iter()
        .map(|(n, _, e, _)| (n.clone(), *e))
        .collect();
    let discrete_refresh = if pure_list.is_empty() {
        None
    } else {
        let mut em = Emitter::new("discrete_refresh", pure_list.len(), &names, Mode::Loads);
        em.inline_alg = Some(&pure_discrete);
        for (k, (_, _, e, span)) in pure_list.iter().enumerate() {
            em.span = Some(*span);
            match em.expr(e) {
                Ok(r) => em.store(k, r),
                Err(m) => guard(Err(m), *span),
            }
        }
        Some(solve::InitialDiscretes {
            program: em.program,
            slots: pure_list.iter().map(|(_, slot, _, _)| *slot).collect(),
        })
    };
    let mut initial_discretes_program = None;
    if !initial_discretes.is_empty() {
        let order = initial_discrete_order(
            &initial_discretes,
            &discrete_dependent,
            &mut |name, span| {
                guard(
                    Err(format!(
                        "the initial equations of the discrete `{name}` depend on each other"
                    )),
                    span,
                )
            },
        );
        // Before the initialization system: the values from the start
        // values of the states, and every explicitly solved algebraic they
        // read computed where it is read (MLS 8.6: all equations hold at
        // the initialization; the algebraics hold only their start values
        // yet). A noise block's seed is such an algebraic, computed from
        // parameters by the inlined `initialState`: read at its start
        // value 0, every generator was seeded with state 0
        // (NormalNoiseProperties' `variance.mu = u` initialized to 3.0
        // where `u` is 3.59).
        let explicit_algebraics: HashMap<String, &Expr> = d
            .blocks
            .iter()
            .filter_map(|b| match b {
                dae::Block::Solved {
                    unknown, solution, ..
                } if matches!(names.access.get(unknown.as_str()), Some(Access::Y(_))) => {
                    Some((unknown.clone(), solution))
                }
                _ => None,
            })
            .collect();
        let mut pre = Emitter::new("initial_discretes", order.len(), &names, Mode::Loads);
        pre.inline_alg = Some(&explicit_algebraics);
        let mut slots = Vec::with_capacity(order.len());
        for &k in &order {
            let (name, e, span) = &initial_discretes[k];
            pre.span = Some(*span);
            let Some(Access::D(i)) = names.access.get(name.as_str()) else {
                guard(Err(format!("the initial equation of `{name}`")), *span);
                continue;
            };
            match pre.expr(e) {
                Ok(v) => {
                    pre.d_override.insert(*i, v);
                    pre.inline_memo.clear();
                    pre.store(slots.len(), v);
                    slots.push(*i);
                }
                Err(m) => guard(Err(m), *span),
            }
        }
        pre.program.n_out = slots.len() as u32;
        initial_discretes_program = Some(solve::InitialDiscretes {
            program: pre.program,
            slots,
        });
        // At the initial event: again, from the initialized states.
        let is_initial = up.load(Slot::D, initial);
        for &k in &order {
            let (name, e, span) = &initial_discretes[k];
            up.span = Some(*span);
            let Some(Access::D(i)) = names.access.get(name.as_str()) else {
                continue;
            };
            if let Ok(v) = up.expr(e) {
                let cur = d_new[*i as usize];
                let sel = up.push(Op::Select {
                    cond: is_initial,
                    a: v,
                    b: cur,
                });
                d_new[*i as usize] = sel;
                up.d_override.insert(*i, sel);
                up.inline_memo.clear();
            }
        }
    }
    let not_initial = {
        let i = up.load(Slot::D, initial);
        up.un(UnaryOp::Not, i)
    };
    // Discrete equations and when-equations in one data-flow order (MLS 8.6,
    // Appendix B: at an event they all hold together): a discrete equation
    // that reads a variable a `when` assigns sees its new value in the same
    // pass (a transition's `fire` reads the `t_start` its own enabling just
    // set), a `when` whose condition a discrete equation computes comes
    // after it, and a when-equation after the when-equations whose targets
    // it reads.
    let mut offsets = Vec::with_capacity(d.whens.len());
    let mut n_branches = 0;
    for when in &d.whens {
        offsets.push(n_branches);
        n_branches += when.branches.len();
    }
    for unit in d.update_order(&discrete_dependent) {
        match unit {
            dae::UpdatePiece::Equation(ei) => {
                let e = &d.discrete_equations[ei];
                up.span = Some(e.span);
                let Some(Access::D(i)) = causa_dae_name(&e.lhs).and_then(|n| names.access.get(n))
                else {
                    guard(
                        Err(format!("the discrete equation `{} = {}`", e.lhs, e.rhs)),
                        e.span,
                    );
                    continue;
                };
                match up.expr(&e.rhs) {
                    Ok(r) => {
                        d_new[*i as usize] = r;
                        up.computed
                            .insert(causa_dae_name(&e.lhs).unwrap_or_default().to_owned(), r);
                        up.inline_memo.clear();
                    }
                    Err(m) => guard(Err(m), e.span),
                }
            }
            dae::UpdatePiece::When(wi) => {
                let when = &d.whens[wi];
                let mut k = offsets[wi];
                let mut earlier: Option<Reg> = None;
                for b in &when.branches {
                    let cond_d = when_conds[k];
                    k += 1;
                    up.span = Some(b.span);
                    let c = match up.expr(&b.condition) {
                        Ok(c) => c,
                        Err(m) => {
                            guard(Err(m), b.span);
                            continue;
                        }
                    };
                    d_new[cond_d as usize] = c;
                    let pre = up.load(Slot::D, cond_d);
                    let not_pre = up.un(UnaryOp::Not, pre);
                    let mut edge = up.bin(BinaryOp::And, c, not_pre);
                    let mut uses_initial = false;
                    let mut uses_sample = false;
                    walk(&b.condition, &mut |s| {
                        if let Expr::Call { function, .. } = s {
                            uses_initial |= function == "initial";
                            uses_sample |= function == "sample";
                        }
                    });
                    // MLS 8.6: when-clauses are not active at initialization unless
                    // their condition uses initial().
                    if !uses_initial && !uses_sample {
                        edge = up.bin(BinaryOp::And, edge, not_initial);
                    }
                    let active = match earlier {
                        Some(e) => {
                            let ne = up.un(UnaryOp::Not, e);
                            up.bin(BinaryOp::And, edge, ne)
                        }
                        None => edge,
                    };
                    earlier = Some(match earlier {
                        Some(e) => up.bin(BinaryOp::Or, e, edge),
                        None => edge,
                    });
                    for (ai, a) in b.actions.iter().enumerate() {
                        match a {
                            dae::WhenAction::Assign {
                                target,
                                value,
                                span,
                            } => {
                                up.span = Some(*span);
                                let slot = match names.access.get(target) {
                                    Some(Access::D(i)) => *i as usize,
                                    _ => {
                                        guard(
                                            Err(format!("assigning `{target}` in a when")),
                                            *span,
                                        );
                                        continue;
                                    }
                                };
                                up.guard = Some(active);
                                let r = up.expr(value);
                                up.guard = None;
                                match r {
                                    Ok(v) => {
                                        let cur = d_new[slot];
                                        d_new[slot] = up.push(Op::Select {
                                            cond: active,
                                            a: v,
                                            b: cur,
                                        });
                                        up.computed.insert(target.clone(), d_new[slot]);
                                        up.inline_memo.clear();
                                    }
                                    Err(m) => guard(Err(m), *span),
                                }
                            }
                            dae::WhenAction::Reinit { state, value, span } => {
                                up.span = Some(*span);
                                let Some(&i) = names.states.get(state) else {
                                    guard(
                                        Err(format!("reinit of `{state}`, which is not a state")),
                                        *span,
                                    );
                                    continue;
                                };
                                match up.expr(value) {
                                    Ok(v) => {
                                        let cur = x_new[i as usize];
                                        x_new[i as usize] = up.push(Op::Select {
                                            cond: active,
                                            a: v,
                                            b: cur,
                                        });
                                    }
                                    Err(m) => guard(Err(m), *span),
                                }
                            }
                            dae::WhenAction::Assert {
                                condition, span, ..
                            } => {
                                // The flag: the assertion failed where the branch fired.
                                up.span = Some(*span);
                                let slot = check_flags[&(k - 1, ai)] as usize;
                                match up.expr(condition) {
                                    Ok(holds) => {
                                        let failed = up.un(UnaryOp::Not, holds);
                                        let cur = d_new[slot];
                                        d_new[slot] = up.push(Op::Select {
                                            cond: active,
                                            a: failed,
                                            b: cur,
                                        });
                                    }
                                    Err(m) => guard(Err(m), *span),
                                }
                            }
                            dae::WhenAction::Terminate { span, .. } => {
                                up.span = Some(*span);
                                let slot = check_flags[&(k - 1, ai)] as usize;
                                let one = up.c(1.0);
                                let cur = d_new[slot];
                                d_new[slot] = up.push(Op::Select {
                                    cond: active,
                                    a: one,
                                    b: cur,
                                });
                            }
                        }
                    }
                }
            }
        }
    }
    up.span = None;
    d_new[initial as usize] = up.c(0.0);
    for (i, r) in x_new.into_iter().chain(d_new).enumerate() {
        up.store(i, r);
    }

    // Outputs: der(x), aliases, parameters.
    let mut output_names = Vec::new();
    let mut out_exprs: Vec<(Expr, Option<Span>)> = Vec::new();
    for v in &states {
        output_names.push(format!("der({})", v.name));
        out_exprs.push((
            Expr::Call {
                function: "der".into(),
                builtin: true,
                arguments: vec![Expr::var(&v.name)],
                named: Vec::new(),
            },
            v.span,
        ));
    }
    for a in &d.aliases {
        output_names.push(a.name.clone());
        let t = Expr::var(&a.target);
        let e = if a.negated {
            Expr::Unary {
                op: ast::UnaryOp::Minus,
                operand: Box::new(t),
            }
        } else {
            t
        };
        out_exprs.push((e, Some(a.span)));
    }
    for v in &parameters {
        output_names.push(v.name.clone());
        out_exprs.push((Expr::var(&v.name), v.span));
    }
    let mut out = Emitter::new("outputs", out_exprs.len(), &names, Mode::Loads);
    for (i, (e, span)) in out_exprs.iter().enumerate() {
        out.span = *span;
        match out.expr(e) {
            Ok(r) => out.store(i, r),
            Err(m) => guard(Err(m), span.unwrap_or(d.span)),
        }
    }
    // The programs of the initialization read `x`, `xdot` and `y`; in the
    // mixed residual form the explicit algebraics are computed from
    // `[x; y_r]` first, as the residual computes them.
    let initial_emitter = |name: &str, n_out: usize| {
        if !mixed {
            return Emitter::new(name, n_out, &names, Mode::Loads);
        }
        let mut em = Emitter::new(name, n_out, &names, Mode::Mixed(nr as u32));
        for b in &d.blocks {
            for (unknown, equation, solution) in assignments(b) {
                em.span = Some(d.equations[equation].span);
                if let Ok(r) = em.expr(solution) {
                    em.computed.insert(unknown.clone(), r);
                }
            }
        }
        em
    };
    // The initialization system: the states left to the initial
    // equations by the DAE's plan, less those set directly above.
    let mut initial = None;
    if !initial_residuals.is_empty() {
        let settled: HashSet<&str> = d
            .initialization
            .fixed_states
            .iter()
            .chain(&d.initialization.defaulted_states)
            .map(String::as_str)
            .chain(initial_starts.keys().map(String::as_str))
            .collect();
        let free: Vec<u32> = states
            .iter()
            .enumerate()
            .filter(|(_, v)| !settled.contains(v.name.as_str()))
            .map(|(i, _)| i as u32)
            .collect();
        if free.len() != initial_residuals.len() {
            guard(
                Err(format!(
                    "an initialization system of {} equations for {} free states",
                    initial_residuals.len(),
                    free.len()
                )),
                initial_residuals[0].span,
            );
        }
        let mut em = initial_emitter("initial", initial_residuals.len());
        for (i, e) in initial_residuals.iter().enumerate() {
            em.span = Some(e.span);
            let r = em.expr(&e.lhs).and_then(|a| {
                let b = em.expr(&e.rhs)?;
                Ok(em.bin(BinaryOp::Sub, a, b))
            });
            match r {
                Ok(r) => em.store(i, r),
                Err(m) => guard(Err(m), e.span),
            }
        }
        let whole = whole_initialization(d, &names, &initial_residuals, nx, ny);
        let whole_blocks = if whole.is_some() {
            whole_blocks(d, &names, &free, &initial_residual_index, nx)
        } else {
            Vec::new()
        };
        let mut homotopy = false;
        for e in d.equations.iter().chain(initial_residuals.iter().copied()) {
            for side in [&e.lhs, &e.rhs] {
                walk(side, &mut |x| {
                    homotopy |= matches!(x, Expr::Call { function, .. } if function == "homotopy");
                });
            }
        }
        initial = Some(solve::InitSystem {
            residual: em.program,
            free,
            homotopy: homotopy && whole.is_some(),
            whole,
            whole_blocks,
        });
    }
    // The redundant initial equations, checked after the initialization:
    // both sides of each, read as the initial residuals are.
    let mut initial_checks = None;
    let redundant = &d.initialization.redundant_equations;
    if !redundant.is_empty() {
        let n_out = 2 * redundant.len();
        let mut em = initial_emitter("initial_checks", n_out);
        for (k, e) in redundant.iter().enumerate() {
            em.span = Some(e.span);
            for (j, side) in [&e.lhs, &e.rhs].into_iter().enumerate() {
                match em.expr(side) {
                    Ok(r) => em.store(2 * k + j, r),
                    Err(m) => guard(Err(m), e.span),
                }
            }
        }
        initial_checks = Some(solve::InitialChecks {
            program: em.program,
            spans: redundant.iter().map(|e| Some(e.span)).collect(),
        });
    }
    // The delayed expressions, as the outputs read them; a delayed
    // expression may contain `delay` itself, adding expressions.
    let mut delays = None;
    loop {
        let n = names.delays.borrow().len();
        if n == delays.as_ref().map_or(0, |p: &Program| p.n_out as usize) {
            break;
        }
        let entries: Vec<(Expr, Option<Span>)> = names
            .delays
            .borrow()
            .iter()
            .map(|e| (e.expr.clone(), e.span))
            .collect();
        let mut em = Emitter::new("delays", n, &names, Mode::Loads);
        for (i, (e, span)) in entries.iter().enumerate() {
            em.span = *span;
            match em.expr(e) {
                Ok(r) => em.store(i, r),
                Err(m) => guard(Err(m), span.unwrap_or(d.span)),
            }
        }
        delays = Some(em.program);
    }
    let delays = delays.map(|inputs| {
        let entries = names.delays.borrow();
        solve::Delays {
            inputs,
            max: entries
                .iter()
                .map(|e| {
                    e.limits
                        .iter()
                        .map(|l| eval(l, &values).ok())
                        .try_fold(0.0f64, |m, v| Some(m.max(v?)))
                })
                .collect(),
            events: entries
                .iter()
                .map(|e| {
                    if !piecewise_constant(&e.expr, d, &mut HashMap::new()) {
                        return Vec::new();
                    }
                    let mut times: Vec<f64> = e
                        .times
                        .iter()
                        .filter_map(|t| eval(t, &values).ok())
                        .filter(|t| *t > 0.0)
                        .collect();
                    times.sort_by(f64::total_cmp);
                    times.dedup();
                    times
                })
                .collect(),
            spans: entries.iter().map(|e| e.span).collect(),
        }
    });
    if !diagnostics.is_empty() {
        return Err(diagnostics);
    }
    let (functions, external_objects) = names.externals.take();
    let mut model = solve::Model {
        name: d.name.clone(),
        states,
        algebraics,
        parameters,
        discretes,
        ode,
        dae: dae_form,
        zero_crossings: zc.program,
        zero_crossing_sides: d
            .zero_crossings
            .iter()
            .map(|z| zero_side(&z.relation))
            .collect(),
        time_events,
        update: up.program,
        outputs: out.program,
        output_names,
        functions,
        external_objects,
        compiled_functions: d.functions.clone(),
        jacobian_sparsity: None,
        initial,
        initial_discretes: initial_discretes_program,
        discrete_refresh,
        initial_checks,
        delays,
        assertions,
        assertion_checks: ck.program,
        terminal,
        span: Some(d.span),
    };
    // Equal values are computed once and what no output reads is not
    // computed: the unused solved algebraics of a residual program, the
    // body of a `when` that never fires during the integration.
    model.optimize();
    Ok(model)
}

/// Whether some equation, assertion, `when` condition or action of `d`
/// reads `terminal()`.
fn uses_terminal(d: &dae::Dae) -> bool {
    let mut found = false;
    d.for_each_expr(&mut |e| {
        walk(e, &mut |x| {
            found |= matches!(x, Expr::Call { function, arguments, .. }
                if function == "terminal" && arguments.is_empty());
        })
    });
    found
}

/// The side of the zero crossing `a - b` that `a = b` belongs to for the
/// relation `a op b` (see `solve::Model::zero_crossing_sides`).
fn zero_side(relation: &Expr) -> f64 {
    match relation {
        Expr::Binary { op, .. } => match op {
            AstOp::Gt | AstOp::Le => -1.0,
            AstOp::Ge | AstOp::Lt => 1.0,
            _ => 0.0,
        },
        _ => 0.0,
    }
}

/// Whether `e` changes only at events: it reads no `time`, state or
/// derivative, only discrete variables, parameters, `pre` values and
/// algebraics computed from those alone (through their BLT blocks).
fn piecewise_constant<'d>(e: &Expr, d: &'d dae::Dae, memo: &mut HashMap<&'d str, bool>) -> bool {
    let mut ok = true;
    let mut algebraics: Vec<String> = Vec::new();
    walk(e, &mut |s| match s {
        Expr::Ref(_) => match causa_dae_name(s) {
            Some("time") | None => ok = false,
            Some(n) => match d.try_variable(n).map(|v| v.role) {
                Some(Role::Discrete | Role::Parameter | Role::Constant) => {}
                Some(Role::Algebraic) => algebraics.push(n.to_owned()),
                _ => ok = false,
            },
        },
        Expr::Call { function, .. } if function == "der" || function == "delay" => ok = false,
        _ => {}
    });
    // `pre(v)` reads a discrete value; its argument is visited as a
    // reference too, which is discrete or an algebraic checked below.
    for n in algebraics {
        if !ok {
            break;
        }
        let Some((name, solution)) = d.blocks.iter().find_map(|b| match b {
            dae::Block::Solved {
                unknown, solution, ..
            } if *unknown == n => Some((unknown.as_str(), solution)),
            _ => None,
        }) else {
            return false;
        };
        ok &= match memo.get(name) {
            Some(&known) => known,
            None => {
                memo.insert(name, false);
                let r = piecewise_constant(solution, d, memo);
                memo.insert(name, r);
                r
            }
        };
    }
    ok
}

fn assertion_kind(level: dae::AssertionLevel) -> solve::AssertionKind {
    match level {
        dae::AssertionLevel::Error => solve::AssertionKind::Error,
        dae::AssertionLevel::Warning => solve::AssertionKind::Warning,
    }
}

/// Adds to `out` the variables `e` reads, also through the algebraics the
/// programs compute in place (`inlined`, recursively); inside `pre(…)` only
/// when `through_pre`.
fn reads_through(
    e: &Expr,
    inlined: &HashMap<String, &Expr>,
    through_pre: bool,
    out: &mut HashSet<String>,
) {
    match e {
        Expr::Call { function, .. } if function == "pre" && !through_pre => {}
        Expr::Ref(_) => {
            if let Some(n) = causa_dae_name(e)
                && out.insert(n.to_owned())
                && let Some(solution) = inlined.get(n)
            {
                reads_through(solution, inlined, through_pre, out);
            }
        }
        Expr::Call { arguments, .. } => arguments
            .iter()
            .for_each(|a| reads_through(a, inlined, through_pre, out)),
        Expr::Unary { operand, .. } => reads_through(operand, inlined, through_pre, out),
        Expr::Binary { lhs, rhs, .. } => {
            reads_through(lhs, inlined, through_pre, out);
            reads_through(rhs, inlined, through_pre, out);
        }
        Expr::If {
            branches,
            else_value,
        } => {
            for (c, v) in branches {
                reads_through(c, inlined, through_pre, out);
                reads_through(v, inlined, through_pre, out);
            }
            reads_through(else_value, inlined, through_pre, out);
        }
        _ => {}
    }
}

/// The whole initialization system (MLS 8.6) as one residual program over
/// `(x, xdot, y)`: the model's continuous equations `lhs - rhs` (every
/// algebraic and derivative read from its slot, none computed), the rows
/// `y_w - xdot_x` of the derivatives read through algebraic unknowns, then
/// the initial residuals. The simulator solves it when the initialization
/// over the free states alone fails, with the start values of all the
/// unknowns as the guesses (MLS 8.6: the start values of the iteration
/// variables). It reads the homotopy parameter λ from `y[ny]`
/// (`homotopy(actual, simplified)` is `simplified + λ (actual -
/// simplified)`, MLS 3.7.4.4). `None` when the equations are not one per unknown or one of
/// them cannot be emitted this way (the fallback is then not available).
fn whole_initialization(
    d: &dae::Dae,
    names: &Names,
    initial_residuals: &[&dae::Equation],
    nx: usize,
    ny: usize,
) -> Option<Program> {
    let n_der = names.der_unknowns.len();
    if d.equations.len() + n_der != nx + ny {
        return None;
    }
    let rows = nx + ny + initial_residuals.len();
    let mut em = Emitter::new("initial_whole", rows, names, Mode::Loads);
    em.lambda = Some(em.load(Slot::Y, ny as u32));
    let mut row = 0;
    for e in d.equations.iter().chain(initial_residuals.iter().copied()) {
        if row == d.equations.len() {
            let mut ws: Vec<(&String, &u32)> = names.der_unknowns.iter().collect();
            ws.sort_by_key(|(_, w)| **w);
            for (x, &w) in ws {
                let wr = em.load(Slot::Y, w);
                let xd = em.load(Slot::Xdot, names.states[x.as_str()]);
                let r = em.bin(BinaryOp::Sub, wr, xd);
                em.store(row, r);
                row += 1;
            }
        }
        em.span = Some(e.span);
        let a = em.expr(&e.lhs).ok()?;
        let b = em.expr(&e.rhs).ok()?;
        let r = em.bin(BinaryOp::Sub, a, b);
        em.store(row, r);
        row += 1;
    }
    (row == rows).then_some(em.program)
}

/// The DAE's BLT of the initialization system
/// (`dae::Initialization::blocks`) as rows and columns of the whole
/// initialization program (`z = [x_free; xdot; y]`), with the rows
/// `y_w - xdot_x` of the derivatives read through algebraic unknowns last.
/// A state's `x = e(parameters)` (its start) leaves its block out. Empty
/// (the simulator then solves the system at once) when a block does not
/// map to as many rows as columns.
fn whole_blocks(
    d: &dae::Dae,
    names: &Names,
    free: &[u32],
    initial_residual_index: &[usize],
    nx: usize,
) -> Vec<solve::InitBlock> {
    let (neq, n_der, nf) = (d.equations.len(), names.der_unknowns.len(), free.len());
    let column = |u: &str| -> Option<u32> {
        if let Some(x) = u.strip_prefix("der(").and_then(|u| u.strip_suffix(')'))
            && let Some(&i) = names.states.get(x)
        {
            return Some((nf + i as usize) as u32);
        }
        match names.access.get(u)? {
            Access::X(i) => free.iter().position(|f| f == i).map(|c| c as u32),
            Access::Y(i) => Some((nf + nx) as u32 + i),
            _ => None,
        }
    };
    let mut out = Vec::new();
    for b in &d.initialization.blocks {
        let rows: Vec<u32> = b
            .equations
            .iter()
            .filter_map(|e| match *e {
                dae::InitEquation::Model(q) => Some(q as u32),
                dae::InitEquation::Initial(k) => initial_residual_index
                    .iter()
                    .position(|&i| i == k)
                    .map(|p| (neq + n_der + p) as u32),
            })
            .collect();
        let cols: Vec<u32> = b.unknowns.iter().filter_map(|u| column(u)).collect();
        if rows.is_empty() && cols.is_empty() {
            continue;
        }
        if rows.len() != cols.len() {
            return Vec::new();
        }
        out.push(solve::InitBlock { rows, cols });
    }
    let mut ws: Vec<(&String, &u32)> = names.der_unknowns.iter().collect();
    ws.sort_by_key(|(_, w)| **w);
    for (j, (_, &w)) in ws.into_iter().enumerate() {
        out.push(solve::InitBlock {
            rows: vec![(neq + j) as u32],
            cols: vec![(nf + nx) as u32 + w],
        });
    }
    out
}

/// The order in which the initial equations of discretes are evaluated:
/// each after the targets it reads (also through `pre`); `cycle` reports
/// those that depend on each other, which are left out.
fn initial_discrete_order(
    list: &[(String, &Expr, Span)],
    inlined: &HashMap<String, &Expr>,
    cycle: &mut dyn FnMut(&str, Span),
) -> Vec<usize> {
    let targets: HashSet<&str> = list.iter().map(|(n, _, _)| n.as_str()).collect();
    let read: Vec<HashSet<String>> = list
        .iter()
        .map(|(_, e, _)| {
            // `pre(v)` of another target reads its initial value too.
            let mut out = HashSet::new();
            reads_through(e, inlined, true, &mut out);
            out
        })
        .collect();
    let mut done: HashSet<&str> = HashSet::new();
    let mut order = Vec::with_capacity(list.len());
    let mut left: Vec<usize> = (0..list.len()).collect();
    while !left.is_empty() {
        let before = left.len();
        left.retain(|&k| {
            let (name, _, _) = &list[k];
            let ready = read[k]
                .iter()
                .all(|n| n == name || !targets.contains(n.as_str()) || done.contains(n.as_str()));
            if ready {
                done.insert(name.as_str());
                order.push(k);
            }
            !ready
        });
        if left.len() == before {
            for &k in &left {
                cycle(&list[k].0, list[k].2);
            }
            break;
        }
    }
    order
}

fn walk(e: &Expr, f: &mut dyn FnMut(&Expr)) {
    f(e);
    match e {
        Expr::Call { arguments, .. } => arguments.iter().for_each(|a| walk(a, f)),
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
        _ => {}
    }
}

/// Evaluates an expression of parameters (for initial equations).
fn eval(e: &Expr, values: &HashMap<&str, f64>) -> Result<f64, ()> {
    Ok(match e {
        Expr::Integer(i) => *i as f64,
        Expr::Real(r) => *r,
        Expr::Ref(_) => *values.get(causa_dae_name(e).ok_or(())?).ok_or(())?,
        Expr::Unary {
            op: ast::UnaryOp::Minus,
            operand,
        } => -eval(operand, values)?,
        Expr::Binary { op, lhs, rhs } => {
            let (a, b) = (eval(lhs, values)?, eval(rhs, values)?);
            match op {
                AstOp::Add => a + b,
                AstOp::Sub => a - b,
                AstOp::Mul => a * b,
                AstOp::Div => a / b,
                AstOp::Pow => a.powf(b),
                _ => return Err(()),
            }
        }
        _ => return Err(()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn var(name: &str) -> solve::Variable {
        solve::Variable {
            name: name.to_owned(),
            start: 0.0,
            nominal: 1.0,
            span: None,
        }
    }

    #[test]
    fn dummy_derivatives_and_loop_derivatives_are_marked_for_the_error_test() {
        let y = [
            var("i"),
            var("der(is[1])"),
            var("der(der(phi))"),
            var("$der.w"),
            var("derivative"),
            // Read back from the base-modelica / dae-modelica text.
            var("'der(smee.lszero.i)'"),
            var("'i'"),
        ];
        assert_eq!(
            derivative_unknowns(&y),
            vec![false, true, true, true, false, true, false]
        );
        // No derivative among them: nothing to mark.
        assert!(derivative_unknowns(&[var("v"), var("i")]).is_empty());
    }
}
