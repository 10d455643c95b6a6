//! The `onnx` target's two halves: [`nodes`], the `onnx` filter that
//! turns an expression into nodes of the ONNX textual syntax (the syntax
//! `onnx.parser.parse_model` reads), and [`encode`], which turns the text
//! the template renders into the binary `ModelProto` (protobuf) that
//! runtimes load.
//!
//! Why text first: the graph's structure (its inputs `t`, `x`, `u`, `p`, the
//! split of each vector into scalars, the concatenation into `xdot`) stays
//! in `templates/onnx/`, readable and editable like every other target;
//! the encoder is a small protobuf writer for the handful of messages an
//! ONNX file needs (`ModelProto`, `GraphProto`, `NodeProto`,
//! `AttributeProto`, `TensorProto`, `ValueInfoProto`), so no protobuf crate
//! or Python is needed to get a real `.onnx` file.
//!
//! Every value is a `double[1]` tensor (or `bool[1]` for conditions), so
//! the graph computes in the same precision as the native evaluation.
//! onnxruntime has no double kernel for `Tan`, `Asin`, `Acos`, `Atan`,
//! `Sinh` and `Cosh`: those are composed from ops that have one (`tan` =
//! `sin / cos`; `cosh`, `sinh` from `Exp` and `Tanh`; the inverse
//! functions as `atan2`, seeded in single precision and refined by two
//! Newton steps on `x sin(θ) - y cos(θ) = 0` in double precision), so the
//! file runs in onnxruntime and in any runtime that follows the standard.

use crate::context::TableInfo;
use crate::expr::{Bin, Builtin, Expr};
use crate::function::{FunctionBody, FunctionInfo};
use causa_ir::solve::{self, BinaryOp, CmpOp, FnExpr, FnStmt, UnaryOp};
use std::collections::HashMap;
use std::fmt::Write;

/// The kind of a tensor an expression yields.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Num,
    Bool,
}

struct Emitter<'a> {
    out: &'a str,
    k: usize,
    text: String,
    /// The variables read under another name (an algebraic loop's unknowns
    /// inside its Newton body): identifier → tensor name.
    rename: &'a dyn Fn(&str) -> Option<String>,
    /// The table objects (context 1.7 `tables`) the lookups read.
    tables: &'a [TableInfo],
    /// The compiled functions (context 1.7 `functions`) the calls inline.
    functions: &'a [FunctionInfo],
    /// The outputs of the calls inlined so far, by callee, arguments and
    /// `live`, per graph scope (a `Loop` body's values are not visible
    /// outside it; the enclosing scopes' are).
    calls: Vec<HashMap<String, Vec<V>>>,
}

const DOUBLE: i64 = 11;
const FLOAT: i64 = 1;
const BOOL: i64 = 9;

/// The nodes (one per line, two spaces of indentation) computing the
/// `double[1]` tensor `out` from `e`. Variables are tensors named by
/// their identifier (`time` for `time`, `der_<x>` for `der(x)`; `pre(v)`
/// reads `v`: outside an event iteration it is `v`), which the template
/// binds; temporaries are `_<out>_<k>`
/// (identifiers never start with `_`, see CONTEXT.md). At a point of the
/// right-hand side `sample(...)` and `initial()` are false (no time event
/// is being iterated, the initialization is over: MLS 16.5.1, 3.7.5), as in
/// the Python targets' `f`.
pub fn nodes(e: &Expr, out: &str) -> Result<String, String> {
    nodes_renamed(e, out, &|_| None, &[], &[])
}

/// [`nodes`] with the variables for which `rename` gives a name read as
/// that tensor (a variable, `der(x)` or `pre(v)`, by its identifier),
/// the table lookups in the objects `tables` and the calls of the
/// compiled `functions` (context 1.7).
pub fn nodes_renamed(
    e: &Expr,
    out: &str,
    rename: &dyn Fn(&str) -> Option<String>,
    tables: &[TableInfo],
    functions: &[FunctionInfo],
) -> Result<String, String> {
    let mut em = Emitter {
        out,
        k: 0,
        text: String::new(),
        rename,
        tables,
        functions,
        calls: vec![HashMap::new()],
    };
    let v = em.num(e)?;
    // The last node computed `v`: it is renamed `out`, unless `v` is a
    // name bound elsewhere (a variable), which `out` copies.
    let last = em.text.rfind("\n  ").map_or(0, |i| i + 1);
    if v.starts_with('_') && em.text[last..].starts_with(&format!("  {v} = ")) {
        em.text.replace_range(last + 2..last + 2 + v.len(), out);
    } else {
        em.node(out, "Identity", "", &[&v]);
    }
    Ok(em.text)
}

impl Emitter<'_> {
    fn tmp(&mut self) -> String {
        self.k += 1;
        format!("_{}_{}", self.out, self.k)
    }

    fn node(&mut self, out: &str, op: &str, attrs: &str, ins: &[&str]) {
        let _ = writeln!(self.text, "  {out} = {op}{attrs} ({})", ins.join(", "));
    }

    /// A new temporary holding `op(ins)`.
    fn op(&mut self, op: &str, attrs: &str, ins: &[&str]) -> String {
        let t = self.tmp();
        self.node(&t, op, attrs, ins);
        t
    }

    fn constant(&mut self, v: f64) -> String {
        if v.is_finite() {
            let attrs = format!(" <value = double[1] {{{v:?}}}>");
            self.op("Constant", &attrs, &[])
        } else {
            // The textual syntax has no literal for these: 1/0, -1/0, 0/0.
            let num = self.constant(if v.is_nan() { 0.0 } else { v.signum() });
            let zero = self.constant(0.0);
            self.op("Div", "", &[&num, &zero])
        }
    }

    fn cast(&mut self, v: &str, to: i64) -> String {
        self.op("Cast", &format!(" <to = {to}>"), &[v])
    }

    fn num(&mut self, e: &Expr) -> Result<String, String> {
        let (v, kind) = self.emit(e)?;
        Ok(match kind {
            Kind::Num => v,
            Kind::Bool => self.cast(&v, DOUBLE),
        })
    }

    fn boolean(&mut self, e: &Expr) -> Result<String, String> {
        let (v, kind) = self.emit(e)?;
        Ok(match kind {
            Kind::Bool => v,
            Kind::Num => self.cast(&v, BOOL),
        })
    }

    fn emit(&mut self, e: &Expr) -> Result<(String, Kind), String> {
        Ok(match e {
            Expr::Number { value } => (self.constant(*value), Kind::Num),
            Expr::Bool { value } => {
                let attrs = format!(" <value = bool[1] {{{}}}>", u8::from(*value));
                (self.op("Constant", &attrs, &[]), Kind::Bool)
            }
            Expr::Var { ident, .. } | Expr::Der { ident, .. } => (
                (self.rename)(ident).unwrap_or_else(|| ident.clone()),
                Kind::Num,
            ),
            Expr::Pre { ident, .. } => {
                // Outside an event iteration pre(v) is v (the Python
                // targets' f binds dp = d, pre(x) = x, and pre(a) of an
                // algebraic its value at dp).
                let v = ident.strip_prefix("pre_").unwrap_or(ident);
                ((self.rename)(v).unwrap_or_else(|| v.to_owned()), Kind::Num)
            }
            Expr::Time => ("time".to_owned(), Kind::Num),
            Expr::Neg { arg } => {
                let a = self.num(arg)?;
                (self.op("Neg", "", &[&a]), Kind::Num)
            }
            Expr::Not { arg } => {
                let a = self.boolean(arg)?;
                (self.op("Not", "", &[&a]), Kind::Bool)
            }
            Expr::Binary { bin, lhs, rhs } => self.binary(*bin, lhs, rhs)?,
            Expr::Held { relation, .. } => self.emit(relation)?,
            Expr::If {
                condition,
                then,
                otherwise,
            } => {
                let c = self.boolean(condition)?;
                let (a, ka) = self.emit(then)?;
                let (b, kb) = self.emit(otherwise)?;
                if ka == Kind::Bool && kb == Kind::Bool {
                    (self.op("Where", "", &[&c, &a, &b]), Kind::Bool)
                } else {
                    let a = if ka == Kind::Bool {
                        self.cast(&a, DOUBLE)
                    } else {
                        a
                    };
                    let b = if kb == Kind::Bool {
                        self.cast(&b, DOUBLE)
                    } else {
                        b
                    };
                    (self.op("Where", "", &[&c, &a, &b]), Kind::Num)
                }
            }
            Expr::Call {
                function: Builtin::NoEvent,
                args,
            } if args.len() == 1 => self.emit(&args[0])?,
            Expr::Call {
                function: Builtin::Sample | Builtin::Initial,
                ..
            } => {
                let attrs = " <value = bool[1] {0}>";
                (self.op("Constant", attrs, &[]), Kind::Bool)
            }
            Expr::Call { function, args } => (self.call(*function, args)?, Kind::Num),
            Expr::Table {
                function,
                table,
                args,
            } => (self.table(function, *table, args)?, Kind::Num),
            Expr::Function {
                function,
                output,
                args,
                ..
            } => (self.function(*function, *output, args)?, Kind::Num),
        })
    }

    fn binary(&mut self, bin: Bin, lhs: &Expr, rhs: &Expr) -> Result<(String, Kind), String> {
        let arith = |b| match b {
            Bin::Add => Some("Add"),
            Bin::Sub => Some("Sub"),
            Bin::Mul => Some("Mul"),
            Bin::Div => Some("Div"),
            Bin::Pow => Some("Pow"),
            _ => None,
        };
        if let Some(op) = arith(bin) {
            let a = self.num(lhs)?;
            let b = self.num(rhs)?;
            return Ok((self.op(op, "", &[&a, &b]), Kind::Num));
        }
        if matches!(bin, Bin::And | Bin::Or) {
            let a = self.boolean(lhs)?;
            let b = self.boolean(rhs)?;
            let op = if bin == Bin::And { "And" } else { "Or" };
            return Ok((self.op(op, "", &[&a, &b]), Kind::Bool));
        }
        let a = self.num(lhs)?;
        let b = self.num(rhs)?;
        let op = match bin {
            Bin::Lt => "Less",
            Bin::Le => "LessOrEqual",
            Bin::Gt => "Greater",
            Bin::Ge => "GreaterOrEqual",
            _ => "Equal",
        };
        let r = self.op(op, "", &[&a, &b]);
        Ok(if bin == Bin::Ne {
            (self.op("Not", "", &[&r]), Kind::Bool)
        } else {
            (r, Kind::Bool)
        })
    }

    fn call(&mut self, f: Builtin, args: &[Expr]) -> Result<String, String> {
        let mut a = Vec::new();
        for e in args {
            a.push(self.num(e)?);
        }
        let arg = |i: usize| -> Result<&str, String> {
            a.get(i)
                .map(String::as_str)
                .ok_or_else(|| format!("`{}` without argument {}", f.name(), i + 1))
        };
        let direct = |f| match f {
            Builtin::Sin => Some("Sin"),
            Builtin::Cos => Some("Cos"),
            Builtin::Tanh => Some("Tanh"),
            Builtin::Exp => Some("Exp"),
            Builtin::Log => Some("Log"),
            Builtin::Sqrt => Some("Sqrt"),
            Builtin::Abs => Some("Abs"),
            Builtin::Sign => Some("Sign"),
            Builtin::Floor => Some("Floor"),
            Builtin::Ceil => Some("Ceil"),
            _ => None,
        };
        if let Some(op) = direct(f) {
            let x = arg(0)?.to_owned();
            return Ok(self.op(op, "", &[&x]));
        }
        Ok(match f {
            Builtin::Min | Builtin::Max => {
                let (x, y) = (arg(0)?.to_owned(), arg(1)?.to_owned());
                self.op(if f == Builtin::Min { "Min" } else { "Max" }, "", &[&x, &y])
            }
            Builtin::Tan => {
                let x = arg(0)?.to_owned();
                let s = self.op("Sin", "", &[&x]);
                let c = self.op("Cos", "", &[&x]);
                self.op("Div", "", &[&s, &c])
            }
            Builtin::Log10 => {
                let x = arg(0)?.to_owned();
                let l = self.op("Log", "", &[&x]);
                let ln10 = self.constant(std::f64::consts::LN_10);
                self.op("Div", "", &[&l, &ln10])
            }
            Builtin::Cosh => {
                // (e^x + e^-x) / 2: no cancellation.
                let x = arg(0)?.to_owned();
                let (ep, em) = self.exp_pair(&x);
                let s = self.op("Add", "", &[&ep, &em]);
                let half = self.constant(0.5);
                self.op("Mul", "", &[&s, &half])
            }
            Builtin::Sinh => {
                // |x| < 1: 2 t / (1 - t^2) with t = tanh(x/2), which keeps
                // the relative precision of small x; else (e^x - e^-x) / 2.
                let x = arg(0)?.to_owned();
                let half = self.constant(0.5);
                let hx = self.op("Mul", "", &[&x, &half]);
                let t = self.op("Tanh", "", &[&hx]);
                let tt = self.op("Mul", "", &[&t, &t]);
                let one = self.constant(1.0);
                let den = self.op("Sub", "", &[&one, &tt]);
                let two = self.constant(2.0);
                let num = self.op("Mul", "", &[&two, &t]);
                let small = self.op("Div", "", &[&num, &den]);
                let (ep, em) = self.exp_pair(&x);
                let d = self.op("Sub", "", &[&ep, &em]);
                let large = self.op("Mul", "", &[&d, &half]);
                let ax = self.op("Abs", "", &[&x]);
                let c = self.op("Less", "", &[&ax, &one]);
                self.op("Where", "", &[&c, &small, &large])
            }
            Builtin::Atan => {
                let x = arg(0)?.to_owned();
                let one = self.constant(1.0);
                self.atan2(&x, &one)
            }
            Builtin::Atan2 => {
                let (y, x) = (arg(0)?.to_owned(), arg(1)?.to_owned());
                self.atan2(&y, &x)
            }
            Builtin::Asin | Builtin::Acos => {
                // sqrt((1 - x)(1 + x)): 1 - x is exact near |x| = 1.
                let x = arg(0)?.to_owned();
                let one = self.constant(1.0);
                let a = self.op("Sub", "", &[&one, &x]);
                let b = self.op("Add", "", &[&one, &x]);
                let ab = self.op("Mul", "", &[&a, &b]);
                let c = self.op("Sqrt", "", &[&ab]);
                if f == Builtin::Asin {
                    self.atan2(&x, &c)
                } else {
                    self.atan2(&c, &x)
                }
            }
            _ => return Err(format!("`{}`", f.name())),
        })
    }

    fn exp_pair(&mut self, x: &str) -> (String, String) {
        let ep = self.op("Exp", "", &[x]);
        let nx = self.op("Neg", "", &[x]);
        let em = self.op("Exp", "", &[&nx]);
        (ep, em)
    }

    /// atan2(y, x) in double precision, with C's signed zeros: a
    /// single-precision seed (`Atan` of `y / x`, moved to the quadrant of
    /// `(x, y)`; exact on the axes), then Newton steps on
    /// g(θ) = x sin θ - y cos θ, whose derivative x cos θ + y sin θ is
    /// hypot(x, y) at the root: each step squares the error, so two take
    /// the seed's 1e-7 below double rounding.
    fn atan2(&mut self, y: &str, x: &str) -> String {
        let q = self.op("Div", "", &[y, x]);
        let qf = self.cast(&q, FLOAT);
        let af = self.op("Atan", "", &[&qf]);
        let a = self.cast(&af, DOUBLE);
        let zero = self.constant(0.0);
        // The sign bits: 1/y > 0 for y > 0 and +0, < 0 for y < 0 and -0.
        let ry = self.op("Reciprocal", "", &[y]);
        let ypos = self.op("Greater", "", &[&ry, &zero]);
        let rx = self.op("Reciprocal", "", &[x]);
        let xneg = self.op("Less", "", &[&rx, &zero]);
        let xzero = self.op("Equal", "", &[x, &zero]);
        let yzero = self.op("Equal", "", &[y, &zero]);
        let pi = self.constant(std::f64::consts::PI);
        let mpi = self.constant(-std::f64::consts::PI);
        let pi_y = self.op("Where", "", &[&ypos, &pi, &mpi]);
        let half = self.constant(std::f64::consts::FRAC_PI_2);
        let mhalf = self.constant(-std::f64::consts::FRAC_PI_2);
        let half_y = self.op("Where", "", &[&ypos, &half, &mhalf]);
        let mzero = self.constant(-0.0);
        let zero_y = self.op("Where", "", &[&ypos, &zero, &mzero]);
        let origin = self.op("Where", "", &[&xneg, &pi_y, &zero_y]);
        let axis = self.op("Where", "", &[&yzero, &origin, &half_y]);
        let corr = self.op("Where", "", &[&xneg, &pi_y, &zero]);
        let general = self.op("Add", "", &[&a, &corr]);
        let mut th = self.op("Where", "", &[&xzero, &axis, &general]);
        for _ in 0..2 {
            let s = self.op("Sin", "", &[&th]);
            let c = self.op("Cos", "", &[&th]);
            let xs = self.op("Mul", "", &[x, &s]);
            let yc = self.op("Mul", "", &[y, &c]);
            let g = self.op("Sub", "", &[&xs, &yc]);
            let xc = self.op("Mul", "", &[x, &c]);
            let ys = self.op("Mul", "", &[y, &s]);
            let gp = self.op("Add", "", &[&xc, &ys]);
            let step = self.op("Div", "", &[&g, &gp]);
            // At the origin g = g' = 0: no step.
            let flat = self.op("Equal", "", &[&gp, &zero]);
            let step = self.op("Where", "", &[&flat, &zero, &step]);
            th = self.op("Sub", "", &[&th, &step]);
        }
        th
    }
}

