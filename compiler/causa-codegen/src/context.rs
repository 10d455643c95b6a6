//! The template context (version [`CONTEXT_VERSION`], documented in
//! `templates/CONTEXT.md`), built from a [`dae::Dae`].
//!
//! The builder may transform (it converts expressions, orders the explicit
//! assignments, forms residuals `lhs - rhs`) but never changes the DAE.
//! It also lists the model features a target must support ([`Feature`]),
//! each with the span that uses it, so a target that cannot express one
//! refuses with a diagnostic instead of emitting wrong code.

use crate::expr::{self, Expr, Names};
use crate::function;
use causa_base::Span;
use causa_ir::{dae, flat};
use serde::{Serialize, Serializer};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// The version of the context data model. Bumped on every change that a
/// template could notice (a field renamed, removed or re-meant); adding a
/// field bumps the minor number in CONTEXT.md only.
pub const CONTEXT_VERSION: u32 = 1;

/// The minor number (CONTEXT.md): fields added since the major.
pub const CONTEXT_MINOR: u32 = 14;

/// An expression as the templates see it: a minijinja object printed by
/// the dialect filters (and as Modelica by default); serialized as a tree
/// elsewhere.
#[derive(Clone, Debug)]
pub struct ExprValue(pub Arc<Expr>);

impl Serialize for ExprValue {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if minijinja::value::serializing_for_value() {
            minijinja::Value::from_object(ExprObject(self.0.clone())).serialize(s)
        } else {
            self.0.serialize(s)
        }
    }
}

/// The minijinja object behind an [`ExprValue`].
#[derive(Debug)]
pub struct ExprObject(pub Arc<Expr>);

impl minijinja::value::Object for ExprObject {
    fn get_value(self: &Arc<Self>, key: &minijinja::Value) -> Option<minijinja::Value> {
        // The tree's fields (`op`, `args`, `name`, …), for templates that
        // inspect an expression.
        let tree = minijinja::Value::from(minijinja::value::Serde(&*self.0));
        tree.get_item(key).ok().filter(|v| !v.is_undefined())
    }

    fn render(self: &Arc<Self>, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&expr::print(&self.0, expr::Dialect::Modelica))
    }
}

fn ev(e: Expr) -> ExprValue {
    ExprValue(Arc::new(e))
}

#[derive(Clone, Debug, Serialize)]
pub struct SpanInfo {
    pub file: u32,
    pub start: u32,
    pub end: u32,
}

impl From<Span> for SpanInfo {
    fn from(s: Span) -> SpanInfo {
        SpanInfo {
            file: s.file.0,
            start: s.start,
            end: s.end,
        }
    }
}

/// One scalar variable of the model.
#[derive(Clone, Debug, Serialize)]
pub struct Var {
    /// The Modelica name (`a.b[2]`).
    pub name: String,
    /// The identifier in generated code (`a_b_2`), unique and never a
    /// keyword or a name the templates use.
    pub ident: String,
    /// Position in its vector (`x`, `u`, `p`, `y`), from 0.
    pub index: usize,
    pub role: &'static str,
    /// `input`, `output` or `none` (the Modelica prefix, MLS 4.4.2.2).
    pub causality: &'static str,
    pub ty: String,
    /// `start` (states, algebraics, inputs): its value, or `null`.
    pub start: Option<f64>,
    /// Parameters and constants: the value.
    pub value: Option<f64>,
    pub fixed: Option<bool>,
    pub nominal: Option<f64>,
    pub unit: Option<String>,
    pub description: Option<String>,
    pub span: SpanInfo,
}

/// `target := value` in causal order (one solved BLT block).
#[derive(Clone, Debug, Serialize)]
pub struct Assignment {
    /// `state_derivative` or `algebraic`.
    pub kind: &'static str,
    /// The Modelica name of the unknown (`der(x)` or `y`).
    pub name: String,
    /// The identifier assigned (`der_x`, or the algebraic's ident).
    pub ident: String,
    /// For `state_derivative`: the state's index in `x`.
    pub state_index: Option<usize>,
    pub value: ExprValue,
    /// The states and inputs the value depends on, directly or through
    /// earlier assignments, in vector order (states first).
    pub depends: Vec<Dependency>,
    /// Forward mode (1.6; only when `directional_derivatives`): the
    /// directional derivative of `value`, reading the tangents `_d_<ident>`
    /// of the states, inputs and earlier assignments (`expr::tangent`);
    /// none for a zero tangent.
    pub tangent: Option<ExprValue>,
    pub span: SpanInfo,
}

/// A known that an assignment depends on.
#[derive(Clone, Debug, Serialize, PartialEq, Eq, PartialOrd, Ord)]
pub struct Dependency {
    /// `state` or `input`.
    pub role: &'static str,
    /// Position in `x` or `u`.
    pub index: usize,
    pub name: String,
}

/// One block of the BLT (block lower triangular) order of the continuous
/// equations (context 1.2).
#[derive(Clone, Debug, Serialize)]
pub struct BlockInfo {
    pub index: usize,
    /// `solved` (one equation solved explicitly for its unknown) or
    /// `implicit` (equations solved together: an algebraic loop, or an
    /// equation not linear in its unknown).
    pub kind: &'static str,
    /// The unknowns (Modelica names; `der(x)` for a state derivative).
    pub unknowns: Vec<String>,
    /// The block's equations, as indices into `residuals`.
    pub equations: Vec<usize>,
    /// `solved`: the index of its entry in `assignments`.
    pub assignment: Option<usize>,
    /// `solved`: the unknown as an expression (`der(x)` or `y`), the
    /// left-hand side of `unknown = solution`.
    pub lhs: Option<ExprValue>,
    /// The identifiers of `unknowns` in generated code (`der_<x>` for a
    /// state derivative; context 1.4).
    pub unknown_idents: Vec<String>,
    /// A first guess per unknown for an iterative solver (1.4): the
    /// variable's `start`, 0 where it has none and for a state derivative.
    pub guesses: Vec<f64>,
    /// A scale per unknown (1.7): the variable's `nominal`, 1 where it has
    /// none (and for a state derivative); the `js` target's
    /// finite-difference Jacobian steps by `1e-7 max(|v|, nominal)`.
    pub nominals: Vec<f64>,
    /// `implicit` (1.5): the tearing of the block, the unknowns computed in
    /// this order from the others by one equation each; empty when every
    /// unknown is iterated.
    pub torn: Vec<TornInfo>,
    /// `implicit` (1.5): the equations (indices into `residuals`) that are
    /// not used by `torn`, the residuals of the tearing variables.
    pub residual_equations: Vec<usize>,
    /// `implicit` (1.12): the block's forward-mode derivatives along its
    /// tearing variables (`expr::tangent`, each tearing variable's tangent
    /// `_d_<ident>`): per torn unknown and per residual equation, in the
    /// orders of `torn` and `residual_equations`, none for a zero tangent;
    /// the whole field none where an equation of the block has no
    /// derivative here (a compiled function, a table lookup). The `js`
    /// target's and the C core's Newton take their Jacobian from them (exact where finite
    /// differences lose the columns to cancellation).
    pub tangents: Option<BlockTangents>,
}

/// The tangents of an implicit block (context 1.12, `BlockInfo::tangents`).
#[derive(Clone, Debug, Serialize)]
pub struct BlockTangents {
    pub torn: Vec<Option<ExprValue>>,
    pub residuals: Vec<Option<ExprValue>>,
}

/// Each implicit block's `tangents` (1.12): the derivatives of its torn
/// unknowns and of its residual equations along its tearing variables
/// (the unknowns `torn` does not compute), each torn unknown's tangent
/// read by the later ones; none for a block with an equation that has no
/// derivative here.
fn block_tangents(blocks: &mut [BlockInfo], residuals: &[Residual]) {
    for b in blocks.iter_mut().filter(|b| b.kind == "implicit") {
        let mut with: HashSet<String> = b
            .unknown_idents
            .iter()
            .filter(|i| !b.torn.iter().any(|t| &t.ident == *i))
            .cloned()
            .collect();
        let torn = chain_tangents(
            b.torn.iter().map(|t| (&t.value, t.ident.as_str())),
            &mut with,
        );
        b.tangents = torn.and_then(|torn| {
            let residuals = b
                .residual_equations
                .iter()
                .map(|&k| {
                    expr::tangent(&residuals[k].residual.0, &|i| with.contains(i))
                        .ok()
                        .map(|d| d.map(ev))
                })
                .collect::<Option<Vec<_>>>()?;
            Some(BlockTangents { torn, residuals })
        });
    }
}

/// The forward-mode tangents of a chain of assignments `(value, target)`
/// along the variables in `with`, each target joining `with` for the later
/// values; none for a zero tangent, and the whole chain none when a value
/// has no derivative here (a compiled function, a table lookup).
fn chain_tangents<'a>(
    chain: impl IntoIterator<Item = (&'a ExprValue, &'a str)>,
    with: &mut HashSet<String>,
) -> Option<Vec<Option<ExprValue>>> {
    let mut tangents = Vec::new();
    for (value, target) in chain {
        tangents.push(expr::tangent(&value.0, &|i| with.contains(i)).ok()?.map(ev));
        with.insert(target.to_string());
    }
    Some(tangents)
}

/// One torn unknown of an implicit block (1.5): `ident = value`.
#[derive(Clone, Debug, Serialize)]
pub struct TornInfo {
    pub name: String,
    pub ident: String,
    pub value: ExprValue,
}

/// `0 = lhs - rhs` of one continuous equation.
#[derive(Clone, Debug, Serialize)]
pub struct Residual {
    pub index: usize,
    pub lhs: ExprValue,
    pub rhs: ExprValue,
    /// `lhs - rhs`.
    pub residual: ExprValue,
    /// For a discrete equation whose left side is a discrete variable:
    /// its index in `discretes` (context 1.4), else none.
    pub discrete_index: Option<usize>,
    pub span: SpanInfo,
}

