//! The Solver IR: a solver-ready hybrid model whose equations are flat,
//! straight-line register programs.
//!
//! Input: produced by the DAE → Solve lowering (`causa-solve`, not written
//! yet) from a DAE of index ≤ 1, or built by hand in tests. Output: read by
//! `causa-sim` (interpreter, Cranelift JIT, forward-mode AD, integrators)
//! and by code generators that want scalar code.
//!
//! # Programs
//!
//! A [`Program`] is a tape of [`Inst`]s in static single assignment form:
//! instruction `i` defines register `Reg(i)` (f64), and may only read
//! registers defined before it. There are no jumps: `if` expressions become
//! [`Op::Select`], so every program is one basic block. Inputs are read with
//! [`Op::Load`] from named slots ([`Slot`]): time `t`, states `x`, state
//! derivatives `xdot`, algebraics `y`, parameters `p`, discrete values `d`,
//! and the tangent slots `dx`, `dxdot`, `dy` used by Jacobian-vector
//! programs. Results are written with [`Op::Store`] into the program's output
//! vector of length [`Program::n_out`]. Booleans are `0.0`/`1.0`.
//!
//! # The model
//!
//! A [`Model`] holds the variables (Modelica names, start and nominal
//! values), and these programs:
//!
//! - [`Model::ode`]: explicit form, `xdot = f(t, x, p, d)` and the
//!   algebraic outputs `y = g(t, x, p, d)`; and/or
//! - [`Model::dae`]: linear-implicit residual form over the unknowns
//!   `u = [x; y]`, `F(t, x, xdot, y, p, d) = 0`. Differential rows are affine
//!   in `xdot` with a constant coefficient (the mass matrix `∂F/∂xdot`);
//!   algebraic rows do not read `xdot`. Index ≤ 1: `∂F/∂[xdot, y]` is
//!   regular on the consistent manifold.
//! - [`Model::zero_crossings`]: functions `z(t, x, y, p, d)` whose sign
//!   changes are state events (MLS 8.5).
//! - [`Model::time_events`]: `sample(start, interval)` schedules (MLS 16.5.2
//!   / 3.7.5) whose instants are hit exactly.
//! - [`Model::update`]: the event update, run at every event instant until
//!   a fixed point (MLS 8.6 event iteration): it reads `pre` values from the
//!   `d` slot and the current continuous values, and writes the new states
//!   (reinit, MLS 8.3.6; rows that are not reinitialised copy `x`) followed
//!   by the new discrete values: output `i < n_states` is `x[i]`, output
//!   `n_states + j` is `d[j]`.
//! - [`Model::outputs`]: extra recorded signals (e.g. `der(x)`), named in
//!   [`Model::output_names`].
//!
//! # Lowering contract (DAE → Solve)
//!
//! Each scalar equation becomes one `Store` (the residual or right-hand
//! side). A `when` condition `c` becomes a discrete Boolean `d[k] = c` in the
//! update program; the body is guarded by `c and not pre(c)` (edge) through
//! `Select`. A relation in continuous equations that generates events
//! (MLS 8.5) is a [`Op::Compare`] with [`Relation::Event`] naming the zero
//! crossing `a - b` that locates its switching; `noEvent(...)` relations use
//! [`Relation::NoEvent`]. Every instruction carries the span of the equation
//! or expression it came from, so a solver failure can point at the source.
//!
//! Invariants:
//! - Plain data; the only logic is read-only traversal and printing.
//! - Registers are defined before use, and a `Store` index is `< n_out`.
//! - `Display` is deterministic (floats print with Rust's shortest
//!   round-trip form), for snapshots.

use causa_base::Span;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A register: the value defined by instruction number `.0` of a program.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Reg(pub u32);

/// An input vector of a program.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Slot {
    /// Time; the only index is 0.
    Time,
    /// States `x`.
    X,
    /// State derivatives `xdot` (residual form only).
    Xdot,
    /// Algebraic variables `y`.
    Y,
    /// Parameters `p`.
    P,
    /// Discrete values `d` (in the update program: their `pre` values).
    D,
    /// Tangent of `x` (Jacobian-vector programs).
    DX,
    /// Tangent of `xdot`.
    DXdot,
    /// Tangent of `y`.
    DY,
}

impl Slot {
    pub const ALL: [Slot; 9] = [
        Slot::Time,
        Slot::X,
        Slot::Xdot,
        Slot::Y,
        Slot::P,
        Slot::D,
        Slot::DX,
        Slot::DXdot,
        Slot::DY,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Slot::Time => "t",
            Slot::X => "x",
            Slot::Xdot => "xdot",
            Slot::Y => "y",
            Slot::P => "p",
            Slot::D => "d",
            Slot::DX => "dx",
            Slot::DXdot => "dxdot",
            Slot::DY => "dy",
        }
    }

    /// Position in [`Slot::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One-argument operations. Semantics follow MLS 3.7.1 (`abs`, `sign`,
/// `sqrt`, `integer`, `floor`, `ceil`) and 3.7.3 (elementary functions).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum UnaryOp {
    Neg,
    /// Logical not on `0.0`/`1.0`.
    Not,
    Abs,
    /// `sign(x)`: -1, 0 or 1 (MLS 3.7.1).
    Sign,
    Sqrt,
    /// `floor(x)` (also `integer(x)`, MLS 3.7.1).
    Floor,
    Ceil,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Log,
    Log10,
}

impl UnaryOp {
    /// The operation of a one-argument builtin function (MLS 3.7), by name.
    pub fn of_builtin(function: &str) -> Option<UnaryOp> {
        Some(match function {
            "abs" => UnaryOp::Abs,
            "sign" => UnaryOp::Sign,
            "sqrt" => UnaryOp::Sqrt,
            "floor" | "integer" => UnaryOp::Floor,
            "ceil" => UnaryOp::Ceil,
            "sin" => UnaryOp::Sin,
            "cos" => UnaryOp::Cos,
            "tan" => UnaryOp::Tan,
            "asin" => UnaryOp::Asin,
            "acos" => UnaryOp::Acos,
            "atan" => UnaryOp::Atan,
            "sinh" => UnaryOp::Sinh,
            "cosh" => UnaryOp::Cosh,
            "tanh" => UnaryOp::Tanh,
            "exp" => UnaryOp::Exp,
            "log" => UnaryOp::Log,
            "log10" => UnaryOp::Log10,
            _ => return None,
        })
    }

    pub const ALL: [UnaryOp; 19] = [
        UnaryOp::Neg,
        UnaryOp::Not,
        UnaryOp::Abs,
        UnaryOp::Sign,
        UnaryOp::Sqrt,
        UnaryOp::Floor,
        UnaryOp::Ceil,
        UnaryOp::Sin,
        UnaryOp::Cos,
        UnaryOp::Tan,
        UnaryOp::Asin,
        UnaryOp::Acos,
        UnaryOp::Atan,
        UnaryOp::Sinh,
        UnaryOp::Cosh,
        UnaryOp::Tanh,
        UnaryOp::Exp,
        UnaryOp::Log,
        UnaryOp::Log10,
    ];