// ───────────────────────────── the encoder ─────────────────────────────

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Ident(String),
    Str(String),
    Num(String),
    Punct(&'static str),
}

fn lex(text: &str) -> Result<Vec<(Tok, usize)>, String> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut line = 1;
    while i < b.len() {
        let c = b[i];
        if c == b'\n' {
            line += 1;
            i += 1;
        } else if c.is_ascii_whitespace() {
            i += 1;
        } else if c == b'#' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c == b'=' && b.get(i + 1) == Some(&b'>') {
            out.push((Tok::Punct("=>"), line));
            i += 2;
        } else if let Some(p) = ["<", ">", "(", ")", "{", "}", "[", "]", ",", ":", "="]
            .iter()
            .find(|p| p.as_bytes()[0] == c)
        {
            out.push((Tok::Punct(p), line));
            i += 1;
        } else if c == b'"' {
            let mut s = String::new();
            i += 1;
            let start = i;
            let mut chars = text[start..].char_indices();
            loop {
                let Some((k, ch)) = chars.next() else {
                    return Err(format!("line {line}: unterminated string"));
                };
                match ch {
                    '"' => {
                        i = start + k + 1;
                        break;
                    }
                    '\\' => match chars.next() {
                        Some((_, 'n')) => s.push('\n'),
                        Some((_, 't')) => s.push('\t'),
                        Some((_, e)) => s.push(e),
                        None => return Err(format!("line {line}: unterminated string")),
                    },
                    '\n' => return Err(format!("line {line}: newline in a string")),
                    ch => s.push(ch),
                }
            }
            out.push((Tok::Str(s), line));
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            out.push((Tok::Ident(text[start..i].to_owned()), line));
        } else if c.is_ascii_digit() || c == b'-' || c == b'+' || c == b'.' {
            let start = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_alphanumeric()
                    || b[i] == b'.'
                    || ((b[i] == b'-' || b[i] == b'+') && matches!(b[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((Tok::Num(text[start..i].to_owned()), line));
        } else {
            return Err(format!("line {line}: unexpected `{}`", c as char));
        }
    }
    Ok(out)
}

struct Parser {
    toks: Vec<(Tok, usize)>,
    pos: usize,
}

impl Parser {
    fn line(&self) -> usize {
        self.toks
            .get(self.pos)
            .or(self.toks.last())
            .map_or(0, |t| t.1)
    }

    fn err<T>(&self, what: &str) -> Result<T, String> {
        Err(format!("line {}: expected {what}", self.line()))
    }

    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|t| &t.0)
    }

    fn at(&self, p: &str) -> bool {
        matches!(self.peek(), Some(Tok::Punct(q)) if *q == p)
    }

    fn eat(&mut self, p: &str) -> bool {
        let yes = self.at(p);
        if yes {
            self.pos += 1;
        }
        yes
    }

    fn expect(&mut self, p: &str) -> Result<(), String> {
        if self.eat(p) {
            Ok(())
        } else {
            self.err(&format!("`{p}`"))
        }
    }

    fn ident(&mut self) -> Result<String, String> {
        match self.peek() {
            Some(Tok::Ident(s)) => {
                let s = s.clone();
                self.pos += 1;
                Ok(s)
            }
            _ => self.err("a name"),
        }
    }

    fn string(&mut self) -> Result<String, String> {
        match self.peek() {
            Some(Tok::Str(s)) => {
                let s = s.clone();
                self.pos += 1;
                Ok(s)
            }
            _ => self.err("a string"),
        }
    }

    fn number(&mut self) -> Result<String, String> {
        match self.peek() {
            Some(Tok::Num(s)) => {
                let s = s.clone();
                self.pos += 1;
                Ok(s)
            }
            _ => self.err("a number"),
        }
    }

    fn int(&mut self) -> Result<i64, String> {
        let s = self.number()?;
        s.parse()
            .map_err(|_| format!("line {}: `{s}` is not an integer", self.line()))
    }

    /// `double[2, 3]`, `bool[1]`, `bool` (a scalar): (element type, dims,
    /// none for a scalar).
    fn tensor_type(&mut self) -> Result<(i64, Option<Vec<i64>>), String> {
        let ty = self.ident()?;
        let elem = element_type(&ty)
            .ok_or_else(|| format!("line {}: unknown element type `{ty}`", self.line()))?;
        if !self.eat("[") {
            return Ok((elem, None));
        }
        let mut dims = Vec::new();
        if !self.at("]") {
            loop {
                dims.push(self.int()?);
                if !self.eat(",") {
                    break;
                }
            }
        }
        self.expect("]")?;
        Ok((elem, Some(dims)))
    }

    fn value_infos(&mut self) -> Result<Vec<Vec<u8>>, String> {
        self.expect("(")?;
        let mut out = Vec::new();
        if !self.at(")") {
            loop {
                let (elem, dims) = self.tensor_type()?;
                let name = self.ident()?;
                // No shape written is a scalar, as `onnx.parser` reads it.
                out.push(value_info(&name, elem, &dims.unwrap_or_default()));
                if !self.eat(",") {
                    break;
                }
            }
        }
        self.expect(")")?;
        Ok(out)
    }

    fn attribute(&mut self) -> Result<Vec<u8>, String> {
        let name = self.ident()?;
        self.expect("=")?;
        let mut a = Vec::new();
        put_str(&mut a, 1, &name);
        match self.peek() {
            Some(Tok::Num(s)) => {
                let s = s.clone();
                self.pos += 1;
                if let Ok(i) = s.parse::<i64>() {
                    put_varint_field(&mut a, 3, i as u64);
                    put_varint_field(&mut a, 20, 2);
                } else {
                    let f: f32 = s
                        .parse()
                        .map_err(|_| format!("line {}: bad number `{s}`", self.line()))?;
                    put_key(&mut a, 2, 5);
                    a.extend_from_slice(&f.to_le_bytes());
                    put_varint_field(&mut a, 20, 1);
                }
            }
            Some(Tok::Str(_)) => {
                let s = self.string()?;
                put_str(&mut a, 4, &s);
                put_varint_field(&mut a, 20, 3);
            }
            Some(Tok::Ident(ty)) if element_type(ty).is_some() => {
                let t = self.tensor()?;
                put_bytes(&mut a, 5, &t);
                put_varint_field(&mut a, 20, 4);
            }
            Some(Tok::Ident(_)) => {
                // A graph (a `Loop`'s body): `name (inputs) => (outputs) {…}`.
                let g = self.graph()?;
                put_bytes(&mut a, 6, &g);
                put_varint_field(&mut a, 20, 5);
            }
            _ => return self.err("an attribute value"),
        }
        Ok(a)
    }

    /// `double[1] {2.5}`.
    fn tensor(&mut self) -> Result<Vec<u8>, String> {
        let (elem, dims) = self.tensor_type()?;
        let dims = dims.unwrap_or_default();
        self.expect("{")?;
        let mut values = Vec::new();
        if !self.at("}") {
            loop {
                values.push(self.number()?);
                if !self.eat(",") {
                    break;
                }
            }
        }
        self.expect("}")?;
        let count: i64 = dims.iter().product();
        if count != values.len() as i64 {
            return Err(format!(
                "line {}: {} values for a tensor of {count}",
                self.line(),
                values.len()
            ));
        }
        let mut t = Vec::new();
        for d in &dims {
            put_varint_field(&mut t, 1, *d as u64);
        }
        put_varint_field(&mut t, 2, elem as u64);
        // An empty name, written out as `onnx.parser` does.
        put_str(&mut t, 8, "");
        let bad = |s: &str| format!("line {}: bad tensor value `{s}`", self.line());
        match elem {
            DOUBLE => {
                let mut packed = Vec::new();
                for s in &values {
                    let v: f64 = s.parse().map_err(|_| bad(s))?;
                    packed.extend_from_slice(&v.to_le_bytes());
                }
                put_bytes(&mut t, 10, &packed);
            }
            FLOAT => {
                let mut packed = Vec::new();
                for s in &values {
                    let v: f32 = s.parse().map_err(|_| bad(s))?;
                    packed.extend_from_slice(&v.to_le_bytes());
                }
                put_bytes(&mut t, 4, &packed);
            }
            _ => {
                // bool, int32 in int32_data; int64 in int64_data.
                let field = if elem == 7 { 7 } else { 5 };
                let mut packed = Vec::new();
                for s in &values {
                    let v: i64 = s.parse().map_err(|_| bad(s))?;
                    put_varint(&mut packed, v as u64);
                }
                put_bytes(&mut t, field, &packed);
            }
        }
        Ok(t)
    }

    /// `name (inputs) => (outputs) { nodes }`: a `GraphProto`.
    fn graph(&mut self) -> Result<Vec<u8>, String> {
        let name = self.ident()?;
        let inputs = self.value_infos()?;
        self.expect("=>")?;
        let outputs = self.value_infos()?;
        self.expect("{")?;
        let mut graph = Vec::new();
        while !self.at("}") {
            if self.peek().is_none() {
                return self.err("`}`");
            }
            let n = self.node()?;
            put_bytes(&mut graph, 1, &n);
        }
        self.expect("}")?;
        put_str(&mut graph, 2, &name);
        for i in &inputs {
            put_bytes(&mut graph, 11, i);
        }
        for o in &outputs {
            put_bytes(&mut graph, 12, o);
        }
        Ok(graph)
    }

    fn node(&mut self) -> Result<Vec<u8>, String> {
        let mut outputs = vec![self.ident()?];
        while self.eat(",") {
            outputs.push(self.ident()?);
        }
        self.expect("=")?;
        let op = self.ident()?;
        let mut attrs = Vec::new();
        if self.eat("<") {
            loop {
                attrs.push(self.attribute()?);
                if !self.eat(",") {
                    break;
                }
            }
            self.expect(">")?;
        }
        self.expect("(")?;
        let mut inputs = Vec::new();
        if !self.at(")") {
            loop {
                inputs.push(self.ident()?);
                if !self.eat(",") {
                    break;
                }
            }
        }
        self.expect(")")?;
        let mut n = Vec::new();
        for i in &inputs {
            put_str(&mut n, 1, i);
        }
        for o in &outputs {
            put_str(&mut n, 2, o);
        }
        put_str(&mut n, 3, &outputs[0]);
        put_str(&mut n, 4, &op);
        for a in &attrs {
            put_bytes(&mut n, 5, a);
        }
        // The default domain, written out as `onnx.parser` does.
        put_str(&mut n, 7, "");
        Ok(n)
    }
}

