//! The DAE phase: flat model → hybrid DAE (MLS Appendix B).
//!
//! Input: a [`flat::Model`]. Output: a [`dae::Dae`] and diagnostics
//! (`ED…` errors, `WD…` warnings), from [`build_dae`].
//!
//! Steps, each in its own module:
//! - [`expand`]: scalarization (arrays, `for`, `if` with parameter
//!   conditions, inlined functions), parameter and start values.
//! - roles (here): `der(x)` makes `x` a state (MLS B.1); `discrete`,
//!   non-Real and `when`-assigned variables are discrete (MLS 4.5).
//! - [`structure`]: alias elimination (`a = b`, `a = -b`), matching
//!   (augmenting paths), BLT (Tarjan), single equations solved
//!   symbolically when linear in their unknown, structural index check, and
//!   the initialization plan (MLS 8.6).
//! - [`index`]: index reduction (Pantelides, dummy derivatives).
//!
//! Invariants:
//! - No IO and no panic on user input; every failure is a diagnostic with
//!   the span of the equation or variable involved.
//! - Depends only on `causa-base` and `causa-ir`.
//! - Index reduction ([`index`]: Pantelides with dummy derivatives) runs
//!   between roles and matching; a system that stays structurally
//!   singular is diagnosed (`ED003`) with the equations and unknowns
//!   involved.

mod algorithm;
mod clocked;
mod compile_fn;
mod eval;
mod expand;
mod extcall;
mod fnderiv;
mod index;
mod semilinear;
mod structure;
pub mod sym;
pub use extcall::TableFiles;
mod value;

use causa_base::{Diagnostic, codes};
use causa_ir::dae::{self, Role};
use causa_ir::flat::{self, Expr};
use std::collections::{HashMap, HashSet};

/// Options of [`build_dae`].
#[derive(Clone, Debug, Default)]
pub struct Config {
    /// Reads the table files of external table objects (none: tables must
    /// be given in the model).
    pub table_files: Option<TableFiles>,
    /// The start time of the run when it overrides the model's
    /// `experiment(StartTime = …)`: `time` in initial equations has this
    /// value (MLS 8.6), e.g. for `parameter Real t0(fixed = false)` with
    /// `initial equation t0 = time`.
    pub start_time: Option<f64>,
}

