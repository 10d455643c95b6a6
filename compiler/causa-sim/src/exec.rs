//! Executing programs: the [`Backend`] trait, its inputs, validation, and
//! the interpreter. The Cranelift backend is in [`crate::jit`].

use crate::SimError;
use crate::functions::FunctionTable;
use crate::math;
use causa_base::Span;
use causa_ir::solve::{CmpOp, Op, Program, Relation, Slot};

/// The input vectors of one evaluation. Unused slots may be empty.
#[derive(Clone, Copy, Debug, Default)]
pub struct Inputs<'a> {
    pub t: f64,
    pub x: &'a [f64],
    pub xdot: &'a [f64],
    pub y: &'a [f64],
    pub p: &'a [f64],
    pub d: &'a [f64],
    pub dx: &'a [f64],
    pub dxdot: &'a [f64],
    pub dy: &'a [f64],
    /// Per zero crossing, the value its relation holds between events
    /// (MLS 8.5: a relation that generates events changes only at an event;
    /// 1.0 true, 0.0 false), or NaN (or missing) where the relation is
    /// evaluated literally: at events, in the initialization, and in any
    /// evaluation that passes none.
    pub held: &'a [f64],
}

impl<'a> Inputs<'a> {
    /// A relation's value: the held one of its zero crossing (MLS 8.5)
    /// when there is one, else the literal comparison.
    #[inline]
    pub fn relation(&self, relation: Relation, op: CmpOp, a: f64, b: f64) -> f64 {
        match relation {
            Relation::Event(z) => match self.held.get(z as usize) {
                Some(&h) if !h.is_nan() => h,
                _ => math::compare(op, a, b),
            },
            Relation::NoEvent => math::compare(op, a, b),
        }
    }

    /// The vector of a slot (time has none: it is read from `t`).
    pub fn slot(&self, slot: Slot) -> &'a [f64] {
        match slot {
            Slot::Time => &[],
            Slot::X => self.x,
            Slot::Xdot => self.xdot,
            Slot::Y => self.y,
            Slot::P => self.p,
            Slot::D => self.d,
            Slot::DX => self.dx,
            Slot::DXdot => self.dxdot,
            Slot::DY => self.dy,
        }
    }
}

/// Per slot, how many elements a program reads (the largest index + 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Extents(pub [u32; 9]);

/// Which backend runs the programs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BackendKind {
    Interpreter,
    /// Cranelift; falls back to the interpreter with a reason on failure.
    #[default]
    Jit,
}

