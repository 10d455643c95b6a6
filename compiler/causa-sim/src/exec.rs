//! Executing programs: the [`Backend`] trait, its inputs, validation, and
//! the interpreter. The Cranelift backend is in [`crate::jit`].

use crate::SimError;
use crate::functions::FunctionTable;
use crate::math;
use causa_ir::solve::{Op, Program, Slot};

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
}

impl<'a> Inputs<'a> {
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
    programs: Vec<(Program, Extents)>,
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
            compiled.push((p.clone(), extents));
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
        let (program, extents) = &self.programs[index];
        check_inputs(&program.name, extents, inputs, out, program.n_out);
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
                Op::Compare { op, a, b, .. } => math::compare(*op, regs[r(*a)], regs[r(*b)]),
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
