//! Modelica functions compiled for calls during simulation (MLS 12.4):
//! when inlining a call fails because the function's control flow depends
//! on values known only during simulation (a `while` loop on a state, a
//! `return` that leaves an output unassigned on some path), the function's
//! algorithm is lowered to an imperative [`solve::Function`] body and the
//! call stays a call of its outputs ([`solve::Function::callable`]).
//!
//! The lowering runs the same evaluator as inlining, with every local
//! variable bound to mutable variables (`$fvK`): expressions evaluate to
//! trees over them (calls of functions that inline are inlined into those
//! trees), and statements are emitted instead of executed: `if` and
//! `while` with conditions known only during simulation become `If` and
//! `While`, `for` over a known range is unrolled (inside a loop that
//! `break` leaves), a `for` over a range known only during simulation
//! becomes `For`, `assert` becomes `Assert`. The function is specialised
//! to its arguments' shapes and to the inputs known as literals at the call
//! site (sizes, flags, constant records); the other inputs are passed as
//! scalar arguments (arrays row-major, records field by field).

use crate::expand::Expander;
use crate::sym;
use crate::value::{VResult, Val};
use causa_ir::ast::{BinaryOp as AstOp, UnaryOp as AstUnary};
use causa_ir::flat::{self, Expr, RefPart, StatementKind, Subscript};
use causa_ir::solve::{self, BinaryOp, CmpOp, FnExpr, FnStmt, UnaryOp};
use std::collections::HashMap;

/// The most statements an unrolled `for` loop over a known range may
/// emit; a longer loop stays a run-time loop.
const MAX_UNROLL: usize = 4096;

/// The pseudo-builtin of an array element at an index known only during
/// simulation (`pick`).
const PICK: &str = "$pick";

/// Arguments of at most this many operations (`pre(b[k])`, `2 * x`) are
/// copied into every output's call rather than shared.
const SHARED_ARGUMENT_SIZE: usize = 4;

/// Variables larger than this (scalar count) are refused.
const MAX_VARS: u32 = 200_000;

/// The name of variable `k` of the function being compiled.
fn var_name(k: u32) -> String {
    format!("$fv{k}")
}

/// The variable a scalar expression names, if it is one.
fn var_of(e: &Expr) -> Option<u32> {
    sym::try_ref_name(e)?.strip_prefix("$fv")?.parse().ok()
}

/// The compiled functions of a model and the state of the compilations in
/// progress (innermost last).
#[derive(Default)]
pub(crate) struct CompileState {
    pub(crate) functions: Vec<solve::Function>,
    /// Specialisation key → index into `functions` and the outputs'
    /// shapes (their scalars are the output numbers).
    cache: HashMap<String, (usize, Vec<Val>)>,
    /// How many specialisations each Modelica function has.
    count: HashMap<String, usize>,
    stack: Vec<Ctx>,
}

impl CompileState {
    /// The compilations in progress, set aside while a parameter's value
    /// is evaluated in the model's scope.
    pub(crate) fn take_stack(&mut self) -> Vec<Ctx> {
        std::mem::take(&mut self.stack)
    }

    pub(crate) fn restore_stack(&mut self, stack: Vec<Ctx>) {
        self.stack = stack;
    }
}

pub(crate) struct Ctx {
    /// `frames.len()` of the compiled function's frame.
    depth: usize,
    n_vars: u32,
    /// The statement lists being filled, innermost last.
    bodies: Vec<Vec<FnStmt>>,
    /// `path.len()` when the compilation began: the branch conditions of
    /// inlined callees inside it come after.
    path_len: usize,
}

/// Whether an inlining error says that `f`'s control flow needs values
/// known only during simulation (the messages of `eval.rs`).
pub(crate) fn needs_run_time_flow(message: &str) -> bool {
    message.contains(crate::eval::RUN_TIME_CONDITION)
        || message.contains(crate::eval::MAY_LEAVE_UNASSIGNED)
        || message.contains(crate::eval::RUN_TIME_EFFECTS)
}

impl<'a> Expander<'a> {
    /// Whether the statements being executed belong to the function being
    /// compiled (not to a function inlined into its expressions).
    pub(crate) fn compiling_here(&self) -> bool {
        let c = self.compile.borrow();
        c.stack
            .last()
            .is_some_and(|x| x.depth == self.frames.borrow().len())
    }

    /// The branch conditions of the callees inlined into the function
    /// being compiled (empty when none is).
    pub(crate) fn compile_path(&self) -> Vec<Expr> {
        let start = self.compile.borrow().stack.last().map(|c| c.path_len);
        match start {
            Some(k) => self.path.borrow().get(k..).unwrap_or_default().to_vec(),
            None => Vec::new(),
        }
    }

    /// Whether a compilation is in progress (values hold its variables).
    pub(crate) fn compiling(&self) -> bool {
        !self.compile.borrow().stack.is_empty()
    }

    fn new_var(&self) -> VResult<u32> {
        let mut c = self.compile.borrow_mut();
        let ctx = c.stack.last_mut().ok_or("no function is being compiled")?;
        let k = ctx.n_vars;
        if k >= MAX_VARS {
            return Err(format!("more than {MAX_VARS} scalar variables"));
        }
        ctx.n_vars += 1;
        Ok(k)
    }

    fn emit(&self, s: FnStmt) {
        if let Some(ctx) = self.compile.borrow_mut().stack.last_mut()
            && let Some(body) = ctx.bodies.last_mut()
        {
            body.push(s);
        }
    }

    /// Runs `f` with a fresh statement list and returns what it emitted.
    fn emitted(&self, f: impl FnOnce() -> VResult<()>) -> VResult<Vec<FnStmt>> {
        if let Some(ctx) = self.compile.borrow_mut().stack.last_mut() {
            ctx.bodies.push(Vec::new());
        }
        let r = f();
        let body = self
            .compile
            .borrow_mut()
            .stack
            .last_mut()
            .and_then(|ctx| ctx.bodies.pop())
            .unwrap_or_default();
        r.map(|()| body)
    }

