//! Compile-time calls of Modelica functions (MLS 12.4), for the evaluator:
//! a structural parameter may be bound to a call of a pure function
//! (`parameter Integer mBase = numberOfSymmetricBaseSystems(m)`), and its
//! value is then needed for array sizes and conditions (MLS 4.5, 4.4.5).
//!
//! Input: a function class, constant arguments. Output: the values of its
//! outputs, or `None` when the call cannot be evaluated here (an external
//! or impure function, a `when` statement, a failed `assert`, a read of an
//! unassigned variable, or too many steps). The caller decides whether that
//! is an error; nothing here reports one.
//!
//! Local variables (inputs, outputs, protected) live in the scope's
//! iterator list, so the expression evaluator sees them before any
//! lookup. A variable without a value is [`Value::Undef`]; every operation
//! on it fails, so an unassigned read never yields an invented number.

use crate::Ctx;
use crate::eval::{Scope, Value};
use crate::lookup::{ClassRef, Member, ScopeKind};
use causa_ir::ast;

/// Statements one top-level call may execute (loops are bounded by it).
const STEP_LIMIT: usize = 2_000_000;

/// How a statement list ended.
enum Flow {
    Normal,
    Break,
    Return,
}

/// One subscript of an assignment target or a slice.
enum Sel {
    One(usize),
    Many(Vec<usize>),
}

impl<'a> Ctx<'a> {
    /// Calls the function `class` with `args` (written in `sc`) and returns
    /// its outputs in declaration order.
    pub(crate) fn eval_function(
        &mut self,
        class: &ClassRef<'a>,
        args: &'a ast::CallArguments,
        sc: &Scope<'a>,
    ) -> Option<Vec<Value>> {
        if args.iterators.is_some() {
            return None;
        }
        let span = class.def()?.name.span;
        let class = self.resolve_short(class.clone(), span)?;
        let def = class.def()?;
        if !matches!(
            def.kind,
            ast::ClassKind::Function | ast::ClassKind::OperatorFunction
        ) || def.purity == Some(ast::Purity::Impure)
        {
            return None;
        }
        let positional: Vec<Value> = args
            .positional
            .iter()
            .map(|a| self.eval(a, sc))
            .collect::<Option<_>>()?;
        let mut named = Vec::new();
        for a in &args.named {
            named.push((a.name.name.clone(), self.eval(&a.value, sc)?));
        }
        self.call_function(&class, positional, named)
    }

    /// Calls `class` (a resolved function class) with argument values.
    pub(crate) fn call_function(
        &mut self,
        class: &ClassRef<'a>,
        positional: Vec<Value>,
        named: Vec<(String, Value)>,
    ) -> Option<Vec<Value>> {
        let key = format!("{}{positional:?}{named:?}", class.qname);
        if let Some(v) = self.fn_cache.get(&key) {
            return v.clone();
        }
        if self.fn_depth == 0 {
            self.fn_steps = 0;
        }
        if self.fn_depth > 32 {
            return None;
        }
        self.fn_depth += 1;
        let r = self.call_function_inner(class, positional, named);
        self.fn_depth -= 1;
        self.fn_cache.insert(key, r.clone());
        r
    }

