//! Compiled Modelica functions ([`solve::Function`], MLS 12.4): an
//! interpreter of their imperative bodies over f64, and over forward-mode
//! dual numbers for exact partial derivatives (the body run once per
//! argument, seeded with that argument's unit tangent). Each output of a
//! function becomes a [`NativeFn`] (its callable name `name@k`), so the
//! interpreter, the JIT (through its trampoline) and AD call it like an
//! external function. The function is pure (MLS 12.3), so its outputs and
//! Jacobians are cached by their arguments (up to [`CACHE_ENTRIES`]
//! argument vectors) and shared by its callables.
//!
//! A failure (a failed `assert`, a loop that runs more than
//! [`MAX_ITERATIONS`] times, an index out of range) makes the call return
//! NaN, which the simulator reports as a non-finite value; the message is
//! kept for that report ([`take_error`]).

use crate::functions::{NativeFn, NativeScalarFn};
use crate::math;
use causa_ir::solve::{self, BinaryOp, CmpOp, FnExpr, FnExtArg, FnExtKind, FnStmt, UnaryOp};
use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};

/// The most loop iterations one call may run (all its loops together).
pub const MAX_ITERATIONS: u64 = 10_000_000;

thread_local! {
    static LAST_ERROR: RefCell<Option<String>> = const { RefCell::new(None) };
}

pub(crate) fn set_error(message: String) {
    LAST_ERROR.with(|e| *e.borrow_mut() = Some(message));
}

/// The message of the last failed call of a compiled function on this
/// thread, cleared by reading it.
pub fn take_error() -> Option<String> {
    LAST_ERROR.with(|e| e.borrow_mut().take())
}

/// A body expression with its calls resolved to native functions.
#[derive(Clone, Debug)]
enum E {
    Const(f64),
    Var(usize),
    Unary(UnaryOp, Box<E>),
    Binary(BinaryOp, Box<E>, Box<E>),
    PowI(Box<E>, i32),
    Compare(CmpOp, Box<E>, Box<E>),
    Select(Box<E>, Box<E>, Box<E>),
    Call(usize, Vec<E>),
    Index(Box<E>, Vec<E>),
}

#[derive(Clone, Debug)]
enum S {
    Assign(usize, E),
    AssignIndex(E, Vec<usize>, E),
    If(Vec<(E, Vec<S>)>, Vec<S>),
    While(E, Vec<S>),
    For(usize, E, E, E, Vec<S>),
    Break,
    Return,
    Assert(E, String),
    /// An external function: its name, arguments and return variable.
    External(String, Vec<XArg>, Option<usize>),
}

/// An argument of an external call ([`FnExtArg`] resolved).
#[derive(Clone, Debug)]
enum XArg {
    In(FnExtKind, Vec<usize>, Vec<E>),
    Str(String),
    Out(FnExtKind, Vec<usize>, Vec<usize>),
}

/// A function ready to run: its body with resolved callees.
pub struct Compiled {
    pub name: String,
    n_inputs: usize,
    n_vars: usize,
    outputs: Vec<usize>,
    body: Vec<S>,
    callees: Vec<NativeFn>,
    /// Calls no cache answers (the body has effects).
    impure: bool,
    /// The simulation's external objects and hidden states (the state an
    /// impure random generator keeps), shared by every call.
    objects: Arc<causa_extfun::Objects>,
}

/// The numbers a body runs on: f64, or a value with one tangent.
trait Num: Copy {
    fn c(v: f64) -> Self;
    fn val(self) -> f64;
    fn unary(op: UnaryOp, a: Self) -> Self;
    fn binary(op: BinaryOp, a: Self, b: Self) -> Self;
    fn powi(a: Self, n: i32) -> Self;
    fn call(f: &NativeFn, args: &[Self]) -> Self;
    /// The tangent (zero for plain values).
    fn tangent(self) -> f64;
}

