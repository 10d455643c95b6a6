//! Synchronous language elements (MLS 3.6 chapter 16) lowered to the
//! hybrid DAE: clocked partitions become `when` clauses on time events
//! (periodic clocks) or on their conditions (event clocks).
//!
//! Two steps around scalarization ([`crate::expand`]):
//! - [`prepare`] (on the flat model): `Clock` variables and the equations
//!   between clock-valued expressions become a clock graph ([`Clocks`]);
//!   data operators keep only data arguments: `sample(u, c)` becomes the
//!   marker `$sample(u, k)` and the equations of a clocked `when c then …`
//!   are marked `lhs = $tick(rhs, k)`, `k` indexing the clock expression
//!   `c` in [`Clocks::table`]; named arguments become positional with their
//!   defaults (MLS 16.5.1: `subSample(u, factor = 0)` infers the factor).
//!   `if`-equations that hold clock equations are resolved here, their
//!   conditions must be parameter expressions (MLS 16.7.1).
//! - [`lower`] (on the scalar equations): clock partitioning (MLS 16.7.2):
//!   equations are connected through the variables they share, except
//!   inside the arguments of the operators that cross partitions (`sample`,
//!   `hold`, `subSample`, `superSample`, `shiftSample`, `backSample`,
//!   `noClock`); a partition with a clocked operator, `previous`,
//!   `interval` or `firstTick` is clocked. Clock inference (MLS 16.7.3–5)
//!   unifies the clocks of partitions, clock variables and clock
//!   expressions, and resolves every clocked partition to a base clock with
//!   its sub-clock conversions: a periodic clock `start + k·interval` or an
//!   event clock. Each clocked partition is matched (one equation per
//!   variable) and all clocked equations are sorted together, so that at a
//!   tick an equation reads the values of this tick of every variable it
//!   uses outside `previous` (MLS 16.1: equations of a partition are solved
//!   together, sub-clock partitions after the partitions they sample).
//!   Each equation, solved for its variable, becomes an assignment in a
//!   `when` on its clock's ticks; `previous(x)` is `pre(x)`, `hold`,
//!   `noClock` and the sampling operators read the last value of their
//!   argument, and every variable of a clocked partition is discrete.
//!
//! Not supported yet (each a diagnostic with the span of the construct):
//! algebraic loops inside a clocked partition, continuous-time equations
//! in a clocked partition (`solverMethod`, MLS 16.8), sub-clock conversion
//! of event clocks other than `subSample`, clocks that no constraint
//! determines.

use crate::expand::{Expander, ScalarEq, WhenEq};
use crate::{structure, sym};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast::{BinaryOp, UnaryOp};
use causa_ir::dae::{self, Role, WhenAction, WhenBranch};
use causa_ir::flat::{self, Expr};
use std::collections::{HashMap, HashSet};

/// Marker of `sample(u, c)` after [`prepare`]: `$sample(u, k)`.
const SAMPLE: &str = "$sample";
/// Marker of an equation of a clocked `when`: `lhs = $tick(rhs, k)`.
const TICK: &str = "$tick";

/// The operators whose (first) argument belongs to another partition.
const CROSSING: [&str; 7] = [
    SAMPLE,
    "hold",
    "noClock",
    "subSample",
    "superSample",
    "shiftSample",
    "backSample",
];

/// A clock-valued expression (MLS 16.3, 16.5.2).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum ClockExpr {
    /// `Clock()`: inferred from the partition it is used in.
    Inferred,
    /// A `Clock` variable.
    Var(String),
    /// The clock of a partition (during inference).
    Node(usize),
    /// `Clock(intervalCounter, resolution)`: interval `counter/resolution`.
    Rational {
        counter: Expr,
        resolution: Expr,
    },
    /// `Clock(interval)` with a Real interval.
    Real(Expr),
    /// `Clock(condition, startInterval)`: ticks when `condition` becomes
    /// true; `interval()` is `startInterval` at the first tick.
    Event(Expr, Expr),
    /// `Clock(c, solverMethod)`.
    Solver(Box<ClockExpr>, String),
    /// `subSample(c, factor)`, `superSample(c, factor)`; factor 0: inferred.
    Sub(Box<ClockExpr>, Expr),
    Super(Box<ClockExpr>, Expr),
    /// `shiftSample(c, counter, resolution)`, `backSample(c, counter, resolution)`.
    Shift(Box<ClockExpr>, Expr, Expr),
    Back(Box<ClockExpr>, Expr, Expr),
}

/// The clock graph of a model, from [`prepare`].
#[derive(Debug, Default)]
pub(crate) struct Clocks {
    /// Clock expressions referred to by the `$sample`/`$tick` markers.
    pub table: Vec<(ClockExpr, Span)>,
    /// Clock equations `a = b` (MLS 16.7.4: both sides have one clock).
    pub equalities: Vec<(ClockExpr, ClockExpr, Span)>,
    /// The experiment's start time (the first tick of a periodic clock).
    pub start_time: f64,
}

/// A flat model with the clock constructs rewritten, and its clock graph.
pub(crate) struct Prepared {
    pub model: flat::Model,
    pub clocks: Clocks,
}

fn marker(function: &str, arguments: Vec<Expr>) -> Expr {
    sym::call(function, arguments)
}

/// Whether the model uses synchronous language elements at all.
fn uses_clocks(model: &flat::Model) -> bool {
    if model.variables.iter().any(|v| v.ty == flat::Type::Clock) {
        return true;
    }
    let mut found = false;
    let mut visit = |e: &Expr| {
        sym::walk(e, &mut |s| {
            if let Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } = s
            {
                found |= matches!(
                    function.as_str(),
                    "Clock"
                        | "previous"
                        | "hold"
                        | "subSample"
                        | "superSample"
                        | "shiftSample"
                        | "backSample"
                        | "noClock"
                        | "interval"
                        | "firstTick"
                ) || (function == "sample" && arguments.len() == 1);
            }
        })
    };
    fn eqs(list: &[flat::Equation], visit: &mut dyn FnMut(&Expr)) {
        for e in list {
            match &e.kind {
                flat::EquationKind::Simple { lhs, rhs } => {
                    visit(lhs);
                    visit(rhs);
                }
                flat::EquationKind::For { body, .. } => eqs(body, visit),
                flat::EquationKind::If {
                    branches,
                    else_branch,
                } => {
                    for (c, b) in branches {
                        visit(c);
                        eqs(b, visit);
                    }
                    eqs(else_branch, visit);
                }
                flat::EquationKind::When { branches } => {
                    for (c, b) in branches {
                        visit(c);
                        eqs(b, visit);
                    }
                }
                flat::EquationKind::Call { arguments, .. } => {
                    arguments.iter().for_each(&mut *visit)
                }
            }
        }
    }
    eqs(&model.equations, &mut visit);
    for v in &model.variables {
        if let Some(b) = &v.binding {
            visit(b);
        }
    }
    found
}

/// Rewrites the clock constructs of `model` (see the module documentation).
/// `None` when the model has none.
pub(crate) fn prepare(model: &flat::Model) -> (Option<Prepared>, Vec<Diagnostic>) {
    if !uses_clocks(model) {
        return (None, Vec::new());
    }
    let mut p = Preparer {
        model,
        clock_vars: model
            .variables
            .iter()
            .filter(|v| v.ty == flat::Type::Clock)
            .map(|v| v.name.as_str())
            .collect(),
        types: model
            .variables
            .iter()
            .chain(&model.constants)
            .map(|v| (v.name.as_str(), &v.ty))
            .collect(),
        evaluator: None,
        clocks: Clocks {
            // Periodic clocks tick first at the start time (MLS 16.3).
            start_time: crate::experiment(model.annotation.as_deref())
                .start_time
                .unwrap_or(0.0),
            ..Clocks::default()
        },
        span: model.span,
        diagnostics: Vec::new(),
    };
    let mut out = model.clone();
    out.equations = p.equations(&model.equations, None);
    for v in &mut out.variables {
        let Some(b) = &v.binding else { continue };
        p.span = v.span;
        if v.ty == flat::Type::Clock {
            match p.clock_expr(b) {
                Ok(c) => p
                    .clocks
                    .equalities
                    .push((ClockExpr::Var(v.name.clone()), c, v.span)),
                Err(m) => p.diagnostics.push(error(m, v.span)),
            }
            v.binding = None;
        } else {
            match p.data(b) {
                Ok(b) => v.binding = Some(b),
                Err(m) => p.diagnostics.push(error(m, v.span)),
            }
        }
    }
    let clock_initial: Vec<Span> = model
        .initial_equations
        .iter()
        .filter(|e| matches!(&e.kind, flat::EquationKind::Simple { lhs, rhs } if p.is_clock(lhs) || p.is_clock(rhs)))
        .map(|e| e.span)
        .collect();
    for span in clock_initial {
        p.diagnostics
            .push(error("a clock in an initial equation".into(), span));
    }
    let Preparer {
        clocks,
        diagnostics,
        ..
    } = p;
    (Some(Prepared { model: out, clocks }), diagnostics)
}

fn error(message: String, span: Span) -> Diagnostic {
    Diagnostic::error(
        codes::ED001,
        format!("{message} is not supported in simulation yet (MLS 16)"),
        span,
    )
}

fn clock_error(message: String, span: Span) -> Diagnostic {
    Diagnostic::error(codes::ED001, message, span)
}

struct Preparer<'m> {
    model: &'m flat::Model,
    clock_vars: HashSet<&'m str>,
    types: HashMap<&'m str, &'m flat::Type>,
    /// Evaluates parameter conditions of `if`s that select clocks.
    evaluator: Option<Expander<'m>>,
    clocks: Clocks,
    /// The span of the equation being rewritten.
    span: Span,
    diagnostics: Vec<Diagnostic>,
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Boolean,
    Integer,
    Real,
}

impl<'m> Preparer<'m> {
    fn condition(&mut self, c: &Expr) -> Result<bool, String> {
        let model = self.model;
        let ev = self.evaluator.get_or_insert_with(|| Expander::new(model));
        let s = ev.scalar(c)?;
        ev.eval(&s).map(|v| v != 0.0).map_err(|m| {
            format!("the condition `{c}` selects clocks but is not a parameter expression: {m}")
        })
    }