/// A relation that generates events, with its indicator `a - b` (`a op b`).
#[derive(Clone, Debug, Serialize)]
pub struct ZeroCrossing {
    pub index: usize,
    pub relation: ExprValue,
    pub indicator: ExprValue,
    /// The relation's sides `a` and `b` of `a op b` (1.7): the FMUs scale
    /// their indicators' hysteresis by `1 + |a| + |b|`.
    pub lhs: ExprValue,
    pub rhs: ExprValue,
    /// `<`, `<=`, `>`, `>=`.
    pub op: &'static str,
    /// (1.13) When the relation compares `time` with an expression that
    /// changes only at events (it reads parameters, constants, discretes
    /// and their `pre` values alone): that expression. The relation then
    /// changes only at the instant it gives, a time event the integrator
    /// can step to (MLS 8.5; a CombiTimeTable's `time >=
    /// pre(nextTimeEvent)`); else none.
    pub time_event: Option<ExprValue>,
    pub span: SpanInfo,
}

#[derive(Clone, Debug, Serialize)]
pub struct WhenAction {
    /// `reinit`, `assign`, `terminate` or `assert`.
    pub kind: &'static str,
    pub target: Option<String>,
    pub target_ident: Option<String>,
    /// `reinit`: the state's index in `x`.
    pub state_index: Option<usize>,
    /// `assign` to a discrete variable: its index in `discretes` (1.4).
    pub discrete_index: Option<usize>,
    pub value: Option<ExprValue>,
    pub message: Option<String>,
    pub span: SpanInfo,
}

#[derive(Clone, Debug, Serialize)]
pub struct WhenBranch {
    pub condition: ExprValue,
    /// The zero crossing whose sign change triggers this branch, when the
    /// condition is one relation listed in `zero_crossings`.
    pub zero_crossing: Option<usize>,
    pub actions: Vec<WhenAction>,
    /// When every action is a `reinit`: the state vector after the event,
    /// in state order (the reinit value, or the state itself); `pre(v)`
    /// reads the value before the event.
    pub reset: Option<Vec<ExprValue>>,
    /// Whether the condition calls `initial()` (context 1.6): such a
    /// branch is active at the initialization (MLS 8.6), the others not.
    pub uses_initial: bool,
    pub span: SpanInfo,
}

#[derive(Clone, Debug, Serialize)]
pub struct When {
    pub index: usize,
    pub branches: Vec<WhenBranch>,
    pub span: SpanInfo,
}

/// A `sample(start, interval)` schedule (context 1.4).
#[derive(Clone, Debug, Serialize)]
pub struct SampleInfo {
    pub index: usize,
    /// The call's arguments as expressions (parameters stay symbols).
    pub start: ExprValue,
    pub interval: ExprValue,
    /// Their values in the DAE.
    pub start_value: f64,
    pub interval_value: f64,
    pub span: SpanInfo,
}