impl Num for f64 {
    fn c(v: f64) -> f64 {
        v
    }
    fn val(self) -> f64 {
        self
    }
    fn unary(op: UnaryOp, a: f64) -> f64 {
        math::unary(op, a)
    }
    fn binary(op: BinaryOp, a: f64, b: f64) -> f64 {
        math::binary(op, a, b)
    }
    fn powi(a: f64, n: i32) -> f64 {
        math::causa_powi(a, n)
    }
    fn call(f: &NativeFn, args: &[f64]) -> f64 {
        (f.f)(args)
    }
    fn tangent(self) -> f64 {
        0.0
    }
}

/// A dual number `v + d ε`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual {
    pub v: f64,
    pub d: f64,
}

impl Num for Dual {
    fn c(v: f64) -> Dual {
        Dual { v, d: 0.0 }
    }
    fn tangent(self) -> f64 {
        self.d
    }
    fn val(self) -> f64 {
        self.v
    }
    fn unary(op: UnaryOp, a: Dual) -> Dual {
        let v = math::unary(op, a.v);
        if a.d == 0.0 {
            // Also where the derivative is infinite (`sqrt` at 0).
            return Dual { v, d: 0.0 };
        }
        let x = a.v;
        let dfdx = match op {
            UnaryOp::Neg => -1.0,
            UnaryOp::Not | UnaryOp::Sign | UnaryOp::Floor | UnaryOp::Ceil => 0.0,
            UnaryOp::Abs => math::sign(x),
            UnaryOp::Sqrt => 0.5 / v,
            UnaryOp::Sin => math::causa_cos(x),
            UnaryOp::Cos => -math::causa_sin(x),
            UnaryOp::Tan => 1.0 / (math::causa_cos(x) * math::causa_cos(x)),
            UnaryOp::Asin => 1.0 / (1.0 - x * x).sqrt(),
            UnaryOp::Acos => -1.0 / (1.0 - x * x).sqrt(),
            UnaryOp::Atan => 1.0 / (1.0 + x * x),
            UnaryOp::Sinh => math::causa_cosh(x),
            UnaryOp::Cosh => math::causa_sinh(x),
            UnaryOp::Tanh => 1.0 - v * v,
            UnaryOp::Exp => v,
            UnaryOp::Log => 1.0 / x,
            UnaryOp::Log10 => 1.0 / (x * std::f64::consts::LN_10),
        };
        Dual { v, d: dfdx * a.d }
    }
    fn binary(op: BinaryOp, a: Dual, b: Dual) -> Dual {
        let v = math::binary(op, a.v, b.v);
        let d = match op {
            BinaryOp::Add => a.d + b.d,
            BinaryOp::Sub => a.d - b.d,
            BinaryOp::Mul => a.d * b.v + a.v * b.d,
            BinaryOp::Div => (a.d - v * b.d) / b.v,
            BinaryOp::Pow => {
                let mut d = 0.0;
                if a.d != 0.0 {
                    d += b.v * math::causa_pow(a.v, b.v - 1.0) * a.d;
                }
                if b.d != 0.0 {
                    d += v * math::causa_log(a.v) * b.d;
                }
                d
            }
            BinaryOp::Atan2 => (b.v * a.d - a.v * b.d) / (a.v * a.v + b.v * b.v),
            BinaryOp::Min => {
                if a.v < b.v {
                    a.d
                } else {
                    b.d
                }
            }
            BinaryOp::Max => {
                if a.v > b.v {
                    a.d
                } else {
                    b.d
                }
            }
            BinaryOp::Mod => a.d - (a.v / b.v).floor() * b.d,
            BinaryOp::Rem => a.d - (a.v / b.v).trunc() * b.d,
            BinaryOp::DivTrunc | BinaryOp::And | BinaryOp::Or => 0.0,
        };
        Dual { v, d }
    }
    fn powi(a: Dual, n: i32) -> Dual {
        let v = math::causa_powi(a.v, n);
        let d = if a.d == 0.0 || n == 0 {
            0.0
        } else {
            f64::from(n) * math::causa_powi(a.v, n - 1) * a.d
        };
        Dual { v, d }
    }
    fn call(f: &NativeFn, args: &[Dual]) -> Dual {
        let vals: Vec<f64> = args.iter().map(|a| a.v).collect();
        let v = (f.f)(&vals);
        let mut d = 0.0;
        for (k, a) in args.iter().enumerate() {
            if a.d != 0.0 {
                d += match f.partials.get(k) {
                    Some(p) => p(&vals) * a.d,
                    None => f64::NAN,
                };
            }
        }
        Dual { v, d }
    }
}

