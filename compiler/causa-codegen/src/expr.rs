//! Expression trees of the template context and their printers.
//!
//! Input: scalar [`flat::Expr`] trees of the DAE (`causa_ir::dae`). Output:
//! [`Expr`], a small tree over the operators and builtins that code
//! generators can express, and one printer per [`Dialect`] (the filters
//! `py`, `casadi`, `sympy`, `jnp`, `c`, `js`, `julia`, `modelica` of the
//! templates).
//!
//! Variables are printed by their identifier in the generated code (see
//! `context.rs`: `ident`); templates bind these names before using an
//! expression. `time` is the identifier `time`, `der(x)` is `der_<x>` and
//! `pre(v)` is `pre_<v>`.
//!
//! Invariant: a construct without a faithful translation (a function call,
//! an array, a string) is an error naming the construct, never a guess.

use causa_ir::ast::{BinaryOp, UnaryOp};
use causa_ir::flat;
use serde::Serialize;
use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt::Write;

/// An expression of the template context.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Expr {
    Number {
        value: f64,
    },
    Bool {
        value: bool,
    },
    /// A variable by Modelica name, with its identifier in generated code.
    Var {
        name: String,
        ident: String,
    },
    Time,
    /// `der(x)` of a state (in residuals).
    Der {
        name: String,
        ident: String,
    },
    /// `pre(v)` (in event actions).
    Pre {
        name: String,
        ident: String,
    },
    Neg {
        arg: Box<Expr>,
    },
    Not {
        arg: Box<Expr>,
    },
    Binary {
        bin: Bin,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// A builtin function of one or two arguments (MLS 3.7).
    Call {
        function: Builtin,
        args: Vec<Expr>,
    },
    /// `if c then a else b` (MLS 3.6.5), `elseif` nested in `otherwise`.
    If {
        condition: Box<Expr>,
        then: Box<Expr>,
        otherwise: Box<Expr>,
    },
    /// A lookup in a table object of `ModelicaStandardTables` (the
    /// external objects of CombiTimeTable, CombiTable1D and CombiTable2D,
    /// MLS 12.9.7; context 1.7): `function` is the external (C) function
    /// without its `ModelicaStandardTables_` prefix
    /// (`CombiTimeTable_getValue`, `CombiTable1D_getDerValue`, …), `table`
    /// the index of the object in the context's `tables`, `args` the
    /// call's arguments after the object, in the external clause's order
    /// (MLS 12.9.1.1). Printed as a working call by the `js` dialect,
    /// (session 19) the `c` dialect (`causa_table_<function>(k, …)`, the
    /// C targets' runtime) and (session 20) the Python dialects
    /// (`_table.<function>(k, …)`, the Python targets' runtime); the
    /// targets without the `tables` feature refuse the model first.
    Table {
        function: String,
        table: usize,
        args: Vec<Expr>,
    },
    /// Output `output` of a compiled Modelica function (context 1.7, the
    /// DAE's callable `name@output`): `function` is its index in the
    /// context's `functions`, `args` its scalar inputs. Printed as a
    /// working call by the `js` dialect only; the targets without the
    /// `compiled_functions` feature refuse the model first.
    Function {
        name: String,
        function: usize,
        output: usize,
        args: Vec<Expr>,
    },
    /// An event-generating relation (MLS 8.5) that the C targets hold
    /// between events (context 1.9): zero crossing `index` of the context's
    /// `zero_crossings`, `relation` its `a op b`. Built only for a target
    /// whose option `held_relations` is true (embedded-c, fmi2, fmi3): the
    /// `c` dialect prints `(_rel ? _rel[index] : (a op b))`, `_rel` (a
    /// `const int *` the C model core binds in every function) holding
    /// the relations' values at the last event during integration and
    /// null in the event iteration and the initialization; the `js`
    /// dialect (session 14, the js and html targets) prints `(_rel?.[index]
    /// ?? (a op b))` with the module's `_rel` alike; every other dialect
    /// prints the relation.
    Held {
        index: usize,
        relation: Box<Expr>,
    },
}

/// The table objects met while converting expressions (context 1.7
/// `tables`): each distinct constructor call once, with the object
/// `causa-extfun` builds from its literal arguments (the DAE has already
/// read a table file and inlined its matrix, `causa-dae` `extcall.rs`).
#[derive(Debug, Default)]
pub struct Tables {
    pub objects: RefCell<Vec<(flat::Expr, causa_extfun::Object)>>,
}

impl Tables {
    /// The index of the object `constructor` (a call of a table
    /// constructor with literal arguments) builds, adding it when new.
    fn index(&self, constructor: &flat::Expr) -> Result<usize, String> {
        if let Some(k) = self
            .objects
            .borrow()
            .iter()
            .position(|(c, _)| c == constructor)
        {
            return Ok(k);
        }
        let flat::Expr::Call {
            function,
            arguments,
            ..
        } = constructor
        else {
            return Err(format!("the table object `{constructor}`"));
        };
        let args = arguments
            .iter()
            .map(|a| {
                use causa_extfun::Value;
                use causa_ir::solve::ExtValue;
                Ok(match ExtValue::from_literal(a)? {
                    ExtValue::Real(x) => Value::Real(x),
                    ExtValue::Integer(i) => Value::Integer(i),
                    ExtValue::Boolean(b) => Value::Boolean(b),
                    ExtValue::String(s) => Value::String(s),
                    ExtValue::Array { dims, data } => Value::Array { dims, data },
                })
            })
            .collect::<Result<Vec<_>, String>>()
            .map_err(|e| format!("the table object `{function}` ({e})"))?;
        let (object, _) = causa_extfun::construct(function, &args, &causa_extfun::NoFiles)
            .map_err(|e| format!("the table object `{function}` ({e})"))?;
        let mut objects = self.objects.borrow_mut();
        objects.push((constructor.clone(), object));
        Ok(objects.len() - 1)
    }
}

/// The prefix of the external functions of `ModelicaStandardTables`.
pub const TABLE_PREFIX: &str = "ModelicaStandardTables_";

/// Whether `function` (an external C name) is a lookup in a table object
/// that [`Expr::Table`] translates.
pub fn is_table_function(function: &str) -> bool {
    function.starts_with(TABLE_PREFIX) && causa_extfun::scalar_arity(function).is_some()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

/// The builtins every dialect prints (MLS 3.7.1, 3.7.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Builtin {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Log,
    Log10,
    Sqrt,
    Abs,
    Sign,
    Min,
    Max,
    Floor,
    Ceil,
    /// `sample(start, interval)` (MLS 16.5.1): a time event, printed by
    /// the Modelica dialect only; the targets without the `sample` feature
    /// refuse the model before printing (context 1.2).
    Sample,
    /// `delay(e, delayTime[, delayMax])` (MLS 3.7.4.1): printed by the
    /// Modelica dialect only; the targets without the `delay` feature
    /// refuse the model before printing.
    Delay,
    /// `noEvent(e)` (MLS 3.7.4): printed by the Modelica dialect, so a
    /// reparsed model keeps its event semantics; every other dialect
    /// prints `e` (context 1.2; before, `noEvent` was dropped).
    NoEvent,
    /// `initial()` (MLS 3.7.5): true during the initialization only.
    /// Printed by the Modelica and JavaScript dialects (the module's
    /// `_initialPhase`); the targets without the `initial` feature refuse
    /// the model before printing (context 1.6).
    Initial,
    /// `terminal()` (MLS 3.7.5): true at the end of a successful
    /// analysis. Printed by the JavaScript dialect (the module's
    /// `_terminalPhase`, raised for its last event iteration); the targets
    /// without the `terminal` feature refuse the model before printing.
    Terminal,
}

impl Builtin {
    fn try_from_name(name: &str) -> Option<(Builtin, usize)> {
        use Builtin::*;
        Some(match name {
            "sin" => (Sin, 1),
            "cos" => (Cos, 1),
            "tan" => (Tan, 1),
            "asin" => (Asin, 1),
            "acos" => (Acos, 1),
            "atan" => (Atan, 1),
            "atan2" => (Atan2, 2),
            "sinh" => (Sinh, 1),
            "cosh" => (Cosh, 1),
            "tanh" => (Tanh, 1),
            "exp" => (Exp, 1),
            "log" => (Log, 1),
            "log10" => (Log10, 1),
            "sqrt" => (Sqrt, 1),
            "abs" => (Abs, 1),
            "sign" => (Sign, 1),
            "min" => (Min, 2),
            "max" => (Max, 2),
            "floor" | "integer" => (Floor, 1),
            "ceil" => (Ceil, 1),
            "sample" => (Sample, 2),
            "delay" => (Delay, 2),
            "noEvent" => (NoEvent, 1),
            "initial" => (Initial, 0),
            "terminal" => (Terminal, 0),
            _ => return None,
        })
    }