/// Encodes a model in the ONNX textual syntax into a binary `ModelProto`.
/// Reads the subset the `onnx` template writes: the header keys
/// `ir_version`, `opset_import`, `producer_name`, `producer_version`,
/// `doc_string` and `metadata_props`; one graph with typed inputs and
/// outputs; nodes with integer, float, string and tensor attributes.
pub fn encode(text: &str) -> Result<Vec<u8>, String> {
    let mut p = Parser {
        toks: lex(text)?,
        pos: 0,
    };
    let mut model = Vec::new();
    let mut opsets = Vec::new();
    let mut tail = Vec::new();
    p.expect("<")?;
    loop {
        let key = p.ident()?;
        p.expect(":")?;
        match key.as_str() {
            "ir_version" => {
                let v = p.int()?;
                put_varint_field(&mut model, 1, v as u64);
            }
            "opset_import" | "metadata_props" => {
                p.expect("[")?;
                loop {
                    let k = p.string()?;
                    p.expect(":")?;
                    let mut entry = Vec::new();
                    if key == "opset_import" {
                        let v = p.int()?;
                        put_str(&mut entry, 1, &k);
                        put_varint_field(&mut entry, 2, v as u64);
                        opsets.push(entry);
                    } else {
                        let v = p.string()?;
                        put_str(&mut entry, 1, &k);
                        put_str(&mut entry, 2, &v);
                        put_bytes(&mut tail, 14, &entry);
                    }
                    if !p.eat(",") {
                        break;
                    }
                }
                p.expect("]")?;
            }
            "producer_name" | "producer_version" | "doc_string" => {
                let s = p.string()?;
                let field = match key.as_str() {
                    "producer_name" => 2,
                    "producer_version" => 3,
                    _ => 6,
                };
                put_str(&mut model, field, &s);
            }
            _ => return Err(format!("line {}: unknown header key `{key}`", p.line())),
        }
        if !p.eat(",") {
            break;
        }
    }
    p.expect(">")?;
    let graph = p.graph()?;
    if p.peek().is_some() {
        return p.err("the end of the text");
    }
    put_bytes(&mut model, 7, &graph);
    for o in &opsets {
        put_bytes(&mut model, 8, o);
    }
    model.extend_from_slice(&tail);
    Ok(model)
}

fn element_type(name: &str) -> Option<i64> {
    Some(match name {
        "float" => FLOAT,
        "double" => DOUBLE,
        "bool" => BOOL,
        "int64" => 7,
        "int32" => 6,
        _ => return None,
    })
}

/// A `ValueInfoProto`: a tensor of `elem` of the shape `dims`.
fn value_info(name: &str, elem: i64, dims: &[i64]) -> Vec<u8> {
    let mut tensor = Vec::new();
    put_varint_field(&mut tensor, 1, elem as u64);
    let mut shape = Vec::new();
    for d in dims {
        let mut dim = Vec::new();
        put_varint_field(&mut dim, 1, *d as u64);
        put_bytes(&mut shape, 1, &dim);
    }
    put_bytes(&mut tensor, 2, &shape);
    let mut ty = Vec::new();
    put_bytes(&mut ty, 1, &tensor);
    let mut v = Vec::new();
    put_str(&mut v, 1, name);
    put_bytes(&mut v, 2, &ty);
    v
}

fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn put_key(out: &mut Vec<u8>, field: u32, wire: u32) {
    put_varint(out, u64::from(field << 3 | wire));
}

fn put_varint_field(out: &mut Vec<u8>, field: u32, v: u64) {
    put_key(out, field, 0);
    put_varint(out, v);
}