/// Builds the hybrid DAE of a flat model. Returns `None` when errors leave
/// no DAE to continue with.
pub fn build_dae(model: &flat::Model, config: &Config) -> (Option<dae::Dae>, Vec<Diagnostic>) {
    let start_time = config
        .start_time
        .or(experiment(model.annotation.as_deref()).start_time)
        .unwrap_or(0.0);
    let (prepared, clock_diagnostics) = clocked::prepare(model);
    let model = prepared.as_ref().map_or(model, |p| &p.model);
    let mut ex = expand::Expander::new(model);
    ex.ext = extcall::ExtState::new(model, config.table_files.clone());
    ex.diagnostics.extend(clock_diagnostics);
    let mut eqs = Vec::new();
    let mut whens = Vec::new();
    ex.equations(&model.equations, &mut eqs, &mut whens);
    let mut initial = Vec::new();
    let mut initial_whens = Vec::new();
    ex.equations(&model.initial_equations, &mut initial, &mut initial_whens);
    for alg in &model.algorithms {
        if let Err(d) = ex.algorithm(alg, &mut eqs, &mut whens) {
            ex.diagnostics.push(d);
        }
    }
    for alg in &model.initial_algorithms {
        if let Err(d) = ex.algorithm(alg, &mut initial, &mut initial_whens) {
            ex.diagnostics.push(d);
        }
    }
    // Parameters computed at initialization (`fixed = false`, MLS 8.6)
    // by an initial equation `p = f(known values)` get that value now;
    // `time` is the start time there.
    loop {
        let mut progress = false;
        initial.retain(|e| {
            if let Some(name) = sym::try_ref_name(&e.lhs)
                && ex.is_unknown_parameter(name)
                && let Ok(v) = ex.eval_at(&e.rhs, start_time)
            {
                ex.set_value(name, v);
                progress = true;
                return false;
            }
            true
        });
        if !progress {
            break;
        }
    }
    let init_params = initialization_parameters(&ex, &mut initial, &mut eqs, &mut whens);
    for w in &initial_whens {
        ex.diagnostics.push(Diagnostic::error(
            codes::ED001,
            "a when-equation in an initial equation section",
            w.span,
        ));
    }
    // Bindings of non-parameter variables are equations (MLS 4.4.3).
    let mut binding_eqs = Vec::new();
    for s in &ex.scalars {
        let computed = init_params.get(&s.name) == Some(&InitParam::Binding);
        if (s.flat.variability > flat::Variability::Parameter || computed)
            && let Some(b) = ex.element_binding(s)
        {
            match b {
                Ok(rhs) => binding_eqs.push(expand::ScalarEq {
                    lhs: sym::var(&s.name),
                    rhs,
                    span: s.flat.span,
                }),
                Err(m) => ex.diagnostics.push(Diagnostic::error(
                    codes::ED001,
                    format!(
                        "the binding of `{}` is not supported in simulation yet: {m}",
                        s.name
                    ),
                    s.flat.span,
                )),
            }
        }
    }
    binding_eqs.append(&mut eqs);
    let mut eqs = binding_eqs;
    // Clocked partitions (MLS 16) become `when`s on their clocks' ticks.
    let clock_vars = match &prepared {
        Some(p) => clocked::lower(&mut ex, &p.clocks, &mut eqs, &mut whens, model.span),
        None => Vec::new(),
    };

    let mut variables = Vec::new();
    for s in &ex.scalars {
        let role = match s.flat.variability {
            _ if init_params.get(&s.name) == Some(&InitParam::Discrete) => Role::Discrete,
            _ if init_params.contains_key(&s.name) => Role::Algebraic,
            flat::Variability::Constant => Role::Constant,
            flat::Variability::Parameter => Role::Parameter,
            flat::Variability::Discrete => Role::Discrete,
            flat::Variability::Continuous => {
                // A top-level input without a binding is known, set from
                // outside (MLS 4.4.2.2): not an unknown of the equations; it
                // keeps its value between events, like a discrete variable.
                let free_input =
                    s.flat.causality == flat::Causality::Input && s.flat.binding.is_none();
                if s.flat.ty != flat::Type::Real || s.when_assigned || free_input {
                    Role::Discrete
                } else {
                    Role::Algebraic
                }
            }
        };
        let start = ex.element_attribute(s, "start");
        let start_value = start.as_ref().and_then(|e| ex.eval(e).ok());
        let fixed = ex
            .element_attribute(s, "fixed")
            .and_then(|e| ex.eval(&e).ok())
            .map(|v| v != 0.0);
        let nominal = ex
            .element_attribute(s, "nominal")
            .and_then(|e| ex.eval(&e).ok());
        let state_select = ex
            .element_attribute(s, "stateSelect")
            .and_then(|e| ex.eval(&e).ok())
            .and_then(|v| {
                ["never", "avoid", "default", "prefer", "always"]
                    .get((v as usize).wrapping_sub(1))
                    .map(|s| (*s).to_owned())
            });
        let (binding, value) = if role <= Role::Constant && role >= Role::Parameter {
            let binding = ex.element_binding(s).and_then(Result::ok);
            (binding, ex.value(&s.name))
        } else {
            (None, None)
        };
        variables.push(dae::Variable {
            name: s.name.clone(),
            role,
            ty: s.flat.ty.clone(),
            causality: s.flat.causality,
            binding,
            value,
            start,
            start_value,
            fixed,
            nominal,
            state_select,
            description: s.flat.description.clone(),
            span: s.flat.span,
        });
    }
    variables.extend(clock_vars);
    // Auxiliary variables of inlined functions: algebraics with their
    // defining equations.
    let aux = std::mem::take(&mut *ex.aux.borrow_mut());
    for (name, value) in aux {
        eqs.push(expand::ScalarEq {
            lhs: sym::var(&name),
            rhs: value,
            span: model.span,
        });
        variables.push(dae::Variable::introduced(
            name,
            Role::Algebraic,
            Some("an intermediate value of an inlined function"),
            model.span,
        ));
    }
    // Those of `when` bodies: discrete variables their `when` assigns.
    for name in std::mem::take(&mut *ex.when_aux.borrow_mut()) {
        variables.push(dae::Variable::introduced(
            name,
            Role::Discrete,
            Some("an intermediate value of a function inlined in a when"),
            model.span,
        ));
    }
    let mut diagnostics = std::mem::take(&mut ex.diagnostics);
    let roles: HashMap<String, Role> = variables.iter().map(|v| (v.name.clone(), v.role)).collect();
    expand_der_of_expressions(&roles, &mut eqs, &mut initial, &mut whens, &mut diagnostics);
    // Discrete equations: the left (or right) side is a discrete variable.
    let mut continuous = Vec::new();
    let mut discrete_equations = Vec::new();
    let continuous_side = |x: &Expr| {
        let mut found = false;
        sym::walk(x, &mut |s| {
            found |= sym::try_der_name(s).is_some()
                || sym::try_ref_name(s).is_some_and(|n| roles.get(n) == Some(&Role::Algebraic));
        });
        found
    };
    for e in eqs {
        let side_discrete =
            |x: &Expr| sym::try_ref_name(x).is_some_and(|n| roles.get(n) == Some(&Role::Discrete));
        if side_discrete(&e.lhs) {
            discrete_equations.push(dae::Equation {
                lhs: e.lhs,
                rhs: e.rhs,
                span: e.span,
            });
        } else if side_discrete(&e.rhs) && !continuous_side(&e.lhs) {
            discrete_equations.push(dae::Equation {
                lhs: e.rhs,
                rhs: e.lhs,
                span: e.span,
            });
        } else {
            continuous.push(dae::Equation {
                lhs: e.lhs,
                rhs: e.rhs,
                span: e.span,
            });
        }
    }
    let whens: Vec<dae::When> = whens
        .into_iter()
        .map(|w| dae::When {
            branches: w.branches,
            span: w.span,
        })
        .collect();
    let initial_equations: Vec<dae::Equation> = initial
        .into_iter()
        .map(|e| dae::Equation {
            lhs: e.lhs,
            rhs: e.rhs,
            span: e.span,
        })
        .collect();
    if diagnostics.iter().any(Diagnostic::is_error) {
        return (None, diagnostics);
    }
    let functions = std::mem::take(&mut ex.compile.borrow_mut().functions);
    let mut dae = dae::Dae {
        name: model.name.clone(),
        variables,
        aliases: Vec::new(),
        equations: continuous,
        discrete_equations,
        whens,
        initial_equations,
        zero_crossings: Vec::new(),
        samples: Vec::new(),
        blocks: Vec::new(),
        initialization: dae::Initialization::default(),
        experiment: experiment(model.annotation.as_deref()),
        functions,
        assertions: std::mem::take(&mut ex.assertions),
        span: model.span,
    };
    check_parameters(&dae, &mut diagnostics);
    drop_zero_terms(&mut dae);
    let evaluated = evaluated_parameters(model, &dae);
    drop_evaluated_zero_terms(&mut dae, &evaluated);
    structure::eliminate_aliases(&mut dae);
    semilinear::chains(&mut dae);
    structure::assign_states(&mut dae, &mut diagnostics);
    index::reduce_index(&mut dae, &mut diagnostics);
    fnderiv::complete(&mut dae, &mut diagnostics);
    fixed_algebraics(&mut dae);
    structure::order(&mut dae, &mut diagnostics);
    structure::orient_discrete(&mut dae);
    structure::events(&mut dae, &mut diagnostics);
    initial_values(&mut dae, start_time);
    discrete_initial_values(&mut dae);
    structure::differentiate_initial(&mut dae, &mut diagnostics);
    fnderiv::complete(&mut dae, &mut diagnostics);
    structure::initialization(&mut dae, &mut diagnostics);
    if diagnostics.iter().any(Diagnostic::is_error) {
        return (None, diagnostics);
    }
    (Some(dae), diagnostics)
}