    fn is_clock(&self, e: &Expr) -> bool {
        match e {
            Expr::Ref(r) => {
                r.parts.len() == 1 && self.clock_vars.contains(r.parts[0].name.as_str())
            }
            Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } => match function.as_str() {
                "Clock" => true,
                "subSample" | "superSample" | "shiftSample" | "backSample" => {
                    arguments.first().is_some_and(|a| self.is_clock(a))
                }
                _ => false,
            },
            Expr::If {
                branches,
                else_value,
            } => self.is_clock(else_value) || branches.iter().any(|(_, v)| self.is_clock(v)),
            _ => false,
        }
    }

    fn kind(&self, e: &Expr) -> Kind {
        match e {
            Expr::Bool(_) => Kind::Boolean,
            Expr::Integer(_) => Kind::Integer,
            Expr::Ref(r) if r.parts.len() == 1 => match self.types.get(r.parts[0].name.as_str()) {
                Some(flat::Type::Boolean) => Kind::Boolean,
                Some(flat::Type::Integer | flat::Type::Enumeration(_)) => Kind::Integer,
                _ => Kind::Real,
            },
            Expr::Unary {
                op: UnaryOp::Not, ..
            } => Kind::Boolean,
            Expr::Unary { operand, .. } => self.kind(operand),
            Expr::Binary { op, lhs, rhs } => match op {
                BinaryOp::And
                | BinaryOp::Or
                | BinaryOp::Lt
                | BinaryOp::Le
                | BinaryOp::Gt
                | BinaryOp::Ge
                | BinaryOp::Eq
                | BinaryOp::Ne => Kind::Boolean,
                BinaryOp::Div | BinaryOp::ElemDiv | BinaryOp::Pow | BinaryOp::ElemPow => Kind::Real,
                _ => {
                    if self.kind(lhs) == Kind::Integer && self.kind(rhs) == Kind::Integer {
                        Kind::Integer
                    } else {
                        Kind::Real
                    }
                }
            },
            Expr::Call { function, .. } => match function.as_str() {
                "edge" | "change" | "initial" | "terminal" | "sample" => Kind::Boolean,
                "integer" | "div" | "mod" | "Integer" => Kind::Integer,
                _ => Kind::Real,
            },
            Expr::If { else_value, .. } => self.kind(else_value),
            _ => Kind::Real,
        }
    }

    /// Positional arguments of a call with named ones and defaults merged.
    fn arguments(
        function: &str,
        arguments: &[Expr],
        named: &[(String, Expr)],
        names: &[&str],
        defaults: &[Option<Expr>],
    ) -> Result<Vec<Expr>, String> {
        let mut out: Vec<Option<Expr>> = arguments.iter().cloned().map(Some).collect();
        if out.len() > names.len() {
            return Err(format!("`{function}` with {} arguments", out.len()));
        }
        out.resize(names.len(), None);
        for (n, e) in named {
            let k = names
                .iter()
                .position(|x| x == n)
                .ok_or_else(|| format!("`{function}` has no argument `{n}`"))?;
            out[k] = Some(e.clone());
        }
        out.into_iter()
            .zip(defaults)
            .map(|(a, d)| {
                a.or_else(|| d.clone())
                    .ok_or_else(|| format!("`{function}` needs more arguments"))
            })
            .collect()
    }

    /// The clock a clock-valued expression denotes (MLS 16.3, 16.5.2).
    fn clock_expr(&mut self, e: &Expr) -> Result<ClockExpr, String> {
        match e {
            Expr::Ref(r) if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() => {
                Ok(ClockExpr::Var(r.parts[0].name.clone()))
            }
            // An element of an array of clocks (`u[2]`), by its scalar name.
            Expr::Ref(r) if r.parts.len() == 1 => {
                let mut index = Vec::new();
                for sub in &r.parts[0].subscripts {
                    let flat::Subscript::Expr(i) = sub else {
                        return Err(format!("the clock expression `{e}`"));
                    };
                    let model = self.model;
                    let ev = self.evaluator.get_or_insert_with(|| Expander::new(model));
                    let v = ev.scalar(i).and_then(|i| ev.eval(&i))?;
                    index.push(format!("{}", v as i64));
                }
                Ok(ClockExpr::Var(format!(
                    "{}[{}]",
                    r.parts[0].name,
                    index.join(",")
                )))
            }
            Expr::If {
                branches,
                else_value,
            } => {
                for (c, v) in branches {
                    if self.condition(c)? {
                        return self.clock_expr(v);
                    }
                }
                self.clock_expr(else_value)
            }
            Expr::Call {
                function,
                builtin: true,
                arguments,
                named,
            } => {
                let one = Some(Expr::Integer(1));
                match function.as_str() {
                    "Clock" => {
                        let solver = named
                            .iter()
                            .find(|(n, _)| n == "solverMethod")
                            .map(|(_, e)| e)
                            .or_else(|| arguments.get(1).filter(|a| matches!(a, Expr::String(_))));
                        if let Some(s) = solver {
                            let base = arguments
                                .first()
                                .or_else(|| named.iter().find(|(n, _)| n == "c").map(|(_, e)| e))
                                .ok_or("`Clock(solverMethod = …)` without a clock")?;
                            // A String parameter: its binding (MLS 16.8.2).
                            let mut s = s;
                            for _ in 0..8 {
                                let Some(n) = sym::try_ref_name(s) else { break };
                                match self.model.variables.iter().find(|v| v.name == n) {
                                    Some(flat::Variable {
                                        binding: Some(b), ..
                                    }) => s = b,
                                    _ => break,
                                }
                            }
                            let Expr::String(method) = s else {
                                return Err(format!("the solver method `{s}`"));
                            };
                            return Ok(ClockExpr::Solver(
                                Box::new(self.clock_expr(base)?),
                                method.clone(),
                            ));
                        }
                        if let Some((n, _)) = named.first() {
                            let args: Vec<Expr> = match n.as_str() {
                                "intervalCounter" | "resolution" => Self::arguments(
                                    function,
                                    arguments,
                                    named,
                                    &["intervalCounter", "resolution"],
                                    &[None, one],
                                )?,
                                "interval" => Self::arguments(
                                    function,
                                    arguments,
                                    named,
                                    &["interval"],
                                    &[None],
                                )?,
                                "condition" | "startInterval" => Self::arguments(
                                    function,
                                    arguments,
                                    named,
                                    &["condition", "startInterval"],
                                    &[None, Some(Expr::Real(0.0))],
                                )?,
                                other => return Err(format!("`Clock` has no argument `{other}`")),
                            };
                            return Ok(match n.as_str() {
                                "intervalCounter" | "resolution" => ClockExpr::Rational {
                                    counter: args[0].clone(),
                                    resolution: args[1].clone(),
                                },
                                "interval" => ClockExpr::Real(args[0].clone()),
                                _ => ClockExpr::Event(args[0].clone(), args[1].clone()),
                            });
                        }
                        match arguments.as_slice() {
                            [] => Ok(ClockExpr::Inferred),
                            [c] if self.is_clock(c) => self.clock_expr(c),
                            [a] | [a, _] if self.kind(a) == Kind::Boolean => Ok(ClockExpr::Event(
                                a.clone(),
                                arguments.get(1).cloned().unwrap_or(Expr::Real(0.0)),
                            )),
                            [a] if self.kind(a) == Kind::Integer => Ok(ClockExpr::Rational {
                                counter: a.clone(),
                                resolution: Expr::Integer(1),
                            }),
                            [a] => Ok(ClockExpr::Real(a.clone())),
                            [a, b] => Ok(ClockExpr::Rational {
                                counter: a.clone(),
                                resolution: b.clone(),
                            }),
                            _ => Err(format!("`Clock` with {} arguments", arguments.len())),
                        }
                    }
                    "subSample" | "superSample" => {
                        let args = Self::arguments(
                            function,
                            arguments,
                            named,
                            &["u", "factor"],
                            &[None, Some(Expr::Integer(0))],
                        )?;
                        let base = Box::new(self.clock_expr(&args[0])?);
                        Ok(if function == "subSample" {
                            ClockExpr::Sub(base, args[1].clone())
                        } else {
                            ClockExpr::Super(base, args[1].clone())
                        })
                    }
                    "shiftSample" | "backSample" => {
                        let counter = if function == "shiftSample" {
                            "shiftCounter"
                        } else {
                            "backCounter"
                        };
                        let args = Self::arguments(
                            function,
                            arguments,
                            named,
                            &["u", counter, "resolution"],
                            &[None, Some(Expr::Integer(0)), one],
                        )?;
                        let base = Box::new(self.clock_expr(&args[0])?);
                        Ok(if function == "shiftSample" {
                            ClockExpr::Shift(base, args[1].clone(), args[2].clone())
                        } else {
                            ClockExpr::Back(base, args[1].clone(), args[2].clone())
                        })
                    }
                    other => Err(format!("the clock expression `{other}(…)`")),
                }
            }
            other => Err(format!("the clock expression `{other}`")),
        }
    }

    /// Rewrites the clocked operators of a data expression.
    fn data(&mut self, e: &Expr) -> Result<Expr, String> {
        let mut failure = None;
        let out = sym::map(e, &mut |s| {
            let Expr::Call {
                function,
                builtin: true,
                arguments,
                named,
            } = s
            else {
                return None;
            };
            let r = (|| -> Result<Option<Expr>, String> {
                match function.as_str() {
                    "sample"
                        if arguments.len() == 1
                            || arguments.get(1).is_some_and(|c| self.is_clock(c)) =>
                    {
                        let clock = match arguments.get(1) {
                            Some(c) => self.clock_expr(c)?,
                            None => ClockExpr::Inferred,
                        };
                        let k = self.clocks.table.len();
                        self.clocks.table.push((clock, self.span));
                        Ok(Some(marker(
                            SAMPLE,
                            vec![self.data(&arguments[0])?, Expr::Integer(k as i64)],
                        )))
                    }
                    "Clock" => Err("a clock where a value is expected".into()),
                    "subSample" | "superSample" | "shiftSample" | "backSample" => {
                        let (names, defaults): (&[&str], Vec<Option<Expr>>) =
                            match function.as_str() {
                                "subSample" | "superSample" => {
                                    (&["u", "factor"], vec![None, Some(Expr::Integer(0))])
                                }
                                "shiftSample" => (
                                    &["u", "shiftCounter", "resolution"],
                                    vec![None, Some(Expr::Integer(0)), Some(Expr::Integer(1))],
                                ),
                                _ => (
                                    &["u", "backCounter", "resolution"],
                                    vec![None, Some(Expr::Integer(0)), Some(Expr::Integer(1))],
                                ),
                            };
                        let args = Self::arguments(function, arguments, named, names, &defaults)?;
                        let args = args
                            .iter()
                            .map(|a| self.data(a))
                            .collect::<Result<Vec<_>, _>>()?;
                        Ok(Some(marker(function, args)))
                    }
                    _ => Ok(None),
                }
            })();
            match r {
                Ok(x) => x,
                Err(m) => {
                    failure.get_or_insert(m);
                    Some(s.clone())
                }
            }
        });
        match failure {
            Some(m) => Err(m),
            None => Ok(out),
        }
    }

    fn contains_clock_equation(&self, eqs: &[flat::Equation]) -> bool {
        eqs.iter().any(|e| match &e.kind {
            flat::EquationKind::Simple { lhs, rhs } => self.is_clock(lhs) || self.is_clock(rhs),
            flat::EquationKind::If {
                branches,
                else_branch,
            } => {
                branches
                    .iter()
                    .any(|(_, b)| self.contains_clock_equation(b))
                    || self.contains_clock_equation(else_branch)
            }
            flat::EquationKind::For { body, .. } => self.contains_clock_equation(body),
            _ => false,
        })
    }

    /// Rewrites an equation list; `tick`: the clock of an enclosing clocked
    /// `when` (MLS 16.6).
    fn equations(&mut self, eqs: &[flat::Equation], tick: Option<usize>) -> Vec<flat::Equation> {
        let mut out = Vec::new();
        for e in eqs {
            if let Err(d) = self.equation(e, tick, &mut out) {
                self.diagnostics.push(d);
            }
        }
        out
    }

    fn equation(
        &mut self,
        e: &flat::Equation,
        tick: Option<usize>,
        out: &mut Vec<flat::Equation>,
    ) -> Result<(), Diagnostic> {
        let span = e.span;
        self.span = span;
        let fail = |m: String| error(m, span);
        match &e.kind {
            flat::EquationKind::Simple { lhs, rhs } => {
                if self.is_clock(lhs) || self.is_clock(rhs) {
                    if tick.is_some() {
                        return Err(fail("a clock equation inside a clocked when".into()));
                    }
                    // Arrays of clocks are equal element by element.
                    let dims = |x: &Expr| {
                        let n = sym::try_ref_name(x)?;
                        let v = self.model.variables.iter().find(|v| v.name == n)?;
                        let d: Option<Vec<usize>> = v
                            .dims
                            .iter()
                            .map(|d| match d {
                                flat::Dim::Fixed(k) => Some(*k as usize),
                                _ => None,
                            })
                            .collect();
                        d.filter(|d| !d.is_empty()).map(|d| (n.to_owned(), d))
                    };
                    if let (Some((a, da)), Some((b, db))) = (dims(lhs), dims(rhs)) {
                        if da != db {
                            return Err(fail(format!("clock arrays of sizes {da:?} and {db:?}")));
                        }
                        let names = crate::expand::element_names;
                        for (x, y) in names(&a, &da).into_iter().zip(names(&b, &db)) {
                            self.clocks.equalities.push((
                                ClockExpr::Var(x),
                                ClockExpr::Var(y),
                                span,
                            ));
                        }
                        return Ok(());
                    }
                    let a = self.clock_expr(lhs).map_err(fail)?;
                    let b = self.clock_expr(rhs).map_err(fail)?;
                    self.clocks.equalities.push((a, b, span));
                    return Ok(());
                }
                let lhs = self.data(lhs).map_err(fail)?;
                let mut rhs = self.data(rhs).map_err(fail)?;
                if let Some(k) = tick {
                    if matches!(lhs, Expr::Tuple(_)) {
                        return Err(fail(
                            "a function call with several outputs in a clocked when".into(),
                        ));
                    }
                    rhs = marker(TICK, vec![rhs, Expr::Integer(k as i64)]);
                }
                out.push(flat::Equation {
                    kind: flat::EquationKind::Simple { lhs, rhs },
                    span,
                });
            }
            flat::EquationKind::If {
                branches,
                else_branch,
            } => {
                if self.contains_clock_equation(std::slice::from_ref(e)) {
                    // A clock equation's branch must be known now (MLS 16.7.1).
                    for (c, body) in branches {
                        if self.condition(c).map_err(|m| clock_error(m, span))? {
                            out.extend(self.equations(body, tick));
                            return Ok(());
                        }
                    }
                    out.extend(self.equations(else_branch, tick));
                    return Ok(());
                }
                let mut bs = Vec::new();
                for (c, body) in branches {
                    bs.push((self.data(c).map_err(fail)?, self.equations(body, tick)));
                }
                let else_branch = self.equations(else_branch, tick);
                // A clocked if-equation with conditions known only at the
                // ticks, whose branches assign the same variables: one
                // conditional equation per variable (MLS 8.3.4), so that the
                // partition is solved branch-independently.
                let clocked = tick.is_some()
                    || bs
                        .iter()
                        .any(|(c, b)| uses_clocked(c) || b.iter().any(clocked_equation))
                    || else_branch.iter().any(clocked_equation);
                if clocked
                    && branches.iter().any(|(c, _)| self.condition(c).is_err())
                    && let Some(merged) = merge_branches(&bs, &else_branch, span)
                {
                    out.extend(merged);
                    return Ok(());
                }
                out.push(flat::Equation {
                    kind: flat::EquationKind::If {
                        branches: bs,
                        else_branch,
                    },
                    span,
                });
            }
            flat::EquationKind::For { iterators, body } => {
                if self.contains_clock_equation(body) {
                    return Err(fail("a clock equation inside a for-equation".into()));
                }
                out.push(flat::Equation {
                    kind: flat::EquationKind::For {
                        iterators: iterators.clone(),
                        body: self.equations(body, tick),
                    },
                    span,
                });
            }
            flat::EquationKind::When { branches } => {
                if branches.iter().any(|(c, _)| self.is_clock(c)) {
                    // A clocked when (MLS 16.6): its equations are clocked
                    // equations of its clock.
                    if branches.len() > 1 || tick.is_some() {
                        return Err(fail("a clocked when with elsewhen, or nested".into()));
                    }
                    let (c, body) = &branches[0];
                    let clock = self.clock_expr(c).map_err(fail)?;
                    let k = self.clocks.table.len();
                    self.clocks.table.push((clock, span));
                    out.extend(self.equations(body, Some(k)));
                    return Ok(());
                }
                if tick.is_some() {
                    return Err(fail("a when-equation inside a clocked when".into()));
                }
                let mut bs = Vec::new();
                for (c, body) in branches {
                    bs.push((self.data(c).map_err(fail)?, self.equations(body, None)));
                }
                out.push(flat::Equation {
                    kind: flat::EquationKind::When { branches: bs },
                    span,
                });
            }
            flat::EquationKind::Call { .. } => out.push(e.clone()),
        }
        Ok(())
    }
}