    pub fn name(self) -> &'static str {
        match self {
            UnaryOp::Neg => "neg",
            UnaryOp::Not => "not",
            UnaryOp::Abs => "abs",
            UnaryOp::Sign => "sign",
            UnaryOp::Sqrt => "sqrt",
            UnaryOp::Floor => "floor",
            UnaryOp::Ceil => "ceil",
            UnaryOp::Sin => "sin",
            UnaryOp::Cos => "cos",
            UnaryOp::Tan => "tan",
            UnaryOp::Asin => "asin",
            UnaryOp::Acos => "acos",
            UnaryOp::Atan => "atan",
            UnaryOp::Sinh => "sinh",
            UnaryOp::Cosh => "cosh",
            UnaryOp::Tanh => "tanh",
            UnaryOp::Exp => "exp",
            UnaryOp::Log => "log",
            UnaryOp::Log10 => "log10",
        }
    }
}

/// Two-argument operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BinaryOp {
    Add,
    Sub,
    Mul,
    Div,
    /// `a ^ b` for real `b` (MLS 3.4).
    Pow,
    /// `atan2(a, b)` (MLS 3.7.3).
    Atan2,
    /// `min(a, b)`: `if a < b then a else b` (MLS 3.7.1).
    Min,
    /// `max(a, b)`: `if a > b then a else b`.
    Max,
    /// `div(a, b)`: `a / b` truncated toward zero (MLS 3.7.1).
    DivTrunc,
    /// `mod(a, b) = a - floor(a / b) * b` (MLS 3.7.1).
    Mod,
    /// `rem(a, b) = a - div(a, b) * b` (MLS 3.7.1).
    Rem,
    /// Logical and on `0.0`/`1.0`.
    And,
    /// Logical or on `0.0`/`1.0`.
    Or,
}

impl BinaryOp {
    /// The operation of a two-argument builtin function (MLS 3.7), by name.
    pub fn of_builtin(function: &str) -> Option<BinaryOp> {
        Some(match function {
            "atan2" => BinaryOp::Atan2,
            "min" => BinaryOp::Min,
            "max" => BinaryOp::Max,
            "div" => BinaryOp::DivTrunc,
            "mod" => BinaryOp::Mod,
            "rem" => BinaryOp::Rem,
            _ => return None,
        })
    }

    pub const ALL: [BinaryOp; 13] = [
        BinaryOp::Add,
        BinaryOp::Sub,
        BinaryOp::Mul,
        BinaryOp::Div,
        BinaryOp::Pow,
        BinaryOp::Atan2,
        BinaryOp::Min,
        BinaryOp::Max,
        BinaryOp::DivTrunc,
        BinaryOp::Mod,
        BinaryOp::Rem,
        BinaryOp::And,
        BinaryOp::Or,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BinaryOp::Add => "add",
            BinaryOp::Sub => "sub",
            BinaryOp::Mul => "mul",
            BinaryOp::Div => "div",
            BinaryOp::Pow => "pow",
            BinaryOp::Atan2 => "atan2",
            BinaryOp::Min => "min",
            BinaryOp::Max => "max",
            BinaryOp::DivTrunc => "div_trunc",
            BinaryOp::Mod => "mod",
            BinaryOp::Rem => "rem",
            BinaryOp::And => "and",
            BinaryOp::Or => "or",
        }
    }
}

/// Relations (MLS 3.5); the result is `1.0` or `0.0`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl CmpOp {
    pub fn name(self) -> &'static str {
        match self {
            CmpOp::Lt => "lt",
            CmpOp::Le => "le",
            CmpOp::Gt => "gt",
            CmpOp::Ge => "ge",
            CmpOp::Eq => "eq",
            CmpOp::Ne => "ne",
        }
    }
}

/// Whether a relation generates events (MLS 8.5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Relation {
    /// Inside `noEvent(...)`, or in a discrete context: no event.
    NoEvent,
    /// Generates events; its switching is located by zero crossing `.0` of
    /// [`Model::zero_crossings`].
    Event(u32),
}

/// The operation of one instruction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Op {
    Const(f64),
    /// Read element `index` of an input slot.
    Load {
        slot: Slot,
        index: u32,
    },
    /// Write a register to output `index`. Defines no useful register (its
    /// register holds the stored value).
    Store {
        index: u32,
        src: Reg,
    },
    Unary(UnaryOp, Reg),
    Binary(BinaryOp, Reg, Reg),
    /// `a ^ n` for an integer exponent.
    PowI(Reg, i32),
    Compare {
        op: CmpOp,
        a: Reg,
        b: Reg,
        relation: Relation,
    },
    /// `if cond <> 0 then a else b`.
    Select {
        cond: Reg,
        a: Reg,
        b: Reg,
    },
    /// A call of [`Model::functions`]`[function]` with scalar arguments and a
    /// scalar result.
    Call {
        function: u32,
        args: Vec<Reg>,
    },
}

/// One instruction: an operation and, where derived from source, its span.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inst {
    pub op: Op,
    pub span: Option<Span>,
}

/// Whether a call of `functions[f]` must run even when its result is
/// unused (see [`Model::call_has_effects`]).
pub fn call_has_effects(functions: &[FunctionRef], compiled: &[Function], f: u32) -> bool {
    let Some(r) = functions.get(f as usize) else {
        return true;
    };
    match split_callable(&r.name) {
        Some((name, _)) => compiled
            .iter()
            .find(|c| c.name == name)
            .is_none_or(|c| c.impure),
        None => true,
    }
}

/// A straight-line SSA program (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Program {
    /// What the program computes (`rhs`, `residual`, `zero_crossings`...).
    pub name: String,
    pub insts: Vec<Inst>,
    /// Length of the output vector.
    pub n_out: u32,
}

impl Program {
    pub fn new(name: impl Into<String>, n_out: u32) -> Program {
        Program {
            name: name.into(),
            insts: Vec::new(),
            n_out,
        }
    }

    /// The largest index read from each slot plus one (0 when unread), in
    /// the order of [`Slot::ALL`].
    pub fn slot_extents(&self) -> [u32; 9] {
        let mut extents = [0; 9];
        for inst in &self.insts {
            if let Op::Load { slot, index } = inst.op {
                let e = &mut extents[slot.index()];
                *e = (*e).max(index + 1);
            }
        }
        extents
    }

    /// Whether any instruction reads `slot`.
    pub fn reads(&self, slot: Slot) -> bool {
        self.slot_extents()[slot.index()] > 0
    }

