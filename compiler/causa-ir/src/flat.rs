//! The flat model: one namespace of variables with qualified names, their
//! equations and algorithms, and the functions, types and global constants
//! they use (MLS 3.6 chapter 5 "instance hierarchy" flattened as in
//! Appendix/MCP-0031 Base Modelica).
//!
//! Input: produced by `causa_flatten::flatten` from the AST of the model and
//! the classes it uses. Output: read by the DAE phase, code generators and the
//! editor; [`Model`]'s `Display` prints Base Modelica text.
//!
//! Invariants:
//! - Plain data. The only logic here is read-only traversal and printing.
//! - Variable names are the dotted instance paths (`a.b[2].c` for an element
//!   of an array of structured components), printed as one quoted identifier
//!   (`'a.b[2].c'`). Arrays of scalars stay arrays with their dimensions.
//! - Every equation, statement and variable keeps the span of the source it
//!   came from (the nearest real span, e.g. the `connect` for a connection
//!   equation).
//! - Printing is deterministic, and the printed text parses as Modelica with
//!   no diagnostics.

use crate::ast::{BinaryOp, UnaryOp};
use causa_base::Span;
use serde::Serialize;
use std::fmt::{self, Write};

/// A flattened model and everything it refers to.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Model {
    /// The qualified name of the model class (`Modelica.Blocks.Examples.PID_Controller`).
    pub name: String,
    pub description: Option<String>,
    /// Enumeration and record types used by the variables and functions.
    pub types: Vec<TypeDef>,
    /// Functions called by the model, each once, by qualified name.
    pub functions: Vec<Function>,
    /// Package constants the model and its functions refer to.
    pub constants: Vec<Variable>,
    pub variables: Vec<Variable>,
    pub equations: Vec<Equation>,
    pub initial_equations: Vec<Equation>,
    pub algorithms: Vec<Algorithm>,
    pub initial_algorithms: Vec<Algorithm>,
    /// The model's `experiment` annotation and similar, as printed text.
    pub annotation: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum TypeDef {
    Enumeration {
        name: String,
        literals: Vec<String>,
        span: Span,
    },
    Record {
        name: String,
        fields: Vec<Variable>,
        span: Span,
    },
}