/// Whether `e` uses an operator of clocked partitions.
fn uses_clocked(e: &Expr) -> bool {
    let mut found = false;
    sym::walk(e, &mut |s| {
        if let Expr::Call {
            function,
            builtin: true,
            ..
        } = s
        {
            found |= matches!(
                function.as_str(),
                "previous" | "interval" | "firstTick" | SAMPLE | TICK
            ) || CROSSING[3..].contains(&function.as_str());
        }
    });
    found
}

fn clocked_equation(e: &flat::Equation) -> bool {
    match &e.kind {
        flat::EquationKind::Simple { lhs, rhs } => uses_clocked(lhs) || uses_clocked(rhs),
        flat::EquationKind::If {
            branches,
            else_branch,
        } => {
            branches
                .iter()
                .any(|(c, b)| uses_clocked(c) || b.iter().any(clocked_equation))
                || else_branch.iter().any(clocked_equation)
        }
        flat::EquationKind::For { body, .. } => body.iter().any(clocked_equation),
        _ => false,
    }
}

/// `if c1 then v = a1; … else v = b; … end if` as `v = if c1 then a1 else b`
/// per variable, when every branch is a list of `v = e` over the same `v`s.
fn merge_branches(
    branches: &[(Expr, Vec<flat::Equation>)],
    else_branch: &[flat::Equation],
    span: Span,
) -> Option<Vec<flat::Equation>> {
    let assignments = |body: &[flat::Equation]| -> Option<Vec<(Expr, Expr)>> {
        body.iter()
            .map(|e| match &e.kind {
                flat::EquationKind::Simple { lhs, rhs } if matches!(lhs, Expr::Ref(_)) => {
                    Some((lhs.clone(), rhs.clone()))
                }
                _ => None,
            })
            .collect()
    };
    let otherwise = assignments(else_branch)?;
    let mut arms = Vec::new();
    for (c, body) in branches {
        let a = assignments(body)?;
        if a.len() != otherwise.len() {
            return None;
        }
        arms.push((c, a));
    }
    let mut out = Vec::new();
    for (v, e) in &otherwise {
        let mut conditional = Vec::new();
        for (c, a) in &arms {
            let (_, x) = a.iter().find(|(w, _)| w == v)?;
            conditional.push(((*c).clone(), x.clone()));
        }
        out.push(flat::Equation {
            kind: flat::EquationKind::Simple {
                lhs: v.clone(),
                rhs: Expr::If {
                    branches: conditional,
                    else_value: Box::new(e.clone()),
                },
            },
            span,
        });
    }
    Some(out)
}

// ── Partitioning, clock inference and lowering ─────────────────────────

/// How a resolved clock ticks.
#[derive(Clone, Debug, PartialEq)]
enum Ticks {
    /// At `start + k·interval`, `k = 0, 1, …` (MLS 16.3: periodic clocks
    /// tick first at the start time).
    Periodic { start: f64, interval: f64 },
    /// When `condition` becomes true (MLS 16.3 event clock), at the base
    /// ticks `offset + m·step` (counted from 0; sub-clocks of an event
    /// clock, MLS 16.5.2).
    Event {
        condition: Expr,
        start_interval: f64,
        offset: i64,
        step: i64,
    },
}