    /// The Modelica (and C math / Julia) name.
    pub fn name(self) -> &'static str {
        use Builtin::*;
        match self {
            Sin => "sin",
            Cos => "cos",
            Tan => "tan",
            Asin => "asin",
            Acos => "acos",
            Atan => "atan",
            Atan2 => "atan2",
            Sinh => "sinh",
            Cosh => "cosh",
            Tanh => "tanh",
            Exp => "exp",
            Log => "log",
            Log10 => "log10",
            Sqrt => "sqrt",
            Abs => "abs",
            Sign => "sign",
            Min => "min",
            Max => "max",
            Floor => "floor",
            Ceil => "ceil",
            Sample => "sample",
            Delay => "delay",
            NoEvent => "noEvent",
            Initial => "initial",
            Terminal => "terminal",
        }
    }
}

/// Maps Modelica scalar names to identifiers while converting.
#[derive(Clone, Copy)]
pub struct Names<'a> {
    pub idents: &'a HashMap<String, String>,
    /// Parameters and constants that are inlined as numbers (none by
    /// default: they stay symbols).
    pub inline: &'a HashMap<String, f64>,
    /// The table objects the lookups read (context 1.7).
    pub tables: &'a Tables,
    /// The compiled functions by name, with their index in the context's
    /// `functions` (1.7).
    pub functions: &'a HashMap<String, usize>,
    /// The relations of the zero crossings, in their order, when the
    /// target holds them between events (context 1.9, [`Expr::Held`]):
    /// each occurrence outside `noEvent` becomes `Held`.
    pub held: Option<&'a [flat::Expr]>,
}

impl Names<'_> {
    fn ident(&self, name: &str) -> Result<String, String> {
        self.idents
            .get(name)
            .cloned()
            .ok_or_else(|| format!("the variable `{name}`, unknown to code generation"))
    }
}

fn ref_name(e: &flat::Expr) -> Option<&str> {
    match e {
        flat::Expr::Ref(r) if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() => {
            Some(&r.parts[0].name)
        }
        _ => None,
    }
}

fn binary(bin: Bin, lhs: Expr, rhs: Expr) -> Expr {
    Expr::Binary {
        bin,
        lhs: Box::new(lhs),
        rhs: Box::new(rhs),
    }
}

/// Converts a scalar DAE expression; the error names what has no
/// translation.
pub fn convert(e: &flat::Expr, names: &Names<'_>) -> Result<Expr, String> {
    Ok(match e {
        flat::Expr::Integer(i) => Expr::Number { value: *i as f64 },
        flat::Expr::Real(r) => Expr::Number { value: *r },
        flat::Expr::Bool(b) => Expr::Bool { value: *b },
        flat::Expr::Ref(_) => {
            let Some(name) = ref_name(e) else {
                return Err(format!("the reference `{e}`"));
            };
            if name == "time" {
                Expr::Time
            } else if let Some(v) = names.inline.get(name) {
                Expr::Number { value: *v }
            } else {
                Expr::Var {
                    name: name.to_owned(),
                    ident: names.ident(name)?,
                }
            }
        }
        flat::Expr::Unary { op, operand } => {
            let arg = Box::new(convert(operand, names)?);
            match op {
                UnaryOp::Minus | UnaryOp::ElemMinus => Expr::Neg { arg },
                UnaryOp::Plus | UnaryOp::ElemPlus => *arg,
                UnaryOp::Not => Expr::Not { arg },
            }
        }
        flat::Expr::Binary { op, lhs, rhs } => {
            let bin = match op {
                BinaryOp::Add | BinaryOp::ElemAdd => Bin::Add,
                BinaryOp::Sub | BinaryOp::ElemSub => Bin::Sub,
                BinaryOp::Mul | BinaryOp::ElemMul => Bin::Mul,
                BinaryOp::Div | BinaryOp::ElemDiv => Bin::Div,
                BinaryOp::Pow | BinaryOp::ElemPow => Bin::Pow,
                BinaryOp::Lt => Bin::Lt,
                BinaryOp::Le => Bin::Le,
                BinaryOp::Gt => Bin::Gt,
                BinaryOp::Ge => Bin::Ge,
                BinaryOp::Eq => Bin::Eq,
                BinaryOp::Ne => Bin::Ne,
                BinaryOp::And => Bin::And,
                BinaryOp::Or => Bin::Or,
            };
            let out = Expr::Binary {
                bin,
                lhs: Box::new(convert(lhs, names)?),
                rhs: Box::new(convert(rhs, names)?),
            };
            let relational = matches!(bin, Bin::Lt | Bin::Le | Bin::Gt | Bin::Ge);
            match names.held.and_then(|z| z.iter().position(|r| r == e)) {
                Some(index) if relational => Expr::Held {
                    index,
                    relation: Box::new(out),
                },
                _ => out,
            }
        }
        flat::Expr::If {
            branches,
            else_value,
        } => {
            let mut out = convert(else_value, names)?;
            for (c, v) in branches.iter().rev() {
                out = Expr::If {
                    condition: Box::new(convert(c, names)?),
                    then: Box::new(convert(v, names)?),
                    otherwise: Box::new(out),
                };
            }
            out
        }
        flat::Expr::Call {
            function,
            builtin: true,
            arguments,
            named,
        } if named.is_empty() => {
            let one = |k: usize| -> Result<&flat::Expr, String> {
                arguments
                    .get(k)
                    .ok_or_else(|| format!("`{function}` with too few arguments"))
            };
            match function.as_str() {
                "der" | "pre" => {
                    let Some(name) = arguments.first().and_then(ref_name) else {
                        return Err(format!("`{e}`"));
                    };
                    let ident = names.ident(name)?;
                    if function == "der" {
                        Expr::Der {
                            name: name.to_owned(),
                            ident: format!("der_{ident}"),
                        }
                    } else {
                        Expr::Pre {
                            name: name.to_owned(),
                            ident: format!("pre_{ident}"),
                        }
                    }
                }
                // Event-free forms and homotopy's actual expression (MLS
                // 3.7.4, 3.7.5): the value is the argument.
                // Inside noEvent no relation generates events (MLS 3.7.4):
                // none is held.
                "noEvent" => Expr::Call {
                    function: Builtin::NoEvent,
                    args: vec![convert(
                        one(0)?,
                        &Names {
                            held: None,
                            ..*names
                        },
                    )?],
                },
                // semiLinear(x, k+, k-) = smooth(0, if x >= 0 then k+ * x
                // else k- * x) (MLS 3.7.4.6).
                "semiLinear" if arguments.len() == 3 => {
                    let x = convert(one(0)?, names)?;
                    let mul = |k: Expr| Expr::Binary {
                        bin: Bin::Mul,
                        lhs: Box::new(k),
                        rhs: Box::new(x.clone()),
                    };
                    Expr::If {
                        condition: Box::new(Expr::Binary {
                            bin: Bin::Ge,
                            lhs: Box::new(x.clone()),
                            rhs: Box::new(Expr::Number { value: 0.0 }),
                        }),
                        then: Box::new(mul(convert(one(1)?, names)?)),
                        otherwise: Box::new(mul(convert(one(2)?, names)?)),
                    }
                }
                // change(v) = v <> pre(v), edge(b) = b and not pre(b)
                // (MLS 3.7.5), of a variable.
                "change" | "edge" if arguments.len() == 1 => {
                    let Some(name) = ref_name(&arguments[0]) else {
                        return Err(format!("`{e}`"));
                    };
                    let ident = names.ident(name)?;
                    let now = Expr::Var {
                        name: name.to_owned(),
                        ident: ident.clone(),
                    };
                    let pre = Expr::Pre {
                        name: name.to_owned(),
                        ident: format!("pre_{ident}"),
                    };
                    if function == "change" {
                        binary(Bin::Ne, now, pre)
                    } else {
                        binary(Bin::And, now, Expr::Not { arg: Box::new(pre) })
                    }
                }
                // div(x, y): x / y with its fractional part discarded;
                // mod(x, y) = x - floor(x / y) * y; rem(x, y) = x - div(x,
                // y) * y (MLS 3.7.2).
                "div" | "mod" | "rem" if arguments.len() == 2 => {
                    let x = convert(&arguments[0], names)?;
                    let y = convert(&arguments[1], names)?;
                    let q = binary(Bin::Div, x.clone(), y.clone());
                    let call = |function, arg| Expr::Call {
                        function,
                        args: vec![arg],
                    };
                    let truncated = || Expr::If {
                        condition: Box::new(binary(
                            Bin::Ge,
                            q.clone(),
                            Expr::Number { value: 0.0 },
                        )),
                        then: Box::new(call(Builtin::Floor, q.clone())),
                        otherwise: Box::new(call(Builtin::Ceil, q.clone())),
                    };
                    match function.as_str() {
                        "div" => truncated(),
                        "mod" => binary(
                            Bin::Sub,
                            x,
                            binary(Bin::Mul, call(Builtin::Floor, q.clone()), y),
                        ),
                        _ => binary(Bin::Sub, x, binary(Bin::Mul, truncated(), y)),
                    }
                }
                "smooth" | "homotopy" => {
                    let k = usize::from(function == "smooth");
                    convert(one(k)?, names)?
                }
                _ => {
                    let Some((function_kind, arity)) = Builtin::try_from_name(function) else {
                        return Err(format!("the builtin `{function}`"));
                    };
                    // `delay` also takes its optional `delayMax`.
                    let optional = usize::from(function_kind == Builtin::Delay);
                    if arguments.len() < arity || arguments.len() > arity + optional {
                        return Err(format!("`{function}` with {} arguments", arguments.len()));
                    }
                    Expr::Call {
                        function: function_kind,
                        args: arguments
                            .iter()
                            .map(|a| convert(a, names))
                            .collect::<Result<_, _>>()?,
                    }
                }
            }
        }
        // A lookup in a table object (MLS 12.9.7): the object is the
        // constructor's call with literal arguments (the DAE's value of an
        // external object), the other arguments are numbers.
        flat::Expr::Call {
            function,
            builtin: false,
            arguments,
            named,
        } if named.is_empty() && is_table_function(function) => {
            let arity = causa_extfun::scalar_arity(function).unwrap_or(0);
            let Some((object, rest)) = arguments.split_first() else {
                return Err(format!("`{function}` without its table object"));
            };
            if arguments.len() != arity {
                return Err(format!(
                    "`{function}` with {} arguments (it takes {arity})",
                    arguments.len()
                ));
            }
            let is_constructor = matches!(object, flat::Expr::Call { function: c, builtin: false, .. } if causa_extfun::is_constructor(c));
            if !is_constructor {
                return Err(format!(
                    "the function call `{function}` on `{object}`, which is not a table object"
                ));
            }
            Expr::Table {
                function: function[TABLE_PREFIX.len()..].to_owned(),
                table: names.tables.index(object)?,
                args: rest
                    .iter()
                    .map(|a| convert(a, names))
                    .collect::<Result<_, _>>()?,
            }
        }
        // An output of a compiled function (`name@k`, MLS 12.4).
        flat::Expr::Call {
            function,
            builtin: false,
            arguments,
            named,
        } if named.is_empty()
            && causa_ir::solve::split_callable(function)
                .is_some_and(|(f, _)| names.functions.contains_key(f)) =>
        {
            let Some((f, k)) = causa_ir::solve::split_callable(function) else {
                return Err(format!("the function call `{function}`"));
            };
            Expr::Function {
                name: f.to_owned(),
                function: names.functions[f],
                output: k,
                args: arguments
                    .iter()
                    .map(|a| convert(a, names))
                    .collect::<Result<_, _>>()?,
            }
        }
        flat::Expr::Call { function, .. } => return Err(format!("the function call `{function}`")),
        other => return Err(format!("the expression `{other}`")),
    })
}