enum Flow {
    Normal,
    Break,
    Return,
}

impl Compiled {
    fn eval<N: Num>(&self, e: &E, vars: &[N]) -> Result<N, String> {
        Ok(match e {
            E::Const(v) => N::c(*v),
            E::Var(k) => vars[*k],
            E::Unary(op, a) => N::unary(*op, self.eval(a, vars)?),
            E::Binary(op, a, b) => N::binary(*op, self.eval(a, vars)?, self.eval(b, vars)?),
            E::PowI(a, n) => N::powi(self.eval(a, vars)?, *n),
            E::Compare(op, a, b) => N::c(math::compare(
                *op,
                self.eval(a, vars)?.val(),
                self.eval(b, vars)?.val(),
            )),
            E::Select(c, a, b) => {
                if math::truthy(self.eval(c, vars)?.val()) {
                    self.eval(a, vars)?
                } else {
                    self.eval(b, vars)?
                }
            }
            E::Call(f, args) => {
                let a = args
                    .iter()
                    .map(|x| self.eval(x, vars))
                    .collect::<Result<Vec<N>, _>>()?;
                N::call(&self.callees[*f], &a)
            }
            E::Index(index, items) => {
                let k = self.position(self.eval(index, vars)?.val(), items.len())?;
                self.eval(&items[k], vars)?
            }
        })
    }

    /// The 0-based position of a 1-based `index` into `n` elements.
    fn position(&self, index: f64, n: usize) -> Result<usize, String> {
        if index >= 1.0 && index <= n as f64 && index.fract() == 0.0 {
            Ok(index as usize - 1)
        } else {
            Err(format!(
                "`{}`: the index {index} is outside 1..{n}",
                self.name
            ))
        }
    }

    fn exec<N: Num>(&self, body: &[S], vars: &mut [N], budget: &mut u64) -> Result<Flow, String> {
        for s in body {
            match s {
                S::Assign(k, e) => vars[*k] = self.eval(e, vars)?,
                S::AssignIndex(index, targets, e) => {
                    let k = self.position(self.eval(index, vars)?.val(), targets.len())?;
                    vars[targets[k]] = self.eval(e, vars)?;
                }
                S::If(branches, else_body) => {
                    let mut taken = else_body;
                    for (c, b) in branches {
                        if math::truthy(self.eval(c, vars)?.val()) {
                            taken = b;
                            break;
                        }
                    }
                    match self.exec(taken, vars, budget)? {
                        Flow::Normal => {}
                        flow => return Ok(flow),
                    }
                }
                S::While(c, b) => {
                    while math::truthy(self.eval(c, vars)?.val()) {
                        self.count(budget)?;
                        match self.exec(b, vars, budget)? {
                            Flow::Normal => {}
                            Flow::Break => break,
                            Flow::Return => return Ok(Flow::Return),
                        }
                    }
                }
                S::For(k, start, step, stop, b) => {
                    let a = self.eval(start, vars)?.val();
                    let s = self.eval(step, vars)?.val();
                    let z = self.eval(stop, vars)?.val();
                    if s == 0.0 || !(a.is_finite() && s.is_finite() && z.is_finite()) {
                        return Err(format!(
                            "`{}`: the for-loop range {a}:{s}:{z} is not valid",
                            self.name
                        ));
                    }
                    // The iterations of `a:s:z` (MLS 10.4.2.2).
                    let n = ((z - a) / s + 1e-10).floor() + 1.0;
                    let n = n.max(0.0) as u64;
                    for i in 0..n {
                        self.count(budget)?;
                        vars[*k] = N::c(a + i as f64 * s);
                        match self.exec(b, vars, budget)? {
                            Flow::Normal => {}
                            Flow::Break => break,
                            Flow::Return => return Ok(Flow::Return),
                        }
                    }
                }
                S::Break => return Ok(Flow::Break),
                S::Return => return Ok(Flow::Return),
                S::Assert(c, message) => {
                    if !math::truthy(self.eval(c, vars)?.val()) {
                        return Err(format!("assertion failed in `{}`: {message}", self.name));
                    }
                }
                S::External(function, args, result) => {
                    self.external(function, args, *result, vars)?;
                }
            }
        }
        Ok(Flow::Normal)
    }