#[derive(Clone, Debug, PartialEq)]
struct Resolved {
    ticks: Ticks,
    /// `Clock(c, solverMethod)` (MLS 16.8.1).
    solver: Option<String>,
}

/// What one scalar equation says about partitions and clocks.
#[derive(Default)]
struct Scan {
    /// Variables of the equation's partition (also inside `previous`).
    own: Vec<String>,
    /// Own variables outside `previous`: those the equation can be solved for.
    solvable: Vec<String>,
    /// Variables whose value at this tick the equation reads (for sorting).
    reads: Vec<String>,
    /// Clock expressions (`Clocks::table`) of `$sample`/`$tick` markers.
    clocks: Vec<usize>,
    /// Sub-clock conversions: operator, its arguments, the sampled variables.
    derived: Vec<(String, Vec<Expr>, Vec<String>)>,
    /// A clocked operator occurs (the partition is clocked).
    clocked: bool,
    /// `der` occurs (a continuous-time equation).
    der: bool,
}

struct UnionFind(Vec<usize>);

impl UnionFind {
    fn add(&mut self) -> usize {
        self.0.push(self.0.len());
        self.0.len() - 1
    }
    fn find(&mut self, mut a: usize) -> usize {
        while self.0[a] != a {
            self.0[a] = self.0[self.0[a]];
            a = self.0[a];
        }
        a
    }
    fn union(&mut self, a: usize, b: usize) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.0[b] = a;
        }
    }
}

fn clock_id(e: Option<&Expr>) -> Option<usize> {
    match e {
        Some(Expr::Integer(k)) if *k >= 0 => Some(*k as usize),
        _ => None,
    }
}

fn scan(e: &Expr, is_var: &dyn Fn(&str) -> bool, prev: bool, cross: bool, out: &mut Scan) {
    if let Some(name) = sym::try_ref_name(e) {
        if is_var(name) {
            if !cross {
                out.own.push(name.to_owned());
            }
            if !prev {
                out.reads.push(name.to_owned());
                if !cross {
                    out.solvable.push(name.to_owned());
                }
            }
        }
        return;
    }
    match e {
        Expr::Call {
            function,
            builtin: true,
            arguments,
            ..
        } => match function.as_str() {
            "previous" => {
                out.clocked = true;
                for a in arguments {
                    scan(a, is_var, true, cross, out);
                }
            }
            "interval" | "firstTick" => {
                // The argument only tells the clock (MLS 16.4): it links the
                // partitions without being read.
                out.clocked = true;
                let mut inner = Scan::default();
                for a in arguments {
                    scan(a, is_var, true, cross, &mut inner);
                }
                out.own.extend(inner.own);
            }
            SAMPLE | TICK => {
                out.clocked = true;
                if let Some(k) = clock_id(arguments.get(1)) {
                    out.clocks.push(k);
                }
                if let Some(a) = arguments.first() {
                    scan(a, is_var, prev, cross || function == SAMPLE, out);
                }
            }
            "subSample" | "superSample" | "shiftSample" | "backSample" => {
                out.clocked = true;
                if let Some(a) = arguments.first() {
                    let mut inner = Scan::default();
                    scan(a, is_var, prev, true, &mut inner);
                    out.reads.extend(inner.reads);
                    // The sampled partition: every variable of the argument,
                    // also inside `previous`.
                    let mut sources = Vec::new();
                    sym::walk(a, &mut |s| {
                        if let Some(n) = sym::try_ref_name(s)
                            && is_var(n)
                        {
                            sources.push(n.to_owned());
                        }
                    });
                    out.derived
                        .push((function.clone(), arguments[1..].to_vec(), sources));
                }
            }
            "hold" | "noClock" => {
                for a in arguments {
                    scan(a, is_var, prev, true, out);
                }
            }
            "der" => {
                out.der = true;
                arguments
                    .iter()
                    .for_each(|a| scan(a, is_var, prev, cross, out));
            }
            _ => arguments
                .iter()
                .for_each(|a| scan(a, is_var, prev, cross, out)),
        },
        Expr::Call { arguments, .. } => arguments
            .iter()
            .for_each(|a| scan(a, is_var, prev, cross, out)),
        Expr::Unary { operand, .. } => scan(operand, is_var, prev, cross, out),
        Expr::Binary { lhs, rhs, .. } => {
            scan(lhs, is_var, prev, cross, out);
            scan(rhs, is_var, prev, cross, out);
        }
        Expr::If {
            branches,
            else_value,
        } => {
            for (c, v) in branches {
                scan(c, is_var, prev, cross, out);
                scan(v, is_var, prev, cross, out);
            }
            scan(else_value, is_var, prev, cross, out);
        }
        Expr::Array(items) => items.iter().for_each(|a| scan(a, is_var, prev, cross, out)),
        _ => {}
    }
}

/// `sample(u, c)` is the left limit of `u` at the tick (MLS 16.5.1): its
/// variables read their values from before the event, `pre(v)`.
fn left_limits(e: &Expr, is_var: &dyn Fn(&str) -> bool) -> Expr {
    sym::map(e, &mut |s| match s {
        Expr::Call {
            function,
            builtin: true,
            arguments,
            ..
        } if function == SAMPLE => arguments.first().map(|u| {
            sym::map(u, &mut |v| {
                sym::try_ref_name(v)
                    .filter(|n| is_var(n))
                    .map(|_| sym::call("pre", vec![v.clone()]))
            })
        }),
        _ => None,
    })
}

/// Replaces the operators that read another partition's last value
/// (`hold`, `noClock`, the sampling markers) by their argument.
fn unwrap_crossing(e: &Expr) -> Expr {
    sym::map(e, &mut |s| match s {
        Expr::Call {
            function,
            builtin: true,
            arguments,
            ..
        } if CROSSING.contains(&function.as_str()) || function == TICK => {
            arguments.first().map(unwrap_crossing)
        }
        _ => None,
    })
}

struct Inference<'x, 'a> {
    ex: &'x Expander<'a>,
    uf: UnionFind,
    vars: HashMap<String, usize>,
    defs: Vec<(usize, ClockExpr, Span)>,
    memo: HashMap<usize, Option<Result<Resolved, String>>>,
    busy: HashSet<usize>,
    start_time: f64,
}

impl Inference<'_, '_> {
    fn var(&mut self, name: &str) -> usize {
        if let Some(&n) = self.vars.get(name) {
            return n;
        }
        let n = self.uf.add();
        self.vars.insert(name.to_owned(), n);
        n
    }

    /// A node standing for a clock expression.
    fn node(&mut self, c: &ClockExpr, span: Span) -> Option<usize> {
        match c {
            ClockExpr::Inferred => None,
            ClockExpr::Var(v) => Some(self.var(v)),
            ClockExpr::Node(n) => Some(*n),
            other => {
                let n = self.uf.add();
                self.defs.push((n, other.clone(), span));
                Some(n)
            }
        }
    }

    fn equal(&mut self, a: &ClockExpr, b: &ClockExpr, span: Span) {
        if let (Some(x), Some(y)) = (self.node(a, span), self.node(b, span)) {
            self.uf.union(x, y);
        }
    }

    fn number(&self, e: &Expr) -> Result<f64, String> {
        let s = self.ex.scalar(e)?;
        self.ex.eval(&s)
    }

    /// The clock of a node: `None` when nothing determines it.
    fn resolve(&mut self, node: usize) -> Option<Result<Resolved, String>> {
        let root = self.uf.find(node);
        if let Some(r) = self.memo.get(&root) {
            return r.clone();
        }
        if !self.busy.insert(root) {
            return None;
        }
        let mut result = None;
        for k in 0..self.defs.len() {
            let n = self.defs[k].0;
            if self.uf.find(n) != root {
                continue;
            }
            let c = self.defs[k].1.clone();
            match self.eval(&c) {
                Some(Ok(r)) => {
                    result = Some(Ok(r));
                    break;
                }
                Some(Err(m)) => {
                    result.get_or_insert(Err(m));
                }
                None => {}
            }
        }
        self.busy.remove(&root);
        self.memo.insert(root, result.clone());
        result
    }