/// Runs a fixed set of compiled programs. Evaluation writes into caller
/// buffers and does not allocate.
pub trait Backend {
    fn name(&self) -> &'static str;
    /// Evaluate program `index` (position in the compiled list). `out` must
    /// have the program's `n_out` length, and each input slot at least the
    /// extent the program reads (checked; a short input panics).
    fn eval(&mut self, index: usize, inputs: &Inputs<'_>, out: &mut [f64]);
}

/// Check the invariants every backend relies on: registers are defined
/// before use, stores are in range, calls name a function with the right
/// arity. Returns the slot extents.
pub fn validate(program: &Program, functions: &FunctionTable) -> Result<Extents, SimError> {
    let fail = |i: usize, what: String| {
        SimError::new(format!("invalid program `{}`: r{i}: {what}", program.name))
            .at(program.insts[i].span)
    };
    for (i, inst) in program.insts.iter().enumerate() {
        let check = |r: causa_ir::solve::Reg| -> Result<(), SimError> {
            if (r.0 as usize) < i {
                Ok(())
            } else {
                Err(fail(i, format!("reads r{} before it is defined", r.0)))
            }
        };
        match &inst.op {
            Op::Const(_) => {}
            Op::Load { slot, index } => {
                if *slot == Slot::Time && *index != 0 {
                    return Err(fail(i, "time has only index 0".into()));
                }
            }
            Op::Store { index, src } => {
                check(*src)?;
                if *index >= program.n_out {
                    return Err(fail(i, format!("stores out[{index}] of {}", program.n_out)));
                }
            }
            Op::Unary(_, a) | Op::PowI(a, _) => check(*a)?,
            Op::Binary(_, a, b) | Op::Compare { a, b, .. } => {
                check(*a)?;
                check(*b)?;
            }
            Op::Select { cond, a, b } => {
                check(*cond)?;
                check(*a)?;
                check(*b)?;
            }
            Op::Call { function, args } => {
                for a in args {
                    check(*a)?;
                }
                let f = *function as usize;
                if f >= functions.len() {
                    return Err(fail(i, format!("calls unknown function f{f}")));
                }
                if functions.get(f).arity as usize != args.len() {
                    return Err(fail(i, format!("calls f{f} with {} arguments", args.len())));
                }
            }
        }
    }
    Ok(Extents(program.slot_extents()))
}

/// How many held relation values a program reads: the largest zero
/// crossing index of its event relations + 1.
pub(crate) fn held_extent(program: &Program) -> usize {
    program
        .insts
        .iter()
        .filter_map(|i| match i.op {
            Op::Compare {
                relation: Relation::Event(z),
                ..
            } => Some(z as usize + 1),
            _ => None,
        })
        .max()
        .unwrap_or(0)
}

pub(crate) fn check_inputs(
    name: &str,
    extents: &Extents,
    inputs: &Inputs<'_>,
    out: &[f64],
    n_out: u32,
) {
    for slot in Slot::ALL {
        if slot != Slot::Time {
            let need = extents.0[slot.index()] as usize;
            let have = inputs.slot(slot).len();
            assert!(
                have >= need,
                "program `{name}` reads {need} values of `{}`, got {have}",
                slot.name()
            );
        }
    }
    assert_eq!(out.len(), n_out as usize, "program `{name}`: output length");
}

/// The reference backend: a loop over the instructions.
pub struct Interpreter {
    /// Each program, its slot extents and how many held relation values
    /// it reads (fewer given: every relation literal, as in the JIT).
    programs: Vec<(Program, Extents, usize)>,
    functions: FunctionTable,
    regs: Vec<f64>,
    args: Vec<f64>,
}

impl Interpreter {
    pub fn new(programs: &[Program], functions: FunctionTable) -> Result<Interpreter, SimError> {
        let mut compiled = Vec::with_capacity(programs.len());
        let mut max_len = 0;
        let mut max_args = 0;
        for p in programs {
            let extents = validate(p, &functions)?;
            max_len = max_len.max(p.insts.len());
            for inst in &p.insts {
                if let Op::Call { args, .. } = &inst.op {
                    max_args = max_args.max(args.len());
                }
            }
            compiled.push((p.clone(), extents, held_extent(p)));
        }
        Ok(Interpreter {
            programs: compiled,
            functions,
            regs: vec![0.0; max_len],
            args: Vec::with_capacity(max_args),
        })
    }
}

impl Backend for Interpreter {
    fn name(&self) -> &'static str {
        "interpreter"
    }

    fn eval(&mut self, index: usize, inputs: &Inputs<'_>, out: &mut [f64]) {
        let (program, extents, held_need) = &self.programs[index];
        check_inputs(&program.name, extents, inputs, out, program.n_out);
        let short;
        let inputs = if inputs.held.len() < *held_need {
            short = Inputs {
                held: &[],
                ..*inputs
            };
            &short
        } else {
            inputs
        };
        let regs = &mut self.regs;
        for (i, inst) in program.insts.iter().enumerate() {
            let r = |reg: causa_ir::solve::Reg| reg.0 as usize;
            let value = match &inst.op {
                Op::Const(v) => *v,
                Op::Load { slot, index } => match slot {
                    Slot::Time => inputs.t,
                    _ => inputs.slot(*slot)[*index as usize],
                },
                Op::Store { index, src } => {
                    let v = regs[r(*src)];
                    out[*index as usize] = v;
                    v
                }
                Op::Unary(op, a) => math::unary(*op, regs[r(*a)]),
                Op::Binary(op, a, b) => math::binary(*op, regs[r(*a)], regs[r(*b)]),
                Op::PowI(a, n) => math::causa_powi(regs[r(*a)], *n),
                Op::Compare { op, a, b, relation } => {
                    inputs.relation(*relation, *op, regs[r(*a)], regs[r(*b)])
                }
                Op::Select { cond, a, b } => {
                    if math::truthy(regs[r(*cond)]) {
                        regs[r(*a)]
                    } else {
                        regs[r(*b)]
                    }
                }
                Op::Call { function, args } => {
                    self.args.clear();
                    self.args.extend(args.iter().map(|a| regs[r(*a)]));
                    (self.functions.get(*function as usize).f)(&self.args)
                }
            };
            regs[i] = value;
        }
    }
}

