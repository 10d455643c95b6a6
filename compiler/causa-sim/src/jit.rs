//! The Cranelift backend: each program becomes one native function
//! `extern "C" fn(t: f64, slots: *const *const f64, out: *mut f64)`, a
//! single basic block (programs have no jumps). Elementary functions call
//! the same Rust symbols as the interpreter ([`crate::math`]), and the
//! arithmetic is IEEE in both, so the two backends give the same bits.

use crate::SimError;
use crate::exec::{Backend, Extents, Inputs, check_inputs, held_extent, validate};
use crate::functions::{FunctionTable, NativeFn};
use crate::math;
use causa_ir::solve::{BinaryOp, CmpOp, Op, Program, Relation, Slot, UnaryOp};
use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{
    AbiParam, InstBuilder, MemFlagsData, StackSlotData, StackSlotKind, Type, UserFuncName, Value,
    types,
};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{FuncId, Linkage, Module, default_libcall_names};
use std::collections::HashMap;

type Entry = unsafe extern "C" fn(f64, *const *const f64, *mut f64);

/// Calls a [`NativeFn`] from generated code.
extern "C" fn causa_call(f: *const NativeFn, args: *const f64, n: usize) -> f64 {
    // SAFETY: generated code passes a pointer into the function table the
    // backend keeps alive, and a stack buffer of `n` arguments.
    unsafe { ((*f).f)(std::slice::from_raw_parts(args, n)) }
}

/// Native code for a set of programs.
pub struct Jit {
    module: Option<JITModule>,
    entries: Vec<(Entry, String, Extents, u32)>,
    /// Per entry, how many held relation values it reads (the largest
    /// zero crossing index + 1 of its event relations).
    held_need: Vec<usize>,
    /// NaN per zero crossing: the held values of an evaluation that passes
    /// none (every relation literal).
    no_held: Vec<f64>,
    /// Kept alive: generated code holds pointers into it.
    _functions: FunctionTable,
}

impl Drop for Jit {
    fn drop(&mut self) {
        if let Some(module) = self.module.take() {
            // SAFETY: the entries die with `self`; no code runs after this.
            unsafe { module.free_memory() };
        }
    }
}

fn past(deadline: Option<std::time::Instant>) -> bool {
    deadline.is_some_and(|d| std::time::Instant::now() >= d)
}

fn compile_timed_out() -> SimError {
    SimError::new("the wall-time limit ran out while the model's programs were compiled")
}

fn jit_error(what: impl std::fmt::Display) -> SimError {
    SimError::new(format!("JIT compilation failed: {what}"))
}

impl Jit {
    pub fn new(programs: &[Program], functions: FunctionTable) -> Result<Jit, SimError> {
        Jit::new_until(programs, functions, None)
    }