    /// Shares equal values and removes dead code: an instruction that
    /// computes what an earlier one computed (the same operation on the
    /// same registers; a call of a function without effects with the same
    /// arguments) is replaced by it, a `select` on a constant condition by
    /// its branch, `not`/`and`/`or` of constants by their value (a branch
    /// on a condition the parameters decide drops out), then
    /// [`Program::eliminate_dead_code`]. Returns how many instructions
    /// went.
    pub fn optimize(&mut self, keep_call: &dyn Fn(u32) -> bool) -> usize {
        #[derive(PartialEq, Eq, Hash)]
        enum Key {
            Const(u64),
            Load(Slot, u32),
            Unary(UnaryOp, u32),
            Binary(BinaryOp, u32, u32),
            PowI(u32, i32),
            Compare(CmpOp, u32, u32, Relation),
            Select(u32, u32, u32),
            Call(u32, Vec<u32>),
        }
        let n = self.insts.len();
        let mut seen: std::collections::HashMap<Key, u32> = std::collections::HashMap::new();
        // Old register -> new register.
        let mut map: Vec<u32> = Vec::with_capacity(n);
        let mut out: Vec<Inst> = Vec::with_capacity(n);
        let mut constant: Vec<Option<f64>> = Vec::with_capacity(n);
        for inst in std::mem::take(&mut self.insts) {
            let mut op = inst.op;
            op.map_operands(&mut |r| Reg(map[r.0 as usize]));
            let c = |r: &Reg| constant[r.0 as usize];
            let truth = |v: f64| v != 0.0;
            // Folds to an existing register or a constant.
            let folded: Option<Result<u32, f64>> = match &op {
                Op::Select { cond, a, b } => c(cond).map(|v| Ok(if truth(v) { a.0 } else { b.0 })),
                Op::Unary(UnaryOp::Not, a) => c(a).map(|v| Err(if truth(v) { 0.0 } else { 1.0 })),
                Op::Binary(BinaryOp::And, a, b) => match (c(a), c(b)) {
                    (Some(x), Some(y)) => Some(Err(f64::from(u8::from(truth(x) && truth(y))))),
                    (Some(x), None) | (None, Some(x)) if !truth(x) => Some(Err(0.0)),
                    _ => None,
                },
                Op::Binary(BinaryOp::Or, a, b) => match (c(a), c(b)) {
                    (Some(x), Some(y)) => Some(Err(f64::from(u8::from(truth(x) || truth(y))))),
                    (Some(x), None) | (None, Some(x)) if truth(x) => Some(Err(1.0)),
                    _ => None,
                },
                _ => None,
            };
            let op = match folded {
                Some(Ok(r)) => {
                    map.push(r);
                    continue;
                }
                Some(Err(v)) => Op::Const(v),
                None => op,
            };
            let key = match &op {
                Op::Const(v) => Some(Key::Const(v.to_bits())),
                Op::Load { slot, index } => Some(Key::Load(*slot, *index)),
                Op::Store { .. } => None,
                Op::Unary(u, a) => Some(Key::Unary(*u, a.0)),
                Op::Binary(b, x, y) => Some(Key::Binary(*b, x.0, y.0)),
                Op::PowI(a, k) => Some(Key::PowI(a.0, *k)),
                Op::Compare { op, a, b, relation } => Some(Key::Compare(*op, a.0, b.0, *relation)),
                Op::Select { cond, a, b } => Some(Key::Select(cond.0, a.0, b.0)),
                Op::Call { function, args } => (!keep_call(*function))
                    .then(|| Key::Call(*function, args.iter().map(|r| r.0).collect())),
            };
            if let Some(key) = key {
                if let Some(&r) = seen.get(&key) {
                    map.push(r);
                    continue;
                }
                seen.insert(key, out.len() as u32);
            }
            let value = match op {
                Op::Const(v) => Some(v),
                _ => None,
            };
            map.push(out.len() as u32);
            constant.push(value);
            out.push(Inst {
                op,
                span: inst.span,
            });
        }
        let shared = n - out.len();
        self.insts = out;
        shared + self.eliminate_dead_code(keep_call)
    }

    /// Removes the instructions whose values reach no `Store` (dead code:
    /// an unused solved algebraic of a residual program, the primal part a
    /// tangent program does not need, a buffer no output reads), and
    /// renumbers the registers. A `Call` of a function with effects
    /// (`keep_call(function)`) stays even when its result is unused.
    /// Returns how many instructions went.
    pub fn eliminate_dead_code(&mut self, keep_call: &dyn Fn(u32) -> bool) -> usize {
        let n = self.insts.len();
        let mut live = vec![false; n];
        for i in (0..n).rev() {
            let op = &self.insts[i].op;
            if !live[i] {
                live[i] = match op {
                    Op::Store { .. } => true,
                    Op::Call { function, .. } => keep_call(*function),
                    _ => false,
                };
            }
            if live[i] {
                op.for_each_operand(&mut |r| {
                    if let Some(l) = live.get_mut(r.0 as usize) {
                        *l = true;
                    }
                });
            }
        }
        let removed = live.iter().filter(|l| !**l).count();
        if removed == 0 {
            return 0;
        }
        let mut new_index = vec![u32::MAX; n];
        let mut kept = Vec::with_capacity(n - removed);
        for (i, mut inst) in std::mem::take(&mut self.insts).into_iter().enumerate() {
            if !live[i] {
                continue;
            }
            inst.op.map_operands(&mut |r| Reg(new_index[r.0 as usize]));
            new_index[i] = kept.len() as u32;
            kept.push(inst);
        }
        self.insts = kept;
        removed
    }
}

impl Op {
    /// Calls `f` on every register the operation reads.
    pub fn for_each_operand(&self, f: &mut dyn FnMut(Reg)) {
        match self {
            Op::Const(_) | Op::Load { .. } => {}
            Op::Store { src, .. } => f(*src),
            Op::Unary(_, a) | Op::PowI(a, _) => f(*a),
            Op::Binary(_, a, b) | Op::Compare { a, b, .. } => {
                f(*a);
                f(*b);
            }
            Op::Select { cond, a, b } => {
                f(*cond);
                f(*a);
                f(*b);
            }
            Op::Call { args, .. } => args.iter().for_each(|a| f(*a)),
        }
    }

    /// Replaces every register the operation reads by `f` of it.
    pub fn map_operands(&mut self, f: &mut dyn FnMut(Reg) -> Reg) {
        match self {
            Op::Const(_) | Op::Load { .. } => {}
            Op::Store { src, .. } => *src = f(*src),
            Op::Unary(_, a) | Op::PowI(a, _) => *a = f(*a),
            Op::Binary(_, a, b) | Op::Compare { a, b, .. } => {
                *a = f(*a);
                *b = f(*b);
            }
            Op::Select { cond, a, b } => {
                *cond = f(*cond);
                *a = f(*a);
                *b = f(*b);
            }
            Op::Call { args, .. } => args.iter_mut().for_each(|a| *a = f(*a)),
        }
    }
}

/// How a variable is known to the solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variable {
    /// The Modelica name (`inertia1.w`, `a[2].b`).
    pub name: String,
    /// Start value (states, algebraics, discretes) or value (parameters).
    pub start: f64,
    /// Scale for error control (MLS 4.9 `nominal`), 1 when not given.
    pub nominal: f64,
    pub span: Option<Span>,
}

/// The explicit ODE form.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OdeForm {
    /// `xdot = f(t, x, p, d)`: `n_out == n_states`; reads no `xdot`, `y`.
    pub rhs: Program,
    /// `y = g(t, x, p, d)`: `n_out == n_algebraics`; reads no `xdot`, `y`.
    pub algebraics: Program,
}