/// Where a non-finite value first arises when `program` runs on `inputs`:
/// the instruction whose operands are finite but whose result is not (a
/// division by zero, `log(0)`, `sqrt(-1)`, an overflow) and whose value
/// reaches a non-finite output, followed back through the operands that
/// are not finite and the taken side of each `if` (MLS 3.3: the branch not
/// taken is not evaluated, so its value is no error); with a short
/// description of the operation and its span. Without such an output, the
/// first one in program order. `None` when every value is finite or the
/// non-finite value comes from an input. Diagnostics only: slow, allocates.
pub fn trace_nonfinite(
    program: &Program,
    functions: &FunctionTable,
    inputs: &Inputs<'_>,
) -> Option<(String, Option<Span>)> {
    let mut regs = vec![0.0; program.insts.len()];
    let mut origins: Vec<Option<String>> = vec![None; program.insts.len()];
    let mut args = Vec::new();
    for (i, inst) in program.insts.iter().enumerate() {
        let r = |reg: causa_ir::solve::Reg| reg.0 as usize;
        let finite =
            |regs: &[f64], rs: &[causa_ir::solve::Reg]| rs.iter().all(|&a| regs[r(a)].is_finite());
        let (value, operands_finite, what) = match &inst.op {
            Op::Const(v) => (*v, true, "a constant".to_owned()),
            Op::Load { slot, index } => {
                let v = match slot {
                    Slot::Time => inputs.t,
                    _ => *inputs.slot(*slot).get(*index as usize)?,
                };
                // A non-finite input is not this program's doing.
                (v, false, String::new())
            }
            Op::Store { src, .. } => (regs[r(*src)], false, String::new()),
            Op::Unary(op, a) => (
                math::unary(*op, regs[r(*a)]),
                finite(&regs, &[*a]),
                format!("{op:?} of {}", regs[r(*a)]),
            ),
            Op::Binary(op, a, b) => (
                math::binary(*op, regs[r(*a)], regs[r(*b)]),
                finite(&regs, &[*a, *b]),
                format!("{op:?} of {} and {}", regs[r(*a)], regs[r(*b)]),
            ),
            Op::PowI(a, n) => (
                math::causa_powi(regs[r(*a)], *n),
                finite(&regs, &[*a]),
                format!("{} to the power {n}", regs[r(*a)]),
            ),
            Op::Compare { op, a, b, relation } => (
                inputs.relation(*relation, *op, regs[r(*a)], regs[r(*b)]),
                false,
                String::new(),
            ),
            Op::Select { cond, a, b } => (
                if math::truthy(regs[r(*cond)]) {
                    regs[r(*a)]
                } else {
                    regs[r(*b)]
                },
                false,
                String::new(),
            ),
            Op::Call { function, args: a } => {
                args.clear();
                args.extend(a.iter().map(|&x| regs[r(x)]));
                let f = functions.get(*function as usize);
                crate::fninterp::take_error();
                let v = (f.f)(&args);
                // Why a compiled Modelica function failed (an assert, its
                // loop limit).
                let why = crate::fninterp::take_error()
                    .map(|m| format!(": {m}"))
                    .unwrap_or_default();
                (
                    v,
                    args.iter().all(|v| v.is_finite()),
                    format!("{} of {:?}{why}", f.name, args),
                )
            }
        };
        if operands_finite && !value.is_finite() {
            origins[i] = Some(what);
        }
        regs[i] = value;
    }
    let r = |reg: causa_ir::solve::Reg| reg.0 as usize;
    let outputs = program.insts.iter().filter_map(|inst| match inst.op {
        Op::Store { src, .. } if !regs[r(src)].is_finite() => Some(r(src)),
        _ => None,
    });
    for mut k in outputs {
        // Back along the non-finite operands to where it began.
        loop {
            if let Some(what) = origins[k].take() {
                return Some((what, program.insts[k].span));
            }
            let bad = |a: &causa_ir::solve::Reg| !regs[r(*a)].is_finite();
            let next = match &program.insts[k].op {
                Op::Unary(_, a) | Op::PowI(a, _) => Some(*a).filter(bad),
                Op::Binary(_, a, b) => [*a, *b].into_iter().find(bad),
                Op::Select { cond, a, b } => {
                    Some(if math::truthy(regs[r(*cond)]) { *a } else { *b }).filter(bad)
                }
                Op::Call { args, .. } => args.iter().copied().find(bad),
                _ => None,
            };
            match next {
                Some(a) if r(a) < k => k = r(a),
                _ => break,
            }
        }
    }
    let first = origins.iter().position(Option::is_some)?;
    Some((origins[first].take()?, program.insts[first].span))
}