    fn eval(&mut self, c: &ClockExpr) -> Option<Result<Resolved, String>> {
        let periodic = |start: f64, interval: f64| -> Result<Resolved, String> {
            if interval > 0.0 && interval.is_finite() && start.is_finite() {
                Ok(Resolved {
                    ticks: Ticks::Periodic { start, interval },
                    solver: None,
                })
            } else {
                Err(format!("a clock with the interval {interval}"))
            }
        };
        let factor = |inf: &Self, f: &Expr| -> Option<Result<f64, String>> {
            match inf.number(f) {
                Ok(0.0) => None,
                Ok(v) if v > 0.0 && v.fract() == 0.0 => Some(Ok(v)),
                Ok(v) => Some(Err(format!("the sub-sampling factor {v}"))),
                Err(m) => Some(Err(m)),
            }
        };
        Some(match c {
            ClockExpr::Inferred => return None,
            ClockExpr::Var(v) => {
                let n = self.var(v);
                return self.resolve(n);
            }
            ClockExpr::Node(n) => return self.resolve(*n),
            ClockExpr::Rational {
                counter,
                resolution,
            } => (|| {
                let c = self.number(counter)?;
                let r = self.number(resolution)?;
                periodic(self.start_time, c / r)
            })(),
            ClockExpr::Real(interval) => self
                .number(interval)
                .and_then(|i| periodic(self.start_time, i)),
            ClockExpr::Event(condition, start_interval) => (|| {
                Ok(Resolved {
                    ticks: Ticks::Event {
                        condition: self.ex.scalar(condition)?,
                        start_interval: self.number(start_interval)?,
                        offset: 0,
                        step: 1,
                    },
                    solver: None,
                })
            })(),
            ClockExpr::Solver(base, method) => {
                let mut r = self.eval(base)?;
                if let Ok(r) = &mut r {
                    r.solver = Some(method.clone());
                }
                r
            }
            ClockExpr::Sub(base, f) | ClockExpr::Super(base, f) => {
                let f = match factor(self, f)? {
                    Ok(f) => f,
                    Err(m) => return Some(Err(m)),
                };
                let sub = matches!(c, ClockExpr::Sub(..));
                match self.eval(base)? {
                    Ok(Resolved {
                        ticks: Ticks::Periodic { start, interval },
                        solver,
                    }) => periodic(start, if sub { interval * f } else { interval / f })
                        .map(|r| Resolved { solver, ..r }),
                    Ok(_) if f == 1.0 => self.eval(base)?,
                    Ok(Resolved {
                        ticks:
                            Ticks::Event {
                                condition,
                                start_interval,
                                offset,
                                step,
                            },
                        solver,
                    }) if sub => Ok(Resolved {
                        ticks: Ticks::Event {
                            condition,
                            start_interval,
                            offset,
                            step: step * f as i64,
                        },
                        solver,
                    }),
                    Ok(_) => Err("superSample of an event clock".into()),
                    Err(m) => Err(m),
                }
            }
            ClockExpr::Shift(base, k, r) | ClockExpr::Back(base, k, r) => {
                let shift = match (self.number(k), self.number(r)) {
                    (Ok(k), Ok(r)) if r > 0.0 && k >= 0.0 => k / r,
                    (Err(m), _) | (_, Err(m)) => return Some(Err(m)),
                    _ => return Some(Err("a negative shift or resolution".into())),
                };
                let back = matches!(c, ClockExpr::Back(..));
                match self.eval(base)? {
                    Ok(Resolved {
                        ticks: Ticks::Periodic { start, interval },
                        solver,
                    }) => {
                        let d = shift * interval;
                        periodic(if back { start - d } else { start + d }, interval)
                            .map(|r| Resolved { solver, ..r })
                    }
                    Ok(_) if shift == 0.0 => self.eval(base)?,
                    // An event clock is shifted by whole ticks (MLS 16.5.2:
                    // resolution 1).
                    Ok(Resolved {
                        ticks:
                            Ticks::Event {
                                condition,
                                start_interval,
                                offset,
                                step,
                            },
                        solver,
                    }) if !back && shift.fract() == 0.0 => Ok(Resolved {
                        ticks: Ticks::Event {
                            condition,
                            start_interval,
                            offset: offset + shift as i64 * step,
                            step,
                        },
                        solver,
                    }),
                    Ok(_) => Err(format!(
                        "{} of an event clock",
                        if back {
                            "backSample".to_owned()
                        } else {
                            format!("shiftSample by {shift} ticks")
                        }
                    )),
                    Err(m) => Err(m),
                }
            }
        })
    }
}

/// The `when` condition of a clock's ticks. `counters`: the tick counters
/// of the event clocks that are sub-sampled or shifted (their condition and
/// counter variable).
fn condition(r: &Resolved, start_time: f64, counters: &mut Vec<(Expr, String)>) -> Expr {
    match &r.ticks {
        Ticks::Periodic { start, interval } => {
            // Ticks before the start time are not executed (backSample).
            let mut s = *start;
            if s < start_time {
                let k = ((start_time - s) / interval - 1e-9).ceil();
                s += k * interval;
            }
            sym::call("sample", vec![Expr::Real(s), Expr::Real(*interval)])
        }
        Ticks::Event {
            condition,
            offset: 0,
            step: 1,
            ..
        } => event_ticks(condition),
        Ticks::Event {
            condition,
            offset,
            step,
            ..
        } => {
            let name = match counters.iter().find(|(c, _)| c == condition) {
                Some((_, n)) => n.clone(),
                None => {
                    let n = format!("$eventTicks{}", counters.len());
                    counters.push((condition.clone(), n.clone()));
                    n
                }
            };
            // The base ticks before this one: `pre` of the counter.
            let count = sym::call("pre", vec![sym::var(&name)]);
            let since = sym::sub(count, Expr::Integer(*offset));
            let mut c = sym::bin(
                BinaryOp::And,
                event_ticks(condition),
                sym::bin(BinaryOp::Ge, since.clone(), Expr::Integer(0)),
            );
            if *step > 1 {
                c = sym::bin(
                    BinaryOp::And,
                    c,
                    sym::bin(
                        BinaryOp::Eq,
                        sym::call("mod", vec![since, Expr::Integer(*step)]),
                        Expr::Integer(0),
                    ),
                );
            }
            c
        }
    }
}

/// The `when` condition of an event clock's base ticks: `condition and
/// not initial()`. MLS 16.3: the clock ticks when `edge(condition)` becomes
/// true, and at the initialization `pre(condition)` is `false` (a Boolean's
/// start), so a condition that holds at the initialization ticks at the
/// start time: in the initial event's pass after the one of `initial()`,
/// as a periodic clock's first tick. Plain `when condition` would not (its
/// pre value after the initialization is its value there, MLS 8.6); the
/// `initial()` makes the condition false at the initialization, so every
/// target takes its pre value as false there.
fn event_ticks(condition: &Expr) -> Expr {
    sym::bin(
        BinaryOp::And,
        condition.clone(),
        Expr::Unary {
            op: UnaryOp::Not,
            operand: Box::new(sym::call("initial", Vec::new())),
        },
    )
}

fn call_previous(name: &str) -> Expr {
    sym::call("previous", vec![sym::var(name)])
}

/// A discrete variable of the lowering, with its start value.
fn auxiliary(name: String, ty: flat::Type, start: f64, what: &str, span: Span) -> dae::Variable {
    dae::Variable {
        name,
        role: Role::Discrete,
        ty,
        causality: flat::Causality::None,
        binding: None,
        value: None,
        start: Some(Expr::Real(start)),
        start_value: Some(start),
        fixed: Some(true),
        nominal: None,
        state_select: None,
        description: Some(what.into()),
        span,
    }
}

/// One clocked equation, matched and ready to be solved.
struct Clocked {
    eq: usize,
    var: String,
    partition: usize,
}

/// Lowers the clocked partitions of the scalar equations `eqs` (see the
/// module documentation): their equations leave `eqs` and become `when`
/// clauses appended to `whens`; the variables of clocked partitions become
/// discrete. Returns the auxiliary discrete variables it adds.
pub(crate) fn lower(
    ex: &mut Expander<'_>,
    clocks: &Clocks,
    eqs: &mut Vec<ScalarEq>,
    whens: &mut Vec<WhenEq>,
    span: Span,
) -> Vec<dae::Variable> {
    // The auxiliary values of inlined functions are equations too: those
    // of a clocked partition become its discrete variables.
    let aux = std::mem::take(&mut *ex.aux.borrow_mut());
    let n_model = eqs.len();
    let aux_names: HashSet<String> = aux.iter().map(|(n, _)| n.clone()).collect();
    eqs.extend(aux.into_iter().map(|(name, value)| ScalarEq {
        lhs: sym::var(&name),
        rhs: value,
        span,
    }));
    let mut aux_names = aux_names;
    hoist_crossing_arguments(eqs, &mut aux_names, span);
    let (mut extra, gone) = lower_scalar(ex, clocks, eqs, whens, &aux_names, span);
    let mut back = Vec::new();
    let mut kept = Vec::new();
    for (i, e) in std::mem::take(eqs).into_iter().enumerate() {
        let aux_name = (i >= n_model)
            .then(|| sym::try_ref_name(&e.lhs).filter(|n| aux_names.contains(*n)))
            .flatten()
            .map(str::to_owned);
        match (gone.contains(&i), aux_name) {
            (true, Some(name)) => extra.push(dae::Variable::introduced(
                name,
                Role::Discrete,
                Some("an intermediate value of an inlined function in a clocked partition"),
                span,
            )),
            (true, None) => {}
            (false, Some(name)) => back.push((name, e.rhs)),
            (false, None) => kept.push(e),
        }
    }
    *eqs = kept;
    *ex.aux.borrow_mut() = back;
    extra
}

/// The argument of `hold`, `noClock` and the sub-clock conversions is
/// evaluated in the partition it comes from, at that partition's ticks
/// (MLS 16.5): an argument that is not a variable becomes an auxiliary
/// variable `$clockedK` of its own equation, e.g. `shiftSample(previous(u))`
/// reads `previous(u)` of `u`'s last tick, not of the shifted one.
fn hoist_crossing_arguments(eqs: &mut Vec<ScalarEq>, aux: &mut HashSet<String>, span: Span) {
    let mut new = Vec::new();
    for e in eqs.iter_mut() {
        for side in [&mut e.lhs, &mut e.rhs] {
            *side = sym::map(side, &mut |s| match s {
                Expr::Call {
                    function,
                    builtin: true,
                    arguments,
                    named,
                } if CROSSING[1..].contains(&function.as_str())
                    && arguments
                        .first()
                        .is_some_and(|a| sym::try_ref_name(a).is_none() && uses_clocked(a)) =>
                {
                    let name = format!("$clocked{}", aux.len());
                    aux.insert(name.clone());
                    new.push(ScalarEq {
                        lhs: sym::var(&name),
                        rhs: arguments[0].clone(),
                        span,
                    });
                    let mut arguments = arguments.clone();
                    arguments[0] = sym::var(&name);
                    Some(Expr::Call {
                        function: function.clone(),
                        builtin: true,
                        arguments,
                        named: named.clone(),
                    })
                }
                _ => None,
            });
        }
    }
    eqs.append(&mut new);
}