impl TypeDef {
    pub fn name(&self) -> &str {
        match self {
            TypeDef::Enumeration { name, .. } | TypeDef::Record { name, .. } => name,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub enum Type {
    Real,
    Integer,
    Boolean,
    String,
    Clock,
    /// An enumeration type, by qualified name (also `StateSelect`).
    Enumeration(String),
    /// A record type by qualified name (function arguments, record-valued
    /// package constants).
    Record(String),
    /// An external object class (MLS 12.9.7), by qualified name.
    ExternalObject(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum Variability {
    Constant,
    Parameter,
    Discrete,
    Continuous,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Causality {
    Input,
    Output,
    None,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ConnectorKind {
    Flow,
    Stream,
}

/// One variable: a scalar or an array of scalars.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Variable {
    pub name: String,
    pub ty: Type,
    /// Array dimensions, outermost first; empty for a scalar.
    pub dims: Vec<Dim>,
    pub variability: Variability,
    /// Kept for top-level inputs and outputs (MLS 4.4.2.2) and function
    /// arguments.
    pub causality: Causality,
    pub connector: Option<ConnectorKind>,
    pub is_final: bool,
    /// `annotation(Evaluate = true)` on the declaration (MLS 18.3): the
    /// value is fixed at translation and may be used in the symbolic
    /// processing.
    pub evaluate: bool,
    pub protected: bool,
    pub binding: Option<Expr>,
    /// `start`, `fixed`, `nominal`, `min`, `max`, `unit`, `displayUnit`,
    /// `quantity`, `stateSelect`, in source order.
    pub attributes: Vec<(String, Expr)>,
    pub description: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Dim {
    /// A size known when flattening.
    Fixed(u64),
    /// A size given by an expression (e.g. `size(u, 1)` in a function).
    Expr(Expr),
    /// `:` (function arguments of any size).
    Colon,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Equation {
    pub kind: EquationKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum EquationKind {
    Simple {
        lhs: Expr,
        rhs: Expr,
    },
    For {
        iterators: Vec<(String, Expr)>,
        body: Vec<Equation>,
    },
    If {
        branches: Vec<(Expr, Vec<Equation>)>,
        else_branch: Vec<Equation>,
    },
    When {
        branches: Vec<(Expr, Vec<Equation>)>,
    },
    /// `assert(...)`, `terminate(...)`, `reinit(...)` and other calls.
    Call {
        function: String,
        arguments: Vec<Expr>,
        named: Vec<(String, Expr)>,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Algorithm {
    pub statements: Vec<Statement>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statement {
    pub kind: StatementKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum StatementKind {
    Assignment {
        target: Expr,
        value: Expr,
    },
    /// `(a, , b) := f(x)`.
    MultiAssignment {
        targets: Vec<Option<Expr>>,
        value: Expr,
    },
    Call {
        function: String,
        arguments: Vec<Expr>,
        named: Vec<(String, Expr)>,
    },
    If {
        branches: Vec<(Expr, Vec<Statement>)>,
        else_branch: Vec<Statement>,
    },
    For {
        iterators: Vec<(String, Expr)>,
        body: Vec<Statement>,
    },
    While {
        condition: Expr,
        body: Vec<Statement>,
    },
    When {
        branches: Vec<(Expr, Vec<Statement>)>,
    },
    Break,
    Return,
}

/// A function kept as a function (MLS 12).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Function {
    pub name: String,
    pub impure: bool,
    /// Inputs, outputs and protected variables, in declaration order.
    pub variables: Vec<Variable>,
    pub algorithms: Vec<Vec<Statement>>,
    pub external: Option<External>,
    /// `derivative`, `inverse`, `Inline`, `smoothOrder`, … as printed text.
    pub annotation: Option<String>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct External {
    pub language: Option<String>,
    pub output: Option<Expr>,
    pub function: Option<String>,
    pub arguments: Vec<Expr>,
    /// `Library`, `Include`, … as printed text.
    pub annotation: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ComponentRef {
    /// One part for a model variable (its whole flat name); several for a
    /// field of a record variable inside a function (`state.T`).
    pub parts: Vec<RefPart>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefPart {
    pub name: String,
    pub subscripts: Vec<Subscript>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Subscript {
    Colon,
    Expr(Expr),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Expr {
    Integer(i64),
    Real(f64),
    Bool(bool),
    /// The raw string text between the quotes, escapes kept.
    String(String),
    Ref(ComponentRef),
    /// A for-loop or reduction iterator.
    Iterator(String),
    /// An enumeration literal `Type.literal`.
    EnumLiteral {
        ty: String,
        literal: String,
    },
    /// A call of a builtin (`der`, `sin`, `pre`, …: `builtin` is set and the
    /// name is printed as is) or of a flat function (printed quoted).
    Call {
        function: String,
        builtin: bool,
        arguments: Vec<Expr>,
        named: Vec<(String, Expr)>,
    },
    /// `sum(e for i in r)` (MLS 10.3.4).
    Reduction {
        function: String,
        element: Box<Expr>,
        iterators: Vec<(String, Expr)>,
    },
    Comprehension {
        element: Box<Expr>,
        iterators: Vec<(String, Expr)>,
    },
    Unary {
        op: UnaryOp,
        operand: Box<Expr>,
    },
    Binary {
        op: BinaryOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    If {
        branches: Vec<(Expr, Expr)>,
        else_value: Box<Expr>,
    },
    Range {
        start: Box<Expr>,
        step: Option<Box<Expr>>,
        stop: Box<Expr>,
    },
    Array(Vec<Expr>),
    Matrix(Vec<Vec<Expr>>),
    Tuple(Vec<Option<Expr>>),
    /// `(e)[i]`: a subscript of a computed value.
    Index {
        base: Box<Expr>,
        subscripts: Vec<Subscript>,
    },
    /// `(e).field`.
    Member {
        base: Box<Expr>,
        member: String,
    },
    End,
    /// `function f(a = 1)` passed as an argument (MLS 12.4.2.1).
    PartialApplication {
        function: String,
        named: Vec<(String, Expr)>,
    },
}

impl Expr {
    pub fn var(name: impl Into<String>) -> Expr {
        Expr::Ref(ComponentRef {
            parts: vec![RefPart {
                name: name.into(),
                subscripts: Vec::new(),
            }],
        })
    }
}

// ── Printing (Base Modelica) ────────────────────────────────────────────

/// Quotes a name as a Modelica Q-IDENT (MLS 2.3.1).
pub fn quote(name: &str) -> String {
    let mut s = String::with_capacity(name.len() + 2);
    s.push('\'');
    for c in name.chars() {
        if c == '\'' || c == '\\' {
            s.push('\\');
        }
        s.push(c);
    }
    s.push('\'');
    s
}

fn real(v: f64) -> String {
    if v.is_finite() {
        let s = format!("{v:?}");
        if s.contains('.') || s.contains('e') || s.contains("inf") {
            s
        } else {
            format!("{s}.0")
        }
    } else if v.is_nan() {
        "0.0/0.0".to_owned()
    } else {
        "1e308*10".to_owned()
    }
}

fn precedence(e: &Expr) -> u8 {
    match e {
        Expr::Binary { op, .. } => op.precedence(),
        Expr::Unary {
            op: UnaryOp::Not, ..
        } => 3,
        Expr::Unary { .. } => 5,
        Expr::If { .. } | Expr::Range { .. } => 0,
        Expr::Integer(i) if *i < 0 => 5,
        Expr::Real(r) if *r < 0.0 || r.is_sign_negative() => 5,
        _ => 10,
    }
}

impl fmt::Display for Subscript {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Subscript::Colon => f.write_str(":"),
            Subscript::Expr(e) => write!(f, "{e}"),
        }
    }
}

fn subscripts(f: &mut fmt::Formatter<'_>, subs: &[Subscript]) -> fmt::Result {
    if subs.is_empty() {
        return Ok(());
    }
    f.write_char('[')?;
    for (i, s) in subs.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        write!(f, "{s}")?;
    }
    f.write_char(']')
}

impl fmt::Display for ComponentRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.parts.iter().enumerate() {
            if i > 0 {
                f.write_char('.')?;
            }
            f.write_str(&quote(&p.name))?;
            subscripts(f, &p.subscripts)?;
        }
        Ok(())
    }
}

fn list(f: &mut fmt::Formatter<'_>, items: &[Expr]) -> fmt::Result {
    for (i, e) in items.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        write!(f, "{e}")?;
    }
    Ok(())
}

fn iterators(f: &mut fmt::Formatter<'_>, its: &[(String, Expr)]) -> fmt::Result {
    for (i, (name, range)) in its.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        write!(f, "{} in {range}", quote(name))?;
    }
    Ok(())
}

fn call_args(f: &mut fmt::Formatter<'_>, args: &[Expr], named: &[(String, Expr)]) -> fmt::Result {
    f.write_char('(')?;
    list(f, args)?;
    for (i, (n, e)) in named.iter().enumerate() {
        if i > 0 || !args.is_empty() {
            f.write_str(", ")?;
        }
        write!(f, "{} = {e}", quote(n))?;
    }
    f.write_char(')')
}

fn function_name(name: &str, builtin: bool) -> String {
    if builtin {
        name.to_owned()
    } else {
        quote(name)
    }
}

impl Expr {
    fn child(&self, f: &mut fmt::Formatter<'_>, child: &Expr, min: u8) -> fmt::Result {
        let _ = self;
        if precedence(child) < min {
            write!(f, "({child})")
        } else {
            write!(f, "{child}")
        }
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expr::Integer(i) => write!(f, "{i}"),
            Expr::Real(r) => f.write_str(&real(*r)),
            Expr::Bool(b) => f.write_str(if *b { "true" } else { "false" }),
            Expr::String(s) => write!(f, "\"{s}\""),
            Expr::Ref(r) => write!(f, "{r}"),
            Expr::Iterator(name) => f.write_str(&quote(name)),
            Expr::EnumLiteral { ty, literal } => write!(f, "{}.{}", quote(ty), quote(literal)),
            Expr::Call {
                function,
                builtin,
                arguments,
                named,
            } => {
                f.write_str(&function_name(function, *builtin))?;
                call_args(f, arguments, named)
            }
            Expr::Reduction {
                function,
                element,
                iterators: its,
            } => {
                write!(f, "{function}({element} for ")?;
                iterators(f, its)?;
                f.write_char(')')
            }
            Expr::Comprehension {
                element,
                iterators: its,
            } => {
                write!(f, "{{{element} for ")?;
                iterators(f, its)?;
                f.write_char('}')
            }
            Expr::Unary { op, operand } => {
                match op {
                    UnaryOp::Not => f.write_str("not ")?,
                    other => f.write_str(other.symbol())?,
                }
                let min = if *op == UnaryOp::Not { 4 } else { 6 };
                self.child(f, operand, min)
            }
            Expr::Binary { op, lhs, rhs } => {
                let p = op.precedence();
                // Relations do not associate; power is not associative
                // either (MLS A.2.7), so both sides get parentheses there.
                let (l, r) = match op {
                    BinaryOp::Pow | BinaryOp::ElemPow => (p + 1, p + 1),
                    _ if p == 4 => (p + 1, p + 1),
                    _ => (p, p + 1),
                };
                self.child(f, lhs, l)?;
                write!(f, " {} ", op.symbol())?;
                self.child(f, rhs, r)
            }
            Expr::If {
                branches,
                else_value,
            } => {
                for (i, (c, v)) in branches.iter().enumerate() {
                    let kw = if i == 0 { "if" } else { " elseif" };
                    write!(f, "{kw} {c} then {v}")?;
                }
                write!(f, " else {else_value}")
            }
            Expr::Range { start, step, stop } => {
                self.child(f, start, 1)?;
                if let Some(step) = step {
                    f.write_str(":")?;
                    self.child(f, step, 1)?;
                }
                f.write_str(":")?;
                self.child(f, stop, 1)
            }
            Expr::Array(items) => {
                f.write_char('{')?;
                list(f, items)?;
                f.write_char('}')
            }
            Expr::Matrix(rows) => {
                f.write_char('[')?;
                for (i, row) in rows.iter().enumerate() {
                    if i > 0 {
                        f.write_str("; ")?;
                    }
                    list(f, row)?;
                }
                f.write_char(']')
            }
            Expr::Tuple(items) => {
                f.write_char('(')?;
                for (i, e) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    if let Some(e) = e {
                        write!(f, "{e}")?;
                    }
                }
                f.write_char(')')
            }
            Expr::Index {
                base,
                subscripts: subs,
            } => {
                write!(f, "({base})")?;
                subscripts(f, subs)
            }
            Expr::Member { base, member } => write!(f, "({base}).{}", quote(member)),
            Expr::End => f.write_str("end"),
            Expr::PartialApplication { function, named } => {
                write!(f, "function {}", quote(function))?;
                call_args(f, &[], named)
            }
        }
    }
}

impl fmt::Display for Type {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Type::Real => f.write_str("Real"),
            Type::Integer => f.write_str("Integer"),
            Type::Boolean => f.write_str("Boolean"),
            Type::String => f.write_str("String"),
            Type::Clock => f.write_str("Clock"),
            Type::Enumeration(n) if n == "StateSelect" || n == "AssertionLevel" => f.write_str(n),
            Type::Enumeration(n) | Type::Record(n) | Type::ExternalObject(n) => {
                f.write_str(&quote(n))
            }
        }
    }
}

fn indent(out: &mut String, level: usize) {
    for _ in 0..level {
        out.push_str("  ");
    }
}

fn description(out: &mut String, d: &Option<String>) {
    if let Some(d) = d {
        let _ = write!(out, " \"{d}\"");
    }
}

fn variable(out: &mut String, v: &Variable, level: usize) {
    indent(out, level);
    if v.protected {
        // Protected variables are marked per declaration below; Base
        // Modelica keeps one namespace, so only the keyword is dropped.
    }
    if v.is_final {
        out.push_str("final ");
    }
    match v.connector {
        Some(ConnectorKind::Flow) => out.push_str("flow "),
        Some(ConnectorKind::Stream) => out.push_str("stream "),
        None => {}
    }
    match v.variability {
        Variability::Constant => out.push_str("constant "),
        Variability::Parameter => out.push_str("parameter "),
        Variability::Discrete => out.push_str("discrete "),
        Variability::Continuous => {}
    }
    match v.causality {
        Causality::Input => out.push_str("input "),
        Causality::Output => out.push_str("output "),
        Causality::None => {}
    }
    let _ = write!(out, "{} {}", v.ty, quote(&v.name));
    if !v.dims.is_empty() {
        out.push('[');
        for (i, d) in v.dims.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            match d {
                Dim::Fixed(n) => {
                    let _ = write!(out, "{n}");
                }
                Dim::Expr(e) => {
                    let _ = write!(out, "{e}");
                }
                Dim::Colon => out.push(':'),
            }
        }
        out.push(']');
    }
    if !v.attributes.is_empty() {
        out.push('(');
        for (i, (n, e)) in v.attributes.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            let _ = write!(out, "{n} = {e}");
        }
        out.push(')');
    }
    if let Some(b) = &v.binding {
        let _ = write!(out, " = {b}");
    }
    description(out, &v.description);
    out.push_str(";\n");
}

fn equations(out: &mut String, eqs: &[Equation], level: usize) {
    for e in eqs {
        equation(out, e, level);
    }
}

fn equation(out: &mut String, e: &Equation, level: usize) {
    indent(out, level);
    match &e.kind {
        EquationKind::Simple { lhs, rhs } => {
            let _ = write!(out, "{lhs} = {rhs}");
        }
        EquationKind::For {
            iterators: its,
            body,
        } => {
            out.push_str("for ");
            let _ = write!(out, "{}", Iters(its));
            out.push_str(" loop\n");
            equations(out, body, level + 1);
            indent(out, level);
            out.push_str("end for");
        }
        EquationKind::If {
            branches,
            else_branch,
        } => {
            for (i, (c, body)) in branches.iter().enumerate() {
                if i > 0 {
                    indent(out, level);
                }
                let kw = if i == 0 { "if" } else { "elseif" };
                let _ = writeln!(out, "{kw} {c} then");
                equations(out, body, level + 1);
            }
            if !else_branch.is_empty() {
                indent(out, level);
                out.push_str("else\n");
                equations(out, else_branch, level + 1);
            }
            indent(out, level);
            out.push_str("end if");
        }
        EquationKind::When { branches } => {
            for (i, (c, body)) in branches.iter().enumerate() {
                if i > 0 {
                    indent(out, level);
                }
                let kw = if i == 0 { "when" } else { "elsewhen" };
                let _ = writeln!(out, "{kw} {c} then");
                equations(out, body, level + 1);
            }
            indent(out, level);
            out.push_str("end when");
        }
        EquationKind::Call {
            function,
            arguments,
            named,
        } => {
            let _ = write!(out, "{}", CallText(function, arguments, named));
        }
    }
    out.push_str(";\n");
}

struct Iters<'a>(&'a [(String, Expr)]);

impl fmt::Display for Iters<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        iterators(f, self.0)
    }
}

struct CallText<'a>(&'a str, &'a [Expr], &'a [(String, Expr)]);

impl fmt::Display for CallText<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Equation and statement calls are builtins (`assert`, `reinit`,
        // `terminate`) or functions with a qualified name.
        let builtin = !self.0.contains('.');
        f.write_str(&function_name(self.0, builtin))?;
        call_args(f, self.1, self.2)
    }
}