#[derive(Clone, Debug, Serialize)]
pub struct AliasInfo {
    pub name: String,
    pub target: String,
    pub negated: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct ModelInfo {
    /// The qualified Modelica name.
    pub name: String,
    /// The name with dots as underscores (output file stem).
    pub ident: String,
    pub description: Option<String>,
}

/// The whole context of one rendering.
#[derive(Clone, Debug, Serialize)]
pub struct Context {
    pub context_version: u32,
    pub causa_version: &'static str,
    pub model: ModelInfo,
    pub target: crate::TargetInfo,
    pub states: Vec<Var>,
    pub inputs: Vec<Var>,
    pub parameters: Vec<Var>,
    pub constants: Vec<Var>,
    pub algebraics: Vec<Var>,
    pub discretes: Vec<Var>,
    pub aliases: Vec<AliasInfo>,
    /// `true` when every BLT block is solved: `assignments` computes all
    /// of `der(x)` (and the algebraics) explicitly.
    pub explicit: bool,
    pub assignments: Vec<Assignment>,
    /// `der(x)` per state, in state order, each an identifier assigned by
    /// `assignments` (only when `explicit`).
    pub derivatives: Vec<String>,
    pub residuals: Vec<Residual>,
    /// The BLT blocks in causal order (1.2).
    pub blocks: Vec<BlockInfo>,
    pub zero_crossings: Vec<ZeroCrossing>,
    pub whens: Vec<When>,
    /// The order in which an event iteration pass evaluates the discrete
    /// equations and the `when`s (1.14, [`update_order`]), each once, after
    /// the pieces that assign what it reads (outside `pre`, also through
    /// the explicitly solved algebraics), as causa simulate's event update
    /// (MLS 8.6, Appendix B).
    pub update_order: Vec<UpdateUnit>,
    /// `sample(start, interval)` schedules (1.4).
    pub samples: Vec<SampleInfo>,
    pub initial_equations: Vec<Residual>,
    /// The equations of discrete-time variables outside `when` (1.3):
    /// `b = if c <= 0 then false else c >= 0.3`, evaluated at events
    /// (MLS 8.3.4, Appendix B).
    pub discrete_equations: Vec<Residual>,
    /// The discrete equations the event iteration refreshes before the
    /// algebraics of each pass (1.10, [`discrete_refresh`]): indices into
    /// `discrete_equations`.
    pub discrete_refresh: Vec<usize>,
    /// The states the initial equations determine (1.2): indices into
    /// `states` of those neither fixed nor left at their start value by
    /// an under-determined initialization (MLS 8.6).
    pub initial_unknowns: Vec<usize>,
    pub experiment: dae::Experiment,
    /// The features the model uses (names as in `target.toml`).
    pub features: Vec<&'static str>,
    /// Whether any expression reads `time`.
    pub uses_time: bool,
    /// Indices into `algebraics` of those read through `pre(...)` in any
    /// expression (1.4): at an event their pre value is the value before
    /// the event iteration step (MLS 3.7.5), which a template computes.
    pub pre_algebraics: Vec<usize>,
    /// The residual form (1.5), `F(t, x, xdot, y_r) = 0`: indices into
    /// `algebraics` of the iterated unknowns of the implicit blocks (not
    /// torn), in the order of `algebraics` (the `y_r` of the Solver IR's
    /// residual form).
    pub residual_unknowns: Vec<usize>,
    /// The residual form (1.5): indices into `states` of those whose
    /// `der(x)` is neither solved by a block nor torn, read from `xdot`.
    pub xdot_states: Vec<usize>,
    /// Forward mode (1.6): every assignment has its `tangent`, so the
    /// directional derivatives of `der(x)` and the algebraics along the
    /// states and inputs are computable (explicit models only).
    pub directional_derivatives: bool,
    /// The expressions `delay(e, …)` delays (1.6), each once: a target
    /// keeps a history of each `value` (MLS 3.7.4.1); `key` is its
    /// Modelica text, which the `js` dialect's `_delay(key, e, T)` names.
    pub delays: Vec<DelayInfo>,
    /// The table objects the lookups (`Expr::Table`) read (1.7), in the
    /// order of their indices.
    pub tables: Vec<TableInfo>,
    /// The compiled functions the expressions call (1.7; `Expr::Function`),
    /// in the order of their indices.
    pub functions: Vec<function::FunctionInfo>,
    /// The initial equations that give a discrete variable its value at
    /// the initialization (1.7), in the order of `initial_equations`.
    pub initial_discretes: Vec<InitialDiscrete>,
    /// The BLT of the whole initialization system (1.11,
    /// `dae::Initialization::blocks`, dependencies first), for a target
    /// that solves it block by block when the initialization over the
    /// free states alone fails (MLS 8.6), as `causa simulate`.
    pub initial_blocks: Vec<InitialBlock>,
}

/// One block of the whole initialization system's BLT (context 1.11): its
/// equations (continuous equations and initial equations) and the
/// unknowns it solves them for together (free states, state derivatives,
/// algebraics). An unknown that is none of those (a discrete) is left
/// out, so a block may have more equations than unknowns; the target
/// then solves the system at once, as causa-solve's `whole_blocks`.
#[derive(Clone, Debug, Serialize)]
pub struct InitialBlock {
    /// Indices into `residuals`.
    pub residuals: Vec<usize>,
    /// Indices into `initial_equations`.
    pub initial_equations: Vec<usize>,
    /// Indices into `states` of the (free) states solved.
    pub states: Vec<usize>,
    /// Indices into `states` of those whose `der(x)` is solved.
    pub derivatives: Vec<usize>,
    /// Indices into `algebraics`.
    pub algebraics: Vec<usize>,
}

/// An initial equation `v = e` (or `pre(v) = e`) of a discrete variable `v`
/// that is not fixed (context 1.7): `v` and its pre value take `e` at the
/// initialization (MLS 8.6), from the states' start values before the
/// initial equations are solved and again from the solved states, as
/// causa-solve's `initial_discretes`.
#[derive(Clone, Debug, Serialize)]
pub struct InitialDiscrete {
    /// Its index in `initial_equations`.
    pub equation: usize,
    /// The discrete's index in `discretes`.
    pub discrete_index: usize,
    pub value: ExprValue,
}

/// A delayed expression (context 1.6).
#[derive(Clone, Debug, Serialize)]
pub struct DelayInfo {
    pub index: usize,
    pub key: String,
    pub value: ExprValue,
    /// When `value` changes only at events (it reads discretes,
    /// parameters, constants, `pre` values and algebraics assigned from
    /// those alone): the `delayTime`s of its calls that read parameters
    /// and constants alone. A change of `value` at an event `te` is a
    /// time event at `te + delayTime`, where the delayed value changes
    /// (MLS 3.7.4.1 with 8.5; causa-solve `Delays::events`). Else empty.
    pub event_times: Vec<ExprValue>,
}

/// A table object of `ModelicaStandardTables` (context 1.7), as
/// `causa-extfun` builds it from the constructor's arguments (the DAE has
/// inlined a table file's matrix): the grid, the output columns with
/// the slopes of the cubic options computed, the options by their
/// literal names (`Modelica.Blocks.Types.Smoothness`, `Extrapolation`).
#[derive(Clone, Debug, Serialize)]
pub struct TableInfo {
    pub index: usize,
    /// `time` (CombiTimeTable), `1d` (CombiTable1D) or `2d` (CombiTable2D).
    pub kind: &'static str,
    /// The constructor's external (C) name.
    pub constructor: String,
    /// `LinearSegments`, `ContinuousDerivative`, `ConstantSegments`,
    /// `MonotoneContinuousDerivative1`, `MonotoneContinuousDerivative2`,
    /// `ModifiedContinuousDerivative`.
    pub smoothness: String,
    /// `HoldLastPoint`, `LastTwoPoints`, `Periodic`, `NoExtrapolation`.
    pub extrapolation: String,
    /// `time` and `1d`: the abscissa (non-decreasing; a repeated value is
    /// a jump).
    pub x: Vec<f64>,
    /// `time` and `1d`: the selected columns in the order of the
    /// constructor's `columns` (output column `i` is `columns[i - 1]`).
    pub columns: Vec<TableColumn>,
    /// `time`: `startTime` (the output is 0 before it), `shiftTime`, and
    /// the time events in table time (sorted, distinct: every abscissa
    /// value, only the repeated ones, or none, by `timeEvents`).
    pub start_time: f64,
    pub shift_time: f64,
    pub events: Vec<f64>,
    /// `2d`: the grids of `u1` (rows) and `u2` (columns) and the values,
    /// row-major `u1.len() × u2.len()`.
    pub u1: Vec<f64>,
    pub u2: Vec<f64>,
    pub z: Vec<f64>,
}

/// One output column of a table: the values at the grid and, for the
/// cubic smoothness options, the slopes there (else empty).
#[derive(Clone, Debug, Serialize)]
pub struct TableColumn {
    pub y: Vec<f64>,
    pub slopes: Vec<f64>,
}

impl TableInfo {
    fn new(index: usize, constructor: &flat::Expr, object: &causa_extfun::Object) -> TableInfo {
        use causa_extfun::Object;
        let constructor = match constructor {
            flat::Expr::Call { function, .. } => function.clone(),
            other => other.to_string(),
        };
        let columns = |curves: &[causa_extfun::interp::Curve]| {
            curves
                .iter()
                .map(|c| TableColumn {
                    y: c.y.clone(),
                    slopes: c.slopes.clone(),
                })
                .collect()
        };
        let mut info = TableInfo {
            index,
            kind: "time",
            constructor,
            smoothness: String::new(),
            extrapolation: String::new(),
            x: Vec::new(),
            columns: Vec::new(),
            start_time: 0.0,
            shift_time: 0.0,
            events: Vec::new(),
            u1: Vec::new(),
            u2: Vec::new(),
            z: Vec::new(),
        };
        match object {
            Object::TimeTable(t) => {
                info.smoothness = format!("{:?}", t.smoothness);
                info.extrapolation = format!("{:?}", t.extrapolation);
                info.x = t.x.clone();
                info.columns = columns(&t.curves);
                info.start_time = t.start_time;
                info.shift_time = t.shift_time;
                info.events = t.events.clone();
            }
            Object::Table1D(t) => {
                info.kind = "1d";
                info.smoothness = format!("{:?}", t.smoothness);
                info.extrapolation = format!("{:?}", t.extrapolation);
                info.x = t.x.clone();
                info.columns = columns(&t.curves);
            }
            Object::Table2D(t) => {
                info.kind = "2d";
                info.smoothness = format!("{:?}", t.smoothness);
                info.extrapolation = format!("{:?}", t.extrapolation);
                info.u1 = t.u1.clone();
                info.u2 = t.u2.clone();
                info.z = t.z.clone();
            }
        }
        info
    }
}

/// Whether `e` reads only the names `known` accepts, and neither `time`
/// nor a derivative nor `delay`.
/// The flat names of the parameters and constants a table object's
/// constructor reads (the binding of an external object, MLS 12.9.7),
/// directly or through the bindings of the parameters it reads: the
/// table's data, options and times, from whose values the object is
/// built once.
fn table_data_names(flat: &flat::Model) -> HashSet<String> {
    let by_name: HashMap<&str, &flat::Variable> = flat
        .variables
        .iter()
        .map(|v| (v.name.as_str(), v))
        .collect();
    let mut todo: Vec<&flat::Expr> = flat
        .variables
        .iter()
        .filter(|v| matches!(v.ty, flat::Type::ExternalObject(_)))
        .filter_map(|v| v.binding.as_ref())
        .collect();
    let mut seen = HashSet::new();
    while let Some(e) = todo.pop() {
        let mut names = Vec::new();
        flat_refs(e, &mut names);
        for n in names {
            let Some(v) = by_name.get(n.as_str()) else {
                continue;
            };
            if v.variability <= flat::Variability::Parameter
                && !matches!(v.ty, flat::Type::ExternalObject(_))
                && seen.insert(n)
            {
                todo.extend(v.binding.as_ref());
            }
        }
    }
    seen
}

/// The variables `e` names (a one-part reference's name), subscripts and
/// arguments included.
fn flat_refs(e: &flat::Expr, out: &mut Vec<String>) {
    use flat::Expr as F;
    let sub = |s: &flat::Subscript, out: &mut Vec<String>| {
        if let flat::Subscript::Expr(x) = s {
            flat_refs(x, out);
        }
    };
    match e {
        F::Ref(r) => {
            if let [part] = r.parts.as_slice() {
                out.push(part.name.clone());
            }
            for p in &r.parts {
                for s in &p.subscripts {
                    sub(s, out);
                }
            }
        }
        F::Call {
            arguments, named, ..
        } => {
            for a in arguments {
                flat_refs(a, out);
            }
            for (_, a) in named {
                flat_refs(a, out);
            }
        }
        F::Reduction {
            element, iterators, ..
        }
        | F::Comprehension { element, iterators } => {
            flat_refs(element, out);
            for (_, r) in iterators {
                flat_refs(r, out);
            }
        }
        F::Unary { operand, .. } => flat_refs(operand, out),
        F::Binary { lhs, rhs, .. } => {
            flat_refs(lhs, out);
            flat_refs(rhs, out);
        }
        F::If {
            branches,
            else_value,
        } => {
            for (c, v) in branches {
                flat_refs(c, out);
                flat_refs(v, out);
            }
            flat_refs(else_value, out);
        }
        F::Range { start, step, stop } => {
            flat_refs(start, out);
            if let Some(s) = step {
                flat_refs(s, out);
            }
            flat_refs(stop, out);
        }
        F::Array(items) => {
            for a in items {
                flat_refs(a, out);
            }
        }
        F::Matrix(rows) => {
            for a in rows.iter().flatten() {
                flat_refs(a, out);
            }
        }
        F::Tuple(items) => {
            for a in items.iter().flatten() {
                flat_refs(a, out);
            }
        }
        F::Index { base, subscripts } => {
            flat_refs(base, out);
            for s in subscripts {
                sub(s, out);
            }
        }
        F::Member { base, .. } => flat_refs(base, out),
        F::PartialApplication { named, .. } => {
            for (_, a) in named {
                flat_refs(a, out);
            }
        }
        F::Integer(_)
        | F::Real(_)
        | F::Bool(_)
        | F::String(_)
        | F::Iterator(_)
        | F::EnumLiteral { .. }
        | F::End => {}
    }
}

/// A scalar DAE name's flat (array) name: `a.b[1,2]` is `a.b`.
fn unsubscripted(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut depth = 0usize;
    for c in name.chars() {
        match c {
            '[' => depth += 1,
            ']' => depth = depth.saturating_sub(1),
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    out
}

fn reads_only(e: &Expr, known: &dyn Fn(&str) -> bool) -> bool {
    reads_only_names(e, known, false)
}

/// [`reads_only`], with the names under `pre` held to `known` too when
/// `pre_too`.
fn reads_only_names(e: &Expr, known: &dyn Fn(&str) -> bool, pre_too: bool) -> bool {
    let mut ok = true;
    e.walk(&mut |x| match x {
        Expr::Var { name, .. } => ok &= known(name),
        Expr::Pre { name, .. } if pre_too => ok &= known(name),
        Expr::Time
        | Expr::Der { .. }
        | Expr::Call {
            function: expr::Builtin::Delay,
            ..
        } => ok = false,
        _ => {}
    });
    ok
}

/// A model feature that a target may not support.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Feature {
    /// `when` equations (with `reinit` or discrete assignments).
    When,
    /// Relations that generate events (zero crossings).
    ZeroCrossings,
    /// `sample` clocks.
    Sample,
    /// Discrete-time variables (other than free top-level inputs).
    Discrete,
    /// An algebraic loop or an equation not solved explicitly by the BLT.
    ImplicitBlocks,
    /// Algebraic variables (solved explicitly).
    Algebraics,
    /// `initial equation`s (MLS 8.6) that a target must solve itself.
    InitialEquations,
    /// Calls of Modelica functions compiled for simulation because their
    /// control flow depends on run-time values (`dae::Dae::functions`).
    CompiledFunctions,
    /// `delay(expr, delayTime)` (MLS 3.7.4.1): a history of past values.
    Delay,
    /// `initial()` (MLS 3.7.5): true during the initialization (context 1.6).
    Initial,
    /// `terminal()` (MLS 3.7.5): true at the end of a successful analysis.
    Terminal,
    /// Lookups in the table objects of `ModelicaStandardTables`
    /// (CombiTimeTable, CombiTable1D, CombiTable2D; MLS 12.9.7; context 1.7).
    Tables,
}

impl Feature {
    pub const ALL: &[Feature] = &[
        Feature::When,
        Feature::ZeroCrossings,
        Feature::Sample,
        Feature::Discrete,
        Feature::ImplicitBlocks,
        Feature::Algebraics,
        Feature::InitialEquations,
        Feature::CompiledFunctions,
        Feature::Delay,
        Feature::Initial,
        Feature::Terminal,
        Feature::Tables,
    ];

    /// The name used in `target.toml` (`features = [...]`).
    pub fn key(self) -> &'static str {
        match self {
            Feature::When => "when",
            Feature::ZeroCrossings => "zero_crossings",
            Feature::Sample => "sample",
            Feature::Discrete => "discrete",
            Feature::ImplicitBlocks => "implicit",
            Feature::Algebraics => "algebraics",
            Feature::InitialEquations => "initial_equations",
            Feature::CompiledFunctions => "compiled_functions",
            Feature::Delay => "delay",
            Feature::Initial => "initial",
            Feature::Terminal => "terminal",
            Feature::Tables => "tables",
        }
    }

    /// How a diagnostic names it.
    pub fn describe(self) -> &'static str {
        match self {
            Feature::When => "`when` equations (events)",
            Feature::ZeroCrossings => "event-generating relations (zero crossings)",
            Feature::Sample => "`sample` (time events)",
            Feature::Discrete => "discrete-time variables",
            Feature::ImplicitBlocks => "an algebraic loop (equations not solved explicitly)",
            Feature::Algebraics => "algebraic variables",
            Feature::InitialEquations => "initial equations",
            Feature::CompiledFunctions => {
                "a function whose control flow depends on values known only during simulation"
            }
            Feature::Delay => "`delay` (a history of past values, MLS 3.7.4.1)",
            Feature::Initial => "`initial()` (true during the initialization, MLS 3.7.5)",
            Feature::Terminal => "`terminal()` (true at the end of the analysis, MLS 3.7.5)",
            Feature::Tables => {
                "the table objects of `ModelicaStandardTables` (CombiTimeTable, CombiTable1D, CombiTable2D lookups, MLS 12.9.7)"
            }
        }
    }
}