/// Products of a variable (or its derivative) and a calculated parameter or
/// a constant whose value is 0 are dropped from the continuous and initial
/// equations before the structural analysis: a SPICE MOSFET's
/// `ird * c1.m_drainResistance = D.v - Dinternal` with `RD = 0` is
/// `0 = D.v - Dinternal` (the inner node is the pin), and `ird` is left to
/// the node's current balance instead of
/// being solved from a division by zero. Parameters are structural here,
/// as for the `if`-equations their values select (MLS 8.3.4); a parameter
/// whose binding is a literal (or that has none) is set by the user and
/// keeps its terms, so a tuned value still enters the equations.
fn drop_zero_terms(dae: &mut dae::Dae) {
    let zero: HashSet<String> = dae
        .variables
        .iter()
        .filter(|v| {
            v.value == Some(0.0)
                && matches!(v.ty, flat::Type::Real | flat::Type::Integer)
                && (v.role == Role::Constant
                    || v.role == Role::Parameter
                        && v.binding.as_ref().is_some_and(|b| {
                            !matches!(b, Expr::Integer(_) | Expr::Real(_) | Expr::Bool(_))
                        }))
        })
        .map(|v| v.name.clone())
        .collect();
    if zero.is_empty() {
        return;
    }
    let unsigned = |x: &Expr| -> Expr {
        match x {
            Expr::Unary {
                op: causa_ir::ast::UnaryOp::Minus,
                operand,
            } => (**operand).clone(),
            x => x.clone(),
        }
    };
    let is_zero = |x: &Expr| sym::try_ref_name(&unsigned(x)).is_some_and(|n| zero.contains(n));
    let is_variable = |x: &Expr| {
        let x = unsigned(x);
        sym::try_der_name(&x).is_some() || sym::try_ref_name(&x).is_some_and(|n| !zero.contains(n))
    };
    // Only `p * v` and `v * p` (also negated) of a zero `p` and a variable
    // or derivative `v`: the coefficient that makes `v` incident. Other
    // uses of `p` stay (a joint's rotation `e[1]*e[2]*(1 - cos(phi))`
    // keeps its structure for index reduction).
    let fold = |e: &Expr| -> Option<Expr> {
        let mut found = false;
        let replaced = sym::map(e, &mut |s| match s {
            Expr::Binary {
                op: causa_ir::ast::BinaryOp::Mul,
                lhs,
                rhs,
            } if is_zero(lhs) && is_variable(rhs) || is_variable(lhs) && is_zero(rhs) => {
                found = true;
                Some(Expr::Integer(0))
            }
            _ => None,
        });
        found.then(|| sym::simplify(&replaced))
    };
    for e in dae
        .equations
        .iter_mut()
        .chain(dae.initial_equations.iter_mut())
    {
        if let Some(l) = fold(&e.lhs) {
            e.lhs = l;
        }
        if let Some(r) = fold(&e.rhs) {
            e.rhs = r;
        }
    }
}