    /// Runs an external function on the values of its arguments. Its
    /// outputs have zero tangents: exact where the Real inputs do not vary
    /// (Integer states of random generators), and an error otherwise, since
    /// external functions have no derivatives here.
    fn external<N: Num>(
        &self,
        function: &str,
        args: &[XArg],
        result: Option<usize>,
        vars: &mut [N],
    ) -> Result<(), String> {
        let value = |kind: FnExtKind, x: f64| match kind {
            FnExtKind::Real => causa_extfun::Value::Real(x),
            FnExtKind::Integer => causa_extfun::Value::Integer(x as i64),
            FnExtKind::Boolean => causa_extfun::Value::Boolean(math::truthy(x)),
        };
        let mut values = Vec::with_capacity(args.len());
        for a in args {
            values.push(match a {
                XArg::In(kind, dims, items) => {
                    let mut data = Vec::with_capacity(items.len());
                    for e in items {
                        let x = self.eval(e, vars)?;
                        if x.tangent() != 0.0 {
                            return Err(format!(
                                "`{}`: the external function `{function}` has no derivative",
                                self.name
                            ));
                        }
                        data.push(x.val());
                    }
                    if dims.is_empty() {
                        value(*kind, data.first().copied().unwrap_or(f64::NAN))
                    } else {
                        causa_extfun::Value::Array {
                            dims: dims.clone(),
                            data,
                        }
                    }
                }
                XArg::Str(s) => causa_extfun::Value::String(s.clone()),
                XArg::Out(kind, dims, out) => {
                    let data: Vec<f64> = out
                        .iter()
                        .map(|&k| {
                            let x = vars[k].val();
                            if x.is_nan() { 0.0 } else { x }
                        })
                        .collect();
                    if dims.is_empty() {
                        value(*kind, data.first().copied().unwrap_or(0.0))
                    } else {
                        causa_extfun::Value::Array {
                            dims: dims.clone(),
                            data,
                        }
                    }
                }
            });
        }
        let ret = causa_extfun::call(function, &mut values, &self.objects)
            .map_err(|e| format!("`{}`: `{function}`: {e}", self.name))?;
        for (a, v) in args.iter().zip(&values) {
            if let XArg::Out(_, _, out) = a {
                let data = match v {
                    causa_extfun::Value::Array { data, .. } => data.clone(),
                    other => vec![other.num()?],
                };
                if data.len() != out.len() {
                    return Err(format!(
                        "`{function}` returned {} values for an output of {}",
                        data.len(),
                        out.len()
                    ));
                }
                for (&k, x) in out.iter().zip(data) {
                    vars[k] = N::c(x);
                }
            }
        }
        if let Some(k) = result {
            let v = ret.ok_or_else(|| format!("`{function}` returned no value"))?;
            vars[k] = N::c(v.num()?);
        }
        Ok(())
    }

    fn count(&self, budget: &mut u64) -> Result<(), String> {
        *budget += 1;
        if *budget > MAX_ITERATIONS {
            return Err(format!(
                "`{}` runs more than {MAX_ITERATIONS} loop iterations",
                self.name
            ));
        }
        Ok(())
    }