/// A feature use: the feature, the span that uses it, and other spans.
#[derive(Clone, Debug)]
pub struct FeatureUse {
    pub feature: Feature,
    pub span: Span,
    pub related: Vec<Span>,
    /// What uses it, when the diagnostic names it (a compiled function).
    pub name: Option<String>,
}

/// An expression without a translation, with the span of its equation.
#[derive(Clone, Debug)]
pub struct Untranslatable {
    pub what: String,
    pub span: Span,
}

/// The context and the features the model uses.
pub struct Built {
    pub context: Context,
    pub uses: Vec<FeatureUse>,
}

const RESERVED: &[&str] = &[
    // Python keywords and soft keywords.
    "False",
    "None",
    "True",
    "and",
    "as",
    "assert",
    "async",
    "await",
    "break",
    "class",
    "continue",
    "def",
    "del",
    "elif",
    "else",
    "except",
    "finally",
    "for",
    "from",
    "global",
    "if",
    "import",
    "in",
    "is",
    "lambda",
    "nonlocal",
    "not",
    "or",
    "pass",
    "raise",
    "return",
    "try",
    "while",
    "with",
    "yield",
    "match",
    "case",
    "type",
    // Names the templates use.
    "time",
    "t",
    "y",
    "args",
    "math",
    "ca",
    "sp",
    "jnp",
    "jax",
    "np",
    "self",
    "f",
    "F",
    "x",
    "u",
    "p",
    "z",
    // The discretes and their pre values in the js target (1.4).
    "d",
    "dp",
    "alg",
    "zero_crossings",
    "EVENTS",
    "SYMBOL",
    "STATES",
    "INPUTS",
    "PARAMETERS",
    "ALGEBRAICS",
    "PARAMETER_VALUES",
    "START",
    "INPUT_START",
    "UNITS",
    "Model",
    "ode_fn",
    "residual_fn",
    "default_args",
    "y0",
    "sympy",
    "casadi",
    // C, JavaScript and Julia words.
    "double",
    "int",
    "const",
    "static",
    "void",
    "function",
    "var",
    "let",
    "end",
    "begin",
    "struct",
    "module",
    "export",
    "default",
    "new",
    "this",
    "switch",
    "goto",
    "typeof",
    // The rest of C99's keywords, the <math.h> names the C and Julia
    // printers call unqualified, and JavaScript's reserved words and
    // globals (context 1.1).
    "auto",
    "case",
    "char",
    "do",
    "enum",
    "extern",
    "float",
    "inline",
    "long",
    "register",
    "restrict",
    "short",
    "signed",
    "sizeof",
    "typedef",
    "union",
    "unsigned",
    "volatile",
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "atan",
    "atan2",
    "sinh",
    "cosh",
    "tanh",
    "exp",
    "log",
    "log10",
    "sqrt",
    "fabs",
    "fmin",
    "fmax",
    "floor",
    "ceil",
    "pow",
    "abs",
    "min",
    "max",
    "sign",
    "ifelse",
    "NAN",
    "INFINITY",
    "HUGE_VAL",
    "isnan",
    "isinf",
    "isfinite",
    "catch",
    "delete",
    "extends",
    "implements",
    "instanceof",
    "interface",
    "package",
    "private",
    "protected",
    "public",
    "super",
    "throw",
    "Math",
    "NaN",
    "Infinity",
    "undefined",
    "arguments",
    "eval",
    "null",
    "true",
    "false",
    "xdot",
    // The rest of Julia's keywords.
    "baremodule",
    "elseif",
    "local",
    "macro",
    "quote",
    "using",
    "mutable",
    "primitive",
    "abstract",
    // Python's builtins (a module-level `len = ...` would shadow the
    // `len` the templates call) and the rest of the Python targets'
    // module-level names.
    "ArithmeticError",
    "AssertionError",
    "AttributeError",
    "BaseException",
    "BaseExceptionGroup",
    "BlockingIOError",
    "BrokenPipeError",
    "BufferError",
    "BytesWarning",
    "ChildProcessError",
    "ConnectionAbortedError",
    "ConnectionError",
    "ConnectionRefusedError",
    "ConnectionResetError",
    "DeprecationWarning",
    "EOFError",
    "Ellipsis",
    "EncodingWarning",
    "EnvironmentError",
    "Exception",
    "ExceptionGroup",
    "FileExistsError",
    "FileNotFoundError",
    "FloatingPointError",
    "FutureWarning",
    "GeneratorExit",
    "IOError",
    "ImportError",
    "ImportWarning",
    "IndentationError",
    "IndexError",
    "InterruptedError",
    "IsADirectoryError",
    "KeyError",
    "KeyboardInterrupt",
    "LookupError",
    "MemoryError",
    "ModuleNotFoundError",
    "NameError",
    "NotADirectoryError",
    "NotImplemented",
    "NotImplementedError",
    "OSError",
    "OverflowError",
    "PendingDeprecationWarning",
    "PermissionError",
    "ProcessLookupError",
    "RecursionError",
    "ReferenceError",
    "ResourceWarning",
    "RuntimeError",
    "RuntimeWarning",
    "StopAsyncIteration",
    "StopIteration",
    "SyntaxError",
    "SyntaxWarning",
    "SystemError",
    "SystemExit",
    "TabError",
    "TimeoutError",
    "TypeError",
    "UnboundLocalError",
    "UnicodeDecodeError",
    "UnicodeEncodeError",
    "UnicodeError",
    "UnicodeTranslateError",
    "UnicodeWarning",
    "UserWarning",
    "ValueError",
    "Warning",
    "ZeroDivisionError",
    "aiter",
    "all",
    "anext",
    "any",
    "ascii",
    "bin",
    "bool",
    "breakpoint",
    "bytearray",
    "bytes",
    "callable",
    "chr",
    "classmethod",
    "compile",
    "complex",
    "copyright",
    "credits",
    "delattr",
    "dict",
    "dir",
    "divmod",
    "enumerate",
    "exec",
    "exit",
    "filter",
    "format",
    "frozenset",
    "getattr",
    "globals",
    "hasattr",
    "hash",
    "help",
    "hex",
    "id",
    "input",
    "isinstance",
    "issubclass",
    "iter",
    "len",
    "license",
    "list",
    "locals",
    "map",
    "memoryview",
    "next",
    "object",
    "oct",
    "open",
    "ord",
    "print",
    "property",
    "quit",
    "range",
    "repr",
    "reversed",
    "round",
    "set",
    "setattr",
    "slice",
    "sorted",
    "staticmethod",
    "str",
    "sum",
    "tuple",
    "vars",
    "zip",
    "lax",
    "conditions",
    "update",
    "initial_discretes",
    "is_time_event",
    "next_time_event",
    "initialize",
    "initial_residuals",
    "algebraics",
    "FREE_STATES",
    "DISCRETES",
    "DISCRETE_START",
    "conditions_pass",
    "discrete_pass",
    "fire_pass",
];

/// A unique identifier for a Modelica scalar name.
fn ident_for(name: &str, used: &mut HashSet<String>) -> String {
    let mut s = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c);
        } else if !s.ends_with('_') {
            s.push('_');
        }
    }
    let mut s = s.trim_end_matches('_').to_owned();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit() || c == '_') {
        s.insert_str(0, "v_");
    }
    // `der_`/`pre_` prefixes name derivatives and pre values.
    if s.starts_with("der_") || s.starts_with("pre_") || s.starts_with("causa_") {
        s.insert_str(0, "v_");
    }
    if RESERVED.contains(&s.as_str()) {
        s.push('_');
    }
    let mut candidate = s.clone();
    let mut k = 2;
    while used.contains(&candidate) {
        candidate = format!("{s}_{k}");
        k += 1;
    }
    used.insert(candidate.clone());
    candidate
}

fn unit_of(flat: Option<&flat::Model>, name: &str) -> Option<String> {
    let model = flat?;
    // The flat variable of the scalar: the name itself, or the array it
    // is an element of (`a[2]` → `a`).
    let base = name.split('[').next().unwrap_or(name);
    let v = model
        .variables
        .iter()
        .find(|v| v.name == name)
        .or_else(|| model.variables.iter().find(|v| v.name == base))?;
    v.attributes
        .iter()
        .find_map(|(k, e)| match (k.as_str(), e) {
            ("unit", flat::Expr::String(s)) => Some(s.clone()),
            _ => None,
        })
}