fn statements(out: &mut String, stmts: &[Statement], level: usize) {
    for s in stmts {
        statement(out, s, level);
    }
}

fn statement(out: &mut String, s: &Statement, level: usize) {
    indent(out, level);
    match &s.kind {
        StatementKind::Assignment { target, value } => {
            let _ = write!(out, "{target} := {value}");
        }
        StatementKind::MultiAssignment { targets, value } => {
            let _ = write!(out, "{} := {value}", Expr::Tuple(targets.clone()));
        }
        StatementKind::Call {
            function,
            arguments,
            named,
        } => {
            let _ = write!(out, "{}", CallText(function, arguments, named));
        }
        StatementKind::If {
            branches,
            else_branch,
        } => {
            for (i, (c, body)) in branches.iter().enumerate() {
                if i > 0 {
                    indent(out, level);
                }
                let kw = if i == 0 { "if" } else { "elseif" };
                let _ = writeln!(out, "{kw} {c} then");
                statements(out, body, level + 1);
            }
            if !else_branch.is_empty() {
                indent(out, level);
                out.push_str("else\n");
                statements(out, else_branch, level + 1);
            }
            indent(out, level);
            out.push_str("end if");
        }
        StatementKind::For {
            iterators: its,
            body,
        } => {
            let _ = writeln!(out, "for {} loop", Iters(its));
            statements(out, body, level + 1);
            indent(out, level);
            out.push_str("end for");
        }
        StatementKind::While { condition, body } => {
            let _ = writeln!(out, "while {condition} loop");
            statements(out, body, level + 1);
            indent(out, level);
            out.push_str("end while");
        }
        StatementKind::When { branches } => {
            for (i, (c, body)) in branches.iter().enumerate() {
                if i > 0 {
                    indent(out, level);
                }
                let kw = if i == 0 { "when" } else { "elsewhen" };
                let _ = writeln!(out, "{kw} {c} then");
                statements(out, body, level + 1);
            }
            indent(out, level);
            out.push_str("end when");
        }
        StatementKind::Break => out.push_str("break"),
        StatementKind::Return => out.push_str("return"),
    }
    out.push_str(";\n");
}