/// The syntax an expression is printed in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dialect {
    /// Plain Python with the `math` module imported as `math`.
    Python,
    /// CasADi symbols (`import casadi as ca`).
    Casadi,
    /// SymPy (`import sympy as sp`), exact rationals for literals.
    Sympy,
    /// `jax.numpy` as `jnp`.
    Jax,
    /// C99 with `<math.h>`.
    C,
    /// JavaScript with `Math`.
    Js,
    Julia,
    /// Base Modelica (quoted names).
    Modelica,
}

impl Dialect {
    pub const ALL: &[(&str, Dialect)] = &[
        ("py", Dialect::Python),
        ("casadi", Dialect::Casadi),
        ("sympy", Dialect::Sympy),
        ("jnp", Dialect::Jax),
        ("c", Dialect::C),
        ("js", Dialect::Js),
        ("julia", Dialect::Julia),
        ("modelica", Dialect::Modelica),
    ];
}

// Precedence levels, loosest first.
const OR: u8 = 1;
const AND: u8 = 2;
const NOT: u8 = 3;
const REL: u8 = 4;
const ADD: u8 = 5;
const MUL: u8 = 6;
const NEG: u8 = 7;
const POW: u8 = 8;
const ATOM: u8 = 10;

fn bin_prec(b: Bin) -> u8 {
    match b {
        Bin::Or => OR,
        Bin::And => AND,
        Bin::Lt | Bin::Le | Bin::Gt | Bin::Ge | Bin::Eq | Bin::Ne => REL,
        Bin::Add | Bin::Sub => ADD,
        Bin::Mul | Bin::Div => MUL,
        Bin::Pow => POW,
    }
}

/// Prints `e` in `dialect`.
///
/// In the `jnp` dialect a subexpression that occurs more than once in `e`
/// (structurally; not a leaf) is named at its first occurrence by an
/// assignment expression, `(_cse<k> := …)`, and read by that name after
/// it: every argument of a `jnp` call and every operand of an operator is
/// evaluated, left to right, in the order printed (PEP 572, Python's
/// evaluation order), so the first occurrence printed is the first one
/// evaluated. The DAE's inlined functions repeat their arguments and
/// their enumeration tables in each use (Digital's `DFFREGSRL`: an
/// assignment of 111 kB, a module of 3.2 MB and 80 s to trace its event
/// iteration); jax traces each shared subexpression once. The names
/// cannot meet a variable's (`context.rs`: no identifier starts with
/// `_`); a template must not print a `jnp` expression in a comprehension's
/// iterable (where assignment expressions are not allowed).
pub fn print(e: &Expr, dialect: Dialect) -> String {
    let cse = (dialect == Dialect::Jax).then(|| Shared::of(e));
    let mut p = Printer {
        d: dialect,
        out: String::new(),
        cse,
    };
    p.expr(e, 0);
    p.out
}

/// The subexpressions of one expression that occur more than once
/// (structurally), for the `jnp` printer's `(_cse<k> := …)` names.
struct Shared {
    /// The class of each node (by address): structurally equal nodes
    /// share one.
    class: HashMap<*const Expr, usize>,
    /// Per class: its occurrences, and its name once printed.
    count: Vec<u32>,
    name: Vec<Option<usize>>,
    next: usize,
}

impl Shared {
    fn of(e: &Expr) -> Shared {
        let mut s = Shared {
            class: HashMap::new(),
            count: Vec::new(),
            name: Vec::new(),
            next: 0,
        };
        let mut keys = HashMap::new();
        s.intern(e, &mut keys);
        s
    }

    /// The class of `e`: its head and its children's classes, interned
    /// bottom-up (linear in the tree's size).
    fn intern(&mut self, e: &Expr, keys: &mut HashMap<String, usize>) -> usize {
        let children = e.children();
        let mut key = match e {
            Expr::Number { value } => format!("n{}", value.to_bits()),
            Expr::Bool { value } => format!("b{value}"),
            Expr::Var { ident, .. } => format!("v{ident}"),
            Expr::Time => "t".into(),
            Expr::Der { ident, .. } => format!("d{ident}"),
            Expr::Pre { ident, .. } => format!("p{ident}"),
            Expr::Neg { .. } => "-".into(),
            Expr::Not { .. } => "!".into(),
            Expr::Binary { bin, .. } => format!("o{bin:?}"),
            Expr::Call { function, .. } => format!("c{function:?}"),
            Expr::If { .. } => "?".into(),
            Expr::Table {
                function, table, ..
            } => format!("T{function}.{table}"),
            Expr::Function {
                function, output, ..
            } => format!("f{function}.{output}"),
            Expr::Held { index, .. } => format!("h{index}"),
        };
        for c in children {
            let k = self.intern(c, keys);
            let _ = write!(key, ",{k}");
        }
        let next = keys.len();
        let k = *keys.entry(key).or_insert(next);
        if k == self.count.len() {
            self.count.push(0);
            self.name.push(None);
        }
        self.count[k] += 1;
        self.class.insert(e as *const Expr, k);
        k
    }
}

struct Printer {
    d: Dialect,
    out: String,
    /// `jnp`: the shared subexpressions (see `print`).
    cse: Option<Shared>,
}

impl Printer {
    /// `sample(start, interval)` as `NAME(_te, start, interval)`: true in
    /// the event iteration at an instant start + k interval, `_te` being
    /// the time event iterated (NaN outside one; MLS 16.5.1).
    fn sample_call(&mut self, name: &str, args: &[Expr]) {
        self.out.push_str(name);
        self.out.push_str("(_te, ");
        self.expr(&args[0], 0);
        self.out.push_str(", ");
        self.expr(&args[1], 0);
        self.out.push(')');
    }

    /// Writes `e`, in parentheses when it binds looser than `min`.
    fn expr(&mut self, e: &Expr, min: u8) {
        if let Some(cse) = &mut self.cse
            && !e.children().is_empty()
            && let Some(&k) = cse.class.get(&(e as *const Expr))
            && cse.count[k] > 1
        {
            if let Some(n) = cse.name[k] {
                let _ = write!(self.out, "_cse{n}");
                return;
            }
            let n = cse.next;
            cse.next += 1;
            cse.name[k] = Some(n);
            let _ = write!(self.out, "(_cse{n} := ");
            self.bare(e);
            self.out.push(')');
            return;
        }
        let prec = self.prec(e);
        let paren = prec < min;
        if paren {
            self.out.push('(');
        }
        self.bare(e);
        if paren {
            self.out.push(')');
        }
    }