fn relation_op(e: &flat::Expr) -> Option<(&'static str, &flat::Expr, &flat::Expr)> {
    use causa_ir::ast::BinaryOp;
    match e {
        flat::Expr::Binary { op, lhs, rhs } => {
            let s = match op {
                BinaryOp::Lt => "<",
                BinaryOp::Le => "<=",
                BinaryOp::Gt => ">",
                BinaryOp::Ge => ">=",
                _ => return None,
            };
            Some((s, lhs, rhs))
        }
        _ => None,
    }
}

/// The variables an equation of `dae` determines: the unknowns of its BLT
/// blocks, the left sides of its discrete equations and the targets of its
/// `when` assignments.
fn determined_names(dae: &dae::Dae) -> HashSet<&str> {
    let mut names = HashSet::new();
    for b in &dae.blocks {
        match b {
            dae::Block::Solved { unknown, .. } => {
                names.insert(unknown.as_str());
            }
            dae::Block::Implicit { unknowns, .. } => {
                names.extend(unknowns.iter().map(String::as_str));
            }
        }
    }
    for e in &dae.discrete_equations {
        if let flat::Expr::Ref(r) = &e.lhs
            && let [part] = r.parts.as_slice()
        {
            names.insert(part.name.as_str());
        }
    }
    for w in &dae.whens {
        for b in &w.branches {
            for a in &b.actions {
                if let dae::WhenAction::Assign { target, .. } = a {
                    names.insert(target.as_str());
                }
            }
        }
    }
    names
}

/// Whether `v` is a free input of the model, a value set from outside
/// (MLS 4.4.2.2: the `input` prefix of a top-level component). A top-level
/// input with a declaration equation is not free: the binding is an
/// equation of the model that gives its value (MLS 4.7 counts top-level
/// inputs as known only for the binding equations a user of the class
/// provides), so the DAE solves it as any unknown, and the context lists it
/// with the algebraics or discretes, its equation assigning it.
fn is_free_input(v: &dae::Variable, determined: &HashSet<&str>) -> bool {
    v.causality == flat::Causality::Input
        && matches!(v.role, dae::Role::Algebraic | dae::Role::Discrete)
        && !determined.contains(v.name.as_str())
}

/// The features `dae` uses, each at the span that uses it, in the order
/// of the diagnostics a target lacking them gives. Needs no expression
/// translation, so a target refuses a feature before it meets an
/// expression of that feature it could not translate (`sample(...)`).
pub fn feature_uses(dae: &dae::Dae) -> Vec<FeatureUse> {
    let one = |feature, span| FeatureUse {
        feature,
        span,
        related: Vec::new(),
        name: None,
    };
    let determined = determined_names(dae);
    let is_input = |v: &dae::Variable| is_free_input(v, &determined);
    let mut uses = Vec::new();
    for v in &dae.variables {
        if v.role == dae::Role::Discrete && !is_input(v) {
            uses.push(one(Feature::Discrete, v.span));
        }
    }
    if let Some(a) = dae
        .variables
        .iter()
        .find(|v| v.role == dae::Role::Algebraic && !is_input(v))
    {
        uses.push(one(Feature::Algebraics, a.span));
    }
    for b in &dae.blocks {
        if let dae::Block::Implicit { equations, .. } = b {
            let spans: Vec<Span> = equations.iter().map(|&i| dae.equations[i].span).collect();
            if let Some((first, rest)) = spans.split_first() {
                uses.push(FeatureUse {
                    feature: Feature::ImplicitBlocks,
                    span: *first,
                    related: rest.to_vec(),
                    name: None,
                });
            }
        }
    }
    if let Some(e) = dae.initial_equations.first() {
        uses.push(FeatureUse {
            feature: Feature::InitialEquations,
            span: e.span,
            related: dae.initial_equations[1..].iter().map(|e| e.span).collect(),
            name: None,
        });
    }
    for f in &dae.functions {
        uses.push(FeatureUse {
            feature: Feature::CompiledFunctions,
            span: f.span.unwrap_or(dae.span),
            related: Vec::new(),
            name: Some(f.name.clone()),
        });
    }
    // `delay(…)` anywhere in the equations: one use, at the first.
    let mut delay = None;
    for e in dae
        .equations
        .iter()
        .chain(&dae.discrete_equations)
        .chain(&dae.initial_equations)
    {
        if calls(&e.lhs, "delay") || calls(&e.rhs, "delay") {
            delay.get_or_insert(e.span);
        }
    }
    if let Some(span) = delay {
        uses.push(one(Feature::Delay, span));
    }
    // `initial()` and `terminal()` in an equation or a `when` (condition
    // or action): one use each, at the first.
    let first_call = |name: &str| {
        dae.equations
            .iter()
            .chain(&dae.discrete_equations)
            .chain(&dae.initial_equations)
            .find(|e| calls(&e.lhs, name) || calls(&e.rhs, name))
            .map(|e| e.span)
            .or_else(|| {
                dae.whens
                    .iter()
                    .flat_map(|w| &w.branches)
                    .find(|b| branch_calls(b, name))
                    .map(|b| b.span)
            })
    };
    for (feature, name) in [
        (Feature::Initial, "initial"),
        (Feature::Terminal, "terminal"),
    ] {
        if let Some(span) = first_call(name) {
            uses.push(one(feature, span));
        }
    }
    // Table lookups anywhere in the equations, `when` clauses and event
    // relations: one use, at the first.
    let is_table =
        |e: &flat::Expr| calls_with(e, &|f, builtin| !builtin && expr::is_table_function(f));
    let mut table = dae
        .equations
        .iter()
        .chain(&dae.discrete_equations)
        .chain(&dae.initial_equations)
        .find(|e| is_table(&e.lhs) || is_table(&e.rhs))
        .map(|e| e.span);
    for w in &dae.whens {
        for b in &w.branches {
            if table.is_none() && branch_calls_with(b, &is_table) {
                table = Some(b.span);
            }
        }
    }
    if table.is_none() {
        table = dae
            .zero_crossings
            .iter()
            .find(|z| is_table(&z.relation))
            .map(|z| z.span);
    }
    if let Some(span) = table {
        uses.push(one(Feature::Tables, span));
    }
    for z in &dae.zero_crossings {
        uses.push(one(Feature::ZeroCrossings, z.span));
    }
    for s in &dae.samples {
        uses.push(one(Feature::Sample, s.span));
    }
    for w in &dae.whens {
        uses.push(one(Feature::When, w.span));
    }
    uses
}

/// Whether the condition or an action of `b` calls the builtin `name`.
fn branch_calls(b: &dae::WhenBranch, name: &str) -> bool {
    branch_calls_with(b, &|e| calls(e, name))
}

/// Whether `test` holds for the condition or an action's expression of `b`.
fn branch_calls_with(b: &dae::WhenBranch, test: &dyn Fn(&flat::Expr) -> bool) -> bool {
    test(&b.condition)
        || b.actions.iter().any(|a| match a {
            dae::WhenAction::Assign { value, .. } | dae::WhenAction::Reinit { value, .. } => {
                test(value)
            }
            dae::WhenAction::Assert { condition, .. } => test(condition),
            dae::WhenAction::Terminate { .. } => false,
        })
}

/// Whether `e` calls the function `name`.
fn calls(e: &flat::Expr, name: &str) -> bool {
    calls_with(e, &|f, _| f == name)
}

/// Whether `e` calls a function for which `test(name, builtin)` holds.
fn calls_with(e: &flat::Expr, test: &dyn Fn(&str, bool) -> bool) -> bool {
    use flat::Expr as E;
    let rec = |a: &flat::Expr| calls_with(a, test);
    match e {
        E::Call {
            function,
            builtin,
            arguments,
            named,
        } => {
            test(function, *builtin)
                || arguments.iter().any(rec)
                || named.iter().any(|(_, a)| rec(a))
        }
        E::Unary { operand, .. } => rec(operand),
        E::Binary { lhs, rhs, .. } => rec(lhs) || rec(rhs),
        E::If {
            branches,
            else_value,
        } => branches.iter().any(|(c, v)| rec(c) || rec(v)) || rec(else_value),
        E::Array(items) => items.iter().any(rec),
        E::Matrix(rows) => rows.iter().flatten().any(rec),
        E::Tuple(items) => items.iter().flatten().any(rec),
        E::Index { base, .. } | E::Member { base, .. } => rec(base),
        E::Reduction { element, .. } | E::Comprehension { element, .. } => rec(element),
        _ => false,
    }
}

/// `x` when `unknown` is `der(x)` of a state. A dummy derivative of index
/// reduction is a variable of its own named `der(x)`: an algebraic, so
/// `None`.
fn derivative_name<'a>(unknown: &'a str, idents: &HashMap<String, String>) -> Option<&'a str> {
    unknown
        .strip_prefix("der(")
        .and_then(|s| s.strip_suffix(')'))
        .filter(|_| !idents.contains_key(unknown))
}

