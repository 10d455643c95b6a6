//! The hybrid DAE (MLS Appendix B): scalar variables by role and scalar
//! equations by category, with the structural analysis that the solver
//! lowering needs (the causal order of the continuous equations as BLT
//! blocks) and the initialization plan.
//!
//! Input: produced by `causa_dae::build_dae` from a [`crate::flat::Model`].
//! Output: read by the Solver IR lowering (`causa_solve::lower`), code
//! generators and the editor.
//!
//! Expressions are [`flat::Expr`] trees over scalar names: every variable
//! reference is one [`flat::RefPart`] whose name is the whole scalar name
//! (`a.b[2].c`, subscripts folded in) and has no subscripts. `der(x)` is the
//! builtin call `der` of a state; `pre(v)` of a discrete variable.
//!
//! Invariants:
//! - Plain data; the only logic is read-only traversal and printing.
//! - Every variable and equation keeps the span of the flat node it came
//!   from (for an alias, the equation that made it one).
//! - The continuous equations and the unknowns (algebraic variables and the
//!   derivatives of the states) are equally many, and [`Dae::blocks`]
//!   covers each of them once, in an order where a block only uses unknowns
//!   of earlier blocks (Tarjan's BLT, MLS B.1 "sorted").
//! - `Display` is deterministic, for snapshots.

use crate::flat::{self, Expr};
use causa_base::Span;
use serde::{Deserialize, Serialize};
use std::fmt::{self, Write};

/// A model as a hybrid DAE (MLS Appendix B).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Dae {
    pub name: String,
    /// Every scalar variable except the aliases, states first, then
    /// algebraics, discretes, parameters and constants (each in flat order).
    pub variables: Vec<Variable>,
    /// Variables removed by alias elimination (`a = b`, `a = -b`).
    pub aliases: Vec<Alias>,
    /// Continuous equations `lhs = rhs` (MLS B.1 c).
    pub equations: Vec<Equation>,
    /// Equations of discrete-time variables outside `when` (MLS B.1 b),
    /// e.g. `b = x > 0` for a Boolean `b`; the left side is the variable.
    pub discrete_equations: Vec<Equation>,
    /// `when` equations with their `elsewhen` branches (MLS 8.3.5).
    pub whens: Vec<When>,
    /// Initial equations (MLS 8.6), scalar.
    pub initial_equations: Vec<Equation>,
    /// Relations that generate events (MLS 8.5), each once: the zero
    /// crossing of `a op b` is `a - b`.
    pub zero_crossings: Vec<ZeroCrossing>,
    /// `sample(start, interval)` schedules (MLS 16.5.2 / 3.7.5).
    pub samples: Vec<Sample>,
    /// The continuous equations in causal order (BLT).
    pub blocks: Vec<Block>,
    /// The initialization plan (MLS 8.6).
    pub initialization: Initialization,
    /// The `experiment` annotation (StartTime, StopTime, Interval, Tolerance).
    pub experiment: Experiment,
    /// Functions kept as calls because their control flow is known only
    /// during simulation; expressions call their outputs by
    /// [`crate::solve::Function::callable`] names.
    pub functions: Vec<crate::solve::Function>,
    /// `assert(…)` equations whose condition is known only during
    /// simulation (MLS 8.3.7), checked at every accepted step and event.
    pub assertions: Vec<Assertion>,
    pub span: Span,
}

/// A run-time `assert(condition, message, level)` of an equation section
/// (MLS 8.3.7); the condition includes the guards of enclosing `if`
/// branches (`not guard or condition`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Assertion {
    pub condition: Expr,
    /// The message with its run-time parts as `{expression}`.
    pub message: String,
    pub level: AssertionLevel,
    pub span: Span,
}

/// `AssertionLevel` (MLS 8.3.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AssertionLevel {
    /// The run fails where the condition becomes false.
    Error,
    /// A warning once, and the run goes on.
    Warning,
}

/// The role of a scalar variable (MLS B.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub enum Role {
    /// Appears differentiated: `der(x)` is an unknown, `x` is known.
    State,
    /// A continuous-time unknown that does not appear differentiated.
    Algebraic,
    /// A discrete-time variable (Real, Integer, Boolean, enumeration):
    /// changes only at events.
    Discrete,
    Parameter,
    Constant,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::State => "state",
            Role::Algebraic => "algebraic",
            Role::Discrete => "discrete",
            Role::Parameter => "parameter",
            Role::Constant => "constant",
        }
    }
}