/// [`lower`] over the model's and the auxiliary equations: the clocked
/// equations it turned into `when`s (by index) and the variables it adds.
fn lower_scalar(
    ex: &mut Expander<'_>,
    clocks: &Clocks,
    eqs: &mut Vec<ScalarEq>,
    whens: &mut Vec<WhenEq>,
    aux_names: &HashSet<String>,
    span: Span,
) -> (Vec<dae::Variable>, HashSet<usize>) {
    let mut diagnostics = Vec::new();
    let is_var = |n: &str| {
        aux_names.contains(n)
            || ex
                .index
                .get(n)
                .is_some_and(|&i| ex.scalars[i].flat.variability > flat::Variability::Parameter)
    };
    let scans: Vec<Scan> = eqs
        .iter()
        .map(|e| {
            let mut s = Scan::default();
            scan(&e.lhs, &is_var, false, false, &mut s);
            scan(&e.rhs, &is_var, false, false, &mut s);
            s
        })
        .collect();
    // Partitions (MLS 16.7.2): equations sharing a variable outside the
    // partition-crossing operators.
    let mut uf = UnionFind(Vec::new());
    for _ in 0..eqs.len() {
        uf.add();
    }
    let mut first_eq: HashMap<String, usize> = HashMap::new();
    for (i, s) in scans.iter().enumerate() {
        for v in &s.own {
            match first_eq.get(v.as_str()) {
                Some(&j) => uf.union(i, j),
                None => {
                    first_eq.insert(v.clone(), i);
                }
            }
        }
    }
    let mut scans = scans;
    let mut members: HashMap<usize, Vec<usize>> = HashMap::new();
    for i in 0..eqs.len() {
        let r = uf.find(i);
        members.entry(r).or_default().push(i);
    }
    let mut partitions: Vec<Vec<usize>> = members
        .into_values()
        .filter(|m| m.iter().any(|&i| scans[i].clocked))
        .collect();
    partitions.sort_by_key(|m| m[0]);
    if partitions.is_empty() && clocks.table.is_empty() && clocks.equalities.is_empty() {
        unwrap_all(eqs, whens);
        return (Vec::new(), HashSet::new());
    }
    let partition_of_eq: HashMap<usize, usize> = partitions
        .iter()
        .enumerate()
        .flat_map(|(p, m)| m.iter().map(move |&i| (i, p)))
        .collect();
    let partition_of_var = |v: &str| {
        first_eq
            .get(v)
            .and_then(|i| partition_of_eq.get(i))
            .copied()
    };

    // Clock inference (MLS 16.7.3–16.7.5).
    let np = partitions.len();
    let mut inf = Inference {
        ex: &*ex,
        uf: UnionFind((0..np + clocks.table.len()).collect()),
        vars: HashMap::new(),
        defs: Vec::new(),
        memo: HashMap::new(),
        busy: HashSet::new(),
        start_time: clocks.start_time,
    };
    for (k, (c, span)) in clocks.table.iter().enumerate() {
        let n = np + k;
        inf.equal(&ClockExpr::Node(n), c, *span);
    }
    for (a, b, span) in &clocks.equalities {
        inf.equal(a, b, *span);
    }
    for (p, m) in partitions.iter().enumerate() {
        for &i in m {
            for &k in &scans[i].clocks {
                if k < clocks.table.len() {
                    inf.uf.union(p, np + k);
                }
            }
            for (op, args, sources) in &scans[i].derived {
                let Some(q) = sources.iter().find_map(|v| partition_of_var(v)) else {
                    continue;
                };
                let arg = |k: usize| args.get(k).cloned().unwrap_or(Expr::Integer(0));
                // The clock of the result from the argument's, and the
                // argument's from the result's (inference runs both ways).
                let (forward, backward) = {
                    let (x, y) = (Box::new(ClockExpr::Node(q)), Box::new(ClockExpr::Node(p)));
                    match op.as_str() {
                        "subSample" => (ClockExpr::Sub(x, arg(0)), ClockExpr::Super(y, arg(0))),
                        "superSample" => (ClockExpr::Super(x, arg(0)), ClockExpr::Sub(y, arg(0))),
                        "shiftSample" => (
                            ClockExpr::Shift(x, arg(0), arg(1)),
                            ClockExpr::Back(y, arg(0), arg(1)),
                        ),
                        _ => (
                            ClockExpr::Back(x, arg(0), arg(1)),
                            ClockExpr::Shift(y, arg(0), arg(1)),
                        ),
                    }
                };
                inf.defs.push((p, forward, eqs[i].span));
                inf.defs.push((q, backward, eqs[i].span));
            }
        }
    }
    let mut resolved: Vec<Option<Resolved>> = Vec::new();
    let mut discretized: Vec<(usize, f64, bool)> = Vec::new();
    for (p, m) in partitions.iter().enumerate() {
        let span = eqs[m[0]].span;
        match inf.resolve(p) {
            Some(Ok(r)) => {
                let euler = match (&r.solver, &r.ticks) {
                    (Some(method), Ticks::Periodic { interval, .. })
                        if method == "ExplicitEuler" || method == "ImplicitEuler" =>
                    {
                        Some((*interval, method == "ExplicitEuler"))
                    }
                    _ => None,
                };
                if let Some((h, explicit)) = euler
                    && m.iter().any(|&i| scans[i].der)
                {
                    discretized.push((p, h, explicit));
                    resolved.push(Some(r));
                } else if let Some(&i) = m.iter().find(|&&i| scans[i].der) {
                    diagnostics.push(error(
                        format!(
                            "a continuous-time equation in a clocked partition (solverMethod {:?}, MLS 16.8)",
                            r.solver.as_deref().unwrap_or("none")
                        ),
                        eqs[i].span,
                    ));
                    resolved.push(None);
                } else {
                    resolved.push(Some(r));
                }
            }
            Some(Err(m)) => {
                diagnostics.push(error(format!("the clock of this partition: {m}"), span));
                resolved.push(None);
            }
            None => {
                diagnostics.push(clock_error(
                    "the clock of this clocked partition cannot be inferred (MLS 16.7.5)".into(),
                    span,
                ));
                resolved.push(None);
            }
        }
    }
    drop(inf);
    // Discretized continuous-time partitions (MLS 16.8): `der(x)` becomes
    // the clocked variable `$der.x`, and `x` is integrated from the previous
    // tick, `x = previous(x) + h·previous($der.x)` (ExplicitEuler) or
    // `+ h·$der.x` (ImplicitEuler); at the first tick `x` keeps its start.
    let mut ders: Vec<String> = Vec::new();
    for &(p, h, explicit) in &discretized {
        let mut states: Vec<String> = Vec::new();
        for &i in &partitions[p].clone() {
            if !scans[i].der {
                continue;
            }
            let e = &mut eqs[i];
            for side in [&mut e.lhs, &mut e.rhs] {
                *side = sym::map(side, &mut |s| {
                    let x = sym::try_der_name(s)?;
                    if !states.iter().any(|y| y == x) {
                        states.push(x.to_owned());
                    }
                    Some(sym::var(&format!("$der.{x}")))
                });
            }
        }
        for x in states {
            let d = format!("$der.{x}");
            let rate = if explicit {
                call_previous(&d)
            } else {
                sym::var(&d)
            };
            let span = eqs[partitions[p][0]].span;
            partitions[p].push(eqs.len());
            eqs.push(ScalarEq {
                lhs: sym::var(&x),
                rhs: Expr::If {
                    branches: vec![(sym::call("firstTick", vec![]), call_previous(&x))],
                    else_value: Box::new(sym::add(
                        call_previous(&x),
                        sym::mul(Expr::Real(h), rate),
                    )),
                },
                span,
            });
            ders.push(d);
        }
    }
    if !ders.is_empty() {
        let is_var = |n: &str| is_var(n) || ders.iter().any(|d| d == n);
        for &(p, _, _) in &discretized {
            for &i in &partitions[p] {
                let mut s = Scan::default();
                scan(&eqs[i].lhs, &is_var, false, false, &mut s);
                scan(&eqs[i].rhs, &is_var, false, false, &mut s);
                if i < scans.len() {
                    scans[i] = s;
                } else {
                    scans.push(s);
                }
            }
        }
    }

    // Matching inside each partition (MLS 16.7.2: a partition is solved
    // for its own variables).
    let mut clocked: Vec<Clocked> = Vec::new();
    for (p, m) in partitions.iter().enumerate() {
        if resolved[p].is_none() {
            continue;
        }
        let mut vars: Vec<&str> = Vec::new();
        let mut var_index: HashMap<&str, usize> = HashMap::new();
        for &i in m {
            for v in &scans[i].own {
                if !var_index.contains_key(v.as_str()) {
                    var_index.insert(v, vars.len());
                    vars.push(v);
                }
            }
        }
        if vars.len() != m.len() {
            diagnostics.push(clock_error(
                format!(
                    "this clocked partition has {} equations for {} variables ({})",
                    m.len(),
                    vars.len(),
                    vars.iter().take(8).copied().collect::<Vec<_>>().join(", ")
                ),
                eqs[m[0]].span,
            ));
            continue;
        }
        let adj: Vec<Vec<usize>> = m
            .iter()
            .map(|&i| {
                let mut a: Vec<usize> = scans[i]
                    .solvable
                    .iter()
                    .map(|v| var_index[v.as_str()])
                    .collect();
                a.sort_unstable();
                a.dedup();
                a
            })
            .collect();
        let (_, var_of) = structure::matching(&adj, vars.len());
        for (k, &i) in m.iter().enumerate() {
            match var_of[k] {
                Some(v) => clocked.push(Clocked {
                    eq: i,
                    var: vars[v].to_owned(),
                    partition: p,
                }),
                None => diagnostics.push(clock_error(
                    "this clocked equation is structurally singular: no variable of its partition is left for it".into(),
                    eqs[i].span,
                )),
            }
        }
    }
    if diagnostics.iter().any(Diagnostic::is_error) {
        ex.diagnostics.append(&mut diagnostics);
        return (Vec::new(), HashSet::new());
    }

    // One sorted order for all clocked equations, so that sub-clocked
    // partitions follow the partitions they sample.
    let by_var: HashMap<&str, usize> = clocked
        .iter()
        .enumerate()
        .map(|(g, c)| (c.var.as_str(), g))
        .collect();
    let deps: Vec<Vec<usize>> = clocked
        .iter()
        .enumerate()
        .map(|(g, c)| {
            let mut d: Vec<usize> = scans[c.eq]
                .reads
                .iter()
                .filter_map(|v| by_var.get(v.as_str()).copied())
                .filter(|&h| h != g)
                .collect();
            d.sort_unstable();
            d.dedup();
            d
        })
        .collect();
    let order = structure::tarjan(&deps);
    let mut first_ticks: HashMap<usize, String> = HashMap::new();
    let mut last_ticks: HashMap<usize, String> = HashMap::new();
    let mut counters: Vec<(Expr, String)> = Vec::new();
    let mut extra: Vec<dae::Variable> = ders
        .iter()
        .map(|d| {
            auxiliary(
                d.clone(),
                flat::Type::Real,
                0.0,
                "the derivative of a discretized state",
                span,
            )
        })
        .collect();
    let mut new_whens: Vec<WhenEq> = Vec::new();
    let mut last_condition: Option<Expr> = None;
    for scc in &order {
        if scc.len() > 1 {
            let names: Vec<&str> = scc.iter().map(|&g| clocked[g].var.as_str()).collect();
            diagnostics.push(error(
                format!(
                    "an algebraic loop in a clocked partition ({})",
                    names.join(", ")
                ),
                eqs[clocked[scc[0]].eq].span,
            ));
            continue;
        }
        let c = &clocked[scc[0]];
        let r = resolved[c.partition].as_ref().expect("resolved partition");
        let e = &eqs[c.eq];
        let mut previous: HashMap<String, Expr> = HashMap::new();
        let mut failure = None;
        let mut rewrite = |x: &Expr| {
            sym::map(
                &unwrap_crossing(&left_limits(x, &is_var)),
                &mut |s| match s {
                    Expr::Call {
                        function,
                        builtin: true,
                        arguments,
                        ..
                    } => match (function.as_str(), arguments.as_slice()) {
                        ("previous", [a]) => match sym::try_ref_name(a) {
                            Some(n) => {
                                let key = format!("previous({n})");
                                previous.insert(key.clone(), sym::call("pre", vec![a.clone()]));
                                Some(sym::var(&key))
                            }
                            None => {
                                failure.get_or_insert(format!("`previous({a})`"));
                                None
                            }
                        },
                        ("interval", _) => match &r.ticks {
                            Ticks::Periodic { interval, .. } => Some(Expr::Real(*interval)),
                            // The time since the previous tick; `startInterval`
                            // at the first one (MLS 16.3, 16.4). The tick's own
                            // `when` updates `$firstTick`/`$lastTick` at the
                            // same instant (simultaneous equations): their
                            // values before it are the pre values.
                            Ticks::Event { start_interval, .. } => {
                                let n = first_ticks.len();
                                let first = first_ticks
                                    .entry(c.partition)
                                    .or_insert_with(|| format!("$firstTick{n}"))
                                    .clone();
                                let n = last_ticks.len();
                                let last = last_ticks
                                    .entry(c.partition)
                                    .or_insert_with(|| format!("$lastTick{n}"));
                                Some(Expr::If {
                                    branches: vec![(
                                        sym::call("pre", vec![sym::var(&first)]),
                                        Expr::Real(*start_interval),
                                    )],
                                    else_value: Box::new(sym::sub(
                                        sym::var("time"),
                                        sym::call("pre", vec![sym::var(last)]),
                                    )),
                                })
                            }
                        },
                        // True at the first tick (MLS 16.4): before the
                        // tick's update of `$firstTick` at the same instant.
                        ("firstTick", _) => {
                            let n = first_ticks.len();
                            let name = first_ticks
                                .entry(c.partition)
                                .or_insert_with(|| format!("$firstTick{n}"));
                            Some(sym::call("pre", vec![sym::var(name)]))
                        }
                        _ => None,
                    },
                    _ => None,
                },
            )
        };
        let lhs = rewrite(&e.lhs);
        let rhs = rewrite(&e.rhs);
        if let Some(m) = failure {
            diagnostics.push(error(m, e.span));
            continue;
        }
        let Some(value) = structure::solve_for(&lhs, &rhs, &sym::var(&c.var)) else {
            diagnostics.push(error(
                format!(
                    "the clocked equation `{} = {}` solved for `{}` (not linear in it)",
                    e.lhs, e.rhs, c.var
                ),
                e.span,
            ));
            continue;
        };
        let value = sym::map(&value, &mut |s| {
            sym::try_ref_name(s).and_then(|n| previous.get(n).cloned())
        });
        let cond = condition(r, clocks.start_time, &mut counters);
        let action = WhenAction::Assign {
            target: c.var.clone(),
            value,
            span: e.span,
        };
        match new_whens.last_mut() {
            Some(w) if last_condition.as_ref() == Some(&cond) => w.branches[0].actions.push(action),
            _ => {
                new_whens.push(WhenEq {
                    branches: vec![WhenBranch {
                        condition: cond.clone(),
                        actions: vec![action],
                        span: e.span,
                    }],
                    span: e.span,
                });
                last_condition = Some(cond);
            }
        }
    }
    // At every tick of its partition: `firstTick()` is false from the
    // second tick on (MLS 16.4), the last tick time of event clocks for
    // `interval()` (the partition's equations read both through pre(): the
    // values before the tick), and the tick counters of event clocks.
    let mut ticks: Vec<(usize, String, Expr, flat::Type, f64, &str)> = Vec::new();
    for (p, name) in first_ticks {
        ticks.push((
            p,
            name,
            Expr::Bool(false),
            flat::Type::Boolean,
            1.0,
            "firstTick()",
        ));
    }
    for (p, name) in last_ticks {
        ticks.push((
            p,
            name,
            sym::var("time"),
            flat::Type::Real,
            clocks.start_time,
            "the last tick of an event clock",
        ));
    }
    ticks.sort_by(|a, b| a.1.cmp(&b.1));
    let mut tick_whens = Vec::new();
    for (p, name, value, ty, start, what) in ticks {
        let r = resolved[p].as_ref().expect("resolved partition");
        let span = eqs[partitions[p][0]].span;
        tick_whens.push(WhenEq {
            branches: vec![WhenBranch {
                condition: condition(r, clocks.start_time, &mut counters),
                actions: vec![WhenAction::Assign {
                    target: name.clone(),
                    value,
                    span,
                }],
                span,
            }],
            span,
        });
        extra.push(auxiliary(name, ty, start, what, span));
    }
    new_whens.append(&mut tick_whens);
    for (c, name) in counters {
        new_whens.push(WhenEq {
            branches: vec![WhenBranch {
                condition: event_ticks(&c),
                actions: vec![WhenAction::Assign {
                    target: name.clone(),
                    value: sym::add(sym::call("pre", vec![sym::var(&name)]), Expr::Integer(1)),
                    span,
                }],
                span,
            }],
            span,
        });
        extra.push(auxiliary(
            name,
            flat::Type::Integer,
            0.0,
            "the ticks of an event clock",
            span,
        ));
    }
    if diagnostics.iter().any(Diagnostic::is_error) {
        ex.diagnostics.append(&mut diagnostics);
        return (Vec::new(), HashSet::new());
    }
    for c in &clocked {
        if let Some(&i) = ex.index.get(&c.var) {
            ex.scalars[i].when_assigned = true;
        }
    }
    let gone: HashSet<usize> = clocked.iter().map(|c| c.eq).collect();
    unwrap_all(eqs, whens);
    whens.append(&mut new_whens);
    (extra, gone)
}