    /// The precedence of `e` as this dialect prints it.
    fn prec(&self, e: &Expr) -> u8 {
        use Dialect::*;
        match e {
            // Modelica's unary minus is at the additive level (MLS A.2.7).
            Expr::Number { value } if *value < 0.0 || value.is_sign_negative() => {
                if self.d == Modelica { ADD } else { NEG }
            }
            Expr::Neg { .. } => {
                if self.d == Modelica {
                    ADD
                } else {
                    NEG
                }
            }
            Expr::Not { .. } => match self.d {
                Python | Modelica => NOT,
                C | Js | Julia => NEG,
                Casadi | Sympy | Jax => ATOM,
            },
            Expr::Binary { bin, .. } => match (self.d, bin) {
                // Logic and relations are function calls where Python's
                // operators would not build an expression.
                (Casadi | Jax, Bin::And | Bin::Or) => ATOM,
                (Sympy, b) if bin_prec(*b) <= REL => ATOM,
                (C | Js, Bin::Pow) => ATOM,
                (C | Js, Bin::Or) => OR,
                (C | Js, Bin::And) => AND,
                // Julia's `&`/`|` on Booleans bind like multiplication and
                // addition; always parenthesise their operands.
                (Julia, Bin::And) => MUL,
                (Julia, Bin::Or) => ADD,
                (_, b) => bin_prec(*b),
            },
            Expr::If { .. } => match self.d {
                Modelica => 0,
                C | Js => 0,
                _ => ATOM,
            },
            // C and JavaScript print it parenthesised; the others print
            // the relation.
            Expr::Held { relation, .. } if !matches!(self.d, C | Js) => self.prec(relation),
            // Transparent outside Modelica: its argument's precedence.
            Expr::Call {
                function: Builtin::NoEvent,
                args,
            } if self.d != Modelica && args.len() == 1 => self.prec(&args[0]),
            _ => ATOM,
        }
    }

    fn number(&mut self, v: f64) {
        use Dialect::*;
        if !v.is_finite() {
            let s = match (self.d, v.is_nan()) {
                (Python, true) => "math.nan",
                (Python, false) => "math.inf",
                (Casadi, true) => "ca.nan",
                (Casadi, false) => "ca.inf",
                (Sympy, true) => "sp.nan",
                (Sympy, false) => "sp.oo",
                (Jax, true) => "jnp.nan",
                (Jax, false) => "jnp.inf",
                (C, true) => "NAN",
                (C, false) => "INFINITY",
                (Js, true) | (Julia, true) => "NaN",
                (Js, false) => "Infinity",
                (Julia, false) => "Inf",
                (Modelica, true) => "(0.0/0.0)",
                (Modelica, false) => "1e308*10",
            };
            if v < 0.0 {
                self.out.push('-');
            }
            self.out.push_str(s);
            return;
        }
        if self.d == Sympy {
            if v.fract() == 0.0 && v.abs() < 1e15 {
                let _ = write!(self.out, "sp.Integer({})", v as i64);
            } else {
                let _ = write!(self.out, "sp.Rational('{v:?}')");
            }
            return;
        }
        let s = format!("{v:?}");
        self.out.push_str(&s);
    }

    fn call(&mut self, name: &str, args: &[&Expr]) {
        self.out.push_str(name);
        self.out.push('(');
        for (i, a) in args.iter().enumerate() {
            if i > 0 {
                self.out.push_str(", ");
            }
            self.expr(a, 0);
        }
        self.out.push(')');
    }

    fn bare(&mut self, e: &Expr) {
        use Dialect::*;
        match e {
            Expr::Number { value } => self.number(*value),
            Expr::Bool { value } => {
                let s = match (self.d, value) {
                    (Python | Casadi | Jax, true) => "True",
                    (Python | Casadi | Jax, false) => "False",
                    (Sympy, true) => "sp.true",
                    (Sympy, false) => "sp.false",
                    (C, true) => "1",
                    (C, false) => "0",
                    (_, true) => "true",
                    (_, false) => "false",
                };
                self.out.push_str(s);
            }
            Expr::Var { name, ident } | Expr::Der { name, ident } | Expr::Pre { name, ident } => {
                if self.d == Modelica {
                    let q = flat::quote(name);
                    match e {
                        Expr::Der { .. } => {
                            let _ = write!(self.out, "der({q})");
                        }
                        Expr::Pre { .. } => {
                            let _ = write!(self.out, "pre({q})");
                        }
                        _ => self.out.push_str(&q),
                    }
                } else {
                    self.out.push_str(ident);
                }
            }
            Expr::Time => self.out.push_str("time"),
            Expr::Neg { arg } => {
                self.out.push('-');
                let min = if self.d == Modelica { MUL } else { NEG + 1 };
                self.expr(arg, min);
            }
            Expr::Not { arg } => match self.d {
                Python => {
                    self.out.push_str("not ");
                    self.expr(arg, NOT);
                }
                Modelica => {
                    self.out.push_str("not ");
                    self.expr(arg, NOT);
                }
                C | Js | Julia => {
                    self.out.push('!');
                    self.expr(arg, NEG + 1);
                }
                Casadi => self.call("ca.logic_not", &[arg]),
                Sympy => self.call("sp.Not", &[arg]),
                Jax => self.call("jnp.logical_not", &[arg]),
            },
            Expr::Binary { bin, lhs, rhs } => self.binary(*bin, lhs, rhs),
            // The value at the last event while `_rel` is set (context 1.9).
            Expr::Held { index, relation } if self.d == C => {
                let _ = write!(self.out, "(_rel ? _rel[{index}] : (");
                self.expr(relation, 0);
                self.out.push_str("))");
            }
            // JavaScript (the js and html targets): `_rel` (the module's
            // held values, null outside an integration between events; an
            // entry null where the indicator was not a number) or the
            // relation.
            Expr::Held { index, relation } if self.d == Js => {
                let _ = write!(self.out, "(_rel?.[{index}] ?? (");
                self.expr(relation, 0);
                self.out.push_str("))");
            }
            Expr::Held { relation, .. } => self.bare(relation),
            Expr::Call {
                function: Builtin::NoEvent,
                args,
            } if self.d != Dialect::Modelica && args.len() == 1 => self.bare(&args[0]),
            Expr::Call { function, args } => self.builtin(*function, args),
            Expr::Table {
                function,
                table,
                args,
            } => {
                // js and the Python dialects: the module's `_table`
                // lookups (templates/js; the Python targets' runtime
                // templates/casadi-mx/tables.jinja, session 20); C: the C
                // runtime's `causa_table_<function>(k, …)`
                // (templates/embedded-c/tables.jinja, session 19); the
                // other dialects name the external function (their
                // targets refuse `tables` before printing).
                let name = match self.d {
                    Js | Python | Casadi | Sympy | Jax => format!("_table.{function}"),
                    C => format!("causa_table_{function}"),
                    _ => format!("{TABLE_PREFIX}{function}"),
                };
                self.out.push_str(&name);
                self.out.push('(');
                if matches!(self.d, Js | C | Python | Casadi | Sympy | Jax) {
                    let _ = write!(self.out, "{table}");
                } else {
                    let _ = write!(self.out, "table{table}");
                }
                for a in args {
                    self.out.push_str(", ");
                    self.expr(a, 0);
                }
                self.out.push(')');
            }
            Expr::Function {
                name,
                function,
                output,
                args,
            } => {
                // js: the module's `_f<k>` (templates/js); the other
                // dialects name the callable (their targets refuse
                // `compiled_functions` before printing) but C, Modelica
                // and the Python targets' (below).
                if matches!(self.d, Js | Python | Casadi | Sympy | Jax) {
                    // js: the module's `_f<k>`; the Python targets' `_f<k>`
                    // returns the list of the outputs (function_py.rs).
                    let _ = write!(self.out, "_f{function}(");
                } else if self.d == C {
                    // templates/embedded-c/functions.jinja: the output's
                    // index, then the inputs as a compound literal.
                    let _ = write!(self.out, "causa_f{function}({output}, ");
                    if args.is_empty() {
                        self.out.push_str("0)");
                        return;
                    }
                    self.out.push_str("(const double[]){");
                } else if self.d == Modelica {
                    // The function definition the Modelica targets print
                    // per output (codegen's function.rs, `modelica`).
                    let _ = write!(
                        self.out,
                        "{}(",
                        flat::quote(&causa_ir::solve::callable_name(name, *output))
                    );
                } else {
                    let _ = write!(
                        self.out,
                        "{}(",
                        causa_ir::solve::callable_name(name, *output)
                    );
                }
                for (i, a) in args.iter().enumerate() {
                    if i > 0 {
                        self.out.push_str(", ");
                    }
                    self.expr(a, 0);
                }
                if self.d == C {
                    self.out.push('}');
                }
                self.out.push(')');
                if matches!(self.d, Js | Python | Casadi | Sympy | Jax) {
                    let _ = write!(self.out, "[{output}]");
                }
            }
            Expr::If {
                condition,
                then,
                otherwise,
            } => match self.d {
                Python => {
                    // Right-nested conditional expressions need no parentheses.
                    self.out.push('(');
                    self.expr(then, 0);
                    self.out.push_str(" if ");
                    self.expr(condition, 0);
                    self.out.push_str(" else ");
                    self.expr(otherwise, 0);
                    self.out.push(')');
                }
                Casadi => self.call("ca.if_else", &[condition, then, otherwise]),
                Jax => self.call("jnp.where", &[condition, then, otherwise]),
                Julia => self.call("ifelse", &[condition, then, otherwise]),
                Sympy => {
                    // The sympy target's `_pw`: sp.Piecewise with its
                    // conditions kept free of Piecewise (see its template).
                    self.out.push_str("_pw((");
                    self.expr(then, 0);
                    self.out.push_str(", ");
                    self.expr(condition, 0);
                    self.out.push_str("), (");
                    self.expr(otherwise, 0);
                    self.out.push_str(", True))");
                }
                C | Js => {
                    self.expr(condition, OR + 1);
                    self.out.push_str(" ? ");
                    self.expr(then, OR + 1);
                    self.out.push_str(" : ");
                    self.expr(otherwise, 0);
                }
                Modelica => {
                    self.out.push_str("if ");
                    self.expr(condition, 0);
                    self.out.push_str(" then ");
                    self.expr(then, 0);
                    self.out.push_str(" else ");
                    self.expr(otherwise, 0);
                }
            },
        }
    }