fn function(out: &mut String, func: &Function, level: usize) {
    indent(out, level);
    if func.impure {
        out.push_str("impure ");
    }
    let _ = writeln!(out, "function {}", quote(&func.name));
    let mut protected = false;
    for v in &func.variables {
        if v.protected && !protected {
            indent(out, level);
            out.push_str("protected\n");
            protected = true;
        }
        variable(out, v, level + 1);
    }
    for alg in &func.algorithms {
        indent(out, level);
        out.push_str("algorithm\n");
        statements(out, alg, level + 1);
    }
    if let Some(ext) = &func.external {
        indent(out, level + 1);
        out.push_str("external");
        if let Some(lang) = &ext.language {
            let _ = write!(out, " \"{lang}\"");
        }
        if let Some(name) = &ext.function {
            out.push(' ');
            if let Some(o) = &ext.output {
                let _ = write!(out, "{o} = ");
            }
            let _ = write!(out, "{name}(");
            for (i, a) in ext.arguments.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                let _ = write!(out, "{a}");
            }
            out.push(')');
        }
        if let Some(a) = &ext.annotation {
            let _ = write!(out, " {a}");
        }
        out.push_str(";\n");
    }
    if let Some(a) = &func.annotation {
        indent(out, level + 1);
        let _ = writeln!(out, "{a};");
    }
    indent(out, level);
    let _ = writeln!(out, "end {};", quote(&func.name));
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut out = String::new();
        let q = quote(&self.name);
        let _ = writeln!(out, "package {q}");
        for t in &self.types {
            match t {
                TypeDef::Enumeration { name, literals, .. } => {
                    let lits: Vec<String> = literals.iter().map(|l| quote(l)).collect();
                    let _ = writeln!(
                        out,
                        "  type {} = enumeration({});",
                        quote(name),
                        lits.join(", ")
                    );
                }
                TypeDef::Record { name, fields, .. } => {
                    let _ = writeln!(out, "  record {}", quote(name));
                    for v in fields {
                        variable(&mut out, v, 2);
                    }
                    let _ = writeln!(out, "  end {};", quote(name));
                }
            }
        }
        for func in &self.functions {
            function(&mut out, func, 1);
        }
        for c in &self.constants {
            variable(&mut out, c, 1);
        }
        let _ = write!(out, "  model {q}");
        description(&mut out, &self.description);
        out.push('\n');
        for v in &self.variables {
            variable(&mut out, v, 2);
        }
        for (initial, eqs) in [(true, &self.initial_equations), (false, &self.equations)] {
            if !eqs.is_empty() {
                let _ = writeln!(out, "  {}equation", if initial { "initial " } else { "" });
                equations(&mut out, eqs, 2);
            }
        }
        for (initial, algs) in [(true, &self.initial_algorithms), (false, &self.algorithms)] {
            for alg in algs {
                let _ = writeln!(out, "  {}algorithm", if initial { "initial " } else { "" });
                statements(&mut out, &alg.statements, 2);
            }
        }
        if let Some(a) = &self.annotation {
            let _ = writeln!(out, "    {a};");
        }
        let _ = writeln!(out, "  end {q};");
        let _ = writeln!(out, "end {q};");
        f.write_str(&out)
    }
}