/// Builds the context of `dae`. `flat` (optional) supplies attributes the
/// DAE does not carry (units).
pub fn build(
    dae: &dae::Dae,
    flat: Option<&flat::Model>,
    target: crate::TargetInfo,
) -> Result<Built, Untranslatable> {
    let mut used: HashSet<String> = HashSet::new();
    let mut idents: HashMap<String, String> = HashMap::new();
    let mut states = Vec::new();
    let mut inputs = Vec::new();
    let mut parameters = Vec::new();
    let mut constants = Vec::new();
    let mut algebraics = Vec::new();
    let mut discretes = Vec::new();
    let uses = feature_uses(dae);
    let determined = determined_names(dae);
    // Option `table_data_constants` (the Python targets): the parameters
    // a table object is built from are constants of the context, fixed at
    // code generation as the object is (MLS 12.9.7: the constructor runs
    // once), not parameters a caller could set to no effect.
    let table_data = match (target.options.get("table_data_constants"), flat) {
        (Some(toml::Value::Boolean(true)), Some(flat)) => table_data_names(flat),
        _ => HashSet::new(),
    };
    for v in &dae.variables {
        let ident = ident_for(&v.name, &mut used);
        idents.insert(v.name.clone(), ident.clone());
        let is_input = is_free_input(v, &determined);
        let fixed_table_data = v.role == dae::Role::Parameter
            && !table_data.is_empty()
            && table_data.contains(&unsubscripted(&v.name));
        // A parameter or constant without a value is used nowhere (the DAE
        // phase reports any use, ED004); the Solver IR leaves it out too.
        if !is_input
            && matches!(v.role, dae::Role::Parameter | dae::Role::Constant)
            && v.value.is_none()
        {
            continue;
        }
        let (list, role): (&mut Vec<Var>, &'static str) = if is_input {
            (&mut inputs, "input")
        } else {
            match v.role {
                dae::Role::State => (&mut states, "state"),
                dae::Role::Algebraic => (&mut algebraics, "algebraic"),
                dae::Role::Discrete => (&mut discretes, "discrete"),
                dae::Role::Parameter if fixed_table_data => (&mut constants, "constant"),
                dae::Role::Parameter => (&mut parameters, "parameter"),
                dae::Role::Constant => (&mut constants, "constant"),
            }
        };
        list.push(Var {
            name: v.name.clone(),
            ident,
            index: list.len(),
            role,
            causality: match v.causality {
                flat::Causality::Input => "input",
                flat::Causality::Output => "output",
                flat::Causality::None => "none",
            },
            ty: v.ty.to_string(),
            start: v.start_value,
            value: v.value,
            fixed: v.fixed,
            nominal: v.nominal,
            unit: unit_of(flat, &v.name),
            description: v.description.clone(),
            span: v.span.into(),
        });
    }
    let inline = HashMap::new();
    let tables = expr::Tables::default();
    // The compiled functions (1.7): each body checked before any
    // expression calls it.
    let function_index: HashMap<String, usize> = dae
        .functions
        .iter()
        .enumerate()
        .map(|(k, f)| (f.name.clone(), k))
        .collect();
    let function_index = std::sync::Arc::new(function_index);
    let externals = function::externals_of(
        target
            .options
            .get("function_dialect")
            .and_then(toml::Value::as_str),
    );
    let mut functions = Vec::new();
    for (k, f) in dae.functions.iter().enumerate() {
        let span = f.span.unwrap_or(dae.span);
        function::check(f, &function_index, externals)
            .map_err(|what| Untranslatable { what, span })?;
        functions.push(function::FunctionInfo {
            index: k,
            name: f.name.clone(),
            n_inputs: f.n_inputs,
            n_vars: f.n_vars,
            outputs: f.outputs.clone(),
            body: function::FunctionBody {
                name: f.name.clone(),
                n_inputs: f.n_inputs,
                n_vars: f.n_vars,
                outputs: f.outputs.clone(),
                body: std::sync::Arc::new(f.body.clone()),
                callees: std::sync::Arc::clone(&function_index),
            },
            span: f.span.map(SpanInfo::from),
        });
    }
    // The C targets hold the event-generating relations between events
    // (MLS 8.5; option `held_relations`, context 1.9).
    let held_relations: Vec<flat::Expr> = dae
        .zero_crossings
        .iter()
        .map(|z| z.relation.clone())
        .collect();
    let holds = matches!(
        target.options.get("held_relations"),
        Some(toml::Value::Boolean(true))
    );
    let names = Names {
        idents: &idents,
        inline: &inline,
        tables: &tables,
        functions: &function_index,
        held: holds.then_some(held_relations.as_slice()),
    };
    let conv = |e: &flat::Expr, span: Span| {
        expr::convert(e, &names).map_err(|what| Untranslatable { what, span })
    };

    let state_index: HashMap<&str, usize> =
        states.iter().map(|s| (s.name.as_str(), s.index)).collect();
    let discrete_index: HashMap<&str, usize> = discretes
        .iter()
        .map(|s| (s.name.as_str(), s.index))
        .collect();

    // A block unknown's identifier and first guess (context 1.4).
    let starts: HashMap<&str, f64> = dae
        .variables
        .iter()
        .filter_map(|v| v.start_value.map(|s| (v.name.as_str(), s)))
        .collect();
    let nominals: HashMap<&str, f64> = dae
        .variables
        .iter()
        .filter_map(|v| {
            v.nominal
                .filter(|n| n.is_finite() && *n != 0.0)
                .map(|n| (v.name.as_str(), n.abs()))
        })
        .collect();
    let nominal_of = |unknown: &str| -> f64 { nominals.get(unknown).copied().unwrap_or(1.0) };
    let unknown_ident = |unknown: &str| -> (String, f64) {
        match derivative_name(unknown, &idents) {
            Some(state) => (
                format!("der_{}", idents.get(state).map_or(state, |s| s.as_str())),
                0.0,
            ),
            None => (
                idents
                    .get(unknown)
                    .cloned()
                    .unwrap_or_else(|| unknown.to_owned()),
                starts.get(unknown).copied().unwrap_or(0.0),
            ),
        }
    };
    let mut assignments = Vec::new();
    let mut blocks = Vec::new();
    let mut explicit = true;
    for b in &dae.blocks {
        match b {
            dae::Block::Solved {
                unknown,
                equation,
                solution,
            } => {
                let span = dae.equations[*equation].span;
                let lhs = match derivative_name(unknown, &idents) {
                    Some(state) => Expr::Der {
                        name: state.to_owned(),
                        ident: format!("der_{}", idents.get(state).map_or(state, |s| s.as_str())),
                    },
                    None => Expr::Var {
                        name: unknown.clone(),
                        ident: idents
                            .get(unknown.as_str())
                            .cloned()
                            .unwrap_or_else(|| unknown.clone()),
                    },
                };
                let (ident, guess) = unknown_ident(unknown);
                blocks.push(BlockInfo {
                    index: blocks.len(),
                    kind: "solved",
                    unknowns: vec![unknown.clone()],
                    equations: vec![*equation],
                    assignment: Some(assignments.len()),
                    lhs: Some(ev(lhs)),
                    unknown_idents: vec![ident],
                    guesses: vec![guess],
                    nominals: vec![nominal_of(unknown)],
                    torn: Vec::new(),
                    residual_equations: Vec::new(),
                    tangents: None,
                });
                let value = ev(conv(solution, span)?);
                // A dummy derivative of index reduction is a variable of
                // its own named `der(x)`: an algebraic, not `der(x)` of a
                // state.
                if let Some(state) = derivative_name(unknown, &idents) {
                    let index = state_index.get(state).copied();
                    assignments.push(Assignment {
                        kind: "state_derivative",
                        name: unknown.clone(),
                        ident: format!("der_{}", idents[state]),
                        state_index: index,
                        value,
                        depends: Vec::new(),
                        tangent: None,
                        span: span.into(),
                    });
                } else {
                    assignments.push(Assignment {
                        kind: "algebraic",
                        name: unknown.clone(),
                        ident: idents
                            .get(unknown.as_str())
                            .cloned()
                            .unwrap_or_else(|| unknown.clone()),
                        state_index: None,
                        value,
                        depends: Vec::new(),
                        tangent: None,
                        span: span.into(),
                    });
                }
            }
            dae::Block::Implicit {
                equations,
                unknowns,
                torn,
            } => {
                let (unknown_idents, guesses) = unknowns.iter().map(|u| unknown_ident(u)).unzip();
                let mut torn_info = Vec::new();
                for t in torn {
                    let span = dae.equations[t.equation].span;
                    torn_info.push(TornInfo {
                        name: t.unknown.clone(),
                        ident: unknown_ident(&t.unknown).0,
                        value: ev(conv(&t.solution, span)?),
                    });
                }
                blocks.push(BlockInfo {
                    index: blocks.len(),
                    kind: "implicit",
                    unknowns: unknowns.clone(),
                    equations: equations.clone(),
                    assignment: None,
                    lhs: None,
                    unknown_idents,
                    guesses,
                    nominals: unknowns.iter().map(|u| nominal_of(u)).collect(),
                    torn: torn_info,
                    residual_equations: equations
                        .iter()
                        .copied()
                        .filter(|k| !torn.iter().any(|t| t.equation == *k))
                        .collect(),
                    tangents: None,
                });
                explicit = false;
            }
        }
    }
    // Dependencies: the states and inputs each assignment reads, through
    // the algebraics assigned before it (causal order).
    {
        let known: HashMap<&str, Dependency> = states
            .iter()
            .map(|v| ("state", v))
            .chain(inputs.iter().map(|v| ("input", v)))
            .map(|(role, v)| {
                (
                    v.name.as_str(),
                    Dependency {
                        role,
                        index: v.index,
                        name: v.name.clone(),
                    },
                )
            })
            .collect();
        let mut through: HashMap<String, std::collections::BTreeSet<Dependency>> = HashMap::new();
        for a in &mut assignments {
            let mut deps = std::collections::BTreeSet::new();
            a.value.0.walk(&mut |e| {
                if let Expr::Var { name, .. } = e {
                    if let Some(d) = known.get(name.as_str()) {
                        deps.insert(d.clone());
                    } else if let Some(ds) = through.get(name) {
                        deps.extend(ds.iter().cloned());
                    }
                }
            });
            a.depends = deps.iter().cloned().collect();
            a.depends.sort_by_key(|d| (d.role != "state", d.index));
            if a.kind == "algebraic" {
                through.insert(a.name.clone(), deps);
            }
        }
    }
    // Forward mode (1.6): each assignment's tangent along the states and
    // inputs, through the earlier assignments; none of them when one has
    // no derivative here or the model is not explicit.
    let directional_derivatives = explicit && {
        let mut with: HashSet<String> = states
            .iter()
            .chain(inputs.iter())
            .map(|v| v.ident.clone())
            .collect();
        match chain_tangents(
            assignments.iter().map(|a| (&a.value, a.ident.as_str())),
            &mut with,
        ) {
            Some(tangents) => {
                for (a, t) in assignments.iter_mut().zip(tangents) {
                    a.tangent = t;
                }
                true
            }
            None => false,
        }
    };
    let derivatives = if explicit {
        states.iter().map(|s| format!("der_{}", s.ident)).collect()
    } else {
        Vec::new()
    };

    let residual = |i: usize, e: &dae::Equation| -> Result<Residual, Untranslatable> {
        let lhs = conv(&e.lhs, e.span)?;
        let rhs = conv(&e.rhs, e.span)?;
        let residual = match &rhs {
            Expr::Number { value } if *value == 0.0 => lhs.clone(),
            _ => Expr::Binary {
                bin: expr::Bin::Sub,
                lhs: Box::new(lhs.clone()),
                rhs: Box::new(rhs.clone()),
            },
        };
        let discrete_index = match &lhs {
            Expr::Var { name, .. } => discrete_index.get(name.as_str()).copied(),
            _ => None,
        };
        Ok(Residual {
            index: i,
            lhs: ev(lhs),
            rhs: ev(rhs),
            residual: ev(residual),
            discrete_index,
            span: e.span.into(),
        })
    };
    let residuals = dae
        .equations
        .iter()
        .enumerate()
        .map(|(i, e)| residual(i, e))
        .collect::<Result<Vec<_>, _>>()?;
    let initial_equations = dae
        .initial_equations
        .iter()
        .enumerate()
        .map(|(i, e)| residual(i, e))
        .collect::<Result<Vec<_>, _>>()?;
    let discrete_equations = dae
        .discrete_equations
        .iter()
        .enumerate()
        .map(|(i, e)| residual(i, e))
        .collect::<Result<Vec<_>, _>>()?;

    // The names whose values change only at events (1.13 `time_event`).
    let event_constant: HashSet<&str> = parameters
        .iter()
        .chain(&constants)
        .chain(&discretes)
        .map(|v| v.name.as_str())
        .collect();
    let changes_only_at_events =
        |e: &Expr| reads_only_names(e, &|n| event_constant.contains(n), true);
    let mut zero_crossings = Vec::new();
    for (i, z) in dae.zero_crossings.iter().enumerate() {
        let Some((op, a, b)) = relation_op(&z.relation) else {
            return Err(Untranslatable {
                what: format!("the event relation `{}`", z.relation),
                span: z.span,
            });
        };
        let (lhs, rhs) = (conv(a, z.span)?, conv(b, z.span)?);
        let indicator = Expr::Binary {
            bin: expr::Bin::Sub,
            lhs: Box::new(lhs.clone()),
            rhs: Box::new(rhs.clone()),
        };
        let time_event = match (&lhs, &rhs) {
            (Expr::Time, other) | (other, Expr::Time) if changes_only_at_events(other) => {
                Some(ev(other.clone()))
            }
            _ => None,
        };
        zero_crossings.push(ZeroCrossing {
            index: i,
            relation: ev(conv(&z.relation, z.span)?),
            indicator: ev(indicator),
            time_event,
            lhs: ev(lhs),
            rhs: ev(rhs),
            op,
            span: z.span.into(),
        });
    }

    let mut whens = Vec::new();
    for (i, w) in dae.whens.iter().enumerate() {
        let mut branches = Vec::new();
        for b in &w.branches {
            let zero_crossing = dae
                .zero_crossings
                .iter()
                .position(|z| z.relation == b.condition);
            let mut actions = Vec::new();
            for a in &b.actions {
                actions.push(match a {
                    dae::WhenAction::Assign {
                        target,
                        value,
                        span,
                    } => WhenAction {
                        kind: "assign",
                        target: Some(target.clone()),
                        target_ident: idents.get(target).cloned(),
                        state_index: None,
                        discrete_index: discrete_index.get(target.as_str()).copied(),
                        value: Some(ev(conv(value, *span)?)),
                        message: None,
                        span: (*span).into(),
                    },
                    dae::WhenAction::Reinit { state, value, span } => WhenAction {
                        kind: "reinit",
                        target: Some(state.clone()),
                        target_ident: idents.get(state).cloned(),
                        state_index: state_index.get(state.as_str()).copied(),
                        discrete_index: None,
                        value: Some(ev(conv(value, *span)?)),
                        message: None,
                        span: (*span).into(),
                    },
                    dae::WhenAction::Terminate { message, span } => WhenAction {
                        kind: "terminate",
                        target: None,
                        target_ident: None,
                        state_index: None,
                        discrete_index: None,
                        value: None,
                        message: Some(message.clone()),
                        span: (*span).into(),
                    },
                    dae::WhenAction::Assert {
                        condition,
                        message,
                        span,
                        ..
                    } => WhenAction {
                        kind: "assert",
                        target: None,
                        target_ident: None,
                        state_index: None,
                        discrete_index: None,
                        value: Some(ev(conv(condition, *span)?)),
                        message: Some(message.clone()),
                        span: (*span).into(),
                    },
                });
            }
            let reset = if actions.iter().all(|a| a.kind == "reinit") {
                let mut r: Vec<ExprValue> = states
                    .iter()
                    .map(|s| {
                        ev(Expr::Var {
                            name: s.name.clone(),
                            ident: s.ident.clone(),
                        })
                    })
                    .collect();
                for a in &actions {
                    if let (Some(i), Some(v)) = (a.state_index, &a.value) {
                        r[i] = v.clone();
                    }
                }
                Some(r)
            } else {
                None
            };
            branches.push(WhenBranch {
                condition: ev(conv(&b.condition, b.span)?),
                zero_crossing,
                actions,
                reset,
                uses_initial: calls(&b.condition, "initial"),
                span: b.span.into(),
            });
        }
        whens.push(When {
            index: i,
            branches,
            span: w.span.into(),
        });
    }

    let mut samples = Vec::new();
    for (i, smp) in dae.samples.iter().enumerate() {
        let args = match &smp.call {
            flat::Expr::Call { arguments, .. } if arguments.len() == 2 => Some((
                conv(&arguments[0], smp.span)?,
                conv(&arguments[1], smp.span)?,
            )),
            _ => None,
        };
        let (start, interval) = args.unwrap_or((
            Expr::Number { value: smp.start },
            Expr::Number {
                value: smp.interval,
            },
        ));
        samples.push(SampleInfo {
            index: i,
            start: ev(start),
            interval: ev(interval),
            start_value: smp.start,
            interval_value: smp.interval,
            span: smp.span.into(),
        });
    }

    let mut features: Vec<&'static str> = Vec::new();
    for f in Feature::ALL {
        if uses.iter().any(|u| u.feature == *f) {
            features.push(f.key());
        }
    }
    // Every expression the continuous and event parts evaluate.
    let visit_model = |see: &mut dyn FnMut(&ExprValue)| {
        assignments.iter().for_each(|a| see(&a.value));
        residuals.iter().for_each(|r| see(&r.residual));
        zero_crossings.iter().for_each(|z| see(&z.indicator));
        for w in &whens {
            for b in &w.branches {
                see(&b.condition);
                b.actions
                    .iter()
                    .filter_map(|a| a.value.as_ref())
                    .for_each(&mut *see);
            }
        }
    };
    let mut uses_time = false;
    visit_model(&mut |e| e.0.walk(&mut |x| uses_time |= *x == Expr::Time));
    let pre_algebraics = {
        let mut read: HashSet<String> = HashSet::new();
        let mut see = |e: &ExprValue| {
            e.0.walk(&mut |x| {
                if let Expr::Pre { name, .. } = x {
                    read.insert(name.clone());
                }
            })
        };
        visit_model(&mut see);
        discrete_equations.iter().for_each(|r| see(&r.residual));
        initial_equations.iter().for_each(|r| see(&r.residual));
        algebraics
            .iter()
            .filter(|v| read.contains(&v.name))
            .map(|v| v.index)
            .collect()
    };
    // Initial equations `v = e` or `pre(v) = e` of a discrete `v` that is
    // not fixed (1.7): `v` (and its pre value) takes `e`'s value at the
    // initialization (MLS 8.6), as causa-dae decided them for every
    // consumer (`Initialization::discrete_equations`).
    let initial_discretes = {
        let mut out: Vec<InitialDiscrete> = Vec::new();
        for i in &dae.initialization.discrete_equations {
            let (Some(e), Some(&index)) = (
                dae.initial_equations.get(i.equation),
                discrete_index.get(i.variable.as_str()),
            ) else {
                continue;
            };
            let b = if i.value_on_left { &e.lhs } else { &e.rhs };
            out.push(InitialDiscrete {
                equation: i.equation,
                discrete_index: index,
                value: ev(conv(b, e.span)?),
            });
        }
        out
    };
    let initial_blocks = {
        let algebraic_at: HashMap<&str, usize> = algebraics
            .iter()
            .map(|v| (v.name.as_str(), v.index))
            .collect();
        dae.initialization
            .blocks
            .iter()
            .map(|b| {
                let mut out = InitialBlock {
                    residuals: Vec::new(),
                    initial_equations: Vec::new(),
                    states: Vec::new(),
                    derivatives: Vec::new(),
                    algebraics: Vec::new(),
                };
                for e in &b.equations {
                    match *e {
                        dae::InitEquation::Model(q) => out.residuals.push(q),
                        dae::InitEquation::Initial(k) => out.initial_equations.push(k),
                    }
                }
                for u in &b.unknowns {
                    // A state's derivative first; a dummy derivative is an
                    // algebraic named `der(x)` (x not a state).
                    if let Some(&i) = u
                        .strip_prefix("der(")
                        .and_then(|u| u.strip_suffix(')'))
                        .and_then(|x| state_index.get(x))
                    {
                        out.derivatives.push(i);
                    } else if let Some(&i) = state_index.get(u.as_str()) {
                        out.states.push(i);
                    } else if let Some(&i) = algebraic_at.get(u.as_str()) {
                        out.algebraics.push(i);
                    }
                }
                out
            })
            .collect()
    };
    let initial_unknowns = if dae.initial_equations.is_empty() {
        Vec::new()
    } else {
        states
            .iter()
            .filter(|v| {
                !dae.initialization.fixed_states.contains(&v.name)
                    && !dae.initialization.defaulted_states.contains(&v.name)
            })
            .map(|v| v.index)
            .collect()
    };
    // The residual form (1.5): the iterated unknowns of the implicit
    // blocks that are algebraics (a state's derivative is read from
    // `xdot`), in the order of `algebraics`; and the states whose
    // derivative no block solves or tears.
    let (residual_unknowns, xdot_states) = {
        let mut iterated: HashSet<&str> = HashSet::new();
        let mut computed: HashSet<&str> = HashSet::new();
        for b in &blocks {
            match b.kind {
                "solved" => computed.extend(b.unknowns.iter().map(String::as_str)),
                _ => {
                    computed.extend(b.torn.iter().map(|t| t.name.as_str()));
                    iterated.extend(
                        b.unknowns
                            .iter()
                            .filter(|u| !b.torn.iter().any(|t| &t.name == *u))
                            .map(String::as_str),
                    );
                }
            }
        }
        let unknowns: Vec<usize> = algebraics
            .iter()
            .filter(|v| iterated.contains(v.name.as_str()))
            .map(|v| v.index)
            .collect();
        let xdot: Vec<usize> = states
            .iter()
            .filter(|v| !computed.contains(format!("der({})", v.name).as_str()))
            .map(|v| v.index)
            .collect();
        (unknowns, xdot)
    };
    let delays = {
        let fixed: HashSet<&str> = parameters
            .iter()
            .chain(&constants)
            .map(|v| v.name.as_str())
            .collect();
        // Discretes, parameters, constants, and the algebraics assigned
        // (in causal order) from those alone.
        let mut piecewise: HashSet<&str> = fixed.clone();
        piecewise.extend(discretes.iter().map(|v| v.name.as_str()));
        for a in &assignments {
            if a.kind == "algebraic" && reads_only(&a.value.0, &|n| piecewise.contains(n)) {
                piecewise.insert(a.name.as_str());
            }
        }
        let mut out: Vec<DelayInfo> = Vec::new();
        let mut see = |e: &ExprValue| {
            e.0.walk(&mut |x| {
                if let Expr::Call {
                    function: expr::Builtin::Delay,
                    args,
                } = x
                    && let [v, time, ..] = args.as_slice()
                {
                    let key = expr::print(v, expr::Dialect::Modelica);
                    let k = match out.iter().position(|d| d.key == key) {
                        Some(k) => k,
                        None => {
                            out.push(DelayInfo {
                                index: out.len(),
                                key,
                                value: ExprValue(Arc::new(v.clone())),
                                event_times: Vec::new(),
                            });
                            out.len() - 1
                        }
                    };
                    if reads_only(v, &|n| piecewise.contains(n))
                        && reads_only(time, &|n| fixed.contains(n))
                        && !out[k].event_times.iter().any(|t| *t.0 == *time)
                    {
                        out[k].event_times.push(ExprValue(Arc::new(time.clone())));
                    }
                }
            })
        };
        visit_model(&mut see);
        discrete_equations.iter().for_each(|r| see(&r.residual));
        initial_equations.iter().for_each(|r| see(&r.residual));
        out
    };
    let tables: Vec<TableInfo> = tables
        .objects
        .borrow()
        .iter()
        .enumerate()
        .map(|(k, (c, o))| TableInfo::new(k, c, o))
        .collect();
    block_tangents(&mut blocks, &residuals);
    let discrete_refresh = discrete_refresh(
        &discrete_equations,
        &residuals,
        &initial_equations,
        &whens,
        &discretes,
        &parameters,
        &constants,
    );
    let update_order = update_order(dae, &discrete_index, &algebraics);
    let context = Context {
        update_order,
        discrete_refresh,
        initial_discretes,
        initial_blocks,
        functions,
        tables,
        delays,
        uses_time,
        pre_algebraics,
        residual_unknowns,
        xdot_states,
        context_version: CONTEXT_VERSION,
        causa_version: env!("CARGO_PKG_VERSION"),
        model: ModelInfo {
            name: dae.name.clone(),
            ident: dae.name.replace('.', "_"),
            description: flat.and_then(|f| f.description.clone()),
        },
        target,
        states,
        inputs,
        parameters,
        constants,
        algebraics,
        discretes,
        aliases: dae
            .aliases
            .iter()
            .map(|a| AliasInfo {
                name: a.name.clone(),
                target: a.target.clone(),
                negated: a.negated,
            })
            .collect(),
        explicit,
        directional_derivatives,
        assignments,
        derivatives,
        residuals,
        blocks,
        zero_crossings,
        whens,
        samples,
        initial_unknowns,
        initial_equations,
        discrete_equations,
        experiment: dae.experiment.clone(),
        features,
    };
    Ok(Built { context, uses })
}