/// The linear-implicit residual form over `u = [x; y_r]`.
///
/// `y_r` is either every algebraic variable (`solved_algebraics: None`),
/// or only the first `n_residual_algebraics` of them: the unknowns of the
/// algebraic loops (implicit BLT blocks). The others are computed inside
/// the programs from `x`, `y_r` and the derivatives, in BLT order, and
/// `solved_algebraics` gives all of them for zero crossings, the event
/// update, the outputs and the results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DaeForm {
    /// `F(t, x, xdot, y_r, p, d)`: `n_out == n_states + len(y_r)`.
    pub residual: Program,
    /// Per residual row: `true` if the row is differential (reads `xdot`).
    pub differential: Vec<bool>,
    /// `len(y_r)` when it is not every algebraic: `y_r` is the first
    /// `n_residual_algebraics` algebraics of the model.
    #[serde(default)]
    pub n_residual_algebraics: Option<u32>,
    /// `y = g(t, x, xdot, y_r, p, d)`, every algebraic (`n_out ==
    /// n_algebraics`), when `y_r` is not all of them.
    #[serde(default)]
    pub solved_algebraics: Option<Program>,
    /// Per unknown of `y_r` (empty: none): `true` where it is a time
    /// derivative, a dummy derivative `der(x)` of index reduction or
    /// `$der.x`, a state's derivative solved inside an algebraic loop. An
    /// integrator's local error estimate does not control such an unknown:
    /// it is the derivative of values the method only knows to the
    /// tolerance, so its error is theirs divided by the step size and does
    /// not shrink with the step. It is left out of the error test, as the
    /// derivatives of the states are (IDA's `suppressalg` for these).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub derivative_unknowns: Vec<bool>,
}

impl DaeForm {
    /// `len(y_r)` for a model with `n_algebraics` algebraics.
    pub fn n_residual(&self, n_algebraics: usize) -> usize {
        self.n_residual_algebraics
            .map_or(n_algebraics, |n| n as usize)
    }
}

/// The part of the initialization (MLS 8.6) that start values and
/// `state = f(parameters)` equations do not settle: residuals of the
/// initial equations, read with the derived values of `x` (`y` and
/// `xdot` as the integration sees them), that the simulator drives to
/// zero by varying the states listed in `free`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitSystem {
    /// `n_out == free.len()`; reads `x`, `xdot`, `y`, `p`, `d`, `t`.
    pub residual: Program,
    /// Indices of the states the initialization solves for.
    pub free: Vec<u32>,
    /// The whole initialization system, for when solving over `free` alone
    /// fails: rows `F(t, x, xdot, y)` (every continuous equation, all
    /// algebraics read from `y`) and the initial residuals, over the free
    /// states, `xdot` and `y` (`n_out = nx + ny + free.len()`). It reads
    /// the homotopy parameter λ from `y[ny]`: `homotopy(actual,
    /// simplified)` is `simplified + λ (actual - simplified)` there (MLS
    /// 3.7.4.4).
    #[serde(default)]
    pub whole: Option<Program>,
    /// Whether `whole` calls `homotopy` (its λ matters).
    #[serde(default)]
    pub homotopy: bool,
    /// The BLT of the whole system (dependencies first): rows of `whole`
    /// and the unknowns (`[x_free; xdot; y]` positions) each block solves.
    /// Empty: solved at once.
    #[serde(default)]
    pub whole_blocks: Vec<InitBlock>,
}

/// One block of [`InitSystem::whole`]'s BLT.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitBlock {
    pub rows: Vec<u32>,
    pub cols: Vec<u32>,
}

/// The values initial equations give discrete variables (`v = e`,
/// `pre(v) = e`, MLS 8.6) where `e` is known only at initialization:
/// evaluated once before the initialization system is solved, so the
/// continuous initial equations see them; the event update gives them again
/// at the initial event, from the initialized states.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitialDiscretes {
    /// `n_out == slots.len()`; reads `x`, `p`, `d`, `t`.
    pub program: Program,
    /// The discrete slot each output sets.
    pub slots: Vec<u32>,
}

/// Initial equations left out of an over-determined initialization: each
/// must hold at its solution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitialChecks {
    /// Outputs `2k` and `2k + 1`: the two sides of check `k`; reads `x`,
    /// `xdot`, `y`, `p`, `d`, `t` as [`InitSystem::residual`].
    pub program: Program,
    /// Per check, the equation's span.
    pub spans: Vec<Option<Span>>,
}

/// `sample(start, interval)`: events at `start + k * interval`, `k ≥ 0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeEvent {
    pub start: f64,
    /// `None` for a single event at `start` (e.g. `time >= T`).
    pub interval: Option<f64>,
    /// A discrete variable the simulator sets to `1.0` for the first pass
    /// of the event iteration at this schedule's instants and to `0.0`
    /// otherwise, so it reads as `edge(sample(start, interval))`
    /// (MLS 16.5.2 / 3.7.5): a `when sample(...)` body guarded by it runs
    /// once per instant.
    pub indicator: Option<u32>,
    pub span: Option<Span>,
}

/// A function the programs call by index, resolved by name by the
/// simulator's registry (builtin or external).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FunctionRef {
    pub name: String,
    pub arity: u32,
    pub span: Option<Span>,
}

/// A constant argument of an external-object constructor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ExtValue {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    String(String),
    /// A Real or Integer array, row-major.
    Array {
        dims: Vec<usize>,
        data: Vec<f64>,
    },
}

impl ExtValue {
    /// The value of a literal argument (a number, Boolean, String, or a
    /// rectangular array of numbers) of an external-object constructor.
    pub fn from_literal(e: &crate::flat::Expr) -> Result<ExtValue, String> {
        use crate::flat::Expr;
        fn flatten(e: &Expr, out: &mut Vec<f64>) -> Result<(), String> {
            match e {
                Expr::Array(items) => items.iter().try_for_each(|i| flatten(i, out)),
                Expr::Real(x) => {
                    out.push(*x);
                    Ok(())
                }
                Expr::Integer(i) => {
                    out.push(*i as f64);
                    Ok(())
                }
                other => Err(format!("`{other}` in an external object's array")),
            }
        }
        Ok(match e {
            Expr::Real(x) => ExtValue::Real(*x),
            Expr::Integer(i) => ExtValue::Integer(*i),
            Expr::Bool(b) => ExtValue::Boolean(*b),
            Expr::String(s) => ExtValue::String(s.clone()),
            Expr::Array(_) => {
                let mut dims = Vec::new();
                let mut level = e;
                while let Expr::Array(items) = level {
                    dims.push(items.len());
                    match items.first() {
                        Some(first) => level = first,
                        None => break,
                    }
                }
                let mut data = Vec::new();
                flatten(e, &mut data)?;
                ExtValue::Array { dims, data }
            }
            other => return Err(format!("`{other}` is not a constant")),
        })
    }
}