    fn call_function_inner(
        &mut self,
        class: &ClassRef<'a>,
        positional: Vec<Value>,
        named: Vec<(String, Value)>,
    ) -> Option<Vec<Value>> {
        let inst = self.new_inst(class, None, ScopeKind::Function)?;
        let members = self.members(&inst);
        let parts: Vec<_> = members
            .parts
            .iter()
            .rev()
            .cloned()
            .chain(std::iter::once(inst.clone()))
            .collect();
        // An external function cannot run here, except the `builtin` ones
        // of `Modelica.Math` (MLS 12.9), which name a builtin function.
        let mut body: Vec<(crate::lookup::InstRef<'a>, &'a [ast::Statement])> = Vec::new();
        let mut builtin = None;
        for p in &parts {
            if let ast::ClassBody::Long(l) = &p.def.body {
                if let Some(ext) = &l.composition.external {
                    if ext.language.as_ref().is_some_and(|l| l.raw == "builtin") {
                        builtin = Some(
                            ext.call
                                .as_ref()
                                .map(|c| c.function.name.clone())
                                .unwrap_or_else(|| p.def.name.name.clone()),
                        );
                    } else {
                        return None;
                    }
                }
                for s in &l.composition.sections {
                    if let ast::Section::Algorithm { statements, .. } = s {
                        body.push((p.clone(), statements));
                    }
                }
            }
        }
        let mut sc = Scope::new(&inst);
        let mut outputs = Vec::new();
        let mut pending = Vec::new();
        let mut positional = positional.into_iter();
        for m in &members.list {
            let Member::Component(c) = m else { continue };
            let causality = c.clause.prefix.causality;
            if causality == Some(ast::Causality::Input) && !c.protected {
                let given = positional.next().or_else(|| {
                    named
                        .iter()
                        .find(|(n, _)| *n == c.name)
                        .map(|(_, v)| v.clone())
                });
                match given {
                    Some(v) => sc.iters.push((c.name.clone(), Some(v))),
                    None => {
                        sc.iters.push((c.name.clone(), Some(Value::Undef)));
                        pending.push(c.clone());
                    }
                }
                continue;
            }
            if causality == Some(ast::Causality::Output) {
                outputs.push(c.name.clone());
            }
            sc.iters.push((c.name.clone(), Some(Value::Undef)));
            pending.push(c.clone());
        }
        if let Some(name) = builtin {
            let args: Vec<Value> = sc.iters.iter().filter_map(|(_, v)| v.clone()).collect();
            let n_inputs = args.len() - pending.len();
            return Some(vec![crate::eval::builtin_value(&name, &args[..n_inputs])?]);
        }
        // Defaults of missing inputs, then the bindings (or sizes) of
        // outputs and protected variables, in declaration order (MLS 12.4.4).
        for c in &pending {
            let v = match &c.modifier.binding {
                Some(b) => {
                    let bsc = Scope {
                        inst: b.scope.clone(),
                        iters: sc.iters.clone(),
                    };
                    self.eval(b.expr, &bsc)?
                }
                None => {
                    if c.clause.prefix.causality == Some(ast::Causality::Input) {
                        return None;
                    }
                    self.unassigned(c, &sc)
                }
            };
            set_local(&mut sc, &c.name, v);
        }
        for (part, statements) in body {
            let mut psc = Scope {
                inst: part,
                iters: std::mem::take(&mut sc.iters),
            };
            let flow = self.exec(statements, &mut psc);
            sc.iters = psc.iters;
            match flow? {
                Flow::Return => break,
                Flow::Normal | Flow::Break => {}
            }
        }
        outputs
            .iter()
            .map(|o| sc.iter(o).cloned().flatten())
            .collect()
    }

    /// The value of a variable before its first assignment: an array of
    /// the declared size with undefined elements, or undefined.
    fn unassigned(&mut self, c: &crate::lookup::CompMember<'a>, sc: &Scope<'a>) -> Value {
        let mut dims = Vec::new();
        for s in c.subscripts() {
            let ast::Subscript::Expr(e) = s else {
                return Value::Undef;
            };
            let Some(n) = self
                .eval(e, sc)
                .and_then(|v| v.as_i64())
                .and_then(|n| usize::try_from(n).ok())
            else {
                return Value::Undef;
            };
            dims.push(n);
        }
        crate::eval::filled(&dims, &Value::Undef)
    }