/// One scalar variable.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Variable {
    /// The scalar name (`inertia1.w`, `a[2].b`).
    pub name: String,
    pub role: Role,
    /// `Real`, `Integer`, `Boolean`, an enumeration, …
    pub ty: flat::Type,
    /// Top-level `input`/`output` (MLS 4.4.2.2).
    pub causality: flat::Causality,
    /// Parameters and constants: the binding expression.
    pub binding: Option<Expr>,
    /// Parameters and constants: the evaluated value (Booleans `0`/`1`,
    /// enumerations their 1-based index).
    pub value: Option<f64>,
    /// The `start` attribute, and its value where it could be evaluated.
    pub start: Option<Expr>,
    pub start_value: Option<f64>,
    /// The `fixed` attribute where given (MLS 4.9.4 default: `true` for
    /// parameters and constants, `false` otherwise).
    pub fixed: Option<bool>,
    pub nominal: Option<f64>,
    /// `stateSelect` literal (`never`, `avoid`, `default`, `prefer`, `always`).
    pub state_select: Option<String>,
    pub description: Option<String>,
    pub span: Span,
}

impl Variable {
    /// A Real variable the compiler introduces, without a binding, start
    /// value or other attributes: an auxiliary value of inlining, a
    /// derivative of index reduction.
    pub fn introduced(name: String, role: Role, description: Option<&str>, span: Span) -> Variable {
        Variable {
            name,
            role,
            ty: flat::Type::Real,
            causality: flat::Causality::None,
            binding: None,
            value: None,
            start: None,
            start_value: None,
            fixed: None,
            nominal: None,
            state_select: None,
            description: description.map(str::to_owned),
            span,
        }
    }
}

/// Whether a variable's name marks a time derivative among the unknowns:
/// a dummy derivative of index reduction, which the DAE names `der(x)`
/// (`der(der(x))` at order 2), or that name read back from the Base
/// Modelica text Causa emits (the `base-modelica` and `dae-modelica`
/// targets), where every name is a quoted identifier and the dummy
/// derivative is the variable `'der(x)'` (MLS 2.3.1: the quotes are part
/// of the identifier). The tearing keeps such an unknown a tearing
/// variable and the integrator leaves it out of its local error test;
/// both must treat the emitted model as they treat the original, or its
/// re-analysis integrates another system (issue #7: SMEE_Generator's
/// zero-sequence voltage 0.45 V instead of 1e-18 V).
pub fn is_derivative_name(name: &str) -> bool {
    name.starts_with("der(") || name.starts_with("'der(") && name.ends_with(")'")
}

/// `name = sign * target`, removed from the unknowns.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Alias {
    pub name: String,
    pub target: String,
    pub negated: bool,
    /// The equation that made the alias.
    pub span: Span,
}

/// A scalar equation `lhs = rhs`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Equation {
    pub lhs: Expr,
    pub rhs: Expr,
    pub span: Span,
}

/// One `when` equation with its `elsewhen` branches, in priority order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct When {
    pub branches: Vec<WhenBranch>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WhenBranch {
    pub condition: Expr,
    pub actions: Vec<WhenAction>,
    pub span: Span,
}

/// What a `when` branch does when its condition becomes true.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum WhenAction {
    /// `v = e` for a discrete variable `v` (MLS 8.3.5).
    Assign {
        target: String,
        value: Expr,
        span: Span,
    },
    /// `reinit(x, e)` of a state (MLS 8.3.6).
    Reinit {
        state: String,
        value: Expr,
        span: Span,
    },
    /// `terminate("...")` (MLS 8.3.8).
    Terminate { message: String, span: Span },
    /// `assert(condition, "...", level)` inside a `when` (MLS 8.3.7).
    Assert {
        condition: Expr,
        message: String,
        level: AssertionLevel,
        span: Span,
    },
}

/// An event-generating relation `a op b` (MLS 8.5).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ZeroCrossing {
    /// The relation as written (after alias substitution).
    pub relation: Expr,
    pub span: Span,
}