/// A bound on the rounding error of each output of `program` on `inputs`:
/// a running error analysis (Higham, *Accuracy and Stability of Numerical
/// Algorithms*, 2nd ed., §3.3) carried along the straight-line program
/// beside the values. Each register has a first-order bound `e` on its
/// distance from the exact value of its expression at the (exact) inputs:
/// a load is exact; a rounded operation adds the unit roundoff `u` of its
/// result (two for the elementary functions, which libm computes to about
/// an ulp; `u |v|` for a constant, which may be a folded, once rounded
/// expression); and the operands' bounds propagate by the operation's
/// partial derivatives (`|b| e_a + |a| e_b` for `a * b`, `e_a / |a|` for
/// `log`, the called function's `partials` or central differences for a
/// call). A relation and a discontinuous operation (`floor`, `sign`,
/// `div`, `and`) have none, an `if` that of its taken branch, as the
/// evaluation takes it (MLS 3.3).
///
/// Another evaluation of the same expressions in another order (generated
/// code, a simplified form) is bounded alike, so two evaluations differ by
/// at most about twice the bound: what a der(x) that is a cancellation
/// (exactly zero at a steady state) may differ by between them, which a
/// comparison relative to the value cannot allow for. Diagnostics only:
/// allocates. Outputs the program never stores have 0.
pub fn rounding_bound(
    program: &Program,
    functions: &FunctionTable,
    inputs: &Inputs<'_>,
) -> Vec<f64> {
    rounding_bound_with(program, functions, inputs, &InputBounds::default())
}

/// Bounds on the errors of a program's inputs, per slot (an empty slice,
/// or an index past its end: exact), for [`rounding_bound_with`].
#[derive(Clone, Copy, Debug, Default)]
pub struct InputBounds<'a> {
    pub x: &'a [f64],
    pub xdot: &'a [f64],
    pub y: &'a [f64],
}

impl InputBounds<'_> {
    fn of(&self, slot: Slot, index: usize) -> f64 {
        let b = match slot {
            Slot::X => self.x,
            Slot::Xdot => self.xdot,
            Slot::Y => self.y,
            _ => &[],
        };
        b.get(index).copied().unwrap_or(0.0)
    }
}