/// The discrete equations whose right side reads only other discrete
/// values (or their `pre`), parameters and constants (not `time`, nor
/// `sample`, `delay` or `initial()`, which read it or the run's phase),
/// of a discrete whose
/// previous value nothing reads (no `pre`, `edge` or `change` of it, not in
/// a `when` condition): a friction element's `locked = not free and not
/// (pre(mode) == Forward or startForward or ...)`. The event iteration
/// computes them from the discretes after each pass, before the
/// algebraics of the next one (MLS 8.6: at an event all equations hold
/// together; a pass must not solve the algebraics in a configuration one
/// Boolean computed from the previous pass contradicts), as causa-solve's
/// `discrete_refresh` for `causa simulate` (the same criterion): a clutch
/// whose mode became Stuck, solved as still sliding, chattered between
/// Forward and Backward at `w = 0`. Indices into `discrete_equations`.
fn discrete_refresh(
    discrete_equations: &[Residual],
    residuals: &[Residual],
    initial_equations: &[Residual],
    whens: &[When],
    discretes: &[Var],
    parameters: &[Var],
    constants: &[Var],
) -> Vec<usize> {
    let discrete: HashSet<&str> = discretes.iter().map(|v| v.name.as_str()).collect();
    let parameter: HashSet<&str> = parameters
        .iter()
        .chain(constants)
        .map(|v| v.name.as_str())
        .collect();
    // The variables whose previous value something reads (`edge` and
    // `change` print through `pre`).
    let mut remembered: HashSet<String> = HashSet::new();
    let see = |e: &Expr, all: bool, out: &mut HashSet<String>| {
        e.walk(&mut |x| match x {
            Expr::Pre { name, .. } => {
                out.insert(name.clone());
            }
            Expr::Var { name, .. } if all => {
                out.insert(name.clone());
            }
            _ => {}
        });
    };
    for r in residuals
        .iter()
        .chain(discrete_equations)
        .chain(initial_equations)
    {
        see(&r.lhs.0, false, &mut remembered);
        see(&r.rhs.0, false, &mut remembered);
    }
    for b in whens.iter().flat_map(|w| &w.branches) {
        see(&b.condition.0, true, &mut remembered);
        for a in &b.actions {
            if let Some(v) = &a.value {
                see(&v.0, false, &mut remembered);
            }
        }
    }
    discrete_equations
        .iter()
        .enumerate()
        .filter(|(_, r)| {
            let Expr::Var { name: own, .. } = &*r.lhs.0 else {
                return false;
            };
            if r.discrete_index.is_none() || remembered.contains(own) {
                return false;
            }
            let mut pure = true;
            r.rhs.0.walk(&mut |x| match x {
                Expr::Var { name, .. } | Expr::Pre { name, .. } => {
                    pure &= name != own
                        && (discrete.contains(name.as_str()) || parameter.contains(name.as_str()));
                }
                // Time, and the calls that read it or the run's phase.
                Expr::Time
                | Expr::Der { .. }
                | Expr::Call {
                    function:
                        expr::Builtin::Sample
                        | expr::Builtin::Delay
                        | expr::Builtin::Initial
                        | expr::Builtin::Terminal,
                    ..
                } => pure = false,
                _ => {}
            });
            pure
        })
        .map(|(k, _)| k)
        .collect()
}

