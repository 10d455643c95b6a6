//! External functions (MLS 12.9) and external objects (MLS 12.9.7) in the
//! DAE phase, run natively by `causa-extfun`.
//!
//! - An external object (`parameter ExternalCombiTimeTable tableID =
//!   ExternalCombiTimeTable(...)`) is built once, when first referenced:
//!   its constructor's arguments must be known before simulation; a table
//!   file is read through [`TableFiles`] and its matrix inlined, and the
//!   object's value is the call of the constructor's external (C) function
//!   with literal arguments. That call travels inside the expressions that
//!   use the object, so the Solver IR lowering can rebuild the object
//!   without files.
//! - A call of an external function whose arguments are all known before
//!   simulation is evaluated here (folded to its results).
//! - A call with arguments only known during simulation becomes a call of
//!   the external (C) function by name, with the external clause's
//!   arguments in its order (MLS 12.9.1.1), for the simulator's call
//!   instruction; only scalar functions of scalar arguments can be that.
//!
//! Strings (MLS 3.6.6 String parameters, `ModelicaStrings`) are only
//! evaluated here, by a small interpreter of constant expressions and of
//! the algorithms of the functions they call, since the symbolic evaluator
//! has no String values.

use crate::expand::Expander;
use crate::value::{VResult, Val};
use causa_extfun::{self as ext, Value};
use causa_ir::ast::{BinaryOp, UnaryOp};
use causa_ir::flat::{self, Expr, StatementKind};
use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt;
use std::sync::Arc;

/// Where the tables that models read from files come from (the session
/// resolves names and decides what may be read, DESIGN.md "Trust").
#[derive(Clone)]
pub struct TableFiles(pub Arc<dyn ext::Files + Send + Sync>);

impl fmt::Debug for TableFiles {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("TableFiles")
    }
}

/// The external objects built so far and the model's variables by name.
#[derive(Default)]
pub(crate) struct ExtState<'a> {
    vars: HashMap<&'a str, &'a flat::Variable>,
    files: Option<TableFiles>,
    /// External-object variables and their constructor calls.
    objects: RefCell<HashMap<String, Result<Expr, String>>>,
}

impl<'a> ExtState<'a> {
    pub(crate) fn new(model: &'a flat::Model, files: Option<TableFiles>) -> ExtState<'a> {
        ExtState {
            vars: model
                .variables
                .iter()
                .chain(&model.constants)
                .map(|v| (v.name.as_str(), v))
                .collect(),
            files,
            objects: RefCell::new(HashMap::new()),
        }
    }
}

/// The largest number of statements one constant function call may run.
const STEP_LIMIT: usize = 1_000_000;

type Env = HashMap<String, Value>;

/// What an argument of an external call evaluated to.
#[derive(Clone, Debug)]
enum Arg {
    /// A symbolic value (numbers, maybe only known during simulation).
    Sym(Val),
    /// A constant (Strings, and numbers the interpreter computed).
    Const(Value),
}

fn value_to_expr(v: &Value) -> Expr {
    match v {
        Value::Real(x) => Expr::Real(*x),
        Value::Integer(i) => Expr::Integer(*i),
        Value::Boolean(b) => Expr::Bool(*b),
        Value::String(s) => Expr::String(s.clone()),
        Value::Array { dims, data } => nested(dims, data),
    }
}

fn nested(dims: &[usize], data: &[f64]) -> Expr {
    if dims.len() <= 1 {
        return Expr::Array(data.iter().map(|&x| Expr::Real(x)).collect());
    }
    let inner: usize = dims[1..].iter().product();
    Expr::Array(
        (0..dims[0])
            .map(|i| nested(&dims[1..], &data[i * inner..(i + 1) * inner]))
            .collect(),
    )
}

/// A constructor call's literal argument back to a value.
fn expr_to_value(e: &Expr) -> Result<Value, String> {
    use causa_ir::solve::ExtValue;
    Ok(match ExtValue::from_literal(e)? {
        ExtValue::Real(x) => Value::Real(x),
        ExtValue::Integer(i) => Value::Integer(i),
        ExtValue::Boolean(b) => Value::Boolean(b),
        ExtValue::String(s) => Value::String(s),
        ExtValue::Array { dims, data } => Value::Array { dims, data },
    })
}

/// The external name of a function (its C name, or its own name).
pub(crate) fn external_name(f: &flat::Function) -> Option<&str> {
    let ext = f.external.as_ref()?;
    Some(
        ext.function
            .as_deref()
            .unwrap_or_else(|| f.name.rsplit('.').next().unwrap_or(&f.name)),
    )
}

/// Whether `e` is the value of an external object: its constructor's call.
fn is_object(e: &Expr) -> bool {
    matches!(e, Expr::Call { function, builtin: false, .. } if ext::is_constructor(function))
}

impl<'a> Expander<'a> {
    /// The value of a model variable the symbolic evaluator cannot hold:
    /// an external object (its constructor call), or `None`.
    pub(crate) fn try_external_object(&self, base: &str) -> VResult<Option<Val>> {
        let Some(v) = self.ext.vars.get(base).copied() else {
            return Ok(None);
        };
        if !matches!(v.ty, flat::Type::ExternalObject(_)) {
            return Ok(None);
        }
        if let Some(r) = self.ext.objects.borrow().get(base) {
            return r.clone().map(|e| Some(Val::S(e)));
        }
        let r = self.construct_object(v);
        self.ext
            .objects
            .borrow_mut()
            .insert(base.to_owned(), r.clone());
        r.map(|e| Some(Val::S(e)))
    }