    fn run<N: Num>(&self, args: &[N]) -> Result<Vec<N>, String> {
        if args.len() != self.n_inputs {
            return Err(format!(
                "`{}` takes {} arguments, got {}",
                self.name,
                self.n_inputs,
                args.len()
            ));
        }
        let mut vars = vec![N::c(f64::NAN); self.n_vars];
        vars[..args.len()].copy_from_slice(args);
        let mut budget = 0;
        self.exec(&self.body, &mut vars, &mut budget)?;
        Ok(self.outputs.iter().map(|&k| vars[k]).collect())
    }

    /// The outputs at `args`.
    pub fn values(&self, args: &[f64]) -> Result<Vec<f64>, String> {
        self.run(args)
    }

    /// `jacobian[k][j]` = ∂output_k/∂args_j, by one dual-number run per
    /// argument.
    pub fn jacobian(&self, args: &[f64]) -> Result<Vec<Vec<f64>>, String> {
        let mut jac = vec![vec![0.0; args.len()]; self.outputs.len()];
        let mut duals: Vec<Dual> = args.iter().map(|&v| Dual { v, d: 0.0 }).collect();
        for j in 0..args.len() {
            duals[j].d = 1.0;
            let out = self.run(&duals)?;
            duals[j].d = 0.0;
            for (k, o) in out.iter().enumerate() {
                jac[k][j] = o.d;
            }
        }
        Ok(jac)
    }
}

/// The most argument vectors a function's cache keeps (it is emptied when
/// full): a model calls one function from many places at different
/// arguments in each evaluation, and its right-hand side, Jacobian and
/// algebraics programs call them again at the same arguments.
const CACHE_ENTRIES: usize = 1024;

/// The evaluations of one function by their arguments (bit patterns),
/// shared by its callables.
#[derive(Default)]
struct Cache {
    values: HashMap<Vec<u64>, Result<Vec<f64>, String>>,
    jac: HashMap<Vec<u64>, Result<Vec<Vec<f64>>, String>>,
}

fn key(args: &[f64]) -> Vec<u64> {
    args.iter().map(|v| v.to_bits()).collect()
}

struct Shared {
    compiled: Compiled,
    cache: Mutex<Cache>,
}

impl Shared {
    fn value(&self, k: usize, args: &[f64]) -> f64 {
        if self.compiled.impure {
            return match self.compiled.values(args) {
                Ok(v) => v[k],
                Err(m) => {
                    set_error(m);
                    f64::NAN
                }
            };
        }
        let mut c = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        let key = key(args);
        if !c.values.contains_key(&key) {
            if c.values.len() >= CACHE_ENTRIES {
                c.values.clear();
            }
            let v = self.compiled.values(args);
            c.values.insert(key.clone(), v);
        }
        match &c.values[&key] {
            Ok(v) => v[k],
            Err(m) => {
                set_error(m.clone());
                f64::NAN
            }
        }
    }

    fn partial(&self, k: usize, j: usize, args: &[f64]) -> f64 {
        if self.compiled.impure {
            return match self.compiled.jacobian(args) {
                Ok(jac) => jac[k][j],
                Err(m) => {
                    set_error(m);
                    f64::NAN
                }
            };
        }
        let mut c = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        let key = key(args);
        if !c.jac.contains_key(&key) {
            if c.jac.len() >= CACHE_ENTRIES {
                c.jac.clear();
            }
            let jac = self.compiled.jacobian(args);
            c.jac.insert(key.clone(), jac);
        }
        match &c.jac[&key] {
            Ok(jac) => jac[k][j],
            Err(m) => {
                set_error(m.clone());
                f64::NAN
            }
        }
    }
}

/// Resolves the callables of a model's compiled functions, and the
/// functions their bodies call (`other` gives the builtins and external
/// functions by name and arity).
pub(crate) struct Linker<'m> {
    functions: HashMap<&'m str, &'m solve::Function>,
    done: HashMap<String, Arc<Shared>>,
    busy: HashSet<String>,
    objects: Arc<causa_extfun::Objects>,
}