    fn binary(&mut self, bin: Bin, lhs: &Expr, rhs: &Expr) {
        use Dialect::*;
        let fname = match (self.d, bin) {
            (Casadi, Bin::And) => Some("ca.logic_and"),
            (Casadi, Bin::Or) => Some("ca.logic_or"),
            (Jax, Bin::And) => Some("jnp.logical_and"),
            (Jax, Bin::Or) => Some("jnp.logical_or"),
            (Sympy, Bin::And) => Some("sp.And"),
            (Sympy, Bin::Or) => Some("sp.Or"),
            (Sympy, Bin::Lt) => Some("sp.Lt"),
            (Sympy, Bin::Le) => Some("sp.Le"),
            (Sympy, Bin::Gt) => Some("sp.Gt"),
            (Sympy, Bin::Ge) => Some("sp.Ge"),
            (Sympy, Bin::Eq) => Some("sp.Eq"),
            (Sympy, Bin::Ne) => Some("sp.Ne"),
            (C, Bin::Pow) => Some("pow"),
            (Js, Bin::Pow) => Some("Math.pow"),
            _ => None,
        };
        if let Some(f) = fname {
            self.call(f, &[lhs, rhs]);
            return;
        }
        let sym = match (self.d, bin) {
            (_, Bin::Add) => "+",
            (_, Bin::Sub) => "-",
            (_, Bin::Mul) => "*",
            (_, Bin::Div) => "/",
            (Modelica | Julia, Bin::Pow) => "^",
            (_, Bin::Pow) => "**",
            (_, Bin::Lt) => "<",
            (_, Bin::Le) => "<=",
            (_, Bin::Gt) => ">",
            (_, Bin::Ge) => ">=",
            (Modelica, Bin::Eq) => "==",
            (Modelica, Bin::Ne) => "<>",
            (Js, Bin::Eq) => "===",
            (Js, Bin::Ne) => "!==",
            (_, Bin::Eq) => "==",
            (_, Bin::Ne) => "!=",
            (Modelica | Python, Bin::And) => "and",
            (Modelica | Python, Bin::Or) => "or",
            (Julia, Bin::And) => "&",
            (Julia, Bin::Or) => "|",
            (_, Bin::And) => "&&",
            (_, Bin::Or) => "||",
        };
        let prec = self.prec(&Expr::Binary {
            bin,
            lhs: Box::new(Expr::Time),
            rhs: Box::new(Expr::Time),
        });
        let (lmin, rmin) = match bin {
            // Relations and powers do not associate: parenthesise both
            // sides at the same level (Modelica's `^` is non-associative,
            // Python's `**` right-associative).
            Bin::Pow => (POW + 1, POW + 1),
            b if bin_prec(b) == REL => (REL + 1, REL + 1),
            _ => (prec, prec + 1),
        };
        // Julia's `&`/`|` need parenthesised comparisons.
        let (lmin, rmin) = if self.d == Julia && matches!(bin, Bin::And | Bin::Or) {
            (ATOM, ATOM)
        } else if self.d == C && bin == Bin::Or {
            // `a && b || c` is C's precedence, but gcc's -Wparentheses
            // (in -Wall) asks for `(a && b) || c`: the embedded-c target
            // compiles with -Werror.
            (AND + 1, AND + 1)
        } else {
            (lmin, rmin)
        };
        self.expr(lhs, lmin);
        let _ = write!(self.out, " {sym} ");
        self.expr(rhs, rmin);
    }

    fn builtin(&mut self, f: Builtin, args: &[Expr]) {
        use Builtin::*;
        use Dialect::*;
        let refs: Vec<&Expr> = args.iter().collect();
        // The event iterations of the Python targets (context 1.8) and of
        // the C core (FMUs, embedded-c): `sample(start, interval)` is
        // `_sample` / `causa_sample(_te, start, interval)`, true in the
        // event iteration at an instant start + k interval (`_te`, NaN
        // outside one; MLS 16.5.1), and `initial()` is `_initial`, true
        // from the initialization to the end of the first pass of the
        // initial event iteration (MLS 3.7.5); the templates define the
        // sample function and bind `_te` and `_initial`.
        if matches!(self.d, Python | Casadi | Sympy | Jax | C) {
            match f {
                Sample => {
                    self.sample_call(
                        if self.d == C {
                            "causa_sample"
                        } else {
                            "_sample"
                        },
                        args,
                    );
                    return;
                }
                Initial => {
                    self.out.push_str("_initial");
                    return;
                }
                // The C targets run no event iteration at the end of the
                // analysis (an FMU's importer reads no value after
                // fmi2Terminate/fmi3Terminate, and embedded-c's caller
                // owns the end): terminal() is false throughout, as it is
                // during integration (MLS 3.7.5).
                Terminal if self.d == C => {
                    self.out.push('0');
                    return;
                }
                _ => {}
            }
        }
        let name: String = match self.d {
            Python => match f {
                Abs => "abs".into(),
                Min => "min".into(),
                Max => "max".into(),
                Sign => {
                    // No `math.sign`: copysign is wrong at 0.
                    self.out.push_str("((");
                    self.expr(&args[0], REL + 1);
                    self.out.push_str(" > 0) - (");
                    self.expr(&args[0], REL + 1);
                    self.out.push_str(" < 0))");
                    return;
                }
                _ => format!("math.{}", f.name()),
            },
            Casadi => match f {
                Abs => "ca.fabs".into(),
                Min => "ca.fmin".into(),
                Max => "ca.fmax".into(),
                Log10 => "ca.log10".into(),
                _ => format!("ca.{}", f.name()),
            },
            Sympy => match f {
                Abs => "sp.Abs".into(),
                Min => "sp.Min".into(),
                Max => "sp.Max".into(),
                Ceil => "sp.ceiling".into(),
                Log10 => {
                    self.out.push_str("sp.log(");
                    self.expr(&args[0], 0);
                    self.out.push_str(", 10)");
                    return;
                }
                _ => format!("sp.{}", f.name()),
            },
            Jax => match f {
                Min => "jnp.minimum".into(),
                Max => "jnp.maximum".into(),
                Asin => "jnp.arcsin".into(),
                Acos => "jnp.arccos".into(),
                Atan => "jnp.arctan".into(),
                Atan2 => "jnp.arctan2".into(),
                _ => format!("jnp.{}", f.name()),
            },
            C => match f {
                Abs => "fabs".into(),
                Min => "fmin".into(),
                Max => "fmax".into(),
                Sign => {
                    self.out.push_str("((double)(");
                    self.expr(&args[0], REL + 1);
                    self.out.push_str(" > 0) - (double)(");
                    self.expr(&args[0], REL + 1);
                    self.out.push_str(" < 0))");
                    return;
                }
                _ => f.name().into(),
            },
            Js => match f {
                // A time event: the module's `_sample` is true at the
                // event instants start + k interval (MLS 16.5.1, 3.7.5).
                Sample => {
                    self.call("_sample", &refs);
                    return;
                }
                // delay(e, T[, max]) (MLS 3.7.4.1): `_delay(key, time, e, T[,
                // max])`, the module's history of `e` (keyed by its
                // Modelica text, context `delays`) at time - T.
                Delay => {
                    let key = print(&args[0], Dialect::Modelica);
                    self.out.push_str("_delay(");
                    self.out.push_str(&crate::py_string(&key));
                    self.out.push_str(", ");
                    self.bare(&Expr::Time);
                    self.out.push_str(", ");
                    for (i, a) in refs.iter().enumerate() {
                        if i > 0 {
                            self.out.push_str(", ");
                        }
                        self.expr(a, 0);
                    }
                    self.out.push(')');
                    return;
                }
                // True from the initialization to the end of the first
                // pass of the initial event iteration (causa-sim's
                // `$initial`).
                Initial => {
                    self.out.push_str("_initialPhase");
                    return;
                }
                // True in the event iteration at the end of a successful
                // run only (causa-sim's `terminal_event`).
                Terminal => {
                    self.out.push_str("_terminalPhase");
                    return;
                }
                _ => format!("Math.{}", f.name()),
            },
            Julia | Modelica => f.name().into(),
        };
        self.call(&name, &refs);
    }
}