    fn construct_object(&self, v: &flat::Variable) -> VResult<Expr> {
        let Some(Expr::Call {
            function,
            arguments,
            named,
            ..
        }) = &v.binding
        else {
            return Err(format!(
                "the external object `{}` is not bound to a constructor call",
                v.name
            ));
        };
        let f = self
            .functions
            .get(format!("{function}.constructor").as_str())
            .or_else(|| self.functions.get(function.as_str()))
            .copied()
            .ok_or_else(|| format!("the constructor of `{function}` is not known"))?;
        let cname = external_name(f)
            .ok_or_else(|| format!("`{}` is not an external function", f.name))?
            .to_owned();
        if !ext::is_constructor(&cname) {
            return Err(format!(
                "the external object constructor `{cname}` is not implemented natively yet"
            ));
        }
        let env = self.bind_constants(f, arguments, named, &Env::new(), 0)?;
        let args = self.external_constants(f, &env, 0)?;
        let no_files = ext::NoFiles;
        let files: &dyn ext::Files = match &self.ext.files {
            Some(TableFiles(f)) => f.as_ref(),
            None => &no_files,
        };
        let (_, inlined) =
            ext::construct(&cname, &args, files).map_err(|e| format!("`{}`: {e}", v.name))?;
        Ok(Expr::Call {
            function: cname,
            builtin: false,
            arguments: inlined.iter().map(value_to_expr).collect(),
            named: Vec::new(),
        })
    }