    /// [`Jit::new`], giving up with the wall-time error once `deadline` has
    /// passed (looked at before each program).
    pub fn new_until(
        programs: &[Program],
        functions: FunctionTable,
        deadline: Option<std::time::Instant>,
    ) -> Result<Jit, SimError> {
        let mut extents = Vec::with_capacity(programs.len());
        for p in programs {
            extents.push(validate(p, &functions)?);
        }
        let mut flags = settings::builder();
        flags.set("opt_level", "speed").map_err(jit_error)?;
        // Cranelift's IR verifier costs about a quarter of the compile
        // time of a large program; the debug builds (every test) keep it.
        flags
            .set(
                "enable_verifier",
                if cfg!(debug_assertions) {
                    "true"
                } else {
                    "false"
                },
            )
            .map_err(jit_error)?;
        flags
            .set("use_colocated_libcalls", "false")
            .map_err(jit_error)?;
        flags.set("is_pic", "false").map_err(jit_error)?;
        let isa = cranelift_native::builder()
            .map_err(jit_error)?
            .finish(settings::Flags::new(flags))
            .map_err(jit_error)?;
        let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
        for op in UnaryOp::ALL {
            if let Some((name, f)) = math::unary_symbol(op) {
                builder.symbol(name, f as *const u8);
            }
        }
        builder.symbol("causa_pow", math::causa_pow as *const u8);
        builder.symbol("causa_atan2", math::causa_atan2 as *const u8);
        builder.symbol("causa_powi", math::causa_powi as *const u8);
        builder.symbol("causa_call", causa_call as *const u8);
        let mut module = JITModule::new(builder);
        let mut imports = Imports::declare(&mut module)?;
        let ptr = module.target_config().pointer_type();

        let mut ids = Vec::with_capacity(programs.len());
        let mut ctx = module.make_context();
        let mut fctx = FunctionBuilderContext::new();
        for (n, program) in programs.iter().enumerate() {
            if past(deadline) {
                return Err(compile_timed_out());
            }
            let mut sig = module.make_signature();
            sig.params.push(AbiParam::new(types::F64));
            sig.params.push(AbiParam::new(ptr));
            sig.params.push(AbiParam::new(ptr));
            let id = module
                .declare_function(&format!("program{n}"), Linkage::Local, &sig)
                .map_err(jit_error)?;
            ctx.func.signature = sig;
            ctx.func.name = UserFuncName::user(0, id.as_u32());
            {
                let mut bcx = FunctionBuilder::new(&mut ctx.func, &mut fctx);
                let block = bcx.create_block();
                bcx.append_block_params_for_function_params(block);
                bcx.switch_to_block(block);
                let params = bcx.block_params(block).to_vec();
                emit(
                    &mut bcx,
                    &mut module,
                    &mut imports,
                    program,
                    &functions,
                    ptr,
                    &params,
                );
                bcx.ins().return_(&[]);
                bcx.seal_all_blocks();
                bcx.finalize(module.target_config());
            }
            module.define_function(id, &mut ctx).map_err(jit_error)?;
            module.clear_context(&mut ctx);
            ids.push(id);
        }
        module.finalize_definitions().map_err(jit_error)?;
        let entries = ids
            .iter()
            .zip(programs)
            .zip(extents)
            .map(|((id, p), e)| {
                let code = module.get_finalized_function(*id);
                // SAFETY: the function was declared with this signature.
                let entry = unsafe { std::mem::transmute::<*const u8, Entry>(code) };
                (entry, p.name.clone(), e, p.n_out)
            })
            .collect();
        let held_need: Vec<usize> = programs.iter().map(held_extent).collect();
        let no_held = vec![f64::NAN; held_need.iter().copied().max().unwrap_or(0)];
        Ok(Jit {
            module: Some(module),
            entries,
            held_need,
            no_held,
            _functions: functions,
        })
    }
}

/// Index of the held relation values in the slot pointer array, after the
/// [`Slot::ALL`] vectors.
const HELD: usize = 9;

/// Imported symbols, declared once per module.
struct Imports {
    unary: HashMap<&'static str, FuncId>,
    pow: FuncId,
    atan2: FuncId,
    powi: FuncId,
    call: FuncId,
}

impl Imports {
    fn declare(module: &mut JITModule) -> Result<Imports, SimError> {
        let ptr = module.target_config().pointer_type();
        let sig = |params: &[Type], ret: Type| {
            let mut s = module.make_signature();
            s.params.extend(params.iter().map(|&t| AbiParam::new(t)));
            s.returns.push(AbiParam::new(ret));
            s
        };
        let f1 = sig(&[types::F64], types::F64);
        let f2 = sig(&[types::F64, types::F64], types::F64);
        let fi = sig(&[types::F64, types::I32], types::F64);
        let fc = sig(&[ptr, ptr, ptr], types::F64);
        let mut unary = HashMap::new();
        for op in UnaryOp::ALL {
            if let Some((name, _)) = math::unary_symbol(op) {
                let id = module
                    .declare_function(name, Linkage::Import, &f1)
                    .map_err(jit_error)?;
                unary.insert(name, id);
            }
        }
        let mut import = |name: &str, s: &cranelift_codegen::ir::Signature| {
            module
                .declare_function(name, Linkage::Import, s)
                .map_err(jit_error)
        };
        Ok(Imports {
            unary,
            pow: import("causa_pow", &f2)?,
            atan2: import("causa_atan2", &f2)?,
            powi: import("causa_powi", &fi)?,
            call: import("causa_call", &fc)?,
        })
    }
}

fn call1(
    bcx: &mut FunctionBuilder<'_>,
    module: &mut JITModule,
    id: FuncId,
    args: &[Value],
) -> Value {
    let fref = module.declare_func_in_func(id, bcx.func);
    let inst = bcx.ins().call(fref, args);
    bcx.inst_results(inst)[0]
}

fn bool_value(bcx: &mut FunctionBuilder<'_>, cond: Value) -> Value {
    let one = bcx.ins().f64const(1.0);
    let zero = bcx.ins().f64const(0.0);
    bcx.ins().select(cond, one, zero)
}

fn truthy(bcx: &mut FunctionBuilder<'_>, a: Value) -> Value {
    let zero = bcx.ins().f64const(0.0);
    bcx.ins().fcmp(FloatCC::NotEqual, a, zero)
}