/// A `sample(start, interval)` call.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// The call as written, to find it again in conditions.
    pub call: Expr,
    pub start: f64,
    pub interval: f64,
    pub span: Span,
}

/// One block of the BLT decomposition of the continuous equations.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Block {
    /// Equation `equation` solved for `unknown` (a variable name, or
    /// `der(x)` for a state derivative): `unknown = solution`.
    Solved {
        unknown: String,
        equation: usize,
        solution: Expr,
    },
    /// Equations solved together (an algebraic loop, or one equation that
    /// is not linear in its unknown), left implicit for the residual form.
    Implicit {
        unknowns: Vec<String>,
        equations: Vec<usize>,
        /// Tearing: unknowns of the block computed in this order from the
        /// others (the tearing variables) by one of its equations each
        /// (`unknown = solution`); the block's other equations are the
        /// residuals for the tearing variables. Empty: all unknowns are
        /// iterated. Consumers that solve the whole block may ignore it.
        torn: Vec<Torn>,
    },
}

/// An unknown of an implicit block solved explicitly inside it (tearing).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Torn {
    pub unknown: String,
    pub equation: usize,
    pub solution: Expr,
}

/// How the initial state is determined (MLS 8.6).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Initialization {
    /// States whose `start` is an initial condition (`fixed = true`).
    pub fixed_states: Vec<String>,
    /// States left free by the initial equations and `fixed`, that start
    /// at their `start` value (the initialization was under-determined).
    pub defaulted_states: Vec<String>,
    /// The initial equations that give a discrete variable its value at
    /// the initialization (MLS 8.6: `v = e` or `pre(v) = e` of a discrete
    /// `v` that is not fixed, each variable by its first such equation),
    /// in the order of `initial_equations`. The other initial equations
    /// belong to the continuous initialization system.
    pub discrete_equations: Vec<InitialDiscrete>,
    /// The BLT blocks of the initialization system (its matching ordered
    /// by Tarjan's algorithm, dependencies first): the equations of each
    /// and the unknowns they are solved for together (free states,
    /// `der(x)`, algebraics).
    pub blocks: Vec<InitBlock>,
    /// Initial equations that the matching left over (the initialization
    /// is over-determined, MLS 8.6), taken out of `initial_equations`. A
    /// redundant equation consistent with the others holds at their
    /// solution; index reduction makes such sets (an initial equation on a
    /// state beside one on the derivative its constraint fixes, as in the
    /// MSL's `ModelicaTestOverdetermined`). The simulator checks each after
    /// the initialization and fails there when one does not hold.
    pub redundant_equations: Vec<Equation>,
}

/// One block of the initialization system's BLT.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct InitBlock {
    pub equations: Vec<InitEquation>,
    pub unknowns: Vec<String>,
}

/// An equation of the initialization system.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum InitEquation {
    /// `equations[k]`.
    Model(usize),
    /// `initial_equations[k]`.
    Initial(usize),
}

/// An initial equation that sets a discrete variable (MLS 8.6), decided by
/// causa-dae for every consumer (causa-solve, causa-codegen).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InitialDiscrete {
    /// Its index in `initial_equations`.
    pub equation: usize,
    /// The discrete variable (its `pre` value too: no when-equation is
    /// active before the initial event).
    pub variable: String,
    /// The variable (or `pre(variable)`) is the equation's right side, so
    /// the value is its left side.
    pub value_on_left: bool,
}

/// The `experiment` annotation (values as written, in seconds).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Experiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub interval: Option<f64>,
    pub tolerance: Option<f64>,
}

impl Dae {
    /// Calls `f` on every top-level expression of the equations (also the
    /// discrete and initial ones), the run-time assertions, and the `when`
    /// conditions and actions.
    pub fn for_each_expr(&self, f: &mut dyn FnMut(&Expr)) {
        for e in self
            .equations
            .iter()
            .chain(&self.discrete_equations)
            .chain(&self.initial_equations)
        {
            f(&e.lhs);
            f(&e.rhs);
        }
        for a in &self.assertions {
            f(&a.condition);
        }
        for w in &self.whens {
            for b in &w.branches {
                f(&b.condition);
                for a in &b.actions {
                    match a {
                        WhenAction::Assign { value, .. } | WhenAction::Reinit { value, .. } => {
                            f(value)
                        }
                        WhenAction::Assert { condition, .. } => f(condition),
                        WhenAction::Terminate { .. } => {}
                    }
                }
            }
        }
    }