    /// A call of an external function from the symbolic evaluator.
    pub(crate) fn call_external(
        &self,
        f: &'a flat::Function,
        arguments: &[Expr],
        named: &[(String, Expr)],
    ) -> VResult<Vec<Val>> {
        let cname = external_name(f)
            .ok_or_else(|| format!("`{}` is not an external function", f.name))?
            .to_owned();
        if !ext::is_known(&cname) && !ext::uses_files(&cname) {
            return Err(format!(
                "the external function `{}` (`{cname}`), which is not implemented natively yet,",
                f.name
            ));
        }
        // Inputs: symbolic where the evaluator can, constant otherwise.
        let mut inputs: HashMap<&str, Arg> = HashMap::new();
        let mut positional = arguments.iter();
        for v in f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Input)
        {
            let e = named
                .iter()
                .find(|(n, _)| *n == v.name)
                .map(|(_, e)| e)
                .or_else(|| positional.next());
            let arg = match e {
                Some(e) => self.arg(e)?,
                None => match &v.binding {
                    Some(b) => self.arg(b)?,
                    None => return Err(format!("`{}` needs the argument `{}`", f.name, v.name)),
                },
            };
            inputs.insert(v.name.as_str(), arg);
        }
        let ext_clause = f.external.as_ref().expect("external_name checked it");
        let known = inputs.values().all(|a| match a {
            Arg::Const(_) => true,
            Arg::Sym(v) => self.known_val(v).is_some(),
        });
        // MLS 12.3: an impure file reader runs once, before simulation.
        if known && !ext::is_impure(&cname) && (!f.impure || ext::only_reads_files(&cname)) {
            let env: Env = inputs
                .iter()
                .map(|(n, a)| Ok(((*n).to_owned(), self.arg_constant(a)?)))
                .collect::<VResult<_>>()?;
            let objects = self.objects_of(&inputs)?;
            let env = env
                .into_iter()
                .map(|(n, v)| (n.clone(), objects.1.get(&n).cloned().unwrap_or(v)))
                .collect();
            let outs = self.run_external(f, &cname, &env, &objects.0, 0)?;
            return Ok(outs.iter().map(value_val).collect());
        }
        // A call during simulation: a scalar function of scalars.
        let outputs: Vec<&flat::Variable> = f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Output)
            .collect();
        let arity = ext::scalar_arity(&cname);
        if arity.is_none() && !ext::is_constructor(&cname) {
            // Any other function `causa-extfun` runs: a compiled function
            // whose body is the external call (arrays, several outputs).
            let positional = arguments
                .iter()
                .map(|a| self.val(a).and_then(|v| self.fold(v)))
                .collect::<VResult<Vec<_>>>()?;
            let mut named_vals = Vec::with_capacity(named.len());
            for (n, e) in named {
                named_vals.push((n.as_str(), self.fold(self.val(e)?)?));
            }
            return self.compile_call(f, positional, named_vals).map_err(|e| {
                format!(
                    "the external function `{}` with arguments only known during simulation: {e}",
                    f.name
                )
            });
        }
        if arity != Some(ext_clause.arguments.len())
            || outputs.len() != 1
            || ext_clause.output.is_none()
        {
            return Err(format!(
                "the external function `{}` with arguments only known during simulation (only scalar table lookups can be called then)",
                f.name
            ));
        }
        let mut args = Vec::with_capacity(ext_clause.arguments.len());
        for a in &ext_clause.arguments {
            let Some(name) = simple_name(a) else {
                return Err(format!(
                    "`{}`: the external argument `{a}` is not an input",
                    f.name
                ));
            };
            let e = match inputs.get(name) {
                Some(Arg::Sym(v)) => v.clone().into_scalar()?,
                Some(Arg::Const(c)) => match c {
                    Value::Array { .. } | Value::String(_) => {
                        return Err(format!(
                            "`{}`: the argument `{name}` is not a scalar",
                            f.name
                        ));
                    }
                    c => value_to_expr(c),
                },
                None => return Err(format!("`{}`: `{name}` is not an input", f.name)),
            };
            args.push(e);
        }
        Ok(vec![Val::S(Expr::Call {
            function: cname,
            builtin: false,
            arguments: args,
            named: Vec::new(),
        })])
    }

    /// Evaluates an actual argument: symbolically, else as a constant.
    fn arg(&self, e: &Expr) -> VResult<Arg> {
        match self.val(e) {
            Ok(v) => Ok(Arg::Sym(v)),
            Err(sym_err) => match self.constant(e, &Env::new(), 0) {
                Ok(c) => Ok(Arg::Const(c)),
                Err(_) => Err(sym_err),
            },
        }
    }

    /// A symbolic value's constant, when it is known before simulation.
    fn known_val(&self, v: &Val) -> Option<Value> {
        match v {
            Val::S(e) if is_object(e) => Some(Value::Real(0.0)),
            Val::S(Expr::String(s)) => Some(Value::String(unescape(s))),
            Val::S(e) => self.eval(e).ok().map(Value::Real),
            Val::A(dims, items) => {
                let mut data = Vec::with_capacity(items.len());
                for i in items {
                    match i {
                        Val::S(e) => data.push(self.eval(e).ok()?),
                        _ => return None,
                    }
                }
                Some(Value::Array {
                    dims: dims.clone(),
                    data,
                })
            }
            Val::R(_) => None,
        }
    }

    fn arg_constant(&self, a: &Arg) -> VResult<Value> {
        match a {
            Arg::Const(c) => Ok(c.clone()),
            Arg::Sym(v) => self
                .known_val(v)
                .ok_or_else(|| "an argument only known during simulation".to_owned()),
        }
    }

    /// The external objects among the inputs, built, and the handles that
    /// replace them.
    fn objects_of(&self, inputs: &HashMap<&str, Arg>) -> VResult<(ext::Objects, Env)> {
        let mut objects = ext::Objects::new();
        let mut handles = Env::new();
        for (n, a) in inputs {
            if let Arg::Sym(Val::S(Expr::Call {
                function,
                arguments,
                ..
            })) = a
                && ext::is_constructor(function)
            {
                let args = arguments
                    .iter()
                    .map(expr_to_value)
                    .collect::<Result<Vec<_>, _>>()?;
                let (o, _) = ext::construct(function, &args, &ext::NoFiles)?;
                handles.insert((*n).to_owned(), Value::Real(objects.add(o)));
            }
        }
        Ok((objects, handles))
    }

    /// Binds a function's inputs to constants (positional, named, defaults).
    fn bind_constants(
        &self,
        f: &flat::Function,
        arguments: &[Expr],
        named: &[(String, Expr)],
        caller: &Env,
        depth: usize,
    ) -> VResult<Env> {
        let mut env = Env::new();
        let mut positional = arguments.iter();
        for v in f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Input)
        {
            let e = named
                .iter()
                .find(|(n, _)| *n == v.name)
                .map(|(_, e)| e)
                .or_else(|| positional.next());
            let value = match e {
                Some(e) => self.constant(e, caller, depth)?,
                // Defaults may refer to earlier inputs.
                None => match &v.binding {
                    Some(b) => self.constant(b, &env, depth)?,
                    None => return Err(format!("`{}` needs the argument `{}`", f.name, v.name)),
                },
            };
            env.insert(v.name.clone(), value);
        }
        Ok(env)
    }

    /// The external clause's arguments of `f` with its inputs in `env`.
    fn external_constants(
        &self,
        f: &flat::Function,
        env: &Env,
        depth: usize,
    ) -> VResult<Vec<Value>> {
        let ext_clause = f.external.as_ref().ok_or("not an external function")?;
        let mut env = env.clone();
        // Outputs and protected variables start at their bindings or zero.
        for v in f
            .variables
            .iter()
            .filter(|v| v.causality != flat::Causality::Input)
        {
            let value = match &v.binding {
                Some(b) => self.constant(b, &env, depth)?,
                None => self.zero_of(v, &env, depth)?,
            };
            env.insert(v.name.clone(), value);
        }
        ext_clause
            .arguments
            .iter()
            .map(|a| self.constant(a, &env, depth))
            .collect()
    }

    fn zero_of(&self, v: &flat::Variable, env: &Env, depth: usize) -> VResult<Value> {
        let zero = match v.ty {
            flat::Type::String => return Ok(Value::String(String::new())),
            flat::Type::Boolean => Value::Boolean(false),
            flat::Type::Integer | flat::Type::Enumeration(_) => Value::Integer(0),
            _ => Value::Real(0.0),
        };
        if v.dims.is_empty() {
            return Ok(zero);
        }
        let mut dims = Vec::new();
        for d in &v.dims {
            dims.push(match d {
                flat::Dim::Fixed(n) => *n as usize,
                flat::Dim::Expr(e) => self.constant(e, env, depth)?.int()?.max(0) as usize,
                flat::Dim::Colon => {
                    return Err(format!("`{}` has a `:` size and no binding", v.name));
                }
            });
        }
        let n = dims.iter().product();
        Ok(Value::Array {
            dims,
            data: vec![0.0; n],
        })
    }

    /// Runs an external function on constants: its outputs in order.
    fn run_external(
        &self,
        f: &flat::Function,
        cname: &str,
        env: &Env,
        objects: &ext::Objects,
        depth: usize,
    ) -> VResult<Vec<Value>> {
        let ext_clause = f.external.as_ref().ok_or("not an external function")?;
        let mut args = self.external_constants(f, env, depth)?;
        let no_files = ext::NoFiles;
        let files: &dyn ext::Files = match &self.ext.files {
            Some(TableFiles(f)) => f.as_ref(),
            None => &no_files,
        };
        let ret = ext::call_with_files(cname, &mut args, objects, files)
            .map_err(|e| format!("`{}`: {e}", f.name))?;
        let mut outs = Vec::new();
        for v in f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Output)
        {
            let from_return = ext_clause
                .output
                .as_ref()
                .and_then(simple_name)
                .is_some_and(|n| n == v.name);
            let value = if from_return {
                ret.clone()
                    .ok_or_else(|| format!("`{cname}` returned no value"))?
            } else if let Some(k) = ext_clause
                .arguments
                .iter()
                .position(|a| simple_name(a) == Some(v.name.as_str()))
            {
                args[k].clone()
            } else {
                // An output the external call does not set keeps its binding.
                match &v.binding {
                    Some(b) => self.constant(b, env, depth)?,
                    None => {
                        return Err(format!("`{}` does not set its output `{}`", f.name, v.name));
                    }
                }
            };
            outs.push(value);
        }
        Ok(outs)
    }

    /// A constant expression: Strings, numbers, arrays of numbers; function
    /// calls by interpreting their algorithms or running them natively.
    fn constant(&self, e: &Expr, env: &Env, depth: usize) -> VResult<Value> {
        if depth > 64 {
            return Err("constant evaluation nested too deeply".into());
        }
        let num = |x: f64| -> VResult<Value> { Ok(Value::Real(x)) };
        Ok(match e {
            Expr::Integer(i) => Value::Integer(*i),
            Expr::Real(x) => Value::Real(*x),
            Expr::Bool(b) => Value::Boolean(*b),
            Expr::String(s) => Value::String(unescape(s)),
            Expr::Ref(r) if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() => {
                let name = r.parts[0].name.as_str();
                if let Some(v) = env.get(name) {
                    return Ok(v.clone());
                }
                if let Some(v) = self.ext.vars.get(name).copied() {
                    if v.ty == flat::Type::String {
                        let b = v
                            .binding
                            .as_ref()
                            .ok_or_else(|| format!("the String `{name}` has no value"))?;
                        return self.constant(b, &Env::new(), depth + 1);
                    }
                    return match self.val(e).ok().and_then(|x| self.known_val(&x)) {
                        Some(c) => Ok(typed(c, &v.ty)),
                        None => match &v.binding {
                            Some(b) if v.variability <= flat::Variability::Parameter => {
                                self.constant(b, &Env::new(), depth + 1)
                            }
                            _ => Err(format!("`{name}` is not known before simulation")),
                        },
                    };
                }
                return self.symbolic_constant(e);
            }
            Expr::Ref(r) if r.parts.len() == 1 && env.contains_key(&r.parts[0].name) => {
                let base = &env[&r.parts[0].name];
                let mut idx = Vec::new();
                for s in &r.parts[0].subscripts {
                    match s {
                        flat::Subscript::Expr(i) => {
                            idx.push(self.constant(i, env, depth + 1)?.int()?)
                        }
                        flat::Subscript::Colon => {
                            return Err("a `:` subscript in a constant".into());
                        }
                    }
                }
                index(base, &idx)?
            }
            Expr::Unary { op, operand } => {
                let a = self.constant(operand, env, depth + 1)?;
                match op {
                    UnaryOp::Not => Value::Boolean(a.num()? == 0.0),
                    UnaryOp::Minus | UnaryOp::ElemMinus => match a {
                        Value::Integer(i) => Value::Integer(-i),
                        a => Value::Real(-a.num()?),
                    },
                    UnaryOp::Plus | UnaryOp::ElemPlus => a,
                }
            }
            Expr::Binary { op, lhs, rhs } => {
                let a = self.constant(lhs, env, depth + 1)?;
                // `and`/`or` short-circuit, so a guarded operand need not
                // be known (`tableOnFile and isEmpty(fileName)`).
                match op {
                    BinaryOp::And if a.num()? == 0.0 => return Ok(Value::Boolean(false)),
                    BinaryOp::Or if a.num()? != 0.0 => return Ok(Value::Boolean(true)),
                    _ => {}
                }
                let b = self.constant(rhs, env, depth + 1)?;
                binary(*op, a, b)?
            }
            Expr::If {
                branches,
                else_value,
            } => {
                for (c, v) in branches {
                    if self.constant(c, env, depth + 1)?.num()? != 0.0 {
                        return self.constant(v, env, depth + 1);
                    }
                }
                return self.constant(else_value, env, depth + 1);
            }
            Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } => {
                let args = arguments
                    .iter()
                    .map(|a| self.constant(a, env, depth + 1))
                    .collect::<VResult<Vec<_>>>();
                match (function.as_str(), args) {
                    ("size", Ok(a)) if a.len() == 2 => match &a[0] {
                        Value::Array { dims, .. } => {
                            let k = a[1].int()?;
                            Value::Integer(*dims.get((k - 1).max(0) as usize).ok_or_else(|| {
                                format!("size(…, {k}) of a {}-dimensional array", dims.len())
                            })? as i64)
                        }
                        _ => return Err("size of a scalar".into()),
                    },
                    ("abs", Ok(a)) if a.len() == 1 => match a[0] {
                        Value::Integer(i) => Value::Integer(i.abs()),
                        ref x => num(x.num()?.abs())?,
                    },
                    ("min" | "max", Ok(a)) if a.len() == 2 => {
                        let (x, y) = (a[0].num()?, a[1].num()?);
                        let pick_x = if function == "min" { x <= y } else { x >= y };
                        if pick_x { a[0].clone() } else { a[1].clone() }
                    }
                    ("integer", Ok(a)) if a.len() == 1 => {
                        Value::Integer(a[0].num()?.floor() as i64)
                    }
                    _ if env.is_empty() => return self.symbolic_constant(e),
                    (f, _) => {
                        return Err(format!(
                            "the builtin `{f}` in a constant String computation"
                        ));
                    }
                }
            }
            Expr::Call {
                function,
                builtin: false,
                arguments,
                named,
            } => {
                let mut outs = self.call_constant(function, arguments, named, env, depth + 1)?;
                if outs.is_empty() {
                    return Err(format!("`{function}` has no output"));
                }
                outs.swap_remove(0)
            }
            _ if env.is_empty() => return self.symbolic_constant(e),
            other => return Err(format!("`{other}` in a constant String computation")),
        })
    }

    /// The value of a String parameter or constant (MLS 4.5: known before
    /// simulation), as a literal: `C1 = substring(VectorGroup, 1, 1)` is
    /// `"D"`. `None` for variables of other types; an error when the value
    /// cannot be computed.
    pub(crate) fn string_parameter(&self, name: &str) -> VResult<Option<Expr>> {
        let Some(v) = self.ext.vars.get(name).copied() else {
            return Ok(None);
        };
        if v.ty != flat::Type::String || v.variability > flat::Variability::Parameter {
            return Ok(None);
        }
        let b = v.binding.as_ref().or_else(|| {
            v.attributes
                .iter()
                .find(|(n, _)| n == "start")
                .map(|(_, e)| e)
        });
        let Some(b) = b else {
            // No binding and no start: the default start "" (MLS 4.9.5).
            return Ok(Some(Expr::String(String::new())));
        };
        match self.constant(b, &Env::new(), 1) {
            Ok(Value::String(s)) => Ok(Some(Expr::String(escape(&s)))),
            Ok(other) => Err(format!("the String `{name}` has the value {other:?}")),
            // A binding the String interpreter does not take (a field of a
            // record constructor): the symbolic evaluator.
            Err(e) => match self.val(b) {
                Ok(Val::S(Expr::String(s))) => Ok(Some(Expr::String(s))),
                _ => Err(format!("the String `{name}` cannot be evaluated: {e}")),
            },
        }
    }

    /// A number or array the symbolic evaluator knows.
    fn symbolic_constant(&self, e: &Expr) -> VResult<Value> {
        let v = self.val(e)?;
        self.known_val(&v)
            .ok_or_else(|| format!("`{e}` is not known before simulation"))
    }

    /// Calls a function on constants: external ones natively, others by
    /// interpreting their algorithm.
    fn call_constant(
        &self,
        function: &str,
        arguments: &[Expr],
        named: &[(String, Expr)],
        caller: &Env,
        depth: usize,
    ) -> VResult<Vec<Value>> {
        let f = *self
            .functions
            .get(function)
            .ok_or_else(|| format!("unknown function `{function}`"))?;
        let env = self.bind_constants(f, arguments, named, caller, depth)?;
        if ext::is_load_resource(function) {
            let uri = match env.values().next() {
                Some(Value::String(u)) if env.len() == 1 => u.clone(),
                _ => return Err(format!("`{function}` takes one String")),
            };
            let files = self
                .ext
                .files
                .as_ref()
                .ok_or_else(|| format!("the URI `{uri}` cannot be resolved here"))?;
            return Ok(vec![Value::String(files.0.resolve_uri(&uri)?)]);
        }
        if let Some(cname) = external_name(f) {
            if ext::is_impure(cname) || f.impure && !ext::only_reads_files(cname) {
                return Err(format!(
                    "the impure function `{function}` before simulation"
                ));
            }
            return self.run_external(f, cname, &env, &ext::Objects::new(), depth);
        }
        let mut env = env;
        for v in f
            .variables
            .iter()
            .filter(|v| v.causality != flat::Causality::Input)
        {
            let value = match &v.binding {
                Some(b) => self.constant(b, &env, depth)?,
                None => self.zero_of(v, &env, depth)?,
            };
            env.insert(v.name.clone(), value);
        }
        let mut steps = 0;
        for alg in &f.algorithms {
            if self.run_statements(alg, &mut env, &mut steps, depth)? != Flow::Next {
                break;
            }
        }
        Ok(f.variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Output)
            .map(|v| env[&v.name].clone())
            .collect())
    }

    fn run_statements(
        &self,
        stmts: &[flat::Statement],
        env: &mut Env,
        steps: &mut usize,
        depth: usize,
    ) -> VResult<Flow> {
        for s in stmts {
            *steps += 1;
            if *steps > STEP_LIMIT {
                return Err(format!(
                    "a constant function call runs more than {STEP_LIMIT} statements"
                ));
            }
            match &s.kind {
                StatementKind::Assignment { target, value } => {
                    let name = simple_name(target).ok_or_else(|| {
                        format!("the assignment to `{target}` in a constant computation")
                    })?;
                    let v = self.constant(value, env, depth)?;
                    env.insert(name.to_owned(), v);
                }
                StatementKind::MultiAssignment { targets, value } => {
                    let Expr::Call {
                        function,
                        arguments,
                        named,
                        ..
                    } = value
                    else {
                        return Err(format!("`{value}` assigned to several targets"));
                    };
                    let outs = self.call_constant(function, arguments, named, env, depth + 1)?;
                    for (t, v) in targets.iter().zip(outs) {
                        if let Some(t) = t {
                            let name = simple_name(t).ok_or_else(|| format!("the target `{t}`"))?;
                            env.insert(name.to_owned(), v);
                        }
                    }
                }
                StatementKind::If {
                    branches,
                    else_branch,
                } => {
                    let mut body = else_branch;
                    for (c, b) in branches {
                        if self.constant(c, env, depth)?.num()? != 0.0 {
                            body = b;
                            break;
                        }
                    }
                    let flow = self.run_statements(body, env, steps, depth)?;
                    if flow != Flow::Next {
                        return Ok(flow);
                    }
                }
                StatementKind::While { condition, body } => {
                    while self.constant(condition, env, depth)?.num()? != 0.0 {
                        *steps += 1;
                        if *steps > STEP_LIMIT {
                            return Err(format!(
                                "a constant function call runs more than {STEP_LIMIT} statements"
                            ));
                        }
                        match self.run_statements(body, env, steps, depth)? {
                            Flow::Break => break,
                            Flow::Return => return Ok(Flow::Return),
                            Flow::Next => {}
                        }
                    }
                }
                StatementKind::For { iterators, body } => {
                    let [(name, range)] = iterators.as_slice() else {
                        return Err(
                            "a `for` with several iterators in a constant computation".into()
                        );
                    };
                    let Expr::Range { start, step, stop } = range else {
                        return Err(format!("the range `{range}` in a constant computation"));
                    };
                    let a = self.constant(start, env, depth)?.int()?;
                    let st = match step {
                        Some(s) => self.constant(s, env, depth)?.int()?,
                        None => 1,
                    };
                    let b = self.constant(stop, env, depth)?.int()?;
                    if st == 0 {
                        return Err("a `for` range with step 0".into());
                    }
                    let mut i = a;
                    while (st > 0 && i <= b) || (st < 0 && i >= b) {
                        env.insert(name.clone(), Value::Integer(i));
                        match self.run_statements(body, env, steps, depth)? {
                            Flow::Break => break,
                            Flow::Return => return Ok(Flow::Return),
                            Flow::Next => {}
                        }
                        i += st;
                    }
                }
                StatementKind::Call {
                    function,
                    arguments,
                    ..
                } if function == "assert" => {
                    if let Some(c) = arguments.first()
                        && self.constant(c, env, depth)?.num()? == 0.0
                    {
                        let msg = arguments
                            .get(1)
                            .and_then(|m| self.constant(m, env, depth).ok())
                            .and_then(|m| m.str().ok().map(str::to_owned))
                            .unwrap_or_default();
                        return Err(format!("assertion failed: {msg}"));
                    }
                }
                StatementKind::Break => return Ok(Flow::Break),
                StatementKind::Return => return Ok(Flow::Return),
                other => return Err(format!("the statement {other:?} in a constant computation")),
            }
        }
        Ok(Flow::Next)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Flow {
    Next,
    Break,
    Return,
}

pub(crate) fn simple_name(e: &Expr) -> Option<&str> {
    match e {
        Expr::Ref(r) if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() => {
            Some(&r.parts[0].name)
        }
        _ => None,
    }
}

/// A number as the variable's type.
fn typed(v: Value, ty: &flat::Type) -> Value {
    match (ty, &v) {
        (flat::Type::Integer | flat::Type::Enumeration(_), Value::Real(x)) if x.fract() == 0.0 => {
            Value::Integer(*x as i64)
        }
        (flat::Type::Boolean, Value::Real(x)) => Value::Boolean(*x != 0.0),
        _ => v,
    }
}

fn value_val(v: &Value) -> Val {
    match v {
        Value::Array { dims, data } if !dims.is_empty() => Val::A(
            dims.clone(),
            data.iter().map(|&x| Val::S(Expr::Real(x))).collect(),
        ),
        other => Val::S(value_to_expr(other)),
    }
}

/// A string as the text of a Modelica string literal (MLS 2.4.6).
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c => out.push(c),
        }
    }
    out
}

