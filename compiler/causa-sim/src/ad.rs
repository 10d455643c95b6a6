//! Forward-mode automatic differentiation of Solver IR programs, and the
//! structural Jacobian sparsity pattern.
//!
//! [`jvp`] turns a program `out = F(t, x, xdot, y, p, d)` into the program
//! `out = ∂F/∂x · dx + ∂F/∂xdot · dxdot + ∂F/∂y · dy` (the directions read
//! from the tangent slots), for the slots chosen in `wrt`. The result is an
//! ordinary program, so both backends run it. Tangents that are
//! structurally zero are not materialised, so the JVP of a sparse program
//! stays sparse. Piecewise-constant operations (`floor`, `sign`,
//! relations, `div`...) have derivative zero away from their switching
//! points, which events separate.
//!
//! This is a transform over the IR and lives here, not in `causa-ir`, which
//! holds data only.

use crate::SimError;
use crate::functions::{FunctionTable, NativeFn};
use causa_ir::solve::{BinaryOp, CmpOp, Inst, Op, Program, Reg, Relation, Slot, Sparsity, UnaryOp};
use std::collections::HashMap;

/// The tangent slot of a differentiable input slot.
pub fn tangent_slot(slot: Slot) -> Option<Slot> {
    match slot {
        Slot::X => Some(Slot::DX),
        Slot::Xdot => Some(Slot::DXdot),
        Slot::Y => Some(Slot::DY),
        _ => None,
    }
}

struct Emitter {
    program: Program,
    span: Option<causa_base::Span>,
    consts: HashMap<u64, Reg>,
}

impl Emitter {
    fn push(&mut self, op: Op) -> Reg {
        let r = Reg(self.program.insts.len() as u32);
        self.program.insts.push(Inst {
            op,
            span: self.span,
        });
        r
    }
    fn c(&mut self, v: f64) -> Reg {
        if let Some(&r) = self.consts.get(&v.to_bits()) {
            return r;
        }
        let r = self.push(Op::Const(v));
        self.consts.insert(v.to_bits(), r);
        r
    }
    fn bin(&mut self, op: BinaryOp, a: Reg, b: Reg) -> Reg {
        self.push(Op::Binary(op, a, b))
    }
    fn un(&mut self, op: UnaryOp, a: Reg) -> Reg {
        self.push(Op::Unary(op, a))
    }
    fn mul(&mut self, a: Reg, b: Reg) -> Reg {
        self.bin(BinaryOp::Mul, a, b)
    }
    /// `k * t` where `t` may be structurally zero.
    fn scale(&mut self, k: Reg, t: Option<Reg>) -> Option<Reg> {
        t.map(|t| self.mul(k, t))
    }
    /// `t / den`, but `0` when the tangent `t` is `0`: a derivative that is
    /// infinite where the function is not differentiable (`sqrt` at 0) must
    /// not turn a zero tangent into NaN (`0 / 0`).
    fn div_tangent(&mut self, t: Reg, den: Reg) -> Reg {
        let q = self.bin(BinaryOp::Div, t, den);
        self.zero_if_zero(t, q)
    }
    /// `k * t`, but `0` when `t` is `0` (as `div_tangent`).
    fn mul_tangent(&mut self, k: Reg, t: Reg) -> Reg {
        let q = self.mul(k, t);
        self.zero_if_zero(t, q)
    }
    fn zero_if_zero(&mut self, t: Reg, q: Reg) -> Reg {
        let zero = self.c(0.0);
        let c = self.push(Op::Compare {
            op: CmpOp::Eq,
            a: t,
            b: zero,
            relation: Relation::NoEvent,
        });
        self.push(Op::Select {
            cond: c,
            a: zero,
            b: q,
        })
    }
    fn add_opt(&mut self, a: Option<Reg>, b: Option<Reg>) -> Option<Reg> {
        match (a, b) {
            (Some(a), Some(b)) => Some(self.bin(BinaryOp::Add, a, b)),
            (a, None) => a,
            (None, b) => b,
        }
    }
    fn zero_or(&mut self, t: Option<Reg>) -> Reg {
        match t {
            Some(t) => t,
            None => self.c(0.0),
        }
    }
}

/// Where the partial derivatives of called functions come from: AD appends
/// them to the function table and calls them by their new index.
pub struct Partials {
    base: usize,
    extra: Vec<NativeFn>,
    index: HashMap<(u32, u32), u32>,
}

impl Partials {
    pub fn new(functions: &FunctionTable) -> Partials {
        Partials {
            base: functions.len(),
            extra: Vec::new(),
            index: HashMap::new(),
        }
    }