    pub fn try_variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    pub fn count(&self, role: Role) -> usize {
        self.variables.iter().filter(|v| v.role == role).count()
    }

    /// The explicitly solved algebraics (`Block::Solved` whose unknown
    /// `is_algebraic`) whose solution reads a discrete (`is_discrete`) or
    /// another of them: the ones an event update computes in place, so that
    /// a piece reading `y = f(r)` sees `r`'s new value (MLS 8.6: at an
    /// event all equations hold at once). By name, with the solution.
    pub fn discrete_dependent(
        &self,
        is_algebraic: &dyn Fn(&str) -> bool,
        is_discrete: &dyn Fn(&str) -> bool,
    ) -> std::collections::HashMap<String, &Expr> {
        let mut dep: std::collections::HashMap<String, &Expr> = Default::default();
        for b in &self.blocks {
            if let Block::Solved {
                unknown, solution, ..
            } = b
                && is_algebraic(unknown)
            {
                let mut reads_discrete = false;
                walk_expr(solution, &mut |e| {
                    if let Some(n) = plain_name(e) {
                        reads_discrete |= is_discrete(n) || dep.contains_key(n);
                    }
                });
                if reads_discrete {
                    dep.insert(unknown.clone(), solution);
                }
            }
        }
        dep
    }

    /// The order in which an event update evaluates the discrete equations
    /// and the when-equations: each after the pieces that define what it
    /// reads outside `pre` (a variable a when-equation assigns, one a
    /// discrete equation defines, also through the algebraics the update
    /// computes in place, `inlined`: [`Dae::discrete_dependent`]), since
    /// they all hold at the same event instant and are solved together by
    /// data flow (MLS 8.4, 8.6, Appendix B: the discrete equations are
    /// sorted like the continuous ones). Otherwise, and inside a dependency
    /// cycle, the source order is kept (the discrete equations, already
    /// sorted among themselves, then the when-equations). causa-solve's
    /// event update and the code generators' (context 1.14
    /// `update_order`) both take it from here.
    pub fn update_order(
        &self,
        inlined: &std::collections::HashMap<String, &Expr>,
    ) -> Vec<UpdatePiece> {
        use std::collections::{HashMap, HashSet};
        let reads = |e: &Expr, out: &mut HashSet<String>| reads_outside_pre(e, inlined, out);
        let eqs = &self.discrete_equations;
        let mut units: Vec<UpdatePiece> = (0..eqs.len()).map(UpdatePiece::Equation).collect();
        units.extend((0..self.whens.len()).map(UpdatePiece::When));
        let n = units.len();
        let mut assigned: HashMap<&str, Vec<usize>> = HashMap::new();
        let mut read: Vec<HashSet<String>> = vec![HashSet::new(); n];
        for (u, unit) in units.iter().enumerate() {
            match *unit {
                UpdatePiece::Equation(i) => {
                    if let Some(name) = plain_name(&eqs[i].lhs) {
                        assigned.entry(name).or_default().push(u);
                    }
                    reads(&eqs[i].rhs, &mut read[u]);
                }
                UpdatePiece::When(w) => {
                    for b in &self.whens[w].branches {
                        reads(&b.condition, &mut read[u]);
                        for a in &b.actions {
                            match a {
                                WhenAction::Assign { target, value, .. } => {
                                    assigned.entry(target.as_str()).or_default().push(u);
                                    reads(value, &mut read[u]);
                                }
                                WhenAction::Reinit { value, .. } => reads(value, &mut read[u]),
                                WhenAction::Assert { condition, .. } => {
                                    reads(condition, &mut read[u])
                                }
                                WhenAction::Terminate { .. } => {}
                            }
                        }
                    }
                }
            }
        }
        // before[u]: the pieces that must come before `u`.
        let mut before: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (u, r) in read.iter().enumerate() {
            for name in r {
                if let Some(ws) = assigned.get(name.as_str()) {
                    before[u].extend(ws.iter().copied().filter(|&j| j != u));
                }
            }
            before[u].sort_unstable();
            before[u].dedup();
        }
        // Depth-first, in source order: each piece after what it reads.
        let mut state = vec![0u8; n]; // 0 new, 1 on the stack, 2 placed
        let mut order = Vec::with_capacity(n);
        fn visit(i: usize, before: &[Vec<usize>], state: &mut [u8], order: &mut Vec<usize>) {
            if state[i] != 0 {
                return; // placed, or a cycle: keep the source order
            }
            state[i] = 1;
            for &j in &before[i] {
                visit(j, before, state, order);
            }
            state[i] = 2;
            order.push(i);
        }
        for i in 0..n {
            visit(i, &before, &mut state, &mut order);
        }
        order.into_iter().map(|u| units[u]).collect()
    }
}