    /// A value of `v`'s shape made of fresh variables; scalars of `v` that
    /// are values (not placeholders of unassigned ones) are assigned to them.
    fn fresh_like(&self, v: Val) -> VResult<Val> {
        v.map(&mut |e| {
            let k = self.new_var()?;
            if !crate::eval::is_undef_expr(&e) {
                let value = self.lower(&e)?;
                self.emit(FnStmt::Assign { var: k, value });
            }
            Ok(sym::var(&var_name(k)))
        })
    }

    /// A large scalar of the function being compiled as a temporary
    /// variable assigned where it is evaluated (what an auxiliary variable
    /// is for inlining: later uses share it instead of copying the tree).
    pub(crate) fn temporary(&self, e: &Expr) -> Option<Expr> {
        let value = self.lower(e).ok()?;
        let k = self.new_var().ok()?;
        self.emit(FnStmt::Assign { var: k, value });
        Some(sym::var(&var_name(k)))
    }

    /// `a`, or a variable holding it when it is a larger expression (see
    /// [`Expander::compile_call`]).
    fn shared_argument(&self, a: Expr) -> Expr {
        if matches!(
            a,
            Expr::Ref(_) | Expr::Integer(_) | Expr::Real(_) | Expr::Bool(_) | Expr::String(_)
        ) || sym::size(&a) <= SHARED_ARGUMENT_SIZE
            || crate::eval::is_undef_expr(&a)
            || *self.in_value.borrow() > 0
        {
            return a;
        }
        if self.compiling() {
            return self.temporary(&a).unwrap_or(a);
        }
        let name = self.aux_name();
        self.aux.borrow_mut().push((name.clone(), a));
        sym::var(&name)
    }

    /// Compiles a call of `f` (its inputs already evaluated in the caller)
    /// and returns its outputs as calls of the compiled function.
    pub(crate) fn compile_call(
        &self,
        f: &'a flat::Function,
        positional: Vec<Val>,
        mut named: Vec<(&str, Val)>,
    ) -> VResult<Vec<Val>> {
        let depth = self.frames.borrow().len() + 1;
        self.frames.borrow_mut().push(HashMap::new());
        let path_len = self.path.borrow().len();
        self.compile.borrow_mut().stack.push(Ctx {
            depth,
            n_vars: 0,
            bodies: vec![Vec::new()],
            path_len,
        });
        let r = self.compile_inner(f, positional, &mut named);
        let ctx = self.compile.borrow_mut().stack.pop();
        self.frames.borrow_mut().pop();
        let (key, args, finished) = r?;
        let (index, shapes) =
            match finished {
                Some((outputs_vals, n_inputs)) => {
                    let ctx = ctx.ok_or("the compilation state was lost")?;
                    let mut outputs = Vec::new();
                    for v in &outputs_vals {
                        for e in v.clone().scalars() {
                            outputs.push(var_of(&e).ok_or_else(|| {
                                format!("`{}`: an output is not a variable", f.name)
                            })?);
                        }
                    }
                    let mut state = self.compile.borrow_mut();
                    let n = state.count.entry(f.name.clone()).or_insert(0);
                    *n += 1;
                    let name = if *n == 1 {
                        f.name.clone()
                    } else {
                        format!("{}#{n}", f.name)
                    };
                    let body = ctx.bodies.into_iter().next().unwrap_or_default();
                    state.functions.push(solve::Function {
                        name,
                        n_inputs,
                        n_vars: ctx.n_vars,
                        outputs,
                        body,
                        span: Some(f.span),
                        impure: self.has_effects(f),
                    });
                    let index = state.functions.len() - 1;
                    let mut k = 0usize;
                    let shapes = outputs_vals
                        .into_iter()
                        .map(|v| {
                            v.map(&mut |_| {
                                k += 1;
                                Ok(Expr::Integer(k as i64 - 1))
                            })
                        })
                        .collect::<VResult<Vec<_>>>()?;
                    state.cache.insert(key, (index, shapes.clone()));
                    (index, shapes)
                }
                None => self
                    .compile
                    .borrow()
                    .cache
                    .get(&key)
                    .cloned()
                    .ok_or("the compiled function was lost")?,
            };
        let name = self.compile.borrow().functions[index].name.clone();
        // Every output is a call with all the arguments: with several
        // outputs, an argument that is an expression (a buffer element
        // `if i == k then u else pre(b[k])`) is computed once, into a
        // temporary of the compiled caller or an auxiliary variable, not
        // copied into every output's call (an FFT's n outputs of n inputs,
        // nested three deep, built gigabytes).
        let n_out: usize = shapes.iter().map(|v| v.clone().scalars().len()).sum();
        let args = if n_out > 1 {
            args.into_iter().map(|a| self.shared_argument(a)).collect()
        } else {
            args
        };
        shapes
            .into_iter()
            .map(|v| {
                v.map(&mut |e| {
                    let Expr::Integer(k) = e else {
                        return Err("a compiled output without a number".into());
                    };
                    Ok(Expr::Call {
                        function: solve::callable_name(&name, k as usize),
                        builtin: false,
                        arguments: args.clone(),
                        named: Vec::new(),
                    })
                })
            })
            .collect()
    }