/// An external object (MLS 12.9.7) the programs use, e.g. a table: the
/// external (C) name of its constructor and that call's arguments, with
/// any file it read already inlined. Programs pass object `k` to
/// [`Op::Call`] as the constant `k + 1`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExternalObject {
    pub constructor: String,
    pub arguments: Vec<ExtValue>,
    pub span: Option<Span>,
}

/// An expression of a compiled function's body: a tree over the
/// function's variables (`Var(k)`, f64; Booleans are `0.0`/`1.0`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum FnExpr {
    Const(f64),
    Var(u32),
    Unary(UnaryOp, Box<FnExpr>),
    Binary(BinaryOp, Box<FnExpr>, Box<FnExpr>),
    PowI(Box<FnExpr>, i32),
    /// A relation; relations in functions generate no events.
    Compare(CmpOp, Box<FnExpr>, Box<FnExpr>),
    /// `if c <> 0 then a else b`.
    Select(Box<FnExpr>, Box<FnExpr>, Box<FnExpr>),
    /// A call of a scalar function by the name the simulator resolves: a
    /// builtin, an external function, or a callable of another compiled
    /// function ([`Function::callable`]).
    Call {
        function: String,
        args: Vec<FnExpr>,
    },
    /// `items[index]` for a 1-based `index` known only during simulation
    /// (an array element, row-major); out of range is an error.
    Index {
        index: Box<FnExpr>,
        items: Vec<FnExpr>,
    },
}

/// A statement of a compiled function's body (MLS 11.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum FnStmt {
    /// `var := value`.
    Assign { var: u32, value: FnExpr },
    /// `vars[index] := value` for a 1-based `index` known only during
    /// simulation; out of range is an error.
    AssignIndex {
        index: FnExpr,
        vars: Vec<u32>,
        value: FnExpr,
    },
    /// The first branch whose condition is non-zero runs, else `else_body`.
    If {
        branches: Vec<(FnExpr, Vec<FnStmt>)>,
        else_body: Vec<FnStmt>,
    },
    /// Runs `body` while `condition` is non-zero (re-evaluated each time).
    While {
        condition: FnExpr,
        body: Vec<FnStmt>,
    },
    /// `for var in start:step:stop loop body end for`, the range evaluated
    /// once before the first iteration (MLS 11.2.2.1).
    For {
        var: u32,
        start: FnExpr,
        step: FnExpr,
        stop: FnExpr,
        body: Vec<FnStmt>,
    },
    /// Leaves the innermost `While`/`For`.
    Break,
    /// Leaves the function; its outputs are the variables' current values.
    Return,
    /// An error with `message` when `condition` is zero (MLS 8.3.7).
    Assert {
        condition: FnExpr,
        message: String,
        span: Option<Span>,
    },
    /// A call of the external (C) function `function` that `causa-extfun`
    /// runs (MLS 12.9), with the external clause's arguments in order
    /// (MLS 12.9.1.1): input values, Strings, and output variables it
    /// sets; `result` receives its return value. External functions have
    /// no derivatives: a call whose Real inputs vary makes forward-mode AD
    /// through the body fail with a message naming it.
    External {
        function: String,
        args: Vec<FnExtArg>,
        result: Option<u32>,
    },
}

/// The element type of an external call's argument (what its C type is).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FnExtKind {
    Real,
    Integer,
    Boolean,
}

/// One argument of [`FnStmt::External`]; `dims` is empty for a scalar,
/// arrays are row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum FnExtArg {
    /// A value passed in.
    In {
        kind: FnExtKind,
        dims: Vec<u32>,
        items: Vec<FnExpr>,
    },
    /// A String literal of the specialisation.
    Str(String),
    /// An output the function sets: its values go to `vars`.
    Out {
        kind: FnExtKind,
        dims: Vec<u32>,
        vars: Vec<u32>,
    },
}

/// A Modelica function compiled to an imperative body because its control
/// flow depends on values known only during simulation (a `while` loop on
/// a state, a `return` that leaves an output unassigned on some paths).
/// It is specialised to the shapes (and the known Integer/Boolean values)
/// of its arguments at the call site: every input and output is a scalar
/// (arrays row-major, records field by field). Variables `0..n_inputs` are
/// the inputs; the others start as NaN (unassigned). Programs call output
/// `k` as the scalar function [`Function::callable`]`(k)` through
/// [`Op::Call`] (the function is pure, MLS 12.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Function {
    /// Unique in the model: the Modelica name, `#n` for the n-th other
    /// specialisation.
    pub name: String,
    pub n_inputs: u32,
    /// Number of variables (inputs, outputs, locals, temporaries).
    pub n_vars: u32,
    /// The variable of each scalar output, in order.
    pub outputs: Vec<u32>,
    pub body: Vec<FnStmt>,
    pub span: Option<Span>,
    /// The body has effects (it calls an impure external function, MLS
    /// 12.3): every call runs it, none is answered from a cache.
    #[serde(default)]
    pub impure: bool,
}

impl Function {
    /// The name programs call output `k` by.
    pub fn callable(&self, k: usize) -> String {
        callable_name(&self.name, k)
    }
}

/// `name@k`: output `k` of the compiled function `name`.
pub fn callable_name(function: &str, k: usize) -> String {
    format!("{function}@{k}")
}

/// The compiled function and output of a callable name (`name@k`).
pub fn split_callable(name: &str) -> Option<(&str, usize)> {
    let (f, k) = name.rsplit_once('@')?;
    Some((f, k.parse().ok()?))
}

/// A sparsity pattern in compressed-row form: row `i` has nonzero columns
/// `cols[row_starts[i]..row_starts[i + 1]]`, sorted.
#[derive(Clone, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Sparsity {
    pub n_rows: u32,
    pub n_cols: u32,
    pub row_starts: Vec<u32>,
    pub cols: Vec<u32>,
}

impl Sparsity {
    pub fn nnz(&self) -> usize {
        self.cols.len()
    }

    pub fn row(&self, i: usize) -> &[u32] {
        &self.cols[self.row_starts[i] as usize..self.row_starts[i + 1] as usize]
    }
}

/// What a run-time check does when it stops holding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AssertionKind {
    /// `assert(…)` (level error, MLS 8.3.7): the run fails there.
    Error,
    /// `assert(…, AssertionLevel.warning)`: a warning, once; the run goes on.
    Warning,
    /// `terminate(…)` (MLS 8.3.8): the run ends there, successfully.
    Terminate,
}

/// A run-time check: output `k` of [`Model::assertion_checks`] is nonzero
/// while check `k` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Assertion {
    pub kind: AssertionKind,
    pub message: String,
    pub span: Option<Span>,
    /// The condition reads continuous values (it can stop holding between
    /// events; the simulator locates where). A check of a `when` (its flag
    /// is a discrete variable) changes only at events.
    pub continuous: bool,
    /// `false`: the condition has no Solver IR translation; its output is
    /// constant 1 and the check is reported as not made.
    pub checked: bool,
}

fn no_checks() -> Program {
    Program::new("assertions", 0)
}