#[allow(clippy::too_many_arguments, reason = "one emitter with its context")]
fn emit(
    bcx: &mut FunctionBuilder<'_>,
    module: &mut JITModule,
    imports: &mut Imports,
    program: &Program,
    functions: &FunctionTable,
    ptr: Type,
    params: &[Value],
) {
    let (t, slots, out) = (params[0], params[1], params[2]);
    let flags = MemFlagsData::trusted();
    let mut bases: [Option<Value>; 9] = [None; 9];
    let mut held_base: Option<Value> = None;
    let mut regs: Vec<Value> = Vec::with_capacity(program.insts.len());
    let max_args = program
        .insts
        .iter()
        .map(|i| match &i.op {
            Op::Call { args, .. } => args.len(),
            _ => 0,
        })
        .max()
        .unwrap_or(0);
    let arg_slot = (max_args > 0).then(|| {
        bcx.create_sized_stack_slot(StackSlotData::new(
            StackSlotKind::ExplicitSlot,
            (8 * max_args) as u32,
            3,
        ))
    });
    for inst in &program.insts {
        let r = |reg: causa_ir::solve::Reg| regs[reg.0 as usize];
        let v = match &inst.op {
            Op::Const(c) => bcx.ins().f64const(*c),
            Op::Load { slot, index } => {
                if *slot == Slot::Time {
                    t
                } else {
                    let base = match bases[slot.index()] {
                        Some(b) => b,
                        None => {
                            let off = (slot.index() * ptr.bytes() as usize) as i32;
                            let b = bcx.ins().load(ptr, flags, slots, off);
                            bases[slot.index()] = Some(b);
                            b
                        }
                    };
                    bcx.ins().load(types::F64, flags, base, (*index * 8) as i32)
                }
            }
            Op::Store { index, src } => {
                let v = r(*src);
                bcx.ins().store(flags, v, out, (*index * 8) as i32);
                v
            }
            Op::Unary(op, a) => {
                let a = r(*a);
                match op {
                    UnaryOp::Neg => bcx.ins().fneg(a),
                    UnaryOp::Not => {
                        let zero = bcx.ins().f64const(0.0);
                        let c = bcx.ins().fcmp(FloatCC::Equal, a, zero);
                        bool_value(bcx, c)
                    }
                    UnaryOp::Abs => bcx.ins().fabs(a),
                    UnaryOp::Sign => {
                        let zero = bcx.ins().f64const(0.0);
                        let one = bcx.ins().f64const(1.0);
                        let minus = bcx.ins().f64const(-1.0);
                        let gt = bcx.ins().fcmp(FloatCC::GreaterThan, a, zero);
                        let lt = bcx.ins().fcmp(FloatCC::LessThan, a, zero);
                        let neg = bcx.ins().select(lt, minus, zero);
                        bcx.ins().select(gt, one, neg)
                    }
                    UnaryOp::Sqrt => bcx.ins().sqrt(a),
                    UnaryOp::Floor => bcx.ins().floor(a),
                    UnaryOp::Ceil => bcx.ins().ceil(a),
                    _ => {
                        let (name, _) = math::unary_symbol(*op).expect("libm operation");
                        let id = imports.unary[name];
                        call1(bcx, module, id, &[a])
                    }
                }
            }
            Op::Binary(op, a, b) => {
                let (a, b) = (r(*a), r(*b));
                match op {
                    BinaryOp::Add => bcx.ins().fadd(a, b),
                    BinaryOp::Sub => bcx.ins().fsub(a, b),
                    BinaryOp::Mul => bcx.ins().fmul(a, b),
                    BinaryOp::Div => bcx.ins().fdiv(a, b),
                    BinaryOp::Pow => call1(bcx, module, imports.pow, &[a, b]),
                    BinaryOp::Atan2 => call1(bcx, module, imports.atan2, &[a, b]),
                    BinaryOp::Min => {
                        let c = bcx.ins().fcmp(FloatCC::LessThan, a, b);
                        bcx.ins().select(c, a, b)
                    }
                    BinaryOp::Max => {
                        let c = bcx.ins().fcmp(FloatCC::GreaterThan, a, b);
                        bcx.ins().select(c, a, b)
                    }
                    BinaryOp::DivTrunc => {
                        let q = bcx.ins().fdiv(a, b);
                        bcx.ins().trunc(q)
                    }
                    BinaryOp::Mod | BinaryOp::Rem => {
                        let q = bcx.ins().fdiv(a, b);
                        let q = if *op == BinaryOp::Mod {
                            bcx.ins().floor(q)
                        } else {
                            bcx.ins().trunc(q)
                        };
                        let m = bcx.ins().fmul(q, b);
                        bcx.ins().fsub(a, m)
                    }
                    BinaryOp::And | BinaryOp::Or => {
                        let ta = truthy(bcx, a);
                        let tb = truthy(bcx, b);
                        let c = if *op == BinaryOp::And {
                            bcx.ins().band(ta, tb)
                        } else {
                            bcx.ins().bor(ta, tb)
                        };
                        bool_value(bcx, c)
                    }
                }
            }
            Op::PowI(a, n) => {
                let n = bcx.ins().iconst(types::I32, i64::from(*n));
                call1(bcx, module, imports.powi, &[r(*a), n])
            }
            Op::Compare { op, a, b, relation } => {
                let cc = match op {
                    CmpOp::Lt => FloatCC::LessThan,
                    CmpOp::Le => FloatCC::LessThanOrEqual,
                    CmpOp::Gt => FloatCC::GreaterThan,
                    CmpOp::Ge => FloatCC::GreaterThanOrEqual,
                    CmpOp::Eq => FloatCC::Equal,
                    CmpOp::Ne => FloatCC::NotEqual,
                };
                let c = bcx.ins().fcmp(cc, r(*a), r(*b));
                let literal = bool_value(bcx, c);
                match relation {
                    // The held value where there is one (not NaN), as the
                    // interpreter's `Inputs::relation`.
                    Relation::Event(z) => {
                        let base = match held_base {
                            Some(b) => b,
                            None => {
                                let off = (HELD * ptr.bytes() as usize) as i32;
                                let b = bcx.ins().load(ptr, flags, slots, off);
                                held_base = Some(b);
                                b
                            }
                        };
                        let h = bcx.ins().load(types::F64, flags, base, (*z * 8) as i32);
                        let nan = bcx.ins().fcmp(FloatCC::Unordered, h, h);
                        bcx.ins().select(nan, literal, h)
                    }
                    Relation::NoEvent => literal,
                }
            }
            Op::Select { cond, a, b } => {
                let c = truthy(bcx, r(*cond));
                bcx.ins().select(c, r(*a), r(*b))
            }
            Op::Call { function, args } => {
                let slot = arg_slot.expect("argument buffer");
                for (k, a) in args.iter().enumerate() {
                    let v = r(*a);
                    bcx.ins().stack_store(ptr, v, slot, (8 * k) as i32);
                }
                let addr = bcx.ins().stack_addr(ptr, slot, 0);
                let f = functions.get(*function as usize) as *const NativeFn as i64;
                let f = bcx.ins().iconst(ptr, f);
                let n = bcx.ins().iconst(ptr, args.len() as i64);
                call1(bcx, module, imports.call, &[f, addr, n])
            }
        };
        regs.push(v);
    }
}