    /// Binds the inputs; when the specialisation is new, compiles the body.
    /// Returns the key, the call's scalar arguments and, for a new
    /// specialisation, the outputs' variables and the number of inputs.
    #[allow(clippy::type_complexity)]
    fn compile_inner(
        &self,
        f: &'a flat::Function,
        positional: Vec<Val>,
        named: &mut Vec<(&str, Val)>,
    ) -> VResult<(String, Vec<Expr>, Option<(Vec<Val>, u32)>)> {
        let mut positional = positional.into_iter();
        let mut key = f.name.clone();
        let mut args = Vec::new();
        let mut defaults = Vec::new();
        for v in &f.variables {
            if v.causality != flat::Causality::Input {
                continue;
            }
            let given = if let Some(k) = named.iter().position(|(n, _)| *n == v.name) {
                Some(named.swap_remove(k).1)
            } else {
                positional.next()
            };
            // The arguments were folded in the caller's body.
            let value = match given {
                Some(g) => g,
                None => {
                    // A default computed from earlier inputs is computed
                    // in the body.
                    let b = v
                        .binding
                        .as_ref()
                        .ok_or_else(|| format!("`{}` needs the argument `{}`", f.name, v.name))?;
                    let d = self.fold(self.val(b)?)?;
                    if d.any_scalar(&mut |e| {
                        let mut reads = false;
                        sym::walk(e, &mut |s| reads |= var_of(s).is_some());
                        reads
                    }) {
                        defaults.push((v.name.as_str(), d));
                        key.push_str(&format!("|{}=default", v.name));
                        continue;
                    }
                    d
                }
            };
            // An Integer or Boolean input whose value is known before the
            // simulation (a parameter: `realFFT(buf, nfi)`) specialises
            // the body too, since it may size the function's arrays.
            let value = match v.ty {
                flat::Type::Integer | flat::Type::Enumeration(_) => value.map(&mut |e| {
                    Ok(match self.eval(&e) {
                        Ok(x) if x.fract() == 0.0 && x.abs() < 1e15 => Expr::Integer(x as i64),
                        _ => e,
                    })
                })?,
                flat::Type::Boolean => value.map(&mut |e| {
                    Ok(match self.eval(&e) {
                        Ok(x) => Expr::Bool(x != 0.0),
                        _ => e,
                    })
                })?,
                _ => value,
            };
            // Literals specialise the body; other inputs are arguments.
            let run_time = value.any_scalar(&mut |e| {
                !matches!(
                    e,
                    Expr::Integer(_) | Expr::Real(_) | Expr::Bool(_) | Expr::String(_)
                )
            });
            let bound = if !run_time {
                key.push_str(&format!("|{}={value:?}", v.name));
                value
            } else {
                // Strings (a functional argument's function name) stay
                // literals of the specialisation.
                let shaped = value.map(&mut |e| {
                    if matches!(e, Expr::String(_)) {
                        return Ok(e);
                    }
                    args.push(e);
                    Ok(Expr::Integer(0))
                })?;
                key.push_str(&format!("|{}:{shaped:?}", v.name));
                shaped.map(&mut |e| {
                    if matches!(e, Expr::String(_)) {
                        return Ok(e);
                    }
                    Ok(sym::var(&var_name(self.new_var()?)))
                })?
            };
            self.set_local(&v.name, bound);
        }
        if let Some((n, _)) = named.first() {
            return Err(format!("`{}` has no input `{n}`", f.name));
        }
        if self.compile.borrow().cache.contains_key(&key) {
            return Ok((key, args, None));
        }
        let n_inputs = args.len() as u32;
        for (name, d) in defaults {
            let bound = self.fresh_like(d)?;
            self.set_local(name, bound);
        }
        // Outputs and protected variables: their shapes, then bindings in
        // declaration order (MLS 12.4.4).
        // Constants with literal values (coefficient tables) stay literals.
        // So do protected variables bound to literals that the algorithm
        // never assigns (`Integer nu = size(u, 1)`, used as a size later).
        let mut assigned = Vec::new();
        for alg in &f.algorithms {
            crate::algorithm::targets(alg, &mut assigned);
        }
        let mut literal = std::collections::HashSet::new();
        for v in &f.variables {
            if v.causality == flat::Causality::Input {
                continue;
            }
            if (v.variability <= flat::Variability::Constant
                || v.causality != flat::Causality::Output && !assigned.contains(&v.name))
                && let Some(b) = &v.binding
                && let Ok(value) = self.val(b).and_then(|x| self.fold(x))
                && !value.any_scalar(&mut |e| {
                    !matches!(
                        e,
                        Expr::Integer(_) | Expr::Real(_) | Expr::Bool(_) | Expr::String(_)
                    )
                })
            {
                self.set_local(&v.name, value);
                literal.insert(v.name.as_str());
                continue;
            }
            if let Some(shape) = self.unassigned(v)? {
                let bound = self.fresh_like(shape)?;
                self.set_local(&v.name, bound);
            }
        }
        for v in &f.variables {
            if v.causality != flat::Causality::Input
                && !literal.contains(v.name.as_str())
                && let Some(b) = &v.binding
            {
                let value = self.val(b)?;
                self.compile_assign(&sym::var(&v.name), value)?;
            }
        }
        if f.external.is_some() {
            self.compile_external(f)?;
        }
        for alg in &f.algorithms {
            self.exec_statements(&f.name, alg)?;
        }
        let mut outputs = Vec::new();
        for v in &f.variables {
            if v.causality == flat::Causality::Output {
                outputs.push(self.local(&v.name).ok_or_else(|| {
                    format!("`{}` does not assign its output `{}`", f.name, v.name)
                })?);
            }
        }
        Ok((key, args, Some((outputs, n_inputs))))
    }

    /// The callables (`F@k`) of the compiled functions with effects.
    pub fn impure_callables(&self) -> std::collections::HashSet<String> {
        let c = self.compile.borrow();
        c.functions
            .iter()
            .filter(|f| f.impure)
            .flat_map(|f| (0..f.outputs.len()).map(|k| f.callable(k)))
            .collect()
    }