/// One piece of an event update ([`Dae::update_order`]): a discrete
/// equation or a when-equation, by index into `discrete_equations` and
/// `whens`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpdatePiece {
    Equation(usize),
    When(usize),
}

/// A reference to a whole scalar variable: its name.
fn plain_name(e: &Expr) -> Option<&str> {
    match e {
        Expr::Ref(r) if r.parts.len() == 1 && r.parts[0].subscripts.is_empty() => {
            Some(&r.parts[0].name)
        }
        _ => None,
    }
}

fn walk_expr(e: &Expr, f: &mut dyn FnMut(&Expr)) {
    f(e);
    match e {
        Expr::Call { arguments, .. } => arguments.iter().for_each(|a| walk_expr(a, f)),
        Expr::Unary { operand, .. } => walk_expr(operand, f),
        Expr::Binary { lhs, rhs, .. } => {
            walk_expr(lhs, f);
            walk_expr(rhs, f);
        }
        Expr::If {
            branches,
            else_value,
        } => {
            for (c, v) in branches {
                walk_expr(c, f);
                walk_expr(v, f);
            }
            walk_expr(else_value, f);
        }
        _ => {}
    }
}

/// Adds to `out` the variables `e` reads outside `pre(…)`, also through
/// the algebraics computed in place (`inlined`, recursively).
fn reads_outside_pre(
    e: &Expr,
    inlined: &std::collections::HashMap<String, &Expr>,
    out: &mut std::collections::HashSet<String>,
) {
    match e {
        Expr::Call { function, .. } if function == "pre" => {}
        Expr::Ref(_) => {
            if let Some(n) = plain_name(e)
                && out.insert(n.to_owned())
                && let Some(solution) = inlined.get(n)
            {
                reads_outside_pre(solution, inlined, out);
            }
        }
        Expr::Call { arguments, .. } => arguments
            .iter()
            .for_each(|a| reads_outside_pre(a, inlined, out)),
        Expr::Unary { operand, .. } => reads_outside_pre(operand, inlined, out),
        Expr::Binary { lhs, rhs, .. } => {
            reads_outside_pre(lhs, inlined, out);
            reads_outside_pre(rhs, inlined, out);
        }
        Expr::If {
            branches,
            else_value,
        } => {
            for (c, v) in branches {
                reads_outside_pre(c, inlined, out);
                reads_outside_pre(v, inlined, out);
            }
            reads_outside_pre(else_value, inlined, out);
        }
        _ => {}
    }
}

// ── Printing ────────────────────────────────────────────────────────────

fn opt_f64(out: &mut String, key: &str, v: Option<f64>) {
    if let Some(v) = v {
        let _ = write!(out, " {key}={v:?}");
    }
}