/// The parameters whose values are fixed at translation (MLS 18.3): those
/// declared with `annotation(Evaluate = true)`, and — to a fixed point —
/// those bound by a `final` binding (MLS 7.2.6: it cannot be modified) that
/// reads only such parameters, constants and literals (a transistor's
/// `final Cjc = CapVal` of an example's `CapVal = 0` with `Evaluate`).
/// Constants are fixed by definition (MLS 4.5).
fn evaluated_parameters(model: &flat::Model, dae: &dae::Dae) -> HashSet<String> {
    let flat: HashMap<&str, &flat::Variable> = model
        .variables
        .iter()
        .map(|v| (v.name.as_str(), v))
        .collect();
    // A scalar `a[2]` of the flat array `a`.
    let declared = |name: &str| -> Option<&flat::Variable> {
        flat.get(name).copied().or_else(|| {
            name.strip_suffix(']')
                .and_then(|n| n.rfind('[').map(|k| &n[..k]))
                .and_then(|n| flat.get(n).copied())
        })
    };
    let mut evaluated: HashSet<String> = dae
        .variables
        .iter()
        .filter(|v| {
            v.role == Role::Constant
                || v.role == Role::Parameter && declared(&v.name).is_some_and(|f| f.evaluate)
        })
        .map(|v| v.name.clone())
        .collect();
    let candidates: Vec<&dae::Variable> = dae
        .variables
        .iter()
        .filter(|v| {
            v.role == Role::Parameter
                && v.value.is_some()
                && !evaluated.contains(&v.name)
                && declared(&v.name).is_some_and(|f| f.is_final)
        })
        .collect();
    loop {
        let mut progress = false;
        for v in &candidates {
            if evaluated.contains(&v.name) {
                continue;
            }
            let Some(b) = &v.binding else { continue };
            let mut fixed = true;
            sym::walk(b, &mut |s| match s {
                Expr::Ref(_) => {
                    fixed &= sym::try_ref_name(s).is_some_and(|n| evaluated.contains(n));
                }
                Expr::Call { builtin, .. } => fixed &= *builtin,
                _ => {}
            });
            if fixed {
                evaluated.insert(v.name.clone());
                progress = true;
            }
        }
        if !progress {
            return evaluated;
        }
    }
}

/// A parameter fixed at translation whose value is 0 (`evaluated`, MLS
/// 18.3) makes every product it is a factor of 0, whatever the other
/// factor: `Capcjc = smooth(1, Cjc*powlin(vbc/Phic, Mc))` with `Cjc = 0`
/// is `Capcjc = 0`. An algebraic variable an equation then sets to 0 is 0
/// too, and so are its products (`cbc = smooth(1, Capcjc)`, so
/// `cbc*der(vbc)` vanishes from the transistor's current): a charge term
/// that would otherwise make `vbc` a state of a system with no capacitance
/// (Electrical.Analog.Examples.HeatingNPN_NORGate, whose structure then
/// had a singular iteration matrix). Only products and `smooth`/`noEvent`
/// of 0 fold — never a quotient, so nothing becomes `0/0` — and a zero
/// variable's own equation stays (it is what determines it). Unlike
/// `drop_zero_terms`, the other factor may be any expression: the value
/// cannot change after translation, so the structure may use it.
fn drop_evaluated_zero_terms(dae: &mut dae::Dae, evaluated: &HashSet<String>) {
    let mut zero: HashSet<String> = dae
        .variables
        .iter()
        .filter(|v| {
            v.value == Some(0.0)
                && matches!(v.ty, flat::Type::Real | flat::Type::Integer)
                && evaluated.contains(&v.name)
        })
        .map(|v| v.name.clone())
        .collect();
    if zero.is_empty() {
        return;
    }
    let algebraic: HashSet<String> = dae
        .variables
        .iter()
        .filter(|v| v.role == Role::Algebraic)
        .map(|v| v.name.clone())
        .collect();
    loop {
        for e in dae
            .equations
            .iter_mut()
            .chain(dae.initial_equations.iter_mut())
        {
            for side in [&mut e.lhs, &mut e.rhs] {
                if let Some(folded) = fold_zero_products(side, &zero) {
                    *side = folded;
                }
            }
        }
        let mut progress = false;
        for e in &dae.equations {
            for (v, other) in [(&e.lhs, &e.rhs), (&e.rhs, &e.lhs)] {
                if let Some(n) = sym::try_ref_name(v)
                    && algebraic.contains(n)
                    && sym::is_num(other, 0.0)
                    && zero.insert(n.to_owned())
                {
                    progress = true;
                }
            }
        }
        if !progress {
            return;
        }
    }
}

/// `e` with every product that has a factor in `zero` (or a factor that
/// folds to 0) replaced by 0, and `smooth`/`noEvent` of 0 by 0; `None` if
/// nothing folded.
fn fold_zero_products(e: &Expr, zero: &HashSet<String>) -> Option<Expr> {
    fn is_zero(e: &Expr, zero: &HashSet<String>) -> bool {
        match e {
            Expr::Unary {
                op: causa_ir::ast::UnaryOp::Minus,
                operand,
            } => is_zero(operand, zero),
            Expr::Binary {
                op: causa_ir::ast::BinaryOp::Mul,
                lhs,
                rhs,
            } => is_zero(lhs, zero) || is_zero(rhs, zero),
            Expr::Binary {
                op: causa_ir::ast::BinaryOp::Add | causa_ir::ast::BinaryOp::Sub,
                lhs,
                rhs,
            } => is_zero(lhs, zero) && is_zero(rhs, zero),
            Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } if function == "smooth" && arguments.len() == 2 => is_zero(&arguments[1], zero),
            Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } if function == "noEvent" && arguments.len() == 1 => is_zero(&arguments[0], zero),
            e => sym::is_num(e, 0.0) || sym::try_ref_name(e).is_some_and(|n| zero.contains(n)),
        }
    }
    let mut found = false;
    let folded = sym::map(e, &mut |s| {
        let foldable = match s {
            Expr::Binary {
                op: causa_ir::ast::BinaryOp::Mul,
                ..
            } => true,
            Expr::Call {
                function,
                builtin: true,
                ..
            } => function == "smooth" || function == "noEvent",
            _ => false,
        };
        (foldable && !sym::is_num(s, 0.0) && is_zero(s, zero)).then(|| {
            found = true;
            Expr::Integer(0)
        })
    });
    found.then(|| sym::simplify(&folded))
}