impl<'m> Linker<'m> {
    pub(crate) fn new(
        functions: &'m [solve::Function],
        objects: Arc<causa_extfun::Objects>,
    ) -> Linker<'m> {
        Linker {
            functions: functions.iter().map(|f| (f.name.as_str(), f)).collect(),
            done: HashMap::new(),
            busy: HashSet::new(),
            objects,
        }
    }

    /// The native function of callable `name` (`function@k`), `None` when
    /// it is not one of a compiled function.
    pub(crate) fn callable(
        &mut self,
        name: &str,
        other: &dyn Fn(&str, usize) -> Result<NativeFn, String>,
    ) -> Option<Result<NativeFn, String>> {
        let (function, k) = solve::split_callable(name)?;
        if !self.functions.contains_key(function) {
            return None;
        }
        Some(self.shared(function, other).and_then(|shared| {
            if k >= shared.compiled.outputs.len() {
                return Err(format!("`{function}` has no output {k}"));
            }
            Ok(native(name, k, &shared))
        }))
    }

    fn shared(
        &mut self,
        name: &str,
        other: &dyn Fn(&str, usize) -> Result<NativeFn, String>,
    ) -> Result<Arc<Shared>, String> {
        if let Some(s) = self.done.get(name) {
            return Ok(Arc::clone(s));
        }
        let f = *self
            .functions
            .get(name)
            .ok_or_else(|| format!("unknown function `{name}`"))?;
        if !self.busy.insert(name.to_owned()) {
            return Err(format!("`{name}` calls itself, which is not supported"));
        }
        let mut callees = Vec::new();
        let mut index = HashMap::new();
        let body = self.stmts(&f.body, &mut callees, &mut index, other);
        self.busy.remove(name);
        let n_vars = f.n_vars as usize;
        let check = |k: u32| -> Result<usize, String> {
            if (k as usize) < n_vars {
                Ok(k as usize)
            } else {
                Err(format!("`{name}`: variable v{k} out of range"))
            }
        };
        if f.n_inputs as usize > n_vars {
            return Err(format!("`{name}` has more inputs than variables"));
        }
        let compiled = Compiled {
            name: name.to_owned(),
            n_inputs: f.n_inputs as usize,
            n_vars,
            outputs: f
                .outputs
                .iter()
                .map(|&k| check(k))
                .collect::<Result<_, _>>()?,
            body: body?,
            callees,
            impure: f.impure,
            objects: Arc::clone(&self.objects),
        };
        validate(&compiled.body, n_vars, &compiled.name)?;
        let shared = Arc::new(Shared {
            compiled,
            cache: Mutex::new(Cache::default()),
        });
        self.done.insert(name.to_owned(), Arc::clone(&shared));
        Ok(shared)
    }

    fn stmts(
        &mut self,
        body: &[FnStmt],
        callees: &mut Vec<NativeFn>,
        index: &mut HashMap<(String, usize), usize>,
        other: &dyn Fn(&str, usize) -> Result<NativeFn, String>,
    ) -> Result<Vec<S>, String> {
        let mut out = Vec::with_capacity(body.len());
        for s in body {
            let mut ex = |e: &FnExpr| self.expr(e, callees, index, other);
            out.push(match s {
                FnStmt::Assign { var, value } => S::Assign(*var as usize, ex(value)?),
                FnStmt::AssignIndex { index, vars, value } => S::AssignIndex(
                    ex(index)?,
                    vars.iter().map(|&k| k as usize).collect(),
                    ex(value)?,
                ),
                FnStmt::If {
                    branches,
                    else_body,
                } => {
                    let mut bs = Vec::with_capacity(branches.len());
                    for (c, b) in branches {
                        let c = self.expr(c, callees, index, other)?;
                        bs.push((c, self.stmts(b, callees, index, other)?));
                    }
                    S::If(bs, self.stmts(else_body, callees, index, other)?)
                }
                FnStmt::While { condition, body } => {
                    let c = ex(condition)?;
                    S::While(c, self.stmts(body, callees, index, other)?)
                }
                FnStmt::For {
                    var,
                    start,
                    step,
                    stop,
                    body,
                } => {
                    let (a, s, z) = (ex(start)?, ex(step)?, ex(stop)?);
                    S::For(
                        *var as usize,
                        a,
                        s,
                        z,
                        self.stmts(body, callees, index, other)?,
                    )
                }
                FnStmt::Break => S::Break,
                FnStmt::Return => S::Return,
                FnStmt::Assert {
                    condition, message, ..
                } => S::Assert(ex(condition)?, message.clone()),
                FnStmt::External {
                    function,
                    args,
                    result,
                } => {
                    if !causa_extfun::is_known(function) && !causa_extfun::uses_files(function) {
                        return Err(format!("the external function `{function}` cannot be run"));
                    }
                    let mut xs = Vec::with_capacity(args.len());
                    for a in args {
                        let dims = |d: &[u32]| d.iter().map(|&n| n as usize).collect();
                        xs.push(match a {
                            FnExtArg::In {
                                kind,
                                dims: d,
                                items,
                            } => XArg::In(
                                *kind,
                                dims(d),
                                items
                                    .iter()
                                    .map(|e| self.expr(e, callees, index, other))
                                    .collect::<Result<_, _>>()?,
                            ),
                            FnExtArg::Str(s) => XArg::Str(s.clone()),
                            FnExtArg::Out {
                                kind,
                                dims: d,
                                vars,
                            } => XArg::Out(
                                *kind,
                                dims(d),
                                vars.iter().map(|&k| k as usize).collect(),
                            ),
                        });
                    }
                    S::External(function.clone(), xs, result.map(|k| k as usize))
                }
            });
        }
        Ok(out)
    }

    fn expr(
        &mut self,
        e: &FnExpr,
        callees: &mut Vec<NativeFn>,
        index_of: &mut HashMap<(String, usize), usize>,
        other: &dyn Fn(&str, usize) -> Result<NativeFn, String>,
    ) -> Result<E, String> {
        let mut go = |x: &FnExpr| self.expr(x, callees, index_of, other).map(Box::new);
        Ok(match e {
            FnExpr::Const(v) => E::Const(*v),
            FnExpr::Var(k) => E::Var(*k as usize),
            FnExpr::Unary(op, a) => E::Unary(*op, go(a)?),
            FnExpr::Binary(op, a, b) => E::Binary(*op, go(a)?, go(b)?),
            FnExpr::PowI(a, n) => E::PowI(go(a)?, *n),
            FnExpr::Compare(op, a, b) => E::Compare(*op, go(a)?, go(b)?),
            FnExpr::Select(c, a, b) => E::Select(go(c)?, go(a)?, go(b)?),
            FnExpr::Index { index, items } => {
                let i = go(index)?;
                let items = items
                    .iter()
                    .map(|a| self.expr(a, callees, index_of, other))
                    .collect::<Result<Vec<_>, _>>()?;
                E::Index(i, items)
            }
            FnExpr::Call { function, args } => {
                let args = args
                    .iter()
                    .map(|a| self.expr(a, callees, index_of, other))
                    .collect::<Result<Vec<_>, _>>()?;
                let key = (function.clone(), args.len());
                let k = match index_of.get(&key) {
                    Some(&k) => k,
                    None => {
                        let f = match self.callable(function, other) {
                            Some(r) => r?,
                            None => other(function, args.len())?,
                        };
                        if f.arity as usize != args.len() {
                            return Err(format!(
                                "`{function}` takes {} arguments, called with {}",
                                f.arity,
                                args.len()
                            ));
                        }
                        callees.push(f);
                        index_of.insert(key, callees.len() - 1);
                        callees.len() - 1
                    }
                };
                E::Call(k, args)
            }
        })
    }
}