impl Expr {
    /// The direct subexpressions, in printing order.
    fn children(&self) -> Vec<&Expr> {
        match self {
            Expr::Neg { arg } | Expr::Not { arg } => vec![arg],
            Expr::Held { relation, .. } => vec![relation],
            Expr::Binary { lhs, rhs, .. } => vec![lhs, rhs],
            Expr::Call { args, .. } | Expr::Table { args, .. } | Expr::Function { args, .. } => {
                args.iter().collect()
            }
            Expr::If {
                condition,
                then,
                otherwise,
            } => vec![condition, then, otherwise],
            _ => Vec::new(),
        }
    }

    /// Calls `f` on `self` and every subexpression, parents first.
    pub fn walk(&self, f: &mut impl FnMut(&Expr)) {
        f(self);
        match self {
            Expr::Neg { arg } | Expr::Not { arg } => arg.walk(f),
            Expr::Held { relation, .. } => relation.walk(f),
            Expr::Binary { lhs, rhs, .. } => {
                lhs.walk(f);
                rhs.walk(f);
            }
            Expr::Call { args, .. } | Expr::Table { args, .. } | Expr::Function { args, .. } => {
                args.iter().for_each(|a| a.walk(f))
            }
            Expr::If {
                condition,
                then,
                otherwise,
            } => {
                condition.walk(f);
                then.walk(f);
                otherwise.walk(f);
            }
            _ => {}
        }
    }
}