    fn exec(&mut self, stmts: &'a [ast::Statement], sc: &mut Scope<'a>) -> Option<Flow> {
        for s in stmts {
            self.fn_steps += 1;
            if self.fn_steps > STEP_LIMIT {
                return None;
            }
            match &s.kind {
                ast::StatementKind::Assignment { target, value } => {
                    let v = self.eval(value, sc)?;
                    self.assign(target, v, sc)?;
                }
                ast::StatementKind::MultiAssignment {
                    targets,
                    function,
                    arguments,
                } => {
                    let class = self.function_class(function, sc)?;
                    let outs = self.eval_function(&class, arguments, sc)?;
                    for (t, v) in targets.iter().zip(outs) {
                        if let Some(t) = t {
                            let ast::ExprKind::Ref(r) = &t.kind else {
                                return None;
                            };
                            self.assign(r, v, sc)?;
                        }
                    }
                }
                ast::StatementKind::Call {
                    function,
                    arguments,
                } => {
                    let name = function.parts.last()?.name.name.as_str();
                    if function.parts.len() == 1 && name == "assert" {
                        let cond = self.eval(arguments.positional.first()?, sc)?;
                        if !cond.as_bool()? {
                            return None;
                        }
                        continue;
                    }
                    // A call for its effect: only a pure function without
                    // outputs could be skipped, and MSL has none worth it.
                    return None;
                }
                ast::StatementKind::Break => return Some(Flow::Break),
                ast::StatementKind::Return => return Some(Flow::Return),
                ast::StatementKind::If {
                    branches,
                    else_branch,
                } => {
                    let mut taken = None;
                    for b in branches {
                        if self.eval(&b.condition, sc)?.as_bool()? {
                            taken = Some(&b.body);
                            break;
                        }
                    }
                    let body = match taken {
                        Some(b) => Some(b.as_slice()),
                        None => else_branch.as_deref(),
                    };
                    if let Some(body) = body {
                        match self.exec(body, sc)? {
                            Flow::Normal => {}
                            other => return Some(other),
                        }
                    }
                }
                ast::StatementKind::For { indices, body } => {
                    match self.exec_for(indices, body, sc)? {
                        Flow::Return => return Some(Flow::Return),
                        Flow::Normal | Flow::Break => {}
                    }
                }
                ast::StatementKind::While { condition, body } => loop {
                    self.fn_steps += 1;
                    if self.fn_steps > STEP_LIMIT {
                        return None;
                    }
                    if !self.eval(condition, sc)?.as_bool()? {
                        break;
                    }
                    match self.exec(body, sc)? {
                        Flow::Normal => {}
                        Flow::Break => break,
                        Flow::Return => return Some(Flow::Return),
                    }
                },
                ast::StatementKind::When { .. } => return None,
            }
        }
        Some(Flow::Normal)
    }

    fn exec_for(
        &mut self,
        indices: &'a [ast::ForIndex],
        body: &'a [ast::Statement],
        sc: &mut Scope<'a>,
    ) -> Option<Flow> {
        let Some((first, rest)) = indices.split_first() else {
            return self.exec(body, sc);
        };
        let Value::Array(items) = self.eval(first.range.as_ref()?, sc)? else {
            return None;
        };
        for v in items {
            sc.iters.push((first.name.name.clone(), Some(v)));
            let flow = self.exec_for(rest, body, sc);
            sc.iters.pop();
            match flow? {
                Flow::Normal => {}
                Flow::Break => break,
                Flow::Return => return Some(Flow::Return),
            }
        }
        Some(Flow::Normal)
    }

    /// The function class a call statement names.
    fn function_class(&mut self, r: &'a ast::ComponentRef, sc: &Scope<'a>) -> Option<ClassRef<'a>> {
        let name = ast::Name {
            global: r.global,
            parts: r.parts.iter().map(|p| p.name.clone()).collect(),
            span: r.span,
        };
        self.lookup_class_name_quiet(&name, &sc.inst)
    }

    /// `target := v` for a local variable, its elements and record fields.
    fn assign(
        &mut self,
        target: &'a ast::ComponentRef,
        v: Value,
        sc: &mut Scope<'a>,
    ) -> Option<()> {
        let mut path: Vec<(Option<&str>, Vec<Sel>)> = Vec::new();
        for (i, p) in target.parts.iter().enumerate() {
            let sels = match &p.subscripts {
                Some(subs) => self.selections(subs, sc)?,
                None => Vec::new(),
            };
            let field = (i > 0).then_some(p.name.name.as_str());
            path.push((field, sels));
        }
        let name = &target.parts.first()?.name.name;
        let slot = sc
            .iters
            .iter_mut()
            .rev()
            .find(|(n, _)| n == name)?
            .1
            .as_mut()?;
        assign_path(slot, &path, v)
    }

    /// Evaluates subscripts to selections; `:` selects every element of
    /// its dimension.
    fn selections(&mut self, subs: &'a [ast::Subscript], sc: &Scope<'a>) -> Option<Vec<Sel>> {
        subs.iter()
            .map(|s| match s {
                ast::Subscript::Expr(e) => match self.eval(e, sc)? {
                    Value::Array(items) => Some(Sel::Many(
                        items
                            .iter()
                            .map(|i| usize::try_from(i.as_i64()?).ok())
                            .collect::<Option<_>>()?,
                    )),
                    other => Some(Sel::One(usize::try_from(other.as_i64()?).ok()?)),
                },
                ast::Subscript::Colon { .. } => Some(Sel::Many(Vec::new())),
            })
            .collect()
    }
}