/// `a op b` of two String literals (their escapes as in the source):
/// comparisons (MLS 3.5: lexicographic) and `+` (concatenation, MLS 3.4).
pub(crate) fn string_binary(op: BinaryOp, a: &str, b: &str) -> VResult<Expr> {
    let (x, y) = (unescape(a), unescape(b));
    Ok(match op {
        BinaryOp::Add | BinaryOp::ElemAdd => Expr::String(escape(&(x + &y))),
        BinaryOp::Eq => Expr::Bool(x == y),
        BinaryOp::Ne => Expr::Bool(x != y),
        BinaryOp::Lt => Expr::Bool(x < y),
        BinaryOp::Le => Expr::Bool(x <= y),
        BinaryOp::Gt => Expr::Bool(x > y),
        BinaryOp::Ge => Expr::Bool(x >= y),
        other => return Err(format!("`{other:?}` of two Strings")),
    })
}

/// The escapes of a Modelica string literal (MLS 2.4.6) resolved.
pub(crate) fn unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next() {
            Some('n') => out.push('\n'),
            Some('t') => out.push('\t'),
            Some('r') => out.push('\r'),
            Some(other) => out.push(other),
            None => out.push('\\'),
        }
    }
    out
}

fn index(base: &Value, idx: &[i64]) -> VResult<Value> {
    let Value::Array { dims, data } = base else {
        return Err("a subscript of a scalar".into());
    };
    if idx.len() != dims.len() {
        return Err("a partial subscript in a constant computation".into());
    }
    let mut off = 0;
    for (k, (&i, &d)) in idx.iter().zip(dims).enumerate() {
        if i < 1 || i as usize > d {
            return Err(format!(
                "subscript {i} of dimension {} (size {d}) is out of range",
                k + 1
            ));
        }
        off = off * d + (i as usize - 1);
    }
    Ok(Value::Real(data[off]))
}