fn put_bytes(out: &mut Vec<u8>, field: u32, bytes: &[u8]) {
    put_key(out, field, 2);
    put_varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

fn put_str(out: &mut Vec<u8>, field: u32, s: &str) {
    put_bytes(out, field, s.as_bytes());
}

/// A string literal of the ONNX textual syntax.
pub fn quote(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

// ───────────────────────────── tables ─────────────────────────────

/// A number the table lookups compute: known at code generation (the
/// table's data and what follows from it alone) or a `double[1]` tensor.
#[derive(Clone, Debug)]
enum V {
    C(f64),
    T(String),
}

/// A condition: known at code generation or a `bool[1]` tensor.
#[derive(Clone, Debug)]
enum B {
    C(bool),
    T(String),
}

/// A segment's index: known, or an `int64[1]` tensor.
#[derive(Clone, Debug)]
enum I {
    C(usize),
    T(String),
}

/// The double-precision maximum, `nextTimeEvent` without a next event.
const DBL_MAX: f64 = f64::MAX;

impl Emitter<'_> {
    fn tensor_of(&mut self, v: &V) -> String {
        match v {
            V::C(x) => self.constant(*x),
            V::T(s) => s.clone(),
        }
    }

    /// `a op b` (Add, Sub, Mul, Div, Max, Min), folded when both are known
    /// (the same double operation as the graph's).
    fn arith(&mut self, op: &str, a: &V, b: &V) -> V {
        if let (V::C(x), V::C(y)) = (a, b) {
            return V::C(match op {
                "Add" => x + y,
                "Sub" => x - y,
                "Mul" => x * y,
                "Div" => x / y,
                "Max" => x.max(*y),
                _ => x.min(*y),
            });
        }
        let (x, y) = (self.tensor_of(a), self.tensor_of(b));
        V::T(self.op(op, "", &[&x, &y]))
    }

    fn unary(&mut self, op: &str, a: &V) -> V {
        match a {
            V::C(x) => V::C(match op {
                "Floor" => x.floor(),
                "Ceil" => x.ceil(),
                _ => x.abs(),
            }),
            V::T(s) => {
                let s = s.clone();
                V::T(self.op(op, "", &[&s]))
            }
        }
    }

    /// `a op b` for Less, LessOrEqual, Greater, GreaterOrEqual.
    fn compare(&mut self, op: &str, a: &V, b: &V) -> B {
        if let (V::C(x), V::C(y)) = (a, b) {
            return B::C(match op {
                "Less" => x < y,
                "LessOrEqual" => x <= y,
                "Greater" => x > y,
                _ => x >= y,
            });
        }
        let (x, y) = (self.tensor_of(a), self.tensor_of(b));
        B::T(self.op(op, "", &[&x, &y]))
    }

    fn choose(&mut self, c: &B, a: &V, b: &V) -> V {
        match c {
            B::C(true) => a.clone(),
            B::C(false) => b.clone(),
            B::T(c) => {
                let c = c.clone();
                let (x, y) = (self.tensor_of(a), self.tensor_of(b));
                V::T(self.op("Where", "", &[&c, &x, &y]))
            }
        }
    }

    fn logic(&mut self, and: bool, a: &B, b: &B) -> B {
        match (a, b) {
            (B::C(x), other) | (other, B::C(x)) => {
                if *x == and {
                    other.clone()
                } else {
                    B::C(*x)
                }
            }
            (B::T(x), B::T(y)) => {
                let (x, y) = (x.clone(), y.clone());
                B::T(self.op(if and { "And" } else { "Or" }, "", &[&x, &y]))
            }
        }
    }

    /// The piece of `sel` among the sorted `bounds`: `i` where
    /// `bounds[i-1] <= sel < bounds[i]` (strict: `bounds[i-1] < sel <=
    /// bounds[i]`), the number of bounds at or below (below) `sel`.
    fn piece(&mut self, sel: &V, bounds: &[f64], strict: bool) -> I {
        if bounds.is_empty() {
            return I::C(0);
        }
        if let V::C(s) = sel {
            let past = |b: &&f64| if strict { **b < *s } else { **b <= *s };
            return I::C(bounds.iter().filter(past).count());
        }
        let b = self.doubles(bounds);
        let s = self.tensor_of(sel);
        let op = if strict { "Less" } else { "LessOrEqual" };
        let past = self.op(op, "", &[&b, &s]);
        let ints = self.cast(&past, 7);
        I::T(self.op("ReduceSum", " <keepdims = 1>", &[&ints]))
    }

    fn doubles(&mut self, values: &[f64]) -> String {
        let mut text = String::new();
        for (i, v) in values.iter().enumerate() {
            let _ = write!(text, "{}{v:?}", if i > 0 { ", " } else { "" });
        }
        if values.iter().all(|v| v.is_finite()) {
            let attrs = format!(" <value = double[{}] {{{text}}}>", values.len());
            return self.op("Constant", &attrs, &[]);
        }
        // The textual syntax has no literal for NaN and infinities.
        let items: Vec<String> = values.iter().map(|v| self.constant(*v)).collect();
        let refs: Vec<&str> = items.iter().map(String::as_str).collect();
        self.op("Concat", " <axis = 0>", &refs)
    }

    /// `values[i]`.
    fn gather(&mut self, values: &[f64], i: &I) -> V {
        match i {
            I::C(k) => V::C(values[*k]),
            I::T(_) if values.windows(2).all(|w| w[0].to_bits() == w[1].to_bits()) => {
                V::C(values[0])
            }
            I::T(k) => {
                let k = k.clone();
                let data = self.doubles(values);
                V::T(self.op("Gather", " <axis = 0>", &[&data, &k]))
            }
        }
    }

    /// The flat index `i * n + j`.
    fn flat_index(&mut self, i: &I, n: usize, j: &I) -> I {
        match (i, j) {
            (I::C(i), I::C(j)) => I::C(i * n + j),
            _ => {
                let it = self.index_tensor(i);
                let jt = self.index_tensor(j);
                let nt = self.op("Constant", &format!(" <value = int64[1] {{{n}}}>"), &[]);
                let m = self.op("Mul", "", &[&it, &nt]);
                I::T(self.op("Add", "", &[&m, &jt]))
            }
        }
    }

    fn index_tensor(&mut self, i: &I) -> String {
        match i {
            I::C(k) => self.op("Constant", &format!(" <value = int64[1] {{{k}}}>"), &[]),
            I::T(s) => s.clone(),
        }
    }

    fn index_is(&mut self, i: &I, k: usize) -> B {
        match i {
            I::C(j) => B::C(*j == k),
            I::T(s) => {
                let s = s.clone();
                let kt = self.op("Constant", &format!(" <value = int64[1] {{{k}}}>"), &[]);
                B::T(self.op("Equal", "", &[&s, &kt]))
            }
        }
    }

    /// A lookup in table object `k` (context 1.7 `tables`) with
    /// causa-extfun's formulas (`interp.rs`, `tables.rs`), as the Python
    /// targets' `_Tables` (templates/casadi-mx/tables.jinja) computes
    /// them: the segment by comparisons with the abscissae summed, its
    /// polynomial's coefficients (computed here from the data in double
    /// precision) gathered from constants. A lookup that fails (no
    /// extrapolation outside the range, an output column that is not one
    /// of the table's) is NaN, as causa simulate's failed call.
    fn table(&mut self, function: &str, k: usize, args: &[Expr]) -> Result<String, String> {
        let tables = self.tables;
        let tb = tables
            .get(k)
            .ok_or_else(|| format!("the table lookup `{function}` (no table object {k})"))?;
        let arity = causa_extfun::scalar_arity(&format!("{}{function}", crate::expr::TABLE_PREFIX))
            .ok_or_else(|| format!("the table lookup `{function}`"))?;
        if args.len() + 1 != arity {
            return Err(format!(
                "the table lookup `{function}` with {} arguments",
                args.len()
            ));
        }
        let icol = || match &args[0] {
            Expr::Number { value } => Ok(*value),
            _ => Err(format!(
                "the table lookup `{function}` with an output column that is not a constant"
            )),
        };
        let mut a = Vec::new();
        for e in args {
            a.push(V::T(self.num(e)?));
        }
        let v = match function {
            "CombiTimeTable_getValue" => self.time_value(tb, icol()?, &a[1], &a[2], 0),
            "CombiTimeTable_getDerValue" => {
                let d = self.time_value(tb, icol()?, &a[1], &a[2], 1);
                self.arith("Mul", &d, &a[4])
            }
            "CombiTimeTable_getDer2Value" => {
                let d2 = self.time_value(tb, icol()?, &a[1], &a[2], 2);
                let d1 = self.time_value(tb, icol()?, &a[1], &a[2], 1);
                let p = self.arith("Mul", &d2, &a[4]);
                let p = self.arith("Mul", &p, &a[4]);
                let q = self.arith("Mul", &d1, &a[5]);
                self.arith("Add", &p, &q)
            }
            "CombiTimeTable_nextTimeEvent" => self.next_event(tb, &a[0]),
            "CombiTimeTable_minimumTime" | "CombiTable1D_minimumAbscissa" => {
                V::C(tb.x.first().copied().unwrap_or(f64::NAN))
            }
            "CombiTimeTable_maximumTime" | "CombiTable1D_maximumAbscissa" => {
                V::C(tb.x.last().copied().unwrap_or(f64::NAN))
            }
            "CombiTable1D_getValue" => self.value_1d(tb, icol()?, &a[1], 0),
            "CombiTable1D_getDerValue" => {
                let d = self.value_1d(tb, icol()?, &a[1], 1);
                self.arith("Mul", &d, &a[2])
            }
            "CombiTable1D_getDer2Value" => {
                let d2 = self.value_1d(tb, icol()?, &a[1], 2);
                let d1 = self.value_1d(tb, icol()?, &a[1], 1);
                let p = self.arith("Mul", &d2, &a[2]);
                let p = self.arith("Mul", &p, &a[2]);
                let q = self.arith("Mul", &d1, &a[3]);
                self.arith("Add", &p, &q)
            }
            "CombiTable2D_getValue" => self.value_2d(tb, &a[0], &a[1], Part::V),
            "CombiTable2D_getDerValue" => {
                let p1 = self.value_2d(tb, &a[0], &a[1], Part::D1);
                let p1 = self.arith("Mul", &p1, &a[2]);
                let p2 = self.value_2d(tb, &a[0], &a[1], Part::D2);
                let p2 = self.arith("Mul", &p2, &a[3]);
                self.arith("Add", &p1, &p2)
            }
            "CombiTable2D_getDer2Value" => {
                // Bilinear and constant interpolation: d11 = d22 = 0.
                let m = self.value_2d(tb, &a[0], &a[1], Part::D12);
                let two = V::C(2.0);
                let m = self.arith("Mul", &two, &m);
                let m = self.arith("Mul", &m, &a[2]);
                let m = self.arith("Mul", &m, &a[3]);
                let p1 = self.value_2d(tb, &a[0], &a[1], Part::D1);
                let p1 = self.arith("Mul", &p1, &a[4]);
                let p2 = self.value_2d(tb, &a[0], &a[1], Part::D2);
                let p2 = self.arith("Mul", &p2, &a[5]);
                let s = self.arith("Add", &m, &p1);
                self.arith("Add", &s, &p2)
            }
            _ => return Err(format!("the table lookup `{function}`")),
        };
        Ok(self.tensor_of(&v))
    }

    /// Output column `icol` (1-based) of the table, none when it is not one.
    fn column(tb: &TableInfo, icol: f64) -> Option<usize> {
        if !(1.0..=tb.columns.len() as f64).contains(&icol) || icol.floor() != icol {
            return None;
        }
        Some(icol as usize - 1)
    }

    fn cubic(tb: &TableInfo) -> bool {
        !matches!(
            tb.smoothness.as_str(),
            "LinearSegments" | "ConstantSegments"
        )
    }

    /// `t` mapped into `[lo, hi)`.
    fn periodic(&mut self, lo: f64, hi: f64, t: &V) -> V {
        let period = hi - lo;
        if period.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return V::C(lo);
        }
        let lo_v = V::C(lo);
        let d = self.arith("Sub", t, &lo_v);
        let q = self.arith("Div", &d, &V::C(period));
        let f = self.unary("Floor", &q);
        let pf = self.arith("Mul", &V::C(period), &f);
        let r = self.arith("Sub", &d, &pf);
        let r = self.arith("Add", &r, &lo_v);
        let c = self.compare("GreaterOrEqual", &r, &V::C(hi));
        self.choose(&c, &lo_v, &r)
    }

    /// Inside the range: the segment of `sel` (strict: the one ending at
    /// `sel`), its polynomial's `m`-th derivative at `at`.
    fn curve(&mut self, tb: &TableInfo, c: usize, sel: &V, at: &V, m: u8, strict: bool) -> V {
        let x = &tb.x;
        let y = &tb.columns[c].y;
        let s = &tb.columns[c].slopes;
        let n = x.len();
        if tb.smoothness == "ConstantSegments" {
            if m > 0 {
                return V::C(0.0);
            }
            if !strict {
                // The largest k with x[k] <= sel: y[k].
                let i = self.piece(sel, &x[1..], false);
                return self.gather(y, &i);
            }
            // The segment ending at sel; its last one holds its own value.
            let end = self.compare("GreaterOrEqual", at, &V::C(x[n - 1]));
            let last = self.choose(&end, &V::C(y[n - 1]), &V::C(y[n - 2]));
            let i = self.piece(sel, &x[1..n - 1], true);
            let held = self.gather(&y[..n - 1], &i);
            let is_last = self.index_is(&i, n - 2);
            return self.choose(&is_last, &last, &held);
        }
        // The segments that are not a jump (x[k] < x[k + 1]), in order.
        let mut segs: Vec<usize> = (0..n - 1).filter(|&k| x[k + 1] > x[k]).collect();
        if segs.is_empty() {
            segs.push(0);
        }
        let bounds: Vec<f64> = segs[1..].iter().map(|&k| x[k]).collect();
        let i = self.piece(sel, &bounds, strict);
        let x0: Vec<f64> = segs.iter().map(|&k| x[k]).collect();
        let x0 = self.gather(&x0, &i);
        if tb.smoothness == "LinearSegments" {
            if segs.len() == 1 && x[segs[0] + 1] == x[segs[0]] {
                return V::C(if m == 0 { y[segs[0] + 1] } else { 0.0 });
            }
            let slope: Vec<f64> = segs
                .iter()
                .map(|&k| (y[k + 1] - y[k]) / (x[k + 1] - x[k]))
                .collect();
            let slope = self.gather(&slope, &i);
            return match m {
                0 => {
                    let y0: Vec<f64> = segs.iter().map(|&k| y[k]).collect();
                    let y0 = self.gather(&y0, &i);
                    let q = self.arith("Sub", at, &x0);
                    let p = self.arith("Mul", &slope, &q);
                    self.arith("Add", &y0, &p)
                }
                1 => slope,
                _ => V::C(0.0),
            };
        }
        let mut coef = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
        for &k in &segs {
            let h = x[k + 1] - x[k];
            let (y0, y1, d0, d1) = (y[k], y[k + 1], s[k], s[k + 1]);
            let mm = (y1 - y0) / h;
            coef[0].push(y0);
            coef[1].push(d0);
            coef[2].push((3.0 * mm - 2.0 * d0 - d1) / h);
            coef[3].push((d0 + d1 - 2.0 * mm) / (h * h));
        }
        let d0 = self.gather(&coef[1], &i);
        let c2 = self.gather(&coef[2], &i);
        let c3 = self.gather(&coef[3], &i);
        let q = self.arith("Sub", at, &x0);
        match m {
            0 => {
                let y0 = self.gather(&coef[0], &i);
                let p = self.arith("Mul", &q, &c3);
                let p = self.arith("Add", &c2, &p);
                let p = self.arith("Mul", &q, &p);
                let p = self.arith("Add", &d0, &p);
                let p = self.arith("Mul", &q, &p);
                self.arith("Add", &y0, &p)
            }
            1 => {
                let c2x = self.arith("Mul", &V::C(2.0), &c2);
                let c3x = self.arith("Mul", &V::C(3.0), &c3);
                let p = self.arith("Mul", &c3x, &q);
                let p = self.arith("Add", &c2x, &p);
                let p = self.arith("Mul", &q, &p);
                self.arith("Add", &d0, &p)
            }
            _ => {
                let c2x = self.arith("Mul", &V::C(2.0), &c2);
                let c3x = self.arith("Mul", &V::C(6.0), &c3);
                let p = self.arith("Mul", &c3x, &q);
                self.arith("Add", &c2x, &p)
            }
        }
    }

    /// Left of x[0] (or right of the last point) at t.
    fn extrapolate(&mut self, tb: &TableInfo, c: usize, right: bool, t: &V, m: u8) -> V {
        let x = &tb.x;
        let y = &tb.columns[c].y;
        let s = &tb.columns[c].slopes;
        let n = x.len();
        let (xe, ye) = if right {
            (x[n - 1], y[n - 1])
        } else {
            (x[0], y[0])
        };
        let ex = tb.extrapolation.as_str();
        if ex == "HoldLastPoint" || (ex == "LastTwoPoints" && n == 1) {
            return V::C(if m == 0 { ye } else { 0.0 });
        }
        if ex != "LastTwoPoints" {
            return V::C(f64::NAN);
        }
        let slope = if Self::cubic(tb) {
            if right { s[n - 1] } else { s[0] }
        } else {
            let (a, b) = if right { (n - 2, n - 1) } else { (0, 1) };
            let h = x[b] - x[a];
            if h == 0.0 { 0.0 } else { (y[b] - y[a]) / h }
        };
        match m {
            0 => {
                let d = self.arith("Sub", t, &V::C(xe));
                let p = self.arith("Mul", &V::C(slope), &d);
                self.arith("Add", &V::C(ye), &p)
            }
            1 => V::C(slope),
            _ => V::C(0.0),
        }
    }

    /// The value at t (m-th derivative) with right-continuous segments.
    fn evaluate(&mut self, tb: &TableInfo, c: usize, t: &V, m: u8) -> V {
        let x = &tb.x;
        let n = x.len();
        if n == 1 {
            return V::C(if m == 0 { tb.columns[c].y[0] } else { 0.0 });
        }
        if tb.extrapolation == "Periodic" {
            let tp = self.periodic(x[0], x[n - 1], t);
            return self.curve(tb, c, &tp, &tp, m, false);
        }
        let (x0, xn) = (x[0], x[n - 1]);
        let left = self.compare("Less", t, &V::C(x0));
        let right = self.compare("Greater", t, &V::C(xn));
        let l = self.extrapolate(tb, c, false, t, m);
        let r = self.extrapolate(tb, c, true, t, m);
        let inside = self.curve(tb, c, t, t, m, false);
        let v = self.choose(&right, &r, &inside);
        self.choose(&left, &l, &v)
    }

    /// CombiTimeTable column `icol` at time `t` with the pending time event
    /// `nxt` (causa-extfun `TimeTable::value`: while the event at nxt is
    /// pending, t >= nxt, the segment that ends there is kept; derivatives
    /// with respect to t).
    fn time_value(&mut self, tb: &TableInfo, icol: f64, t: &V, nxt: &V, m: u8) -> V {
        let Some(c) = Self::column(tb, icol) else {
            return V::C(f64::NAN);
        };
        let x = &tb.x;
        let n = x.len();
        let pending = self.compare("LessOrEqual", nxt, t);
        let early = self.compare("Less", t, &V::C(tb.start_time));
        let at_start = self.compare("LessOrEqual", nxt, &V::C(tb.start_time));
        let late_event = self.logic(true, &pending, &at_start);
        let before = self.logic(false, &early, &late_event);
        let shift = V::C(tb.shift_time);
        let tt = self.arith("Sub", t, &shift);
        let zero = V::C(0.0);
        if n == 1 {
            let v = V::C(if m == 0 { tb.columns[c].y[0] } else { 0.0 });
            return self.choose(&before, &zero, &v);
        }
        let ev = self.arith("Sub", nxt, &shift);
        let held = if tb.extrapolation == "Periodic" {
            let el = self.periodic(x[0], x[n - 1], &ev);
            let wrap = self.compare("LessOrEqual", &el, &V::C(x[0]));
            let el = self.choose(&wrap, &V::C(x[n - 1]), &el);
            let d = self.arith("Sub", &tt, &ev);
            let at = self.arith("Add", &el, &d);
            self.curve(tb, c, &el, &at, m, true)
        } else {
            let first = self.compare("LessOrEqual", &ev, &V::C(x[0]));
            let inside = self.compare("LessOrEqual", &ev, &V::C(x[n - 1]));
            let l = self.extrapolate(tb, c, false, &tt, m);
            let kept = self.curve(tb, c, &ev, &tt, m, true);
            let e = self.evaluate(tb, c, &tt, m);
            let v = self.choose(&inside, &kept, &e);
            self.choose(&first, &l, &v)
        };
        let e = self.evaluate(tb, c, &tt, m);
        let v = self.choose(&pending, &held, &e);
        self.choose(&before, &zero, &v)
    }

    /// The first time event after t (DBL_MAX when there is none;
    /// causa-extfun `TimeTable::next_event`).
    fn next_event(&mut self, tb: &TableInfo, t: &V) -> V {
        let at = self.unary("Abs", t);
        let big = self.arith("Max", &at, &V::C(1.0));
        let tol = self.arith("Mul", &V::C(1e-12), &big);
        let after = self.arith("Add", t, &tol);
        let (start, shift) = (tb.start_time, tb.shift_time);
        let x = &tb.x;
        let period = x[x.len() - 1] - x[0];
        let start_later = self.compare("Greater", &V::C(start), &after);
        if tb.extrapolation == "Periodic" {
            let mut best = self.choose(&start_later, &V::C(start), &V::C(DBL_MAX));
            if period > 0.0 && !tb.events.is_empty() {
                let d = self.arith("Sub", t, &V::C(shift));
                let d = self.arith("Sub", &d, &V::C(x[0]));
                let q = self.arith("Div", &d, &V::C(period));
                let m0 = self.unary("Floor", &q);
                for dm in [-1.0, 0.0, 1.0, 2.0] {
                    for &e in &tb.events {
                        let k = self.arith("Add", &m0, &V::C(dm));
                        let off = self.arith("Mul", &k, &V::C(period));
                        let cand = self.arith("Add", &V::C(e + shift), &off);
                        let c1 = self.compare("Greater", &cand, &after);
                        let c2 = self.compare("GreaterOrEqual", &cand, &V::C(start));
                        let c3 = self.compare("Less", &cand, &best);
                        let c = self.logic(true, &c1, &c2);
                        let c = self.logic(true, &c, &c3);
                        best = self.choose(&c, &cand, &best);
                    }
                }
            }
            return best;
        }
        // Sorted, distinct: the first one after t, unless startTime is.
        let mut cands: Vec<f64> = tb
            .events
            .iter()
            .map(|e| e + shift)
            .filter(|e| *e >= start)
            .collect();
        let i = self.piece(&after, &cands, false);
        cands.push(DBL_MAX);
        let first = self.gather(&cands, &i);
        self.choose(&start_later, &V::C(start), &first)
    }

    fn value_1d(&mut self, tb: &TableInfo, icol: f64, u: &V, m: u8) -> V {
        match Self::column(tb, icol) {
            Some(c) => self.evaluate(tb, c, u, m),
            None => V::C(f64::NAN),
        }
    }

    /// One axis of a 2-D table: (u mapped for the lookup, whether it is
    /// held at an end, whether the lookup fails).
    fn axis(&mut self, g: &[f64], u: &V, extrap: &str) -> (V, B, B) {
        let n = g.len();
        if n == 1 {
            return (u.clone(), B::C(false), B::C(false));
        }
        let below = self.compare("Less", u, &V::C(g[0]));
        let above = self.compare("Greater", u, &V::C(g[n - 1]));
        let outside = self.logic(false, &below, &above);
        match extrap {
            "HoldLastPoint" => {
                let a = self.arith("Max", u, &V::C(g[0]));
                let a = self.arith("Min", &a, &V::C(g[n - 1]));
                (a, outside, B::C(false))
            }
            "Periodic" => {
                let p = self.periodic(g[0], g[n - 1], u);
                (self.choose(&outside, &p, u), B::C(false), B::C(false))
            }
            "NoExtrapolation" => (u.clone(), B::C(false), outside),
            _ => (u.clone(), B::C(false), B::C(false)),
        }
    }

    /// CombiTable2D at (u1, u2), bilinear or by constant segments
    /// (causa-extfun `Table2D::value`).
    fn value_2d(&mut self, tb: &TableInfo, u1: &V, u2: &V, part: Part) -> V {
        let (g1, g2, z) = (&tb.u1, &tb.u2, &tb.z);
        let (n1, n2) = (g1.len(), g2.len());
        let (a1, hold1, bad1) = self.axis(g1, u1, &tb.extrapolation);
        let (a2, hold2, bad2) = self.axis(g2, u2, &tb.extrapolation);
        let v = if tb.smoothness == "ConstantSegments" {
            if part != Part::V {
                V::C(0.0)
            } else {
                // The largest grid index at or below each coordinate.
                let i = self.piece(&a1, &g1[1..], false);
                let j = self.piece(&a2, &g2[1..], false);
                let ij = self.flat_index(&i, n2, &j);
                self.gather(z, &ij)
            }
        } else {
            let (c1, c2) = ((n1 - 1).max(1), (n2 - 1).max(1));
            let i = self.piece(&a1, &g1[1..(n1 - 1).max(1)], false);
            let j = self.piece(&a2, &g2[1..(n2 - 1).max(1)], false);
            let (s, ds) = self.local(g1, &a1, &i, &hold1);
            let (r, dr) = self.local(g2, &a2, &j, &hold2);
            let mut corners = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
            for ci in 0..c1 {
                for cj in 0..c2 {
                    let (i1, j1) = ((ci + 1).min(n1 - 1), (cj + 1).min(n2 - 1));
                    corners[0].push(z[ci * n2 + cj]);
                    corners[1].push(z[i1 * n2 + cj]);
                    corners[2].push(z[ci * n2 + j1]);
                    corners[3].push(z[i1 * n2 + j1]);
                }
            }
            let ij = self.flat_index(&i, c2, &j);
            let one = V::C(1.0);
            match part {
                Part::V => {
                    let z00 = self.gather(&corners[0], &ij);
                    let z10 = self.gather(&corners[1], &ij);
                    let z01 = self.gather(&corners[2], &ij);
                    let z11 = self.gather(&corners[3], &ij);
                    let ms = self.arith("Sub", &one, &s);
                    let mr = self.arith("Sub", &one, &r);
                    let t = self.arith("Mul", &ms, &mr);
                    let t0 = self.arith("Mul", &t, &z00);
                    let t = self.arith("Mul", &s, &mr);
                    let t1 = self.arith("Mul", &t, &z10);
                    let t = self.arith("Mul", &ms, &r);
                    let t2 = self.arith("Mul", &t, &z01);
                    let t = self.arith("Mul", &s, &r);
                    let t3 = self.arith("Mul", &t, &z11);
                    let v = self.arith("Add", &t0, &t1);
                    let v = self.arith("Add", &v, &t2);
                    self.arith("Add", &v, &t3)
                }
                Part::D1 | Part::D2 => {
                    // d1: ((1 - r)(z10 - z00) + r (z11 - z01)) ds;
                    // d2: ((1 - s)(z01 - z00) + s (z11 - z10)) dr.
                    let (w, dw, a, b) = if part == Part::D1 {
                        (&r, &ds, (1, 0), (3, 2))
                    } else {
                        (&s, &dr, (2, 0), (3, 1))
                    };
                    let da: Vec<f64> = (0..corners[0].len())
                        .map(|k| corners[a.0][k] - corners[a.1][k])
                        .collect();
                    let db: Vec<f64> = (0..corners[0].len())
                        .map(|k| corners[b.0][k] - corners[b.1][k])
                        .collect();
                    let da = self.gather(&da, &ij);
                    let db = self.gather(&db, &ij);
                    let mw = self.arith("Sub", &one, w);
                    let p = self.arith("Mul", &mw, &da);
                    let q = self.arith("Mul", w, &db);
                    let v = self.arith("Add", &p, &q);
                    self.arith("Mul", &v, dw)
                }
                Part::D12 => {
                    let d: Vec<f64> = (0..corners[0].len())
                        .map(|k| corners[3][k] - corners[1][k] - corners[2][k] + corners[0][k])
                        .collect();
                    let d = self.gather(&d, &ij);
                    let v = self.arith("Mul", &d, &ds);
                    self.arith("Mul", &v, &dr)
                }
            }
        };
        let bad = self.logic(false, &bad1, &bad2);
        self.choose(&bad, &V::C(f64::NAN), &v)
    }

    /// The local coordinate (0 at g[i], 1 at g[i + 1]) of a 2-D table's
    /// axis and its derivative (0 where the coordinate is held at an end).
    fn local(&mut self, g: &[f64], a: &V, i: &I, hold: &B) -> (V, V) {
        let n = g.len();
        if n == 1 {
            return (V::C(0.0), V::C(0.0));
        }
        let lo: Vec<f64> = g[..n - 1].to_vec();
        let h: Vec<f64> = (0..n - 1).map(|k| g[k + 1] - g[k]).collect();
        let inv: Vec<f64> = h.iter().map(|h| 1.0 / h).collect();
        let lo = self.gather(&lo, i);
        let h = self.gather(&h, i);
        let inv = self.gather(&inv, i);
        let d = self.arith("Sub", a, &lo);
        let s = self.arith("Div", &d, &h);
        let ds = self.choose(hold, &V::C(0.0), &inv);
        (s, ds)
    }
}