    /// Whether calling `f` has effects: it is impure (MLS 12.3), or its
    /// algorithm calls, as a statement, an external function that is or a
    /// function that has effects (`initializeImpureRandom` storing the
    /// hidden state of a random generator).
    pub(crate) fn has_effects(&self, f: &flat::Function) -> bool {
        fn walk<'a>(x: &Expander<'a>, f: &flat::Function, depth: usize) -> bool {
            if f.impure
                || f.external.is_some()
                    && crate::extcall::external_name(f).is_some_and(causa_extfun::is_impure)
            {
                return true;
            }
            if depth > 16 {
                return false;
            }
            fn stmts<'a>(x: &Expander<'a>, body: &[flat::Statement], depth: usize) -> bool {
                body.iter().any(|s| match &s.kind {
                    StatementKind::Call { function, .. } => x
                        .functions
                        .get(function.as_str())
                        .is_some_and(|g| walk(x, g, depth + 1)),
                    StatementKind::If {
                        branches,
                        else_branch,
                    } => {
                        branches.iter().any(|(_, b)| stmts(x, b, depth))
                            || stmts(x, else_branch, depth)
                    }
                    StatementKind::For { body, .. } | StatementKind::While { body, .. } => {
                        stmts(x, body, depth)
                    }
                    _ => false,
                })
            }
            f.algorithms.iter().any(|a| stmts(x, a, depth))
        }
        walk(self, f, 0)
    }

    /// A call statement of an external function inside the function being
    /// compiled (MLS 12.4.3: it runs for its effects): its inputs bound to
    /// the arguments, the call emitted into the body.
    pub(crate) fn compile_external_statement(
        &self,
        function: &str,
        arguments: &[Expr],
        named: &[(String, Expr)],
    ) -> VResult<()> {
        if !self.compile_path().is_empty() {
            return Err(format!(
                "the call statement `{function}(…)` in a branch known only during simulation"
            ));
        }
        let f = *self
            .functions
            .get(function)
            .ok_or_else(|| format!("unknown function `{function}`"))?;
        let mut positional = arguments
            .iter()
            .map(|a| self.val(a).and_then(|v| self.fold(v)))
            .collect::<VResult<Vec<_>>>()?
            .into_iter();
        let mut given = Vec::with_capacity(named.len());
        for (n, e) in named {
            given.push((n.as_str(), self.fold(self.val(e)?)?));
        }
        self.frames.borrow_mut().push(HashMap::new());
        let r = (|| {
            for v in &f.variables {
                if v.causality != flat::Causality::Input {
                    continue;
                }
                let value = match given.iter().position(|(n, _)| *n == v.name) {
                    Some(k) => given.swap_remove(k).1,
                    None => match positional.next() {
                        Some(p) => p,
                        None => {
                            let b = v.binding.as_ref().ok_or_else(|| {
                                format!("`{function}` needs the argument `{}`", v.name)
                            })?;
                            self.fold(self.val(b)?)?
                        }
                    },
                };
                self.set_local(&v.name, value);
            }
            for v in &f.variables {
                if v.causality != flat::Causality::Input
                    && let Some(shape) = self.unassigned(v)?
                {
                    let bound = self.fresh_like(shape)?;
                    self.set_local(&v.name, bound);
                }
            }
            self.compile_external(f)
        })();
        self.frames.borrow_mut().pop();
        r
    }

    /// The body of an external function (MLS 12.9): one call of its C
    /// function with the external clause's arguments in order (MLS
    /// 12.9.1.1), its outputs bound to fresh variables the call sets.
    fn compile_external(&self, f: &'a flat::Function) -> VResult<()> {
        let clause = f.external.as_ref().ok_or("not an external function")?;
        let function = crate::extcall::external_name(f)
            .ok_or("not an external function")?
            .to_owned();
        let kind_of = |ty: &flat::Type| match ty {
            flat::Type::Integer | flat::Type::Enumeration(_) => solve::FnExtKind::Integer,
            flat::Type::Boolean => solve::FnExtKind::Boolean,
            _ => solve::FnExtKind::Real,
        };
        let dims_of = |v: &Val| v.dims().iter().map(|&n| n as u32).collect::<Vec<_>>();
        let mut args = Vec::with_capacity(clause.arguments.len());
        for a in &clause.arguments {
            let var = crate::extcall::simple_name(a)
                .and_then(|n| f.variables.iter().find(|v| v.name == n));
            match var {
                Some(v) if v.causality == flat::Causality::Output => {
                    let value = self.local(&v.name).ok_or_else(|| {
                        format!("`{}`: the output `{}` has no size", f.name, v.name)
                    })?;
                    let dims = dims_of(&value);
                    let vars = value
                        .scalars()
                        .iter()
                        .map(|e| {
                            var_of(e).ok_or_else(|| {
                                format!("`{}`: the output `{}` is not a variable", f.name, v.name)
                            })
                        })
                        .collect::<VResult<Vec<_>>>()?;
                    args.push(solve::FnExtArg::Out {
                        kind: kind_of(&v.ty),
                        dims,
                        vars,
                    });
                }
                _ => {
                    let value = self.fold(self.val(a)?)?;
                    if let Val::S(Expr::String(s)) = &value {
                        args.push(solve::FnExtArg::Str(crate::extcall::unescape(s)));
                        continue;
                    }
                    let kind = match var {
                        Some(v) => kind_of(&v.ty),
                        None if value.any_scalar(&mut |e| matches!(e, Expr::Real(_))) => {
                            solve::FnExtKind::Real
                        }
                        // `size(x, 1)` and other Integer expressions.
                        None => solve::FnExtKind::Integer,
                    };
                    let dims = dims_of(&value);
                    let items = value
                        .scalars()
                        .iter()
                        .map(|e| self.lower(e))
                        .collect::<VResult<Vec<_>>>()?;
                    args.push(solve::FnExtArg::In { kind, dims, items });
                }
            }
        }
        let result = match &clause.output {
            None => None,
            Some(e) => {
                let name = crate::extcall::simple_name(e).ok_or_else(|| {
                    format!("`{}`: the external result `{e}` is not an output", f.name)
                })?;
                let value = self
                    .local(name)
                    .ok_or_else(|| format!("`{}`: unknown external result `{name}`", f.name))?;
                Some(var_of(&value.into_scalar()?).ok_or_else(|| {
                    format!(
                        "`{}`: the external result `{name}` is not a scalar variable",
                        f.name
                    )
                })?)
            }
        };
        self.emit(FnStmt::External {
            function,
            args,
            result,
        });
        Ok(())
    }

    /// One statement of the function being compiled. The bound on the
    /// operations inlining builds holds per statement here: a statement's
    /// expressions are emitted, not accumulated.
    pub(crate) fn compile_statement(&self, function: &str, s: &flat::Statement) -> VResult<()> {
        let saved = std::mem::replace(&mut *self.inline_nodes.borrow_mut(), 0);
        let r = self.compile_statement_inner(function, s);
        *self.inline_nodes.borrow_mut() = saved;
        r
    }

    fn compile_statement_inner(&self, function: &str, s: &flat::Statement) -> VResult<()> {
        match &s.kind {
            StatementKind::Assignment { target, value } => {
                let v = self.val(value)?;
                self.compile_assign(target, v)
            }
            StatementKind::MultiAssignment { targets, value } => {
                let Expr::Call {
                    function: g,
                    builtin: false,
                    arguments,
                    named,
                } = value
                else {
                    return Err(format!("the multiple assignment from `{value}`"));
                };
                let outs = self.call_val(g, arguments, named)?;
                for (t, v) in targets.iter().zip(outs) {
                    if let Some(t) = t {
                        self.compile_assign(t, v)?;
                    }
                }
                Ok(())
            }
            StatementKind::Call {
                function: g,
                arguments,
                named,
            } => match g.as_str() {
                "assert" => self.compile_assert(arguments, named, s, None),
                "Modelica.Utilities.Streams.print" => Ok(()),
                _ if self
                    .functions
                    .get(g.as_str())
                    .is_some_and(|f| f.external.is_some()) =>
                {
                    self.compile_external_statement(g, arguments, named)
                }
                _ if self
                    .functions
                    .get(g.as_str())
                    .is_some_and(|f| f.external.is_none()) =>
                {
                    self.call_val(g, arguments, named).map(drop)
                }
                _ => Err(format!("the call statement `{g}(…)` in `{function}`")),
            },
            StatementKind::If {
                branches,
                else_branch,
            } => {
                let mut out = Vec::new();
                let mut else_body: &[flat::Statement] = else_branch;
                for (c, body) in branches {
                    let c = self.val(c)?.into_scalar()?;
                    match (self.known_bool(&c), out.is_empty()) {
                        (Some(true), true) => return self.exec_statements(function, body),
                        (Some(true), false) => {
                            else_body = body;
                            break;
                        }
                        (Some(false), _) => {}
                        (None, _) => {
                            let cond = self.lower(&c)?;
                            let stmts = self.emitted(|| self.exec_statements(function, body))?;
                            out.push((cond, stmts));
                        }
                    }
                }
                if out.is_empty() {
                    return self.exec_statements(function, else_body);
                }
                let else_body = self.emitted(|| self.exec_statements(function, else_body))?;
                self.emit(FnStmt::If {
                    branches: out,
                    else_body,
                });
                Ok(())
            }
            StatementKind::For { iterators, body } => {
                let Some(((name, range), rest)) = iterators.split_first() else {
                    return self.exec_statements(function, body);
                };
                if !rest.is_empty() {
                    return Err("a for-statement with several iterators".into());
                }
                match self.range_values(range) {
                    Ok(values) if values.len() * count(body) <= MAX_UNROLL => {
                        let unrolled = || -> VResult<()> {
                            for v in values {
                                self.iters.borrow_mut().push((name.clone(), v));
                                let r = self.exec_statements(function, body);
                                self.iters.borrow_mut().pop();
                                r?;
                            }
                            Ok(())
                        };
                        if has_break(body) {
                            let mut stmts = self.emitted(unrolled)?;
                            stmts.push(FnStmt::Break);
                            self.emit(FnStmt::While {
                                condition: FnExpr::Const(1.0),
                                body: stmts,
                            });
                            Ok(())
                        } else {
                            unrolled()
                        }
                    }
                    _ => self.compile_run_time_for(function, name, range, body),
                }
            }
            StatementKind::While { condition, body } => {
                // The condition is evaluated before every iteration, with
                // the temporaries it needs.
                let mut c = None;
                let prelude = self.emitted(|| {
                    c = Some(self.val(condition)?.into_scalar()?);
                    Ok(())
                })?;
                let c = c.ok_or("a while-loop without a condition")?;
                if prelude.is_empty() && self.known_bool(&c) == Some(false) {
                    return Ok(());
                }
                let condition = self.lower(&c)?;
                let body = self.emitted(|| self.exec_statements(function, body))?;
                if prelude.is_empty() {
                    self.emit(FnStmt::While { condition, body });
                } else {
                    let mut stmts = prelude;
                    stmts.push(FnStmt::If {
                        branches: vec![(
                            FnExpr::Unary(UnaryOp::Not, Box::new(condition)),
                            vec![FnStmt::Break],
                        )],
                        else_body: Vec::new(),
                    });
                    stmts.extend(body);
                    self.emit(FnStmt::While {
                        condition: FnExpr::Const(1.0),
                        body: stmts,
                    });
                }
                Ok(())
            }
            StatementKind::Return => {
                self.emit(FnStmt::Return);
                Ok(())
            }
            StatementKind::Break => {
                self.emit(FnStmt::Break);
                Ok(())
            }
            StatementKind::When { .. } => Err(format!("a when-statement in `{function}`")),
        }
    }

    /// `for i in a:b:c` whose range is known only during simulation: the
    /// iterator is a variable of the body.
    fn compile_run_time_for(
        &self,
        function: &str,
        name: &str,
        range: &Expr,
        body: &[flat::Statement],
    ) -> VResult<()> {
        let Expr::Range { start, step, stop } = range else {
            return Err(format!(
                "a for-loop over `{range}` (not a range) with values known at run time"
            ));
        };
        let scalar = |e: &Expr| -> VResult<FnExpr> { self.lower(&self.val(e)?.into_scalar()?) };
        let start = scalar(start)?;
        let step = match step {
            Some(s) => scalar(s)?,
            None => FnExpr::Const(1.0),
        };
        let stop = scalar(stop)?;
        let var = self.new_var()?;
        let saved = self.local(name);
        self.set_local(name, Val::S(sym::var(&var_name(var))));
        let stmts = self.emitted(|| self.exec_statements(function, body));
        match saved {
            Some(v) => self.set_local(name, v),
            None => {
                if let Some(frame) = self.frames.borrow_mut().last_mut() {
                    frame.remove(name);
                }
            }
        }
        self.emit(FnStmt::For {
            var,
            start,
            step,
            stop,
            body: stmts?,
        });
        Ok(())
    }

    /// `assert` in the function being compiled; `guard` (evaluated) holds
    /// where it is not reached (a branch or `return` of an inlined callee).
    pub(crate) fn compile_assert(
        &self,
        arguments: &[Expr],
        named: &[(String, Expr)],
        s: &flat::Statement,
        guard: Option<Expr>,
    ) -> VResult<()> {
        let arg = |k: usize, name: &str| {
            arguments
                .get(k)
                .or_else(|| named.iter().find(|(n, _)| n == name).map(|(_, e)| e))
        };
        let Some(condition) = arg(0, "condition") else {
            return Ok(());
        };
        if let Some(level) = arg(2, "level")
            && let Ok(l) = self.val(level).and_then(Val::into_scalar)
            && self.eval(&l).is_ok_and(|v| v == 2.0)
        {
            // AssertionLevel.warning: no error (MLS 8.3.7).
            return Ok(());
        }
        let mut c = self.val(condition)?.into_scalar()?;
        if let Some(g) = guard {
            c = sym::bin(AstOp::Or, c, g);
        }
        if self.known_bool(&c) == Some(true) {
            return Ok(());
        }
        let condition = self.lower(&c)?;
        let message = match arg(1, "message").map(|m| (m, self.val(m).and_then(Val::into_scalar))) {
            Some((_, Ok(Expr::String(s)))) => s,
            Some((m, _)) => m.to_string(),
            None => String::new(),
        };
        self.emit(FnStmt::Assert {
            condition,
            message,
            span: Some(s.span),
        });
        Ok(())
    }

    /// `target := v` in the function being compiled.
    fn compile_assign(&self, target: &Expr, v: Val) -> VResult<()> {
        let v = self.fold(v)?;
        let Expr::Ref(r) = target else {
            return Err(format!("an assignment to `{target}`"));
        };
        let name = &r.parts[0].name;
        let Some(cur) = self.local(name) else {
            // Sized by its first assignment (`output Real y[:]`).
            if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() {
                let shape = v.clone().map(&mut |_| Ok(sym::var(crate::eval::UNDEF)))?;
                let bound = self.fresh_like(shape)?;
                self.set_local(name, bound);
                return self.compile_assign(target, v);
            }
            return Err(format!("an assignment to `{target}` of unknown size"));
        };
        match self.target_vars(cur.clone(), &r.parts)? {
            Target::Vars(t) => {
                let vars: Vec<u32> = t
                    .scalars()
                    .iter()
                    .map(|e| var_of(e).ok_or_else(|| format!("an assignment to `{target}`")))
                    .collect::<VResult<_>>()?;
                let mut values = v.scalars();
                if values.len() == 1 && vars.len() > 1 {
                    values = vec![values[0].clone(); vars.len()];
                }
                if values.len() != vars.len() {
                    return Err(format!(
                        "an assignment of {} values to the {} elements of `{target}`",
                        values.len(),
                        vars.len()
                    ));
                }
                let values = values
                    .iter()
                    .map(|e| self.lower(e))
                    .collect::<VResult<Vec<_>>>()?;
                let overlaps = vars.len() > 1
                    && values.iter().any(|e| {
                        let mut hit = false;
                        reads(e, &mut |k| hit |= vars.contains(&k));
                        hit
                    });
                if overlaps {
                    let temps = (0..vars.len())
                        .map(|_| self.new_var())
                        .collect::<VResult<Vec<_>>>()?;
                    for (&t, value) in temps.iter().zip(values) {
                        self.emit(FnStmt::Assign { var: t, value });
                    }
                    for (&var, &t) in vars.iter().zip(&temps) {
                        self.emit(FnStmt::Assign {
                            var,
                            value: FnExpr::Var(t),
                        });
                    }
                } else {
                    for (var, value) in vars.into_iter().zip(values) {
                        self.emit(FnStmt::Assign { var, value });
                    }
                }
                Ok(())
            }
            Target::Dynamic {
                part,
                sub,
                index,
                size,
            } => {
                if let Some((index, vars)) = self.linear_target(&cur, &r.parts)? {
                    let value = match v.scalars().as_slice() {
                        [e] => self.lower(e)?,
                        _ => return Err(format!("an assignment of an array to `{target}`")),
                    };
                    self.emit(FnStmt::AssignIndex { index, vars, value });
                    return Ok(());
                }
                if size == 0 || size > 256 {
                    return Err(format!(
                        "an assignment to `{target}` with an index known only during simulation"
                    ));
                }
                let index = self.lower(&index)?;
                let mut branches = Vec::with_capacity(size);
                for i in 1..=size {
                    let mut parts = r.parts.clone();
                    parts[part].subscripts[sub] = Subscript::Expr(Expr::Integer(i as i64));
                    let at = Expr::Ref(flat::ComponentRef { parts });
                    let stmts = self.emitted(|| self.compile_assign(&at, v.clone()))?;
                    let cond = FnExpr::Compare(
                        CmpOp::Eq,
                        Box::new(index.clone()),
                        Box::new(FnExpr::Const(i as f64)),
                    );
                    branches.push((cond, stmts));
                }
                self.emit(FnStmt::If {
                    branches,
                    else_body: vec![FnStmt::Assert {
                        condition: FnExpr::Const(0.0),
                        message: format!("an index of `{target}` is out of range"),
                        span: None,
                    }],
                });
                Ok(())
            }
        }
    }

    /// The variables a target reference selects, or the first subscript
    /// known only during simulation.
    fn target_vars(&self, mut cur: Val, parts: &[RefPart]) -> VResult<Target> {
        for (p, part) in parts.iter().enumerate() {
            if p > 0 {
                cur = cur.field(&part.name)?;
            }
            if part.subscripts.is_empty() {
                continue;
            }
            let dims = cur.dims().to_vec();
            match self.sels(&part.subscripts, &dims) {
                Ok(sels) => cur = cur.select(&sels)?,
                Err(e) => {
                    for (k, s) in part.subscripts.iter().enumerate() {
                        let Subscript::Expr(x) = s else { continue };
                        let index = self.val(x)?.into_scalar()?;
                        if self.eval(&index).is_err() {
                            return Ok(Target::Dynamic {
                                part: p,
                                sub: k,
                                index,
                                size: dims.get(k).copied().unwrap_or(0),
                            });
                        }
                    }
                    return Err(e);
                }
            }
        }
        Ok(Target::Vars(cur))
    }

    /// `a[i, j]` of a local array of scalar variables, with subscripts
    /// known only during simulation: the row-major position and the
    /// variables.
    fn linear_target(&self, cur: &Val, parts: &[RefPart]) -> VResult<Option<(FnExpr, Vec<u32>)>> {
        let [part] = parts else { return Ok(None) };
        let Some(Val::S(Expr::Call { arguments, .. })) = self.pick(cur, &part.subscripts)? else {
            return Ok(None);
        };
        let Some((index, items)) = arguments.split_first() else {
            return Ok(None);
        };
        let Some(vars) = items.iter().map(var_of).collect::<Option<Vec<u32>>>() else {
            return Ok(None);
        };
        Ok(Some((self.lower(index)?, vars)))
    }

    /// The elements of `v` at subscripts of which some are scalars known
    /// only during simulation, each as `$pick(position, elements…)`
    /// (row-major, 1-based), which lowers to [`FnExpr::Index`]; the other
    /// subscripts (known indices, slices, `:`) select as usual. `None`
    /// when `v` is not an array of scalars or no subscript is dynamic.
    pub(crate) fn pick(&self, v: &Val, subs: &[Subscript]) -> VResult<Option<Val>> {
        let Val::A(dims, items) = v else {
            return Ok(None);
        };
        if subs.len() != dims.len() || !items.iter().all(Val::is_scalar) {
            return Ok(None);
        }
        let mut strides = vec![1i64; dims.len()];
        for k in (0..dims.len().saturating_sub(1)).rev() {
            strides[k] = strides[k + 1] * dims[k + 1] as i64;
        }
        // The dynamic part of the position, and the known index lists.
        let mut dynamic: Option<Expr> = None;
        let mut known: Vec<(Vec<i64>, bool, i64)> = Vec::new();
        for ((s, &d), &stride) in subs.iter().zip(dims).zip(&strides) {
            let e = match s {
                Subscript::Colon => {
                    known.push(((1..=d as i64).collect(), true, stride));
                    continue;
                }
                Subscript::Expr(e) => sym::map(e, &mut |x| {
                    matches!(x, Expr::End).then_some(Expr::Integer(d as i64))
                }),
            };
            let i = self.val(&e)?;
            if !i.is_scalar() {
                let list = i
                    .scalars()
                    .iter()
                    .map(|x| self.eval(x).map(|v| v as i64))
                    .collect::<Result<Vec<_>, _>>();
                match list {
                    Ok(list) => known.push((list, true, stride)),
                    Err(_) => return Ok(None),
                }
                continue;
            }
            let i = i.into_scalar()?;
            match self.eval(&i) {
                Ok(k) => known.push((vec![k as i64], false, stride)),
                Err(_) => {
                    let term = sym::bin(
                        AstOp::Mul,
                        sym::bin(AstOp::Sub, i, Expr::Integer(1)),
                        Expr::Integer(stride),
                    );
                    dynamic = Some(match dynamic {
                        Some(p) => sym::bin(AstOp::Add, p, term),
                        None => term,
                    });
                }
            }
        }
        let Some(dynamic) = dynamic else {
            return Ok(None);
        };
        let scalars: Vec<Expr> = items.iter().cloned().flat_map(Val::scalars).collect();
        // Every combination of the known indices, row-major.
        let mut offsets = vec![0i64];
        for (list, _, stride) in &known {
            offsets = offsets
                .iter()
                .flat_map(|o| list.iter().map(move |i| o + (i - 1) * stride))
                .collect();
        }
        let elems: Vec<Val> = offsets
            .into_iter()
            .map(|off| {
                let mut arguments = vec![sym::bin(
                    AstOp::Add,
                    dynamic.clone(),
                    Expr::Integer(off + 1),
                )];
                arguments.extend(scalars.iter().cloned());
                Val::S(Expr::Call {
                    function: PICK.into(),
                    builtin: true,
                    arguments,
                    named: Vec::new(),
                })
            })
            .collect();
        let out_dims: Vec<usize> = known
            .iter()
            .filter(|(_, keeps, _)| *keeps)
            .map(|(list, _, _)| list.len())
            .collect();
        if out_dims.is_empty() {
            return Ok(elems.into_iter().next());
        }
        Ok(Some(Val::A(out_dims, elems)))
    }

    fn known_bool(&self, c: &Expr) -> Option<bool> {
        match c {
            Expr::Bool(b) => Some(*b),
            _ => self.eval(c).ok().map(|v| v != 0.0),
        }
    }

    /// A scalar of the function being compiled as a body expression.
    pub(crate) fn lower(&self, e: &Expr) -> VResult<FnExpr> {
        let b = |x: FnExpr| Box::new(x);
        Ok(match e {
            Expr::Integer(i) => FnExpr::Const(*i as f64),
            Expr::Real(r) => FnExpr::Const(*r),
            Expr::Bool(v) => FnExpr::Const(if *v { 1.0 } else { 0.0 }),
            Expr::Ref(_) => match var_of(e) {
                Some(k) => FnExpr::Var(k),
                None if crate::eval::is_undef_expr(e) => {
                    return Err("a variable used before it is assigned".into());
                }
                None => match self.eval(e) {
                    Ok(v) => FnExpr::Const(v),
                    Err(_) => return Err(format!("`{e}` inside a function")),
                },
            },
            Expr::Unary { op, operand } => {
                let a = self.lower(operand)?;
                match op {
                    AstUnary::Not => FnExpr::Unary(UnaryOp::Not, b(a)),
                    AstUnary::Minus | AstUnary::ElemMinus => FnExpr::Unary(UnaryOp::Neg, b(a)),
                    AstUnary::Plus | AstUnary::ElemPlus => a,
                }
            }
            Expr::Binary { op, lhs, rhs } => {
                if matches!(op, AstOp::Pow | AstOp::ElemPow)
                    && let Expr::Integer(n) = rhs.as_ref()
                    && n.unsigned_abs() <= 64
                {
                    return Ok(FnExpr::PowI(b(self.lower(lhs)?), *n as i32));
                }
                let x = self.lower(lhs)?;
                let y = self.lower(rhs)?;
                let cmp = |c: CmpOp, x: FnExpr, y: FnExpr| Ok(FnExpr::Compare(c, b(x), b(y)));
                let op = match op {
                    AstOp::Lt => return cmp(CmpOp::Lt, x, y),
                    AstOp::Le => return cmp(CmpOp::Le, x, y),
                    AstOp::Gt => return cmp(CmpOp::Gt, x, y),
                    AstOp::Ge => return cmp(CmpOp::Ge, x, y),
                    AstOp::Eq => return cmp(CmpOp::Eq, x, y),
                    AstOp::Ne => return cmp(CmpOp::Ne, x, y),
                    AstOp::Or => BinaryOp::Or,
                    AstOp::And => BinaryOp::And,
                    AstOp::Add | AstOp::ElemAdd => BinaryOp::Add,
                    AstOp::Sub | AstOp::ElemSub => BinaryOp::Sub,
                    AstOp::Mul | AstOp::ElemMul => BinaryOp::Mul,
                    AstOp::Div | AstOp::ElemDiv => BinaryOp::Div,
                    AstOp::Pow | AstOp::ElemPow => BinaryOp::Pow,
                };
                FnExpr::Binary(op, b(x), b(y))
            }
            Expr::If {
                branches,
                else_value,
            } => {
                let mut acc = self.lower(else_value)?;
                for (c, v) in branches.iter().rev() {
                    acc = FnExpr::Select(b(self.lower(c)?), b(self.lower(v)?), b(acc));
                }
                acc
            }
            Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } => self.lower_builtin(function, arguments)?,
            Expr::Call {
                function,
                builtin: false,
                arguments,
                ..
            } => {
                if function.starts_with("ModelicaStandardTables_") {
                    return Err(format!(
                        "the external function `{function}` inside a compiled function"
                    ));
                }
                FnExpr::Call {
                    function: function.clone(),
                    args: arguments
                        .iter()
                        .map(|a| self.lower(a))
                        .collect::<VResult<_>>()?,
                }
            }
            other => return Err(format!("the expression `{other}` inside a function")),
        })
    }

    fn lower_builtin(&self, function: &str, args: &[Expr]) -> VResult<FnExpr> {
        let unary = UnaryOp::of_builtin(function);
        if let (Some(op), [a]) = (unary, args) {
            return Ok(FnExpr::Unary(op, Box::new(self.lower(a)?)));
        }
        let binary = BinaryOp::of_builtin(function);
        if let (Some(op), [a, b]) = (binary, args) {
            return Ok(FnExpr::Binary(
                op,
                Box::new(self.lower(a)?),
                Box::new(self.lower(b)?),
            ));
        }
        match (function, args) {
            (PICK, [index, items @ ..]) => Ok(FnExpr::Index {
                index: Box::new(self.lower(index)?),
                items: items
                    .iter()
                    .map(|a| self.lower(a))
                    .collect::<VResult<_>>()?,
            }),
            ("noEvent", [x]) | ("smooth", [_, x]) | ("homotopy", [x, _]) => self.lower(x),
            ("semiLinear", [x, a, b]) => {
                let x = self.lower(x)?;
                let pos =
                    FnExpr::Compare(CmpOp::Ge, Box::new(x.clone()), Box::new(FnExpr::Const(0.0)));
                Ok(FnExpr::Select(
                    Box::new(pos),
                    Box::new(FnExpr::Binary(
                        BinaryOp::Mul,
                        Box::new(x.clone()),
                        Box::new(self.lower(a)?),
                    )),
                    Box::new(FnExpr::Binary(
                        BinaryOp::Mul,
                        Box::new(x),
                        Box::new(self.lower(b)?),
                    )),
                ))
            }
            (f, _) => Err(format!(
                "the builtin `{f}` with {} arguments inside a function",
                args.len()
            )),
        }
    }
}