/// `fixed = true` on a continuous-time variable that is not a state is
/// the initial equation `v = start` (MLS 8.6), e.g. a machine's
/// `wMechanical(fixed = true, start = w0)` where the state is the rotor's
/// `w`. After index reduction, which may make a variable a state (its
/// `fixed` is then a fixed start) and gives the states it demotes their
/// equation in `index.rs`.
fn fixed_algebraics(dae: &mut dae::Dae) {
    let given: HashSet<String> = dae
        .initial_equations
        .iter()
        .filter_map(|e| sym::try_ref_name(&e.lhs).map(str::to_owned))
        .collect();
    for v in &dae.variables {
        if v.role == Role::Algebraic
            && v.fixed == Some(true)
            && !given.contains(&v.name)
            && let Some(start) = &v.start
        {
            dae.initial_equations.push(dae::Equation {
                lhs: sym::var(&v.name),
                rhs: start.clone(),
                span: v.span,
            });
        }
    }
}

/// Initial equations `v = e` (or `e = v`) of a state or discrete variable
/// `v` whose `e` is known at the start — parameters, constants, `time` at
/// `start_time`, and the values set by earlier such equations, in order —
/// become `v`'s fixed start value (MLS 8.6: for a discrete variable also
/// `pre(v)`). E.g. `initial algorithm count := integer((time - t0)/T);
/// T_start := t0 + count*T;`.
fn initial_values(dae: &mut dae::Dae, start_time: f64) {
    let index: HashMap<String, usize> = dae
        .variables
        .iter()
        .enumerate()
        .map(|(i, v)| (v.name.clone(), i))
        .collect();
    let mut known: HashMap<String, f64> = HashMap::new();
    let mut pending: Vec<(usize, dae::Equation)> = std::mem::take(&mut dae.initial_equations)
        .into_iter()
        .enumerate()
        .collect();
    // The variables some initial equation may set: their `pre` is read
    // only once that equation has given it (the equations are taken in
    // passes until none is left that can be solved, so their order does
    // not matter).
    let targets: HashSet<String> = pending
        .iter()
        .flat_map(|(_, e)| [&e.lhs, &e.rhs])
        .filter_map(|side| sym::try_ref_name(side).or_else(|| try_pre_name(side)))
        .map(str::to_owned)
        .collect();
    let mut left = Vec::new();
    loop {
        let mut progress = false;
        for (k, e) in std::mem::take(&mut pending) {
            match solve_initial(dae, &index, &known, &targets, &e, start_time) {
                Some((i, value)) => {
                    let v = &mut dae.variables[i];
                    known.insert(v.name.clone(), value);
                    v.start_value = Some(value);
                    v.start = Some(Expr::Real(value));
                    v.fixed = Some(true);
                    progress = true;
                }
                None => left.push((k, e)),
            }
        }
        pending = std::mem::take(&mut left);
        if !progress {
            break;
        }
    }
    pending.sort_by_key(|(k, _)| *k);
    dae.initial_equations = pending.into_iter().map(|(_, e)| e).collect();
}