/// Forward-mode differentiation (context 1.6): the directional derivative
/// of `e` along tangents of its variables. `has(ident)` says whether the
/// variable (or `der(x)`) `ident` has a tangent, named `_d_<ident>` (a
/// `Var` named `d(<name>)`); parameters, constants, discretes, `pre(v)` and
/// `time` have none. `Ok(None)` is a zero tangent. Relations keep their
/// value (piecewise differentiation: an `if` differentiates its branches,
/// `min`/`max` the chosen argument, `abs` as `sign(u) * du`); `sign`,
/// `floor`, `ceil` are locally constant. `Err` names a construct without
/// a derivative here (`sample`, `delay`).
pub fn tangent(e: &Expr, has: &dyn Fn(&str) -> bool) -> Result<Option<Expr>, String> {
    fn num(v: f64) -> Expr {
        Expr::Number { value: v }
    }
    fn call(function: Builtin, args: Vec<Expr>) -> Expr {
        Expr::Call { function, args }
    }
    fn b(bin: Bin, l: Expr, r: Expr) -> Expr {
        binary(bin, l, r)
    }
    fn mul(a: Expr, t: Expr) -> Expr {
        match (&a, &t) {
            (Expr::Number { value }, _) if *value == 1.0 => t,
            (_, Expr::Number { value }) if *value == 1.0 => a,
            _ => b(Bin::Mul, a, t),
        }
    }
    fn add(a: Option<Expr>, c: Option<Expr>) -> Option<Expr> {
        match (a, c) {
            (None, c) => c,
            (a, None) => a,
            (Some(a), Some(c)) => Some(b(Bin::Add, a, c)),
        }
    }
    fn neg(a: Option<Expr>) -> Option<Expr> {
        a.map(|a| Expr::Neg { arg: Box::new(a) })
    }
    fn zero(t: Option<Expr>) -> Expr {
        t.unwrap_or(num(0.0))
    }
    let tan = |e: &Expr| tangent(e, has);
    Ok(match e {
        Expr::Number { .. }
        | Expr::Bool { .. }
        | Expr::Time
        | Expr::Pre { .. }
        | Expr::Not { .. }
        | Expr::Held { .. } => None,
        Expr::Var { name, ident } | Expr::Der { name, ident } => has(ident).then(|| Expr::Var {
            name: format!("d({name})"),
            ident: format!("_d_{ident}"),
        }),
        Expr::Neg { arg } => neg(tan(arg)?),
        Expr::Binary { bin, lhs, rhs } => {
            let (a, c) = (lhs.as_ref(), rhs.as_ref());
            match bin {
                Bin::Add => add(tan(a)?, tan(c)?),
                Bin::Sub => add(tan(a)?, neg(tan(c)?)),
                Bin::Mul => add(
                    tan(a)?.map(|ta| mul(ta, c.clone())),
                    tan(c)?.map(|tc| mul(a.clone(), tc)),
                ),
                Bin::Div => match (tan(a)?, tan(c)?) {
                    (None, None) => None,
                    (Some(ta), None) => Some(b(Bin::Div, ta, c.clone())),
                    // (ta c - a tc) / c^2
                    (ta, Some(tc)) => Some(b(
                        Bin::Div,
                        zero(add(
                            ta.map(|ta| mul(ta, c.clone())),
                            neg(Some(mul(a.clone(), tc))),
                        )),
                        b(Bin::Mul, c.clone(), c.clone()),
                    )),
                },
                Bin::Pow => {
                    let (ta, tc) = (tan(a)?, tan(c)?);
                    // a^c: c a^(c-1) ta + a^c log(a) tc
                    add(
                        ta.map(|ta| {
                            mul(
                                b(
                                    Bin::Mul,
                                    c.clone(),
                                    b(Bin::Pow, a.clone(), b(Bin::Sub, c.clone(), num(1.0))),
                                ),
                                ta,
                            )
                        }),
                        tc.map(|tc| {
                            mul(
                                b(Bin::Mul, e.clone(), call(Builtin::Log, vec![a.clone()])),
                                tc,
                            )
                        }),
                    )
                }
                // Boolean-valued.
                _ => None,
            }
        }
        Expr::Call { function, args } => {
            use Builtin::*;
            let u = || args[0].clone();
            let chain = |outer: Expr| -> Result<Option<Expr>, String> {
                Ok(tan(&args[0])?.map(|t| mul(outer, t)))
            };
            match function {
                Sin => chain(call(Cos, vec![u()]))?,
                Cos => chain(Expr::Neg {
                    arg: Box::new(call(Sin, vec![u()])),
                })?,
                Tan => chain(b(
                    Bin::Div,
                    num(1.0),
                    b(Bin::Pow, call(Cos, vec![u()]), num(2.0)),
                ))?,
                Asin | Acos => {
                    let d = b(
                        Bin::Div,
                        num(if *function == Asin { 1.0 } else { -1.0 }),
                        call(Sqrt, vec![b(Bin::Sub, num(1.0), b(Bin::Mul, u(), u()))]),
                    );
                    chain(d)?
                }
                Atan => chain(b(
                    Bin::Div,
                    num(1.0),
                    b(Bin::Add, num(1.0), b(Bin::Mul, u(), u())),
                ))?,
                Atan2 => {
                    // atan2(y, x): (x dy - y dx) / (x^2 + y^2)
                    let (y, x) = (&args[0], &args[1]);
                    let den = b(
                        Bin::Add,
                        b(Bin::Mul, x.clone(), x.clone()),
                        b(Bin::Mul, y.clone(), y.clone()),
                    );
                    add(
                        tan(y)?.map(|ty| mul(b(Bin::Div, x.clone(), den.clone()), ty)),
                        neg(tan(x)?.map(|tx| mul(b(Bin::Div, y.clone(), den.clone()), tx))),
                    )
                }
                Sinh => chain(call(Cosh, vec![u()]))?,
                Cosh => chain(call(Sinh, vec![u()]))?,
                Tanh => chain(b(
                    Bin::Sub,
                    num(1.0),
                    b(Bin::Pow, call(Tanh, vec![u()]), num(2.0)),
                ))?,
                Exp => chain(call(Exp, vec![u()]))?,
                Log => chain(b(Bin::Div, num(1.0), u()))?,
                Log10 => chain(b(
                    Bin::Div,
                    num(1.0),
                    b(Bin::Mul, u(), num(std::f64::consts::LN_10)),
                ))?,
                Sqrt => chain(b(Bin::Div, num(0.5), call(Sqrt, vec![u()])))?,
                Abs => chain(call(Sign, vec![u()]))?,
                // Piecewise constant; `initial()` is Boolean.
                Sign | Floor | Ceil | Initial | Terminal => None,
                Min | Max => {
                    let (ta, tc) = (tan(&args[0])?, tan(&args[1])?);
                    if ta.is_none() && tc.is_none() {
                        None
                    } else {
                        let bin = if *function == Min { Bin::Lt } else { Bin::Gt };
                        Some(Expr::If {
                            condition: Box::new(b(bin, args[0].clone(), args[1].clone())),
                            then: Box::new(zero(ta)),
                            otherwise: Box::new(zero(tc)),
                        })
                    }
                }
                NoEvent => tan(&args[0])?.map(|t| call(NoEvent, vec![t])),
                Sample | Delay => {
                    return Err(format!("the derivative of {}(...)", function.name()));
                }
            }
        }
        Expr::If {
            condition,
            then,
            otherwise,
        } => match (tan(then)?, tan(otherwise)?) {
            (None, None) => None,
            (t, o) => Some(Expr::If {
                condition: condition.clone(),
                then: Box::new(zero(t)),
                otherwise: Box::new(zero(o)),
            }),
        },
        Expr::Table { function, .. } => {
            return Err(format!("the derivative of the table lookup `{function}`"));
        }
        Expr::Function { name, .. } => {
            return Err(format!("the derivative of the compiled function `{name}`"));
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(n: &str) -> Expr {
        Expr::Var {
            name: n.into(),
            ident: n.into(),
        }
    }
    fn b(bin: Bin, l: Expr, r: Expr) -> Expr {
        Expr::Binary {
            bin,
            lhs: Box::new(l),
            rhs: Box::new(r),
        }
    }

    /// A numeric evaluator of the trees `tangent` builds (tests only).
    fn eval(e: &Expr, env: &HashMap<&str, f64>) -> f64 {
        let r = |e: &Expr| eval(e, env);
        match e {
            Expr::Number { value } => *value,
            Expr::Var { ident, .. } => env[ident.as_str()],
            Expr::Neg { arg } => -r(arg),
            Expr::Binary { bin, lhs, rhs } => {
                let (a, c) = (r(lhs), r(rhs));
                let t = |q: bool| if q { 1.0 } else { 0.0 };
                match bin {
                    Bin::Add => a + c,
                    Bin::Sub => a - c,
                    Bin::Mul => a * c,
                    Bin::Div => a / c,
                    Bin::Pow => a.powf(c),
                    Bin::Lt => t(a < c),
                    Bin::Gt => t(a > c),
                    _ => unreachable!("not built here"),
                }
            }
            Expr::Call { function, args } => {
                let a: Vec<f64> = args.iter().map(r).collect();
                match function {
                    Builtin::Sin => a[0].sin(),
                    Builtin::Cos => a[0].cos(),
                    Builtin::Tan => a[0].tan(),
                    Builtin::Asin => a[0].asin(),
                    Builtin::Acos => a[0].acos(),
                    Builtin::Atan => a[0].atan(),
                    Builtin::Atan2 => a[0].atan2(a[1]),
                    Builtin::Sinh => a[0].sinh(),
                    Builtin::Cosh => a[0].cosh(),
                    Builtin::Tanh => a[0].tanh(),
                    Builtin::Exp => a[0].exp(),
                    Builtin::Log => a[0].ln(),
                    Builtin::Log10 => a[0].log10(),
                    Builtin::Sqrt => a[0].sqrt(),
                    Builtin::Abs => a[0].abs(),
                    Builtin::Sign => a[0].signum(),
                    Builtin::Min => a[0].min(a[1]),
                    Builtin::Max => a[0].max(a[1]),
                    Builtin::NoEvent => a[0],
                    _ => unreachable!("not built here"),
                }
            }
            Expr::If {
                condition,
                then,
                otherwise,
            } => {
                if r(condition) != 0.0 {
                    r(then)
                } else {
                    r(otherwise)
                }
            }
            _ => unreachable!("not built here"),
        }
    }

    #[test]
    fn tangent_equals_central_differences() {
        // Along the direction (dx, dy) = (0.3, -0.7); p has no tangent.
        let call = |f: Builtin, args: Vec<Expr>| Expr::Call { function: f, args };
        let n = |value: f64| Expr::Number { value };
        let (x, y, p) = (v("x"), v("y"), v("p"));
        let cases = vec![
            b(Bin::Mul, x.clone(), call(Builtin::Sin, vec![y.clone()])),
            b(
                Bin::Div,
                b(Bin::Pow, y.clone(), n(2.0)),
                b(Bin::Add, x.clone(), p.clone()),
            ),
            b(Bin::Pow, x.clone(), y.clone()),
            call(Builtin::Atan2, vec![y.clone(), x.clone()]),
            call(
                Builtin::Max,
                vec![x.clone(), b(Bin::Mul, p.clone(), y.clone())],
            ),
            call(Builtin::Min, vec![x.clone(), y.clone()]),
            call(Builtin::Abs, vec![b(Bin::Sub, y.clone(), x.clone())]),
            call(Builtin::Sqrt, vec![b(Bin::Mul, x.clone(), x.clone())]),
            call(Builtin::Log10, vec![call(Builtin::Exp, vec![y.clone()])]),
            call(
                Builtin::Tanh,
                vec![call(Builtin::Asin, vec![b(Bin::Div, y.clone(), n(4.0))])],
            ),
            call(Builtin::Acos, vec![b(Bin::Div, x.clone(), n(3.0))]),
            call(Builtin::Atan, vec![call(Builtin::Tan, vec![y.clone()])]),
            b(
                Bin::Add,
                call(Builtin::Sinh, vec![x.clone()]),
                call(Builtin::Cosh, vec![y.clone()]),
            ),
            Expr::If {
                condition: Box::new(b(Bin::Gt, x.clone(), p.clone())),
                then: Box::new(b(Bin::Mul, x.clone(), y.clone())),
                otherwise: Box::new(call(Builtin::Log, vec![x.clone()])),
            },
            call(
                Builtin::NoEvent,
                vec![Expr::Neg {
                    arg: Box::new(b(Bin::Mul, p.clone(), x.clone())),
                }],
            ),
        ];
        let has = |i: &str| i == "x" || i == "y";
        for e in &cases {
            let t = tangent(e, &has).unwrap().expect("a nonzero tangent");
            let at = |h: f64| {
                let env: HashMap<&str, f64> =
                    [("x", 1.3 + 0.3 * h), ("y", 0.6 - 0.7 * h), ("p", 0.9)]
                        .into_iter()
                        .collect();
                eval(e, &env)
            };
            let env: HashMap<&str, f64> = [
                ("x", 1.3),
                ("y", 0.6),
                ("p", 0.9),
                ("_d_x", 0.3),
                ("_d_y", -0.7),
            ]
            .into_iter()
            .collect();
            let h = 1e-6;
            let fd = (at(h) - at(-h)) / (2.0 * h);
            let exact = eval(&t, &env);
            assert!(
                (exact - fd).abs() <= 1e-7 * (1.0 + fd.abs()),
                "{}: {exact} vs {fd}",
                print(e, Dialect::Modelica)
            );
        }
        // Parameters and locally constant functions have a zero tangent;
        // sample has none.
        assert_eq!(tangent(&b(Bin::Mul, p.clone(), n(2.0)), &has), Ok(None));
        assert_eq!(
            tangent(&call(Builtin::Floor, vec![x.clone()]), &has),
            Ok(None)
        );
        assert!(tangent(&call(Builtin::Sample, vec![n(0.0), n(1.0)]), &has).is_err());
    }

    #[test]
    fn python_dialects_print_sample_and_initial_for_the_event_iteration() {
        // Context 1.8: the Python templates define `_sample` and bind `_te`
        // (the time event being iterated) and `_initial`.
        let call = |f: Builtin, args: Vec<Expr>| Expr::Call { function: f, args };
        let n = |value: f64| Expr::Number { value };
        let s = call(Builtin::Sample, vec![n(0.0), n(0.5)]);
        let i = call(Builtin::Initial, vec![]);
        for d in [Dialect::Python, Dialect::Casadi, Dialect::Jax] {
            assert_eq!(print(&s, d), "_sample(_te, 0.0, 0.5)");
            assert_eq!(print(&i, d), "_initial");
        }
        assert_eq!(
            print(&s, Dialect::Sympy),
            "_sample(_te, sp.Integer(0), sp.Rational('0.5'))"
        );
        assert_eq!(print(&i, Dialect::Sympy), "_initial");
        // Others are unchanged.
        assert_eq!(print(&s, Dialect::C), "causa_sample(_te, 0.0, 0.5)");
        assert_eq!(print(&i, Dialect::Js), "_initialPhase");
    }

    #[test]
    fn jnp_names_a_repeated_subexpression_at_its_first_evaluation() {
        // (a + b) * sin(a + b) - sin(a + b): the sum and the sine are
        // evaluated once each, named where Python evaluates them first
        // (left to right); leaves stay as they are.
        let sum = b(Bin::Add, v("a"), v("b"));
        let sin = Expr::Call {
            function: Builtin::Sin,
            args: vec![sum.clone()],
        };
        let e = b(Bin::Sub, b(Bin::Mul, sum.clone(), sin.clone()), sin);
        assert_eq!(
            print(&e, Dialect::Jax),
            "(_cse0 := a + b) * (_cse1 := jnp.sin(_cse0)) - _cse1"
        );
        // Other dialects print the tree.
        assert_eq!(
            print(&e, Dialect::Python),
            "(a + b) * math.sin(a + b) - math.sin(a + b)"
        );
        // Nothing repeated: no names.
        assert_eq!(print(&sum, Dialect::Jax), "a + b");
    }

    #[test]
    fn precedence_inserts_only_needed_parentheses() {
        // a - (b - c), (a - b) - c, -(x^2), (-x)^2, a / (b * c)
        let e = b(Bin::Sub, v("a"), b(Bin::Sub, v("b"), v("c")));
        assert_eq!(print(&e, Dialect::Python), "a - (b - c)");
        let e = b(Bin::Sub, b(Bin::Sub, v("a"), v("b")), v("c"));
        assert_eq!(print(&e, Dialect::Python), "a - b - c");
        let e = Expr::Neg {
            arg: Box::new(b(Bin::Pow, v("x"), Expr::Number { value: 2.0 })),
        };
        assert_eq!(print(&e, Dialect::Python), "-x ** 2.0");
        assert_eq!(print(&e, Dialect::C), "-pow(x, 2.0)");
        let e = b(
            Bin::Pow,
            Expr::Neg {
                arg: Box::new(v("x")),
            },
            Expr::Number { value: 2.0 },
        );
        assert_eq!(print(&e, Dialect::Julia), "(-x) ^ 2.0");
        let e = b(
            Bin::Sub,
            v("a"),
            Expr::Neg {
                arg: Box::new(b(Bin::Mul, v("b"), v("c"))),
            },
        );
        assert_eq!(print(&e, Dialect::Modelica), "'a' - (-'b' * 'c')");
        assert_eq!(print(&e, Dialect::Python), "a - -(b * c)");
        let e = b(Bin::Div, v("a"), b(Bin::Mul, v("b"), v("c")));
        assert_eq!(print(&e, Dialect::Jax), "a / (b * c)");
        assert_eq!(
            print(&e, Dialect::Sympy),
            "a / (b * c)",
            "symbols print by identifier"
        );
        // An `and` under an `or`: parenthesised in C only (gcc's
        // -Wparentheses), where the precedence alone would not need it.
        let e = b(
            Bin::Or,
            b(Bin::And, v("a"), v("b")),
            b(Bin::And, v("c"), v("d")),
        );
        assert_eq!(print(&e, Dialect::C), "(a && b) || (c && d)");
        assert_eq!(print(&e, Dialect::Js), "a && b || c && d");
        assert_eq!(print(&e, Dialect::Python), "a and b or c and d");
        let e = b(Bin::And, b(Bin::Or, v("a"), v("b")), v("c"));
        assert_eq!(print(&e, Dialect::C), "(a || b) && c");
    }

    #[test]
    fn integer_division_and_change_desugar_per_mls() {
        let idents: HashMap<String, String> = [("x", "x"), ("b", "b")]
            .into_iter()
            .map(|(a, b)| (a.to_owned(), b.to_owned()))
            .collect();
        let inline = HashMap::new();
        let tables = Tables::default();
        let functions = HashMap::new();
        let names = Names {
            idents: &idents,
            inline: &inline,
            tables: &tables,
            functions: &functions,
            held: None,
        };
        let call = |f: &str, args: Vec<flat::Expr>| flat::Expr::Call {
            function: f.into(),
            builtin: true,
            arguments: args,
            named: Vec::new(),
        };
        let two = flat::Expr::Real(2.0);
        let js = |e: &flat::Expr| print(&convert(e, &names).expect("translates"), Dialect::Js);
        assert_eq!(
            js(&call("mod", vec![flat::Expr::var("x"), two.clone()])),
            "x - Math.floor(x / 2.0) * 2.0"
        );
        assert_eq!(
            js(&call("div", vec![flat::Expr::var("x"), two.clone()])),
            "x / 2.0 >= 0.0 ? Math.floor(x / 2.0) : Math.ceil(x / 2.0)"
        );
        assert_eq!(
            js(&call("rem", vec![flat::Expr::var("x"), two])),
            "x - (x / 2.0 >= 0.0 ? Math.floor(x / 2.0) : Math.ceil(x / 2.0)) * 2.0"
        );
        assert_eq!(
            js(&call("change", vec![flat::Expr::var("b")])),
            "b !== pre_b"
        );
        assert_eq!(js(&call("edge", vec![flat::Expr::var("b")])), "b && !pre_b");
    }

    #[test]
    fn held_relations_print_their_value_at_the_last_event_in_c() {
        // Context 1.9: with `held`, each zero crossing's relation outside
        // noEvent reads `_rel` in C; the other dialects print the relation.
        let idents: HashMap<String, String> = [("x", "x"), ("y", "y")]
            .into_iter()
            .map(|(a, b)| (a.to_owned(), b.to_owned()))
            .collect();
        let inline = HashMap::new();
        let tables = Tables::default();
        let functions = HashMap::new();
        let rel = |op, a: &str, c: f64| flat::Expr::Binary {
            op,
            lhs: Box::new(flat::Expr::var(a)),
            rhs: Box::new(flat::Expr::Real(c)),
        };
        let zero_crossings = [rel(BinaryOp::Lt, "y", 1.0), rel(BinaryOp::Gt, "x", 0.0)];
        let names = Names {
            idents: &idents,
            inline: &inline,
            tables: &tables,
            functions: &functions,
            held: Some(&zero_crossings),
        };
        let if_ = |c: flat::Expr, a: f64, e: flat::Expr| flat::Expr::If {
            branches: vec![(c, flat::Expr::Real(a))],
            else_value: Box::new(e),
        };
        let no_event = flat::Expr::Call {
            function: "noEvent".into(),
            builtin: true,
            arguments: vec![if_(rel(BinaryOp::Gt, "x", 0.0), 2.0, flat::Expr::Real(3.0))],
            named: Vec::new(),
        };
        // Not a zero crossing (another constant): evaluated.
        let e = if_(
            rel(BinaryOp::Gt, "x", 0.0),
            1.0,
            if_(rel(BinaryOp::Gt, "x", 5.0), 4.0, no_event),
        );
        let c = convert(&e, &names).expect("translates");
        assert_eq!(
            print(&c, Dialect::C),
            "(_rel ? _rel[1] : (x > 0.0)) ? 1.0 : x > 5.0 ? 4.0 : x > 0.0 ? 2.0 : 3.0"
        );
        assert_eq!(
            print(&c, Dialect::Js),
            "(_rel?.[1] ?? (x > 0.0)) ? 1.0 : x > 5.0 ? 4.0 : x > 0.0 ? 2.0 : 3.0"
        );
        assert_eq!(
            print(&c, Dialect::Python),
            "(1.0 if x > 0.0 else (4.0 if x > 5.0 else (2.0 if x > 0.0 else 3.0)))"
        );
        assert_eq!(
            print(&c, Dialect::Modelica),
            "if 'x' > 0.0 then 1.0 else if 'x' > 5.0 then 4.0 else noEvent(if 'x' > 0.0 then 2.0 else 3.0)"
        );
        // Without `held` (every other target) the tree has no Held node.
        let plain = Names {
            held: None,
            ..names
        };
        let mut held = 0;
        convert(&e, &plain)
            .expect("translates")
            .walk(&mut |e| held += usize::from(matches!(e, Expr::Held { .. })));
        assert_eq!(held, 0);
        // A relation is piecewise constant: no tangent.
        let Expr::If { condition, .. } = &c else {
            panic!("an if: {c:?}")
        };
        assert!(matches!(condition.as_ref(), Expr::Held { index: 1, .. }));
        assert_eq!(tangent(condition, &|_| true).expect("differentiates"), None);
    }

    #[test]
    fn if_expressions_and_literals_per_dialect() {
        let e = Expr::If {
            condition: Box::new(b(Bin::Lt, v("x"), Expr::Number { value: 0.0 })),
            then: Box::new(Expr::Number { value: 0.5 }),
            otherwise: Box::new(v("x")),
        };
        assert_eq!(print(&e, Dialect::Casadi), "ca.if_else(x < 0.0, 0.5, x)");
        assert_eq!(print(&e, Dialect::Jax), "jnp.where(x < 0.0, 0.5, x)");
        assert_eq!(
            print(&e, Dialect::Sympy),
            "_pw((sp.Rational('0.5'), sp.Lt(x, sp.Integer(0))), (x, True))"
        );
        assert_eq!(print(&e, Dialect::C), "x < 0.0 ? 0.5 : x");
        assert_eq!(
            print(&e, Dialect::Modelica),
            "if 'x' < 0.0 then 0.5 else 'x'"
        );
        assert_eq!(print(&e, Dialect::Python), "(0.5 if x < 0.0 else x)");
    }
}