enum Target {
    Vars(Val),
    /// Subscript `sub` of part `part` is `index`, known only during
    /// simulation, over a dimension of `size`.
    Dynamic {
        part: usize,
        sub: usize,
        index: Expr,
        size: usize,
    },
}

/// Statements of a body, nested ones included (the cost of unrolling).
fn count(body: &[flat::Statement]) -> usize {
    body.iter()
        .map(|s| {
            1 + match &s.kind {
                StatementKind::If {
                    branches,
                    else_branch,
                } => branches.iter().map(|(_, b)| count(b)).sum::<usize>() + count(else_branch),
                StatementKind::For { body, .. } | StatementKind::While { body, .. } => {
                    // A nested loop's trip count is unknown here.
                    8 * count(body)
                }
                _ => 0,
            }
        })
        .sum()
}

/// Whether `body` has a `break` that leaves this loop (not a nested one).
fn has_break(body: &[flat::Statement]) -> bool {
    body.iter().any(|s| match &s.kind {
        StatementKind::Break => true,
        StatementKind::If {
            branches,
            else_branch,
        } => branches.iter().any(|(_, b)| has_break(b)) || has_break(else_branch),
        _ => false,
    })
}

/// Calls `f` on every variable `e` reads.
fn reads(e: &FnExpr, f: &mut dyn FnMut(u32)) {
    match e {
        FnExpr::Const(_) => {}
        FnExpr::Var(k) => f(*k),
        FnExpr::Unary(_, a) | FnExpr::PowI(a, _) => reads(a, f),
        FnExpr::Binary(_, a, b) | FnExpr::Compare(_, a, b) => {
            reads(a, f);
            reads(b, f);
        }
        FnExpr::Select(c, a, b) => {
            reads(c, f);
            reads(a, f);
            reads(b, f);
        }
        FnExpr::Call { args, .. } => args.iter().for_each(|a| reads(a, f)),
        FnExpr::Index { index, items } => {
            reads(index, f);
            items.iter().for_each(|a| reads(a, f));
        }
    }
}