/// The discrete part of the initialization (MLS 8.6) where it is a chain
/// of equalities: discrete equations and initial equations between
/// discrete variables and their `pre` values (`localActive =
/// pre(newActive)`, `active = localActive`, `pre(newActive) =
/// pre(localActive)`) join their terms into classes; a class with a known
/// value (a fixed start, an initial equation `active = true` that
/// `initial_values` turned into one) gives it to every `pre(v)` in it, which
/// becomes `v`'s fixed start, and the initial equations between known terms
/// are dropped. A class with two different known values is left alone (the
/// initialization reports it).
fn discrete_initial_values(dae: &mut dae::Dae) {
    let index: HashMap<String, usize> = dae
        .variables
        .iter()
        .enumerate()
        .map(|(i, v)| (v.name.clone(), i))
        .collect();
    let n = dae.variables.len();
    let discrete: Vec<bool> = dae
        .variables
        .iter()
        .map(|v| v.role == Role::Discrete)
        .collect();
    // Term 2i: v_i at initialization; 2i + 1: pre(v_i).
    let term = |e: &Expr| -> Option<usize> {
        let (name, pre) = match sym::try_ref_name(e) {
            Some(n) => (n, 0),
            None => (try_pre_name(e)?, 1),
        };
        let &i = index.get(name)?;
        discrete[i].then_some(2 * i + pre)
    };
    let mut parent: Vec<usize> = (0..2 * n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut joined = false;
    for e in dae.discrete_equations.iter().chain(&dae.initial_equations) {
        if let (Some(a), Some(b)) = (term(&e.lhs), term(&e.rhs)) {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            parent[ra] = rb;
            joined = true;
        }
    }
    if !joined {
        return;
    }
    // Known values: a fixed start is the value of the variable at
    // initialization and of its `pre`.
    let mut value: HashMap<usize, Option<f64>> = HashMap::new();
    for (i, v) in dae.variables.iter().enumerate() {
        if v.role == Role::Discrete
            && v.fixed == Some(true)
            && let Some(x) = v.start_value
        {
            for t in [2 * i, 2 * i + 1] {
                let r = find(&mut parent, t);
                let slot = value.entry(r).or_insert(Some(x));
                if *slot != Some(x) {
                    *slot = None;
                }
            }
        }
    }
    let known = |parent: &mut Vec<usize>, t: usize| -> Option<f64> {
        let r = find(parent, t);
        value.get(&r).copied().flatten()
    };
    for i in 0..n {
        if dae.variables[i].role != Role::Discrete || dae.variables[i].fixed == Some(true) {
            continue;
        }
        if let Some(x) = known(&mut parent, 2 * i + 1) {
            let v = &mut dae.variables[i];
            v.start_value = Some(x);
            v.start = Some(Expr::Real(x));
            v.fixed = Some(true);
        }
    }
    let equations = std::mem::take(&mut dae.initial_equations);
    for e in equations {
        let settled = match (term(&e.lhs), term(&e.rhs)) {
            (Some(a), Some(b)) => {
                let (x, y) = (known(&mut parent, a), known(&mut parent, b));
                x.is_some() && x == y
            }
            _ => false,
        };
        if !settled {
            dae.initial_equations.push(e);
        }
    }
}

/// One initial equation `v = e` (or `pre(v) = e`, either side) solved for
/// a state or discrete `v` from known values: `(index of v, value)`.
fn solve_initial(
    dae: &dae::Dae,
    index: &HashMap<String, usize>,
    known: &HashMap<String, f64>,
    targets: &HashSet<String>,
    e: &dae::Equation,
    start_time: f64,
) -> Option<(usize, f64)> {
    {
        [(&e.lhs, &e.rhs), (&e.rhs, &e.lhs)]
            .into_iter()
            .find_map(|(a, b)| {
                let name = sym::try_ref_name(a).or_else(|| try_pre_name(a))?;
                let &i = index.get(name)?;
                let v = &dae.variables[i];
                let pre = sym::try_ref_name(a).is_none();
                if !matches!(v.role, Role::State | Role::Discrete)
                    || (pre && v.role != Role::Discrete)
                    || v.fixed == Some(true)
                    || known.contains_key(name)
                {
                    return None;
                }
                let variables = &dae.variables;
                // `pre(d)` of a discrete variable at initialization is the
                // value an earlier initial equation gave it, else its start
                // (MLS 8.6): `pre(newActive) = pre(localActive)`.
                let mut blocked = false;
                let b = &sym::map(b, &mut |s| {
                    let n = try_pre_name(s)?;
                    let v = &variables[*index.get(n)?];
                    if v.role != Role::Discrete {
                        return None;
                    }
                    let value = match known.get(n) {
                        Some(&x) => x,
                        None if targets.contains(n) && v.fixed != Some(true) => {
                            blocked = true;
                            0.0
                        }
                        None => v.start_value.unwrap_or(0.0),
                    };
                    Some(Expr::Real(value))
                });
                if blocked {
                    return None;
                }
                let value = sym::eval(b, &mut |n| {
                    if n == "time" {
                        return Some(start_time);
                    }
                    known.get(n).copied().or_else(|| {
                        let v = &variables[*index.get(n)?];
                        if v.role >= Role::Parameter {
                            v.value
                        } else {
                            None
                        }
                    })
                })
                .ok()
                .filter(|x| x.is_finite())?;
                Some((i, value))
            })
    }
}

/// `v` of `pre(v)`.
fn try_pre_name(e: &Expr) -> Option<&str> {
    match e {
        Expr::Call {
            function,
            arguments,
            ..
        } if function == "pre" && arguments.len() == 1 => sym::try_ref_name(&arguments[0]),
        _ => None,
    }
}

/// Every parameter or constant that an equation uses must have a value.
fn check_parameters(dae: &dae::Dae, diagnostics: &mut Vec<Diagnostic>) {
    let mut used = HashSet::new();
    dae.for_each_expr(&mut |e| {
        sym::walk(e, &mut |s| {
            if let Some(n) = sym::try_ref_name(s) {
                used.insert(n.to_owned());
            }
        })
    });
    let by_name: HashMap<&str, &dae::Variable> =
        dae.variables.iter().map(|v| (v.name.as_str(), v)).collect();
    for v in &dae.variables {
        if v.role >= Role::Parameter && v.value.is_none() && used.contains(&v.name) {
            let mut message = format!("the value of `{}` cannot be evaluated", v.name);
            let roots = unbound_roots(v, &by_name);
            if v.binding.is_none() {
                message.push_str(": it has neither a binding nor a start value (MLS 8.6)");
            } else if !roots.is_empty() {
                let verb = if roots.len() == 1 { "has" } else { "have" };
                message.push_str(&format!(
                    ": its binding needs {}, which {verb} neither a binding nor a value (MLS 8.6)",
                    roots
                        .iter()
                        .map(|r| format!("`{r}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            diagnostics.push(Diagnostic::error(codes::ED004, message, v.span));
        }
    }
}

/// The parameters without a value and without a binding that the binding
/// of `v` reads, directly or through other parameters without a value
/// (`c.C = C`, `C = k/(2*pi*f*R)` with `f` unbound: `f`).
fn unbound_roots(v: &dae::Variable, by_name: &HashMap<&str, &dae::Variable>) -> Vec<String> {
    let mut roots = Vec::new();
    let mut seen = HashSet::new();
    let mut stack: Vec<&dae::Variable> = vec![v];
    seen.insert(v.name.as_str());
    while let Some(p) = stack.pop() {
        let Some(b) = &p.binding else {
            if !std::ptr::eq(p, v) {
                roots.push(p.name.clone());
            }
            continue;
        };
        let mut refs = Vec::new();
        sym::walk(b, &mut |s| {
            if let Some(n) = sym::try_ref_name(s) {
                refs.push(n.to_owned());
            }
        });
        for n in refs {
            if let Some(q) = by_name.get(n.as_str())
                && q.role >= Role::Parameter
                && q.value.is_none()
                && seen.insert(q.name.as_str())
            {
                stack.push(q);
            }
        }
    }
    roots.sort();
    roots
}

/// How a parameter computed at initialization enters the DAE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum InitParam {
    /// A Real parameter with `fixed = false` (MLS 8.6) that no initial
    /// equation of known values gave a value: an unknown of the
    /// initialization, constant afterwards, so a state with `der(p) = 0`
    /// whose start is free (`fixed = false`).
    State,
    /// A Boolean, Integer or enumeration parameter with `fixed = false`
    /// and an explicit initial equation `p = e`: a discrete variable set
    /// by `when initial() then p = e; end when` in the initial event
    /// iteration (its value is known once the continuous initial values
    /// are), constant afterwards.
    Discrete,
    /// A Real parameter whose binding reads one of the above: an algebraic
    /// variable with its binding as an equation (constant in time).
    Binding,
}

/// The parameters computed at initialization that no initial equation
/// of known values determined (the loop before gave values to those):
/// moves them into the DAE as [`InitParam`] says, adding `der(p) = 0`
/// or the `when initial()` clause.
fn initialization_parameters(
    ex: &expand::Expander,
    initial: &mut Vec<expand::ScalarEq>,
    eqs: &mut Vec<expand::ScalarEq>,
    whens: &mut Vec<expand::WhenEq>,
) -> HashMap<String, InitParam> {
    let mut out = HashMap::new();
    // An Integer, Boolean or enumeration parameter bound to a call of a
    // function with effects (`id = initializeImpureRandom(seed)`, MLS
    // 12.3) is computed once, at the initial event.
    let impure: HashSet<String> = ex.impure_callables();
    if !impure.is_empty() {
        for s in &ex.scalars {
            if s.flat.variability != flat::Variability::Parameter
                || s.flat.ty == flat::Type::Real
                || s.flat.binding.is_none()
                || !ex.is_unknown_parameter(&s.name)
            {
                continue;
            }
            let Some(Ok(b)) = ex.element_binding(s) else {
                continue;
            };
            let mut calls = false;
            sym::walk(&b, &mut |x| {
                if let Expr::Call { function, .. } = x {
                    calls |= impure.contains(function);
                }
            });
            if calls {
                whens.push(expand::WhenEq {
                    branches: vec![dae::WhenBranch {
                        condition: sym::call("initial", Vec::new()),
                        actions: vec![dae::WhenAction::Assign {
                            target: s.name.clone(),
                            value: b,
                            span: s.flat.span,
                        }],
                        span: s.flat.span,
                    }],
                    span: s.flat.span,
                });
                out.insert(s.name.clone(), InitParam::Discrete);
            }
        }
    }
    // Cheap tests first: asking a parameter's value evaluates it (and
    // caches the answer), which only the candidates need.
    for s in &ex.scalars {
        if s.flat.variability != flat::Variability::Parameter
            || s.flat.binding.is_some()
            || !s.flat.attributes.iter().any(|(n, _)| n == "fixed")
        {
            continue;
        }
        let fixed = ex
            .element_attribute(s, "fixed")
            .and_then(|e| ex.eval(&e).ok());
        if fixed != Some(0.0) || !ex.is_unknown_parameter(&s.name) {
            continue;
        }
        if s.flat.ty == flat::Type::Real {
            eqs.push(expand::ScalarEq {
                lhs: sym::der(&s.name),
                rhs: Expr::Integer(0),
                span: s.flat.span,
            });
            out.insert(s.name.clone(), InitParam::State);
        } else if let Some(i) = initial
            .iter()
            .position(|e| sym::try_ref_name(&e.lhs) == Some(s.name.as_str()))
        {
            let e = initial.remove(i);
            whens.push(expand::WhenEq {
                branches: vec![dae::WhenBranch {
                    condition: sym::call("initial", Vec::new()),
                    actions: vec![dae::WhenAction::Assign {
                        target: s.name.clone(),
                        value: e.rhs,
                        span: e.span,
                    }],
                    span: e.span,
                }],
                span: e.span,
            });
            out.insert(s.name.clone(), InitParam::Discrete);
        }
    }
    if out.is_empty() {
        return out;
    }
    // Real parameters whose bindings read those (directly or through
    // each other) are known only after initialization too.
    let base = |n: &str| n.split('[').next().unwrap_or(n).to_owned();
    loop {
        let mut progress = false;
        let bases: HashSet<String> = out.keys().map(|n| base(n)).collect();
        for s in &ex.scalars {
            if s.flat.variability != flat::Variability::Parameter
                || s.flat.ty != flat::Type::Real
                || out.contains_key(&s.name)
            {
                continue;
            }
            // Only bindings that name one of them (before expansion).
            let Some(flat_binding) = &s.flat.binding else {
                continue;
            };
            let mut names = false;
            sym::walk(flat_binding, &mut |x| {
                if let Expr::Ref(r) = x {
                    let dotted: Vec<&str> = r.parts.iter().map(|p| p.name.as_str()).collect();
                    names |= bases.contains(&dotted.join("."));
                }
            });
            if !names || !ex.is_unknown_parameter(&s.name) {
                continue;
            }
            let Some(Ok(b)) = ex.element_binding(s) else {
                continue;
            };
            let mut reads = false;
            sym::walk(&b, &mut |x| {
                reads |= sym::try_ref_name(x).is_some_and(|n| out.contains_key(n));
            });
            if reads {
                out.insert(s.name.clone(), InitParam::Binding);
                progress = true;
            }
        }
        if !progress {
            break;
        }
    }
    out
}

/// Reads `experiment(StartTime = …, StopTime = …, Interval = …, Tolerance = …)`
/// from the printed annotation.
fn experiment(annotation: Option<&str>) -> dae::Experiment {
    let mut e = dae::Experiment::default();
    let Some(text) = annotation else {
        return e;
    };
    let Some(at) = text.find("experiment(") else {
        return e;
    };
    let body = &text[at + "experiment(".len()..];
    let value = |key: &str| -> Option<f64> {
        let mut from = 0;
        while let Some(i) = body[from..].find(key) {
            let i = from + i;
            from = i + key.len();
            let before = body[..i].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let rest = body[i + key.len()..].trim_start();
            let Some(rest) = rest.strip_prefix('=') else {
                continue;
            };
            let rest = rest.trim_start();
            let end = rest
                .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
                .unwrap_or(rest.len());
            return rest[..end].parse().ok();
        }
        None
    };
    e.start_time = value("StartTime");
    e.stop_time = value("StopTime");
    e.interval = value("Interval");
    e.tolerance = value("Tolerance");
    e
}

/// `der(expr)` of an expression (MLS 3.7.4) is its time derivative: the
/// chain rule (`index::time_derivative`) turns it into `der` of the
/// continuous-time variables it reads; parameters, constants and discrete
/// variables are constant between events. The roles are known here, so a
/// `when`-assigned variable counts as discrete wherever its `when` is.
fn expand_der_of_expressions(
    roles: &HashMap<String, Role>,
    eqs: &mut [expand::ScalarEq],
    initial: &mut [expand::ScalarEq],
    whens: &mut [expand::WhenEq],
    diagnostics: &mut Vec<Diagnostic>,
) {
    let continuous = |n: &str| {
        roles
            .get(n)
            .is_none_or(|r| matches!(r, Role::State | Role::Algebraic))
    };
    let expand = |e: &mut Expr, span: causa_base::Span, diagnostics: &mut Vec<Diagnostic>| {
        let mut failed = None;
        let out = sym::map(e, &mut |x| match x {
            Expr::Call {
                function,
                builtin: true,
                arguments,
                ..
            } if function == "der"
                && arguments.len() == 1
                && sym::try_ref_name(&arguments[0]).is_none()
                && sym::try_der_name(&arguments[0]).is_none() =>
            {
                match index::time_derivative(&arguments[0], &continuous) {
                    Ok(d) => Some(sym::simplify(&d)),
                    Err(m) => {
                        failed.get_or_insert(format!(
                            "`der` of the expression `{}` ({m})",
                            arguments[0]
                        ));
                        Some(x.clone())
                    }
                }
            }
            _ => None,
        });
        match failed {
            Some(m) => diagnostics.push(Diagnostic::error(
                codes::ED001,
                format!("{m} is not supported in simulation yet"),
                span,
            )),
            None => *e = out,
        }
    };
    for eq in eqs.iter_mut().chain(initial.iter_mut()) {
        expand(&mut eq.lhs, eq.span, diagnostics);
        expand(&mut eq.rhs, eq.span, diagnostics);
    }
    for w in whens {
        for b in &mut w.branches {
            for a in &mut b.actions {
                match a {
                    dae::WhenAction::Assign { value, span, .. }
                    | dae::WhenAction::Reinit { value, span, .. } => {
                        expand(value, *span, diagnostics)
                    }
                    dae::WhenAction::Assert {
                        condition, span, ..
                    } => expand(condition, *span, diagnostics),
                    dae::WhenAction::Terminate { .. } => {}
                }
            }
        }
    }
}