/// `hold(u)` and `noClock(u)` in continuous-time equations and `when`s
/// read the last value of `u` (MLS 16.4, 16.5.1).
fn unwrap_all(eqs: &mut [ScalarEq], whens: &mut [WhenEq]) {
    for e in eqs.iter_mut() {
        e.lhs = unwrap_crossing(&e.lhs);
        e.rhs = unwrap_crossing(&e.rhs);
    }
    for w in whens.iter_mut() {
        for b in &mut w.branches {
            b.condition = unwrap_crossing(&b.condition);
            for a in &mut b.actions {
                match a {
                    WhenAction::Assign { value, .. } | WhenAction::Reinit { value, .. } => {
                        *value = unwrap_crossing(value)
                    }
                    WhenAction::Assert { condition, .. } => *condition = unwrap_crossing(condition),
                    WhenAction::Terminate { .. } => {}
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::{Config, build_dae, sym};
    use causa_base::{FileId, Span};
    use causa_ir::dae::{self, Role, WhenAction};
    use causa_ir::flat::{self, Expr};

    fn span(k: usize) -> Span {
        Span::new(FileId(0), k..k + 1)
    }

    fn variable(name: &str, ty: flat::Type, variability: flat::Variability) -> flat::Variable {
        flat::Variable {
            name: name.into(),
            ty,
            dims: Vec::new(),
            variability,
            causality: flat::Causality::None,
            connector: None,
            is_final: false,
            evaluate: false,
            protected: false,
            binding: None,
            attributes: Vec::new(),
            description: None,
            span: span(0),
        }
    }

    fn real(name: &str) -> flat::Variable {
        variable(name, flat::Type::Real, flat::Variability::Continuous)
    }

    fn clock(name: &str) -> flat::Variable {
        variable(name, flat::Type::Clock, flat::Variability::Continuous)
    }

    fn parameter(name: &str, value: f64) -> flat::Variable {
        let mut v = variable(name, flat::Type::Real, flat::Variability::Parameter);
        v.binding = Some(Expr::Real(value));
        v
    }

    fn eq(k: usize, lhs: Expr, rhs: Expr) -> flat::Equation {
        flat::Equation {
            kind: flat::EquationKind::Simple { lhs, rhs },
            span: span(k),
        }
    }

    fn r(name: &str) -> Expr {
        sym::var(name)
    }

    fn call(f: &str, args: Vec<Expr>) -> Expr {
        sym::call(f, args)
    }

    fn model(variables: Vec<flat::Variable>, equations: Vec<flat::Equation>) -> flat::Model {
        flat::Model {
            name: "M".into(),
            description: None,
            types: Vec::new(),
            functions: Vec::new(),
            constants: Vec::new(),
            variables,
            equations,
            initial_equations: Vec::new(),
            algorithms: Vec::new(),
            initial_algorithms: Vec::new(),
            annotation: None,
            span: span(0),
        }
    }

    fn build(m: &flat::Model) -> dae::Dae {
        let (dae, diagnostics) = build_dae(m, &Config::default());
        dae.unwrap_or_else(|| panic!("{diagnostics:#?}"))
    }

    fn errors(m: &flat::Model) -> Vec<String> {
        let (dae, diagnostics) = build_dae(m, &Config::default());
        assert!(dae.is_none());
        diagnostics
            .into_iter()
            .filter(|d| d.is_error())
            .map(|d| d.message)
            .collect()
    }

    /// `(start, interval)` of the sample each variable's assignment waits for.
    fn schedule(d: &dae::Dae, var: &str) -> (f64, f64) {
        for w in &d.whens {
            for b in &w.branches {
                let assigns = b
                    .actions
                    .iter()
                    .any(|a| matches!(a, WhenAction::Assign { target, .. } if target == var));
                if assigns {
                    let s = d
                        .samples
                        .iter()
                        .find(|s| s.call == b.condition)
                        .expect("a sample schedule");
                    return (s.start, s.interval);
                }
            }
        }
        panic!("`{var}` is not assigned in a when")
    }

    /// The order of the clocked assignments in the DAE's `when`s.
    fn assignment_order(d: &dae::Dae) -> Vec<String> {
        d.whens
            .iter()
            .flat_map(|w| &w.branches)
            .flat_map(|b| &b.actions)
            .filter_map(|a| match a {
                WhenAction::Assign { target, .. } => Some(target.clone()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn sub_clocks_of_a_periodic_clock() {
        // c = Clock(T); y1 = sample(time, c); y2 = subSample(y1, 3);
        // y3 = shiftSample(y2, 1, 2); y4 = superSample(y1, 2);
        // y5 = backSample(y2, 1, 3).
        let mut c = clock("c");
        c.binding = Some(call("Clock", vec![r("T")]));
        let m = model(
            vec![
                parameter("T", 0.1),
                c,
                real("y1"),
                real("y2"),
                real("y3"),
                real("y4"),
                real("y5"),
            ],
            vec![
                eq(
                    1,
                    r("y3"),
                    call(
                        "shiftSample",
                        vec![r("y2"), Expr::Integer(1), Expr::Integer(2)],
                    ),
                ),
                eq(
                    2,
                    r("y2"),
                    call("subSample", vec![r("y1"), Expr::Integer(3)]),
                ),
                eq(3, r("y1"), call("sample", vec![r("time"), r("c")])),
                eq(
                    4,
                    r("y4"),
                    call("superSample", vec![r("y1"), Expr::Integer(2)]),
                ),
                eq(
                    5,
                    r("y5"),
                    call(
                        "backSample",
                        vec![r("y2"), Expr::Integer(1), Expr::Integer(3)],
                    ),
                ),
            ],
        );
        let d = build(&m);
        for v in ["y1", "y2", "y3", "y4", "y5"] {
            assert_eq!(
                d.try_variable(v).map(|v| v.role),
                Some(Role::Discrete),
                "{v}"
            );
        }
        let close = |(a, b): (f64, f64), (x, y): (f64, f64)| {
            assert!(
                (a - x).abs() < 1e-12 && (b - y).abs() < 1e-12,
                "{a}, {b} vs {x}, {y}"
            )
        };
        close(schedule(&d, "y1"), (0.0, 0.1));
        close(schedule(&d, "y2"), (0.0, 0.3));
        close(schedule(&d, "y3"), (0.15, 0.3));
        close(schedule(&d, "y4"), (0.0, 0.05));
        // backSample by a third of 0.3 s ticks at -0.1, 0.2, 0.5, …: the
        // first tick at or after the start time is 0.2.
        close(schedule(&d, "y5"), (0.2, 0.3));
        // Sampled partitions follow the partitions they sample.
        let order = assignment_order(&d);
        let at = |v: &str| order.iter().position(|x| x == v).expect("assigned");
        assert!(at("y1") < at("y2") && at("y2") < at("y3") && at("y1") < at("y4"));
    }

    #[test]
    fn clocks_are_inferred_through_clock_variables_and_shared_variables() {
        // c1 = Clock(2, 10) (0.2 s); c2 = c1; y = sample(time, c2);
        // when Clock() then x = previous(x) + interval()*y; end when;
        // z = hold(x) (continuous).
        let m = model(
            vec![clock("c1"), clock("c2"), real("y"), real("x"), real("z")],
            vec![
                eq(
                    1,
                    r("c1"),
                    call("Clock", vec![Expr::Integer(2), Expr::Integer(10)]),
                ),
                eq(2, r("c2"), r("c1")),
                eq(3, r("y"), call("sample", vec![r("time"), r("c2")])),
                flat::Equation {
                    kind: flat::EquationKind::When {
                        branches: vec![(
                            call("Clock", vec![]),
                            vec![eq(
                                4,
                                r("x"),
                                sym::add(
                                    call("previous", vec![r("x")]),
                                    sym::mul(call("interval", vec![]), r("y")),
                                ),
                            )],
                        )],
                    },
                    span: span(4),
                },
                eq(5, r("z"), call("hold", vec![r("x")])),
            ],
        );
        let d = build(&m);
        assert_eq!(schedule(&d, "x"), (0.0, 0.2));
        assert_eq!(d.try_variable("x").map(|v| v.role), Some(Role::Discrete));
        // hold(x) is continuous-time: z is an algebraic (or an alias of x).
        assert!(
            d.try_variable("z").map(|v| v.role) == Some(Role::Algebraic)
                || d.aliases.iter().any(|a| a.name == "z" && a.target == "x")
        );
        let value = d
            .whens
            .iter()
            .flat_map(|w| &w.branches)
            .flat_map(|b| &b.actions)
            .find_map(|a| match a {
                WhenAction::Assign { target, value, .. } if target == "x" => {
                    Some(value.to_string())
                }
                _ => None,
            })
            .expect("x is assigned");
        assert!(
            value.contains("pre('x')") && value.contains("0.2"),
            "{value}"
        );
    }

    #[test]
    fn event_clocks_tick_on_their_condition() {
        let mut b = variable("b", flat::Type::Boolean, flat::Variability::Discrete);
        b.binding = Some(sym::bin(
            causa_ir::ast::BinaryOp::Gt,
            r("time"),
            Expr::Real(0.5),
        ));
        let m = model(
            vec![b, clock("c"), real("n")],
            vec![
                eq(1, r("c"), call("Clock", vec![r("b")])),
                flat::Equation {
                    kind: flat::EquationKind::When {
                        branches: vec![(
                            r("c"),
                            vec![eq(
                                2,
                                r("n"),
                                sym::add(call("previous", vec![r("n")]), Expr::Integer(1)),
                            )],
                        )],
                    },
                    span: span(2),
                },
            ],
        );
        let d = build(&m);
        let cond = d
            .whens
            .iter()
            .flat_map(|w| &w.branches)
            .find(|b| {
                b.actions
                    .iter()
                    .any(|a| matches!(a, WhenAction::Assign { target, .. } if target == "n"))
            })
            .map(|b| b.condition.to_string())
            .expect("n is assigned");
        // MLS 16.3: also at the start when `b` holds at the initialization.
        assert_eq!(cond, "'b' and not initial()");
    }

    #[test]
    fn sub_clocks_of_an_event_clock_count_its_ticks() {
        // c = Clock(b); n = sample(1, c) summed; m = subSample(n, 2) shifted
        // by one tick of the sub-clock: m ticks at the base ticks 2 + 2k
        // (counted from 0) of one tick counter of c.
        let mut b = variable("b", flat::Type::Boolean, flat::Variability::Discrete);
        b.binding = Some(sym::bin(
            causa_ir::ast::BinaryOp::Gt,
            call("sin", vec![r("time")]),
            Expr::Real(0.0),
        ));
        let m = model(
            vec![b, clock("c"), real("n"), real("m")],
            vec![
                eq(1, r("c"), call("Clock", vec![r("b")])),
                eq(
                    2,
                    r("n"),
                    sym::add(
                        call("previous", vec![r("n")]),
                        call("sample", vec![Expr::Integer(1), r("c")]),
                    ),
                ),
                eq(
                    3,
                    r("m"),
                    call(
                        "shiftSample",
                        vec![
                            call("subSample", vec![r("n"), Expr::Integer(2)]),
                            Expr::Integer(1),
                            Expr::Integer(1),
                        ],
                    ),
                ),
            ],
        );
        let d = build(&m);
        let condition = |var: &str| {
            d.whens
                .iter()
                .flat_map(|w| &w.branches)
                .find(|b| {
                    b.actions
                        .iter()
                        .any(|a| matches!(a, WhenAction::Assign { target, .. } if target == var))
                })
                .map(|b| b.condition.to_string())
                .unwrap_or_else(|| panic!("`{var}` is not assigned"))
        };
        assert_eq!(condition("n"), "'b' and not initial()");
        let cm = condition("m");
        assert!(
            cm.contains("pre('$eventTicks0') - 2 >= 0")
                && cm.contains("mod(pre('$eventTicks0') - 2, 2) == 0"),
            "{cm}"
        );
        let counter = condition("$eventTicks0");
        assert_eq!(counter, "'b' and not initial()");
        assert_eq!(
            d.try_variable("$eventTicks0").map(|v| v.role),
            Some(Role::Discrete)
        );
    }

    #[test]
    fn a_partition_without_a_clock_is_a_diagnostic() {
        let m = model(
            vec![real("x")],
            vec![eq(
                1,
                r("x"),
                sym::add(call("previous", vec![r("x")]), Expr::Integer(1)),
            )],
        );
        let e = errors(&m);
        assert!(e.iter().any(|m| m.contains("cannot be inferred")), "{e:?}");
    }

    #[test]
    fn unsupported_clocked_constructs_are_diagnostics() {
        // An algebraic loop inside a clocked partition, and a sampling
        // factor that is not a positive integer.
        let c = {
            let mut c = clock("c");
            c.binding = Some(call("Clock", vec![Expr::Real(0.1)]));
            c
        };
        let m = model(
            vec![c, real("a"), real("b"), real("s")],
            vec![
                eq(
                    1,
                    r("a"),
                    sym::add(call("sample", vec![r("time"), r("c")]), r("b")),
                ),
                eq(2, r("b"), sym::mul(Expr::Real(0.5), r("a"))),
            ],
        );
        let e = errors(&m);
        assert!(e.iter().any(|m| m.contains("algebraic loop")), "{e:?}");
        let c = {
            let mut c = clock("c");
            c.binding = Some(call("Clock", vec![Expr::Real(0.1)]));
            c
        };
        let m = model(
            vec![c, real("a"), real("s")],
            vec![
                eq(1, r("a"), call("sample", vec![r("time"), r("c")])),
                eq(2, r("s"), call("subSample", vec![r("a"), Expr::Real(1.5)])),
            ],
        );
        let e = errors(&m);
        assert!(e.iter().any(|m| m.contains("factor 1.5")), "{e:?}");
    }
}