    fn get(&mut self, functions: &FunctionTable, f: u32, k: u32) -> Result<u32, SimError> {
        if let Some(&i) = self.index.get(&(f, k)) {
            return Ok(i);
        }
        let native = functions.get(f as usize);
        let Some(partial) = native.partials.get(k as usize).cloned() else {
            return Err(SimError::new(format!(
                "function `{}` has no derivative with respect to argument {}",
                native.name,
                k + 1
            )));
        };
        let i = (self.base + self.extra.len()) as u32;
        self.extra.push(NativeFn {
            name: format!("{}'{}", native.name, k + 1),
            arity: native.arity,
            f: partial,
            partials: Vec::new(),
        });
        self.index.insert((f, k), i);
        Ok(i)
    }

    /// The table extended with the partials the JVP programs call.
    pub fn finish(self, functions: &FunctionTable) -> FunctionTable {
        functions.extended(self.extra)
    }
}

/// The Jacobian-vector program of `program` with respect to `wrt` (a subset
/// of `x`, `xdot`, `y`). Its outputs have the same indices as the original.
pub fn jvp(
    program: &Program,
    wrt: &[Slot],
    functions: &FunctionTable,
    partials: &mut Partials,
) -> Result<Program, SimError> {
    let mut e = Emitter {
        program: Program::new(format!("{}_jvp", program.name), program.n_out),
        span: None,
        consts: HashMap::new(),
    };
    // Primal register of each original instruction, and its tangent.
    let mut primal: Vec<Reg> = Vec::with_capacity(program.insts.len());
    let mut tangent: Vec<Option<Reg>> = Vec::with_capacity(program.insts.len());
    for inst in &program.insts {
        e.span = inst.span;
        let p = |r: Reg| primal[r.0 as usize];
        let d = |r: Reg| tangent[r.0 as usize];
        let (v, dv) = match &inst.op {
            Op::Const(c) => (e.c(*c), None),
            Op::Load { slot, index } => {
                let v = e.push(inst.op.clone());
                let dv = match tangent_slot(*slot) {
                    Some(ts) if wrt.contains(slot) => Some(e.push(Op::Load {
                        slot: ts,
                        index: *index,
                    })),
                    _ => None,
                };
                (v, dv)
            }
            Op::Store { index, src } => {
                let t = e.zero_or(d(*src));
                let v = e.push(Op::Store {
                    index: *index,
                    src: t,
                });
                (v, None)
            }
            Op::Unary(op, a) => {
                let (a, da) = (p(*a), d(*a));
                let v = e.un(*op, a);
                let dv = match (op, da) {
                    (_, None) => None,
                    (UnaryOp::Neg, Some(da)) => Some(e.un(UnaryOp::Neg, da)),
                    (UnaryOp::Not | UnaryOp::Sign | UnaryOp::Floor | UnaryOp::Ceil, _) => None,
                    (UnaryOp::Abs, da) => {
                        let s = e.un(UnaryOp::Sign, a);
                        e.scale(s, da)
                    }
                    (UnaryOp::Sqrt, Some(da)) => {
                        let two = e.c(2.0);
                        let den = e.mul(two, v);
                        Some(e.div_tangent(da, den))
                    }
                    (UnaryOp::Sin, da) => {
                        let k = e.un(UnaryOp::Cos, a);
                        e.scale(k, da)
                    }
                    (UnaryOp::Cos, da) => {
                        let s = e.un(UnaryOp::Sin, a);
                        let k = e.un(UnaryOp::Neg, s);
                        e.scale(k, da)
                    }
                    (UnaryOp::Tan, da) => {
                        let one = e.c(1.0);
                        let sq = e.mul(v, v);
                        let k = e.bin(BinaryOp::Add, one, sq);
                        e.scale(k, da)
                    }
                    (UnaryOp::Asin | UnaryOp::Acos, Some(da)) => {
                        let one = e.c(1.0);
                        let sq = e.mul(a, a);
                        let diff = e.bin(BinaryOp::Sub, one, sq);
                        let root = e.un(UnaryOp::Sqrt, diff);
                        let q = e.div_tangent(da, root);
                        Some(if *op == UnaryOp::Acos {
                            e.un(UnaryOp::Neg, q)
                        } else {
                            q
                        })
                    }
                    (UnaryOp::Atan, Some(da)) => {
                        let one = e.c(1.0);
                        let sq = e.mul(a, a);
                        let den = e.bin(BinaryOp::Add, one, sq);
                        Some(e.bin(BinaryOp::Div, da, den))
                    }
                    (UnaryOp::Sinh, da) => {
                        let k = e.un(UnaryOp::Cosh, a);
                        e.scale(k, da)
                    }
                    (UnaryOp::Cosh, da) => {
                        let k = e.un(UnaryOp::Sinh, a);
                        e.scale(k, da)
                    }
                    (UnaryOp::Tanh, da) => {
                        let one = e.c(1.0);
                        let sq = e.mul(v, v);
                        let k = e.bin(BinaryOp::Sub, one, sq);
                        e.scale(k, da)
                    }
                    (UnaryOp::Exp, da) => e.scale(v, da),
                    (UnaryOp::Log, Some(da)) => Some(e.div_tangent(da, a)),
                    (UnaryOp::Log10, Some(da)) => {
                        let ln10 = e.c(std::f64::consts::LN_10);
                        let den = e.mul(a, ln10);
                        Some(e.div_tangent(da, den))
                    }
                };
                (v, dv)
            }
            Op::Binary(op, a, b) => {
                let (a, b, da, db) = (p(*a), p(*b), d(*a), d(*b));
                let v = e.bin(*op, a, b);
                let dv = if da.is_none() && db.is_none() {
                    None
                } else {
                    match op {
                        BinaryOp::Add => e.add_opt(da, db),
                        BinaryOp::Sub => {
                            let ndb = db.map(|db| e.un(UnaryOp::Neg, db));
                            e.add_opt(da, ndb)
                        }
                        BinaryOp::Mul => {
                            let l = e.scale(b, da);
                            let r = e.scale(a, db);
                            e.add_opt(l, r)
                        }
                        BinaryOp::Div => {
                            // (da - v * db) / b
                            let vdb = e.scale(v, db).map(|t| e.un(UnaryOp::Neg, t));
                            let num = e.add_opt(da, vdb).expect("a nonzero tangent");
                            Some(e.bin(BinaryOp::Div, num, b))
                        }
                        BinaryOp::Pow => {
                            // b a^(b-1) da + ln(a) a^b db
                            let l = match da {
                                Some(da) => {
                                    let one = e.c(1.0);
                                    let bm1 = e.bin(BinaryOp::Sub, b, one);
                                    let pw = e.bin(BinaryOp::Pow, a, bm1);
                                    let k = e.mul(b, pw);
                                    Some(e.mul_tangent(k, da))
                                }
                                None => None,
                            };
                            let r = match db {
                                Some(db) => {
                                    let ln = e.un(UnaryOp::Log, a);
                                    let k = e.mul(ln, v);
                                    Some(e.mul_tangent(k, db))
                                }
                                None => None,
                            };
                            e.add_opt(l, r)
                        }
                        BinaryOp::Atan2 => {
                            // (b da - a db) / (a² + b²)
                            let l = e.scale(b, da);
                            let r = e.scale(a, db).map(|t| e.un(UnaryOp::Neg, t));
                            let num = e.add_opt(l, r).expect("a nonzero tangent");
                            let aa = e.mul(a, a);
                            let bb = e.mul(b, b);
                            let den = e.bin(BinaryOp::Add, aa, bb);
                            Some(e.bin(BinaryOp::Div, num, den))
                        }
                        BinaryOp::Min | BinaryOp::Max => {
                            let cmp = if *op == BinaryOp::Min {
                                CmpOp::Lt
                            } else {
                                CmpOp::Gt
                            };
                            let c = e.push(Op::Compare {
                                op: cmp,
                                a,
                                b,
                                relation: Relation::NoEvent,
                            });
                            let ta = e.zero_or(da);
                            let tb = e.zero_or(db);
                            Some(e.push(Op::Select {
                                cond: c,
                                a: ta,
                                b: tb,
                            }))
                        }
                        BinaryOp::Mod | BinaryOp::Rem => {
                            // a - q b with q piecewise constant: da - q db
                            let q = if *op == BinaryOp::Mod {
                                let q = e.bin(BinaryOp::Div, a, b);
                                e.un(UnaryOp::Floor, q)
                            } else {
                                e.bin(BinaryOp::DivTrunc, a, b)
                            };
                            let r = e.scale(q, db).map(|t| e.un(UnaryOp::Neg, t));
                            e.add_opt(da, r)
                        }
                        BinaryOp::DivTrunc | BinaryOp::And | BinaryOp::Or => None,
                    }
                };
                (v, dv)
            }
            Op::PowI(a, n) => {
                let (a, da) = (p(*a), d(*a));
                let v = e.push(Op::PowI(a, *n));
                let dv = match (da, *n) {
                    (None, _) | (_, 0) => None,
                    (Some(da), n) => {
                        let pw = e.push(Op::PowI(a, n - 1));
                        let k = e.c(f64::from(n));
                        let kp = e.mul(k, pw);
                        Some(e.mul(kp, da))
                    }
                };
                (v, dv)
            }
            Op::Compare { op, a, b, relation } => {
                let v = e.push(Op::Compare {
                    op: *op,
                    a: p(*a),
                    b: p(*b),
                    relation: *relation,
                });
                (v, None)
            }
            Op::Select { cond, a, b } => {
                let (c, pa, pb) = (p(*cond), p(*a), p(*b));
                let v = e.push(Op::Select {
                    cond: c,
                    a: pa,
                    b: pb,
                });
                let dv = match (d(*a), d(*b)) {
                    (None, None) => None,
                    (da, db) => {
                        let ta = e.zero_or(da);
                        let tb = e.zero_or(db);
                        Some(e.push(Op::Select {
                            cond: c,
                            a: ta,
                            b: tb,
                        }))
                    }
                };
                (v, dv)
            }
            Op::Call { function, args } => {
                let pargs: Vec<Reg> = args.iter().map(|a| p(*a)).collect();
                let v = e.push(Op::Call {
                    function: *function,
                    args: pargs.clone(),
                });
                let mut dv = None;
                for (k, a) in args.iter().enumerate() {
                    if let Some(da) = d(*a) {
                        let pf = partials.get(functions, *function, k as u32)?;
                        let g = e.push(Op::Call {
                            function: pf,
                            args: pargs.clone(),
                        });
                        let term = e.mul(g, da);
                        dv = e.add_opt(dv, Some(term));
                    }
                }
                (v, dv)
            }
        };
        primal.push(v);
        tangent.push(dv);
    }
    Ok(e.program)
}