/// A solver-ready hybrid model (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    pub name: String,
    pub states: Vec<Variable>,
    pub algebraics: Vec<Variable>,
    pub parameters: Vec<Variable>,
    pub discretes: Vec<Variable>,
    pub ode: Option<OdeForm>,
    pub dae: Option<DaeForm>,
    pub zero_crossings: Program,
    /// Per zero crossing `z = a - b`, the side that `z = 0` belongs to: the
    /// sign of `z` with the relation's value at `a = b` (`a > b`, `a <= b`:
    /// -1; `a >= b`, `a < b`: +1). A relation sitting at `a = b` after an
    /// event (a clutch stuck at `w = 0`, `w > 0` false) changes its value
    /// when `z` leaves zero to the other side: that is an event (MLS 8.5).
    /// 0 or missing: unknown (the crossing is masked until it leaves zero).
    #[serde(default)]
    pub zero_crossing_sides: Vec<f64>,
    pub time_events: Vec<TimeEvent>,
    /// Outputs: `[x_new; d_new]` (see the module documentation).
    pub update: Program,
    pub outputs: Program,
    pub output_names: Vec<String>,
    pub functions: Vec<FunctionRef>,
    /// The external objects that calls of [`Model::functions`] receive.
    #[serde(default)]
    pub external_objects: Vec<ExternalObject>,
    /// The compiled functions that calls of [`Model::functions`] name by
    /// their callables (`name@k`).
    #[serde(default)]
    pub compiled_functions: Vec<Function>,
    /// Pattern of `∂F/∂[x, y]` (DAE form) or `∂f/∂x` (ODE form), when the
    /// lowering computed it.
    pub jacobian_sparsity: Option<Sparsity>,
    /// The initialization system, when initial equations need solving.
    #[serde(default)]
    pub initial: Option<InitSystem>,
    /// Discrete values given by initial equations, set before the
    /// initialization system is solved.
    #[serde(default)]
    pub initial_discretes: Option<InitialDiscretes>,
    /// The discrete variables whose equation outside `when` reads only
    /// other discrete values, parameters and constants (a friction
    /// element's `locked = not free and not (pre(mode) == Forward or
    /// startForward or ...)`), computed from the discrete values (the
    /// program reads `d`, `p`, `t`). The event iteration evaluates it after
    /// each pass, before the algebraics are solved for the next one: at an
    /// event all equations hold together (MLS 8.6), and a pass must not
    /// solve the algebraics in a configuration that one Boolean computed
    /// from the previous pass's values contradicts (a clutch whose mode
    /// became Stuck solved as still sliding, its locking torque then read
    /// as a sliding one: Forward and Backward chattered at `w = 0`).
    #[serde(default)]
    pub discrete_refresh: Option<InitialDiscretes>,
    /// The redundant initial equations of an over-determined
    /// initialization (MLS 8.6, `dae::Initialization::redundant_equations`),
    /// checked once the initialization is solved.
    #[serde(default)]
    pub initial_checks: Option<InitialChecks>,
    /// The delayed expressions of `delay` (MLS 3.7.4.1), when there are any.
    #[serde(default)]
    pub delays: Option<Delays>,
    /// Run-time `assert` and `terminate` checks, evaluated by
    /// [`Model::assertion_checks`] (inputs as the zero crossings).
    #[serde(default)]
    pub assertions: Vec<Assertion>,
    #[serde(default = "no_checks")]
    pub assertion_checks: Program,
    /// The discrete that `terminal()` reads (MLS 3.7.5), when the model
    /// uses it: 0 during the simulation; the simulator sets it to 1 for the
    /// first pass of one last event iteration at the end of a successful
    /// run (the stop time, or a `terminate`), so `when terminal()` bodies
    /// run there.
    #[serde(default)]
    pub terminal: Option<u32>,
    pub span: Option<Span>,
}

/// The expressions that `delay(expr, delayTime, delayMax)` delays (MLS
/// 3.7.4.1). The programs read a delayed value by calling the function
/// [`DELAY_FUNCTION`] with the arguments `(k, time, delayTime, delayMax,
/// expr)`: `k` is the index of `expr` here, `delayMax` is infinite when the
/// call gives none, and `expr` is its current value (the result while
/// there is no history yet, and for `delayTime = 0`). The
/// simulator records `expr` at every accepted step and both sides of every
/// event (the program `inputs`, evaluated like the outputs) and
/// interpolates that history at `time - delayTime`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Delays {
    /// Output `k`: the current value of delayed expression `k`.
    pub inputs: Program,
    /// Per delayed expression, the largest delay the model asks for (the
    /// evaluated `delayMax`, or a parameter `delayTime`), when known: the
    /// history older than that is dropped, and a larger `delayTime` is an
    /// error.
    pub max: Vec<Option<f64>>,
    /// Per delayed expression that changes only at events (reads discrete
    /// values alone), the delay times known before simulation: a change at
    /// an event `te` is a time event at `te + delayTime`, where the delayed
    /// value changes. Empty for other expressions.
    pub events: Vec<Vec<f64>>,
    pub spans: Vec<Option<Span>>,
}

/// The name of the function the programs call for `delay` (see [`Delays`]).
pub const DELAY_FUNCTION: &str = "$delay";

impl Model {
    pub fn n_states(&self) -> usize {
        self.states.len()
    }

    pub fn n_algebraics(&self) -> usize {
        self.algebraics.len()
    }

    pub fn n_discretes(&self) -> usize {
        self.discretes.len()
    }

    pub fn n_zero_crossings(&self) -> usize {
        self.zero_crossings.n_out as usize
    }

    /// Whether a call of [`Model::functions`]`[f]` must run even when its
    /// result is unused: every function except a compiled function
    /// without effects (MLS 12.3: a pure function's call with an unused
    /// result may be left out) keeps its calls.
    pub fn call_has_effects(&self, f: u32) -> bool {
        call_has_effects(&self.functions, &self.compiled_functions, f)
    }

    /// [`Model::call_has_effects`] of every function, by index, computed
    /// once (a call past the end, of a derivative the simulator adds, is to
    /// be kept too).
    pub fn calls_with_effects(&self) -> Vec<bool> {
        (0..self.functions.len() as u32)
            .map(|f| self.call_has_effects(f))
            .collect()
    }

    /// Optimizes every program (see [`Program::optimize`]); returns how
    /// many instructions went.
    pub fn optimize(&mut self) -> usize {
        let effects = self.calls_with_effects();
        let keep = |f: u32| effects.get(f as usize).copied().unwrap_or(true);
        let mut removed = 0;
        let mut programs: Vec<&mut Program> = vec![
            &mut self.zero_crossings,
            &mut self.update,
            &mut self.outputs,
            &mut self.assertion_checks,
        ];
        if let Some(ode) = &mut self.ode {
            programs.push(&mut ode.rhs);
            programs.push(&mut ode.algebraics);
        }
        if let Some(dae) = &mut self.dae {
            programs.push(&mut dae.residual);
            if let Some(p) = &mut dae.solved_algebraics {
                programs.push(p);
            }
        }
        if let Some(init) = &mut self.initial {
            programs.push(&mut init.residual);
            if let Some(p) = &mut init.whole {
                programs.push(p);
            }
        }
        if let Some(i) = &mut self.initial_discretes {
            programs.push(&mut i.program);
        }
        if let Some(d) = &mut self.delays {
            programs.push(&mut d.inputs);
        }
        for p in programs {
            removed += p.optimize(&keep);
        }
        removed
    }