/// What of a 2-D table: its value, its gradient, its mixed second derivative.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Part {
    V,
    D1,
    D2,
    D12,
}

// ───────────────────────────── compiled functions ─────────────────────────────

/// The state of a compiled function's body at a statement (the semantics
/// of causa-sim's `fninterp.rs`, as the js dialect prints it): the
/// variables (inputs first, NaN before their first assignment), whether
/// the body has returned, failed (an `assert`, an index out of range, a
/// for-loop range that is not valid, more than 10⁷ iterations of a loop),
/// left its innermost loop, and `live`: whether the statement runs (none
/// of those). Every statement runs under `live` (its assignments are
/// `Where (live, new, old)`), so `if`, `break`, `return` and `assert` are
/// data flow; `while` and `for` are ONNX `Loop`s.
#[derive(Clone)]
struct FnState {
    vars: Vec<V>,
    ret: B,
    fail: B,
    brk: B,
    live: B,
    /// A failure of the statement's expressions (an index out of range).
    efail: B,
}

/// The nesting of inlined callees at which a call is refused (a
/// recursive function has no finite graph).
const MAX_CALL_DEPTH: usize = 32;

/// The most temporaries one expression's nodes may have: past it an
/// inlined function is refused (each call site gets its own copy).
const MAX_NODES: usize = 200_000;