fn set_local(sc: &mut Scope<'_>, name: &str, v: Value) {
    if let Some(slot) = sc.iters.iter_mut().rev().find(|(n, _)| n == name) {
        slot.1 = Some(v);
    }
}

/// Stores `v` at `path` inside `slot`: each step an optional record field,
/// then subscripts.
fn assign_path(slot: &mut Value, path: &[(Option<&str>, Vec<Sel>)], v: Value) -> Option<()> {
    let Some(((field, sels), rest)) = path.split_first() else {
        *slot = v;
        return Some(());
    };
    let target = match field {
        Some(f) => match slot {
            Value::Record(fields) => &mut fields.iter_mut().find(|(n, _)| n == f)?.1,
            _ => return None,
        },
        None => slot,
    };
    assign_sels(target, sels, rest, v)
}

fn assign_sels(
    slot: &mut Value,
    sels: &[Sel],
    rest: &[(Option<&str>, Vec<Sel>)],
    v: Value,
) -> Option<()> {
    let Some((sel, more)) = sels.split_first() else {
        return assign_path(slot, rest, v);
    };
    let Value::Array(items) = slot else {
        return None;
    };
    match sel {
        Sel::One(i) => {
            let item = items.get_mut(i.checked_sub(1)?)?;
            assign_sels(item, more, rest, v)
        }
        Sel::Many(idx) => {
            let idx: Vec<usize> = if idx.is_empty() {
                (1..=items.len()).collect()
            } else {
                idx.clone()
            };
            let Value::Array(vals) = v else {
                // A scalar assigned to a slice is a size error.
                return None;
            };
            if vals.len() != idx.len() {
                return None;
            }
            for (i, val) in idx.into_iter().zip(vals) {
                let item = items.get_mut(i.checked_sub(1)?)?;
                assign_sels(item, more, rest, val)?;
            }
            Some(())
        }
    }
}

/// Element selection for reading: `x[i, :]`, `x[{1, 3}]`.
fn select(v: &Value, sels: &[Sel]) -> Option<Value> {
    let Some((sel, more)) = sels.split_first() else {
        return Some(v.clone());
    };
    let Value::Array(items) = v else {
        return None;
    };
    match sel {
        Sel::One(i) => select(items.get(i.checked_sub(1)?)?, more),
        Sel::Many(idx) => {
            let all: Vec<usize>;
            let idx = if idx.is_empty() {
                all = (1..=items.len()).collect();
                &all
            } else {
                idx
            };
            Some(Value::Array(
                idx.iter()
                    .map(|&i| select(items.get(i.checked_sub(1)?)?, more))
                    .collect::<Option<_>>()?,
            ))
        }
    }
}

impl<'a> Ctx<'a> {
    /// `x[subs]` of a value, slices included.
    pub(crate) fn eval_select(
        &mut self,
        v: &Value,
        subs: &'a [ast::Subscript],
        sc: &Scope<'a>,
    ) -> Option<Value> {
        let sels = self.selections(subs, sc)?;
        select(v, &sels)
    }
}