/// The structural sparsity of `∂out/∂(columns)`: `columns` maps an input
/// slot to the offset of its first column (e.g. `[(X, 0), (Y, nx)]`).
/// Piecewise-constant operations contribute no dependency, matching
/// [`jvp`].
pub fn sparsity(program: &Program, columns: &[(Slot, u32)], n_cols: u32) -> Sparsity {
    let mut deps: Vec<Vec<u32>> = Vec::with_capacity(program.insts.len());
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); program.n_out as usize];
    let union = |a: &[u32], b: &[u32]| -> Vec<u32> {
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() || j < b.len() {
            let next = match (a.get(i), b.get(j)) {
                (Some(&x), Some(&y)) if x == y => {
                    i += 1;
                    j += 1;
                    x
                }
                (Some(&x), Some(&y)) if x < y => {
                    i += 1;
                    x
                }
                (Some(_), Some(&y)) => {
                    j += 1;
                    y
                }
                (Some(&x), None) => {
                    i += 1;
                    x
                }
                (None, Some(&y)) => {
                    j += 1;
                    y
                }
                (None, None) => unreachable!(),
            };
            out.push(next);
        }
        out
    };
    for inst in &program.insts {
        let dep = |r: &Reg| deps[r.0 as usize].as_slice();
        let set = match &inst.op {
            Op::Const(_) => Vec::new(),
            Op::Load { slot, index } => columns
                .iter()
                .find(|(s, _)| s == slot)
                .map(|(_, off)| vec![off + index])
                .unwrap_or_default(),
            Op::Store { index, src } => {
                rows[*index as usize] = union(&rows[*index as usize], dep(src));
                Vec::new()
            }
            Op::Unary(op, a) => match op {
                UnaryOp::Not | UnaryOp::Sign | UnaryOp::Floor | UnaryOp::Ceil => Vec::new(),
                _ => dep(a).to_vec(),
            },
            Op::Binary(op, a, b) => match op {
                BinaryOp::DivTrunc | BinaryOp::And | BinaryOp::Or => Vec::new(),
                _ => union(dep(a), dep(b)),
            },
            Op::PowI(a, n) => {
                if *n == 0 {
                    Vec::new()
                } else {
                    dep(a).to_vec()
                }
            }
            Op::Compare { .. } => Vec::new(),
            Op::Select { a, b, .. } => union(dep(a), dep(b)),
            Op::Call { args, .. } => args.iter().fold(Vec::new(), |acc, a| union(&acc, dep(a))),
        };
        deps.push(set);
    }
    let mut row_starts = Vec::with_capacity(rows.len() + 1);
    let mut cols = Vec::new();
    row_starts.push(0);
    for row in rows {
        cols.extend(row);
        row_starts.push(cols.len() as u32);
    }
    Sparsity {
        n_rows: program.n_out,
        n_cols,
        row_starts,
        cols,
    }
}