/// [`rounding_bound`] for inputs that are themselves inexact: a load of
/// `x`, `xdot` or `y` starts with its bound in `bounds` (an algebraic
/// solved to a residual, a derivative computed by another program), and
/// the bound carried to each output is first order in them.
pub fn rounding_bound_with(
    program: &Program,
    functions: &FunctionTable,
    inputs: &Inputs<'_>,
    bounds: &InputBounds<'_>,
) -> Vec<f64> {
    use causa_ir::solve::{BinaryOp, UnaryOp};
    const U: f64 = f64::EPSILON / 2.0;
    // An operand's bound times a partial derivative: none carried from an
    // exact operand, whatever the slope (an infinite one at a kink).
    let carry = |slope: f64, err: f64| if err == 0.0 { 0.0 } else { slope * err };
    let n = program.insts.len();
    let mut v = vec![0.0f64; n];
    let mut e = vec![0.0f64; n];
    let mut out = vec![0.0f64; program.n_out as usize];
    let mut args = Vec::new();
    for (i, inst) in program.insts.iter().enumerate() {
        let r = |reg: causa_ir::solve::Reg| reg.0 as usize;
        let (value, bound) = match &inst.op {
            Op::Const(c) => (*c, U * c.abs()),
            Op::Load { slot, index } => (
                match slot {
                    Slot::Time => inputs.t,
                    _ => inputs.slot(*slot)[*index as usize],
                },
                bounds.of(*slot, *index as usize),
            ),
            Op::Store { index, src } => {
                out[*index as usize] = e[r(*src)];
                (v[r(*src)], e[r(*src)])
            }
            Op::Unary(op, a) => {
                let (x, ex) = (v[r(*a)], e[r(*a)]);
                let y = math::unary(*op, x);
                // |f'(x)| e_x and the rounding of the result.
                let (slope, ulps) = match op {
                    UnaryOp::Neg | UnaryOp::Abs => (1.0, 0.0),
                    UnaryOp::Not | UnaryOp::Sign | UnaryOp::Floor | UnaryOp::Ceil => (0.0, 0.0),
                    UnaryOp::Sqrt => (0.5 / y, 1.0),
                    UnaryOp::Sin => (x.cos().abs(), 2.0),
                    UnaryOp::Cos => (x.sin().abs(), 2.0),
                    UnaryOp::Tan => (1.0 + y * y, 2.0),
                    UnaryOp::Asin | UnaryOp::Acos => (1.0 / (1.0 - x * x).sqrt(), 2.0),
                    UnaryOp::Atan => (1.0 / (1.0 + x * x), 2.0),
                    UnaryOp::Sinh => (x.cosh(), 2.0),
                    UnaryOp::Cosh => (x.sinh().abs(), 2.0),
                    UnaryOp::Tanh => (1.0 - y * y, 2.0),
                    UnaryOp::Exp => (y.abs(), 2.0),
                    UnaryOp::Log => (1.0 / x.abs(), 2.0),
                    UnaryOp::Log10 => (1.0 / (x.abs() * std::f64::consts::LN_10), 2.0),
                };
                let mut carried = carry(slope, ex);
                if *op == UnaryOp::Sqrt && ex > 0.0 {
                    // sqrt is not Lipschitz at 0: |sqrt(x + e) - sqrt(x)| <= sqrt(e).
                    carried = carried.min(ex.sqrt());
                }
                (y, carried + ulps * U * y.abs())
            }
            Op::Binary(op, a, b) => {
                let (x, ex, z, ez) = (v[r(*a)], e[r(*a)], v[r(*b)], e[r(*b)]);
                let y = math::binary(*op, x, z);
                let bound = match op {
                    BinaryOp::Add | BinaryOp::Sub => ex + ez + U * y.abs(),
                    BinaryOp::Mul => {
                        carry(z.abs(), ex) + carry(x.abs(), ez) + carry(ex, ez) + U * y.abs()
                    }
                    BinaryOp::Div => {
                        if ez < z.abs() {
                            (ex + carry(y.abs(), ez)) / (z.abs() - ez) + U * y.abs()
                        } else {
                            f64::INFINITY
                        }
                    }
                    BinaryOp::Pow => {
                        let da = carry((z * y / x).abs(), ex);
                        let db = carry((y * x.abs().ln()).abs(), ez);
                        da + db + 2.0 * U * y.abs()
                    }
                    BinaryOp::Atan2 => {
                        let h = x * x + z * z;
                        (carry(z.abs(), ex) + carry(x.abs(), ez)) / h + 2.0 * U * y.abs()
                    }
                    // 1-Lipschitz in each operand.
                    BinaryOp::Min | BinaryOp::Max => ex.max(ez),
                    BinaryOp::Mod | BinaryOp::Rem => {
                        let q = if *op == BinaryOp::Mod {
                            (x / z).floor()
                        } else {
                            (x / z).trunc()
                        };
                        ex + carry(q.abs(), ez) + U * (x.abs() + (q * z).abs())
                    }
                    BinaryOp::DivTrunc | BinaryOp::And | BinaryOp::Or => 0.0,
                };
                (y, bound)
            }
            Op::PowI(a, k) => {
                let (x, ex) = (v[r(*a)], e[r(*a)]);
                let y = math::causa_powi(x, *k);
                let m = f64::from(k.unsigned_abs());
                let carried = if ex == 0.0 || *k == 0 {
                    0.0
                } else {
                    m * math::causa_powi(x.abs(), k - k.signum()).abs() * ex
                        / if *k < 0 { (x * x).abs() } else { 1.0 }
                };
                (y, carried + m * U * y.abs())
            }
            Op::Compare { op, a, b, relation } => {
                (inputs.relation(*relation, *op, v[r(*a)], v[r(*b)]), 0.0)
            }
            Op::Select { cond, a, b } => {
                let k = if math::truthy(v[r(*cond)]) {
                    r(*a)
                } else {
                    r(*b)
                };
                (v[k], e[k])
            }
            Op::Call { function, args: a } => {
                let f = functions.get(*function as usize);
                args.clear();
                args.extend(a.iter().map(|&x| v[r(x)]));
                let y = (f.f)(&args);
                let mut carried = 0.0;
                for (j, &aj) in a.iter().enumerate() {
                    let ej = e[r(aj)];
                    if ej == 0.0 {
                        continue;
                    }
                    let slope = match f.partials.get(j) {
                        Some(p) => p(&args).abs(),
                        None => {
                            // Central differences at the square root of
                            // the machine epsilon of the argument's size.
                            let x = args[j];
                            let h = f64::EPSILON.sqrt() * x.abs().max(1.0);
                            args[j] = x + h;
                            let up = (f.f)(&args);
                            args[j] = x - h;
                            let down = (f.f)(&args);
                            args[j] = x;
                            ((up - down) / (2.0 * h)).abs()
                        }
                    };
                    carried += carry(slope, ej);
                }
                (y, carried + 2.0 * U * y.abs())
            }
        };
        v[i] = value;
        e[i] = if bound.is_nan() { f64::INFINITY } else { bound };
    }
    out
}
