//! Scalarization: flat variables become scalars (`x[2]`), equations become
//! scalar equations (`for` unrolled, array equations elementwise, `if`
//! equations with parameter conditions resolved, MLS 8.3.3/8.3.4), calls of
//! functions whose algorithm is a sequence of assignments are inlined
//! (MLS 12.4), and parameters and start values are evaluated.

use crate::sym;
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast::BinaryOp;
use causa_ir::dae::{WhenAction, WhenBranch};
use causa_ir::flat::{self, Expr, Subscript};
use std::cell::RefCell;
use std::collections::{HashMap, HashSet};

/// A scalar variable before roles are assigned.
pub struct Scalar<'a> {
    pub name: String,
    pub flat: &'a flat::Variable,
    /// Position of this element in the flat variable's elements.
    pub elem: usize,
    pub when_assigned: bool,
}

pub struct ScalarEq {
    pub lhs: Expr,
    pub rhs: Expr,
    pub span: Span,
}

pub struct WhenEq {
    pub branches: Vec<WhenBranch>,
    pub span: Span,
}

pub struct Expander<'a> {
    functions: HashMap<&'a str, &'a flat::Function>,
    arrays: HashMap<String, Vec<usize>>,
    pub scalars: Vec<Scalar<'a>>,
    pub index: HashMap<String, usize>,
    /// Variables the simulation cannot represent (strings, records…).
    skipped: HashMap<String, &'static str>,
    enums: HashMap<(String, String), f64>,
    iters: RefCell<Vec<(String, i64)>>,
    values: RefCell<HashMap<String, Option<f64>>>,
    in_progress: RefCell<HashSet<String>>,
    depth: RefCell<usize>,
    pub diagnostics: Vec<Diagnostic>,
}

fn unsupported(what: impl Into<String>, span: Span) -> Diagnostic {
    Diagnostic::error(codes::ED001, what, span)
}

fn element_names(base: &str, dims: &[usize]) -> Vec<String> {
    let mut out = vec![String::new()];
    for &d in dims {
        let mut next = Vec::with_capacity(out.len() * d);
        for prefix in &out {
            for i in 1..=d {
                if prefix.is_empty() {
                    next.push(format!("{i}"));
                } else {
                    next.push(format!("{prefix},{i}"));
                }
            }
        }
        out = next;
    }
    if dims.is_empty() {
        vec![base.to_owned()]
    } else {
        out.into_iter().map(|s| format!("{base}[{s}]")).collect()
    }
}