impl fmt::Display for Dae {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut out = String::new();
        let _ = writeln!(out, "dae {}", flat::quote(&self.name));
        for v in &self.variables {
            let _ = write!(out, "  {} {} {}", v.role.name(), v.ty, flat::quote(&v.name));
            match v.causality {
                flat::Causality::Input => out.push_str(" input"),
                flat::Causality::Output => out.push_str(" output"),
                flat::Causality::None => {}
            }
            if let Some(b) = &v.binding {
                let _ = write!(out, " = {b}");
            }
            opt_f64(&mut out, "value", v.value);
            if let Some(s) = &v.start {
                let _ = write!(out, " start={s}");
            }
            if let Some(fixed) = v.fixed {
                let _ = write!(out, " fixed={fixed}");
            }
            opt_f64(&mut out, "nominal", v.nominal);
            if let Some(s) = &v.state_select {
                let _ = write!(out, " stateSelect={s}");
            }
            out.push('\n');
        }
        for a in &self.aliases {
            let sign = if a.negated { "-" } else { "" };
            let _ = writeln!(
                out,
                "  alias {} = {sign}{}",
                flat::quote(&a.name),
                flat::quote(&a.target)
            );
        }
        let eqs = |out: &mut String, title: &str, eqs: &[Equation]| {
            if !eqs.is_empty() {
                let _ = writeln!(out, "{title}");
                for (i, e) in eqs.iter().enumerate() {
                    let _ = writeln!(out, "  [{i}] {} = {}", e.lhs, e.rhs);
                }
            }
        };
        eqs(&mut out, "equations", &self.equations);
        eqs(&mut out, "discrete equations", &self.discrete_equations);
        eqs(&mut out, "initial equations", &self.initial_equations);
        for w in &self.whens {
            for (i, b) in w.branches.iter().enumerate() {
                let kw = if i == 0 { "when" } else { "elsewhen" };
                let _ = writeln!(out, "{kw} {}", b.condition);
                for a in &b.actions {
                    match a {
                        WhenAction::Assign { target, value, .. } => {
                            let _ = writeln!(out, "  {} := {value}", flat::quote(target));
                        }
                        WhenAction::Reinit { state, value, .. } => {
                            let _ = writeln!(out, "  reinit({}, {value})", flat::quote(state));
                        }
                        WhenAction::Terminate { message, .. } => {
                            let _ = writeln!(out, "  terminate(\"{message}\")");
                        }
                        WhenAction::Assert {
                            condition, message, ..
                        } => {
                            let _ = writeln!(out, "  assert({condition}, \"{message}\")");
                        }
                    }
                }
            }
        }
        for a in &self.assertions {
            let level = match a.level {
                AssertionLevel::Error => "",
                AssertionLevel::Warning => ", AssertionLevel.warning",
            };
            let _ = writeln!(out, "assert({}, \"{}\"{level})", a.condition, a.message);
        }
        for (i, z) in self.zero_crossings.iter().enumerate() {
            let _ = writeln!(out, "zero crossing z{i}: {}", z.relation);
        }
        for s in &self.samples {
            let _ = writeln!(out, "sample start={:?} interval={:?}", s.start, s.interval);
        }
        if !self.blocks.is_empty() {
            let _ = writeln!(out, "blocks");
        }
        for (i, b) in self.blocks.iter().enumerate() {
            match b {
                Block::Solved {
                    unknown,
                    equation,
                    solution,
                } => {
                    let _ = writeln!(out, "  {i}: [{equation}] {unknown} := {solution}");
                }
                Block::Implicit {
                    unknowns,
                    equations,
                    torn,
                } => {
                    let _ = writeln!(
                        out,
                        "  {i}: implicit {:?} in {}",
                        equations,
                        unknowns.join(", ")
                    );
                    for t in torn {
                        let _ = writeln!(
                            out,
                            "     torn [{}] {} := {}",
                            t.equation, t.unknown, t.solution
                        );
                    }
                }
            }
        }
        let init = &self.initialization;
        if !init.fixed_states.is_empty() || !init.defaulted_states.is_empty() {
            let _ = writeln!(
                out,
                "initialization fixed: [{}] defaulted: [{}]",
                init.fixed_states.join(", "),
                init.defaulted_states.join(", ")
            );
        }
        for e in &init.redundant_equations {
            let _ = writeln!(out, "initialization redundant: {} = {}", e.lhs, e.rhs);
        }
        let e = &self.experiment;
        if *e != Experiment::default() {
            out.push_str("experiment");
            opt_f64(&mut out, "StartTime", e.start_time);
            opt_f64(&mut out, "StopTime", e.stop_time);
            opt_f64(&mut out, "Interval", e.interval);
            opt_f64(&mut out, "Tolerance", e.tolerance);
            out.push('\n');
        }
        for function in &self.functions {
            let _ = write!(out, "{function}");
        }
        f.write_str(&out)
    }
}