/// One piece of the event update (context 1.14 `update_order`): a
/// discrete equation (`kind` "equation", `index` into
/// `discrete_equations`) or a `when` ("when", into `whens`).
#[derive(Debug, Clone, Serialize)]
pub struct UpdateUnit {
    pub kind: &'static str,
    pub index: usize,
}

/// Context 1.14 `update_order`: the order of causa-solve's event update
/// (`update_order` there, which this mirrors), which sorts the discrete equations
/// and the when-equations together by data flow (MLS 8.6, Appendix B: at
/// an event they all hold at once): each piece after the pieces that
/// assign what it reads outside `pre` (a variable a when-equation assigns,
/// one a discrete equation defines), also through the explicitly solved
/// algebraics that depend on a discrete (which the update computes in
/// place); depth-first in source order (the discrete equations, then the
/// when-equations), a dependency cycle keeping the source order. A `when`
/// whose condition reads a discrete another `when` assigns at the same
/// instant so sees its new value, and one that reads its own target
/// (through a discrete equation: a clock's tick that resets its angle)
/// fires from the values before it.
fn update_order(
    dae: &dae::Dae,
    discrete_index: &HashMap<&str, usize>,
    algebraics: &[Var],
) -> Vec<UpdateUnit> {
    // The explicitly solved algebraics that depend (through others) on a
    // discrete, and the order: the DAE's, which causa-solve's event update
    // takes too (`dae::Dae::discrete_dependent`, `dae::Dae::update_order`).
    let algebraic: HashSet<&str> = algebraics.iter().map(|v| v.name.as_str()).collect();
    let inlined = dae.discrete_dependent(&|n| algebraic.contains(n), &|n| {
        discrete_index.contains_key(n)
    });
    dae.update_order(&inlined)
        .into_iter()
        .map(|piece| match piece {
            dae::UpdatePiece::Equation(index) => UpdateUnit {
                kind: "equation",
                index,
            },
            dae::UpdatePiece::When(index) => UpdateUnit {
                kind: "when",
                index,
            },
        })
        .collect()
}