/// Checks that every variable a body reads or writes exists.
fn validate(body: &[S], n_vars: usize, name: &str) -> Result<(), String> {
    fn expr(e: &E, n: usize) -> bool {
        match e {
            E::Const(_) => true,
            E::Var(k) => *k < n,
            E::Unary(_, a) | E::PowI(a, _) => expr(a, n),
            E::Binary(_, a, b) | E::Compare(_, a, b) => expr(a, n) && expr(b, n),
            E::Select(c, a, b) => expr(c, n) && expr(a, n) && expr(b, n),
            E::Call(_, args) => args.iter().all(|a| expr(a, n)),
            E::Index(i, items) => expr(i, n) && items.iter().all(|a| expr(a, n)),
        }
    }
    fn stmts(body: &[S], n: usize) -> bool {
        body.iter().all(|s| match s {
            S::Assign(k, e) => *k < n && expr(e, n),
            S::AssignIndex(i, ks, e) => ks.iter().all(|k| *k < n) && expr(i, n) && expr(e, n),
            S::If(bs, els) => bs.iter().all(|(c, b)| expr(c, n) && stmts(b, n)) && stmts(els, n),
            S::While(c, b) => expr(c, n) && stmts(b, n),
            S::For(k, a, s, z, b) => {
                *k < n && expr(a, n) && expr(s, n) && expr(z, n) && stmts(b, n)
            }
            S::Break | S::Return => true,
            S::Assert(c, _) => expr(c, n),
            S::External(_, args, result) => {
                result.is_none_or(|k| k < n)
                    && args.iter().all(|a| match a {
                        XArg::In(_, _, items) => items.iter().all(|e| expr(e, n)),
                        XArg::Str(_) => true,
                        XArg::Out(_, _, vars) => vars.iter().all(|k| *k < n),
                    })
            }
        })
    }
    if stmts(body, n_vars) {
        Ok(())
    } else {
        Err(format!("`{name}` uses a variable out of range"))
    }
}