impl<'a> Expander<'a> {
    pub fn new(model: &'a flat::Model) -> Expander<'a> {
        let mut enums = HashMap::new();
        for t in &model.types {
            if let flat::TypeDef::Enumeration { name, literals, .. } = t {
                for (i, l) in literals.iter().enumerate() {
                    enums.insert((name.clone(), l.clone()), (i + 1) as f64);
                }
            }
        }
        for (i, l) in ["error", "warning"].iter().enumerate() {
            enums.insert(("AssertionLevel".into(), (*l).into()), (i + 1) as f64);
        }
        let mut e = Expander {
            functions: model
                .functions
                .iter()
                .map(|f| (f.name.as_str(), f))
                .collect(),
            arrays: HashMap::new(),
            scalars: Vec::new(),
            index: HashMap::new(),
            skipped: HashMap::new(),
            enums,
            iters: RefCell::new(Vec::new()),
            values: RefCell::new(HashMap::new()),
            in_progress: RefCell::new(HashSet::new()),
            depth: RefCell::new(0),
            diagnostics: Vec::new(),
        };
        for v in model.constants.iter().chain(&model.variables) {
            e.declare(v);
        }
        e
    }

    fn declare(&mut self, v: &'a flat::Variable) {
        let why = match &v.ty {
            flat::Type::String => Some("a String variable"),
            flat::Type::Clock => Some("a Clock variable"),
            flat::Type::Record(_) => Some("a record variable"),
            flat::Type::ExternalObject(_) => Some("an external object"),
            _ => None,
        };
        if let Some(why) = why {
            self.skipped.insert(v.name.clone(), why);
            return;
        }
        let mut dims = Vec::new();
        for d in &v.dims {
            match d {
                flat::Dim::Fixed(n) => dims.push(*n as usize),
                _ => {
                    self.skipped
                        .insert(v.name.clone(), "an array without a fixed size");
                    return;
                }
            }
        }
        if !dims.is_empty() {
            self.arrays.insert(v.name.clone(), dims.clone());
        }
        for (elem, name) in element_names(&v.name, &dims).into_iter().enumerate() {
            self.index.insert(name.clone(), self.scalars.len());
            self.scalars.push(Scalar {
                name,
                flat: v,
                elem,
                when_assigned: false,
            });
        }
    }

    /// The value of a parameter or constant scalar, evaluated on demand.
    pub fn value(&self, name: &str) -> Option<f64> {
        if let Some(v) = self.values.borrow().get(name) {
            return *v;
        }
        let &i = self.index.get(name)?;
        let s = &self.scalars[i];
        if s.flat.variability > flat::Variability::Parameter {
            return None;
        }
        if !self.in_progress.borrow_mut().insert(name.to_owned()) {
            return None;
        }
        let expr = s
            .flat
            .binding
            .as_ref()
            .or_else(|| self.attribute(s.flat, "start"));
        let v = expr.and_then(|e| self.element_value(e, s.elem));
        self.in_progress.borrow_mut().remove(name);
        self.values.borrow_mut().insert(name.to_owned(), v);
        v
    }

    fn element_value(&self, e: &Expr, elem: usize) -> Option<f64> {
        let items = self.expand(e).ok()?;
        let item = if items.len() == 1 {
            &items[0]
        } else {
            items.get(elem)?
        };
        self.eval(item).ok()
    }

    pub fn eval(&self, e: &Expr) -> Result<f64, String> {
        sym::eval(e, &mut |n| self.value(n))
    }

    pub fn attribute(&self, v: &'a flat::Variable, name: &str) -> Option<&'a Expr> {
        v.attributes.iter().find(|(n, _)| n == name).map(|(_, e)| e)
    }

    /// An attribute of one element, expanded (broadcast when scalar).
    pub fn element_attribute(&self, s: &Scalar<'a>, name: &str) -> Option<Expr> {
        let e = self.attribute(s.flat, name)?;
        let items = self.expand(e).ok()?;
        if items.len() == 1 {
            items.into_iter().next()
        } else {
            items.into_iter().nth(s.elem)
        }
    }

    pub fn element_binding(&self, s: &Scalar<'a>) -> Option<Result<Expr, String>> {
        let e = s.flat.binding.as_ref()?;
        Some(self.expand(e).and_then(|items| {
            let n = items.len();
            if n == 1 {
                Ok(items.into_iter().next().unwrap_or(Expr::Integer(0)))
            } else {
                items
                    .into_iter()
                    .nth(s.elem)
                    .ok_or_else(|| format!("the binding has {n} elements"))
            }
        }))
    }

    fn int(&self, e: &Expr) -> Result<i64, String> {
        let items = self.expand(e)?;
        let [item] = items.as_slice() else {
            return Err(format!("`{e}` is not a scalar"));
        };
        let v = self.eval(item)?;
        if v.fract() != 0.0 {
            return Err(format!("`{e}` is not an integer"));
        }
        Ok(v as i64)
    }

    /// The values of a `for` range or iterator array.
    fn range(&self, e: &Expr) -> Result<Vec<i64>, String> {
        let items = self.expand(e)?;
        items
            .iter()
            .map(|i| {
                let v = self.eval(i)?;
                Ok(v as i64)
            })
            .collect()
    }

    fn subscript_values(&self, sub: &Subscript, dim: usize) -> Result<Vec<i64>, String> {
        match sub {
            Subscript::Colon => Ok((1..=dim as i64).collect()),
            Subscript::Expr(Expr::End) => Ok(vec![dim as i64]),
            Subscript::Expr(e) => {
                let e = sym::map(e, &mut |s| {
                    matches!(s, Expr::End).then_some(Expr::Integer(dim as i64))
                });
                self.range(&e)
            }
        }
    }

    fn resolve_ref(&self, r: &flat::ComponentRef) -> Result<Vec<Expr>, String> {
        let mut base = String::new();
        let last = r.parts.len() - 1;
        for (i, p) in r.parts.iter().enumerate() {
            if i > 0 {
                base.push('.');
            }
            base.push_str(&p.name);
            if i < last && !p.subscripts.is_empty() {
                let idx: Vec<String> = p
                    .subscripts
                    .iter()
                    .map(|s| match s {
                        Subscript::Expr(e) => self.int(e).map(|v| v.to_string()),
                        Subscript::Colon => Err("a `:` subscript inside a name".to_owned()),
                    })
                    .collect::<Result<_, _>>()?;
                base.push_str(&format!("[{}]", idx.join(",")));
            }
        }
        let subs = &r.parts[last].subscripts;
        if base == "time" && subs.is_empty() {
            return Ok(vec![sym::var("time")]);
        }
        if let Some(dims) = self.arrays.get(&base) {
            let mut lists = Vec::new();
            for (k, &d) in dims.iter().enumerate() {
                match subs.get(k) {
                    Some(s) => lists.push(self.subscript_values(s, d)?),
                    None => lists.push((1..=d as i64).collect()),
                }
            }
            if subs.len() > dims.len() {
                return Err(format!("too many subscripts for `{base}`"));
            }
            let mut names = vec![String::new()];
            for list in lists {
                let mut next = Vec::new();
                for prefix in &names {
                    for i in &list {
                        next.push(if prefix.is_empty() {
                            i.to_string()
                        } else {
                            format!("{prefix},{i}")
                        });
                    }
                }
                names = next;
            }
            return names
                .into_iter()
                .map(|s| {
                    let name = format!("{base}[{s}]");
                    if self.index.contains_key(&name) {
                        Ok(sym::var(&name))
                    } else {
                        Err(format!("`{name}` is out of bounds"))
                    }
                })
                .collect();
        }
        if !subs.is_empty() {
            return Err(format!("`{base}` is not an array"));
        }
        if self.index.contains_key(&base) {
            return Ok(vec![sym::var(&base)]);
        }
        if let Some(why) = self.skipped.get(&base) {
            return Err(format!(
                "`{base}` is {why}, which simulation does not support yet"
            ));
        }
        Err(format!("unknown variable `{base}`"))
    }

    /// Expands `e` into its scalar elements (one for a scalar expression).
    pub fn expand(&self, e: &Expr) -> Result<Vec<Expr>, String> {
        Ok(match e {
            Expr::Integer(_) | Expr::Real(_) | Expr::Bool(_) => vec![e.clone()],
            Expr::String(_) => return Err("a String expression".into()),
            Expr::Iterator(name) => {
                let iters = self.iters.borrow();
                let (_, v) = iters
                    .iter()
                    .rev()
                    .find(|(n, _)| n == name)
                    .ok_or_else(|| format!("unknown iterator `{name}`"))?;
                vec![Expr::Integer(*v)]
            }
            Expr::EnumLiteral { ty, literal } => {
                let v = if ty == "StateSelect" {
                    sym::state_select_index(literal)
                } else {
                    self.enums.get(&(ty.clone(), literal.clone())).copied()
                };
                let v = v.ok_or_else(|| format!("unknown literal `{ty}.{literal}`"))?;
                vec![Expr::Integer(v as i64)]
            }
            Expr::Ref(r) => {
                // Iterators of `for` equations may arrive as plain names.
                if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() {
                    let iters = self.iters.borrow();
                    if let Some((_, v)) = iters.iter().rev().find(|(n, _)| *n == r.parts[0].name) {
                        return Ok(vec![Expr::Integer(*v)]);
                    }
                }
                self.resolve_ref(r)?
            }
            Expr::Call {
                function,
                builtin: true,
                arguments,
                named,
            } => self.builtin(function, arguments, named)?,
            Expr::Call {
                function,
                builtin: false,
                arguments,
                named,
            } => vec![self.inline(function, arguments, named)?],
            Expr::Unary { op, operand } => self
                .expand(operand)?
                .into_iter()
                .map(|o| match op {
                    causa_ir::ast::UnaryOp::Minus | causa_ir::ast::UnaryOp::ElemMinus => {
                        sym::neg(o)
                    }
                    causa_ir::ast::UnaryOp::Plus | causa_ir::ast::UnaryOp::ElemPlus => o,
                    causa_ir::ast::UnaryOp::Not => Expr::Unary {
                        op: *op,
                        operand: Box::new(o),
                    },
                })
                .collect(),
            Expr::Binary { op, lhs, rhs } => {
                let a = self.expand(lhs)?;
                let b = self.expand(rhs)?;
                if *op == BinaryOp::Mul && a.len() > 1 && a.len() == b.len() {
                    // vector * vector is the scalar product (MLS 10.6.4).
                    let mut sum = Expr::Integer(0);
                    for (x, y) in a.into_iter().zip(b) {
                        sum = sym::add(sum, sym::mul(x, y));
                    }
                    return Ok(vec![sum]);
                }
                zip(a, b, |x, y| sym::bin(*op, x, y))?
            }
            Expr::If {
                branches,
                else_value,
            } => {
                let mut conds = Vec::new();
                for (c, v) in branches {
                    let c = self.scalar(c)?;
                    match self.eval(&c) {
                        Ok(b) if conds.is_empty() => {
                            if b != 0.0 {
                                return self.expand(v);
                            }
                        }
                        _ => conds.push((c, self.expand(v)?)),
                    }
                }
                let else_items = self.expand(else_value)?;
                if conds.is_empty() {
                    return Ok(else_items);
                }
                let n = else_items.len();
                (0..n)
                    .map(|k| {
                        Ok(Expr::If {
                            branches: conds
                                .iter()
                                .map(|(c, items)| {
                                    let item = pick(items, k, n)?;
                                    Ok((c.clone(), item))
                                })
                                .collect::<Result<_, String>>()?,
                            else_value: Box::new(else_items[k].clone()),
                        })
                    })
                    .collect::<Result<_, String>>()?
            }
            Expr::Range { start, step, stop } => {
                let a = self.eval(&self.scalar(start)?)?;
                let s = match step {
                    Some(s) => self.eval(&self.scalar(s)?)?,
                    None => 1.0,
                };
                let b = self.eval(&self.scalar(stop)?)?;
                if s == 0.0 {
                    return Err("a range with step 0".into());
                }
                let n = ((b - a) / s + 1e-10).floor() + 1.0;
                let n = n.max(0.0) as usize;
                let int = [start.as_ref(), stop.as_ref()]
                    .iter()
                    .all(|e| !matches!(e, Expr::Real(_)));
                (0..n)
                    .map(|k| {
                        let v = a + k as f64 * s;
                        if int && v.fract() == 0.0 {
                            Expr::Integer(v as i64)
                        } else {
                            Expr::Real(v)
                        }
                    })
                    .collect()
            }
            Expr::Array(items) => {
                let mut out = Vec::new();
                for i in items {
                    out.extend(self.expand(i)?);
                }
                out
            }
            Expr::Matrix(rows) => {
                let mut out = Vec::new();
                for i in rows.iter().flatten() {
                    out.extend(self.expand(i)?);
                }
                out
            }
            Expr::Reduction {
                function,
                element,
                iterators,
            } => {
                let items = self.iterate(element, iterators)?;
                vec![fold(function, items)?]
            }
            Expr::Comprehension { element, iterators } => self.iterate(element, iterators)?,
            Expr::Index { base, subscripts } => {
                let items = self.expand(base)?;
                match subscripts.as_slice() {
                    [Subscript::Expr(s)] => {
                        let k = self.int(s)?;
                        vec![
                            items
                                .get((k - 1).max(0) as usize)
                                .cloned()
                                .ok_or_else(|| format!("index {k} is out of bounds"))?,
                        ]
                    }
                    _ => return Err(format!("the subscripted expression `{e}`")),
                }
            }
            other => return Err(format!("the expression `{other}`")),
        })
    }

    fn iterate(&self, element: &Expr, iterators: &[(String, Expr)]) -> Result<Vec<Expr>, String> {
        let Some(((name, range), rest)) = iterators.split_first() else {
            return self.expand(element);
        };
        let values = self.range(range)?;
        let mut out = Vec::new();
        for v in values {
            self.iters.borrow_mut().push((name.clone(), v));
            let r = self.iterate(element, rest);
            self.iters.borrow_mut().pop();
            out.extend(r?);
        }
        Ok(out)
    }

    pub fn scalar(&self, e: &Expr) -> Result<Expr, String> {
        let mut items = self.expand(e)?;
        if items.len() == 1 {
            Ok(items.remove(0))
        } else {
            Err(format!(
                "`{e}` has {} elements where a scalar is needed",
                items.len()
            ))
        }
    }

    fn builtin(
        &self,
        function: &str,
        arguments: &[Expr],
        named: &[(String, Expr)],
    ) -> Result<Vec<Expr>, String> {
        if !named.is_empty() && function != "smooth" {
            return Err(format!("named arguments of `{function}`"));
        }
        let args = arguments
            .iter()
            .map(|a| self.expand(a))
            .collect::<Result<Vec<_>, _>>()?;
        let one = |k: usize| -> Result<&Vec<Expr>, String> {
            args.get(k)
                .ok_or_else(|| format!("`{function}` needs more arguments"))
        };
        Ok(match function {
            "size" => {
                let Some(Expr::Ref(r)) = arguments.first() else {
                    return Err("`size` of an expression".into());
                };
                let name = &r.parts[0].name;
                let dims = self.arrays.get(name).cloned().unwrap_or_default();
                match arguments.get(1) {
                    Some(k) => {
                        let k = self.int(k)? as usize;
                        vec![Expr::Integer(*dims.get(k - 1).unwrap_or(&1) as i64)]
                    }
                    None => dims.iter().map(|&d| Expr::Integer(d as i64)).collect(),
                }
            }
            "sum" | "product" if args.len() == 1 => vec![fold(function, args[0].clone())?],
            "min" | "max" if args.len() == 1 => vec![fold(function, args[0].clone())?],
            "fill" | "zeros" | "ones" => {
                let (value, dims) = match function {
                    "fill" => (self.scalar(&arguments[0])?, &arguments[1..]),
                    "zeros" => (Expr::Integer(0), arguments),
                    _ => (Expr::Integer(1), arguments),
                };
                let mut n = 1;
                for d in dims {
                    n *= self.int(d)?.max(0) as usize;
                }
                vec![value; n]
            }
            "scalar" => one(0)?.clone(),
            "vector" => one(0)?.clone(),
            "cat" => return Err("`cat`".into()),
            "der" => one(0)?
                .iter()
                .map(|a| match sym::try_ref_name(a) {
                    Some(_) => Ok(sym::call("der", vec![a.clone()])),
                    None if self.eval(a).is_ok() => Ok(Expr::Integer(0)),
                    None => Err(format!("`der` of the expression `{a}`")),
                })
                .collect::<Result<_, String>>()?,
            _ => {
                let n = args.iter().map(Vec::len).max().unwrap_or(1);
                (0..n)
                    .map(|k| {
                        Ok(sym::call(
                            function,
                            args.iter()
                                .map(|a| pick(a, k, n))
                                .collect::<Result<_, String>>()?,
                        ))
                    })
                    .collect::<Result<_, String>>()?
            }
        })
    }

    /// Inlines a call of a function whose algorithm only assigns scalars.
    fn inline(
        &self,
        function: &str,
        arguments: &[Expr],
        named: &[(String, Expr)],
    ) -> Result<Expr, String> {
        let f = self
            .functions
            .get(function)
            .ok_or_else(|| format!("unknown function `{function}`"))?;
        if f.external.is_some() {
            return Err(format!("the external function `{function}`"));
        }
        if *self.depth.borrow() > 32 {
            return Err(format!("calls of `{function}` nested too deeply"));
        }
        let inputs: Vec<&flat::Variable> = f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Input)
            .collect();
        let outputs: Vec<&flat::Variable> = f
            .variables
            .iter()
            .filter(|v| v.causality == flat::Causality::Output)
            .collect();
        let [output] = outputs.as_slice() else {
            return Err(format!("`{function}` has several outputs"));
        };
        let mut env: HashMap<String, Expr> = HashMap::new();
        for (k, input) in inputs.iter().enumerate() {
            if !input.dims.is_empty() {
                return Err(format!("`{function}` takes an array argument"));
            }
            let arg = arguments
                .get(k)
                .or_else(|| named.iter().find(|(n, _)| *n == input.name).map(|(_, e)| e));
            let value = match arg {
                Some(a) => self.scalar(a)?,
                None => {
                    let d = input
                        .binding
                        .as_ref()
                        .ok_or_else(|| format!("`{function}` needs argument `{}`", input.name))?;
                    subst_env(d, &env)
                }
            };
            env.insert(input.name.clone(), value);
        }
        if let Some(b) = &output.binding {
            env.insert(output.name.clone(), subst_env(b, &env));
        }
        for v in &f.variables {
            if v.causality == flat::Causality::None
                && let Some(b) = &v.binding
            {
                let e = subst_env(b, &env);
                env.insert(v.name.clone(), e);
            }
        }
        for alg in &f.algorithms {
            for s in alg {
                match &s.kind {
                    flat::StatementKind::Assignment { target, value } => {
                        let Some(t) = sym::try_ref_name(target) else {
                            return Err(format!("`{function}` assigns to `{target}`"));
                        };
                        let e = subst_env(value, &env);
                        env.insert(t.to_owned(), e);
                    }
                    flat::StatementKind::Call { function: c, .. } if c == "assert" => {}
                    _ => {
                        return Err(format!(
                            "`{function}`, whose algorithm is more than assignments"
                        ));
                    }
                }
            }
        }
        let result = env
            .get(&output.name)
            .cloned()
            .ok_or_else(|| format!("`{function}` does not assign its output"))?;
        *self.depth.borrow_mut() += 1;
        let r = self.scalar(&result);
        *self.depth.borrow_mut() -= 1;
        r
    }

    /// Expands an equation list into scalar equations, `when`s and
    /// diagnostics.
    pub fn equations(
        &mut self,
        eqs: &'a [flat::Equation],
        out: &mut Vec<ScalarEq>,
        whens: &mut Vec<WhenEq>,
    ) {
        for eq in eqs {
            if let Err(d) = self.equation(eq, out, whens) {
                self.diagnostics.push(d);
            }
        }
    }

    fn equation(
        &mut self,
        eq: &'a flat::Equation,
        out: &mut Vec<ScalarEq>,
        whens: &mut Vec<WhenEq>,
    ) -> Result<(), Diagnostic> {
        let span = eq.span;
        let err = |m: String| unsupported(format!("{m} is not supported in simulation yet"), span);
        match &eq.kind {
            flat::EquationKind::Simple { lhs, rhs } => {
                if matches!(lhs, Expr::Tuple(_)) {
                    return Err(err("an equation with several outputs".into()));
                }
                let a = self.expand(lhs).map_err(err)?;
                let b = self.expand(rhs).map_err(err)?;
                for (l, r) in zip_pairs(a, b).map_err(|m| {
                    Diagnostic::error(codes::ED001, format!("array sizes differ: {m}"), span)
                })? {
                    out.push(ScalarEq {
                        lhs: l,
                        rhs: r,
                        span,
                    });
                }
            }
            flat::EquationKind::For { iterators, body } => {
                self.for_loop(iterators, body, out, whens, span)?;
            }
            flat::EquationKind::If {
                branches,
                else_branch,
            } => {
                let mut dynamic = Vec::new();
                for (c, body) in branches {
                    let c = self.scalar(c).map_err(err)?;
                    match self.eval(&c) {
                        Ok(v) if dynamic.is_empty() => {
                            if v != 0.0 {
                                self.equations(body, out, whens);
                                return Ok(());
                            }
                        }
                        _ => dynamic.push((c, body)),
                    }
                }
                if dynamic.is_empty() {
                    self.equations(else_branch, out, whens);
                    return Ok(());
                }
                // MLS 8.3.4: each branch has the same number of equations;
                // equation k of the branches becomes one residual.
                let mut else_eqs = Vec::new();
                let mut no_whens = Vec::new();
                self.equations(else_branch, &mut else_eqs, &mut no_whens);
                let mut branch_eqs = Vec::new();
                for (c, body) in dynamic {
                    let mut eqs = Vec::new();
                    self.equations(body, &mut eqs, &mut no_whens);
                    if eqs.len() != else_eqs.len() {
                        return Err(Diagnostic::error(
                            codes::ED002,
                            "the branches of this if-equation have different numbers of equations",
                            span,
                        ));
                    }
                    branch_eqs.push((c, eqs));
                }
                if !no_whens.is_empty() {
                    return Err(err("a when-equation inside an if-equation".into()));
                }
                for (k, e) in else_eqs.into_iter().enumerate() {
                    let res = |q: &ScalarEq| sym::sub(q.lhs.clone(), q.rhs.clone());
                    out.push(ScalarEq {
                        lhs: Expr::Integer(0),
                        rhs: Expr::If {
                            branches: branch_eqs
                                .iter()
                                .map(|(c, eqs)| (c.clone(), res(&eqs[k])))
                                .collect(),
                            else_value: Box::new(res(&e)),
                        },
                        span: e.span,
                    });
                }
            }
            flat::EquationKind::When { branches } => {
                let mut out_branches = Vec::new();
                for (c, body) in branches {
                    let items = self.expand(c).map_err(err)?;
                    let mut cond = None;
                    for i in items {
                        cond = Some(match cond {
                            None => i,
                            Some(prev) => sym::bin(BinaryOp::Or, prev, i),
                        });
                    }
                    let condition = cond.ok_or_else(|| err("an empty when condition".into()))?;
                    let mut actions = Vec::new();
                    for e in body {
                        self.when_body(e, &mut actions)?;
                    }
                    out_branches.push(WhenBranch {
                        condition,
                        actions,
                        span,
                    });
                }
                whens.push(WhenEq {
                    branches: out_branches,
                    span,
                });
            }
            flat::EquationKind::Call { function, .. } => match function.as_str() {
                "assert" => {}
                other => return Err(err(format!("the equation `{other}(…)` outside when"))),
            },
        }
        Ok(())
    }

    fn for_loop(
        &mut self,
        iterators: &'a [(String, Expr)],
        body: &'a [flat::Equation],
        out: &mut Vec<ScalarEq>,
        whens: &mut Vec<WhenEq>,
        span: Span,
    ) -> Result<(), Diagnostic> {
        let Some(((name, range), rest)) = iterators.split_first() else {
            self.equations(body, out, whens);
            return Ok(());
        };
        let values = self.range(range).map_err(|m| {
            Diagnostic::error(
                codes::ED001,
                format!("the range of this for-equation cannot be evaluated: {m}"),
                span,
            )
        })?;
        for v in values {
            self.iters.borrow_mut().push((name.clone(), v));
            let r = self.for_loop(iterators_tail(rest), body, out, whens, span);
            self.iters.borrow_mut().pop();
            r?;
        }
        Ok(())
    }

    fn when_body(
        &mut self,
        eq: &'a flat::Equation,
        actions: &mut Vec<WhenAction>,
    ) -> Result<(), Diagnostic> {
        let span = eq.span;
        let err = |m: String| {
            unsupported(
                format!("{m} inside when is not supported in simulation yet"),
                span,
            )
        };
        match &eq.kind {
            flat::EquationKind::Simple { lhs, rhs } => {
                let targets = self.expand(lhs).map_err(err)?;
                let values = self.expand(rhs).map_err(err)?;
                for (t, v) in zip_pairs(targets, values).map_err(err)? {
                    let Some(name) = sym::try_ref_name(&t) else {
                        return Err(err(format!("the equation `{t} = {v}`")));
                    };
                    if let Some(&i) = self.index.get(name) {
                        self.scalars[i].when_assigned = true;
                    }
                    actions.push(WhenAction::Assign {
                        target: name.to_owned(),
                        value: v,
                        span,
                    });
                }
            }
            flat::EquationKind::Call {
                function,
                arguments,
                ..
            } => match (function.as_str(), arguments.as_slice()) {
                ("reinit", [x, v]) => {
                    let x = self.scalar(x).map_err(err)?;
                    let v = self.scalar(v).map_err(err)?;
                    let Some(name) = sym::try_ref_name(&x) else {
                        return Err(err(format!("reinit of `{x}`")));
                    };
                    actions.push(WhenAction::Reinit {
                        state: name.to_owned(),
                        value: v,
                        span,
                    });
                }
                ("terminate", args) => actions.push(WhenAction::Terminate {
                    message: match args.first() {
                        Some(Expr::String(s)) => s.clone(),
                        _ => String::new(),
                    },
                    span,
                }),
                ("assert", [c, rest @ ..]) => actions.push(WhenAction::Assert {
                    condition: self.scalar(c).map_err(err)?,
                    message: match rest.first() {
                        Some(Expr::String(s)) => s.clone(),
                        _ => String::new(),
                    },
                    span,
                }),
                (other, _) => return Err(err(format!("`{other}(…)`"))),
            },
            flat::EquationKind::If {
                branches,
                else_branch,
            } => {
                // Each branch assigns the same variables: one conditional
                // assignment per variable.
                let mut else_actions = Vec::new();
                for e in else_branch {
                    self.when_body(e, &mut else_actions)?;
                }
                let mut conds = Vec::new();
                for (c, body) in branches {
                    let c = self.scalar(c).map_err(err)?;
                    let mut acts = Vec::new();
                    for e in body {
                        self.when_body(e, &mut acts)?;
                    }
                    conds.push((c, acts));
                }
                for (k, a) in else_actions.iter().enumerate() {
                    let WhenAction::Assign { target, value, .. } = a else {
                        return Err(err("a conditional reinit".into()));
                    };
                    let mut bs = Vec::new();
                    for (c, acts) in &conds {
                        match acts.get(k) {
                            Some(WhenAction::Assign {
                                target: t,
                                value: v,
                                ..
                            }) if t == target => bs.push((c.clone(), v.clone())),
                            _ => return Err(err("an if-equation with unmatched branches".into())),
                        }
                    }
                    actions.push(WhenAction::Assign {
                        target: target.clone(),
                        value: Expr::If {
                            branches: bs,
                            else_value: Box::new(value.clone()),
                        },
                        span,
                    });
                }
            }
            flat::EquationKind::For { .. } => return Err(err("a for-equation".into())),
            flat::EquationKind::When { .. } => return Err(err("a nested when".into())),
        }
        Ok(())
    }
}

fn iterators_tail(rest: &[(String, Expr)]) -> &[(String, Expr)] {
    rest
}

fn pick(items: &[Expr], k: usize, n: usize) -> Result<Expr, String> {
    if items.len() == 1 {
        Ok(items[0].clone())
    } else if items.len() == n {
        Ok(items[k].clone())
    } else {
        Err(format!("sizes {} and {n} differ", items.len()))
    }
}

fn zip(a: Vec<Expr>, b: Vec<Expr>, f: impl Fn(Expr, Expr) -> Expr) -> Result<Vec<Expr>, String> {
    Ok(zip_pairs(a, b)?.into_iter().map(|(x, y)| f(x, y)).collect())
}

fn zip_pairs(a: Vec<Expr>, b: Vec<Expr>) -> Result<Vec<(Expr, Expr)>, String> {
    let n = a.len().max(b.len());
    if a.len() != b.len() && a.len() != 1 && b.len() != 1 {
        return Err(format!("{} and {} elements", a.len(), b.len()));
    }
    (0..n)
        .map(|k| Ok((pick(&a, k, n)?, pick(&b, k, n)?)))
        .collect()
}

fn fold(function: &str, items: Vec<Expr>) -> Result<Expr, String> {
    let mut it = items.into_iter();
    let Some(first) = it.next() else {
        return Ok(match function {
            "product" => Expr::Integer(1),
            _ => Expr::Integer(0),
        });
    };
    Ok(it.fold(first, |acc, e| match function {
        "sum" => sym::add(acc, e),
        "product" => sym::mul(acc, e),
        f => sym::call(f, vec![acc, e]),
    }))
}

fn subst_env(e: &Expr, env: &HashMap<String, Expr>) -> Expr {
    sym::map(e, &mut |s| {
        let name = sym::try_ref_name(s)?;
        env.get(name).cloned()
    })
}