    /// Every program of the model with a label, in a fixed order.
    pub fn programs(&self) -> Vec<&Program> {
        let mut all = Vec::new();
        if let Some(ode) = &self.ode {
            all.push(&ode.rhs);
            all.push(&ode.algebraics);
        }
        if let Some(dae) = &self.dae {
            all.push(&dae.residual);
        }
        all.push(&self.zero_crossings);
        all.push(&self.update);
        all.push(&self.outputs);
        if let Some(init) = &self.initial {
            all.push(&init.residual);
            all.extend(&init.whole);
        }
        all
    }
}

fn fmt_span(f: &mut fmt::Formatter<'_>, span: Option<Span>) -> fmt::Result {
    match span {
        Some(span) => write!(f, "  @{}:{}..{}", span.file.0, span.start, span.end),
        None => Ok(()),
    }
}

impl fmt::Display for Reg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "r{}", self.0)
    }
}

impl fmt::Display for Op {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Op::Const(value) => write!(f, "const {value:?}"),
            Op::Load { slot, index } => write!(f, "load {}[{index}]", slot.name()),
            Op::Store { index, src } => write!(f, "store out[{index}], {src}"),
            Op::Unary(op, a) => write!(f, "{} {a}", op.name()),
            Op::Binary(op, a, b) => write!(f, "{} {a}, {b}", op.name()),
            Op::PowI(a, n) => write!(f, "powi {a}, {n}"),
            Op::Compare { op, a, b, relation } => {
                write!(f, "{} {a}, {b}", op.name())?;
                match relation {
                    Relation::NoEvent => write!(f, " noevent"),
                    Relation::Event(z) => write!(f, " event z{z}"),
                }
            }
            Op::Select { cond, a, b } => write!(f, "select {cond}, {a}, {b}"),
            Op::Call { function, args } => {
                write!(f, "call f{function}(")?;
                for (i, arg) in args.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{arg}")?;
                }
                write!(f, ")")
            }
        }
    }
}

impl fmt::Display for Program {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "program {} (out {}):", self.name, self.n_out)?;
        for (i, inst) in self.insts.iter().enumerate() {
            write!(f, "  r{i} = {}", inst.op)?;
            fmt_span(f, inst.span)?;
            writeln!(f)?;
        }
        Ok(())
    }
}

impl fmt::Display for FnExpr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FnExpr::Const(v) => write!(f, "{v:?}"),
            FnExpr::Var(k) => write!(f, "v{k}"),
            FnExpr::Unary(op, a) => write!(f, "{}({a})", op.name()),
            FnExpr::Binary(op, a, b) => write!(f, "{}({a}, {b})", op.name()),
            FnExpr::PowI(a, n) => write!(f, "powi({a}, {n})"),
            FnExpr::Compare(op, a, b) => write!(f, "{}({a}, {b})", op.name()),
            FnExpr::Select(c, a, b) => write!(f, "select({c}, {a}, {b})"),
            FnExpr::Index { index, items } => write!(f, "pick({index}, {} items)", items.len()),
            FnExpr::Call { function, args } => {
                write!(f, "{function}(")?;
                for (i, a) in args.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{a}")?;
                }
                write!(f, ")")
            }
        }
    }
}

fn fmt_body(f: &mut fmt::Formatter<'_>, body: &[FnStmt], depth: usize) -> fmt::Result {
    let pad = "  ".repeat(depth);
    for s in body {
        match s {
            FnStmt::Assign { var, value } => writeln!(f, "{pad}v{var} := {value}")?,
            FnStmt::AssignIndex { index, vars, value } => writeln!(
                f,
                "{pad}v{}..v{}[{index}] := {value}",
                vars.first().copied().unwrap_or(0),
                vars.last().copied().unwrap_or(0)
            )?,
            FnStmt::If {
                branches,
                else_body,
            } => {
                for (i, (c, b)) in branches.iter().enumerate() {
                    writeln!(f, "{pad}{} {c}", if i == 0 { "if" } else { "elseif" })?;
                    fmt_body(f, b, depth + 1)?;
                }
                if !else_body.is_empty() {
                    writeln!(f, "{pad}else")?;
                    fmt_body(f, else_body, depth + 1)?;
                }
                writeln!(f, "{pad}end if")?;
            }
            FnStmt::While { condition, body } => {
                writeln!(f, "{pad}while {condition}")?;
                fmt_body(f, body, depth + 1)?;
                writeln!(f, "{pad}end while")?;
            }
            FnStmt::For {
                var,
                start,
                step,
                stop,
                body,
            } => {
                writeln!(f, "{pad}for v{var} in {start}:{step}:{stop}")?;
                fmt_body(f, body, depth + 1)?;
                writeln!(f, "{pad}end for")?;
            }
            FnStmt::Break => writeln!(f, "{pad}break")?,
            FnStmt::Return => writeln!(f, "{pad}return")?,
            FnStmt::Assert {
                condition, message, ..
            } => writeln!(f, "{pad}assert {condition}, {message:?}")?,
            FnStmt::External {
                function,
                args,
                result,
            } => {
                write!(f, "{pad}")?;
                if let Some(r) = result {
                    write!(f, "v{r} := ")?;
                }
                write!(f, "external {function}(")?;
                for (i, a) in args.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    match a {
                        FnExtArg::In { items, .. } => {
                            write!(f, "{{")?;
                            for (j, x) in items.iter().enumerate() {
                                if j > 0 {
                                    write!(f, ", ")?;
                                }
                                write!(f, "{x}")?;
                            }
                            write!(f, "}}")?;
                        }
                        FnExtArg::Str(s) => write!(f, "{s:?}")?,
                        FnExtArg::Out { vars, .. } => {
                            write!(f, "out {{")?;
                            for (j, v) in vars.iter().enumerate() {
                                if j > 0 {
                                    write!(f, ", ")?;
                                }
                                write!(f, "v{v}")?;
                            }
                            write!(f, "}}")?;
                        }
                    }
                }
                writeln!(f, ")")?;
            }
        }
    }
    Ok(())
}

impl fmt::Display for Function {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "function {} ({} inputs, {} variables, outputs",
            self.name, self.n_inputs, self.n_vars
        )?;
        for o in &self.outputs {
            write!(f, " v{o}")?;
        }
        write!(f, ")")?;
        fmt_span(f, self.span)?;
        writeln!(f)?;
        fmt_body(f, &self.body, 1)
    }
}