/// At most this many iterations of one loop, as the native interpreter's
/// limit (fninterp: 10⁷ loop iterations in a call).
const MAX_ITERATIONS: i64 = 10_000_000;

impl Emitter<'_> {
    fn not_b(&mut self, b: &B) -> B {
        match b {
            B::C(c) => B::C(!c),
            B::T(s) => {
                let s = s.clone();
                B::T(self.op("Not", "", &[&s]))
            }
        }
    }

    fn btensor(&mut self, b: &B) -> String {
        match b {
            B::C(c) => {
                let attrs = format!(" <value = bool[1] {{{}}}>", u8::from(*c));
                self.op("Constant", &attrs, &[])
            }
            B::T(s) => s.clone(),
        }
    }

    /// A number as a condition: not 0.
    fn truthy(&mut self, v: &V) -> B {
        match v {
            V::C(x) => B::C(*x != 0.0),
            V::T(_) => {
                let z = self.compare_eq(v, &V::C(0.0));
                self.not_b(&z)
            }
        }
    }

    fn compare_eq(&mut self, a: &V, b: &V) -> B {
        if let (V::C(x), V::C(y)) = (a, b) {
            return B::C(x == y);
        }
        let (x, y) = (self.tensor_of(a), self.tensor_of(b));
        B::T(self.op("Equal", "", &[&x, &y]))
    }

    /// A condition as a number: 1 or 0.
    fn number(&mut self, b: &B) -> V {
        match b {
            B::C(c) => V::C(if *c { 1.0 } else { 0.0 }),
            B::T(s) => {
                let s = s.clone();
                V::T(self.cast(&s, DOUBLE))
            }
        }
    }

    /// Whether `x` is finite (`x - x` is 0, not NaN).
    fn finite(&mut self, x: &V) -> B {
        let d = self.arith("Sub", x, x);
        self.compare_eq(&d, &V::C(0.0))
    }

    /// `builtin(args)` through the expression translation (the same
    /// compositions as the right-hand side's).
    fn builtin(&mut self, f: Builtin, args: &[V]) -> Result<V, String> {
        let mut es = Vec::new();
        for a in args {
            es.push(Expr::Var {
                name: String::new(),
                ident: self.tensor_of(a),
            });
        }
        Ok(V::T(self.call(f, &es)?))
    }

    /// Output `output` of compiled function `k` (context 1.7) at `args`.
    fn function(&mut self, k: usize, output: usize, args: &[Expr]) -> Result<String, String> {
        let mut a = Vec::new();
        for e in args {
            a.push(V::T(self.num(e)?));
        }
        let outs = self.inline(k, &a, &B::C(true), 0)?;
        let v = outs
            .get(output)
            .cloned()
            .ok_or_else(|| format!("output {output} of a compiled function"))?;
        Ok(self.tensor_of(&v))
    }

    /// The outputs of compiled function `k` called with `args` where `live`
    /// (elsewhere its loops do not run): NaN where the call fails, as the
    /// native call's (a failed callee is NaN to its caller too).
    fn inline(&mut self, k: usize, args: &[V], live: &B, depth: usize) -> Result<Vec<V>, String> {
        let functions = self.functions;
        let f = functions
            .get(k)
            .ok_or_else(|| format!("the compiled function {k}"))?;
        if self.k > MAX_NODES {
            return Err(format!(
                "the function `{}` (inlined, its nodes exceed {MAX_NODES})",
                f.name
            ));
        }
        let key = format!("{k}|{args:?}|{live:?}");
        if let Some(outs) = self.calls.iter().rev().find_map(|c| c.get(&key)) {
            return Ok(outs.clone());
        }
        if depth > MAX_CALL_DEPTH {
            return Err(format!(
                "the function `{}`, called more than {MAX_CALL_DEPTH} deep (recursion)",
                f.name
            ));
        }
        let mut vars = vec![V::C(f64::NAN); f.n_vars as usize];
        for (v, a) in vars.iter_mut().zip(args) {
            *v = a.clone();
        }
        let mut st = FnState {
            vars,
            ret: B::C(false),
            fail: B::C(false),
            brk: B::C(false),
            live: live.clone(),
            efail: B::C(false),
        };
        let body = &f.body;
        self.stmts(&mut st, &body.body, body, depth)?;
        let mut outs = Vec::new();
        for &o in &f.outputs {
            let v = st.vars[o as usize].clone();
            outs.push(self.choose(&st.fail.clone(), &V::C(f64::NAN), &v));
        }
        if let Some(c) = self.calls.last_mut() {
            c.insert(key, outs.clone());
        }
        Ok(outs)
    }

    /// A statement's expression failures: the body fails where it runs.
    fn settle(&mut self, st: &mut FnState) {
        let e = std::mem::replace(&mut st.efail, B::C(false));
        let here = self.logic(true, &st.live, &e);
        st.fail = self.logic(false, &st.fail, &here);
        let ok = self.not_b(&e);
        st.live = self.logic(true, &st.live, &ok);
    }

    fn assign(&mut self, st: &mut FnState, var: usize, value: &V) {
        let old = st.vars[var].clone();
        let live = st.live.clone();
        st.vars[var] = self.choose(&live, value, &old);
    }

    fn stmts(
        &mut self,
        st: &mut FnState,
        body: &[FnStmt],
        f: &FunctionBody,
        depth: usize,
    ) -> Result<(), String> {
        for s in body {
            if matches!(st.live, B::C(false)) {
                // Nothing after a `break` or `return` at this level runs.
                break;
            }
            if self.k > MAX_NODES {
                return Err(format!(
                    "the function `{}` (inlined, its nodes exceed {MAX_NODES})",
                    f.name
                ));
            }
            match s {
                FnStmt::Assign { var, value } => {
                    let v = self.fexpr(st, value, f, depth)?;
                    self.settle(st);
                    self.assign(st, *var as usize, &v);
                }
                FnStmt::AssignIndex { index, vars, value } => {
                    let i = self.fexpr(st, index, f, depth)?;
                    let v = self.fexpr(st, value, f, depth)?;
                    let ok = self.in_range(&i, vars.len());
                    let bad = self.not_b(&ok);
                    st.efail = self.logic(false, &st.efail, &bad);
                    self.settle(st);
                    for (k, &var) in vars.iter().enumerate() {
                        let at = self.compare_eq(&i, &V::C((k + 1) as f64));
                        let old = st.vars[var as usize].clone();
                        let here = self.logic(true, &st.live, &at);
                        st.vars[var as usize] = self.choose(&here, &v, &old);
                    }
                }
                FnStmt::If {
                    branches,
                    else_body,
                } => {
                    let outer = st.live.clone();
                    // Not taken yet: the conditions so far were false.
                    let mut rest = outer.clone();
                    for (c, b) in branches {
                        st.live = rest.clone();
                        let cv = self.fexpr(st, c, f, depth)?;
                        self.settle(st);
                        let rest_live = st.live.clone();
                        let ct = self.truthy(&cv);
                        st.live = self.logic(true, &rest_live, &ct);
                        self.stmts(st, b, f, depth)?;
                        let nc = self.not_b(&ct);
                        rest = self.logic(true, &rest_live, &nc);
                    }
                    st.live = rest;
                    self.stmts(st, else_body, f, depth)?;
                    st.live = self.resume(&outer, st);
                }
                FnStmt::While { condition, body } => {
                    let c = self.fexpr(st, condition, f, depth)?;
                    self.settle(st);
                    let ct = self.truthy(&c);
                    let go = self.logic(true, &st.live, &ct);
                    let more = self.fn_loop(st, body, None, &go, f, depth, &mut |em, st| {
                        let end = em.resume(&B::C(true), st);
                        st.live = end.clone();
                        let c = em.fexpr(st, condition, f, depth)?;
                        em.settle(st);
                        let ct = em.truthy(&c);
                        Ok(em.logic(true, &st.live, &ct))
                    })?;
                    // Still going after the most iterations: a failure.
                    let over = self.logic(true, &st.live, &more);
                    st.fail = self.logic(false, &st.fail, &over);
                    let outer = st.live.clone();
                    st.live = self.resume(&outer, st);
                }
                FnStmt::For {
                    var,
                    start,
                    step,
                    stop,
                    body,
                } => {
                    // The range once: floor((z - a) / s + 1e-10) + 1
                    // iterations (at least 0) of a + i s (MLS 11.2.2.1, as
                    // causa-sim and the js dialect's `_range`).
                    let a = self.fexpr(st, start, f, depth)?;
                    let s = self.fexpr(st, step, f, depth)?;
                    let z = self.fexpr(st, stop, f, depth)?;
                    let fa = self.finite(&a);
                    let fs = self.finite(&s);
                    let fz = self.finite(&z);
                    let s0 = self.compare_eq(&s, &V::C(0.0));
                    let ns0 = self.not_b(&s0);
                    let ok = self.logic(true, &fa, &fs);
                    let ok = self.logic(true, &ok, &fz);
                    let ok = self.logic(true, &ok, &ns0);
                    let bad = self.not_b(&ok);
                    st.efail = self.logic(false, &st.efail, &bad);
                    let d = self.arith("Sub", &z, &a);
                    let q = self.arith("Div", &d, &s);
                    let q = self.arith("Add", &q, &V::C(1e-10));
                    let q = self.unary("Floor", &q);
                    let n = self.arith("Add", &q, &V::C(1.0));
                    let n = self.arith("Max", &n, &V::C(0.0));
                    let big = self.compare("Greater", &n, &V::C(MAX_ITERATIONS as f64));
                    st.efail = self.logic(false, &st.efail, &big);
                    self.settle(st);
                    let live = st.live.clone();
                    let n = self.choose(&live, &n, &V::C(0.0));
                    let var = *var as usize;
                    let (a, s) = (a.clone(), s.clone());
                    self.fn_loop(
                        st,
                        body,
                        Some((var, &n, &a, &s)),
                        &live,
                        f,
                        depth,
                        &mut |em, st| Ok(em.resume(&B::C(true), st)),
                    )?;
                    let outer = st.live.clone();
                    st.live = self.resume(&outer, st);
                }
                FnStmt::Break => {
                    st.brk = self.logic(false, &st.brk, &st.live.clone());
                    st.live = B::C(false);
                }
                FnStmt::Return => {
                    st.ret = self.logic(false, &st.ret, &st.live.clone());
                    st.live = B::C(false);
                }
                FnStmt::Assert { condition, .. } => {
                    let c = self.fexpr(st, condition, f, depth)?;
                    let ct = self.truthy(&c);
                    let bad = self.not_b(&ct);
                    st.efail = self.logic(false, &st.efail, &bad);
                    self.settle(st);
                }
                FnStmt::External { function, .. } => {
                    return Err(format!(
                        "the external function `{function}` called by the function `{}`",
                        f.name
                    ));
                }
            }
        }
        Ok(())
    }

    /// `outer` where none of return, failure or break has happened since.
    fn resume(&mut self, outer: &B, st: &FnState) -> B {
        let stop = self.logic(false, &st.ret, &st.fail);
        let stop = self.logic(false, &stop, &st.brk);
        let go = self.not_b(&stop);
        self.logic(true, outer, &go)
    }

    /// `i` is an integer in 1..=n.
    fn in_range(&mut self, i: &V, n: usize) -> B {
        let lo = self.compare("GreaterOrEqual", i, &V::C(1.0));
        let hi = self.compare("LessOrEqual", i, &V::C(n as f64));
        let fl = self.unary("Floor", i);
        let int = self.compare_eq(&fl, i);
        let r = self.logic(true, &lo, &hi);
        self.logic(true, &r, &int)
    }

    /// The variables a body assigns (its loops' iterators among them).
    fn assigned(body: &[FnStmt], out: &mut Vec<usize>) {
        for s in body {
            match s {
                FnStmt::Assign { var, .. } => out.push(*var as usize),
                FnStmt::AssignIndex { vars, .. } => out.extend(vars.iter().map(|v| *v as usize)),
                FnStmt::If {
                    branches,
                    else_body,
                } => {
                    for (_, b) in branches {
                        Self::assigned(b, out);
                    }
                    Self::assigned(else_body, out);
                }
                FnStmt::While { body, .. } => Self::assigned(body, out),
                FnStmt::For { var, body, .. } => {
                    out.push(*var as usize);
                    Self::assigned(body, out);
                }
                FnStmt::External { result, .. } => out.extend(result.map(|v| v as usize)),
                _ => {}
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// A `while` (iterations while the body's continuation holds, at most
    /// [`MAX_ITERATIONS`]; returns whether it would go on) or a `for`
    /// (`range`: the iterator, the number of iterations, start and step)
    /// as an ONNX `Loop` carrying the variables the body assigns and the
    /// return and failure flags; `go` whether it starts.
    #[allow(clippy::too_many_arguments)]
    fn fn_loop(
        &mut self,
        st: &mut FnState,
        body: &[FnStmt],
        range: Option<(usize, &V, &V, &V)>,
        go: &B,
        f: &FunctionBody,
        depth: usize,
        next: &mut dyn FnMut(&mut Self, &mut FnState) -> Result<B, String>,
    ) -> Result<B, String> {
        let mut carried = Vec::new();
        Self::assigned(body, &mut carried);
        if let Some((var, ..)) = range
            && !carried.contains(&var)
        {
            carried.push(var);
        }
        let g = self.tmp();
        let trip = match range {
            Some((_, n, ..)) => {
                let n = self.tensor_of(n);
                let n = self.cast(&n, 7);
                V::T(self.op("Squeeze", "", &[&n]))
            }
            None => V::T(self.op(
                "Constant",
                &format!(" <value = int64 {{{MAX_ITERATIONS}}}>"),
                &[],
            )),
        };
        let go_t = self.btensor(go);
        let go_s = self.op("Squeeze", "", &[&go_t]);
        let mut init = Vec::new();
        for &k in &carried {
            init.push(self.tensor_of(&st.vars[k].clone()));
        }
        init.push(self.btensor(&st.ret.clone()));
        init.push(self.btensor(&st.fail.clone()));
        init.push(go_t.clone());
        // The body, in its own text.
        let outer_text = std::mem::take(&mut self.text);
        let i = format!("{g}_i");
        let cin = format!("{g}_cin");
        let ins: Vec<String> = (0..init.len()).map(|j| format!("{g}_in{j}")).collect();
        let mut inner = st.clone();
        for (j, &k) in carried.iter().enumerate() {
            inner.vars[k] = V::T(ins[j].clone());
        }
        let nc = carried.len();
        inner.ret = B::T(ins[nc].clone());
        inner.fail = B::T(ins[nc + 1].clone());
        inner.brk = B::C(false);
        inner.live = B::C(true);
        inner.efail = B::C(false);
        self.calls.push(HashMap::new());
        let result = (|| -> Result<B, String> {
            if let Some((var, _, a, s)) = range {
                let id = self.cast(&i, DOUBLE);
                let step = self.arith("Mul", &V::T(id), s);
                inner.vars[var] = self.arith("Add", a, &step);
            }
            self.stmts(&mut inner, body, f, depth)?;
            next(self, &mut inner)
        })();
        let cont = match result {
            Ok(c) => c,
            Err(e) => {
                self.calls.pop();
                self.text = outer_text;
                return Err(e);
            }
        };
        let mut outs = Vec::new();
        for &k in &carried {
            let v = self.tensor_of(&inner.vars[k].clone());
            outs.push(self.op("Identity", "", &[&v]));
        }
        let r = self.btensor(&inner.ret.clone());
        outs.push(self.op("Identity", "", &[&r]));
        let fl = self.btensor(&inner.fail.clone());
        outs.push(self.op("Identity", "", &[&fl]));
        let ct = self.btensor(&cont);
        outs.push(self.op("Identity", "", &[&ct]));
        let cout = self.op("Squeeze", "", &[&ct]);
        self.calls.pop();
        let body_text = std::mem::replace(&mut self.text, outer_text);
        // The loop node.
        let results: Vec<String> = (0..init.len()).map(|j| format!("{g}_out{j}")).collect();
        let sig = |names: &[String]| -> Vec<String> {
            names
                .iter()
                .enumerate()
                .map(|(j, n)| {
                    let ty = if j < nc { "double[1]" } else { "bool[1]" };
                    format!("{ty} {n}")
                })
                .collect()
        };
        let trip = self.tensor_of(&trip);
        let _ = writeln!(
            self.text,
            "  {} = Loop <body = {g}_body (int64 {i}, bool {cin}, {}) => (bool {cout}, {})",
            results.join(", "),
            sig(&ins).join(", "),
            sig(&outs).join(", ")
        );
        self.text.push_str("  {\n");
        for line in body_text.lines() {
            let _ = writeln!(self.text, "  {line}");
        }
        let _ = writeln!(self.text, "  }}> ({trip}, {go_s}, {})", init.join(", "));
        for (j, &k) in carried.iter().enumerate() {
            st.vars[k] = V::T(results[j].clone());
        }
        st.ret = B::T(results[nc].clone());
        st.fail = B::T(results[nc + 1].clone());
        Ok(B::T(results[nc + 2].clone()))
    }

    /// A compiled function's expression (fninterp's semantics), its
    /// failures (an index out of range where it is evaluated) into
    /// `st.efail`.
    fn fexpr(
        &mut self,
        st: &mut FnState,
        e: &FnExpr,
        f: &FunctionBody,
        depth: usize,
    ) -> Result<V, String> {
        Ok(match e {
            FnExpr::Const(c) => V::C(*c),
            FnExpr::Var(k) => st.vars[*k as usize].clone(),
            FnExpr::Unary(op, a) => {
                let a = self.fexpr(st, a, f, depth)?;
                let b = match op {
                    UnaryOp::Neg => {
                        // -a, not 0 - a (the sign of zero).
                        return Ok(match a {
                            V::C(x) => V::C(-x),
                            V::T(s) => V::T(self.op("Neg", "", &[&s])),
                        });
                    }
                    UnaryOp::Not => {
                        let t = self.truthy(&a);
                        let n = self.not_b(&t);
                        return Ok(self.number(&n));
                    }
                    UnaryOp::Abs => Builtin::Abs,
                    UnaryOp::Sign => {
                        // 1, -1 or 0 (NaN: 0), as fninterp's `sign`.
                        let pos = self.compare("Greater", &a, &V::C(0.0));
                        let neg = self.compare("Less", &a, &V::C(0.0));
                        let m = self.choose(&neg, &V::C(-1.0), &V::C(0.0));
                        return Ok(self.choose(&pos, &V::C(1.0), &m));
                    }
                    UnaryOp::Sqrt => Builtin::Sqrt,
                    UnaryOp::Floor => Builtin::Floor,
                    UnaryOp::Ceil => Builtin::Ceil,
                    UnaryOp::Sin => Builtin::Sin,
                    UnaryOp::Cos => Builtin::Cos,
                    UnaryOp::Tan => Builtin::Tan,
                    UnaryOp::Asin => Builtin::Asin,
                    UnaryOp::Acos => Builtin::Acos,
                    UnaryOp::Atan => Builtin::Atan,
                    UnaryOp::Sinh => Builtin::Sinh,
                    UnaryOp::Cosh => Builtin::Cosh,
                    UnaryOp::Tanh => Builtin::Tanh,
                    UnaryOp::Exp => Builtin::Exp,
                    UnaryOp::Log => Builtin::Log,
                    UnaryOp::Log10 => Builtin::Log10,
                };
                self.builtin(b, &[a])?
            }
            FnExpr::Binary(op, a, b) => {
                let a = self.fexpr(st, a, f, depth)?;
                let b = self.fexpr(st, b, f, depth)?;
                match op {
                    BinaryOp::Add => self.arith("Add", &a, &b),
                    BinaryOp::Sub => self.arith("Sub", &a, &b),
                    BinaryOp::Mul => self.arith("Mul", &a, &b),
                    BinaryOp::Div => self.arith("Div", &a, &b),
                    BinaryOp::Pow => {
                        let (x, y) = (self.tensor_of(&a), self.tensor_of(&b));
                        V::T(self.op("Pow", "", &[&x, &y]))
                    }
                    BinaryOp::Atan2 => self.builtin(Builtin::Atan2, &[a, b])?,
                    BinaryOp::Min => {
                        let c = self.compare("Less", &a, &b);
                        self.choose(&c, &a, &b)
                    }
                    BinaryOp::Max => {
                        let c = self.compare("Greater", &a, &b);
                        self.choose(&c, &a, &b)
                    }
                    BinaryOp::DivTrunc => {
                        let q = self.arith("Div", &a, &b);
                        self.trunc(&q)
                    }
                    BinaryOp::Mod | BinaryOp::Rem => {
                        let q = self.arith("Div", &a, &b);
                        let w = if *op == BinaryOp::Mod {
                            self.unary("Floor", &q)
                        } else {
                            self.trunc(&q)
                        };
                        let p = self.arith("Mul", &w, &b);
                        self.arith("Sub", &a, &p)
                    }
                    BinaryOp::And | BinaryOp::Or => {
                        let (x, y) = (self.truthy(&a), self.truthy(&b));
                        let r = self.logic(*op == BinaryOp::And, &x, &y);
                        self.number(&r)
                    }
                }
            }
            FnExpr::PowI(a, n) => {
                // By squaring, as causa-sim's `powi` (LLVM's).
                let mut a = self.fexpr(st, a, f, depth)?;
                let recip = *n < 0;
                let mut n = *n;
                let mut r = V::C(1.0);
                loop {
                    if n & 1 != 0 {
                        r = self.arith("Mul", &r, &a);
                    }
                    n /= 2;
                    if n == 0 {
                        break;
                    }
                    a = self.arith("Mul", &a, &a);
                }
                if recip {
                    self.arith("Div", &V::C(1.0), &r)
                } else {
                    r
                }
            }
            FnExpr::Compare(op, a, b) => {
                let a = self.fexpr(st, a, f, depth)?;
                let b = self.fexpr(st, b, f, depth)?;
                let c = match op {
                    CmpOp::Lt => self.compare("Less", &a, &b),
                    CmpOp::Le => self.compare("LessOrEqual", &a, &b),
                    CmpOp::Gt => self.compare("Greater", &a, &b),
                    CmpOp::Ge => self.compare("GreaterOrEqual", &a, &b),
                    CmpOp::Eq => self.compare_eq(&a, &b),
                    CmpOp::Ne => {
                        let e = self.compare_eq(&a, &b);
                        self.not_b(&e)
                    }
                };
                self.number(&c)
            }
            FnExpr::Select(c, a, b) => {
                let c = self.fexpr(st, c, f, depth)?;
                let ct = self.truthy(&c);
                // Only the branch taken is evaluated: its failures only.
                let before = std::mem::replace(&mut st.efail, B::C(false));
                let live = st.live.clone();
                st.live = self.logic(true, &live, &ct);
                let a = self.fexpr(st, a, f, depth)?;
                let fa = std::mem::replace(&mut st.efail, B::C(false));
                let nt = self.not_b(&ct);
                st.live = self.logic(true, &live, &nt);
                let b = self.fexpr(st, b, f, depth)?;
                let fb = std::mem::replace(&mut st.efail, B::C(false));
                st.live = live;
                let fa = self.logic(true, &ct, &fa);
                let fb = self.logic(true, &nt, &fb);
                let e = self.logic(false, &before, &fa);
                st.efail = self.logic(false, &e, &fb);
                self.choose(&ct, &a, &b)
            }
            FnExpr::Call { function, args } => {
                let callee = solve::split_callable(function)
                    .and_then(|(g, k)| f.callees.get(g).map(|j| (*j, k)));
                let Some((j, k)) = callee else {
                    return Err(format!(
                        "the function `{function}` called by the function `{}`",
                        f.name
                    ));
                };
                let mut a = Vec::new();
                for x in args {
                    a.push(self.fexpr(st, x, f, depth)?);
                }
                let live = st.live.clone();
                let outs = self.inline(j, &a, &live, depth + 1)?;
                outs.get(k)
                    .cloned()
                    .ok_or_else(|| format!("output {k} of the function `{function}`"))?
            }
            FnExpr::Index { index, items } => {
                let i = self.fexpr(st, index, f, depth)?;
                let ok = self.in_range(&i, items.len());
                let bad = self.not_b(&ok);
                st.efail = self.logic(false, &st.efail, &bad);
                // Only the item taken is evaluated: its failures only.
                let mut v = V::C(f64::NAN);
                for (k, x) in items.iter().enumerate().rev() {
                    let at = self.compare_eq(&i, &V::C((k + 1) as f64));
                    let before = std::mem::replace(&mut st.efail, B::C(false));
                    let xv = self.fexpr(st, x, f, depth)?;
                    let fx = std::mem::replace(&mut st.efail, B::C(false));
                    let fx = self.logic(true, &at, &fx);
                    st.efail = self.logic(false, &before, &fx);
                    v = self.choose(&at, &xv, &v);
                }
                v
            }
        })
    }

    /// `x` rounded toward zero.
    fn trunc(&mut self, x: &V) -> V {
        let neg = self.compare("Less", x, &V::C(0.0));
        let c = self.unary("Ceil", x);
        let fl = self.unary("Floor", x);
        self.choose(&neg, &c, &fl)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodes_a_small_graph() {
        let text = r#"<ir_version: 8, opset_import: ["" : 17], producer_name: "causa">
g (double[1] x) => (double[1] y) {
  c = Constant <value = double[1] {2.5}> ()
  y = Mul (x, c)
}"#;
        let bytes = encode(text).unwrap();
        // ModelProto: ir_version 8 first, then the producer name.
        assert_eq!(&bytes[..2], &[0x08, 8]);
        assert_eq!(&bytes[2..4], &[0x12, 5]);
        assert_eq!(&bytes[4..9], b"causa");
        // The double 2.5 appears little-endian in the tensor's double_data.
        let le = 2.5f64.to_le_bytes();
        assert!(bytes.windows(8).any(|w| w == le));
        assert!(bytes.windows(3).any(|w| w == b"Mul"));
    }

    #[test]
    fn reports_the_line_of_an_error() {
        let text = "<ir_version: 8>\ng (double[1] x) => (double[1] y) {\n  y = Mul (x,\n}";
        let e = encode(text).unwrap_err();
        assert!(e.starts_with("line 4"), "{e}");
    }

    #[test]
    fn nodes_of_an_expression() {
        let e = Expr::Binary {
            bin: Bin::Mul,
            lhs: Box::new(Expr::Number { value: 2.0 }),
            rhs: Box::new(Expr::Call {
                function: Builtin::Sin,
                args: vec![Expr::Var {
                    name: "x".into(),
                    ident: "x_".into(),
                }],
            }),
        };
        let text = nodes(&e, "y").unwrap();
        assert_eq!(
            text,
            "  _y_1 = Constant <value = double[1] {2.0}> ()\n  _y_2 = Sin (x_)\n  y = Mul (_y_1, _y_2)\n"
        );
    }
}