fn native(name: &str, k: usize, shared: &Arc<Shared>) -> NativeFn {
    let n = shared.compiled.n_inputs;
    if shared.compiled.impure {
        // A function with effects takes its call's guard first and runs
        // only where the guard holds (programs evaluate both sides of a
        // `select`); it has no partials.
        let s = Arc::clone(shared);
        let f: NativeScalarFn = Arc::new(move |a: &[f64]| {
            if a.first().is_some_and(|&g| math::truthy(g)) {
                s.value(k, &a[1..])
            } else {
                0.0
            }
        });
        let zero: NativeScalarFn = Arc::new(|_: &[f64]| 0.0);
        return NativeFn {
            name: name.to_owned(),
            arity: n as u32 + 1,
            f,
            partials: vec![zero; n + 1],
        };
    }
    let f: NativeScalarFn = {
        let s = Arc::clone(shared);
        Arc::new(move |a: &[f64]| s.value(k, a))
    };
    let partials = (0..n)
        .map(|j| {
            let s = Arc::clone(shared);
            Arc::new(move |a: &[f64]| s.partial(k, j, a)) as NativeScalarFn
        })
        .collect();
    NativeFn {
        name: name.to_owned(),
        arity: n as u32,
        f,
        partials,
    }
}

/// A compiled function ready to run, with no callees other than
/// `other`'s (for tests and tools).
pub fn compile(
    functions: &[solve::Function],
    name: &str,
    other: &dyn Fn(&str, usize) -> Result<NativeFn, String>,
) -> Result<Arc<Compiled>, String> {
    let mut linker = Linker::new(functions, Arc::new(causa_extfun::Objects::new()));
    let shared = linker.shared(name, other)?;
    // `Shared` holds the cache; a standalone handle needs only the body.
    Ok(Arc::new(Compiled {
        name: shared.compiled.name.clone(),
        n_inputs: shared.compiled.n_inputs,
        n_vars: shared.compiled.n_vars,
        outputs: shared.compiled.outputs.clone(),
        body: shared.compiled.body.clone(),
        callees: shared.compiled.callees.clone(),
        impure: shared.compiled.impure,
        objects: Arc::clone(&shared.compiled.objects),
    }))
}