fn fmt_vars(f: &mut fmt::Formatter<'_>, kind: &str, vars: &[Variable]) -> fmt::Result {
    for (i, var) in vars.iter().enumerate() {
        write!(
            f,
            "{kind}[{i}] {} start={:?} nominal={:?}",
            var.name, var.start, var.nominal
        )?;
        fmt_span(f, var.span)?;
        writeln!(f)?;
    }
    Ok(())
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "model {}", self.name)?;
        fmt_vars(f, "x", &self.states)?;
        fmt_vars(f, "y", &self.algebraics)?;
        fmt_vars(f, "p", &self.parameters)?;
        fmt_vars(f, "d", &self.discretes)?;
        for (i, function) in self.functions.iter().enumerate() {
            writeln!(f, "f{i} {}/{}", function.name, function.arity)?;
        }
        for (i, object) in self.external_objects.iter().enumerate() {
            write!(
                f,
                "object {} {}({} arguments)",
                i + 1,
                object.constructor,
                object.arguments.len()
            )?;
            fmt_span(f, object.span)?;
            writeln!(f)?;
        }
        for function in &self.compiled_functions {
            write!(f, "{function}")?;
        }
        for event in &self.time_events {
            match event.interval {
                Some(interval) => write!(f, "sample({:?}, {:?})", event.start, interval)?,
                None => write!(f, "time event {:?}", event.start)?,
            }
            if let Some(d) = event.indicator {
                write!(f, " -> d[{d}]")?;
            }
            fmt_span(f, event.span)?;
            writeln!(f)?;
        }
        if let Some(dae) = &self.dae {
            write!(f, "differential rows:")?;
            for (i, &differential) in dae.differential.iter().enumerate() {
                if differential {
                    write!(f, " {i}")?;
                }
            }
            writeln!(f)?;
            if dae.derivative_unknowns.contains(&true) {
                write!(f, "derivative unknowns (no error test):")?;
                for (k, &d) in dae.derivative_unknowns.iter().enumerate() {
                    if d {
                        write!(f, " y[{k}]")?;
                    }
                }
                writeln!(f)?;
            }
        }
        for program in self.programs() {
            write!(f, "{program}")?;
        }
        for (i, name) in self.output_names.iter().enumerate() {
            writeln!(f, "out[{i}] {name}")?;
        }
        if let Some(sparsity) = &self.jacobian_sparsity {
            writeln!(
                f,
                "jacobian sparsity {}x{}, {} nonzeros",
                sparsity.n_rows,
                sparsity.n_cols,
                sparsity.nnz()
            )?;
            for row in 0..sparsity.n_rows as usize {
                writeln!(f, "  row {row}: {:?}", sparsity.row(row))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inst(op: Op) -> Inst {
        Inst { op, span: None }
    }

    #[test]
    fn dead_code_goes_and_registers_are_renumbered() {
        let mut p = Program::new("rhs", 1);
        p.insts = vec![
            inst(Op::Load {
                slot: Slot::X,
                index: 0,
            }), // r0: live
            inst(Op::Const(2.0)),                            // r1: dead
            inst(Op::Binary(BinaryOp::Mul, Reg(0), Reg(1))), // r2: dead
            inst(Op::Call {
                function: 0,
                args: vec![Reg(2)],
            }), // r3: dead, pure
            inst(Op::Call {
                function: 1,
                args: vec![Reg(0)],
            }), // r4: effects
            inst(Op::Unary(UnaryOp::Neg, Reg(0))),           // r5: live
            inst(Op::Store {
                index: 0,
                src: Reg(5),
            }),
        ];
        let removed = p.eliminate_dead_code(&|f| f == 1);
        assert_eq!(removed, 3);
        let ops: Vec<Op> = p.insts.iter().map(|i| i.op.clone()).collect();
        assert_eq!(
            ops,
            vec![
                Op::Load {
                    slot: Slot::X,
                    index: 0
                },
                Op::Call {
                    function: 1,
                    args: vec![Reg(0)]
                },
                Op::Unary(UnaryOp::Neg, Reg(0)),
                Op::Store {
                    index: 0,
                    src: Reg(2)
                },
            ]
        );
        // Nothing more to remove.
        assert_eq!(p.eliminate_dead_code(&|f| f == 1), 0);
    }

    #[test]
    fn equal_values_are_shared_and_constant_conditions_folded() {
        let mut p = Program::new("update", 2);
        p.insts = vec![
            inst(Op::Load {
                slot: Slot::D,
                index: 3,
            }), // r0
            inst(Op::Load {
                slot: Slot::D,
                index: 3,
            }), // r1 = r0
            inst(Op::Binary(BinaryOp::Add, Reg(0), Reg(1))), // r2
            inst(Op::Binary(BinaryOp::Add, Reg(1), Reg(0))), // r3 = r2
            inst(Op::Call {
                function: 0,
                args: vec![Reg(0)],
            }), // r4 pure
            inst(Op::Call {
                function: 0,
                args: vec![Reg(1)],
            }), // r5 = r4
            inst(Op::Call {
                function: 1,
                args: vec![Reg(1)],
            }), // r6 effects
            inst(Op::Call {
                function: 1,
                args: vec![Reg(1)],
            }), // r7 effects: kept
            inst(Op::Const(0.0)),                            // r8
            inst(Op::Binary(BinaryOp::And, Reg(8), Reg(3))), // r9 = 0
            inst(Op::Select {
                cond: Reg(9),
                a: Reg(5),
                b: Reg(3),
            }), // r10 = r3
            inst(Op::Binary(BinaryOp::Mul, Reg(10), Reg(4))), // r11
            inst(Op::Store {
                index: 0,
                src: Reg(11),
            }),
            inst(Op::Store {
                index: 1,
                src: Reg(7),
            }),
        ];
        p.optimize(&|f| f == 1);
        let ops: Vec<Op> = p.insts.iter().map(|i| i.op.clone()).collect();
        assert_eq!(
            ops,
            vec![
                Op::Load {
                    slot: Slot::D,
                    index: 3
                },
                Op::Binary(BinaryOp::Add, Reg(0), Reg(0)),
                Op::Call {
                    function: 0,
                    args: vec![Reg(0)]
                },
                Op::Call {
                    function: 1,
                    args: vec![Reg(0)]
                },
                Op::Call {
                    function: 1,
                    args: vec![Reg(0)]
                },
                Op::Binary(BinaryOp::Mul, Reg(1), Reg(2)),
                Op::Store {
                    index: 0,
                    src: Reg(5)
                },
                Op::Store {
                    index: 1,
                    src: Reg(4)
                },
            ]
        );
    }

    #[test]
    fn compiled_functions_without_effects_lose_unused_calls() {
        let function = |name: &str, impure| Function {
            name: name.into(),
            n_inputs: 1,
            n_vars: 1,
            outputs: vec![0],
            body: Vec::new(),
            span: None,
            impure,
        };
        let fref = |name: &str| FunctionRef {
            name: name.into(),
            arity: 1,
            span: None,
        };
        let functions = vec![fref("f@0"), fref("g@0"), fref("ModelicaRandom_x")];
        let compiled = vec![function("f", false), function("g", true)];
        assert!(!call_has_effects(&functions, &compiled, 0));
        assert!(call_has_effects(&functions, &compiled, 1));
        assert!(call_has_effects(&functions, &compiled, 2));
        assert!(call_has_effects(&functions, &compiled, 7));
    }
}