impl Backend for Jit {
    fn name(&self) -> &'static str {
        "cranelift"
    }

    fn eval(&mut self, index: usize, inputs: &Inputs<'_>, out: &mut [f64]) {
        let (entry, name, extents, n_out) = &self.entries[index];
        check_inputs(name, extents, inputs, out, *n_out);
        let mut slots = [std::ptr::null::<f64>(); HELD + 1];
        for slot in Slot::ALL {
            slots[slot.index()] = inputs.slot(slot).as_ptr();
        }
        slots[HELD] = if inputs.held.len() >= self.held_need[index] {
            inputs.held.as_ptr()
        } else {
            self.no_held.as_ptr()
        };
        // SAFETY: `check_inputs` verified every slot the program reads is
        // long enough and `out` has `n_out` elements; the held values are
        // as many as the program reads, or the NaN buffer of the largest.
        unsafe { entry(inputs.t, slots.as_ptr(), out.as_mut_ptr()) };
    }
}

/// Compile with the requested backend; on JIT failure, fall back to the
/// interpreter and return the reason.
pub fn compile(
    programs: &[Program],
    functions: FunctionTable,
    kind: crate::exec::BackendKind,
    deadline: Option<std::time::Instant>,
) -> Result<(Box<dyn Backend>, Option<String>), SimError> {
    if kind == crate::exec::BackendKind::Jit {
        match Jit::new_until(programs, functions.clone(), deadline) {
            Ok(jit) => return Ok((Box::new(jit), None)),
            // Out of time: no interpreter fallback either.
            Err(e) if past(deadline) => return Err(e),
            Err(e) => {
                let interp = crate::exec::Interpreter::new(programs, functions)?;
                return Ok((Box::new(interp), Some(e.message)));
            }
        }
    }
    Ok((
        Box::new(crate::exec::Interpreter::new(programs, functions)?),
        None,
    ))
}