fn binary(op: BinaryOp, a: Value, b: Value) -> VResult<Value> {
    use std::cmp::Ordering;
    if let (Value::String(x), Value::String(y)) = (&a, &b) {
        let ord = x.cmp(y);
        return Ok(match op {
            BinaryOp::Add | BinaryOp::ElemAdd => Value::String(format!("{x}{y}")),
            BinaryOp::Eq => Value::Boolean(ord == Ordering::Equal),
            BinaryOp::Ne => Value::Boolean(ord != Ordering::Equal),
            BinaryOp::Lt => Value::Boolean(ord == Ordering::Less),
            BinaryOp::Le => Value::Boolean(ord != Ordering::Greater),
            BinaryOp::Gt => Value::Boolean(ord == Ordering::Greater),
            BinaryOp::Ge => Value::Boolean(ord != Ordering::Less),
            _ => return Err("this operation on Strings".into()),
        });
    }
    let ints = matches!((&a, &b), (Value::Integer(_), Value::Integer(_)));
    let (x, y) = (a.num()?, b.num()?);
    let n = |v: f64| {
        if ints && v.fract() == 0.0 {
            Value::Integer(v as i64)
        } else {
            Value::Real(v)
        }
    };
    Ok(match op {
        BinaryOp::Add | BinaryOp::ElemAdd => n(x + y),
        BinaryOp::Sub | BinaryOp::ElemSub => n(x - y),
        BinaryOp::Mul | BinaryOp::ElemMul => n(x * y),
        BinaryOp::Div | BinaryOp::ElemDiv => Value::Real(x / y),
        BinaryOp::Pow | BinaryOp::ElemPow => Value::Real(x.powf(y)),
        BinaryOp::And => Value::Boolean(x != 0.0 && y != 0.0),
        BinaryOp::Or => Value::Boolean(x != 0.0 || y != 0.0),
        BinaryOp::Eq => Value::Boolean(x == y),
        BinaryOp::Ne => Value::Boolean(x != y),
        BinaryOp::Lt => Value::Boolean(x < y),
        BinaryOp::Le => Value::Boolean(x <= y),
        BinaryOp::Gt => Value::Boolean(x > y),
        BinaryOp::Ge => Value::Boolean(x >= y),
    })
}
